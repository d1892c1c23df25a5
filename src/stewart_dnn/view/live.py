"""``stewart-dnn live SCENARIO``: the controller running live, steered from the browser.

:class:`LiveLoop` runs the scenario's sampled controller (the compiled tick,
:meth:`Controller.step_arrays`) on its plant at the scenario's rate in a background thread,
against a target the page moves (:class:`Target`: a path that holds one point). The loop
never waits on the page:

* page → loop: the page queues commands (η, K, the orientation gain, a locked leg, a reset,
  a new target) on a ``collections.deque``; the loop applies them between two ticks
  (``deque.append`` / ``popleft`` are atomic: no lock);
* loop → page: every few ticks (:data:`PUBLISH_HZ`) the loop replaces one reference,
  :attr:`LiveLoop.latest`, by a new :class:`Snapshot` (a reference swap is atomic); the
  page reads whichever is latest when it draws (at :data:`PAGE_HZ`) and never blocks the
  loop, however slow it or its browser is.

A scenario with a task stack (``[[tasks]]``: ``motion_seat``'s pose task, ``pointing``'s
pointing task) is steered the same way: :func:`live_stack` replaces each task's path by a
fixed point and a fixed rotation at the initial pose, and a moved target rewrites them in
the compiled task program between two ticks (:meth:`Controller.hold_reference`): the
gizmo's position is the tool point's ``p_d``, its rotation the pose task's ``R_d`` (a
pointing task's axis direction ``u_d = R_d a'``).

:class:`LivePage` is the page: the platform (:mod:`.scene`), a transform gizmo for the
target (position; its rotation is the task's rotation reference where the task has one,
and always the reference the orientation gain holds), sliders for η, K and the orientation
gain, buttons to lock a leg and to reset, and the status of the latest tick.
"""

from __future__ import annotations

import collections
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import StewartDnnError
from ..geometry import Geometry
from ..pose import Pose
from ..tasks import Task
from ..trajectories import Trajectory
from .scene import SCALE_NOTE, PlatformScene, quaternion_wxyz

__all__ = ["Target", "Snapshot", "LiveSetup", "LiveCommands", "LiveLoop", "LivePage",
           "period_stats", "periods_since", "live_stack", "PAGE_HZ", "PUBLISH_HZ", "STATUSES",
           "PERIODS"]

PAGE_HZ = 30.0  # how often the page redraws
PUBLISH_HZ = 60.0  # how often the loop hands its state over
TRAIL_EVERY = 6  # redraws per redraw of the trail (the biggest message: 5 Hz)
SWITCH_INTERVAL = 2e-4  # s, the interpreter's thread switch interval while the loop runs
STATUSES = ("optimal", "relaxed", "max_iter", "invalid_input", "failed")
PERIODS = 1 << 16  # tick periods kept for the jitter statistics (a ring)
_TRAIL = 600  # redraws kept for the trail and the plots (20 s at PAGE_HZ)


