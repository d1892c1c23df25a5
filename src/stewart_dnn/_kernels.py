"""Every per-tick equation once, on plain arrays, compiled by numba (``cache=True``).

Nothing here imports the rest of the package and nothing here validates: the public
functions and classes check their inputs once and then call these kernels. Kernels whose
name ends ``_into`` write into arrays the caller owns, so a control loop that holds its
buffers allocates nothing per tick. Their scratch comes in one float ``work`` array sized
by a ``*_work`` function or constant (integer pivots and boolean flags are views of it);
where ``work`` may be ``None`` it is allocated, for callers outside the tick. The tick
(:func:`controller_tick`, :func:`plant_step`) always passes it: no tick calls malloc,
feasible, relaxed or faulted (the one exception: LAPACK's least squares in
:func:`_solve_free`, when even the shifted Cholesky fails).

Contents (equation numbers are the paper's):

* kinematics: leg vectors and lengths (eq 10-11), the Jacobian ``A1`` read with ``ω``
  (eq 19, errata 2), Rodrigues' exponential, forward kinematics (Newton on the twist with
  backtracking, then Levenberg-Marquardt, sharing :func:`fk_residual_into`);
* the QP of eq (23): the position task rows (eq 20), affine limits ``B τ ≤ b0 + S r``
  (eq 22), the KKT residuals (eq 24);
* the dual network (eq 33 / 43-45): ``M``, ``c``, ``G``, Euler steps in ``φ = t/ε``, the
  polish of note 7, the warm-started equilibrium;
* the weighted pseudo-inverse baseline;
* whole sampled loops (controller + kinematic plant) for one platform and for a batch in
  parallel (``prange``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types
from numba.core.imputils import impl_ret_borrowed
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

# error_model="numpy": a division by zero gives inf/nan (checked by the callers) instead of
# raising inside a compiled loop, and it lets loops vectorise.
_jit = njit(cache=True, error_model="numpy")
_pjit = njit(cache=True, error_model="numpy", parallel=True)
# inlined into its callers by numba itself, so that their loops are optimised together
_jit_inline = njit(cache=True, error_model="numpy", inline="always")


@intrinsic
def _as_matrix(typingctx, a, rows, cols):
    """A ``(rows, cols)`` C-contiguous view of the 1-D C-contiguous ``a``, built directly:
    numba's general ``reshape`` costs ~40 ns a call, and a tick takes some thirty views of
    its buffers. The caller guarantees ``a.size == rows · cols`` (:func:`_mat`)."""
    if not (isinstance(a, types.Array) and a.ndim == 1 and a.layout == "C"
            and isinstance(rows, types.Integer) and isinstance(cols, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        ary = make_array(sig.args[0])(context, builder, args[0])
        n = context.cast(builder, args[1], sig.args[1], types.intp)
        m = context.cast(builder, args[2], sig.args[2], types.intp)
        out = make_array(sig.return_type)(context, builder)
        populate_array(out, data=ary.data, shape=[n, m],
                       strides=[builder.mul(m, ary.itemsize), ary.itemsize],
                       itemsize=ary.itemsize, meminfo=ary.meminfo, parent=ary.parent)
        return impl_ret_borrowed(context, builder, sig.return_type, out._getvalue())

    return a.copy(ndim=2, layout="C")(a, rows, cols), codegen


@_jit
def _mat(a, rows, cols):
    """``a.reshape((rows, cols))`` for a 1-D C-contiguous slice of exactly ``rows · cols``
    entries (every buffer segment here is carved to its size), as a cheap view."""
    return _as_matrix(a, rows, cols)

# Status codes shared with the Python side (simulate.py maps them to messages).
RUN_OK = 0
RUN_STROKE = 1  # a leg command would leave the stroke
RUN_FK = 2  # forward kinematics found no pose for the legs' lengths
RUN_SINGULAR = 3  # a leg reached zero length

# Cholesky pivots below this fraction of the largest diagonal entry count as singular: a
# principal block of the PSD network matrix is then rank deficient (redundant limits), and
# the polish falls back to least squares.
_CHOL_REL_PIVOT = 1e-13


# ====================================================================== small linear algebra
@_jit
def cholesky_into(A, L):
    """Lower-triangular ``L`` with ``L Lᵀ = A``; False when ``A`` is not positive definite."""
    n = A.shape[0]
    dmax = 0.0
    for i in range(n):
        dmax = max(dmax, abs(A[i, i]))
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not (s > _CHOL_REL_PIVOT * dmax):
            return False
        d = np.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
        for i in range(j):
            L[i, j] = 0.0
    return True


@_jit
def cho_solve_into(L, b, out):
    """Solve ``L Lᵀ out = b`` by two triangular solves (``out`` may alias ``b``)."""
    n = L.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * out[k]
        out[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]


@_jit
def lu_solve_into(A, b, out, W, piv):
    """Solve ``A out = b`` (square) by Gaussian elimination with partial pivoting.

    ``W`` (n, n) and ``piv`` (n,) are scratch. Returns False for a singular ``A`` (a zero
    pivot) or a non-finite answer, as ``np.linalg.solve`` would raise.
    """
    n = A.shape[0]
    for i in range(n):
        out[i] = b[i]
        for j in range(n):
            W[i, j] = A[i, j]
    for k in range(n):
        p = k
        best = abs(W[k, k])
        for i in range(k + 1, n):
            if abs(W[i, k]) > best:
                best = abs(W[i, k])
                p = i
        if best == 0.0 or not np.isfinite(best):
            return False
        piv[k] = p
        if p != k:
            for j in range(n):
                tmp = W[k, j]
                W[k, j] = W[p, j]
                W[p, j] = tmp
            tmp = out[k]
            out[k] = out[p]
            out[p] = tmp
        for i in range(k + 1, n):
            f = W[i, k] / W[k, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    W[i, j] -= f * W[k, j]
                out[i] -= f * out[k]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for j in range(i + 1, n):
            s -= W[i, j] * out[j]
        out[i] = s / W[i, i]
        if not np.isfinite(out[i]):
            return False
    return True


# ====================================================================== kinematics (eq 10-19)
@_jit
def leg_vectors_into(a, bp, p, R, d):
    """``d_i = p + R b'_i − a_i`` (eq 10), rows of ``d`` (6, 3)."""
    for i in range(6):
        for r in range(3):
            d[i, r] = p[r] + R[r, 0] * bp[i, 0] + R[r, 1] * bp[i, 1] + R[r, 2] * bp[i, 2] \
                - a[i, r]


@_jit
def leg_vectors(a, bp, p, R):
    d = np.empty((6, 3))
    leg_vectors_into(a, bp, p, R, d)
    return d


@_jit
def leg_lengths_into(a, bp, p, R, r):
    """``r_i = |d_i|`` (eq 11)."""
    for i in range(6):
        s = 0.0
        for c in range(3):
            v = p[c] + R[c, 0] * bp[i, 0] + R[c, 1] * bp[i, 1] + R[c, 2] * bp[i, 2] - a[i, c]
            s += v * v
        r[i] = np.sqrt(s)


@_jit
def jacobian_into(a, bp, p, R, J, r):
    """``A1`` of eq (19) read with ``ω`` (errata 2) and the lengths ``r`` it divides by.

    Row i is ``[d_iᵀ, ((R b'_i) × d_i)ᵀ] / r_i``. A zero-length leg gives non-finite rows;
    the public :func:`~stewart_dnn.kinematics.jacobian` checks for it.
    """
    for i in range(6):
        rb0 = R[0, 0] * bp[i, 0] + R[0, 1] * bp[i, 1] + R[0, 2] * bp[i, 2]
        rb1 = R[1, 0] * bp[i, 0] + R[1, 1] * bp[i, 1] + R[1, 2] * bp[i, 2]
        rb2 = R[2, 0] * bp[i, 0] + R[2, 1] * bp[i, 1] + R[2, 2] * bp[i, 2]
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
def jacobian_lengths(a, bp, p, R):
    """``(A1, r)`` of eq (19) and (11), freshly allocated."""
    J = np.empty((6, 6))
    r = np.empty(6)
    jacobian_into(a, bp, p, R, J, r)
    return J, r


@_pjit
def jacobian_batch(a, bp, P, Rs):
    """``A1`` and ``r`` for N poses ``P`` (N, 3), ``Rs`` (N, 3, 3): ``(N, 6, 6)``, ``(N, 6)``."""
    n = P.shape[0]
    J = np.empty((n, 6, 6))
    r = np.empty((n, 6))
    for k in prange(n):
        jacobian_into(a, bp, P[k], Rs[k], J[k], r[k])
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
def _matmul3_into(A, B, out):
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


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
def preferred_rate_into(R, Rref, gain, pref, work=None):
    """The preferred pose rate ``π̇_r`` of note 9: no translation, and the rotation
    ``ω_r = −gain · log(R Rrefᵀ)`` that turns the platform back to ``Rref`` (zero when
    ``gain`` is 0: the paper's eq 23a). ``work``: 9 floats of scratch (None: allocated)."""
    for i in range(6):
        pref[i] = 0.0
    if gain > 0.0:
        E = _mat(np.empty(9) if work is None else work[:9], 3, 3)
        for i in range(3):
            for j in range(3):
                E[i, j] = R[i, 0] * Rref[j, 0] + R[i, 1] * Rref[j, 1] + R[i, 2] * Rref[j, 2]
        w = pref[3:6]
        so3_log_into(E, w)
        for i in range(3):
            pref[3 + i] = -gain * w[i]


@_jit
def fk_residual_into(a, bp, lengths, p, R, f):
    """``f = r − r(p, R)`` (the eq-11 residual FK drives to zero); returns ``|f|²``."""
    leg_lengths_into(a, bp, p, R, f)
    cost = 0.0
    for i in range(6):
        f[i] = lengths[i] - f[i]
        cost += f[i] * f[i]
    return cost


@_jit
def _fk_try(a, bp, lengths, p, R, step, delta, p_new, R_new, E, f_new, w):
    for c in range(3):
        p_new[c] = p[c] + step * delta[c]
    for c in range(3):
        w[c] = step * delta[3 + c]
    so3_exp_into(w, E)
    _matmul3_into(E, R, R_new)
    return fk_residual_into(a, bp, lengths, p_new, R_new, f_new)


# Float scratch of :func:`forward_kinematics_work` (its pivots are an int64 view of 6 of them).
FK_WORK = 216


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
def forward_kinematics_into(a, bp, lengths, p, R, tol, max_iter):
    """:func:`forward_kinematics_work` with its scratch allocated."""
    return forward_kinematics_work(a, bp, lengths, p, R, tol, max_iter, np.empty(FK_WORK))


@_jit
def forward_kinematics_work(a, bp, lengths, p, R, tol, max_iter, ws):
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
    p0[:] = p
    R0[:, :] = R
    cost = fk_residual_into(a, bp, lengths, p, R, f)
    it = 0
    for it in range(1, max_iter + 1):
        res = _absmax(f)
        if res <= tol:
            return res, it - 1, 0
        jacobian_into(a, bp, p, R, J, rr)
        if not lu_solve_into(J, f, delta, W, piv):
            break
        step = 1.0
        ok = False
        for _ in range(30):
            cost_new = _fk_try(a, bp, lengths, p, R, step, delta, p_new, R_new, E, f_new, w)
            if cost_new < cost or cost_new == 0.0:
                ok = True
                break
            step *= 0.5
        if not ok:
            break
        p[:] = p_new
        R[:, :] = R_new
        f[:] = f_new
        cost = cost_new
    cost = fk_residual_into(a, bp, lengths, p, R, f)
    if not np.isfinite(cost):
        p[:] = p0
        R[:, :] = R0
        cost = fk_residual_into(a, bp, lengths, p, R, f)
    lam = 1e-3
    k = 0
    for k in range(1, 20 * max_iter + 1):
        res = _absmax(f)
        if res <= tol:
            return res, it + k - 1, 0
        jacobian_into(a, bp, p, R, J, rr)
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
        A[:, :] = JtJ
        for i in range(6):
            A[i, i] += lam * (JtJ[i, i] + 1e-12)
        solved = lu_solve_into(A, g, delta, W, piv)
        cost_new = np.inf
        if solved:
            cost_new = _fk_try(a, bp, lengths, p, R, 1.0, delta, p_new, R_new, E, f_new, w)
        if solved and np.isfinite(cost_new) and cost_new < cost:
            p[:] = p_new
            R[:, :] = R_new
            f[:] = f_new
            cost = cost_new
            lam = max(lam / 10.0, 1e-12)
        else:
            lam *= 10.0
            if lam > 1e12:
                break
    return _absmax(f), it + k, 1


# ====================================================================== trajectories
@_jit
def planar_point_into(center, R, x, y, dx, dy, p, v):
    """``p = c + R [x, y, 0]``, ``v = R [ẋ, ẏ, 0]``: a point of a tilted planar path."""
    for i in range(3):
        p[i] = center[i] + (R[i, 0] * x + R[i, 1] * y)
        v[i] = R[i, 0] * dx + R[i, 1] * dy


# The built-in trajectories (``trajectories.py``) as plain numbers, so that a controller tick
# can evaluate its own ``p_d(t)``, ``ṗ_d(t)``: kind, period (the square: its edge time),
# size (radius, ``a`` or side), centre (3), tilt rotation (9, row by row).
TRAJ_NONE, TRAJ_CIRCLE, TRAJ_INFINITY, TRAJ_SQUARE = 0, 1, 2, 3
TRAJ_SIZE = 15


