"""The height of a platform point (m = 1): :class:`HeightTask`."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..pose import Pose
from ..trajectories import Trajectory
from .base import BuiltinTask, check_gain, check_offset, constant_rate, is_path


class HeightTask(BuiltinTask):
    """The height of a platform point ``e'`` (m = 1): the third row of its position task,
    ``A2 = [0 0 1, (−[R e']×)₃]`` (Sec. IV's example of a one-row task).

    ``HeightTask(path, gain=K, offset=e')`` tracks the height ``z_d(t)`` of a position
    path, ``α = ż_d + K (z_d − (p + R e')_z)``. Given a constant number instead of a path,
    ``HeightTask(ż)`` is a constant rate: one vertical speed of the platform origin
    (:attr:`rate`).
    """

    kind = "height"
    path: Trajectory | None
    rate: float | None
    gain: float
    offset: np.ndarray

    def __init__(self, path: object, *, gain: float = 0.0, offset: object = None) -> None:
        off = check_offset(offset)
        gain = check_gain(gain, "gain")
        if is_path(path):
            self._point_path(path, (gain, 0.0), off, path=path, rate=None, gain=gain,
                             offset=off)
        else:
            self._given_rate(rate=float(constant_rate(path, 1, "vertical speed")[0]),
                             gain=gain, offset=off)

    def _rate_rows(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]), np.array([self.rate])

    def _rebuilt(self, **changes: Any) -> HeightTask:
        kw: dict[str, Any] = {"path": self.path if self.path is not None else self.rate,
                              "gain": self.gain, "offset": self.offset, **changes}
        return HeightTask(kw.pop("path"), **kw)
