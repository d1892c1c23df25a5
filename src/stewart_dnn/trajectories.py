"""Desired end-effector paths ``p_d(t)`` with their velocities ``ṗ_d(t)`` (Sec. VII).

Every trajectory is called as ``traj(t) -> (p_d, ṗ_d)``: for a scalar ``t`` two (3,) arrays,
for a (n,) array of times two (n, 3) arrays. Times before 0 are held at ``t = 0``'s point;
the closed paths repeat.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from . import _kernels as K
from ._validate import as_positive, as_vector

__all__ = ["Trajectory", "Circle", "Infinity", "Square", "FromFunction", "FromSamples"]


def _times(t: float | np.ndarray) -> tuple[np.ndarray, bool]:
    arr = np.asarray(t, dtype=np.float64)
    if arr.ndim > 1:
        raise ValueError(f"t: expected a number or a 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("t: contains NaN or infinite entries")
    return np.atleast_1d(arr), arr.ndim == 0


class Trajectory:
    """Base class: subclasses implement ``_eval(t (n,)) -> ((n, 3), (n, 3))``."""

    def __call__(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ts, scalar = _times(t)
        p, v = self._eval(ts)
        return (p[0], v[0]) if scalar else (p, v)

    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def at_into(self, t: float, p: np.ndarray, v: np.ndarray) -> None:
        """``p_d(t)``, ``ṗ_d(t)`` for one time ``t``, written into ``p`` and ``v`` (3,).

        The controller's per-tick call: the built-in curves do it without allocating.
        """
        pp, vv = self(t)
        p[:] = pp
        v[:] = vv

    def position(self, t: float | np.ndarray) -> np.ndarray:
        return self(t)[0]

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        return self(t)[1]


class _PlanarCurve(Trajectory):
    """``c + Rx(tilt) [x(s), y(s), 0]`` for a planar curve with phase ``s = 2π t / period``."""

    def __init__(self, center, tilt_deg: float, period: float) -> None:
        self.center = as_vector(center, 3, "center")
        self.tilt_deg = float(tilt_deg)
        if not np.isfinite(self.tilt_deg):
            raise ValueError(f"tilt_deg: expected a finite number, got {tilt_deg}")
        self.period = as_positive(period, "period")
        self._R = Rotation.from_euler("x", self.tilt_deg, degrees=True).as_matrix()

    def _planar(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def _planar_at(self, s: float) -> tuple[float, float, float, float]:
        """``x, y, dx/ds, dy/ds`` at one phase (the scalar form of :meth:`_planar`)."""
        xy, dxy = self._planar(np.array([s]))
        return xy[0, 0], xy[0, 1], dxy[0, 0], dxy[0, 1]

    def at_into(self, t: float, p: np.ndarray, v: np.ndarray) -> None:
        w = 2 * math.pi / self.period
        x, y, dx, dy = self._planar_at(w * max(t, 0.0))
        K.planar_point_into(self.center, self._R, x, y, w * dx, w * dy, p, v)

    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.maximum(t, 0.0)
        w = 2 * np.pi / self.period
        xy, dxy = self._planar(w * t)
        local = np.column_stack([xy, np.zeros(len(t))])
        dlocal = np.column_stack([w * dxy, np.zeros(len(t))])
        return self.center + local @ self._R.T, dlocal @ self._R.T


class Circle(_PlanarCurve):
    """``c + Rx(tilt)[ρ cos ωt, ρ sin ωt, 0]`` with ``ω = 2π/period`` (Sec. VII-B)."""

    def __init__(self, center, radius: float, tilt_deg: float = 0.0, period: float = 1.0):
        super().__init__(center, tilt_deg, period)
        self.radius = as_positive(radius, "radius")

    def _planar(self, s):
        r = self.radius
        return (np.column_stack([r * np.cos(s), r * np.sin(s)]),
                np.column_stack([-r * np.sin(s), r * np.cos(s)]))

    def _planar_at(self, s):
        r, c, sn = self.radius, math.cos(s), math.sin(s)
        return r * c, r * sn, -r * sn, r * c


class Infinity(_PlanarCurve):
    """The lemniscate of Gerono ``x⁴ = a²(x² − y²)`` as ``(a sin s, a sin s cos s)``,
    ``s = 2πt/period``, tilted about x and centred at ``c`` (Sec. VII-C)."""

    def __init__(self, center, a: float, tilt_deg: float = 0.0, period: float = 1.0):
        super().__init__(center, tilt_deg, period)
        self.a = as_positive(a, "a")

    def _planar(self, s):
        a = self.a
        return (np.column_stack([a * np.sin(s), a * np.sin(s) * np.cos(s)]),
                np.column_stack([a * np.cos(s), a * np.cos(2 * s)]))

    def _planar_at(self, s):
        a, c, sn = self.a, math.cos(s), math.sin(s)
        return a * sn, a * sn * c, a * c, a * math.cos(2 * s)


class Square(Trajectory):
    """Corners ``c + Rx(tilt)[±L/2, ±L/2, 0]`` visited counter-clockwise from ``(+, +)`` at
    constant speed, ``edge_time`` per edge; the velocity switches at the corners (Sec. VII-D).
    At a corner time the velocity of the edge that starts there is returned."""

    def __init__(self, center, side: float, tilt_deg: float = 0.0, edge_time: float = 0.3):
        self.center = as_vector(center, 3, "center")
        self.side = as_positive(side, "side")
        self.tilt_deg = float(tilt_deg)
        self.edge_time = as_positive(edge_time, "edge_time")
        self._R = Rotation.from_euler("x", self.tilt_deg, degrees=True).as_matrix()
        h = self.side / 2
        self._corners = np.array([[h, h], [-h, h], [-h, -h], [h, -h]])

    def _eval(self, t):
        t = np.maximum(t, 0.0)
        k = np.floor(t / self.edge_time)
        u = t / self.edge_time - k
        i = k.astype(np.int64) % 4
        start, end = self._corners[i], self._corners[(i + 1) % 4]
        xy = start + u[:, None] * (end - start)
        dxy = (end - start) / self.edge_time
        local = np.column_stack([xy, np.zeros(len(t))])
        dlocal = np.column_stack([dxy, np.zeros(len(t))])
        return self.center + local @ self._R.T, dlocal @ self._R.T

    def at_into(self, t: float, p: np.ndarray, v: np.ndarray) -> None:
        t = max(t, 0.0)
        k = math.floor(t / self.edge_time)
        u = t / self.edge_time - k
        i = int(k) % 4
        (x0, y0), (x1, y1) = self._corners[i], self._corners[(i + 1) % 4]
        K.planar_point_into(self.center, self._R, x0 + u * (x1 - x0), y0 + u * (y1 - y0),
                            (x1 - x0) / self.edge_time, (y1 - y0) / self.edge_time, p, v)


@dataclass
class FromFunction(Trajectory):
    """Wrap ``f(t) -> (p_d, ṗ_d)`` for scalar ``t``; evaluated point by point."""

    f: Callable[[float], tuple[np.ndarray, np.ndarray]]

    def _eval(self, t):
        p = np.empty((len(t), 3))
        v = np.empty((len(t), 3))
        for j, tj in enumerate(t):
            pj, vj = self.f(float(tj))
            p[j] = as_vector(pj, 3, "f(t)[0]")
            v[j] = as_vector(vj, 3, "f(t)[1]")
        return p, v


class FromSamples(Trajectory):
    """Interpolate sampled positions ``p`` (n, 3) at increasing times ``t`` (n,) with a cubic
    spline (not-a-knot); the velocity is the spline's derivative. Held constant (zero
    velocity) outside ``[t[0], t[-1]]``."""

    def __init__(self, t, p) -> None:
        t = np.asarray(t, dtype=np.float64)
        p = np.asarray(p, dtype=np.float64)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"t: expected at least 2 sample times, got shape {t.shape}")
        if p.shape != (t.size, 3):
            raise ValueError(f"p: expected shape ({t.size}, 3), got {p.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
            raise ValueError("t, p: contain NaN or infinite entries")
        if np.any(np.diff(t) <= 0):
            raise ValueError("t: sample times must be strictly increasing")
        self.t0, self.t1 = float(t[0]), float(t[-1])
        self._spline = CubicSpline(t, p, axis=0)
        self._dspline = self._spline.derivative()

    def _eval(self, t):
        inside = (t >= self.t0) & (t <= self.t1)
        tc = np.clip(t, self.t0, self.t1)
        return self._spline(tc), self._dspline(tc) * inside[:, None]
