"""A machine with no Python, for one command: a private mount namespace (`unshare -m`, as root) in
which every Python interpreter, libpython, standard library, pyenv and virtual environment of this
machine is hidden: an empty tmpfs over each folder that holds a standard library or an environment,
/dev/null over each python executable and libpython. They are found by name over the whole file
system (executables python*, files libpython*.so*, folders with os.py named pythonX.Y, folders with a
pyvenv.cfg), not listed by hand; what lies under `keep` (the test's own files) stays.

`why_not()` says why this machine cannot do it (not root, no unshare); `run` proves inside, before
the command, that `python3` cannot start and that no libpython is readable (but the runtimes of
unpacked self-contained FMUs, binaries/PLATFORM/python/, which only their own loader uses), and
fails otherwise.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

PRUNE = ("/proc", "/sys", "/dev", "/run")
_PY_DIR = re.compile(r"^python\d+(\.\d+)?t?$")


def why_not() -> str | None:
    """Why a no-Python namespace cannot be made here; None if it can."""
    if os.geteuid() != 0:
        return "hiding every Python needs a private mount namespace, which needs root (CI runs as root)"
    if shutil.which("unshare") is None or shutil.which("mount") is None:
        return "unshare or mount (util-linux) is not installed"
    return None


def _find(root: str, prune: tuple[str, ...]) -> tuple[str, ...]:
    skip = "\\( " + " -o ".join(f"-path {shlex.quote(p)}" for p in prune) + " \\) -prune -o " if prune else ""
    cmd = (
        f"find {shlex.quote(root)} {skip}\\( -name 'python*' -o -name 'libpython[0-9]*.so*' "
        "-o -name pyvenv.cfg \\) -print 2>/dev/null"
    )
    return tuple(subprocess.run(["sh", "-c", cmd], capture_output=True, text=True).stdout.splitlines())


@lru_cache(maxsize=1)
def _found_outside_tmp() -> tuple[str, ...]:
    return _find("/", (*PRUNE, tempfile.gettempdir()))


def _found() -> tuple[str, ...]:
    """Every candidate path; the temporary folder is searched anew each time (tests unpack FMUs there)."""
    return _found_outside_tmp() + _find(tempfile.gettempdir(), ())


def hidden(keep: tuple[Path, ...]) -> tuple[list[str], list[str]]:
    """(folders to cover with tmpfs, files to cover with /dev/null), outside `keep`."""
    keep_paths = tuple(str(Path(k).resolve()) for k in keep)

    def kept(path: str) -> bool:
        return any(path == k or path.startswith(k + "/") for k in keep_paths)

    folders, files = set(), set()
    pyenv = os.environ.get("PYENV_ROOT") or str(Path.home() / ".pyenv")
    if Path(pyenv).is_dir():
        folders.add(str(Path(pyenv).resolve()))
    for found in _found():
        path = Path(found)
        try:
            real = path.resolve()
        except OSError:
            continue
        if kept(str(real)) or kept(found):
            continue
        if path.name == "pyvenv.cfg":
            folders.add(str(real.parent))
        elif real.is_dir() and _PY_DIR.match(path.name) and (real / "os.py").is_file():
            folders.add(str(real))
        elif real.is_file() and (path.name.startswith("libpython") or os.access(real, os.X_OK)):
            files.add(str(real))
    folders = {f for f in folders if not any(f != g and f.startswith(g + "/") for g in folders)}
    files = {f for f in files if not any(f.startswith(g + "/") for g in folders)}
    return sorted(folders), sorted(files)


def script(command: list[str], keep: tuple[Path, ...]) -> str:
    """The shell script that hides every Python, proves it, then runs command."""
    folders, files = hidden(keep)
    lines = [
        "set -e",
        # cover PATH MOUNT-ARGS: mount over PATH; a PATH gone since it was found (a test on another worker
        # removed its unpacked FMU) needs no hiding, and says nothing; any other failure is reported
        "cover() {",
        "  p=$1; shift",
        '  err=$(mount "$@" "$p" 2>&1) || [ ! -e "$p" ] || { echo "$err" >&2; exit 1; }',
        "}",
    ]
    lines += [f"cover {shlex.quote(f)} -t tmpfs -o size=1m,mode=0755 ballplate-no-python" for f in folders]
    lines += [f"cover {shlex.quote(f)} --bind /dev/null" for f in files]
    lines += ["if python3 -c 'print(1)' >/dev/null 2>&1; then echo 'no-python: python3 still starts' >&2; exit 97; fi"]
    lines += [
        f"if {shlex.quote(f)} -c 'print(1)' >/dev/null 2>&1; then echo 'no-python: {f} still starts' >&2; exit 97; fi"
        for f in files
        if "libpython" not in Path(f).name
    ]
    keep_patterns = "|".join(shlex.quote(str(Path(k).resolve())) + "/*" for k in keep)
    lines += [
        "for f in $(find / \\( -path /proc -o -path /sys -o -path /dev -o -path /run \\) -prune -o "
        "\\( -name os.py -o -name 'libpython[0-9]*.so*' \\) -type f -size +0 -print 2>/dev/null); do",
        f'  case "$f" in {keep_patterns}|*/binaries/*/python/libpython*) ;;',
        '  */os.py) echo "no-python: a standard library is readable: $f" >&2; exit 98;;',
        '  *) echo "no-python: $f is readable" >&2; exit 98;; esac',
        "done",
        "echo no-python: hidden",
        "exec " + shlex.join(command),
    ]
    return "\n".join(lines) + "\n"


def run(command: list[str], keep: tuple[Path, ...], **kwargs) -> subprocess.CompletedProcess:
    """command in a mount namespace with no Python but under keep; its stdout starts 'no-python: hidden'."""
    return subprocess.run(
        ["unshare", "-m", "--propagation", "private", "sh", "-c", script(command, keep)],
        capture_output=True,
        text=True,
        **kwargs,
    )
