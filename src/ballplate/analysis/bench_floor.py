"""The FMI call floor of `ballplate bench`: pass-through FMUs shaped like ours, and a bare loop of raw
FMI calls over them.

The pass-through FMUs (built with pythonfmu) have as many inputs and outputs of each type as the
plant and the controller; the loop steps them through ctypes with preallocated arrays and no
copies: what the FMI call path itself costs per macro step, the floor our master is measured
against (bench.py).
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from .roles import CONTROLLER, PLANT

# A pass-through FMU: Real inputs copied to the first Real outputs, other outputs constant.
_PASSTHROUGH = """\
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Fmi2Initial, Real, Integer, Boolean


class {model}(Fmi2Slave):
    description = "pass-through FMU for the ballplate benchmark"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = []
        for i in range({n_in}):
            self._add(Real, "u%d" % i, 0.0, Fmi2Causality.input, Fmi2Variability.continuous, None)
        for i in range({n_real}):
            self._add(Real, "y%d" % i, 0.0, Fmi2Causality.output, Fmi2Variability.continuous, Fmi2Initial.exact)
        for i in range({n_int}):
            self._add(Integer, "k%d" % i, 0, Fmi2Causality.output, Fmi2Variability.discrete, Fmi2Initial.exact)
        for i in range({n_bool}):
            self._add(Boolean, "b%d" % i, False, Fmi2Causality.output, Fmi2Variability.discrete, Fmi2Initial.exact)
        self.n_in = {n_in}
        self.n_copy = min({n_in}, {n_real})

    def _add(self, cls, name, value, causality, variability, initial):
        setattr(self, name, value)
        self.register_variable(cls(name, causality=causality, variability=variability, initial=initial))
        self.values.append(value)

    def do_step(self, t, h):
        v = self.values
        v[self.n_in:self.n_in + self.n_copy] = v[:self.n_copy]
        return True

    def get_real(self, vrs):
        v = self.values
        return [v[i] for i in vrs]

    get_integer = get_boolean = get_real

    def set_real(self, vrs, values):
        v = self.values
        for i, x in zip(vrs, values):
            v[i] = x
"""


def _counts(fmu: Path) -> dict[str, int]:
    """Numbers of Real inputs and of Real, Integer, Boolean outputs of an FMU."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    n = dict(n_in=0, n_real=0, n_int=0, n_bool=0)
    for v in md.modelVariables:
        if v.causality == "input" and v.type == "Real":
            n["n_in"] += 1
        elif v.causality == "output":
            n[{"Real": "n_real", "Integer": "n_int", "Boolean": "n_bool"}[v.type]] += 1
    return n


def build_passthrough(ours: dict[str, Path], dest: Path) -> dict[str, Path]:
    """Pass-through FMUs shaped like ours (same counts of inputs and outputs per type)."""
    import logging

    from pythonfmu.builder import FmuBuilder

    logging.getLogger("pythonfmu").setLevel(logging.WARNING)
    out = {}
    for model, fmu in ours.items():
        name = f"BenchPass{model}"
        script = dest / f"bench_pass_{model.lower()}.py"  # unique module name per FMU
        script.write_text(_PASSTHROUGH.format(model=name, **_counts(fmu)))
        FmuBuilder.build_FMU(script, dest=dest)
        sys.modules.pop(script.stem, None)
        out[model] = dest / f"{name}.fmu"
    return out


def pass_system(fmus: dict[str, Path]) -> tuple[list, list[str]]:
    """Components and connections of the pass-through pair, wired like the paper case."""
    from ..cosim.master import Component

    comps = [Component("controller", fmus[CONTROLLER]), Component("plant", fmus[PLANT])]
    n_c, n_p = _counts(fmus[CONTROLLER]), _counts(fmus[PLANT])
    conns = [f"controller.y{i} -> plant.u{i}" for i in range(n_p["n_in"])]
    conns += [f"plant.y{i} -> controller.u{i}" for i in range(n_c["n_in"])]
    return comps, conns


def floor_us(fmus: dict[str, Path], n_steps: int, h: float = 1e-3) -> float:
    """µs per macro step of a bare raw-FMI loop over the pass-through pair (Gauss-Seidel pattern)."""
    insts, tmp = [], tempfile.mkdtemp(prefix="ballplate_bench_")
    try:
        calls = {role: _raw_calls(fmus[role], role, tmp, insts) for role in (CONTROLLER, PLANT)}
        c_comp, c_step, c_gets, c_set, c_in, c_n = calls[CONTROLLER]
        p_comp, p_step, p_gets, p_set, p_in, p_n = calls[PLANT]
        c_out, p_out = c_gets[0][3], p_gets[0][3]  # the first Real outputs feed the other's inputs
        t0 = time.perf_counter()
        for k in range(n_steps):
            t = k * h
            if c_step(c_comp, t, h, 1):
                raise RuntimeError("doStep failed")
            for get, vrs, n, buf in c_gets:
                get(c_comp, vrs, n, buf)
            p_set(p_comp, p_in, p_n, c_out)
            if p_step(p_comp, t, h, 1):
                raise RuntimeError("doStep failed")
            for get, vrs, n, buf in p_gets:
                get(p_comp, vrs, n, buf)
            c_set(c_comp, c_in, c_n, p_out)
        return (time.perf_counter() - t0) / n_steps * 1e6
    finally:
        for fmu in insts:
            fmu.terminate()
            fmu.freeInstance()
        shutil.rmtree(tmp, ignore_errors=True)  # the extracted FMUs (a loaded library needs no file)


def _raw_calls(fmu_file: Path, role: str, tmp: str, insts: list) -> tuple:
    """Instantiate and initialise one pass-through FMU as instance `role` (extracted under tmp, appended
    to insts for the caller to free) and return its raw FMI calls with preallocated arrays: (component,
    fmi2DoStep, [(fmi2GetTYPE, value references, count, buffer) per output type], fmi2SetReal, the
    inputs' value references, their count)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave, fmi2Boolean, fmi2Integer, fmi2Real, fmi2ValueReference

    md = read_model_description(str(fmu_file))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(fmu_file), os.path.join(tmp, role)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=role,
    )
    fmu.instantiate()
    insts.append(fmu)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    by = {}
    for v in md.modelVariables:
        key = "in" if v.causality == "input" else v.type
        by.setdefault(key, []).append(v.valueReference)
    f = fmu._functions
    gets = []
    for vtype, ctype in (("Real", fmi2Real), ("Integer", fmi2Integer), ("Boolean", fmi2Boolean)):
        if vtype in by:
            vrs = by[vtype]
            gets.append((f[f"fmi2Get{vtype}"], (fmi2ValueReference * len(vrs))(*vrs), len(vrs), (ctype * len(vrs))()))
    return (
        fmu.component,
        f["fmi2DoStep"],
        gets,
        f["fmi2SetReal"],
        (fmi2ValueReference * len(by["in"]))(*by["in"]),
        len(by["in"]),
    )
