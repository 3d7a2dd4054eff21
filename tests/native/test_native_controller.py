"""The native controller (cmodel/timestate_fmu.c) is the pythonfmu controller's twin: the same model
description but for generationTool and guid (FMI 3.0: instantiationToken); the native pair (both FMUs
native) coupled by our master writes the pythonfmu pair's CSV bytes and its FMUs log the same
warnings and errors, for the paper case, each turn rule, the orientation modes, the scheduled
families, the imperfections, Jacobi, the budgets, inputs left unconnected, a checkpoint resumed,
FMI 3.0 and seeded starts of the robustness box; and scripts of FMI calls that the controller
refuses get the same answers and logged messages from both kinds, call for call."""

from __future__ import annotations

import math
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv

from ballplate.cosim.master import MasterError, simulate
from ballplate.fmu import cbuild
from ballplate.model.reference import time_to
from helpers import fmi_calls as fc
from helpers.starts import random_starts
from helpers.systems import paper_system

GS, JACOBI = "gauss-seidel", "jacobi"
GOAL = dict(q_goal_w=0.3, q_goal_x=-0.5, q_goal_y=0.7, q_goal_z=0.2)  # normalised by the controller
NOISY_CONTROLLER = dict(eps_stop=5e-4, eps_restart=2e-3)  # a noisy sensor: the controller's own tolerances
REPLANNED = dict(family_size=4, tau_max=3.0, recheck=0.2)  # tight excursions, checked often: plans replaced
NOISY_ATTITUDE = dict(orientation_mode=2, orientation_samples=20, orientation_tol=0.5, **GOAL, **NOISY_CONTROLLER)
LAG = dict(plant=dict(motor_lag=0.01), controller=dict(motor_lag=0.01))
PAPER_SETTLES = 9.524  # s: |chi| <= 1e-6 from then on (README, the in-process loop; the master's time column
# has it as 9.524000000000001, the sum of the steps)
# name -> (start values per instance, algorithm, stop time in s)
CASES = {
    "paper": ({}, GS, 30.0),
    "turn_rule 0 (the paper's literal rule)": (dict(controller=dict(turn_rule=0)), GS, 24.0),
    "turn_rule 1 (predictive)": (dict(controller=dict(turn_rule=1)), GS, 13.0),
    "turn_rule 2, family_size 1": (dict(controller=dict(family_size=1)), GS, 15.0),
    "turn_rule 2, family_size 4, re-planned": (dict(controller=REPLANNED), GS, 21.0),
    "orientation_mode 1 (tilt)": (dict(controller=dict(orientation_mode=1, **GOAL)), GS, 11.0),
    "orientation_mode 2 (attitude)": (dict(controller=dict(orientation_mode=2, **GOAL)), GS, 11.0),
    "sensor noise, seeded": (dict(plant=dict(sensor_noise=1e-4, sensor_seed=7), controller=NOISY_CONTROLLER), GS, 4.0),
    "orientation noise, attitude": (
        dict(plant=dict(sensor_noise=1e-5, sensor_seed=3, orientation_noise=0.05), controller=NOISY_ATTITUDE),
        GS, 11.0,
    ),
    "sensor delay": (dict(plant=dict(sensor_delay=3)), GS, 4.0),
    "motor lag": (LAG, GS, 4.0),
    "rolling ratio": (dict(plant=dict(rolling_ratio=0.45)), GS, 4.0),
    "speed limit saturated": (dict(plant=dict(speed_limit_mode=1, max_joint_speed=3.0)), GS, 4.0),
    "paper, jacobi": ({}, JACOBI, 12.0),
    "motor lag, jacobi": (LAG, JACOBI, 4.0),
    "command_delay 1 given, jacobi": (dict(controller=dict(command_delay=1)), JACOBI, 4.0),
    "time_budget run out": (dict(controller=dict(time_budget=2.0)), GS, 2.5),
    "max_restarts 0 reached": (dict(controller=dict(family_size=1, max_restarts=0)), GS, 13.0),
    "max_restarts 0 reached, attitude": (dict(controller=dict(orientation_mode=2, max_restarts=0, **GOAL)), GS, 10.0),
    "quaternion inputs unconnected, attitude": (dict(controller=dict(orientation_mode=2)), GS, 10.0),
}  # fmt: skip
UNCONNECTED = ("quaternion inputs unconnected, attitude",)  # the plant's ball_q* not passed to the controller


