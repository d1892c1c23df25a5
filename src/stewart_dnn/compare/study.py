"""One tick's QP studied (the tight circle's, the bound active): the penalty method against
σ (:func:`sigma_study`, steps warm and from rest), each network's KKT residual against its
steps (:func:`convergence`), and each network's measured Euler stability limit with its
steps to rest at the same fraction of that limit (:func:`stability_study`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..plants import KinematicPlant
from ..qp import RedundancyQP
from ..scenario import Scenario
from ..solvers import NEURAL, solve
from ..solvers.dnn import DualNeuralNetwork, network_euler_arrays
from ..solvers.neural import (
    NETWORKS,
    answer_buffers,
    default_options,
    penalty_step,
    qp_arrays,
    run_network,
)
from ..timing import start_pose
from .rows import TIGHT_ETA, label


def study_ticks() -> tuple[RedundancyQP, RedundancyQP, float]:
    """The QPs of two consecutive ticks of the tight circle (η = TIGHT_ETA), the second
    the first tick after the start-up (50 ticks) whose exact answer meets the bound, and
    the network's ε."""
    sc = Scenario.load("circle").with_overrides(eta=TIGHT_ETA, duration=0.6)
    ctrl = sc.with_overrides(solver="exact", gain=sc.sampled_gain).controller()
    plant = KinematicPlant(sc.geometry, start_pose(sc))
    dt = 1.0 / sc.rate
    pose = plant.pose
    previous: RedundancyQP | None = None
    for i in range(int(0.6 * sc.rate)):
        tau = ctrl.step(i * dt, pose)
        qp = ctrl.build_qp(i * dt, pose)
        if np.max(np.abs(tau)) >= TIGHT_ETA - 1e-9 and i > 50 and previous is not None:
            return previous, qp, sc.eps
        previous = qp
        pose = plant.apply(tau, dt)
    raise RuntimeError("compare: the tight circle never reached its speed bound")


def study_qp(quick: bool = True) -> tuple[RedundancyQP, float]:
    """One tick's QP with the speed bound active (:func:`study_ticks`' second) and ε."""
    _, qp, eps = study_ticks()
    return qp, eps


def sigma_study(qp: RedundancyQP, eps: float, sigmas: Sequence[float],
                max_iter: int, previous: RedundancyQP | None = None) -> dict[str, Any]:
    """The penalty method on ``qp`` for each σ: the gap of its rest point to daqp's
    optimum, its constraint violation, its Euler step (in ``φ = t/ε`` and in seconds) and
    the steps to its rest point, warm from the previous σ's (continuation) and from rest
    (zero state) and, with ``previous`` (the QP of the tick before), from the previous
    tick's rest point (the loop's warm start); and the exponents of gap ∝ σ^slope (fitted
    over σ ≥ 1000, where the active set has settled) and of steps ∝ σ^slope (over the runs
    that reached rest). From zero, with Λ = I and π̇_r = 0, the directions the
    constraints leave free start at their rest value (zero) and stay there: only a warm
    start from another tick's rest point moves them, at the slow rate."""
    ex = solve(qp, "exact")
    f_star = qp.objective(ex.pose_rate, ex.tau)
    rows: list[dict[str, Any]] = []
    z = None
    for sigma in sigmas:
        # ‖∇E_σ‖ carries σ × the round-off of the residuals: a fixed 1e-11 is below it
        tol = max(1e-11, 1e-14 * sigma)
        sol = solve(qp, "penalty", sigma=float(sigma), state0=z, tol=tol, max_iter=max_iter)
        z = sol.state
        cold = solve(qp, "penalty", sigma=float(sigma), tol=tol, max_iter=max_iter)
        if previous is not None:
            before = solve(previous, "penalty", sigma=float(sigma), tol=tol,
                           max_iter=max_iter).state
            tick = solve(qp, "penalty", sigma=float(sigma), state0=before, tol=tol,
                         max_iter=max_iter)
        viol = max(sol.kkt["leg_equality"], sol.kkt["task_equality"], sol.kkt["inequality"])
        s = penalty_step(qp, sigma)
        rows.append({"sigma": float(sigma), "gap_tau": float(np.max(np.abs(sol.tau - ex.tau))),
                     "rel_objective_gap": abs(qp.objective(sol.pose_rate, sol.tau) - f_star)
                     / f_star, "violation": float(viol), "step_phi": s, "step_s": s * eps,
                     "steps": sol.iterations, "status": sol.status,
                     "steps_from_rest": cold.iterations, "status_from_rest": cold.status})
        if previous is not None:
            rows[-1].update(steps_from_previous=tick.iterations,
                            status_from_previous=tick.status)
    use = [r for r in rows if r["sigma"] >= 1000 and r["status"] == "approximate"]
    slope = float(np.polyfit(np.log([r["sigma"] for r in use]),
                             np.log([r["gap_tau"] for r in use]), 1)[0]) if len(use) >= 2 \
        else float("nan")
    sslope = float(np.polyfit(np.log([r["sigma"] for r in rows]),
                              np.log([r["step_phi"] for r in rows]), 1)[0])
    return {"rows": rows, "gap_exponent": slope, "step_exponent": sslope,
            "steps_exponent_warm": _steps_exponent(rows, "steps", "status"),
            "steps_exponent_from_rest": _steps_exponent(rows, "steps_from_rest",
                                                        "status_from_rest"),
            "steps_exponent_from_previous": _steps_exponent(rows, "steps_from_previous",
                                                            "status_from_previous")
            if previous is not None else None,
            "max_iter": int(max_iter),
            "dnn_gap_tau": float(np.max(np.abs(solve(qp, "dnn").tau - ex.tau)))}


