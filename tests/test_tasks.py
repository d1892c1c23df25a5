"""tasks.py: the Task protocol (rows, a declared compiled form), the built-in tasks, and a
task written as a user writes it, through Controller, simulate, simulate_batch and faults."""

import numpy as np
import pytest

from stewart_dnn import Geometry, Pose, RedundancyQP, Scenario
from stewart_dnn import _kernels as K
from stewart_dnn.controller import Controller, ControllerOptions
from stewart_dnn.errors import ScenarioError
from stewart_dnn.faults import Fault
from stewart_dnn.plants import KinematicPlant
from stewart_dnn.run import simulate, simulate_batch
from stewart_dnn.tasks import (
    COMPILED_KINDS,
    CompiledTask,
    HeightTask,
    LinearTask,
    OrientationTask,
    PoseTask,
    PositionTask,
    Task,
    compiled_stack,
    stack_tasks,
)


# ---------------------------------------------------------------- a task a user writes
def yaw(rotation):
    return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


class HoldYawTask(Task):
    """Turn the yaw back to zero: ``ω_z = −k ψ`` (one row, a pose-dependent ``α``): spends
    one of the three spare degrees of freedom that the position task leaves."""

    def __init__(self, gain):
        self.gain = gain

    def matrices(self, pose):
        A2 = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]])
        return A2, np.array([-self.gain * yaw(pose.rotation)])


def _circle(duration=0.06):
    return Scenario.load("circle").with_overrides(duration=duration, mode="sampled")


def _controller(sc, tasks=(), **kw):
    # the circle's position task, and the extra tasks below it
    stack = [PositionTask(sc.trajectory, gain=sc.sampled_gain), *tasks] if tasks else \
        sc.trajectory
    return Controller(sc.geometry, stack, sc.limits, gain=sc.sampled_gain,
                      options=ControllerOptions.of(**kw))


def _ticks(ctrl, sc, n, fault_at=None, leg=0):
    """``n`` ticks on the kinematic plant: each tick's Tick and the pose it was measured
    at; leg ``leg`` locked from tick ``fault_at`` on (controller and plant)."""
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    pose, out = plant.pose, []
    for i in range(n):
        if i == fault_at:
            ctrl.set_leg_speed(leg, 0.0)
            plant.set_leg_cap(leg, 0.0)
        tau = ctrl.step(i * 1e-3, pose)
        out.append((ctrl.last, pose))
        pose = plant.apply(tau, 1e-3)
    return out


# ---------------------------------------------------------------- the protocol
def test_a_task_must_define_its_rows():
    with pytest.raises(TypeError, match="matrices"):
        Task()

    class NoRows(Task):
        pass

    with pytest.raises(TypeError, match="matrices"):
        NoRows()


def test_a_task_declares_its_compiled_form():
    off = np.array([0.0, 0.0, 0.1])
    form = PositionTask(np.zeros(3), offset=off).compiled_form()
    assert form.kind == "position" and form.rows == COMPILED_KINDS["position"] == 3
    np.testing.assert_array_equal(form.params, off)
    # given a rate (one instant's velocity task), a built-in kind is a Python task
    for task in (HeightTask(0.0), OrientationTask(np.zeros(3)), PoseTask(np.zeros(6)),
                 HoldYawTask(1.0)):
        assert task.compiled_form() is None  # a Python task
    # constant rows, and every kind on a path, carry their record for the task program
    form = LinearTask(np.ones((1, 6)), [0.0]).compiled_form()
    assert form.kind == "linear" and form.rows == 1 and form.record is not None
    with pytest.raises(ValueError, match="kind: expected one of position"):
        CompiledTask("spin", np.zeros(3))


def test_compiled_stack_needs_a_record_after_the_shorthand():
    pos = PositionTask(np.zeros(3))
    (form,) = compiled_stack([pos])
    assert form.kind == "position" and form.record is None
    assert compiled_stack([pos, HoldYawTask(1.0)]) is None  # a Python task in the stack
    assert compiled_stack([pos, pos]) is None  # a rate task after the shorthand: no record
    assert compiled_stack([HeightTask(0.0)]) is None


def test_objects_that_are_not_tasks_are_refused_clearly():
    class Duck:  # has matrices(), but is no Task: nothing declares its compiled form
        def matrices(self, pose):
            return np.zeros((1, 6)), np.zeros(1)

    g = Geometry.paper()
    with pytest.raises(ValueError, match=r"tasks\[1\]: expected a Task .*got Duck"):
        stack_tasks([HeightTask(0.0), Duck()], g.home())
    sc = _circle()
    with pytest.raises(ValueError, match=r"tasks\[1\]: expected a Task"):
        _controller(sc, [Duck()])
    with pytest.raises(ScenarioError, match=r"tasks\[0\]: expected a Task"):
        simulate(sc, tasks=[Duck()])
    with pytest.raises(ScenarioError, match="sampled mode only"):
        simulate(sc, mode="continuous", tasks=[HoldYawTask(1.0)])


