"""What a run keeps: the series of its ticks (or samples), the budget they are held to, and
the :class:`~stewart_dnn.result.Result` made of them, a Ctrl-C included."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from ..errors import Interrupted, ScenarioError
from ..pose import paper_euler_angles
from ..result import Result
from ..scenario import MAX_SERIES_TICKS, MEMORY_BUDGET_BYTES, SERIES_BYTES_PER_TICK, Scenario
from ..tasks import task_errors

__all__ = ["Progress", "check_series_size", "n_ticks", "series_of", "finished",
           "interrupted_at", "made_despite_ctrl_c"]

Progress = Callable[[float], None]


def check_series_size(ticks: int, what: str = "run.duration × run.rate") -> None:
    """Refuse, before any work, a recorded series of ``ticks`` ticks (all runs together) above
    :data:`~stewart_dnn.scenario.MAX_SERIES_TICKS`, the memory budget's share."""
    if ticks > MAX_SERIES_TICKS:
        raise ScenarioError(
            f"{what}: {ticks:.3g} recorded ticks would take about "
            f"{ticks * SERIES_BYTES_PER_TICK / 1e9:.3g} GB, above the memory budget of "
            f"{MEMORY_BUDGET_BYTES / 1e9:g} GB (at most {MAX_SERIES_TICKS:.3g} ticks, "
            "MAX_SERIES_TICKS); use --record metrics (record=\"metrics\": running metrics "
            "only), a shorter run or a lower rate")


def n_ticks(sc: Scenario) -> int:
    """The ticks of a sampled run (the samples of a continuous one): both ends included."""
    return int(round(sc.duration * sc.rate)) + 1


def series_of(sc: Scenario, ts, ps, Rs, rs, taus, xs, m: int,
              extra: dict) -> dict[str, np.ndarray]:
    """The series of a run (:class:`~stewart_dnn.result.Result`): times ``ts``, measured
    positions ``ps`` and rotations ``Rs``, actuator coordinates ``rs``, commands ``taus`` and
    the network's multipliers ``xs = [λ1, λ2, μ]`` (``m`` task rows), the reference and the
    errors of the scenario's path or task stack, then ``extra``."""
    pd, vd = sc.trajectory(ts)
    errors: dict[str, np.ndarray] = {}
    if sc.tasks and len(ts):  # the errors of the stack's tasks (its point's, its rotation's)
        errors = task_errors(sc.tasks, ts, np.asarray(ps), np.asarray(Rs))
        pd, vd = errors.pop("p_d", pd), errors.pop("v_d", vd)
    series = {
        "t": ts,
        "p": ps,
        "p_d": pd,
        "v_d": vd,
        "error": pd - ps,
        "theta": paper_euler_angles(np.asarray(Rs)) if len(Rs) else np.zeros((0, 3)),
        "tau": taus,
        "r": rs,
        "lambda1": xs[:, :6],
        "lambda2": xs[:, 6:6 + m],
        "mu": xs[:, 6 + m:],
    }
    series.update(errors)
    series.update(extra)
    return series


_Res = TypeVar("_Res", Result, list[Result])


def finished(res: _Res) -> _Res:
    """``res``, or :class:`Interrupted` carrying it when Ctrl-C stopped the run."""
    stopped = [r for r in (res if isinstance(res, list) else [res])
               if r.status == "interrupted"]
    if stopped:
        raise Interrupted(res, stopped[0].message)
    return res


def interrupted_at(what: str, n: int, total: int, dt: float) -> str:
    """The message of a run Ctrl-C stopped after ``n`` of ``total`` ticks (``what``)."""
    return f"interrupted at t = {(n - 1) * dt:.4f} s ({what} {n} of {total})"


def made_despite_ctrl_c(build: Callable[[bool], Any], stopped: bool) -> Any:
    """``build(stopped)``, the result made from the ticks run; a Ctrl-C while it is made
    (after the last tick) makes it again, marked interrupted: a late Ctrl-C never loses the
    ticks computed (a second one does stop at once)."""
    try:
        return build(stopped)
    except KeyboardInterrupt:
        return build(True)
