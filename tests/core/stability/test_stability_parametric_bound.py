"""Stability, category 2 for the parametric family: the hit error bound on grazing rays.

Regression (found by scripts/accuracy_report.py): with ``residual_tolerance=1e-9`` the parametric
torus reported, for rays passing within the tolerance of the tube, the tangency point of the near
miss — 0.66 from the exact hit behind it — with a first-order bound |F|/|n·d̂| of 1e-4, taken from
the residual Newton stopped at (before its polish step) and blind to curvature. The bound is now
second order at the reported point (nearest root of φ₀ + g·s + h·s², the cap where none is
certain), so it must hold on every grazing ray at every tolerance. The allowed error is the hit's
own ``error``: that is the contract under test, checked against mpmath (harness.reference).
"""

import numpy as np
import pytest

from core import ParametricSphere, ParametricTorus, Rays, Sphere, Torus
from harness.reference import exact_nearest
from tests.core.support import full_only, perpendicular, random_directions, sized


def _grazing_torus_rays(rng, count, R, r, exponents=(-12, -2), sides=(-1, 1)):
    """Rays tangent to the tube at a random point, offset by δ·r along the normal, |δ|
    log-uniform in 10^exponents, on the given sides (+1: near misses, −1: near-tangent hits)."""
    u, v = rng.uniform(0, 2 * np.pi, (2, count))
    normal = np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)], axis=1)
    point = np.stack(
        [(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u), r * np.sin(v)], axis=1
    )
    along = perpendicular(normal, rng)
    delta = 10.0 ** rng.uniform(*exponents, count) * rng.choice(sides, count)
    return point + (delta * r)[:, None] * normal - 3.0 * (R + r) * along, along


_REFERENCES = {}


def _reference(twin, origins, directions):
    key = (repr(twin), origins.tobytes(), directions.tobytes())
    if key not in _REFERENCES:
        _REFERENCES[key] = exact_nearest(twin, origins, directions)
    return _REFERENCES[key]


def _bound_holds(surface, twin, origins, directions):
    hits = surface.intersect(Rays(origins, directions))
    t_ref, p_ref, _ = _reference(twin, origins, directions)
    both = hits.hit & np.isfinite(t_ref)
    error = np.linalg.norm(hits.point[both] - p_ref[both], axis=1)
    worst = np.max(error / hits.error[both]) if both.any() else 0.0
    assert np.all(error <= hits.error[both]), f"true/bound up to {worst:.3g}"
    # Every ray the exact surface hits off tangency is found (a hit within the tolerance band
    # of tangency may be missed; a miss there may be reported as the near-miss point, with the
    # cap as its bound).
    return hits, t_ref


@pytest.mark.parametrize("tolerance", [1e-13, 1e-9, 1e-6])
def test_parametric_torus_bound_holds_on_near_misses_within_tolerance(tolerance):
    """The reported bug's rays: near misses of the tube by 1e-12…1e-8 of r, which then hit the
    torus behind. Before the fix 1e-9 gave true/bound up to 6e3 here, 1e-6 up to 6e2."""
    rng = np.random.default_rng(5)
    origins, directions = _grazing_torus_rays(rng, sized(60, 600), 1.0, 0.25, (-12, -8), (1,))
    _bound_holds(
        ParametricTorus(1.0, 0.25, residual_tolerance=tolerance),
        Torus(1.0, 0.25),
        origins,
        directions,
    )


@full_only
@pytest.mark.parametrize("tolerance", [1e-13, 1e-9, 1e-6])
def test_parametric_torus_bound_holds_on_grazing_rays(tolerance):
    rng = np.random.default_rng(0)  # the accuracy report's seed: 4 failures at 1e-9 before
    origins, directions = _grazing_torus_rays(rng, 2000, 1.0, 0.25)
    _bound_holds(
        ParametricTorus(1.0, 0.25, residual_tolerance=tolerance),
        Torus(1.0, 0.25),
        origins,
        directions,
    )


@pytest.mark.parametrize("tolerance", [1e-13, 1e-9])
def test_parametric_sphere_bound_holds_on_grazing_rays(tolerance, rng):
    count = sized(60, 1000)
    normal = random_directions(rng, count)
    along = perpendicular(normal, rng)
    delta = 10.0 ** rng.uniform(-12, -2, count) * rng.choice([-1, 1], count)
    origins = normal * (1 + delta)[:, None] - 3.0 * along
    _bound_holds(ParametricSphere(1.0, residual_tolerance=tolerance), Sphere(1.0), origins, along)


def test_bound_stays_tight_off_tangency(rng):
    """The second-order term must not inflate ordinary hits: rays crossing the tube at a slope
    of at least 0.1 keep a bound within 1e-9 of the size (default tolerance)."""
    count = sized(40, 400)
    u, v = rng.uniform(0, 2 * np.pi, (2, count))
    R, r = 1.0, 0.25
    normal = np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)], axis=1)
    point = np.stack(
        [(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u), r * np.sin(v)], axis=1
    )
    side = perpendicular(normal, rng)
    directions = -normal + rng.uniform(-3, 3, (count, 1)) * side
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    origins = point - 1e-3 * directions
    hits, t_ref = _bound_holds(ParametricTorus(R, r), Torus(R, r), origins, directions)
    assert np.array_equal(hits.hit, np.isfinite(t_ref))
    assert np.all(hits.error[hits.hit] <= 1e-9)
