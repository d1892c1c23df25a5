"""The built-in position paths, evaluated in compiled code."""

from __future__ import annotations

import math

from .jit import _jit, _mat


@_jit
def planar_point_into(center, R, x, y, dx, dy, p, v):
    """``p = c + R [x, y, 0]``, ``v = R [ẋ, ẏ, 0]``: a point of a tilted planar path."""
    for i in range(3):
        p[i] = center[i] + (R[i, 0] * x + R[i, 1] * y)
        v[i] = R[i, 0] * dx + R[i, 1] * dy


# The built-in trajectories (``trajectories.py``) as plain numbers, so that a controller tick
# can evaluate its own ``p_d(t)``, ``ṗ_d(t)``: kind, period (the square: its edge time),
# size (radius, ``a`` or side), centre (3), tilt rotation (9, row by row).
TRAJ_NONE, TRAJ_CIRCLE, TRAJ_INFINITY, TRAJ_SQUARE = 0, 1, 2, 3
TRAJ_SIZE = 15


@_jit
def trajectory_at_into(code, t, p, v):
    """``p_d(t)``, ``ṗ_d(t)`` (3,) of a built-in trajectory ``code`` (``TRAJ_*`` layout),
    into ``p`` and ``v``. Times before 0 are held at 0; the paths repeat.

    The circle ``ρ(cos s, sin s)`` (Sec. VII-B) and the lemniscate of Gerono
    ``a(sin s, sin s cos s)`` (Sec. VII-C) with phase ``s = 2πt/period``; the square
    (Sec. VII-D) through its corners ``(±L/2, ±L/2)`` counter-clockwise from ``(+, +)``, one
    edge per edge time (at a corner, the velocity of the edge that starts there).
    """
    kind = code[0]
    center = code[3:6]
    R = _mat(code[6:15], 3, 3)
    t = max(t, 0.0)
    if kind == TRAJ_SQUARE:
        edge = code[1]
        h = code[2] / 2
        k = math.floor(t / edge)
        u = t / edge - k
        i = int(k) % 4
        j = (i + 1) % 4
        x0 = h if (i == 0 or i == 3) else -h
        y0 = h if i <= 1 else -h
        x1 = h if (j == 0 or j == 3) else -h
        y1 = h if j <= 1 else -h
        planar_point_into(center, R, x0 + u * (x1 - x0), y0 + u * (y1 - y0),
                          (x1 - x0) / edge, (y1 - y0) / edge, p, v)
        return
    w = 2 * math.pi / code[1]
    s = w * t
    size = code[2]
    c = math.cos(s)
    sn = math.sin(s)
    if kind == TRAJ_CIRCLE:
        x, y, dx, dy = size * c, size * sn, -size * sn, size * c
    else:
        x, y, dx, dy = size * sn, size * sn * c, size * c, size * math.cos(2 * s)
    planar_point_into(center, R, x, y, w * dx, w * dy, p, v)


@_jit
def trajectory_eval_into(code, ts, P, V):
    """:func:`trajectory_at_into` at every time of ``ts`` (n,), into rows of ``P``, ``V``."""
    for j in range(ts.shape[0]):
        trajectory_at_into(code, ts[j], P[j], V[j])
