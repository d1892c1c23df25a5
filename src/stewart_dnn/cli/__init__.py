"""The ``stewart-dnn`` command line: :func:`main` parses and dispatches; each command lives in
a module of this package (a thin layer over a library function) that adds its own subparser.

Building the parser imports no numpy, scipy, numba or matplotlib (``--version`` and
``--help`` answer at once); a command imports what it needs when it runs.
"""

from __future__ import annotations

import argparse
import shlex
import signal
import sys

from .. import __version__
from . import (
    analyze,
    bench,
    compare,
    compile,
    cue,
    geometry,
    ik,
    reproduce,
    ros2,
    simulate,
    sweep,
    view,
)
from .common import Parser

__all__ = ["build_parser", "main"]

# In the order of the help text.
_COMMANDS = (ik, geometry, simulate, view, reproduce, analyze, sweep, cue, bench, compare,
             compile, ros2)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="stewart-dnn",
        description="Kinematic redundancy resolution for Stewart platforms "
        "(dual dynamic neural network, eq 33 of the paper).",
    )
    parser.add_argument("--version", action="version", version=f"stewart-dnn {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=Parser)
    for command in _COMMANDS:
        command.add_parsers(sub)
    return parser


def _sigterm(signum: int, frame: object) -> None:
    """SIGTERM stops a command as Ctrl-C does: the run so far is kept, exit 130."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """The command line ``argv`` (default ``sys.argv[1:]``: the process's own, which then
    ends with the command, and may run a one-pose command's kernels as Python: see
    :mod:`.first_run`); the exit code."""
    own_process = argv is None
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        before = signal.signal(signal.SIGTERM, _sigterm)
    except ValueError:  # not the main thread: leave signals alone
        before = None
    try:
        return _main(argv, own_process)
    except KeyboardInterrupt as exc:
        print(f"stewart-dnn: {str(exc) or 'interrupted'}", file=sys.stderr)
        return 130
    finally:
        if before is not None:
            signal.signal(signal.SIGTERM, before)


def _main(argv: list[str], own_process: bool) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    args.command_line = shlex.join(["stewart-dnn", *argv])  # for the output lock's holder
    from ..errors import StewartDnnError
    from ..outputs import os_error_message

    try:
        if own_process:
            from .first_run import interpret_one_pose

            interpret_one_pose(args.command)
        if args.command != "simulate":  # simulate's own: it may answer before compiling
            compile.notice_if_cold(args.command)
        return int(args.func(args))
    except OSError as exc:  # "PATH: what is wrong", not "[Errno 36] File name too long"
        print(f"stewart-dnn: error: {os_error_message(exc)}".splitlines()[0], file=sys.stderr)
        return 2
    except (StewartDnnError, ValueError) as exc:
        print(f"stewart-dnn: error: {exc}".splitlines()[0], file=sys.stderr)
        return 2
