"""Seeded Newton intersection of parametric surfaces: agreement with the implicit sphere and
torus, silhouettes and grazing rays, seams, poles, folded surfaces against a dense brute-force
search, scenes, and honest failure counts."""

import numpy as np
import pytest

from core import (
    Affine,
    BezierPatches,
    Instance,
    Mobius,
    ParametricCone,
    ParametricCylinder,
    ParametricSphere,
    ParametricTorus,
    Rays,
    Revolution,
    Scene,
    Sphere,
    Torus,
)
from harness.catalogue import CATALOGUE
from harness.geometry import angles_rad
from harness.reference import exact_nearest
from tests.core.support import rays_toward


def dense_crossings(surface, origins, directions, resolution=(720, 360), part=None):
    """All crossings of each ray with a dense triangle mesh of the surface: sorted t lists.

    Independent of the intersector (no seeds, no Newton); the crossings are within the mesh's
    chord error (~1e-5 of the size at this resolution) of the exact ones.
    """
    (u_lo, u_hi), (v_lo, v_hi) = surface.domain
    u, v = np.meshgrid(
        np.linspace(u_lo, u_hi, resolution[0] + 1),
        np.linspace(v_lo, v_hi, resolution[1] + 1),
        indexing="ij",
    )
    parts = [None] if part is None else list(part)
    triangles = []
    for p in parts:
        grid = surface.point(u, v) if p is None else surface.point(u, v, part=p)
        a, b = grid[:-1, :-1].reshape(-1, 3), grid[1:, :-1].reshape(-1, 3)
        c, d = grid[1:, 1:].reshape(-1, 3), grid[:-1, 1:].reshape(-1, 3)
        triangles += [(a, b, c), (a, c, d)]
    v0 = np.concatenate([t[0] for t in triangles])
    e1 = np.concatenate([t[1] for t in triangles]) - v0
    e2 = np.concatenate([t[2] for t in triangles]) - v0
    out = []
    for o, d in zip(origins, directions, strict=True):
        pvec = np.cross(d, e2)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / np.einsum("ij,ij->i", e1, pvec)
            tvec = o - v0
            b1 = np.einsum("ij,ij->i", tvec, pvec) * inv
            qvec = np.cross(tvec, e1)
            b2 = (qvec @ d) * inv
            t = np.einsum("ij,ij->i", e2, qvec) * inv
            keep = (b1 >= 0) & (b2 >= 0) & (b1 + b2 <= 1) & (t >= 0)
        out.append(np.sort(t[keep]))
    return out


# -- agreement with the implicit family ----------------------------------------------------------

# (name, parametric factory, implicit factory of the same shape), from the catalogue.
PAIRS = [
    (name, CATALOGUE[f"parametric {shape}"], CATALOGUE[shape])
    for name, shape in (
        ("sphere", "sphere (1.3)"),
        ("torus", "torus"),
        ("thick torus", "torus (1, 0.6)"),
    )
]


@pytest.mark.parametrize("name, make_parametric, make_implicit", PAIRS)
@pytest.mark.parametrize("distance", [0.0, 4.0, 50.0])
def test_agrees_with_implicit_on_seeded_rays(name, make_parametric, make_implicit, distance, rng):
    parametric, implicit = make_parametric(), make_implicit()
    lo, hi = implicit.bounds()
    origins, directions = rays_toward(rng, 3000, lo * 1.1, hi * 1.1, distance)
    rays = Rays(origins, directions)
    hits, stats = parametric.intersect_with_stats(rays)
    expected = implicit.intersect(rays)
    both = hits.hit & expected.hit
    # Hit/miss may differ only for rays grazing the surface: there the implicit normal is
    # within 1e-4 of perpendicular to the ray (|n·d̂| < 1e-4: a sliver of grazing rays).
    differ = hits.hit != expected.hit
    if differ.any():
        t_other = np.where(hits.hit, hits.t, expected.t)[differ]
        points = origins[differ] + t_other[:, None] * directions[differ]
        normals = implicit.gradient(points)
        cosine = np.abs(np.einsum("ij,ij->i", normals, directions[differ]))
        cosine /= np.linalg.norm(normals, axis=1) * np.linalg.norm(directions[differ], axis=1)
        assert (cosine < 1e-4).all(), cosine
    assert differ.sum() <= 2
    relative = np.abs(hits.t[both] - expected.t[both]) / np.abs(expected.t[both])
    assert relative.max() < 1e-10
    assert angles_rad(hits.normal[both], expected.normal[both]).max() < 1e-9
    assert np.allclose(hits.point[both], origins[both] + hits.t[both, None] * directions[both])
    # Failures (rays crossing the seed mesh whose seeds did not converge) happen where the
    # chord mesh pokes out of the torus's saddle-shaped inner side and the exact surface is
    # missed; they are misses of the implicit torus too (checked above), and rare.
    assert stats.failures <= 1e-3 * len(rays)


