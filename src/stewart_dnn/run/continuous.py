"""The continuous mode (paper-faithful): a network's ODE and the legs ``ṙ = τ`` as one ODE
system, integrated by LSODA (design notes, "Two ways to run the network").

One engine serves every network: the paper's dual network (eq 33) and the neural solvers of
``docs/neural-solvers.md``. At each evaluation the pose is the forward kinematics of the
integrated legs, and the QP of eq (23) is rebuilt there (``A1`` by eq 19, "computed in real
time"); the network (a :class:`ContinuousNetwork`) reads it, gives its state's derivative and
its output ``τ``. Samples are recorded at ``rate`` Hz.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from .. import _kernels as K
from .._kernels import neural as NK
from ..controller import length_scaled_weight
from ..errors import Interrupted, KinematicsError, ScenarioError
from ..kinematics import fk_tolerance
from ..limits import box_rows, stack_limits
from ..metrics import compute_metrics
from ..plants import KinematicPlant
from ..result import Result
from ..scenario import Scenario
from ..solvers.dnn import inverse_factor
from ..solvers.neural import NETWORKS, answer_buffers, default_options, kkt_residual
from ..tasks import PositionTask, stack_tasks
from .record import Progress, interrupted_at, made_despite_ctrl_c, series_of

__all__ = ["run_continuous", "ContinuousNetwork", "DualNetworkODE", "NeuralNetworkODE",
           "lsoda", "STALL_STEPS", "RESTART_SKIP"]

# Steps in a row at one time that make LSODA's step "t + h = t": it has stopped at a jump of
# the right-hand side in time (a square's corner) that it cannot step over, and would go on
# stepping on the spot for ever (ODEPACK only warns of it).
STALL_STEPS = 50
# How far past such a jump the integration starts again, in the network's time constant ε
# (the ``max_step`` of every continuous run): a billionth of it, 1e-12 s on the square
# (ε = 1 ms), 1e-11 s on the circle and the infinity sign (ε = 10 ms).
RESTART_SKIP = 1e-9


@dataclass(frozen=True)
class ODEQP:
    """The QP of eq (23) at the current evaluation, as arrays the engine rewrites in place:
    ``A1`` (eq 19), the position task's ``A2``, ``α``, the preferred rate (note 9), the
    limits' ``B τ ≤ b`` and the weights."""

    A1: np.ndarray
    A2: np.ndarray
    alpha: np.ndarray
    pref: np.ndarray
    B: np.ndarray
    b: np.ndarray
    L1: np.ndarray
    L2: np.ndarray


