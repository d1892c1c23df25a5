"""The paper's dual dynamic neural network (Sec. V, eq 33) for :class:`RedundancyQP`.

State ``x = [λ1 (6), λ2 (m), μ (k)]``. With ``U = [A1; A2; 0]`` and ``V = [I; 0; B]``
(``(6+m+k) × 6``), the network is the projected dynamical system of eq (43)::

    ε ẋ = −x + P_Ω(x − F(x)),   F(x) = M x + c,
    M = U Λ1⁻¹ Uᵀ + V Λ2⁻¹ Vᵀ    (eq 45, split as in eq 46),   c = [0, −α, b]   (eq 40)

which written out is eq (33a-c) (with ``Λ`` read as ``Λ1``, errata 3). ``P_Ω`` clamps the
``μ`` block at zero (eq 41). The outputs are ``π̇ = Λ1⁻¹(A1ᵀλ1 + A2ᵀλ2)`` (eq 26) and
``τ = A1 π̇`` (eq 33d).

Time scale and step. In ``φ = t/ε`` (eq 44) the network is ``dx/dφ = −x + P_Ω(x − Mx − c)``.
We advance it with forward Euler in ``φ`` with step ``s = min(1, 1/λ_max(M))``, i.e. a time
step ``h = ε s``. This step is chosen because (i) ``x + s(P_Ω(·) − x)`` is a convex
combination for ``s ≤ 1``, so ``μ ≥ 0`` is kept exactly; and (ii) with ``f(x) = ½xᵀMx + cᵀx``
(so ``F = ∇f``) the projection inequality gives ``∇fᵀ(y − x) ≤ −|y − x|²`` for ``y = P_Ω(x −
∇f)``, hence ``f(x⁺) ≤ f(x) − s(1 − s λ_max/2)|y − x|²``: the discrete network decreases the
same Lyapunov function as the continuous one (Theorem 2) for every ``s ≤ 2/λ_max``.
``iterations`` counts these steps; the network time they span is ``iterations · ε s``.

The math lives once in :mod:`stewart_dnn._kernels` (compiled); the functions below wrap it
for arrays, :class:`DualNeuralNetwork` for one :class:`RedundancyQP`.
"""

from __future__ import annotations

import numpy as np

from .. import _kernels as K
from ..limits import box_rows
from ..qp import RHO, RedundancyQP, Solution

__all__ = [
    "DualNeuralNetwork", "network_matrices",
    "network_derivative_arrays", "network_euler_arrays",
    "network_output_arrays", "polish_arrays",
    "inverse_factor", ]


# Euler steps after which a QP counts as infeasible (then the relaxed QP is solved, note 8).
# The paper runs' feasible ticks take at most 400 (the infinity sign and the tight circle,
# when the active set changes).
DETECT_ITER = 500
# While relaxed, how many steps each tick tries the original QP before the relaxed one.
PROBE_ITER = 20


# ------------------------------------------------- array wrappers of the compiled kernels
def inverse_factor(L: np.ndarray) -> np.ndarray:
    """``W = C⁻¹`` for the Cholesky factor ``Λ = C Cᵀ`` of a weight matrix (validated SPD by
    :class:`RedundancyQP`), so that ``Λ⁻¹ = Wᵀ W``: one triangular solve, once per
    controller, instead of two per product every tick."""
    C = np.linalg.cholesky(np.asarray(L, dtype=np.float64))
    from scipy.linalg import solve_triangular

    return np.ascontiguousarray(solve_triangular(C, np.eye(C.shape[0]), lower=True))


