"""Checks behind docs/paper-notes.md that are not already in the module tests."""

import numpy as np
import pytest

from stewart_dnn import Geometry, Pose
from stewart_dnn.qp import RedundancyQP
from stewart_dnn.scenario import Scenario
from stewart_dnn.solvers import minimum_speed_bound
from stewart_dnn.tasks import PositionTask
from stewart_dnn.trajectories import Circle, Infinity


def worst_needed_speed(traj, duration, n=101):
    """max over the path of the smallest achievable max |τ| (at R = I on the path)."""
    g = Geometry.paper()
    worst = 0.0
    for t in np.linspace(0, duration, n):
        p, v = traj(t)
        qp = RedundancyQP.build(g, Pose(p, np.eye(3)), [PositionTask(v)])
        worst = max(worst, minimum_speed_bound(qp))
    return worst


def test_errata5_circle_at_2_m_per_s_is_infeasible():
    period = 2 * np.pi * 0.08 / 2.0  # 2 m/s along a 0.08 m circle
    c = Circle([-0.04, 0.06, 1.05], 0.08, 45, period)
    assert worst_needed_speed(c, period) > 4 * 0.25
    sc = Scenario.load("circle")
    assert worst_needed_speed(sc.trajectory, 2.0) < 0.25


def test_errata5_infinity_at_2_s_per_lap_is_infeasible():
    fast = Infinity([-0.04, 0.06, 1.05], 0.15, 45, 2.0)
    assert worst_needed_speed(fast, 2.0) == pytest.approx(0.46, abs=0.01)
    sc = Scenario.load("infinity")
    assert worst_needed_speed(sc.trajectory, 4.0) < 0.25


def test_errata5_square_corners_every_0_3_s():
    sc = Scenario.load("square")
    speeds = np.linalg.norm(sc.trajectory.velocity(np.linspace(0, 2, 201)), axis=1)
    np.testing.assert_allclose(speeds, 0.08 / 0.3)
    assert speeds[0] < 0.3  # far from the stated 1.0 m/s


def test_minimum_speed_bound_is_the_feasibility_edge():
    from stewart_dnn.limits import LegSpeedLimit
    from stewart_dnn.solvers import is_feasible

    g = Geometry.paper()
    pose = Pose([-0.04, 0.14, 1.05], np.eye(3))
    task = [PositionTask([0.3, 0.2, 0.1])]
    eta = minimum_speed_bound(RedundancyQP.build(g, pose, task))
    assert is_feasible(RedundancyQP.build(g, pose, task, [LegSpeedLimit(eta * 1.001)]))
    assert not is_feasible(RedundancyQP.build(g, pose, task, [LegSpeedLimit(eta * 0.999)]))
