"""The FMUs in a Debian 11 root (glibc 2.31: the level of Ubuntu 20.04, SLES 15 and RHEL 8's
generation), run by cs_host inside it by chroot. The root is made once by debootstrap and kept
(helpers/oldroot.py; .ci/run makes it); without root or Debian's registry these skip and say why.

The pythonfmu kind carries a CPython built against glibc 2.35, so it cannot load there: the host
must say so in a line that names the missing symbol version, never crash. (The native kind, issue
39, is the one meant to run there.)"""

import dataclasses
import tempfile
from pathlib import Path

import pytest

from ballplate.analysis import builtin, hosts
from ballplate.cosim import scenario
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
