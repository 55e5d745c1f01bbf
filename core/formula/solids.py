r"""Solids without a closed-form intersection, defined by formulas.

POV-Ray's superellipsoid and the supertoroid. They are ``ImplicitFormula``\ s with fixed text and
named parameters, so their rays are intersected by the same guaranteed root isolation (interval
Newton on t, see ``core.formula.implicit``), their normals are the exact gradient, and they are
closed solids (``closed`` is proven for their box) that CSG takes as operands.
"""

from __future__ import annotations

import numbers
from typing import Any

from ..tolerances import SUPERELLIPSOID_EXPONENT_RANGE
from .implicit import ImplicitFormula

#: The box around the unit superellipsoid: strictly larger, so F > 0 on its faces.
_HALF = 1.0625


def _exponent(name, value):
    low, high = SUPERELLIPSOID_EXPONENT_RANGE
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (low <= value <= high):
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

    def __init__(self, e: float = 1.0, n: float = 1.0, **options: Any) -> None:
        self.e = _exponent("e", e)
        self.n = _exponent("n", n)
        # ``e`` is the formula language's constant: the exponents are called ew and ns there.
        super().__init__(
            "(abs(x)^(2/ew) + abs(y)^(2/ew))^(ew/ns) + abs(z)^(2/ns) - 1",
            bounds=((-_HALF,) * 3, (_HALF,) * 3),
            parameters={"ew": self.e, "ns": self.n},
            **options,
        )

    def __repr__(self):
        return f"Superellipsoid(e={self.e!r}, n={self.n!r})"


class Supertoroid(ImplicitFormula):
    """The supertoroid of Extra Objects' "Add Mesh › Supertoroid", as a solid.

    (| (|x|^(2/e) + |y|^(2/e))^(e/2) − R |)^(2/n) + |z|^(2/n) = r^(2/n): a torus of major radius
    R and minor radius r whose ring section (exponent e) and tube section (exponent n) are
    superellipses; ``Supertoroid(R, r, 1, 1)`` is ``Torus(R, r)``.

    Parameters
    ----------
    major_radius, minor_radius : float
        Positive, minor < major.
    e, n : float
        Section exponents in ``SUPERELLIPSOID_EXPONENT_RANGE``.
    **options
        ``relative_tolerance`` and ``max_rounds`` of ``ImplicitFormula``.
    """

    def __init__(
        self,
        major_radius: float = 1.0,
        minor_radius: float = 0.25,
        e: float = 1.0,
        n: float = 1.0,
        **options: Any,
    ) -> None:
        from ..validation import positive

        self.major_radius = positive("major_radius", major_radius)
        self.minor_radius = positive("minor_radius", minor_radius)
        if not self.minor_radius < self.major_radius:
            raise ValueError(
                f"minor_radius must be less than major_radius, got "
                f"{minor_radius!r} >= {major_radius!r}"
            )
        self.e = _exponent("e", e)
        self.n = _exponent("n", n)
        outer = _HALF * (self.major_radius + self.minor_radius)
        tube = _HALF * self.minor_radius
        super().__init__(
            "abs((abs(x)^(2/ew) + abs(y)^(2/ew))^(ew/2) - R)^(2/ns) + abs(z)^(2/ns) - r^(2/ns)",
            bounds=((-outer, -outer, -tube), (outer, outer, tube)),
            parameters={"R": self.major_radius, "r": self.minor_radius, "ew": self.e, "ns": self.n},
            **options,
        )

    def __repr__(self):
        return (
            f"Supertoroid(major_radius={self.major_radius!r}, "
            f"minor_radius={self.minor_radius!r}, e={self.e!r}, n={self.n!r})"
        )
