"""Stability, categories 9 and 10: parametric poles, seams, silhouettes and singular Jacobians;
deformed surfaces where the ray crosses the Simple Deform limits or passes near its axis.

Exact references: each parametric surface here has an implicit twin (the same point set), and a
Twist about a solid of revolution's own axis maps it onto itself (with any limits: outside them
the twist is a rigid rotation by the clamped angle), so the implicit twin's mpmath answer is
the exact answer — while the intersector still follows the curved ray D⁻¹(o + t·d) and carries
normals by J⁻ᵀ. The contract checked: decisions agree off tangency, every hit lies within its
own error bound of the exact hit, normals unit and within 1e-6 rad of the exact normal.
"""

import numpy as np
import pytest

from core import (
    Cone,
    Cylinder,
    DeformedSurface,
    ParametricCone,
    ParametricSphere,
    ParametricTorus,
    Rays,
    Sphere,
    Torus,
)
from core.deformed import SimpleDeform
from harness.reference import exact_nearest
from tests.core.support import perpendicular, random_directions, rays_toward, sized


def _compare(surface, twin, origins, directions, grazing_band=None):
    hits = surface.intersect(Rays(origins, directions))
    t_ref, p_ref, part_ref = exact_nearest(twin, origins, directions)
    sure = np.ones(len(origins), dtype=bool) if grazing_band is None else ~grazing_band
    assert np.array_equal(hits.hit[sure], np.isfinite(t_ref)[sure])
    both = hits.hit & np.isfinite(t_ref)
    assert np.all(np.linalg.norm(hits.point[both] - p_ref[both], axis=1) <= hits.error[both])
    assert np.allclose(np.linalg.norm(hits.normal[hits.hit], axis=1), 1.0, atol=1e-14, rtol=0)
    _, _, gradient = twin._part_residual(p_ref[both], part_ref[both])
    exact = gradient / np.linalg.norm(gradient, axis=1)[:, None]
    chord = np.linalg.norm(hits.normal[both] - exact, axis=1)
    assert np.all(chord <= 1e-6), chord.max()
    return hits


# -- category 9: parametric --------------------------------------------------------------------


def test_parametric_sphere_poles_seam_and_silhouette(rng):
    sphere, twin = ParametricSphere(1.0), Sphere(1.0)
    count = sized(30, 150)
    # Through the poles: along the axis (the Jacobian ∂P/∂u vanishes there).
    z = rng.uniform(2, 9, count) * rng.choice([-1, 1], count)
    poles = (
        np.column_stack([rng.uniform(-1e-9, 1e-9, (count, 2)), z]),
        np.column_stack([np.zeros((count, 2)), -np.sign(z)]),
    )
    # Onto the seam u = 0 (the half-plane y = 0, x > 0), from both sides.
    targets = np.column_stack(
        [np.cos(a := rng.uniform(-1.4, 1.4, count)), np.zeros(count), np.sin(a)]
    )
    d = random_directions(rng, count)
    seam = (targets - 3.0 * d, d)
    for origins, directions in (poles, seam):
        _compare(sphere, twin, origins, directions)
    # Silhouettes: rays at 1e-2…1e-10 of the radius from tangency (decisions may differ only
    # within √(residual tolerance) of tangency, where Newton's residual test cannot tell).
    normal = random_directions(rng, count)
    along = perpendicular(normal, rng)
    delta = rng.choice([1e-2, 1e-4, 1e-6, 1e-8, 1e-10], count) * rng.choice([-1, 1], count)
    origins = normal * (1 + delta)[:, None] - 3.0 * along
    _compare(sphere, twin, origins, along, grazing_band=np.abs(delta) < 1e-5)


def test_parametric_torus_and_cone_near_singular_jacobians(rng):
    count = sized(30, 150)
    # Torus: rays through the hole along the axis and grazing the inner equator.
    origins, directions = rays_toward(rng, count, [-1.3, -1.3, -0.3], [1.3, 1.3, 0.3], 5.0)
    _compare(ParametricTorus(1.0, 0.3), Torus(1.0, 0.3), origins, directions)
    # Cone: through the apex, where ∂P/∂u = 0 (the whole circle u collapses to a point).
    directions = rng.integers(-8, 9, (count, 3)) / 8.0
    directions[~directions.any(axis=1)] = [0.0, 0.0, -1.0]
    origins = np.array([0.0, 0.0, 1.0]) - 3.0 * directions
    hits = ParametricCone(1.0, 0.0, 2.0).intersect(Rays(origins, directions))
    t_ref, p_ref, _ = exact_nearest(Cone(1.0, 0.0, 2.0, caps=False), origins, directions)
    both = hits.hit & np.isfinite(t_ref)
    assert not np.isnan(hits.t).any()
    assert np.all(np.linalg.norm(hits.point[both] - p_ref[both], axis=1) <= hits.error[both])


# -- category 10: deformed -------------------------------------------------------------------

TWISTS = {
    "sphere, full range": (Sphere(1.0), (0.0, 1.0)),
    "sphere, limits 0.25-0.75": (Sphere(1.0), (0.25, 0.75)),
    "cylinder, limits 0.3-0.6": (Cylinder(0.5, 2.0), (0.3, 0.6)),
}


@pytest.mark.parametrize("name", TWISTS)
def test_twist_about_the_own_axis_crossing_limits_and_near_the_axis(name, rng):
    twin, limits = TWISTS[name]
    lo, hi = twin.bounds()
    deformed = DeformedSurface(twin, [SimpleDeform("TWIST", "Z", 2.5, (lo[2], hi[2]), limits)])
    count = sized(12, 60)
    # Rays that cross the limit planes z = lower + (upper − lower)·limit at a slant.
    origins, directions = rays_toward(rng, count, lo * [1, 1, 0.2], hi * [1, 1, 0.2], 4.0)
    _compare(deformed, twin, origins, directions)
    # Rays near the twist axis (x, y within 1e-9…1e-3 of it), nearly parallel to it.
    offset = 10.0 ** rng.uniform(-9, -3, (count, 2)) * rng.choice([-1, 1], (count, 2))
    origins = np.column_stack([offset, np.full(count, -4.0)])
    directions = np.column_stack([rng.uniform(-1e-3, 1e-3, (count, 2)), np.ones(count)])
    _compare(deformed, twin, origins, directions)
