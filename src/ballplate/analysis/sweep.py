"""Scenario sweeps on Dask: many full co-simulations, one row of metrics each.

A sweep file (TOML) names a base scenario and the axes:

    [sweep]
    name = "robustness"          # results/NAME.parquet and results/NAME.csv by default
    scenario = "paper"           # the built-in paper case, or a scenario file (relative to this file)
    samples = 400                # seeded random draws of the `uniform`, `integers` and `normal` axes (per grid point)
    seed = 20261213
    stop_time = 30.0             # s, at most: a run ends when the controller reports converged
    settle = 0.0                 # s the run goes on after that (a lagging plant coasts on)
    step = 0.001                 # s, the default step (an axis "experiment.step" overrides it)

    [axes]
    "plant.xb0" = { uniform = [-0.03, 0.03] }        # m
    "controller.q_goal_w" = { normal = [0.0, 1.0] }  # mean, standard deviation (four of them, normalised by
                                                     # the controller: a goal orientation uniform on SO(3))
    "plant.sensor_seed" = { integers = [1, 1000] }   # whole numbers, both ends included (Integer variables)
    "controller.q_psi" = { grid = [1.0, 10.0] }      # every value, crossed with the other grids
    "experiment.step" = { grid = [0.001, 0.002] }
    "plant.sensor_noise" = { grid = [0.0, 1e-4], with = { "controller.eps_stop" = [1e-6, 5e-4] } }
                                                     # `with`: set alongside, value by value (not crossed)

Every run is a co-simulation of the FMUs through our master in a Dask worker process (pythonfmu
holds the GIL in every call, so one thread per worker). The FMU files are sent to the workers as
bytes and written to each worker's temporary folder: no shared disk is assumed. Each run returns
metrics, not its trajectory; a failed run is a row with its error message.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import os
import tempfile
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .results import Summary

BUILTIN = Path(__file__).resolve().parent / "sweeps"  # built-in sweep files, by name
METRICS = (
    "converged",
    "t_1e3",
    "t_1e6",
    "switches",
    "peak_board_speed",
    "peak_q1_dot",
    "peak_q2_dot",
    "peak_q3_dot",
    "min_margin",
    "left_board",
    "final_chi",
    "band",
    "t_band",
    "restarts",
    "holding",
    "t_converged",
    "orientation_error",
    "tilt_error",
    "orientation_mode",
    "sim_time",
    "wall_time",
    "error",
)
RUN_METRICS = ("sim_time", "wall_time", "error")  # of the run itself; the others are its Summary's
_JOINTS = ("peak_q1_dot", "peak_q2_dot", "peak_q3_dot")  # Summary.peak_joint_speeds, one metric each


def summary_metrics(s: Summary) -> dict:
    """The metrics of METRICS that a run's Summary gives, by name, in METRICS' order."""
    joints = dict(zip(_JOINTS, s.peak_joint_speeds))
    return {m: joints[m] if m in joints else getattr(s, m) for m in METRICS if m not in RUN_METRICS}


_SWEEP_KEYS = {"name", "scenario", "samples", "seed", "stop_time", "settle", "step"}


# What a run costs, for the estimate announced before a sweep starts. Measured (2026-12, the 2 shared cores of
# the development machine): a co-simulation step costs about 90 us while the controller works (`ballplate
# bench`, figure 4); a run ends `settle` s after its controller reports converged, 6 to 9 s into the runs of
# imperfections and robustness on average (20 s in lag-mismatch); every 40th run of imperfections took 0.71 s
# of a worker on average, 340 s for the 960 runs on 2 workers (docs/rig.md gives 296 s, measured on a day
# the machine was less loaded).
STEP_S = 88e-6  # s of a worker's wall time per co-simulation step
TYPICAL_RUN_S = 7.0  # s a typical run simulates before its controller reports converged
RUN_START_S = 0.05  # s to set a run up in a worker (instantiate and initialise both FMUs)
CLUSTER_START_S = 3.0  # s to start a local cluster and send it the FMUs
LONG_S = 30.0  # s: a sweep estimated to take longer says so before it starts


class SweepError(ValueError):
    """A sweep file that cannot be run (names the file and the key)."""


@dataclass
class Sweep:
    name: str
    scenario: str | None  # None: the built-in paper case
    stop_time: float
    step: float
    samples: int
    seed: int
    grids: dict[str, list] = field(default_factory=dict)
    uniforms: dict[str, tuple[float, float]] = field(default_factory=dict)
    normals: dict[str, tuple[float, float]] = field(default_factory=dict)
    integers: dict[str, tuple[int, int]] = field(default_factory=dict)  # seeded whole numbers, low to high inclusive
    source: str = "<sweep>"
    settle: float = 0.0
    linked: dict[str, dict[str, list]] = field(default_factory=dict)  # grid axis -> axes set alongside it

    def runs(self) -> list[dict]:
        """Every run's settings, {"run": id, axis: value, ...}, in a fixed order."""
        rng = np.random.default_rng(self.seed)
        names = list(self.grids)
        out = []
        for point in itertools.product(*(range(len(self.grids[n])) for n in names)) if names else [()]:
            draws = max(1, self.samples) if self.uniforms or self.normals or self.integers else 1
            for _ in range(draws):
                run = {n: self.grids[n][j] for n, j in zip(names, point)}
                for n, j in zip(names, point):
                    run.update({other: values[j] for other, values in self.linked.get(n, {}).items()})
                for axis, (lo, hi) in self.uniforms.items():
                    run[axis] = float(rng.uniform(lo, hi))
                for axis, (lo, hi) in self.integers.items():
                    run[axis] = int(rng.integers(lo, hi, endpoint=True))
                for axis, (mean, std) in self.normals.items():
                    run[axis] = float(rng.normal(mean, std))
                run["run"] = len(out)
                out.append(run)
        return out


