"""limits.py: the Limit protocol (rows, a declared affine form), the built-in limits, and
limits written as a user writes them, through Controller, simulate, simulate_batch and faults."""

import numpy as np
import pytest

from stewart_dnn import Geometry, Pose, Scenario
from stewart_dnn.controller import Controller, ControllerOptions
from stewart_dnn.errors import ScenarioError
from stewart_dnn.faults import Fault
from stewart_dnn.kinematics import jacobian
from stewart_dnn.limits import (
    ActuatorAccelerationLimit,
    LegSpeedLimit,
    Limit,
    LinearLimit,
    LockedLeg,
    StrokeLimit,
    affine_rows,
    box_rows,
    has_affine_form,
    previous_rows,
    stack_limits,
)
from stewart_dnn.paths import Point
from stewart_dnn.plants import KinematicPlant
from stewart_dnn.run import simulate, simulate_batch
from stewart_dnn.tasks import PositionTask


# ---------------------------------------------------------------- limits a user writes
class YawRateLimit(Limit):
    """``|ω_z| ≤ w``: rows ``±e6ᵀ A1⁻¹`` (``τ = A1 π̇``, eq 19) that change with the pose, so
    no affine form: a Python limit, stacked every tick."""

    def __init__(self, w):
        self.w = w

    def matrices(self, geometry, pose):
        row = np.linalg.solve(jacobian(geometry, pose).T, np.eye(6)[5])
        return np.vstack([row, -row]), np.array([self.w, self.w])


class PairSpeedLimit(Limit):
    """``|τ0 + τ1| ≤ c``: constant rows, declared in the affine form (compiled)."""

    def __init__(self, c):
        self.c = c

    def affine(self, geometry):
        return _PAIR_B.copy(), np.full(2, self.c), np.zeros((2, 6))


_PAIR_B = np.zeros((2, 6))
_PAIR_B[0, :2], _PAIR_B[1, :2] = 1.0, -1.0
YAW_RATE = 5e-4  # rad/s: below the ~1.6e-3 the circle's first ticks turn at unlimited
PAIR = 0.3  # m/s: below the ~0.4 the circle's legs 0 and 1 reach together


def _circle(duration=0.06):
    return Scenario.load("circle").with_overrides(duration=duration, mode="sampled")


def _ticks(ctrl, sc, n, fault_at=None, leg=0):
    """``n`` ticks of ``ctrl`` on the kinematic plant: each tick's Tick; leg ``leg`` locked
    from tick ``fault_at`` on, in the controller and in the plant."""
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    pose, out = plant.pose, []
    for i in range(n):
        if i == fault_at:
            ctrl.set_leg_speed(leg, 0.0)
            plant.set_leg_cap(leg, 0.0)
        tau = ctrl.step(i * 1e-3, pose)
        out.append(ctrl.last)
        pose = plant.apply(tau, 1e-3)
    return out


def _controller(sc, limits, **kw):
    return Controller(sc.geometry, sc.trajectory, limits, gain=sc.sampled_gain,
                      options=ControllerOptions.of(**kw))


# ---------------------------------------------------------------- the protocol
def test_a_limit_declares_whether_it_has_the_affine_form():
    g = Geometry.symmetric(0.8, 0.5, 20, 20, stroke=(0.8, 1.4), home_height=1.0)
    builtin = [LegSpeedLimit(0.1), StrokeLimit(), LockedLeg(0),
               LinearLimit(np.ones((1, 6)), [1.0])]
    assert all(lim.has_affine_form for lim in builtin) and has_affine_form(builtin)
    assert PairSpeedLimit(PAIR).has_affine_form
    assert not YawRateLimit(YAW_RATE).has_affine_form
    assert YawRateLimit(YAW_RATE).affine(g) is None
    assert not has_affine_form([*builtin, YawRateLimit(YAW_RATE)])
    assert affine_rows([LegSpeedLimit(0.1), YawRateLimit(YAW_RATE)], g) is None
    B, b0, S = affine_rows([PairSpeedLimit(PAIR), LegSpeedLimit(0.1)], g)
    assert B.shape == (14, 6) and b0.shape == (14,) and S.shape == (14, 6)


def test_a_limit_without_rows_is_refused_where_it_is_defined():
    with pytest.raises(TypeError, match="matrices.*or affine"):
        class NoRows(Limit):
            pass


