"""Kinematic indices of the Jacobian at a batch of poses: singular values, condition
number, local condition index, manipulability."""

from __future__ import annotations

import numpy as np

from .._kernels import singular_values_batch
from .._validate import as_positive
from ..geometry import Geometry
from .batch import as_positions, as_rotations, check_geometry, defined_jacobians, scaled


def indices_from_sv(sv: np.ndarray) -> dict[str, np.ndarray]:
    with np.errstate(divide="ignore", invalid="ignore"):
        return {
            "sigma_min": sv[:, -1].copy(),
            "sigma_max": sv[:, 0].copy(),
            "condition": sv[:, 0] / sv[:, -1],
            "lci": sv[:, -1] / sv[:, 0],
            "manipulability": np.prod(sv, axis=1),
        }


def indices(geometry: Geometry, positions: object, rotations: object = None,
            length: float = 1.0) -> dict[str, np.ndarray]:
    """Kinematic indices of ``A1`` (eq 19) at N poses, each an (N,) array.

    ``sigma_min``, ``sigma_max`` (its extreme singular values), ``condition``
    ``κ = σ_max/σ_min`` (inf at a singularity), ``lci`` the local condition index ``1/κ``
    (Gosselin & Angeles), ``manipulability`` ``√det(A1 A1ᵀ) = Π σ_i`` (Yoshikawa); also
    ``singular_values`` (N, 6), descending.

    ``A1``'s first three columns are dimensionless, its last three in metres (ṙ per rad/s),
    so every index but the manipulability's zero set depends on the unit of length. The
    indices are of ``A1 diag(1, 1, 1, 1/L, 1/L, 1/L)`` with the characteristic length
    ``L = length`` (m), i.e. of the map from ``(v, L ω)`` (both m/s) to ``ṙ``; ``L = 1``
    (default) is ``A1`` itself. A common choice is the platform radius.

    Raises :class:`KinematicsError` if a leg has zero length.
    """
    g = check_geometry(geometry)
    L = as_positive(length, "length")
    P = as_positions(positions)
    Rs = as_rotations(rotations, P.shape[0])
    J, _ = defined_jacobians(g, P, Rs)
    sv = singular_values_batch(scaled(J, L))
    out = indices_from_sv(sv)
    out["singular_values"] = sv
    return out
