"""``stewart-dnn compare``: the solvers the paper argues against, measured in the same loop.

Every solver of eq (23) — the paper's network (eq 33), the exact QP (daqp), the
pseudo-inverse, the penalty method (Sec. IV), Kennedy–Chua [32], the LVI-based projection
network, Liu–Wang's simplified dual network [23] (``docs/neural-solvers.md``) — and a
sliding-mode tracking controller in the spirit of [37] run the paper's experiments, sampled
(1 kHz, warm start, the step budget and tolerance of the scenario) and, for the networks,
continuous (LSODA, as the paper). Each run is compared, sample by sample, with daqp's
optimum of the QP at the pose it reached. Also: the penalty method's gap against σ beside
the Euler step it needs, and the KKT residual against steps of each network on one tick's
QP. :func:`markdown` writes ``docs/compare.md`` with the paper's claims and a verdict
computed from the numbers (:func:`verdicts`).
"""

from __future__ import annotations

import contextlib
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._kernels import (
    PLANT_FK_ITER,
    forward_kinematics_into,
    jacobian_into,
    pinv_into,
    position_task_into,
)
from .errors import Interrupted, StewartDnnError
from .kinematics import fk_tolerance
from .plants import KinematicPlant
from .pose import Pose
from .qp import RedundancyQP
from .result import Result
from .run import simulate
from .scenario import PAPER_SCENARIOS, Scenario
from .solvers import NEURAL, solve
from .solvers.dnn import DualNeuralNetwork
from .solvers.neural import NETWORKS, SIGMA, default_options, penalty_step, run_network
from .timing import interleaved, our_ticks, start_pose, tick_stats

__all__ = ["run_compare", "markdown", "verdicts", "sliding_mode_run", "sigma_study",
           "convergence", "neural_ticks", "network_steps", "SAMPLED", "CONTINUOUS", "LEARNED",
           "TIGHT_ETA", "TRANSIENT_EPS", "SLIDING_GAIN", "SLIDING_LAYER"]

#: The solvers of the sampled runs (``sliding_mode``: :func:`sliding_mode_run`).
SAMPLED = ("dnn", "exact", "pinv", "penalty", "kennedy_chua", "lvi", "sdnn", "sliding_mode")
#: The networks of the continuous runs (the ODE integrated with the legs, as the paper).
CONTINUOUS = ("dnn", "penalty", "kennedy_chua", "lvi", "sdnn")
#: Table I's learned rows: trained off-line on data, not a solver of eq (23); not simulated.
LEARNED = (("feed-forward neural network [35]", "yes (off-line, on samples of the kinematics)"),
           ("self-organising map [36]", "yes (off-line, on samples of the kinematics)"),
           ("fuzzy logic [38]", "no training, but rules and gains tuned by hand"))
#: The circle at a bound the path needs more than (as ``reproduce``'s tight run): η (m/s).
TIGHT_ETA = 0.22
#: The sliding-mode baseline's reaching gain (m/s) and boundary layer (m): the surface
#: ``s = p_d − p`` reached by ``ṡ = −k sat(s/φ)``.
SLIDING_GAIN = 0.05
SLIDING_LAYER = 1e-4
_EXACT_SAMPLES = 400  # samples of a run compared with daqp (evenly spaced)
#: Continuous runs are measured from this many time constants ε on (their start-up).
TRANSIENT_EPS = 5.0
#: Wall seconds a continuous run may take: an ODE solver that stalls (the stiff penalty
#: networks at the square's corners) is stopped there, its samples so far measured and the
#: row marked with the time it reached.
CONTINUOUS_BUDGET_S = 60.0


