"""The native FMUs' win64 and aarch64-linux binaries, run where they are meant to run: cs_host built for
the same platform, under Wine (win64) and under qemu-user with Debian's arm64 C library (aarch64), as
.ci/run installs them (without them these skip, saying what to install).

For each platform and FMI version, one cs_host run of the paper case (12 s, the FMUs' binaries closed
and opened again and the case run once more, after 100 instantiate/initialise/step/free cycles) is
compared with the linux64 binaries' run in the linux64 cs_host: it settles at the paper's 9.524 s, the
reopened binaries give the same rows, and the outputs agree to round-off (another C library's libm:
MinGW's on Windows, glibc's aarch64 build on ARM; docs/platforms.md gives the measured differences).
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from ballplate.analysis import builtin, hosts
from ballplate.analysis.hosts import launchers
from ballplate.cosim import scenario
from ballplate.fmu import platforms
from ballplate.model.reference import time_to

OTHERS = ("win64", "aarch64-linux")
RECORD = ("plant.xb", "plant.yb", "plant.xe", "plant.ye", "plant.theta_e", "controller.mu3")
STOP = 12.0  # s: past the paper's settling time


@pytest.fixture(scope="module")
def wine_prefix(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("wine")


def _launcher(platform: str, wine_prefix: Path) -> launchers.Launcher:
    try:
        return launchers.find(platform, wine_prefix)
    except launchers.Unavailable as exc:
        pytest.skip(str(exc))


@pytest.fixture(scope="module")
def host_of(tmp_path_factory, c_toolchain):
    """platform -> cs_host built for it (once per module)."""
    built = {}

    def host(platform: str) -> Path:
        if platform not in built:
            name = "cs_host.exe" if platforms.PLATFORMS[platform].windows else "cs_host"
            built[platform] = hosts.compile_host(tmp_path_factory.mktemp(platform) / name, platform)
        return built[platform]

    return host


def _plan(fmus: dict[str, str], fmi: int, dest: Path, stop: float = STOP) -> hosts.HostRun:
    sc = builtin.load_scenario()
    sc = scenario.resolve(builtin.for_fmi3(sc) if fmi == 3 else sc, fmus)
    plan = hosts.from_scenario(sc, {c.name: c.fmu for c in sc.components}, dest, RECORD)
    return dataclasses.replace(plan, stop=stop)


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def fmi(request) -> int:
    return request.param


@pytest.fixture(scope="module")
def natives(fmi, native_fmus, native_fmus3) -> dict[str, str]:
    return native_fmus if fmi == 2 else native_fmus3


@pytest.fixture(scope="module")
def linux_rows(natives, fmi, host_of, tmp_path_factory) -> np.ndarray:
    """The paper case's rows from the linux64 binaries in the linux64 cs_host."""
    rows, _ = hosts.run(host_of("linux64"), _plan(natives, fmi, tmp_path_factory.mktemp("linux")))
    return np.array(rows[0])


@pytest.fixture(scope="module", params=OTHERS)
def platform(request) -> str:
    return request.param


@pytest.fixture(scope="module")
def other_run(platform, natives, fmi, host_of, wine_prefix, tmp_path_factory):
    """(rows, reopened rows, the process) of the paper case run on `platform`'s binaries in its cs_host,
    after 100 cycles, the binaries closed and opened again for the second run."""
    launcher = _launcher(platform, wine_prefix)
    plan = _plan(natives, fmi, tmp_path_factory.mktemp(platform))
    runs, proc = hosts.run(
        host_of(platform), plan, prefix=launcher.prefix, env=launcher.env, cycles=100, reopen=True, timeout=900
    )
    return np.array(runs[0]), np.array(runs[1]), proc


def _settling_time(rows: np.ndarray) -> float:
    t, xb, yb, xe, ye, theta_e = rows[:, :6].T
    chi = np.sqrt(xb**2 + yb**2 + xe**2 + (ye - 0.35) ** 2 + theta_e**2)
    return time_to(t, chi, 1e-6)


def test_the_paper_case_settles_at_the_paper_time(other_run):
    rows, _, _ = other_run
    assert _settling_time(rows) == pytest.approx(9.524, abs=5e-4)


def test_the_binaries_closed_and_opened_again_give_the_same_rows(other_run):
    rows, reopened, _ = other_run
    assert np.array_equal(rows, reopened)


def test_the_outputs_match_the_linux64_run_to_round_off(other_run, linux_rows):
    rows, _, _ = other_run
    assert rows.shape == linux_rows.shape
    relative = np.abs(rows - linux_rows) / np.maximum(1.0, np.abs(linux_rows))
    assert relative.max() < 1e-9  # measured: 1.1e-11 (win64), 1.7e-12 (aarch64), near the settling time
    assert relative[-1].max() < 1e-12  # the settled state: measured 1.7e-14, 2.5e-16


def test_a_refused_start_value_is_logged_through_the_hosts_logger(
    platform, natives, fmi, host_of, wine_prefix, tmp_path
):
    launcher = _launcher(platform, wine_prefix)
    plan = _plan(natives, fmi, tmp_path, stop=0.01)
    plan = dataclasses.replace(plan, starts={**plan.starts, "plant": {**plan.starts.get("plant", {}), "d": -1.0}})
    with pytest.raises(hosts.HostError) as refused:
        hosts.run(host_of(platform), plan, prefix=launcher.prefix, env=launcher.env, logging=True)
    log = str(refused.value)
    assert "logStatusError] plant: invalid parameters" in log and "d = -1" in log, log
    assert "DoStep of BallPlatePlant at t = 0 returned status 2" in log, log  # Discard, after the message


@pytest.mark.parametrize("name", OTHERS)
def test_the_platforms_binaries_need_only_their_c_library(native_fmus, native_fmus3, name, tmp_path):
    import zipfile

    platform = platforms.PLATFORMS[name]
    for fmi, fmus in ((2, native_fmus), (3, native_fmus3)):
        for model, fmu in fmus.items():
            member = f"binaries/{platform.folder(fmi)}/{model}{platform.suffix}"
            with zipfile.ZipFile(fmu) as z:
                binary = Path(z.extract(member, tmp_path / f"fmi{fmi}"))
            assert platforms.audit(binary, platform) == [], member
