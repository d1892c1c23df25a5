"""The sampled loop with every network at the same share of its own Euler stability limit
(``compare --equal-steps``): :func:`equal_step_run` ticks a network through the kinematic
plant with its default step scaled by a factor, and :func:`equal_step_rows` sets each
network's factor from the stability study (its measured limit over its default step on the
study's tick) and measures the runs as the other rows are. An option: the default rows keep
each network's default step."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import SolverError, StewartDnnError
from ..plants import KinematicPlant
from ..scenario import Scenario
from ..solvers import NEURAL
from ..solvers.dnn import DualNeuralNetwork
from ..solvers.neural import NETWORKS, answer_buffers, default_options, qp_arrays
from ..timing import start_pose
from .flops import tick_flops
from .rows import measure_against_exact

#: The networks run at equal steps (eq 33 pure: no polish, no relaxation).
EQUAL_STEP_METHODS = ("dnn", *NEURAL)


def sampled(sc: Scenario) -> Scenario:
    """``sc`` as ``simulate(sc, mode="sampled")`` runs it: the sampled mode, its feedback
    gain ``K`` the scenario's ``sampled_gain``."""
    return sc.with_overrides(mode="sampled", gain=sc.sampled_gain)


def _network_tick(method: str, qp: Any, y: np.ndarray | None, scale: float, tol: float,
                  budget: int, eps: float, options: dict
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, float]:
    """One tick of network ``method`` on ``qp`` from its warm state ``y`` (``None``: rest)
    with ``scale`` × its default Euler step: ``(state, τ, π̇, steps, residual)``, the
    residual its stopping rule's (eq 24, or ``‖∇E_σ‖∞`` for the penalty networks)."""
    if method == "dnn":
        net = DualNeuralNetwork(qp, eps)
        net.step = scale * net.step
        x, it, res = net.equilibrium(y, tol=tol, max_iter=budget, polish=False)
        if not np.all(np.isfinite(x)):  # diverged: said by the caller
            return x, np.full(6, np.nan), np.full(6, np.nan), it, np.inf
        return x, net.output(x), net.pose_rate(x), it, res
    kind = NETWORKS[method]
    d = kind.prepare(qp_arrays(qp), {**default_options(method), **options})
    state = np.zeros(kind.size(qp.m, qp.k)) if y is None else y
    ans = answer_buffers(qp.m, qp.k)
    it, res = kind.run(state, d, scale * kind.step(d), tol, budget, ans)
    return state, ans.tau.copy(), ans.pose_rate.copy(), int(it), float(res)


def box_clip(qp: Any, tau: np.ndarray) -> np.ndarray:
    """The command: ``tau`` clipped into the per-leg box that the rows ``±e_i`` of the
    QP's ``B τ ≤ b`` give (as the controller clips, ``_kernels.tick.clip_to_rows``)."""
    lo, hi = np.full(6, -np.inf), np.full(6, np.inf)
    for row, bound in zip(qp.B, qp.b, strict=True):
        nz = np.flatnonzero(row)
        if nz.size == 1 and abs(row[nz[0]]) == 1.0:
            i = int(nz[0])
            if row[i] > 0:
                hi[i] = min(hi[i], bound)
            else:
                lo[i] = max(lo[i], -bound)
    return np.minimum(np.maximum(tau, lo), hi)


