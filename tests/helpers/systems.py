"""The paper case's scenario on the FMUs of the test session."""
from ballplate.analysis import case


def paper_system(fmus: dict[str, str], **starts: dict):
    """The built-in paper scenario with its components pointed at `fmus` (model -> file) and
    extra start values per instance (e.g. controller={"command_delay": 1})."""
    sc = case.load_scenario()
    for c in sc.components:
        c.fmu = fmus[c.fmu]
        c.start.update(starts.get(c.name, {}))
    sc.named_fmus = set()
    return sc
