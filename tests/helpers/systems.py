"""The paper case's scenario on the FMUs of the test session."""

from fmpy import read_model_description

from ballplate.analysis import builtin
from ballplate.cosim.scenario import resolve


def paper_system(fmus: dict[str, str], **starts: dict):
    """The built-in paper scenario with its components pointed at `fmus` (model -> file, FMI 2.0 or
    3.0, mixed as they come) and extra start values per instance (e.g. controller={"command_delay": 1})."""
    sc = builtin.load_scenario()
    fmi3 = [c.name for c in sc.components if read_model_description(fmus[c.fmu]).fmiVersion.startswith("3")]
    return resolve(builtin.for_fmi3(sc, fmi3), fmus).with_starts(starts)
