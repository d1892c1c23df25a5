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

The kernels below are plain functions of arrays for later compilation.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from ..qp import RedundancyQP, Solution, kkt_residuals_kernel

__all__ = [
    "DualNeuralNetwork",
    "network_matrices",
    "network_derivative_kernel",
    "network_euler_kernel",
    "network_output_kernel",
]


# ---------------------------------------------------------------------- kernels
def network_matrices(
    A1: np.ndarray, A2: np.ndarray, alpha: np.ndarray, B: np.ndarray, b: np.ndarray,
    L1: np.ndarray, L2: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(M, c, G)`` of eq (40)/(45); ``G = Λ1⁻¹ Uᵀ`` maps the state to ``π̇`` (eq 26).

    Uses Cholesky solves, never an explicit inverse.
    """
    m, k = A2.shape[0], B.shape[0]
    n = 6 + m + k
    U = np.zeros((n, 6))
    U[:6] = A1
    U[6:6 + m] = A2
    V = np.zeros((n, 6))
    V[:6] = np.eye(6)
    V[6 + m:] = B
    c1 = cho_factor(L1)
    c2 = cho_factor(L2)
    G = cho_solve(c1, U.T)  # Λ1⁻¹ Uᵀ, (6, n)
    M = U @ G + V @ cho_solve(c2, V.T)
    M = 0.5 * (M + M.T)  # exact symmetry (eq 45) despite round-off
    c = np.zeros(n)
    c[6:6 + m] = -alpha
    c[6 + m:] = b
    return M, c, G


def network_derivative_kernel(
    x: np.ndarray, M: np.ndarray, c: np.ndarray, n_free: int, eps: float
) -> np.ndarray:
    """``ẋ`` of eq (33a-c) / (43): ``(−x + P_Ω(x − Mx − c)) / ε``; ``n_free = 6 + m``."""
    y = x - (M @ x + c)
    y[n_free:] = np.maximum(y[n_free:], 0.0)
    return (y - x) / eps


def network_euler_kernel(
    x: np.ndarray, M: np.ndarray, c: np.ndarray, n_free: int, s: float, n_steps: int
) -> np.ndarray:
    """``n_steps`` forward-Euler steps of eq (44) with step ``s`` in ``φ = t/ε``."""
    x = x.copy()
    for _ in range(n_steps):
        y = x - (M @ x + c)
        y[n_free:] = np.maximum(y[n_free:], 0.0)
        x += s * (y - x)
    return x


def network_output_kernel(
    x: np.ndarray, G: np.ndarray, A1: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(π̇, τ)``: eq (26) and eq (33d)."""
    pose_rate = G @ x
    return pose_rate, A1 @ pose_rate


def polish_kernel(x: np.ndarray, M: np.ndarray, c: np.ndarray, n_free: int) -> np.ndarray:
    """The rest point of eq (43) that keeps the current clamping pattern of ``x``.

    With ``S`` = the free block plus the ``μ`` entries the projection does not clamp
    (``(x − F(x))_i > 0``), a rest point with that pattern has ``x_S`` solving
    ``M_SS x_S = −c_S`` and ``x_i = 0`` elsewhere (eq 34-36). Least squares, because
    redundant limits (e.g. ``μ⁺``, ``μ⁻`` of one leg) can make ``M_SS`` singular.
    """
    y = x - (M @ x + c)
    S = np.concatenate((np.arange(n_free), n_free + np.flatnonzero(y[n_free:] > 0.0)))
    out = np.zeros_like(x)
    out[S] = np.linalg.lstsq(M[np.ix_(S, S)], -c[S], rcond=None)[0]
    # Keep the state in Ω (eq 41); a μ that comes out negative fails the KKT check anyway.
    out[n_free:] = np.maximum(out[n_free:], 0.0)
    return out


def euler_step_size(M: np.ndarray) -> float:
    """``s = min(1, 1/λ_max(M))`` (see the module docstring for why)."""
    lmax = float(np.linalg.eigvalsh(M)[-1])
    return min(1.0, 1.0 / lmax)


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
        self.M, self.c, self.G = network_matrices(
            qp.A1, qp.A2, qp.alpha, qp.B, qp.b, qp.L1, qp.L2
        )
        self.n_free = 6 + qp.m
        self.size = self.n_free + qp.k
        self.step = euler_step_size(self.M)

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
        return network_derivative_kernel(self._state(state), self.M, self.c, self.n_free, self.eps)

    def output(self, state: np.ndarray) -> np.ndarray:
        """``τ`` of eq (33d)."""
        return network_output_kernel(self._state(state), self.G, self.qp.A1)[1]

    def pose_rate(self, state: np.ndarray) -> np.ndarray:
        """``π̇`` of eq (26)."""
        return self.G @ self._state(state)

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
            x = network_euler_kernel(x, self.M, self.c, self.n_free, self.step, n_full)
            if rest > 0:
                x = network_euler_kernel(x, self.M, self.c, self.n_free, rest / self.eps, 1)
            return x
        path = [x]
        for _ in range(n_full):
            path.append(network_euler_kernel(path[-1], self.M, self.c, self.n_free, self.step, 1))
        if rest > 0:
            path.append(network_euler_kernel(path[-1], self.M, self.c, self.n_free,
                                             rest / self.eps, 1))
        return path[-1], np.array(path)

    def kkt(self, state: np.ndarray) -> np.ndarray:
        """The seven KKT residuals (eq 24) of the state's outputs."""
        x = self._state(state)
        pr, tau = network_output_kernel(x, self.G, self.qp.A1)
        q = self.qp
        return kkt_residuals_kernel(q.A1, q.A2, q.alpha, q.B, q.b, q.L1, q.L2, pr, tau,
                                    x[:6], x[6:self.n_free], x[self.n_free:])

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
        (:func:`polish_kernel`) and accepted only if it meets ``tol``: it is then an
        equilibrium of eq (33), found early. Otherwise the dynamics go on unchanged.
        ``polish=False`` runs the pure dynamics.
        """
        if not (tol > 0):
            raise ValueError(f"tol: expected a positive number, got {tol}")
        x = self._state(state0)
        it = 0
        res = float(np.max(self.kkt(x)))
        last_pattern = tried = None
        while res > tol and it < max_iter:
            if polish:
                pattern = (x - self.F(x))[self.n_free:] > 0.0
                key = pattern.tobytes()
                if key == last_pattern and key != tried:
                    tried = key
                    xp = polish_kernel(x, self.M, self.c, self.n_free)
                    rp = float(np.max(self.kkt(xp)))
                    if rp <= tol:
                        return xp, it, rp
                last_pattern = key
            n = min(check_every, max_iter - it)
            x = network_euler_kernel(x, self.M, self.c, self.n_free, self.step, n)
            it += n
            res = float(np.max(self.kkt(x)))
        return x, it, res

    def solution(self, state: np.ndarray, iterations: int, tol: float) -> Solution:
        x = self._state(state)
        lam1, lam2, mu = self.split(x)
        pr, tau = network_output_kernel(x, self.G, self.qp.A1)
        sol = Solution.make(self.qp, tau, pr, lam1, lam2, mu, "optimal", iterations, "dnn",
                            state=x.copy())
        if sol.kkt_residual > tol:
            object.__setattr__(sol, "status", "max_iter")
        return sol


def solve_dnn(qp: RedundancyQP, eps: float = 0.01, state0: np.ndarray | None = None,
              tol: float = 1e-10, max_iter: int = 200_000, polish: bool = True) -> Solution:
    """Run the network of eq (33) to its equilibrium (Theorem 1: the QP optimum)."""
    net = DualNeuralNetwork(qp, eps)
    x, it, _ = net.equilibrium(state0, tol=tol, max_iter=max_iter, polish=polish)
    return net.solution(x, it, tol)
