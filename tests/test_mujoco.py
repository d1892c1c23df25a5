"""The MuJoCo plant: generated model, statics against the servo model, closed loop."""

from importlib import resources

import numpy as np
import pytest

from stewart_dnn import (
    Geometry,
    KinematicsError,
    Pose,
    Scenario,
    ScenarioError,
    forward_kinematics,
    jacobian,
    leg_lengths,
)
from stewart_dnn.controller import Controller
from stewart_dnn.limits import LegSpeedLimit
from stewart_dnn.plants import make_plant, plant_probes
from stewart_dnn.plants.mujoco import MUJOCO_DEFAULTS, MujocoPlant, import_mujoco
from stewart_dnn.run import simulate
from stewart_dnn.trajectories import FromFunction

mujoco = import_mujoco()


def _random_geometries(n: int, seed: int = 9) -> list[Geometry]:
    """6-6 hexapods of the paper's size class (as in conftest.symmetric_geometries)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        rb = rng.uniform(0.5, 1.0)
        try:
            out.append(Geometry.symmetric(rb, rng.uniform(0.4, 0.9) * rb, rng.uniform(5, 45),
                                          rng.uniform(5, 45),
                                          home_height=rng.uniform(0.8, 1.4) * rb,
                                          name=f"random{len(out)}"))
        except ValueError:
            continue
    return out


GEOMETRIES = [Geometry.paper(), *_random_geometries(3)]


@pytest.mark.parametrize("g", GEOMETRIES, ids=lambda g: g.name)
def test_generated_model_compiles_and_matches_the_geometry(g):
    pose0 = Pose(g.home().position + [0.02, -0.01, 0.03], Pose.from_euler([3, -2, 4],
                 degrees=True).rotation)
    plant = MujocoPlant(g, pose0)
    m = plant.model
    # The user-facing XML is the model (it compiles again, to the same sizes).
    again = mujoco.MjModel.from_xml_string(plant.model_xml())
    assert (again.nq, again.nv, again.neq, again.nu) == (m.nq, m.nv, m.neq, m.nu)
    assert (m.neq, m.nu, m.nv) == (6, 6, 6 + 6 * 3 + 6)  # 6 closures, 6 servos; 6 slides
    assert m.eq_type.tolist() == [mujoco.mjtEq.mjEQ_CONNECT] * 6
    # The platform body starts at pose0 and the slides at its leg lengths.
    assert plant.pose.distance(pose0)[0] < 1e-15 and plant.pose.distance(pose0)[1] < 1e-7
    np.testing.assert_allclose(plant.lengths, leg_lengths(g, pose0), atol=1e-12)
    assert plant.constraint_error() < 1e-12
    # The ball joints sit at a_i.
    np.testing.assert_allclose([plant.data.xpos[m.body(f"cylinder{i}").id] for i in range(6)],
                               g.base_points, atol=1e-12)
    # Moving: the slide lengths stay the leg lengths of the body's pose, to the loop error
    # (|r_i(pose) − q_i| ≤ |b_i − tip_i| by the triangle inequality).
    for _ in range(20):
        plant.apply(np.array([0.05, -0.05, 0.03, -0.02, 0.04, -0.01]), 1e-3)
    gap = np.max(np.abs(leg_lengths(g, plant.pose) - plant.lengths))
    assert 0 < gap <= plant.constraint_error() + 1e-12


@pytest.mark.parametrize("g", GEOMETRIES, ids=lambda g: g.name)
def test_at_rest_body_pose_and_fk_of_slides_agree(g):
    plant = MujocoPlant(g, g.home())
    for _ in range(50):  # released under gravity, the servos hold zero speed
        plant.apply(np.zeros(6), 1e-3)
    pose, err = plant.pose, plant.constraint_error()
    fk = forward_kinematics(g, plant.lengths, guess=pose)
    dp, dang = fk.distance(pose)
    # To first order the pose error is A1⁻¹ δr with |δr_i| ≤ the loop error.
    bound = np.linalg.norm(np.linalg.inv(jacobian(g, pose)), 2) * np.sqrt(6) * err
    assert 0 < err < 1e-5
    assert dp <= bound and dang <= bound


def _static_servo_forces(plant: MujocoPlant) -> np.ndarray:
    """Leg loads by statics (no MuJoCo dynamics): each leg is a cylinder on a ball joint at
    a_i and a piston, its weight hanging on the ball and the tip; the platform's weight and
    the tips' transverse forces are carried along the legs (A1ᵀ φ = wrench)."""
    m, d, g = plant.model, plant.data, plant.geometry
    grav = np.array([0.0, 0.0, -MUJOCO_DEFAULTS["gravity"]])
    pose = plant.pose
    a = g.base_points
    b = pose.transform(g.platform_points)
    u = (b - a) / np.linalg.norm(b - a, axis=1)[:, None]
    r = np.linalg.norm(b - a, axis=1)
    F_perp, m_piston = np.zeros((6, 3)), np.zeros(6)
    for i in range(6):
        s = 0.0  # first mass moment of the leg about a_i, along u_i
        for name in (f"cylinder{i}", f"piston{i}"):
            k = m.body(name).id
            s += m.body_mass[k] * (d.xipos[k] - a[i]) @ u[i]
        m_piston[i] = m.body_mass[m.body(f"piston{i}").id]
        g_perp = grav - (grav @ u[i]) * u[i]
        F_perp[i] = -(s / r[i]) * g_perp  # no moment through the ball joint
    m_plat = m.body_mass[m.body("platform").id]
    wrench = np.concatenate([m_plat * grav - F_perp.sum(axis=0),
                             -np.cross(b - pose.position, F_perp).sum(axis=0)])
    phi = np.linalg.solve(jacobian(g, pose).T, wrench)  # tip forces along the legs
    return -phi - m_piston * (grav @ u.T)


