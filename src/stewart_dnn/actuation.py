"""Actuations: how a leg is driven — a prismatic leg (its length commanded) or a rotary
servo turning a crank that pushes a rod (6-RSS). ``docs/rotary.md`` derives the rotary one.

A :class:`~stewart_dnn.geometry.Geometry` has one. Its *actuator coordinates* ``q`` are what
the controller's ``τ = q̇`` moves and what the limits bound: the leg lengths ``r`` (m) of a
prismatic leg, the servo angles ``θ`` (rad) of a rotary one. The compiled kernels
(``_kernels.actuation``) give ``q(pose)``, the actuator Jacobian ``q̇ = J_a π̇`` (``A1`` of
eq 19 for prismatic legs) and the residual forward kinematics drives to zero, from the
float row :meth:`Prismatic.packed` / :meth:`Rotary.packed`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _kernels as K
from ._validate import as_array, as_matrix

__all__ = ["Actuation", "Prismatic", "Rotary", "ROTARY_KEYS", "PAPER_LEG_SPEED",
           "HOBBY_SERVO_SPEED"]

#: The paper's leg-speed bound η (m/s, Sec. VII-B), for its metre-sized platform.
PAPER_LEG_SPEED = 0.25
#: A hobby servo's datasheet speed "0.1 s / 60°" (rad/s, 10.47): a rotary rig's bound when
#: none is given (:attr:`~stewart_dnn.geometry.Geometry.default_speed`).
HOBBY_SERVO_SPEED = math.radians(60.0) / 0.1

# A shaft axis shorter than this (before normalising) is no direction; a zero-angle crank
# direction is perpendicular to its axis when their cosine is below this.
_TINY = 1e-9
ROTARY_KEYS = ("kind", "shaft_axes", "crank_zero", "crank_length", "rod_length",
               "angle_limits_deg", "branch")


def _per_leg(value: object, key: str) -> np.ndarray:
    arr = as_array(value, key)
    arr = np.full(6, float(arr)) if arr.ndim == 0 else arr
    if arr.shape != (6,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{key}: expected a number or 6 finite numbers, got {value!r}")
    return arr


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Prismatic:
    """Linear actuators: the actuator coordinate of leg ``i`` is its length ``r_i`` (m)."""

    kind = "prismatic"

    def packed(self) -> np.ndarray:
        """The kernels' row (ACT_*): kind prismatic, nothing else read."""
        act = np.zeros(K.ACT_SIZE)
        act[K.ACT_KIND] = K.ACT_PRISMATIC
        return act

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "prismatic"}


