"""The supervisor alone, measured: what `Supervisor.tick` (and `measure`) cost next to the
`Controller.step_arrays` it wraps, on the same closed loop (the kinematic plant, a step
target held within the limits).

Two measures, each loop in the same process:

* CPU per tick: each loop runs `--ticks` ticks by turns with the others (the garbage
  collector off, `timing.interleaved`), the call alone timed (the plant's step is not);
  wall-clock median and p99 per call, and CPU seconds per call (`time.thread_time` over
  the loop's calls, less the clocks' own cost; it holds on a shared machine);
* tick period: each loop paced at `--rate` Hz for `--seconds` (sleeping to each tick's
  deadline, as a rig's loop does): the period between tick starts, p50 and p99.

Run: PYTHONPATH=src python scripts/supervisor_bench.py [--scenario circle] [--ticks 4000]
     [--rate 1000] [--seconds 2] [--acceleration 20]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Iterator

import numpy as np

from stewart_dnn import Scenario
from stewart_dnn.plants import KinematicPlant
from stewart_dnn.supervisor import Supervisor, SupervisorOptions
from stewart_dnn.timing import interleaved, start_pose, tick_stats

STEP = np.array([0.02, -0.01, 0.01])  # the target's jump from the start pose (m)


def _setup(sc: Scenario, acceleration: float | None, dt: float
           ) -> tuple[Supervisor, KinematicPlant]:
    """A supervisor of the scenario's sampled controller (its sampled gain) that has
    measured the rig at its start pose and holds a target ``STEP`` away; the plant."""
    ctrl = sc.with_overrides(mode="sampled", solver="dnn", gain=sc.sampled_gain).controller()
    sup = Supervisor(ctrl, SupervisorOptions(acceleration=acceleration, period=dt))
    plant = KinematicPlant(sc.geometry, start_pose(sc))
    if sup.measure(0.0, plant.lengths) is not None:
        raise SystemExit(f"the start pose's measurement was refused: {sup.last_refusal}")
    target = sup.target
    assert target is not None
    reason = sup.set_target(target[0] + STEP)
    if reason:
        raise SystemExit(reason)
    return sup, plant


class Loop:
    """One closed loop, ticked by ``step(i)``: the timed call and its CPU seconds."""

    def __init__(self, kind: str, sc: Scenario, acceleration: float | None, dt: float
                 ) -> None:
        self.kind, self.dt = kind, dt
        self.sup, self.plant = _setup(sc, acceleration, dt)
        self.ctrl = self.sup.controller
        self.cpu = 0.0
        self.calls = 0

    def step(self, i: int) -> float:
        """Tick ``i``: the seconds of the timed call (the plant's step is not timed)."""
        t = i * self.dt
        plant, sup = self.plant, self.sup
        if self.kind == "controller":
            pose = plant.pose
            c0, w0 = time.thread_time(), time.perf_counter()
            tau = self.ctrl.step_arrays(t, pose.position, pose.rotation)
            w1, c1 = time.perf_counter(), time.thread_time()
            plant.apply(tau, self.dt)
        elif self.kind == "tick":
            c0, w0 = time.thread_time(), time.perf_counter()
            tau = sup.tick(t).tau
            w1, c1 = time.perf_counter(), time.thread_time()
            plant.apply(tau, self.dt)
            sup.measure(t + self.dt, plant.lengths)
        else:  # measure + tick: what a rig's loop calls per tick
            lengths = plant.lengths
            c0, w0 = time.thread_time(), time.perf_counter()
            sup.measure(t, lengths)
            tau = sup.tick(t).tau
            w1, c1 = time.perf_counter(), time.thread_time()
            plant.apply(tau, self.dt)
        self.cpu += c1 - c0
        self.calls += 1
        return w1 - w0


KINDS = {"controller": "Controller.step_arrays", "tick": "Supervisor.tick",
         "measure+tick": "Supervisor.measure + tick"}


def _ticks(loop: Loop) -> Iterator[float]:
    i = 0
    while True:
        yield loop.step(i)
        i += 1


def _clock_cost(n: int = 20000) -> float:
    """The CPU seconds a pair of the clock calls around a timed call costs by itself."""
    c0 = time.thread_time()
    for _ in range(n):
        time.thread_time()
        time.perf_counter()
        time.perf_counter()
        time.thread_time()
    return (time.thread_time() - c0) / n


def cpu_per_tick(sc: Scenario, acceleration: float | None, dt: float, ticks: int,
                 runs: int) -> dict[str, dict]:
    """Each loop's per-call wall-clock statistics and CPU microseconds per call."""
    loops: dict[str, list[Loop]] = {kind: [] for kind in KINDS}

    def factory(kind: str) -> Callable[[], Iterator[float]]:
        def make() -> Iterator[float]:
            loop = Loop(kind, sc, acceleration, dt)
            loops[kind].append(loop)
            return _ticks(loop)
        return make

    times = interleaved({kind: factory(kind) for kind in KINDS}, ticks, runs=runs)
    clocks = _clock_cost()
    out = {}
    for kind, rows in times.items():
        cpu = sum(lp.cpu for lp in loops[kind]) / max(1, sum(lp.calls for lp in loops[kind]))
        out[kind] = {**tick_stats(rows), "cpu_us": (cpu - clocks) * 1e6}
    return out


def tick_periods(sc: Scenario, acceleration: float | None, dt: float, rate: float,
                 seconds: float) -> dict[str, dict]:
    """Each loop paced at ``rate`` Hz for ``seconds``: the periods between tick starts."""
    out = {}
    for kind in KINDS:
        loop = Loop(kind, sc, acceleration, dt)
        n = int(seconds * rate)
        starts = np.empty(n)
        period = 1.0 / rate
        t_start = time.perf_counter()
        for i in range(n):
            deadline = t_start + i * period
            now = time.perf_counter()
            if deadline > now:
                time.sleep(deadline - now)
            starts[i] = time.perf_counter()
            loop.step(i)
        periods = np.diff(starts)
        out[kind] = {"p50_us": float(np.percentile(periods, 50) * 1e6),
                     "p99_us": float(np.percentile(periods, 99) * 1e6),
                     "max_us": float(periods.max() * 1e6)}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="circle")
    ap.add_argument("--ticks", type=int, default=4000)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--rate", type=float, default=1000.0, help="the paced loop's rate (Hz)")
    ap.add_argument("--seconds", type=float, default=2.0, help="the paced loop's length (s)")
    ap.add_argument("--acceleration", type=float, default=20.0,
                    help="a_max (actuator units/s²; 0: no acceleration limit)")
    args = ap.parse_args()
    sc = Scenario.load(args.scenario)
    acc = args.acceleration if args.acceleration > 0 else None
    dt = 1.0 / float(sc.rate)
    print(f"scenario {args.scenario}: a step target {STEP} m from the start pose, "
          f"dt {dt * 1e3:g} ms, acceleration limit {acc} /s²")
    stats = cpu_per_tick(sc, acc, dt, args.ticks, args.runs)
    print(f"\nper call ({args.runs} runs × {args.ticks} ticks, by turns):")
    print(f"  {'call':28s} {'median µs':>10s} {'p99 µs':>10s} {'CPU µs':>10s}")
    for kind, s in stats.items():
        print(f"  {KINDS[kind]:28s} {s['median_us']:10.2f} {s['p99_us']:10.2f} "
              f"{s['cpu_us']:10.2f}")
    base = stats["controller"]["cpu_us"]
    for kind in ("tick", "measure+tick"):
        print(f"  {KINDS[kind]} costs {stats[kind]['cpu_us'] - base:+.2f} µs of CPU per "
              "tick over the controller's")
    periods = tick_periods(sc, acc, dt, args.rate, args.seconds)
    print(f"\ntick period, paced at {args.rate:g} Hz for {args.seconds:g} s:")
    print(f"  {'loop':28s} {'p50 µs':>10s} {'p99 µs':>10s} {'max µs':>10s}")
    for kind, p in periods.items():
        print(f"  {KINDS[kind]:28s} {p['p50_us']:10.1f} {p['p99_us']:10.1f} {p['max_us']:10.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
