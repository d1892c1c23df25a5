"""One sampled controller tick: build, solve (degrading gracefully), clip; the packed form."""

from __future__ import annotations

import numpy as np

from .certificate import CERT_FEASIBLE, CERT_INFEASIBLE, CERT_UNKNOWN, box_task_certificate
from .jit import _jit, _mat
from .kinematics import jacobian_into
from .layout import (
    D_CMAX,
    D_CMIN,
    D_LIMITS,
    D_RELAXED,
    D_SIZE,
    F_COND,
    F_GAIN,
    F_ORIENT,
    F_RHO,
    F_SIZE,
    F_TOL,
    I_CHECK,
    I_DETECT,
    I_MAX_ITER,
    I_POLISH,
    I_PROBE,
    I_SIZE,
    IW_IOPT,
    IW_K,
    O_CLIP,
    O_COND,
    O_ITER,
    O_KKT,
    O_SIZE,
    O_STATUS,
    O_TASK,
    TICK_MAX_ITER,
    TICK_OPTIMAL,
    TICK_RELAXED,
    memo_size,
    network_solve_work,
    tick_work,
)
from .linalg import _condition_warm
from .network import equilibrium_into, network_matrices_into, tick_step_size
from .qp import _task_residual, affine_limits_into
from .relaxed import RELAXED_RTOL, RHO_RATIO, relaxed_equilibrium_into
from .tasks import position_task_into, preferred_rate_into
from .trajectories import TRAJ_NONE, TRAJ_SIZE, trajectory_at_into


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