@contextlib.contextmanager
def _wall_budget(seconds: float | None) -> Iterator[list[bool]]:
    """Interrupt the run inside after ``seconds`` of wall time (SIGALRM, as a Ctrl-C:
    ``simulate`` keeps the samples reached); yields a list that holds ``True`` once it
    has. Only in the main thread, where signals go."""
    fired: list[bool] = []
    if seconds is None or threading.current_thread() is not threading.main_thread() \
            or not hasattr(signal, "SIGALRM"):
        yield fired
        return

    def stop(signum: int, frame: object) -> None:
        fired.append(True)
        raise KeyboardInterrupt("the wall budget of a continuous run")

    before = signal.signal(signal.SIGALRM, stop)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield fired
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, before)
_LABELS = {"dnn": "dual network, eq (33) (this paper)", "exact": "exact QP (daqp)",
           "pinv": "pseudo-inverse (no limits)", "penalty": f"penalty method, σ = {SIGMA:g}",
           "kennedy_chua": "Kennedy–Chua [32], s = "
                           f"{default_options('kennedy_chua')['sigma']:g}",
           "lvi": "LVI primal–dual projection network", "sdnn": "simplified dual network [23]",
           "sliding_mode": "sliding mode, after [37]"}


# ------------------------------------------------------------------ the sliding mode
def sliding_mode_run(sc: Scenario, gain: float = SLIDING_GAIN,
                     layer: float = SLIDING_LAYER) -> dict[str, np.ndarray]:
    """A sliding-mode tracking controller in the spirit of Chen & Fu [37] through the same
    sampled loop and kinematic plant: the task velocity ``ṗ = ṗ_d + k sat((p_d − p)/φ)``
    (surface ``s = p_d − p``, reaching law ``ṡ = −k sat(s/φ)``, boundary layer ``φ``), the
    leg rates by the weighted pseudo-inverse of eq (23) without (23d): no speed limit, as
    Table I says of [37]. Returns the run's series (``t``, ``p``, ``R``, ``error``, ``tau``,
    ``pose_rate``, its task velocity ``alpha``, ``wall_s``)."""
    g = sc.geometry
    plant = KinematicPlant(g, start_pose(sc))
    a, bp = g.base_points, g.platform_points
    dt = 1.0 / sc.rate
    n = int(round(sc.duration * sc.rate)) + 1
    J, r, A2, alpha = np.empty((6, 6)), np.empty(6), np.empty((3, 6)), np.empty(3)
    pd, vd, zero, eye = np.empty(3), np.empty(3), np.zeros(6), np.eye(6)
    pr, tau, l1, l2 = np.empty(6), np.empty(6), np.empty(6), np.empty(3)
    out: dict[str, list] = {k: [] for k in ("t", "p", "R", "error", "tau", "pose_rate",
                                             "alpha")}
    pose = plant.pose
    t0 = time.perf_counter()
    for i in range(n):
        t = i * dt
        p, R = np.ascontiguousarray(pose.position), np.ascontiguousarray(pose.rotation)
        jacobian_into(a, bp, p, R, J, r)
        sc.trajectory.at_into(t, pd, vd)
        position_task_into(p, R, zero[:3], pd, vd, 0.0, A2, alpha)  # α = ṗ_d
        e = pd - p
        alpha += gain * np.clip(e / layer, -1.0, 1.0)
        pinv_into(J, A2, alpha, zero, eye, eye, pr, tau, l1, l2)
        for key, v in (("t", t), ("p", p), ("R", R), ("error", e), ("tau", tau.copy()),
                       ("pose_rate", pr.copy()), ("alpha", alpha.copy())):
            out[key].append(v)
        if i < n - 1:
            pose = plant.apply(tau, dt)
    wall = time.perf_counter() - t0
    series = {k: np.array(v) for k, v in out.items()}
    series["wall_s"] = np.array(wall)
    return series


# ------------------------------------------------------------ measured against daqp
def _rotations(sc: Scenario, series: dict) -> np.ndarray:
    """The rotation at each sample: the forward kinematics of the recorded leg lengths,
    from the recorded position (the series keep Euler angles, not matrices)."""
    g = sc.geometry
    R = np.array(start_pose(sc).rotation)
    tol = fk_tolerance(g)
    out = np.empty((len(series["t"]), 3, 3))
    for i, (p, r) in enumerate(zip(series["p"], series["r"], strict=True)):
        p = np.array(p)
        forward_kinematics_into(g.base_points, g.platform_points, np.ascontiguousarray(r),
                                  p, R, tol, PLANT_FK_ITER)
        out[i] = R
    return out


