"""``stewart-dnn compare``'s run: every method on each scenario, the one-tick studies and
the verdicts, as the dict that ``compare --json`` prints (:func:`run_compare`)."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from ..scenario import PAPER_SCENARIOS, Scenario
from .equal_steps import equal_step_rows
from .rows import (
    CONTINUOUS,
    LEARNED,
    SAMPLED,
    SLIDING_GAIN,
    SLIDING_LAYER,
    TIGHT_ETA,
    measure_row,
)
from .study import convergence, sigma_study, stability_study, study_ticks
from .verdicts import verdicts


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run_compare(scenarios: Sequence[str] = PAPER_SCENARIOS, quick: bool = False,
                log: Callable[[str], None] = _log, equal_steps: bool = False
                ) -> dict[str, Any]:
    """Every method on each scenario (and the tight circle), sampled and continuous —
    eq (33) sampled twice, pure and polished —, the σ study, the convergence curves and
    the stability study on one tick's QP, and the verdicts: the dict that ``compare
    --json`` prints. ``quick``: 0.1-s runs, σ up to 1e4, 10⁴ steps of convergence, smaller
    budgets (a check; every field kept). ``equal_steps``: also every network sampled at
    the stability study's fraction of its own limit (:func:`~.equal_steps.equal_step_rows`,
    under ``"equal_steps"``; the rows above keep each network's default step)."""
    for name in scenarios:
        if name not in PAPER_SCENARIOS:
            raise ValueError(f"scenarios: expected some of {', '.join(PAPER_SCENARIOS)}, got "
                             f"{name!r}")
    t0 = time.perf_counter()
    scs = [Scenario.load(n) for n in scenarios]
    if "circle" in scenarios:
        scs.append(Scenario.load("circle").with_overrides(eta=TIGHT_ETA))
    if quick:
        scs = [s.with_overrides(duration=0.1) for s in scs]
    rows = []
    for sc in scs:
        log(f"  {sc.name} (η = {sc.eta:g} m/s, {sc.duration:g} s) ...")
        for method in SAMPLED:
            for polish in ((False, True) if method == "dnn" else (None,)):
                rows.append(measure_row(sc, "sampled", method, log, polish))
        for method in CONTINUOUS:
            rows.append(measure_row(sc, "continuous", method, log,
                                    False if method == "dnn" else None))
    log("  one tick's QP: the penalty method against σ, each network's convergence and "
        "stability limit ...")
    previous, qp, eps = study_ticks()
    sigmas = [1e1, 1e2, 1e3, 1e4] if quick else [1e1, 1e2, 1e3, 1e4, 1e5, 1e6]
    sig = sigma_study(qp, eps, sigmas, max_iter=2_000_000 if quick else 10_000_000,
                      previous=previous)
    conv = convergence(qp, eps, 10_000 if quick else 1_000_000)
    tol = float(Scenario.load("circle").tol)
    stab = stability_study(qp, eps, tol, 200_000 if quick else 10_000_000)
    out = {"quick": quick, "scenarios": [f"{s.name} (η = {s.eta:g} m/s)" for s in scs],
           "rows": rows, "sigma": sig, "convergence": conv, "stability": stab,
           "learned": [{"method": m, "training": t} for m, t in LEARNED],
           "sliding_mode": {"gain": SLIDING_GAIN, "layer": SLIDING_LAYER}}
    if equal_steps:
        log("  every network sampled at the same share of its own stability limit ...")
        out["equal_steps"] = equal_step_rows(scs, stab, log)
    out["verdicts"] = verdicts(out)
    out["wall_s"] = time.perf_counter() - t0
    return out