def test_the_rows_of_an_affine_limit_follow_from_its_affine_form():
    g = Geometry.symmetric(0.8, 0.5, 20, 20, stroke=(0.8, 1.4), home_height=1.0)
    pose = Pose.from_euler([0.02, -0.01, 0.03], position=[0.01, 0.0, 1.0])

    class MyStroke(Limit):  # affine only: matrices() is the protocol's default
        def affine(self, geometry):
            return StrokeLimit(1e-3, 0.01).affine(geometry)

    for a, b in zip(MyStroke().matrices(g, pose), StrokeLimit(1e-3, 0.01).matrices(g, pose),
                    strict=True):
        np.testing.assert_array_equal(a, b)
    B, b = PairSpeedLimit(PAIR).matrices(g, pose)
    np.testing.assert_array_equal(B, _PAIR_B)
    np.testing.assert_array_equal(b, [PAIR, PAIR])


def test_malformed_affine_rows_are_named():
    class Bad(Limit):
        def affine(self, geometry):
            return np.zeros((2, 5)), np.zeros(2), np.zeros((2, 6))

    with pytest.raises(ValueError, match=r"Bad.affine: expected B, S of shape \(k, 6\)"):
        affine_rows([Bad()], Geometry.paper())


def test_objects_that_are_not_limits_are_refused_clearly():
    class Duck:  # has matrices(), but is no Limit: nothing declares its compiled form
        def matrices(self, geometry, pose):
            return np.zeros((0, 6)), np.zeros(0)

    g = Geometry.paper()
    with pytest.raises(ValueError, match=r"limits\[1\]: expected a Limit .*got Duck"):
        stack_limits([LegSpeedLimit(0.1), Duck()], g, g.home())
    sc = _circle()
    with pytest.raises(ValueError, match=r"limits\[1\]: expected a Limit"):
        _controller(sc, [LegSpeedLimit(0.1), Duck()])
    with pytest.raises(ScenarioError, match=r"limits\[0\]: expected a Limit"):
        simulate(sc, limits=[Duck()])


