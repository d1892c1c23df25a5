"""One sampled controller tick: build, solve (degrading gracefully), clip; the packed form."""

from __future__ import annotations

import numpy as np

from .actuation import actuator_jacobian_into
from .certificate import CERT_FEASIBLE, CERT_INFEASIBLE, CERT_UNKNOWN, box_task_certificate
from .jit import _copy1, _jit, _jit_inline, _mat, runtime
from .layout import (
    D_CMAX,
    D_CMIN,
    D_LIMITS,
    D_RELAXED,
    F_COND,
    F_GAIN,
    F_ORIENT,
    F_ORTHO_TOL,
    F_REACH,
    F_RHO,
    F_SIGMA,
    F_TOL,
    GUARD_FAR,
    GUARD_NOT_ROTATION,
    GUARD_OK,
    GUARD_POSITION,
    GUARD_REFERENCE,
    GUARD_ROTATION,
    GUARD_STATE,
    GUARD_TIME,
    I_CHECK,
    I_DETECT,
    I_MAX_ITER,
    I_POLISH,
    I_PREVIOUS,
    I_PROBE,
    I_SIZE,
    I_SOLVER,
    IW_IOPT,
    IW_K,
    IW_M,
    O_CLIP,
    O_COND,
    O_ITER,
    O_KKT,
    O_RESET,
    O_STATUS,
    O_TASK,
    PIN_PD,
    PIN_POSE,
    PIN_VD,
    POSE_P,
    POSE_R,
    POSE_SIZE,
    SEG_A,
    SEG_A2,
    SEG_ACT,
    SEG_ALPHA,
    SEG_B,
    SEG_B0,
    SEG_B_PRIME,
    SEG_BOUND,
    SEG_C,
    SEG_FOPT,
    SEG_G,
    SEG_GRAM,
    SEG_GRAM_LIMITS,
    SEG_J,
    SEG_KKT,
    SEG_L1,
    SEG_L2,
    SEG_M,
    SEG_M_LIMITS,
    SEG_NEURAL,
    SEG_NEURAL_WORK,
    SEG_OFFSET,
    SEG_OUT,
    SEG_P,
    SEG_PIN,
    SEG_POSE_RATE,
    SEG_POSE_RATE_REF,
    SEG_R,
    SEG_ROWLEG,
    SEG_RREF,
    SEG_S,
    SEG_TASKS,
    SEG_TAU,
    SEG_TAU_SOLVER,
    SEG_TICK_STATE,
    SEG_TRAJ,
    SEG_W1,
    SEG_W2,
    SEG_WORK,
    SEG_X,
    SEG_X_REL,
    TICK_FAILED,
    TICK_INACCURATE,
    TICK_INVALID_INPUT,
    TICK_MAX_ITER,
    TICK_OPTIMAL,
    TICK_RELAXED,
    TP_T,
    network_solve_work,
    polish_memo_size,
    segment,
)
from .linalg import _condition_warm
from .network import equilibrium_into, fresh_polish_memo, network_matrices_into, tick_step_size
from .neural import NetAnswer, neural_solve
from .qp import (
    Answer,
    NetworkConstants,
    QPArrays,
    TickQP,
    _task_residual,
    affine_limits_into,
    previous_command_into,
)
from .relaxed import (
    RELAXED_RTOL,
    RELAXED_TOL_FACTOR,
    RHO_RATIO,
    implausible_state,
    relaxed_equilibrium_into,
)
from .tasks import (
    position_task_into,
    preferred_rate_into,
    task_references_into,
    task_stack_into,
)
from .trajectories import TRAJ_NONE, trajectory_at_into


@_jit
def _feasible_steps(x, qp, s, tol, steps, check, polish, ans, memo, work):
    """At most ``steps`` Euler steps of eq (33) towards eq (23)'s rest point
    (:func:`equilibrium_into`)."""
    return equilibrium_into(x, qp, 6 + qp.A2.shape[0], s, tol, steps, check, polish, ans, 0.0,
                            memo, work)


