"""Orientation control through the FMUs: the same runs as the library's, the paper CSV untouched in
position mode, the FMU state in the middle of a loop, Jacobi masters and the FMI 3.0 pair."""

import math
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from ballplate.cosim.master import simulate
from ballplate.fmu.build import fmu_kind
from ballplate.model import orientation, reference
from ballplate.model.contract import OrientationMode, goal_fields
from ballplate.model.timestate import LOOP, ControllerParams
from helpers.fmu import Slave
from helpers.systems import paper_system

GOAL = tuple(orientation.normalised((0.3, -0.5, 0.7, 0.2)))
ORIENT = dict(orientation_mode=2, **{f"q_goal_{c}": v for c, v in zip("wxyz", GOAL)})
PLANT_COLUMNS = ("q1", "q2", "q3", "xe", "ye", "theta_e", "xb", "yb", "ball_qw", "ball_qx", "ball_qy", "ball_qz")


def run(fmus, stop_time=12.0, algorithm="gauss-seidel", csv=None, **starts):
    sc = paper_system(fmus, **starts)
    return simulate(
        sc.components, sc.connections, stop_time=stop_time, step=1e-3, order=sc.order, algorithm=algorithm, csv=csv
    )


@pytest.fixture(scope="module")
def orientation_run(fmus):
    return run(fmus, controller=ORIENT)


def final_error(r, prefix="plant."):
    q = tuple(float(r[f"{prefix}ball_q{c}"][-1]) for c in "wxyz")
    return math.degrees(orientation.angle_between(q, GOAL))


def test_the_fmus_bring_the_ball_to_the_goal_orientation_and_say_converged(orientation_run):
    r = orientation_run
    assert r["controller.converged"][-1] == 1
    assert final_error(r) <= 0.1 and r["controller.orientation_error"][-1] <= 0.1
    assert r["controller.chi_norm"][-1] <= 1e-6
    assert np.any(r["controller.phase"] == LOOP)


def test_the_fmus_fly_the_library_loop_to_the_last_bit(orientation_run):
    ref = reference.run(
        controller_params=ControllerParams(orientation_mode=OrientationMode.ATTITUDE, **goal_fields(GOAL)), t_stop=12.0
    ).trajectory
    for name in PLANT_COLUMNS:
        assert np.array_equal(orientation_run[f"plant.{name}"], ref[name]), name
    for name in ("q1_dot", "q2_dot", "q3_dot", "phase", "orientation_error"):
        assert np.array_equal(orientation_run[f"controller.{name}"][1:], ref[name][:-1]), name


def test_in_position_mode_the_paper_csv_is_the_same_byte_for_byte_whatever_the_orientation_settings(fmus, tmp_path):
    """The built-in paper scenario (quaternions connected, orientation_mode 0) against one with another
    goal orientation, tolerance and averaging: every column but the error outputs is the same text."""
    a, b = tmp_path / "paper.csv", tmp_path / "other.csv"
    run(fmus, stop_time=10.0, csv=a)
    run(
        fmus,
        stop_time=10.0,
        csv=b,
        controller=dict(
            orientation_tol=3.0, orientation_samples=5, **{k: v for k, v in ORIENT.items() if k != "orientation_mode"}
        ),
    )
    rows_a, rows_b = (p.read_text().splitlines() for p in (a, b))
    head = rows_a[0].split(",")
    keep = [i for i, c in enumerate(head) if c not in ('"controller.orientation_error"', '"controller.tilt_error"')]
    assert len(keep) == len(head) - 2 and rows_a[0] == rows_b[0] and len(rows_a) == len(rows_b) == 10002
    assert all([ra.split(",")[i] for i in keep] == [rb.split(",")[i] for i in keep] for ra, rb in zip(rows_a, rows_b))