# ---------------------------------------------------------------- the built-in limits
@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: LegSpeedLimit(-1.0), "eta"),
        (lambda: LegSpeedLimit(np.ones(5)), "eta"),
        (lambda: LinearLimit(np.ones((2, 6)), np.ones(3)), "b: expected 2"),
        (lambda: LinearLimit(np.ones((2, 6)) * np.nan, np.ones(2)), "B: contains NaN"),
    ],
)
def test_invalid_limits(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_per_leg_speed_limit():
    lim = LegSpeedLimit([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    g = Geometry.paper()
    B, b = lim.matrices(g, g.home())
    np.testing.assert_array_equal(b, [0.1, 0.2, 0.3, 0.4, 0.5, 0.6] * 2)
    np.testing.assert_array_equal(B, np.vstack([np.eye(6), -np.eye(6)]))


def test_stroke_and_locked_leg_rows_are_box_rows():
    g = Geometry.symmetric(0.8, 0.5, 20, 20, stroke=(0.8, 1.4), home_height=1.0)
    B, b0, S = StrokeLimit(1e-3, 0.01).affine(g)
    rows = box_rows(B)
    assert list(rows) == [1, 2, 3, 4, 5, 6, -1, -2, -3, -4, -5, -6]
    np.testing.assert_allclose(b0[:6] + S[:6] @ np.full(6, 1.0), (1.39 - 1.0) / 1e-3)
    B, b0, _ = LockedLeg(3).affine(g)
    assert list(box_rows(B)) == [4, -4] and not b0.any()
    with pytest.raises(ValueError, match="leg"):
        LockedLeg(6)
    with pytest.raises(ValueError, match="no stroke"):
        StrokeLimit().affine(Geometry.paper())
    assert LegSpeedLimit(0.1).affine(g)[0].shape == (12, 6)


# ---------------------------------------------------------------- a user limit, end to end
def test_an_affine_user_limit_runs_compiled_with_the_builtins_bits():
    sc = _circle()
    mine = _controller(sc, [LegSpeedLimit(sc.eta), PairSpeedLimit(PAIR)])
    same = _controller(sc, [LegSpeedLimit(sc.eta), LinearLimit(_PAIR_B, [PAIR, PAIR])])
    assert mine.compiled and same.compiled
    a, b = _ticks(mine, sc, 60), _ticks(same, sc, 60)
    taus = np.array([t.tau for t in a])
    np.testing.assert_array_equal(taus, [t.tau for t in b])
    pair = np.abs(taus[:, 0] + taus[:, 1])
    assert pair.max() <= PAIR + 1e-9 and pair.max() > PAIR - 1e-6  # it binds


def test_a_python_limit_runs_per_tick_and_agrees_with_daqp():
    sc = _circle()
    ctrl = _controller(sc, [LegSpeedLimit(sc.eta), YawRateLimit(YAW_RATE)], compare_exact=True)
    free = _controller(sc, [LegSpeedLimit(sc.eta)])
    assert not ctrl.compiled and free.compiled
    ticks = _ticks(ctrl, sc, 60)
    assert max(t.gap_to_exact for t in ticks) < 1e-8
    assert all(t.status == "optimal" for t in ticks)
    yaw_rate = np.abs([t.solution.pose_rate[5] for t in ticks])
    assert yaw_rate.max() <= YAW_RATE + 1e-9
    # without it the yaw rate goes past the bound: the limit did something
    assert max(abs(t.solution.pose_rate[5]) for t in _ticks(free, sc, 60)) > 2 * YAW_RATE


@pytest.mark.parametrize("user", [PairSpeedLimit(PAIR), YawRateLimit(YAW_RATE)],
                         ids=["affine", "python"])
def test_set_leg_speed_with_a_user_limit_before_the_speed_limit(user):
    # the user's rows come first, so the speed limit's rows are not rows 0..11
    sc = _circle()
    ctrl = _controller(sc, [user, LegSpeedLimit(sc.eta)], compare_exact=True)
    assert ctrl.compiled == user.has_affine_form
    ticks = _ticks(ctrl, sc, 50, fault_at=20, leg=0)  # leg 0: the task stays feasible
    taus = np.array([t.tau for t in ticks])
    assert np.all(taus[20:, 0] == 0.0) and np.abs(taus[:20, 0]).max() > 1e-3
    assert all(t.status == "optimal" for t in ticks)
    assert max(t.gap_to_exact for t in ticks) < 1e-8  # daqp solves the same changed QP
    qp = ctrl.build_qp(0.05, sc.initial_pose)
    assert qp.b[2] == 0.0 and qp.b[2 + 6] == 0.0 and qp.b[2 + 3] == sc.eta


def test_simulate_and_batch_with_an_affine_user_limit():
    sc = _circle(0.1)
    mine = simulate(sc, limits=[PairSpeedLimit(PAIR)])
    same = simulate(sc, limits=[LinearLimit(_PAIR_B, [PAIR, PAIR])])
    np.testing.assert_array_equal(mine.series["tau"], same.series["tau"])
    assert mine.metrics["max_gap_to_exact"] < 1e-8
    tau = mine.series["tau"]
    assert np.abs(tau[:, 0] + tau[:, 1]).max() <= PAIR + 1e-9
    scs = [sc, sc.with_overrides(eta=0.2)]
    batch = simulate_batch(scs, limits=[PairSpeedLimit(PAIR)])
    for one, b in zip(scs, batch, strict=True):
        single = simulate(one, compare_exact=False, limits=[PairSpeedLimit(PAIR)])
        np.testing.assert_allclose(b.series["tau"], single.series["tau"], atol=1e-9)


def test_simulate_and_batch_with_a_python_limit():
    sc = _circle()
    res = simulate(sc, limits=[YawRateLimit(YAW_RATE)])
    assert res.status == "ok" and res.metrics["max_gap_to_exact"] < 1e-8
    free = simulate(sc, compare_exact=False)
    assert not np.array_equal(res.series["tau"], free.series["tau"])  # the limit acted
    scs = [sc, sc.with_overrides(eta=0.2)]
    for record in ("series", "metrics"):
        batch = simulate_batch(scs, record=record, limits=[YawRateLimit(YAW_RATE)])
        for one, b in zip(scs, batch, strict=True):
            single = simulate(one, compare_exact=False, limits=[YawRateLimit(YAW_RATE)])
            assert b.status == "ok"
            assert b.metrics["max_abs_tau"] == single.metrics["max_abs_tau"]
            if record == "series":
                np.testing.assert_array_equal(b.series["tau"], single.series["tau"])
            else:
                assert b.series == {}


@pytest.mark.parametrize("user", [PairSpeedLimit(PAIR), YawRateLimit(YAW_RATE)],
                         ids=["affine", "python"])
def test_scenario_faults_with_a_user_limit(user):
    sc = _circle(0.08).with_overrides(faults=(Fault(0, 0.03, "locked"),))
    res = simulate(sc, limits=[user])
    after = res.series["t"] >= 0.03
    assert res.status == "ok" and np.all(res.series["tau"][after, 0] == 0.0)
    assert res.metrics["max_iter_ticks"] == 0
    assert res.metrics["max_gap_to_exact"] < 1e-8
    (b,) = simulate_batch([sc], limits=[user])
    np.testing.assert_allclose(b.series["tau"], res.series["tau"], atol=1e-9)


@pytest.mark.parametrize("user", [PairSpeedLimit(PAIR), YawRateLimit(YAW_RATE)],
                         ids=["compiled", "python"])
def test_a_leg_sped_up_again_is_no_longer_clipped(user):
    # lowered, then raised again (a leg unlocked, η raised in `live`): the clipping box and
    # the QP's rows both follow, on the compiled tick and on the Python path
    sc = _circle()
    ctrl = _controller(sc, [user, LegSpeedLimit(sc.eta), LegSpeedLimit(0.3)])
    ctrl.set_leg_speed(0, 0.0)
    assert ctrl.box.tolist() == [0.0] + [sc.eta] * 5
    ctrl.set_leg_speed(0, 0.5)  # above the other limit's 0.3: that one binds
    assert ctrl.box.tolist() == [0.3] + [sc.eta] * 5
    ctrl.set_leg_speed(0, sc.eta)
    fresh = _controller(sc, [user, LegSpeedLimit(sc.eta), LegSpeedLimit(0.3)])
    assert ctrl.box.tolist() == fresh.box.tolist()
    a = np.array([t.tau for t in _ticks(ctrl, sc, 30)])
    b = np.array([t.tau for t in _ticks(fresh, sc, 30)])
    np.testing.assert_array_equal(a, b)
    assert np.abs(a[:, 0]).max() > 1e-3  # leg 0 moves again


# ---------------------------------------------------------------- the acceleration limit
def _accel_rig():
    g = Geometry.symmetric(0.8, 0.5, 20, 20, stroke=(0.8, 1.6), home_height=1.0)
    return g, g.home(), Point(g.home().position + np.array([0.04, -0.02, 0.03]))


class PythonAcceleration(Limit):
    """:class:`ActuatorAccelerationLimit`'s rows with no affine form: stacked in Python
    every tick, ``P τ_prev`` added there."""

    def __init__(self, a_max, dt):
        self.inner = ActuatorAccelerationLimit(a_max, dt)

    def matrices(self, geometry, pose):
        return self.inner.matrices(geometry, pose)

    def previous(self, geometry):
        return self.inner.previous(geometry)


def _step_run(limits, n=300, dt=1e-3):
    g, home, target = _accel_rig()
    ctrl = Controller(g, [PositionTask(target, gain=30.0)], limits)
    plant = KinematicPlant(g, home)
    taus = []
    for i in range(n):
        pose = plant.pose
        taus.append(ctrl.step_arrays(i * dt, pose.position, pose.rotation).copy())
        plant.apply(taus[-1], dt)
    return ctrl, np.array(taus), plant.pose.position - target.point


def test_acceleration_limit_is_checked_where_it_is_made():
    for bad in (0.0, -1.0, np.nan, np.inf, [1.0, 2.0]):
        with pytest.raises(ValueError, match="a_max"):
            ActuatorAccelerationLimit(bad, 1e-3)
    for bad in (0.0, -1e-3, np.nan):
        with pytest.raises(ValueError, match="dt"):
            ActuatorAccelerationLimit(1.0, bad)
    lim = ActuatorAccelerationLimit([1, 2, 3, 4, 5, 6], 0.01)
    np.testing.assert_allclose(lim.step, [0.01, 0.02, 0.03, 0.04, 0.05, 0.06])
    g = Geometry.paper()
    B, b0, S = lim.affine(g)
    np.testing.assert_array_equal(lim.previous(g), B)
    np.testing.assert_array_equal(b0, np.concatenate([lim.step, lim.step]))
    assert not S.any() and np.all(box_rows(B) != 0)
    P = previous_rows([LegSpeedLimit(0.1), lim], g)
    assert P.shape == (24, 6) and not P[:12].any()
    np.testing.assert_array_equal(P[12:], B)
    assert previous_rows([LegSpeedLimit(0.1)], g) is None


def test_a_step_target_ramps_at_the_acceleration_limit():
    a, dt, eta = 20.0, 1e-3, 0.25
    ctrl, taus, err = _step_run([LegSpeedLimit(eta), ActuatorAccelerationLimit(a, dt)])
    assert ctrl.compiled and ctrl.reason == ""
    steps = np.abs(np.diff(np.vstack([np.zeros(6), taus]), axis=0))
    assert steps.max() <= a * dt + 1e-12
    assert np.abs(taus).max() <= eta + 1e-12
    assert steps[0].max() == pytest.approx(a * dt)  # the first command is the limit's ramp
    assert np.linalg.norm(err) < 1e-4
    # without the limit the same step asks for its whole speed at once
    _, free, _ = _step_run([LegSpeedLimit(eta)], n=2)
    assert np.abs(free[0]).max() > 10 * a * dt


def test_the_python_path_adds_the_previous_command_as_the_compiled_tick():
    a, dt = 20.0, 1e-3
    fast, taus, _ = _step_run([LegSpeedLimit(0.25), ActuatorAccelerationLimit(a, dt)], n=80)
    slow, taus_py, _ = _step_run([LegSpeedLimit(0.25), PythonAcceleration(a, dt)], n=80)
    assert fast.compiled and not slow.compiled
    np.testing.assert_allclose(taus_py, taus, rtol=0, atol=1e-12)
    # build_qp's rows are the tick's: b0 + P τ_prev
    qp = fast.build_qp(80e-3, _accel_rig()[1])
    np.testing.assert_allclose(qp.b[12:], np.concatenate([a * dt + taus[-1],
                                                          a * dt - taus[-1]]))


def test_the_previous_command_can_be_the_one_sent():
    a, dt = 20.0, 1e-3
    ctrl, taus, _ = _step_run([LegSpeedLimit(0.25), ActuatorAccelerationLimit(a, dt)], n=40)
    last = ctrl.last
    ctrl.set_previous_command(np.zeros(6))  # the rig was sent a zero instead
    np.testing.assert_array_equal(ctrl.last.tau, taus[-1])
    g, home, _ = _accel_rig()
    tau = ctrl.step_arrays(40e-3, home.position, home.rotation)
    assert np.abs(tau).max() <= a * dt + 1e-15
    assert last is not ctrl.last
    with pytest.raises(ValueError, match="tau"):
        ctrl.set_previous_command([np.nan] * 6)


def test_the_certificate_reads_the_acceleration_rows_as_this_ticks_box():
    import stewart_dnn._kernels as K

    a, dt = 20.0, 1e-3
    ctrl, _, _ = _step_run([LegSpeedLimit(0.25), ActuatorAccelerationLimit(a, dt)], n=1)
    # writable copies, all alike: each mix of read-only views would compile the kernel anew
    J, A2, alpha, B, b, rowleg = (ctrl.packed.segment(k).copy()
                                  for k in ("J", "A2", "alpha", "B", "b", "rowleg"))
    work = np.empty(400)  # scratch, as the tick passes it (omitted: another signature)
    # the first tick's box is ±a dt: the step target's α (gain × 0.054 m) is out of it
    assert K.box_task_certificate(J, A2, alpha, B, b, rowleg, work) == K.CERT_INFEASIBLE
    assert ctrl.last_status == "relaxed"
    # a task inside it is decided feasible, and one the speed box alone admits is not
    inside = 0.1 * A2 @ np.linalg.solve(J, np.full(6, a * dt))
    assert K.box_task_certificate(J, A2, inside, B, b, rowleg, work) == K.CERT_FEASIBLE
    wide = A2 @ np.linalg.solve(J, np.full(6, 0.2))
    assert K.box_task_certificate(J, A2, wide, B, b, rowleg, work) == K.CERT_INFEASIBLE
    b_speed = b.copy()
    b_speed[12:] = np.inf  # without the acceleration rows: feasible
    assert K.box_task_certificate(J, A2, wide, B[:12], b_speed[:12],
                                  rowleg[:12], work) == K.CERT_FEASIBLE


def test_simulate_and_batch_keep_the_acceleration_limit():
    a, dt = 20.0, 1e-3
    sc = _circle(0.1)
    res = simulate(sc, limits=[ActuatorAccelerationLimit(a, dt)])
    free = simulate(sc, compare_exact=False)
    for r in (res, *simulate_batch([sc, sc.with_overrides(eta=0.2)],
                                   limits=[ActuatorAccelerationLimit(a, dt)])):
        steps = np.abs(np.diff(np.vstack([np.zeros(6), r.series["tau"]]), axis=0))
        assert r.status == "ok" and steps.max() <= a * dt + 1e-12
    assert res.metrics["max_gap_to_exact"] < 1e-8  # the exact QP has the same rows
    assert np.abs(free.series["tau"][0]).max() > 2 * a * dt  # free, the start jumps
