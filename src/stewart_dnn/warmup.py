"""Compile the numba kernels into numba's on-disk cache once per machine, and tell when it is cold.

Every kernel is compiled with ``cache=True``: the first process on a machine compiles it
(tens of seconds for the controller tick and the loops), every later one loads it
(milliseconds). :func:`warm` compiles the kernels each command takes by running each entry
point once on a tiny problem through the public API, so what it caches is exactly what a
real run needs (numba compiles per argument type, not per size). :func:`cold_stages` says,
without compiling anything, which stages would compile now: the CLI uses it to say so on
stderr instead of going silent. ``stewart-dnn compile`` is :func:`warm` with progress.
"""

from __future__ import annotations

import re
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

__all__ = ["Stage", "STAGES", "cold_stages", "warm", "CompileProfile"]


@dataclass(frozen=True)
class Stage:
    """One group of kernels: a name, the kernel names (``stewart_dnn._kernels``) whose cache
    entries tell whether it is warm, and a tiny run through the public API that compiles
    them."""

    name: str
    kernels: tuple[str, ...]
    run: Callable[[], object]
    #: a run loop (the tick chain inlined for a whole run): compiled at numba's full
    #: optimisation level even where :func:`warm` is given a lower one (``low_opt``)
    loop: bool = False

    @property
    def slug(self) -> str:
        """The name as a command line takes it, without spaces or quotes
        (``controller-tick-network``): ``compile --stage`` accepts either."""
        return re.sub(r"[^a-z0-9]+", "-", self.name.lower()).strip("-")

    def named(self, names: set[str]) -> bool:
        """Whether ``names`` holds this stage's name or its :attr:`slug`."""
        return self.name in names or self.slug in names


def _kinematics(forward: bool) -> Callable[[], None]:
    def run() -> None:
        from .geometry import Geometry
        from .kinematics import forward_kinematics, jacobian, leg_lengths
        from .pose import Pose

        g = Geometry.paper()
        pose = Pose.from_euler(np.array([1.0, -1.0, 2.0]),
                               position=np.array([0.01, 0.0, 1.05]), degrees=True)
        jacobian(g, pose)
        r = leg_lengths(g, pose)
        if forward:
            forward_kinematics(g, r)
    return run


def _controller(solver: str) -> Callable[[], None]:
    def run() -> None:
        from .controller import Controller
        from .geometry import Geometry
        from .limits import LegSpeedLimit
        from .pose import Pose
        from .trajectories import Circle

        c = Controller(Geometry.paper(), Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0),
                       [LegSpeedLimit(0.25)], solver=solver, gain=50.0)
        for t in (0.0, 0.001):
            c.step_arrays(t, np.array([0.04, 0.06, 1.05]), np.eye(3))
        # a Pose's arrays are read-only, another type to numba: the tick compiled for them
        # too (Controller.step, and step_arrays from a plant's pose)
        c.step(0.002, Pose(np.array([0.04, 0.06, 1.05]), np.eye(3)))
    return run


def _plant() -> None:
    from .geometry import Geometry
    from .plants import KinematicPlant
    from .pose import Pose

    plant = KinematicPlant(Geometry.paper(), Pose(np.array([0.0, 0.0, 1.05]), np.eye(3)))
    plant.apply(np.full(6, 0.01), 0.001)


def _simulate(mode: str) -> Callable[[], None]:
    def run() -> None:
        from .run import simulate

        simulate("circle", mode, duration=0.004, rate=1000.0)
    return run


def _batch() -> None:
    from .run import simulate_batch
    from .scenario import Scenario

    sc = Scenario.load("circle").with_overrides(duration=0.004, rate=1000.0)
    simulate_batch([sc, sc.with_overrides(eta=0.2)], record="metrics")


def _neural_runs() -> None:
    """The neural solvers' compiled loops (docs/neural-solvers.md): one run and a batch."""
    from .run import simulate, simulate_batch
    from .scenario import Scenario

    sc = Scenario.load("circle").with_overrides(duration=0.004, rate=1000.0, solver="lvi")
    simulate(sc, "sampled")
    simulate_batch([sc, sc.with_overrides(eta=0.2)], record="metrics")


def _solvers() -> None:
    """Every built-in solver of eq (23) as ``solve(qp, method)`` calls it (the library's
    entry and the controller's Python tick), on a feasible and an infeasible QP (the relaxed
    problem, note 8), and each neural solver's continuous run: their kernels called from
    Python, which the compiled ticks inline into themselves instead."""
    from .controller import Controller
    from .geometry import Geometry
    from .limits import LegSpeedLimit
    from .pose import Pose
    from .run import simulate
    from .scenario import Scenario
    from .solvers import NEURAL, solve
    from .trajectories import Circle

    pose = Pose(np.array([0.04, 0.06, 1.05]), np.eye(3))
    for eta in (0.25, 0.01):  # 0.01 m/s: the task asks more than the bound allows
        c = Controller(Geometry.paper(), Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0),
                       [LegSpeedLimit(eta)], gain=50.0)
        qp = c.build_qp(0.0, pose)
        for method in ("dnn", "exact", "pinv", *NEURAL):
            solve(qp, method)
    sc = Scenario.load("circle").with_overrides(duration=0.002, rate=1000.0)
    for method in NEURAL:
        simulate(sc.with_overrides(solver=method), "continuous")


