"""supervisor.py: what a Supervisor sends a rig — measurements and targets checked, a stale
state stopped, the start-up held, the acceleration limit kept, stop() for good."""

import dataclasses

import numpy as np
import pytest

from stewart_dnn import Geometry, Pose, Scenario
from stewart_dnn.controller import Controller
from stewart_dnn.errors import StewartDnnError, SupervisorError
from stewart_dnn.kinematics import actuator_coordinates
from stewart_dnn.limits import LegSpeedLimit
from stewart_dnn.plants import KinematicPlant
from stewart_dnn.supervisor import SUPERVISOR_STATUS, Supervised, Supervisor, SupervisorOptions
from stewart_dnn.trajectories import Circle

DT = 1e-3
ETA = 0.25
A_MAX = 20.0


def _geometry():
    return Geometry.symmetric(0.8, 0.5, 20, 20, stroke=(0.8, 1.6), home_height=1.0)


def _supervisor(acceleration=None, **opts):
    g = _geometry()
    path = Circle(g.home().position, 0.03, period=2.0)
    ctrl = Controller(g, path, [LegSpeedLimit(ETA)], gain=20.0)
    return Supervisor(ctrl, SupervisorOptions(acceleration=acceleration, period=DT, **opts))


def _started(pose=None, **kw):
    """A supervisor that has measured the rig at rest at ``pose`` (default home), at t = 0;
    the plant."""
    sup = _supervisor(**kw)
    plant = KinematicPlant(sup.geometry, sup.geometry.home() if pose is None else pose)
    assert sup.measure(0.0, plant.lengths) is None
    return sup, plant


def _run(sup, plant, t0, n):
    """``n`` ticks on the kinematic plant from ``t0``, measuring after each: the commands."""
    taus = []
    for i in range(n):
        t = t0 + i * DT
        s = sup.tick(t)
        taus.append(s.tau)
        plant.apply(s.tau, DT)
        assert sup.measure(t + DT, plant.lengths) is None
    return np.array(taus)


# ---------------------------------------------------------------- measurements
def test_far_and_nan_measurements_are_refused_counted_and_the_last_good_kept():
    sup, plant = _started()
    good, pose = sup.positions, sup.pose
    for bad in (np.full(6, 1e20), [np.nan, 1, 1, 1, 1, 1], np.ones(5), "x", [1e20] * 3 + [1] * 3):
        assert sup.measure(1e-3, bad)
    assert sup.counts["glitches"] == 5 and sup.counts["measurements"] == 6
    assert "outside the stroke" in sup.measure(1e-3, np.full(6, 1e20))
    assert "NaN" in sup.measure(1e-3, [np.nan] * 6)
    np.testing.assert_array_equal(sup.positions, good)
    assert sup.pose is pose
    assert sup.tick(1e-3).status == "holding"  # the last good state still ticks


def test_a_jump_beyond_the_actuators_speed_is_a_glitch_a_plausible_one_is_not():
    sup, plant = _started(jump_margin=2.0)
    q = plant.lengths
    # in 1 ms an actuator moves at most η dt = 0.25 mm; the margin allows 0.5 mm + the floor
    jump = q + np.array([0.002, 0, 0, 0, 0, 0])
    reason = sup.measure(1e-3, jump)
    assert reason and "actuator 0 moved" in reason and "glitch" in reason
    assert sup.counts["glitches"] == 1
    assert sup.measure(1e-3, q + ETA * 1e-3 * np.array([1, -1, 1, 0, 0, 0])) is None
    # after longer, the same jump is plausible
    assert sup.measure(0.02, jump) is None
    assert "before the last good" in sup.measure(0.01, jump)


def test_no_measurement_for_longer_than_the_timeout_is_stale_and_resumes():
    sup, plant = _started(state_timeout=0.02, acceleration=A_MAX)
    assert sup.set_target(sup.target[0] + [0.02, 0, 0]) is None
    moving = sup.tick(0.02)
    assert moving.status == "tracking" and np.abs(moving.tau).max() > 0
    stale = sup.tick(0.0201)
    assert stale.status == "stale" and "no good measurement" in stale.reason
    assert not stale.tau.any() and stale.tick_status is None
    assert sup.counts["stale_ticks"] == 1
    assert sup.measure(0.05, plant.lengths) is None  # a glitch would not revive it
    back = sup.tick(0.051)
    assert back.status == "tracking"
    # after a zero command the acceleration limit ramps from zero again
    assert 0 < np.abs(back.tau).max() <= A_MAX * DT + 1e-12


