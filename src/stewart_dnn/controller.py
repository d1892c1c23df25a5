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

from . import _kernels as K
from .geometry import Geometry
from .limits import LegSpeedLimit, Limit, affine_rows
from .pose import Pose
from .qp import KKT_KEYS, RedundancyQP, Solution
from .solvers import METHODS, solve
from .solvers.dnn import DualNeuralNetwork, inverse_factor
from .solvers.exact import solve_exact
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
        if not isinstance(geometry, Geometry):
            raise ValueError(f"geometry: expected a Geometry, got {type(geometry).__name__}")
        self.geometry = geometry
        self.trajectory = trajectory
        self.limits = [limits] if hasattr(limits, "matrices") else list(limits)
        self.solver = solver
        self.gain = float(gain)
        self.tasks = list(tasks)
        self.offset = np.zeros(3) if offset is None else np.asarray(offset, dtype=np.float64)
        # Validated (symmetric positive definite) once, here, and factorised once.
        ref = RedundancyQP(np.eye(6), np.eye(3, 6), np.zeros(3), np.zeros((0, 6)), np.zeros(0),
                           L1, L2)
        self.L1, self.L2 = L1, L2
        self._L1, self._L2 = ref.L1, ref.L2
        self.eps, self.tol, self.max_iter = float(eps), float(tol), int(max_iter)
        self.exact_solver = exact_solver
        self.compare_exact = compare_exact
        self.polish = polish
        etas = [lim.eta for lim in self.limits if isinstance(lim, LegSpeedLimit)]
        self.box = np.min(etas, axis=0) if etas else None
        self._pack()

    # ------------------------------------------------------------------ set-up
    def _pack(self) -> None:
        """Lay out the constants, the warm state and the scratch in one buffer (see
        :mod:`stewart_dnn._kernels`, "packed controller")."""
        aff = affine_rows(self.limits, self.geometry)
        # The compiled tick handles the position task and limits of the form B τ ≤ b0 + S r;
        # anything else is stacked in Python per tick.
        self._packed = aff is not None and not self.tasks
        B, b0, S = aff if aff is not None else (np.zeros((0, 6)), np.zeros(0), np.zeros((0, 6)))
        k = B.shape[0]
        sizes = K.segment_sizes(k)
        shapes = K.segment_shapes(k)
        iw = np.zeros(K.IW_SIZE, dtype=np.int64)
        iw[K.IW_K], iw[K.IW_MAX_ITER] = k, self.max_iter
        iw[K.IW_CHECK], iw[K.IW_POLISH] = 10, int(bool(self.polish))
        off = 0
        for j, name in enumerate(K._SEGMENTS):
            iw[4 + j] = off
            off += sizes[name]
        ws = np.zeros(off)
        views = {}
        for j, name in enumerate(K._SEGMENTS):
            o = int(iw[4 + j])
            views[name] = ws[o:o + sizes[name]].reshape(shapes[name])
        g = self.geometry
        views["a"][:] = g.base_points
        views["bp"][:] = g.platform_points
        views["offset"][:] = self.offset
        views["L1"][:] = self._L1
        views["L2"][:] = self._L2
        views["W1"][:] = inverse_factor(self._L1)
        views["W2"][:] = inverse_factor(self._L2)
        views["box"][:] = self.box if self.box is not None else np.inf
        views["B"][:] = B
        views["b0"][:] = b0
        views["S"][:] = S
        views["scal"][:] = (self.gain, self.tol, 0.0)  # K, tol, λ_max of the last tick
        self._ws, self._iw, self._v = ws, iw, views
        self._k = k
        self._pd, self._vd = np.zeros(3), np.zeros(3)
        self._started = False
        self._last: Tick | None = None
        self._tick: tuple | None = None

    def reset(self) -> None:
        """Forget the network state (the next tick starts from zero, like the paper)."""
        self._v["x"][:] = 0.0
        self._v["scal"][2] = 0.0
        self._started = False
        self._last = None
        self._tick = None

    @property
    def state(self) -> np.ndarray | None:
        """The network state ``[λ1, λ2, μ]`` kept between ticks (``None`` before the first)."""
        return self._v["x"].copy() if self._started else None

    # ------------------------------------------------------------------ the QP of a tick
    def task_velocity(self, t: float, pose: Pose) -> np.ndarray:
        """``α = ṗ_d(t) + K (p_d(t) − p)`` for the end-effector point."""
        pd, vd = self.trajectory(t)
        return vd + self.gain * (pd - pose.transform(self.offset))

    def build_qp(self, t: float, pose: Pose) -> RedundancyQP:
        """The (validated) QP of eq (23) this controller solves at ``t`` and ``pose``."""
        tasks = [PositionTask(self.task_velocity(t, pose), self.offset), *self.tasks]
        return RedundancyQP.build(self.geometry, pose, tasks, self.limits, self.L1, self.L2)

    # ------------------------------------------------------------------ ticks
    def step(self, t: float, pose: Pose) -> np.ndarray:
        """One tick at time ``t`` (s) with measured ``pose``: the leg-rate command (6,), m/s."""
        if not isinstance(pose, Pose):
            raise ValueError(f"pose: expected a Pose, got {type(pose).__name__}")
        tau = self.step_arrays(t, pose.position, pose.rotation).copy()
        _ = self.last  # the Tick is built once, now, from this tick's buffers
        return tau

    def step_arrays(self, t: float, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """One tick from arrays: ``position`` (3,), ``rotation`` (3, 3) of the measured pose.

        Returns the command ``τ`` (6,) in the controller's own buffer: it is overwritten by
        the next tick (copy it to keep it). With the network, the position task and limits of
        the affine form (every built-in one), the whole tick is one compiled call that
        allocates nothing.
        """
        if not (type(position) is np.ndarray and position.shape == (3,)
                and position.dtype == np.float64):
            position = _as_array(position, (3,), "position")
        if not (type(rotation) is np.ndarray and rotation.shape == (3, 3)
                and rotation.dtype == np.float64):
            rotation = _as_array(rotation, (3, 3), "rotation")
        if not (t - t == 0.0):  # finite, and a number
            raise ValueError(f"t: expected a finite time, got {t!r}")
        self.trajectory.at_into(t, self._pd, self._vd)
        self._last = None
        if self._packed and self.solver == "dnn":
            it, res, clip = K.controller_tick_packed(self._ws, self._iw, position, rotation,
                                                     self._pd, self._vd)
            if it < 0:
                raise ValueError("position, rotation: contain NaN or infinite entries")
            self._started = True
            self._tick = (float(t), int(it), float(res), float(clip), None)
            return self._v["tau"]
        return self._step_general(t, position, rotation)

    def _step_general(self, t: float, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        if not (np.all(np.isfinite(position)) and np.all(np.isfinite(rotation))):
            raise ValueError("position, rotation: contain NaN or infinite entries")
        v = self._v
        if self._packed:
            K.assemble_packed(self._ws, self._iw, position, rotation, self._pd, self._vd)
            qp = _UncheckedQP(v["J"], v["A2"], v["alpha"], v["B"], v["b"], self._L1, self._L2)
        else:
            qp = self.build_qp(t, Pose._trusted(position, rotation))
        if self.solver == "dnn":
            net = DualNeuralNetwork(qp, self.eps)
            x0 = self._v["x"] if (self._started and self._v["x"].size == net.size) else None
            x, it, _ = net.equilibrium(x0, tol=self.tol, max_iter=self.max_iter,
                                       polish=self.polish)
            sol = net.solution(x, it, self.tol)
            if x.size == self._v["x"].size:
                self._v["x"][:] = x
        elif self.solver == "exact":
            sol = solve_exact(qp, solver=self.exact_solver)
        else:
            sol = solve(qp, "pinv")
        self._started = True
        tau_s = sol.tau
        tau = self._v["tau"]
        tau[:] = tau_s
        clip = 0.0
        if self.box is not None:
            clip = float(max(0.0, np.max(np.abs(tau_s) - self.box)))
            np.clip(tau_s, -self.box, self.box, out=tau)
        self._tick = (float(t), sol.iterations, sol.kkt_residual, clip, (sol, qp))
        return tau

    @property
    def last(self) -> Tick | None:
        """What the last tick did (built on first access, then kept)."""
        if self._last is None and self._tick is not None:
            self._last = self._build_tick()
        return self._last

    def _build_tick(self) -> Tick:
        t, it, res, clip, general = self._tick
        v = self._v
        if general is not None:
            sol, qp = general
        else:
            x = v["x"].copy()
            kkt = dict(zip(KKT_KEYS, (float(q) for q in v["kkt"]), strict=True))
            kkt["max"] = float(np.max(v["kkt"]))
            status = "optimal" if kkt["max"] <= self.tol else "max_iter"
            sol = Solution(v["tau_solver"].copy(), v["pr"].copy(), x[:6].copy(), x[6:9].copy(),
                           x[9:].copy(), status, it, kkt["max"], "dnn", kkt, x)
            qp = None
        gap = np.nan
        if self.compare_exact:
            if qp is None:
                qp = _UncheckedQP(v["J"].copy(), v["A2"].copy(), v["alpha"].copy(), v["B"],
                                  v["b"].copy(), self._L1, self._L2)
            ex = solve_exact(qp, solver=self.exact_solver)
            gap = float(np.max(np.abs(sol.tau - ex.tau))) if ex.ok else np.inf
        return Tick(t, v["tau"].copy(), sol, clip, gap)


def _as_array(value: object, shape: tuple[int, ...], key: str) -> np.ndarray:
    try:
        arr = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{key}: expected numbers of shape {shape}, got {value!r}") from None
    if arr.shape != shape:
        raise ValueError(f"{key}: expected shape {shape}, got {arr.shape}")
    return arr


class _UncheckedQP(RedundancyQP):
    """A :class:`RedundancyQP` from arrays the controller assembled itself at construction-
    validated sizes: the per-tick path skips the rank and SPD checks (done once)."""

    def __init__(self, A1, A2, alpha, B, b, L1, L2) -> None:  # noqa: D107
        for name, val in (("A1", A1), ("A2", A2), ("alpha", alpha), ("B", B), ("b", b),
                          ("L1", L1), ("L2", L2)):
            object.__setattr__(self, name, val)
