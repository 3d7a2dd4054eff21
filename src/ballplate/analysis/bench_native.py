"""The native kind's figures for `ballplate bench`: instruction counts from callgrind of the FMUs in a
plain C host (cs_host, no Python in the process), side by side for the native and the pythonfmu kind.

- per step: the instructions of a run of the paper case to `t_end`, less those of the same run to
  `t_start`, over the steps between (the active part of the paper case: 3 s to 6 s by default);
- the whole process for one step: a run of one step (load, instantiate, initialise with the LQ
  design, the first plan, one step) from the process's start to its end.

Instruction counts do not depend on the machine's load, so one run of each is enough. callgrind
slows a process some 50 times: the pythonfmu kind's counts take minutes, so they are measured only
when asked (`ballplate bench --callgrind-pythonfmu`).
"""

from __future__ import annotations

import dataclasses
import re
import shutil
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from . import hosts
from .builtin import load_scenario

PER_STEP_TARGET = 20_000  # instructions per step of the native pair (issue 39)
ONE_STEP_TARGET = 60e6  # instructions of a whole process for one step


@dataclass(frozen=True)
class Counts:
    """Instructions (callgrind's Ir) of one kind of FMU pair in cs_host."""

    per_step: float  # per step between t_start and t_end
    one_step: int  # a whole process that loads, initialises and steps once
    window: tuple[float, float]  # (t_start, t_end), s


def available() -> str | None:
    """None when callgrind can run, else why not (one line)."""
    return None if shutil.which("valgrind") else "valgrind is not installed (apt-get install valgrind)"


def _instructions(host: Path, plan: hosts.HostRun, stop: float, out: Path) -> int:
    """callgrind's total of instructions of cs_host running `plan` to `stop` s."""
    hosts.run(
        host,
        dataclasses.replace(plan, stop=stop),
        prefix=["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}"],
        timeout=3600,
    )
    found = re.search(r"^(?:summary|totals):\s*(\d+)", out.read_text(), re.M)
    if found is None:
        raise hosts.HostError(f"{out}: no instruction total in callgrind's output")
    return int(found.group(1))


def pair_counts(host: Path, fmus: Mapping[str, str | Path], window: tuple[float, float] = (3.0, 6.0)) -> Counts:
    """The instruction counts of the paper case's pair `fmus` (model -> .fmu) in cs_host."""
    from ..cosim.scenario import resolve

    sc = resolve(load_scenario(), {m: str(p) for m, p in fmus.items()})
    with tempfile.TemporaryDirectory(prefix="ballplate_callgrind_") as tmp:
        tmp = Path(tmp)
        plan = hosts.from_scenario(sc, {c.name: c.fmu for c in sc.components}, tmp)
        start, end = (_instructions(host, plan, t, tmp / f"cg.{k}") for k, t in enumerate(window))
        one = _instructions(host, plan, plan.step, tmp / "cg.one")
    steps = round((window[1] - window[0]) / plan.step)
    return Counts((end - start) / steps, one, window)


def lines(counts: Mapping[str, Counts | None], why_not: Mapping[str, str] = {}) -> list[str]:  # noqa: B006
    """The bench's lines for the counts of each kind ("native", "pythonfmu"; None or missing: not
    measured, `why_not` says why)."""
    out = []
    native = counts.get("native")
    for kind in ("native", "pythonfmu"):
        c = counts.get(kind)
        if c is None:
            out.append(f"7. {kind} pair in a C host (callgrind): not measured ({why_not.get(kind, 'not asked')})")
            continue
        per, one = f"{c.per_step:,.0f}", f"{c.one_step / 1e6:,.1f} M"
        ratio = ""
        if kind == "native":
            ratio = f" (target <= {PER_STEP_TARGET:,}; whole process target <= {ONE_STEP_TARGET / 1e6:.0f} M)"
        elif native is not None:
            ratio = f" ({c.per_step / native.per_step:,.0f} x and {c.one_step / native.one_step:,.0f} x native)"
        out.append(
            f"7. {kind} pair in a C host (callgrind): {per} instructions/step ({c.window[0]:g} s to "
            f"{c.window[1]:g} s of the paper case), whole process for one step {one}{ratio}"
        )
    return out


