"""A supervisor between a rig and a :class:`~stewart_dnn.controller.Controller`: each tick it
decides what is safe to send.

:class:`Supervisor` owns a controller (its geometry, its tasks, its limits and bound η) and
the last good measurement of the rig's actuators (leg lengths, or a rotary rig's crank
angles). The caller's loop — a serial port, UDP, the ROS 2 node — hands it measurements
(:meth:`~Supervisor.measure`) and targets (:meth:`~Supervisor.set_target`,
:meth:`~Supervisor.follow`) as they come, and asks it for the command to send each tick
(:meth:`~Supervisor.tick`). It keeps the controller's guarantees (every command within
every limit of eq 22, a refused tick a zero command) and adds what a rig needs:

* a measurement that is not finite, of the wrong shape, outside the stroke or servo range,
  farther from the last good one than the actuators could have moved since (speed bound ×
  elapsed × ``jump_margin``, plus a noise floor), or with no forward kinematics, is
  refused and counted; the last good one is kept. That closes a finite-but-absurd state
  (a position 1e20 away) as well as a NaN;
* no good measurement for ``state_timeout`` → a zero command (``"stale"``), until they
  return;
* a target that is not finite, not a rotation, or outside the workspace (an actuator
  beyond its range, a rod that cannot reach) is refused with its reason; the last valid
  target is held;
* with ``acceleration``, an :class:`~stewart_dnn.limits.ActuatorAccelerationLimit` of the
  same QP (compiled): a target that jumps is reached along commands that ramp at
  ``a_max``;
* it starts by holding the pose it first measures (no jump at start-up), and
  :meth:`~Supervisor.stop` sends zero for good.

The statuses (:data:`SUPERVISOR_STATUS`) and what each guarantees:

``"waiting"``
    No good measurement yet: the command is zero.
``"holding"``
    Holding the pose measured at start-up (the first good measurement's forward kinematics
    is the held target), so the first command of a rig at rest is ~0. Every command is the
    controller's: within every limit (speed η, acceleration, stroke), clipped into the box.
``"tracking"``
    Reaching the target of :meth:`~Supervisor.set_target`, or following the controller's
    own path (:meth:`~Supervisor.follow`); the same guarantees as ``"holding"``. A target
    out of reach within the limits this tick is still tracked (the controller's tick is
    ``"relaxed"``: every limit kept, the task met as nearly as they allow; counted).
``"stale"``
    No good measurement for more than ``state_timeout``: the command is zero (every
    actuator holds; a stop, which the acceleration limit does not delay). Ticks resume
    from the last good measurement as soon as one arrives.
``"stopped"``
    :meth:`~Supervisor.stop` was called: the command is zero, and stays zero.

A controller's tick that is refused or fails (``"invalid_input"``, ``"failed"``) sends zero
too, under its supervisor status; :attr:`Supervised.reason` says why.

A user's own loop (``rig`` reads the actuators and writes rates; any I/O)::

    sup = Supervisor(controller, SupervisorOptions(acceleration=20.0, period=1e-3))
    try:
        while running:
            t = time.monotonic()
            sup.measure(t, rig.read_positions())  # None, or why it was refused
            rig.write_rates(sup.tick(t).tau)
            sleep_until_next_tick()
    finally:
        rig.write_rates(sup.stop().tau)  # zero, also on Ctrl-C
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .controller import REACH_FACTOR, Controller, reach_bound
from .errors import KinematicsError, SupervisorError
from .kinematics import actuator_coordinates, fk_tolerance, forward_kinematics_arrays
from .limits import ActuatorAccelerationLimit, LegSpeedLimit
from .paths import Point
from .pose import Pose
from .tasks import PositionTask, Task

__all__ = ["Supervisor", "SupervisorOptions", "Supervised", "SUPERVISOR_STATUS"]

#: Every status a supervised tick can have (see the module's docstring for each guarantee).
SUPERVISOR_STATUS = ("waiting", "holding", "tracking", "stale", "stopped")

# The default noise floor of the jump test: a prismatic rig's in metres (× its length unit),
# a rotary rig's in radians (a hobby servo's potentiometer reads to a few tenths of a degree).
_FLOOR_M = 1e-4
_FLOOR_RAD = 1e-2
_FK_ITER = 50  # Newton steps of forward kinematics at most (warm: a few)
_ORTHO_EVERY = 64  # forward kinematics between two re-orthonormalisations of R
_ZERO = np.zeros(6)
_ZERO.setflags(write=False)
_COUNTS = ("ticks", "stale_ticks", "measurements", "glitches", "targets", "refused_targets",
           "relaxed", "refused_ticks")


def _fmt(a: np.ndarray) -> str:
    return np.array2string(np.asarray(a), precision=6)


def _positive(name: str, value: Any) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SupervisorError(f"{name}: expected a positive number, got {value!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise SupervisorError(f"{name}: expected a positive number, got {value!r}")
    return x


def _acceleration(value: Any) -> float | tuple[float, ...] | None:
    """``a_max`` checked: a float (one for every actuator) or six (a tuple: the options
    stay a hashable, comparable record), or None."""
    if value is None:
        return None
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise SupervisorError(f"acceleration: expected a positive number or six, got "
                              f"{value!r}") from None
    full = np.full(6, float(a)) if a.ndim == 0 else a
    if full.shape != (6,) or not np.all(np.isfinite(full) & (full > 0)):
        raise SupervisorError(f"acceleration: expected a positive finite a_max (actuator "
                              f"units/s²), or six, got {value!r}")
    return float(a) if a.ndim == 0 else tuple(float(x) for x in full)


@dataclass(frozen=True)
class SupervisorOptions:
    """A supervisor's settings, validated here (a :class:`~stewart_dnn.errors.SupervisorError`,
    a ``ValueError``, names the first that is wrong).

    ``state_timeout`` (s): longer than this without a good measurement is ``"stale"`` (zero
    command). ``jump_margin`` (≥ 1): a measurement farther from the last good one than
    ``η × elapsed × jump_margin + jump_floor`` on some actuator is a glitch (η: the
    controller's speed bound in force, :attr:`Controller.box`; no jump test without one).
    ``acceleration``: ``a_max`` (actuator units/s², scalar or (6,)) of an
    :class:`~stewart_dnn.limits.ActuatorAccelerationLimit` added to the controller's limits,
    over the tick ``period`` (s: the loop's nominal period, its ``Δt``); None: no limit.
    ``jump_floor``: the noise floor (actuator units; None: 0.1 mm × the geometry's length
    unit for legs, 0.01 rad for servos), also the tolerance of the range test.
    """

    state_timeout: float = 0.02
    jump_margin: float = 2.0
    acceleration: float | tuple[float, ...] | None = None
    period: float = 1e-3
    jump_floor: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "state_timeout", _positive("state_timeout",
                                                            self.state_timeout))
        margin = _positive("jump_margin", self.jump_margin)
        if margin < 1.0:
            raise SupervisorError(f"jump_margin: expected at least 1 (the actuators' own "
                                  f"speed bound), got {self.jump_margin!r}")
        object.__setattr__(self, "jump_margin", margin)
        object.__setattr__(self, "acceleration", _acceleration(self.acceleration))
        object.__setattr__(self, "period", _positive("period", self.period))
        if self.jump_floor is not None:
            object.__setattr__(self, "jump_floor", _positive("jump_floor", self.jump_floor))


@dataclass(frozen=True, slots=True)
class Supervised:
    """One supervised tick: the command ``tau`` (6,, read-only) to send now, the
    supervisor's ``status`` (one of :data:`SUPERVISOR_STATUS`), why (``reason``; "" when
    all is well), the controller's tick status (``tick_status``: ``"optimal"``,
    ``"relaxed"``, ...; None when the controller did not tick: waiting, stale, stopped) and
    the tick's time ``t``."""

    tau: np.ndarray
    status: str
    reason: str
    tick_status: str | None
    t: float


