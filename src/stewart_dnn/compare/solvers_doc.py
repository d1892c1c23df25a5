"""``docs/neural-solvers.md``'s measured tables, from :func:`~stewart_dnn.compare.run_compare`'s
dict: :func:`solvers_data` (the part of the run the page is made from, saved beside it as
JSON), :func:`solvers_tables` (the tables) and :func:`rewrite_solvers_doc` (the page with its
measured section replaced; the prose around it is the page's own)."""

from __future__ import annotations

from typing import Any

from .flops import step_flops, tick_flops
from .report import cell, equal_steps_table
from .rows import NETWORK_METHODS, label

#: The lines that enclose the measured section of the page.
BEGIN = ("<!-- measured: written by `stewart-dnn compare --solvers-doc` from the JSON beside "
         "this page; not edited by hand -->")
END = "<!-- end of measured -->"
# the keys of a run's rows, σ study and stability study the page reads
_ROW_KEYS = ("scenario", "eta", "mode", "method", "polish", "status", "rest_fraction",
             "mean_iterations", "max_iterations", "max_iter", "max_gap_tau",
             "max_gap_tau_at_rest", "us_per_tick", "flops_per_tick", "m", "k",
             "ode_evaluations", "ode_restarts", "t_reached")


def solvers_data(r: dict[str, Any]) -> dict[str, Any]:
    """The part of a compare run that the page's tables are made from: the networks' rows
    (sampled and continuous), the σ study, the stability study and the study tick's sizes
    (itself, for a dict that is already such a part)."""
    conv = r["convergence"]
    out = {"quick": bool(r["quick"]),
           "rows": [{k: x[k] for k in _ROW_KEYS if k in x} for x in r["rows"]
                    if x["method"] in NETWORK_METHODS],
           "sigma": r["sigma"], "stability": r["stability"],
           "convergence": {k: conv[k] for k in ("m", "k", "state_sizes")}}
    if r.get("equal_steps"):
        out["equal_steps"] = r["equal_steps"]
    return out


def _name(x: dict) -> str:
    return label(x["method"], x.get("polish"))


def _stability(d: dict) -> list[str]:
    st, conv = d["stability"], d["convergence"]
    m, k = conv["m"], conv["k"]
    lines = [f"**Equal steps on one tick's QP** (the tight circle, η = 0.22 m/s, m = {m}, "
             f"k = {k}): each network's Euler stability limit by bisection (from rest, "
             f"{st['probe_steps']} steps), then a run from rest at {st['fraction']:g} × that "
             f"limit to its stopping rule ({st['tol']:g}) within {st['budget']:.0e} steps. "
             "Flops: `compare.flops`, from the algorithm and the QP's sizes.", "",
             "| network | neurons | default step | measured limit | default / limit "
             f"| steps to rest at {st['fraction']:g} × limit | max\\|τ − τ*\\| there (m/s) "
             "| flops a step | flops of that tick |",
             "|---|---|---|---|---|---|---|---|---|"]
    for key, x in st["networks"].items():
        rest = f"{x['steps']}" + ("" if x["at_rest"] else " (**not at rest**: budget)")
        lines.append(f"| {label(key, False)} | {conv['state_sizes'][key]} "
                     f"| {x['default_step']:.3e} | {cell(x['limit'], '.3e')} "
                     f"| {x['default_over_limit']:.3f} | {rest} | {x['gap_tau']:.2e} "
                     f"| {step_flops(key, m, k):.3g} | {tick_flops(key, m, k, x['steps']):.3g} |")
    return lines + [""]


def _sampled(d: dict) -> list[str]:
    lines = ["**In the loop, sampled** (1 kHz, warm start, each network at its default "
             "step, the scenario's budget): the share of ticks at rest (its own stopping "
             "rule met before the budget), the steps and flops a tick (at the mean steps), "
             "the loop's µs a tick, and the gap to daqp's optimum over the compared samples "
             "and over those at rest.", "",
             "| scenario | network | at rest | mean / max steps a tick | flops a tick "
             "| µs a tick | max\\|τ − τ*\\| (m/s) | at rest |",
             "|---|---|---|---|---|---|---|---|"]
    for x in d["rows"]:
        if x["mode"] != "sampled" or x.get("status") == "failed":
            continue
        lines.append(f"| {x['scenario']} η={x['eta']:g} | {_name(x)} "
                     f"| {cell(x.get('rest_fraction'), '.3f')} "
                     f"| {x['mean_iterations']:.1f} / {x['max_iterations']} "
                     f"| {cell(x.get('flops_per_tick'), '.3g')} | {x['us_per_tick']:.0f} "
                     f"| {cell(x['max_gap_tau'])} | {cell(x.get('max_gap_tau_at_rest'))} |")
    return lines + [""]