# ---------------------------------------------------------------- the built-in tasks
def test_position_task_with_offset_is_point_velocity():
    pose = Pose.from_euler([0.2, -0.1, 0.3], position=[0.0, 0.0, 1.0])
    off = np.array([0.1, -0.2, 0.05])
    A2, _ = PositionTask([0, 0, 0], offset=off).matrices(pose)
    twist = np.array([0.1, -0.2, 0.3, 0.4, -0.5, 0.6])
    h = 1e-6
    fd = (pose.moved(twist, h).transform(off) - pose.moved(twist, -h).transform(off)) / (2 * h)
    np.testing.assert_allclose(A2 @ twist, fd, atol=1e-8)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: PositionTask([1, 2]), r"path \(a constant velocity\): expected 3"),
        (lambda: PositionTask([1, 2, np.nan]), r"path \(a constant velocity\): contains NaN"),
        (lambda: HeightTask(np.nan), r"path \(a constant vertical speed\)"),
        (lambda: PoseTask(np.zeros(5)), r"path \(a constant twist\)"),
        (lambda: LinearTask(np.ones((7, 6)), np.ones(7)), "A2"),
        (lambda: LinearTask(np.ones((2, 6)), np.ones(3)), "alpha"),
    ],
)
def test_invalid_tasks(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_too_many_task_rows():
    g = Geometry.paper()
    with pytest.raises(ValueError, match="at most 6"):
        RedundancyQP.build(g, g.home(), [PoseTask(np.zeros(6)), HeightTask(0.0)])
    with pytest.raises(ValueError, match="at least one task"):
        RedundancyQP.build(g, g.home(), [])


# ---------------------------------------------------------------- a user task, end to end
def test_a_user_task_runs_the_python_path_and_agrees_with_daqp():
    sc = _circle()
    ctrl = _controller(sc, [HoldYawTask(10.0)], compare_exact=True)
    assert not ctrl.compiled and _controller(sc).compiled
    ticks = _ticks(ctrl, sc, 60)
    assert all(t.status == "optimal" for t, _ in ticks)
    assert max(t.gap_to_exact for t, _ in ticks) < 1e-8
    for t, pose in ticks:  # its row is met: ω_z = −k ψ at the measured pose
        assert abs(t.solution.pose_rate[5] + 10.0 * yaw(pose.rotation)) < 1e-9
        assert t.task_residual < 1e-9
    held = max(abs(yaw(pose.rotation)) for _, pose in ticks)
    free = max(abs(yaw(pose.rotation)) for _, pose in _ticks(_controller(sc), sc, 60))
    assert held < 1e-2 * free  # without it the yaw wanders: the task did something


def test_a_user_task_gives_the_bits_of_the_builtin_with_its_rows():
    class NoYawRate(Task):
        def matrices(self, pose):
            return np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]]), np.array([0.0])

    sc = _circle(0.03)
    builtin = LinearTask([[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]], [0.0])
    a = [t.tau for t, _ in _ticks(_controller(sc, [NoYawRate()]), sc, 30)]
    b = [t.tau for t, _ in _ticks(_controller(sc, [builtin]), sc, 30)]
    np.testing.assert_array_equal(a, b)


def test_set_leg_speed_with_a_user_task():
    sc = _circle()
    ctrl = _controller(sc, [HoldYawTask(10.0)], compare_exact=True)
    ticks = _ticks(ctrl, sc, 50, fault_at=20, leg=0)
    taus = np.array([t.tau for t, _ in ticks])
    assert np.all(taus[20:, 0] == 0.0) and np.abs(taus[:20, 0]).max() > 1e-3
    assert all(t.status == "optimal" for t, _ in ticks)
    assert max(t.gap_to_exact for t, _ in ticks) < 1e-8


def test_simulate_batch_and_faults_with_a_user_task():
    sc = _circle(0.08)
    res = simulate(sc, tasks=[HoldYawTask(10.0)])
    assert res.status == "ok" and res.metrics["max_gap_to_exact"] < 1e-8
    assert res.series["lambda2"].shape[1] == 4  # the position task's 3 rows and its 1
    free = simulate(sc, compare_exact=False)
    assert np.abs(res.series["theta"][:, 2]).max() < 0.1 * np.abs(free.series["theta"][:, 2]).max()
    faulty = sc.with_overrides(faults=(Fault(0, 0.03, "locked"),))
    scs = [sc, faulty]
    batch = simulate_batch(scs, tasks=[HoldYawTask(10.0)])
    for one, b in zip(scs, batch, strict=True):
        single = simulate(one, compare_exact=False, tasks=[HoldYawTask(10.0)])
        np.testing.assert_array_equal(b.series["tau"], single.series["tau"])
    after = batch[1].series["t"] >= 0.03
    assert np.all(batch[1].series["tau"][after, 0] == 0.0)
    assert batch[1].metrics["max_iter_ticks"] == 0


# ---------------------------------------------------------------- tasks on paths (compiled)
from scipy.spatial.transform import Rotation  # noqa: E402

