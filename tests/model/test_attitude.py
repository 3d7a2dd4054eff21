"""Orientation loops (attitude.py): the closed-form rotation of a loop against the plant's own
quaternion integration, the loop's return of ball and board, and the planner's choice."""

import math

import numpy as np
import pytest

from ballplate.model import attitude, orientation, plant
from ballplate.model.pantograph import forward, inverse
from ballplate.model.plant import PlantParams
from ballplate.model.schedule import Limits

P = PlantParams()
R = P.ball_radius
GOAL = (0.0, 0.35)
LIMITS = Limits()


def random_rotations(n, seed):
    """Seeded rotation vectors with axes uniform on the sphere and angles uniform in [0, pi]."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        axis = rng.normal(size=3)
        out.append(tuple(rng.uniform(0.0, math.pi) * axis / np.linalg.norm(axis)))
    return out


def fly_open_loop(loop, h, start=GOAL):
    """Fly a planned loop in the plant with no feedback: each step the motors go to where the plan
    puts the board (E = E0 + 2 c), theta_e held; the last step back to the start angles."""
    g = P.geometry
    s = plant.initial_state(P, *start, 0.0, 0.0, 0.0)
    q_start, path = (s.q1, s.q2), attitude.sampled(loop, h)
    for k in range(1, len(path)):
        target = q_start if k == len(path) - 1 else inverse(g, start[0] + 2 * path[k][0], start[1] + 2 * path[k][1])
        p0, p1 = forward(g, s.q1, s.q2), forward(g, *target)
        q3_dot = (-(p0.phi1 + s.q3) - (p1.phi1 - p0.phi1)) / h  # theta_e back to 0 at the step's end
        s = plant.step(P, s, (target[0] - s.q1) / h, (target[1] - s.q2) / h, q3_dot, h)
    return s


def rotation_error_deg(s, loop):
    return math.degrees(orientation.angle_between((s.qw, s.qx, s.qy, s.qz), attitude.loop_rotation(loop, R)))


def test_one_circle_of_radius_r_turns_the_ball_by_149_1_deg_about_an_axis_45_deg_from_the_vertical():
    q = orientation.from_rotation_vector(*attitude.circle_rotation(R, 1.0, 1.0, 0.0, 1.0, R))
    axis = np.array(orientation.rotation_vector(q))
    assert math.degrees(np.linalg.norm(axis)) == pytest.approx(360.0 * (math.sqrt(2.0) - 1.0), abs=1e-9)  # 149.1
    assert math.degrees(math.acos(abs(axis[2]) / np.linalg.norm(axis))) == pytest.approx(45.0, abs=1e-9)


def test_a_circle_of_radius_sqrt_3_r_turns_the_ball_back_to_where_it_was():
    q = orientation.from_rotation_vector(*attitude.circle_rotation(math.sqrt(3.0) * R, -1.0, 0.6, 0.8, 1.0, R))
    assert orientation.angle_between(q, orientation.IDENTITY) <= 1e-12


@pytest.mark.parametrize("h", [1e-3, 5e-4])
def test_the_loop_rotation_formula_matches_the_plants_quaternion_integration_to_the_zoh_error(h):
    """Flown in the plant, the loop turns the ball as the closed form says, up to the zero-order hold of
    the motor speeds (the board's path within a step is not the planned one): 2.8e-3 deg at 1 ms measured,
    a quarter of it at half the step."""
    errors = []
    for rotation in random_rotations(4, seed=5):
        loop = attitude.candidates(rotation, R, 0.25, h)[0]
        errors.append(rotation_error_deg(fly_open_loop(loop, h), loop))
    assert max(errors) <= 4e-3 * (h / 1e-3) ** 2


def test_the_zoh_error_of_a_loop_falls_with_the_square_of_the_step():
    loop_1, loop_2 = (attitude.candidates((0.4, -1.9, 0.7), R, 0.25, h)[0] for h in (1e-3, 5e-4))
    e1, e2 = (
        rotation_error_deg(fly_open_loop(loop_1, 1e-3), loop_1),
        rotation_error_deg(fly_open_loop(loop_2, 5e-4), loop_2),
    )
    assert 3.0 <= e1 / e2 <= 5.0


def test_one_loop_returns_ball_board_and_theta_e_to_where_they_started_to_within_the_zoh_error():
    for rotation in random_rotations(3, seed=8):
        s = fly_open_loop(attitude.candidates(rotation, R, 0.25, 1e-3)[0], 1e-3)
        y = plant.outputs(P, s)
        chi = math.sqrt(y.xb**2 + y.yb**2 + (y.xe - GOAL[0]) ** 2 + (y.ye - GOAL[1]) ** 2 + y.theta_e**2)
        assert chi <= 1e-8  # 6e-10 measured: the board angle's wobble within a step turns the offset


@pytest.mark.parametrize(
    "rotation",
    [
        (math.pi, 0.0, 0.0),
        (0.0, 0.0, 2.5),
        (0.0, 0.0, -1e-4),
        (1e-5, -2e-5, 0.0),
        (0.0, 3.1, -0.3),
        *random_rotations(20, seed=3),
    ],
)
def test_the_fastest_candidate_turns_the_ball_by_the_whole_rotation_asked(rotation):
    loop = attitude.candidates(rotation, R, 0.25, 1e-3)[0]
    got = attitude.loop_rotation(loop, R)
    assert orientation.angle_between(got, orientation.from_rotation_vector(*rotation)) <= 1e-12


def test_a_rotation_by_pi_is_one_loop_whose_ball_path_is_at_most_0_27_m():
    loop = attitude.candidates((0.0, math.pi, 0.0), R, 0.25, 1e-3)[0]
    path = np.asarray(attitude.sampled(loop, 1e-3))
    length = np.hypot(*np.diff(path, axis=0).T).sum()
    assert loop.radius == pytest.approx(R * math.sqrt(1.5**2 - 1.0), rel=1e-12)  # 2 pi (sqrt(1 + rho^2) - 1) = pi
    assert length <= 0.27


def test_the_planned_loops_from_the_goal_keep_the_limits_of_the_scheduled_rule():
    for rotation in random_rotations(30, seed=4):
        choice = attitude.plan(rotation, R, P.geometry, LIMITS, GOAL, (0.0, 0.0), 0.0, 0.25, 1e-3)
        assert choice.safe and choice.min_margin >= LIMITS.safe_margin


def test_near_the_workspace_edge_the_planner_takes_a_variant_that_keeps_the_margin():
    """At E = (0, 0.43) the fastest loop for this rotation would take the board out of the safe
    workspace; the planner finds a slower one that keeps the singularity margin."""
    start, rotation = (0.0, 0.43), (-2.5, 0.0, 0.3)
    fastest = attitude.candidates(rotation, R, 0.25, 1e-3)[0]
    unsafe = attitude.check(fastest, P.geometry, LIMITS, start, (0.0, 0.0), 0.0, 1e-3)
    chosen = attitude.plan(rotation, R, P.geometry, LIMITS, start, (0.0, 0.0), 0.0, 0.25, 1e-3)
    assert not unsafe.safe
    assert chosen.safe and chosen.min_margin >= LIMITS.safe_margin and chosen.loop != fastest


def test_a_loop_starts_and_ends_at_rest_and_its_pieces_take_whole_steps():
    loop = attitude.candidates((0.3, 1.2, -0.4), R, 0.25, 1e-3)[0]
    path = np.asarray(attitude.sampled(loop, 1e-3))
    assert all(abs(t / 1e-3 - round(t / 1e-3)) < 1e-9 for t in loop.times)
    assert len(path) == round(loop.duration / 1e-3) + 1
    assert np.abs(path[1] - path[0]).max() < 1e-6 and np.abs(path[-1] - path[-2]).max() < 1e-6  # min-jerk ends
    assert tuple(path[-1]) == (0.0, 0.0)
    assert np.hypot(*np.diff(path, axis=0).T).max() / 1e-3 <= 0.25 + 1e-9  # peak ball speed


def test_a_small_circle_is_flown_in_at_least_the_steps_that_keep_its_zoh_error_small():
    loop = attitude.candidates((0.0, 0.0, 1e-4), R, 0.25, 1e-3)[0]
    assert loop.times[2] / 1e-3 >= attitude.STEPS_PER_TURN * attitude.PEAK
