"""``stewart-dnn bench``: the per-tick path, whole runs and batches, as ratios in one process.

(a) the baseline: one closed-loop tick written the plain way a user would (numpy Jacobian,
``qpsolvers.solve_qp(..., solver="daqp")``, numpy Newton forward kinematics);
(b) :meth:`Controller.step_arrays` / :meth:`Controller.step` with each solver, plus
:meth:`KinematicPlant.apply`;
(c) the whole 2-s circle through :func:`simulate` (compiled loop);
(d) :func:`simulate_batch` platform-ticks per second against a loop of single runs;
(e) relaxed (infeasible) ticks against feasible ones; (f) numba's heap allocations a tick;
(g) the slowest ticks (the whole step budget, a locked leg); (h) what a task or limit of
your own costs a tick: a Python one against the compiled position tick, an affine limit
(compiled); (i) a rotary (6-RSS) tick against a prismatic one; (j) each built-in task
kind's compiled tick against the position tick (the shorthand), with its heap allocations;
(k) every solver's tick, the neural ones of docs/neural-solvers.md included, as ratios to
the network's; and the compile time of a cold start (a fresh process with an empty numba
cache).
Every figure is printed with its ratio to (a) and its accuracy (max gap to the exact QP).
Absolute times on a shared machine are noisy; ratios measured in one run are what to compare.
"""

from __future__ import annotations

import functools
import itertools
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable, Iterator

import numpy as np

from ._kernels import controller_tick_packed
from .controller import Controller, ControllerOptions
from .geometry import Geometry
from .kinematics import jacobian
from .limits import Limit
from .plants import KinematicPlant
from .pose import Pose
from .run import simulate, simulate_batch
from .scenario import Scenario
from .tasks import PositionTask, Task
from .timing import interleaved, our_ticks, plain_tick_loop, plain_ticks, start_pose, tick_stats

__all__ = ["run_bench", "plain_tick_loop", "plain_ticks", "our_ticks", "nrt_allocations",
           "noop_kernel", "allocations_per_tick", "slow_ticks", "format_slow_ticks",
           "extension_ticks", "scenario_ticks", "rotary_ticks", "format_rotary", "task_kind_ticks"]


def _noop(*args):  # noqa: ANN002, ANN202 - compiled per argument types
    return None


@functools.cache
def noop_kernel() -> Callable:
    """A compiled call that does nothing (numba's on-disk cache, one dispatcher a process):
    called with a tick's arguments it counts what boxing them allocates, apart from the
    tick. A lambda jitted at each call would compile again every time."""
    import numba

    return numba.njit(cache=True)(_noop)


def _gap(sc: Scenario, solver: str, ticks: int, dt: float = 1e-3) -> float:
    """Max gap to the exact QP over the same ticks (a separate, untimed pass)."""
    if solver == "exact":
        return 0.0
    res = simulate(sc.with_overrides(duration=ticks * dt), mode="sampled", solver=solver,
                   compare_exact=True, loop="python")
    return float(res.metrics["max_gap_to_exact"])


