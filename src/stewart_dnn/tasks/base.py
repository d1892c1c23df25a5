"""The task protocol (:class:`Task`), its compiled form (:class:`CompiledTask`) and the
built-in kinds' common part (:class:`BuiltinTask`, the task record helpers).

A task is rows ``A2 π̇ = α`` of eq (20) at a pose. Besides its rows, every task answers what
a run, a plot and a viewer read of it, by a method the base class declares with the answer
of a task that follows no reference (a user task, a rate, constant rows): the pose at which
it has no error (:meth:`Task.reference`), its errors along a run (:meth:`Task.errors`), the
platform point and axes it places (:attr:`Task.tool_point`, :attr:`Task.tool_axes`), the
same task held at a pose (:meth:`Task.held_at`) and its gains (:attr:`Task.gains`,
:meth:`Task.with_gains`). No caller asks a task's class.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .._kernels import (
    PATH_NONE,
    REF_P,
    REF_R,
    REF_V,
    TASK_HEIGHT,
    TASK_LINEAR,
    TASK_ORIENTATION,
    TASK_POINTING,
    TASK_POSE,
    TASK_POSITION,
    TASK_WORK,
    TK_AXIS,
    TK_B1,
    TK_CODE,
    TK_GAIN,
    TK_GAIN_R,
    TK_KIND,
    TK_LEN,
    TK_POINT,
    TK_REF,
    TK_ROW0,
    TK_ROWS,
    task_reference_into,
    task_rows_into,
)
from .._validate import as_vector
from ..paths import PosePath, RotationPath, path_code
from ..pose import Pose
from ..trajectories import Trajectory

#: Task kinds the compiled tick evaluates, with the rows of each (``"linear"``: as many as
#: its matrix has, up to 6), and their codes in a task record (``_kernels.TASK_*``).
COMPILED_KINDS = {"position": 3, "orientation": 3, "pose": 6, "pointing": 5, "height": 1,
                  "linear": 6}
_KIND_CODES = {"position": TASK_POSITION, "orientation": TASK_ORIENTATION,
               "pose": TASK_POSE, "pointing": TASK_POINTING, "height": TASK_HEIGHT,
               "linear": TASK_LINEAR}

#: A task's point reference at a time: ``(p_d, e')``, the desired position of the platform
#: point ``e'`` (platform frame) that the task places.
PointReference = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class CompiledTask:
    """A task in the form the compiled tick evaluates: a ``kind`` of :data:`COMPILED_KINDS`
    and that kind's constants ``params`` (read-only float64; ``"position"``: the point
    ``e'`` in the platform frame). The compiled tick computes the rows itself, and ``α``
    from the controller's reference and gain, never calling :meth:`Task.matrices`."""

    kind: str
    params: np.ndarray
    #: the task's record in the compiled task program (``_kernels.TK_*``); None for the
    #: controller's own position task on its trajectory (the shorthand)
    record: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.kind not in COMPILED_KINDS:
            raise ValueError(f"kind: expected one of {', '.join(COMPILED_KINDS)}, "
                             f"got {self.kind!r}")
        object.__setattr__(self, "params", as_vector(self.params, np.size(self.params),
                                                     "params"))
        if self.record is not None:
            rec = np.array(self.record, dtype=np.float64)
            rec.setflags(write=False)
            object.__setattr__(self, "record", rec)

    @property
    def rows(self) -> int:
        """``m`` of this task."""
        if self.record is not None:
            return int(self.record[TK_ROWS])
        return COMPILED_KINDS[self.kind]


