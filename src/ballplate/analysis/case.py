"""The paper case in one place: its FMUs and scenario, which instance is the plant and which the
controller, the goal and geometry a scenario gives them, the Jacobi rule, and "run and summarise".

Paper case: goal (0, 0.35) m, d = 0.05 m, l = 0.238 m, |mu3| = 2 rad/s, h = 1 ms, 30 s. Every
default comes from the library's dataclasses (PlantParams, InitialPose, ControllerParams); the
built-in scenario file restates them, and a test checks that it agrees.
"""

from __future__ import annotations

import importlib
import json
import math
import time
from collections.abc import Callable, Collection
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..cosim import scenario as scenarios
from ..cosim.master import Component, RunResult, simulate
from ..cosim.scenario import Scenario
from ..cosim.system import Connection
from ..fmu.build import FMUS, STANDARDS, build_fmus
from ..model import declared, orientation
from ..model.pantograph import Geometry
from ..model.plant import PlantParams
from ..model.timestate import ControllerParams
from .results import Decimated, RunStats, Summary
from .runinfo import read_run_info, scenario_of, write_run_info

PLANT, CONTROLLER = "BallPlatePlant", "TimeStateController"  # model identifiers of the built-in FMUs
PLOT_ROWS = 50_000  # rows drawn at most (every k-th row of a longer run)
RESULTS = Path("results")  # the folder of a run's outputs that neither its scenario nor the command line names


def load_scenario(path: str | Path | None = None) -> Scenario:
    """A scenario file, or the built-in paper case when path is None; the built-in FMUs stay names.
    Its CSV is the one its [output] names, else `default_csv(path)`: a copied scenario writes its own."""
    if path is None:
        text = resources.files("ballplate.analysis").joinpath("scenarios", "paper.toml").read_text()
        sc = scenarios.parse(text, "<built-in paper>", Path.cwd(), FMUS)
    else:
        sc = scenarios.load(path, FMUS)
    if sc.csv is None:
        sc.csv = str(default_csv(path))
    return sc


def default_csv(path: str | Path | None = None) -> Path:
    """RESULTS/NAME.csv, NAME the scenario file's stem ("paper" for the built-in paper case, path None)."""
    return RESULTS / f"{Path(path).stem if path is not None else 'paper'}.csv"


def plot_path(sc: Scenario, csv: str | Path) -> Path:
    """Where the plot of a run to `csv` goes: the scenario's [output] plot, else the CSV's name with .png."""
    return Path(sc.plot) if sc.plot else Path(csv).with_suffix(".png")


def fmu_folder(build_dir: Path, fmi: int = 2) -> Path:
    """Where the built-in FMUs of FMI version `fmi` are built under a build folder: it, or it/fmi3."""
    return Path(build_dir) / STANDARDS[fmi].folder


def resolve_fmus(sc: Scenario, build_dir: Path, fmi: int = 2) -> None:
    """Build the built-in FMUs the scenario names, of FMI version `fmi` (if missing or stale), and point
    the components at them. A scenario names their variables as FMI 2.0 does: for FMI 3.0, the
    connections to and from the members of an array (ball_qw of ball_q) become its elements (ball_q[1])."""
    if not sc.named_fmus:
        return
    if fmi == 3:
        for_fmi3(sc)
    scenarios.resolve(sc, build_fmus(fmu_folder(build_dir, fmi), fmi=fmi))


def for_fmi3(sc: Scenario, instances: Collection[str] | None = None) -> None:
    """Name the connections of the scenario's built-in FMUs (still names, not resolved; all, or those
    `instances`) as their FMI 3.0 variants do: a member of an array (ball_qw of ball_q) becomes the
    array's element (ball_q[1])."""
    models = {
        c.name: c.fmu for c in sc.components if c.fmu in sc.named_fmus and (instances is None or c.name in instances)
    }
    sc.connections = [Connection(_element(c.src, models), _element(c.dst, models)) for c in sc.connections]


def _element(end: str, models: dict[str, str]) -> str:
    """ "inst.var", or "inst.ARRAY[i]" when inst is a built-in FMU and var the i-th member of its ARRAY."""
    inst, var = end.split(".", 1)
    for array, members in (array_members(models[inst]) if inst in models else {}).items():
        if var in members:
            return f"{inst}.{array}[{members.index(var) + 1}]"
    return end


def array_members(model: str) -> dict[str, tuple[str, ...]]:
    """The arrays of a built-in FMU as FMI 3.0 declares them: array name -> its members' FMI 2.0 names."""
    adapter = importlib.import_module(f"ballplate.fmu.adapters.{Path(FMUS[model]).stem}")
    return {name: members for name, (_, members) in getattr(adapter, model).ARRAYS.items()}


def paper_scenario(build_dir: Path) -> Scenario:
    """The built-in paper case with its FMUs built into build_dir."""
    sc = load_scenario()
    resolve_fmus(sc, build_dir)
    return sc


