"""Vectorised values and forward-mode derivatives of an evaluation tree.

Both walk the tree's nodes in post-order (``syntax.postorder``) with an explicit value stack, so
no recursion depends on the formula. NumPy's floating-point warnings are silenced for the
duration of an evaluation: a domain error is a NaN ("no surface here"), never a warning or an
exception.

Derivatives are exact forward-mode jets: every node carries its value, its first partials and,
when asked, its second partials with respect to the family's variables, propagated by the chain
rule from the rules below (no finite differences). A subtree that does not depend on the
variables carries structural zeros (``None``), so constant exponents and constant bases take the
plain power rule and never multiply a zero by NaN.
"""

import math

import numpy as np

from .syntax import Binary, Compare, Negate, Number, Parameter, Variable

LN2, LN10 = math.log(2.0), math.log(10.0)

# ---------------------------------------------------------------------------------------------
# Values
# ---------------------------------------------------------------------------------------------


def _nan_where(mask, values):
    """``values`` with NaN where ``mask`` holds (scalars stay scalars)."""
    return np.where(mask, np.nan, values)


def power(a, b):
    """a^b in float64 with the language's NaN rule (NaN in any argument gives NaN).

    NumPy's ``power`` turns NaN^0 and 1^NaN into 1; the language keeps NaN ("no surface here").
    Exponent 2 is a square, the common case, which NumPy computes as one rounding.
    """
    if np.ndim(b) == 0 and not math.isnan(b):
        if b == 2.0:
            return np.square(a)
        if b != 0.0:
            return np.power(a, b)
    return _nan_where(np.isnan(a) | np.isnan(b), np.power(a, b))


def _log(function):
    def log(a):
        # log of 0 is NaN by the language's convention (NumPy gives -inf).
        return _nan_where(a == 0.0, function(a))

    return log


def _hypot(a, b):
    # C99 makes hypot(inf, NaN) = inf; the language keeps NaN.
    return _nan_where(np.isnan(a) | np.isnan(b), np.hypot(a, b))


def _reduce(function):
    def reduce(*args):
        out = args[0]
        for arg in args[1:]:
            out = function(out, arg)
        return out

    return reduce


#: Point implementation of every table function (NaN propagates through all of them).
POINT_FUNCTIONS = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "asin": np.arcsin,
    "acos": np.arccos,
    "atan": np.arctan,
    "atan2": np.arctan2,
    "sinh": np.sinh,
    "cosh": np.cosh,
    "tanh": np.tanh,
    "exp": np.exp,
    "log": _log(np.log),
    "log2": _log(np.log2),
    "log10": _log(np.log10),
    "sqrt": np.sqrt,
    "cbrt": np.cbrt,
    "abs": np.abs,
    "sign": np.sign,
    "min": _reduce(np.minimum),
    "max": _reduce(np.maximum),
    "clamp": lambda a, lo, hi: np.minimum(np.maximum(a, lo), hi),
    "hypot": _hypot,
    "floor": np.floor,
    "ceil": np.ceil,
    "mod": np.mod,
    "pow": power,
}

_BINARY = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.divide, "^": power}

_COMPARE = {
    "<": np.less,
    "<=": np.less_equal,
    ">": np.greater,
    ">=": np.greater_equal,
    "==": np.equal,
    "!=": np.not_equal,
}


def compare(op, a, b):
    """A comparison as 1.0 (true), 0.0 (false) or NaN (an operand is NaN: undefined)."""
    return _nan_where(np.isnan(a) | np.isnan(b), _COMPARE[op](a, b).astype(np.float64))


def select(condition, a, b):
    """``a`` where the condition is 1, ``b`` where 0, NaN where it is undefined."""
    return np.where(condition == 1.0, a, np.where(condition == 0.0, b, np.nan))


