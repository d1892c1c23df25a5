"""The pseudo-inverse baseline: the weighted minimum-norm solution of the task alone.

It solves eq (23) without eq (23d): eliminating ``τ = A1 π̇`` leaves
``min ½ π̇ᵀ W π̇`` s.t. ``A2 π̇ = α`` with ``W = Λ1 + A1ᵀ Λ2 A1``, whose solution is the
weighted pseudo-inverse ``π̇ = W⁻¹A2ᵀ (A2 W⁻¹ A2ᵀ)⁻¹ α``. It is what the leg-speed bound is
added to improve upon (Table I); it violates ``Bτ ≤ b`` whenever the bound would be active.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from ..qp import RedundancyQP, Solution

__all__ = ["solve_pinv"]


def pinv_kernel(A1: np.ndarray, A2: np.ndarray, alpha: np.ndarray, L1: np.ndarray,
                L2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(π̇, τ, λ1, λ2)`` of the limit-free problem, by two Cholesky solves."""
    W = L1 + A1.T @ L2 @ A1
    cw = cho_factor(W)
    WinvA2t = cho_solve(cw, A2.T)
    lam2 = cho_solve(cho_factor(A2 @ WinvA2t), alpha)
    pose_rate = WinvA2t @ lam2
    tau = A1 @ pose_rate
    lam1 = -L2 @ tau  # (24b) with μ = 0
    return pose_rate, tau, lam1, lam2


def solve_pinv(qp: RedundancyQP) -> Solution:
    """Weighted minimum-norm task solution, ignoring the limits (status ``"unconstrained"``)."""
    pose_rate, tau, lam1, lam2 = pinv_kernel(qp.A1, qp.A2, qp.alpha, qp.L1, qp.L2)
    return Solution.make(qp, tau, pose_rate, lam1, lam2, np.zeros(qp.k), "unconstrained", 0,
                         "pinv")
