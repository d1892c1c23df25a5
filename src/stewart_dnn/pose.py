"""Platform pose ``(p, R)`` and the paper's Euler-angle convention (eq 7-8).

A pose maps a point ``x'`` of the platform frame to the base frame as ``x = p + R x'``
(eq 7). Rotation matrices are the internal state; the paper's Euler angles exist only at
the edges (input and plots).

The paper's eq (8) writes ``Q = Qz Qy Qx`` with matrices that rotate by ``-θ`` (the
passive form), and ``Qz``'s second row has a typo (``θy`` for ``θz``, errata 1 in
``docs/paper-notes.md``). :func:`paper_euler_matrix` is eq (8) with that row corrected.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeGuard

import numpy as np
from numpy.typing import ArrayLike

from ._validate import as_matrix, as_vector

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

__all__ = [
    "Pose",
    "skew",
    "so3_exp",
    "paper_euler_matrix",
    "paper_euler_angles",
    "is_scipy_rotation",
]

# Orthonormality tolerance for user-supplied rotation matrices: loose enough for
# matrices read from files with ~1e-9 precision, tight enough to reject real errors.
ORTHO_TOL = 1e-6
_ORTHO_TOL = ORTHO_TOL  # the former name, for the modules not yet moved to the public one


def skew(w: np.ndarray) -> np.ndarray:
    """The matrix ``[w]×`` with ``[w]× u = w × u`` (eq 5-6)."""
    return np.array(
        [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]], dtype=np.float64
    )


def so3_exp(w: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: ``exp([w]×)``, the rotation by ``|w|`` about ``w``.

    A plain array kernel (no scipy objects) because forward kinematics calls it per tick.
    """
    theta = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    K = skew(w)
    if theta < 1e-8:
        # Taylor terms to second order; the next terms are O(theta^3) ~ 1e-24.
        return np.eye(3) + K + 0.5 * (K @ K)
    return (
        np.eye(3)
        + (np.sin(theta) / theta) * K
        + ((1.0 - np.cos(theta)) / (theta * theta)) * (K @ K)
    )


