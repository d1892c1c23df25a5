"""The compiled engine: loops and batches equal the step-by-step path; ticks allocate
nothing; numba's cache serves a second process."""

import json
import subprocess
import sys
import textwrap
import tracemalloc

import numpy as np
import pytest

from stewart_dnn import Controller, Geometry, KinematicPlant, Scenario, simulate
from stewart_dnn import _kernels as K
from stewart_dnn._kernels.layout import equilibrium_work
from stewart_dnn.bench import allocations_per_tick
from stewart_dnn.run import simulate_batch
from stewart_dnn.trajectories import Circle, FromFunction, Infinity, Square

SERIES_KEYS = ("p", "tau", "tau_solver", "r", "lambda1", "lambda2", "mu", "objective",
               "kkt_residual", "iterations", "clip")


def test_each_constant_is_defined_once():
    # the Python side imports the kernels' values (their running metrics use them too)
    from stewart_dnn import analysis, controller, geometry, kinematics, metrics, pose, scenario
    from stewart_dnn.analysis import batch

    assert metrics.TRANSIENT_S is K.TRANSIENT_S and metrics.SETTLE_S is K.SETTLE_S
    assert metrics.CLIP_ROUNDOFF is K.CLIP_ROUNDOFF
    assert kinematics._MIN_LENGTH is batch.MIN_LEG_LENGTH is K.MIN_LEG_LENGTH
    assert scenario.DEFAULT_COND_THRESHOLD is controller.COND_THRESHOLD
    assert analysis.MAX_CONDITION is geometry._SINGULAR_COND is geometry.SINGULAR_COND
    assert batch.ORTHO_TOL is pose._ORTHO_TOL is pose.ORTHO_TOL


@pytest.mark.parametrize("name,eta", [("circle", 0.22), ("infinity", 0.25), ("square", 0.6)])
def test_compiled_loop_equals_python_step_loop(name, eta):
    sc = Scenario.load(name)
    kw = dict(mode="sampled", solver="dnn", eta=eta, duration=0.4, compare_exact=True)
    fast = simulate(sc, **kw)
    slow = simulate(sc, loop="python", **kw)
    for key in SERIES_KEYS + ("gap_to_exact",):
        np.testing.assert_allclose(fast.series[key], slow.series[key], rtol=0, atol=1e-12,
                                   err_msg=key)
    for key, v in slow.metrics.items():
        if key not in ("wall_s", "gap_to_exact_s") and isinstance(v, float):  # timings
            assert fast.metrics[key] == pytest.approx(v, rel=1e-9, abs=1e-12), key


def _mixed_scenarios() -> list[Scenario]:
    rng = np.random.default_rng(7)
    base = {n: Scenario.load(n) for n in ("circle", "infinity", "square")}
    out = []
    for i in range(22):
        sc = base[("circle", "infinity", "square")[i % 3]]
        kw = dict(duration=0.3, rate=1000.0, eta=float(rng.uniform(0.2, 0.6)),
                  sampled_gain=float(rng.uniform(0, 80)), eps=float(rng.uniform(1e-3, 1e-2)))
        if i % 4 == 1:
            g = Geometry.symmetric(float(rng.uniform(0.6, 0.9)), float(rng.uniform(0.3, 0.5)),
                                   float(rng.uniform(10, 40)), float(rng.uniform(10, 40)),
                                   home_height=1.0)
            traj = Circle([0.0, 0.0, 1.0], 0.03, 30.0, 2.0)
            sc = sc.with_overrides(geometry=g, trajectory=traj, initial_pose=None)
            sc = Scenario(**{**{f: getattr(sc, f) for f in sc.__dataclass_fields__},
                             "initial_pose": None})
        if i % 5 == 2:
            sc = sc.with_overrides(L1=np.diag(rng.uniform(0.5, 2, 6)),
                                   L2=np.diag(rng.uniform(0.5, 2, 6)))
        out.append(sc.with_overrides(**kw))
    # one that fails: a stroke the run leaves within a few ticks
    g = Geometry.paper()
    r0 = 1.0
    failing = Scenario.load("circle")
    from stewart_dnn import leg_lengths
    r = leg_lengths(g, failing.initial_pose)
    g2 = Geometry(g.base_points, g.platform_points, stroke=(float(r.min()) - 1e-4,
                                                         float(r.max()) + 1e-4),
                  home_height=r0)
    out.insert(5, failing.with_overrides(geometry=g2, duration=0.3, rate=1000.0))
    return out


@pytest.fixture(scope="module")
def mixed():
    return _mixed_scenarios()


