"""The workspace map timed against a per-pose Python loop over the package's own API
(``stewart-dnn workspace --bench``)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..geometry import Geometry
from ..pose import Pose
from .batch import check_geometry
from .workspaces import grid_axes, workspace


def _bench_geometry() -> Geometry:
    p = Geometry.paper()
    # The paper gives no stroke; 0.8-1.3 m around its 1.18 m home legs (ours, bench only)
    # makes the stroke check part of the timed work.
    return Geometry(p.base_points, p.platform_points, stroke=(0.8, 1.3),
                    name="paper + stroke 0.8-1.3 m", home_height=1.0)


def workspace_bench(n_poses: int = 1_000_000, geometry: Geometry | None = None,
                    box: object = None, loop_poses: int = 20_000,
                    index: str = "condition", repeat: int = 3) -> dict[str, Any]:
    """Time :func:`workspace` on a grid of about ``n_poses`` (the cube of the nearest whole
    number) against a per-pose Python loop over the package's own per-pose API
    (``Pose``, ``jacobian``, ``leg_vectors``, ``within_stroke``, ``np.linalg.cond``) on
    ``loop_poses`` of the same points, in the same run; the two must agree point by point.

    ``geometry`` defaults to the paper's platform with a 0.8-1.3 m stroke, ``box`` to
    ±0.25 m around its home pose. The map is timed ``repeat`` times and the best kept (as
    ``timeit`` does: on a shared machine the others measure other people's work); the
    loop's 20 000 poses average its noise out. Returns the timings, per-pose costs and
    their ratio.
    """
    from numba import get_num_threads

    from ..kinematics import jacobian, leg_vectors

    g = _bench_geometry() if geometry is None else check_geometry(geometry)
    if int(n_poses) < 1 or int(loop_poses) < 1:
        raise ValueError(f"n_poses, loop_poses: expected at least 1, got {n_poses}, "
                         f"{loop_poses}")
    if box is None:
        h = g.home_height
        box = (-0.25, 0.25, -0.25, 0.25, h - 0.25, h + 0.25)
    m = max(1, int(round(float(n_poses) ** (1.0 / 3.0))))
    x, y, z = grid_axes(box, m, 3)
    P = np.stack(np.meshgrid(x, y, z, indexing="ij"), axis=-1).reshape(-1, 3)
    workspace(g, P[:8], index=index)  # compile (numba's cache makes this fast after once)
    t_vec = np.inf
    for _ in range(max(1, int(repeat))):
        t0 = time.perf_counter()
        res = workspace(g, P, index=index)
        t_vec = min(t_vec, time.perf_counter() - t0)

    n_loop = min(int(loop_poses), len(P))
    pick = np.linspace(0, len(P) - 1, n_loop).astype(int)
    R = np.eye(3)
    reach = np.empty(n_loop, dtype=bool)
    cond = np.empty(n_loop)
    t0 = time.perf_counter()
    for j, k in enumerate(pick):
        pose = Pose(P[k], R)
        d = leg_vectors(g, pose)
        r = np.linalg.norm(d, axis=1)
        reach[j] = g.within_stroke(r) and bool(np.all(d[:, 2] > 0.0))
        cond[j] = np.linalg.cond(jacobian(g, pose))
    t_loop = time.perf_counter() - t0
    vec_pp = t_vec / len(P)
    loop_pp = t_loop / n_loop
    rel = np.abs(res["condition"][pick] - cond) / cond if index == "condition" else np.zeros(1)
    return {
        "geometry": g.name,
        "n_poses": int(len(P)),
        "index": index,
        "threads": int(get_num_threads()),
        "repeat": max(1, int(repeat)),
        "vectorised_s": t_vec,
        "vectorised_us_per_pose": 1e6 * vec_pp,
        "loop_poses": int(n_loop),
        "loop_s": t_loop,
        "loop_us_per_pose": 1e6 * loop_pp,
        "loop_s_for_all_poses": loop_pp * len(P),
        "speedup": loop_pp / vec_pp,
        "fraction_reachable": float(np.mean(res["reachable"])),
        "reachable_mismatches": int(np.sum(res["reachable"][pick] != reach)),
        "max_rel_diff_condition": float(np.max(rel)),
    }
