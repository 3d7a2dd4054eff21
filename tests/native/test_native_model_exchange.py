"""The native plant's Model Exchange interface, FMI 2.0 (beside its co-simulation one, in the same FMU):

- under fmpy's CVode (relative tolerance 1e-10), driven by the joint speeds the controller
  commanded in the paper case, held over each 1 ms step (an input jump at every step), it lands
  where the co-simulated plant does at t = 10 s, to 1e-7 in xb, yb, q1, q2 and q3. fmpy 0.3.32's
  root function sets the inputs of the time it is called at without `after_event`, so the first
  internal step after every input event integrates the pre-event input (the angles then drift by
  about 1e-7 rad in 10 s); the run here corrects that one fmpy function, and a test below shows the
  defect on stock fmpy, so that it fails once fmpy mends it;
- the FMU Compliance Checker's Model Exchange run (-k me) finds no warning and no error, alone and
  driven by the paper case's joint speeds;
- an instance's states, derivatives, event indicators and events behave as docs/fmus.md says:
  the derivatives are plant.derivatives (readable as der(...) too), with no motor lag the motor
  speeds are the applied command after each event, the ball leaving the board ends the simulation
  with the co-simulation step's message, and what only co-simulation can do is refused."""

from __future__ import annotations

import ctypes
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.util import read_csv

from ballplate.cosim.master import simulate
from ballplate.model import plant
from ballplate.model.plant import PlantParams, PlantState
from helpers.checker import CHECKER, needs_checker
from helpers.fmu import _callbacks
from helpers.systems import paper_system

H, STOP = 1e-3, 10.0  # the paper case's step and the time compared at, s
COMPARED = ("xb", "yb", "q1", "q2", "q3")
N_STATES = len(plant.STATE_OUTPUTS)


def paper_case(fmus: dict[str, str], stop: float, folder: Path, **starts: dict) -> np.ndarray:
    """The paper case through our master on these FMUs to `stop` s (start values per instance):
    its CSV (every output, every step)."""
    sc = paper_system(fmus, **starts)
    csv = folder / "paper.csv"
    simulate(sc.components, sc.connections, stop_time=stop, step=H, order=sc.order, csv=csv, keep=False)
    return read_csv(str(csv))


@pytest.fixture(scope="module")
def cosimulated(native_fmus, tmp_path_factory) -> np.ndarray:
    """The paper case co-simulated by the native pair to STOP."""
    return paper_case(native_fmus, STOP, tmp_path_factory.mktemp("me_cs"))


def held_inputs(cs: np.ndarray, stop: float) -> np.ndarray:
    """The joint speeds the plant held over each step, as fmpy input rows: each step's time twice, the
    speed before and after the jump (the CSV's row at t + h shows the command held over [t, t + h])."""
    n = int(round(stop / H))
    u = np.stack([cs[f"controller.q{i}_dot"][1 : n + 1] for i in (1, 2, 3)], axis=1)
    rows = [(0.0, *u[0])]
    for k in range(1, n):
        rows += [(k * H, *u[k - 1]), (k * H, *u[k])]
    rows.append((n * H, *u[n - 1]))
    return np.array(rows, dtype=[("time", float), ("q1_dot", float), ("q2_dot", float), ("q3_dot", float)])


def after_event_root_function(self, t, y, gout, user_data):
    """fmpy.sundials.CVodeSolver.g with the inputs after an event at t (fmpy's own applies those
    before it, so the step after each input event starts on the old input)."""
    from fmpy.sundials import NV_DATA_S

    self.set_time(t)
    self.input.apply(t, after_event=True)
    if not self.discrete:
        self.set_x(NV_DATA_S(y), self.nx)
    self.get_z(gout, self.nz)
    return 0


