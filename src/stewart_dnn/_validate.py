"""Validation at the public boundary: every value checker of the package, once.

Numbers (:func:`is_number`, :func:`as_number`, :func:`as_int`), flags and strings
(:func:`as_bool`, :func:`as_str`), arrays of the right shape, finite, read-only copies
(:func:`as_vector`, :func:`as_matrix`, :func:`as_vec3`), files (:func:`read_text_file`), and
:func:`check_value`, which applies one of these by a kind's name (the schema tables of
scenario files, sweep files and solver options name kinds; :func:`check_option` words a
solver option's range in one message).

Every message starts with the name of the offending input, so a user can find it. Each checker
raises ``error`` (default ``ValueError``; callers pass their own subclass of it, e.g.
``ScenarioError``). A bool is never a number (``True`` is an ``int`` in Python, never in a
file), NaN and ±inf are never finite numbers.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any, NamedTuple, TypeGuard

import numpy as np

# the one TOML reader of the package (tomli before Python 3.11)
if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

TOMLDecodeError = tomllib.TOMLDecodeError


def toml_loads(text: str) -> dict[str, Any]:
    """``tomllib.loads`` (``tomli`` before Python 3.11); a document nested too deeply for
    the parser's recursion (``a = [[[[…]]]]`` thousands deep) is a :data:`TOMLDecodeError`
    like any other malformed TOML, not a ``RecursionError``."""
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise TOMLDecodeError("nested too deeply (arrays or tables inside one another "
                              "thousands of times)") from None

__all__ = ["is_number", "is_integer", "describe", "as_str", "as_bool", "as_int", "as_number",
           "as_positive", "as_vec3", "check_value", "check_option", "Maximum", "KINDS", "as_array",
           "as_vector", "as_matrix", "read_text_file", "MAX_FILE_BYTES", "MAX_MAGNITUDE"]

#: Largest absolute value of any number a user gives (SI units: m, s, m/s, 1/s). Products
#: of two such numbers stay far below float overflow, and a value beyond it is a typo.
MAX_MAGNITUDE = 1e6

# Input files (scenarios, geometries) are a few kB; anything far larger is not one of them,
# and reading it (e.g. /dev/zero) would never end.
MAX_FILE_BYTES = 1 << 20

#: The kinds :func:`check_value` knows: ``any`` (unchecked), ``str``, ``bool``, ``int`` (any
#: integer), ``count`` (an integer ≥ 1), ``num`` (a finite number), ``pos`` (> 0), ``nonneg``
#: (≥ 0), ``vec3`` (three finite numbers).
KINDS = ("any", "str", "bool", "int", "count", "num", "pos", "nonneg", "vec3")

ErrorType = type[ValueError]

_BOM = "\ufeff"  # U+FEFF at the start of a file: a byte-order mark, not text


class Maximum(NamedTuple):
    """A named upper bound of one setting: ``value`` in ``unit``, documented as ``name``."""

    value: float
    name: str
    unit: str


def is_number(value: object) -> TypeGuard[int | float | np.integer | np.floating]:
    """A real number: a Python or NumPy integer or float, not a bool (nor ``np.bool_``)."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_))


