"""``stewart-dnn ros2``: the supervised controller as a ROS 2 node (:mod:`stewart_dnn.ros2`;
the 'ros' extra, imported by this command only, when it runs)."""

from __future__ import annotations

import argparse
from typing import Any

from ..scenarios import SHIPPED_SCENARIOS
from .common import count, path_arg, positive


def namespace_arg(text: str) -> str:
    """An argparse type: a ROS 2 namespace (``/`` and ``[A-Za-z0-9_]`` tokens, none starting
    with a digit), checked here so that a bad one is a usage error, not a traceback of rcl."""
    from ..ros2.names import check_namespace  # the standard library only

    try:
        return check_namespace(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def remap_arg(text: str) -> str:
    """An argparse type: ``FROM:=TO``, both sides non-empty (rcl checks the names)."""
    src, sep, dst = text.partition(":=")
    if not (sep and src.strip() and dst.strip()):
        raise argparse.ArgumentTypeError(f"expected FROM:=TO, got {text!r}")
    return text


def add_parsers(sub: Any) -> None:
    ros = sub.add_parser(
        "ros2", help="the supervised controller as a ROS 2 node: targets and joint states in, "
        "actuator velocities out, /diagnostics (the 'ros' extra; docs/ros2.md)")
    ros.add_argument("source", type=path_arg, metavar="SCENARIO_OR_GEOMETRY",
                     help=" | ".join(SHIPPED_SCENARIOS) + " (shipped scenarios) | "
                     "path/to/scenario.toml | paper | hobby (geometry presets) | "
                     "path/to/geometry.toml (the rig held at its home pose)")
    ros.add_argument("--rate", type=positive, metavar="HZ",
                     help="control rate (default: the scenario's; a geometry: 1000)")
    ros.add_argument("--follow", action="store_true",
                     help="run the scenario's path, from wherever the rig is (default: hold "
                     "the pose it starts at until a target arrives)")
    add_node_options(ros)
    ros.set_defaults(func=_ros2)


#: the defaults of :func:`add_node_options` (``cue`` refuses any other value without --ros2)
NODE_DEFAULTS: dict[str, Any] = {"namespace": "/stewart", "fake_hardware": None,
                                 "frame": "base", "state_timeout": 0.02,
                                 "acceleration": None, "remap": None, "domain_id": None}


def add_node_options(parser: Any) -> None:
    """The node's options beside its source, rate and ``--follow`` (``ros2``'s, and ``cue
    --ros2``'s: one list, read back by :func:`run_from_args`)."""
    parser.add_argument("--namespace", type=namespace_arg,
                        help="namespace of the topics target_pose, joint_states, commands, "
                        "pose (default /stewart)")
    parser.add_argument("--fake-hardware", choices=["kinematic", "mujoco"],
                        help="run this plant inside the node and publish joint_states from "
                        "it (for trying the node with no rig)")
    parser.add_argument("--frame", metavar="FRAME_ID",
                        help="frame_id of the base frame: every target must be in it, every "
                        "pose is published in it (default base)")
    parser.add_argument("--state-timeout", type=positive, metavar="SECONDS",
                        help="no joint state for this long: zero commands, status stale "
                        "(default 0.02)")
    parser.add_argument("--acceleration", type=positive, metavar="A_MAX",
                        help="actuator acceleration limit |τ_k − τ_k−1| ≤ A_MAX·Δt (m/s² or "
                        "rad/s²; default none; the parameter acceleration changes it)")
    parser.add_argument("--remap", type=remap_arg, action="append", metavar="FROM:=TO",
                        help="rename a topic (rcl's remapping, e.g. commands:=/forward_"
                        "velocity_controller/commands for ros2_control; repeatable)")
    parser.add_argument("--domain-id", type=count(0, 232), metavar="ID",
                        help="ROS_DOMAIN_ID (default: the environment's)")
    parser.set_defaults(**NODE_DEFAULTS)


def node_settings(args: argparse.Namespace, rate: float | None, follow: bool) -> Any:
    """The :class:`~stewart_dnn.ros2.NodeSettings` of the options of
    :func:`add_node_options`, each checked (no rclpy, no numpy)."""
    from ..ros2 import NodeSettings

    return NodeSettings(namespace=args.namespace, rate=rate, fake_hardware=args.fake_hardware,
                        follow=follow, frame=args.frame, state_timeout=args.state_timeout,
                        acceleration=args.acceleration)


def run_from_args(args: argparse.Namespace, source: Any, settings: Any) -> int:
    """:func:`~stewart_dnn.ros2.run_node` of ``source`` (a scenario's name or file, a
    geometry, or a built :class:`~stewart_dnn.scenario.Scenario`) with ``settings``
    (:func:`node_settings`) and the rest of :func:`add_node_options`; rclpy imported here,
    when it runs."""
    from ..ros2 import run_node

    ros_args = [a for remap in args.remap or () for a in ("-r", remap)]
    return run_node(source, settings, domain_id=args.domain_id, ros_args=ros_args)


def _ros2(args: argparse.Namespace) -> int:
    return run_from_args(args, args.source, node_settings(args, args.rate, args.follow))
