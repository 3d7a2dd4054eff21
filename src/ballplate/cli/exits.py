"""The exit codes of `ballplate` and their texts in --help, written once."""

from __future__ import annotations

OK = 0  # success; for a run, converged
ERROR = 1  # an error (one line on stderr); for validate, also a problem found
BAD_COMMAND_LINE = 2  # an unknown option, a value out of range (argparse's code)
NOT_CONVERGED = 3  # a run that completed but did not converge
INTERRUPTED = 130  # Ctrl-C

_ERROR, _BAD = f"{ERROR} error", f"{BAD_COMMAND_LINE} bad command line"

EXITS_OF_ANY = f"{OK} success, {_ERROR}, {_BAD}"  # what a command gives unless EXITS says otherwise
RUN_EXITS = f"{OK} converged, {_ERROR}, {_BAD}, {NOT_CONVERGED} completed without converging"
EXITS = {  # the exit codes each command can give, shown in its --help (the default: EXITS_OF_ANY)
    "simulate": RUN_EXITS,
    "reference": RUN_EXITS,
    "validate": f"{OK} no problem, {ERROR} a problem found (each printed) or an error, {_BAD}",
}
EXIT_CODES = f"Exit codes: {EXITS_OF_ANY}, {NOT_CONVERGED} a run that completed but did not converge."  # all


def epilog(command: str) -> str:
    """The last line of a command's --help: the exit codes it can give."""
    return f"Exit codes: {EXITS.get(command, EXITS_OF_ANY)}."
