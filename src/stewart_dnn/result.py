"""The result of a run: time series, metrics, and the scenario that produced them."""

from __future__ import annotations

import json
import math
import zipfile  # noqa: F401 (see below)
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["Result", "json_safe", "dumps", "solver_options_in_force", "task_gains",
           "tool_frame", "TOOL_FILE"]

#: A saved run's tool frame (:meth:`Result.save`, read by :mod:`stewart_dnn.animate`), when
#: its task stack has one (:func:`tool_frame`).
TOOL_FILE = "tool.json"

# zipfile: numpy's savez imports it when first called; imported with this module, so that a
# Ctrl-C during a save never cuts that import short (a half-imported module would break the
# save made again after the Ctrl-C).


def json_safe(value: Any) -> Any:
    """``value`` made JSON-ready: NaN and ±Infinity become ``None`` (JSON has neither; ``null``
    reads as "not measured"), numpy scalars and arrays become Python numbers and lists,
    tuples become lists. Dicts and lists are walked recursively."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def dumps(value: Any, **kwargs: Any) -> str:
    """``json.dumps`` of :func:`json_safe` ``(value)`` with ``allow_nan=False``: the output is
    strict JSON, and anything the sanitiser missed fails loudly instead of printing NaN."""
    return json.dumps(json_safe(value), allow_nan=False, **kwargs)


def tool_frame(tasks) -> tuple[np.ndarray, np.ndarray] | None:
    """What to draw of a task stack: ``(point, axes)`` in the platform frame. ``point`` is
    the first point task's point ``e'`` (position, pose or pointing: the point whose error
    the run's ``p_d`` and metrics are, :func:`~stewart_dnn.tasks.task_errors`; else the
    origin); ``axes`` (k, 3) the first pointing task's axis ``a'`` (k = 1), or the platform
    frame (I3: x, y, z) for a pose or orientation task, or none (k = 0). None for a stack
    with neither (or no stack: the position shorthand)."""
    point = axes = None
    for task in tasks or ():  # a rate task has no reference to draw: neither
        if point is None and task.tool_point is not None:
            point = np.array(task.tool_point, dtype=float)
        if axes is None and task.tool_axes is not None:
            axes = np.array(task.tool_axes, dtype=float)
    if point is None and axes is None:
        return None
    return (np.zeros(3) if point is None else point,
            np.zeros((0, 3)) if axes is None else axes)


@dataclass(frozen=True, eq=False)
class Result:
    """``series``: arrays keyed ``t, p, p_d, v_d, error, theta, tau, tau_solver, r, lambda1,
    lambda2, mu, objective`` (+ ``kkt_residual, iterations, clip, gap_to_exact`` when
    sampled), first axis time. ``metrics``: see :mod:`stewart_dnn.metrics`."""

    scenario: Scenario
    series: dict[str, np.ndarray]
    metrics: dict
    # "ok"; "failed" when the run stopped early, "interrupted" when Ctrl-C stopped it (the
    # ticks reached are the series; ``message`` says where)
    status: str = "ok"
    message: str = ""

    def __getattr__(self, name: str) -> np.ndarray:
        series = self.__dict__.get("series", {})
        if name in series:
            return series[name]
        raise AttributeError(name)

    @property
    def label(self) -> str:
        """``name-mode-solver-K<gain>-eta<η>``: the gain that ran — a task stack's own
        (its distinct gains joined by ``/``), else the position task's ``K``."""
        sc = self.scenario
        gains = task_gains(sc.tasks)
        k = "/".join(f"{v:g}" for v in sorted({g for t in gains for g in t.values()})) \
            if sc.tasks else f"{sc.gain:g}"
        return (f"{sc.name}-{sc.mode}-{sc.solver}-K{k}-eta{sc.eta:g}"
                + ("" if sc.plant == "kinematic" else f"-{sc.plant}"))

    def summary(self) -> dict:
        """What ran: ``gain`` is the position task's ``K`` (None for a task stack, whose
        tasks' gains are ``task_gains``, one mapping per task)."""
        sc = self.scenario
        stack = {"task_gains": task_gains(sc.tasks)} if sc.tasks else {}
        return {
            "scenario": sc.name, "mode": sc.mode, "solver": sc.solver,
            "gain": None if sc.tasks else sc.gain, **stack,
            "eta": sc.eta, "eps": sc.eps, "rate": sc.rate, "duration": sc.duration,
            "orientation_gain": sc.orientation_gain,
            "plant": sc.plant,
            "plant_options": dict(sc.plant_options),
            "solver_options": solver_options_in_force(sc),
            "status": self.status, "message": self.message,
            "metrics": json_safe(self.metrics),
            "paper_max_error_m": sc.paper_max_error_m,
        }

    def save(self, directory: str | Path) -> Path:
        """Write ``series.npz``, ``series.csv`` (one row per sample; neither without a
        series), ``metrics.json``, ``geometry.json`` (the platform, so that a saved run can
        be animated) and, for a task stack with a tool axis or an orientation, ``tool.json``
        (:func:`tool_frame`).

        The directory is locked while it is written (a second writer is refused, see
        :mod:`stewart_dnn.outputs`) and the files appear together, each complete: all are
        written to temporary names first, then renamed, ``metrics.json`` last."""
        from .outputs import lock_directory, staged

        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        with lock_directory(d), staged() as stage:
            geometry = self.scenario.geometry
            if geometry is not None:  # a scenario of your own may have none
                geometry.save(stage.path(d / "geometry.json"))
            tool = tool_frame(self.scenario.tasks)
            if tool is not None:  # the tool axis or platform frame animate draws
                stage.path(d / TOOL_FILE).write_text(dumps(
                    {"point": tool[0].tolist(), "axes": tool[1].tolist()}) + "\n")
            if self.series:  # none for a run that kept only its metrics (record="metrics")
                # the cast: mypy matches ``**dict[str, ndarray]`` against the keyword
                # ``allow_pickle: bool`` too, though no series is named so
                np.savez_compressed(stage.path(d / "series.npz"),
                                    **cast(dict[str, Any], self.series))
                cols, names = [], []
                for key, arr in self.series.items():
                    a = np.asarray(arr, dtype=float)
                    a = a[:, None] if a.ndim == 1 else a.reshape(len(a), -1)
                    cols.append(a)
                    names += [key] if a.shape[1] == 1 else \
                        [f"{key}_{j}" for j in range(a.shape[1])]
                np.savetxt(stage.path(d / "series.csv"), np.hstack(cols), delimiter=",",
                           header=",".join(names), comments="", fmt="%.10g")
            stage.path(d / "metrics.json").write_text(dumps(self.summary(), indent=2) + "\n")
        return d


def task_gains(tasks: Any) -> list[dict[str, float]]:
    """Each task's feedback gains by name (:attr:`~stewart_dnn.tasks.Task.gains`, 1/s)."""
    return [dict(t.gains) for t in tasks or ()]


def solver_options_in_force(sc: Scenario) -> dict:
    """The options ``sc.solver`` ran with: the scenario's ``solver_options`` over the
    solver's defaults (a penalty network's σ even when the scenario left it to the default,
    ``docs/neural-solvers.md``), so that a saved run says which σ it used."""
    from .solvers.neural import default_options

    return {**default_options(sc.solver), **sc.solver_options}
