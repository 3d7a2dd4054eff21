"""A Debian 11 root (glibc 2.31, the level of Ubuntu 20.04, SLES 15 and RHEL 8's generation) to run
binaries in by chroot: made once with `debootstrap --variant=minbase bullseye` from Debian's packages
and kept (.ci/run makes it; a test makes it when it can). Needs root."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(os.environ.get("BALLPLATE_DEBIAN11_ROOT", "/var/cache/ballplate/bullseye"))
MIRROR = os.environ.get("BALLPLATE_DEBIAN_MIRROR", "http://deb.debian.org/debian")


def _ready(root: Path) -> bool:
    return (root / "usr" / "bin" / "env").exists() and (root / "tmp").is_dir()


def debian11_root() -> Path:
    """The root's path; made here if missing (root and debootstrap needed), else pytest.skip saying why."""
    if _ready(ROOT):
        return ROOT
    if os.geteuid() != 0:
        pytest.skip(f"no Debian 11 root at {ROOT}, and making one (debootstrap, chroot) needs root")
    if shutil.which("debootstrap") is None:
        pytest.skip(f"no Debian 11 root at {ROOT} and no debootstrap to make one (apt-get install debootstrap)")
    partial = ROOT.with_name(ROOT.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.parent.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(
        ["debootstrap", "--variant=minbase", "bullseye", str(partial), MIRROR],
        capture_output=True,
        text=True,
        timeout=1200,
    )
    if proc.returncode != 0:
        pytest.skip(f"debootstrap of Debian 11 from {MIRROR} failed (no registry?): {proc.stderr.strip()[-300:]}")
    partial.rename(ROOT)
    return ROOT


def glibc_of(root: Path) -> str:
    """The root's glibc version, as its ldd prints it ('2.31')."""
    out = subprocess.run(["chroot", str(root), "ldd", "--version"], capture_output=True, text=True).stdout
    return out.splitlines()[0].rsplit(" ", 1)[-1]
