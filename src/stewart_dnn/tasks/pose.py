"""The full pose (m = 6): :class:`PoseTask`."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..paths import FixedRotation, Point, PosePath, rotation_code
from ..pose import Pose
from .base import (
    POINT_ERRORS,
    BuiltinTask,
    PointReference,
    Task,
    check_gain,
    check_offset,
    code_block,
    constant_rate,
    is_path,
    point_errors,
    rotation_error_deg,
)


class PoseTask(BuiltinTask):
    """The full pose (m = 6): the position task of the point ``e'`` (rows 0-2) and the
    orientation task (rows 3-5). No redundancy is left, but the limits still apply (and an
    infeasible pose is relaxed, note 8).

    ``PoseTask(path, gain=K, rotation_gain=K_R, offset=e')`` tracks a
    :class:`~stewart_dnn.paths.PosePath` (``p_d`` of the point ``e'``, ``R_d``):
    ``α = [ṗ_d + K (p_d − (p + R e')), ω_d + K_R log(R_d Rᵀ)]`` (``K_R`` defaults to
    ``K``). Given a constant 6-vector instead of a path, ``PoseTask(twist)`` is a constant
    rate: one instant's ``(v, ω)`` (:attr:`rate`).
    """

    kind = "pose"
    path: PosePath | None
    rate: np.ndarray | None
    gain: float
    rotation_gain: float
    offset: np.ndarray

    def __init__(self, path: object, *, gain: float = 0.0, rotation_gain: float | None = None,
                 offset: object = None) -> None:
        off = check_offset(offset)
        gain = check_gain(gain, "gain")
        gain_r = gain if rotation_gain is None else check_gain(rotation_gain, "rotation_gain")
        if is_path(path):
            if not isinstance(path, PosePath):
                raise ValueError(f"path: expected a PosePath (a position and a rotation "
                                 f"path), got {type(path).__name__}")
            self._point_path(path.position_path, (gain, gain_r), off,
                             code_block(rotation_code(path.rotation_path)), path=path,
                             rate=None, gain=gain, rotation_gain=gain_r, offset=off)
        else:
            self._given_rate(rate=constant_rate(path, 6, "twist"), gain=gain,
                             rotation_gain=gain_r, offset=off)

    def _rate_rows(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.eye(6), np.array(self.rate)

    def reference(self, t: float,
                  rotation: np.ndarray) -> tuple[np.ndarray, PointReference | None]:
        if self.path is None:
            return rotation, None
        pd, _, R, _ = self.path.pose(t)
        return R, (pd, self.offset)

    def errors(self, t: np.ndarray, P: np.ndarray, Rs: np.ndarray) -> dict[str, np.ndarray]:
        if self.path is None:
            return {}
        return {**point_errors(self.path, self.offset, t, P, Rs),
                "orientation_error_deg": rotation_error_deg(self.path.rotation_path(t)[0],
                                                            Rs)}

    @property
    def error_names(self) -> tuple[str, ...]:
        return () if self.path is None else (*POINT_ERRORS, "orientation_error_deg")

    @property
    def tool_point(self) -> np.ndarray | None:
        return None if self.path is None else self.offset

    @property
    def tool_axes(self) -> np.ndarray | None:
        return None if self.path is None else np.eye(3)

    def held_at(self, pose: Pose) -> Task | None:
        if self.path is None:
            return None
        return self._rebuilt(path=PosePath(Point(pose.position + pose.rotation @ self.offset),
                                           FixedRotation(pose.rotation)))

    @property
    def gains(self) -> dict[str, float]:
        return {"gain": self.gain, "rotation_gain": self.rotation_gain}

    def _rebuilt(self, **changes: Any) -> PoseTask:
        kw: dict[str, Any] = {"path": self.path if self.path is not None else self.rate,
                              "gain": self.gain, "rotation_gain": self.rotation_gain,
                              "offset": self.offset, **changes}
        return PoseTask(kw.pop("path"), **kw)
