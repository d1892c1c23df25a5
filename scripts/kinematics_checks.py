"""Measured accuracy of the kinematics (the numbers behind the kinematics tests' thresholds).

Run: python scripts/kinematics_checks.py   (about 10 s)
"""

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stewart_dnn import Geometry, Pose, forward_kinematics, jacobian, leg_lengths  # noqa: E402
from stewart_dnn.pose import paper_euler_angles, paper_euler_matrix  # noqa: E402
from tests.conftest import random_pose_near  # noqa: E402

rng = np.random.default_rng(0)
geoms = [Geometry.paper()] + [
    Geometry.symmetric(rb, rng.uniform(0.4, 0.9) * rb, rng.uniform(5, 45), rng.uniform(5, 45),
                       home_height=rng.uniform(0.8, 1.4) * rb)
    for rb in rng.uniform(0.5, 1.0, 9)
]
fk_err, jac_err, euler_err, omega_err, times = 0.0, 0.0, 0.0, 0.0, []
h = 1e-6
for g in geoms:
    for _ in range(100):
        pose = random_pose_near(g, rng)
        r = leg_lengths(g, pose)
        t0 = time.perf_counter()
        est = forward_kinematics(g, r)
        times.append(time.perf_counter() - t0)
        fk_err = max(fk_err, *est.distance(pose))
        tw = rng.normal(size=6)
        fd = (leg_lengths(g, pose.moved(tw, h)) - leg_lengths(g, pose.moved(tw, -h))) / (2 * h)
        J = jacobian(g, pose)
        jac_err = max(jac_err, np.linalg.norm(J @ tw - fd) / np.linalg.norm(fd))
        th, thd, v = paper_euler_angles(pose.rotation), rng.normal(size=3), rng.normal(size=3)
        plus = Pose(pose.position + h * v, paper_euler_matrix(th + h * thd))
        minus = Pose(pose.position - h * v, paper_euler_matrix(th - h * thd))
        fd = (leg_lengths(g, plus) - leg_lengths(g, minus)) / (2 * h)
        W = (plus.rotation - minus.rotation) / (2 * h) @ pose.rotation.T
        omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
        euler_err = max(euler_err, np.linalg.norm(J @ np.r_[v, thd] - fd) / np.linalg.norm(fd))
        omega_err = max(omega_err, np.linalg.norm(J @ np.r_[v, omega] - fd) / np.linalg.norm(fd))
print(f"{len(geoms)} geometries x 100 poses within 0.1 m / 15 deg of home")
print(f"IK -> FK (from home) worst pose error: {fk_err:.2g} (m or rad); "
      f"median FK time {1e6 * np.median(times):.0f} us")
print(f"Jacobian vs central differences along random twists: worst relative error {jac_err:.2g}")
print(f"errata 2: J @ [v, theta_dot] worst relative error {euler_err:.2g}; "
      f"J @ [v, omega] {omega_err:.2g}")
