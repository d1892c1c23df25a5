"""What the commands share: the parser class, argparse types, ``--geometry``, ``--out`` and
output files, JSON and progress on the terminal.

Light on purpose: building the parser (``stewart-dnn --help``) imports nothing of numpy,
scipy, numba or matplotlib; each helper imports what it needs when it is called.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

if TYPE_CHECKING:
    from ..geometry import Geometry


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def print_json(obj: object, **kwargs: Any) -> None:
    from ..result import dumps

    print(dumps(obj, **kwargs))  # strict JSON: NaN/Infinity become null, never printed


def geometry_arg(text: str | None, scenario_files: bool = False) -> Geometry:
    """``--geometry``: a shipped preset by name (``paper``, ``hobby``: GEOMETRY_PRESETS), a
    geometry file of either actuation, or (``scenario_files``) a scenario file's
    ``[geometry]``; the paper's when not given."""
    from ..analysis import load_geometry
    from ..geometry import GEOMETRY_PRESETS, Geometry

    if text is None:
        return Geometry.paper()
    if text in GEOMETRY_PRESETS and not Path(text).exists():
        return Geometry.preset(text)
    return load_geometry(text) if scenario_files else Geometry.load(text)


def max_magnitude() -> float:
    """The scenario's bound on coordinates and lengths (SI units), read when a value is
    parsed (its module imports numpy)."""
    from .._validate import MAX_MAGNITUDE

    return MAX_MAGNITUDE


def number(allow_zero: bool = False, signed: bool = False,
           maximum: float | Callable[[], float] | None = None) -> Callable[[str], float]:
    """An argparse type: a finite number > 0 (≥ 0 with ``allow_zero``, any sign with
    ``signed``), and ``|v| ≤ maximum`` when given (a number, or a function giving it).
    Range limits of scenario settings are the Scenario's (checked before any work, with the
    key named)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        top = maximum() if callable(maximum) else maximum
        ok = math.isfinite(v) and (signed or (v >= 0 if allow_zero else v > 0))
        if not ok or (top is not None and abs(v) > top):
            what = "a" if signed else ("a non-negative" if allow_zero else "a positive")
            what += " finite number" + (f" of at most {top:g} in size" if top else "")
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v

    return parse


positive = number()
nonneg = number(allow_zero=True)
# Coordinates and lengths of ik/fk: within the scenario's MAX_MAGNITUDE (SI units).
coordinate = number(signed=True, maximum=max_magnitude)
length = number(maximum=max_magnitude)


def count(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse type: a whole number in ``lo..hi``."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"expected {lo}..{hi}, got {v}")
        return v

    return parse


def path_arg(text: str) -> str:
    """An argparse type: a path, not empty (``--out ""`` is an error, not "no output")."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a path, got {text!r}")
    return text


class LazyChoices(Sequence[str]):
    """argparse ``choices`` loaded on first use (a value checked, a command's help printed),
    for names defined in a module that is heavy to import. Set it on the action after
    ``add_argument``, which would otherwise read the choices at once."""

    def __init__(self, load: Callable[[], Sequence[str]]) -> None:
        self._load = load
        self._names: tuple[str, ...] | None = None

    def _get(self) -> tuple[str, ...]:
        if self._names is None:
            self._names = tuple(self._load())
        return self._names

    def __getitem__(self, i: Any) -> Any:
        return self._get()[i]

    def __len__(self) -> int:
        return len(self._get())

    def __contains__(self, value: object) -> bool:
        return value in self._get()

    def __iter__(self) -> Iterator[str]:
        return iter(self._get())


def out_dir(args: argparse.Namespace) -> Any:
    """The locked ``--out`` directory of a command (:func:`stewart_dnn.outputs.output_directory`,
    every rule checked before any work), or a no-op context when ``--out`` was not given."""
    from ..outputs import output_directory

    if args.out is None:
        return contextlib.nullcontext(None)
    return output_directory(args.out, "--out", overwrite=args.overwrite,
                            command=args.command_line)


def output_file(path: str, flag: str, overwrite: bool = False) -> None:
    """Make sure the file ``path`` can be written, before any work, under the rule of
    ``--out`` (:func:`stewart_dnn.outputs.check_output_file`: not a link, a special file
    or a directory; an existing file only with ``--overwrite``; its directory writable)."""
    from ..outputs import check_output_file

    check_output_file(path, flag, overwrite=overwrite)


def progress_printer(label: str, enabled: bool) -> Callable[[float], None] | None:
    """Progress on stderr: one line redrawn on a terminal, else a line per 5 %."""
    if not enabled:
        return None
    if sys.stderr.isatty():
        def progress(frac: float) -> None:
            print(f"\r{label}: {100 * frac:5.1f} %", end="", file=sys.stderr, flush=True)

        return progress
    last = [-1]

    def progress_lines(frac: float) -> None:
        step = int(20 * frac)
        if step > last[0]:
            last[0] = step
            print(f"{label}: {100 * frac:5.1f} %", file=sys.stderr, flush=True)

    return progress_lines


def log_to_stderr(quiet: bool) -> Callable[[str], None]:
    """A ``log`` for the long commands: lines on stderr, or nothing (``--json``)."""
    if quiet:
        return lambda msg: None
    return lambda msg: print(msg, file=sys.stderr, flush=True)