def component(sc: Scenario, model: str) -> Component | None:
    """The instance of the built-in FMU `model` (by name, or by the file name Model.fmu), if any."""
    return next((c for c in sc.components if c.fmu == model or Path(str(c.fmu)).stem == model), None)


def goal(sc: Scenario) -> tuple[float, float]:
    """The controller's goal (x_g, y_g) in m: its start values, else the library default."""
    ctrl = component(sc, CONTROLLER)
    start = ctrl.start if ctrl else {}
    defaults = ControllerParams()
    return float(start.get("x_g", defaults.x_g)), float(start.get("y_g", defaults.y_g))


def attitude_goal(sc: Scenario) -> tuple[tuple[float, float, float, float], int] | None:
    """The controller's goal orientation (normalised; body to world, scalar first) and its
    orientation_mode (0 position, 1 tilt, 2 attitude): its start values, else the library
    defaults; None without a controller or for a goal that is no rotation."""
    ctrl = component(sc, CONTROLLER)
    if ctrl is None:
        return None
    defaults = {v.name: v.start for v in declared.variables(ControllerParams)}
    q = tuple(float(ctrl.start.get(f"q_goal_{c}", defaults[f"q_goal_{c}"])) for c in "wxyz")
    if not (all(math.isfinite(c) for c in q) and math.hypot(*q) > 1e-6):
        return None
    return tuple(orientation.normalised(q)), int(ctrl.start.get("orientation_mode", defaults["orientation_mode"]))


def plant_drawing(sc: Scenario) -> tuple[Geometry, float]:
    """The plant's geometry and board half-width (m): its start values, else the library defaults."""
    p = component(sc, PLANT)
    start = p.start if p else {}
    defaults = PlantParams()
    geometry = Geometry(float(start.get("l", defaults.geometry.l)), float(start.get("d", defaults.geometry.d)))
    return geometry, float(start.get("board_half_width", defaults.board_half_width))


def for_jacobi(sc: Scenario) -> None:
    """Make the scenario Jacobi (as SSP importers step). The controller needs no setting for it: it
    detects that its command acts one step late (ControllerParams.command_delay)."""
    sc.algorithm = "jacobi"


def stop_when_converged(sc: Scenario) -> str | None:
    """The output that ends a run once the controller has stopped at the goal, if there is a controller."""
    ctrl = component(sc, CONTROLLER)
    return f"{ctrl.name}.converged" if ctrl else None


@dataclass
class CaseRun:
    """A scenario run with its summary, files written and where the time went (s)."""

    result: RunResult
    summary: Summary
    csv: Path | None
    png: Path | None
    seconds: dict[str, float]
    whole_run: bool = True  # False: a resumed run whose earlier part's summary was not usable (this part's only)
    partial: str = ""  # why not, then: the summary file missing, of another checkpoint or of other columns


def run_and_summarise(
    sc: Scenario,
    csv: str | Path | None,
    png: str | Path | None,
    progress: Callable[[float], None] | None = None,
    checkpoint=None,
    resume=None,
    keep: bool = False,
) -> CaseRun:
    """Co-simulate the scenario (FMUs resolved), stream the rows to CSV (csv None: none), summarise
    them in constant memory (keep: also hold every row in result.data) and draw the plot (at most
    PLOT_ROWS rows) when both csv and png are given. The run information (scenario, FMU
    identities) is written beside the CSV once the FMUs are loaded and initialised, before the
    first row (runinfo.py): a run that cannot start leaves no file."""
    t0 = time.perf_counter()
    n_rows = _logged_rows(sc)  # checks the stop time and step first
    kept = Decimated(n_rows, PLOT_ROWS) if png and csv else None
    earlier, partial = _read_stats(resume) if resume is not None else (None, "")  # the resumed run's part before
    stats: list[RunStats] = []

    def on_rows(columns, rows):
        nonlocal earlier, partial
        if not stats:
            if earlier is not None and earlier.columns != list(columns):
                earlier, partial = None, f"{stats_path(resume)} is of a run with other columns"
            stats.append(earlier or RunStats(columns, goal(sc), attitude_goal(sc)))
        stats[0].update(rows)
        if kept is not None:
            kept.add(rows)

    result = simulate(
        sc.components,
        sc.connections,
        stop_time=sc.stop_time,
        step=sc.step,
        start_time=sc.start_time,
        algorithm=sc.algorithm,
        order=sc.order,
        csv=csv,
        every=sc.every,
        progress=progress,
        keep=keep,
        on_rows=on_rows,
        checkpoint=checkpoint,
        resume=resume,
        on_start=(lambda: write_run_info(csv, sc)) if csv else None,
    )
    t1 = time.perf_counter()
    drawn = _draw(sc, result.columns, kept, csv, png) if kept is not None else None
    seconds = dict(run=t1 - t0, plot=time.perf_counter() - t1)
    if checkpoint is not None:
        _write_stats(checkpoint, stats[0])
    whole = resume is None or (earlier is not None and stats[0] is earlier)
    return CaseRun(result, stats[0].summary(), Path(csv) if csv else None, drawn, seconds, whole, partial)


