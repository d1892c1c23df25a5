"""A scenario file's tables turned into a scenario's settings: the schema of every table and
key, the trajectory, path, rotation and task tables, the geometry, and every error a
:class:`ScenarioError` naming its key (the layout: :mod:`stewart_dnn.scenario`)."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any, cast

import numpy as np

from ..errors import ScenarioError
from ..geometry import GEOMETRY_PRESETS, Geometry
from ..paths import FixedRotation, Point, PosePath, PoseSamples, RotationPath, SineRotation
from ..plants.mujoco import MUJOCO_OPTION_KINDS
from ..pose import Pose
from ..tasks import (
    HeightTask,
    OrientationTask,
    PointingTask,
    PoseTask,
    PositionTask,
    Task,
    reference_pose,
)
from ..trajectories import Circle, Infinity, Square, Trajectory
from .values import fault_tuple, scenario_value, weight_matrix

__all__ = ["SCHEMA", "TRAJECTORY_KEYS", "SOLVER_OPTION_KINDS", "scenario_kwargs",
           "task_stack", "trajectory_of", "geometry_of"]

#: Each ``[trajectory]`` type's keys and their kinds (``time``: a period or edge time).
TRAJECTORY_KEYS = {
    "circle": {"center": "vec3", "radius": "pos", "tilt_deg": "num", "period": "time"},
    "infinity": {"center": "vec3", "a": "pos", "tilt_deg": "num", "period": "time"},
    "square": {"center": "vec3", "side": "pos", "tilt_deg": "num", "edge_time": "time"},
}
#: Each table of a scenario file (``""``: the top level), its keys and their kinds
#: (:func:`~stewart_dnn._validate.check_value`'s); ``[trajectory]``, ``[[faults]]`` and
#: ``[[tasks]]`` have tables of their own.
SCHEMA: dict[str, dict[str, str]] = {
    "": {"name": "str", "description": "str"},
    "geometry": {"preset": "str", "file": "str", "name": "str", "base_points": "any",
                 "platform_points": "any", "stroke": "any", "home_height": "pos",
                 "actuation": "any"},
    "controller": {"eta": "pos", "eps": "pos", "gain": "nonneg", "L1": "any", "L2": "any",
                   "length_scale": "pos", "stroke": "bool", "stroke_margin": "nonneg",
                   "cond_threshold": "pos", "orientation_gain": "nonneg"},
    "run": {"mode": "str", "solver": "str", "duration": "pos", "rate": "pos",
            "budget_s": "pos"},
    "sampled": {"gain": "nonneg", "tol": "pos", "max_iter": "count", "polish": "bool"},
    "solver": {"sigma": "pos"},
    "initial": {"position": "vec3", "euler_deg": "vec3"},
    "paper": {"max_error_m": "pos", "quote": "str"},
    "plant": {"kind": "str", **MUJOCO_OPTION_KINDS},
}
#: The ``[solver]`` table's keys (options of ``run.solver``'s network) and their kinds.
SOLVER_OPTION_KINDS = SCHEMA["solver"]


def trajectory_of(spec: dict, key: str) -> Trajectory:
    """A ``[trajectory]`` table (or a path table of a built-in type) as its trajectory."""
    kind = spec.get("type")
    if not isinstance(kind, str) or kind not in TRAJECTORY_KEYS:
        raise ScenarioError(
            f"{key}.type: expected one of {', '.join(TRAJECTORY_KEYS)}, got {kind!r}")
    allowed = TRAJECTORY_KEYS[kind]
    vals = {}
    for k, v in spec.items():
        if k == "type":
            continue
        if k not in allowed:
            raise ScenarioError(f"{key}.{k}: unknown key for a {kind} "
                                f"(allowed: type, {', '.join(allowed)})")
        vals[k] = scenario_value(v, allowed[k], f"{key}.{k}")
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
              "samples": {"file": "str", "rotation_method": "str", "position_method": "str"}}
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
        vals[k] = v if types[kind][k] == "any" else scenario_value(v, types[kind][k],
                                                                 f"{key}.{k}")
    return kind, vals


def _data_file(name: str, key: str, base: Path | None) -> Path:
    """A file named in a scenario: relative to the scenario file's folder (a shipped
    scenario's: the package's ``scenarios``)."""
    path = Path(name)
    if not path.is_absolute():
        root = base if base is not None else Path(str(resources.files("stewart_dnn.scenarios")))
        path = root / path
    if not path.exists():
        raise ScenarioError(f"{key}: no such file {str(path)!r}")
    if not path.is_file():
        raise ScenarioError(f"{key}: {str(path)!r} is not a regular file")
    return path


def _path(spec: Any, key: str, base: Path | None) -> Trajectory:
    """A task's path table: a [trajectory] type, a fixed point, or sampled poses (a CSV)."""
    if isinstance(spec, dict) and spec.get("type") in TRAJECTORY_KEYS:
        return trajectory_of(spec, key)
    kind, vals = _table_of(spec, key, {**{k: {} for k in TRAJECTORY_KEYS}, **_PATH_KEYS})
    if kind == "point":
        if "position" not in vals:
            raise ScenarioError(f"{key}.position: missing (a point needs it)")
        return Point(vals["position"])
    if "file" not in vals:
        raise ScenarioError(f"{key}.file: missing (the CSV file of the samples)")
    method = vals.get("rotation_method", "cubic")
    try:
        return PoseSamples.from_csv(_data_file(vals["file"], f"{key}.file", base), method,
                                    vals.get("position_method", "cubic"))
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
            freq = scenario_value(freq, "nonneg", f"{key}.frequency")
        return SineRotation(vals["amplitude_deg"], freq, vals.get("phase_deg", 0.0), base)
    except ScenarioError:
        raise
    except ValueError as exc:
        raise ScenarioError(f"{key}.{exc}") from None


