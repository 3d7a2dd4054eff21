"""What runs a platform's executables on this machine: itself (x86_64 Linux), Wine (win64) or qemu-user
(aarch64-linux, with the arm64 C library of Debian's multiarch packages).

`find(platform, prefix_dir)` gives a Launcher (the command before the executable and its environment)
or raises Unavailable saying what to install. Debian's packages: `apt-get install wine64` (run as
/usr/lib/wine/wine64 when `wine64` is not on PATH); `dpkg --add-architecture arm64 && apt-get update
&& apt-get install qemu-user libc6:arm64`.
"""

from __future__ import annotations

import os
import platform as host_platform
import shutil
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

WINE = ("wine64", "/usr/lib/wine/wine64", "wine")  # the first found runs win64 executables
QEMU_AARCH64 = ("qemu-aarch64", "qemu-aarch64-static")
ARM64_LOADER = Path("/lib/ld-linux-aarch64.so.1")  # libc6:arm64's dynamic loader


class Unavailable(RuntimeError):
    """This machine cannot run the platform's executables: what to install."""


@dataclass(frozen=True)
class Launcher:
    """How to run an executable of a platform here: `prefix` goes before it, `env` is its environment
    (None: this process's)."""

    platform: str
    prefix: tuple[str, ...] = ()
    env: Mapping[str, str] | None = None


def _first(names) -> str | None:
    for name in names:
        found = shutil.which(name) if not os.path.isabs(name) else (name if os.access(name, os.X_OK) else None)
        if found:
            return found
    return None


def find(platform: str, prefix_dir: str | os.PathLike | None = None) -> Launcher:
    """The Launcher of `platform` (linux64, win64, aarch64-linux) on this machine; `prefix_dir` is the
    Wine prefix to use (made on first use, about 10 s; None: Wine's default, ~/.wine). Unavailable
    with what to install when there is none."""
    machine = host_platform.machine().lower()
    if platform == "linux64":
        if machine not in ("x86_64", "amd64") or not os.path.isdir("/proc"):
            raise Unavailable(f"linux64 executables need an x86_64 Linux machine, not {machine}")
        return Launcher(platform)
    if platform == "win64":
        wine = _first(WINE)
        if wine is None:
            raise Unavailable("no Wine to run win64 executables: apt-get install --no-install-recommends wine64")
        env = dict(os.environ, WINEDEBUG="-all")
        if prefix_dir is not None:
            env["WINEPREFIX"] = str(prefix_dir)
        return Launcher(platform, (wine,), env)
    if platform == "aarch64-linux":
        if machine in ("aarch64", "arm64"):
            return Launcher(platform)
        qemu = _first(QEMU_AARCH64)
        if qemu is None or not ARM64_LOADER.exists():
            raise Unavailable(
                "no qemu-user with the arm64 C library to run aarch64 executables: dpkg --add-architecture arm64 "
                "&& apt-get update && apt-get install --no-install-recommends qemu-user libc6:arm64"
            )
        return Launcher(platform, (qemu, "-L", "/"))
    raise Unavailable(f"platform {platform!r}: must be linux64, win64 or aarch64-linux")


__all__ = ["Launcher", "Unavailable", "find"]
