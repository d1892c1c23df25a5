"""The QP of eq (23): affine limits (eq 22; rows that move with the previous command), KKT
residuals (eq 24), the pinv baseline."""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from .jit import _jit, interpreted_as
from .linalg import _matvec_into, cho_solve_into, cholesky_into

# The data of one instant's QP, eq (23): ``A1`` (eq 19), the task ``A2``, ``α`` (eq 20), the
# preferred rate ``π̇_r`` (note 9), the limits ``B τ ≤ b`` (eq 22), the weights ``Λ1``, ``Λ2``.
QPArrays = namedtuple("QPArrays", ("A1", "A2", "alpha", "pose_rate_ref", "B", "b", "L1", "L2"))
# One tick's QP as the network's solves read it: :data:`QPArrays`' fields, the network's
# ``M``, ``c``, ``G`` (eq 33, 40) and each limit row's box leg (``rowleg``, :func:`clip_to_rows`).
# Kernels that need only eq (23) read its QPArrays fields, so they take either tuple.
TickQP = namedtuple("TickQP", ("M", "c", "G", "A1", "A2", "alpha", "pose_rate_ref", "B", "b",
                               "rowleg", "L1", "L2"))
# Where a solve writes its answer: π̇, the solver's τ, the KKT residuals (eq 24).
Answer = namedtuple("Answer", ("pose_rate", "tau_solver", "kkt"))
# The per-controller constant parts of eq (40) (:func:`network_constants_into`): the inverse
# Cholesky factors ``W1``, ``W2`` of ``Λ1``, ``Λ2``, ``M_limits = V Λ2⁻¹ Vᵀ``, ``gram_limits``.
NetworkConstants = namedtuple("NetworkConstants", ("W1", "W2", "M_limits", "gram_limits"))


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
def previous_command_into(P, tau_prev, b):
    """``b += P τ_prev``: the rows whose bounds move with the previous command (an
    acceleration limit's ``|τ − τ_prev| ≤ a_max Δt``), ``b = b0 + S r + P τ_prev``. Only the
    non-zero entries of ``P`` are added, so a row that does not depend on ``τ_prev`` keeps
    its ``b0 + S r`` bit for bit."""
    for i in range(P.shape[0]):
        for j in range(6):
            if P[i, j] != 0.0:
                b[i] += P[i, j] * tau_prev[j]


@_jit
def kkt_residuals_into(qp, pose_rate, tau, lam1, lam2, mu, inv_rho, out):
    """The seven KKT residuals of eq (24) (max-norms, order of ``qp.KKT_KEYS``); their max.

    ``inv_rho > 0`` checks the relaxed problem instead (``docs/paper-notes.md``, note 8):
    its task condition is ``α − A2 π̇ = λ2 / ρ`` in place of (24d). ``pose_rate_ref`` is the
    preferred pose rate ``π̇_r`` (note 9; zero for the paper's eq 23a): (24a) reads
    ``Λ1 (π̇ − π̇_r) − A1ᵀλ1 − A2ᵀλ2 = 0``. ``qp``: a :data:`QPArrays` (or :data:`TickQP`).
    """
    m = qp.A2.shape[0]
    k = qp.B.shape[0]
    x = np.empty(6 + m + k)
    x[:6] = lam1
    x[6:6 + m] = lam2
    x[6 + m:] = mu
    return _kkt_at_state_into(qp, pose_rate, tau, x, inv_rho, out)


def _kkt_at_state_slices(qp, pose_rate, tau, x, inv_rho, out):
    """:func:`_kkt_at_state_into` on slices (its form as Python,
    :func:`.jit.interpreted_as`): each residual's sum with the same terms in the same
    order, the maxima taken in the same order by the same ``max``."""
    A1, A2, alpha, pose_rate_ref, B, b, L1, L2 = (qp.A1, qp.A2, qp.alpha, qp.pose_rate_ref, qp.B,
                                                  qp.b, qp.L1, qp.L2)
    m = A2.shape[0]
    k = B.shape[0]
    nf = 6 + m
    s0 = np.zeros(6)
    for j in range(6):
        s0 += L1[:6, j] * (pose_rate[j] - pose_rate_ref[j]) - A1[j, :6] * x[j]
    for j in range(m):
        s0 -= A2[j, :6] * x[6 + j]
    s1 = x[:6].copy()
    for j in range(6):
        s1 += L2[:6, j] * tau[j]
    for j in range(k):
        s1 += B[j, :6] * x[nf + j]
    s2 = tau[:6].copy()
    for j in range(6):
        s2 -= A1[:6, j] * pose_rate[j]
    s3 = alpha[:m] - inv_rho * x[6:nf]
    for j in range(6):
        s3 -= A2[:m, j] * pose_rate[j]
    s4 = -b[:k]
    for j in range(6):
        s4 += B[:k, j] * tau[j]
    mu = x[nf:nf + k]
    r = [0.0] * 7
    for i in range(6):
        r[0] = max(r[0], abs(float(s0[i])))
        r[1] = max(r[1], abs(float(s1[i])))
        r[2] = max(r[2], abs(float(s2[i])))
    for i in range(m):
        r[3] = max(r[3], abs(float(s3[i])))
    for i in range(k):
        r[4] = max(r[4], float(s4[i]))
        r[5] = max(r[5], float(-mu[i]))
        r[6] = max(r[6], abs(float(mu[i] * s4[i])))
    out[:7] = r
    return max(r)


@_jit
@interpreted_as(_kkt_at_state_slices)
def _kkt_at_state_into(qp, pose_rate, tau, x, inv_rho, out):
    """:func:`kkt_residuals_into` with the multipliers as one state ``x = [λ1, λ2, μ]``
    (indexed in place: slices of it would cost more than the arithmetic)."""
    A1, A2, alpha, pose_rate_ref, B, b, L1, L2 = (qp.A1, qp.A2, qp.alpha, qp.pose_rate_ref, qp.B,
                                                  qp.b, qp.L1, qp.L2)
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
            s += L1[i, j] * (pose_rate[j] - pose_rate_ref[j]) - A1[j, i] * x[j]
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
            s -= A1[i, j] * pose_rate[j]
        r2 = max(r2, abs(s))
    for i in range(m):
        s = alpha[i] - inv_rho * x[6 + i]
        for j in range(6):
            s -= A2[i, j] * pose_rate[j]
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


@_jit
def pinv_into(A1, A2, alpha, pose_rate_ref, L1, L2, pose_rate, tau, lam1, lam2):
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
    _matvec_into(L1, pose_rate_ref, u, 1.0)
    cho_solve_into(Lw, u, u)
    rhs = np.empty(m)
    for i in range(m):
        acc = alpha[i]
        for q in range(6):
            acc -= A2[i, q] * u[q]
        rhs[i] = acc
    cho_solve_into(Ls, rhs, lam2)
    _matvec_into(WA, lam2, pose_rate, 1.0)
    for i in range(6):
        pose_rate[i] += u[i]
    _matvec_into(A1, pose_rate, tau, 1.0)
    _matvec_into(L2, tau, lam1, -1.0)
    return True


@_jit
def _task_residual(A2, alpha, pose_rate):
    s2 = 0.0
    for i in range(A2.shape[0]):
        s = alpha[i]
        for j in range(6):
            s -= A2[i, j] * pose_rate[j]
        s2 += s * s
    return np.sqrt(s2)
