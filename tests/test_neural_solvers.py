"""The neural solvers of eq (23) the paper argues against (docs/neural-solvers.md): each
network's derivative against its defining energy or map, its rest point against daqp on
random instances (active bounds included), the penalty's σ-law, runs in the loop."""

import numpy as np
import pytest

from stewart_dnn.controller import Controller, ControllerOptions
from stewart_dnn.limits import LegSpeedLimit
from stewart_dnn.plants import KinematicPlant
from stewart_dnn.qp import RedundancyQP
from stewart_dnn.run import simulate, simulate_batch
from stewart_dnn.scenario import Scenario
from stewart_dnn.solvers import NEURAL, solve
from stewart_dnn.solvers import neural as N

from .instances import random_instance

SEEDS = (1, 2, 4, 5, 7)


def _fd_grad(f, z, h=1e-6):
    g = np.empty_like(z)
    for i in range(z.size):
        e = np.zeros_like(z)
        e[i] = h
        g[i] = (f(z + e) - f(z - e)) / (2 * h)
    return g


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_penalty_gradient_is_that_of_its_energy(seed):
    qp, _ = random_instance(seed, extra_limit=True)
    rng = np.random.default_rng(seed)
    z = rng.normal(size=12) * 0.3
    for sigma in (10.0, 1e3):
        g = N.penalty_gradient_arrays(z, qp, sigma)
        fd = _fd_grad(lambda v, s=sigma: N.penalty_energy_arrays(v, qp, s), z)
        assert np.max(np.abs(g - fd)) <= 1e-6 * max(1.0, np.max(np.abs(g)))


