"""Forward-mode derivatives against mpmath's numerical differentiation at 40 digits.

Every table function, every operator and select, with the chain rule exercised by inner
expressions of all variables: exact gradients of F(x, y, z) and first and second partials of
P(u, v) at random points.
"""

import warnings

import mpmath
import numpy as np
import pytest

from core.formula import parse
from harness import mp_formula
from tests.core.formula.cases import GRADIENT_CASES, PARAMETERS, PARTIAL_CASES

POINTS = 40


def _reference(f, point, orders):
    """mpmath.diff of the tree at one point, for each multi-order in ``orders``."""
    with mpmath.workdps(40):

        def g(*args):
            return mp_formula.evaluate(f.tree, args, f.parameters)

        at = [mpmath.mpf(float(c)) for c in point]
        return [float(mpmath.diff(g, at, order)) for order in orders]


def _close(got, want, scale):
    return abs(got - want) <= 1e-10 * max(1.0, abs(want), scale)


@pytest.mark.parametrize("text, bounds", GRADIENT_CASES, ids=[c[0] for c in GRADIENT_CASES])
def test_gradient_matches_mpmath(text, bounds, rng):
    f = parse(text, ("x", "y", "z"), PARAMETERS)
    points = rng.uniform(*bounds, size=(POINTS, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        values, gradient = f.gradient(*points.T)
    assert gradient.shape == (POINTS, 3)
    assert np.array_equal(values, f(*points.T), equal_nan=True)
    orders = [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    for point, grad in zip(points, gradient, strict=True):
        want = _reference(f, point, orders)
        scale = max(abs(w) for w in want)
        for i in range(3):
            assert _close(grad[i], want[i], scale), (text, point, i, grad[i], want[i])


@pytest.mark.parametrize("text, bounds", PARTIAL_CASES, ids=[c[0] for c in PARTIAL_CASES])
def test_first_and_second_partials_match_mpmath(text, bounds, rng):
    f = parse(text, ("u", "v"), PARAMETERS)
    points = rng.uniform(*bounds, size=(POINTS, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        values, gradient, hessian = f.hessian(*points.T)
    assert gradient.shape == (POINTS, 2) and hessian.shape == (POINTS, 2, 2)
    assert np.array_equal(hessian, np.swapaxes(hessian, -1, -2), equal_nan=True)
    _, first_only = f.gradient(*points.T)
    assert np.array_equal(first_only, gradient, equal_nan=True)
    orders = [(1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]
    for point, grad, hess in zip(points, gradient, hessian, strict=True):
        want = _reference(f, point, orders)
        got = [grad[0], grad[1], hess[0, 0], hess[0, 1], hess[1, 1]]
        scale = max(abs(w) for w in want)
        for name, g, w in zip(("Pu", "Pv", "Puu", "Puv", "Pvv"), got, want, strict=True):
            assert _close(g, w, scale), (text, point, name, g, w)


def test_constant_exponents_use_the_power_rule_at_negative_bases():
    # exp(b·log a) would give NaN at a < 0; a constant exponent must not.
    f = parse("x^2 + x^3 + x^-1 + x^0 + pow(x, 4)", ("x",))
    value, gradient, hessian = f.hessian(np.array([-2.0]))
    assert value[0] == 4 - 8 - 0.5 + 1 + 16
    assert gradient[0, 0] == 2 * -2 + 3 * 4 - 1 / 4 + 4 * -8
    assert hessian[0, 0, 0] == 2 + 6 * -2 + 2 / -8 + 12 * 4


def test_structural_zeros_and_nan_where_undefined():
    f = parse("r^2 + 0*x", ("x", "y"), {"r": 2.0})
    value, gradient, hessian = f.hessian(np.zeros(3), np.ones(3))
    assert np.all(value == 4.0) and np.all(gradient == 0.0) and np.all(hessian == 0.0)
    g = parse("sqrt(x) + y", ("x", "y"))
    value, gradient = g.gradient(np.array([-1.0, 4.0]), 1.0)
    assert np.isnan(value[0]) and np.all(np.isnan(gradient[0]))
    assert np.array_equal(gradient[1], [0.25, 1.0])
    constant = parse("pi", ("x", "y", "z"))
    value, gradient = constant.gradient(np.zeros((2, 3)), 0.0, 0.0)
    assert gradient.shape == (2, 3, 3) and np.all(gradient == 0.0)


def test_conventions_at_kinks():
    f = parse("abs(x) + sign(y) + floor(x) + ceil(y)", ("x", "y"))
    _, gradient = f.gradient(np.array([0.0]), np.array([0.0]))
    assert np.array_equal(gradient[0], [0.0, 0.0])
    g = parse("select(x < y, 2*x, 3*y)", ("x", "y"))
    _, gradient = g.gradient(np.array([1.0, 3.0]), np.array([2.0, 2.0]))
    assert np.array_equal(gradient, [[2.0, 0.0], [0.0, 3.0]])


def test_sphere_gradient_is_exact(rng):
    f = parse("x^2 + y^2 + z^2 - r^2", ("x", "y", "z"), {"r": 1.0})
    points = rng.normal(size=(1000, 3))
    _, gradient = f.gradient(*points.T)
    assert np.array_equal(gradient, 2.0 * points)


def test_variable_exponent_partials_keep_their_digits():
    # Regression: ∂(a^b)/∂a was b·a^(b−1), which rounds b − 1 and amplifies it by |ln a|
    # (6e-15 relative here, outside the interval enclosure), and (1/x)^y overflowed in the
    # factor b·a^(b−1) although the partial itself is finite.
    f = parse("x^y", ("x", "y"))
    x, y = 1e-15, -1.5730789474592564
    _, gradient = f.gradient(np.array([x]), np.array([y]))
    with mpmath.workdps(40):
        want = mpmath.mpf(y) * mpmath.power(mpmath.mpf(x), mpmath.mpf(y) - 1)
    assert abs(gradient[0, 0] - float(want)) <= 4e-16 * abs(float(want))
    g = parse("(1/x)^y", ("x", "y"))
    x, y = 284.31887674565917, -124.7533162522989
    _, gradient = g.gradient(np.array([x]), np.array([y]))
    assert np.isfinite(gradient[0, 0])
    with mpmath.workdps(40):
        a = 1 / mpmath.mpf(x)
        want = mpmath.mpf(y) * mpmath.power(a, mpmath.mpf(y) - 1) * (-1 / mpmath.mpf(x) ** 2)
    assert abs(gradient[0, 0] - float(want)) <= 1e-13 * abs(float(want))
