"""One run of one method on one scenario, measured against daqp's optimum (a row of the
measured Table I): :func:`measure_row`, the sliding-mode baseline (:func:`sliding_mode_run`)
and the methods' labels."""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from .._kernels import (
    PLANT_FK_ITER,
    forward_kinematics_into,
    jacobian_into,
    pinv_into,
    position_task_into,
)
from ..errors import Interrupted, StewartDnnError
from ..kinematics import fk_tolerance
from ..plants import KinematicPlant
from ..pose import Pose
from ..qp import RedundancyQP
from ..result import Result
from ..run import simulate
from ..scenario import Scenario
from ..solvers import NEURAL, solve
from ..solvers.neural import SIGMA, default_options
from ..timing import start_pose
from .flops import tick_flops

#: The methods of the sampled runs (``dnn`` twice: pure and polished; ``sliding_mode``:
#: :func:`sliding_mode_run`).
SAMPLED = ("dnn", "exact", "pinv", "penalty", "kennedy_chua", "lvi", "sdnn", "sliding_mode")
#: The networks of the continuous runs (the ODE integrated with the legs, as the paper; eq
#: (33) there is the ODE itself: there is no polish in continuous time).
CONTINUOUS = ("dnn", "penalty", "kennedy_chua", "lvi", "sdnn")
#: The networks whose sampled rows say whether they reached rest.
NETWORK_METHODS = ("dnn", *NEURAL)
#: Table I's learned rows (the paper's text numbers them [35], [36], [38]; its Table I
#: [37], [38], [40]): trained off-line on data, not a solver of eq (23); not simulated.
LEARNED = (("feed-forward neural network ([35] in the text, [37] in Table I)",
            "yes (off-line, on samples of the kinematics)"),
           ("self-organising map ([36] in the text, [38] in Table I)",
            "yes (off-line, on samples of the kinematics)"),
           ("fuzzy logic ([38] in the text, [40] in Table I)",
            "no training, but rules and gains tuned by hand"))
#: The circle at a bound the path needs more than (as ``reproduce``'s tight run): η (m/s).
TIGHT_ETA = 0.22
#: The sliding-mode baseline's reaching gain (m/s) and boundary layer (m): the surface
#: ``s = p_d − p`` reached by ``ṡ = −k sat(s/φ)``.
SLIDING_GAIN = 0.05
SLIDING_LAYER = 1e-4
#: Samples of a run compared with daqp (evenly spaced).
EXACT_SAMPLES = 400
#: Continuous runs are measured from this many time constants ε on (their start-up).
TRANSIENT_EPS = 5.0
#: Wall seconds a continuous run may take: an ODE solver that stalls (the stiff penalty
#: networks at the square's corners) is stopped there, its samples so far measured and the
#: row marked with the time it reached.
CONTINUOUS_BUDGET_S = 60.0
#: A solver counts as exact when its τ is within this of daqp's (m/s).
EXACT_GAP = 1e-8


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
_LABELS = {"exact": "exact QP (daqp)",
           "pinv": "pseudo-inverse (no limits)", "penalty": f"penalty method, σ = {SIGMA:g}",
           "kennedy_chua": "Kennedy–Chua [32], s = "
                           f"{default_options('kennedy_chua')['sigma']:g}",
           "lvi": "LVI primal–dual projection network", "sdnn": "simplified dual network [23]",
           "sliding_mode": "sliding mode, after Chen & Fu ([37]; [39] in Table I)"}


def label(method: str, polish: bool | None = None) -> str:
    """The name of ``method`` in the tables; eq (33) pure (the paper's network alone) or
    polished (ours: the rest point solved for once the clamping pattern settles)."""
    if method == "dnn":
        return ("dual network, eq (33) + polish (ours)" if polish else
                "dual network, eq (33), pure (the paper's)")
    return _LABELS[method]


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
    eye.setflags(write=False)  # the weights as a QP holds them: the pinv kernel compiled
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


