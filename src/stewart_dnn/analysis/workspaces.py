"""Workspace: reachability (stroke or servo range, legs above the base) and indices at a
batch of positions or on a grid (:class:`WorkspaceMap`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from .._kernels import MIN_LEG_LENGTH, WS_ABOVE, WS_STROKE, singular_values_batch, workspace_batch
from .._validate import as_positive, as_vector
from ..geometry import CRANK_SINGULAR_MARGIN, Geometry
from .batch import (
    CHUNK,
    MAX_CONDITION,
    as_offset,
    as_positions,
    as_rotations,
    check_geometry,
    condition_numbers,
    euler_matrices,
    jacobians,
    read_only,
    rotary_jacobians,
    scaled,
)
from .conditioning import indices_from_sv
from .names import INDEX_NAMES, KINEMATIC_INDICES, SPEED_INDICES
from .speed import speed_raw

# A grid larger than this many points is refused (about 4 GB of results at 10 indices).
MAX_GRID = 50_000_000


def _index_names(index: str | Sequence[str]) -> tuple[str, ...]:
    names = (index,) if isinstance(index, str) else tuple(index)
    for name in names:
        if name not in INDEX_NAMES:
            raise ValueError(f"index: unknown index {name!r} (choose from "
                             f"{', '.join(INDEX_NAMES)})")
    return names


def workspace(geometry: Geometry, positions: object, rotation: object = None,
              stroke: bool = True, index: str | Sequence[str] = "condition",
              eta: float = 1.0, offset: object = None, length: float = 1.0,
              max_condition: float = MAX_CONDITION) -> dict[str, np.ndarray]:
    """Reachability and indices at N positions with one rotation (default ``I``) or one
    per position ((N, 3, 3)).

    Returns (N,) arrays: ``reachable`` (bool) — every leg has positive length, lies in
    ``geometry.stroke`` (when ``stroke`` and the geometry has one) and points upwards,
    ``b_iz > a_iz``, i.e. no leg passes through the base plane; its parts ``in_stroke`` and
    ``above_base``; ``near_singular`` (condition number of ``A1`` above
    ``max_condition``); and each index named in ``index`` (from :data:`INDEX_NAMES`):
    those of :func:`indices` (with ``length``) and ``speed``, ``speed_held``,
    ``speed_gain``, the ``radius_free``, ``radius_held`` and ``gain`` of
    :func:`speed_capability` (m/s at ``eta``, point ``offset``).

    Indices are computed at every point, reachable or not. They are NaN only where a leg
    has zero length (never reachable) and, for the speed indices, at ``near_singular``
    points, where the zonotope is unbounded or numerically meaningless.
    """
    g = check_geometry(geometry)
    P = as_positions(positions)
    n = P.shape[0]
    Rs = as_rotations(rotation, n, "rotation")
    names = _index_names(index)
    eta = as_positive(eta, "eta")
    L = as_positive(length, "length")
    mc = as_positive(max_condition, "max_condition")
    e = as_offset(offset)
    lo, hi = g.stroke if (stroke and g.stroke is not None) else (0.0, np.inf)
    if g.is_rotary:
        lo, hi = g.actuator_range if stroke else (-np.inf, np.inf)  # type: ignore[misc]
    out: dict[str, np.ndarray] = {}
    for name in names:
        if name in SPEED_INDICES:
            out[name] = np.empty(n)
    want_speed = any(name in SPEED_INDICES for name in names)
    one = Rs.strides[0] == 0  # one rotation for all: the kernel reads it once
    R_arg = read_only(Rs[:1] if one else Rs)
    if g.is_rotary:
        sv, sv_scaled, above, in_range, margin = _rotary_workspace(g, P, Rs, lo, hi, L)
        out["above_base"], out["in_stroke"], out["crank_margin"] = above, in_range, margin
        out["reachable"] = above & in_range & (margin > CRANK_SINGULAR_MARGIN)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            sv, sv_scaled, status = workspace_batch(g.base_points, g.platform_points, P,
                                                      R_arg, lo, hi,
                                                      MIN_LEG_LENGTH * g.length_unit, 1.0 / L)
        out["above_base"] = (status & WS_ABOVE) != 0
        out["in_stroke"] = (status & WS_STROKE) != 0
        out["reachable"] = out["above_base"] & out["in_stroke"]
    near = ~(condition_numbers(sv) <= mc)
    out["near_singular"] = near
    if any(name in KINEMATIC_INDICES for name in names):
        idx = indices_from_sv(sv if L == 1.0 else sv_scaled)
        for name in names:
            if name in idx:
                out[name] = idx[name]
    if want_speed:
        for k0 in range(0, n, CHUNK):  # chunks bound the (N, 6, 6) Jacobians held at once
            sl = slice(k0, min(n, k0 + CHUNK))
            Rc = np.ascontiguousarray(Rs[sl])
            J, _ = jacobians(g, P[sl], Rc)
            with np.errstate(invalid="ignore", divide="ignore"):
                raw = speed_raw(J, Rc, e, None)
            raw[near[sl], 0] = np.nan
            vals = {"speed": eta * raw[:, 0], "speed_held": eta * raw[:, 1],
                    "speed_gain": raw[:, 0] / raw[:, 1]}
            for name in names:
                if name in vals:
                    out[name][sl] = vals[name]
    return out


def _rotary_workspace(g: Geometry, P: np.ndarray, Rs: np.ndarray, lo: float, hi: float,
                      L: float) -> tuple[np.ndarray, ...]:
    """:func:`workspace`'s parts for a rotary geometry, in chunks: singular values of ``J_a``
    (and of it with the rotational columns over ``L``), every platform point above its
    servo's shaft, every rod reaching with its servo in ``[lo, hi]``, and the smallest crank
    margin (NaN where a rod cannot reach)."""
    n = P.shape[0]
    sv, sv_scaled = np.empty((n, 6)), np.empty((n, 6))
    above, in_range, margin = np.empty(n, bool), np.empty(n, bool), np.empty(n)
    shaft_z = g.base_points[:, 2]
    for k0 in range(0, n, CHUNK):
        sl = slice(k0, min(n, k0 + CHUNK))
        Rc = np.ascontiguousarray(np.broadcast_to(Rs[sl], (sl.stop - k0, 3, 3)))
        J, q, m = rotary_jacobians(g, P[sl], Rc)
        finite = np.all(np.isfinite(J), axis=(1, 2))
        Jf = np.where(finite[:, None, None], J, 0.0)
        sv[sl] = np.where(finite[:, None], singular_values_batch(Jf), np.nan)
        sv_scaled[sl] = np.where(finite[:, None], singular_values_batch(scaled(Jf, L)),
                                 np.nan)
        z = P[sl, 2][:, None] + np.einsum("nij,kj->nki", Rc, g.platform_points)[..., 2]
        above[sl] = np.all(z > shaft_z, axis=1)
        with np.errstate(invalid="ignore"):
            in_range[sl] = np.all((q >= lo) & (q <= hi), axis=1)
        margin[sl] = np.where(np.all(np.isfinite(q), axis=1), np.min(m, axis=1), np.nan)
    return sv, sv_scaled, above, in_range, margin


def reachability(geometry: Geometry, positions: object, rotation: object = None,
                 stroke: bool = True) -> dict[str, np.ndarray]:
    """:func:`workspace`'s reachability alone: (N,) bool arrays ``reachable``, its parts
    ``above_base`` (every leg points up, ``b_iz > a_iz``: a pose below the base, or with a
    leg through its plane, has legs of valid lengths but is no pose of the machine) and
    ``in_stroke``."""
    ws = workspace(geometry, positions, rotation, stroke=stroke, index="sigma_min")
    return {k: ws[k] for k in ("reachable", "above_base", "in_stroke")}


def orientation_workspace(geometry: Geometry, position: object, angles: object,
                          **options: Any) -> dict[str, np.ndarray]:
    """:func:`workspace` over N orientations at one ``position`` (3,): ``angles`` (N, 3) are
    the paper's Euler angles (eq 8, rad). Options as for :func:`workspace`."""
    p = np.array(as_vector(position, 3, "position"))
    Rs = euler_matrices(angles)
    return workspace(geometry, np.broadcast_to(p, (Rs.shape[0], 3)), Rs, **options)


