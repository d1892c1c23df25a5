"""One value of a scenario checked, whatever gave it (a file, an override, the command line):
numbers against the scenario's bounds, the weight matrices, the faults."""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import MAX_MAGNITUDE, Maximum, check_value
from ..errors import ScenarioError
from ..faults import Fault
from .budgets import MAX_DURATION_S, MAX_ITER, MAX_RATE_HZ, MIN_TIME_S

__all__ = ["scenario_value", "weight_matrix", "fault_tuple"]

# Keys with a maximum of their own, checked before the general MAX_MAGNITUDE.
_MAXIMA = {
    "run.duration": Maximum(MAX_DURATION_S, "MAX_DURATION_S", "s"),
    "run.rate": Maximum(MAX_RATE_HZ, "MAX_RATE_HZ", "Hz"),
    "sampled.max_iter": Maximum(MAX_ITER, "MAX_ITER", "network steps per tick"),
}


def scenario_value(value: Any, kind: str, key: str) -> Any:
    """One value of a scenario checked as its kind (:func:`~stewart_dnn._validate.check_value`
    with the scenario's bounds; ``time``: a period or edge time, at least ``MIN_TIME_S``)."""
    v = check_value(value, "pos" if kind == "time" else kind, key, maximum=_MAXIMA.get(key),
                    max_abs=MAX_MAGNITUDE, error=ScenarioError)
    if kind == "time" and v < MIN_TIME_S:
        raise ScenarioError(f"{key}: {v:g} s is shorter than {MIN_TIME_S:g} s (MIN_TIME_S)")
    return v


def weight_matrix(value: Any, key: str) -> np.ndarray | None:
    """A weight of eq (23a) (6 numbers: a diagonal, or 6×6), checked symmetric positive
    definite and made read-only; None stays None (the identity)."""
    if value is None:
        return None
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ScenarioError(f"{key}: expected 6 numbers or a 6×6 matrix") from None
    if arr.shape == (6,):
        arr = np.diag(arr)
    if arr.shape != (6, 6) or not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{key}: expected 6 finite numbers or a 6×6 matrix")
    if np.max(np.abs(arr)) > MAX_MAGNITUDE:
        raise ScenarioError(f"{key}: an entry is beyond ±{MAX_MAGNITUDE:g} (MAX_MAGNITUDE)")
    if np.max(np.abs(arr - arr.T)) > 1e-12 or np.min(np.linalg.eigvalsh(arr)) <= 0:
        raise ScenarioError(f"{key}: weight matrix is not symmetric positive definite")
    arr.setflags(write=False)
    return arr


def fault_tuple(value: Any, key: str = "faults") -> tuple[Fault, ...]:
    """The ``[[faults]]`` tables (or :class:`Fault` objects) as a tuple of faults."""
    if isinstance(value, Fault):
        value = (value,)
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(f"{key}: expected an array of tables ([[faults]]), "
                            f"got {type(value).__name__}")
    out = []
    for i, item in enumerate(value):
        try:
            out.append(item if isinstance(item, Fault) else Fault.from_dict(item))
        except ValueError as exc:
            raise ScenarioError(f"{key}[{i}].{exc}" if not str(exc).startswith("expected")
                                else f"{key}[{i}]: {exc}") from None
    return tuple(out)
