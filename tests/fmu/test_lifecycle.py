"""Which FMI call an FMU allows in which mode is fmu/protocol.py's table ALLOWED, and which variable
may be set when its SETTABLE: cell by cell on the FMUs' Python (in this process, as pythonfmu calls
it), and through fmpy on built FMUs for the calls the FMI standard refuses."""

import math

import pytest
from fmpy.fmi1 import FMICallException

from ballplate.fmu.build import fmu_class
from ballplate.fmu.protocol import ALLOWED, SETTABLE, Call, Causality, Mode
from helpers.fmu import Slave

CALLS = [c for c in Call]
FMI = [2, 3]


def _instance(fmi: int, mode: Mode, model: str = "BallPlatePlant"):
    """The FMU class's Python object brought into `mode` by the calls a master makes, its log empty."""
    s = fmu_class(model, fmi)(instance_name="lifecycle", resources=None)
    path = [Mode.INSTANTIATED, Mode.INITIALIZATION, Mode.STEPPING, Mode.TERMINATED]
    for reached in path[1 : path.index(mode) + 1]:
        if reached is Mode.INITIALIZATION:
            if fmi == 2:
                s.setup_experiment(0.0)
            s.enter_initialization_mode()
        elif reached is Mode.STEPPING:
            s.exit_initialization_mode()
        else:
            s.terminate()
    assert s._mode is mode and not s.log_queue
    return s


def _vr(s, name: str) -> int:
    return next(vr for vr, v in s.vars.items() if v.name == name)


def _real(s, what: str):
    return getattr(s, f"{what}_{'real' if s._call_prefix == 'fmi2' else 'float64'}")


def _call(s, call: Call):
    """Make `call` on s, as the wrapper does for the FMI function."""
    state = s._get_fmu_state()  # for SET_FMU_STATE: a state of this very mode
    s.log_queue.clear()
    return {
        Call.SETUP_EXPERIMENT: lambda: s.setup_experiment(0.0),
        Call.ENTER_INITIALIZATION_MODE: s.enter_initialization_mode,
        Call.EXIT_INITIALIZATION_MODE: s.exit_initialization_mode,
        Call.DO_STEP: lambda: s.do_step(0.0, 1e-3),
        Call.TERMINATE: s.terminate,
        Call.GET: lambda: _real(s, "get")([_vr(s, "xb")]),
        Call.SET: lambda: _real(s, "set")([_vr(s, "q1_dot")], [0.0]),
        Call.GET_FMU_STATE: s._get_fmu_state,
        Call.SET_FMU_STATE: lambda: s._set_fmu_state(state),
    }[call]()


def _refused(s, mode: Mode) -> bool:
    """Whether the last call was refused: it said so, naming the mode."""
    return any(f"called in state '{mode.value}'" in m.msg for m in s.log_queue)


def _cases():
    return [(fmi, c, m) for fmi in FMI for c in CALLS for m in Mode if not (fmi == 3 and c is Call.SETUP_EXPERIMENT)]


@pytest.mark.parametrize("fmi, call, mode", _cases())
def test_a_call_is_refused_exactly_in_the_modes_the_table_does_not_allow_it(fmi, call, mode):
    s = _instance(fmi, mode)
    result = _call(s, call)
    assert _refused(s, mode) == (mode not in ALLOWED[call]), [m.msg for m in s.log_queue]
    if mode not in ALLOWED[call]:
        assert s._mode is mode  # a refused call changes nothing
    if call is Call.DO_STEP:
        assert result is (mode in ALLOWED[call])  # a refused step is discarded


@pytest.mark.parametrize("fmi, call, mode", [(f, c, m) for f, c, m in _cases() if m in ALLOWED[c]])
def test_every_check_of_a_call_reads_the_table(monkeypatch, fmi, call, mode):
    # with this mode taken out of the call's entry, the call is refused in it
    s = _instance(fmi, mode)
    monkeypatch.setitem(ALLOWED, call, ALLOWED[call] - {mode})
    _call(s, call)
    assert _refused(s, mode) and s._mode is mode


def test_a_get_the_table_refuses_returns_a_fallback_for_each_value(monkeypatch):
    s = _instance(3, Mode.STEPPING)
    monkeypatch.setitem(ALLOWED, Call.GET, frozenset())
    values = s.get_float64([_vr(s, "ball_q"), _vr(s, "xb")])
    assert len(values) == 5 and all(math.isnan(v) for v in values)


VARIABLES = {"l": Causality.PARAMETER, "q1_dot": Causality.INPUT, "xb": Causality.OUTPUT}


@pytest.mark.parametrize("fmi", FMI)
@pytest.mark.parametrize("mode", list(Mode))
@pytest.mark.parametrize("name", [*VARIABLES, "time"])
def test_a_variable_may_be_set_exactly_in_the_modes_its_causality_allows(fmi, mode, name):
    if name == "time" and fmi == 2:
        pytest.skip("FMI 2.0 FMUs have no time variable")
    causality = VARIABLES.get(name, Causality.INDEPENDENT)
    s = _instance(fmi, mode)
    before = _real(s, "get")([_vr(s, name)])
    _real(s, "set")([_vr(s, name)], [0.25])
    after = _real(s, "get")([_vr(s, name)])
    settable = mode in SETTABLE[causality]
    assert repr(after) == repr([0.25] if settable else before)  # repr: time is NaN until the first step
    assert any("cannot be set" in m.msg and name in m.msg for m in s.log_queue) == (not settable)


