"""airr._validate: the one check of a plain number (accepted values, refusals, messages)."""
from __future__ import annotations

import fractions
import re

import numpy as np
import pytest

from airr._validate import allowed_text, is_number, number

NAME = "airr.thing(): x"


class _MyError(Exception):
    pass


# --- accepted values ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "expected"),
    [(3, 3.0), (2.5, 2.5), (-0.0, 0.0), (np.float32(0.5), 0.5), (np.float64(1e300), 1e300),
     (np.int64(7), 7.0), (fractions.Fraction(1, 4), 0.25)],
)
def test_numbers_are_returned_as_float(value, expected):
    out = number(NAME, value)
    assert type(out) is float and out == expected


@pytest.mark.parametrize("value", [5, np.int32(5), np.uint8(5)])
def test_integers_are_returned_as_int(value):
    out = number(NAME, value, integer=True, ge=1)
    assert type(out) is int and out == 5


def test_big_integers_compare_exactly():
    big = 10**400  # no float holds it: an integer check must not convert
    assert number(NAME, big, integer=True, gt=10**400 - 1) == big
    with pytest.raises(ValueError, match=re.escape(f"x={big!r} must be an integer > {10**400}")):
        number(NAME, big, integer=True, gt=10**400)
    with pytest.raises(ValueError, match=r"must be a finite number$"):  # as a float it is infinite
        number(NAME, big)


@pytest.mark.parametrize(
    ("bounds", "value"),
    [(dict(gt=0), 1e-300), (dict(ge=0), 0), (dict(lt=1), 0.999), (dict(le=1), 1), (dict(ge=-40, le=40), -40)],
)
def test_values_on_the_allowed_side_of_a_bound_pass(bounds, value):
    assert number(NAME, value, **bounds) == value


def test_none_passes_only_when_allowed():
    assert number(NAME, None, allow_none=True) is None
    assert number(NAME, None, integer=True, allow_none=True, ge=8) is None
    with pytest.raises(ValueError, match=r"^airr\.thing\(\): x=None must be a finite number$"):
        number(NAME, None)


# --- refusals -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "kwargs", "allowed"),
    [
        (True, {}, "a finite number"),
        (False, dict(integer=True), "an integer"),
        (np.bool_(True), {}, "a finite number"),
        ("1.5", {}, "a finite number"),
        (b"1", {}, "a finite number"),
        ([1.0], {}, "a finite number"),
        (np.array(1.0), {}, "a finite number"),
        (1 + 0j, {}, "a finite number"),
        (float("nan"), {}, "a finite number"),
        (float("inf"), dict(gt=0), "a finite number > 0"),
        (-float("inf"), dict(le=0), "a finite number <= 0"),
        (np.float32("nan"), {}, "a finite number"),
        (3.0, dict(integer=True), "an integer"),
        (np.float64(2.0), dict(integer=True, ge=1), "an integer >= 1"),
        (0, dict(gt=0), "a finite number > 0"),
        (-1e-9, dict(ge=0), "a finite number >= 0"),
        (1, dict(lt=1), "a finite number < 1"),
        (1.5, dict(le=1), "a finite number <= 1"),
        (0, dict(integer=True, ge=1), "an integer >= 1"),
        (6, dict(integer=True, ge=1, le=5), "an integer from 1 to 5"),
        (1.0, dict(gt=0, lt=1), "a finite number > 0 and < 1"),
        (45, dict(ge=-40, le=40, unit="degrees"), "a finite number >= -40 and <= 40 (degrees)"),
        ("8", dict(integer=True, ge=8, allow_none=True), "None or an integer >= 8"),
    ],
)
def test_each_refusal_names_the_field_quotes_the_value_and_says_what_is_allowed(value, kwargs, allowed):
    with pytest.raises(ValueError) as err:
        number(NAME, value, **kwargs)
    assert str(err.value) == f"{NAME}={value!r} must be {allowed}"


def test_the_exception_comes_from_error():
    for error in (TypeError, _MyError):
        with pytest.raises(error, match=r"^airr\.thing\(\): x=-2 must be a finite number >= 0$"):
            number(NAME, -2, ge=0, error=error)
    with pytest.raises(_MyError, match=r"^file\.yaml: camera: distance_mm='far' must be a finite number > 0 \(mm\)$"):
        number("distance_mm", "far", gt=0, unit="mm", error=lambda text: _MyError(f"file.yaml: camera: {text}"))


def test_the_default_exception_is_a_plain_value_error():
    with pytest.raises(ValueError) as err:
        number(NAME, True, integer=True)
    assert type(err.value) is ValueError


# --- the predicate and the message text -------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "real", "integral"),
    [(1, True, True), (np.int16(1), True, True), (1.0, True, False), (float("nan"), True, False),
     (np.float32(1), True, False), (True, False, False), (np.bool_(False), False, False), ("1", False, False),
     (None, False, False), (np.ones(1), False, False)],
)
def test_is_number(value, real, integral):
    assert is_number(value) is real
    assert is_number(value, integer=True) is integral


@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({}, "a finite number"),
        (dict(integer=True), "an integer"),
        (dict(gt=0.5, le=1e-9), "a finite number > 0.5 and <= 1e-09"),
        (dict(gt=0.1234567), "a finite number > 0.1234567"),  # :g would print 0.123457
        (dict(ge=1.0e6, integer=True), "an integer >= 1000000"),
        (dict(ge=0, le=5, integer=True, unit="cells"), "an integer from 0 to 5 (cells)"),
        (dict(gt=0, le=5, integer=True), "an integer > 0 and <= 5"),
        (dict(allow_none=True), "None or a finite number"),
    ],
)
def test_allowed_text(kwargs, text):
    assert allowed_text(**kwargs) == text
