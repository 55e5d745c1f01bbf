"""A safe expression language for user formulas: F(x, y, z) and P(u, v).

A formula is data, not code: it is read by this package's own tokenizer and Pratt parser
(``syntax``) into an immutable evaluation tree, and evaluated by walking that tree. Python's
``eval``, ``exec``, ``compile`` and ``ast`` never see the text, so a formula stored in a .blend
file by a stranger can compute numbers and nothing else.

Usage
-----
>>> import numpy as np
>>> from core.formula import parse
>>> f = parse("x^2 + y^2 + z^2 - r^2", variables=("x", "y", "z"), parameters={"r": 1.0})
>>> f(np.array([0.0, 2.0]), 0.0, 0.0)                 # arrays in, broadcast, arrays out
array([-1.,  3.])
>>> value, grad = f.gradient([1.0], [2.0], [2.0])     # exact forward-mode derivatives
>>> grad
array([[2., 4., 4.]])
>>> box = f.interval((0.0, 0.5), (0.0, 0.5), (0.0, 0.5))   # guaranteed enclosure over a box
>>> bool(box.lo <= -1.0 and box.hi >= -0.25 and not box.undefined)
True
>>> bounds = f.interval_gradient((0.5, 1.0), (0.0, 0.0), (0.0, 0.0))
>>> bounds.hi                                         # ∂F/∂x, ∂F/∂y, ∂F/∂z ≤ these
array([2.e+000, 9.e-323, 9.e-323])
>>> f.with_parameters(r=2.0)(0.0, 0.0, 0.0)           # new values, same tree, no re-parse
array(-4.)
>>> parse("x + y*sinn(z)")
Traceback (most recent call last):
    ...
core.formula.errors.FormulaError: unknown function 'sinn' at column 7; did you mean 'sin'?

Grammar
-------
::

    formula    := comparison
    comparison := sum [("<" | "<=" | ">" | ">=" | "==" | "!=") sum]   (only as select's condition)
    sum        := product (("+" | "-") product)*
    product    := unary (("*" | "/") unary)*
    unary      := ("-" | "+") unary | power
    power      := atom [("^" | "**") unary]                           (right-associative)
    atom       := number | name | name "(" [formula ("," formula)*] ")" | "(" formula ")"
    number     := digits ["." digits] [("e" | "E") ["+" | "-"] digits]  |  "." digits ...
    name       := ASCII letter (letter | digit | "_")*

Precedence is Python's: ``-x^2`` is ``-(x^2)``, ``2^-x`` is ``2^(-x)``, ``2^3^2`` is
``2^(3^2) = 512``. Comparisons do not chain and are allowed only as the first argument of
``select(cond, a, b)`` (a where cond holds, else b). Names are the caller's variables, the
parameters, the constants ``pi``, ``e``, ``tau``, and the functions below. Only printable ASCII
and whitespace are accepted; there is no attribute access, subscript, string, keyword argument,
assignment, lambda, comprehension or any call outside the table. Implicit multiplication
(``2x``) is an error that says to write ``*``.

Functions
---------
``sin cos tan asin acos atan atan2(y, x) sinh cosh tanh exp log log2 log10 sqrt cbrt abs sign
min(a, b, ...) max(a, b, ...) clamp(a, lo, hi) hypot(a, b) floor ceil mod(a, b) pow(a, b)``
and ``select(cond, a, b)``; ``FUNCTIONS`` holds each one's arity and meaning.

Numbers and NaN
---------------
All arithmetic is IEEE float64: ``9^9^9`` is ``inf``, never a big integer; ``1/0`` is ``inf``.
NaN means "no surface here": ``sqrt`` of a negative, ``log`` of 0 or a negative, ``asin`` and
``acos`` outside [-1, 1], ``0/0``, ``mod(a, 0)``, a negative base to a non-integer power,
``inf - inf``. NaN is never an exception and no NumPy warning escapes. NaN in any argument makes
every operator and function NaN (even ``pow(NaN, 0)`` and ``hypot(inf, NaN)``); a comparison
with a NaN operand is undefined and makes its ``select`` NaN.

Evaluation modes (one tree)
---------------------------
- ``Formula.values`` / calling the formula: vectorised values over broadcasting arrays.
- ``Formula.gradient`` and ``Formula.hessian``: exact first and second partials by forward-mode
  jets (chain rule per node; no finite differences). Derivatives of ``floor``, ``ceil``,
  ``sign`` are 0, of ``abs`` at 0 is 0, of ``min``/``max``/``clamp``/``select`` follow the
  chosen argument; a variable exponent is differentiated as ``exp(b·log a)``.
- ``Formula.interval``: guaranteed enclosures over boxes by interval arithmetic with outward
  rounding; ``Enclosure.undefined`` flags boxes where F may be NaN (see ``intervals``).
- ``Formula.interval_gradient``: enclosures of F and of its first partials over boxes (interval
  forward mode), a mean-value bound for interval Newton and Lipschitz tests; ±inf across a
  possible jump (see ``interval_derivatives``).

Presets
-------
``PRESETS`` holds the classic surfaces (heart, Barth sextic, gyroid, ..., torus knot) as plain
data; ``PRESETS["GYROID"].surface(k=6.0)`` builds one (``presets``).

Limits
------
``limits`` is the one place for them: at most ``MAX_FORMULA_LENGTH`` (10,000) characters,
``MAX_NESTING_DEPTH`` (64) levels of nesting and ``MAX_NODE_COUNT`` (4,096) tree nodes. The
evaluators walk the tree iteratively, so no formula can exhaust the Python stack.

Errors
------
A text outside the language raises :class:`FormulaError` (a ``ValueError``) with the 0-based
``position`` and a message naming the 1-based column and, where it helps, what is allowed:
``unknown function 'sinn' at column 7; did you mean 'sin'?``.
"""

from . import limits
from .errors import FormulaError
from .formula import Enclosure, Formula, GradientEnclosure, parse
from .functions import CONSTANTS, FUNCTIONS
from .implicit import ImplicitFormula, ImplicitFormulaStats
from .parametric import ParametricFormula
from .presets import PRESETS, Preset
from .solids import Superellipsoid, Supertoroid

__all__ = [
    "parse",
    "Formula",
    "FormulaError",
    "ImplicitFormula",
    "ImplicitFormulaStats",
    "ParametricFormula",
    "PRESETS",
    "Preset",
    "Superellipsoid",
    "Supertoroid",
    "Enclosure",
    "GradientEnclosure",
    "FUNCTIONS",
    "CONSTANTS",
    "limits",
]
