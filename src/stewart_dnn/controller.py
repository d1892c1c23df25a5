"""A sampled velocity-level controller: task feedback plus a QP solver, state kept between ticks.

Each :meth:`Controller.step` reads the measured pose, builds the QP of eq (23) at that pose
with the position task ``α = ṗ_d + K (p_d − p)``, solves it, and returns the leg-rate
command ``τ`` to hold until the next tick. With ``solver="dnn"`` the network of eq (33) is
advanced from its previous state (warm start) until its KKT residual is below ``tol`` or
``max_iter`` Euler steps are spent. The command is clipped to the leg-speed box
``|τ_i| ≤ η_i`` of the :class:`~stewart_dnn.limits.LegSpeedLimit` limits, so it never leaves
it; every clip is recorded.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .geometry import Geometry
from .limits import LegSpeedLimit, Limit
from .pose import Pose
from .qp import RedundancyQP, Solution
from .solvers import METHODS, solve
from .solvers.dnn import DualNeuralNetwork
from .tasks import PositionTask, Task
from .trajectories import Trajectory

__all__ = ["Controller", "Tick"]


@dataclass(frozen=True)
class Tick:
    """What one controller tick did."""

    t: float
    tau: np.ndarray  # command sent (after clipping)
    solution: Solution  # the solver's answer (before clipping)
    clip: float  # max amount by which the solver's τ left the box (0 if inside)
    gap_to_exact: float  # max |τ − τ_exact| of this tick's QP (nan unless compare_exact)


class Controller:
    """Per-tick redundancy resolution for a position reference.

    Parameters
    ----------
    geometry, trajectory
        The platform and the desired end-effector path ``p_d(t)`` (a
        :class:`~stewart_dnn.trajectories.Trajectory`).
    limits
        Limits of eq (22), e.g. ``[LegSpeedLimit(0.25)]``.
    solver
        ``"dnn"`` (eq 33, warm-started), ``"exact"`` (qpsolvers) or ``"pinv"`` (baseline).
    gain
        ``K`` (1/s) of ``α = ṗ_d + K (p_d − p)``; 0 is the paper's open loop.
    tasks
        Extra tasks stacked below the position task (the total must stay ≤ 6 rows).
    offset
        End-effector point in the platform frame (default the origin, as in Sec. VII-A).
    eps, tol, max_iter
        Network ``ε`` (s), KKT tolerance per tick and Euler-step budget per tick.
    polish
        Let :meth:`DualNeuralNetwork.equilibrium` solve for the rest point once the clamping
        pattern settles (default); ``False`` runs the pure dynamics.
    compare_exact
        Also solve each tick's QP exactly and record the gap (for checking the network).
    """

    def __init__(
        self,
        geometry: Geometry,
        trajectory: Trajectory,
        limits: Limit | Sequence[Limit] = (),
        solver: str = "dnn",
        gain: float = 0.0,
        tasks: Sequence[Task] = (),
        offset: np.ndarray | None = None,
        L1: np.ndarray | None = None,
        L2: np.ndarray | None = None,
        eps: float = 0.01,
        tol: float = 1e-9,
        max_iter: int = 5000,
        exact_solver: str = "daqp",
        compare_exact: bool = False,
        polish: bool = True,
    ) -> None:
        if solver not in METHODS:
            raise ValueError(f"solver: expected one of {', '.join(METHODS)}, got {solver!r}")
        if not (np.isfinite(gain) and gain >= 0):
            raise ValueError(f"gain: expected a non-negative number, got {gain}")
        if not (np.isfinite(eps) and eps > 0):
            raise ValueError(f"eps: expected a positive number, got {eps}")
        if not (tol > 0) or int(max_iter) < 1:
            raise ValueError(f"tol, max_iter: expected positive values, got {tol}, {max_iter}")
        if not isinstance(trajectory, Trajectory):
            raise ValueError(f"trajectory: expected a Trajectory, got {type(trajectory).__name__}")
        self.geometry = geometry
        self.trajectory = trajectory
        self.limits = [limits] if hasattr(limits, "matrices") else list(limits)
        self.solver = solver
        self.gain = float(gain)
        self.tasks = list(tasks)
        self.offset = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
        self.L1, self.L2 = L1, L2
        self.eps, self.tol, self.max_iter = float(eps), float(tol), int(max_iter)
        self.exact_solver = exact_solver
        self.compare_exact = compare_exact
        self.polish = polish
        etas = [lim.eta for lim in self.limits if isinstance(lim, LegSpeedLimit)]
        self.box = np.min(etas, axis=0) if etas else None
        self.state: np.ndarray | None = None
        self.last: Tick | None = None

    def reset(self) -> None:
        """Forget the network state (the next tick starts from zero, like the paper)."""
        self.state = None
        self.last = None

    def task_velocity(self, t: float, pose: Pose) -> np.ndarray:
        """``α = ṗ_d(t) + K (p_d(t) − p)`` for the end-effector point."""
        pd, vd = self.trajectory(t)
        return vd + self.gain * (pd - pose.transform(self.offset))

    def build_qp(self, t: float, pose: Pose) -> RedundancyQP:
        tasks = [PositionTask(self.task_velocity(t, pose), self.offset), *self.tasks]
        return RedundancyQP.build(self.geometry, pose, tasks, self.limits, self.L1, self.L2)

    def step(self, t: float, pose: Pose) -> np.ndarray:
        """One tick at time ``t`` (s) with measured ``pose``: the leg-rate command (6,), m/s."""
        qp = self.build_qp(t, pose)
        if self.solver == "dnn":
            net = DualNeuralNetwork(qp, self.eps)
            x0 = self.state if (self.state is not None and self.state.size == net.size) else None
            x, it, _ = net.equilibrium(x0, tol=self.tol, max_iter=self.max_iter,
                                       polish=self.polish)
            sol = net.solution(x, it, self.tol)
            self.state = x
        else:
            opts = {"solver": self.exact_solver} if self.solver == "exact" else {}
            sol = solve(qp, self.solver, **opts)
        tau = sol.tau
        clip = 0.0
        if self.box is not None:
            clip = float(max(0.0, np.max(np.abs(tau) - self.box)))
            tau = np.clip(tau, -self.box, self.box)
        gap = np.nan
        if self.compare_exact:
            ex = solve(qp, "exact", solver=self.exact_solver)
            gap = float(np.max(np.abs(sol.tau - ex.tau))) if ex.ok else np.inf
        self.last = Tick(float(t), tau, sol, clip, gap)
        return tau