@_jit
def trajectory_at_into(code, t, p, v):
    """``p_d(t)``, ``ṗ_d(t)`` (3,) of a built-in trajectory ``code`` (``TRAJ_*`` layout),
    into ``p`` and ``v``. Times before 0 are held at 0; the paths repeat.

    The circle ``ρ(cos s, sin s)`` (Sec. VII-B) and the lemniscate of Gerono
    ``a(sin s, sin s cos s)`` (Sec. VII-C) with phase ``s = 2πt/period``; the square
    (Sec. VII-D) through its corners ``(±L/2, ±L/2)`` counter-clockwise from ``(+, +)``, one
    edge per edge time (at a corner, the velocity of the edge that starts there).
    """
    kind = code[0]
    center = code[3:6]
    R = _mat(code[6:15], 3, 3)
    t = max(t, 0.0)
    if kind == TRAJ_SQUARE:
        edge = code[1]
        h = code[2] / 2
        k = math.floor(t / edge)
        u = t / edge - k
        i = int(k) % 4
        j = (i + 1) % 4
        x0 = h if (i == 0 or i == 3) else -h
        y0 = h if i <= 1 else -h
        x1 = h if (j == 0 or j == 3) else -h
        y1 = h if j <= 1 else -h
        planar_point_into(center, R, x0 + u * (x1 - x0), y0 + u * (y1 - y0),
                          (x1 - x0) / edge, (y1 - y0) / edge, p, v)
        return
    w = 2 * math.pi / code[1]
    s = w * t
    size = code[2]
    c = math.cos(s)
    sn = math.sin(s)
    if kind == TRAJ_CIRCLE:
        x, y, dx, dy = size * c, size * sn, -size * sn, size * c
    else:
        x, y, dx, dy = size * sn, size * sn * c, size * c, size * math.cos(2 * s)
    planar_point_into(center, R, x, y, w * dx, w * dy, p, v)


@_jit
def trajectory_eval_into(code, ts, P, V):
    """:func:`trajectory_at_into` at every time of ``ts`` (n,), into rows of ``P``, ``V``."""
    for j in range(ts.shape[0]):
        trajectory_at_into(code, ts[j], P[j], V[j])


# ====================================================================== the QP (eq 20-24)
@_jit
def position_task_into(p, R, offset, pd, vd, gain, A2, alpha):
    """The position task (eq 20) of the point ``e'`` = ``offset`` with feedback.

    ``A2 = [I3, −[R e']×]`` (``v + ω × R e'``) and ``α = ṗ_d + K (p_d − (p + R e'))``.
    """
    for i in range(3):
        for j in range(6):
            A2[i, j] = 0.0
        A2[i, i] = 1.0
    e0 = R[0, 0] * offset[0] + R[0, 1] * offset[1] + R[0, 2] * offset[2]
    e1 = R[1, 0] * offset[0] + R[1, 1] * offset[1] + R[1, 2] * offset[2]
    e2 = R[2, 0] * offset[0] + R[2, 1] * offset[1] + R[2, 2] * offset[2]
    if offset[0] != 0.0 or offset[1] != 0.0 or offset[2] != 0.0:
        # −[e]× with e = R e'
        A2[0, 4] = e2
        A2[0, 5] = -e1
        A2[1, 3] = -e2
        A2[1, 5] = e0
        A2[2, 3] = e1
        A2[2, 4] = -e0
    alpha[0] = vd[0] + gain * (pd[0] - (p[0] + e0))
    alpha[1] = vd[1] + gain * (pd[1] - (p[1] + e1))
    alpha[2] = vd[2] + gain * (pd[2] - (p[2] + e2))


@_jit
def affine_limits_into(b0, S, r, b):
    """``b = b0 + S r``: every built-in limit of eq (22) is affine in the leg lengths."""
    k = b0.shape[0]
    for i in range(k):
        s = b0[i]
        for j in range(6):
            s += S[i, j] * r[j]
        b[i] = s


@_jit
def kkt_residuals_into(A1, A2, alpha, pref, B, b, L1, L2, pr, tau, lam1, lam2, mu, inv_rho,
                       out):
    """The seven KKT residuals of eq (24) (max-norms, order of ``qp.KKT_KEYS``); their max.

    ``inv_rho > 0`` checks the relaxed problem instead (``docs/paper-notes.md``, note 8):
    its task condition is ``α − A2 π̇ = λ2 / ρ`` in place of (24d). ``pref`` is the
    preferred pose rate ``π̇_r`` (note 9; zero for the paper's eq 23a): (24a) reads
    ``Λ1 (π̇ − π̇_r) − A1ᵀλ1 − A2ᵀλ2 = 0``.
    """
    m = A2.shape[0]
    k = B.shape[0]
    x = np.empty(6 + m + k)
    x[:6] = lam1
    x[6:6 + m] = lam2
    x[6 + m:] = mu
    return _kkt_state_into(A1, A2, alpha, pref, B, b, L1, L2, pr, tau, x, inv_rho, out)


@_jit
def _kkt_state_into(A1, A2, alpha, pref, B, b, L1, L2, pr, tau, x, inv_rho, out):
    """:func:`kkt_residuals_into` with the multipliers as one state ``x = [λ1, λ2, μ]``
    (indexed in place: slices of it would cost more than the arithmetic)."""
    m = A2.shape[0]
    k = B.shape[0]
    nf = 6 + m
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    r3 = 0.0
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += L1[i, j] * (pr[j] - pref[j]) - A1[j, i] * x[j]
        for j in range(m):
            s -= A2[j, i] * x[6 + j]
        r0 = max(r0, abs(s))
        s = x[i]
        for j in range(6):
            s += L2[i, j] * tau[j]
        for j in range(k):
            s += B[j, i] * x[nf + j]
        r1 = max(r1, abs(s))
        s = tau[i]
        for j in range(6):
            s -= A1[i, j] * pr[j]
        r2 = max(r2, abs(s))
    for i in range(m):
        s = alpha[i] - inv_rho * x[6 + i]
        for j in range(6):
            s -= A2[i, j] * pr[j]
        r3 = max(r3, abs(s))
    r4 = 0.0
    r5 = 0.0
    r6 = 0.0
    for i in range(k):
        s = -b[i]
        for j in range(6):
            s += B[i, j] * tau[j]
        mu = x[nf + i]
        r4 = max(r4, s)
        r5 = max(r5, -mu)
        r6 = max(r6, abs(mu * s))
    out[0] = r0
    out[1] = r1
    out[2] = r2
    out[3] = r3
    out[4] = r4
    out[5] = r5
    out[6] = r6
    return max(r0, r1, r2, r3, r4, r5, r6)


# ====================================================================== the network (eq 33)
@_jit
def network_constants_into(B, W2, n_free, MV, Gm22):
    """The parts of eq (40)'s ``M`` that do not change from tick to tick.

    ``V = [I; 0; B]`` (``n × 6``, ``n = n_free + k``) and ``Λ2`` are constant for a
    controller, so ``MV = V Λ2⁻¹ Vᵀ = Z2 Z2ᵀ`` (``Z2 = V W2ᵀ``, ``W2 = C2⁻¹`` the inverse of the
    Cholesky factor of ``Λ2``) and the block ``Gm22 = Z2ᵀ Z2`` (6, 6) of the Gram matrix are
    computed once (:func:`network_matrices_into` adds the per-tick ``U`` part).
    """
    k = B.shape[0]
    n = n_free + k
    Z2 = np.zeros((n, 6))
    for j in range(n):
        if j < 6:
            for q in range(6):
                Z2[j, q] = W2[q, j]
        elif j >= n_free:
            for q in range(6):
                s = 0.0
                for u in range(q + 1):  # W2 is lower triangular
                    s += W2[q, u] * B[j - n_free, u]
                Z2[j, q] = s
    for i in range(n):
        for j in range(i, n):
            s = 0.0
            if (i < 6 or i >= n_free) and (j < 6 or j >= n_free):
                for q in range(6):
                    s += Z2[i, q] * Z2[j, q]
            MV[i, j] = s
            MV[j, i] = s
    for u in range(6):
        for v in range(u, 6):
            s = 0.0
            for j in range(n):
                s += Z2[j, u] * Z2[j, v]
            Gm22[u, v] = s
            Gm22[v, u] = s


@_jit
def network_matrices_into(A1, A2, alpha, pref, b, W1, W2, MV, Gm22, M, c, G, Gm, work=None):
    """``M``, ``c`` of eq (40)/(45), ``G = Λ1⁻¹ Uᵀ`` (eq 26) and the Gram matrix ``Gm``.

    ``U = [A1; A2; 0]``, ``V = [I; 0; B]`` (``n × 6``, ``n = 6 + m + k``) and
    ``M = U Λ1⁻¹ Uᵀ + V Λ2⁻¹ Vᵀ = Z Zᵀ`` with ``Z = [U W1ᵀ, V W2ᵀ]``, where ``W = C⁻¹`` is
    the inverse of the Cholesky factor ``Λ = C Cᵀ`` (so ``Λ⁻¹ = Wᵀ W``), computed once per
    controller: every per-tick product is then a multiplication, no division. The constant
    ``V`` part ``MV`` and ``Gm22`` come from :func:`network_constants_into`; only the
    ``(6 + m)``-square block of ``U`` rows is formed here. ``M`` is symmetric by
    construction. ``Gm = Zᵀ Z`` (12, 12) has the same non-zero eigenvalues as ``M`` and is
    the smaller one when ``n > 12`` (:func:`euler_step_size`). With a preferred pose rate
    ``pref`` (note 9) the task rows of ``c`` gain ``U π̇_r``. ``work``: ``6 (6 + m)``
    floats of scratch (None: allocated).
    """
    m = A2.shape[0]
    k = b.shape[0]
    nf = 6 + m
    n = nf + k
    # Z1 = U W1ᵀ on the free rows (the μ rows of U are zero)
    Z1 = _mat(np.empty(nf * 6) if work is None else work[:nf * 6], nf, 6)
    for j in range(nf):
        for q in range(6):
            s = 0.0
            for u in range(q + 1):  # W1 is lower triangular
                s += W1[q, u] * (A1[j, u] if j < 6 else A2[j - 6, u])
            Z1[j, q] = s
    for i in range(n):
        for j in range(n):
            M[i, j] = MV[i, j]
    for i in range(nf):
        for j in range(i, nf):
            s = 0.0
            for q in range(6):
                s += Z1[i, q] * Z1[j, q]
            M[i, j] += s
            if j != i:
                M[j, i] = M[i, j]
    # G = Λ1⁻¹ Uᵀ = W1ᵀ Z1ᵀ (zero on the μ columns)
    for q in range(6):
        for j in range(n):
            s = 0.0
            if j < nf:
                for u in range(q, 6):
                    s += W1[u, q] * Z1[j, u]
            G[q, j] = s
    # Gm = [[Z1ᵀZ1, Z1ᵀZ2], [Z2ᵀZ1, Z2ᵀZ2]]; Z1 and Z2 = V W2ᵀ share only the λ1 rows,
    # where Z2 = W2ᵀ
    for u in range(6):
        for v in range(u, 6):
            s11 = 0.0
            for j in range(nf):
                s11 += Z1[j, u] * Z1[j, v]
            Gm[u, v] = s11
            Gm[v, u] = s11
            Gm[6 + u, 6 + v] = Gm22[u, v]
            Gm[6 + v, 6 + u] = Gm22[u, v]
        for v in range(6):
            s12 = 0.0
            for j in range(6):
                s12 += Z1[j, u] * W2[v, j]
            Gm[u, 6 + v] = s12
            Gm[6 + v, u] = s12
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += A1[i, j] * pref[j]
        c[i] = s
    for i in range(m):
        s = -alpha[i]
        for j in range(6):
            s += A2[i, j] * pref[j]
        c[6 + i] = s
    for i in range(k):
        c[nf + i] = b[i]


@_jit
def _tridiagonalize(A, d, e, v, w):
    """Householder reduction of the symmetric ``A`` (overwritten) to tridiagonal ``(d, e)``;
    ``v``, ``w`` (n,) are scratch."""
    n = A.shape[0]
    for k in range(n - 2):
        alpha = 0.0
        for i in range(k + 1, n):
            alpha += A[i, k] * A[i, k]
        alpha = np.sqrt(alpha)
        if alpha == 0.0:
            continue
        if A[k + 1, k] > 0.0:
            alpha = -alpha
        # v = x − α e1 over rows k+1..n−1, H = I − 2 v vᵀ / vᵀv
        vv = 0.0
        for i in range(k + 1, n):
            v[i] = A[i, k]
        v[k + 1] -= alpha
        for i in range(k + 1, n):
            vv += v[i] * v[i]
        if vv == 0.0:
            continue
        # A ← H A H on the trailing block: w = A v · 2/vv, then A −= v zᵀ + z vᵀ
        for i in range(k + 1, n):
            s = 0.0
            for j in range(k + 1, n):
                s += A[i, j] * v[j]
            w[i] = 2.0 * s / vv
        vw = 0.0
        for i in range(k + 1, n):
            vw += v[i] * w[i]
        for i in range(k + 1, n):
            w[i] -= (vw / vv) * v[i]
        for i in range(k + 1, n):
            for j in range(k + 1, n):
                A[i, j] -= v[i] * w[j] + w[i] * v[j]
        A[k + 1, k] = alpha
        A[k, k + 1] = alpha
        for i in range(k + 2, n):
            A[i, k] = 0.0
            A[k, i] = 0.0
    for i in range(n):
        d[i] = A[i, i]
    for i in range(n - 1):
        e[i] = A[i + 1, i]


@_jit
def _count_below(d, e, x):
    """How many eigenvalues of the tridiagonal ``(d, e)`` are below ``x`` (Sturm, LDLᵀ)."""
    n = d.shape[0]
    count = 0
    q = d[0] - x
    if q < 0.0:
        count += 1
    for i in range(1, n):
        if q == 0.0:
            q = 1e-300
        q = d[i] - x - e[i - 1] * e[i - 1] / q
        if q < 0.0:
            count += 1
    return count


@_jit
def _newton_top(d, e, lam):
    """Newton on ``det(T − λI)`` from ``lam`` above the top eigenvalue of the tridiagonal
    ``T = (d, e)``. For a polynomial with real roots, Newton from above the largest root
    decreases monotonically to it, quadratically once close. Returns ``(λ, converged)``."""
    n = d.shape[0]
    for _ in range(60):
        # f'/f = Σ q_i'/q_i over the Sturm pivots q_i = d_i − λ − e²/q_{i−1}
        q = d[0] - lam
        dq = -1.0
        if q == 0.0:
            return lam, True
        ratio = dq / q
        for i in range(1, n):
            e2 = e[i - 1] * e[i - 1]
            qn = d[i] - lam - e2 / q
            dqn = -1.0 + e2 * dq / (q * q)
            q, dq = qn, dqn
            if q == 0.0:
                return lam, True
            ratio += dq / q
        step = 1.0 / ratio
        new = lam - step
        if not (new < lam):  # converged to round-off (or no progress)
            return lam, True
        lam = new
    return lam, False