def test_error_bound_covers_the_exact_hit(rng):
    for _name, make_parametric, make_implicit in PAIRS[:2]:  # the sphere and the torus
        parametric, implicit = make_parametric(), make_implicit()
        lo, hi = implicit.bounds()
        origins, directions = rays_toward(rng, 60, lo, hi, 5.0)
        hits = parametric.intersect(Rays(origins, directions))
        t_exact, points, _ = exact_nearest(implicit, origins, directions)
        rows = hits.hit & np.isfinite(t_exact)
        distance = np.linalg.norm(hits.point[rows] - points[rows], axis=1)
        assert (distance <= hits.error[rows]).all()
        assert (hits.error[rows] < 1e-9).all()


def test_scene_instances_of_parametric_and_implicit_agree(rng):
    matrix = np.array(
        [[1.5, 0.2, 0.0, 0.3], [0.0, 0.7, 0.4, -0.2], [0.1, 0.0, 1.1, 0.5], [0.0, 0.0, 0.0, 1.0]]
    )
    scene = Scene(
        [
            Instance(ParametricTorus(1.0, 0.3), matrix, "p"),
            Instance(ParametricSphere(0.5), Affine.identity(), "s"),
        ]
    )
    reference = Scene(
        [Instance(Torus(1.0, 0.3), matrix, "p"), Instance(Sphere(0.5), Affine.identity(), "s")]
    )
    origins, directions = rays_toward(rng, 2000, [-2, -2, -1], [2, 2, 2], 6.0)
    rays = Rays(origins, directions)
    hits, expected = scene.intersect(rays), reference.intersect(rays)
    both = hits.hit & expected.hit
    assert (hits.hit != expected.hit).sum() <= 2
    assert (hits.instance[both] == expected.instance[both]).all()
    assert np.abs(hits.t[both] / expected.t[both] - 1.0).max() < 1e-10
    assert angles_rad(hits.normal[both], expected.normal[both]).max() < 1e-9
    assert (scene.occluded(rays) == hits.hit).all()


# -- silhouettes, grazing rays, seams, poles ----------------------------------------------------


@pytest.mark.parametrize("gap", [1e-2, 1e-4, 1e-6, 1e-8])
def test_sphere_silhouette_rays_inside_hit_and_outside_miss(gap, rng):
    sphere, implicit = ParametricSphere(1.0), Sphere(1.0)
    count = 400
    axis = rng.normal(size=(count, 3))
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    side = np.cross(axis, rng.normal(size=(count, 3)))
    side /= np.linalg.norm(side, axis=1)[:, None]
    for foot, hit in ((1.0 - gap, True), (1.0 + gap, False)):
        origins = foot * side - 3.0 * axis
        rays = Rays(origins, axis)
        hits = sphere.intersect(rays)
        assert (hits.hit == hit).all(), (~hits.hit).sum()
        if hit:
            expected = implicit.intersect(rays)
            # Near tangency t is conditioned like √gap: compare within 1e-14/√gap.
            assert np.abs(hits.t - expected.t).max() < 1e-13 / np.sqrt(gap)


@pytest.mark.parametrize("gap", [1e-3, 1e-6])
def test_torus_grazing_rays_on_outer_and_inner_equators(gap):
    torus, implicit = ParametricTorus(1.0, 0.25), Torus(1.0, 0.25)
    angles = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
    radial = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
    tangent = np.stack([-np.sin(angles), np.cos(angles), np.zeros_like(angles)], axis=1)
    # Tangent to the outer equator (ρ = 1.25) just inside it, and over the top of the tube.
    outer = Rays(radial * (1.25 - gap) - 3.0 * tangent, tangent)
    top = Rays(radial * 1.0 + np.array([0, 0, 0.25 - gap]) - 3.0 * tangent, tangent)
    for rays in (outer, top):
        hits, expected = torus.intersect(rays), implicit.intersect(rays)
        assert hits.hit.all() and expected.hit.all()
        assert np.abs(hits.t - expected.t).max() < 1e-12 / np.sqrt(gap)


