"""Legs, the Jacobian (eq 10-19, read with ω: errata 2), so(3), forward kinematics."""

from __future__ import annotations

import numpy as np
from numba import prange

from .jit import _copy1, _copy2, _jit, _mat, _pjit
from .layout import FK_WORK
from .linalg import _matmul3_into, lu_solve_into


@_jit
def leg_vectors_into(a, b_prime, p, R, d):
    """``d_i = p + R b'_i − a_i`` (eq 10), rows of ``d`` (6, 3)."""
    for i in range(6):
        for r in range(3):
            d[i, r] = p[r] + R[r, 0] * b_prime[i, 0] + R[r, 1] * b_prime[i, 1] \
                + R[r, 2] * b_prime[i, 2] - a[i, r]


@_jit
def leg_vectors(a, b_prime, p, R):
    d = np.empty((6, 3))
    leg_vectors_into(a, b_prime, p, R, d)
    return d


@_jit
def leg_lengths_into(a, b_prime, p, R, r):
    """``r_i = |d_i|`` (eq 11)."""
    for i in range(6):
        s = 0.0
        for c in range(3):
            v = (p[c] + R[c, 0] * b_prime[i, 0] + R[c, 1] * b_prime[i, 1]
                 + R[c, 2] * b_prime[i, 2] - a[i, c])
            s += v * v
        r[i] = np.sqrt(s)


@_jit
def jacobian_into(a, b_prime, p, R, J, r):
    """``A1`` of eq (19) read with ``ω`` (errata 2) and the lengths ``r`` it divides by.

    Row i is ``[d_iᵀ, ((R b'_i) × d_i)ᵀ] / r_i``. A zero-length leg gives non-finite rows;
    the public :func:`~stewart_dnn.kinematics.jacobian` checks for it.
    """
    for i in range(6):
        rb0 = R[0, 0] * b_prime[i, 0] + R[0, 1] * b_prime[i, 1] + R[0, 2] * b_prime[i, 2]
        rb1 = R[1, 0] * b_prime[i, 0] + R[1, 1] * b_prime[i, 1] + R[1, 2] * b_prime[i, 2]
        rb2 = R[2, 0] * b_prime[i, 0] + R[2, 1] * b_prime[i, 1] + R[2, 2] * b_prime[i, 2]
        d0 = p[0] + rb0 - a[i, 0]
        d1 = p[1] + rb1 - a[i, 1]
        d2 = p[2] + rb2 - a[i, 2]
        ri = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        r[i] = ri
        J[i, 0] = d0 / ri
        J[i, 1] = d1 / ri
        J[i, 2] = d2 / ri
        J[i, 3] = (rb1 * d2 - rb2 * d1) / ri
        J[i, 4] = (rb2 * d0 - rb0 * d2) / ri
        J[i, 5] = (rb0 * d1 - rb1 * d0) / ri


@_jit
def jacobian_lengths(a, b_prime, p, R):
    """``(A1, r)`` of eq (19) and (11), freshly allocated."""
    J = np.empty((6, 6))
    r = np.empty(6)
    jacobian_into(a, b_prime, p, R, J, r)
    return J, r


@_pjit
def jacobian_batch(a, b_prime, P, Rs):
    """``A1`` and ``r`` for N poses ``P`` (N, 3), ``Rs`` (N, 3, 3): ``(N, 6, 6)``, ``(N, 6)``."""
    n = P.shape[0]
    J = np.empty((n, 6, 6))
    r = np.empty((n, 6))
    for k in prange(n):
        jacobian_into(a, b_prime, P[k], Rs[k], J[k], r[k])
    return J, r


