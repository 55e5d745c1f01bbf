"""A CSG tree as one formula: the same inside and the same hits as the tree itself."""

import numpy as np
import pytest

from core import (
    Box,
    Cone,
    Cylinder,
    DeformedSurface,
    Difference,
    Instance,
    Intersection,
    Plane,
    Quadric,
    Rays,
    SimpleDeform,
    Sphere,
    Superellipsoid,
    Torus,
    Union,
)
from core.csg.formula import csg_formula


def _moved(x=0.0, y=0.0, z=0.0, angle=0.0, scale=1.0):
    c, s = np.cos(angle), np.sin(angle)
    matrix = np.eye(4)
    matrix[:3, :3] = scale * np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    matrix[:3, 3] = (x, y, z)
    return matrix


TREES = {
    "lens": lambda: Intersection(
        Sphere(1.0).transformed(_moved(x=0.5)), Sphere(1.0).transformed(_moved(x=-0.5))
    ),
    "drilled block": lambda: Difference(
        Box((0.8, 0.8, 0.5)),
        Cylinder(0.3, 2.0),
        Cylinder(0.2, 2.0).transformed(_moved(angle=np.pi / 2)),
    ),
    "torus minus cone": lambda: Difference(
        Torus(1.0, 0.35), Cone(0.9, 0.2, 1.0).transformed(_moved(z=0.3))
    ),
    "rounded cube and egg": lambda: Union(
        Intersection(Box((0.6, 0.6, 0.6)), Superellipsoid(1.0, 1.0).transformed(_moved(scale=0.8))),
        Quadric.from_kind("ELLIPSOID", (0.3, 0.3, 0.6), None).transformed(_moved(x=1.0, angle=0.4)),
    ),
}


@pytest.mark.parametrize("name", sorted(TREES))
def test_formula_has_the_trees_hits_and_inside(name, rng):
    tree = TREES[name]()
    formula = csg_formula(tree)
    assert formula.closed
    lo, hi = tree.bounds()
    centre, size = 0.5 * (lo + hi), float(np.linalg.norm(hi - lo))
    direction = rng.normal(size=(150, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    rays = Rays(
        centre + 0.45 * (hi - lo) * rng.uniform(-1.0, 1.0, size=(150, 3)) - 2.0 * size * direction,
        direction,
    )
    exact, ours = tree.intersect(rays), formula.intersect(rays)
    assert np.array_equal(exact.hit, ours.hit) and exact.hit.sum() > 40
    rows = exact.hit
    assert np.all(np.abs(exact.t[rows] - ours.t[rows]) <= exact.error[rows] + ours.error[rows])
    points = rng.uniform(lo - 0.1, hi + 0.1, size=(3000, 3))
    assert np.array_equal(tree.contains(points), formula.value(points) < 0.0)


def test_what_has_no_formula_is_refused_by_name():
    twisted = DeformedSurface(
        Box((0.5, 0.5, 1.0)), [SimpleDeform("TWIST", "Z", 1.0, extent=(-1.0, 1.0))]
    )
    with pytest.raises(ValueError, match="has no formula"):
        csg_formula(Union(Sphere(1.0), twisted))
    with pytest.raises(ValueError, match="unbounded"):
        csg_formula(Union(Sphere(1.0), Plane(None)))
    with pytest.raises(ValueError, match="not a closed solid"):
        csg_formula(Plane(2.0))
    many = Union(*[Sphere(0.1).transformed(_moved(x=0.3 * k)) for k in range(200)])
    with pytest.raises(ValueError, match="too large to mesh through one formula"):
        csg_formula(many)
    assert csg_formula(Instance(Sphere(1.0))).closed  # a placed primitive alone