def _steps_exponent(rows: list[dict], steps: str, status: str) -> float | None:
    """The exponent of steps ∝ σ^slope over the σ ≥ 100 runs that reached their rest
    point (``None`` with fewer than two)."""
    use = [r for r in rows if r["sigma"] >= 100 and r[status] == "approximate"]
    if len(use) < 2:
        return None
    return float(np.polyfit(np.log([r["sigma"] for r in use]),
                            np.log([max(r[steps], 1) for r in use]), 1)[0])


def convergence(qp: RedundancyQP, eps: float, max_steps: int) -> dict[str, Any]:
    """The KKT residual of eq (24) (max) against Euler steps of each network from rest
    (zero state) on ``qp``: the dual network (eq 33, pure dynamics, no polish), the LVI and
    simplified dual networks, the penalty network (σ = SIGMA) and Kennedy–Chua."""
    grid = np.unique(np.round(np.logspace(0, math.log10(max_steps), 40)).astype(int))
    curves: dict[str, dict[str, list]] = {}
    net = DualNeuralNetwork(qp, eps)
    x = np.zeros(net.size)
    done = 0
    res_list = []
    for g_ in grid:
        x, it, res = net.equilibrium(x, tol=1e-300, max_iter=int(g_ - done), polish=False)
        done = int(g_)
        res_list.append(float(res))
    curves["dnn"] = {"steps": grid.tolist(), "kkt": res_list}
    for method in NEURAL:
        y = None
        done = 0
        res_list = []
        for g_ in grid:
            y, ans, it, res, _ = run_network(qp, method, y, 1e-300, int(g_ - done),
                                             **default_options(method))
            done = int(g_)
            res_list.append(float(np.max(ans.kkt)))
        curves[method] = {"steps": grid.tolist(), "kkt": res_list}
    sizes = {"dnn": net.size, **{m: NETWORKS[m].size(qp.m, qp.k) for m in NEURAL}}
    return {"curves": curves, "state_sizes": sizes, "m": qp.m, "k": qp.k}