def test_batch_equals_singles(mixed):
    batch = simulate_batch(mixed, record="series")
    assert len(batch) == len(mixed) >= 20
    failed = [r for r in batch if r.status != "ok"]
    assert len(failed) == 1 and "stroke" in failed[0].message
    for sc, res in zip(mixed, batch, strict=True):
        if res.status != "ok":
            assert 0 < len(res.series["t"]) < 301
            continue
        single = simulate(sc, mode="sampled", solver="dnn", compare_exact=False)
        for key in ("p", "tau"):
            np.testing.assert_allclose(res.series[key], single.series[key], rtol=0, atol=1e-9)
        assert res.metrics["max_error_m"] == pytest.approx(single.metrics["max_error_m"],
                                                           rel=1e-9)


def test_batch_metrics_mode_equals_series_mode(mixed):
    a = simulate_batch(mixed[:8], record="metrics")
    b = simulate_batch(mixed[:8], record="series", threads=1)
    for ra, rb in zip(a, b, strict=True):
        assert ra.series == {}
        assert ra.status == rb.status
        for key, v in rb.metrics.items():
            if key in ("wall_s", "max_gap_to_exact"):
                continue
            assert ra.metrics[key] == pytest.approx(v, rel=1e-9, abs=1e-15, nan_ok=True), key


def test_batch_rejects_mismatched_rates():
    from stewart_dnn import ScenarioError

    a = Scenario.load("circle")
    with pytest.raises(ScenarioError, match="rate and duration"):
        simulate_batch([a, a.with_overrides(rate=500.0)])
    with pytest.raises(ScenarioError, match="record"):
        simulate_batch([a], record="all")


def test_step_arrays_allocates_nothing_per_tick():
    sc = Scenario.load("circle")
    ctrl = Controller(sc.geometry, sc.trajectory, sc.limits, gain=50.0)
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    p, R = np.array(plant.pose.position), np.array(plant.pose.rotation)
    for i in range(50):  # warm-up: compile, first buffers
        ctrl.step_arrays(i * 1e-3, p, R)
    tracemalloc.start()
    snap0 = tracemalloc.take_snapshot()
    for i in range(50, 1050):
        ctrl.step_arrays(i * 1e-3, p, R)
    snap1 = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(s.size_diff for s in snap1.compare_to(snap0, "filename") if s.size_diff > 0)
    assert grown < 16_000, grown  # 1000 ticks: under 16 bytes a tick on average


def test_compiled_ticks_allocate_nothing():
    # numba's own counter (a real-time tick must not call malloc): the compiled loop, the
    # batch, and step_arrays + apply beyond boxing their arguments; feasible, relaxed
    # (infeasible task) and failed-leg ticks, and a neural solver's (the LVI network's)
    counts = allocations_per_tick(ticks=100)
    flat = {(path, case): v for path, cases in counts.items() for case, v in cases.items()}
    assert len(flat) == 12 and all(v == 0 for v in flat.values()), flat


def test_step_and_step_arrays_agree_and_tick_is_frozen():
    sc = Scenario.load("infinity")
    c1 = Controller(sc.geometry, sc.trajectory, sc.limits, gain=50.0)
    c2 = Controller(sc.geometry, sc.trajectory, sc.limits, gain=50.0)
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    pose = plant.pose
    for i in range(20):
        t1 = c1.step(i * 1e-3, pose)
        t2 = c2.step_arrays(i * 1e-3, np.array(pose.position), np.array(pose.rotation))
        np.testing.assert_array_equal(t1, t2)
        pose = plant.apply(t1, 1e-3)
    tick = c1.last
    assert tick is c1.last  # built once
    with pytest.raises(AttributeError):
        tick.solution.status = "x"
    assert tick.solution.ok and tick.solution.kkt_residual <= 1e-9


def test_step_checks_its_arguments():
    sc = Scenario.load("circle")
    ctrl = Controller(sc.geometry, sc.trajectory, sc.limits)
    with pytest.raises(ValueError, match="pose"):
        ctrl.step(0.0, None)
    with pytest.raises(ValueError, match="position"):
        ctrl.step_arrays(0.0, [0, 0], np.eye(3))
    with pytest.raises(ValueError, match="t:"):
        ctrl.step_arrays("0", np.zeros(3), np.eye(3))
    # a NaN pose or time is a value, not a type: the tick refuses it (tests/test_poison.py)
    with pytest.warns(RuntimeWarning, match="NaN or infinite"):
        ctrl.step_arrays(0.0, np.array([np.nan, 0, 1.0]), np.eye(3))
    assert ctrl.last.status == "invalid_input"
    ctrl.step_arrays(float("nan"), np.zeros(3), np.eye(3))
    assert ctrl.last.status == "invalid_input"


@pytest.mark.parametrize("traj", [Circle([0.1, 0, 1], 0.2, 30, 1.5),
                                  Infinity([0, 0.1, 1], 0.1, 45, 3.0),
                                  Square([0, 0, 1], 0.1, 60, 0.3)])