class Run:
    """One run of our master: its CSV bytes and rows (a failed run's: those of its partial CSV), the
    FMUs' messages above OK ("instance: [Status] text", in order) and the first line of the MasterError
    that stopped it (None: it ran to the end)."""

    def __init__(self, csv: Path, messages: list[str], error: str | None):
        self.csv, self.messages, self.error = csv.read_bytes(), messages, error
        self.rows = read_csv(str(csv))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.rows[name]


def master_run(fmus: dict[str, str], csv: Path, starts: dict, algorithm: str, stop: float, **kw) -> Run:
    """The paper system on `fmus` with `starts`, coupled by our master at 1 ms up to `stop` s."""
    sc = paper_system(fmus, **starts)
    connections = kw.pop("connections", sc.connections)
    log: list[str] = []
    try:
        simulate(
            sc.components, connections, stop_time=stop, step=1e-3, order=sc.order, algorithm=algorithm,
            csv=csv, keep=False, log_to=log.append, **kw,
        )  # fmt: skip
        error = None
    except MasterError as exc:
        error = str(exc).splitlines()[0]
        csv = csv.with_name(f"{csv.stem}.partial.csv")  # the rows up to the failure (master._open_csv)
    return Run(csv, [line for line in log if "[OK]" not in line], error)


@pytest.fixture(scope="module")
def pairs(fmus, native_fmus) -> dict[str, dict[str, str]]:
    """kind -> the pair of that kind: "pythonfmu" both FMUs pythonfmu, "native" both native."""
    assert set(native_fmus) == {"BallPlatePlant", "TimeStateController"}
    return {"pythonfmu": fmus, "native": native_fmus}


@pytest.fixture(scope="module")
def runs(pairs, tmp_path_factory):
    """(case, kind) -> the Run of the case on the pair of that kind, each run once."""
    folder = tmp_path_factory.mktemp("pairs")
    done: dict[tuple[str, str], Run] = {}

    def get(case: str, kind: str) -> Run:
        if (case, kind) not in done:
            starts, algorithm, stop = CASES[case]
            kw = {}
            if case in UNCONNECTED:
                sc = paper_system(pairs[kind], **starts)
                kw["connections"] = [c for c in sc.connections if not c.dst.startswith("controller.ball_q")]
            done[case, kind] = master_run(pairs[kind], folder / f"{len(done)}.csv", starts, algorithm, stop, **kw)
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
def test_the_native_pair_writes_the_pythonfmu_pairs_csv_bytes(runs, case):
    python, native = runs(case, "pythonfmu"), runs(case, "native")
    assert native.csv == python.csv, first_difference(python.csv, native.csv)


@pytest.mark.parametrize("case", list(CASES))
def test_the_native_pairs_fmus_log_the_pythonfmu_pairs_warnings_and_errors(runs, case):
    python, native = runs(case, "pythonfmu"), runs(case, "native")
    assert native.messages == python.messages
    assert native.error == python.error


def settles(r) -> float:
    """The sample from which |chi| is <= 1e-6 to the end (nan: never), from the controller's chi_norm:
    the row of t_k + h holds the |chi| it measured at t_k (the controller steps first, Gauss-Seidel)."""
    return time_to(r["time"][:-1], r["controller.chi_norm"][1:], 1e-6)


def _designs(r: Run) -> set[int]:
    return {int(d) for d in r["controller.design"]}


def _differs_from(runs, r: Run, case: str) -> bool:
    """Whether r's rows differ from those of `case` over the time r runs (the same columns)."""
    other = runs(case, "native").csv.splitlines()
    mine = r.csv.splitlines()
    return mine[0] == other[0] and mine[1:] != other[1 : len(mine)]


def _warned(r: Run, text: str) -> bool:
    return any("[Warning] controller:" in m and text in m for m in r.messages)