@_jit
def so3_exp_into(w, out):
    """Rodrigues' formula ``exp([w]×)`` (second-order Taylor terms below 1e-8 rad)."""
    th = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    if th < 1e-8:
        A = 1.0
        Bc = 0.5
    else:
        A = np.sin(th) / th
        Bc = (1.0 - np.cos(th)) / (th * th)
    x, y, z = w[0], w[1], w[2]
    # K = [w]×, K² = w wᵀ − |w|² I
    out[0, 0] = 1.0 + Bc * (x * x - th * th)
    out[0, 1] = -A * z + Bc * x * y
    out[0, 2] = A * y + Bc * x * z
    out[1, 0] = A * z + Bc * x * y
    out[1, 1] = 1.0 + Bc * (y * y - th * th)
    out[1, 2] = -A * x + Bc * y * z
    out[2, 0] = -A * y + Bc * x * z
    out[2, 1] = A * x + Bc * y * z
    out[2, 2] = 1.0 + Bc * (z * z - th * th)


@_jit
def so3_log_into(R, w):
    """The rotation vector ``w`` with ``exp([w]×) = R`` (``|w| ≤ π``): the inverse of
    :func:`so3_exp_into`, by ``atan2`` of the skew and symmetric parts (accurate at every
    angle; near π the axis comes from ``(R + I)/2``)."""
    sx = 0.5 * (R[2, 1] - R[1, 2])
    sy = 0.5 * (R[0, 2] - R[2, 0])
    sz = 0.5 * (R[1, 0] - R[0, 1])
    sn = np.sqrt(sx * sx + sy * sy + sz * sz)  # sin θ
    cs = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)  # cos θ
    th = np.arctan2(sn, cs)
    if th < 1e-6:
        f = 1.0 + th * th / 6.0  # θ / sin θ
        w[0], w[1], w[2] = f * sx, f * sy, f * sz
        return
    if th < np.pi - 1e-6:
        f = th / sn
        w[0], w[1], w[2] = f * sx, f * sy, f * sz
        return
    # θ ≈ π: ((R + Rᵀ)/2 − cos θ I) / (1 − cos θ) = u uᵀ (the symmetric part alone: the
    # skew part, ~sin θ, would tilt the axis); its largest diagonal gives a well-scaled column
    i = 0
    for q in range(1, 3):
        if R[q, q] > R[i, i]:
            i = q
    u = w  # the column first, then scaled in place (no allocation: this can run per tick)
    for q in range(3):
        u[q] = 0.5 * (R[q, i] + R[i, q]) - (cs if q == i else 0.0)
    nu = np.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    if u[0] * sx + u[1] * sy + u[2] * sz < 0.0:
        nu = -nu
    for q in range(3):
        w[q] = th * u[q] / nu


@_jit
def fk_residual_into(a, b_prime, lengths, p, R, f):
    """``f = r − r(p, R)`` (the eq-11 residual FK drives to zero); returns ``|f|²``."""
    leg_lengths_into(a, b_prime, p, R, f)
    cost = 0.0
    for i in range(6):
        f[i] = lengths[i] - f[i]
        cost += f[i] * f[i]
    return cost


@_jit
def _fk_trial_residual(a, b_prime, lengths, p, R, step, delta, p_new, R_new, E, f_new, w):
    for c in range(3):
        p_new[c] = p[c] + step * delta[c]
    for c in range(3):
        w[c] = step * delta[3 + c]
    so3_exp_into(w, E)
    _matmul3_into(E, R, R_new)
    return fk_residual_into(a, b_prime, lengths, p_new, R_new, f_new)


@_jit
def _absmax(f):
    """``max |f_i|`` as ``np.max(np.abs(f))`` gives it (NaN if any is), without the
    temporary array."""
    m = 0.0
    for i in range(f.shape[0]):
        v = abs(f[i])
        if not (v <= m):
            if v != v:
                return v
            m = v
    return m


@_jit
def forward_kinematics_into(a, b_prime, lengths, p, R, tol, max_iter):
    """:func:`forward_kinematics_work` with its scratch allocated."""
    return forward_kinematics_work(a, b_prime, lengths, p, R, tol, max_iter, np.empty(FK_WORK))


