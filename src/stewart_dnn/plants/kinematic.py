"""Plants: the truth model that the controller's leg commands drive.

:class:`KinematicPlant` is ideal velocity-controlled legs: a command ``τ`` held for ``dt``
moves the leg lengths by ``τ dt`` exactly, and the pose is whatever forward kinematics says
those lengths give. It never uses a controller's Jacobian, so the tracking error it shows
includes every linearisation error of the controller.
"""

from __future__ import annotations

import numpy as np

from ..geometry import Geometry
from ..kinematics import KinematicsError, forward_kinematics_kernel, leg_lengths
from ..pose import Pose

__all__ = ["KinematicPlant"]

# Forward-kinematics tolerance on leg lengths (m): round-off level for ~1 m legs.
_FK_TOL = 1e-12


class KinematicPlant:
    """Six ideal prismatic legs; state: the leg lengths ``r``; pose by forward kinematics."""

    def __init__(self, geometry: Geometry, pose0: Pose) -> None:
        if not isinstance(geometry, Geometry):
            raise ValueError(f"geometry: expected a Geometry, got {type(geometry).__name__}")
        if not isinstance(pose0, Pose):
            raise ValueError(f"pose0: expected a Pose, got {type(pose0).__name__}")
        self.geometry = geometry
        r0 = leg_lengths(geometry, pose0)
        self._check_stroke(r0, "pose0")
        self._r = r0
        self._p = np.array(pose0.position)
        self._R = np.array(pose0.rotation)

    def _check_stroke(self, r: np.ndarray, what: str) -> None:
        if not self.geometry.within_stroke(r):
            lo, hi = self.geometry.stroke
            i = int(np.argmax(np.maximum(lo - r, r - hi)))
            raise KinematicsError(
                f"{what}: leg {i} length {r[i]:.6g} m is outside the stroke [{lo}, {hi}] m"
            )

    @property
    def lengths(self) -> np.ndarray:
        return self._r.copy()

    @property
    def pose(self) -> Pose:
        return Pose(self._p, self._R)

    def set_lengths(self, lengths: np.ndarray) -> Pose:
        """Move the legs to ``lengths`` (6,) and return the new pose (FK from the last pose)."""
        r = np.asarray(lengths, dtype=np.float64)
        if r.shape != (6,) or not np.all(np.isfinite(r)):
            raise ValueError(f"lengths: expected 6 finite values, got {r!r}")
        self._check_stroke(r, "lengths")
        a, bp = self.geometry.base_points, self.geometry.platform_points
        p, R, res, _, status = forward_kinematics_kernel(a, bp, r, self._p, self._R, _FK_TOL, 50)
        if status != 0:
            raise KinematicsError(f"the legs reached lengths with no pose (residual {res:.3g} m)")
        self._r, self._p, self._R = r, p, R
        return Pose(p, R)

    def apply(self, tau: np.ndarray, dt: float) -> Pose:
        """Hold leg rates ``tau`` (6,) for ``dt`` seconds; return the new pose.

        A command that would take a leg outside the stroke is refused (``KinematicsError``).
        """
        tau = np.asarray(tau, dtype=np.float64)
        if tau.shape != (6,) or not np.all(np.isfinite(tau)):
            raise ValueError(f"tau: expected 6 finite leg rates, got {tau!r}")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt: expected a positive number, got {dt}")
        return self.set_lengths(self._r + tau * dt)