def is_integer(value: object) -> TypeGuard[int | np.integer]:
    """A Python or NumPy integer, not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def describe(value: object) -> str:
    """``value`` as a message shows it: its type and its repr, e.g. ``str '0.1'``."""
    return f"{type(value).__name__} {value!r}"


def as_str(value: object, key: str, error: ErrorType = ValueError) -> str:
    """``value`` if it is a string."""
    if not isinstance(value, str):
        raise error(f"{key}: expected a string, got {describe(value)}")
    return value


def as_bool(value: object, key: str, error: ErrorType = ValueError) -> bool:
    """``value`` as a bool if it is one (Python or NumPy); ``0`` and ``1`` are not."""
    if not isinstance(value, (bool, np.bool_)):
        raise error(f"{key}: expected true or false, got {describe(value)}")
    return bool(value)


def _integer_range(lo: int | None, hi: int | None) -> str:
    if hi is not None:
        return f"an integer {lo}..{hi}" if lo is not None else f"an integer ≤ {hi}"
    return {None: "an integer", 0: "a non-negative integer", 1: "a positive integer"}.get(
        lo, f"an integer ≥ {lo}")


def as_int(value: object, key: str, *, lo: int | None = None, hi: int | None = None,
           maximum: Maximum | None = None, error: ErrorType = ValueError) -> int:
    """``value`` as an ``int``: an integer (not a bool, not a float) in ``lo..hi`` (either
    bound may be omitted); ``maximum``: a named bound checked after those."""
    if not is_integer(value) or (lo is not None and value < lo) or (
            hi is not None and value > hi):
        raise error(f"{key}: expected {_integer_range(lo, hi)}, got {value!r}")
    v = int(value)
    if maximum is not None and v > maximum.value:
        raise error(f"{key}: {v} {maximum.unit} is above the maximum {maximum.value} "
                    f"({maximum.name})")
    return v


def _sign_ok(v: float, kind: str) -> bool:
    return v > 0 if kind == "pos" else v >= 0 if kind == "nonneg" else True


def _beyond(key: str, what: str, max_abs: float) -> str:
    note = " (SI units; see MAX_MAGNITUDE)" if max_abs == MAX_MAGNITUDE else ""
    return f"{key}: {what} beyond ±{max_abs:g}{note}"


def as_number(value: object, key: str, kind: str = "num", *, maximum: Maximum | None = None,
              max_abs: float | None = None, error: ErrorType = ValueError) -> float:
    """``value`` as a finite ``float``: a real number (not a bool, not a string), and for
    ``kind="pos"`` > 0, for ``kind="nonneg"`` ≥ 0. ``maximum``: a named upper bound, checked
    before ``max_abs``, the largest magnitude (e.g. :data:`MAX_MAGNITUDE`)."""
    if kind not in ("num", "pos", "nonneg"):
        raise ValueError(f"as_number: kind must be num, pos or nonneg, got {kind!r}")
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]  # a NumPy scalar held in an array
    if not is_number(value):
        raise error(f"{key}: expected a number, got {describe(value)}")
    try:
        v = float(value)
    except OverflowError:
        raise error(f"{key}: expected a finite number, got an integer too large for a "
                    "float") from None
    if not math.isfinite(v):
        raise error(f"{key}: expected a finite number, got {value!r}")
    if maximum is not None and v > maximum.value:
        top, name, unit = maximum
        raise error(f"{key}: {v:g} {unit} is above the maximum {top:g} {unit} ({name})")
    if max_abs is not None and abs(v) > max_abs:
        raise error(_beyond(key, f"{v:g} is", max_abs))
    if not _sign_ok(v, kind):
        what = "a positive" if kind == "pos" else "a non-negative"
        raise error(f"{key}: expected {what} number, got {value!r}")
    return v


def as_positive(value: object, key: str) -> float:
    """A finite ``float > 0`` (:func:`as_number` with ``kind="pos"``)."""
    return as_number(value, key, "pos")


def check_option(value: object, kind: str, key: str, *, max_abs: float) -> Any:
    """A solver's option (:func:`check_value`); a number outside its range, for whatever
    reason (NaN, ±inf, its sign, beyond ``max_abs``), gets one message naming the range:
    ``expected a finite positive number`` (or ``non-negative``)."""
    try:
        return check_value(value, kind, key, max_abs=max_abs)
    except ValueError:
        if kind in ("pos", "nonneg") and is_number(value):
            what = "positive" if kind == "pos" else "non-negative"
            raise ValueError(f"{key}: expected a finite {what} number, got {value!r}") from None
        raise


def as_vec3(value: object, key: str, *, max_abs: float | None = None,
            error: ErrorType = ValueError) -> np.ndarray:
    """``value`` as a (3,) float array: a list, tuple or array of three real numbers, finite,
    each at most ``max_abs`` in size when given."""
    if (not isinstance(value, (list, tuple, np.ndarray)) or len(value) != 3
            or not all(is_number(v) for v in value)):
        raise error(f"{key}: expected a list of 3 numbers, got {value!r}")
    try:
        arr = np.array([float(v) for v in value], dtype=np.float64)
    except OverflowError:
        raise error(f"{key}: contains an integer too large for a number") from None
    if not np.all(np.isfinite(arr)):
        raise error(f"{key}: contains a non-finite number")
    if max_abs is not None and np.max(np.abs(arr)) > max_abs:
        raise error(_beyond(key, f"{value!r} has an entry", max_abs))
    return arr


def check_value(value: object, kind: str, key: str, *, maximum: Maximum | None = None,
                max_abs: float | None = None, error: ErrorType = ValueError) -> Any:
    """``value`` checked as one of :data:`KINDS` (``maximum`` and ``max_abs`` as in
    :func:`as_number`, ``maximum`` also for ``count``): the checked value, numbers as
    ``float``, integers as ``int``."""
    if kind == "any":
        return value
    if kind == "str":
        return as_str(value, key, error)
    if kind == "bool":
        return as_bool(value, key, error)
    if kind == "int":
        return as_int(value, key, error=error)
    if kind == "count":
        return as_int(value, key, lo=1, maximum=maximum, error=error)
    if kind == "vec3":
        return as_vec3(value, key, max_abs=max_abs, error=error)
    if kind in ("num", "pos", "nonneg"):
        return as_number(value, key, kind, maximum=maximum, max_abs=max_abs, error=error)
    raise ValueError(f"check_value: unknown kind {kind!r} (known: {', '.join(KINDS)})")


def as_array(value: object, key: str) -> np.ndarray:
    """A float64 copy of ``value``; a ``ValueError`` naming ``key`` if it is not real
    numbers. Refused rather than converted: complex numbers (their imaginary part would be
    dropped), text (``"1.5"``), a masked array (its mask would be dropped) and objects that
    are not numbers."""
    if isinstance(value, np.ma.MaskedArray):
        raise ValueError(f"{key}: expected numbers, got a masked array (its mask would be "
                         "lost; fill the masked entries first)")
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{key}: expected numbers, got text {value!r}")
    try:
        raw = np.asarray(value)
        if raw.dtype.kind == "O" and not all(is_number(v) for v in raw.flat):
            raise TypeError
        if raw.dtype.kind in "USVMm":  # text, bytes, records, dates
            raise TypeError
        if raw.dtype.kind == "c":
            raise ValueError(f"{key}: expected real numbers, got complex ones")
        return np.array(raw, dtype=np.float64)
    except (TypeError, OverflowError):  # OverflowError: an int beyond float
        raise ValueError(f"{key}: expected numbers, got {_short(value)}") from None
    except ValueError as exc:
        if str(exc).startswith(key):
            raise
        raise ValueError(f"{key}: expected numbers, got {_short(value)}") from None


def _short(value: object) -> str:
    """``repr(value)`` cut to a line: an error names the value, not a megabyte of it."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _finite_readonly(arr: np.ndarray, key: str) -> np.ndarray:
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{key}: contains NaN or infinite entries")
    arr.setflags(write=False)
    return arr


