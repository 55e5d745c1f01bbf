"""Tessellation to a tolerance: measured deviation, exact normals, closed and clean meshes."""

import numpy as np
import pytest

from core import Cone, Cylinder, Plane, Quadric, Sphere, Torus
from core.tessellation import tessellate
from core.tessellation.deviation import project_to_surface, sample_points
from harness.catalogue import surfaces
from harness.geometry import angles_rad

# The catalogue's primitives, and this file's own variants: an uncapped cylinder (the open
# case), a cone with its apex at the bottom and a thin torus (minor/major 0.02, the sag test),
# plus a frustum and a one-sheet hyperboloid at sizes of their own, not the catalogue's (kept
# as the tests were written: the same parameters, the same cases).
SURFACES = {
    **surfaces("sphere", "plane", "cylinder"),
    "open cylinder": Cylinder(0.5, 1.0, caps=False),
    **surfaces("cone"),
    "frustum": Cone(1.0, 0.5, 2.0),
    "inverted cone": Cone(0.0, 1.0, 1.0),
    **surfaces("torus"),
    "thin torus": Torus(1.0, 0.02),
    **surfaces("ellipsoid"),
    "hyperboloid 1": Quadric.from_kind("HYPERBOLOID_ONE_SHEET", (1.0, 0.7, 1.0), (2.0, 2.0, 1.5)),
    **surfaces("hyperboloid 2", "paraboloid", "saddle"),
}
CLOSED = [
    "sphere",
    "cylinder",
    "cone",
    "frustum",
    "inverted cone",
    "torus",
    "thin torus",
    "ellipsoid",
]


@pytest.fixture(scope="module", params=[1e-2, 1e-3])
def tolerance(request):
    return request.param


@pytest.mark.parametrize("name", SURFACES)
def test_measured_deviation_is_within_tolerance(name, tolerance):
    surface = SURFACES[name]
    mesh = tessellate(surface, tolerance)
    assert mesh.max_deviation <= tolerance
    # Re-measure independently at denser samples: points a third of the way along each edge.
    corners = mesh.vertices[mesh.corner_verts]
    starts = mesh.loop_starts
    face = np.repeat(np.arange(mesh.face_count), mesh.face_sizes)
    nxt = starts[face] + (np.arange(len(corners)) - starts[face] + 1) % mesh.face_sizes[face]
    third = corners + (corners[nxt] - corners) / 3.0
    parts = mesh.face_parts[face]
    moved = project_to_surface(surface, third, parts)
    assert np.linalg.norm(third - moved, axis=1).max() <= tolerance


@pytest.mark.parametrize("name", SURFACES)
def test_vertices_lie_on_the_surface_and_normals_are_exact(name):
    surface = SURFACES[name]
    mesh = tessellate(surface, 1e-3)
    corners = mesh.vertices[mesh.corner_verts]
    parts = mesh.face_parts[np.repeat(np.arange(mesh.face_count), mesh.face_sizes)]
    value, _, gradient = surface._part_residual(corners, parts)
    scale = max(1.0, np.abs(mesh.vertices).max())
    gradient_norm = np.linalg.norm(gradient, axis=1)
    regular = gradient_norm > 1e-9
    assert np.all(np.abs(value[regular]) / gradient_norm[regular] < 1e-13 * scale)
    # Corner normals: unit, and equal to the normalised gradient where it is defined.
    assert np.allclose(np.linalg.norm(mesh.corner_normals, axis=1), 1.0, atol=1e-14)
    assert angles_rad(mesh.corner_normals[regular], gradient[regular]).max() < 1e-7


@pytest.mark.parametrize("name", CLOSED)
def test_closed_surfaces_give_closed_meshes(name):
    mesh = tessellate(SURFACES[name], 1e-2)
    corners = mesh.corner_verts
    starts = mesh.loop_starts
    face = np.repeat(np.arange(mesh.face_count), mesh.face_sizes)
    following = (np.arange(len(corners)) - starts[face] + 1) % mesh.face_sizes[face]
    nxt = corners[starts[face] + following]
    directed = np.stack([corners, nxt], axis=1)
    # Every directed edge appears once and its reverse once: closed and consistently wound.
    assert len({tuple(e) for e in directed}) == len(directed)
    assert {tuple(e) for e in directed} == {tuple(e[::-1]) for e in directed}


