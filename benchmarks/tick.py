"""Per-tick cost of the sampled controller, each solver against the exact QP in one run.

Run: python benchmarks/tick.py [ticks]. Prints median microseconds per `Controller.step`
and the ratio to `solver="exact"` measured in the same process (ratios are what to compare
across machines; absolute times on a shared machine are noisy).
"""

import sys
import time

import numpy as np

from stewart_dnn.controller import Controller
from stewart_dnn.plants import KinematicPlant
from stewart_dnn.scenario import Scenario


def run(sc: Scenario, solver: str, ticks: int, **kw) -> np.ndarray:
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    ctrl = Controller(sc.geometry, sc.trajectory, sc.limits, solver=solver,
                      gain=sc.sampled_gain, eps=sc.eps, **kw)
    dt, times = 1e-3, []
    pose = plant.pose
    for k in range(ticks):
        t0 = time.perf_counter()
        tau = ctrl.step(k * dt, pose)
        times.append(time.perf_counter() - t0)
        pose = plant.apply(tau, dt)
    return np.array(times)


def main() -> None:
    ticks = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
    sc = Scenario.load("circle").with_overrides(eta=0.22)  # the bound is active part of the time
    cases = [("exact", "exact", {}), ("pinv", "pinv", {}), ("dnn", "dnn", {}),
             ("dnn pure", "dnn", {"polish": False})]
    base = None
    print(f"tight circle, {ticks} ticks at 1 kHz; median per tick")
    for label, solver, kw in cases:
        med = float(np.median(run(sc, solver, ticks, **kw))) * 1e6
        base = base or med
        print(f"  {label:9s} {med:9.1f} us   x{med / base:6.2f} of exact")


if __name__ == "__main__":
    main()
