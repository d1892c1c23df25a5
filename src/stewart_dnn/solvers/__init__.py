"""Solvers for :class:`~stewart_dnn.qp.RedundancyQP`: the network, an exact QP, the baseline.

``solve(qp, method)`` is the one entry point: it looks ``method`` up in a registry of
:class:`SolverEntry` (a function and the schema of its options), checks the options and
calls the function; every method returns a :class:`~stewart_dnn.qp.Solution` whose KKT
residuals are computed against the QP. A new solver is one :func:`register_solver` call
(``docs/extending.md``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from .. import _kernels as K
from .._validate import as_int, check_option
from ..qp import RedundancyQP, Solution
from .dnn import DualNeuralNetwork, solve_dnn
from .exact import is_feasible, minimum_speed_bound, solve_exact
from .neural import (
    NETWORKS,
    default_options,
    solve_kennedy_chua,
    solve_lvi,
    solve_penalty,
    solve_sdnn,
)
from .pinv import solve_pinv

__all__ = ["solve", "METHODS", "OPTION_KINDS", "SolverEntry", "register_solver", "solver_entry",
           "DualNeuralNetwork", "solve_dnn", "solve_exact", "solve_pinv", "is_feasible",
           "minimum_speed_bound", "solve_penalty", "solve_kennedy_chua", "solve_lvi",
           "solve_sdnn", "NEURAL"]


# Options of each method and what each must be: checked before any work, so a wrong one is
# a ValueError naming it, never a TypeError from deep inside.
_MAX_STEPS = 10_000_000
_MAX_OPTION = 1e15  # larger tolerances or ρ are typos, and overflow products
_DNN = {"eps": "pos", "state0": "state", "tol": "pos", "max_iter": "steps", "polish": "bool",
        "rho": "nonneg", "detect_iter": "steps"}
_NEURAL = {"state0": "state", "tol": "pos", "max_iter": "steps"}
_PENALTY = {**_NEURAL, "sigma": "pos"}
_EXACT = {"solver": "str", "rho": "nonneg", "primal_tol": "pos", "dual_tol": "pos",
          "iter_limit": "steps", "zero_tol": "pos", "eps_prox": "nonneg", "eta_prox": "pos"}


def _check_options(method: str, options: dict, allowed: Mapping[str, str]) -> None:
    for key, value in options.items():
        kind = allowed.get(key)
        if kind is None:
            raise ValueError(f"{key}: not an option of {method!r} "
                             f"(allowed: {', '.join(sorted(allowed))})")
        if kind == "steps":
            as_int(value, key, lo=1, hi=_MAX_STEPS)
        elif kind != "state":  # state0 is checked by the network, with its shape
            check_option(value, kind, key, max_abs=_MAX_OPTION)


#: What an option of a solver's schema may be: ``"pos"`` (a finite number > 0), ``"nonneg"``
#: (≥ 0), ``"steps"`` (a whole number 1..10⁷), ``"bool"``, ``"str"``, ``"state"`` (any value,
#: checked by the solver itself).
OPTION_KINDS = ("pos", "nonneg", "steps", "bool", "str", "state")

# A schema: option name -> kind; or a function of the given options that returns the schema
# that applies to them (None: pass them unchecked, e.g. another qpsolvers backend's own).
Schema = Mapping[str, str] | Callable[[dict], Mapping[str, str] | None]


def _no_options(settings: Any) -> dict:
    return {}


@dataclass(frozen=True)
class SolverEntry:
    """One solver of the registry: ``fn(qp, **options) -> Solution`` and its ``options``
    schema (see :func:`register_solver`).

    How a :class:`~stewart_dnn.controller.Controller` ticks it: ``kernel``, the compiled
    tick's network (``_kernels.SOLVER_*``; None: ``fn`` is called from Python every tick),
    warm-started from a state of ``state_size(m, k)`` entries, its ``defaults`` (options
    the kernel reads when not given, e.g. a penalty network's σ); ``controller_options``,
    the options ``fn`` takes from the controller's settings (a
    :class:`~stewart_dnn.controller.ControllerOptions`), e.g. the exact solver's backend.
    """

    name: str
    fn: Callable[..., Solution]
    options: Schema
    kernel: int | None = None
    state_size: Callable[[int, int], int] | None = None
    defaults: Mapping[str, Any] = field(default_factory=dict)
    controller_options: Callable[[Any], dict] = _no_options

    def check(self, options: dict) -> None:
        """Check ``options`` against the schema (``ValueError`` naming the first bad one)."""
        schema = self.options(options) if callable(self.options) else self.options
        if schema is None:
            return
        if not schema and options:
            raise ValueError(f"{self.name} takes no options, got {sorted(options)}")
        _check_options(self.name, options, schema)


_SOLVERS: dict[str, SolverEntry] = {}


class _Names(Sequence):
    """The registered method names, in registration order, always current (a read-only view
    of the registry, so that ``solver in METHODS`` sees solvers registered later)."""

    def __getitem__(self, i):
        return tuple(_SOLVERS)[i]

    def __len__(self) -> int:
        return len(_SOLVERS)

    def __iter__(self) -> Iterator[str]:
        return iter(tuple(_SOLVERS))

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in _SOLVERS

    def __repr__(self) -> str:
        return repr(tuple(_SOLVERS))


#: The names of the registered solvers (``("dnn", "exact", "pinv")`` and any registered since).
METHODS = _Names()


def register_solver(name: str, fn: Callable[..., Solution], options: Schema | None = None, *,
                    replace: bool = False) -> SolverEntry:
    """Make ``solve(qp, name, **options)`` call ``fn(qp, **options)``.

    ``fn`` takes a :class:`~stewart_dnn.qp.RedundancyQP` and keyword options and returns a
    :class:`~stewart_dnn.qp.Solution` (build it with :meth:`Solution.make`, so its KKT
    residuals are computed against the QP). ``options`` maps each option's name to one of
    :data:`OPTION_KINDS`; they are checked before ``fn`` is called, and any other name is a
    ``ValueError``. ``None`` (default) means the solver takes no options; a function of the
    given options may return the schema that applies to them (or ``None``: unchecked).
    ``replace=True`` replaces a solver of that name.
    """
    if not (isinstance(name, str) and name.isidentifier()):
        raise ValueError(f"name: expected a solver name such as 'my_solver', got {name!r}")
    if name in _SOLVERS and not replace:
        raise ValueError(f"name: a solver {name!r} is registered already (replace=True "
                         "replaces it)")
    if not callable(fn):
        raise ValueError(f"fn: expected a function fn(qp, **options), got {type(fn).__name__}")
    schema: Schema = {} if options is None else options
    if not callable(schema):
        if not isinstance(schema, Mapping):
            raise ValueError(f"options: expected a mapping of option name to kind, got "
                             f"{type(schema).__name__}")
        for key, kind in schema.items():
            if kind not in OPTION_KINDS:
                raise ValueError(f"options: {key!r} has kind {kind!r}; expected one of "
                                 f"{', '.join(OPTION_KINDS)}")
        schema = dict(schema)
    entry = SolverEntry(name, fn, schema)
    _SOLVERS[name] = entry
    return entry


def solver_entry(method: str) -> SolverEntry:
    """The registry entry of ``method`` (``ValueError`` listing the registered ones)."""
    entry = _SOLVERS.get(method) if isinstance(method, str) else None
    if entry is None:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    return entry


def solve(qp: RedundancyQP, method: str = "dnn", **options) -> Solution:
    """Solve eq (23) with the registered solver ``method``.

    ``method="dnn"``: the network of eq (33) run to rest (options ``eps``, ``state0``,
    ``tol``, ``max_iter``, ``polish``, and ``rho``, ``detect_iter`` for infeasible tasks:
    note 8); ``"exact"``: daqp (options ``rho``, daqp's ``primal_tol`` ...), or another
    qpsolvers backend by ``solver``; ``"pinv"``: the limit-free weighted minimum-norm
    baseline; any name given to :func:`register_solver`. Options are checked first
    (``ValueError`` naming the option).
    """
    if not isinstance(qp, RedundancyQP):
        raise ValueError(f"qp: expected a RedundancyQP, got {type(qp).__name__}")
    entry = solver_entry(method)
    entry.check(options)
    return entry.fn(qp, **options)


def _exact_options(options: dict) -> Mapping[str, str] | None:
    # daqp's options are known; another qpsolvers backend checks its own
    return _EXACT if options.get("solver", "daqp") == "daqp" else None


register_solver("dnn", solve_dnn, _DNN)
register_solver("exact", solve_exact, _exact_options)
register_solver("pinv", solve_pinv)
# The neural solvers the paper argues against (docs/neural-solvers.md): warm-started by
# the controller from its last state, like the network.
register_solver("penalty", solve_penalty, _PENALTY)
register_solver("kennedy_chua", solve_kennedy_chua, _PENALTY)
register_solver("lvi", solve_lvi, _NEURAL)
register_solver("sdnn", solve_sdnn, _NEURAL)
#: The registered networks other than eq (33): each takes ``state0``, ``tol``, ``max_iter``.
NEURAL = ("penalty", "kennedy_chua", "lvi", "sdnn")

# How the controller ticks the built-in solvers: the networks in its compiled tick, warm
# from their last state; the exact QP with the controller's backend and ρ.
_SOLVERS["dnn"] = replace(_SOLVERS["dnn"], kernel=K.SOLVER_DNN)
for _name, _kind in zip(NEURAL, (K.SOLVER_PENALTY, K.SOLVER_KENNEDY_CHUA, K.SOLVER_LVI,
                                 K.SOLVER_SDNN), strict=True):
    _SOLVERS[_name] = replace(_SOLVERS[_name], kernel=_kind, state_size=NETWORKS[_name].size,
                              defaults=default_options(_name))
_SOLVERS["exact"] = replace(_SOLVERS["exact"], controller_options=lambda o: {
    "solver": o.exact_solver, "rho": o.safety.rho})
