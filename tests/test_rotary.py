"""Rotary (6-RSS) actuation: inverse kinematics, the actuator Jacobian, forward kinematics,
branches, singular cranks, files and presets (docs/rotary.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from stewart_dnn import _kernels as K
from stewart_dnn.actuation import Prismatic, Rotary
from stewart_dnn.errors import KinematicsError
from stewart_dnn.geometry import Geometry
from stewart_dnn.kinematics import (
    actuator_coordinates,
    crank_margins,
    forward_kinematics,
    jacobian,
    leg_lengths,
)
from stewart_dnn.pose import Pose


def random_rotary(rng: np.random.Generator) -> Geometry:
    """A random rig of the hobby family (radii, spreads, horn, rod and pose all drawn)."""
    while True:
        try:
            return Geometry.rotary_symmetric(
                base_radius=rng.uniform(0.05, 0.2), platform_radius=rng.uniform(0.04, 0.15),
                base_spread_deg=rng.uniform(10, 60), platform_spread_deg=rng.uniform(10, 80),
                crank_length=rng.uniform(0.015, 0.04), rod_length=rng.uniform(0.1, 0.25),
                angle_range_deg=(-80.0, 80.0))
        except ValueError:
            continue


def random_pose(g: Geometry, rng: np.random.Generator, scale: float = 1.0) -> Pose:
    """A pose near home; redrawn until every rod reaches its point."""
    while True:
        p = g.home().position + rng.normal(0.0, 0.004 * scale, 3)
        R = Rotation.from_rotvec(rng.normal(0.0, 0.04 * scale, 3)).as_matrix()
        pose = Pose(p, R)
        try:
            actuator_coordinates(g, pose)
            return pose
        except KinematicsError:
            continue


def _ik_scipy(g: Geometry, pose: Pose, i: int) -> tuple[float, float]:
    """Both crank angles of leg i: roots of |P_i − c_i(θ)| − d on (−π, π], bracketed on a
    fine grid and polished by brentq (no closed form)."""
    act = g.actuation
    P = pose.position + pose.rotation @ g.platform_points[i]

    def f(th: float) -> float:
        return float(np.linalg.norm(P - act.crank_tips(np.full(6, th))[i]) - act.rod_length[i])

    grid = np.linspace(-math.pi, math.pi, 4001)
    vals = [f(t) for t in grid]
    roots = [brentq(f, grid[k], grid[k + 1], xtol=1e-15)
             for k in range(len(grid) - 1) if vals[k] * vals[k + 1] < 0]
    assert len(roots) == 2
    return roots[0], roots[1]


def test_hobby_preset_home_is_horizontal_cranks():
    g = Geometry.hobby()
    assert g.is_rotary and g.stroke is None
    theta = actuator_coordinates(g, g.home())
    np.testing.assert_allclose(theta, 0.0, atol=1e-12)
    assert np.all(crank_margins(g, g.home()) > 0.9)


def test_ik_matches_an_independent_numeric_solve():
    rng = np.random.default_rng(1)
    for _ in range(5):
        g = random_rotary(rng)
        pose = random_pose(g, rng)
        theta = actuator_coordinates(g, pose)
        for i in range(6):
            roots = _ik_scipy(g, pose, i)
            assert min(abs(theta[i] - r) for r in roots) < 1e-10


def test_branch_is_the_sign_of_n_dot_w_prime():
    rng = np.random.default_rng(2)
    g = random_rotary(rng)
    pose = random_pose(g, rng)
    act = g.actuation
    theta = {}
    for sigma in (1.0, -1.0):
        # the home check would refuse the other branch (outside its range), so evaluate
        # the kernel on the actuation row directly
        row = act.with_branch(np.full(6, sigma)).packed()
        th = np.empty(6)
        K.rotary_angles_into(row, g.platform_points, pose.position.copy(),
                             pose.rotation.copy(), th)
        c = act.crank_tips(th)
        n = pose.position + g.platform_points @ pose.rotation.T - c
        wp = (-np.sin(th)[:, None] * act.crank_zero + np.cos(th)[:, None] * act.crank_perp)
        assert np.all(np.sign(np.sum(n * wp, axis=1)) == sigma)
        theta[sigma] = th
    # the two branches are the two roots of the independent solve
    for i in range(6):
        roots = sorted(_ik_scipy(g, pose, i))
        assert sorted([theta[1.0][i], theta[-1.0][i]]) == pytest.approx(roots, abs=1e-10)


def _fd_jacobian(g: Geometry, pose: Pose, eps: float = 1e-6) -> np.ndarray:
    """Central differences of the IK along v and along ω (R ← exp([δω]×) R)."""
    J = np.empty((6, 6))
    for k in range(6):
        d = np.zeros(6)
        d[k] = eps

        def at(s: float, d: np.ndarray = d) -> np.ndarray:
            E = Rotation.from_rotvec(s * d[3:]).as_matrix()
            return actuator_coordinates(g, Pose(pose.position + s * d[:3], E @ pose.rotation))

        J[:, k] = (at(1.0) - at(-1.0)) / (2 * eps)
    return J


def test_jacobian_matches_finite_differences_of_ik():
    rng = np.random.default_rng(3)
    for _ in range(5):
        g = random_rotary(rng)
        pose = random_pose(g, rng)
        J = jacobian(g, pose)
        Jfd = _fd_jacobian(g, pose)
        assert np.max(np.abs(J - Jfd)) <= 1e-7 * np.max(np.abs(J))


def test_ik_fk_round_trip():
    rng = np.random.default_rng(4)
    worst = 0.0
    for _ in range(10):
        g = random_rotary(rng)
        for _ in range(3):
            pose = random_pose(g, rng, scale=2.0)
            theta = actuator_coordinates(g, pose)
            back = forward_kinematics(g, theta, guess=g.home(), tol=1e-14)
            assert isinstance(back, Pose)
            worst = max(worst, float(np.max(np.abs(back.position - pose.position))))
            assert np.max(np.abs(back.rotation - pose.rotation)) <= 1e-11
    assert worst <= 1e-12


def test_fk_residual_is_the_rods_length_error():
    g = Geometry.hobby()
    pose = random_pose(g, np.random.default_rng(5))
    theta = actuator_coordinates(g, pose)
    f = np.empty(6)
    row = np.array(g.packed_actuation)
    cost = K.rotary_fk_residual_into(row, g.platform_points, theta, pose.position.copy(),
                                     pose.rotation.copy(), f)
    assert cost <= 1e-28
    # a servo turned by 0.01 rad: its rod's error is what the crank tip moved along it
    theta[2] += 0.01
    K.rotary_fk_residual_into(row, g.platform_points, theta, pose.position.copy(),
                              pose.rotation.copy(), f)
    c = g.actuation.crank_tips(theta)
    P = pose.position + pose.rotation @ g.platform_points[2]
    assert f[2] == pytest.approx(g.actuation.rod_length[2] - np.linalg.norm(P - c[2]), abs=1e-15)
    assert abs(f[2]) > 1e-5 and np.all(np.abs(np.delete(f, 2)) < 1e-15)


def _singular_rig() -> tuple[Geometry, Pose]:
    """The hobby rig and a pose where leg 0's rod continues its crank (collinear): the
    platform point placed on the crank's line, a rod length beyond the tip."""
    g = Geometry.hobby()
    act = g.actuation
    theta0 = 0.3
    c = act.crank_tips(np.full(6, theta0))[0]
    w = (np.cos(theta0) * act.crank_zero[0] + np.sin(theta0) * act.crank_perp[0])
    target = c + act.rod_length[0] * w  # crank and rod collinear
    # move the platform (R = I) so that b'_0 lands on target
    p = target - g.platform_points[0]
    return g, Pose(p, np.eye(3))


