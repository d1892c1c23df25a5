"""``stewart-dnn ik`` and ``fk``: the actuator coordinates of a pose, and the pose of six
actuator coordinates (:mod:`stewart_dnn.kinematics`). Both print one JSON object (their
result is a handful of numbers a script reads); ``--json`` is accepted for symmetry with the
other commands and changes nothing."""

from __future__ import annotations

import argparse
from typing import Any

from .common import coordinate, geometry_arg, length, path_arg, print_json

_GEOMETRY_HELP = ("geometry file (.toml/.json, prismatic or rotary) or a preset "
                  "(paper, hobby); default: the paper's")
_JSON_HELP = "print one JSON object (the default output: accepted for symmetry)"


def add_parsers(sub: Any) -> None:
    ik = sub.add_parser("ik", help="leg lengths and Jacobian condition at a pose")
    ik.add_argument("--geometry", type=path_arg, help=_GEOMETRY_HELP)
    ik.add_argument("--position", type=coordinate, nargs=3, metavar=("X", "Y", "Z"),
                    help="platform position, m (default: the geometry's home position)")
    ik.add_argument("--euler-deg", type=coordinate, nargs=3, default=[0.0, 0.0, 0.0],
                    metavar=("TX", "TY", "TZ"), help="paper Euler angles (eq 8), degrees")
    ik.add_argument("--json", action="store_true", help=_JSON_HELP)
    ik.set_defaults(func=_ik)

    fk = sub.add_parser("fk", help="the pose for six leg lengths (Newton from the home pose)")
    fk.add_argument("lengths", type=length, nargs="*", metavar="R",
                    help="six leg lengths, m (a prismatic geometry)")
    fk.add_argument("--servo-deg", type=coordinate, nargs=6, metavar="Q",
                    help="six servo angles, degrees (a rotary geometry, instead of R)")
    fk.add_argument("--geometry", type=path_arg, help=_GEOMETRY_HELP)
    fk.add_argument("--json", action="store_true", help=_JSON_HELP)
    fk.set_defaults(func=_fk)


def _ik(args: argparse.Namespace) -> int:
    import numpy as np

    from ..geometry import SINGULAR_COND
    from ..kinematics import actuator_coordinates, crank_margins, jacobian
    from ..pose import Pose

    g = geometry_arg(args.geometry)
    position = g.home().position if args.position is None else args.position
    pose = Pose.from_euler(args.euler_deg, position=position, degrees=True)
    cond = float(np.linalg.cond(jacobian(g, pose)))
    q = actuator_coordinates(g, pose)
    out = {
        "geometry": g.name,
        "position_m": pose.position.tolist(),
        "euler_paper_deg": list(args.euler_deg),
    }
    if g.is_rotary:  # servo angles (docs/rotary.md), degrees as every file gives them
        out["servo_angles_deg"] = np.degrees(q).tolist()
        out["crank_margins"] = crank_margins(g, pose).tolist()
    else:
        out["leg_lengths_m"] = q.tolist()
    out.update(_range_report(g, q))
    # null when the Jacobian is exactly singular (an infinite condition number)
    out["jacobian_condition"] = cond
    out["singular"] = not (np.isfinite(cond) and cond <= SINGULAR_COND)
    print_json(out, indent=2)
    return 0


def _fk(args: argparse.Namespace) -> int:
    import numpy as np

    from ..kinematics import forward_kinematics

    g = geometry_arg(args.geometry)
    # a rotary geometry's actuator coordinates are servo angles, given in degrees
    if g.is_rotary:
        if args.servo_deg is None or args.lengths:
            raise ValueError("--servo-deg: a rotary geometry takes six servo angles "
                             "(--servo-deg Q Q Q Q Q Q, degrees), not leg lengths")
        given = list(args.servo_deg)
        q = np.radians(given)
    else:
        if args.servo_deg is not None:
            raise ValueError("--servo-deg: only for a rotary geometry (this one has legs: "
                             "give six leg lengths R)")
        if len(args.lengths) != 6:
            raise ValueError(f"R: expected six leg lengths (m), got {len(args.lengths)}")
        given = list(args.lengths)
        q = np.array(given)
    res = forward_kinematics(g, q, full_output=True)
    out = {
        "geometry": g.name,
        ("servo_angles_deg" if g.is_rotary else "leg_lengths_m"): given,
        "position_m": res.pose.position.tolist(),
        "euler_paper_deg": np.rad2deg(res.pose.euler()).tolist(),
        "rotation": res.pose.rotation.tolist(),
        "residual_m": res.residual,
        "iterations": res.iterations,
        **_range_report(g, q),
    }
    print_json(out, indent=2)
    return 0


def _range_report(g: Any, q: Any) -> dict[str, Any]:
    """Whether the actuator coordinates ``q`` lie in the geometry's range (the stroke, m,
    or the servo angle range, degrees in the output), and which legs do not."""
    import numpy as np

    rng = g.actuator_range
    if rng is None:
        return {"within_range": True, "outside_range": []}
    lo, hi = rng
    q = np.asarray(q, dtype=float)
    outside = [int(i) for i in np.flatnonzero((q < lo) | (q > hi))]
    key = "angle_limits_deg" if g.is_rotary else "stroke_m"
    shown = [float(np.degrees(lo)), float(np.degrees(hi))] if g.is_rotary else [lo, hi]
    return {"within_range": not outside, "outside_range": outside, key: shown}
