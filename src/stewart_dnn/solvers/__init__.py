"""Solvers for :class:`~stewart_dnn.qp.RedundancyQP`: the network, an exact QP, the baseline.

``solve(qp, method)`` is the one entry point; every method returns a
:class:`~stewart_dnn.qp.Solution` whose KKT residuals are computed against the QP.
"""

from __future__ import annotations

import numpy as np

from ..qp import RedundancyQP, Solution
from .dnn import DualNeuralNetwork, solve_dnn
from .exact import is_feasible, minimum_speed_bound, solve_exact
from .pinv import solve_pinv

__all__ = ["solve", "METHODS", "DualNeuralNetwork", "solve_dnn", "solve_exact", "solve_pinv",
           "is_feasible", "minimum_speed_bound"]

METHODS = ("dnn", "exact", "pinv")


# Options of each method and what each must be: checked before any work, so a wrong one is
# a ValueError naming it, never a TypeError from deep inside.
_MAX_STEPS = 10_000_000
_DNN = {"eps": "pos", "state0": "state", "tol": "pos", "max_iter": "steps", "polish": "bool",
        "rho": "nonneg", "detect_iter": "steps"}
_EXACT = {"solver": "str", "rho": "nonneg", "primal_tol": "pos", "dual_tol": "pos",
          "iter_limit": "steps", "zero_tol": "pos", "eps_prox": "nonneg", "eta_prox": "pos"}


def _check_options(method: str, options: dict, allowed: dict) -> None:
    for key, value in options.items():
        kind = allowed.get(key)
        if kind is None:
            raise ValueError(f"{key}: not an option of {method!r} "
                             f"(allowed: {', '.join(sorted(allowed))})")
        if kind == "state" or (kind == "str" and isinstance(value, str)):
            continue
        if kind == "str":
            raise ValueError(f"{key}: expected a string, got {type(value).__name__}")
        if kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise ValueError(f"{key}: expected True or False, got {value!r}")
            continue
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
            raise ValueError(f"{key}: expected a number, got {type(value).__name__} {value!r}")
        if kind == "steps":
            if not (isinstance(value, (int, np.integer)) and 1 <= value <= _MAX_STEPS):
                raise ValueError(f"{key}: expected a whole number 1..{_MAX_STEPS}, got {value!r}")
            continue
        v = float(value)
        if not np.isfinite(v) or v < 0 or (kind == "pos" and v == 0) or abs(v) > 1e15:
            what = "positive" if kind == "pos" else "non-negative"
            raise ValueError(f"{key}: expected a finite {what} number, got {value!r}")


def solve(qp: RedundancyQP, method: str = "dnn", **options) -> Solution:
    """Solve eq (23).

    ``method="dnn"``: the network of eq (33) run to rest (options ``eps``, ``state0``,
    ``tol``, ``max_iter``, ``polish``, and ``rho``, ``detect_iter`` for infeasible tasks:
    note 8); ``"exact"``: daqp (options ``rho``, daqp's ``primal_tol`` ...), or another
    qpsolvers backend by ``solver``; ``"pinv"``: the limit-free weighted minimum-norm
    baseline. Options are checked first (``ValueError`` naming the option).
    """
    if not isinstance(qp, RedundancyQP):
        raise ValueError(f"qp: expected a RedundancyQP, got {type(qp).__name__}")
    if method == "dnn":
        _check_options(method, options, _DNN)
        return solve_dnn(qp, **options)
    if method == "exact":
        if options.get("solver", "daqp") == "daqp":
            _check_options(method, options, _EXACT)
        return solve_exact(qp, **options)
    if method == "pinv":
        if options:
            raise ValueError(f"pinv takes no options, got {sorted(options)}")
        return solve_pinv(qp)
    raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
