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
    them takes (in a temporary folder beside copies of the pythonfmu FMUs they are made from) and
    each one's bytes."""
    import time

    from ..fmu import build, cbuild

    python = build.build_fmus(build_dir)
    with tempfile.TemporaryDirectory(prefix="ballplate_bench_native_") as tmp:
        for path in python.values():
            shutil.copy2(path, Path(tmp) / path.name)  # up to date there: only the native ones are built
        t0 = time.perf_counter()
        cbuild.build_natives(tmp)
        seconds = time.perf_counter() - t0
    fmus = cbuild.build_natives(build_dir)
    return fmus, seconds, {m: p.stat().st_size for m, p in fmus.items()}


def report(build_dir: Path, callgrind_pythonfmu: bool = False, out=print) -> dict[str, float]:
    """Print the native kind's lines of `ballplate bench` (its build, and its instruction counts beside the
    pythonfmu kind's) and return their figures."""
    from ..fmu import build, cbuild

    try:
        natives, seconds, sizes = build_figures(build_dir)
    except cbuild.NativeBuildError as exc:
        out(f"7. native FMUs: not built ({exc})")
        return {}
    out(
        f"7. native FMUs: build {seconds:.1f} s ("
        + ", ".join(f"{m} {b / 1e3:.0f} kB" for m, b in sizes.items())
        + "; the pythonfmu kind's: line 6)"
    )
    figures = {"build_s_native": seconds, **{f"bytes_native_{m}": b for m, b in sizes.items()}}
    missing = [m for m in build.FMUS if m not in natives]
    why = available()
    if missing or why:
        reason = why or f"{', '.join(missing)} has no native FMU yet"
        out(f"7. native pair in a C host (callgrind): not measured ({reason})")
        return figures
    with tempfile.TemporaryDirectory(prefix="ballplate_bench_host_") as tmp:
        host = hosts.compile_host(Path(tmp) / "cs_host")
        counts: dict[str, Counts | None] = {"native": pair_counts(host, natives)}
        counts["pythonfmu"] = pair_counts(host, build.build_fmus(build_dir)) if callgrind_pythonfmu else None
    for line in lines(counts, {"pythonfmu": "slow under callgrind: --callgrind-pythonfmu measures it"}):
        out(line)
    for kind, c in counts.items():
        if c is not None:
            figures.update({f"instructions_step_{kind}": c.per_step, f"instructions_one_step_{kind}": c.one_step})
    return figures


__all__ = ["Counts", "available", "build_figures", "lines", "pair_counts", "report"]
