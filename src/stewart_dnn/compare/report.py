"""``docs/compare.md`` from :func:`~stewart_dnn.compare.run_compare`'s dict
(:func:`markdown`), and the README's short version (:func:`readme_summary`)."""

from __future__ import annotations

import math
from typing import Any

from .rows import EXACT_GAP, EXACT_SAMPLES, TRANSIENT_EPS, label


def cell(v: Any, spec: str = ".2e") -> str:
    """A table cell: ``v`` formatted by ``spec``, or "–" when missing or not finite."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return format(v, spec)


def _intro(r: dict) -> list[str]:
    return [
        "# The paper's comparisons, measured", "",
        "Written by `stewart-dnn compare --doc docs/compare.md`"
        + (" (--quick: 0.1-s runs, smaller budgets)" if r["quick"] else "")
        + "; every number below is that command's. The solvers and their equations: "
        "[neural-solvers.md](neural-solvers.md).", "",
        "## Table I, measured", "",
        "Paper's claims (Table I): this paper — optimality **yes**, online, pre-training "
        "**no**, compliance **yes**, precision **high**; sliding mode (Chen & Fu: [37] in the "
        "paper's text, [39] in its Table I, which numbers the rival methods [37]–[40] where "
        "the text uses [35]–[38]) — optimality no, online, no training, compliance **no**, "
        "precision high. Each run is compared with daqp's optimum of the QP at the pose it "
        f"reached ({EXACT_SAMPLES} samples). Eq (33) runs twice when sampled: **pure** (the "
        "paper's network alone: no polish, no relaxation) and **polished** (ours: once the "
        "clamping pattern settles, the rest point is solved for directly); the paper's "
        "claims are judged on the pure one. Continuous, eq (33) is the ODE itself (no "
        "polish exists there). Sampled runs: 1 kHz, K = 50 1/s, warm start, the scenario's "
        "budget (5000 Euler steps) and tolerance (1e-9); **at rest** is the share of ticks "
        "on which the network met its own stopping rule (eq 24's residual, or ‖∇E_σ‖∞ for "
        "the penalty networks) before that budget, and the gap beside it is over the "
        "compared samples among those ticks. Continuous: LSODA, K = 0, as the paper, "
        "from rest, measured from "
        f"{TRANSIENT_EPS:g}ε on (the start-up excluded; max tracking error over the whole "
        "run). µs/tick is the loop's wall time per tick (controller and plant): the "
        "networks run in the compiled loop, the exact QP and the pseudo-inverse through "
        "the Controller's Python path (its overhead included); the kernel-only cost of one "
        "network step is `stewart-dnn bench`'s part (k). The simplified dual network's "
        "output layer solves its equality rows (a Cholesky factor, each tick), so its steps "
        "are not like-for-like with the others'; its flops a tick show that factor. **flops "
        "a tick**: the solver's part of one sampled tick at its mean steps, counted from its "
        "algorithm and the QP's sizes (`compare.flops`: eq (33)'s polish solves not counted; "
        "the exact QP has no fixed count).", "",
        "| # | scenario | mode | method | max\\|τ\\|/η (compliance) | max\\|τ − τ*\\| (m/s) "
        "| at rest (share of ticks) | max\\|τ − τ*\\| at rest | max rel. objective gap "
        "| max tracking error (m) | mean / max steps a tick | µs a tick | flops a tick "
        "| training |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]


def _table(r: dict) -> list[str]:
    lines = []
    for i, x in enumerate(r["rows"]):
        name = label(x["method"], x.get("polish"))
        head = f"| {i} | {x['scenario']} η={x['eta']:g} | {x['mode']} | {name} "
        if x.get("status") == "failed":
            lines.append(head + f"| **the run failed: {x['message']}** | – | – | – | – | – "
                         "| – | – | – | none |")
            continue
        steps = (f"{x['mean_iterations']:.1f} / {x['max_iterations']}"
                 if x["mode"] == "sampled" and x["method"] not in ("exact", "pinv",
                                                                   "sliding_mode")
                 else (f"{x.get('ode_evaluations', 0)} ODE evals" if x["mode"] == "continuous"
                       else "–"))
        if x.get("ode_restarts"):  # stalled at a jump of the reference, started again past it
            steps += f", {x['ode_restarts']} restarts past a corner"
        if x.get("status") == "interrupted":
            steps += (f"; **the ODE solver stalled: stopped at t = {x['t_reached']:.3f} s** "
                      f"(of the run's samples, those reached are measured)")
        rest = x.get("rest_fraction")
        lines.append(head + f"| {x['tau_over_eta']:.4f} | {cell(x['max_gap_tau'])} "
                     f"| {cell(rest, '.3f')} | {cell(x.get('max_gap_tau_at_rest'))} "
                     f"| {cell(x['max_rel_objective_gap'])} | {cell(x['max_error_m'])} | {steps} "
                     f"| {x['us_per_tick']:.0f} | {cell(x.get('flops_per_tick'), '.3g')} "
                     f"| {x['training']} |")
    for item in r["learned"]:
        lines.append(f"| – | – | – | {item['method']} | not simulated | – | – | – | – | – | – "
                     f"| – | – | {item['training']} |")
    return lines


def _sigma(r: dict) -> list[str]:
    sig = r["sigma"]
    lines = ["", "## The penalty method: gap against σ, beside its stiffness", "",
             "One tick's QP (the tight circle, η = 0.22 m/s, the bound active). The step is "
             "the largest Euler step that keeps gradient descent on the penalised objective "
             "decreasing (1/λ_max of its Hessian bound); steps to the rest point "
             "(‖∇E_σ‖∞ ≤ max(1e-11, 1e-14 σ), the gradient's round-off growing with σ), "
             "warm from the previous σ's rest point (continuation) and from rest (zero "
             f"state), within {sig.get('max_iter', 0):.0e} steps. The dual network's gap on "
             f"the same QP: {sig['dnn_gap_tau']:.2e} m/s.", "",
             "| σ | max\\|τ − τ*\\| (m/s) | rel. objective gap | constraint violation "
             "| Euler step (t/ε) | time step ε·s (s) | steps from the previous tick's rest "
             "| steps from zero | steps from the previous σ's rest |",
             "|---|---|---|---|---|---|---|---|---|"]
    for x in sig["rows"]:
        prev = (f"{x['steps_from_previous']} ({x['status_from_previous']})"
                if "steps_from_previous" in x else "–")
        lines.append(f"| {x['sigma']:g} | {x['gap_tau']:.3e} | {x['rel_objective_gap']:.3e} "
                     f"| {x['violation']:.3e} | {x['step_phi']:.3e} | {x['step_s']:.3e} "
                     f"| {prev} | {x['steps_from_rest']} ({x['status_from_rest']}) "
                     f"| {x['steps']} ({x['status']}) |")
    prev = sig.get("steps_exponent_from_previous")
    cold, warm = sig.get("steps_exponent_from_rest"), sig.get("steps_exponent_warm")
    decade = prev is not None and 0.8 <= prev <= 1.2
    lines += ["", f"Fitted: gap ∝ σ^{sig['gap_exponent']:.3f} (σ ≥ 1000), step ∝ "
              f"σ^{sig['step_exponent']:.3f}; steps to rest (σ ≥ 100, the runs that reached "
              f"it) ∝ σ^{cell(prev, '.2f')} from the previous tick's rest point (the loop's warm "
              f"start), σ^{cell(cold, '.2f')} from zero, σ^{cell(warm, '.2f')} from the previous "
              "σ's" + (": from the previous tick, each decade of accuracy costs a decade of "
                       "steps. From zero (Λ = I, π̇_r = 0 on this rig) the directions the "
                       "constraints leave free start at their rest value and are never "
                       "excited, and continuation over σ starts each run at a nearby rest "
                       "point: both hide the cost." if decade else "."), ""]
    return lines


def _stability(r: dict) -> list[str]:
    st = r.get("stability")
    if not st:
        return []
    lines = ["## Equal steps: each network at the same share of its own stability limit", "",
             "The same tick's QP. Each network's Euler stability limit is measured by "
             f"bisection (from rest, {st['probe_steps']} steps; bounded or not); then each "
             f"runs from rest at {st['fraction']:g} × its own limit to its stopping rule "
             f"({st['tol']:g}), within {st['budget']:.0e} steps. The sampled runs above keep "
             "each network's default step (the column 'default / limit' says how far that "
             "is from equal); `compare --equal-steps` also runs them at this share of each "
             "network's limit.", "",
             "| network | default step | measured limit | default / limit | step used "
             "| steps to rest | at rest | max\\|τ − τ*\\| (m/s) |",
             "|---|---|---|---|---|---|---|---|"]
    for k, x in st["networks"].items():
        lines.append(f"| {label(k, False)} | {x['default_step']:.3e} | {cell(x['limit'], '.3e')} "
                     f"| {x['default_over_limit']:.3f} | {x['step']:.3e} | {x['steps']} "
                     f"| {'yes' if x['at_rest'] else '**no** (budget)'} | {x['gap_tau']:.2e} |")
    return lines + [""]


def equal_steps_table(r: dict) -> list[str]:
    """The rows of ``compare --equal-steps`` (none without them): every network sampled at
    the same share of its own measured stability limit."""
    eq = r.get("equal_steps")
    if not eq:
        return []
    lines = [f"**Equal steps in the loop** (`compare --equal-steps`): every network sampled "
             f"with its default step × (the stability study's {eq['fraction']:g} × its "
             "measured limit / its default step, on the study's tick) at every tick, "
             "warm-started, within the scenario's budget; Python-ticked "
             "(`Controller.build_qp`, the kinematic plant), so µs a tick is not the compiled "
             "loop's.", "",
             "| scenario | network | step × | at rest | mean / max steps a tick "
             "| flops a tick | max\\|τ − τ*\\| (m/s) | at rest | max tracking error (m) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for x in eq["rows"]:
        head = (f"| {x['scenario']} η={x['eta']:g} | {label(x['method'], False)} "
                f"| {x['step_scale']:.3f} ")
        if x.get("status") == "failed":
            lines.append(head + f"| **the run failed: {x['message']}** | – | – | – | – | – |")
            continue
        lines.append(head + f"| {x['rest_fraction']:.3f} "
                     f"| {x['mean_iterations']:.1f} / {x['max_iterations']} "
                     f"| {cell(x['flops_per_tick'], '.3g')} | {cell(x['max_gap_tau'])} "
                     f"| {cell(x.get('max_gap_tau_at_rest'))} | {cell(x['max_error_m'])} |")
    return lines + [""]


def _convergence(r: dict, figure: str | None) -> list[str]:
    conv = r["convergence"]
    lines = ["## Convergence on one tick's QP", "",
             "KKT residual of eq (24) against Euler steps from rest, each network at its "
             "own default step (eq (33): pure dynamics, no polish). Neurons with dynamics: "
             + ", ".join(f"{label(k, False)} {v}" for k, v in conv["state_sizes"].items())
             + ".", ""]
    if figure:
        lines += [f"![KKT residual against steps]({figure})", ""]
    last = {k: c["kkt"][-1] for k, c in conv["curves"].items()}
    lines += ["| network | residual after "
              f"{conv['curves']['dnn']['steps'][-1]} steps |", "|---|---|"]
    return lines + [f"| {label(k, False)} | {v:.2e} |" for k, v in last.items()]


def _holds(v: dict) -> str:
    return {True: "holds", False: "does not hold", None: "not decided"}[v["holds"]]


def markdown(r: dict, figure: str | None = None) -> str:
    """``docs/compare.md``: the measured Table I, the σ and stability studies, the
    convergence figure and the verdicts, from ``run_compare``'s dict."""
    lines = (_intro(r) + _table(r) + _sigma(r) + _stability(r) + equal_steps_table(r)
             + _convergence(r, figure))
    lines += ["", "## The paper's claims and the verdicts", "",
              "Each verdict rests on the rows named (the # of the table above), on the "
              "one-tick studies or on the networks' structure; a claim about optimality is "
              "judged at rest and in continuous time, never on ticks that ran out of steps; "
              f"a τ counts as the optimum within {EXACT_GAP:g} m/s.", "",
              "| claim | measured | rows | holds | verdict |", "|---|---|---|---|---|"]
    lines += [f"| {v['claim']} | {v['numbers']} | "
              f"{', '.join(map(str, v['rows'])) or v.get('basis', '–')} | **{_holds(v)}** "
              f"| {v['verdict']} |" for v in r["verdicts"]]
    lines += ["", f"(run time {r['wall_s']:.0f} s)", ""]
    return "\n".join(lines)


def readme_summary(r: dict) -> str:
    """The short version for the README: one line per claim."""
    return "\n".join(f"- {v['claim']}: **{_holds(v)}** ({v['verdict']})" for v in r["verdicts"])
