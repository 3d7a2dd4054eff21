"""With its shipped defaults (no parameter set by anyone) the loop converges under every
fixed-step master we can run, in either coupling order, and stays at the goal to 30 s."""

import gc

import numpy as np
import pytest

from ballplate.analysis import interop
from ballplate.cosim.master import Component, simulate
from helpers.systems import paper_system

T, H, EPS = 30.0, 1e-3, 1e-6


def chi(rows) -> np.ndarray:
    """|chi| from the plant outputs (goal (0, 0.35) m, the shipped default)."""
    return np.sqrt(
        rows["plant.xb"] ** 2
        + rows["plant.yb"] ** 2
        + rows["plant.xe"] ** 2
        + (rows["plant.ye"] - 0.35) ** 2
        + rows["plant.theta_e"] ** 2
    )


def assert_converges_and_stays(chi_norm: np.ndarray, converged: np.ndarray) -> float:
    """Converged at the end, never un-converged after the first claim, |chi| <= EPS from then on;
    returns the index of the first converged row."""
    first = int(np.argmax(converged))
    assert converged[first] and np.all(converged[first:]), "never converged, or left the goal"
    assert chi_norm[first:].max() <= EPS
    return first


def bare(fmus):
    """The paper system with no start value at all: what a host does that sets nothing."""
    sc = paper_system(fmus)
    return [Component(c.name, c.fmu) for c in sc.components], sc.connections


@pytest.mark.parametrize(
    "algorithm, order",
    [("gauss-seidel", ["controller", "plant"]), ("gauss-seidel", ["plant", "controller"]), ("jacobi", None)],
)
def test_our_master_with_shipped_defaults_converges_in_every_order(fmus, paper_run, algorithm, order):
    comps, conns = bare(fmus)
    r = simulate(comps, conns, stop_time=T, step=H, algorithm=algorithm, order=order)
    first = assert_converges_and_stays(chi(r), r["controller.converged"].astype(bool))
    # the in-process paper case's time (its converged flag shows one row later here), give or take a step
    assert abs(r["time"][first] - (paper_run.t_converged + H)) <= 1.5 * H


@pytest.fixture(scope="module")
def ssp_file(native_fmus, tmp_path_factory):
    """The paper case's SSP with the native FMUs (30 s in fmpy.ssp and libcosim: a tenth of the pythonfmu
    kind's time; the kinds write the same bits, tests/native/, and tests/analysis/test_interop.py runs
    the pythonfmu kind's SSP in both tools)."""
    from pathlib import Path

    build_dir = Path(native_fmus["BallPlatePlant"]).parent.parent
    return interop.export_scenario_ssp(None, build_dir, tmp_path_factory.mktemp("hosts") / "BallPlate.ssp", native=True)


def test_fmpy_ssp_without_a_parameter_set_converges(ssp_file):
    from fmpy.ssp.simulation import simulate_ssp

    r = simulate_ssp(str(ssp_file), stop_time=T, step_size=H)  # the SSD's bindings are not applied
    n = len(r) - 1  # fmpy.ssp's last row repeats the values of the step before
    assert_converges_and_stays(chi(r)[:n], r["controller.converged"][:n].astype(bool))


def test_libcosim_on_the_ssp_converges(ssp_file):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(ssp_file))
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    refs = {inst: {v.name.decode(): v.reference for v in ex.slave_variables(index[inst])} for inst in index}
    names = ["xb", "yb", "xe", "ye", "theta_e"]
    samples = []
    try:
        for k in range(1, int(T / 0.1) + 1):  # every 0.1 s
            assert ex.simulate_until(int(round(k * 0.1e9)))
            y = obs.last_real_values(index["plant"], [refs["plant"][n] for n in names])
            done = obs.last_boolean_values(index["controller"], [refs["controller"]["converged"]])[0]
            samples.append((*y, done))
    finally:
        del obs, ex
        gc.collect()
    s = np.array(samples, dtype=float)
    rows = {f"plant.{n}": s[:, i] for i, n in enumerate(names)}
    assert_converges_and_stays(chi(rows), s[:, -1].astype(bool))


@pytest.mark.parametrize("index, rule", list(enumerate(["paper", "predictive", "scheduled"])))
def test_every_turn_rule_converges_through_the_fmus_as_in_process(fmus, index, rule):
    from ballplate.model import reference
    from ballplate.model.timestate import ControllerParams

    sc = paper_system(fmus, controller={"turn_rule": index})
    r = simulate(sc.components, sc.connections, stop_time=T, step=H, order=sc.order)
    first = assert_converges_and_stays(chi(r), r["controller.converged"].astype(bool))
    ref = reference.run(controller_params=ControllerParams(turn_rule=index), t_stop=T, stop_when_converged=True)
    assert r["time"][first] == pytest.approx(ref.t_converged + H, abs=1e-9)  # the flag shows one row later here