def load(path: Path | str) -> Sweep:
    """Read a sweep file, or a built-in sweep by name (e.g. "robustness"). Raises SweepError."""
    path = Path(path)
    if not path.suffix and (BUILTIN / f"{path.name}.toml").exists():
        path = BUILTIN / f"{path.name}.toml"
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SweepError(f"{path}: {exc}") from None
    unknown = set(data) - {"sweep", "axes"}
    if unknown:
        raise SweepError(f"{path}: unknown table(s) {sorted(unknown)}; allowed: [sweep], [axes]")
    sw = data.get("sweep", {})
    bad = set(sw) - _SWEEP_KEYS
    if bad:
        raise SweepError(f"{path}: unknown key(s) {sorted(bad)} in [sweep]; allowed: {sorted(_SWEEP_KEYS)}")
    scen = sw.get("scenario", "paper")
    sweep = Sweep(
        name=str(sw.get("name", path.stem)),
        scenario=None if scen == "paper" else str((path.parent / scen).resolve()),
        stop_time=float(sw.get("stop_time", 30.0)),
        step=float(sw.get("step", 1e-3)),
        samples=int(sw.get("samples", 1)),
        seed=int(sw.get("seed", 0)),
        source=str(path),
        settle=float(sw.get("settle", 0.0)),
    )
    for axis, spec in data.get("axes", {}).items():
        if "." not in axis:
            raise SweepError(f"{path}: axis {axis!r}: expected 'instance.variable' or 'experiment.step'")
        if not isinstance(spec, dict) or not (
            {"grid"} <= set(spec) <= {"grid", "with"} or set(spec) in ({"uniform"}, {"normal"}, {"integers"})
        ):
            raise SweepError(
                f"{path}: axis {axis!r}: expected {{ grid = [...] }}, {{ grid = [...], with = {{ ... }} }}, "
                f"{{ uniform = [low, high] }}, {{ integers = [low, high] }} or "
                f"{{ normal = [mean, standard deviation] }}"
            )
        if "grid" in spec:
            values = spec["grid"]
            if not isinstance(values, list) or not values:
                raise SweepError(f"{path}: axis {axis!r}: grid must be a non-empty list")
            sweep.grids[axis] = values
            linked = spec.get("with", {})
            for other, other_values in linked.items():
                if "." not in other or not isinstance(other_values, list) or len(other_values) != len(values):
                    raise SweepError(
                        f"{path}: axis {axis!r}: with {other!r} needs a list of {len(values)} values "
                        f"for an 'instance.variable'"
                    )
            if linked:
                sweep.linked[axis] = dict(linked)
        elif "uniform" in spec:
            sweep.uniforms[axis] = tuple(float(v) for v in _pair(path, axis, "uniform", spec["uniform"]))
        elif "integers" in spec:
            sweep.integers[axis] = tuple(_pair(path, axis, "integers", spec["integers"]))
        else:
            sweep.normals[axis] = tuple(float(v) for v in _pair(path, axis, "normal", spec["normal"]))
    return sweep