def measure_against_exact(sc: Scenario, t: np.ndarray, ps: np.ndarray, Rs: np.ndarray,
                          taus: np.ndarray, rates: np.ndarray | None,
                          objective: np.ndarray | None, alphas: np.ndarray | None = None,
                          rest: np.ndarray | None = None) -> dict[str, Any]:
    """max|τ − τ*| and the largest objective gap (relative to ``f*``) over evenly spaced
    samples, ``τ*`` daqp's optimum of the QP at the sample's pose (the scenario's task,
    feedback and limits; with ``alphas``, the task velocity the method itself asked
    for), and that QP's sizes (``m`` task rows, ``k`` limit rows); with ``rest`` (a mask of
    the ticks at rest) also the gap over those samples at rest (``None`` when none of them
    is)."""
    ctrl = sc.with_overrides(solver="exact").controller()
    idx = np.unique(np.linspace(0, len(t) - 1, min(len(t), EXACT_SAMPLES)).astype(int))
    gaps, objs = np.empty(len(idx)), np.empty(len(idx))
    for n, i in enumerate(idx):
        qp = ctrl.build_qp(float(t[i]), Pose(ps[i], Rs[i]))
        if alphas is not None:
            qp = RedundancyQP(qp.A1, qp.A2, alphas[i], qp.B, qp.b, qp.L1, qp.L2)
        ex = solve(qp, "exact")
        gaps[n] = float(np.max(np.abs(taus[i] - ex.tau)))
        f_star = qp.objective(ex.pose_rate, ex.tau)
        if objective is not None:
            f = float(objective[i])
        else:
            assert rates is not None, "the pose rates, when there is no objective series"
            f = qp.objective(rates[i], taus[i])
        objs[n] = abs(f - f_star) / max(f_star, 1e-300)
    out: dict[str, Any] = {"max_gap_tau": float(np.max(gaps)),
                           "max_rel_objective_gap": float(np.max(objs)),
                           "exact_samples": len(idx), "m": int(qp.A2.shape[0]),
                           "k": int(qp.B.shape[0])}
    if rest is not None:
        at = rest[idx]
        out["rest_samples"] = int(np.sum(at))
        out["max_gap_tau_at_rest"] = float(np.max(gaps[at])) if at.any() else None
    return out


def _failed(sc: Scenario, mode: str, method: str, exc: Exception) -> dict[str, Any]:
    nan = float("nan")
    return {"scenario": sc.name, "eta": float(sc.eta), "mode": mode, "method": method,
            "status": "failed", "message": str(exc), "tau_over_eta": nan, "max_abs_tau": nan,
            "max_gap_tau": nan, "max_rel_objective_gap": nan, "max_error_m": nan,
            "us_per_tick": nan, "mean_iterations": nan, "max_iterations": 0,
            "flops_per_tick": None,
            "training": "none", "ode_evaluations": 0, "wall_s": nan, "ticks": 0}


def _sliding_row(sc: Scenario) -> dict[str, Any]:
    s = sliding_mode_run(sc)
    err = np.linalg.norm(s["error"], axis=1)
    row: dict[str, Any] = {
        "max_abs_tau": float(np.max(np.abs(s["tau"]))),
        "max_abs_command": float(np.max(np.abs(s["tau"]))),
        "max_error_m": float(np.max(err)), "mean_iterations": 0.0, "max_iterations": 0,
        "wall_s": float(s["wall_s"]), "ticks": len(s["t"]), "path": "Python tick",
        "max_iter_ticks": 0}
    # optimality of the leg rates for the motion it commands: the QP with its α
    row.update(measure_against_exact(sc, s["t"], s["p"], s["R"], s["tau"], s["pose_rate"],
                                     None, s["alpha"]))
    return row


