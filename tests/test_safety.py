"""The safety promise (issue 8): commands inside every limit, bounded ticks, infeasibility
relaxed and reported, stroke and failed legs honoured."""

import numpy as np
import pytest

from stewart_dnn import Geometry, Scenario, leg_lengths, simulate
from stewart_dnn.faults import Fault
from stewart_dnn.limits import box_rows
from stewart_dnn.run import simulate_batch
from stewart_dnn.trajectories import FromFunction


@pytest.fixture(scope="module")
def infeasible():
    return simulate("circle", mode="sampled", solver="dnn", eta=0.01, duration=0.3)


def test_infeasible_circle_is_relaxed_bounded_and_reported(infeasible):
    m, s = infeasible.metrics, infeasible.series
    assert m["relaxed_ticks"] == len(s["t"]) and m["max_iter_ticks"] == 0
    assert m["max_abs_command"] <= 0.01 + 1e-12 and m["max_bound_violation"] == 0.0
    assert m["max_task_residual"] > 0.1  # the task really cannot be met
    # the network and daqp agree on the relaxed QP: the issue asks 1e-6; with the relaxed
    # primal solved on its active set (note 8) it is round-off (measured 7e-15)
    assert m["max_gap_to_exact"] <= 1e-12
    assert m["clipped_ticks"] == 0  # the solver's τ itself keeps the bound
    # bounded work: the box certificate proves the task infeasible after the probe's 20
    # steps, so even the first tick pays no detection budget (measured: 26 steps, then 1)
    assert s["iterations"][0] <= 40 and np.max(s["iterations"][1:]) <= 10
    exact = simulate("circle", mode="sampled", solver="exact", eta=0.01, duration=0.3)
    assert exact.metrics["relaxed_ticks"] == len(s["t"])
    np.testing.assert_allclose(exact.series["p"], s["p"], atol=1e-6)


def test_tracking_recovers_once_the_task_is_feasible_again():
    base = Scenario.load("circle")
    p0 = base.initial_pose.position.copy()

    def step(t):  # the reference jumps 5 cm at 0.1 s: α = K·0.05 = 2.5 m/s ≫ η for a while
        return p0 + np.array([0.05, 0.0, 0.0]) * (t >= 0.1), np.zeros(3)

    sc = base.with_overrides(trajectory=FromFunction(step), duration=0.8)
    res = simulate(sc, mode="sampled", solver="dnn", compare_exact=False)
    s = res.series
    relaxed = s["status"] == 1
    assert relaxed.any() and res.metrics["max_bound_violation"] == 0.0
    t_back = s["t"][np.flatnonzero(relaxed)[-1]]  # last relaxed tick: feasible from here on
    err = np.linalg.norm(s["error"], axis=1)
    assert np.all(err[s["t"] > t_back + 0.2] < 1e-4)


def _stroked(sc: Scenario, slack: float) -> Geometry:
    r = leg_lengths(sc.geometry, sc.initial_pose)
    g = sc.geometry
    return Geometry(g.base_points, g.platform_points, stroke=(float(r.min()) - slack,
                                                         float(r.max()) + slack),
                    home_height=float(g.home_height))


@pytest.mark.slow
def test_stroke_limit_stops_legs_at_the_stroke():
    sc = Scenario.load("circle")
    g = _stroked(sc, 2e-3)
    sc = sc.with_overrides(geometry=g, stroke=True, duration=1.0, mode="sampled")
    res = simulate(sc, solver="dnn")
    r = res.series["r"]
    lo, hi = g.stroke
    assert r.min() >= lo - 1e-12 and r.max() <= hi + 1e-12
    assert np.isclose(r.max(), hi, atol=1e-9) or np.isclose(r.min(), lo, atol=1e-9)
    assert res.metrics["relaxed_ticks"] > 0  # the path needed more stroke: reported
    # without the stroke limit the same run leaves the stroke (the test can fail)
    bad = simulate(sc.with_overrides(stroke=False), solver="dnn")
    assert bad.status == "failed" and "stroke" in bad.message
    assert 0 < len(bad.series["t"]) < len(res.series["t"])  # the ticks it ran are kept