@_jit
def _tridiagonal_top(d, e, guess, use_guess):
    """The top eigenvalue of the tridiagonal ``(d, e)``: Newton from above it (from just
    above ``guess`` when ``use_guess`` and that is above it, else from the Gershgorin
    bound), Sturm bisection if Newton stalls."""
    n = d.shape[0]
    lo = d[0]
    hi = d[0]
    for i in range(n):
        rad = 0.0
        if i > 0:
            rad += abs(e[i - 1])
        if i < n - 1:
            rad += abs(e[i])
        lo = min(lo, d[i] - rad)
        hi = max(hi, d[i] + rad)
    span = hi - lo
    hi += 1e-12 * span + 1e-300
    start = hi
    if use_guess:
        g = guess + 1e-6 * abs(guess)
        if g < hi and _count_below(d, e, g) == n:
            start = g
    lam, ok = _newton_top(d, e, start)
    if ok:
        return lam
    lo -= 1e-12 * span + 1e-300
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if _count_below(d, e, mid) == n:
            hi = mid
        else:
            lo = mid
    return hi


@_jit
def max_eigenvalue(A, scratch, guess=0.0, work=None):
    """``λ_max`` of the small symmetric ``A``: Householder tridiagonalisation, then Newton
    from above the top eigenvalue (warm-started just above ``guess`` when that is positive
    and above it, else from the Gershgorin bound), Sturm bisection if Newton stalls.
    ``scratch`` (n, n) is overwritten; ``work``: ``4n`` more floats of scratch (None:
    allocated).

    The same number as LAPACK's ``eigvalsh(A)[-1]`` to a few ulps (a test checks 1e-13),
    without its workspace queries and allocations, which dominate at this size.
    """
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            scratch[i, j] = A[i, j]
    wk = np.empty(4 * n) if work is None else work[:4 * n]
    d = wk[:n]
    e = wk[n:n + max(n - 1, 1)]
    e[:] = 0.0
    _tridiagonalize(scratch, d, e, wk[2 * n:3 * n], wk[3 * n:4 * n])
    return _tridiagonal_top(d, e, guess, guess > 0.0)


@_jit
def euler_step_size(M, Gm, guess, work=None):
    """``s = min(1, 1/λ_max(M))`` (why: the module docstring of ``solvers.dnn``), with
    ``λ_max`` from the smaller of ``M`` and its Gram matrix ``Gm``; ``guess`` (e.g. the
    previous tick's ``λ_max``, or 0) warm-starts :func:`max_eigenvalue`. Returns
    ``(s, λ_max)``. ``work``: ``d² + 4d`` floats of scratch, ``d = min(n, 12)`` (None:
    allocated)."""
    n = M.shape[0]
    A = M if n <= 12 else Gm
    d = A.shape[0]
    wk = np.empty(d * d + 4 * d) if work is None else work[:d * d + 4 * d]
    lmax = max_eigenvalue(A, _mat(wk[:d * d], d, d), guess, wk[d * d:])
    return min(1.0, 1.0 / lmax), lmax


# A controller's step bound: λ_max is bracketed in [θ, θ(1 + STEP_BRACKET)], θ the Rayleigh
# quotient of a power iteration carried from tick to tick (a lower bound), the upper end
# proven by a Cholesky factorisation of (θ(1 + STEP_BRACKET) I − A). The step is then at most
# 1e-4 shorter than 1/λ_max, which changes no rest point and the step count by nothing
# measurable, for a tenth of the cost of the eigenvalue itself.
STEP_BRACKET = 1e-4
POWER_STEPS = 2


@_jit
def _power_steps(A, v, n_steps, w):
    """``n_steps`` power iterations on the symmetric PSD ``A`` from ``v`` (in place, kept at
    unit length; ``w`` is scratch); returns the last Rayleigh quotient (``≤ λ_max``), 0 if
    ``Av = 0``."""
    d = A.shape[0]
    theta = 0.0
    for _ in range(n_steps):
        vv = 0.0
        for i in range(d):
            vv += v[i] * v[i]
        if not (vv > 0.0):
            for i in range(d):
                v[i] = 1.0
            vv = float(d)
        _matvec_into(A, v, w)
        vw = 0.0
        ww = 0.0
        for i in range(d):
            vw += v[i] * w[i]
            ww += w[i] * w[i]
        theta = vw / vv
        if not (ww > 0.0):
            return 0.0
        inv = 1.0 / np.sqrt(ww)
        for i in range(d):
            v[i] = w[i] * inv
    return theta


@_jit
def _above_spectrum(A, ub, T, L):
    """Whether ``ub I − A`` is positive definite, i.e. ``λ_max(A) < ub`` (Cholesky; ``T``,
    ``L`` are scratch of ``A``'s shape)."""
    d = A.shape[0]
    for i in range(d):
        for j in range(d):
            T[i, j] = -A[i, j]
        T[i, i] += ub
    return cholesky_into(T, L)


@_jit
def step_size_work(n):
    """Size of the float scratch of :func:`tick_step_size` for a state of size ``n``."""
    d = min(n, 12)
    return 3 * d * d + 5 * d


@_jit
def tick_step_size(M, Gm, dyn, work):
    """The Euler step of a controller tick, ``s = min(1, 1/ub)`` with ``ub ≥ λ_max(M)``
    within ``STEP_BRACKET`` (see there), warm from the power vector in ``dyn``; the exact
    :func:`euler_step_size` when the bracket fails (first tick, a jump of the spectrum).
    Stores ``ub`` in ``dyn[D_LMAX]``; returns ``(s, ub)``. ``work``: float scratch of
    :func:`step_size_work`."""
    n = M.shape[0]
    A = M if n <= 12 else Gm
    d = A.shape[0]
    v = dyn[D_VEC:D_VEC + d]
    ws = work[:d + 2 * d * d]
    w = ws[:d]
    if dyn[D_LMAX] > 0.0:
        theta = _power_steps(A, v, POWER_STEPS, w)
        ub = theta * (1.0 + STEP_BRACKET)
        if theta > 0.0 and _above_spectrum(A, ub, _mat(ws[d:d + d * d], d, d),
                                           _mat(ws[d + d * d:], d, d)):
            dyn[D_LMAX] = ub
            return min(1.0, 1.0 / ub), ub
    s, lmax = euler_step_size(M, Gm, dyn[D_LMAX], work[d + 2 * d * d:])
    _power_steps(A, v, 4, w)  # the vector for the next tick's bracket
    dyn[D_LMAX] = lmax
    return s, lmax


@_jit_inline
def _affine_into(M, x, c, i0, y):
    """``y_i = F(x)_i = c_i + Σ_j M_ij x_j`` for ``i ≥ i0`` (eq 40), for a symmetric ``M``
    (eq 40's ``M = Z Zᵀ`` is, by construction in :func:`network_matrices_into`).

    Column ``j`` of ``M`` is read as row ``j``, so the inner loop runs over independent
    sums and vectorises; each sum still adds the same terms in the same order (``j``
    ascending) as the row-by-row dot product, so the result is the same to the bit.
    """
    n = x.shape[0]
    for i in range(i0, n):
        y[i] = c[i]
    for j in range(n):
        xj = x[j]
        for i in range(i0, n):
            y[i] += M[j, i] * xj


@_jit
def projected_point_into(x, M, c, n_free, y):
    """``y = P_Ω(x − F(x))`` with ``F(x) = Mx + c`` (eq 40-41): the ``μ`` block clamped at
    zero. The network's rest points are the fixed points ``y = x`` (eq 43). ``M`` is
    symmetric (:func:`_affine_into`)."""
    n = x.shape[0]
    _affine_into(M, x, c, 0, y)
    for i in range(n):
        v = x[i] - y[i]
        if i >= n_free and v < 0.0:
            v = 0.0
        y[i] = v


@_jit
def network_derivative_into(x, M, c, n_free, eps, out):
    """``ẋ`` of eq (33a-c) / (43): ``(−x + P_Ω(x − Mx − c)) / ε``; ``n_free = 6 + m``."""
    projected_point_into(x, M, c, n_free, out)
    for i in range(x.shape[0]):
        out[i] = (out[i] - x[i]) / eps


@_jit
def euler_steps_into(x, M, c, n_free, s, n_steps, y):
    """``n_steps`` forward-Euler steps of eq (44) with step ``s`` in ``φ = t/ε``, in place.

    ``x ← x + s (P_Ω(x − Mx − c) − x)``: a convex combination for ``s ≤ 1``, so ``μ ≥ 0``
    is kept exactly. ``M`` is symmetric (:func:`_affine_into`); ``y`` is scratch of the
    state's size.
    """
    n = x.shape[0]
    for _ in range(n_steps):
        _affine_into(M, x, c, 0, y)
        for i in range(n):
            v = x[i] - y[i]  # P_Ω(x − F(x)), fused with the step
            if i >= n_free and v < 0.0:
                v = 0.0
            x[i] += s * (v - x[i])


@_jit
def _matvec_into(A, x, out, scale=1.0):
    """``out = scale · A x`` for a small dense ``A`` (``out`` not ``x``).

    Accumulated column by column: the inner loop runs over independent sums, each adding
    the same terms in the same order as a row's dot product (so the same bits), and
    vectorises."""
    r = A.shape[0]
    for i in range(r):
        out[i] = 0.0
    for j in range(A.shape[1]):
        xj = x[j]
        for i in range(r):
            out[i] += A[i, j] * xj
    if scale != 1.0:
        for i in range(r):
            out[i] *= scale


@_jit
def network_output_into(x, G, A1, pref, pr, tau):
    """``π̇ = G x + π̇_r`` (eq 26; ``π̇_r = pref`` of note 9, zero for eq 23a) and
    ``τ = A1 π̇`` (eq 33d)."""
    _matvec_into(G, x, pr)
    for i in range(6):
        pr[i] += pref[i]
    _matvec_into(A1, pr, tau)


@_jit
def _pattern_into(x, M, c, n_free, pattern, y):
    """Which ``μ`` the projection passes: ``(x − F(x))_i > 0`` for ``i ≥ n_free`` (``y``:
    scratch of the state's size)."""
    n = x.shape[0]
    _affine_into(M, x, c, n_free, y)
    for i in range(n_free, n):
        pattern[i - n_free] = (x[i] - y[i]) > 0.0


# The shift of the Tikhonov fallback of :func:`_solve_free` (relative to the largest
# diagonal): far above the Cholesky pivot threshold (_CHOL_REL_PIVOT), far below any
# eigenvalue that matters at the tolerances used (1e-9 relative).
SINGULAR_SHIFT = 1e-11


@_jit
def solve_free_work(n):
    """Size of the float scratch :func:`_solve_free` needs for a state of size ``n``."""
    return 2 * n * n + 6 * n


@_jit
def _solve_free(M, c, n, inW, y, work, refine=True):
    """``y_F = −M_FF⁻¹ c_F`` on the indices not in the working set ``inW``, ``y_W = 0``.
    ``work`` is float scratch of :func:`solve_free_work` ``(n)`` (no allocation per call);
    ``refine=False`` skips the iterative refinement (an active set's inner passes)."""
    idx = work[2 * n * n + 5 * n:2 * n * n + 6 * n].view(np.int64)
    nf = 0
    for i in range(n):
        if not inW[i]:
            idx[nf] = i
            nf += 1
    o = 0
    A = _mat(work[o:o + nf * nf], nf, nf)
    o += nf * nf
    L = _mat(work[o:o + nf * nf], nf, nf)
    o += nf * nf
    rhs = work[o:o + nf]
    o += nf
    sol = work[o:o + nf]
    o += nf
    res = work[o:o + nf]
    o += nf
    dx = work[o:o + nf]
    for a in range(nf):
        rhs[a] = -c[idx[a]]
        for q in range(nf):
            A[a, q] = M[idx[a], idx[q]]
    ok = cholesky_into(A, L)
    if not ok:
        # Singular (dependent rows: a leg bounded the same way twice, a locked leg's ±e_i),
        # or not positive definite (an inconsistent pattern, e.g. an infeasible task): the
        # Tikhonov solution (A + δI) sol = rhs with δ = SINGULAR_SHIFT · max|A_ii|, refined
        # against A itself, is a solution when one exists (solutions differ by null vectors
        # of M = Z Zᵀ, which the outputs of eq 26 do not see), for one more Cholesky; LAPACK's
        # lstsq took 20-50 µs a call. An inconsistent one fails the KKT check after.
        dmax = 0.0
        for a in range(nf):
            dmax = max(dmax, abs(A[a, a]))
            res[a] = A[a, a]
        for a in range(nf):
            A[a, a] += SINGULAR_SHIFT * dmax + 1e-300
        ok = cholesky_into(A, L)
        for a in range(nf):
            A[a, a] = res[a]
    if ok:
        cho_solve_into(L, rhs, sol)
        # two steps of iterative refinement: the relaxed system's condition number is
        # ~ρ λ_max (note 8), and each step wins back about that factor of the round-off
        for _ in range(2 if refine else 0):
            for a in range(nf):
                acc = rhs[a]
                for q in range(nf):
                    acc -= A[a, q] * sol[q]
                res[a] = acc
            cho_solve_into(L, res, dx)
            for a in range(nf):
                sol[a] += dx[a]
    else:
        sol[:] = np.linalg.lstsq(A, rhs)[0]
    for i in range(n):
        y[i] = 0.0
    for a in range(nf):
        y[idx[a]] = sol[a]


# After a polish fails with some μ negative, at most this many more polishes, each with
# those μ clamped too (active-set steps), before the dynamics go on.
POLISH_DROPS = 3


@_jit
def _opposite_columns(M, i, j):
    """Whether columns ``i`` and ``j`` of ``M`` are exact opposites (``M (e_i + e_j) = 0``)."""
    for q in range(M.shape[0]):
        if M[q, i] != -M[q, j]:
            return False
    return True


