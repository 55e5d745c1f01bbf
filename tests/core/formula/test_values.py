"""Vectorised values: agreement with mpmath, the NaN convention, broadcasting, bad input."""

import warnings

import mpmath
import numpy as np
import pytest

from core.formula import parse
from harness import mp_formula
from tests.core.formula.cases import GRADIENT_CASES, PARAMETERS, PARTIAL_CASES

XYZ = ("x", "y", "z")


def _mp_values(f, points):
    with mpmath.workdps(40):
        return np.array(
            [
                float(mp_formula.evaluate(f.tree, [mpmath.mpf(c) for c in p], f.parameters))
                for p in points
            ]
        )


@pytest.mark.parametrize(
    "text, bounds",
    GRADIENT_CASES + PARTIAL_CASES,
    ids=[c[0] for c in GRADIENT_CASES + PARTIAL_CASES],
)
def test_values_match_mpmath(text, bounds, rng):
    variables = ("u", "v") if "u" in text else XYZ
    f = parse(text, variables, PARAMETERS)
    points = rng.uniform(*bounds, size=(60, len(variables)))
    got = f(*points.T)
    want = _mp_values(f, points)
    assert np.array_equal(np.isnan(got), np.isnan(want))
    ok = ~np.isnan(want)
    # A few roundings per node; discontinuous cases can only differ if a point sits within
    # rounding of a jump, which random points do not.
    assert np.allclose(got[ok], want[ok], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("sqrt(-1)", np.nan),
        ("log(0)", np.nan),
        ("log(-0)", np.nan),
        ("log(-1)", np.nan),
        ("log2(0)", np.nan),
        ("log10(0)", np.nan),
        ("0/0", np.nan),
        ("asin(1.5)", np.nan),
        ("acos(-2)", np.nan),
        ("mod(1, 0)", np.nan),
        ("(-8)^(1/3)", np.nan),
        ("pow(-8, 0.5)", np.nan),
        ("pow(sqrt(-1), 0)", np.nan),
        ("1^sqrt(-1)", np.nan),
        ("hypot(1/0, sqrt(-1))", np.nan),
        ("min(1, sqrt(-1))", np.nan),
        ("max(sqrt(-1), 1)", np.nan),
        ("clamp(sqrt(-1), 0, 1)", np.nan),
        ("select(sqrt(-1) < 1, 1, 2)", np.nan),
        ("select(sqrt(-1) != 1, 1, 2)", np.nan),
        ("sin(1/0)", np.nan),
        ("mod(1/0, 2)", np.nan),
        ("1/0 - 1/0", np.nan),
        ("0*(1/0)", np.nan),
        ("sign(sqrt(-1))", np.nan),
        ("floor(0/0)", np.nan),
        ("1/0", np.inf),
        ("-1/0", -np.inf),
        ("exp(1000)", np.inf),
        ("9^9^9", np.inf),
        ("0^-1", np.inf),
        ("0^0", 1.0),
        ("(-8)^3", -512.0),
        ("(-2)^-2", 0.25),
        ("cbrt(-8)", -2.0),
        ("mod(-1, 3)", 2.0),
        ("mod(1, -3)", -2.0),
        ("mod(-7, -3)", -1.0),
        ("atan2(0, -1)", np.pi),
        ("sign(-0)", 0.0),
        ("exp(-1000)", 0.0),
        ("select(1 < 2, 1, sqrt(-1))", 1.0),
    ],
)
def test_nan_convention_without_warnings(text, expected):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = float(parse(text, XYZ)(0.0, 0.0, 0.0))
    if np.isnan(expected):
        assert np.isnan(got)
    else:
        assert got == expected


def test_arrays_in_arrays_out_with_broadcasting():
    f = parse("x + 10*y + 100*z", XYZ)
    x = np.arange(4.0).reshape(4, 1)
    y = np.arange(3.0).reshape(1, 3)
    out = f(x, y, 1)
    assert out.shape == (4, 3) and out.dtype == np.float64
    assert np.array_equal(out, x + 10 * y + 100)
    out[0, 0] = -1.0  # results are fresh, writable arrays
    constant = parse("2 * pi", XYZ)(np.zeros((2, 5)), 0.0, 0.0)
    assert constant.shape == (2, 5) and np.all(constant == 2 * np.pi)
    assert parse("x", XYZ)(1, 2, 3).shape == ()
    ints = parse("x / y", XYZ)(np.array([1, 2]), np.array([2, 4]), 0)
    assert np.array_equal(ints, [0.5, 0.5])


def test_sphere_equals_the_hand_written_expression(rng):
    f = parse("x^2 + y^2 + z^2 - r^2", XYZ, {"r": 1.5})
    x, y, z = rng.normal(size=(3, 1000))
    assert np.array_equal(f(x, y, z), x * x + y * y + z * z - 1.5 * 1.5)


@pytest.mark.parametrize(
    "args, match",
    [
        ((1.0, 2.0), "expected 3 coordinate arrays"),
        ((np.zeros(3), np.zeros(4), 0.0), r"x \(3,\), y \(4,\), z \(\) do not broadcast"),
        (("a", 0.0, 0.0), "x must be real numbers"),
        ((0.0, np.array([1j]), 0.0), "y must be real numbers"),
    ],
)
def test_bad_coordinates_name_the_argument(args, match):
    f = parse("x + y + z", XYZ)
    with pytest.raises(ValueError, match=match):
        f(*args)


@pytest.mark.parametrize(
    "text",
    [
        "x",
        "-x",
        "x^2",
        "sin(x)",
        "abs(x) + y",
        "x*y - z",
        "sqrt(x) / y",
        "floor(x) + ceil(y) + sign(z)",
    ],
)
def test_inputs_are_never_overwritten(text, rng):
    # Temporaries are reused in place; the caller's arrays never are.
    x, y, z = rng.normal(size=(3, 50))
    copies = [a.copy() for a in (x, y, z)]
    f = parse(text, XYZ)
    first = f(x, y, z)
    f.gradient(x, y, z)
    f.interval((x, x + 1), (y, y + 1), (z, z + 1))
    assert all(np.array_equal(a, c) for a, c in zip((x, y, z), copies, strict=True))
    assert np.array_equal(f(x, y, z), first, equal_nan=True)
    assert first is not x
