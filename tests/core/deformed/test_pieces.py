"""core.deformed pieces: conservative boxes of pieces of S, the BVH solver against the march,
placement by Instance, statistics.

The pieces' boxes are the ground the BVH stands on: every point of S must map into the box of
the cell it lies in (else a ray could skip its hit). Points of S come from exact ray hits of the
undeformed surface; their cell is found from the cells' own bounds.
"""

import numpy as np
import pytest

from core import Cylinder, Instance, Rays, Sphere, Torus
from core.deformed import DeformedSurface, SimpleDeform
from core.deformed.pieces import piece_boxes
from core.deformed.surface import DeformedStats
from tests.core.deformed.test_deformed_surface import _deformed, _surface_points

CASES = [
    ("TWIST", "Z", 2.5),
    ("BEND", "Z", 0.8),
    ("TAPER", "X", 0.7),
    ("STRETCH", "Y", -0.4),
    ("BEND", "X", 1.4),
]


def _case(mode, axis, factor, surface):
    lo, hi = surface.bounds()
    limit_axis = SimpleDeform.limit_axis_of(mode, axis)
    deformed = DeformedSurface(
        surface, [SimpleDeform(mode, axis, factor, (lo[limit_axis], hi[limit_axis]), (0.1, 0.8))]
    )
    # A twist of the sphere, or of the torus about Z, leaves S unchanged and is intersected
    # as S itself (tests/core/deformed/test_extremes.py); here the general solvers are
    # tested, as they run for every other twist.
    deformed._invariant = False
    return deformed


@pytest.mark.parametrize("mode, axis, factor", CASES)
@pytest.mark.parametrize("surface", [Sphere(1.0), Torus(1.0, 0.3)], ids=["sphere", "torus"])
def test_points_of_s_map_into_their_cells_box(rng, mode, axis, factor, surface):
    deformed = _case(mode, axis, factor, surface)
    lo, hi = surface.bounds()
    box_lo, box_hi, cell_lo, cell_hi = piece_boxes(
        lo, hi, deformed.deform, deformed.local_jacobian, surface.value, surface.gradient
    )
    assert 0 < box_lo.shape[0] <= 8**3
    points, _ = _surface_points(rng, surface, 3000)
    images = deformed.deform(points)
    inside_cell = np.all(
        (points[:, None, :] >= cell_lo[None]) & (points[:, None, :] <= cell_hi[None]), axis=2
    )  # (n, P)
    # Every point of S lies in some kept cell (culling keeps the cells S meets) ...
    assert inside_cell.any(axis=1).all()
    # ... and its image in the box of every kept cell it lies in.
    rows, cells = np.nonzero(inside_cell)
    in_box = np.all((images[rows] >= box_lo[cells]) & (images[rows] <= box_hi[cells]), axis=1)
    assert in_box.all()
    # The surface's pieces (these boxes cut down to the exact boxes of their cells' images,
    # ``SimpleDeform.image_bounds``) hold the same images and are not the whole deformed
    # bounds: empty cells were dropped or shrunk.
    piece_lo, piece_hi = deformed.pieces()
    assert piece_lo.shape == box_lo.shape
    in_piece = np.all((images[rows] >= piece_lo[cells]) & (images[rows] <= piece_hi[cells]), axis=1)
    assert in_piece.all()
    full_lo, full_hi = deformed.bounds()
    assert np.prod(piece_hi - piece_lo, axis=1).sum() < 8 * np.prod(full_hi - full_lo)


def test_cells_without_culling_cover_the_whole_box(rng):
    """A surface that is not a single zero set (a capped cylinder) keeps every cell; points of
    its caps and side map into their cell's box."""
    surface = Cylinder(0.5, 1.5)
    deformed = _case("TWIST", "Z", 2.0, surface)
    lo, hi = surface.bounds()
    box_lo, box_hi, cell_lo, cell_hi = piece_boxes(
        lo, hi, deformed.deform, deformed.local_jacobian, cells=4, lattice=4
    )
    assert box_lo.shape[0] == 4**3
    points = rng.uniform(lo, hi, size=(2000, 3))
    images = deformed.deform(points)
    cell = np.minimum(((points - lo) / (hi - lo) * 4).astype(int), 3)
    index = cell[:, 0] * 16 + cell[:, 1] * 4 + cell[:, 2]
    assert np.all((images >= box_lo[index]) & (images <= box_hi[index]))


def _rays_at(rng, deformed, count):
    lo, hi = deformed.bounds()
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    return Rays(rng.uniform(lo, hi, size=(count, 3)) - 6.0 * directions, directions)


@pytest.mark.parametrize("mode, axis, factor", CASES)
@pytest.mark.parametrize(
    "surface",
    [Sphere(1.0), Torus(1.0, 0.3), Cylinder(0.4, 1.5)],
    ids=["sphere", "torus", "cylinder"],
)
def test_pieces_solver_agrees_with_the_march(rng, mode, axis, factor, surface):
    pieces = _case(mode, axis, factor, surface)
    march = DeformedSurface(pieces.surface, pieces.deformations, method="march")
    rays = _rays_at(rng, pieces, 120)
    a, b = pieces.intersect(rays), march.intersect(rays)
    assert a.hit.sum() > 20
    # Both follow the same curves; where they disagree it is a ray grazing D(S) (a root pair
    # closer than either method's step), at most one or two of 120 random rays.
    assert np.sum(a.hit != b.hit) <= 2
    both = a.hit & b.hit
    close = np.abs(a.t[both] - b.t[both]) <= 1e-8
    assert close.mean() > 0.97
    assert np.all(
        np.abs(a.point[both][close] - b.point[both][close]).max(axis=1)
        <= a.error[both][close] + b.error[both][close]
    )
    assert np.allclose(a.normal[both][close], b.normal[both][close], atol=1e-6)


