import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stewart_dnn import Pose
from stewart_dnn.pose import paper_euler_angles, paper_euler_matrix, skew, so3_exp


def paper_matrices(tx, ty, tz):
    """Eq (8) typed from the paper, with Qz's second row corrected to θz (errata 1)."""
    Qx = np.array([[1, 0, 0], [0, np.cos(tx), np.sin(tx)], [0, -np.sin(tx), np.cos(tx)]])
    Qy = np.array([[np.cos(ty), 0, -np.sin(ty)], [0, 1, 0], [np.sin(ty), 0, np.cos(ty)]])
    Qz = np.array([[np.cos(tz), np.sin(tz), 0], [-np.sin(tz), np.cos(tz), 0], [0, 0, 1]])
    return Qz @ Qy @ Qx


def test_eq8_matches_paper_matrices_and_round_trips():
    rng = np.random.default_rng(0)
    for _ in range(200):
        th = rng.uniform(-1.4, 1.4, 3)
        Q = paper_euler_matrix(th)
        np.testing.assert_allclose(Q, paper_matrices(*th), atol=1e-14)
        np.testing.assert_allclose(paper_euler_angles(Q), th, atol=1e-12)
        pose = Pose.from_euler(th)
        np.testing.assert_allclose(pose.euler(), th, atol=1e-12)


def test_eq8_uncorrected_qz_is_not_a_rotation():
    # Errata 1: with the printed row [-sin θy, cos θy, 0], Qz is not orthogonal.
    ty, tz = 0.4, 0.9
    Qz_printed = np.array([[np.cos(tz), np.sin(tz), 0], [-np.sin(ty), np.cos(ty), 0], [0, 0, 1]])
    assert np.max(np.abs(Qz_printed.T @ Qz_printed - np.eye(3))) > 1e-2
    with pytest.raises(ValueError, match="orthonormal"):
        Pose(np.zeros(3), Qz_printed)


def test_eq8_is_passive_rotation_by_minus_theta():
    th = 0.3
    Q = paper_euler_matrix(np.array([th, 0.0, 0.0]))
    np.testing.assert_allclose(Q, Rotation.from_rotvec([-th, 0, 0]).as_matrix(), atol=1e-15)


def test_scipy_rotation_accepted_and_returned():
    r = Rotation.from_rotvec([0.1, -0.2, 0.3])
    pose = Pose([0, 0, 1], r)
    np.testing.assert_allclose(pose.rotation, r.as_matrix())
    assert np.allclose(pose.as_rotation().as_rotvec(), [0.1, -0.2, 0.3])
    p2 = Pose.from_euler([10, 20, 30], "xyz", position=[0, 0, 1], degrees=True)
    np.testing.assert_allclose(p2.euler("xyz", degrees=True), [10, 20, 30], atol=1e-10)


def test_so3_exp_matches_scipy():
    rng = np.random.default_rng(1)
    for w in list(rng.normal(size=(20, 3))) + [np.array([1e-10, 0, 0]), np.zeros(3)]:
        np.testing.assert_allclose(so3_exp(w), Rotation.from_rotvec(w).as_matrix(), atol=1e-14)
    u, v = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(skew(u) @ v, np.cross(u, v), atol=1e-15)


@pytest.mark.parametrize(
    "position, rotation, match",
    [
        ([0, 0], np.eye(3), "position: expected 3 values"),
        ([0, np.nan, 0], np.eye(3), "position: contains NaN"),
        ([0, 0, 0], np.eye(2), "rotation: expected shape"),
        ([0, 0, 0], 2 * np.eye(3), "rotation: not orthonormal"),
        ([0, 0, 0], np.diag([1.0, 1.0, -1.0]), "rotation: determinant"),
        ([0, 0, 0], np.full((3, 3), np.nan), "rotation: contains NaN"),
    ],
)
def test_invalid_pose(position, rotation, match):
    with pytest.raises(ValueError, match=match):
        Pose(position, rotation)


def test_invalid_euler():
    with pytest.raises(ValueError, match="angles"):
        Pose.from_euler([0, 0])
    with pytest.raises(ValueError, match="angles: contains NaN"):
        Pose.from_euler([0, np.inf, 0])