def grid_axes(box: object, n: object, dims: int, key: str = "box") -> list[np.ndarray]:
    try:
        b = np.array(box, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{key}: expected {2 * dims} numbers, got {box!r}") from None
    if b.size != 2 * dims:
        raise ValueError(f"{key}: expected {2 * dims} numbers (min max per axis), got {b.size}")
    if not np.all(np.isfinite(b)):
        raise ValueError(f"{key}: contains NaN or infinite entries ({b.tolist()})")
    try:
        counts = np.broadcast_to(np.asarray(n, dtype=np.float64), (dims,))
    except (TypeError, ValueError):
        raise ValueError(f"n: expected one whole number or {dims}, got {n!r}") from None
    if not np.all(np.isfinite(counts) & (counts == np.round(counts))):
        raise ValueError(f"n: expected whole numbers of points, got {n!r}")
    counts = counts.astype(int)
    axes = []
    for d in range(dims):
        lo, hi = b[2 * d], b[2 * d + 1]
        if lo > hi:
            raise ValueError(f"{key}: axis {d} is empty (min {lo:g} > max {hi:g})")
        if counts[d] < 1:
            raise ValueError(f"n: expected at least 1 point per axis, got {counts[d]}")
        axes.append(np.array([lo]) if lo == hi else np.linspace(lo, hi, counts[d]))
    total = int(np.prod([len(a) for a in axes]))
    if total > MAX_GRID:
        raise ValueError(f"n: {total} grid points exceed the limit of {MAX_GRID}")
    return axes


@dataclass(frozen=True, eq=False)
class WorkspaceMap:
    """A :func:`workspace` over a grid: arrays shaped ``(len(x), len(y), len(z))``."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    rotation: np.ndarray
    eta: float
    values: dict[str, np.ndarray] = field(default_factory=dict)
    geometry_name: str = ""

    @property
    def reachable(self) -> np.ndarray:
        return self.values["reachable"]

    @property
    def index_names(self) -> tuple[str, ...]:
        return tuple(k for k in self.values if k in INDEX_NAMES)

    @property
    def fraction_reachable(self) -> float:
        return float(np.mean(self.reachable))

    def points(self) -> np.ndarray:
        """Grid points (len(x), len(y), len(z), 3)."""
        return np.stack(np.meshgrid(self.x, self.y, self.z, indexing="ij"), axis=-1)

    def save(self, path: str | Path) -> Path:
        """Write an ``.npz`` with the axes, rotation, η and every array."""
        path = Path(path)
        # the cast: mypy matches ``**dict[str, ndarray]`` against the keyword
        # ``allow_pickle: bool`` too, though no index is named so
        np.savez_compressed(path, x=self.x, y=self.y, z=self.z, rotation=self.rotation,
                            eta=self.eta, geometry=self.geometry_name,
                            **cast(dict[str, Any], self.values))
        return path


def default_box(geometry: Geometry) -> tuple[float, float, float, float, float, float]:
    """The box of positions a workspace map takes when none is given: a cube of side
    ``2/3`` of the geometry's :attr:`~stewart_dnn.geometry.Geometry.size` centred on its home
    position (``±0.25 m`` about ``(0, 0, 1)`` for the paper's, ``±25 mm`` for the hobby
    rig): ``(xmin, xmax, ymin, ymax, zmin, zmax)``."""
    g = check_geometry(geometry)
    half = g.size / 3.0
    x, y, z = (float(v) for v in g.home().position)
    return (x - half, x + half, y - half, y + half, z - half, z + half)


def workspace_grid(geometry: Geometry, box: object, n: int | Sequence[int] = 41,
                   rotation: object = None, **options: Any) -> WorkspaceMap:
    """:func:`workspace` on the grid ``box = (xmin, xmax, ymin, ymax, zmin, zmax)`` (m)
    with ``n`` points per axis (one number or three; an axis with ``min == max`` gets one
    point). An empty axis (``min > max``) or a NaN is a ``ValueError``."""
    g = check_geometry(geometry)
    x, y, z = grid_axes(box, n, 3)
    R = np.eye(3) if rotation is None else as_rotations(rotation, 1, "rotation")[0]
    P = np.stack(np.meshgrid(x, y, z, indexing="ij"), axis=-1).reshape(-1, 3)
    res = workspace(g, P, R, **options)
    shape = (len(x), len(y), len(z))
    return WorkspaceMap(x, y, z, np.array(R), float(options.get("eta", 1.0)),
                        {k: v.reshape(shape) for k, v in res.items()}, g.name)
