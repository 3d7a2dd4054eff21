"""The native plant refuses what the pythonfmu plant refuses, as it refuses it: each script of FMI calls
below (a bad parameter, a bad input, the ball off the board, a singularity, a speed beyond the limit,
the workspace's edge, a bad step, a call in the wrong mode, the wrong type) gives, call for call,
the same answer (the FMI status, the values got, exact) and the same logged messages (status and
text) on a fresh instance of either kind."""

from __future__ import annotations

import math

import pytest

from helpers import fmi_calls as fc

NAN, INF = math.nan, math.inf
EDGE = dict(xb0=0.14)  # the ball near the board's edge: moving the board soon leaves it behind


def moving(speeds: dict[str, float], steps: int = 2000, starts: dict | None = None, after: tuple = ()) -> list[tuple]:
    """Initialise (with starts), hold the joint speeds, step until a step is refused (at most
    `steps`), then the operations `after`."""
    sets = [("set", name, value) for name, value in (starts or {}).items()]
    held = [("set", name, value) for name, value in speeds.items()]
    return [*fc.init(), *sets, ("exit",), *held, ("steps", steps), *after]


# name -> (the script, a text the pythonfmu plant's refusal logs: what the case is about)
REFUSALS = {
    # bad parameters: logged at exitInitializationMode, every step refused with the message
    "l not positive": (fc.with_parameters(l=0.0), "invalid parameters: l = 0.0 m: must be finite and > 0"),
    "d negative": (fc.with_parameters(d=-0.01), "d = -0.01 m: must be finite and >= 0"),
    "d beyond 2 l": (fc.with_parameters(d=1.0), "d = 1.0 m: must be finite, 0 <= d < 2 l = 0.476 m"),
    "two bad parameters, the first named": (fc.with_parameters(l=-1.0, d=-1.0), "(l = -1.0 m: must be finite"),
    "board half-width negative": (fc.with_parameters(board_half_width=-0.1), "board_half_width = -0.1 m"),
    "max_joint_speed zero": (fc.with_parameters(max_joint_speed=0.0), "max_joint_speed = 0.0 rad/s"),
    "speed_limit_mode 3": (fc.with_parameters(speed_limit_mode=3), "must be 0 (refuse) or 1 (saturate)"),
    "ball_radius zero": (fc.with_parameters(ball_radius=0.0), "ball_radius = 0.0 m"),
    "rolling_ratio above 1": (fc.with_parameters(rolling_ratio=1.5), "rolling_ratio = 1.5: must be in (0, 1]"),
    "motor_lag negative": (fc.with_parameters(motor_lag=-1.0), "motor_lag = -1.0 s: must be in [0, 10]"),
    "sensor_noise negative": (fc.with_parameters(sensor_noise=-1e-3), "sensor_noise = -0.001 m"),
    "sensor_noise nan": (fc.with_parameters(sensor_noise=NAN), "sensor_noise = nan m"),
    "sensor_seed negative": (fc.with_parameters(sensor_seed=-1), "sensor_seed = -1: must be in [0, 2^63)"),
    "sensor_delay negative": (fc.with_parameters(sensor_delay=-2), "sensor_delay = -2: must be a whole number"),
    "sensor_delay 1001": (fc.with_parameters(sensor_delay=1001), "sensor_delay = 1001"),
    "orientation_noise above 10": (fc.with_parameters(orientation_noise=11.0), "orientation_noise = 11.0 deg"),
    "theta_e0 infinite": (fc.with_parameters(theta_e0=INF), "theta_e0 = inf: must be finite"),
    "xb0 nan": (fc.with_parameters(xb0=NAN), "xb0 = nan: must be finite"),
    "start out of reach": (fc.with_parameters(xe0=1.0), "is out of reach of the arm rooted at (0.0, 0) m"),
    "start at a singularity": (fc.with_parameters(xe0=0.025, ye0=0.0), "invalid parameters: pantograph singularity"),
    "a parameter set after initialisation": (
        [*fc.init(), ("exit",), ("set", "d", 0.06), ("step",), ("get", "q1")],
        "d is a fixed parameter and cannot be set after initialisation; value 0.06 ignored",
    ),
    # bad inputs
    "input nan": ([*fc.init(), ("exit",), ("set", "q1_dot", NAN), ("step",)], "input q1_dot = nan: must be finite"),
    "input infinite": ([*fc.init(), ("exit",), ("set", "q2_dot", INF), ("step",)], "input q2_dot = inf"),
    "input nan, saturating": (
        [*fc.init(), ("set", "speed_limit_mode", 1), ("exit",), ("set", "q3_dot", NAN), ("step",)],
        "input q3_dot = nan: must be finite",
    ),
    # the ball off the board
    "ball starts off the board": (fc.with_parameters(xb0=0.2), "the ball has left the board (ball at (0.2, -0.02) m"),
    "ball rolls off the board": (
        moving(dict(q1_dot=1.0, q2_dot=1.0), starts=EDGE, after=(("get", "xb"), ("get", "on_board"), ("step",))),
        "the ball left the board during this step (ball at (0.1517, -0.01716) m from E",
    ),
    "ball off the board, read by the sensor": (
        moving(dict(q1_dot=1.0, q2_dot=1.0), starts=dict(EDGE, sensor_delay=2), after=(("get", "xb_sensed"),)),
        "the ball left the board during this step",
    ),
    # a singularity and the workspace's edge reached
    "driven into a singularity": (
        moving(dict(q1_dot=-2.0, q2_dot=2.0), after=(("get", "singularity_margin"), ("step",))),
        "pantograph singularity at E = (0.109497, 0.463235) m: serial_1 = 0.000473",
    ),
    "driven to the workspace's edge": (
        moving(dict(q1_dot=1.0, q2_dot=-1.0), starts=EDGE, after=(("get", "q1"), ("step",))),
        "the distal links cannot meet (elbows 0.47603057361322215 m apart",
    ),
    # the speed limit
    "speed beyond the limit": (
        [*fc.init(), ("exit",), ("set", "q1_dot", 60.0), ("step",)],
        "q1_dot = 60.0 rad/s: must be within +/-50 rad/s (max_joint_speed, speed_limit_mode 'refuse')",
    ),
    "speed beyond the limit, negative; the state stays": (
        [*fc.init(), ("exit",), ("set", "q3_dot", -50.5), ("step",), ("get", "q3"), ("get", "q3_dot_motor")],
        "q3_dot = -50.5 rad/s",
    ),
    "speed beyond a lower limit": (
        [*fc.init(), ("set", "max_joint_speed", 1.0), ("exit",), ("set", "q2_dot", 1.5), ("step",)],
        "q2_dot = 1.5 rad/s: must be within +/-1 rad/s",
    ),
    # the step's arguments and the mode
    "step size zero": ([*fc.init(), ("exit",), ("step", 0.0)], "communicationStepSize = 0.0 s: must be finite and > 0"),
    "step size negative": ([*fc.init(), ("exit",), ("step", -1e-3)], "communicationStepSize = -0.001 s"),
    "step size nan": ([*fc.init(), ("exit",), ("step", NAN)], "communicationStepSize = nan s"),
    "step from the wrong time": (
        [*fc.init(), ("exit",), ("step", 1e-3, 0.5)],
        "currentCommunicationPoint = 0.5 s is not where the last step ended (0.0 s)",
    ),
    "step before initialisation": ([("step",)], "doStep called in state 'instantiated'"),
    "step after terminate": (
        [*fc.init(), ("exit",), ("step",), ("raw", "terminate"), ("step",), ("raw", "terminate")],
        "doStep called in state 'terminated'",
    ),
    "enterInitializationMode twice": (
        [*fc.init(), ("raw", "enterInitializationMode")],
        "fmi2EnterInitializationMode called in state 'initialization': allowed only in state 'instantiated'",
    ),
    "setupExperiment while stepping": (
        [*fc.init(), ("exit",), ("raw", "setupExperiment", None, 0.0)],
        "fmi2SetupExperiment called in state 'stepping'",
    ),
    # variables that are not there, or not of the type asked for, or not settable
    "an unknown value reference": (
        [*fc.init(), ("exit",), ("raw", "setReal", [999], [1.0]), ("raw", "getReal", [999])],
        "fmi2SetReal: value reference 999 is not a variable of this FMU; value 1.0 ignored",
    ),
    "Real on an Integer": (
        [*fc.init(), ("raw", "setReal", [4], [1.0]), ("raw", "getReal", [4])],
        "fmi2SetReal on speed_limit_mode (value reference 4), which is Integer: wrong type",
    ),
    "Integer and Boolean on a Real": (
        [*fc.init(), ("raw", "setInteger", [0], [1]), ("raw", "getInteger", [0]), ("raw", "getBoolean", [0])],
        "fmi2GetBoolean on l (value reference 0, Real): wrong type; False returned for each",
    ),
    "an output set": (
        [*fc.init(), ("exit",), ("raw", "setReal", [26], [0.5]), ("raw", "setBoolean", [30], [False]), ("get", "xb")],
        "on_board is an output and cannot be set; value False ignored",
    ),
    "a String": (
        [*fc.init(), ("raw", "getString", [0]), ("raw", "setString", [0], ["x"])],
        "setString: value references [0]: this FMU has no String variables; ignored",
    ),
    # what the FMU does not support
    "fmi2CancelStep": ([*fc.init(), ("exit",), ("raw", "cancelStep")], "FMI function not supported: fmi2CancelStep"),
    "directional derivatives": (
        [*fc.init(), ("exit",), ("raw", "getDirectionalDerivative", [20], [17], [1.0])],
        "FMI function not supported: fmi2GetDirectionalDerivative",
    ),
}
# scripts whose refusals are logged in no enabled category: nothing logged, the statuses the same
SILENT = {
    "logging off": [("raw", "setDebugLogging", False, []), *fc.with_parameters(d=1.0)],
    "warnings only": [("raw", "setDebugLogging", True, ["logStatusWarning"]), *fc.with_parameters(d=1.0)],
}


