"""Speed capability of the paper platform along the sampled circle run (docs/analysis.md).

Prints, over the ticks of `simulate(Scenario.load("circle"), mode="sampled")`: the isotropic
speed radius with the rotation free and held (in units of η), the leg-speed bound the path
needs pose by pose (directional form, for the path velocity ṗ_d and for the commanded task
α = ṗ_d + K (p_d − p)), and the same bound from the LP of `minimum_speed_bound`.

Run: python scripts/speed_capability.py   (about 20 s)
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from stewart_dnn import RedundancyQP, Scenario, simulate  # noqa: E402
from stewart_dnn import _kernels as K  # noqa: E402
from stewart_dnn.analysis import (  # noqa: E402
    minimum_speed_bound,
    required_speed_bound,
    speed_capability,
)
from stewart_dnn.pose import paper_euler_matrix  # noqa: E402

sc = Scenario.load("circle")
res = simulate(sc, mode="sampled", compare_exact=False)
s = res.series
g = res.scenario.geometry
eta = res.scenario.eta
gain = res.scenario.gain
P = s["p"]
Rs = np.array([paper_euler_matrix(th) for th in s["theta"]])
cap = speed_capability(g, P, Rs, eta=eta)
print(f"circle, sampled, {len(P)} ticks, eta = {eta:g} m/s, K = {gain:g} 1/s")
print(f"isotropic radius, rotation free: {cap['radius_free'].min() / eta:.4f} .. "
      f"{cap['radius_free'].max() / eta:.4f} eta")
print(f"isotropic radius, rotation held: {cap['radius_held'].min() / eta:.15f} .. "
      f"{cap['radius_held'].max() / eta:.15f} eta")
print(f"path speed |v_d|: {np.linalg.norm(s['v_d'], axis=1).min():.4f} .. "
      f"{np.linalg.norm(s['v_d'], axis=1).max():.4f} m/s")

alpha = s["v_d"] + gain * (s["p_d"] - P)  # the task each tick asks for (A2 = [I 0])
for label, u in (("path velocity v_d", s["v_d"]), ("task alpha = v_d + K(p_d - p)", alpha)):
    need = required_speed_bound(g, P, Rs, u)
    print(f"needed eta along the {label}: max {need['free'].max():.4f} m/s with the rotation "
          f"free (held: {need['held'].max():.4f} m/s)")

# The LP of the exact solver, tick by tick, for the commanded task.
J, _ = K.jacobian_batch(g.base_points, g.platform_points, P, Rs)
A2 = np.hstack([np.eye(3), np.zeros((3, 3))])
lp = np.array([minimum_speed_bound(RedundancyQP(J[i], A2, alpha[i], np.zeros((0, 6)),
                                                np.zeros(0))) for i in range(len(P))])
need = required_speed_bound(g, P, Rs, alpha)["free"]
print(f"smallest feasible bound of the run (max over ticks of minimum_speed_bound): "
      f"{lp.max():.4f} m/s; max |zonotope - LP| per tick = {np.max(np.abs(need - lp)):.2g}")
