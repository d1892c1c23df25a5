"""A 3-D animation of a run: base, legs coloured by speed, platform, desired path and trail.

:func:`animate` takes a :class:`~stewart_dnn.result.Result` or a directory written by
:meth:`Result.save` (``series.npz``, ``metrics.json``, ``geometry.json``) and writes a GIF
(or an MP4 when ffmpeg is on the PATH). Each frame shows the platform at one sample, its legs
coloured by ``|τ_i| / η`` (the commanded speed relative to the bound), the desired path
dashed, the path actually followed so far, the time and the current error ``|p_d − p|``.
When the run's task stack has a tool axis (a pointing task: its axis from its tool point) or
a full orientation (a pose or orientation task: the platform frame at its point), the
matplotlib frames draw it too (:func:`tool_frame`).

Two renderers draw the same frames:

* ``"matplotlib"`` (default, works everywhere): a ``Figure`` (no pyplot state), rasterised
  by Agg;
* ``"mujoco"``: the MuJoCo plant's scene (the MJCF of :mod:`stewart_dnn.plants.mujoco`)
  posed at each sample and rendered offscreen with EGL or OSMesa (``MUJOCO_GL`` chooses;
  default EGL). Where no offscreen OpenGL exists, it is an error that says so.

Frames are samples ``0, every, 2·every, …`` and the last one; by default ``every`` makes
playback real time at ``fps`` frames per second.
"""

from __future__ import annotations

import io
import json
import math
import os
import shutil
import subprocess
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np

from .errors import Interrupted, StewartDnnError
from .geometry import Geometry
from .outputs import OutputError, atomic_path, check_complete, write_bytes
from .pose import paper_euler_matrix
from .result import TOOL_FILE, tool_frame

__all__ = ["RunData", "load_run", "frame_indices", "animate", "check_output", "RENDERERS",
           "tool_frame", "TOOL_FILE", "check_series_size"]

RENDERERS = ("matplotlib", "mujoco")
_NEEDED = ("t", "p", "p_d", "theta", "r", "tau")
@dataclass(frozen=True)
class RunData:
    """What an animation needs from a run."""

    series: dict[str, np.ndarray]
    geometry: Geometry
    eta: float
    title: str
    plant: str = "kinematic"
    plant_options: dict | None = None
    tool: tuple[np.ndarray, np.ndarray] | None = None  # tool_frame() of the run's tasks


def _from_result(result) -> RunData:
    sc = result.scenario
    return RunData(dict(result.series), sc.geometry, float(sc.eta), result.label,
                   getattr(sc, "plant", "kinematic"), dict(getattr(sc, "plant_options", {})),
                   tool_frame(getattr(sc, "tasks", ())))


def load_run(run_dir: str | Path) -> RunData:
    """Read a saved run; a missing or corrupt directory is a :class:`StewartDnnError`."""
    d = Path(run_dir)
    if not d.is_dir():
        raise StewartDnnError(f"{d}: no such run directory (write one with "
                              "`stewart-dnn simulate ... --out DIR`)")
    npz, meta = d / "series.npz", d / "metrics.json"
    for f in (npz, meta):
        if not f.is_file():
            raise StewartDnnError(f"{d}: not a saved run ({f.name} is missing)")
    try:
        check_complete(d)
    except OutputError as exc:
        raise StewartDnnError(str(exc)) from None
    check_series_size(npz)
    try:
        summary = json.loads(meta.read_text())
        eta = float(summary["eta"])
        name = str(summary["scenario"])
    except (ValueError, KeyError, TypeError) as exc:
        raise StewartDnnError(f"{meta}: corrupt ({type(exc).__name__}: {exc})") from None
    try:
        with np.load(npz, allow_pickle=False) as z:
            series = {k: np.asarray(z[k], dtype=np.float64) for k in z.files}
    except Exception as exc:  # zipfile, pickle and value errors all mean "corrupt"
        raise StewartDnnError(f"{npz}: corrupt ({type(exc).__name__}: {exc})") from None
    missing = [k for k in _NEEDED if k not in series]
    if missing:
        raise StewartDnnError(f"{npz}: corrupt (no series {missing[0]!r})")
    n = len(series["t"])
    shapes = {"t": (n,), "p": (n, 3), "p_d": (n, 3), "theta": (n, 3), "r": (n, 6),
              "tau": (n, 6)}
    for k, shape in shapes.items():
        if series[k].shape != shape or not np.all(np.isfinite(series[k])):
            raise StewartDnnError(f"{npz}: corrupt (series {k!r} has shape "
                                  f"{series[k].shape} or non-finite values; expected {shape})")
    if n < 1:
        raise StewartDnnError(f"{npz}: corrupt (no samples)")
    geometry = _run_geometry(d, name)
    plant = summary.get("plant", "kinematic")
    title = (f"{name}-{summary.get('mode', '')}-{summary.get('solver', '')}"
             + ("" if plant == "kinematic" else f"-{plant}"))
    return RunData(series, geometry, eta, title, plant, summary.get("plant_options") or {},
                   _load_tool(d / TOOL_FILE))


