"""The FMUs in a Debian 11 root (glibc 2.31: the level of Ubuntu 20.04, SLES 15 and RHEL 8's
generation), run by cs_host inside it by chroot. The root is made once by debootstrap and kept
(helpers/oldroot.py; .ci/run makes it); without root or Debian's registry these skip and say why.

The pythonfmu kind carries a CPython built against glibc 2.35, so it cannot load there: the host
must say so in a line that names the missing symbol version, never crash. The native kind (built
for glibc 2.17) is the one meant to run there: its plant runs inside as outside, to round-off (the
root's libm is glibc 2.31's)."""

import dataclasses
import tempfile
import zipfile
from pathlib import Path

import pytest

from ballplate.analysis import builtin, hosts
from ballplate.cosim import scenario
from ballplate.fmu import cbuild, toolchain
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
def native_plant(fmus, c_toolchain) -> Path:
    """The session's native plant (built beside its pythonfmu FMUs; reused when up to date)."""
    return cbuild.build_native("BallPlatePlant", Path(fmus["BallPlatePlant"]).parent)


def test_the_native_plant_needs_nothing_newer_than_glibc_2_17(native_plant, tmp_path):
    with zipfile.ZipFile(native_plant) as z:
        binary = Path(z.extract("binaries/linux64/BallPlatePlant.so", tmp_path))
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
