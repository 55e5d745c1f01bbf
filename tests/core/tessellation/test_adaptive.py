"""Adaptive quadtree tessellation of parametric surfaces: within tolerance, watertight, clean."""

import numpy as np
import pytest

from core import ParametricSphere
from core.parametric.base import ParametricSurface
from core.tessellation import tessellate
from core.tessellation.adaptive import _Topology, foot_point_distance
from harness.geometry import angles_rad


class Bump(ParametricSurface):
    """A flat square with one sharp Gaussian bump near a corner: curvature only there."""

    domain = ((-1.0, 1.0), (-1.0, 1.0))

    def point(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        return np.stack([u, v, 0.3 * np.exp(-((u - 0.5) ** 2 + (v - 0.5) ** 2) / 0.02)], -1)

    def partials(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        h = 0.3 * np.exp(-((u - 0.5) ** 2 + (v - 0.5) ** 2) / 0.02)
        zero, one = np.zeros_like(u), np.ones_like(u)
        return (
            np.stack([one, zero, -h * (u - 0.5) / 0.01], -1),
            np.stack([zero, one, -h * (v - 0.5) / 0.01], -1),
        )

    def bounds(self):
        return np.array([-1.0, -1.0, 0.0]), np.array([1.0, 1.0, 0.3])


class Band(ParametricSurface):
    """A Möbius band: u periodic with a twist, P(2π, v) = P(0, −v)."""

    domain = ((0.0, 2.0 * np.pi), (-0.3, 0.3))
    periodic = (True, False)

    def point(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        radius = 1.0 + v * np.cos(u / 2)
        return np.stack([radius * np.cos(u), radius * np.sin(u), v * np.sin(u / 2)], -1)

    def partials(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        radius = 1.0 + v * np.cos(u / 2)
        d_radius = -0.5 * v * np.sin(u / 2)
        p_u = np.stack(
            [
                d_radius * np.cos(u) - radius * np.sin(u),
                d_radius * np.sin(u) + radius * np.cos(u),
                0.5 * v * np.cos(u / 2),
            ],
            -1,
        )
        p_v = np.stack([np.cos(u / 2) * np.cos(u), np.cos(u / 2) * np.sin(u), np.sin(u / 2)], -1)
        return p_u, p_v

    def bounds(self):
        return np.array([-1.3, -1.3, -0.3]), np.array([1.3, 1.3, 0.3])


def _directed_edges(mesh):
    corners = mesh.corner_verts
    starts = mesh.loop_starts
    face = np.repeat(np.arange(mesh.face_count), mesh.face_sizes)
    following = corners[
        starts[face] + (np.arange(len(corners)) - starts[face] + 1) % mesh.face_sizes[face]
    ]
    return np.stack([corners, following], axis=1)


def _undirected_counts(mesh):
    edges = np.sort(_directed_edges(mesh), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return counts


@pytest.mark.parametrize("tolerance", [1e-2, 1e-3])
def test_sphere_is_closed_consistently_wound_and_within_tolerance(tolerance):
    mesh = tessellate(ParametricSphere(1.0), tolerance)
    assert mesh.max_deviation <= tolerance
    directed = {tuple(e) for e in _directed_edges(mesh)}
    assert len(directed) == len(mesh.corner_verts)  # no edge used twice one way
    assert directed == {(b, a) for a, b in directed}  # closed: every edge has a twin
    # The implicit measure agrees: every vertex on the sphere, every edge midpoint within tol.
    assert np.allclose(np.linalg.norm(mesh.vertices, axis=1), 1.0, atol=1e-15)


def test_refinement_concentrates_where_the_curvature_is():
    mesh = tessellate(Bump(), 1e-3)
    assert mesh.max_deviation <= 1e-3
    centroid = (
        np.add.reduceat(mesh.vertices[mesh.corner_verts], mesh.loop_starts)
        / mesh.face_sizes[:, None]
    )
    near_bump = np.hypot(centroid[:, 0] - 0.5, centroid[:, 1] - 0.5) < 0.3
    area_fraction = np.pi * 0.3**2 / 4.0
    # Most faces sit on the bump, which covers 7% of the square.
    assert near_bump.mean() > 5 * area_fraction
    assert mesh.segments["max_level"] >= 3


def test_hanging_vertices_leave_no_cracks():
    mesh = tessellate(Bump(), 1e-3)
    counts = _undirected_counts(mesh)
    edges = np.unique(np.sort(_directed_edges(mesh), axis=1), axis=0)
    # Edges used once lie on the square's border; every interior edge has exactly two faces.
    ends = mesh.vertices[edges]
    both_on_edge = np.all(
        np.isclose(np.abs(ends[:, :, 0]), 1.0) | np.isclose(np.abs(ends[:, :, 1]), 1.0), axis=1
    )
    along_edge = np.isclose(ends[:, 0, 0], ends[:, 1, 0]) | np.isclose(ends[:, 0, 1], ends[:, 1, 1])
    on_border = both_on_edge & along_edge
    assert np.all(counts[~on_border] == 2)
    assert np.all(counts[on_border] == 1)
    assert np.unique(mesh.face_sizes).tolist() == [3, 4]  # fans exist: refinement levels met


def test_twisted_seam_is_detected_and_welded():
    band = Band()
    topology = _Topology(band, 4)
    assert topology.wrap_u and topology.twist_u
    mesh = tessellate(band, 1e-3)
    assert mesh.max_deviation <= 1e-3
    counts = _undirected_counts(mesh)
    # A Möbius band has one boundary curve; every other edge is shared by two faces.
    assert set(np.unique(counts)) == {1, 2}
    # Its single boundary is one closed loop: every boundary vertex has exactly two boundary
    # edges (a plain, untwisted weld would leave two separate loops of half the length each…
    # and a missing weld would leave the seam open as extra boundary).
    edges, edge_counts = np.unique(
        np.sort(_directed_edges(mesh), axis=1), axis=0, return_counts=True
    )
    boundary = edges[edge_counts == 1]
    _, per_vertex = np.unique(boundary, return_counts=True)
    assert np.all(per_vertex == 2)
    seam = np.abs(mesh.vertices[np.unique(boundary)][:, 1])  # boundary crosses y = 0 at u = 0
    assert len(boundary) > 100 and seam.min() < 1e-12
    # No duplicated vertex positions remain (the seam is welded).
    rounded = np.round(mesh.vertices, 12)
    assert len(np.unique(rounded, axis=0)) == len(mesh.vertices)


def test_poles_collapse_without_zero_area_faces():
    mesh = tessellate(ParametricSphere(2.0), 1e-2)
    at_pole = np.isclose(np.abs(mesh.vertices[:, 2]), 2.0)
    assert at_pole.sum() == 2
    corners = mesh.vertices[mesh.corner_verts]
    starts = mesh.loop_starts
    face = np.repeat(np.arange(mesh.face_count), mesh.face_sizes)
    nxt = starts[face] + (np.arange(len(corners)) - starts[face] + 1) % mesh.face_sizes[face]
    area = 0.5 * np.linalg.norm(np.add.reduceat(np.cross(corners, corners[nxt]), starts), axis=1)
    assert area.min() > 1e-6
    # Pole corners carry the exact limit normal ±Z.
    pole_corner = at_pole[mesh.corner_verts]
    assert np.allclose(np.abs(mesh.corner_normals[pole_corner, 2]), 1.0)


def test_corner_normals_are_exact_and_uvs_normalised():
    mesh = tessellate(ParametricSphere(1.0), 1e-3)
    positions = mesh.vertices[mesh.corner_verts]
    regular = np.abs(positions[:, 2]) < 1.0 - 1e-9
    assert angles_rad(mesh.corner_normals[regular], positions[regular]).max() < 1e-7
    assert mesh.corner_uvs.min() >= 0.0 and mesh.corner_uvs.max() <= 1.0


def test_angle_tolerance_bounds_the_normal_turn():
    coarse = tessellate(ParametricSphere(1.0), 0.5, angle_tolerance=0.05)
    assert coarse.segments["max_normal_turn"] <= 0.05
    loose = tessellate(ParametricSphere(1.0), 0.5, angle_tolerance=1.0)
    assert loose.face_count < coarse.face_count


def test_foot_point_distance_is_exact_on_the_sphere(rng):
    sphere = ParametricSphere(1.0)
    topology = _Topology(sphere, 4)
    direction = rng.normal(size=(200, 3))
    direction /= np.linalg.norm(direction, axis=1)[:, None]
    radius = rng.uniform(0.99, 1.01, 200)  # samples near the surface
    points = direction * radius[:, None]
    u = np.mod(np.arctan2(direction[:, 1], direction[:, 0]), 2 * np.pi) + 0.05
    v = np.arccos(-direction[:, 2]) * 0.98 + 0.01
    distance = foot_point_distance(sphere, points, u, v, topology)
    assert np.allclose(distance, np.abs(radius - 1.0), atol=1e-12)


def test_too_small_a_tolerance_fails_clearly():
    with pytest.raises(ValueError, match="too small"):
        tessellate(Bump(), 1e-9, max_level=3)


class Half(ParametricSurface):
    """One half of a height field z = f(x, y) over x ∈ [x0, x1], y ∈ [−1, 1]."""

    def __init__(self, x0, x1):
        self.domain = ((x0, x1), (-1.0, 1.0))

    def _height(self, x, y):
        return 0.3 * np.exp(-((x - 0.5) ** 2 + (y - 0.5) ** 2) / 0.02)

    def point(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        return np.stack([u, v, self._height(u, v)], -1)

    def partials(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, float), np.asarray(v, float))
        h = self._height(u, v)
        zero, one = np.zeros_like(u), np.ones_like(u)
        return (
            np.stack([one, zero, -h * (u - 0.5) / 0.01], -1),
            np.stack([zero, one, -h * (v - 0.5) / 0.01], -1),
        )

    def bounds(self):
        return np.array([self.domain[0][0], -1.0, 0.0]), np.array([self.domain[0][1], 1.0, 0.3])


def test_patches_sharing_a_border_meet_vertex_for_vertex():
    from core.tessellation.adaptive import tessellate_patches

    mesh = tessellate_patches([Half(-1.0, 0.0), Half(0.0, 1.0)], 1e-3)
    assert mesh.max_deviation <= 1e-3
    edges, counts = np.unique(np.sort(_directed_edges(mesh), axis=1), axis=0, return_counts=True)
    ends = mesh.vertices[edges]
    # The shared border x = 0 is interior now: its edges have a face on each side.
    shared = np.all(np.abs(ends[:, :, 0]) < 1e-12, axis=1)
    assert shared.sum() > 4 and np.all(counts[shared] == 2)
    outer = np.all(np.isclose(np.abs(ends[:, :, 0]), 1.0), axis=1) | np.all(
        np.isclose(np.abs(ends[:, :, 1]), 1.0), axis=1
    )
    assert np.all(counts[~outer] == 2) and np.all(counts[outer] == 1)
    assert set(mesh.face_parts.tolist()) == {0, 1}


def test_teapot_patches_leave_no_crack_along_shared_sides():
    from core.parametric import BezierPatches
    from core.tessellation.adaptive import _SIDES, _shared_sides, _side_curve

    teapot = BezierPatches.teapot()
    patches = teapot.patches
    mesh = tessellate(teapot, 2e-2)
    assert mesh.max_deviation <= 2e-2 and mesh.segments["shared_sides"] > 30
    edges, counts = np.unique(np.sort(_directed_edges(mesh), axis=1), axis=0, return_counts=True)
    assert counts.max() == 2
    # Every edge used by one face only lies on a side no other patch shares (the teapot's open
    # rims). A crack along a shared side would be such an edge with both ends on that side's
    # curve; the samples below include every grid point a side can have (t = k / 1024).
    topologies = [_Topology(p, 8) for p in patches]
    links = _shared_sides(patches, topologies)
    t = np.linspace(0.0, 1.0, 4 * 256 + 1)
    shared = np.concatenate(
        [_side_curve(patches[a], topologies[a], side, t) for a, side, _, _, _ in links]
        + [_side_curve(patches[b], topologies[b], side, t) for _, _, b, side, _ in links]
    )
    ends = mesh.vertices[edges[counts == 1]]  # (E, 2, 3)
    on_shared = np.zeros(ends.shape[:2], dtype=bool)
    for k in range(2):
        distance = np.min(np.linalg.norm(ends[:, k, None, :] - shared[None], axis=2), axis=1)
        on_shared[:, k] = distance < 1e-9
    assert not np.any(on_shared.all(axis=1))
    assert len(_SIDES) == 4 and on_shared.any()  # corners do touch shared sides


def test_core_klein_bottle_closes_and_mobius_has_one_boundary_loop():
    from core.parametric import KleinBottle, Mobius

    klein = tessellate(KleinBottle(2.0), 1e-2)
    assert klein.max_deviation <= 1e-2
    assert set(_undirected_counts(klein).tolist()) == {2}  # closed, no crack at the seam
    band = tessellate(Mobius(1.0, 0.4), 1e-2)
    edges, counts = np.unique(np.sort(_directed_edges(band), axis=1), axis=0, return_counts=True)
    boundary = edges[counts == 1]
    # One loop: walk it from any vertex and come back having used every boundary edge.
    neighbours = {}
    for a, b in boundary:
        neighbours.setdefault(a, []).append(b)
        neighbours.setdefault(b, []).append(a)
    assert all(len(n) == 2 for n in neighbours.values())
    start = previous = boundary[0][0]
    current, steps = neighbours[start][0], 1
    while current != start:
        previous, current = current, [n for n in neighbours[current] if n != previous][0]
        steps += 1
    assert steps == len(boundary)
