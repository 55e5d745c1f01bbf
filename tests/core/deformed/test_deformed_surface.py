"""core.deformed: J⁻ᵀ normals vs finite differences, hits on D(S) at known points, bad input."""

import numpy as np
import pytest

from core import Cylinder, Rays, Torus
from core.deformed import DeformedSurface, SimpleDeform

CASES = [
    ("TWIST", "Z", 1.5),
    ("BEND", "Z", 0.8),
    ("TAPER", "Z", 0.8),
    ("STRETCH", "Y", 0.5),
    ("TWIST", "X", -1.0),
    ("BEND", "Y", 1.0),
]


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
    assert at_target.mean() > 0.9  # the rest hit something nearer, t < 3
    assert np.all(hits.t[~at_target] < 3.0)
    assert np.allclose(hits.normal[at_target], world_n[at_target], atol=1e-7)
    assert np.all(
        np.linalg.norm(hits.point - world, axis=1)[at_target] <= hits.error[at_target] + 1e-9
    )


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


def test_folded_bend_finds_the_nearest_of_several_branches(rng):
    """A bend whose centre lies inside the torus (k·r > 1) folds it over itself: preimage
    branches appear in pairs along a ray and lie closer to each other than a step. The march
    must follow each branch (not jump to its neighbour) and see hits just after a birth; the
    reference is a dense scan of F along every preimage candidate."""
    surface = Torus(1.0, 0.35)
    deformation = SimpleDeform("BEND", "X", 0.9, (-0.35, 0.35), (0.1, 0.8))
    assert deformation.k * 1.35 > 1.0  # the outer rim passes the centre
    deformed = DeformedSurface(surface, [deformation])
    lo, hi = deformed.bounds()
    directions = rng.normal(size=(150, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    origins = rng.uniform(lo, hi, size=(150, 3)) - 6.0 * directions
    hits = deformed.intersect(Rays(origins, directions))
    ts = np.linspace(0.0, 12.0, 24001)
    checked = 0
    for i in np.flatnonzero(hits.hit):
        cands = deformation.preimages(origins[i] + ts[:, None] * directions[i])
        first = np.inf
        for branch in range(cands.shape[1]):
            ok = np.isfinite(cands[:, branch]).all(axis=1)
            value = np.full(ts.size, np.nan)
            value[ok] = surface.value(cands[ok, branch])
            change = np.flatnonzero(np.sign(value[:-1]) * np.sign(value[1:]) < 0)
            if change.size:
                first = min(first, ts[change[0]])
        if np.isfinite(first):
            checked += 1
            assert hits.t[i] <= first + 1e-3, (i, hits.t[i], first)
    assert checked > 50


def test_folded_bend_hit_does_not_depend_on_the_batch():
    """Found by tests/addon/test_world_surface.py on Blender 4.2: a ray's hit must not depend on
    which other rays share its batch. (With NumPy 1.26 the batched step points differed in the
    last ulps and the second ray's march met the bend's preimage gap at a limit plane inside a
    step, where the kink search found no point; fixed with the death-and-birth fallback.)"""
    matrix = np.array(
        [
            [1.4258456230163574, -0.23505155742168427, 0.1623414009809494, 1.0],
            [0.4410657584667206, 0.891412079334259, -0.2758813798427582, -2.0],
            [-0.14975014328956604, 0.38747289776802063, 0.7331675887107849, 0.5],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    deformation = SimpleDeform(
        "BEND",
        "X",
        0.8999999761581421,
        (-0.3499999940395355, 0.3499999940395355),
        (0.10000000149011612, 0.8999999761581421),
    )
    deformed = DeformedSurface(Torus(1.0, 0.35), [deformation], matrix)
    origins = np.array(
        [
            [0.14821211559102096, -10.265926415070785, 9.060138937359936],
            [-4.599816429272822, -8.661659381873296, -7.0833788466576735],
        ]
    )
    directions = np.array(
        [
            [0.003033931306655539, 0.736797110260639, -0.676107102146101],
            [0.5908535472965943, 0.5645776229755983, 0.5763195235997599],
        ]
    )
    alone = deformed.intersect(Rays(origins[1:], directions[1:])).t[0]
    together = deformed.intersect(Rays(origins, directions)).t[1]
    assert abs(alone - 11.63496357) < 1e-6
    assert abs(together - alone) < 1e-9