# name -> what its native run shows, so that each case runs what it is named after
SHOWS = {
    "paper": lambda r, runs: (
        abs(settles(r) - PAPER_SETTLES) < 1e-9 and r["controller.converged"][-1] and _designs(r) != {-1}
    ),
    "turn_rule 0 (the paper's literal rule)": lambda r, runs: _designs(r) == {-1} and settles(r) > 20.0,
    "turn_rule 1 (predictive)": lambda r, runs: _designs(r) == {-1} and 10.0 < settles(r) < 13.0,
    "turn_rule 2, family_size 1": lambda r, runs: _designs(r) == {-1, 0} and r["controller.restarts"][-1] >= 1,
    "turn_rule 2, family_size 4, re-planned": lambda r, runs: (
        len(_designs(r) - {-1}) >= 2 and r["controller.switches"][-1] > 2 and r["controller.converged"][-1]
    ),
    "orientation_mode 1 (tilt)": lambda r, runs: (
        np.any(r["controller.phase"] == 2)
        and r["controller.converged"][-1]
        and r["controller.tilt_error"][-1] <= 0.1
        and r["controller.orientation_error"][-1] > 1.0
    ),
    "orientation_mode 2 (attitude)": lambda r, runs: (
        np.any(r["controller.phase"] == 2)
        and r["controller.converged"][-1]
        and r["controller.orientation_error"][-1] <= 0.1
    ),
    "sensor noise, seeded": lambda r, runs: np.any(r["plant.xb_sensed"] != r["plant.xb"]),
    "orientation noise, attitude": lambda r, runs: (
        np.any(r["plant.ball_qx_sensed"] != r["plant.ball_qx"]) and np.any(r["controller.phase"] == 2)
    ),
    "sensor delay": lambda r, runs: (
        np.any(r["plant.xb_sensed"][4:] != r["plant.xb"][4:])
        and np.array_equal(r["plant.xb_sensed"][4:], r["plant.xb"][1:-3])
    ),
    "motor lag": lambda r, runs: np.any(r["plant.q1_dot_motor"][1:] != r["controller.q1_dot"][1:]),
    "rolling ratio": lambda r, runs: _differs_from(runs, r, "paper"),
    "speed limit saturated": lambda r, runs: (
        np.abs(r["controller.q3_dot"]).max() > 3.0 and np.abs(r["plant.q3_dot_motor"]).max() == 3.0
    ),
    "paper, jacobi": lambda r, runs: r["controller.delay"][-1] == 1 and r["controller.converged"][-1],
    "motor lag, jacobi": lambda r, runs: r["controller.delay"][-1] == 1 and _differs_from(runs, r, "paper, jacobi"),
    "command_delay 1 given, jacobi": lambda r, runs: (
        np.all(r["controller.delay"][1:] == 1) and _differs_from(runs, r, "paper, jacobi")
    ),
    "time_budget run out": lambda r, runs: (
        r["controller.holding"][-1]
        and _warned(r, "time_budget = 2.0 s ran out")
        and np.all(r["controller.q1_dot"][-400:] == 0.0)
    ),
    "max_restarts 0 reached": lambda r, runs: (
        r["controller.holding"][-1]
        and _warned(r, "max_restarts = 0 excursions after the first did not reach |chi| <= eps_stop (|chi| = ")
    ),
    "max_restarts 0 reached, attitude": lambda r, runs: (
        r["controller.holding"][-1]
        and _warned(r, "did not reach |chi| <= eps_stop and the orientation within orientation_tol")
    ),
    "quaternion inputs unconnected, attitude": lambda r, runs: (
        r.error is not None
        and "fmi2DoStep returned Discard at t = 9.524 s" in r.error
        and any("have not changed since the first step" in m for m in r.messages)
    ),
}
assert SHOWS.keys() == CASES.keys()


@pytest.mark.parametrize("case", list(CASES))
def test_each_case_runs_what_it_is_named_after(runs, case):
    r = runs(case, "native")
    assert (r.error is None) is (case not in UNCONNECTED), r.error
    assert SHOWS[case](r, runs)


# -- checkpoint and resume, FMI 3.0, seeded starts ----------------------------------------------------


