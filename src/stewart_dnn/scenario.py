"""Scenario: everything one run needs, loaded from a TOML file and checked before any computation.

The paper's three experiments ship as ``circle.toml``, ``infinity.toml`` and ``square.toml``
in :mod:`stewart_dnn.scenarios`, with the paper's wording beside every value that had to be
interpreted. ``Scenario.load("circle")`` loads a shipped one; ``Scenario.load("my.toml")`` a
file. File layout (every key optional unless marked)::

    name = "circle"
    description = "..."
    [geometry]    preset = "paper" | file = "g.toml" | base_points = [...], platform_points = [...]
    [trajectory]  type = "circle" | "infinity" | "square"  (required), and its parameters
    [controller]  eta, eps, gain, L1, L2 (6 numbers: a diagonal, or 6×6)
    [run]         mode = "continuous" | "sampled", solver, duration, rate
    [sampled]     gain, tol, max_iter, polish  (used when the run is sampled)
    [initial]     position (default: p_d(0)), euler_deg (paper convention, default 0)
    [plant]       kind = "kinematic" | "mujoco", and the MuJoCo plant's options (payload_mass,
                  leg_mass, timestep, servo_gain, ...; used when kind = "mujoco")
    [paper]       max_error_m, quote            (the paper's reported result, for the report)
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .errors import KinematicsError, ScenarioError
from .geometry import Geometry
from .kinematics import leg_lengths
from .limits import LegSpeedLimit
from .plants import PLANTS
from .plants.mujoco import MUJOCO_DEFAULTS, mujoco_options
from .pose import Pose
from .solvers import METHODS
from .trajectories import Circle, Infinity, Square, Trajectory

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Scenario", "ScenarioError", "PAPER_SCENARIOS", "MODES"]

PAPER_SCENARIOS = ("circle", "infinity", "square")
MODES = ("continuous", "sampled")


_TRAJ_KEYS = {
    "circle": {"center": "vec3", "radius": "pos", "tilt_deg": "num", "period": "pos"},
    "infinity": {"center": "vec3", "a": "pos", "tilt_deg": "num", "period": "pos"},
    "square": {"center": "vec3", "side": "pos", "tilt_deg": "num", "edge_time": "pos"},
}
_SCHEMA: dict[str, dict[str, str]] = {
    "": {"name": "str", "description": "str"},
    "geometry": {"preset": "str", "file": "str", "name": "str", "base_points": "any",
                 "platform_points": "any", "stroke": "any", "home_height": "pos"},
    "controller": {"eta": "pos", "eps": "pos", "gain": "nonneg", "L1": "any", "L2": "any"},
    "run": {"mode": "str", "solver": "str", "duration": "pos", "rate": "pos"},
    "sampled": {"gain": "nonneg", "tol": "pos", "max_iter": "int", "polish": "bool"},
    "initial": {"position": "vec3", "euler_deg": "vec3"},
    "paper": {"max_error_m": "pos", "quote": "str"},
    "plant": {"kind": "str", "payload_mass": "pos", "leg_mass": "pos", "timestep": "pos",
              "servo_gain": "nonneg", "joint_damping": "nonneg", "constraint_timeconst": "pos",
              "constraint_dampratio": "pos", "gravity": "nonneg", "integrator": "str"},
}
assert set(_SCHEMA["plant"]) == {"kind", *MUJOCO_DEFAULTS}


def _check_value(value: Any, kind: str, key: str) -> Any:
    if kind == "any":
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ScenarioError(f"{key}: expected a string, got {type(value).__name__}")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise ScenarioError(f"{key}: expected true or false, got {value!r}")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ScenarioError(f"{key}: expected a positive integer, got {value!r}")
        return value
    if kind == "vec3":
        if (not isinstance(value, list) or len(value) != 3
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                           for v in value)):
            raise ScenarioError(f"{key}: expected a list of 3 numbers, got {value!r}")
        arr = np.array(value, dtype=np.float64)
        if not np.all(np.isfinite(arr)):
            raise ScenarioError(f"{key}: contains a non-finite number")
        return arr
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{key}: expected a number, got {type(value).__name__} {value!r}")
    v = float(value)
    if not np.isfinite(v):
        raise ScenarioError(f"{key}: expected a finite number, got {value!r}")
    if kind == "pos" and v <= 0:
        raise ScenarioError(f"{key}: expected a positive number, got {value!r}")
    if kind == "nonneg" and v < 0:
        raise ScenarioError(f"{key}: expected a non-negative number, got {value!r}")
    return v


def _weight(value: Any, key: str) -> np.ndarray | None:
    if value is None:
        return None
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ScenarioError(f"{key}: expected 6 numbers or a 6×6 matrix") from None
    if arr.shape == (6,):
        arr = np.diag(arr)
    if arr.shape != (6, 6) or not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{key}: expected 6 finite numbers or a 6×6 matrix")
    if np.max(np.abs(arr - arr.T)) > 1e-12 or np.min(np.linalg.eigvalsh(arr)) <= 0:
        raise ScenarioError(f"{key}: weight matrix is not symmetric positive definite")
    return arr


def _trajectory(spec: dict, key: str) -> Trajectory:
    kind = spec.get("type")
    if kind not in _TRAJ_KEYS:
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
    return {"circle": Circle, "infinity": Infinity, "square": Square}[kind](**vals)


@dataclass(frozen=True, eq=False)
class Scenario:
    """One run's full description. Build with :meth:`load` or directly; see the module doc."""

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
    initial_pose: Pose | None = None
    L1: np.ndarray | None = None
    L2: np.ndarray | None = None
    description: str = ""
    paper_max_error_m: float | None = None
    paper_quote: str = ""
    source: str = ""
    plant: str = "kinematic"
    plant_options: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ScenarioError(f"run.mode: expected one of {', '.join(MODES)}, got {self.mode!r}")
        if self.solver not in METHODS:
            raise ScenarioError(
                f"run.solver: expected one of {', '.join(METHODS)}, got {self.solver!r}")
        for key, kind in (("eta", "pos"), ("eps", "pos"), ("gain", "nonneg"),
                          ("duration", "pos"), ("rate", "pos"), ("sampled_gain", "nonneg"),
                          ("tol", "pos")):
            object.__setattr__(self, key, _check_value(getattr(self, key), kind, key))
        object.__setattr__(self, "max_iter", _check_value(self.max_iter, "int", "max_iter"))
        if self.initial_pose is None:
            p0, _ = self.trajectory(0.0)
            object.__setattr__(self, "initial_pose", Pose(p0, np.eye(3)))
        try:
            r0 = leg_lengths(self.geometry, self.initial_pose)
        except KinematicsError as exc:
            raise ScenarioError(f"initial: {exc}") from None
        if not self.geometry.within_stroke(r0):
            raise ScenarioError(
                f"initial: the initial pose puts leg lengths {np.round(r0, 4).tolist()} "
                f"outside the stroke {self.geometry.stroke}")
        if self.plant not in PLANTS:
            raise ScenarioError(
                f"plant.kind: expected one of {', '.join(PLANTS)}, got {self.plant!r}")
        if not isinstance(self.plant_options, dict):
            raise ScenarioError("plant: the options must be a table of MuJoCo plant options")
        try:
            mujoco_options(self.plant_options)
        except ValueError as exc:
            raise ScenarioError(f"plant.{exc}") from None
        if self.plant == "mujoco" and self.mode == "continuous":
            raise ScenarioError("plant.kind: the MuJoCo plant runs only in sampled mode "
                                "(run.mode = \"sampled\")")
        if self.rate * self.duration < 1:
            raise ScenarioError("run.rate: fewer than one tick in the run's duration")

    @property
    def limits(self) -> list[LegSpeedLimit]:
        """``|τ| ≤ η``: ``B = [I6; −I6]``, ``b = η 1₁₂`` (Sec. VII-B)."""
        return [LegSpeedLimit(self.eta)]

    def with_overrides(self, **overrides: Any) -> Scenario:
        """A copy with some fields replaced; ``None`` values are ignored; unknown names fail."""
        fields = {f.name for f in dataclasses.fields(self)}
        clean = {k: v for k, v in overrides.items() if v is not None}
        for k in clean:
            if k not in fields:
                raise ScenarioError(f"{k}: not a scenario setting")
        return dataclasses.replace(self, **clean) if clean else self

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, name_or_path: str | Path) -> Scenario:
        """A shipped scenario by name (``"circle"``, ``"infinity"``, ``"square"``) or a file."""
        s = str(name_or_path)
        if s in PAPER_SCENARIOS:
            text = resources.files("stewart_dnn.scenarios").joinpath(f"{s}.toml").read_text()
            return cls.from_toml(text, source=f"{s}.toml")
        path = Path(s)
        if not path.exists():
            raise ScenarioError(
                f"{s}: no such scenario file (shipped: {', '.join(PAPER_SCENARIOS)})")
        return cls.from_toml(path.read_text(), source=str(path), base=path.parent)

    @classmethod
    def from_toml(cls, text: str, source: str = "<string>", base: Path | None = None) -> Scenario:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{source}: not valid TOML ({exc})") from None
        try:
            return cls.from_dict(data, source=source, base=base)
        except ScenarioError as exc:
            raise ScenarioError(f"{source}: {exc}") from None
        except ValueError as exc:  # from Geometry, Pose, trajectories: already name the key
            raise ScenarioError(f"{source}: {exc}") from None

    @classmethod
    def from_dict(cls, data: dict, source: str = "", base: Path | None = None) -> Scenario:
        top = [*_SCHEMA[""], *[k for k in _SCHEMA if k], "trajectory"]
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
                if section == "" and (k in _SCHEMA or k == "trajectory"):
                    continue
                if k not in keys:
                    raise ScenarioError(f"{full}: unknown key (allowed: {', '.join(keys)})")
                out[k] = _check_value(v, keys[k], full)
            vals[section] = out
        if "trajectory" not in data or not isinstance(data["trajectory"], dict):
            raise ScenarioError("trajectory: missing table (with type = circle|infinity|square)")
        traj = _trajectory(data["trajectory"], "trajectory")
        geometry = _geometry(vals["geometry"], base)
        ctrl, run, smp, init, paper, plant = (vals[k] for k in (
            "controller", "run", "sampled", "initial", "paper", "plant"))
        if "eta" not in ctrl:
            raise ScenarioError("controller.eta: missing (the leg-speed bound, m/s)")
        initial = None
        if init:
            p0 = init.get("position", traj(0.0)[0])
            initial = Pose.from_euler(init.get("euler_deg", np.zeros(3)), position=p0,
                                      degrees=True)
        kw: dict[str, Any] = dict(
            name=vals[""].get("name", Path(source).stem if source else "scenario"),
            description=vals[""].get("description", ""),
            geometry=geometry, trajectory=traj, eta=ctrl["eta"],
            L1=_weight(ctrl.get("L1"), "controller.L1"),
            L2=_weight(ctrl.get("L2"), "controller.L2"),
            initial_pose=initial, source=source,
            paper_max_error_m=paper.get("max_error_m"), paper_quote=paper.get("quote", ""),
            plant=plant.get("kind", "kinematic"),
            plant_options={k: v for k, v in plant.items() if k != "kind"},
        )
        for src, dst in (("eps", "eps"), ("gain", "gain")):
            if src in ctrl:
                kw[dst] = ctrl[src]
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
    if not spec or spec.get("preset") == "paper":
        extra = set(spec) - {"preset"}
        if extra:
            raise ScenarioError(f"geometry.{sorted(extra)[0]}: not allowed with preset")
        return Geometry.paper()
    if "preset" in spec:
        raise ScenarioError(f"geometry.preset: expected 'paper', got {spec['preset']!r}")
    if "file" in spec:
        path = Path(spec["file"])
        if base is not None and not path.is_absolute():
            path = base / path
        try:
            return Geometry.load(path)
        except OSError as exc:
            raise ScenarioError(f"geometry.file: cannot read {path} ({exc.strerror})") from None
    try:
        return Geometry.from_dict(spec, source="geometry")
    except ValueError as exc:
        msg = str(exc)
        raise ScenarioError(msg if msg.startswith("geometry") else f"geometry.{msg}") from None