def test_seam_rays_hit_with_wrapped_parameters():
    # Rays hitting exactly the u = 0 seam (the +X half-plane) of sphere, torus and cylinder.
    z = np.linspace(-0.9, 0.9, 19)
    origins = np.stack([np.full_like(z, 5.0), np.zeros_like(z), z], axis=1)
    rays = Rays(origins, np.tile([-1.0, 0.0, 0.0], (z.size, 1)))
    for surface in (ParametricSphere(1.0), ParametricCylinder(1.0, 2.0)):
        hits = surface.intersect(rays)
        assert hits.hit.all()
        u = hits.uv[:, 0]
        assert ((u >= 0.0) & (u < 2.0 * np.pi)).all()
        assert np.minimum(u, 2.0 * np.pi - u).max() < 1e-9
    torus = ParametricTorus(1.0, 0.25)
    tube = np.linspace(-0.2, 0.2, 9)
    origins = np.stack([np.full_like(tube, 5.0), np.zeros_like(tube), tube], axis=1)
    seam_rays = Rays(origins, np.tile([-1.0, 0.0, 0.0], (tube.size, 1)))
    hits, expected = (s.intersect(seam_rays) for s in (torus, Torus(1.0, 0.25)))
    assert hits.hit.all() and np.allclose(hits.t, expected.t, rtol=1e-12)
    # v wraps at the outer equator (z = 0): both parameters are canonical.
    assert ((hits.uv >= 0.0) & (hits.uv < 2.0 * np.pi)).all()


def test_rays_at_and_near_the_poles_agree_with_implicit(rng):
    sphere, implicit = ParametricSphere(1.0), Sphere(1.0)
    count = 500
    targets = np.zeros((count, 3))
    targets[:, 2] = np.where(rng.random(count) < 0.5, 1.0, -1.0)
    targets[:, :2] = rng.normal(scale=1e-7, size=(count, 2)) * (rng.random((count, 1)) < 0.5)
    directions = rng.normal(size=(count, 3))
    directions[:, 2] = -np.sign(targets[:, 2]) * np.abs(directions[:, 2]) - 0.3 * np.sign(
        targets[:, 2]
    )
    rays = Rays(targets - 3.0 * directions, directions)
    hits, expected = sphere.intersect(rays), implicit.intersect(rays)
    assert hits.hit.all() and expected.hit.all()
    assert np.abs(hits.t / expected.t - 1.0).max() < 1e-10
    assert angles_rad(hits.normal, expected.normal).max() < 1e-9


def test_cone_apex_and_rim_are_part_of_the_surface():
    cone = ParametricCone(1.0, 0.0, 2.0)
    # Straight down the axis: the apex at z = 1. Horizontally at the base rim z = −1.
    rays = Rays(
        [[0.0, 0.0, 3.0], [3.0, 0.0, -1.0], [0.0, 3.0, -1.0]],
        [[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]],
    )
    hits = cone.intersect(rays)
    assert hits.hit.all()
    assert np.allclose(hits.t, [2.0, 2.0, 2.0], rtol=1e-9)


# -- folded surfaces: several preimages along one ray -------------------------------------------


def _fold_rays(surface, rng, count):
    lo, hi = surface.bounds()
    targets = rng.uniform(lo * 0.6, hi * 0.6, size=(count, 3))
    directions = rng.normal(size=(count, 3))
    directions[:, 2] *= 0.3  # mostly sideways: many crossings
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    return targets - 2.0 * np.linalg.norm(hi - lo) * directions, directions


@pytest.mark.parametrize(
    "make",
    # This file's Möbius strip is a little wider than the catalogue's (half width 0.45).
    [lambda: Mobius(1.0, 0.45), CATALOGUE["klein"], CATALOGUE["teapot"]],
    ids=["mobius", "klein", "teapot"],
)
def test_nearest_of_several_crossings_wins(make, rng):
    surface = make()
    origins, directions = _fold_rays(surface, rng, 60)
    part = range(32) if isinstance(surface, BezierPatches) else None
    resolution = {"BezierPatches": (48, 48), "Mobius": (720, 24)}.get(
        type(surface).__name__, (480, 240)
    )
    crossings = dense_crossings(surface, origins, directions, resolution, part)
    hits = surface.intersect(Rays(origins, directions))
    size = np.linalg.norm(np.subtract(*surface.bounds()))
    several = 0
    for i, found in enumerate(crossings):
        # Distinct crossings (shared mesh edges report one crossing twice).
        distinct = (
            found[np.concatenate([[True], np.diff(found) > 1e-6 * size])] if found.size else found
        )
        several += distinct.size >= 2
        if distinct.size == 0:
            assert not hits.hit[i]
            continue
        assert hits.hit[i], (i, distinct)
        assert abs(hits.t[i] - distinct[0]) < 2e-3 * size, (i, hits.t[i], distinct)
    assert several >= 10  # the test really exercises folds
    # The reported roots are genuine: P(u, v) is the hit point.
    rows = hits.hit
    extra = {"part": hits.part[rows]} if part is not None else {}
    on_surface = surface.point(hits.uv[rows, 0], hits.uv[rows, 1], **extra)
    assert np.abs(on_surface - hits.point[rows]).max() < 1e-11 * size


