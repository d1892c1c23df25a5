import dataclasses

import numpy as np
import pytest

from stewart_dnn import Geometry, Pose
from stewart_dnn.controller import Controller, ControllerOptions, NetworkOptions, SafetyOptions
from stewart_dnn.limits import LegSpeedLimit, Limit
from stewart_dnn.plants import KinematicPlant
from stewart_dnn.solvers import solve
from stewart_dnn.tasks import OrientationTask, PositionTask, Task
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


class _PythonRows(Task):
    """A task of our own with a built-in task's rows: no compiled form, so its rows are
    stacked in Python every tick."""

    def __init__(self, task: Task) -> None:
        self._task = task

    def matrices(self, pose):
        return self._task.matrices(pose)

    def rows_at(self, t, pose):
        return self._task.rows_at(t, pose)


class _PythonLimit(LegSpeedLimit):
    """A leg-speed limit without its affine form: its rows are stacked in Python."""

    affine = Limit.affine


def _closed_loop(ctrl, g, n=60, fault_at=30):
    plant = KinematicPlant(g, Pose([0.04, 0.06, 1.05], np.eye(3)))
    ticks = []
    for i in range(n):
        if i == fault_at:  # a leg locked: the certificate first, then the relaxed QP
            ctrl.set_leg_speed(2, 0.0)
            plant.set_leg_cap(2, 0.0)
        tau = ctrl.step(i * 1e-3, plant.pose)
        ticks.append(ctrl.last)
        plant.apply(tau, 1e-3)
    return ticks


@pytest.mark.parametrize("python_limit", [False, True])
def test_the_python_path_shares_warm_start_relaxation_and_faults(python_limit):
    # the circle asked far faster than the legs may move (infeasible: relaxed, note 8), a leg
    # locked half-way: a Python task (and limit) equal to the built-in ones ticks as the
    # compiled tick does (slower, never different)
    g = Geometry.paper()
    task = PositionTask(Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0), gain=50.0)
    compiled = Controller(g, [task], [LegSpeedLimit(0.02)])
    python = Controller(g, [_PythonRows(task)],
                        [_PythonLimit(0.02) if python_limit else LegSpeedLimit(0.02)])
    assert compiled.compiled and compiled.packed.compiled and compiled.reason == ""
    assert not python.compiled and not python.packed.compiled
    assert python.reason.startswith("task 0 (_PythonRows) has no compiled form")
    a, b = _closed_loop(compiled, g), _closed_loop(python, g)
    assert {t.status for t in a} == {"relaxed"}  # the relaxation, warm from tick to tick
    assert sum(t.solution.iterations for t in a[1:30]) < 29 * a[0].solution.iterations
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        assert (x.status, x.solution.iterations) == (y.status, y.solution.iterations), i
        np.testing.assert_allclose(y.tau, x.tau, rtol=0, atol=1e-15, err_msg=f"tick {i}")
        np.testing.assert_allclose(y.solution.state, x.solution.state, rtol=1e-12,
                                   atol=1e-12, err_msg=f"tick {i}")
        assert y.clip == pytest.approx(x.clip, abs=1e-15) and y.cond == pytest.approx(x.cond)
    assert np.all(np.abs(np.array([t.tau for t in b[30:]])[:, 2]) == 0.0)  # locked


def test_every_solver_is_called_through_its_registry_entry(monkeypatch):
    from stewart_dnn import solvers as S

    calls = []
    entry = S.solver_entry("pinv")

    def counted(qp, **options):
        calls.append(options)
        return entry.fn(qp, **options)

    monkeypatch.setitem(S._SOLVERS, "pinv", dataclasses.replace(entry, fn=counted))
    g = Geometry.paper()
    ctrl = Controller(g, Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0), [LegSpeedLimit(0.25)],
                      "pinv")
    ctrl.step(0.0, g.home())
    assert calls == [{}] and ctrl.reason.startswith("solver 'pinv' is called from Python")


def test_compiled_reason_names_what_keeps_a_tick_from_one_compiled_call():
    from stewart_dnn.controller import compiled_reason
    from stewart_dnn.solvers import solver_entry

    g = Geometry.paper()
    path = Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0)
    dnn = solver_entry("dnn")
    assert compiled_reason(g, path, [LegSpeedLimit(0.25)], dnn) == ""
    assert compiled_reason(g, [PositionTask(path)], [], solver_entry("lvi")) == ""
    cases = [((path, [_PythonLimit(0.25)], dnn), "limit 0 (_PythonLimit) has no affine form"),
             (([PositionTask([0.1, 0.0, 0.0])], [], dnn), "task 0 (PositionTask) is given one "
                                                         "instant's rate"),
             (([PositionTask(path), _PythonRows(OrientationTask(np.zeros(3)))], [], dnn),
              "task 1 (_PythonRows) has no compiled form"),
             ((path, [], solver_entry("exact")), "solver 'exact' is called from Python")]
    for (tasks, limits, entry), reason in cases:
        assert compiled_reason(g, tasks, limits, entry).startswith(reason)
        ctrl = Controller(g, tasks, limits, entry.name)
        assert ctrl.reason.startswith(reason) and not ctrl.packed.compiled