@_jit
def forward_kinematics_work(a, b_prime, lengths, p, R, tol, max_iter, ws):
    """Newton's method on the twist, then Levenberg-Marquardt if Newton stalls.

    Solves ``|p + R b'_i − a_i| = r_i`` (eq 11) for ``(p, R)``, starting from (and writing
    into) ``p``, ``R``. Each step solves ``A1 δ = r − r(p, R)`` (eq 18 as a linearisation)
    and updates ``p ← p + δv``, ``R ← exp([δω]×) R``, which keeps ``R`` in SO(3). A full
    Newton step far from the solution can jump to another assembly mode, so it is halved
    until ``|f|²`` drops; Levenberg-Marquardt (damping by the accept/reject rule) takes over
    near singular poses or from a poor guess.

    Returns ``(residual, iterations, status)``: ``max_i |r_i(p,R) − r_i|`` (m), status 0
    converged, 1 not converged (``p``, ``R`` then hold the last iterate). ``ws``: float
    scratch of ``FK_WORK`` (this runs every plant step: no allocation in it).
    """
    piv = ws[132:138].view(np.int64)
    JtJ = _mat(ws[138:174], 6, 6)
    g = ws[174:180]
    A = _mat(ws[180:216], 6, 6)
    p0 = ws[0:3]
    R0 = _mat(ws[3:12], 3, 3)
    f = ws[12:18]
    f_new = ws[18:24]
    J = _mat(ws[24:60], 6, 6)
    rr = ws[60:66]
    W = _mat(ws[66:102], 6, 6)
    delta = ws[102:108]
    p_new = ws[108:111]
    R_new = _mat(ws[111:120], 3, 3)
    E = _mat(ws[120:129], 3, 3)
    w = ws[129:132]
    _copy1(p0, p)
    _copy2(R0, R)
    cost = fk_residual_into(a, b_prime, lengths, p, R, f)
    it = 0
    for it in range(1, max_iter + 1):
        res = _absmax(f)
        if res <= tol:
            return res, it - 1, 0
        jacobian_into(a, b_prime, p, R, J, rr)
        if not lu_solve_into(J, f, delta, W, piv):
            break
        step = 1.0
        ok = False
        for _ in range(30):
            cost_new = _fk_trial_residual(a, b_prime, lengths, p, R, step, delta, p_new, R_new, E,
                                          f_new, w)
            if cost_new < cost or cost_new == 0.0:
                ok = True
                break
            step *= 0.5
        if not ok:
            break
        _copy1(p, p_new)
        _copy2(R, R_new)
        _copy1(f, f_new)
        cost = cost_new
    cost = fk_residual_into(a, b_prime, lengths, p, R, f)
    if not np.isfinite(cost):
        _copy1(p, p0)
        _copy2(R, R0)
        cost = fk_residual_into(a, b_prime, lengths, p, R, f)
    lam = 1e-3
    k = 0
    for k in range(1, 20 * max_iter + 1):
        res = _absmax(f)
        if res <= tol:
            return res, it + k - 1, 0
        jacobian_into(a, b_prime, p, R, J, rr)
        for i in range(6):
            s = 0.0
            for q in range(6):
                s += J[q, i] * f[q]
            g[i] = s
            for j in range(6):
                s = 0.0
                for q in range(6):
                    s += J[q, i] * J[q, j]
                JtJ[i, j] = s
        _copy2(A, JtJ)
        for i in range(6):
            A[i, i] += lam * (JtJ[i, i] + 1e-12)
        solved = lu_solve_into(A, g, delta, W, piv)
        cost_new = np.inf
        if solved:
            cost_new = _fk_trial_residual(a, b_prime, lengths, p, R, 1.0, delta, p_new, R_new, E,
                                          f_new, w)
        if solved and np.isfinite(cost_new) and cost_new < cost:
            _copy1(p, p_new)
            _copy2(R, R_new)
            _copy1(f, f_new)
            cost = cost_new
            lam = max(lam / 10.0, 1e-12)
        else:
            lam *= 10.0
            if lam > 1e12:
                break
    return _absmax(f), it + k, 1
