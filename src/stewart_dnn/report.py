"""``reproduce``: the paper's Sec. VII, faithfully and as a sampled controller, with baselines.

Runs (see :data:`RUNS`): the three scenarios paper-faithfully (continuous, K = 0); each as a
1 kHz sampled controller with feedback using the network, the exact QP and the pinv
baseline; and a "tight bound" circle (η = 0.22 m/s, where the bound is active), including
one sampled run of the pure network dynamics (no polish) to show what the budget buys; and
the sampled network on the MuJoCo plant (mass, gravity, servo lag) for the three scenarios.
Writes ``summary.json``, ``summary.md``, every run's series, metrics and figures, and one
animation per paper scenario (``animations/<scenario>.gif``, of its MuJoCo run). A Ctrl-C
keeps the runs finished (and the one under way, up to its tick reached) and writes a summary
that marks the rest as not run.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .errors import Interrupted
from .metrics import AFTER_SETTLE
from .outputs import lock_directory, staged, write_text
from .plots import remove_figures, save_figures
from .result import dumps
from .run import simulate
from .scenario import PAPER_SCENARIOS, Scenario

__all__ = ["RUNS", "Run", "reproduce", "markdown_table", "README_BEGIN", "README_END",
           "README_COLUMNS", "update_readme", "check_readme"]

TIGHT_ETA = 0.22  # m/s: below the circle's unconstrained peak leg speed (≈0.239 m/s)
# Our targets for the sampled controller with feedback (the issue's, not the paper's).
SAMPLED_TARGET_M = {"circle": 1e-4, "infinity": 1e-4, "square": 1e-3}
# On the MuJoCo plant (issue 9): error after the plant has settled under gravity (0.3 s).
MUJOCO_TARGET_M = {"circle": 2e-4, "infinity": 2e-4, "square": 1e-3}
MUJOCO_CONSTRAINT_TARGET_M = 1e-4  # and the loop closures must hold to this (m)
# Animations in reproduce: 10 frames per simulated second, played in real time.
ANIMATION_FPS = 10.0


@dataclass(frozen=True)
class Run:
    scenario: str
    mode: str
    solver: str
    overrides: dict = field(default_factory=dict)
    note: str = ""
    plant: str = "kinematic"

    @property
    def tight(self) -> bool:
        return "eta" in self.overrides


def _runs() -> list[Run]:
    runs = [Run(s, "continuous", "dnn", note="paper-faithful") for s in
            ("circle", "infinity", "square")]
    for s in ("circle", "infinity", "square"):
        runs += [Run(s, "sampled", solver) for solver in ("dnn", "exact", "pinv")]
    tight = {"eta": TIGHT_ETA}
    runs += [
        Run("circle", "continuous", "dnn", tight, "tight bound"),
        Run("circle", "sampled", "dnn", tight, "tight bound"),
        Run("circle", "sampled", "exact", tight, "tight bound"),
        Run("circle", "sampled", "pinv", tight, "tight bound"),
        Run("circle", "sampled", "dnn", {**tight, "polish": False},
            "tight bound, pure dynamics"),
    ]
    runs += [Run(s, "sampled", "dnn", note="MuJoCo plant", plant="mujoco")
             for s in ("circle", "infinity", "square")]
    return runs


RUNS = _runs()


def _target(run: Run, scenario: Scenario) -> tuple[float | None, str, str]:
    """(bound, which error metric it applies to, where it comes from)."""
    if run.mode == "continuous":
        return scenario.paper_max_error_m, "max_error_m", "paper"
    if run.solver == "pinv" or run.overrides.get("polish") is False:
        return None, "", ""
    if run.plant == "mujoco":
        return MUJOCO_TARGET_M[run.scenario], AFTER_SETTLE, "ours"
    return SAMPLED_TARGET_M[run.scenario], "max_error_after_transient_m", "ours"


def reproduce(out: str | Path = "reproduce-out", runs: list[Run] | None = None,
              figures: bool = True, log: Callable[[str], None] | None = None,
              animations: bool = True) -> list[dict]:
    """Run ``runs`` (default :data:`RUNS`), write everything under ``out``; return the rows.

    With ``animations``, each paper scenario's run on the MuJoCo plant (or, without one, its
    first sampled run) is animated to ``out/animations/<scenario>.gif``. ``out`` is locked
    while it is written (:mod:`stewart_dnn.outputs`). On Ctrl-C the runs so far are kept,
    the summary is written with the rest marked ``"not run"``, and
    :class:`~stewart_dnn.errors.Interrupted` is raised with the rows as its ``result``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with lock_directory(out):
        return _reproduce(out, RUNS if runs is None else runs, figures,
                          log or (lambda msg: print(msg, file=sys.stderr, flush=True)),
                          animations)


