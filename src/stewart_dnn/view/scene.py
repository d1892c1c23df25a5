"""The platform drawn in a viser scene: shared by ``stewart-dnn view`` and ``live``.

Base ring and plate, six legs coloured by ``|τ_i| / η`` on a fixed scale (green idle →
yellow → red at the bound, the scale of :mod:`stewart_dnn.animate`), the moving platform
(a plate with its frame), the end-effector (tool) point and, for a pointing task, its tool
axis, the desired path and the path travelled. Every drawn leg goes through
:func:`leg_segments`: a prismatic leg is one strut, base joint to platform joint; a rotary
(6-RSS) leg is its crank, shaft point ``s_i`` to crank tip ``c_i(θ_i)``, then its rod, crank
tip to platform joint (``docs/rotary.md``), both coloured by ``|θ̇_i| / ω_max`` (the
scenario's η is then ω_max).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..animate import closed_outline, speed_colours
from ..geometry import Geometry
from ..kinematics import actuator_coordinates, leg_vectors
from ..pose import Pose

__all__ = ["leg_endpoints", "leg_segments", "tool_of", "quaternion_wxyz", "PlatformScene",
           "SCALE_NOTE"]

#: What the leg colours mean (the page says it in words).
SCALE_NOTE = "legs: |τ|/η, green 0 → yellow 0.5 → red 1 (at the bound)"

# viser draws at most this many segments of a path (a 20-s run at 1 kHz: every 10th sample)
_MAX_PATH_SEGMENTS = 2000


def leg_endpoints(geometry: Geometry, position: np.ndarray, rotation: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The ends of every leg at a pose: base joints ``a_i`` and platform joints
    ``a_i + d_i = p + R b'_i`` (eq 10), each (6, 3)."""
    a = np.asarray(geometry.base_points, dtype=np.float64)
    d = leg_vectors(geometry, Pose._trusted(np.ascontiguousarray(position, dtype=np.float64),
                                            np.ascontiguousarray(rotation, dtype=np.float64)))
    return a, a + d


def leg_segments(geometry: Geometry, position: np.ndarray, rotation: np.ndarray,
                 q: np.ndarray | None = None) -> np.ndarray:
    """Every drawn segment of the legs at a pose, (6, 2, 3) for prismatic legs (base joint
    → platform joint, :func:`leg_endpoints`) and (12, 2, 3) for a rotary geometry: the six
    cranks ``s_i → c_i(θ_i)``, then the six rods ``c_i(θ_i) → p + R b'_i``
    (:meth:`~stewart_dnn.actuation.Rotary.crank_tips`). ``q``: the servo angles θ (6,), as a
    run's series ``r`` holds them; by default the inverse kinematics of the pose
    (:func:`~stewart_dnn.kinematics.actuator_coordinates`, the actuation's branch)."""
    a, b = leg_endpoints(geometry, position, rotation)
    act = geometry.actuation
    if not geometry.is_rotary:
        return np.stack([a, b], axis=1)
    if q is None:
        q = actuator_coordinates(geometry, Pose._trusted(
            np.ascontiguousarray(position, dtype=np.float64),
            np.ascontiguousarray(rotation, dtype=np.float64)))
    tips = act.crank_tips(q)  # type: ignore[union-attr]
    return np.concatenate([np.stack([a, tips], axis=1), np.stack([tips, b], axis=1)])


def tool_of(tasks: object) -> tuple[np.ndarray, np.ndarray | None] | None:
    """The tool of a task stack: ``(e', a')`` (platform frame) of its first pointing task,
    ``(e', None)`` of its first other point task on a path (pose, position), ``None``
    when it has none."""
    for task in tasks if isinstance(tasks, (list, tuple)) else ():
        if task.tool_point is not None:  # the first point task; a pointing task's one axis
            axes = task.tool_axes
            return (np.array(task.tool_point),
                    np.array(axes[0]) if axes is not None and len(axes) == 1 else None)
    return None


def quaternion_wxyz(rotation: np.ndarray) -> np.ndarray:
    """A rotation matrix as viser's quaternion ``(w, x, y, z)``."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(np.asarray(rotation, dtype=np.float64)).as_quat()
    return np.array([w, x, y, z])


def _plate(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A flat triangle fan over the distinct points ordered round their centroid."""
    ring = closed_outline(points)[:-1]
    verts = np.vstack([ring.mean(axis=0), ring])
    n = len(ring)
    faces = np.array([[0, 1 + i, 1 + (i + 1) % n] for i in range(n)], dtype=np.uint32)
    return verts.astype(np.float32), faces


