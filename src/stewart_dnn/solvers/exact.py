"""Exact solution of eq (23) with qpsolvers (daqp by default)."""

from __future__ import annotations

import warnings

import numpy as np

from ..qp import RHO, RedundancyQP, Solution

__all__ = ["solve_exact", "is_feasible", "minimum_speed_bound"]

# daqp's default primal tolerance (1e-6) lets a constraint be violated by up to 1e-6 before
# it enters the active set, which would cap agreement with the network at ~1e-6; 1e-12 is
# far below the 1e-7 comparisons we make and well above round-off for O(1) data.
_DAQP_OPTIONS = {"primal_tol": 1e-12}


def is_feasible(qp: RedundancyQP) -> bool:
    """Whether some ``π̇`` meets ``A2 π̇ = α`` and ``B A1 π̇ ≤ b`` (an LP, HiGHS)."""
    if qp.k == 0:
        return True
    from scipy.optimize import linprog  # imported here: it is slow to import and rarely used

    res = linprog(np.zeros(6), A_ub=qp.B @ qp.A1, b_ub=qp.b, A_eq=qp.A2, b_eq=qp.alpha,
                  bounds=[(None, None)] * 6, method="highs")
    return res.status != 2


def minimum_speed_bound(qp: RedundancyQP) -> float:
    """The smallest ``η`` for which ``|τ_i| ≤ η`` admits the task ``A2 π̇ = α`` (an LP).

    ``min t`` over ``(π̇, t)`` s.t. ``−t ≤ A1 π̇ ≤ t``, ``A2 π̇ = α``; ``qp``'s own limits are
    ignored. A leg-speed bound below this makes the QP infeasible.
    """
    from scipy.optimize import linprog

    ones = np.ones((6, 1))
    A_ub = np.block([[qp.A1, -ones], [-qp.A1, -ones]])
    A_eq = np.hstack([qp.A2, np.zeros((qp.m, 1))])
    res = linprog(np.r_[np.zeros(6), 1.0], A_ub=A_ub, b_ub=np.zeros(12), A_eq=A_eq,
                  b_eq=qp.alpha, bounds=[(None, None)] * 7, method="highs")
    if res.status != 0:
        raise ValueError(f"minimum_speed_bound: the LP failed ({res.message})")
    return float(res.fun)


