"""The ``stewart-dnn`` command line."""

from __future__ import annotations

import argparse
import contextlib
import shlex
import signal
import sys
import tempfile
from pathlib import Path
from typing import NoReturn

import numpy as np

from . import __version__
from ._validate import MAX_MAGNITUDE


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _print_json(obj: object, **kwargs) -> None:
    from .result import dumps

    print(dumps(obj, **kwargs))  # strict JSON: NaN/Infinity become null, never printed


def _geometry_arg(text: str | None, scenario_files: bool = False):
    """``--geometry``: a shipped preset by name (``paper``, ``hobby``: GEOMETRY_PRESETS), a
    geometry file of either actuation, or (``scenario_files``) a scenario file's
    ``[geometry]``; the paper's when not given."""
    from .analysis import load_geometry
    from .geometry import GEOMETRY_PRESETS, Geometry

    if text is None:
        return Geometry.paper()
    if text in GEOMETRY_PRESETS and not Path(text).exists():
        return Geometry.preset(text)
    return load_geometry(text) if scenario_files else Geometry.load(text)


def _cmd_ik(args: argparse.Namespace) -> int:
    from .geometry import _SINGULAR_COND
    from .kinematics import actuator_coordinates, crank_margins, jacobian
    from .pose import Pose

    g = _geometry_arg(args.geometry)
    pose = Pose.from_euler(args.euler_deg, position=args.position, degrees=True)
    cond = float(np.linalg.cond(jacobian(g, pose)))
    q = actuator_coordinates(g, pose)
    out = {
        "geometry": g.name,
        "position_m": pose.position.tolist(),
        "euler_paper_deg": list(args.euler_deg),
    }
    if g.is_rotary:  # servo angles (docs/rotary.md), degrees as every file gives them
        out["servo_angles_deg"] = np.degrees(q).tolist()
        out["within_range"] = g.within_stroke(q)
        out["crank_margins"] = crank_margins(g, pose).tolist()
    else:
        out["leg_lengths_m"] = q.tolist()
    # null when the Jacobian is exactly singular (an infinite condition number)
    out["jacobian_condition"] = cond
    out["singular"] = not (np.isfinite(cond) and cond <= _SINGULAR_COND)
    _print_json(out, indent=2)
    return 0


def _cmd_fk(args: argparse.Namespace) -> int:
    from .kinematics import forward_kinematics

    g = _geometry_arg(args.geometry)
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
    }
    _print_json(out, indent=2)
    return 0


def _number(allow_zero: bool = False, signed: bool = False, maximum: float | None = None):
    """An argparse type: a finite number > 0 (≥ 0 with ``allow_zero``, any sign with
    ``signed``), and ``|v| ≤ maximum`` when given. Range limits of scenario settings are the
    Scenario's (checked before any work, with the key named)."""
    what = "a" if signed else ("a non-negative" if allow_zero else "a positive")
    what += " finite number" + (f" of at most {maximum:g} in size" if maximum else "")

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        ok = np.isfinite(v) and (signed or (v >= 0 if allow_zero else v > 0))
        if not ok or (maximum is not None and abs(v) > maximum):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return v

    return parse


_positive = _number()
_nonneg = _number(allow_zero=True)
# Coordinates and lengths of ik/fk: within the scenario's MAX_MAGNITUDE (SI units).
_coordinate = _number(signed=True, maximum=MAX_MAGNITUDE)
_length = _number(maximum=MAX_MAGNITUDE)


