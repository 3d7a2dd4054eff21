"""What the commands' arguments may be: the argparse types (numbers in a range, files, folders,
texts), the options several commands share (--fmi, --build-dir) and the parser whose errors are one
line. Nothing here imports numpy: `ballplate --help` builds every parser."""

from __future__ import annotations

import argparse
import math
import re
import tempfile
from collections.abc import Callable, Collection
from dataclasses import dataclass
from pathlib import Path

from ..analysis import builtin_sweeps
from ..analysis.outputs import PLOT_SUFFIXES
from ..cosim import options
from ..cosim.options import MAX_STEPS
from .exits import BAD_COMMAND_LINE

__all__ = ["DEFAULT_BUILD", "MAX_STEPS", "PLOT_SUFFIXES", "Number", "Parser", "Whole"]

DEFAULT_BUILD = Path("build")


class Parser(argparse.ArgumentParser):
    """argparse with its errors as one line: `ballplate COMMAND: error: MESSAGE`, exit code 2."""

    def error(self, message: str):
        self.exit(BAD_COMMAND_LINE, f"{self.prog}: error: {message}\n")

    def parse_known_args(self, args=None, namespace=None):
        ns, extras = super().parse_known_args(args, namespace)
        for action in self._actions:  # argparse drops a lone "--" value (--stop-time=--) and keeps a list
            if (
                action.nargs is None
                and action.type is not None
                and not isinstance(action, argparse._AppendAction)
                and isinstance(getattr(ns, action.dest, None), list)
            ):
                self.error(f"argument {'/'.join(action.option_strings)}: expected one value")
        return ns, extras


def _describe(low: float | None, high: float | None, low_open: bool, unit: str) -> str:
    """The range of a number as an error message states it, e.g. "a finite number > 0 s"."""
    parts = [f"> {low:g}" if low_open else f">= {low:g}"] if low is not None else []
    parts += [f"<= {high:g}"] if high is not None else []
    return "a finite number" + (" " + " and ".join(parts) if parts else "") + (f" {unit}" if unit else "")