def _against_exact(sc: Scenario, t: np.ndarray, ps: np.ndarray, Rs: np.ndarray,
                   taus: np.ndarray, rates: np.ndarray | None, objective: np.ndarray | None,
                   alphas: np.ndarray | None = None) -> dict[str, float]:
    """max|τ − τ*| and the largest objective gap (relative to ``f*``) over evenly spaced
    samples, ``τ*`` daqp's optimum of the QP at the sample's pose (the scenario's task,
    feedback and limits; with ``alphas``, the task velocity the method itself asked
    for)."""
    ctrl = sc.with_overrides(solver="exact").controller()
    idx = np.unique(np.linspace(0, len(t) - 1, min(len(t), _EXACT_SAMPLES)).astype(int))
    gap_tau, gap_obj = 0.0, 0.0
    for i in idx:
        qp = ctrl.build_qp(float(t[i]), Pose(ps[i], Rs[i]))
        if alphas is not None:
            qp = RedundancyQP(qp.A1, qp.A2, alphas[i], qp.B, qp.b, qp.L1, qp.L2)
        ex = solve(qp, "exact")
        gap_tau = max(gap_tau, float(np.max(np.abs(taus[i] - ex.tau))))
        f_star = qp.objective(ex.pose_rate, ex.tau)
        if objective is not None:
            f = float(objective[i])
        else:
            assert rates is not None, "the pose rates, when there is no objective series"
            f = qp.objective(rates[i], taus[i])
        gap_obj = max(gap_obj, abs(f - f_star) / max(f_star, 1e-300))
    return {"max_gap_tau": gap_tau, "max_rel_objective_gap": gap_obj, "exact_samples": len(idx)}


def _row(sc: Scenario, mode: str, solver: str, log: Callable[[str], None]) -> dict[str, Any]:
    """One run of ``solver`` on ``sc`` in ``mode``, measured."""
    t0 = time.perf_counter()
    row: dict[str, Any]
    if solver == "sliding_mode":
        s = sliding_mode_run(sc)
        err = np.linalg.norm(s["error"], axis=1)
        row = {"max_abs_tau": float(np.max(np.abs(s["tau"]))),
               "max_abs_command": float(np.max(np.abs(s["tau"]))),
               "max_error_m": float(np.max(err)), "mean_iterations": 0.0,
               "max_iterations": 0, "wall_s": float(s["wall_s"]), "ticks": len(s["t"]),
               "path": "Python tick", "max_iter_ticks": 0}
        # optimality of the leg rates for the motion it commands: the QP with its α
        row.update(_against_exact(sc, s["t"], s["p"], s["R"], s["tau"], s["pose_rate"], None,
                                  s["alpha"]))
    else:
        with _wall_budget(CONTINUOUS_BUDGET_S if mode == "continuous" else None) as fired:
            try:
                res = simulate(sc, mode=mode, solver=solver, compare_exact=False)
            except Interrupted as exc:
                if not (fired and isinstance(exc.result, Result)):
                    raise  # a Ctrl-C of the user's
                res = exc.result
            except StewartDnnError as exc:  # the run itself failed: a row that says so
                log(f"    {sc.name} η={sc.eta:g} {mode:10s} {solver:13s} failed: {exc}")
                nan = float("nan")
                return {"scenario": sc.name, "eta": float(sc.eta), "mode": mode,
                        "solver": solver, "status": "failed", "message": str(exc),
                        "tau_over_eta": nan, "max_abs_tau": nan, "max_gap_tau": nan,
                        "max_rel_objective_gap": nan, "max_error_m": nan, "us_per_tick": nan,
                        "mean_iterations": nan, "max_iterations": 0, "training": "none",
                        "ode_evaluations": 0, "wall_s": nan, "ticks": 0}
        m, se = res.metrics, res.series
        # a continuous network starts from rest (zero state), as the paper's: its first
        # TRANSIENT_EPS·ε are its start-up, not its tracking of the optimum
        keep = se["t"] >= (TRANSIENT_EPS * sc.eps if mode == "continuous" else 0.0)
        se = {k: v[keep] if isinstance(v, np.ndarray) and v.ndim and len(v) == len(keep)
              else v for k, v in se.items()}
        row = {"max_abs_tau": float(np.max(np.abs(se["tau_solver"]))),
               "max_abs_command": m["max_abs_command"],
               "max_error_m": m["max_error_m"], "wall_s": m["wall_s"], "ticks": m["samples"],
               "status": res.status, "t_reached": float(res.series["t"][-1])}
        if mode == "sampled":
            row.update(mean_iterations=m["mean_iterations"], max_iterations=m["max_iterations"],
                       max_kkt_residual=m["max_kkt_residual"],
                       max_iter_ticks=int(m["max_iter_ticks"]),
                       path="compiled loop" if solver in ("dnn", *NEURAL) else "Python tick")
        else:
            row.update(ode_evaluations=m["ode_evaluations"], path="LSODA",
                       ode_restarts=int(m.get("ode_restarts", 0)))
        Rs = _rotations(res.scenario, se)
        row.update(_against_exact(res.scenario, se["t"], se["p"], Rs, se["tau_solver"], None,
                                  se["objective"]))
    row.update(scenario=sc.name, eta=float(sc.eta), mode=mode, solver=solver,
               tau_over_eta=row["max_abs_tau"] / float(sc.eta),
               us_per_tick=row["wall_s"] / max(row["ticks"], 1) * 1e6,
               training="none")
    log(f"    {sc.name} η={sc.eta:g} {mode:10s} {solver:13s} max|τ|/η "
        f"{row['tau_over_eta']:.4f}  gap {row['max_gap_tau']:.2e}  error "
        f"{row['max_error_m']:.2e} m  ({time.perf_counter() - t0:.1f} s)")
    return row


