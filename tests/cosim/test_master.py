"""The co-simulation master on our FMUs and on small test FMUs."""

import math
import textwrap

import numpy as np
import pytest
from fmpy.util import read_csv
from scipy.integrate import solve_ivp

from ballplate.analysis import builtin
from ballplate.cosim import scenario
from ballplate.cosim.master import Component, Connection, MasterError, simulate
from ballplate.model import reference
from ballplate.model.rolling import chi_dot
from ballplate.model.timestate import TimeStateController
from helpers.systems import paper_system

PLANT_COLUMNS = ("q1", "q2", "q3", "xe", "ye", "theta_e", "xb", "yb", "x_ball", "y_ball", "singularity_margin")


@pytest.fixture(scope="module")
def gauss_seidel_run(fmus, tmp_path_factory):
    sc = paper_system(fmus)
    csv = tmp_path_factory.mktemp("gs") / "paper.csv"
    return simulate(sc.components, sc.connections, stop_time=30.0, step=1e-3, order=sc.order, csv=csv)


def test_gauss_seidel_equals_the_in_process_reference_loop_to_the_last_bit(gauss_seidel_run, paper_run):
    ref = paper_run.trajectory
    for name in PLANT_COLUMNS:
        assert np.array_equal(gauss_seidel_run[f"plant.{name}"], ref[name]), name
    # the controller's outputs after the step ending at t_k are the command computed at t_{k-1}
    for name in ("q1_dot", "q2_dot", "q3_dot", "mu3", "phase", "switches"):
        assert np.array_equal(gauss_seidel_run[f"controller.{name}"][1:], ref[name][:-1]), name


def test_gauss_seidel_paper_case_converges_within_30_s(gauss_seidel_run):
    assert gauss_seidel_run["controller.converged"][-1] == 1
    assert gauss_seidel_run["controller.chi_norm"][-1] <= 1e-6


def test_csv_follows_the_cross_check_rules_and_reads_back(gauss_seidel_run):
    csv = gauss_seidel_run.csv
    header = csv.read_text().splitlines()[0]
    assert header.startswith('"time","plant.') or header.startswith('"time","controller.')
    data = read_csv(str(csv))
    assert data.dtype.names[0] == "time" and len(data) == 30001
    assert np.array_equal(data["plant.xb"], gauss_seidel_run["plant.xb"])  # %.17g round-trips
    assert not csv.with_name("paper.partial.csv").exists()


def test_jacobi_with_command_delay_converges_and_lags_gauss_seidel_by_one_step(fmus, gauss_seidel_run):
    sc = paper_system(fmus, controller={"command_delay": 1})
    r = simulate(sc.components, sc.connections, stop_time=30.0, step=1e-3, algorithm="jacobi")
    assert r["controller.converged"][-1] == 1
    chi = np.sqrt(
        r["plant.xb"] ** 2
        + r["plant.yb"] ** 2
        + r["plant.xe"] ** 2
        + (r["plant.ye"] - 0.35) ** 2
        + r["plant.theta_e"] ** 2
    )
    assert chi[-1] <= 1e-6
    # the first step holds the initial (zero) command; from then on the same motion, one step later, to
    # round-off (not bit for bit: the controller predicts the plant's step from its outputs)
    plant = [c for c in r.columns if c.startswith("plant.")]
    speeds = [c for c in plant if c.endswith("_dot_motor")]
    worst = max(np.abs(r[c][1:] - gauss_seidel_run[c][:-1]).max() for c in plant if c not in speeds)
    assert 0 < worst <= 1e-12  # 8.5e-14 (in ball_angle)
    # The motor speeds were held to 1e-12 too, which was luck: the landing step's mu3 = -tau/h turns the
    # round-off in theta_e (a few units in its last place, ~1e-14 rad) into ~1e-11 rad/s. It was 8.9e-13 (in
    # q3_dot_motor, docs/master.md) with numpy's Gauss-Legendre weights; with the exact ones (5/9 one unit in
    # the last place lower) it is 2.2e-11, and the old code gave 1.1e-11 and 2.0e-11 from random starts.
    assert max(np.abs(r[c][1:] - gauss_seidel_run[c][:-1]).max() for c in speeds) <= 1e-10  # 1e-13 rad / h