def run_me(
    fmu: str, cs: np.ndarray, stop: float, mended: bool = True, starts: dict | None = None, output=COMPARED
) -> tuple[np.ndarray, float]:
    """The plant as a Model Exchange FMU (start values `starts`) under CVode on the held inputs to
    `stop`: its outputs every step, and the run's wall time (s); `mended`: with fmpy's root function
    corrected."""
    from fmpy.sundials import CVodeSolver

    started = time.perf_counter()
    with pytest.MonkeyPatch.context() as patch:
        if mended:
            patch.setattr(CVodeSolver, "g", after_event_root_function)
        result = simulate_fmu(
            fmu, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-10, input=held_inputs(cs, stop),
            stop_time=stop, output=list(output), output_interval=H, start_values=starts or {},
        )  # fmt: skip
    return result, time.perf_counter() - started


def at(table: np.ndarray, column: str, t: float) -> float:
    """The last value of a column at time t (a result's rows at an event come twice: the later)."""
    times = table["time"]
    return float(table[column][np.flatnonzero(np.isclose(times, t, rtol=0, atol=1e-9))[-1]])


@pytest.fixture(scope="module")
def me_run(native_fmus, cosimulated) -> tuple[np.ndarray, float]:
    return run_me(native_fmus["BallPlatePlant"], cosimulated, STOP)


@pytest.mark.parametrize("name", COMPARED)
def test_cvode_lands_where_the_cosimulated_plant_does_at_10_s(me_run, cosimulated, name):
    result, seconds = me_run
    difference = at(result, name, STOP) - at(cosimulated, f"plant.{name}", STOP)
    print(f"CVode run of {STOP} s took {seconds:.1f} s; {name} differs by {difference:.2e}")
    assert abs(difference) <= 1e-7


def test_with_a_motor_lag_cvode_lands_where_the_cosimulated_lagging_plant_does(native_fmus, tmp_path):
    # the motor speeds are states that follow the command with T = 10 ms; 2 s of the paper case
    lag, stop, motors = 0.01, 2.0, [f"q{i}_dot_motor" for i in (1, 2, 3)]
    cs = paper_case(native_fmus, stop, tmp_path, plant=dict(motor_lag=lag), controller=dict(motor_lag=lag))
    me, _ = run_me(native_fmus["BallPlatePlant"], cs, stop, starts={"motor_lag": lag}, output=[*COMPARED, *motors])
    for name in (*COMPARED, *motors):
        assert abs(at(me, name, stop) - at(cs, f"plant.{name}", stop)) <= 1e-7, name
    assert abs(at(cs, "plant.q1_dot_motor", stop) - at(cs, "controller.q1_dot", stop)) > 1e-4  # it lags


def test_the_compared_run_moves_the_board_and_the_ball(cosimulated):
    # else landing where the co-simulation does would say little: the board travels, the ball rolls
    q1, xb = cosimulated["plant.q1"], cosimulated["plant.xb"]
    assert np.ptp(q1) > 0.2 and np.ptp(xb) > 0.05


def test_stock_fmpy_starts_each_step_on_the_previous_input(native_fmus, cosimulated):
    # the defect the runs above mend: on stock fmpy the motor angles, whose derivative is the held input
    # alone, are off after 1 s by far more than CVode's tolerance; mended, by round-off
    fmu = native_fmus["BallPlatePlant"]
    stock, mended = (run_me(fmu, cosimulated, 1.0, mended=m)[0] for m in (False, True))
    off = [abs(at(r, "q1", 1.0) - at(cosimulated, "plant.q1", 1.0)) for r in (stock, mended)]
    assert off[0] > 1e-8 and off[1] < 1e-12, off


# -- the FMU Compliance Checker --------------------------------------------------------------------
CLEAN = ("0 warning(s) and error(s)", "0 Warning(s)", "0 Error(s)")