@_jit
def polish_into(x, M, c, n_free, out, clamped, work):
    """The rest point of eq (43) that keeps the current clamping pattern of ``x`` (note 7).

    With ``S`` = the free block plus the ``μ`` entries the projection does not clamp, a
    rest point with that pattern has ``x_S`` solving ``M_SS x_S = −c_S`` and ``x_i = 0``
    elsewhere (eq 34-36), solved by :func:`_solve_free` (Cholesky; least squares when
    redundant limits make it singular). ``μ`` is kept in ``Ω`` (eq 41). ``M`` is symmetric
    (:func:`_affine_into`); ``clamped`` (n, bool) and ``work`` (:func:`solve_free_work`)
    are scratch.
    """
    n = x.shape[0]
    for i in range(n_free):
        clamped[i] = False
    _affine_into(M, x, c, n_free, out)  # out: scratch until the solve below
    for i in range(n_free, n):
        clamped[i] = not (x[i] - out[i] > 0.0)
    return polish_pattern_into(M, c, n_free, out, clamped, work)


@_jit
def polish_pattern_into(M, c, n_free, out, clamped, work):
    """:func:`polish_into` for a given pattern (``clamped``). The ``μ`` that come out
    negative are clamped to 0 and marked in ``clamped`` (the pattern of the answer); returns
    how many."""
    n = out.shape[0]
    _solve_free(M, c, n, clamped, out, work)
    for i in range(n_free, n):
        if out[i] < 0.0 and not clamped[i]:
            # A locked leg's two rows (B_j = −B_i, both passed): M e_i = −M e_j, so the rest
            # points of this pattern differ by t (e_i + e_j), which the outputs of eq (26)
            # do not see. The least-squares one may split the pair across 0; the one with
            # both ≥ 0 keeps the pattern, where clamping one of them alone would not.
            for j in range(n_free, n):
                if j != i and not clamped[j] and _opposite_columns(M, i, j):
                    t = -min(out[i], out[j])
                    out[i] += t
                    out[j] += t
                    break
    dropped = 0
    for i in range(n_free, n):
        if out[i] < 0.0:
            out[i] = 0.0
            clamped[i] = True
            dropped += 1
    return dropped


@_jit
def state_kkt(x, M, c, G, A1, A2, alpha, pref, B, b, L1, L2, n_free, inv_rho, pr, tau, kkt):
    """KKT residuals (eq 24) of the network's outputs at state ``x``; returns their max
    (for the relaxed problem, ``inv_rho > 0``, relative to ``max(1, ‖x‖∞)``)."""
    network_output_into(x, G, A1, pref, pr, tau)
    res = _kkt_state_into(A1, A2, alpha, pref, B, b, L1, L2, pr, tau, x, inv_rho, kkt)
    if inv_rho > 0.0:
        # The relaxed problem's multipliers are ρ × the task residual (1e5 at ρ = 1e6 and a
        # task 0.1 m/s out of reach), so its residuals are measured relative to them.
        scale = 1.0
        for i in range(x.shape[0]):
            scale = max(scale, abs(x[i]))
        res /= scale
    return res


@_jit
def memo_size(n, n_free):
    """Size of the bool ``memo`` that makes :func:`equilibrium_into` resumable."""
    return 2 + 3 * (n - n_free) + n


@_jit
def equilibrium_work(n, n_free):
    """Size of the float scratch of :func:`equilibrium_into` (its flags, when it is given
    no ``memo``, are a bool view of the last floats)."""
    return 2 * n + solve_free_work(n) + (memo_size(n, n_free) + 7) // 8


@_jit
def equilibrium_into(x, M, c, G, A1, A2, alpha, pref, B, b, L1, L2, n_free, s, tol, max_iter,
                     check_every, polish, pr, tau, kkt, inv_rho=0.0, memo=None, work=None):
    """Run the network from ``x`` (in place) until its KKT residual is ``≤ tol``.

    Every ``check_every`` Euler steps the residual is checked. With ``polish``, whenever
    the clamping pattern has stayed the same across one such block, the rest point with
    that pattern is solved for (:func:`polish_into`) and accepted only if it meets ``tol``:
    an equilibrium of eq (33), found early (note 7). Returns ``(iterations, residual)``;
    never more than ``max_iter`` steps.

    ``memo`` (bool, :func:`memo_size`; its first two entries False for a fresh start) keeps
    what the polish remembers of the clamping patterns: a run stopped after ``max_iter``
    steps and called again with the same ``memo`` goes on exactly as one uninterrupted run.
    ``work``: float scratch of :func:`equilibrium_work` (None: allocated).
    """
    n = x.shape[0]
    k = n - n_free
    nsw = solve_free_work(n)
    wk = np.empty(equilibrium_work(n, n_free)) if work is None else work
    y = wk[:n]
    xp = wk[n:2 * n]
    solve_work = wk[2 * n:2 * n + nsw]
    if memo is None:
        flags = wk[2 * n + nsw:equilibrium_work(n, n_free)].view(np.bool_)[:memo_size(n, n_free)]
        flags[:] = False
    else:
        flags = memo
    pat = flags[2:2 + k]
    last = flags[2 + k:2 + 2 * k]
    tried = flags[2 + 2 * k:2 + 3 * k]
    clamped = flags[2 + 3 * k:]
    have_last = flags[0]
    have_tried = flags[1]
    it = 0
    res = state_kkt(x, M, c, G, A1, A2, alpha, pref, B, b, L1, L2, n_free, inv_rho, pr, tau, kkt)
    while res > tol and it < max_iter:
        if polish:
            _pattern_into(x, M, c, n_free, pat, y)
            same_last = have_last
            if have_last:
                for i in range(k):
                    if pat[i] != last[i]:
                        same_last = False
                        break
            same_tried = have_tried
            if have_tried:
                for i in range(k):
                    if pat[i] != tried[i]:
                        same_tried = False
                        break
            if same_last and not same_tried:
                tried[:] = pat
                have_tried = True
                dropped = polish_into(x, M, c, n_free, xp, clamped, solve_work)
                rp = state_kkt(xp, M, c, G, A1, A2, alpha, pref, B, b, L1, L2, n_free, inv_rho, pr,
                               tau, kkt)
                for _ in range(POLISH_DROPS):
                    if rp <= tol or dropped == 0:
                        break
                    # μ that came out negative: not the final pattern yet; the rest point
                    # with them clamped too (one active-set step), before more dynamics
                    dropped = polish_pattern_into(M, c, n_free, xp, clamped, solve_work)
                    rp = state_kkt(xp, M, c, G, A1, A2, alpha, pref, B, b, L1, L2, n_free,
                                   inv_rho, pr, tau, kkt)
                if rp <= tol:
                    x[:] = xp
                    flags[0] = have_last
                    flags[1] = have_tried
                    return it, rp
            last[:] = pat
            have_last = True
        nst = min(check_every, max_iter - it)
        euler_steps_into(x, M, c, n_free, s, nst, y)
        it += nst
        res = state_kkt(x, M, c, G, A1, A2, alpha, pref, B, b, L1, L2, n_free, inv_rho, pr,
                        tau, kkt)
    flags[0] = have_last
    flags[1] = have_tried
    # pr, tau, kkt hold the outputs of the final x
    return it, res


# ====================================================================== pinv baseline
@_jit
def pinv_into(A1, A2, alpha, pref, L1, L2, pr, tau, lam1, lam2):
    """The limit-free weighted minimum-norm solution (Table I's baseline).

    ``W = Λ1 + A1ᵀ Λ2 A1``, ``π̇ = W⁻¹A2ᵀ (A2 W⁻¹ A2ᵀ)⁻¹ α``, ``λ1 = −Λ2 τ`` (eq 24b, μ = 0);
    with a preferred rate ``π̇_r`` (note 9), ``π̇ = u + W⁻¹A2ᵀλ2``, ``u = W⁻¹Λ1π̇_r``,
    ``(A2 W⁻¹ A2ᵀ) λ2 = α − A2 u``.
    Returns False when ``W`` or ``A2 W⁻¹ A2ᵀ`` is not positive definite.
    """
    m = A2.shape[0]
    W = np.empty((6, 6))
    for i in range(6):
        for j in range(6):
            s = L1[i, j]
            for q in range(6):
                for u in range(6):
                    s += A1[q, i] * L2[q, u] * A1[u, j]
            W[i, j] = s
    Lw = np.empty((6, 6))
    if not cholesky_into(W, Lw):
        return False
    WA = np.empty((6, m))
    col = np.empty(6)
    for j in range(m):
        for q in range(6):
            col[q] = A2[j, q]
        cho_solve_into(Lw, col, col)
        for q in range(6):
            WA[q, j] = col[q]
    S = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            s = 0.0
            for q in range(6):
                s += A2[i, q] * WA[q, j]
            S[i, j] = s
    Ls = np.empty((m, m))
    if not cholesky_into(S, Ls):
        return False
    u = np.empty(6)
    _matvec_into(L1, pref, u)
    cho_solve_into(Lw, u, u)
    rhs = np.empty(m)
    for i in range(m):
        acc = alpha[i]
        for q in range(6):
            acc -= A2[i, q] * u[q]
        rhs[i] = acc
    cho_solve_into(Ls, rhs, lam2)
    _matvec_into(WA, lam2, pr)
    for i in range(6):
        pr[i] += u[i]
    _matvec_into(A1, pr, tau)
    _matvec_into(L2, tau, lam1, -1.0)
    return True


# ====================================================================== one controller tick
TICK_OPTIMAL = 0
TICK_RELAXED = 1
TICK_MAX_ITER = 2
# fopt, iopt, dyn, out: the small option and state vectors of a controller tick
F_GAIN, F_TOL, F_RHO, F_COND, F_ORIENT = 0, 1, 2, 3, 4
F_SIZE = 5
I_MAX_ITER, I_CHECK, I_POLISH, I_DETECT, I_PROBE = 0, 1, 2, 3, 4
I_SIZE = 5
# dyn: the step bound (an upper bound of λ_max of M), whether the last tick was relaxed,
# the last extreme eigenvalues of JᵀJ (warm starts of cond(J)), whether the limits changed
# since the last tick (a fault: the next tick takes the certificate first), the power vector
D_LMAX, D_RELAXED, D_CMAX, D_CMIN, D_LIMITS, D_VEC = 0, 1, 2, 3, 4, 5
D_SIZE = D_VEC + 12
O_ITER, O_KKT, O_CLIP, O_STATUS, O_TASK, O_COND = 0, 1, 2, 3, 4, 5
O_SIZE = 6


@_jit
def _condition_warm(J, guess_max, guess_min, work=None):
    """``(cond₂(J), λ_max(JᵀJ), λ_min(JᵀJ))``: one tridiagonalisation of ``JᵀJ``, then the
    top of ``T`` and of ``−T`` by :func:`_tridiagonal_top`, each warm from its guess when
    ``> 0``. Squaring costs precision only near singularity (relative error ~1e-16·cond² in
    σ_min²), which is enough to compare with thresholds of 1e6 or so; ``inf`` for a
    singular ``J``. ``work``: 59 floats of scratch (None: allocated)."""
    if work is None:
        ws = np.zeros(59)
    else:
        ws = work[:59]
        ws[:] = 0.0
    A = _mat(ws[0:36], 6, 6)
    d = ws[36:42]
    e = ws[42:47]
    for i in range(6):
        for j in range(i, 6):
            s = 0.0
            for q in range(6):
                s += J[q, i] * J[q, j]
            A[i, j] = s
            A[j, i] = s
    _tridiagonalize(A, d, e, ws[47:53], ws[53:59])
    lmax = _tridiagonal_top(d, e, guess_max, guess_max > 0.0)
    for i in range(6):
        d[i] = -d[i]
    lmin = -_tridiagonal_top(d, e, -guess_min, guess_min > 0.0)
    if not (lmin > 0.0):
        return np.inf, lmax, lmin
    return np.sqrt(lmax / lmin), lmax, lmin


@_jit
def jacobian_condition(J):
    """``cond₂(J) = σ_max/σ_min`` from the extreme eigenvalues of ``JᵀJ``
    (:func:`_condition_warm`)."""
    return _condition_warm(J, 0.0, 0.0)[0]


@_jit
def _relax_diagonal(M, m, delta):
    for i in range(6, 6 + m):
        M[i, i] += delta


@_jit
def _task_residual(A2, alpha, pr):
    s2 = 0.0
    for i in range(A2.shape[0]):
        s = alpha[i]
        for j in range(6):
            s -= A2[i, j] * pr[j]
        s2 += s * s
    return np.sqrt(s2)


# Feasibility test: the relaxed optimum's task residual is |λ2|/ρ. If eq (23) is feasible it
# shrinks like 1/ρ (its multipliers stay put); if not, it tends to the smallest residual the
# limits allow. So the relaxed QP is solved at ρ and at ρ/10: the task is infeasible when the
# residual at ρ/10 is less than RHO_RATIO times the one at ρ (it would be 10 if feasible).
RHO_RATIO = 3.0
# With ρ large the relaxed dual is ill-conditioned (its slow mode has rate ~1/ρ): the pure
# dynamics would need ~ρ steps. Its rest point is the minimiser of the network's Lyapunov
# function f(x) = ½xᵀMx + cᵀx over Ω (Theorem 2), which a primal active-set method on the
# bounds μ ≥ 0 finds in a few passes per change of the active set.
ACTIVE_SET_PASSES = 60
# The relaxed dual's condition number is ~ρ λ_max(M) ≥ 1e7 (more far from home, where J is
# worse conditioned), so its KKT residuals relative to its multipliers (~ρ × task residual)
# bottom out at 1e-10..3e-8 (measured on the infeasible and unreachable circles): it is
# accepted at this relative tolerance when the tick's own is tighter.
RELAXED_RTOL = 1e-7
# Far out of reach the relaxed multipliers grow with the task residual (1.6e8 for a 5 m
# circle), and the primal answer π̇ = G x recovered from them carries an absolute error of
# about ‖x‖∞ ε ‖G‖∞ in τ: the complementarity residual relative to ‖x‖∞ cannot go below
# that (measured 1.04e-7 where the bound is 1e-7 and daqp agrees). So a relaxed answer is
# held to max(tol, RELAXED_RTOL, RELAXED_ROUNDOFF ‖x‖∞ ε ‖G‖∞) (:func:`relaxed_tolerance`):
# on the paper's infeasible circle (‖x‖∞ ~ 1e5) that is RELAXED_RTOL still.
RELAXED_ROUNDOFF = 64.0
_EPS = 2.220446049250313e-16