@pytest.fixture(scope="module")
def records(plants):
    """(script name, kind) -> fmi_calls.run's record of the script on a fresh instance of that kind."""
    done: dict[tuple[str, str], list[tuple]] = {}

    def get(name: str, kind: str) -> list[tuple]:
        if (name, kind) not in done:
            done[name, kind] = fc.run(plants[kind], {**SILENT, **{k: v for k, (v, _) in REFUSALS.items()}}[name])
        return done[name, kind]

    return get


@pytest.mark.parametrize("name", list(REFUSALS))
def test_the_pythonfmu_plant_refuses_as_the_case_says(records, name):
    # what each case refuses, logged at error level (the case is the refusal it is named after)
    logged = fc.messages(records(name, "pythonfmu"))
    assert any(status >= 2 and REFUSALS[name][1] in text for status, text in logged), logged


@pytest.mark.parametrize("name", list(REFUSALS))
def test_the_native_plant_answers_and_logs_each_call_as_the_pythonfmu_plant(records, name):
    python, native = records(name, "pythonfmu"), records(name, "native")
    assert [op for op, _, _ in native] == [op for op, _, _ in python]
    for (op, want, want_logged), (_, got, got_logged) in zip(python, native):
        assert (got, got_logged) == (want, want_logged), op


@pytest.mark.parametrize("name", list(SILENT))
def test_a_refusal_in_no_enabled_category_is_logged_by_neither_and_refused_by_both(records, name):
    python, native = records(name, "pythonfmu"), records(name, "native")
    assert fc.messages(python) == fc.messages(native) == []
    assert python[-1][1] == native[-1][1] == ("status", 2)  # the step discarded
    assert native == python
