"""An independent mpmath evaluator of formula trees: the high-precision reference of the tests.

It follows the language's meaning (real arithmetic, NaN outside a function's domain) but shares
no code with ``core.formula.evaluate``: only the tree's node classes.
"""

import mpmath

from core.formula.syntax import Binary, Call, Compare, Negate, Number, Parameter, Variable

NAN = mpmath.mpf("nan")


def _real(function):
    """mpmath's function, NaN where it would leave the reals."""

    def f(*args):
        if any(mpmath.isnan(a) for a in args):
            return NAN
        value = function(*args)
        if isinstance(value, mpmath.mpc):
            return NAN
        return value

    return f


def _log(base):
    def f(a):
        if mpmath.isnan(a) or a <= 0:
            return NAN
        return mpmath.log(a) if base is None else mpmath.log(a, base)

    return f


def _power(a, b):
    if mpmath.isnan(a) or mpmath.isnan(b):
        return NAN
    if a < 0 and b != mpmath.floor(b):
        return NAN
    if a == 0 and b < 0:
        return mpmath.inf
    return mpmath.power(a, b)


def _mod(a, b):
    if b == 0 or mpmath.isinf(a):
        return NAN
    if mpmath.isinf(b):
        return a if (a >= 0) == (b > 0) or a == 0 else b
    # Enough bits for the integer quotient of a huge a by a small b to be exact.
    bits = int(max(0, mpmath.log(abs(a / b) + 1, 2))) + mpmath.mp.prec + 64
    with mpmath.workprec(bits):
        return +(a - b * mpmath.floor(a / b))


def _sign(a):
    return mpmath.sign(a)


def _domain(function, low, high):
    def f(a):
        if mpmath.isnan(a) or a < low or a > high:
            return NAN
        return function(a)

    return f


FUNCTIONS = {
    "sin": _real(mpmath.sin),
    "cos": _real(mpmath.cos),
    "tan": _real(mpmath.tan),
    "asin": _domain(mpmath.asin, -1, 1),
    "acos": _domain(mpmath.acos, -1, 1),
    "atan": _real(mpmath.atan),
    "atan2": _real(mpmath.atan2),
    "sinh": _real(mpmath.sinh),
    "cosh": _real(mpmath.cosh),
    "tanh": _real(mpmath.tanh),
    "exp": _real(mpmath.exp),
    "log": _log(None),
    "log2": _log(2),
    "log10": _log(10),
    "sqrt": _domain(mpmath.sqrt, 0, mpmath.inf),
    "cbrt": _real(lambda a: mpmath.sign(a) * mpmath.cbrt(abs(a))),
    "abs": _real(abs),
    "sign": _real(_sign),
    "min": _real(lambda *a: min(a)),
    "max": _real(lambda *a: max(a)),
    "clamp": _real(lambda a, lo, hi: min(max(a, lo), hi)),
    "hypot": _real(mpmath.hypot),
    "floor": _real(mpmath.floor),
    "ceil": _real(mpmath.ceil),
    "mod": _real(_mod),
    "pow": _power,
}

_COMPARE = {
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
    "==": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
}


def evaluate(node, point, parameters):
    """The formula tree at one point, in mpmath at the current precision.

    Parameters
    ----------
    node : core.formula.syntax.Node
    point : sequence of mpf
        One value per variable.
    parameters : Mapping of str to float

    Returns
    -------
    mpf
        NaN where the language defines NaN; comparisons give 1, 0 or NaN.
    """
    if isinstance(node, Number):
        if node.exact:
            return mpmath.mpf(node.value)
        # pi, e and tau are the exact constants; inexact decimal literals their decimal value.
        for _name, value in (("pi", mpmath.pi), ("e", mpmath.e), ("tau", 2 * mpmath.pi)):
            if node.value == float(value):
                return +value
        return mpmath.mpf(repr(node.value))
    if isinstance(node, Variable):
        return point[node.index]
    if isinstance(node, Parameter):
        return mpmath.mpf(parameters[node.name])
    args = [evaluate(child, point, parameters) for child in node.children]
    if isinstance(node, Negate):
        return -args[0]
    if isinstance(node, Binary):
        a, b = args
        if mpmath.isnan(a) or mpmath.isnan(b):
            return NAN
        if node.op == "+":
            return a + b
        if node.op == "-":
            return a - b
        if node.op == "*":
            return a * b
        if node.op == "/":
            if b == 0:
                return NAN if a == 0 else mpmath.inf * mpmath.sign(a)
            return a / b
        return _power(a, b)
    if isinstance(node, Compare):
        a, b = args
        if mpmath.isnan(a) or mpmath.isnan(b):
            return NAN
        return mpmath.mpf(1 if _COMPARE[node.op](a, b) else 0)
    assert isinstance(node, Call)
    if node.name == "select":
        c, a, b = args
        return NAN if mpmath.isnan(c) else (a if c == 1 else b)
    return FUNCTIONS[node.name](*args)
