"""``stewart-dnn compare``: the solvers the paper argues against, measured in the same loop.

Every solver of eq (23) — the paper's network (eq 33), pure (the paper's: no polish) and
polished (ours), the exact QP (daqp), the pseudo-inverse, the penalty method (Sec. IV),
Kennedy–Chua [32], the LVI-based projection network, Liu–Wang's simplified dual network
[23] (``docs/neural-solvers.md``) — and a sliding-mode tracking controller after Chen & Fu
([37] in the paper's text, [39] in its Table I) run the paper's experiments, sampled (1 kHz,
warm start, the step budget and tolerance of the scenario) and, for the networks,
continuous (LSODA, as the paper). Each run is compared, sample by sample, with daqp's
optimum of the QP at the pose it reached; each sampled network says on what share of its
ticks it reached rest (its own stopping rule before the budget), and its gap there.

The modules: :mod:`.rows` (one measured run), :mod:`.flops` (a tick's floating-point
operations, counted from each solver's algorithm), :mod:`.study` (one tick's QP: the σ
study, the convergence curves, each network's measured stability limit and its steps to rest
at the same fraction of it), :mod:`.equal_steps` (the sampled loop with every network at
that fraction of its own limit, ``--equal-steps``), :mod:`.verdicts` (each claim judged from
the rows that can carry it), :mod:`.report` (``docs/compare.md``), :mod:`.solvers_doc`
(``docs/neural-solvers.md``'s measured section), :mod:`.run` (:func:`run_compare`) and
:mod:`.bench` (the kernel-only cost, ``stewart-dnn bench``'s part k).
"""

from .bench import format_network_steps, format_neural_ticks, network_steps, neural_ticks
from .report import markdown, readme_summary
from .rows import (
    CONTINUOUS,
    LEARNED,
    SAMPLED,
    SLIDING_GAIN,
    SLIDING_LAYER,
    TIGHT_ETA,
    TRANSIENT_EPS,
    sliding_mode_run,
)
from .run import run_compare
from .study import convergence, plot_convergence, sigma_study, stability_study, study_qp
from .verdicts import verdicts

__all__ = ["run_compare", "markdown", "readme_summary", "verdicts", "sliding_mode_run",
           "sigma_study", "stability_study", "study_qp", "convergence", "plot_convergence",
           "neural_ticks", "network_steps", "format_network_steps", "format_neural_ticks",
           "SAMPLED", "CONTINUOUS", "LEARNED", "TIGHT_ETA", "TRANSIENT_EPS", "SLIDING_GAIN",
           "SLIDING_LAYER"]