def _polyline(points: np.ndarray) -> np.ndarray:
    """Consecutive points as (n - 1, 2, 3) segments, thinned to ``_MAX_PATH_SEGMENTS``."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) > _MAX_PATH_SEGMENTS + 1:
        idx = np.unique(np.linspace(0, len(pts) - 1, _MAX_PATH_SEGMENTS + 1).round().astype(int))
        pts = pts[idx]
    if len(pts) < 2:
        pts = np.vstack([pts, pts])
    return np.stack([pts[:-1], pts[1:]], axis=1)


def _colours(tau: np.ndarray, eta: float, segments: int = 6) -> np.ndarray:
    """Per-leg RGB (0..255) for ``segments`` segments (segments, 2, 3): leg ``i``'s colour
    on segments ``i``, ``i + 6``, … (a crank and its rod)."""
    rgb = (np.asarray(speed_colours(np.asarray(tau), eta))[:, :3] * 255).astype(np.uint8)
    return np.repeat(np.tile(rgb, (segments // 6, 1))[:, None, :], 2, axis=1)


class PlatformScene:
    """The drawn platform; :meth:`show` poses it (called from the page's thread)."""

    def __init__(self, server: Any, geometry: Geometry, eta: float,
                 desired: np.ndarray | None = None, offset: np.ndarray | None = None,
                 axis: np.ndarray | None = None) -> None:
        self.server, self.geometry, self.eta = server, geometry, float(eta)
        scene = server.scene
        scene.set_up_direction("+z")
        # No environment map and no shadows: without a GPU (a browser drawing WebGL in
        # software) they take most of the time to the first frame (docs/view.md)
        scene.configure_environment_map(hdri=None)
        scene.configure_default_lights(True, cast_shadow=False)
        scene.add_light_ambient("/light/ambient", intensity=1.0)
        size = float(geometry.size)
        self._thick = 0.012 * size
        a = np.asarray(geometry.base_points)
        verts, faces = _plate(a)
        scene.add_mesh_simple("/base/plate", verts, faces, color=(150, 150, 160), opacity=0.6,
                              side="double")
        scene.add_line_segments("/base/ring", _polyline(closed_outline(a)), (70, 70, 80),
                                thickness=self._thick)
        home = geometry.home()
        segs = leg_segments(geometry, home.position, home.rotation)
        self.segments = segs  # what is drawn now: (6 or 12, 2, 3)
        self.legs = scene.add_line_segments("/legs", segs.astype(np.float32),
                                            _colours(np.zeros(6), self.eta, len(segs)),
                                            thickness=2.0 * self._thick)
        pverts, pfaces = _plate(np.asarray(geometry.platform_points))
        self.platform = scene.add_frame("/platform", show_axes=True, axes_length=0.35 * size,
                                        axes_radius=0.15 * self._thick,
                                        position=home.position,
                                        wxyz=quaternion_wxyz(home.rotation))
        scene.add_mesh_simple("/platform/plate", pverts, pfaces, color=(60, 120, 220),
                              opacity=0.85, side="double")
        tool = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
        scene.add_icosphere("/platform/tool", radius=1.5 * self._thick, color=(20, 20, 20),
                            position=tuple(tool))
        self.tool = tool
        self.axis = None  # the tool axis (platform frame): from the tool point, 0.4 × size
        if axis is not None:
            u = np.asarray(axis, dtype=np.float64)
            self.axis = np.stack([tool, tool + 0.4 * size * u / np.linalg.norm(u)])
            scene.add_line_segments("/platform/tool_axis", self.axis[None].astype(np.float32),
                                    (20, 20, 20), thickness=1.0 * self._thick)
        self.desired = None
        if desired is not None:
            self.desired = scene.add_line_segments("/path/desired", _polyline(desired),
                                                   (220, 40, 40), thickness=0.5 * self._thick)
        self.trail = scene.add_line_segments("/path/travelled", _polyline(home.position[None]),
                                             (30, 60, 200), thickness=1.0 * self._thick)
        lo = np.minimum(a.min(axis=0), home.position)
        hi = np.maximum(a.max(axis=0), home.position)
        self.centre = 0.5 * (lo + hi)
        # Seen from the front right, above; the page's panel covers the right of the canvas,
        # so the camera looks at a point right of the platform, which is drawn left of centre.
        view = np.array([1.3, -2.0, 1.5])
        right = np.cross(-view, [0.0, 0.0, 1.0])
        shift = 0.45 * size * right / np.linalg.norm(right)
        cam = server.initial_camera
        cam.look_at = tuple(self.centre + shift)
        cam.position = tuple(self.centre + shift + size * view)
        cam.up = (0.0, 0.0, 1.0)

    def show(self, position: np.ndarray, rotation: np.ndarray, tau: np.ndarray,
             trail: np.ndarray | None = None, q: np.ndarray | None = None) -> np.ndarray:
        """Pose the platform, colour the legs by ``|τ|/η``, draw the trail (the points
        travelled so far); ``q``: a rotary rig's servo angles (default: from the pose, see
        :func:`leg_segments`). Returns the platform joints drawn (6, 3)."""
        segs = leg_segments(self.geometry, position, rotation, q)
        self.segments = segs
        b = segs[-6:, 1]
        with self.server.atomic():
            self.legs.points = segs.astype(np.float32)
            self.legs.colors = _colours(tau, self.eta, len(segs))
            self.platform.position = tuple(np.asarray(position, dtype=np.float64))
            self.platform.wxyz = tuple(quaternion_wxyz(rotation))
            if trail is not None:
                self.trail.points = _polyline(trail).astype(np.float32)
        return b
