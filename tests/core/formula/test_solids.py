"""Formula solids: the superellipsoid, and which formula surfaces are closed CSG operands."""

import numpy as np
import pytest

from core import Box, ImplicitFormula, Intersection, Rays, Sphere, Superellipsoid, Union


def _rays(rng, count=300):
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    target = rng.uniform(-0.8, 0.8, size=(count, 3))
    return Rays(target - 4.0 * direction, direction)


def test_round_superellipsoid_is_the_unit_sphere(rng):
    rays = _rays(rng)
    ours = Superellipsoid(1.0, 1.0).intersect(rays)
    exact = Sphere(1.0).intersect(rays)
    assert np.array_equal(ours.hit, exact.hit) and ours.hit.sum() > 200
    rows = ours.hit
    assert np.all(np.abs(ours.t[rows] - exact.t[rows]) <= ours.error[rows] + exact.error[rows])
    assert np.all(ours.error[rows] < 1e-9)
    assert np.allclose(ours.normal[rows], exact.normal[rows], atol=1e-7)


def test_squarish_superellipsoid_hits_lie_on_it(rng):
    solid = Superellipsoid(0.25, 0.5)
    rays = _rays(rng)
    hits = solid.intersect(rays)
    rows = hits.hit
    assert rows.sum() > 200
    x, y, z = np.abs(hits.point[rows]).T
    value = (x**8 + y**8) ** 0.5 + z**4 - 1.0
    slope = np.linalg.norm(solid.gradient(hits.point[rows]), axis=1)
    assert np.all(np.abs(value) <= slope * hits.error[rows] + 1e-12)
    # Fuller than the sphere: the point (0.8, 0.8, 0) is inside it (0.8⁸·2)^(1/2) < 1.
    assert solid.contains(np.array([[0.8, 0.8, 0.0], [0.99, 0.99, 0.9]])).tolist() == [True, False]


def test_superellipsoid_is_a_csg_operand():
    assert Superellipsoid(1.0, 1.0).closed
    rounded_cube = Intersection(Box((0.8, 0.8, 0.8)), Superellipsoid(1.0, 1.0))
    rays = Rays(np.array([[-5.0, 0.0, 0.0], [-5.0, 0.7, 0.7]]), np.array([[1.0, 0.0, 0.0]] * 2))
    hits = rounded_cube.intersect(rays)
    assert hits.t[0] == pytest.approx(4.2, abs=1e-12)  # the cube's face
    assert hits.t[1] == pytest.approx(5.0 - np.sqrt(1.0 - 0.98), abs=1e-9)  # the sphere
    assert hits.part.tolist() == [0, 1]


def test_formula_surfaces_are_closed_only_when_proven():
    assert ImplicitFormula("x^2 + y^2 + z^2 - 1", bounds=((-1.1,) * 3, (1.1,) * 3)).closed
    touching = ImplicitFormula("x^2 + y^2 + z^2 - 1", bounds=((-1.0,) * 3, (1.0,) * 3))
    assert not touching.closed  # F = 0 at the face centres
    gyroid = ImplicitFormula("sin(4*x)*cos(4*y) + sin(4*y)*cos(4*z) + sin(4*z)*cos(4*x)")
    assert not gyroid.closed
    with pytest.raises(ValueError, match="operand 1 .*not a closed solid"):
        Union(Sphere(1.0), gyroid)


@pytest.mark.parametrize("e, n", [(0.0, 1.0), (1.0, 9.0), (True, 1.0), ("1", 1.0)])
def test_bad_exponents_are_refused_by_name(e, n):
    with pytest.raises(ValueError, match="^(e|n) must be a number"):
        Superellipsoid(e, n)


def test_round_supertoroid_is_the_torus(rng):
    from core import Supertoroid, Torus

    rays = _rays(rng)
    ours = Supertoroid(0.7, 0.25).intersect(rays)
    exact = Torus(0.7, 0.25).intersect(rays)
    assert np.array_equal(ours.hit, exact.hit) and ours.hit.sum() > 100
    rows = ours.hit
    assert np.all(np.abs(ours.t[rows] - exact.t[rows]) <= ours.error[rows] + exact.error[rows])
    assert np.allclose(ours.normal[rows], exact.normal[rows], atol=1e-6)
    square = Supertoroid(0.7, 0.25, e=0.3, n=0.3)
    assert square.closed
    # Its square tube holds the corner (0.7 + 0.22, 0, 0.22) that the round tube does not.
    corner = np.array([[0.92, 0.0, 0.22]])
    assert square.contains(corner)[0] and not Torus(0.7, 0.25).contains(corner)[0]
    with pytest.raises(ValueError, match="minor_radius must be less than major_radius"):
        Supertoroid(0.5, 0.5)