def values(program, coordinates, parameters):
    """Evaluate a post-order program at points.

    Parameters
    ----------
    program : list of Node
        ``syntax.postorder(tree)``.
    coordinates : sequence of ndarray
        One float64 array per variable, all of one broadcast shape S.
    parameters : dict of str to float

    Returns
    -------
    ndarray or float
        F at every point (shape S), or a float when F uses no variable.
    """
    # Each entry is (value, owned): owned values are temporaries of this evaluation, consumed
    # once by their parent node, so a plain ufunc may overwrite one in place (as NumPy's own
    # temporary elision does for a hand-written expression) instead of allocating a new array.
    stack = []
    with np.errstate(all="ignore"):
        for node in program:
            if isinstance(node, Number):
                stack.append((node.value, False))
            elif isinstance(node, Variable):
                stack.append((coordinates[node.index], False))
            elif isinstance(node, Parameter):
                stack.append((parameters[node.name], False))
            elif isinstance(node, Negate):
                stack.append(_apply(np.negative, [stack.pop()]))
            elif isinstance(node, Binary):
                b = stack.pop()
                a = stack.pop()
                ufunc = _INPLACE_BINARY.get(node.op)
                if ufunc is None and node.op == "^" and np.ndim(b[0]) == 0 and b[0] == 2.0:
                    stack.append(_apply(np.square, [a]))
                elif ufunc is None:
                    stack.append((power(a[0], b[0]), True))
                else:
                    stack.append(_apply(ufunc, [a, b]))
            elif isinstance(node, Compare):
                b = stack.pop()
                stack.append((compare(node.op, stack.pop()[0], b[0]), True))
            else:
                count = len(node.children)
                args = stack[-count:]
                del stack[-count:]
                if node.name == "select":
                    stack.append((select(*[a[0] for a in args]), True))
                elif node.name in _INPLACE_UNARY:
                    stack.append(_apply(POINT_FUNCTIONS[node.name], args))
                else:
                    stack.append((POINT_FUNCTIONS[node.name](*[a[0] for a in args]), True))
    return stack.pop()[0]


_INPLACE_BINARY = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.divide}

#: Table functions that are plain NumPy ufuncs of one argument (safe to write in place).
_INPLACE_UNARY = {
    "sin",
    "cos",
    "tan",
    "asin",
    "acos",
    "atan",
    "sinh",
    "cosh",
    "tanh",
    "exp",
    "sqrt",
    "cbrt",
    "abs",
    "sign",
    "floor",
    "ceil",
}


def _apply(ufunc, args):
    """``ufunc(*values)``, written into an owned float64 argument of the result's shape."""
    values = [a[0] for a in args]
    shape = np.broadcast_shapes(*[np.shape(v) for v in values])
    for value, owned in args:
        if (
            owned
            and isinstance(value, np.ndarray)
            and value.shape == shape
            and value.dtype == np.float64
        ):
            return ufunc(*values, out=value), True
    return ufunc(*values), True


# ---------------------------------------------------------------------------------------------
# Forward-mode jets
# ---------------------------------------------------------------------------------------------


class Jet:
    """A value with its nonzero first partials ``d`` and second partials ``h``.

    ``d`` maps a variable index i to ∂/∂i (an array of shape S or a float), ``h`` maps an
    ordered pair (i, j) to ∂²/∂i∂j (both orders stored). Either is None for a structural zero:
    a subtree free of the variables, or ``h`` when only first derivatives are asked for. Only
    the partials a subtree depends on are carried, so x^2 + y^2 costs no work for ∂/∂z.
    """

    __slots__ = ("v", "d", "h")

    def __init__(self, v, d=None, h=None):
        self.v, self.d, self.h = v, d, h


def _sum(*terms):
    """Sum of the partial maps that are not None (None when all are)."""
    out = None
    for term in terms:
        if term is None:
            continue
        if out is None:
            out = dict(term)
            continue
        for key, value in term.items():
            out[key] = out[key] + value if key in out else value
    return out


def _scale(k, x):
    """The partials of x each times k (None stays None)."""
    return None if x is None else {key: k * value for key, value in x.items()}


def _outer(x, y):
    """The outer product x ⊗ y: the map (i, j) → x_i · y_j (None if either is)."""
    if x is None or y is None:
        return None
    return {(i, j): xi * yj for i, xi in x.items() for j, yj in y.items()}


def _symmetric_outer(x, y):
    """The symmetric outer product x ⊗ y + y ⊗ x."""
    return _sum(_outer(x, y), _outer(y, x))