@dataclass(frozen=True)
class Number:
    """argparse type: a finite float in the range (low, high] (or [low, high] with low_open False), in `unit`."""

    low: float | None = None
    high: float | None = None
    low_open: bool = True
    unit: str = ""

    def __call__(self, text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: not a number; must be {self.describe()}") from None
        if not (math.isfinite(value) and self.contains(value)):
            raise argparse.ArgumentTypeError(f"{text}: must be {self.describe()}")
        return value

    def contains(self, value: float) -> bool:
        """Whether a finite value is in the range."""
        return (self.low is None or value > self.low or (not self.low_open and value == self.low)) and (
            self.high is None or value <= self.high
        )

    def describe(self) -> str:
        """The range as an error message states it, e.g. "a finite number > 0 s"."""
        return _describe(self.low, self.high, self.low_open, self.unit)

    def allowed(self) -> str:
        """The range as --help shows it, e.g. "> 0 s" or "0.01 to 100"."""
        unit = f" {self.unit}" if self.unit else ""
        if self.low is not None and self.high is not None and not self.low_open:
            return f"{self.low:g} to {self.high:g}{unit}"
        return self.describe().removeprefix("a finite number ")


def number(low: float | None = None, high: float | None = None, low_open: bool = True, unit: str = "") -> Number:
    """argparse type: a finite float in the range (low, high] (or [low, high] with low_open False), in `unit`."""
    return Number(low, high, low_open, unit)


@dataclass(frozen=True)
class Whole:
    """argparse type: a whole number from low to high."""

    low: int
    high: int

    def __call__(self, text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: not a whole number; must be {self.allowed()}") from None
        if not self.low <= value <= self.high:
            raise argparse.ArgumentTypeError(f"{text}: must be a whole number from {self.allowed()}")
        return value

    def allowed(self) -> str:
        """The range as --help shows it, e.g. "1 to 256"."""
        return f"{self.low} to {self.high}"


def whole(low: int, high: int) -> Whole:
    """argparse type: a whole number from low to high."""
    return Whole(low, high)


def show_range(action: argparse.Action) -> None:
    """Add the range a number option allows to its help: "(default 2)" becomes "(default 2; 1 to 256)"."""
    if not isinstance(action.type, (Number, Whole)) or not action.help:
        return
    allowed = action.type.allowed()
    action.help = f"{action.help[:-1]}; {allowed})" if action.help.endswith(")") else f"{action.help} ({allowed})"


def text(what: str) -> Callable[[str], str]:
    """argparse type: any text but an empty one (`what` names what it is, for the message)."""

    def text(value: str) -> str:  # (argparse names a type by its __name__)
        if not value.strip():
            raise argparse.ArgumentTypeError(f"{value!r}: empty; give {what}")
        return value

    return text


def one_of(names: Collection[str]) -> Callable[[str], str]:
    """argparse type: one of `names` (nargs="*" with choices refuses an empty list on Python 3.11)."""

    def check(value: str) -> str:
        if value not in names:
            raise argparse.ArgumentTypeError(f"{value!r}: not one of {', '.join(names)}")
        return value

    return check


# a scheduler's address: tcp://host:8786, tls://10.0.0.1:8786, tcp://[::1]:8786, host:8786
_ADDRESS = re.compile(r"(?:[a-z][a-z0-9+.-]*://)?(?:\[[0-9a-fA-F:.]+\]|[^\s/:\[\]]+):\d{1,5}")


def scheduler_address(value: str) -> str:
    """argparse type: a Dask scheduler's address, [SCHEME://]HOST:PORT."""
    if not _ADDRESS.fullmatch(value):
        raise argparse.ArgumentTypeError(
            f"{value!r}: not a scheduler address; expected [SCHEME://]HOST:PORT, e.g. tcp://host:8786 or tls://host:8786"
        )
    return value


def input_file(value: str) -> str:
    """argparse type: an existing file (not a folder)."""
    path = Path(value)
    if not value:
        raise argparse.ArgumentTypeError("'': empty; give a file")
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{value}: no such file")
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{value}: a folder, not a file")
    return value


def _writable_folder(path: Path, value: str) -> None:
    """Raise ArgumentTypeError unless files can be made in path (created with its parents if need be)."""
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise argparse.ArgumentTypeError(f"{value}: cannot be made, {existing} is a file")
    try:
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as exc:
        raise argparse.ArgumentTypeError(f"{value}: cannot write in {existing} ({exc.strerror or exc})") from None


def output_file(*suffixes: str) -> Callable[[str], str]:
    """argparse type: a file that can be written, with one of the suffixes (any if none given)."""

    def output_file(value: str) -> str:
        path = Path(value)
        if not value:
            raise argparse.ArgumentTypeError("'': empty; give a file name")
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{value!r}: a folder; give a file name")
        if suffixes and path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{value}: must end in {' or '.join(suffixes)}")
        _writable_folder(path.parent, value)
        return value

    return output_file


def output_folder(value: str) -> str:
    """argparse type: a folder that exists or can be made, and can be written in."""
    path = Path(value)
    if not value:
        raise argparse.ArgumentTypeError("'': empty; give a folder")
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{value}: a file, not a folder")
    _writable_folder(path, value)
    return value


def sweep_file(value: str) -> str:
    """argparse type: a sweep file, or the name of a built-in sweep."""
    if value and not Path(value).suffix and (builtin_sweeps.FOLDER / f"{value}.toml").is_file():
        return value
    try:
        return input_file(value)
    except argparse.ArgumentTypeError:
        names = ", ".join(builtin_sweeps.names())
        raise argparse.ArgumentTypeError(f"{value!r}: no such file nor built-in sweep ({names})") from None


def animation_file(value: str) -> str:
    """argparse type of --animate and animate --out: a .gif or .mp4 file ("auto" for --animate's default)."""
    return value if value == "auto" else output_file(".gif", ".mp4")(value)


def check_steps(stop_time: float, step: float, start_time: float = 0.0) -> None:
    """A run of at least one and at most MAX_STEPS steps of `step` s from start_time to stop_time (s);
    else ValueError naming both options, --stop-time and --step."""
    options.check_steps(stop_time, step, start_time, stop_name="--stop-time", step_name="--step")


def add_fmi(p: argparse.ArgumentParser) -> None:
    """Add --fmi: the FMI version of the built-in FMUs, 2 or 3."""
    p.add_argument(
        "--fmi",
        type=int,
        choices=[2, 3],
        default=2,
        help="FMI version of the built-in FMUs: 2 "
        "(pythonfmu, in BUILD_DIR) or 3 (pythonfmu3, in BUILD_DIR/fmi3); default 2",
    )


def add_native(p: argparse.ArgumentParser) -> None:
    """Add --native: the native kind of the built-in FMUs where it exists."""
    p.add_argument(
        "--native",
        action="store_true",
        help="use the native built-in FMUs (the model in C, no Python; BUILD_DIR/native, built with the "
        "ziglang package) of every model whose C adapter exists, the pythonfmu ones of the others",
    )


def add_build_dir(p: argparse.ArgumentParser, *aliases: str) -> None:
    """Add --build-dir (and its `aliases`): the folder the FMUs are built in."""
    p.add_argument(
        "--build-dir",
        *aliases,
        type=output_folder,
        default=str(DEFAULT_BUILD),
        help=f"where the FMUs are built (default {DEFAULT_BUILD})",
    )
