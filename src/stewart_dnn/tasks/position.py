"""The position of a platform point (m = 3): :class:`PositionTask`."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..paths import Point
from ..pose import Pose, skew
from ..trajectories import Trajectory
from .base import (
    POINT_ERRORS,
    BuiltinTask,
    CompiledTask,
    PointReference,
    Task,
    check_gain,
    check_offset,
    constant_rate,
    is_path,
    point_errors,
)


class PositionTask(BuiltinTask):
    """The position of a platform point ``e'`` (m = 3): ``v + ω × (R e')``.

    Rows ``A2 = [I3, −[R e']×]``. ``PositionTask(path, gain=K, offset=e')`` tracks the path
    ``p_d(t)`` (a :class:`~stewart_dnn.trajectories.Trajectory`) with
    ``α = ṗ_d + K (p_d − (p + R e'))`` (the paper's eq 20 with feedback, design note 6).
    Given a constant 3-vector instead of a path, ``PositionTask([vx, vy, vz])`` is a
    constant rate: one instant's velocity task, ``α`` = that velocity (:attr:`rate`).
    ``offset`` is the point ``e'`` in the platform frame (default the origin, as in the
    paper's Sec. VII-A, giving ``A2 = [I3 0]``).
    """

    kind = "position"
    path: Trajectory | None
    rate: np.ndarray | None
    gain: float
    offset: np.ndarray

    def __init__(self, path: object, *, gain: float = 0.0, offset: object = None) -> None:
        off = check_offset(offset)
        gain = check_gain(gain, "gain")
        if is_path(path):
            self._point_path(path, (gain, 0.0), off, path=path, rate=None, gain=gain,
                             offset=off)
        else:
            self._given_rate(rate=constant_rate(path, 3, "velocity"), gain=gain, offset=off)

    def _rate_rows(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        A2 = np.zeros((3, 6))
        A2[:, :3] = np.eye(3)
        if np.any(self.offset):
            # ω × (R e') = −[R e']× ω
            A2[:, 3:] = -skew(pose.rotation @ self.offset)
        return A2, np.array(self.rate)

    def _rate_form(self) -> CompiledTask | None:
        """Given a velocity: kind ``"position"`` with the point ``e'``, the compiled tick's
        task when it is the controller's own (the tick takes ``α`` from the trajectory, not
        the velocity)."""
        return CompiledTask("position", self.offset)

    def reference(self, t: float,
                  rotation: np.ndarray) -> tuple[np.ndarray, PointReference | None]:
        if self.path is None:
            return rotation, None
        return rotation, (self.path(t)[0], self.offset)

    def errors(self, t: np.ndarray, P: np.ndarray, Rs: np.ndarray) -> dict[str, np.ndarray]:
        return {} if self.path is None else point_errors(self.path, self.offset, t, P, Rs)

    @property
    def error_names(self) -> tuple[str, ...]:
        return () if self.path is None else POINT_ERRORS

    @property
    def tool_point(self) -> np.ndarray | None:
        return None if self.path is None else self.offset

    def held_at(self, pose: Pose) -> Task | None:
        if self.path is None:
            return None
        return self._rebuilt(path=Point(pose.position + pose.rotation @ self.offset))

    def _rebuilt(self, **changes: Any) -> PositionTask:
        kw: dict[str, Any] = {"path": self.path if self.path is not None else self.rate,
                              "gain": self.gain, "offset": self.offset, **changes}
        return PositionTask(kw.pop("path"), **kw)
