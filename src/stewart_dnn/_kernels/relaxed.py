"""Infeasible tasks (note 8): the relaxed QP, its active set and its primal."""

from __future__ import annotations

import numpy as np

from .jit import _copy1, _jit, _mat, runtime
from .layout import (
    RELAXED_PRIMAL_WORK,
    active_set_work,
    relaxed_equilibrium_work,
    solve_unclamped_work,
)
from .linalg import lu_solve_into
from .network import _solve_unclamped, equilibrium_into, fresh_polish_memo, kkt_at_state


@_jit
def _relax_diagonal(M, m, delta):
    for i in range(6, 6 + m):
        M[i, i] += delta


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
# Above this many times the tick's own tolerance (in the rig's units, so that a rig in
# millimetres says the same), a relaxed answer is no longer reported as "relaxed" but as
# "inaccurate" (TICK_INACCURATE): the roundoff allowance above grows with ‖x‖∞ without
# limit (ρ × a target kilometres away), and an answer that far from its own QP's optimum
# must say so; its command is still clipped into the box. 1e-5 m/s at the default 1e-9.
RELAXED_TOL_FACTOR = 1e4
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
    nsw = solve_unclamped_work(n)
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
        _solve_unclamped(M, c, n, inW, y, work, runtime(False))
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
            _solve_unclamped(M, c, n, inW, x, work, runtime(True))
            for i in range(n_free, n):
                if x[i] < 0.0:
                    x[i] = 0.0
            return it + 1
        inW[leave] = False
    return passes


@_jit
def relaxed_equilibrium_into(x_rel, qp, lmax, rho, tol, max_iter, check, polish, ans, work=None):
    """The relaxed QP (note 8) of the :data:`TickQP` ``qp`` by the same network:
    ``M + ρ⁻¹ E_λ2`` (the task rows get a ``1/ρ`` diagonal; ``qp.M`` is restored on return).
    Its rest point is found by :func:`active_set_into` (each pass counted as a step) and
    accepted if it meets ``tol``;
    else the dynamics go on with step ``1/(λ_max + ρ⁻¹)`` (an upper bound of the relaxed
    ``λ_max``) and the polish. The tolerance is :func:`relaxed_tolerance` of the answer.
    Returns ``(iterations, residual, tolerance)``; the answer is written to the
    :data:`Answer` ``ans``. ``work``: float scratch of :func:`relaxed_equilibrium_work` (None:
    allocated)."""
    M, c, G = qp.M, qp.c, qp.G
    m = qp.A2.shape[0]
    n_free = 6 + m
    n = x_rel.shape[0]
    inv_rho = 1.0 / rho
    wk = np.empty(relaxed_equilibrium_work(n, n_free)) if work is None else work
    xt = wk[:n]
    rest = wk[n:relaxed_equilibrium_work(n, n_free)]
    _relax_diagonal(M, m, inv_rho)
    _copy1(xt, x_rel)
    used = active_set_into(xt, M, c, n_free, min(ACTIVE_SET_PASSES, max_iter), rest)
    res = kkt_at_state(xt, qp, inv_rho, ans)
    tol0 = tol
    tol = relaxed_tolerance(xt, G, tol0)
    if res > tol and used < max_iter:
        # a warm start whose free set is degenerate (two rows bounding one leg the same way)
        # can stall the active set: start it again from μ = 0, λ = 0
        xt[:] = 0.0
        used += active_set_into(xt, M, c, n_free, min(ACTIVE_SET_PASSES, max_iter - used),
                                rest)
        res = kkt_at_state(xt, qp, inv_rho, ans)
        tol = relaxed_tolerance(xt, G, tol0)
    if res <= tol or used >= max_iter:
        _copy1(x_rel, xt)
        _relax_diagonal(M, m, -inv_rho)
        if res <= tol:
            relaxed_primal_into(xt, qp, rho, n_free, ans, rest)
        return used, res, tol
    sr = min(1.0, 1.0 / (lmax + inv_rho))
    it, res = equilibrium_into(x_rel, qp, n_free, sr, tol, max_iter - used, check, polish, ans,
                               inv_rho, fresh_polish_memo(rest, n, n_free), rest)
    _relax_diagonal(M, m, -inv_rho)
    if res <= tol:
        relaxed_primal_into(x_rel, qp, rho, n_free, ans, rest)
    return used + it, res, tol


# A relaxed answer's primal, recomputed on its active set, replaces the one recovered from
# the multipliers when it keeps the limits to this (m/s; round-off of a 1 m/s rate) and
# moves τ by at most RELAXED_PRIMAL_MOVE relative (a sanity bound: the active set is the
# dual's, so the two agree but for the round-off being removed).
RELAXED_PRIMAL_SLACK = 1e-12
RELAXED_PRIMAL_MOVE = 1e-3


