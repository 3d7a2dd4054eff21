"""FMI cross-check artefacts for each FMU: {Model}.fmu, _in.csv, _ref.csv, _ref.opt and ReadMe.md.

Layout and formats follow the FMI cross-check rules (modelica/fmi-cross-check, FMI-CROSS-CHECK-RULES.md):
one folder per model under fmus/{2.0|3.0}/cs/{platform}/ballplate/{version}/; CSV with quoted names and
`time` first, each file at most 1 MB; a reference of at most 10 important variables from StartTime to
StopTime; the options StartTime, StopTime, StepSize, RelTol and OutputIntervalLength; a ReadMe saying
what the FMU is and how the reference was made. `python -m fmpy.cross_check.validate_vendor_repo DIR`
checks a folder so written (it checks FMI 1.0 and 2.0 only, and passes over a 3.0 folder).

The signals come from the paper case run in-process by the library (no FMI) at the FMUs' own step,
h = 1 ms, for 12 s (it settles at 9.524 s):

- `_in.csv`: the inputs the FMU had in that run (plant: the joint speeds commanded over each step;
  controller: the plant outputs it read), in only the rows an importer needs. An importer sets the
  inputs at each communication point t_k = k h to the file interpolated linearly (as the rules say and
  fmpy.simulate_fmu does), so a row is left out where interpolating between the rows kept around it
  stays within a tolerance of the run at every step in between (SPEED_TOL, STATE_TOL). The
  controller refuses inputs that are not a pose of the pantograph (E more than mismatch_tol = 1 um
  from where q1, q2 put it), so its interpolated inputs are also kept within POSE_TOL of one.
- `_ref.csv`: the FMU's model (the library's plant or controller, alone, with the FMU's start values)
  stepped at h on exactly the inputs an importer sets from `_in.csv`, every OutputIntervalLength and at
  StopTime. The plant's row at t_k is its outputs at t_k; the controller's is the command it
  computed at t_(k-1), which an importer reads after that step (and 0, its start values, at t = 0).

So an importer that sets the inputs at t_k before doStep(t_k, h) and samples the outputs after it
(fmpy.simulate_fmu with output_interval = StepSize) reproduces the reference to round-off, while the
reference stays within 2e-5 (m, rad) of the closed loop's plant outputs and 1e-4 rad/s of its commands.
"""

from __future__ import annotations

import platform
import shutil
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .. import __version__
from ..cosim.csvout import format_rows, header_line
from ..model import plant, reference, timestate
from ..model.pantograph import forward_or_none
from .roles import CONTROLLER, PLANT

STEP = 1e-3  # s: the FMUs' communication step (their default experiment), as in the paper case
STOP_TIME = 12.0  # s: past the paper case's settling at 9.524 s, so that the references end at rest
REL_TOL = 1e-6  # the _ref.opt's RelTol (the rules require one; the FMUs step at a fixed h)
MAX_ROWS = 1000  # rows of a _ref.csv after t = 0 at most (fmpy's cross-check report flags longer files)

PLANT_INPUTS = timestate.Command._fields[:3]  # q1_dot, q2_dot, q3_dot
# the pantograph's and the board's pose, the ball on the board and in the world: 10, as the rules advise
PLANT_OUTPUTS = ("q1", "q2", "q3", "xe", "ye", "theta_e", "xb", "yb", "x_ball", "y_ball")
CONTROLLER_INPUTS = timestate.Measurement._fields
# the joint speeds, the time-state inputs, |chi|, the phase and the goal reached
CONTROLLER_OUTPUTS = ("q1_dot", "q2_dot", "q3_dot", "mu1", "mu2", "mu3", "chi_norm", "phase", "converged")

SPEED_TOL = 1e-5  # rad/s: the plant's interpolated joint speeds within this of the commanded ones
STATE_TOL = 3e-5  # m, rad (and 1, the quaternion): the controller's interpolated inputs within this of the run
POSE_TOL = timestate.ControllerParams().mismatch_tol / 4  # m: and E within this of where q1, q2 put it