# the random axes' [a, b]: one rule, two numbers (whole for integers, else finite) that keep the relation
_PAIRS = {
    "uniform": ("[low, high], finite, low <= high", False, lambda a, b: a <= b),
    "integers": ("[low, high], whole numbers, low <= high", True, lambda a, b: a <= b),
    "normal": ("[mean, standard deviation], finite, the deviation >= 0", False, lambda a, b: b >= 0),
}


def _pair(path: Path, axis: str, kind: str, values: object) -> list:
    """The [a, b] of a random axis of this kind, or SweepError saying what it must be."""
    what, whole, keeps = _PAIRS[kind]

    def number(v: object) -> bool:
        if whole:
            return type(v) is int
        return type(v) in (int, float) and math.isfinite(v)

    if not (isinstance(values, list) and len(values) == 2 and all(map(number, values)) and keeps(*values)):
        raise SweepError(f"{path}: axis {axis!r}: {kind} must be {what}")
    return values


# -- one run, in a worker ------------------------------------------------------------------------
_WORKER_FMUS: dict[str, Path] = {}


def _fmu_files(fmu_data: dict[str, bytes]) -> dict[str, Path]:
    """The FMUs as files in this process's temporary folder (written once per content)."""
    out = {}
    for model, data in fmu_data.items():
        key = hashlib.sha256(data).hexdigest()[:16]
        path = _WORKER_FMUS.get(key)
        if path is None or not path.exists():
            folder = Path(tempfile.gettempdir()) / f"ballplate_sweep_{os.getpid()}" / key
            folder.mkdir(parents=True, exist_ok=True)
            path = folder / model  # the file keeps its name: the paper case finds its FMUs by it
            path.write_bytes(data)
            _WORKER_FMUS[key] = path
        out[model] = path
    return out


def prepare(sweep: Sweep, build_dir: Path) -> tuple:
    """The base scenario with each component's FMU named by a key, and the FMU files' bytes by key.

    Both travel to the workers, which read no file of ours.
    """
    from . import case

    sc = case.load_scenario(sweep.scenario)
    case.resolve_fmus(sc, Path(build_dir))
    fmu_data = {}
    for comp in sc.components:
        key = Path(comp.fmu).name
        fmu_data[key] = Path(comp.fmu).read_bytes()
        comp.fmu = key
    return sc, fmu_data


_RUNNER = None  # this worker's runner.Runner, made on the first run with a time limit


def run_one(
    settings: dict,
    base,
    stop_time: float,
    step: float,
    fmu_data: dict[str, bytes],
    keep_runs: Path | None = None,
    settle: float = 0.0,
    run_timeout: float = 0.0,
) -> dict:
    """Co-simulate one run (the base scenario with the settings applied); return its row of settings and
    metrics. The run ends `settle` s after the controller reports converged, or at stop_time. With
    keep_runs, the run's CSV and run information are written there as run-N.*. With run_timeout > 0
    (s of wall time), the run goes in this process's runner child (runner.py) and, past the limit, is
    stopped: its row says "timed out after N s" with the metrics it had reached."""
    global _RUNNER
    t0 = time.perf_counter()
    row = dict(settings)
    row.update({m: math.nan for m in METRICS})
    row.update(converged=False, left_board=False, holding=False, switches=-1, restarts=-1, error="")
    try:
        files = {model: str(path) for model, path in _fmu_files(fmu_data).items()}
        job = (settings, base, stop_time, step, files, keep_runs, settle)
        if run_timeout > 0:
            from .runner import Runner

            _RUNNER = _RUNNER or Runner()
            kind, payload = _RUNNER.run(_simulate, job, run_timeout)
            if kind == "failed":  # what the run raised, as an inline run gives it
                row["error"] = " ".join(payload.split())[:2000]
            elif kind == "done":
                row.update(payload)
            else:  # stopped, or its process ended: the metrics it had reached
                row.update(payload or {})
                why = f"timed out after {run_timeout:g} s" if kind == "timeout" else "the run's process ended"
                reached = (payload or {}).get("sim_time")
                row["error"] = why + (f" (at t = {reached:.6g} s of the run)" if reached is not None else "")
        else:
            row.update(_simulate(*job))
    except Exception as exc:  # a failed run is a row with its message, never dropped
        row["error"] = " ".join(f"{type(exc).__name__}: {exc}".split())[:2000]
    row["wall_time"] = time.perf_counter() - t0
    return row


