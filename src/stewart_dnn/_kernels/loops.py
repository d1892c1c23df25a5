"""Whole sampled loops (controller + kinematic plant), for one platform and for a batch."""

from __future__ import annotations

import numpy as np
from numba import prange

from .jit import _jit, _jit_inline, _mat, _pjit
from .layout import (
    ACC_AFTER_ANY,
    ACC_AXIS_AFTER,
    ACC_AXIS_MAX,
    ACC_CLIP_MAX,
    ACC_CLIPPED,
    ACC_COND_MAX,
    ACC_ENERGY,
    ACC_ERR_FINAL,
    ACC_ERR_MAX,
    ACC_ERR_MAX_AFTER,
    ACC_ERR_MAX_SETTLE,
    ACC_ERR_SQ,
    ACC_FAILED,
    ACC_INACCURATE,
    ACC_INVALID_INPUT,
    ACC_ITER_MAX,
    ACC_ITER_SUM,
    ACC_KKT_MAX,
    ACC_MAX_ITER_TICKS,
    ACC_OBJ_PREV,
    ACC_ORIENT_AFTER,
    ACC_ORIENT_MAX,
    ACC_RELAXED,
    ACC_SCRATCH,
    ACC_SCRATCH_SIZE,
    ACC_SINGULAR,
    ACC_STATE_RESETS,
    ACC_TASK_MAX,
    ACC_TAU_SENT_MAX,
    ACC_TAU_SOLVER_MAX,
    ACC_TICKS,
    BATCH_STATUS,
    BATCH_TICKS,
    CLIP_ROUNDOFF,
    D_LIMITS,
    F_COND,
    F_TOL,
    FAULT_ETA,
    FAULT_GLITCH,
    FAULT_LEG,
    FAULT_TICK,
    I_SOLVER,
    IW_IOPT,
    IW_K,
    IW_M,
    IW_SPEED_ROWS,
    O_CLIP,
    O_COND,
    O_ITER,
    O_KKT,
    O_RESET,
    O_SIZE,
    O_STATUS,
    O_TASK,
    PIN_PD,
    PIN_POSE,
    PLANT_CAP,
    PLANT_P,
    PLANT_R,
    POSE_P,
    POSE_R,
    POSE_SIZE,
    REC_OBJECTIVE,
    REC_OUT,
    REC_POSE,
    REC_R,
    REC_TAU,
    REC_TAU_SOLVER,
    REC_X,
    RUN_OK,
    SEG_B0,
    SEG_FOPT,
    SEG_L1,
    SEG_L2,
    SEG_OUT,
    SEG_PIN,
    SEG_POSE_RATE,
    SEG_POSE_RATE_REF,
    SEG_TASKS,
    SEG_TAU,
    SEG_TAU_SOLVER,
    SEG_TICK_STATE,
    SEG_X,
    SEG_X_REL,
    SETTLE_S,
    SOLVER_DNN,
    TICK_FAILED,
    TICK_INACCURATE,
    TICK_INVALID_INPUT,
    TICK_MAX_ITER,
    TICK_OPTIMAL,
    TICK_RELAXED,
    TP_T,
    TRANSIENT_S,
    segment,
)
from .plant import plant_step_packed
from .tasks import point_task_error_into, task_angle_errors_into
from .tick import controller_tick, neural_controller_tick


@_jit
def _apply_faults(i, faults, speed_rows, b0, cap, p):
    """Faults due at tick ``i`` (rows of ``faults``, FAULT_*): the leg's speed rows of ``b0``
    (``speed_rows``, IW_SPEED_ROWS) become its new bound (0 when locked) for the controller,
    and the plant's ``cap`` likewise; a sensor glitch (FAULT_GLITCH) writes its value into
    every entry of the measured position ``p``. Returns whether any limit changed."""
    due = False
    for f in range(faults.shape[0]):
        if faults[f, FAULT_TICK] == i:
            leg = int(faults[f, FAULT_LEG])
            eta = faults[f, FAULT_ETA]
            if leg == FAULT_GLITCH:
                for q in range(3):
                    p[q] = eta
                continue
            cap[leg] = eta
            due = True
            for q in range(2):
                row = speed_rows[2 * leg + q]
                if row >= 0:
                    b0[row] = eta
    return due


