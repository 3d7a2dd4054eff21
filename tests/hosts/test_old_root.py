"""The FMUs in a Debian 11 root (glibc 2.31: the level of Ubuntu 20.04, SLES 15 and RHEL 8's
generation), run by cs_host inside it by chroot. The root is made once by debootstrap and kept
(helpers/oldroot.py; .ci/run makes it); without root or Debian's registry these skip and say why.

The pythonfmu kind carries a CPython built against glibc 2.35, so it cannot load there: the host
must say so in a line that names the missing symbol version, never crash. The native kind (built
for glibc 2.17) is the one meant to run there: its plant runs inside as outside, to round-off (the
root's libm is glibc 2.31's), and the native pair (plant and controller) runs the paper case there and
settles when it does outside, at 9.524 s."""

import dataclasses
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

from ballplate.analysis import builtin, hosts
from ballplate.cosim import scenario
from ballplate.fmu import toolchain
from ballplate.model.reference import time_to
from helpers.oldroot import debian11_root, glibc_of


@pytest.fixture(scope="module")
def root():
    return debian11_root()


@pytest.fixture(scope="module")
def host(tmp_path_factory, c_toolchain):
    return hosts.compile_host(tmp_path_factory.mktemp("host") / "cs_host")


def test_the_root_has_the_glibc_of_debian_11(root):
    assert glibc_of(root) == "2.31"


def test_the_pythonfmu_kind_is_refused_in_the_root_with_the_glibc_it_needs(root, host, fmus):
    sc = dataclasses.replace(scenario.resolve(builtin.load_scenario(), fmus), stop_time=0.01)
    with tempfile.TemporaryDirectory(prefix="units_", dir=root / "tmp") as units:
        plan = hosts.from_scenario(sc, {c.name: c.fmu for c in sc.components}, Path(units))
        with pytest.raises(hosts.HostError, match=r"version `GLIBC_2\.3[2-5]' not found"):
            hosts.run(host, plan, root=root)


@pytest.fixture(scope="module")
def natives(native_fmus) -> dict[str, Path]:
    """The session's native FMUs, the plant and the controller."""
    return {model: Path(path) for model, path in native_fmus.items()}


@pytest.fixture(scope="module")
def native_plant(natives) -> Path:
    return natives["BallPlatePlant"]


@pytest.mark.parametrize("model", ["BallPlatePlant", "TimeStateController"])
def test_the_native_fmu_needs_nothing_newer_than_glibc_2_17(natives, tmp_path, model):
    with zipfile.ZipFile(natives[model]) as z:
        binary = Path(z.extract(f"binaries/linux64/{model}.so", tmp_path))
    assert toolchain.audit(binary) == []
    assert max(toolchain.elf_needs(binary).glibc_versions()) <= (2, 17)


def test_the_native_plant_runs_in_the_root_as_it_runs_outside_to_round_off(root, host, native_plant, tmp_path):
    record = ("plant.xb", "plant.yb", "plant.q1", "plant.q3", "plant.ball_qw")
    rows = {}
    for where, base in (("inside", root / "tmp"), ("outside", tmp_path)):
        with tempfile.TemporaryDirectory(prefix="units_", dir=base) as units:
            unit = hosts.extract(native_plant, Path(units), "plant")
            plan = hosts.HostRun(
                [unit], {"plant": {"q1_dot": 0.1, "q2_dot": -0.05, "q3_dot": 0.5}}, record=record, stop=2.0
            )
            rows[where] = hosts.run(host, plan, root=root if where == "inside" else None)[0][0]
    inside, outside = rows["inside"], rows["outside"]
    assert len(inside) == len(outside) == 2001
    assert inside[-1][3] != inside[0][3]  # the ball rolled
    # libm is the system's (as CPython's math module uses it), and glibc 2.31's sin, cos, ... are not
    # 2.36's to the last bit: the same to round-off, not the same bits (both kinds agree on one host)
    worst = max(abs(a - b) / max(1.0, abs(b)) for r, q in zip(inside, outside) for a, b in zip(r, q))
    assert worst < 1e-12, worst


PAPER_SETTLES = 9.524  # s: the paper case's |chi| <= 1e-6 from then on (README, the in-process loop)
RECORD = ("plant.xb", "plant.yb", "plant.xe", "plant.ye", "plant.theta_e", "controller.chi_norm", "controller.mu3")


def settle_times(rows: list[list[float]]) -> tuple[float, float]:
    """When |chi| is <= 1e-6 from then on: from the plant's outputs at each sample (the goal (0, 0.35) m,
    as c_host computes it), and from the controller's chi_norm, which in the row of t_k + h is the |chi|
    it measured at t_k (the controller steps first)."""
    a = np.array(rows)
    t, (xb, yb, xe, ye, theta), chi_norm = a[:, 0], a[:, 1:6].T, a[:, 6]
    chi = np.sqrt(xb**2 + yb**2 + xe**2 + (ye - 0.35) ** 2 + theta**2)
    return time_to(t, chi, 1e-6), time_to(t[:-1], chi_norm[1:], 1e-6)


def test_the_native_pair_runs_the_paper_case_in_the_root_and_settles_at_the_paper_time(root, host, natives, tmp_path):
    sc = dataclasses.replace(scenario.resolve(builtin.load_scenario(), natives), stop_time=12.0)
    rows = {}
    for where, base in (("inside", root / "tmp"), ("outside", tmp_path)):
        with tempfile.TemporaryDirectory(prefix="units_", dir=base) as units:
            plan = hosts.from_scenario(sc, {c.name: c.fmu for c in sc.components}, Path(units), RECORD)
            rows[where] = hosts.run(host, plan, root=root if where == "inside" else None)[0][0]
    inside, outside = rows["inside"], rows["outside"]
    assert len(inside) == len(outside) == 12001
    for where in rows:
        assert settle_times(rows[where]) == pytest.approx((PAPER_SETTLES, PAPER_SETTLES), abs=1e-9), where
    assert inside[-1][7] == 0.0  # at rest at the goal: mu3 0
    worst = max(abs(a - b) / max(1.0, abs(b)) for r, q in zip(inside, outside) for a, b in zip(r, q))
    assert worst < 1e-9, worst  # round-off of glibc 2.31's libm, amplified by the loop over 12 s