@pytest.mark.parametrize("fmi", FMI)
def test_an_input_set_reads_the_table_also_on_the_fast_path_of_a_repeated_set(monkeypatch, fmi):
    s = _instance(fmi, Mode.STEPPING)
    vrs = [_vr(s, "q1_dot"), _vr(s, "q2_dot")]
    _real(s, "set")(vrs, [0.5, 0.5])  # now a known list of Real inputs: the next set takes the fast path
    monkeypatch.setitem(SETTABLE, Causality.INPUT, frozenset())
    _real(s, "set")(vrs, [0.75, 0.75])
    assert _real(s, "get")(vrs) == [0.5, 0.5]
    assert any("q1_dot is an input and cannot be set in state 'stepping'" in m.msg for m in s.log_queue)


# -- through fmpy: what the FMI standard refuses, and was accepted before -------------------------
class Uninitialised(Slave):
    """A Slave instantiated only: initialise() when the test says so."""

    def initialise(self, start=None):
        if getattr(self, "ready", False):
            super().initialise(start)
        self.ready = True


def _slave(fmus, fmus3, fmi, cls=Slave):
    messages = []
    path = (fmus if fmi == 2 else fmus3)["BallPlatePlant"]
    return cls(path, logging=True, logger=messages.append), messages


def _errors(messages):
    return [m for status, m in messages if status == 3]


@pytest.mark.parametrize("fmi", FMI)
def test_enter_initialization_mode_after_initialisation_is_refused_and_the_run_steps_on(fmus, fmus3, fmi):
    s, messages = _slave(fmus, fmus3, fmi)
    try:
        if fmi == 2:
            s.fmu.enterInitializationMode()
        else:
            s.fmu.enterInitializationMode(startTime=0.0)
        s.step()  # it was put back into initialization, and every step discarded
        assert s.get("xb") == 0.03
    finally:
        s.close()
    assert [m for m in _errors(messages) if "EnterInitializationMode" in m] == [
        f"instance: fmi{fmi}EnterInitializationMode called in state 'stepping': allowed only in state "
        "'instantiated'; ignored"
    ]


@pytest.mark.parametrize("fmi", FMI)
def test_a_second_exit_initialization_mode_is_refused_and_keeps_the_models_state(fmus, fmus3, fmi):
    s, messages = _slave(fmus, fmus3, fmi)
    other, _ = _slave(fmus, fmus3, fmi)
    try:
        for slave in (s, other):
            slave.set(q1_dot=0.5, q2_dot=-0.2, q3_dot=1.0)
            slave.step()
        s.fmu.exitInitializationMode()  # it built the model again, from the start pose
        s.step()
        other.step()
        assert s.get("xb", "yb", "theta_e") == other.get("xb", "yb", "theta_e")
    finally:
        s.close()
        other.close()
    assert any(f"fmi{fmi}ExitInitializationMode called in state 'stepping'" in m for m in _errors(messages))


@pytest.mark.parametrize("fmi", FMI)
def test_exit_initialization_mode_without_enter_is_refused(fmus, fmus3, fmi):
    s, messages = _slave(fmus, fmus3, fmi, Uninitialised)
    try:
        s.fmu.exitInitializationMode()
        with pytest.raises(FMICallException):  # Discard: not initialised
            s.step()
    finally:
        s.fmu.freeInstance()
    errors = _errors(messages)
    assert any(f"fmi{fmi}ExitInitializationMode called in state 'instantiated'" in m for m in errors), errors
    assert any("doStep called in state 'instantiated'" in m for m in errors), errors


@pytest.mark.parametrize("fmi", FMI)
def test_terminate_before_initialisation_or_twice_is_refused(fmus, fmus3, fmi):
    s, messages = _slave(fmus, fmus3, fmi, Uninitialised)
    try:
        s.fmu.terminate()  # instantiated
        s.initialise()
        s.fmu.terminate()
        s.fmu.terminate()  # terminated
    finally:
        s.fmu.freeInstance()
    assert [m for m in _errors(messages) if "Terminate" in m] == [
        f"instance: fmi{fmi}Terminate called in state '{mode}': allowed only in state 'stepping'; ignored"
        for mode in ("instantiated", "terminated")
    ]


def test_setup_experiment_after_initialisation_is_refused_and_time_stays_where_it_was(fmus):
    s, messages = _slave(fmus, None, 2)
    try:
        s.step()
        s.fmu.setupExperiment(startTime=5.0)  # it moved the time: the next step was not where the last ended
        s.step()
    finally:
        s.close()
    assert _errors(messages) == [
        "instance: fmi2SetupExperiment called in state 'stepping': allowed only in state 'instantiated'; ignored"
    ]
