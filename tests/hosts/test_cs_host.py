"""cs_host, the plain C co-simulation master (analysis/hosts/): it couples FMUs as our master does,
to the bit, so that what it finds where no Python is (an old Linux root, small stacks, threads,
valgrind) speaks for the runs of our master."""

import dataclasses

import numpy as np
import pytest

from ballplate.analysis import builtin, hosts
from ballplate.cosim import scenario
from ballplate.cosim.master import simulate
from ballplate.fmu import toolchain

RECORD = ("plant.xb", "plant.yb", "plant.xe", "plant.ye", "plant.theta_e", "controller.q1_dot", "controller.mu3")


@pytest.fixture(scope="module")
def host(tmp_path_factory, c_toolchain):
    return hosts.compile_host(tmp_path_factory.mktemp("host") / "cs_host")


def paper_on(fmus):
    """The built-in paper case on the FMUs `fmus` (model name -> .fmu)."""
    return scenario.resolve(builtin.load_scenario(), fmus)


def test_the_host_needs_nothing_newer_than_glibc_2_17(host):
    needs = toolchain.elf_needs(host)
    assert max(needs.glibc_versions()) <= toolchain.MAX_GLIBC, needs.versions


def test_the_host_couples_the_paper_case_as_our_master_does_to_the_bit(host, fmus, tmp_path):
    sc = dataclasses.replace(paper_on(fmus), stop_time=1.0)
    plan = hosts.from_scenario(sc, {c.name: c.fmu for c in sc.components}, tmp_path, RECORD)
    (rows,), _ = hosts.run(host, plan)
    ours = simulate(sc.components, sc.connections, stop_time=1.0, step=sc.step, order=sc.order, keep=True)
    got = np.array(rows)
    assert got.shape == (1001, 1 + len(RECORD))
    assert np.array_equal(got[:, 0], ours["time"])
    for k, name in enumerate(RECORD):
        assert np.array_equal(got[:, k + 1], ours[name]), name


def test_a_failing_call_stops_the_host_with_its_name_and_status(host, fmus, tmp_path):
    sc = paper_on(fmus)
    plan = hosts.from_scenario(sc, {c.name: c.fmu for c in sc.components}, tmp_path)
    plan = dataclasses.replace(plan, starts={**plan.starts, "plant": {**plan.starts["plant"], "d": 1.0}})
    with pytest.raises(hosts.HostError, match="fmi2DoStep of BallPlatePlant at t = 0 returned status 2"):
        hosts.run(host, plan)