@pytest.mark.parametrize("algorithm", [GS, JACOBI])
def test_the_native_pair_stopped_at_a_checkpoint_and_resumed_writes_the_uninterrupted_runs_csv(
    pairs, tmp_path, algorithm
):
    starts = dict(controller=dict(motor_lag=0.02, family_size=4), plant=dict(motor_lag=0.02, sensor_delay=2))
    full = master_run(pairs["native"], tmp_path / "full.csv", starts, algorithm, 4.0)
    kw = dict(checkpoint=tmp_path / "k.json")
    p1 = master_run(pairs["native"], tmp_path / "p1.csv", starts, algorithm, 1.789, **kw)
    p2 = master_run(pairs["native"], tmp_path / "p2.csv", starts, algorithm, 4.0, resume=tmp_path / "k.json")
    assert p1.error is p2.error is full.error is None
    assert p1.csv.count(b"\n") == 1791 and p2.csv.count(b"\n") == 2212  # the header and the rows of each part
    assert p1.csv + p2.csv[p2.csv.index(b"\n") + 1 :] == full.csv
    python = master_run(pairs["pythonfmu"], tmp_path / "python.csv", starts, algorithm, 4.0)
    assert full.csv == python.csv


@pytest.fixture(scope="module")
def pairs3(fmus3, native_fmus3) -> dict[str, dict[str, str]]:
    assert set(native_fmus3) == {"BallPlatePlant", "TimeStateController"}
    return {"pythonfmu": fmus3, "native": native_fmus3}


@pytest.mark.parametrize(
    "starts, stop",
    [({}, 12.0), (dict(controller=dict(orientation_mode=2, **GOAL)), 11.0)],
    ids=["paper", "orientation_mode 2"],
)
def test_the_native_fmi3_pair_writes_the_pythonfmu3_pairs_csv_bytes(pairs3, tmp_path, starts, stop):
    python, native = (master_run(pairs3[k], tmp_path / f"{k}.csv", starts, GS, stop) for k in ("pythonfmu", "native"))
    assert python.csv.count(b"\n") == round(stop * 1000) + 2 and native.error is None
    assert native.csv == python.csv, first_difference(python.csv, native.csv)
    assert native.messages == python.messages


ROBUST_STARTS = 50
ROBUST_STOP = 0.3  # s: the plan at the start and a re-check of it (recheck 0.5 rad at mu3_max 2 rad/s)


def test_fifty_seeded_starts_of_the_robustness_box_write_the_pythonfmu_pairs_csv_bytes(pairs, tmp_path):
    # the box of builtin_sweeps/robustness.toml, its seed; each start planned (scheduled) as it comes
    designs, outbound, differ = set(), set(), []
    for k, start in enumerate(random_starts(ROBUST_STARTS)):
        python, native = (
            master_run(pairs[kind], tmp_path / f"{kind}.csv", dict(plant=start), GS, ROBUST_STOP)
            for kind in ("pythonfmu", "native")
        )
        if native.csv != python.csv or native.messages != python.messages:
            differ.append(f"start {k} {start}: {first_difference(python.csv, native.csv)}")
        designs |= {int(d) for d in native["controller.design"]}
        outbound.add(int(native["controller.phase"][1]))  # the direction of the first excursion
    assert differ == []
    assert designs - {-1} and outbound == {-1, 1}  # a design chosen at each start, both directions taken


# -- the model description -----------------------------------------------------------------------------