def test_jacobi_with_command_delay_forced_to_0_never_settles_each_stop_is_undone_by_the_late_command(native_fmus):
    # forced to 0 under Jacobi, the controller stops on a sample at the goal while its last command still
    # acts: the plant moves on, it starts over. The flag in a row judges the sample of the row before.
    # (the native pair: 30 s of restarts in a tenth of the pythonfmu kind's time, the same bits, tests/native/)
    sc = paper_system(native_fmus, controller={"command_delay": 0})
    r = simulate(sc.components, sc.connections, stop_time=30.0, step=1e-3, algorithm="jacobi")
    chi = np.sqrt(
        r["plant.xb"] ** 2
        + r["plant.yb"] ** 2
        + r["plant.xe"] ** 2
        + (r["plant.ye"] - 0.35) ** 2
        + r["plant.theta_e"] ** 2
    )
    flagged = np.nonzero(r["controller.converged"])[0]
    assert len(flagged) > 100
    assert chi[flagged - 1].max() <= 1e-6  # the sample judged was at the goal ...
    assert chi[flagged].min() > 1e-3  # ... and the late command had moved the plant off it by then
    assert not np.any(np.diff(flagged) == 1)  # never two rows in a row: it starts over each time
    assert r["controller.restarts"][-1] >= len(flagged)


def test_logging_every_nth_point_keeps_those_rows(fmus, gauss_seidel_run):
    sc = paper_system(fmus)
    r = simulate(sc.components, sc.connections, stop_time=1.0, step=1e-3, order=sc.order, every=10)
    assert len(r.data) == 101
    assert np.array_equal(r["plant.xb"], gauss_seidel_run["plant.xb"][:1001:10])


def continuous_first_phase(t_end, start):
    """Tight solution of eq. 14 under the phase +1 law: mu = -K+ xi, mu3 = 2 rad/s (no switching)."""
    k_plus = np.asarray(TimeStateController().k_plus)
    chi0 = [start["xb0"], start["yb0"], start["xe0"] - 0.0, start["ye0"] - 0.35, start["theta_e0"]]

    def rhs(t, chi):
        mu = -k_plus @ chi[:4]
        return chi_dot(chi, np.array([mu[0] * 2.0, mu[1] * 2.0, 2.0]))

    return solve_ivp(rhs, (0, t_end), chi0, rtol=1e-12, atol=1e-14, method="DOP853").y[:, -1]


def test_cosimulation_error_against_the_continuous_closed_loop_shrinks_with_h_at_first_order(fmus):
    exact = continuous_first_phase(1.0, reference.NOMINAL_START)
    errors = []
    for h in (8e-3, 4e-3, 2e-3, 1e-3):
        sc = paper_system(fmus, controller={"turn_rule": 1})  # the fixed design's phase +1 for the first second
        r = simulate(sc.components, sc.connections, stop_time=1.0, step=h, order=sc.order)
        final = np.array([r[f"plant.{n}"][-1] for n in ("xb", "yb", "xe", "ye")])
        errors.append(np.abs(final - (exact[:4] + [0, 0, 0.0, 0.35])).max())
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert all(0.8 < p < 1.2 for p in orders), (errors, orders)


FAILING = """
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial


class FailsLater(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.t_fail = 0.05
        self.y = 0.0
        self.register_variable(Real("t_fail", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.continuous, initial=Fmi2Initial.exact))

    def do_step(self, t, h):
        if t + h > self.t_fail + 1e-12:
            self.log("FailsLater: refusing the step on purpose")
            return False
        self.y = t + h
        return True
"""


@pytest.fixture(scope="module")
def failing_fmu(tmp_path_factory):
    from pythonfmu.builder import FmuBuilder

    d = tmp_path_factory.mktemp("failing")
    script = d / "ballplate_test_fails_later.py"
    script.write_text(textwrap.dedent(FAILING))
    return str(FmuBuilder.build_FMU(script, dest=d))


def test_an_fmu_failing_mid_run_stops_it_with_a_clear_message_and_a_partial_csv(fmus, failing_fmu, tmp_path):
    sc = paper_system(fmus)
    comps = [*sc.components, Component("bad", failing_fmu)]
    csv = tmp_path / "run.csv"
    csv.write_text("old complete-looking file")
    with pytest.raises(MasterError) as err:
        simulate(comps, sc.connections, stop_time=1.0, step=1e-3, order=["controller", "plant", "bad"], csv=csv)
    message = str(err.value)
    assert "bad (FailsLater.fmu): fmi2DoStep returned Discard at t = 0.05" in message
    assert "refusing the step on purpose" in message
    assert not csv.exists()
    partial = read_csv(str(tmp_path / "run.partial.csv"))
    assert partial["time"][-1] == pytest.approx(0.05) and len(partial) == 51


def test_a_missing_fmu_file_is_one_clear_error(fmus, tmp_path):
    with pytest.raises(MasterError, match="does not exist"):
        simulate([Component("plant", tmp_path / "nope.fmu")], [], stop_time=0.1, step=1e-3)


