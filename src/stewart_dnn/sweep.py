"""Parameter sweeps on Dask: sweep files, cells, execution, the results table.

A sweep file (TOML, reference in ``docs/sweeps.md``) names a base scenario, fixed overrides
(``[set]``) and axes (``[axes]``); the axes are combined (``product`` or ``zip``) into cells.
Every cell is checked before any work starts (:func:`load_spec`, :meth:`SweepSpec.cells`),
gets a stable id from its parameters (a hash of the base scenario's text, ``[set]`` and the
cell's axis values) and, for Monte Carlo axes, a seed derived from the sweep's seed and the
sample index. :func:`run_sweep` sends chunks of cells to a ``dask.distributed`` cluster (a
``LocalCluster`` unless given a scheduler address), writes one parquet file per finished
chunk to ``OUT/parts/`` as results arrive, and at the end one table, ``results.parquet`` and
``results.csv``, plus ``summary.md`` and figures. ``--resume`` reads the parts and skips the
cells they hold; a task on a lost worker is recomputed by Dask and rows are de-duplicated by
``cell_id``, so no cell is lost or counted twice. :func:`load` reads the table back.

Needs the ``sweep`` extra (``dask[distributed]``, ``pandas``, ``pyarrow``); parsing and
validating sweep files does not.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import inspect
import itertools
import json
import logging
import math
import os
import sys
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import StewartDnnError
from .geometry import Geometry
from .pose import Pose
from .scenario import PAPER_SCENARIOS, Scenario
from .trajectories import Circle, Infinity, Square, Trajectory

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["SweepError", "SweepSpec", "Cell", "Axis", "SHIPPED", "load_spec", "parse_spec",
           "run_sweep", "load", "run_chunk", "require_extra", "ProgressBar", "feasible",
           "frontier", "path_bound", "path_speed", "lap_time", "write_summary"]

SHIPPED = ("feasibility", "gains", "tolerance")
EXTRA = "pip install 'stewart-dnn[sweep]'"
PERTURB = "geometry.perturb"
SAMPLE_COLUMN = "geometry.perturb.sample"
# Scenario fields that are not single values (or are labels); swept through dotted keys.
_NOT_SWEEPABLE = {"name", "geometry", "trajectory", "initial_pose", "L1", "L2", "description",
                  "paper_max_error_m", "paper_quote", "source", "plant_options"}
# Settings that are not Scenario fields.
_PSEUDO = {"laps": "pos", "compare_exact": "bool"}
_TOP_KEYS = ("name", "description", "base", "combine", "metrics", "feasible_error_m", "set",
             "axes")
_LAP_SAMPLES = 2001
# Cell-ticks of a chunk up to which the batch engine keeps series (about 0.5 kB per
# cell-tick), so clipped ticks can be checked without running the cell again.
SERIES_BUDGET = 200_000
LP_CHECKS = 200  # clipped ticks checked by an LP per cell at most (largest clips first)
FEASIBLE_ERROR_M = 1e-3  # m: default tracking-error bound of a feasible run (see feasible())


class SweepError(StewartDnnError, ValueError):
    """A sweep file, setting or output directory that cannot be used; names the key."""


def require_extra() -> None:
    """Raise :class:`SweepError` naming the ``sweep`` extra when its packages are missing."""
    missing = []
    for mod in ("distributed", "pandas", "pyarrow"):
        try:
            __import__(mod)
        except ImportError:
            missing.append(mod)
    if missing:
        raise SweepError(f"stewart-dnn sweep needs the 'sweep' extra ({EXTRA}); "
                         f"missing: {', '.join(missing)}")


# ====================================================================== settings and values
def _field_kinds() -> dict[str, str]:
    """Sweepable Scenario fields and the kind of value each takes (from its default)."""
    kinds = {}
    for f in dataclasses.fields(Scenario):
        if f.name in _NOT_SWEEPABLE:
            continue
        d = f.default
        kinds[f.name] = ("bool" if isinstance(d, bool) else "int" if isinstance(d, int)
                         else "num" if isinstance(d, float) or f.name == "eta"
                         else "str" if isinstance(d, str) else "any")
    return kinds


def _plant_option_kinds() -> dict[str, str]:
    """The options of the MuJoCo plant (``plant.<option>`` settings) and their kinds."""
    try:
        from .plants.mujoco import MUJOCO_DEFAULTS
    except ImportError:  # pragma: no cover - an install without the MuJoCo plant
        return {}
    return {k: "str" if isinstance(v, str) else "num" for k, v in MUJOCO_DEFAULTS.items()}


def _traj_params(traj: Trajectory) -> dict[str, float]:
    """The numeric constructor parameters of a trajectory, read back from its attributes."""
    out = {}
    for name in list(inspect.signature(type(traj).__init__).parameters)[1:]:
        v = getattr(traj, name, None)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            out[name] = float(v)
    return out


def _rebuild_trajectory(traj: Trajectory, changes: dict[str, float]) -> Trajectory:
    params = list(inspect.signature(type(traj).__init__).parameters)[1:]
    kw = {p: getattr(traj, p) for p in params}
    kw.update(changes)
    return type(traj)(**kw)


def lap_time(traj: Trajectory) -> float | None:
    """One lap of a closed path (s): the period, or four edges of a square; else ``None``."""
    if isinstance(traj, (Circle, Infinity)):
        return float(traj.period)
    if isinstance(traj, Square):
        return 4.0 * float(traj.edge_time)
    return None


def path_speed(traj: Trajectory) -> float:
    """Mean speed along one lap (m/s): the lap's length over its time; nan if no lap."""
    T = lap_time(traj)
    if T is None:
        return float("nan")
    p = traj.position(np.linspace(0.0, T, _LAP_SAMPLES))
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)) / T)


def _type_name(v: Any) -> str:
    return f"{type(v).__name__} {v!r}"


