"""The sweep spec: a sweep file parsed and checked, its axes and its cells.

A sweep file (TOML, reference in ``docs/sweeps.md``) names a base scenario, fixed overrides
(``[set]``) and axes (``[axes]``); the axes are combined (``product`` or ``zip``) into cells.
Every cell is checked before any work starts (:func:`load_spec`, :meth:`SweepSpec.cells`),
gets a stable id from its parameters (a hash of the base scenario's text, ``[set]`` and the
cell's axis values) and, for Monte Carlo axes, a seed derived from the sweep's seed and the
sample index. Needs nothing of the ``sweep`` extra.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import itertools
import json
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import (
    TOMLDecodeError,
    check_value,
    describe,
    is_number,
    read_text_file,
    toml_loads,
)
from ..errors import StewartDnnError
from ..geometry import Geometry
from ..pose import Pose
from ..scenario import (
    BUDGET_CORES,
    SHIPPED_SCENARIOS,
    SOLVER_OPTION_KINDS,
    TIME_BUDGET_S,
    Scenario,
)
from ..solvers import NEURAL
from ..tasks import Task
from ..trajectories import Circle, Infinity, Square, Trajectory

__all__ = ["SweepError", "SweepSpec", "Cell", "Axis", "SHIPPED", "PERTURB", "SAMPLE_COLUMN",
           "FEASIBLE_ERROR_M", "load_spec", "parse_spec", "lap_time", "path_speed",
           "estimate_cost", "MAX_AXIS_VALUES", "MAX_SWEEP_CELLS", "CELL_COST_S",
           "TICK_COST_BY_SOLVER_S"]

SHIPPED = ("feasibility", "gains", "tolerance")
PERTURB = "geometry.perturb"
SAMPLE_COLUMN = "geometry.perturb.sample"
# Scenario fields that are not single values (or are labels); swept through dotted keys.
_NOT_SWEEPABLE = {"name", "geometry", "trajectory", "initial_pose", "L1", "L2", "description",
                  "paper_max_error_m", "paper_quote", "source", "plant_options",
                  "solver_options"}
# Settings that are not Scenario fields.
_PSEUDO = {"laps": "pos", "compare_exact": "bool"}
_TOP_KEYS = ("name", "description", "base", "combine", "metrics", "feasible_error_m", "set",
             "axes")
_LAP_SAMPLES = 2001
FEASIBLE_ERROR_M = 1e-3  # m: default tracking-error bound of a feasible run (see feasible())
#: Most values one axis may have (a range's ``num``, a Monte Carlo axis's ``n``), and most
#: cells a sweep may have: both checked before any value or cell is made, so that a typo
#: (``num = 1e11``) is refused at once instead of filling the memory.
MAX_AXIS_VALUES = 100_000
MAX_SWEEP_CELLS = 100_000
#: What one cell costs besides its ticks (s of CPU): building its scenario and controller,
#: scheduling it, writing its row; measured on the 2-core reference machine, rounded up
#: (a sweep of 1000 cells of 0.01 s ran in 40 s on 2 workers, start-up included).
CELL_COST_S = 0.02
#: What one tick (or recorded sample) costs by how it runs (s of CPU), measured on the
#: 2-core reference machine with other jobs running (``simulate circle`` for 0.5 s, each
#: solver): the compiled loop for the networks; a Python tick for the exact QP and the
#: pseudo-inverse; the MuJoCo plant per tick at its default timestep; LSODA per sample.
TICK_COST_BY_SOLVER_S = {"dnn": 2.1e-5, "sdnn": 2.3e-5, "lvi": 5.3e-4, "penalty": 9.3e-4,
                         "kennedy_chua": 9.0e-4, "exact": 2.2e-4, "pinv": 1.5e-4}
MUJOCO_TICK_COST_S = 5.5e-4
CONTINUOUS_SAMPLE_COST_S = {"dnn": 1.7e-4, "sdnn": 6.7e-5}
CONTINUOUS_NEURAL_SAMPLE_COST_S = 1e-3  # the stiff penalty networks: many evaluations
# A sweep's name names its default output directory (sweep-NAME): a plain file name.
_NAME = re.compile(r"[^/\\\x00-\x1f]{1,100}\Z")


class SweepError(StewartDnnError, ValueError):
    """A sweep file, setting or output directory that cannot be used; names the key."""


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
        from ..plants.mujoco import MUJOCO_DEFAULTS
    except ImportError:  # pragma: no cover - an install without the MuJoCo plant
        return {}
    return {k: "str" if isinstance(v, str) else "num" for k, v in MUJOCO_DEFAULTS.items()}


def _traj_params(traj: Trajectory) -> dict[str, float]:
    """The numeric constructor parameters of a trajectory, read back from its attributes."""
    out = {}
    for name in list(inspect.signature(type(traj).__init__).parameters)[1:]:
        v = getattr(traj, name, None)
        if is_number(v):
            out[name] = float(v)
    return out


# A task's gains, swept as ``tasks[i].<gain>`` (the built-in kinds on paths; docs/tasks.md).
_TASK_KEY = re.compile(r"tasks\[(\d+)\]\.(\w+)\Z")


def _task_gains(task: Task) -> tuple[str, ...]:
    """The gains of a built-in task that a sweep can set (none for other tasks)."""
    return tuple(task.gains)


def _rebuild_task(task: Task, changes: dict[str, float]) -> Task:
    """``task`` built again with ``changes`` applied to its gains."""
    return task.with_gains(**changes)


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



def _check(value: Any, kind: str, where: str) -> Any:
    """A TOML value checked against a setting kind; numbers come back as Python floats
    (an integer may be written ``3.0``)."""
    if kind == "int" and isinstance(value, float) and value.is_integer():
        value = int(value)
    return check_value(value, kind, where, error=SweepError)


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
    if n * len(sigmas) > MAX_AXIS_VALUES:
        raise SweepError(f"{where}.n: {n} samples × {len(sigmas)} σ = {n * len(sigmas)} "
                         f"values, above MAX_AXIS_VALUES = {MAX_AXIS_VALUES}")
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
        if num > MAX_AXIS_VALUES:
            raise SweepError(f"{where}.num: {num} values, above MAX_AXIS_VALUES = "
                             f"{MAX_AXIS_VALUES}")
        vals = np.linspace(lo, hi, num)
        if "logspace" in keys:
            vals = 10.0 ** vals
        return tuple(_check(float(v), kind, where) for v in vals)
    raise SweepError(f"{where}: expected a list of values"
                     + (" or a table {from, to, num} / {logspace = [a, b], num}"
                        if kind in ("num", "pos", "int") else "") + f", got {describe(value)}")


def _flatten(table: dict, where: str) -> dict:
    """``trajectory.period`` written unquoted in TOML is a nested table; flatten it."""
    out = {}
    for k, v in table.items():
        if k in ("trajectory", "geometry", "plant", "solver") and isinstance(v, dict):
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

    def cells(self, budget_s: float = TIME_BUDGET_S) -> list[Cell]:
        """Every cell, checked; a :class:`SweepError` naming the key and the cell if one
        makes a bad scenario (Monte Carlo samples that do become ``"invalid"`` cells), or
        if the sweep would cost more than ``budget_s`` seconds on ``BUDGET_CORES`` cores
        (:func:`estimate_cost`: estimated from the settings before any cell is built, then
        from the built cells)."""
        if "cells" not in self._cache:
            if self.size > MAX_SWEEP_CELLS:
                raise SweepError(f"{self.source}: axes: {self.size} cells, above "
                                 f"MAX_SWEEP_CELLS = {MAX_SWEEP_CELLS}; use fewer values")
            self._check_budget(self._estimate_from_settings(), budget_s)
            cells = self._expand()
            self._check_budget(estimate_cost(
                [c.scenario for c in cells if c.scenario is not None]), budget_s)
            self._cache["cells"] = cells
        return self._cache["cells"]

    def _estimate_from_settings(self) -> float:
        """:func:`estimate_cost` of the cells without building them: each cell's duration,
        rate, mode, solver and plant read from the settings it would get."""
        base = self.base_scenario
        swept = {"duration", "rate", "mode", "solver", "plant", "laps"}
        combos: Iterable[tuple] = (
            zip(*(ax.values for ax in self.axes), strict=True) if self.combine == "zip"
            else itertools.product(*(ax.values for ax in self.axes)))
        keys = [ax.key for ax in self.axes]
        lap = lap_time(base.trajectory) if base.trajectory is not None else None
        total = 0.0
        n = 1
        if not swept & {*keys}:  # every cell alike: one of them, times the count
            n, combos = self.size, iter([tuple(ax.values[0] for ax in self.axes)])
        for combo in combos:
            s = {**self.set, **{k: v for k, v in zip(keys, combo, strict=True) if k in swept}}
            duration = (float(s["laps"]) * lap if "laps" in s and lap
                        else float(s.get("duration", base.duration)))
            total += _cell_cost(duration * float(s.get("rate", base.rate)),
                                str(s.get("mode", base.mode)),
                                str(s.get("solver", base.solver)),
                                str(s.get("plant", base.plant)))
        return total * n / BUDGET_CORES

    def _check_budget(self, seconds: float, budget_s: float) -> None:
        if seconds > budget_s:
            raise SweepError(
                f"{self.source}: {self.size} cells would take about {seconds / 3600:.3g} h "
                f"on {BUDGET_CORES} cores ({seconds:.3g} s: {CELL_COST_S:g} s a cell plus "
                f"its ticks at their solver's cost), above the budget of {budget_s:g} s; "
                "use fewer cells or shorter runs, or raise the budget (--budget SECONDS)")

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


def _cell_cost(ticks: float, mode: str, solver: str, plant: str) -> float:
    """CPU seconds one cell of ``ticks`` ticks (or samples) costs (the measured costs
    above; an unknown solver at the dearest network's)."""
    if mode == "continuous":
        per = CONTINUOUS_SAMPLE_COST_S.get(solver, CONTINUOUS_NEURAL_SAMPLE_COST_S)
    elif plant == "mujoco":
        per = MUJOCO_TICK_COST_S
    else:
        per = TICK_COST_BY_SOLVER_S.get(solver, max(TICK_COST_BY_SOLVER_S.values()))
    return CELL_COST_S + (ticks + 1) * per


def estimate_cost(scenarios: list[Scenario]) -> float:
    """Seconds the runs of ``scenarios`` take on ``BUDGET_CORES`` cores, estimated from
    what each cell costs (:data:`CELL_COST_S`) and what each of its ticks costs by its
    solver, mode and plant (:data:`TICK_COST_BY_SOLVER_S`, ...)."""
    return sum(_cell_cost(sc.duration * sc.rate, sc.mode, sc.solver, sc.plant)
               for sc in scenarios) / BUDGET_CORES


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
    if key.startswith("tasks["):
        return _task_setting_kind(key, base, where)
    if key.startswith("plant.") and "plant_options" in {f.name for f in
                                                        dataclasses.fields(Scenario)}:
        opts = _plant_option_kinds()
        opt = key.split(".", 1)[1]
        if opt not in opts:
            raise SweepError(f"{where}: not a plant option (sweepable: "
                             f"{', '.join(f'plant.{o}' for o in opts)})")
        return opts[opt]
    if key.startswith("solver."):
        opt = key.split(".", 1)[1]
        if opt not in SOLVER_OPTION_KINDS:
            raise SweepError(f"{where}: not a solver option (sweepable: "
                             f"{', '.join(f'solver.{o}' for o in SOLVER_OPTION_KINDS)})")
        return SOLVER_OPTION_KINDS[opt]
    names = [*kinds, *_PSEUDO, "trajectory.<parameter>", "plant.<option>",
             "solver.<option>", "tasks[<i>].<gain>", PERTURB]
    raise SweepError(f"{where}: unknown setting (sweepable: {', '.join(names)})")


def _task_setting_kind(key: str, base: Scenario, where: str) -> str:
    """``tasks[i].<gain>``: a gain of the base scenario's task ``i`` (K, K_R, K_a: 1/s)."""
    m = _TASK_KEY.match(key)
    if m is None:
        raise SweepError(f"{where}: expected tasks[<i>].<gain> (e.g. tasks[0].gain)")
    i, name = int(m.group(1)), m.group(2)
    if not base.tasks:
        raise SweepError(f"{where}: the base scenario has no [[tasks]] (the position task "
                         "of [trajectory] has sampled_gain)")
    if i >= len(base.tasks):
        raise SweepError(f"{where}: the base scenario has {len(base.tasks)} task(s), "
                         f"tasks[0]..tasks[{len(base.tasks) - 1}]")
    gains = _task_gains(base.tasks[i])
    if name not in gains:
        kind = getattr(base.tasks[i], "kind", type(base.tasks[i]).__name__)
        raise SweepError(f"{where}: a {kind} task has no gain {name!r} (sweepable: "
                         f"{', '.join(f'tasks[{i}].{g}' for g in gains) or 'none'})")
    return "nonneg"


def _resolve_base(base: Any, spec_dir: Path | None) -> tuple[str, Scenario, str]:
    if not isinstance(base, str):
        raise SweepError(f"base: expected a scenario name or file, got {describe(base)}")
    if base in SHIPPED_SCENARIOS:
        text = resources.files("stewart_dnn.scenarios").joinpath(f"{base}.toml").read_text()
        return base, Scenario.load(base), text
    path = Path(base)
    if not path.is_absolute() and spec_dir is not None:
        path = spec_dir / path
    if not path.exists():
        raise SweepError(f"base: {base!r} is neither a shipped scenario "
                         f"({', '.join(SHIPPED_SCENARIOS)}) nor a file")
    return base, Scenario.load(path), read_text_file(path, "base")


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
                raise SweepError(f"{k}: expected a string, got {describe(data[k])}")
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
    if not _NAME.match(name) or name in (".", ".."):
        raise SweepError(f"{source}: name: expected a plain name (no '/', '\\', control "
                         f"characters, '.' or '..'; it names the output directory "
                         f"sweep-NAME), got {name!r}")
    return SweepSpec(name=name, base=base, base_scenario=base_sc, base_text=base_text,
                     combine=combine, set=fixed, axes=tuple(axes), metrics=tuple(metrics),
                     feasible_error_m=fe, description=data.get("description", ""),
                     source=source, text=text)


def load_spec(name_or_path: str | Path, budget_s: float = TIME_BUDGET_S) -> SweepSpec:
    """A shipped sweep by name (``feasibility``, ``gains``, ``tolerance``) or a sweep file.

    Parses and checks the file and every cell (:meth:`SweepSpec.cells`, within
    ``budget_s`` seconds): a bad file is a :class:`SweepError` naming the key before any
    work starts.
    """
    s = str(name_or_path)
    if s in SHIPPED:
        text = resources.files("stewart_dnn.sweeps").joinpath(f"{s}.toml").read_text()
        source, spec_dir = f"{s}.toml", None
    else:
        path = Path(s)
        if not path.is_file():
            raise SweepError(f"{s}: no such sweep file (shipped: {', '.join(SHIPPED)})")
        try:
            text = read_text_file(path, "sweep file")
        except (OSError, ValueError) as exc:
            raise SweepError(f"{s}: cannot read ({exc})") from None
        source, spec_dir = str(path), path.parent
    try:
        data = toml_loads(text)
    except TOMLDecodeError as exc:
        raise SweepError(f"{source}: not valid TOML ({exc})") from None
    spec = parse_spec(data, source=source, spec_dir=spec_dir, text=text)
    spec.cells(budget_s)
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
    task_changes: dict[int, dict[str, float]] = {}
    solver_options = {}
    for key, value in settings.items():
        m = _TASK_KEY.match(key)
        if m is not None:
            task_changes.setdefault(int(m.group(1)), {})[m.group(2)] = value
        elif key.startswith("trajectory."):
            traj_changes[key.split(".", 1)[1]] = value
        elif key.startswith("plant."):
            plant_options[key.split(".", 1)[1]] = value
        elif key.startswith("solver."):
            solver_options[key.split(".", 1)[1]] = value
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
        assert ip is not None, "a Scenario sets its initial pose when it is built"
        if (np.array_equal(ip.position, default.position)
                and np.array_equal(ip.rotation, default.rotation)):
            fields["initial_pose"] = None  # follow the new path's first point
    if plant_options:
        fields["plant_options"] = {**base.plant_options, **plant_options}
    if task_changes:
        fields["tasks"] = tuple(_rebuild_task(t, task_changes[i]) if i in task_changes else t
                                for i, t in enumerate(base.tasks))
    if solver_options:
        fields["solver_options"] = {**base.solver_options, **solver_options}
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
    if mode == "continuous" and fields.get("solver", base.solver) not in ("dnn", *NEURAL):
        raise SweepError(f"solver: continuous mode integrates the network ODE; "
                         f"{fields.get('solver', base.solver)!r} has no dynamics")
    if "initial_pose" in fields and fields["initial_pose"] is None:
        sc = dataclasses.replace(base, **fields)
    else:
        sc = base.with_overrides(**fields)
    return sc