class _Rules:
    """Chain rules for one derivative order (1: gradients; 2: gradients and Hessians)."""

    def __init__(self, order):
        self.second = order >= 2

    def unary(self, a, v, f1, f2):
        """f(a) with f' = f1 and f'' = f2 evaluated at a."""
        d = _scale(f1, a.d)
        h = None
        if self.second:
            h = _sum(_scale(f1, a.h), _scale(f2, _outer(a.d, a.d)))
        return Jet(v, d, h)

    def binary(self, a, b, v, ga, gb, gaa, gab, gbb):
        """g(a, b) from its partials; terms of a structurally constant argument vanish."""
        d = _sum(
            _scale(ga, a.d) if a.d is not None else None,
            _scale(gb, b.d) if b.d is not None else None,
        )
        h = None
        if self.second:
            h = _sum(
                _scale(ga, a.h) if a.d is not None else None,
                _scale(gb, b.h) if b.d is not None else None,
                _scale(gaa, _outer(a.d, a.d)) if a.d is not None else None,
                _scale(gab, _symmetric_outer(a.d, b.d)),
                _scale(gbb, _outer(b.d, b.d)) if b.d is not None else None,
            )
        return Jet(v, d, h)

    # --- arithmetic ------------------------------------------------------------------------
    def add(self, a, b):
        return Jet(a.v + b.v, _sum(a.d, b.d), _sum(a.h, b.h))

    def neg(self, a):
        return Jet(-a.v, _scale(-1.0, a.d), _scale(-1.0, a.h))

    def sub(self, a, b):
        return self.add(a, self.neg(b))

    def mul(self, a, b):
        d = _sum(_scale(b.v, a.d), _scale(a.v, b.d))
        h = None
        if self.second:
            h = _sum(_scale(b.v, a.h), _scale(a.v, b.h), _symmetric_outer(a.d, b.d))
        return Jet(a.v * b.v, d, h)

    def div(self, a, b):
        # q = a / b, so a = q·b: dq = (da − q·db) / b, hq = (ha − q·hb − dq⊗db − db⊗dq) / b.
        q = a.v / b.v
        d = _scale(1.0 / b.v, _sum(a.d, _scale(-q, b.d)))
        h = None
        if self.second:
            h = _scale(
                1.0 / b.v, _sum(a.h, _scale(-q, b.h), _scale(-1.0, _symmetric_outer(d, b.d)))
            )
        return Jet(q, d, h)

    def pow(self, a, b):
        v = power(a.v, b.v)
        if b.d is None:
            # Constant exponent c: the power rule c·a^(c−1), c(c−1)·a^(c−2).
            c = b.v
            if np.ndim(c) == 0 and c == 0.0:
                return Jet(v)
            if np.ndim(c) == 0 and c == 1.0:
                return Jet(v, a.d, a.h)
            if np.ndim(c) == 0 and c == 2.0:
                return self.unary(a, v, 2.0 * a.v, 2.0)
            f1 = c * power(a.v, c - 1.0)
            f2 = c * (c - 1.0) * power(a.v, c - 2.0) if self.second else None
            return self.unary(a, v, f1, f2)
        # Variable exponent: a^b = exp(b·ln a) (derivatives NaN where a < 0). The partials
        # are formed from v = a^b as v·(b/a·da + ln a·db): a^(b−1) would round b − 1 and
        # amplify that by |ln a|, and the factor b·a^(b−1) alone can overflow where the
        # product with da does not (the interval forward mode uses the same association).
        ln_a = np.log(a.v)
        first = _scale(v, _sum(_scale(b.v / a.v, a.d), _scale(ln_a, b.d)))
        a2 = a.v * a.v
        gaa = v * b.v * (b.v - 1.0) / a2
        gab = v * (1.0 + b.v * ln_a) / a.v
        gbb = v * ln_a * ln_a
        zero_base = a.v == 0.0
        if np.any(zero_base):
            # At a = 0 the quotients are 0/0: use the power-rule forms there.
            a_b1 = power(a.v, b.v - 1.0)
            plain = _sum(_scale(b.v * a_b1, a.d), _scale(v * ln_a, b.d))
            first = {key: np.where(zero_base, plain[key], first[key]) for key in first}
            gaa = np.where(zero_base, b.v * (b.v - 1.0) * power(a.v, b.v - 2.0), gaa)
            gab = np.where(zero_base, a_b1 * (1.0 + b.v * ln_a), gab)
        jet = self.binary(a, b, v, v * b.v / a.v, v * ln_a, gaa, gab, gbb)
        return Jet(v, first, jet.h)

    # --- choices ---------------------------------------------------------------------------
    def where(self, mask, a, b, v):
        """Jet of ``a`` where mask holds, else ``b``, with value ``v``."""

        def pick(x, y):
            if x is None and y is None:
                return None
            x, y = x or {}, y or {}
            return {
                key: np.where(mask, x.get(key, 0.0), y.get(key, 0.0)) for key in set(x) | set(y)
            }

        return Jet(v, pick(a.d, b.d), pick(a.h, b.h))

    def minimum(self, a, b):
        return self.where(a.v <= b.v, a, b, np.minimum(a.v, b.v))

    def maximum(self, a, b):
        return self.where(a.v >= b.v, a, b, np.maximum(a.v, b.v))

    # --- the function table ----------------------------------------------------------------
    def call(self, name, args):
        if name == "select":
            c, a, b = args
            return self.where(c.v == 1.0, a, b, select(c.v, a.v, b.v))
        if name in ("min", "max"):
            out = args[0]
            for arg in args[1:]:
                out = self.minimum(out, arg) if name == "min" else self.maximum(out, arg)
            return out
        if name == "clamp":
            a, lo, hi = args
            return self.minimum(self.maximum(a, lo), hi)
        if name == "pow":
            return self.pow(*args)
        if len(args) == 2:
            return self.call2(name, *args)
        a = args[0]
        x = a.v
        if name in ("sign", "floor", "ceil"):
            v = POINT_FUNCTIONS[name](x)
            return Jet(v, _scale(0.0 * x, a.d), _scale(0.0 * x, a.h))
        f1, f2 = _UNARY_RULES[name](x)
        return self.unary(a, POINT_FUNCTIONS[name](x), f1, f2)

    def call2(self, name, a, b):
        x, y = a.v, b.v
        if name == "atan2":
            # atan2(y=a, x=b): ∂/∂a = b/r², ∂/∂b = −a/r².
            r2 = x * x + y * y
            r4 = r2 * r2
            return self.binary(
                a,
                b,
                np.arctan2(x, y),
                y / r2,
                -x / r2,
                -2.0 * x * y / r4,
                (x * x - y * y) / r4,
                2.0 * x * y / r4,
            )
        if name == "hypot":
            r = _hypot(x, y)
            r3 = r * r * r
            return self.binary(a, b, r, x / r, y / r, y * y / r3, -x * y / r3, x * x / r3)
        if name == "mod":
            # mod(a, b) = a − b·floor(a/b): ∂/∂a = 1, ∂/∂b = −floor(a/b), no curvature.
            return self.binary(a, b, np.mod(x, y), 1.0, -np.floor(x / y), 0.0, 0.0, 0.0)
        raise AssertionError(name)


