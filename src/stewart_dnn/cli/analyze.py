"""``stewart-dnn analyze`` and ``workspace``: design analyses at one pose and on a grid
(:mod:`stewart_dnn.analysis`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..analysis.names import INDEX_NAMES, SPEED_INDICES
from .common import count, geometry_arg, out_dir, path_arg, positive, print_json

_ETA_HELP = ("actuator speed bound η of the speed indices: m/s for a prismatic rig's legs, "
             "rad/s for a rotary rig's servos (default: the rig's own, Geometry.default_speed: "
             "0.25 m/s for the paper's legs, 10.47 rad/s for hobby servos)")


def add_parsers(sub: Any) -> None:
    an = sub.add_parser("analyze", help="indices, leg forces and speed capability at one pose")
    an.add_argument("--geometry", type=path_arg, help="geometry or scenario file (.toml/.json, "
                    "prismatic or rotary) or a preset (paper, hobby); default: the paper's")
    an.add_argument("--position", type=float, nargs=3, metavar=("X", "Y", "Z"),
                    help="platform position, m (default: the geometry's home position)")
    an.add_argument("--euler-deg", "--euler", type=float, nargs=3, default=[0.0, 0.0, 0.0],
                    metavar=("TX", "TY", "TZ"), help="paper Euler angles (eq 8), degrees")
    an.add_argument("--wrench", type=float, nargs=6, metavar=("FX", "FY", "FZ", "MX", "MY", "MZ"),
                    help="wrench the legs must exert on the platform: N, then N m about the "
                    "platform origin (base frame)")
    an.add_argument("--mass", type=positive, help="payload mass, kg (gravity leg forces)")
    an.add_argument("--com", type=float, nargs=3, metavar=("X", "Y", "Z"),
                    help="payload centre of mass in the platform frame, m (default origin)")
    an.add_argument("--eta", type=positive, help=_ETA_HELP)
    an.add_argument("--offset", type=float, nargs=3, metavar=("X", "Y", "Z"),
                    help="end-effector point e' in the platform frame, m (default origin)")
    an.add_argument("--direction", type=float, nargs=3, metavar=("DX", "DY", "DZ"),
                    help="also the reachable speed along this direction")
    an.add_argument("--length", type=positive, default=1.0,
                    help="characteristic length L (m) scaling the rotational columns of the "
                    "Jacobian for the indices (default 1)")
    an.add_argument("--json", action="store_true", help="print one JSON object")
    an.set_defaults(func=_analyze)

    ws = sub.add_parser("workspace", help="reachable workspace and an index on a grid: NPZ "
                        "and figures")
    ws.add_argument("--geometry", type=path_arg, help="geometry or scenario file (.toml/.json, "
                    "prismatic or rotary) or a preset (paper, hobby); default: the paper's")
    ws.add_argument("--box", type=float, nargs=6,
                    metavar=("XMIN", "XMAX", "YMIN", "YMAX", "ZMIN", "ZMAX"),
                    help="the box of positions, m (default: a cube of side 2/3 of the "
                    "geometry's size about its home position)")
    ws.add_argument("--n", type=count(1, 100_000), default=41,
                    help="grid points per axis (default 41)")
    ws.add_argument("--euler-deg", "--euler", type=float, nargs=3, default=[0.0, 0.0, 0.0],
                    metavar=("TX", "TY", "TZ"),
                    help="platform orientation, paper Euler angles (eq 8), degrees")
    ws.add_argument("--index", choices=INDEX_NAMES, default="condition",
                    help="index per point (default condition)")
    ws.add_argument("--eta", type=positive, help=_ETA_HELP)
    ws.add_argument("--offset", type=float, nargs=3, metavar=("X", "Y", "Z"),
                    help="end-effector point e' in the platform frame, m (default origin)")
    ws.add_argument("--length", type=positive, default=1.0,
                    help="characteristic length L (m) for the Jacobian indices (default 1)")
    ws.add_argument("--out", type=path_arg, help="directory for workspace.npz and the figures "
                    "(a new or empty one, unless --overwrite)")
    ws.add_argument("--overwrite", action="store_true",
                    help="write into an existing, non-empty --out")
    ws.add_argument("--bench", type=count(1, 100_000_000), nargs="?", const=1_000_000,
                    metavar="N",
                    help="time a map of N poses (default 10⁶) against a per-pose Python loop")
    ws.add_argument("--json", action="store_true",
                    help="print one JSON object (the map's summary, or the --bench timings)")
    ws.set_defaults(func=_workspace)


def _analyze(args: argparse.Namespace) -> int:
    import numpy as np

    from ..analysis import (
        gravity_leg_forces,
        indices,
        leg_forces,
        reachability,
        speed_capability,
    )
    from ..kinematics import actuator_coordinates, crank_margins
    from ..pose import Pose

    g = geometry_arg(args.geometry, scenario_files=True)
    position = g.home().position if args.position is None else args.position
    pose = Pose.from_euler(args.euler_deg, position=position, degrees=True)
    P, R = pose.position[None], pose.rotation[None]
    r = actuator_coordinates(g, pose)
    idx = indices(g, P, R, length=args.length)
    eta = g.default_speed if args.eta is None else args.eta
    unit = g.speed_unit
    cap = speed_capability(g, P, R, eta=eta, offset=args.offset,
                           direction=args.direction)
    out: dict = {
        "geometry": g.name,
        "position_m": pose.position.tolist(),
        "euler_paper_deg": list(args.euler_deg),
        **({"servo_angles_deg": np.degrees(r).tolist(),
            "crank_margins": crank_margins(g, pose).tolist()} if g.is_rotary
           else {"leg_lengths_m": r.tolist()}),
        "within_stroke": g.within_stroke(r),
        "above_base": bool(reachability(g, P, R)["above_base"][0]),
        "indices": {k: float(v[0]) for k, v in idx.items() if k != "singular_values"},
        "characteristic_length_m": args.length,
        "singular_values": idx["singular_values"][0].tolist(),
        "speed_capability": {_eta_key(g): eta, "offset_m": list(args.offset or [0, 0, 0]),
                             **{f"{k}_m_s" if k != "gain" else k: float(v[0])
                                for k, v in cap.items()}},
    }
    if args.direction is not None:
        out["speed_capability"]["direction"] = list(args.direction)
    # a rotary rig's "leg forces" are its servo torques (J_aᵀ τ = w: N m)
    force = "servo_torques_Nm" if g.is_rotary else "leg_forces_N"
    if args.wrench is not None:
        out["wrench"] = list(args.wrench)
        out[force] = leg_forces(g, pose, args.wrench).tolist()
    if args.mass is not None:
        out["payload"] = {"mass_kg": args.mass, "com_m": list(args.com or [0, 0, 0])}
        out["gravity_" + force] = gravity_leg_forces(g, pose, args.mass, args.com).tolist()
    if args.json:
        print_json(out)
        return 0
    print(f"geometry {g.name or '(unnamed)'}, p = {pose.position.tolist()} m, "
          f"θ = {list(args.euler_deg)}°")
    if g.is_rotary:
        print(f"  servo angles (°)       {np.array2string(np.degrees(r), precision=4)}"
              f"{'' if out['within_stroke'] else '  (outside the angle range)'}")
        print(f"  crank margins          "
              f"{np.array2string(np.array(out['crank_margins']), precision=4)}")
    else:
        print(f"  leg lengths (m)        {np.array2string(r, precision=4)}"
              f"{'' if out['within_stroke'] else '  (outside the stroke)'}")
    if not out["above_base"]:
        print("  below the base: a leg points down through the base plane (no pose of the "
              "machine)")
    for k, v in out["indices"].items():
        print(f"  {k:22s} {v:.6g}")
    print(f"  speed capability at η = {eta:g} {unit} (platform speeds in m/s):")
    for k, v in out["speed_capability"].items():
        if k not in (_eta_key(g), "offset_m", "direction"):
            print(f"    {k:20s} {v:.6g}")
    label = "servo torques (N m)" if g.is_rotary else "leg forces (N)"
    if force in out:
        f = np.array(out[force])
        print(f"  {label:22s} {np.array2string(f, precision=4)}")
    if "gravity_" + force in out:
        print(f"  gravity {label} "
              f"{np.array2string(np.array(out['gravity_' + force]), precision=4)}")
    return 0


def _eta_key(g: Any) -> str:
    """The speed bound's key in the output, its unit the actuation's."""
    return "eta_rad_s" if g.is_rotary else "eta_m_s"


def _workspace(args: argparse.Namespace) -> int:
    from ..analysis import workspace_bench
    from ..geometry import Geometry

    g = geometry_arg(args.geometry, scenario_files=True) if args.geometry else None
    if args.bench is not None:
        out = workspace_bench(args.bench, geometry=g, box=args.box)
        if args.json:
            print_json(out)
            return 0
        print(f"workspace map of {out['n_poses']} poses ({out['geometry']}, index "
              f"{out['index']}, {out['threads']} threads, best of {out['repeat']}): "
              f"{out['vectorised_s']:.3f} s, "
              f"{out['vectorised_us_per_pose']:.3f} µs/pose")
        print(f"per-pose Python loop on {out['loop_poses']} of them: {out['loop_s']:.3f} s, "
              f"{out['loop_us_per_pose']:.1f} µs/pose ({out['loop_s_for_all_poses']:.1f} s "
              "for all)")
        print(f"speedup {out['speedup']:.0f}x; agreement: {out['reachable_mismatches']} "
              f"reachability mismatches, max relative difference of κ "
              f"{out['max_rel_diff_condition']:.2g}")
        return 0
    with out_dir(args) as out:
        return _workspace_into(args, g or Geometry.paper(), out)


def _workspace_into(args: argparse.Namespace, g, out: Path | None) -> int:
    import numpy as np

    from ..analysis import default_box, workspace_figures, workspace_grid
    from ..pose import Pose

    R = Pose.from_euler(args.euler_deg, degrees=True).rotation
    box = default_box(g) if args.box is None else args.box
    eta = g.default_speed if args.eta is None else args.eta
    wmap = workspace_grid(g, box, args.n, R, index=args.index, eta=eta,
                          offset=args.offset, length=args.length)
    vals = wmap.values[args.index][wmap.reachable]
    vals = vals[np.isfinite(vals)]
    summary: dict[str, Any] = {
        "geometry": g.name, "box_m": [float(v) for v in box], "n": args.n,
        "points": int(wmap.reachable.size),
        "fraction_reachable": float(wmap.fraction_reachable), "index": args.index,
        _eta_key(g): eta,
        "index_over_reachable": ({"min": float(vals.min()), "median": float(np.median(vals)),
                                  "max": float(vals.max())} if vals.size else None)}
    if not args.json:
        print(f"{g.name or 'geometry'}: {wmap.reachable.size} points in the box "
              f"{np.round(box, 6).tolist()} m, {100 * wmap.fraction_reachable:.1f} % "
              "reachable" + (f" (speed indices at η = {eta:g} {g.speed_unit})"
                             if args.index in SPEED_INDICES else ""))
        if vals.size:
            print(f"  {args.index} over the reachable points: min {vals.min():.6g}, "
                  f"median {np.median(vals):.6g}, max {vals.max():.6g}")
        else:
            print("  no reachable point in the box")
    if out is not None:
        from ..outputs import atomic_path, staged

        with atomic_path(out / "workspace.npz") as tmp:  # the map first: it is the result
            wmap.save(tmp)
        try:
            with staged() as stage:
                for name, fig in workspace_figures(wmap, args.index, g).items():
                    fig.savefig(stage.path(out / f"{name}.png"), dpi=110, format="png")
        except KeyboardInterrupt:
            print(f"stewart-dnn: interrupted; wrote {out}/workspace.npz, not the figures",
                  file=sys.stderr)
            return 130
        summary["wrote"] = [str(out / f) for f in ("workspace.npz", "slices.png",
                                                   "reachable3d.png", "speed_gain.png")]
        if not args.json:
            print(f"wrote {out}/workspace.npz, slices.png, reachable3d.png, speed_gain.png")
    if args.json:
        print_json(summary)
    return 0
