"""Run a scenario: ``simulate(scenario, mode, solver, **overrides) -> Result``.

Two modes (design notes, "Two ways to run the network"):

* ``"continuous"`` (paper-faithful): the network ODE (eq 33) and the legs ``ṙ = τ`` are one
  ODE system, integrated by ``scipy.integrate.LSODA`` (``solve_ivp``'s loop; it switches to a stiff
  method when ``ε`` makes the network stiff). The pose at each evaluation is the forward
  kinematics of the integrated legs; ``A1`` is recomputed from it (eq 19, "computed in real
  time"). Samples are recorded at ``rate`` Hz. Only ``solver="dnn"`` exists in this mode.
* ``"sampled"`` (a real controller): a :class:`~stewart_dnn.controller.Controller` ticks at
  ``rate`` Hz against a plant (:func:`~stewart_dnn.plants.make_plant`: the ideal
  :class:`~stewart_dnn.plants.KinematicPlant`, or ``"mujoco"``, a physics model); each
  command is held for one period. Any solver. With the network (or a neural solver of
  ``docs/neural-solvers.md``) on the kinematic plant the whole loop (controller and plant)
  runs in compiled code on their packed buffers (:func:`stewart_dnn._kernels.sampled_loop`),
  the trajectory sampled beforehand in chunks;
  ``loop="python"`` runs the same ticks one :meth:`Controller.step` at a time, and so does
  every run on the MuJoCo plant (MuJoCo steps ``nstep`` physics steps per tick).

:func:`simulate_batch` runs many sampled scenarios in lockstep, in parallel over platforms.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import numpy as np
from scipy.integrate import LSODA

from . import _kernels as K
from .controller import (
    COND_THRESHOLD,
    Controller,
    ControllerOptions,
    length_scaled_weight,
    status_code,
)
from .errors import Interrupted, KinematicsError, ScenarioError
from .kinematics import fk_tolerance
from .limits import Limit, StrokeLimit, box_rows, check_limits, has_affine_form, stack_limits
from .metrics import compute_metrics, metrics_from_acc
from .plants import PLANTS, KinematicPlant, make_plant, plant_probes
from .pose import paper_euler_angles
from .qp import RHO
from .result import Result
from .scenario import MAX_SERIES_TICKS, MEMORY_BUDGET_BYTES, MODES, SERIES_BYTES_PER_TICK, Scenario
from .solvers import METHODS, NEURAL
from .solvers.dnn import inverse_factor
from .tasks import PositionTask, Task, check_tasks, compiled_stack, stack_tasks, task_errors

__all__ = ["simulate", "simulate_batch", "check_series_size", "LOOPS", "RECORDS",
           "COMPARE_EXACT", "COMPARE_TICKS"]

LOOPS = ("auto", "python")
#: What a run keeps: every tick's series, or only the running metrics (bounded memory).
RECORDS = ("series", "metrics")
# How many ticks a sampled run also solves exactly (daqp) for ``max_gap_to_exact``: "all";
# "sampled", every tick of a run of at most COMPARE_TICKS ticks and COMPARE_TICKS evenly
# spaced ones of a longer run (a daqp solve from Python costs ~8 compiled ticks, so the
# comparison costs at most ~1 s whatever the run's length); "off".
COMPARE_EXACT = ("all", "sampled", "off")
COMPARE_TICKS = 10_000

Progress = Callable[[float], None]


def simulate(
    scenario: Scenario | str,
    mode: str | None = None,
    solver: str | None = None,
    progress: Progress | None = None,
    compare_exact: bool | str | None = None,
    loop: str = "auto",
    plant: str | None = None,
    tasks: Sequence[Task] = (),
    limits: Sequence[Limit] = (),
    record: str = "series",
    **overrides: Any,
) -> Result:
    """Run ``scenario`` (a :class:`Scenario` or a name/path for :meth:`Scenario.load`).

    ``mode`` and ``solver`` default to the scenario's. ``overrides`` replace scenario fields
    (``gain``, ``eta``, ``eps``, ``duration``, ``rate``, ``tol``, ``max_iter``, ...). In
    sampled mode the gain is ``overrides["gain"]`` if given, else the scenario's
    ``sampled_gain``. ``compare_exact`` (:data:`COMPARE_EXACT`: ``"all"`` or ``True``,
    ``"sampled"``, ``"off"`` or ``False``; default ``"sampled"`` for sampled ``dnn`` runs,
    else off) solves the ticks' QPs exactly too and reports ``max_gap_to_exact`` over them
    (metrics ``gap_to_exact_ticks``, and ``gap_to_exact_s``, its time, beside ``wall_s``).
    ``progress(fraction)`` is called
    now and then. ``loop="auto"`` runs a sampled network run (the paper's or a neural
    solver's) as one compiled loop;
    ``loop="python"`` ticks :class:`Controller` and :class:`KinematicPlant` from Python (the
    two agree to round-off). ``plant`` (``"kinematic"`` or ``"mujoco"``, default the
    scenario's) is what the commands drive; the MuJoCo plant runs sampled only (the default
    mode with it), ticked from Python. ``tasks`` (stacked below the position task) and
    ``limits`` (enforced with the scenario's own) are :class:`~stewart_dnn.tasks.Task` and
    :class:`~stewart_dnn.limits.Limit` objects, your own included (sampled mode): the run is
    compiled when they all have compiled forms (:attr:`Controller.compiled`), else ticked
    from Python. Ctrl-C raises :class:`~stewart_dnn.errors.Interrupted` (a
    ``KeyboardInterrupt``) whose ``result`` is the run up to the tick (or sample) reached,
    with ``status = "interrupted"``. ``record="metrics"`` keeps no series, only the running
    metrics of the compiled loop (bounded memory for any length; no exact comparison); a
    ``"series"`` run longer than :data:`~stewart_dnn.scenario.MAX_SERIES_TICKS` is refused
    before any work.
    """
    tasks, limits = _extensions(tasks, limits)
    if record not in RECORDS:
        raise ScenarioError(f"record: expected one of {', '.join(RECORDS)}, got {record!r}")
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
        if solver in NEURAL and not (tasks or limits or record == "metrics"):
            from .solvers.neural import continuous_run  # the other networks' ODEs

            check_series_size(_n_ticks(sc))
            return _finished(continuous_run(sc, progress))
        if solver != "dnn":
            raise ScenarioError(
                f"solver: continuous mode integrates the network ODE; {solver!r} has no "
                "dynamics (use --mode sampled)")
        if tasks or limits:
            raise ScenarioError("tasks, limits: extra tasks and limits run in sampled mode "
                                "only (use --mode sampled)")
        if record == "metrics":
            raise ScenarioError("record: 'metrics' runs the compiled sampled loop only "
                                "(use --mode sampled, or record the series)")
        check_series_size(_n_ticks(sc))
        return _finished(_continuous(sc, progress))
    if record == "metrics":
        _check_metrics_stack(sc)
        if not (loop == "auto" and _compilable(sc, tasks, limits)):
            raise ScenarioError("record: 'metrics' needs the compiled loop (the network solver "
                                "on the kinematic plant, with compiled tasks and limits)")
        if compare_exact not in (None, False, "off"):
            raise ScenarioError("compare_exact: the exact comparison needs the recorded series "
                                "(use record 'series', or compare_exact 'off')")
        return _finished(_run_compiled([sc], "metrics", progress, 0, limits, tasks)[0])
    check_series_size(_n_ticks(sc))
    stride = _compare_stride(compare_exact, solver, _n_ticks(sc))
    if loop == "auto" and _compilable(sc, tasks, limits):
        return _finished(_run_compiled([sc], "series", progress, stride, limits, tasks)[0])
    return _finished(_sampled(sc, progress, stride, tasks, limits))


def _check_metrics_stack(sc: Scenario) -> None:
    """``record="metrics"`` of a task stack: the compiled loop keeps the running error of its
    first point task (``p_d − (p + R e')``, ``_kernels.point_task_error_into``); a stack
    without one (orientation, height or linear tasks only) records the series."""
    from .tasks import PointingTask, PoseTask, PositionTask

    if sc.tasks and not any(isinstance(t, (PositionTask, PoseTask, PointingTask))
                            and getattr(t, "path", None) is not None for t in sc.tasks):
        raise ScenarioError("record: 'metrics' keeps the running error of a task stack's "
                            "first point task (position, pose or pointing on a path); this "
                            "stack has none: record the series")


def check_series_size(ticks: int, what: str = "run.duration × run.rate") -> None:
    """Refuse, before any work, a recorded series of ``ticks`` ticks (all runs together) above
    :data:`~stewart_dnn.scenario.MAX_SERIES_TICKS`, the memory budget's share."""
    if ticks > MAX_SERIES_TICKS:
        raise ScenarioError(
            f"{what}: {ticks:.3g} recorded ticks would take about "
            f"{ticks * SERIES_BYTES_PER_TICK / 1e9:.3g} GB, above the memory budget of "
            f"{MEMORY_BUDGET_BYTES / 1e9:g} GB (at most {MAX_SERIES_TICKS:.3g} ticks, "
            "MAX_SERIES_TICKS); use --record metrics (record=\"metrics\": running metrics "
            "only), a shorter run or a lower rate")


def _compare_stride(compare_exact: bool | str | None, solver: str, n_ticks: int) -> int:
    """Ticks from one exact comparison to the next (0: none) for ``compare_exact``."""
    if compare_exact is None:
        compare_exact = "sampled" if solver == "dnn" else "off"
    mode = ("all" if compare_exact else "off") if isinstance(compare_exact, bool) \
        else compare_exact
    if mode not in COMPARE_EXACT:
        raise ScenarioError(f"compare_exact: expected one of {', '.join(COMPARE_EXACT)} "
                            f"(or True/False), got {compare_exact!r}")
    return {"all": 1, "off": 0}.get(mode, -(-n_ticks // COMPARE_TICKS))


_Res = TypeVar("_Res", Result, list[Result])


def _finished(res: _Res) -> _Res:
    """``res``, or :class:`Interrupted` carrying it when Ctrl-C stopped the run."""
    stopped = [r for r in (res if isinstance(res, list) else [res])
               if r.status == "interrupted"]
    if stopped:
        raise Interrupted(res, stopped[0].message)
    return res


def _interrupted(what: str, n: int, total: int, dt: float) -> str:
    return f"interrupted at t = {(n - 1) * dt:.4f} s ({what} {n} of {total})"


def _build(build: Callable[[bool], Any], stopped: bool) -> Any:
    """``build(stopped)``, the result made from the ticks run; a Ctrl-C while it is made
    (after the last tick) makes it again, marked interrupted: a late Ctrl-C never loses the
    ticks computed (a second one does stop at once)."""
    try:
        return build(stopped)
    except KeyboardInterrupt:
        return build(True)


def _extensions(tasks: Sequence[Task], limits: Sequence[Limit]) -> tuple[list, list]:
    """The extra tasks and limits of a run, checked once (a ``ScenarioError`` naming the
    first that is not a Task / Limit)."""
    try:
        return check_tasks(tasks), check_limits(limits)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None


def _record(sc: Scenario, ts, ps, Rs, rs, taus, xs, m: int, extra: dict) -> dict[str, np.ndarray]:
    pd, vd = sc.trajectory(ts)
    errors: dict[str, np.ndarray] = {}
    if sc.tasks and len(ts):  # the errors of the stack's tasks (its point's, its rotation's)
        errors = task_errors(sc.tasks, ts, np.asarray(ps), np.asarray(Rs))
        pd, vd = errors.pop("p_d", pd), errors.pop("v_d", vd)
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
    series.update(errors)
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
    Bc = np.ascontiguousarray(B, dtype=np.float64)
    K.network_constants_into(Bc, W2, 6 + m, MV, Gm22)
    pr, tau = np.empty(6), np.empty(6)
    pref = np.zeros(6)  # the preferred rate of note 9 (zero unless orientation_gain > 0)
    tq = K.TickQP(M, c, G, A1, A2, alpha, pref, Bc, b, box_rows(Bc), L1, L2)
    consts = K.NetworkConstants(W1, W2, MV, Gm22)
    nm_work = np.empty(6 * (6 + m))
    Rref = np.ascontiguousarray(pose0.rotation)

    # a rotary rig (docs/rotary.md): r are servo angles, FK and J_a by its actuation
    act = np.array(g.packed_actuation) if g.is_rotary else None
    fk_work = np.empty(K.FK_WORK)

    def network_at(t: float, r: np.ndarray, x: np.ndarray):
        p, R = last[0].copy(), last[1].copy()
        if act is None:
            res, _, status = K.forward_kinematics_into(a, bp, r, p, R, fk_tol, K.PLANT_FK_ITER)
        else:
            res, _, status = K.actuator_fk_work(act, a, bp, np.ascontiguousarray(r), p, R,
                                                fk_tol, K.PLANT_FK_ITER, fk_work)
        if status != 0:
            raise KinematicsError(f"t = {t:.4f} s: the legs reached lengths with no pose "
                                  f"(residual {res:.3g} m)")
        last[0], last[1] = p, R
        if act is None:
            K.jacobian_into(a, bp, p, R, A1, rr)
        else:
            K.actuator_jacobian_into(act, a, bp, p, R, A1, rr)
        traj.at_into(t, pd, vd)
        K.position_task_into(p, R, offset, pd, vd, gain, A2, alpha)
        K.preferred_rate_into(R, Rref, sc.orientation_gain, pref)
        K.network_matrices_into(tq, consts, Gm, nm_work)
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
    sol_t, sol_y, nfev, failure, stopped, restarts = _lsoda(
        rhs, y0, ts, rtol=1e-8, atol=1e-10 * g.length_unit, max_step=eps)
    wall = time.perf_counter() - wall0
    if failure:
        raise ScenarioError(f"the ODE solver failed: {failure}")
    # Reconstruct the recorded quantities at the samples.
    last[0], last[1] = np.array(pose0.position), np.array(pose0.rotation)
    ps, Rs, taus, objs = [], [], [], []
    try:
        for t, y in zip(sol_t, sol_y.T, strict=True):
            x, r = np.ascontiguousarray(y[:n]), y[n:]
            p, R = network_at(t, r, x)
            K.network_output_into(x, G, A1, pref, pr, tau)
            ps.append(p)
            Rs.append(R)
            taus.append(tau.copy())
            objs.append(0.5 * (pr - pref) @ L1 @ (pr - pref) + 0.5 * tau @ L2 @ tau)
    except KeyboardInterrupt:  # keep the samples reconstructed
        stopped = True
    k = min(len(ps), len(Rs), len(taus), len(objs))
    if k == 0:
        raise Interrupted(None, "interrupted before the first sample")
    del ps[k:], Rs[k:], taus[k:], objs[k:]
    sol_t, sol_y = sol_t[:k], sol_y[:, :k]

    def build(stopped: bool) -> Result:
        xs = sol_y[:n].T
        series = _record(sc, sol_t, np.array(ps), Rs, sol_y[n:].T, np.array(taus), xs, m,
                         {"tau_solver": np.array(taus), "objective": np.array(objs)})
        extra = {"ode_evaluations": int(nfev), "ode_method": "LSODA",
                 "ode_restarts": restarts}
        metrics = compute_metrics(sc, series, wall, extra)
        if stopped:
            return Result(sc, series, metrics, "interrupted",
                          _interrupted("sample", k, n_samples, 1.0 / sc.rate))
        return Result(sc, series, metrics)

    return _build(build, stopped)


# Steps in a row at one time that make LSODA's step "t + h = t": it has stopped at a jump of
# the right-hand side in time (a square's corner) that it cannot step over, and would go on
# stepping on the spot for ever (ODEPACK only warns of it).
STALL_STEPS = 50
# How far past such a jump the integration starts again, in the network's time constant ε
# (the ``max_step`` of every continuous run): a billionth of it, 1e-12 s on the square
# (ε = 1 ms), 1e-11 s on the circle and the infinity sign (ε = 10 ms).
RESTART_SKIP = 1e-9


def _lsoda(fun: Callable, y0: np.ndarray, ts: np.ndarray, **options: Any
           ) -> tuple[np.ndarray, np.ndarray, int, str, bool, int]:
    """``solve_ivp(fun, (ts[0], ts[-1]), y0, method="LSODA", t_eval=ts, **options)`` with
    its loop written out here (the same steps, the same samples from each step's dense
    output), so that a Ctrl-C keeps the samples reached, and so that a stall is seen: when
    LSODA's step has fallen below the resolution of ``t`` (``STALL_STEPS`` steps without
    moving, at a jump of ``fun`` in time), a new LSODA starts from its state
    ``RESTART_SKIP × max_step`` later. Returns ``(t, y, nfev, failure, interrupted,
    restarts)``: the samples (``y`` one column each), the right-hand side's evaluations, the
    solver's message if it failed (else ``""``), whether Ctrl-C stopped it, and how many
    times it was started again."""
    t_end = float(ts[-1])
    skip = RESTART_SKIP * float(options.get("max_step", t_end - float(ts[0])))
    solver = LSODA(fun, float(ts[0]), y0, t_end, **options)
    t_out, y_out = [], []
    i, failure, stopped = 0, "", False
    nfev, restarts, still, t_last = 0, 0, 0, -np.inf
    try:
        while solver.status == "running":
            message = solver.step()
            if solver.status == "failed":
                failure = message or "a step failed"
                break
            still = still + 1 if solver.t <= t_last else 0
            t_last = solver.t
            if still >= STALL_STEPS:  # stopped at a jump: start again just past it
                t_new = solver.t + skip
                if t_new >= t_end:  # within `skip` of the end: the last samples held there
                    y_out.append(np.repeat(solver.y[:, None], len(ts) - i, axis=1))
                    t_out.append(ts[i:])
                    break
                nfev += solver.nfev
                restarts += 1
                solver = LSODA(fun, t_new, solver.y.copy(), t_end, **options)
                still, t_last = 0, -np.inf
                continue
            j = int(np.searchsorted(ts, solver.t, side="right"))  # samples up to this step
            if j > i:
                y_out.append(solver.dense_output()(ts[i:j]))
                t_out.append(ts[i:j])
                i = j
    except KeyboardInterrupt:
        stopped = True
    k = min(len(t_out), len(y_out))
    t = np.hstack(t_out[:k]) if k else np.empty(0)
    y = np.hstack(y_out[:k]) if k else np.empty((len(y0), 0))
    return t, y, nfev + solver.nfev, failure, stopped, restarts


def _sampled(sc: Scenario, progress: Progress | None, compare_exact: int,
             tasks: Sequence[Task] = (), limits: Sequence[Limit] = ()) -> Result:
    """The sampled run ticked from Python: :meth:`Controller.step` then
    :meth:`KinematicPlant.apply`, one tick at a time (any solver, any tasks and limits).
    ``compare_exact``: ticks from one exact comparison to the next (0: none), the
    comparison made inside the tick (its time is part of ``wall_s``)."""
    g = sc.geometry
    plant = make_plant(sc.plant, g, sc.initial_pose,
                       **(sc.plant_options if sc.plant == "mujoco" else {}))
    probes = plant_probes(plant)
    ctrl = _controller(sc, compare_exact > 0, tasks, limits)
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
    done, stopped = 0, False
    try:
        for i, t in enumerate(ts):
            for tick_f, leg, eta in faults:
                if tick_f == i:
                    ctrl.set_leg_speed(leg, eta)
                    plant.set_leg_cap(leg, eta)
            if compare_exact > 1:  # "sampled": only every compare_exact-th tick
                ctrl.compare_exact = i % compare_exact == 0
            tau = ctrl.step(t, pose)
            tick = ctrl.last
            assert tick is not None  # a step was just taken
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
            cols["status"].append(status_code(s.status))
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
            done = i + 1  # the records of tick i are complete
            if progress is not None and i % max(1, n_ticks // 20) == 0:
                progress(i / n_ticks)
    except KeyboardInterrupt:  # keep the ticks recorded
        if done == 0:
            raise Interrupted(None, "interrupted before the first tick") from None
        for col in cols.values():
            del col[done:]
        ts = ts[:done]
        stopped = True
    wall = time.perf_counter() - wall0

    def build(stopped: bool) -> Result:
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
        extra = dict(plant.metrics()) if hasattr(plant, "metrics") else {}
        gap = series["gap_to_exact"]
        # the comparisons run inside the ticks, not timed apart: null when there were any
        extra.update(gap_to_exact_ticks=int(np.sum(~np.isnan(gap))),
                     gap_to_exact_s=float("nan") if compare_exact else 0.0)
        if stopped:
            return Result(sc, series, compute_metrics(sc, series, wall, extra), "interrupted",
                          _interrupted("tick", len(ts), n_ticks, dt))
        return Result(sc, series, compute_metrics(sc, series, wall, extra),
                      "failed" if failure else "ok", failure)

    return _build(build, stopped)


# ---------------------------------------------------------------------- compiled loops
_RUN_MESSAGES = {
    K.RUN_STROKE: "a leg command would take a leg outside its stroke",
    K.RUN_FK: "the legs reached lengths with no pose (forward kinematics failed)",
}
# Trajectory samples held at once for a batch (platforms × ticks): bounds the memory of the
# pre-computed p_d, ṗ_d to ~100 MB whatever the batch size or the run length.
_CHUNK_SAMPLES = 1 << 21
# Ticks per chunk at most: a Ctrl-C (raised in Python, between two chunks) and the progress
# come every ~0.2 s of a single compiled run, not once at its end.
_CHUNK_TICKS = 1 << 14


def _compilable(sc: Scenario, tasks: Sequence[Task] = (),
                limits: Sequence[Limit] = ()) -> bool:
    """Whether the run fits the compiled loop: a network (the paper's or a neural solver of
    ``docs/neural-solvers.md``), kinematic plant, and tasks and limits that declare their
    compiled forms (as :attr:`Controller.compiled` decides)."""
    # without building the rows: the controller does that, once
    stack = [*sc.tasks, *tasks] if sc.tasks else [PositionTask(np.zeros(3)), *tasks]
    return sc.mode == "sampled" and sc.solver in ("dnn", *NEURAL) and \
        sc.plant == "kinematic" and \
        has_affine_form([*scenario_limits(sc), *limits]) and \
        compiled_stack(stack) is not None


def _n_ticks(sc: Scenario) -> int:
    return int(round(sc.duration * sc.rate)) + 1


def simulate_batch(scenarios: list[Scenario], *, threads: int | None = None,
                   record: str = "series", tasks: Sequence[Task] = (),
                   limits: Sequence[Limit] = ()) -> list[Result]:
    """Run N sampled network scenarios in lockstep in compiled code, parallel over platforms.

    The scenarios must share ``rate`` and ``duration``; geometry, trajectory, ``η``, ``ε``,
    ``K`` (``sampled_gain``), ``Λ1``, ``Λ2``, tolerance and initial pose may differ. Each
    result equals ``simulate(sc, mode="sampled", solver="dnn", compare_exact=False)``, or
    with the scenario's solver when it is a neural one (``docs/neural-solvers.md``; those
    run in the same compiled loop).
    ``record="series"`` keeps every tick (memory O(N × ticks)); ``"metrics"`` keeps only the
    metrics (memory O(N)). ``threads`` caps numba's threads (default: all cores). A scenario
    whose run fails (a leg would leave its stroke, no pose for the legs) stops alone:
    its result has ``status = "failed"``, the reason in ``message`` and the metrics of the
    ticks it ran. ``tasks`` and ``limits`` are added to every scenario's, as in
    :func:`simulate`; when some have no compiled form the scenarios run one after another
    through the Python tick (same results, far slower; see ``docs/extending.md``).
    """
    tasks, limits = _extensions(tasks, limits)
    if record not in RECORDS:
        raise ScenarioError(f"record: expected one of {', '.join(RECORDS)}, got {record!r}")
    scenarios = list(scenarios)
    if not scenarios:
        return []
    prepared = []
    for i, sc in enumerate(scenarios):
        if not isinstance(sc, Scenario):
            raise ScenarioError(f"scenarios[{i}]: expected a Scenario, got {type(sc).__name__}")
        # the other networks keep their solver (docs/neural-solvers.md)
        sc = sc._sampled_network() if sc.solver not in NEURAL else sc.with_overrides(
            mode="sampled", gain=sc.sampled_gain)
        if sc.plant != "kinematic":
            raise ScenarioError(f"scenarios[{i}]: the {sc.plant} plant is not batched "
                                "(run it with simulate)")
        prepared.append(sc)
    rate, duration = prepared[0].rate, prepared[0].duration
    for i, sc in enumerate(prepared):
        if sc.rate != rate or sc.duration != duration:
            raise ScenarioError(f"scenarios[{i}]: rate and duration must be those of "
                                f"scenarios[0] ({rate:g} Hz, {duration:g} s)")
    if record == "series":
        check_series_size(len(prepared) * _n_ticks(prepared[0]),
                          "scenarios × run.duration × run.rate")
    else:
        for sc in prepared:
            _check_metrics_stack(sc)
    if not all(_compilable(sc, tasks, limits) for sc in prepared):
        out: list[Result] = []
        for sc in prepared:
            try:
                res = _sampled(sc, None, False, tasks, limits)
            except Interrupted as exc:  # before this one's first tick: the others are kept
                raise Interrupted(out, str(exc)) from None
            out.append(res if record == "series" else
                       Result(sc, {}, res.metrics, res.status, res.message))
            if res.status == "interrupted":  # Ctrl-C: the later scenarios are not run
                break
        return _finished(out)
    if threads is not None:
        import numba

        most = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
        if not (isinstance(threads, int) and 1 <= threads <= most):
            raise ScenarioError(f"threads: expected 1..{most}, got {threads!r}")
        before = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            return _finished(_run_compiled(prepared, record, None, limits=limits, tasks=tasks))
        finally:
            numba.set_num_threads(before)
    return _finished(_run_compiled(prepared, record, None, limits=limits, tasks=tasks))


def _run_compiled(scs: list[Scenario], record: str, progress: Progress | None,
                  compare_exact: int = 0, limits: Sequence[Limit] = (),
                  tasks: Sequence[Task] = ()) -> list[Result]:
    """The compiled loop on each scenario's controller and kinematic plant (their packed
    buffers, copied): :func:`~stewart_dnn._kernels.sampled_loop` for one scenario,
    :func:`~stewart_dnn._kernels.batch_loop` (parallel over platforms) for more, chunk by
    chunk (a Ctrl-C keeps the chunks done). ``compare_exact``: ticks from one exact
    comparison to the next (0: none), made after the loop."""
    N = len(scs)
    T = _n_ticks(scs[0])
    dt = 1.0 / scs[0].rate
    ts = np.arange(T) * dt
    # validates and lays out each one's limits
    ctrls = [_controller(sc, tasks=tasks, limits=limits).packed for sc in scs]
    if not all(c.compiled for c in ctrls):
        raise ScenarioError("the compiled loop runs the network with built-in limits only")
    kk = [c.k for c in ctrls]
    mm = [c.m for c in ctrls]
    nmax = max(6 + m + k for m, k in zip(mm, kk, strict=True))
    ws = np.zeros((N, max(c.ws.size for c in ctrls)))
    for i, c in enumerate(ctrls):
        ws[i, :c.ws.size] = c.ws
    iw = np.array([c.iw for c in ctrls])
    # the neural solvers' loops are compiled apart from the network's (docs/neural-solvers.md)
    neural = bool(np.any(iw[:, K.IW_IOPT + K.I_SOLVER] != K.SOLVER_DNN))
    single = K.neural_sampled_loop if neural else K.sampled_loop
    batch = K.neural_batch_loop if neural else K.batch_loop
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
    chunk = max(16, min(T, _CHUNK_SAMPLES // N, _CHUNK_TICKS))
    buf = np.zeros((N, min(chunk, T) if series else 0, K.REC_X + nmax))
    wall0 = time.perf_counter()
    kept, stopped = 0, False  # ticks copied out of the loop: what a Ctrl-C keeps
    try:
        for i0 in range(0, T, chunk):
            i1 = min(T, i0 + chunk)
            traj = np.empty((N, i1 - i0, 6))  # p_d, ṗ_d
            for i, sc in enumerate(scs):
                if runs[i, K.BATCH_STATUS] == K.RUN_OK:
                    traj[i, :, :3], traj[i, :, 3:] = sc.trajectory(ts[i0:i1])
            if N == 1:  # no parallel loop to compile or start
                status, done = single(ws[0], iw[0], plant[0], faults[0], dt, traj[0], i0, T,
                                      buf[0], acc[0], series)
                runs[0] = status, runs[0, K.BATCH_TICKS] + done
            else:
                batch(ws, iw, plant, faults, dt, traj, i0, T, buf, acc, runs, series)
            if series:
                rows = buf[:, :i1 - i0]
                for key, (col, shape) in K.REC_FIELDS.items():
                    size = int(np.prod(shape))
                    rec[key][:, i0:i1] = rows[..., col:col + size].reshape(rows.shape[:2]
                                                                           + shape)
                rec["x"][:, i0:i1] = rows[..., K.REC_X:]
            kept = i1
            if progress is not None:
                progress(i1 / T)
            if not (runs[:, K.BATCH_STATUS] == K.RUN_OK).any():
                break
    except KeyboardInterrupt:
        stopped = True
    wall = (time.perf_counter() - wall0) / N

    def build(stopped: bool) -> list[Result]:
        out = []
        for i, sc in enumerate(scs):
            status, done = int(runs[i, K.BATCH_STATUS]), int(runs[i, K.BATCH_TICKS])
            ok = status == K.RUN_OK
            message = "" if ok else (f"t = {(done - 1) * dt:.4f} s: "
                                     f"{_RUN_MESSAGES.get(status, 'the run failed')}")
            gap = {"gap_to_exact_ticks": 0, "gap_to_exact_s": 0.0}
            if series:
                n_i = min(done, kept) if stopped else done
                if stopped and n_i == 0:
                    raise Interrupted(None, "interrupted before the first ticks were computed")
                xs = rec["x"][i, :n_i, :6 + mm[i] + kk[i]]
                o = rec["out"][i, :n_i]
                s = _record(sc, ts[:n_i], rec["p"][i, :n_i], rec["R"][i, :n_i],
                            rec["r"][i, :n_i], rec["tau"][i, :n_i], xs, mm[i], {
                                "tau_solver": rec["tau_solver"][i, :n_i],
                                "objective": rec["objective"][i, :n_i],
                                "kkt_residual": o[:, K.O_KKT].copy(),
                                "iterations": o[:, K.O_ITER].copy(),
                                "clip": o[:, K.O_CLIP].copy(),
                                "status": o[:, K.O_STATUS].copy(),
                                "task_residual": o[:, K.O_TASK].copy(),
                                "cond": o[:, K.O_COND].copy(),
                                "gap_to_exact": np.full(n_i, np.nan),
                            })
                if compare_exact and not stopped:
                    t0 = time.perf_counter()
                    complete = _gap_to_exact(sc, ts[:n_i], rec["p"][i, :n_i], rec["R"][i, :n_i],
                                             rec["tau_solver"][i, :n_i], limits, compare_exact,
                                             s["gap_to_exact"], tasks)
                    gap["gap_to_exact_s"] = time.perf_counter() - t0
                    if not complete:
                        stopped, message = True, ("interrupted while comparing with the exact QP "
                                                  "(the run itself is complete)")
                gap["gap_to_exact_ticks"] = int(np.sum(~np.isnan(s["gap_to_exact"])))
                metrics = compute_metrics(sc, s, wall, gap)
            else:
                s = {}
                metrics = {**metrics_from_acc(sc, acc[i], wall), **gap}
            if stopped and ok:
                # the ticks the metrics hold (a Ctrl-C may land between a chunk and its count)
                message = message or _interrupted("tick", int(metrics["samples"]), T, dt)
            out.append(Result(sc, s, metrics, ("interrupted" if stopped else "ok") if ok
                              else "failed", message))
        return out

    return _build(build, stopped)


def scenario_limits(sc: Scenario) -> list:
    """The limits a sampled run of ``sc`` enforces: ``|τ| ≤ η`` (Sec. VII-B), and the leg
    stroke at velocity level over one control period when ``[controller] stroke = true``."""
    limits: list[Limit] = list(sc.limits)
    if getattr(sc, "stroke", False):
        limits.append(StrokeLimit(1.0 / sc.rate, getattr(sc, "stroke_margin", 0.0)))
    return limits


def _controller(sc: Scenario, compare_exact: bool = False, tasks: Sequence[Task] = (),
                limits: Sequence[Limit] = ()) -> Controller:
    stack = [*sc.tasks, *tasks] if sc.tasks else \
        [PositionTask(sc.trajectory, gain=sc.gain), *tasks] if tasks else sc.trajectory
    return Controller(sc.geometry, stack, [*scenario_limits(sc), *limits], sc.solver,
                      gain=sc.gain, solver_options=getattr(sc, "solver_options", None),
                      options=ControllerOptions.of(
                          L1=sc.L1, L2=sc.L2, eps=sc.eps, tol=sc.tol, max_iter=sc.max_iter,
                          compare_exact=compare_exact, polish=sc.polish,
                          cond_threshold=getattr(sc, "cond_threshold", COND_THRESHOLD),
                          orientation_gain=sc.orientation_gain,
                          orientation_ref=sc.initial_pose.rotation,
                          length_scale=sc.length_scale,
                          # polish = false asks for the paper's network alone (note 7): no
                          # polish, and no relaxation either (note 8)
                          rho=RHO if sc.polish else 0.0))


def _fault_schedule(sc: Scenario) -> list[tuple[int, int, float]]:
    """``(tick, leg, η)`` per fault: from its first tick at or after ``at``, the leg moves at
    most ``η`` (0 when locked), for the plant whatever it is sent, and for the controller."""
    out = []
    for f in getattr(sc, "faults", ()):
        tick = int(np.ceil(f.at * sc.rate - 1e-9))
        eta = 0.0 if f.kind == "locked" else float(f.eta)
        out.append((tick, int(f.leg), eta))
    return out


def _gap_to_exact(sc: Scenario, ts: np.ndarray, ps: np.ndarray, Rs: np.ndarray,
                  tau_solver: np.ndarray, limits: Sequence[Limit], every: int,
                  gap: np.ndarray, tasks: Sequence[Task] = ()) -> bool:
    """``gap[i] = max |τ − τ_exact|`` for every ``every``-th tick ``i`` (the others keep
    their NaN), each of those ticks' QP solved exactly (daqp); ``False`` when a Ctrl-C
    stopped it (the ticks compared so far are kept).

    The QP of a tick is a function of its time and measured pose, so it is rebuilt after the
    compiled loop, exactly as a :class:`Controller` with ``compare_exact`` builds it.
    """
    stack = [*sc.tasks, *tasks] if sc.tasks else \
        [PositionTask(sc.trajectory, gain=sc.gain), *tasks] if tasks else sc.trajectory
    ctrl = Controller(sc.geometry, stack, [*scenario_limits(sc), *limits], "exact",
                      gain=sc.gain, options=ControllerOptions.of(
                          L1=sc.L1, L2=sc.L2, eps=sc.eps, tol=sc.tol, max_iter=sc.max_iter,
                          cond_threshold=0.0, orientation_gain=sc.orientation_gain,
                          orientation_ref=sc.initial_pose.rotation,
                          length_scale=sc.length_scale))
    faults = sorted(_fault_schedule(sc), key=lambda f: f[0])  # stable: ties keep their order
    try:
        for i in range(0, len(ts), every):
            while faults and faults[0][0] <= i:  # every fault up to this tick, in time order
                _, leg, eta = faults.pop(0)
                ctrl.set_leg_speed(leg, eta)
            ctrl.step_arrays(float(ts[i]), np.ascontiguousarray(ps[i]),
                             np.ascontiguousarray(Rs[i]))
            last = ctrl.last
            assert last is not None  # a step was just taken
            sol = last.solution
            gap[i] = float(np.max(np.abs(tau_solver[i] - sol.tau))) \
                if sol.status in ("optimal", "relaxed") else np.inf
    except KeyboardInterrupt:
        return False
    return True
