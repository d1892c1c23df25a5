"""The :class:`Scenario`: everything one run needs, every field checked at construction
(whatever built it: a file, :meth:`Scenario.with_overrides`, the command line), and the
controller of its sampled run (:meth:`Scenario.controller`)."""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import read_text_file, toml_loads
from ..controller import Controller, ControllerOptions
from ..errors import KinematicsError, ScenarioError
from ..faults import Fault
from ..geometry import SINGULAR_COND, Geometry
from ..kinematics import actuator_coordinates, forward_kinematics, jacobian
from ..limits import LegSpeedLimit, Limit, StrokeLimit
from ..paths import PoseSamples
from ..plants import PLANTS
from ..plants.mujoco import mujoco_options
from ..pose import Pose
from ..qp import COND_THRESHOLD as DEFAULT_COND_THRESHOLD
from ..qp import RHO, warn_if_unit_dependent
from ..solvers import METHODS, solver_entry
from ..tasks import PositionTask, Task, check_stack, reference_pose
from ..trajectories import Circle, Infinity, Square, Trajectory
from .budgets import (
    MAX_PATH_REACH,
    MAX_PHYSICS_STEPS,
    MAX_TICKS,
    MAX_TIME_CONSTANTS,
    MIN_LENGTH_SCALE,
    MODES,
    PHYSICS_STEP_COST_S,
    SHIPPED_SCENARIOS,
    TIME_BUDGET_S,
)
from .tables import SOLVER_OPTION_KINDS, scenario_kwargs
from .values import fault_tuple, scenario_value, weight_matrix

__all__ = ["Scenario", "DEFAULT_COND_THRESHOLD"]

# DEFAULT_COND_THRESHOLD (the controller's COND_THRESHOLD): the Jacobian condition number
# above which a tick is marked near-singular (``cond_threshold``), 1e6.

# Scenario field -> the key a user writes (files and messages).
_FIELD_KEYS = {
    "eta": "controller.eta", "eps": "controller.eps", "gain": "gain",
    "stroke_margin": "controller.stroke_margin", "cond_threshold": "controller.cond_threshold",
    "orientation_gain": "controller.orientation_gain", "length_scale": "controller.length_scale",
    "duration": "run.duration", "rate": "run.rate", "sampled_gain": "sampled.gain",
    "tol": "sampled.tol", "max_iter": "sampled.max_iter", "polish": "sampled.polish",
    "stroke": "controller.stroke", "paper_max_error_m": "paper.max_error_m",
}


def _solver_schema(method: str) -> dict:
    """The fixed option schema of a registered solver ({} when it has a function of its
    options, as "exact" does: none of the [solver] table's keys is one of those)."""
    schema = solver_entry(method).options
    return dict(schema) if not callable(schema) else {}


# Geometry and pose pairs already checked (both are immutable, so a pair passes or fails
# the same way every time): ``with_overrides`` on a batch of scenarios then pays the check
# once. Entries hold the objects, so their ids stay theirs.
_CHECKED_POSES: dict[tuple[int, int], tuple[Geometry, Pose, np.ndarray]] = {}
_CHECKED_POSES_MAX = 4096


def _check_pose(g: Geometry, pose: Pose) -> np.ndarray:
    """The initial pose's checks that depend on the geometry and pose alone; its leg
    lengths."""
    # The base plane: the highest base attachment point (z = 0 for the paper's).
    z_base = float(np.max(g.base_points[:, 2]))
    if not pose.position[2] > z_base:
        raise ScenarioError(
            f"initial.position: z = {pose.position[2]:.6g} m is at or below the base "
            f"(z = {z_base:g} m); the platform must start above it (the default "
            "initial position is the trajectory's first point)")
    pts = pose.position + g.platform_points @ pose.rotation.T
    i = int(np.argmin(pts[:, 2]))
    if not pts[i, 2] > z_base:
        raise ScenarioError(
            f"initial: platform point {i} is at z = {pts[i, 2]:.6g} m, at or below the "
            f"base (z = {z_base:g} m); the platform must start above it")
    try:
        r0 = actuator_coordinates(g, pose)  # leg lengths, or a rotary rig's servo angles
        J = jacobian(g, pose)
    except KinematicsError as exc:
        raise ScenarioError(f"initial: {exc}") from None
    if not g.within_stroke(r0):
        raise ScenarioError(
            f"initial: the initial pose puts leg lengths {np.round(r0, 4).tolist()} "
            f"outside the stroke {g.stroke}")
    cond = g.condition(J)
    if not (math.isfinite(cond) and cond <= SINGULAR_COND):
        raise ScenarioError(f"initial: the pose is singular (Jacobian condition "
                            f"{cond:.3g} > {SINGULAR_COND:g})")
    try:
        back = forward_kinematics(g, r0, guess=pose)
    except KinematicsError as exc:
        raise ScenarioError(f"initial: the plant cannot resolve the initial pose ({exc})"
                            ) from None
    if np.max(np.abs(back.position - pose.position)) > 1e-6 * g.length_unit:
        raise ScenarioError("initial: forward kinematics of the initial leg lengths does "
                            "not return the initial pose")
    return r0