def equal_step_run(sc: Scenario, method: str, scale: float) -> dict[str, np.ndarray]:
    """``sc`` sampled (as :func:`sampled`, whatever its mode) with network ``method`` at
    ``scale`` × its default Euler step every tick, warm-started from the last tick's state,
    within the scenario's step budget and tolerance, on the kinematic plant. Python-ticked:
    each tick's QP is the controller's (``Controller.build_qp``), the command the solver's
    τ clipped into the leg-speed box (:func:`box_clip`); at ``scale`` 1 the compiled loop's
    run of a neural solver, bit for bit (the test). Returns the series ``t``, ``p``, ``R``,
    ``error`` (``p_d − p``, the platform's position), ``tau`` (the solver's), ``command``,
    ``pose_rate``, ``iterations``, ``residual`` (its stopping rule's), ``wall_s``. A network
    that diverges (a τ, a state or its residual not finite) is a ``SolverError``; legs that
    no pose has, the plant's ``KinematicsError``."""
    if method not in EQUAL_STEP_METHODS:
        raise ValueError(f"method: expected one of {', '.join(EQUAL_STEP_METHODS)}, got "
                         f"{method!r}")
    if not (scale > 0 and np.isfinite(scale)):
        raise ValueError(f"scale: expected a positive number, got {scale!r}")
    sc = sampled(sc)
    ctrl = sc.with_overrides(solver="exact").controller()
    plant = KinematicPlant(sc.geometry, start_pose(sc))
    dt, n = 1.0 / sc.rate, int(round(sc.duration * sc.rate)) + 1
    out: dict[str, list] = {k: [] for k in ("t", "p", "R", "error", "tau", "command",
                                             "pose_rate", "iterations", "residual")}
    pose, y = plant.pose, None
    t0 = time.perf_counter()
    for i in range(n):
        t = i * dt
        qp = ctrl.build_qp(t, pose)
        y, tau, rate, it, res = _network_tick(method, qp, y, scale, float(sc.tol), int(sc.max_iter),
                                         float(sc.eps), dict(sc.solver_options))
        if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(y)) and np.isfinite(res)):
            raise SolverError(f"{method}: the network diverged at t = {t:.3f} s (its step × "
                              f"{scale:.3g})")
        command = box_clip(qp, tau)
        pd = sc.trajectory(t)[0]
        for key, v in (("t", t), ("p", np.array(pose.position)),
                       ("R", np.array(pose.rotation)), ("error", pd - pose.position),
                       ("tau", tau), ("command", command), ("pose_rate", rate),
                       ("iterations", it), ("residual", res)):
            out[key].append(v)
        if i < n - 1:
            pose = plant.apply(command, dt)
    series = {k: np.array(v) for k, v in out.items()}
    series["wall_s"] = np.array(time.perf_counter() - t0)
    return series


def step_scales(stability: dict[str, Any]) -> dict[str, float]:
    """Each network's factor on its default step: the stability study's ``fraction`` ×
    its measured limit / its default step (1 where the limit was not found)."""
    out = {}
    for method, x in stability["networks"].items():
        ratio = x["limit"] / x["default_step"]
        out[method] = stability["fraction"] * ratio if np.isfinite(ratio) else 1.0
    return out


def equal_step_rows(scs: list[Scenario], stability: dict[str, Any],
                    log: Callable[[str], None]) -> dict[str, Any]:
    """Every network on each scenario at the stability study's fraction of its own limit
    (:func:`step_scales`), measured against daqp as the other rows: the share of ticks at
    rest (the stopping rule met before the budget), the gaps, steps and flops a tick."""
    scales = step_scales(stability)
    rows = []
    for sc in map(sampled, scs):
        for method in EQUAL_STEP_METHODS:
            t0 = time.perf_counter()
            try:
                s = equal_step_run(sc, method, scales[method])
            except StewartDnnError as exc:  # diverged: a row that says so
                log(f"    {sc.name} η={sc.eta:g} equal steps {method:13s} failed: {exc}")
                rows.append({"scenario": sc.name, "eta": float(sc.eta), "mode": "sampled",
                             "method": method, "step_scale": scales[method],
                             "status": "failed", "message": str(exc)})
                continue
            rest = s["residual"] <= sc.tol  # its stopping rule met (before the budget)
            row: dict[str, Any] = {
                "scenario": sc.name, "eta": float(sc.eta), "mode": "sampled",
                "method": method, "step_scale": scales[method], "status": "ok",
                "rest_fraction": float(np.mean(rest)), "rest_ticks": int(np.sum(rest)),
                "mean_iterations": float(np.mean(s["iterations"])),
                "max_iterations": int(np.max(s["iterations"])),
                "max_abs_tau": float(np.max(np.abs(s["tau"]))),
                "max_error_m": float(np.max(np.linalg.norm(s["error"], axis=1))),
                "ticks": len(s["t"]), "path": "Python tick",
                "us_per_tick": float(s["wall_s"]) / len(s["t"]) * 1e6}
            if method == "dnn":
                row["polish"] = False
            row["tau_over_eta"] = row["max_abs_tau"] / float(sc.eta)
            row.update(measure_against_exact(sc, s["t"], s["p"], s["R"], s["tau"],
                                             s["pose_rate"], None, rest=rest))
            row["flops_per_tick"] = tick_flops(method, row["m"], row["k"],
                                               row["mean_iterations"])
            log(f"    {sc.name} η={sc.eta:g} equal steps {method:13s} ×{scales[method]:.3f}"
                f"  at rest {row['rest_fraction']:.3f}  gap {row['max_gap_tau']:.2e}"
                f"  ({time.perf_counter() - t0:.1f} s)")
            rows.append(row)
    return {"fraction": stability["fraction"], "scales": scales, "rows": rows}