def _logged_rows(sc: Scenario) -> int:
    """The rows a whole run of the scenario logs (every `every`-th communication point, the first
    included); ValueError for a stop time or step that is not finite, or a step <= 0 s."""
    if not (math.isfinite(sc.stop_time - sc.start_time) and math.isfinite(sc.step) and sc.step > 0):
        raise ValueError(f"stop time {sc.stop_time!r} s, step {sc.step!r} s: both must be finite, the step > 0")
    return int(round((sc.stop_time - sc.start_time) / sc.step)) // sc.every + 1


def _draw(sc: Scenario, columns: list[str], kept: Decimated, csv: str | Path, png: str | Path) -> Path:
    """Draw the rows `kept` of a run of the scenario to png (geometry and goal in m from the scenario)."""
    from .plot import plot_run

    geometry, half_width = plant_drawing(sc)
    title = f"ball between floor and board: {Path(csv).name}" + (
        f" (every {kept.k}-th row drawn)" if kept.k > 1 else ""
    )
    return plot_run(columns, kept.data(), png, geometry, goal(sc), half_width, title)


def stats_path(checkpoint: str | Path) -> Path:
    """CHECKPOINT.summary.json: the summary state of the run up to a checkpoint, beside it."""
    return Path(f"{checkpoint}.summary.json")


def _write_stats(checkpoint: str | Path, stats: RunStats) -> None:
    steps = json.loads(Path(checkpoint).read_text())["steps"]
    stats_path(checkpoint).write_text(json.dumps(dict(steps=steps, stats=stats.to_dict())))


def _read_stats(resume: str | Path) -> tuple[RunStats | None, str]:
    """The summary state saved with the checkpoint `resume`, or None and why it cannot be used."""
    path = stats_path(resume)
    try:
        saved = json.loads(path.read_text())
    except FileNotFoundError:
        return None, f"{path} was not found"
    except (OSError, ValueError) as exc:
        return None, f"{path} is not readable ({exc})"
    try:
        if saved["steps"] != json.loads(Path(resume).read_text())["steps"]:
            return None, f"{path} is of another checkpoint ({saved['steps']} steps, not the checkpoint's)"
        return RunStats.from_dict(saved["stats"]), ""
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return None, f"{path} is not the summary of a run ({exc})"


def draw_csv(
    csv: str | Path,
    png: str | Path,
    l: float | None = None,
    d: float | None = None,
    x_g: float | None = None,
    y_g: float | None = None,
    board_half_width: float | None = None,
) -> Path:
    """Draw the run in a CSV to png; lengths and goal (m) not given are the library defaults."""
    from .plot import plot_csv

    p, c = PlantParams(), ControllerParams()
    geometry = Geometry(p.geometry.l if l is None else l, p.geometry.d if d is None else d)
    target = (c.x_g if x_g is None else x_g, c.y_g if y_g is None else y_g)
    return plot_csv(csv, png, geometry, target, p.board_half_width if board_half_width is None else board_half_width)


@dataclass
class ReferenceRun:
    """The paper case in the in-process loop: converged or not, its summary, the wall time (s)."""

    converged: bool
    summary: Summary
    seconds: float


def reference_run(h: float, t_stop: float, csv: Path | None = None) -> ReferenceRun:
    """The paper case (library defaults) in the in-process reference loop, step h up to t_stop (s);
    the trajectory written to csv when given."""
    from ..model import reference
    from .results import summarise, write_trajectory_csv

    t0 = time.perf_counter()
    result = reference.run(h=h, t_stop=t_stop)
    seconds = time.perf_counter() - t0
    tr = result.trajectory
    if csv is not None:
        write_trajectory_csv(tr, csv)
    sc = load_scenario()
    return ReferenceRun(result.converged, summarise(list(tr.columns), tr.data, goal(sc), attitude_goal(sc)), seconds)


def animate_csv(csv: str | Path, out: str | Path, fps: float, speed: float, ball_radius: float | None = None):
    """Animate the run in a CSV (geometry, ball radius and goal from its run information, else the
    library defaults)."""
    from .animate import animate

    sc = scenario_of(read_run_info(csv))
    geometry, half_width = plant_drawing(sc)
    if ball_radius is None:
        p = component(sc, PLANT)
        ball_radius = float((p.start if p else {}).get("ball_radius", PlantParams().ball_radius))
    attitude = attitude_goal(sc)
    return animate(
        csv,
        out,
        geometry,
        goal(sc),
        half_width,
        fps,
        speed,
        ball_radius,
        attitude[0] if attitude is not None and attitude[1] != 0 else None,
    )
