"""The native plant is the pythonfmu plant to the bit: coupled to the pythonfmu controller by our
master, it writes the same CSV bytes as the pythonfmu pair, for the paper case and with each
imperfection, Gauss-Seidel and Jacobi. (The C model's README: the FMUs are compared end to end by
the CSV bytes of whole runs.)"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.util import read_csv

from ballplate.cosim.master import simulate
from helpers.systems import paper_system

NOISY_CONTROLLER = dict(eps_stop=5e-4, eps_restart=2e-3)  # a noisy sensor: the controller's own tolerances
# name -> (start values per instance, algorithm, stop time in s)
CASES = {
    "paper": ({}, "gauss-seidel", 30.0),
    "sensor noise, seeded": (
        dict(plant=dict(sensor_noise=1e-4, sensor_seed=7), controller=NOISY_CONTROLLER),
        "gauss-seidel",
        4.0,
    ),
    "orientation noise": (
        dict(plant=dict(sensor_noise=1e-4, sensor_seed=3, orientation_noise=0.2), controller=NOISY_CONTROLLER),
        "gauss-seidel",
        4.0,
    ),
    "sensor delay": (dict(plant=dict(sensor_delay=3)), "gauss-seidel", 4.0),
    "motor lag": (dict(plant=dict(motor_lag=0.01), controller=dict(motor_lag=0.01)), "gauss-seidel", 4.0),
    "speed limit saturated": (dict(plant=dict(speed_limit_mode=1, max_joint_speed=3.0)), "gauss-seidel", 4.0),
    "rolling ratio": (dict(plant=dict(rolling_ratio=0.45)), "gauss-seidel", 4.0),
    "paper, jacobi": ({}, "jacobi", 12.0),
    "motor lag, jacobi": (dict(plant=dict(motor_lag=0.01), controller=dict(motor_lag=0.01)), "jacobi", 4.0),
}
IMPERFECT = [name for name, (starts, _, _) in CASES.items() if starts]


@pytest.fixture(scope="module")
def csv_bytes(fmus, native_fmus, tmp_path_factory):
    """(case, kind) -> the CSV bytes of the case's run with the plant of that kind ("pythonfmu" or
    "native"; the controller is the pythonfmu one in both), each run once."""
    folder = tmp_path_factory.mktemp("same_bits")
    kinds = {"pythonfmu": fmus, "native": {**fmus, "BallPlatePlant": native_fmus["BallPlatePlant"]}}
    done: dict[tuple[str, str], bytes] = {}

    def get(case: str, kind: str) -> bytes:
        if (case, kind) not in done:
            starts, algorithm, stop = CASES[case]
            sc = paper_system(kinds[kind], **starts)
            csv = folder / f"{len(done)}.csv"
            simulate(
                sc.components, sc.connections, stop_time=stop, step=1e-3, order=sc.order, algorithm=algorithm,
                csv=csv, keep=False,
            )  # fmt: skip
            done[case, kind] = csv.read_bytes()
        return done[case, kind]

    return get


def first_difference(a: bytes, b: bytes) -> str:
    """Where two CSVs first differ: the row, its time and the columns with both values."""
    rows_a, rows_b = a.splitlines(), b.splitlines()
    names = rows_a[0].decode().split(",")
    for i, (x, y) in enumerate(zip(rows_a, rows_b)):
        if x != y:
            xs, ys = x.decode().split(","), y.decode().split(",")
            cells = [f"{n} {u} != {v}" for n, u, v in zip(names, xs, ys) if u != v]
            return f"row {i} (t = {xs[0]}): " + "; ".join(cells[:4])
    return f"{len(rows_a)} rows against {len(rows_b)}"


@pytest.mark.parametrize("case", list(CASES))
def test_the_native_plant_writes_the_pythonfmu_plants_csv_bytes(csv_bytes, case):
    python, native = csv_bytes(case, "pythonfmu"), csv_bytes(case, "native")
    assert native == python, first_difference(python, native)


@pytest.mark.parametrize("case", IMPERFECT)
def test_each_imperfect_case_is_not_the_paper_case(csv_bytes, case):
    # else a case would compare nothing the paper case does not: its rows differ from the paper case's
    # from the start, for the time it runs
    imperfect = csv_bytes(case, "native").splitlines()
    paper = csv_bytes("paper" if CASES[case][1] == "gauss-seidel" else "paper, jacobi", "native").splitlines()
    assert imperfect[0] == paper[0]  # the same columns
    assert imperfect[1:] != paper[1 : len(imperfect)]


def test_the_saturated_case_meets_the_speed_limit(csv_bytes, tmp_path):
    # the controller asks for more than max_joint_speed, the motor delivers exactly the limit
    path = tmp_path / "saturated.csv"
    path.write_bytes(csv_bytes("speed limit saturated", "native"))
    r = read_csv(str(path))
    assert np.abs(r["controller.q3_dot"]).max() > 3.0
    assert np.abs(r["plant.q3_dot_motor"]).max() == 3.0