class Task(ABC):
    """A task of eq (20): rows ``A2 π̇ = α`` at a pose.

    Subclass it and define :meth:`matrices`; that is a Python task, stacked once a tick by
    :func:`~stewart_dnn.tasks.stack_tasks`. A built-in kind that the compiled tick
    evaluates also returns its :class:`CompiledTask` from :meth:`compiled_form`. The other
    methods have the answers of a task that follows no reference; a task on one overrides
    them. An ABC, not a ``typing.Protocol``: every task then has them all, so no caller
    asks ``hasattr``, and ``isinstance(x, Task)`` is cheap (the controller checks its tasks
    once, at construction, anyway).
    """

    __slots__ = ()

    @abstractmethod
    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """``(A2, α)`` rows of eq (20) at ``pose``: ``A2`` (m, 6), ``α`` (m,)."""

    def rows_at(self, t: float, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """``(A2, α)`` at time ``t`` and ``pose``: :meth:`matrices` (the default, for a task
        that follows no path); a task on a path evaluates its reference at ``t``."""
        return self.matrices(pose)

    def compiled_form(self) -> CompiledTask | None:
        """This task as the compiled tick evaluates it, or ``None`` (the default): a Python
        task, whose :meth:`matrices` are stacked every tick."""
        return None

    def reference(self, t: float,
                  rotation: np.ndarray) -> tuple[np.ndarray, PointReference | None]:
        """What this task sets of the pose at which it has no error at time ``t``: the
        rotation, from ``rotation`` (what the tasks before it in a stack set; returned as it
        is by a task that sets none, the default), and its point reference ``(p_d, e')``,
        or None (the default). :func:`~stewart_dnn.tasks.reference_pose` composes them."""
        return rotation, None

    def errors(self, t: np.ndarray, P: np.ndarray, Rs: np.ndarray) -> dict[str, np.ndarray]:
        """This task's errors along a run at times ``t`` (n,) and poses ``P`` (n, 3),
        ``Rs`` (n, 3, 3), named as :func:`~stewart_dnn.tasks.task_errors` records them:
        ``p_d``, ``v_d`` and ``error`` = ``p_d − (p + R e')`` of a task that places a point,
        ``orientation_error_deg`` of one that sets the rotation, ``axis_error_deg`` of one
        that points an axis. None (the default) for a task without a reference."""
        return {}

    @property
    def error_names(self) -> tuple[str, ...]:
        """The names :meth:`errors` returns (without computing them)."""
        return ()

    @property
    def tool_point(self) -> np.ndarray | None:
        """The platform point ``e'`` (platform frame) whose path this task tracks, or None
        (the default): the point of a run's ``p_d`` and error, and the tool drawn."""
        return None

    @property
    def tool_axes(self) -> np.ndarray | None:
        """The platform axes (k, 3), platform frame, whose direction this task sets: one
        (a pointing task's axis ``a'``), the platform frame ``I3`` (a task on a rotation),
        or None (the default)."""
        return None

    def held_at(self, pose: Pose) -> Task | None:
        """This task with its reference held at what it is at ``pose`` (a fixed point, a
        fixed rotation; its gains and offset kept), or None (the default: nothing to hold).
        What a live target steers (:meth:`~stewart_dnn.controller.Controller.hold_reference`
        rewrites those constants)."""
        return None

    @property
    def gains(self) -> dict[str, float]:
        """This task's feedback gains by name (1/s; none by default): what a sweep sets."""
        return {}

    def with_gains(self, **gains: float) -> Task:
        """The same task with the gains ``gains`` changed (names of :attr:`gains`)."""
        unknown = sorted(set(gains) - set(self.gains))
        if unknown:
            have = ", ".join(self.gains) or "none"
            raise ValueError(f"{unknown[0]}: not a gain of {type(self).__name__} "
                             f"(its gains: {have})")
        return self._rebuilt(**gains)

    def _rebuilt(self, **changes: Any) -> Task:
        raise NotImplementedError  # pragma: no cover (a task with gains defines it)


# ---------------------------------------------------------------- the task record
def code_block(code: np.ndarray | None) -> list[float]:
    """A path's code preceded by its length in a task record (PATH_NONE: evaluated in
    Python, its reference written per tick)."""
    values = [float(PATH_NONE)] if code is None else [float(c) for c in code]
    return [float(len(values)), *values]


def task_record(kind: str, rows: int, gains: tuple[float, float], point: np.ndarray,
                blocks: list[float], axis: np.ndarray | None = None) -> np.ndarray:
    """A task record (``_kernels.TK_*``): its kind and rows, ``gains`` (``K``, then ``K_R``
    or ``K_a``), the point ``e'``, its code ``blocks``, and ``b'`` ⊥ ``axis``."""
    rec = np.zeros(TK_CODE + len(blocks))
    rec[TK_KIND] = _KIND_CODES[kind]
    rec[TK_ROWS] = rows
    rec[TK_LEN] = rec.size
    rec[TK_GAIN], rec[TK_GAIN_R] = gains
    rec[TK_POINT:TK_POINT + 3] = point
    if axis is not None:
        rec[TK_AXIS:TK_AXIS + 3] = axis
        # b' ⊥ a': the base axis least aligned with a', made orthogonal to it
        e = np.zeros(3)
        e[int(np.argmin(np.abs(axis)))] = 1.0
        b1 = e - (e @ axis) * axis
        rec[TK_B1:TK_B1 + 3] = b1 / np.linalg.norm(b1)
    R = rec[TK_REF + REF_R:TK_REF + REF_R + 9].reshape(3, 3)
    R[:] = np.eye(3)  # a reference rotation until the first tick writes one
    rec[TK_CODE:] = blocks
    rec.setflags(write=False)
    return rec


# ---------------------------------------------------------------- argument checks
def check_gain(value: float, key: str) -> float:
    """A feedback gain (1/s): a non-negative number."""
    g = float(as_vector(value, 1, key)[0])
    if g < 0:
        raise ValueError(f"{key}: expected a non-negative gain (1/s), got {g}")
    return g


def check_offset(value: object) -> np.ndarray:
    """The task's point ``e'`` (platform frame; None: the origin)."""
    return np.zeros(3) if value is None else as_vector(value, 3, "offset")


def is_path(value: object) -> bool:
    """Whether a kind's first argument is a path (else a constant rate)."""
    return isinstance(value, (Trajectory, RotationPath))


def constant_rate(value: object, n: int, what: str) -> np.ndarray:
    """A kind's first argument given as a constant rate: ``n`` finite numbers."""
    return as_vector(value, n, f"path (a constant {what})")


def position_path(value: object, key: str) -> Trajectory:
    """``value`` as a position path (a Trajectory)."""
    if not isinstance(value, Trajectory):
        raise ValueError(f"{key}: expected a Trajectory (a position path), got "
                         f"{type(value).__name__}")
    return value


def rotation_path(value: object, key: str) -> RotationPath:
    """``value`` as a rotation path (a RotationPath, or a PosePath's rotation)."""
    if isinstance(value, PosePath):
        return value.rotation_path
    if not isinstance(value, RotationPath):
        raise ValueError(f"{key}: expected a RotationPath or a PosePath, got "
                         f"{type(value).__name__}")
    return value


# ---------------------------------------------------------------- errors along a run
def point_errors(path: Trajectory, offset: np.ndarray, t: np.ndarray, P: np.ndarray,
                 Rs: np.ndarray) -> dict[str, np.ndarray]:
    """``p_d``, ``v_d`` and ``error`` = ``p_d − (p + R e')`` of the point ``e'`` on
    ``path``."""
    pd, vd = path(t)
    return {"p_d": pd, "v_d": vd, "error": pd - (P + Rs @ offset)}


def rotation_error_deg(Rd: np.ndarray, Rs: np.ndarray) -> np.ndarray:
    """The angle (degrees) of ``R_d Rᵀ`` at each sample."""
    from scipy.spatial.transform import Rotation  # here: start-up need not import scipy

    E = Rotation.from_matrix(Rd @ np.transpose(Rs, (0, 2, 1)))
    return np.degrees(np.linalg.norm(E.as_rotvec(), axis=1))


POINT_ERRORS = ("p_d", "v_d", "error")


# ---------------------------------------------------------------- the built-in kinds
class BuiltinTask(Task):
    """A built-in kind. On a ``path``: its record (``_kernels.TK_*``), evaluated by the
    compiled kernels; a position path without a compiled code is evaluated in Python
    (``_python``: the path whose ``p_d``, ``ṗ_d`` the record's reference takes, or None).
    Given a constant ``rate`` (``path`` None): one instant's velocity task, the rows of
    :meth:`_rate_rows` (a Python task). Read-only once built."""

    kind: ClassVar[str]
    path: Any
    gain: float
    _record: np.ndarray | None
    _python: Trajectory | None

    def _on_path(self, record: np.ndarray, python: Trajectory | None = None,
                 **values: object) -> None:
        self._set(_record=record, _python=python, **values)

    def _given_rate(self, **values: object) -> None:
        self._set(path=None, _record=None, _python=None, **values)

    def _point_path(self, position: object, gains: tuple[float, float], point: np.ndarray,
                    blocks: Sequence[float] = (), tool_axis: np.ndarray | None = None,
                    **values: object) -> None:
        """On a path whose point ``e'`` (``point``) follows the position path ``position``
        (its code, then the code ``blocks`` of the task's other paths, in the record; and
        the axis ``a'`` of a pointing task); ``values``: the task's attributes."""
        path = position_path(position, "path")
        code = path_code(path)
        self._on_path(task_record(self.kind, self.rows, gains, point,
                                  code_block(code) + list(blocks), tool_axis),
                      None if code is not None else path, **values)

    @property
    def rows(self) -> int:
        """``m`` of this task."""
        return COMPILED_KINDS[self.kind]

    @property
    def record(self) -> np.ndarray:
        """This task's record in the compiled task program (``_kernels.TK_*``, read-only;
        :func:`~stewart_dnn.tasks.task_program` lays records in order). A task given a rate
        has none (a ``ValueError``)."""
        if self._record is None:
            raise ValueError(f"{type(self).__name__} given a rate has no task record")
        return self._record

    def _rate_rows(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError  # pragma: no cover (a kind with a rate form defines it)

    def _rate_form(self) -> CompiledTask | None:
        """The compiled form of the rate form (none: a Python task)."""
        return None

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """On a path: the rows at ``t = 0`` (see :meth:`rows_at`); given a rate, its rows."""
        return self.rows_at(0.0, pose)

    def rows_at(self, t: float, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """``(A2, α)`` at time ``t`` and ``pose``: on a path, the kernels of the compiled
        tick on a copy of this task's record; given a rate, its rows."""
        if self._record is None:
            return self._rate_rows(pose)
        rec = np.array(self._record)
        self.fill_reference(rec, t)
        work = np.zeros(TASK_WORK)
        task_reference_into(rec, float(t), work)
        m = int(rec[TK_ROWS])
        rec[TK_ROW0] = 0
        A2, alpha = np.zeros((m, 6)), np.zeros(m)
        task_rows_into(rec, np.ascontiguousarray(pose.position),
                       np.ascontiguousarray(pose.rotation), A2, alpha, work)
        return A2, alpha

    def fill_reference(self, rec: np.ndarray, t: float) -> None:
        """Write the part of ``rec``'s reference that Python evaluates (a position path
        without a compiled code) at ``t``."""
        if self._python is not None:
            p, v = self._python(float(t))
            rec[TK_REF + REF_P:TK_REF + REF_P + 3] = p
            rec[TK_REF + REF_V:TK_REF + REF_V + 3] = v

    def compiled_form(self) -> CompiledTask | None:
        """On a path: its record, when every path has a compiled code (else a Python
        task); given a rate: :meth:`_rate_form`."""
        if self._record is None:
            return self._rate_form()
        if self._python is not None:
            return None
        return CompiledTask(self.kind, self._record[TK_POINT:TK_POINT + 3], self._record)

    @property
    def gains(self) -> dict[str, float]:
        return {"gain": self.gain}

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only (build a new one)")

    def _set(self, **values: object) -> None:
        for name, value in values.items():
            object.__setattr__(self, name, value)
