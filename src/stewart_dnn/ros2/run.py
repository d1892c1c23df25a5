"""``stewart-dnn ros2``'s loop: the node spun until SIGINT or SIGTERM, then a zero command and
a clean exit (code 0)."""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .setup import NodeSettings, RigSetup

__all__ = ["run_node", "spin", "new_executor"]

# An executor's wait is given a timeout: spun with none (``Executor.spin()``), a node here was
# never discovered by another process (its DDS participant stayed silent), at any tick rate.
_WAIT_S = 0.1
_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def run_node(source: str | Path | Any, settings: NodeSettings, domain_id: int | None = None,
             ros_args: list[str] | None = None) -> int:
    """Run the node of ``source`` (a scenario, its name or file, or a geometry:
    :meth:`RigSetup.of`) until SIGINT or SIGTERM; exit code 0. ``ros_args``: rcl's own
    arguments (``["-r", "commands:=/x/commands"]``, a remapping), ``domain_id`` the ROS domain
    (default: the environment's ``ROS_DOMAIN_ID``)."""
    rig = RigSetup.of(source, settings)  # every setting checked before rclpy starts
    import rclpy

    from .node import StewartNode, init_context

    init_context(["--ros-args", *ros_args] if ros_args else None, domain_id)
    node = None
    executor = new_executor()
    stop = threading.Event()

    def stopped() -> None:
        stop.set()
        executor.wake()

    with _stopped_by_signals(stopped):
        try:
            node = StewartNode(rig, settings)
            executor.add_node(node)
            node.get_logger().info(f"running {rig.scenario.name} at {rig.scenario.rate:g} Hz "
                                   f"in {settings.namespace}")
            spin(executor, stop, rclpy.get_default_context())
        finally:
            if node is not None:
                node.stop()
            executor.shutdown()
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    return 0


def new_executor() -> Any:
    """rclpy's events executor where it has one (its wait and dispatch in C++: a 1 kHz timer
    keeps its period there, where the single-threaded executor's Python wait set, rebuilt
    every spin, falls behind), else the single-threaded executor. Either runs every callback
    in the thread that spins it."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()
    return EventsExecutor()


def spin(executor: Any, stop: threading.Event, context: Any) -> None:
    """``executor`` spun until ``stop`` is set or ``context`` shuts down, each wait at most
    ``_WAIT_S``."""
    while context.ok() and not stop.is_set():
        executor.spin_once(timeout_sec=_WAIT_S)


class _stopped_by_signals:
    """SIGINT and SIGTERM call ``stop`` (a flag the loop reads between two callbacks) instead
    of raising where the signal lands, which may be inside rclpy's own bookkeeping; the
    handlers before are restored on exit. Outside the main thread, nothing is changed."""

    def __init__(self, stop: Callable[[], object]) -> None:
        self._stop = stop
        self._before: dict[int, Any] = {}

    def __enter__(self) -> None:
        if threading.current_thread() is threading.main_thread():
            for sig in _STOP_SIGNALS:
                self._before[sig] = signal.signal(sig, lambda signum, frame: self._stop())

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._before.items():
            signal.signal(sig, handler)
