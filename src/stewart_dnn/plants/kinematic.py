"""Plants: the truth model that the controller's leg commands drive.

:class:`KinematicPlant` is ideal velocity-controlled legs: a command ``τ`` held for ``dt``
moves the leg lengths by ``τ dt`` exactly, and the pose is whatever forward kinematics says
those lengths give. It never uses a controller's Jacobian, so the tracking error it shows
includes every linearisation error of the controller. For a rotary geometry the actuator
coordinates are the servo angles: ``τ`` (rad/s) turns them, and the pose is the one whose
rods reach from the crank tips (``docs/rotary.md``).
"""

from __future__ import annotations

import numpy as np

from .. import _kernels as K
from ..errors import KinematicsError
from ..geometry import Geometry
from ..kinematics import actuator_coordinates, fk_tolerance
from ..pose import Pose

__all__ = ["KinematicPlant"]

_RUN_OK = K.RUN_OK
_F64 = np.dtype(np.float64)
_INF = float("inf")
_new_pose = object.__new__
_plant_step = K.plant_apply_packed

# The forward-kinematics tolerance (kinematics.fk_tolerance: 1e-12 m for a metre-sized rig)
# also bounds the round-off by which a leg may overshoot its stroke and be put back on it.
# Poses returned by apply are rows of read-only blocks of this many, written once each: a
# Pose then costs two views, not a copy and a flag change. Small, since a pose a caller
# keeps keeps its block (16 × 96 bytes) alive.
_POSE_BLOCK = 16