def check_series_size(npz: Path) -> None:
    """Refuse, before reading any of it, a ``series.npz`` whose members declare more bytes
    than a saved run of its samples can hold: at most ``min(n, MAX_SERIES_TICKS) ×
    SERIES_BYTES_PER_TICK`` for ``n`` samples (the length its ``t`` declares), the memory
    budget of a run's series; a small file declaring a huge member (a decompression bomb)
    costs nothing but this look at its directory."""
    import zipfile

    from .scenario.budgets import MAX_SERIES_TICKS, SERIES_BYTES_PER_TICK

    try:
        with zipfile.ZipFile(npz) as zf:
            infos = zf.infolist()
    except (OSError, zipfile.BadZipFile, ValueError) as exc:
        raise StewartDnnError(f"{npz}: corrupt ({type(exc).__name__}: {exc})") from None
    samples = max((i.file_size for i in infos if i.filename == "t.npy"), default=0) // 8
    bound = min(samples, MAX_SERIES_TICKS) * SERIES_BYTES_PER_TICK + 256 * len(infos)
    declared = sum(i.file_size for i in infos)
    if declared > bound:
        raise StewartDnnError(
            f"{npz}: its members declare {declared} bytes, more than a saved run of "
            f"{samples} samples holds (at most {bound}: MAX_SERIES_TICKS × "
            "SERIES_BYTES_PER_TICK); refusing to read it")


