"""Live cueing: the washout stepped on a stream, tracked by the controller as a Python task.

A live stream has no pose path to precompute, so :class:`CueTask` holds the washout's latest
output as the reference of a full pose task (``docs/extending.md``: a :class:`Task` that
answers its rows in Python, stacked once a tick). Every tick, :meth:`CueTask.update` steps the
washout on the latest sample (``f``, ``ω``) and the controller asks :meth:`CueTask.matrices`:

    A2 = [[I, −[R h]×], [0, I]],   α = [ṗ_d + K (p_d − (p + R h)), ω_d + K_R log(R_d Rᵀ)]

— the rows of ``PoseTask`` for the head point ``h`` (the washout's :attr:`head`), with
``ṗ_d = (p_d,k − p_d,k−1)/dt`` and ``ω_d = log(R_d,k R_d,k−1ᵀ)/dt`` (base frame) from the
washout's last two outputs. The limits stay the controller's: every command within every
bound, a cue they cannot meet reported as relaxed ticks.

:func:`run_live` is that loop on a :class:`~stewart_dnn.cueing.MotionReceiver`'s stream, paced
to the wall clock for a bounded time (``stewart-dnn cue udp://HOST:PORT --seconds S``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._kernels import WO_OUT, so3_log_into
from .._validate import as_number
from ..controller import Controller, ControllerOptions
from ..geometry import Geometry
from ..plants import KinematicPlant
from ..pose import Pose, skew
from ..tasks import Task
from .evaluate import CueRun, Ticks, measured
from .motion import VehicleMotion
from .presets import rig_limits, washout_for
from .udp import MotionReceiver
from .washout import ClassicalWashout

__all__ = ["CueTask", "LiveRun", "run_live"]


def _rpy(angles: np.ndarray) -> np.ndarray:
    """``R_z(ψ) R_y(θ) R_x(φ)`` of ``angles = (φ, θ, ψ)`` written out: one sample of
    :func:`~stewart_dnn.cueing.washout.rotation_matrices`, without scipy's per-call cost."""
    cf, sf = math.cos(angles[0]), math.sin(angles[0])
    ct, st = math.cos(angles[1]), math.sin(angles[1])
    cp, sp = math.cos(angles[2]), math.sin(angles[2])
    return np.array([[cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
                     [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
                     [-st, ct * sf, ct * cf]])


def _log(R: np.ndarray) -> np.ndarray:
    """The rotation vector of ``R`` (the package's compiled so(3) log)."""
    w = np.empty(3)
    so3_log_into(np.ascontiguousarray(R), w)
    return w


class CueTask(Task):
    """The pose task of the washout's live output (module docstring): ``gain`` ``K`` and
    ``rotation_gain`` ``K_R`` (1/s; default ``K``). Call :meth:`reset` with the stream's
    first sample, then :meth:`update` once a tick, before the controller's step."""

    __slots__ = ("washout", "gain", "rotation_gain", "p_d", "R_d", "v_d", "w_d", "_y")

    def __init__(self, washout: ClassicalWashout, gain: float = 20.0,
                 rotation_gain: float | None = None) -> None:
        if not isinstance(washout, ClassicalWashout):
            raise ValueError(f"washout: expected a ClassicalWashout, got "
                             f"{type(washout).__name__}")
        for key, val in (("gain", gain), ("rotation_gain", rotation_gain)):
            if val is not None and not (np.isfinite(val) and val >= 0):
                raise ValueError(f"{key}: expected a non-negative gain (1/s), got {val!r}")
        self.washout = washout
        self._y = np.empty(WO_OUT)  # the washout's output, a tick's scratch
        self.gain = float(gain)
        self.rotation_gain = self.gain if rotation_gain is None else float(rotation_gain)
        self.reset()

    def reset(self, f: object = None, omega: object = None) -> None:
        """The washout at rest for the stream's first sample; the reference at neutral."""
        self.washout.reset(f, omega)
        self.p_d = np.array(self.washout.neutral)
        self.R_d = np.eye(3)
        self.v_d = np.zeros(3)
        self.w_d = np.zeros(3)

    def update(self, f: np.ndarray, omega: np.ndarray) -> None:
        """One washout step on the latest sample (``f``, ``omega``: float64 arrays (3,), as
        a :class:`~stewart_dnn.cueing.MotionSample` holds them): the new reference and its
        rates."""
        y = self._y
        self.washout.step_into(f, omega, y)
        p = self.washout.neutral + y[:3]
        R = _rpy(y[3:6])
        dt = self.washout.dt
        self.v_d = (p - self.p_d) / dt
        self.w_d = _log(R @ self.R_d.T) / dt
        self.p_d, self.R_d = p, R

    @property
    def rows(self) -> int:
        return 6

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        Rh = pose.rotation @ self.washout.head
        A2 = np.eye(6)
        A2[:3, 3:] = -skew(Rh)
        err_p = self.p_d - (pose.position + Rh)
        err_R = _log(self.R_d @ pose.rotation.T)
        alpha = np.concatenate([self.v_d + self.gain * err_p,
                                self.w_d + self.rotation_gain * err_R])
        return A2, alpha


@dataclass(frozen=True)
class LiveRun:
    """A live cueing run (:func:`run_live`): the ``cue`` (a
    :class:`~stewart_dnn.cueing.evaluate.CueRun` against the samples as the loop used them,
    ``vehicle``, one a tick),
    the ``samples`` taken (new ones the loop polled), the receiver's ``dropped`` and
    ``rejected`` datagrams, the ``late_ticks`` (started after their time) and whether a
    Ctrl-C stopped it (``interrupted``: the ticks until then are kept)."""

    cue: CueRun
    vehicle: VehicleMotion
    samples: int
    dropped: int
    rejected: int
    late_ticks: int
    interrupted: bool


def run_live(geometry: Geometry, receiver: MotionReceiver, seconds: float, *,
             rate: float = 1000.0, gain: float = 20.0, wait: float = 5.0,
             vehicle: str = "car", clock: Callable[[], float] = time.monotonic,
             ready: Callable[[], None] | None = None) -> LiveRun:
    """Cue the stream of ``receiver`` on the rig for ``seconds`` s of ticks at ``rate`` Hz,
    paced by ``clock``, with the rig's washout preset for ``vehicle``: the first sample
    awaited at most ``wait`` s (``TimeoutError``), then every tick the newest sample (or the
    last one held), one washout step (:class:`CueTask`), the controller's step with
    :func:`rig_limits` (``"exact"``) and the kinematic plant's. Every array is sized before
    the first tick; ``ready()`` is called when the loop is built and waits for the first
    sample."""
    dt = 1.0 / as_number(rate, "rate", "pos")
    n = int(round(as_number(seconds, "seconds", "pos") * rate))
    washout = washout_for(geometry, vehicle=vehicle, dt=dt)
    task = CueTask(washout, gain=gain)
    ctrl = Controller(geometry, [task], rig_limits(geometry, rate), "exact",
                      options=ControllerOptions.of(length_scale=geometry.size))
    robot = KinematicPlant(geometry, geometry.home())
    P, Rs, Q = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 6))
    Tau, F, W = np.zeros((n, 6)), np.empty((n, 3)), np.empty((n, 3))
    if ready is not None:
        ready()
    s = receiver.receive(wait)
    task.reset(s.f, s.omega)
    samples, late, relaxed, k, stopped = 1, 0, 0, 0, False
    pose = robot.pose
    start = clock()
    try:
        for k in range(n):
            ahead = start + k * dt - clock()
            if ahead > 0:
                time.sleep(ahead)
            late += ahead < -dt
            new = receiver.poll()
            if new is not None:
                s, samples = new, samples + 1
            P[k], Rs[k], Q[k], F[k], W[k] = (pose.position, pose.rotation, robot.lengths,
                                             s.f, s.omega)
            task.update(s.f, s.omega)
            Tau[k] = ctrl.step(k * dt, pose)
            relaxed += ctrl.last_status != "optimal"
            pose = robot.apply(Tau[k], dt)
        k = n
    except KeyboardInterrupt:
        stopped = True
    if k < 3:
        raise KeyboardInterrupt("interrupted before three ticks: nothing to measure")
    t = np.arange(k) * dt
    stream = VehicleMotion(t, F[:k], W[:k], name="udp")
    cue = measured(geometry, stream, "live washout + QP",
                   Ticks(t, P[:k], Rs[:k], Q[:k], Tau[:k]), washout.head, relaxed)
    return LiveRun(cue, stream, samples, receiver.dropped, receiver.rejected, late, stopped)
