"""The "scale and clip" baseline: what hobby motion tools (SimTools, FlyPT Mover) do.

Those tools map telemetry to platform axes by gains, and meet the actuators' limits by
cutting the signal: each actuator's target is clipped to its range and the actuator runs at
its own top speed until it gets there. Two parts, each usable alone:

- :func:`scale_and_clip` — the axes: translation ``x_i = clip(k_i (f_i − g δ_i3), ±X_i)``
  (no high-pass: a sustained specific force holds the platform at its limit), tilt
  ``θ = −asin(clip(k_t f_x/g))``, ``φ = asin(clip(k_t f_y/(g cos θ)))`` (no low-pass, no rate
  limit), rotation ``β_i = clip(k_ω τ_ω ω_i, ±A)`` (a rate shown as an angle, as the tools'
  "rate" axes do), each at the log's own samples;
- :func:`play_clipped` — a pose path played on a rig through the inverse kinematics, the
  actuator targets clipped to the range and each actuator's rate saturated at the bound
  (``τ = clip((q* − q)/dt, ±τ_max)``, a position servo at full speed), on the kinematic
  plant. An unreachable pose keeps the last reachable target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validate import as_number
from ..errors import KinematicsError
from ..geometry import Geometry
from ..kinematics import actuator_coordinates
from ..paths import PoseSamples
from ..plants import KinematicPlant
from ..pose import Pose
from .motion import GRAVITY, VehicleMotion
from .washout import rotation_matrices

__all__ = ["ScaleAndClip", "scale_and_clip", "play_clipped", "Played"]


@dataclass(frozen=True)
class ScaleAndClip:
    """The axis gains and limits of :func:`scale_and_clip`: ``translation_gain`` (3,)
    (m per m/s²), ``translation_limit`` (3,) (m), ``tilt_gain``, ``rotation_gain``, the
    ``rate_time`` ``τ_ω`` (s) that turns a rate into an angle, ``angle_limit_deg``."""

    translation_gain: tuple[float, float, float] = (0.02, 0.02, 0.02)
    translation_limit: tuple[float, float, float] = (0.1, 0.1, 0.05)
    tilt_gain: float = 0.5
    rotation_gain: float = 0.5
    rate_time: float = 0.5
    angle_limit_deg: float = 8.0

    def __post_init__(self) -> None:
        for key in ("tilt_gain", "rotation_gain", "rate_time", "angle_limit_deg"):
            object.__setattr__(self, key, as_number(getattr(self, key), key, "nonneg"))
        for key in ("translation_gain", "translation_limit"):
            vals = tuple(as_number(v, f"{key}[{i}]", "nonneg")
                         for i, v in enumerate(getattr(self, key)))
            if len(vals) != 3:
                raise ValueError(f"{key}: expected 3 numbers, got {len(vals)}")
            object.__setattr__(self, key, vals)
        if self.angle_limit_deg >= 90:
            raise ValueError(f"angle_limit_deg: expected an angle below 90°, got "
                             f"{self.angle_limit_deg}")


def scale_and_clip(motion: VehicleMotion, axes: ScaleAndClip, neutral: object
                   ) -> PoseSamples:
    """The head's pose path of the scaled and clipped axes (module docstring) at the log's
    samples, about the neutral head point ``neutral`` (3,)."""
    f, w = motion.f, motion.omega
    x = np.clip(np.asarray(axes.translation_gain) * (f - np.array([0.0, 0.0, GRAVITY])),
                -np.asarray(axes.translation_limit), np.asarray(axes.translation_limit))
    s = math.sin(math.radians(axes.angle_limit_deg))
    lim = math.radians(axes.angle_limit_deg)
    theta = -np.arcsin(np.clip(axes.tilt_gain * f[:, 0] / GRAVITY, -s, s))
    phi = np.arcsin(np.clip(axes.tilt_gain * f[:, 1] / (GRAVITY * np.cos(theta)), -s, s))
    beta = axes.rotation_gain * axes.rate_time * w
    angles = np.clip(beta + np.column_stack([phi, theta, np.zeros_like(phi)]), -lim, lim)
    return PoseSamples(motion.t, np.asarray(neutral, dtype=np.float64) + x,
                       rotation_matrices(angles))


@dataclass(frozen=True)
class Played:
    """A path played on the rig at the ticks ``t`` (n,): the platform's ``positions``
    (n, 3), ``rotations`` (n, 3, 3), actuator coordinates ``q`` (n, 6) and commands ``tau``
    (n, 6); ``clipped``: the ticks whose target was clipped to the range (or unreachable)
    or whose command was saturated at the bound."""

    t: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    clipped: int


def play_clipped(geometry: Geometry, path: PoseSamples, bound: float, duration: float,
                 rate: float = 1000.0, offset: object = None) -> Played:
    """Play ``path`` (the pose of the point ``offset`` of the platform, default its origin)
    for ``duration`` s at ``rate`` Hz: the actuator targets by inverse kinematics at the
    path's knots (the rate a tool sends them), clipped to the range, interpolated linearly
    between knots; rates saturated at ``bound`` (module docstring)."""
    dt = 1.0 / as_number(rate, "rate", "pos")
    n = int(round(as_number(duration, "duration", "pos") * rate)) + 1
    t = np.arange(n) * dt
    h = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
    knots, q_knots, hits = _targets(geometry, path, h)
    q_star = np.column_stack([np.interp(t, knots, q_knots[:, i]) for i in range(6)])
    p0, _, R0, _ = path.pose(0.0)
    plant = KinematicPlant(geometry, Pose(p0 - R0 @ h, R0))
    P, Rs, Q, Tau = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 6)), np.zeros((n, 6))
    pose = plant.pose
    for k in range(n):
        P[k], Rs[k], Q[k] = pose.position, pose.rotation, plant.lengths
        if k + 1 < n:
            Tau[k] = np.clip((q_star[k] - Q[k]) / dt, -bound, bound)
            pose = plant.apply(Tau[k], dt)
    saturated = np.any(np.abs(Tau) >= bound * (1.0 - 1e-12), axis=1)
    clipped = int(np.count_nonzero((np.interp(t, knots, hits) > 0) | saturated))
    return Played(t, P, Rs, Q, Tau, clipped)


def _targets(geometry: Geometry, path: PoseSamples, h: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The knots' times, clipped actuator targets (k, 6) and whether each was clipped."""
    knots = np.asarray(path.t)
    p_d, _, R_d, _ = path.pose(knots)
    p_d = p_d - np.einsum("nij,j->ni", R_d, h)  # the platform origin of each target
    rng = geometry.actuator_range
    lo, hi = rng if rng is not None else (-np.inf, np.inf)
    pad = 1e-9 * geometry.length_unit
    q = np.empty((knots.size, 6))
    hits = np.zeros(knots.size)
    last = actuator_coordinates(geometry, geometry.home())
    for k in range(knots.size):
        try:
            q_t = actuator_coordinates(geometry, Pose(p_d[k], R_d[k]))
            hits[k] = float(np.any(q_t < lo + pad) or np.any(q_t > hi - pad))
            last = np.clip(q_t, lo + pad, hi - pad)
        except KinematicsError:
            hits[k] = 1.0
        q[k] = last
    return knots, q, hits
