"""Figures of a :class:`WorkspaceMap`: slices, the reachable set in 3-D, the speed gain
(matplotlib ``Figure`` objects, no pyplot)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..geometry import Geometry
from .workspaces import WorkspaceMap, workspace

_LABELS = {
    "condition": "log10 condition number κ",
    "lci": "local condition index 1/κ",
    "sigma_min": "σ_min",
    "sigma_max": "σ_max",
    "manipulability": "log10 manipulability",
    "speed": "isotropic speed, rotation free (m/s)",
    "speed_held": "isotropic speed, rotation held (m/s)",
    "speed_gain": "speed gain of the free rotation",
}


def _display(name: str, v: np.ndarray) -> np.ndarray:
    if name in ("condition", "manipulability"):
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.log10(v)
    return v


def _slicegrid_axes(wmap: WorkspaceMap):
    ix, iy, iz = len(wmap.x) // 2, len(wmap.y) // 2, len(wmap.z) // 2
    return (
        (f"z = {wmap.z[iz]:.3g} m", "x (m)", "y (m)", wmap.x, wmap.y, np.s_[:, :, iz]),
        (f"y = {wmap.y[iy]:.3g} m", "x (m)", "z (m)", wmap.x, wmap.z, np.s_[:, iy, :]),
        (f"x = {wmap.x[ix]:.3g} m", "y (m)", "z (m)", wmap.y, wmap.z, np.s_[ix, :, :]),
    )


def _heat(fig, ax, u, w, vals, reach, label, title, xl, yl) -> None:
    data = np.ma.masked_where(~reach | ~np.isfinite(vals), vals)
    ax.set_facecolor("0.85")  # unreachable points show grey
    if len(u) > 1 and len(w) > 1:
        im = ax.pcolormesh(u, w, data.T, shading="nearest", cmap="viridis")
        fig.colorbar(im, ax=ax, label=label, shrink=0.85)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    ax.set_aspect("equal")


def workspace_figures(wmap: WorkspaceMap, index: str | None = None,
                      geometry: Geometry | None = None) -> dict[str, Any]:
    """matplotlib ``Figure`` objects (no pyplot) for a :class:`WorkspaceMap`:

    * ``slices``: heat maps of ``index`` through the centre of the box (planes of constant
      z, y, x), unreachable points grey;
    * ``reachable3d``: the reachable grid points in 3-D, coloured by ``index`` (at most
      20 000 of them, evenly subsampled);
    * ``speed_gain``: the gain of the free rotation over the held one on the same three
      slices (computed here on the slices with ``geometry`` when the map does not hold it).
    """
    from matplotlib.figure import Figure

    names = wmap.index_names
    if index is None:
        if not names:
            raise ValueError("index: the map holds no index to draw")
        index = names[0]
    if index not in wmap.values:
        raise ValueError(f"index: {index!r} is not in the map (it has {', '.join(names)})")
    reach = wmap.reachable
    label = _LABELS[index]
    vals = _display(index, wmap.values[index])
    figs: dict[str, Any] = {}
    title = (f"{wmap.geometry_name or 'geometry'}: reachable {100 * wmap.fraction_reachable:.1f}"
             " % of the box")

    fig = Figure(figsize=(14, 4.4))
    axs = fig.subplots(1, 3)
    for ax, (t, xl, yl, u, w, sl) in zip(axs, _slicegrid_axes(wmap), strict=True):
        _heat(fig, ax, u, w, vals[sl], reach[sl], label, f"{label} at {t}", xl, yl)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    figs["slices"] = fig

    fig = Figure(figsize=(7, 6))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    pts = wmap.points()[reach]
    cv = vals[reach]
    keep = np.isfinite(cv)
    pts, cv = pts[keep], cv[keep]
    if len(pts) > 20_000:
        sel = np.linspace(0, len(pts) - 1, 20_000).astype(int)
        pts, cv = pts[sel], cv[sel]
    if len(pts):
        sc = ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], c=cv, s=4, cmap="viridis")
        fig.colorbar(sc, ax=ax, label=label, shrink=0.7)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    spans = [max(np.ptp(a), 1e-3) for a in (wmap.x, wmap.y, wmap.z)]
    ax.set_box_aspect([s / max(spans) for s in spans])  # metres look like metres
    ax.set_title(f"{title}\ncoloured by {label}", fontsize=9)
    figs["reachable3d"] = fig

    fig = Figure(figsize=(14, 4.4))
    axs = fig.subplots(1, 3)
    for ax, (t, xl, yl, u, w, sl) in zip(axs, _slicegrid_axes(wmap), strict=True):
        if "speed_gain" in wmap.values:
            gain = wmap.values["speed_gain"][sl]
        else:
            if geometry is None:
                raise ValueError("geometry: needed to compute the speed gain on the slices")
            pts2 = wmap.points()[sl]
            gain = workspace(geometry, pts2.reshape(-1, 3), wmap.rotation,
                             index="speed_gain")["speed_gain"].reshape(pts2.shape[:2])
        _heat(fig, ax, u, w, gain, reach[sl], "radius free / radius held",
              f"speed gain of the free rotation at {t}", xl, yl)
    fig.suptitle(f"{title}; isotropic speed with the rotation free over held", fontsize=10)
    fig.tight_layout()
    figs["speed_gain"] = fig
    return figs
