"""The basic hard cases each primitive must already get right (the deeper suite comes later)."""

import numpy as np
import pytest

from core import Cone, Cylinder, Plane, Quadric, Rays, Sphere, Torus
from core.solvers import solve_quadratic_textbook
from harness.geometry import angles_rad
from harness.reference import exact_nearest
from tests.core.support import rays_toward


def _relative_t_error(surface, origins, directions):
    hits = surface.intersect(Rays(origins, directions))
    t_ref, _, _ = exact_nearest(surface, origins, directions)
    assert np.array_equal(hits.hit, np.isfinite(t_ref))
    both = hits.hit
    return hits, np.abs(hits.t[both] - t_ref[both]) / t_ref[both]


def test_tiny_sphere_far_away_keeps_hit_decisions_and_digits(rng):
    # Notes: radius 1e-3 at distance 1e6 — the textbook form gets 43% of decisions wrong.
    sphere = Sphere(1e-3)
    origins, directions = rays_toward(rng, 300, -1.5e-3, 1.5e-3, 1e6)
    hits, relative = _relative_t_error(sphere, origins, directions)
    assert 50 < hits.hit.sum() < 300
    assert relative.max() < 4 * np.finfo(float).eps
    # The same rays through the textbook quadratic lose the decisions: the test can tell.
    a = np.einsum("ij,ij->i", directions, directions)
    half_b = np.einsum("ij,ij->i", origins, directions)
    c = np.einsum("ij,ij->i", origins, origins) - 1e-6
    textbook_hit = np.isfinite(solve_quadratic_textbook(a, half_b, c)[:, 0])
    assert np.mean(textbook_hit != hits.hit) > 0.1


def test_unit_sphere_far_away_keeps_relative_accuracy(rng):
    origins, directions = rays_toward(rng, 200, -0.8, 0.8, 1e4)
    _, relative = _relative_t_error(Sphere(1.0), origins, directions)
    assert relative.max() < 1e-14


def test_cone_ray_parallel_to_a_generator_takes_the_linear_root():
    # Generator of Cone(1, 0, 2): from (1, 0, −1) to the apex (0, 0, 1), direction (−1, 0, 2).
    cone = Cone(1.0, 0.0, 2.0, caps=False)
    origins = np.array([[0.3, 0.4, -2.0], [0.2, -0.1, -1.5]])
    directions = np.tile([-1.0, 0.0, 2.0], (2, 1))
    hits, relative = _relative_t_error(cone, origins, directions)
    assert hits.hit.all() and relative.max() < 1e-15


def test_ray_through_the_cone_apex_hits_it_with_the_axis_normal():
    cone = Cone(1.0, 0.0, 2.0, caps=False)
    hits = cone.intersect(Rays([0.0, 0.0, 3.0], [0.0, 0.0, -1.0]))
    assert hits.t[0] == 2.0
    assert np.array_equal(hits.normal[0], [0.0, 0.0, 1.0])


def test_cylinder_rays_parallel_to_the_axis_hit_only_caps():
    cylinder = Cylinder(1.0, 2.0)
    origins = np.array([[0.5, 0.0, -5.0], [1.0, 0.0, -5.0], [1.5, 0.0, -5.0]])
    hits = cylinder.intersect(Rays(origins, [[0.0, 0.0, 1.0]] * 3))
    # Inside: the bottom cap; on the wall: the cap rim, which belongs to the surface; outside: miss.
    assert list(hits.hit) == [True, True, False]
    assert np.array_equal(hits.t[:2], [4.0, 4.0]) and list(hits.part[:2]) == [1, 1]


def test_cap_rims_and_plane_edges_belong_to_the_surface():
    plane = Plane(2.0)
    hits = plane.intersect(Rays([[1.0, 1.0, 1.0], [1.0000001, 0.0, 1.0]], [[0.0, 0.0, -1.0]] * 2))
    assert list(hits.hit) == [True, False]


def test_plane_nearly_parallel_ray_is_accurate(rng):
    plane = Plane(None)
    origins = np.array([[0.0, 0.0, 1e-3], [5.0, 2.0, -1e-9]])
    directions = np.array([[1.0, 0.0, -1e-12], [1.0, 1.0, 1e-15]])
    _, relative = _relative_t_error(plane, origins, directions)
    assert relative.max() < 2e-16


@pytest.mark.parametrize("distance", [1e2, 1e3, 1e5, 1e6])
def test_far_away_torus_keeps_its_hits_and_digits(distance, rng):
    # Notes: an eigenvalue solver missed 160 of 296 hits at 1e5 without the origin shift.
    torus = Torus(1.0, 0.25)
    origins, directions = rays_toward(rng, 80, [-1.2, -1.2, -0.3], [1.2, 1.2, 0.3], distance)
    hits, relative = _relative_t_error(torus, origins, directions)
    assert hits.hit.sum() > 20
    # The point o + t·d of a ray from distance D carries ≈ D·ε rounding; t matches it.
    assert relative.max() < 1e-13


def test_thin_torus_keeps_digits_of_the_tube(rng):
    torus = Torus(1.0, 1e-3)
    targets = np.stack(
        [np.cos(a := rng.uniform(0, 2 * np.pi, 120)), np.sin(a), np.zeros(120)], axis=1
    ) + rng.uniform(-8e-4, 8e-4, (120, 3))
    directions = rng.normal(size=(120, 3))
    origins = targets - 5.0 * directions / np.linalg.norm(directions, axis=1)[:, None]
    hits, relative = _relative_t_error(torus, origins, directions)
    assert hits.hit.sum() > 50
    tube = np.hypot(np.hypot(*hits.point[hits.hit][:, :2].T) - 1.0, hits.point[hits.hit][:, 2])
    assert np.abs(tube - 1e-3).max() < 1e-12  # 1e-9 of the minor radius
    assert relative.max() < 1e-12


def test_rays_along_the_torus_axis_pass_through_the_hole():
    hits = Torus(1.0, 0.25).intersect(
        Rays([[0.0, 0.0, 5.0], [0.0, 0.0, -7.0]], [[0.0, 0.0, -1.0], [0.0, 0.0, 2.0]])
    )
    assert not hits.hit.any()


def test_ellipsoid_quadric_equals_scaled_sphere(rng):
    from core import Instance

    ellipsoid = Quadric.from_kind("ELLIPSOID", (3.0, 1.0, 0.5), None)
    scaled = Instance(Sphere(1.0), np.diag([3.0, 1.0, 0.5, 1.0]))
    origins, directions = rays_toward(rng, 400, -3.0, 3.0, 10.0)
    a = ellipsoid.intersect(Rays(origins, directions))
    b = scaled.intersect(Rays(origins, directions))
    assert np.array_equal(a.hit, b.hit)
    assert np.allclose(a.t[a.hit], b.t[b.hit], rtol=1e-13, atol=0)
    assert angles_rad(a.normal[a.hit], b.normal[b.hit]).max() < 1e-7