def _simulate(
    settings: dict,
    base,
    stop_time: float,
    step: float,
    files: dict[str, str],
    keep_runs: Path | None,
    settle: float,
    report: Callable[[dict], None] | None = None,
) -> dict:
    """The metrics of one run (raises on failure); `report(metrics so far)` as it goes on."""
    import copy

    from ..cosim import master
    from . import case
    from .results import RunStats

    sc = copy.deepcopy(base)
    for comp in sc.components:
        comp.fmu = files[comp.fmu]
    for axis, value in settings.items():
        if axis == "run":
            continue
        inst, var = axis.split(".", 1)
        if inst == "experiment":
            if var != "step":
                raise SweepError(f"axis {axis!r}: only experiment.step can be swept")
            step = float(value)
            continue
        comp = next((c for c in sc.components if c.name == inst), None)
        if comp is None:
            raise SweepError(f"axis {axis!r}: no instance {inst!r} (instances: {[c.name for c in sc.components]})")
        comp.start[var] = value
    stats = []
    n = int(round(stop_time / step))

    def metrics(sim_time: float) -> dict:
        out = dict(sim_time=sim_time)
        if stats:
            out.update(summary_metrics(stats[0].summary()))
        return out

    def on_rows(columns, rows):
        if not stats:
            stats.append(RunStats(columns, case.goal(sc), case.attitude_goal(sc)))
        stats[0].update(rows)
        if report is not None:
            report(metrics(float(rows[-1, 0])))

    def progress(fraction: float) -> None:
        if report is not None:
            report({**(metrics(fraction * n * step) if stats else {}), "sim_time": fraction * n * step})

    csv = None
    if keep_runs is not None:
        from .runinfo import write_run_info

        csv = Path(keep_runs) / f"run-{settings['run']}.csv"
        sc.stop_time, sc.step = n * step, step
        write_run_info(csv, sc)
    r = master.simulate(
        sc.components,
        sc.connections,
        stop_time=n * step,
        step=step,
        start_time=0.0,
        algorithm=sc.algorithm,
        order=sc.order,
        keep=False,
        on_rows=on_rows,
        stop_when=case.stop_when_converged(sc),
        stop_after=settle,
        csv=csv,
        progress=progress if report is not None else None,
    )
    return metrics(r.steps * step)


# -- the sweep ------------------------------------------------------------------------------------
def _read_done(csv_path: Path, repair: bool = False) -> list[dict]:
    """The rows in a sweep's CSV. A client killed while writing can leave a last line cut short:
    with repair, the file is cut back to its last whole line first (that run is then run again)."""
    import csv

    if not csv_path.exists():
        return []
    text = csv_path.read_text()
    if repair and text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
        csv_path.write_text(text)
    rows = list(csv.DictReader(text.splitlines()))
    return [_typed(r) for r in rows if None not in r and None not in r.values()]  # whole rows only


def read_rows(csv_path: Path | str) -> list[dict]:
    """The rows of a sweep's CSV, typed as run_one gives them (whole rows only)."""
    return _read_done(Path(csv_path))


def _typed(r: dict) -> dict:
    out = {}
    for k, v in r.items():
        if k == "error":
            out[k] = v
        elif k in ("converged", "left_board", "holding"):
            out[k] = v == "True"
        elif k in ("run", "switches", "restarts", "orientation_mode"):
            out[k] = int(float(v)) if v not in ("", "nan") else -1
        else:
            try:
                out[k] = float(v)
            except ValueError:
                out[k] = v
    return out


def run_seconds(sweep: Sweep) -> float:
    """Estimated wall time of one run of the sweep in a worker, s: until its controller typically reports
    converged, plus the settle time, at most the stop time."""
    return RUN_START_S + min(sweep.stop_time, TYPICAL_RUN_S + sweep.settle) / sweep.step * STEP_S


def estimate_seconds(sweep: Sweep, workers: int, runs: int | None = None) -> float:
    """Estimated wall time of `runs` runs of the sweep (default: all) on a local cluster of `workers`, s."""
    n = len(sweep.runs()) if runs is None else runs
    return CLUSTER_START_S + math.ceil(n / max(1, workers)) * run_seconds(sweep) if n else 0.0