def test_collinear_crank_and_rod_is_detected_as_singular():
    g, pose = _singular_rig()
    row = np.array(g.packed_actuation)
    J = np.empty((6, 6))
    th = np.empty(6)
    K.rotary_jacobian_into(row, g.platform_points, pose.position.copy(), pose.rotation.copy(),
                           J, th)
    margin = row[K.ACT_MARGIN:K.ACT_MARGIN + 6]
    assert th[0] == pytest.approx(0.3, abs=1e-6)  # the one (double) root
    assert margin[0] < 1e-6
    # its row of J_a blows up (at home every entry is below 200 rad/m)
    assert np.max(np.abs(jacobian(g, g.home()))) < 200.0
    assert not np.isfinite(J[0]).all() or np.max(np.abs(J[0])) > 1e6
    # a little nearer the shaft, the two roots part and the margin grows like √(gap)
    c = g.actuation.shaft_points[0]
    off = Pose(pose.position + 1e-4 * (c - pose.position - g.platform_points[0]), np.eye(3))
    K.rotary_jacobian_into(row, g.platform_points, off.position.copy(), off.rotation.copy(),
                           J, th)
    assert 1e-4 < row[K.ACT_MARGIN] < 0.2 and np.isfinite(J[0]).all()


def test_singular_and_unreachable_home_are_refused():
    g = Geometry.hobby()
    act = g.actuation
    # a home height that the rods cannot reach
    with pytest.raises(ValueError, match="unreachable"):
        Geometry.rotary(act, g.platform_points, home_height=0.5)
    # home where every rod lies level with its horizontal crank (platform points at the
    # cranks' height): n_i in the crank's plane with the shaft axis, margin 0
    b = np.array(g.platform_points)
    b[:, 2] = -0.1
    c = act.crank_tips(np.zeros(6))
    rods = np.linalg.norm(b[:, :2] - c[:, :2], axis=1)
    flat = Rotary(act.shaft_points, act.shaft_axes, act.crank_length, rods, act.angle_limits,
                  act.branch, act.crank_zero)
    with pytest.raises(ValueError, match="crank is singular"):
        Geometry.rotary(flat, b, home_height=0.1)
    # the same rods 1 mm longer: the rods tilt, and the rig is accepted
    longer = Rotary(act.shaft_points, act.shaft_axes, act.crank_length, rods + 1e-3,
                    act.angle_limits, act.branch, act.crank_zero)
    b[:, 2] = -0.09
    assert Geometry.rotary(longer, b, home_height=0.1).is_rotary