@pytest.mark.parametrize("servo_gain", [2500.0, 5000.0])
def test_zero_commands_sag_at_load_over_kv(servo_gain):
    g = Geometry.paper()
    plant = MujocoPlant(g, g.home(), servo_gain=servo_gain)
    for _ in range(50):
        plant.apply(np.zeros(6), 1e-3)
    r1 = plant.lengths
    for _ in range(100):
        plant.apply(np.zeros(6), 1e-3)
    rate = (plant.lengths - r1) / 0.1
    load = _static_servo_forces(plant)
    predicted = -load / (servo_gain + MUJOCO_DEFAULTS["joint_damping"])
    assert np.all(load > 0)
    np.testing.assert_allclose(rate, predicted, rtol=0.2)
    np.testing.assert_allclose(plant.leg_forces(), load, rtol=0.2)


def test_controller_holds_a_fixed_point_under_gravity():
    g = Geometry.paper()
    target = np.array([-0.04, 0.06, 1.05])
    hold = FromFunction(lambda t: (target, np.zeros(3)))
    ctrl = Controller(g, hold, [LegSpeedLimit(0.25)], solver="exact", gain=50.0)
    plant = MujocoPlant(g, Pose(target, np.eye(3)), payload_mass=5.0)
    errs = []
    for k in range(1000):
        pose = plant.pose
        errs.append(np.linalg.norm(target - pose.position))
        plant.apply(ctrl.step(k * 1e-3, pose), 1e-3)
    assert max(errs) < 1e-4
    # It is holding against a load: without the feedback the platform sinks.
    assert max(errs) > 0


def test_closed_loop_circle_meets_the_bound_and_fails_without_servos():
    sc = Scenario.load("circle").with_overrides(duration=0.4)
    res = simulate(sc, solver="dnn", plant="mujoco")
    m = res.metrics
    assert res.scenario.mode == "sampled" and res.scenario.plant == "mujoco"
    assert m["max_error_after_0.3s_m"] < 2e-4
    assert m["max_constraint_error_m"] < 1e-4
    assert m["max_abs_command"] <= 0.25 and m["max_bound_violation"] == 0.0
    assert m["physics_steps"] == 4000 and m["max_leg_force_n"] > 0
    assert res.series["constraint_error"].shape == (401,)
    assert res.series["leg_force"].shape == (401, 6)
    # The same run on a plant that ignores its commands misses the bound. (Exact QP: the
    # network would spend its whole budget every tick chasing a falling platform, ~20 s.)
    dead = simulate(sc.with_overrides(plant_options={"servo_gain": 0.0}), solver="exact",
                    plant="mujoco")
    assert dead.metrics["max_error_after_0.3s_m"] > 2e-4


def test_kinematic_runs_have_no_plant_metrics():
    res = simulate("circle", mode="sampled", solver="exact", duration=0.02)
    assert "max_constraint_error_m" not in res.metrics
    assert "constraint_error" not in res.series
    assert np.isnan(res.metrics["max_error_after_0.3s_m"])  # no sample after 0.3 s