def _load_tool(f: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """A saved run's tool frame (``{"point": [3], "axes": [[3], ...]}``), None without one."""
    if not f.is_file():
        return None
    try:
        data = json.loads(f.read_text())
        point = np.array(data["point"], dtype=float)
        axes = np.array(data["axes"], dtype=float)
        ok = point.shape == (3,) and axes.ndim == 2 and axes.shape[1] == 3 \
            and len(axes) in (0, 1, 3) and np.all(np.isfinite(axes)) and np.all(np.isfinite(point))
    except (ValueError, KeyError, TypeError) as exc:
        raise StewartDnnError(f"{f}: corrupt ({type(exc).__name__}: {exc})") from None
    if not ok:
        raise StewartDnnError(f"{f}: corrupt (expected a point [x, y, z] and 0, 1 or 3 axes)")
    return point, axes


def _run_geometry(d: Path, name: str) -> Geometry:
    g = d / "geometry.json"
    if g.is_file():
        try:
            return Geometry.load(g)
        except (ValueError, TypeError, KeyError) as exc:
            raise StewartDnnError(f"{g}: corrupt ({exc})") from None
    from .scenario import PAPER_SCENARIOS, Scenario

    if name in PAPER_SCENARIOS:  # runs saved before geometry.json was written
        return Scenario.load(name).geometry
    raise StewartDnnError(f"{d}: not a saved run (geometry.json is missing)")


def frame_indices(n_samples: int, every: int) -> np.ndarray:
    """Samples shown: ``0, every, 2·every, …`` and always the last one."""
    if every < 1:
        raise ValueError(f"every: expected a positive integer, got {every}")
    idx = np.arange(0, n_samples, every)
    if idx[-1] != n_samples - 1:
        idx = np.append(idx, n_samples - 1)
    return idx


def _default_every(t: np.ndarray, fps: float) -> int:
    if len(t) < 2:
        return 1
    rate = 1.0 / float(np.median(np.diff(t)))
    return max(1, int(round(rate / fps)))


def speed_colours(tau: np.ndarray, eta: float) -> np.ndarray:
    """RGBA per leg: |τ|/η on a green (idle) → yellow → red (at the bound) scale."""
    from matplotlib import colormaps

    return colormaps["RdYlGn_r"](np.clip(np.abs(tau) / eta, 0.0, 1.0))


def _poses(run: RunData) -> tuple[np.ndarray, np.ndarray]:
    """Platform points b_i(t) (n, 6, 3) and rotations (n, 3, 3) of every sample."""
    Rs = np.array([paper_euler_matrix(th) for th in run.series["theta"]])
    bp = run.geometry.platform_points
    b = run.series["p"][:, None, :] + np.einsum("nij,kj->nki", Rs, bp)
    return b, Rs


def _crank_tips(run: RunData) -> np.ndarray | None:
    """A rotary run's crank tips c_i(θ_i(t)) (n, 6, 3) from its servo angles (the series
    ``r``); None for prismatic legs."""
    from .actuation import Rotary

    act = run.geometry.actuation
    if not isinstance(act, Rotary):
        return None
    th = run.series["r"]
    w = (np.cos(th)[..., None] * act.crank_zero + np.sin(th)[..., None] * act.crank_perp)
    return act.shaft_points + act.crank_length[:, None] * w


def closed_outline(points: np.ndarray) -> np.ndarray:
    """The distinct points ordered by angle about their centroid, closed."""
    uniq = [p for i, p in enumerate(points)
            if all(np.linalg.norm(p - q) > 1e-9 for q in points[:i])]
    pts = np.array(uniq)
    c = pts.mean(axis=0)
    order = np.argsort(np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0]))
    return pts[np.r_[order, order[0]]]


def _tool_segments(run: RunData, Rs: np.ndarray, i: int) -> list[np.ndarray]:
    """Each tool axis at sample ``i`` as a segment (2, 3) in the base frame: from the tool
    point ``p + R e'`` along ``R a'``, as long as the platform's radius."""
    if run.tool is None:
        return []
    point, axes = run.tool
    length = float(np.max(np.linalg.norm(run.geometry.platform_points, axis=1)))
    start = run.series["p"][i] + Rs[i] @ point
    return [np.stack([start, start + length * (Rs[i] @ ax)]) for ax in axes]


def _followed(run: RunData) -> np.ndarray:
    """The path of the point the run tracks (n, 3): the task's point ``p + R e'``
    (:func:`tool_frame`), the platform origin ``p`` without one."""
    p = run.series["p"]
    if run.tool is None or not np.any(run.tool[0]):
        return p
    Rs = np.array([paper_euler_matrix(th) for th in run.series["theta"]])
    return p + Rs @ run.tool[0]


def _errors(run: RunData) -> np.ndarray:
    return np.linalg.norm(run.series["p_d"] - _followed(run), axis=1)


