"""stewart_dnn.metrics: the metrics of a run from its series, on series built by hand so
that every value is known (that the compiled batch's running sums give the same metrics is
tests/test_engine.py's)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from stewart_dnn.geometry import Geometry
from stewart_dnn.metrics import (
    AFTER_SETTLE,
    CLIP_ROUNDOFF,
    SETTLE_S,
    TRANSIENT_S,
    clip_floor,
    compute_metrics,
)


def _scenario(**kw):
    return SimpleNamespace(**{"eta": 0.25, "tol": 1e-9, "cond_threshold": 1e6,
                              "geometry": Geometry.paper(), "tasks": (), **kw})


def _series(n=11, duration=1.0):
    """n samples over ``duration``; the error is t m along x, so |e| = t."""
    t = np.linspace(0.0, duration, n)
    error = np.zeros((n, 3))
    error[:, 0] = t
    tau = np.full((n, 6), 0.1)
    return {"t": t, "error": error, "tau": tau, "tau_solver": tau.copy(),
            "objective": np.full(n, 2.0)}


def test_errors_over_the_run_and_after_the_transients():
    m = compute_metrics(_scenario(), _series(), wall_s=0.5, extra={})
    t = np.linspace(0.0, 1.0, 11)
    assert m["max_error_m"] == 1.0 and m["final_error_m"] == 1.0
    assert m["rms_error_m"] == pytest.approx(math.sqrt(np.mean(t**2)), rel=1e-15)
    # an error before a transient does not count in the error after it
    s = _series()
    s["error"][:, 0] = np.where(s["t"] <= TRANSIENT_S, 5.0, 0.01)
    m = compute_metrics(_scenario(), s, 0.0, {})
    assert m["max_error_m"] == 5.0 and m["max_error_after_transient_m"] == 0.01
    s["error"][:, 0] = np.where(s["t"] <= SETTLE_S, 5.0, 0.02)
    assert compute_metrics(_scenario(), s, 0.0, {})[AFTER_SETTLE] == 0.02
    assert AFTER_SETTLE == "max_error_after_0.3s_m"
    assert (m["wall_s"], m["samples"]) == (0.0, 11)


def test_a_run_shorter_than_a_transient_has_no_error_after_it():
    m = compute_metrics(_scenario(), _series(n=6, duration=0.05), 0.0, {})
    assert math.isnan(m["max_error_after_transient_m"]) and math.isnan(m[AFTER_SETTLE])
    assert m["max_error_m"] == 0.05


def test_commands_bound_and_energy():
    s = _series()
    s["tau_solver"][3, 2] = -0.4  # the solver asked for more than η ...
    s["tau"][3, 2] = -0.25        # ... and the sent command was clipped to it
    m = compute_metrics(_scenario(), s, 0.0, {})
    assert (m["max_abs_tau"], m["max_abs_command"], m["eta"]) == (0.4, 0.25, 0.25)
    assert m["max_bound_violation"] == 0.0
    s["tau"][5, 0] = 0.3
    assert compute_metrics(_scenario(), s, 0.0, {})["max_bound_violation"] == \
        pytest.approx(0.05, rel=1e-12)
    assert m["energy"] == pytest.approx(2.0, rel=1e-15)  # ∫ 2 dt over 1 s (eq 23a)


def test_clips_at_or_below_the_tolerance_are_not_counted():
    s = _series()
    s["clip"] = np.array([0, 1e-13, 1e-9, 2e-9, 0.1, 0, 0, 0, 0, 0, 0], dtype=float)
    m = compute_metrics(_scenario(tol=1e-9), s, 0.0, {})
    assert (m["clipped_ticks"], m["max_clip"]) == (2, 0.1)
    m = compute_metrics(_scenario(tol=0.0), s, 0.0, {})
    assert m["clipped_ticks"] == 3  # the round-off floor 1e-12 still holds
    m = compute_metrics(_scenario(), _series(), 0.0, {})  # a continuous run clips nothing
    assert (m["clipped_ticks"], m["max_clip"]) == (0, 0.0)


def test_clip_floor():
    assert clip_floor(_scenario(tol=1e-9)) == 1e-9
    assert clip_floor(_scenario(tol=1e-15)) == CLIP_ROUNDOFF
    mm = SimpleNamespace(length_unit=1000.0)  # a rig in millimetres: tol in its unit
    assert clip_floor(_scenario(tol=1e-9, geometry=mm)) == 1e-9 * 1000.0


def test_the_safety_record():
    s = _series(n=5)
    s["status"] = np.array([0, 1, 1, 2, 0])
    s["task_residual"] = np.array([9.0, 0.1, 0.3, 0.2, 9.0])  # only the bad ticks count
    s["cond"] = np.array([2.0, np.nan, 3e6, 5.0, 2e6])
    m = compute_metrics(_scenario(cond_threshold=2.5e6), s, 0.0, {})
    assert (m["relaxed_ticks"], m["max_iter_ticks"]) == (2, 1)
    assert m["max_task_residual"] == 0.3
    assert (m["max_cond"], m["singular_ticks"]) == (3e6, 1)
    s["status"][:] = 0
    s["cond"][:] = np.nan
    m = compute_metrics(_scenario(cond_threshold=0.0), s, 0.0, {})
    assert m["max_task_residual"] == 0.0 and math.isnan(m["max_cond"])
    assert m["singular_ticks"] == 0


def test_inaccurate_ticks_and_state_resets():
    # issue 27: an inaccurate tick (code 6) is a relaxed one, counted apart too
    s = _series(n=5)
    s["status"] = np.array([0, 1, 6, 2, 6])
    s["task_residual"] = np.array([0.0, 0.1, 0.3, 0.2, 0.4])
    s["cond"] = np.full(5, 2.0)
    s["state_reset"] = np.array([0.0, 0.0, 0.0, 1.0, 0.0])
    m = compute_metrics(_scenario(), s, 0.0, {})
    assert (m["relaxed_ticks"], m["inaccurate_ticks"], m["max_iter_ticks"]) == (3, 2, 1)
    assert m["state_resets"] == 1 and m["max_task_residual"] == 0.4
    del s["state_reset"]  # a series without it (a run from before): none
    assert compute_metrics(_scenario(), s, 0.0, {})["state_resets"] == 0


def test_solver_record_and_the_gap_to_exact():
    s = _series(n=4)
    s.update(kkt_residual=np.array([1e-12, 3e-10, 1e-11, 0.0]),
             iterations=np.array([10, 20, 30, 40]), gap_to_exact=np.full(4, np.nan))
    m = compute_metrics(_scenario(), s, 0.0, {})
    assert (m["max_kkt_residual"], m["mean_iterations"], m["max_iterations"]) == \
        (3e-10, 25.0, 40)
    assert type(m["max_iterations"]) is int and math.isnan(m["max_gap_to_exact"])
    s["gap_to_exact"] = np.array([np.nan, 1e-15, 4e-15, np.nan])
    assert compute_metrics(_scenario(), s, 0.0, {})["max_gap_to_exact"] == 4e-15


def test_plant_records_and_extra():
    s = _series(n=3)
    s.update(constraint_error=np.array([1e-6, 3e-6, 2e-6]),
             leg_force=np.array([[10.0] * 6, [-40.0] + [0.0] * 5, [20.0] * 6]))
    m = compute_metrics(_scenario(), s, 0.0, {"physics_steps": 30, "eta": "from extra"})
    assert (m["max_constraint_error_m"], m["max_leg_force_n"]) == (3e-6, 40.0)
    assert m["physics_steps"] == 30 and m["eta"] == "from extra"  # extra has the last word
    assert "max_constraint_error_m" not in compute_metrics(_scenario(), _series(), 0.0, {})
