"""A controller's settings as records: frozen, validated once, at construction.

:class:`ControllerOptions` gathers them: the network's (:class:`NetworkOptions`), the
safety settings of infeasible and near-singular ticks (:class:`SafetyOptions`), the weights
of eq (23a) (:class:`Weights`) and the orientation hold of note 9
(:class:`OrientationHold`), with the exact solver used for the comparison.
:meth:`ControllerOptions.of` builds one from the flat names (``eps``, ``length_scale``,
``orientation_gain``, ...), as a scenario's ``[controller]`` table spells them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from ..qp import COND_THRESHOLD, RHO, spd_weight
from ..solvers.dnn import DETECT_ITER, PROBE_ITER

__all__ = ["NetworkOptions", "SafetyOptions", "Weights", "OrientationHold",
           "ControllerOptions"]


def _positive(value: float, key: str) -> float:
    if not (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, bool) and math.isfinite(value) and value > 0):
        raise ValueError(f"{key}: expected a positive number, got {value!r}")
    return float(value)


def _non_negative(value: float, key: str) -> float:
    if not (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, bool) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{key}: expected a non-negative number, got {value!r}")
    return float(value)


def _steps(value: int, key: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float)) \
            or not value >= 1 or value != int(value):
        raise ValueError(f"{key}: expected a positive whole number, got {value!r}")
    return int(value)


def _set(record: object, **values: object) -> None:
    for key, value in values.items():
        object.__setattr__(record, key, value)


@dataclass(frozen=True)
class NetworkOptions:
    """The network of eq (33) at each tick: ``ε`` (s), the KKT tolerance ``tol`` (in the
    geometry's ``length_unit`` per second, like every length tolerance: the solver stops at
    ``tol × geometry.length_unit``, 1e-9 m/s on a metre-sized rig), the Euler-step budget
    ``max_iter`` per tick, and ``polish`` (solve for the rest point once the clamping pattern
    settles, note 7; ``False``: the pure dynamics)."""

    eps: float = 0.01
    tol: float = 1e-9
    max_iter: int = 5000
    polish: bool = True

    def __post_init__(self) -> None:
        _set(self, eps=_positive(self.eps, "eps"), tol=_positive(self.tol, "tol"),
             max_iter=_steps(self.max_iter, "max_iter"), polish=bool(self.polish))


@dataclass(frozen=True)
class SafetyOptions:
    """Infeasible and near-singular ticks (note 8 of ``docs/paper-notes.md``): a tick whose
    QP the network has not solved within ``detect_iter`` Euler steps solves the relaxed QP
    (task penalised by ``½ρ‖A2π̇ − α‖²``) and reports ``"relaxed"``; while relaxed, each tick
    first tries the original QP for ``probe_iter`` steps; ``rho = 0`` turns the relaxation
    off. ``cond_threshold``: the Jacobian condition number above which a tick counts as
    near-singular (0: not computed)."""

    rho: float = RHO
    detect_iter: int = DETECT_ITER
    probe_iter: int = PROBE_ITER
    cond_threshold: float = COND_THRESHOLD

    def __post_init__(self) -> None:
        _set(self, rho=_non_negative(self.rho, "rho"),
             detect_iter=_steps(self.detect_iter, "detect_iter"),
             probe_iter=_steps(self.probe_iter, "probe_iter"),
             cond_threshold=_non_negative(self.cond_threshold, "cond_threshold"))


@dataclass(frozen=True, eq=False)
class Weights:
    """The weights of eq (23a): ``L1``, ``L2`` (6×6 symmetric positive definite; None: the
    paper's ``I``) and the characteristic length ``length_scale`` (m, or the rig's unit)
    that makes ``L1`` a weight on ``(v, L ω)``: the QP's Λ1 is
    :func:`~stewart_dnn.qp.length_scaled_weight` of ``L1``, the rotational block times
    ``L²``. None keeps ``L1`` as given (the paper's ``Λ1 = I`` weighs ω as the speed 1 m
    from the axis; a rig whose size is outside :data:`~stewart_dnn.qp.METRE_SCALE` then
    gets a warning). A natural choice is ``geometry.size``: the same rig and path in any
    unit then give the same answers."""

    L1: np.ndarray | None = None
    L2: np.ndarray | None = None
    length_scale: float | None = None

    def __post_init__(self) -> None:
        _set(self, L1=None if self.L1 is None else spd_weight(self.L1, "L1"),
             L2=None if self.L2 is None else spd_weight(self.L2, "L2"),
             length_scale=None if self.length_scale is None
             else _positive(self.length_scale, "length_scale"))


@dataclass(frozen=True, eq=False)
class OrientationHold:
    """Spend the spare degrees of freedom on holding the rotation (note 9 of
    ``docs/paper-notes.md``): the objective becomes ``½(π̇ − π̇_r)ᵀΛ1(π̇ − π̇_r) + ½τᵀΛ2τ``
    with the preferred rate ``π̇_r = [0, −k log(R R_refᵀ)]``, ``k = gain`` (1/s; 0, the
    default, is the paper's eq 23a) and ``R_ref = reference`` (a rotation matrix; None: the
    rotation measured at the first tick)."""

    gain: float = 0.0
    reference: np.ndarray | None = None

    def __post_init__(self) -> None:
        ref = self.reference
        if ref is not None:
            from ..pose import Pose  # validates it as a rotation

            ref = Pose(np.zeros(3), ref).rotation
        _set(self, gain=_non_negative(self.gain, "orientation_gain"), reference=ref)


# The flat names of ControllerOptions.of, by the record that holds each (and its own name).
_FLAT = {"eps": ("network", "eps"), "tol": ("network", "tol"),
         "max_iter": ("network", "max_iter"), "polish": ("network", "polish"),
         "rho": ("safety", "rho"), "detect_iter": ("safety", "detect_iter"),
         "probe_iter": ("safety", "probe_iter"), "cond_threshold": ("safety", "cond_threshold"),
         "L1": ("weights", "L1"), "L2": ("weights", "L2"),
         "length_scale": ("weights", "length_scale"),
         "orientation_gain": ("orientation", "gain"),
         "orientation_ref": ("orientation", "reference")}


@dataclass(frozen=True, eq=False)
class ControllerOptions:
    """Every setting of a :class:`~stewart_dnn.controller.Controller` beside its geometry,
    tasks, limits, solver, gain and offset: the records above, the ``exact_solver``
    (qpsolvers' name) of the exact comparison, and ``compare_exact`` (also solve each
    tick's QP exactly and record the gap, to check the network)."""

    network: NetworkOptions = field(default_factory=NetworkOptions)
    safety: SafetyOptions = field(default_factory=SafetyOptions)
    weights: Weights = field(default_factory=Weights)
    orientation: OrientationHold = field(default_factory=OrientationHold)
    exact_solver: str = "daqp"
    compare_exact: bool = False

    def __post_init__(self) -> None:
        for f, cls in (("network", NetworkOptions), ("safety", SafetyOptions),
                       ("weights", Weights), ("orientation", OrientationHold)):
            if not isinstance(getattr(self, f), cls):
                raise ValueError(f"{f}: expected a {cls.__name__}, got "
                                 f"{type(getattr(self, f)).__name__}")
        if not isinstance(self.exact_solver, str):
            raise ValueError(f"exact_solver: expected a solver name, got {self.exact_solver!r}")
        _set(self, compare_exact=bool(self.compare_exact))

    @classmethod
    def of(cls, **settings: Any) -> ControllerOptions:
        """The options with the flat ``settings`` (``eps``, ``tol``, ``max_iter``,
        ``polish``, ``rho``, ``detect_iter``, ``probe_iter``, ``cond_threshold``, ``L1``,
        ``L2``, ``length_scale``, ``orientation_gain``, ``orientation_ref``,
        ``exact_solver``, ``compare_exact``), the others at their defaults."""
        return cls().with_(**settings)

    def with_(self, **settings: Any) -> ControllerOptions:
        """These options with the flat ``settings`` of :meth:`of` changed."""
        own = {f.name for f in fields(self)} - set(_FLAT)
        parts: dict[str, dict[str, Any]] = {}
        top: dict[str, Any] = {}
        for key, value in settings.items():
            if key in _FLAT:
                record, name = _FLAT[key]
                parts.setdefault(record, {})[name] = value
            elif key in own and key not in ("network", "safety", "weights", "orientation"):
                top[key] = value
            else:
                raise ValueError(f"{key}: not a controller option (expected one of "
                                 f"{', '.join([*_FLAT, 'exact_solver', 'compare_exact'])})")
        for record, values in parts.items():
            top[record] = replace(getattr(self, record), **values)
        return replace(self, **top)
