"""The package's own errors: one base class, so a caller (and the CLI) can catch them all.

Each subclass that is also a ``ValueError`` stays one, so ``except ValueError`` keeps working
where it did before.
"""

from __future__ import annotations

__all__ = ["StewartDnnError", "KinematicsError", "ScenarioError", "SolverError"]


class StewartDnnError(Exception):
    """Base class of every error stewart-dnn raises on purpose; the message names the cause."""


class KinematicsError(StewartDnnError):
    """A pose or a set of leg lengths that the kinematics cannot handle."""


class ScenarioError(StewartDnnError, ValueError):
    """A scenario file or override that is wrong; the message names the key."""


class SolverError(StewartDnnError, ValueError):
    """A QP or solver option that cannot be used; the message names it."""
