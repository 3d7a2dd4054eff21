"""The plant FMU's orientation and imperfections: state round trips, seeded noise through the master,
ideal defaults."""

import numpy as np
import pytest
from fmpy.util import read_csv

from ballplate.cosim.master import simulate
from ballplate.model import plant, sensor
from helpers.fmu import Slave, replay_from_state, try_step
from helpers.systems import paper_system

SPEEDS = dict(q1_dot=0.8, q2_dot=-0.4, q3_dot=1.5)
TRACKED = (
    "xb",
    "yb",
    "ball_qw",
    "ball_qx",
    "ball_qy",
    "ball_qz",
    "ball_angle",
    "xb_sensed",
    "yb_sensed",
    "ball_qw_sensed",
    "ball_qx_sensed",
    "ball_qy_sensed",
    "ball_qz_sensed",
    "q1_dot_motor",
    "q2_dot_motor",
    "q3_dot_motor",
)
IMPERFECT = dict(
    rolling_ratio=0.49,
    motor_lag=0.01,
    sensor_noise=1e-4,
    sensor_seed=42,
    sensor_delay=2,
    speed_limit_mode=1,
    orientation_noise=0.2,
)


def run_on(slave):
    out = []
    for _ in range(50):
        slave.step()
        out.append(slave.get(*TRACKED))
    return out


def test_rollback_through_the_fmu_state_repeats_quaternion_noise_and_motors_bit_for_bit(fmus):
    s = Slave(fmus["BallPlatePlant"], start=IMPERFECT)
    s.set(**SPEEDS)
    for _ in range(100):
        s.step()
    first, again, restored = replay_from_state(s, fmus["BallPlatePlant"], run_on)
    s.close()
    assert first[-1][2] != 1.0 and first[-1][7] != first[-1][0]  # the ball has turned; the sensor is noisy
    assert again == first
    assert restored == first  # serialized and restored into a fresh instance


def test_the_fmu_is_the_library_plant_and_sensor_step_for_step(fmus):
    params = plant.PlantParams(rolling_ratio=0.49, motor_lag=0.01, speed_limit_mode=plant.SpeedLimitMode.SATURATE)
    ball = sensor.Sensor(sensor.SensorParams(1e-4, 42, 2, orientation_noise=0.2))
    state = plant.initial_state(params, **{k: v for k, v in plant.InitialPose().__dict__.items()})
    s = Slave(fmus["BallPlatePlant"], start=IMPERFECT)
    ball.read(state.xb, state.yb)
    s.set(**SPEEDS)
    try:
        for _ in range(200):
            s.step()
            state = plant.step(params, state, *SPEEDS.values(), 1e-3)
            y = plant.outputs(params, state)
            seen = ball.read(y.xb, y.yb, (y.ball_qw, y.ball_qx, y.ball_qy, y.ball_qz))
            assert s.get(*TRACKED) == [*(getattr(y, n) for n in TRACKED[:7]), *seen, *y[-3:]]
    finally:
        s.close()


def _run(fmus, tmp_path, name, seed, **kw):
    sc = paper_system(
        fmus, plant=dict(sensor_noise=1e-4, sensor_seed=seed), controller=dict(eps_stop=5e-4, eps_restart=2e-3)
    )
    csv = tmp_path / f"{name}.csv"
    simulate(sc.components, sc.connections, step=1e-3, order=sc.order, csv=csv, **{"stop_time": 6.0, **kw})
    return csv


def test_a_noisy_run_is_reproducible_from_its_seed(fmus, tmp_path):
    a, b, c = _run(fmus, tmp_path, "a", 7), _run(fmus, tmp_path, "b", 7), _run(fmus, tmp_path, "c", 8)
    assert a.read_bytes() == b.read_bytes()
    ra, rc = read_csv(str(a)), read_csv(str(c))
    assert not np.array_equal(ra["plant.xb_sensed"], rc["plant.xb_sensed"])
    noise = ra["plant.xb_sensed"] - ra["plant.xb"]
    assert 0.8e-4 < noise.std() < 1.2e-4


def test_a_noisy_run_survives_checkpoint_and_resume_bit_for_bit(fmus, tmp_path):
    full = _run(fmus, tmp_path, "full", 7)
    part1 = _run(fmus, tmp_path, "p1", 7, stop_time=2.345, checkpoint=tmp_path / "k.json")
    part2 = _run(fmus, tmp_path, "p2", 7, resume=tmp_path / "k.json")
    p2 = part2.read_bytes()
    assert part1.read_bytes() + p2[p2.index(b"\n") + 1 :] == full.read_bytes()


def test_every_imperfection_set_to_its_ideal_value_changes_no_byte_of_the_paper_case(fmus, tmp_path):
    ideal = dict(
        rolling_ratio=0.5,
        motor_lag=0.0,
        sensor_noise=0.0,
        sensor_seed=99,
        sensor_delay=0,
        speed_limit_mode=1,
        ball_radius=0.02,
    )
    runs = []
    for name, starts in (("default", {}), ("ideal", dict(plant=ideal, controller=dict(motor_lag=0.0)))):
        sc = paper_system(fmus, **starts)
        simulate(sc.components, sc.connections, stop_time=12.0, step=1e-3, order=sc.order, csv=tmp_path / f"{name}.csv")
        runs.append((tmp_path / f"{name}.csv").read_bytes())
    assert runs[0] == runs[1]
    r = read_csv(str(tmp_path / "default.csv"))
    assert np.array_equal(r["plant.xb_sensed"], r["plant.xb"]) and r["controller.converged"][-1]


@pytest.mark.parametrize(
    "name, value",
    [
        ("rolling_ratio", 1.5),
        ("motor_lag", -1.0),
        ("sensor_noise", -1e-3),
        ("sensor_delay", -2),
        ("speed_limit_mode", 3),
        ("ball_radius", 0.0),
    ],
)
def test_an_imperfection_out_of_range_refuses_the_step_naming_it(fmus, name, value):
    messages = []
    s = Slave(
        fmus["BallPlatePlant"], start={name: value}, logging=True, logger=lambda record: messages.append(record[1])
    )
    try:
        status = try_step(s)
    finally:
        s.close()
    assert status != "ok" and any(name in m for m in messages), messages


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_controller_told_the_motor_lag_lands_the_paper_case_in_either_master(fmus, algorithm):
    # Jacobi: the command acts one step late; the controller detects it and predicts the rest state
    sc = paper_system(fmus, plant=dict(motor_lag=0.01), controller=dict(motor_lag=0.01))
    r = simulate(
        sc.components,
        sc.connections,
        stop_time=12.0,
        step=1e-3,
        order=sc.order,
        algorithm=algorithm,
        stop_when="controller.converged",
        stop_after=0.5,
    )
    chi = np.sqrt(
        r["plant.xb"] ** 2
        + r["plant.yb"] ** 2
        + r["plant.xe"] ** 2
        + (r["plant.ye"] - 0.35) ** 2
        + r["plant.theta_e"] ** 2
    )
    assert r["controller.converged"][-1] and r["controller.restarts"][-1] == 0
    assert chi[-1] <= 1e-6 and r["controller.delay"][-1] == (1 if algorithm == "jacobi" else 0)
