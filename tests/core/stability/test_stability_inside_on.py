"""Stability, category 3: rays from inside closed surfaces, and rays starting exactly on one."""

import numpy as np
import pytest

from core import Cone, Cylinder, Instance, Plane, Quadric, Rays, Sphere, Torus
from harness.catalogue import surfaces
from harness.reference import exact_nearest
from tests.core.support import random_affine, random_directions, sized

# The catalogue's closed primitives, each beside this file's extreme sizes of it (the stability
# cases: tiny, huge, flat and thin solids; the ellipsoid's third semi-axis 0.01).
CLOSED = {
    **surfaces("sphere"),
    "small sphere": Sphere(1e-3),
    "big sphere": Sphere(1e3),
    **surfaces("cylinder"),
    "flat cylinder": Cylinder(10.0, 1e-2),
    **surfaces("cone", "frustum", "torus"),
    "thin torus": Torus(1.0, 1e-3),
    "ellipsoid": Quadric.from_kind("ELLIPSOID", (3.0, 1.0, 0.01), None),
}


def _inside_points(surface, rng, count):
    if isinstance(surface, Torus):  # sample the tube itself: a thin one is tiny
        R, r = surface.major_radius, surface.minor_radius
        u, v = rng.uniform(0, 2 * np.pi, (2, count))
        s = r * np.sqrt(rng.uniform(0, 1, count)) * 0.999
        rho = R + s * np.cos(v)
        return np.stack([rho * np.cos(u), rho * np.sin(u), s * np.sin(v)], axis=1)
    lo, hi = surface.bounds()
    points = rng.uniform(lo, hi, size=(40 * count, 3))
    return points[surface.contains(points)][:count]


@pytest.mark.parametrize("name", CLOSED)
@pytest.mark.parametrize("placed", [False, True])
def test_rays_from_inside_always_hit_and_leave(name, placed, rng):
    # Bound: none needed for the decision — a ray from a point strictly inside a closed surface
    # meets it, whatever rounding does to t, because the exit root is simple and far from
    # t = 0 (the points are random, not on the surface). The exit normal faces along the ray.
    surface = CLOSED[name]
    points = _inside_points(surface, rng, sized(150, 600))
    assert len(points) > 50
    directions = random_directions(rng, len(points)) * rng.uniform(1e-3, 1e3, (len(points), 1))
    target = surface
    if placed:
        matrix = random_affine(rng, mirror=bool(rng.integers(2)))
        target = Instance(surface, matrix)
        points = target.world_from_local.apply_points(points)
        directions = target.world_from_local.apply_vectors(directions)
    hits = target.intersect(Rays(points, directions))
    assert hits.hit.all()
    assert np.all(np.einsum("ij,ij->i", hits.normal, directions) > 0)
    assert np.isfinite(hits.error).all() and np.isfinite(hits.point).all()


# Points exactly on each surface in float64 arithmetic: F evaluates to exactly 0 there.
ON_SURFACE = [
    (Sphere(5.0), [[3.0, 4.0, 0.0], [0.0, -3.0, 4.0], [5.0, 0.0, 0.0]]),
    (Cylinder(5.0, 4.0), [[3.0, 4.0, 1.5], [-4.0, 3.0, -2.0], [0.0, 0.0, 2.0], [1.0, 2.0, -2.0]]),
    (Cone(1.0, 0.0, 2.0), [[0.5, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -0.25, 0.5]]),
    (Torus(3.0, 1.0), [[4.0, 0.0, 0.0], [0.0, 2.0, 0.0], [3.0, 0.0, 1.0], [0.0, -3.0, -1.0]]),
    (Plane(4.0), [[1.0, -1.5, 0.0], [2.0, 2.0, 0.0]]),
    (Quadric.from_kind("ELLIPSOID", (2.0, 4.0, 8.0), None), [[2.0, 0.0, 0.0], [0.0, 0.0, -8.0]]),
]


@pytest.mark.parametrize("index", range(len(ON_SURFACE)))
def test_rays_starting_exactly_on_a_surface(index, rng):
    # With t_min = 0 the exact nearest hit is t = 0 itself. A computed root within the hit's
    # error bound of 0 (on either side of t_min, so possibly dropped) is the best float64 can
    # do; otherwise the answer must be the next exact root (reference with t = 0 excluded).
    surface, points = ON_SURFACE[index]
    points = np.asarray(points, dtype=float)
    side = points if not isinstance(surface, Cylinder) else points[np.abs(points[:, 2]) < 2.0]
    assert np.all(surface.value(side) == 0.0)  # caps: |z| = depth/2 exactly
    count = sized(40, 200)
    origins = np.repeat(points, count, axis=0)
    directions = random_directions(rng, len(origins))
    hits = surface.intersect(Rays(origins, directions))
    t_next, p_next, _ = exact_nearest(surface, origins, directions, t_min=1e-200)
    at_origin = hits.hit & (np.abs(hits.t) * np.linalg.norm(directions, axis=1) <= hits.error)
    far = hits.hit & ~at_origin
    assert np.all(np.isfinite(t_next[far]))
    assert np.all(np.linalg.norm(hits.point[far] - p_next[far], axis=1) <= hits.error[far])
    # A miss is allowed only where the zero root fell just below t_min and nothing lies beyond.
    assert np.all(np.isinf(t_next[~hits.hit]))
    assert not np.isnan(hits.t).any()
