"""The native FMUs on each platform: the paper case's first 12 s in cs_host built for the platform, its
binaries run here (x86_64 Linux), under Wine (win64) and under qemu-user (aarch64-linux), compared with
the linux64 run: the settling time, the run's wall time, the largest relative difference from the
linux64 outputs (xb, yb, xe, ye, theta_e, mu3: |a - b| / max(1, |b|)) and where, the last row's, and
how many rows are the same bits.

    python -m ballplate.analysis.bench_platforms [--build-dir BUILD]

A platform that cannot run here is reported with what to install (hosts/launchers.py).
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from ..cosim import scenario
from ..fmu import build, cbuild, platforms
from ..model.reference import time_to
from . import builtin, hosts
from .hosts import launchers

RECORD = ("plant.xb", "plant.yb", "plant.xe", "plant.ye", "plant.theta_e", "controller.mu3")
STOP = 12.0  # s: past the paper's settling time (9.524 s)


def paper_rows(fmus: dict[str, str], fmi: int, platform: str, host: Path, work: Path, wine_prefix: Path):
    """The paper case's rows (t and RECORD) from `fmus` run by `host` (cs_host of `platform`) and the
    run's wall time (s)."""
    sc = builtin.load_scenario()
    sc = scenario.resolve(builtin.for_fmi3(sc) if fmi == 3 else sc, fmus)
    plan = hosts.from_scenario(sc, {c.name: c.fmu for c in sc.components}, work / f"units-{fmi}-{platform}", RECORD)
    launcher = launchers.find(platform, wine_prefix)
    started = time.perf_counter()
    rows, _ = hosts.run(host, dataclasses.replace(plan, stop=STOP), prefix=launcher.prefix, env=launcher.env)
    return np.array(rows[0]), time.perf_counter() - started


def settling_time(rows: np.ndarray) -> float:
    """From when |chi| stays within 1e-6 (s)."""
    t, xb, yb, xe, ye, theta_e = rows[:, :6].T
    return time_to(t, np.sqrt(xb**2 + yb**2 + xe**2 + (ye - 0.35) ** 2 + theta_e**2), 1e-6)


def compare(rows: np.ndarray, reference: np.ndarray) -> str:
    """One line: the largest relative difference from the reference and its time, the last row's, the
    rows of the same bits."""
    relative = np.abs(rows - reference) / np.maximum(1.0, np.abs(reference))
    at = rows[relative.max(axis=1).argmax(), 0]
    same = int((rows == reference).all(axis=1).sum())
    return (
        f"largest difference {relative.max():.2g} (t = {at:.3f} s), last row {relative[-1].max():.2g}, "
        f"{same} of {len(rows)} rows the same bits"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m ballplate.analysis.bench_platforms", description=__doc__)
    parser.add_argument("--build-dir", type=Path, default=build.DEFAULT_DEST)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="ballplate_platforms_") as tmp:
        work = Path(tmp)
        exe = {}
        for name, p in platforms.PLATFORMS.items():
            exe[name] = hosts.compile_host(work / name / ("cs_host.exe" if p.windows else "cs_host"), name)
        for fmi in (2, 3):
            fmus = {m: str(f) for m, f in cbuild.build_natives(args.build_dir, fmi=fmi).items()}
            reference, seconds = paper_rows(fmus, fmi, "linux64", exe["linux64"], work, work / "wine")
            print(f"FMI {fmi}.0 linux64: settles at {settling_time(reference):.3f} s ({seconds:.1f} s)")
            for name in platforms.PLATFORMS:
                if name == "linux64":
                    continue
                try:
                    rows, seconds = paper_rows(fmus, fmi, name, exe[name], work, work / "wine")
                except launchers.Unavailable as exc:
                    print(f"FMI {fmi}.0 {name}: not run ({exc})")
                    continue
                print(
                    f"FMI {fmi}.0 {name}: settles at {settling_time(rows):.3f} s ({seconds:.1f} s); "
                    f"{compare(rows, reference)}"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
