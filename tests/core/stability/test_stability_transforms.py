"""Stability, category 8: extreme, anisotropic and mirroring scales; objects far from the origin.

The reference maps each world ray into the local frame with the exact inverse of the float64
matrix (mpmath), so it answers the question asked. A placed surface's computed hit carries the
local error stretched by ‖M‖ plus the rounding of mapping the ray (``Instance.intersect``):
the contract checked is that every hit lies within its own bound of the exact world hit, and
that t agrees to (64·u·cond(M) + 1e-12) of the distance travelled plus 64 ulps of the origin's
coordinates (their own rounding).
"""

import numpy as np
import pytest

from core import Cone, Cylinder, Instance, Quadric, Rays, Sphere, Torus
from harness.reference import exact_nearest_placed
from tests.core.support import random_affine, rays_toward, sized

SURFACES = {
    "sphere": Sphere(1.0),
    "cylinder": Cylinder(1.0, 2.0),
    "cone": Cone(1.0, 0.2, 2.0),
    "torus": Torus(1.0, 0.3),
    "ellipsoid": Quadric.from_kind("ELLIPSOID", (2.0, 1.0, 0.5), None),
}

SCALINGS = {
    "tiny": np.diag([1e-6, 1e-6, 1e-6, 1.0]),
    "huge": np.diag([1e6, 1e6, 1e6, 1.0]),
    "anisotropic": np.diag([1e-2, 1.0, 1e1, 1.0]),
    "mirror": np.diag([-1.0, 2.0, 0.5, 1.0]),
}


def _placed_case(surface, matrix, rng, count):
    instance = Instance(surface, matrix)
    # Aim at points of the local bounds (widened 20%) mapped to the world: a slender rotated
    # object fills little of its world box.
    lo, hi = surface.bounds()
    targets = instance.world_from_local.apply_points(rng.uniform(1.2 * lo, 1.2 * hi, (count, 3)))
    world_lo, world_hi = instance.bounds()
    size = float(np.max(world_hi - world_lo))
    origins, directions = rays_toward(rng, count, 0.0, 0.0, 5.0 * size)
    origins += targets
    hits = instance.intersect(Rays(origins, directions))
    t_ref, p_ref, _ = exact_nearest_placed(surface, matrix, origins, directions)
    local = instance.local_from_world.apply_points(origins)
    local_distance = np.linalg.norm(local, axis=1) / float(np.max(hi - lo))
    return (
        hits,
        origins,
        directions,
        t_ref,
        p_ref,
        float(np.linalg.cond(matrix[:3, :3])),
        local_distance,
    )


def _check(hits, origins, directions, t_ref, p_ref, condition, local_distance):
    assert np.array_equal(hits.hit, np.isfinite(t_ref))
    assert hits.hit.sum() >= 3
    both = hits.hit
    # t itself: mapping the ray into the local frame perturbs it by ~u·cond(M) relative, a
    # local origin far away (an anisotropic map makes it so along the short axis) adds u·D, and
    # a cone or ellipsoid seen at a slant amplifies both: measured up to 1e-11 relative with
    # cond(M) = 1e3. The contract is the error bound (below); t is checked to
    # 64·u·cond(M)·(local distance / size) relative (≈1e-9 at the worst placement here, never
    # below 1e-12, the torus's own floor), plus 64 ulps of the origin's coordinates.
    speed = np.linalg.norm(directions[both], axis=1)
    relative = np.maximum(64 * 1.1e-16 * condition * local_distance[both], 1e-12)
    allowed = relative * t_ref[both] * speed + 64 * 1.1e-16 * np.abs(origins[both]).sum(axis=1)
    assert np.all(np.abs(hits.t[both] - t_ref[both]) * speed <= allowed)
    assert np.all(np.linalg.norm(hits.point[both] - p_ref[both], axis=1) <= hits.error[both])
    assert np.allclose(np.linalg.norm(hits.normal[both], axis=1), 1.0, rtol=0, atol=1e-15)


@pytest.mark.parametrize("scaling", SCALINGS)
@pytest.mark.parametrize("name", SURFACES)
def test_extreme_and_mirroring_scales(name, scaling, rng):
    matrix = SCALINGS[scaling].copy()
    matrix[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0] @ matrix[:3, :3]
    _check(*_placed_case(SURFACES[name], matrix, rng, sized(30, 200)))


@pytest.mark.parametrize("distance", [1e3, 1e6])
@pytest.mark.parametrize("name", SURFACES)
def test_objects_far_from_the_origin(name, distance, rng):
    # A unit object 1e6 away: the world coordinates keep only ~10 digits of the object's size,
    # so t (≈ the distance to the object, 5 sizes) is still good to 1e-12 relative, but the
    # hit's position on the object only to u·1e6 absolute — the bound must say so.
    matrix = random_affine(rng, (0.5, 2.0), bool(rng.integers(2)), translation=0.0)
    matrix[:3, 3] = distance * np.array([0.6, -0.8, 0.0])
    case = _placed_case(SURFACES[name], matrix, rng, sized(30, 200))
    _check(*case)
    hits = case[0]
    assert np.all(hits.error[hits.hit] >= 1e-16 * distance)