class Target(Trajectory):
    """A path that holds one point, ``p_d(t) = target``, ``ṗ_d = 0``, until :meth:`move`
    (called by the loop, between ticks) puts it elsewhere."""

    def __init__(self, position: np.ndarray) -> None:
        self._p = np.array(position, dtype=np.float64)

    @property
    def position_now(self) -> np.ndarray:
        return self._p.copy()

    def move(self, position: np.ndarray) -> None:
        p = np.array(position, dtype=np.float64)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"target: expected a finite 3-vector, got {position!r}")
        self._p = p

    def _eval(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.broadcast_to(self._p, (len(t), 3)).copy(), np.zeros((len(t), 3))

    def at_into(self, t: float, p: np.ndarray, v: np.ndarray) -> None:
        p[:] = self._p
        v[:] = 0.0


def live_stack(tasks: Sequence[Task], pose: Pose) -> tuple[list[Task], list[int]]:
    """``tasks`` with every position, pose, orientation and pointing task on a path put on a
    fixed point and a fixed rotation, those it has at ``pose`` (a point task's point
    ``p + R e'``, the rotation ``R``; a pointing task's direction ``u_d = R a'``), gains and
    offsets kept; and the indices of those tasks (what the live target steers, with
    :meth:`Controller.hold_reference`). Other tasks are kept as they are."""
    out: list[Task] = []
    steered: list[int] = []
    for i, task in enumerate(tasks):
        new = task.held_at(pose)
        if new is not None:
            steered.append(i)
        out.append(task if new is None else new)
    return out, steered


@dataclass(frozen=True)
class Snapshot:
    """The loop's state after one tick, as handed to the page."""

    tick: int
    t: float
    position: np.ndarray
    rotation: np.ndarray
    tau: np.ndarray
    target: np.ndarray
    status: str
    worst: str  # the worst status since the previous snapshot
    eta: float
    gain: float
    orientation_gain: float
    locked: tuple[int, ...]
    lag_s: float = 0.0  # how far the loop is behind its schedule (s; 0 when on time)
    #: the controller's speed bound of each actuator in force (``Controller.box``; ∞: none)
    box: np.ndarray = field(default_factory=lambda: np.full(6, np.inf))


@dataclass(frozen=True)
class LiveSetup:
    """What ``live`` runs, worked out from the scenario before anything runs: the scenario
    made sampled on the network with its task stack's references held (:func:`live_stack`),
    the initial pose, the steered tasks, the point the target is for (in the platform frame)
    and the target's initial position. The loop and the page both start from it."""

    scenario: Any  # stewart_dnn.scenario.Scenario
    pose0: Pose
    steered: tuple[int, ...]
    offset: np.ndarray
    target0: np.ndarray

    @classmethod
    def of(cls, scenario: str | Path, plant: str = "kinematic") -> LiveSetup:
        from ..scenario import Scenario

        sc = Scenario.load(scenario)
        sc = sc.with_overrides(mode="sampled", gain=sc.sampled_gain, solver="dnn", plant=plant)
        assert sc.initial_pose is not None  # a scenario sets it when it is built
        pose0: Pose = sc.initial_pose
        steered: list[int] = []
        offset = np.zeros(3)
        if sc.tasks:
            from .scene import tool_of

            stack, steered = live_stack(sc.tasks, pose0)
            tool = tool_of(stack)
            offset = tool[0] if tool is not None else np.zeros(3)
            sc = sc.with_overrides(tasks=tuple(stack))
        target0 = pose0.position + pose0.rotation @ offset
        return cls(sc, pose0, tuple(steered), offset, target0)


class LiveCommands:
    """The page's side of a live loop: each setting checked here, where the page calls it
    (a bad value is a ``ValueError`` to the caller, never a fault of the running loop), then
    handed to the loop as a command ``(name, *args)`` that it applies between two ticks
    (:meth:`LiveLoop.apply`). :class:`LiveLoop` queues them in its process,
    :class:`~stewart_dnn.view.process.LiveProcess` sends them to the loop's process."""

    def _command(self, *command: Any) -> None:
        raise NotImplementedError

    def set_eta(self, eta: float) -> None:
        """Every unlocked actuator's speed bound η (m/s or rad/s), from the next tick on."""
        self._command("eta", _non_negative("eta", eta))

    def set_gain(self, gain: float) -> None:
        """The task feedback gain K (1/s)."""
        self._command("gain", _non_negative("gain", gain))

    def set_orientation_gain(self, gain: float) -> None:
        """The orientation feedback gain (1/s)."""
        self._command("orientation_gain", _non_negative("orientation_gain", gain))

    def move_target(self, position: np.ndarray, rotation: np.ndarray | None = None) -> None:
        """Put the target at ``position`` (and the rotation references at ``rotation``)."""
        p = np.array(position, dtype=np.float64)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"target: expected a finite 3-vector, got {position!r}")
        R = None
        if rotation is not None:
            R = np.array(rotation, dtype=np.float64)
            if (R.shape != (3, 3) or not np.all(np.isfinite(R))
                    or not np.allclose(R @ R.T, np.eye(3), atol=1e-9)
                    or np.linalg.det(R) <= 0.0):
                raise ValueError(f"target rotation: expected a rotation matrix, got {rotation!r}")
        self._command("move", p, R)

    def lock_leg(self, leg: int, locked: bool = True) -> None:
        """Lock actuator ``leg`` (0..5; its speed bound 0) or, with ``locked=False``, free it."""
        if isinstance(leg, bool) or not isinstance(leg, (int, np.integer)) or not 0 <= leg <= 5:
            raise ValueError(f"leg: expected an actuator index 0..5, got {leg!r}")
        self._command("lock", int(leg), bool(locked))

    def reset(self) -> None:
        """The controller, the plant, the target and the locks as they were at the start."""
        self._command("reset")