@_jit
def _relaxed_steps(x_rel, qp, lmax, rho, tol, steps, check, polish, ans, work):
    """At most ``steps`` steps towards the relaxed QP's rest point at ``rho`` (note 8,
    :func:`relaxed_equilibrium_into`)."""
    return relaxed_equilibrium_into(x_rel, qp, lmax, rho, tol, steps, check, polish, ans, work)


@_jit
def _certificate(qp, work):
    return box_task_certificate(qp.A1, qp.A2, qp.alpha, qp.B, qp.b, qp.rowleg, work)


@_jit
def _detect(qp, x, x_rel, xt, tick_state, s, tol, iopt, ans, memo, ew):
    """The first part of :func:`network_solve` with the relaxation on: the warm state into
    ``xt`` (``x``, or ``x_rel`` after a relaxed tick), the certificate when it is due (after a
    relaxed tick or a change of the limits), then the detection (or probe) steps of eq (33).
    Returns the steps spent, the KKT residual, the certificate (CERT_*) and whether the last
    tick's relaxed verdict still stands."""
    budget = iopt[I_MAX_ITER]
    check = iopt[I_CHECK]
    polish = iopt[I_POLISH] != 0
    relaxed_before = tick_state[D_RELAXED] != 0.0
    _copy1(xt, x_rel if relaxed_before else x)
    cert = CERT_UNKNOWN
    if relaxed_before or tick_state[D_LIMITS] != 0.0:
        # after a relaxed tick, or when a fault has just changed the limits
        cert = _certificate(qp, ew)
    tick_state[D_LIMITS] = 0.0
    if relaxed_before and cert == CERT_FEASIBLE:
        # back within reach: the full detection budget, from the last eq-(23) state
        # (the relaxed one carries multipliers of ρ × the residual it had)
        relaxed_before = False
        _copy1(xt, x)
    it = 0
    res = np.inf
    memo[:] = False
    if cert != CERT_INFEASIBLE:
        first = min(iopt[I_PROBE] if relaxed_before else iopt[I_DETECT], budget)
        # On a tick not yet known to be infeasible the certificate is taken once the
        # probe's steps have not sufficed: an infeasible task then costs the probe, not
        # the detection budget. The run then resumes exactly where it stopped (memo).
        split = max(check, (iopt[I_PROBE] // check) * check)
        if not relaxed_before and cert == CERT_UNKNOWN and split < first:
            it, res = _feasible_steps(xt, qp, s, tol, split, check, polish, ans, memo, ew)
            if res > tol:
                cert = _certificate(qp, ew)
        if res > tol and cert != CERT_INFEASIBLE:
            it2, res = _feasible_steps(xt, qp, s, tol, first - it, check, polish, ans, memo, ew)
            it += it2
    return it, res, cert, relaxed_before


@_jit
def network_solve(qp, x, x_rel, tick_state, s, lmax, fopt, iopt, ans, out, work):
    """Solve one instant's QP with the network, degrading gracefully when it is infeasible.

    When every limit is a per-leg box, :func:`box_task_certificate` decides feasibility
    exactly: after a relaxed tick or a change of the limits (``tick_state[D_LIMITS]``, set by a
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
    ``iopt[I_MAX_ITER]`` steps in all (relaxed passes counted as steps); ``ans`` (an
    :data:`Answer`) receives the outputs of the answer reported (the relaxed one when out of
    steps: it keeps every limit). ``qp``: the tick's :data:`TickQP`; ``s``, ``lmax``: its
    Euler step and step bound (:func:`tick_step_size`). ``work``: float scratch of
    :func:`network_solve_work` (no tick, feasible or relaxed, allocates).
    """
    m = qp.A2.shape[0]
    n_free = 6 + m
    n = x.shape[0]
    nb = (polish_memo_size(n, n_free) + 7) // 8
    ew = work[2 * n + nb:network_solve_work(n, n_free)]
    tol = fopt[F_TOL]
    budget = iopt[I_MAX_ITER]
    check = iopt[I_CHECK]
    polish = iopt[I_POLISH] != 0
    rho = fopt[F_RHO]
    status = TICK_MAX_ITER
    if rho <= 0.0:
        it, res = _feasible_steps(x, qp, s, tol, budget, check, polish, ans,
                                  fresh_polish_memo(ew, n, n_free), ew)
        if res <= tol:
            status = TICK_OPTIMAL
    else:
        xt = work[:n]
        memo = work[2 * n:2 * n + nb].view(np.bool_)[:polish_memo_size(n, n_free)]
        it, res, cert, relaxed_before = _detect(qp, x, x_rel, xt, tick_state, s, tol, iopt,
                                                ans, memo, ew)
        if res <= tol:
            status = TICK_OPTIMAL
        elif cert == CERT_INFEASIBLE and it < budget:
            # proven infeasible: the relaxed QP at ρ, warm from the last relaxed state
            it_r, res, rtol = _relaxed_steps(x_rel, qp, lmax, rho, tol, budget - it, check,
                                             polish, ans, ew)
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
                _copy1(xh, x_rel)
                it_h, res_h, rtol_h = _relaxed_steps(xh, qp, lmax, 0.1 * rho, tol, budget - it,
                                                     check, polish, ans, ew)
                task_h = _task_residual(qp.A2, qp.alpha, ans.pose_rate)
                it += it_h
            it_r, res_r, rtol = _relaxed_steps(x_rel, qp, lmax, rho, tol, max(budget - it, 0),
                                               check, polish, ans, ew)
            task_r = _task_residual(qp.A2, qp.alpha, ans.pose_rate)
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
                it3, res = _feasible_steps(xt, qp, s, tol, budget - it, check, polish, ans,
                                           memo, ew)
                it += it3
                if res <= tol:
                    status = TICK_OPTIMAL
            if status == TICK_MAX_ITER:
                res = res_r
                # the safest answer at hand: the relaxed one keeps every limit
                _relaxed_steps(x_rel, qp, lmax, rho, tol, runtime(0), check, runtime(False), ans,
                               ew)
        if status == TICK_OPTIMAL:
            tick_state[D_RELAXED] = 0.0
            _copy1(x, xt)
            _copy1(x_rel, xt)
        elif status == TICK_RELAXED:
            tick_state[D_RELAXED] = 1.0
        elif cert != CERT_INFEASIBLE:
            _copy1(x, xt)  # out of steps: the next tick goes on from where this one stopped
    reset = 0.0
    if status == TICK_MAX_ITER and rho > 0.0 and implausible_state(x, x_rel, qp, rho,
                                                                 STATE_BOUND):
        # a warm state no answer of this QP has: discarded as by safe_stop (a pending change
        # of the limits kept), so that the next tick starts as a fresh controller's would
        _zero(x)
        _zero(x_rel)
        limits = tick_state[D_LIMITS]
        _zero(tick_state)
        tick_state[D_LIMITS] = limits
        reset = 1.0
    if status == TICK_RELAXED and res > RELAXED_TOL_FACTOR * tol:
        status = TICK_INACCURATE  # the relaxed QP solved only to round-off's allowance
    out[O_RESET] = reset
    out[O_ITER] = it
    out[O_KKT] = res
    out[O_STATUS] = status
    out[O_TASK] = _task_residual(qp.A2, qp.alpha, ans.pose_rate)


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


# The largest entry a sane network state or answer has: far above any multiplier a solve
# makes (ρ × a task residual within the reach bound, 1e12 even for a 30 m rig in mm) and
# far below where the next tick's products of two overflow (1e308).
STATE_BOUND = 1e150


@_jit_inline
def _sane(a):
    """Whether every entry of the 1-D ``a`` is finite and at most ``STATE_BOUND`` in size
    (no early exit: a loop LLVM can vectorise)."""
    bad = False
    for i in range(a.shape[0]):
        bad |= not (abs(a[i]) <= STATE_BOUND)
    return not bad


@_jit_inline
def _zero(a):
    for i in range(a.shape[0]):
        a[i] = 0.0


@_jit_inline
def input_guard(p, R, pd, vd, reach, ortho_tol):
    """What is wrong with a tick's inputs (a GUARD_* code; GUARD_OK: nothing): the measured
    position ``p`` must be finite and within ``reach`` (m) of the base's origin, the measured
    ``R`` finite and a rotation (``max |RᵀR − I| ≤ ortho_tol``, as :class:`Pose` checks,
    and ``det R > 0``), the desired point ``p_d``, ``ṗ_d`` finite. A few dozen flops: every
    tick pays them, so that no tick builds eq (23) from a value that is no pose."""
    for i in range(3):
        if not np.isfinite(p[i]):
            return GUARD_POSITION
    if not p[0] * p[0] + p[1] * p[1] + p[2] * p[2] <= reach * reach:
        return GUARD_FAR
    for i in range(3):
        for j in range(3):
            if not np.isfinite(R[i, j]):
                return GUARD_ROTATION
    err = 0.0
    for i in range(3):
        for j in range(i, 3):
            d = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
            if i == j:
                d -= 1.0
            err = max(err, abs(d))
    det = R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1]) \
        - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0]) \
        + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0])
    if not (err <= ortho_tol and det > 0.0):
        return GUARD_NOT_ROTATION
    for i in range(3):
        if not (np.isfinite(pd[i]) and np.isfinite(vd[i])):
            return GUARD_REFERENCE
    return GUARD_OK


