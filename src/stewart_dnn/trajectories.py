"""Desired end-effector paths ``p_d(t)`` with their velocities ``ṗ_d(t)`` (Sec. VII).

Every trajectory is called as ``traj(t) -> (p_d, ṗ_d)``: for a scalar ``t`` two (3,) arrays,
for a (n,) array of times two (n, 3) arrays. Times before 0 are held at ``t = 0``'s point;
the closed paths repeat.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ._kernels import (
    PATH_SPLINE,
    TRAJ_CIRCLE,
    TRAJ_INFINITY,
    TRAJ_NONE,
    TRAJ_SQUARE,
    trajectory_at_into,
    trajectory_eval_into,
)
from ._validate import as_positive, as_vector

__all__ = ["Trajectory", "Circle", "Infinity", "Square", "FromFunction", "FromSamples"]


def as_times(t: float | np.ndarray) -> tuple[np.ndarray, bool]:
    """``t`` (a number or a 1-D array of finite times) as a 1-D array, and whether it was a
    number: how every path is called. A copy, writable and contiguous whatever ``t`` is (a
    read-only or strided array would be another type to numba: the path's kernel compiled
    once more)."""
    arr = np.array(t, dtype=np.float64)
    if arr.ndim > 1:
        raise ValueError(f"t: expected a number or a 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("t: contains NaN or infinite entries")
    return np.atleast_1d(arr), arr.ndim == 0


class Trajectory:
    """Base class: subclasses implement ``_eval(t (n,)) -> ((n, 3), (n, 3))``."""

    def __call__(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ts, scalar = as_times(t)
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


def _x_rotation(tilt_deg: float) -> np.ndarray:
    """``R_x(tilt)`` (3, 3) as scipy's ``Rotation.from_euler("x", tilt_deg, degrees=True)
    .as_matrix()`` computes it, to the bit (its unit quaternion ``(sin a/2, 0, 0, cos a/2)``
    through the quaternion-to-matrix formula), so that building a path imports no
    ``scipy.spatial`` (tests/test_trajectories.py compares the two to the bit)."""
    a = np.deg2rad(tilt_deg)
    x, y, z, w = np.sin(a / 2), 0.0, 0.0, np.cos(a / 2)
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array([[x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
                     [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
                     [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2]])


class _Builtin(Trajectory):
    """A built-in curve, held as the plain numbers of :func:`_kernels.trajectory_at_into`
    (one formula for the scalar, the vector and the compiled controller tick;
    :func:`curve_code`). Built once: its attributes are read-only."""

    _kind = TRAJ_NONE
    _names = ("size", "time")  # the names of its size and of its period (or edge time)
    # set once by _build (and those of _names by each subclass)
    _code: np.ndarray
    center: np.ndarray
    tilt_deg: float

    def _build(self, center, size: float, tilt_deg: float, time: float) -> None:
        size_name, time_name = self._names
        size = as_positive(size, size_name)
        time = as_positive(time, time_name)
        center = as_vector(center, 3, "center")
        tilt = float(tilt_deg)
        if not np.isfinite(tilt):
            raise ValueError(f"tilt_deg: expected a finite number, got {tilt_deg}")
        R = _x_rotation(tilt)
        code = np.concatenate([[self._kind, time, size], center, R.ravel()])
        code.setflags(write=False)
        for name, value in (("_code", code), ("center", code[3:6]), ("tilt_deg", tilt),
                            (size_name, size), (time_name, time)):
            object.__setattr__(self, name, value)

    def _args(self) -> tuple:
        size_name, time_name = self._names
        return (self.center.copy(), getattr(self, size_name), self.tilt_deg,
                getattr(self, time_name))

    def __setattr__(self, name: str, value) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only (build a new one)")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only (build a new one)")

    def __reduce__(self):
        # rebuilt from its arguments (pickles for Dask workers, deepcopy): validated and
        # read-only again, whatever the pickle held
        return type(self), self._args()

    def __copy__(self):
        return self  # immutable

    def __deepcopy__(self, memo):
        return self

    def _compiled(self) -> bool:
        """Whether the compiled tick may evaluate this path from ``_code`` (a subclass that
        evaluates itself differently is evaluated in Python)."""
        cls = type(self)
        return cls.at_into is _Builtin.at_into and cls._eval is _Builtin._eval

    def at_into(self, t: float, p: np.ndarray, v: np.ndarray) -> None:
        trajectory_at_into(self._code, float(t), p, v)

    def _path_code(self) -> np.ndarray | None:
        """The code a task's compiled reference evaluates (None: evaluated in Python)."""
        return self._code if self._compiled() else None

    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = np.empty((len(t), 3))
        v = np.empty((len(t), 3))
        trajectory_eval_into(self._code, t, p, v)
        return p, v


class Circle(_Builtin):
    """``c + Rx(tilt)[ρ cos ωt, ρ sin ωt, 0]`` with ``ω = 2π/period`` (Sec. VII-B)."""

    _kind = TRAJ_CIRCLE
    _names = ("radius", "period")
    radius: float
    period: float

    def __init__(self, center, radius: float, tilt_deg: float = 0.0, period: float = 1.0):
        self._build(center, radius, tilt_deg, period)


class Infinity(_Builtin):
    """The lemniscate of Gerono ``x⁴ = a²(x² − y²)`` as ``(a sin s, a sin s cos s)``,
    ``s = 2πt/period``, tilted about x and centred at ``c`` (Sec. VII-C)."""

    _kind = TRAJ_INFINITY
    _names = ("a", "period")
    a: float
    period: float

    def __init__(self, center, a: float, tilt_deg: float = 0.0, period: float = 1.0):
        self._build(center, a, tilt_deg, period)


class Square(_Builtin):
    """Corners ``c + Rx(tilt)[±L/2, ±L/2, 0]`` visited counter-clockwise from ``(+, +)`` at
    constant speed, ``edge_time`` per edge; the velocity switches at the corners (Sec. VII-D).
    At a corner time the velocity of the edge that starts there is returned."""

    _kind = TRAJ_SQUARE
    _names = ("side", "edge_time")
    side: float
    edge_time: float

    def __init__(self, center, side: float, tilt_deg: float = 0.0, edge_time: float = 0.3):
        self._build(center, side, tilt_deg, edge_time)


def curve_code(traj: object) -> np.ndarray | None:
    """The code of ``traj`` when it is a built-in curve (:class:`Circle`, :class:`Infinity`,
    :class:`Square`) that the compiled controller tick evaluates itself (``TRAJ_*``), else
    None (any other path, or a subclass that evaluates itself differently)."""
    return traj._code if isinstance(traj, _Builtin) and traj._compiled() else None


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
        from scipy.interpolate import CubicSpline  # here: only sampled positions need it

        self._spline = CubicSpline(t, p, axis=0)
        self._dspline = self._spline.derivative()
        # the same spline as a task's compiled reference evaluates it (PATH_SPLINE)
        c = np.ascontiguousarray(self._spline.c, dtype=np.float64)
        self._code = np.concatenate([[PATH_SPLINE, t.size], t, c.ravel()])
        self._code.setflags(write=False)

    def _path_code(self) -> np.ndarray:
        return self._code

    def _eval(self, t):
        inside = (t >= self.t0) & (t <= self.t1)
        tc = np.clip(t, self.t0, self.t1)
        return self._spline(tc), self._dspline(tc) * inside[:, None]
