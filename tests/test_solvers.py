import numpy as np
import pytest

from stewart_dnn import Geometry, Pose
from stewart_dnn.limits import LegSpeedLimit
from stewart_dnn.qp import RedundancyQP
from stewart_dnn.solvers import DualNeuralNetwork, solve
from stewart_dnn.tasks import PositionTask

from .instances import random_instance

N_INSTANCES = 200


@pytest.fixture(scope="module")
def instances():
    return [random_instance(seed, extra_limit=(seed % 5 == 0))[0] for seed in range(N_INSTANCES)]


def test_instances_have_active_bounds(instances):
    # The bound is chosen between the best achievable max|τ| and the baseline's, so the
    # exact optimum must touch it: otherwise the comparison below would say nothing.
    active = 0
    for qp in instances:
        e = solve(qp, "exact")
        assert e.status == "optimal"
        active += np.max(qp.B @ e.tau - qp.b) > -1e-9
    assert active == len(instances)


@pytest.mark.slow
def test_theorem1_equilibrium_is_qp_optimum(instances):
    worst_tau, worst_kkt = 0.0, 0.0
    for qp in instances:
        d = solve(qp, "dnn", tol=1e-10)
        e = solve(qp, "exact")
        assert d.status == "optimal", d.kkt
        worst_tau = max(worst_tau, np.max(np.abs(d.tau - e.tau)))
        worst_kkt = max(worst_kkt, d.kkt_residual)
        # A rest point of eq (33): the derivative vanishes there.
        net = DualNeuralNetwork(qp)
        assert np.max(np.abs(net.derivative(d.state))) * net.eps < 1e-8
    assert worst_tau < 1e-7
    assert worst_kkt < 1e-8


def test_pure_dynamics_reach_the_optimum():
    # Without the active-set polish: identity weights, position task, the paper geometry.
    g = Geometry.paper()
    pose = Pose([-0.04, 0.14, 1.05], np.eye(3))
    qp = RedundancyQP.build(g, pose, [PositionTask([0.2, 0.1, 0.1])], [LegSpeedLimit(0.16)])
    e = solve(qp, "exact")
    assert np.max(np.abs(e.tau)) == pytest.approx(0.16)  # the bound is active
    d = solve(qp, "dnn", tol=1e-10, polish=False)
    assert d.status == "optimal"
    assert np.max(np.abs(d.tau - e.tau)) < 1e-8


def _check_lyapunov(qp, rng):
    net = DualNeuralNetwork(qp)
    M = net.M
    assert np.max(np.abs(M - M.T)) == 0.0  # ∇F symmetric (eq 45)
    ev = np.linalg.eigvalsh(M)
    assert ev[0] >= -1e-12 * ev[-1]  # and positive semi-definite (eq 46)
    x0 = rng.normal(size=net.size)
    x0[net.n_free:] = np.abs(x0[net.n_free:])  # μ ≥ 0
    _, path = net.integrate(x0, duration=300 * net.eps * net.step, return_path=True)
    f = np.array([net.lyapunov(x) for x in path])
    scale = np.maximum(np.abs(f[:-1]), 1.0)
    assert np.all(np.diff(f) <= 1e-12 * scale), np.max(np.diff(f) / scale)
    assert np.all(path[:, net.n_free:] >= 0)  # the state stays in Ω (eq 41)
    # ... and the trajectory ends at the equilibrium of Theorem 1.
    x_eq, _, res = net.equilibrium(path[-1], tol=1e-10)
    assert res <= 1e-10
    e = solve(qp, "exact")
    assert np.max(np.abs(net.output(x_eq) - e.tau)) < 1e-7
    assert net.lyapunov(x_eq) <= f[-1] + 1e-12 * max(abs(f[-1]), 1.0)


@pytest.mark.slow
def test_theorem2_lyapunov_decreases(instances):
    rng = np.random.default_rng(7)
    for qp in instances:
        _check_lyapunov(qp, rng)


def test_derivative_is_eq33_written_out(instances):
    # Eq (33a-c) typed from the paper with explicit inverses (Λ read as Λ1, errata 3).
    rng = np.random.default_rng(8)
    for qp in instances[:20]:
        net = DualNeuralNetwork(qp, eps=0.01)
        x = rng.normal(size=net.size)
        l1, l2, mu = x[:6], x[6:6 + qp.m], x[6 + qp.m:]
        iL1, iL2 = np.linalg.inv(qp.L1), np.linalg.inv(qp.L2)
        A1, A2, B, b, al = qp.A1, qp.A2, qp.B, qp.b, qp.alpha
        d1 = -iL2 @ l1 - A1 @ iL1 @ A1.T @ l1 - A1 @ iL1 @ A2.T @ l2 - iL2 @ B.T @ mu
        d2 = -A2 @ iL1 @ A1.T @ l1 - A2 @ iL1 @ A2.T @ l2 + al
        d3 = -mu + np.maximum(-B @ iL2 @ l1 + mu - B @ iL2 @ B.T @ mu - b, 0)
        np.testing.assert_allclose(net.derivative(x), np.r_[d1, d2, d3] / 0.01, atol=1e-9)
        tau = A1 @ iL1 @ A1.T @ l1 + A1 @ iL1 @ A2.T @ l2  # eq (33d)
        np.testing.assert_allclose(net.output(x), tau, atol=1e-12)
        np.testing.assert_allclose(net.pose_rate(x), iL1 @ (A1.T @ l1 + A2.T @ l2), atol=1e-12)