def network_matrices(
    A1: np.ndarray, A2: np.ndarray, alpha: np.ndarray, B: np.ndarray, b: np.ndarray,
    L1: np.ndarray, L2: np.ndarray, pose_rate_ref: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(M, c, G)`` of eq (40)/(45); ``G = Λ1⁻¹ Uᵀ`` maps the state to ``π̇`` (eq 26;
    plus ``π̇_r`` with the preferred rate of note 9).

    Uses Cholesky solves, never an explicit inverse
    (:func:`~stewart_dnn._kernels.network_matrices_into`).
    """
    pref = np.zeros(6) if pose_rate_ref is None else pose_rate_ref
    A1, A2, alpha, pref, B, b = (np.ascontiguousarray(v, dtype=np.float64)
                                 for v in (A1, A2, alpha, pref, B, b))
    L1, L2 = (np.ascontiguousarray(v, dtype=np.float64) for v in (L1, L2))
    tq, _ = _tick_qp(K.QPArrays(A1, A2, alpha, pref, B.reshape(-1, 6), b, L1, L2),
                     inverse_factor(L1), inverse_factor(L2))
    return tq.M, tq.c, tq.G


def _tick_qp(q: K.QPArrays, W1: np.ndarray, W2: np.ndarray) -> tuple[K.TickQP, np.ndarray]:
    """The :data:`~stewart_dnn._kernels.TickQP` of eq (23)'s data ``q`` (contiguous float64
    arrays), its network matrices of eq (40) computed
    (:func:`~stewart_dnn._kernels.network_matrices_into`, its constant part included), and
    the Gram matrix."""
    nf = 6 + q.A2.shape[0]
    n = nf + q.B.shape[0]
    MV, Gm22 = np.empty((n, n)), np.empty((6, 6))
    K.network_constants_into(q.B, W2, nf, MV, Gm22)
    tq = K.TickQP(np.empty((n, n)), np.empty(n), np.empty((6, n)), q.A1, q.A2, q.alpha,
                  q.pose_rate_ref, q.B, q.b, box_rows(q.B), q.L1, q.L2)
    Gm = np.empty((12, 12))
    K.network_matrices_into(tq, K.NetworkConstants(W1, W2, MV, Gm22), Gm, np.empty(6 * nf))
    return tq, Gm


def _check_symmetric(M: np.ndarray) -> None:
    # the kernels read M by rows for its columns (eq 40's M = Z Zᵀ is symmetric)
    if not np.array_equal(M, M.T):
        raise ValueError("M: expected the symmetric matrix of eq (40)")


def network_derivative_arrays(
    x: np.ndarray, M: np.ndarray, c: np.ndarray, n_free: int, eps: float
) -> np.ndarray:
    """``ẋ`` of eq (33a-c) / (43): ``(−x + P_Ω(x − Mx − c)) / ε``; ``n_free = 6 + m``;
    ``M`` symmetric (eq 40)."""
    _check_symmetric(M)
    return _derivative(x, M, c, n_free, eps)


def _derivative(x: np.ndarray, M: np.ndarray, c: np.ndarray, n_free: int,
                eps: float) -> np.ndarray:
    out = np.empty_like(x)
    K.network_derivative_into(x, M, c, n_free, eps, out)
    return out


def network_euler_arrays(
    x: np.ndarray, M: np.ndarray, c: np.ndarray, n_free: int, s: float, n_steps: int
) -> np.ndarray:
    """``n_steps`` forward-Euler steps of eq (44) with step ``s`` in ``φ = t/ε`` (``M``
    symmetric, as eq 40 builds it)."""
    _check_symmetric(M)
    return _euler(x, M, c, n_free, s, n_steps)


def _euler(x: np.ndarray, M: np.ndarray, c: np.ndarray, n_free: int, s: float,
           n_steps: int) -> np.ndarray:
    x = np.array(x, dtype=np.float64)
    K.euler_steps_into(x, M, c, n_free, s, n_steps, np.empty_like(x))
    return x


def network_output_arrays(
    x: np.ndarray, G: np.ndarray, A1: np.ndarray, pose_rate_ref: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``(π̇, τ)``: eq (26) (plus ``π̇_r``, note 9) and eq (33d)."""
    pr, tau = np.empty(6), np.empty(6)
    pref = np.zeros(6) if pose_rate_ref is None else np.ascontiguousarray(pose_rate_ref)
    K.network_output_into(x, G, A1, pref, pr, tau)
    return pr, tau


def polish_arrays(x: np.ndarray, M: np.ndarray, c: np.ndarray, n_free: int) -> np.ndarray:
    """The rest point of eq (43) that keeps the clamping pattern of ``x`` (note 7;
    :func:`~stewart_dnn._kernels.polish_into`); ``M`` symmetric (eq 40)."""
    _check_symmetric(M)
    out = np.empty_like(x)
    n = out.shape[0]
    K.polish_into(np.asarray(x, dtype=np.float64), M, c, n_free, out, np.empty(n, dtype=bool),
                  np.empty(K.solve_unclamped_work(n)))
    return out


