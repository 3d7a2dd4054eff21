"""Plant step (ZOH joint speeds): accuracy, pose, board edge, singularity."""

import math

import numpy as np
import pytest

from ballplate.model import plant
from ballplate.model.pantograph import KinematicsError, SingularityError, forward
from ballplate.model.plant import PlantParams, PlantState
from helpers.odes import tight_reference

P = PlantParams()


def random_cases(n, seed=5):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        s0 = plant.initial_state(
            P,
            xe0=rng.uniform(-0.1, 0.1),
            ye0=rng.uniform(0.25, 0.45),
            theta_e0=rng.uniform(-1, 1),
            xb0=rng.uniform(-0.05, 0.05),
            yb0=rng.uniform(-0.05, 0.05),
        )
        yield s0, rng.uniform(-3, 3, size=3)


def test_one_step_of_1ms_is_within_1e10_m_of_a_tight_ode_solution():
    for s0, qdot in random_cases(20):
        s1 = plant.step(P, s0, *qdot, 1e-3)
        ref = tight_reference(s0, qdot, 1e-3)
        assert abs(s1.xb - ref[3]) < 1e-10 and abs(s1.yb - ref[4]) < 1e-10
        np.testing.assert_allclose([s1.q1, s1.q2, s1.q3], ref[:3], atol=1e-14)


def test_a_long_step_is_as_accurate_as_short_ones():
    for s0, qdot in random_cases(5, seed=6):
        qdot = qdot / 10
        s1 = plant.step(P, s0, *qdot, 0.1)
        ref = tight_reference(s0, qdot, 0.1)
        assert abs(s1.xb - ref[3]) < 1e-10 and abs(s1.yb - ref[4]) < 1e-10


def test_a_full_substep_with_fast_joints_is_within_1e12_m():
    for s0, qdot in random_cases(5, seed=7):
        s1 = plant.step(P, s0, *(3 * qdot), plant.MAX_SUBSTEP)  # joints up to 9 rad/s
        ref = tight_reference(s0, 3 * qdot, plant.MAX_SUBSTEP)
        assert abs(s1.xb - ref[3]) < 1e-12 and abs(s1.yb - ref[4]) < 1e-12


def test_initial_state_puts_board_and_ball_where_asked():
    s = plant.initial_state(P, xe0=0.1, ye0=0.28, theta_e0=0.3, xb0=0.03, yb0=-0.02)
    y = plant.outputs(P, s)
    assert abs(y.xe - 0.1) < 1e-14 and abs(y.ye - 0.28) < 1e-14
    assert abs(y.theta_e - 0.3) < 1e-14
    assert (y.xb, y.yb) == (0.03, -0.02)
    assert abs(y.x_ball - 0.13) < 1e-14 and abs(y.y_ball - 0.26) < 1e-14


def test_theta_e_is_phi1_plus_q3():
    s = PlantState(2.0, 1.0, 0.25, 0.0, 0.0)
    assert plant.outputs(P, s).theta_e == forward(P.geometry, 2.0, 1.0).phi1 + 0.25


def test_ball_off_the_board_is_reported_in_board_axes():
    # 0.14 m along the world x axis: on a board turned by 45 deg it is 0.099 m along both board axes
    s = plant.initial_state(P, xe0=0.0, ye0=0.35, theta_e0=0.0, xb0=0.16, yb0=0.0)
    assert not plant.outputs(P, s).on_board
    s = plant.initial_state(P, xe0=0.0, ye0=0.35, theta_e0=math.pi / 4, xb0=0.16, yb0=0.0)
    assert plant.outputs(P, s).on_board


def test_a_step_into_a_singularity_is_refused_and_does_not_advance():
    s0 = plant.initial_state(P, xe0=0.0, ye0=0.40, theta_e0=0.0, xb0=0.0, yb0=0.0)
    # open both arms until they stretch: E moves up toward the edge of the workspace
    y = plant.outputs(P, s0)
    with pytest.raises((SingularityError, KinematicsError)):
        plant.step(P, s0, -1.0, 1.0, 0.0, 1.0)
    assert plant.outputs(P, s0) == y


def test_unreachable_initial_pose_is_a_clear_error():
    with pytest.raises(KinematicsError, match="out of reach"):
        plant.initial_state(P, xe0=0.0, ye0=0.6, theta_e0=0.0, xb0=0.0, yb0=0.0)


@pytest.mark.parametrize(
    "kwargs", [dict(board_half_width=0.0), dict(board_half_width=math.inf), dict(margin_limit=1.5)]
)
def test_bad_plant_parameters_are_rejected(kwargs):
    with pytest.raises(ValueError):
        PlantParams(**kwargs)
