"""The ``stewart-dnn`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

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
    pose = Pose.from_euler(args.euler_deg, position=args.position, degrees=True)
    out = {
        "geometry": g.name,
        "position_m": pose.position.tolist(),
        "euler_paper_deg": list(args.euler_deg),
        "leg_lengths_m": leg_lengths(g, pose).tolist(),
        "jacobian_condition": float(np.linalg.cond(jacobian(g, pose))),
    }
    print(json.dumps(out, indent=2))
    return 0


def _cmd_fk(args: argparse.Namespace) -> int:
    from .geometry import Geometry
    from .kinematics import forward_kinematics

    g = Geometry.load(args.geometry) if args.geometry else Geometry.paper()
    res = forward_kinematics(g, np.array(args.lengths), full_output=True)
    out = {
        "geometry": g.name,
        "leg_lengths_m": list(args.lengths),
        "position_m": res.pose.position.tolist(),
        "euler_paper_deg": np.rad2deg(res.pose.euler()).tolist(),
        "rotation": res.pose.rotation.tolist(),
        "residual_m": res.residual,
        "iterations": res.iterations,
    }
    print(json.dumps(out, indent=2))
    return 0


def _number(allow_zero: bool):
    """An argparse type: a finite number > 0 (or ≥ 0 with ``allow_zero``)."""
    what = "a non-negative" if allow_zero else "a positive"

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not (np.isfinite(v) and (v >= 0 if allow_zero else v > 0)):
            raise argparse.ArgumentTypeError(f"expected {what} number, got {text!r}")
        return v

    return parse


_positive = _number(allow_zero=False)
_nonneg = _number(allow_zero=True)


def _progress_printer(label: str, enabled: bool):
    if not enabled:
        return None

    def progress(frac: float) -> None:
        print(f"\r{label}: {100 * frac:5.1f} %", end="", file=sys.stderr, flush=True)

    return progress


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .scenario import Scenario
    from .simulate import simulate

    sc = Scenario.load(args.scenario)  # errors in the file stop here, before any computation
    show = not args.json and sys.stderr.isatty()
    if args.animate:  # a bad file name fails here, before the run
        from .animate import check_output

        check_output(args.animate)
    res = simulate(sc, mode=args.mode, solver=args.solver, gain=args.gain, rate=args.rate,
                   eps=args.eps, eta=args.eta, duration=args.duration, plant=args.plant,
                   progress=_progress_printer(sc.name, show))
    if show:
        print(file=sys.stderr)
    if args.out:
        from .plots import save_figures

        d = res.save(args.out)
        save_figures(res, d)
    if args.animate:
        from .animate import animate

        n = animate(res, args.animate)
        print(f"wrote {args.animate} ({n} frames)", file=sys.stderr)
    if args.json:
        print(json.dumps(res.summary()))
    else:
        print(f"{res.label}")
        for k, v in res.metrics.items():
            print(f"  {k:30s} {v:.6g}" if isinstance(v, float) else f"  {k:30s} {v}")
        if args.out:
            print(f"wrote {args.out}")
    return 0


def _cmd_animate(args: argparse.Namespace) -> int:
    from .animate import animate

    n = animate(args.run_dir, args.output, renderer=args.renderer, fps=args.fps,
                every=args.every)
    print(f"wrote {args.output} ({n} frames)")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .report import reproduce, update_readme

    rows = reproduce(args.out, figures=not args.no_figures)
    if args.readme:
        update_readme(args.readme, rows)
        print(f"updated the table in {args.readme}", file=sys.stderr)
    print((Path(args.out) / "summary.md").read_text(), end="")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import format_bench, main_json, run_bench

    r = run_bench(ticks=args.ticks, batch=tuple(args.batch), cold=not args.no_cold,
                  log=(lambda msg: None) if args.json else
                  (lambda msg: print(msg, file=sys.stderr, flush=True)))
    print(main_json(r) if args.json else format_bench(r))
    return 0


def _count(lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"expected {lo}..{hi}, got {v}")
        return v

    return parse

def _cmd_sweep(args: argparse.Namespace) -> int:
    import os

    from .sweep import ProgressBar, SweepError, load_spec, require_extra, run_sweep

    for opt, v, least in (("--workers", args.workers, 1), ("--chunk", args.chunk, 1),
                          ("--baseline", args.baseline, 0)):
        if v is not None and v < least:
            raise SweepError(f"{opt}: expected an integer ≥ {least}, got {v}")
    require_extra()
    spec = load_spec(args.spec)  # the file and every cell are checked before any work
    if args.workers is not None and (args.scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")):
        raise SweepError("--workers: sizes the local cluster; a running cluster has its own")
    out = args.out or f"sweep-{spec.name}"
    try:
        rep = run_sweep(spec, out, scheduler=args.scheduler, workers=args.workers,
                        chunk=args.chunk, resume=args.resume, baseline=args.baseline,
                        progress=ProgressBar(f"sweep {spec.name}"))
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished cells are saved in {out}/parts; run again with "
              "--resume to continue", file=sys.stderr)
        return 130
    if args.json:
        print(json.dumps(rep))
    else:
        loop = rep["loop_cells_per_s"]
        print(f"{rep['done']}/{rep['cells']} cells ({rep['failed']} not ok, {rep['skipped']} "
              f"skipped, {rep['lost']} lost) in {rep['wall_s']:.1f} s")
        if rep["cells_per_s"]:
            print(f"sweep: {rep['cells_per_s']:.3g} cells/s on {rep['cluster']}"
                  + (f"; plain loop over simulate: {loop:.3g} cells/s "
                     f"(ratio {rep['cells_per_s'] / loop:.2f})" if loop else ""))
        print(f"wrote {out}/results.parquet, results.csv, summary.md")
    return 1 if rep["lost"] else 0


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

    fk = sub.add_parser("fk", help="the pose for six leg lengths (Newton from the home pose)")
    fk.add_argument("lengths", type=_positive, nargs=6, metavar="R", help="leg lengths, m")
    fk.add_argument("--geometry", help="geometry file (.toml/.json); default: the paper's")
    fk.set_defaults(func=_cmd_fk)

    sim = sub.add_parser("simulate", help="run one scenario (circle, infinity, square or a file)")
    sim.add_argument("scenario", help="circle | infinity | square | path/to/scenario.toml")
    sim.add_argument("--mode", choices=["continuous", "sampled"],
                     help="continuous: network ODE + plant (paper); sampled: fixed-rate "
                     "controller (default: the scenario's)")
    sim.add_argument("--solver", choices=["dnn", "exact", "pinv"],
                     help="QP solver (sampled mode; continuous is dnn only)")
    sim.add_argument("--gain", type=_nonneg, help="K (1/s) of α = ṗd + K(pd − p)")
    sim.add_argument("--rate", type=_positive, help="control / sample rate, Hz")
    sim.add_argument("--eps", type=_positive, help="network scaling factor ε, s")
    sim.add_argument("--eta", type=_positive, help="leg-speed bound η, m/s")
    sim.add_argument("--duration", type=_positive, help="run length, s")
    sim.add_argument("--plant", choices=["kinematic", "mujoco"],
                     help="what the commands drive: ideal legs, or the MuJoCo physics model "
                     "(sampled only; default: the scenario's)")
    sim.add_argument("--out", help="directory for series, metrics and figures")
    sim.add_argument("--animate", metavar="FILE", help="also write a 3-D animation (.gif, "
                     "or .mp4 with ffmpeg)")
    sim.add_argument("--json", action="store_true",
                     help="print exactly one JSON object with the metrics")
    sim.set_defaults(func=_cmd_simulate)

    ani = sub.add_parser("animate", help="3-D animation of a saved run (simulate --out DIR)")
    ani.add_argument("run_dir", metavar="RUN_DIR", help="a directory written by --out")
    ani.add_argument("-o", "--output", default="run.gif",
                     help="output file, .gif or .mp4 (needs ffmpeg); default run.gif")
    ani.add_argument("--renderer", choices=["matplotlib", "mujoco"], default="matplotlib",
                     help="matplotlib (everywhere) or MuJoCo's offscreen renderer "
                     "(EGL/OSMesa; MUJOCO_GL chooses)")
    ani.add_argument("--fps", type=_positive, default=20.0, help="frames per second (20)")
    ani.add_argument("--every", type=int, help="samples per frame (default: real time)")
    ani.set_defaults(func=_cmd_animate)

    rep = sub.add_parser("reproduce", help="the paper's experiments, baselines and a table")
    rep.add_argument("--out", default="reproduce-out", help="output directory")
    rep.add_argument("--readme", help="also rewrite the table between the markers in this file")
    rep.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    rep.set_defaults(func=_cmd_reproduce)

    swp = sub.add_parser("sweep", help="a parameter sweep on Dask (a sweep file or a shipped "
                         "one: feasibility, gains, tolerance)")
    swp.add_argument("spec", help="feasibility | gains | tolerance | path/to/sweep.toml")
    swp.add_argument("--out", help="output directory (default: sweep-NAME)")
    swp.add_argument("--scheduler", metavar="ADDRESS",
                     help="a running Dask scheduler, e.g. tcp://host:8786 (default: "
                     "$DASK_SCHEDULER_ADDRESS, else a local cluster)")
    swp.add_argument("--workers", type=int, metavar="N",
                     help="worker processes of the local cluster (default: one per core)")
    swp.add_argument("--chunk", type=int, metavar="N", help="cells per task")
    swp.add_argument("--resume", action="store_true",
                     help="continue an interrupted sweep in --out, skipping finished cells")
    swp.add_argument("--baseline", type=int, default=8, metavar="N",
                     help="cells also run in a plain loop over simulate, for the throughput "
                     "comparison (default 8; 0: none)")
    swp.add_argument("--json", action="store_true",
                     help="print exactly one JSON object with the counts and throughput")
    swp.set_defaults(func=_cmd_sweep)

    ben = sub.add_parser("bench", help="per-tick, whole-run and batch speed, as ratios to a "
                         "plain numpy + daqp tick, measured in one process")
    ben.add_argument("--ticks", type=_count(100, 1_000_000), default=2000,
                     help="ticks per per-tick measurement (default 2000)")
    ben.add_argument("--batch", type=_count(1, 65536), nargs="+", default=[1, 64, 1024, 8192],
                     metavar="N", help="batch sizes for simulate_batch (default 1 64 1024 8192)")
    ben.add_argument("--no-cold", action="store_true",
                     help="skip the cold-start (empty numba cache) measurement")
    ben.add_argument("--json", action="store_true", help="print one JSON object")
    ben.set_defaults(func=_cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    from .errors import StewartDnnError

    try:
        return int(args.func(args))
    except (StewartDnnError, ValueError, OSError) as exc:
        print(f"stewart-dnn: error: {exc}".splitlines()[0], file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