def crosscheck_folder(dest: Path | str, model: str, fmi: int = 2) -> Path:
    """dest/fmus/{2.0|3.0}/cs/{platform}/ballplate/{version}/{model}: where the cross-check rules put it."""
    platform_id = "linux64" if fmi == 2 else "x86_64-linux"
    return Path(dest) / "fmus" / f"{fmi}.0" / "cs" / platform_id / "ballplate" / __version__ / model


def output_interval(stop_time: float, step: float = STEP) -> float:
    """Spacing (s) of a reference's rows: the first of 10, 20, 50, 100, 200, 500 ms, 1 s, ... that is
    at least `step` (s) and gives at most MAX_ROWS rows after t = 0 up to stop_time (s), rounded to
    whole steps."""
    exponent = -2
    while True:
        for mantissa in (1, 2, 5):
            interval = mantissa * 10.0**exponent
            if interval >= step and stop_time / interval <= MAX_ROWS:
                return round(interval / step) * step
        exponent += 1


def importer_inputs(t_in: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The inputs an importer sets at the times t (s) from the rows `values` at the times t_in (s,
    increasing): linear interpolation, the first and the last row held outside, in the arithmetic
    of fmpy's Input (so the same to the bit)."""
    t = np.asarray(t, dtype=float)
    i1 = np.clip(np.searchsorted(t_in, t), 1, len(t_in) - 1)
    t0, t1 = t_in[i1 - 1], t_in[i1]
    w0 = ((t1 - t) / (t1 - t0))[:, None]
    v = w0 * values[i1 - 1] + (1 - w0) * values[i1]
    v[t <= t_in[0]] = values[0]
    v[t >= t_in[-1]] = values[-1]
    return v


def sample_rows(t: np.ndarray, values: np.ndarray, fits: Callable[[np.ndarray, slice], bool]) -> np.ndarray:
    """Indices of the rows of `values` (one per time in t, s) that an input file needs: the first, the
    last, and after each kept row i the farthest row j for which fits(inputs, rows) holds, `inputs`
    being what importer_inputs gives from rows i and j alone at the times t[rows], rows = i+1 .. j-1."""
    n = len(t) - 1
    keep, i = [0], 0

    def ok(span: int) -> bool:
        j = i + span
        return span == 1 or fits(importer_inputs(t[[i, j]], values[[i, j]], t[i + 1 : j]), slice(i + 1, j))

    while i < n:
        span = 1  # fits; double it while the double fits, then bisect between the two
        while i + 2 * span <= n and ok(2 * span):
            span *= 2
        bad = min(2 * span, n - i + 1)
        while bad - span > 1:
            mid = (span + bad) // 2
            span, bad = (mid, bad) if ok(mid) else (span, mid)
        i += span
        keep.append(i)
    return np.array(keep)


def _pose_offset(u: np.ndarray) -> float:
    """Largest |xe - E_x(q1, q2)| + |ye - E_y(q1, q2)| (m) over rows of controller inputs, E as the
    controller's l and d put it; inf where q1, q2 give no pose."""
    g = timestate.ControllerParams().geometry
    worst = 0.0
    for q1, q2, xe, ye in u[:, [CONTROLLER_INPUTS.index(c) for c in ("q1", "q2", "xe", "ye")]].tolist():
        pose = forward_or_none(g, q1, q2)
        if pose is None:
            return float("inf")
        worst = max(worst, abs(pose.xe - xe) + abs(pose.ye - ye))
    return worst


def _run_plant(u: np.ndarray, step: float) -> np.ndarray:
    """The plant FMU's outputs PLANT_OUTPUTS at t_0 .. t_n with its start values, stepped by `step` (s)
    with the joint speeds u[k] (rad/s) held over [t_k, t_k + step]."""
    params = plant.PlantParams()
    state = plant.initial_state(params, **reference.NOMINAL_START)
    rows = [plant.outputs(params, state)]
    for q_dot in u[:-1].tolist():
        state = plant.step(params, state, *q_dot, step)
        rows.append(plant.outputs(params, state))
    return np.array([[getattr(y, n) for n in PLANT_OUTPUTS] for y in rows], dtype=float)


def _run_controller(u: np.ndarray, step: float) -> np.ndarray:
    """The controller FMU's outputs CONTROLLER_OUTPUTS at t_0 .. t_n with its start values, each read
    after a step of `step` (s) with the inputs u[k] at t_k: 0 at t_0, then the command from u[k - 1]."""
    controller = timestate.TimeStateController()
    rows = [[0.0] * len(CONTROLLER_OUTPUTS)]
    for y in u[:-1].tolist():
        cmd = controller.step(timestate.Measurement(*y), step)
        rows.append([getattr(cmd, n) for n in CONTROLLER_OUTPUTS])
    return np.array(rows, dtype=float)


def _write(path: Path, columns: list[str], data: np.ndarray) -> None:
    with open(path, "w", newline="") as f:
        f.write(header_line(columns))
        f.write(format_rows(data.ravel().tolist(), data.shape[1]))


def _fmu_info(fmu: Path) -> dict[str, str]:
    """The attributes of the FMU's modelDescription.xml (fmiVersion, description, generationTool, ...)."""
    with zipfile.ZipFile(fmu) as z:
        return dict(ET.fromstring(z.read("modelDescription.xml")).attrib)


_INPUTS_TEXT = {
    PLANT: (
        f"the joint speeds q1_dot, q2_dot, q3_dot (rad/s) the controller commanded over each step. A row "
        f"is left out where interpolating between the rows kept around it gives every step in between "
        f"within {SPEED_TOL:g} rad/s of the command."
    ),
    CONTROLLER: (
        f"the plant outputs it read at each step (m, rad, and the ball's orientation quaternion). A "
        f"row is left out where interpolating between the rows kept around it gives every step in "
        f"between within {STATE_TOL:g} of the plant's outputs, and a pose of the pantograph: E within "
        f"{POSE_TOL:g} m of where q1, q2 put it (the controller refuses inputs "
        f"{timestate.ControllerParams().mismatch_tol:g} m from a pose)."
    ),
}


def _readme(model: str, fmu: Path, fmi: int, opts: dict[str, float], settled: float, n_in: int, n_ref: int) -> str:
    """ReadMe.md of a model's folder: what the FMU is, how the reference was made, how to import it."""
    info, t_stop, step = _fmu_info(fmu), opts["StopTime"], opts["StepSize"]
    ending = f"it settles at {settled:.6g} s" if settled <= t_stop else "it has not settled by then"
    return f"""# {model}

{info.get("description", model)}.

FMI {fmi}.0 co-simulation FMU exported by ballplate {__version__} (this folder's tool and version), \
generated with {info.get("generationTool", "pythonfmu")}: the model's Python source with a binary \
that runs it (what a host needs: ballplate's docs, "Use the FMUs in another tool"). Every parameter \
keeps its start value.

## Reference

Made by ballplate {__version__} (`ballplate export-crosscheck`, Python {platform.python_version()}, \
numpy {np.__version__}) from the paper case, ballplate's built-in scenario, run in-process by the \
library (no FMI) with a step of {step} s up to {t_stop} s; {ending}.

- `{model}_in.csv` ({n_in} rows): the inputs of this FMU in that run, {_INPUTS_TEXT[model]}
- `{model}_ref.csv` ({n_ref} rows): the library's model of this FMU, alone, stepped every {step} s on \
the inputs interpolated linearly from `{model}_in.csv` at each step: its rows every \
{opts["OutputIntervalLength"]} s from 0, the last at {t_stop} s.
- `{model}_ref.opt`: StartTime, StopTime, StepSize (the communication step), RelTol, \
OutputIntervalLength (the spacing of the reference's rows).

## Import

Simulate from {opts["StartTime"]} to {t_stop} s with a communication step of {step} s. At each \
communication point t, set the inputs to `{model}_in.csv` interpolated linearly at t, call \
doStep(t, {step}), then read the outputs; compare them with `{model}_ref.csv` at its times. With FMPy:

```python
from fmpy import simulate_fmu
from fmpy.util import read_csv
result = simulate_fmu("{model}.fmu", stop_time={t_stop}, output_interval={step}, input=read_csv("{model}_in.csv"))
```

That reproduces `{model}_ref.csv` to 1e-9, as does the FMU Compliance Checker \
(`fmuCheck.linux64 -i {model}_in.csv -n 0 -h {step} -s {t_stop} {model}.fmu`).
"""


def export_crosscheck(
    dest: Path | str, fmus: dict[str, Path], stop_time: float = STOP_TIME, step: float = STEP, fmi: int = 2
) -> dict[str, Path]:
    """Write the artefacts of both FMUs (of FMI version `fmi`; fmus: model -> FMU file) under their
    cross-check folders in dest, for the paper case from 0 to stop_time (s, a whole number of steps
    of `step`, s, at least one); returns model -> folder."""
    n = max(1, round(stop_time / step))
    run = reference.run(h=step, t_stop=n * step)
    if run.stopped:
        raise RuntimeError(f"the paper case ended before {n * step} s: {run.stopped}")
    tr = run.trajectory
    t = np.arange(n + 1) * step  # the communication points, as an importer computes them
    opts = {
        "StartTime": 0.0,
        "StopTime": float(t[-1]),
        "StepSize": step,
        "RelTol": REL_TOL,
        "OutputIntervalLength": output_interval(float(t[-1]), step),
    }
    ref_rows = np.r_[np.arange(0, n, round(opts["OutputIntervalLength"] / step)), n]
    plant_in = np.column_stack([tr[c] for c in PLANT_INPUTS])
    # what the controller read: the ball sensor's offset and orientation, the plant's other outputs
    controller_in = np.column_stack(
        [tr[f"{c}_sensed" if f"{c}_sensed" in tr.columns else c] for c in CONTROLLER_INPUTS]
    )
    models = {
        PLANT: (
            PLANT_INPUTS,
            plant_in,
            _run_plant,
            PLANT_OUTPUTS,
            lambda u, rows: np.abs(u - plant_in[rows]).max() <= SPEED_TOL,
        ),
        CONTROLLER: (
            CONTROLLER_INPUTS,
            controller_in,
            _run_controller,
            CONTROLLER_OUTPUTS,
            lambda u, rows: np.abs(u - controller_in[rows]).max() <= STATE_TOL and _pose_offset(u) <= POSE_TOL,
        ),
    }
    out = {}
    for model, (in_names, values, run_model, ref_names, fits) in models.items():
        folder = crosscheck_folder(dest, model, fmi)
        folder.mkdir(parents=True, exist_ok=True)
        fmu = shutil.copyfile(fmus[model], folder / f"{model}.fmu")
        in_rows = sample_rows(t, values, fits)
        _write(folder / f"{model}_in.csv", ["time", *in_names], np.column_stack([t[in_rows], values[in_rows]]))
        ref = run_model(importer_inputs(t[in_rows], values[in_rows], t), step)
        _write(folder / f"{model}_ref.csv", ["time", *ref_names], np.column_stack([t[ref_rows], ref[ref_rows]]))
        (folder / f"{model}_ref.opt").write_text("".join(f"{k}, {v!r}\n" for k, v in opts.items()))
        (folder / "ReadMe.md").write_text(_readme(model, fmu, fmi, opts, run.t_converged, len(in_rows), len(ref_rows)))
        out[model] = folder
    return out


def read_opt(path: Path | str) -> dict[str, float]:
    """The options file as a dict of floats (times in s)."""
    opts = {}
    for line in Path(path).read_text().splitlines():
        if line.strip():
            key, value = line.split(",", 1)
            opts[key.strip()] = float(value)
    return opts
