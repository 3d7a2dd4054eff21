"""FMI cross-check artefacts for each FMU: {Model}.fmu, {Model}_in.csv, {Model}_ref.csv, {Model}_ref.opt.

Layout and formats follow the FMI cross-check rules (modelica/fmi-cross-check): one folder per
model under fmus/{2.0|3.0}/cs/{platform}/ballplate/{version}/, CSV with quoted names and `time`
first, and the options file with StartTime, StopTime, StepSize and RelTol. The FMI 3.0 plant's
quaternion, one array, is the columns ball_q[1] .. ball_q[4] of its reference. The signals come
from the paper case run by the library (no FMI):

- BallPlatePlant: input = the joint speeds the controller commanded at each t_k; reference = the
  plant outputs at each t_k.
- TimeStateController: input = the plant outputs at each t_k; reference = the command computed at
  t_k, which an FMI importer reads after the step, at t_k + h.

An importer that sets the inputs at t_k before doStep(t_k, h) and samples the outputs after it
(as fmpy.simulate_fmu does) must reproduce the reference.
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from .. import __version__
from ..cosim.csvout import format_rows, header_line
from ..model import plant, reference, timestate
from .case import CONTROLLER, PLANT

# Real signals only (the cross-check CSVs compare Reals); the plant's inputs are the joint speeds
PLANT_INPUTS = timestate.Command._fields[:3]
PLANT_OUTPUTS = tuple(n for n, (unit, _) in plant.OUTPUT_DOC.items() if unit is not None)
CONTROLLER_INPUTS = timestate.Measurement._fields
CONTROLLER_OUTPUTS = tuple(n for n, (unit, _) in timestate.COMMAND_DOC.items() if unit is not None)
REL_TOL = 1e-6


def _write(path: Path, columns: list[str], data: np.ndarray) -> None:
    with open(path, "w", newline="") as f:
        f.write(header_line(columns))
        f.write(format_rows(data.ravel().tolist(), data.shape[1]))


def crosscheck_folder(dest: Path | str, model: str, fmi: int = 2) -> Path:
    """dest/fmus/{2.0|3.0}/cs/{platform}/ballplate/{version}/{model}: where the cross-check rules put it."""
    platform = "linux64" if fmi == 2 else "x86_64-linux"
    return Path(dest) / "fmus" / f"{fmi}.0" / "cs" / platform / "ballplate" / __version__ / model


def _fmi3_name(name: str) -> str:
    return {f"ball_q{c}": f"ball_q[{i}]" for i, c in enumerate("wxyz", start=1)}.get(name, name)


def export_crosscheck(dest: Path | str, fmus: dict[str, Path], stop_time: float = 5.0, step: float = 1e-3,
                      fmi: int = 2) -> dict[str, Path]:
    """Write the artefacts of both FMUs (of FMI version `fmi`) under their cross-check folders in
    dest; returns model -> folder."""
    tr = reference.run(h=step, t_stop=stop_time).trajectory
    t = tr["time"]
    out = {}
    names = (lambda n: n) if fmi == 2 else _fmi3_name
    signals = {
        PLANT: (PLANT_INPUTS, [tr[n] for n in PLANT_INPUTS], [names(n) for n in PLANT_OUTPUTS],
                [tr[n] for n in PLANT_OUTPUTS]),
        # the command computed at t_k is read after the step, at t_(k+1): shift by one row
        CONTROLLER: (CONTROLLER_INPUTS, [tr[n] for n in CONTROLLER_INPUTS], CONTROLLER_OUTPUTS,
                                [np.r_[0.0, tr[n][:-1]] for n in CONTROLLER_OUTPUTS]),
    }
    for model, (in_names, in_cols, ref_names, ref_cols) in signals.items():
        folder = crosscheck_folder(dest, model, fmi)
        folder.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(fmus[model], folder / f"{model}.fmu")
        _write(folder / f"{model}_in.csv", ["time", *in_names], np.column_stack([t, *in_cols]))
        _write(folder / f"{model}_ref.csv", ["time", *ref_names], np.column_stack([t, *ref_cols]))
        (folder / f"{model}_ref.opt").write_text(
            f"StartTime, 0.0\nStopTime, {stop_time!r}\nStepSize, {step!r}\nRelTol, {REL_TOL!r}\n")
        (folder / "ReadMe.md").write_text(
            f"# {model}\n\nFMI {fmi}.0 co-simulation FMU of ballplate ({'pythonfmu' if fmi == 2 else 'pythonfmu3'}: "
            "runs in a host with Python 3.11 or newer and numpy).\n"
            f"Simulate from 0 to {stop_time} s with a communication step of {step} s, inputs from "
            f"`{model}_in.csv` set at each communication point before the step; compare with `{model}_ref.csv`.\n")
        out[model] = folder
    return out


def read_opt(path: Path | str) -> dict[str, float]:
    """The options file as a dict of floats."""
    opts = {}
    for line in Path(path).read_text().splitlines():
        if line.strip():
            key, value = line.split(",", 1)
            opts[key.strip()] = float(value)
    return opts
