"""What a sweep promises, each backed here: every run gives exactly one row; a failed or timed-out
run is a row with its error, and the sweep completes; a killed worker loses no row and doubles
none; --resume after a killed client completes the sweep with no row twice; a TLS scheduler gives
the local rows and refuses a client without a certificate. Besides: a worker's memory stays flat."""

import csv
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from ballplate.analysis import bench
from ballplate.analysis import sweep as sweeps
from ballplate.analysis.sweep.runner import Runner
from helpers.dask_cluster import external_cluster, tls_files

HANGING = '''
import time

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial


class HangingPlant(Fmi2Slave):
    """Plant-shaped (the outputs a run's summary reads); its doStep blocks for good from t = hang_at."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.hang_at = 1e9
        self.register_variable(Real("hang_at", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                    initial=Fmi2Initial.exact))
        for name, value in (("xb", 0.01), ("yb", 0.0), ("xe", 0.0), ("ye", 0.35), ("theta_e", 0.0)):
            setattr(self, name, value)
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous, initial=Fmi2Initial.exact))

    def do_step(self, t, h):
        while t >= self.hang_at:
            time.sleep(1.0)
        self.xb = 0.01 * (1.0 - t)
        return True
'''


def ballplate(*args, cwd, **kw):
    return subprocess.run(
        [sys.executable, "-m", "ballplate", *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=600, **kw
    )


def csv_runs(path: Path) -> list[int]:
    with open(path, newline="") as f:
        return [int(float(r["run"])) for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def hanging(tmp_path_factory):
    """A sweep of two runs of the hanging plant: run 0 blocks at t = 0.05 s, run 1 does not."""
    from pythonfmu.builder import FmuBuilder

    d = tmp_path_factory.mktemp("hanging")
    (d / "hanging_plant.py").write_text(HANGING)
    FmuBuilder.build_FMU(d / "hanging_plant.py", dest=d, needsExecutionTool=False)
    sys.modules.pop("hanging_plant", None)
    (d / "hang.toml").write_text(
        '[experiment]\nstop_time = 0.2\nstep = 0.001\n[components.plant]\nfmu = "HangingPlant.fmu"\n'
    )
    (d / "sweep.toml").write_text(
        '[sweep]\nname = "hang"\nscenario = "hang.toml"\nstop_time = 0.2\n'
        '[axes]\n"plant.hang_at" = { grid = [0.05, 1e9] }\n'
    )
    return d


def test_a_run_that_never_returns_is_a_row_timed_out_and_the_sweep_completes(hanging, fmus):
    build = Path(fmus["BallPlatePlant"]).parent
    t0 = time.monotonic()
    rows = sweeps.run_sweep(
        sweeps.load(hanging / "sweep.toml"), build, hanging / "out.parquet", workers=1, progress=False, run_timeout=5.0
    )
    assert time.monotonic() - t0 < 60
    by_run = {r["run"]: r for r in rows}
    assert sorted(by_run) == [0, 1]
    stuck, fine = by_run[0], by_run[1]
    assert stuck["error"].startswith("timed out after 5 s (at t = ") and 0.02 <= stuck["sim_time"] <= 0.05
    assert fine["error"] == "" and fine["sim_time"] == pytest.approx(0.2)  # on the same worker, after the stop
    assert csv_runs(hanging / "out.csv") in ([0, 1], [1, 0])


def test_the_run_timeout_option_is_given_in_seconds_and_0_is_none(hanging, fmus):
    proc = ballplate(
        "sweep",
        "sweep.toml",
        "--workers",
        "1",
        "--run-timeout",
        "5",
        "--out",
        "cli.parquet",
        "--build-dir",
        Path(fmus["BallPlatePlant"]).parent,
        cwd=hanging,
    )
    assert proc.returncode == 0, proc.stderr
    assert "timed out after 5 s" in proc.stdout
    assert sweeps.default_timeout(sweeps.load(hanging / "sweep.toml")) == 60.0  # 10 x 0.2 s, at least a minute
    assert sweeps.default_timeout(sweeps.load("robustness")) == 300.0


def _sleep_then(seconds, value, report):
    report({"sim_time": 0.5})
    time.sleep(seconds)
    return value


def test_the_runner_stops_a_job_past_its_limit_and_runs_the_next_one_in_a_new_child():
    runner = Runner()
    try:
        assert runner.run(_sleep_then, (0.0, "a"), 30) == ("done", "a")
        first = runner.pid
        assert runner.run(_sleep_then, (3600, "b"), 1.0) == ("timeout", {"sim_time": 0.5})
        assert runner.pid is None
        assert runner.run(_sleep_then, (0.0, "c"), 30) == ("done", "c") and runner.pid != first
    finally:
        runner.stop()


def test_a_runner_child_killed_from_outside_is_a_run_whose_process_ended():
    runner = Runner()
    try:
        runner.run(_sleep_then, (0.0, "a"), 30)
        pid = runner.pid
        killer = subprocess.Popen([sys.executable, "-c", f"import os, signal, time; time.sleep(1); os.kill({pid}, 9)"])
        assert runner.run(_sleep_then, (3600, "b"), 30)[0] == "died"
        killer.wait()
    finally:
        runner.stop()


# -- clusters started by hand ----------------------------------------------------------------
SWEEP = textwrap.dedent("""
    [sweep]
    name = "eight"
    samples = 8
    seed = 5
    stop_time = 12.0

    [axes]
    "plant.xb0" = { uniform = [-0.02, 0.02] }
""")


@pytest.fixture(scope="module")
def eight(tmp_path_factory, fmus):
    d = tmp_path_factory.mktemp("eight")
    (d / "eight.toml").write_text(SWEEP)
    sw = sweeps.load(d / "eight.toml")
    base, data = sweeps.prepare(sw, Path(fmus["BallPlatePlant"]).parent)
    sequential = {r["run"]: sweeps.run_one(r, base, sw.stop_time, sw.step, data) for r in sw.runs()}
    return d, sequential


def assert_the_rows_of_sequential_runs(rows, sequential):
    assert sorted(r["run"] for r in rows) == sorted(sequential)  # each run exactly once
    for r in rows:
        want = sequential[r["run"]]
        assert r["error"] == want["error"] == ""
        assert r["t_1e6"] == want["t_1e6"] and r["final_chi"] == want["final_chi"]


def test_a_worker_killed_half_way_loses_no_row_and_doubles_none(eight, fmus, tmp_path):
    folder, sequential = eight
    with external_cluster(2, tmp_path) as (address, workers):
        client = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "ballplate",
                "sweep",
                str(folder / "eight.toml"),
                "--scheduler",
                address,
                "--out",
                str(tmp_path / "eight.parquet"),
                "--build-dir",
                str(Path(fmus["BallPlatePlant"]).parent),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        _wait_for_rows(tmp_path / "eight.csv", 2, client)
        os.killpg(workers[0].pid, signal.SIGKILL)  # the worker and whatever it runs
        out, err = client.communicate(timeout=600)
    assert client.returncode == 0, err
    assert_the_rows_of_sequential_runs(sweeps.read_rows(tmp_path / "eight.csv"), sequential)


def test_resume_after_a_killed_client_completes_the_sweep_with_no_row_twice(eight, fmus, tmp_path):
    folder, sequential = eight
    args = [
        sys.executable,
        "-m",
        "ballplate",
        "sweep",
        str(folder / "eight.toml"),
        "--workers",
        "1",
        "--out",
        str(tmp_path / "eight.parquet"),
        "--build-dir",
        str(Path(fmus["BallPlatePlant"]).parent),
    ]
    client = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    _wait_for_rows(tmp_path / "eight.csv", 3, client)
    os.killpg(client.pid, signal.SIGKILL)  # the client, its local cluster and their children
    client.wait()
    before = csv_runs(tmp_path / "eight.csv")
    assert 3 <= len(before) < 8
    proc = subprocess.run([*args, "--resume"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    runs = csv_runs(tmp_path / "eight.csv")
    assert runs[: len(before)] == before and sorted(runs) == list(range(8))  # kept, completed, none twice
    assert_the_rows_of_sequential_runs(sweeps.read_rows(tmp_path / "eight.csv"), sequential)


def _wait_for_rows(csv_path: Path, n: int, proc: subprocess.Popen, seconds: float = 300) -> None:
    deadline = time.monotonic() + seconds
    while not (csv_path.exists() and len(csv_path.read_text().splitlines()) > n):
        if proc.poll() is not None:
            raise AssertionError(f"the sweep ended early: {proc.communicate()}")
        if time.monotonic() > deadline:
            raise AssertionError(f"fewer than {n} rows in {seconds} s")
        time.sleep(0.1)


@pytest.fixture(scope="module")
def tls(tmp_path_factory):
    return tls_files(tmp_path_factory.mktemp("tls"))


def test_a_sweep_on_a_tls_scheduler_gives_the_local_rows_and_a_client_without_certificate_is_refused(
    eight, fmus, tls, tmp_path
):
    folder, sequential = eight
    build = Path(fmus["BallPlatePlant"]).parent
    with external_cluster(2, tmp_path, tls=tls) as (address, _):
        assert address.startswith("tls://")
        proc = ballplate(
            "sweep",
            folder / "eight.toml",
            "--scheduler",
            address,
            "--out",
            tmp_path / "tls.parquet",
            "--tls-ca",
            tls["ca.pem"],
            "--tls-cert",
            tls["node.pem"],
            "--tls-key",
            tls["node.key"],
            "--build-dir",
            build,
            cwd=tmp_path,
        )
        assert proc.returncode == 0, proc.stderr
        assert_the_rows_of_sequential_runs(sweeps.read_rows(tmp_path / "tls.csv"), sequential)
        refused = ballplate(
            "sweep",
            folder / "eight.toml",
            "--scheduler",
            address,
            "--out",
            tmp_path / "no.parquet",
            "--build-dir",
            build,
            cwd=tmp_path,
            env={k: v for k, v in os.environ.items() if not k.startswith("DASK_")},
        )
    assert refused.returncode == 1
    line = refused.stderr.strip().splitlines()
    assert len(line) == 1 and line[0].startswith(
        "ballplate sweep: error: cannot connect to the Dask scheduler at tls://"
    )
    assert "--tls-ca, --tls-cert and --tls-key" in line[0]
    assert not (tmp_path / "no.csv").exists() or csv_runs(tmp_path / "no.csv") == []


def test_a_workers_memory_stays_flat_over_many_runs(fmus):
    # the figure in docs/sweeps.md comes from `ballplate bench --sweep-runs 1000`; here 60 runs, to see that
    # the FMUs are unpacked once per process (not once per run, which mapped 0.65 MB more each run: 20 MB
    # over the last 30). Once warm a run costs the child 4 kB on 3.11 and 16-20 kB on 3.13 (350 runs measured).
    out = []
    marks = bench.sweep_memory(Path(fmus["BallPlatePlant"]).parent, runs=60, every=30, out=out.append)
    (_, worker_30, child_30), (_, worker_60, child_60) = marks[1], marks[-1]
    assert child_60 - child_30 < 6.0  # MB over 30 runs, under a third of the per-run unpacking's 20 MB
    assert worker_60 - worker_30 < 3.0
    assert "resident memory" in out[0]
