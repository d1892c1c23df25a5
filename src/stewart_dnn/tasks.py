"""Tasks: what the platform must do, as ``A2 π̇ = α`` (eq 20).

Every task is a :class:`Task`: its :meth:`~Task.matrices` give its rows ``(A2, α)`` at a pose,
and :meth:`~Task.compiled_form` says whether the compiled tick evaluates it (and as what);
:func:`stack_tasks` composes several by stacking rows. ``π̇ = (v, ω)``: linear velocity of the
platform origin, then angular velocity, both in the base frame. ``docs/extending.md`` shows
how to write one.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ._validate import as_list_of, as_matrix, as_vector
from .pose import Pose, skew

__all__ = [
    "Task",
    "CompiledTask",
    "COMPILED_KINDS",
    "PositionTask",
    "HeightTask",
    "OrientationTask",
    "PoseTask",
    "LinearTask",
    "stack_tasks",
    "compiled_stack",
    "check_tasks",
]

#: Task kinds the compiled tick evaluates, with the rows of each. Today one: the position
#: of a platform point, ``α = ṗ_d + K (p_d − p_e)`` on the controller's trajectory.
COMPILED_KINDS = {"position": 3}
# The stacks of kinds the compiled tick evaluates, in order (a stack is the controller's own
# position task followed by its extra tasks): today the position task alone.
_COMPILED_STACKS: tuple[tuple[str, ...], ...] = (("position",),)


@dataclass(frozen=True)
class CompiledTask:
    """A task in the form the compiled tick evaluates: a ``kind`` of :data:`COMPILED_KINDS`
    and that kind's constants ``params`` (read-only float64; ``"position"``: the point
    ``e'`` in the platform frame). The compiled tick computes the rows itself, and ``α``
    from the controller's reference and gain, never calling :meth:`Task.matrices`."""

    kind: str
    params: np.ndarray

    def __post_init__(self) -> None:
        if self.kind not in COMPILED_KINDS:
            raise ValueError(f"kind: expected one of {', '.join(COMPILED_KINDS)}, "
                             f"got {self.kind!r}")
        object.__setattr__(self, "params", as_vector(self.params, np.size(self.params),
                                                     "params"))

    @property
    def rows(self) -> int:
        """``m`` of this kind."""
        return COMPILED_KINDS[self.kind]


class Task(ABC):
    """A task of eq (20): rows ``A2 π̇ = α`` at a pose.

    Subclass it and define :meth:`matrices`; that is a Python task, stacked once a tick by
    :func:`stack_tasks`. A built-in kind that the compiled tick evaluates also returns its
    :class:`CompiledTask` from :meth:`compiled_form`. An ABC, not a ``typing.Protocol``:
    every task then has ``compiled_form`` (the default says "Python"), so no caller asks
    ``hasattr``, and ``isinstance(x, Task)`` is cheap (a runtime Protocol check costs ~10 µs;
    the controller checks its tasks once, at construction, anyway).
    """

    __slots__ = ()

    @abstractmethod
    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """``(A2, α)`` rows of eq (20) at ``pose``: ``A2`` (m, 6), ``α`` (m,)."""

    def compiled_form(self) -> CompiledTask | None:
        """This task as the compiled tick evaluates it, or ``None`` (the default): a Python
        task, whose :meth:`matrices` are stacked every tick."""
        return None


@dataclass(frozen=True)
class PositionTask(Task):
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

    def compiled_form(self) -> CompiledTask:
        """Kind ``"position"`` with the point ``e'``: the compiled tick's task when it is the
        controller's own (the tick takes ``α`` from the trajectory, not ``velocity``)."""
        return CompiledTask("position", self.offset)


@dataclass(frozen=True)
class HeightTask(Task):
    """Vertical speed of the platform origin (m = 1): ``A2 = [0 0 1 0 0 0]`` (Sec. IV)."""

    rate: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate", float(as_vector(self.rate, 1, "rate")[0]))

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]), np.array([self.rate])


@dataclass(frozen=True)
class OrientationTask(Task):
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
class PoseTask(Task):
    """The full twist ``(v, ω)`` (m = 6): no redundancy is left, but the limits still apply."""

    twist: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "twist", as_vector(self.twist, 6, "twist"))

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(6), np.array(self.twist)


@dataclass(frozen=True)
class LinearTask(Task):
    """Any ``A2 π̇ = α`` with ``A2`` of shape (m, 6)."""

    A2: np.ndarray
    alpha: np.ndarray

    def __post_init__(self) -> None:
        A2 = as_matrix(self.A2, 6, "A2", max_rows=6)
        object.__setattr__(self, "A2", A2)
        object.__setattr__(self, "alpha", as_vector(self.alpha, A2.shape[0], "alpha"))

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.A2), np.array(self.alpha)


def check_tasks(tasks: Task | Sequence[Task], key: str = "tasks") -> list[Task]:
    """``tasks`` as a list, every entry a :class:`Task` (a ``ValueError`` naming the first
    that is not)."""
    return as_list_of(tasks, Task, key)


def stack_tasks(tasks: Task | Sequence[Task], pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """Stack the rows of several tasks into one ``(A2, α)``; 0 < m ≤ 6 overall."""
    tasks = check_tasks(tasks)
    if not tasks:
        raise ValueError("tasks: at least one task is needed")
    rows, rhs = [], []
    for task in tasks:
        A2, alpha = task.matrices(pose)
        rows.append(A2)
        rhs.append(alpha)
    A2 = np.vstack(rows)
    if A2.shape[0] > 6:
        raise ValueError(f"tasks: {A2.shape[0]} rows in all; at most 6 fit a six-DOF platform")
    return A2, np.concatenate(rhs)


def compiled_stack(tasks: Sequence[Task]) -> tuple[CompiledTask, ...] | None:
    """The compiled forms of ``tasks`` (a controller's whole stack, its own position task
    first) when the compiled tick evaluates that stack; ``None`` when some task is a Python
    one or the tick has no code for that stack (then it is stacked in Python every tick)."""
    forms = [task.compiled_form() for task in tasks]
    compiled = tuple(f for f in forms if f is not None)
    if len(compiled) < len(forms) or tuple(f.kind for f in compiled) not in _COMPILED_STACKS:
        return None
    return compiled
