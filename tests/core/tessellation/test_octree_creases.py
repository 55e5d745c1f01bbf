"""Octree meshes of CSG solids at their creases and corners (issue 13, preview meshes).

Each solid is checked against its operands' exact signed distances d (closed forms here, not the
formula the octree meshes): |max(d_A, ±d_B)| is at most the distance from a point to the solid's
boundary, so every vertex, edge midpoint and face centroid must have it within the tolerance;
the corner normals must be the exact normal of the operand the face lies on.
"""

import numpy as np
import pytest

from core import Box, Cylinder, Difference, Instance, Intersection, Sphere, Torus
from core.csg.formula import csg_formula
from core.formula.implicit import ImplicitFormula
from core.tessellation import tessellate
from core.tessellation.octree import _has_kinks, foot_distance
from harness.geometry import angles_rad


def _placed(offset=(0.0, 0.0, 0.0), turn_z=0.0):
    matrix = np.eye(4)
    c, s = np.cos(turn_z), np.sin(turn_z)
    matrix[:2, :2] = [[c, -s], [s, c]]
    matrix[:3, 3] = offset
    return matrix


def _local(matrix, points):
    inverse = np.linalg.inv(matrix)
    return points @ inverse[:3, :3].T + inverse[:3, 3]


# Exact signed distances (negative inside), outward unit normals and feet on the surface of the
# operands, (M,), (M, 3) and (M, 3) at (M, 3) points. A box's normal (and foot) is that of the
# face its argument ``at`` (the face's centroid) lies nearest, since a vertex on a box edge has
# two.
def _sphere(centre, radius):
    def measure(points, at):
        offset = points - centre
        length = np.linalg.norm(offset, axis=1)
        unit = offset / length[:, None]
        return length - radius, unit, centre + radius * unit

    return measure


def _box(half, matrix):
    def measure(points, at):
        q = _local(matrix, points)
        excess = np.abs(q) - half
        distance = np.linalg.norm(np.maximum(excess, 0.0), axis=1) + np.minimum(
            excess.max(axis=1), 0.0
        )
        a = _local(matrix, at)
        rows = np.arange(len(q))
        axis = np.argmax(np.abs(a) - half, axis=1)
        normal = np.zeros_like(q)
        normal[rows, axis] = np.sign(a[rows, axis])
        foot = q.copy()
        foot[rows, axis] = normal[rows, axis] * half[axis]
        return distance, normal @ matrix[:3, :3].T, foot @ matrix[:3, :3].T + matrix[:3, 3]

    return measure


def _z_cylinder(radius, matrix):  # infinite: the holes go through the whole block
    def measure(points, at):
        q = _local(matrix, points)
        rho = np.hypot(q[:, 0], q[:, 1])
        normal = np.stack([q[:, 0] / rho, q[:, 1] / rho, np.zeros_like(rho)], axis=1)
        foot = q + (radius - rho)[:, None] * normal
        return rho - radius, normal @ matrix[:3, :3].T, foot @ matrix[:3, :3].T + matrix[:3, 3]

    return measure


def _torus(major, minor):
    def measure(points, at):
        rho = np.hypot(points[:, 0], points[:, 1])
        tube = np.stack([rho - major, points[:, 2]], axis=1)
        length = np.linalg.norm(tube, axis=1)
        normal = (
            np.stack(
                [tube[:, 0] * points[:, 0] / rho, tube[:, 0] * points[:, 1] / rho, tube[:, 1]],
                axis=1,
            )
            / length[:, None]
        )
        ring = np.stack(
            [major * points[:, 0] / rho, major * points[:, 1] / rho, np.zeros_like(rho)], axis=1
        )
        return length - minor, normal, ring + minor * normal

    return measure


def _cases():
    turn = _placed(turn_z=0.5)
    cut = _placed((0.0, 0.0, 0.6))
    return {
        # name: (solid, [(operand distance, +1 kept / −1 subtracted)], normal angle limit)
        "lens": (
            Intersection(
                Instance(Sphere(1.0), _placed((0.55, 0.0, 0.0))),
                Instance(Sphere(1.0), _placed((-0.55, 0.0, 0.0))),
            ),
            [
                (_sphere(np.array([0.55, 0.0, 0.0]), 1.0), 1),
                (_sphere(np.array([-0.55, 0.0, 0.0]), 1.0), 1),
            ],
            1e-6,
        ),
        "drilled block": (
            Instance(Difference(Box((0.8, 0.8, 0.6)), Cylinder(0.35, 2.0)), turn),
            [(_box(np.array([0.8, 0.8, 0.6]), turn), 1), (_z_cylinder(0.35, turn), -1)],
            1e-6,
        ),
        # The torus is quartic: its corner normals at the crease are second order (see
        # octree._corner_normals); the quadrics' are exact.
        "torus minus box": (
            Difference(Torus(0.8, 0.3), Instance(Box((1.5, 1.5, 0.55)), cut)),
            [(_torus(0.8, 0.3), 1), (_box(np.array([1.5, 1.5, 0.55]), cut), -1)],
            1e-3,
        ),
    }


