"""What the MuJoCo plant costs, and what it does to tracking, for the three paper scenarios.

Run: python benchmarks/mujoco_plant.py [CONFIG ...], a CONFIG being comma-separated plant
options, e.g. ``timestep=2e-4,servo_gain=20000`` (default: the plant's defaults, then
``timestep=2e-4``, issue 9's starting point). ``--scenarios circle,square`` limits the
scenarios. For each it runs the 1 kHz sampled network (K = 50, 5 kg payload) on the MuJoCo
plant and prints: the error after 0.3 s, the largest loop-closure (constraint) error, the
largest command over η, the physics steps, the wall time inside MuJoCo's step, the wall time
of the plant's whole loop (the run's commands replayed through a fresh plant: apply, pose
and the probes, every tick), the whole run's wall time (controller included), and
"plant/sim", the plant loop's wall time over the simulated time (< 1: faster than real
time). A run that diverges prints the plant's error instead.
"""

import sys
import time

from stewart_dnn import simulate
from stewart_dnn.errors import StewartDnnError
from stewart_dnn.metrics import AFTER_SETTLE
from stewart_dnn.plants.mujoco import MujocoPlant
from stewart_dnn.scenario import Scenario


def _config(text: str) -> dict:
    out = {}
    for item in filter(None, text.split(",")):
        key, _, value = item.partition("=")
        try:
            out[key] = float(value)
        except ValueError:
            out[key] = value
    return out


def main() -> None:
    args = sys.argv[1:]
    scenarios = ["circle", "infinity", "square"]
    if "--scenarios" in args:
        i = args.index("--scenarios")
        scenarios = args[i + 1].split(",")
        del args[i:i + 2]
    configs = [_config(a) for a in args] or [{}, {"timestep": 2e-4}]
    print(f"{'scenario':>9} {'err>0.3s (m)':>13} {'constraint (m)':>15} {'max|τ|/η':>9} "
          f"{'steps':>6} {'physics (s)':>12} {'plant (s)':>10} {'run (s)':>8} "
          f"{'plant/sim':>10}  options")
    for opts in configs:
        for name in scenarios:
            sc = Scenario.load(name).with_overrides(plant_options=opts)
            label = ",".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                             for k, v in opts.items()) or "defaults"
            t0 = time.perf_counter()
            try:
                res = simulate(sc, mode="sampled", solver="dnn", plant="mujoco")
            except StewartDnnError as exc:
                print(f"{name:>9} {'diverged: ' + str(exc)}  {label}", flush=True)
                continue
            wall = time.perf_counter() - t0
            m = res.metrics
            plant = MujocoPlant(sc.geometry, sc.initial_pose, **opts)
            t1 = time.perf_counter()
            for tau in res.series["tau"][:-1]:
                plant.apply(tau, 1e-3)
                plant.pose, plant.lengths, plant.constraint_error(), plant.leg_forces()
            loop = time.perf_counter() - t1
            print(f"{name:>9} {m[AFTER_SETTLE]:13.3g} {m['max_constraint_error_m']:15.3g} "
                  f"{m['max_abs_command'] / m['eta']:9.3f} {m['physics_steps']:6d} "
                  f"{m['physics_wall_s']:12.2f} {loop:10.2f} {wall:8.2f} "
                  f"{loop / sc.duration:10.2f}  {label}", flush=True)


if __name__ == "__main__":
    main()
