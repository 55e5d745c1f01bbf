"""CSG trees against the mpmath reference, the classic solids, coincident faces and random trees."""

import numpy as np
import pytest

from core import (
    Box,
    Cone,
    Cylinder,
    Difference,
    Instance,
    Intersection,
    Plane,
    Quadric,
    Rays,
    Sphere,
    Torus,
    Union,
    offset_origins,
)
from core.csg import CSG
from harness.mp_csg import exact_first


def _moved(x=0.0, y=0.0, z=0.0, scale=(1.0, 1.0, 1.0), angle=0.0):
    """world_from_local: scale, then a rotation about Z by ``angle``, then a translation."""
    c, s = np.cos(angle), np.sin(angle)
    matrix = np.diag([*scale, 1.0])
    matrix[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ matrix[:3, :3]
    matrix[:3, 3] = (x, y, z)
    return matrix


def _lens():
    return Intersection(Instance(Sphere(1.0), _moved(x=0.6)), Instance(Sphere(1.0), _moved(x=-0.6)))


def _drilled_block():
    return Difference(Box((1.0, 1.0, 0.5)), Cylinder(0.4, 3.0))


def _torus_minus_box():
    return Difference(Torus(1.0, 0.3), Box((2.0, 2.0, 0.5)).transformed(_moved(z=0.5)))


def _aimed_rays(solid, count, rng, spread=0.6):
    lo, hi = solid.bounds()
    centre, size = 0.5 * (lo + hi), float(np.linalg.norm(hi - lo))
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    target = centre + spread * 0.5 * (hi - lo) * rng.uniform(-1.0, 1.0, size=(count, 3))
    return Rays(target - 2.0 * size * direction, direction)


@pytest.mark.parametrize(
    "make",
    [_lens, _drilled_block, _torus_minus_box],
    ids=["lens", "drilled block", "torus minus box"],
)
def test_first_crossing_matches_mpmath_within_its_bound(make, rng):
    solid = make()
    rays = _aimed_rays(solid, 150, rng)
    hits = solid.intersect(rays)
    t_exact = exact_first(solid, rays.origins, rays.directions)
    same = np.isfinite(t_exact) == hits.hit
    # Hit and miss agree on every ray (none of these random rays is closer to an edge than
    # float64's rounding).
    assert same.all(), np.flatnonzero(~same)
    assert hits.hit.sum() > 40
    rows = hits.hit
    speed = np.linalg.norm(rays.directions[rows], axis=1)
    distance = np.abs(hits.t[rows] - t_exact[rows]) * speed
    assert np.all(distance <= hits.error[rows])
    assert np.all(hits.error[rows] < 1e-12)


def test_lens_is_where_both_spheres_are():
    lens = _lens()
    rays = Rays(
        np.array([[-5.0, 0.0, 0.0], [-5.0, 0.5, 0.0], [-5.0, 0.0, 0.9]]),
        np.array([[1.0, 0.0, 0.0]] * 3),
    )
    hits = lens.intersect(rays)
    # Along the axis the lens spans x in [-0.4, 0.4]; off axis at y = 0.5 it starts where
    # the sphere centred at +0.6 begins: x = 0.6 − sqrt(1 − 0.25).
    assert hits.t[0] == pytest.approx(4.6, abs=1e-14)
    assert hits.t[1] == pytest.approx(5.0 + 0.6 - np.sqrt(0.75), abs=1e-14)
    assert not hits.hit[2]
    assert np.allclose(hits.normal[0], [-1.0, 0.0, 0.0])
    assert list(hits.part[:2]) == [0, 0]  # the sphere at +0.6 bounds the lens' left side
    assert lens.bounds()[0][0] == pytest.approx(-0.4)
    assert lens.bounds()[1][0] == pytest.approx(0.4)


def test_drilled_hole_faces_into_the_removed_part():
    block = _drilled_block()
    # Down through the hole: nothing is left on the axis, so the ray passes.
    down = Rays(
        np.array([[0.0, 0.0, 5.0], [0.2, 0.0, 5.0], [0.7, 0.0, 5.0]]),
        np.array([[0.0, 0.0, -1.0]] * 3),
    )
    hits = block.intersect(down)
    assert not hits.hit[0] and not hits.hit[1]
    assert hits.t[2] == pytest.approx(4.5) and np.allclose(hits.normal[2], [0.0, 0.0, 1.0])
    # Across the block at the hole's height: in at x = −1, out into the hole at x = −0.4 with
    # the hole's surface facing the axis (−x here points away from the solid... into the hole).
    across = Rays(np.array([[-5.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    crossings = block.intervals(across)
    assert crossings.t[0].tolist() == pytest.approx([4.0, 4.6, 5.4, 6.0])
    assert crossings.entering[0].tolist() == [True, False, True, False]
    # Leaving the solid into the hole at x = −0.4: the normal is +x, out of the solid.
    assert np.allclose(crossings.normal[0, 1], [1.0, 0.0, 0.0])
    assert list(crossings.part[0]) == [0, 1, 1, 0]


def test_coincident_faces_make_no_spurious_surface():
    # Two unit boxes sharing the face x = 1: the union's crossings are only its outer faces.
    pair = Union(Box((1.0, 1.0, 1.0)), Box((1.0, 1.0, 1.0)).transformed(_moved(x=2.0)))
    rays = Rays(
        np.array([[-5.0, 0.3, 0.2], [5.0, 0.1, 0.0]]), np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    )
    crossings = pair.intervals(rays)
    assert crossings.t[0].tolist() == pytest.approx([4.0, 8.0])
    assert crossings.t[1][:2].tolist() == pytest.approx([2.0, 6.0])
    # A hole exactly as deep as its block: no film is left over it (its caps lie in the
    # block's faces), on every ray straight down the hole, wherever it enters.
    block = Difference(Box((1.0, 1.0, 0.5)), Cylinder(0.4, 1.0))
    xs = np.linspace(-0.39, 0.39, 41)
    down = Rays(
        np.stack([xs, 0.1 * xs, np.full_like(xs, 3.0)], axis=1),
        np.tile([0.0, 0.0, -1.0], (xs.size, 1)),
    )
    assert not block.occluded(down).any()
    # Deterministic: the same answer each time and in either operand order of a union.
    again = Union(Box((1.0, 1.0, 1.0)).transformed(_moved(x=2.0)), Box((1.0, 1.0, 1.0)))
    assert np.array_equal(pair.intervals(rays).t, again.intervals(rays).t)


def test_tangent_operands_and_grazing_rays():
    # Two spheres touching at the origin: a ray through the touching point crosses four times
    # (out of one and into the other at the same point merges into no crossing there).
    touching = Union(
        Sphere(1.0).transformed(_moved(x=-1.0)), Sphere(1.0).transformed(_moved(x=1.0))
    )
    rays = Rays(np.array([[-5.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    crossings = touching.intervals(rays)
    assert crossings.t[0][np.isfinite(crossings.t[0])].tolist() == pytest.approx([3.0, 7.0])
    # A ray tangent to a subtracted cylinder still enters the block it grazes inside.
    block = _drilled_block()
    graze = Rays(np.array([[-5.0, 0.4, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    hits = block.intersect(graze)
    assert hits.t[0] == pytest.approx(4.0)


def test_contains_matches_the_operands_predicates(rng):
    solid = Union(
        _lens(),
        Difference(
            Box((0.5, 0.5, 0.5)).transformed(_moved(z=1.5)), Sphere(0.4).transformed(_moved(z=1.5))
        ),
    )
    points = rng.uniform(-1.5, 2.5, size=(4000, 3))
    lens = (np.linalg.norm(points - [0.6, 0, 0], axis=1) <= 1.0) & (
        np.linalg.norm(points + [0.6, 0, 0], axis=1) <= 1.0
    )
    cube = np.all(np.abs(points - [0, 0, 1.5]) <= 0.5, axis=1)
    ball = np.linalg.norm(points - [0, 0, 1.5], axis=1) <= 0.4
    assert np.array_equal(solid.contains(points), lens | (cube & ~ball))
    assert 0 < solid.contains(points).sum() < points.shape[0]


def test_open_surfaces_are_refused_by_name():
    with pytest.raises(ValueError, match="operand 1 .*Plane.*not a closed solid"):
        Union(Sphere(1.0), Plane(2.0))
    with pytest.raises(ValueError, match="operand 0 .*Cylinder.*not a closed solid"):
        Intersection(Cylinder(1.0, 2.0, caps=False))
    with pytest.raises(ValueError, match="not a closed solid"):
        Difference(Sphere(1.0), Quadric.from_kind("HYPERBOLOID_ONE_SHEET", (1.0, 1.0, 1.0)))
    with pytest.raises(ValueError, match="at least one operand"):
        Union()
    with pytest.raises(ValueError, match="not a closed solid"):
        Cylinder(1.0, 2.0, caps=False).intervals(
            Rays(np.zeros((1, 3)), np.array([[1.0, 0.0, 0.0]]))
        )


def test_half_space_cuts_a_hemisphere():
    hemisphere = Difference(Sphere(2.0), Plane(None))  # z > 0 of the ball
    rays = Rays(
        np.array([[0.0, 0.0, -5.0], [0.0, 0.0, 5.0], [1.0, 0.0, -5.0]]),
        np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]),
    )
    hits = hemisphere.intersect(rays)
    assert hits.t.tolist() == pytest.approx([5.0, 3.0, 5.0])
    # From below the ray meets the cut face first, whose outward normal is +... −z (the plane's
    # +z reversed: the removed half-space lies below).
    assert np.allclose(hits.normal[0], [0.0, 0.0, -1.0])
    assert np.allclose(hits.normal[1], [0.0, 0.0, 1.0])


def test_nested_and_placed_trees():
    # A lens placed by a rotation and scale, inside a union with a torus minus a box.
    placed = Instance(_lens(), _moved(z=2.0, scale=(1.0, 2.0, 1.0), angle=0.3))
    tree = Union(placed, _torus_minus_box())
    assert len(tree.leaves) == 4
    rays = Rays(
        np.array([[0.0, 0.0, 8.0], [1.0, 0.0, -5.0]]), np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    )
    hits = tree.intersect(rays)
    t_exact = exact_first(tree, rays.origins, rays.directions)
    assert np.allclose(hits.t, t_exact, rtol=0, atol=1e-12)
    assert hits.part[1] == 2  # the torus, third leaf
    assert hits.t[1] == pytest.approx(4.7)  # the torus' underside at z = −0.3


def _random_solid(rng, depth=0):
    kinds = ["sphere", "box", "cylinder", "cone", "torus", "ellipsoid"]
    if depth < 2:
        kinds += ["union", "intersection", "difference"] * 2
    kind = kinds[rng.integers(len(kinds))]
    if kind in ("union", "intersection", "difference"):
        operands = [_random_solid(rng, depth + 1) for _ in range(rng.integers(2, 4))]
        return {"union": Union, "intersection": Intersection, "difference": Difference}[kind](
            *operands
        )
    surface = {
        "sphere": lambda: Sphere(rng.uniform(0.3, 1.0)),
        "box": lambda: Box(rng.uniform(0.2, 0.9, size=3)),
        "cylinder": lambda: Cylinder(rng.uniform(0.2, 0.8), rng.uniform(0.5, 2.0)),
        "cone": lambda: Cone(rng.uniform(0.3, 0.9), rng.uniform(0.0, 0.3), rng.uniform(0.5, 2.0)),
        "torus": lambda: Torus(rng.uniform(0.5, 1.0), rng.uniform(0.1, 0.3)),
        "ellipsoid": lambda: Quadric.from_kind("ELLIPSOID", rng.uniform(0.3, 1.0, size=3), None),
    }[kind]()
    rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    matrix = np.eye(4)
    matrix[:3, :3] = rotation * rng.uniform(0.6, 1.5, size=3)
    matrix[:3, 3] = rng.uniform(-0.5, 0.5, size=3)
    return Instance(surface, matrix)


def test_random_trees_are_consistent(rng):
    checked = 0
    for _ in range(12):
        solid = _random_solid(rng)
        if not isinstance(solid, CSG):
            solid = Union(solid)
        rays = (
            _aimed_rays(solid, 300, rng, spread=0.8)
            if np.all(np.isfinite(solid.bounds()[0]))
            else None
        )
        if rays is None:
            continue
        hits = solid.intersect(rays)
        assert not np.isnan(hits.t).any()
        rows = np.flatnonzero(hits.hit)
        if not rows.size:
            continue
        checked += rows.size
        assert np.isfinite(hits.normal[rows]).all() and np.isfinite(hits.error[rows]).all()
        lo, hi = solid.bounds()
        pad = hits.error[rows][:, None] + 1e-12
        assert np.all(hits.point[rows] >= lo - pad) and np.all(hits.point[rows] <= hi + pad)
        # Outward normals: just outside along +n is outside, just inside along −n is inside
        # (away from edges, where the two sides of a step can belong to other faces).
        step = 1e-7
        outside = solid.contains(hits.point[rows] + step * hits.normal[rows])
        inside = solid.contains(hits.point[rows] - step * hits.normal[rows])
        assert (~outside & inside).mean() > 0.97
        # A ray spawned from the hit away from the solid never re-hits the same point.
        leaving = np.where(
            (np.einsum("ij,ij->i", hits.normal[rows], rays.directions[rows]) > 0.0)[:, None],
            rays.directions[rows],
            -rays.directions[rows],
        )
        spawned = Rays(offset_origins(hits.take(rows), leaving), leaving)
        again = solid.intersect(spawned)
        near = again.hit & (
            np.linalg.norm(again.point - hits.point[rows], axis=1) <= 10.0 * hits.error[rows]
        )
        assert not near.any()
    assert checked > 500


@pytest.mark.parametrize("bad", [0, -1, 2.5, "4", True, None])
def test_a_bad_crossing_limit_is_refused_by_name(bad):
    rays = Rays(np.array([[-5.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="max_crossings"):
        Sphere(1.0).intervals(rays, bad if bad is not None else "none")
    with pytest.raises(ValueError, match="max_crossings"):
        Union(Sphere(1.0), max_crossings=bad if bad is not None else 1.0)
