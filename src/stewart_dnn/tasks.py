"""Tasks: what the platform must do, as ``A2 π̇ = α`` (eq 20).

Each task is a frozen dataclass whose :meth:`matrices` gives its rows ``(A2, α)`` at a pose;
:func:`stack_tasks` composes several by stacking rows. ``π̇ = (v, ω)``: linear velocity of the
platform origin, then angular velocity, both in the base frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ._validate import as_matrix, as_vector
from .pose import Pose, skew

__all__ = [
    "Task",
    "PositionTask",
    "HeightTask",
    "OrientationTask",
    "PoseTask",
    "LinearTask",
    "stack_tasks",
]


@runtime_checkable
class Task(Protocol):
    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """``(A2, α)`` rows of eq (20) at ``pose``."""
        ...


@dataclass(frozen=True)
class PositionTask:
    """Velocity of a platform point (m = 3): ``v + ω × (R e') = velocity``.

    ``offset`` is the point ``e'`` in the platform frame (default the origin, as in the
    paper's Sec. VII-A, giving ``A2 = [I3 0]``).
    """

    velocity: np.ndarray
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity", as_vector(self.velocity, 3, "velocity"))
        object.__setattr__(self, "offset", as_vector(self.offset, 3, "offset"))

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        A2 = np.zeros((3, 6))
        A2[:, :3] = np.eye(3)
        if np.any(self.offset):
            # ω × (R e') = −[R e']× ω
            A2[:, 3:] = -skew(pose.rotation @ self.offset)
        return A2, np.array(self.velocity)


@dataclass(frozen=True)
class HeightTask:
    """Vertical speed of the platform origin (m = 1): ``A2 = [0 0 1 0 0 0]`` (Sec. IV)."""

    rate: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate", float(as_vector(self.rate, 1, "rate")[0]))

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]), np.array([self.rate])


@dataclass(frozen=True)
class OrientationTask:
    """Angular velocity in the base frame (m = 3): ``A2 = [0 I3]``."""

    angular_velocity: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "angular_velocity", as_vector(self.angular_velocity, 3, "angular_velocity")
        )

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        A2 = np.zeros((3, 6))
        A2[:, 3:] = np.eye(3)
        return A2, np.array(self.angular_velocity)


@dataclass(frozen=True)
class PoseTask:
    """The full twist ``(v, ω)`` (m = 6): no redundancy is left, but the limits still apply."""

    twist: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "twist", as_vector(self.twist, 6, "twist"))

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(6), np.array(self.twist)


@dataclass(frozen=True)
class LinearTask:
    """Any ``A2 π̇ = α`` with ``A2`` of shape (m, 6)."""

    A2: np.ndarray
    alpha: np.ndarray

    def __post_init__(self) -> None:
        A2 = as_matrix(self.A2, 6, "A2", max_rows=6)
        object.__setattr__(self, "A2", A2)
        object.__setattr__(self, "alpha", as_vector(self.alpha, A2.shape[0], "alpha"))

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.A2), np.array(self.alpha)


def stack_tasks(
    tasks: Task | list[Task] | tuple[Task, ...], pose: Pose
) -> tuple[np.ndarray, np.ndarray]:
    """Stack the rows of several tasks into one ``(A2, α)``; 0 < m ≤ 6 overall."""
    # hasattr, not isinstance(·, Task): a runtime Protocol check costs ~10 µs per task,
    # and this runs every control tick.
    if hasattr(tasks, "matrices"):
        tasks = [tasks]
    tasks = list(tasks)
    if not tasks:
        raise ValueError("tasks: at least one task is needed")
    rows, rhs = [], []
    for i, task in enumerate(tasks):
        if not hasattr(task, "matrices"):
            raise ValueError(f"tasks[{i}]: {type(task).__name__} has no matrices(pose) method")
        A2, alpha = task.matrices(pose)
        rows.append(A2)
        rhs.append(alpha)
    A2 = np.vstack(rows)
    if A2.shape[0] > 6:
        raise ValueError(f"tasks: {A2.shape[0]} rows in all; at most 6 fit a six-DOF platform")
    return A2, np.concatenate(rhs)