@pytest.mark.parametrize(
    "mode, axis, factor",
    [("TWIST", "Z", 1.5), ("BEND", "Z", 0.8), ("TAPER", "Z", 0.8), ("STRETCH", "Y", 0.5)],
)
def test_instance_of_a_deformed_surface_gives_the_same_hits(rng, mode, axis, factor):
    """``Instance(DeformedSurface(S, D), M)`` places D(S) like ``DeformedSurface(S, D, M)``."""
    surface, placed = _deformed(mode, axis, factor)  # matrix given to the surface
    matrix = placed.world_from_local.matrix
    instance = Instance(DeformedSurface(surface, placed.deformations), matrix)
    points, normals = _surface_points(rng, surface, 150)
    world, world_n = placed.apply(points), placed.map_normals(points, normals)
    directions = np.cross(world_n, rng.normal(size=world_n.shape))
    rays = Rays(
        np.concatenate([world + 3.0 * world_n, world - 2.0 * directions]),
        np.concatenate([-world_n, directions]),
    )
    a, b = placed.intersect(rays), instance.intersect(rays)
    assert a.hit.sum() > 150
    assert np.array_equal(a.hit, b.hit)
    assert np.allclose(a.t[a.hit], b.t[a.hit], rtol=1e-12, atol=1e-12)
    assert np.allclose(a.point[a.hit], b.point[a.hit], atol=1e-12)
    assert np.allclose(a.normal[a.hit], b.normal[a.hit], atol=1e-9)
    exact = np.abs(a.t - 3.0) < 1e-8
    exact[points.shape[0] :] = False
    assert exact.sum() > 0.6 * points.shape[0]
    distance = np.linalg.norm(b.point[: points.shape[0]] - world, axis=1)[exact[: points.shape[0]]]
    assert np.all(distance <= b.error[: points.shape[0]][exact[: points.shape[0]]])


def test_statistics_are_returned_not_stored(rng):
    deformed = _case("TWIST", "Z", 2.0, Torus(1.0, 0.3))
    rays = _rays_at(rng, deformed, 60)
    hits, stats = deformed.intersect_with_stats(rays)
    assert isinstance(stats, DeformedStats)
    assert stats.rays == 60 and stats.pairs >= stats.segments > 0
    assert stats.samples > 0 and stats.evaluations > 0
    assert not hasattr(deformed, "last_stats")
    assert np.array_equal(deformed.nearest_t(rays), hits.t)
    assert np.array_equal(deformed.occluded(rays), hits.hit)
    _, march_stats = DeformedSurface(
        deformed.surface, deformed.deformations, method="march"
    ).intersect_with_stats(rays)
    assert march_stats.rays == 60 and march_stats.pairs == 0


def test_bad_method_is_refused():
    with pytest.raises(ValueError, match="method"):
        _case("TWIST", "Z", 1.0, Sphere(1.0)).__class__(Sphere(1.0), [], method="chords")


@pytest.mark.parametrize("surface", [Sphere(1.0), Torus(1.0, 0.3)], ids=["sphere", "torus"])
def test_stacked_deformations_agree_with_the_march(rng, surface):
    """A Twist then a Bend (several preimage branches, switching between candidate formulas at
    the bend's limit planes) and a Taper then a Twist, placed by a matrix. Found a bug: a long
    step across a branch switch hid a crossing (3 of 300 rays); switches are now only accepted
    over a sampling step."""
    lo, hi = surface.bounds()
    twist = SimpleDeform("TWIST", "Z", 1.2, (lo[2], hi[2]))
    twisted = twist.apply(np.random.default_rng(0).uniform(lo, hi, size=(2000, 3)))
    bend_axis = SimpleDeform.limit_axis_of("BEND", "X")
    bend = SimpleDeform("BEND", "X", 0.9, SimpleDeform.extent_of(twisted, bend_axis), (0.1, 0.9))
    taper = SimpleDeform("TAPER", "X", 0.5, (lo[0], hi[0]))
    matrix = np.diag([1.5, 0.7, 1.2, 1.0])
    matrix[:3, 3] = [0.3, -2.0, 1.0]
    for stack in ([twist, bend], [taper, twist]):
        pieces = DeformedSurface(surface, stack, matrix)
        march = DeformedSurface(surface, stack, matrix, method="march")
        rays = _rays_at(rng, pieces, 150)
        a, b = pieces.intersect(rays), march.intersect(rays)
        assert a.hit.sum() > 20
        assert np.sum(a.hit != b.hit) <= 1
        both = a.hit & b.hit
        assert np.mean(np.abs(a.t[both] - b.t[both]) <= 1e-8) > 0.97
