"""Running a sweep on Dask: every run submitted to a local cluster or a running scheduler, each row
appended to the CSV as it finishes, all of them to Parquet at the end; and before it starts, how long
it will take."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .results import _read_done, write_parquet
from .run import prepare, run_one
from .spec import METRICS, Sweep, SweepError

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
    native: bool = False,
) -> list[dict]:
    """Run every run of the sweep on Dask; rows go to out.with_suffix('.csv') as they finish, and to
    `out` (Parquet) at the end. With resume, runs already in the CSV are not run again. With
    keep_runs (a folder the workers can write), each run's CSV is kept there (see run_one).
    run_timeout: each run's wall-time limit, s (None: `default_timeout`, 0: none). tls: (CA file,
    certificate, key) of the client for a tls:// scheduler (else Dask's configuration decides). native:
    the native built-in FMUs where they exist (builtin.built_in_fmus)."""
    runs = sweep.runs()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    csv_path = out.with_suffix(".csv")
    done = _rows_to_keep(csv_path, out, resume)
    done_ids = {int(r["run"]) for r in done}
    todo = [r for r in runs if r["run"] not in done_ids]
    base, fmu_data = prepare(sweep, build_dir, native)
    columns = ["run", *[a for a in runs[0] if a != "run"], *METRICS]
    timeout = default_timeout(sweep) if run_timeout is None else run_timeout
    with _client(scheduler, workers, tls) as client:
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
        rows = done + _append_as_they_finish(futures, csv_path, columns, (len(runs), len(done)) if progress else None)
    rows.sort(key=lambda r: int(r["run"]))
    write_parquet(rows, columns, out)
    return rows


def _rows_to_keep(csv_path: Path, out: Path, resume: bool) -> list[dict]:
    """With resume, the whole rows already in the CSV (a last line cut short is cut off); else none, and
    the CSV and Parquet file of an earlier sweep are removed."""
    if resume:
        return _read_done(csv_path, repair=True)
    for stale in (csv_path, out):
        if stale.exists():
            stale.unlink()
    return []


@contextmanager
def _client(scheduler: str | None, workers: int, tls: tuple[str, str, str] | None) -> Iterator:
    """A Dask client of the scheduler, or of a local cluster of `workers` processes (one thread each) when
    there is none; closed, with the local cluster, at the end."""
    from dask.distributed import Client, LocalCluster

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    client = _connect(scheduler, tls) if scheduler else Client(cluster)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _append_as_they_finish(futures: list, csv_path: Path, columns: list[str], bar: tuple[int, int] | None) -> list:
    """The rows of the futures, in the order they finish, each appended to the CSV at once (the header
    first when the file is new); with bar (all runs, runs done before), a progress bar."""
    from dask.distributed import as_completed

    rows = []
    new = not csv_path.exists()
    with open(csv_path, "a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        if new:
            writer.writeheader()
        progress = _bar(*bar) if bar else None
        for fut in as_completed(futures):
            row = fut.result()
            rows.append(row)
            writer.writerow({c: row.get(c) for c in columns})
            f.flush()
            if progress:
                progress.update(1)
        if progress:
            progress.close()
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
    """A progress bar of the runs (tqdm, on stderr): `initial` of `total` done."""
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", dynamic_ncols=True)