@_jit
def relaxed_tolerance(x, G, tol):
    """The relative KKT tolerance a relaxed answer with dual state ``x`` is held to (see
    ``RELAXED_ROUNDOFF``)."""
    xm = 0.0
    for i in range(x.shape[0]):
        xm = max(xm, abs(x[i]))
    gm = 0.0
    for q in range(G.shape[0]):
        row = 0.0
        for j in range(G.shape[1]):
            row += abs(G[q, j])
        gm = max(gm, row)
    return max(tol, RELAXED_RTOL, RELAXED_ROUNDOFF * _EPS * xm * gm)


@_jit
def active_set_work(n):
    """Size of the float scratch of :func:`active_set_into` (its working set is a bool view
    of the last floats)."""
    return n + solve_free_work(n) + (n + 7) // 8


@_jit
def active_set_into(x, M, c, n_free, passes, work=None):
    """Minimise the Lyapunov function ``f(x) = ½xᵀMx + cᵀx`` of the network over
    ``Ω = {μ ≥ 0}`` (eq 41-45) from ``x`` (in place) by a primal active-set method: the
    free variables solve ``M_FF x_F = −c_F``; a ``μ`` that would turn negative stops the
    step (ratio test) and joins the working set; at a face's minimum the ``μ`` of the
    working set with the most negative ``F(x)_i`` leaves it. ``f`` never increases and ``x``
    stays in ``Ω``, as along the network's own trajectory. Returns the passes used
    (``passes`` at most). ``work``: float scratch of :func:`active_set_work` (None:
    allocated)."""
    n = x.shape[0]
    nsw = solve_free_work(n)
    wk = np.empty(active_set_work(n)) if work is None else work
    inW = wk[n + nsw:active_set_work(n)].view(np.bool_)[:n]
    inW[:] = False
    for i in range(n_free, n):
        if x[i] <= 0.0:
            x[i] = 0.0
            inW[i] = True
    y = wk[:n]
    work = wk[n:n + nsw]
    for it in range(passes):
        # the inner passes only pick the working set; the last one is solved refined below
        _solve_free(M, c, n, inW, y, work, False)
        step = 1.0
        block = -1
        for i in range(n_free, n):
            if not inW[i] and y[i] < 0.0:
                a = x[i] / (x[i] - y[i])
                if a < step:
                    step = a
                    block = i
        for i in range(n):
            x[i] += step * (y[i] - x[i])
        if block >= 0:
            x[block] = 0.0
            inW[block] = True
            continue
        worst = 0.0
        leave = -1
        for i in range(n_free, n):
            if inW[i]:
                g = c[i]
                for j in range(n):
                    g += M[i, j] * x[j]
                if g < worst:
                    worst = g
                    leave = i
        if leave < 0:
            # the optimal working set: its point once more, refined (note 8's conditioning)
            _solve_free(M, c, n, inW, x, work)
            for i in range(n_free, n):
                if x[i] < 0.0:
                    x[i] = 0.0
            return it + 1
        inW[leave] = False
    return passes


@_jit
def relaxed_equilibrium_work(n, n_free):
    """Size of the float scratch of :func:`relaxed_equilibrium_into`."""
    return n + max(active_set_work(n), RELAXED_PRIMAL_WORK, equilibrium_work(n, n_free))


@_jit
def relaxed_equilibrium_into(x_rel, M, c, G, J, A2, alpha, pref, B, b, L1, L2, lmax, rho, tol,
                             max_iter, check, polish, pr, tau_solver, kkt, work=None):
    """The relaxed QP (note 8) by the same network: ``M + ρ⁻¹ E_λ2`` (the task rows get a
    ``1/ρ`` diagonal; ``M`` is restored on return). Its rest point is found by
    :func:`active_set_into` (each pass counted as a step) and accepted if it meets ``tol``;
    else the dynamics go on with step ``1/(λ_max + ρ⁻¹)`` (an upper bound of the relaxed
    ``λ_max``) and the polish. The tolerance is :func:`relaxed_tolerance` of the answer.
    Returns ``(iterations, residual, tolerance)``. ``work``: float scratch of
    :func:`relaxed_equilibrium_work` (None: allocated)."""
    m = A2.shape[0]
    n_free = 6 + m
    n = x_rel.shape[0]
    inv_rho = 1.0 / rho
    wk = np.empty(relaxed_equilibrium_work(n, n_free)) if work is None else work
    xt = wk[:n]
    rest = wk[n:relaxed_equilibrium_work(n, n_free)]
    _relax_diagonal(M, m, inv_rho)
    xt[:] = x_rel
    used = active_set_into(xt, M, c, n_free, min(ACTIVE_SET_PASSES, max_iter), rest)
    res = state_kkt(xt, M, c, G, J, A2, alpha, pref, B, b, L1, L2, n_free, inv_rho, pr, tau_solver,
                    kkt)
    tol0 = tol
    tol = relaxed_tolerance(xt, G, tol0)
    if res > tol and used < max_iter:
        # a warm start whose free set is degenerate (two rows bounding one leg the same way)
        # can stall the active set: start it again from μ = 0, λ = 0
        xt[:] = 0.0
        used += active_set_into(xt, M, c, n_free, min(ACTIVE_SET_PASSES, max_iter - used),
                                rest)
        res = state_kkt(xt, M, c, G, J, A2, alpha, pref, B, b, L1, L2, n_free, inv_rho, pr,
                        tau_solver, kkt)
        tol = relaxed_tolerance(xt, G, tol0)
    if res <= tol or used >= max_iter:
        x_rel[:] = xt
        _relax_diagonal(M, m, -inv_rho)
        if res <= tol:
            relaxed_primal_into(xt, J, A2, alpha, pref, B, b, L1, L2, rho, n_free, pr,
                                tau_solver, rest)
        return used, res, tol
    sr = min(1.0, 1.0 / (lmax + inv_rho))
    it, res = equilibrium_into(x_rel, M, c, G, J, A2, alpha, pref, B, b, L1, L2, n_free, sr, tol,
                               max_iter - used, check, polish, pr, tau_solver, kkt, inv_rho,
                               None, rest)
    _relax_diagonal(M, m, -inv_rho)
    if res <= tol:
        relaxed_primal_into(x_rel, J, A2, alpha, pref, B, b, L1, L2, rho, n_free, pr,
                            tau_solver, rest)
    return used + it, res, tol


# A relaxed answer's primal, recomputed on its active set, replaces the one recovered from
# the multipliers when it keeps the limits to this (m/s; round-off of a 1 m/s rate) and
# moves τ by at most RELAXED_PRIMAL_MOVE relative (a sanity bound: the active set is the
# dual's, so the two agree but for the round-off being removed).
RELAXED_PRIMAL_SLACK = 1e-12
RELAXED_PRIMAL_MOVE = 1e-3
# its scratch: the system and its vectors for d = 6 + 6 active rows at most, then 12 pivots
RELAXED_PRIMAL_WORK = 2 * 12 * 12 + 4 * 12 + 12 + 12


@_jit
def relaxed_primal_into(x, A1, A2, alpha, pref, B, b, L1, L2, rho, n_free, pr, tau, work=None):
    """The primal of a relaxed rest point (note 8), solved on its active set.

    ``π̇ = G x`` recovered from multipliers of size ρ × the task residual carries an
    absolute error of about ``‖x‖∞ ε ‖G‖∞`` (``relaxed_tolerance``): 1e-6 m/s on a target
    metres out of reach. With the rows whose ``μ > 0`` held as equalities ``C π̇ = d``, the
    relaxed primal is the KKT system ``[H, Cᵀ; C, 0] [π̇; ν] = [g; d]``, ``H = Λ1 + A1ᵀΛ2A1 +
    ρA2ᵀA2``, ``g = Λ1π̇_r + ρA2ᵀα``, by LU with partial pivoting after scaling ``C`` and
    ``d`` by ``√max H_ii`` (unscaled, ``H ~ ρ`` against ``C ~ 1`` gives a condition number of
    3e14 on the 5 m circle; scaled, ≤ 4e7, and τ to 4e-13 m/s). ``pr``, ``tau`` are
    replaced when the answer keeps every limit (``RELAXED_PRIMAL_SLACK``) and agrees with
    them (``RELAXED_PRIMAL_MOVE``); a singular system (dependent active rows: a locked leg)
    keeps them. Returns whether it replaced. ``work``: ``RELAXED_PRIMAL_WORK`` floats of
    scratch (None: allocated)."""
    k = B.shape[0]
    na = 0
    for i in range(k):
        if x[n_free + i] > 0.0:
            na += 1
    if na > 6:
        return False
    d = 6 + na
    wk = np.empty(RELAXED_PRIMAL_WORK) if work is None else work
    ws = wk[:d * d * 2 + 4 * d + 12]
    Kk = _mat(ws[:d * d], d, d)
    Wk = _mat(ws[d * d:2 * d * d], d, d)
    rhs = ws[2 * d * d:2 * d * d + d]
    sol = ws[2 * d * d + d:2 * d * d + 2 * d]
    t_new = ws[2 * d * d + 2 * d:2 * d * d + 2 * d + 6]
    piv = wk[RELAXED_PRIMAL_WORK - 12:RELAXED_PRIMAL_WORK - 12 + d].view(np.int64)
    m = A2.shape[0]
    for i in range(6):
        for j in range(6):
            h = L1[i, j]
            for q in range(6):
                for u in range(6):
                    h += A1[q, i] * L2[q, u] * A1[u, j]
            for q in range(m):
                h += rho * A2[q, i] * A2[q, j]
            Kk[i, j] = h
        g = 0.0
        for j in range(6):
            g += L1[i, j] * pref[j]
        for q in range(m):
            g += rho * A2[q, i] * alpha[q]
        rhs[i] = g
    hmax = 0.0
    for i in range(6):
        hmax = max(hmax, abs(Kk[i, i]))
    sc = np.sqrt(hmax)
    r = 6
    for i in range(k):
        if x[n_free + i] > 0.0:
            for j in range(6):
                cj = 0.0
                for q in range(6):
                    cj += B[i, q] * A1[q, j]
                Kk[r, j] = sc * cj
                Kk[j, r] = sc * cj
            for j in range(6, d):
                Kk[r, j] = 0.0
            rhs[r] = sc * b[i]
            r += 1
    if not lu_solve_into(Kk, rhs, sol, Wk, piv):
        return False
    move = 0.0
    scale = 1.0
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += A1[i, j] * sol[j]
        t_new[i] = s
        move = max(move, abs(s - tau[i]))
        scale = max(scale, abs(tau[i]))
    if not (move <= RELAXED_PRIMAL_MOVE * scale):
        return False
    for i in range(k):
        s = -b[i]
        for j in range(6):
            s += B[i, j] * t_new[j]
        if not (s <= RELAXED_PRIMAL_SLACK):
            return False
    for i in range(6):
        pr[i] = sol[i]
        tau[i] = t_new[i]
    return True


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
CERT_WORK = 162  # its scratch: 150 floats, 6 pivots, 6 generator lengths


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
    piv = ws[150:156].view(np.int64)
    lo = ws[0:6]
    hi = ws[6:12]
    JT = _mat(ws[12:48], 6, 6)
    W = _mat(ws[48:84], 6, 6)
    T = _mat(ws[84:102], 3, 6)
    Gs = _mat(ws[102:120], 6, 3)
    rhs = ws[120:126]
    col = ws[126:132]
    q = ws[132:135]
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
    glen = ws[156:162]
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


@_jit
def network_solve_work(n, n_free):
    """Size of the float scratch of :func:`network_solve`."""
    return 2 * n + (memo_size(n, n_free) + 7) // 8 + max(
        equilibrium_work(n, n_free), relaxed_equilibrium_work(n, n_free), CERT_WORK)


