"""The FMUs in importers no one here wrote: libcosim, fmpy.ssp, fmpy.simulate_fmu; the SSP; cross-check files."""

import gc
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.cross_check import validate_result as validate_crosscheck_result
from fmpy.cross_check.validate_vendor_repo import validate_repo
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd
from fmpy.util import read_csv

from ballplate.analysis import builtin, crosscheck, interop
from ballplate.analysis.roles import CONTROLLER, PLANT
from ballplate.cosim import ssp
from ballplate.cosim.master import simulate
from helpers.systems import paper_system

T = 16.0  # s: past the paper case's convergence at 15.32 s
H = 1e-3


@pytest.fixture(scope="module")
def system(fmus):
    """The paper case as SSP importers run it (Jacobi), with its FMU files."""
    return builtin.for_jacobi(paper_system(fmus))


@pytest.fixture(scope="module")
def ssp_file(system, tmp_path_factory):
    return ssp.export_ssp(
        system,
        {c.name: Path(c.fmu) for c in system.components},
        tmp_path_factory.mktemp("ssp") / "BallPlate.ssp",
        interop.DESCRIPTION,
    )


@pytest.fixture(scope="module")
def jacobi_run(system):
    return simulate(system.components, system.connections, stop_time=T, step=H, algorithm="jacobi")


def test_the_ssp_passes_the_ssp_schema_and_holds_both_fmus_every_connection_and_the_start_values(ssp_file, system):
    ssd = read_ssd(str(ssp_file), validate=True)
    comps = {c.name: c for c in ssd.system.elements}
    assert set(comps) == {"plant", "controller"}
    with zipfile.ZipFile(ssp_file) as z:
        assert all(c.source in z.namelist() for c in comps.values())
    pairs = {
        (a.parent.name + "." + a.name, b.parent.name + "." + b.name)
        for a, b in __import__("fmpy.ssp.ssd", fromlist=["get_connections"]).get_connections(ssd.system)
    }
    assert pairs == {(c.src, c.dst) for c in system.connections} and len(pairs) == 14
    values = {
        (name, p.name): p.value
        for name, c in comps.items()
        for b in c.parameterBindings
        for pv in b.parameterValues
        for p in pv.parameters
    }
    assert values[("plant", "xe0")] == "0.1" and values[("controller", "y_g")] == "0.35"
    assert ("controller", "command_delay") not in values  # the shipped default: detected


def test_libcosim_runs_the_ssp_and_equals_our_jacobi_master_to_round_off(ssp_file, jacobi_run):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(str(ssp_file))  # the step size comes from the SSP's OSP annotation
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    names = {
        "plant": ["xb", "yb", "xe", "ye", "theta_e", "q1", "q2", "q3"],
        "controller": ["q1_dot", "q2_dot", "q3_dot", "mu3", "chi_norm"],
    }
    refs = {inst: {v.name.decode(): v.reference for v in ex.slave_variables(index[inst])} for inst in names}
    worst = 0.0
    try:
        for k in range(100, int(round(T / H)) + 1, 100):
            assert ex.simulate_until(int(round(k * H * 1e9)))
            for inst, vs in names.items():
                got = obs.last_real_values(index[inst], [refs[inst][v] for v in vs])
                ours = [jacobi_run[f"{inst}.{v}"][k] for v in vs]
                worst = max(worst, float(np.max(np.abs(np.subtract(got, ours)))))
        converged = obs.last_boolean_values(index["controller"], [refs["controller"]["converged"]])
    finally:  # free the slaves now, while Python runs (libcosim steps them from its own threads)
        del obs, ex
        gc.collect()
    assert worst <= 1e-12  # 5.6e-13: libcosim's steps, from integer nanoseconds, differ from 1 ms in the last bits
    assert converged == [True]


def test_fmpy_ssp_equals_our_jacobi_master_row_for_row(ssp_file, jacobi_run):
    ssd = read_ssd(str(ssp_file))
    start = ParameterSet(name="start")  # fmpy.ssp does not apply the SSD's bindings itself: pass them
    for comp in ssd.system.elements:
        for b in comp.parameterBindings:
            for pv in b.parameterValues:
                for p in pv.parameters:
                    q = Parameter(name=f"{comp.name}.{p.name}")
                    q.type, q.value = p.type, p.value
                    start.parameters.append(q)
    r = simulate_ssp(str(ssp_file), stop_time=T, step_size=H, parameter_set=start)
    # fmpy.ssp starts connectors at 0 (the controller holds the first step still), and it labels the
    # values after a step with the step's start time: the two one-step shifts cancel.
    n = int(round(T / H))
    for name in (
        "plant.xb",
        "plant.yb",
        "plant.xe",
        "plant.ye",
        "plant.theta_e",
        "controller.q1_dot",
        "controller.q3_dot",
        "controller.phase",
    ):
        assert np.array_equal(r[name][1:n], jacobi_run[name][1:n]), name
    assert r["controller.converged"][n - 1] and np.array_equal(
        r["controller.converged"][1:n], jacobi_run["controller.converged"][1:n]
    )


MODELS = [PLANT, CONTROLLER]


