"""Interval evaluation of an evaluation tree with outward rounding: guaranteed enclosures.

An interval is three arrays ``(lo, hi, undefined)``: every value F takes at a point of the box
that is not NaN lies in ``[lo, hi]`` — both the exact real value and the value this package's
point evaluator computes in float64 — and ``undefined`` is True wherever F may be NaN at some
point of the box (a domain edge, a 0/0, an ∞ − ∞). An interval with ``lo = hi = NaN`` is empty:
F is NaN at every point of the box (and ``undefined`` is True).

NumPy cannot round directionally, so each endpoint computed by a rounded operation is moved
outward afterwards: by ``ARITHMETIC_ULPS`` for the correctly rounded + − × ÷ √ and by
``FUNCTION_ULPS`` for the transcendental functions (``limits``). Exact operations (negation,
abs, floor, ceil, sign, min, max, select) are not widened. Invariant: ``lo < +inf`` and
``hi > −inf`` for every non-empty interval, so endpoint sums never form ∞ − ∞.

The rules are the textbook ones (Moore, *Interval Analysis*, 1966; Hickey, Ju and van Emden,
"Interval arithmetic: from principles to implementation", JACM 2001, for the extended
division and the infinite endpoints); periodic functions locate their extrema and poles with a
rounding margin as ``core.parametric.interval.cos`` does, but widened.
"""

import math

import numpy as np

from .limits import ARITHMETIC_ULPS, FUNCTION_ULPS, PERIODIC_ARGUMENT_LIMIT, PERIODIC_MARGIN_EPS
from .syntax import Binary, Compare, Negate, Number, Parameter, Variable

INF = np.inf
MAX_FLOAT = float(np.finfo(np.float64).max)
TOP_ULP = 2.0**971
EPS = float(np.finfo(np.float64).eps)
PI_UP = math.nextafter(math.pi, INF)
HALF_PI_UP = math.nextafter(math.pi / 2.0, INF)


class Interval:
    """Enclosure arrays ``lo``, ``hi`` (float64) and ``undefined`` (bool), of one shape."""

    __slots__ = ("lo", "hi", "undefined")

    def __init__(self, lo, hi, undefined):
        self.lo, self.hi, self.undefined = lo, hi, undefined


def widen(lo, hi, ulps):
    """Move ``lo`` down and ``hi`` up by ``ulps`` units in the last place.

    ``lo = +inf`` (an overflowed lower bound) becomes the largest float, ``hi = −inf`` its
    negative; infinite bounds in the outward direction and NaN (empty) stay.
    """
    if ulps == 0:
        return lo, hi
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    # np.spacing of the largest float overflows to inf; its true ulp is 2^971.
    lo_out = np.where(
        np.isfinite(lo),
        lo - ulps * np.minimum(np.spacing(np.abs(lo)), TOP_ULP),
        np.where(lo == INF, MAX_FLOAT, lo),
    )
    hi_out = np.where(
        np.isfinite(hi),
        hi + ulps * np.minimum(np.spacing(np.abs(hi)), TOP_ULP),
        np.where(hi == -INF, -MAX_FLOAT, hi),
    )
    return lo_out, hi_out


def _make(lo, hi, undefined, empty=None, ulps=0):
    """An Interval from raw bounds: widened, emptied where ``empty``, NaN-safe."""
    lo, hi = widen(lo, hi, ulps)
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    if empty is not None:
        lo = np.where(empty, np.nan, lo)
        hi = np.where(empty, np.nan, hi)
        undefined = undefined | empty
    return Interval(lo, hi, np.asarray(undefined, dtype=bool))


def _empty(*intervals):
    """Where any argument is empty."""
    out = False
    for x in intervals:
        out = out | np.isnan(x.lo)
    return out


def _undefined(*intervals):
    out = False
    for x in intervals:
        out = out | x.undefined
    return out


def _contains_zero(x):
    return (x.lo <= 0.0) & (x.hi >= 0.0)


def _has_infinity(x):
    return (x.lo == -INF) | (x.hi == INF)


def _hull(a, b, take_a, take_b):
    """The hull of ``a`` where ``take_a`` and ``b`` where ``take_b`` (empty if neither)."""
    lo = np.fmin(np.where(take_a, a.lo, np.nan), np.where(take_b, b.lo, np.nan))
    hi = np.fmax(np.where(take_a, a.hi, np.nan), np.where(take_b, b.hi, np.nan))
    undefined = (take_a & a.undefined) | (take_b & b.undefined)
    return Interval(lo, hi, undefined | np.isnan(lo))


