import dataclasses

import numpy as np
import pytest

from stewart_dnn import Geometry, Pose
from stewart_dnn.controller import Controller, ControllerOptions, NetworkOptions, SafetyOptions
from stewart_dnn.limits import LegSpeedLimit
from stewart_dnn.plants import KinematicPlant
from stewart_dnn.solvers import solve
from stewart_dnn.trajectories import Circle


@pytest.fixture
def setup():
    g = Geometry.paper()
    traj = Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0)
    pose = Pose(traj.position(0.0), np.eye(3))
    return g, traj, pose


def test_step_solves_that_ticks_qp(setup):
    g, traj, pose = setup
    ctrl = Controller(g, traj, [LegSpeedLimit(0.25)], gain=10.0)
    tau = ctrl.step(0.0, pose)
    qp = ctrl.build_qp(0.0, pose)
    np.testing.assert_allclose(tau, solve(qp, "exact").tau, atol=1e-8)
    pd, vd = traj(0.0)
    np.testing.assert_allclose(qp.alpha, vd + 10.0 * (pd - pose.position))


def test_warm_start_keeps_state_and_saves_work(setup):
    g, traj, pose = setup
    ctrl = Controller(g, traj, [LegSpeedLimit(0.25)], gain=50.0,
                      options=ControllerOptions.of(polish=False))
    plant = KinematicPlant(g, pose)
    iters = []
    for k in range(20):
        tau = ctrl.step(k * 1e-3, plant.pose)
        iters.append(ctrl.last.solution.iterations)
        plant.apply(tau, 1e-3)
    assert ctrl.state is not None
    assert np.mean(iters[5:]) < 0.8 * iters[0]
    ctrl.reset()
    assert ctrl.state is None


def test_command_never_leaves_the_box(setup):
    g, traj, pose = setup
    # A bound so low that the task is infeasible: the baseline asks for more, the command
    # sent is clipped and the clip is recorded.
    ctrl = Controller(g, traj, [LegSpeedLimit(0.05)], solver="pinv")
    tau = ctrl.step(0.0, pose)
    assert np.max(np.abs(tau)) <= 0.05
    assert ctrl.last.clip > 0.05
    assert np.max(np.abs(ctrl.last.solution.tau)) > 0.05


def test_compare_exact_records_gap(setup):
    g, traj, pose = setup
    ctrl = Controller(g, traj, [LegSpeedLimit(0.25)],
                      options=ControllerOptions.of(compare_exact=True))
    ctrl.step(0.0, pose)
    assert ctrl.last.gap_to_exact < 1e-8


@pytest.mark.parametrize("kwargs, match", [
    (dict(solver="magic"), "solver: expected one of dnn"),
    (dict(gain=-1.0), "gain"),
    (dict(options={"eps": 0.01}), "options: expected a ControllerOptions"),
    (dict(solver="lvi", solver_options={"tol": 1e-9}), "tol are the controller's own"),
])
def test_invalid_controller(setup, kwargs, match):
    g, traj, _ = setup
    with pytest.raises(ValueError, match=match):
        Controller(g, traj, [LegSpeedLimit(0.25)], **kwargs)


@pytest.mark.parametrize("settings, match", [
    (dict(eps=0.0), "eps: expected a positive"),
    (dict(tol=-1.0), "tol: expected a positive"),
    (dict(max_iter=0), "max_iter: expected a positive whole"),
    (dict(detect_iter=2.5), "detect_iter: expected a positive whole"),
    (dict(rho=float("nan")), "rho: expected a non-negative"),
    (dict(cond_threshold=-1.0), "cond_threshold"),
    (dict(length_scale=0.0), "length_scale: expected a positive"),
    (dict(L1=-np.eye(6)), "L1: weight matrix is not positive definite"),
    (dict(orientation_gain=-1.0), "orientation_gain"),
    (dict(orientation_ref=np.ones((3, 3))), "rotation"),
    (dict(magic=1), "magic: not a controller option"),
])
def test_options_are_validated_once_at_construction(settings, match):
    with pytest.raises(ValueError, match=match):
        ControllerOptions.of(**settings)


def test_options_are_records_of_records():
    opts = ControllerOptions.of(eps=0.02, length_scale=0.5, orientation_gain=2.0)
    assert opts.network == NetworkOptions(eps=0.02)
    assert opts.safety == SafetyOptions() and opts.weights.length_scale == 0.5
    assert opts.orientation.gain == 2.0 and opts.orientation.reference is None
    assert opts.with_(tol=1e-8).network == NetworkOptions(eps=0.02, tol=1e-8)
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.network.eps = 1.0  # type: ignore[misc]
