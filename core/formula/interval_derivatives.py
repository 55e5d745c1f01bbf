"""Interval enclosures of the first partials of a tree over boxes (interval forward mode).

Each node carries its value interval and, per variable it depends on, an interval enclosing
that partial derivative at every point of the box where it exists, propagated by the same
chain rules as ``evaluate`` but in outward-rounded interval arithmetic (``intervals``).

The enclosure is a mean-value bound: for any two points p, q of a box on which F is defined,
F(p) − F(q) ∈ Σᵢ (pᵢ − qᵢ)·[∂ᵢF]. Kinks (abs, min, max, clamp, hypot at 0) are continuous, so
the hull of the one-sided derivatives serves. Jumps are not: where a box may contain a jump of
floor, ceil, sign, mod, the branch cut of atan2 or a switch of select's condition, the partials
of that node are [−∞, ∞], so no caller (interval Newton, a Lipschitz test) is misled by a zero
derivative across a step.
"""

import math

import numpy as np

from . import intervals as I
from .syntax import Binary, Compare, Negate, Number, Parameter, Variable

LN2, LN10 = math.log(2.0), math.log(10.0)


class IJet:
    """A value Interval ``v`` and a map ``d`` from variable index to a partial's Interval."""

    __slots__ = ("v", "d")

    def __init__(self, v, d=None):
        self.v, self.d = v, d or {}


def _merge(a, b, combine, only_a, only_b):
    out = {}
    for key in set(a) | set(b):
        if key in a and key in b:
            out[key] = combine(a[key], b[key])
        elif key in a:
            out[key] = only_a(a[key])
        else:
            out[key] = only_b(b[key])
    return out


def _scale(k, d):
    """Interval k times every partial."""
    return {key: I.mul(k, value) for key, value in d.items()}


def _chain(v, f1, a):
    """f(a) with the interval f1 ⊇ f'(a)."""
    return IJet(v, _scale(f1, a.d))


def _jump(v, d, may_jump):
    """Partials [−∞, ∞] where the box may hold a jump."""
    out = {}
    for key, value in d.items():
        out[key] = I.Interval(
            np.where(may_jump, -np.inf, value.lo),
            np.where(may_jump, np.inf, value.hi),
            np.asarray(value.undefined, dtype=bool),
        )
    return IJet(v, out)


def _constant_jets(v, d_like, may_jump):
    """A piecewise-constant function: partials 0, or [−∞, ∞] across a jump."""
    lo = np.where(may_jump, -np.inf, 0.0)
    hi = np.where(may_jump, np.inf, 0.0)
    return IJet(v, {key: I.Interval(lo, hi, np.zeros(np.shape(lo), bool)) for key in d_like})


def _add(a, b):
    return IJet(I.add(a.v, b.v), _merge(a.d, b.d, I.add, lambda x: x, lambda y: y))


def _neg(a):
    return IJet(I.neg(a.v), {key: I.neg(value) for key, value in a.d.items()})


def _mul(a, b):
    d = _merge(_scale(b.v, a.d), _scale(a.v, b.d), I.add, lambda x: x, lambda y: y)
    return IJet(I.mul(a.v, b.v), d)


def _div(a, b):
    q = I.div(a.v, b.v)
    # dq = (da − q·db) / b
    numerator = _merge(a.d, _scale(q, b.d), I.sub, lambda x: x, I.neg)
    return IJet(q, {key: I.div(value, b.v) for key, value in numerator.items()})


def _power(a, b):
    v = I.power(a.v, b.v)
    if not b.d:
        # Constant exponent c: c·a^(c−1).
        c_lo, c_hi = b.v.lo, b.v.hi
        if np.ndim(c_lo) == 0 and c_lo == c_hi and c_lo == 0.0:
            return IJet(v)
        c_minus_1 = I.sub(b.v, I.point(1.0))
        # An integer exponent c − 1 is exact: keep it a point, so that power() folds the sign
        # of a negative base (widened, it is a fractional exponent and 2z over z < 0 becomes
        # [−2|z|, 2|z|]).
        integer = (c_lo == c_hi) & (np.floor(c_lo) == c_lo) & (np.abs(c_lo) < 2.0**52)
        c_minus_1 = I.Interval(
            np.where(integer, c_lo - 1.0, c_minus_1.lo),
            np.where(integer, c_lo - 1.0, c_minus_1.hi),
            c_minus_1.undefined,
        )
        return _chain(v, I.mul(b.v, I.power(a.v, c_minus_1)), a)
    # Variable exponent: d(a^b) = a^b·(db·ln a + b·da/a).
    ln_a = I.call("log", [a.v])
    terms = _merge(_scale(I.div(b.v, a.v), a.d), _scale(ln_a, b.d), I.add, lambda x: x, lambda y: y)
    return IJet(v, _scale(v, terms))