@_jit
def network_solve(x, x_rel, dyn, M, c, G, J, A2, alpha, pref, B, b, rowleg, L1, L2, s, lmax, fopt,
                  iopt, pr, tau_solver, kkt, out, work):
    """Solve one instant's QP with the network, degrading gracefully when it is infeasible.

    When every limit is a per-leg box, :func:`box_task_certificate` decides feasibility
    exactly: after a relaxed tick or a change of the limits (``dyn[D_LIMITS]``, set by a
    fault), at once; otherwise once the first ``iopt[I_PROBE]`` Euler steps have not solved
    the tick. A task it proves infeasible is solved relaxed at once,
    with no detection steps. Otherwise (and when it does not apply): the network of eq (33)
    runs from the warm state (``x``, or the relaxed state ``x_rel``
    after a relaxed tick). If it has not met the tolerance within ``iopt[I_DETECT]`` Euler
    steps (``iopt[I_PROBE]`` after a relaxed tick), the relaxed problem (note 8 of
    ``docs/paper-notes.md``: eq 23 plus ``½ρ‖A2π̇ − α‖²``) is solved by the same network at
    ``ρ/10`` and at ``ρ``: if its task residual does not shrink like ``1/ρ`` the task is
    infeasible and the tick is ``"relaxed"`` (the ``ρ`` answer); otherwise eq (23) is feasible
    and its network goes on with the steps left. After a relaxed tick the verdict stands
    (one relaxed solve at ``ρ``) until the probe meets eq (23) again. Writes ``out``:
    iterations, KKT residual, status (``TICK_*``), task residual ``‖A2π̇ − α‖``. Never more than
    ``iopt[I_MAX_ITER]`` steps in all (relaxed passes counted as steps); ``pr``,
    ``tau_solver`` are the outputs of the answer reported (the relaxed one when out of steps:
    it keeps every limit). ``work``: float scratch of :func:`network_solve_work` (no tick,
    feasible or relaxed, allocates).
    """
    m = A2.shape[0]
    n_free = 6 + m
    n = x.shape[0]
    nb = (memo_size(n, n_free) + 7) // 8
    ew = work[2 * n + nb:network_solve_work(n, n_free)]
    tol = fopt[F_TOL]
    budget = iopt[I_MAX_ITER]
    check = iopt[I_CHECK]
    polish = iopt[I_POLISH] != 0
    rho = fopt[F_RHO]
    status = TICK_MAX_ITER
    if rho <= 0.0:
        it, res = equilibrium_into(x, M, c, G, J, A2, alpha, pref, B, b, L1, L2, n_free, s, tol,
                                   budget, check, polish, pr, tau_solver, kkt, 0.0, None, ew)
        if res <= tol:
            status = TICK_OPTIMAL
    else:
        relaxed_before = dyn[D_RELAXED] != 0.0
        xt = work[:n]
        xt[:] = x_rel if relaxed_before else x
        cert = CERT_UNKNOWN
        if relaxed_before or dyn[D_LIMITS] != 0.0:
            # after a relaxed tick, or when a fault has just changed the limits
            cert = box_task_certificate(J, A2, alpha, B, b, rowleg, ew)
        dyn[D_LIMITS] = 0.0
        if relaxed_before and cert == CERT_FEASIBLE:
            # back within reach: the full detection budget, from the last eq-(23) state
            # (the relaxed one carries multipliers of ρ × the residual it had)
            relaxed_before = False
            xt[:] = x
        it = 0
        res = np.inf
        memo = work[2 * n:2 * n + nb].view(np.bool_)[:memo_size(n, n_free)]
        memo[:] = False
        if cert != CERT_INFEASIBLE:
            first = min(iopt[I_PROBE] if relaxed_before else iopt[I_DETECT], budget)
            # On a tick not yet known to be infeasible the certificate is taken once the
            # probe's steps have not sufficed: an infeasible task then costs the probe, not
            # the detection budget. The run then resumes exactly where it stopped (memo).
            split = max(check, (iopt[I_PROBE] // check) * check)
            if not relaxed_before and cert == CERT_UNKNOWN and split < first:
                it, res = equilibrium_into(xt, M, c, G, J, A2, alpha, pref, B, b, L1, L2, n_free, s,
                                           tol, split, check, polish, pr, tau_solver, kkt,
                                           0.0, memo, ew)
                if res > tol:
                    cert = box_task_certificate(J, A2, alpha, B, b, rowleg, ew)
            if res > tol and cert != CERT_INFEASIBLE:
                it2, res = equilibrium_into(xt, M, c, G, J, A2, alpha, pref, B, b, L1, L2,
                                            n_free, s, tol, first - it, check, polish, pr,
                                            tau_solver, kkt, 0.0, memo, ew)
                it += it2
        if res <= tol:
            status = TICK_OPTIMAL
        elif cert == CERT_INFEASIBLE and it < budget:
            # proven infeasible: the relaxed QP at ρ, warm from the last relaxed state
            it_r, res, rtol = relaxed_equilibrium_into(x_rel, M, c, G, J, A2, alpha, pref, B, b, L1,
                                                       L2, lmax, rho, tol, budget - it, check,
                                                       polish, pr, tau_solver, kkt, ew)
            it += it_r
            status = TICK_RELAXED if res <= rtol else TICK_MAX_ITER
        elif it < budget:
            rtol_h = rtol = max(tol, RELAXED_RTOL)
            res_h = 0.0
            task_h = 0.0
            if not relaxed_before and cert != CERT_FEASIBLE:
                # the feasibility test, on the tick that meets the trouble; while relaxed the
                # verdict stands until the probe above meets eq (23) again. (A tick proven
                # feasible needs no test: the relaxed answer below is its fallback only.)
                xh = work[n:2 * n]
                xh[:] = x_rel
                it_h, res_h, rtol_h = relaxed_equilibrium_into(
                    xh, M, c, G, J, A2, alpha, pref, B, b, L1, L2, lmax, 0.1 * rho, tol,
                    budget - it, check, polish, pr, tau_solver, kkt, ew)
                task_h = _task_residual(A2, alpha, pr)
                it += it_h
            it_r, res_r, rtol = relaxed_equilibrium_into(x_rel, M, c, G, J, A2, alpha, pref, B,
                                                         b, L1, L2, lmax, rho, tol,
                                                         max(budget - it, 0), check, polish,
                                                         pr, tau_solver, kkt, ew)
            task_r = _task_residual(A2, alpha, pr)
            it += it_r
            if cert == CERT_FEASIBLE:
                infeasible = False
            elif relaxed_before:
                infeasible = res_r <= rtol and task_r > 0.0
            else:
                infeasible = res_h <= rtol_h and res_r <= rtol and task_r > 0.0 \
                    and task_h < RHO_RATIO * task_r
            if infeasible:
                status = TICK_RELAXED
                res = res_r
            elif it < budget:
                # proven feasible: resumed where it stopped; else its polish memory afresh
                if cert != CERT_FEASIBLE:
                    memo[:] = False
                it3, res = equilibrium_into(xt, M, c, G, J, A2, alpha, pref, B, b, L1, L2, n_free,
                                            s, tol, budget - it, check, polish, pr,
                                            tau_solver, kkt, 0.0, memo, ew)
                it += it3
                if res <= tol:
                    status = TICK_OPTIMAL
            if status == TICK_MAX_ITER:
                res = res_r
                # the safest answer at hand: the relaxed one keeps every limit
                relaxed_equilibrium_into(x_rel, M, c, G, J, A2, alpha, pref, B, b, L1, L2, lmax,
                                         rho, tol, 0, check, False, pr, tau_solver, kkt, ew)
        if status == TICK_OPTIMAL:
            dyn[D_RELAXED] = 0.0
            x[:] = xt
            x_rel[:] = xt
        elif status == TICK_RELAXED:
            dyn[D_RELAXED] = 1.0
        elif cert != CERT_INFEASIBLE:
            x[:] = xt  # out of steps: the next tick goes on from where this one stopped
    out[O_ITER] = it
    out[O_KKT] = res
    out[O_STATUS] = status
    out[O_TASK] = _task_residual(A2, alpha, pr)


@_jit
def clip_to_rows(tau_solver, B, b, rowleg, tau):
    """The command: ``τ`` clipped into the per-leg box that the box rows of ``B τ ≤ b``
    (rows ``±e_i``, marked by ``rowleg = ±(i + 1)``) give at this tick (speed, stroke,
    locked leg). Returns how far the solver's ``τ`` was outside it (0 if inside)."""
    clip = 0.0
    for i in range(6):
        lo = -np.inf
        hi = np.inf
        for q in range(B.shape[0]):
            g = int(rowleg[q])
            if g == i + 1:
                hi = min(hi, b[q])
            elif g == -(i + 1):
                lo = max(lo, -b[q])
        v = tau_solver[i]
        if not np.isfinite(v):
            v = 0.0
            clip = np.inf
        clip = max(clip, v - hi, lo - v)
        if v > hi:
            v = hi
        if v < lo:
            v = lo
        if lo > hi:  # contradictory rows (e.g. a margin wider than the stroke): stop
            v = 0.0
        tau[i] = v
    return clip


@_jit
def tick_work(n, n_free):
    """Size of the float scratch of :func:`controller_tick` (its steps use it in turn)."""
    return max(network_solve_work(n, n_free), 6 * n_free, step_size_work(n), 59)


@_jit
def controller_tick(a, bp, offset, Rref, L1, L2, W1, W2, MV, Gm22, B, b0, S, rowleg, fopt,
                    iopt, p, R, pd, vd, x, x_rel, dyn, J, r, A2, alpha, pref, b, M, c, G, Gm,
                    pr, tau_solver, tau, kkt, out, work):
    """One sampled tick of the network controller at the measured pose ``(p, R)``.

    Builds the QP of eq (23) (``A1`` by eq 19, the position task, the affine limits
    ``b = b0 + S r``), solves it with :func:`network_solve` from the warm states, records
    ``cond(J)``, and writes the solver's ``τ`` and the command: ``τ`` clipped into every box
    limit (:func:`clip_to_rows`). ``out`` receives iterations, KKT residual, clip, status,
    task residual and condition number (``O_*``). With ``fopt[F_ORIENT] > 0`` the
    objective prefers turning back to ``Rref`` (note 9; ``pref`` is its scratch).
    ``work``: float scratch of :func:`tick_work`; no tick allocates.
    """
    jacobian_into(a, bp, p, R, J, r)
    position_task_into(p, R, offset, pd, vd, fopt[F_GAIN], A2, alpha)
    preferred_rate_into(R, Rref, fopt[F_ORIENT], pref, work)
    affine_limits_into(b0, S, r, b)
    network_matrices_into(J, A2, alpha, pref, b, W1, W2, MV, Gm22, M, c, G, Gm, work)
    s, lmax = tick_step_size(M, Gm, dyn, work)
    network_solve(x, x_rel, dyn, M, c, G, J, A2, alpha, pref, B, b, rowleg, L1, L2, s, lmax, fopt,
                  iopt, pr, tau_solver, kkt, out, work)
    out[O_CLIP] = clip_to_rows(tau_solver, B, b, rowleg, tau)
    cond = 0.0
    if fopt[F_COND] > 0.0:
        cond, dyn[D_CMAX], dyn[D_CMIN] = _condition_warm(J, dyn[D_CMAX], dyn[D_CMIN], work)
    out[O_COND] = cond


@_jit
def plant_step(a, bp, stroke_lo, stroke_hi, r, tau, cap, dt, p, R, fk_tol, fk_iter, ws):
    """The kinematic plant: legs move by ``τ dt`` exactly, the pose follows by FK.

    ``cap`` (6,) is what each leg can do whatever it is sent (``|τ_i| ≤ cap_i``: 0 for a
    locked leg, a reduced speed for a slow one, ``inf`` when healthy). A length that
    overshoots the stroke by round-off only (1e-12 m, a command computed to end exactly on
    it) is put on it. Updates ``r``, ``p``, ``R`` in place. Returns a ``RUN_*`` status; on a
    failure nothing is changed. ``ws``: float scratch of ``PLANT_STEP_WORK``.
    """
    r_new = ws[0:6]
    for i in range(6):
        v = tau[i]
        if v > cap[i]:
            v = cap[i]
        elif v < -cap[i]:
            v = -cap[i]
        r_new[i] = r[i] + v * dt
        if r_new[i] < stroke_lo:
            if r_new[i] < stroke_lo - 1e-12:
                return RUN_STROKE
            r_new[i] = stroke_lo
        if r_new[i] > stroke_hi:
            if r_new[i] > stroke_hi + 1e-12:
                return RUN_STROKE
            r_new[i] = stroke_hi
    p_old = ws[6:9]
    R_old = _mat(ws[9:18], 3, 3)
    p_old[:] = p
    R_old[:, :] = R
    res, _, status = forward_kinematics_work(a, bp, r_new, p, R, fk_tol, fk_iter, ws[18:])
    if status != 0:
        p[:] = p_old
        R[:, :] = R_old
        return RUN_FK
    r[:] = r_new
    return RUN_OK


PLANT_STEP_WORK = 18 + FK_WORK

# Layout of a kinematic plant's buffer (``plants.kinematic``): base and platform points, leg
# lengths, leg caps, the pose (position, then the rotation row by row), stroke, FK tolerance,
# the scratch of a step.
PLANT_A, PLANT_BP, PLANT_R, PLANT_CAP, PLANT_P = 0, 18, 36, 42, 48
PLANT_LO, PLANT_HI, PLANT_TOL, PLANT_WORK = 60, 61, 62, 63
PLANT_SIZE = PLANT_WORK + PLANT_STEP_WORK
PLANT_FK_ITER = 50


@_jit
def plant_step_packed(ws, tau, dt, poses, j):
    """:func:`plant_step` on a plant buffer (layout ``PLANT_*``), in place; on success the
    new pose (position, then the rotation row by row) is also copied to ``poses[j]``."""
    status = plant_step(_mat(ws[PLANT_A:PLANT_A + 18], 6, 3),
                      _mat(ws[PLANT_BP:PLANT_BP + 18], 6, 3), ws[PLANT_LO], ws[PLANT_HI],
                      ws[PLANT_R:PLANT_R + 6], np.ascontiguousarray(tau),
                      ws[PLANT_CAP:PLANT_CAP + 6], dt, ws[PLANT_P:PLANT_P + 3],
                      _mat(ws[PLANT_P + 3:PLANT_P + 12], 3, 3), ws[PLANT_TOL],
                      PLANT_FK_ITER, ws[PLANT_WORK:])
    if status == RUN_OK:
        for i in range(12):
            poses[j, i] = ws[PLANT_P + i]
    return status


# ====================================================================== whole sampled loops
@_jit
def _apply_faults(i, fault_tick, fault_leg, fault_eta, speed_rows, b0, cap):
    """Faults due at tick ``i``: the leg's speed rows of ``b0`` become its new bound (0 when
    locked) for the controller, and the plant's ``cap`` likewise. Returns whether any was
    due."""
    due = False
    for f in range(fault_tick.shape[0]):
        if fault_tick[f] == i:
            leg = fault_leg[f]
            eta = fault_eta[f]
            cap[leg] = eta
            due = True
            for q in range(2):
                row = speed_rows[leg, q]
                if row >= 0:
                    b0[row] = eta
    return due


@_jit
def sampled_loop(a, bp, stroke_lo, stroke_hi, offset, Rref, L1, L2, W1, W2, B, b0, S, rowleg,
                 fopt, iopt, fault_tick, fault_leg, fault_eta, speed_rows, cap, dt, pd, vd, i0,
                 n_total, p, R, r, x, x_rel, dyn, rec_p, rec_R, rec_r, rec_tau,
                 rec_tau_solver, rec_x, rec_obj, rec_out, acc, record_series):
    """Run ticks ``i0 .. i0 + len(pd) − 1`` of a sampled run of one platform.

    ``pd``, ``vd`` are the trajectory's samples for these ticks (computed beforehand, in
    chunks); ``p``, ``R``, ``r``, ``x``, ``x_rel``, ``dyn``, ``b0``, ``cap`` (the plant's
    pose and lengths, the network states, the limits and leg caps as faults change them)
    are carried from chunk to chunk, in place. Faults (``fault_*``, one per entry) take
    effect at their tick. With ``record_series`` every tick is written to the ``rec_*``
    arrays (row = tick within the chunk; ``rec_out`` holds the ``O_*`` values); the running
    metrics are always accumulated in ``acc`` (``ACC_*``). The plant moves after every
    tick but the run's last (``n_total`` ticks in all).

    Returns ``(status, ticks_done)``: ``status`` a ``RUN_*`` code.
    """
    m = 3
    k = B.shape[0]
    n = 6 + m + k
    J = np.empty((6, 6))
    A2 = np.empty((m, 6))
    alpha = np.empty(m)
    pref = np.empty(6)
    b = np.empty(k)
    M = np.empty((n, n))
    c = np.empty(n)
    G = np.empty((6, n))
    Gm = np.empty((12, 12))
    MV = np.empty((n, n))
    Gm22 = np.empty((6, 6))
    network_constants_into(B, W2, 6 + m, MV, Gm22)
    pr = np.empty(6)
    tau_solver = np.empty(6)
    tau = np.empty(6)
    kkt = np.empty(7)
    rr = np.empty(6)
    out = np.empty(O_SIZE)
    work = np.empty(tick_work(n, 6 + m))
    plant_work = np.empty(PLANT_STEP_WORK)
    nt = pd.shape[0]
    for j in range(nt):
        i = i0 + j
        if _apply_faults(i, fault_tick, fault_leg, fault_eta, speed_rows, b0, cap):
            dyn[D_LIMITS] = 1.0
        controller_tick(a, bp, offset, Rref, L1, L2, W1, W2, MV, Gm22, B, b0, S, rowleg, fopt,
                        iopt, p, R, pd[j], vd[j], x, x_rel, dyn, J, rr, A2, alpha, pref, b, M,
                        c, G, Gm, pr, tau_solver, tau, kkt, out, work)
        obj = 0.0  # eq (23a), with the preferred rate of note 9 where there is one
        for q in range(6):
            for u in range(6):
                obj += 0.5 * (pr[q] - pref[q]) * L1[q, u] * (pr[u] - pref[u]) \
                    + 0.5 * tau_solver[q] * L2[q, u] * tau_solver[u]
        if record_series:
            rec_p[j] = p
            rec_R[j] = R
            rec_r[j] = r
            rec_tau[j] = tau
            rec_tau_solver[j] = tau_solver
            rec_x[j] = x_rel if out[O_STATUS] == TICK_RELAXED else x
            rec_obj[j] = obj
            rec_out[j] = out
        _accumulate(acc, i, dt, p, pd[j], tau, tau_solver, obj, out, fopt[F_COND], fopt[F_TOL])
        if i < n_total - 1:
            status = plant_step(a, bp, stroke_lo, stroke_hi, r, tau, cap, dt, p, R, 1e-12, 50,
                                plant_work)
            if status != RUN_OK:
                return status, j + 1
    return RUN_OK, nt


# Layout of the running metrics ``acc`` (one row per platform).
ACC_ERR_MAX = 0
ACC_ERR_SQ = 1
ACC_ERR_MAX_AFTER = 2
ACC_ERR_FINAL = 3
ACC_TAU_SOLVER_MAX = 4
ACC_TAU_SENT_MAX = 5
ACC_ENERGY = 6
ACC_OBJ_PREV = 7
ACC_CLIPPED = 8
ACC_CLIP_MAX = 9
ACC_KKT_MAX = 10
ACC_ITER_SUM = 11
ACC_ITER_MAX = 12
ACC_TICKS = 13
ACC_AFTER_ANY = 14
ACC_ERR_MAX_SETTLE = 15
ACC_RELAXED = 16
ACC_MAX_ITER_TICKS = 17
ACC_TASK_MAX = 18
ACC_COND_MAX = 19
ACC_SINGULAR = 20
ACC_SIZE = 24
TRANSIENT_S = 0.1  # metrics.TRANSIENT_S (kept equal by a test)
SETTLE_S = 0.3  # metrics.SETTLE_S (kept equal by a test)
CLIP_ROUNDOFF = 1e-12  # metrics.CLIP_ROUNDOFF
# Task residuals (m/s) below this are round-off of a met task (metrics.TASK_ROUNDOFF).
TASK_ROUNDOFF = 1e-9


@_jit
def _accumulate(acc, i, dt, p, pd, tau, tau_solver, obj, out, cond_threshold, tol):
    e0 = pd[0] - p[0]
    e1 = pd[1] - p[1]
    e2 = pd[2] - p[2]
    err = np.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    t = i * dt
    acc[ACC_ERR_MAX] = max(acc[ACC_ERR_MAX], err)
    acc[ACC_ERR_SQ] += err * err
    if t > TRANSIENT_S:
        acc[ACC_ERR_MAX_AFTER] = max(acc[ACC_ERR_MAX_AFTER], err)
        acc[ACC_AFTER_ANY] = 1.0
    if t > SETTLE_S:
        acc[ACC_ERR_MAX_SETTLE] = max(acc[ACC_ERR_MAX_SETTLE], err)
    acc[ACC_ERR_FINAL] = err
    for q in range(6):
        acc[ACC_TAU_SOLVER_MAX] = max(acc[ACC_TAU_SOLVER_MAX], abs(tau_solver[q]))
        acc[ACC_TAU_SENT_MAX] = max(acc[ACC_TAU_SENT_MAX], abs(tau[q]))
    if i > 0:
        acc[ACC_ENERGY] += 0.5 * dt * (acc[ACC_OBJ_PREV] + obj)
    acc[ACC_OBJ_PREV] = obj
    clip = out[O_CLIP]
    if clip > max(CLIP_ROUNDOFF, tol):
        acc[ACC_CLIPPED] += 1.0
    acc[ACC_CLIP_MAX] = max(acc[ACC_CLIP_MAX], max(clip, 0.0))
    acc[ACC_KKT_MAX] = max(acc[ACC_KKT_MAX], out[O_KKT])
    acc[ACC_ITER_SUM] += out[O_ITER]
    acc[ACC_ITER_MAX] = max(acc[ACC_ITER_MAX], out[O_ITER])
    acc[ACC_TICKS] += 1.0
    if out[O_STATUS] == TICK_RELAXED:
        acc[ACC_RELAXED] += 1.0
    elif out[O_STATUS] == TICK_MAX_ITER:
        acc[ACC_MAX_ITER_TICKS] += 1.0
    if out[O_STATUS] != TICK_OPTIMAL:
        acc[ACC_TASK_MAX] = max(acc[ACC_TASK_MAX], out[O_TASK])
    acc[ACC_COND_MAX] = max(acc[ACC_COND_MAX], out[O_COND])
    if cond_threshold > 0.0 and out[O_COND] > cond_threshold:
        acc[ACC_SINGULAR] += 1.0


@_pjit
def batch_loop(a, bp, stroke_lo, stroke_hi, offset, Rref, L1, L2, W1, W2, B, b0, S, rowleg,
               kk, fopt, iopt, fault_tick, fault_leg, fault_eta, speed_rows, cap, dt, pd, vd, i0,
               n_total, p, R, r, x, x_rel, dyn, alive, status, ticks_done, rec_p, rec_R,
               rec_r, rec_tau, rec_tau_solver, rec_x, rec_obj, rec_out, acc, record_series):
    """:func:`sampled_loop` for N platforms in lockstep, parallel over platforms.

    Every per-platform array has a leading axis N; limits are padded to the largest ``k``
    and ``kk[i]`` says how many rows platform ``i`` has (its state is ``6 + 3 + kk[i]``
    long); faults are padded with ``fault_tick = -1``. A platform whose run fails stops
    (``alive[i] = False``, ``status[i]``) and the others go on.
    """
    N = p.shape[0]
    for i in prange(N):
        if not alive[i]:
            continue
        k = kk[i]
        n = 9 + k
        # contiguous per-platform copies: one array type for the whole compiled chain
        xi = np.ascontiguousarray(x[i, :n])
        xri = np.ascontiguousarray(x_rel[i, :n])
        b0i = np.ascontiguousarray(b0[i, :k])
        rec_xi = np.ascontiguousarray(rec_x[i, :, :n])
        st, done = sampled_loop(
            np.ascontiguousarray(a[i]), np.ascontiguousarray(bp[i]), stroke_lo[i],
            stroke_hi[i], np.ascontiguousarray(offset[i]), np.ascontiguousarray(Rref[i]),
            np.ascontiguousarray(L1[i]),
            np.ascontiguousarray(L2[i]), np.ascontiguousarray(W1[i]),
            np.ascontiguousarray(W2[i]), np.ascontiguousarray(B[i, :k]), b0i,
            np.ascontiguousarray(S[i, :k]), np.ascontiguousarray(rowleg[i, :k]),
            np.ascontiguousarray(fopt[i]), np.ascontiguousarray(iopt[i]),
            np.ascontiguousarray(fault_tick[i]), np.ascontiguousarray(fault_leg[i]),
            np.ascontiguousarray(fault_eta[i]), np.ascontiguousarray(speed_rows[i]),
            cap[i], dt, np.ascontiguousarray(pd[i]), np.ascontiguousarray(vd[i]), i0, n_total,
            p[i], R[i], r[i], xi, xri, dyn[i], rec_p[i], rec_R[i], rec_r[i], rec_tau[i],
            rec_tau_solver[i], rec_xi, rec_obj[i], rec_out[i], acc[i], record_series)
        x[i, :n] = xi
        x_rel[i, :n] = xri
        b0[i, :k] = b0i
        if record_series:
            rec_x[i, :, :n] = rec_xi
        ticks_done[i] += done
        if st != RUN_OK:
            alive[i] = False
            status[i] = st


# ====================================================================== packed controller
# The controller's constants, warm states and scratch live in one float64 buffer ``ws`` whose
# layout is in the int64 array ``iw`` (built by ``controller.py``): one call per tick then
# unboxes six arguments instead of thirty-odd, which is most of a tick's Python overhead.
IW_K = 0
_SEGMENTS = ("a", "bp", "offset", "L1", "L2", "W1", "W2", "B", "b0", "S", "rowleg", "fopt",
             "x", "x_rel", "dyn", "J", "r", "A2", "alpha", "b", "M", "c", "G", "Gm", "pr",
             "tau_solver", "tau", "kkt", "out", "MV", "Gm22", "pin", "Rref", "pref", "traj",
             "work")
IW_IOPT = 1 + len(_SEGMENTS)
IW_SIZE = IW_IOPT + I_SIZE


def segment_shapes(k: int) -> dict[str, tuple[int, ...]]:
    """Shape of each segment of the packed buffer for ``k`` limit rows (m = 3)."""
    n = 9 + k
    return {"a": (6, 3), "bp": (6, 3), "offset": (3,), "L1": (6, 6), "L2": (6, 6),
            "W1": (6, 6), "W2": (6, 6), "B": (k, 6), "b0": (k,), "S": (k, 6),
            "rowleg": (k,), "fopt": (F_SIZE,), "x": (n,), "x_rel": (n,), "dyn": (D_SIZE,),
            "J": (6, 6), "r": (6,), "A2": (3, 6), "alpha": (3,), "b": (k,), "M": (n, n),
            "c": (n,), "G": (6, n), "Gm": (12, 12), "pr": (6,), "tau_solver": (6,),
            "tau": (6,), "kkt": (7,), "out": (O_SIZE,), "MV": (n, n), "Gm22": (6, 6),
            "pin": (18,), "Rref": (3, 3), "pref": (6,), "traj": (TRAJ_SIZE,),
            "work": (tick_work(n, 9),)}


@_jit
def _seg(ws, iw, j, size):
    o = iw[1 + j]
    return ws[o:o + size]


@_jit
def controller_tick_packed(ws, iw, t, p, R):
    """:func:`controller_tick` at time ``t`` on the packed buffer (results in its ``out``
    segment). The desired point ``p_d(t)``, ``ṗ_d(t)`` is the ``traj`` segment's
    (:func:`trajectory_at_into`), or, when that is ``TRAJ_NONE``, what the caller wrote
    into ``pin[12:18]``. Returns False for a non-finite measured pose (nothing is changed
    then)."""
    # Copies into the buffer: the compiled chain below then sees one array type whatever
    # the caller passes (read-only pose arrays, views), so it is compiled once.
    pin = _seg(ws, iw, 31, 18)
    pc = pin[0:3]
    Rc = _mat(pin[3:12], 3, 3)
    pdc = pin[12:15]
    vdc = pin[15:18]
    for i in range(3):
        if not np.isfinite(p[i]):
            return False
        for j in range(3):
            if not np.isfinite(R[i, j]):
                return False
    for i in range(3):
        pc[i] = p[i]
        for j in range(3):
            Rc[i, j] = R[i, j]
    traj = _seg(ws, iw, 34, TRAJ_SIZE)
    if traj[0] != TRAJ_NONE:
        trajectory_at_into(traj, t, pdc, vdc)
    k = iw[IW_K]
    n = 9 + k
    iopt = iw[IW_IOPT:IW_IOPT + I_SIZE]
    controller_tick(
        _mat(_seg(ws, iw, 0, 18), 6, 3), _mat(_seg(ws, iw, 1, 18), 6, 3),
        _seg(ws, iw, 2, 3), _mat(_seg(ws, iw, 32, 9), 3, 3),
        _mat(_seg(ws, iw, 3, 36), 6, 6),
        _mat(_seg(ws, iw, 4, 36), 6, 6), _mat(_seg(ws, iw, 5, 36), 6, 6),
        _mat(_seg(ws, iw, 6, 36), 6, 6), _mat(_seg(ws, iw, 29, n * n), n, n),
        _mat(_seg(ws, iw, 30, 36), 6, 6), _mat(_seg(ws, iw, 7, 6 * k), k, 6),
        _seg(ws, iw, 8, k), _mat(_seg(ws, iw, 9, 6 * k), k, 6), _seg(ws, iw, 10, k),
        _seg(ws, iw, 11, F_SIZE), np.ascontiguousarray(iopt), pc, Rc, pdc, vdc,
        _seg(ws, iw, 12, n), _seg(ws, iw, 13, n), _seg(ws, iw, 14, D_SIZE),
        _mat(_seg(ws, iw, 15, 36), 6, 6), _seg(ws, iw, 16, 6),
        _mat(_seg(ws, iw, 17, 18), 3, 6), _seg(ws, iw, 18, 3), _seg(ws, iw, 33, 6),
        _seg(ws, iw, 19, k),
        _mat(_seg(ws, iw, 20, n * n), n, n), _seg(ws, iw, 21, n),
        _mat(_seg(ws, iw, 22, 6 * n), 6, n), _mat(_seg(ws, iw, 23, 144), 12, 12),
        _seg(ws, iw, 24, 6), _seg(ws, iw, 25, 6), _seg(ws, iw, 26, 6), _seg(ws, iw, 27, 7),
        _seg(ws, iw, 28, O_SIZE), _seg(ws, iw, 35, tick_work(n, 9)))
    return True


@_jit
def assemble_packed(ws, iw, p, R, pd, vd):
    """Fill ``J`` (``A1``, eq 19), ``r``, ``A2``, ``α`` (eq 20), ``b`` (eq 22) and the
    preferred rate (note 9) of the packed buffer at the measured pose, for the solvers that
    are not the network."""
    k = iw[IW_K]
    fopt = _seg(ws, iw, 11, F_SIZE)
    J = _mat(_seg(ws, iw, 15, 36), 6, 6)
    r = _seg(ws, iw, 16, 6)
    jacobian_into(_mat(_seg(ws, iw, 0, 18), 6, 3), _mat(_seg(ws, iw, 1, 18), 6, 3),
                  p, R, J, r)
    position_task_into(p, R, _seg(ws, iw, 2, 3), pd, vd, fopt[F_GAIN],
                       _mat(_seg(ws, iw, 17, 18), 3, 6), _seg(ws, iw, 18, 3))
    affine_limits_into(_seg(ws, iw, 8, k), _mat(_seg(ws, iw, 9, 6 * k), k, 6), r,
                       _seg(ws, iw, 19, k))
    preferred_rate_into(R, _mat(_seg(ws, iw, 32, 9), 3, 3), fopt[F_ORIENT],
                        _seg(ws, iw, 33, 6))


# ====================================================================== analysis (issue 11)
# Sweeps of one-sided Jacobi at most; 6×6 matrices converge in 6-10 sweeps (quadratically
# once the columns are nearly orthogonal), so 60 is only a guard against a non-finite input.
_JACOBI_SWEEPS = 60
# Rotate a column pair while |cᵢ·cⱼ| > this × |cᵢ||cⱼ|: a few ulps, the accuracy of the dot
# products themselves.
_JACOBI_TOL = 4e-16
# A facet normal cᵢ × cⱼ shorter than this × |cᵢ||cⱼ| comes from (numerically) parallel
# generators; it is no facet's normal and is skipped.
_PARALLEL_REL = 1e-12
# Poses per block of the vectorised Jacobi SVD (64 measured fastest of 8-64).
_SV_BLOCK = 64


@_jit
def _singular_values_block(J, k0, m, W, nrm, out):
    """One-sided Jacobi (Hestenes) on the ``m ≤ _SV_BLOCK`` matrices ``J[k0:k0+m]`` at once.

    Plane rotations of column pairs until every pair is orthogonal; the column norms are
    then the singular values. The block is stored pose-innermost (``W[column, row, pose]``)
    and every rotation is applied to all its poses branch-free (a converged pair gets the
    identity), so the loops vectorise: about 6× the throughput of one matrix at a time.
    Accurate to a few ulps of ``σ_max``, like LAPACK.
    """
    n = 6
    bs = W.shape[2]
    for k in range(bs):
        for i in range(n):
            for j in range(n):
                W[j, i, k] = (J[k0 + k, i, j] if k < m else (1.0 if i == j else 0.0))
    ga = np.empty(bs)
    cc = np.empty(bs)
    ss = np.empty(bs)
    tol2 = _JACOBI_TOL * _JACOBI_TOL
    for _ in range(_JACOBI_SWEEPS):
        # squared column norms, recomputed each sweep and updated exactly by each rotation
        # (|w_p|² − t γ, |w_q|² + t γ) in between
        for j in range(n):
            for k in range(bs):
                nrm[j, k] = 0.0
            for i in range(n):
                for k in range(bs):
                    nrm[j, k] += W[j, i, k] * W[j, i, k]
        n_rot = 0
        for p in range(n - 1):
            for q in range(p + 1, n):
                for k in range(bs):
                    ga[k] = 0.0
                for i in range(n):
                    for k in range(bs):
                        ga[k] += W[p, i, k] * W[q, i, k]
                for k in range(bs):
                    al = nrm[p, k]
                    be = nrm[q, k]
                    g = ga[k]
                    rot = g * g > tol2 * (al * be)
                    n_rot += rot
                    zeta = (be - al) / (2.0 * (g if rot else 1.0))
                    t = 1.0 / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                    t = -t if zeta < 0.0 else t
                    t = t if rot else 0.0
                    c = 1.0 / np.sqrt(1.0 + t * t)
                    cc[k] = c
                    ss[k] = c * t
                    nrm[p, k] = al - t * g
                    nrm[q, k] = be + t * g
                for i in range(n):
                    for k in range(bs):
                        wp = W[p, i, k]
                        wq = W[q, i, k]
                        W[p, i, k] = cc[k] * wp - ss[k] * wq
                        W[q, i, k] = ss[k] * wp + cc[k] * wq
        if n_rot == 0:
            break
    for k in range(m):
        s = out[k0 + k]
        for j in range(n):
            acc = 0.0
            for i in range(n):
                acc += W[j, i, k] * W[j, i, k]
            s[j] = np.sqrt(acc)
        # insertion sort, descending
        for i in range(1, n):
            v = s[i]
            j = i - 1
            while j >= 0 and s[j] < v:
                s[j + 1] = s[j]
                j -= 1
            s[j + 1] = v


@_pjit
def singular_values_batch(J):
    """Singular values (N, 6), descending, of N matrices ``J`` (N, 6, 6), e.g. ``A1`` of
    eq (19) for the kinematic indices; parallel over blocks of poses."""
    N = J.shape[0]
    out = np.empty((N, 6))
    nb = (N + _SV_BLOCK - 1) // _SV_BLOCK
    for b in prange(nb):
        W = np.empty((6, 6, _SV_BLOCK))
        nrm = np.empty((6, _SV_BLOCK))
        k0 = b * _SV_BLOCK
        _singular_values_block(J, k0, min(_SV_BLOCK, N - k0), W, nrm, out)
    return out


@_jit
def speed_capability_into(J, R, offset, d, out, z3, A2, alpha, JT, W, piv, C, row):
    """Speed capability at one pose for ``η = 1`` (every answer scales with ``η``).

    Rotation free: the reachable end-effector velocities are the zonotope
    ``Z = C [−1, 1]⁶``, ``C = A2 A1⁻¹`` (eq 19 and the position task of eq 20,
    ``A2 = [I3, −[R e']×]``), found by solving ``A1ᵀ Cᵀ = A2ᵀ``. Its facet normals are
    ``n = cᵢ × cⱼ`` over the 15 generator pairs, at distance ``h(n)/|n|`` with the support
    ``h(n) = Σₖ |n·cₖ|``; pairs of parallel generators are skipped (their ``n`` is no
    facet's normal). Rotation held (``ω = 0``): ``|A1ᵥ v| ≤ 1`` with the translational
    block ``A1ᵥ`` (unit rows).

    ``out`` = (inscribed radius free, inscribed radius held, reach along the unit ``d``
    free, reach along ``d`` held); the first and third are NaN when ``A1`` is singular.
    ``z3`` is three zeros (``p``, ``p_d``, ``ṗ_d`` of the task: only its ``A2`` is wanted);
    the rest are scratch: ``A2`` (3, 6), ``alpha`` (3,), ``JT``, ``W`` (6, 6), ``piv``
    (6,) int, ``C`` (3, 6), ``row`` (6,).
    """
    position_task_into(z3, R, offset, z3, z3, 0.0, A2, alpha)
    for i in range(6):
        for j in range(6):
            JT[i, j] = J[j, i]
    ok = True
    for m in range(3):
        if not lu_solve_into(JT, A2[m], row, W, piv):
            ok = False
            break
        for j in range(6):
            C[m, j] = row[j]
    held = 0.0
    held_d = 0.0
    for i in range(6):
        nv = np.sqrt(J[i, 0] * J[i, 0] + J[i, 1] * J[i, 1] + J[i, 2] * J[i, 2])
        held = max(held, nv)
        held_d = max(held_d, abs(J[i, 0] * d[0] + J[i, 1] * d[1] + J[i, 2] * d[2]))
    out[1] = 1.0 / held
    out[3] = 1.0 / held_d
    if not ok:
        out[0] = np.nan
        out[2] = np.nan
        return
    radius = np.inf
    gauge = 0.0
    for j in range(6):
        row[j] = np.sqrt(C[0, j] * C[0, j] + C[1, j] * C[1, j] + C[2, j] * C[2, j])
    for i in range(5):
        for j in range(i + 1, 6):
            n0 = C[1, i] * C[2, j] - C[2, i] * C[1, j]
            n1 = C[2, i] * C[0, j] - C[0, i] * C[2, j]
            n2 = C[0, i] * C[1, j] - C[1, i] * C[0, j]
            nn = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            if nn <= _PARALLEL_REL * row[i] * row[j]:
                continue
            h = 0.0
            for k in range(6):
                h += abs(n0 * C[0, k] + n1 * C[1, k] + n2 * C[2, k])
            radius = min(radius, h / nn)
            if h > 0.0:
                gauge = max(gauge, abs(n0 * d[0] + n1 * d[1] + n2 * d[2]) / h)
            else:  # a flat zonotope: nothing off its plane is reachable
                gauge = np.inf
    if radius == np.inf:  # every pair parallel: rank(C) ≤ 1
        radius = 0.0
        gauge = np.inf
    out[0] = radius
    out[2] = 1.0 / gauge if gauge > 0.0 else np.inf


@_pjit
def speed_capability_batch(J, Rs, offset, D):
    """:func:`speed_capability_into` for N poses: ``J`` (N, 6, 6), ``Rs`` (N, 3, 3),
    unit directions ``D`` (N, 3); returns (N, 4)."""
    N = J.shape[0]
    out = np.empty((N, 4))
    nb = (N + _SV_BLOCK - 1) // _SV_BLOCK
    for b in prange(nb):
        z3 = np.zeros(3)
        A2 = np.empty((3, 6))
        alpha = np.empty(3)
        JT = np.empty((6, 6))
        W = np.empty((6, 6))
        piv = np.empty(6, dtype=np.int64)
        C = np.empty((3, 6))
        row = np.empty(6)
        for k in range(b * _SV_BLOCK, min(N, (b + 1) * _SV_BLOCK)):
            speed_capability_into(J[k], Rs[k], offset, D[k], out[k], z3, A2, alpha, JT, W,
                                  piv, C, row)
    return out


# Bits of workspace_batch's status per pose.
WS_LEGS = 1  # every leg longer than _WS_MIN_LENGTH (the Jacobian exists)
WS_ABOVE = 2  # every leg points up, b_iz > a_iz: none passes through the base plane
WS_STROKE = 4  # every length within [lo, hi]
_WS_MIN_LENGTH = 1e-9  # kinematics._MIN_LENGTH


@_pjit
def workspace_batch(a, bp, P, Rs, lo, hi, inv_length):
    """Reachability and the singular values of ``A1`` (eq 19) at N poses, fused per block.

    ``P`` (N, 3); ``Rs`` (N, 3, 3), or (1, 3, 3) for one rotation at every position. For
    each block of poses the Jacobians and lengths (:func:`jacobian_into`, eq 11 and 19) go
    into a small buffer, the status bits (``WS_*``) are set from the lengths and the leg
    vectors' z (``d_iz = (A1)_i2 r_i``), and :func:`_singular_values_block` takes the block:
    no (N, 6, 6) array is ever held. Returns ``(sv, sv_scaled, status)``: singular values
    (N, 6), descending, of ``A1`` and, unless ``inv_length == 1`` (then (0, 6)), of ``A1``
    with its rotational columns times ``inv_length``; status (N,) uint8.
    """
    N = P.shape[0]
    one = Rs.shape[0] == 1
    scaled = inv_length != 1.0
    sv = np.empty((N, 6))
    sv_scaled = np.empty((N if scaled else 0, 6))
    status = np.zeros(N, dtype=np.uint8)
    nb = (N + _SV_BLOCK - 1) // _SV_BLOCK
    for b in prange(nb):
        Jb = np.empty((_SV_BLOCK, 6, 6))
        r = np.empty(6)
        W = np.empty((6, 6, _SV_BLOCK))
        nrm = np.empty((6, _SV_BLOCK))
        k0 = b * _SV_BLOCK
        m = min(_SV_BLOCK, N - k0)
        for k in range(m):
            jacobian_into(a, bp, P[k0 + k], Rs[0] if one else Rs[k0 + k], Jb[k], r)
            legs = True
            above = True
            within = True
            for i in range(6):
                if not (r[i] >= _WS_MIN_LENGTH):
                    legs = False
                if not (Jb[k, i, 2] * r[i] > 0.0):
                    above = False
                if not (r[i] >= lo and r[i] <= hi):
                    within = False
            st = 0
            if legs:
                st |= WS_LEGS
                if above:
                    st |= WS_ABOVE
                if within:
                    st |= WS_STROKE
            status[k0 + k] = st
        _singular_values_block(Jb, 0, m, W, nrm, sv[k0:k0 + m])
        if scaled:
            for k in range(m):
                for i in range(6):
                    for j in range(3, 6):
                        Jb[k, i, j] *= inv_length
            _singular_values_block(Jb, 0, m, W, nrm, sv_scaled[k0:k0 + m])
    return sv, sv_scaled, status
