"""ROS 2 names the node is given on its command line, checked before rclpy is imported (the
standard library only): a bad one is a usage error, not a traceback of rcl."""

from __future__ import annotations

import re

__all__ = ["check_namespace", "check_frame", "LEG_NAMES"]

#: the joint names of the six actuators in ``joint_states`` (any order)
LEG_NAMES = tuple(f"leg_{i}" for i in range(6))

_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def check_namespace(text: str) -> str:
    """``text`` as an absolute ROS 2 namespace (``stewart`` → ``/stewart``; ``/`` the root):
    ``/``-separated tokens of letters, digits and ``_``, none starting with a digit."""
    ns = text if text.startswith("/") else "/" + text
    if ns == "/":
        return ns
    tokens = ns[1:].split("/")
    bad = next((t for t in tokens if not _TOKEN.match(t)), None)
    if bad is not None:
        raise ValueError(f"expected a namespace of /-separated names of letters, digits and _ "
                         f"(none starting with a digit), got {text!r}")
    return ns


def check_frame(text: str) -> str:
    """A ``frame_id``: not empty, no white space."""
    if not text or any(c.isspace() for c in text):
        raise ValueError(f"frame: expected a frame_id without spaces, got {text!r}")
    return text
