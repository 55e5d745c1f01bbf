"""core/tessellation/superquadrics.py: superellipsoid and supertoroid meshes from Barr's
parameterisation, checked against closed forms and dense surface samples written here."""

import numpy as np
import pytest

from core import Superellipsoid, Supertoroid
from core.tessellation import tessellate
from core.tessellation.deviation import sample_points

TOLERANCE = 5e-3


def formula_value(surface, points):
    """F of core/formula/solids.py, written out here."""
    x, y, z = np.abs(points).T
    e, n = surface.e, surface.n
    ring = x ** (2 / e) + y ** (2 / e)
    if isinstance(surface, Supertoroid):
        R, r = surface.major_radius, surface.minor_radius
        return np.abs(ring ** (e / 2) - R) ** (2 / n) + z ** (2 / n) - r ** (2 / n)
    return ring ** (e / n) + z ** (2 / n) - 1.0


def dense_cloud(surface, count_u, count_v):
    """Points on the surface from the formula's own sections (not the code under test's grid):
    for each angle ω a superellipse point of the section, for each η one of the profile."""
    e, n = surface.e, surface.n
    omega = np.linspace(0.0, 2 * np.pi, count_u)
    eta = (
        np.linspace(0.0, 2 * np.pi, count_v)
        if isinstance(surface, Supertoroid)
        else np.linspace(-np.pi / 2, np.pi / 2, count_v)
    )
    W, H = np.meshgrid(omega, eta)
    spow = lambda c, p: np.sign(c) * np.abs(c) ** p  # noqa: E731
    if isinstance(surface, Supertoroid):
        ring = surface.major_radius + surface.minor_radius * spow(np.cos(H), n)
        z = surface.minor_radius * spow(np.sin(H), n)
    else:
        ring, z = spow(np.cos(H), n), spow(np.sin(H), n)
    return np.stack([ring * spow(np.cos(W), e), ring * spow(np.sin(W), e), z], -1).reshape(-1, 3)


def test_unit_exponents_are_the_sphere_and_torus_and_the_measure_bounds_their_distances():
    sphere = tessellate(Superellipsoid(1.0, 1.0), TOLERANCE)
    points, _ = sample_points(sphere)
    exact = np.abs(np.linalg.norm(points, axis=1) - 1.0)
    assert exact.max() <= sphere.max_deviation * (1 + 1e-9) <= TOLERANCE * (1 + 1e-9)
    assert np.allclose(np.linalg.norm(sphere.vertices, axis=1), 1.0, rtol=0, atol=1e-15)
    torus = tessellate(Supertoroid(1.0, 0.25, 1.0, 1.0), TOLERANCE)
    points, _ = sample_points(torus)
    exact = np.abs(np.hypot(np.hypot(points[:, 0], points[:, 1]) - 1.0, points[:, 2]) - 0.25)
    assert exact.max() <= torus.max_deviation * (1 + 1e-9) <= TOLERANCE * (1 + 1e-9)


SHAPES = {
    "rounded box": Superellipsoid(0.2, 0.2),
    "boxy": Superellipsoid(1 / 64, 1 / 64),
    "cylinder-like": Superellipsoid(1.0, 0.1),
    "pinched": Superellipsoid(3.0, 3.0),
    "star": Superellipsoid(8.0, 8.0),
    "octahedron": Superellipsoid(2.0, 2.0),
    "square torus": Supertoroid(1.0, 0.25, 0.2, 0.2),
    "pinched torus": Supertoroid(1.0, 0.3, 4.0, 4.0),
}


@pytest.mark.parametrize("name", SHAPES)
def test_vertices_on_the_surface_normals_exact_and_finite(name):
    surface = SHAPES[name]
    mesh = tessellate(surface, TOLERANCE)
    assert mesh.max_deviation <= TOLERANCE
    assert np.abs(formula_value(surface, mesh.vertices)).max() <= 1e-12
    normals = mesh.corner_normals
    assert np.isfinite(normals).all()
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, rtol=0, atol=1e-12)
    # Against the core formula's own gradient where it is defined and not at a crease (an
    # exponent above 2 makes the gradient unbounded on the coordinate planes).
    corners = mesh.vertices[mesh.corner_verts]
    with np.errstate(all="ignore"):
        gradient = surface.gradient(corners)
        length = np.linalg.norm(gradient, axis=1, keepdims=True)
        expected = gradient / length
    smooth = np.isfinite(expected).all(axis=1) & (np.abs(corners) > 1e-6).all(axis=1)
    assert smooth.sum() > 0.2 * len(corners)
    assert np.abs(normals[smooth] - expected[smooth]).max() <= 1e-9
    # Faces wind outward: the corner normal and the face's own (Newell) normal agree.
    starts = mesh.loop_starts
    face = np.repeat(np.arange(mesh.face_count), mesh.face_sizes)
    following = starts[face] + (np.arange(len(corners)) - starts[face] + 1) % mesh.face_sizes[face]
    newell = np.zeros((mesh.face_count, 3))
    np.add.at(newell, face, np.cross(corners, corners[following]))
    mean_normal = np.zeros((mesh.face_count, 3))
    np.add.at(mean_normal, face, normals)
    big = np.linalg.norm(newell, axis=1) > 1e-12
    assert (np.einsum("ij,ij->i", newell, mean_normal)[big] > 0).mean() > 0.99


