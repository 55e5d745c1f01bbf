"""core.deformed: J⁻ᵀ normals vs finite differences, hits on D(S) at known points, bad input."""

import numpy as np
import pytest

from core import Cylinder, Rays, Torus
from core.deformed import DeformedSurface, SimpleDeform

CASES = [("TWIST", "Z", 1.5), ("BEND", "Z", 0.8), ("TAPER", "Z", 0.8), ("STRETCH", "Y", 0.5),
         ("TWIST", "X", -1.0), ("BEND", "Y", 1.0)]


def _deformed(mode, axis, factor, limits=(0.1, 0.8)):
    surface = Cylinder(0.3, 2.0) if mode == "BEND" and axis != "Z" else Torus(1.0, 0.3)
    lo, hi = surface.bounds()
    axis_index = SimpleDeform.limit_axis_of(mode, axis)
    deformation = SimpleDeform(mode, axis, factor, (lo[axis_index], hi[axis_index]), limits)
    matrix = np.diag([2.0, 1.0, 0.5, 1.0])
    matrix[:3, 3] = [1.0, 2.0, 3.0]
    return surface, DeformedSurface(surface, [deformation], matrix)


def _surface_points(rng, surface, count):
    origins = rng.normal(size=(count, 3))
    origins *= 4.0 / np.linalg.norm(origins, axis=1)[:, None]
    lo, hi = surface.bounds()
    hits = surface.intersect(Rays(origins, rng.uniform(lo, hi, size=(count, 3)) - origins))
    return hits.point[hits.hit], hits.normal[hits.hit]


@pytest.mark.parametrize("mode, axis, factor", CASES)
def test_normals_are_finite_difference_normals(rng, mode, axis, factor):
    surface, deformed = _deformed(mode, axis, factor)
    points, normals = _surface_points(rng, surface, 200)
    tangent_a = np.cross(normals, rng.normal(size=normals.shape))
    tangent_a /= np.linalg.norm(tangent_a, axis=1)[:, None]
    tangent_b = np.cross(normals, tangent_a)
    h = 1e-6
    da = deformed.apply(points + h * tangent_a) - deformed.apply(points - h * tangent_a)
    db = deformed.apply(points + h * tangent_b) - deformed.apply(points - h * tangent_b)
    mapped = deformed.map_normals(points, normals)
    # Away from the limit planes (where D is only C0) the normal is orthogonal to both tangents.
    smooth = np.all(deformed.region(points + 2 * h) == deformed.region(points - 2 * h), axis=1)
    for tangent in (da, db):
        cosine = np.einsum("ij,ij->i", mapped, tangent) / np.linalg.norm(tangent, axis=1)
        assert np.abs(cosine[smooth]).max() < 1e-6


@pytest.mark.parametrize("mode, axis, factor", CASES)
def test_rays_along_the_normal_hit_the_deformed_point(rng, mode, axis, factor):
    surface, deformed = _deformed(mode, axis, factor)
    points, normals = _surface_points(rng, surface, 150)
    world, world_n = deformed.apply(points), deformed.map_normals(points, normals)
    hits = deformed.intersect(Rays(world + 3.0 * world_n, -world_n))
    assert hits.hit.all()
    at_target = np.abs(hits.t - 3.0) < 1e-8
    assert at_target.mean() > 0.9                      # the rest hit something nearer, t < 3
    assert np.all(hits.t[~at_target] < 3.0)
    assert np.allclose(hits.normal[at_target], world_n[at_target], atol=1e-7)
    assert np.all(np.linalg.norm(hits.point - world, axis=1)[at_target] <= hits.error[at_target]
                  + 1e-9)


def test_forward_and_preimage_round_trip(rng):
    for mode, axis, factor in CASES:
        surface, deformed = _deformed(mode, axis, factor)
        points = rng.uniform(*surface.bounds(), size=(100, 3))
        (deformation,) = deformed.deformations
        cands = deformation.preimages(deformation.apply(points))
        best = np.nanmin(np.linalg.norm(cands - points[:, None, :], axis=2), axis=1)
        assert best.max() < 1e-9, mode


def test_bad_input():
    with pytest.raises(ValueError, match="mode"):
        SimpleDeform("WAVE", "Z", 1.0, (0, 1))
    with pytest.raises(ValueError, match="axis"):
        SimpleDeform("TWIST", "W", 1.0, (0, 1))
    with pytest.raises(ValueError, match="extent"):
        SimpleDeform("TWIST", "Z", 1.0, (1, 0))
    deformation = SimpleDeform("TWIST", "Z", 1.0, (-1, 1))
    with pytest.raises(ValueError, match="singular"):
        DeformedSurface(Torus(1.0, 0.3), [deformation], np.diag([1.0, 0.0, 1.0, 1.0]))
    from core import Plane
    with pytest.raises(ValueError, match="bounded"):
        DeformedSurface(Plane(None), [deformation])
