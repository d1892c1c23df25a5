"""Scenario: everything one run needs, loaded from a TOML file and checked before any computation.

The paper's three experiments ship as ``circle.toml``, ``infinity.toml`` and ``square.toml``
in :mod:`stewart_dnn.scenarios`, with the paper's wording beside every value that had to be
interpreted. ``Scenario.load("circle")`` loads a shipped one; ``Scenario.load("my.toml")`` a
file. File layout (every key optional unless marked)::

    name = "circle"
    description = "..."
    [geometry]    preset = "paper" | file = "g.toml" | base_points = [...], platform_points = [...]
    [trajectory]  type = "circle" | "infinity" | "square"  (required), and its parameters
    [controller]  eta, eps, gain, L1, L2 (6 numbers: a diagonal, or 6×6), length_scale,
                  stroke, stroke_margin, cond_threshold, orientation_gain
    [run]         mode = "continuous" | "sampled", solver, duration, rate
    [sampled]     gain, tol, max_iter, polish  (used when the run is sampled)
    [solver]      sigma: the penalty gain σ of run.solver = "penalty" | "kennedy_chua"
                  (docs/neural-solvers.md; sampled and continuous runs)
    [initial]     position (default: p_d(0)), euler_deg (paper convention, default 0)
    [plant]       kind = "kinematic" | "mujoco", and the MuJoCo plant's options (payload_mass,
                  leg_mass, timestep, servo_gain, ...; only with kind = "mujoco")
    [paper]       max_error_m, quote            (the paper's reported result, for the report)
    [[faults]]    leg, at, kind = "locked" | "slow", eta   (see :mod:`stewart_dnn.faults`)
    [[tasks]]     kind = "position" | "orientation" | "pose" | "pointing" | "height", path,
                  rotation, target, axis, offset, gain, rotation_gain, axis_gain: a task
                  stack in place of the position task on [trajectory] (docs/tasks.md)

Bounds (checked in :meth:`Scenario.__post_init__`, so files, overrides and the command line
all get them; each error is a :class:`ScenarioError` naming the key): see the ``MAX_*`` and
``MIN_*`` constants below and ``docs/scenarios.md``.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ._validate import (
    MAX_MAGNITUDE,
    Maximum,
    check_value,
    read_text_file,
    toml_loads,
)
from .errors import KinematicsError, ScenarioError
from .faults import Fault
from .geometry import _SINGULAR_COND, GEOMETRY_PRESETS, Geometry
from .kinematics import actuator_coordinates, forward_kinematics, jacobian
from .limits import LegSpeedLimit
from .paths import FixedRotation, Point, PosePath, PoseSamples, RotationPath, SineRotation
from .plants import PLANTS
from .plants.mujoco import MUJOCO_OPTION_KINDS, mujoco_options
from .pose import Pose
from .qp import COND_THRESHOLD as DEFAULT_COND_THRESHOLD
from .qp import warn_if_unit_dependent
from .solvers import METHODS, solver_entry
from .tasks import (
    HeightTask,
    OrientationTask,
    PointingTask,
    PoseTask,
    PositionTask,
    Task,
    check_stack,
    reference_pose,
)
from .trajectories import Circle, Infinity, Square, Trajectory

__all__ = ["Scenario", "ScenarioError", "PAPER_SCENARIOS", "SHIPPED_SCENARIOS", "MODES",
           "SOLVER_OPTION_KINDS",
           "MAX_TICKS", "MAX_RATE_HZ", "MAX_DURATION_S", "MAX_ITER", "MAX_TIME_CONSTANTS",
           "MAX_MAGNITUDE", "MIN_TIME_S",
           "MIN_LENGTH_SCALE", "DEFAULT_COND_THRESHOLD", "MEMORY_BUDGET_BYTES", "TIME_BUDGET_S",
           "BUDGET_CORES", "SERIES_BYTES_PER_TICK", "MAX_SERIES_TICKS", "PHYSICS_STEP_COST_S",
           "MAX_PHYSICS_STEPS", "TICK_COST_S", "MAX_SWEEP_TICKS", "MAX_WORKERS_PER_CORE"]

PAPER_SCENARIOS = ("circle", "infinity", "square")
#: Every scenario shipped in :mod:`stewart_dnn.scenarios`: the paper's, a motion seat's 6-DOF
#: profile from a CSV file (``motion_seat``), a 5-DOF pointing task (``pointing``) and the
#: hobby-size rotary (6-RSS) rig (``rotary``, docs/rotary.md).
SHIPPED_SCENARIOS = (*PAPER_SCENARIOS, "motion_seat", "pointing", "rotary", "rotary_seat")
MODES = ("continuous", "sampled")

#: Most ticks (sampled) or recorded samples (continuous) in one run: ``duration × rate``;
#: 10⁷ ticks is 2.8 hours of control at 1 kHz. A run that records its series is bounded
#: further by MAX_SERIES_TICKS (the memory budget, below).
MAX_TICKS = 10_000_000
#: Highest control / sample rate (Hz). A 10 µs period is beyond any hexapod servo loop
#: (1-10 kHz).
MAX_RATE_HZ = 1e5
#: Longest run (s), 2.8 hours; longer runs are a loop of shorter ones.
MAX_DURATION_S = 1e4
#: Largest network step budget per tick (``[sampled] max_iter``): it bounds a tick's time
#: (each Euler step is a product with the (6+m+k)² matrix ``M``, i.e. under a microsecond).
MAX_ITER = 1_000_000
#: Continuous mode: most network time constants ``duration / ε`` in one run. The ODE solver
#: steps at most ``ε`` (the network's time constant), so it takes at least this many steps.
#: Sampled mode does not care: its Euler steps are counted in ``φ = t/ε`` and do not depend on
#: ``ε`` (:mod:`stewart_dnn.solvers.dnn`).
MAX_TIME_CONSTANTS = 1_000_000
# MAX_MAGNITUDE (from _validate, shared with the command line): the largest absolute value
# of any number in a scenario (SI units), 1e6.
#: Shortest trajectory period / edge time (s): one microsecond, below the shortest control
#: period (1 / MAX_RATE_HZ); it keeps the reference velocity finite.
MIN_TIME_S = 1e-6
#: Smallest ``[controller] length_scale`` (in the rig's unit of length), ``1/MAX_MAGNITUDE``:
#: the rotational weight ``L² Λ1`` stays within 12 orders of magnitude of the linear one, the
#: range of MAX_MAGNITUDE (whose bound the largest length scale shares).
MIN_LENGTH_SCALE = 1.0 / MAX_MAGNITUDE
# Budgets of one run or sweep, and the ceilings derived from them, all checked before any
# work (docs/robustness.md, "Budgets"). The costs are measured on the 2-core reference machine.
#: Memory a run's recorded series may take (bytes): 2 GB.
MEMORY_BUDGET_BYTES = 2_000_000_000
#: Wall time a run's physics, or a sweep, may take (s): one hour ...
TIME_BUDGET_S = 3600.0
#: ... on this many cores (a sweep's workers share them).
BUDGET_CORES = 2
#: Bytes one recorded tick costs, rounded up: the compiled loop's record row (≈ 60 floats)
#: plus the result's derived series and the saved frame; ``simulate circle --rate 100000
#: --duration 100`` (10⁷ ticks) held 6.3 GB before it finished (≈ 630 B a tick).
SERIES_BYTES_PER_TICK = 1000
#: Most ticks (or samples) a run may record as a series: MEMORY_BUDGET_BYTES /
#: SERIES_BYTES_PER_TICK = 2·10⁶; longer runs keep only running metrics (``--record metrics``).
MAX_SERIES_TICKS = MEMORY_BUDGET_BYTES // SERIES_BYTES_PER_TICK
#: Cost of one MuJoCo physics step of the paper platform (s), measured: 12.7 µs.
PHYSICS_STEP_COST_S = 1.3e-5
#: Most MuJoCo physics steps in one run (``duration / [plant] timestep``, i.e. physics steps
#: per tick × ticks): TIME_BUDGET_S / PHYSICS_STEP_COST_S ≈ 2.8·10⁸ (the run is one process).
MAX_PHYSICS_STEPS = int(TIME_BUDGET_S / PHYSICS_STEP_COST_S)
#: Cost of one compiled network tick (s), measured: 10⁶ ticks in 10.9 s.
TICK_COST_S = 1.1e-5
#: Most ticks in one sweep (cells × ticks per cell): BUDGET_CORES × TIME_BUDGET_S /
#: TICK_COST_S ≈ 6.5·10⁸.
MAX_SWEEP_TICKS = int(BUDGET_CORES * TIME_BUDGET_S / TICK_COST_S)
#: Most local sweep workers per core (``--workers`` ≤ MAX_WORKERS_PER_CORE × os.cpu_count()):
#: more only adds processes that wait (and memory, ≈ 100 MB each).
MAX_WORKERS_PER_CORE = 4
# DEFAULT_COND_THRESHOLD (the controller's COND_THRESHOLD): the Jacobian condition number
# above which a tick is marked near-singular (``cond_threshold``), 1e6.

_TRAJ_KEYS = {
    "circle": {"center": "vec3", "radius": "pos", "tilt_deg": "num", "period": "time"},
    "infinity": {"center": "vec3", "a": "pos", "tilt_deg": "num", "period": "time"},
    "square": {"center": "vec3", "side": "pos", "tilt_deg": "num", "edge_time": "time"},
}
_SCHEMA: dict[str, dict[str, str]] = {
    "": {"name": "str", "description": "str"},
    "geometry": {"preset": "str", "file": "str", "name": "str", "base_points": "any",
                 "platform_points": "any", "stroke": "any", "home_height": "pos"},
    "controller": {"eta": "pos", "eps": "pos", "gain": "nonneg", "L1": "any", "L2": "any",
                   "length_scale": "pos", "stroke": "bool", "stroke_margin": "nonneg",
                   "cond_threshold": "pos", "orientation_gain": "nonneg"},
    "run": {"mode": "str", "solver": "str", "duration": "pos", "rate": "pos"},
    "sampled": {"gain": "nonneg", "tol": "pos", "max_iter": "count", "polish": "bool"},
    "solver": {"sigma": "pos"},
    "initial": {"position": "vec3", "euler_deg": "vec3"},
    "paper": {"max_error_m": "pos", "quote": "str"},
    "plant": {"kind": "str", **MUJOCO_OPTION_KINDS},
}
#: The ``[solver]`` table's keys (options of ``run.solver``'s network) and their kinds.
SOLVER_OPTION_KINDS = _SCHEMA["solver"]
# Scenario field -> the key a user writes (files and messages).
_FIELD_KEYS = {
    "eta": "controller.eta", "eps": "controller.eps", "gain": "gain",
    "stroke_margin": "controller.stroke_margin", "cond_threshold": "controller.cond_threshold",
    "orientation_gain": "controller.orientation_gain", "length_scale": "controller.length_scale",
    "duration": "run.duration", "rate": "run.rate", "sampled_gain": "sampled.gain",
    "tol": "sampled.tol", "max_iter": "sampled.max_iter", "polish": "sampled.polish",
    "stroke": "controller.stroke", "paper_max_error_m": "paper.max_error_m",
}


# Keys with a maximum of their own, checked before the general MAX_MAGNITUDE.
_MAXIMA = {
    "run.duration": Maximum(MAX_DURATION_S, "MAX_DURATION_S", "s"),
    "run.rate": Maximum(MAX_RATE_HZ, "MAX_RATE_HZ", "Hz"),
    "sampled.max_iter": Maximum(MAX_ITER, "MAX_ITER", "network steps per tick"),
}


def _check_value(value: Any, kind: str, key: str) -> Any:
    """One value of a scenario checked as its kind (:func:`~stewart_dnn._validate.check_value`
    with the scenario's bounds; ``time``: a period or edge time, at least ``MIN_TIME_S``)."""
    v = check_value(value, "pos" if kind == "time" else kind, key, maximum=_MAXIMA.get(key),
                    max_abs=MAX_MAGNITUDE, error=ScenarioError)
    if kind == "time" and v < MIN_TIME_S:
        raise ScenarioError(f"{key}: {v:g} s is shorter than {MIN_TIME_S:g} s (MIN_TIME_S)")
    return v


def _solver_schema(method: str) -> dict:
    """The fixed option schema of a registered solver ({} when it has a function of its
    options, as "exact" does: none of the [solver] table's keys is one of those)."""
    schema = solver_entry(method).options
    return dict(schema) if not callable(schema) else {}


def _weight(value: Any, key: str) -> np.ndarray | None:
    if value is None:
        return None
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ScenarioError(f"{key}: expected 6 numbers or a 6×6 matrix") from None
    if arr.shape == (6,):
        arr = np.diag(arr)
    if arr.shape != (6, 6) or not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{key}: expected 6 finite numbers or a 6×6 matrix")
    if np.max(np.abs(arr)) > MAX_MAGNITUDE:
        raise ScenarioError(f"{key}: an entry is beyond ±{MAX_MAGNITUDE:g} (MAX_MAGNITUDE)")
    if np.max(np.abs(arr - arr.T)) > 1e-12 or np.min(np.linalg.eigvalsh(arr)) <= 0:
        raise ScenarioError(f"{key}: weight matrix is not symmetric positive definite")
    arr.setflags(write=False)
    return arr


def _trajectory(spec: dict, key: str) -> Trajectory:
    kind = spec.get("type")
    if not isinstance(kind, str) or kind not in _TRAJ_KEYS:
        raise ScenarioError(
            f"{key}.type: expected one of {', '.join(_TRAJ_KEYS)}, got {kind!r}")
    allowed = _TRAJ_KEYS[kind]
    vals = {}
    for k, v in spec.items():
        if k == "type":
            continue
        if k not in allowed:
            raise ScenarioError(f"{key}.{k}: unknown key for a {kind} "
                                f"(allowed: type, {', '.join(allowed)})")
        vals[k] = _check_value(v, allowed[k], f"{key}.{k}")
    missing = [k for k in allowed if k not in vals and k != "tilt_deg"]
    if missing:
        raise ScenarioError(f"{key}.{missing[0]}: missing (a {kind} needs it)")
    try:
        makers: dict[str, Callable[..., Trajectory]] = {
            "circle": Circle, "infinity": Infinity, "square": Square}
        return makers[kind](**vals)
    except ValueError as exc:
        raise ScenarioError(f"{key}.{exc}") from None


# [[tasks]]: each kind's keys and their kinds ("path", "rotation", "target": tables below)
_TASK_KEYS: dict[str, dict[str, str]] = {
    "position": {"path": "path", "offset": "vec3", "gain": "nonneg"},
    "orientation": {"rotation": "rotation", "gain": "nonneg"},
    "pose": {"path": "path", "rotation": "rotation", "offset": "vec3", "gain": "nonneg",
             "rotation_gain": "nonneg"},
    "pointing": {"path": "path", "axis": "vec3", "target": "target", "offset": "vec3",
                 "gain": "nonneg", "axis_gain": "nonneg"},
    "height": {"path": "path", "offset": "vec3", "gain": "nonneg"},
}
# a path table's types beyond [trajectory]'s, and a rotation table's
_PATH_KEYS = {"point": {"position": "vec3"},
              "samples": {"file": "str", "rotation_method": "str"}}
_ROTATION_KEYS = {"fixed": {"rpy_deg": "vec3"},
                  "sine": {"amplitude_deg": "vec3", "frequency": "any", "phase_deg": "vec3",
                           "base_rpy_deg": "vec3"}}


def _table_of(spec: Any, key: str, types: dict[str, dict[str, str]]) -> tuple[str, dict]:
    if not isinstance(spec, dict):
        raise ScenarioError(f"{key}: expected a table (with type = ...), got "
                            f"{type(spec).__name__}")
    kind = spec.get("type")
    if not isinstance(kind, str) or kind not in types:
        raise ScenarioError(f"{key}.type: expected one of {', '.join(types)}, got {kind!r}")
    vals = {}
    for k, v in spec.items():
        if k == "type":
            continue
        if k not in types[kind]:
            raise ScenarioError(f"{key}.{k}: unknown key for a {kind} (allowed: type, "
                                f"{', '.join(types[kind])})")
        vals[k] = v if types[kind][k] == "any" else _check_value(v, types[kind][k],
                                                                 f"{key}.{k}")
    return kind, vals


def _data_file(name: str, key: str, base: Path | None) -> Path:
    """A file named in a scenario: relative to the scenario file's folder (a shipped
    scenario's: the package's ``scenarios``)."""
    path = Path(name)
    if not path.is_absolute():
        root = base if base is not None else Path(str(resources.files("stewart_dnn.scenarios")))
        path = root / path
    if not path.is_file():
        raise ScenarioError(f"{key}: no such file {str(path)!r}")
    return path


def _path(spec: Any, key: str, base: Path | None) -> Trajectory:
    """A task's path table: a [trajectory] type, a fixed point, or sampled poses (a CSV)."""
    if isinstance(spec, dict) and spec.get("type") in _TRAJ_KEYS:
        return _trajectory(spec, key)
    kind, vals = _table_of(spec, key, {**{k: {} for k in _TRAJ_KEYS}, **_PATH_KEYS})
    if kind == "point":
        if "position" not in vals:
            raise ScenarioError(f"{key}.position: missing (a point needs it)")
        return Point(vals["position"])
    if "file" not in vals:
        raise ScenarioError(f"{key}.file: missing (the CSV file of the samples)")
    method = vals.get("rotation_method", "cubic")
    try:
        return PoseSamples.from_csv(_data_file(vals["file"], f"{key}.file", base), method)
    except ValueError as exc:
        raise ScenarioError(f"{key}: {exc}") from None


def _rotation_table(spec: Any, key: str) -> RotationPath:
    from scipy.spatial.transform import Rotation

    kind, vals = _table_of(spec, key, _ROTATION_KEYS)
    try:
        if kind == "fixed":
            return FixedRotation(Rotation.from_euler("xyz", vals.get("rpy_deg", np.zeros(3)),
                                                     degrees=True))
        if "amplitude_deg" not in vals:
            raise ScenarioError(f"{key}.amplitude_deg: missing (roll, pitch, yaw amplitudes)")
        base = Rotation.from_euler("xyz", vals.get("base_rpy_deg", np.zeros(3)), degrees=True)
        freq = vals.get("frequency", 1.0)
        if not isinstance(freq, list):
            freq = _check_value(freq, "nonneg", f"{key}.frequency")
        return SineRotation(vals["amplitude_deg"], freq, vals.get("phase_deg", 0.0), base)
    except ScenarioError:
        raise
    except ValueError as exc:
        raise ScenarioError(f"{key}.{exc}") from None


def _tasks(value: Any, trajectory: Trajectory | None, base: Path | None,
           key: str = "tasks") -> tuple[Task, ...]:
    """The [[tasks]] tables as a stack; a task's ``path`` defaults to [trajectory]."""
    if not isinstance(value, list):
        raise ScenarioError(f"{key}: expected an array of tables ([[tasks]]), got "
                            f"{type(value).__name__}")
    out: list[Task] = []
    for i, spec in enumerate(value):
        at = f"{key}[{i}]"
        if not isinstance(spec, dict):
            raise ScenarioError(f"{at}: expected a table, got {type(spec).__name__}")
        kind = spec.get("kind")
        if not isinstance(kind, str) or kind not in _TASK_KEYS:
            raise ScenarioError(f"{at}.kind: expected one of {', '.join(_TASK_KEYS)}, "
                                f"got {kind!r}")
        allowed = _TASK_KEYS[kind]
        vals: dict[str, Any] = {}
        for k, v in spec.items():
            if k == "kind":
                continue
            if k not in allowed:
                raise ScenarioError(f"{at}.{k}: unknown key for a {kind} task (allowed: kind, "
                                    f"{', '.join(allowed)})")
            what = allowed[k]
            if what == "path":
                vals[k] = _path(v, f"{at}.{k}", base)
            elif what == "rotation":
                vals[k] = _rotation_table(v, f"{at}.{k}")
            elif what == "target":
                vals[k] = _path(v, f"{at}.{k}", base) if isinstance(v, dict) else \
                    _check_value(v, "vec3", f"{at}.{k}")
            else:
                vals[k] = _check_value(v, what, f"{at}.{k}")
        if "path" in allowed and "path" not in vals:
            if trajectory is None:
                raise ScenarioError(f"{at}.path: missing (and no [trajectory] to default to)")
            vals["path"] = trajectory
        try:
            out.append(_task(kind, vals))
        except ScenarioError:
            raise
        except ValueError as exc:
            raise ScenarioError(f"{at}.{exc}") from None
    if not out:
        raise ScenarioError(f"{key}: at least one task is needed")
    return tuple(out)


def _task(kind: str, vals: dict[str, Any]) -> Task:
    gain = vals.get("gain", 0.0)
    if kind == "position":
        return PositionTask(vals["path"], vals.get("offset"), gain)
    if kind == "height":
        return HeightTask(vals["path"], gain, vals.get("offset"))
    if kind == "orientation":
        if "rotation" not in vals:
            raise ScenarioError("rotation: missing (an orientation task needs a rotation path)")
        return OrientationTask(vals["rotation"], gain)
    if kind == "pose":
        path = vals["path"]
        if "rotation" in vals:
            path = PosePath(path, vals["rotation"])
        elif not isinstance(path, PosePath):
            path = PosePath(path)
        return PoseTask(path, gain, vals.get("rotation_gain"), vals.get("offset"))
    if "axis" not in vals:
        raise ScenarioError("axis: missing (the tool axis in the platform frame)")
    return PointingTask(vals["axis"], vals["path"], target=vals.get("target"),
                        offset=vals.get("offset"), gain=gain, axis_gain=vals.get("axis_gain"))


def _faults(value: Any, key: str = "faults") -> tuple[Fault, ...]:
    if isinstance(value, Fault):
        value = (value,)
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(f"{key}: expected an array of tables ([[faults]]), "
                            f"got {type(value).__name__}")
    out = []
    for i, item in enumerate(value):
        try:
            out.append(item if isinstance(item, Fault) else Fault.from_dict(item))
        except ValueError as exc:
            raise ScenarioError(f"{key}[{i}].{exc}" if not str(exc).startswith("expected")
                                else f"{key}[{i}]: {exc}") from None
    return tuple(out)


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
    if not (math.isfinite(cond) and cond <= _SINGULAR_COND):
        raise ScenarioError(f"initial: the pose is singular (Jacobian condition "
                            f"{cond:.3g} > {_SINGULAR_COND:g})")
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
    """One run's full description. Build with :meth:`load` or directly; see the module doc.

    Every field is checked here, whatever built the scenario (a file, :meth:`with_overrides`,
    the command line), before any computation; a wrong value is a :class:`ScenarioError`
    naming its key. Fields beyond the paper's:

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
    mode: str = "continuous"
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
            _check_value(getattr(self, name), "str", name)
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
            self._set(name, _check_value(getattr(self, name), kind, _FIELD_KEYS[name]))
        if self.paper_max_error_m is not None:
            self._set("paper_max_error_m", _check_value(self.paper_max_error_m, "pos",
                                                        "paper.max_error_m"))
        if self.length_scale is not None:
            L = _check_value(self.length_scale, "pos", "controller.length_scale")
            if L < MIN_LENGTH_SCALE:
                raise ScenarioError(f"controller.length_scale: {L:g} is below {MIN_LENGTH_SCALE:g} "
                                    "(MIN_LENGTH_SCALE)")
            self._set("length_scale", L)
        self._set("L1", _weight(self.L1, "controller.L1"))
        self._set("L2", _weight(self.L2, "controller.L2"))
        self._set("faults", _faults(self.faults))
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
        allowed = _SCHEMA["solver"]
        checked = {}
        for key, value in opts.items():
            if key not in allowed:
                raise ScenarioError(f"solver.{key}: unknown key (allowed: "
                                    f"{', '.join(allowed)})")
            checked[key] = _check_value(value, allowed[key], f"solver.{key}")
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
        if self.stroke and not g.within_stroke(r0, tol=-self.stroke_margin):
            raise ScenarioError(
                f"initial: the initial pose puts leg lengths {np.round(r0, 4).tolist()} "
                f"within stroke_margin = {self.stroke_margin:g} m of the stroke {g.stroke}")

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

    def _sampled_network(self) -> Scenario:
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
    def from_dict(cls, data: dict, source: str = "", base: Path | None = None) -> Scenario:
        """A scenario from the parsed tables of a file (see the module doc)."""
        if not isinstance(data, dict):
            raise ScenarioError(f"expected a table of keys, got {type(data).__name__}")
        top = [*_SCHEMA[""], *[k for k in _SCHEMA if k], "trajectory", "faults", "tasks"]
        for key in data:
            if key not in top:
                raise ScenarioError(f"{key}: unknown key (allowed: {', '.join(top)})")
        vals: dict[str, dict[str, Any]] = {}
        for section, keys in _SCHEMA.items():
            table = data if section == "" else data.get(section, {})
            if not isinstance(table, dict):
                raise ScenarioError(f"{section}: expected a table")
            out = {}
            for k, v in table.items():
                full = k if section == "" else f"{section}.{k}"
                if section == "" and (k in _SCHEMA or k in ("trajectory", "faults", "tasks")):
                    continue
                if k not in keys:
                    raise ScenarioError(f"{full}: unknown key (allowed: {', '.join(keys)})")
                out[k] = _check_value(v, keys[k], full)
            vals[section] = out
        tasks: tuple[Task, ...] = ()
        if "tasks" in data and "trajectory" not in data:
            tasks = _tasks(data["tasks"], None, base)
            paths = (getattr(t, "path", None) for t in tasks)
            first = next((q for q in paths if isinstance(q, Trajectory)), None)
            if first is None:
                raise ScenarioError("trajectory: missing table (and no task has a path)")
            traj = first
        else:
            if "trajectory" not in data or not isinstance(data["trajectory"], dict):
                raise ScenarioError("trajectory: missing table (with type = "
                                    "circle|infinity|square)")
            traj = _trajectory(data["trajectory"], "trajectory")
            if "tasks" in data:
                tasks = _tasks(data["tasks"], traj, base)
        faults = _faults(data.get("faults", []))
        geometry = _geometry(vals["geometry"], base)
        ctrl, run, smp, init, paper, plant = (vals[k] for k in (
            "controller", "run", "sampled", "initial", "paper", "plant"))
        if "eta" not in ctrl:
            raise ScenarioError("controller.eta: missing (the leg-speed bound, m/s)")
        unused = [k for k in plant if k != "kind"] if plant.get("kind", "kinematic") == \
            "kinematic" else []
        if unused:
            raise ScenarioError(f"plant.{unused[0]}: a MuJoCo plant option, not used by the "
                                "kinematic plant (set plant.kind = \"mujoco\", or remove it)")
        initial = None
        if init:
            p0 = init.get("position", traj(0.0)[0] if not tasks else
                          reference_pose(tasks).position)
            initial = Pose.from_euler(init.get("euler_deg", np.zeros(3)), position=p0,
                                      degrees=True)
        kw: dict[str, Any] = dict(
            name=vals[""].get("name", Path(source).stem if source else "scenario"),
            description=vals[""].get("description", ""),
            geometry=geometry, trajectory=traj, eta=ctrl["eta"],
            L1=_weight(ctrl.get("L1"), "controller.L1"),
            L2=_weight(ctrl.get("L2"), "controller.L2"),
            initial_pose=initial, source=source, faults=faults,
            paper_max_error_m=paper.get("max_error_m"), paper_quote=paper.get("quote", ""),
            plant=plant.get("kind", "kinematic"),
            plant_options={k: v for k, v in plant.items() if k != "kind"},
            tasks=tasks, solver_options=vals["solver"],
        )
        for k in ("eps", "gain", "stroke", "stroke_margin", "cond_threshold",
                  "orientation_gain", "length_scale"):
            if k in ctrl:
                kw[k] = ctrl[k]
        for k in ("mode", "solver", "duration", "rate"):
            if k in run:
                kw[k] = run[k]
        for src, dst in (("gain", "sampled_gain"), ("tol", "tol"), ("max_iter", "max_iter"),
                         ("polish", "polish")):
            if src in smp:
                kw[dst] = smp[src]
        try:
            return cls(**kw)
        except ScenarioError:
            raise
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None


def _geometry(spec: dict, base: Path | None) -> Geometry:
    if not spec or spec.get("preset") in GEOMETRY_PRESETS:
        extra = set(spec) - {"preset"}
        if extra:
            raise ScenarioError(f"geometry.{sorted(extra)[0]}: not allowed with preset")
        return Geometry.preset(spec.get("preset", "paper"))
    if "preset" in spec:
        raise ScenarioError(f"geometry.preset: expected one of "
                            f"{', '.join(map(repr, GEOMETRY_PRESETS))}, got {spec['preset']!r}")
    if "file" in spec:
        extra = set(spec) - {"file"}
        if extra:
            raise ScenarioError(f"geometry.{sorted(extra)[0]}: not allowed with file")
        path = Path(spec["file"])
        if base is not None and not path.is_absolute():
            path = base / path
        try:
            return Geometry.load(path)
        except OSError as exc:
            raise ScenarioError(f"geometry.file: cannot read {path} ({exc.strerror})") from None
        except ValueError as exc:
            raise ScenarioError(f"geometry.file: {exc}") from None
    try:
        return Geometry.from_dict(spec, source="geometry")
    except ValueError as exc:
        msg = str(exc)
        rest = msg[len("geometry: "):] if msg.startswith("geometry: ") else msg
        # "geometry: base_points: ..." -> "geometry.base_points: ..."
        msg = f"geometry.{rest}" if re.match(r"^\w+: ", rest) else f"geometry: {rest}"
        raise ScenarioError(msg) from None
