"""Build the QP of eq (23) at one pose and print the three solvers' answers side by side."""

import numpy as np

from stewart_dnn import Geometry, Pose
from stewart_dnn.limits import LegSpeedLimit
from stewart_dnn.qp import RedundancyQP
from stewart_dnn.solvers import solve
from stewart_dnn.tasks import PositionTask

g = Geometry.paper()
pose = Pose([-0.04, 0.14, 1.05], np.eye(3))
qp = RedundancyQP.build(g, pose, [PositionTask([0.2, 0.1, 0.1])], [LegSpeedLimit(0.16)])

print(f"{'method':8s} {'status':14s} {'max|tau|':>9s} {'objective':>10s} {'KKT':>9s}  tau (m/s)")
for method in ("dnn", "exact", "pinv"):
    s = solve(qp, method)
    # residuals below 1e-12 are round-off, whose digits differ from machine to machine
    kkt = "<1e-12" if s.kkt_residual < 1e-12 else f"{s.kkt_residual:.1e}"
    print(f"{method:8s} {s.status:14s} {np.max(np.abs(s.tau)):9.4f} "
          f"{qp.objective(s.pose_rate, s.tau):10.6f} {kkt:>9s}  "
          f"{np.array2string(s.tau, precision=4, suppress_small=True)}")
