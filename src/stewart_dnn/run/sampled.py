"""The sampled mode ticked from Python: :meth:`Controller.step`, then the plant's
:meth:`apply`, one tick at a time — any solver, any tasks and limits, either plant (the
MuJoCo one steps its physics ``nstep`` times per tick)."""

from __future__ import annotations

import time

import numpy as np

from ..controller import Controller, length_scaled_weight, status_code
from ..errors import Interrupted, KinematicsError, ScenarioError
from ..faults import fault_schedule
from ..metrics import compute_metrics
from ..plants import make_plant, plant_probes
from ..result import Result
from ..scenario import Scenario
from .record import Progress, interrupted_at, made_despite_ctrl_c, n_ticks, series_of

__all__ = ["run_sampled"]


def run_sampled(sc: Scenario, ctrl: Controller, progress: Progress | None,
                compare_exact: int) -> Result:
    """``sc`` run by ``ctrl`` (:meth:`Scenario.controller`) against ``sc.plant``, ticked
    from Python. ``compare_exact``: ticks from one exact comparison to the next (0: none),
    the comparison made inside the tick (its time is part of ``wall_s``)."""
    plant = make_plant(sc.plant, sc.geometry, sc.initial_pose,
                       **(sc.plant_options if sc.plant == "mujoco" else {}))
    probes = plant_probes(plant)
    pref = ctrl.packed.segment("pose_rate_ref")  # this tick's preferred rate (note 9), read-only
    faults = fault_schedule(sc.faults, sc.rate)
    if faults and not hasattr(plant, "set_leg_cap"):
        raise ScenarioError(f"faults: the {sc.plant} plant does not model failed legs")
    dt = 1.0 / sc.rate
    total = n_ticks(sc)
    ts = np.arange(total) * dt
    cols: dict[str, list] = {k: [] for k in (
        "p", "R", "r", "tau", "tau_solver", "x", "objective", "kkt", "iterations", "clip",
        "gap", "status", "task", "cond", "reset", *probes)}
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
            cols["reset"].append(float(tick.state_reset))
            for name, probe in probes.items():
                cols[name].append(probe())
            if i < total - 1:
                try:
                    pose = plant.apply(tau, dt)
                except KinematicsError as exc:  # a clear stop: the ticks so far are the result
                    failure = f"t = {t:.4f} s: {exc}"
                    ts = ts[:i + 1]
                    break
            done = i + 1  # the records of tick i are complete
            if progress is not None and i % max(1, total // 20) == 0:
                progress(i / total)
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
        series = series_of(sc, ts, np.array(cols["p"]), cols["R"], np.array(cols["r"]),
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
                               "state_reset": np.array(cols["reset"]),
                               **{name: np.array(cols[name]) for name in probes},
                           })
        extra = dict(plant.metrics()) if hasattr(plant, "metrics") else {}
        gap = series["gap_to_exact"]
        # the comparisons run inside the ticks, not timed apart: null when there were any
        extra.update(gap_to_exact_ticks=int(np.sum(~np.isnan(gap))),
                     gap_to_exact_s=float("nan") if compare_exact else 0.0)
        if stopped:
            return Result(sc, series, compute_metrics(sc, series, wall, extra), "interrupted",
                          interrupted_at("tick", len(ts), total, dt))
        return Result(sc, series, compute_metrics(sc, series, wall, extra),
                      "failed" if failure else "ok", failure)

    return made_despite_ctrl_c(build, stopped)