def _non_negative(name: str, value: float) -> float:
    x = float(value)
    if not (np.isfinite(x) and x >= 0.0):
        raise ValueError(f"{name}: expected a non-negative number, got {value!r}")
    return x


def periods_since(ring: np.ndarray, ticks: int, since: int = 0) -> np.ndarray:
    """The tick periods (s) from tick ``since`` on, at most the last ``len(ring)``, of a
    loop that has run ``ticks`` ticks writing the period before tick ``k`` at
    ``ring[k % len(ring)]``."""
    n = len(ring)
    lo = max(since + 1, ticks - n + 1, 1)
    return ring[np.arange(lo, ticks) % n].copy() if ticks > lo else np.zeros(0)


class LiveLoop(LiveCommands):
    """The control loop of ``live``: ``scenario`` (a name or a file) run sampled on its
    plant at its rate until :meth:`stop`: in a thread of this process (:meth:`start`), or
    in the caller's thread (:meth:`run`, what the loop's own process does,
    :mod:`stewart_dnn.view.process`)."""

    def __init__(self, scenario: str | Path | LiveSetup, plant: str = "kinematic") -> None:
        setup = scenario if isinstance(scenario, LiveSetup) else LiveSetup.of(scenario, plant)
        sc = setup.scenario
        self.setup = setup
        self.scenario = sc
        self.geometry: Geometry = sc.geometry
        self.dt = 1.0 / float(sc.rate)
        self.pose0: Pose = setup.pose0
        #: the task stack's steered tasks (:func:`live_stack`; empty: the shorthand's path)
        self.steered: list[int] = list(setup.steered)
        #: the point the target is for, in the platform frame (a task stack's tool point)
        self.offset = setup.offset
        self.target = Target(setup.target0)
        self.target0 = self.target.position_now
        self.controller = sc.with_overrides(trajectory=self.target).controller()
        self.eta = float(sc.eta)
        self.locked: set[int] = set()
        self.plant = self._new_plant()
        self.commands: collections.deque[tuple[Any, ...]] = collections.deque()
        self.periods_ring = np.zeros(PERIODS)  # seconds between tick starts
        self.ticks = 0
        self._publish_every = max(1, int(round(sc.rate / PUBLISH_HZ)))
        self._worst = 0
        self._stop = threading.Event()
        self.latest: Snapshot = self._snapshot(0, 0.0, np.zeros(6), "optimal")
        self._thread = threading.Thread(target=self._run, name="live-control", daemon=True)
        self.error: BaseException | None = None  # what stopped the loop, if anything
        self.fault: str | None = None  # what the plant or a command refused last (until a reset)
        #: the scheduling priority the loop got (a thread: its process's; None, not raised)
        self.priority: str | None = None

    def _new_plant(self) -> Any:
        if self.scenario.plant == "mujoco":
            from ..plants.mujoco import MujocoPlant

            return MujocoPlant(self.geometry, self.pose0, **dict(self.scenario.plant_options))
        from ..plants.kinematic import KinematicPlant

        return KinematicPlant(self.geometry, self.pose0)

    # ------------------------------------------------------------------ the page's side
    def _command(self, *command: Any) -> None:
        self.commands.append(command)  # deque.append is atomic: no lock

    # ------------------------------------------------------------------ the loop's side
    def apply(self, command: tuple[Any, ...]) -> None:
        """Apply one command of :class:`LiveCommands` (between two ticks). One the
        controller refuses leaves it as it was and says so in :attr:`fault`."""
        name, *args = command
        try:
            if name == "eta":
                self._set_eta(*args)
            elif name == "gain":
                self.controller.set_gain(*args)
            elif name == "orientation_gain":
                self.controller.set_orientation_gain(*args)
            elif name == "move":
                self._move(*args)
            elif name == "lock":
                self._lock(*args)
            elif name == "reset":
                self._reset()
            else:
                raise ValueError(f"unknown command {name!r}")
        except (ValueError, StewartDnnError) as exc:
            self.fault = f"refused {name}: {exc}"

    def _move(self, p: np.ndarray, R: np.ndarray | None) -> None:
        self.target.move(p)
        for i in self.steered:  # a task stack's references (docs/view.md)
            self._hold(i, p, R)
        if R is not None:
            self.controller.set_orientation_gain(self.controller.orientation_gain, R)

    def _set_eta(self, eta: float) -> None:
        self.eta = eta
        for leg in range(6):
            if leg not in self.locked:
                self.controller.set_leg_speed(leg, eta)

    def _lock(self, leg: int, locked: bool) -> None:
        (self.locked.add if locked else self.locked.discard)(leg)
        eta = 0.0 if locked else self.eta
        self.controller.set_leg_speed(leg, eta)
        if hasattr(self.plant, "set_leg_cap"):
            self.plant.set_leg_cap(leg, eta if locked else np.inf)

    def _reset(self) -> None:
        self.controller.reset()
        self.target.move(self.target0)
        for i in self.steered:
            self._hold(i, self.target0, self.pose0.rotation)
        self.controller.set_orientation_gain(self.controller.orientation_gain,
                                             self.pose0.rotation)
        self.plant = self._new_plant()
        self.fault = None
        for leg in list(self.locked):
            self._lock(leg, False)

    def _hold(self, i: int, p: np.ndarray, R: np.ndarray | None) -> None:
        task = self.scenario.tasks[i]
        self.controller.hold_reference(i, None if task.tool_point is None else p,
                                       None if task.tool_axes is None else R)

    def _snapshot(self, tick: int, t: float, tau: np.ndarray, status: str,
                  lag: float = 0.0) -> Snapshot:
        pose = self.plant.pose
        box = self.controller.box
        return Snapshot(tick, t, pose.position.copy(), pose.rotation.copy(), tau.copy(),
                        self.target.position_now, status, STATUSES[self._worst], self.eta,
                        self.controller.gain, self.controller.orientation_gain,
                        tuple(sorted(self.locked)), max(0.0, lag),
                        np.full(6, np.inf) if box is None else np.array(box, dtype=float))

    def publish(self, snapshot: Snapshot) -> None:
        """Hand ``snapshot`` to the page: here, one reference swapped (atomic); the loop's
        own process writes it to memory shared with the page's."""
        self.latest = snapshot

    def _run(self) -> None:
        try:
            self._loop()
        except BaseException as exc:  # shown on the page and raised by stop()
            self.error = exc

    def run(self) -> None:
        """The loop in the caller's thread, until :meth:`stop` (from another thread) or an
        error (then in :attr:`error`)."""
        self._run()

    def _loop(self) -> None:
        dt = self.dt
        periods, n_ring = self.periods_ring, len(self.periods_ring)
        start = time.perf_counter()
        last = start
        k = 0
        while not self._stop.is_set():
            deadline = start + k * dt
            now = time.perf_counter()
            if deadline > now:
                time.sleep(deadline - now)
                now = time.perf_counter()
            if k:
                periods[k % n_ring] = now - last
            last = now
            self._tick(k, now - deadline)
            k += 1

    def _tick(self, k: int, lag: float) -> None:
        """Tick ``k``: the queued commands, then one control step on the plant."""
        commands, ctrl, dt = self.commands, self.controller, self.dt
        while commands:
            self.apply(commands.popleft())
        plant = self.plant
        pose = plant.pose
        t = k * dt
        tau = ctrl.step_arrays(t, pose.position, pose.rotation)
        try:
            plant.apply(tau, dt)
        except StewartDnnError as exc:  # e.g. no pose for those lengths: hold, say so
            self.fault = f"the plant refused the command ({exc}); press reset"
        status = ctrl.last_status or "optimal"
        code = STATUSES.index(status)
        if code > self._worst:
            self._worst = code
        self.ticks = k + 1
        if self.ticks % self._publish_every == 0:
            self.publish(self._snapshot(self.ticks, t, tau, status, lag))
            self._worst = 0

    def advance(self, ticks: int) -> None:
        """Run ``ticks`` ticks now, in the caller's thread and off the real-time schedule
        (the loop not started): what the thread does, tick by tick, for tests and scripts."""
        if self._thread.is_alive():
            raise StewartDnnError("advance: the loop's thread is running (stop it first)")
        for _ in range(int(ticks)):
            self._tick(self.ticks, 0.0)

    def start(self) -> LiveLoop:
        """Run the loop in a thread of this process (the page's threads then share the
        interpreter with it: :mod:`stewart_dnn.view.process` runs it in its own)."""
        # The page's thread and the server's share the interpreter with the loop: a thread
        # that wants the GIL waits up to the switch interval (5 ms by default) for another
        # to let go of it, which would be the loop's jitter; at SWITCH_INTERVAL it is less
        # than a tick's sleep.
        self._interval = sys.getswitchinterval()
        sys.setswitchinterval(min(self._interval, SWITCH_INTERVAL))
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
            sys.setswitchinterval(self._interval)

    def periods(self, since: int = 0) -> np.ndarray:
        """The tick periods (s) from tick ``since`` on, at most the last ``PERIODS``."""
        return periods_since(self.periods_ring, self.ticks, since)

    def period_stats(self, since: int = 0) -> dict[str, float]:
        """Median, p99 and max (s) of :meth:`periods` ``(since)``."""
        return period_stats(self.periods(since))


