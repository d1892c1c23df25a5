"""The sampled mode in compiled code: a network controller (the paper's or a neural solver's)
and the kinematic plant run whole in :func:`~stewart_dnn._kernels.sampled_loop` on their
packed buffers (copied), the trajectory sampled beforehand in chunks; several scenarios at
once in :func:`~stewart_dnn._kernels.batch_loop`, parallel over platforms. The exact
comparison (``max_gap_to_exact``) is made after the loop."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .. import _kernels as K
from ..controller import PackedController
from ..errors import Interrupted, ScenarioError
from ..faults import fault_schedule
from ..limits import Limit
from ..metrics import compute_metrics, metrics_from_acc
from ..plants import KinematicPlant
from ..result import Result
from ..scenario import Scenario
from ..scenario.budgets import (
    BUDGET_CORES,
    CHUNK_WORST_S,
    STEP_COST_S,
    STEP_COST_STATE,
)
from ..tasks import Task
from .record import Progress, interrupted_at, made_despite_ctrl_c, n_ticks, series_of

__all__ = ["run_compiled", "gap_to_exact", "worst_tick_s", "check_step_budget"]

_RUN_MESSAGES = {
    K.RUN_STROKE: "a leg command would take a leg outside its stroke",
    K.RUN_FK: "the legs reached lengths with no pose (forward kinematics failed)",
}
# Trajectory samples held at once for a batch (platforms × ticks): bounds the memory of the
# pre-computed p_d, ṗ_d to ~100 MB whatever the batch size or the run length.
_CHUNK_SAMPLES = 1 << 21
# Ticks per chunk of trajectory samples at most; the loop itself runs them in chunks of at
# most CHUNK_WORST_S of worst-case work (_work_chunk): a Ctrl-C or SIGTERM (raised in
# Python, between two chunks) and the progress come within it, whatever max_iter.
_CHUNK_TICKS = 1 << 14


def worst_tick_s(ctrl: PackedController) -> float:
    """The worst case of one tick of ``ctrl`` (s): its ``max_iter`` steps, each a product
    with the ``(6 + m + k)``-square ``M`` (``STEP_COST_S`` at ``STEP_COST_STATE``
    entries)."""
    n = 6 + ctrl.m + ctrl.k
    return float(ctrl.iw[K.IW_IOPT + K.I_MAX_ITER]) * STEP_COST_S \
        * max(1.0, (n / STEP_COST_STATE) ** 2)


def check_step_budget(scs: Sequence[Scenario], ctrls: Sequence[PackedController]) -> None:
    """Refuse, before any work, a run whose worst case (every tick out of steps: ticks ×
    ``max_iter`` × the step's cost, :func:`worst_tick_s`) is above its ``budget_s``
    (default ``TIME_BUDGET_S``), with
    the numbers and the keys that set them."""
    worst = sum(n_ticks(sc) * worst_tick_s(c) for sc, c in zip(scs, ctrls, strict=True))
    if len(scs) > 1:
        worst /= BUDGET_CORES
    budget = min(sc.budget_s for sc in scs)
    if worst > budget:
        sc, c = scs[0], ctrls[0]
        raise ScenarioError(
            f"sampled.max_iter: {int(c.iw[K.IW_IOPT + K.I_MAX_ITER])} steps a tick "
            f"({worst_tick_s(c):.3g} s at worst) × {n_ticks(sc)} ticks (run.duration × "
            f"run.rate){f' × {len(scs)} scenarios' if len(scs) > 1 else ''} could take "
            f"{worst / 3600:.3g} h, above the budget of {budget / 3600:.3g} h (run.budget_s = "
            f"{budget:g} s): lower "
            "sampled.max_iter (or loosen sampled.tol), shorten the run, or raise the budget "
            "(run.budget_s, --budget SECONDS)")


def _work_chunk(ctrls: Sequence[PackedController]) -> int:
    """Ticks per call of the compiled loop: as many as fit ``CHUNK_WORST_S`` of worst-case
    work (every tick out of steps; a batch's platforms shared among numba's threads), at
    least one."""
    import numba

    rounds = -(-len(ctrls) // max(1, numba.get_num_threads()))  # platforms a thread runs
    worst = max(worst_tick_s(c) for c in ctrls) * rounds
    return max(1, min(_CHUNK_TICKS, int(CHUNK_WORST_S / max(worst, 1e-12))))


@dataclass
class _Loop:
    """The buffers of one compiled run of N scenarios (the loop writes them)."""

    ws: np.ndarray       # (N, ·) the controllers' float buffers
    iw: np.ndarray       # (N, ·) their layouts and integer options
    plant: np.ndarray    # (N, ·) the kinematic plants' packed state
    faults: np.ndarray   # (N, F, FAULT_SIZE) each one's fault rows (tick −1: none)
    runs: np.ndarray     # (N, BATCH_SIZE) status and ticks done
    acc: np.ndarray      # (N, ACC_SIZE) the running metrics
    rec: dict[str, np.ndarray]  # the recorded series, (N, T, ...) each (T = 0: none)
    buf: np.ndarray      # (N, work, row) one call's record rows
    chunk: int           # ticks of trajectory samples computed at once
    work: int            # ticks per call of the compiled loop (_work_chunk)


def _loop_buffers(scs: list[Scenario], ctrls: list[PackedController], series: bool) -> _Loop:
    N, T = len(scs), n_ticks(scs[0])
    nmax = max(6 + c.m + c.k for c in ctrls)
    ws = np.zeros((N, max(c.ws.size for c in ctrls)))
    for i, c in enumerate(ctrls):
        ws[i, :c.ws.size] = c.ws
    iw = np.array([c.iw for c in ctrls])
    # the plant checks the stroke at the start
    plant = np.array([KinematicPlant(sc.geometry, sc.initial_pose).packed for sc in scs])
    schedules = [fault_schedule(sc.faults, sc.rate) for sc in scs]
    faults = np.zeros((N, max(1, max(len(f) for f in schedules)), K.FAULT_SIZE))
    faults[:, :, K.FAULT_TICK] = -1
    for i, fs in enumerate(schedules):
        for j, (tick, leg, eta) in enumerate(fs):
            faults[i, j, [K.FAULT_TICK, K.FAULT_LEG, K.FAULT_ETA]] = tick, leg, eta
    L = T if series else 0
    rec = {key: np.zeros((N, L, *shape)) for key, (_, shape) in K.REC_FIELDS.items()}
    rec["x"] = np.zeros((N, L, nmax))
    chunk = max(16, min(T, _CHUNK_SAMPLES // N, _CHUNK_TICKS))
    work = min(chunk, _work_chunk(ctrls))
    buf = np.zeros((N, min(work, T) if series else 0, K.REC_X + nmax))
    return _Loop(ws, iw, plant, faults, np.zeros((N, K.BATCH_SIZE), dtype=np.int64),
                 np.zeros((N, K.ACC_SIZE)), rec, buf, chunk, work)


def _run_chunks(scs: list[Scenario], lp: _Loop, series: bool,
                progress: Progress | None) -> tuple[int, bool]:
    """The loop over ``lp``, chunk by chunk, until every run stopped or ended: ``(kept,
    stopped)``, the ticks copied out of the loop (what a Ctrl-C keeps) and whether it came."""
    N, T = len(scs), n_ticks(scs[0])
    dt = 1.0 / scs[0].rate
    ts = np.arange(T) * dt
    # the neural solvers' loops are compiled apart from the network's (docs/neural-solvers.md)
    neural = bool(np.any(lp.iw[:, K.IW_IOPT + K.I_SOLVER] != K.SOLVER_DNN))
    single = K.neural_sampled_loop if neural else K.sampled_loop
    batch = K.neural_batch_loop if neural else K.batch_loop
    runs, rec, buf = lp.runs, lp.rec, lp.buf
    kept = 0
    try:
        for c0 in range(0, T, lp.chunk):
            c1 = min(T, c0 + lp.chunk)
            traj = np.empty((N, c1 - c0, 6))  # p_d, ṗ_d
            for i, sc in enumerate(scs):
                if runs[i, K.BATCH_STATUS] == K.RUN_OK:
                    traj[i, :, :3], traj[i, :, 3:] = sc.trajectory(ts[c0:c1])
            for i0 in range(c0, c1, lp.work):
                i1 = min(c1, i0 + lp.work)
                part = traj[:, i0 - c0:i1 - c0] if lp.work >= c1 - c0 \
                    else np.ascontiguousarray(traj[:, i0 - c0:i1 - c0])
                if N == 1:  # no parallel loop to compile or start
                    status, done = single(lp.ws[0], lp.iw[0], lp.plant[0], lp.faults[0], dt,
                                          part[0], i0, T, buf[0], lp.acc[0], series)
                    runs[0] = status, runs[0, K.BATCH_TICKS] + done
                else:
                    batch(lp.ws, lp.iw, lp.plant, lp.faults, dt, part, i0, T, buf, lp.acc,
                          runs, series)
                if series:
                    rows = buf[:, :i1 - i0]
                    for key, (col, shape) in K.REC_FIELDS.items():
                        size = int(np.prod(shape))
                        rec[key][:, i0:i1] = rows[..., col:col + size].reshape(
                            rows.shape[:2] + shape)
                    rec["x"][:, i0:i1] = rows[..., K.REC_X:]
                kept = i1
                if progress is not None:
                    progress(i1 / T)
                if not (runs[:, K.BATCH_STATUS] == K.RUN_OK).any():
                    return kept, False
    except KeyboardInterrupt:
        return kept, True
    return kept, False


def run_compiled(scs: list[Scenario], ctrls: list[PackedController], record: str,
                 progress: Progress | None, compare_exact: int = 0,
                 tasks: Sequence[Task] = (), limits: Sequence[Limit] = ()) -> list[Result]:
    """The compiled loop on each scenario's controller (``ctrls``, the packed buffers of its
    :meth:`Scenario.controller`) and kinematic plant: :func:`~stewart_dnn._kernels.
    sampled_loop` for one scenario, :func:`~stewart_dnn._kernels.batch_loop` (parallel over
    platforms) for more, chunk by chunk (a Ctrl-C keeps the chunks done). ``record``:
    ``"series"`` or ``"metrics"``; ``compare_exact``: ticks from one exact comparison to the
    next (0: none), made after the loop with ``tasks`` and ``limits``, the run's extra
    ones."""
    if not all(c.compiled for c in ctrls):
        raise ScenarioError("the compiled loop runs the network with built-in limits only")
    N, T = len(scs), n_ticks(scs[0])
    dt = 1.0 / scs[0].rate
    ts = np.arange(T) * dt
    series = record == "series"
    check_step_budget(scs, ctrls)
    lp = _loop_buffers(scs, ctrls, series)
    wall0 = time.perf_counter()
    kept, stopped = _run_chunks(scs, lp, series, progress)
    wall = (time.perf_counter() - wall0) / N
    rec = lp.rec

    def build(stopped: bool) -> list[Result]:
        out = []
        for i, sc in enumerate(scs):
            status, done = int(lp.runs[i, K.BATCH_STATUS]), int(lp.runs[i, K.BATCH_TICKS])
            ok = status == K.RUN_OK
            message = "" if ok else (f"t = {(done - 1) * dt:.4f} s: "
                                     f"{_RUN_MESSAGES.get(status, 'the run failed')}")
            gap = {"gap_to_exact_ticks": 0, "gap_to_exact_s": 0.0}
            if series:
                n_i = min(done, kept) if stopped else done
                if stopped and n_i == 0:
                    raise Interrupted(None, "interrupted before the first ticks were computed")
                m = ctrls[i].m
                xs = rec["x"][i, :n_i, :6 + m + ctrls[i].k]
                o = rec["out"][i, :n_i]
                s = series_of(sc, ts[:n_i], rec["p"][i, :n_i], rec["R"][i, :n_i],
                              rec["r"][i, :n_i], rec["tau"][i, :n_i], xs, m, {
                                  "tau_solver": rec["tau_solver"][i, :n_i],
                                  "objective": rec["objective"][i, :n_i],
                                  "kkt_residual": o[:, K.O_KKT].copy(),
                                  "iterations": o[:, K.O_ITER].copy(),
                                  "clip": o[:, K.O_CLIP].copy(),
                                  "status": o[:, K.O_STATUS].copy(),
                                  "task_residual": o[:, K.O_TASK].copy(),
                                  "cond": o[:, K.O_COND].copy(),
                                  "state_reset": o[:, K.O_RESET].copy(),
                                  "gap_to_exact": np.full(n_i, np.nan),
                              })
                if compare_exact and not stopped:
                    t0 = time.perf_counter()
                    complete = gap_to_exact(sc, ts[:n_i], rec["p"][i, :n_i], rec["R"][i, :n_i],
                                            rec["tau_solver"][i, :n_i], s["gap_to_exact"],
                                            compare_exact, tasks, limits)
                    gap["gap_to_exact_s"] = time.perf_counter() - t0
                    if not complete:
                        stopped, message = True, ("interrupted while comparing with the exact QP "
                                                  "(the run itself is complete)")
                gap["gap_to_exact_ticks"] = int(np.sum(~np.isnan(s["gap_to_exact"])))
                metrics = compute_metrics(sc, s, wall, gap)
            else:
                s = {}
                metrics = {**metrics_from_acc(sc, lp.acc[i], wall), **gap}
            if stopped and ok:
                # the ticks the metrics hold (a Ctrl-C may land between a chunk and its count)
                message = message or interrupted_at("tick", int(metrics["samples"]), T, dt)
            out.append(Result(sc, s, metrics, ("interrupted" if stopped else "ok") if ok
                              else "failed", message))
        return out

    return made_despite_ctrl_c(build, stopped)


def gap_to_exact(sc: Scenario, ts: np.ndarray, ps: np.ndarray, Rs: np.ndarray,
                 tau_solver: np.ndarray, gap: np.ndarray, every: int,
                 tasks: Sequence[Task] = (), limits: Sequence[Limit] = ()) -> bool:
    """``gap[i] = max |τ − τ_exact|`` for every ``every``-th tick ``i`` (the others keep
    their NaN), each of those ticks' QP solved exactly (daqp) from its time ``ts[i]`` and
    measured pose ``ps[i]``, ``Rs[i]``; ``False`` when a Ctrl-C stopped it (the ticks
    compared so far are kept).

    The QP of a tick is a function of its time and measured pose, so it is rebuilt after the
    compiled loop, exactly as a :class:`Controller` with ``compare_exact`` builds it
    (:meth:`Scenario.controller` with ``exact=True``).
    """
    ctrl = sc.controller(tasks=tasks, limits=limits, exact=True)
    faults = sorted(fault_schedule(sc.faults, sc.rate), key=lambda f: f[0])  # stable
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
