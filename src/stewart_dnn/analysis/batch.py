"""Batches of poses for the analyses: the arguments checked and shaped, and the Jacobians
of every pose (``A1`` of eq 19 read with ``ω``, errata 2; ``J_a`` on a rotary geometry) from
the compiled kernels."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._kernels import MIN_LEG_LENGTH, actuator_jacobian_batch, jacobian_batch
from .._validate import TOMLDecodeError, as_array, as_vector, read_text_file, toml_loads
from ..errors import KinematicsError
from ..geometry import SINGULAR_COND, Geometry
from ..pose import ORTHO_TOL, Pose

# A Jacobian whose condition number exceeds this counts as singular for statics and speed
# capability: solving with it loses log10(cond) of the 16 digits, so beyond 1e8 fewer than
# 8 remain, and the leg forces (∝ 1/σ_min) are 1e8 times the wrench scale — no design point.
# The same bound as Geometry's home-pose check (1e8), defined there.
MAX_CONDITION = SINGULAR_COND
# Imported, each defined once: the orthonormality tolerance for rotations passed in
# (``pose.ORTHO_TOL``), and the length below which a leg has no direction
# (``_kernels.MIN_LEG_LENGTH``, in the geometry's ``length_unit``).
# Poses per call of the compiled kernels inside workspace(): 65536 poses hold 19 MB of
# Jacobians, so a 10⁶-point map never holds more than a few tens of MB at once.
CHUNK = 1 << 16


def load_geometry(path: str | Path) -> Geometry:
    """A geometry file (``.toml``/``.json``, :meth:`Geometry.load`), or the ``[geometry]``
    table of a scenario file (``.toml`` with one), so a designer can analyse the platform a
    scenario runs on."""
    path = Path(path)
    if path.suffix == ".toml":
        try:
            data = toml_loads(read_text_file(path, "geometry file"))
        except TOMLDecodeError as exc:
            raise ValueError(f"{path}: not valid TOML ({exc})") from None
        if isinstance(data.get("geometry"), dict):
            from ..scenario import Scenario

            return Scenario.load(path).geometry
    return Geometry.load(path)


def check_geometry(geometry: object) -> Geometry:
    if not isinstance(geometry, Geometry):
        raise ValueError(f"geometry: expected a Geometry, got {type(geometry).__name__}")
    return geometry


def as_positions(positions: object, key: str = "positions") -> np.ndarray:
    P = as_array(positions, key)
    given = P.shape
    if P.ndim == 1:
        P = P[None, :]
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"{key}: expected shape (N, 3), got {given}")
    if P.shape[0] == 0:
        raise ValueError(f"{key}: no poses (an empty array)")
    if not np.all(np.isfinite(P)):
        i = int(np.flatnonzero(~np.all(np.isfinite(P), axis=1))[0])
        raise ValueError(f"{key}: row {i} contains NaN or infinite entries")
    return np.ascontiguousarray(P)


def as_rotations(rotations: object, n: int, key: str = "rotations") -> np.ndarray:
    """(n, 3, 3) rotations (a read-only broadcast view when one rotation is given)."""
    if rotations is None:
        return np.broadcast_to(np.eye(3), (n, 3, 3))
    R = as_array(rotations, key)
    if R.shape == (3, 3):
        R = R[None]
    if R.ndim != 3 or R.shape[1:] != (3, 3) or R.shape[0] not in (1, n):
        raise ValueError(f"{key}: expected shape (3, 3) or ({n}, 3, 3), got {R.shape}")
    if not np.all(np.isfinite(R)):
        raise ValueError(f"{key}: contains NaN or infinite entries")
    err = np.max(np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)), axis=(1, 2))
    if np.any(err > ORTHO_TOL):
        i = int(np.argmax(err))
        raise ValueError(f"{key}: rotation {i} is not orthonormal (max |RᵀR − I| = "
                         f"{err[i]:.3g})")
    det = np.linalg.det(R)
    if np.any(det < 0):
        i = int(np.argmin(det))
        raise ValueError(f"{key}: rotation {i} has determinant {det[i]:.3g}, a reflection")
    return np.broadcast_to(R, (n, 3, 3)) if R.shape[0] == 1 else R


def read_only(a: np.ndarray) -> np.ndarray:
    """``a`` as a C-contiguous read-only float64 array (a view when it is one already):
    numba compiles a kernel once per argument type, writable and read-only arrays being
    two, so the rotations reach the batched kernels read-only whatever the caller's flags,
    the signature ``stewart-dnn compile`` builds."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.flags.writeable:
        a = a.view()
        a.flags.writeable = False
    return a


def as_offset(offset: object) -> np.ndarray:
    return np.zeros(3) if offset is None else np.array(as_vector(offset, 3, "offset"))


