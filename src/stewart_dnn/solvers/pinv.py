"""The pseudo-inverse baseline: the weighted minimum-norm solution of the task alone.

It solves eq (23) without eq (23d): eliminating ``τ = A1 π̇`` leaves
``min ½ π̇ᵀ W π̇`` s.t. ``A2 π̇ = α`` with ``W = Λ1 + A1ᵀ Λ2 A1``, whose solution is the
weighted pseudo-inverse ``π̇ = W⁻¹A2ᵀ (A2 W⁻¹ A2ᵀ)⁻¹ α``. It is what the leg-speed bound is
added to improve upon (Table I); it violates ``Bτ ≤ b`` whenever the bound would be active.
"""

from __future__ import annotations

import numpy as np

from .. import _kernels as K
from ..errors import SolverError
from ..qp import RedundancyQP, Solution

__all__ = ["solve_pinv"]


def pinv_arrays(A1: np.ndarray, A2: np.ndarray, alpha: np.ndarray, L1: np.ndarray,
                L2: np.ndarray, pose_rate_ref: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(π̇, τ, λ1, λ2)`` of the limit-free problem, by two Cholesky solves
    (:func:`~stewart_dnn._kernels.pinv_into`; ``pose_rate_ref``: note 9)."""
    m = A2.shape[0]
    pr, tau, lam1, lam2 = np.empty(6), np.empty(6), np.empty(6), np.empty(m)
    pref = np.zeros(6) if pose_rate_ref is None else np.ascontiguousarray(pose_rate_ref)
    if not K.pinv_into(A1, A2, alpha, pref, L1, L2, pr, tau, lam1, lam2):
        raise SolverError("pinv: the weighted task matrix A2 W⁻¹ A2ᵀ is not positive definite")
    return pr, tau, lam1, lam2


def solve_pinv(qp: RedundancyQP) -> Solution:
    """Weighted minimum-norm task solution, ignoring the limits (status ``"unconstrained"``)."""
    pose_rate, tau, lam1, lam2 = pinv_arrays(qp.A1, qp.A2, qp.alpha, qp.L1, qp.L2,
                                             qp.pose_rate_ref)
    return Solution.make(qp, tau, pose_rate, lam1, lam2, np.zeros(qp.k), "unconstrained", 0,
                         "pinv")
