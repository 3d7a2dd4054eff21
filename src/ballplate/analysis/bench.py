"""Benchmark: the co-simulation hot path against the FMI call floor and the in-process loop.

`ballplate bench` prints medians over repeated runs, all measured in one process with the
measurements interleaved, so that the ratios hold on a noisy shared machine:

1. floor: two pass-through FMUs built with pythonfmu, with as many inputs and outputs of each type
   as the plant and the controller, stepped by a bare loop of raw FMI calls (ctypes, preallocated
   arrays, no copies): what the FMI call path itself costs per macro step (bench_floor.py);
2. master on the pass-through FMUs: our master's own overhead over (1);
3. in-process: the library's reference loop (plant + controller, no FMI), paper case;
4. co-simulation: our master with our two FMUs, paper case, ratio to (3);
5. cold start: `ballplate simulate` on the paper case in a fresh process, split into phases;
6. one plan of the scheduled family at each prediction horizon (bench_plan.py);
7. the native kind: its build, and the pair's instructions in a plain C host (callgrind) beside the
   pythonfmu kind's (bench_native.py);
8. our master on the native pair against its floor with native pass-through FMUs;
9. the first runs of the robustness sweep with each kind, one after another, and whether their rows agree;
and fmpy's `simulate_fmu` on the plant FMU alone, for comparison.

Per-step figures are for the active part of the paper case (the first 10 s, before the
controller stops); the whole 30 s run is cheaper per step because a stopped plant costs little.
"""

from __future__ import annotations

import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from . import bench_native, bench_plan
from .bench_floor import build_passthrough, floor_us, pass_system
from .roles import PLANT


def master_us(comps, conns, n_steps: int, h: float = 1e-3, order=None) -> float:
    """µs per step of our master's step loop (load and initialisation excluded), no CSV."""
    from ..cosim.master import simulate

    r = simulate(comps, conns, stop_time=n_steps * h, step=h, order=order, keep=False)
    return r.timings["run"] / n_steps * 1e6


def in_process_us(n_steps: int, h: float = 1e-3) -> float:
    """µs per step of the in-process reference loop on the paper case."""
    from ..model import reference

    t0 = time.perf_counter()
    reference.run(h=h, t_stop=n_steps * h)
    return (time.perf_counter() - t0) / n_steps * 1e6


def simulate_fmu_us(fmu: Path, n_steps: int, h: float = 1e-3) -> float:
    """µs per step of fmpy.simulate_fmu on one FMU (constant inputs, output every step)."""
    import fmpy

    t0 = time.perf_counter()
    fmpy.simulate_fmu(
        str(fmu),
        stop_time=n_steps * h,
        output_interval=h,
        start_values={"q1_dot": 0.01, "q2_dot": -0.01, "q3_dot": 0.1},
    )
    return (time.perf_counter() - t0) / n_steps * 1e6


def cold_start(build_dir: Path, out_dir: Path, plot: bool) -> dict[str, float]:
    """Wall time (s) of `ballplate simulate` (paper case) in a fresh process, and its phases."""
    csv = out_dir / "paper.csv"
    cmd = [sys.executable, "-m", "ballplate", "simulate", "--build-dir", str(build_dir), "--out", str(csv), "--timings"]
    cmd += ["--plot", str(out_dir / "paper.png")] if plot else ["--no-plot"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode not in (0, 3):
        raise RuntimeError(f"ballplate simulate failed:\n{proc.stderr}")
    phases = {"wall": wall}
    for line in proc.stdout.splitlines():
        if line.startswith("timings:"):
            for item in line.split(":", 1)[1].split(","):
                key, value = item.split("=")
                phases[key.strip()] = float(value.strip().rstrip("s"))
    phases["interpreter"] = wall - phases.get("main", wall)
    return phases


KINDS = ("self-contained", "host-Python")
_HOST_SOURCE = Path(__file__).with_name("instantiate_host.c")


def build_figures(dest: Path) -> dict[str, dict]:
    """Per kind of FMU: the build time of both FMUs (s, forced) and each FMU's size (bytes)."""
    from ..fmu.build import build_fmus

    figures = {}
    for kind in KINDS:
        start = time.perf_counter()
        fmus = build_fmus(dest / kind, force=True, host_python=kind == "host-Python")
        figures[kind] = {
            "seconds": time.perf_counter() - start,
            "fmus": fmus,
            "bytes": {model: path.stat().st_size for model, path in fmus.items()},
        }
    return figures


def cold_instantiation(fmus: dict[str, Path], tmp: Path, kind: str, runs: int = 5) -> float | None:
    """Median wall time (s) of a fresh C host process's first fmi2Instantiate and initialisation of
    the plant FMU (loading the binary, starting a Python), in a bare environment; None without a C
    compiler."""
    from ..fmu.native import FMI_HEADERS, CompilerError, find_compiler

    try:
        cc = find_compiler()
    except CompilerError:
        return None
    exe = tmp / "instantiate_host"
    if not exe.exists():
        subprocess.run(
            [*cc, "-std=c11", "-O1", f"-I{FMI_HEADERS}", "-o", str(exe), str(_HOST_SOURCE), "-ldl"],
            check=True,
            capture_output=True,
        )
    folder = tmp / f"cold_{kind}"
    with zipfile.ZipFile(fmus[PLANT]) as z:
        z.extractall(folder)
    times = []
    for _ in range(runs):
        proc = subprocess.run(
            [str(exe), str(folder), PLANT],
            capture_output=True,
            text=True,
            timeout=300,
            env={"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp")},
        )
        found = re.search(r"^seconds (\S+)$", proc.stdout, re.M)
        if proc.returncode != 0 or not found:
            raise RuntimeError(
                f"the C host could not instantiate {fmus[PLANT]}: {proc.stdout[-500:]}{proc.stderr[-500:]}"
            )
        times.append(float(found.group(1)))
    return statistics.median(times)


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import fmpy
    import numpy
    import pythonfmu

    return (
        f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}; Python "
        f"{platform.python_version()}, numpy {numpy.__version__}, fmpy {fmpy.__version__}, "
        f"pythonfmu {pythonfmu.__version__}"
    )