@pytest.mark.parametrize("bad, match", [
    ({"shaft_axes": np.zeros((6, 3))}, "shaft_axes: leg 0's axis"),
    ({"shaft_axes": np.tile([0.0, 0.0, 1.0], (6, 1))}, "vertical"),
    ({"crank_zero": Geometry.hobby().actuation.shaft_axes + [0.0, 0.0, 0.1]},
     "crank_zero: leg 0.*perpendicular"),
    ({"crank_length": -0.01}, "crank_length"),
    ({"rod_length": np.nan}, "rod_length"),
    ({"angle_limits": (1.0, -1.0)}, "angle_limits"),
    ({"branch": 0.5}, "branch"),
])
def test_bad_rotary_parameters_name_the_field(bad, match):
    act = Geometry.hobby().actuation
    kw = {"shaft_points": act.shaft_points, "shaft_axes": act.shaft_axes,
          "crank_length": 0.025, "rod_length": 0.12, "angle_limits": (-1.0, 1.0),
          "branch": 1.0, "crank_zero": None}
    kw.update(bad)
    with pytest.raises(ValueError, match=match):
        Rotary(**kw)


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_rotary_geometry_file_round_trip(tmp_path, suffix):
    g = Geometry.hobby()
    path = tmp_path / ("g" + suffix)
    g.save(path)
    back = Geometry.load(path)
    assert back.is_rotary and back.name == "hobby"
    np.testing.assert_allclose(back.actuation.packed(), g.actuation.packed(), atol=1e-15)
    pose = random_pose(g, np.random.default_rng(6))
    np.testing.assert_allclose(actuator_coordinates(back, pose), actuator_coordinates(g, pose),
                               atol=1e-13)