def _scenarios(*names: str) -> Callable[[], None]:
    """A few ticks of each shipped scenario named, as ``stewart-dnn simulate`` runs them:
    what a task stack or a rotary rig calls beyond the tick and the loop (its paths and
    rows evaluated from Python at construction and for the metrics, the servo IK)."""
    def run() -> None:
        from .run import simulate

        for name in names:
            simulate(name, duration=0.004, rate=1000.0)
    return run


def _analysis() -> None:
    """What ``stewart-dnn analyze`` and ``workspace`` compute at their defaults, on a
    prismatic and a rotary rig (the batched kernels of :mod:`stewart_dnn.analysis`)."""
    from .analysis import default_box, indices, reachability, speed_capability, workspace_grid
    from .geometry import Geometry
    from .pose import Pose

    for g in (Geometry.paper(), Geometry.hobby()):
        pose = Pose.from_euler([0.0, 0.0, 0.0], position=g.home().position, degrees=True)
        P, R = pose.position[None], pose.rotation[None]
        indices(g, P, R, length=1.0)
        speed_capability(g, P, R, eta=g.default_speed)
        reachability(g, P, R)
        workspace_grid(g, default_box(g), 3, Pose.from_euler([0.0, 0.0, 0.0]).rotation,
                       index="condition", eta=g.default_speed, offset=None, length=1.0)


def _cueing() -> None:
    """A live stream's washout step (:class:`~stewart_dnn.cueing.CueTask`'s call) and the
    compiled loop over a log (``ClassicalWashout.steps``), on the paper rig's preset."""
    from .cueing import VehicleMotion, washout_for
    from .geometry import Geometry

    washout = washout_for(Geometry.paper())
    out = np.empty(8)
    washout.step_into(np.array([0.0, 0.0, 9.81]), np.zeros(3), out)
    rest = VehicleMotion.at_rest(0.03)
    washout.steps(rest.f, rest.omega)


STAGES: tuple[Stage, ...] = (
    Stage("inverse kinematics", ("jacobian_lengths", "leg_vectors"), _kinematics(False)),
    Stage("forward kinematics", ("forward_kinematics_into",), _kinematics(True)),
    Stage("controller tick (network)", ("controller_tick_packed",), _controller("dnn")),
    Stage("controller tick (exact, pinv)", ("prepare_packed", "pinv_into"), _controller("pinv")),
    Stage("kinematic plant", ("plant_step_packed",), _plant),
    Stage("sampled run", ("sampled_loop",), _simulate("sampled"), loop=True),
    Stage("continuous run", ("network_derivative_into",), _simulate("continuous")),
    Stage("batch of runs", ("batch_loop",), _batch, loop=True),
    # compiled apart from the network's tick and loops: a dnn run never compiles them
    Stage("controller tick (neural solvers)", ("neural_tick_packed",), _controller("lvi")),
    Stage("neural solvers' runs", ("neural_sampled_loop", "neural_batch_loop"), _neural_runs,
          loop=True),
    Stage("solvers from Python", ("penalty_derivative_into",), _solvers),
    Stage("task stacks", ("task_rows_into", "rotation_path_at_into", "position_path_at_into"),
          _scenarios("motion_seat", "pointing")),
    Stage("rotary rigs", ("rotary_angles_into", "rotary_jacobian_into"),
          _scenarios("rotary", "rotary_seat")),
    Stage("analysis", ("speed_capability_batch", "workspace_batch"), _analysis),
    Stage("motion cueing", ("washout_step_into", "washout_steps_into"), _cueing),
)


def _is_cached(name: str) -> bool:
    """Whether kernel ``name`` has a fresh cache entry compiled for this machine's CPU.

    Reads numba's cache index (an internal of numba's): on any surprise it answers True,
    so that the worst case is a missing notice, never a wrong one."""
    import importlib
    import pkgutil

    from . import _kernels as K

    disp = getattr(K, name, None)
    for mod in pkgutil.iter_modules(K.__path__):
        if disp is None:
            disp = getattr(importlib.import_module(f"{K.__name__}.{mod.name}"), name, None)
    if disp is None:
        return True
    try:
        index = disp._cache._cache_file._load_index()
        magic = disp.targetctx.codegen().magic_tuple()
        return any(key[1] == magic for key in index)
    except Exception:  # noqa: BLE001 - numba internals changed: say nothing rather than wrong
        return True


def cold_stages(names: Iterable[str] | None = None) -> list[Stage]:
    """The stages (all, or those named: names or slugs) whose kernels are not in the cache
    for this machine."""
    wanted = None if names is None else set(names)
    return [s for s in STAGES if (wanted is None or s.named(wanted))
            and not all(_is_cached(k) for k in s.kernels)]