def period_stats(p: np.ndarray) -> dict[str, float]:
    """``ticks``, ``median_s``, ``p99_s``, ``max_s`` of tick periods ``p`` (s)."""
    if len(p) < 2:
        return {"ticks": 0, "median_s": float("nan"), "p99_s": float("nan"),
                "max_s": float("nan")}
    return {"ticks": int(len(p)), "median_s": float(np.median(p)),
            "p99_s": float(np.percentile(p, 99)), "max_s": float(np.max(p))}


class LivePage:
    """The page of a :class:`LiveLoop`, redrawn at :data:`PAGE_HZ` from its latest
    snapshot."""

    def __init__(self, server: Any, loop: LiveLoop | Any) -> None:
        # ``loop``: a LiveLoop (its thread in this process) or a process.LiveProcess
        self.server, self.loop = server, loop
        first = loop.latest
        sc, g = loop.scenario, loop.geometry
        server.gui.configure_theme(control_width="large", dark_mode=False)
        from .scene import tool_of

        tool = tool_of(list(sc.tasks))
        offset, axis = tool if tool is not None else (None, None)
        self.scene = PlatformScene(server, g, first.eta, offset=offset, axis=axis)
        size = float(g.size)
        p0 = loop.target0  # the tool point where a task stack has one
        self.gizmo = server.scene.add_transform_controls(
            "/target", scale=0.3 * size, position=tuple(p0),
            wxyz=tuple(quaternion_wxyz(loop.pose0.rotation)))
        server.scene.add_icosphere("/target/point", radius=0.02 * size, color=(220, 40, 40))
        gui = server.gui
        where = (f"its own process, priority {loop.priority}"
                 if loop.priority is not None else "a thread of the page's process")
        gui.add_markdown(f"**live: {sc.name}** · {sc.rate:g} Hz, {sc.plant} plant, the loop "
                         f"in {where} · drag the gizmo to move the target · {SCALE_NOTE}")
        self.status = gui.add_markdown("")
        unit = "rad/s" if g.is_rotary else "m/s"  # a servo's rate bound ω_max
        self.eta = gui.add_slider(f"η ({unit})", min=0.01, max=max(1.0, 2.0 * first.eta),
                                  step=0.01, initial_value=round(first.eta, 2))
        self.gain = gui.add_slider("K (1/s)", min=0.0, max=200.0, step=1.0,
                                   initial_value=float(first.gain))
        self.orient = gui.add_slider("orientation gain (1/s)", min=0.0, max=50.0, step=0.5,
                                     initial_value=float(first.orientation_gain))
        self.target_input = gui.add_vector3("target (m)", initial_value=tuple(p0), step=0.001)
        self.leg = gui.add_dropdown("leg", tuple(str(i + 1) for i in range(6)),
                                    initial_value="1")
        self.lock = gui.add_button("lock / unlock the leg")
        self.reset = gui.add_button("reset")
        self.eta.on_update(lambda _: loop.set_eta(float(self.eta.value)))
        self.gain.on_update(lambda _: loop.set_gain(float(self.gain.value)))
        self.orient.on_update(lambda _: loop.set_orientation_gain(float(self.orient.value)))
        self.gizmo.on_update(lambda _: self._moved(self.gizmo.position, self.gizmo.wxyz))
        self.target_input.on_update(lambda _: self._typed(self.target_input.value))
        self.lock.on_click(lambda _: self._toggle_lock())
        self.reset.on_click(lambda _: self._reset())
        self.frames = 0  # redraws so far (the page update rate)
        self._trail: collections.deque[np.ndarray] = collections.deque(maxlen=_TRAIL)
        # the last _TRAIL redraws: t, |p_d − p| (mm), max |τ|/η, worst status code
        self._history: collections.deque[tuple[float, float, float, float]] = \
            collections.deque(maxlen=_TRAIL)
        self.plots = [self._plot("|p_d − p| (mm), the last 20 s", "#2a6fdb", None),
                      self._plot("max |τ_i| / η", "#e07b00", (0.0, 1.05)),
                      self._plot("worst status (0 optimal, 1 relaxed, 2 max_iter)", "#d62728",
                                 (0.0, 2.2))]
        self._shown = -1
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._draw_loop, name="live-page", daemon=True)

    def _plot(self, title: str, colour: str, y_range: tuple[float, float] | None) -> Any:
        y = {"range": list(y_range)} if y_range is not None else {"auto": True}
        return self.server.gui.add_uplot(
            (np.zeros(2), np.zeros(2)),
            ({"label": "t (s)"}, {"label": title, "stroke": colour, "width": 1.5}),
            title=title, aspect=2.6, legend={"show": False},
            scales={"x": {"time": False}, "y": y})

    def _moved(self, position: Any, wxyz: Any) -> None:
        from scipy.spatial.transform import Rotation

        w, x, y, z = (float(c) for c in wxyz)
        R = Rotation.from_quat([x, y, z, w]).as_matrix()
        self.loop.move_target(np.asarray(position, dtype=np.float64), R)
        self.target_input.value = tuple(float(c) for c in position)

    def _typed(self, position: Any) -> None:
        p = np.asarray(position, dtype=np.float64)
        if np.allclose(p, self.gizmo.position):
            return  # the echo of a drag
        self.gizmo.position = tuple(p)
        self.loop.move_target(p)

    def _toggle_lock(self) -> None:
        leg = int(self.leg.value) - 1
        self.loop.lock_leg(leg, leg not in self.loop.latest.locked)

    def _reset(self) -> None:
        self.loop.reset()
        p0 = self.loop.pose0
        self.gizmo.position = tuple(self.loop.target0)
        self.gizmo.wxyz = tuple(quaternion_wxyz(p0.rotation))
        self._trail.clear()

    def draw(self) -> None:
        """Draw the loop's latest snapshot (if it is new)."""
        snap = self.loop.latest
        if snap.tick == self._shown:
            return
        self._shown = snap.tick
        point = snap.position + snap.rotation @ self.loop.offset  # the tool point
        self._trail.append(point)
        self.scene.eta = snap.eta
        err = float(np.linalg.norm(snap.target - point))
        speed = float(np.max(np.abs(snap.tau))) / snap.eta if snap.eta > 0 else 0.0
        self._history.append((snap.t, err * 1e3, speed, float(STATUSES.index(snap.worst))))
        slow = self.frames % TRAIL_EVERY == 0  # the big messages, at PAGE_HZ / TRAIL_EVERY
        self.scene.show(snap.position, snap.rotation, snap.tau,
                        trail=np.array(self._trail) if slow else None)
        if slow and len(self._history) > 1:
            h = np.array(self._history).T
            for plot, y in zip(self.plots, h[1:], strict=True):
                plot.data = (h[0].copy(), y.copy())
        stats = self.loop.period_stats(max(0, snap.tick - int(self.loop.scenario.rate)))
        locked = ", ".join(str(i + 1) for i in snap.locked) or "none"
        error = f" · **stopped: {self.loop.error}**" if self.loop.error is not None else ""
        if self.loop.fault is not None:
            error += f" · **{self.loop.fault}**"
        if snap.lag_s > 0.05:  # the loop cannot keep its rate (a slow plant, a busy CPU)
            error += f" · **{snap.lag_s:.2f} s behind real time**"
        self.status.content = (
            f"t = {snap.t:8.3f} s · status **{snap.worst}** · |p_d − p| = {err * 1e3:.2f} mm · "
            f"max|τ|/η = {speed:.2f} · locked: {locked} · "
            f"tick period p99 {stats['p99_s'] * 1e3:.2f} ms{error}")
        self.frames += 1

    def _draw_loop(self) -> None:
        period = 1.0 / PAGE_HZ
        due = time.monotonic()
        while True:
            due += period
            if self._stop.wait(max(0.0, due - time.monotonic())):
                return
            self.draw()
            due = max(due, time.monotonic() - period)  # late: skip, do not catch up

    def start(self) -> LivePage:
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.loop.stop()
