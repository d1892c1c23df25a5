"""The classical washout (Reid & Nahon, 1985) for six degrees of freedom: vehicle motion in,
a platform pose path out.

Input: the vehicle's specific force ``f`` and angular velocity ``ω`` in its body frame at the
head (x forward, y left, z up; :mod:`stewart_dnn.cueing.motion`). Output: the pose of the
platform's head point in the base frame (x, y, z of the base, z up; the platform frame
coincides with the vehicle's body frame at neutral), a :class:`~stewart_dnn.paths.PoseSamples`
that :class:`~stewart_dnn.tasks.PoseTask` tracks (with ``offset`` the head point in the
platform frame, :attr:`ClassicalWashout.head`), the actuators held within their limits by
the QP. The linearised form (the platform's small tilt not fed back into the translational
channel), per axis ``i``:

1. translation (surge, sway, heave): ``x_i = T_i(s) · (f_i − g δ_i3)``,
   ``T_i = K s/((s² + 2ζω_n s + ω_n²)(s + ω_b))`` — the high-pass of the scaled specific
   force, integrated twice (:func:`~stewart_dnn.cueing.filters.translation_filter`); the
   constant ``g = 9.81`` of a level vehicle at rest is taken off ``f_z``;
2. tilt coordination: ``f_L = L(s) · K_t (f_x, f_y)``, ``L = ω_n²/(s² + 2ζω_n s + ω_n²)``;
   the tilt that makes gravity supply it, ``θ* = −asin(f_Lx/g)`` (pitch about y: nose up is
   negative, y pointing left) and ``φ* = asin(f_Ly/(g cos θ*))`` (roll about x), each at
   most ``max_deg``; the tilt follows ``θ*``, ``φ*`` at no more than ``rate_limit_deg``
   (3°/s) per second, ``θ_k = θ_{k−1} + clip(θ*_k − θ_{k−1}, ±ṙ dt)``. A tilted head
   reads gravity as ``f = R_yᵀ R_xᵀ (0, 0, g) = g (−sin θ, cos θ sin φ, cos θ cos φ)``,
   hence the signs;
3. rotation (roll, pitch, yaw): ``β_i = R_i(s) · ω_i``, ``R_i = K s/(s² + 2ζω_n s + ω_n²)``
   (the high-pass of the scaled angular velocity integrated once; for small angles the Euler
   rates are the body rates);
4. the pose: ``p = p_0 + x`` (``p_0`` the neutral head point), ``R = R_z(β_z) R_y(β_y + θ)
   R_x(β_x + φ)`` (the package's roll-pitch-yaw, ``docs/tasks.md``).

The filters run at ``dt`` (default 1 ms, the controller's rate; the log is interpolated to
it) by the bilinear map (:class:`~stewart_dnn.cueing.filters.LinearFilter`): :meth:`run`
over a whole log (vectorised filters, one pass of the rate limiter), :meth:`step` one sample
at a time for a live stream (compiled: ``_kernels/washout.py``), the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .._kernels import (
    WO_CONSTS,
    WO_GRAVITY,
    WO_MAX_STEP,
    WO_OUT,
    WO_SIN_MAX,
    WO_TILT,
    WO_TILT_GAIN,
    washout_step_into,
    washout_steps_into,
)
from .._validate import as_number, as_vector
from ..paths import PoseSamples
from .filters import FilterBank, LinearFilter, rotation_filter, tilt_filter, translation_filter
from .motion import GRAVITY, VehicleMotion
from .parameters import WashoutParameters

__all__ = ["ClassicalWashout", "WashoutRun", "rotation_matrices"]

_G0 = np.array([0.0, 0.0, GRAVITY])  # a level vehicle at rest: f = (0, 0, g)


@dataclass(frozen=True)
class WashoutRun:
    """The washout's output on the uniform grid ``t`` (n,): ``translation`` (n, 3) (m, base
    frame, from neutral), ``angles`` (n, 3) (rad: roll φ, pitch θ, yaw ψ of
    ``R = R_z(ψ) R_y(θ) R_x(φ)``), of which ``tilt`` (n, 2) (rad: the tilt coordination's
    roll and pitch)."""

    t: np.ndarray
    translation: np.ndarray
    angles: np.ndarray
    tilt: np.ndarray

    @property
    def rotations(self) -> np.ndarray:
        """``R`` (n, 3, 3)."""
        return rotation_matrices(self.angles)


def rotation_matrices(angles: np.ndarray) -> np.ndarray:
    """``R_z(ψ) R_y(θ) R_x(φ)`` (…, 3, 3) of roll, pitch, yaw ``angles`` (…, 3) (rad)."""
    a = np.asarray(angles, dtype=np.float64)
    return Rotation.from_euler("xyz", a.reshape(-1, 3)).as_matrix().reshape(*a.shape[:-1], 3, 3)


class ClassicalWashout:
    """The classical washout (module docstring) with ``parameters`` (a
    :class:`~stewart_dnn.cueing.WashoutParameters`; default: its defaults), the neutral head
    point ``neutral`` (base frame, m; default the origin), the head ``head`` in the platform
    frame (default its origin) and the filters' sample interval ``dt`` (s). Presets by rig:
    :func:`~stewart_dnn.cueing.washout_for` (``docs/cueing.md``). :meth:`path` keeps every
    ``knot_every``-th sample as a knot of the pose path (default 10: 100 Hz at 1 ms)."""

    def __init__(self, parameters: WashoutParameters | None = None, *, neutral: object = None,
                 head: object = None, dt: float = 1e-3, knot_every: int = 10) -> None:
        self.parameters = parameters if parameters is not None else WashoutParameters()
        if not isinstance(self.parameters, WashoutParameters):
            raise ValueError(f"parameters: expected a WashoutParameters, got "
                             f"{type(self.parameters).__name__}")
        self.head = as_vector(np.zeros(3) if head is None else head, 3, "head")
        base = np.zeros(3) if neutral is None else neutral
        self.neutral = as_vector(base, 3, "neutral")
        self.dt = as_number(dt, "dt", "pos")
        if not (isinstance(knot_every, int) and knot_every >= 1):
            raise ValueError(f"knot_every: expected a positive integer, got {knot_every!r}")
        self.knot_every = knot_every
        p = self.parameters
        self._translation = [translation_filter(c.gain, c.frequency, c.damping, c.third, dt)
                             for c in p.translation]
        self._rotation = [rotation_filter(c.gain, c.frequency, c.damping, dt)
                          for c in p.rotation]
        self._tilt_lp = [tilt_filter(p.tilt.frequency, p.tilt.damping, dt) for _ in range(2)]
        self._max_step = math.radians(p.tilt.rate_limit_deg) * self.dt
        self._sin_max = math.sin(math.radians(p.tilt.max_deg))
        self._bank = FilterBank([*self._translation, *self._rotation, *self._tilt_lp])
        self._consts = np.zeros(WO_CONSTS)
        self._consts[[WO_GRAVITY, WO_TILT_GAIN, WO_SIN_MAX, WO_MAX_STEP]] = (
            GRAVITY, p.tilt.gain, self._sin_max, self._max_step)
        self._tilt = self._consts[WO_TILT:WO_TILT + 2]  # (φ, θ): the step's state, a view
        self.reset()

    @property
    def filters(self) -> dict[str, LinearFilter]:
        """Every linear filter by channel: ``surge``, ``sway``, ``heave`` (translation),
        ``roll``, ``pitch``, ``yaw`` (rotation), ``tilt_x``, ``tilt_y`` (the low-pass)."""
        names = ("surge", "sway", "heave", "roll", "pitch", "yaw", "tilt_x", "tilt_y")
        return dict(zip(names, [*self._translation, *self._rotation, *self._tilt_lp],
                        strict=True))

    # ------------------------------------------------------------------ sample by sample
    def reset(self, f0: object = None, omega0: object = None) -> None:
        """At rest for the vehicle's first sample (default: level at rest)."""
        f = _G0 if f0 is None else as_vector(f0, 3, "f")
        w = np.zeros(3) if omega0 is None else as_vector(omega0, 3, "omega")
        u = self._inputs(f[None, :])[0]
        self._bank.reset(np.concatenate([u[:3], w, u[3:]]))
        lp0 = np.array([[self._tilt_lp[0].dc_gain * u[3], self._tilt_lp[1].dc_gain * u[4]]])
        self._tilt[:] = self._tilt_target(lp0)[0]

    def step(self, f: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One sample ``dt`` on: the specific force ``f`` (3,) and angular velocity ``omega``
        (3,) in (finite: a live stream's parser checks them), the translation (3,) (m) and
        the angles (3,) (rad, roll-pitch-yaw) out: the eight filters and the tilt's rate
        limit in one compiled step (``_kernels/washout.py``)."""
        y = np.empty(WO_OUT)  # the caller keeps what step returns: a fresh array each call
        self.step_into(_vector3(f), _vector3(omega), y)
        return y[:3], y[3:6]

    def step_into(self, f: np.ndarray, omega: np.ndarray, out: np.ndarray) -> None:
        """:meth:`step` into ``out`` (8,: the translation, the angles, the tilt's low-pass)
        that the caller owns, ``f``, ``omega`` float64 arrays (3,): what a live loop calls
        once a tick (:class:`~stewart_dnn.cueing.CueTask`), nothing allocated."""
        if f.shape != (3,) or omega.shape != (3,) or out.shape != (WO_OUT,):
            raise ValueError(f"f, omega, out: expected shapes (3,), (3,), ({WO_OUT},), got "
                             f"{f.shape}, {omega.shape}, {out.shape}")
        if not washout_step_into(self._bank.bank, self._consts, f, omega, out):
            raise ValueError(f"f, omega: expected finite numbers, got {f!r}, {omega!r}")

    def steps(self, f: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` on every row of ``f``, ``omega`` (n, 3), in one compiled loop: the
        translations (n, 3) and the angles (n, 3)."""
        # writable C arrays whatever comes in (a VehicleMotion's are read-only): the one
        # specialisation `stewart-dnn compile` builds
        F = np.array(f, dtype=np.float64, order="C")
        W = np.array(omega, dtype=np.float64, order="C")
        if F.ndim != 2 or F.shape[1:] != (3,) or W.shape != F.shape:
            raise ValueError(f"f, omega: expected (n, 3) arrays of one shape, got {F.shape}, "
                             f"{W.shape}")
        out = np.empty((F.shape[0], WO_OUT))
        done = washout_steps_into(self._bank.bank, self._consts, F, W, out)
        if done < F.shape[0]:
            raise ValueError(f"f, omega, row {done}: expected finite numbers, got "
                             f"{F[done]!r}, {W[done]!r}")
        return out[:, :3], out[:, 3:6]

    # ------------------------------------------------------------------ a whole log
    def run(self, motion: VehicleMotion) -> WashoutRun:
        """The washout over a whole log (resampled to ``dt``), from rest at its first
        sample; the same numbers as :meth:`reset` then :meth:`step` on every sample."""
        if not isinstance(motion, VehicleMotion):
            raise ValueError(f"motion: expected a VehicleMotion, got {type(motion).__name__}")
        m = motion.resample(self.dt)
        self.reset(m.f[0], m.omega[0])
        tilt0 = self._tilt.copy()
        u = self._inputs(m.f)
        x = np.column_stack([filt.run(u[:, i]) for i, filt in enumerate(self._translation)])
        beta = np.column_stack([filt.run(m.omega[:, i])
                                for i, filt in enumerate(self._rotation)])
        lp = np.column_stack([filt.run(u[:, 3 + i]) for i, filt in enumerate(self._tilt_lp)])
        target = self._tilt_target(lp)
        tilt = np.empty_like(target)
        last = tilt0
        for k in range(target.shape[0]):
            last = _rate_limit(last, target[k], self._max_step)
            tilt[k] = last
        self._tilt[:] = last
        angles = beta + np.column_stack([tilt, np.zeros(len(tilt))])
        return WashoutRun(m.t, x, angles, tilt)

    def path(self, motion: VehicleMotion) -> PoseSamples:
        """The head's pose path (base frame) for ``motion``: ``p_0 + x`` and ``R`` at every
        ``knot_every``-th sample of :meth:`run` (positions a cubic spline, rotations
        scipy's ``RotationSpline``). Track it with ``PoseTask(path, gain=…, offset=head)``."""
        run = self.run(motion)
        k = np.arange(0, run.t.size, self.knot_every)
        if k[-1] != run.t.size - 1:
            k = np.append(k, run.t.size - 1)
        return PoseSamples(run.t[k], self.neutral + run.translation[k],
                           Rotation.from_euler("xyz", run.angles[k]))

    # ------------------------------------------------------------------ the equations
    def _inputs(self, f: np.ndarray) -> np.ndarray:
        """(n, 5): the translational inputs ``f − (0, 0, g)`` (n, 3) and the tilt's
        ``K_t (f_x, f_y)`` (n, 2)."""
        return np.column_stack([f - _G0, self.parameters.tilt.gain * f[:, :2]])

    def _tilt_target(self, lp: np.ndarray) -> np.ndarray:
        """(n, 2): roll ``φ* = asin(f_Ly/(g cos θ*))`` and pitch ``θ* = −asin(f_Lx/g)``."""
        s = self._sin_max
        theta = -np.arcsin(np.clip(lp[:, 0] / GRAVITY, -s, s))
        phi = np.arcsin(np.clip(lp[:, 1] / (GRAVITY * np.cos(theta)), -s, s))
        return np.column_stack([phi, theta])


def _vector3(v: object) -> np.ndarray:
    """``v`` as a writable float64 (3,) array (itself when it is one: the live loop's case;
    otherwise a copy, the one specialisation of the compiled step)."""
    if (type(v) is np.ndarray and v.dtype == np.float64 and v.shape == (3,)
            and v.flags.writeable and v.flags.c_contiguous):
        return v
    a = np.array(v, dtype=np.float64)
    if a.shape != (3,):
        raise ValueError(f"f, omega: expected 3 numbers each, got shape {a.shape}")
    return a


def _rate_limit(last: np.ndarray, target: np.ndarray, max_step: float) -> np.ndarray:
    """``last + clip(target − last, ±max_step)``."""
    return last + np.clip(target - last, -max_step, max_step)
