"""Validation at the public boundary: arrays of the right shape, finite, read-only copies.

Every message starts with the name of the offending input, so a user can find it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["as_array", "as_vector", "as_matrix", "as_positive"]


def as_array(value: object, key: str) -> np.ndarray:
    """A float64 copy of ``value``; a ``ValueError`` naming ``key`` if it is not numeric."""
    try:
        return np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{key}: expected numbers, got {value!r}") from None


def _finite_readonly(arr: np.ndarray, key: str) -> np.ndarray:
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{key}: contains NaN or infinite entries")
    arr.setflags(write=False)
    return arr


def as_vector(value: object, n: int, key: str) -> np.ndarray:
    """``value`` as a finite, read-only (n,) array (a scalar counts as one value)."""
    arr = np.atleast_1d(as_array(value, key))
    if arr.shape != (n,):
        raise ValueError(f"{key}: expected {n} values, got shape {np.shape(value)}")
    return _finite_readonly(arr, key)


def as_matrix(value: object, cols: int, key: str, rows: int | None = None,
              max_rows: int | None = None) -> np.ndarray:
    """``value`` as a finite, read-only (rows, cols) array; a 1-D input is one row.

    ``rows=None`` accepts any number of rows from 1 (or 0 when ``max_rows == 0`` is not
    asked) up to ``max_rows``.
    """
    arr = as_array(value, key)
    if arr.ndim == 1 and rows is None:
        arr = arr[None, :]
    want_rows = rows if rows is not None else (f"1..{max_rows}" if max_rows else "k")
    ok = arr.ndim == 2 and arr.shape[1] == cols and (
        arr.shape[0] == rows if rows is not None
        else 1 <= arr.shape[0] <= (max_rows or arr.shape[0]))
    if not ok:
        raise ValueError(f"{key}: expected shape ({want_rows}, {cols}), got {np.shape(value)}")
    return _finite_readonly(arr, key)


def as_positive(value: object, key: str) -> float:
    """A finite ``float > 0``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{key}: expected a positive number, got {value!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{key}: expected a positive number, got {value!r}")
    return v