def radial_foot(surface, points):
    """The surface point on the ray from the origin through each point: F + 1 of a
    superellipsoid is homogeneous of degree 2/n, so t·p is on it for t = (F(p) + 1)^(−n/2)."""
    return points * ((formula_value(surface, points) + 1.0) ** (-surface.n / 2.0))[:, None]


def edge_thirds(mesh):
    corners = mesh.vertices[mesh.corner_verts]
    starts = mesh.loop_starts
    face = np.repeat(np.arange(mesh.face_count), mesh.face_sizes)
    following = starts[face] + (np.arange(len(corners)) - starts[face] + 1) % mesh.face_sizes[face]
    return np.concatenate(
        [
            corners + (corners[following] - corners) / 3.0,
            corners + 2.0 * (corners[following] - corners) / 3.0,
        ]
    )


@pytest.mark.parametrize("name", ["rounded box", "boxy", "cylinder-like", "pinched", "octahedron"])
def test_superellipsoid_mesh_is_within_tolerance_along_radial_rays(name):
    """Points a third of the way along the edges (not the measure's samples) are within the
    tolerance of their radial foot on the surface, a surface point (so an upper bound of the
    distance) computed in closed form here. (Not the star: its tips are needles along the axes,
    whose radial foot lies far along the needle from a point beside it.)"""
    surface = SHAPES[name]
    mesh = tessellate(surface, TOLERANCE)
    thirds = edge_thirds(mesh)
    thirds = thirds[np.linalg.norm(thirds, axis=1) > 1e-9]
    assert np.linalg.norm(thirds - radial_foot(surface, thirds), axis=1).max() <= TOLERANCE


def test_pinched_supertoroid_mesh_is_within_tolerance_of_a_dense_surface_sample():
    """The supertoroid is not star-shaped: a dense cloud of its points (from its sections,
    written here) bounds the distance of a sample of edge-third points instead."""
    surface = SHAPES["pinched torus"]
    mesh = tessellate(surface, TOLERANCE)
    thirds = edge_thirds(mesh)
    rng = np.random.default_rng(13)
    chosen = thirds[rng.choice(len(thirds), size=200, replace=False)]
    cloud = dense_cloud(surface, 1000, 500)
    # |a − b|² = |a|² + |b|² − 2a·b, block by block.
    nearest = np.full(len(chosen), np.inf)
    for block in np.array_split(cloud, 10):
        squared = (
            np.einsum("ij,ij->i", chosen, chosen)[:, None]
            + np.einsum("ij,ij->i", block, block)[None, :]
            - 2.0 * chosen @ block.T
        )
        nearest = np.minimum(nearest, squared.min(axis=1))
    assert np.sqrt(np.maximum(nearest, 0.0)).max() <= TOLERANCE


def test_pinched_superellipsoids_mesh_without_an_octree_search():
    """Issue 13 regression: an exponent of 4 or 8 kept the octree refining for minutes; Barr's
    grid meshes them within the tolerance in a few thousand faces."""
    for e, n in ((4.0, 1.0), (8.0, 8.0), (2.5, 1.0)):
        mesh = tessellate(Superellipsoid(e, n), TOLERANCE)
        assert mesh.max_deviation <= TOLERANCE and mesh.face_count < 50_000


def test_a_shape_the_grid_cannot_reach_is_refused_by_its_tolerance():
    """A boxy section with a knife-edge profile (e = 1/64, n = 8) crosses its flat faces in a
    sliver of ω: the grid's bound does not come down, and the tessellation says so (early: it
    once refined to 4096 segments, half a million faces and 15 s, before giving up)."""
    with pytest.raises(ValueError, match="cannot reach tolerance"):
        tessellate(Superellipsoid(1 / 64, 8.0), 0.05)