@_jit
def relaxed_primal_into(x, qp, rho, n_free, ans, work=None):
    """The primal of a relaxed rest point ``x`` of the :data:`QPArrays` (or :data:`TickQP`)
    ``qp`` (note 8), solved on its active set; it replaces ``ans.pose_rate``,
    ``ans.tau_solver``.

    ``π̇ = G x`` recovered from multipliers of size ρ × the task residual carries an
    absolute error of about ``‖x‖∞ ε ‖G‖∞`` (``relaxed_tolerance``): 1e-6 m/s on a target
    metres out of reach. With the rows whose ``μ > 0`` held as equalities ``C π̇ = d``, the
    relaxed primal is the KKT system ``[H, Cᵀ; C, 0] [π̇; ν] = [g; d]``, ``H = Λ1 + A1ᵀΛ2A1 +
    ρA2ᵀA2``, ``g = Λ1π̇_r + ρA2ᵀα``, by LU with partial pivoting after scaling ``C`` and
    ``d`` by ``√max H_ii`` (unscaled, ``H ~ ρ`` against ``C ~ 1`` gives a condition number of
    3e14 on the 5 m circle; scaled, ≤ 4e7, and τ to 4e-13 m/s). ``pose_rate``, ``tau`` are
    replaced when the answer keeps every limit (``RELAXED_PRIMAL_SLACK``) and agrees with
    them (``RELAXED_PRIMAL_MOVE``); a singular system (dependent active rows: a locked leg)
    keeps them. Returns whether it replaced. ``work``: ``RELAXED_PRIMAL_WORK`` floats of
    scratch (None: allocated)."""
    A1, A2, alpha, pose_rate_ref, B, b, L1, L2 = (qp.A1, qp.A2, qp.alpha, qp.pose_rate_ref, qp.B,
                                                  qp.b, qp.L1, qp.L2)
    pose_rate, tau = ans.pose_rate, ans.tau_solver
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
            g += L1[i, j] * pose_rate_ref[j]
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
        pose_rate[i] = sol[i]
        tau[i] = t_new[i]
    return True


# How far beyond the relaxed QP's multiplier scale (see implausible_state) a warm state may
# be before it is taken for corrupt: room for the amplification through A1 = J and B.
STATE_RESET_FACTOR = 100.0


@_jit
def implausible_state(x, x_rel, qp, rho, ceiling):
    """Whether the warm states ``x``, ``x_rel`` are larger than any answer of this tick's QP
    can be, by ``STATE_RESET_FACTOR``: ``max(‖x‖∞, ‖x_rel‖∞) > F (ρ‖α‖₂ + w (max(‖b‖∞,
    ‖π̇_r‖∞) + 1))``, ``w = ‖Λ1‖∞ + ‖Λ2‖∞``.

    The reasoning (note 8): ``π̇ = 0``, ``τ = 0`` keeps every box limit with ``b ≥ 0`` (every
    leg within its stroke), so the relaxed optimum's objective is at most ``½ρ‖α‖² +
    ½π̇_rᵀΛ1π̇_r`` and its task residual ``r`` at most ``‖α‖₂`` (plus ``O(ρ^-½)``): its task
    multipliers ``λ2 = ρ (A2π̇ − α)`` are at most ``ρ‖α‖₂``. The stationarity of eq (23) in
    ``τ`` and ``π̇`` (``Λ2τ + λ1 + Bᵀμ = 0``, ``Λ1(π̇ − π̇_r) = A1ᵀλ1 − A2ᵀλ2``) ties
    ``λ1`` and ``μ`` to ``λ2`` and to the weights times the rates the limits allow; the
    factor leaves room for the conditioning of ``A1`` in that tie. A feasible eq (23) is
    accepted only where its relaxed residual shrinks like ``1/ρ`` (its ``λ2`` within the
    same scale). A state above ``ceiling`` (or not finite) is left to the tick's own check
    (TICK_FAILED). Called on a tick out of steps only: a normal tick pays nothing."""
    a2 = 0.0
    for i in range(qp.alpha.shape[0]):
        a2 += qp.alpha[i] * qp.alpha[i]
    bm = 1.0
    for i in range(qp.b.shape[0]):
        bm = max(bm, abs(qp.b[i]) + 1.0)
    for i in range(6):
        bm = max(bm, abs(qp.pose_rate_ref[i]) + 1.0)
    w = 0.0
    for i in range(6):
        r1 = 0.0
        r2 = 0.0
        for j in range(6):
            r1 += abs(qp.L1[i, j])
            r2 += abs(qp.L2[i, j])
        w = max(w, r1 + r2)
    bound = STATE_RESET_FACTOR * (rho * np.sqrt(a2) + w * bm)
    xm = 0.0
    for i in range(x.shape[0]):
        xm = max(xm, abs(x[i]), abs(x_rel[i]))
    return bound < xm <= ceiling