@_jit_inline
def _run_ticks(tick, ctrl, iw, plant, faults, dt, traj, i0, n_total, rec, acc, record_series):
    """The body of :func:`sampled_loop` with the controller tick ``tick`` (a compiled tick
    function of the buffers ``(ctrl, iw)``): inlined into each loop, so that the network's
    loop and the neural solvers' are compiled apart (docs/neural-solvers.md)."""
    n = 6 + iw[IW_M] + iw[IW_K]
    prog = segment(ctrl, iw, SEG_TASKS)  # a task program evaluates its own references
    speed_rows = iw[IW_SPEED_ROWS:IW_SPEED_ROWS + 12]
    pin = segment(ctrl, iw, SEG_PIN)
    b0 = segment(ctrl, iw, SEG_B0)
    tick_state = segment(ctrl, iw, SEG_TICK_STATE)
    fopt = segment(ctrl, iw, SEG_FOPT)
    L1 = _mat(segment(ctrl, iw, SEG_L1), 6, 6)
    L2 = _mat(segment(ctrl, iw, SEG_L2), 6, 6)
    pose_rate = segment(ctrl, iw, SEG_POSE_RATE)
    pose_rate_ref = segment(ctrl, iw, SEG_POSE_RATE_REF)
    tau_solver = segment(ctrl, iw, SEG_TAU_SOLVER)
    tau = segment(ctrl, iw, SEG_TAU)
    out = segment(ctrl, iw, SEG_OUT)
    x = segment(ctrl, iw, SEG_X)
    x_rel = segment(ctrl, iw, SEG_X_REL)
    cap = plant[PLANT_CAP:PLANT_CAP + 6]
    pose = plant[PLANT_P:PLANT_P + POSE_SIZE]
    lengths = plant[PLANT_R:PLANT_R + 6]
    p = pose[POSE_P:POSE_P + 3]  # where the platform is (the errors are the plant's)
    measured = pin[PIN_POSE + POSE_P:PIN_POSE + POSE_P + 3]
    pd = pin[PIN_PD:PIN_PD + 3]
    # a task program's error is its first point task's, p_d − (p + R e'): accumulated as
    # (err, 0) in place of (p_d, p) (the same arithmetic: err − 0 = err)
    scratch = acc[ACC_SCRATCH:ACC_SCRATCH + ACC_SCRATCH_SIZE]
    for q in range(ACC_SCRATCH_SIZE):
        scratch[q] = 0.0
    task_err = scratch[0:3]
    origin = scratch[3:6]
    angles = scratch[6:8]  # its orientation and axis errors (task_angle_errors_into)
    angle_work = scratch[8:20]
    R = _mat(pose[POSE_R:POSE_R + 9], 3, 3)
    nt = traj.shape[0]
    for j in range(nt):
        i = i0 + j
        for q in range(POSE_SIZE):
            pin[PIN_POSE + q] = pose[q]
        if _apply_faults(i, faults, speed_rows, b0, cap, measured):
            tick_state[D_LIMITS] = 1.0
        for q in range(6):
            pin[PIN_PD + q] = traj[j, q]
        if prog.shape[0] > 0:
            prog[TP_T] = i * dt
        tick(ctrl, iw)
        obj = 0.0  # eq (23a), with the preferred rate of note 9 where there is one
        for q in range(6):
            for u in range(6):
                obj += 0.5 * (pose_rate[q] - pose_rate_ref[q]) * L1[q, u] \
                    * (pose_rate[u] - pose_rate_ref[u]) \
                    + 0.5 * tau_solver[q] * L2[q, u] * tau_solver[u]
        if record_series:
            row = rec[j]
            for q in range(POSE_SIZE):
                row[REC_POSE + q] = pose[q]
            for q in range(6):
                row[REC_R + q] = lengths[q]
                row[REC_TAU + q] = tau[q]
                row[REC_TAU_SOLVER + q] = tau_solver[q]
            xs = x_rel if out[O_STATUS] == TICK_RELAXED or out[O_STATUS] == TICK_INACCURATE \
                else x
            for q in range(n):
                row[REC_X + q] = xs[q]
            row[REC_OBJECTIVE] = obj
            for q in range(O_SIZE):
                row[REC_OUT + q] = out[q]
        if prog.shape[0] > 0:
            task_angle_errors_into(prog, R, angles, angle_work)
            _accumulate_angles(acc, i * dt, angles)
        if prog.shape[0] > 0 and point_task_error_into(prog, p, R, task_err):
            _accumulate(acc, i, dt, origin, task_err, tau, tau_solver, obj, out, fopt[F_COND],
                        fopt[F_TOL])
        else:
            _accumulate(acc, i, dt, p, pd, tau, tau_solver, obj, out, fopt[F_COND],
                        fopt[F_TOL])
        if i < n_total - 1:
            status = plant_step_packed(plant, tau, dt)
            if status != RUN_OK:
                return status, j + 1
    return RUN_OK, nt


@_jit
def sampled_loop(ctrl, iw, plant, faults, dt, traj, i0, n_total, rec, acc, record_series):
    """Run ticks ``i0 .. i0 + len(traj) − 1`` of a sampled run of one platform.

    ``ctrl`` is the controller's packed buffer (layout ``iw``: the tick of
    :meth:`Controller.step_arrays`, :func:`controller_tick`), ``plant`` the kinematic plant's
    (PLANT_*); their states (network states, pose, lengths, limits and leg caps as faults
    change them) carry from chunk to chunk in them. ``traj`` holds the trajectory's samples
    ``[p_d, ṗ_d]`` for these ticks (computed beforehand, in chunks); a controller with a task
    program (TP_*) evaluates its references itself at ``t = i dt`` (``traj`` is then
    unused). Faults (rows of ``faults``, FAULT_*) take effect at their tick (a sensor
    glitch is what the controller reads, not where the platform is: the errors are the
    plant's). With ``record_series`` every tick is written to its row of ``rec`` (row =
    tick within the chunk, REC_*); the running metrics are always accumulated in ``acc``
    (``ACC_*``). The plant moves after every tick but the
    run's last (``n_total`` ticks in all).

    Returns ``(status, ticks_done)``: ``status`` a ``RUN_*`` code.
    """
    return _run_ticks(controller_tick, ctrl, iw, plant, faults, dt, traj, i0, n_total, rec,
                      acc, record_series)


