"""The value checkers of _validate: good values pass (converted), bad ones are refused with a
message that starts with the key; a bool is never a number; NaN and inf are never finite."""

import math

import numpy as np
import pytest

from stewart_dnn._validate import (
    KINDS,
    MAX_FILE_BYTES,
    MAX_MAGNITUDE,
    Maximum,
    as_array,
    as_bool,
    as_int,
    as_matrix,
    as_number,
    as_positive,
    as_str,
    as_vec3,
    as_vector,
    check_option,
    check_value,
    describe,
    is_integer,
    is_number,
    read_text_file,
)
from stewart_dnn.errors import ScenarioError

NOT_NUMBERS = [True, False, np.bool_(True), "1.5", None, [1.0], 1j, {"a": 1}]


@pytest.mark.parametrize("value", [0, -3, 2.5, np.float64(1.0), np.float32(2.0), np.int64(7),
                                   10**400, math.nan, math.inf])
def test_is_number_accepts_real_numbers_of_python_and_numpy(value):
    assert is_number(value)


@pytest.mark.parametrize("value", NOT_NUMBERS)
def test_is_number_refuses_bools_strings_and_containers(value):
    assert not is_number(value)


def test_is_integer():
    assert is_integer(3) and is_integer(np.int32(-2))
    for v in (True, np.bool_(False), 3.0, "3", None):
        assert not is_integer(v), v


def test_describe_gives_type_and_repr():
    assert describe("x") == "str 'x'"
    assert describe(True) == "bool True"


def test_as_str():
    assert as_str("abc", "name") == "abc"
    with pytest.raises(ValueError, match=r"^name: expected a string, got int 7$"):
        as_str(7, "name")


def test_as_bool():
    assert as_bool(True, "flag") is True
    assert as_bool(np.bool_(False), "flag") is False
    for v in (1, 0, "true", None):
        with pytest.raises(ValueError, match=r"^flag: expected true or false, got "):
            as_bool(v, "flag")


def test_as_int_accepts_integers_and_returns_int():
    assert as_int(3, "n") == 3
    v = as_int(np.int64(5), "n", lo=0, hi=5)
    assert v == 5 and type(v) is int


@pytest.mark.parametrize("value", [True, 2.0, "2", None, math.nan])
def test_as_int_refuses_what_is_not_an_integer(value):
    with pytest.raises(ValueError, match=r"^n: expected an integer, got "):
        as_int(value, "n")


@pytest.mark.parametrize("lo, hi, value, what", [
    (0, 5, 6, "an integer 0..5"),
    (0, 5, -1, "an integer 0..5"),
    (1, None, 0, "a positive integer"),
    (0, None, -1, "a non-negative integer"),
    (2, None, 1, "an integer ≥ 2"),
    (None, 3, 4, "an integer ≤ 3"),
])
def test_as_int_bounds(lo, hi, value, what):
    with pytest.raises(ValueError, match=rf"^leg: expected {what}, got {value}$"):
        as_int(value, "leg", lo=lo, hi=hi)
    assert as_int(lo if lo is not None else hi, "leg", lo=lo, hi=hi) == (
        lo if lo is not None else hi)


def test_as_int_named_maximum():
    top = Maximum(100, "MAX_STEPS", "steps")
    assert as_int(100, "max_iter", lo=1, maximum=top) == 100
    with pytest.raises(ValueError, match=r"^max_iter: 101 steps is above the maximum 100 "
                                         r"\(MAX_STEPS\)$"):
        as_int(101, "max_iter", lo=1, maximum=top)


def test_as_number_converts_to_float():
    for v in (2, 2.0, np.float32(2.0), np.int8(2), np.array(2.0)):
        out = as_number(v, "x")
        assert out == 2.0 and type(out) is float
    assert as_number(-1.5, "x") == -1.5
    assert as_number(0, "x", "nonneg") == 0.0


@pytest.mark.parametrize("value", NOT_NUMBERS)
def test_as_number_refuses_bools_and_non_numbers(value):
    with pytest.raises(ValueError, match=r"^eta: expected a number, got "):
        as_number(value, "eta")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float64("nan")])
def test_as_number_refuses_nan_and_inf(value):
    with pytest.raises(ValueError, match=r"^eta: expected a finite number, got "):
        as_number(value, "eta")


def test_as_number_refuses_an_integer_beyond_any_float():
    with pytest.raises(ValueError, match=r"^eta: expected a finite number, got an integer too "
                                         "large for a float$"):
        as_number(10**400, "eta")


@pytest.mark.parametrize("kind, value, what", [
    ("pos", 0, "a positive"), ("pos", -1.0, "a positive"), ("nonneg", -1e-300, "a non-negative"),
])
def test_as_number_sign(kind, value, what):
    with pytest.raises(ValueError, match=rf"^k: expected {what} number, got {value!r}$"):
        as_number(value, "k", kind)


def test_as_number_magnitude_and_named_maximum():
    assert as_number(MAX_MAGNITUDE, "x", max_abs=MAX_MAGNITUDE) == MAX_MAGNITUDE
    with pytest.raises(ValueError, match=r"^x: -2e\+06 is beyond ±1e\+06 \(SI units; see "
                                         r"MAX_MAGNITUDE\)$"):
        as_number(-2e6, "x", max_abs=MAX_MAGNITUDE)
    with pytest.raises(ValueError, match=r"^x: 2e\+16 is beyond ±1e\+15$"):
        as_number(2e16, "x", "pos", max_abs=1e15)
    top = Maximum(1e4, "MAX_DURATION_S", "s")
    # the named maximum is checked first: its message says more than the magnitude's
    with pytest.raises(ValueError, match=r"^run.duration: 1e\+09 s is above the maximum "
                                         r"10000 s \(MAX_DURATION_S\)$"):
        as_number(1e9, "run.duration", "pos", maximum=top, max_abs=MAX_MAGNITUDE)
    with pytest.raises(ValueError, match="kind"):
        as_number(1.0, "x", "int")