def _xml(fmu: str) -> str:
    with zipfile.ZipFile(fmu) as z:
        return z.read("modelDescription.xml").decode("utf-8")


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_model_description_differs_from_the_pythonfmu_one_only_in_generation_tool_and_token(request, fmi):
    fmus, native_fmus = (request.getfixturevalue(f"{n}{'3' if fmi == 3 else ''}") for n in ("fmus", "native_fmus"))
    python, native = _xml(fmus["TimeStateController"]), _xml(native_fmus["TimeStateController"])
    attribute = cbuild.TOKEN[fmi]
    token, python_token = (re.search(rf'\b{attribute}="([^"]*)"', x).group(1) for x in (native, python))
    assert token != python_token
    tool = cbuild.GENERATION_TOOL.format(fmi=fmi)
    assert f'generationTool="{tool}"' in native and f'generationTool="{tool}"' not in python
    expected = re.sub(r'generationTool="[^"]*"', f'generationTool="{tool}"', python, count=1)
    assert native == expected.replace(f'{attribute}="{python_token}"', f'{attribute}="{token}"', 1)


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_fmu_holds_its_description_dependencies_and_one_binary_per_platform(request, fmi):
    from ballplate.fmu import platforms

    native = request.getfixturevalue("native_fmus3" if fmi == 3 else "native_fmus")["TimeStateController"]
    with zipfile.ZipFile(native) as z:
        names = sorted(z.namelist())
        dependencies = z.read("documentation/externalDependencies.txt").decode()
    binaries = [f"binaries/{p.folder(fmi)}/TimeStateController{p.suffix}" for p in platforms.PLATFORMS.values()]
    assert names == sorted([*binaries, "documentation/externalDependencies.txt", "modelDescription.xml"])
    assert all(f"{b.rsplit('/', 1)[0]}: " in dependencies for b in binaries) and "No Python" in dependencies


# -- refusals: the same answers and messages from both kinds -------------------------------------------


def _pose(q1: float, q2: float) -> dict[str, float]:
    """The controller's inputs of the plant at rest at motor angles q1, q2 (board angle 0, ball at E)."""
    from ballplate.model import pantograph

    pose = pantograph.forward(pantograph.Geometry(), q1, q2)
    return dict(xb=0.0, yb=0.0, xe=pose.xe, ye=pose.ye, theta_e=pose.phi1, q1=q1, q2=q2)


def _near_singular() -> dict[str, float]:
    """Inputs of a plant at rest just outside the singularity guard's margin (0.02 < margin < 0.03)."""
    from ballplate.model import pantograph

    g = pantograph.Geometry()
    for xe in np.linspace(0.0, 0.3, 3001):
        try:
            q1, q2 = pantograph.inverse(g, float(xe), 0.05)
            if 0.02 < pantograph.forward(g, q1, q2).margin < 0.03:
                return _pose(q1, q2)
        except pantograph.KinematicsError:
            continue
    raise AssertionError("no pose near the singularity")


def _inputs(values: dict[str, float]) -> list[tuple]:
    return [("set", name, value) for name, value in values.items()]


def _started(starts: dict | None = None, inputs: dict | None = None, steps: int = 1, after: tuple = ()) -> list[tuple]:
    """Initialise (with starts), set the inputs, `steps` steps (until one is refused), then `after`."""
    return [*fc.init(), *_inputs(starts or {}), ("exit",), *_inputs(inputs or {}), ("steps", steps), *after]