def measure_row(sc: Scenario, mode: str, method: str, log: Callable[[str], None],
                polish: bool | None = None) -> dict[str, Any]:
    """One run of ``method`` on ``sc`` in ``mode``, measured: a row of the measured Table
    I. For ``dnn`` sampled, ``polish`` says which eq (33) runs: pure (``False``: the
    paper's network alone, no polish and no relaxation) or polished (``True``); continuous,
    eq (33) is pure by nature. A sampled network's row says on what share of its ticks it
    met its own stopping rule before the step budget (``rest_fraction``) and its gap on
    those ticks (``max_gap_tau_at_rest``). ``flops_per_tick``: a sampled tick's flops at its
    mean steps (:func:`~stewart_dnn.compare.flops.tick_flops`; ``None`` for the exact QP and
    in continuous time)."""
    t0 = time.perf_counter()
    if method == "dnn":
        polish = bool(polish) and mode == "sampled"
        sc = sc.with_overrides(polish=polish)
    if method == "sliding_mode":
        row = _sliding_row(sc)
    else:
        with _wall_budget(CONTINUOUS_BUDGET_S if mode == "continuous" else None) as fired:
            try:
                res = simulate(sc, mode=mode, solver=method, compare_exact=False)
            except Interrupted as exc:
                if not (fired and isinstance(exc.result, Result)):
                    raise  # a Ctrl-C of the user's
                res = exc.result
            except StewartDnnError as exc:  # the run itself failed: a row that says so
                log(f"    {sc.name} η={sc.eta:g} {mode:10s} {method:13s} failed: {exc}")
                row = _failed(sc, mode, method, exc)
                if method == "dnn":
                    row["polish"] = polish
                return row
        if res.scenario.polish != sc.polish:
            raise AssertionError("compare: the run's polish is not the row's")
        row = _network_row(res, sc, mode, method)
    row.update(scenario=sc.name, eta=float(sc.eta), mode=mode, method=method,
               tau_over_eta=row["max_abs_tau"] / float(sc.eta),
               us_per_tick=row["wall_s"] / max(row["ticks"], 1) * 1e6, training="none")
    row["flops_per_tick"] = (tick_flops(method, row["m"], row["k"], row["mean_iterations"])
                             if mode == "sampled" else None)
    if method == "dnn":
        row["polish"] = polish
    rest = row.get("rest_fraction")
    log(f"    {sc.name} η={sc.eta:g} {mode:10s} {method:13s}"
        + (f" polish={polish!s:5s}" if method == "dnn" else "")
        + f" max|τ|/η {row['tau_over_eta']:.4f}  gap {row['max_gap_tau']:.2e}"
        + (f"  at rest {rest:.3f}" if rest is not None else "")
        + f"  error {row['max_error_m']:.2e} m  ({time.perf_counter() - t0:.1f} s)")
    return row


def _network_row(res: Result, sc: Scenario, mode: str, method: str) -> dict[str, Any]:
    m, se = res.metrics, res.series
    # a continuous network starts from rest (zero state), as the paper's: its first
    # TRANSIENT_EPS·ε are its start-up, not its tracking of the optimum
    keep = se["t"] >= (TRANSIENT_EPS * sc.eps if mode == "continuous" else 0.0)
    se = {k: v[keep] if isinstance(v, np.ndarray) and v.ndim and len(v) == len(keep)
          else v for k, v in se.items()}
    row: dict[str, Any] = {
        "max_abs_tau": float(np.max(np.abs(se["tau_solver"]))),
        "max_abs_command": m["max_abs_command"], "max_error_m": m["max_error_m"],
        "wall_s": m["wall_s"], "ticks": m["samples"], "status": res.status,
        "t_reached": float(res.series["t"][-1])}
    rest = None
    if mode == "sampled":
        row.update(mean_iterations=m["mean_iterations"], max_iterations=m["max_iterations"],
                   max_kkt_residual=m["max_kkt_residual"],
                   max_iter_ticks=int(m["max_iter_ticks"]), max_iter=int(sc.max_iter),
                   path="compiled loop" if method in NETWORK_METHODS else "Python tick")
        if method in NETWORK_METHODS:
            # at rest: the tick met the network's own stopping rule before its budget
            rest = np.asarray(se["iterations"]) < sc.max_iter
            row["rest_fraction"] = float(np.mean(rest))
            row["rest_ticks"] = int(np.sum(rest))
            row["tau_over_eta_at_rest"] = (float(np.max(np.abs(se["tau_solver"][rest])))
                                           / float(sc.eta) if rest.any() else None)
    else:
        row.update(ode_evaluations=m["ode_evaluations"], path="LSODA",
                   ode_restarts=int(m.get("ode_restarts", 0)))
    Rs = _rotations(res.scenario, se)
    row.update(measure_against_exact(res.scenario, se["t"], se["p"], Rs, se["tau_solver"],
                                     None, se["objective"], rest=rest))
    return row