def test_scalar_trajectory_path_matches_vectorised(traj):
    ts = np.linspace(0, 3.1, 311)
    P, V = traj(ts)
    p, v = np.empty(3), np.empty(3)
    for i, t in enumerate(ts):
        traj.at_into(float(t), p, v)
        np.testing.assert_allclose(p, P[i], atol=1e-15)
        np.testing.assert_allclose(v, V[i], atol=1e-14)


def test_max_eigenvalue_matches_lapack():
    rng = np.random.default_rng(3)
    for n in (1, 2, 5, 12, 21, 33):
        for _ in range(30):
            Z = rng.normal(size=(n, min(n, 12))) * rng.uniform(0.1, 10)
            M = Z @ Z.T
            lm = K.max_eigenvalue(M, np.empty((n, n)), 0.0)
            assert lm == pytest.approx(np.linalg.eigvalsh(M)[-1], rel=1e-13)


@pytest.mark.slow
def test_second_process_uses_the_cache():
    """A second process loads every kernel it runs from numba's cache: each dispatcher that
    got a signature there got it as a cache hit, none was compiled (numba's own counters,
    not the wall time, which a busy machine stretches)."""
    code = textwrap.dedent("""
        import json, sys
        import numpy as np
        from numba.core.dispatcher import Dispatcher
        from stewart_dnn import Controller, Scenario
        sc = Scenario.load("circle")
        c = Controller(sc.geometry, sc.trajectory, sc.limits, gain=50.0)
        c.step_arrays(0.0, np.array(sc.initial_pose.position),
                      np.array(sc.initial_pose.rotation))
        seen, stats = set(), {}
        for name, mod in list(sys.modules.items()):
            if not name.startswith("stewart_dnn"):
                continue
            for obj in vars(mod).values():
                if isinstance(obj, Dispatcher) and id(obj) not in seen and obj.signatures:
                    seen.add(id(obj))
                    s = obj.stats
                    stats[obj.py_func.__qualname__] = (sum(s.cache_hits.values()),
                                                       sum(s.cache_misses.values()))
        print(json.dumps(stats))
    """)
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)  # warm
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout
    stats = json.loads(out)
    assert stats, "the tick ran no compiled kernel"
    compiled = {name: misses for name, (_, misses) in stats.items() if misses}
    assert not compiled, f"compiled again in a second process: {compiled}"
    assert all(hits > 0 for hits, _ in stats.values()), stats


def _tick_matrices(name="circle", eta=0.22, ticks=300):
    """(M, Gm) of each tick of a sampled run, rebuilt from its recorded poses."""
    sc = Scenario.load(name).with_overrides(eta=eta, duration=ticks * 1e-3)
    ctrl = Controller(sc.geometry, sc.trajectory, sc.limits, gain=sc.sampled_gain)
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    pose, out = plant.pose, []
    for i in range(ticks):
        pose = plant.apply(ctrl.step_arrays(i * 1e-3, pose.position, pose.rotation), 1e-3)
        out.append((ctrl._v["M"].copy(), ctrl._v["gram"].copy()))
    return out


def test_tick_step_bound_brackets_the_top_eigenvalue():
    dyn = np.zeros(K.D_SIZE)
    bracketed = 0
    for M, Gm in _tick_matrices():
        before = dyn[K.D_LMAX]
        s, ub = K.tick_step_size(M, Gm, dyn, np.empty(K.step_size_work(M.shape[0])))
        lmax = np.linalg.eigvalsh(M)[-1]
        assert lmax <= ub * (1 + 1e-13)  # an upper bound: the step is a safe one
        assert ub <= lmax * (1 + K.STEP_BRACKET) * (1 + 1e-13)  # and a tight one
        assert s == min(1.0, 1.0 / ub)
        bracketed += before > 0 and ub != lmax
    assert bracketed > 250  # the cheap bracket, not the eigenvalue, on nearly every tick


def test_condition_number_warm_equals_cold():
    sc = Scenario.load("infinity")
    res = simulate(sc.with_overrides(duration=0.3), mode="sampled", compare_exact=False)
    from stewart_dnn import Pose, jacobian
    from stewart_dnn.pose import paper_euler_matrix

    s = res.series
    for i in (0, 1, 150, 299):
        J = jacobian(sc.geometry, Pose(s["p"][i], paper_euler_matrix(s["theta"][i])))
        assert s["cond"][i] == pytest.approx(np.linalg.cond(J), rel=1e-10)
        assert K.jacobian_condition(J) == pytest.approx(np.linalg.cond(J), rel=1e-10)


