"""Limits: bounds on the leg speeds, as ``B τ ≤ b`` (eq 22).

Each limit is a frozen dataclass whose :meth:`matrices` gives its rows ``(B, b)``;
:func:`stack_limits` composes several by stacking rows.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from ._validate import as_array, as_matrix, as_vector
from .geometry import Geometry
from .pose import Pose

__all__ = ["Limit", "LegSpeedLimit", "LinearLimit", "stack_limits", "affine_rows"]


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

    def affine(self, geometry: Geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(B, b0, S)`` with ``b = b0 + S r`` (see :func:`affine_rows`)."""
        return np.vstack([np.eye(6), -np.eye(6)]), np.concatenate([self.eta, self.eta]), \
            np.zeros((12, 6))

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

    def affine(self, geometry: Geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.array(self.B), np.array(self.b), np.zeros((self.B.shape[0], 6))

    def matrices(self, geometry: Geometry, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.B), np.array(self.b)


def affine_rows(limits: Sequence, geometry: Geometry
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The stacked limits as ``B τ ≤ b0 + S r`` (``r`` the current leg lengths), or ``None``
    when some limit has no ``affine(geometry)`` form (then it is stacked per tick).

    Every built-in limit of eq (22) is of this form, with ``B`` and ``S`` constant, so the
    per-tick path needs only ``b = b0 + S r``.
    """
    if not all(hasattr(lim, "affine") for lim in limits):
        return None
    rows = [lim.affine(geometry) for lim in limits]
    if not rows:
        return np.zeros((0, 6)), np.zeros(0), np.zeros((0, 6))
    return (np.vstack([r[0] for r in rows]), np.concatenate([r[1] for r in rows]),
            np.vstack([r[2] for r in rows]))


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