NAN, INF = math.nan, math.inf
OUTPUTS = tuple(("get", n) for n in ("q1_dot", "q3_dot", "mu3", "phase", "design", "holding", "chi_norm"))
ERRORS = (("get", "orientation_error"), ("get", "tilt_error"))
ZEROS = dict(xb=0.0, yb=0.0, xe=0.0, ye=0.0, theta_e=0.0, q1=0.0, q2=0.0, ball_qw=0.0)
# name -> (the script, a text the pythonfmu controller logs: what the case is about)
REFUSALS = {
    # bad parameters, each range and each rule: logged at exitInitializationMode, every step refused
    "l not positive": (fc.with_parameters(l=0.0), "invalid parameters: l = 0.0 m: must be finite and > 0"),
    "d beyond 2 l (Geometry's rule)": (fc.with_parameters(d=1.0), "d = 1.0 m: must be finite, 0 <= d < 2 l"),
    "x_g nan": (fc.with_parameters(x_g=NAN), "x_g = nan m: must be finite"),
    "mu3_max zero": (fc.with_parameters(mu3_max=0.0), "mu3_max = 0.0 rad/s: must be finite and > 0"),
    "q_ball negative": (fc.with_parameters(q_ball=-1.0), "q_ball = -1.0: must be in [0, 10000]"),
    "r_mu too small": (fc.with_parameters(r_mu=1e-5), "r_mu = 1e-05: must be in [0.0001, 10000]"),
    "an LQ design refused": (fc.with_parameters(q_ball=0.0, q_board=0.0, q_psi=0.0), "LQ weights q_ball = 0.0"),
    "eps_stop zero": (fc.with_parameters(eps_stop=0.0), "eps_stop = 0.0: must be finite and > 0"),
    "tau_max zero": (fc.with_parameters(tau_max=0.0), "tau_max = 0.0 rad: must be > 0 (inf allowed)"),
    "turn_margin above 1": (fc.with_parameters(turn_margin=1.5), "turn_margin = 1.5: must be in (0, 1]"),
    "turn_rule 3": (fc.with_parameters(turn_rule=3), "turn_rule = 3: must be 0 (paper), 1 (predictive) or 2"),
    "family_size 0": (fc.with_parameters(family_size=0), "family_size = 0: must be 1 to 9"),
    "family_size 10": (fc.with_parameters(family_size=10), "family_size = 10: must be 1 to 9"),
    "safe_margin 1": (fc.with_parameters(safe_margin=1.0), "safe_margin = 1.0: must be in [0, 1)"),
    "ball_edge past the board (Limits' rule)": (
        fc.with_parameters(ball_edge=0.2),
        "ball_edge = 0.2 m: must be in [0, board_half_width)",
    ),
    "recheck zero": (fc.with_parameters(recheck=0.0), "recheck = 0.0 rad: must be > 0"),
    "eps_restart below eps_stop (a rule)": (fc.with_parameters(eps_restart=1e-7), "eps_restart = 1e-07: must be >="),
    "max_restarts -2": (fc.with_parameters(max_restarts=-2), "max_restarts = -2: must be >= 0, or -1 for no limit"),
    "time_budget negative": (fc.with_parameters(time_budget=-1.0), "time_budget = -1.0 s: must be >= 0"),
    "mismatch_tol zero": (fc.with_parameters(mismatch_tol=0.0), "mismatch_tol = 0.0 m: must be finite and > 0"),
    "motor_lag 11": (fc.with_parameters(motor_lag=11.0), "motor_lag = 11.0 s: must be in [0, 10]"),
    "command_delay 2": (fc.with_parameters(command_delay=2), "command_delay = 2: must be -1 (detect), 0 or 1"),
    "orientation_mode 3": (fc.with_parameters(orientation_mode=3), "orientation_mode = 3: must be 0 (position)"),
    "q_goal zero (a rule)": (
        fc.with_parameters(q_goal_w=0.0),
        "q_goal_w .. q_goal_z = (0.0, 0.0, 0.0, 0.0): must not all be 0",
    ),
    "goal out of reach (a rule)": (fc.with_parameters(y_g=2.0), "invalid parameters: goal: "),
    "orientation_tol 180": (fc.with_parameters(orientation_tol=180.0), "orientation_tol = 180.0 deg: must be in"),
    "ball_radius zero": (fc.with_parameters(ball_radius=0.0), "ball_radius = 0.0 m: must be finite and > 0"),
    "loop_speed negative": (fc.with_parameters(loop_speed=-0.1), "loop_speed = -0.1 m/s"),
    "orientation_samples 0": (fc.with_parameters(orientation_samples=0), "orientation_samples = 0: must be a whole"),
    "two bad parameters, the nested set's first": (fc.with_parameters(eps_stop=0.0, d=-1.0), "d = -1.0 m"),
    "a parameter set after initialisation": (
        [*fc.init(), ("exit",), ("set", "eps_stop", 0.1), ("step",), ("get", "chi_norm")],
        "eps_stop is a fixed parameter and cannot be set after initialisation; value 0.1 ignored",
    ),
    # bad inputs
    "input nan": (_started(inputs=dict(xb=NAN)), "input xb = nan: must be finite"),
    "two inputs infinite": (_started(inputs=dict(q1=INF, ball_qz=-INF)), "input q1 = inf, ball_qz = -inf"),
    "input beyond the plant's reach": (_started(inputs=dict(xe=2.0)), "input xe = 2.0 m: must be finite and within"),
    "board angle beyond 1000 rad": (_started(inputs=dict(theta_e=1e4)), "input theta_e = 10000.0 rad"),
    "quaternion input beyond 2": (
        _started(inputs=dict(ball_qy=2.5)),
        "input ball_qy = 2.5 1: must be finite and within +/-2 1",
    ),
    "inputs inconsistent with l and d": (
        _started(inputs=dict(xe=0.001), steps=5, after=OUTPUTS),
        "inputs inconsistent with l = 0.238 m, d = 0.05 m",
    ),
    "motor angles out of reach": (
        _started(inputs=dict(q1=3.0, q2=0.0), steps=5, after=OUTPUTS),
        "the distal links cannot meet",
    ),
    "a commanded motion at the singularity guard": (
        _started(dict(turn_rule=1), _near_singular(), steps=200, after=OUTPUTS),
        "is too close to a singularity: serial_1 = ",
    ),
    "an input set as an output": (
        [*fc.init(), ("exit",), ("raw", "setReal", [46], [0.5]), ("step",), ("get", "q1_dot")],
        "q1_dot is an output and cannot be set; value 0.5 ignored",
    ),
    # warnings of steps that go on
    "inputs not connected: the board stalls": (_started(steps=5, after=OUTPUTS), "has not moved over the last step"),
    "first inputs zeros: held once": (
        _started(inputs=ZEROS, steps=3, after=OUTPUTS),
        "the inputs at t = 0.0 s are not a plant state",
    ),
    "time_budget run out on the start inputs": (
        _started(dict(time_budget=0.005), steps=10, after=OUTPUTS),
        "time_budget = 0.005 s ran out (|chi| = ",
    ),
    "orientation inputs no rotation, attitude: errors nan": (
        _started(dict(orientation_mode=2), dict(ball_qw=0.0), steps=5, after=(*OUTPUTS, *ERRORS)),
        "has not moved",
    ),
    # the step's arguments, the mode, the types
    "step size zero": ([*fc.init(), ("exit",), ("step", 0.0)], "communicationStepSize = 0.0 s: must be finite and > 0"),
    "step from the wrong time": ([*fc.init(), ("exit",), ("step", 1e-3, 0.5)], "currentCommunicationPoint = 0.5 s"),
    "step before initialisation": ([("step",)], "doStep called in state 'instantiated'"),
    "Real on an Integer": (
        [*fc.init(), ("raw", "setReal", [12], [1.0]), ("raw", "getReal", [12])],
        "fmi2SetReal on turn_rule (value reference 12), which is Integer: wrong type",
    ),
    "Boolean outputs as Integer": (
        [*fc.init(), ("exit",), ("step",), ("raw", "getInteger", [57, 59])],
        "fmi2GetInteger on holding (value reference 57, Boolean), converged",
    ),
    "fmi2CancelStep": ([*fc.init(), ("exit",), ("raw", "cancelStep")], "FMI function not supported: fmi2CancelStep"),
}


