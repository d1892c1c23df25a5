"""Task rows and their feedback (eq 20), and the preferred rate of note 9."""

from __future__ import annotations

import numpy as np

from .jit import _jit, _mat
from .kinematics import so3_log_into


@_jit
def preferred_rate_into(R, Rref, gain, pose_rate_ref, work=None):
    """The preferred pose rate ``π̇_r`` of note 9: no translation, and the rotation
    ``ω_r = −gain · log(R Rrefᵀ)`` that turns the platform back to ``Rref`` (zero when
    ``gain`` is 0: the paper's eq 23a). ``work``: 9 floats of scratch (None: allocated)."""
    for i in range(6):
        pose_rate_ref[i] = 0.0
    if gain > 0.0:
        E = _mat(np.empty(9) if work is None else work[:9], 3, 3)
        for i in range(3):
            for j in range(3):
                E[i, j] = R[i, 0] * Rref[j, 0] + R[i, 1] * Rref[j, 1] + R[i, 2] * Rref[j, 2]
        w = pose_rate_ref[3:6]
        so3_log_into(E, w)
        for i in range(3):
            pose_rate_ref[3 + i] = -gain * w[i]


@_jit
def position_task_into(p, R, offset, pd, vd, gain, A2, alpha):
    """The position task (eq 20) of the point ``e'`` = ``offset`` with feedback.

    ``A2 = [I3, −[R e']×]`` (``v + ω × R e'``) and ``α = ṗ_d + K (p_d − (p + R e'))``.
    """
    for i in range(3):
        for j in range(6):
            A2[i, j] = 0.0
        A2[i, i] = 1.0
    e0 = R[0, 0] * offset[0] + R[0, 1] * offset[1] + R[0, 2] * offset[2]
    e1 = R[1, 0] * offset[0] + R[1, 1] * offset[1] + R[1, 2] * offset[2]
    e2 = R[2, 0] * offset[0] + R[2, 1] * offset[1] + R[2, 2] * offset[2]
    if offset[0] != 0.0 or offset[1] != 0.0 or offset[2] != 0.0:
        # −[e]× with e = R e'
        A2[0, 4] = e2
        A2[0, 5] = -e1
        A2[1, 3] = -e2
        A2[1, 5] = e0
        A2[2, 3] = e1
        A2[2, 4] = -e0
    alpha[0] = vd[0] + gain * (pd[0] - (p[0] + e0))
    alpha[1] = vd[1] + gain * (pd[1] - (p[1] + e1))
    alpha[2] = vd[2] + gain * (pd[2] - (p[2] + e2))