def check_me(fmu: str, cwd: Path, *args: str) -> tuple[subprocess.CompletedProcess, str, str]:
    """The checker's Model Exchange run (forward Euler at 1 ms, 10 s, log level 4) in an empty environment."""
    cwd.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(
        [CHECKER, "-k", "me", "-h", "1e-3", "-s", "10", "-l", "4", "-e", "log.txt", "-o", "out.csv", *args, fmu],
        capture_output=True, text=True, cwd=cwd, env={}, timeout=300,
    )  # fmt: skip
    return proc, (cwd / "log.txt").read_text(), (cwd / "out.csv").read_text()


def checker_inputs(cs: np.ndarray, path: Path) -> Path:
    """The held joint speeds every 10 ms as the checker's input CSV (it interpolates them linearly)."""
    lines = ['"time","q1_dot","q2_dot","q3_dot"']
    for k in range(0, int(round(STOP / H)), 10):
        lines.append(",".join(repr(float(x)) for x in (k * H, *(cs[f"controller.q{i}_dot"][k + 1] for i in (1, 2, 3)))))
    path.write_text("\n".join(lines) + "\n")
    return path


@needs_checker
@pytest.mark.parametrize("driven", [False, True], ids=["alone", "driven"])
def test_the_checkers_model_exchange_run_finds_no_warning_and_no_error(native_fmus, cosimulated, tmp_path, driven):
    args = ("-i", str(checker_inputs(cosimulated, tmp_path / "in.csv"))) if driven else ()
    proc, log, out = check_me(native_fmus["BallPlatePlant"], tmp_path / "run", *args)
    assert proc.returncode == 0 and proc.stderr == "", log
    assert "Model identifier for ModelExchange: BallPlatePlant" in log, log
    assert all(line in log for line in CLEAN) and "Simulation finished successfully at time 10" in log, log
    rows = out.splitlines()
    assert len(rows) > 400 and (len({row.split(",")[4] for row in rows[1:]}) > 100) == driven  # xe moves if driven


# -- one instance, call by call ----------------------------------------------------------------------
class Instance:
    """A Model Exchange instance of the native plant (fmpy's FMU2Model) and the messages it logged."""

    def __init__(self, fmu: str, **starts: float):
        self.md = read_model_description(fmu)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log: list[tuple[int, str]] = []
        self.model = FMU2Model(
            guid=self.md.guid, unzipDirectory=extract(fmu), modelIdentifier="BallPlatePlant", instanceName="me"
        )
        self.model.instantiate(callbacks=_callbacks(self.log.append), loggingOn=True)
        self.model.setupExperiment(startTime=0.0)
        self.model.enterInitializationMode()
        for name, value in starts.items():
            setter = self.model.setInteger if isinstance(value, int) else self.model.setReal
            setter([self.vr[name]], [value])

    def start(self) -> tuple:
        """Out of initialisation, through the first event: newDiscreteStates' answer."""
        self.model.exitInitializationMode()
        return self.model.newDiscreteStates()

    def vector(self, getter: str, n: int = N_STATES) -> list[float]:
        values = (ctypes.c_double * n)()
        getattr(self.model, getter)(values, n)
        return list(values)

    def set_inputs(self, *u: float) -> None:
        self.model.setReal([self.vr[f"q{i}_dot"] for i in (1, 2, 3)], list(u))

    def state(self) -> PlantState:
        return PlantState(*self.vector("getContinuousStates"))

    def free(self) -> None:
        self.model.freeInstance()


@pytest.fixture
def instance(native_fmus):
    made = []

    def make(**starts) -> Instance:
        made.append(Instance(native_fmus["BallPlatePlant"], **starts))
        return made[-1]

    yield make
    for i in made:
        i.free()


def test_the_states_are_the_plants_state_in_its_fields_order(instance):
    me = instance()
    me.start()
    expected = plant.initial_state(PlantParams(), 0.1, 0.28, 0.0, 0.03, -0.02)
    assert me.state() == expected
    assert me.model.getReal([me.vr[name] for name in plant.STATE_OUTPUTS]) == list(expected)


