"""Stability, category 4: secondary rays leave a surface from ``offset_origins`` (scales 1e-3…1e3).

The offset moves each origin by 2 × the hit's error bound along the normal (plus the rounding
of that move; ``OFFSET_SAFETY``). The exact hit lies within the bound, so the new origin is
beyond the tangent plane at the exact hit: a convex surface is never re-hit by a ray leaving
on the normal's side, and another surface farther than the offset is still found.
"""

import numpy as np
import pytest

from core import Cone, Cylinder, Instance, Plane, Quadric, Rays, Scene, Sphere, offset_origins
from tests.core.support import (
    hit_rows,
    leaving_directions,
    random_affine,
    random_directions,
    rays_toward,
    sized,
)

SCALES = [1e-3, 1.0, 1e3]


def _convex(scale):
    return {
        "sphere": Sphere(scale),
        "cylinder": Cylinder(scale, 2 * scale),
        "cone": Cone(scale, 0.0, 2 * scale),
        "frustum": Cone(scale, 0.3 * scale, scale),
        "ellipsoid": Quadric.from_kind("ELLIPSOID", (3 * scale, scale, 0.5 * scale), None),
    }


def _primary_hits(surface, rng, count, scale):
    lo, hi = surface.bounds()
    centre, half = 0.5 * (lo + hi), 0.55 * (hi - lo)
    origins, directions = rays_toward(rng, count, centre - half, centre + half, 20 * scale)
    hits = surface.intersect(Rays(origins, directions))
    return hit_rows(hits, hits.hit)


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("name", list(_convex(1.0)))
@pytest.mark.parametrize("placed", [False, True])
def test_rays_leaving_a_convex_surface_never_rehit_it(name, scale, placed, rng):
    surface = _convex(scale)[name]
    target = surface
    if placed:
        # Anisotropic, possibly mirrored, far from the origin: the bound is then a world bound.
        target = Instance(
            surface, random_affine(rng, (0.1, 10.0), bool(rng.integers(2)), translation=1e3 * scale)
        )
    hits = _primary_hits(target, rng, sized(400, 3000), scale)
    assert len(hits) > 50
    # n·d ≥ 1e-6: the computed normal is off the exact one by ~1e-16 plus error × curvature;
    # a direction closer to tangent than that is genuinely ambiguous.
    directions = leaving_directions(rng, hits.normal, 1e-6)
    directions *= rng.uniform(1e-2, 1e2, (len(hits), 1))
    again = target.intersect(Rays(offset_origins(hits, directions), directions))
    assert not again.hit.any()
    # The same rays from the raw hit points do re-hit sometimes: the offset is needed.
    raw = target.intersect(Rays(hits.point, directions))
    assert raw.hit.sum() > 0 or name in ("cone", "frustum", "cylinder")


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("name", list(_convex(1.0)))
def test_rays_entering_a_convex_surface_find_its_far_side(name, scale, rng):
    surface = _convex(scale)[name]
    hits = _primary_hits(surface, rng, sized(300, 2000), scale)
    directions = -leaving_directions(rng, hits.normal, 1e-3)
    inner = surface.intersect(Rays(offset_origins(hits, directions), directions))
    # Every inward ray exits on the far side, never at its own starting point.
    assert inner.hit.all()
    assert np.all(np.einsum("ij,ij->i", inner.normal, directions) > 0)
    assert np.all(np.linalg.norm(inner.point - hits.point, axis=1) > 4 * hits.error)


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("gap_factor", [4.0, 64.0])
def test_a_second_surface_just_beyond_the_offset_is_still_found(scale, gap_factor, rng):
    # Two concentric spheres a few error bounds apart (a thin shell, a coat of paint):
    # rays leaving the inner one along its normal must hit the outer one, not skip it.
    inner = Sphere(scale)
    hits = _primary_hits(inner, rng, sized(300, 2000), scale)
    offset = np.linalg.norm(offset_origins(hits, hits.normal) - hits.point, axis=1)
    gap = gap_factor * offset.max()
    shell = Scene([Instance(inner), Instance(Sphere(scale + gap))])
    directions = leaving_directions(rng, hits.normal, 0.5)
    outer = shell.intersect(Rays(offset_origins(hits, directions), directions))
    assert outer.hit.all() and np.all(outer.instance == 1)
    # Two parallel planes: the same along a flat surface, at the same scale.
    origins = rng.uniform(-scale, scale, (200, 3))
    origins[:, 2] = 3 * scale
    down = np.tile([0.0, 0.0, -1.0], (200, 1)) + rng.uniform(-0.3, 0.3, (200, 3)) * [1, 1, 0]
    ground = Plane(None).intersect(Rays(origins, down))
    up = leaving_directions(rng, ground.normal, 0.2)
    starts = offset_origins(ground, up)
    lid = np.eye(4)
    lid[2, 3] = gap_factor * float(np.max(starts[:, 2]))
    assert lid[2, 3] > 0.0
    result = Instance(Plane(None), lid).intersect(Rays(starts, up))
    assert result.hit.all()
    assert not Plane(None).intersect(Rays(starts, up)).hit.any()


def test_offset_origins_rejects_bad_input_and_keeps_misses_nan():
    hits = Sphere(1.0).intersect(Rays([[0.0, 0.0, -3.0], [5.0, 5.0, 5.0]], [[0, 0, 1.0]] * 2))
    origins = offset_origins(hits, [0.0, 0.0, -1.0])
    assert np.isnan(origins[1]).all() and origins[0, 2] < -1.0
    with pytest.raises(ValueError, match="directions"):
        offset_origins(hits, [[np.nan, 0.0, 1.0]] * 2)
    with pytest.raises(ValueError, match="2 rows"):
        offset_origins(hits, random_directions(np.random.default_rng(0), 3))
