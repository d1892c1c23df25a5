"""Whole sampled loops (controller + kinematic plant), for one platform and for a batch."""

from __future__ import annotations

import numpy as np
from numba import prange

from .jit import _jit, _pjit
from .layout import (
    ACC_AFTER_ANY,
    ACC_CLIP_MAX,
    ACC_CLIPPED,
    ACC_COND_MAX,
    ACC_ENERGY,
    ACC_ERR_FINAL,
    ACC_ERR_MAX,
    ACC_ERR_MAX_AFTER,
    ACC_ERR_MAX_SETTLE,
    ACC_ERR_SQ,
    ACC_ITER_MAX,
    ACC_ITER_SUM,
    ACC_KKT_MAX,
    ACC_MAX_ITER_TICKS,
    ACC_OBJ_PREV,
    ACC_RELAXED,
    ACC_SINGULAR,
    ACC_TASK_MAX,
    ACC_TAU_SENT_MAX,
    ACC_TAU_SOLVER_MAX,
    ACC_TICKS,
    CLIP_ROUNDOFF,
    D_LIMITS,
    F_COND,
    F_TOL,
    O_CLIP,
    O_COND,
    O_ITER,
    O_KKT,
    O_SIZE,
    O_STATUS,
    O_TASK,
    PLANT_STEP_WORK,
    RUN_OK,
    SETTLE_S,
    TICK_MAX_ITER,
    TICK_OPTIMAL,
    TICK_RELAXED,
    TRANSIENT_S,
    tick_work,
)
from .network import network_constants_into
from .plant import plant_step
from .tick import controller_tick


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
