"""The kinematic plant's step: legs move by τ dt, the pose follows by forward kinematics."""

from __future__ import annotations

import numpy as np

from .actuation import actuator_fk_work
from .jit import _copy1, _copy2, _jit, _mat, runtime
from .layout import (
    ACT_SIZE,
    PLANT_A,
    PLANT_ACT,
    PLANT_BP,
    PLANT_CAP,
    PLANT_FK_ITER,
    PLANT_HI,
    PLANT_LO,
    PLANT_P,
    PLANT_R,
    PLANT_STEP_WORK,
    PLANT_TOL,
    PLANT_WORK,
    POSE_P,
    POSE_R,
    POSE_SIZE,
    RUN_FK,
    RUN_OK,
    RUN_STROKE,
)

#: The share of an actuator range's width that an overshoot by round-off may reach
#: (:func:`plant_step`): 2 nrad of a ±60° servo, 0.3 nm of a 0.3 m stroke.
RANGE_ROUNDOFF = 1e-9


@_jit
def plant_step(ws, r, tau, cap, dt, p, R):
    """The kinematic plant of buffer ``ws`` (PLANT_*: its points, stroke, FK tolerance,
    scratch and actuation): actuators at coordinates ``r`` (leg lengths, or servo angles of a
    rotary actuation, whose range PLANT_LO, PLANT_HI then are) move by ``τ dt`` exactly, the
    pose ``(p, R)`` follows by FK (:func:`actuator_fk_work`).

    ``cap`` (6,) is what each leg can do whatever it is sent (``|τ_i| ≤ cap_i``: 0 for a
    locked leg, a reduced speed for a slow one, ``inf`` when healthy). A coordinate that
    overshoots its range by round-off only — a command computed to end on the range (the
    QP's range rows, met to its solver's tolerance) — is put on it: at most the FK tolerance
    ``ws[PLANT_TOL]`` (1e-12 m for a metre-sized rig) or :data:`RANGE_ROUNDOFF` of the
    range's width, whichever is larger (the width's share keeps the rule in the
    coordinates' own unit: rad for a servo). Updates ``r``, ``p``, ``R`` in place. Returns
    a ``RUN_*`` status; on a failure nothing is changed.
    """
    stroke_lo = ws[PLANT_LO]
    stroke_hi = ws[PLANT_HI]
    roundoff = max(ws[PLANT_TOL], RANGE_ROUNDOFF * (stroke_hi - stroke_lo))
    work = ws[PLANT_WORK:PLANT_WORK + PLANT_STEP_WORK]
    r_new = work[0:6]
    for i in range(6):
        v = tau[i]
        if v > cap[i]:
            v = cap[i]
        elif v < -cap[i]:
            v = -cap[i]
        r_new[i] = r[i] + v * dt
        if r_new[i] < stroke_lo:
            if r_new[i] < stroke_lo - roundoff:
                return RUN_STROKE
            r_new[i] = stroke_lo
        if r_new[i] > stroke_hi:
            if r_new[i] > stroke_hi + roundoff:
                return RUN_STROKE
            r_new[i] = stroke_hi
    p_old = work[6:9]
    R_old = _mat(work[9:18], 3, 3)
    _copy1(p_old, p)
    _copy2(R_old, R)
    res, _, status = actuator_fk_work(
        ws[PLANT_ACT:PLANT_ACT + ACT_SIZE], _mat(ws[PLANT_A:PLANT_A + 18], 6, 3),
        _mat(ws[PLANT_BP:PLANT_BP + 18], 6, 3), r_new, p, R, ws[PLANT_TOL],
        runtime(PLANT_FK_ITER), work[18:])
    if status != 0:
        _copy1(p, p_old)
        _copy2(R, R_old)
        return RUN_FK
    _copy1(r, r_new)
    return RUN_OK


@_jit
def plant_step_packed(ws, tau, dt):
    """:func:`plant_step` of the buffer's own state (its lengths, caps and pose), in place."""
    pose = ws[PLANT_P:PLANT_P + POSE_SIZE]
    return plant_step(ws, ws[PLANT_R:PLANT_R + 6], tau, ws[PLANT_CAP:PLANT_CAP + 6], dt,
                      pose[POSE_P:POSE_P + 3], _mat(pose[POSE_R:POSE_SIZE], 3, 3))


@_jit
def plant_apply_packed(ws, tau, dt, poses, j):
    """:func:`plant_step_packed`; on success the new pose (POSE_*) is also copied to
    ``poses[j]``."""
    status = plant_step_packed(ws, np.ascontiguousarray(tau), dt)
    if status == RUN_OK:
        for i in range(POSE_SIZE):
            poses[j, i] = ws[PLANT_P + i]
    return status
