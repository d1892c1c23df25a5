"""Small dense linear algebra: Cholesky, LU, the symmetric eigenvalue and condition code."""

from __future__ import annotations

import numpy as np

from .jit import _jit, _mat, interpreted_as
from .layout import CONDITION_WORK

# Cholesky pivots below this fraction of the largest diagonal entry count as singular: a
# principal block of the PSD network matrix is then rank deficient (redundant limits), and
# the polish falls back to least squares.
_CHOL_REL_PIVOT = 1e-13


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


@_jit
def _matmul3_into(A, B, out):
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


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
        _matvec_into(A, v, w, 1.0)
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


def _matvec_slices(A, x, out, scale=1.0):
    """:func:`_matvec_into` on slices (its form as Python, :func:`.jit.interpreted_as`):
    the same sums in the same order, a column of ``A`` at a time."""
    acc = np.zeros(A.shape[0])
    for j in range(A.shape[1]):
        acc += A[:, j] * x[j]
    if scale != 1.0:
        acc *= scale
    out[:A.shape[0]] = acc


@_jit
@interpreted_as(_matvec_slices)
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
def _condition_warm(J, guess_max, guess_min, work):
    """``(cond₂(J), λ_max(JᵀJ), λ_min(JᵀJ))``: one tridiagonalisation of ``JᵀJ``, then the
    top of ``T`` and of ``−T`` by :func:`_tridiagonal_top`, each warm from its guess when
    ``> 0``. Squaring costs precision only near singularity (relative error ~1e-16·cond² in
    σ_min²), which is enough to compare with thresholds of 1e6 or so; ``inf`` for a
    singular ``J``. ``work``: ``CONDITION_WORK`` floats of scratch."""
    ws = work[:CONDITION_WORK]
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
    return _condition_warm(J, 0.0, 0.0, np.empty(CONDITION_WORK))[0]