def plot_convergence(conv: dict, path: Path) -> None:
    """The KKT residual of each network against its Euler steps (:func:`convergence`), as a
    PNG at ``path``."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    for name, c in conv["curves"].items():
        ax.loglog(c["steps"], np.maximum(c["kkt"], 1e-17), label=label(name, False))
    ax.set_xlabel("Euler steps from rest (zero state)")
    ax.set_ylabel("KKT residual of eq (24), max")
    ax.set_title("one tick's QP (tight circle, bound active)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)




#: The share of its own measured stability limit each network steps at in
#: :func:`stability_study` (eq 33's default step is about half its limit).
STEP_FRACTION = 0.5
_PROBE_STEPS = 4000  # Euler steps from rest of one stability probe


def _runner(qp: RedundancyQP, eps: float, method: str
            ) -> tuple[float, Callable[[float, int, float], tuple[np.ndarray, int, float]]]:
    """The network's default Euler step and ``run(step, steps, tol) → (state, steps
    taken, residual)`` from rest: eq (33) pure (no polish), the others their own run
    kernel (residual: eq 24, or ``‖∇E_σ‖∞`` for the penalty networks)."""
    if method == "dnn":
        net = DualNeuralNetwork(qp, eps)
        default = float(net.step)

        def run_dnn(s: float, steps: int, tol: float) -> tuple[np.ndarray, int, float]:
            if tol <= 0:
                x = network_euler_arrays(np.zeros(net.size), net.M, net.c, net.n_free, s,
                                         steps)
                return x, steps, float("nan")
            net.step = s  # this probe's step: eq (33) with a step other than its default
            try:
                return net.equilibrium(None, tol=tol, max_iter=steps, polish=False)
            finally:
                net.step = default
        return default, run_dnn
    kind = NETWORKS[method]
    d = kind.prepare(qp_arrays(qp), default_options(method))
    n = kind.size(qp.m, qp.k)

    def run(s: float, steps: int, tol: float) -> tuple[np.ndarray, int, float]:
        y, ans = np.zeros(n), answer_buffers(qp.m, qp.k)
        it, res = kind.run(y, d, s, tol if tol > 0 else 1e-300, steps, ans)
        return y, int(it), float(res)
    return float(kind.step(d)), run


def _stable(run: Callable, s: float, ref: float) -> bool:
    y = run(s, _PROBE_STEPS, 0.0)[0]
    return bool(np.all(np.isfinite(y))) and float(np.max(np.abs(y))) <= 1e3 * (1.0 + ref)


def stability_limit(run: Callable, default: float, rel: float = 0.01) -> float:
    """The largest Euler step (a multiple of ``default``) with which the network, from
    rest, stays bounded over its probe: bisection between a stable and a divergent step,
    to ``rel``."""
    ref = float(np.max(np.abs(run(default, _PROBE_STEPS, 0.0)[0])))
    lo, hi = 1.0, 2.0
    while _stable(run, hi * default, ref):
        lo, hi = hi, 2.0 * hi
        if hi > 1e6:
            return math.inf
    while hi - lo > rel * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _stable(run, mid * default, ref) else (lo, mid)
    return lo * default


def stability_study(qp: RedundancyQP, eps: float, tol: float, budget: int,
                    fraction: float = STEP_FRACTION) -> dict[str, Any]:
    """Each network on ``qp`` at the same share of its own stability limit: its default
    step, its limit (:func:`stability_limit`), and from rest at ``fraction`` × its limit
    the steps to its stopping rule (``tol``; within ``budget``), whether it got there and
    its gap to daqp's τ* there. Eq (33) runs pure (no polish)."""
    ex = solve(qp, "exact")
    nets: dict[str, dict[str, Any]] = {}
    for method in ("dnn", *NEURAL):
        default, run = _runner(qp, eps, method)
        limit = stability_limit(run, default)
        step = fraction * limit if math.isfinite(limit) else default
        y, it, res = run(step, budget, tol)
        if method == "dnn":
            tau = DualNeuralNetwork(qp, eps).output(y)
        else:
            kind = NETWORKS[method]
            ans = answer_buffers(qp.m, qp.k)
            kind.output(y, kind.prepare(qp_arrays(qp), default_options(method)), ans)
            tau = ans.tau
        nets[method] = {"default_step": default, "limit": limit,
                        "default_over_limit": default / limit, "step": step,
                        "steps": int(it), "at_rest": bool(res <= tol), "residual": float(res),
                        "gap_tau": float(np.max(np.abs(tau - ex.tau)))}
    return {"fraction": fraction, "tol": tol, "budget": int(budget),
            "probe_steps": _PROBE_STEPS, "networks": nets}