def task_stack(value: Any, trajectory: Trajectory | None, base: Path | None,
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
                    scenario_value(v, "vec3", f"{at}.{k}")
            else:
                vals[k] = scenario_value(v, what, f"{at}.{k}")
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
        return PositionTask(vals["path"], gain=gain, offset=vals.get("offset"))
    if kind == "height":
        return HeightTask(vals["path"], gain=gain, offset=vals.get("offset"))
    if kind == "orientation":
        if "rotation" not in vals:
            raise ScenarioError("rotation: missing (an orientation task needs a rotation path)")
        return OrientationTask(vals["rotation"], gain=gain)
    if kind == "pose":
        path = vals["path"]
        if "rotation" in vals:
            path = PosePath(path, vals["rotation"])
        elif not isinstance(path, PosePath):
            path = PosePath(path)
        return PoseTask(path, gain=gain, rotation_gain=vals.get("rotation_gain"),
                        offset=vals.get("offset"))
    if "axis" not in vals:
        raise ScenarioError("axis: missing (the tool axis in the platform frame)")
    return PointingTask(vals["axis"], vals["path"], target=vals.get("target"),
                        gain=gain, axis_gain=vals.get("axis_gain"), offset=vals.get("offset"))


# [cueing]: its keys and kinds; a table per channel of the washout (cueing.task.CHANNELS)
CUEING_KEYS = {"log": "str", "preset": "str", "gain": "nonneg", "rotation_gain": "nonneg",
               "head": "vec3", "method": "str"}


def _plan_table(v: object) -> dict:
    """``[cueing.plan]``: fields of :class:`~stewart_dnn.cueing.predictive.PredictiveParameters`
    (each checked by the record, with the rest of the plan)."""
    from ..cueing.predictive import PredictiveParameters

    if not isinstance(v, dict):
        raise ScenarioError(f"cueing.plan: expected a table, got {type(v).__name__}")
    keys = [f.name for f in dataclasses.fields(PredictiveParameters)]
    for key in v:
        if key not in keys:
            raise ScenarioError(f"cueing.plan.{key}: unknown key (allowed: {', '.join(keys)})")
    return dict(v)


def cueing_stack(data: dict, geometry_spec: dict, rate: float, base: Path | None
                 ) -> tuple[tuple[Task, ...], Trajectory, float]:
    """The ``[cueing]`` table as the scenario's task stack (the washout's pose task,
    :func:`~stewart_dnn.cueing.task.cue_task`: what ``stewart-dnn cue`` runs), its path and
    the log's duration."""
    from ..cueing import task as cue
    from ..cueing.motion import VehicleMotion

    spec = data["cueing"]
    if not isinstance(spec, dict):
        raise ScenarioError(f"cueing: expected a table, got {type(spec).__name__}")
    for other in ("trajectory", "tasks"):
        if other in data:
            raise ScenarioError(f"cueing: the washout's pose task is the scenario's task "
                                f"stack; remove [{other}]")
    allowed = [*CUEING_KEYS, *cue.CHANNELS, "plan"]
    vals, channels, plan = {}, {}, None
    for k, v in spec.items():
        if k == "plan":
            plan = _plan_table(v)
        elif k in cue.CHANNELS:
            if not isinstance(v, dict):
                raise ScenarioError(f"cueing.{k}: expected a table, got {type(v).__name__}")
            keys = cue.channel_keys(k)
            for key in v:
                if key not in keys:
                    raise ScenarioError(f"cueing.{k}.{key}: unknown key (allowed: "
                                        f"{', '.join(keys)})")
            channels[k] = {key: scenario_value(x, "num", f"cueing.{k}.{key}")
                           for key, x in v.items()}
        elif k in CUEING_KEYS:
            vals[k] = scenario_value(v, CUEING_KEYS[k], f"cueing.{k}")
        else:
            raise ScenarioError(f"cueing.{k}: unknown key (allowed: {', '.join(allowed)})")
    if "log" not in vals:
        raise ScenarioError(f"cueing.log: missing (a vehicle log: a CSV file, or "
                            f"{' or '.join(cue.SHIPPED_LOGS)})")
    geometry = geometry_of(geometry_spec, base)
    preset = vals.get("preset", geometry.name)
    if preset not in cue.PRESETS:
        said = f"{preset!r}" if "preset" in vals else f"missing, and none for the rig {preset!r}"
        raise ScenarioError(f"cueing.preset: {said} (presets: {', '.join(cue.PRESETS)})")
    try:
        params = cue.washout_parameters_of(preset, channels)
    except ValueError as exc:
        raise ScenarioError(f"cueing.{exc}") from None
    path = cue.log_path(vals["log"], base)
    if not path.is_file():
        raise ScenarioError(f"cueing.log: no such file {str(path)!r} (or a shipped log: "
                            f"{', '.join(cue.SHIPPED_LOGS)})")
    method = vals.get("method", "predictive")
    if method not in cue.METHODS:
        raise ScenarioError(f"cueing.method: expected one of {', '.join(cue.METHODS)}, got "
                            f"{method!r}")
    if plan is not None and method != "predictive":
        raise ScenarioError("cueing.plan: a plan is the predictive method's, not the "
                            "classical washout's; remove [cueing.plan] or method")
    if method == "predictive":
        for name, given in channels.items():
            unused = sorted(set(given) - set(cue.PLANNED_KEEPS.get(name, ())))
            if unused:
                raise ScenarioError(
                    f"cueing.{name}.{unused[0]}: the predictive method plans surge, sway and "
                    f"the tilt itself ([cueing.plan]; of [cueing.tilt] it keeps max_deg and "
                    f"rate_limit_deg); set method = \"classical\" for the washout's")
    try:
        chosen = cue.plan_of(plan, geometry) if method == "predictive" else None
    except ValueError as exc:
        raise ScenarioError(f"cueing.{exc}") from None
    try:
        motion = VehicleMotion.from_csv(path)
        settings = cue.CueSettings(params, vals.get("head", (0.0, 0.0, 0.0)),
                                   vals.get("gain", 20.0), vals.get("rotation_gain"),
                                   method, chosen)
        task = cue.cue_task(geometry, motion, settings, rate)
    except ValueError as exc:
        raise ScenarioError(f"cueing.log: {exc}") from None
    return (task,), cast(Trajectory, task.path), motion.duration  # cue_task's PoseSamples


def scenario_kwargs(data: dict, source: str = "", base: Path | None = None) -> dict[str, Any]:
    """The keyword arguments of :class:`~stewart_dnn.scenario.Scenario` from the parsed
    tables of a file (see the package doc), each key checked; ``base``: the folder files
    named in it are relative to."""
    if not isinstance(data, dict):
        raise ScenarioError(f"expected a table of keys, got {type(data).__name__}")
    top = [*SCHEMA[""], *[k for k in SCHEMA if k], "trajectory", "faults", "tasks", "cueing"]
    for key in data:
        if key not in top:
            raise ScenarioError(f"{key}: unknown key (allowed: {', '.join(top)})")
    vals: dict[str, dict[str, Any]] = {}
    for section, keys in SCHEMA.items():
        table = data if section == "" else data.get(section, {})
        if not isinstance(table, dict):
            raise ScenarioError(f"{section}: expected a table")
        out = {}
        for k, v in table.items():
            full = k if section == "" else f"{section}.{k}"
            if section == "" and (k in SCHEMA or k in ("trajectory", "faults", "tasks",
                                                        "cueing")):
                continue
            if k not in keys:
                raise ScenarioError(f"{full}: unknown key (allowed: {', '.join(keys)})")
            out[k] = scenario_value(v, keys[k], full)
        vals[section] = out
    tasks: tuple[Task, ...] = ()
    log_duration = None
    if "cueing" in data:  # the washout's pose task, at the run's rate (Scenario's default)
        tasks, traj, log_duration = cueing_stack(data, vals["geometry"],
                                                 vals["run"].get("rate", 1000.0), base)
    elif "tasks" in data and "trajectory" not in data:
        tasks = task_stack(data["tasks"], None, base)
        paths = (getattr(t, "path", None) for t in tasks)
        first = next((q for q in paths if isinstance(q, Trajectory)), None)
        if first is None:
            raise ScenarioError("trajectory: missing table (and no task has a path)")
        traj = first
    else:
        if "trajectory" not in data or not isinstance(data["trajectory"], dict):
            raise ScenarioError("trajectory: missing table (with type = "
                                "circle|infinity|square)")
        traj = trajectory_of(data["trajectory"], "trajectory")
        if "tasks" in data:
            tasks = task_stack(data["tasks"], traj, base)
    faults = fault_tuple(data.get("faults", []))
    geometry = geometry_of(vals["geometry"], base)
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
        L1=weight_matrix(ctrl.get("L1"), "controller.L1"),
        L2=weight_matrix(ctrl.get("L2"), "controller.L2"),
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
    for k in ("mode", "solver", "duration", "rate", "budget_s"):
        if k in run:
            kw[k] = run[k]
    if log_duration is not None and "duration" not in run:
        kw["duration"] = log_duration  # a [cueing] run: the whole log
    for src, dst in (("gain", "sampled_gain"), ("tol", "tol"), ("max_iter", "max_iter"),
                     ("polish", "polish")):
        if src in smp:
            kw[dst] = smp[src]
    return kw


def geometry_of(spec: dict, base: Path | None) -> Geometry:
    """The ``[geometry]`` table as a geometry: a preset, a file (relative to ``base``) or
    the attachment points themselves."""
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