def test_pinv_violates_bound_where_network_and_exact_do_not(instances):
    for qp in instances[:50]:
        eta = qp.b[0]
        p = solve(qp, "pinv")
        d = solve(qp, "dnn")
        e = solve(qp, "exact")
        assert np.max(np.abs(p.tau)) > eta * (1 + 1e-3)
        assert np.max(qp.B @ d.tau - qp.b) < 1e-8
        assert np.max(qp.B @ e.tau - qp.b) < 1e-10
        # Same task, so the baseline meets the task equality exactly.
        assert p.kkt["task_equality"] < 1e-12
        # and, ignoring the bound, spends no more energy than the constrained optimum.
        assert qp.objective(p.pose_rate, p.tau) <= qp.objective(e.pose_rate, e.tau) + 1e-12


def test_pinv_is_optimal_when_bound_inactive():
    g = Geometry.paper()
    qp = RedundancyQP.build(g, g.home(), [PositionTask([0.01, 0.0, 0.0])], [LegSpeedLimit(1.0)])
    p, e = solve(qp, "pinv"), solve(qp, "exact")
    np.testing.assert_allclose(p.tau, e.tau, atol=1e-10)
    assert p.kkt_residual < 1e-12


def test_infeasible_never_nan_never_hangs():
    g = Geometry.paper()
    pose = Pose([-0.04, 0.14, 1.05], np.eye(3))
    qp = RedundancyQP.build(g, pose, [PositionTask([0.3, 0.2, 0.1])], [LegSpeedLimit(0.05)])
    e = solve(qp, "exact", rho=0)
    assert e.status == "infeasible"
    d = solve(qp, "dnn", max_iter=2000, rho=0)
    assert d.status == "max_iter"
    assert d.iterations == 2000
    assert d.kkt_residual > 1e-3
    assert np.all(np.isfinite(d.tau)) and np.all(np.isfinite(e.tau))


def test_infeasible_task_is_relaxed_by_both_solvers_alike():
    g = Geometry.paper()
    pose = Pose([-0.04, 0.14, 1.05], np.eye(3))
    qp = RedundancyQP.build(g, pose, [PositionTask([0.3, 0.2, 0.1])], [LegSpeedLimit(0.05)])
    e = solve(qp, "exact")
    d = solve(qp, "dnn", max_iter=20_000)
    assert e.status == d.status == "relaxed"
    assert d.iterations <= 20_000
    np.testing.assert_allclose(d.tau, e.tau, atol=1e-6)
    assert np.max(np.abs(d.tau)) <= 0.05 + 1e-9  # every limit kept
    assert d.task_residual == pytest.approx(e.task_residual, rel=1e-4)
    assert d.task_residual > 0.1  # the task really is not met
    # KKT of the relaxed problem, relative to its multipliers (ρ × residual ≈ 1e5 here)
    scale = max(1.0, float(np.max(np.abs(d.state))))
    assert d.kkt_residual / scale <= 1e-10 and e.kkt_residual / scale <= 1e-10
    # a feasible QP is untouched by the relaxation machinery
    ok = RedundancyQP.build(g, pose, [PositionTask([0.01, 0.0, 0.0])], [LegSpeedLimit(0.05)])
    assert solve(ok, "dnn").status == solve(ok, "exact").status == "optimal"


def test_other_backend_by_name_and_unknown_backend():
    # clarabel (an interior-point solver, in the test extra) must agree with daqp (active
    # set) to its own tolerance (~1e-8 relative): two independent exact answers.
    for seed in range(10):
        qp, _ = random_instance(seed)
        sol = solve(qp, "exact", solver="clarabel")
        assert sol.status == "optimal" and sol.method == "exact:clarabel"
        np.testing.assert_allclose(sol.tau, solve(qp, "exact").tau, atol=1e-6)
        assert sol.kkt_residual < 1e-6
    with pytest.raises(ValueError, match="not an installed qpsolvers backend"):
        solve(qp, "exact", solver="no-such-solver")
    with pytest.raises(ValueError, match="method"):
        solve(qp, "magic")
    with pytest.raises(ValueError, match="qp"):
        solve("qp")


def test_network_input_validation():
    qp, _ = random_instance(1)
    with pytest.raises(ValueError, match="eps"):
        DualNeuralNetwork(qp, eps=0)
    net = DualNeuralNetwork(qp)
    with pytest.raises(ValueError, match="state: expected"):
        net.derivative(np.zeros(3))
    with pytest.raises(ValueError, match="state: contains NaN"):
        net.output(np.full(net.size, np.nan))
    with pytest.raises(ValueError, match="duration"):
        net.integrate(None, -1.0)