def _one_over(x):
    return I.div(I.point(1.0), x)


def _unary(name, a):
    x = a.v
    v = I.call(name, [x])
    if name in ("sign", "floor", "ceil"):
        if name == "sign":
            may_jump = I._contains_zero(x)
        elif name == "floor":
            may_jump = np.floor(x.lo) != np.floor(x.hi)
        else:
            may_jump = np.ceil(x.lo) != np.ceil(x.hi)
        return _constant_jets(v, a.d, may_jump)
    one = I.point(1.0)
    if name == "sin":
        f1 = I.call("cos", [x])
    elif name == "cos":
        f1 = I.neg(I.call("sin", [x]))
    elif name == "tan":
        f1 = I.add(one, I.power(v, I.point(2.0)))
    elif name in ("asin", "acos"):
        f1 = _one_over(I.call("sqrt", [I.sub(one, I.power(x, I.point(2.0)))]))
        f1 = f1 if name == "asin" else I.neg(f1)
    elif name == "atan":
        f1 = _one_over(I.add(one, I.power(x, I.point(2.0))))
    elif name == "sinh":
        f1 = I.call("cosh", [x])
    elif name == "cosh":
        f1 = I.call("sinh", [x])
    elif name == "tanh":
        f1 = I.sub(one, I.power(v, I.point(2.0)))
    elif name == "exp":
        f1 = v
    elif name == "log":
        f1 = _one_over(x)
    elif name == "log2":
        f1 = _one_over(I.mul(x, I.point(LN2, exact=False)))
    elif name == "log10":
        f1 = _one_over(I.mul(x, I.point(LN10, exact=False)))
    elif name == "sqrt":
        f1 = I.div(I.point(0.5), v)
    elif name == "cbrt":
        f1 = _one_over(I.mul(I.point(3.0), I.power(v, I.point(2.0))))
    elif name == "abs":
        f1 = I.call("sign", [x])
    else:
        raise AssertionError(name)
    return _chain(v, f1, a)


def _choose(a, b, take_a, take_b, v):
    """Partials of a function equal to a where only take_a, b where only take_b, else either."""
    out = {}
    for key in set(a.d) | set(b.d):
        zero = I.point(0.0)
        da, db = a.d.get(key, zero), b.d.get(key, zero)
        lo = np.fmin(np.where(take_a, da.lo, np.nan), np.where(take_b, db.lo, np.nan))
        hi = np.fmax(np.where(take_a, da.hi, np.nan), np.where(take_b, db.hi, np.nan))
        out[key] = I.Interval(lo, hi, (take_a & da.undefined) | (take_b & db.undefined))
    return IJet(v, out)


def _minimum(a, b, is_min=True):
    v = I.call("min" if is_min else "max", [a.v, b.v])
    if is_min:
        only_a, only_b = a.v.hi < b.v.lo, b.v.hi < a.v.lo
    else:
        only_a, only_b = a.v.lo > b.v.hi, b.v.lo > a.v.hi
    return _choose(a, b, ~only_b, ~only_a, v)