@_jit
def safe_stop(ws, iw, status, iterations):
    """The tick that has no answer (``status`` TICK_INVALID_INPUT or TICK_FAILED, after
    ``iterations`` steps): the command is zero — every leg holds, which every limit of eq
    (22) allows (a leg within its stroke, a locked leg) — and so are π̇, the solver's τ, the
    preferred rate and the KKT residuals; the warm state is discarded as by
    :meth:`Controller.reset` (``x``, ``x_rel``, ``tick_state``; a pending change of the
    limits, D_LIMITS, is kept; a neural solver's state), so the next tick starts as a fresh
    controller's would.
    ``out``: the status, the steps spent, zeros."""
    _zero(segment(ws, iw, SEG_TAU))
    _zero(segment(ws, iw, SEG_TAU_SOLVER))
    _zero(segment(ws, iw, SEG_POSE_RATE))
    _zero(segment(ws, iw, SEG_POSE_RATE_REF))
    _zero(segment(ws, iw, SEG_KKT))
    _zero(segment(ws, iw, SEG_X))
    _zero(segment(ws, iw, SEG_X_REL))
    _zero(segment(ws, iw, SEG_NEURAL))
    tick_state = segment(ws, iw, SEG_TICK_STATE)
    limits = tick_state[D_LIMITS]
    for i in range(tick_state.shape[0]):
        tick_state[i] = 0.0
    tick_state[D_LIMITS] = limits
    out = segment(ws, iw, SEG_OUT)
    _zero(out)
    out[O_STATUS] = status
    out[O_ITER] = iterations


