"""The FMI 2.0 side of pythonfmu that the adapters are built on: Fmi2Slave, its variable types and enums.

Inside an FMU these come from the copy of pythonfmu's Python modules the FMU carries (`_pythonfmu/`
beside this module in the FMU's private package, written by the build): the version its binary
was built with, and never a pythonfmu the host may have imported. Outside an FMU (building, tests)
they come from the installed pythonfmu.
"""
from pathlib import Path

if (Path(__file__).parent / "_pythonfmu").is_dir():  # inside an FMU
    from ._pythonfmu.default_experiment import DefaultExperiment
    from ._pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
    from ._pythonfmu.fmi2slave import Fmi2Slave
    from ._pythonfmu.variables import Boolean, Integer, Real
else:
    from pythonfmu.default_experiment import DefaultExperiment
    from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
    from pythonfmu.fmi2slave import Fmi2Slave
    from pythonfmu.variables import Boolean, Integer, Real

# pythonfmu's modules that an FMU carries (the runtime; not its builder), copied by the build
RUNTIME_MODULES = ("fmi2slave.py", "enums.py", "variables.py", "logmsg.py", "default_experiment.py", "_version.py")

__all__ = ["Boolean", "DefaultExperiment", "Fmi2Causality", "Fmi2Initial", "Fmi2Slave", "Fmi2Status",
           "Fmi2Variability", "Integer", "Real", "RUNTIME_MODULES"]