def pose_batch(pose: object, key: str = "pose") -> tuple[np.ndarray, np.ndarray, bool]:
    """``(positions, rotations, single)`` from a Pose, a sequence of Poses, or a pair
    ``(positions, rotations)``."""
    if isinstance(pose, Pose):
        return pose.position[None].copy(), pose.rotation[None].copy(), True
    if isinstance(pose, Sequence) and len(pose) > 0 and all(isinstance(q, Pose) for q in pose):
        return (np.array([q.position for q in pose]), np.array([q.rotation for q in pose]),
                False)
    if isinstance(pose, tuple) and len(pose) == 2:
        P = as_positions(pose[0], f"{key} positions")
        return P, as_rotations(pose[1], P.shape[0], f"{key} rotations"), False
    raise ValueError(f"{key}: expected a Pose, a sequence of Poses or a pair (positions "
                     f"(N, 3), rotations (N, 3, 3)), got {type(pose).__name__}")


def jacobians(geometry: Geometry, P: np.ndarray, Rs: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """``A1`` (eq 19) and leg lengths for every pose; zero-length legs give NaN rows. For a
    rotary geometry ``J_a`` and the servo angles (NaN where a rod cannot reach)."""
    if geometry.is_rotary:
        J, q, _ = rotary_jacobians(geometry, P, Rs)
        return J, q
    with np.errstate(divide="ignore", invalid="ignore"):
        return jacobian_batch(geometry.base_points, geometry.platform_points,
                                np.ascontiguousarray(P), read_only(Rs))


def rotary_jacobians(geometry: Geometry, P: np.ndarray, Rs: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``J_a``, servo angles and crank margins (``docs/rotary.md``) for every pose."""
    Rs = read_only(np.broadcast_to(Rs, (P.shape[0], 3, 3)))
    with np.errstate(divide="ignore", invalid="ignore"):
        return actuator_jacobian_batch(np.array(geometry.packed_actuation),
                                         np.array(geometry.base_points),
                                         np.array(geometry.platform_points),
                                         np.ascontiguousarray(P), Rs)


def defined_jacobians(geometry: Geometry, P: np.ndarray, Rs: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
    J, r = jacobians(geometry, P, Rs)
    if geometry.is_rotary:
        bad = ~np.all(np.isfinite(J), axis=(1, 2))
        if np.any(bad):
            i = int(np.argmax(bad))
            leg = int(np.argmax(~np.all(np.isfinite(J[i]), axis=1)))
            raise KinematicsError(f"pose {i}: leg {leg}'s rod cannot reach its platform point "
                                  "(or its crank is singular); the Jacobian is undefined there")
        return J, r
    rmin = np.min(r, axis=1)
    if np.any(~(rmin >= MIN_LEG_LENGTH * geometry.length_unit)):
        i = int(np.argmin(np.where(np.isfinite(rmin), rmin, -1.0)))
        leg = int(np.argmin(r[i]))
        raise KinematicsError(f"pose {i}: leg {leg} has zero length ({r[i, leg]:.3g} m); the "
                              "Jacobian is undefined there")
    return J, r


def scaled(J: np.ndarray, length: float) -> np.ndarray:
    if length == 1.0:
        return J
    Js = J.copy()
    Js[:, :, 3:] /= length
    return Js


def condition_numbers(sv: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return sv[:, 0] / sv[:, -1]


def raise_if_singular(sv: np.ndarray, max_condition: float, what: str) -> None:
    cond = condition_numbers(sv)
    bad = ~(cond <= max_condition)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[np.argmax(np.nan_to_num(cond[bad], nan=np.inf))])
        raise KinematicsError(
            f"{what}: pose {i} is at or near a singularity (Jacobian condition number "
            f"{cond[i]:.3g} > {max_condition:.3g}, σ_min = {sv[i, -1]:.3g}); "
            f"{int(bad.sum())} of {len(cond)} poses are")


def unit_directions(direction: object, n: int) -> np.ndarray:
    D = as_array(direction, "direction")
    if D.ndim == 1:
        D = D[None, :]
    if D.ndim != 2 or D.shape[1] != 3 or D.shape[0] not in (1, n):
        raise ValueError(f"direction: expected shape (3,) or ({n}, 3), got {D.shape}")
    if not np.all(np.isfinite(D)):
        raise ValueError("direction: contains NaN or infinite entries")
    norm = np.linalg.norm(D, axis=1)
    if np.any(norm == 0.0):
        raise ValueError("direction: a zero vector has no direction")
    return np.array(np.broadcast_to(D / norm[:, None], (n, 3)))  # writable, as compiled


def euler_matrices(angles: object) -> np.ndarray:
    """:func:`~stewart_dnn.pose.paper_euler_matrix` (eq 8, ``Qz`` corrected) for angles
    ``(N, 3)`` (rad) at once: ``(N, 3, 3)``.

    Each factor of eq (8) is an active rotation by ``−θ``, so ``Q = Rz(−θz) Ry(−θy)
    Rx(−θx)``: scipy's intrinsic ``"ZYX"`` sequence of ``(−θz, −θy, −θx)``.
    """
    A = as_array(angles, "angles")
    given = A.shape
    if A.ndim == 1:
        A = A[None, :]
    if A.ndim != 2 or A.shape[1] != 3:
        raise ValueError(f"angles: expected shape (N, 3), got {given}")
    if not np.all(np.isfinite(A)):
        raise ValueError("angles: contains NaN or infinite entries")
    # imported here: `load_geometry` (every command's --geometry) must not pay for scipy
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("ZYX", -A[:, ::-1]).as_matrix()
