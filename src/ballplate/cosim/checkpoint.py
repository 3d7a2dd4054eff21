"""Checkpoints: the serialized FMU states at the end of a run, to resume it bit for bit.

A checkpoint file (JSON) holds the run's start time, step, `every`, coupling algorithm, the number
of steps done and each instance's serialized FMU state (hex).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from .instance import Instance
from .system import MasterError


def write_checkpoint(
    path: Path, instances: dict[str, Instance], start_time: float, step: float, every: int, algorithm: str, steps: int
) -> None:
    """Save every instance's serialized state after `steps` steps (MasterError if one cannot)."""
    states = {}
    for name, inst in instances.items():
        if not inst.can_serialize:
            raise MasterError(f"{name} ({inst.path.name}) cannot serialize its state: no checkpoint possible")
        try:
            states[name] = inst.serialized_state().hex()
        except Exception as exc:
            raise MasterError(inst.failure(f"saving the FMU state failed ({exc})")) from None
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(
        json.dumps(dict(start_time=start_time, step=step, every=every, algorithm=algorithm, steps=steps, states=states))
    )
    os.replace(tmp, path)


def read_checkpoint(path, names, step, every, algorithm, start_time) -> dict:
    """The checkpoint of a run with these instances and settings (MasterError if it is of another run)."""
    try:
        saved = json.loads(Path(path).read_text())
        mismatch = [
            f"{key} {saved[key]!r} (this run: {ours!r})"
            for key, ours in (("step", step), ("every", every), ("algorithm", algorithm), ("start_time", start_time))
            if saved[key] != ours
        ]
        if sorted(saved["states"]) != sorted(names):
            mismatch.append(f"instances {sorted(saved['states'])} (this run: {sorted(names)})")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise MasterError(f"checkpoint {path}: not readable ({exc})") from None
    if mismatch:
        raise MasterError(f"checkpoint {path} is of another run: " + "; ".join(mismatch))
    if saved["steps"] % every:
        raise MasterError(f"checkpoint {path}: {saved['steps']} steps is not a multiple of every = {every}")
    return saved


def restore(inst: Instance, hex_state: str) -> None:
    """Set an instance to a state saved by `write_checkpoint`."""
    try:
        inst.restore_state(bytes.fromhex(hex_state))
    except Exception as exc:
        raise MasterError(inst.failure(f"restoring the FMU state failed ({exc})")) from None