# ---------------------------------------------------------------------- (g) the slowest ticks
def slow_ticks(runs: int = 3, lock_at: int = 500, ticks: int = 2001) -> dict:
    """The ticks that cost most, by ``step_arrays`` + ``apply`` (``runs`` runs by turns):

    * ``budget_tick``: a tick that never meets its tolerance (1e-300) and so spends the
      whole default step budget (``max_iter``), as a tick does when the network neither
      converges nor proves the task infeasible: its time, the time a step, and the steps
      that fit in 1 ms;
    * ``locked_leg``: the circle with leg 0 (``leg0``, the task stays feasible) or leg 2
      (``leg2``, infeasible) locked at tick ``lock_at``: the tick times, the network steps a
      tick (from the same run through :func:`simulate`), the ticks that spent the budget and
      the ticks over 1 ms. A tick's time is its median over the ``runs`` runs (one run's
      preemption by the OS is not the tick's cost), and the median, p99, max and the count
      over 1 ms are all of those per-tick medians.
    """
    from .faults import Fault

    base = Scenario.load("circle")
    max_iter = base.max_iter
    budget = interleaved({"budget": functools.partial(our_ticks, base, "dnn", True,
                                                       tol=1e-300)},
                          20, runs=runs, skip=2)["budget"]
    med = float(np.median(budget) * 1e6)
    out: dict = {"budget_tick": {"max_iter": max_iter, "median_us": med,
                                 "us_per_step": med / max_iter,
                                 "steps_per_ms": int(1000.0 / (med / max_iter))},
                 "locked_leg": {}}
    factories = {f"leg{leg}": functools.partial(our_ticks, base, "dnn", True, slow_at=lock_at,
                                                slow_eta=0.0, legs=(leg,))
                 for leg in (0, 2)}
    times = interleaved(factories, ticks, runs=runs, skip=0)
    for leg in (0, 2):
        t = np.median(times[f"leg{leg}"], axis=0) * 1e6  # each tick's median over the runs
        fault = Fault(leg, lock_at * 1e-3, "locked")
        res = simulate(base.with_overrides(duration=(ticks - 1) * 1e-3, faults=[fault]),
                       mode="sampled", compare_exact=False)
        steps = np.asarray(res.series["iterations"])
        out["locked_leg"][f"leg{leg}"] = {
            "median_us": float(np.median(t)), "p99_us": float(np.percentile(t, 99)),
            "max_us": float(t.max()), "steps_median": float(np.median(steps)),
            "steps_p99": float(np.percentile(steps, 99)), "steps_max": int(steps.max()),
            "ticks_at_budget": int((steps >= max_iter).sum()),
            "ticks_over_1ms": int((t > 1000.0).sum()), "ticks": ticks, "runs": runs}
    return out


# ---------------------------------------------------------------------- (h) your own tasks
class HoldYawTask(Task):
    """A task as a user writes one (``docs/extending.md``): ``ω_z = −k ψ``, the yaw ``ψ``
    turned back to zero with one of the spare degrees of freedom. A Python task."""

    def __init__(self, gain: float = 10.0) -> None:
        self.gain = gain

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        R = pose.rotation
        return (np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]]),
                np.array([-self.gain * np.arctan2(R[1, 0], R[0, 0])]))


