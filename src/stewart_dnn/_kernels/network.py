"""The dual network of eq (33) / (43-45): M, c, G, Euler steps, step size, polish, equilibrium."""

from __future__ import annotations

import numpy as np

from .jit import _copy1, _jit, _jit_inline, _mat, interpreted_as, runtime
from .layout import D_LMAX, D_VEC, equilibrium_work, polish_memo_size, solve_unclamped_work
from .linalg import _matvec_into, _power_steps, cho_solve_into, cholesky_into, max_eigenvalue
from .qp import _kkt_at_state_into


@_jit
def network_constants_into(B, W2, n_free, M_limits, gram_limits):
    """The parts of eq (40)'s ``M`` that do not change from tick to tick.

    ``V = [I; 0; B]`` (``n × 6``, ``n = n_free + k``) and ``Λ2`` are constant for a
    controller, so ``M_limits = V Λ2⁻¹ Vᵀ = Z2 Z2ᵀ`` (``Z2 = V W2ᵀ``,
                                                      ``W2 = C2⁻¹`` the inverse of the
    Cholesky factor of ``Λ2``) and the block ``gram_limits = Z2ᵀ Z2`` (6, 6) of the Gram matrix are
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
            M_limits[i, j] = s
            M_limits[j, i] = s
    for u in range(6):
        for v in range(u, 6):
            s = 0.0
            for j in range(n):
                s += Z2[j, u] * Z2[j, v]
            gram_limits[u, v] = s
            gram_limits[v, u] = s


def _network_matrices_slices(qp, consts, gram, work=None):
    """:func:`network_matrices_into` on slices (its form as Python,
    :func:`.jit.interpreted_as`): every sum with the same terms in the same order, the
    symmetric entries copied from the upper triangle as there."""
    A1, A2, alpha, pose_rate_ref, b = qp.A1, qp.A2, qp.alpha, qp.pose_rate_ref, qp.b
    M, c, G = qp.M, qp.c, qp.G
    W1, W2, M_limits, gram_limits = consts
    m = A2.shape[0]
    k = b.shape[0]
    nf = 6 + m
    n = nf + k
    U = np.concatenate((A1, A2))  # the free rows of U
    Z1 = np.empty((nf, 6))
    for q in range(6):
        s = np.zeros(nf)
        for u in range(q + 1):
            s += W1[q, u] * U[:, u]
        Z1[:, q] = s
    M[:n, :n] = M_limits[:n, :n]
    S = np.zeros((nf, nf))
    for q in range(6):
        S += Z1[:, q, None] * Z1[None, :, q]
    T = M[:nf, :nf] + S
    iu = np.triu_indices(nf)
    M[iu] = T[iu]
    M[iu[1], iu[0]] = T[iu]
    G[:6, nf:n] = 0.0
    for q in range(6):
        s = np.zeros(nf)
        for u in range(q, 6):
            s += W1[u, q] * Z1[:, u]
        G[q, :nf] = s
    g11 = np.zeros((6, 6))
    for j in range(nf):
        g11 += Z1[j, :, None] * Z1[j, None, :]
    i6 = np.triu_indices(6)
    gram[i6] = g11[i6]
    gram[i6[1], i6[0]] = g11[i6]
    gram[6 + i6[0], 6 + i6[1]] = gram_limits[i6]
    gram[6 + i6[1], 6 + i6[0]] = gram_limits[i6]
    g12 = np.zeros((6, 6))
    for j in range(6):
        g12 += Z1[j, :, None] * W2[None, :, j]
    gram[:6, 6:12] = g12
    gram[6:12, :6] = g12.T
    s = np.zeros(6)
    for j in range(6):
        s += A1[:6, j] * pose_rate_ref[j]
    c[:6] = s
    s = -alpha[:m]
    for j in range(6):
        s = s + A2[:m, j] * pose_rate_ref[j]
    c[6:nf] = s
    c[nf:n] = b[:k]


@_jit
@interpreted_as(_network_matrices_slices)
def network_matrices_into(qp, consts, gram, work=None):
    """``qp.M``, ``qp.c`` of eq (40)/(45), ``qp.G = Λ1⁻¹ Uᵀ`` (eq 26) and the Gram matrix
    ``gram``, from the :data:`TickQP` ``qp``'s eq-(23) data and the
    :data:`NetworkConstants` ``consts``.

    ``U = [A1; A2; 0]``, ``V = [I; 0; B]`` (``n × 6``, ``n = 6 + m + k``) and
    ``M = U Λ1⁻¹ Uᵀ + V Λ2⁻¹ Vᵀ = Z Zᵀ`` with ``Z = [U W1ᵀ, V W2ᵀ]``, where ``W = C⁻¹`` is
    the inverse of the Cholesky factor ``Λ = C Cᵀ`` (so ``Λ⁻¹ = Wᵀ W``), computed once per
    controller: every per-tick product is then a multiplication, no division. The constant
    ``V`` part ``M_limits`` and ``gram_limits`` come from :func:`network_constants_into`; only the
    ``(6 + m)``-square block of ``U`` rows is formed here. ``M`` is symmetric by
    construction. ``gram = Zᵀ Z`` (12, 12) has the same non-zero eigenvalues as ``M`` and is
    the smaller one when ``n > 12`` (:func:`euler_step_size`). With a preferred pose rate
    ``pose_rate_ref`` (note 9) the task rows of ``c`` gain ``U π̇_r``. ``work``: ``6 (6 + m)``
    floats of scratch (None: allocated).
    """
    A1, A2, alpha, pose_rate_ref, b = qp.A1, qp.A2, qp.alpha, qp.pose_rate_ref, qp.b
    M, c, G = qp.M, qp.c, qp.G
    W1, W2, M_limits, gram_limits = consts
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
            M[i, j] = M_limits[i, j]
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
    # gram = [[Z1ᵀZ1, Z1ᵀZ2], [Z2ᵀZ1, Z2ᵀZ2]]; Z1 and Z2 = V W2ᵀ share only the λ1 rows,
    # where Z2 = W2ᵀ
    for u in range(6):
        for v in range(u, 6):
            s11 = 0.0
            for j in range(nf):
                s11 += Z1[j, u] * Z1[j, v]
            gram[u, v] = s11
            gram[v, u] = s11
            gram[6 + u, 6 + v] = gram_limits[u, v]
            gram[6 + v, 6 + u] = gram_limits[u, v]
        for v in range(6):
            s12 = 0.0
            for j in range(6):
                s12 += Z1[j, u] * W2[v, j]
            gram[u, 6 + v] = s12
            gram[6 + v, u] = s12
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += A1[i, j] * pose_rate_ref[j]
        c[i] = s
    for i in range(m):
        s = -alpha[i]
        for j in range(6):
            s += A2[i, j] * pose_rate_ref[j]
        c[6 + i] = s
    for i in range(k):
        c[nf + i] = b[i]


@_jit
def euler_step_size(M, gram, guess, work=None):
    """``s = min(1, 1/λ_max(M))`` (why: the module docstring of ``solvers.dnn``), with
    ``λ_max`` from the smaller of ``M`` and its Gram matrix ``gram``; ``guess`` (e.g. the
    previous tick's ``λ_max``, or 0) warm-starts :func:`max_eigenvalue`. Returns
    ``(s, λ_max)``. ``work``: ``d² + 4d`` floats of scratch, ``d = min(n, 12)`` (None:
    allocated)."""
    n = M.shape[0]
    A = M if n <= 12 else gram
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
def _is_spectral_upper_bound(A, ub, T, L):
    """Whether ``ub I − A`` is positive definite, i.e. ``λ_max(A) < ub`` (Cholesky; ``T``,
    ``L`` are scratch of ``A``'s shape)."""
    d = A.shape[0]
    for i in range(d):
        for j in range(d):
            T[i, j] = -A[i, j]
        T[i, i] += ub
    return cholesky_into(T, L)


@_jit
def tick_step_size(M, gram, tick_state, work):
    """The Euler step of a controller tick, ``s = min(1, 1/ub)`` with ``ub ≥ λ_max(M)``
    within ``STEP_BRACKET`` (see there), warm from the power vector in ``tick_state``; the exact
    :func:`euler_step_size` when the bracket fails (first tick, a jump of the spectrum).
    Stores ``ub`` in ``tick_state[D_LMAX]``; returns ``(s, ub)``. ``work``: float scratch of
    :func:`step_size_work`."""
    n = M.shape[0]
    A = M if n <= 12 else gram
    d = A.shape[0]
    v = tick_state[D_VEC:D_VEC + d]
    ws = work[:d + 2 * d * d]
    w = ws[:d]
    if tick_state[D_LMAX] > 0.0:
        theta = _power_steps(A, v, runtime(POWER_STEPS), w)
        ub = theta * (1.0 + STEP_BRACKET)
        if theta > 0.0 and _is_spectral_upper_bound(A, ub, _mat(ws[d:d + d * d], d, d),
                                           _mat(ws[d + d * d:], d, d)):
            tick_state[D_LMAX] = ub
            return min(1.0, 1.0 / ub), ub
    s, lmax = euler_step_size(M, gram, tick_state[D_LMAX], work[d + 2 * d * d:])
    _power_steps(A, v, runtime(4), w)  # the vector for the next tick's bracket
    tick_state[D_LMAX] = lmax
    return s, lmax


def _affine_slices(M, x, c, i0, y):
    """:func:`_affine_into` on slices (its form as Python, :func:`.jit.interpreted_as`):
    the same sums in the same order, ``j`` ascending, a row of ``M`` at a time."""
    n = x.shape[0]
    acc = c[i0:n].copy()
    for j in range(n):
        acc += M[j, i0:n] * x[j]
    y[i0:n] = acc


@_jit_inline
@interpreted_as(_affine_slices)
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
def network_output_into(x, G, A1, pose_rate_ref, pose_rate, tau):
    """``π̇ = G x + π̇_r`` (eq 26; ``π̇_r = pose_rate_ref`` of note 9, zero for eq 23a) and
    ``τ = A1 π̇`` (eq 33d)."""
    _matvec_into(G, x, pose_rate, 1.0)
    for i in range(6):
        pose_rate[i] += pose_rate_ref[i]
    _matvec_into(A1, pose_rate, tau, 1.0)


@_jit
def _projection_pattern_into(x, M, c, n_free, pattern, y):
    """Which ``μ`` the projection passes: ``(x − F(x))_i > 0`` for ``i ≥ n_free`` (``y``:
    scratch of the state's size)."""
    n = x.shape[0]
    _affine_into(M, x, c, n_free, y)
    for i in range(n_free, n):
        pattern[i - n_free] = (x[i] - y[i]) > 0.0


# The shift of the Tikhonov fallback of :func:`_solve_unclamped` (relative to the largest
# diagonal): far above the Cholesky pivot threshold (_CHOL_REL_PIVOT), far below any
# eigenvalue that matters at the tolerances used (1e-9 relative).
SINGULAR_SHIFT = 1e-11


@_jit
def _solve_unclamped(M, c, n, inW, y, work, refine=True):
    """``y_F = −M_FF⁻¹ c_F`` on the indices not in the working set ``inW``, ``y_W = 0``.
    ``work`` is float scratch of :func:`solve_unclamped_work` ``(n)`` (no allocation per call);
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
        # ``M_FF`` is a principal block of the positive semidefinite ``M``: shifted, it is
        # positive definite, so the shifted factorisation fails only on non-finite entries.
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
        # no finite rest point with this pattern (``M`` held NaN or ±inf): NaN, which every
        # KKT check rejects and the tick's state check reports (TICK_FAILED). (numba's
        # lstsq, here before, compiled for ~5 s into every caller and raised on such input.)
        for a in range(nf):
            sol[a] = np.nan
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
    elsewhere (eq 34-36), solved by :func:`_solve_unclamped` (Cholesky; least squares when
    redundant limits make it singular). ``μ`` is kept in ``Ω`` (eq 41). ``M`` is symmetric
    (:func:`_affine_into`); ``clamped`` (n, bool) and ``work`` (:func:`solve_unclamped_work`)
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
    _solve_unclamped(M, c, n, clamped, out, work, runtime(True))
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
def kkt_at_state(x, qp, inv_rho, ans):
    """KKT residuals (eq 24) of the network's outputs at state ``x`` (written to the
    :data:`Answer` ``ans``) for the :data:`TickQP` ``qp``; returns their max (for the relaxed
    problem, ``inv_rho > 0``, relative to ``max(1, ‖x‖∞)``)."""
    network_output_into(x, qp.G, qp.A1, qp.pose_rate_ref, ans.pose_rate, ans.tau_solver)
    res = _kkt_at_state_into(qp, ans.pose_rate, ans.tau_solver, x, inv_rho, ans.kkt)
    if inv_rho > 0.0:
        # The relaxed problem's multipliers are ρ × the task residual (1e5 at ρ = 1e6 and a
        # task 0.1 m/s out of reach), so its residuals are measured relative to them.
        scale = 1.0
        for i in range(x.shape[0]):
            scale = max(scale, abs(x[i]))
        res /= scale
    return res


@_jit
def fresh_polish_memo(work, n, n_free):
    """The zeroed ``memo`` of a fresh :func:`equilibrium_into` run, carved from ``work``
    (:func:`equilibrium_work`) where that run would carve its own: callers pass it instead
    of ``None``, so that the kernel is compiled once, for a bool array."""
    nsw = solve_unclamped_work(n)
    region = work[2 * n + nsw:equilibrium_work(n, n_free)].view(np.bool_)
    flags = region[:polish_memo_size(n, n_free)]
    flags[:] = False
    return flags


@_jit
def equilibrium_into(x, qp, n_free, s, tol, max_iter, check_every, polish, ans, inv_rho=0.0,
                     memo=None, work=None):
    """Run the network from ``x`` (in place) for the :data:`TickQP` ``qp`` until its KKT
    residual is ``≤ tol``; ``s`` is the Euler step, ``n_free = 6 + m``.

    Every ``check_every`` Euler steps the residual is checked. With ``polish``, whenever
    the clamping pattern has stayed the same across one such block, the rest point with
    that pattern is solved for (:func:`polish_into`) and accepted only if it meets ``tol``:
    an equilibrium of eq (33), found early (note 7). Returns ``(iterations, residual)``;
    never more than ``max_iter`` steps.

    ``memo`` (bool, :func:`polish_memo_size`; its first two entries False for a fresh start) keeps
    what the polish remembers of the clamping patterns: a run stopped after ``max_iter``
    steps and called again with the same ``memo`` goes on exactly as one uninterrupted run.
    ``work``: float scratch of :func:`equilibrium_work` (None: allocated). The outputs of
    the final ``x`` are written to the :data:`Answer` ``ans``.
    """
    M, c = qp.M, qp.c
    n = x.shape[0]
    k = n - n_free
    nsw = solve_unclamped_work(n)
    wk = np.empty(equilibrium_work(n, n_free)) if work is None else work
    y = wk[:n]
    xp = wk[n:2 * n]
    solve_work = wk[2 * n:2 * n + nsw]
    flags = fresh_polish_memo(wk, n, n_free) if memo is None else memo
    pat = flags[2:2 + k]
    last = flags[2 + k:2 + 2 * k]
    tried = flags[2 + 2 * k:2 + 3 * k]
    clamped = flags[2 + 3 * k:]
    have_last = flags[0]
    have_tried = flags[1]
    it = 0
    res = kkt_at_state(x, qp, inv_rho, ans)
    while res > tol and it < max_iter:
        if polish:
            _projection_pattern_into(x, M, c, n_free, pat, y)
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
                _copy1(tried, pat)
                have_tried = True
                dropped = polish_into(x, M, c, n_free, xp, clamped, solve_work)
                rp = kkt_at_state(xp, qp, inv_rho, ans)
                for _ in range(POLISH_DROPS):
                    if rp <= tol or dropped == 0:
                        break
                    # μ that came out negative: not the final pattern yet; the rest point
                    # with them clamped too (one active-set step), before more dynamics
                    dropped = polish_pattern_into(M, c, n_free, xp, clamped, solve_work)
                    rp = kkt_at_state(xp, qp, inv_rho, ans)
                if rp <= tol:
                    _copy1(x, xp)
                    flags[0] = have_last
                    flags[1] = have_tried
                    return it, rp
            _copy1(last, pat)
            have_last = True
        nst = min(check_every, max_iter - it)
        euler_steps_into(x, M, c, n_free, s, nst, y)
        it += nst
        res = kkt_at_state(x, qp, inv_rho, ans)
    flags[0] = have_last
    flags[1] = have_tried
    # ans holds the outputs of the final x
    return it, res
