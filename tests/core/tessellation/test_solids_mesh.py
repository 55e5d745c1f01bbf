"""core/tessellation/solids.py: meshes of the box, the disc/annulus and the partial primitives.

Each mesh is checked against closed forms written here, independently of the code under test:
its vertices on the surface and inside its limits, the cut edges exactly on the limits, the
corner normals exact, and the deviation within the tolerance, re-measured at other points.
"""

import numpy as np
import pytest

from core import Box, Cone, Cylinder, Disc, Partial, Rays, Sphere, Torus
from core.tessellation import tessellate
from core.tessellation.solids import rim_deviation

TOLERANCE = 1e-3


def corner_points(mesh):
    return mesh.vertices[mesh.corner_verts]


def face_of_corner(mesh):
    return np.repeat(np.arange(mesh.face_count), mesh.face_sizes)


def edge_thirds(mesh):
    """Points a third and two thirds along every face edge (not the measure's midpoints)."""
    corners = corner_points(mesh)
    faces = face_of_corner(mesh)
    starts = mesh.loop_starts[faces]
    sizes = mesh.face_sizes[faces]
    following = starts + (np.arange(len(corners)) - starts + 1) % sizes
    a, b = corners, corners[following]
    return np.concatenate([a + (b - a) / 3.0, a + 2.0 * (b - a) / 3.0])


# -- box ------------------------------------------------------------------------------------------
def test_box_is_six_planar_quads_on_its_eight_corners_with_split_exact_normals():
    box = Box((1.0, 2.0, 0.5))
    mesh = tessellate(box, TOLERANCE)
    assert (mesh.face_count, mesh.vertices.shape[0]) == (6, 8)
    assert list(mesh.face_sizes) == [4] * 6
    # Welded: the eight corners of the box, each exactly.
    assert {tuple(v) for v in mesh.vertices} == {
        (x, y, z) for x in (-1.0, 1.0) for y in (-2.0, 2.0) for z in (-0.5, 0.5)
    }
    corners = corner_points(mesh)
    normals = mesh.corner_normals
    for face in range(6):
        rows = slice(4 * face, 4 * face + 4)
        axis = mesh.face_parts[face] // 2
        sign = 1.0 if mesh.face_parts[face] % 2 else -1.0
        expected = np.zeros(3)
        expected[axis] = sign
        # Every corner of the face carries that face's normal (sharp edges: three normals per
        # vertex) and lies in the face's plane.
        assert np.array_equal(normals[rows], np.tile(expected, (4, 1)))
        assert np.all(corners[rows, axis] == sign * box.size[axis])
        # Wound outward: Newell's normal of the quad points along the face normal.
        quad = corners[rows]
        newell = np.cross(quad, np.roll(quad, -1, axis=0)).sum(axis=0)
        assert np.dot(newell, expected) > 0.0
    assert sorted(mesh.face_parts) == list(range(6))
    assert mesh.max_deviation == 0.0


# -- disc and annulus ---------------------------------------------------------------------------
@pytest.mark.parametrize("radius, inner", [(1.0, 0.0), (2.0, 0.5), (3.0, 2.9)])
def test_disc_is_a_polar_grid_within_tolerance_of_its_rims(radius, inner):
    disc = Disc(radius, inner)
    mesh = tessellate(disc, TOLERANCE)
    rho = np.hypot(mesh.vertices[:, 0], mesh.vertices[:, 1])
    assert np.all(mesh.vertices[:, 2] == 0.0)
    assert np.all(rho <= radius * (1 + 1e-15)) and np.all(rho >= inner * (1 - 1e-15))
    assert np.isclose(rho.max(), radius, rtol=1e-15, atol=0)
    up = np.tile([0.0, 0.0, 1.0], (len(mesh.corner_verts), 1))
    assert np.array_equal(mesh.corner_normals, up)
    # The sag of the outer rim's chords, from the segment count: R (1 − cos(π/n)). The mesh lies
    # in the plane, so only the rim measure can see it: it must be measured and within tolerance.
    n = mesh.segments["u"]
    sag = radius * (1.0 - np.cos(np.pi / n))
    assert 0.0 < sag <= mesh.max_deviation * (1 + 1e-9)
    assert mesh.max_deviation <= TOLERANCE
    # Faces wind to +Z (the disc's normal).
    corners = corner_points(mesh)
    first = corners[mesh.loop_starts]
    second = corners[mesh.loop_starts + 1]
    third = corners[mesh.loop_starts + 2]
    assert np.all(np.cross(second - first, third - first)[:, 2] > 0.0)