class YawRateLimit(Limit):
    """A limit as a user writes one: ``|ω_z| ≤ w``, rows ``±e6ᵀ A1⁻¹`` (eq 19) that change
    with the pose. A Python limit."""

    def __init__(self, w: float = 5e-4) -> None:
        self.w = w

    def matrices(self, geometry: Geometry, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        row = np.linalg.solve(jacobian(geometry, pose).T, np.eye(6)[5])
        return np.vstack([row, -row]), np.array([self.w, self.w])


class PairSpeedLimit(Limit):
    """A limit as a user writes one, in the affine form: ``|τ0 + τ1| ≤ c`` (compiled)."""

    def __init__(self, c: float = 0.3) -> None:
        self.c = c

    def affine(self, geometry: Geometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        B = np.zeros((2, 6))
        B[0, :2], B[1, :2] = 1.0, -1.0
        return B, np.full(2, self.c), np.zeros((2, 6))


def extension_ticks(sc: Scenario, ticks: int = 200, runs: int = 3) -> dict:
    """``step_arrays`` + ``apply`` with the network (``runs`` runs by turns): the compiled
    position tick, and the same with a task or limit of your own added: a Python task
    (:class:`HoldYawTask`), a Python limit (:class:`YawRateLimit`), an affine limit
    (:class:`PairSpeedLimit`, compiled). Each row: its median and p99, their ratios to the
    compiled position tick's median, whether it ran compiled, and its max gap to daqp over
    the same ticks (a separate pass through :func:`simulate`)."""
    cases = {"compiled_position": ((), ()), "user_task_python": ((HoldYawTask(),), ()),
             "user_limit_python": ((), (YawRateLimit(),)),
             "user_limit_affine": ((), (PairSpeedLimit(),))}
    times = interleaved({name: functools.partial(our_ticks, sc, "dnn", True, tasks=t,
                                                  limits=lim)
                          for name, (t, lim) in cases.items()}, ticks, runs=runs, skip=20)
    ref = float(np.median(times["compiled_position"]))
    out: dict = {"ticks": ticks, "runs": runs}
    for name, (t, lim) in cases.items():
        ctrl = Controller(sc.geometry, [PositionTask(sc.trajectory), *t] if t else
                          sc.trajectory, [*sc.limits, *lim])
        res = simulate(sc.with_overrides(duration=ticks * 1e-3), mode="sampled", solver="dnn",
                       compare_exact=True, loop="python", tasks=t, limits=lim)
        st = tick_stats(times[name])
        out[name] = {"median_us": st["median_us"], "p99_us": st["p99_us"],
                     "ratio_median": float(np.median(times[name]) / ref),
                     "ratio_p99": float(np.percentile(times[name], 99) / ref),
                     "compiled": ctrl.compiled,
                     "max_gap_to_exact": float(res.metrics["max_gap_to_exact"])}
    return out


def _closed_loop_ticks(ctrl: Controller, plant: KinematicPlant, dt: float) -> Iterator[float]:
    """``step_arrays`` + ``apply`` of ``ctrl`` on ``plant``, one tick per ``next``: yields
    the tick's seconds."""
    pose = plant.pose
    i = 0
    while True:
        p, R = pose.position, pose.rotation
        t0 = time.perf_counter()
        pose = plant.apply(ctrl.step_arrays(i * dt, p, R), dt)
        yield time.perf_counter() - t0
        i += 1


# ---------------------------------------------------------------------- (i) rotary ticks
def scenario_ticks(sc: Scenario, dt: float = 1e-3) -> Iterator[float]:
    """``step_arrays`` + ``apply`` of the network controller exactly as a sampled run of
    ``sc`` builds it (its limits, weights, length scale, orientation gain), one tick per
    ``next``: yields the tick's seconds."""
    run = sc.with_overrides(mode="sampled", gain=sc.sampled_gain)
    plant = KinematicPlant(run.geometry, start_pose(run))
    ctrl = run.controller()
    yield from _closed_loop_ticks(ctrl, plant, dt)


def rotary_ticks(ticks: int = 2000, runs: int = 3) -> dict:
    """(i) A tick of the shipped ``rotary`` scenario (the hobby 6-RSS rig: servo angles, the
    crank IK and ``J_a`` in the tick, FK of the rods in the plant) against a tick of the
    paper's ``circle`` (prismatic), by turns in one run: ``rotary`` as shipped (its servo
    range rows and orientation gain too), ``rotary_like`` with the circle's controller (the
    speed bound alone, no orientation gain: the actuation's own cost); medians, ratios."""
    rot, pri = Scenario.load("rotary"), Scenario.load("circle")
    cases = {"rotary": rot, "rotary_like": rot.with_overrides(stroke=False,
                                                             orientation_gain=0.0),
             "prismatic": pri}
    times = interleaved({name: functools.partial(scenario_ticks, sc)
                          for name, sc in cases.items()}, ticks, runs=runs, skip=20)
    out: dict = {"ticks": ticks, "runs": runs}
    for name in cases:
        out[name] = tick_stats(times[name])
    ref = out["prismatic"]
    for name in ("rotary", "rotary_like"):
        out[name]["ratio_median"] = out[name]["median_us"] / ref["median_us"]
        out[name]["ratio_p99_work"] = out[name]["p99_work_us"] / ref["p99_work_us"]
    return out


# ---------------------------------------------------------------------- (j) task kinds
def _task_stacks(sc: Scenario) -> dict[str, list]:
    """Each built-in kind's stack on the circle ``sc`` (its path; gain K = 50 1/s)."""
    from .paths import FixedRotation, PosePath, SineRotation
    from .tasks import (
        HeightTask,
        LinearTask,
        OrientationTask,
        PointingTask,
        PoseTask,
        PositionTask,
    )

    K = sc.sampled_gain
    circle = sc.trajectory
    pos = PositionTask(circle, gain=K)
    R0 = start_pose(sc).rotation
    return {"position (stack)": [pos],
            "orientation": [pos, OrientationTask(FixedRotation(R0), gain=K)],
            "pose": [PoseTask(PosePath(circle, SineRotation([2.0, 2.0, 0.0], 0.5)), gain=K)],
            "pointing": [PointingTask([0.0, 0.0, 1.0], circle, target=[0.0, 0.0, 2.05],
                                      gain=K)],
            "height": [HeightTask(circle, gain=K)],
            "linear": [pos, LinearTask(np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]]),
                                       np.zeros(1))]}


