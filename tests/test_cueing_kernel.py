"""The washout's compiled step (_kernels/washout.py) against the whole-log washout in numpy
and scipy (ClassicalWashout.run), and the cost it adds to a tick (stewart-dnn bench)."""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest

from stewart_dnn import Geometry
from stewart_dnn.cueing import VehicleMotion, washout_for

SCENARIOS = resources.files("stewart_dnn") / "scenarios"

# The compiled step and run() do the same floating-point operations in the same order (the
# DF2T recursion of scipy's lfilter, the zeros of the padded coefficients exact, the same
# libm asin and cos): they agree to the bit unless the compiler contracts a multiply and an
# add into one fused operation, which changes the last bit of a step and, through the
# filters' poles (|z| < 1), stays of the order of the round-off of the outputs. 1e-12 m
# and 1e-12 rad is ~10⁴ times the round-off of a 0.2 m translation and far below anything a
# rig can show.
ATOL = 1e-12


@pytest.mark.parametrize("log", ["car", "aircraft"])
@pytest.mark.parametrize("rig", ["paper", "hobby"])
def test_the_compiled_step_is_the_whole_log_washout(log, rig):
    motion = VehicleMotion.from_csv(SCENARIOS / f"cue_{log}.csv")
    washout = washout_for(Geometry.preset(rig))
    run = washout.run(motion)
    m = motion.resample(washout.dt)
    washout.reset(m.f[0], m.omega[0])
    X, A = washout.steps(m.f, m.omega)
    assert np.abs(run.translation).max() > 1e-2 * (0.15 if rig == "hobby" else 1.0)
    np.testing.assert_allclose(X, run.translation, rtol=0, atol=ATOL)
    np.testing.assert_allclose(A, run.angles, rtol=0, atol=ATOL)
    # one step at a time through the Python wrapper: the same kernel, the same numbers
    washout.reset(m.f[0], m.omega[0])
    k = slice(0, 3000)
    one = [washout.step(f, w) for f, w in zip(m.f[k], m.omega[k], strict=True)]
    np.testing.assert_array_equal(np.array([x for x, _ in one]), X[k])
    np.testing.assert_array_equal(np.array([a for _, a in one]), A[k])


def test_the_step_refuses_what_is_not_finite_and_changes_nothing():
    washout = washout_for(Geometry.paper())
    washout.reset()
    f, w = np.array([1.0, 0.0, 9.81]), np.zeros(3)
    washout.step(f, w)
    state = washout._bank.bank.copy(), washout._tilt.copy()
    with pytest.raises(ValueError, match="finite"):
        washout.step(np.array([np.nan, 0.0, 9.81]), w)
    with pytest.raises(ValueError, match="3 numbers"):
        washout.step([1.0, 0.0], w)
    np.testing.assert_array_equal(washout._bank.bank, state[0])
    np.testing.assert_array_equal(washout._tilt, state[1])
    with pytest.raises(ValueError, match="row 1: expected finite"):
        washout.steps(np.array([f, [0.0, np.inf, 9.81]]), np.zeros((2, 3)))
    twice = washout_for(Geometry.paper())  # the rows before the bad one were stepped
    twice.reset()
    twice.steps(np.array([f, f]), np.zeros((2, 3)))
    np.testing.assert_array_equal(washout._bank.bank, twice._bank.bank)
    x, a = washout.step((1.0, 0.0, 9.81), (0, 0, 0))  # any sequence of 3 numbers
    assert x.shape == a.shape == (3,) and np.all(np.isfinite(x))


def test_the_bench_part_prints_the_step_the_tick_and_their_ratio():
    from stewart_dnn.cueing.bench import cue_ticks, format_cue_ticks

    q = cue_ticks(ticks=300, runs=1)
    assert {"step_us", "loop_step_us", "tick_us", "ratio", "loop_ratio"} <= set(q)
    assert q["tick_us"] > 0 and q["loop_step_us"] > 0
    assert q["ratio"] == pytest.approx(q["step_us"] / q["tick_us"])
    text = format_cue_ticks(q)
    assert "washout step" in text and "tick" in text and "%" in text
    # the plan: two axis pairs, one QP each per 0.1 s of the 32-s log
    assert q["log_s"] == 32.0 and q["plan_steps"] == 2 * 321 and q["plan_s"] > 0
    assert "predictive plan of the whole log (642 QPs" in text