class KinematicPlant:
    """Six ideal velocity-controlled actuators; state: the actuator coordinates ``r`` (leg
    lengths, or servo angles of a rotary geometry); pose by forward kinematics."""

    def __init__(self, geometry: Geometry, pose0: Pose) -> None:
        if not isinstance(geometry, Geometry):
            raise ValueError(f"geometry: expected a Geometry, got {type(geometry).__name__}")
        if not isinstance(pose0, Pose):
            raise ValueError(f"pose0: expected a Pose, got {type(pose0).__name__}")
        self.geometry = geometry
        r0 = actuator_coordinates(geometry, pose0)
        self._check_stroke(r0, "pose0")
        rng = geometry.actuator_range
        lo, hi = rng if rng is not None else (-np.inf, np.inf)
        # One buffer (layout ``_kernels.PLANT_*``): one compiled call per step unboxes three
        # arguments, and the pose is copied out of it in one piece.
        ws = np.empty(K.PLANT_SIZE)
        self._ws = ws
        self._a = ws[K.PLANT_A:K.PLANT_A + 18].reshape(6, 3)
        self._bp = ws[K.PLANT_BP:K.PLANT_BP + 18].reshape(6, 3)
        self._r = ws[K.PLANT_R:K.PLANT_R + 6]
        self._cap = ws[K.PLANT_CAP:K.PLANT_CAP + 6]
        self._pose = ws[K.PLANT_P:K.PLANT_P + 12]
        self._p = ws[K.PLANT_P:K.PLANT_P + 3]
        self._R = ws[K.PLANT_P + 3:K.PLANT_P + 12].reshape(3, 3)
        self._a[:] = geometry.base_points
        self._bp[:] = geometry.platform_points
        self._r[:] = r0
        self._cap[:] = np.inf
        self._p[:] = pose0.position
        self._R[:] = pose0.rotation
        ws[K.PLANT_LO], ws[K.PLANT_HI] = lo, hi
        ws[K.PLANT_TOL] = fk_tolerance(geometry)
        ws[K.PLANT_ACT:K.PLANT_ACT + K.ACT_SIZE] = geometry.packed_actuation
        self._tau_in = np.empty(6)  # a read-only or strided command is copied here
        self._new_block()

    def _new_block(self) -> None:
        block = np.empty((_POSE_BLOCK, 12))
        ro = block.view()
        ro.flags.writeable = False
        self._block, self._block_p = block, ro[:, :3]
        self._block_R = ro[:, 3:].reshape(_POSE_BLOCK, 3, 3)
        self._j = 0

    def set_leg_cap(self, leg: int, speed: float) -> None:
        """From now on leg ``leg`` moves at most ``speed`` (m/s; 0: locked) whatever it is
        sent: a failed or slowed leg, which the plant honours on its own."""
        if isinstance(leg, bool) or not isinstance(leg, (int, np.integer)) or not 0 <= leg <= 5:
            raise ValueError(f"leg: expected a leg index 0..5, got {leg!r}")
        if not (speed >= 0):
            raise ValueError(f"speed: expected a non-negative speed (m/s), got {speed!r}")
        self._cap[leg] = float(speed)

    def _check_stroke(self, r: np.ndarray, what: str) -> None:
        stroke = self.geometry.actuator_range  # within_stroke is True without one
        if stroke is not None and not self.geometry.within_stroke(r):
            lo, hi = stroke
            i = int(np.argmax(np.maximum(lo - r, r - hi)))
            if self.geometry.is_rotary:
                raise KinematicsError(
                    f"{what}: servo {i} angle {np.degrees(r[i]):.6g}° is outside the angle "
                    f"limits [{np.degrees(lo):.6g}°, {np.degrees(hi):.6g}°]")
            raise KinematicsError(
                f"{what}: leg {i} length {r[i]:.6g} m is outside the stroke [{lo}, {hi}] m"
            )

    @property
    def lengths(self) -> np.ndarray:
        return self._r.copy()

    @property
    def pose(self) -> Pose:
        return Pose(self._p, self._R)

    @property
    def packed(self) -> np.ndarray:
        """The plant's buffer (layout ``_kernels.PLANT_*``), read-only: what a compiled loop
        copies to run this plant (``simulate``, ``simulate_batch``)."""
        ws = self._ws.view()
        ws.flags.writeable = False
        return ws

    def set_lengths(self, lengths: np.ndarray) -> Pose:
        """Move the legs to ``lengths`` (6,) and return the new pose (FK from the last pose)."""
        r = np.asarray(lengths, dtype=np.float64)
        if r.shape != (6,) or not np.all(np.isfinite(r)):
            raise ValueError(f"lengths: expected 6 finite values, got {r!r}")
        self._check_stroke(r, "lengths")
        moved = np.zeros(6)  # 0 + r·1 is r exactly
        status = K.plant_step(self._ws, moved, r, np.full(6, np.inf), 1.0, self._p, self._R)
        if status != K.RUN_OK:
            raise KinematicsError("the legs reached lengths with no pose (forward kinematics "
                                  f"failed from the last pose; lengths {r.tolist()} m)")
        self._r[:] = moved
        return Pose._trusted_packed(self._pose)

    def apply(self, tau: np.ndarray, dt: float) -> Pose:
        """Hold leg rates ``tau`` (6,) for ``dt`` seconds; return the new pose.

        A command that would take a leg outside the stroke is refused (``KinematicsError``),
        and so are lengths that no pose has; the plant is then left as it was.
        """
        if not (type(tau) is np.ndarray and tau.dtype is _F64 and tau.shape == (6,)):
            tau = np.asarray(tau, dtype=np.float64)
            if tau.shape != (6,):
                raise ValueError(f"tau: expected 6 leg rates, got shape {tau.shape}")
        if not (tau.flags.writeable and tau.flags.c_contiguous):
            # another array type to numba (a Supervisor's frozen command, a column): the
            # step runs on a writable contiguous copy, the one signature it is compiled for
            self._tau_in[:] = tau
            tau = self._tau_in
        if not (0.0 < dt < _INF):
            raise ValueError(f"dt: expected a positive number, got {dt}")
        j = self._j
        if j == _POSE_BLOCK:
            self._new_block()
            j = 0
        status = _plant_step(self._ws, tau, float(dt), self._block, j)
        if status == _RUN_OK:
            self._j = j + 1
            pose = _new_pose(Pose)  # a trusted pose on row j, never written again
            d = pose.__dict__
            d["position"] = self._block_p[j]
            d["rotation"] = self._block_R[j]
            return pose
        if not np.all(np.isfinite(tau)):
            raise ValueError(f"tau: expected 6 finite leg rates, got {tau!r}")
        if status == K.RUN_STROKE:
            self._check_stroke(self._r + tau * dt, "lengths")
        r = self._r + tau * dt
        raise KinematicsError("the legs reached lengths with no pose (forward kinematics "
                              f"failed from the last pose; lengths {np.round(r, 6).tolist()} m)")