@pytest.mark.parametrize("leg", [0, 5])
def test_locked_leg_keeps_tracking_where_the_geometry_allows(leg):
    sc = Scenario.load("circle").with_overrides(
        faults=(Fault(leg, 0.5, "locked"),), duration=1.0)
    res = simulate(sc, mode="sampled", solver="dnn", compare_exact=False)
    s = res.series
    err = np.linalg.norm(s["error"], axis=1)
    assert np.max(err[s["t"] >= 0.7]) < 1e-4
    after = s["t"] >= 0.5
    assert np.all(s["tau"][after, leg] == 0.0)  # the controller knows the leg is locked
    assert np.ptp(s["r"][after, leg]) < 1e-12  # and the plant holds it


@pytest.mark.parametrize("leg", [0, 5])
def test_locked_leg_ticks_are_polished_exact_and_cheap(leg):
    # A locked leg's two rows (τ_i ≤ 0, −τ_i ≤ 0) are both active: the rest points of that
    # pattern form a line, and the polish picks the one inside Ω (μ ≥ 0). Before, it
    # clamped a least-squares split of the pair, failed, and the network crept to the
    # tolerance: 524 steps a tick (mean, locked at 0.5 s) for leg 0, gap to daqp 2.6e-9.
    sc = Scenario.load("circle").with_overrides(
        faults=(Fault(leg, 0.3, "locked"),), duration=0.6)
    res = simulate(sc, mode="sampled", solver="dnn", compare_exact=True)
    s, after = res.series, res.series["t"] >= 0.3
    assert np.all(s["status"][after] == 0)  # "optimal"
    assert np.max(s["iterations"][after]) <= 60
    assert np.max(s["gap_to_exact"][after]) <= 1e-12


@pytest.mark.slow
def test_a_polish_with_negative_multipliers_tries_them_clamped():
    # infinity at η = 0.22: two ticks used to run out of the 5000 steps (gap to daqp
    # 7.3e-6 m/s) with a pattern one μ too large, which the network took thousands of
    # steps to leave; the polish now clamps the μ that come out negative and solves again
    sc = Scenario.load("infinity").with_overrides(eta=0.22)
    res = simulate(sc, mode="sampled", solver="dnn", compare_exact=True)
    m = res.metrics
    assert m["max_iter_ticks"] == 0 and m["max_iterations"] <= 1100
    assert m["max_gap_to_exact"] <= 1e-12


def test_locked_leg_2_degrades_gracefully():
    sc = Scenario.load("circle").with_overrides(
        faults=(Fault(2, 0.5, "locked"),), duration=1.0)
    res = simulate(sc, mode="sampled", solver="dnn", compare_exact=False)
    m, s = res.metrics, res.series
    assert m["relaxed_ticks"] > 0 and m["max_iter_ticks"] == 0
    assert m["max_bound_violation"] == 0.0
    assert np.all(np.isfinite(s["p"])) and m["max_error_m"] < 0.05  # no divergence
    # bounded: a relaxed tick is a 20-step probe plus a few active-set passes; the ticks
    # that re-decide feasibility cost at most the detection budget more
    late = s["iterations"][s["t"] > 0.6]
    assert np.max(late) <= 2 * 500 and np.mean(late) < 40


def test_slow_leg_is_honoured_by_plant_and_controller():
    sc = Scenario.load("circle").with_overrides(
        faults=(Fault(1, 0.2, "slow", eta=0.05),), duration=0.6)
    res = simulate(sc, mode="sampled", solver="dnn", compare_exact=False)
    s = res.series
    after = s["t"] >= 0.2
    assert np.max(np.abs(s["tau"][after, 1])) <= 0.05 + 1e-12
    dr = np.diff(s["r"][:, 1]) * sc.rate
    assert np.max(np.abs(dr[after[:-1]])) <= 0.05 + 1e-9


def test_faults_and_stroke_in_batch_equal_singles():
    base = Scenario.load("circle").with_overrides(duration=0.8, mode="sampled")
    scs = [base.with_overrides(faults=(Fault(2, 0.5, "locked"),)),
           base.with_overrides(faults=(Fault(0, 0.3, "slow", eta=0.1),)),
           base.with_overrides(geometry=_stroked(base, 2e-3), stroke=True),
           base.with_overrides(eta=0.01)]
    batch = simulate_batch(scs)
    for sc, b in zip(scs, batch, strict=True):
        single = simulate(sc, solver="dnn", compare_exact=False)
        np.testing.assert_allclose(b.series["tau"], single.series["tau"], atol=1e-9)
        assert b.metrics["relaxed_ticks"] == single.metrics["relaxed_ticks"]