# ---------------------------------------------------------------------- matplotlib
def _matplotlib_frames(run: RunData, idx: np.ndarray, dpi: float) -> Iterator[np.ndarray]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator, NullFormatter

    s, g = run.series, run.geometry
    a = g.base_points
    b, Rs = _poses(run)
    err = _errors(run)
    followed = _followed(run)
    t = s["t"]
    fig = Figure(figsize=(7.2, 4.2), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    gs = fig.add_gridspec(2, 2, width_ratios=(1.6, 1.0), height_ratios=(1.0, 1.0))
    ax = fig.add_subplot(gs[:, 0], projection="3d")
    ax_e = fig.add_subplot(gs[0, 1])
    ax_z = fig.add_subplot(gs[1, 1])
    pts = np.concatenate([a, b.reshape(-1, 3)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    mid, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(max(0.0, mid[2] - half), max(0.0, mid[2] - half) + 2 * half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=22, azim=-60)
    ax.set_xlabel("x (m)", fontsize=7)
    ax.set_ylabel("y (m)", fontsize=7)
    ax.set_zlabel("z (m)", fontsize=7)
    ax.tick_params(labelsize=6)
    base = closed_outline(a)
    ax.plot(*base.T, color="0.3", lw=2.0)
    ax.plot(*s["p_d"].T, "r--", lw=0.8, label="desired")
    (trail,) = ax.plot([], [], [], "b-", lw=1.2, label="followed")
    (plat,) = ax.plot([], [], [], color="tab:blue", lw=2.0)
    legs = [ax.plot([], [], [], lw=2.5)[0] for _ in range(6)]
    n_axes = 0 if run.tool is None else len(run.tool[1])
    if n_axes == 1:  # a pointing task's tool axis
        tools = [ax.plot([], [], [], color="tab:purple", lw=1.8, label="tool axis")[0]]
    else:  # a pose or orientation task's platform frame (x, y, z), or nothing
        tools = [ax.plot([], [], [], color=c, lw=1.4, label=f"platform {n}")[0]
                 for c, n in zip(("tab:red", "tab:green", "tab:blue"), "xyz", strict=True)
                 if n_axes == 3]
    ax.legend(fontsize=6, loc="upper left")
    cbar = fig.colorbar(ScalarMappable(Normalize(0, 1), "RdYlGn_r"), ax=ax, shrink=0.4,
                        pad=0.1, aspect=15)
    cbar.set_label("leg speed |τ|/η", fontsize=7)
    cbar.ax.tick_params(labelsize=6)
    # Zoom: the path at the scale of the tracking error (the 3-D view cannot show 1e-4 m).
    ax_z.plot(s["p_d"][:, 0], s["p_d"][:, 1], "r--", lw=0.8)
    (ztrail,) = ax_z.plot([], [], "b-", lw=1.0)
    (zdot,) = ax_z.plot([], [], "bo", ms=3)
    ax_z.set_aspect("equal", adjustable="datalim")
    ax_z.set_title("path seen from above (x, y; m)", fontsize=7)
    ax_z.tick_params(labelsize=6)
    for axis in (ax_z.xaxis, ax_z.yaxis):
        axis.set_major_locator(MaxNLocator(4))
    # Log scale down to the run's small errors, not to the exact zero at t = 0.
    floor = float(np.percentile(err[err > 0], 5)) / 3 if np.any(err > 0) else 1e-9
    pos = np.maximum(err, floor)
    ax_e.semilogy(t, pos, color="0.75", lw=0.8)
    ax_e.set_ylim(floor, 3 * float(np.max(pos)))
    ax_e.yaxis.set_minor_formatter(NullFormatter())
    (ecur,) = ax_e.semilogy([], [], "k-", lw=1.0)
    ax_e.set_title("|p_d − p| (m)", fontsize=7)
    ax_e.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1)
    ax_e.tick_params(labelsize=6)
    ax_e.grid(alpha=0.3)
    stamp = fig.text(0.02, 0.97, "", fontsize=8, va="top", family="monospace")
    fig.text(0.02, 0.02, run.title, fontsize=6, color="0.4")
    fig.subplots_adjust(left=0.0, right=0.97, top=0.9, bottom=0.08, wspace=0.25, hspace=0.45)
    tips = _crank_tips(run)  # a rotary rig: each leg is a crank, then a rod
    for i in idx:
        cols = speed_colours(s["tau"][i], run.eta)
        for k, line in enumerate(legs):
            seg = np.stack([a[k], b[i, k]] if tips is None else [a[k], tips[i, k], b[i, k]])
            line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
            line.set_color(cols[k])
        ring = closed_outline(b[i])
        plat.set_data_3d(ring[:, 0], ring[:, 1], ring[:, 2])
        for line, seg in zip(tools, _tool_segments(run, Rs, i), strict=True):
            line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
        p = followed[: i + 1]
        trail.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
        ztrail.set_data(p[:, 0], p[:, 1])
        zdot.set_data(p[-1:, 0], p[-1:, 1])
        ecur.set_data(t[: i + 1], pos[: i + 1])
        stamp.set_text(f"t = {t[i]:6.3f} s   |e| = {err[i]:.2e} m   "
                       f"max|τ|/η = {np.max(np.abs(s['tau'][i])) / run.eta:.2f}")
        canvas.draw()
        yield np.asarray(canvas.buffer_rgba())[:, :, :3].copy()


# ---------------------------------------------------------------------- mujoco
def _gl_context(mujoco, model, width: int, height: int):
    """An offscreen OpenGL context and MuJoCo's render context on it: ``MUJOCO_GL`` (egl |
    osmesa | glfw) chooses, default EGL. Any failure is a :class:`StewartDnnError` that
    names the backend and the cause."""
    backend = os.environ.get("MUJOCO_GL", "").strip().lower() or "egl"
    ctx = None
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            if backend == "egl":
                from mujoco.egl import GLContext
            elif backend == "osmesa":
                from mujoco.osmesa import GLContext
            elif backend == "glfw":
                from mujoco.glfw import GLContext
            else:
                raise ValueError(f"MUJOCO_GL={backend!r} is not egl, osmesa or glfw")
            ctx = GLContext(width, height)
            ctx.make_current()
            con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
        return ctx, con
    except Exception as exc:  # ImportError, OSError, GL and MuJoCo errors: all say "no GL"
        why = "; ".join([f"{type(exc).__name__}: {exc}", *(str(w.message) for w in caught)])
        if ctx is not None:
            try:
                ctx.free()
            except Exception:  # the context never worked; nothing more to release
                pass
        raise StewartDnnError(
            f"renderer mujoco: MuJoCo's offscreen renderer did not start with "
            f"MUJOCO_GL={backend} ({why}); install EGL or OSMesa, set MUJOCO_GL=egl|osmesa, "
            "or use the matplotlib renderer") from None


def _mujoco_frames(run: RunData, idx: np.ndarray, width: int,
                   height: int) -> Iterator[np.ndarray]:
    from .plants.mujoco import import_mujoco, mjcf, quat_z_to

    try:
        mujoco = import_mujoco()
    except StewartDnnError as exc:
        raise StewartDnnError(f"renderer mujoco: {exc}") from None
    from .pose import Pose

    s, g = run.series, run.geometry
    b, Rs = _poses(run)
    err = _errors(run)
    followed = _followed(run)
    opts = {k: v for k, v in (run.plant_options or {}).items() if v is not None}
    pose0 = Pose(s["p"][0], Rs[0])
    model = mujoco.MjModel.from_xml_string(mjcf(g, pose0, **opts))
    model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
    model.vis.global_.offheight = max(height, model.vis.global_.offheight)
    data = mujoco.MjData(model)
    ctx, con = _gl_context(mujoco, model, width, height)
    try:
        scene = mujoco.MjvScene(model, maxgeom=model.ngeom + 2 * len(s["t"]) + 100)
        cam, vopt = mujoco.MjvCamera(), mujoco.MjvOption()
        a = g.base_points
        pts = np.concatenate([a, b.reshape(-1, 3)])
        cam.lookat[:] = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        cam.distance = 2.2 * float(np.max(pts.max(axis=0) - pts.min(axis=0)))
        cam.elevation, cam.azimuth = -22.0, 135.0
        free = model.jnt_qposadr[model.joint("platform").id]
        rotary = g.is_rotary  # servo hinge, crank, rod on a ball joint (plants/mujoco.py)
        first, second = ("crank", "rod") if rotary else ("cylinder", "piston")
        slides = [model.jnt_qposadr[model.joint(f"{'hinge' if rotary else 'slide'}{k}").id]
                  for k in range(6)]
        balls = [model.jnt_qposadr[model.joint(f"{'rodball' if rotary else 'ball'}{k}").id]
                 for k in range(6)]
        cyl_R = [model.body(f"{second if rotary else first}{k}").quat.copy() for k in range(6)]
        leg_geoms = [(model.geom(f"{first}{k}").id, model.geom(f"{second}{k}").id)
                     for k in range(6)]
        tips = _crank_tips(run)
        cranks = [model.body(f"crank{k}").id for k in range(6)] if rotary else []
        vp = mujoco.MjrRect(0, 0, width, height)
        img = np.zeros((height, width, 3), dtype=np.uint8)
        width_px = max(2.0, 0.004 * width)
        for i in idx:
            q = np.zeros(4)
            mujoco.mju_mat2Quat(q, Rs[i].reshape(9))
            data.qpos[free:free + 3] = s["p"][i]
            data.qpos[free + 3:free + 7] = q
            cols = speed_colours(s["tau"][i], run.eta)
            if tips is not None:  # the hinges first: the rods hang from the cranks' frames
                data.qpos[slides] = s["r"][i]
                mujoco.mj_kinematics(model, data)
            for k in range(6):
                Rc = np.zeros(9)
                mujoco.mju_quat2Mat(Rc, cyl_R[k])
                if tips is None:
                    u = (b[i, k] - a[k]) / np.linalg.norm(b[i, k] - a[k])
                    data.qpos[balls[k]:balls[k] + 4] = quat_z_to(Rc.reshape(3, 3).T @ u)
                    data.qpos[slides[k]] = s["r"][i, k]
                else:  # the rod (z along it) from its crank tip to b_i
                    n = (b[i, k] - tips[i, k]) / np.linalg.norm(b[i, k] - tips[i, k])
                    Rw = data.xmat[cranks[k]].reshape(3, 3)
                    data.qpos[balls[k]:balls[k] + 4] = quat_z_to(
                        Rc.reshape(3, 3).T @ (Rw.T @ n))
                for gid in leg_geoms[k]:
                    model.geom_rgba[gid] = cols[k]
            mujoco.mj_kinematics(model, data)
            mujoco.mjv_updateScene(model, data, vopt, None, cam, mujoco.mjtCatBit.mjCAT_ALL,
                                   scene)
            for path, rgba, stop in ((s["p_d"], (1, 0, 0, 1), len(s["t"]) - 1),
                                     (followed, (0, 0.3, 1, 1), i)):
                step = max(1, len(path) // 400)
                for j in range(0, stop, step):
                    if scene.ngeom >= scene.maxgeom:
                        break
                    geom = scene.geoms[scene.ngeom]
                    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3),
                                        np.zeros(3), np.zeros(9), np.array(rgba, np.float32))
                    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_LINE, width_px, path[j],
                                         path[min(j + step, stop)])
                    scene.ngeom += 1
            mujoco.mjr_render(vp, scene, con)
            mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPLEFT,
                               vp, f"t = {s['t'][i]:.3f} s\n|e| = {err[i]:.2e} m",
                               run.title, con)
            mujoco.mjr_readPixels(img, None, vp, con)
            yield np.flipud(img).copy()
    finally:
        con.free()
        ctx.free()


