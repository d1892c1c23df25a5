"""The kinematic plant's step: legs move by τ dt, the pose follows by forward kinematics."""

from __future__ import annotations

import numpy as np

from .jit import _jit, _mat
from .kinematics import forward_kinematics_work
from .layout import (
    PLANT_A,
    PLANT_BP,
    PLANT_CAP,
    PLANT_FK_ITER,
    PLANT_HI,
    PLANT_LO,
    PLANT_P,
    PLANT_R,
    PLANT_TOL,
    PLANT_WORK,
    RUN_FK,
    RUN_OK,
    RUN_STROKE,
)


@_jit
def plant_step(a, bp, stroke_lo, stroke_hi, r, tau, cap, dt, p, R, fk_tol, fk_iter, ws):
    """The kinematic plant: legs move by ``τ dt`` exactly, the pose follows by FK.

    ``cap`` (6,) is what each leg can do whatever it is sent (``|τ_i| ≤ cap_i``: 0 for a
    locked leg, a reduced speed for a slow one, ``inf`` when healthy). A length that
    overshoots the stroke by round-off only (1e-12 m, a command computed to end exactly on
    it) is put on it. Updates ``r``, ``p``, ``R`` in place. Returns a ``RUN_*`` status; on a
    failure nothing is changed. ``ws``: float scratch of ``PLANT_STEP_WORK``.
    """
    r_new = ws[0:6]
    for i in range(6):
        v = tau[i]
        if v > cap[i]:
            v = cap[i]
        elif v < -cap[i]:
            v = -cap[i]
        r_new[i] = r[i] + v * dt
        if r_new[i] < stroke_lo:
            if r_new[i] < stroke_lo - 1e-12:
                return RUN_STROKE
            r_new[i] = stroke_lo
        if r_new[i] > stroke_hi:
            if r_new[i] > stroke_hi + 1e-12:
                return RUN_STROKE
            r_new[i] = stroke_hi
    p_old = ws[6:9]
    R_old = _mat(ws[9:18], 3, 3)
    p_old[:] = p
    R_old[:, :] = R
    res, _, status = forward_kinematics_work(a, bp, r_new, p, R, fk_tol, fk_iter, ws[18:])
    if status != 0:
        p[:] = p_old
        R[:, :] = R_old
        return RUN_FK
    r[:] = r_new
    return RUN_OK


@_jit
def plant_step_packed(ws, tau, dt, poses, j):
    """:func:`plant_step` on a plant buffer (layout ``PLANT_*``), in place; on success the
    new pose (position, then the rotation row by row) is also copied to ``poses[j]``."""
    status = plant_step(_mat(ws[PLANT_A:PLANT_A + 18], 6, 3),
                      _mat(ws[PLANT_BP:PLANT_BP + 18], 6, 3), ws[PLANT_LO], ws[PLANT_HI],
                      ws[PLANT_R:PLANT_R + 6], np.ascontiguousarray(tau),
                      ws[PLANT_CAP:PLANT_CAP + 6], dt, ws[PLANT_P:PLANT_P + 3],
                      _mat(ws[PLANT_P + 3:PLANT_P + 12], 3, 3), ws[PLANT_TOL],
                      PLANT_FK_ITER, ws[PLANT_WORK:])
    if status == RUN_OK:
        for i in range(12):
            poses[j, i] = ws[PLANT_P + i]
    return status
