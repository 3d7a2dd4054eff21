"""The paper case: the built-in scenario agrees with the library's defaults, its instances are found
by their FMUs, the plant's on-board rule gives the same end in the in-process loop and the
co-simulation, and a run's summary (also of a resumed run) is the whole run's."""

import math
import os
import shutil
import subprocess
import sys
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.util import read_csv

from ballplate.analysis import builtin, roles, runs
from ballplate.cosim.master import MasterError, simulate
from ballplate.model import reference
from ballplate.model.lq import LqWeights
from ballplate.model.plant import InitialPose, PlantParams
from ballplate.model.sensor import SensorParams
from ballplate.model.timestate import ControllerParams
from helpers.systems import paper_system


def library_defaults() -> dict[str, dict]:
    """Start values of each built-in FMU as the library's dataclasses give them."""
    p, c, w, s = PlantParams(), ControllerParams(), LqWeights(), SensorParams()
    plant = dict(
        l=p.geometry.l,
        d=p.geometry.d,
        board_half_width=p.board_half_width,
        max_joint_speed=p.max_joint_speed,
        **asdict(InitialPose()),
        speed_limit_mode=int(p.speed_limit_mode),
        ball_radius=p.ball_radius,
        rolling_ratio=p.rolling_ratio,
        motor_lag=p.motor_lag,
        sensor_noise=s.sensor_noise,
        sensor_seed=s.sensor_seed,
        sensor_delay=s.sensor_delay,
    )
    controller = dict(
        l=c.geometry.l,
        d=c.geometry.d,
        x_g=c.x_g,
        y_g=c.y_g,
        mu3_max=c.mu3_max,
        q_ball=w.q_ball,
        q_board=w.q_board,
        q_psi=w.q_psi,
        r_mu=w.r_mu,
        eps_stop=c.eps_stop,
        tau_max=c.tau_max,
        turn_margin=c.turn_margin,
        command_delay=c.command_delay,
        motor_lag=c.motor_lag,
    )
    return {roles.PLANT: plant, roles.CONTROLLER: controller}


def test_the_builtin_scenario_restates_the_library_defaults():
    sc = builtin.load_scenario()
    defaults = library_defaults()
    for comp in sc.components:
        for name, value in comp.start.items():
            assert value == defaults[comp.fmu][name], (comp.name, name)
    assert roles.goal(sc) == (0.0, 0.35)


def test_the_fmus_declare_the_library_defaults_as_start_values(fmus):
    for model, defaults in library_defaults().items():
        found = {v.name: v for v in read_model_description(fmus[model]).modelVariables}
        for name, value in defaults.items():
            assert float(found[name].start) == pytest.approx(value, rel=1e-15), (model, name)


def test_the_paper_case_is_found_by_fmu_not_by_instance_name(fmus):
    sc = paper_system(fmus)
    renamed = {"plant": "rig", "controller": "brain"}
    sc = sc.replace(components=[replace(c, name=renamed[c.name]) for c in sc.components])
    assert roles.component(sc, roles.CONTROLLER).name == "brain" and roles.stop_when_converged(sc) == "brain.converged"
    assert roles.component(sc, roles.PLANT).name == "rig" and roles.plant_drawing(sc)[0].l == 0.238


OFF_BOARD = dict(xe0=0.10, ye0=0.28, theta_e0=0.0, xb0=0.12, yb0=-0.02)  # ball 3 cm from the edge
NARROW = 0.13  # m, board half-width


def test_the_in_process_loop_and_the_cosimulation_end_alike_when_the_ball_leaves_the_board(fmus, tmp_path):
    ref = reference.run(PlantParams(board_half_width=NARROW), start=OFF_BOARD, t_stop=5.0)
    assert ref.stopped and "left the board" in ref.stopped
    sc = paper_system(fmus, plant=dict(board_half_width=NARROW, **OFF_BOARD))
    with pytest.raises(MasterError, match="ball left the board during this step") as err:
        simulate(sc.components, sc.connections, stop_time=5.0, step=1e-3, order=sc.order, csv=tmp_path / "off.csv")
    rows = read_csv(str(tmp_path / "off.partial.csv"))
    tr = ref.trajectory
    assert len(rows) == len(tr.data) and rows["time"][-1] == tr["time"][-1]
    for name in ("xb", "yb", "xe", "ye", "theta_e", "q1", "q2", "q3"):
        assert np.array_equal(rows[f"plant.{name}"], tr[name]), name
    t_fail = float(str(err.value).split("at t = ")[1].split(" s")[0])
    assert math.isclose(t_fail, tr["time"][-1], abs_tol=1e-12)