def _qx(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


def _qy(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def _qz(t: float) -> np.ndarray:
    # Eq (8) prints the second row as [-sin θy, cos θy, 0]; θz is meant (errata 1).
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def paper_euler_matrix(theta: np.ndarray) -> np.ndarray:
    """``Q = Qz Qy Qx`` of eq (8) (``Qz`` corrected), for angles ``θ = (θx, θy, θz)`` in rad."""
    theta = np.asarray(theta, dtype=np.float64)
    return _qz(theta[2]) @ _qy(theta[1]) @ _qx(theta[0])


def is_scipy_rotation(value: object) -> TypeGuard[Rotation]:
    """Whether ``value`` is a ``scipy.spatial.transform.Rotation`` (single or a stack),
    without importing scipy: a Rotation exists only once its module is imported."""
    module = sys.modules.get("scipy.spatial.transform")
    return module is not None and isinstance(value, module.Rotation)


def _rotation_type() -> type[Rotation]:
    """scipy's ``Rotation``, imported when first used: importing it costs a command that
    never converts Euler sequences (``ik``, ``fk``, ``--help``) a large part of its start-up."""
    from scipy.spatial.transform import Rotation

    return Rotation


def paper_euler_angles(R: np.ndarray) -> np.ndarray:
    """Inverse of :func:`paper_euler_matrix`: ``θ = (θx, θy, θz)`` with ``|θy| ≤ π/2``.

    Each factor of eq (8) is an active rotation by ``-θ``, so ``Q = Rz(-θz) Ry(-θy)
    Rx(-θx)``, which is scipy's intrinsic ``"ZYX"`` sequence of ``(-θz, -θy, -θx)``.
    A stack ``(N, 3, 3)`` gives ``(N, 3)``.
    """
    zyx = _rotation_type().from_matrix(R).as_euler("ZYX")
    return -zyx[..., ::-1].copy()


def as_rotation_matrix(rotation: object) -> np.ndarray:
    """``rotation`` (a 3×3 matrix or a single scipy ``Rotation``) as a checked rotation
    matrix: orthonormal to :data:`_ORTHO_TOL`, determinant +1 (a ``ValueError`` otherwise)."""
    if is_scipy_rotation(rotation):
        if not rotation.single:
            raise ValueError("rotation: expected a single Rotation, got a stack")
        return rotation.as_matrix()
    R = as_matrix(rotation, 3, "rotation", rows=3)
    err = np.max(np.abs(R.T @ R - np.eye(3)))
    if err > _ORTHO_TOL:
        raise ValueError(f"rotation: not orthonormal (max |RᵀR - I| = {err:.3g})")
    det = np.linalg.det(R)
    if det < 0:
        raise ValueError(f"rotation: determinant is {det:.3g}, a reflection, not a rotation")
    return R


@dataclass(frozen=True, eq=False, init=False)
class Pose:
    """Platform pose: position ``p`` (m, base frame) and rotation ``R`` with ``x = p + R x'``.

    ``rotation`` may be a 3×3 rotation matrix or a ``scipy.spatial.transform.Rotation``.
    Arrays are copied and made read-only.
    """

    position: np.ndarray
    rotation: np.ndarray

    # written out (not the dataclass's): it takes any array-like and keeps read-only arrays
    def __init__(self, position: ArrayLike, rotation: ArrayLike | Rotation) -> None:
        p = as_vector(position, 3, "position")
        R = np.array(as_rotation_matrix(rotation), dtype=np.float64)
        R.setflags(write=False)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "rotation", R)

    @classmethod
    def _trusted(cls, position: np.ndarray, rotation: np.ndarray) -> Pose:
        """A pose from arrays the package made itself (a rotation from FK or an exp map),
        copied read-only without the orthonormality check: the per-tick path."""
        pose = object.__new__(cls)
        p = np.array(position, dtype=np.float64)
        R = np.array(rotation, dtype=np.float64)
        p.setflags(write=False)
        R.setflags(write=False)
        object.__setattr__(pose, "position", p)
        object.__setattr__(pose, "rotation", R)
        return pose

    @classmethod
    def _trusted_packed(cls, packed: np.ndarray) -> Pose:
        """:meth:`_trusted` from one float64 array of 12: the position, then the rotation
        row by row (one copy, two read-only views of it)."""
        buf = packed.copy()
        buf.flags.writeable = False
        pose = object.__new__(cls)
        object.__setattr__(pose, "position", buf[:3])
        object.__setattr__(pose, "rotation", buf[3:].reshape(3, 3))
        return pose

    @classmethod
    def identity(cls, position: ArrayLike | None = None) -> Pose:
        """``R = I`` at ``position`` (default the origin)."""
        return cls(np.zeros(3) if position is None else position, np.eye(3))

    @classmethod
    def from_euler(
        cls, angles: ArrayLike, convention: str = "paper", position: ArrayLike | None = None,
        degrees: bool = False,
    ) -> Pose:
        """Pose from Euler angles, at ``position`` (default the origin).

        ``convention="paper"``: ``θ = (θx, θy, θz)`` with eq (8) (``Qz`` corrected). Any other
        value is passed to ``scipy.spatial.transform.Rotation.from_euler`` as its sequence.
        """
        if position is None:
            position = np.zeros(3)
        theta = as_vector(angles, 3, "angles")
        if degrees:
            theta = np.deg2rad(theta)
        if convention == "paper":
            return cls(position, paper_euler_matrix(theta))
        return cls(position, _rotation_type().from_euler(convention, theta).as_matrix())

    def euler(self, convention: str = "paper", degrees: bool = False) -> np.ndarray:
        """Euler angles of ``R``; ``"paper"`` is eq (8), anything else a scipy sequence."""
        if convention == "paper":
            out = paper_euler_angles(self.rotation)
        else:
            out = _rotation_type().from_matrix(self.rotation).as_euler(convention)
        return np.rad2deg(out) if degrees else out

    def as_rotation(self) -> Rotation:
        """The rotation as a ``scipy.spatial.transform.Rotation``."""
        return _rotation_type().from_matrix(self.rotation)

    def transform(self, points: np.ndarray) -> np.ndarray:
        """Map platform-frame points ``(…, 3)`` to the base frame (eq 7)."""
        return self.position + np.asarray(points) @ self.rotation.T

    def moved(self, twist: np.ndarray, dt: float = 1.0) -> Pose:
        """The pose after moving with twist ``(v, ω)`` (base frame) for ``dt``.

        ``p ← p + v dt`` and ``R ← exp([ω dt]×) R``: the update that ``Ṙ = [ω]× R`` integrates
        exactly for a constant ``ω``.
        """
        twist = np.asarray(twist, dtype=np.float64)
        return Pose(self.position + dt * twist[:3], so3_exp(dt * twist[3:]) @ self.rotation)

    def distance(self, other: Pose) -> tuple[float, float]:
        """``(|Δp|, angle of R_otherᵀ R)`` in metres and radians."""
        dp = float(np.linalg.norm(self.position - other.position))
        dR = other.rotation.T @ self.rotation
        ang = float(np.linalg.norm(_rotation_type().from_matrix(dR).as_rotvec()))
        return dp, ang

    def __repr__(self) -> str:
        th = np.rad2deg(self.euler())
        return (
            f"Pose(p={np.array2string(self.position, precision=4)}, "
            f"θ_paper_deg={np.array2string(th, precision=3)})"
        )
