"""Solids without a closed-form intersection, defined by formulas: POV-Ray's superellipsoid.

They are ``ImplicitFormula``\\ s with fixed text and named parameters, so their rays are
intersected by the same guaranteed root isolation (interval Newton on t, see
``core.formula.implicit``), their normals are the exact gradient, and they are closed solids
(``closed`` is proven for their box) that CSG takes as operands.
"""

import numbers

from ..tolerances import SUPERELLIPSOID_EXPONENT_RANGE
from .implicit import ImplicitFormula

#: The box around the unit superellipsoid: strictly larger, so F > 0 on its faces.
_HALF = 1.0625


def _exponent(name, value):
    low, high = SUPERELLIPSOID_EXPONENT_RANGE
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (
            low <= value <= high):
        raise ValueError(f"{name} must be a number from {low} to {high}, got {value!r}")
    return float(value)


class Superellipsoid(ImplicitFormula):
    """POV-Ray's ``superellipsoid { <e, n> }``: (|x|^(2/e) + |y|^(2/e))^(e/n) + |z|^(2/n) = 1.

    Parameters
    ----------
    e : float
        The east–west exponent (the section in XY): 1 round, → 0 square, 2 a diamond.
    n : float
        The north–south exponent (along Z), likewise. ``Superellipsoid(1, 1)`` is the unit
        sphere, small values approach the cube [−1, 1]³.
    **options
        ``relative_tolerance`` and ``max_rounds`` of ``ImplicitFormula``.

    Raises
    ------
    ValueError
        For exponents outside ``SUPERELLIPSOID_EXPONENT_RANGE``, naming them.
    """

    def __init__(self, e=1.0, n=1.0, **options):
        self.e = _exponent("e", e)
        self.n = _exponent("n", n)
        # ``e`` is the formula language's constant: the exponents are called ew and ns there.
        super().__init__("(abs(x)^(2/ew) + abs(y)^(2/ew))^(ew/ns) + abs(z)^(2/ns) - 1",
                         bounds=((-_HALF,) * 3, (_HALF,) * 3),
                         parameters={"ew": self.e, "ns": self.n}, **options)

    def __repr__(self):
        return f"Superellipsoid(e={self.e!r}, n={self.n!r})"