def about(seconds: float) -> str:
    """A duration as people say it: "about 8 s", "about 40 s", "about 6 min", "about 2.5 h"."""
    if seconds < 20:
        return f"about {max(1, round(seconds))} s"
    if seconds < 90:
        return f"about {round(seconds, -1):.0f} s"
    if seconds < 90 * 60:
        return f"about {round(seconds / 60)} min"
    return f"about {seconds / 3600:.1f} h"


def count(n: int, noun: str) -> str:
    """n and the noun, plural when n is not 1: "1 run", "36 runs"."""
    return f"{n} {noun}" + ("" if n == 1 else "s")


def announcement(sweep: Sweep, workers: int, scheduler: str | None = None, done: int = 0) -> str | None:
    """One line saying what a sweep will do and roughly how long it takes, to print before it starts; None
    for a sweep estimated to take less than LONG_S (on a scheduler: of worker time)."""
    runs = len(sweep.runs())
    todo = runs - done
    seconds = todo * run_seconds(sweep) if scheduler else estimate_seconds(sweep, workers, todo)
    if seconds < LONG_S:
        return None
    what = f"{count(todo, 'run')} of {sweep.name}" + (f" ({done} of {runs} already in the CSV)" if done else "")
    if scheduler:
        return f"{what}, {about(seconds)} of worker time on the scheduler {scheduler}"
    return f"{what}, {about(seconds)} on {count(workers, 'worker')}"


def default_timeout(sweep: Sweep) -> float:
    """The default wall-time limit of a run, s: 10 x its simulated time, at least a minute."""
    return max(60.0, 10.0 * (sweep.stop_time + sweep.settle))


