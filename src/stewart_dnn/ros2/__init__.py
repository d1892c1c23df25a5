"""The supervised controller on ROS 2 (``stewart-dnn ros2``, the 'ros' extra;
``docs/ros2.md``): :class:`~stewart_dnn.ros2.node.StewartNode` over a
:class:`~stewart_dnn.supervisor.Supervisor`.

Importing this package imports nothing (numpy, rclpy) until a name is
used: :func:`run_node` and the node's module import it
when they run; :class:`NodeSettings`, :class:`RigSetup` and the message readers
(:mod:`.messages`) need none.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .run import run_node
    from .setup import NodeSettings, RigSetup

__all__ = ["NodeSettings", "RigSetup", "run_node"]


def __getattr__(name: str) -> Any:
    if name == "run_node":
        from .run import run_node

        return run_node
    if name in ("NodeSettings", "RigSetup"):
        from . import setup

        return getattr(setup, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
