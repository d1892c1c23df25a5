"""``stewart-dnn geometry``: write a geometry file (``.toml`` or ``.json``) from a preset or
from the parameters of :meth:`~stewart_dnn.geometry.Geometry.symmetric` (a prismatic 6-6
hexapod) or :meth:`~stewart_dnn.geometry.Geometry.rotary_symmetric` (a 6-RSS servo rig),
checked as :meth:`~stewart_dnn.geometry.Geometry.load` checks a file, before it is written.
"""

from __future__ import annotations

import argparse
from typing import Any

from .common import coordinate, length, path_arg, print_json

KINDS = ("paper", "hobby", "symmetric", "rotary-symmetric")
# Each layout's own options (argparse dest names); the shared ones are in both.
_SHARED = ("base_radius", "platform_radius", "base_spread_deg", "platform_spread_deg",
           "home_height")
_OWN = {"symmetric": ("stroke",),
        "rotary-symmetric": ("crank_length", "rod_length", "angle_range_deg", "branch")}
_REQUIRED = {"symmetric": _SHARED[:4],
             "rotary-symmetric": (*_SHARED[:4], "crank_length", "rod_length")}


def add_parsers(sub: Any) -> None:
    geo = sub.add_parser("geometry", help="write a geometry file from a preset or a "
                         "symmetric layout's parameters")
    geo.add_argument("kind", choices=KINDS,
                     help="paper, hobby (the presets), symmetric (a prismatic 6-6 hexapod, "
                     "Geometry.symmetric) or rotary-symmetric (a 6-RSS servo rig, "
                     "Geometry.rotary_symmetric)")
    geo.add_argument("-o", "--output", type=path_arg, required=True, metavar="FILE",
                     help="the geometry file to write, .toml or .json")
    geo.add_argument("--overwrite", action="store_true", help="replace an existing FILE")
    geo.add_argument("--name", help="the geometry's name (default: the kind's)")
    geo.add_argument("--base-radius", type=length, metavar="R",
                     help="radius of the base attachment (servo shaft) circle, m")
    geo.add_argument("--platform-radius", type=length, metavar="R",
                     help="radius of the platform attachment circle, m")
    geo.add_argument("--base-spread-deg", type=coordinate, metavar="DEG",
                     help="angle between the two base points (servos) of a pair, [0, 120)")
    geo.add_argument("--platform-spread-deg", type=coordinate, metavar="DEG",
                     help="angle between the two platform points of a pair, [0, 120)")
    geo.add_argument("--home-height", type=length, metavar="H",
                     help="home height, m (default: mid-stroke, the horns at mid-range, or "
                     "the base radius without a stroke)")
    geo.add_argument("--stroke", type=length, nargs=2, metavar=("RMIN", "RMAX"),
                     help="symmetric: the legs' length range, m")
    geo.add_argument("--crank-length", type=length, metavar="H",
                     help="rotary-symmetric: the servo horn's length, m")
    geo.add_argument("--rod-length", type=length, metavar="D",
                     help="rotary-symmetric: the rod's length, m")
    geo.add_argument("--angle-range-deg", type=coordinate, nargs=2, metavar=("MIN", "MAX"),
                     help="rotary-symmetric: every servo's range, degrees (default -60 60)")
    geo.add_argument("--branch", type=float, choices=[1.0, -1.0],
                     help="rotary-symmetric: the inverse kinematics' crank branch σ, +1 (the "
                     "rod above the crank, default) or -1")
    geo.add_argument("--json", action="store_true",
                     help="print one JSON object: the file written and the geometry")
    geo.set_defaults(func=_geometry)


def _flag(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def _check_options(args: argparse.Namespace) -> dict[str, Any]:
    """The layout's parameters given; an option another kind takes, or a missing required
    one, is an error naming it."""
    own = (*_SHARED, *_OWN[args.kind]) if args.kind in _OWN else ()
    for dest in (*_SHARED, *_OWN["symmetric"], *_OWN["rotary-symmetric"]):
        if getattr(args, dest) is not None and dest not in own:
            what = "a preset takes no parameters" if args.kind in ("paper", "hobby") else \
                f"not a parameter of {args.kind}"
            raise ValueError(f"{_flag(dest)}: {what}")
    for dest in _REQUIRED.get(args.kind, ()):
        if getattr(args, dest) is None:
            raise ValueError(f"{_flag(dest)}: required for {args.kind}")
    return {dest: getattr(args, dest) for dest in own if getattr(args, dest) is not None}


def _build(args: argparse.Namespace) -> Any:
    from ..geometry import Geometry

    params = _check_options(args)
    if args.kind in ("paper", "hobby"):
        g = Geometry.preset(args.kind)
        return g if args.name is None else Geometry.from_dict({**g.to_dict(), "name": args.name})
    name = args.name if args.name is not None else args.kind.replace("-", " ")
    if args.kind == "symmetric":
        if "stroke" in params:
            params["stroke"] = tuple(params["stroke"])
        return Geometry.symmetric(**params, name=name)
    if "angle_range_deg" in params:
        params["angle_range_deg"] = tuple(params["angle_range_deg"])
    return Geometry.rotary_symmetric(**params, name=name)


def _geometry(args: argparse.Namespace) -> int:
    from ..geometry import Geometry
    from ..outputs import check_output_file, write_text

    path = check_output_file(args.output, "--output", overwrite=args.overwrite)
    if path.suffix not in (".toml", ".json"):
        raise ValueError(f"--output {path}: expected a .toml or .json file")
    g = _build(args)
    text = g.to_text(path.suffix)
    back = Geometry.from_text(text, path.suffix, str(path))  # as load will read it
    write_text(path, text)
    rng = back.actuator_range
    summary: dict[str, Any] = {
        "file": str(path), "name": back.name, "actuation": back.actuation.kind,
        "home_position_m": back.home().position.tolist(), "size_m": back.size,
        "default_speed": back.default_speed, "speed_unit": back.speed_unit}
    if rng is not None:
        import math

        summary["angle_limits_deg" if back.is_rotary else "stroke_m"] = (
            [math.degrees(v) for v in rng] if back.is_rotary else list(rng))
    if args.json:
        print_json(summary)
        return 0
    print(f"wrote {path}: {back.name or '(unnamed)'}, {back.actuation.kind}, home height "
          f"{back.home_height:.6g} m, size {back.size:.6g} m"
          + ("" if rng is None else
             f", {'servo range' if back.is_rotary else 'stroke'} "
             f"{summary.get('angle_limits_deg') or summary.get('stroke_m')}"))
    return 0
