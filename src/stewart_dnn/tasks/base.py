"""Tasks: what the platform must do, as ``A2 π̇ = α`` (eq 20).

Every task is a :class:`Task`: its :meth:`~Task.rows_at` give its rows ``(A2, α)`` at a time
and pose (:meth:`~Task.matrices` at a pose, for a task that does not follow a path), and
:meth:`~Task.compiled_form` says whether the compiled tick evaluates it (and as what);
:func:`stack_tasks` composes several by stacking rows. ``π̇ = (v, ω)``: linear velocity of the
platform origin, then angular velocity, both in the base frame. ``docs/extending.md`` shows
how to write one, ``docs/tasks.md`` describes the built-in kinds.

Each built-in kind comes in two forms. Given a rate (``PositionTask([vx, vy, vz])``), it is
one instant's velocity task, ``α`` that rate (what :class:`~stewart_dnn.qp.RedundancyQP`
takes). Given a path (``PositionTask(Circle(...), gain=10)``), it tracks it with feedback,
``α = feed-forward + K × error``, and is evaluated inside the compiled tick (the path's
reference, the rows and ``α``): a :class:`~stewart_dnn.controller.Controller` takes a stack
of them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from . import _kernels as K
from ._validate import as_list_of, as_matrix, as_vector
from .paths import FixedRotation, Point, PosePath, RotationPath, path_code
from .pose import Pose, skew, so3_exp
from .trajectories import Trajectory

__all__ = [
    "Task",
    "CompiledTask",
    "COMPILED_KINDS",
    "PositionTask",
    "HeightTask",
    "OrientationTask",
    "PoseTask",
    "LinearTask",
    "PointingTask",
    "stack_tasks",
    "compiled_stack",
    "check_tasks",
    "check_stack",
    "task_program",
    "reference_pose",
    "task_errors",
    "roll_held",
]

#: Task kinds the compiled tick evaluates, with the rows of each (``"linear"``: as many as
#: its matrix has, up to 6), and their codes in a task record (``_kernels.TASK_*``).
COMPILED_KINDS = {"position": 3, "orientation": 3, "pose": 6, "pointing": 5, "height": 1,
                  "linear": 6}
_KIND_CODES = {"position": K.TASK_POSITION, "orientation": K.TASK_ORIENTATION,
               "pose": K.TASK_POSE, "pointing": K.TASK_POINTING, "height": K.TASK_HEIGHT,
               "linear": K.TASK_LINEAR}
#: Rows of a stack above which :func:`check_stack` calls them dependent: the smallest
#: singular value of the stacked ``A2`` (rows of unit scale) relative to the largest.
DEPENDENT_ROWS = 1e-6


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
            return int(self.record[K.TK_ROWS])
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

    def rows_at(self, t: float, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """``(A2, α)`` at time ``t`` and ``pose``: :meth:`matrices` (the default, for a task
        that follows no path); a task on a path evaluates its reference at ``t``."""
        return self.matrices(pose)

    def compiled_form(self) -> CompiledTask | None:
        """This task as the compiled tick evaluates it, or ``None`` (the default): a Python
        task, whose :meth:`matrices` are stacked every tick."""
        return None


def _block(code: np.ndarray | None) -> list[float]:
    """A path's code preceded by its length in a task record (PATH_NONE: evaluated in
    Python, its reference written per tick)."""
    values = [float(K.PATH_NONE)] if code is None else [float(c) for c in code]
    return [float(len(values)), *values]


def _record(kind: str, rows: int, gain: float, gain_r: float, point: np.ndarray,
            blocks: list[float], axis: np.ndarray | None = None) -> np.ndarray:
    """A task record (``_kernels.TK_*``) with its code ``blocks``; ``b'`` ⊥ ``axis``."""
    rec = np.zeros(K.TK_CODE + len(blocks))
    rec[K.TK_KIND] = _KIND_CODES[kind]
    rec[K.TK_ROWS] = rows
    rec[K.TK_LEN] = rec.size
    rec[K.TK_GAIN] = gain
    rec[K.TK_GAIN_R] = gain_r
    rec[K.TK_POINT:K.TK_POINT + 3] = point
    if axis is not None:
        rec[K.TK_AXIS:K.TK_AXIS + 3] = axis
        # b' ⊥ a': the base axis least aligned with a', made orthogonal to it
        e = np.zeros(3)
        e[int(np.argmin(np.abs(axis)))] = 1.0
        b1 = e - (e @ axis) * axis
        rec[K.TK_B1:K.TK_B1 + 3] = b1 / np.linalg.norm(b1)
    R = rec[K.TK_REF + K.REF_R:K.TK_REF + K.REF_R + 9].reshape(3, 3)
    R[:] = np.eye(3)  # a reference rotation until the first tick writes one
    rec[K.TK_CODE:] = blocks
    rec.setflags(write=False)
    return rec