def point(value, exact=True):
    """The interval of one float (one ulp wide each way when the float is inexact)."""
    value = float(value)
    if exact:
        return Interval(np.float64(value), np.float64(value), np.False_)
    return Interval(
        np.float64(math.nextafter(value, -INF)), np.float64(math.nextafter(value, INF)), np.False_
    )


# ---------------------------------------------------------------------------------------------
# Arithmetic
# ---------------------------------------------------------------------------------------------


def _at_least_zero(result, holds):
    """``result`` with its lower bound raised to 0 where ``holds`` says the value is ≥ 0.

    Outward rounding of an exact 0 must not make it negative — a sum of squares
    that dips below 0 would make a fractional power of it undefined.
    """
    result.lo = np.where(holds, np.maximum(result.lo, 0.0), result.lo)
    return result


def neg(a):
    """−a of an ``Interval`` (each box of the batch): [−hi, −lo]."""
    return Interval(-a.hi, -a.lo, a.undefined)


def add(a, b):
    """The sum a + b of two ``Interval`` s, widened by ``ARITHMETIC_ULPS``; undefined at ∞ − ∞."""
    # ∞ − ∞ can form at a point where a reaches +∞ and b −∞ (or the reverse).
    undefined = (
        _undefined(a, b) | ((a.hi == INF) & (b.lo == -INF)) | ((a.lo == -INF) & (b.hi == INF))
    )
    return _at_least_zero(
        _make(a.lo + b.lo, a.hi + b.hi, undefined, _empty(a, b), ARITHMETIC_ULPS),
        (a.lo >= 0.0) & (b.lo >= 0.0),
    )


def sub(a, b):
    """The difference a − b of two ``Interval`` s: ``add(a, neg(b))``."""
    return add(a, neg(b))


def mul(a, b):
    """The product a · b of two ``Interval`` s: the endpoint products' hull, widened outward.

    Undefined where one factor contains 0 and the other reaches ±∞ (a point can meet 0·∞).
    """
    # Endpoint products; 0·∞ is 0 for the sets of reals the intervals stand for, but a point
    # evaluation can meet 0·∞ = NaN, which marks the result undefined.
    products = [a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi]
    products = [np.where(np.isnan(p), 0.0, p) for p in products]
    lo = np.minimum(np.minimum(products[0], products[1]), np.minimum(products[2], products[3]))
    hi = np.maximum(np.maximum(products[0], products[1]), np.maximum(products[2], products[3]))
    undefined = (
        _undefined(a, b)
        | (_contains_zero(a) & _has_infinity(b))
        | (_contains_zero(b) & _has_infinity(a))
    )
    same_sign = ((a.lo >= 0.0) & (b.lo >= 0.0)) | ((a.hi <= 0.0) & (b.hi <= 0.0))
    return _at_least_zero(_make(lo, hi, undefined, _empty(a, b), ARITHMETIC_ULPS), same_sign)


def div(a, b):
    """The quotient a / b of two ``Interval`` s: the endpoint quotients' hull, widened outward.

    A divisor containing 0 gives the whole line; undefined where the dividend contains 0 too
    (0/0) or both reach ±∞ (∞/∞).
    """
    # A divisor touching 0 (of either sign) reaches ±∞; 0/0 is NaN.
    through_zero = _contains_zero(b)
    quotients = [a.lo / b.lo, a.lo / b.hi, a.hi / b.lo, a.hi / b.hi]
    # ∞/∞ corners are never the extremes of a/b on a sign-definite divisor: skip them (fmin).
    lo = np.fmin(np.fmin(quotients[0], quotients[1]), np.fmin(quotients[2], quotients[3]))
    hi = np.fmax(np.fmax(quotients[0], quotients[1]), np.fmax(quotients[2], quotients[3]))
    lo = np.where(through_zero, -INF, lo)
    hi = np.where(through_zero, INF, hi)
    undefined = (
        _undefined(a, b)
        | (through_zero & _contains_zero(a))
        | (_has_infinity(a) & _has_infinity(b))
    )
    return _make(lo, hi, undefined, _empty(a, b), ARITHMETIC_ULPS)


