"""Metrics of a run, in one place for every mode, solver and loop: :func:`compute_metrics` from
its recorded series, :func:`metrics_from_acc` from the running sums of a compiled run that
records none (the same keys; the two agree to round-off, tests/test_engine.py).

* ``max_error_m``, ``rms_error_m``: ``|p_d − p|`` over the run; ``max_error_after_transient_m``
  after the first ``TRANSIENT_S`` (0.1 s), when the network started from zero has caught up;
  ``max_error_after_0.3s_m`` after ``SETTLE_S`` (0.3 s), when a physics plant released at
  rest under gravity has settled onto its servos (the MuJoCo targets use it).
* ``max_abs_tau``: the largest leg rate the solver asked for (before any clipping);
  ``max_abs_command``: the largest one sent to the legs; ``eta``: the bound.
* ``max_bound_violation``: ``max(|τ_sent| − η, 0)``; ``clipped_ticks`` and ``max_clip``: how
  often (clips above the KKT tolerance ``tol``, which the solver may overshoot by) and by how
  much the solver's ``τ`` had to be clipped into the limits (sampled mode).
* ``energy``: ``∫ ½π̇ᵀΛ1π̇ + ½τᵀΛ2τ dt`` (eq 23a; ``π̇ − π̇_r`` in place of ``π̇`` with the
  preferred rate of note 9) of the solver's answers, trapezoidal.
* sampled: ``max_kkt_residual``, ``mean_iterations``, ``max_iterations``, and, when each
  tick was also solved exactly, ``max_gap_to_exact`` = ``max_t |τ_dnn − τ_exact|``.
* the safety record (sampled): ``relaxed_ticks`` (ticks whose task could not be met within
  the limits, so the relaxed QP was solved: note 8), ``max_iter_ticks`` (ticks that ran out
  of steps), ``max_task_residual`` (the largest ``‖A2 π̇ − α‖`` of those, m/s),
  ``max_cond`` and ``singular_ticks`` (the Jacobian's condition number, and the ticks above
  the controller's ``cond_threshold``); ``invalid_input_ticks`` (ticks refused: their
  measured pose or time was no pose) and ``failed_ticks`` (ticks whose solve left a
  non-finite state); both sent a zero command and discarded the warm state;
  ``inaccurate_ticks`` (those of the relaxed ticks whose KKT residual is above
  ``_kernels.RELAXED_TOL_FACTOR`` × the tick's tolerance: the relaxed QP solved only as
  well as round-off allows) and
  ``state_resets`` (ticks that found their warm state beyond any answer of their QP and
  reset it).
* task stacks (``[[tasks]]``): ``max_error_m`` etc. are of the first point task's point;
  ``max_orientation_error_deg`` and ``max_orientation_error_after_transient_deg``, the angle
  of ``R_d Rᵀ`` of the first orientation or pose task; ``max_axis_error_deg`` and
  ``max_axis_error_after_transient_deg``, the angle between a pointing task's axis and its
  desired direction (:func:`~stewart_dnn.tasks.task_errors`).
* plants that report them (MuJoCo): ``max_constraint_error_m``, the largest distance between
  a leg's tip and its platform point (the loop closures are soft), and ``max_leg_force_n``,
  the largest servo force along a leg.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import _kernels as K
from ._kernels import CLIP_ROUNDOFF, SETTLE_S, TRANSIENT_S
from ._kernels.layout import (
    TICK_FAILED,
    TICK_INVALID_INPUT,
    TICK_MAX_ITER,
    TICK_OPTIMAL,
    TICK_RELAXED,
)

if TYPE_CHECKING:
    from .scenario import Scenario

__all__ = ["compute_metrics", "metrics_from_acc", "clip_floor", "TRANSIENT_S", "SETTLE_S",
           "AFTER_SETTLE"]

# TRANSIENT_S (0.1 s), SETTLE_S (0.3 s) and CLIP_ROUNDOFF (1e-12 m/s: clips smaller than
# this are round-off of a solution that sits on the bound) are defined once, in the kernels,
# whose running metrics of a compiled run (``_accumulate``) use them too.
AFTER_SETTLE = f"max_error_after_{SETTLE_S:g}s_m"


def clip_floor(scenario: Scenario) -> float:
    """Clips at or below this (m/s) are not counted: round-off, or a solver answer within its
    own KKT tolerance of a bound (which it may overshoot by that much): ``tol`` of the
    geometry's ``length_unit``, as the controller meets it."""
    return max(CLIP_ROUNDOFF, float(scenario.tol) * scenario.geometry.length_unit)


