"""Stability, category 5: cone generators and apex, axis-parallel cylinder rays, grazing planes."""

import numpy as np
import pytest

from core import Cone, Cylinder, Plane, Rays
from core.tolerances import MACHINE_EPSILON as U
from harness.reference import exact_nearest
from tests.core.support import random_directions, sized


def _check(surface, origins, directions, relative):
    hits = surface.intersect(Rays(origins, directions))
    t_ref, p_ref, part_ref = exact_nearest(surface, origins, directions)
    assert np.array_equal(hits.hit, np.isfinite(t_ref))
    both = hits.hit
    assert np.all(np.abs(hits.t[both] - t_ref[both]) <= relative * np.abs(t_ref[both]))
    assert np.all(np.linalg.norm(hits.point[both] - p_ref[both], axis=1) <= hits.error[both])
    return hits, t_ref


@pytest.mark.parametrize("radius1, radius2", [(1.0, 0.0), (0.0, 0.7), (1.0, 0.5), (1e-3, 0.0)])
def test_cone_rays_parallel_to_a_generator(radius1, radius2, rng):
    # a = |d_xy|² − k²d_z² is zero (or one rounding from it): the quadratic is linear. The
    # stable form's t₁ = c/q is then −c/(2b'), a few roundings of c (factored as (ρ − w)(ρ + w))
    # and b' (a sum of three products that partly cancel for these origins: measured ≤ 20
    # ulps): 64 ulps relative allowed.
    cone = Cone(radius1, radius2, 2.0, caps=False)
    count = sized(40, 200)
    k = cone.slope
    angle = rng.uniform(0, 2 * np.pi, count)
    # Generator direction at azimuth φ: (−cos φ·k', …) climbing the side; pick
    # d = (cos φ, sin φ, 1/k) scaled so that |d_xy| = |k|·|d_z| exactly in real numbers.
    directions = np.stack([np.cos(angle) * k, np.sin(angle) * k, np.ones(count)], axis=1)
    directions *= rng.choice([-1.0, 1.0], (count, 1))
    size = max(radius1, radius2)
    origins = rng.uniform(-0.3, 0.3, (count, 3)) * [size, size, 0] + [0.0, 0.0, -3.0]
    origins[:, 2] *= np.sign(directions[:, 2])
    hits, _ = _check(cone, origins, directions, 64 * U)
    assert hits.hit.sum() > count // 10


def test_textbook_formula_loses_the_exact_generator_root():
    # d = (−0.5, 0, 1) on Cone(1, 0, 2) (k = −0.5): a = 0.25 − 0.25 = 0 exactly. The stable
    # form returns the linear root; the textbook one divides by zero: the documented failure.
    origins = np.array([[0.2, 0.1, -3.0], [0.0, -0.3, -2.0]])
    directions = np.tile([-0.5, 0.0, 1.0], (2, 1))
    stable = Cone(1.0, 0.0, 2.0, caps=False)
    assert stable.intersect(Rays(origins, directions)).hit.all()
    _check(stable, origins, directions, 4 * U)
    textbook = Cone(1.0, 0.0, 2.0, caps=False, formula="textbook")
    assert not textbook.intersect(Rays(origins, directions)).hit.any()


def test_rays_through_the_cone_apex(rng):
    # The apex is a singular point of F (∇F = 0): a ray through it has a double root there,
    # which float64 can only place to √u unless the quadratic's coefficients are exact. With
    # dyadic inputs they are (a, b' exactly; c in doubled precision, Dot2), so the discriminant
    # is exactly 0 and t = −b'/a is exact: 2 ulps allowed. The normal is the documented axis
    # limit, unit and finite. (Before c used Dot2, 30% of these rays missed.)
    cone = Cone(1.0, 0.0, 2.0, caps=False)
    count = sized(60, 300)
    # Small dyadic components: o = apex − 3·d is exact, so the ray passes exactly through it.
    directions = rng.integers(-8, 9, (count, 3)) / 8.0
    directions[~directions.any(axis=1)] = [0.0, 0.0, -1.0]
    origins = np.array([0.0, 0.0, 1.0]) - 3.0 * directions
    hits, t_ref = _check(cone, origins, directions, 2 * U)
    assert np.isfinite(hits.normal[hits.hit]).all()
    assert np.allclose(np.linalg.norm(hits.normal[hits.hit], axis=1), 1.0)


@pytest.mark.parametrize("where, expected", [("inside", True), ("outside", False), ("wall", True)])
def test_cylinder_rays_parallel_to_the_axis(where, expected, rng):
    # a = 0 exactly: the side has no root (a line on the wall meets it everywhere — the
    # surface is closed, so the cap rim (ρ = r exactly) is the nearest hit). t is exact:
    # (z_cap − o_z)/d_z is one division of exact operands' difference: 2 ulps allowed.
    count = sized(40, 200)
    cylinder = Cylinder(5.0, 2.0)
    angle = rng.uniform(0, 2 * np.pi, count)
    rho = {"inside": rng.uniform(0, 4.9, count), "outside": rng.uniform(5.1, 9, count)}.get(where)
    if where == "wall":
        # Exactly on the wall in float64: (3, 4), (5, 0), (0, −5), (−4, 3) scaled by 1.
        on_wall = np.array([[3.0, 4.0], [5.0, 0.0], [0.0, -5.0], [-4.0, 3.0]])
        xy = on_wall[rng.integers(4, size=count)]
    else:
        xy = np.stack([rho * np.cos(angle), rho * np.sin(angle)], axis=1)
    sign = rng.choice([-1.0, 1.0], count)
    origins = np.column_stack([xy, -4.0 * sign])
    directions = np.column_stack([np.zeros((count, 2)), sign * rng.uniform(0.1, 10, count)])
    hits, _ = _check(cylinder, origins, directions, 2 * U)
    assert np.all(hits.hit == expected)
    if expected:
        assert np.all(hits.part[hits.hit] == np.where(sign > 0, 1, 2)[hits.hit])


@pytest.mark.parametrize("exponent", [-1, -4, -8, -12, -15])
def test_plane_nearly_parallel_rays(exponent, rng):
    # t = −o_z/d_z is one division of exact inputs: t correctly rounded (1 ulp); the point's
    # x, y then carry |t·d| rounding — the hit error bound must cover it.
    count = sized(60, 300)
    plane = Plane(None)
    origins = rng.uniform(-10, 10, (count, 3))
    directions = random_directions(rng, count)
    directions[:, 2] = -np.sign(origins[:, 2]) * 10.0**exponent * rng.uniform(0.5, 2, count)
    hits, _ = _check(plane, origins, directions, U)
    assert hits.hit.all()
    finite = Plane(2.0)
    _check(finite, origins * [0.1, 0.1, 1e-3], directions, U)