CASES = _cases()


def _corner_faces(mesh):
    """(C,) face of each corner and (C,) the next corner of the same face."""
    face = np.repeat(np.arange(mesh.face_count), mesh.face_sizes)
    corner = np.arange(mesh.corner_verts.size)
    ends = np.repeat(mesh.loop_starts + mesh.face_sizes, mesh.face_sizes)
    following = np.where(
        corner + 1 == ends, np.repeat(mesh.loop_starts, mesh.face_sizes), corner + 1
    )
    return face, following


def _assert_closed_manifold(mesh):
    """Every edge on exactly two faces, once in each direction (closed, consistently wound)."""
    _, following = _corner_faces(mesh)
    count = len(mesh.vertices)
    directed = mesh.corner_verts * count + mesh.corner_verts[following]
    assert np.unique(directed).size == directed.size, "an edge is used twice in one direction"
    reverse = mesh.corner_verts[following] * count + mesh.corner_verts
    assert np.isin(directed, reverse).all(), "an edge lies on one face only"


@pytest.fixture(scope="module")
def meshes():
    made = {}
    for name, (solid, _, _) in CASES.items():
        lo, hi = solid.bounds()
        for rel in (5e-3, 2e-3):
            tolerance = rel * 0.5 * float(np.max(hi - lo))
            made[name, rel] = (tessellate(solid, tolerance), tolerance)
    return made


@pytest.mark.parametrize("rel", [5e-3, 2e-3])
@pytest.mark.parametrize("name", list(CASES))
def test_a_csg_mesh_is_closed_and_within_its_tolerance_of_the_exact_solid(meshes, name, rel):
    mesh, tolerance = meshes[name, rel]
    _, operands, _ = CASES[name]
    _assert_closed_manifold(mesh)
    assert mesh.max_deviation <= tolerance
    # Samples: vertices, edge midpoints, centroids; the exact CSG bound must be within it too.
    face, following = _corner_faces(mesh)
    corners = mesh.vertices[mesh.corner_verts]
    centroid = np.add.reduceat(corners, mesh.loop_starts) / mesh.face_sizes[:, None]
    samples = np.concatenate([mesh.vertices, 0.5 * (corners + corners[following]), centroid])
    bound = np.max([sign * measure(samples, samples)[0] for measure, sign in operands], axis=0)
    assert np.abs(bound).max() <= tolerance * (1 + 1e-9)
    # Near the size of a smooth surface's mesh, not the hundreds of thousands of faces that
    # cutting across the creases and refining there gave.
    assert mesh.face_count < 12_000


@pytest.mark.parametrize("rel", [5e-3, 2e-3])
@pytest.mark.parametrize("name", list(CASES))
def test_corner_normals_are_the_exact_normals_of_each_faces_own_operand(meshes, name, rel):
    mesh, tolerance = meshes[name, rel]
    _, operands, limit = CASES[name]
    face, _ = _corner_faces(mesh)
    corners = mesh.vertices[mesh.corner_verts]
    centroid = (np.add.reduceat(corners, mesh.loop_starts) / mesh.face_sizes[:, None])[face]
    # The face's own operand: the one whose surface its centroid lies nearest where that
    # surface bounds the solid (its foot on the solid's boundary; a sliver over a hole's rim is
    # nearer to the removed piece of the block's top than to the hole's wall). Slivers along a
    # crease (centroid within a tenth of the tolerance of both) lie on both: skipped.
    at_centroid = np.abs([sign * measure(centroid, centroid)[0] for measure, sign in operands])
    clear = np.sort(at_centroid, axis=0)[1] > 0.1 * tolerance
    feet = [measure(centroid, centroid)[2] for measure, _ in operands]
    bounds = [
        np.max([sign * measure(foot, centroid)[0] for measure, sign in operands], axis=0)
        for foot in feet
    ]
    bounding = np.abs(bounds) <= 1e-3 * tolerance
    own = np.argmin(np.where(bounding | ~bounding.any(axis=0), at_centroid, np.inf), axis=0)
    exact = np.stack([sign * measure(corners, centroid)[1] for measure, sign in operands])
    exact = exact[own, np.arange(own.size)]
    angle = angles_rad(exact, mesh.corner_normals)
    assert clear.mean() > 0.8  # most corners are checked
    assert angle[clear].max() <= limit
    # At the crease: vertices on both operands' surfaces (to 1e-3 of the tolerance) with
    # corners of both operands' faces — their corner normals differ by the crease's angle, not
    # averaged.
    on_surface = np.abs([sign * measure(corners, centroid)[0] for measure, sign in operands])
    on_crease = (on_surface < 1e-3 * tolerance).all(axis=0) & clear
    assert on_crease.sum() >= 50
    vertex = mesh.corner_verts[on_crease]
    both = np.intersect1d(vertex[own[on_crease] == 0], vertex[own[on_crease] == 1])
    assert both.size >= 10