#: (f'(x), f''(x)) of every one-argument function with a derivative.
_UNARY_RULES = {
    "sin": lambda x: (np.cos(x), -np.sin(x)),
    "cos": lambda x: (-np.sin(x), -np.cos(x)),
    "tan": lambda x: (lambda t: (1.0 + t * t, 2.0 * t * (1.0 + t * t)))(np.tan(x)),
    "asin": lambda x: (1.0 / np.sqrt(1.0 - x * x), x / (1.0 - x * x) ** 1.5),
    "acos": lambda x: (-1.0 / np.sqrt(1.0 - x * x), -x / (1.0 - x * x) ** 1.5),
    "atan": lambda x: (1.0 / (1.0 + x * x), -2.0 * x / (1.0 + x * x) ** 2),
    "sinh": lambda x: (np.cosh(x), np.sinh(x)),
    "cosh": lambda x: (np.sinh(x), np.cosh(x)),
    "tanh": lambda x: (lambda t: (1.0 - t * t, -2.0 * t * (1.0 - t * t)))(np.tanh(x)),
    "exp": lambda x: (lambda v: (v, v))(np.exp(x)),
    "log": lambda x: (1.0 / x, -1.0 / (x * x)),
    "log2": lambda x: (1.0 / (x * LN2), -1.0 / (x * x * LN2)),
    "log10": lambda x: (1.0 / (x * LN10), -1.0 / (x * x * LN10)),
    "sqrt": lambda x: (lambda s: (0.5 / s, -0.25 / (x * s)))(np.sqrt(x)),
    "cbrt": lambda x: (lambda c: (1.0 / (3.0 * c * c), -2.0 / (9.0 * c**5)))(np.cbrt(x)),
    "abs": lambda x: (np.sign(x), 0.0 * x),
}


def jets(program, coordinates, parameters, order):
    """Values and derivatives of a post-order program at points.

    Parameters
    ----------
    program : list of Node
    coordinates : sequence of ndarray
        One float64 array per variable, all of one broadcast shape S.
    parameters : dict of str to float
    order : {1, 2}
        1 for first partials, 2 for first and second.

    Returns
    -------
    Jet
        ``v`` of shape S (or a float); ``d`` maps a variable index to its partial and ``h`` a
        pair of indices to the second partial, each an array broadcasting to S or a float;
        missing entries (or None) are identically zero.
    """
    rules = _Rules(order)
    stack = []
    with np.errstate(all="ignore"):
        for node in program:
            if isinstance(node, Number):
                stack.append(Jet(node.value))
            elif isinstance(node, Parameter):
                stack.append(Jet(parameters[node.name]))
            elif isinstance(node, Variable):
                stack.append(Jet(coordinates[node.index], {node.index: 1.0}))
            elif isinstance(node, Negate):
                stack.append(rules.neg(stack.pop()))
            elif isinstance(node, Binary):
                b = stack.pop()
                a = stack.pop()
                op = node.op
                stack.append(
                    rules.add(a, b)
                    if op == "+"
                    else rules.sub(a, b)
                    if op == "-"
                    else rules.mul(a, b)
                    if op == "*"
                    else rules.div(a, b)
                    if op == "/"
                    else rules.pow(a, b)
                )
            elif isinstance(node, Compare):
                b = stack.pop()
                stack.append(Jet(compare(node.op, stack.pop().v, b.v)))
            else:
                count = len(node.children)
                args = stack[-count:]
                del stack[-count:]
                stack.append(rules.call(node.name, args))
    return stack.pop()


__all__ = ["values", "jets", "Jet", "power", "compare", "select", "POINT_FUNCTIONS"]
