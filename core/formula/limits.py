"""Every limit and rounding allowance of the formula language, under its own short names.

The values live in ``core/tolerances.py`` (the core's one place for tolerances and limits, with
their documentation); the parser and the evaluators import them from here.
"""

from ..tolerances import (  # noqa: F401
    FORMULA_ARITHMETIC_ULPS as ARITHMETIC_ULPS,
    FORMULA_FUNCTION_ULPS as FUNCTION_ULPS,
    FORMULA_MAX_LENGTH as MAX_FORMULA_LENGTH,
    FORMULA_MAX_NESTING_DEPTH as MAX_NESTING_DEPTH,
    FORMULA_MAX_NODE_COUNT as MAX_NODE_COUNT,
    FORMULA_PERIODIC_ARGUMENT_LIMIT as PERIODIC_ARGUMENT_LIMIT,
    FORMULA_PERIODIC_MARGIN_EPS as PERIODIC_MARGIN_EPS,
)
