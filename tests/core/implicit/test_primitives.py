"""Properties every implicit primitive must have, checked against mpmath references."""

import numpy as np
import pytest

from core import Cone, Cylinder, Plane, Quadric, Rays, Sphere, Torus
from harness.catalogue import surfaces
from harness.geometry import angles_rad
from harness.reference import exact_nearest
from tests.core.support import rays_toward

# The catalogue's primitives, and this file's own variants: a sphere of radius 1.5 (the
# reference check is not tied to the unit radius), an uncapped cylinder (the open case), a cone
# with its apex at the bottom (radius1 = 0) and a spindle torus (minor radius > major radius,
# the self-intersecting case), which no other file uses.
PRIMITIVES = {
    "sphere": Sphere(1.5),
    **surfaces("plane", "cylinder"),
    "open cylinder": Cylinder(0.5, 3.0, caps=False),
    **surfaces("cone", "frustum"),
    "inverted cone": Cone(0.0, 0.8, 1.0),
    **surfaces("torus"),
    "spindle torus": Torus(0.5, 0.8),
    **surfaces("ellipsoid", "hyperboloid 1", "hyperboloid 2", "paraboloid", "saddle"),
}
CLOSED = ["sphere", "cylinder", "cone", "frustum", "inverted cone", "torus", "ellipsoid"]


def _rays(surface, rng, count=300, distance=6.0):
    lo, hi = surface.bounds()
    lo, hi = np.where(lo == hi, lo - 0.1, lo), np.where(lo == hi, hi + 0.1, hi)
    return rays_toward(rng, count, 1.2 * lo, 1.2 * hi, distance)


@pytest.mark.parametrize("name", PRIMITIVES)
def test_nearest_hit_matches_mpmath(name, rng):
    surface = PRIMITIVES[name]
    origins, directions = _rays(surface, rng)
    hits = surface.intersect(Rays(origins, directions))
    t_ref, p_ref, part_ref = exact_nearest(surface, origins, directions)
    # Hit/miss decisions agree except where the exact hit is within a few ulps of a boundary;
    # random rays never come that close here.
    assert np.array_equal(hits.hit, np.isfinite(t_ref))
    assert hits.hit.sum() > 30, "the ray set should hit the surface often"
    both = hits.hit
    relative = np.abs(hits.t[both] - t_ref[both]) / np.abs(t_ref[both])
    assert relative.max() < 1e-12
    assert np.array_equal(hits.part[both], part_ref[both])
    # The conservative error bound holds against the exact hit point.
    distance = np.linalg.norm(hits.point[both] - p_ref[both], axis=1)
    assert np.all(distance <= hits.error[both])


@pytest.mark.parametrize("name", PRIMITIVES)
def test_normals_are_unit_outward_gradients(name, rng):
    surface = PRIMITIVES[name]
    hits = surface.intersect(Rays(*_rays(surface, rng)))
    normals = hits.normal[hits.hit]
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-15, rtol=0)
    side = hits.part[hits.hit] == 0
    gradient = surface.gradient(hits.point[hits.hit][side])
    assert angles_rad(gradient, normals[side]).max() < 1e-7


@pytest.mark.parametrize("name", PRIMITIVES)
def test_occluded_agrees_with_intersect(name, rng):
    surface = PRIMITIVES[name]
    rays = Rays(*_rays(surface, rng), t_max=rng.uniform(3.0, 9.0, 300))
    assert np.array_equal(surface.occluded(rays), surface.intersect(rays).hit)