def build_figures(build_dir: Path) -> tuple[dict[str, Path], float, dict[str, int]]:
    """The native FMUs of build_dir (built there if missing or stale), and the seconds a fresh build of
    their linux64 binaries takes (in a temporary folder beside copies of the pythonfmu FMUs they are made
    from, with an empty object cache: every source compiled) and each shipped FMU's bytes (every
    platform's binary)."""
    import os
    import time

    from ..fmu import build, cbuild, toolchain

    python = build.build_fmus(build_dir)
    with tempfile.TemporaryDirectory(prefix="ballplate_bench_native_") as tmp:
        for path in python.values():
            shutil.copy2(path, Path(tmp) / path.name)  # up to date there: only the native ones are built
        cache = os.environ.get(toolchain.OBJECT_CACHE_VARIABLE)
        os.environ[toolchain.OBJECT_CACHE_VARIABLE] = str(Path(tmp) / "objects")
        try:
            t0 = time.perf_counter()
            cbuild.build_natives(tmp, platform_names=("linux64",))
            seconds = time.perf_counter() - t0
        finally:
            if cache is None:
                del os.environ[toolchain.OBJECT_CACHE_VARIABLE]
            else:
                os.environ[toolchain.OBJECT_CACHE_VARIABLE] = cache
    fmus = cbuild.build_natives(build_dir)
    return fmus, seconds, {m: p.stat().st_size for m, p in fmus.items()}


def report(
    build_dir: Path,
    callgrind_pythonfmu: bool = False,
    out=print,
    repeats: int = 5,
    n_steps: int = 10000,
    sweep_runs: int = 6,
    callgrind: bool = True,
) -> dict[str, float]:
    """Print the native kind's lines of `ballplate bench` (7: its build, and its instruction counts beside
    the pythonfmu kind's; 8: our master on it against its native floor; 9: sweep runs of each kind) and
    return their figures."""
    from ..fmu import build, cbuild

    try:
        natives, seconds, sizes = build_figures(build_dir)
    except cbuild.NativeBuildError as exc:
        out(f"7. native FMUs: not built ({exc})")
        return {}
    out(
        f"7. native FMUs: build {seconds:.1f} s (linux64, every object compiled; the FMUs with every platform's: "
        + ", ".join(f"{m} {b / 1e3:.0f} kB" for m, b in sizes.items())
        + "; the pythonfmu kind's: line 6)"
    )
    figures = {"build_s_native": seconds, **{f"bytes_native_{m}": b for m, b in sizes.items()}}
    missing = [m for m in build.FMUS if m not in natives]
    why = available() if callgrind else "--no-callgrind"
    if missing:
        out(f"7. native pair: not measured ({', '.join(missing)} has no native FMU yet)")
        return figures
    if why is None:
        figures.update(_counted(build_dir, natives, callgrind_pythonfmu, out))
    else:
        out(f"7. native pair in a C host (callgrind): not measured ({why})")
    parts = [master_lines(build_dir, repeats, n_steps)]
    parts += [sweep_lines(build_dir, sweep_runs)] if sweep_runs else [(["9. robustness sweep: not timed"], {})]
    for part, more in parts:
        for line in part:
            out(line)
        figures.update(more)
    return figures


PASSTHROUGH = Path(__file__).with_name("passthrough_fmu.c")


def build_passthrough(build_dir: Path, dest: Path) -> dict[str, Path]:
    """Native pass-through FMUs of every model with a native FMU, into dest: the model's variables
    over the FMU core, a step that computes nothing (passthrough_fmu.c)."""
    from ..fmu import build, cbuild

    return {
        m: cbuild.build_native(m, build_dir, adapter=PASSTHROUGH, out=dest / f"{m}.fmu")
        for m in build.FMUS
        if cbuild.available(m)
    }


