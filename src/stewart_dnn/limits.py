"""Limits: bounds on the leg speeds, as ``B τ ≤ b`` (eq 22).

Each limit is a frozen dataclass whose :meth:`matrices` gives its rows ``(B, b)``;
:func:`stack_limits` composes several by stacking rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ._validate import as_array, as_matrix, as_vector
from .geometry import Geometry
from .pose import Pose

__all__ = ["Limit", "LegSpeedLimit", "LinearLimit", "stack_limits"]


@runtime_checkable
class Limit(Protocol):
    def matrices(self, geometry: Geometry, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """``(B, b)`` rows of eq (22) at ``pose``."""
        ...


@dataclass(frozen=True)
class LegSpeedLimit:
    """``|τ_i| ≤ η_i``: ``B = [I6; −I6]``, ``b = [η; η]`` (Sec. VII-B). ``eta`` scalar or (6,)."""

    eta: float | np.ndarray

    def __post_init__(self) -> None:
        eta = as_array(self.eta, "eta")
        eta = as_vector(np.full(6, eta) if eta.ndim == 0 else eta, 6, "eta")
        if np.any(eta <= 0):
            raise ValueError(f"eta: leg-speed bounds must be positive, got {eta}")
        object.__setattr__(self, "eta", eta)

    def matrices(self, geometry: Geometry, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.vstack([np.eye(6), -np.eye(6)]), np.concatenate([self.eta, self.eta])


@dataclass(frozen=True)
class LinearLimit:
    """Any ``B τ ≤ b`` with ``B`` of shape (k, 6)."""

    B: np.ndarray
    b: np.ndarray

    def __post_init__(self) -> None:
        B = as_matrix(self.B, 6, "B")
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "b", as_vector(self.b, B.shape[0], "b"))

    def matrices(self, geometry: Geometry, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.B), np.array(self.b)


def stack_limits(
    limits: Limit | list[Limit] | tuple[Limit, ...], geometry: Geometry, pose: Pose
) -> tuple[np.ndarray, np.ndarray]:
    """Stack the rows of several limits into one ``(B, b)``; no limits gives ``k = 0``."""
    if hasattr(limits, "matrices"):  # see stack_tasks on why not isinstance
        limits = [limits]
    rows, rhs = [np.zeros((0, 6))], [np.zeros(0)]
    for i, lim in enumerate(limits):
        if not hasattr(lim, "matrices"):
            raise ValueError(f"limits[{i}]: {type(lim).__name__} has no matrices() method")
        B, b = lim.matrices(geometry, pose)
        rows.append(B)
        rhs.append(b)
    return np.vstack(rows), np.concatenate(rhs)