@pytest.mark.parametrize("name", SURFACES)
def test_faces_wind_with_the_outward_normal_and_have_area(name):
    mesh = tessellate(SURFACES[name], 1e-2)
    corners = mesh.vertices[mesh.corner_verts]
    starts = mesh.loop_starts
    # Newell's normal of each face against its corners' mean analytic normal.
    face = np.repeat(np.arange(mesh.face_count), mesh.face_sizes)
    nxt = starts[face] + (np.arange(len(corners)) - starts[face] + 1) % mesh.face_sizes[face]
    newell = np.add.reduceat(np.cross(corners, corners[nxt]), starts, axis=0)
    area = 0.5 * np.linalg.norm(newell, axis=1)
    mean_normal = np.add.reduceat(mesh.corner_normals, starts, axis=0)
    assert area.min() > 1e-9
    assert np.all(np.einsum("ij,ij->i", newell, mean_normal) > 0)


@pytest.mark.parametrize("name", SURFACES)
def test_uvs_lie_in_the_unit_square(name):
    mesh = tessellate(SURFACES[name], 1e-2)
    assert np.all((mesh.corner_uvs >= 0.0) & (mesh.corner_uvs <= 1.0))


def test_face_count_grows_as_the_tolerance_shrinks():
    counts = [tessellate(Torus(1.0, 0.25), tol).face_count for tol in (1e-1, 1e-2, 1e-3, 1e-4)]
    assert counts == sorted(counts) and counts[-1] > 20 * counts[0]


def test_sample_points_cover_edges_centroids_and_diagonals():
    mesh = tessellate(Plane(2.0), 1.0)
    points, _ = sample_points(mesh)
    assert len(points) == 4 + 1 + 2  # one quad: 4 edges, 1 centroid, 2 diagonals


@pytest.mark.parametrize(
    "surface, tolerance, message",
    [
        (Sphere(1.0), 0.0, "tolerance"),
        (Sphere(1.0), float("nan"), "tolerance"),
        (Sphere(1e3), 1e-9, "too small"),
        (Plane(None), 1e-3, "infinite plane"),
        (Quadric(np.eye(3), c=-1.0), 1e-3, "from_kind"),
        (Quadric.from_kind("HYPERBOLOID_ONE_SHEET", (1, 1, 1), (0.5, 2, 2)), 1e-3, "waist"),
        (Quadric.from_kind("HYPERBOLOID_TWO_SHEETS", (1, 1, 1), (2, 2, 0.5)), 1e-3, "vertex"),
        (Quadric.from_kind("HYPERBOLIC_PARABOLOID", (1, 1, 1), (2, 2, 1)), 1e-3, "saddle"),
    ],
)
def test_untessellable_requests_fail_clearly(surface, tolerance, message):
    with pytest.raises(ValueError, match=message):
        tessellate(surface, tolerance)


@pytest.mark.parametrize("mirror", [False, True])
def test_placed_surfaces_tessellate_within_tolerance_and_wind_outward(mirror):
    from core import Instance

    matrix = np.diag([2.0, 0.5, 1.0, 1.0])
    matrix[:3, 3] = [5.0, -3.0, 1.0]
    if mirror:
        matrix[0, 0] *= -1
    instance = Instance(Torus(1.0, 0.3), matrix)
    mesh = tessellate(instance, 1e-2)
    assert mesh.max_deviation <= 1e-2
    corners = mesh.vertices[mesh.corner_verts]
    starts = mesh.loop_starts
    face = np.repeat(np.arange(mesh.face_count), mesh.face_sizes)
    nxt = starts[face] + (np.arange(len(corners)) - starts[face] + 1) % mesh.face_sizes[face]
    newell = np.add.reduceat(np.cross(corners, corners[nxt]), starts, axis=0)
    mean_normal = np.add.reduceat(mesh.corner_normals, starts, axis=0)
    assert np.all(np.einsum("ij,ij->i", newell, mean_normal) > 0)