def test_a_run_that_stops_before_it_settles_says_so_not_nan(fmus, tmp_path):
    sc = paper_system(fmus)
    lines = runs.run_and_summarise(sc, sc.options(stop_time=2.0, csv=tmp_path / "short.csv")).summary.lines()
    assert not any("nan" in line for line in lines), lines
    assert "did not settle" in lines[4] and "to 1e-6: never" in lines[1]
    assert lines[-1].startswith("ball orientation:") and lines[-1].endswith("(not controlled: orientation_mode 0)")


def test_an_orientation_run_that_stops_before_it_converges_says_never(fmus, tmp_path):
    sc = paper_system(fmus, controller=dict(orientation_mode=2, q_goal_x=1.0))
    lines = runs.run_and_summarise(sc, sc.options(stop_time=2.0, csv=tmp_path / "short.csv")).summary.lines()
    assert not any("nan" in line for line in lines), lines
    assert lines[-1].startswith("ball orientation:") and lines[-1].endswith("converged from: never (not to the end)")


def test_a_resumed_runs_summary_is_the_whole_runs(fmus, tmp_path):
    sc, ck = paper_system(fmus), tmp_path / "ck.json"
    one_go = runs.run_and_summarise(sc, sc.options(stop_time=12.0, csv=tmp_path / "whole.csv"))
    # the first part ends before the controller settles
    runs.run_and_summarise(sc, sc.options(stop_time=6.0, csv=tmp_path / "a.csv", checkpoint=ck))
    resumed = runs.run_and_summarise(sc, sc.options(stop_time=12.0, csv=tmp_path / "b.csv", resume=ck))
    assert resumed.whole_run and resumed.summary.differences(one_go.summary) == []
    runs.stats_path(ck).unlink()  # without the summary beside the checkpoint: this part's only
    part = runs.run_and_summarise(sc, sc.options(stop_time=12.0, csv=tmp_path / "d.csv", resume=ck))
    assert not part.whole_run and part.summary.min_margin > one_go.summary.min_margin
    assert part.partial == f"{runs.stats_path(tmp_path / 'ck.json')} was not found"


def _simulate(tmp_path, seed, *args):
    """`ballplate simulate` (paper case, no plot) in a process of its own with this PYTHONHASHSEED."""
    proc = subprocess.run(
        [sys.executable, "-m", "ballplate", "simulate", "--no-plot", "--build-dir", str(tmp_path / "build"), *args],
        capture_output=True,
        text=True,
        timeout=600,
        env=dict(os.environ, PYTHONHASHSEED=seed),
    )
    assert proc.returncode in (0, 3), proc.stderr[-2000:]
    return proc.stdout


def test_a_run_checkpointed_and_resumed_in_other_processes_writes_the_same_bytes_and_summary(fmus, tmp_path):
    """Seeds 0, 2 and 5 give three processes whose set and dict orders differ: the first 6 s with a
    checkpoint in one, the rest resumed in another, the whole 12 s in a third."""
    shutil.copytree(Path(fmus["BallPlatePlant"]).parent, tmp_path / "build")
    whole = _simulate(tmp_path, "0", "--stop-time", "12", "--out", str(tmp_path / "whole.csv"))
    _simulate(tmp_path, "2", "--stop-time", "6", "--out", str(tmp_path / "a.csv"), "--checkpoint", str(tmp_path / "ck"))
    resumed = _simulate(
        tmp_path, "5", "--stop-time", "12", "--out", str(tmp_path / "b.csv"), "--resume", str(tmp_path / "ck")
    )
    a, b = (tmp_path / "a.csv").read_bytes(), (tmp_path / "b.csv").read_bytes()
    header, rest = b.split(b"\n", 1)
    assert a.startswith(header + b"\n") and a + rest == (tmp_path / "whole.csv").read_bytes()
    assert "summary of the whole run" in resumed

    def summary(out):  # the summary's lines: after the run's line (and the resume's), before csv:
        lines = [x for x in out.splitlines()[1:] if not x.startswith("summary of the")]
        return lines[: next(i for i, x in enumerate(lines) if x.startswith("csv:"))]

    assert summary(resumed) == summary(whole) and len(summary(whole)) >= 6