def test_rim_measure_sees_an_annulus_inner_chords_through_the_hole():
    mesh = tessellate(Disc(1.0, 0.5), 1e-2)
    n = mesh.segments["u"]
    # Outer chords sag 1·(1 − cos(π/n)), inner ones 0.5·(…): the outer is larger; the measure
    # must equal it to rounding, not exceed it (it is an exact distance for a circle).
    assert np.isclose(rim_deviation(mesh), 1.0 - np.cos(np.pi / n), rtol=1e-9)


# -- partial primitives --------------------------------------------------------------------------
def sphere_distance(points, r=1.0):
    return np.abs(np.linalg.norm(points, axis=1) - r)


def torus_distance(points, R=1.0, r=0.25):
    return np.abs(np.hypot(np.hypot(points[:, 0], points[:, 1]) - R, points[:, 2]) - r)


def frustum_side_distance(points, r1, r2, depth):
    """Distance to the infinite cone (or cylinder) through the side."""
    rho = np.hypot(points[:, 0], points[:, 1])
    slope = (r2 - r1) / depth
    radius_at = r1 + slope * (points[:, 2] + 0.5 * depth)
    return np.abs(rho - radius_at) / np.sqrt(1.0 + slope * slope)


PARTIALS = {
    "sphere sector, cut both ends": (Partial(Sphere(1.0), 1.5 * np.pi, (-0.5, 0.8)), "sphere"),
    "sphere sector, poles": (Partial(Sphere(1.0), 1.5 * np.pi), "sphere"),
    "upper hemisphere": (Partial(Sphere(1.0), 2.0 * np.pi, (0.0, 2.0)), "sphere"),
    "half cylinder, top cut": (Partial(Cylinder(1.0, 2.0, True), np.pi, (-2.0, 0.5)), "side"),
    "half cone with base cap": (Partial(Cone(1.0, 0.0, 2.0, True), np.pi), "side"),
    "frustum wedge, both caps": (Partial(Cone(0.5, 1.0, 2.0, True), 1.0, (-1.0, 1.0)), "side"),
    "torus band": (Partial(Torus(1.0, 0.25), np.pi, (-0.1, 0.2)), "torus"),
    "torus top": (Partial(Torus(1.0, 0.25), 2.0 * np.pi, (0.1, 2.0)), "torus"),
    "torus bottom": (Partial(Torus(1.0, 0.25), 2.0 * np.pi, (-2.0, 0.1)), "torus"),
    "torus sector": (Partial(Torus(1.0, 0.25), 3.0), "torus"),
}


def distance(surface, kind, points, parts):
    whole = surface.surface
    if kind == "sphere":
        return sphere_distance(points, whole.radius)
    if kind == "torus":
        return torus_distance(points, whole.major_radius, whole.minor_radius)
    r1, r2 = (
        (whole.radius, whole.radius)
        if isinstance(whole, Cylinder)
        else (whole.radius1, whole.radius2)
    )
    half = 0.5 * whole.depth
    return np.where(
        parts == 0,
        frustum_side_distance(points, r1, r2, whole.depth),
        np.abs(np.abs(points[:, 2]) - half),
    )


