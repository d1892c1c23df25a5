"""Solvers for :class:`~stewart_dnn.qp.RedundancyQP`: the network, an exact QP, the baseline.

``solve(qp, method)`` is the one entry point; every method returns a
:class:`~stewart_dnn.qp.Solution` whose KKT residuals are computed against the QP.
"""

from __future__ import annotations

from ..qp import RedundancyQP, Solution
from .dnn import DualNeuralNetwork, solve_dnn
from .exact import is_feasible, minimum_speed_bound, solve_exact
from .pinv import solve_pinv

__all__ = ["solve", "METHODS", "DualNeuralNetwork", "solve_dnn", "solve_exact", "solve_pinv",
           "is_feasible", "minimum_speed_bound"]

METHODS = ("dnn", "exact", "pinv")


def solve(qp: RedundancyQP, method: str = "dnn", **options) -> Solution:
    """Solve eq (23).

    ``method="dnn"``: the network of eq (33) run to rest (options ``eps``, ``state0``,
    ``tol``, ``max_iter``); ``"exact"``: qpsolvers (option ``solver``, default ``"daqp"``,
    other options go to the backend); ``"pinv"``: the limit-free weighted minimum-norm
    baseline.
    """
    if not isinstance(qp, RedundancyQP):
        raise ValueError(f"qp: expected a RedundancyQP, got {type(qp).__name__}")
    if method == "dnn":
        return solve_dnn(qp, **options)
    if method == "exact":
        return solve_exact(qp, **options)
    if method == "pinv":
        if options:
            raise ValueError(f"pinv takes no options, got {sorted(options)}")
        return solve_pinv(qp)
    raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