from stewart_dnn.limits import LegSpeedLimit  # noqa: E402
from stewart_dnn.paths import FixedRotation, Point, PosePath, SineRotation  # noqa: E402
from stewart_dnn.tasks import PointingTask, check_stack  # noqa: E402
from stewart_dnn.trajectories import Circle  # noqa: E402

RNG = np.random.default_rng(3)
HOME = Geometry.paper().home()


def _random_pose():
    return Pose(HOME.position + RNG.normal(size=3) * 0.02,
                Rotation.from_rotvec(RNG.normal(size=3) * 0.2).as_matrix())


def _moved(pose, twist, h):
    return pose.moved(twist, h)


def _fd(f, pose, twist, h=1e-6):
    return (f(_moved(pose, twist, h)) - f(_moved(pose, twist, -h))) / (2 * h)


def _rotation_rate(pose, twist, h=1e-6):
    Rp, Rm = _moved(pose, twist, h).rotation, _moved(pose, twist, -h).rotation
    return Rotation.from_matrix(Rp @ Rm.T).as_rotvec() / (2 * h)


def _path_tasks():
    off = np.array([0.02, -0.03, 0.1])
    circle = Circle([-0.04, 0.06, 1.05], 0.08, 45.0, 2.0)
    rot = SineRotation([5.0, 4.0, 3.0], 1.0)
    return {
        "position": PositionTask(circle, gain=5.0, offset=off),
        "orientation": OrientationTask(rot, gain=5.0),
        "pose": PoseTask(PosePath(circle, rot), gain=5.0, offset=off),
        "pointing": PointingTask([0.0, 0.3, 1.0], circle, target=[0.3, 0.2, 2.0], offset=off,
                                 gain=5.0),
        "height": HeightTask(circle, gain=5.0, offset=off),
        "linear": LinearTask(RNG.normal(size=(2, 6)), [0.1, -0.2]),
    }


@pytest.mark.parametrize("kind", ["position", "orientation", "pose", "pointing", "height",
                                  "linear"])
def test_each_kinds_rows_are_the_derivative_of_what_it_controls(kind):
    task = _path_tasks()[kind]
    assert task.compiled_form().kind == kind
    for _ in range(5):
        pose, twist = _random_pose(), RNG.normal(size=6)
        A2, alpha = task.rows_at(0.37, pose)
        assert A2.shape == (task.compiled_form().rows, 6) and np.all(np.isfinite(alpha))
        got = A2 @ twist
        if kind in ("position", "pose", "pointing"):  # the point e' moves with v + ω × R e'
            fd = _fd(lambda q: q.transform(task.offset), pose, twist)
            np.testing.assert_allclose(got[:3], fd, atol=1e-8)
        if kind in ("orientation", "pose"):
            np.testing.assert_allclose(got[-3:], _rotation_rate(pose, twist), atol=1e-8)
        if kind == "height":
            fd = _fd(lambda q: q.transform(task.offset), pose, twist)
            np.testing.assert_allclose(got, fd[2:], atol=1e-8)
        if kind == "pointing":
            # rows 3-4: an orthonormal basis ⊥ the axis applied to ω (the roll is free) ...
            a = pose.rotation @ task.axis
            Bt = A2[3:5, 3:]
            np.testing.assert_allclose(Bt @ Bt.T, np.eye(2), atol=1e-12)
            np.testing.assert_allclose(Bt @ a, 0.0, atol=1e-12)
            assert np.all(A2[3:5, :3] == 0.0)
            # ... i.e. the axis' own motion: a × ȧ = ω⊥, measured by differences
            adot = _fd(lambda q: q.rotation @ task.axis, pose, twist)
            np.testing.assert_allclose(got[3:5], Bt @ np.cross(a, adot), atol=1e-8)
        if kind == "linear":
            np.testing.assert_array_equal(got, task.A2 @ twist)


def _errors(task, t, pose):
    """What each kind drives to zero at ``t``: the point's position error and the rotation
    (or axis) error angle."""
    err = []
    if hasattr(task, "offset") and kind_of(task) != "orientation":
        p, _ = task.path(t)
        err.append(np.linalg.norm(p - pose.transform(task.offset)))
    if kind_of(task) in ("orientation", "pose"):
        path = task.path if kind_of(task) == "orientation" else task.path.rotation_path
        Rd, _ = path(t)
        err.append(np.linalg.norm(Rotation.from_matrix(Rd @ pose.rotation.T).as_rotvec()))
    if kind_of(task) == "pointing":
        q, _ = task.target(t)
        p, _ = task.path(t)
        u = (q - p) / np.linalg.norm(q - p)
        err.append(np.arccos(np.clip(u @ (pose.rotation @ task.axis), -1, 1)))
    return np.array(err)


def kind_of(task):
    return type(task).__name__.replace("Task", "").lower()