@_jit_inline
def _tick_inputs(ws, iw):
    """The first part of every compiled tick: a task program's references at its time, then
    :func:`input_guard` of the tick's inputs. Returns what was wrong (GUARD_*; GUARD_OK:
    nothing); a refused tick is TICK_INVALID_INPUT (:func:`safe_stop`)."""
    pin = segment(ws, iw, SEG_PIN)
    pose = pin[PIN_POSE:PIN_POSE + POSE_SIZE]
    fopt = segment(ws, iw, SEG_FOPT)
    prog = segment(ws, iw, SEG_TASKS)
    refs_ok = True
    if prog.shape[0] > 0:  # a task program: its references at its time, first
        refs_ok = task_references_into(prog, pin[PIN_PD:PIN_PD + 3], pin[PIN_VD:PIN_VD + 3],
                                       segment(ws, iw, SEG_WORK))
    guard = input_guard(pose[POSE_P:POSE_P + 3], _mat(pose[POSE_R:POSE_SIZE], 3, 3),
                        pin[PIN_PD:PIN_PD + 3], pin[PIN_VD:PIN_VD + 3], fopt[F_REACH],
                        fopt[F_ORTHO_TOL])
    if guard == GUARD_OK and not refs_ok:
        guard = GUARD_REFERENCE
    if guard != GUARD_OK:
        safe_stop(ws, iw, runtime(TICK_INVALID_INPUT), 0.0)
    return guard