def _continuous(d: dict) -> list[str]:
    lines = ["**Continuous** (LSODA with the legs, as the paper; from rest, measured after "
             "the start-up): the gap to daqp's optimum, the ODE evaluations, and the "
             "restarts past a corner of the square (a stalled LSODA started again just past "
             "it).", "",
             "| scenario | network | max\\|τ − τ*\\| (m/s) | ODE evaluations | restarts |",
             "|---|---|---|---|---|"]
    for x in d["rows"]:
        if x["mode"] != "continuous" or x.get("status") == "failed":
            continue
        stalled = (f" (**stalled at t = {x['t_reached']:.3f} s**)"
                   if x.get("status") == "interrupted" else "")
        lines.append(f"| {x['scenario']} η={x['eta']:g} | {_name(x)} | {cell(x['max_gap_tau'])} "
                     f"| {x.get('ode_evaluations', 0)}{stalled} | {x.get('ode_restarts', 0)} |")
    return lines + [""]


def _sigma(d: dict) -> list[str]:
    sig = d["sigma"]
    lines = ["**The penalty method against σ** (the same tick): the gap, the Euler step, "
             "and the steps to its rest point from the previous tick's rest point (the "
             "loop's warm start), from zero, and from the previous σ's rest point "
             f"(continuation), within {sig['max_iter']:.0e} steps.", "",
             "| σ | max\\|τ − τ*\\| (m/s) | Euler step (t/ε) | from the previous tick "
             "| from zero | from the previous σ |", "|---|---|---|---|---|---|"]
    for x in sig["rows"]:
        prev = (f"{x['steps_from_previous']} ({x['status_from_previous']})"
                if "steps_from_previous" in x else "–")
        lines.append(f"| {x['sigma']:g} | {x['gap_tau']:.3e} | {x['step_phi']:.3e} | {prev} "
                     f"| {x['steps_from_rest']} ({x['status_from_rest']}) "
                     f"| {x['steps']} ({x['status']}) |")
    return lines + ["", f"Fitted: gap ∝ σ^{sig['gap_exponent']:.3f}, step ∝ "
                    f"σ^{sig['step_exponent']:.3f}; steps to rest ∝ "
                    f"σ^{cell(sig.get('steps_exponent_from_previous'), '.2f')} from the "
                    f"previous tick, σ^{cell(sig.get('steps_exponent_from_rest'), '.2f')} from "
                    f"zero, σ^{cell(sig.get('steps_exponent_warm'), '.2f')} from the previous σ "
                    "(σ ≥ 100, the runs that reached it).", ""]


def solvers_tables(d: dict[str, Any]) -> str:
    """The measured section of ``docs/neural-solvers.md`` (between :data:`BEGIN` and
    :data:`END`) from :func:`solvers_data`'s dict."""
    lines = [BEGIN, "", "## Measured", "",
             "From one `stewart-dnn compare` run"
             + (" (--quick: 0.1-s runs, smaller budgets)" if d["quick"] else "")
             + " ([compare.md](compare.md) has every method's rows and the verdicts).", ""]
    lines += _stability(d) + equal_steps_table(d) + _sampled(d) + _continuous(d) + _sigma(d)
    return "\n".join(lines + [END])


def rewrite_solvers_doc(text: str, d: dict[str, Any], where: str = "page") -> str:
    """``text`` (the page) with its measured section replaced by :func:`solvers_tables`;
    a ``ValueError`` naming ``where`` when the page has no such section."""
    i, j = text.find(BEGIN), text.find(END)
    if i < 0 or j < i:
        raise ValueError(f"{where}: no measured section (a line {BEGIN!r}, then {END!r})")
    return text[:i] + solvers_tables(d) + text[j + len(END):]


def measured_section(text: str) -> str:
    """The measured section of the page ``text``, its two marker lines included."""
    i, j = text.find(BEGIN), text.find(END)
    if i < 0 or j < i:
        raise ValueError("no measured section")
    return text[i:j + len(END)]