@pytest.mark.parametrize("kind", ["position", "orientation", "pose", "pointing", "height"])
def test_each_kinds_feedback_converges_on_a_static_target(kind):
    off = np.array([0.0, 0.0, 0.1])
    target = Point(HOME.position + [0.01, -0.02, 0.03] + off)
    Rd = Rotation.from_rotvec([0.05, -0.04, 0.03]).as_matrix()
    task = {"position": PositionTask(target, gain=10.0, offset=off),
            "orientation": OrientationTask(FixedRotation(Rd), gain=10.0),
            "pose": PoseTask(PosePath(target, FixedRotation(Rd)), gain=10.0, offset=off),
            "pointing": PointingTask([0.0, 0.0, 1.0], target, target=[0.1, -0.1, 3.0],
                                     offset=off, gain=10.0),
            "height": HeightTask(target, gain=10.0, offset=off)}[kind]
    g = Geometry.paper()
    ctrl = Controller(g, [task], [LegSpeedLimit(2.0)])
    assert ctrl.compiled and ctrl.packed.compiled
    plant = KinematicPlant(g, HOME)
    pose = plant.pose
    e0 = _errors(task, 0.0, pose) if kind != "height" else None
    for i in range(500):  # 0.5 s at 1 kHz: K t = 5, the error ~ e^{-5} ≈ 0.7 %
        tau = ctrl.step(i * 1e-3, pose)
        assert ctrl.last.status == "optimal"
        pose = plant.apply(tau, 1e-3)
    if kind == "height":
        z0 = abs(target.point[2] - HOME.transform(off)[2])
        assert abs(target.point[2] - pose.transform(off)[2]) < 0.01 * z0
    else:
        e1 = _errors(task, 0.0, pose)
        assert np.all(e0 > 1e-3) and np.all(e1 < 0.01 * e0), (e0, e1)


@pytest.mark.parametrize("kind", ["orientation", "pose", "pointing", "linear"])
def test_each_kind_in_the_compiled_tick_agrees_with_daqp(kind):
    sc = _circle(0.2)
    tasks = _path_tasks()
    stack = {"orientation": [PositionTask(sc.trajectory, gain=20.0), tasks["orientation"]],
             "pose": [tasks["pose"]], "pointing": [tasks["pointing"]],
             "linear": [PositionTask(sc.trajectory, gain=20.0), tasks["linear"]]}[kind]
    ctrl = Controller(sc.geometry, stack, [LegSpeedLimit(2.0)],
                      options=ControllerOptions.of(compare_exact=True))
    assert ctrl.compiled and ctrl.packed.compiled
    ticks = _ticks(ctrl, sc, 100)
    assert all(t.status == "optimal" for t, _ in ticks)
    assert max(t.gap_to_exact for t, _ in ticks) < 1e-9


def test_the_shorthand_is_a_position_task_on_its_trajectory_bit_for_bit():
    sc = _circle(0.1)
    a = _ticks(_controller(sc), sc, 80)
    stack = Controller(sc.geometry, [PositionTask(sc.trajectory, gain=sc.sampled_gain)],
                       sc.limits)
    assert stack.packed.iw[K.IW_M] == 3 and stack.packed.segment("tasks").size > 0
    b = _ticks(stack, sc, 80)
    np.testing.assert_array_equal([t.tau for t, _ in a], [t.tau for t, _ in b])


def test_compiled_stack_equals_the_same_rows_through_the_python_path():
    from .instances import PythonRows as Rows  # the built-in task's rows, the Python path

    sc = _circle(0.05)
    task = _path_tasks()["pointing"]
    fast = Controller(sc.geometry, [task], [LegSpeedLimit(2.0)])
    slow = Controller(sc.geometry, [Rows(task)], [LegSpeedLimit(2.0)])
    assert fast.compiled and not slow.compiled
    a = [t.tau for t, _ in _ticks(fast, sc, 40)]
    b = [t.tau for t, _ in _ticks(slow, sc, 40)]
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_bad_stacks_are_refused_at_construction():
    g = Geometry.paper()
    circle = Circle([0, 0, 1.0], 0.05, 0.0, 2.0)
    pose = PoseTask(PosePath(circle), gain=1.0)
    with pytest.raises(ValueError, match="at most 6"):
        Controller(g, [pose, HeightTask(circle)])
    with pytest.raises(ValueError, match="rows of PositionTask depend on those before it"):
        Controller(g, [PositionTask(circle), PositionTask(circle)])
    with pytest.raises(ValueError, match="rows of HeightTask depend"):
        check_stack([PositionTask(circle), HeightTask(circle)], g.home())
    with pytest.raises(ValueError, match="tasks: at least one task"):
        Controller(g, [])
    with pytest.raises(ValueError, match="target, direction: give one"):
        PointingTask([0, 0, 1], circle)
    with pytest.raises(ValueError, match="axis: expected a non-zero"):
        PointingTask([0, 0, 0], circle, target=[0, 0, 2])
    with pytest.raises(ValueError, match="gain: expected a non-negative"):
        OrientationTask(FixedRotation(), gain=-1.0)
    with pytest.raises(ValueError, match="path: expected a PosePath"):
        PoseTask(circle)


