"""A tool point on a path and a tool axis along a direction, the roll free (m = 5):
:class:`PointingTask`, and its 6-DOF version with the roll held (:func:`roll_held`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import as_vector
from ..paths import (
    FixedRotation,
    Point,
    PosePath,
    PoseSamples,
    RotationPath,
    path_code,
    rotation_code,
)
from ..pose import Pose, so3_exp
from ..trajectories import Trajectory
from .base import (
    POINT_ERRORS,
    BuiltinTask,
    PointReference,
    Task,
    check_gain,
    check_offset,
    code_block,
    point_errors,
    position_path,
)
from .pose import PoseTask


class PointingTask(BuiltinTask):
    """A tool point on a path and a tool axis along a direction, the roll about the axis
    free (m = 5: a spindle, a laser, an antenna, a camera).

    Rows 0-2: the position task of the tool point ``e'`` = ``offset`` on ``path``
    (``α = ṗ_d + K (p_d − (p + R e'))``). Rows 3-4: ``[0, b_jᵀ]`` with ``b1 = R b1'``,
    ``b2 = a × b1`` spanning the plane ⊥ the axis ``a = R a'`` (``a'`` = ``axis``, unit, in
    the platform frame): the angular velocity that moves the axis (``ȧ = ω × a``), its
    component along ``a`` (the roll) left to the objective.
    ``α_j = b_jᵀ (u_d × u̇_d + K_a a × u_d)``: the desired direction's angular velocity plus
    a turn towards it at rate ``K_a`` (``axis_gain``, default ``gain``).

    The direction ``u_d(t)`` (:meth:`desired_direction`): towards ``target`` (a point (3,)
    or a position path: a moving target), ``u_d = (q − p_d)/|q − p_d|`` from the desired
    tool point; or ``direction``, a :class:`~stewart_dnn.paths.RotationPath`
    (``u_d = R_d a'``) or a fixed unit vector; or, with neither, the rotation of ``path``
    when it is a :class:`~stewart_dnn.paths.PosePath`.
    """

    kind = "pointing"
    axis: np.ndarray
    path: Trajectory
    target: Trajectory | None
    direction: RotationPath | None
    gain: float
    axis_gain: float
    offset: np.ndarray
    _given_axis: np.ndarray

    def __init__(self, axis: object, path: Trajectory, *, target: object = None,
                 direction: object = None, gain: float = 0.0, axis_gain: float | None = None,
                 offset: object = None) -> None:
        given = as_vector(axis, 3, "axis")
        na = float(np.linalg.norm(given))
        if not na > 0:
            raise ValueError("axis: expected a non-zero direction in the platform frame")
        a = given / na
        path = position_path(path, "path")
        off = check_offset(offset)
        gain = check_gain(gain, "gain")
        gain_a = gain if axis_gain is None else check_gain(axis_gain, "axis_gain")
        if target is not None and direction is not None:
            raise ValueError("target, direction: give one of them, not both")
        tgt: Trajectory | None = None
        rot: RotationPath | None = None
        if target is not None:
            tgt = _target(target)
            dir_code = path_code(tgt)
        else:
            rot = _direction(direction, path, a)
            dir_code = rotation_code(rot)
        self._point_path(path, (gain, gain_a), off, code_block(dir_code), tool_axis=a,
                         axis=a, _given_axis=given, path=path, target=tgt, direction=rot, gain=gain,
                         axis_gain=gain_a, offset=off)

    def desired_direction(self, t: float | np.ndarray,
                          p_d: np.ndarray | None = None) -> np.ndarray:
        """The unit direction ``u_d`` at ``t`` (3,) or at times ``t`` (n, 3): towards the
        target from the desired tool point ``p_d`` (default: ``path``'s at ``t``), or
        ``R_d a'``."""
        if self.target is None:
            assert self.direction is not None
            return self.direction(t)[0] @ self.axis  # a rotation of the unit a': unit
        u = self.target(t)[0] - (self.path(t)[0] if p_d is None else p_d)
        if u.ndim == 1:
            return u / np.linalg.norm(u)
        return u / np.linalg.norm(u, axis=1)[:, None]

    def reference(self, t: float,
                  rotation: np.ndarray) -> tuple[np.ndarray, PointReference | None]:
        """The smallest turn of the axis (from ``rotation``) onto ``u_d``, and the tool
        point's reference."""
        pd = self.path(t)[0]
        u = self.desired_direction(t, pd)
        return _turn(rotation @ self.axis, u) @ rotation, (pd, self.offset)

    def errors(self, t: np.ndarray, P: np.ndarray, Rs: np.ndarray) -> dict[str, np.ndarray]:
        """The tool point's errors, and ``axis_error_deg``: the angle between ``R a'`` and
        ``u_d``."""
        out = point_errors(self.path, self.offset, t, P, Rs)
        u = self.desired_direction(t, out["p_d"])
        a = Rs @ self.axis
        c = np.clip(np.sum(a * u, axis=1), -1.0, 1.0)
        s = np.linalg.norm(np.cross(a, u), axis=1)
        out["axis_error_deg"] = np.degrees(np.arctan2(s, c))
        return out

    @property
    def error_names(self) -> tuple[str, ...]:
        return (*POINT_ERRORS, "axis_error_deg")

    @property
    def tool_point(self) -> np.ndarray | None:
        return self.offset

    @property
    def tool_axes(self) -> np.ndarray | None:
        return self.axis[None]

    def held_at(self, pose: Pose) -> Task | None:
        """The tool point held at ``p + R e'``, the direction at ``R a'``."""
        return self._rebuilt(path=Point(pose.position + pose.rotation @ self.offset),
                             target=None, direction=FixedRotation(pose.rotation))

    @property
    def gains(self) -> dict[str, float]:
        return {"gain": self.gain, "axis_gain": self.axis_gain}

    def _rebuilt(self, **changes: Any) -> PointingTask:
        kw: dict[str, Any] = {"path": self.path, "target": self.target,
                              "direction": None if self.target is not None else self.direction,
                              "gain": self.gain, "axis_gain": self.axis_gain,
                              "offset": self.offset, **changes}
        # the axis as given: normalised again, a unit axis could move by a rounding
        return PointingTask(self._given_axis, kw.pop("path"), **kw)


def _target(target: object) -> Trajectory:
    """The target (a point or a position path), on a compiled path."""
    tgt = target if isinstance(target, Trajectory) else Point(target)
    if path_code(tgt) is None:
        raise ValueError("target: a path without a compiled code (use a built-in path, "
                         "FromSamples or PoseSamples)")
    return tgt


def _direction(direction: object, path: object, axis: np.ndarray) -> RotationPath:
    """The rotation path that turns the axis (``u_d = R_d a'``)."""
    if direction is None:
        if not isinstance(path, PosePath):
            raise ValueError("target, direction: give one of them (or a PosePath as the "
                             "path, whose rotation turns the axis)")
        return path.rotation_path
    if isinstance(direction, RotationPath):
        return direction
    u = as_vector(direction, 3, "direction")
    if not np.linalg.norm(u) > 0:
        raise ValueError("direction: expected a non-zero direction")
    return FixedRotation(_turn(axis, u / np.linalg.norm(u)))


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


def roll_held(task: PointingTask, t: np.ndarray) -> PoseTask:
    """The 6-DOF version of the pointing ``task``: the same tool point path, and the axis
    turned onto the desired direction ``u_d(t)`` by the smallest rotation from the platform's
    home (``R_d = turn(a', u_d)``: the roll about the axis held instead of free), as a
    :class:`PoseTask` (same offset and gains) on :class:`~stewart_dnn.paths.PoseSamples` at
    the times ``t`` (so(3) cubic between them)."""
    t = np.asarray(t, dtype=np.float64)
    pd = task.path(t)[0]
    Rd = np.array([_turn(task.axis, ui) for ui in task.desired_direction(t, pd)])
    return PoseTask(PoseSamples(t, pd, Rd), gain=task.gain, rotation_gain=task.axis_gain,
                    offset=task.offset)