@dataclass(frozen=True, eq=False, init=False)
class Rotary:
    """Six rotary servos with cranks and rods (6-RSS).

    Leg ``i``: a servo shaft through ``shaft_points[i]`` (``s_i``, base frame) along the unit
    axis ``a_i`` (``shaft_axes[i]``, normalised here); a crank (horn) of length ``h_i`` =
    ``crank_length`` whose tip is ``c_i(θ) = s_i + h_i w_i(θ)`` with

        ``w_i(θ) = cos θ u_i + sin θ (a_i × u_i)``,

    ``u_i`` (``crank_zero[i]``) the crank's direction at ``θ = 0``, perpendicular to ``a_i``
    (default: ``ẑ × a_i`` normalised — horizontal, and for a horizontal shaft ``θ > 0``
    lifts the crank tip: ``a_i × u_i = ẑ``); a rod of length ``d_i`` = ``rod_length`` on
    ball joints from ``c_i`` to the platform point ``P_i = p + R b'_i``. θ follows the right
    hand about ``a_i`` (a mirrored servo of a pair turns the other way: its driver's sign).

    ``angle_limits``: ``(θ_min, θ_max)`` (rad, within ``[−π, π]``), every servo's range.
    ``branch``: ``σ_i = ±1`` (one or six), which of the two crank angles that reach a
    platform point the inverse kinematics returns: the one with ``sign(n_iᵀ w_i'(θ_i)) =
    σ_i``, ``n_i = P_i − c_i`` the rod, ``w_i' = dw_i/dθ`` — with ``σ = +1``, turning the
    servo the positive way moves the crank tip towards the platform point's side of the
    rod (``docs/rotary.md``). ``crank_length`` and ``rod_length``: a number or six.
    """

    # stored validated (read-only arrays, per leg): hence the explicit __init__
    shaft_points: np.ndarray
    shaft_axes: np.ndarray
    crank_length: np.ndarray
    rod_length: np.ndarray
    angle_limits: tuple[float, float]
    branch: np.ndarray
    crank_zero: np.ndarray

    kind = "rotary"

    def __init__(self, shaft_points: ArrayLike, shaft_axes: ArrayLike,
                 crank_length: ArrayLike, rod_length: ArrayLike,
                 angle_limits: tuple[float, float], branch: ArrayLike = 1.0,
                 crank_zero: ArrayLike | None = None) -> None:
        s = as_matrix(shaft_points, 3, "shaft_points", rows=6)
        a = as_matrix(shaft_axes, 3, "shaft_axes", rows=6)
        na = np.linalg.norm(a, axis=1)
        for i in range(6):
            if not na[i] > _TINY:
                raise ValueError(f"shaft_axes: leg {i}'s axis {a[i].tolist()} has no "
                                 "direction (zero length)")
        a = a / na[:, None]
        if crank_zero is None:
            u = np.cross(np.array([0.0, 0.0, 1.0]), a)
            nu = np.linalg.norm(u, axis=1)
            for i in range(6):
                if not nu[i] > 1e-6:
                    raise ValueError(f"shaft_axes: leg {i}'s axis is vertical: the default "
                                     "zero-angle crank direction ẑ × a_i is undefined (give "
                                     "crank_zero)")
        else:
            u = as_matrix(crank_zero, 3, "crank_zero", rows=6)
            nu = np.linalg.norm(u, axis=1)
            for i in range(6):
                if not nu[i] > _TINY:
                    raise ValueError(f"crank_zero: leg {i}'s direction has zero length")
        u = u / nu[:, None]
        for i in range(6):
            if abs(float(u[i] @ a[i])) > _TINY:
                raise ValueError(f"crank_zero: leg {i}'s zero-angle crank direction is not "
                                 f"perpendicular to its shaft axis (cosine {u[i] @ a[i]:.3g})")
        h = _per_leg(crank_length, "crank_length")
        d = _per_leg(rod_length, "rod_length")
        if np.any(h <= 0):
            raise ValueError(f"crank_length: expected positive lengths, got {h.tolist()}")
        if np.any(d <= 0):
            raise ValueError(f"rod_length: expected positive lengths, got {d.tolist()}")
        try:
            lo, hi = (float(v) for v in angle_limits)
        except (TypeError, ValueError):
            raise ValueError(f"angle_limits: expected (θ_min, θ_max) in rad, got "
                             f"{angle_limits!r}") from None
        if not (-math.pi <= lo < hi <= math.pi):
            raise ValueError(f"angle_limits: need −π ≤ θ_min < θ_max ≤ π (rad), got "
                             f"({lo}, {hi})")
        br = _per_leg(branch, "branch")
        if not np.all(np.abs(br) == 1.0):
            raise ValueError(f"branch: expected +1 or −1 (one or six), got {br.tolist()}")
        for name, val in (("shaft_points", s), ("shaft_axes", a), ("crank_zero", u),
                          ("crank_length", h), ("rod_length", d), ("branch", br)):
            object.__setattr__(self, name, _readonly(val))
        object.__setattr__(self, "angle_limits", (lo, hi))

    @property
    def crank_perp(self) -> np.ndarray:
        """``v_i = a_i × u_i``: the crank's direction at ``θ = π/2`` (6, 3)."""
        return np.cross(self.shaft_axes, self.crank_zero)

    def packed(self) -> np.ndarray:
        """The kernels' row (ACT_*)."""
        act = np.zeros(K.ACT_SIZE)
        act[K.ACT_KIND] = K.ACT_ROTARY
        act[K.ACT_S:K.ACT_S + 18] = self.shaft_points.ravel()
        act[K.ACT_U:K.ACT_U + 18] = self.crank_zero.ravel()
        act[K.ACT_V:K.ACT_V + 18] = self.crank_perp.ravel()
        act[K.ACT_H:K.ACT_H + 6] = self.crank_length
        act[K.ACT_D:K.ACT_D + 6] = self.rod_length
        act[K.ACT_BRANCH:K.ACT_BRANCH + 6] = self.branch
        return act

    def crank_tips(self, theta: ArrayLike) -> np.ndarray:
        """``c_i(θ_i)`` (6, 3) for servo angles θ (6,)."""
        th = np.asarray(theta, dtype=np.float64)
        w = np.cos(th)[:, None] * self.crank_zero + np.sin(th)[:, None] * self.crank_perp
        return self.shaft_points + self.crank_length[:, None] * w

    def with_branch(self, branch: ArrayLike) -> Rotary:
        """The same servos with another inverse-kinematics branch."""
        return Rotary(self.shaft_points, self.shaft_axes, self.crank_length, self.rod_length,
                      self.angle_limits, branch, self.crank_zero)

    def to_dict(self) -> dict[str, Any]:
        """The file form (angles in degrees, as every file gives them); the shaft points are
        the geometry's ``base_points``."""
        return {"kind": "rotary", "shaft_axes": self.shaft_axes.tolist(),
                "crank_zero": self.crank_zero.tolist(),
                "crank_length": self.crank_length.tolist(),
                "rod_length": self.rod_length.tolist(),
                "angle_limits_deg": [math.degrees(v) for v in self.angle_limits],
                "branch": self.branch.tolist()}

    @classmethod
    def from_dict(cls, data: Any, shaft_points: ArrayLike, source: str) -> Rotary:
        """From a file's ``[actuation]`` table (:meth:`to_dict`); unknown or missing keys
        are errors naming ``actuation.<key>``."""
        where = f"{source}: actuation"
        unknown = sorted(set(data) - set(ROTARY_KEYS))
        if unknown:
            raise ValueError(f"{where}.{unknown[0]}: unknown key (allowed: "
                             f"{', '.join(ROTARY_KEYS)})")
        for key in ("shaft_axes", "crank_length", "rod_length", "angle_limits_deg"):
            if key not in data:
                raise ValueError(f"{where}.{key}: missing (a rotary actuation needs "
                                 "shaft_axes, crank_length, rod_length, angle_limits_deg)")
        lim = data["angle_limits_deg"]
        if not (isinstance(lim, (list, tuple)) and len(lim) == 2
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in lim)):
            raise ValueError(f"{where}.angle_limits_deg: expected [min, max] (two numbers, "
                             f"degrees), got {lim!r}")
        try:
            return cls(shaft_points, data["shaft_axes"], data["crank_length"],
                       data["rod_length"], (math.radians(lim[0]), math.radians(lim[1])),
                       data.get("branch", 1.0), data.get("crank_zero"))
        except ValueError as exc:
            raise ValueError(f"{where}.{exc}") from None


Actuation = Prismatic | Rotary