@pytest.mark.parametrize("kind", ["orientation", "pose", "pointing", "linear"])
def test_a_compiled_stack_tick_allocates_nothing(kind):

    from stewart_dnn.bench import noop_kernel, nrt_allocations

    sc = _circle(0.05)
    tasks = _path_tasks()
    stack = {"orientation": [PositionTask(sc.trajectory, gain=20.0), tasks["orientation"]],
             "pose": [tasks["pose"]], "pointing": [tasks["pointing"]],
             "linear": [PositionTask(sc.trajectory, gain=20.0), tasks["linear"]]}[kind]
    ctrl = Controller(sc.geometry, stack, [LegSpeedLimit(2.0)])
    p, R = np.array(sc.initial_pose.position), np.array(sc.initial_pose.rotation)
    ws, iw = ctrl._ws, ctrl._iw

    noop = noop_kernel()

    def ticks(n, fn):
        def run():
            for i in range(n):
                fn(ws, iw, i * 1e-3, p, R)
        return run

    counts = []
    for fn in (K.controller_tick_packed, noop):  # the tick, and the boxing of its arguments
        ticks(5, fn)()  # compiled
        counts.append([nrt_allocations(ticks(n, fn)) for n in (50, 100)])
    if counts[0][0] is None:
        pytest.skip("this numba cannot count its allocations")
    (a50, a100), (b50, b100) = counts
    assert a100 - a50 == b100 - b50, counts  # nothing beyond the boxing