def run(
    build_dir: Path,
    repeats: int = 5,
    n_steps: int = 10000,
    cold: int = 3,
    plot: bool = True,
    out=print,
    callgrind_pythonfmu: bool = False,
    callgrind: bool = True,
    native_sweep: int = 6,
) -> dict[str, float]:
    """Measure everything, print the table, return the medians (µs per step, s for the cold start) and
    the native kind's figures (bench_native; with callgrind_pythonfmu the pythonfmu kind's counts too)."""
    samples, colds, builds, instantiation = _measure(build_dir, repeats, n_steps, cold, plot)
    med = {k: statistics.median(v) for k, v in samples.items()}
    cold_med = {k: statistics.median(c[k] for c in colds) for k in colds[0]} if colds else {}
    _header(out, repeats, n_steps)
    rows = _step_rows(med)
    width = max(len(r[0]) for r in rows)
    for name, value, ratio in rows:
        out(f"{name:<{width}}  {value:>14}  {ratio}")
    _print_cold(cold_med, cold, plot, out)
    figures = _print_builds(builds, instantiation, out)
    for line in bench_plan.lines(repeats=1):  # the scheduler's one plan per excursion, by horizon
        out(line)
    native = bench_native.report(build_dir, callgrind_pythonfmu, out, repeats, n_steps, native_sweep, callgrind)
    return {**med, **{f"cold_{k}": v for k, v in cold_med.items()}, **figures, **native}


def _header(out, repeats: int, n_steps: int) -> None:
    """The machine and what the medians are of: the first lines of `run` and `run_native`."""
    out(f"machine: {machine()}")
    out(f"medians of {repeats} runs of {n_steps} steps (h = 1 ms, active part of the paper case)")


def run_native(
    build_dir: Path, repeats: int = 5, n_steps: int = 10000, out=print, callgrind: bool = True
) -> dict[str, float]:
    """The native kind's lines alone (bench_native: 7, its build and instruction counts; 8, our master
    on it against its floor), without the pythonfmu kind's (1 to 6) and the sweep of both (9)."""
    _header(out, repeats, n_steps)
    return bench_native.report(build_dir, False, out, repeats, n_steps, sweep_runs=0, callgrind=callgrind)