def _gain(value: float, key: str) -> float:
    g = float(as_vector(value, 1, key)[0])
    if g < 0:
        raise ValueError(f"{key}: expected a non-negative gain (1/s), got {g}")
    return g


def _is_path(value: object) -> bool:
    return isinstance(value, (Trajectory, RotationPath))


def _position_path(value: object, key: str) -> Trajectory:
    if not isinstance(value, Trajectory):
        raise ValueError(f"{key}: expected a Trajectory (a position path), got "
                         f"{type(value).__name__}")
    return value


def _rotation_path(value: object, key: str) -> RotationPath:
    if isinstance(value, PosePath):
        return value.rotation_path
    if not isinstance(value, RotationPath):
        raise ValueError(f"{key}: expected a RotationPath or a PosePath, got "
                         f"{type(value).__name__}")
    return value


class _PathTask(Task):
    """A built-in task on a path: its record (``_kernels.TK_*``), evaluated by the compiled
    kernels; position paths without a compiled code are evaluated in Python (``_python``:
    the path whose ``p_d``, ``ṗ_d`` the record's reference takes, or None)."""

    kind: str
    _record: np.ndarray
    _python: Trajectory | None

    def rows_at(self, t: float, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """``(A2, α)`` at time ``t`` and ``pose``: the kernels of the compiled tick, on a
        copy of this task's record."""
        rec = np.array(self._record)
        self.fill_reference(rec, t)
        work = np.zeros(K.TASK_WORK)
        K.task_reference_into(rec, float(t), work)
        m = int(rec[K.TK_ROWS])
        rec[K.TK_ROW0] = 0
        A2, alpha = np.zeros((m, 6)), np.zeros(m)
        K.task_rows_into(rec, np.ascontiguousarray(pose.position),
                         np.ascontiguousarray(pose.rotation), A2, alpha, work)
        return A2, alpha

    def fill_reference(self, rec: np.ndarray, t: float) -> None:
        """Write the part of ``rec``'s reference that Python evaluates (a position path
        without a compiled code) at ``t``."""
        if self._python is not None:
            p, v = self._python(float(t))
            rec[K.TK_REF + K.REF_P:K.TK_REF + K.REF_P + 3] = p
            rec[K.TK_REF + K.REF_V:K.TK_REF + K.REF_V + 3] = v

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """The rows at ``t = 0`` (see :meth:`rows_at`)."""
        return self.rows_at(0.0, pose)

    def compiled_form(self) -> CompiledTask | None:
        """Its record, when every path has a compiled code (else a Python task)."""
        if self._python is not None:
            return None
        return CompiledTask(self.kind, self._record[K.TK_POINT:K.TK_POINT + 3], self._record)

    @property
    def rows(self) -> int:
        return int(self._record[K.TK_ROWS])

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only (build a new one)")

    def _set(self, **values: object) -> None:
        for name, value in values.items():
            object.__setattr__(self, name, value)


class _RateOrPathTask(_PathTask):
    """A kind with two forms: on a ``path`` (its compiled record) or given one instant's
    rate (``path`` None: the rows of :meth:`_rate_rows`, a Python task)."""

    path: object

    def _rate_rows(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    @staticmethod
    def _point_path(value: object, kind: str, rows: int, gain: float,
                    offset: np.ndarray) -> dict[str, object]:
        """The fields of a point task on a position path: the path, its Python form when it
        has no compiled one, and its compiled record."""
        path = _position_path(value, "path")
        code = path_code(path)
        return {"path": path, "_python": None if code is not None else path,
                "_record": _record(kind, rows, gain, 0.0, offset, _block(code))}

    def _rate_form(self) -> CompiledTask | None:
        """The compiled form of the rate form (none: a Python task)."""
        return None

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return self.rows_at(0.0, pose) if self.path is not None else self._rate_rows(pose)

    def rows_at(self, t: float, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return super().rows_at(t, pose) if self.path is not None else self._rate_rows(pose)

    def compiled_form(self) -> CompiledTask | None:
        return super().compiled_form() if self.path is not None else self._rate_form()


class PositionTask(_RateOrPathTask):
    """The position of a platform point ``e'`` (m = 3): ``v + ω × (R e')``.

    Rows ``A2 = [I3, −[R e']×]``. ``PositionTask(path, offset, gain)`` tracks the path
    ``p_d(t)`` (a :class:`~stewart_dnn.trajectories.Trajectory`) with
    ``α = ṗ_d + K (p_d − (p + R e'))`` (the paper's eq 20 with feedback, design note 6);
    ``PositionTask(velocity, offset)`` asks for one instant's velocity, ``α = velocity``.
    ``offset`` is the point ``e'`` in the platform frame (default the origin, as in the
    paper's Sec. VII-A, giving ``A2 = [I3 0]``).
    """

    kind = "position"
    velocity: np.ndarray | None
    offset: np.ndarray
    path: Trajectory | None
    gain: float

    def __init__(self, velocity: object, offset: object = None, gain: float = 0.0) -> None:
        off = np.zeros(3) if offset is None else as_vector(offset, 3, "offset")
        gain = _gain(gain, "gain")
        if _is_path(velocity):
            self._set(velocity=None, offset=off, gain=gain,
                      **self._point_path(velocity, "position", 3, gain, off))
        else:
            self._set(velocity=as_vector(velocity, 3, "velocity"), offset=off, path=None,
                      gain=gain, _python=None, _record=None)

    def _rate_rows(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        A2 = np.zeros((3, 6))
        A2[:, :3] = np.eye(3)
        if np.any(self.offset):
            # ω × (R e') = −[R e']× ω
            A2[:, 3:] = -skew(pose.rotation @ self.offset)
        return A2, np.array(self.velocity)

    def _rate_form(self) -> CompiledTask | None:
        """Given a velocity: kind ``"position"`` with the point ``e'``, the compiled tick's
        task when it is the controller's own (the tick takes ``α`` from the trajectory, not
        ``velocity``)."""
        return CompiledTask("position", self.offset)

    @property
    def rows(self) -> int:
        return 3


class HeightTask(_RateOrPathTask):
    """The height of a platform point ``e'`` (m = 1): the third row of its position task,
    ``A2 = [0 0 1, (−[R e']×)₃]`` (Sec. IV's example of a one-row task).

    ``HeightTask(path, gain, offset)`` tracks the height ``z_d(t)`` of a position path,
    ``α = ż_d + K (z_d − (p + R e')_z)``; ``HeightTask(rate)`` asks for one vertical speed
    of the platform origin.
    """

    kind = "height"
    rate: float | None
    path: Trajectory | None
    gain: float
    offset: np.ndarray

    def __init__(self, rate: object, gain: float = 0.0, offset: object = None) -> None:
        off = np.zeros(3) if offset is None else as_vector(offset, 3, "offset")
        gain = _gain(gain, "gain")
        if _is_path(rate):
            self._set(rate=None, gain=gain, offset=off,
                      **self._point_path(rate, "height", 1, gain, off))
        else:
            self._set(rate=float(as_vector(rate, 1, "rate")[0]), path=None, gain=gain,
                      offset=off, _python=None, _record=None)

    def _rate_rows(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]), np.array([self.rate])

    @property
    def rows(self) -> int:
        return 1


class OrientationTask(_RateOrPathTask):
    """The platform's rotation (m = 3): ``A2 = [0 I3]`` (its angular velocity ``ω``).

    ``OrientationTask(path, gain)`` tracks the rotation path ``R_d(t)``, ``ω_d(t)`` (a
    :class:`~stewart_dnn.paths.RotationPath`, or a :class:`~stewart_dnn.paths.PosePath`'s
    rotation) with ``α = ω_d + K_R log(R_d Rᵀ)``: the rotation vector of the error
    ``R_d Rᵀ``, in the base frame, decays as ``e^{−K_R t}`` to first order.
    ``OrientationTask(angular_velocity)`` asks for one instant's ``ω``.
    """

    kind = "orientation"
    angular_velocity: np.ndarray | None
    path: RotationPath | None
    gain: float

    def __init__(self, angular_velocity: object, gain: float = 0.0) -> None:
        gain = _gain(gain, "gain")
        if _is_path(angular_velocity):
            path = _rotation_path(angular_velocity, "path")
            self._set(angular_velocity=None, path=path, gain=gain, _python=None,
                      _record=_record("orientation", 3, 0.0, gain, np.zeros(3),
                                      _block(path._rotation_code())))
        else:
            self._set(angular_velocity=as_vector(angular_velocity, 3, "angular_velocity"),
                      path=None, gain=gain, _python=None, _record=None)

    def _rate_rows(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        A2 = np.zeros((3, 6))
        A2[:, 3:] = np.eye(3)
        return A2, np.array(self.angular_velocity)

    @property
    def rows(self) -> int:
        return 3


class PoseTask(_RateOrPathTask):
    """The full pose (m = 6): the position task of the point ``e'`` (rows 0-2) and the
    orientation task (rows 3-5). No redundancy is left, but the limits still apply (and an
    infeasible pose is relaxed, note 8).

    ``PoseTask(path, gain, rotation_gain, offset)`` tracks a
    :class:`~stewart_dnn.paths.PosePath` (``p_d`` of the point ``e'``, ``R_d``):
    ``α = [ṗ_d + K (p_d − (p + R e')), ω_d + K_R log(R_d Rᵀ)]`` (``K_R`` defaults to
    ``K``); ``PoseTask(twist)`` asks for one instant's ``(v, ω)``.
    """

    kind = "pose"
    twist: np.ndarray | None
    path: PosePath | None
    gain: float
    rotation_gain: float
    offset: np.ndarray

    def __init__(self, twist: object, gain: float = 0.0, rotation_gain: float | None = None,
                 offset: object = None) -> None:
        off = np.zeros(3) if offset is None else as_vector(offset, 3, "offset")
        gain = _gain(gain, "gain")
        gain_r = gain if rotation_gain is None else _gain(rotation_gain, "rotation_gain")
        if _is_path(twist):
            if not isinstance(twist, PosePath):
                raise ValueError(f"path: expected a PosePath (a position and a rotation "
                                 f"path), got {type(twist).__name__}")
            code = path_code(twist.position_path)
            self._set(twist=None, path=twist, gain=gain, rotation_gain=gain_r, offset=off,
                      _python=None if code is not None else twist.position_path,
                      _record=_record("pose", 6, gain, gain_r, off, _block(code) + _block(
                          twist.rotation_path._rotation_code())))
        else:
            self._set(twist=as_vector(twist, 6, "twist"), path=None, gain=gain,
                      rotation_gain=gain_r, offset=off, _python=None, _record=None)

    def _rate_rows(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(6), np.array(self.twist)

    @property
    def rows(self) -> int:
        return 6


class PointingTask(_PathTask):
    """A tool point on a path and a tool axis along a direction, the roll about the axis
    free (m = 5: a spindle, a laser, an antenna, a camera).

    Rows 0-2: the position task of the tool point ``e'`` = ``offset`` on ``path``
    (``α = ṗ_d + K (p_d − (p + R e'))``). Rows 3-4: ``[0, b_jᵀ]`` with ``b1 = R b1'``,
    ``b2 = a × b1`` spanning the plane ⊥ the axis ``a = R a'`` (``a'`` = ``axis``, unit, in
    the platform frame): the angular velocity that moves the axis (``ȧ = ω × a``), its
    component along ``a`` (the roll) left to the objective.
    ``α_j = b_jᵀ (u_d × u̇_d + K_a a × u_d)``: the desired direction's angular velocity plus
    a turn towards it at rate ``K_a`` (``axis_gain``, default ``gain``).

    The direction ``u_d(t)``: towards ``target`` (a point (3,) or a position path: a
    moving target), ``u_d = (q − p_d)/|q − p_d|`` from the desired tool point; or
    ``direction``, a :class:`~stewart_dnn.paths.RotationPath` (``u_d = R_d a'``) or a fixed
    unit vector; or, with neither, the rotation of ``path`` when it is a
    :class:`~stewart_dnn.paths.PosePath`.
    """

    kind = "pointing"
    axis: np.ndarray
    path: Trajectory
    target: Trajectory | None
    direction: RotationPath | None
    offset: np.ndarray
    gain: float
    axis_gain: float

    def __init__(self, axis: object, path: Trajectory, target: object = None,
                 direction: object = None, offset: object = None, gain: float = 0.0,
                 axis_gain: float | None = None) -> None:
        a = as_vector(axis, 3, "axis")
        na = float(np.linalg.norm(a))
        if not na > 0:
            raise ValueError("axis: expected a non-zero direction in the platform frame")
        a = a / na
        path = _position_path(path, "path")
        off = np.zeros(3) if offset is None else as_vector(offset, 3, "offset")
        gain = _gain(gain, "gain")
        gain_a = gain if axis_gain is None else _gain(axis_gain, "axis_gain")
        if target is not None and direction is not None:
            raise ValueError("target, direction: give one of them, not both")
        tgt = rot = None
        if target is not None:
            tgt = target if isinstance(target, Trajectory) else Point(target)
            dir_code = path_code(tgt)
            if dir_code is None:
                raise ValueError("target: a path without a compiled code (use a built-in "
                                 "path, FromSamples or PoseSamples)")
        else:
            if direction is None:
                if not isinstance(path, PosePath):
                    raise ValueError("target, direction: give one of them (or a PosePath as "
                                     "the path, whose rotation turns the axis)")
                rot = path.rotation_path
            elif isinstance(direction, RotationPath):
                rot = direction
            else:
                u = as_vector(direction, 3, "direction")
                if not np.linalg.norm(u) > 0:
                    raise ValueError("direction: expected a non-zero direction")
                u = u / np.linalg.norm(u)
                rot = FixedRotation(_turn(a, u))
            dir_code = rot._rotation_code()
        code = path_code(path)
        self._set(axis=a, path=path, target=tgt, direction=rot, offset=off, gain=gain,
                  axis_gain=gain_a, _python=None if code is not None else path,
                  _record=_record("pointing", 5, gain, gain_a, off,
                                  _block(code) + _block(dir_code), axis=a))


def roll_held(task: PointingTask, t: np.ndarray) -> PoseTask:
    """The 6-DOF version of the pointing ``task``: the same tool point path, and the axis
    turned onto the desired direction ``u_d(t)`` by the smallest rotation from the platform's
    home (``R_d = turn(a', u_d)``: the roll about the axis held instead of free), as a
    :class:`PoseTask` (same offset and gains) on :class:`~stewart_dnn.paths.PoseSamples` at
    the times ``t`` (so(3) cubic between them)."""
    from .paths import PoseSamples

    t = np.asarray(t, dtype=np.float64)
    pd = task.path(t)[0]
    if task.target is not None:
        u = task.target(t)[0] - pd
    else:
        assert task.direction is not None
        u = task.direction(t)[0] @ task.axis
    u = u / np.linalg.norm(u, axis=1)[:, None]
    Rd = np.array([_turn(task.axis, ui) for ui in u])
    return PoseTask(PoseSamples(t, pd, Rd), task.gain, task.axis_gain, task.offset)


def _turn(a: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The smallest rotation taking the unit ``a`` to the unit ``u``."""
    w = np.cross(a, u)
    s, c = float(np.linalg.norm(w)), float(a @ u)
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        e = np.zeros(3)
        e[int(np.argmin(np.abs(a)))] = 1.0
        w = np.cross(a, e)
        w /= np.linalg.norm(w)
        return 2.0 * np.outer(w, w) - np.eye(3)  # a half turn about an axis ⊥ a
    return so3_exp(w / s * np.arctan2(s, c))


@dataclass(frozen=True)
class LinearTask(Task):
    """Any constant rows ``A2 π̇ = α`` with ``A2`` of shape (m, 6) (m ≤ 6)."""

    A2: np.ndarray
    alpha: np.ndarray

    def __post_init__(self) -> None:
        A2 = as_matrix(self.A2, 6, "A2", max_rows=6)
        object.__setattr__(self, "A2", A2)
        object.__setattr__(self, "alpha", as_vector(self.alpha, A2.shape[0], "alpha"))

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.A2), np.array(self.alpha)

    def compiled_form(self) -> CompiledTask:
        """Kind ``"linear"``: its rows and ``α`` in the record's code."""
        m = self.A2.shape[0]
        rec = _record("linear", m, 0.0, 0.0, np.zeros(3),
                      [float(m), *self.A2.ravel(), *self.alpha])
        return CompiledTask("linear", np.zeros(3), rec)


def check_tasks(tasks: Task | Sequence[Task], key: str = "tasks") -> list[Task]:
    """``tasks`` as a list, every entry a :class:`Task` (a ``ValueError`` naming the first
    that is not)."""
    return as_list_of(tasks, Task, key)


def stack_tasks(tasks: Task | Sequence[Task], pose: Pose,
                t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Stack the rows of several tasks (:meth:`Task.rows_at` at time ``t``) into one
    ``(A2, α)``; 0 < m ≤ 6 overall."""
    tasks = check_tasks(tasks)
    if not tasks:
        raise ValueError("tasks: at least one task is needed")
    rows, rhs = [], []
    for task in tasks:
        A2, alpha = task.rows_at(t, pose)
        rows.append(A2)
        rhs.append(alpha)
    A2 = np.vstack(rows)
    if A2.shape[0] > 6:
        raise ValueError(f"tasks: {A2.shape[0]} rows in all; at most 6 fit a six-DOF platform")
    return A2, np.concatenate(rhs)


def check_stack(tasks: Sequence[Task], pose: Pose, t: float = 0.0) -> int:
    """The number of rows ``m`` of the stack ``tasks`` at ``pose``, after checking that it
    fits a six-DOF platform: at most 6 rows, and independent ones (the smallest singular
    value of ``A2`` above :data:`DEPENDENT_ROWS` × the largest). A ``ValueError`` says which
    tasks' rows depend on the others."""
    A2, _ = stack_tasks(tasks, pose, t)
    sv = np.linalg.svd(A2, compute_uv=False)
    if not sv[-1] > DEPENDENT_ROWS * sv[0]:
        names, end, first = [], 0, None
        for task in tasks:
            m = task.rows_at(t, pose)[0].shape[0]
            sub = A2[:end + m]
            if first is None and np.linalg.matrix_rank(sub, DEPENDENT_ROWS * sv[0]) < end + m:
                first = type(task).__name__
            names.append(type(task).__name__)
            end += m
        raise ValueError(f"tasks: the rows of {first} depend on those before it in the stack "
                         f"({', '.join(names)}): {A2.shape[0]} rows of rank "
                         f"{int(np.sum(sv > DEPENDENT_ROWS * sv[0]))}; a task cannot ask "
                         "twice for one motion")
    return A2.shape[0]


def compiled_stack(tasks: Sequence[Task]) -> tuple[CompiledTask, ...] | None:
    """The compiled forms of ``tasks`` (a controller's whole stack) when the compiled tick
    evaluates that stack; ``None`` when some task is a Python one (then it is stacked in
    Python every tick). The first may be the controller's own position task on its
    trajectory (a form without a record, the shorthand); every other needs its record."""
    forms = [task.compiled_form() for task in tasks]
    if any(f is None for f in forms):
        return None
    compiled = tuple(f for f in forms if f is not None)
    if any(f.record is None for f in compiled[1:]) or not compiled:
        return None
    if compiled[0].record is None and compiled[0].kind != "position":
        return None
    return compiled


def task_program(records: Sequence[np.ndarray]) -> np.ndarray:
    """The task program (``_kernels.TP_*``) of the task ``records``, their rows stacked in
    order (each record's TK_ROW0 set)."""
    head = [0.0, float(len(records))]
    body, row = [], 0
    for rec in records:
        r = np.array(rec, dtype=np.float64)
        r[K.TK_ROW0] = row
        row += int(r[K.TK_ROWS])
        body.append(r)
    return np.concatenate([head, *body])


def reference_pose(tasks: Sequence[Task], t: float = 0.0,
                   start: Pose | None = None) -> Pose:
    """The pose at which the stack ``tasks`` has no error at time ``t`` (where a run on it
    starts by default): each built-in task on a path in turn sets what it controls — a
    pose task both, an orientation task the rotation, a pointing task the smallest turn
    of its axis (from ``start``'s rotation) onto the desired direction, then every point
    task its point. ``start`` (default: the identity at the origin) gives what none sets."""
    p = np.zeros(3) if start is None else np.array(start.position)
    R = np.eye(3) if start is None else np.array(start.rotation)
    point = None  # the point task that sets the position: (p_d, e')
    for task in tasks:
        if isinstance(task, PoseTask) and task.path is not None:
            pd, _, R, _ = task.path.pose(t)
            point = point or (pd, task.offset)
        elif isinstance(task, OrientationTask) and task.path is not None:
            R = task.path(t)[0]
        elif isinstance(task, PointingTask):
            pd = task.path(t)[0]
            if task.target is not None:
                u = task.target(t)[0] - pd
                u = u / np.linalg.norm(u)
            else:
                assert task.direction is not None
                u = task.direction(t)[0] @ task.axis
            R = _turn(R @ task.axis, u) @ R
            point = point or (pd, task.offset)
        elif isinstance(task, PositionTask) and task.path is not None:
            point = point or (task.path(t)[0], task.offset)
    if point is not None:
        p = point[0] - R @ point[1]
    return Pose(p, R)


def task_errors(tasks: Sequence[Task], t: np.ndarray, P: np.ndarray,
                Rs: np.ndarray) -> dict[str, np.ndarray]:
    """The errors of a run of the stack ``tasks`` at times ``t`` (n,) and poses ``P``
    (n, 3), ``Rs`` (n, 3, 3): ``p_d``, ``v_d`` and ``error`` = ``p_d − (p + R e')`` of its
    first point task (position, pose or pointing), ``orientation_error_deg`` (the angle of
    ``R_d Rᵀ``) of its first orientation or pose task, ``axis_error_deg`` (the angle between
    ``R a'`` and ``u_d``) of its first pointing task; only those the stack has."""
    from scipy.spatial.transform import Rotation

    out: dict[str, np.ndarray] = {}
    Rs = np.asarray(Rs).reshape(-1, 3, 3)
    for task in tasks:
        path = getattr(task, "path", None)
        if path is None:
            continue
        if "error" not in out and isinstance(task, (PositionTask, PoseTask, PointingTask)):
            pd, vd = path(t)
            out["p_d"], out["v_d"] = pd, vd
            out["error"] = pd - (P + Rs @ task.offset)
        if "orientation_error_deg" not in out and isinstance(task, (OrientationTask,
                                                                     PoseTask)):
            rot = path.rotation_path if isinstance(path, PosePath) else path
            Rd = rot(t)[0]
            E = Rotation.from_matrix(Rd @ np.transpose(Rs, (0, 2, 1)))
            out["orientation_error_deg"] = np.degrees(np.linalg.norm(E.as_rotvec(), axis=1))
        if "axis_error_deg" not in out and isinstance(task, PointingTask):
            pd = path(t)[0]
            if task.target is not None:
                u = task.target(t)[0] - pd
            else:
                assert task.direction is not None
                u = task.direction(t)[0] @ task.axis
            u = u / np.linalg.norm(u, axis=1)[:, None]
            a = Rs @ task.axis
            c = np.clip(np.sum(a * u, axis=1), -1.0, 1.0)
            s = np.linalg.norm(np.cross(a, u), axis=1)
            out["axis_error_deg"] = np.degrees(np.arctan2(s, c))
    return out
