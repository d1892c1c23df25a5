"""End-to-end runs. Continuous runs are the paper's full experiments (they are cheap);
sampled runs are shortened where the full run adds nothing the short one does not test."""

import numpy as np
import pytest

from stewart_dnn import leg_lengths
from stewart_dnn.run import simulate
from stewart_dnn.scenario import Scenario, ScenarioError

PAPER = {"circle": 0.015, "infinity": 0.015, "square": 0.006}


@pytest.fixture(scope="module")
def continuous():
    return {name: simulate(name, mode="continuous") for name in PAPER}


@pytest.mark.parametrize("name", list(PAPER))
def test_paper_faithful_meets_paper(continuous, name):
    res = continuous[name]
    m = res.metrics
    assert m["max_error_m"] < PAPER[name]
    assert m["max_abs_tau"] <= 1.1 * m["eta"]
    # The network starts from zero and lags the moving optimum: the error is real, not zero.
    assert m["max_error_m"] > 1e-4
    assert res.series["t"][-1] == pytest.approx(res.scenario.duration)


def test_continuous_series_are_consistent(continuous):
    res = continuous["circle"]
    s = res.series
    # Legs and pose agree (the pose is the FK of the integrated legs).
    g = res.scenario.geometry
    from stewart_dnn import Pose
    from stewart_dnn.pose import paper_euler_matrix

    for i in (0, 500, 2000):
        pose = Pose(s["p"][i], paper_euler_matrix(s["theta"][i]))
        np.testing.assert_allclose(leg_lengths(g, pose), s["r"][i], atol=1e-9)
    # ṙ = τ: the leg lengths are the integral of the network's output.
    dr = np.gradient(s["r"], s["t"], axis=0)
    assert np.max(np.abs(dr[5:-5] - s["tau"][5:-5])) < 1e-3
    np.testing.assert_allclose(s["error"], s["p_d"] - s["p"])
    assert s["mu"].shape == (len(s["t"]), 12) and s["lambda2"].shape[1] == 3
    assert np.all(s["mu"] >= 0)


def sampled(name, solver="dnn", **kw):
    return simulate(name, mode="sampled", solver=solver, **kw)


@pytest.mark.parametrize("name, duration, bound", [
    ("circle", 1.0, 1e-4), ("infinity", 2.0, 1e-4), ("square", 1.0, 1e-3)])
def test_sampled_controller(name, duration, bound):
    res = sampled(name, duration=duration)
    m = res.metrics
    assert res.scenario.rate == 1000.0 and res.scenario.gain == 50.0
    assert m["max_error_after_transient_m"] < bound
    assert m["max_bound_violation"] == 0.0
    assert m["max_gap_to_exact"] < 1e-6
    assert m["max_kkt_residual"] < 1e-9
    assert np.max(np.abs(res.series["tau"])) <= res.scenario.eta


@pytest.fixture(scope="module")
def tight():
    return {s: sampled("circle", s, eta=0.22) for s in ("dnn", "pinv")}


def test_tight_bound_is_active_and_met(tight):
    res = tight["dnn"]
    m = res.metrics
    active = np.abs(np.abs(res.series["tau"]) - 0.22) < 1e-9
    assert active.any(axis=1).sum() > 100  # the bound binds on many ticks
    assert m["max_error_after_transient_m"] < 1e-4
    assert m["max_gap_to_exact"] < 1e-6
    assert m["max_bound_violation"] == 0.0


def test_pinv_exceeds_eta(tight):
    m = tight["pinv"].metrics
    assert m["max_abs_tau"] > 0.22 * 1.05
    assert m["clipped_ticks"] > 0
    assert m["max_bound_violation"] == 0.0  # ... but the command sent was clipped
    inf = sampled("infinity", "pinv", duration=2.0).metrics
    assert inf["max_abs_tau"] > 0.25 * 1.05


def test_exact_through_the_same_loop():
    a = sampled("square", "exact", duration=0.4).metrics
    b = sampled("square", "dnn", duration=0.4).metrics
    assert a["max_error_m"] == pytest.approx(b["max_error_m"], rel=1e-6)


def test_pure_network_dynamics_are_reported_honestly():
    res = sampled("circle", eta=0.22, polish=False, max_iter=300, duration=1.1)
    m = res.metrics
    assert m["max_iterations"] == 300
    assert m["max_kkt_residual"] > 1e-9  # the budget is too small near the active bound
    assert m["clipped_ticks"] > 0 and m["max_bound_violation"] == 0.0


def test_bad_mode_and_solver():
    with pytest.raises(ScenarioError, match="mode"):
        simulate("circle", mode="fast")
    with pytest.raises(ScenarioError, match="continuous mode"):
        simulate("circle", mode="continuous", solver="exact")
    with pytest.raises(ScenarioError, match="duration"):
        simulate(Scenario.load("circle"), duration=-1.0)


def test_a_run_whose_worst_case_is_over_the_time_budget_is_refused():
    # issue 27: tol = 1e-300 with max_iter = 10⁶ made every tick spend 0.21 s, unbounded
    from stewart_dnn.scenario import TIME_BUDGET_S

    sc = Scenario.load("circle").with_overrides(mode="sampled", tol=1e-300, max_iter=1_000_000,
                                                duration=100.0)
    with pytest.raises(ScenarioError, match=r"sampled\.max_iter: 1000000 steps a tick") as e:
        simulate(sc, compare_exact=False)
    msg = str(e.value)
    assert "run.duration × run.rate" in msg and f"{TIME_BUDGET_S / 3600:g} h" in msg
    with pytest.raises(ScenarioError, match=r"sampled\.max_iter"):
        simulate(sc, compare_exact=False, record="metrics")
    with pytest.raises(ScenarioError, match=r"sampled\.max_iter"):
        simulate(sc, compare_exact=False, loop="python")


def test_compiled_chunks_are_sized_by_worst_case_work():
    # a chunk's worst case (every tick out of its max_iter steps) within CHUNK_WORST_S, so
    # that a Ctrl-C, seen between chunks, is honoured within it whatever the settings
    from stewart_dnn.run import compiled
    from stewart_dnn.scenario.budgets import CHUNK_WORST_S

    seen = []
    sc = Scenario.load("circle").with_overrides(mode="sampled", max_iter=1_000_000,
                                                duration=0.01)
    packed = sc.controller().packed
    worst = compiled.worst_tick_s(packed)
    assert CHUNK_WORST_S / 3 < worst <= CHUNK_WORST_S  # one tick of 10⁶ steps fits a chunk
    per = int(CHUNK_WORST_S // worst)  # 1 or 2 ticks a chunk
    simulate(sc, compare_exact=False, progress=seen.append)
    assert len(seen) == -(-11 // per) and seen[-1] == 1.0  # 11 ticks in chunks of per
    seen.clear()
    simulate(sc.with_overrides(max_iter=5000), compare_exact=False, progress=seen.append)
    assert len(seen) == 1  # the same 11 ticks in one chunk