def test_as_positive():
    assert as_positive(0.5, "radius") == 0.5
    for v in (0, -1, True, "0.5", math.nan):
        with pytest.raises(ValueError, match=r"^radius: expected a "):
            as_positive(v, "radius")


def test_as_vec3():
    np.testing.assert_array_equal(as_vec3([1, 2.5, np.float64(3)], "p"), [1.0, 2.5, 3.0])
    for v in ([1, 2], [1, 2, 3, 4], [1, True, 3], [1, "2", 3], 3.0):
        with pytest.raises(ValueError, match=r"^p: expected a list of 3 numbers"):
            as_vec3(v, "p")
    with pytest.raises(ValueError, match=r"^p: contains a non-finite number$"):
        as_vec3([0, math.nan, 0], "p")
    with pytest.raises(ValueError, match=r"^p: contains an integer too large"):
        as_vec3([0, 10**400, 0], "p")
    with pytest.raises(ValueError, match=r"^p: \[0, 2000000.0, 0\] has an entry beyond ±1e\+06"):
        as_vec3([0, 2e6, 0], "p", max_abs=MAX_MAGNITUDE)


@pytest.mark.parametrize("kind, good, want, bad", [
    ("any", object, object, None),
    ("str", "a", "a", 1),
    ("bool", np.bool_(True), True, 1),
    ("int", -4, -4, 4.5),
    ("count", 4, 4, 0),
    ("num", -1, -1.0, math.inf),
    ("pos", 2, 2.0, 0.0),
    ("nonneg", 0, 0.0, -1.0),
    ("vec3", (0, 0, 1), None, (0, 0)),
])
def test_check_value_dispatches_every_kind(kind, good, want, bad):
    got = check_value(good, kind, "key")
    if kind == "vec3":
        np.testing.assert_array_equal(got, [0.0, 0.0, 1.0])
    else:
        assert got == want and type(got) is type(want)
    if kind != "any":
        with pytest.raises(ScenarioError, match=r"^key: "):
            check_value(bad, kind, "key", error=ScenarioError)


@pytest.mark.parametrize("kind, value", [("pos", 0.0), ("pos", math.nan), ("pos", 2e15),
                                         ("nonneg", -1.0), ("nonneg", -math.inf)])
def test_check_option_names_the_whole_range_of_a_number(kind, value):
    what = "positive" if kind == "pos" else "non-negative"
    with pytest.raises(ValueError, match=rf"^tol: expected a finite {what} number, got "):
        check_option(value, kind, "tol", max_abs=1e15)


def test_check_option_passes_good_values_and_other_errors():
    assert check_option(1e-9, "pos", "tol", max_abs=1e15) == 1e-9
    assert check_option(True, "bool", "polish", max_abs=1e15) is True
    with pytest.raises(ValueError, match=r"^tol: expected a number, got bool True$"):
        check_option(True, "pos", "tol", max_abs=1e15)
    with pytest.raises(ValueError, match=r"^polish: expected true or false"):
        check_option(1, "bool", "polish", max_abs=1e15)


def test_check_value_knows_its_kinds():
    assert set(KINDS) == {"any", "str", "bool", "int", "count", "num", "pos", "nonneg", "vec3"}
    with pytest.raises(ValueError, match="unknown kind 'time'"):
        check_value(1.0, "time", "key")


def test_the_error_class_is_the_callers():
    for call in (lambda: as_str(1, "k", ScenarioError), lambda: as_bool(1, "k", ScenarioError),
                 lambda: as_int("1", "k", error=ScenarioError),
                 lambda: as_number("1", "k", error=ScenarioError),
                 lambda: as_vec3(1, "k", error=ScenarioError)):
        with pytest.raises(ScenarioError, match="^k: "):
            call()


def test_arrays_and_files(tmp_path):
    v = as_vector([1, 2, 3], 3, "v")
    assert not v.flags.writeable
    with pytest.raises(ValueError, match=r"^v: expected 3 values"):
        as_vector([1, 2], 3, "v")
    with pytest.raises(ValueError, match=r"^v: contains NaN or infinite entries"):
        as_vector([1, np.inf, 3], 3, "v")
    with pytest.raises(ValueError, match=r"^m: expected shape \(2, 3\)"):
        as_matrix(np.zeros((3, 3)), 3, "m", rows=2)
    assert as_matrix([1, 2, 3], 3, "m").shape == (1, 3)
    f = tmp_path / "a.toml"
    f.write_text("x = 1\n")
    assert read_text_file(f, "file") == "x = 1\n"
    with pytest.raises(ValueError, match=r"^file: .*: no such file$"):
        read_text_file(tmp_path / "b.toml", "file")
    with pytest.raises(ValueError, match=r"^file: .*: not a regular file$"):
        read_text_file(tmp_path, "file")
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (MAX_FILE_BYTES + 1))
    with pytest.raises(ValueError, match="larger than"):
        read_text_file(big, "file")


@pytest.mark.parametrize("value, what", [
    ([1 + 2j, 0.0], "complex"),
    (["1.5", "2"], "expected numbers"),
    ("1.5", "text"),
    (np.ma.masked_array([1.0, 2.0], mask=[0, 1]), "masked array"),
    (np.array([1.0, None], dtype=object), "expected numbers"),
    ([10**400], "expected numbers"),
])
def test_arrays_that_are_not_real_numbers_are_refused_not_converted(value, what):
    with pytest.raises(ValueError, match=f"x: .*{what}"):
        as_array(value, "x")
    with pytest.raises(ValueError, match="x: "):
        as_vector(value, 2, "x")