def _stack_ticks(sc: Scenario, stack: list | None, dt: float = 1e-3) -> Iterator[float]:
    """``step_arrays`` + ``apply`` of a controller on the task ``stack`` (None: the
    shorthand's position task on ``sc.trajectory``), one tick per ``next``: its seconds."""
    from .tasks import reference_pose

    if stack is None:
        ctrl = Controller(sc.geometry, sc.trajectory, sc.limits, gain=sc.sampled_gain,
                          options=ControllerOptions.of(eps=sc.eps))
        pose = start_pose(sc)
    else:
        ctrl = Controller(sc.geometry, stack, sc.limits,
                          options=ControllerOptions.of(eps=sc.eps))
        pose = reference_pose(stack, 0.0, start_pose(sc))
    plant = KinematicPlant(sc.geometry, pose)
    yield from _closed_loop_ticks(ctrl, plant, dt)


def task_kind_ticks(ticks: int = 1000, runs: int = 3) -> dict:
    """Part (j): each built-in task kind's tick (``step_arrays`` + ``apply``, the compiled
    task program) on the circle at η = 0.5 m/s (every kind feasible), by turns with the
    position tick of the shorthand: median, p99, the median's ratio to the position tick's,
    whether it ran compiled, and numba's heap allocations a tick (beyond boxing)."""

    sc = Scenario.load("circle").with_overrides(mode="sampled", eta=0.5)
    stacks = _task_stacks(sc)
    factories: dict[str, Callable[[], Iterator]] = {
        "position (shorthand)": functools.partial(_stack_ticks, sc, None)}
    for name, stack in stacks.items():
        factories[name] = functools.partial(_stack_ticks, sc, stack)
    times = interleaved(factories, ticks, runs=runs, skip=20)
    ref = float(np.median(times["position (shorthand)"]))
    noop = noop_kernel()
    out: dict = {"ticks": ticks, "runs": runs, "eta": 0.5}
    p, R = np.array(start_pose(sc).position), np.array(start_pose(sc).rotation)
    for name in factories:
        chosen = stacks.get(name)
        ctrl = Controller(sc.geometry, chosen if chosen is not None else sc.trajectory,
                          sc.limits, gain=sc.sampled_gain)

        def loop(n: int, fn: Callable, ctrl: Controller = ctrl) -> Callable[[], None]:
            def run() -> None:
                for i in range(n):
                    fn(ctrl._ws, ctrl._iw, i * 1e-3, p, R)
            return run

        counts: list[float] = []
        for fn in (controller_tick_packed, noop):  # the compiled tick, as step_arrays calls it
            loop(5, fn)()
            a1, a2 = nrt_allocations(loop(50, fn)), nrt_allocations(loop(100, fn))
            if a1 is not None and a2 is not None:
                counts.append((a2 - a1) / 50)
        st = tick_stats(times[name])
        out[name] = {"median_us": st["median_us"], "p99_us": st["p99_us"],
                     "ratio_median": float(np.median(times[name]) / ref),
                     "compiled": ctrl.packed.compiled, "rows": ctrl.packed.m,
                     "allocations_per_tick": float(counts[0] - counts[1])
                     if len(counts) == 2 else None}
    return out


def format_task_kinds(x: dict) -> list[str]:
    """Part (j)'s lines, from :func:`task_kind_ticks`'s dict."""
    lines = ["", f"(j) built-in task kinds (step_arrays + apply, compiled task program, circle "
             f"at eta = {x['eta']:g}, {x['ticks']} ticks × {x['runs']} runs)",
             "  kind                  rows   median µs    p99 µs   × position med   "
             "allocations a tick"]
    for name, v in x.items():
        if isinstance(v, dict):
            alloc = "n/a" if v["allocations_per_tick"] is None else \
                f"{v['allocations_per_tick']:g}"
            lines.append(f"  {name:20s} {v['rows']:5d} {v['median_us']:11.1f} "
                         f"{v['p99_us']:9.1f} {v['ratio_median']:16.3f}   {alloc}"
                         + ("" if v["compiled"] else "   (not compiled!)"))
    return lines


# ---------------------------------------------------------------------- (f) heap allocations
def nrt_allocations(fn: Callable[[], object]) -> int | None:
    """How many heap allocations numba's runtime makes while ``fn()`` runs (its own
    counter, switched on for the call); None where this numba cannot count them."""
    try:
        # a C extension module: no source or stub for mypy to read
        from numba.core.runtime import _nrt_python as nrt  # type: ignore[attr-defined]
        from numba.core.runtime import rtsys
    except ImportError:  # pragma: no cover - the counter is numba's, not a public API
        return None
    was_on = nrt.memsys_stats_enabled()
    nrt.memsys_enable_stats()
    try:
        a0 = rtsys.get_allocation_stats().alloc
        fn()
        return rtsys.get_allocation_stats().alloc - a0
    finally:
        if not was_on:
            nrt.memsys_disable_stats()


