"""Random feasible QP instances with active leg-speed bounds, shared by the solver tests."""

import numpy as np

from stewart_dnn import Geometry
from stewart_dnn.limits import LegSpeedLimit, LinearLimit
from stewart_dnn.qp import RedundancyQP
from stewart_dnn.solvers import minimum_speed_bound, solve
from stewart_dnn.tasks import HeightTask, LinearTask, OrientationTask, PositionTask, Task

from .conftest import random_pose_near


def random_spd(rng, n=6, cond=10.0):
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    ev = np.exp(rng.uniform(0, np.log(cond), n))
    S = Q @ np.diag(ev) @ Q.T
    return 0.5 * (S + S.T)


def random_geometry(rng):
    if rng.uniform() < 0.4:
        return Geometry.paper()
    rb = rng.uniform(0.3, 1.0)
    return Geometry.symmetric(rb, rng.uniform(0.3, 0.9) * rb, rng.uniform(5, 60),
                              rng.uniform(5, 60), home_height=rng.uniform(0.7, 1.3) * rb)


def random_tasks(rng, pose):
    kind = rng.integers(0, 5)
    if kind <= 1:
        return [PositionTask(rng.normal(size=3) * 0.2)]
    if kind == 2:
        return [HeightTask(rng.normal() * 0.2)]
    if kind == 3:
        return [PositionTask(rng.normal(size=3) * 0.2, offset=rng.normal(size=3) * 0.1),
                LinearTask(rng.normal(size=(1, 6)), rng.normal(size=1) * 0.1)]
    if rng.uniform() < 0.5:
        return [OrientationTask(rng.normal(size=3) * 0.2)]
    m = int(rng.integers(1, 5))
    return [LinearTask(rng.normal(size=(m, 6)), rng.normal(size=m) * 0.2)]


def random_instance(seed, weights=True, extra_limit=False):
    """A feasible QP whose leg-speed bound lies strictly between the smallest achievable max
    |τ| and the baseline's max |τ|, so some bounds are active at the optimum."""
    rng = np.random.default_rng(seed)
    g = random_geometry(rng)
    pose = random_pose_near(g, rng, dp=0.08, dang_deg=10)
    tasks = random_tasks(rng, pose)
    L1 = random_spd(rng) if weights else None
    L2 = random_spd(rng) if weights else None
    free = RedundancyQP.build(g, pose, tasks, [], L1, L2)
    lo = minimum_speed_bound(free)
    hi = np.max(np.abs(solve(free, "pinv").tau))
    eta = lo + rng.uniform(0.2, 0.8) * (hi - lo)
    limits = [LegSpeedLimit(eta)]
    if extra_limit:
        limits.append(LinearLimit(rng.normal(size=(1, 6)), [eta * 3]))
    return RedundancyQP.build(g, pose, tasks, limits, L1, L2), eta


class PythonRows(Task):
    """A built-in task's own rows, as a user's Python task: the controller's Python path
    (asked for its rows at a time, never by pose alone)."""

    def __init__(self, task):
        self.task = task

    def matrices(self, pose):
        raise AssertionError("a task on a path is asked for its rows at a time")

    def rows_at(self, t, pose):
        return self.task.rows_at(t, pose)