def _magnitudes(a):
    """(min |x|, max |x|) over the interval."""
    mag = np.maximum(np.abs(a.lo), np.abs(a.hi))
    mig = np.where(_contains_zero(a), 0.0, np.minimum(np.abs(a.lo), np.abs(a.hi)))
    return mig, mag


def _corners_power(base_lo, base_hi, exp_lo, exp_hi):
    """The least and greatest base^exp over the four corners (bases ≥ 0, NumPy's power)."""
    corners = [
        np.power(base_lo, exp_lo),
        np.power(base_lo, exp_hi),
        np.power(base_hi, exp_lo),
        np.power(base_hi, exp_hi),
    ]
    lo = np.fmin(np.fmin(corners[0], corners[1]), np.fmin(corners[2], corners[3]))
    hi = np.fmax(np.fmax(corners[0], corners[1]), np.fmax(corners[2], corners[3]))
    return lo, hi


def power(a, b):
    """[a]^[b], for every sign of base and exponent."""
    empty = _empty(a, b)
    undefined = _undefined(a, b)
    # Integer exponent (a point): even powers fold the sign, odd ones keep it.
    n = b.lo
    integer = (b.lo == b.hi) & np.isfinite(n) & (np.floor(n) == n)
    odd = integer & (np.mod(n, 2.0) == 1.0)
    mig, mag = _magnitudes(a)
    even_lo = np.where(n >= 0, np.power(mig, n), np.power(mag, n))
    even_hi = np.where(n >= 0, np.power(mag, n), np.power(mig, n))
    odd_lo = np.where(n >= 0, np.power(a.lo, n), np.power(a.hi, n))
    odd_hi = np.where(n >= 0, np.power(a.hi, n), np.power(a.lo, n))
    odd_pole = (n < 0) & _contains_zero(a)
    odd_lo = np.where(odd_pole, -INF, odd_lo)
    odd_hi = np.where(odd_pole, INF, odd_hi)
    int_lo = np.where(n == 0, 1.0, np.where(odd, odd_lo, even_lo))
    int_hi = np.where(n == 0, 1.0, np.where(odd, odd_hi, even_hi))
    # General exponent, non-negative part of the base: extremes at the four corners.
    has_positive = a.hi >= 0.0
    pos_lo, pos_hi = _corners_power(np.maximum(a.lo, 0.0), np.maximum(a.hi, 0.0), b.lo, b.hi)
    # Negative part of the base: real values only at integer exponents, bounded by ±max|a|^b.
    has_negative = a.lo < 0.0
    has_integer = np.floor(b.hi) >= np.ceil(b.lo)
    _, neg_bound = _corners_power(np.maximum(-np.minimum(a.hi, 0.0), 0.0), -a.lo, b.lo, b.hi)
    neg_values = has_negative & has_integer
    gen_lo = np.fmin(
        np.where(has_positive, pos_lo, np.nan), np.where(neg_values, -neg_bound, np.nan)
    )
    gen_hi = np.fmax(
        np.where(has_positive, pos_hi, np.nan), np.where(neg_values, neg_bound, np.nan)
    )
    # A base reaching −∞ with a fractional exponent gives ±∞ or 0 at that point (C99 pow).
    gen_lo = np.where(a.lo == -INF, -INF, gen_lo)
    gen_hi = np.where(a.lo == -INF, INF, gen_hi)
    gen_empty = np.isnan(gen_lo)
    gen_undefined = has_negative
    lo = np.where(integer, int_lo, gen_lo)
    hi = np.where(integer, int_hi, gen_hi)
    undefined = undefined | (~integer & gen_undefined)
    empty = empty | (~integer & gen_empty)
    # Even powers, and any power of a non-negative base, are ≥ 0.
    nonnegative = (integer & ~odd) | (~integer & (a.lo >= 0.0))
    return _at_least_zero(_make(lo, hi, undefined, empty, FUNCTION_ULPS), nonnegative)


# ---------------------------------------------------------------------------------------------
# Functions
# ---------------------------------------------------------------------------------------------


def _increasing(function, a, ulps=FUNCTION_ULPS):
    return _make(function(a.lo), function(a.hi), a.undefined, _empty(a), ulps)


def _decreasing(function, a, ulps=FUNCTION_ULPS):
    return _make(function(a.hi), function(a.lo), a.undefined, _empty(a), ulps)


