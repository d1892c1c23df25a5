import numpy as np
import pytest

from stewart_dnn import Geometry, KinematicsError, Pose, leg_lengths
from stewart_dnn.plants import KinematicPlant


def test_legs_integrate_the_command_exactly():
    g = Geometry.paper()
    plant = KinematicPlant(g, g.home())
    r0 = plant.lengths
    tau = np.array([0.1, -0.05, 0.02, 0.0, 0.03, -0.01])
    pose = plant.apply(tau, 0.01)
    np.testing.assert_allclose(plant.lengths, r0 + tau * 0.01, atol=1e-15)
    # The pose is the one those lengths give (forward kinematics), not a Jacobian step.
    np.testing.assert_allclose(leg_lengths(g, pose), plant.lengths, atol=1e-12)


def test_stroke_is_enforced():
    g = Geometry.symmetric(0.5, 0.3, 20, 30, stroke=(0.45, 0.75))
    plant = KinematicPlant(g, g.home())
    with pytest.raises(KinematicsError, match="outside the stroke"):
        plant.apply(np.full(6, 1.0), 0.5)
    far = Pose([0, 0, 2.0], np.eye(3))
    with pytest.raises(KinematicsError, match="pose0: leg"):
        KinematicPlant(g, far)


def test_invalid_commands():
    g = Geometry.paper()
    plant = KinematicPlant(g, g.home())
    with pytest.raises(ValueError, match="tau"):
        plant.apply(np.full(6, np.nan), 0.01)
    with pytest.raises(ValueError, match="tau"):
        plant.apply(np.zeros(5), 0.01)
    with pytest.raises(ValueError, match="dt"):
        plant.apply(np.zeros(6), 0.0)


def test_returned_poses_are_read_only_and_never_change():
    g = Geometry.paper()
    plant = KinematicPlant(g, g.home())
    tau = np.array([0.1, -0.05, 0.02, 0.0, 0.03, -0.01])
    kept = []
    for i in range(300):  # several of the plant's pose blocks
        pose = plant.apply(tau * np.cos(0.01 * i), 1e-3)
        kept.append((pose, pose.position.copy(), pose.rotation.copy(), plant.lengths))
    for pose, p, R, r in kept:
        np.testing.assert_array_equal(pose.position, p)
        np.testing.assert_array_equal(pose.rotation, R)
        np.testing.assert_allclose(leg_lengths(g, pose), r, atol=1e-12)
        with pytest.raises(ValueError):
            pose.position[0] = 0.0
        with pytest.raises(ValueError):
            pose.rotation[0, 0] = 0.0
    # a refused command changes neither the plant nor the poses already returned
    last = kept[-1][0]
    with pytest.raises(ValueError, match="tau"):
        plant.apply(np.full(6, np.nan), 1e-3)
    np.testing.assert_array_equal(plant.pose.position, last.position)


@pytest.mark.parametrize("rotary", [False, True])
def test_an_overshoot_of_the_range_by_round_off_is_put_on_it(rotary):
    """A command computed to end on the range (the QP's range rows, met to its solver's
    tolerance) may overshoot by round-off: up to 1e-9 of the range's width it ends on the
    range exactly; beyond, the command is refused (a servo at ±60° overshot by 1.2e-12 rad
    used to stop a hobby-rig run)."""
    from stewart_dnn.kinematics import actuator_coordinates

    if rotary:  # the hobby rig, its range's top just above the servos' home angle (0)
        hi = 1e-6
        g = Geometry.rotary_symmetric(0.075, 0.055, 30.0, 40.0, 0.025, 0.12,
                                      (-60.0, float(np.degrees(hi))))
    else:
        free = Geometry.symmetric(0.5, 0.3, 20, 30)
        r0 = actuator_coordinates(free, free.home())
        hi = float(r0.max()) + 1e-6
        g = Geometry.symmetric(0.5, 0.3, 20, 30, stroke=(float(r0.min()) - 0.3, hi))
    width = g.actuator_range[1] - g.actuator_range[0]
    for over, ok in ((0.5e-9 * width, True), (2e-9 * width, False)):
        plant = KinematicPlant(g, g.home())
        r = plant.lengths
        i = int(np.argmax(r))
        tau = np.zeros(6)
        tau[i] = (hi + over - r[i]) / 1e-3
        if ok:
            plant.apply(tau, 1e-3)
            assert plant.lengths[i] == hi
        else:
            with pytest.raises(KinematicsError, match="outside the"):
                plant.apply(tau, 1e-3)
            np.testing.assert_array_equal(plant.lengths, r)  # a refused command changes nothing