def _measure(
    build_dir: Path, repeats: int, n_steps: int, cold: int, plot: bool
) -> tuple[dict[str, list[float]], list[dict[str, float]], dict[str, dict], dict[str, float | None]]:
    """The samples of `run`, interleaved after a warm-up: µs per step of each loop (`repeats` each),
    the phases (s) of `cold` cold starts, the build figures and the cold instantiation (s) per kind."""
    from ..cosim.scenario import resolve
    from ..fmu.build import build_fmus
    from .builtin import load_scenario

    ours = build_fmus(build_dir)  # built once: the paper case runs on these
    sc = resolve(load_scenario(), ours)
    samples: dict[str, list[float]] = {k: [] for k in ("floor", "master_pass", "in_process", "cosim", "simulate_fmu")}
    with tempfile.TemporaryDirectory(prefix="ballplate_bench_") as tmp:
        tmp = Path(tmp)
        passthrough = build_passthrough(ours, tmp)
        pass_comps, pass_conns = pass_system(passthrough)
        # warm-up: imports, first instantiation, caches
        floor_us(passthrough, 100)
        master_us(pass_comps, pass_conns, 100)
        in_process_us(100)
        master_us(sc.components, sc.connections, 100, order=sc.order)
        for _ in range(repeats):
            samples["floor"].append(floor_us(passthrough, n_steps))
            samples["master_pass"].append(master_us(pass_comps, pass_conns, n_steps))
            samples["in_process"].append(in_process_us(n_steps))
            samples["cosim"].append(master_us(sc.components, sc.connections, n_steps, order=sc.order))
            samples["simulate_fmu"].append(simulate_fmu_us(ours[PLANT], n_steps // 5))
        colds = [cold_start(build_dir, tmp, plot) for _ in range(cold)]
        builds = build_figures(tmp / "kinds")
        instantiation = {kind: cold_instantiation(builds[kind]["fmus"], tmp, kind) for kind in KINDS}
    return samples, colds, builds, instantiation


def _step_rows(med: dict[str, float]) -> list[tuple[str, str, str]]:
    """The table's rows 1 to 4 and fmpy's: name, µs per step, ratio (medians `med`, µs per step)."""
    return [
        ("1. floor: raw FMI loop, pass-through FMUs", f"{med['floor']:.1f} µs/step", ""),
        (
            "2. our master, pass-through FMUs",
            f"{med['master_pass']:.1f} µs/step",
            f"{med['master_pass'] / med['floor']:.2f} x floor (target <= 1.2)",
        ),
        ("3. in-process loop, paper case", f"{med['in_process']:.1f} µs/step", ""),
        (
            "4. co-simulation, our FMUs, paper case",
            f"{med['cosim']:.1f} µs/step",
            f"{med['cosim'] / med['in_process']:.2f} x in-process (target <= 2)",
        ),
        (
            "   fmpy.simulate_fmu, plant FMU alone",
            f"{med['simulate_fmu']:.1f} µs/step",
            f"{med['simulate_fmu'] / med['floor']:.2f} x floor",
        ),
    ]


def _print_cold(cold_med: dict[str, float], cold: int, plot: bool, out) -> None:
    """Line 5 of the table: the medians (s) of the cold start's phases over `cold` runs."""
    keys = [k for k in ("wall", "interpreter", "imports", "load", "run", "csv", "plot") if k in cold_med]
    if cold_med:
        plotted = ", with plot" if plot else ""
        out(
            f"5. cold start, `ballplate simulate` paper case (30 s at 1 ms, FMUs built{plotted}), "
            f"median of {cold}: " + ", ".join(f"{k} {cold_med[k]:.2f} s" for k in keys)
        )
    else:
        out("5. cold start: not measured (--cold 0)")


def _print_builds(builds: dict[str, dict], instantiation: dict[str, float | None], out) -> dict[str, float]:
    """Lines 6 of the table, one per kind of FMU; returns their figures (build s, bytes, instantiation s)."""
    figures = {}
    for kind in KINDS:
        sizes = ", ".join(f"{model} {size / 1e6:.2f} MB" for model, size in builds[kind]["bytes"].items())
        cold_s = instantiation[kind]
        out(
            f"6. {kind} FMUs: build {builds[kind]['seconds']:.1f} s (both), {sizes}; cold instantiation of the plant "
            "in a C host: "
            + (
                f"{cold_s * 1e3:.0f} ms (median of 5 fresh processes)"
                if cold_s is not None
                else "not measured (no C compiler)"
            )
        )
        figures[f"build_s_{kind}"] = builds[kind]["seconds"]
        figures.update({f"bytes_{kind}_{m}": b for m, b in builds[kind]["bytes"].items()})
        if cold_s is not None:
            figures[f"instantiate_s_{kind}"] = cold_s
    return figures


def rss_mb(pid: int | str = "self") -> float:
    """Resident memory of a process (MB), from /proc; nan where there is none."""
    try:
        with open(f"/proc/{pid}/status") as f:
            return next(int(line.split()[1]) / 1024 for line in f if line.startswith("VmRSS"))
    except (OSError, StopIteration):
        return float("nan")


def sweep_memory(
    build_dir: Path, runs: int = 1000, every: int = 100, stop_time: float = 0.05, out=print
) -> list[tuple[int, float, float]]:
    """Run `runs` short runs of the paper case one after another as one sweep worker does (each in the
    worker's runner child, with a time limit), and print the worker's and the child's resident
    memory every `every` runs; returns (runs done, worker MB, child MB) rows."""
    from . import sweep as sweeps

    sw = sweeps.load("robustness")
    base, data = sweeps.prepare(sw, build_dir)
    marks = []
    t0 = time.perf_counter()
    out(f"{runs} runs of {stop_time:g} s of the paper case in one sweep worker; resident memory every {every} runs")
    for k in range(runs + 1):
        if k % every == 0:
            runner = sweeps.run._RUNNER  # this worker's runner child, made by the first run with a time limit
            marks.append((k, rss_mb(), rss_mb(runner.pid) if runner and runner.pid else float("nan")))
            out(
                f"  after {k:5d} runs: worker {marks[-1][1]:6.1f} MB, its runner child {marks[-1][2]:6.1f} MB "
                f"({time.perf_counter() - t0:.0f} s)"
            )
        if k < runs:
            row = sweeps.run_one(
                {"run": k, "plant.xb0": 0.01 + 1e-5 * k}, base, stop_time, sw.step, data, run_timeout=60.0
            )
            if row["error"]:
                raise RuntimeError(f"run {k} failed: {row['error']}")
    (k0, w0, c0), (k1, w1, c1) = marks[1], marks[-1]
    out(
        f"growth from run {k0} to run {k1}: worker {w1 - w0:+.1f} MB, child {c1 - c0:+.1f} MB "
        f"({(c1 - c0) * 1024 / max(1, k1 - k0):.1f} kB per run)"
    )
    return marks