def test_rotary_files_with_bad_actuation_name_the_key(tmp_path):
    text = Geometry.hobby().to_dict()
    for key, val, match in (("kind", "hydraulic", "actuation.kind"),
                            ("shaft_axes", [[0, 0, 0]] * 6, "actuation.shaft_axes"),
                            ("angle_limits_deg", [10], "actuation.angle_limits_deg"),
                            ("colour", 1, "actuation.colour: unknown key")):
        d = {**text, "actuation": {**text["actuation"], key: val}}
        with pytest.raises(ValueError, match=match):
            Geometry.from_dict(d, source="g.toml")
    d = {**text, "home_height": 1.0}
    with pytest.raises(ValueError, match="g.toml: home pose unreachable"):
        Geometry.from_dict(d, source="g.toml")


def test_prismatic_geometry_is_unchanged():
    g = Geometry.paper()
    assert isinstance(g.actuation, Prismatic) and not g.is_rotary
    assert "actuation" not in g.to_dict()
    pose = g.home()
    np.testing.assert_array_equal(actuator_coordinates(g, pose), leg_lengths(g, pose))
    np.testing.assert_array_equal(crank_margins(g, pose), np.ones(6))


# ---------------------------------------------------------------------- control
OMEGA_MAX = math.radians(60.0) / 0.1  # a hobby servo's "0.1 s / 60°": 10.47 rad/s


def _run(g: Geometry, traj, limits, ticks: int, dt: float = 1e-3, faults=(),
         compare_exact: bool = True):
    """Controller ⇄ KinematicPlant at 1/dt; per tick: the error to p_d after the step,
    the command, the gap to daqp, the servo angles, the status."""
    from stewart_dnn import Controller, ControllerOptions, KinematicPlant

    pose = Pose(traj(0.0)[0], np.eye(3))
    ctrl = Controller(g, traj, limits=limits, gain=50.0,
                      options=ControllerOptions.of(
                          compare_exact=compare_exact, length_scale=g.size, orientation_gain=5.0))
    plant = KinematicPlant(g, pose)
    out = {k: [] for k in ("err", "tau", "gap", "theta", "status")}
    for i in range(ticks):
        for tick_f, leg, eta in faults:
            if tick_f == i:
                ctrl.set_leg_speed(leg, eta)
                plant.set_leg_cap(leg, eta)
        tau = ctrl.step(i * dt, pose).copy()
        out["gap"].append(ctrl.last.gap_to_exact)
        out["status"].append(ctrl.last.status)
        out["tau"].append(tau)
        pose = plant.apply(tau, dt)
        out["theta"].append(plant.lengths)
        out["err"].append(float(np.linalg.norm(traj(i * dt + dt)[0] - pose.position)))
    return {k: np.array(v) for k, v in out.items()}


def test_sampled_tracking_on_the_kinematic_plant():
    from stewart_dnn.limits import ActuatorRangeLimit, ActuatorSpeedLimit
    from stewart_dnn.trajectories import Circle

    g = Geometry.hobby()
    traj = Circle(center=[0.0, 0.0, 0.115], radius=0.02, tilt_deg=30.0, period=0.5)
    run = _run(g, traj, [ActuatorSpeedLimit(OMEGA_MAX), ActuatorRangeLimit(1e-3)], 300)
    assert np.max(run["err"][100:]) < 1e-4
    assert np.max(np.abs(run["tau"])) <= OMEGA_MAX
    assert np.max(np.abs(run["tau"])) > 0.5 * OMEGA_MAX  # the bound is near: a real test
    assert np.max(run["gap"]) <= 1e-9  # network = daqp on every tick
    assert set(run["status"]) == {"optimal"}


