"""Inverse kinematics, velocity Jacobian and forward kinematics (eq 10-19).

The public functions take a :class:`Geometry` and a :class:`Pose`, validate, and call plain
array kernels (``*_kernel``) that hold the math once and contain no Python objects, so the
per-tick path can later be compiled (numba) or batched without a second copy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import KinematicsError
from .geometry import Geometry
from .pose import Pose, so3_exp

__all__ = [
    "KinematicsError",
    "FKResult",
    "leg_vectors",
    "leg_lengths",
    "jacobian",
    "forward_kinematics",
    "leg_vectors_kernel",
    "jacobian_kernel",
    "forward_kinematics_kernel",
]

# A leg shorter than this (m) has no direction: the Jacobian row (eq 17) divides by r_i.
_MIN_LENGTH = 1e-9


# ---------------------------------------------------------------------- kernels
def leg_vectors_kernel(a: np.ndarray, bp: np.ndarray, p: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``d_i = p + R b'_i − a_i`` (eq 10), rows of a (6, 3) array."""
    return p + bp @ R.T - a


def jacobian_kernel(a: np.ndarray, bp: np.ndarray, p: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``A1`` of eq (19) read with ``ω`` (errata 2): row i is ``[d_iᵀ, ((R b'_i) × d_i)ᵀ] / r_i``.

    Returns ``nan`` rows for zero-length legs; :func:`jacobian` checks for them.
    """
    return jacobian_lengths_kernel(a, bp, p, R)[0]


def jacobian_lengths_kernel(
    a: np.ndarray, bp: np.ndarray, p: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(A1, r)``: the Jacobian of eq (19) and the leg lengths of eq (11) it divides by."""
    Rb = bp @ R.T
    d = p + Rb - a
    r = np.sqrt(np.sum(d * d, axis=1))
    J = np.empty((6, 6))
    J[:, :3] = d
    # (R b'_i) × d_i written out: np.cross costs more than the rest of the kernel.
    J[:, 3] = Rb[:, 1] * d[:, 2] - Rb[:, 2] * d[:, 1]
    J[:, 4] = Rb[:, 2] * d[:, 0] - Rb[:, 0] * d[:, 2]
    J[:, 5] = Rb[:, 0] * d[:, 1] - Rb[:, 1] * d[:, 0]
    return J / r[:, None], r


def forward_kinematics_kernel(
    a: np.ndarray,
    bp: np.ndarray,
    lengths: np.ndarray,
    p0: np.ndarray,
    R0: np.ndarray,
    tol: float,
    max_iter: int,
) -> tuple[np.ndarray, np.ndarray, float, int, int]:
    """Newton's method on the twist, then Levenberg-Marquardt if Newton stalls.

    Solves ``|p + R b'_i − a_i| = r_i`` (eq 11) for ``(p, R)``. Each step solves
    ``A1 δ = r − r(p, R)`` (eq 18 as a linearisation) and updates ``p ← p + δv``,
    ``R ← exp([δω]×) R``, which keeps ``R`` exactly in SO(3).

    Returns ``(p, R, residual, iterations, status)``; ``residual`` is ``max_i |r_i(p,R) − r_i|``
    (m); status 0 converged, 1 not converged.
    """
    p = p0.copy()
    R = R0.copy()
    it = 0
    res = np.inf
    d = leg_vectors_kernel(a, bp, p, R)
    f = lengths - np.sqrt(np.sum(d * d, axis=1))
    cost = f @ f
    for it in range(1, max_iter + 1):
        res = np.max(np.abs(f))
        if res <= tol:
            return p, R, res, it - 1, 0
        J = jacobian_kernel(a, bp, p, R)
        try:
            delta = np.linalg.solve(J, f)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(delta)):
            break
        # Backtracking on |f|²: a full Newton step far from the solution can jump to
        # another assembly mode; shortening it until the residual drops keeps the
        # iterate in the basin of the pose nearest the guess.
        step = 1.0
        for _ in range(30):
            p_new = p + step * delta[:3]
            R_new = so3_exp(step * delta[3:]) @ R
            d = leg_vectors_kernel(a, bp, p_new, R_new)
            f_new = lengths - np.sqrt(np.sum(d * d, axis=1))
            cost_new = f_new @ f_new
            if cost_new < cost or cost_new == 0.0:
                break
            step *= 0.5
        else:
            break
        p, R, f, cost = p_new, R_new, f_new, cost_new
    # Damped least squares: slower but globally more robust near singular poses or from a
    # poor guess. The damping follows the classic Levenberg-Marquardt accept/reject rule.
    d = leg_vectors_kernel(a, bp, p, R)
    f = lengths - np.sqrt(np.sum(d * d, axis=1))
    cost = f @ f
    if not np.isfinite(cost):
        p, R = p0.copy(), R0.copy()
        d = leg_vectors_kernel(a, bp, p, R)
        f = lengths - np.sqrt(np.sum(d * d, axis=1))
        cost = f @ f
    lam = 1e-3
    for k in range(1, 20 * max_iter + 1):
        res = np.max(np.abs(f))
        if res <= tol:
            return p, R, res, it + k - 1, 0
        J = jacobian_kernel(a, bp, p, R)
        JtJ = J.T @ J
        g = J.T @ f
        delta = np.linalg.solve(JtJ + lam * np.diag(np.diag(JtJ) + 1e-12), g)
        p_new = p + delta[:3]
        R_new = so3_exp(delta[3:]) @ R
        d = leg_vectors_kernel(a, bp, p_new, R_new)
        f_new = lengths - np.sqrt(np.sum(d * d, axis=1))
        cost_new = f_new @ f_new
        if np.isfinite(cost_new) and cost_new < cost:
            p, R, f, cost = p_new, R_new, f_new, cost_new
            lam = max(lam / 10.0, 1e-12)
        else:
            lam *= 10.0
            if lam > 1e12:
                break
    return p, R, float(np.max(np.abs(f))), it + k, 1


# ---------------------------------------------------------------------- public API
def _check(geometry: Geometry, pose: Pose) -> None:
    if not isinstance(geometry, Geometry):
        raise ValueError(f"geometry: expected a Geometry, got {type(geometry).__name__}")
    if not isinstance(pose, Pose):
        raise ValueError(f"pose: expected a Pose, got {type(pose).__name__}")


def leg_vectors(geometry: Geometry, pose: Pose) -> np.ndarray:
    """Leg vectors ``d_i = p + R b'_i − a_i`` (eq 10), shape (6, 3)."""
    _check(geometry, pose)
    return leg_vectors_kernel(
        geometry.base_points, geometry.platform_points, pose.position, pose.rotation
    )


def leg_lengths(geometry: Geometry, pose: Pose) -> np.ndarray:
    """Leg lengths ``r_i = |d_i|`` (eq 11), shape (6,): the inverse kinematics."""
    return np.linalg.norm(leg_vectors(geometry, pose), axis=1)


def jacobian(geometry: Geometry, pose: Pose) -> np.ndarray:
    """Velocity Jacobian ``A1`` (eq 19): ``ṙ = A1 @ [v, ω]``.

    ``v = ṗ`` and ``ω`` is the angular velocity in the base frame (``Ṙ = [ω]× R``), not the
    Euler-angle rate that eq (14) suggests (errata 2).

    Raises :class:`KinematicsError` when a leg has zero length.
    """
    _check(geometry, pose)
    with np.errstate(divide="ignore", invalid="ignore"):  # zero legs are reported below
        J, r = jacobian_lengths_kernel(
            geometry.base_points, geometry.platform_points, pose.position, pose.rotation
        )
    if np.min(r) < _MIN_LENGTH:
        i = int(np.argmin(r))
        raise KinematicsError(f"leg {i} has zero length ({r[i]:.3g} m): the Jacobian is undefined")
    return J


@dataclass(frozen=True)
class FKResult:
    pose: Pose
    residual: float
    iterations: int


def forward_kinematics(
    geometry: Geometry,
    lengths: np.ndarray,
    guess: Pose | None = None,
    tol: float = 1e-12,
    max_iter: int = 50,
    full_output: bool = False,
) -> Pose | FKResult:
    """The pose whose leg lengths are ``lengths`` (inverse of eq 11), found from ``guess``.

    ``guess`` defaults to ``geometry.home()`` (``p = (0, 0, home_height)``, ``R = I``). The
    Stewart platform has several assembly modes; Newton finds the one nearest the guess.
    ``tol`` bounds ``max_i |r_i(pose) − r_i|`` in metres; 1e-12 is a few hundred ulps of a
    1 m leg, so a pose error of 1e-10 m/rad at a well-conditioned pose is reached.

    Raises :class:`KinematicsError` (with the residual) when no pose within ``tol`` is found,
    e.g. because the lengths are not reachable. With ``full_output`` returns an
    :class:`FKResult` with the residual and iteration count.
    """
    if not isinstance(geometry, Geometry):
        raise ValueError(f"geometry: expected a Geometry, got {type(geometry).__name__}")
    lengths = np.asarray(lengths, dtype=np.float64)
    if lengths.shape != (6,):
        raise ValueError(f"lengths: expected shape (6,), got {lengths.shape}")
    if not np.all(np.isfinite(lengths)):
        raise ValueError("lengths: contains NaN or infinite entries")
    if np.any(lengths <= 0):
        raise ValueError(f"lengths: must be positive, got min {lengths.min():.3g}")
    if not (tol > 0 and np.isfinite(tol)):
        raise ValueError(f"tol: expected a positive number, got {tol}")
    if int(max_iter) < 1:
        raise ValueError(f"max_iter: expected at least 1, got {max_iter}")
    if guess is None:
        guess = geometry.home()
    elif not isinstance(guess, Pose):
        raise ValueError(f"guess: expected a Pose, got {type(guess).__name__}")
    p, R, res, it, status = forward_kinematics_kernel(
        geometry.base_points,
        geometry.platform_points,
        lengths,
        np.array(guess.position),
        np.array(guess.rotation),
        float(tol),
        int(max_iter),
    )
    if status != 0:
        raise KinematicsError(
            f"forward kinematics did not converge: leg-length residual {res:.3g} m after "
            f"{it} iterations (lengths unreachable or guess too far)"
        )
    # Re-orthonormalise against round-off accumulated in the products of exp maps.
    U, _, Vt = np.linalg.svd(R)
    pose = Pose(p, U @ Vt)
    if full_output:
        return FKResult(pose, float(res), int(it))
    return pose