def daqp_arrays(A1: np.ndarray, A2: np.ndarray, alpha: np.ndarray, B: np.ndarray,
                b: np.ndarray, L1: np.ndarray, L2: np.ndarray,
                pose_rate_ref: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    """eq (23) over ``z = (π̇, τ)`` in daqp's form ``(H, f, A, bupper, blower, sense)``.

    ``H = diag(Λ1, Λ2)``, ``f = [−Λ1 π̇_r; 0]`` (zero without a preferred rate, note 9);
    rows ``[0, B] z ≤ b`` first, then the equalities
    ``[A1, −I] z = 0``, ``[A2, 0] z = α`` (sense 5), as qpsolvers lays them out.
    """
    m, k = A2.shape[0], B.shape[0]
    H = np.zeros((12, 12))
    H[:6, :6] = L1
    H[6:, 6:] = L2
    A = np.zeros((k + 6 + m, 12))
    A[:k, 6:] = B
    A[k:k + 6, :6] = A1
    A[k:k + 6, 6:] = -np.eye(6)
    A[k + 6:, :6] = A2
    bupper = np.zeros(k + 6 + m)
    bupper[:k] = b
    bupper[k + 6:] = alpha
    blower = np.full(k + 6 + m, -1e30)
    sense = np.zeros(k + 6 + m, dtype=np.intc)
    sense[k:] = 5
    f = np.zeros(12)
    if pose_rate_ref is not None:
        f[:6] = -np.asarray(L1) @ pose_rate_ref
    return H, f, A, bupper, blower, sense


def _solve_daqp(qp: RedundancyQP, **options) -> tuple[np.ndarray, np.ndarray] | None:
    """daqp's ``(x, λ)`` for eq (23), or ``None`` when it finds no solution."""
    import daqp

    H, f, A, bu, bl, sense = daqp_arrays(qp.A1, qp.A2, qp.alpha, qp.B, qp.b, qp.L1, qp.L2,
                                         qp.pose_rate_ref)
    x, _, exitflag, info = daqp.solve(H, f, A, bu, bl, sense, **{**_DAQP_OPTIONS, **options})
    if exitflag <= 0:
        return None
    return np.asarray(x), np.asarray(info["lam"])


def _solve_daqp_relaxed(qp: RedundancyQP, rho: float, **options
                        ) -> tuple[np.ndarray, np.ndarray] | None:
    """The relaxed QP (note 8) over ``z = (π̇, τ, s)``: eq (23a) + ``½ρ‖s‖²`` with the task
    ``A2 π̇ + s = α`` and the limits; feasible whenever ``τ = 0`` meets the limits."""
    import daqp

    m, k = qp.m, qp.k
    H0, f0, A0, bu0, bl0, sense0 = daqp_arrays(qp.A1, qp.A2, qp.alpha, qp.B, qp.b, qp.L1,
                                               qp.L2, qp.pose_rate_ref)
    H = np.zeros((12 + m, 12 + m))
    H[:12, :12] = H0
    H[12:, 12:] = rho * np.eye(m)
    A = np.zeros((A0.shape[0], 12 + m))
    A[:, :12] = A0
    A[k + 6:, 12:] = np.eye(m)
    x, _, exitflag, info = daqp.solve(H, np.r_[f0, np.zeros(m)], A, bu0, bl0, sense0,
                                      **{**_DAQP_OPTIONS, **options})
    if exitflag <= 0:
        return None
    return np.asarray(x), np.asarray(info["lam"])


def solve_exact(qp: RedundancyQP, solver: str = "daqp", rho: float = RHO,
                **options) -> Solution:
    """Solve eq (23) over ``(π̇, τ)``: daqp called directly (default), or any installed
    qpsolvers backend ``solver``.

    With daqp and ``rho > 0``, an infeasible task gives the relaxed problem's optimum (note
    8: the task penalised by ``½ρ‖A2π̇ − α‖²``, the limits kept), status ``"relaxed"``;
    ``rho = 0`` reports ``"infeasible"`` (with an LP certificate) and ``τ = 0``.
    """
    if not (np.isfinite(rho) and rho >= 0):
        raise ValueError(f"rho: expected a non-negative number, got {rho!r}")
    k = qp.k
    if solver == "daqp":
        found = _solve_daqp(qp, **options)
        if found is None:
            if rho > 0 and not is_feasible(qp):
                relaxed = _solve_daqp_relaxed(qp, rho, **options)
                if relaxed is not None:
                    xr, lr = relaxed
                    y = lr[k:]
                    return Solution.make(qp, xr[6:12], xr[:6], -y[:6], -y[6:], lr[:k],
                                         "relaxed", 0, f"exact:{solver}", rho=rho)
            return _no_solution(qp, solver)
        x, lam = found
        return _optimal(qp, x, lam[k:], lam[:k], solver)
    import qpsolvers

    if solver not in qpsolvers.available_solvers:
        raise ValueError(
            f"solver: {solver!r} is not an installed qpsolvers backend "
            f"(available: {', '.join(qpsolvers.available_solvers)})"
        )
    with warnings.catch_warnings():
        # Sparse backends convert our 12×12 dense matrices; at this size that costs
        # nothing.
        warnings.filterwarnings("ignore", message="Converted matrix")
        sol = qpsolvers.solve_problem(qp.to_qpsolvers(), solver=solver, **options)
    if not sol.found or sol.x is None:
        return _no_solution(qp, solver)
    y = np.asarray(sol.y) if sol.y is not None else np.zeros(6 + qp.m)
    z = np.asarray(sol.z) if (k and sol.z is not None) else np.zeros(k)
    return _optimal(qp, np.asarray(sol.x), y, z, solver)


def _no_solution(qp: RedundancyQP, solver: str) -> Solution:
    """``τ = 0``, status ``"infeasible"`` (an LP says so) or ``"failed"``."""
    status = "infeasible" if not is_feasible(qp) else "failed"
    zero = np.zeros(6)
    return Solution.make(qp, zero, zero, zero, np.zeros(qp.m), np.zeros(qp.k), status, 0,
                         f"exact:{solver}")


def _optimal(qp: RedundancyQP, x: np.ndarray, y: np.ndarray, z: np.ndarray,
             solver: str) -> Solution:
    """The solution from the primal ``x = (π̇, τ)``, equality duals ``y`` and inequality
    duals ``z`` (the paper's ``λ1 = −y[:6]``, ``λ2 = −y[6:]``, ``μ = z``)."""
    mu = z if qp.k else np.zeros(qp.k)
    return Solution.make(qp, x[6:], x[:6], -y[:6], -y[6:], mu, "optimal", 0, f"exact:{solver}")
