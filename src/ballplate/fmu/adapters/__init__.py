"""`ballplate.fmu.adapters` in a checkout (`PYTHONPATH=src`, or an editable install, whose finder comes
after this folder on the path): the adapter scripts are in the checkout's top-level fmu_src/, and
this stub puts that folder on the package's path, so
that `ballplate.fmu.adapters.timestate_controller` imports from it and the build finds the scripts
there (build.adapter_script looks along `__path__`).

A wheel does not carry this file: pyproject.toml's package-dir makes fmu_src/ the package itself
(its __init__.py and the scripts, as ballplate/fmu/adapters/). Nor does an FMU: it carries fmu_src's
__init__.py beside its script. Anywhere without fmu_src/ beside src/ it does nothing.
"""

import os as _os

# src/ (of src/ballplate/fmu/adapters/) and the fmu_src/ beside it
_src = _os.path.abspath(_os.path.join(_os.path.dirname(__file__), "..", "..", ".."))
_scripts = _os.path.join(_os.path.dirname(_src), "fmu_src")
if _os.path.basename(_src) == "src" and _os.path.isdir(_scripts) and _scripts not in __path__:
    __path__.append(_scripts)
