"""Timing a controller's ticks: closed-loop tick generators (a plain numpy + daqp tick, the
package's own controller and plant) and the way ``bench`` and ``compare`` time them — every
loop by turns in one process, the garbage collector off, statistics over the ticks' runs.
"""

from __future__ import annotations

import gc
import itertools
import time
from collections.abc import Callable, Iterator, Mapping

import numpy as np

from .controller import Controller, ControllerOptions
from .errors import SolverError
from .plants import KinematicPlant
from .pose import Pose
from .scenario import Scenario
from .tasks import PositionTask

__all__ = ["interleaved", "tick_stats", "plain_ticks", "plain_tick_loop", "our_ticks",
           "start_pose"]


def start_pose(sc: Scenario) -> Pose:
    """The run's first pose: ``Scenario`` fills ``initial_pose`` (the home pose) when it is
    not given, so it is never None here."""
    assert sc.initial_pose is not None, "Scenario.__post_init__ sets initial_pose"
    return sc.initial_pose


# ---------------------------------------------------------------------- (a) baseline
def plain_ticks(sc: Scenario, dt: float = 1e-3) -> Iterator[tuple[float, np.ndarray]]:
    """The closed loop as a user would write it with numpy and qpsolvers, one tick per
    ``next``: yields the tick's seconds and its command (for the accuracy check)."""
    from qpsolvers import solve_qp

    a, bp = sc.geometry.base_points, sc.geometry.platform_points
    eta, gain = sc.eta, sc.sampled_gain
    pose0 = start_pose(sc)
    p = np.array(pose0.position)
    R = np.array(pose0.rotation)
    r = np.linalg.norm(p + bp @ R.T - a, axis=1)
    P = np.eye(12)
    q = np.zeros(12)
    G = np.hstack([np.zeros((12, 6)), np.vstack([np.eye(6), -np.eye(6)])])
    h = np.full(12, eta)
    A2 = np.hstack([np.eye(3), np.zeros((3, 3))])

    def jac(p, R):
        Rb = bp @ R.T
        d = p + Rb - a
        n = np.linalg.norm(d, axis=1)
        return np.hstack([d, np.cross(Rb, d)]) / n[:, None]

    def rodrigues(w):
        th = np.linalg.norm(w)
        Kx = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        if th < 1e-12:
            return np.eye(3) + Kx
        return np.eye(3) + np.sin(th) / th * Kx + (1 - np.cos(th)) / th**2 * Kx @ Kx

    i = 0
    while True:
        t0 = time.perf_counter()
        pd, vd = sc.trajectory(i * dt)
        J = jac(p, R)
        alpha = vd + gain * (pd - p)
        A = np.block([[J, -np.eye(6)], [A2, np.zeros((3, 6))]])
        b = np.concatenate([np.zeros(6), alpha])
        z = solve_qp(P, q, G, h, A, b, solver="daqp")
        if z is None:  # infeasible (or daqp failed): the baseline has no relaxation
            raise SolverError(f"plain_ticks: daqp found no solution at tick {i} "
                              f"(t = {i * dt:g} s, eta = {eta:g})")
        tau = np.clip(z[6:], -eta, eta)
        r = r + tau * dt
        for _ in range(20):  # Newton on the twist for the new pose
            f = r - np.linalg.norm(p + bp @ R.T - a, axis=1)
            if np.max(np.abs(f)) < 1e-12:
                break
            delta = np.linalg.solve(jac(p, R), f)
            p = p + delta[:3]
            R = rodrigues(delta[3:]) @ R
        yield time.perf_counter() - t0, tau
        i += 1


def plain_tick_loop(sc: Scenario, ticks: int, dt: float = 1e-3) -> tuple[np.ndarray, list]:
    """:func:`plain_ticks` for ``ticks`` ticks: the per-tick seconds and the commands."""
    out = list(itertools.islice(plain_ticks(sc, dt), ticks))
    return np.array([o[0] for o in out]), [o[1] for o in out]


# ---------------------------------------------------------------------- (b) our ticks
def our_ticks(sc: Scenario, solver: str, arrays: bool, dt: float = 1e-3,
              slow_at: int | None = None, slow_eta: float = 0.01, legs: tuple = tuple(range(6)),
              tol: float = 1e-9, tasks: tuple = (), limits: tuple = ()) -> Iterator[float]:
    """Our controller + plant, one tick per ``next``: yields the tick's seconds. With
    ``slow_at``, the speed bound of each leg in ``legs`` (all by default) drops to
    ``slow_eta`` from that tick on, in the controller and in the plant (0: locked).
    ``tasks``, ``limits``: extra ones, as :func:`simulate` takes them."""
    plant = KinematicPlant(sc.geometry, start_pose(sc))
    stack = [PositionTask(sc.trajectory, gain=sc.sampled_gain), *tasks] if tasks else \
        sc.trajectory
    ctrl = Controller(sc.geometry, stack, [*sc.limits, *limits], solver, gain=sc.sampled_gain,
                      options=ControllerOptions.of(eps=sc.eps, tol=tol))
    pose = plant.pose
    i = 0
    while True:
        t = i * dt
        if i == slow_at:
            for leg in legs:
                ctrl.set_leg_speed(leg, slow_eta)
                plant.set_leg_cap(leg, slow_eta)
        if arrays:
            p, R = pose.position, pose.rotation
            t0 = time.perf_counter()
            pose = plant.apply(ctrl.step_arrays(t, p, R), dt)
        else:
            t0 = time.perf_counter()
            pose = plant.apply(ctrl.step(t, pose), dt)
        yield time.perf_counter() - t0
        i += 1


def interleaved(factories: Mapping[str, Callable[[], Iterator]], ticks: int, runs: int = 5,
                 turns: int = 4, skip: int = 50) -> dict[str, np.ndarray]:
    """Time ``runs`` runs of ``ticks`` ticks of every loop; returns each loop's per-tick
    seconds, shape ``(runs, ticks)``.

    Each run starts each loop afresh (``factories``), so tick ``i`` does the same work in
    every run; its first ``skip`` ticks (first-call transients) are not timed. The loops
    go by turns, ``ticks / turns`` ticks each turn, so that a shared machine's slow spells
    fall on all of them alike, and the garbage collector is off meanwhile, as in
    :mod:`timeit`.
    """
    out = {name: np.empty((runs, ticks)) for name in factories}
    per = -(-ticks // turns)
    enabled = gc.isenabled()
    gc.disable()  # as timeit does: a collection would land on whichever tick triggers it
    try:
        for run in range(runs):
            loops = {name: make() for name, make in factories.items()}
            for loop in loops.values():
                for _ in range(skip):
                    next(loop)
            for i0 in range(0, ticks, per):
                for name, loop in loops.items():
                    row = out[name][run]
                    for i in range(i0, min(ticks, i0 + per)):
                        step = next(loop)
                        row[i] = step[0] if isinstance(step, tuple) else step
    finally:
        if enabled:
            gc.enable()
    return out


def tick_stats(times: np.ndarray) -> dict:
    """Median and 99th percentile over every timed tick of ``times`` (runs, ticks); and
    ``p99_work_us``, the 99th percentile over ticks of each tick's fastest run: the tail of
    the work itself, without the slow spells a shared machine adds to single runs."""
    return {"median_us": float(np.median(times) * 1e6),
            "p99_us": float(np.percentile(times, 99) * 1e6),
            "p99_work_us": float(np.percentile(times.min(axis=0), 99) * 1e6)}