def test_servo_rates_are_bounded_when_the_task_asks_for_more():
    from stewart_dnn.limits import ActuatorRangeLimit, ActuatorSpeedLimit
    from stewart_dnn.trajectories import Circle

    g = Geometry.hobby()
    slow = 2.0  # rad/s: the 20 mm circle in 0.5 s needs about 6.5
    traj = Circle(center=[0.0, 0.0, 0.115], radius=0.02, tilt_deg=30.0, period=0.5)
    run = _run(g, traj, [ActuatorSpeedLimit(slow), ActuatorRangeLimit(1e-3)], 200)
    assert np.max(np.abs(run["tau"])) <= slow
    assert np.max(np.abs(run["tau"])) == pytest.approx(slow)
    assert "relaxed" in set(run["status"])


def test_servo_angle_range_holds_at_velocity_level():
    from stewart_dnn.limits import ActuatorRangeLimit, ActuatorSpeedLimit
    from stewart_dnn.trajectories import FromFunction

    g = Geometry.hobby()
    lo, hi = g.actuator_range
    # a point that rises 0.1 m/s, far past what ±60° servos reach (about 0.15 m)
    home = g.home().position

    def up(t):
        t = np.asarray(t, dtype=float)
        p = home + np.multiply.outer(t, [0.0, 0.0, 0.1])
        v = np.broadcast_to([0.0, 0.0, 0.1], p.shape).copy()
        return p, v

    traj = FromFunction(up)
    run = _run(g, traj, [ActuatorSpeedLimit(OMEGA_MAX), ActuatorRangeLimit(1e-3)], 600,
               compare_exact=False)
    theta = run["theta"]
    assert np.max(theta) <= hi + 1e-12 and np.min(theta) >= lo - 1e-12
    assert np.max(theta) > hi - 1e-3  # the servos did reach their range's end


def test_locked_and_slow_servos():
    from stewart_dnn.limits import ActuatorRangeLimit, ActuatorSpeedLimit
    from stewart_dnn.trajectories import Circle

    g = Geometry.hobby()
    traj = Circle(center=[0.0, 0.0, 0.115], radius=0.01, tilt_deg=30.0, period=1.0)
    run = _run(g, traj, [ActuatorSpeedLimit(OMEGA_MAX), ActuatorRangeLimit(1e-3)], 200,
               faults=[(50, 2, 0.0), (50, 4, 0.3)], compare_exact=False)
    theta = run["theta"]
    assert np.all(theta[50:, 2] == theta[49, 2])  # locked: servo 2 holds its angle
    assert np.max(np.abs(run["tau"][50:, 2])) == 0.0
    assert np.max(np.abs(run["tau"][50:, 4])) <= 0.3
    assert np.max(np.abs(np.diff(theta[:50, 2]))) > 0.0  # it did move before


def test_compiled_simulate_matches_the_python_loop_and_meets_the_numbers():
    from stewart_dnn import simulate

    res = simulate("rotary")
    py = simulate("rotary", loop="python")
    assert res.status == "ok" and res.scenario.geometry.is_rotary
    np.testing.assert_array_equal(res.series["p"], py.series["p"])
    m = res.metrics
    assert m["max_error_after_transient_m"] < 1e-4
    assert m["max_abs_command"] <= OMEGA_MAX
    assert m["max_gap_to_exact"] <= 1e-9
    # the recorded actuator coordinates are the servo angles, inside ±60°
    assert np.max(np.abs(res.series["r"])) < math.radians(60.0)