# ---------------------------------------------------------------- targets
def test_bad_targets_are_refused_with_a_reason_and_the_last_valid_one_held():
    sup, plant = _started()
    p0, R0 = sup.target
    assert sup.set_target(p0 + [0.01, 0, 0]) is None
    p1 = sup.target[0]
    refusals = {
        "finite": [np.nan, 0, 1],
        "3-vector": [0.0, 1.0],
        "workspace": p0 + [0, 0, 2.0],  # legs beyond the 1.6 m stroke
    }
    for word, bad in refusals.items():
        reason = sup.set_target(bad)
        assert reason and word in reason, (word, reason)
    assert "rotation" in sup.set_target(p0, rotation=2 * np.eye(3))
    assert sup.counts["refused_targets"] == 4 and sup.counts["targets"] == 5
    np.testing.assert_array_equal(sup.target[0], p1)
    np.testing.assert_array_equal(sup.target[1], R0)


def test_a_target_before_any_measurement_is_refused():
    sup = _supervisor()
    assert "no measurement yet" in sup.set_target(sup.geometry.home().position)
    s = sup.tick(0.0)
    assert s.status == "waiting" and not s.tau.any()


# ---------------------------------------------------------------- start-up, step, stop
def test_start_up_holds_the_measured_pose():
    pose = Pose.from_euler([0.02, -0.01, 0.03], position=[0.01, -0.02, 1.05])
    sup, plant = _started(pose, acceleration=A_MAX)
    assert sup.status == "holding"
    np.testing.assert_allclose(sup.pose.position, pose.position, atol=1e-9)
    taus = _run(sup, plant, 0.0, 20)
    assert np.abs(taus).max() < 1e-9  # at rest where it was measured: nothing moves
    assert sup.tick(0.02).status == "holding"


def test_a_step_target_is_reached_within_every_limit():
    sup, plant = _started(acceleration=A_MAX)
    goal = sup.target[0] + np.array([0.03, -0.02, 0.02])
    assert sup.set_target(goal) is None
    taus = _run(sup, plant, 0.0, 600)
    steps = np.abs(np.diff(np.vstack([np.zeros(6), taus]), axis=0))
    assert np.abs(taus).max() <= ETA + 1e-12
    assert steps.max() <= A_MAX * DT + 1e-12
    assert steps[0].max() == pytest.approx(A_MAX * DT)  # the ramp binds at the jump
    np.testing.assert_allclose(plant.pose.position, goal, atol=1e-5)
    assert sup.status == "tracking" and sup.counts["ticks"] == 600


def test_without_the_acceleration_limit_the_step_jumps():
    sup, plant = _started()
    assert sup.set_target(sup.target[0] + np.array([0.03, 0, 0])) is None
    assert np.abs(sup.tick(0.0).tau).max() > 5 * A_MAX * DT


def test_stop_sends_zero_and_later_ticks_stay_zero():
    sup, plant = _started(acceleration=A_MAX)
    sup.set_target(sup.target[0] + [0.02, 0, 0])
    _run(sup, plant, 0.0, 5)
    s = sup.stop()
    assert s.status == "stopped" and not s.tau.any()
    sup.measure(6e-3, plant.lengths)
    sup.set_target(sup.target[0])
    later = sup.tick(6e-3)
    assert later.status == "stopped" and not later.tau.any() and sup.status == "stopped"


def test_follow_runs_the_controllers_path_from_where_the_rig_is():
    sup, plant = _started(acceleration=A_MAX)
    sup.follow()
    taus = _run(sup, plant, 1.0, 400)
    assert sup.status == "tracking" and np.abs(taus).max() > 0
    assert np.abs(taus).max() <= ETA + 1e-12
    assert np.abs(np.diff(taus, axis=0)).max() <= A_MAX * DT + 1e-12
    path = sup.controller.trajectory
    pd, _ = path(np.array([0.4]))
    assert np.linalg.norm(plant.pose.position - pd[0]) < 2e-3


