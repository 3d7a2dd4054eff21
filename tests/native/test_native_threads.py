"""The native FMUs where no Python is, in cs_host (analysis/hosts/, a plain C master): run there the
native plant is the pythonfmu plant to the bit, and the native pair (plant and controller, a loop of
the ball flown) the pythonfmu pair in our master; on a thread of a 64 KiB stack, and as 8 instances
(8 pairs) in 8 threads of one process at once, each run gives the bits of the run alone (no shared
state between instances, no stack frame a small stack cannot hold); helgrind finds no data race among
the 8 threads."""

from __future__ import annotations

import dataclasses
import subprocess

import numpy as np
import pytest

from ballplate.analysis import hosts
from ballplate.cosim.master import simulate
from helpers.systems import paper_system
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


# -- the native pair: the controller too ------------------------------------------------------------
GOAL = dict(q_goal_w=0.3, q_goal_x=-0.5, q_goal_y=0.7, q_goal_z=0.2)
PAIR_STARTS = dict(controller=dict(orientation_mode=2, **GOAL))  # a loop planned and flown: its deepest calls
PAIR_STOP = 11.0  # s: converged, the orientation too (test_native_controller.py)
PAIR_RECORD = (
    "plant.xb", "plant.yb", "plant.xe", "plant.theta_e", "plant.ball_qx", "controller.q1_dot", "controller.q3_dot",
    "controller.mu3", "controller.chi_norm", "controller.orientation_error",
)  # fmt: skip


def pair_plan(fmus: dict[str, str], dest) -> hosts.HostRun:
    """cs_host's run of the paper system on `fmus` with PAIR_STARTS for PAIR_STOP s, PAIR_RECORD recorded."""
    sc = dataclasses.replace(paper_system(fmus, **PAIR_STARTS), stop_time=PAIR_STOP)
    return hosts.from_scenario(sc, {c.name: c.fmu for c in sc.components}, dest, PAIR_RECORD)


@pytest.fixture(scope="module")
def pair_alone(host, native_fmus, tmp_path_factory) -> tuple[hosts.HostRun, list[list[float]]]:
    """The native pair's plan in cs_host and its rows on the host's main thread."""
    plan = pair_plan(native_fmus, tmp_path_factory.mktemp("pair"))
    (rows,), _ = hosts.run(host, plan)
    return plan, rows


def test_the_native_pair_in_the_c_host_is_the_pythonfmu_pair_in_our_master(pair_alone, fmus):
    _, rows = pair_alone
    sc = paper_system(fmus, **PAIR_STARTS)
    ours = simulate(sc.components, sc.connections, stop_time=PAIR_STOP, step=1e-3, order=sc.order, keep=True)
    got = np.array(rows)
    assert got.shape == (round(PAIR_STOP / 1e-3) + 1, 1 + len(PAIR_RECORD))
    assert np.array_equal(got[:, 0], ours["time"])
    for k, name in enumerate(PAIR_RECORD):
        assert np.array_equal(got[:, k + 1], ours[name]), name
    assert np.any(ours["controller.phase"] == 2) and ours["controller.converged"][-1]  # a loop flown, at the goal


@pytest.mark.parametrize(
    "threads, stack",
    [(0, STACK), (8, 0), (8, STACK)],
    ids=["one thread of a 64 KiB stack", "8 threads", "8 threads of a 64 KiB stack"],
)
def test_each_threads_run_of_the_native_pair_gives_the_bits_of_the_run_alone(host, pair_alone, threads, stack):
    plan, alone = pair_alone
    runs, _ = hosts.run(host, plan, threads=threads, stack=stack)
    assert len(runs) == max(threads, 1)
    for k, rows in enumerate(runs):
        assert rows == alone, f"thread {k}"


@pytest.mark.skipif(VALGRIND is None, reason="valgrind is not installed")
def test_helgrind_finds_no_data_race_among_8_threads_of_the_native_pair(host, pair_alone, tmp_path):
    plan, _ = pair_alone
    short = hosts.HostRun(plan.units, plan.starts, plan.connections, plan.record[:2], plan.step, 0.05)
    cmd = [VALGRIND, "--tool=helgrind", "--error-limit=no", str(host), *short.arguments()]
    proc = subprocess.run([*cmd, "--out", str(tmp_path / "rows"), "--threads", "8"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in proc.stderr, proc.stderr[-3000:]
    assert len(list(tmp_path.glob("rows.*"))) == 8