# ---------------------------------------------------------------------- writing
def _ffmpeg() -> str | None:
    exe = shutil.which("ffmpeg")
    if exe is None:
        try:
            import imageio_ffmpeg

            exe = imageio_ffmpeg.get_ffmpeg_exe()
        except Exception:  # not installed, or no binary for this platform
            exe = None
    return exe


def _write_gif(frames: Iterator[np.ndarray], path: Path, fps: float,
               total: int) -> tuple[int, bool]:
    """Write the frames; on Ctrl-C, those rendered so far (the GIF's comment says so).
    Returns (frames written, whether interrupted)."""
    from PIL import Image

    images, stopped = [], False
    try:
        for f in frames:
            images.append(Image.fromarray(f).quantize(colors=128,
                                                      method=Image.Quantize.MEDIANCUT))
    except KeyboardInterrupt:
        stopped = True
    if not images:
        return 0, stopped
    buf = io.BytesIO()
    note = {"comment": f"interrupted after {len(images)} of {total} frames"} if stopped else {}
    # disposal 1 and no optimiser merging of frames: one GIF frame per sample shown.
    images[0].save(buf, format="GIF", save_all=True, append_images=images[1:],
                   duration=int(round(1000 / fps)), loop=0, optimize=False, disposal=1, **note)
    write_bytes(path, buf.getvalue())
    return len(images), stopped


