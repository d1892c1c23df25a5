"""The cost of each network: per-tick µs in the loop (:func:`neural_ticks`, ``stewart-dnn
bench``'s part k) and kernel-only µs per Euler step on one tick's QP
(:func:`network_steps`)."""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..scenario import Scenario
from ..solvers import NEURAL
from ..solvers.dnn import DualNeuralNetwork
from ..solvers.neural import NETWORKS, answer_buffers, default_options, qp_arrays
from ..timing import interleaved, our_ticks, tick_stats
from .rows import TIGHT_ETA
from .study import study_qp


def neural_ticks(ticks: int = 300, runs: int = 3) -> dict[str, Any]:
    """Per-tick µs (controller + plant, ``step_arrays``) of every solver on the tight
    circle, by turns in one run, as ratios to the dual network's tick."""
    sc = Scenario.load("circle").with_overrides(eta=TIGHT_ETA)
    solvers = ("dnn", *NEURAL, "exact", "pinv")
    times = interleaved({s: functools.partial(our_ticks, sc, s, True) for s in solvers},
                         ticks, runs=runs)
    base = tick_stats(times["dnn"])
    out = {}
    for s in solvers:
        st = tick_stats(times[s])
        st["ratio_median"] = st["median_us"] / base["median_us"]
        out[s] = st
    return {"scenario": f"circle, η = {TIGHT_ETA} m/s, 1 kHz", "ticks": ticks, "runs": runs,
            "solvers": out, "kernel_steps": network_steps(runs=runs)}


def network_steps(steps: int = 20_000, runs: int = 5) -> dict[str, Any]:
    """Kernel-only µs per Euler step of each network on one tick's QP (:func:`study_qp`,
    the bound active), without the controller's Python path: the network's compiled run
    kernel (``equilibrium_into`` for eq 33, without polish; ``NETWORKS[m].run`` for the
    others, their default σ) driven from rest with an unreachable tolerance, so that a run
    takes all ``steps`` steps (the residual checks, every 10 steps, included); best of
    ``runs``, divided by the steps the kernel reports it took."""
    qp, eps = study_qp(quick=True)
    net = DualNeuralNetwork(qp, eps)

    def dnn_run() -> int:
        return net.equilibrium(np.zeros(net.size), tol=1e-300, max_iter=steps, polish=False)[1]

    timed: dict[str, tuple[Callable[[], int], int]] = {"dnn": (dnn_run, net.size)}
    for method in NEURAL:
        kind = NETWORKS[method]
        d = kind.prepare(qp_arrays(qp), default_options(method))
        s, ans, n = kind.step(d), answer_buffers(qp.m, qp.k), kind.size(qp.m, qp.k)

        def run(kind=kind, d=d, s=s, ans=ans, n=n) -> int:
            return int(kind.run(np.zeros(n), d, s, 1e-300, steps, ans)[0])

        timed[method] = (run, n)
    out: dict[str, dict[str, float]] = {}
    for name, (fn, n) in timed.items():
        fn()  # compiled before timing
        best = math.inf
        for _ in range(runs):
            t0 = time.perf_counter()
            taken = fn()
            best = min(best, (time.perf_counter() - t0) / max(taken, 1))
        out[name] = {"neurons": float(n), "steps_taken": float(taken), "us_per_step": best * 1e6}
    for st in out.values():
        st["ratio"] = st["us_per_step"] / out["dnn"]["us_per_step"]
    return {"qp": f"one tick of the circle at η = {TIGHT_ETA} m/s (m = {qp.m}, k = {qp.k})",
            "steps": steps, "runs": runs, "networks": out}


def format_network_steps(b: dict) -> str:
    """:func:`network_steps`' lines."""
    lines = [f"    kernel only (no Python path): one Euler step on {b['qp']}, best of "
             f"{b['runs']} × {b['steps']} steps   neurons   µs/step   × dnn"]
    for name, st in b["networks"].items():
        lines.append(f"      {name:14s} {int(st['neurons']):7d} {st['us_per_step']:9.3f} "
                     f"{st['ratio']:7.2f}")
    return "\n".join(lines)


def format_neural_ticks(b: dict) -> str:
    lines = [f"(k) every solver's tick ({b['scenario']}, {b['ticks']} ticks × {b['runs']} "
             "runs, step_arrays + apply: one compiled tick for dnn and the neural solvers, "
             "the Python path of the Controller for exact and pinv)"
             "   median µs   p99 µs   × dnn median"]
    for s, st in b["solvers"].items():
        lines.append(f"  {s:14s} {st['median_us']:12.1f} {st['p99_us']:9.1f} "
                     f"{st['ratio_median']:10.2f}")
    if "kernel_steps" in b:
        lines.append(format_network_steps(b["kernel_steps"]))
    return "\n".join(lines)
