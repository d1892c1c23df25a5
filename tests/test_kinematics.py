import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stewart_dnn import (
    Geometry,
    KinematicsError,
    Pose,
    forward_kinematics,
    jacobian,
    leg_lengths,
    leg_vectors,
)
from stewart_dnn.pose import paper_euler_angles, paper_euler_matrix, so3_exp

from .conftest import random_pose_near, symmetric_geometries


def pose_error(a: Pose, b: Pose) -> float:
    dp, ang = a.distance(b)
    return max(dp, ang)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_ik_fk_round_trip_paper(seed):
    g = Geometry.paper()
    pose = random_pose_near(g, np.random.default_rng(seed))
    est = forward_kinematics(g, leg_lengths(g, pose))
    assert pose_error(est, pose) < 1e-10


@settings(max_examples=60, deadline=None)
@given(g=symmetric_geometries(), seed=st.integers(0, 2**32 - 1))
def test_ik_fk_round_trip_symmetric(g, seed):
    pose = random_pose_near(g, np.random.default_rng(seed))
    est = forward_kinematics(g, leg_lengths(g, pose))
    assert pose_error(est, pose) < 1e-10


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_fk_from_any_nearby_guess(seed):
    rng = np.random.default_rng(seed)
    g = Geometry.paper()
    pose = random_pose_near(g, rng, dp=0.2, dang_deg=25)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    off = rng.normal(size=3)
    guess = Pose(pose.position + 0.05 * off / np.linalg.norm(off) * rng.uniform(0, 1),
                 so3_exp(np.deg2rad(5) * rng.uniform(0, 1) * axis) @ pose.rotation)
    est = forward_kinematics(g, leg_lengths(g, pose), guess=guess)
    assert pose_error(est, pose) < 1e-10


def test_leg_vectors_eq10():
    g = Geometry.paper()
    pose = Pose.from_euler([0.1, 0.2, 0.3], position=[0.01, 0.02, 1.0])
    d = leg_vectors(g, pose)
    for i in range(6):
        expected = pose.position + pose.rotation @ g.platform_points[i] - g.base_points[i]
        np.testing.assert_allclose(d[i], expected, atol=1e-15)
    np.testing.assert_allclose(leg_lengths(g, pose), np.linalg.norm(d, axis=1))


def fd_rates(g, pose, twist, h=1e-6):
    """Central differences of leg lengths along p + h v, exp([h ω]×) R."""
    plus = pose.moved(twist, h)
    minus = pose.moved(twist, -h)
    return (leg_lengths(g, plus) - leg_lengths(g, minus)) / (2 * h)



def _geometries():
    rng = np.random.default_rng(5)
    gs = [Geometry.paper()]
    for _ in range(5):
        rb = rng.uniform(0.3, 1.0)
        gs.append(Geometry.symmetric(rb, rng.uniform(0.2, 0.9) * rb, rng.uniform(5, 60),
                                     rng.uniform(5, 60), home_height=rng.uniform(0.6, 1.4) * rb))
    return gs


@pytest.mark.parametrize("g", _geometries())
def test_jacobian_matches_finite_differences(g):
    rng = np.random.default_rng(2)
    for _ in range(30):
        pose = random_pose_near(g, rng)
        twist = rng.normal(size=6)
        exact = jacobian(g, pose) @ twist
        fd = fd_rates(g, pose, twist)
        assert np.linalg.norm(exact - fd) <= 1e-6 * np.linalg.norm(fd)


def test_errata2_euler_rate_reading_fails():
    # Move the paper Euler angles at rate θ̇ and differentiate the leg lengths. If eq (14)
    # held (Q̇Qᵀ = [θ̇]×), A1 @ [v, θ̇] would match; it does not, while A1 @ [v, ω] with the
    # true angular velocity ω (from Q̇Qᵀ) does.
    g = Geometry.paper()
    rng = np.random.default_rng(3)
    worst_euler, worst_omega = 0.0, 0.0
    h = 1e-6
    for _ in range(30):
        pose = random_pose_near(g, rng, dang_deg=25)
        th = paper_euler_angles(pose.rotation)
        v, thdot = rng.normal(size=3), rng.normal(size=3)
        plus = Pose(pose.position + h * v, paper_euler_matrix(th + h * thdot))
        minus = Pose(pose.position - h * v, paper_euler_matrix(th - h * thdot))
        fd = (leg_lengths(g, plus) - leg_lengths(g, minus)) / (2 * h)
        Qdot = (plus.rotation - minus.rotation) / (2 * h)
        W = Qdot @ pose.rotation.T
        omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
        J = jacobian(g, pose)
        nfd = np.linalg.norm(fd)
        worst_euler = max(worst_euler, np.linalg.norm(J @ np.r_[v, thdot] - fd) / nfd)
        worst_omega = max(worst_omega, np.linalg.norm(J @ np.r_[v, omega] - fd) / nfd)
    assert worst_omega < 1e-6
    assert worst_euler > 1e-2


def test_jacobian_zero_leg_raises():
    g = Geometry.paper()
    # Put platform point 0 exactly on base point 0.
    p = g.base_points[0] - g.platform_points[0]
    with pytest.raises(KinematicsError, match="leg 0 has zero length"):
        jacobian(g, Pose(p, np.eye(3)))


def test_fk_unreachable_raises_with_residual():
    g = Geometry.paper()
    lengths = np.array([0.5, 3.0, 0.5, 3.0, 0.5, 3.0])
    with pytest.raises(KinematicsError, match="residual"):
        forward_kinematics(g, lengths)


@pytest.mark.parametrize(
    "lengths, match",
    [(np.ones(5), "lengths: expected shape"), (np.r_[np.ones(5), np.nan], "NaN"),
     (np.r_[np.ones(5), -1.0], "positive")],
)
def test_fk_invalid_input(lengths, match):
    with pytest.raises(ValueError, match=match):
        forward_kinematics(Geometry.paper(), lengths)


def test_fk_full_output_and_bad_guess():
    g = Geometry.paper()
    res = forward_kinematics(g, leg_lengths(g, g.home()), full_output=True)
    assert res.residual <= 1e-12 and res.iterations == 0
    with pytest.raises(ValueError, match="guess"):
        forward_kinematics(g, leg_lengths(g, g.home()), guess=np.zeros(3))


def test_public_functions_reject_wrong_types():
    with pytest.raises(ValueError, match="pose"):
        leg_lengths(Geometry.paper(), np.zeros(3))
    with pytest.raises(ValueError, match="geometry"):
        jacobian("paper", Pose.identity())
