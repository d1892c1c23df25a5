"""Condition numbers of the network's M restricted to the optimal active set (docs/paper-notes.md
note 7), over the random instances of the Theorem 1 test. Run: python scripts/dual_conditioning.py
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.instances import random_instance  # noqa: E402

from stewart_dnn.solvers import DualNeuralNetwork, solve  # noqa: E402

conds = []
for seed in range(200):
    qp, _ = random_instance(seed, extra_limit=(seed % 5 == 0))
    net = DualNeuralNetwork(qp)
    e = solve(qp, "exact")
    S = np.r_[np.arange(net.n_free), net.n_free + np.flatnonzero(e.mu > 1e-12)]
    ev = np.linalg.eigvalsh(net.M[np.ix_(S, S)])
    conds.append(ev[-1] / max(ev[0], 1e-300))
conds = np.array(conds)
print(f"instances: {len(conds)}; condition number of M on the active set: "
      f"median {np.median(conds):.3g}, 90th percentile {np.percentile(conds, 90):.3g}, "
      f"max {conds.max():.3g}")