@pytest.fixture(scope="module")
def crosscheck_root(fmus, tmp_path_factory):
    """A vendor repository holding what `ballplate export-crosscheck` writes for both FMUs (the paper case, 12 s)."""
    root = tmp_path_factory.mktemp("xc")
    crosscheck.export_crosscheck(root, {k: Path(v) for k, v in fmus.items()})
    return root


@pytest.fixture(scope="module")
def imported(crosscheck_root):
    """Each FMU run by fmpy as the importing tool of the cross-check runs it: the inputs from its _in.csv, start,
    stop and communication step from its _ref.opt. model -> (result, reference, options)."""
    runs = {}
    for model in MODELS:
        folder = crosscheck.crosscheck_folder(crosscheck_root, model)
        opts = crosscheck.read_opt(folder / f"{model}_ref.opt")
        ref = read_csv(str(folder / f"{model}_ref.csv"))
        result = simulate_fmu(
            str(folder / f"{model}.fmu"),
            start_time=opts["StartTime"],
            stop_time=opts["StopTime"],
            output_interval=opts["StepSize"],
            input=read_csv(str(folder / f"{model}_in.csv")),
            output=list(ref.dtype.names[1:]),
        )
        runs[model] = result, ref, opts
    return runs


def test_fmpys_vendor_repository_validator_finds_no_problem_in_the_crosscheck_files(crosscheck_root):
    fmu_count, result_count, problems = validate_repo(str(crosscheck_root))
    assert (fmu_count, result_count, problems) == (2, 0, [])


def test_fmpys_vendor_repository_validator_reports_a_crosscheck_file_over_1_mb(crosscheck_root, tmp_path):
    # the validator does check sizes: the test above would see a file grow past the limit
    shutil.copytree(crosscheck_root, tmp_path / "xc")
    readme = crosscheck.crosscheck_folder(tmp_path / "xc", PLANT) / "ReadMe.md"
    readme.write_text("x" * 1_000_001)
    problems = validate_repo(str(tmp_path / "xc"))[2]
    assert problems == [f"{readme} is larger than 1 MB (1 MB)"]


@pytest.mark.filterwarnings("ignore:Please import:DeprecationWarning")  # fmpy imports scipy.ndimage.filters
@pytest.mark.parametrize("model", MODELS)
def test_fmpy_importing_the_crosscheck_files_passes_fmpys_crosscheck_comparison(imported, model):
    result, ref, opts = imported[model]
    assert validate_crosscheck_result(result, ref, opts["StartTime"], opts["StopTime"]) is None


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_importing_the_crosscheck_files_reproduces_the_reference_to_1e_9(imported, model):
    result, ref, _ = imported[model]
    rows = np.searchsorted(result["time"], ref["time"])
    assert np.array_equal(result["time"][rows], ref["time"])  # fmpy's t_k = k h, as the export's
    worst = max(np.abs(result[n][rows] - ref[n]).max() for n in ref.dtype.names[1:])
    assert worst < 1e-9  # far inside the comparison's tube: the same arithmetic up to the step sizes fmpy computes


@pytest.mark.filterwarnings("ignore:Please import:DeprecationWarning")  # fmpy imports scipy.ndimage.filters
def test_fmpys_crosscheck_comparison_rejects_a_reference_1_cm_off(imported):
    # the tube is wide (1 mm off still passes it), hence the 1e-9 bound in the test above
    result, ref, opts = imported[PLANT]
    off = ref.copy()
    off["xb"] += 1e-2
    assert (
        validate_crosscheck_result(result, off, opts["StartTime"], opts["StopTime"])
        == 'More than 10% of the samples outside epsilon band for variable "xb"'
    )


@pytest.mark.parametrize("model, bound", [(PLANT, 2e-5), (CONTROLLER, 1e-4)])
def test_the_crosscheck_references_are_the_paper_case_settling(crosscheck_root, paper_run, model, bound):
    # the references run the models on the inputs an importer interpolates from _in.csv, not the closed loop
    # itself: they stay within 2e-5 m, rad of its plant and 1e-4 rad/s of its commands, and settle when it does
    ref = read_csv(str(crosscheck.crosscheck_folder(crosscheck_root, model) / f"{model}_ref.csv"))
    k = np.rint(ref["time"] / H).astype(int)
    closed = {
        n: paper_run.trajectory[n] if model == PLANT else np.r_[0.0, paper_run.trajectory[n]]
        for n in ref.dtype.names[1:]
    }  # the controller's command at t_k is read at t_(k+1)
    assert max(np.abs(ref[n] - closed[n][k]).max() for n in ref.dtype.names[1:]) <= bound
    assert ref["time"][-1] > paper_run.t_converged
    if model == CONTROLLER:
        assert np.array_equal(ref["converged"], closed["converged"][k]) and ref["converged"][-1] == 1


def test_validate_names_a_connection_to_a_connector_the_ssp_does_not_declare(ssp_file, tmp_path):
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(ssp_file) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "SystemStructure.ssd":
                data = data.replace(b'endConnector="xb"', b'endConnector="xbb"')
            dst.writestr(item, data)
    problems = dict(interop.validate([], [bad]))[bad]
    assert problems == ["connection plant.xb_sensed -> controller.xbb: controller has no connector xbb"]
