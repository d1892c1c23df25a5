"""The paper's claims, each judged from the rows that can carry it (:func:`verdicts`).

A verdict is ``{"claim", "holds", "rows", "basis", "numbers", "values", "verdict"}``:
``holds`` is ``True``, ``False`` or ``None`` (not decided: no row can carry it), ``rows``
the indices into ``r["rows"]`` it rests on (``basis``: ``"rows"``, or ``"one-tick study"``
/ ``"structure"`` when it rests on none), ``values`` its numbers and
``numbers``/``verdict`` the same in words. A claim about optimality is judged at rest —
on the ticks where the network met its own stopping rule before its budget, or on one
tick's QP run to rest (the σ and stability studies) — and, separately, in continuous
time; never on a sampled row's ticks that ran out of steps. The paper's network is judged
pure (eq 33 alone); the polish is reported as what it buys.
"""

from __future__ import annotations

import math
from typing import Any

from ..solvers.neural import KC_GAIN, SIGMA
from .rows import EXACT_GAP, TIGHT_ETA

_SEC_V = "Sec. V (after Remark 1)"


def select(r: dict, mode: str, method: str, polish: bool | None = None
           ) -> list[tuple[int, dict]]:
    """``(index, row)`` of the rows of ``method`` in ``mode`` that ran (for ``dnn``, of
    the given ``polish``)."""
    return [(i, x) for i, x in enumerate(r["rows"])
            if x["mode"] == mode and x["method"] == method and x.get("status") != "failed"
            and (polish is None or x.get("polish") == polish)]


def worst(rows: list[tuple[int, dict]], key: str) -> float | None:
    """The largest ``key`` over ``rows`` that have it (``None`` if none has)."""
    vals = [float(x[key]) for _, x in rows if x.get(key) is not None
            and math.isfinite(float(x[key]))]
    return max(vals, default=None)


def _at_rest(rows: list[tuple[int, dict]]) -> list[tuple[int, dict]]:
    return [(i, x) for i, x in rows if x.get("rest_ticks", 0) > 0
            and x.get("max_gap_tau_at_rest") is not None]


def _g(v: float | None, spec: str = ".2e") -> str:
    return "–" if v is None else format(v, spec)


def _rest_text(rows: list[tuple[int, dict]]) -> str:
    fr = [x["rest_fraction"] for _, x in rows if x.get("rest_fraction") is not None]
    return f"{min(fr):.3f}–{max(fr):.3f}" if fr else "–"


def _v(claim: str, holds: bool | None, rows: list[tuple[int, dict]], numbers: str,
       values: dict[str, Any], verdict: str, basis: str = "one-tick study"
       ) -> dict[str, Any]:
    return {"claim": claim, "holds": holds, "rows": sorted({i for i, _ in rows}),
            "basis": "rows" if rows else basis, "numbers": numbers, "values": values,
            "verdict": "not decided: " + verdict if holds is None else verdict}


def _penalty(r: dict) -> dict[str, Any]:
    sig = r["sigma"]
    rest = [x for x in sig["rows"] if x["status"] == "approximate"]
    pen = select(r, "sampled", "penalty")
    slope = sig["gap_exponent"]
    if not rest:
        holds, big = None, None
    else:
        big = rest[-1]
        holds = big["gap_tau"] > EXACT_GAP and -1.2 <= slope <= -0.8
    numbers = (f"one tick's QP, penalty rest points: max|τ − τ*| {_g(big and big['gap_tau'])} "
               f"m/s at σ = {_g(big and big['sigma'], 'g')} (gap ∝ σ^{slope:.3f}); in the "
               f"loop (σ = {SIGMA:g}) at rest on {_rest_text(pen)} of the ticks, gap there "
               f"{_g(worst(pen, 'max_gap_tau_at_rest'))} m/s")
    return _v("Sec. IV: penalty-based approaches only reach an approximate solution", holds,
              _at_rest(pen), numbers,
              {"gap_tau": big and big["gap_tau"], "sigma": big and big["sigma"],
               "gap_exponent": slope},
              "the σ study reached no rest point" if holds is None else
              ("holds" if holds else "does not hold"))