def test_the_nominals_are_plant_nominals_the_ball_offset_on_the_boards_scale(instance):
    me = instance(board_half_width=0.2)
    me.start()
    assert me.vector("getNominalsOfContinuousStates") == list(plant.nominals(PlantParams(board_half_width=0.2)))
    assert me.vector("getNominalsOfContinuousStates")[3:5] == [0.2, 0.2]


def test_the_derivatives_are_plant_derivatives_and_der_variables_show_them(instance):
    me = instance(motor_lag=0.05, rolling_ratio=0.4)
    me.start()
    me.model.enterContinuousTimeMode()
    x = list(me.state())
    x[10:13] = [0.3, -0.2, 1.1]  # the motors' speeds, which lag
    me.model.setContinuousStates((ctypes.c_double * N_STATES)(*x), N_STATES)
    me.set_inputs(1.0, -0.5, 2.0)
    params = PlantParams(motor_lag=0.05, rolling_ratio=0.4)
    expected = list(plant.derivatives(params, PlantState(*x), 1.0, -0.5, 2.0))
    assert me.vector("getDerivatives") == expected
    assert me.model.getReal([me.vr[f"der({name})"] for name in plant.STATE_OUTPUTS]) == expected
    assert expected[10] == (1.0 - 0.3) / 0.05  # dw/dt = (u - w) / T


def test_with_no_lag_an_event_sets_the_motor_speeds_to_the_command_and_the_angles_turn_at_it(instance):
    me = instance(speed_limit_mode=1, max_joint_speed=2.0)
    me.start()
    me.model.enterContinuousTimeMode()
    me.model.enterEventMode()
    me.set_inputs(1.5, -3.0, 0.25)  # q2_dot saturated to -2
    _, terminate, _, changed, _, _ = me.model.newDiscreteStates()
    assert not terminate and changed
    assert me.model.getReal([me.vr[f"q{i}_dot_motor"] for i in (1, 2, 3)]) == [1.5, -2.0, 0.25]
    me.model.enterContinuousTimeMode()
    dx = me.vector("getDerivatives")
    assert dx[0:3] == [1.5, -2.0, 0.25] and dx[10:13] == [0.0, 0.0, 0.0]


def test_the_event_indicators_are_the_board_edge_and_the_margin(instance):
    me = instance()
    me.start()
    z = me.vector("getEventIndicators", 2)
    assert z == list(plant.event_indicators(PlantParams(), me.state()))
    assert me.model.getReal([me.vr["board_edge_clearance"], me.vr["margin_above_limit"]]) == z
    assert 0.0 < z[0] < 0.15 and z[1] > 0.9


def test_the_ball_off_the_board_ends_the_simulation_with_the_steps_message(instance):
    me = instance()
    me.start()
    me.model.enterContinuousTimeMode()
    x = list(me.state())
    x[3] = 0.2  # xb beyond the half-width, 0.15 m
    me.model.setContinuousStates((ctypes.c_double * N_STATES)(*x), N_STATES)
    assert me.vector("getEventIndicators", 2)[0] < 0.0
    me.model.setTime(0.5)
    me.model.enterEventMode()
    _, terminate, _, _, _, _ = me.model.newDiscreteStates()
    assert terminate
    assert me.log[-1] == (
        3,
        "me: event at t = 0.5 s: the ball has left the board (ball at (0.2, -0.02) m from E, board half-width "
        "0.15 m); the simulation must end here",
    )


def test_a_noisy_or_late_sensor_is_refused_for_model_exchange(instance):
    me = instance(sensor_noise=1e-4)
    me.model.exitInitializationMode()
    assert "invalid parameters for Model Exchange: sensor_noise = 0.0001 m" in me.log[-1][1]
    with pytest.raises(FMICallException):
        me.model.newDiscreteStates()