def compute_metrics(scenario: Scenario, series: dict[str, np.ndarray], wall_s: float,
                    extra: dict) -> dict[str, float | int | str]:
    t = series["t"]
    err = np.linalg.norm(series["error"], axis=1)
    after = t > TRANSIENT_S
    eta = float(scenario.eta)
    tau_sent = series["tau"]
    tau_solver = series["tau_solver"]
    out: dict[str, float | int | str] = {
        "max_error_m": float(np.max(err)),
        "rms_error_m": float(np.sqrt(np.mean(err**2))),
        "max_error_after_transient_m": float(np.max(err[after])) if after.any() else float("nan"),
        AFTER_SETTLE: float(np.max(err[t > SETTLE_S])) if np.any(t > SETTLE_S)
        else float("nan"),
        "final_error_m": float(err[-1]),
        "max_abs_tau": float(np.max(np.abs(tau_solver))),
        "max_abs_command": float(np.max(np.abs(tau_sent))),
        "eta": eta,
        "max_bound_violation": float(max(0.0, np.max(np.abs(tau_sent)) - eta)),
        "energy": float(np.trapezoid(series["objective"], t)),
        "wall_s": float(wall_s),
        "samples": int(len(t)),
    }
    if "clip" in series:
        clip = series["clip"]
        out["clipped_ticks"] = int(np.sum(clip > clip_floor(scenario)))
        out["max_clip"] = float(np.max(clip))
    else:
        out["clipped_ticks"] = 0
        out["max_clip"] = 0.0
    if "status" in series:
        st = series["status"]
        out["relaxed_ticks"] = int(np.sum((st == TICK_RELAXED) | (st == K.TICK_INACCURATE)))
        out["max_iter_ticks"] = int(np.sum(st == TICK_MAX_ITER))
        out["invalid_input_ticks"] = int(np.sum(st == TICK_INVALID_INPUT))
        out["failed_ticks"] = int(np.sum(st == TICK_FAILED))
        out["inaccurate_ticks"] = int(np.sum(st == K.TICK_INACCURATE))
        out["state_resets"] = int(np.sum(series["state_reset"])) if "state_reset" in series \
            else 0
        bad = st != TICK_OPTIMAL
        out["max_task_residual"] = float(np.max(series["task_residual"][bad])) if bad.any() \
            else 0.0
        cond = series["cond"]
        out["max_cond"] = float(np.nanmax(cond)) if np.any(np.isfinite(cond)) else float("nan")
        thr = scenario.cond_threshold
        out["singular_ticks"] = int(np.sum(cond > thr)) if thr > 0 else 0
    if "kkt_residual" in series:
        out["max_kkt_residual"] = float(np.max(series["kkt_residual"]))
        out["mean_iterations"] = float(np.mean(series["iterations"]))
        out["max_iterations"] = int(np.max(series["iterations"]))
        gap = series["gap_to_exact"]
        if np.all(np.isnan(gap)):
            out["max_gap_to_exact"] = float("nan")
        else:
            out["max_gap_to_exact"] = float(np.nanmax(gap))
    for name in ("orientation", "axis"):
        key = f"{name}_error_deg"
        if key in series:
            e = series[key]
            out[f"max_{key}"] = float(np.max(e))
            out[f"max_{name}_error_after_transient_deg"] = float(np.max(e[after])) \
                if after.any() else float("nan")
    if "constraint_error" in series:
        out["max_constraint_error_m"] = float(np.max(series["constraint_error"]))
    if "leg_force" in series:
        out["max_leg_force_n"] = float(np.max(np.abs(series["leg_force"])))
    out.update(extra)
    return out


