"""Singular poses inside a box of poses: a scan of ``σ_min``, then Newton on the signed
``σ_min``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validate import as_positive
from ..geometry import Geometry
from ..pose import Pose
from .batch import check_geometry, euler_matrices, jacobians
from .workspaces import grid_axes, workspace


@dataclass(frozen=True, eq=False)
class SingularPoses:
    """Singular poses found by :func:`singularities`, sorted by ``sigma_min``."""

    positions: np.ndarray  # (M, 3) m
    rotations: np.ndarray  # (M, 3, 3)
    angles: np.ndarray  # (M, 3) paper Euler angles (eq 8), rad
    sigma_min: np.ndarray  # (M,) smallest singular value of A1 there
    scan_sigma_min: float  # smallest σ_min over the scan
    n_scanned: int  # grid poses that passed the reachability filter

    def __len__(self) -> int:
        return len(self.sigma_min)

    def poses(self) -> list[Pose]:
        return [Pose(p, R) for p, R in zip(self.positions, self.rotations, strict=True)]


# The finite-difference step of the singularity search, and the distance under which two
# singular poses found are one: in the geometry's length_unit for positions, rad for angles.
_POSE_STEP = 1e-6


def _pose_units(geometry: Geometry) -> np.ndarray:
    """The unit of each pose coordinate ``(x, y, z, θx, θy, θz)``: the geometry's
    ``length_unit`` for the position, 1 (rad) for the angles."""
    return np.array([geometry.length_unit] * 3 + [1.0] * 3)


def _signed_sigma(geometry: Geometry, q: np.ndarray, h: np.ndarray
                  ) -> tuple[float, np.ndarray]:
    """``s = sign(det A1) σ_min`` at pose coordinates ``q = (p, θ)`` and its gradient:
    ``∂σ_min = u_minᵀ (∂A1) v_min`` (simple ``σ_min``), ``∂A1`` by central differences of
    steps ``h`` (6,)."""
    Q = np.repeat(q[None], 13, axis=0)
    for k in range(6):
        Q[1 + 2 * k, k] += h[k]
        Q[2 + 2 * k, k] -= h[k]
    J, _ = jacobians(geometry, Q[:, :3], euler_matrices(Q[:, 3:]))
    U, S, Vt = np.linalg.svd(J[0])
    sign = np.sign(np.linalg.det(U) * np.linalg.det(Vt))
    u, v = U[:, -1], Vt[-1]
    dJ = (J[1::2] - J[2::2]) / (2.0 * h[:, None, None])
    grad = sign * np.einsum("i,kij,j->k", u, dJ, v)
    return float(sign * S[-1]), grad


def _refine(geometry: Geometry, q: np.ndarray, lo: np.ndarray, hi: np.ndarray,
            max_iter: int) -> tuple[np.ndarray, float]:
    """Newton (minimum-norm step) on the signed ``σ_min`` inside the box: the nearest
    zero of a scalar function of 6 coordinates, quadratically convergent at a simple
    singular value."""
    free = hi > lo
    best_q, best_s = q.copy(), np.inf
    h = _POSE_STEP * _pose_units(geometry)
    for _ in range(max_iter):
        s, g = _signed_sigma(geometry, q, h)
        if abs(s) < best_s:
            best_q, best_s = q.copy(), abs(s)
        if best_s < 1e-15:
            break
        mask = free.copy()
        for _attempt in range(6):
            gm = np.where(mask, g, 0.0)
            gg = float(gm @ gm)
            if gg == 0.0:
                return best_q, best_s
            step = -s * gm / gg
            q_new = np.clip(q + step, lo, hi)
            clipped = mask & (q_new != q + step)
            if not np.any(clipped):
                break
            mask &= ~clipped  # coordinates at a bound stay there; re-solve on the rest
        q = q_new
    return best_q, best_s


def singularities(geometry: Geometry, box: object, n: int | Sequence[int] = 9,
                  refine: int = 8, tol: float = 1e-8, stroke: bool = True,
                  max_iter: int = 50) -> SingularPoses:
    """Singular poses (``σ_min(A1) ≤ tol``) inside a box of poses: scan, then refine.

    ``box`` is 12 numbers, min and max of ``x, y, z`` (m) and of the paper Euler angles
    ``θx, θy, θz`` (eq 8, rad); an axis with ``min == max`` is held fixed. The scan
    evaluates ``σ_min`` on a grid of ``n`` points per free axis (only poses that
    :func:`workspace` calls reachable), then runs Newton's method on ``sign(det A1) σ_min``
    from the ``refine`` scan points with the smallest ``σ_min``, and keeps the distinct
    poses it drives below ``tol``.
    """
    g = check_geometry(geometry)
    tol = as_positive(tol, "tol")
    if int(refine) < 1 or int(max_iter) < 1:
        raise ValueError(f"refine, max_iter: expected at least 1, got {refine}, {max_iter}")
    axes = grid_axes(box, n, 6)
    lo = np.array([a[0] for a in axes])
    hi = np.array([a[-1] for a in axes])
    Q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 6)
    Rs = euler_matrices(Q[:, 3:])
    ws = workspace(g, Q[:, :3], Rs, stroke=stroke, index="sigma_min")
    ok = ws["reachable"] & np.isfinite(ws["sigma_min"])
    if not np.any(ok):
        raise ValueError("box: no reachable pose in the box to scan")
    Qok, smin = Q[ok], ws["sigma_min"][ok]
    starts = Qok[np.argsort(smin)[:int(refine)]]
    found: list[np.ndarray] = []
    values: list[float] = []
    for q0 in starts:
        q, s = _refine(g, q0.copy(), lo, hi, int(max_iter))
        units = _pose_units(g)
        if s <= tol and not any(np.max(np.abs(q - f) / units) < _POSE_STEP for f in found):
            found.append(q)
            values.append(s)
    order = np.argsort(values)
    Qf = np.array(found).reshape(-1, 6)[order]
    return SingularPoses(Qf[:, :3].copy(), euler_matrices(Qf[:, 3:]) if len(Qf) else
                         np.zeros((0, 3, 3)), Qf[:, 3:].copy(), np.array(values)[order],
                         float(smin.min()), int(ok.sum()))
