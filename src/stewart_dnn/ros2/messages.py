"""The node's messages read and written as plain values, every field checked
(``docs/ros2.md``): what a malformed message is, and why, without rclpy (a message is read
through its attributes, so these run on anything shaped like one).

A reader returns ``(value, "")`` or ``(None, reason)``: the node counts and drops a message
with a reason, and never raises on one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .names import LEG_NAMES

__all__ = ["read_target", "read_joint_positions", "quaternion_xyzw", "rotation_of",
           "QUATERNION_TOL"]

#: how far from 1 a target's quaternion norm may be (it is normalised then): a publisher's
#: round-off, not a zero or garbage quaternion
QUATERNION_TOL = 1e-3


def rotation_of(q: np.ndarray) -> np.ndarray:
    """The rotation matrix of the unit quaternion ``q = (x, y, z, w)`` (ROS order)."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def quaternion_xyzw(R: np.ndarray) -> np.ndarray:
    """The unit quaternion ``(x, y, z, w)`` of the rotation matrix ``R`` (Shepperd's method:
    the largest of the four diagonal combinations, for accuracy near every angle)."""
    t = np.trace(R)
    d = (t, R[0, 0], R[1, 1], R[2, 2])
    k = int(np.argmax(d))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4)
    elif k == 1:
        s = 2.0 * math.sqrt(max(1.0 + R[0, 0] - R[1, 1] - R[2, 2], 0.0))
        q = (s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s)
    elif k == 2:
        s = 2.0 * math.sqrt(max(1.0 - R[0, 0] + R[1, 1] - R[2, 2], 0.0))
        q = ((R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s)
    else:
        s = 2.0 * math.sqrt(max(1.0 - R[0, 0] - R[1, 1] + R[2, 2], 0.0))
        q = ((R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4, (R[1, 0] - R[0, 1]) / s)
    out = np.array(q, dtype=np.float64)
    return out if out[3] >= 0 else -out


def _floats(values: Sequence[Any]) -> np.ndarray | None:
    try:
        return np.array([float(v) for v in values], dtype=np.float64)
    except (TypeError, ValueError):
        return None


def read_target(msg: Any, frame: str) -> tuple[tuple[np.ndarray, np.ndarray] | None, str]:
    """A ``geometry_msgs/PoseStamped`` target as ``(position (3,), rotation (3, 3))`` in the
    base frame ``frame``, or why not: another frame, a value not finite, a quaternion whose
    norm is not 1 (within :data:`QUATERNION_TOL`)."""
    try:
        frame_id = msg.header.frame_id
        p, o = msg.pose.position, msg.pose.orientation
        position = _floats((p.x, p.y, p.z))
        q = _floats((o.x, o.y, o.z, o.w))
    except AttributeError as exc:
        return None, f"not a PoseStamped ({exc})"
    if frame_id != frame:
        return None, f"frame_id {frame_id!r} is not the base frame {frame!r}"
    if position is None or not np.all(np.isfinite(position)):
        return None, f"position {position} is not finite"
    if q is None or not np.all(np.isfinite(q)):
        return None, f"orientation {q} is not finite"
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > QUATERNION_TOL:
        return None, f"orientation quaternion has norm {norm:.6g}, not 1"
    return (position, rotation_of(q / norm)), ""


def read_joint_positions(msg: Any) -> tuple[np.ndarray | None, str]:
    """The six actuator positions (m or rad, in ``leg_0..leg_5`` order) of a
    ``sensor_msgs/JointState``, or why not: a leg missing or named twice, ``position`` not
    as long as ``name``, a leg's position not finite. Other joints are ignored."""
    try:
        names = list(msg.name)
        values = _floats(msg.position)
    except (AttributeError, TypeError) as exc:
        return None, f"not a JointState ({exc})"
    if values is None:
        return None, "position holds values that are not numbers"
    if len(values) != len(names):
        return None, f"{len(names)} names but {len(values)} positions"
    index = {}
    for i, name in enumerate(names):
        if name in LEG_NAMES:
            if name in index:
                return None, f"joint {name!r} named twice"
            index[name] = i
    missing = [n for n in LEG_NAMES if n not in index]
    if missing:
        return None, f"joint{'s' if len(missing) > 1 else ''} {', '.join(missing)} missing"
    r = values[[index[n] for n in LEG_NAMES]]
    if not np.all(np.isfinite(r)):
        return None, f"positions {r.tolist()} are not all finite"
    return r, ""