def _held_stack(controller: Controller, pose: Pose) -> tuple[list[Task], list[int], np.ndarray]:
    """The controller's tasks with their references held at ``pose`` (each task's
    :meth:`~stewart_dnn.tasks.Task.held_at`; the shorthand's: a position task on a fixed
    point with its gain and offset), the indices of the held tasks and the point the
    target is for (the first held task's tool point, in the platform frame)."""
    stack = controller.stack
    if getattr(stack[0], "path", True) is None and controller.trajectory is not None:
        # the shorthand (its stack is one rate task): its point task, held
        point: Task = PositionTask(Point(pose.transform(controller.offset)),
                                   gain=controller.gain, offset=controller.offset)
        return [point], [0], np.array(controller.offset, dtype=np.float64)
    out: list[Task] = []
    held: list[int] = []
    for i, task in enumerate(stack):
        new = task.held_at(pose)
        if new is not None:
            held.append(i)
        out.append(task if new is None else new)
    tools = [stack[i].tool_point for i in held if stack[i].tool_point is not None]
    return out, held, np.array(tools[0] if tools else np.zeros(3), dtype=np.float64)


class Supervisor:
    """A :class:`~stewart_dnn.controller.Controller` made safe to run on a rig (the module's
    docstring: the statuses and what each guarantees).

    ``controller`` gives the geometry, the tasks (its path is what :meth:`follow` runs),
    the limits and the solver; ``options`` the supervisor's settings
    (:class:`SupervisorOptions`). The supervisor ticks copies of it
    (:meth:`Controller.replace`): one with the tasks' references held (the start pose, a
    target), one on the controller's own path, both with the acceleration limit when
    ``options.acceleration`` is set. Not thread-safe: call it from one loop.
    """

    def __init__(self, controller: Controller, options: SupervisorOptions | None = None
                 ) -> None:
        if not isinstance(controller, Controller):
            raise SupervisorError(f"controller: expected a Controller, got "
                                  f"{type(controller).__name__}")
        options = SupervisorOptions() if options is None else options
        if not isinstance(options, SupervisorOptions):
            raise SupervisorError(f"options: expected a SupervisorOptions, got "
                                  f"{type(options).__name__}")
        self.options = options
        self._base = controller
        g = controller.geometry
        self.geometry = g
        self._range = g.actuator_range
        self._unit = "rad" if g.is_rotary else "m"
        self._floor = options.jump_floor if options.jump_floor is not None else \
            (_FLOOR_RAD if g.is_rotary else _FLOOR_M * g.length_unit)
        self._fk_tol = fk_tolerance(g)
        self._act = np.array(g.packed_actuation)
        self._reach = reach_bound(g) / REACH_FACTOR  # the farthest any pose puts p
        self._eta: np.ndarray | None = None  # a speed bound set here (set_eta), else None
        self._acc = options.acceleration
        # the last good measurement's pose as arrays (the per-tick path), its Pose built
        # when asked; how many forward kinematics since R was last re-orthonormalised
        self._p: np.ndarray | None = None
        self._R = np.eye(3)
        self._pose: Pose | None = None
        self._fk_count = 0
        self._q: np.ndarray | None = None
        self._t_meas = -math.inf
        self._target_p = np.zeros(3)
        self._target_R = np.eye(3)
        self._mode = "holding"  # "holding", "target", "follow"
        self._t0: float | None = None
        self._stopped = False
        self._stop_reason = ""
        self._resync = False  # the active controller's τ_prev is not what was sent last
        self._sent = _ZERO
        self.counts: dict[str, int] = dict.fromkeys(_COUNTS, 0)
        self.last_refusal = ""
        self._build()

    # ------------------------------------------------------------------ the controllers
    def _build(self) -> None:
        """The held and the path controllers, from the one given (the acceleration limit
        added), with the settings made here reapplied."""
        base = self._base
        limits = list(base.limits)
        if self._acc is not None:
            limits.append(ActuatorAccelerationLimit(np.asarray(self._acc), self.options.period))
        base = base.replace(limits=limits)  # a copy: the caller's controller is not ticked
        self._follow = base
        pose = self.pose
        stack, self._held, self._offset = _held_stack(
            base, pose if pose is not None else self.geometry.home())
        for i in self._held:
            gains = stack[i].gains
            if gains and not any(v > 0 for v in gains.values()):
                raise SupervisorError(
                    f"gain: task {i} ({type(stack[i]).__name__}) has no feedback gain "
                    f"({gains}): a held target would never be reached. Give the controller "
                    "a gain (a scenario's: Scenario.with_overrides(gain=sc.sampled_gain))")
        self._hold_ctrl = base.replace(tasks=stack)
        for c in (self._follow, self._hold_ctrl):
            if self._eta is not None:
                for leg in range(6):
                    c.set_leg_speed(leg, float(self._eta[leg]))
            c.set_previous_command(self._sent)
        if self._p is not None:
            self._hold(self._target_p, self._target_R)
        self._active = self._follow if self._mode == "follow" else self._hold_ctrl

    def _hold(self, p: np.ndarray, R: np.ndarray) -> None:
        c = self._hold_ctrl
        stack = c.stack
        for i in self._held:
            c.hold_reference(i, None if stack[i].tool_point is None else p,
                             None if stack[i].tool_axes is None else R)
        c.set_orientation_gain(c.orientation_gain, R)

    def _switch(self, controller: Controller) -> None:
        if controller is not self._active:
            controller.reset()
            controller.set_previous_command(self._sent)
            self._active = controller

    @property
    def controller(self) -> Controller:
        """The controller that ticks now (the held one, or the path's after
        :meth:`follow`)."""
        return self._active

    # ------------------------------------------------------------------ what it knows
    @property
    def pose(self) -> Pose | None:
        """The forward kinematics of the last good measurement (None before the first)."""
        if self._pose is None and self._p is not None:
            self._pose = Pose._trusted(self._p, self._R)
        return self._pose

    @property
    def acceleration(self) -> float | tuple[float, ...] | None:
        """The acceleration limit's ``a_max`` in force (:meth:`set_acceleration`)."""
        return self._acc

    @property
    def measured_at(self) -> float | None:
        """The time (s) of the last good measurement (None before the first): a tick more
        than ``state_timeout`` after it is ``"stale"``."""
        return None if self._q is None else self._t_meas

    @property
    def positions(self) -> np.ndarray | None:
        """The last good measurement (6,) (None before the first)."""
        return None if self._q is None else self._q.copy()

    @property
    def target(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The held target ``(position, rotation)`` in the base frame (the position of the
        tool point, :attr:`offset`); None before the first measurement."""
        if self._p is None:
            return None
        return self._target_p.copy(), self._target_R.copy()

    @property
    def offset(self) -> np.ndarray:
        """The point (platform frame) whose position a target gives."""
        return self._offset.copy()

    @property
    def status(self) -> str:
        """What the next tick would be, from what is known now (one of
        :data:`SUPERVISOR_STATUS`; ``"stale"`` is decided at the tick, by its time)."""
        if self._stopped:
            return "stopped"
        if self._p is None:
            return "waiting"
        return "holding" if self._mode == "holding" else "tracking"

    # ------------------------------------------------------------------ inputs
    def _refuse(self, key: str, reason: str) -> str:
        self.counts[key] += 1
        self.last_refusal = reason
        return reason

    def measure(self, t: float, positions: Any) -> str | None:
        """A measurement of the actuators at time ``t`` (s, the clock of :meth:`tick`):
        ``positions`` (6,) the leg lengths (m) or crank angles (rad). Returns None when it
        is accepted (it becomes the state the controller ticks on), else why it was refused
        (a glitch: counted in ``counts["glitches"]``, the last good measurement kept)."""
        self.counts["measurements"] += 1
        try:
            t = float(t)
            q = np.array(positions, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            return self._refuse("glitches", f"measurement: expected a time and six numbers, "
                                f"got {positions!r}")
        if not math.isfinite(t):
            return self._refuse("glitches", f"measurement: its time {t!r} is not finite")
        if q.shape != (6,):
            return self._refuse("glitches", f"measurement: expected 6 actuator positions, "
                                f"got shape {q.shape}")
        if not np.isfinite(q).all():
            return self._refuse("glitches", f"measurement: NaN or infinite positions "
                                f"{_fmt(q)}")
        reason = self._implausible(t, q)
        if reason:
            return self._refuse("glitches", reason)
        if not self._forward(q):
            return self._refuse("glitches", f"measurement: no forward kinematics of {_fmt(q)} "
                                f"{self._unit} (unreachable, or far from the last good pose)")
        first = self._q is None
        self._q, self._t_meas = q, t
        if first:  # start-up: hold what is measured
            assert self._p is not None
            self._target_p = self._p + self._R @ self._offset
            self._target_R = self._R.copy()
            self._hold(self._target_p, self._target_R)
        return None

    def _forward(self, q: np.ndarray) -> bool:
        """The pose of actuator positions ``q`` (eq 11 inverted, Newton from the last good
        pose) made the measured one; False (nothing changed) when it does not converge (a
        residual not finite does not either)."""
        g = self.geometry
        if self._p is None:
            home = g.home()
            p0, R0 = home.position, home.rotation
        else:
            p0, R0 = self._p, self._R
        p, R, _, _, status = forward_kinematics_arrays(
            g.base_points, g.platform_points, q, p0, R0, self._fk_tol, _FK_ITER, self._act)
        if status != 0:
            return False
        self._fk_count += 1
        if self._fk_count >= _ORTHO_EVERY:
            # a step of the polar iteration: each FK starts from the last one's R, so the
            # round-off of its exp-map products must not accumulate over measurements
            R = 1.5 * R - 0.5 * (R @ R.T) @ R
            self._fk_count = 0
        self._p, self._R, self._pose = p, R, None
        return True

    def _implausible(self, t: float, q: np.ndarray) -> str:
        """Why ``q`` at ``t`` is no state of the rig ("" when it may be one). (The
        per-measurement path: array methods, the messages built only for a refusal.)"""
        floor = self._floor
        if self._range is not None:
            lo, hi = self._range
            if q.min() < lo - floor or q.max() > hi + floor:
                what = "servo range" if self.geometry.is_rotary else "stroke"
                return (f"measurement: {_fmt(q)} {self._unit} is outside the {what} "
                        f"[{lo}, {hi}] {self._unit}")
        elif not self.geometry.is_rotary and q.min() <= 0:
            return f"measurement: {_fmt(q)} m has a leg of no positive length"
        if self._q is None:
            return ""
        dt = t - self._t_meas
        if dt < 0:
            return (f"measurement: its time {t} s is before the last good one's "
                    f"({self._t_meas} s)")
        box = self._active.box
        if box is None:
            return ""
        excess = np.abs(q - self._q) - (box * (dt * self.options.jump_margin) + floor)
        if excess.max() > 0:
            i = int(excess.argmax())
            jump = abs(q[i] - self._q[i])
            return (f"measurement: actuator {i} moved {jump:.6g} {self._unit} in {dt:.6g} s, "
                    f"more than it can ({jump - excess[i]:.6g} {self._unit}: its speed "
                    f"bound × elapsed × {self.options.jump_margin:g} + {floor:g}): a glitch")
        return ""

    def set_target(self, position: Any, rotation: Any = None) -> str | None:
        """Hold ``position`` (3,, base frame, of the point :attr:`offset`) and ``rotation``
        (3, 3; None: the rotation held now) from the next tick on: replaces the tasks'
        references with a held target (:meth:`Controller.hold_reference`). Returns None
        when accepted, else why it was refused (not finite, not a rotation, no measurement
        yet, outside the workspace; counted in ``counts["refused_targets"]``): the last
        valid target is held."""
        self.counts["targets"] += 1
        key = "refused_targets"
        try:
            p = np.array(position, dtype=np.float64)
            R = self._target_R if rotation is None else np.array(rotation, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            return self._refuse(key, f"target: expected numbers, got {position!r}, "
                                f"{rotation!r}")
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            return self._refuse(key, f"target: expected a finite 3-vector, got {position!r}")
        if not self._held:
            return self._refuse(key, "target: the controller's tasks hold no point or "
                                "rotation (no task of it has a reference to hold)")
        if self._p is None:
            return self._refuse(key, "target: no measurement yet (the rig's pose is "
                                "unknown)")
        try:
            pose = Pose(p - R @ self._offset, R)
        except ValueError as exc:
            return self._refuse(key, f"target: {exc}")
        reason = self._unreachable(pose)
        if reason:
            return self._refuse(key, reason)
        self._target_p, self._target_R = p, np.array(pose.rotation)
        self._hold(p, self._target_R)
        self._mode = "target"
        self._switch(self._hold_ctrl)
        return None

    def _unreachable(self, pose: Pose) -> str:
        """Why no actuator positions reach ``pose`` ("" when they do)."""
        if float(np.linalg.norm(pose.position)) > self._reach:
            return (f"target: outside the workspace ({pose.position} is beyond the "
                    f"platform's reach, {self._reach:.6g} from the base's origin)")
        try:
            q = actuator_coordinates(self.geometry, pose)
        except KinematicsError as exc:
            return f"target: unreachable ({exc})"
        if not np.all(np.isfinite(q)):
            return "target: unreachable (no actuator positions reach it)"
        if self._range is not None:
            lo, hi = self._range
            bad = np.flatnonzero((q < lo) | (q > hi))
            if bad.size:
                i = int(bad[0])
                what = "servo range" if self.geometry.is_rotary else "stroke"
                return (f"target: outside the workspace (actuator {i} would be at "
                        f"{q[i]:.6g} {self._unit}, its {what} [{lo}, {hi}] {self._unit})")
        elif not self.geometry.is_rotary and np.any(q <= 0):
            return "target: outside the workspace (a leg of no positive length)"
        return ""

    def follow(self, t0: float | None = None) -> None:
        """Run the controller's own path (the scenario's) from now: its time 0 at ``t0``
        (s, the clock of :meth:`tick`; None: the next tick's time), from wherever the rig
        is (its gain pulls the rig onto the path, within every limit)."""
        if t0 is not None and not math.isfinite(float(t0)):
            raise SupervisorError(f"t0: expected a finite time (s), got {t0!r}")
        self._t0 = None if t0 is None else float(t0)  # None: the next tick's time
        self._mode = "follow"
        self._switch(self._follow)

    # ------------------------------------------------------------------ settings
    def set_eta(self, eta: float | np.ndarray) -> None:
        """Every actuator's speed bound η (m/s or rad/s; scalar or (6,)) from the next tick
        on (the controllers' first :class:`~stewart_dnn.limits.LegSpeedLimit`): a
        :class:`~stewart_dnn.errors.SupervisorError` for a value not positive and finite,
        or a controller without one; nothing changes then."""
        e = np.array(eta, dtype=np.float64) if not isinstance(eta, str) else np.array(np.nan)
        e = np.full(6, float(e)) if e.ndim == 0 else e
        if e.shape != (6,) or not np.all(np.isfinite(e) & (e > 0)):
            raise SupervisorError(f"eta: expected a positive speed bound, or six, got {eta!r}")
        if not any(isinstance(lim, LegSpeedLimit) for lim in self._follow.limits):
            raise SupervisorError("eta: the controller has no speed limit (LegSpeedLimit)")
        self._eta = e
        for c in (self._follow, self._hold_ctrl):
            for leg in range(6):
                c.set_leg_speed(leg, float(e[leg]))

    def set_gain(self, gain: float) -> None:
        """The feedback gain ``K`` (1/s, positive) of the shorthand's position task (the
        controller's :meth:`~Controller.set_gain`), or the tasks' ``gain``, and of the held
        target's; the controllers are rebuilt (as by :meth:`set_acceleration`)."""
        g = float(gain) if not isinstance(gain, str) else math.nan
        if not (math.isfinite(g) and g > 0):
            raise SupervisorError(f"gain: expected a positive number (with none a held "
                                  f"target is never reached), got {gain!r}")
        base = self._base
        stack = base.stack
        if getattr(stack[0], "path", True) is None and base.trajectory is not None:
            base = base.replace()  # the shorthand: its gain (not the caller's controller's)
            base.set_gain(g)
        else:
            base = base.replace(tasks=[t.with_gains(gain=g) if "gain" in t.gains else t
                                       for t in stack])
        self._base = base
        self._build()

    def set_orientation_gain(self, gain: float) -> None:
        """The orientation hold's gain (1/s, note 9) of both controllers."""
        g = float(gain) if not isinstance(gain, str) else math.nan
        if not (math.isfinite(g) and g >= 0):
            raise SupervisorError(f"orientation_gain: expected a non-negative number, got "
                                  f"{gain!r}")
        self._base = self._base.replace()  # (not the caller's controller)
        self._base.set_orientation_gain(g)
        for c in (self._follow, self._hold_ctrl):
            c.set_orientation_gain(g)

    def set_acceleration(self, a_max: float | tuple[float, ...] | None) -> None:
        """The acceleration limit's ``a_max`` (None: none) from the next tick on; the
        controllers are rebuilt (their warm state fresh, the last command kept as
        ``τ_prev``)."""
        self._acc = _acceleration(a_max)
        self._build()

    # ------------------------------------------------------------------ ticks
    def _zero(self, t: float, status: str, reason: str) -> Supervised:
        if self._sent is not _ZERO:
            self._sent = _ZERO
            self._resync = True
        return Supervised(_ZERO, status, reason, None, t)

    def tick(self, t: float) -> Supervised:
        """The command to send at time ``t`` (s): the controller's tick on the last good
        measurement (``"holding"``, ``"tracking"``), or zero (``"waiting"``, ``"stale"``,
        ``"stopped"``). Never a command beyond any limit of the controller."""
        self.counts["ticks"] += 1
        if self._stopped:
            return Supervised(_ZERO, "stopped", self._stop_reason, None, t)
        if self._p is None:
            return self._zero(t, "waiting", "no measurement yet")
        age = t - self._t_meas
        if not age <= self.options.state_timeout:
            self.counts["stale_ticks"] += 1
            if not math.isfinite(age):
                return self._zero(t, "stale", f"the tick's time {t!r} is not finite")
            return self._zero(t, "stale", f"no good measurement for {age:.6g} s (state_timeout "
                              f"{self.options.state_timeout:g} s)")
        c = self._active
        if self._resync:
            c.set_previous_command(self._sent)
            self._resync = False
        tc = t
        if self._mode == "follow":
            if self._t0 is None:
                self._t0 = t
            tc = t - self._t0
        tau = c.step_arrays(tc, self._p, self._R).copy()
        tau.setflags(write=False)
        self._sent = tau
        tick_status = c.last_status
        reason = ""
        if tick_status == "relaxed":
            self.counts["relaxed"] += 1
            reason = "the target is not reachable within the limits this tick (relaxed)"
        elif tick_status in ("invalid_input", "failed"):
            self.counts["refused_ticks"] += 1
            reason = f"the controller's tick was {tick_status!r}: zero command"
        return Supervised(tau, "holding" if self._mode == "holding" else "tracking", reason,
                          tick_status, t)

    def stop(self, reason: str = "stop() called") -> Supervised:
        """A zero command, status ``"stopped"``; every later tick is zero too."""
        self._stopped = True
        self._stop_reason = str(reason)
        t = self._t_meas if math.isfinite(self._t_meas) else 0.0
        return self._zero(t, "stopped", reason)
