"""Running a command under valgrind and finding invalid memory accesses inside an FMU binary."""

import os
import re
import shutil
import subprocess

VALGRIND = shutil.which("valgrind")


def fmu_binary_errors(
    cmd: list[str], timeout: float = 600, env: dict[str, str] | None = None
) -> tuple[subprocess.CompletedProcess, list[str]]:
    """Run cmd under valgrind (PYTHONMALLOC=malloc, so Python's allocator does not hide the heap), in env
    (default: this process's); return the process and the error records whose stack passes through an
    FMU's binary (the loader or pythonfmu's wrapper)."""
    env = dict(os.environ if env is None else env, PYTHONMALLOC="malloc")
    proc = subprocess.run(
        [VALGRIND, "--error-limit=no", *cmd], capture_output=True, text=True, timeout=timeout, env=env
    )
    records = re.split(r"\n==\d+== \n", proc.stderr)
    bad = [
        r
        for r in records
        if re.search(r"Invalid (read|write|free)|Mismatched free", r)
        and ("binaries/linux64/" in r or "binaries/x86_64-linux/" in r)
    ]
    return proc, bad