@_jit_inline
def _tick_outputs(ws, iw):
    """The last part of every compiled tick, after its solve: a state or answer not finite,
    or beyond ``STATE_BOUND``, is TICK_FAILED (:func:`safe_stop`, GUARD_STATE); else the
    command (:func:`clip_to_rows`) and ``cond(J)``. Returns GUARD_OK or GUARD_STATE."""
    k = iw[IW_K]
    tau_solver = segment(ws, iw, SEG_TAU_SOLVER)
    out = segment(ws, iw, SEG_OUT)
    if not (_sane(segment(ws, iw, SEG_X)) & _sane(segment(ws, iw, SEG_X_REL))
            & _sane(tau_solver) & _sane(segment(ws, iw, SEG_POSE_RATE))
            & _sane(segment(ws, iw, SEG_NEURAL))):
        safe_stop(ws, iw, runtime(TICK_FAILED), out[O_ITER])
        return GUARD_STATE
    out[O_CLIP] = clip_to_rows(tau_solver, _mat(segment(ws, iw, SEG_B), k, 6),
                               segment(ws, iw, SEG_BOUND), segment(ws, iw, SEG_ROWLEG),
                               segment(ws, iw, SEG_TAU))
    cond = 0.0
    if segment(ws, iw, SEG_FOPT)[F_COND] > 0.0:
        tick_state = segment(ws, iw, SEG_TICK_STATE)
        cond, tick_state[D_CMAX], tick_state[D_CMIN] = _condition_warm(
            _mat(segment(ws, iw, SEG_J), 6, 6), tick_state[D_CMAX], tick_state[D_CMIN],
            segment(ws, iw, SEG_WORK))
    out[O_COND] = cond
    return GUARD_OK


@_jit
def controller_tick(ws, iw):
    """One sampled tick of the network controller on its packed buffer ``ws`` (layout
    ``iw``, :func:`~stewart_dnn._kernels.layout.controller_layout`), at the measured pose
    and the desired point ``p_d``, ``ṗ_d`` in its ``pin`` segment (PIN_*): the QP of eq (23)
    assembled (:func:`assemble_packed`), then solved (:func:`solve_packed`). No tick
    allocates. (The neural solvers of ``docs/neural-solvers.md`` tick in
    :func:`neural_controller_tick`, compiled apart, so that this tick's first compile is the
    network's alone.)

    Returns what was wrong (GUARD_*; GUARD_OK: nothing). Inputs that are no pose
    (:func:`input_guard`) are not solved: the tick is TICK_INVALID_INPUT. A solve that leaves
    the network's state or answer non-finite, or finite beyond ``STATE_BOUND`` (a corrupt
    warm start the solve could not bring back), is TICK_FAILED. Either way the command is zero
    and the warm state is discarded (:func:`safe_stop`): a bad tick never poisons the next.
    """
    guard = _tick_inputs(ws, iw)
    if guard != GUARD_OK:
        return guard
    _assemble_pin(ws, iw)
    return solve_packed(ws, iw)