def _reproduce(out: Path, runs: list[Run], figures: bool, log: Callable[[str], None],
               animations: bool) -> list[dict]:
    rows: list[dict] = []
    t0 = time.perf_counter()
    to_animate: dict[str, Path] = {}
    stopped = ""
    for i, run in enumerate(runs, 1):
        log(f"[{i}/{len(runs)}] {_describe(run)} ...")
        res = None
        try:
            res = _simulate(run)
        except Interrupted as exc:  # keep the ticks reached, if any
            stopped, res = str(exc), exc.result
        except KeyboardInterrupt:  # before this run had computed anything
            stopped = "interrupted"
        if res is not None:
            try:
                run_dir = _save(out, run, res, figures and res.status != "interrupted")
            except KeyboardInterrupt:  # the run is computed: keep it, without figures
                stopped = stopped or "interrupted while saving"
                run_dir = _save(out, run, res, False)
            row = _row(out, run, res, run_dir)
            rows.append(row)
            if run.scenario in PAPER_SCENARIOS and run.mode == "sampled" and (
                    run.plant == "mujoco" or run.scenario not in to_animate):
                to_animate[run.scenario] = run_dir
            log(f"      max error {row['metrics']['max_error_m']:.3g} m, max|τ|/η "
                f"{row['tau_over_eta']:.3f}, {row['metrics']['wall_s']:.1f} s")
        if stopped:
            break
    if animations and to_animate and not stopped:
        from .animate import animate

        for name, run_dir in to_animate.items():
            gif = out / "animations" / f"{name}.gif"
            try:
                n = animate(run_dir, gif, fps=ANIMATION_FPS)
            except KeyboardInterrupt as exc:
                stopped = str(exc) or "interrupted while writing the animations"
                break
            log(f"      animation of {run_dir.name}: {gif} ({n} frames)")
            for row in rows:
                if row["dir"] == str(run_dir.relative_to(out)):
                    row["animation"] = str(gif.relative_to(out))
    done = len(rows)
    if stopped:
        rows += [_not_run(run) for run in runs[done:]]
    with staged() as stage:  # both or neither
        stage.path(out / "summary.json").write_text(dumps(rows, indent=2) + "\n")
        stage.path(out / "summary.md").write_text(
            (f"Interrupted ({stopped}): {sum(r['status'] == 'not run' for r in rows)} of "
             f"{len(rows)} runs not run.\n\n" if stopped else "") + markdown_table(rows) + "\n")
    if stopped:
        log(f"interrupted: {done} of {len(runs)} runs kept; wrote {out}/summary.md")
        raise Interrupted(rows, f"{stopped}; the finished runs and a summary are in {out}")
    log(f"done: {len(rows)} runs in {time.perf_counter() - t0:.0f} s; wrote {out}/summary.md")
    return rows


def _describe(run: Run) -> str:
    return (f"{run.scenario} {run.mode} {run.solver} "
            f"{' '.join(f'{k}={v}' for k, v in run.overrides.items())}"
            f"{'' if run.plant == 'kinematic' else ' plant=' + run.plant}")


def _simulate(run: Run):
    # The gap column is the comparison on every tick (simulate's default compares a
    # sample of a long run's ticks; these runs are short, and the table says "max").
    return simulate(Scenario.load(run.scenario), mode=run.mode, solver=run.solver,
                    plant=run.plant, compare_exact=run.solver == "dnn" and run.mode == "sampled",
                    **run.overrides)


def _label(run: Run, res) -> str:
    return res.label + ("-pure" if run.overrides.get("polish") is False else "")


def _save(out: Path, run: Run, res, figures: bool) -> Path:
    run_dir = out / "runs" / _label(run, res)
    res.save(run_dir)
    if figures:
        save_figures(res, run_dir)
    else:
        remove_figures(run_dir)  # none of an earlier run beside this one's files
    return run_dir


def _row(out: Path, run: Run, res, run_dir: Path) -> dict:
    bound, metric, source = _target(run, res.scenario)
    row = res.summary()
    m = res.metrics
    row.update({
        "label": _label(run, res), "note": run.note, "target_m": bound,
        "target_metric": metric, "target_source": source,
        "paper_quote": res.scenario.paper_quote if source == "paper" else "",
        "meets_target": None if bound is None else bool(
            m[metric] < bound and m.get("max_constraint_error_m", 0.0)
            < MUJOCO_CONSTRAINT_TARGET_M),
        "exceeds_eta": bool(m["max_abs_tau"] > m["eta"] * (1 + 1e-6)),
        "tau_over_eta": m["max_abs_tau"] / m["eta"],
        "dir": str(run_dir.relative_to(out)),
        "plant": run.plant,
    })
    return row


def _not_run(run: Run) -> dict:
    """The summary row of a run that an interrupt left out."""
    return {"scenario": run.scenario, "mode": run.mode, "solver": run.solver,
            "plant": run.plant, "note": run.note, "overrides": dict(run.overrides),
            "status": "not run", "label": _describe(run).strip()}