def test_a_refused_speed_refuses_the_derivatives_with_the_steps_message(instance):
    me = instance()
    me.start()
    me.model.enterContinuousTimeMode()
    me.set_inputs(60.0, 0.0, 0.0)
    with pytest.raises(FMICallException):
        me.vector("getDerivatives")
    assert me.log[-1] == (
        3,
        "me: fmi2GetDerivatives at t = 0.0 s failed: q1_dot = 60.0 rad/s: must be within +/-50 rad/s "
        "(max_joint_speed, speed_limit_mode 'refuse')",
    )


def raw(fmu, name: str, argtypes: list):
    """The FMU's C function `name` (its component first, then argtypes), returning its status."""
    function = getattr(fmu.dll, name)
    function.argtypes, function.restype = [ctypes.c_void_p, *argtypes], ctypes.c_int
    return function


def test_a_drifting_quaternion_asks_for_a_step_event_which_renormalises_it(instance):
    me = instance()
    me.start()
    me.model.enterContinuousTimeMode()
    x = list(me.state())
    x[5] = 1.0 + 1e-8  # |q|^2 - 1 = 2e-8, beyond plant.QUATERNION_DRIFT
    me.model.setContinuousStates((ctypes.c_double * N_STATES)(*x), N_STATES)
    assert me.model.completedIntegratorStep() == (True, False)
    me.model.enterEventMode()
    _, terminate, _, changed, _, _ = me.model.newDiscreteStates()
    assert changed and not terminate and me.state().qw == 1.0
    me.model.enterContinuousTimeMode()
    assert me.model.completedIntegratorStep() == (False, False)


def test_the_controller_has_no_model_exchange_interface(native_fmus):
    fmu, log = native_fmus["TimeStateController"], []
    md = read_model_description(fmu)
    assert md.modelExchange is None
    model = FMU2Model(
        guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier="TimeStateController", instanceName="c"
    )
    with pytest.raises(Exception, match="instantiate"):
        model.instantiate(callbacks=_callbacks(log.append), loggingOn=True)
    assert log == [(4, "fmi2Instantiate: this FMU is for co-simulation only (fmuType fmi2CoSimulation)")]


def test_an_fmu_state_taken_in_continuous_time_mode_brings_the_states_back(instance):
    me = instance()
    me.start()
    me.model.enterContinuousTimeMode()
    saved, before = me.model.getFMUstate(), me.state()
    x = list(before)
    x[3] = 0.01
    me.model.setContinuousStates((ctypes.c_double * N_STATES)(*x), N_STATES)
    assert me.state().xb == 0.01 and me.model.getReal([me.vr["xb"]]) == [0.01]
    me.model.setFMUstate(saved)
    assert me.state() == before and me.model.getReal([me.vr["xb"]]) == [before.xb]
    me.model.freeFMUstate(saved)


def test_a_model_exchange_instance_has_no_do_step(instance):
    me = instance()
    me.start()
    status = raw(me.model, "fmi2DoStep", [ctypes.c_double, ctypes.c_double, ctypes.c_int])(
        me.model.component, 0.0, H, 1
    )
    assert status == 3  # fmi2Error
    assert "this instance is for Model Exchange, which has no doStep" in me.log[-1][1]


def test_a_co_simulation_instance_refuses_the_model_exchange_calls(native_fmus):
    fmu, log = native_fmus["BallPlatePlant"], []
    md = read_model_description(fmu)
    cs = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier="BallPlatePlant", instanceName="cs")
    cs.instantiate(callbacks=_callbacks(log.append), loggingOn=True)
    try:
        n = N_STATES
        get = raw(cs, "fmi2GetContinuousStates", [ctypes.POINTER(ctypes.c_double), ctypes.c_size_t])
        status = get(cs.component, (ctypes.c_double * n)(), n)
        assert status == 3 and "this instance is for co-simulation, the call for Model Exchange only" in log[-1][1]
    finally:
        cs.freeInstance()
