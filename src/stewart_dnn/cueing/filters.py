"""The washout's linear filters: a continuous transfer function run at a fixed rate.

A :class:`LinearFilter` holds ``H(s) = num(s)/den(s)`` (SISO, proper) and its discretisation
at the sample interval ``dt`` by the bilinear (Tustin) map ``s = (2/dt)(z − 1)/(z + 1)``
(scipy's ``signal.cont2discrete(..., method="bilinear")``): stable filters stay stable, and
the frequency response is ``H(jω_a)`` at the warped ``ω_a = (2/dt) tan(ω dt/2)``, close
to ``H(jω)`` while ``ω dt`` is small (at the controller's 1 kHz, within the 0.5 % and 0.5°
``tests/test_cueing.py`` asks from 0.01 to 20 Hz). :meth:`run` filters a
whole record (``scipy.signal.lfilter``, direct form II transposed); :meth:`step` runs the
same recursion one sample at a time, so the two give the same numbers:

    y_k = b_0 u_k + z_0,   z_i ← z_{i+1} + b_{i+1} u_k − a_{i+1} y_k,   z_{n−1} ← b_n u_k − a_n y_k

Both start at rest for the first input ``u_0`` (the steady state ``z = lfilter_zi · u_0``):
a high-pass filter then starts at 0 whatever the vehicle's initial specific force.

The transfer functions of the classical washout (Reid & Nahon, 1985, UTIAS Report 296,
Part 1, eqs. 3–6; the forms of Nahon & Reid, J. Guidance 13(2), 1990):

- :func:`translation_filter`: the specific-force high-pass integrated twice,
  ``x/f = K/s² · s²/(s² + 2ζω_n s + ω_n²) · s/(s + ω_b)`` (third order; ``ω_b = 0``: second
  order, ``K/(s² + 2ζω_n s + ω_n²)``, which leaves a sustained input a sustained offset);
- :func:`tilt_filter`: the tilt-coordination low-pass ``ω_n²/(s² + 2ζω_n s + ω_n²)``;
- :func:`rotation_filter`: the angular-velocity high-pass integrated once,
  ``β/ω = K/s · s²/(s² + 2ζω_n s + ω_n²) = K s/(s² + 2ζω_n s + ω_n²)``.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import signal

from .._validate import as_number

__all__ = ["LinearFilter", "FilterBank", "translation_filter", "tilt_filter", "rotation_filter"]


class LinearFilter:
    """``H(s) = num/den`` (coefficients highest power first, ``deg num ≤ deg den``) run at
    the sample interval ``dt`` (s); module docstring. :attr:`b`, :attr:`a`: the discrete
    filter (``a[0] = 1``); :attr:`state`: its DF2T state (n,)."""

    def __init__(self, num: object, den: object, dt: float) -> None:
        self.num = np.atleast_1d(np.asarray(num, dtype=np.float64))
        self.den = np.atleast_1d(np.asarray(den, dtype=np.float64))
        if self.den.size < 1 or self.den[0] == 0 or self.num.size > self.den.size:
            raise ValueError(f"H(s): expected a proper transfer function, got num {self.num}, "
                             f"den {self.den}")
        if not (np.all(np.isfinite(self.num)) and np.all(np.isfinite(self.den))):
            raise ValueError("H(s): coefficients must be finite")
        self.dt = as_number(dt, "dt", "pos")
        with warnings.catch_warnings():
            if not np.any(self.num):  # a channel switched off (gain 0): H = 0, no warning due
                warnings.simplefilter("ignore", signal.BadCoefficients)
            bd, ad, _ = signal.cont2discrete((self.num, self.den), self.dt, method="bilinear")
        self.b = np.ascontiguousarray(np.atleast_1d(np.squeeze(bd)), dtype=np.float64)
        self.a = np.ascontiguousarray(ad, dtype=np.float64)
        self.b, self.a = self.b / self.a[0], self.a / self.a[0]
        self._zi = signal.lfilter_zi(self.b, self.a) if self.a.size > 1 else np.zeros(0)
        self.state = np.zeros(self.a.size - 1)

    def response(self, frequency_hz: np.ndarray) -> np.ndarray:
        """``H(j 2π f)`` of the continuous transfer function (complex, (n,))."""
        w = 2 * np.pi * np.asarray(frequency_hz, dtype=np.float64)
        return np.polyval(self.num, 1j * w) / np.polyval(self.den, 1j * w)

    @property
    def dc_gain(self) -> float:
        """``H(0)`` (``inf`` for a pole at the origin)."""
        return float(self.num[-1] / self.den[-1]) if self.den[-1] != 0 else float("inf")

    def reset(self, u0: float = 0.0) -> None:
        """At rest for the constant input ``u0``."""
        self.state = self._zi * float(u0)

    def run(self, u: np.ndarray) -> np.ndarray:
        """The output (n,) for the input record ``u`` (n,), from rest at ``u[0]``; leaves
        :attr:`state` where the record ends (so :meth:`step` continues it)."""
        u = np.asarray(u, dtype=np.float64)
        if u.size == 0:
            return u.copy()
        y, zf = signal.lfilter(self.b, self.a, u, zi=self._zi * u[0])
        self.state = zf
        return y

    def step(self, u: float) -> float:
        """One sample: the output for the input ``u`` (the recursion of the module
        docstring)."""
        b, a, z = self.b, self.a, self.state
        y = b[0] * u + (z[0] if z.size else 0.0)
        n = z.size
        for i in range(n - 1):
            z[i] = z[i + 1] + b[i + 1] * u - a[i + 1] * y
        if n:
            z[n - 1] = b[n] * u - a[n] * y
        return float(y)


def translation_filter(gain: float, frequency: float, damping: float, third: float,
                       dt: float) -> LinearFilter:
    """``x/f = K s/((s² + 2ζω_n s + ω_n²)(s + ω_b))`` (``ω_b = third`` > 0) or
    ``K/(s² + 2ζω_n s + ω_n²)`` (``third = 0``): the translation (m) for the specific force
    (m/s²); ``frequency`` ``ω_n`` and ``third`` in rad/s."""
    quad = np.array([1.0, 2 * damping * frequency, frequency ** 2])
    if third > 0:
        return LinearFilter([gain, 0.0], np.polymul(quad, [1.0, third]), dt)
    return LinearFilter([gain], quad, dt)


def tilt_filter(frequency: float, damping: float, dt: float) -> LinearFilter:
    """``ω_n²/(s² + 2ζω_n s + ω_n²)``: the sustained part of the specific force (m/s²)."""
    return LinearFilter([frequency ** 2], [1.0, 2 * damping * frequency, frequency ** 2], dt)


def rotation_filter(gain: float, frequency: float, damping: float, dt: float) -> LinearFilter:
    """``β/ω = K s/(s² + 2ζω_n s + ω_n²)``: the rotation angle (rad) for the angular
    velocity (rad/s), the high-pass ``s²/(…)`` integrated once."""
    return LinearFilter([gain, 0.0], [1.0, 2 * damping * frequency, frequency ** 2], dt)


class FilterBank:
    """Several :class:`LinearFilter` stacked for one step together, one input each: the
    coefficients :attr:`b`, :attr:`a` (filters × highest order + 1; each filter's padded
    with zeros, which adds exact zeros: the same numbers as each filter's own
    :meth:`LinearFilter.step` and :meth:`LinearFilter.run`) and the DF2T state :attr:`z`
    (same shape, a last column of zeros), views of one array :attr:`bank` (3, filters,
    order + 1), for the compiled step of ``_kernels/washout.py`` (the recursion of the
    module docstring)."""

    def __init__(self, filters: list[LinearFilter]) -> None:
        self.filters = list(filters)
        n = max(f.a.size for f in self.filters)
        self.bank = np.zeros((3, len(self.filters), n))
        self.b, self.a, self.z = self.bank[0], self.bank[1], self.bank[2]
        for i, f in enumerate(self.filters):
            self.b[i, :f.b.size] = f.b
            self.a[i, :f.a.size] = f.a

    def reset(self, u0: np.ndarray) -> None:
        """Every filter at rest for its constant input ``u0[i]``."""
        self.z[:] = 0.0
        for i, (f, u) in enumerate(zip(self.filters, u0, strict=True)):
            f.reset(float(u))
            self.z[i, :f.state.size] = f.state