def run_sweep(
    sweep: Sweep,
    build_dir: Path,
    out: Path,
    scheduler: str | None = None,
    workers: int = 2,
    resume: bool = False,
    progress: bool = True,
    keep_runs: Path | None = None,
    run_timeout: float | None = None,
    tls: tuple[str, str, str] | None = None,
) -> list[dict]:
    """Run every run of the sweep on Dask; rows go to out.with_suffix('.csv') as they finish, and to
    `out` (Parquet) at the end. With resume, runs already in the CSV are not run again. With
    keep_runs (a folder the workers can write), each run's CSV is kept there (see run_one).
    run_timeout: each run's wall-time limit, s (None: `default_timeout`, 0: none). tls: (CA file,
    certificate, key) of the client for a tls:// scheduler (else Dask's configuration decides)."""
    import csv

    from dask.distributed import Client, LocalCluster, as_completed

    runs = sweep.runs()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    csv_path = out.with_suffix(".csv")
    done = _read_done(csv_path, repair=True) if resume else []
    if not resume:
        for stale in (csv_path, out):
            if stale.exists():
                stale.unlink()
    done_ids = {int(r["run"]) for r in done}
    todo = [r for r in runs if r["run"] not in done_ids]
    base, fmu_data = prepare(sweep, build_dir)
    columns = ["run", *[a for a in runs[0] if a != "run"], *METRICS]
    timeout = default_timeout(sweep) if run_timeout is None else run_timeout
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    client = _connect(scheduler, tls) if scheduler else Client(cluster)
    rows = list(done)
    try:
        data_future = client.scatter(fmu_data, broadcast=True)
        futures = [
            client.submit(
                run_one,
                r,
                base,
                sweep.stop_time,
                sweep.step,
                data_future,
                keep_runs,
                sweep.settle,
                timeout,
                key=f"run-{sweep.name}-{r['run']}",
                pure=False,
            )
            for r in todo
        ]
        new = not csv_path.exists()
        with open(csv_path, "a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns)
            if new:
                writer.writeheader()
            bar = _bar(len(runs), len(done)) if progress else None
            for fut in as_completed(futures):
                row = fut.result()
                rows.append(row)
                writer.writerow({c: row.get(c) for c in columns})
                f.flush()
                if bar:
                    bar.update(1)
            if bar:
                bar.close()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    rows.sort(key=lambda r: int(r["run"]))
    write_parquet(rows, columns, out)
    return rows


def _connect(scheduler: str, tls: tuple[str, str, str] | None):
    """A client of a running scheduler (SweepError saying why not, e.g. a TLS scheduler without a certificate)."""
    from dask.distributed import Client
    from distributed.security import Security

    security = None
    if tls is not None:
        ca, cert, key = tls
        security = Security(tls_ca_file=ca, tls_client_cert=cert, tls_client_key=key, require_encryption=True)
    try:
        return Client(scheduler, security=security, timeout=20)
    except Exception as exc:  # refused, unreachable, a TLS handshake that fails, no certificate for tls://
        hint = (
            " (a tls:// scheduler needs the client's certificate: --tls-ca, --tls-cert and --tls-key, or "
            "Dask's distributed.comm.tls configuration)"
            if scheduler.startswith("tls://")
            else ""
        )
        raise SweepError(
            f"cannot connect to the Dask scheduler at {scheduler}: {type(exc).__name__}: "
            f"{' '.join(str(exc).split())[:300]}{hint}"
        ) from None


def _bar(total: int, initial: int):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", dynamic_ncols=True)


def write_parquet(rows: list[dict], columns: list[str], path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({c: [r.get(c) for r in rows] for c in columns})
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp)
    tmp.replace(path)


def read_results(path: Path | str) -> dict[str, np.ndarray]:
    """Columns of a sweep's results (Parquet or CSV) as arrays. Raises ValueError naming the file when
    it is not the results of a sweep (not readable, no rows, or without the metrics columns)."""
    path = Path(path)
    try:
        if path.suffix == ".parquet":
            import pyarrow.parquet as pq

            table = pq.read_table(path)
            columns = {c: np.asarray(table.column(c).to_pylist()) for c in table.column_names}
        else:
            rows = _read_done(path)
            columns = {c: np.asarray([r[c] for r in rows]) for c in rows[0]} if rows else {}
    except (OSError, ValueError, KeyError, TypeError) as exc:  # pyarrow's ArrowInvalid is a ValueError
        raise ValueError(f"{path}: not the results of a sweep ({type(exc).__name__}: {exc})") from None
    if not columns:
        raise ValueError(f"{path}: not the results of a sweep (no rows)")
    missing = [m for m in ("converged", "final_chi", "left_board", "error") if m not in columns]
    if missing:
        raise ValueError(f"{path}: not the results of a sweep (no column {', '.join(missing)})")
    return columns


def summary_lines(rows: list[dict]) -> list[str]:
    n = len(rows)
    ok = [r for r in rows if r["converged"]]
    failed = [r for r in rows if r["error"]]
    t = np.array([r["t_1e6"] for r in ok])
    t = t[np.isfinite(t)]
    lines = [
        f"runs: {n}   converged: {len(ok)} ({100 * len(ok) / max(n, 1):.1f} %)   failed with an error: {len(failed)}"
    ]
    if len(t):
        lines.append(
            f"time to |chi| <= 1e-6 ({len(t)} runs): median {np.median(t):.2f} s, worst {t.max():.2f} s, "
            f"best {t.min():.2f} s"
        )
    if ok:
        band = np.array([r.get("band", math.nan) for r in ok], dtype=float)
        lines.append(
            f"switches: median {np.median([r['switches'] for r in ok]):.0f}, worst {max(r['switches'] for r in ok)}"
            f"   smallest singularity margin: {min(r['min_margin'] for r in ok):.3f}"
        )
        if np.isfinite(band).any():
            lines.append(
                f"band reached: median {np.nanmedian(band):.0e}, worst {np.nanmax(band):.0e}   most restarts: "
                f"{max(int(r.get('restarts', -1)) for r in ok)}   holding: {sum(bool(r.get('holding')) for r in rows)}"
                f"   ball left the board: {sum(bool(r['left_board']) for r in rows)}"
            )
    for mode, name, key in ((2, "attitude", "orientation_error"), (1, "tilt", "tilt_error")):
        runs = [r for r in rows if _whole(r.get("orientation_mode")) == mode]
        if runs:
            done = [r for r in runs if r["converged"]]
            err = np.array([r[key] for r in runs], dtype=float)
            t_conv = np.array([r["t_converged"] for r in done], dtype=float)
            lines.append(
                f"orientation_mode {mode} ({name}): {len(done)}/{len(runs)} converged   final {key.replace('_', ' ')}: "
                f"median {np.nanmedian(err):.2g} deg, worst {np.nanmax(err):.2g} deg"
                + (
                    f"   converged from: median {np.median(t_conv):.2f} s, worst {t_conv.max():.2f} s"
                    if len(t_conv)
                    else ""
                )
            )
    for r in failed[:5]:
        lines.append(f"  run {r['run']}: {r['error'][:160]}")
    return lines


def _whole(value) -> int | None:
    """A whole number from a row's cell (int, float or text), None when it holds none (a failed run's NaN)."""
    try:
        return int(float(value))
    except (TypeError, ValueError, OverflowError):
        return None


TABLE_METRICS = (
    "converged",
    "final_chi",
    "band",
    "t_band",
    "switches",
    "restarts",
    "holding",
    "min_margin",
    "left_board",
)


def table_lines(rows: list[dict]) -> list[str]:
    """A Markdown table of the runs: the settings that differ between them and the main metrics."""
    settings = (
        [c for c in rows[0] if c not in METRICS and c != "run" and len({repr(r[c]) for r in rows}) > 1] if rows else []
    )

    def cell(v):
        if isinstance(v, bool) or isinstance(v, (int, np.integer)):
            return str(v)
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    head = ["run", *settings, *TABLE_METRICS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in sorted(rows, key=lambda r: int(r["run"])):
        lines.append("| " + " | ".join(cell(r.get(c)) for c in head) + " |")
    return lines


def plot_results(
    path: Path | str,
    png: Path | str,
    x: str | None = None,
    y: str | None = None,
    maps: list[tuple[str, str]] | None = None,
) -> Path:
    """The figure of a sweep's results. A gridded sweep (two or more grid axes, or `maps` given):
    maps of the worst final |chi| over pairs of axes (sweepmaps.py). Otherwise: the time to converge
    over two swept axes (failures marked) and distributions of the metrics."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from . import sweepmaps

    r = read_results(path)
    settings = [c for c in r if c not in METRICS and c != "run"]
    if maps is None and x is None and y is None:
        maps = sweepmaps.default_maps(r, settings)
    if maps:
        return sweepmaps.plot_maps(r, png, maps, f"sweep {Path(path).stem}")
    swept = [c for c in settings if np.ptp(np.asarray(r[c], dtype=float)) > 0]
    axes = sorted(swept, key=lambda c: -len(np.unique(r[c])))  # default: the axes with the most distinct values
    x = x or (axes[0] if axes else None)
    y = y or (axes[1] if len(axes) > 1 else None)
    for name in (x, y):
        if name is None or name not in r:
            raise ValueError(f"{path}: need two swept columns for the map, got {x!r}, {y!r} (columns: {list(r)})")
    ok = np.asarray(r["converged"], dtype=bool)
    t = np.asarray(r["t_1e6"], dtype=float)
    fig = Figure(figsize=(13, 8))
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(2, 3, left=0.06, right=0.97, bottom=0.08, top=0.9, wspace=0.3, hspace=0.35)
    ax = fig.add_subplot(gs[:, :2])
    xs, ys = np.asarray(r[x], dtype=float), np.asarray(r[y], dtype=float)
    sc = ax.scatter(xs[ok], ys[ok], c=t[ok], cmap="viridis", s=28)
    fig.colorbar(sc, ax=ax, label="time to |chi| <= 1e-6 [s]")
    if (~ok).any():
        ax.scatter(xs[~ok], ys[~ok], marker="x", color="r", s=50, label=f"not converged ({(~ok).sum()})")
        ax.legend(loc="upper right")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(f"{len(t)} runs, {ok.sum()} converged")
    ax.grid(alpha=0.3)
    for k, (name, label) in enumerate(
        (
            ("t_1e6", "time to 1e-6 [s]"),
            ("switches", "phase switches"),
            ("min_margin", "smallest singularity margin"),
            ("peak_board_speed", "peak board speed [m/s]"),
        )[:2]
    ):
        a = fig.add_subplot(gs[k, 2])
        v = np.asarray(r[name], dtype=float)[ok]
        a.hist(
            v[np.isfinite(v)], bins=30 if name != "switches" else np.arange(-0.5, v.max() + 1.5 if len(v) else 1.5, 1)
        )
        a.set_xlabel(label)
        a.set_ylabel("runs")
    fig.suptitle(f"sweep {Path(path).stem}")
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=100)
    return png