def _kennedy_chua(r: dict) -> list[dict[str, Any]]:
    claim = (f"{_SEC_V}: unlike the Kennedy–Chua network [32] (constraints as a penalty), "
             "the dual network reaches the optimal solution")
    dnn = _at_rest(select(r, "sampled", "dnn", False))
    kc = _at_rest(select(r, "sampled", "kennedy_chua"))
    d_gap = worst(dnn, "max_gap_tau_at_rest")
    stab = r.get("stability", {}).get("networks", {})
    if d_gap is None and stab.get("dnn", {}).get("at_rest"):
        d_gap = stab["dnn"]["gap_tau"]  # one tick's QP, run to rest
    k_src = "sampled ticks at rest"
    k_gap = worst(kc, "max_gap_tau_at_rest")
    at_gain = [x for x in r["sigma"]["rows"] if x["sigma"] == KC_GAIN
               and x["status"] == "approximate"]
    if at_gain:
        k_gap, k_src = at_gain[0]["gap_tau"], f"its rest point on one tick's QP (s = {KC_GAIN:g})"
    holds = None if d_gap is None or k_gap is None else d_gap <= EXACT_GAP < k_gap
    kc_share = _rest_text(select(r, "sampled", "kennedy_chua"))
    out = [_v(claim + " (at rest)", holds, dnn + kc,
              f"eq (33) pure at rest: max|τ − τ*| {_g(d_gap)} m/s; Kennedy–Chua ({k_src}): "
              f"{_g(k_gap)} m/s; sampled, Kennedy–Chua at rest on {kc_share} of the ticks",
              {"dnn_gap_tau": d_gap, "kennedy_chua_gap_tau": k_gap},
              "Kennedy–Chua reached no rest point here (its ticks ran out of steps)"
              if holds is None else ("holds" if holds else "does not hold"))]
    dc = select(r, "continuous", "dnn")
    kcc = select(r, "continuous", "kennedy_chua")
    pairs = [(x, y) for _, x in dc for _, y in kcc
             if (x["scenario"], x["eta"]) == (y["scenario"], y["eta"])]
    holds = None if not pairs else all(
        x["max_gap_tau"] <= EXACT_GAP < y["max_gap_tau"] for x, y in pairs)
    closer = [f"{x['scenario']} η={x['eta']:g}" for x, y in pairs
              if y["max_gap_tau"] < x["max_gap_tau"]]
    out.append(_v(claim + " (continuous, the paper's setting)", holds, dc + kcc,
                  "max|τ − τ*|, eq (33) against Kennedy–Chua: " + "; ".join(
                      f"{x['scenario']} η={x['eta']:g} {x['max_gap_tau']:.2e} against "
                      f"{y['max_gap_tau']:.2e} m/s" for x, y in pairs),
                  {f"{x['scenario']} η={x['eta']:g}": [x["max_gap_tau"], y["max_gap_tau"]]
                   for x, y in pairs},
                  "no continuous rows" if holds is None else
                  ("holds" if holds else "does not hold" + (
                      f": Kennedy–Chua is the closer on {', '.join(closer)}" if closer
                      else ": neither network reaches the optimum"))))
    return out


