"""Stability, categories 2 and 6 for the torus, for every solver choice.

Far tori (1e2…1e6 away), thin tori (r/R = 1e-3), spindle and horn tori (r ≥ R), rays along
the axis through the hole, and rays grazing the tube.
"""

import zlib

import numpy as np
import pytest

from core import Rays, Torus
from core.tolerances import MACHINE_EPSILON as U, TORUS_SOLVERS
from harness.reference import exact_nearest
from tests.core.support import perpendicular, rays_toward, sized

_REFERENCES = {}


def _run(torus, origins, directions):
    """Hits and the mpmath reference; the reference is shared by the solvers (same rays)."""
    hits = torus.intersect(Rays(origins, directions))
    key = (torus.major_radius, torus.minor_radius, origins.tobytes(), directions.tobytes())
    if key not in _REFERENCES:
        _REFERENCES[key] = exact_nearest(torus, origins, directions)[:2]
    t_ref, p_ref = _REFERENCES[key]
    return hits, t_ref, p_ref


def _rng(*key):
    """A generator seeded by the case, not the solver: every solver answers the same rays."""
    return np.random.default_rng([20261214] + [zlib.crc32(str(k).encode()) for k in key])


@pytest.mark.parametrize("solver", TORUS_SOLVERS)
@pytest.mark.parametrize("distance", [1e2, 1e4, 1e6])
def test_far_torus(solver, distance):
    rng = _rng("far", distance)
    # The origin is moved to the bounding sphere first, so the quartic is well scaled whatever
    # the distance; what remains is the rounding of the move itself, ≈ u·D in length. Bound on
    # the point: 64·u·D + 1e-12·(R + r) (the quartic's own floor at order-one scale, measured
    # 4e-14 with Newton, 2e-12 without: closed form alone is allowed 1e-10).
    torus = Torus(1.0, 0.25, solver=solver)
    origins, directions = rays_toward(
        rng, sized(40, 160), [-1.2, -1.2, -0.3], [1.2, 1.2, 0.3], distance
    )
    hits, t_ref, p_ref = _run(torus, origins, directions)
    assert np.array_equal(hits.hit, np.isfinite(t_ref))
    assert hits.hit.sum() > 8
    floor = 1e-10 if solver == "closed_form" else 1e-12
    both = hits.hit
    distance_error = np.linalg.norm(hits.point[both] - p_ref[both], axis=1)
    assert distance_error.max() <= 64 * U * distance + floor * 1.25
    assert np.all(distance_error <= hits.error[both])


@pytest.mark.parametrize("solver", TORUS_SOLVERS)
@pytest.mark.parametrize(
    "major, minor",
    [(1.0, 1e-3), (1.0, 1.0), (0.5, 0.8), (1.0, 3.0)],
    ids=["thin", "horn", "spindle", "fat spindle"],
)
def test_thin_spindle_and_horn_tori(solver, major, minor):
    rng = _rng("thin", major, minor)
    # Bound on the point, relative to the tube radius r: 4e-9 (notes: Newton brings a thin
    # tube from 2e-6 to 2e-9 of r; the limit is the rounding of the quartic's coefficients in
    # the shifted frame, so Sturm reaches the same 1e-9, not better); closed form alone loses
    # three more digits on the thin tube: 4e-6.
    torus = Torus(major, minor, solver=solver)
    count = sized(50, 300)
    angle = rng.uniform(0, 2 * np.pi, count)
    targets = np.stack([np.cos(angle), np.sin(angle), np.zeros(count)], axis=1) * major
    targets += rng.uniform(-1.2, 1.2, (count, 3)) * minor
    origins, directions = rays_toward(rng, count, 0.0, 0.0, 4.0 * (major + minor))
    origins += targets
    hits, t_ref, p_ref = _run(torus, origins, directions)
    assert np.array_equal(hits.hit, np.isfinite(t_ref))
    assert hits.hit.sum() > 20
    both = hits.hit
    distance_error = np.linalg.norm(hits.point[both] - p_ref[both], axis=1)
    relative = 4e-6 if solver == "closed_form" else 4e-9
    assert distance_error.max() <= relative * minor
    assert np.all(distance_error <= hits.error[both])


@pytest.mark.parametrize("solver", TORUS_SOLVERS)
def test_rays_along_the_axis(solver, rng):
    # Through the hole of a ring torus: never a hit, exactly (F = (z² + R² − r²)² > 0 there).
    count = sized(20, 100)
    z0 = rng.uniform(2.0, 50.0, count) * rng.choice([-1.0, 1.0], count)
    origins = np.column_stack([np.zeros((count, 2)), z0])
    directions = np.column_stack([np.zeros((count, 2)), -np.sign(z0) * rng.uniform(0.1, 10, count)])
    assert not Torus(1.0, 0.25, solver=solver).intersect(Rays(origins, directions)).hit.any()
    # Along the axis of a spindle torus (r > R) the ray meets the surface only at its two
    # singular points z = ±√(r² − R²), where inner and outer parts touch: F = (z² − 0.64)² has
    # exact double roots. A double root is only good to ~√u of the scale, and whether float64
    # sees it as a touching hit or a near miss is rounding: the closed form keeps such a pair
    # as a grazing hit, Sturm may not. So: |z| = 0.8 to 64·√u, hit or (Sturm only) miss.
    hits = Torus(0.6, 1.0, solver=solver).intersect(Rays(origins, directions))
    if solver != "sturm":
        assert hits.hit.all()
    assert np.abs(np.abs(hits.point[hits.hit, 2]) - 0.8).max(initial=0.0) <= 64 * np.sqrt(U)


@pytest.mark.parametrize("solver", TORUS_SOLVERS)
def test_rays_grazing_the_tube(solver):
    rng = _rng("grazing")
    # A ray tangent to the tube has a double root: the honest limit is ~√u·r (notes), and a
    # ray within ~√u·r of tangency may be decided either way (closed form keeps such complex
    # pairs as grazing hits, Sturm does not). Outside that band decisions must be exact, and
    # every reported point must lie within its own error bound of the exact hit.
    R, r = 1.0, 0.25
    torus = Torus(R, r, solver=solver)
    count = sized(60, 600)
    u, v = rng.uniform(0, 2 * np.pi, (2, count))
    normal = np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)], axis=1)
    surface = np.stack(
        [(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u), r * np.sin(v)], axis=1
    )
    delta = rng.choice([1e-2, 1e-4, 1e-6, 1e-9, 1e-12], count) * rng.choice([-1, 1], count)
    along = perpendicular(normal, rng)
    origins = surface + (delta * r)[:, None] * normal - 3.0 * along
    hits, t_ref, p_ref = _run(torus, origins, along)
    band = np.abs(delta) < 64 * np.sqrt(U)
    assert np.array_equal(hits.hit[~band], np.isfinite(t_ref)[~band])
    both = hits.hit & np.isfinite(t_ref)
    near_ref = np.linalg.norm(hits.point[both] - p_ref[both], axis=1)
    # Where both hit, either the same contact (within the bound) or, in the band, the
    # reference's contact lies on a part of the tube the computed answer saw as a near miss.
    same = near_ref <= hits.error[both]
    assert np.all(same | band[both])
    assert same.mean() > 0.9
