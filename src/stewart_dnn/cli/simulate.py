"""``stewart-dnn simulate`` and ``animate``: one scenario run (:func:`stewart_dnn.simulate`),
its files, its exit code; the 3-D animation of a saved run."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..scenarios import SHIPPED_SCENARIOS
from .common import (
    count,
    nonneg,
    number,
    out_dir,
    output_file,
    path_arg,
    positive,
    print_json,
    progress_printer,
)


def add_parsers(sub: Any) -> None:
    sim = sub.add_parser("simulate", help="run one scenario (a shipped one or a file)")
    sim.add_argument("scenario", help=" | ".join(SHIPPED_SCENARIOS) + " (shipped) | "
                     "path/to/scenario.toml")
    sim.add_argument("--mode", choices=["continuous", "sampled"],
                     help="continuous: network ODE + plant (paper); sampled: fixed-rate "
                     "controller (default: the scenario's)")
    # the neural solvers: stewart_dnn.solvers.NEURAL (docs/neural-solvers.md), not imported
    # here so that the parser is built without the kernels
    sim.add_argument("--solver", choices=["dnn", "exact", "pinv", "penalty", "kennedy_chua",
                                          "lvi", "sdnn"],
                     help="QP solver: the network (dnn), the exact QP, the pseudo-inverse, or "
                     "a neural solver of docs/neural-solvers.md (continuous mode: dnn or a "
                     "neural solver; a penalty network's σ: [solver] sigma of the scenario)")
    sim.add_argument("--gain", type=nonneg, help="K (1/s) of α = ṗd + K(pd − p); on a task "
                     "stack ([[tasks]]) every gain of every task (position, rotation, axis) "
                     "(default: the scenario's: [sampled] gain, or its tasks' own)")
    sim.add_argument("--rate", type=positive, help="control / sample rate, Hz")
    sim.add_argument("--eps", type=positive, help="network scaling factor ε, s (continuous "
                     "mode: a sampled network counts its steps in t/ε and does not use it)")
    sim.add_argument("--eta", type=positive, help="actuator speed bound η: m/s for a "
                     "prismatic rig's legs, rad/s for a rotary rig's servos")
    sim.add_argument("--duration", type=positive, help="run length, s")
    sim.add_argument("--orientation-gain", type=nonneg, metavar="K",
                     help="k (1/s) of the preferred rotation rate back to the initial "
                     "rotation (note 9 of docs/paper-notes.md; default: the scenario's, 0)")
    sim.add_argument("--plant", choices=["kinematic", "mujoco"],
                     help="what the commands drive: ideal legs, or the MuJoCo physics model "
                     "(sampled only; default: the scenario's)")
    sim.add_argument("--out", type=path_arg, help="directory for series, metrics and figures "
                     "(a new or empty one, unless --overwrite)")
    sim.add_argument("--overwrite", action="store_true",
                     help="write into an existing, non-empty --out (its files of the same "
                     "names are replaced), and over an existing --animate file")
    sim.add_argument("--animate", type=path_arg, metavar="FILE", help="also write a 3-D "
                     "animation (.gif, or .mp4 with ffmpeg)")
    sim.add_argument("--compare-exact", choices=["all", "sampled", "off"],
                     help="sampled network runs: also solve the ticks' QPs exactly (daqp) "
                     "for max_gap_to_exact: every tick, every tick up to 10⁴ and 10⁴ evenly "
                     "spaced ones of a longer run (default), or none (sampled runs only)")
    sim.add_argument("--budget", type=positive, metavar="SECONDS",
                     help="CPU seconds the run may take at worst, every tick out of its steps "
                     "(default the scenario's run.budget_s, 3600); a run over it is refused "
                     "before it starts")
    sim.add_argument("--record", choices=["series", "metrics"], default="series",
                     help="keep every tick's series (default; at most MAX_SERIES_TICKS, the "
                     "2 GB budget), or only the running metrics: bounded memory for any "
                     "length (compiled sampled network runs; no figures, no series files)")
    sim.add_argument("--progress", action="store_true",
                     help="progress lines on stderr even when it is not a terminal")
    sim.add_argument("--strict", action="store_true",
                     help="exit 3 when any tick was relaxed, clipped, out of steps or near a "
                     "singularity (a warning line on stderr says which)")
    sim.add_argument("--json", action="store_true",
                     help="print exactly one JSON object with the metrics")
    sim.set_defaults(func=_simulate)

    ani = sub.add_parser("animate", help="3-D animation of a saved run (simulate --out DIR)")
    ani.add_argument("run_dir", type=path_arg, metavar="RUN_DIR",
                     help="a directory written by --out")
    ani.add_argument("-o", "--output", type=path_arg, default="run.gif",
                     help="output file, .gif or .mp4 (needs ffmpeg); default run.gif (a new "
                     "file, unless --overwrite)")
    ani.add_argument("--overwrite", action="store_true",
                     help="replace an existing --output file")
    ani.add_argument("--renderer", choices=["matplotlib", "mujoco"], default="matplotlib",
                     help="matplotlib (everywhere) or MuJoCo's offscreen renderer "
                     "(EGL/OSMesa; MUJOCO_GL chooses)")
    ani.add_argument("--fps", type=number(maximum=1000.0), default=20.0,
                     help="frames per second (20)")
    ani.add_argument("--every", type=count(1, 10**9),
                     help="samples per frame (default: real time)")
    ani.set_defaults(func=_animate)


def _simulate(args: argparse.Namespace) -> int:
    from ..errors import ScenarioError
    from ..scenario import Scenario
    from . import first_run
    from .compile import STAGES_OF, notice_if_cold

    # a cold cache: the answer may come sooner from the kernels run as Python, in a child
    code = first_run.try_interpreted(args.command_line, STAGES_OF["simulate"])
    if code is not None:
        return code
    sc = Scenario.load(args.scenario)  # errors in the file stop here, before any computation
    _refuse_unused(args, sc)
    if args.animate is not None and args.record == "metrics":
        raise ScenarioError("--animate: an animation needs the series (not --record metrics)")
    if args.animate is not None:  # a bad file name fails here, before the run
        from ..animate import check_output

        check_output(args.animate)
        output_file(args.animate, "--animate", args.overwrite)
    ticks = (args.duration or sc.duration) * (args.rate or sc.rate)
    handed_back = first_run.child_goes_ahead(ticks, STAGES_OF["simulate"])
    if handed_back is not None:
        return handed_back
    notice_if_cold("simulate")
    with out_dir(args) as out:  # locked until the run's files are written
        return _simulate_into(args, sc, out)


def _simulate_into(args: argparse.Namespace, sc, out: Path | None) -> int:
    if out is not None:  # imported before the run (see _save_run); no figures, no matplotlib
        from .. import plots  # noqa: F401
    from ..errors import Interrupted
    from ..run import simulate

    show = args.progress or (not args.json and sys.stderr.isatty())
    try:
        res = simulate(sc, mode=args.mode, solver=args.solver, gain=args.gain, rate=args.rate,
                       eps=args.eps, eta=args.eta, duration=args.duration, plant=args.plant,
                       orientation_gain=args.orientation_gain, compare_exact=args.compare_exact,
                       record=args.record, budget_s=args.budget,
                       progress=progress_printer(sc.name, show))
    except Interrupted as exc:
        if exc.result is None:  # nothing computed yet: nothing to keep
            raise
        res = exc.result  # type: ignore[assignment]  # simulate's: a Result
    if show and sys.stderr.isatty():
        print(file=sys.stderr)
    saving = ""
    if out is not None:
        try:
            _save_run(res, out, figures=res.status != "interrupted" and bool(res.series))
        except KeyboardInterrupt:  # the run is computed: keep it, without the figures
            _save_run(res, out, figures=False)
            saving = "interrupted while saving"
    if res.status == "interrupted" or saving:
        if args.json:
            print_json(res.summary())
        what = (f"the {res.metrics['samples']} samples reached" if res.status == "interrupted"
                else "the finished run")
        where = (f"; wrote {what} to {out} (status \"{res.status}\"; no figures"
                 + (", no animation" if args.animate else "") + ")") if out is not None \
            else "; nothing written (no --out)"
        print(f"stewart-dnn: {saving or res.message}{where}", file=sys.stderr)
        return 130
    if args.animate:
        from ..animate import animate

        n = animate(res, args.animate)
        print(f"wrote {args.animate} ({n} frames)", file=sys.stderr)
    if args.json:
        print_json(res.summary())
    else:
        print(f"{res.label}")
        for k, v in res.metrics.items():
            print(f"  {k:30s} {v:.6g}" if isinstance(v, float) else f"  {k:30s} {v}")
        if out is not None:
            print(f"wrote {out}")
    return run_verdict(res, args.strict)


def _refuse_unused(args: argparse.Namespace, sc) -> None:
    """Every option applies to what runs, or the command stops here (exit 2) saying why."""
    from ..errors import ScenarioError

    plant = args.plant or sc.plant
    mode = args.mode or ("sampled" if plant == "mujoco" else sc.mode)
    if mode == "sampled" and args.eps is not None:
        raise ScenarioError("--eps: ε is the continuous network's time constant; a sampled "
                            "run's network counts its steps in φ = t/ε and does not depend on "
                            "it (use --mode continuous, or --rate)")
    if mode == "continuous" and args.compare_exact not in (None, "off"):
        raise ScenarioError("--compare-exact: the exact comparison is made per tick of a "
                            "sampled run (use --mode sampled)")


def _save_run(res, out: Path, figures: bool) -> None:
    """Save a run (its figures, or none). Everything it imports is imported before the run:
    a Ctrl-C during an import would leave a half-imported module that breaks the save made
    again after it."""
    from ..plots import remove_figures, save_figures

    res.save(out)
    if figures:
        save_figures(res, out)
    else:  # none of another run beside this one's files
        remove_figures(out)


def run_verdict(res, strict: bool) -> int:
    """Exit code of a finished run, with one stderr line for what went wrong: 2 for a run
    that stopped early, else 3 under ``--strict`` when any tick was relaxed, clipped, ran
    out of steps, refused or failed, else 0 (with a warning line)."""
    if res.status != "ok":
        print(f"stewart-dnn: error: the run stopped at {res.message}", file=sys.stderr)
        return 2
    m = res.metrics
    issues = [f"{m[k]} {label}" for k, label in (
        ("relaxed_ticks", "ticks relaxed (task infeasible within the limits; max task "
         f"residual {m.get('max_task_residual', 0.0):.3g} m/s)"),
        ("inaccurate_ticks", "of them inaccurate (their relaxed QP met only within round-off's "
         "allowance)"),
        ("clipped_ticks", "ticks clipped to the limits"),
        ("max_iter_ticks", "ticks out of network steps"),
        ("invalid_input_ticks", "ticks refused (the measured pose was no pose; command zero)"),
        ("failed_ticks", "ticks failed (non-finite network state; command zero)"),
        ("state_resets", "ticks reset an implausible network state"),
        ("singular_ticks", "ticks near a singularity")) if m.get(k, 0)]
    if m.get("max_bound_violation", 0.0) > 0:
        issues.append(f"legs driven beyond η by up to {m['max_bound_violation']:.3g} m/s (the "
                      "paper-faithful continuous network is not clipped)")
    if issues:
        print(f"stewart-dnn: warning: {'; '.join(issues)}", file=sys.stderr)
    for line in _did_not_track(res):
        print(f"stewart-dnn: warning: {line}", file=sys.stderr)
    return 3 if strict and issues else 0


def _did_not_track(res) -> list[str]:
    """The end-of-run lines of a run that did not do what was asked, whatever ``--strict``
    says: most ticks relaxed, or an error larger than the motion itself."""
    import numpy as np

    m, lines = res.metrics, []
    ticks = m.get("samples", 0)
    if ticks and 2 * m.get("relaxed_ticks", 0) > ticks:
        lines.append(f"most ticks were relaxed ({m['relaxed_ticks']} of {ticks}): the task "
                     "is infeasible within the limits for most of the run, so the platform "
                     "did not follow it")
    pd = res.series.get("p_d") if res.series else None
    err = m.get("max_error_m")
    if pd is not None and len(pd) and err is not None and np.isfinite(err):
        pd = np.asarray(pd, dtype=float)
        # the motion's size: how far the reference goes from the centre of its box (a
        # circle's radius), so that a platform left at the start counts as not tracking
        centre = 0.5 * (pd.min(axis=0) + pd.max(axis=0))
        motion = float(np.max(np.linalg.norm(pd - centre, axis=1)))
        # above round-off, so that holding a point still is no "error above the motion"
        floor = 1e-6 * res.scenario.geometry.length_unit
        if np.isfinite(motion) and err > max(motion, floor):
            lines.append(f"the max error {err:.3g} m exceeds the motion asked (the reference "
                         f"stays within {motion:.3g} m of its centre): the run did not track "
                         "it")
    return lines


def _animate(args: argparse.Namespace) -> int:
    from ..animate import animate, check_output
    from ..errors import Interrupted

    check_output(args.output)
    output_file(args.output, "--output", args.overwrite)
    try:
        n = animate(args.run_dir, args.output, renderer=args.renderer, fps=args.fps,
                    every=args.every)
    except Interrupted as exc:
        print(f"stewart-dnn: {exc}", file=sys.stderr)
        return 130
    print(f"wrote {args.output} ({n} frames)")
    return 0