def _check(value: Any, kind: str, where: str) -> Any:
    """A TOML value checked against a setting kind; numbers come back as Python floats."""
    if kind == "any":
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise SweepError(f"{where}: expected true or false, got {_type_name(value)}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise SweepError(f"{where}: expected a string, got {_type_name(value)}")
        return value
    if kind == "int":
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise SweepError(f"{where}: expected an integer, got {_type_name(value)}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SweepError(f"{where}: expected a number, got {_type_name(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise SweepError(f"{where}: expected a finite number, got {value!r}")
    if kind == "pos" and v <= 0:
        raise SweepError(f"{where}: expected a positive number, got {value!r}")
    return v


@dataclass(frozen=True)
class Axis:
    """One axis: its key as in the file and its values (Monte Carlo: ``(σ, sample, seed)``)."""

    key: str
    values: tuple
    spec: Any = None  # the file's value, for the summary

    @property
    def monte_carlo(self) -> bool:
        return self.key == PERTURB

    @property
    def columns(self) -> tuple[str, ...]:
        return (PERTURB, SAMPLE_COLUMN) if self.monte_carlo else (self.key,)

    def __len__(self) -> int:
        return len(self.values)


def _sample_seed(seed: int, sample: int) -> int:
    """A 63-bit seed for Monte Carlo sample ``sample`` of a sweep seeded ``seed`` (stable:
    NumPy's SeedSequence and PCG64 keep their streams across versions)."""
    return int(np.random.SeedSequence([seed, sample]).generate_state(1, np.uint64)[0] >> 1)


def _perturb_axis(value: Any, where: str) -> tuple:
    if not isinstance(value, dict):
        raise SweepError(f"{where}: expected a table {{normal = σ, n = N, seed = s}}")
    for k in value:
        if k not in ("normal", "n", "seed"):
            raise SweepError(f"{where}.{k}: unknown key (allowed: normal, n, seed)")
    if "normal" not in value or "n" not in value:
        raise SweepError(f"{where}: needs normal (σ, m) and n (number of samples)")
    sig = value["normal"]
    sigmas = sig if isinstance(sig, list) else [sig]
    if not sigmas:
        raise SweepError(f"{where}.normal: empty list (an axis needs at least one value)")
    sigmas = [_check(s, "num", f"{where}.normal") for s in sigmas]
    if any(s < 0 for s in sigmas):
        raise SweepError(f"{where}.normal: expected σ ≥ 0 (m), got {sig!r}")
    n = _check(value["n"], "int", f"{where}.n")
    seed = _check(value.get("seed", 0), "int", f"{where}.seed")
    if n < 1:
        raise SweepError(f"{where}.n: expected at least 1 sample, got {n}")
    if seed < 0:
        raise SweepError(f"{where}.seed: expected a non-negative integer, got {seed}")
    return tuple((s, i, _sample_seed(seed, i)) for s in sigmas for i in range(n))


def _axis_values(value: Any, kind: str, where: str) -> tuple:
    if isinstance(value, list):
        if not value:
            raise SweepError(f"{where}: empty list (an axis needs at least one value)")
        return tuple(_check(v, kind, f"{where}[{i}]") for i, v in enumerate(value))
    if isinstance(value, dict) and kind in ("num", "pos", "int"):
        keys = set(value)
        if "logspace" in keys:
            allowed, rng = {"logspace", "num"}, value["logspace"]
            if not (isinstance(rng, list) and len(rng) == 2):
                raise SweepError(f"{where}.logspace: expected [start, stop] exponents (base 10)")
            lo, hi = (_check(v, "num", f"{where}.logspace") for v in rng)
        else:
            allowed = {"from", "to", "num"}
            for k in ("from", "to"):
                if k not in value:
                    raise SweepError(f"{where}: a range needs from, to and num (missing {k})")
            lo, hi = (_check(value[k], "num", f"{where}.{k}") for k in ("from", "to"))
        for k in sorted(keys - allowed):
            raise SweepError(f"{where}.{k}: unknown key (allowed: {', '.join(sorted(allowed))})")
        if "num" not in value:
            raise SweepError(f"{where}.num: missing (the number of values)")
        num = _check(value["num"], "int", f"{where}.num")
        if num < 1:
            raise SweepError(f"{where}.num: expected at least 1, got {num}")
        vals = np.linspace(lo, hi, num)
        if "logspace" in keys:
            vals = 10.0 ** vals
        return tuple(_check(float(v), kind, where) for v in vals)
    raise SweepError(f"{where}: expected a list of values"
                     + (" or a table {from, to, num} / {logspace = [a, b], num}"
                        if kind in ("num", "pos", "int") else "") + f", got {_type_name(value)}")


def _flatten(table: dict, where: str) -> dict:
    """``trajectory.period`` written unquoted in TOML is a nested table; flatten it."""
    out = {}
    for k, v in table.items():
        if k in ("trajectory", "geometry", "plant") and isinstance(v, dict):
            for k2, v2 in v.items():
                out[f"{k}.{k2}"] = v2
        else:
            out[k] = v
    return out


# ====================================================================== spec and cells
@dataclass(frozen=True)
class Cell:
    """One cell: its stable id, axis values (one column each), seed and scenario.

    ``status`` is ``"pending"`` for a runnable cell, or ``"invalid"`` when a Monte Carlo
    sample makes a scenario that cannot run (``message`` says why; it becomes a row)."""

    index: int
    cell_id: str
    params: dict
    settings: dict
    seed: int | None
    scenario: Scenario | None
    compare_exact: bool
    status: str = "pending"
    message: str = ""


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, checked sweep file. :meth:`cells` expands (and checks) every cell."""

    name: str
    base: str
    base_scenario: Scenario
    base_text: str
    combine: str
    set: dict
    axes: tuple[Axis, ...]
    metrics: tuple[str, ...] = ("max_error_m",)
    feasible_error_m: float = FEASIBLE_ERROR_M
    description: str = ""
    source: str = ""
    text: str = ""
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def columns(self) -> list[str]:
        return [c for ax in self.axes for c in ax.columns]

    @property
    def size(self) -> int:
        if self.combine == "zip":
            return len(self.axes[0])
        return math.prod(len(ax) for ax in self.axes)

    def cells(self) -> list[Cell]:
        """Every cell, checked; a :class:`SweepError` naming the key and the cell if one
        makes a bad scenario (Monte Carlo samples that do become ``"invalid"`` cells)."""
        if "cells" not in self._cache:
            self._cache["cells"] = self._expand()
        return self._cache["cells"]

    def _expand(self) -> list[Cell]:
        combos = (zip(*(ax.values for ax in self.axes), strict=True) if self.combine == "zip"
                  else itertools.product(*(ax.values for ax in self.axes)))
        base_hash = hashlib.sha256(self.base_text.encode()).hexdigest()
        set_canon = _canonical(self.set)
        cells = []
        for index, combo in enumerate(combos):
            settings = dict(self.set)
            params: dict[str, Any] = {}
            seed = None
            for ax, v in zip(self.axes, combo, strict=True):
                settings[ax.key] = v
                if ax.monte_carlo:
                    params[PERTURB], params[SAMPLE_COLUMN], seed = v
                else:
                    params[ax.key] = v
            canon = json.dumps({"base": base_hash, "set": set_canon, "cell": _canonical(params),
                                **({"seed": seed} if seed is not None else {})},
                               sort_keys=True, separators=(",", ":"))
            cell_id = hashlib.sha256(canon.encode()).hexdigest()[:16]
            where = "cell " + ", ".join(f"{k} = {v!r}" for k, v in params.items())
            status, message, sc = "pending", "", None
            try:
                sc = _build(self.base_scenario, settings)
            except (StewartDnnError, ValueError) as exc:
                if seed is None or self._valid_without_perturb(settings):
                    if seed is None:
                        raise SweepError(f"{self.source}: {where}: {exc}") from None
                    status, message = "invalid", f"{type(exc).__name__}: {exc}"
                else:
                    raise SweepError(f"{self.source}: {where}: {exc}") from None
            cells.append(Cell(index, cell_id, params, settings, seed, sc,
                              bool(settings.get("compare_exact", False)), status, message))
        ids = [c.cell_id for c in cells]
        if len(set(ids)) != len(ids):
            raise SweepError(f"{self.source}: axes: two cells have the same parameters "
                             "(repeated values in an axis)")
        return cells

    def _valid_without_perturb(self, settings: dict) -> bool:
        s = {k: v for k, v in settings.items() if k != PERTURB}
        try:
            _build(self.base_scenario, s)
        except (StewartDnnError, ValueError):
            return False
        return True


def _canonical(d: dict) -> dict:
    return {k: (float(v) if isinstance(v, float) else v) for k, v in sorted(d.items())}


def _setting_kind(key: str, base: Scenario, where: str) -> str:
    kinds = _field_kinds()
    if key in kinds:
        return kinds[key]
    if key in _PSEUDO:
        return _PSEUDO[key]
    if key.startswith("trajectory."):
        param = key.split(".", 1)[1]
        allowed = _traj_params(base.trajectory)
        if param not in allowed:
            kind = type(base.trajectory).__name__.lower()
            raise SweepError(
                f"{where}: a {kind} trajectory has no numeric parameter {param!r} "
                f"(sweepable: {', '.join(f'trajectory.{p}' for p in allowed) or 'none'})")
        return "num"
    if key == PERTURB:
        return "perturb"
    if key.startswith("plant.") and "plant_options" in {f.name for f in
                                                        dataclasses.fields(Scenario)}:
        opts = _plant_option_kinds()
        opt = key.split(".", 1)[1]
        if opt not in opts:
            raise SweepError(f"{where}: not a plant option (sweepable: "
                             f"{', '.join(f'plant.{o}' for o in opts)})")
        return opts[opt]
    names = [*kinds, *_PSEUDO, "trajectory.<parameter>", "plant.<option>", PERTURB]
    raise SweepError(f"{where}: unknown setting (sweepable: {', '.join(names)})")


def _resolve_base(base: Any, spec_dir: Path | None) -> tuple[str, Scenario, str]:
    if not isinstance(base, str):
        raise SweepError(f"base: expected a scenario name or file, got {_type_name(base)}")
    if base in PAPER_SCENARIOS:
        text = resources.files("stewart_dnn.scenarios").joinpath(f"{base}.toml").read_text()
        return base, Scenario.load(base), text
    path = Path(base)
    if not path.is_absolute() and spec_dir is not None:
        path = spec_dir / path
    if not path.exists():
        raise SweepError(f"base: {base!r} is neither a shipped scenario "
                         f"({', '.join(PAPER_SCENARIOS)}) nor a file")
    return base, Scenario.load(path), path.read_text()


def parse_spec(data: dict, source: str = "<sweep>", spec_dir: Path | None = None,
               text: str = "") -> SweepSpec:
    """A :class:`SweepSpec` from the mapping of a sweep file; every key is checked."""
    for k in data:
        if k not in _TOP_KEYS:
            raise SweepError(f"{source}: {k}: unknown key (allowed: {', '.join(_TOP_KEYS)})")
    try:
        if "base" not in data:
            raise SweepError("base: missing (a shipped scenario name or a scenario file)")
        base, base_sc, base_text = _resolve_base(data["base"], spec_dir)
        combine = data.get("combine", "product")
        if combine not in ("product", "zip"):
            raise SweepError(f"combine: expected 'product' or 'zip', got {combine!r}")
        for k in ("name", "description"):
            if k in data and not isinstance(data[k], str):
                raise SweepError(f"{k}: expected a string, got {_type_name(data[k])}")
        metrics = data.get("metrics", ["max_error_m"])
        if isinstance(metrics, str):
            metrics = [metrics]
        if (not isinstance(metrics, list) or not metrics
                or not all(isinstance(m, str) for m in metrics)):
            raise SweepError("metrics: expected a non-empty list of metric names")
        fe = _check(data.get("feasible_error_m", FEASIBLE_ERROR_M), "pos", "feasible_error_m")
        for k in ("set", "axes"):
            if not isinstance(data.get(k, {}), dict):
                raise SweepError(f"{k}: expected a table")
        fixed = {}
        for key, value in _flatten(data.get("set", {}), "set").items():
            where = f"set.{key}"
            kind = _setting_kind(key, base_sc, where)
            if kind == "perturb":
                raise SweepError(f"{where}: a Monte Carlo axis belongs in [axes]")
            fixed[key] = _check(value, kind, where)
        axes = []
        for key, value in _flatten(data.get("axes", {}), "axes").items():
            where = f"axes.{key}"
            kind = _setting_kind(key, base_sc, where)
            if key in fixed:
                raise SweepError(f"{where}: also in [set] (a setting is fixed or swept)")
            vals = (_perturb_axis(value, where) if kind == "perturb"
                    else _axis_values(value, kind, where))
            axes.append(Axis(key, vals, value))
        if not axes:
            raise SweepError("axes: no axes (a sweep needs at least one)")
        keys = set(fixed) | {ax.key for ax in axes}
        if "laps" in keys and "duration" in keys:
            raise SweepError("laps: give laps or duration, not both")
        if combine == "zip" and len({len(ax) for ax in axes}) > 1:
            lens = ", ".join(f"{ax.key} ({len(ax)})" for ax in axes)
            raise SweepError(f"combine: zip needs axes of equal length, got {lens}")
    except SweepError as exc:
        raise SweepError(f"{source}: {exc}") from None
    name = data.get("name") or (Path(source).stem if source else "sweep")
    return SweepSpec(name=name, base=base, base_scenario=base_sc, base_text=base_text,
                     combine=combine, set=fixed, axes=tuple(axes), metrics=tuple(metrics),
                     feasible_error_m=fe, description=data.get("description", ""),
                     source=source, text=text)


def load_spec(name_or_path: str | Path) -> SweepSpec:
    """A shipped sweep by name (``feasibility``, ``gains``, ``tolerance``) or a sweep file.

    Parses and checks the file and every cell (:meth:`SweepSpec.cells`): a bad file is a
    :class:`SweepError` naming the key before any work starts.
    """
    s = str(name_or_path)
    if s in SHIPPED:
        text = resources.files("stewart_dnn.sweeps").joinpath(f"{s}.toml").read_text()
        source, spec_dir = f"{s}.toml", None
    else:
        path = Path(s)
        if not path.is_file():
            raise SweepError(f"{s}: no such sweep file (shipped: {', '.join(SHIPPED)})")
        text, source, spec_dir = path.read_text(), str(path), path.parent
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{source}: not valid TOML ({exc})") from None
    spec = parse_spec(data, source=source, spec_dir=spec_dir, text=text)
    spec.cells()
    return spec


def _perturbed(g: Geometry, sigma: float, seed: int) -> Geometry:
    """``g`` with iid ``N(0, σ²)`` added to every coordinate of every attachment point."""
    z = np.random.default_rng(seed).standard_normal((2, 6, 3))
    return Geometry(g.base_points + sigma * z[0], g.platform_points + sigma * z[1],
                    stroke=g.stroke, name=f"{g.name}+N(0,{sigma:g}²)", home_height=g.home_height)


def _build(base: Scenario, settings: dict) -> Scenario:
    """The scenario of one cell: ``base`` with ``settings`` applied (checked by Scenario)."""
    fields: dict[str, Any] = {}
    traj_changes = {}
    plant_options = {}
    for key, value in settings.items():
        if key.startswith("trajectory."):
            traj_changes[key.split(".", 1)[1]] = value
        elif key.startswith("plant."):
            plant_options[key.split(".", 1)[1]] = value
        elif key == PERTURB:
            sigma, _, seed = value
            fields["geometry"] = _perturbed(base.geometry, sigma, seed)
        elif key not in _PSEUDO:
            fields[key] = value
    traj = base.trajectory
    if traj_changes:
        traj = _rebuild_trajectory(traj, traj_changes)
        fields["trajectory"] = traj
        p0 = base.trajectory(0.0)[0]
        default = Pose(p0, np.eye(3))
        ip = base.initial_pose
        if (np.array_equal(ip.position, default.position)
                and np.array_equal(ip.rotation, default.rotation)):
            fields["initial_pose"] = None  # follow the new path's first point
    if plant_options:
        fields["plant_options"] = {**base.plant_options, **plant_options}
    if "laps" in settings:
        T = lap_time(traj)
        if T is None:
            raise SweepError(f"laps: a {type(traj).__name__} has no lap time")
        fields["duration"] = settings["laps"] * T
    mode = fields.get("mode", base.mode)
    if "gain" in settings and mode == "sampled":
        raise SweepError("gain: a sampled run's feedback gain is sampled_gain "
                         "(gain is the continuous run's)")
    if "sampled_gain" in settings and mode == "continuous":
        raise SweepError("sampled_gain: has no effect in continuous mode (use gain)")
    if mode == "continuous" and fields.get("solver", base.solver) != "dnn":
        raise SweepError(f"solver: continuous mode integrates the network ODE; "
                         f"{fields.get('solver', base.solver)!r} has no dynamics")
    if "initial_pose" in fields and fields["initial_pose"] is None:
        sc = dataclasses.replace(base, **fields)
    else:
        sc = base.with_overrides(**fields)
    return sc


# ====================================================================== running cells
def _batch_engine() -> Callable | None:
    try:
        from .simulate import simulate_batch
    except ImportError:  # an engine without the batch runner: cells run one by one
        return None
    return simulate_batch


def _batchable(sc: Scenario, compare_exact: bool) -> bool:
    """Cells the batch engine runs: sampled, network solver, kinematic plant, no exact check."""
    return (sc.mode == "sampled" and sc.solver == "dnn" and not compare_exact
            and getattr(sc, "plant", "kinematic") == "kinematic")


def _batch_key(cell: Cell) -> tuple:
    sc = cell.scenario
    return (_batchable(sc, cell.compare_exact), sc.mode, sc.solver, sc.rate, sc.duration,
            cell.compare_exact)


def _row(cell_id: str, metrics: dict | None, status: str = "ok", message: str = "") -> dict:
    return {"cell_id": cell_id, "status": status, "message": message or "", **(metrics or {})}


def _lp_check(res, limit: int = LP_CHECKS) -> dict:
    """Check the QPs of a run's clipped ticks for feasibility with an LP (largest clip first).

    Only a tick whose command was clipped can have had an infeasible QP (elsewhere the
    network's answer met the bound). Each checked tick's QP is rebuilt from the recorded
    time and measured pose exactly as the controller built it, and
    :func:`~stewart_dnn.solvers.is_feasible` decides; the first infeasible one ends the
    check. Adds ``lp_checked_ticks`` and ``first_infeasible_t`` (s; nan if none found).
    """
    from .controller import Controller
    from .metrics import clip_floor
    from .solvers import is_feasible

    s, sc = res.series, res.scenario
    clip = np.asarray(s["clip"])
    idx = np.flatnonzero(clip > clip_floor(sc))
    order = idx[np.argsort(-clip[idx], kind="stable")][:limit]
    ctrl = Controller(sc.geometry, sc.trajectory, sc.limits, solver="pinv", gain=sc.gain,
                      L1=sc.L1, L2=sc.L2)
    first, checked = float("nan"), 0
    for i in order:
        checked += 1
        pose = Pose.from_euler(s["theta"][i], position=s["p"][i])
        if not is_feasible(ctrl.build_qp(float(s["t"][i]), pose)):
            first = float(s["t"][i])
            break
    return {"lp_checked_ticks": checked, "first_infeasible_t": first}


def _no_lp_check() -> dict:
    return {"lp_checked_ticks": 0, "first_infeasible_t": float("nan")}


@contextlib.contextmanager
def _numba_threads(n: int):
    """Numba's thread count for this thread, restored afterwards: one Dask worker thread
    runs one cell at a time, so its compiled loops take one core, not all of them."""
    try:
        import numba
    except ImportError:  # pragma: no cover - an engine without numba
        yield
        return
    before = numba.get_num_threads()
    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
    try:
        yield
    finally:
        numba.set_num_threads(before)


def run_chunk(items: Sequence[tuple[str, Scenario, bool]]) -> list[dict]:
    """Run a chunk of ``(cell_id, scenario, compare_exact)``: one row dict per cell.

    Pure and idempotent (Dask may run it twice when a worker is lost). A cell that fails
    at run time is a row with ``status = "failed"`` and the reason as ``message``. Sampled
    runs with clipped ticks get their clipped ticks checked by :func:`_lp_check`; a chunk
    of more than ``SERIES_BUDGET`` cell-ticks keeps no series in the batch engine, so its
    clipped cells are run once more with one.
    """
    with _numba_threads(1):
        return _run_chunk(items)


def _run_chunk(items: Sequence[tuple[str, Scenario, bool]]) -> list[dict]:
    from .simulate import simulate

    batch = _batch_engine()
    if batch is not None and items and all(_batchable(sc, ce) for _, sc, ce in items):
        ticks = sum(int(round(sc.duration * sc.rate)) + 1 for _, sc, _ in items)
        record = "series" if ticks <= SERIES_BUDGET else "metrics"
        try:
            results = batch([sc for _, sc, _ in items], threads=1, record=record)
        except Exception:  # noqa: BLE001 - the cells one by one say which one failed and why
            pass
        else:
            rows = []
            for (cid, sc, ce), r in zip(items, results, strict=True):
                extra = _no_lp_check()
                if r.status == "ok" and r.metrics.get("clipped_ticks", 0) > 0:
                    extra = _lp_check(r if r.series else simulate(sc, compare_exact=ce))
                rows.append(_row(cid, {**r.metrics, **extra}, r.status, r.message))
            return rows
    return [_run_single(cid, sc, ce) for cid, sc, ce in items]


def _run_single(cell_id: str, sc: Scenario, compare_exact: bool) -> dict:
    """One cell with :func:`simulate` (and the LP check of its clipped ticks): its row."""
    from .simulate import simulate

    try:
        res = simulate(sc, compare_exact=compare_exact)
        extra = _no_lp_check()
        if res.scenario.mode == "sampled" and res.metrics.get("clipped_ticks", 0) > 0:
            extra = _lp_check(res)
    except Exception as exc:  # noqa: BLE001 - any failure of one cell is that cell's row
        return _row(cell_id, None, "failed", f"{type(exc).__name__}: {exc}")
    return _row(cell_id, {**res.metrics, **extra})


def _warm() -> bool:
    """Compile (or load from numba's cache) everything a cell runs: one tiny run."""
    from .simulate import simulate

    sc = Scenario.load("circle").with_overrides(mode="sampled", duration=0.01)
    simulate(sc, compare_exact=False)
    batch = _batch_engine()
    if batch is not None:
        batch([sc], threads=1, record="metrics")
    return True


def _warm_workers(cl) -> None:
    """Warm every worker before any cell runs. One worker per host first, host after host,
    so each host's numba cache is written once; then the rest at once, loading it (several
    processes compiling into one cache at the same time is a known crash)."""
    try:
        workers = cl.scheduler_info(n_workers=-1)["workers"]  # all, not the first five
    except TypeError:  # distributed before 2025 lists all and has no n_workers
        workers = cl.scheduler_info()["workers"]
    hosts: dict[str, list[str]] = {}
    for addr, info in workers.items():
        hosts.setdefault(info.get("host", addr), []).append(addr)
    for addrs in hosts.values():
        cl.run(_warm, workers=addrs[:1])
    rest = [a for addrs in hosts.values() for a in addrs[1:]]
    if rest:
        cl.run(_warm, workers=rest)


def _metric_names(plants: set[str] = frozenset()) -> set[str]:
    """Every metric key a run can report (one tiny run in each mode and on each plant)."""
    from .simulate import simulate

    sc = Scenario.load("circle").with_overrides(duration=0.01)
    names = set(simulate(sc, mode="sampled", compare_exact=True).metrics)
    names |= set(simulate(sc, mode="continuous").metrics)
    for plant in sorted(set(plants) - {"kinematic"}):
        names |= set(simulate(sc.with_overrides(plant=plant), mode="sampled",
                              compare_exact=False).metrics)
    return names | {"path_speed_mps", "feasible", "lp_checked_ticks", "first_infeasible_t"}


def _chunks(cells: Sequence[Cell], size: int) -> list[list[Cell]]:
    """Chunks of at most ``size`` cells that the batch engine can run together."""
    groups: dict[tuple, list[Cell]] = {}
    for c in cells:
        groups.setdefault(_batch_key(c), []).append(c)
    return [g[i:i + size] for g in groups.values() for i in range(0, len(g), size)]


# ====================================================================== the results table
def _parts_dir(out: Path) -> Path:
    return out / "parts"


def _write_part(out: Path, name: str, rows: list[dict]) -> None:
    import pandas as pd

    d = _parts_dir(out)
    d.mkdir(parents=True, exist_ok=True)
    tmp = d / f".{name}.tmp"
    pd.DataFrame(rows).to_parquet(tmp, engine="pyarrow", index=False)
    os.replace(tmp, d / f"{name}.parquet")  # a part is either whole or absent


def _read_parts(out: Path) -> list[dict]:
    import pandas as pd

    rows = []
    for p in sorted(_parts_dir(out).glob("*.parquet")):
        rows += pd.read_parquet(p, engine="pyarrow").to_dict("records")
    return rows


def feasible(row: dict, max_error_m: float = FEASIBLE_ERROR_M) -> bool:
    """Whether a cell's run followed its path within its bounds.

    Feasible: the run finished (``status == "ok"``); no tick was relaxed (where the engine
    reports ``relaxed_ticks``); no clipped tick's QP was infeasible (``first_infeasible_t``
    is nan: :func:`_lp_check` found none — when η is below the smallest achievable max
    ``|τ|`` of a tick's QP, the network's answer leaves the box and is clipped, while a clip
    can also come from a network that ran out of its iteration budget next to an active
    bound, which the LP tells apart); and the tracking error after the transient stayed
    within ``max_error_m``.
    """
    if row.get("status") != "ok":
        return False
    relaxed = row.get("relaxed_ticks")
    if _is_number(relaxed) and math.isfinite(relaxed) and relaxed > 0:
        return False
    first = row.get("first_infeasible_t")
    if _is_number(first) and math.isfinite(first):
        return False
    err = row.get("max_error_after_transient_m")
    if not (_is_number(err) and math.isfinite(err)):
        err = row.get("max_error_m")
    return bool(_is_number(err) and math.isfinite(err) and err <= max_error_m)


def path_bound(geometry: Geometry, traj: Trajectory, n: int = 101) -> float:
    """The largest, over ``n`` points of one lap, smallest achievable max ``|τ|`` for the
    task ``α = ṗ_d`` at the pose ``(p_d, R = I)`` (one LP each, :func:`minimum_speed_bound`);
    the number behind errata 5. The runs' rotations differ from ``I``, so it is a reference,
    not the frontier."""
    from .qp import RedundancyQP
    from .solvers import minimum_speed_bound
    from .tasks import PositionTask

    T = lap_time(traj)
    if T is None:
        return float("nan")
    worst = 0.0
    for t in np.linspace(0.0, T, n):
        p, v = traj(t)
        qp = RedundancyQP.build(geometry, Pose(p, np.eye(3)), [PositionTask(v)])
        worst = max(worst, minimum_speed_bound(qp))
    return worst


def _table(spec: SweepSpec, rows: list[dict]) -> pd.DataFrame:
    """One row per cell of ``spec`` in cell order; rows de-duplicated by ``cell_id``."""
    import pandas as pd

    by_id: dict[str, dict] = {}
    for r in rows:
        by_id.setdefault(r["cell_id"], r)
    cols = spec.columns
    has_seed = any(ax.monte_carlo for ax in spec.axes)
    records, metric_cols = [], {}
    for c in spec.cells():
        r = by_id.get(c.cell_id)
        if r is None:
            continue
        rec = {**c.params, "cell_id": c.cell_id}
        if has_seed:
            rec["seed"] = c.seed
        rec["status"], rec["message"] = r["status"], r.get("message") or ""
        traj = c.scenario.trajectory if c.scenario is not None else spec.base_scenario.trajectory
        rec["path_speed_mps"] = path_speed(traj)
        rec["feasible"] = feasible(r, spec.feasible_error_m)
        for k, v in r.items():
            if k in ("cell_id", "status", "message"):
                continue
            if k in rec:  # a metric that repeats a setting (eta): keep one column if equal
                if _same(rec[k], v):
                    continue
                k = f"metric.{k}"
            metric_cols.setdefault(k, None)
            rec[k] = v
        records.append(rec)
    order = [*cols, "cell_id", *(["seed"] if has_seed else []), "status", "message",
             "path_speed_mps", "feasible", *metric_cols]
    df = pd.DataFrame.from_records(records, columns=order)
    for k in metric_cols:  # all-missing or mixed columns read back as object; make them numeric
        if df[k].dtype == object:
            conv = pd.to_numeric(df[k], errors="coerce")
            if conv.notna().sum() == df[k].notna().sum():
                df[k] = conv
    return df


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(a == b or (math.isnan(a) and math.isnan(b)))
    except TypeError:
        return False


def load(directory: str | Path) -> pd.DataFrame:
    """The results table of a sweep directory as a pandas DataFrame.

    ``results.parquet`` if the sweep finished; otherwise the rows saved so far in
    ``parts/`` (de-duplicated by ``cell_id``).
    """
    require_extra()
    import pandas as pd

    d = Path(directory)
    if (d / "results.parquet").exists():
        return pd.read_parquet(d / "results.parquet", engine="pyarrow")
    if _parts_dir(d).is_dir():
        df = pd.DataFrame.from_records(_read_parts(d))
        return df.drop_duplicates("cell_id", ignore_index=True) if len(df) else df
    raise SweepError(f"{d}: no results.parquet and no parts/ (not a sweep directory)")


# ====================================================================== progress
class ProgressBar:
    """``done / total`` cells, rate and time left, redrawn in place on a terminal (else one
    line per tenth)."""

    def __init__(self, label: str, stream: Any = None, width: int = 28) -> None:
        self.label, self.stream, self.width = label, stream or sys.stderr, width
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_tenth = -1

    def __call__(self, done: int, total: int, elapsed: float) -> None:
        frac = done / total if total else 1.0
        rate = done / elapsed if elapsed > 0 else 0.0
        left = (total - done) / rate if rate > 0 else float("nan")
        fill = int(round(self.width * frac))
        eta = f"{left:4.0f} s left" if math.isfinite(left) else "    ? s left"
        text = (f"{self.label}: [{'#' * fill}{'.' * (self.width - fill)}] {done}/{total} cells"
                f"  {rate:6.2f} cells/s  {eta}")
        if self.tty:
            end = "\n" if done >= total else ""
            print(f"\r{text}", end=end, file=self.stream, flush=True)
        elif int(10 * frac) > self._last_tenth:
            self._last_tenth = int(10 * frac)
            print(text, file=self.stream, flush=True)


# ====================================================================== driving a sweep
def _baseline(cells: Sequence[Cell], n: int) -> tuple[float | None, int]:
    """Cells per second of a plain in-process loop over ``simulate`` (plus the same LP check
    of clipped ticks that every cell gets) on ``n`` of ``cells``, spread evenly across the
    sweep so that cheap and costly corners are both in the sample."""
    if n <= 0 or not cells:
        return None, 0
    idx = np.unique(np.linspace(0, len(cells) - 1, min(n, len(cells))).round().astype(int))
    sample = [cells[i] for i in idx]
    t0 = time.perf_counter()
    for c in sample:
        _run_single(c.cell_id, c.scenario, c.compare_exact)
    return len(sample) / (time.perf_counter() - t0), len(sample)


@contextlib.contextmanager
def _client(client, scheduler: str | None, workers: int | None):
    """The given client, one connected to ``scheduler``, or a fresh LocalCluster's."""
    from distributed import Client, LocalCluster

    if client is not None:
        yield client, "given client"
        return
    address = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")
    if address:
        with Client(address) as c:
            yield c, address
        return
    n = workers or os.cpu_count() or 1
    # One thread per worker process: cells are CPU-bound Python (the GIL); no dashboard, so
    # several sweeps (or test runs) on one machine never clash over its port.
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as c:
        yield c, f"LocalCluster({n} workers)"


def run_sweep(
    spec: SweepSpec | str | Path,
    out: str | Path,
    *,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    chunk: int | None = None,
    resume: bool = False,
    baseline: int = 8,
    progress: Callable[[int, int, float], None] | None = None,
    figures: bool = True,
) -> dict:
    """Run every cell of ``spec`` on Dask and write the results table to ``out``.

    ``client``: an existing ``distributed.Client`` (left open); else ``scheduler`` (or
    ``DASK_SCHEDULER_ADDRESS``) is a running cluster's address; else a ``LocalCluster``
    with ``workers`` processes (default: one per core) is started and closed. ``chunk``:
    cells per task (default: about eight tasks per worker thread, at most 64). ``resume``:
    skip cells already saved in ``out/parts``. ``baseline``: how many cells to also run
    in a plain loop over ``simulate`` in this process, for the throughput comparison (0:
    none). ``progress(done, total, elapsed_s)`` is called as chunks finish.

    Returns the report also printed by ``stewart-dnn sweep --json``: ``cells``, ``done``
    (cells with a row), ``failed`` (rows whose status is not ``ok``), ``skipped`` (found
    done on resume), ``ran`` (cells run by this call), ``wall_s``, ``cells_per_s`` (cells
    run / time from the first submission to the last result), ``loop_cells_per_s``,
    ``lost`` (cells whose task failed; run again with resume), ``lost_errors`` (why, one
    line per failed task), ``out``.
    """
    require_extra()
    t_start = time.perf_counter()
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec)
    cells = spec.cells()
    known = _metric_names({getattr(c.scenario, "plant", "kinematic") for c in cells
                           if c.scenario is not None})
    for m in spec.metrics:
        if m not in known:
            raise SweepError(f"{spec.source}: metrics: {m!r} is not a metric "
                             f"(available: {', '.join(sorted(known))})")
    out = Path(out)
    have_parts = _parts_dir(out).is_dir() and any(_parts_dir(out).glob("*.parquet"))
    if have_parts and not resume:
        raise SweepError(f"{out}: holds results of an earlier run; pass --resume to continue "
                         "it, or choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.toml").write_text(spec.text or "")
    done_ids = {r["cell_id"] for r in _read_parts(out)} if have_parts else set()
    valid_ids = {c.cell_id for c in cells}
    skipped = len(done_ids & valid_ids)
    invalid = [c for c in cells if c.status == "invalid" and c.cell_id not in done_ids]
    if invalid:
        _write_part(out, f"invalid-{_digest([c.cell_id for c in invalid])}",
                    [_row(c.cell_id, None, "invalid", c.message) for c in invalid])
    pending = [c for c in cells if c.status == "pending" and c.cell_id not in done_ids]
    report: dict[str, Any] = {"sweep": spec.name, "cells": len(cells), "skipped": skipped,
                              "cells_per_s": None, "loop_cells_per_s": None,
                              "loop_cells": 0, "ran": 0, "lost": 0, "lost_errors": [],
                              "cluster": None,
                              "chunk": None}
    if pending:
        _warm()  # numba compiles (or loads its cache) here once, before workers do
        report["loop_cells_per_s"], report["loop_cells"] = _baseline(pending, baseline)
        with _client(client, scheduler, workers) as (cl, where):
            report["cluster"] = where
            _warm_workers(cl)
            threads = max(1, sum(cl.nthreads().values()))
            size = chunk or max(1, min(64, math.ceil(len(pending) / (8 * threads))))
            report["chunk"] = size
            report.update(_fan_out(cl, out, pending, size, progress))
    rows = _read_parts(out)
    df = _table(spec, rows)
    df.to_parquet(out / "results.parquet", engine="pyarrow", index=False)
    df.to_csv(out / "results.csv", index=False)
    report.update({
        "done": int(len(df)), "failed": int((df["status"] != "ok").sum()),
        "wall_s": time.perf_counter() - t_start, "out": str(out),
    })
    if report["cells_per_s"] and report["loop_cells_per_s"]:
        report["speedup"] = report["cells_per_s"] / report["loop_cells_per_s"]
    write_summary(spec, df, report, out, figures=figures)
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    return report


def _digest(ids: Sequence[str]) -> str:
    return hashlib.sha256(",".join(ids).encode()).hexdigest()[:16]


def _fan_out(cl, out: Path, pending: list[Cell], size: int,
             progress: Callable[[int, int, float], None] | None) -> dict:
    from distributed import as_completed

    chunks = _chunks(pending, size)
    token = uuid.uuid4().hex[:8]  # a fresh key per run: never reuse another run's futures
    futures, names = [], {}
    t0 = time.perf_counter()
    for ch in chunks:
        name = f"chunk-{_digest([c.cell_id for c in ch])}"
        payload = [(c.cell_id, c.scenario, c.compare_exact) for c in ch]
        fut = cl.submit(run_chunk, payload, key=f"stewart-dnn-{name}-{token}", pure=False)
        futures.append(fut)
        names[fut.key] = (name, ch)
    total, done, lost, seen, errors = len(pending), 0, 0, set(), []
    try:
        for fut in as_completed(futures):
            name, ch = names[fut.key]
            # Not fut.status: a chunk can finish, be queued here, and then lose its worker;
            # its status is back to pending while the scheduler recomputes it, and result()
            # waits for that. Only a task that really failed (KilledWorker after repeated
            # losses, cancelled) raises; run_chunk turns a cell's own failure into a row.
            try:
                result = fut.result()
            except Exception as exc:
                errors.append(f"{name} ({len(ch)} cells): {type(exc).__name__}: {exc}")
                lost += len(ch)
                continue
            rows = [r for r in result if r["cell_id"] not in seen]
            seen.update(r["cell_id"] for r in rows)
            _write_part(out, name, rows)
            done += len(ch)
            if progress is not None:
                progress(done, total, time.perf_counter() - t0)
    finally:
        if done + lost < total:
            cl.cancel(futures)
    elapsed = time.perf_counter() - t0
    return {"cells_per_s": done / elapsed if elapsed > 0 else None, "ran": done, "lost": lost,
            "lost_errors": errors, "run_s": elapsed}


# ====================================================================== summary and figures
_MAX_LINES = 10
_MAX_PIVOT = 12  # pivot tables in summary.md up to this many rows and columns


def _slug(s: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in s).strip("_")


def _fmt(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        return "–" if not math.isfinite(v) else f"{v:.4g}"
    return str(v)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(
        v, (bool, np.bool_))


def _axes_by_kind(spec: SweepSpec, df) -> tuple[list[str], list[str]]:
    """(numeric, categorical) non-Monte-Carlo axis columns that take more than one value."""
    num, cat = [], []
    for ax in spec.axes:
        if ax.monte_carlo or df[ax.key].nunique(dropna=True) < 2:
            continue
        (num if all(_is_number(v) for v in ax.values) else cat).append(ax.key)
    return num, cat


def _spread(values) -> bool:
    """Positive values spanning two decades or more: plotted on a log scale."""
    v = np.asarray([x for x in values if _is_number(x) and math.isfinite(x)], dtype=float)
    return bool(v.size and np.all(v > 0) and v.max() / v.min() >= 100)


def _log_axis(spec: SweepSpec, key: str, values) -> bool:
    ax = next((a for a in spec.axes if a.key == key), None)
    return bool((ax is not None and isinstance(ax.spec, dict) and "logspace" in ax.spec)
                or _spread(values))


def _thin(values: list, n: int) -> list:
    if len(values) <= n:
        return values
    return [values[i] for i in np.unique(np.linspace(0, len(values) - 1, n).round().astype(int))]


def _ok_metric(df, metric: str):
    """The metric where the run finished, NaN elsewhere (failed cells leave gaps)."""
    import pandas as pd

    y = pd.to_numeric(df[metric], errors="coerce")
    return y.where(df["status"] == "ok")


def _figure(w: float = 6.4, h: float = 4.2):
    from matplotlib.figure import Figure

    return Figure(figsize=(w, h))


def _save(fig, out: Path, name: str) -> str:
    fig.tight_layout()
    fig.savefig(out / name, dpi=110)
    return name


def _plot_lines(spec, df, metric, x, group, out: Path) -> str:
    fig = _figure()
    ax = fig.add_subplot(1, 1, 1)
    d = df.assign(_y=_ok_metric(df, metric))
    groups = [None] if group is None else _thin(sorted(d[group].dropna().unique()), _MAX_LINES)
    for g in groups:
        sub = d if g is None else d[d[group] == g]
        line = sub.groupby(x, sort=True)["_y"].median()
        label = None if g is None else f"{group} = {_fmt(g)}"
        ax.plot(line.index.to_numpy(dtype=float), line.to_numpy(dtype=float), "o-", ms=3,
                lw=1.2, label=label)
    if _log_axis(spec, x, d[x]):
        ax.set_xscale("log")
    if _spread(d["_y"].dropna()):
        ax.set_yscale("log")
    ax.set_xlabel(x)
    ax.set_ylabel(metric + (" (median over other axes)" if len(spec.axes) > 2 else ""))
    ax.grid(alpha=0.3)
    if group is not None:
        ax.legend(fontsize=7)
    ax.set_title(f"{spec.name}: {metric} against {x}", fontsize=9)
    return _save(fig, out, f"{_slug(metric)}_vs_{_slug(x)}.png")


def _pivot(df, metric, x, y):
    d = df.assign(_y=_ok_metric(df, metric))
    return d.pivot_table(index=y, columns=x, values="_y", aggfunc="median", dropna=False)


def _plot_heat(spec, df, metric, x, y, out: Path) -> str:
    from matplotlib.colors import LogNorm

    p = _pivot(df, metric, x, y)
    z = p.to_numpy(dtype=float)
    fig = _figure(6.8, 4.8)
    ax = fig.add_subplot(1, 1, 1)
    finite = z[np.isfinite(z)]
    norm = LogNorm() if _spread(finite) else None
    im = ax.imshow(z, origin="lower", aspect="auto", norm=norm, cmap="viridis")
    fig.colorbar(im, ax=ax, label=metric)
    for labels, setter in ((p.columns, ax.set_xticks), (p.index, ax.set_yticks)):
        pos = _thin(list(range(len(labels))), 10)
        setter(pos, [_fmt(labels[j]) for j in pos], fontsize=7)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    if "feasible" in df:
        feas = df.pivot_table(index=y, columns=x, values="feasible", aggfunc="min",
                              dropna=False).to_numpy(dtype=float)
        if np.isfinite(feas).all() and 0 < feas.sum() < feas.size:
            ax.contour(feas, levels=[0.5], colors="white", linewidths=1.2)
    ax.set_title(f"{spec.name}: {metric}" + (" (white: feasibility boundary)"
                                             if "feasible" in df else ""), fontsize=9)
    return _save(fig, out, f"{_slug(metric)}_heatmap.png")


def frontier(spec: SweepSpec, df: pd.DataFrame) -> pd.DataFrame | None:
    """Per group of the other axes: the smallest feasible η, the largest infeasible η below
    it, and :func:`path_bound` of the group's path, against the path's mean speed. ``None``
    unless the sweep varies ``eta`` and the path speed."""
    import pandas as pd

    if "eta" not in df or df["eta"].nunique() < 2 or df["path_speed_mps"].nunique() < 2:
        return None
    scenarios = {c.cell_id: c.scenario for c in spec.cells()}
    others = [c for c in spec.columns if c not in ("eta", SAMPLE_COLUMN)]
    rows = []
    for key, g in df.groupby(others, sort=True, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        feas = g[g["feasible"]]
        best = float(feas["eta"].min()) if len(feas) else float("nan")
        below = g[(~g["feasible"]) & (g["eta"] < best if len(feas) else True)]
        sc = next((scenarios[i] for i in g["cell_id"] if scenarios.get(i) is not None), None)
        rows.append({**dict(zip(others, key, strict=True)),
                     "path_speed_mps": float(g["path_speed_mps"].iloc[0]),
                     "largest_infeasible_eta": float(below["eta"].max()) if len(below)
                     else float("nan"),
                     "smallest_feasible_eta": best,
                     "lp_bound_at_R_I": path_bound(sc.geometry, sc.trajectory) if sc
                     else float("nan")})
    return pd.DataFrame(rows).sort_values("path_speed_mps", ignore_index=True)


def _plot_frontier(spec, fr, out: Path) -> str:
    fig = _figure()
    ax = fig.add_subplot(1, 1, 1)
    label_cols = [c for c in fr.columns if c not in (
        "path_speed_mps", "largest_infeasible_eta", "smallest_feasible_eta", "lp_bound_at_R_I")
        and not c.startswith("trajectory.")]
    groups = fr.groupby(label_cols, sort=True) if label_cols else [((), fr)]
    for key, g in groups:
        lab = ", ".join(f"{c} = {_fmt(v)}" for c, v in zip(
            label_cols, key if isinstance(key, tuple) else (key,), strict=True))
        x = g["path_speed_mps"].to_numpy(float)
        ax.plot(x, g["smallest_feasible_eta"].to_numpy(float), "o-", ms=3,
                label="smallest feasible η" + (f" ({lab})" if lab else ""))
        ax.plot(x, g["largest_infeasible_eta"].to_numpy(float), "x:", ms=4,
                label="largest infeasible η" + (f" ({lab})" if lab else ""))
        ax.plot(x, g["lp_bound_at_R_I"].to_numpy(float), "--", lw=1, color="gray",
                label="LP bound on the path at R = I" + (f" ({lab})" if lab else ""))
    ax.set_xlabel("path speed, mean over a lap (m/s)")
    ax.set_ylabel("η (m/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"{spec.name}: feasibility frontier", fontsize=9)
    return _save(fig, out, "frontier.png")


def _plot_hist(spec, df, metric, out: Path) -> str:
    fig = _figure()
    ax = fig.add_subplot(1, 1, 1)
    d = df.assign(_y=_ok_metric(df, metric))
    for sigma, g in d.groupby(PERTURB, sort=True):
        y = g["_y"].dropna().to_numpy(float)
        if y.size:
            ax.hist(y, bins=min(40, max(5, y.size // 5)), alpha=0.6,
                    label=f"σ = {sigma * 1e3:g} mm (n = {y.size})")
    ax.set_xlabel(metric)
    ax.set_ylabel("cells")
    ax.legend(fontsize=7)
    ax.set_title(f"{spec.name}: {metric} over attachment-point errors", fontsize=9)
    return _save(fig, out, f"{_slug(metric)}_hist.png")


def _md_table(header: list[str], rows: list[list]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(v) for v in r) + " |" for r in rows]
    return lines


def _axis_text(ax: Axis) -> str:
    if ax.monte_carlo:
        sig = sorted({v[0] for v in ax.values})
        n = len(ax) // len(sig)
        seed = ax.spec.get("seed", 0) if isinstance(ax.spec, dict) else 0
        return (f"`{ax.key}`: {n} samples of N(0, σ²) per coordinate, σ = "
                f"{', '.join(_fmt(s) for s in sig)} m, seed {seed}")
    vals = list(ax.values)
    shown = ", ".join(_fmt(v) for v in vals) if len(vals) <= 6 else \
        f"{_fmt(vals[0])} … {_fmt(vals[-1])}"
    return f"`{ax.key}`: {len(vals)} values ({shown})"


def write_summary(spec: SweepSpec, df: pd.DataFrame, report: dict, out: Path,
                  figures: bool = True) -> Path:
    """``summary.md`` and figures chosen from the axes: a metric against one axis (lines per
    second axis), a heat map for two, the feasibility frontier when ``eta`` and the path
    speed vary, histograms for Monte Carlo axes."""
    out = Path(out)
    num, cat = _axes_by_kind(spec, df)
    metrics = [m for m in spec.metrics if m in df]
    L = [f"# Sweep `{spec.name}`", ""]
    if spec.description:
        L += [spec.description, ""]
    L += [f"- base scenario: `{spec.base}`; combine: {spec.combine}; {report['cells']} cells",
          "- set: " + (", ".join(f"`{k}` = {_fmt(v)}" for k, v in spec.set.items()) or "–")]
    L += [f"- axis {_axis_text(ax)}" for ax in spec.axes]
    L += [f"- `feasible`: the run finished, no tick was relaxed (where `relaxed_ticks` is "
          "reported), an LP found none of its clipped ticks' QPs infeasible "
          f"(`first_infeasible_t` empty), and `max_error_after_transient_m` ≤ "
          f"{spec.feasible_error_m:g} m (`feasible_error_m`).", ""]
    L += ["## Run", ""]
    L += _md_table(
        ["cells", "done", "failed", "skipped (resume)", "lost", "wall (s)", "sweep cells/s",
         "loop over simulate, cells/s", "ratio"],
        [[report["cells"], report["done"], report["failed"], report["skipped"],
          report["lost"], report["wall_s"], report["cells_per_s"] or float("nan"),
          report["loop_cells_per_s"] or float("nan"), report.get("speedup", float("nan"))]])
    if report.get("cluster"):
        L += ["", f"Cluster: {report['cluster']}, {report['chunk']} cells per task. Sweep "
              "cells/s: cells run / time from the first submission to the last result. The "
              f"loop ran {report['loop_cells']} cells of this sweep (spread across it) one "
              "after another with `simulate` in the client process."]
    if report.get("lost_errors"):
        L += ["", "Lost tasks (run again with `--resume` to fill their cells):", ""]
        L += [f"- {e}" for e in report["lost_errors"]]
    L += [""]
    figs: list[str] = []
    status = df["status"].value_counts().to_dict()
    L += ["## Results", "", "Status: " + ", ".join(f"{k} {v}" for k, v in status.items())
          + f"; feasible {int(df['feasible'].sum())} of {len(df)}.", ""]
    for m in spec.metrics:
        if m not in df:
            L += [f"Metric `{m}`: not in the results (no cell finished).", ""]
    for m in metrics:
        y = _ok_metric(df, m)
        if y.notna().any():
            best, worst = df.loc[y.idxmin()], df.loc[y.idxmax()]
            where = lambda r: ", ".join(f"{c} = {_fmt(r[c])}" for c in spec.columns)  # noqa: E731
            L += [f"`{m}`: smallest {_fmt(y.min())} ({where(best)}); largest "
                  f"{_fmt(y.max())} ({where(worst)}); median {_fmt(y.median())}.", ""]
        if len(num) == 2 and not any(ax.monte_carlo for ax in spec.axes):
            p = _pivot(df, m, num[0], num[1])
            if p.shape[0] <= _MAX_PIVOT and p.shape[1] <= _MAX_PIVOT:
                L += [f"`{m}` (rows {num[1]}, columns {num[0]}):", ""]
                L += _md_table([f"{num[1]} \\ {num[0]}", *[_fmt(c) for c in p.columns]],
                               [[i, *row] for i, row in zip(p.index, p.to_numpy(), strict=True)])
                L += [""]
        elif len(num) == 1 and not cat and len(df) <= 40:
            L += _md_table([num[0], m], [[r[num[0]], v] for (_, r), v in zip(df.iterrows(), y,
                                                                              strict=True)])
            L += [""]
        if figures:
            if num:
                group = num[1] if len(num) > 1 else (cat[0] if cat else None)
                figs.append(_plot_lines(spec, df, m, num[0], group, out))
            if len(num) >= 2:
                figs.append(_plot_heat(spec, df, m, num[0], num[1], out))
    fr = frontier(spec, df)
    if fr is not None:
        L += ["## Feasibility frontier", "",
              "Smallest η with a feasible run, and the largest infeasible η below it, for each "
              "path (mean speed over one lap); `lp_bound_at_R_I`: the largest over the lap of "
              "the smallest achievable max |τ| for α = ṗ_d at (p_d, R = I), an LP per point "
              "(errata 5's number; the runs' rotations are not I, so it is a reference):", ""]
        cols = [c for c in fr.columns]
        L += _md_table(cols, fr.to_numpy().tolist())
        L += [""]
        if figures:
            figs.append(_plot_frontier(spec, fr, out))
    if any(ax.monte_carlo for ax in spec.axes):
        L += ["## Monte Carlo", ""]
        rows = []
        for sigma, g in df.groupby(PERTURB, sort=True):
            for m in metrics:
                y = _ok_metric(g, m).dropna().to_numpy(float)
                q = np.percentile(y, [5, 50, 95]) if y.size else [float("nan")] * 3
                rows.append([sigma, m, int(y.size), int((g["status"] == "invalid").sum()),
                             y.mean() if y.size else float("nan"),
                             y.std() if y.size else float("nan"), *q,
                             y.max() if y.size else float("nan")])
        L += _md_table(["σ (m)", "metric", "ok", "invalid", "mean", "std", "p5", "p50", "p95",
                        "max"], rows)
        L += [""]
        if figures:
            figs += [_plot_hist(spec, df, m, out) for m in metrics]
    bad = df[df["status"] != "ok"]
    if len(bad):
        L += ["## Cells that did not finish", ""]
        L += _md_table([*spec.columns, "status", "message"],
                       [[*(r[c] for c in spec.columns), r["status"], r["message"][:160]]
                        for _, r in bad.head(20).iterrows()])
        if len(bad) > 20:
            L += ["", f"… and {len(bad) - 20} more (see `results.csv`)."]
        L += [""]
    if figs:
        L += ["## Figures", ""] + [f"![{f}]({f})" for f in figs] + [""]
    L += ["Table: `results.parquet` / `results.csv` (one row per cell); "
          "`stewart_dnn.sweep.load(DIR)` reads it as a pandas DataFrame.", ""]
    path = out / "summary.md"
    path.write_text("\n".join(L))
    return path
