"""The modules the FMUs import run without numpy (the FMUs ship a small Python that has none), and
give the same bits on every Python version: they sum floats left to right, never with the builtin
sum(), whose rounding changed in Python 3.12.

Other Pythons (3.11 or newer, nothing installed needed) are the interpreters named in
$BALLPLATE_OTHER_PYTHONS, separated by ':'; without it the comparison across versions skips.
"""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ballplate.model import reference

SRC = Path(__file__).resolve().parents[2] / "src"
OTHERS = [p for p in os.environ.get("BALLPLATE_OTHER_PYTHONS", "").split(":") if p]
FMU_SIDE = (
    "ballplate.model.timestate",
    "ballplate.model.plant",
    "ballplate.model.sensor",
    "ballplate.model.schedule",
    "ballplate.model.attitude",
    "ballplate.model.lq",
    "ballplate.model.linalg",
)

SCRIPT = textwrap.dedent(f"""
    import hashlib
    import importlib
    import sys
    sys.modules["numpy"] = None  # import numpy now raises ImportError
    for name in {FMU_SIDE!r}:
        importlib.import_module(name)
    from dataclasses import asdict
    from ballplate.model import plant, sensor, timestate
    from ballplate.model.plant import InitialPose, PlantParams

    analysis_only = [m for m in ("ballplate.model.reference", "ballplate.model.rolling") if m in sys.modules]
    assert not analysis_only, analysis_only
    steps, params, h = int(sys.argv[1]), PlantParams(), 1e-3
    state = plant.initial_state(params, **asdict(InitialPose()))
    controller, seen = timestate.TimeStateController(), sensor.Sensor()
    digest = hashlib.sha256()
    for k in range(steps):
        y = plant.outputs(params, state)
        cmd = controller.step(timestate.Measurement.of(y, seen.read(y.xb, y.yb, (y.ball_qw, y.ball_qx, y.ball_qy,
                                                                                 y.ball_qz))), h)
        digest.update(repr((y, cmd)).encode())
        state = plant.step(params, state, cmd.q1_dot, cmd.q2_dot, cmd.q3_dot, h)
    print(repr(tuple(state)))
    print(cmd.converged, cmd.phase, digest.hexdigest())
""")


def closed_loop(python: str, steps: int) -> list[str]:
    """The paper case for `steps` steps of 1 ms through ballplate.model alone, numpy blocked: the final
    plant state, and whether it converged, its phase and a digest of every output and command."""
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.run([python, "-c", SCRIPT, str(steps)], capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout.splitlines()


def test_the_fmu_side_model_runs_a_closed_loop_with_numpy_blocked_as_the_in_process_loop_does():
    steps = 400
    state, last = closed_loop(sys.executable, steps)
    converged, phase, _ = last.split()
    r = reference.run(t_stop=steps * 1e-3)  # the same steps in the reference loop (numpy for its trajectory only)
    assert state == repr(tuple(r.final_state))
    assert converged == "False" and abs(int(phase)) == 1  # flying an excursion, not standing still


@pytest.mark.skipif(not OTHERS, reason="no other Python named in BALLPLATE_OTHER_PYTHONS (.ci/run sets it)")
@pytest.mark.parametrize("other", OTHERS)
def test_the_paper_case_is_the_same_bits_on_another_python(other):
    here, there = closed_loop(sys.executable, 12_000), closed_loop(other, 12_000)
    assert here[1].startswith("True 0 ")  # converged (at 9.524 s) and stopped
    assert there == here