@pytest.fixture(scope="module")
def controllers(fmus, native_fmus) -> dict[str, str]:
    return {"pythonfmu": fmus["TimeStateController"], "native": native_fmus["TimeStateController"]}


@pytest.fixture(scope="module")
def records(controllers):
    """(script name, kind) -> fmi_calls.run's record of the script on a fresh controller of that kind."""
    done: dict[tuple[str, str], list[tuple]] = {}

    def get(name: str, kind: str) -> list[tuple]:
        if (name, kind) not in done:
            done[name, kind] = fc.run(controllers[kind], REFUSALS[name][0])
        return done[name, kind]

    return get


@pytest.mark.parametrize("name", list(REFUSALS))
def test_the_pythonfmu_controller_refuses_or_warns_as_the_case_says(records, name):
    logged = fc.messages(records(name, "pythonfmu"))
    assert any(status >= 1 and REFUSALS[name][1] in text for status, text in logged), logged


@pytest.mark.parametrize("name", list(REFUSALS))
def test_the_native_controller_answers_and_logs_each_call_as_the_pythonfmu_controller(records, name):
    python, native = records(name, "pythonfmu"), records(name, "native")
    assert [op for op, _, _ in native] == [op for op, _, _ in python]
    for (op, want, want_logged), (_, got, got_logged) in zip(python, native):
        assert (got, got_logged) == (want, want_logged), op
