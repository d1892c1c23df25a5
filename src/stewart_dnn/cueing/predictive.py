"""Predictive (MPC) cueing: the surge–pitch and sway–roll cues planned ahead by a QP.

The classical washout (:mod:`.washout`) filters first and meets the tilt's rate limit by
falling behind: a braking force that needs 8° of tilt at 3°/s is felt 2.7 s late. Model
predictive cueing (Dagdelen et al. 2009, *Model-based predictive motion cueing strategy for
vehicle driving simulators*, Control Engineering Practice 17(9)) plans the platform's motion
over a horizon instead, within the platform's limits: every plan interval ``h`` it solves a
small QP and applies its first step (receding horizon).

Per horizontal axis pair — surge with pitch (``σ = −1``), sway with roll (``σ = +1``) — the
linearised head dynamics (small tilt ``θ``; the head's translation ``x`` in the base frame,
its acceleration ``a`` and the tilt's rate ``u`` held over each ``h``)::

    ẋ = v,  v̇ = a,  θ̇ = u,
    f_p = a + σ g (θ + β)           (the specific force at the head, first order in θ)
    e   = f_p − f_v = a + σ g θ − r,   r = f_v − σ g β

(``r`` taken at each plan step's start: the log seen at ``1/h``, 10 Hz by default.)
``β`` is the classical washout's rotation cue of the same axis (the vehicle's own pitch or
roll rate, high-passed: :class:`~stewart_dnn.cueing.RotationChannel`), known ahead and
compensated; heave and yaw are the classical washout's. The QP per plan step, over the
horizon (inputs ``k = 0 … N−1``, ``e_k`` at the step's mean tilt, states ``k = 1 … N``),
minimises::

    h Σ_k  w_force e_k² + w_acceleration a_k² + w_rate u_k²
         + w_position x_k² + w_speed v_k² + w_tilt θ_k²

subject to ``|x_k| ≤ X``, ``|v_k| ≤ V``, ``|θ_k| ≤ Θ`` and ``|u_k| ≤ ṙ`` (the tilt's
largest angle, and its rate at most the canals' threshold of the axis — the classical tilt
coordination's one rate by default; the shipped rigs' plans take roll's 3.0 and pitch's
3.6 °/s, :data:`~stewart_dnn.cueing.THRESHOLDS`): always feasible, since an unbounded
``a`` stops the head within one step; the bounds hold at the plan's steps (between them
the head moves on the parabola of ``a``). With ``preview`` the QP sees the log's future (a
recorded ride, a scripted manoeuvre: the tilt starts before the braking); without it the
vehicle's current specific force is held over the horizon (all a live stream allows). The
cost weighs the raw error, not the perceived one (the otolith model's): with a horizon
shorter than the otolith's memory (``τ_L = 5.33 s``) a plan on the perceived error chases,
after a cue it could not give, the vehicle's lingering percept with the vehicle at rest
(``docs/cueing.md``, "Predictive cueing").
The QP: daqp through ``qpsolvers``, its matrices condensed once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from .._validate import as_number, as_vector
from ..paths import PoseSamples
from .motion import GRAVITY, VehicleMotion
from .washout import ClassicalWashout, WashoutRun

__all__ = ["PredictiveParameters", "PredictiveCueing"]


@dataclass(frozen=True)
class PredictiveParameters:
    """The plan (module docstring): its ``step`` ``h`` (s) and ``horizon`` ``N`` (steps:
    ``N h`` seconds looked ahead), the head's ``translation_limit`` ``X`` (m, each horizontal
    axis, from neutral) and ``speed_limit`` ``V`` (m/s); the cost's weights, each per second
    of horizon (``w_force`` on the specific-force error, ``w_tilt``, ``w_position`` and
    ``w_speed`` pulling to neutral, ``w_acceleration``, ``w_rate`` on the tilt's rate, felt
    by the canals); ``preview``: the log's future known (a recorded ride) or the current cue
    held (a live stream). The tilt's largest angle and rate are the washout's
    (:class:`~stewart_dnn.cueing.TiltCoordination`) unless ``tilt_max_deg`` or
    ``tilt_rate_deg`` (roll, pitch) are given."""

    step: float = 0.1
    horizon: int = 40
    translation_limit: float = 0.1
    speed_limit: float = 0.15
    tilt_max_deg: float | None = None
    tilt_rate_deg: tuple[float, float] | None = None
    w_force: float = 1.0
    w_position: float = 1.0
    w_speed: float = 0.1
    w_tilt: float = 0.1
    w_acceleration: float = 1e-3
    w_rate: float = 1.0
    preview: bool = True

    def __post_init__(self) -> None:
        for name in ("step", "translation_limit", "speed_limit"):
            object.__setattr__(self, name, as_number(getattr(self, name), name, "pos"))
        for name in ("w_force", "w_position", "w_speed", "w_tilt",
                     "w_acceleration", "w_rate"):
            object.__setattr__(self, name, as_number(getattr(self, name), name, "nonneg"))
        if not (isinstance(self.horizon, int) and not isinstance(self.horizon, bool)
                and 1 <= self.horizon <= 400):
            raise ValueError(f"horizon: expected an integer from 1 to 400 (steps), got "
                             f"{self.horizon!r}")
        if self.tilt_max_deg is not None:
            largest = as_number(self.tilt_max_deg, "tilt_max_deg", "pos")
            if largest >= 90.0:
                raise ValueError(f"tilt_max_deg: expected less than 90°, got {largest!r}")
            object.__setattr__(self, "tilt_max_deg", largest)
        if self.tilt_rate_deg is not None:
            rates = tuple(as_vector(self.tilt_rate_deg, 2, "tilt_rate_deg").tolist())
            if not all(r > 0 for r in rates):
                raise ValueError(f"tilt_rate_deg: expected two positive rates (°/s: roll, "
                                 f"pitch), got {self.tilt_rate_deg!r}")
            object.__setattr__(self, "tilt_rate_deg", rates)
        if not isinstance(self.preview, bool):
            raise ValueError(f"preview: expected true or false, got {self.preview!r}")


class _AxisPlan:
    """One axis pair's condensed QP (module docstring) over the state ``z = (x, v, θ)``."""

    def __init__(self, p: PredictiveParameters, sigma: float, tilt_max: float,
                 tilt_rate: float) -> None:
        h, N = p.step, p.horizon
        # the exact step of ẋ = v, v̇ = a, θ̇ = u with a, u held over h
        self.Ad = np.array([[1.0, h, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        self.Bw = np.array([[0.5 * h * h, 0.0], [h, 0.0], [0.0, h]])
        # Z_k = Sz_k z0 + Sw_k W (k = 0..N: the state at the start of step k), W = (a, u)
        Sz = np.zeros((N + 1, 3, 3))
        Sw = np.zeros((N + 1, 3, 2 * N))
        Sz[0] = np.eye(3)
        for k in range(N):
            Sz[k + 1] = self.Ad @ Sz[k]
            Sw[k + 1] = self.Ad @ Sw[k]
            Sw[k + 1, :, k], Sw[k + 1, :, N + k] = self.Bw[:, 0], self.Bw[:, 1]
        # e_k = a_k + σ g θ̄_k − r_k, θ̄_k = θ_k + h u_k / 2 (the step's mean tilt)
        Ew = sigma * GRAVITY * Sw[:N, 2]
        Ew[:, :N] += np.eye(N)
        Ew[:, N:] += 0.5 * h * sigma * GRAVITY * np.eye(N)
        Ez = sigma * GRAVITY * Sz[:N, 2]
        # the costed rows: e_k (k < N), then x, v, θ at k = 1..N
        Y = np.vstack([Ew, Sw[1:].reshape(3 * N, 2 * N)])
        self._Yz = np.vstack([Ez, Sz[1:].reshape(3 * N, 3)])
        self._Yr = np.vstack([-np.eye(N), np.zeros((3 * N, N))])
        Q = h * np.r_[np.full(N, p.w_force), np.tile([p.w_position, p.w_speed, p.w_tilt], N)]
        Rw = h * np.r_[np.full(N, p.w_acceleration), np.full(N, p.w_rate)]
        self.H = 2.0 * (Y.T @ (Q[:, None] * Y) + np.diag(Rw))
        self._YQ = 2.0 * Y.T * Q
        self._Gz = Sz[1:].reshape(3 * N, 3)
        self._Gw = Sw[1:].reshape(3 * N, 2 * N)
        self._G = np.vstack([self._Gw, -self._Gw])
        self._lim = np.tile([p.translation_limit, p.speed_limit, tilt_max], N)
        self._ub = np.r_[np.full(N, np.inf), np.full(N, tilt_rate)]
        self.N = N

    def solve(self, z: np.ndarray, r: np.ndarray) -> np.ndarray:
        """The first step's inputs ``(a_0, u_0)`` from the state ``z`` (3,), the vehicle's
        cue ``r`` (N,) over the horizon (``r = f_v − σ g β``)."""
        from qpsolvers import solve_qp

        g = self._YQ @ (self._Yz @ z + self._Yr @ r)
        free = self._Gz @ z
        h = np.r_[self._lim - free, self._lim + free]
        w = solve_qp(self.H, g, self._G, h, lb=-self._ub, ub=self._ub, solver="daqp")
        if w is None:  # not expected: a = −2v/h stops the head within one step
            raise RuntimeError("the predictive cueing's plan found no solution")
        return np.array([w[0], w[self.N]])


class PredictiveCueing:
    """Predictive cueing (module docstring) with ``parameters``, around the classical
    ``washout`` whose heave, yaw and rotation channels it keeps (its surge, sway and tilt
    coordination replaced by the plan). :meth:`run` and :meth:`path` as
    :class:`~stewart_dnn.cueing.ClassicalWashout`'s; :attr:`tilt_max` (rad) and
    :attr:`tilt_rates` (roll, pitch; rad/s) the plan's tilt limits."""

    def __init__(self, washout: ClassicalWashout,
                 parameters: PredictiveParameters | None = None) -> None:
        if not isinstance(washout, ClassicalWashout):
            raise ValueError(f"washout: expected a ClassicalWashout, got "
                             f"{type(washout).__name__}")
        self.washout = washout
        self.parameters = parameters if parameters is not None else PredictiveParameters()
        if not isinstance(self.parameters, PredictiveParameters):
            raise ValueError(f"parameters: expected a PredictiveParameters, got "
                             f"{type(self.parameters).__name__}")
        ratio = self.parameters.step / washout.dt
        self._every = int(round(ratio))
        if abs(ratio - self._every) > 1e-9 or self._every < 1:
            raise ValueError(f"parameters.step: expected a multiple of the washout's dt "
                             f"({washout.dt:g} s), got {self.parameters.step:g} s")
        p, tilt = self.parameters, washout.parameters.tilt
        largest = math.radians(tilt.max_deg if p.tilt_max_deg is None else p.tilt_max_deg)
        roll, pitch = ((tilt.rate_limit_deg,) * 2 if p.tilt_rate_deg is None
                       else p.tilt_rate_deg)
        self._plans = (_AxisPlan(p, -1.0, largest, math.radians(pitch)),
                       _AxisPlan(p, 1.0, largest, math.radians(roll)))
        self.tilt_max = largest
        self.tilt_rates = (math.radians(roll), math.radians(pitch))

    @property
    def head(self) -> np.ndarray:
        """The head in the platform frame (the washout's): the pose task's ``offset``."""
        return self.washout.head

    def run(self, motion: VehicleMotion) -> WashoutRun:
        """The cue over a whole log on the washout's grid: the plan every ``step``."""
        base = self.washout.run(motion)
        m = motion.resample(self.washout.dt)
        beta = base.angles - np.column_stack([base.tilt, np.zeros(len(base.tilt))])
        p = self.parameters
        n, every, N = m.t.size, self._every, p.horizon
        knots = np.arange(0, n, every)
        translation = base.translation.copy()
        tilt = np.zeros((n, 2))
        # axis pair i: surge (x) with pitch (angle 1), sway (y) with roll (angle 0)
        for i, (plan, angle, sigma) in enumerate(((self._plans[0], 1, -1.0),
                                                  (self._plans[1], 0, 1.0))):
            r_all = m.f[knots, i] - sigma * GRAVITY * beta[knots, angle]
            z = np.zeros(3)
            for j, k in enumerate(knots):
                if p.preview:
                    r = r_all[np.minimum(np.arange(j, j + N), knots.size - 1)]
                else:
                    r = np.full(N, r_all[j])
                a, u = plan.solve(z, r)
                stop = min(k + every, n)
                tau = (np.arange(k, stop) - k) * self.washout.dt
                translation[k:stop, i] = z[0] + z[1] * tau + 0.5 * a * tau ** 2
                tilt[k:stop, angle] = z[2] + u * tau
                z = plan.Ad @ z + plan.Bw @ np.array([a, u])
        angles = beta + np.column_stack([tilt, np.zeros(n)])
        return WashoutRun(m.t, translation, angles, tilt)

    def path(self, motion: VehicleMotion) -> PoseSamples:
        """The head's pose path for ``motion`` (as :meth:`ClassicalWashout.path`)."""
        run = self.run(motion)
        k = np.arange(0, run.t.size, self.washout.knot_every)
        if k[-1] != run.t.size - 1:
            k = np.append(k, run.t.size - 1)
        return PoseSamples(run.t[k], self.washout.neutral + run.translation[k],
                           Rotation.from_euler("xyz", run.angles[k]))
