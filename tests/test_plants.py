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
