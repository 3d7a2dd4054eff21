"""Run one staged FMU's Python side through its whole lifecycle and print the modules it imported.

Run by the build (`fmu/runtime.py`) as `python -I -S exercise.py RESOURCES MODULE`, in the build's
interpreter without site-packages: what the FMU imports beyond the standard library fails here, at
build time (numpy, say), instead of in a user's host. The calls are those pythonfmu's and
pythonfmu3's wrappers make (instantiate, set up, initialise, step, get and set every variable, also
with a wrong type and an unknown reference, get, serialise and restore the state, a refused step,
terminate), so that the modules imported lazily on those paths are seen too. Prints one JSON
object: module name -> file it came from (None: built in or frozen). Uses the standard library only.
"""

import codecs
import importlib.machinery
import json
import sys


def _find_class(module):
    for value in vars(module).values():
        if isinstance(value, type) and value.__module__ == module.__name__ and hasattr(value, "do_step"):
            return value
    raise SystemExit(f"no FMU class in {module.__name__}")


def _own_spec(name: str):
    """The spec of the file that module `name` is loaded from, found on its parent's path."""
    parent, _, last = name.rpartition(".")
    path = getattr(sys.modules.get(parent), "__path__", None) if parent else None
    return importlib.machinery.PathFinder.find_spec(last, path)


def _call(obj, name, *args):
    fn = getattr(obj, name, None)
    return fn(*args) if fn is not None else None


def _exercise(slave) -> None:
    _call(slave, "_get_log_queue")
    try:
        _call(slave, "setup_experiment", 0.0, None, None)  # pythonfmu's wrapper calls it, pythonfmu3's never
    except TypeError:
        pass
    _call(slave, "enter_initialization_mode")
    _call(slave, "exit_initialization_mode")
    getters = [n for n in dir(slave) if n.startswith("get_") and callable(getattr(slave, n))]
    vrs = list(getattr(slave, "vars", {}))
    t, h = 0.0, 1e-3
    for _ in range(200):
        slave.do_step(t, h)
        t += h
    setters = {n[4:]: getattr(slave, n) for n in dir(slave) if n.startswith("set_") and callable(getattr(slave, n))}
    for vr in vrs:
        for getter in getters:
            try:
                values = getattr(slave, getter)([vr])
                setter = setters.get(getter[4:])
                if setter is not None:
                    setter([vr], values)  # the value it has: a no-op for inputs, refused for outputs (logged)
                    setter([vr], ["not a number"])  # the wrong type: the error path
            except Exception:
                pass
    for setter in setters.values():
        try:
            setter([10**6], [0])  # an unknown value reference
        except Exception:
            pass
    state = slave._get_fmu_state()
    cls = type(slave)
    if hasattr(cls, "_fmu_state_to_bytes"):
        state = cls._fmu_state_from_bytes(cls._fmu_state_to_bytes(state))
    slave._set_fmu_state(state)
    slave.do_step(t, -1.0)  # refused: the error path
    slave.do_step(t + 1.0, h)  # refused: not where the last step ended
    _call(slave, "terminate")


def main(resources: str, module_name: str) -> None:
    sys.path.insert(0, resources)
    module = __import__(module_name)
    slave = _find_class(module)(instance_name="exercise", resources=resources, logger=0, visible=0)
    _exercise(slave)
    for name in ("ascii", "latin-1", "utf-8-sig"):  # codecs a C locale or a host may ask for
        codecs.lookup(name)
    found = {}
    for name, mod in sorted(sys.modules.items()):
        if name == "__main__":  # this script
            continue
        spec = getattr(mod, "__spec__", None)
        if spec is not None and spec.name != name:  # a module that put another in its place (3.13's collections.abc)
            spec = _own_spec(name) or spec
        origin = getattr(spec, "origin", None) if spec is not None else getattr(mod, "__file__", None)
        found[name] = origin if origin not in ("built-in", "frozen") else None
    print(json.dumps(found))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
