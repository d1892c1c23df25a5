"""Run a scenario: ``simulate(scenario, mode, solver, **overrides) -> Result``.

Two modes (design notes, "Two ways to run the network"):

* ``"continuous"`` (paper-faithful): the network ODE (eq 33) and the legs ``ṙ = τ`` are one
  ODE system, integrated by ``scipy.integrate.solve_ivp`` with LSODA (it switches to a stiff
  method when ``ε`` makes the network stiff). The pose at each evaluation is the forward
  kinematics of the integrated legs; ``A1`` is recomputed from it (eq 19, "computed in real
  time"). Samples are recorded at ``rate`` Hz. Only ``solver="dnn"`` exists in this mode.
* ``"sampled"`` (a real controller): a :class:`~stewart_dnn.controller.Controller` ticks at
  ``rate`` Hz against a plant (:func:`~stewart_dnn.plants.make_plant`: the ideal
  :class:`~stewart_dnn.plants.KinematicPlant`, or ``"mujoco"``, a physics model); each
  command is held for one period. Any solver. With the network on the kinematic plant the
  whole loop (controller and plant) runs in compiled code on their packed buffers
  (:func:`stewart_dnn._kernels.sampled_loop`), the trajectory sampled beforehand in chunks;
  ``loop="python"`` runs the same ticks one :meth:`Controller.step` at a time, and so does
  every run on the MuJoCo plant (MuJoCo steps ``nstep`` physics steps per tick).

:func:`simulate_batch` runs many sampled scenarios in lockstep, in parallel over platforms.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from . import _kernels as K
from .controller import COND_THRESHOLD, TICK_STATUS, Controller, length_scaled_weight
from .errors import KinematicsError, ScenarioError
from .kinematics import fk_tolerance
from .limits import Limit, StrokeLimit, check_limits, has_affine_form, stack_limits
from .metrics import AFTER_SETTLE, SETTLE_S, compute_metrics
from .plants import PLANTS, KinematicPlant, make_plant, plant_probes
from .pose import paper_euler_angles
from .qp import RHO
from .result import Result
from .scenario import MODES, Scenario
from .solvers import METHODS
from .solvers.dnn import inverse_factor
from .tasks import PositionTask, Task, check_tasks, compiled_stack, stack_tasks

__all__ = ["simulate", "simulate_batch", "LOOPS"]

LOOPS = ("auto", "python")

Progress = Callable[[float], None]


def simulate(
    scenario: Scenario | str,
    mode: str | None = None,
    solver: str | None = None,
    progress: Progress | None = None,
    compare_exact: bool | None = None,
    loop: str = "auto",
    plant: str | None = None,
    tasks: Sequence[Task] = (),
    limits: Sequence[Limit] = (),
    **overrides: Any,
) -> Result:
    """Run ``scenario`` (a :class:`Scenario` or a name/path for :meth:`Scenario.load`).

    ``mode`` and ``solver`` default to the scenario's. ``overrides`` replace scenario fields
    (``gain``, ``eta``, ``eps``, ``duration``, ``rate``, ``tol``, ``max_iter``, ...). In
    sampled mode the gain is ``overrides["gain"]`` if given, else the scenario's
    ``sampled_gain``. ``compare_exact`` (default: on for sampled ``dnn`` runs) solves every
    tick's QP exactly too and reports ``max_gap_to_exact``. ``progress(fraction)`` is called
    now and then. ``loop="auto"`` runs a sampled network run as one compiled loop;
    ``loop="python"`` ticks :class:`Controller` and :class:`KinematicPlant` from Python (the
    two agree to round-off). ``plant`` (``"kinematic"`` or ``"mujoco"``, default the
    scenario's) is what the commands drive; the MuJoCo plant runs sampled only (the default
    mode with it), ticked from Python. ``tasks`` (stacked below the position task) and
    ``limits`` (enforced with the scenario's own) are :class:`~stewart_dnn.tasks.Task` and
    :class:`~stewart_dnn.limits.Limit` objects, your own included (sampled mode): the run is
    compiled when they all have compiled forms (:attr:`Controller.compiled`), else ticked
    from Python.
    """
    tasks, limits = _extensions(tasks, limits)
    if loop not in LOOPS:
        raise ScenarioError(f"loop: expected one of {', '.join(LOOPS)}, got {loop!r}")
    if not isinstance(scenario, Scenario):
        scenario = Scenario.load(scenario)
    if plant is not None and plant not in PLANTS:
        raise ScenarioError(f"plant: expected one of {', '.join(PLANTS)}, got {plant!r}")
    plant = plant or scenario.plant
    if plant == "mujoco" and mode == "continuous":
        raise ScenarioError("plant: the MuJoCo plant runs only in sampled mode "
                            "(the network ODE needs the plant inside the ODE; use --mode sampled)")
    mode = mode or ("sampled" if plant == "mujoco" else scenario.mode)
    if mode not in MODES:
        raise ScenarioError(f"mode: expected one of {', '.join(MODES)}, got {mode!r}")
    solver = solver or scenario.solver
    if solver not in METHODS:
        raise ScenarioError(f"solver: expected one of {', '.join(METHODS)}, got {solver!r}")
    if mode == "sampled" and overrides.get("gain") is None:
        overrides["gain"] = scenario.sampled_gain
    sc = scenario.with_overrides(mode=mode, solver=solver, plant=plant, **overrides)
    if mode == "continuous":
        if solver != "dnn":
            raise ScenarioError(
                f"solver: continuous mode integrates the network ODE; {solver!r} has no "
                "dynamics (use --mode sampled)")
        if tasks or limits:
            raise ScenarioError("tasks, limits: extra tasks and limits run in sampled mode "
                                "only (use --mode sampled)")
        return _continuous(sc, progress)
    if compare_exact is None:
        compare_exact = solver == "dnn"
    if loop == "auto" and _compilable(sc, tasks, limits):
        return _run_compiled([sc], "series", progress, compare_exact, limits)[0]
    return _sampled(sc, progress, compare_exact, tasks, limits)


def _extensions(tasks: Sequence[Task], limits: Sequence[Limit]) -> tuple[list, list]:
    """The extra tasks and limits of a run, checked once (a ``ScenarioError`` naming the
    first that is not a Task / Limit)."""
    try:
        return check_tasks(tasks), check_limits(limits)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None


def _record(sc: Scenario, ts, ps, Rs, rs, taus, xs, m: int, extra: dict) -> dict[str, np.ndarray]:
    pd, vd = sc.trajectory(ts)
    series = {
        "t": ts,
        "p": ps,
        "p_d": pd,
        "v_d": vd,
        "error": pd - ps,
        "theta": paper_euler_angles(np.asarray(Rs)) if len(Rs) else np.zeros((0, 3)),
        "tau": taus,
        "r": rs,
        "lambda1": xs[:, :6],
        "lambda2": xs[:, 6:6 + m],
        "mu": xs[:, 6 + m:],
    }
    series.update(extra)
    return series


def _continuous(sc: Scenario, progress: Progress | None) -> Result:
    g = sc.geometry
    a, bp = g.base_points, g.platform_points
    fk_tol = fk_tolerance(g)
    traj = sc.trajectory
    pose0 = sc.initial_pose
    plant = KinematicPlant(g, pose0)  # checks the stroke at the start
    A2, _ = stack_tasks([PositionTask(np.zeros(3))], pose0)
    A2 = np.ascontiguousarray(A2)
    offset = np.zeros(3)
    B, b = stack_limits(sc.limits, g, pose0)
    L1 = length_scaled_weight(sc.L1, sc.length_scale)
    L2 = np.eye(6) if sc.L2 is None else sc.L2
    m, k = A2.shape[0], B.shape[0]
    n = 6 + m + k
    last = [np.array(pose0.position), np.array(pose0.rotation)]
    gain, eps = sc.gain, sc.eps
    t_report = [0.0]

    W1, W2 = inverse_factor(L1), inverse_factor(L2)
    pd, vd = np.empty(3), np.empty(3)
    A1, rr, alpha = np.empty((6, 6)), np.empty(6), np.empty(3)
    M, c, G, Gm = np.empty((n, n)), np.empty(n), np.empty((6, n)), np.empty((12, 12))
    MV, Gm22 = np.empty((n, n)), np.empty((6, 6))
    K.network_constants_into(np.ascontiguousarray(B, dtype=np.float64), W2, 6 + m, MV, Gm22)
    pr, tau = np.empty(6), np.empty(6)
    pref = np.zeros(6)  # the preferred rate of note 9 (zero unless orientation_gain > 0)
    Rref = np.ascontiguousarray(pose0.rotation)

    def network_at(t: float, r: np.ndarray, x: np.ndarray):
        p, R = last[0].copy(), last[1].copy()
        res, _, status = K.forward_kinematics_into(a, bp, r, p, R, fk_tol, K.PLANT_FK_ITER)
        if status != 0:
            raise KinematicsError(f"t = {t:.4f} s: the legs reached lengths with no pose "
                                  f"(residual {res:.3g} m)")
        last[0], last[1] = p, R
        K.jacobian_into(a, bp, p, R, A1, rr)
        traj.at_into(t, pd, vd)
        K.position_task_into(p, R, offset, pd, vd, gain, A2, alpha)
        K.preferred_rate_into(R, Rref, sc.orientation_gain, pref)
        K.network_matrices_into(A1, A2, alpha, pref, b, W1, W2, MV, Gm22, M, c, G, Gm)
        return p, R

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        x, r = y[:n], y[n:]
        network_at(t, r, x)
        if progress is not None and t - t_report[0] > 0.05 * sc.duration:
            t_report[0] = t
            progress(t / sc.duration)
        out = np.empty(n + 6)
        K.network_derivative_into(x, M, c, 6 + m, eps, out[:n])
        K.network_output_into(x, G, A1, pref, pr, out[n:])
        return out

    n_samples = int(round(sc.duration * sc.rate)) + 1
    ts = np.linspace(0.0, sc.duration, n_samples)
    y0 = np.concatenate([np.zeros(n), plant.lengths])
    wall0 = time.perf_counter()
    # max_step = ε: the network's time constant; it keeps LSODA from stepping over the
    # square's corners, where the reference velocity jumps. rtol/atol: leg lengths ~1 m to
    # 1e-9 m, far below the millimetre errors being measured; atol (on lengths and on the
    # network's state, speeds) in the geometry's length unit, as every length tolerance.
    sol = solve_ivp(rhs, (0.0, sc.duration), y0, method="LSODA", t_eval=ts, rtol=1e-8,
                    atol=1e-10 * g.length_unit, max_step=eps)
    wall = time.perf_counter() - wall0
    if sol.status != 0:
        raise ScenarioError(f"the ODE solver failed: {sol.message}")
    # Reconstruct the recorded quantities at the samples.
    last[0], last[1] = np.array(pose0.position), np.array(pose0.rotation)
    ps, Rs, taus, objs = [], [], [], []
    for t, y in zip(sol.t, sol.y.T, strict=True):
        x, r = np.ascontiguousarray(y[:n]), y[n:]
        p, R = network_at(t, r, x)
        K.network_output_into(x, G, A1, pref, pr, tau)
        ps.append(p)
        Rs.append(R)
        taus.append(tau.copy())
        objs.append(0.5 * (pr - pref) @ L1 @ (pr - pref) + 0.5 * tau @ L2 @ tau)
    xs = sol.y[:n].T
    series = _record(sc, sol.t, np.array(ps), Rs, sol.y[n:].T, np.array(taus), xs, m,
                     {"tau_solver": np.array(taus), "objective": np.array(objs)})
    extra = {"ode_evaluations": int(sol.nfev), "ode_method": "LSODA"}
    return Result(sc, series, compute_metrics(sc, series, wall, extra))


def _sampled(sc: Scenario, progress: Progress | None, compare_exact: bool,
             tasks: Sequence[Task] = (), limits: Sequence[Limit] = ()) -> Result:
    """The sampled run ticked from Python: :meth:`Controller.step` then
    :meth:`KinematicPlant.apply`, one tick at a time (any solver, any tasks and limits)."""
    g = sc.geometry
    plant = make_plant(sc.plant, g, sc.initial_pose,
                       **(sc.plant_options if sc.plant == "mujoco" else {}))
    probes = plant_probes(plant)
    ctrl = _controller(sc, compare_exact, tasks, limits)
    pref = ctrl.packed.segment("pose_rate_ref")  # this tick's preferred rate (note 9), read-only
    faults = _fault_schedule(sc)
    if faults and not hasattr(plant, "set_leg_cap"):
        raise ScenarioError(f"faults: the {sc.plant} plant does not model failed legs")
    dt = 1.0 / sc.rate
    n_ticks = int(round(sc.duration * sc.rate)) + 1
    ts = np.arange(n_ticks) * dt
    cols: dict[str, list] = {k: [] for k in (
        "p", "R", "r", "tau", "tau_solver", "x", "objective", "kkt", "iterations", "clip",
        "gap", "status", "task", "cond", *probes)}
    L1 = length_scaled_weight(sc.L1, sc.length_scale)
    L2 = np.eye(6) if sc.L2 is None else sc.L2
    wall0 = time.perf_counter()
    pose = plant.pose
    failure = ""
    for i, t in enumerate(ts):
        for tick_f, leg, eta in faults:
            if tick_f == i:
                ctrl.set_leg_speed(leg, eta)
                plant.set_leg_cap(leg, eta)
        tau = ctrl.step(t, pose)
        tick = ctrl.last
        s = tick.solution
        cols["p"].append(pose.position)
        cols["R"].append(pose.rotation)
        cols["r"].append(plant.lengths)
        cols["tau"].append(tau)
        cols["tau_solver"].append(s.tau)
        cols["x"].append(np.concatenate([s.lambda1, s.lambda2, s.mu]))
        d = s.pose_rate - pref  # eq (23a), with note 9's preferred rate
        cols["objective"].append(0.5 * d @ L1 @ d + 0.5 * s.tau @ L2 @ s.tau)
        cols["kkt"].append(s.kkt_residual)
        cols["iterations"].append(s.iterations)
        cols["clip"].append(tick.clip)
        cols["gap"].append(tick.gap_to_exact)
        cols["status"].append(TICK_STATUS.index(s.status) if s.status in TICK_STATUS else 2)
        cols["task"].append(tick.task_residual)
        cols["cond"].append(tick.cond)
        for name, probe in probes.items():
            cols[name].append(probe())
        if i < n_ticks - 1:
            try:
                pose = plant.apply(tau, dt)
            except KinematicsError as exc:  # a clear stop: the ticks so far are the result
                failure = f"t = {t:.4f} s: {exc}"
                ts = ts[:i + 1]
                break
        if progress is not None and i % max(1, n_ticks // 20) == 0:
            progress(i / n_ticks)
    wall = time.perf_counter() - wall0
    xs = np.array(cols["x"])
    m = ctrl.build_qp(0.0, sc.initial_pose).m
    series = _record(sc, ts, np.array(cols["p"]), cols["R"], np.array(cols["r"]),
                     np.array(cols["tau"]), xs, m, {
                         "tau_solver": np.array(cols["tau_solver"]),
                         "objective": np.array(cols["objective"]),
                         "kkt_residual": np.array(cols["kkt"]),
                         "iterations": np.array(cols["iterations"], dtype=float),
                         "clip": np.array(cols["clip"]),
                         "gap_to_exact": np.array(cols["gap"]),
                         "status": np.array(cols["status"], dtype=float),
                         "task_residual": np.array(cols["task"]),
                         "cond": np.array(cols["cond"]),
                         **{name: np.array(cols[name]) for name in probes},
                     })
    extra = plant.metrics() if hasattr(plant, "metrics") else {}
    return Result(sc, series, compute_metrics(sc, series, wall, extra),
                  "failed" if failure else "ok", failure)


# ---------------------------------------------------------------------- compiled loops
_RUN_MESSAGES = {
    K.RUN_STROKE: "a leg command would take a leg outside its stroke",
    K.RUN_FK: "the legs reached lengths with no pose (forward kinematics failed)",
}
# Trajectory samples held at once for a batch (platforms × ticks): bounds the memory of the
# pre-computed p_d, ṗ_d to ~100 MB whatever the batch size or the run length.
_CHUNK_SAMPLES = 1 << 21


def _compilable(sc: Scenario, tasks: Sequence[Task] = (),
                limits: Sequence[Limit] = ()) -> bool:
    """Whether the run fits the compiled loop: network, kinematic plant, and tasks and limits
    that declare their compiled forms (as :attr:`Controller.compiled` decides)."""
    # without building the rows: the controller does that, once
    return sc.mode == "sampled" and sc.solver == "dnn" and sc.plant == "kinematic" and \
        has_affine_form([*scenario_limits(sc), *limits]) and \
        compiled_stack([PositionTask(np.zeros(3)), *tasks]) is not None


def _n_ticks(sc: Scenario) -> int:
    return int(round(sc.duration * sc.rate)) + 1


def simulate_batch(scenarios: list[Scenario], *, threads: int | None = None,
                   record: str = "series", tasks: Sequence[Task] = (),
                   limits: Sequence[Limit] = ()) -> list[Result]:
    """Run N sampled network scenarios in lockstep in compiled code, parallel over platforms.

    The scenarios must share ``rate`` and ``duration``; geometry, trajectory, ``η``, ``ε``,
    ``K`` (``sampled_gain``), ``Λ1``, ``Λ2``, tolerance and initial pose may differ. Each
    result equals ``simulate(sc, mode="sampled", solver="dnn", compare_exact=False)``.
    ``record="series"`` keeps every tick (memory O(N × ticks)); ``"metrics"`` keeps only the
    metrics (memory O(N)). ``threads`` caps numba's threads (default: all cores). A scenario
    whose run fails (a leg would leave its stroke, no pose for the legs) stops alone:
    its result has ``status = "failed"``, the reason in ``message`` and the metrics of the
    ticks it ran. ``tasks`` and ``limits`` are added to every scenario's, as in
    :func:`simulate`; when some have no compiled form the scenarios run one after another
    through the Python tick (same results, far slower; see ``docs/extending.md``).
    """
    tasks, limits = _extensions(tasks, limits)
    if record not in ("series", "metrics"):
        raise ScenarioError(f"record: expected 'series' or 'metrics', got {record!r}")
    scenarios = list(scenarios)
    if not scenarios:
        return []
    prepared = []
    for i, sc in enumerate(scenarios):
        if not isinstance(sc, Scenario):
            raise ScenarioError(f"scenarios[{i}]: expected a Scenario, got {type(sc).__name__}")
        sc = sc._sampled_network()
        if sc.plant != "kinematic":
            raise ScenarioError(f"scenarios[{i}]: the {sc.plant} plant is not batched "
                                "(run it with simulate)")
        prepared.append(sc)
    rate, duration = prepared[0].rate, prepared[0].duration
    for i, sc in enumerate(prepared):
        if sc.rate != rate or sc.duration != duration:
            raise ScenarioError(f"scenarios[{i}]: rate and duration must be those of "
                                f"scenarios[0] ({rate:g} Hz, {duration:g} s)")
    if not _compilable(prepared[0], tasks, limits):  # the same for all: the same extras
        out = []
        for sc in prepared:
            res = _sampled(sc, None, False, tasks, limits)
            out.append(res if record == "series" else
                       Result(sc, {}, res.metrics, res.status, res.message))
        return out
    if threads is not None:
        import numba

        if not (isinstance(threads, int) and 1 <= threads <= numba.config.NUMBA_NUM_THREADS):
            raise ScenarioError(f"threads: expected 1..{numba.config.NUMBA_NUM_THREADS}, "
                                f"got {threads!r}")
        before = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            return _run_compiled(prepared, record, None, limits=limits)
        finally:
            numba.set_num_threads(before)
    return _run_compiled(prepared, record, None, limits=limits)


def _run_compiled(scs: list[Scenario], record: str, progress: Progress | None,
                  compare_exact: bool = False, limits: Sequence[Limit] = ()) -> list[Result]:
    """The compiled loop on each scenario's controller and kinematic plant (their packed
    buffers, copied): :func:`~stewart_dnn._kernels.sampled_loop` for one scenario,
    :func:`~stewart_dnn._kernels.batch_loop` (parallel over platforms) for more."""
    N = len(scs)
    T = _n_ticks(scs[0])
    dt = 1.0 / scs[0].rate
    ts = np.arange(T) * dt
    # validates and lays out each one's limits
    ctrls = [_controller(sc, limits=limits).packed for sc in scs]
    if not all(c.compiled for c in ctrls):
        raise ScenarioError("the compiled loop runs the network with built-in limits only")
    kk = [c.k for c in ctrls]
    nmax = 9 + max(kk)
    ws = np.zeros((N, max(c.ws.size for c in ctrls)))
    for i, c in enumerate(ctrls):
        ws[i, :c.ws.size] = c.ws
    iw = np.array([c.iw for c in ctrls])
    # the plant checks the stroke at the start
    plant = np.array([KinematicPlant(sc.geometry, sc.initial_pose).packed for sc in scs])
    schedules = [_fault_schedule(sc) for sc in scs]
    faults = np.zeros((N, max(1, max(len(f) for f in schedules)), K.FAULT_SIZE))
    faults[:, :, K.FAULT_TICK] = -1
    for i, fs in enumerate(schedules):
        for j, (tick, leg, eta) in enumerate(fs):
            faults[i, j, [K.FAULT_TICK, K.FAULT_LEG, K.FAULT_ETA]] = tick, leg, eta
    runs = np.zeros((N, K.BATCH_SIZE), dtype=np.int64)  # every status RUN_OK
    acc = np.zeros((N, K.ACC_SIZE))
    series = record == "series"
    L = T if series else 0
    rec = {key: np.zeros((N, L, *shape)) for key, (_, shape) in K.REC_FIELDS.items()}
    rec["x"] = np.zeros((N, L, nmax))
    chunk = max(16, min(T, _CHUNK_SAMPLES // N))
    buf = np.zeros((N, min(chunk, T) if series else 0, K.REC_X + nmax))
    wall0 = time.perf_counter()
    for i0 in range(0, T, chunk):
        i1 = min(T, i0 + chunk)
        traj = np.empty((N, i1 - i0, 6))  # p_d, ṗ_d
        for i, sc in enumerate(scs):
            if runs[i, K.BATCH_STATUS] == K.RUN_OK:
                traj[i, :, :3], traj[i, :, 3:] = sc.trajectory(ts[i0:i1])
        if N == 1:  # no parallel loop to compile or start
            status, done = K.sampled_loop(ws[0], iw[0], plant[0], faults[0], dt, traj[0], i0,
                                          T, buf[0], acc[0], series)
            runs[0] = status, runs[0, K.BATCH_TICKS] + done
        else:
            K.batch_loop(ws, iw, plant, faults, dt, traj, i0, T, buf, acc, runs, series)
        if series:
            rows = buf[:, :i1 - i0]
            for key, (col, shape) in K.REC_FIELDS.items():
                size = int(np.prod(shape))
                rec[key][:, i0:i1] = rows[..., col:col + size].reshape(rows.shape[:2] + shape)
            rec["x"][:, i0:i1] = rows[..., K.REC_X:]
        if progress is not None:
            progress(i1 / T)
        if not (runs[:, K.BATCH_STATUS] == K.RUN_OK).any():
            break
    wall = (time.perf_counter() - wall0) / N
    out = []
    for i, sc in enumerate(scs):
        status, done = int(runs[i, K.BATCH_STATUS]), int(runs[i, K.BATCH_TICKS])
        ok = status == K.RUN_OK
        message = "" if ok else (f"t = {(done - 1) * dt:.4f} s: "
                                 f"{_RUN_MESSAGES.get(status, 'the run failed')}")
        if series:
            n_i = done
            xs = rec["x"][i, :n_i, :9 + kk[i]]
            o = rec["out"][i, :n_i]
            s = _record(sc, ts[:n_i], rec["p"][i, :n_i], rec["R"][i, :n_i],
                        rec["r"][i, :n_i], rec["tau"][i, :n_i], xs, 3, {
                            "tau_solver": rec["tau_solver"][i, :n_i],
                            "objective": rec["objective"][i, :n_i],
                            "kkt_residual": o[:, K.O_KKT].copy(),
                            "iterations": o[:, K.O_ITER].copy(),
                            "clip": o[:, K.O_CLIP].copy(),
                            "status": o[:, K.O_STATUS].copy(),
                            "task_residual": o[:, K.O_TASK].copy(),
                            "cond": o[:, K.O_COND].copy(),
                            "gap_to_exact": _gap_to_exact(sc, ts[:n_i], rec["p"][i, :n_i],
                                                          rec["R"][i, :n_i],
                                                          rec["tau_solver"][i, :n_i], limits)
                            if compare_exact else np.full(n_i, np.nan),
                        })
            metrics = compute_metrics(sc, s, wall, {})
        else:
            s = {}
            metrics = metrics_from_acc(sc, acc[i], wall)
        out.append(Result(sc, s, metrics, "ok" if ok else "failed", message))
    return out


def scenario_limits(sc: Scenario) -> list:
    """The limits a sampled run of ``sc`` enforces: ``|τ| ≤ η`` (Sec. VII-B), and the leg
    stroke at velocity level over one control period when ``[controller] stroke = true``."""
    limits = list(sc.limits)
    if getattr(sc, "stroke", False):
        limits.append(StrokeLimit(1.0 / sc.rate, getattr(sc, "stroke_margin", 0.0)))
    return limits


def _controller(sc: Scenario, compare_exact: bool = False, tasks: Sequence[Task] = (),
                limits: Sequence[Limit] = ()) -> Controller:
    return Controller(sc.geometry, sc.trajectory, [*scenario_limits(sc), *limits],
                      solver=sc.solver, tasks=tasks,
                      gain=sc.gain, L1=sc.L1, L2=sc.L2, eps=sc.eps, tol=sc.tol,
                      max_iter=sc.max_iter, compare_exact=compare_exact, polish=sc.polish,
                      cond_threshold=getattr(sc, "cond_threshold", COND_THRESHOLD),
                      orientation_gain=sc.orientation_gain,
                      orientation_ref=sc.initial_pose.rotation, length_scale=sc.length_scale,
                      # polish = false asks for the paper's network alone (note 7): no
                      # polish, and no relaxation either (note 8)
                      rho=RHO if sc.polish else 0.0)


def _fault_schedule(sc: Scenario) -> list[tuple[int, int, float]]:
    """``(tick, leg, η)`` per fault: from its first tick at or after ``at``, the leg moves at
    most ``η`` (0 when locked), for the plant whatever it is sent, and for the controller."""
    out = []
    for f in getattr(sc, "faults", ()):
        tick = int(np.ceil(f.at * sc.rate - 1e-9))
        eta = 0.0 if f.kind == "locked" else float(f.eta)
        out.append((tick, int(f.leg), eta))
    return out


def metrics_from_acc(sc: Scenario, acc: np.ndarray, wall_s: float) -> dict:
    """The metrics of :func:`~stewart_dnn.metrics.compute_metrics` from the running sums
    that the compiled loop keeps when no series is recorded (``record="metrics"``)."""
    n = int(acc[K.ACC_TICKS])
    eta = float(sc.eta)
    return {
        "max_error_m": float(acc[K.ACC_ERR_MAX]),
        "rms_error_m": float(np.sqrt(acc[K.ACC_ERR_SQ] / max(n, 1))),
        "max_error_after_transient_m": float(acc[K.ACC_ERR_MAX_AFTER])
        if acc[K.ACC_AFTER_ANY] else float("nan"),
        AFTER_SETTLE: float(acc[K.ACC_ERR_MAX_SETTLE])
        if np.any(np.arange(n) * (1.0 / sc.rate) > SETTLE_S) else float("nan"),
        "final_error_m": float(acc[K.ACC_ERR_FINAL]),
        "max_abs_tau": float(acc[K.ACC_TAU_SOLVER_MAX]),
        "max_abs_command": float(acc[K.ACC_TAU_SENT_MAX]),
        "eta": eta,
        "max_bound_violation": float(max(0.0, acc[K.ACC_TAU_SENT_MAX] - eta)),
        "energy": float(acc[K.ACC_ENERGY]),
        "wall_s": float(wall_s),
        "samples": n,
        "clipped_ticks": int(acc[K.ACC_CLIPPED]),
        "max_clip": float(acc[K.ACC_CLIP_MAX]),
        "max_kkt_residual": float(acc[K.ACC_KKT_MAX]),
        "mean_iterations": float(acc[K.ACC_ITER_SUM] / max(n, 1)),
        "max_iterations": int(acc[K.ACC_ITER_MAX]),
        "max_gap_to_exact": float("nan"),
        "relaxed_ticks": int(acc[K.ACC_RELAXED]),
        "max_iter_ticks": int(acc[K.ACC_MAX_ITER_TICKS]),
        "invalid_input_ticks": int(acc[K.ACC_INVALID_INPUT]),
        "failed_ticks": int(acc[K.ACC_FAILED]),
        "max_task_residual": float(acc[K.ACC_TASK_MAX]),
        "max_cond": float(acc[K.ACC_COND_MAX]),
        "singular_ticks": int(acc[K.ACC_SINGULAR]),
    }


def _gap_to_exact(sc: Scenario, ts: np.ndarray, ps: np.ndarray, Rs: np.ndarray,
                  tau_solver: np.ndarray, limits: Sequence[Limit] = ()) -> np.ndarray:
    """``max |τ − τ_exact|`` per tick, each tick's QP solved exactly (daqp).

    The QP of a tick is a function of its time and measured pose, so it is rebuilt after the
    compiled loop, exactly as a :class:`Controller` with ``compare_exact`` builds it.
    """
    ctrl = Controller(sc.geometry, sc.trajectory, [*scenario_limits(sc), *limits],
                      solver="exact",
                      gain=sc.gain, L1=sc.L1, L2=sc.L2, eps=sc.eps, tol=sc.tol,
                      max_iter=sc.max_iter, cond_threshold=0.0,
                      orientation_gain=sc.orientation_gain,
                      orientation_ref=sc.initial_pose.rotation, length_scale=sc.length_scale)
    gap = np.empty(len(ts))
    for i, t in enumerate(ts):
        for tick_f, leg, eta in _fault_schedule(sc):
            if tick_f == i:
                ctrl.set_leg_speed(leg, eta)
        ctrl.step_arrays(float(t), np.ascontiguousarray(ps[i]), np.ascontiguousarray(Rs[i]))
        sol = ctrl.last.solution
        gap[i] = float(np.max(np.abs(tau_solver[i] - sol.tau))) \
            if sol.status in ("optimal", "relaxed") else np.inf
    return gap