def allocations_per_tick(ticks: int = 200) -> dict:
    """numba's heap allocations a tick, after warm-up, on the circle: feasible, relaxed
    (η = 0.01, every tick infeasible), with a failed leg (locked at tick ``ticks / 5``) and
    with the LVI network of ``docs/neural-solvers.md`` in place of eq (33),
    in the compiled loop of ``simulate``, in ``simulate_batch`` (2 platforms; each a run of
    ``2·ticks`` against one of ``ticks``, so set-up cancels) and in ``step_arrays`` +
    ``apply`` beyond the boxing of their arguments (a no-op compiled call with the same)."""

    from .faults import Fault

    def per_tick(make: Callable[[int], Callable[[], object]]) -> float | None:
        counts = []
        for n in (ticks, 2 * ticks):
            fn = make(n)
            fn()  # compile, first buffers
            counts.append(nrt_allocations(fn))
        c1, c2 = counts
        return None if c1 is None or c2 is None else (c2 - c1) / ticks

    base = Scenario.load("circle")
    locked = Fault(2, ticks // 5 * 1e-3, "locked")
    cases = {"feasible": base, "relaxed": base.with_overrides(eta=0.01),
             "failed_leg": base.with_overrides(faults=[locked]),
             # a neural solver's compiled tick (docs/neural-solvers.md): the largest scratch
             "neural_lvi": base.with_overrides(solver="lvi")}
    noop = noop_kernel()
    out: dict = {"simulate": {}, "simulate_batch": {}, "step_arrays_apply": {}}
    for name, sc in cases.items():
        def single(n: int, sc: Scenario = sc) -> Callable[[], object]:
            return functools.partial(simulate, sc.with_overrides(duration=n * 1e-3),
                                     mode="sampled", compare_exact=False)

        def batch(n: int, sc: Scenario = sc) -> Callable[[], object]:
            return functools.partial(simulate_batch, [sc.with_overrides(duration=n * 1e-3)] * 2,
                                     record="metrics")

        out["simulate"][name] = per_tick(single)
        out["simulate_batch"][name] = per_tick(batch)

        def loop(n, sc=sc, boxing_only=False):
            ctrl = sc.controller()
            pose0 = start_pose(sc)
            plant = KinematicPlant(sc.geometry, pose0)
            p, R = np.array(pose0.position), np.array(pose0.rotation)

            def run():
                for i in range(n):
                    if sc.faults and i == ticks // 5:
                        ctrl.set_leg_speed(locked.leg, 0.0)
                    if boxing_only:
                        noop(ctrl._ws, ctrl._iw, p, R)
                        noop(plant._ws, ctrl._tau, plant._block)
                    else:
                        plant.apply(ctrl.step_arrays(i * 1e-3, p, R), 1e-3)
            return run

        ticked = per_tick(loop)
        boxed = per_tick(functools.partial(loop, boxing_only=True))
        out["step_arrays_apply"][name] = (None if ticked is None or boxed is None
                                          else ticked - boxed)
    return out


def _cold_start_s() -> float:
    """Import + first tick in a fresh process whose numba cache is empty (compile time)."""
    code = textwrap.dedent("""
        import time
        t0 = time.perf_counter()
        import numpy as np
        from stewart_dnn import Controller, KinematicPlant, Scenario
        from stewart_dnn.run import simulate
        sc = Scenario.load("circle")
        c = Controller(sc.geometry, sc.trajectory, sc.limits, gain=50.0)
        pl = KinematicPlant(sc.geometry, sc.initial_pose)
        pl.apply(c.step_arrays(0.0, np.array(sc.initial_pose.position),
                               np.array(sc.initial_pose.rotation)), 1e-3)
        simulate(sc, mode="sampled", duration=0.01)
        print(time.perf_counter() - t0)
    """)
    with tempfile.TemporaryDirectory() as d:
        env = {**os.environ, "NUMBA_CACHE_DIR": d}
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             env=env, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def run_bench(ticks: int = 2000, batch: tuple[int, ...] = (1, 64, 1024, 8192),
              batch_duration: float = 0.2, cold: bool = True, runs: int = 5,
              log=lambda msg: print(msg, file=sys.stderr, flush=True)) -> dict:
    """Everything ``stewart-dnn bench`` prints, as a dict (the ``--json`` object)."""
    sc = Scenario.load("circle").with_overrides(eta=0.22)  # bound active part of the time
    out: dict = {"scenario": "circle, eta = 0.22 m/s (bound active), K = 50 1/s, 1 kHz",
                 "ticks": ticks, "runs": runs}
    variants = (("dnn step_arrays", "dnn", True), ("dnn step", "dnn", False),
                ("exact step", "exact", False), ("pinv step", "pinv", False))
    log("(a), (b) the plain numpy + qpsolvers/daqp tick and ours, by turns ...")
    factories: dict[str, Callable[[], Iterator]] = {"(a)": lambda: plain_ticks(sc)}
    for label, solver, arrays in variants:
        factories[label] = functools.partial(our_ticks, sc, solver, arrays)
    times = interleaved(factories, ticks, runs=runs)
    base = tick_stats(times["(a)"])
    out["baseline"] = base
    out["ticks_ours"] = {}
    for label, solver, _ in variants:
        st = tick_stats(times[label])
        st["ratio_median"] = st["median_us"] / base["median_us"]
        st["ratio_p99"] = st["p99_us"] / base["median_us"]
        st["ratio_p99_work"] = st["p99_work_us"] / base["median_us"]
        st["max_gap_to_exact"] = _gap(sc, solver, ticks)
        out["ticks_ours"][label] = st
    log("(e) infeasible ticks (circle at eta = 0.01: every tick relaxed) ...")
    infeasible = Scenario.load("circle").with_overrides(eta=0.01)
    feasible = Scenario.load("circle")
    # single ticks, so the median of five runs: the first tick of an infeasible run, and the
    # tick on which a warm run meets the trouble (every leg slowed to 1 cm/s at 0.1 s)
    first = float(np.median([next(our_ticks(infeasible, "dnn", True)) for _ in range(5)]))
    first_ok = float(np.median([next(our_ticks(feasible, "dnn", True)) for _ in range(5)]))
    drop = float(np.median([
        list(itertools.islice(our_ticks(feasible, "dnn", True, slow_at=100), 101))[-1]
        for _ in range(5)]))
    # the first, detecting, tick is measured on its own above
    te = interleaved({"relaxed": functools.partial(our_ticks, infeasible, "dnn", True),
                       "feasible": functools.partial(our_ticks, feasible, "dnn", True)},
                      300, runs=runs, skip=1)
    tf, tr = te["feasible"], te["relaxed"]
    out["relaxed_ticks"] = {
        "feasible_median_us": float(np.median(tf) * 1e6),
        "relaxed_median_us": float(np.median(tr) * 1e6),
        "relaxed_p99_us": float(np.percentile(tr, 99) * 1e6),
        "first_relaxed_tick_us": float(first * 1e6),
        "ratio_median": float(np.median(tr) / np.median(tf)),
        "ratio_p99": float(np.percentile(tr, 99) / np.median(tf)),
        "ratio_first": float(first / np.median(tf)),
        "first_feasible_tick_us": float(first_ok * 1e6),
        "ratio_first_to_first_feasible": float(first / first_ok),
        "turning_infeasible_tick_us": float(drop * 1e6),
        "ratio_turning_infeasible": float(drop / np.median(tf)),
    }
    log("(c) the 2-s circle through simulate ...")
    full = Scenario.load("circle")
    simulate(full, mode="sampled", duration=0.05, compare_exact=False)
    t0 = time.perf_counter()
    res = simulate(full, mode="sampled", compare_exact=False)
    wall = time.perf_counter() - t0
    n = len(res.series["t"])
    out["simulate_circle_2s"] = {"wall_s": wall, "ticks_per_s": n / wall,
                                 "times_real_time": full.duration / wall,
                                 "ratio_per_tick_to_baseline": wall / n * 1e6 /
                                 base["median_us"]}
    log("(d) simulate_batch ...")
    bsc = full.with_overrides(duration=batch_duration)
    nt = int(round(batch_duration * bsc.rate)) + 1
    singles = 8
    simulate(bsc, mode="sampled", compare_exact=False)
    t0 = time.perf_counter()
    for _ in range(singles):
        simulate(bsc, mode="sampled", compare_exact=False)
    single_rate = singles * nt / (time.perf_counter() - t0)
    rows = []
    simulate_batch([bsc] * 2, record="metrics")
    for N in batch:
        rng = np.random.default_rng(N)
        scs = [bsc.with_overrides(eta=float(e), sampled_gain=float(k))
               for e, k in zip(rng.uniform(0.22, 0.3, N), rng.uniform(30, 70, N), strict=True)]
        t0 = time.perf_counter()
        rs = simulate_batch(scs, record="metrics")
        w = time.perf_counter() - t0
        rate = N * nt / w
        rows.append({"N": N, "wall_s": w, "platform_ticks_per_s": rate,
                     "x_loop_of_singles": rate / single_rate,
                     "failed": sum(r.status != "ok" for r in rs)})
        log(f"    N = {N}: {rate:.3g} platform-ticks/s")
    out["batch"] = {"ticks_per_platform": nt, "loop_of_singles_ticks_per_s": single_rate,
                    "rows": rows}
    log("(f) heap allocations a tick ...")
    out["allocations_per_tick"] = allocations_per_tick()
    log("(g) the slowest ticks: the whole step budget, a locked leg ...")
    out["slow_ticks"] = slow_ticks(runs=min(runs, 3))
    log("(h) your own task or limit: the Python tick against the compiled one ...")
    # a Python tick costs ~40× a compiled one: fewer ticks, the same on every row
    out["extensions"] = extension_ticks(sc, ticks=min(ticks, 200), runs=min(runs, 3))
    log("(i) a rotary (6-RSS) tick against a prismatic one ...")
    out["rotary"] = rotary_ticks(ticks=ticks, runs=min(runs, 3))
    log("(j) each built-in task kind's compiled tick against the position tick ...")
    out["task_kinds"] = task_kind_ticks(ticks=min(ticks, 1000), runs=min(runs, 3))
    log("(k) every solver of eq (23), the neural ones included, tick by tick ...")
    from .compare import neural_ticks

    out["solvers"] = neural_ticks(ticks=min(ticks, 300), runs=min(runs, 3))
    if cold:
        log("cold start (empty numba cache) ...")
        out["cold_start_s"] = _cold_start_s()
    return out


def format_slow_ticks(g: dict) -> list[str]:
    """Part (g)'s lines, from :func:`slow_ticks`'s dict."""
    b = g["budget_tick"]
    lines = ["", f"(g) the slowest ticks (step_arrays + apply): one that spends the whole "
             f"budget of {b['max_iter']} network steps {b['median_us']:.0f} µs "
             f"({b['us_per_step']:.3f} µs a step: {b['steps_per_ms']} steps fit in 1 ms)"]
    for name, v in g["locked_leg"].items():
        lines.append(f"  circle, {name} locked at 0.5 s, a tick's median of {v['runs']} runs: "
                     f"median {v['median_us']:.1f} µs, p99 "
                     f"{v['p99_us']:.0f} µs, max {v['max_us']:.0f} µs; steps a tick median "
                     f"{v['steps_median']:.0f}, p99 {v['steps_p99']:.0f}, max "
                     f"{v['steps_max']}; {v['ticks_at_budget']} of {v['ticks']} ticks at the "
                     f"budget, {v['ticks_over_1ms']} over 1 ms")
    return lines


def format_rotary(q: dict) -> list[str]:
    """Part (i)'s lines, from :func:`rotary_ticks`'s dict."""
    lines = ["", f"(i) a rotary tick (hobby 6-RSS rig) against a prismatic one (scenario "
             f"'circle', {q['prismatic']['median_us']:.1f} µs median), step_arrays + apply, "
             f"{q['ticks']} ticks × {q['runs']} runs:"]
    for name, what in (("rotary_like", "the circle's controller (speed bound alone)"),
                       ("rotary", "scenario 'rotary' as shipped (+ servo range, "
                        "orientation gain)")):
        v = q[name]
        lines.append(f"  {what}: median {v['median_us']:.1f} µs = {v['ratio_median']:.2f}×, "
                     f"work p99 {v['ratio_p99_work']:.2f}×")
    return lines


def format_bench(r: dict) -> str:
    base = r["baseline"]
    lines = [f"stewart-dnn bench: {r['scenario']}, {r['ticks']} ticks",
             f"  ({r['runs']} runs of each; 'work p99': the 99th percentile over ticks of "
             "each tick's fastest run)",
             "", "per tick, controller + plant     median µs    p99 µs   ×(a) med   ×(a) p99"
             "   work p99 µs   ×(a)   max gap to exact",
             f"  (a) plain numpy + daqp        {base['median_us']:9.1f} {base['p99_us']:9.1f}"
             f" {1.0:10.3f} {base['p99_us'] / base['median_us']:10.3f}"
             f" {base['p99_work_us']:13.1f} {base['p99_work_us'] / base['median_us']:6.3f}"
             "   (reference)"]
    for label, st in r["ticks_ours"].items():
        lines.append(f"  (b) {label:26s}{st['median_us']:9.1f} {st['p99_us']:9.1f} "
                     f"{st['ratio_median']:10.3f} {st['ratio_p99']:10.3f} "
                     f"{st['p99_work_us']:13.1f} {st['ratio_p99_work']:6.3f}   "
                     f"{st['max_gap_to_exact']:.2g}")
    c = r["simulate_circle_2s"]
    lines += ["", f"(c) 2-s circle through simulate: {c['wall_s']:.3f} s, "
              f"{c['ticks_per_s']:.3g} ticks/s, {c['times_real_time']:.0f}× real time, "
              f"{c['ratio_per_tick_to_baseline']:.3f}× (a) per tick"]
    b = r["batch"]
    lines += ["", f"(d) simulate_batch, {b['ticks_per_platform']} ticks per platform; loop of "
              f"single simulate calls: {b['loop_of_singles_ticks_per_s']:.3g} ticks/s"]
    for row in b["rows"]:
        lines.append(f"  N = {row['N']:5d}: {row['platform_ticks_per_s']:10.3g} platform-ticks/s"
                     f"  ({row['x_loop_of_singles']:.1f}× the loop, {row['wall_s']:.2f} s, "
                     f"{row['failed']} failed)")
    e = r["relaxed_ticks"]
    lines += ["", f"(e) relaxed ticks (circle, eta = 0.01, step_arrays + apply): median "
              f"{e['relaxed_median_us']:.1f} µs, p99 {e['relaxed_p99_us']:.1f} µs, "
              f"{e['ratio_median']:.2f}× / {e['ratio_p99']:.2f}× the feasible median "
              f"({e['feasible_median_us']:.1f} µs); the first tick (cold start and "
              f"detection) {e['first_relaxed_tick_us']:.0f} µs = {e['ratio_first']:.2f}× "
              f"({e['ratio_first_to_first_feasible']:.2f}× a feasible run's first tick, "
              f"{e['first_feasible_tick_us']:.0f} µs); "
              f"the tick a warm run turns infeasible (every η to 0.01 at 0.1 s) "
              f"{e['turning_infeasible_tick_us']:.0f} µs = "
              f"{e['ratio_turning_infeasible']:.2f}×"]
    a = r["allocations_per_tick"]
    lines += ["", "(f) heap allocations a tick (numba's count; step_arrays + apply beyond "
              "boxing their arguments):"]
    lines += [f"  {path:18s} " + ", ".join(f"{case} {v:g}" if v is not None else f"{case} n/a"
                                          for case, v in cases.items())
              for path, cases in a.items()]
    lines += format_slow_ticks(r["slow_ticks"])
    x = r["extensions"]
    lines += ["", f"(h) your own task or limit (step_arrays + apply, network, {x['ticks']} "
              f"ticks × {x['runs']} runs)     median µs    p99 µs   × compiled med   × p99"
              "   max gap to exact"]
    for name, v in x.items():
        if isinstance(v, dict):
            path = "compiled" if v["compiled"] else "Python"
            lines.append(f"  {name:20s} ({path:8s}) {v['median_us']:12.1f} {v['p99_us']:9.1f} "
                         f"{v['ratio_median']:14.2f} {v['ratio_p99']:7.2f}   "
                         f"{v['max_gap_to_exact']:.2g}")
    if "rotary" in r:
        lines += format_rotary(r["rotary"])
    if "task_kinds" in r:
        lines += format_task_kinds(r["task_kinds"])
    if "solvers" in r:
        from .compare import format_neural_ticks

        lines += ["", format_neural_ticks(r["solvers"])]
    if "cold_start_s" in r:
        lines += ["", f"cold start (empty numba cache, import + first tick + first run): "
                  f"{r['cold_start_s']:.1f} s"]
    return "\n".join(lines)


def main_json(r: dict) -> str:
    from .result import dumps

    return dumps(r)