def _path(text: str) -> str:
    """An argparse type: a path, not empty (``--out ""`` is an error, not "no output")."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a path, got {text!r}")
    return text


def _out_dir(args: argparse.Namespace):
    """The locked ``--out`` directory of a command (:func:`stewart_dnn.outputs.output_directory`,
    every rule checked before any work), or a no-op context when ``--out`` was not given."""
    from .outputs import output_directory

    if args.out is None:
        return contextlib.nullcontext(None)
    return output_directory(args.out, "--out", overwrite=args.overwrite,
                            command=args.command_line)


def _output_file(path: str, flag: str) -> None:
    """Make sure the file ``path`` can be written, before any work: its directory exists
    and takes a probe file, and ``path`` itself is not a directory."""
    from .outputs import os_error_message

    p = Path(path)
    try:
        if p.is_dir():
            raise ValueError(f"{flag} {path}: is a directory")
        parent = p.parent
        if not parent.is_dir():
            raise ValueError(f"{flag} {path}: no such directory {str(parent)!r}")
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise ValueError(f"{flag} {path}: cannot write there ({os_error_message(exc)})") \
            from None


def _progress_printer(label: str, enabled: bool):
    """Progress on stderr: one line redrawn on a terminal, else a line per 5 %."""
    if not enabled:
        return None
    if sys.stderr.isatty():
        def progress(frac: float) -> None:
            print(f"\r{label}: {100 * frac:5.1f} %", end="", file=sys.stderr, flush=True)

        return progress
    last = [-1]

    def progress_lines(frac: float) -> None:
        step = int(20 * frac)
        if step > last[0]:
            last[0] = step
            print(f"{label}: {100 * frac:5.1f} %", file=sys.stderr, flush=True)

    return progress_lines


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .errors import ScenarioError
    from .scenario import Scenario

    sc = Scenario.load(args.scenario)  # errors in the file stop here, before any computation
    if args.animate is not None and args.record == "metrics":
        raise ScenarioError("--animate: an animation needs the series (not --record metrics)")
    if args.animate is not None:  # a bad file name fails here, before the run
        from .animate import check_output

        check_output(args.animate)
        _output_file(args.animate, "--animate")
    with _out_dir(args) as out:  # locked until the run's files are written
        return _simulate_into(args, sc, out)


def _simulate_into(args: argparse.Namespace, sc, out: Path | None) -> int:
    from . import plots  # noqa: F401 (imported before the run: see _save_run)
    from .errors import Interrupted
    from .run import simulate

    show = args.progress or (not args.json and sys.stderr.isatty())
    try:
        res = simulate(sc, mode=args.mode, solver=args.solver, gain=args.gain, rate=args.rate,
                       eps=args.eps, eta=args.eta, duration=args.duration, plant=args.plant,
                       orientation_gain=args.orientation_gain, compare_exact=args.compare_exact,
                       record=args.record, progress=_progress_printer(sc.name, show))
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
            _print_json(res.summary())
        what = (f"the {res.metrics['samples']} samples reached" if res.status == "interrupted"
                else "the finished run")
        where = (f"; wrote {what} to {out} (status \"{res.status}\"; no figures"
                 + (", no animation" if args.animate else "") + ")") if out is not None \
            else "; nothing written (no --out)"
        print(f"stewart-dnn: {saving or res.message}{where}", file=sys.stderr)
        return 130
    if args.animate:
        from .animate import animate

        n = animate(res, args.animate)
        print(f"wrote {args.animate} ({n} frames)", file=sys.stderr)
    if args.json:
        _print_json(res.summary())
    else:
        print(f"{res.label}")
        for k, v in res.metrics.items():
            print(f"  {k:30s} {v:.6g}" if isinstance(v, float) else f"  {k:30s} {v}")
        if out is not None:
            print(f"wrote {out}")
    return _run_verdict(res, args.strict)


def _save_run(res, out: Path, figures: bool) -> None:
    """Save a run (its figures, or none). Everything it imports is imported before the run:
    a Ctrl-C during an import would leave a half-imported module that breaks the save made
    again after it."""
    from .plots import remove_figures, save_figures

    res.save(out)
    if figures:
        save_figures(res, out)
    else:  # none of another run beside this one's files
        remove_figures(out)


def _run_verdict(res, strict: bool) -> int:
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
        ("clipped_ticks", "ticks clipped to the limits"),
        ("max_iter_ticks", "ticks out of network steps"),
        ("invalid_input_ticks", "ticks refused (the measured pose was no pose; command zero)"),
        ("failed_ticks", "ticks failed (non-finite network state; command zero)"),
        ("singular_ticks", "ticks near a singularity")) if m.get(k, 0)]
    if m.get("max_bound_violation", 0.0) > 0:
        issues.append(f"legs driven beyond η by up to {m['max_bound_violation']:.3g} m/s (the "
                      "paper-faithful continuous network is not clipped)")
    if issues:
        print(f"stewart-dnn: warning: {'; '.join(issues)}", file=sys.stderr)
        return 3 if strict else 0
    return 0


def _cmd_animate(args: argparse.Namespace) -> int:
    from .animate import animate, check_output
    from .errors import Interrupted

    check_output(args.output)
    _output_file(args.output, "--output")
    try:
        n = animate(args.run_dir, args.output, renderer=args.renderer, fps=args.fps,
                    every=args.every)
    except Interrupted as exc:
        print(f"stewart-dnn: {exc}", file=sys.stderr)
        return 130
    print(f"wrote {args.output} ({n} frames)")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from .view.run import serve_run  # viser: imported by this command only

    serve_run(args.run_dir, port=args.port, host=args.host)
    return 0


def _cmd_live(args: argparse.Namespace) -> int:
    from .view.live import serve_live  # viser: imported by this command only

    serve_live(args.scenario, plant=args.plant, port=args.port, host=args.host,
               priority=args.priority)
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .errors import Interrupted
    from .report import check_readme, reproduce, update_readme

    # Both paths are checked before the runs (minutes of work) so no result is lost.
    if args.readme is not None:
        check_readme(args.readme)
    with _out_dir(args) as out:
        try:
            rows = reproduce(out, figures=not args.no_figures)
        except Interrupted as exc:  # the finished runs and a summary are written
            print((out / "summary.md").read_text(), end="")
            print(f"stewart-dnn: {exc}; the README was not updated" if args.readme is not None
                  else f"stewart-dnn: {exc}", file=sys.stderr)
            return 130
        if args.readme is not None:
            update_readme(args.readme, rows)
            print(f"updated the table in {args.readme}", file=sys.stderr)
        print((out / "summary.md").read_text(), end="")
    return 0


def _cmd_analyze(args: argparse.Namespace) -> int:
    from .analysis import (
        gravity_leg_forces,
        indices,
        leg_forces,
        reachability,
        speed_capability,
    )
    from .kinematics import actuator_coordinates, crank_margins
    from .pose import Pose

    g = _geometry_arg(args.geometry, scenario_files=True)
    pose = Pose.from_euler(args.euler_deg, position=args.position, degrees=True)
    P, R = pose.position[None], pose.rotation[None]
    r = actuator_coordinates(g, pose)
    idx = indices(g, P, R, length=args.length)
    cap = speed_capability(g, P, R, eta=args.eta, offset=args.offset,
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
        "speed_capability": {"eta_m_s": args.eta, "offset_m": list(args.offset or [0, 0, 0]),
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
        _print_json(out)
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
    print(f"  speed capability at η = {args.eta:g} {'rad/s' if g.is_rotary else 'm/s'}:")
    for k, v in out["speed_capability"].items():
        if k not in ("eta_m_s", "offset_m", "direction"):
            print(f"    {k:20s} {v:.6g}")
    label = "servo torques (N m)" if g.is_rotary else "leg forces (N)"
    if force in out:
        f = np.array(out[force])
        print(f"  {label:22s} {np.array2string(f, precision=4)}")
    if "gravity_" + force in out:
        print(f"  gravity {label} "
              f"{np.array2string(np.array(out['gravity_' + force]), precision=4)}")
    return 0


def _cmd_workspace(args: argparse.Namespace) -> int:
    from .analysis import workspace_bench
    from .geometry import Geometry

    g = _geometry_arg(args.geometry, scenario_files=True) if args.geometry else None
    if args.bench is not None:
        out = workspace_bench(args.bench, geometry=g, box=args.box)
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
    if args.box is None:
        raise ValueError("--box: required (XMIN XMAX YMIN YMAX ZMIN ZMAX, m) unless --bench")
    with _out_dir(args) as out:
        return _workspace_into(args, g or Geometry.paper(), out)


def _workspace_into(args: argparse.Namespace, g, out: Path | None) -> int:
    from .analysis import workspace_figures, workspace_grid
    from .pose import Pose

    R = Pose.from_euler(args.euler_deg, degrees=True).rotation
    wmap = workspace_grid(g, args.box, args.n, R, index=args.index, eta=args.eta,
                          offset=args.offset, length=args.length)
    vals = wmap.values[args.index][wmap.reachable]
    vals = vals[np.isfinite(vals)]
    print(f"{g.name or 'geometry'}: {wmap.reachable.size} points, "
          f"{100 * wmap.fraction_reachable:.1f} % reachable")
    if vals.size:
        print(f"  {args.index} over the reachable points: min {vals.min():.6g}, "
              f"median {np.median(vals):.6g}, max {vals.max():.6g}")
    else:
        print("  no reachable point in the box")
    if out is not None:
        from .outputs import atomic_path, staged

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
        print(f"wrote {out}/workspace.npz, slices.png, reachable3d.png, speed_gain.png")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import format_bench, format_rotary, main_json, rotary_ticks, run_bench

    if args.part == "rotary":
        q = rotary_ticks(ticks=args.ticks, runs=min(args.runs, 3))
        print(main_json({"rotary": q}) if args.json else "\n".join(format_rotary(q)[1:]))
        return 0
    if args.part == "solvers":
        from .compare import format_neural_ticks, neural_ticks

        q = neural_ticks(ticks=min(args.ticks, 300), runs=min(args.runs, 3))
        print(main_json({"solvers": q}) if args.json else format_neural_ticks(q))
        return 0
    r = run_bench(ticks=args.ticks, batch=tuple(args.batch), cold=not args.no_cold,
                  runs=args.runs, log=(lambda msg: None) if args.json else
                  (lambda msg: print(msg, file=sys.stderr, flush=True)))
    print(main_json(r) if args.json else format_bench(r))
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from .compare import markdown, run_compare
    from .outputs import write_text

    if args.doc is not None:
        _output_file(args.doc, "--doc")
    with _out_dir(args) as out:
        r = run_compare(args.scenarios, quick=args.quick,
                        log=(lambda msg: None) if args.json else
                        (lambda msg: print(msg, file=sys.stderr, flush=True)))
        figure = None
        from .compare import _plot_convergence

        if args.doc is not None:
            doc = Path(args.doc)
            figure = doc.with_name(doc.stem + "-kkt.png")
            _plot_convergence(r["convergence"], figure)
            write_text(doc, markdown(r, figure.name))
            print(f"wrote {doc} and {figure}", file=sys.stderr)
        if out is not None:
            from .result import dumps

            _plot_convergence(r["convergence"], out / "kkt.png")
            write_text(out / "compare.md", markdown(r, "kkt.png"))
            write_text(out / "compare.json", dumps(r))
        if args.json:
            from .result import dumps

            print(dumps(r))
        else:
            print(markdown(r, figure.name if figure else None))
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

    from .outputs import output_directory
    from .sweep import ProgressBar, SweepError, load_spec, require_extra, run_sweep
    from .sweep.run import check_workers

    for opt, v, least in (("--workers", args.workers, 1), ("--chunk", args.chunk, 1),
                          ("--baseline", args.baseline, 0)):
        if v is not None and v < least:
            raise SweepError(f"{opt}: expected an integer ≥ {least}, got {v}")
    check_workers(args.workers, "--workers")
    require_extra()
    spec = load_spec(args.spec)  # the file and every cell are checked before any work
    if args.workers is not None and (args.scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")):
        raise SweepError("--workers: sizes the local cluster; a running cluster has its own")
    out = args.out or f"sweep-{spec.name}"
    with output_directory(out, "--out", resume=args.resume, command=args.command_line,
                          hint="add --resume to continue the sweep in it"):
        try:
            rep = run_sweep(spec, out, scheduler=args.scheduler, workers=args.workers,
                            chunk=args.chunk, resume=args.resume, baseline=args.baseline,
                            progress=ProgressBar(f"sweep {spec.name}"))
        except KeyboardInterrupt:
            print(f"\ninterrupted: finished cells are saved in {out}/parts; run again with "
                  "--resume to continue", file=sys.stderr)
            return 130
    if args.json:
        _print_json(rep)
    else:
        loop = rep["loop_cells_per_s"]
        print(f"{rep['done']}/{rep['cells']} cells ({rep['failed']} not ok, {rep['skipped']} "
              f"skipped, {rep['lost']} lost) in {rep['wall_s']:.1f} s")
        if rep["cells_per_s"]:
            print(f"sweep: {rep['cells_per_s']:.3g} cells/s on {rep['cluster']}"
                  + (f"; plain loop over simulate: {loop:.3g} cells/s "
                     f"(ratio {rep['cells_per_s'] / loop:.2f})" if loop else ""))
        print(f"wrote {out}/results.parquet, results.csv, summary.md")
    for e in rep["lost_errors"]:
        print(f"lost: {e}", file=sys.stderr)
    return 1 if rep["lost"] else 0


def _cmd_compile(args: argparse.Namespace) -> int:
    from .warmup import STAGES, warm

    names = None if args.stage is None else args.stage
    print(f"compiling kernels for this machine into numba's cache ({len(names or STAGES)} "
          "stages; each is compiled once per machine and loaded afterwards)", file=sys.stderr)

    def report(i: int, n: int, name: str, seconds: float, cold: bool) -> None:
        what = "compiled" if cold else "cached"
        print(f"[{i}/{n}] {name}: {what} in {seconds:.1f} s", file=sys.stderr, flush=True)

    if args.profile:
        from .warmup import CompileProfile

        with CompileProfile() as prof:
            done = warm(names, report)
        print(f"{'exclusive s':>11} {'inclusive s':>11} {'count':>5}  kernel "
              "(process CPU time; exclusive includes re-optimising linked callees)")
        for name, excl, incl, n in prof.rows()[:args.profile]:
            print(f"{excl:11.2f} {incl:11.2f} {n:5d}  {name}")
    else:
        done = warm(names, report)
    total = sum(s for _, s, _ in done)
    print(f"done: {sum(c for *_, c in done)} of {len(done)} stages compiled, {total:.1f} s",
          file=sys.stderr)
    return 0


# The stages of stewart_dnn.warmup that each command compiles on first use, for the notice.
_STAGES_OF = {
    "ik": ("inverse kinematics",), "fk": ("forward kinematics",),
    "analyze": ("inverse kinematics",), "workspace": ("inverse kinematics",),
    "simulate": ("controller tick (network)", "kinematic plant", "sampled run"),
    "reproduce": ("controller tick (network)", "controller tick (exact, pinv)",
                  "kinematic plant", "sampled run", "continuous run"),
    "sweep": ("batch of runs",), "bench": ("controller tick (network)", "kinematic plant",
                                           "sampled run", "batch of runs"),
    "view": ("inverse kinematics",), "live": ("controller tick (network)", "kinematic plant"),
    "compare": ("controller tick (network)", "controller tick (exact, pinv)", "kinematic plant",
                "sampled run", "continuous run", "controller tick (neural solvers)",
                "neural solvers' runs"),
}


def _notice_if_cold(command: str) -> None:
    """One stderr line when the command is about to compile kernels (an empty numba cache:
    a new machine or a new version), so that a first run never sits silent."""
    stages = _STAGES_OF.get(command)
    if not stages:
        return
    from .warmup import cold_stages

    cold = cold_stages(stages)
    if cold:
        print("stewart-dnn: compiling kernels for this machine, once: "
              f"{', '.join(s.name for s in cold)} (later runs load them from numba's cache; "
              "`stewart-dnn compile` does this ahead)", file=sys.stderr, flush=True)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="stewart-dnn",
        description="Kinematic redundancy resolution for Stewart platforms "
        "(dual dynamic neural network, eq 33 of the paper).",
    )
    parser.add_argument("--version", action="version", version=f"stewart-dnn {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    ik = sub.add_parser("ik", help="leg lengths and Jacobian condition at a pose")
    ik.add_argument("--geometry", type=_path,
                    help="geometry file (.toml/.json, prismatic or rotary) or a preset "
                    "(paper, hobby); default: the paper's")
    ik.add_argument("--position", type=_coordinate, nargs=3, default=[0.0, 0.0, 1.0],
                    metavar=("X", "Y", "Z"), help="platform position, m (default 0 0 1)")
    ik.add_argument("--euler-deg", type=_coordinate, nargs=3, default=[0.0, 0.0, 0.0],
                    metavar=("TX", "TY", "TZ"), help="paper Euler angles (eq 8), degrees")
    ik.set_defaults(func=_cmd_ik)

    fk = sub.add_parser("fk", help="the pose for six leg lengths (Newton from the home pose)")
    fk.add_argument("lengths", type=_length, nargs="*", metavar="R",
                    help="six leg lengths, m (a prismatic geometry)")
    fk.add_argument("--servo-deg", type=_coordinate, nargs=6, metavar="Q",
                    help="six servo angles, degrees (a rotary geometry, instead of R)")
    fk.add_argument("--geometry", type=_path,
                    help="geometry file (.toml/.json, prismatic or rotary) or a preset "
                    "(paper, hobby); default: the paper's")
    fk.set_defaults(func=_cmd_fk)

    sim = sub.add_parser("simulate", help="run one scenario (circle, infinity, square or a file)")
    sim.add_argument("scenario", help="circle | infinity | square | path/to/scenario.toml")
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
    sim.add_argument("--gain", type=_nonneg, help="K (1/s) of α = ṗd + K(pd − p)")
    sim.add_argument("--rate", type=_positive, help="control / sample rate, Hz")
    sim.add_argument("--eps", type=_positive, help="network scaling factor ε, s")
    sim.add_argument("--eta", type=_positive, help="leg-speed bound η, m/s")
    sim.add_argument("--duration", type=_positive, help="run length, s")
    sim.add_argument("--orientation-gain", type=_nonneg, metavar="K",
                     help="k (1/s) of the preferred rotation rate back to the initial "
                     "rotation (note 9 of docs/paper-notes.md; default: the scenario's, 0)")
    sim.add_argument("--plant", choices=["kinematic", "mujoco"],
                     help="what the commands drive: ideal legs, or the MuJoCo physics model "
                     "(sampled only; default: the scenario's)")
    sim.add_argument("--out", type=_path, help="directory for series, metrics and figures "
                     "(a new or empty one, unless --overwrite)")
    sim.add_argument("--overwrite", action="store_true",
                     help="write into an existing, non-empty --out (its files of the same "
                     "names are replaced)")
    sim.add_argument("--animate", type=_path, metavar="FILE", help="also write a 3-D "
                     "animation (.gif, or .mp4 with ffmpeg)")
    sim.add_argument("--compare-exact", choices=["all", "sampled", "off"],
                     help="sampled network runs: also solve the ticks' QPs exactly (daqp) "
                     "for max_gap_to_exact: every tick, every tick up to 10⁴ and 10⁴ evenly "
                     "spaced ones of a longer run (default), or none")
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
    sim.set_defaults(func=_cmd_simulate)

    ani = sub.add_parser("animate", help="3-D animation of a saved run (simulate --out DIR)")
    ani.add_argument("run_dir", type=_path, metavar="RUN_DIR",
                     help="a directory written by --out")
    ani.add_argument("-o", "--output", type=_path, default="run.gif",
                     help="output file, .gif or .mp4 (needs ffmpeg); default run.gif")
    ani.add_argument("--renderer", choices=["matplotlib", "mujoco"], default="matplotlib",
                     help="matplotlib (everywhere) or MuJoCo's offscreen renderer "
                     "(EGL/OSMesa; MUJOCO_GL chooses)")
    ani.add_argument("--fps", type=_number(maximum=1000.0), default=20.0,
                     help="frames per second (20)")
    ani.add_argument("--every", type=_count(1, 10**9),
                     help="samples per frame (default: real time)")
    ani.set_defaults(func=_cmd_animate)

    viw = sub.add_parser("view", help="a saved run (simulate --out DIR) in the browser: 3-D, "
                         "time slider, error / leg speed / status plots (the 'view' extra)")
    viw.add_argument("run_dir", type=_path, metavar="RUN_DIR",
                     help="a directory written by --out")
    viw.add_argument("--port", type=_count(0, 65535), default=8080,
                     help="port of the page (default 8080; 0: a free one)")
    viw.add_argument("--host", default="127.0.0.1",
                     help="address to serve on (default 127.0.0.1; 0.0.0.0 for every one)")
    viw.set_defaults(func=_cmd_view)

    liv = sub.add_parser("live", help="the controller running live, steered from the browser: "
                         "drag the target, tune η, K, the orientation gain (the 'view' extra)")
    liv.add_argument("scenario", help="circle | infinity | square | path/to/scenario.toml")
    liv.add_argument("--plant", choices=["kinematic", "mujoco"], default="kinematic",
                     help="what the commands drive (default kinematic: ideal legs)")
    liv.add_argument("--port", type=_count(0, 65535), default=8080,
                     help="port of the page (default 8080; 0: a free one)")
    liv.add_argument("--host", default="127.0.0.1",
                     help="address to serve on (default 127.0.0.1; 0.0.0.0 for every one)")
    liv.add_argument("--priority", choices=["auto", "realtime", "high", "normal"],
                     default="auto",
                     help="scheduling priority of the loop's own process (default auto: "
                          "SCHED_FIFO where allowed, else nice -10 where allowed, else "
                          "normal; realtime or high that is not allowed: an error)")
    liv.set_defaults(func=_cmd_live)

    rep = sub.add_parser("reproduce", help="the paper's experiments, baselines and a table")
    rep.add_argument("--out", type=_path, default="reproduce-out",
                     help="output directory (a new or empty one, unless --overwrite)")
    rep.add_argument("--overwrite", action="store_true",
                     help="write into an existing, non-empty --out")
    rep.add_argument("--readme", type=_path,
                     help="also rewrite the table between the markers in this file")
    rep.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    rep.set_defaults(func=_cmd_reproduce)

    from .analysis import INDEX_NAMES

    an = sub.add_parser("analyze", help="indices, leg forces and speed capability at one pose")
    an.add_argument("--geometry", type=_path, help="geometry or scenario file (.toml/.json, "
                    "prismatic or rotary) or a preset (paper, hobby); default: the paper's")
    an.add_argument("--position", type=float, nargs=3, required=True, metavar=("X", "Y", "Z"),
                    help="platform position, m")
    an.add_argument("--euler-deg", "--euler", type=float, nargs=3, default=[0.0, 0.0, 0.0],
                    metavar=("TX", "TY", "TZ"), help="paper Euler angles (eq 8), degrees")
    an.add_argument("--wrench", type=float, nargs=6, metavar=("FX", "FY", "FZ", "MX", "MY", "MZ"),
                    help="wrench the legs must exert on the platform: N, then N m about the "
                    "platform origin (base frame)")
    an.add_argument("--mass", type=_positive, help="payload mass, kg (gravity leg forces)")
    an.add_argument("--com", type=float, nargs=3, metavar=("X", "Y", "Z"),
                    help="payload centre of mass in the platform frame, m (default origin)")
    an.add_argument("--eta", type=_positive, default=0.25,
                    help="leg-speed bound η, m/s (default 0.25, the paper's)")
    an.add_argument("--offset", type=float, nargs=3, metavar=("X", "Y", "Z"),
                    help="end-effector point e' in the platform frame, m (default origin)")
    an.add_argument("--direction", type=float, nargs=3, metavar=("DX", "DY", "DZ"),
                    help="also the reachable speed along this direction")
    an.add_argument("--length", type=_positive, default=1.0,
                    help="characteristic length L (m) scaling the rotational columns of the "
                    "Jacobian for the indices (default 1)")
    an.add_argument("--json", action="store_true", help="print one JSON object")
    an.set_defaults(func=_cmd_analyze)

    ws = sub.add_parser("workspace", help="reachable workspace and an index on a grid: NPZ "
                        "and figures")
    ws.add_argument("--geometry", type=_path, help="geometry or scenario file (.toml/.json, "
                    "prismatic or rotary) or a preset (paper, hobby); default: the paper's")
    ws.add_argument("--box", type=float, nargs=6,
                    metavar=("XMIN", "XMAX", "YMIN", "YMAX", "ZMIN", "ZMAX"),
                    help="the box of positions, m")
    ws.add_argument("--n", type=_count(1, 100_000), default=41,
                    help="grid points per axis (default 41)")
    ws.add_argument("--euler-deg", "--euler", type=float, nargs=3, default=[0.0, 0.0, 0.0],
                    metavar=("TX", "TY", "TZ"),
                    help="platform orientation, paper Euler angles (eq 8), degrees")
    ws.add_argument("--index", choices=INDEX_NAMES, default="condition",
                    help="index per point (default condition)")
    ws.add_argument("--eta", type=_positive, default=0.25,
                    help="leg-speed bound η for the speed indices, m/s (default 0.25)")
    ws.add_argument("--offset", type=float, nargs=3, metavar=("X", "Y", "Z"),
                    help="end-effector point e' in the platform frame, m (default origin)")
    ws.add_argument("--length", type=_positive, default=1.0,
                    help="characteristic length L (m) for the Jacobian indices (default 1)")
    ws.add_argument("--out", type=_path, help="directory for workspace.npz and the figures "
                    "(a new or empty one, unless --overwrite)")
    ws.add_argument("--overwrite", action="store_true",
                    help="write into an existing, non-empty --out")
    ws.add_argument("--bench", type=_count(1, 100_000_000), nargs="?", const=1_000_000,
                    metavar="N",
                    help="time a map of N poses (default 10⁶) against a per-pose Python loop")
    ws.set_defaults(func=_cmd_workspace)

    swp = sub.add_parser("sweep", help="a parameter sweep on Dask (a sweep file or a shipped "
                         "one: feasibility, gains, tolerance)")
    swp.add_argument("spec", help="feasibility | gains | tolerance | path/to/sweep.toml")
    swp.add_argument("--out", type=_path, help="output directory (default: sweep-NAME)")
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
    ben.add_argument("--runs", type=_count(1, 100), default=5,
                     help="fresh runs of each per-tick loop (default 5; the 'work p99' is "
                     "over each tick's fastest run)")
    ben.add_argument("--no-cold", action="store_true",
                     help="skip the cold-start (empty numba cache) measurement")
    ben.add_argument("--json", action="store_true", help="print one JSON object")
    ben.add_argument("--part", choices=["all", "rotary", "solvers"], default="all",
                     help="all parts (default), or only (i): a rotary tick against a "
                     "prismatic one, or only (k): every solver's tick against the network's")
    ben.set_defaults(func=_cmd_bench)

    cmp_ = sub.add_parser("compare", help="every solver of eq (23) on the paper's experiments: "
                          "a measured Table I, the penalty σ study, the paper's claims tested")
    cmp_.add_argument("--scenarios", nargs="+", choices=["circle", "infinity", "square"],
                      default=["circle", "infinity", "square"], help="default: all three")
    cmp_.add_argument("--out", type=_path, help="also write compare.md, compare.json and "
                      "kkt.png into this directory (a new or empty one, unless --overwrite)")
    cmp_.add_argument("--overwrite", action="store_true",
                      help="write into an existing, non-empty --out")
    cmp_.add_argument("--doc", type=_path, help="write the document (e.g. docs/compare.md) and "
                      "its figure beside it")
    cmp_.add_argument("--json", action="store_true", help="print one JSON object")
    cmp_.add_argument("--quick", action="store_true",
                      help="0.1-s runs, σ up to 1e4, 10⁴ steps of convergence (a check)")
    cmp_.set_defaults(func=_cmd_compare)

    from .warmup import STAGES

    com = sub.add_parser("compile", help="compile the kernels into numba's cache now, with "
                         "progress (a fresh machine's first run does it otherwise)")
    com.add_argument("--stage", choices=[s.name for s in STAGES], action="append",
                     help="only this stage (repeatable; default: all)")
    com.add_argument("--profile", type=_count(1, 1000), nargs="?", const=25, default=0,
                     metavar="N", help="print the N kernels that took longest to compile "
                     "(default 25; meaningful with an empty cache, e.g. a fresh "
                     "NUMBA_CACHE_DIR)")
    com.set_defaults(func=_cmd_compile)
    return parser


def _sigterm(signum: int, frame: object) -> None:
    """SIGTERM stops a command as Ctrl-C does: the run so far is kept, exit 130."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        before = signal.signal(signal.SIGTERM, _sigterm)
    except ValueError:  # not the main thread: leave signals alone
        before = None
    try:
        return _main(argv)
    except KeyboardInterrupt as exc:
        print(f"stewart-dnn: {str(exc) or 'interrupted'}", file=sys.stderr)
        return 130
    finally:
        if before is not None:
            signal.signal(signal.SIGTERM, before)


def _main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    args.command_line = shlex.join(["stewart-dnn", *argv])  # for the output lock's holder
    from .errors import StewartDnnError
    from .outputs import os_error_message

    try:
        _notice_if_cold(args.command)
        return int(args.func(args))
    except OSError as exc:  # "PATH: what is wrong", not "[Errno 36] File name too long"
        print(f"stewart-dnn: error: {os_error_message(exc)}".splitlines()[0], file=sys.stderr)
        return 2
    except (StewartDnnError, ValueError) as exc:
        print(f"stewart-dnn: error: {exc}".splitlines()[0], file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