@pytest.mark.parametrize("name", PARTIALS)
def test_partial_mesh_lies_on_the_swept_part_with_exact_normals(name):
    surface, kind = PARTIALS[name]
    mesh = tessellate(surface, TOLERANCE)
    assert mesh.max_deviation <= TOLERANCE
    vertices = mesh.vertices
    # Inside the limits: z in [z_min, z_max] ∩ the primitive's, azimuth in [0, phi_max].
    lo, hi = surface.bounds()
    assert np.all(vertices[:, 2] >= lo[2]) and np.all(vertices[:, 2] <= hi[2])
    phi = np.arctan2(vertices[:, 1], vertices[:, 0]) % (2.0 * np.pi)
    rho = np.hypot(vertices[:, 0], vertices[:, 1])
    swept = (phi <= surface.phi_max + 1e-12) | (phi >= 2.0 * np.pi - 1e-12) | (rho < 1e-12)
    assert swept.all()
    # The cut edges lie exactly on the limits (the z-limits within the primitive's height).
    for z_limit in (surface.z_min, surface.z_max):
        if lo[2] < z_limit < hi[2] or z_limit in (lo[2], hi[2]):
            assert np.any(vertices[:, 2] == z_limit)
    if surface.phi_max < 2.0 * np.pi:
        end = np.array([np.cos(surface.phi_max), np.sin(surface.phi_max)])
        on_cut = np.abs(vertices[:, :2] @ np.array([-end[1], end[0]])) <= 1e-15 * (1 + rho)
        assert on_cut.sum() >= 2
    # Vertices on the surface, and the mesh within tolerance at points the measure did not use.
    parts_of_corner = mesh.face_parts[face_of_corner(mesh)]
    corners = corner_points(mesh)
    assert distance(surface, kind, corners, parts_of_corner).max() <= 1e-12
    thirds = edge_thirds(mesh)
    assert distance(surface, kind, thirds, np.tile(parts_of_corner, 2)).max() <= TOLERANCE
    # Exact corner normals: the primitive's own normal at each corner, unit length.
    # A cone's apex has no normal of its own: there each face's corner takes its generator's
    # (as Blender's smooth cone does), the normal at the apex's neighbours along that face.
    apex = (parts_of_corner == 0) & (np.hypot(corners[:, 0], corners[:, 1]) == 0.0)
    expected = surface.surface._normal(corners, parts_of_corner)
    assert np.abs(mesh.corner_normals - expected)[~apex].max() <= 1e-12
    assert np.allclose(np.linalg.norm(mesh.corner_normals, axis=1), 1.0, rtol=0, atol=1e-15)
    # No caps over the cuts: every face lies on a part of the primitive that the core keeps.
    assert set(mesh.face_parts) <= set(range(len(surface.parts)))


def test_partial_mesh_agrees_with_the_core_intersection():
    """Rays aimed at the face centres of the mesh hit the partial surface within tolerance
    of the mesh, and rays aimed into the cut-away sector miss it (the mesh has nothing there)."""
    surface = Partial(Sphere(1.0), 1.5 * np.pi, (-0.5, 0.8))
    mesh = tessellate(surface, TOLERANCE)
    centres = (
        np.add.reduceat(corner_points(mesh), mesh.loop_starts, axis=0) / mesh.face_sizes[:, None]
    )
    origins = 3.0 * centres / np.linalg.norm(centres, axis=1, keepdims=True)
    hits = surface.intersect(Rays(origins, centres - origins))
    assert hits.hit.all()
    assert np.linalg.norm(hits.point - centres, axis=1).max() <= 2.0 * TOLERANCE
    # The missing quarter (azimuth 270°..360°) and the cap above z = 0.8: no hit from outside
    # along rays that meet the whole sphere only there.
    phi = np.linspace(1.55 * np.pi, 1.95 * np.pi, 16)
    inward = -np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], 1)
    rays = Rays(-3.0 * inward, inward, t_max=3.0)  # stop at the axis: the near side only
    assert not surface.intersect(rays).hit.any()


def test_whole_range_partial_meshes_the_whole_primitive():
    """phi_max = 2π and the whole height: a closed periodic grid (no boundary at all)."""
    from core.tessellation.solids import _boundary_edges

    mesh = tessellate(Partial(Torus(1.0, 0.25)), TOLERANCE)
    assert _boundary_edges(mesh).shape[0] == 0
    mesh = tessellate(Partial(Sphere(1.0)), TOLERANCE)
    assert _boundary_edges(mesh).shape[0] == 0


def test_a_z_range_leaving_nothing_is_refused():
    with pytest.raises(ValueError, match="z_range"):
        tessellate(Partial(Sphere(1.0), np.pi, (2.0, 3.0)), TOLERANCE)
    with pytest.raises(ValueError, match="z_range"):
        tessellate(Partial(Cylinder(1.0, 2.0), np.pi, (1.5, 3.0)), TOLERANCE)