# ---------------------------------------------------------------- scenarios with task stacks
@pytest.mark.parametrize("name", ["motion_seat", "pointing"])
def test_shipped_task_scenarios_track_and_agree_with_daqp_and_the_python_loop(name):
    sc = Scenario.load(name)
    assert sc.tasks and sc.mode == "sampled"
    res = simulate(sc, compare_exact="all")
    m = res.metrics
    assert res.status == "ok" and m["relaxed_ticks"] == 0 and m["max_iter_ticks"] == 0
    assert m["max_gap_to_exact"] < 1e-9  # the network's τ is daqp's on every tick's QP
    assert m["max_error_after_transient_m"] < 1e-4
    key = "max_orientation_error_after_transient_deg" if name == "motion_seat" else \
        "max_axis_error_after_transient_deg"
    assert m[key] < 0.01
    assert m["max_bound_violation"] == 0.0
    slow = simulate(sc, loop="python", compare_exact=False)
    np.testing.assert_allclose(slow.series["tau"], res.series["tau"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(slow.series["p"], res.series["p"], rtol=0, atol=1e-12)
    assert res.series["lambda2"].shape[1] == sc.tasks[0].rows


def test_the_free_roll_needs_less_leg_speed_than_the_held_roll():
    from stewart_dnn.tasks import roll_held

    five = Scenario.load("pointing")
    six = five.with_overrides(tasks=(roll_held(five.tasks[0], np.linspace(0, 2, 401)),))
    need5 = simulate(five, eta=100.0, compare_exact=False).metrics["max_abs_tau"]
    need6 = simulate(six, eta=100.0, compare_exact=False).metrics["max_abs_tau"]
    assert need5 < need6 and five.eta < need6  # unbounded: the minimum-norm answers' needs
    # at η the bound makes the network spend the free roll: the 5-DOF run meets it ...
    free = simulate(five, compare_exact=False).metrics
    assert free["relaxed_ticks"] == 0 and free["max_axis_error_after_transient_deg"] < 0.01
    # ... where the 6-DOF run of the same motion cannot (relaxed, still inside the box)
    held = simulate(six, compare_exact=False).metrics
    assert held["relaxed_ticks"] > 100 and held["max_abs_command"] <= five.eta


def test_a_task_stack_needs_sampled_runs_and_a_point_task_for_metrics_only():
    from stewart_dnn.tasks import OrientationTask

    sc = Scenario.load("motion_seat")
    with pytest.raises(ScenarioError, match="sampled mode only"):
        sc.with_overrides(mode="continuous")
    turn = sc.with_overrides(tasks=(OrientationTask(SineRotation([5.0, 0.0, 0.0], 1.0),
                                                    gain=20.0),), duration=0.01)
    for run in (lambda: simulate(turn, record="metrics"),
                lambda: simulate_batch([turn], record="metrics")):
        with pytest.raises(ScenarioError, match="has none: record the series"):
            run()


@pytest.mark.parametrize("name", ["pointing", "motion_seat", "rotary_seat"])
def test_metrics_only_runs_of_a_stack_equal_its_series_runs(name):
    # the compiled loop's running error is the first point task's, p_d − (p + R e'): on
    # `pointing` the tool point is 0.1 m from the origin, so measuring p would differ by that
    sc = Scenario.load(name).with_overrides(duration=0.3)
    series = simulate(sc, compare_exact=False)
    runs = [simulate(sc, record="metrics"),
            simulate_batch([sc, sc.with_overrides(eta=0.9 * sc.eta)], record="metrics")[0]]
    for run in runs:
        assert run.series == {} and run.status == "ok"
        for key, v in run.metrics.items():
            if key in ("wall_s", "max_gap_to_exact"):
                continue
            assert v == pytest.approx(series.metrics[key], rel=1e-9, abs=1e-15, nan_ok=True), key
    assert runs[0].metrics["max_error_m"] < 1e-3
    angle = "max_axis_error_deg" if name == "pointing" else "max_orientation_error_deg"
    assert all(angle in run.metrics for run in runs)  # the stack's angles, kept running


_POINTING = """
name = "p"
[trajectory]
type = "circle"
center = [-0.04, 0.06, 1.05]
radius = 0.08
tilt_deg = 45.0
period = 2.0
[controller]
eta = 1.0
[run]
mode = "sampled"
duration = 0.01
[[tasks]]
kind = "pointing"
axis = [1.0, 0.0, 0.0]
offset = [0.1, 0.0, 0.0]
gain = 20.0
target = [2.0, 0.0, 1.05]
"""


@pytest.mark.parametrize("old, new, match", [
    ('kind = "pointing"', 'kind = "spin"', r"tasks\[0\]\.kind: expected one of position"),
    ("gain = 20.0", "gain = -1.0", r"tasks\[0\]\.gain"),
    ("gain = 20.0", 'gain = "fast"', r"tasks\[0\]\.gain"),
    ("gain = 20.0", "gain = 20.0\nspeed = 1.0", r"tasks\[0\]\.speed: unknown key"),
    ("axis = [1.0, 0.0, 0.0]", "axis = [0.0, 0.0, 0.0]", r"tasks\[0\]\.axis: expected a non"),
    ("axis = [1.0, 0.0, 0.0]", "axis = [1.0, 0.0]", r"tasks\[0\]\.axis"),
    ("target = [2.0, 0.0, 1.05]", 'target = {type = "point"}', r"tasks\[0\]\.target\.position"),
    ("target = [2.0, 0.0, 1.05]", 'target = {type = "spiral"}', r"tasks\[0\]\.target\.type"),
    ('kind = "pointing"', 'kind = "pointing"\npath = {type = "samples", file = "no.csv"}',
     r"tasks\[0\]\.path\.file: no such file"),
    ("target = [2.0, 0.0, 1.05]\n", 'target = [2.0, 0.0, 1.05]\n[[tasks]]\nkind = "height"\n',
     r"tasks: the rows of HeightTask depend"),
])
def test_bad_task_tables_exit_2_naming_the_key(tmp_path, old, new, match, capsys):
    from stewart_dnn import cli

    good = tmp_path / "good.toml"
    good.write_text(_POINTING)
    assert Scenario.load(good).tasks[0].rows == 5
    assert old in _POINTING
    bad = tmp_path / "bad.toml"
    bad.write_text(_POINTING.replace(old, new, 1))
    with pytest.raises(ScenarioError, match=match):
        Scenario.load(bad)
    assert cli.main(["simulate", str(bad)]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_a_bad_csv_in_a_scenario_exits_2_naming_the_line(tmp_path, capsys):
    from stewart_dnn import cli

    (tmp_path / "poses.csv").write_text("t,x,y,z,qx,qy,qz,qw\n0,0,0,1,0,0,0,1\n"
                                        "0.5,0,0,1,0,0,0,1\n0.25,0,0,1,0,0,0,1\n")
    text = _POINTING.replace('kind = "pointing"', 'kind = "pose"\npath = {type = "samples", '
                             'file = "poses.csv"}').replace("axis = [1.0, 0.0, 0.0]\n", "")
    text = text.replace("target = [2.0, 0.0, 1.05]\n", "")
    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(ScenarioError, match=r"tasks\[0\]\.path: .*poses.csv, line 4, column 't'"):
        Scenario.load(tmp_path / "s.toml")
    assert cli.main(["simulate", str(tmp_path / "s.toml")]) == 2
    err = capsys.readouterr().err
    assert "line 4" in err and "Traceback" not in err


@pytest.mark.slow
def test_bench_part_i_runs_each_kind_compiled_without_allocating():
    from stewart_dnn.bench import format_task_kinds, task_kind_ticks

    x = task_kind_ticks(ticks=30, runs=1)
    rows = {name: v for name, v in x.items() if isinstance(v, dict)}
    assert set(rows) == {"position (shorthand)", "position (stack)", "orientation", "pose",
                         "pointing", "height", "linear"}
    assert all(v["compiled"] for v in rows.values())
    assert all(v["allocations_per_tick"] in (0.0, None) for v in rows.values())
    assert [v["rows"] for v in rows.values()] == [3, 3, 6, 6, 5, 1, 4]
    assert "pointing" in "\n".join(format_task_kinds(x))


def test_a_task_stack_with_faults_in_a_batch_and_relaxed():
    seat = Scenario.load("motion_seat").with_overrides(duration=0.3)
    locked = seat.with_overrides(faults=(Fault(1, 0.1, "locked"),))
    tight = seat.with_overrides(eta=0.2)  # the profile needs ≈ 0.46 m/s: relaxed ticks
    scs = [seat, locked, tight]
    batch = simulate_batch(scs)
    for sc, b in zip(scs, batch, strict=True):
        one = simulate(sc, compare_exact=False)
        np.testing.assert_array_equal(b.series["tau"], one.series["tau"])
        slow = simulate(sc, loop="python", compare_exact=False)
        np.testing.assert_allclose(slow.series["tau"], one.series["tau"], rtol=0, atol=1e-12)
        assert one.metrics["max_bound_violation"] == 0.0
    after = batch[1].series["t"] >= 0.1
    assert np.all(batch[1].series["tau"][after, 1] == 0.0)
    assert batch[1].metrics["max_iter_ticks"] == 0
    relaxed = simulate(tight, compare_exact="all").metrics
    assert relaxed["relaxed_ticks"] > 100 and relaxed["max_abs_command"] <= 0.2
    assert relaxed["max_gap_to_exact"] < 1e-8  # the relaxed QP's answer is daqp's too


def test_compiled_extra_tasks_run_in_the_compiled_loop():
    sc = _circle(0.2)
    hold = [OrientationTask(FixedRotation(sc.initial_pose.rotation), gain=10.0)]
    fast = simulate(sc, tasks=hold, compare_exact="all")
    slow = simulate(sc, tasks=hold, loop="python", compare_exact=False)
    assert fast.series["lambda2"].shape[1] == 6  # the position task's 3 rows and its 3
    np.testing.assert_allclose(slow.series["tau"], fast.series["tau"], rtol=0, atol=1e-12)
    assert fast.metrics["max_gap_to_exact"] < 1e-9
    free = simulate(sc, compare_exact=False)
    assert np.abs(fast.series["theta"]).max() < 1e-3 * np.abs(free.series["theta"]).max()


# ---------------------------------------------------------------- what a run reads of a task
def test_gains_and_offsets_are_keywords_in_one_order():
    import inspect

    circle = Circle([0, 0, 1.0], 0.05, 0.0, 2.0)
    for kind in (PositionTask, HeightTask, OrientationTask, PoseTask, PointingTask):
        params = inspect.signature(kind).parameters
        keywords = [n for n, p in params.items() if p.kind is p.KEYWORD_ONLY]
        firsts = [n for n, p in params.items() if p.kind is p.POSITIONAL_OR_KEYWORD]
        assert firsts == (["axis", "path"] if kind is PointingTask else ["path"]), kind
        order = [n for n in ("gain", "rotation_gain", "axis_gain", "offset") if n in keywords]
        assert [n for n in keywords if n in order] == order, kind
    with pytest.raises(TypeError):
        PositionTask(circle, [0.0, 0.0, 0.1])  # the old (path, offset, gain)
    with pytest.raises(TypeError):
        HeightTask(circle, 5.0)  # the old (rate, gain, offset)


def test_a_constant_rate_is_the_first_argument_as_numbers():
    pose = _random_pose()
    for task, rate in ((PositionTask([0.1, 0.2, 0.3]), [0.1, 0.2, 0.3]),
                       (OrientationTask([0.0, 0.1, 0.0]), [0.0, 0.1, 0.0]),
                       (PoseTask(np.arange(6.0)), np.arange(6.0)), (HeightTask(0.2), [0.2])):
        assert task.path is None and task.rows == len(rate)
        # a Python task, but for the shorthand's own position task (the compiled tick's α)
        assert (task.compiled_form() is None) == (task.kind != "position")
        np.testing.assert_array_equal(task.matrices(pose)[1], rate)
        R = np.eye(3)
        rotation, point = task.reference(0.0, R)
        assert rotation is R and point is None
        assert task.errors(np.zeros(1), np.zeros((1, 3)), np.eye(3)[None]) == {}
        assert task.tool_point is None and task.tool_axes is None and task.held_at(pose) is None
        with pytest.raises(ValueError, match="has no task record"):
            task.record  # noqa: B018


def test_each_kind_says_what_it_places_and_measures():
    tasks = _path_tasks()
    off = tasks["position"].offset
    assert not np.array_equal(off, np.zeros(3))
    expect = {"position": (off, None, ("p_d", "v_d", "error")),
              "orientation": (None, np.eye(3), ("orientation_error_deg",)),
              "pose": (off, np.eye(3), ("p_d", "v_d", "error", "orientation_error_deg")),
              "pointing": (off, tasks["pointing"].axis[None], ("p_d", "v_d", "error",
                                                               "axis_error_deg")),
              "height": (None, None, ()), "linear": (None, None, ())}
    t = np.linspace(0.0, 1.0, 7)
    P = np.tile(HOME.position, (7, 1))
    Rs = np.tile(np.eye(3), (7, 1, 1))
    for kind, (point, axes, names) in expect.items():
        task = tasks[kind]
        for got, want in ((task.tool_point, point), (task.tool_axes, axes)):
            assert (got is None) == (want is None), kind
            if want is not None:
                np.testing.assert_array_equal(got, want)
        errors = task.errors(t, P, Rs)
        assert tuple(errors) == task.error_names == names, kind
        if "error" in errors:
            pd, _ = task.path(t)
            np.testing.assert_allclose(errors["error"], pd - (P + off), atol=1e-15)


def test_a_stack_starts_where_its_tasks_have_no_error():
    from stewart_dnn.tasks import reference_pose, task_errors

    tasks = _path_tasks()
    for kind in ("position", "orientation", "pose", "pointing"):
        stack = [tasks[kind]]
        t = 0.37
        pose = reference_pose(stack, t, HOME)
        errors = task_errors(stack, np.array([t]), pose.position[None], pose.rotation[None])
        for name, value in errors.items():
            if name in ("error", "orientation_error_deg", "axis_error_deg"):
                np.testing.assert_allclose(value, 0.0, atol=1e-9, err_msg=f"{kind} {name}")
        if kind == "orientation":  # sets only the rotation: the position is start's
            np.testing.assert_array_equal(pose.position, HOME.position)
    # the first point task sets the point; each, in turn, what it controls of the rotation
    both = [tasks["orientation"], tasks["position"]]
    pose = reference_pose(both, 0.2)
    np.testing.assert_array_equal(pose.rotation, tasks["orientation"].path(0.2)[0])
    np.testing.assert_allclose(pose.transform(tasks["position"].offset),
                               tasks["position"].path(0.2)[0], atol=1e-15)
    errors = task_errors(both, np.array([0.2]), pose.position[None], pose.rotation[None])
    assert list(errors) == ["orientation_error_deg", "p_d", "v_d", "error"]


def test_the_desired_direction_is_a_unit_vector_from_the_tool_point():
    task = _path_tasks()["pointing"]
    t = np.linspace(0.0, 2.0, 9)
    u = task.desired_direction(t)
    q = task.target(t)[0] - task.path(t)[0]
    np.testing.assert_allclose(u, q / np.linalg.norm(q, axis=1)[:, None], atol=1e-15)
    np.testing.assert_allclose(task.desired_direction(0.5), task.desired_direction(t)[2],
                               atol=1e-15)
    rot = SineRotation([5.0, 4.0, 3.0], 1.0)
    turned = PointingTask([0.0, 0.0, 1.0], Circle([0, 0, 1.0], 0.05), direction=rot)
    np.testing.assert_allclose(turned.desired_direction(t), rot(t)[0][:, :, 2], atol=1e-15)


def test_a_task_held_at_a_pose_has_no_error_there_and_keeps_its_gains():
    pose = _random_pose()
    for kind, task in _path_tasks().items():
        held = task.held_at(pose)
        if kind in ("height", "linear"):
            assert held is None
            continue
        assert type(held) is type(task) and held.gains == task.gains
        errors = held.errors(np.array([0.0, 1.0]), np.tile(pose.position, (2, 1)),
                             np.tile(pose.rotation, (2, 1, 1)))
        for name in ("error", "orientation_error_deg", "axis_error_deg"):
            if name in errors:
                np.testing.assert_allclose(errors[name], 0.0, atol=1e-9, err_msg=kind)
        A2, alpha = held.rows_at(1.0, pose)  # and no feedback there
        np.testing.assert_allclose(alpha, 0.0, atol=1e-9, err_msg=kind)


def test_with_gains_changes_only_the_gains_of_the_record():
    for kind, task in _path_tasks().items():
        if kind == "linear":
            assert task.gains == {}
            with pytest.raises(ValueError, match="gain: not a gain of LinearTask"):
                task.with_gains(gain=1.0)
            continue
        changes = {name: value + 1.5 for name, value in task.gains.items()}
        new = task.with_gains(**changes)
        assert new.gains == changes and type(new) is type(task)
        a, b = task.record, new.record
        assert b[K.TK_GAIN] != a[K.TK_GAIN] or b[K.TK_GAIN_R] != a[K.TK_GAIN_R]
        keep = np.ones(a.size, dtype=bool)
        keep[[K.TK_GAIN, K.TK_GAIN_R]] = False
        np.testing.assert_array_equal(a[keep], b[keep])
        only = task.with_gains(gain=7.0)  # the other gains stay what they were
        assert only.gains == {**task.gains, "gain": 7.0}
    with pytest.raises(ValueError, match="axis_gain: not a gain of PoseTask"):
        _path_tasks()["pose"].with_gains(axis_gain=1.0)


def test_a_user_task_has_no_reference_by_default():
    task = HoldYawTask(1.0)
    R = np.eye(3)
    rotation, point = task.reference(0.0, R)
    assert rotation is R and point is None and task.held_at(HOME) is None
    assert task.errors(np.zeros(1), np.zeros((1, 3)), np.eye(3)[None]) == {}
    assert task.tool_point is None and task.tool_axes is None and task.gains == {}