def _shape(value: object) -> tuple[int, ...]:
    # numpy's stub takes array-likes only; at run time np.shape takes any object
    return np.shape(value)  # type: ignore[call-overload]


def as_vector(value: object, n: int, key: str) -> np.ndarray:
    """``value`` as a finite, read-only (n,) array (a scalar counts as one value)."""
    arr = np.atleast_1d(as_array(value, key))
    if arr.shape != (n,):
        raise ValueError(f"{key}: expected {n} values, got shape {_shape(value)}")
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
        raise ValueError(f"{key}: expected shape ({want_rows}, {cols}), got {_shape(value)}")
    return _finite_readonly(arr, key)


def read_text_file(path: object, key: str) -> str:
    """The UTF-8 text of a regular file of at most :data:`MAX_FILE_BYTES`; otherwise a
    ``ValueError`` naming ``key`` and the path (an ``OSError`` only for the read itself).

    The one place the package reads an input file (scenarios, geometries, sweeps): a
    leading UTF-8 byte-order mark, which some Windows editors write and which TOML and JSON
    parsers reject ("Invalid statement (line 1, column 1)"), is dropped."""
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
        return data.decode("utf-8").removeprefix(_BOM)
    except UnicodeDecodeError as exc:
        raise ValueError(f"{key}: {p}: not UTF-8 text (byte {exc.start})") from None


def as_list_of(values: Any, cls: type, key: str) -> list:
    """``values`` (one ``cls`` or a sequence of them) as a list, every entry a ``cls`` (a
    ``ValueError`` naming the first that is not, and the class to subclass)."""
    items = [values] if isinstance(values, cls) else list(values)
    for i, item in enumerate(items):
        if not isinstance(item, cls):
            raise ValueError(f"{key}[{i}]: expected a {cls.__name__} (a subclass of "
                             f"{cls.__module__}.{cls.__name__}), got {type(item).__name__}")
    return items
