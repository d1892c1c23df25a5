"""The neural solvers of eq (23) the paper argues against, beside its own (eq 33).

Each is a network of ODEs whose rest point is (or approximates) the optimum of eq (23);
its math lives in :mod:`stewart_dnn._kernels.neural` and its equations for eq (23), with
their sources, in ``docs/neural-solvers.md``:

* ``"penalty"``: the penalty method of Sec. IV, gradient flow on eq (23a) plus ``σ/2``
  times the squared violations of (23b)–(23d); its rest point is ``O(1/σ)`` from the
  optimum, its Euler step ``O(1/σ)``;
* ``"kennedy_chua"``: Kennedy–Chua's network [32] in its penalty-circuit form; for eq (23)
  (linear constraints, each equality two inequalities) it has the same energy, at the
  circuit's penalty gain ``s``;
* ``"lvi"``: the LVI-based primal–dual network (Xia–Wang's linear projection network, as
  Zhang et al. use it for redundant manipulators), a projection network over the primal
  and dual variables, one dynamic layer;
* ``"sdnn"``: the simplified dual network of Liu–Wang [23], one neuron per row of (23d).

Each solver ``solve_*(qp, **options)`` runs its network to rest by forward Euler from
``state0`` (warm start; zero by default) within ``max_iter`` steps and returns a
:class:`~stewart_dnn.qp.Solution` whose ``state`` is the network's state. :data:`NETWORKS`
describes each network for the continuous runs (LSODA) of :mod:`stewart_dnn.run.continuous`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._kernels import kkt_residuals_into
from .._kernels import neural as NK
from ..qp import RedundancyQP, Solution

__all__ = ["solve_penalty", "solve_kennedy_chua", "solve_lvi", "solve_sdnn", "NETWORKS",
           "NeuralNetworkKind", "qp_arrays", "penalty_energy_arrays",
           "penalty_gradient_arrays", "lvi_map_arrays", "lvi_derivative_arrays",
           "sdnn_matrices", "sdnn_derivative_arrays", "penalty_step", "answer_buffers",
           "kkt_residual", "SIGMA", "KC_GAIN", "run_network"]

#: The penalty method's default σ (Λ ~ I): a rest point ~1e-4 of the answer away.
SIGMA = 1e4
#: Kennedy–Chua's default penalty gain ``s`` (their circuit's large amplifier gain).
KC_GAIN = 1e6
_CHECK = 10  # steps between two checks of the stopping rule


def qp_arrays(qp: RedundancyQP) -> NK.QPArrays:
    """The QP of eq (23) as the kernels read it: writable contiguous float64 copies (a
    QP's arrays are read-only, another type to numba), the arrays the compiled ticks pass,
    so a solve from Python runs the kernels they compiled, not a second specialisation."""
    def c(a: np.ndarray) -> np.ndarray:
        return np.array(a, dtype=np.float64)
    return NK.QPArrays(c(qp.A1), c(qp.A2), c(qp.alpha), c(qp.pose_rate_ref),
                       c(qp.B).reshape(-1, 6), c(qp.b), c(qp.L1), c(qp.L2))


def answer_buffers(m: int, k: int) -> NK.NetAnswer:
    """Room for a network's answer (pose rate, τ, multipliers, KKT residuals) on a QP of
    ``m`` task and ``k`` limit rows."""
    return NK.NetAnswer(np.empty(6), np.empty(6), np.zeros(6 + m + k), np.zeros(7))


def kkt_residual(q: NK.QPArrays, ans: NK.NetAnswer) -> float:
    """The largest KKT residual of eq (24) of ``ans`` on ``q`` (each one into ``ans.kkt``)."""
    m, lam = q.A2.shape[0], ans.lam
    return float(kkt_residuals_into(q, ans.pose_rate, ans.tau, lam[:6], lam[6:6 + m],
                                    lam[6 + m:], 0.0, ans.kkt))


# ---------------------------------------------------------------- array wrappers (tests)
def penalty_energy_arrays(z: np.ndarray, qp: RedundancyQP, sigma: float) -> float:
    """``E_σ(z)``, ``z = (π̇, τ)``: eq (23a) + ``σ/2`` × squared violations (Sec. IV)."""
    q = qp_arrays(qp)
    return float(NK.penalty_energy(np.ascontiguousarray(z, dtype=np.float64), q, float(sigma),
                                   np.empty(6 + qp.m + qp.k)))


def penalty_gradient_arrays(z: np.ndarray, qp: RedundancyQP, sigma: float) -> np.ndarray:
    """``∇E_σ(z)``."""
    g = np.empty(12)
    NK.penalty_gradient_into(np.ascontiguousarray(z, dtype=np.float64), qp_arrays(qp),
                             float(sigma), np.empty(6 + qp.m + qp.k), g)
    return g


def penalty_step(qp: RedundancyQP, sigma: float) -> float:
    """The penalty network's Euler step in ``φ = t/ε``: ``1/λ_max`` of its Hessian bound."""
    return float(NK.penalty_step_size(qp_arrays(qp), float(sigma), np.empty(336)))


def lvi_map_arrays(y: np.ndarray, qp: RedundancyQP) -> np.ndarray:
    """``H y + p`` of the LVI of eq (23) (``docs/neural-solvers.md``)."""
    out = np.empty(18 + qp.m + qp.k)
    NK.lvi_map_into(np.ascontiguousarray(y, dtype=np.float64), qp_arrays(qp), out)
    return out


def lvi_derivative_arrays(y: np.ndarray, qp: RedundancyQP, eps: float = 1.0) -> np.ndarray:
    """``ẏ`` of the LVI-based primal–dual network."""
    n = 18 + qp.m + qp.k
    out = np.empty(n)
    NK.lvi_derivative_into(np.ascontiguousarray(y, dtype=np.float64), qp_arrays(qp),
                           float(eps), np.empty(3 * n), out)
    return out


def sdnn_matrices(qp: RedundancyQP) -> NK.SDNNMatrices:
    """The simplified dual network's matrices at ``qp`` (:data:`~._kernels.neural.
    SDNNMatrices`)."""
    m, k = qp.m, qp.k
    net = NK.SDNNMatrices(np.zeros((12, k)), np.zeros(12), np.zeros((k, k)), np.zeros(k),
                          np.zeros((6 + m, k)), np.zeros(6 + m))
    if not NK.sdnn_matrices_into(qp_arrays(qp), net, np.empty(NK.sdnn_work(m))):
        raise ValueError("sdnn: the equality rows of eq (23) are not of full rank")
    return net


def sdnn_derivative_arrays(u: np.ndarray, qp: RedundancyQP, eps: float = 1.0) -> np.ndarray:
    """``u̇`` of Liu–Wang's simplified dual network for eq (23)."""
    out = np.empty(qp.k)
    NK.sdnn_derivative_into(np.ascontiguousarray(u, dtype=np.float64), sdnn_matrices(qp),
                            np.array(qp.b, dtype=np.float64), float(eps), out)
    return out


# ------------------------------------------------------------------ the networks
@dataclass(frozen=True)
class NeuralNetworkKind:
    """One network: its state size for ``(m, k)``, how to build its per-QP data once, its
    derivative ``ẏ`` (for ``solve_ivp``), its outputs, its Euler step and its run."""

    name: str
    size: Callable[[int, int], int]
    prepare: Callable[[NK.QPArrays, dict], Any]
    derivative: Callable[[np.ndarray, Any, float, np.ndarray], None]
    output: Callable[[np.ndarray, Any, NK.NetAnswer], None]
    step: Callable[[Any], float]
    run: Callable[[np.ndarray, Any, float, float, int, NK.NetAnswer], tuple[int, float]]
    exact: bool  # whether its rest point is the QP's optimum (theory)


@dataclass
class _Penalty:
    q: NK.QPArrays
    sigma: float
    r: np.ndarray
    g: np.ndarray


def _pen_prepare(q: NK.QPArrays, opts: dict) -> _Penalty:
    n = 6 + q.A2.shape[0] + q.B.shape[0]
    return _Penalty(q, float(opts["sigma"]), np.empty(n), np.empty(12))


def _pen_derivative(z: np.ndarray, d: _Penalty, eps: float, out: np.ndarray) -> None:
    NK.penalty_derivative_into(z, d.q, d.sigma, eps, d.r, out)


def _pen_output(z: np.ndarray, d: _Penalty, ans: NK.NetAnswer) -> None:
    NK.penalty_gradient_into(z, d.q, d.sigma, ans.lam, d.g)
    ans.pose_rate[:] = z[:6]
    ans.tau[:] = z[6:]


def _pen_step(d: _Penalty) -> float:
    return float(NK.penalty_step_size(d.q, d.sigma, np.empty(336)))


def _pen_run(z, d: _Penalty, s, tol, steps, ans):
    return NK.penalty_run_into(z, d.q, d.sigma, s, tol, steps, _CHECK, ans, d.g)


@dataclass
class _LVI:
    q: NK.QPArrays
    work: np.ndarray


def _lvi_prepare(q: NK.QPArrays, opts: dict) -> _LVI:
    n = 18 + q.A2.shape[0] + q.B.shape[0]
    return _LVI(q, np.empty(max(3 * n, NK.lvi_work(n))))


def _lvi_derivative(y: np.ndarray, d: _LVI, eps: float, out: np.ndarray) -> None:
    NK.lvi_derivative_into(y, d.q, eps, d.work, out)


def _lvi_output(y: np.ndarray, d: _LVI, ans: NK.NetAnswer) -> None:
    ans.pose_rate[:] = y[:6]
    ans.tau[:] = y[6:12]
    ans.lam[:] = y[12:]


def _lvi_run(y, d: _LVI, s, tol, steps, ans):
    return NK.lvi_run_into(y, d.q, s, tol, steps, _CHECK, ans, d.work)


@dataclass
class _SDNN:
    q: NK.QPArrays
    net: NK.SDNNMatrices
    d: np.ndarray


def _sdnn_prepare(q: NK.QPArrays, opts: dict) -> _SDNN:
    m, k = q.A2.shape[0], q.B.shape[0]
    net = NK.SDNNMatrices(np.zeros((12, k)), np.zeros(12), np.zeros((k, k)), np.zeros(k),
                          np.zeros((6 + m, k)), np.zeros(6 + m))
    if not NK.sdnn_matrices_into(q, net, np.empty(NK.sdnn_work(m))):
        raise ValueError("sdnn: the equality rows of eq (23) are not of full rank")
    return _SDNN(q, net, np.empty(k))


def _sdnn_derivative(u: np.ndarray, d: _SDNN, eps: float, out: np.ndarray) -> None:
    NK.sdnn_derivative_into(u, d.net, d.q.b, eps, out)


def _sdnn_output(u: np.ndarray, d: _SDNN, ans: NK.NetAnswer) -> None:
    NK.sdnn_output_into(u, d.net, d.q, ans)


def _sdnn_step(d: _SDNN) -> float:
    k = d.net.Ms.shape[0]
    return float(NK.sdnn_step_size(d.net, np.empty(2 * k * k + 4 * k + 1)))


def _sdnn_run(u, d: _SDNN, s, tol, steps, ans):
    return NK.sdnn_run_into(u, d.net, d.q, s, tol, steps, _CHECK, ans, d.d)


_PENALTY = NeuralNetworkKind("penalty", lambda m, k: 12, _pen_prepare, _pen_derivative,
                             _pen_output, _pen_step, _pen_run, exact=False)
NETWORKS: dict[str, NeuralNetworkKind] = {
    "penalty": _PENALTY,
    "kennedy_chua": NeuralNetworkKind("kennedy_chua", lambda m, k: 12, _pen_prepare,
                                      _pen_derivative, _pen_output, _pen_step, _pen_run,
                                      exact=False),
    "lvi": NeuralNetworkKind("lvi", lambda m, k: 18 + m + k, _lvi_prepare, _lvi_derivative,
                             _lvi_output, lambda d: float(NK.lvi_step_size(d.q, d.work)), _lvi_run,
                             exact=True),
    "sdnn": NeuralNetworkKind("sdnn", lambda m, k: k, _sdnn_prepare, _sdnn_derivative,
                              _sdnn_output, _sdnn_step, _sdnn_run, exact=True),
}


def default_options(method: str) -> dict:
    """The network options a method needs beyond the run's (its penalty σ)."""
    if method == "penalty":
        return {"sigma": SIGMA}
    if method == "kennedy_chua":
        return {"sigma": KC_GAIN}
    return {}


def run_network(qp: RedundancyQP, method: str, state0: np.ndarray | None = None,
                tol: float = 1e-10, max_iter: int = 200_000, **opts: Any
                ) -> tuple[np.ndarray, NK.NetAnswer, int, float, float]:
    """Run network ``method`` on ``qp`` from ``state0`` by Euler steps to its stopping rule:
    ``(state, answer, steps, residual, step size)``; the residual is the eq (24) one, or for
    the penalty networks ``‖∇E_σ‖∞`` (their own rest point)."""
    kind = NETWORKS[method]
    q = qp_arrays(qp)
    d = kind.prepare(q, {**default_options(method), **opts})
    n = kind.size(qp.m, qp.k)
    if state0 is None:
        y = np.zeros(n)
    else:
        y = np.array(state0, dtype=np.float64).ravel()
        if y.shape != (n,) or not np.all(np.isfinite(y)):
            raise ValueError(f"state0: expected {n} finite numbers for {method!r}, got shape "
                             f"{np.shape(state0)}")
    s = kind.step(d)
    ans = answer_buffers(qp.m, qp.k)
    it, res = kind.run(y, d, s, float(tol), int(max_iter), ans)
    return y, ans, int(it), float(res), s


def _solve(method: str, qp: RedundancyQP, state0, tol, max_iter, **opts) -> Solution:
    y, ans, it, res, _ = run_network(qp, method, state0, tol, max_iter, **opts)
    m = qp.m
    sol = Solution.make(qp, ans.tau, ans.pose_rate, ans.lam[:6], ans.lam[6:6 + m],
                        ans.lam[6 + m:], "max_iter", it, method).with_state(y)
    if sol.status == "failed":
        return sol
    if sol.kkt_residual <= tol:
        status = "optimal"
    elif not NETWORKS[method].exact and res <= tol:
        status = "approximate"  # the penalty network at its own rest point, O(1/σ) off
    else:
        status = "max_iter"
    return Solution(sol.tau, sol.pose_rate, sol.lambda1, sol.lambda2, sol.mu, status,
                    sol.iterations, sol.kkt_residual, method, sol.kkt, y, sol.task_residual)


def solve_penalty(qp: RedundancyQP, sigma: float = SIGMA, state0: np.ndarray | None = None,
                  tol: float = 1e-10, max_iter: int = 200_000) -> Solution:
    """The penalty method of Sec. IV run to its rest point (``‖∇E_σ‖∞ ≤ tol``): status
    ``"approximate"`` there (its KKT residual of eq 24 is ``O(1/σ)``), ``"max_iter"`` if the
    steps ran out first. ``state0``: ``z = (π̇, τ)``."""
    return _solve("penalty", qp, state0, tol, max_iter, sigma=sigma)


def solve_kennedy_chua(qp: RedundancyQP, sigma: float = KC_GAIN,
                       state0: np.ndarray | None = None, tol: float = 1e-10,
                       max_iter: int = 200_000) -> Solution:
    """Kennedy–Chua's network [32] (penalty gain ``s`` = ``sigma``) run to its rest point."""
    return _solve("kennedy_chua", qp, state0, tol, max_iter, sigma=sigma)


def solve_lvi(qp: RedundancyQP, state0: np.ndarray | None = None, tol: float = 1e-10,
              max_iter: int = 200_000) -> Solution:
    """The LVI-based primal–dual network run until its eq (24) residual is ``≤ tol``.
    ``state0``: ``(π̇, τ, λ1, λ2, μ)``."""
    return _solve("lvi", qp, state0, tol, max_iter)


def solve_sdnn(qp: RedundancyQP, state0: np.ndarray | None = None, tol: float = 1e-10,
               max_iter: int = 200_000) -> Solution:
    """Liu–Wang's simplified dual network [23] run until its eq (24) residual is ``≤ tol``.
    ``state0``: ``u`` (one entry per row of 23d; ``μ = −u``)."""
    return _solve("sdnn", qp, state0, tol, max_iter)