@_jit
def solve_packed(ws, iw):
    """Solve the QP of eq (23) assembled in the packed buffer (``J``, ``r``, ``A2``, ``α``,
    ``B``, ``b``, the preferred rate; by :func:`assemble_packed`, or by the controller's
    Python path for tasks and limits without a compiled form) with the network: its matrices
    (eq 33), :func:`network_solve` from the warm states (relaxation, certificate, note 8),
    then the command ``τ`` clipped into every box limit (:func:`clip_to_rows`), ``cond(J)``
    and the checks of :func:`_tick_outputs`. ``out`` receives iterations, KKT residual,
    clip, status, task residual and condition number (``O_*``). With ``fopt[F_ORIENT] > 0``
    the objective prefers turning back to ``Rref`` (note 9). Returns GUARD_OK or
    GUARD_STATE (TICK_FAILED: the command zero, the warm state discarded)."""
    k = iw[IW_K]
    m = iw[IW_M]
    n = 6 + m + k
    fopt = segment(ws, iw, SEG_FOPT)
    work = segment(ws, iw, SEG_WORK)
    tick_state = segment(ws, iw, SEG_TICK_STATE)
    M = _mat(segment(ws, iw, SEG_M), n, n)
    gram = _mat(segment(ws, iw, SEG_GRAM), 12, 12)
    qp = TickQP(M, segment(ws, iw, SEG_C), _mat(segment(ws, iw, SEG_G), 6, n),
                _mat(segment(ws, iw, SEG_J), 6, 6), _mat(segment(ws, iw, SEG_A2), m, 6),
                segment(ws, iw, SEG_ALPHA), segment(ws, iw, SEG_POSE_RATE_REF),
                _mat(segment(ws, iw, SEG_B), k, 6), segment(ws, iw, SEG_BOUND),
                segment(ws, iw, SEG_ROWLEG), _mat(segment(ws, iw, SEG_L1), 6, 6),
                _mat(segment(ws, iw, SEG_L2), 6, 6))
    network_matrices_into(qp, NetworkConstants(_mat(segment(ws, iw, SEG_W1), 6, 6),
                                               _mat(segment(ws, iw, SEG_W2), 6, 6),
                                               _mat(segment(ws, iw, SEG_M_LIMITS), n, n),
                                               _mat(segment(ws, iw, SEG_GRAM_LIMITS), 6, 6)),
                          gram, work)
    s, lmax = tick_step_size(M, gram, tick_state, work)
    network_solve(qp, segment(ws, iw, SEG_X), segment(ws, iw, SEG_X_REL), tick_state, s, lmax,
                  fopt, np.ascontiguousarray(iw[IW_IOPT:IW_IOPT + I_SIZE]),
                  Answer(segment(ws, iw, SEG_POSE_RATE), segment(ws, iw, SEG_TAU_SOLVER),
                         segment(ws, iw, SEG_KKT)), segment(ws, iw, SEG_OUT), work)
    return _tick_outputs(ws, iw)


@_jit
def neural_controller_tick(ws, iw):
    """:func:`controller_tick` with the neural solver ``iopt[I_SOLVER]`` (SOLVER_*, not the
    dual network) of ``docs/neural-solvers.md`` in place of eq (33): the same inputs and the
    same QP (:func:`assemble_packed`), solved by :func:`neural_solve_packed`. No tick
    allocates."""
    guard = _tick_inputs(ws, iw)
    if guard != GUARD_OK:
        return guard
    _assemble_pin(ws, iw)
    return neural_solve_packed(ws, iw)