def _clip(x, low, high):
    """Intersect a (non-empty) result with a range the function provably stays in."""
    return Interval(
        np.where(np.isnan(x.lo), x.lo, np.clip(x.lo, low, high)),
        np.where(np.isnan(x.hi), x.hi, np.clip(x.hi, low, high)),
        x.undefined,
    )


def _contains_periodic(lo, hi, offset, period):
    """Whether offset + k·period lies in [lo, hi] for some integer k (with a rounding margin)."""
    margin = PERIODIC_MARGIN_EPS * EPS * (np.abs(lo) + np.abs(hi) + abs(offset) + period)
    return np.ceil((lo - margin - offset) / period) <= np.floor((hi + margin - offset) / period)


def _sin_cos(a, function, maximum_at, minimum_at):
    lo, hi = a.lo, a.hi
    unbounded = ~np.isfinite(lo) | ~np.isfinite(hi)
    full = (
        unbounded
        | (hi - lo >= 2.0 * math.pi)
        | (np.maximum(np.abs(lo), np.abs(hi)) > PERIODIC_ARGUMENT_LIMIT)
    )
    f_lo, f_hi = function(lo), function(hi)
    low, high = widen(np.minimum(f_lo, f_hi), np.maximum(f_lo, f_hi), FUNCTION_ULPS)
    low = np.where(full | _contains_periodic(lo, hi, minimum_at, 2.0 * math.pi), -1.0, low)
    high = np.where(full | _contains_periodic(lo, hi, maximum_at, 2.0 * math.pi), 1.0, high)
    # sin(±∞) is NaN at a point that reaches infinity.
    return _clip(_make(low, high, a.undefined | unbounded, _empty(a)), -1.0, 1.0)


def _tan(a):
    lo, hi = a.lo, a.hi
    unbounded = ~np.isfinite(lo) | ~np.isfinite(hi)
    full = (
        unbounded
        | (hi - lo >= math.pi)
        | (np.maximum(np.abs(lo), np.abs(hi)) > PERIODIC_ARGUMENT_LIMIT)
        | _contains_periodic(lo, hi, math.pi / 2.0, math.pi)
    )
    low, high = widen(np.tan(lo), np.tan(hi), FUNCTION_ULPS)
    return _make(
        np.where(full, -INF, low), np.where(full, INF, high), a.undefined | unbounded, _empty(a)
    )


def _domain(a, low, high, function, increasing, open_low=False):
    """A monotone function defined on [low, high] (or (low, high] when ``open_low``).

    Outside the domain the point value is NaN: the result is undefined where the interval
    leaves the domain and empty where it lies wholly outside.
    """
    below = (a.lo <= low) if open_low else (a.lo < low)
    outside = (a.hi <= low) if open_low else (a.hi < low)
    outside = outside | (a.lo > high)
    undefined = a.undefined | below | (a.hi > high)
    lo = np.maximum(a.lo, low)
    hi = np.minimum(a.hi, high)
    f_lo, f_hi = function(lo), function(hi)
    if open_low:
        # Values approach f(low+) = −∞ for the logarithms.
        f_lo = np.where(a.lo <= low, -INF, f_lo)
    if not increasing:
        f_lo, f_hi = f_hi, f_lo
    return _make(f_lo, f_hi, undefined, _empty(a) | outside, FUNCTION_ULPS)


def _cosh(a):
    mig, mag = _magnitudes(a)
    return _clip(_make(np.cosh(mig), np.cosh(mag), a.undefined, _empty(a), FUNCTION_ULPS), 1.0, INF)


def _abs(a):
    mig, mag = _magnitudes(a)
    return _make(mig, mag, a.undefined, _empty(a))


def _minimum(a, b):
    return _make(np.minimum(a.lo, b.lo), np.minimum(a.hi, b.hi), _undefined(a, b), _empty(a, b))


def _maximum(a, b):
    return _make(np.maximum(a.lo, b.lo), np.maximum(a.hi, b.hi), _undefined(a, b), _empty(a, b))


def _hypot(a, b):
    a_mig, a_mag = _magnitudes(a)
    b_mig, b_mag = _magnitudes(b)
    out = _make(
        np.hypot(a_mig, b_mig),
        np.hypot(a_mag, b_mag),
        _undefined(a, b),
        _empty(a, b),
        FUNCTION_ULPS,
    )
    return _clip(out, 0.0, INF)


