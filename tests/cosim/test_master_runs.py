"""The master on the paper case: faults of the set-up, determinism, checkpoints, long runs."""

import zipfile
from pathlib import Path

import numpy as np
import pytest

from ballplate.cosim.master import Component, MasterError, simulate
from helpers.systems import paper_system


def test_an_fmu_whose_model_description_names_another_model_is_one_clear_error(fmus, tmp_path):
    bad = tmp_path / "Other.fmu"
    with zipfile.ZipFile(fmus["BallPlatePlant"]) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'modelIdentifier="BallPlatePlant"', b'modelIdentifier="SomeOtherModel"')
            dst.writestr(item, data)
    with pytest.raises(MasterError) as err:
        simulate([Component("plant", bad)], [], stop_time=0.1, step=1e-3)
    assert (
        "plant" in str(err.value)
        and "Other.fmu" in str(err.value)
        and "\n" not in str(err.value).split("FMU log")[0].strip()
    )


# -- determinism -------------------------------------------------------------------------------
def test_two_runs_of_the_same_scenario_write_byte_identical_csv(fmus, tmp_path):
    sc = paper_system(fmus)
    for name in ("a.csv", "b.csv"):
        simulate(sc.components, sc.connections, stop_time=3.0, step=1e-3, order=sc.order, csv=tmp_path / name)
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_run_stopped_at_step_k_and_resumed_from_its_fmu_states_writes_the_same_csv(fmus, tmp_path, algorithm):
    sc = paper_system(fmus)
    kw = dict(step=1e-3, order=sc.order, algorithm=algorithm)
    simulate(sc.components, sc.connections, stop_time=7.0, csv=tmp_path / "full.csv", **kw)
    simulate(
        sc.components, sc.connections, stop_time=3.141, csv=tmp_path / "p1.csv", checkpoint=tmp_path / "k.json", **kw
    )
    simulate(sc.components, sc.connections, stop_time=7.0, csv=tmp_path / "p2.csv", resume=tmp_path / "k.json", **kw)
    p2 = (tmp_path / "p2.csv").read_bytes()
    assert (tmp_path / "p1.csv").read_bytes() + p2[p2.index(b"\n") + 1 :] == (tmp_path / "full.csv").read_bytes()


def test_resuming_with_another_step_is_refused(fmus, tmp_path):
    sc = paper_system(fmus)
    simulate(sc.components, sc.connections, stop_time=0.1, step=1e-3, order=sc.order, checkpoint=tmp_path / "k.json")
    with pytest.raises(MasterError, match="another run: step"):
        simulate(sc.components, sc.connections, stop_time=1.0, step=2e-3, order=sc.order, resume=tmp_path / "k.json")


# -- long runs ---------------------------------------------------------------------------------
def _rss_mb():
    return int(Path("/proc/self/statm").read_text().split()[1]) * 4096 / 2**20


def test_a_long_run_holds_constant_memory_and_stays_stopped_at_the_goal_without_drift(fmus):
    sc = paper_system(fmus)
    marks, last = [], {}

    def on_rows(columns, rows):
        marks.append((rows[-1, 0], _rss_mb()))
        last["rows"] = rows[-1].copy()
        last.setdefault("at_20s", None)
        i = columns.index("time")
        k = np.nonzero(rows[:, i] == 20.0)[0]
        if len(k):
            last["at_20s"] = rows[k[0]].copy()
        last["columns"] = columns

    # 100 s: 90,000 steps after the goal is reached, 60,000 of them after the early memory mark
    simulate(sc.components, sc.connections, stop_time=100.0, step=1e-3, order=sc.order, keep=False, on_rows=on_rows)
    rss_early = max(m for t, m in marks if 20 <= t <= 40)
    rss_late = max(m for t, m in marks if t >= 80)
    assert rss_late - rss_early < 5.0  # MB: no growth with run length
    cols = last["columns"]
    plant = [i for i, c in enumerate(cols) if c.startswith("plant.")]
    assert np.array_equal(last["rows"][plant], last["at_20s"][plant])  # not one bit of drift from 20 s to 100 s
    assert last["rows"][cols.index("controller.converged")] == 1
