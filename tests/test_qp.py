import numpy as np
import pytest

from stewart_dnn import Geometry, Pose, jacobian
from stewart_dnn.limits import LegSpeedLimit, LinearLimit
from stewart_dnn.qp import KKT_KEYS, RedundancyQP
from stewart_dnn.solvers import solve
from stewart_dnn.tasks import (
    HeightTask,
    OrientationTask,
    PoseTask,
    PositionTask,
)


@pytest.fixture
def qp():
    g = Geometry.paper()
    return RedundancyQP.build(g, g.home(), [PositionTask([0.1, 0.0, 0.05])], [LegSpeedLimit(0.1)])


def test_build_stacks_tasks_and_limits():
    g = Geometry.paper()
    pose = Pose.from_euler([0.05, 0, 0.1], position=[0.01, 0, 1.0])
    q = RedundancyQP.build(g, pose, [PositionTask([1, 2, 3])],
                           [LegSpeedLimit(0.2), LinearLimit(np.ones((1, 6)), [0.3])])
    np.testing.assert_array_equal(q.A1, jacobian(g, pose))
    np.testing.assert_array_equal(q.A2, np.c_[np.eye(3), np.zeros((3, 3))])
    assert q.m == 3 and q.k == 13
    np.testing.assert_array_equal(q.b, np.r_[np.full(12, 0.2), 0.3])
    q2 = RedundancyQP.build(g, pose, [HeightTask(0.5), OrientationTask([0, 0, 0.1])])
    assert q2.m == 4 and q2.k == 0
    np.testing.assert_array_equal(q2.alpha, [0.5, 0, 0, 0.1])


def test_pose_task_has_no_redundancy():
    g = Geometry.paper()
    twist = np.array([0.01, 0.02, 0.0, 0.0, 0.01, 0.0])
    q = RedundancyQP.build(g, g.home(), [PoseTask(twist)], [LegSpeedLimit(1.0)])
    for method in ("dnn", "exact", "pinv"):
        sol = solve(q, method)
        np.testing.assert_allclose(sol.pose_rate, twist, atol=1e-9)
        np.testing.assert_allclose(sol.tau, q.A1 @ twist, atol=1e-9)


def test_kkt_residual_parts(qp):
    sol = solve(qp, "exact")
    kkt = qp.kkt_residual(sol)
    assert set(kkt) == set(KKT_KEYS) | {"max"}
    assert kkt["max"] < 1e-10
    assert sol.kkt_residual == kkt["max"]
    # A perturbed solution shows up in the residual that it breaks.
    bad = type(sol)(sol.tau + 1e-3, sol.pose_rate, sol.lambda1, sol.lambda2, sol.mu, "x", 0,
                    0.0)
    k2 = qp.kkt_residual(bad)
    assert k2["leg_equality"] == pytest.approx(1e-3)
    assert k2["max"] >= 1e-3


def test_objective_is_eq23a():
    g = Geometry.paper()
    L1 = np.diag([1, 2, 3, 4, 5, 6.0])
    q = RedundancyQP.build(g, g.home(), [HeightTask(0.1)], [], L1=L1)
    pr, tau = np.arange(6.0), np.ones(6)
    assert q.objective(pr, tau) == pytest.approx(0.5 * pr @ L1 @ pr + 3.0)


def test_to_qpsolvers_matches_eq23(qp):
    prob = qp.to_qpsolvers()
    sol = solve(qp, "exact")
    z = np.r_[sol.pose_rate, sol.tau]
    np.testing.assert_allclose(prob.A @ z, prob.b, atol=1e-12)
    assert np.all(prob.G @ z <= prob.h + 1e-12)
    assert 0.5 * z @ prob.P @ z == pytest.approx(qp.objective(sol.pose_rate, sol.tau))


A1 = np.eye(6)
A2 = np.c_[np.eye(3), np.zeros((3, 3))]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(L1=np.diag([1, 1, 1, 1, 1, -1.0])), "L1: weight matrix is not positive definite"),
        (dict(L2=np.triu(np.ones((6, 6)))), "L2: weight matrix is not symmetric"),
        (dict(L1=np.eye(5)), r"L1: expected shape \(6, 6\)"),
        (dict(A1=np.eye(5)), r"A1: expected shape \(6, 6\)"),
        (dict(A1=np.full((6, 6), np.nan)), "A1: contains NaN"),
        (dict(A2=np.zeros((0, 6))), r"A2: expected shape \(1..6, 6\)"),
        (dict(A2=np.vstack([A2, A2[:1]])), "linearly dependent"),
        (dict(alpha=np.zeros(2)), "alpha: expected 3 values"),
        (dict(alpha=[0, np.inf, 0]), "alpha: contains NaN"),
        (dict(B=np.ones((2, 5))), r"B: expected shape"),
        (dict(b=np.ones(3)), "b: expected 12 values"),
    ],
)
def test_invalid_qp(kwargs, match):
    base = dict(A1=A1, A2=A2, alpha=np.zeros(3), B=np.vstack([np.eye(6), -np.eye(6)]),
                b=np.ones(12))
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        RedundancyQP(**base)