def _write_mp4(frames: Iterator[np.ndarray], path: Path, fps: float,
               exe: str) -> tuple[int, bool]:
    """Stream the frames to ffmpeg, writing a temporary file renamed to ``path`` once
    ffmpeg has finished it; on Ctrl-C, the frames sent so far."""
    n, stopped = 0, False
    proc = None
    stdin: IO[bytes] | None = None  # proc's (stdin=PIPE)
    with atomic_path(path) as tmp:
        try:
            for f in frames:
                if stdin is None:
                    h, w = f.shape[0] // 2 * 2, f.shape[1] // 2 * 2  # yuv420p: even sizes
                    proc = subprocess.Popen(
                        [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt",
                         "rgb24", "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-pix_fmt",
                         "yuv420p", "-vcodec", "libx264", str(tmp)], stdin=subprocess.PIPE)
                    stdin = proc.stdin
                    assert stdin is not None  # stdin=PIPE
                stdin.write(np.ascontiguousarray(f[:h, :w]).tobytes())
                n += 1
        except KeyboardInterrupt:
            stopped = True
        finally:
            if proc is not None:
                if proc.stdin is not None:  # always (stdin=PIPE)
                    proc.stdin.close()
                if proc.wait() != 0 and stopped:  # ffmpeg had the Ctrl-C too
                    raise Interrupted(0, f"interrupted after {n} frames; ffmpeg stopped "
                                      "too, nothing written")
                if proc.returncode != 0:
                    raise StewartDnnError(f"{path}: ffmpeg failed (exit {proc.returncode})")
        if n == 0:  # nothing to keep: the temporary file goes
            raise Interrupted(0, "interrupted before the first frame; nothing written")
    return n, stopped


