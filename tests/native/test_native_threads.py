"""The native plant where no Python is, in cs_host (analysis/hosts/, a plain C master): run there it is
the pythonfmu plant to the bit; on a thread of a 64 KiB stack, and as 8 instances in 8 threads of one
process at once, each run gives the bits of the run alone (no shared state between instances, no
stack frame a small stack cannot hold); helgrind finds no data race among the 8 threads."""

from __future__ import annotations

import subprocess

import pytest

from ballplate.analysis import hosts
from helpers.valgrind import VALGRIND

STOP = 5.0  # s: the held speeds below keep the ball on the board and the pantograph away from its edges
STACK = 64 * 1024
# the imperfections on (noise from a seed, latency, the motors' lag, slip), the joint speeds held
STARTS = dict(
    sensor_noise=1e-4, sensor_seed=11, sensor_delay=3, orientation_noise=0.5, motor_lag=0.02, rolling_ratio=0.45,
    q1_dot=0.2, q2_dot=0.2, q3_dot=3.0,
)  # fmt: skip


@pytest.fixture(scope="module")
def host(c_toolchain, tmp_path_factory):
    return hosts.compile_host(tmp_path_factory.mktemp("host") / "cs_host")


@pytest.fixture(scope="module")
def plans(plants, tmp_path_factory) -> dict[str, hosts.HostRun]:
    """kind -> cs_host's run of that plant alone, from STARTS for STOP s, every Real output recorded."""
    out = {}
    for kind, fmu in plants.items():
        unit = hosts.extract(fmu, tmp_path_factory.mktemp(kind), "plant")
        record = [
            f"plant.{n}" for n, (_, t, causality) in unit.variables.items() if t == "Real" and causality == "output"
        ]
        out[kind] = hosts.HostRun([unit], {"plant": STARTS}, (), tuple(record), 1e-3, STOP)
    return out


@pytest.fixture(scope="module")
def alone(host, plans) -> list[list[float]]:
    """The native plant's run on the host's main thread: its rows."""
    (rows,), _ = hosts.run(host, plans["native"])
    return rows


def test_the_native_plant_in_the_c_host_is_the_pythonfmu_plant_in_it(host, plans, alone):
    (python,), _ = hosts.run(host, plans["pythonfmu"])
    assert len(alone) == round(STOP / 1e-3) + 1 and len(alone[0]) == 1 + len(plans["native"].record) == 26
    assert alone == python


def test_the_run_moves_the_plant_and_reads_it_with_noise(plans, alone):
    # else the runs compared would be of a plant at rest
    names = ["time", *(r.split(".", 1)[1] for r in plans["native"].record)]
    first, last = (dict(zip(names, row)) for row in (alone[0], alone[-1]))
    assert last["xe"] != first["xe"] and last["ball_angle"] > 0.1
    assert last["xb_sensed"] != last["xb"]


@pytest.mark.parametrize(
    "threads, stack",
    [(0, STACK), (8, 0), (8, STACK)],
    ids=["one thread of a 64 KiB stack", "8 threads", "8 threads of a 64 KiB stack"],
)
def test_each_threads_run_gives_the_bits_of_the_run_alone(host, plans, alone, threads, stack):
    runs, _ = hosts.run(host, plans["native"], threads=threads, stack=stack)
    assert len(runs) == max(threads, 1)
    for k, rows in enumerate(runs):
        assert rows == alone, f"thread {k}"


@pytest.mark.skipif(VALGRIND is None, reason="valgrind is not installed")
def test_helgrind_finds_no_data_race_among_8_threads(host, plans, tmp_path):
    plan = plans["native"]
    short = hosts.HostRun(plan.units, plan.starts, (), plan.record[:2], plan.step, 0.2)
    cmd = [VALGRIND, "--tool=helgrind", "--error-limit=no", str(host), *short.arguments()]
    proc = subprocess.run([*cmd, "--out", str(tmp_path / "rows"), "--threads", "8"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in proc.stderr, proc.stderr[-3000:]
    assert len(list(tmp_path.glob("rows.*"))) == 8