@_jit
def neural_solve_packed(ws, iw):
    """:func:`solve_packed` with the neural solver ``iopt[I_SOLVER]``:
    :func:`~stewart_dnn._kernels.neural.neural_solve` from its warm state (the ``neural``
    segment; its multipliers ``[λ1, λ2, μ]`` are written where the network's state is,
    ``x``), then the same command, checks and outputs."""
    m = iw[IW_M]
    fopt = segment(ws, iw, SEG_FOPT)
    iopt = iw[IW_IOPT:IW_IOPT + I_SIZE]
    A2 = _mat(segment(ws, iw, SEG_A2), m, 6)
    alpha = segment(ws, iw, SEG_ALPHA)
    pose_rate = segment(ws, iw, SEG_POSE_RATE)
    out = segment(ws, iw, SEG_OUT)
    qp = QPArrays(_mat(segment(ws, iw, SEG_J), 6, 6), A2, alpha,
                  segment(ws, iw, SEG_POSE_RATE_REF), _mat(segment(ws, iw, SEG_B), iw[IW_K], 6),
                  segment(ws, iw, SEG_BOUND), _mat(segment(ws, iw, SEG_L1), 6, 6),
                  _mat(segment(ws, iw, SEG_L2), 6, 6))
    neural_solve(qp, iopt[I_SOLVER], fopt[F_SIGMA], fopt[F_TOL], iopt[I_MAX_ITER],
                 iopt[I_CHECK], segment(ws, iw, SEG_NEURAL),
                 NetAnswer(pose_rate, segment(ws, iw, SEG_TAU_SOLVER), segment(ws, iw, SEG_X),
                           segment(ws, iw, SEG_KKT)),
                 out, segment(ws, iw, SEG_NEURAL_WORK))
    out[O_TASK] = _task_residual(A2, alpha, pose_rate)
    if out[O_STATUS] == TICK_FAILED:  # the simplified dual network's matrices do not exist
        safe_stop(ws, iw, runtime(TICK_FAILED), out[O_ITER])
        return GUARD_STATE
    return _tick_outputs(ws, iw)


@_jit_inline
def _assemble_pin(ws, iw):
    """:func:`assemble_packed` at the pose and desired point of the ``pin`` segment."""
    pin = segment(ws, iw, SEG_PIN)
    pose = pin[PIN_POSE:PIN_POSE + POSE_SIZE]
    assemble_packed(ws, iw, pose[POSE_P:POSE_P + 3], _mat(pose[POSE_R:POSE_SIZE], 3, 3),
                    pin[PIN_PD:PIN_PD + 3], pin[PIN_VD:PIN_VD + 3])


@_jit_inline
def _packed_inputs(ws, iw, t, p, R):
    """The inputs of :func:`controller_tick_packed`: ``(p, R)`` copied into ``pin``, the
    task program's time, ``p_d(t)``, ``ṗ_d(t)`` of the ``traj`` segment unless it is
    ``TRAJ_NONE``. False (the tick refused, :func:`safe_stop`) for a ``t`` not finite."""
    if not np.isfinite(t):
        safe_stop(ws, iw, runtime(TICK_INVALID_INPUT), 0.0)
        return False
    # Copies into the buffer: the compiled chain below then sees one array type whatever
    # the caller passes (read-only pose arrays, views), so it is compiled once.
    pin = segment(ws, iw, SEG_PIN)
    pose = pin[PIN_POSE:PIN_POSE + POSE_SIZE]
    Rc = _mat(pose[POSE_R:POSE_SIZE], 3, 3)
    for i in range(3):
        pose[POSE_P + i] = p[i]
        for j in range(3):
            Rc[i, j] = R[i, j]
    prog = segment(ws, iw, SEG_TASKS)
    if prog.shape[0] > 0:
        prog[TP_T] = t
    traj = segment(ws, iw, SEG_TRAJ)
    if traj[0] != TRAJ_NONE:
        trajectory_at_into(traj, t, pin[PIN_PD:PIN_PD + 3], pin[PIN_VD:PIN_VD + 3])
    return True


