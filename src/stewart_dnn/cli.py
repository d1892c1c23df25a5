"""The ``stewart-dnn`` command line."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from . import __version__


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _cmd_ik(args: argparse.Namespace) -> int:
    from .geometry import Geometry
    from .kinematics import jacobian, leg_lengths
    from .pose import Pose

    g = Geometry.load(args.geometry) if args.geometry else Geometry.paper()
    pose = Pose.from_euler(args.position, args.euler_deg, degrees=True)
    out = {
        "geometry": g.name,
        "position_m": pose.position.tolist(),
        "euler_paper_deg": list(args.euler_deg),
        "leg_lengths_m": leg_lengths(g, pose).tolist(),
        "jacobian_condition": float(np.linalg.cond(jacobian(g, pose))),
    }
    print(json.dumps(out, indent=2))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="stewart-dnn",
        description="Kinematic redundancy resolution for Stewart platforms "
        "(dual dynamic neural network, eq 33 of the paper).",
    )
    parser.add_argument("--version", action="version", version=f"stewart-dnn {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    ik = sub.add_parser("ik", help="leg lengths and Jacobian condition at a pose")
    ik.add_argument("--geometry", help="geometry file (.toml/.json); default: the paper's")
    ik.add_argument("--position", type=float, nargs=3, default=[0.0, 0.0, 1.0],
                    metavar=("X", "Y", "Z"), help="platform position, m (default 0 0 1)")
    ik.add_argument("--euler-deg", type=float, nargs=3, default=[0.0, 0.0, 0.0],
                    metavar=("TX", "TY", "TZ"), help="paper Euler angles (eq 8), degrees")
    ik.set_defaults(func=_cmd_ik)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    from .kinematics import KinematicsError

    try:
        return int(args.func(args))
    except (ValueError, KinematicsError, OSError) as exc:
        print(f"stewart-dnn: error: {exc}".splitlines()[0], file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
