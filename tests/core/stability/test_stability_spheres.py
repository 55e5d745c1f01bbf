"""Stability, categories 1 and 2: tiny spheres far away, and rays grazing spheres and cylinders.

Every bound below is derived from the float64 error model (u = 2⁻⁵³, ``MACHINE_EPSILON``):
a ray from distance D carries an absolute uncertainty of about u·D in the quantities the root
depends on (the origin itself is rounded to that), so that is the floor any answer can reach.
"""

import numpy as np
import pytest

from core import Cylinder, Rays, Sphere
from core.tolerances import MACHINE_EPSILON as U
from harness.reference import exact_nearest
from tests.core.support import perpendicular, random_directions, rays_toward, sized


def _compare(surface, origins, directions):
    hits = surface.intersect(Rays(origins, directions))
    t_ref, p_ref, _ = exact_nearest(surface, origins, directions)
    return hits, t_ref, p_ref


@pytest.mark.parametrize("seed", range(sized(3, 12)))
@pytest.mark.parametrize("radius, distance", [(1e-3, 1e6), (1e-3, 1e4), (1e-6, 1e3), (1.0, 1e8)])
def test_tiny_far_sphere_decides_hits_and_keeps_t_to_a_few_ulps(seed, radius, distance):
    # Bound: t to 8 ulps relative. t ≈ D/|d| is found by q/a or c/q, a handful of roundings on
    # quantities exact to 1–2 ulps (|o| − r and |o| + r are each one rounding, the geometric
    # discriminant cancels nothing), so a few ulps is what a correct solver achieves; the
    # textbook form is off by ~u·D²/r² here, i.e. nothing.
    rng = np.random.default_rng(seed)
    origins, directions = rays_toward(rng, sized(60, 200), -1.6 * radius, 1.6 * radius, distance)
    hits, t_ref, p_ref = _compare(Sphere(radius), origins, directions)
    # Hit/miss decisions: the exact decision is the reference's unless the ray passes within
    # u·D of tangency (then the input's own rounding decides); random targets never do.
    assert np.array_equal(hits.hit, np.isfinite(t_ref))
    assert 5 < hits.hit.sum() < len(hits)
    both = hits.hit
    assert np.max(np.abs(hits.t[both] - t_ref[both]) / t_ref[both]) <= 8 * U
    assert np.all(np.linalg.norm(hits.point[both] - p_ref[both], axis=1) <= hits.error[both])


def test_textbook_formula_is_the_documented_failure_on_tiny_far_spheres(rng):
    # The accuracy choice formula="textbook" is kept as a baseline; it must really differ,
    # otherwise the report would compare two identical things.
    origins, directions = rays_toward(rng, 300, -1.5e-3, 1.5e-3, 1e6)
    stable = Sphere(1e-3).intersect(Rays(origins, directions))
    textbook = Sphere(1e-3, formula="textbook").intersect(Rays(origins, directions))
    assert np.mean(stable.hit != textbook.hit) > 0.1


def _grazing(rng, count, radius, distance, relative_offsets):
    """Rays whose line passes at radius·(1 + δ) from the centre, δ in ``relative_offsets``."""
    centre_to_foot = random_directions(rng, count)
    along = perpendicular(centre_to_foot, rng)
    delta = rng.choice(relative_offsets, count) * rng.choice([-1.0, 1.0], count)
    foot = centre_to_foot * (radius * (1.0 + delta))[:, None]
    origins = foot - distance * along
    return origins, along * rng.uniform(0.5, 2.0, (count, 1)), delta


OFFSETS = [1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12]


@pytest.mark.parametrize("radius, distance", [(1.0, 5.0), (1e-3, 1.0), (1e3, 1e4)])
def test_grazing_sphere_rays(radius, distance, rng):
    origins, directions, delta = _grazing(rng, sized(120, 600), radius, distance, OFFSETS)
    hits, t_ref, p_ref = _compare(Sphere(radius), origins, directions)
    # Decisions: exact wherever the foot distance is off tangency by more than the rounding of
    # the foot itself (~4u·D, D the origin's distance); here |δ|·r ≥ 1e-12·r ≫ 4u·D.
    assert np.array_equal(hits.hit, np.isfinite(t_ref))
    both = hits.hit
    # t: a root of multiplicity two at tangency; with the chord's half-length h = r·√(2|δ|)
    # the error is (rounding of the foot, ~4u·D)·r/h plus a few ulps of t. The bound is that
    # plus a 4× safety factor, and never better than √(u·D·r) (the double-root limit).
    half_chord = radius * np.sqrt(2.0 * np.abs(delta[both]))
    foot_rounding = 4 * U * (distance + radius)
    allowed = (
        4 * (foot_rounding * radius / half_chord + np.sqrt(foot_rounding * radius))
        + 8 * U * t_ref[both]
    )
    speed = np.linalg.norm(directions[both], axis=1)
    assert np.all(np.abs(hits.t[both] - t_ref[both]) * speed <= allowed)
    # The contract: every point within its own error bound of the exact hit.
    assert np.all(np.linalg.norm(hits.point[both] - p_ref[both], axis=1) <= hits.error[both])


@pytest.mark.parametrize("caps", [True, False])
def test_grazing_cylinder_side_rays(caps, rng):
    # The side's cross-section is the sphere case in 2D: same bounds, same reasons.
    count = sized(120, 600)
    cylinder = Cylinder(1.0, 4.0, caps=caps)
    angle = rng.uniform(0.0, 2.0 * np.pi, count)
    delta = rng.choice(OFFSETS, count) * rng.choice([-1.0, 1.0], count)
    radial = np.stack([np.cos(angle), np.sin(angle), np.zeros(count)], axis=1)
    along = np.stack([-np.sin(angle), np.cos(angle), rng.uniform(-0.05, 0.05, count)], axis=1)
    origins = radial * (1.0 + delta)[:, None] - 5.0 * along
    origins[:, 2] = rng.uniform(-0.5, 0.5, count)
    directions = along * rng.uniform(0.5, 2.0, (count, 1))
    hits, t_ref, p_ref = _compare(cylinder, origins, directions)
    assert np.array_equal(hits.hit, np.isfinite(t_ref))
    both = hits.hit & np.isfinite(t_ref)
    half_chord = np.sqrt(2.0 * np.abs(delta[both]))
    foot_rounding = 4 * U * 6.0
    allowed = 4 * (foot_rounding / half_chord + np.sqrt(foot_rounding)) + 8 * U * t_ref[both]
    speed = np.linalg.norm(directions[both], axis=1)
    assert np.all(np.abs(hits.t[both] - t_ref[both]) * speed <= allowed)
    assert np.all(np.linalg.norm(hits.point[both] - p_ref[both], axis=1) <= hits.error[both])