def test_the_sharp_placement_replaces_the_smooth_one_at_a_fraction_of_its_faces():
    solid = CASES["lens"][0]
    lo, hi = solid.bounds()
    tolerance = 5e-3 * 0.5 * float(np.max(hi - lo))
    sharp = tessellate(solid, tolerance)
    smooth = tessellate(solid, tolerance, sharp=False)
    assert sharp.max_deviation <= tolerance
    assert sharp.face_count * 3 < smooth.face_count


def _cube():
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    cross = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    matrix = np.eye(4)
    matrix[:3, :3] = np.eye(3) + np.sin(0.7) * cross + (1 - np.cos(0.7)) * cross @ cross
    matrix[:3, 3] = (0.1, -0.2, 0.05)
    corners = np.array([[i, j, k] for i in (-0.5, 0.5) for j in (-0.5, 0.5) for k in (-0.5, 0.5)])
    return Instance(Box((0.5, 0.5, 0.5)), matrix), corners @ matrix[:3, :3].T + matrix[:3, 3]


def test_a_turned_cube_has_its_eight_corners_as_mesh_vertices():
    cube, corners = _cube()
    formula = csg_formula(cube)
    tolerance = 5e-3 * 0.5 * float(np.max(formula.hi - formula.lo))
    mesh = tessellate(formula, tolerance)
    _assert_closed_manifold(mesh)
    assert mesh.max_deviation <= tolerance
    nearest = np.linalg.norm(mesh.vertices[None, :, :] - corners[:, None, :], axis=2).min(axis=1)
    assert nearest.max() <= tolerance
    assert mesh.face_count < 5_000


def test_a_point_on_a_corner_is_certified_on_the_surface():
    # F = max(|x| − a, ...) keeps one sign along every face normal through a corner of the box;
    # the distance bound looks in the ball around it instead of giving up (inf).
    cube, corners = _cube()
    formula = csg_formula(cube)
    distance = foot_distance(formula.formula, corners, formula.lo, formula.hi)
    assert np.all(distance <= 1e-9)


def test_a_smooth_formula_is_meshed_exactly_as_without_the_sharp_placement():
    sphere = ImplicitFormula("x^2 + y^2 + z^2 - 1", bounds=((-1.2,) * 3, (1.2,) * 3))
    assert not _has_kinks(sphere.formula) and _has_kinks(csg_formula(_cube()[0]).formula)
    with_sharp = tessellate(sphere, 1e-2)
    without = tessellate(sphere, 1e-2, sharp=False)
    assert np.array_equal(with_sharp.vertices, without.vertices)
    assert np.array_equal(with_sharp.corner_normals, without.corner_normals)


def test_features_closer_than_a_leaf_are_meshed_finer_and_measured_honestly():
    # Two turned boxes, one poking through the other: short edges and corners closer together
    # than the first leaves. Faces across several of them do not split into place (a midpoint
    # between two crease vertices on different edges has no crease to go to); the octree meshes
    # once more with leaves half as large and reports what it measures. The smooth placement
    # reached 1.29 times the tolerance with 134,317 faces here.
    from core import Union
    from core.tessellation.octree import face_deviation

    def turned(axis, angle, offset=(0.0, 0.0, 0.0)):
        axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
        cross = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        matrix = np.eye(4)
        matrix[:3, :3] = np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross
        matrix[:3, 3] = offset
        return matrix

    solid = Union(
        Instance(Box((0.5, 0.5, 0.5)), turned((1, 1, 0), 0.3)),
        Instance(Box((0.3, 0.7, 0.3)), turned((0, 1, 1), 0.8, (0.4, 0.2, 0.1))),
    )
    formula = csg_formula(solid)
    lo, hi = solid.bounds()
    tolerance = 5e-3 * 0.5 * float(np.max(hi - lo))
    mesh = tessellate(formula, tolerance)
    _assert_closed_manifold(mesh)
    assert mesh.segments["passes"] == 2
    assert mesh.max_deviation == pytest.approx(
        face_deviation(formula, mesh, tolerance).max(), rel=1e-12
    )
    assert mesh.max_deviation < 1.2 * tolerance
    assert mesh.face_count < 30_000


def test_walls_thinner_than_a_leaf_do_not_multiply_the_faces():
    # A sphere minus a cube whose edges pass 0.02 inside the sphere: the walls left along them
    # are thinner than the leaves, and no split resolves them. The refinement stops once two
    # rounds no longer lower the measured deviation (the smooth placement, refining all its ten
    # rounds, made 5,115,720 faces in 167 s here); the deviation is reported as measured.
    from core.tessellation.octree import face_deviation

    solid = Difference(Sphere(0.8), Box((0.55, 0.55, 0.55)))
    formula = csg_formula(solid)
    lo, hi = solid.bounds()
    tolerance = 5e-3 * 0.5 * float(np.max(hi - lo))
    mesh = tessellate(formula, tolerance)
    _assert_closed_manifold(mesh)
    assert mesh.face_count < 100_000
    assert mesh.max_deviation > tolerance
    assert mesh.max_deviation == pytest.approx(
        face_deviation(formula, mesh, tolerance).max(), rel=1e-12
    )
