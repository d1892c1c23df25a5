"""The classical washout's per-sample step on plain arrays (``stewart_dnn.cueing.washout``).

One sample ``dt`` on, for the eight linear filters stacked in ``bank`` (3, 8, n): the rows of
``b = bank[0]``, ``a = bank[1]`` (each filter's discrete coefficients padded with zeros to the
highest order, ``a[:, 0] = 1``) and their direct-form-II-transposed state ``z = bank[2]``
(last column 0); one array (and the constants and the tilt in another) because a call from
Python pays for each array argument:

    u = (f_x, f_y, f_z − g, p, q, r, K_t f_x, K_t f_y)
    y_i = b_i0 u_i + z_i0,   z_ij ← z_i,j+1 + b_i,j+1 u_i − a_i,j+1 y_i

(the recursion of ``cueing/filters.py``), then the tilt coordination of ``cueing/washout.py``
on the low-passed ``y_6``, ``y_7``: ``θ* = −asin(clip(y_6/g, ±s))``,
``φ* = asin(clip(y_7/(g cos θ*), ±s))`` (``s`` the sine of the largest tilt) and the rate
limit ``φ ← φ + clip(φ* − φ, ±h)``, ``θ ← θ + clip(θ* − θ, ±h)`` (``h = ṙ dt``), added to the
roll and pitch of the rotational channel. The operations and their order are those of the
numpy step, so the two agree to the last bit where the compiler does not fuse a multiply
and an add.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import _jit, _jit_inline

__all__ = ["WO_GRAVITY", "WO_TILT_GAIN", "WO_SIN_MAX", "WO_MAX_STEP", "WO_TILT", "WO_CONSTS",
           "WO_OUT", "washout_step_into", "washout_steps_into"]

# slots of the array ``c``: g, the tilt gain K_t, sin(max tilt), ṙ dt; the tilt state φ, θ
WO_GRAVITY, WO_TILT_GAIN, WO_SIN_MAX, WO_MAX_STEP, WO_TILT = 0, 1, 2, 3, 4
WO_CONSTS = 6
# the output (8,): translation x (3, m), angles φ, θ, ψ (3, rad), the tilt's low-pass (2)
WO_OUT = 8


@_jit_inline
def _clip(x: float, h: float) -> float:
    return min(max(x, -h), h)


@_jit
def washout_step_into(bank: np.ndarray, c: np.ndarray, f: np.ndarray, w: np.ndarray,
                      out: np.ndarray) -> bool:
    """One washout sample (module docstring): the specific force ``f`` (3,) and angular
    velocity ``w`` (3,) in; the state ``bank[2]`` and the tilt ``c[WO_TILT:]`` (φ, θ)
    advanced in place; the translation, the angles and the low-pass written to ``out`` (8,).
    False (and nothing changed) when an input is not finite."""
    g, kt = c[WO_GRAVITY], c[WO_TILT_GAIN]
    for i in range(3):
        if not (math.isfinite(f[i]) and math.isfinite(w[i])):
            return False
    b, a, z = bank[0], bank[1], bank[2]
    n = b.shape[1]
    for i in range(b.shape[0]):
        if i < 3:
            u = f[i] - g if i == 2 else f[i]
        elif i < 6:
            u = w[i - 3]
        else:
            u = kt * f[i - 6]
        y = b[i, 0] * u + z[i, 0]
        for j in range(n - 1):
            z[i, j] = z[i, j + 1] + b[i, j + 1] * u - a[i, j + 1] * y
        out[i] = y
    s, h = c[WO_SIN_MAX], c[WO_MAX_STEP]
    theta = -math.asin(_clip(out[6] / g, s))
    phi = math.asin(_clip(out[7] / (g * math.cos(theta)), s))
    c[WO_TILT] += _clip(phi - c[WO_TILT], h)
    c[WO_TILT + 1] += _clip(theta - c[WO_TILT + 1], h)
    out[3] += c[WO_TILT]
    out[4] += c[WO_TILT + 1]
    return True


@_jit
def washout_steps_into(bank: np.ndarray, c: np.ndarray, F: np.ndarray, W: np.ndarray,
                       out: np.ndarray) -> int:
    """:func:`washout_step_into` on every row of ``F``, ``W`` (n, 3), outputs in ``out``
    (n, 8): the rows done (``n``, or the first row that is not finite)."""
    for k in range(F.shape[0]):
        if not washout_step_into(bank, c, F[k], W[k], out[k]):
            return k
    return F.shape[0]
