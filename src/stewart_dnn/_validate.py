"""Validation at the public boundary: arrays of the right shape, finite, read-only copies.

Every message starts with the name of the offending input, so a user can find it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["as_array", "as_vector", "as_matrix", "as_positive", "read_text_file",
           "MAX_FILE_BYTES", "MAX_MAGNITUDE"]

#: Largest absolute value of any number a user gives (SI units: m, s, m/s, 1/s). Products
#: of two such numbers stay far below float overflow, and a value beyond it is a typo.
MAX_MAGNITUDE = 1e6

# Input files (scenarios, geometries) are a few kB; anything far larger is not one of them,
# and reading it (e.g. /dev/zero) would never end.
MAX_FILE_BYTES = 1 << 20


def as_array(value: object, key: str) -> np.ndarray:
    """A float64 copy of ``value``; a ``ValueError`` naming ``key`` if it is not numeric."""
    try:
        return np.array(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int beyond float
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
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{key}: expected a positive number, got {value!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{key}: expected a positive number, got {value!r}")
    return v


def read_text_file(path: object, key: str) -> str:
    """The UTF-8 text of a regular file of at most :data:`MAX_FILE_BYTES`; otherwise a
    ``ValueError`` naming ``key`` and the path (an ``OSError`` only for the read itself)."""
    p = Path(path)  # type: ignore[arg-type]
    if not p.exists():
        raise ValueError(f"{key}: {p}: no such file")
    if not p.is_file():
        raise ValueError(f"{key}: {p}: not a regular file")
    with p.open("rb") as fh:
        data = fh.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise ValueError(f"{key}: {p}: larger than {MAX_FILE_BYTES} bytes (not an input file)")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{key}: {p}: not UTF-8 text (byte {exc.start})") from None