def test_condition_number_recorded_and_thresholded():
    sc = Scenario.load("circle").with_overrides(duration=0.2, cond_threshold=1.0)
    res = simulate(sc, mode="sampled", solver="dnn", compare_exact=False)
    cond = res.series["cond"]
    J = __import__("stewart_dnn").jacobian
    from stewart_dnn import Pose
    from stewart_dnn.pose import paper_euler_matrix

    s = res.series
    want = np.linalg.cond(J(sc.geometry, Pose(s["p"][50], paper_euler_matrix(s["theta"][50]))))
    assert cond[50] == pytest.approx(want, rel=1e-8)
    assert res.metrics["singular_ticks"] == len(cond)  # every tick is above 1.0
    assert res.metrics["max_cond"] == pytest.approx(np.max(cond))


def test_cli_warns_and_strict_exits_3(capsys):
    from stewart_dnn import cli

    argv = ["simulate", "circle", "--mode", "sampled", "--eta", "0.01", "--duration", "0.05"]
    assert cli.main(argv) == 0
    assert "warning" in capsys.readouterr().err
    assert cli.main(argv + ["--strict"]) == 3
    err = capsys.readouterr().err.splitlines()
    # the warning, then the end-of-run lines a run that did not track always gets
    assert "relaxed" in err[0] and len(err) == 3
    assert "most ticks were relaxed" in err[1] and "exceeds the motion" in err[2]
    assert cli.main(["simulate", "circle", "--mode", "sampled", "--duration", "0.05",
                     "--strict"]) == 0


def _runtime_rows():
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "robustness.md").read_text()
    table = doc.split("## Hard tasks at run time")[1].split("\n- ")[0]
    cell = re.compile(r"`([^`]*)`")
    rows = []
    for line in table.splitlines():
        if line.startswith("| ") and "`stewart-dnn" in line:
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            rows.append((cells[0], cell.search(cells[1]).group(1), int(cells[2]),
                         cell.search(cells[3]).group(1)))
    return rows


@pytest.mark.slow
@pytest.mark.parametrize("row", _runtime_rows(), ids=lambda r: r[0])
def test_runtime_table(row, capsys, monkeypatch):
    import shlex
    from pathlib import Path

    from stewart_dnn import cli

    name, command, code, err_start = row
    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    assert cli.main(shlex.split(command)[1:]) == code
    err = capsys.readouterr().err
    assert err.startswith(err_start) if err_start else err == ""


def test_soak_short():
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "soak", Path(__file__).resolve().parents[1] / "scripts" / "soak.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    r = mod.soak(20_000, blocks=4, log=lambda msg: None, time_check=False)
    assert r["max_drift_m"] <= 1e-9 and r["max_command"] <= r["eta"] * (1 + 1e-12)
    assert np.isfinite(r["max_state"]) and r["max_state"] < 1e6
    assert r["rotation_drift_deg"] > 1.5  # the free rotation wanders (note 9) ...
    held = mod.soak(20_000, blocks=4, orientation_gain=1.0, log=lambda msg: None,
                    time_check=False)
    assert held["ok"] and held["rotation_drift_deg"] < 1.0  # ... and is held with k = 1


def _lp_feasible(J, A2, alpha, lo, hi):
    """Whether A2 J⁻¹ τ = α has a solution lo ≤ τ ≤ hi (scipy's LP, the reference)."""
    from scipy.optimize import linprog

    T = A2 @ np.linalg.inv(J)
    res = linprog(np.zeros(6), A_eq=T, b_eq=alpha, bounds=list(zip(lo, hi, strict=True)),
                  method="highs")
    return res.status == 0


def test_box_certificate_agrees_with_an_lp():
    from stewart_dnn import _kernels as K

    rng = np.random.default_rng(8)
    B = np.vstack([np.eye(6), -np.eye(6)])
    rowleg = box_rows(B).astype(float)
    verdicts = {K.CERT_INFEASIBLE: 0, K.CERT_FEASIBLE: 0, K.CERT_UNKNOWN: 0}
    for trial in range(400):
        J = rng.normal(size=(6, 6)) + 3 * np.eye(6)
        A2 = np.hstack([np.eye(3), rng.normal(size=(3, 3)) * (trial % 2)])
        hi = rng.uniform(0.0, 0.3, 6)
        lo = -rng.uniform(0.0, 0.3, 6)
        if trial % 5 == 0:
            hi[trial % 6] = lo[trial % 6] = 0.0  # a locked leg
        # α near the zonotope's boundary: a feasible point scaled by 0.9..1.1
        alpha = A2 @ np.linalg.solve(J, rng.uniform(lo, hi)) * rng.uniform(0.5, 3.0)
        b = np.concatenate([hi, -lo])
        v = K.box_task_certificate(J, np.ascontiguousarray(A2), alpha, B, b, rowleg,
                                   np.empty(400))
        verdicts[v] += 1
        if v != K.CERT_UNKNOWN:
            assert (v == K.CERT_FEASIBLE) == _lp_feasible(J, A2, alpha, lo, hi), trial
    assert verdicts[K.CERT_INFEASIBLE] > 50 and verdicts[K.CERT_FEASIBLE] > 50
    assert verdicts[K.CERT_UNKNOWN] == 0  # every zonotope here is three-dimensional