def _lvi_H_p(qp):
    n = 18 + qp.m + qp.k
    p = N.lvi_map_arrays(np.zeros(n), qp)
    H = np.array([N.lvi_map_arrays(e, qp) - p for e in np.eye(n)]).T
    return H, p


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_lvi_map_is_the_kkt_lvi_and_its_derivative_the_primal_dual_network(seed):
    qp, _ = random_instance(seed, extra_limit=True)
    H, p = _lvi_H_p(qp)
    n, m, k = H.shape[0], qp.m, qp.k
    # H + Hᵀ = 2 diag(Q, 0): the LVI is monotone (the network's convergence condition)
    S = H + H.T
    Q = np.zeros((n, n))
    Q[:6, :6], Q[6:12, 6:12] = 2 * qp.L1, 2 * qp.L2
    assert np.max(np.abs(S - Q)) <= 1e-12
    # at daqp's optimum y* the map meets the LVI's conditions: first blocks zero, b − Bτ ⊥ μ
    ex = solve(qp, "exact")
    y = np.concatenate([ex.pose_rate, ex.tau, ex.lambda1, ex.lambda2, ex.mu])
    F = H @ y + p
    assert np.max(np.abs(F[:18 + m])) <= 1e-9
    assert np.min(F[18 + m:]) >= -1e-9 and np.max(np.abs(F[18 + m:] * ex.mu)) <= 1e-9
    rng = np.random.default_rng(seed)
    y = rng.normal(size=n)
    w = y - (H @ y + p)
    w[18 + m:] = np.maximum(w[18 + m:], 0.0)
    want = (np.eye(n) + H.T) @ (w - y) / 0.5
    assert np.allclose(N.lvi_derivative_arrays(y, qp, 0.5), want, rtol=1e-12, atol=1e-12)
    assert k == qp.B.shape[0]


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_sdnn_derivative_is_liu_wang_for_eq_23(seed):
    qp, _ = random_instance(seed, extra_limit=True)
    # Liu–Wang's P, s written out with numpy's inverses (the kernel uses Cholesky solves)
    Q = np.zeros((12, 12))
    Q[:6, :6], Q[6:, 6:] = qp.L1, qp.L2
    A = np.block([[qp.A1, -np.eye(6)], [qp.A2, np.zeros((qp.m, 6))]])
    d = np.r_[np.zeros(6), qp.alpha]
    c = np.r_[-qp.L1 @ qp.pose_rate_ref, np.zeros(6)]
    E = np.hstack([np.zeros((qp.k, 6)), qp.B])
    Qi = np.linalg.inv(Q)
    Si = np.linalg.inv(A @ Qi @ A.T)
    P = Qi - Qi @ A.T @ Si @ A @ Qi
    s = Qi @ A.T @ Si @ d - P @ c
    u = np.random.default_rng(seed).normal(size=qp.k)
    v = E @ P @ E.T @ u + E @ s
    want = (np.minimum(v - u, qp.b) - v) / 0.1
    assert np.allclose(N.sdnn_derivative_arrays(u, qp, 0.1), want, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("method", ["lvi", "sdnn"])
@pytest.mark.parametrize("seed", SEEDS)
def test_exact_networks_rest_at_the_daqp_optimum(method, seed):
    qp, eta = random_instance(seed, extra_limit=seed % 2 == 1)
    ex = solve(qp, "exact")
    assert np.any(np.abs(np.abs(ex.tau) - eta) < 1e-9)  # some bound is active
    sol = solve(qp, method, tol=1e-12, max_iter=5_000_000)
    assert sol.status == "optimal"
    scale = np.max(np.abs(ex.tau))
    assert np.max(np.abs(sol.tau - ex.tau)) <= 1e-9 * scale
    assert np.max(np.abs(sol.pose_rate - ex.pose_rate)) <= 1e-9 * np.max(np.abs(ex.pose_rate))
    assert np.allclose(sol.mu, ex.mu, atol=1e-8 * max(1.0, np.max(ex.mu)))


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_penalty_gap_shrinks_as_one_over_sigma(seed):
    qp, _ = random_instance(seed)
    ex = solve(qp, "exact")
    sigmas = np.array([1e2, 1e3, 1e4])
    gaps = []
    for sigma in sigmas:
        sol = solve(qp, "penalty", sigma=sigma, tol=1e-11, max_iter=5_000_000)
        assert sol.status == "approximate"  # at its own rest point, which is not the optimum
        gaps.append(np.max(np.abs(sol.tau - ex.tau)))
    gaps = np.array(gaps)
    assert np.all(np.diff(gaps) < 0)
    slope = np.polyfit(np.log(sigmas[1:]), np.log(gaps[1:]), 1)[0]
    assert -1.1 <= slope <= -0.9


def _published(qp):
    """Eq (23) as a QP over ``z = (π̇, τ)``, written out from the paper: ``½(π̇ − π̇_r)ᵀΛ1
    (π̇ − π̇_r) + ½τᵀΛ2τ`` (23a, note 9) subject to ``A1π̇ − τ = 0`` (23b), ``A2π̇ = α``
    (23c), ``Bτ ≤ b`` (23d): ``Q``, the linear term ``c``, ``A z = d``, ``E z ≤ b``."""
    Q = np.zeros((12, 12))
    Q[:6, :6], Q[6:, 6:] = qp.L1, qp.L2
    c = np.r_[-qp.L1 @ qp.pose_rate_ref, np.zeros(6)]
    A = np.block([[qp.A1, -np.eye(6)], [qp.A2, np.zeros((qp.m, 6))]])
    d = np.r_[np.zeros(6), qp.alpha]
    E = np.hstack([np.zeros((qp.k, 6)), qp.B])
    return Q, c, A, d, E


def _with_reference(qp, seed):
    """``qp`` with a preferred pose rate ``π̇_r ≠ 0`` (note 9), its weights general SPD."""
    ref = 0.05 * np.random.default_rng(100 + seed).normal(size=6)
    return RedundancyQP(qp.A1, qp.A2, qp.alpha, qp.B, qp.b, qp.L1, qp.L2, pose_rate_ref=ref)


def _kc_minimiser(qp, s):
    """The minimiser of Kennedy–Chua's energy [32] for eq (23), ``f(z) + s/2 Σ g_j(z)⁺²``
    with each equality two inequalities (so ``s/2 ‖Az − d‖²``), by Newton on its active
    set (the energy is piecewise quadratic and strictly convex)."""
    Q, c, A, d, E = _published(qp)
    act = np.zeros(qp.k, dtype=bool)
    for _ in range(100):
        Ea = E[act]
        z = np.linalg.solve(Q + s * A.T @ A + s * Ea.T @ Ea,
                            -c + s * A.T @ d + s * Ea.T @ qp.b[act])
        new = E @ z - qp.b > 0
        if np.array_equal(new, act):
            grad = Q @ z + c + s * A.T @ (A @ z - d) + s * E.T @ np.maximum(E @ z - qp.b, 0)
            return z, grad
        act = new
    raise AssertionError("the active set did not settle")


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_kennedy_chua_rests_at_the_minimiser_of_its_published_energy(seed):
    qp = _with_reference(random_instance(seed, extra_limit=True)[0], seed)
    s = 300.0
    z, grad = _kc_minimiser(qp, s)
    assert np.max(np.abs(grad)) <= 1e-9 * s
    sol = solve(qp, "kennedy_chua", sigma=s, tol=1e-11, max_iter=5_000_000)
    assert sol.status == "approximate" and sol.method == "kennedy_chua"
    assert np.max(np.abs(sol.state - z)) <= 1e-8 * np.max(np.abs(z))
    # and it is not the optimum: the penalty's O(1/s) offset
    ex = solve(qp, "exact")
    assert np.max(np.abs(sol.tau - ex.tau)) > 1e-6 * np.max(np.abs(ex.tau))


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_sdnn_rest_point_meets_liu_wangs_state_equation_and_its_output_is_the_optimum(seed):
    qp = _with_reference(random_instance(seed, extra_limit=True)[0], seed)
    Q, c, A, d, E = _published(qp)
    # Liu–Wang [23]: x = P Eᵀ u + s with P = Q⁻¹ − Q⁻¹Aᵀ(AQ⁻¹Aᵀ)⁻¹AQ⁻¹,
    # s = Q⁻¹Aᵀ(AQ⁻¹Aᵀ)⁻¹d − P c; at rest E x = g(E x − u), g the projection on (−∞, b]
    Qi = np.linalg.inv(Q)
    Si = np.linalg.inv(A @ Qi @ A.T)
    P = Qi - Qi @ A.T @ Si @ A @ Qi
    s = Qi @ A.T @ Si @ d - P @ c
    sol = solve(qp, "sdnn", tol=1e-12, max_iter=5_000_000)
    assert sol.status == "optimal"
    u = sol.state
    x = P @ E.T @ u + s
    v = E @ x
    assert np.max(np.abs(np.minimum(v - u, qp.b) - v)) <= 1e-9 * max(1.0, np.max(np.abs(u)))
    assert np.allclose(x, np.r_[sol.pose_rate, sol.tau], rtol=0, atol=1e-12)
    ex = solve(qp, "exact")
    assert np.max(np.abs(x[6:] - ex.tau)) <= 1e-8 * np.max(np.abs(ex.tau))
    assert np.max(np.abs(x[:6] - ex.pose_rate)) <= 1e-8 * np.max(np.abs(ex.pose_rate))


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_lvi_rest_point_is_the_projection_equations_fixed_point(seed):
    qp = _with_reference(random_instance(seed, extra_limit=True)[0], seed)
    Q, c, A, d, E = _published(qp)
    n_eq, k = A.shape[0], qp.k
    # the LVI of eq (23)'s KKT conditions over y = (z, λ, μ), Ω = R^(12+6+m) × R^k_+:
    # H = [[Q, −Aᵀ, Eᵀ], [A, 0, 0], [−E, 0, 0]], p = (c, −d, b); at rest y = P_Ω(y − Hy − p)
    H = np.block([[Q, -A.T, E.T], [A, np.zeros((n_eq, n_eq + k))],
                  [-E, np.zeros((k, n_eq + k))]])
    p = np.r_[c, -d, qp.b]
    sol = solve(qp, "lvi", tol=1e-12, max_iter=5_000_000)
    assert sol.status == "optimal"
    y = sol.state
    w = y - (H @ y + p)
    w[12 + n_eq:] = np.maximum(w[12 + n_eq:], 0.0)
    assert np.max(np.abs(w - y)) <= 1e-10 * max(1.0, np.max(np.abs(y)))
    ex = solve(qp, "exact")
    assert np.max(np.abs(y[6:12] - ex.tau)) <= 1e-8 * np.max(np.abs(ex.tau))
    assert np.max(np.abs(y[:6] - ex.pose_rate)) <= 1e-8 * np.max(np.abs(ex.pose_rate))


def test_penalty_step_shrinks_like_one_over_sigma():
    qp, _ = random_instance(2)
    s = np.array([N.penalty_step(qp, sig) for sig in (1e2, 1e4, 1e6)])
    assert np.allclose(s[:-1] / s[1:], 100.0, rtol=0.05)


def test_options_are_checked_and_a_wrong_warm_state_refused():
    qp, _ = random_instance(1)
    with pytest.raises(ValueError, match="sigma"):
        solve(qp, "penalty", sigma=-1.0)
    with pytest.raises(ValueError, match="eps"):
        solve(qp, "lvi", eps=0.1)
    with pytest.raises(ValueError, match="state0"):
        solve(qp, "sdnn", state0=np.zeros(3))


def test_warm_start_makes_the_next_tick_cheaper():
    sc = Scenario.load("circle")
    ctrl = Controller(sc.geometry, sc.trajectory, [LegSpeedLimit(sc.eta)], solver="lvi",
                      gain=sc.sampled_gain, options=ControllerOptions.of(max_iter=200_000))
    pose = sc.initial_pose
    ctrl.step(0.0, pose)
    first = ctrl.last.solution.iterations
    ctrl.step(0.001, pose)
    assert ctrl.last.solution.status == "optimal"
    assert ctrl.last.solution.iterations < first
    ctrl.reset()
    ctrl.step(0.001, pose)
    assert ctrl.last.solution.iterations > 0


@pytest.mark.parametrize("method", NEURAL)
def test_sampled_and_continuous_runs_on_a_short_circle(method):
    sc = Scenario.load("circle").with_overrides(duration=0.05)
    ref = simulate(sc, mode="sampled", solver="exact").metrics
    res = simulate(sc, mode="sampled", solver=method)
    mt = res.metrics
    assert res.status == "ok"
    assert mt["max_bound_violation"] == 0.0  # the command is clipped into the box
    assert abs(mt["max_error_m"] - ref["max_error_m"]) <= 1e-6
    if method in ("lvi", "sdnn"):
        assert mt["max_kkt_residual"] <= 1e-9
    cont = simulate(sc, mode="continuous", solver=method)
    assert cont.status == "ok" and cont.metrics["ode_method"] == "LSODA"
    assert cont.series["tau"].shape == (len(cont.series["t"]), 6)
    assert cont.metrics["max_error_m"] < 1e-2


def test_a_continuous_neural_run_of_a_rotary_rig_integrates_its_servo_angles():
    # one continuous engine for every network: the neural solvers' ODEs drive a rotary rig
    # through its actuation (r are servo angles), as the dual network's does
    sc = Scenario.load("rotary").with_overrides(duration=0.02)
    res = simulate(sc, mode="continuous", solver="sdnn")
    ref = simulate(sc, mode="continuous", solver="dnn")
    assert res.status == "ok" and res.metrics["max_error_m"] < 2 * ref.metrics["max_error_m"]
    np.testing.assert_allclose(res.series["r"][0], ref.series["r"][0])


def test_batch_runs_the_neural_solvers_beside_the_network():
    sc = Scenario.load("circle").with_overrides(duration=0.02)
    out = simulate_batch([sc.with_overrides(solver="sdnn"), sc.with_overrides(solver="dnn")])
    one = simulate(sc, mode="sampled", solver="sdnn")
    assert out[0].scenario.solver == "sdnn" and out[1].scenario.solver == "dnn"
    assert np.array_equal(out[0].series["tau"], one.series["tau"])
    # the network's platform of the mixed batch ticks eq (33), as its own run does
    dnn = simulate(sc, mode="sampled", solver="dnn", compare_exact=False)
    assert np.array_equal(out[1].series["tau"], dnn.series["tau"])


def _close(a, b, what):
    """Equal to 1e-12 of the larger's size (bitwise where both paths do the same flops)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(b)))) if b.size else 1.0
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * scale, err_msg=what)


# σ = 100 (not the default): the option must reach the compiled tick
@pytest.mark.parametrize("method,options,limited", [
    ("penalty", {"sigma": 100.0}, True), ("kennedy_chua", {}, True), ("lvi", {}, True),
    ("sdnn", {}, True),
    ("sdnn", {}, False),  # no limit rows (k = 0): no neurons, still the sdnn tick
])
def test_compiled_tick_equals_the_python_path(method, options, limited):
    # the compiled tick (iopt[I_SOLVER]) against the registry's solver of the same QP run
    # from Python (warm from its last state), and against the tick in two calls (the QP
    # assembled, then solved: the controller's Python path), all fed the poses of one
    # closed-loop run on the tight circle (the bound active from the start)
    sc = Scenario.load("circle")

    def make():
        return Controller(sc.geometry, sc.trajectory, [LegSpeedLimit(0.22)] if limited else [],
                          solver=method, gain=sc.sampled_gain, solver_options=options,
                          options=ControllerOptions.of(cond_threshold=0.0))

    fast, split = make(), make()
    assert fast.packed.compiled
    split._fast = False  # the Python path: prepare_packed, then the solve kernel
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    statuses = set()
    state = None
    for i in range(40):
        p, R = np.array(plant.pose.position), np.array(plant.pose.rotation)
        tau = fast.step_arrays(i * 1e-3, p, R).copy()
        np.testing.assert_array_equal(tau, split.step_arrays(i * 1e-3, p, R))
        a, c = fast.last, split.last
        pk = fast.packed
        qp = RedundancyQP.assembled(*(pk.segment(n).copy() for n in (
            "J", "A2", "alpha", "B", "b", "L1", "L2", "pose_rate_ref")))
        sb = solve(qp, method, state0=state, tol=fast.tol,
                   max_iter=fast.options.network.max_iter, **options)
        if sb.state is not None and np.all(np.isfinite(sb.state)):
            state = sb.state
        sa = a.solution
        assert (sa.status, sa.iterations, sa.method) == (sb.status, sb.iterations, sb.method)
        for key in ("tau", "pose_rate", "lambda1", "lambda2", "mu", "state"):
            _close(getattr(sa, key), getattr(sb, key), f"tick {i}: {key}")
            np.testing.assert_array_equal(getattr(sa, key), getattr(c.solution, key))
        for key in sb.kkt:
            _close(sa.kkt[key], sb.kkt[key], f"tick {i}: kkt {key}")
        _close(sa.kkt_residual, sb.kkt_residual, "kkt_residual")
        _close(a.task_residual, sb.task_residual, "task_residual")
        assert (a.clip, a.status, a.task_residual) == (c.clip, c.status, c.task_residual)
        statuses.add(a.status)
        plant.apply(tau, 1e-3)
    # the penalty networks stop at their own rest point ("approximate") or out of steps
    assert statuses <= ({"approximate", "max_iter"} if method in ("penalty", "kennedy_chua")
                        else {"optimal", "max_iter"}), statuses
    if method == "penalty":  # at σ = 100 its first tick comes to rest, the next run out
        assert statuses == {"approximate", "max_iter"}


@pytest.mark.parametrize("method", NEURAL)
def test_simulate_and_simulate_batch_run_the_neural_solvers_in_the_compiled_loop(method,
                                                                                  monkeypatch):
    from stewart_dnn import _kernels as K

    # the neural solvers' loops (compiled apart from the network's), never the Python tick
    names = ("neural_sampled_loop", "neural_batch_loop", "sampled_loop", "batch_loop")
    calls = dict.fromkeys((*names, "python_tick"), 0)

    def counting(name, fn):
        def wrapped(*args, **kwargs):
            calls[name] += 1
            return fn(*args, **kwargs)
        return wrapped

    for name in names:
        monkeypatch.setattr(K, name, counting(name, getattr(K, name)))
    monkeypatch.setattr(Controller, "_python_tick",
                        counting("python_tick", Controller._python_tick))
    sc = Scenario.load("circle").with_overrides(duration=0.02, eta=0.22, solver=method)
    res = simulate(sc, mode="sampled")
    assert list(calls.values()) == [1, 0, 0, 0, 0], calls
    out = simulate_batch([sc, sc.with_overrides(eta=0.25)])
    assert list(calls.values()) == [1, 1, 0, 0, 0], calls
    assert [r.scenario.solver for r in out] == [method, method]
    np.testing.assert_array_equal(out[0].series["tau"], res.series["tau"])
    # the loop's ticks are the controller's own, ticked one step_arrays at a time
    slow = simulate(sc, mode="sampled", loop="python")
    for key in ("tau", "tau_solver", "kkt_residual", "iterations", "status", "mu"):
        _close(res.series[key], slow.series[key], key)


def test_a_sweep_takes_the_neural_solvers_as_an_axis_in_both_modes(tmp_path):
    from stewart_dnn.sweep import load_spec
    from stewart_dnn.sweep.run import run_chunk

    path = tmp_path / "s.toml"
    path.write_text('base = "circle"\n[set]\nduration = 0.02\n[axes]\n'
                    'mode = ["sampled", "continuous"]\nsolver = ["dnn", "sdnn", "penalty"]\n')
    cells = load_spec(path).cells()
    assert len(cells) == 6
    rows = run_chunk([(c.cell_id, c.scenario, False) for c in cells
                      if c.scenario.solver != "dnn"])
    assert [r["status"] for r in rows] == ["ok"] * 4


@pytest.mark.parametrize("method", ["penalty", "kennedy_chua"])
def test_a_continuous_penalty_network_passes_the_squares_corners(method):
    # At the square's corners (t = 0.3, 0.6, ... s) the reference velocity jumps; LSODA on
    # a stiff penalty network then stepped on the spot one ulp before the corner, for ever
    # (ODEPACK's "t + h = t" is a warning). It is started again just past the jump.
    from stewart_dnn.run.continuous import RESTART_SKIP

    sc = Scenario.load("square").with_overrides(duration=1.25)
    res = simulate(sc, mode="continuous", solver=method)
    mt = res.metrics
    assert res.status == "ok" and mt["ode_restarts"] >= 1
    assert len(res.series["t"]) == 1251 and res.series["t"][-1] == 1.25  # every sample
    assert mt["max_error_m"] < 1e-4  # the penalty's O(1/σ) error, no blow-up at a restart
    assert RESTART_SKIP * sc.eps <= 1e-11  # the time skipped is far below a sample
    # the paper's network takes the corners without a restart
    assert simulate(sc, mode="continuous").metrics["ode_restarts"] == 0


def test_cli_simulate_takes_the_neural_solvers_and_saves_their_sigma(tmp_path):
    import json

    from stewart_dnn import cli
    from stewart_dnn.solvers.neural import SIGMA

    for method, options in (("penalty", {"sigma": SIGMA}), ("sdnn", {})):
        d = tmp_path / method
        assert cli.main(["simulate", "circle", "--mode", "sampled", "--solver", method,
                         "--duration", "0.01", "--out", str(d)]) == 0
        meta = json.loads((d / "metrics.json").read_text())
        assert (meta["solver"], meta["solver_options"]) == (method, options)
    for method in NEURAL:  # every one on the command line
        assert cli.build_parser().parse_args(["simulate", "circle", "--solver",
                                              method]).solver == method