@_jit
def neural_sampled_loop(ctrl, iw, plant, faults, dt, traj, i0, n_total, rec, acc,
                        record_series):
    """:func:`sampled_loop` of a controller with a neural solver of
    ``docs/neural-solvers.md`` (``iopt[I_SOLVER]``, not SOLVER_DNN;
    :func:`~stewart_dnn._kernels.tick.neural_controller_tick`): compiled apart from
    :func:`sampled_loop`, so that neither's first run compiles the other's tick."""
    return _run_ticks(neural_controller_tick, ctrl, iw, plant, faults, dt, traj, i0, n_total,
                      rec, acc, record_series)


@_jit
def _accumulate_angles(acc, t, angles):
    """A task stack's orientation and axis errors (rad; < 0: the stack has no such task)."""
    if angles[0] >= 0.0:
        acc[ACC_ORIENT_MAX] = max(acc[ACC_ORIENT_MAX], angles[0])
        if t > TRANSIENT_S:
            acc[ACC_ORIENT_AFTER] = max(acc[ACC_ORIENT_AFTER], angles[0])
    if angles[1] >= 0.0:
        acc[ACC_AXIS_MAX] = max(acc[ACC_AXIS_MAX], angles[1])
        if t > TRANSIENT_S:
            acc[ACC_AXIS_AFTER] = max(acc[ACC_AXIS_AFTER], angles[1])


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
    elif out[O_STATUS] == TICK_INACCURATE:  # relaxed too: counted there, and apart
        acc[ACC_RELAXED] += 1.0
        acc[ACC_INACCURATE] += 1.0
    elif out[O_STATUS] == TICK_MAX_ITER:
        acc[ACC_MAX_ITER_TICKS] += 1.0
    elif out[O_STATUS] == TICK_INVALID_INPUT:
        acc[ACC_INVALID_INPUT] += 1.0
    elif out[O_STATUS] == TICK_FAILED:
        acc[ACC_FAILED] += 1.0
    acc[ACC_STATE_RESETS] += out[O_RESET]
    if out[O_STATUS] != TICK_OPTIMAL:
        acc[ACC_TASK_MAX] = max(acc[ACC_TASK_MAX], out[O_TASK])
    acc[ACC_COND_MAX] = max(acc[ACC_COND_MAX], out[O_COND])
    if cond_threshold > 0.0 and out[O_COND] > cond_threshold:
        acc[ACC_SINGULAR] += 1.0


@_pjit
def batch_loop(ctrl, iw, plant, faults, dt, traj, i0, n_total, rec, acc, runs, record_series):
    """:func:`sampled_loop` for N platforms in lockstep, parallel over platforms.

    Every array has a leading axis N: the controllers' buffers padded to the largest
    (``iw[i]`` is platform ``i``'s layout), the faults padded with tick -1, the records'
    states with zeros. ``runs[i]`` (BATCH_*) holds platform ``i``'s status and ticks done: a
    platform whose run fails stops (its status a ``RUN_*`` code) and the others go on.
    """
    N = ctrl.shape[0]
    for i in prange(N):
        if runs[i, BATCH_STATUS] != RUN_OK:
            continue
        st, done = sampled_loop(ctrl[i], iw[i], plant[i], faults[i], dt, traj[i], i0, n_total,
                                rec[i], acc[i], record_series)
        runs[i, BATCH_TICKS] += done
        runs[i, BATCH_STATUS] = st


@_pjit
def neural_batch_loop(ctrl, iw, plant, faults, dt, traj, i0, n_total, rec, acc, runs,
                      record_series):
    """:func:`batch_loop` of a batch with a neural solver among its controllers: each
    platform's loop is its solver kind's (:func:`neural_sampled_loop`, or
    :func:`sampled_loop` for the dual network: a batch may mix them)."""
    N = ctrl.shape[0]
    for i in prange(N):
        if runs[i, BATCH_STATUS] != RUN_OK:
            continue
        if iw[i, IW_IOPT + I_SOLVER] == SOLVER_DNN:
            st, done = sampled_loop(ctrl[i], iw[i], plant[i], faults[i], dt, traj[i], i0,
                                    n_total, rec[i], acc[i], record_series)
        else:
            st, done = neural_sampled_loop(ctrl[i], iw[i], plant[i], faults[i], dt, traj[i],
                                           i0, n_total, rec[i], acc[i], record_series)
        runs[i, BATCH_TICKS] += done
        runs[i, BATCH_STATUS] = st