def test_teapot_parts_are_patch_indices(rng):
    teapot = BezierPatches.teapot()
    origins, directions = rays_toward(rng, 500, [-2, -1.5, 0.2], [2, 1.5, 3.0], 8.0)
    hits = teapot.intersect(Rays(origins, directions))
    assert hits.hit.sum() > 300
    assert ((hits.part[hits.hit] >= 0) & (hits.part[hits.hit] < 32)).all()
    assert (hits.part[~hits.hit] == -1).all()
    rows = hits.hit
    points = teapot.point(hits.uv[rows, 0], hits.uv[rows, 1], part=hits.part[rows])
    assert np.abs(points - hits.point[rows]).max() < 1e-11
    assert np.allclose(
        teapot.normal(hits.uv[rows, 0], hits.uv[rows, 1], part=hits.part[rows]), hits.normal[rows]
    )


# -- ranges, occlusion and honest failures -------------------------------------------------------


def test_t_range_selects_the_far_root_and_occluded_matches(rng):
    sphere = ParametricSphere(1.0)
    origins, directions = rays_toward(rng, 500, [-0.5] * 3, [0.5] * 3, 4.0)
    near = sphere.intersect(Rays(origins, directions))
    assert near.hit.all()
    far = sphere.intersect(Rays(origins, directions, t_min=near.t * (1 + 1e-6)))
    expected = Sphere(1.0).intersect(Rays(origins, directions, t_min=near.t * (1 + 1e-6)))
    assert far.hit.all() and np.allclose(far.t, expected.t, rtol=1e-10)
    short = Rays(origins, directions, t_max=near.t * (1 - 1e-6))
    assert not sphere.intersect(short).hit.any()
    assert not sphere.occluded(short).any()
    assert sphere.occluded(Rays(origins, directions)).all()


def test_failures_are_misses_and_counted():
    sphere = ParametricSphere(1.0)
    rays = Rays(np.tile([0.3, 0.2, 5.0], (50, 1)), np.tile([0.0, 0.0, -1.0], (50, 1)))
    hits, stats = ParametricSphere(1.0, max_iterations=1).intersect_with_stats(rays)
    # One iteration evaluates the seed only: no seed starts within 1e-13 of the surface.
    assert stats.failures == 50 and not hits.hit.any()
    assert stats.iterations == stats.seeds and stats.converged_seeds == 0
    hits, stats = sphere.intersect_with_stats(rays)
    assert hits.hit.all() and stats.failures == 0 and stats.hits == 50
    assert 2.0 < stats.mean_iterations < 8.0
    # Statistics are returned, never left on the surface (core.Surface).
    assert not hasattr(sphere, "last_stats")


@pytest.mark.parametrize(
    "make",
    [
        # The catalogue's cylinder; a frustum (radius2 0.3) and a four-point profile of this
        # file's own.
        CATALOGUE["parametric cylinder"],
        lambda: ParametricCone(1.0, 0.3, 2.0),
        lambda: Revolution([(0.0, -1.0), (1.0, -0.5), (0.7, 0.5), (0.0, 1.0)]),
    ],
    ids=["cylinder", "cone", "revolution"],
)
def test_open_and_revolved_surfaces_against_brute_force(make, rng):
    surface = make()
    lo, hi = surface.bounds()
    origins, directions = rays_toward(rng, 40, lo, hi, 4.0)
    ruled = isinstance(surface, (ParametricCylinder, ParametricCone))  # straight in v
    crossings = dense_crossings(surface, origins, directions, (720, 4 if ruled else 96))
    hits = surface.intersect(Rays(origins, directions))
    for i, found in enumerate(crossings):
        if found.size == 0:
            assert not hits.hit[i]
        else:
            assert hits.hit[i] and abs(hits.t[i] - found[0]) < 1e-3