# ------------------------------------------------------------- one tick's QP studied
def study_qp(quick: bool) -> tuple[RedundancyQP, float]:
    """One tick's QP with the speed bound active: the tight circle's (η = TIGHT_ETA) at
    the tick where the exact solver's answer is most constrained."""
    sc = Scenario.load("circle").with_overrides(eta=TIGHT_ETA, duration=0.6)
    ctrl = sc.with_overrides(solver="exact", gain=sc.sampled_gain).controller()
    plant = KinematicPlant(sc.geometry, start_pose(sc))
    dt = 1.0 / sc.rate
    pose = plant.pose
    best: RedundancyQP | None = None
    for i in range(int(0.6 * sc.rate)):
        tau = ctrl.step(i * dt, pose)
        qp = ctrl.build_qp(i * dt, pose)
        if np.max(np.abs(tau)) >= TIGHT_ETA - 1e-9 and best is None and i > 50:
            best = qp
            break
        pose = plant.apply(tau, dt)
    if best is None:
        raise RuntimeError("compare: the tight circle never reached its speed bound")
    return best, sc.eps


def sigma_study(qp: RedundancyQP, eps: float, sigmas: Sequence[float],
                max_iter: int) -> dict[str, Any]:
    """The penalty method on ``qp`` for each σ: the gap of its rest point to daqp's
    optimum, its constraint violation, its Euler step (in ``φ = t/ε`` and in seconds) and
    the steps to its rest point (warm from the previous σ's: continuation), and the
    exponent of gap ∝ σ^slope (fitted over σ ≥ 1000, where the active set has settled)."""
    ex = solve(qp, "exact")
    f_star = qp.objective(ex.pose_rate, ex.tau)
    rows: list[dict[str, Any]] = []
    z = None
    for sigma in sigmas:
        # ‖∇E_σ‖ carries σ × the round-off of the residuals: a fixed 1e-11 is below it
        tol = max(1e-11, 1e-14 * sigma)
        sol = solve(qp, "penalty", sigma=float(sigma), state0=z, tol=tol, max_iter=max_iter)
        z = sol.state
        viol = max(sol.kkt["leg_equality"], sol.kkt["task_equality"], sol.kkt["inequality"])
        s = penalty_step(qp, sigma)
        rows.append({"sigma": float(sigma), "gap_tau": float(np.max(np.abs(sol.tau - ex.tau))),
                     "rel_objective_gap": abs(qp.objective(sol.pose_rate, sol.tau) - f_star)
                     / f_star, "violation": float(viol), "step_phi": s, "step_s": s * eps,
                     "steps": sol.iterations, "status": sol.status})
    use = [r for r in rows if r["sigma"] >= 1000 and r["status"] == "approximate"]
    slope = float(np.polyfit(np.log([r["sigma"] for r in use]),
                             np.log([r["gap_tau"] for r in use]), 1)[0]) if len(use) >= 2 \
        else float("nan")
    sslope = float(np.polyfit(np.log([r["sigma"] for r in rows]),
                              np.log([r["step_phi"] for r in rows]), 1)[0])
    return {"rows": rows, "gap_exponent": slope, "step_exponent": sslope,
            "dnn_gap_tau": float(np.max(np.abs(solve(qp, "dnn").tau - ex.tau)))}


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
        ax.loglog(c["steps"], np.maximum(c["kkt"], 1e-17), label=_LABELS.get(name, name))
    ax.set_xlabel("Euler steps from rest (zero state)")
    ax.set_ylabel("KKT residual of eq (24), max")
    ax.set_title("one tick's QP (tight circle, bound active)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


# ------------------------------------------------------------------------ the run
def run_compare(scenarios: Sequence[str] = PAPER_SCENARIOS, quick: bool = False,
                log: Callable[[str], None] = lambda msg: print(msg, file=sys.stderr,
                                                               flush=True)) -> dict[str, Any]:
    """Every solver on each scenario (and the tight circle), sampled and continuous, the σ
    study and the convergence curves: the dict that ``compare --json`` prints. ``quick``:
    0.1-s runs, σ up to 1e4, 10⁴ steps (for tests)."""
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
        for solver in SAMPLED:
            rows.append(_row(sc, "sampled", solver, log))
        for solver in CONTINUOUS:
            rows.append(_row(sc, "continuous", solver, log))
    log("  one tick's QP: the penalty method against σ, each network's convergence ...")
    qp, eps = study_qp(quick)
    sigmas = [1e1, 1e2, 1e3, 1e4] if quick else [1e1, 1e2, 1e3, 1e4, 1e5, 1e6]
    sig = sigma_study(qp, eps, sigmas, max_iter=2_000_000 if quick else 10_000_000)
    conv = convergence(qp, eps, 10_000 if quick else 1_000_000)
    out = {"quick": quick, "scenarios": [f"{s.name} (η = {s.eta:g} m/s)" for s in scs],
           "rows": rows, "sigma": sig, "convergence": conv,
           "learned": [{"method": m, "training": t} for m, t in LEARNED],
           "sliding_mode": {"gain": SLIDING_GAIN, "layer": SLIDING_LAYER}}
    out["verdicts"] = verdicts(out)
    out["wall_s"] = time.perf_counter() - t0
    return out


# ---------------------------------------------------------------------- verdicts
def _rows(r: dict, mode: str, solver: str) -> list[dict]:
    return [x for x in r["rows"] if x["mode"] == mode and x["solver"] == solver]


def _worst(rows: list[dict], key: str) -> float:
    """The largest ``key`` over ``rows`` that ran (failed runs have none)."""
    vals = [float(x[key]) for x in rows if x.get("status") != "failed"]
    return max(vals, default=float("nan"))


def verdicts(r: dict) -> list[dict[str, str]]:
    """Each claim of the paper with the numbers that test it and a verdict (``holds``,
    ``does not hold``, ``holds only when ...``), computed from ``r`` (:func:`run_compare`)."""
    out = []
    sig = r["sigma"]
    big = sig["rows"][-1]
    dnn_s = _rows(r, "sampled", "dnn")
    kc_s = _rows(r, "sampled", "kennedy_chua")
    pen_s = _rows(r, "sampled", "penalty")
    dnn_gap = _worst(dnn_s, "max_gap_tau")
    exact_gap = 1e-8  # a solver counts as exact when its τ is within this of daqp's (m/s)
    holds = big["gap_tau"] > exact_gap and -1.2 <= sig["gap_exponent"] <= -0.8
    out.append({
        "claim": "Sec. IV: penalty-based approaches only reach an approximate solution",
        "numbers": f"on one tick's QP the penalty rest point is {big['gap_tau']:.2e} m/s from "
                   f"daqp's τ* at σ = {big['sigma']:g} (gap ∝ σ^{sig['gap_exponent']:.3f}); its "
                   f"Euler step ∝ σ^{sig['step_exponent']:.3f} ({big['step_phi']:.2e} in t/ε "
                   f"at σ = {big['sigma']:g}); in the loop (σ = {SIGMA:g}, mean "
                   f"{_worst(pen_s, 'mean_iterations'):.0f} of the "
                   f"{_worst(pen_s, 'max_iterations'):.0f} steps a tick it may take) the "
                   f"penalty network's max|τ − τ*| is {_worst(pen_s, 'max_gap_tau'):.2e} m/s "
                   f"against the dual network's {dnn_gap:.2e}",
        "verdict": "holds" if holds else "does not hold",
    })
    kc_gap = _worst(kc_s, "max_gap_tau")
    out.append({
        "claim": "Sec. VI: unlike the Kennedy–Chua network [32] (constraints as a penalty), "
                 "the dual network reaches the optimal solution",
        "numbers": f"sampled, all scenarios: max|τ − τ*| {dnn_gap:.2e} m/s (dual network) "
                   f"against {kc_gap:.2e} m/s (Kennedy–Chua, s = "
                   f"{default_options('kennedy_chua')['sigma']:g})",
        "verdict": "holds" if dnn_gap <= exact_gap < kc_gap else "does not hold",
    })
    conv = r["convergence"]
    sizes = conv["state_sizes"]
    lvi_gap = _worst(_rows(r, "sampled", "lvi"), "max_gap_tau")
    sd_gap = _worst(_rows(r, "sampled", "sdnn"), "max_gap_tau")
    out.append({
        "claim": "Sec. VI: the general projected network [33] only has a dynamic layer "
                 "(this network: a dynamic layer and a static output layer)",
        "numbers": f"neurons with dynamics: LVI projection network {sizes['lvi']} "
                   f"(12 primal + {6 + conv['m']} + {conv['k']} dual), dual network "
                   f"{sizes['dnn']}, simplified dual network [23] {sizes['sdnn']}; sampled "
                   f"max|τ − τ*|: LVI {lvi_gap:.2e}, simplified dual {sd_gap:.2e} m/s; mean "
                   f"Euler steps a tick (tight circle): LVI "
                   f"{_tight(r, 'lvi', 'mean_iterations'):.1f}, dual network "
                   f"{_tight(r, 'dnn', 'mean_iterations'):.1f}, simplified dual "
                   f"{_tight(r, 'sdnn', 'mean_iterations'):.1f}",
        "verdict": "holds (structure); both reach the optimum too" if lvi_gap <= exact_gap
        and sd_gap <= exact_gap else "holds (structure); the projection network is not "
        "exact within the step budget",
    })
    # Table I, this paper's row
    tau_ok = _worst(dnn_s, "tau_over_eta") <= 1.0 + 1e-8
    out.append({
        "claim": "Table I, this paper: optimality yes",
        "numbers": f"sampled: max relative objective gap "
                   f"{_worst(dnn_s, 'max_rel_objective_gap'):.2e}, max|τ − τ*| {dnn_gap:.2e} "
                   f"m/s; continuous (the paper's runs): max|τ − τ*| "
                   f"{_worst(_rows(r, 'continuous', 'dnn'), 'max_gap_tau'):.2e} m/s (the "
                   f"network's lag behind a moving optimum, time constant ε)",
        "verdict": "holds only when the network is run to rest each tick (sampled); the "
                   "continuous network lags the optimum" if dnn_gap <= exact_gap and
        _worst(_rows(r, "continuous", "dnn"), "max_gap_tau") > exact_gap else
        ("holds" if dnn_gap <= exact_gap else "does not hold"),
    })
    out.append({
        "claim": "Table I, this paper: compliance to extra constraints yes",
        "numbers": f"sampled max|τ|/η {_worst(dnn_s, 'tau_over_eta'):.6f}; continuous "
                   f"{_worst(_rows(r, 'continuous', 'dnn'), 'tau_over_eta'):.6f}",
        "verdict": "holds" if tau_ok and _worst(_rows(r, "continuous", "dnn"),
                                                "tau_over_eta") <= 1.0 + 1e-6
        else "holds only when sampled",
    })
    sm = _rows(r, "sampled", "sliding_mode")
    sm_tau = _worst(sm, "tau_over_eta")
    over = sorted({f"{x['scenario']} η={x['eta']:g}" for x in sm if x["tau_over_eta"] > 1.0})
    sm_gap = _worst(sm, "max_rel_objective_gap")
    sm_err = _worst(sm, "max_error_m")
    precise = sm_err <= 10.0 * _worst(dnn_s, "max_error_m")
    if not over:
        sm_verdict = "does not hold on these paths: within η without trying"
    else:
        sm_verdict = ("holds only when the path needs more than η (" + ", ".join(over)
                      + "): there it leaves the bound and its leg rates are not the optimum"
                      + ("" if precise else "; its precision is not high"))
    out.append({
        "claim": "Table I, sliding mode [37]: no compliance to extra constraints, no "
                 "optimality, high precision",
        "numbers": f"max|τ|/η {sm_tau:.4f} (tight circle "
                   f"{_tight(r, 'sliding_mode', 'tau_over_eta'):.4f}); max relative "
                   f"objective gap {sm_gap:.2e} (against the QP of the motion it commands); "
                   f"max error {sm_err:.2e} m (dual network "
                   f"{_worst(dnn_s, 'max_error_m'):.2e} m)",
        "verdict": sm_verdict,
    })
    prec = _worst(dnn_s, "max_error_m")
    out.append({
        "claim": "Table I, this paper: precision high (and pre-training none)",
        "numbers": f"sampled max tracking error {prec:.2e} m (exact QP "
                   f"{_worst(_rows(r, 'sampled', 'exact'), 'max_error_m'):.2e} m); no "
                   "solver here is trained",
        "verdict": "holds",
    })
    return out


def _tight(r: dict, solver: str, key: str) -> float:
    rows = [x for x in _rows(r, "sampled", solver) if x["eta"] == TIGHT_ETA]
    return _worst(rows or _rows(r, "sampled", solver), key)


# ---------------------------------------------------------------------- markdown
def _f(v: Any, spec: str = ".2e") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return format(v, spec)


def markdown(r: dict, figure: str | None = None) -> str:
    """``docs/compare.md``: the measured Table I, the σ study, the convergence figure and
    the verdicts, from :func:`run_compare`'s dict."""
    lines = ["# The paper's comparisons, measured",
             "",
             "Written by `stewart-dnn compare --doc docs/compare.md`"
             + (" (--quick: 0.1-s runs)" if r["quick"] else "")
             + "; every number below is that command's. The solvers and their equations: "
             "[neural-solvers.md](neural-solvers.md).",
             "",
             "## Table I, measured",
             "",
             "Paper's claims (Table I): this paper — optimality **yes**, online, pre-training "
             "**no**, compliance **yes**, precision **high**; sliding mode [37] — optimality "
             "no, online, no training, compliance **no**, precision high. Each run is "
             "compared with daqp's optimum of the QP at the pose it reached "
             f"({_EXACT_SAMPLES} samples). Sampled runs: 1 kHz, K = 50 1/s, warm start, "
             "the scenario's budget (5000 Euler steps) and tolerance (1e-9); "
             "continuous: LSODA, K = 0, as the paper, from rest, measured from "
             f"{TRANSIENT_EPS:g}ε on (the start-up excluded; max tracking error over the "
             "whole run). µs/tick is the loop's wall time per "
             "tick (controller and plant): the dual network and the neural solvers run in "
             "the compiled loop (each tick one compiled call), the exact QP "
             "and the pseudo-inverse tick through the Controller's Python path, so their µs "
             "include that path's overhead (QP assembly, the wrapper, the plant step); the "
             "kernel-only cost of one network step on one tick's QP is `stewart-dnn bench`'s "
             "part (k), \"kernel only\" (`stewart_dnn.compare.network_steps`).",
             "",
             "| scenario | mode | method | max\\|τ\\|/η (compliance) | max\\|τ − τ*\\| (m/s) "
             "| max rel. objective gap | max tracking error (m) | mean / max steps a tick "
             "| µs a tick | training |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for x in r["rows"]:
        steps = (f"{x['mean_iterations']:.1f} / {x['max_iterations']}"
                 if x["mode"] == "sampled" and x["solver"] not in ("exact", "pinv",
                                                                   "sliding_mode")
                 else (f"{x.get('ode_evaluations', 0)} ODE evals" if x["mode"] == "continuous"
                       else "–"))
        if x.get("ode_restarts"):  # stalled at a jump of the reference, started again past it
            steps += f", {x['ode_restarts']} restarts past a corner"
        if x.get("status") == "failed":
            lines.append(f"| {x['scenario']} η={x['eta']:g} | {x['mode']} "
                         f"| {_LABELS[x['solver']]} | **the run failed: {x['message']}** "
                         "| – | – | – | – | – | none |")
            continue
        if x.get("status") == "interrupted":
            steps += (f"; **the ODE solver stalled: stopped at t = {x['t_reached']:.3f} s** "
                      f"(of the run's samples, those reached are measured)")
        lines.append(f"| {x['scenario']} η={x['eta']:g} | {x['mode']} "
                     f"| {_LABELS[x['solver']]} | {x['tau_over_eta']:.4f} "
                     f"| {_f(x['max_gap_tau'])} | {_f(x['max_rel_objective_gap'])} "
                     f"| {_f(x['max_error_m'])} | {steps} | {x['us_per_tick']:.0f} "
                     f"| {x['training']} |")
    for item in r["learned"]:
        lines.append(f"| – | – | {item['method']} | not simulated | – | – | – | – | – "
                     f"| {item['training']} |")
    sig = r["sigma"]
    lines += ["", "## The penalty method: gap against σ, beside its stiffness", "",
              "One tick's QP (the tight circle, η = 0.22 m/s, the bound active). The step is "
              "the largest Euler step that keeps gradient descent on the penalised objective "
              "decreasing (1/λ_max of its Hessian bound); steps: to the rest point "
              "(‖∇E_σ‖∞ ≤ max(1e-11, 1e-14 σ), the gradient's round-off growing with σ), "
              "warm from the previous σ's (continuation). The dual network's gap on the "
              f"same QP: {sig['dnn_gap_tau']:.2e} m/s.", "",
              "| σ | max\\|τ − τ*\\| (m/s) | rel. objective gap | constraint violation "
              "| Euler step (t/ε) | time step ε·s (s) | steps to rest |",
              "|---|---|---|---|---|---|---|"]
    for x in sig["rows"]:
        lines.append(f"| {x['sigma']:g} | {x['gap_tau']:.3e} | {x['rel_objective_gap']:.3e} "
                     f"| {x['violation']:.3e} | {x['step_phi']:.3e} | {x['step_s']:.3e} "
                     f"| {x['steps']} ({x['status']}) |")
    lines += ["", f"Fitted: gap ∝ σ^{sig['gap_exponent']:.3f} (σ ≥ 1000), step ∝ "
              f"σ^{sig['step_exponent']:.3f}: each decade of accuracy costs a decade of "
              "steps.", ""]
    conv = r["convergence"]
    lines += ["## Convergence on one tick's QP", "",
              "KKT residual of eq (24) against Euler steps from rest, each network at its "
              "own stable step (dual network: pure dynamics, no polish). Neurons with "
              "dynamics: " + ", ".join(f"{_LABELS[k]} {v}" for k, v in
                                       conv["state_sizes"].items()) + ".", ""]
    if figure:
        lines += [f"![KKT residual against steps]({figure})", ""]
    last = {k: c["kkt"][-1] for k, c in conv["curves"].items()}
    lines += ["| network | residual after "
              f"{conv['curves']['dnn']['steps'][-1]} steps |", "|---|---|"]
    lines += [f"| {_LABELS[k]} | {v:.2e} |" for k, v in last.items()]
    lines += ["", "## The paper's claims and the verdicts", "",
              "| claim | measured | verdict |", "|---|---|---|"]
    lines += [f"| {v['claim']} | {v['numbers']} | **{v['verdict']}** |" for v in r["verdicts"]]
    lines += ["", f"(run time {r['wall_s']:.0f} s)", ""]
    return "\n".join(lines)


def readme_summary(r: dict) -> str:
    """The short version for the README: one line per claim."""
    return "\n".join(f"- {v['claim']}: **{v['verdict']}**" for v in r["verdicts"])


# --------------------------------------------------------------------- the bench part
def neural_ticks(ticks: int = 300, runs: int = 3) -> dict[str, Any]:
    """Per-tick µs (controller + plant, ``step_arrays``) of every solver on the tight
    circle, by turns in one run, as ratios to the dual network's tick."""
    import functools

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
    from .solvers.neural import answer_buffers, qp_arrays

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
