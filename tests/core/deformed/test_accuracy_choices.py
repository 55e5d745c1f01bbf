"""The deformed family's accuracy choices: the curved-ray step and the refinement tolerance.

``DeformedSurface(step_fraction=, relative_tolerance=)`` (defaults DEFORM_STEP_FRACTION and
DEFORM_RELATIVE_TOLERANCE). References as elsewhere in tests/core/deformed and the stability
suite: a Twist about a sphere's own axis maps the sphere onto itself, so the sphere's mpmath
answer (``exact_nearest``) is exact while the march still follows the curved preimage of the ray;
for a Bend, points of S mapped by D and hit along their own normal (``_surface_points``). The
cost is counted in chords: exact ray-segment intersections with S, the march's unit of work.
"""

import numpy as np
import pytest

from core import Rays, Sphere
from core.deformed import DeformedSurface, SimpleDeform
from core.tolerances import DEFORM_RELATIVE_TOLERANCE, DEFORM_STEP_FRACTION
from harness.reference import exact_nearest
from tests.core.deformed.test_deformed_surface import _deformed, _surface_points
from tests.core.support import perpendicular, random_directions, rays_toward


class _Counted:
    """A core surface whose ``intersect`` counts the chords (rays) it is given."""

    def __init__(self, surface):
        self.surface, self.chords = surface, 0

    def __getattr__(self, name):
        return getattr(self.surface, name)

    def intersect(self, rays):
        self.chords += len(rays)
        return self.surface.intersect(rays)


def _twisted(**choices):
    counted = _Counted(Sphere(1.0))
    return counted, DeformedSurface(
        counted, [SimpleDeform("TWIST", "Z", 2.5, (-1.0, 1.0))], **choices
    )


def _rays(rng, general, grazing):
    """General rays at the sphere, and rays grazing it 1e-3…1e-2 inside its silhouette (where a
    chord that cuts across the curved preimage can miss the shallow dip of the curve into S)."""
    o1, d1 = rays_toward(rng, general, [-1.2] * 3, [1.2] * 3, 4.0)
    normal = random_directions(rng, grazing)
    along = perpendicular(normal, rng)
    depth = 10.0 ** rng.uniform(-3, -2, grazing)
    return (
        np.concatenate([o1, normal * (1.0 - depth)[:, None] - 3.0 * along]),
        np.concatenate([d1, along]),
    )


def _errors(hits, t_ref, p_ref):
    both = hits.hit & np.isfinite(t_ref)
    distance = np.linalg.norm(hits.point[both] - p_ref[both], axis=1)
    assert np.all(distance <= hits.error[both])  # every choice keeps its bound
    return distance, int(np.sum(hits.hit != np.isfinite(t_ref)))


def test_defaults_are_the_tolerance_constants_and_match_mpmath(rng):
    origins, directions = _rays(rng, 20, 20)
    t_ref, p_ref, _ = exact_nearest(Sphere(1.0), origins, directions)
    _, implicit = _twisted()
    _, explicit = _twisted(
        step_fraction=DEFORM_STEP_FRACTION, relative_tolerance=DEFORM_RELATIVE_TOLERANCE
    )
    assert (implicit.step_fraction, implicit.relative_tolerance) == (
        DEFORM_STEP_FRACTION,
        DEFORM_RELATIVE_TOLERANCE,
    )
    a = implicit.intersect(Rays(origins, directions))
    b = explicit.intersect(Rays(origins, directions))
    for field in ("t", "point", "normal", "error", "hit"):
        assert np.array_equal(getattr(a, field), getattr(b, field), equal_nan=field != "hit")
    distance, disagree = _errors(a, t_ref, p_ref)
    assert disagree == 0 and distance.max() < 1e-12


def test_coarser_step_costs_fewer_chords_and_can_lose_grazing_hits(rng):
    origins, directions = _rays(rng, 0, 32)
    t_ref, p_ref, _ = exact_nearest(Sphere(1.0), origins, directions)
    results = {}
    for fraction in (DEFORM_STEP_FRACTION, 0.125, 0.5):
        counted, deformed = _twisted(step_fraction=fraction)
        hits = deformed.intersect(Rays(origins, directions))
        results[fraction] = (counted.chords, *_errors(hits, t_ref, p_ref), hits)
    chords = [results[f][0] for f in (DEFORM_STEP_FRACTION, 0.125, 0.5)]
    assert chords[0] >= chords[1] >= chords[2]
    assert chords[2] < chords[0]
    assert results[DEFORM_STEP_FRACTION][2] == 0
    # A half-size step cuts across the dips of grazing rays: hits are lost (never invented).
    lost_hits = results[0.5][3]
    assert results[0.5][2] > 0
    assert not np.any(lost_hits.hit & ~np.isfinite(t_ref))


def test_coarser_refinement_tolerance_costs_fewer_chords_and_loses_digits(rng):
    origins, directions = _rays(rng, 12, 12)
    t_ref, p_ref, _ = exact_nearest(Sphere(1.0), origins, directions)
    counted_fine, fine = _twisted()
    counted_coarse, coarse = _twisted(relative_tolerance=1e-4)
    hits_fine = fine.intersect(Rays(origins, directions))
    hits_coarse = coarse.intersect(Rays(origins, directions))
    assert counted_coarse.chords <= counted_fine.chords
    d_fine, disagree_fine = _errors(hits_fine, t_ref, p_ref)
    d_coarse, disagree_coarse = _errors(hits_coarse, t_ref, p_ref)
    assert disagree_fine == disagree_coarse == 0
    # The last chord's exact hit makes the error second order in the bracket (~1e-8 of the size
    # for a 1e-4 bracket), while the bound states the bracket itself.
    assert d_coarse.max() > 100.0 * max(d_fine.max(), 1e-16)
    assert np.median(hits_coarse.error[hits_coarse.hit]) > 1e4 * np.median(
        hits_fine.error[hits_fine.hit]
    )


def test_a_bend_hits_its_known_points_and_a_coarser_tolerance_loses_digits(rng):
    surface, default = _deformed("BEND", "Z", 0.8)
    coarse = DeformedSurface(
        surface, default.deformations, default.world_from_local, relative_tolerance=1e-4
    )
    points, normals = _surface_points(rng, surface, 40)
    world, world_n = default.apply(points), default.map_normals(points, normals)
    rays = Rays(world + 3.0 * world_n, -world_n)
    hits = default.intersect(rays)
    at_target = hits.hit & (np.abs(hits.t - 3.0) < 1e-8)
    assert at_target.sum() > 20 and np.all(hits.t[hits.hit & ~at_target] < 3.0)
    coarse_hits = coarse.intersect(rays)
    assert np.array_equal(coarse_hits.hit, hits.hit)
    point_error = {
        name: np.linalg.norm(h.point[at_target] - world[at_target], axis=1)
        for name, h in (("default", hits), ("coarse", coarse_hits))
    }
    assert point_error["coarse"].max() > 100.0 * max(point_error["default"].max(), 1e-16)
    assert np.all(point_error["coarse"] <= coarse_hits.error[at_target] + 1e-12)


@pytest.mark.parametrize("bad", [0.0, -0.1, np.nan, np.inf])
def test_bad_accuracy_choices_are_refused(bad):
    for name in ("step_fraction", "relative_tolerance"):
        with pytest.raises(ValueError, match=name):
            _twisted(**{name: bad})
    with pytest.raises(ValueError, match="at most 1"):
        _twisted(step_fraction=2.0)