def _projection(r: dict) -> list[dict[str, Any]]:
    conv, sizes = r["convergence"], r["convergence"]["state_sizes"]
    nets = {"dnn": select(r, "sampled", "dnn", False), "lvi": select(r, "sampled", "lvi"),
            "sdnn": select(r, "sampled", "sdnn")}
    names = {"dnn": "eq (33) pure", "lvi": "LVI", "sdnn": "simplified dual [23]"}
    short = [names[k] for k, rows in nets.items()
             if any(x.get("rest_fraction", 1.0) < 1.0 for _, x in rows)]
    out = [_v(f"{_SEC_V}: the general projected network [33] only has a dynamic layer (this "
              "network: a dynamic layer and a static output layer)", True, [],
              f"neurons with dynamics: LVI projection network {sizes['lvi']} (12 primal + "
              f"{6 + conv['m']} + {conv['k']} dual), dual network {sizes['dnn']}, simplified "
              f"dual network [23] {sizes['sdnn']}",
              dict(sizes), "holds (structure)", basis="structure")]
    stab = r.get("stability", {}).get("networks", {})
    gaps: dict[str, float | None] = {}
    for k, rows in nets.items():
        g = worst(_at_rest(rows), "max_gap_tau_at_rest")
        if g is None and stab.get(k, {}).get("at_rest"):
            g = stab[k]["gap_tau"]
        gaps[k] = g
    known = [g for g in gaps.values() if g is not None]
    holds = None if len(known) < len(gaps) else all(g <= EXACT_GAP for g in known)
    text = "; ".join(f"{names[k]}: at rest on {_rest_text(rows)} of the sampled ticks, "
                     f"max|τ − τ*| there {_g(gaps[k])} m/s" for k, rows in nets.items())
    missing = [names[k] for k, g in gaps.items() if g is None]
    out.append(_v("the exact networks (eq 33, the LVI network [33], the simplified dual "
                  "network [23]) reach the optimum at rest", holds,
                  [p for rows in nets.values() for p in _at_rest(rows)], text,
                  {f"{k}_gap_tau": g for k, g in gaps.items()},
                  (f"no rest point of {', '.join(missing)}" if holds is None else
                   "holds at rest" if holds else "does not hold: " + ", ".join(
                       f"{names[k]} rests {g:.1e} m/s from it" for k, g in gaps.items()
                       if g is not None and g > EXACT_GAP)
                   + " (its own stopping rule met, not its budget)")
                  + (f"; within the step budget {', '.join(short)} do not reach rest on "
                     "every tick" if short else "")))
    return out


def _optimality(r: dict) -> list[dict[str, Any]]:
    pure = select(r, "sampled", "dnn", False)
    pol = select(r, "sampled", "dnn", True)
    rest = _at_rest(pure)
    g = worst(rest, "max_gap_tau_at_rest")
    holds = None if g is None else g <= EXACT_GAP
    out = [_v("Table I, this paper: optimality yes (sampled, at rest)", holds, rest,
              f"eq (33) pure at rest on {_rest_text(pure)} of the ticks: max|τ − τ*| there "
              f"{_g(g)} m/s, over all ticks {_g(worst(pure, 'max_gap_tau'))} m/s "
              f"(budget-limited ticks included); with the polish (ours) at rest on "
              f"{_rest_text(pol)}, max|τ − τ*| {_g(worst(pol, 'max_gap_tau'))} m/s",
              {"pure_gap_tau_at_rest": g, "pure_gap_tau": worst(pure, "max_gap_tau"),
               "polished_gap_tau": worst(pol, "max_gap_tau")},
              "no tick of eq (33) reached rest" if holds is None else
              ("holds at rest" if holds else "does not hold"))]
    cont = select(r, "continuous", "dnn")
    gc = worst(cont, "max_gap_tau")
    holds = None if gc is None else gc <= EXACT_GAP
    per = "; ".join(f"{x['scenario']} η={x['eta']:g} {x['max_gap_tau']:.2e}" for _, x in cont)
    out.append(_v("Table I, this paper: optimality yes (continuous, the paper's runs)", holds,
                  cont, f"eq (33), max|τ − τ*| (m/s): {per} (the network's lag behind a "
                  "moving optimum, time constant ε)", {"gap_tau": gc},
                  "no continuous rows" if holds is None else
                  ("holds" if holds else "does not hold: the network lags the optimum")))
    return out


def _compliance(r: dict) -> list[dict[str, Any]]:
    out = []
    for mode, slack in (("sampled", 1e-8), ("continuous", 1e-6)):
        rows = select(r, mode, "dnn", False)
        every = worst(rows, "tau_over_eta")
        if mode == "sampled":
            rows = _at_rest(rows)
            w = worst(rows, "tau_over_eta_at_rest")
            text = (f"eq (33) pure, on its ticks at rest: max|τ|/η {_g(w, '.6f')} (over "
                    f"every tick, budget-limited ones included, {_g(every, '.6f')}); "
                    "polished, every tick: "
                    f"{_g(worst(select(r, mode, 'dnn', True), 'tau_over_eta'), '.6f')}")
        else:
            w, text = every, f"eq (33): max|τ|/η {_g(every, '.6f')}"
        holds = None if w is None else w <= 1.0 + slack
        out.append(_v(f"Table I, this paper: compliance to extra constraints yes ({mode})",
                      holds, rows, text, {"tau_over_eta": w, "tau_over_eta_every_tick": every},
                      f"no {mode} rows at rest" if holds is None else
                      (("holds" + ("" if every is None or every <= 1.0 + slack else
                                   " at rest; ticks cut off by the step budget exceed η"))
                       if holds else "does not hold")))
    return out


