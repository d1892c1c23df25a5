"""The neural solvers of eq (23) that the paper argues against (Sec. IV, VI), compiled.

Each is a network of ODEs ``ε ẏ = f(y)`` for eq (23) over ``z = (π̇, τ)`` (12 entries),
advanced by forward Euler in ``φ = t/ε`` (as :mod:`.network` advances eq 33), or handed to
``solve_ivp`` through its ``*_derivative_into``. Their equations for eq (23), sources and
step sizes: ``docs/neural-solvers.md``. The QP reaches them as a :data:`QPArrays`; the
KKT residuals of eq (24) are those of :func:`~.qp.kkt_residuals_into` (one call,
:func:`_kkt_into`).

* ``penalty``: the gradient flow of ``E_σ = (23a) + σ/2 (‖A1π̇ − τ‖² + ‖A2π̇ − α‖² +
  ‖(Bτ − b)⁺‖²)`` (Sec. IV; Kennedy–Chua's circuit [32] has this energy for eq 23);
* ``lvi``: the LVI-based primal–dual network (Xia–Wang / Zhang et al.):
  ``ẏ = (I + Hᵀ)(P_Ω(y − (Hy + p)) − y)`` over ``y = (z, λ1, λ2, μ)``;
* ``sdnn``: the simplified dual network of Liu–Wang [23], ``k`` neurons (one per row of
  (23d)): ``ε u̇ = g(E x − u) − E x``, ``x = PEᵀu + s``.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from .jit import _jit, _jit_inline
from .layout import (  # noqa: F401 (lvi_work, sdnn_work: the wrappers read them here)
    O_ITER,
    O_KKT,
    O_STATUS,
    PENALTY_STEP_WORK,
    SOLVER_KENNEDY_CHUA,
    SOLVER_LVI,
    SOLVER_PENALTY,
    TICK_APPROXIMATE,
    TICK_FAILED,
    TICK_MAX_ITER,
    TICK_OPTIMAL,
    lvi_work,
    sdnn_matrices_size,
    sdnn_work,
)
from .linalg import cho_solve_into, cholesky_into, max_eigenvalue
from .qp import QPArrays, _kkt_at_state_into  # noqa: F401 (QPArrays: every network reads it)

# Where a run writes its answer: π̇, τ, the multipliers [λ1, λ2, μ] (the paper's signs, eq
# 24), the seven KKT residuals of eq (24).
NetAnswer = namedtuple("NetAnswer", ("pose_rate", "tau", "lam", "kkt"))
# The simplified dual network's matrices at one QP: x = PE u + s (12 × k, 12), the network
# matrix Ms = E PE (k × k), qs = E s (k), and the equality multipliers λ = ys + Y u.
SDNNMatrices = namedtuple("SDNNMatrices", ("PE", "s", "Ms", "qs", "Y", "ys"))


@_jit
def _kkt_into(qp, ans):
    """The KKT residuals of eq (24) of ``ans`` into ``ans.kkt``; their max
    (:func:`~.qp.kkt_residuals_into` on the multipliers ``ans.lam = [λ1, λ2, μ]`` as one
    state, with no copy: the compiled tick allocates nothing)."""
    return _kkt_at_state_into(qp, ans.pose_rate, ans.tau, ans.lam, 0.0, ans.kkt)


@_jit
def _finite_residual(res, y):
    """``res``, or ``inf`` when ``y`` has a NaN or an infinity: a diverged network (too large
    a step) must never stop as converged (its NaN residuals compare as small)."""
    for i in range(y.shape[0]):
        if not np.isfinite(y[i]):
            return np.inf
    return res if np.isfinite(res) else np.inf


# The per-step kernels of the penalty and LVI networks are inlined by numba (before LLVM
# sees them) into their runs: left to LLVM, the compiled tick (which links the runs into
# a larger function) called them once a step, 30 % slower a step than the same run called
# alone; inlined, a penalty step takes half the time it did alone, an LVI step ~10 % less
# (``stewart-dnn bench`` part (k), "kernel only").
@_jit_inline
def _residuals_into(z, qp, r):
    """``r = [A1π̇ − τ (6), A2π̇ − α (m), Bτ − b (k)]``: the constraint rows of eq (23)."""
    m = qp.A2.shape[0]
    k = qp.B.shape[0]
    for i in range(6):
        s = -z[6 + i]
        for j in range(6):
            s += qp.A1[i, j] * z[j]
        r[i] = s
    for i in range(m):
        s = -qp.alpha[i]
        for j in range(6):
            s += qp.A2[i, j] * z[j]
        r[6 + i] = s
    for i in range(k):
        s = -qp.b[i]
        for j in range(6):
            s += qp.B[i, j] * z[6 + j]
        r[6 + m + i] = s


# ----------------------------------------------------------------- the penalty method
@_jit
def penalty_energy(z, qp, sigma, r):
    """``E_σ(z)`` of Sec. IV: eq (23a) plus ``σ/2`` times the squared violations of
    (23b)–(23d) (``r``: scratch of ``6 + m + k``)."""
    m = qp.A2.shape[0]
    _residuals_into(z, qp, r)
    e = 0.0
    for i in range(6):
        for j in range(6):
            e += 0.5 * (z[i] - qp.pose_rate_ref[i]) * qp.L1[i, j] * (z[j] - qp.pose_rate_ref[j])
            e += 0.5 * z[6 + i] * qp.L2[i, j] * z[6 + j]
    v = 0.0
    for i in range(r.shape[0]):
        ri = r[i] if i < 6 + m else max(r[i], 0.0)
        v += ri * ri
    return e + 0.5 * sigma * v


@_jit_inline
def penalty_gradient_into(z, qp, sigma, r, g):
    """``g = ∇E_σ(z)`` and the penalty's multipliers in ``r`` (the paper's signs of eq 24:
    ``λ1 = −σ(A1π̇ − τ)``, ``λ2 = −σ(A2π̇ − α)``, ``μ = σ(Bτ − b)⁺``)."""
    m = qp.A2.shape[0]
    k = qp.B.shape[0]
    _residuals_into(z, qp, r)
    for i in range(6 + m):
        r[i] = -sigma * r[i]
    for i in range(k):
        r[6 + m + i] = sigma * max(r[6 + m + i], 0.0)
    for i in range(6):
        s = 0.0
        t = r[i]  # ∂/∂τ of σ/2‖A1π̇ − τ‖² is −σ(A1π̇ − τ) = λ1
        for j in range(6):
            s += qp.L1[i, j] * (z[j] - qp.pose_rate_ref[j]) - qp.A1[j, i] * r[j]
            t += qp.L2[i, j] * z[6 + j]
        for j in range(m):
            s -= qp.A2[j, i] * r[6 + j]
        for j in range(k):
            t += qp.B[j, i] * r[6 + m + j]
        g[i] = s
        g[6 + i] = t


@_jit
def penalty_derivative_into(z, qp, sigma, eps, r, out):
    """``ż = −∇E_σ(z) / ε``: the penalty network (Sec. IV; Kennedy–Chua [32])."""
    penalty_gradient_into(z, qp, sigma, r, out)
    for i in range(12):
        out[i] = -out[i] / eps


@_jit
def penalty_step_size(qp, sigma, work):
    """The Euler step in ``φ = t/ε``: ``1/λ_max(H_σ)`` with ``H_σ = diag(Λ1, Λ2) + σ(CᵀC)``,
    ``C`` every constraint row of (23b)–(23d) (the Hessian of ``E_σ`` with every inequality
    violated, an upper bound on it anywhere), so gradient descent decreases ``E_σ``. It
    shrinks like ``1/σ``: the stiffness of the method. ``work``: ``2·144 + 48`` floats."""
    m = qp.A2.shape[0]
    k = qp.B.shape[0]
    H = work[:144].reshape((12, 12))
    for i in range(12):
        for j in range(12):
            H[i, j] = 0.0
    for i in range(6):
        for j in range(6):
            H[i, j] = qp.L1[i, j]
            H[6 + i, 6 + j] = qp.L2[i, j]
    for q in range(6):  # rows [A1, −I]
        for i in range(6):
            for j in range(6):
                H[i, j] += sigma * qp.A1[q, i] * qp.A1[q, j]
            H[i, 6 + q] -= sigma * qp.A1[q, i]
            H[6 + q, i] -= sigma * qp.A1[q, i]
        H[6 + q, 6 + q] += sigma
    for q in range(m):  # rows [A2, 0]
        for i in range(6):
            for j in range(6):
                H[i, j] += sigma * qp.A2[q, i] * qp.A2[q, j]
    for q in range(k):  # rows [0, B]
        for i in range(6):
            for j in range(6):
                H[6 + i, 6 + j] += sigma * qp.B[q, i] * qp.B[q, j]
    lmax = max_eigenvalue(H, work[144:288].reshape((12, 12)), 0.0, work[288:336])
    return 1.0 / lmax


@_jit
def penalty_run_into(z, qp, sigma, s, tol, steps, check, ans, g):
    """At most ``steps`` Euler steps ``z ← z − s ∇E_σ(z)`` from ``z``, stopping when
    ``‖∇E_σ‖∞ ≤ tol`` (the network at its own rest point, checked every ``check`` steps).
    Writes the outputs, the penalty's multipliers and their eq (24) residuals into ``ans``
    (an :data:`NetAnswer`); returns ``(steps taken, ‖∇E_σ‖∞)``. ``g``: scratch (12)."""
    lam = ans.lam
    it = 0
    res = np.inf
    while True:
        penalty_gradient_into(z, qp, sigma, lam, g)
        if it % check == 0 or it >= steps:
            res = 0.0
            for i in range(12):
                res = max(res, abs(g[i]))
            res = _finite_residual(res, z)
            if res <= tol or it >= steps or res == np.inf:
                break
        for i in range(12):
            z[i] -= s * g[i]
        it += 1
    for i in range(6):
        ans.pose_rate[i] = z[i]
        ans.tau[i] = z[6 + i]
    _kkt_into(qp, ans)
    return it, res


# ------------------------------------------------ the LVI-based primal-dual network
@_jit_inline
def lvi_map_into(y, qp, out):
    """``out = H y + p`` of the LVI of eq (23) over ``y = (π̇, τ, λ1, λ2, μ)``::

        H = [[Q, −Aᵀ, Eᵀ], [A, 0, 0], [−E, 0, 0]],  p = [q, −d, b]

    with ``Q = diag(Λ1, Λ2)``, ``q = [−Λ1π̇_r, 0]``, the equalities ``A z = d``
    (``A = [[A1, −I], [A2, 0]]``, ``d = [0, α]``) and ``E z ≤ b`` (``E = [0, B]``)."""
    m = qp.A2.shape[0]
    k = qp.B.shape[0]
    for i in range(6):
        s = 0.0
        t = y[12 + i]  # −(−I)ᵀλ1
        for j in range(6):
            s += qp.L1[i, j] * (y[j] - qp.pose_rate_ref[j]) - qp.A1[j, i] * y[12 + j]
            t += qp.L2[i, j] * y[6 + j]
        for j in range(m):
            s -= qp.A2[j, i] * y[18 + j]
        for j in range(k):
            t += qp.B[j, i] * y[18 + m + j]
        out[i] = s
        out[6 + i] = t
    r = out[12:]
    _residuals_into(y, qp, r)
    for i in range(k):
        r[6 + m + i] = -r[6 + m + i]  # b − Bτ


@_jit_inline
def _lvi_transpose_into(e, qp, out):
    """``out = Hᵀ e`` (``H`` of :func:`lvi_map_into`)::

        Hᵀ = [[Q, Aᵀ, −Eᵀ], [−A, 0, 0], [E, 0, 0]]"""
    m = qp.A2.shape[0]
    k = qp.B.shape[0]
    for i in range(6):
        s = 0.0
        t = -e[12 + i]
        for j in range(6):
            s += qp.L1[i, j] * e[j] + qp.A1[j, i] * e[12 + j]
            t += qp.L2[i, j] * e[6 + j]
        for j in range(m):
            s += qp.A2[j, i] * e[18 + j]
        for j in range(k):
            t -= qp.B[j, i] * e[18 + m + j]
        out[i] = s
        out[6 + i] = t
    for i in range(6):
        s = e[6 + i]
        for j in range(6):
            s -= qp.A1[i, j] * e[j]
        out[12 + i] = s
    for i in range(m):
        s = 0.0
        for j in range(6):
            s -= qp.A2[i, j] * e[j]
        out[18 + i] = s
    for i in range(k):
        s = 0.0
        for j in range(6):
            s += qp.B[i, j] * e[6 + j]
        out[18 + m + i] = s


@_jit_inline
def lvi_derivative_into(y, qp, eps, work, out):
    """``ẏ = (I + Hᵀ)(P_Ω(y − (Hy + p)) − y) / ε``; ``Ω = R^(12+6+m) × R^k_+`` (only ``μ``
    is projected). ``work``: ``2 n`` floats, ``n = 18 + m + k``."""
    n = y.shape[0]
    nf = 18 + qp.A2.shape[0]
    F = work[:n]
    e = work[n:2 * n]
    lvi_map_into(y, qp, F)
    for i in range(n):
        v = y[i] - F[i]
        if i >= nf and v < 0.0:
            v = 0.0
        e[i] = v - y[i]
    _lvi_transpose_into(e, qp, out)
    for i in range(n):
        out[i] = (out[i] + e[i]) / eps


@_jit
def lvi_step_size(qp, work):
    """The Euler step in ``φ``: ``1/‖I + H‖₂²`` (the largest eigenvalue of
    ``(I + H)ᵀ(I + H)``, ``I + H`` built column by column from :func:`lvi_map_into`).
    Near the rest point, on a fixed active set, the network is linear,
    ``(I + Hᵀ)(D(I − H) − I)`` with ``D`` the 0/1 diagonal of the projection; the sources
    prove the continuous network's convergence, not a step for its Euler form, so this step
    is a measured choice: on the random instances of the tests the network diverges from
    about ``4/‖I + H‖₂²`` on. ``work``: :func:`lvi_work` floats."""
    n = 18 + qp.A2.shape[0] + qp.B.shape[0]
    N = work[:n * n].reshape((n, n))
    G = work[n * n:2 * n * n].reshape((n, n))
    S = work[2 * n * n:3 * n * n].reshape((n, n))
    y = work[3 * n * n:3 * n * n + n]
    f0 = work[3 * n * n + n:3 * n * n + 2 * n]
    f = work[3 * n * n + 2 * n:3 * n * n + 3 * n]
    for i in range(n):
        y[i] = 0.0
    lvi_map_into(y, qp, f0)
    for j in range(n):
        y[j] = 1.0
        lvi_map_into(y, qp, f)
        y[j] = 0.0
        for i in range(n):
            N[i, j] = f[i] - f0[i] + (1.0 if i == j else 0.0)
    for i in range(n):
        for j in range(i, n):
            t = 0.0
            for q in range(n):
                t += N[q, i] * N[q, j]
            G[i, j] = t
            G[j, i] = t
    lmax = max_eigenvalue(G, S, 0.0, work[3 * n * n + 3 * n:3 * n * n + 7 * n])
    return 1.0 / lmax


@_jit
def lvi_run_into(y, qp, s, tol, steps, check, ans, work):
    """At most ``steps`` Euler steps of the LVI network (step ``s`` in ``φ``), stopping
    when the eq (24) residual of ``y``'s outputs is ``≤ tol`` (checked every ``check``
    steps). ``ans`` receives the outputs; returns ``(steps, residual)``. ``work``: ``3 n``."""
    n = y.shape[0]
    d = work[2 * n:3 * n]
    it = 0
    res = np.inf
    while True:
        if it % check == 0 or it >= steps:
            for i in range(6):
                ans.pose_rate[i] = y[i]
                ans.tau[i] = y[6 + i]
            for i in range(n - 12):
                ans.lam[i] = y[12 + i]
            res = _finite_residual(_kkt_into(qp, ans), y)
            if res <= tol or it >= steps or res == np.inf:
                break
        lvi_derivative_into(y, qp, 1.0, work, d)
        for i in range(n):
            y[i] += s * d[i]
        it += 1
    return it, res


# ------------------------------------------------------- the simplified dual network
@_jit
def sdnn_matrices_into(qp, net, work):
    """The simplified dual network's matrices (:data:`SDNNMatrices`) for eq (23), as Liu–
    Wang build them for ``min ½xᵀQx + cᵀx`` s.t. ``Ax = d``, ``Ex ≤ b``:
    ``P = Q⁻¹ − Q⁻¹Aᵀ S⁻¹ A Q⁻¹`` (``S = A Q⁻¹ Aᵀ``), ``s = Q⁻¹Aᵀ S⁻¹ d − P c``; here
    ``x = z``, ``Q = diag(Λ1, Λ2)``, ``c = [−Λ1π̇_r, 0]``, ``A = [[A1, −I], [A2, 0]]``,
    ``d = [0, α]``, ``E = [0, B]``. It needs ``Q`` positive definite and ``A`` of full row
    rank (``A2`` of full row rank: :class:`RedundancyQP` checks it). Returns False when a
    Cholesky factor fails. ``work``: :func:`sdnn_work` floats."""
    m = qp.A2.shape[0]
    k = qp.B.shape[0]
    ne = 6 + m
    o = 0
    C1 = work[o:o + 36].reshape((6, 6))
    o += 36
    C2 = work[o:o + 36].reshape((6, 6))
    o += 36
    Qi = work[o:o + 144].reshape((12, 12))  # Q⁻¹
    o += 144
    AQ = work[o:o + ne * 12].reshape((ne, 12))  # A Q⁻¹
    o += ne * 12
    S = work[o:o + ne * ne].reshape((ne, ne))
    o += ne * ne
    CS = work[o:o + ne * ne].reshape((ne, ne))
    o += ne * ne
    col = work[o:o + 12]
    o += 12
    col2 = work[o:o + 12]
    if not (cholesky_into(qp.L1, C1) and cholesky_into(qp.L2, C2)):
        return False
    for i in range(12):
        for j in range(12):
            Qi[i, j] = 0.0
    for j in range(6):
        for i in range(6):
            col[i] = 1.0 if i == j else 0.0
        cho_solve_into(C1, col[:6], col2[:6])
        for i in range(6):
            Qi[i, j] = col2[i]
        cho_solve_into(C2, col[:6], col2[:6])
        for i in range(6):
            Qi[6 + i, 6 + j] = col2[i]
    for i in range(ne):
        for j in range(12):
            s = 0.0
            for q in range(6):
                a = qp.A1[i, q] if i < 6 else qp.A2[i - 6, q]
                s += a * Qi[q, j]
            if i < 6:
                s -= Qi[6 + i, j]
            AQ[i, j] = s
    for i in range(ne):
        for j in range(ne):
            s = 0.0
            for q in range(6):
                a = qp.A1[j, q] if j < 6 else qp.A2[j - 6, q]
                s += AQ[i, q] * a
            if j < 6:
                s -= AQ[i, 6 + j]
            S[i, j] = s
    if not cholesky_into(S, CS):
        return False
    # c = [−Λ1 π̇_r, 0] gives Q⁻¹c = [−π̇_r, 0]; PE = Q⁻¹Eᵀ − (AQ⁻¹)ᵀ S⁻¹ (AQ⁻¹) Eᵀ
    rhs = work[o + 12:o + 12 + ne]
    sol = work[o + 12 + ne:o + 12 + 2 * ne]
    for r in range(k):
        for i in range(ne):
            t = 0.0
            for q in range(6):
                t += AQ[i, 6 + q] * qp.B[r, q]
            rhs[i] = t
        cho_solve_into(CS, rhs, sol)
        for i in range(12):
            t = 0.0
            for q in range(6):
                t += Qi[i, 6 + q] * qp.B[r, q]
            for q in range(ne):
                t -= AQ[q, i] * sol[q]
            net.PE[i, r] = t
        for q in range(ne):
            net.Y[q, r] = -sol[q]  # λ = S⁻¹(d − AQ⁻¹(Eᵀu − c)): the u part
    # s = Q⁻¹Aᵀ S⁻¹ d − P c = −Q⁻¹c + (AQ⁻¹)ᵀ S⁻¹ (d + A Q⁻¹ c)
    for i in range(ne):
        rhs[i] = qp.alpha[i - 6] if i >= 6 else 0.0
    # A Q⁻¹ c = A [−π̇_r, 0] = [−A1π̇_r, −A2π̇_r]
    for i in range(ne):
        t = 0.0
        for q in range(6):
            a = qp.A1[i, q] if i < 6 else qp.A2[i - 6, q]
            t -= a * qp.pose_rate_ref[q]
        rhs[i] += t
    cho_solve_into(CS, rhs, sol)
    for q in range(ne):
        net.ys[q] = sol[q]
    for i in range(12):
        t = qp.pose_rate_ref[i] if i < 6 else 0.0
        for q in range(ne):
            t += AQ[q, i] * sol[q]
        net.s[i] = t
    for r in range(k):
        t = 0.0
        for q in range(6):
            t += qp.B[r, q] * net.s[6 + q]
        net.qs[r] = t
        for c2 in range(k):
            t = 0.0
            for q in range(6):
                t += qp.B[r, q] * net.PE[6 + q, c2]
            net.Ms[r, c2] = t
    return True


@_jit
def sdnn_derivative_into(u, net, b, eps, out):
    """``ε u̇ = g(v − u) − v``, ``v = Ms u + qs = E x``: Liu–Wang's network [23] for eq (23);
    ``g`` projects onto ``(−∞, b]`` (the rows of 23d have no lower bound)."""
    k = u.shape[0]
    for i in range(k):
        v = net.qs[i]
        for j in range(k):
            v += net.Ms[i, j] * u[j]
        w = v - u[i]
        if w > b[i]:
            w = b[i]
        out[i] = (w - v) / eps


@_jit
def sdnn_output_into(u, net, qp, ans):
    """``x = PE u + s`` (π̇, τ) and the multipliers: ``λ = ys + Y u``, ``μ = −u``."""
    k = u.shape[0]
    m = qp.A2.shape[0]
    for i in range(12):
        t = net.s[i]
        for j in range(k):
            t += net.PE[i, j] * u[j]
        if i < 6:
            ans.pose_rate[i] = t
        else:
            ans.tau[i - 6] = t
    for q in range(6 + m):
        t = net.ys[q]
        for j in range(k):
            t += net.Y[q, j] * u[j]
        ans.lam[q] = t
    for j in range(k):
        ans.lam[6 + m + j] = -u[j]


@_jit
def sdnn_step_size(net, work):
    """The Euler step in ``φ``: ``min(1, 1/λ_max(Ms))``, as for eq (33) (with every row
    active the network is ``u̇ = b − Ms u − qs``; with none, ``u̇ = −u``). ``work``:
    ``2k² + 4k`` floats."""
    k = net.Ms.shape[0]
    if k == 0:
        return 1.0
    lmax = max_eigenvalue(net.Ms, work[:k * k].reshape((k, k)), 0.0, work[k * k:k * k + 4 * k])
    return 1.0 / max(1.0, lmax)


@_jit
def sdnn_run_into(u, net, qp, s, tol, steps, check, ans, d):
    """At most ``steps`` Euler steps of the simplified dual network from ``u``, stopping
    when the eq (24) residual of its outputs is ``≤ tol`` (checked every ``check`` steps);
    returns ``(steps, residual)``. ``d``: scratch (k)."""
    k = u.shape[0]
    it = 0
    res = np.inf
    while True:
        if it % check == 0 or it >= steps:
            sdnn_output_into(u, net, qp, ans)
            res = _finite_residual(_kkt_into(qp, ans), u)
            if res <= tol or it >= steps or res == np.inf:
                break
        sdnn_derivative_into(u, net, qp.b, 1.0, d)
        for i in range(k):
            u[i] += s * d[i]
        it += 1
    return it, res


# ------------------------------------------------------- one tick of the controller
@_jit
def _sdnn_parts(work, m, k):
    """The simplified dual network's matrices (:data:`SDNNMatrices`), its direction (k) and
    its scratch, as views of the tick's ``neural_work`` segment
    (:func:`~.layout.neural_tick_work`)."""
    ne = 6 + m
    o = 0
    PE = work[o:o + 12 * k].reshape((12, k))
    o += 12 * k
    s = work[o:o + 12]
    o += 12
    Ms = work[o:o + k * k].reshape((k, k))
    o += k * k
    qs = work[o:o + k]
    o += k
    Y = work[o:o + ne * k].reshape((ne, k))
    o += ne * k
    ys = work[o:o + ne]
    o = sdnn_matrices_size(m, k)
    return SDNNMatrices(PE, s, Ms, qs, Y, ys), work[o:o + k], work[o + k:]


@_jit
def neural_solve(qp, kind, sigma, tol, budget, check, y, ans, out, work):
    """One controller tick's solve of eq (23) by the neural solver ``kind`` (SOLVER_*, not
    the dual network) from its warm state ``y`` (the ``neural`` segment, sized for the
    largest state; its first entries are this network's), as the controller's Python path
    runs it (:func:`stewart_dnn.solvers.neural.run_network`): the network's Euler step at
    this QP, at most ``budget`` steps to its stopping rule checked every ``check`` steps, the
    state left where the run stopped (the next tick's warm start). ``sigma``: the penalty
    networks' σ (Kennedy–Chua's gain). ``ans`` (an :data:`NetAnswer`) receives π̇, τ, the
    multipliers and their eq (24) residuals; ``out`` (O_* of the tick) the steps, the KKT
    residual (eq 24) and the status: TICK_OPTIMAL when that residual is ``≤ tol``,
    TICK_APPROXIMATE for a penalty network at its own rest point (``‖∇E_σ‖∞ ≤ tol``), else
    TICK_MAX_ITER; TICK_FAILED when the simplified dual network's matrices do not exist (a
    Cholesky factor failed). ``work``: the ``neural_work`` segment
    (:func:`~.layout.neural_tick_work`). Allocates nothing."""
    m = qp.A2.shape[0]
    k = qp.B.shape[0]
    exact = True
    if kind == SOLVER_PENALTY or kind == SOLVER_KENNEDY_CHUA:
        exact = False
        s = penalty_step_size(qp, sigma, work[12:12 + PENALTY_STEP_WORK])
        it, res = penalty_run_into(y[:12], qp, sigma, s, tol, budget, check, ans, work[:12])
    elif kind == SOLVER_LVI:
        s = lvi_step_size(qp, work)
        it, res = lvi_run_into(y[:18 + m + k], qp, s, tol, budget, check, ans, work)
    else:
        net, d, scratch = _sdnn_parts(work, m, k)
        if not sdnn_matrices_into(qp, net, scratch):
            for i in range(ans.kkt.shape[0]):
                ans.kkt[i] = np.inf
            out[O_ITER] = 0.0
            out[O_KKT] = np.inf
            out[O_STATUS] = TICK_FAILED
            return
        s = sdnn_step_size(net, scratch)
        it, res = sdnn_run_into(y[:k], net, qp, s, tol, budget, check, ans, d)
    kkt = 0.0
    for i in range(ans.kkt.shape[0]):
        kkt = max(kkt, ans.kkt[i])
    status = TICK_MAX_ITER
    if kkt <= tol:
        status = TICK_OPTIMAL
    elif not exact and res <= tol:
        status = TICK_APPROXIMATE  # the penalty network at its own rest point, O(1/σ) off
    out[O_ITER] = it
    out[O_KKT] = kkt
    out[O_STATUS] = status