def _counted(build_dir: Path, natives: Mapping[str, Path], callgrind_pythonfmu: bool, out) -> dict[str, float]:
    """Line 7's instruction counts of the native pair (and the pythonfmu pair's if asked), printed; their figures."""
    from ..fmu import build

    with tempfile.TemporaryDirectory(prefix="ballplate_bench_host_") as tmp:
        host = hosts.compile_host(Path(tmp) / "cs_host")
        counts: dict[str, Counts | None] = {"native": pair_counts(host, natives)}
        counts["pythonfmu"] = pair_counts(host, build.build_fmus(build_dir)) if callgrind_pythonfmu else None
    for line in lines(counts, {"pythonfmu": "slow under callgrind: --callgrind-pythonfmu measures it"}):
        out(line)
    figures = {}
    for kind, c in counts.items():
        if c is not None:
            figures.update({f"instructions_step_{kind}": c.per_step, f"instructions_one_step_{kind}": c.one_step})
    return figures


MASTER_TARGET = 1.3  # the native pair through our master over its floor with native pass-through FMUs
SWEEP_TARGET = 5.0  # the pythonfmu kind's wall time of sweep runs over the native kind's


def master_lines(build_dir: Path, repeats: int, n_steps: int) -> tuple[list[str], dict[str, float]]:
    """Line 8: µs per step of our master on the native pair (paper case) and on native pass-through
    FMUs of the same variables (its floor there), interleaved, medians of `repeats`."""
    import statistics

    from ..cosim.scenario import resolve
    from .bench import master_us
    from .builtin import built_in_fmus

    with tempfile.TemporaryDirectory(prefix="ballplate_bench_pass_") as tmp:
        systems = {
            "native": built_in_fmus(build_dir, native=True),
            "pass": build_passthrough(build_dir, Path(tmp)),
        }
        scs = {k: resolve(load_scenario(), {m: str(p) for m, p in f.items()}) for k, f in systems.items()}
        samples: dict[str, list[float]] = {k: [] for k in scs}
        for sc in scs.values():  # warm-up
            master_us(sc.components, sc.connections, 100, order=sc.order)
        for _ in range(repeats):
            for k, sc in scs.items():
                samples[k].append(master_us(sc.components, sc.connections, n_steps, order=sc.order))
    med = {k: statistics.median(v) for k, v in samples.items()}
    ratio = med["native"] / med["pass"]
    return [
        f"8. our master, native pass-through FMUs (its floor with native FMUs)  {med['pass']:.1f} µs/step",
        f"8. our master, native pair, paper case  {med['native']:.1f} µs/step  {ratio:.2f} x that floor "
        f"(target <= {MASTER_TARGET})",
    ], {"master_pass_native": med["pass"], "cosim_native": med["native"]}


def sweep_lines(build_dir: Path, runs: int) -> tuple[list[str], dict[str, float]]:
    """Line 9: the wall time of the first `runs` runs of the robustness sweep, one after another as a
    sweep worker runs them, with each kind, and whether their rows are the same."""
    import time

    from . import sweep as sweeps

    sw = sweeps.load("robustness")
    todo = sw.runs()[:runs]
    seconds, rows = {}, {}
    for kind in ("native", "pythonfmu"):
        base, data = sweeps.prepare(sw, build_dir, kind == "native")
        t0 = time.perf_counter()
        rows[kind] = [sweeps.run_one(r, base, sw.stop_time, sw.step, data) for r in todo]
        seconds[kind] = time.perf_counter() - t0
    same = all(
        {k: repr(v) for k, v in a.items() if k != "wall_time"} == {k: repr(v) for k, v in b.items() if k != "wall_time"}
        for a, b in zip(rows["native"], rows["pythonfmu"])
    )
    speedup = seconds["pythonfmu"] / seconds["native"]
    return [
        f"9. robustness sweep, first {runs} runs in one worker: native {seconds['native']:.2f} s, pythonfmu "
        f"{seconds['pythonfmu']:.2f} s: {speedup:.1f} x faster (target >= {SWEEP_TARGET:g}), "
        f"{'the same rows' if same else 'ROWS DIFFER'}"
    ], {"sweep_s_native": seconds["native"], "sweep_s_pythonfmu": seconds["pythonfmu"], "sweep_same_rows": same}


__all__ = [
    "Counts",
    "available",
    "build_figures",
    "build_passthrough",
    "lines",
    "master_lines",
    "pair_counts",
    "report",
    "sweep_lines",
]
