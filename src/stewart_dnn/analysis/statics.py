"""Statics: the leg forces (servo torques on a rotary rig) that hold a wrench, and the wrench
of given forces, by virtual work (``w = A1ᵀ f``)."""

from __future__ import annotations

import numpy as np

from .._kernels import singular_values_batch
from .._validate import MAX_MAGNITUDE, as_array, as_number, as_positive, as_vector
from ..geometry import Geometry
from .batch import (
    MAX_CONDITION,
    check_geometry,
    defined_jacobians,
    pose_batch,
    raise_if_singular,
)

GRAVITY = 9.80665  # m/s², standard gravity, along −z of the base frame


def leg_forces(geometry: Geometry, pose: object, wrench: object,
               max_condition: float = MAX_CONDITION) -> np.ndarray:
    """Leg forces ``f`` (N) whose wrench on the platform is ``w``: ``A1ᵀ f = w`` (eq 19's
    transpose, by virtual work), solved by LU, never by an inverse.

    ``pose``: a :class:`Pose` (then ``f`` is (6,)), a sequence of Poses, or a pair
    ``(positions (N, 3), rotations (N, 3, 3))`` (then (N, 6)). ``wrench`` ``(F, M)``: force
    (N) and moment (N m) about the platform origin, base frame; (6,) for every pose or
    (N, 6). ``f_i > 0`` pushes the platform away from the base.

    Raises :class:`KinematicsError`, with the condition number, where ``A1`` is singular or
    its condition number exceeds ``max_condition`` (the forces there are unbounded or
    meaningless).
    """
    g = check_geometry(geometry)
    P, Rs, single = pose_batch(pose)
    n = P.shape[0]
    w = as_array(wrench, "wrench")
    if w.shape not in ((6,), (n, 6)):
        raise ValueError(f"wrench: expected shape (6,) or ({n}, 6), got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError("wrench: contains NaN or infinite entries")
    J, _ = defined_jacobians(g, P, Rs)
    raise_if_singular(singular_values_batch(J), as_positive(max_condition, "max_condition"),
                       "leg_forces")
    f = np.linalg.solve(np.swapaxes(J, 1, 2), np.broadcast_to(w, (n, 6))[..., None])[..., 0]
    return f[0] if single else f


def platform_wrench(geometry: Geometry, pose: object, forces: object) -> np.ndarray:
    """The wrench ``w = A1ᵀ f`` that leg forces ``f`` (N, > 0 pushing) exert on the
    platform: force then moment about the platform origin, base frame. Shapes as for
    :func:`leg_forces` (``forces`` (6,) or (N, 6))."""
    g = check_geometry(geometry)
    P, Rs, single = pose_batch(pose)
    n = P.shape[0]
    f = as_array(forces, "forces")
    if f.shape not in ((6,), (n, 6)):
        raise ValueError(f"forces: expected shape (6,) or ({n}, 6), got {f.shape}")
    if not np.all(np.isfinite(f)):
        raise ValueError("forces: contains NaN or infinite entries")
    J, _ = defined_jacobians(g, P, Rs)
    w = np.einsum("nij,ni->nj", J, np.broadcast_to(f, (n, 6)))
    return w[0] if single else w


def gravity_leg_forces(geometry: Geometry, poses: object, mass: float,
                       com: object = None, gravity: float = GRAVITY,
                       max_condition: float = MAX_CONDITION) -> np.ndarray:
    """Leg forces (N) that hold a payload of ``mass`` (kg) at rest against gravity.

    ``com`` is the payload's centre of mass in the platform frame (default the platform
    origin); gravity ``g`` acts along −z of the base frame. The legs must supply the wrench
    ``(m g ẑ, (R com) × m g ẑ)``; solved by :func:`leg_forces` (same shapes and errors).
    ``mass`` is at most ``MAX_MAGNITUDE`` (1e6 kg, a thousand tonnes: far beyond any hexapod's
    payload, and it keeps the forces finite).
    """
    m = as_number(mass, "mass", "pos", max_abs=MAX_MAGNITUDE)
    gv = as_positive(gravity, "gravity")
    c = np.zeros(3) if com is None else np.array(as_vector(com, 3, "com"))
    P, Rs, single = pose_batch(poses, "poses")
    F = np.array([0.0, 0.0, m * gv])
    arm = Rs @ c
    w = np.concatenate([np.broadcast_to(F, arm.shape), np.cross(arm, F)], axis=1)
    f = leg_forces(geometry, (P, Rs), w, max_condition=max_condition)
    return f[0] if single else f
