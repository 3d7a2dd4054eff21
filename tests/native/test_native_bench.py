"""The native kind's bench figures: callgrind's instruction counts of FMUs in cs_host, and their lines."""

import shutil
import tempfile
from pathlib import Path

import pytest

from ballplate.analysis import bench_native, hosts


@pytest.fixture(scope="module")
def host(tmp_path_factory, c_toolchain) -> Path:
    if bench_native.available():
        pytest.skip(bench_native.available())
    return hosts.compile_host(tmp_path_factory.mktemp("host") / "cs_host")


def test_callgrind_counts_more_instructions_for_a_longer_run_of_the_native_plant(host, native_fmus):
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        unit = hosts.extract(native_fmus["BallPlatePlant"], tmp, "plant")
        plan = hosts.HostRun([unit], {"plant": {"q1_dot": 0.1, "q2_dot": -0.05, "q3_dot": 0.5}})
        short, long = (bench_native._instructions(host, plan, t, tmp / f"cg{t}") for t in (0.1, 0.3))
    per_step = (long - short) / 200
    assert 1_000 < per_step < 100_000  # a step of the plant: kinematics, exact rolling, a sensor reading
    assert short > 100_000  # loading and instantiating cost something


def test_the_lines_give_each_kinds_counts_and_the_ratio_to_the_native_pair():
    counts = {
        "native": bench_native.Counts(15_000.0, 40_000_000, (3.0, 6.0)),
        "pythonfmu": bench_native.Counts(540_000.0, 2_600_000_000, (3.0, 6.0)),
    }
    native, python = bench_native.lines(counts)
    assert "15,000 instructions/step" in native and "40.0 M" in native and "target <= 20,000" in native
    assert "540,000 instructions/step" in python and "(36 x and 65 x native)" in python


def test_a_kind_not_measured_says_why():
    (native, python) = bench_native.lines({"native": None}, {"native": "no valgrind"})
    assert native.endswith("not measured (no valgrind)") and python.endswith("not measured (not asked)")


def test_valgrind_missing_is_one_line_saying_what_to_install(monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert bench_native.available() == "valgrind is not installed (apt-get install valgrind)"
