"""Every limit and rounding allowance of the formula language, in one documented place.

These are the only numbers the parser and the evaluators use to refuse a formula or to widen an
interval; the names are proposed for ``core/tolerances.py`` when the lead merges (see the report
of the ``formula-language`` branch), and until then live here.
"""

#: Longest formula text accepted, in characters. A formula is typed by a person or stored in a
#: .blend file; 10,000 characters is far beyond any preset (the Barth sextic is ~150) and keeps
#: tokenizing and parsing a hostile text well under a millisecond per kilobyte.
MAX_FORMULA_LENGTH = 10_000

#: Deepest syntactic nesting accepted: parentheses, function arguments, unary signs and the
#: right-hand side of ``^`` each open one level. The parser is recursive-descent, so this bounds
#: its Python stack use (about three frames per level), far from the interpreter's limit of 1000.
MAX_NESTING_DEPTH = 64

#: Largest number of nodes in the evaluation tree (numbers, names, operators, calls). Long
#: left-associative chains such as ``x + x + ... + x`` do not nest the parser; they are bounded
#: here. Every evaluator walks the tree iteratively, so tree depth itself costs no stack.
MAX_NODE_COUNT = 4096

#: Outward widening, in units in the last place, of an interval endpoint computed by one
#: correctly rounded IEEE operation (+ − × ÷ √): the exact result lies within half an ulp of the
#: rounded one, so one ulp outward encloses it.
ARITHMETIC_ULPS = 1

#: Outward widening, in ulps, of an endpoint computed by a NumPy transcendental function (sin,
#: exp, log, pow, atan2, ...). NumPy does not promise correct rounding: its SIMD kernels are
#: documented to ≤ 4 ulp. An enclosure must hold both the exact value and NumPy's own value at
#: every interior point, each up to 4 ulp from exact, hence 8.
FUNCTION_ULPS = 8

#: Above this magnitude the interval of sin, cos and tan is taken as their whole range: the
#: spacing of float64 there (2^-22 at 2^30) makes locating extrema by period arithmetic
#: unreliable, and a formula this far from the origin has no resolvable period anyway.
PERIODIC_ARGUMENT_LIMIT = 2.0 ** 30

#: Relative margin, in units of float64 epsilon, by which a periodic extremum or pole test is
#: widened so that rounding in ``(x − p) / period`` cannot hide an extremum inside the interval.
PERIODIC_MARGIN_EPS = 16.0