# ---------------------------------------------------------------------- object API
class DualNeuralNetwork:
    """The network of eq (33) for one :class:`RedundancyQP`.

    ``eps`` is the paper's scaling factor ``ε`` (s). The state is the flat vector
    ``[λ1, λ2, μ]`` of length ``6 + m + k``.
    """

    def __init__(self, qp: RedundancyQP, eps: float = 0.01) -> None:
        if not isinstance(qp, RedundancyQP):
            raise ValueError(f"qp: expected a RedundancyQP, got {type(qp).__name__}")
        if not (np.isfinite(eps) and eps > 0):
            raise ValueError(f"eps: expected a positive number, got {eps}")
        self.qp = qp
        self.eps = float(eps)
        self.n_free = 6 + qp.m
        self.size = self.n_free + qp.k
        self._W1, self._W2 = inverse_factor(qp.L1), inverse_factor(qp.L2)
        # writable contiguous copies: the compiled kernels see one array type (compiled once)
        self._q = K.QPArrays(*(np.array(v, dtype=np.float64) for v in
                               (qp.A1, qp.A2, qp.alpha, qp.pose_rate_ref, qp.B.reshape(-1, 6),
                                qp.b, qp.L1, qp.L2)))
        self._tq, Gm = _tick_qp(self._q, self._W1, self._W2)
        self.M, self.c, self.G = self._tq.M, self._tq.c, self._tq.G
        self.step = K.euler_step_size(self.M, Gm, 0.0)[0]

    # -- eq (40), (45)
    def F(self, state: np.ndarray) -> np.ndarray:
        """``F(x)`` of eq (40)."""
        return self.M @ self._state(state) + self.c

    def lyapunov(self, state: np.ndarray) -> float:
        """``f(x) = ½xᵀMx + cᵀx`` with ``∇f = F``: non-increasing along the network (Theorem 2)."""
        x = self._state(state)
        return float(0.5 * x @ self.M @ x + self.c @ x)

    def _state(self, state: np.ndarray | None) -> np.ndarray:
        if state is None:
            return np.zeros(self.size)
        x = np.array(state, dtype=np.float64).reshape(-1)
        if x.shape != (self.size,):
            raise ValueError(f"state: expected {self.size} values [λ1, λ2, μ], got {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError("state: contains NaN or infinite entries")
        return x

    def split(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(λ1, λ2, μ)`` views of a state."""
        x = self._state(state)
        return x[:6], x[6:self.n_free], x[self.n_free:]

    def derivative(self, state: np.ndarray) -> np.ndarray:
        """``ẋ`` of eq (33a-c) (units 1/s)."""
        return _derivative(self._state(state), self.M, self.c, self.n_free, self.eps)

    def output(self, state: np.ndarray) -> np.ndarray:
        """``τ`` of eq (33d)."""
        return network_output_arrays(self._state(state), self.G, self.qp.A1,
                                     self.qp.pose_rate_ref)[1]

    def pose_rate(self, state: np.ndarray) -> np.ndarray:
        """``π̇`` of eq (26) (plus ``π̇_r``, note 9)."""
        return self.G @ self._state(state) + self.qp.pose_rate_ref

    def integrate(self, state: np.ndarray | None, duration: float,
                  return_path: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Advance the network by ``duration`` seconds of network time.

        Forward Euler with step ``h = ε s`` (the last step shortened to land on
        ``duration``). With ``return_path`` also returns the state after every step.
        """
        x = self._state(state)
        if not (np.isfinite(duration) and duration >= 0):
            raise ValueError(f"duration: expected a non-negative number, got {duration}")
        h = self.eps * self.step
        n_full = int(np.floor(duration / h))
        rest = duration - n_full * h
        if not return_path:
            x = _euler(x, self.M, self.c, self.n_free, self.step, n_full)
            if rest > 0:
                x = _euler(x, self.M, self.c, self.n_free, rest / self.eps, 1)
            return x
        path = [x]
        for _ in range(n_full):
            path.append(_euler(path[-1], self.M, self.c, self.n_free, self.step, 1))
        if rest > 0:
            path.append(_euler(path[-1], self.M, self.c, self.n_free, rest / self.eps, 1))
        return path[-1], np.array(path)

    def kkt(self, state: np.ndarray) -> np.ndarray:
        """The seven KKT residuals (eq 24) of the state's outputs."""
        x = self._state(state)
        out = np.empty(7)
        K.kkt_at_state(x, self._tq, 0.0, K.Answer(np.empty(6), np.empty(6), out))
        return out

    def equilibrium(
        self, state0: np.ndarray | None = None, tol: float = 1e-10, max_iter: int = 200_000,
        check_every: int = 10, polish: bool = True,
    ) -> tuple[np.ndarray, int, float]:
        """Run the network to rest: ``(state, iterations, kkt_residual)``.

        Stops when the max KKT residual of eq (24) is at most ``tol`` or after ``max_iter``
        Euler steps, whichever comes first (it never loops forever).

        The dynamics converge at the rate of the smallest eigenvalue of ``M`` restricted to
        the final active set, which can be 1e-5 of the largest or less (nearly degenerate
        active sets), i.e. millions of steps. With ``polish`` (default), whenever the network's
        clamping pattern (which ``μ`` the projection passes) has been the same for
        ``check_every`` steps, the rest point with that pattern is solved for directly
        (:func:`polish_arrays`) and accepted only if it meets ``tol``: it is then an
        equilibrium of eq (33), found early. Otherwise the dynamics go on unchanged.
        ``polish=False`` runs the pure dynamics.
        """
        if not (tol > 0):
            raise ValueError(f"tol: expected a positive number, got {tol}")
        x = self._state(state0)
        ans = K.Answer(np.empty(6), np.empty(6), np.empty(7))
        it, res = K.equilibrium_into(x, self._tq, self.n_free, self.step, float(tol),
                                     int(max_iter), int(check_every), bool(polish), ans)
        return x, int(it), float(res)

    def solution(self, state: np.ndarray, iterations: int, tol: float) -> Solution:
        """The :class:`Solution` of ``state``: ``"optimal"`` if its KKT residual is ``≤ tol``."""
        x = self._state(state)
        lam1, lam2, mu = self.split(x)
        pr, tau = network_output_arrays(x, self.G, self.qp.A1, self.qp.pose_rate_ref)
        kkt = self.kkt(x)
        status = "optimal" if float(np.max(kkt)) <= tol else "max_iter"
        return Solution.make(self.qp, tau, pr, lam1, lam2, mu, status, iterations,
                             "dnn").with_state(x.copy())


def solve_dnn(qp: RedundancyQP, eps: float = 0.01, state0: np.ndarray | None = None,
              tol: float = 1e-10, max_iter: int = 200_000, polish: bool = True,
              rho: float = RHO, detect_iter: int = DETECT_ITER) -> Solution:
    """Run the network of eq (33) to its equilibrium (Theorem 1: the QP optimum).

    If it has not met ``tol`` within ``detect_iter`` Euler steps, an LP decides whether the
    task is feasible at all: if so the network goes on (up to ``max_iter`` steps in all);
    if not, the relaxed problem (note 8: the task penalised by ``½ρ‖A2π̇ − α‖²``, the limits
    kept) is solved by the same network instead: status ``"relaxed"``, with its
    ``task_residual`` (``"inaccurate"`` when its KKT residual is above
    ``_kernels.RELAXED_TOL_FACTOR`` × ``tol``: solved only as well as round-off allows). ``rho = 0``
    runs the original network alone for ``max_iter`` steps.
    """
    if not (np.isfinite(rho) and rho >= 0):
        raise ValueError(f"rho: expected a non-negative number, got {rho!r}")
    if int(max_iter) < 1 or int(detect_iter) < 1:
        raise ValueError(f"max_iter, detect_iter: expected positive whole numbers, got "
                         f"{max_iter!r}, {detect_iter!r}")
    net = DualNeuralNetwork(qp, eps)
    x, it, res = net.equilibrium(state0, tol=tol, max_iter=min(max_iter, detect_iter) if rho
                                 else max_iter, polish=polish)
    if res <= tol or rho == 0:
        return net.solution(x, it, tol)
    from .exact import is_feasible  # an LP: exact, and affordable off the per-tick path

    if is_feasible(qp):
        x, it2, _ = net.equilibrium(x, tol=tol, max_iter=max_iter - it, polish=polish)
        return net.solution(x, it + it2, tol)
    lmax = K.max_eigenvalue(net.M, np.empty_like(net.M), 0.0)
    x_rel = np.zeros(net.size)
    pr, tau, kkt = np.empty(6), np.empty(6), np.empty(7)
    it2, res, rtol = K.relaxed_equilibrium_into(x_rel, net._tq._replace(M=net.M.copy()), lmax,
                                                float(rho), float(tol), int(max_iter - it), 10,
                                                bool(polish), K.Answer(pr, tau, kkt))
    status = "relaxed" if res <= rtol else "max_iter"
    if status == "relaxed" and res > K.RELAXED_TOL_FACTOR * float(tol):
        status = "inaccurate"  # solved only within round-off's allowance (docs/robustness.md)
    lam1, lam2, mu = net.split(x_rel)
    return Solution.make(qp, tau, pr, lam1, lam2, mu, status, it + it2, "dnn",
                         rho=rho).with_state(x_rel)