@pytest.mark.parametrize("m", [1, 2, 4, 5, 6])
def test_box_certificate_of_any_task_rows_agrees_with_an_lp(m):
    # issue 18: the zonotope test for a task stack of m rows (poses: 6, pointing: 5, ...)
    from stewart_dnn import _kernels as K

    rng = np.random.default_rng(20 + m)
    B = np.vstack([np.eye(6), -np.eye(6)])
    rowleg = box_rows(B).astype(float)
    verdicts = {K.CERT_INFEASIBLE: 0, K.CERT_FEASIBLE: 0, K.CERT_UNKNOWN: 0}
    for trial in range(200):
        J = rng.normal(size=(6, 6)) + 3 * np.eye(6)
        A2 = np.ascontiguousarray(rng.normal(size=(m, 6)))
        hi = rng.uniform(0.0, 0.3, 6)
        lo = -rng.uniform(0.0, 0.3, 6)
        if trial % 5 == 0 and m < 6:
            hi[trial % 6] = lo[trial % 6] = 0.0  # a locked leg (m = 6 would be flat)
        # α near the zonotope's boundary: its support point in a random direction d (the
        # box vertex T maps farthest along d), scaled by 0.5..1.5
        T = A2 @ np.linalg.inv(J)
        corner = np.where(T.T @ rng.normal(size=m) > 0, hi, lo)
        alpha = T @ corner * rng.uniform(0.5, 1.5)
        b = np.concatenate([hi, -lo])
        v = K.box_task_certificate(J, A2, alpha, B, b, rowleg, np.empty(400))
        verdicts[v] += 1
        if v != K.CERT_UNKNOWN:
            assert (v == K.CERT_FEASIBLE) == _lp_feasible(J, A2, alpha, lo, hi), trial
    assert verdicts[K.CERT_INFEASIBLE] > 20 and verdicts[K.CERT_FEASIBLE] > 20, verdicts
    assert verdicts[K.CERT_UNKNOWN] == 0  # every zonotope here is m-dimensional


def test_box_certificate_of_dependent_rows_proves_nothing_false():
    # rows that are not independent (a stack the controller refuses): the zonotope is flat,
    # and a reachable task must never be called infeasible
    from stewart_dnn import _kernels as K

    rng = np.random.default_rng(5)
    B = np.vstack([np.eye(6), -np.eye(6)])
    rowleg = box_rows(B).astype(float)
    for _ in range(100):
        J = rng.normal(size=(6, 6)) + 3 * np.eye(6)
        r = rng.normal(size=(2, 6))
        A2 = np.ascontiguousarray(np.vstack([r, r[0] + r[1]]))[[0, 1, 2, 0]]
        hi = rng.uniform(0.05, 0.3, 6)
        lo = -hi
        alpha = A2 @ np.linalg.solve(J, rng.uniform(lo, hi))
        v = K.box_task_certificate(J, A2, alpha, B, np.concatenate([hi, -lo]), rowleg,
                                   np.empty(400))
        assert v != K.CERT_INFEASIBLE


def test_box_certificate_on_a_flat_zonotope_proves_nothing_false():
    from stewart_dnn import _kernels as K

    # four locked legs: the reachable task velocities are a flat (2-D) zonotope, whose
    # slabs have support 0; a reachable task must never be called infeasible
    rng = np.random.default_rng(12)
    B = np.vstack([np.eye(6), -np.eye(6)])
    rowleg = box_rows(B).astype(float)
    for _ in range(300):
        J = rng.normal(size=(6, 6)) + 3 * np.eye(6)
        A2 = np.ascontiguousarray(np.eye(3, 6))
        hi = np.r_[0.0, 0.0, 0.0, 0.0, rng.uniform(0.05, 0.3, 2)]
        lo = -hi
        alpha = A2 @ np.linalg.solve(J, rng.uniform(lo, hi))
        v = K.box_task_certificate(J, A2, alpha, B, np.concatenate([hi, -lo]), rowleg,
                                   np.empty(400))
        assert v != K.CERT_INFEASIBLE