def _atan2(y, x):
    # The angle is continuous on a box that avoids the origin and the cut along x < 0, y = 0;
    # there its extremes are at the corners. Otherwise it spans [−π, π].
    full = _contains_zero(y) & (x.lo <= 0.0)
    corners = [
        np.arctan2(y.lo, x.lo),
        np.arctan2(y.lo, x.hi),
        np.arctan2(y.hi, x.lo),
        np.arctan2(y.hi, x.hi),
    ]
    lo = np.minimum(np.minimum(corners[0], corners[1]), np.minimum(corners[2], corners[3]))
    hi = np.maximum(np.maximum(corners[0], corners[1]), np.maximum(corners[2], corners[3]))
    lo, hi = widen(lo, hi, FUNCTION_ULPS)
    out = _make(
        np.where(full, -PI_UP, lo), np.where(full, PI_UP, hi), _undefined(y, x), _empty(y, x)
    )
    return _clip(out, -PI_UP, PI_UP)


def mod_one_cell(a, b):
    """Where mod(a, b) is continuous over the box, and its values at the two ends of a.

    Continuous means a constant divisor and a dividend within half a period of one cell, where
    mod is a − k·b, increasing, so its endpoint values bound it.

    Returns
    -------
    one_cell : bool ndarray
    r_lo, r_hi : ndarray
        mod at the two ends of a (meaningful where ``one_cell``).
    """
    constant = (
        (b.lo == b.hi) & (b.lo != 0.0) & np.isfinite(b.lo) & np.isfinite(a.lo) & np.isfinite(a.hi)
    )
    width = np.nextafter(a.hi - a.lo, INF)
    r_lo, r_hi = np.mod(a.lo, b.lo), np.mod(a.hi, b.lo)
    return constant & (width <= 0.5 * np.abs(b.lo)) & (r_lo <= r_hi), r_lo, r_hi


def _mod(a, b):
    # NumPy's mod has the sign of b and lies in [0, b] for b > 0 ([b, 0] for b < 0; the closed
    # end is reached by rounding, e.g. mod(−1e-20, 1) = 1). A zero divisor or an infinite
    # dividend gives NaN.
    empty = _empty(a, b) | ((b.lo == 0.0) & (b.hi == 0.0))
    undefined = _undefined(a, b) | _contains_zero(b) | _has_infinity(a)
    lo = np.minimum(b.lo, 0.0)
    hi = np.maximum(b.hi, 0.0)
    one_cell, r_lo, r_hi = mod_one_cell(a, b)
    r_lo, r_hi = widen(r_lo, r_hi, ARITHMETIC_ULPS)
    lo = np.where(one_cell, np.maximum(r_lo, lo), lo)
    hi = np.where(one_cell, np.minimum(r_hi, hi), hi)
    return _make(lo, hi, undefined, empty)


def _sign(a):
    return _make(np.sign(a.lo), np.sign(a.hi), a.undefined, _empty(a))


def _select(c, a, b):
    # The condition is an interval inside {0, 1}: 0 possible where lo = 0, 1 where hi = 1.
    out = _hull(a, b, c.hi == 1.0, c.lo == 0.0)
    empty = _empty(c)
    return _make(out.lo, out.hi, out.undefined | c.undefined, empty | np.isnan(out.lo))


def compare(op, a, b):
    """A comparison as an interval inside {0, 1}, undefined where an operand may be NaN."""
    if op == "<":
        can_true, can_false = a.lo < b.hi, a.hi >= b.lo
    elif op == "<=":
        can_true, can_false = a.lo <= b.hi, a.hi > b.lo
    elif op == ">":
        can_true, can_false = a.hi > b.lo, a.lo <= b.hi
    elif op == ">=":
        can_true, can_false = a.hi >= b.lo, a.lo < b.hi
    else:
        overlap = (a.lo <= b.hi) & (b.lo <= a.hi)
        single = (a.lo == a.hi) & (b.lo == b.hi) & (a.lo == b.lo)
        can_true, can_false = (overlap, ~single) if op == "==" else (~single, overlap)
    lo = np.where(can_false, 0.0, 1.0)
    hi = np.where(can_true, 1.0, 0.0)
    return _make(lo, hi, _undefined(a, b), _empty(a, b))