def warm(names: Iterable[str] | None = None,
         report: Callable[[int, int, str, float, bool], None] | None = None,
         low_opt: int | None = None) -> list[tuple[str, float, bool]]:
    """Compile (or load) the kernels of every stage (or of those named: names or slugs), in
    order.

    ``report(i, n, name, seconds, was_cold)`` is called after each stage. ``low_opt``: the
    stages other than the run loops (:attr:`Stage.loop`) compiled at that numba
    optimisation level instead of the process's own (numba's level is process-wide: only
    a process of its own, ``stewart-dnn compile``, passes it). Returns
    ``[(name, seconds, was_cold), ...]``."""
    from numba.core import config  # its NUMBA_* settings, set at import (unseen by mypy)

    stages = STAGES if names is None else [s for s in STAGES if s.named(set(names))]
    own = config.OPT  # type: ignore[attr-defined]
    done = []
    for i, stage in enumerate(stages):
        cold = not all(_is_cached(k) for k in stage.kernels)
        t0 = time.perf_counter()
        if low_opt is not None:  # read by numba at each compile's pass builders
            config.OPT = own if stage.loop else type(own)(low_opt)  # type: ignore[attr-defined]
        try:
            stage.run()
        finally:
            config.OPT = own  # type: ignore[attr-defined]
        dt = time.perf_counter() - t0
        done.append((stage.name, dt, cold))
        if report is not None:
            report(i + 1, len(stages), stage.name, dt, cold)
    return done


class CompileProfile:
    """Per-kernel compile time while active (``with CompileProfile() as prof: ...``), from
    numba's ``numba:compile`` events: ``prof.rows()`` gives ``(name, exclusive_s, inclusive_s,
    count)``, slowest first. Exclusive time is a kernel's own compile, which includes
    re-optimising the callees numba links into it; inclusive adds its callees' compiles.
    Process CPU time, so a busy machine inflates it less than wall time."""

    def __init__(self) -> None:
        self._stack: list[list[float]] = []
        self.exclusive: dict[str, float] = {}
        self.inclusive: dict[str, float] = {}
        self.count: dict[str, int] = {}

    def on_start(self, ev) -> None:
        self._stack.append([time.process_time(), 0.0])

    def on_end(self, ev) -> None:
        t0, children = self._stack.pop()
        dt = time.process_time() - t0
        name = _kernel_name(ev)
        self.exclusive[name] = self.exclusive.get(name, 0.0) + dt - children
        self.inclusive[name] = self.inclusive.get(name, 0.0) + dt
        self.count[name] = self.count.get(name, 0) + 1
        if self._stack:
            self._stack[-1][1] += dt

    def __enter__(self) -> CompileProfile:
        from numba.core import event

        self._listener = _listener_for(self)
        event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc) -> None:
        from numba.core import event

        event.unregister("numba:compile", self._listener)

    def rows(self) -> list[tuple[str, float, float, int]]:
        return sorted(((k, self.exclusive[k], self.inclusive[k], self.count[k])
                       for k in self.exclusive), key=lambda r: -r[1])


def _listener_for(profile: CompileProfile | CompileLines):
    from numba.core import event

    class Listener(event.Listener):
        def on_start(self, ev) -> None:
            profile.on_start(ev)

        def on_end(self, ev) -> None:
            profile.on_end(ev)

    return Listener()


class CompileLines:
    """Progress while numba compiles (``with CompileLines(): ...``, or :meth:`start` for the
    rest of the process): a line on ``stream`` when a kernel's compile starts — at most one
    a second for the kernels it calls — and one when a kernel compiled from Python ends,
    with its seconds, so that a cold compile never sits silent for longer than its longest
    single kernel."""

    def __init__(self, stream=None, every_s: float = 1.0) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.every_s = every_s
        self.depth = 0
        self.lines = 0
        self._last = -np.inf
        self._t0: list[float] = []

    def on_start(self, ev) -> None:
        now = time.perf_counter()
        self._t0.append(now)
        self.depth += 1
        if self.depth == 1 or now - self._last >= self.every_s:
            self._say(f"  compiling {_kernel_name(ev)} ...", now)

    def on_end(self, ev) -> None:
        now = time.perf_counter()
        t0 = self._t0.pop()
        self.depth -= 1
        if self.depth == 0:
            self._say(f"  compiled {_kernel_name(ev)} in {now - t0:.1f} s", now)

    def _say(self, line: str, now: float) -> None:
        print(line, file=self.stream, flush=True)
        self._last = now
        self.lines += 1

    def start(self) -> CompileLines:
        from numba.core import event

        self._listener = _listener_for(self)
        event.register("numba:compile", self._listener)
        return self

    def stop(self) -> None:
        from numba.core import event

        event.unregister("numba:compile", self._listener)

    def __enter__(self) -> CompileLines:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def _kernel_name(ev) -> str:
    fn = ev.data["dispatcher"].py_func
    return f"{fn.__module__.replace('stewart_dnn.', '')}.{fn.__qualname__}"