def _call(name, args):
    if name == "select":
        c, a, b = args
        v = I.call("select", [c.v, a.v, b.v])
        take_a, take_b = c.v.hi == 1.0, c.v.lo == 0.0
        out = _choose(a, b, take_a, take_b, v)
        # The condition may switch inside the box: a jump in every variable it depends on.
        d = dict(out.d)
        for key, value in c.d.items():
            d.setdefault(key, value)
        return _jump(v, d, take_a & take_b)
    if name in ("min", "max"):
        out = args[0]
        for arg in args[1:]:
            out = _minimum(out, arg, name == "min")
        return out
    if name == "clamp":
        a, low, high = args
        return _minimum(_minimum(a, low, False), high, True)
    if name == "pow":
        return _power(*args)
    if name == "hypot":
        a, b = args
        v = I.call("hypot", [a.v, b.v])
        # ∂ = a/r, b/r: each in [−1, 1] wherever it exists (r > 0), so intersect with it.
        ga = _clip_unit(I.div(a.v, v))
        gb = _clip_unit(I.div(b.v, v))
        d = _merge(_scale(ga, a.d), _scale(gb, b.d), I.add, lambda x: x, lambda y: y)
        return IJet(v, d)
    if name == "atan2":
        y, x = args
        v = I.call("atan2", [y.v, x.v])
        r2 = I.add(I.power(y.v, I.point(2.0)), I.power(x.v, I.point(2.0)))
        d = _merge(
            _scale(I.div(x.v, r2), y.d),
            _scale(I.neg(I.div(y.v, r2)), x.d),
            I.add,
            lambda p: p,
            lambda q: q,
        )
        cut = I._contains_zero(y.v) & (x.v.lo <= 0.0)
        return _jump(v, d, cut)
    if name == "mod":
        a, b = args
        v = I.call("mod", [a.v, b.v])
        one_cell, _, _ = I.mod_one_cell(a.v, b.v)
        # Within one cell mod is a − k·b with k constant: ∂ = da − k·db.
        k = I.call("floor", [I.div(a.v, b.v)])
        d = _merge(a.d, _scale(k, b.d), I.sub, lambda p: p, I.neg)
        return _jump(v, d, ~one_cell)
    return _unary(name, args[0])


def _clip_unit(x):
    return I.Interval(
        np.where(np.isnan(x.lo), -1.0, np.clip(x.lo, -1.0, 1.0)),
        np.where(np.isnan(x.hi), 1.0, np.clip(x.hi, -1.0, 1.0)),
        x.undefined,
    )


_BINARY = {"+": _add, "-": lambda a, b: _add(a, _neg(b)), "*": _mul, "/": _div, "^": _power}


def interval_jets(program, boxes, parameters):
    """Enclose a post-order program and its first partials over boxes.

    Parameters
    ----------
    program : list of Node
    boxes : sequence of (ndarray, ndarray)
        Per variable, lower and upper bounds of one broadcast shape S (checked by the caller).
    parameters : dict of str to float

    Returns
    -------
    IJet
        ``v`` the value Interval; ``d`` maps a variable index to its partial's Interval
        (missing: identically zero).
    """
    stack = []
    with np.errstate(all="ignore"):
        for node in program:
            if isinstance(node, Number):
                stack.append(IJet(I.point(node.value, node.exact)))
            elif isinstance(node, Parameter):
                stack.append(IJet(I.point(parameters[node.name])))
            elif isinstance(node, Variable):
                lo, hi = boxes[node.index]
                value = I.Interval(lo, hi, np.zeros(np.shape(lo), dtype=bool))
                stack.append(IJet(value, {node.index: I.point(1.0)}))
            elif isinstance(node, Negate):
                stack.append(_neg(stack.pop()))
            elif isinstance(node, Binary):
                b = stack.pop()
                a = stack.pop()
                if node.op == "*" and I._same_variable(*node.children):
                    stack.append(_power(a, IJet(I.point(2.0))))
                else:
                    stack.append(_BINARY[node.op](a, b))
            elif isinstance(node, Compare):
                b = stack.pop()
                a = stack.pop()
                # No derivative, but the variables it depends on: a switch of select jumps.
                value = I.compare(node.op, a.v, b.v)
                everywhere = np.ones(np.shape(value.lo), dtype=bool)
                stack.append(
                    _jump(
                        value,
                        _merge(a.d, b.d, lambda p, q: p, lambda p: p, lambda q: q),
                        everywhere,
                    )
                )
            else:
                count = len(node.children)
                args = stack[-count:]
                del stack[-count:]
                stack.append(_call(node.name, args))
            stack[-1] = _unbounded(stack[-1])
    return stack.pop()


def _unbounded(jet):
    """Partials [−∞, ∞] where the value's enclosure is unbounded.

    A function continuous on a closed box is bounded there, so an unbounded enclosure may hide
    a pole (1/x, tan) across which F jumps from −∞ to +∞; no finite slope bounds that.
    """
    if not jet.d:
        return jet
    return _jump(jet.v, jet.d, (jet.v.lo == -np.inf) | (jet.v.hi == np.inf))