_UNARY = {
    "sin": lambda a: _sin_cos(a, np.sin, math.pi / 2.0, -math.pi / 2.0),
    "cos": lambda a: _sin_cos(a, np.cos, 0.0, math.pi),
    "tan": _tan,
    "asin": lambda a: _domain(a, -1.0, 1.0, np.arcsin, True),
    "acos": lambda a: _domain(a, -1.0, 1.0, np.arccos, False),
    "atan": lambda a: _clip(_increasing(np.arctan, a), -HALF_PI_UP, HALF_PI_UP),
    "sinh": lambda a: _increasing(np.sinh, a),
    "cosh": _cosh,
    "tanh": lambda a: _clip(_increasing(np.tanh, a), -1.0, 1.0),
    "exp": lambda a: _clip(_increasing(np.exp, a), 0.0, INF),
    "log": lambda a: _domain(a, 0.0, INF, np.log, True, open_low=True),
    "log2": lambda a: _domain(a, 0.0, INF, np.log2, True, open_low=True),
    "log10": lambda a: _domain(a, 0.0, INF, np.log10, True, open_low=True),
    "sqrt": lambda a: _clip(_domain(a, 0.0, INF, np.sqrt, True), 0.0, INF),
    "cbrt": lambda a: _increasing(np.cbrt, a),
    "abs": _abs,
    "sign": _sign,
    "floor": lambda a: _increasing(np.floor, a, 0),
    "ceil": lambda a: _increasing(np.ceil, a, 0),
}


def call(name, args):
    """The interval of a table function (or select) of interval arguments."""
    if name in _UNARY:
        return _UNARY[name](args[0])
    if name == "select":
        return _select(*args)
    if name in ("min", "max"):
        out = args[0]
        for arg in args[1:]:
            out = _minimum(out, arg) if name == "min" else _maximum(out, arg)
        return out
    if name == "clamp":
        a, low, high = args
        return _minimum(_maximum(a, low), high)
    if name == "hypot":
        return _hypot(*args)
    if name == "atan2":
        return _atan2(*args)
    if name == "mod":
        return _mod(*args)
    if name == "pow":
        return power(*args)
    raise AssertionError(name)


_BINARY = {"+": add, "-": sub, "*": mul, "/": div, "^": power}


def _same_variable(left, right):
    """Whether both nodes are the same variable (so their product is a square)."""
    return isinstance(left, Variable) and isinstance(right, Variable) and left.index == right.index


def intervals(program, boxes, parameters):
    """Enclose a post-order program over boxes.

    Parameters
    ----------
    program : list of Node
    boxes : sequence of (ndarray, ndarray)
        Per variable, lower and upper bounds of one broadcast shape S (lo ≤ hi, lo < +inf,
        hi > −inf, no NaN: checked by the caller).
    parameters : dict of str to float

    Returns
    -------
    Interval
        ``lo``, ``hi`` and ``undefined``, of shape S or scalars when F uses no variable.
    """
    stack = []
    with np.errstate(all="ignore"):
        for node in program:
            if isinstance(node, Number):
                stack.append(point(node.value, node.exact))
            elif isinstance(node, Parameter):
                stack.append(point(parameters[node.name]))
            elif isinstance(node, Variable):
                lo, hi = boxes[node.index]
                stack.append(Interval(lo, hi, np.zeros(np.shape(lo), dtype=bool)))
            elif isinstance(node, Negate):
                stack.append(neg(stack.pop()))
            elif isinstance(node, Binary):
                b = stack.pop()
                a = stack.pop()
                if node.op == "*" and _same_variable(*node.children):
                    # x*x is x^2 ≥ 0: the one dependency that is cheap to see and common.
                    stack.append(power(a, point(2.0)))
                else:
                    stack.append(_BINARY[node.op](a, b))
            elif isinstance(node, Compare):
                b = stack.pop()
                stack.append(compare(node.op, stack.pop(), b))
            else:
                count = len(node.children)
                args = stack[-count:]
                del stack[-count:]
                stack.append(call(node.name, args))
    return stack.pop()


__all__ = [
    "Interval",
    "intervals",
    "widen",
    "point",
    "neg",
    "add",
    "sub",
    "mul",
    "div",
    "power",
    "call",
    "compare",
    "mod_one_cell",
]