def _sliding(r: dict) -> dict[str, Any]:
    sm = select(r, "sampled", "sliding_mode")
    pure = select(r, "sampled", "dnn", False)
    over = sorted({f"{x['scenario']} η={x['eta']:g}" for _, x in sm if x["tau_over_eta"] > 1.0})
    err, d_err = worst(sm, "max_error_m"), worst(pure, "max_error_m")
    precise = err is not None and d_err is not None and err <= 10.0 * d_err
    tight = [x["tau_over_eta"] for _, x in sm if x["eta"] == TIGHT_ETA]
    if not sm:
        holds, verdict = None, "no sliding-mode rows"
    elif not over:
        holds, verdict = False, "does not hold on these paths: within η without trying"
    else:
        holds = precise
        verdict = ("holds only where the path needs more than η (" + ", ".join(over)
                   + "): there it leaves the bound and its leg rates are not the optimum"
                   + ("" if precise else "; its precision is not high"))
    return _v("Table I, sliding mode (Chen & Fu [37]; [39] in Table I): no compliance to "
              "extra constraints, no optimality, high precision", holds, sm + pure,
              f"max|τ|/η {_g(worst(sm, 'tau_over_eta'), '.4f')} (tight circle "
              f"{_g(max(tight, default=None), '.4f')}); max relative objective gap "
              f"{_g(worst(sm, 'max_rel_objective_gap'))} (against the QP of the motion it "
              f"commands); max error {_g(err)} m (eq (33) pure {_g(d_err)} m)",
              {"tau_over_eta": worst(sm, "tau_over_eta"), "max_error_m": err,
               "dnn_max_error_m": d_err}, verdict)


def _precision(r: dict) -> dict[str, Any]:
    pure = select(r, "sampled", "dnn", False)
    ex = select(r, "sampled", "exact")
    p, e = worst(pure, "max_error_m"), worst(ex, "max_error_m")
    holds = None if p is None or e is None else p <= 10.0 * e
    return _v("Table I, this paper: precision high (and pre-training none)", holds,
              pure + ex, f"sampled max tracking error, eq (33) pure {_g(p)} m (exact QP "
              f"{_g(e)} m); no solver here is trained",
              {"max_error_m": p, "exact_max_error_m": e},
              "no rows" if holds is None else ("holds" if holds else "does not hold"))


def _decade(r: dict) -> dict[str, Any]:
    sig = r["sigma"]
    prev = sig.get("steps_exponent_from_previous")
    cold, warm = sig.get("steps_exponent_from_rest"), sig.get("steps_exponent_warm")
    holds = None if prev is None else 0.8 <= prev <= 1.2

    def steps(key: str, status: str) -> str:
        return ", ".join(f"σ = {x['sigma']:g}: {x[key]}"
                         + ("" if x[status] == "approximate" else " (budget)")
                         for x in sig["rows"] if key in x)
    return _v("Sec. IV (the penalty method, measured): each decade of accuracy costs a decade "
              "of steps", holds, [],
              f"one tick's QP, steps to the rest point from the previous tick's rest point "
              f"(the loop's warm start): {steps('steps_from_previous', 'status_from_previous')} "
              f"(∝ σ^{_g(prev, '.2f')}); from zero: ∝ σ^{_g(cold, '.2f')}; warm-started from "
              f"the previous σ on the same tick: ∝ σ^{_g(warm, '.2f')}",
              {"steps_exponent_from_previous": prev, "steps_exponent_from_rest": cold,
               "steps_exponent_warm": warm},
              "fewer than two σ ≥ 100 reached rest from the previous tick's" if holds is None
              else ("holds from the previous tick's rest point (from zero the free "
                    "directions are never excited; continuation over σ hides it)" if holds
                    else "does not hold"))


def verdicts(r: dict) -> list[dict[str, Any]]:
    """Each claim of the paper with the numbers that test it and whether it holds
    (module docstring), computed from ``r`` (:func:`~stewart_dnn.compare.run_compare`)."""
    return [_penalty(r), *_kennedy_chua(r), *_projection(r), *_optimality(r),
            *_compliance(r), _sliding(r), _precision(r), _decade(r)]
