"""The zonotope certificate: whether a per-leg box admits the task at all."""

from __future__ import annotations

import numpy as np

from .jit import _jit, _mat
from .layout import (
    CERT_COL,
    CERT_GLEN,
    CERT_GS,
    CERT_HI,
    CERT_JT,
    CERT_LO,
    CERT_PIV,
    CERT_Q,
    CERT_RHS,
    CERT_T,
    CERT_W,
    CERT_WORK,
)
from .linalg import lu_solve_into

# Verdicts of :func:`box_task_certificate`.
CERT_INFEASIBLE, CERT_FEASIBLE, CERT_UNKNOWN = 0, 1, -1


# A task point counts as outside the reachable zonotope only beyond this relative margin of
# a facet's support: closer than that, round-off could put it either side, and the network
# (whose relaxed answer would anyway equal the exact one there) decides.
CERT_RTOL = 1e-9


# Generators this close to parallel give no facet normal; triples this close to coplanar do
# not prove the zonotope three-dimensional (relative to the product of their lengths).
CERT_PARALLEL = 1e-12
CERT_FLAT = 1e-9


@_jit
def box_task_certificate(J, A2, alpha, B, b, rowleg, work=None):
    """Whether ``A2 π̇ = α`` (eq 23's task, three rows) can be met with every limit row a
    per-leg box row (``lo ≤ τ ≤ hi``, ``rowleg ≠ 0``), decided exactly and in closed form.

    With ``J`` invertible, ``π̇ = J⁻¹ τ``, so the reachable task velocities are the zonotope
    ``Z = A2 J⁻¹ [lo, hi]`` = centre ``c = T (lo + hi)/2`` plus the sum of the segments
    ``[−g_i, g_i]``, ``g_i = T e_i (hi_i − lo_i)/2``, ``T = A2 J⁻¹``. A three-dimensional
    zonotope is the intersection of the slabs ``|n·(z − c)| ≤ Σ_l |n·g_l|`` over the facet
    normals ``n = g_i × g_j`` (the test ``analysis.speed_capability`` is built on), so a
    violated slab proves the task infeasible (a separating plane: ``CERT_INFEASIBLE``), and
    none violated proves it feasible when ``Z`` is three-dimensional (``CERT_FEASIBLE``).
    ``CERT_UNKNOWN`` when the test does not apply: other limit rows or tasks, an unbounded or
    empty box, a singular ``J``, a flat ``Z`` that no slab excludes.
    """
    if A2.shape[0] != 3:
        return CERT_UNKNOWN
    ws = np.empty(CERT_WORK) if work is None else work[:CERT_WORK]
    piv = ws[CERT_PIV:CERT_GLEN].view(np.int64)
    lo = ws[CERT_LO:CERT_HI]
    hi = ws[CERT_HI:CERT_JT]
    JT = _mat(ws[CERT_JT:CERT_W], 6, 6)
    W = _mat(ws[CERT_W:CERT_T], 6, 6)
    T = _mat(ws[CERT_T:CERT_GS], 3, 6)
    Gs = _mat(ws[CERT_GS:CERT_RHS], 6, 3)
    rhs = ws[CERT_RHS:CERT_COL]
    col = ws[CERT_COL:CERT_Q]
    q = ws[CERT_Q:CERT_PIV]
    for i in range(6):
        lo[i] = -np.inf
        hi[i] = np.inf
    for r in range(B.shape[0]):
        g = int(rowleg[r])
        if g > 0:
            hi[g - 1] = min(hi[g - 1], b[r])
        elif g < 0:
            lo[-g - 1] = max(lo[-g - 1], -b[r])
        else:
            return CERT_UNKNOWN
    for i in range(6):
        if not (np.isfinite(lo[i]) and np.isfinite(hi[i]) and lo[i] <= hi[i]):
            return CERT_UNKNOWN
        for j in range(6):
            JT[i, j] = J[j, i]
    # rows of T = A2 J⁻¹ solve Jᵀ t = A2ᵀ e_r
    for r in range(3):
        for j in range(6):
            rhs[j] = A2[r, j]
        if not lu_solve_into(JT, rhs, col, W, piv):
            return CERT_UNKNOWN
        for j in range(6):
            T[r, j] = col[j]
    for r in range(3):
        cr = 0.0
        for i in range(6):
            cr += T[r, i] * 0.5 * (lo[i] + hi[i])
        q[r] = alpha[r] - cr
    for i in range(6):
        h = 0.5 * (hi[i] - lo[i])
        for r in range(3):
            Gs[i, r] = T[r, i] * h
    glen = ws[CERT_GLEN:CERT_WORK]
    for i in range(6):
        glen[i] = np.sqrt(Gs[i, 0] ** 2 + Gs[i, 1] ** 2 + Gs[i, 2] ** 2)
    qlen = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
    gsum = 0.0
    for i in range(6):
        gsum += glen[i]
    solid = False
    near = False
    for i in range(6):
        for j in range(i + 1, 6):
            n0 = Gs[i, 1] * Gs[j, 2] - Gs[i, 2] * Gs[j, 1]
            n1 = Gs[i, 2] * Gs[j, 0] - Gs[i, 0] * Gs[j, 2]
            n2 = Gs[i, 0] * Gs[j, 1] - Gs[i, 1] * Gs[j, 0]
            nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            if not (nn > CERT_PARALLEL * glen[i] * glen[j]):
                continue
            support = 0.0
            for u in range(6):
                dot = n0 * Gs[u, 0] + n1 * Gs[u, 1] + n2 * Gs[u, 2]
                support += abs(dot)
                if u > j and abs(dot) > CERT_FLAT * nn * glen[u]:
                    solid = True
            # the margin scales with the slab and with the data (a flat zonotope has
            # support 0, where round-off of n·q alone must not prove anything)
            margin = CERT_RTOL * (support + nn * (qlen + gsum))
            dist = abs(n0 * q[0] + n1 * q[1] + n2 * q[2]) - support
            if dist > margin:
                return CERT_INFEASIBLE
            if dist > -margin:
                near = True  # on a facet to round-off: the network decides
    if near or not solid:
        return CERT_UNKNOWN
    return CERT_FEASIBLE