def _fmt(v, spec: str = ".3g") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    return format(v, spec)


# The summary's columns: (header, what the cell holds); the README's table keeps the first
# ones that say whether a run met its target (README_COLUMNS), the summary all.
_COLUMNS = ("scenario", "plant", "mode", "solver", "K (1/s)", "η (m/s)", "max error (m)",
            "after 0.1 s (m)", "after 0.3 s (m)", "target (m)", "met", "max\\|τ\\|/η",
            "bound violation (m/s)", "clipped ticks", "max gap to exact",
            "constraint error (m)", "mean iters", "wall (s)")
README_COLUMNS = ("scenario", "plant", "mode", "solver", "K (1/s)", "η (m/s)", "max error (m)",
                  "after 0.1 s (m)", "target (m)", "met", "max\\|τ\\|/η", "clipped ticks")


def _cells(r: dict) -> list[str]:
    m = r["metrics"]
    after = {"max_error_m": "", "max_error_after_transient_m": " after 0.1 s",
             AFTER_SETTLE: " after 0.3 s"}.get(r["target_metric"], "")
    closure = (f", constraint < {MUJOCO_CONSTRAINT_TARGET_M:g}"
               if r.get("plant", "kinematic") == "mujoco" else "")
    target = ("–" if r["target_m"] is None
              else f"< {r['target_m']:g}{after}{closure} ({r['target_source']})")
    met = ("interrupted" if r.get("status") == "interrupted"
           else {None: "–", True: "yes", False: "**no**"}[r["meets_target"]])
    tau = _fmt(r["tau_over_eta"], ".3f") + (" (exceeds)" if r["exceeds_eta"] else "")
    solver = r["solver"] + (" (pure)" if "pure" in r["note"] else "")
    iters = _fmt(m.get("mean_iterations"), ".1f") if r["solver"] == "dnn" else "–"
    return [r["scenario"], r.get("plant", "kinematic"), r["mode"], solver, f"{r['gain']:g}",
            f"{r['eta']:g}", _fmt(m["max_error_m"]), _fmt(m["max_error_after_transient_m"]),
            _fmt(m.get(AFTER_SETTLE)), target, met, tau, _fmt(m["max_bound_violation"]),
            str(m["clipped_ticks"]), _fmt(m.get("max_gap_to_exact")),
            _fmt(m.get("max_constraint_error_m")), iters, _fmt(m["wall_s"], ".1f")]


def markdown_table(rows: list[dict], columns: tuple[str, ...] = _COLUMNS) -> str:
    """The summary table: ours vs the paper (and vs our targets for the sampled runs), in
    ``columns`` (default all; :data:`README_COLUMNS` for the README's)."""
    keep = [_COLUMNS.index(c) for c in columns]
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        if r.get("status") == "not run":
            cells = [r["scenario"], r["plant"], r["mode"], r["solver"],
                     "not run (interrupted)"] + [""] * (len(_COLUMNS) - 5)
        else:
            cells = _cells(r)
        lines.append("| " + " | ".join(cells[i] for i in keep) + " |")
    return "\n".join(lines)


README_BEGIN = "<!-- reproduce:begin (written by `stewart-dnn reproduce --readme`) -->"
README_END = "<!-- reproduce:end -->"


def check_readme(readme: str | Path) -> Path:
    """Check, before any run, that :func:`update_readme` can rewrite ``readme``: an existing
    UTF-8 file with both reproduce markers that can be opened for writing. A ``ValueError``
    naming the path otherwise."""
    path = Path(readme)
    if not path.is_file():
        raise ValueError(f"readme {path}: no such file" if not path.exists()
                         else f"readme {path}: not a regular file")
    try:
        text = path.read_text(encoding="utf-8")
        with path.open("a", encoding="utf-8"):  # appends nothing; fails where it cannot write
            pass
    except UnicodeDecodeError:
        raise ValueError(f"readme {path}: not UTF-8 text") from None
    except OSError as exc:
        raise ValueError(f"readme {path}: cannot rewrite it ({exc.strerror or exc})") from None
    if README_BEGIN not in text or README_END not in text:
        raise ValueError(f"readme {path}: no reproduce markers ({README_BEGIN} ... {README_END})")
    return path


def update_readme(readme: str | Path, rows: list[dict]) -> None:
    """Replace the block between the reproduce markers in ``readme`` with the table."""
    path = check_readme(readme)
    text = path.read_text(encoding="utf-8")
    head, rest = text.split(README_BEGIN, 1)
    _, tail = rest.split(README_END, 1)
    write_text(path, f"{head}{README_BEGIN}\n{markdown_table(rows, README_COLUMNS)}\n"
                     f"{README_END}{tail}")