def test_factory_and_probes():
    g = Geometry.paper()
    assert plant_probes(make_plant("kinematic", g, g.home())) == {}
    plant = make_plant("mujoco", g, g.home(), payload_mass=2.0)
    assert set(plant_probes(plant)) == {"constraint_error", "leg_force"}
    assert plant.model.body_mass[plant.model.body("platform").id] == pytest.approx(2.0)
    with pytest.raises(ValueError, match="plant: expected one of"):
        make_plant("rigid", g, g.home())
    with pytest.raises(ValueError, match="payload_mass: the kinematic plant"):
        make_plant("kinematic", g, g.home(), payload_mass=1.0)


@pytest.mark.parametrize("options, match", [
    ({"payload_mass": -1.0}, "payload_mass: expected a positive"),
    ({"servo_gain": float("nan")}, "servo_gain"),
    ({"timestep": 0}, "timestep"),
    ({"integrator": "leapfrog"}, "integrator"),
    ({"constraint_timeconst": 1e-4}, "below two timesteps"),
    ({"stiffness": 1.0}, "stiffness: not a MuJoCo plant option"),
])
def test_options_are_checked(options, match):
    with pytest.raises(ValueError, match=match):
        MujocoPlant(Geometry.paper(), **options)


def test_commands_are_checked_and_divergence_is_reported():
    g = Geometry.paper()
    plant = MujocoPlant(g)
    with pytest.raises(ValueError, match="whole number of physics timesteps"):
        plant.apply(np.zeros(6), 1.5e-4)
    with pytest.raises(ValueError, match="tau"):
        plant.apply(np.full(6, np.inf), 1e-3)
    stiff = MujocoPlant(g, servo_gain=1e6)  # far beyond what the timestep resolves
    with pytest.raises(KinematicsError, match="diverged"):
        for _ in range(100):
            stiff.apply(np.full(6, 0.2), 1e-3)


def test_solref_is_two_timesteps_by_default():
    plant = MujocoPlant(Geometry.paper(), timestep=2e-4)
    np.testing.assert_allclose(plant.model.eq_solref[:, 0], 4e-4)
    assert 'solref="0.0004 1.0"' in plant.model_xml()


def test_plant_table_in_scenario_files():
    text = resources.files("stewart_dnn.scenarios").joinpath("circle.toml").read_text()
    text = text.replace('mode = "continuous"', 'mode = "sampled"')
    sc = Scenario.from_toml(text + '\n[plant]\nkind = "mujoco"\npayload_mass = 3.0\n'
                            'servo_gain = 4000\n')
    assert sc.plant == "mujoco" and sc.plant_options == {"payload_mass": 3.0,
                                                         "servo_gain": 4000}
    for extra, match in [
        ('kind = "rigid"', "plant.kind: expected one of"),
        ('kind = "mujoco"\nservo_gain = -1', "plant.servo_gain: expected a non-negative"),
        ('kind = "mujoco"\nspring = 1', "plant.spring: unknown key"),
        ('kind = "mujoco"\ntimestep = 1e-4\nconstraint_timeconst = 1e-4',
         "plant.constraint_timeconst"),
    ]:
        with pytest.raises(ScenarioError, match=match):
            Scenario.from_toml(text + f"\n[plant]\n{extra}\n")
    with pytest.raises(ScenarioError, match="only in sampled mode"):
        Scenario.from_toml(text.replace('mode = "sampled"', 'mode = "continuous"')
                           + '\n[plant]\nkind = "mujoco"\n')
    with pytest.raises(ScenarioError, match="only in sampled mode"):
        simulate("circle", mode="continuous", plant="mujoco")
    with pytest.raises(ScenarioError, match="plant: expected one of"):
        simulate("circle", plant="rigid")


def test_a_diverged_run_says_when_once():
    # "stopped at t = 0.0000 s: t = 0.0010 s: ..." said the time twice, in two senses
    sc = Scenario.load("circle").with_overrides(duration=0.05, plant="mujoco", mode="sampled",
                                                plant_options={"servo_gain": 1e6})
    res = simulate(sc, "sampled")
    assert res.status == "failed" and "diverged while this command was held" in res.message
    assert res.message.count("t = ") == 1, res.message