class ContinuousNetwork(Protocol):
    """A network as the engine runs it: ``size`` state entries; ``refresh()`` after the QP
    arrays changed; ``derivative(x, eps, out)``, its ODE with time constant ``eps``;
    ``output(x, tau)``, its command into ``tau``, returning its pose rate; ``sample(x)``,
    after the output at ``x``, what a recorded sample keeps of it (the multipliers
    ``[λ1, λ2, μ]``); ``metrics()`` its own metrics over the samples recorded."""

    size: int

    def refresh(self) -> None: ...

    def derivative(self, x: np.ndarray, eps: float, out: np.ndarray) -> None: ...

    def output(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray: ...

    def sample(self, x: np.ndarray) -> np.ndarray: ...

    def metrics(self) -> dict: ...


class DualNetworkODE:
    """The paper's dual network, eq (33), on the QP ``q``."""

    def __init__(self, q: ODEQP) -> None:
        m, k = q.A2.shape[0], q.B.shape[0]
        n = 6 + m + k
        self.size, self._nv, self._A1, self._pref = n, 6 + m, q.A1, q.pref
        W1, W2 = inverse_factor(q.L1), inverse_factor(q.L2)
        self._M, self._c, self._G = np.empty((n, n)), np.empty(n), np.empty((6, n))
        self._Gm = np.empty((12, 12))
        MV, Gm22 = np.empty((n, n)), np.empty((6, 6))
        K.network_constants_into(q.B, W2, 6 + m, MV, Gm22)
        self._tq = K.TickQP(self._M, self._c, self._G, q.A1, q.A2, q.alpha, q.pref, q.B, q.b,
                            box_rows(q.B), q.L1, q.L2)
        self._consts = K.NetworkConstants(W1, W2, MV, Gm22)
        self._work = np.empty(6 * (6 + m))
        self._pr = np.empty(6)

    def refresh(self) -> None:
        K.network_matrices_into(self._tq, self._consts, self._Gm, self._work)

    def derivative(self, x: np.ndarray, eps: float, out: np.ndarray) -> None:
        K.network_derivative_into(x, self._M, self._c, self._nv, eps, out)

    def output(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        K.network_output_into(x, self._G, self._A1, self._pref, self._pr, tau)
        return self._pr

    def sample(self, x: np.ndarray) -> np.ndarray:
        return x  # its state is the multipliers

    def metrics(self) -> dict:
        return {}


class NeuralNetworkODE:
    """A neural solver's network (:data:`~stewart_dnn.solvers.neural.NETWORKS`) on the QP
    ``q``, its per-QP data made again at each evaluation; ``options`` over its defaults (a
    penalty network's σ)."""

    def __init__(self, q: ODEQP, method: str, options: dict) -> None:
        self._kind = NETWORKS[method]
        m, k = q.A2.shape[0], q.B.shape[0]
        self.size = self._kind.size(m, k)
        self._q = NK.QPArrays(q.A1, q.A2, q.alpha, q.pref, q.B, q.b, q.L1, q.L2)
        self._opts = {**default_options(method), **options}
        self._ans = answer_buffers(m, k)
        self._data: Any = None
        self._kkt: list[float] = []

    def refresh(self) -> None:
        self._data = self._kind.prepare(self._q, self._opts)

    def derivative(self, x: np.ndarray, eps: float, out: np.ndarray) -> None:
        self._kind.derivative(x, self._data, eps, out)

    def output(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        self._kind.output(x, self._data, self._ans)
        tau[:] = self._ans.tau
        return self._ans.pose_rate

    def sample(self, x: np.ndarray) -> np.ndarray:
        """The multipliers of the last output; its KKT residual of eq (24) is kept too."""
        self._kkt.append(kkt_residual(self._q, self._ans))
        return self._ans.lam.copy()

    def metrics(self) -> dict:
        return {"max_kkt_residual": float(max(self._kkt))}


def run_continuous(sc: Scenario, progress: Progress | None) -> Result:
    """The continuous run of ``sc.solver``'s network: the dual network (eq 33) for
    ``"dnn"``, else a neural solver's (with ``sc.solver_options``)."""
    def network(q: ODEQP) -> ContinuousNetwork:
        if sc.solver == "dnn":
            return DualNetworkODE(q)
        return NeuralNetworkODE(q, sc.solver, sc.solver_options)

    return integrate(sc, network, progress)


def integrate(sc: Scenario, network: Callable[[ODEQP], ContinuousNetwork],
              progress: Progress | None) -> Result:
    """Integrate ``network``'s ODE and the legs from ``sc.initial_pose`` (network state 0)
    over ``sc.duration``; a Ctrl-C keeps the samples reached."""
    g = sc.geometry
    a, bp = g.base_points, g.platform_points
    fk_tol = fk_tolerance(g)
    traj = sc.trajectory
    pose0 = sc.initial_pose
    plant = KinematicPlant(g, pose0)  # checks the stroke at the start
    A2, _ = stack_tasks([PositionTask(np.zeros(3))], pose0)
    B, b = stack_limits(sc.limits, g, pose0)
    L2 = np.eye(6) if sc.L2 is None else sc.L2
    # writable copies (a scenario's weights and limits are read-only): the QP's arrays
    # have one type to numba whatever the scenario sets, the one `stewart-dnn compile` built
    q = ODEQP(np.empty((6, 6)), np.array(A2, dtype=np.float64), np.empty(3), np.zeros(6),
              np.array(B, dtype=np.float64), np.array(b, dtype=np.float64),
              np.array(length_scaled_weight(sc.L1, sc.length_scale), dtype=np.float64),
              np.array(L2, dtype=np.float64))
    net = network(q)
    n = net.size
    offset, pd, vd, rr = np.zeros(3), np.empty(3), np.empty(3), np.empty(6)
    last = [np.array(pose0.position), np.array(pose0.rotation)]
    eps = sc.eps
    t_report = [0.0]
    Rref = np.ascontiguousarray(pose0.rotation)
    # a rotary rig (docs/rotary.md): r are servo angles, FK and J_a by its actuation
    act = np.array(g.packed_actuation) if g.is_rotary else None
    if act is not None:  # writable, as the rotary plant's FK and Jacobian compiled them
        a, bp = np.array(a), np.array(bp)
    fk_work = np.empty(K.FK_WORK)

    def qp_at(t: float, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p, R = last[0].copy(), last[1].copy()
        if act is None:
            res, _, status = K.forward_kinematics_into(a, bp, r, p, R, fk_tol, K.PLANT_FK_ITER)
        else:
            res, _, status = K.actuator_fk_work(act, a, bp, np.ascontiguousarray(r), p, R,
                                                fk_tol, K.PLANT_FK_ITER, fk_work)
        if status != 0:
            raise KinematicsError(f"t = {t:.4f} s: the legs reached lengths with no pose "
                                  f"(residual {res:.3g} m)")
        last[0], last[1] = p, R
        if act is None:
            K.jacobian_into(a, bp, p, R, q.A1, rr)
        else:
            K.actuator_jacobian_into(act, a, bp, p, R, q.A1, rr)
        traj.at_into(t, pd, vd)
        K.position_task_into(p, R, offset, pd, vd, sc.gain, q.A2, q.alpha)
        K.preferred_rate_into(R, Rref, sc.orientation_gain, q.pref)
        net.refresh()
        return p, R

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(y[:n])
        qp_at(t, y[n:])
        if progress is not None and t - t_report[0] > 0.05 * sc.duration:
            t_report[0] = t
            progress(t / sc.duration)
        out = np.empty(n + 6)
        net.derivative(x, eps, out[:n])
        net.output(x, out[n:])
        return out

    n_samples = int(round(sc.duration * sc.rate)) + 1
    ts = np.linspace(0.0, sc.duration, n_samples)
    y0 = np.concatenate([np.zeros(n), plant.lengths])
    wall0 = time.perf_counter()
    # max_step = ε: the network's time constant; it keeps LSODA from stepping over the
    # square's corners, where the reference velocity jumps. rtol/atol: leg lengths ~1 m to
    # 1e-9 m, far below the millimetre errors being measured; atol (on lengths and on the
    # network's state, speeds) in the geometry's length unit, as every length tolerance.
    sol_t, sol_y, nfev, failure, stopped, restarts = lsoda(
        rhs, y0, ts, rtol=1e-8, atol=1e-10 * g.length_unit, max_step=eps)
    wall = time.perf_counter() - wall0
    if failure:
        raise ScenarioError(f"the ODE solver failed: {failure}")
    # Reconstruct the recorded quantities at the samples.
    last[0], last[1] = np.array(pose0.position), np.array(pose0.rotation)
    ps, Rs, taus, objs, xs = [], [], [], [], []
    tau = np.empty(6)
    try:
        for t, y in zip(sol_t, sol_y.T, strict=True):
            x = np.ascontiguousarray(y[:n])
            p, R = qp_at(t, y[n:])
            pr = net.output(x, tau)
            e = pr - q.pref
            obj = 0.5 * e @ q.L1 @ e + 0.5 * tau @ q.L2 @ tau
            xs.append(net.sample(x))
            ps.append(p)
            Rs.append(R)
            taus.append(tau.copy())
            objs.append(obj)
    except KeyboardInterrupt:  # keep the samples reconstructed
        stopped = True
    k = min(len(ps), len(Rs), len(taus), len(objs), len(xs))
    if k == 0:
        raise Interrupted(None, "interrupted before the first sample")
    del ps[k:], Rs[k:], taus[k:], objs[k:], xs[k:]
    sol_t, sol_y = sol_t[:k], sol_y[:, :k]
    m = q.A2.shape[0]

    def build(stopped: bool) -> Result:
        series = series_of(sc, sol_t, np.array(ps), Rs, sol_y[n:].T, np.array(taus),
                           np.array(xs), m, {"tau_solver": np.array(taus),
                                             "objective": np.array(objs)})
        extra = {"ode_evaluations": int(nfev), "ode_method": "LSODA",
                 "ode_restarts": restarts, **net.metrics()}
        metrics = compute_metrics(sc, series, wall, extra)
        if stopped:
            return Result(sc, series, metrics, "interrupted",
                          interrupted_at("sample", k, n_samples, 1.0 / sc.rate))
        return Result(sc, series, metrics)

    return made_despite_ctrl_c(build, stopped)


def lsoda(fun: Callable, y0: np.ndarray, ts: np.ndarray, **options: Any
          ) -> tuple[np.ndarray, np.ndarray, int, str, bool, int]:
    """``solve_ivp(fun, (ts[0], ts[-1]), y0, method="LSODA", t_eval=ts, **options)`` with
    its loop written out here (the same steps, the same samples from each step's dense
    output), so that a Ctrl-C keeps the samples reached, and so that a stall is seen: when
    LSODA's step has fallen below the resolution of ``t`` (``STALL_STEPS`` steps without
    moving, at a jump of ``fun`` in time), a new LSODA starts from its state
    ``RESTART_SKIP × max_step`` later. Returns ``(t, y, nfev, failure, interrupted,
    restarts)``: the samples (``y`` one column each), the right-hand side's evaluations, the
    solver's message if it failed (else ``""``), whether Ctrl-C stopped it, and how many
    times it was started again."""
    t_end = float(ts[-1])
    skip = RESTART_SKIP * float(options.get("max_step", t_end - float(ts[0])))
    from scipy.integrate import LSODA  # here: a sampled run does not import scipy.integrate

    solver = LSODA(fun, float(ts[0]), y0, t_end, **options)
    t_out, y_out = [], []
    i, failure, stopped = 0, "", False
    nfev, restarts, still, t_last = 0, 0, 0, -np.inf
    try:
        while solver.status == "running":
            message = solver.step()
            if solver.status == "failed":
                failure = message or "a step failed"
                break
            still = still + 1 if solver.t <= t_last else 0
            t_last = solver.t
            if still >= STALL_STEPS:  # stopped at a jump: start again just past it
                t_new = solver.t + skip
                if t_new >= t_end:  # within `skip` of the end: the last samples held there
                    y_out.append(np.repeat(solver.y[:, None], len(ts) - i, axis=1))
                    t_out.append(ts[i:])
                    break
                nfev += solver.nfev
                restarts += 1
                solver = LSODA(fun, t_new, solver.y.copy(), t_end, **options)
                still, t_last = 0, -np.inf
                continue
            j = int(np.searchsorted(ts, solver.t, side="right"))  # samples up to this step
            if j > i:
                y_out.append(solver.dense_output()(ts[i:j]))
                t_out.append(ts[i:j])
                i = j
    except KeyboardInterrupt:
        stopped = True
    k = min(len(t_out), len(y_out))
    t = np.hstack(t_out[:k]) if k else np.empty(0)
    y = np.hstack(y_out[:k]) if k else np.empty((len(y0), 0))
    return t, y, nfev + solver.nfev, failure, stopped, restarts