def test_box_certificate_does_not_apply_to_other_rows():
    from stewart_dnn import _kernels as K

    J = np.eye(6)
    A2 = np.ascontiguousarray(np.eye(3, 6))
    B = np.vstack([np.eye(6), -np.eye(6), np.ones((1, 6))])  # one general row
    b = np.full(13, 0.1)
    assert K.box_task_certificate(J, A2, np.zeros(3), B, b, box_rows(B).astype(float),
                                  np.empty(400)) \
        == K.CERT_UNKNOWN
    B = np.vstack([np.eye(6), -np.eye(6)])
    unbounded = np.concatenate([np.full(6, np.inf), np.full(6, 0.1)])
    assert K.box_task_certificate(J, A2, np.zeros(3), B, unbounded,
                                  box_rows(B).astype(float), np.empty(400)) == K.CERT_UNKNOWN


def test_task_turning_infeasible_mid_run_costs_no_detection_budget():
    # every leg slowed to 1 cm/s at 0.1 s: from then on the circle is out of reach
    sc = Scenario.load("circle").with_overrides(
        duration=0.2, faults=tuple(Fault(leg=i, at=0.1, kind="slow", eta=0.01)
                                   for i in range(6)))
    res = simulate(sc, mode="sampled", solver="dnn", compare_exact=False)
    s = res.series
    i = int(np.searchsorted(s["t"], 0.1 - 1e-9))
    assert np.all(s["status"][:i] == 0) and np.all(s["status"][i:] == 1)
    assert np.max(s["iterations"][i:]) <= 40
    assert np.max(np.abs(s["tau"][i:])) <= 0.01 + 1e-12


def test_unreachable_target_is_relaxed_bounded_and_agrees_with_daqp():
    from pathlib import Path

    sc = Scenario.load(Path(__file__).parent / "data" / "runtime" / "unreachable.toml")  # 5 m
    res = simulate(sc, mode="sampled", duration=0.3, compare_exact=True)
    m = res.metrics
    assert m["relaxed_ticks"] == 301 and m["max_iter_ticks"] == 0
    assert m["max_iterations"] <= 40  # no tick spends a budget (measured 28)
    assert m["max_gap_to_exact"] <= 1e-6  # multipliers of 1.6e8 (note 8); measured 8.0e-7
    assert m["max_abs_command"] <= sc.eta + 1e-12
    assert m["inaccurate_ticks"] == 0  # relaxed, and solved to its tolerance


def test_a_relaxed_tick_far_from_its_optimum_says_inaccurate():
    # issue 27: a target 1000 km out with gain 1e6 was "relaxed" with a KKT residual far
    # above the relaxed tolerance (the round-off allowance grows with the multipliers)
    from stewart_dnn import Controller, ControllerOptions
    from stewart_dnn import _kernels as K
    from stewart_dnn.limits import LegSpeedLimit
    from stewart_dnn.tasks import PositionTask

    g = Geometry.paper()
    p0 = np.array([0.04, 0.06, 1.05])
    far = Controller(g, [PositionTask(np.array([1e6, 0.0, 1.0]), gain=1e6)],
                     [LegSpeedLimit(0.5)], solver="dnn", options=ControllerOptions.of())
    tau = far.step_arrays(0.0, p0, np.eye(3))
    tick = far.last
    assert tick.solution.kkt_residual > K.RELAXED_TOL_FACTOR * far.tol
    assert tick.status == "inaccurate" and tick.solution.status == "inaccurate"
    assert np.all(np.abs(tau) <= 0.5)  # the command stays in the box either way
    # within reach of round-off: still "relaxed", its residual within RELAXED_TOL_FACTOR × tol
    near = Controller(g, [PositionTask(np.array([1000.0, 0.0, 1.0]))], [LegSpeedLimit(0.5)],
                      solver="dnn")
    near.step_arrays(0.0, p0, np.eye(3))
    assert near.last.status == "relaxed"
    assert near.last.solution.kkt_residual <= K.RELAXED_TOL_FACTOR * near.tol
