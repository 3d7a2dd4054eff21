"""A Dask scheduler and workers started by hand, as on a real cluster (processes of their own, no nanny)."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

DASK = str(Path(sys.executable).with_name("dask"))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def tls_files(folder: Path) -> dict[str, Path]:
    """A CA and one certificate signed by it (for the scheduler, the workers and the client), with openssl."""
    f = {name: folder / name for name in ("ca.pem", "ca.key", "node.pem", "node.key", "node.csr")}
    run = lambda *args: subprocess.run(["openssl", *args], check=True, capture_output=True)  # noqa: E731
    run(
        "req",
        "-x509",
        "-newkey",
        "rsa:2048",
        "-nodes",
        "-keyout",
        f["ca.key"],
        "-out",
        f["ca.pem"],
        "-days",
        "2",
        "-subj",
        "/CN=ballplate test CA",
    )
    run(
        "req",
        "-newkey",
        "rsa:2048",
        "-nodes",
        "-keyout",
        f["node.key"],
        "-out",
        f["node.csr"],
        "-subj",
        "/CN=127.0.0.1",
    )
    run(
        "x509",
        "-req",
        "-in",
        f["node.csr"],
        "-CA",
        f["ca.pem"],
        "-CAkey",
        f["ca.key"],
        "-CAcreateserial",
        "-out",
        f["node.pem"],
        "-days",
        "2",
    )
    return f


def _tls_args(tls: dict | None) -> list[str]:
    if tls is None:
        return []
    return ["--tls-ca-file", str(tls["ca.pem"]), "--tls-cert", str(tls["node.pem"]), "--tls-key", str(tls["node.key"])]


@contextlib.contextmanager
def external_cluster(workers: int, cwd: Path, tls: dict | None = None):
    """(scheduler address, worker processes); everything is killed on the way out."""
    port = free_port()
    protocol = "tls" if tls else "tcp"
    address = f"{protocol}://127.0.0.1:{port}"
    procs = []
    log = open(cwd / "dask.log", "w")
    try:
        procs.append(
            subprocess.Popen(
                [
                    DASK,
                    "scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(port),
                    "--no-dashboard",
                    "--protocol",
                    protocol,
                    *_tls_args(tls),
                ],
                cwd=cwd,
                stdout=log,
                stderr=log,
                start_new_session=True,
            )
        )
        _wait_for_port(port)
        ready = cwd / "dask.log"
        for _ in range(workers):
            procs.append(
                subprocess.Popen(
                    [DASK, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard", *_tls_args(tls)],
                    cwd=cwd,
                    stdout=log,
                    stderr=log,
                    start_new_session=True,
                )
            )
        deadline = time.monotonic() + 60
        while ready.read_text().count("Registered to:") < workers:
            if time.monotonic() > deadline:
                raise RuntimeError(f"the workers did not register:\n{ready.read_text()[-3000:]}")
            time.sleep(0.2)
        yield address, procs[1:]
    finally:
        for p in procs:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            p.wait()
        log.close()


def _wait_for_port(port: int, seconds: float = 30) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise RuntimeError(f"no scheduler on port {port}")