def test_the_controller_fmu_state_saved_in_the_middle_of_a_loop_goes_on_exactly_as_the_original(fmus, orientation_run):
    """Drive the controller FMU with the recorded plant outputs; save its state half way through the
    first loop, go on, restore, go on again: the commands are the same."""
    r = orientation_run
    looping = np.nonzero(r["controller.phase"] == LOOP)[0]
    mid = int(looping[len(looping) // 2])
    inputs = {
        n: r[f"plant.{s}"]
        for n, s in (
            ("xb", "xb_sensed"),
            ("yb", "yb_sensed"),
            ("xe", "xe"),
            ("ye", "ye"),
            ("theta_e", "theta_e"),
            ("q1", "q1"),
            ("q2", "q2"),
            *((f"ball_q{c}", f"ball_q{c}_sensed") for c in "wxyz"),
        )
    }
    ctrl = Slave(fmus["TimeStateController"], start=ORIENT)
    for k in range(mid):
        ctrl.set(**{n: v[k] for n, v in inputs.items()})
        ctrl.step()
    state, t_saved = ctrl.get_state(), ctrl.t

    def go_on():
        out = []
        for k in range(mid, mid + 200):
            ctrl.set(**{n: v[k] for n, v in inputs.items()})
            ctrl.step()
            out.append(ctrl.get("q1_dot", "q2_dot", "q3_dot", "phase"))
        return out

    first = go_on()
    ctrl.set_state(state)
    ctrl.t = t_saved
    assert go_on() == first
    assert [row[3] for row in first[:10]] == [LOOP] * 10
    assert np.allclose(
        [row[:3] for row in first],
        np.column_stack([r[f"controller.{n}"][mid + 1 : mid + 201] for n in ("q1_dot", "q2_dot", "q3_dot")]),
        rtol=0,
        atol=0,
    )


def test_a_jacobi_master_reaches_the_goal_orientation_too(fmus):
    r = run(fmus, stop_time=14.0, algorithm="jacobi", controller=ORIENT)
    assert r["controller.converged"][-1] == 1 and final_error(r) <= 0.1 and r["controller.delay"][-1] == 1


def test_the_fmi3_pair_reaches_the_goal_orientation_as_the_fmi2_pair_does(fmus3, orientation_run):
    sc = paper_system(fmus3, controller=ORIENT)
    r = simulate(sc.components, sc.connections, stop_time=12.0, step=1e-3, order=sc.order)
    assert r["controller.converged"][-1] == 1
    for i, c in enumerate("wxyz", start=1):
        assert np.array_equal(r[f"plant.ball_q[{i}]"], orientation_run[f"plant.ball_q{c}"])


def _build_dir_of(fmus) -> list[str]:
    """The command line's options that run `fmus`: its build folder (the pythonfmu kind's; the native
    FMUs are in its native/ folder, and --build-dir on that folder would build pythonfmu FMUs there)."""
    plant = Path(fmus["BallPlatePlant"])
    if fmu_kind(plant) == "native":
        return ["--build-dir", str(plant.parent.parent), "--native"]
    return ["--build-dir", str(plant.parent)]


def simulate_unconnected(fmus, tmp_path, *args) -> subprocess.CompletedProcess:
    """`ballplate simulate` on the paper scenario without its four links to the controller's ball_q*
    inputs (so they keep their start values, 1, 0, 0, 0)."""
    text = resources.files("ballplate.analysis").joinpath("scenarios", "paper.toml").read_text()
    kept = [line for line in text.splitlines() if "-> controller.ball_q" not in line]
    assert len(kept) == len(text.splitlines()) - 4
    toml = tmp_path / "unconnected.toml"
    toml.write_text("\n".join(kept))
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "ballplate",
            "simulate",
            str(toml),
            "--no-plot",
            "--out",
            str(tmp_path / "out.csv"),
            *_build_dir_of(fmus),
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_an_orientation_mode_on_unconnected_quaternion_inputs_exits_non_zero_with_one_error(fmus, tmp_path):
    proc = simulate_unconnected(fmus, tmp_path, "--set", "controller.orientation_mode=2")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "error" in line]
    assert errors[0].startswith("ballplate simulate: error:") and "Traceback" not in proc.stderr
    assert "ball_qw..ball_qz" in proc.stderr and "have not changed since the first step" in proc.stderr
    assert "converged: yes" not in proc.stdout


def test_position_mode_runs_on_unconnected_quaternion_inputs_as_on_connected_ones(fmus, tmp_path):
    proc = simulate_unconnected(fmus, tmp_path, "--stop-time", "12")
    assert proc.returncode == 0 and "converged: yes" in proc.stdout, proc.stdout + proc.stderr