def test_rotary_seat_tracks_a_6dof_profile_within_the_servo_bounds():
    from stewart_dnn import simulate
    from stewart_dnn.scenario import SHIPPED_SCENARIOS, Scenario

    assert "rotary_seat" in SHIPPED_SCENARIOS
    sc = Scenario.load("rotary_seat")
    assert sc.geometry.is_rotary and sc.tasks and sc.tasks[0].rows == 6 and sc.eta == OMEGA_MAX
    res = simulate(sc, compare_exact="all")
    m = res.metrics
    assert res.status == "ok" and m["relaxed_ticks"] == 0 and m["max_iter_ticks"] == 0
    assert m["max_error_after_transient_m"] < 1e-4  # after 0.1 s, on the kinematic plant
    assert m["max_orientation_error_after_transient_deg"] < 0.01
    assert m["max_gap_to_exact"] <= 1e-9  # the network's τ is daqp's on every tick's QP
    tau = np.abs(res.series["tau"])
    assert np.max(tau) <= OMEGA_MAX and m["max_bound_violation"] == 0.0
    assert np.max(tau) > 0.3 * OMEGA_MAX  # the profile does work the servos
    assert np.max(np.abs(res.series["r"])) < math.radians(60.0)  # inside the servo range
    slow = simulate(sc, loop="python", compare_exact=False, duration=0.5)
    n = len(slow.series["t"])
    np.testing.assert_allclose(slow.series["tau"], res.series["tau"][:n], rtol=0, atol=1e-12)


def test_speed_limit_names_are_one_limit():
    from stewart_dnn.limits import (
        ActuatorRangeLimit,
        ActuatorSpeedLimit,
        LegSpeedLimit,
        StrokeLimit,
    )

    g = Geometry.paper()
    a = ActuatorSpeedLimit(0.25).affine(g)
    b = LegSpeedLimit(0.25).affine(g)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert np.all(ActuatorSpeedLimit(OMEGA_MAX).omega_max == OMEGA_MAX)
    with pytest.raises(ValueError, match="omega_max"):
        ActuatorSpeedLimit(-1.0)
    gs = Geometry(g.base_points, g.platform_points, stroke=(0.8, 1.3), home_height=1.0)
    for x, y in zip(StrokeLimit(1e-3).affine(gs), ActuatorRangeLimit(1e-3).affine(gs),
                    strict=True):
        np.testing.assert_array_equal(x, y)
    h = Geometry.hobby()
    _, b0, _ = ActuatorRangeLimit(1e-3).affine(h)
    assert b0[0] == pytest.approx(math.radians(60.0) / 1e-3)


# ---------------------------------------------------------------------- analysis, CLI
def test_servo_torques_by_virtual_work():
    from stewart_dnn.analysis import gravity_leg_forces, leg_forces

    g = Geometry.hobby()
    pose = random_pose(g, np.random.default_rng(7))
    w = np.array([0.3, -0.2, 4.9, 0.01, -0.02, 0.005])
    tau = leg_forces(g, pose, w)
    # power balance: τᵀθ̇ = wᵀπ̇ for any pose rate, θ̇ = J_a π̇
    J = jacobian(g, pose)
    for pr in np.random.default_rng(8).normal(size=(3, 6)):
        assert tau @ (J @ pr) == pytest.approx(w @ pr, rel=1e-10)
    # holding 0.5 kg at home: equal torques, positive (the cranks push up), ≈ m g h / 6
    t0 = gravity_leg_forces(g, g.home(), 0.5)
    assert np.ptp(t0) < 1e-12 and np.all(t0 > 0)
    assert t0[0] == pytest.approx(0.5 * 9.81 * 0.025 / 6, rel=0.1)


def test_workspace_reports_servo_range_and_crank_margin():
    from stewart_dnn.analysis import workspace

    g = Geometry.hobby()
    z = np.linspace(0.05, 0.16, 45)
    P = np.stack([np.zeros_like(z), np.zeros_like(z), z], 1)
    ws = workspace(g, P)
    assert "crank_margin" in ws
    reach = ws["reachable"]
    assert reach[np.argmin(abs(z - g.home_height))]
    assert not reach[0] and not reach[-1]  # too low / too high for ±60° servos
    theta = np.array([actuator_coordinates(g, Pose(p, np.eye(3)))[0] if r else np.nan
                      for p, r in zip(P, reach, strict=True)])
    lo, hi = g.actuator_range
    assert np.nanmin(theta) >= lo and np.nanmax(theta) <= hi
    # the range check is the servo range: without it, more heights count
    assert np.sum(workspace(g, P, stroke=False)["reachable"]) > np.sum(reach)