@dataclass(frozen=True, eq=False)
class Scenario:
    """One run's full description. Build with :meth:`load` or directly; see the package doc
    (:mod:`stewart_dnn.scenario`).

    Every field is checked here, whatever built the scenario (a file, :meth:`with_overrides`,
    the command line), before any computation; a wrong value is a :class:`ScenarioError`
    naming its key. ``mode`` defaults to ``"sampled"`` (the controller a rig runs, at
    ``rate`` Hz with the gain ``sampled_gain``); the paper's ``"continuous"`` mode only
    when asked (``[run] mode``). Fields beyond the paper's:

    ``stroke``, ``stroke_margin``
        Keep the legs inside the geometry's stroke at velocity level, ``stroke_margin`` (m)
        from either end (``[controller] stroke = true``; needs a geometry with a stroke).
    ``cond_threshold``
        Jacobian condition number above which a tick is marked near-singular.
    ``orientation_gain``
        ``k`` (1/s) of the preferred rotation rate ``ω_r = −k log(R R0ᵀ)`` back to the
        initial rotation ``R0`` (note 9 of ``docs/paper-notes.md``): spends the spare degrees
        of freedom on keeping the rotation from wandering; 0 (default) is the paper's eq (23a).
    ``length_scale``
        The characteristic length ``L`` (m, or the rig's unit) of the weights: the QP's Λ1
        is ``L1`` (default ``I``) with its rotational block times ``L²``
        (:func:`~stewart_dnn.controller.length_scaled_weight`), so that ``L1`` weighs
        ``(v, L ω)``; None (default) is the paper's ``Λ1 = I``.
    ``faults``
        Scheduled leg faults (:class:`~stewart_dnn.faults.Fault`), ``[[faults]]`` in a file.
    ``tasks``
        A task stack (:class:`~stewart_dnn.tasks.Task` objects, ``[[tasks]]`` in a file) in
        place of the position task on ``trajectory`` (then the path of its first point task),
        sampled runs only; the default initial pose is the stack's reference pose at t = 0
        (:func:`~stewart_dnn.tasks.reference_pose`).
    ``solver_options``
        Options of ``solver``'s network (``[solver]`` in a file): ``{"sigma": σ}``, the
        penalty gain of ``"penalty"`` and ``"kennedy_chua"`` (docs/neural-solvers.md),
        passed to the controller in sampled and continuous runs; ``{}`` (default) is the
        solver's default.
    """

    name: str
    geometry: Geometry
    trajectory: Trajectory
    eta: float
    eps: float = 0.01
    gain: float = 0.0
    # the sampled controller unless asked: the paper's continuous mode (the network ODE
    # with the legs) is a model of the paper, a rig runs sampled
    mode: str = "sampled"
    solver: str = "dnn"
    duration: float = 2.0
    rate: float = 1000.0
    sampled_gain: float = 50.0
    tol: float = 1e-9
    max_iter: int = 5000
    polish: bool = True
    # None at construction means the trajectory's first point with R = I (the paper's start,
    # erratum 6); the instance always holds a Pose (set in __post_init__)
    initial_pose: Pose = None  # type: ignore[assignment]
    L1: np.ndarray | None = None
    L2: np.ndarray | None = None
    description: str = ""
    paper_max_error_m: float | None = None
    paper_quote: str = ""
    source: str = ""
    plant: str = "kinematic"
    plant_options: dict = dataclasses.field(default_factory=dict)
    stroke: bool = False
    stroke_margin: float = 0.0
    cond_threshold: float = DEFAULT_COND_THRESHOLD
    orientation_gain: float = 0.0
    faults: tuple[Fault, ...] = ()
    length_scale: float | None = None
    tasks: tuple[Task, ...] = ()
    solver_options: dict = dataclasses.field(default_factory=dict)
    # the CPU seconds a sampled network run may take at worst (every tick out of steps)
    budget_s: float = TIME_BUDGET_S

    def __post_init__(self) -> None:
        self._check_types()
        self._check_solver_options()
        self._check_run_size()
        self._check_stroke_settings()
        self._check_initial_pose()
        self._check_plant()
        warn_if_unit_dependent(self.geometry, self.L1, self.length_scale)

    def _set(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)

    def _check_types(self) -> None:
        for name in ("name", "description", "paper_quote", "source"):
            scenario_value(getattr(self, name), "str", name)
        if not isinstance(self.geometry, Geometry):
            raise ScenarioError(
                f"geometry: expected a Geometry, got {type(self.geometry).__name__}")
        if not isinstance(self.trajectory, Trajectory):
            raise ScenarioError(
                f"trajectory: expected a Trajectory, got {type(self.trajectory).__name__}")
        if not isinstance(self.mode, str) or self.mode not in MODES:
            raise ScenarioError(f"run.mode: expected one of {', '.join(MODES)}, got {self.mode!r}")
        if not isinstance(self.solver, str) or self.solver not in METHODS:
            raise ScenarioError(
                f"run.solver: expected one of {', '.join(METHODS)}, got {self.solver!r}")
        for name, kind in (("eta", "pos"), ("eps", "pos"), ("gain", "nonneg"),
                           ("duration", "pos"), ("rate", "pos"), ("sampled_gain", "nonneg"),
                           ("tol", "pos"), ("max_iter", "count"), ("polish", "bool"),
                           ("stroke", "bool"), ("stroke_margin", "nonneg"),
                           ("cond_threshold", "pos"), ("orientation_gain", "nonneg")):
            self._set(name, scenario_value(getattr(self, name), kind, _FIELD_KEYS[name]))
        if self.paper_max_error_m is not None:
            self._set("paper_max_error_m", scenario_value(self.paper_max_error_m, "pos",
                                                        "paper.max_error_m"))
        if self.length_scale is not None:
            L = scenario_value(self.length_scale, "pos", "controller.length_scale")
            if L < MIN_LENGTH_SCALE:
                raise ScenarioError(f"controller.length_scale: {L:g} is below {MIN_LENGTH_SCALE:g} "
                                    "(MIN_LENGTH_SCALE)")
            self._set("length_scale", L)
        self._set("L1", weight_matrix(self.L1, "controller.L1"))
        self._set("L2", weight_matrix(self.L2, "controller.L2"))
        self._set("faults", fault_tuple(self.faults))
        if self.initial_pose is not None and not isinstance(self.initial_pose, Pose):
            raise ScenarioError(
                f"initial: expected a Pose, got {type(self.initial_pose).__name__}")
        tasks = tuple(self.tasks) if isinstance(self.tasks, (list, tuple)) else (self.tasks,)
        for i, task in enumerate(tasks):
            if not isinstance(task, Task):
                raise ScenarioError(f"tasks[{i}]: expected a Task, got {type(task).__name__}")
        self._set("tasks", tasks)
        if tasks and self.mode == "continuous":
            raise ScenarioError("tasks: a task stack runs in sampled mode only (run.mode = "
                                "\"sampled\")")

    def _check_solver_options(self) -> None:
        # the [solver] table: options of run.solver's network, passed to its controller
        opts = self.solver_options
        if not isinstance(opts, dict):
            raise ScenarioError(f"solver: expected a table of solver options, got "
                                f"{type(opts).__name__}")
        allowed = SOLVER_OPTION_KINDS
        checked = {}
        for key, value in opts.items():
            if key not in allowed:
                raise ScenarioError(f"solver.{key}: unknown key (allowed: "
                                    f"{', '.join(allowed)})")
            checked[key] = scenario_value(value, allowed[key], f"solver.{key}")
            takers = [m for m in METHODS if key in _solver_schema(m)]
            if self.solver not in takers:
                raise ScenarioError(f"solver.{key}: an option of run.solver = "
                                    f"{' | '.join(map(repr, takers))} only, not of "
                                    f"{self.solver!r}")
        try:
            solver_entry(self.solver).check(checked)
        except ValueError as exc:
            raise ScenarioError(f"solver.{exc}") from None
        self._set("solver_options", checked)

    def _check_run_size(self) -> None:
        b = self.budget_s
        if isinstance(b, bool) or not isinstance(b, (int, float)) or not (
                math.isfinite(b) and b > 0):
            raise ScenarioError(f"run.budget_s: expected a positive number of seconds, got "
                                f"{b!r}")
        ticks = self.duration * self.rate
        if ticks < 1:
            raise ScenarioError("run.duration × run.rate: fewer than one tick in the run")
        if ticks > MAX_TICKS:
            raise ScenarioError(
                f"run.duration × run.rate: {self.duration:g} s × {self.rate:g} Hz = "
                f"{ticks:.3g} ticks is above the maximum {MAX_TICKS:g} (MAX_TICKS)")
        if self.mode == "continuous" and self.duration / self.eps > MAX_TIME_CONSTANTS:
            raise ScenarioError(
                f"controller.eps: ε = {self.eps:g} s is too small for a {self.duration:g} s "
                f"continuous run: the ODE solver steps at most ε, so it would take "
                f"{self.duration / self.eps:.3g} steps (at most {MAX_TIME_CONSTANTS:g}, "
                f"MAX_TIME_CONSTANTS); use ε ≥ {self.duration / MAX_TIME_CONSTANTS:.3g} s, a "
                "shorter run, or --mode sampled (where ε does not change the discrete network)")
        if self.mode == "sampled" and self.gain >= 2 * self.rate:
            raise ScenarioError(
                f"gain: K = {self.gain:g} 1/s at {self.rate:g} Hz makes the sampled feedback "
                f"e ← (1 − K/rate) e diverge; need K < 2·rate = {2 * self.rate:g} 1/s")
        if self.mode == "sampled" and self.sampled_gain >= 2 * self.rate:
            raise ScenarioError(
                f"sampled.gain: K = {self.sampled_gain:g} 1/s at {self.rate:g} Hz makes the "
                f"sampled feedback e ← (1 − K/rate) e diverge; need K < 2·rate = "
                f"{2 * self.rate:g} 1/s")
        if self.mode == "sampled" and self.orientation_gain >= 2 * self.rate:
            raise ScenarioError(
                f"controller.orientation_gain: k = {self.orientation_gain:g} 1/s at "
                f"{self.rate:g} Hz would make the sampled rotation feedback diverge; need "
                f"k < 2·rate = {2 * self.rate:g} 1/s")
        for i, task in enumerate(self.tasks if self.mode == "sampled" else ()):
            for name, k in task.gains.items():
                if k >= 2 * self.rate:
                    raise ScenarioError(
                        f"tasks[{i}].{name}: K = {k:g} 1/s at {self.rate:g} Hz makes the "
                        f"sampled feedback e ← (1 − K/rate) e diverge; need K < 2·rate = "
                        f"{2 * self.rate:g} 1/s")
        if self.cond_threshold < 1:
            raise ScenarioError(f"controller.cond_threshold: {self.cond_threshold:g} is below 1 "
                                "(a condition number is at least 1)")

    def _check_stroke_settings(self) -> None:
        g = self.geometry
        rng = g.actuator_range  # the stroke, or a rotary rig's servo angle range (rad)
        if self.stroke and rng is None:
            raise ScenarioError("controller.stroke: the geometry has no stroke (give "
                                "[geometry] stroke = [r_min, r_max])")
        if self.stroke_margin > 0 and not self.stroke:
            raise ScenarioError("controller.stroke_margin: only used with stroke = true")
        if self.stroke and rng is not None and 2 * self.stroke_margin >= rng[1] - rng[0]:
            raise ScenarioError(
                f"controller.stroke_margin: {self.stroke_margin:g} m from each end leaves no "
                f"room in the stroke {list(rng)} m")

    def _check_initial_pose(self) -> None:
        g = self.geometry
        if self.initial_pose is None and self.tasks:
            try:
                self._set("initial_pose", reference_pose(self.tasks))
            except ValueError as exc:
                raise ScenarioError(f"tasks: no initial pose ({exc})") from None
        if self.initial_pose is None:
            p0, _ = self.trajectory(0.0)
            self._set("initial_pose", Pose(p0, np.eye(3)))
        pose = self.initial_pose
        if self.tasks:
            try:  # at most 6 independent rows (as the controller checks them, at home)
                check_stack(self.tasks, g.home())
            except ValueError as exc:
                raise ScenarioError(str(exc)) from None
        key = (id(g), id(pose))
        hit = _CHECKED_POSES.get(key)
        if hit is not None and hit[0] is g and hit[1] is pose:
            r0 = hit[2]  # the same (immutable) geometry and pose passed before
        else:
            r0 = _check_pose(g, pose)
            if len(_CHECKED_POSES) >= _CHECKED_POSES_MAX:
                _CHECKED_POSES.clear()
            _CHECKED_POSES[key] = (g, pose, r0)
        self._check_path_reach()
        if self.stroke and not g.within_stroke(r0, tol=-self.stroke_margin):
            raise ScenarioError(
                f"initial: the initial pose puts leg lengths {np.round(r0, 4).tolist()} "
                f"within stroke_margin = {self.stroke_margin:g} m of the stroke {g.stroke}")

    def _check_path_reach(self) -> None:
        """Refuse a task's sampled path whose spline goes beyond MAX_PATH_REACH times the
        rig's reach (its size plus its home height) from the base's origin, naming the
        sample (a CSV's file and line) where that piece starts."""
        g = self.geometry
        reach = g.size + g.home_height
        for i, task in enumerate(self.tasks):
            path = getattr(task, "path", None)
            if not isinstance(path, PoseSamples):
                continue
            lo, hi = path.position_range()
            far = np.maximum(np.abs(lo), np.abs(hi)).max(axis=1)
            bad = np.flatnonzero(~(far <= MAX_PATH_REACH * reach))
            if bad.size:
                k = int(bad[0])
                raise ScenarioError(
                    f"tasks[{i}].path: {path.where(k)}: the path from it to the next sample "
                    f"goes {far[k]:.3g} m from the base's origin, beyond {MAX_PATH_REACH:g} "
                    f"× the rig's reach ({reach:.3g} m: its size plus its home height)")

    def _check_plant(self) -> None:
        if not isinstance(self.plant, str) or self.plant not in PLANTS:
            raise ScenarioError(
                f"plant.kind: expected one of {', '.join(PLANTS)}, got {self.plant!r}")
        if not isinstance(self.plant_options, dict):
            raise ScenarioError("plant: the options must be a table of MuJoCo plant options")
        try:
            opts = mujoco_options(self.plant_options)
        except ValueError as exc:
            raise ScenarioError(f"plant.{exc}") from None
        if self.plant == "mujoco" and self.mode == "continuous":
            raise ScenarioError("plant.kind: the MuJoCo plant runs only in sampled mode "
                                "(run.mode = \"sampled\")")
        steps = self.duration / opts["timestep"]
        if self.plant == "mujoco" and steps > MAX_PHYSICS_STEPS:
            raise ScenarioError(
                f"plant.timestep: {opts['timestep']:g} s is too small for a {self.duration:g} s "
                f"run: {steps:.3g} physics steps ({1 / self.rate / opts['timestep']:.3g}"
                f" per tick) would take about {steps * PHYSICS_STEP_COST_S / 3600:.3g} h, above "
                f"the budget of {TIME_BUDGET_S / 3600:g} h (at most {MAX_PHYSICS_STEPS:.3g} "
                f"steps, MAX_PHYSICS_STEPS); use plant.timestep ≥ "
                f"{self.duration / MAX_PHYSICS_STEPS:.3g} s or a shorter run")

    @property
    def limits(self) -> list[LegSpeedLimit]:
        """``|τ| ≤ η``: ``B = [I6; −I6]``, ``b = η 1₁₂`` (Sec. VII-B)."""
        return [self._speed_limit]

    @functools.cached_property
    def _speed_limit(self) -> LegSpeedLimit:
        # built (and validated) once per scenario: a batch asks for it per scenario
        return LegSpeedLimit(self.eta)

    def controller(self, compare_exact: bool = False, tasks: Sequence[Task] = (),
                   limits: Sequence[Limit] = (), *, exact: bool = False) -> Controller:
        """The controller of this scenario's sampled run: its geometry, path or task stack
        (with ``tasks`` below), its limits — ``|τ| ≤ η`` (Sec. VII-B), the leg stroke at
        velocity level over one control period when ``stroke``, then ``limits`` — and its
        solver and settings. ``compare_exact``: each tick's QP solved exactly too.
        ``exact=True``: the reference the compiled loop's exact comparison is made with —
        the same QP every tick, solved exactly (daqp), an infeasible one relaxed (note 8),
        whatever ``polish`` says, and no condition monitoring."""
        stack: Trajectory | list[Task] = (
            [*self.tasks, *tasks] if self.tasks
            else [PositionTask(self.trajectory, gain=self.gain), *tasks] if tasks
            else self.trajectory)
        own: list[Limit] = list(self.limits)
        if self.stroke:
            own.append(StrokeLimit(1.0 / self.rate, self.stroke_margin))
        settings: dict[str, Any] = dict(
            L1=self.L1, L2=self.L2, eps=self.eps, tol=self.tol, max_iter=self.max_iter,
            orientation_gain=self.orientation_gain,
            orientation_ref=self.initial_pose.rotation, length_scale=self.length_scale)
        if exact:
            return Controller(self.geometry, stack, [*own, *limits], "exact", gain=self.gain,
                              options=ControllerOptions.of(cond_threshold=0.0, **settings))
        return Controller(self.geometry, stack, [*own, *limits], self.solver, gain=self.gain,
                          solver_options=self.solver_options,
                          options=ControllerOptions.of(
                              compare_exact=compare_exact, polish=self.polish,
                              cond_threshold=self.cond_threshold,
                              # polish = false asks for the paper's network alone (note 7):
                              # no polish, and no relaxation either (note 8)
                              rho=RHO if self.polish else 0.0, **settings))

    def with_overrides(self, **overrides: Any) -> Scenario:
        """A copy with some fields replaced; ``None`` values are ignored; unknown names fail."""
        fields = {f.name for f in dataclasses.fields(self)}
        clean = {k: v for k, v in overrides.items() if v is not None}
        for k in clean:
            if k not in fields:
                raise ScenarioError(f"{k}: not a scenario setting")
        return dataclasses.replace(self, **clean) if clean else self

    def scaled(self, factor: float) -> Scenario:
        """The same problem in another unit of length: every length times ``factor``
        (1000: a rig in metres given in millimetres) — the geometry, its stroke and home
        height, the path, ``η``, the stroke margin, slow-leg faults, the initial position,
        the paper's error bound — and ``length_scale`` with them, so that the weights mean
        the same (docs/library.md, "Units"). Times and angles are unchanged, and so are the
        answers up to the factor (``tests/test_units.py``). The built-in paths only; the
        MuJoCo plant's options are in SI and are not scaled (a ``ScenarioError`` says so)."""
        s = float(factor)
        if not (math.isfinite(s) and s > 0):
            raise ScenarioError(f"factor: expected a positive finite number, got {factor!r}")
        if self.plant != "kinematic":
            raise ScenarioError(f"plant: only a kinematic-plant scenario can be scaled (its "
                                f"{self.plant} options are in SI units)")
        tr, g = self.trajectory, self.geometry
        if g.actuation.kind != "prismatic":
            raise ScenarioError("geometry: only a prismatic rig can be scaled here (a rotary "
                                "rig's η is an angular rate, its horns and rods lengths)")
        path: Trajectory
        if isinstance(tr, Circle):
            path = Circle(np.asarray(tr.center) * s, tr.radius * s, tr.tilt_deg, tr.period)
        elif isinstance(tr, Infinity):
            path = Infinity(np.asarray(tr.center) * s, tr.a * s, tr.tilt_deg, tr.period)
        elif isinstance(tr, Square):
            path = Square(np.asarray(tr.center) * s, tr.side * s, tr.tilt_deg, tr.edge_time)
        else:
            raise ScenarioError(f"trajectory: a {type(tr).__name__} cannot be scaled here "
                                "(scale your own path, then with_overrides(trajectory=...))")
        geometry = Geometry(g.base_points * s, g.platform_points * s,
                            stroke=None if g.stroke is None else (g.stroke[0] * s,
                                                                  g.stroke[1] * s),
                            name=f"{g.name} × {s:g}", home_height=g.home_height * s)
        faults = tuple(dataclasses.replace(f, eta=None if f.eta is None else f.eta * s)
                       for f in self.faults)
        p0 = self.initial_pose
        return dataclasses.replace(
            self, geometry=geometry, trajectory=path, eta=self.eta * s,
            stroke_margin=self.stroke_margin * s, faults=faults,
            initial_pose=Pose(p0.position * s, p0.rotation),
            paper_max_error_m=None if self.paper_max_error_m is None
            else self.paper_max_error_m * s,
            length_scale=s * (self.length_scale or 1.0))

    def sampled_network(self) -> Scenario:
        """``with_overrides(mode="sampled", solver="dnn", gain=sampled_gain)`` for a batch:
        only the checks that depend on those three fields run again (the rest passed when
        this scenario was built)."""
        if self.mode == "sampled" and self.solver == "dnn" and self.gain == self.sampled_gain:
            return self
        sc = copy.copy(self)
        sc._set("mode", "sampled")
        sc._set("solver", "dnn")
        sc._set("gain", self.sampled_gain)
        sc._check_run_size()
        return sc

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, name_or_path: str | Path) -> Scenario:
        """A shipped scenario by name (``"circle"``, ``"infinity"``, ``"square"``) or a file."""
        if not isinstance(name_or_path, (str, Path)):
            raise ScenarioError(f"scenario: expected a name or a path, got "
                                f"{type(name_or_path).__name__}")
        s = str(name_or_path)
        if s in SHIPPED_SCENARIOS:
            text = resources.files("stewart_dnn.scenarios").joinpath(f"{s}.toml").read_text()
            return cls.from_toml(text, source=f"{s}.toml")
        path = Path(s)
        if not path.exists():
            raise ScenarioError(
                f"{s}: no such scenario file (shipped: {', '.join(SHIPPED_SCENARIOS)})")
        try:
            text = read_text_file(path, "scenario file")
        except OSError as exc:
            raise ScenarioError(f"{s}: cannot read ({exc.strerror or exc})") from None
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
        return cls.from_toml(text, source=str(path), base=path.parent)

    @classmethod
    def from_toml(cls, text: str, source: str = "<string>", base: Path | None = None) -> Scenario:
        """Parse and check TOML ``text``; every error is a :class:`ScenarioError` that starts
        with ``source`` and names the key."""
        if not isinstance(text, str):
            raise ScenarioError(f"{source}: expected TOML text, got {type(text).__name__}")
        try:
            data = toml_loads(text)
        except RecursionError:
            raise ScenarioError(f"{source}: not valid TOML (nested too deeply)") from None
        except ValueError as exc:  # TOMLDecodeError, and integers of over 4300 digits
            raise ScenarioError(f"{source}: not valid TOML ({exc})") from None
        try:
            return cls.from_dict(data, source=source, base=base)
        except ValueError as exc:  # ScenarioError, and Geometry / Pose / trajectory errors
            raise ScenarioError(f"{source}: {exc}") from None

    @classmethod
    @classmethod
    def from_dict(cls, data: dict, source: str = "", base: Path | None = None) -> Scenario:
        """A scenario from the parsed tables of a file (see the package doc)."""
        kw = scenario_kwargs(data, source, base)
        try:
            return cls(**kw)
        except ScenarioError:
            raise
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