@pytest.mark.parametrize("name", PRIMITIVES)
def test_gradient_matches_finite_differences(name, rng):
    surface = PRIMITIVES[name]
    points = rng.uniform(-1.0, 1.0, size=(50, 3)) + 0.05
    step = 1e-6
    numeric = np.stack(
        [
            (surface.value(points + step * e) - surface.value(points - step * e)) / (2 * step)
            for e in np.eye(3)
        ],
        axis=1,
    )
    assert np.allclose(surface.gradient(points), numeric, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("name", CLOSED)
def test_rays_from_inside_always_hit(name, rng):
    surface = PRIMITIVES[name]
    lo, hi = surface.bounds()
    points = rng.uniform(lo, hi, size=(2000, 3))
    inside = points[surface.contains(points)][:200]
    directions = rng.normal(size=inside.shape)
    hits = surface.intersect(Rays(inside, directions))
    assert inside.shape[0] > 50
    assert hits.hit.all()
    # Leaving the solid: the normal at the exit faces along the ray.
    assert np.all(np.einsum("ij,ij->i", hits.normal, directions) > 0)


@pytest.mark.parametrize("name", PRIMITIVES)
def test_hits_lie_in_bounds_and_uv_in_unit_square(name, rng):
    surface = PRIMITIVES[name]
    hits = surface.intersect(Rays(*_rays(surface, rng)))
    lo, hi = surface.bounds()
    p = hits.point[hits.hit]
    slack = hits.error[hits.hit][:, None]
    assert np.all(p >= lo - slack) and np.all(p <= hi + slack)
    uv = hits.uv[hits.hit]
    if isinstance(surface, Quadric):
        assert np.isnan(uv).all()
    else:
        assert np.all((uv >= 0.0) & (uv <= 1.0))


@pytest.mark.parametrize("name", PRIMITIVES)
def test_misses_hold_inf_nan_and_minus_one(name):
    surface = PRIMITIVES[name]
    rays = Rays([[50.0, 50.0, 50.0]], [[1.0, 0.0, 0.0]])
    hits = surface.intersect(rays)
    assert not hits.hit[0] and hits.t[0] == np.inf and hits.error[0] == np.inf
    assert np.isnan(hits.point).all() and np.isnan(hits.normal).all()
    assert hits.instance[0] == -1 and hits.part[0] == -1


def test_t_range_is_half_open_and_t_min_exact():
    sphere = Sphere(1.0)
    ray = ([0.0, 0.0, -3.0], [0.0, 0.0, 1.0])  # hits at exactly t = 2 and t = 4
    assert sphere.intersect(Rays(*ray, t_min=2.0)).t[0] == 2.0
    assert sphere.intersect(Rays(*ray, t_min=np.nextafter(2.0, 3.0))).t[0] == 4.0
    assert not sphere.intersect(Rays(*ray, t_max=2.0)).hit[0]
    assert sphere.intersect(Rays(*ray, t_max=np.nextafter(2.0, 3.0))).t[0] == 2.0


def test_intersect_is_vectorised_over_a_million_rays(rng):
    origins = rng.normal(size=(1_000_000, 3)) * 4
    hits = Sphere(1.0).intersect(Rays(origins, -origins))
    assert hits.hit.all()


@pytest.mark.parametrize(
    "bad, message",
    [
        (lambda: Sphere(-1.0), "radius"),
        (lambda: Sphere(float("nan")), "radius"),
        (lambda: Plane(0.0), "size"),
        (lambda: Cylinder(1.0, 0.0), "depth"),
        (lambda: Cone(-1.0, 0.0, 1.0), "radius1"),
        (lambda: Cone(0.0, 0.0, 1.0), "both be zero"),
        (lambda: Torus(1.0, float("inf")), "minor_radius"),
        (lambda: Quadric.from_kind("CUBE"), "kind"),
        (lambda: Quadric.from_kind("ELLIPSOID", (1.0, 0.0, 1.0), None), "b"),
        (lambda: Quadric(np.zeros((3, 3))), "no surface"),
        (lambda: Quadric(np.eye(2)), "A must have shape"),
        (lambda: Quadric(np.eye(3), clip_box=(1.0, -1.0, 1.0)), r"clip_box\[1\]"),
    ],
)
def test_bad_parameters_raise_naming_them(bad, message):
    with pytest.raises(ValueError, match=message):
        bad()
