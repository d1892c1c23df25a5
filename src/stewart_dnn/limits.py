"""Limits: bounds on the leg speeds, as ``B τ ≤ b`` (eq 22).

Each limit is a frozen dataclass whose :meth:`matrices` gives its rows ``(B, b)``;
:func:`stack_limits` composes several by stacking rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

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
        eta = np.array(self.eta, dtype=np.float64)
        if eta.ndim == 0:
            eta = np.full(6, float(eta))
        if eta.shape != (6,):
            raise ValueError(f"eta: expected a number or 6 values, got shape {np.shape(self.eta)}")
        if not np.all(np.isfinite(eta)) or np.any(eta <= 0):
            raise ValueError(f"eta: leg-speed bounds must be positive and finite, got {eta}")
        eta.setflags(write=False)
        object.__setattr__(self, "eta", eta)

    def matrices(self, geometry: Geometry, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.vstack([np.eye(6), -np.eye(6)]), np.concatenate([self.eta, self.eta])


@dataclass(frozen=True)
class LinearLimit:
    """Any ``B τ ≤ b`` with ``B`` of shape (k, 6)."""

    B: np.ndarray
    b: np.ndarray

    def __post_init__(self) -> None:
        B = np.array(self.B, dtype=np.float64)
        if B.ndim == 1:
            B = B[None, :]
        if B.ndim != 2 or B.shape[1] != 6 or B.shape[0] == 0:
            raise ValueError(f"B: expected shape (k, 6) with k >= 1, got {np.shape(self.B)}")
        b = np.array(self.b, dtype=np.float64).reshape(-1)
        if b.shape != (B.shape[0],):
            raise ValueError(f"b: expected {B.shape[0]} values, got shape {np.shape(self.b)}")
        for key, arr in (("B", B), ("b", b)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{key}: contains NaN or infinite entries")
            arr.setflags(write=False)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "b", b)

    def matrices(self, geometry: Geometry, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.B), np.array(self.b)


def stack_limits(
    limits: Limit | list[Limit] | tuple[Limit, ...], geometry: Geometry, pose: Pose
) -> tuple[np.ndarray, np.ndarray]:
    """Stack the rows of several limits into one ``(B, b)``; no limits gives ``k = 0``."""
    if isinstance(limits, Limit):
        limits = [limits]
    rows, rhs = [np.zeros((0, 6))], [np.zeros(0)]
    for i, lim in enumerate(limits):
        if not isinstance(lim, Limit):
            raise ValueError(f"limits[{i}]: {type(lim).__name__} has no matrices() method")
        B, b = lim.matrices(geometry, pose)
        rows.append(B)
        rhs.append(b)
    return np.vstack(rows), np.concatenate(rhs)
