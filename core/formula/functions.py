"""The fixed function table and the constants of the formula language.

Only these names can be called; each evaluator (values, derivatives, intervals) implements
exactly this table and nothing else.
"""

import math
from collections import namedtuple

#: One table entry: ``arity`` is (fewest, most) arguments, most None for "any number";
#: ``summary`` is the one-line meaning, domain and NaN convention shown in the documentation.
Function = namedtuple("Function", ["arity", "summary"])

FUNCTIONS = {
    "sin": Function((1, 1), "sine (radians)"),
    "cos": Function((1, 1), "cosine (radians)"),
    "tan": Function((1, 1), "tangent (radians); ±inf-sized near its poles"),
    "asin": Function((1, 1), "arcsine; NaN outside [-1, 1]"),
    "acos": Function((1, 1), "arccosine; NaN outside [-1, 1]"),
    "atan": Function((1, 1), "arctangent, in (-pi/2, pi/2)"),
    "atan2": Function((2, 2), "atan2(y, x): angle of (x, y) in [-pi, pi]"),
    "sinh": Function((1, 1), "hyperbolic sine"),
    "cosh": Function((1, 1), "hyperbolic cosine"),
    "tanh": Function((1, 1), "hyperbolic tangent"),
    "exp": Function((1, 1), "e^a; inf on overflow"),
    "log": Function((1, 1), "natural logarithm; NaN for a <= 0"),
    "log2": Function((1, 1), "base-2 logarithm; NaN for a <= 0"),
    "log10": Function((1, 1), "base-10 logarithm; NaN for a <= 0"),
    "sqrt": Function((1, 1), "square root; NaN for a < 0"),
    "cbrt": Function((1, 1), "real cube root (negative for negative a)"),
    "abs": Function((1, 1), "absolute value"),
    "sign": Function((1, 1), "-1, 0 or 1"),
    "min": Function((2, None), "smallest argument (two or more)"),
    "max": Function((2, None), "largest argument (two or more)"),
    "clamp": Function((3, 3), "clamp(a, lo, hi) = min(max(a, lo), hi)"),
    "hypot": Function((2, 2), "sqrt(a^2 + b^2) without overflow"),
    "floor": Function((1, 1), "largest integer <= a"),
    "ceil": Function((1, 1), "smallest integer >= a"),
    "mod": Function((2, 2), "mod(a, b) = a - b*floor(a/b), the sign of b; NaN for b = 0"),
    "pow": Function((2, 2), "pow(a, b) = a^b"),
}

#: The named constants, as float64 (each is inexact: intervals widen it by one ulp).
CONSTANTS = {"pi": math.pi, "e": math.e, "tau": math.tau}


def arity_text(low, high):
    """'1 argument', '2 or more arguments', '3 arguments'."""
    if high is None:
        return f"{low} or more arguments"
    return f"{low} argument" if low == high == 1 else f"{low} arguments"