def test_equilibrium_resumed_equals_one_run():
    sc = Scenario.load("circle").with_overrides(eta=0.22)
    ctrl = Controller(sc.geometry, sc.trajectory, sc.limits, gain=sc.sampled_gain)
    ctrl.step_arrays(0.0, sc.initial_pose.position, sc.initial_pose.rotation)
    v = {key: val.copy() for key, val in ctrl._v.items()}  # one tick's QP
    M = v["M"]
    n = M.shape[0]
    step = 1.0 / np.linalg.eigvalsh(M)[-1]

    def run(pieces):
        """From x = 0 (a cold start), in calls of ``pieces`` steps sharing one memo."""
        x = np.zeros(n)
        pr, tau, kkt = np.empty(6), np.empty(6), np.empty(7)
        memo = np.zeros(K.polish_memo_size(n, 9), dtype=bool)
        work = np.empty(equilibrium_work(n, 9))  # scratch, as the tick passes it
        it, res = 0, np.inf
        while res > 1e-9 and it < 600:
            qp = K.TickQP(M, v["c"], v["G"], v["J"], v["A2"], v["alpha"], v["pose_rate_ref"],
                          v["B"], v["b"], v["rowleg"], v["L1"], v["L2"])
            di, res = K.equilibrium_into(x, qp, 9, step, 1e-9, min(pieces, 600 - it), 10, True,
                                         K.Answer(pr, tau, kkt), 0.0, memo, work)
            it += di
        return it, x

    it0, x0 = run(600)
    assert 40 < it0 < 600  # the polish meets the tolerance only after some blocks
    for pieces in (10, 20, 30):  # one block per call: the polish relies on the memo alone
        it, x = run(pieces)
        assert it == it0
        np.testing.assert_array_equal(x, x0)


def test_solve_free_on_a_singular_pattern_matches_least_squares():
    # a locked leg: rows +e_0 and −e_0 both active make the reduced system singular
    rng = np.random.default_rng(4)
    Z = rng.normal(size=(10, 6))
    Z[5] = -Z[4]  # two dependent rows
    M = Z @ Z.T
    c = -M @ rng.normal(size=10)  # consistent: −c lies in the range of M
    inW = np.zeros(10, dtype=bool)
    y = np.empty(10)
    K._solve_unclamped(M, c, 10, inW, y, np.empty(K.solve_unclamped_work(10)), True)
    ref = np.linalg.lstsq(M, -c, rcond=None)[0]
    np.testing.assert_allclose(M @ y, -c, atol=1e-9 * np.abs(c).max())  # a solution
    # solutions differ by null vectors of M = Z Zᵀ, which Zᵀ (hence the outputs, eq 26)
    # does not see: the same as least squares where it matters
    np.testing.assert_allclose(Z.T @ y, Z.T @ ref, atol=1e-9 * np.abs(Z.T @ ref).max())


def test_compiled_trajectory_equals_the_python_one():
    """A built-in path is evaluated inside the compiled tick; the same path given as a
    Python function (evaluated per tick in Python) gives the same commands."""
    sc = Scenario.load("square")
    py = FromFunction(lambda t: sc.trajectory(t))
    ticks = []
    for traj in (sc.trajectory, py):
        ctrl = Controller(sc.geometry, traj, sc.limits, gain=50.0)
        plant = KinematicPlant(sc.geometry, sc.initial_pose)
        pose, taus = plant.pose, []
        for i in range(700):  # past two corners
            taus.append(ctrl.step_arrays(i * 1e-3, pose.position, pose.rotation).copy())
            pose = plant.apply(taus[-1], 1e-3)
        ticks.append(np.array(taus))
    np.testing.assert_array_equal(ticks[0], ticks[1])


def test_controller_path_and_geometry_are_fixed_at_construction():
    sc = Scenario.load("circle")
    ctrl = Controller(sc.geometry, sc.trajectory, sc.limits)
    with pytest.raises(AttributeError):
        ctrl.trajectory = Circle([0, 0, 1], 0.1)
    with pytest.raises(AttributeError):
        ctrl.geometry = Geometry.paper()
    with pytest.raises(ValueError):
        sc.limits[0].eta[0] = 1.0  # a scenario's limit is shared, hence read-only


def test_network_kernels_refuse_a_non_symmetric_matrix():
    from stewart_dnn.solvers.dnn import (
        network_derivative_arrays,
        network_euler_arrays,
        polish_arrays,
    )

    M = np.eye(4)
    M[0, 1] = 0.5
    x, c = np.zeros(4), np.ones(4)
    for call in (lambda: network_derivative_arrays(x, M, c, 2, 0.01),
                 lambda: network_euler_arrays(x, M, c, 2, 0.5, 3),
                 lambda: polish_arrays(x, M, c, 2)):
        with pytest.raises(ValueError, match="symmetric"):
            call()
    S = M + M.T
    assert np.all(np.isfinite(network_euler_arrays(x, S, c, 2, 0.1, 3)))