def check_output(path: str | Path) -> str | None:
    """Check that ``path`` can be written (.gif, or .mp4 with ffmpeg); return ffmpeg's path
    for an .mp4 (None for a .gif)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"{path}: expected a .gif or .mp4 file name")
    if suffix == ".gif":
        return None
    exe = _ffmpeg()
    if exe is None:
        raise StewartDnnError(f"{path}: writing .mp4 needs ffmpeg, which was not found on "
                              "the PATH; write a .gif instead")
    return exe


def animate(run, path: str | Path, *, renderer: str = "matplotlib", fps: float = 20.0,
            every: int | None = None, dpi: float = 72.0, size: tuple[int, int] = (640, 480)
            ) -> int:
    """Write an animation of ``run`` (a Result or a saved run directory) to ``path``.

    ``.gif`` always; ``.mp4`` when ffmpeg is found. ``renderer``: ``"matplotlib"`` or
    ``"mujoco"`` (offscreen EGL/OSMesa). ``every``: samples per frame (default: real time at
    ``fps``). ``dpi`` sizes the matplotlib frames, ``size`` (width, height) the MuJoCo ones.
    Returns the number of frames written. The file appears complete or not at all
    (:mod:`stewart_dnn.outputs`); on Ctrl-C the frames rendered so far are written and
    :class:`~stewart_dnn.errors.Interrupted` is raised with their number as its ``result``.
    """
    if renderer not in RENDERERS:
        raise ValueError(f"renderer: expected one of {', '.join(RENDERERS)}, got {renderer!r}")
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps: expected a positive number, got {fps!r}")
    if every is not None and (isinstance(every, bool) or not isinstance(every, int)
                              or every < 1):
        raise ValueError(f"every: expected a positive integer, got {every!r}")
    path = Path(path)
    exe = check_output(path)
    data = run if isinstance(run, RunData) else (
        load_run(run) if isinstance(run, (str, Path)) else _from_result(run))
    t = data.series["t"]
    idx = frame_indices(len(t), every or _default_every(t, fps))
    if renderer == "mujoco":
        frames = _mujoco_frames(data, idx, int(size[0]), int(size[1]))
    else:
        frames = _matplotlib_frames(data, idx, dpi)
    path.parent.mkdir(parents=True, exist_ok=True)
    n, stopped = (_write_gif(frames, path, fps, len(idx)) if exe is None
                  else _write_mp4(frames, path, fps, exe))
    if stopped:
        raise Interrupted(n, f"interrupted after {n} of {len(idx)} frames"
                          + (f"; wrote {path} with them" if n else "; nothing written"))
    return n