@_jit
def controller_tick_packed(ws, iw, t, p, R):
    """:func:`controller_tick` at time ``t`` and measured pose ``(p, R)`` on the packed
    buffer (results in its ``out`` segment). The desired point ``p_d(t)``, ``ṗ_d(t)`` is the
    ``traj`` segment's (:func:`trajectory_at_into`), or, when that is ``TRAJ_NONE``, what the
    caller wrote into ``pin`` (PIN_PD, PIN_VD). Returns what was wrong (GUARD_*, as
    :func:`controller_tick`; GUARD_TIME for a ``t`` that is not finite)."""
    if not _packed_inputs(ws, iw, t, p, R):
        return GUARD_TIME
    return controller_tick(ws, iw)


@_jit
def neural_tick_packed(ws, iw, t, p, R):
    """:func:`controller_tick_packed` for a neural solver: :func:`neural_controller_tick`."""
    if not _packed_inputs(ws, iw, t, p, R):
        return GUARD_TIME
    return neural_controller_tick(ws, iw)


@_jit
def prepare_packed(ws, iw, t, p, R):
    """The first half of :func:`controller_tick_packed`, for a controller whose QP is solved
    from Python or whose rows Python completes: the inputs (:func:`_packed_inputs`), their
    guard, then :func:`assemble_packed`. Returns what was wrong (GUARD_*; the tick then
    refused, :func:`safe_stop`); after GUARD_OK the caller solves the assembled QP
    (:func:`solve_packed`, :func:`neural_solve_packed`, or a solver of its own)."""
    if not _packed_inputs(ws, iw, t, p, R):
        return GUARD_TIME
    guard = _tick_inputs(ws, iw)
    if guard != GUARD_OK:
        return guard
    _assemble_pin(ws, iw)
    return GUARD_OK


@_jit
def assemble_packed(ws, iw, p, R, pd, vd):
    """Fill ``J`` (``A1``, eq 19), ``r``, ``A2``, ``α`` (eq 20), ``b`` (eq 22: ``b0 + S r +
    P τ_prev``, ``τ_prev`` the command of the previous tick) and the
    preferred rate (note 9) of the packed buffer at the measured pose: the QP of eq (23) that
    :func:`solve_packed` (or another solver) then solves. A task program of no tasks
    (``TP_COUNT`` 0) leaves ``A2`` and ``α`` to the caller (tasks stacked in Python)."""
    k = iw[IW_K]
    m = iw[IW_M]
    fopt = segment(ws, iw, SEG_FOPT)
    r = segment(ws, iw, SEG_R)
    actuator_jacobian_into(segment(ws, iw, SEG_ACT), _mat(segment(ws, iw, SEG_A), 6, 3),
                           _mat(segment(ws, iw, SEG_B_PRIME), 6, 3), p, R,
                           _mat(segment(ws, iw, SEG_J), 6, 6), r)
    prog = segment(ws, iw, SEG_TASKS)
    if prog.shape[0] > 0:  # its references: written by task_references_into beforehand
        task_stack_into(prog, p, R, _mat(segment(ws, iw, SEG_A2), m, 6),
                        segment(ws, iw, SEG_ALPHA), segment(ws, iw, SEG_WORK))
    else:
        position_task_into(p, R, segment(ws, iw, SEG_OFFSET), pd, vd, fopt[F_GAIN],
                           _mat(segment(ws, iw, SEG_A2), 3, 6), segment(ws, iw, SEG_ALPHA))
    b = segment(ws, iw, SEG_BOUND)
    affine_limits_into(segment(ws, iw, SEG_B0), _mat(segment(ws, iw, SEG_S), k, 6), r, b)
    if iw[IW_IOPT + I_PREVIOUS]:  # the tau segment still holds the previous command
        previous_command_into(_mat(segment(ws, iw, SEG_P), k, 6), segment(ws, iw, SEG_TAU), b)
    preferred_rate_into(R, _mat(segment(ws, iw, SEG_RREF), 3, 3), fopt[F_ORIENT],
                        segment(ws, iw, SEG_POSE_RATE_REF), segment(ws, iw, SEG_WORK))
