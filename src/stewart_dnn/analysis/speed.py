"""Speed capability: the end-effector velocities the legs can produce with ``|τ| ≤ η``
(the zonotope ``A2 A1⁻¹ [−η, η]⁶``), and the bound a velocity needs."""

from __future__ import annotations

import numpy as np

from .._kernels import singular_values_batch, speed_capability_batch
from .._validate import as_array, as_positive
from ..geometry import Geometry
from .batch import (
    MAX_CONDITION,
    as_offset,
    as_positions,
    as_rotations,
    check_geometry,
    defined_jacobians,
    raise_if_singular,
    read_only,
    unit_directions,
)


def speed_raw(J: np.ndarray, Rs: np.ndarray, offset: np.ndarray,
               D: np.ndarray | None) -> np.ndarray:
    n = J.shape[0]
    if D is None:
        D = np.zeros((n, 3))
        D[:, 0] = 1.0
    return speed_capability_batch(J, read_only(Rs), offset, D)


def speed_capability(geometry: Geometry, positions: object, rotations: object = None,
                     eta: float = 1.0, offset: object = None, direction: object = None,
                     max_condition: float = MAX_CONDITION) -> dict[str, np.ndarray]:
    """How fast the end-effector can move in every direction with leg speeds ``|τ| ≤ η``.

    Returns (N,) arrays (m/s):

    * ``radius_free``: the radius of the largest ball of end-effector velocities reachable
      with the rotation free, i.e. the inscribed radius of the zonotope
      ``Z = A2 A1⁻¹ [−η, η]⁶`` (eq 19, 20; ``A2 = [I3, −[R e']×]`` for ``e'`` = ``offset``
      in the platform frame). Exact: ``min`` over the facet normals ``n = cᵢ × cⱼ`` of its
      15 generator pairs of ``η Σₖ |n·cₖ| / |n|`` (parallel pairs skipped);
    * ``radius_held``: the same with the rotation held (``ω = 0``): ``{v : |A1ᵥ v| ≤ η}``,
      whose facets are the rows of the translational block ``A1ᵥ``, unit vectors
      ``u_i = d_i / r_i``, so it is ``η / maxᵢ |u_i| = η`` at every pose;
    * ``gain``: ``radius_free / radius_held`` (≥ 1), what the spare degrees of freedom add.

    With ``direction`` ((3,) or (N, 3), normalised here): ``reach_free`` and ``reach_held``,
    the largest ``s`` with ``s d̂`` reachable, in closed form from the same facets
    (``s = 1 / maxₙ |n·d̂| / h(n)``) and ``η / maxᵢ |u_i·d̂|``.

    Raises :class:`KinematicsError` where ``A1``'s condition number exceeds
    ``max_condition`` (``Z`` is then unbounded or numerically meaningless).
    """
    g = check_geometry(geometry)
    eta = as_positive(eta, "eta")
    P = as_positions(positions)
    n = P.shape[0]
    Rs = as_rotations(rotations, n)
    e = as_offset(offset)
    D = None if direction is None else unit_directions(direction, n)
    J, _ = defined_jacobians(g, P, Rs)
    raise_if_singular(singular_values_batch(J), as_positive(max_condition, "max_condition"),
                       "speed_capability")
    raw = speed_raw(J, Rs, e, D)
    out = {"radius_free": eta * raw[:, 0], "radius_held": eta * raw[:, 1],
           "gain": raw[:, 0] / raw[:, 1]}
    if D is not None:
        out["reach_free"] = eta * raw[:, 2]
        out["reach_held"] = eta * raw[:, 3]
    return out


def required_speed_bound(geometry: Geometry, positions: object, rotations: object,
                         velocities: object, offset: object = None,
                         max_condition: float = MAX_CONDITION) -> dict[str, np.ndarray]:
    """The smallest leg-speed bound ``η`` with which the end-effector velocity ``u``
    ((3,) or (N, 3), m/s) is reachable at each pose: ``|u| / reach(û)`` at ``η = 1``.

    ``free``: rotation free, the gauge of ``u`` in the zonotope of :func:`speed_capability`
    (equal to :func:`minimum_speed_bound`'s LP for the task ``A2 π̇ = u``); ``held``: with
    ``ω = 0``, ``|A1ᵥ u|∞``. Zero velocities need ``η = 0``.
    """
    g = check_geometry(geometry)
    P = as_positions(positions)
    n = P.shape[0]
    U = as_array(velocities, "velocities")
    if U.shape not in ((3,), (n, 3)):
        raise ValueError(f"velocities: expected shape (3,) or ({n}, 3), got {U.shape}")
    if not np.all(np.isfinite(U)):
        raise ValueError("velocities: contains NaN or infinite entries")
    U = np.broadcast_to(U, (n, 3))
    speed = np.linalg.norm(U, axis=1)
    D = np.where(speed[:, None] > 0, U, np.array([1.0, 0.0, 0.0]))
    out = speed_capability(g, P, rotations, 1.0, offset, D, max_condition)
    return {"free": speed / out["reach_free"], "held": speed / out["reach_held"]}
