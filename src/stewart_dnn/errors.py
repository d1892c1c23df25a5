"""The package's own errors: one base class, so a caller (and the CLI) can catch them all.

Each subclass that is also a ``ValueError`` stays one, so ``except ValueError`` keeps working
where it did before. :class:`Interrupted` is the exception: a ``KeyboardInterrupt`` that
carries what an interrupted run had computed.
"""

from __future__ import annotations

__all__ = ["StewartDnnError", "KinematicsError", "ScenarioError", "SolverError", "OutputError",
           "SupervisorError", "Interrupted"]


class StewartDnnError(Exception):
    """Base class of every error stewart-dnn raises on purpose; the message names the cause."""


class KinematicsError(StewartDnnError):
    """A pose or a set of leg lengths that the kinematics cannot handle."""


class ScenarioError(StewartDnnError, ValueError):
    """A scenario file or override that is wrong; the message names the key."""


class SolverError(StewartDnnError, ValueError):
    """A QP or solver option that cannot be used; the message names it."""


class OutputError(StewartDnnError, ValueError):
    """An output path that cannot be written, or that another writer holds; the message
    names the path (and the holder)."""


class SupervisorError(StewartDnnError, ValueError):
    """A supervisor's option or setting that cannot be used; the message names it."""


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (or, under the command line, SIGTERM) stopped a run; ``result`` is what had
    been computed: a :class:`~stewart_dnn.result.Result` with ``status = "interrupted"``
    (the ticks or samples reached), a list of them for a batch, or the rows of
    ``reproduce``.

    The one error of the package that is not a :class:`StewartDnnError`, on purpose: it is
    a ``KeyboardInterrupt``, so that an ``except Exception`` never swallows a Ctrl-C and a
    library call that does not catch it stops as Python's own would."""

    def __init__(self, result: object, message: str = "interrupted") -> None:
        super().__init__(message)
        self.result = result