def test_cli_takes_rotary_geometries(tmp_path, capsys):
    import json

    from stewart_dnn import cli

    assert cli.main(["ik", "--geometry", "hobby", "--position", "0", "0", "0.12"]) == 0
    out = json.loads(capsys.readouterr().out)
    theta = out["servo_angles_deg"]
    assert len(theta) == 6 and out["within_range"] and min(out["crank_margins"]) > 0.9
    path = tmp_path / "hobby.toml"
    Geometry.hobby().save(path)
    assert cli.main(["fk", "--servo-deg", *map(str, theta), "--geometry", str(path)]) == 0
    back = json.loads(capsys.readouterr().out)
    assert back["position_m"] == pytest.approx([0.0, 0.0, 0.12], abs=1e-12)
    assert cli.main(["analyze", "--geometry", str(path), "--position", "0", "0", "0.12",
                     "--mass", "0.5", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["gravity_servo_torques_Nm"]) == 6
    assert cli.main(["fk", "1", "1", "1", "1", "1", "1", "--geometry", "hobby"]) == 2
    assert "--servo-deg" in capsys.readouterr().err
    assert cli.main(["fk", "1", "1", "1"]) == 2  # a prismatic geometry takes six lengths
    capsys.readouterr()
    bad = tmp_path / "bad.toml"
    bad.write_text(path.read_text().replace("home_height = ", "home_height = 1.0 #"))
    assert cli.main(["ik", "--geometry", str(bad)]) == 2
    assert "home pose unreachable" in capsys.readouterr().err


def test_each_tick_reports_the_crank_margin():
    from stewart_dnn import Controller, ControllerOptions
    from stewart_dnn.limits import ActuatorSpeedLimit
    from stewart_dnn.trajectories import Circle

    g = Geometry.hobby()
    traj = Circle(center=[0.0, 0.0, 0.115], radius=0.01, period=1.0)
    ctrl = Controller(g, traj, [ActuatorSpeedLimit(OMEGA_MAX)], gain=50.0,
                      options=ControllerOptions.of(length_scale=g.size))
    pose = random_pose(g, np.random.default_rng(9))
    ctrl.step(0.0, pose)
    np.testing.assert_allclose(ctrl.crank_margins, crank_margins(g, pose), rtol=1e-14)
    assert ctrl.last.crank_margin == pytest.approx(np.min(crank_margins(g, pose)), rel=1e-14)
    prism = Controller(Geometry.paper(), traj, [ActuatorSpeedLimit(0.25)])
    prism.step(0.0, Geometry.paper().home())
    assert prism.crank_margins is None and np.isnan(prism.last.crank_margin)


def test_bench_rotary_part_reports_its_ratios():
    from stewart_dnn.bench import format_rotary, rotary_ticks

    q = rotary_ticks(ticks=30, runs=1)
    for name in ("rotary", "rotary_like"):
        assert q[name]["median_us"] > 0 and q[name]["ratio_median"] > 0
    assert "(i) a rotary tick" in "\n".join(format_rotary(q))


# ---------------------------------------------------------------------- MuJoCo
def test_rotary_mjcf_has_a_hinge_crank_and_rod_per_servo():
    pytest.importorskip("mujoco")
    from stewart_dnn.plants.mujoco import MujocoPlant

    g = Geometry.hobby()
    pose = random_pose(g, np.random.default_rng(10))
    plant = MujocoPlant(g, pose)
    m = plant.model
    kinds = [int(m.jnt_type[j]) for j in range(m.njnt)]
    import mujoco

    jt = mujoco.mjtJoint
    assert kinds.count(int(jt.mjJNT_HINGE)) == 6 and kinds.count(int(jt.mjJNT_BALL)) == 6
    assert kinds.count(int(jt.mjJNT_FREE)) == 1 and kinds.count(int(jt.mjJNT_SLIDE)) == 0
    assert m.neq == 6 and all(int(m.eq_type[e]) == int(mujoco.mjtEq.mjEQ_CONNECT)
                              for e in range(m.neq))
    assert m.nu == 6 and m.nv == 6 * 4 + 6
    # built closed: the hinges read the IK's servo angles and every rod reaches its b_i
    np.testing.assert_allclose(plant.lengths, actuator_coordinates(g, pose), atol=1e-12)
    assert plant.constraint_error() < 1e-12
    np.testing.assert_allclose(plant.pose.position, pose.position, atol=1e-12)


def test_rotary_mujoco_holds_a_payload_with_the_statics_torques():
    pytest.importorskip("mujoco")
    from stewart_dnn.analysis import gravity_leg_forces
    from stewart_dnn.plants.mujoco import MujocoPlant

    g = Geometry.hobby()
    lm = 0.002  # kg per leg: light, so the payload's torque dominates
    plant = MujocoPlant(g, g.home(), payload_mass=0.5, leg_mass=lm)
    for _ in range(300):  # zero rates: the servos hold, sagging by torque / k_v
        plant.apply(np.zeros(6), 1e-3)
    torque = plant.actuator_forces()
    payload = gravity_leg_forces(g, plant.pose, 0.5)  # J_a^T τ = w of the payload alone
    # the payload's torques plus part of the cranks' and rods' own weight (6 × 2 g)
    assert np.all(torque >= payload) and np.all(torque <= payload * (1 + 6 * lm / 0.5))
    assert plant.constraint_error() < 1e-4


def test_rotary_scenario_on_mujoco():
    pytest.importorskip("mujoco")
    from stewart_dnn import simulate

    res = simulate("rotary", plant="mujoco", duration=0.6)
    m = res.metrics
    assert res.status == "ok"
    assert m["max_error_after_0.3s_m"] < 5e-4
    assert m["max_constraint_error_m"] < 1e-4
    assert m["max_abs_command"] <= OMEGA_MAX


def test_animation_draws_cranks_and_rods(tmp_path):
    from stewart_dnn import simulate
    from stewart_dnn.animate import _crank_tips, _from_result, _poses, animate

    res = simulate("rotary", duration=0.05)
    run = _from_result(res)
    tips = _crank_tips(run)
    b, _ = _poses(run)
    act = res.scenario.geometry.actuation
    # every drawn crank has the horn's length and every rod the rod's, at every sample
    np.testing.assert_allclose(np.linalg.norm(tips - act.shaft_points, axis=2), 0.025,
                               rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(b - tips, axis=2), 0.12, rtol=1e-6)
    assert animate(res, tmp_path / "rotary.gif", every=25) == 3
    assert (tmp_path / "rotary.gif").stat().st_size > 0
    assert _crank_tips(_from_result(simulate("circle", mode="sampled", duration=0.01))) is None


def test_batch_and_other_solvers_run_rotary_scenarios():
    from stewart_dnn import Scenario, simulate
    from stewart_dnn.run import simulate_batch

    sc = Scenario.load("rotary").with_overrides(duration=0.2)
    single = simulate(sc)
    batch = simulate_batch([sc, sc.with_overrides(eta=5.0)])
    np.testing.assert_array_equal(batch[0].series["p"], single.series["p"])
    assert np.max(np.abs(batch[1].series["tau"])) <= 5.0
    for solver in ("exact", "pinv"):
        res = simulate(sc, solver=solver)
        assert res.status == "ok" and res.metrics["max_error_after_transient_m"] < 1e-4, solver