def metrics_from_acc(sc: Scenario, acc: np.ndarray, wall_s: float) -> dict[str, float | int | str]:
    """The metrics of :func:`compute_metrics` from the running sums that the compiled loop
    keeps when no series is recorded (``record="metrics"``: ``_kernels.loops._accumulate``,
    layout ``ACC_*``); the same keys, equal to round-off (tests/test_engine.py)."""
    n = int(acc[K.ACC_TICKS])
    eta = float(sc.eta)
    return {
        "max_error_m": float(acc[K.ACC_ERR_MAX]),
        "rms_error_m": float(np.sqrt(acc[K.ACC_ERR_SQ] / max(n, 1))),
        "max_error_after_transient_m": float(acc[K.ACC_ERR_MAX_AFTER])
        if acc[K.ACC_AFTER_ANY] else float("nan"),
        AFTER_SETTLE: float(acc[K.ACC_ERR_MAX_SETTLE])
        if np.any(np.arange(n) * (1.0 / sc.rate) > SETTLE_S) else float("nan"),
        "final_error_m": float(acc[K.ACC_ERR_FINAL]),
        "max_abs_tau": float(acc[K.ACC_TAU_SOLVER_MAX]),
        "max_abs_command": float(acc[K.ACC_TAU_SENT_MAX]),
        "eta": eta,
        "max_bound_violation": float(max(0.0, acc[K.ACC_TAU_SENT_MAX] - eta)),
        "energy": float(acc[K.ACC_ENERGY]),
        "wall_s": float(wall_s),
        "samples": n,
        "clipped_ticks": int(acc[K.ACC_CLIPPED]),
        "max_clip": float(acc[K.ACC_CLIP_MAX]),
        "max_kkt_residual": float(acc[K.ACC_KKT_MAX]),
        "mean_iterations": float(acc[K.ACC_ITER_SUM] / max(n, 1)),
        "max_iterations": int(acc[K.ACC_ITER_MAX]),
        "max_gap_to_exact": float("nan"),
        "relaxed_ticks": int(acc[K.ACC_RELAXED]),
        "max_iter_ticks": int(acc[K.ACC_MAX_ITER_TICKS]),
        "invalid_input_ticks": int(acc[K.ACC_INVALID_INPUT]),
        "failed_ticks": int(acc[K.ACC_FAILED]),
        "inaccurate_ticks": int(acc[K.ACC_INACCURATE]),
        "state_resets": int(acc[K.ACC_STATE_RESETS]),
        "max_task_residual": float(acc[K.ACC_TASK_MAX]),
        "max_cond": float(acc[K.ACC_COND_MAX]),
        "singular_ticks": int(acc[K.ACC_SINGULAR]),
        **_angles_from_acc(sc, acc),
    }


def _angles_from_acc(sc: Scenario, acc: np.ndarray) -> dict[str, float]:
    """A task stack's orientation and axis errors (degrees) from the running maxima, for
    the stacks whose series would have them (:func:`~stewart_dnn.tasks.task_errors`)."""
    names = {n for t in sc.tasks for n in t.error_names}
    after = bool(acc[K.ACC_AFTER_ANY])
    out = {}
    for name, mx, af in (("orientation", K.ACC_ORIENT_MAX, K.ACC_ORIENT_AFTER),
                         ("axis", K.ACC_AXIS_MAX, K.ACC_AXIS_AFTER)):
        if f"{name}_error_deg" in names:
            out[f"max_{name}_error_deg"] = float(np.degrees(acc[mx]))
            out[f"max_{name}_error_after_transient_deg"] = float(np.degrees(acc[af])) \
                if after else float("nan")
    return out
