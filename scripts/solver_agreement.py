"""The network against the exact QP on the 200 random instances of the Theorem 1 test, and the
conditioning that makes the pure dynamics slow (docs/paper-notes.md, note 7).

Run: python scripts/solver_agreement.py   (about 10 s)
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stewart_dnn.solvers import DualNeuralNetwork, solve  # noqa: E402
from tests.instances import random_instance  # noqa: E402

conds, gaps, kkts, steps, active = [], [], [], [], []
for seed in range(200):
    qp, _ = random_instance(seed, extra_limit=(seed % 5 == 0))
    net = DualNeuralNetwork(qp)
    e = solve(qp, "exact")
    d = solve(qp, "dnn", tol=1e-10)
    gaps.append(np.max(np.abs(d.tau - e.tau)))
    kkts.append(d.kkt_residual)
    steps.append(d.iterations)
    act = np.flatnonzero(e.mu > 1e-12)
    active.append(len(act))
    S = np.r_[np.arange(net.n_free), net.n_free + act]
    ev = np.linalg.eigvalsh(net.M[np.ix_(S, S)])
    conds.append(ev[-1] / max(ev[0], 1e-300))
conds = np.array(conds)
print(f"instances: {len(conds)}, active bounds per instance: min {min(active)}, "
      f"max {max(active)}")
print(f"network vs exact: max |tau_dnn - tau_exact| = {max(gaps):.2g}, "
      f"max KKT residual = {max(kkts):.2g}, Euler steps median {np.median(steps):.0f}, "
      f"max {max(steps)}")
print(f"condition number of M on the active set: median {np.median(conds):.3g}, "
      f"90th percentile {np.percentile(conds, 90):.3g}, max {conds.max():.3g}")
