"""Stability, category 10 for Bend, Taper and Stretch: rays crossing the Simple Deform limits and
passing near the deform axis.

No closed-form twin exists for these deformations, so the reference is a *known crossing*: a
point q on the undeformed surface S maps to D(q) on the deformed surface, and a ray started a
short distance δ off D(q) and aimed at it crosses D(S) at D(q), at the known parameter t_known.
The points q are chosen on both sides of, and right at, the limit planes (where D's Jacobian
jumps) and next to the deform axis; the rays arrive at a slant, so their curved preimages
D⁻¹(o + t·d) cross the limit planes on the way. The nearest hit can only be at or before the
known crossing, so each case asserts:

- the ray hits, and t ≤ t_known + (its own error bound + 1e-9·size)/|d| — missing the known
  crossing, or reporting a farther one, is the failure a curved-ray march can have;
- the hit lies on D(S): some preimage p of the hit point has |F(p)|/|∇F(p)| ≤ 1e-8·size (the
  march refines to 1e-10 of the size; 100× margin for the preimage's own rounding);
- where the hit is the known crossing (within the bound), its normal is J⁻ᵀn at q within 1e-6 rad
  (float64 Jacobian solve; the same tolerance as the twist cases of category 10).

The bend cases found a bug, now fixed: where the ray passes points with no preimage between the
two sides of a limit plane (a bend does not cover all of space), a crossing just before that gap
was stepped over (3 of 110 rays of "bend X, sphere").
"""

import numpy as np
import pytest

from core import Cylinder, DeformedSurface, Sphere, Torus
from core.deformed import SimpleDeform
from harness.geometry import angles_rad

CASES = {
    "bend X, sphere": ("BEND", "X", 0.8, Sphere(1.0)),
    "bend Z, cylinder": ("BEND", "Z", 1.2, Cylinder(0.4, 2.0)),
    "taper Z, cylinder": ("TAPER", "Z", 0.7, Cylinder(0.6, 2.0)),
    "taper X, torus": ("TAPER", "X", -0.5, Torus(1.0, 0.3)),
    "stretch Z, sphere": ("STRETCH", "Z", 0.6, Sphere(1.0)),
    "stretch Y, cylinder": ("STRETCH", "Y", -0.3, Cylinder(0.5, 1.5)),
}
LIMITS = (0.25, 0.7)


def _surface_points(surface, rng, count):
    """Points on S with outward unit normals, by projecting random points onto it."""
    lo, hi = surface.bounds()
    centre = 0.5 * (lo + hi)
    directions = rng.normal(size=(count * 4, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    from core import Rays

    hits = surface.intersect(Rays(np.broadcast_to(centre, directions.shape) + 0.0, directions))
    if isinstance(surface, Torus):  # the centre is in the hole
        origins = centre + 3.0 * directions
        hits = surface.intersect(Rays(origins, -directions))
    keep = np.flatnonzero(hits.hit)[:count]
    return hits.point[keep], hits.normal[keep]


def _deformed(name):
    mode, axis, factor, surface = CASES[name]
    limit_axis = SimpleDeform.limit_axis_of(mode, axis)
    lo, hi = surface.bounds()
    deformation = SimpleDeform(mode, axis, factor, (lo[limit_axis], hi[limit_axis]), LIMITS)
    return surface, deformation, limit_axis, DeformedSurface(surface, [deformation])


def _targets(surface, deformation, limit_axis, rng):
    """Undeformed points at, beside and between the limit planes, and next to the axis."""
    points, normals = _surface_points(surface, rng, 4000)
    lo, hi = surface.bounds()
    lower, upper = lo[limit_axis], hi[limit_axis]
    planes = [lower + (upper - lower) * limit for limit in LIMITS]
    size = float(np.max(hi - lo))
    coordinate = points[:, limit_axis]
    near_plane = np.min([np.abs(coordinate - plane) for plane in planes], axis=0) < 0.02 * size
    others = [i for i in range(3) if i != limit_axis]
    near_axis = np.hypot(*points[:, others].T) < 0.2 * size
    chosen = np.flatnonzero(near_plane)[:60].tolist() + np.flatnonzero(near_axis)[:30].tolist()
    chosen += list(range(20))  # and some anywhere
    return points[chosen], normals[chosen], size


@pytest.mark.parametrize("name", CASES)
def test_known_crossings_across_limits_and_near_the_axis(name, rng):
    surface, deformation, limit_axis, deformed = _deformed(name)
    q, n, size = _targets(surface, deformation, limit_axis, rng)
    assert len(q) >= 60
    target = deformed.apply(q)
    normal = deformed.map_normals(q, n)
    # Slanted arrival: mostly against the deformed normal, tilted by up to ~50° sideways.
    tangent = np.cross(normal, rng.normal(size=normal.shape))
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    direction = -normal + rng.uniform(0.0, 1.2, (len(q), 1)) * tangent
    direction *= rng.uniform(0.5, 2.0, (len(q), 1))  # t is a parameter, not a length
    delta = 0.05 * size
    t_known = delta / np.linalg.norm(direction, axis=1)
    origins = target - t_known[:, None] * direction
    from core import Rays

    hits = deformed.intersect(Rays(origins, direction))
    speed = np.linalg.norm(direction, axis=1)
    assert hits.hit.all(), f"{np.count_nonzero(~hits.hit)} rays missed their known crossing"
    slack = (hits.error + 1e-9 * size) / speed
    assert np.all(hits.t <= t_known + slack), np.max(hits.t - t_known - slack)
    # On D(S): one of the hit point's preimages lies on S.
    candidates = deformed.preimages(hits.point)  # (N, K, 3), NaN where none
    flat = candidates.reshape(-1, 3)
    parts = np.repeat(hits.part, candidates.shape[1])  # the part of S that was hit
    valid = np.isfinite(flat).all(axis=1)
    distance = np.full(flat.shape[0], np.inf)
    value, _, gradient = surface._part_residual(flat[valid], parts[valid])
    distance[valid] = np.abs(value) / np.maximum(np.linalg.norm(gradient, axis=1), 1e-300)
    on_surface = distance.reshape(candidates.shape[:2]).min(axis=1)
    assert np.all(on_surface <= 1e-8 * size), (
        np.flatnonzero(on_surface > 1e-8 * size),
        on_surface.max(),
    )
    # Where the hit is the known crossing, its normal is J⁻ᵀ n.
    # (Slanted rays may legitimately meet another sheet first: a bend curls the surface.)
    known = np.abs(hits.t - t_known) * speed <= hits.error + 1e-9 * size
    assert known.mean() > 0.5
    assert angles_rad(hits.normal[known], normal[known]).max() < 1e-6
