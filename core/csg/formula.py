"""A CSG tree as one implicit formula F, for meshing it with the interval octree.

Each closed primitive has a defining function negative inside (``Sphere``: x² + y² + z² − r²,
``Box``: max(|x| − a, |y| − b, |z| − c), a capped ``Cylinder``: max(x² + y² − r², |z| − h), ...),
its placement substitutes the affine local coordinates for x, y, z, and the tree combines them
the classical way (Ricci 1973, "A constructive geometry for computer graphics"): a union is the
minimum, an intersection the maximum, a difference max(F_a, −F_b). The result has the tree's
inside {F < 0}, its boundary {F = 0}, and on each smooth piece the operand's own gradient, so the
formula language's interval evaluation culls its octree cells with proofs and its exact gradient
gives the mesh's normals (``core.tessellation``).

The text is generated here (numbers written with 17 significant digits, exact for float64), never
typed by a user; it is still parsed by the formula language like any other text, whose length
and node limits bound the size of a tree that can be meshed this way.
"""

import numpy as np

from ..affine import Affine
from ..formula.implicit import ImplicitFormula
from ..formula.solids import Superellipsoid, Supertoroid
from ..implicit import Box, Cone, Cylinder, Plane, Quadric, Sphere, Torus
from ..scene import Instance
from ..tolerances import CSG_FORMULA_BOX_MARGIN, TINY_POSITIVE
from .tree import CSG


def _number(value):
    return f"({float(value)!r})"


def _leaf(surface):
    """The defining text of a primitive in the placeholders {x}, {y}, {z}, negative inside."""
    n = _number
    if isinstance(surface, Sphere):
        return f"{{x}}^2 + {{y}}^2 + {{z}}^2 - {n(surface.radius**2)}"
    if isinstance(surface, Box):
        a, b, c = surface.size
        return f"max(abs({{x}}) - {n(a)}, abs({{y}}) - {n(b)}, abs({{z}}) - {n(c)})"
    if isinstance(surface, Cylinder):
        return (
            f"max({{x}}^2 + {{y}}^2 - {n(surface.radius**2)}, abs({{z}}) - {n(surface.half_depth)})"
        )
    if isinstance(surface, Cone):
        width = f"({n(surface.slope)}*{{z}} + {n(surface.mid_radius)})"
        return f"max({{x}}^2 + {{y}}^2 - {width}^2, abs({{z}}) - {n(surface.half_depth)})"
    if isinstance(surface, Torus):
        big, small = surface.major_radius, surface.minor_radius
        return (
            f"({{x}}^2 + {{y}}^2 + {{z}}^2 + {n(big * big - small * small)})^2 - "
            f"{n(4.0 * big * big)}*({{x}}^2 + {{y}}^2)"
        )
    if isinstance(surface, Plane):
        return "{z}"
    if isinstance(surface, Quadric):
        names = ("{x}", "{y}", "{z}")
        terms = [
            f"{n(surface.A[i, j] * (1.0 if i == j else 2.0))}*{names[i]}*{names[j]}"
            for i in range(3)
            for j in range(i, 3)
            if surface.A[i, j] != 0.0
        ]
        terms += [f"{n(surface.b[i])}*{names[i]}" for i in range(3) if surface.b[i] != 0.0]
        return " + ".join(terms + [n(surface.c)])
    if isinstance(surface, Superellipsoid):
        return (
            f"(abs({{x}})^{n(2 / surface.e)} + abs({{y}})^{n(2 / surface.e)})"
            f"^{n(surface.e / surface.n)} + abs({{z}})^{n(2 / surface.n)} - 1"
        )
    if isinstance(surface, Supertoroid):
        e, s = surface.e, surface.n
        return (
            f"abs((abs({{x}})^{n(2 / e)} + abs({{y}})^{n(2 / e)})^{n(e / 2)} - "
            f"{n(surface.major_radius)})^{n(2 / s)} + abs({{z}})^{n(2 / s)} - "
            f"{n(surface.minor_radius ** (2 / s))}"
        )
    raise ValueError(
        f"{surface!r} has no formula: a CSG tree is meshed through one formula of "
        f"its primitives (Sphere, Box, capped Cylinder and Cone, Torus, an infinite "
        f"Plane, an ellipsoid Quadric, Superellipsoid, Supertoroid)"
    )


def _coordinates(local_from_world):
    """The three local coordinates as texts in the world's x, y, z."""
    if local_from_world is None:
        return {"x": "x", "y": "y", "z": "z"}
    matrix = local_from_world.matrix
    texts = {}
    for row, name in enumerate("xyz"):
        terms = [
            f"{_number(matrix[row, column])}*{axis}"
            for column, axis in enumerate("xyz")
            if matrix[row, column] != 0.0
        ]
        if matrix[row, 3] != 0.0:
            terms.append(_number(matrix[row, 3]))
        texts[name] = "(" + (" + ".join(terms) if terms else "0") + ")"
    return texts


def _text(surface, local_from_world):
    """F of ``surface`` in world coordinates, with ``local_from_world`` (Affine or None)."""
    if isinstance(surface, Instance):
        inner = surface.world_from_local.inverse()
        combined = (
            inner if local_from_world is None else Affine(inner.matrix @ local_from_world.matrix)
        )
        return _text(surface.surface, combined)
    if isinstance(surface, CSG):
        parts = [_text(operand, local_from_world) for operand in surface.operands]
        parts = [
            f"-({text})" if out else f"({text})"
            for text, out in zip(parts, surface.complemented, strict=True)
        ]
        if len(parts) == 1:
            return parts[0]
        return f"{'max' if surface.everywhere else 'min'}({', '.join(parts)})"
    coordinates = _coordinates(local_from_world)
    return "(" + _leaf(surface).format(**coordinates) + ")"


def csg_formula(solid):
    """The tree as an ``ImplicitFormula`` in its bounds (grown by ``CSG_FORMULA_BOX_MARGIN``).

    Parameters
    ----------
    solid : Surface
        A bounded closed solid — a CSG tree, an ``Instance`` of one, a primitive — made of
        primitives that have formulas (see the module).

    Returns
    -------
    ImplicitFormula
        F < 0 exactly inside the tree, F = 0 on its boundary, in a box that holds it.

    Raises
    ------
    ValueError
        For an unbounded tree, a leaf without a formula, or a tree too large for the formula
        language's limits.
    """
    from .crossings import check_solid

    check_solid(solid, "solid")
    lo, hi = solid.bounds()
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi >= lo)):
        raise ValueError(f"{solid!r} is unbounded or empty: it cannot be meshed in a box")
    margin = CSG_FORMULA_BOX_MARGIN * max(float(np.max(hi - lo)), TINY_POSITIVE)
    text = _text(solid, None)
    try:
        return ImplicitFormula(text, bounds=(lo - margin, hi + margin))
    except ValueError as error:
        raise ValueError(
            f"{solid!r} is too large to mesh through one formula "
            f"({len(text):,} characters): {error}"
        ) from None