def test_a_rotary_rig_measures_crank_angles():
    sc = Scenario.load("rotary")
    ctrl = sc.with_overrides(mode="sampled", gain=sc.sampled_gain).controller()
    sup = Supervisor(ctrl, SupervisorOptions(acceleration=200.0, period=1.0 / sc.rate))
    theta = actuator_coordinates(sc.geometry, sc.initial_pose)
    assert sup.measure(0.0, theta) is None
    np.testing.assert_allclose(sup.pose.position, sc.initial_pose.position, atol=1e-9)
    assert "servo range" in sup.measure(1e-3, theta + 3.0)
    assert sup.tick(1e-3).status == "holding" and sup.measured_at == 0.0
    p0 = sup.target[0]
    assert "unreachable" in sup.set_target(p0 + [0, 0, 0.05])  # no rod reaches up there
    assert "servo range" in sup.set_target(p0 + [0, 0, -0.02])
    assert "reach" in sup.set_target(p0 + [0, 0, 1.0])
    assert sup.set_target(p0 + [0.005, 0, 0]) is None


# ---------------------------------------------------------------- settings and records
@pytest.mark.parametrize("bad", [
    {"state_timeout": 0.0}, {"state_timeout": np.nan}, {"jump_margin": 0.5},
    {"acceleration": -1.0}, {"acceleration": [1.0, 2.0]}, {"acceleration": "fast"},
    {"period": 0.0}, {"jump_floor": -1e-3},
])
def test_bad_options_are_refused_at_construction(bad):
    key = next(iter(bad))
    with pytest.raises(SupervisorError, match=key) as info:
        SupervisorOptions(**bad)
    assert isinstance(info.value, ValueError) and isinstance(info.value, StewartDnnError)


def test_a_supervisor_needs_a_controller_and_its_options():
    with pytest.raises(SupervisorError, match="controller"):
        Supervisor("controller")
    ctrl = _supervisor().controller
    with pytest.raises(SupervisorError, match="options"):
        Supervisor(ctrl, {"state_timeout": 0.02})


def test_settings_changed_while_running_are_checked():
    sup, plant = _started(acceleration=A_MAX)
    for setter, bad in ((sup.set_eta, -1.0), (sup.set_gain, np.nan),
                        (sup.set_orientation_gain, -2.0), (sup.set_acceleration, 0.0)):
        with pytest.raises(SupervisorError):
            setter(bad)
    sup.set_eta(0.05)
    sup.set_acceleration(50.0)
    sup.set_target(sup.target[0] + [0.03, 0, 0])
    taus = _run(sup, plant, 0.0, 100)
    assert np.abs(taus).max() <= 0.05 + 1e-12
    assert np.abs(np.diff(taus, axis=0)).max() <= 50.0 * DT + 1e-12
    sup.set_gain(5.0)
    assert sup.controller.gain == 5.0


def test_a_supervised_tick_is_a_frozen_record():
    sup, _ = _started()
    s = sup.tick(0.0)
    assert isinstance(s, Supervised) and s.status in SUPERVISOR_STATUS
    assert s.tick_status == "optimal" and s.reason == ""
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.status = "stopped"
    with pytest.raises(ValueError):
        s.tau[0] = 1.0
    assert set(sup.counts) >= {"ticks", "stale_ticks", "glitches", "refused_targets",
                               "relaxed"}


def test_the_callers_controller_is_left_as_it_was():
    g = _geometry()
    ctrl = Controller(g, Circle(g.home().position, 0.03), [LegSpeedLimit(ETA)], gain=20.0)
    sup = Supervisor(ctrl, SupervisorOptions(acceleration=A_MAX))
    plant = KinematicPlant(g, g.home())
    sup.measure(0.0, plant.lengths)
    sup.tick(0.0)
    sup.set_gain(3.0)
    sup.set_orientation_gain(1.0)
    sup.set_eta(0.1)
    assert sup.controller is not ctrl and ctrl.last is None
    assert ctrl.gain == 20.0 and ctrl.orientation_gain == 0.0
    np.testing.assert_array_equal(ctrl.box, np.full(6, ETA))
    assert SupervisorOptions(acceleration=2.0) == SupervisorOptions(acceleration=2.0)
    assert SupervisorOptions(acceleration=[1, 2, 3, 4, 5, 6]).acceleration == (1, 2, 3, 4, 5, 6)


def test_a_controller_without_feedback_gain_is_refused():
    g = _geometry()
    open_loop = Controller(g, Circle(g.home().position, 0.03), [LegSpeedLimit(ETA)])
    with pytest.raises(SupervisorError, match="no feedback gain"):
        Supervisor(open_loop)
    sup, _ = _started()
    with pytest.raises(SupervisorError, match="gain"):
        sup.set_gain(0.0)