@pytest.mark.parametrize("content", [b"not a zip", None])
def test_a_corrupt_fmu_is_one_clear_error(tmp_path, content):
    import zipfile

    bad = tmp_path / "bad.fmu"
    if content is None:
        with zipfile.ZipFile(bad, "w") as z:
            z.writestr("resources/x.txt", "no model description")
    else:
        bad.write_bytes(content)
    with pytest.raises(MasterError, match="not a readable FMU"):
        simulate([Component("plant", bad)], [], stop_time=0.1, step=1e-3)


def test_a_connection_to_a_variable_that_does_not_exist_names_it(fmus):
    sc = paper_system(fmus)
    conns = [*sc.connections, Connection("plant.xbb", "controller.xb")]
    with pytest.raises(MasterError, match="plant .BallPlatePlant.fmu. has no variable 'xbb'"):
        simulate(sc.components, conns, stop_time=0.1, step=1e-3)


def test_a_start_value_for_an_unknown_variable_names_it(fmus):
    sc = paper_system(fmus, plant={"xb00": 0.01})
    with pytest.raises(MasterError, match="no variable 'xb00'"):
        simulate(sc.components, sc.connections, stop_time=0.1, step=1e-3)


@pytest.mark.parametrize(
    "instance, variable, value, says",
    [
        ("plant", "sensor_seed", 1.7, "1.7 is not a whole number"),
        ("controller", "turn_rule", float("nan"), "nan is not a whole number"),
        ("controller", "max_restarts", float("inf"), "inf is not a whole number"),
    ],
)
def test_an_integer_start_value_that_is_not_a_whole_number_is_refused_not_cut_short(
    fmus, instance, variable, value, says
):
    sc = paper_system(fmus, **{instance: {variable: value}})
    with pytest.raises(MasterError, match=f"{instance}.{variable} = .*not a Integer value .{says}"):
        simulate(sc.components, sc.connections, stop_time=0.01, step=1e-3)


def test_an_integer_start_value_written_as_a_whole_float_is_that_integer(fmus):
    sc = paper_system(fmus, controller={"turn_rule": 0.0, "family_size": 9.0})  # as TOML or --set may give it
    run = simulate(sc.components, sc.connections, stop_time=0.01, step=1e-3)
    ref = paper_system(fmus, controller={"turn_rule": 0})
    paper_rule = simulate(ref.components, ref.connections, stop_time=0.01, step=1e-3)
    assert np.array_equal(run.data, paper_rule.data)
    assert np.all(run["controller.design"] == -1)  # the paper's rule flies the fixed design


def test_a_boolean_start_value_must_be_true_false_1_or_0():
    from ballplate.cosim.instance import _truth

    assert [_truth(v) for v in (True, False, 1, 0, 1.0, 0.0)] == [True, False, True, False, True, False]
    with pytest.raises(ValueError, match="0.5 is neither true nor false"):
        _truth(0.5)


def test_a_scenario_with_a_typo_names_the_key(tmp_path):
    f = tmp_path / "typo.toml"
    f.write_text('[experiment]\nstop_tme = 3.0\n[components.plant]\nfmu = "BallPlatePlant"\n')
    with pytest.raises(scenario.ScenarioError, match="unknown key.*stop_tme"):
        scenario.load(f, named=("BallPlatePlant",))


def test_overrides_parse_values_into_a_new_scenario_and_reject_unknown_instances():
    sc = builtin.load_scenario()
    moved = scenario.apply_overrides(sc, ["plant.xb0=0.01", "controller.turn_rule=1"])
    assert next(c for c in moved.components if c.name == "plant").start["xb0"] == 0.01
    assert next(c for c in moved.components if c.name == "controller").start["turn_rule"] == 1
    assert next(c for c in sc.components if c.name == "plant").start["xb0"] == 0.03  # the scenario is unchanged
    with pytest.raises(scenario.ScenarioError, match="no instance 'plnt'"):
        scenario.apply_overrides(sc, ["plnt.xb0=0.01"])


def test_rows_streamed_in_chunks_equal_the_rows_kept_in_memory(fmus, gauss_seidel_run):
    sc = paper_system(fmus)
    chunks = []
    r = simulate(
        sc.components,
        sc.connections,
        stop_time=5.0,
        step=1e-3,
        order=sc.order,
        keep=False,
        on_rows=lambda columns, rows: chunks.append(rows.copy()),
    )
    assert len(r.data) == 0 and len(chunks) > 2  # more than one chunk of rows
    streamed = np.concatenate(chunks)
    assert streamed.shape == (5001, len(r.columns))
    kept = gauss_seidel_run.data[:5001, [gauss_seidel_run.columns.index(c) for c in r.columns]]
    assert np.array_equal(streamed, kept)
    assert set(r.timings) == {"load", "init", "run", "csv"} and r.timings["run"] > 0
