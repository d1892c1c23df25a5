"""The platform's rotation (m = 3): :class:`OrientationTask`."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..paths import FixedRotation, RotationPath, rotation_code
from ..pose import Pose
from .base import (
    BuiltinTask,
    PointReference,
    Task,
    check_gain,
    code_block,
    constant_rate,
    is_path,
    rotation_error_deg,
    rotation_path,
    task_record,
)


class OrientationTask(BuiltinTask):
    """The platform's rotation (m = 3): ``A2 = [0 I3]`` (its angular velocity ``ω``).

    ``OrientationTask(path, gain=K_R)`` tracks the rotation path ``R_d(t)``, ``ω_d(t)`` (a
    :class:`~stewart_dnn.paths.RotationPath`, or a :class:`~stewart_dnn.paths.PosePath`'s
    rotation) with ``α = ω_d + K_R log(R_d Rᵀ)``: the rotation vector of the error
    ``R_d Rᵀ``, in the base frame, decays as ``e^{−K_R t}`` to first order. Given a constant
    3-vector instead of a path, ``OrientationTask(ω)`` is a constant rate: one instant's
    angular velocity (:attr:`rate`).
    """

    kind = "orientation"
    path: RotationPath | None
    rate: np.ndarray | None
    gain: float

    def __init__(self, path: object, *, gain: float = 0.0) -> None:
        gain = check_gain(gain, "gain")
        if is_path(path):
            rot = rotation_path(path, "path")
            self._on_path(task_record("orientation", 3, (0.0, gain), np.zeros(3),
                                      code_block(rotation_code(rot))),
                          path=rot, rate=None, gain=gain)
        else:
            self._given_rate(rate=constant_rate(path, 3, "angular velocity"), gain=gain)

    def _rate_rows(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        A2 = np.zeros((3, 6))
        A2[:, 3:] = np.eye(3)
        return A2, np.array(self.rate)

    def reference(self, t: float,
                  rotation: np.ndarray) -> tuple[np.ndarray, PointReference | None]:
        return (rotation if self.path is None else self.path(t)[0]), None

    def errors(self, t: np.ndarray, P: np.ndarray, Rs: np.ndarray) -> dict[str, np.ndarray]:
        if self.path is None:
            return {}
        return {"orientation_error_deg": rotation_error_deg(self.path(t)[0], Rs)}

    @property
    def error_names(self) -> tuple[str, ...]:
        return () if self.path is None else ("orientation_error_deg",)

    @property
    def tool_axes(self) -> np.ndarray | None:
        return None if self.path is None else np.eye(3)

    def held_at(self, pose: Pose) -> Task | None:
        if self.path is None:
            return None
        return self._rebuilt(path=FixedRotation(pose.rotation))

    def _rebuilt(self, **changes: Any) -> OrientationTask:
        kw: dict[str, Any] = {"path": self.path if self.path is not None else self.rate,
                              "gain": self.gain, **changes}
        return OrientationTask(kw.pop("path"), **kw)
