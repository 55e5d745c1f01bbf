"""core.triangles.TriangleMesh: a mesh of triangles as a core Surface (what the render engine
makes of an ordinary Blender mesh), against the core's exact plane; watertight edges."""

import numpy as np
import pytest

import core
from core.triangles import TriangleMesh


def test_triangle_mesh_of_a_square_is_the_cores_plane():
    square = TriangleMesh([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], [(0, 1, 2), (0, 2, 3)])
    rng = np.random.default_rng(7)
    origins = rng.uniform(-2.0, 2.0, (4000, 3)) + (0.0, 0.0, 3.0)
    directions = rng.normal(size=(4000, 3)) - (0.0, 0.0, 2.0)
    rays = core.Rays(origins, directions)
    got, want = square.intersect(rays), core.Plane(size=2.0).intersect(rays)
    assert 500 < want.hit.sum() < 3500
    assert np.array_equal(got.hit, want.hit)
    assert np.allclose(got.t[got.hit], want.t[want.hit], rtol=1e-12, atol=1e-12)
    assert np.allclose(got.normal[got.hit], want.normal[want.hit])
    # The error bound covers the distance to the exact plane along the ray.
    exact = np.abs(got.point[got.hit, 2]) / np.abs(
        directions[got.hit, 2] / np.linalg.norm(directions[got.hit], axis=1)
    )
    assert np.all(got.error[got.hit] >= exact) and np.all(got.error[got.hit] < 1e-12)
    assert np.array_equal(square.nearest_t(rays), got.t)
    assert np.array_equal(square.occluded(rays), got.hit)
    empty = TriangleMesh(np.zeros((0, 3)), np.zeros((0, 3), int))
    assert not empty.intersect(rays).hit.any()


def test_rays_through_shared_edges_and_corners_never_fall_between_triangles():
    """Watertight: rays aimed at the edges and vertices of a grid all hit it (Möller–Trumbore
    in float64, the test before, let 4,372 of these 60,081 rays through on the 10×10 grid)."""
    for cells in (10, 64):
        lines = np.linspace(-1.0, 1.0, cells + 1)
        grid_x, grid_y = np.meshgrid(lines, lines)
        vertices = np.column_stack([grid_x.ravel(), grid_y.ravel(), np.zeros(grid_x.size)])
        corner = np.arange((cells + 1) ** 2).reshape(cells + 1, cells + 1)
        a, b = corner[:-1, :-1].ravel(), corner[:-1, 1:].ravel()
        c, d = corner[1:, 1:].ravel(), corner[1:, :-1].ravel()
        mesh = TriangleMesh(
            vertices, np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
        )
        rng = np.random.default_rng(1)
        count = 20000
        on_line = rng.choice(lines[1:-1], count)
        along = rng.uniform(-0.99, 0.99, count)
        cell = lines[rng.integers(0, cells, count)] + rng.uniform(0.0, 1.0, count) * (2 / cells)
        zero = np.zeros(count)
        targets = np.concatenate(
            [
                np.column_stack([on_line, along, zero]),  # vertical edges
                np.column_stack([along, on_line, zero]),  # horizontal
                np.column_stack([cell, cell, zero]),  # diagonals
                vertices[(np.abs(vertices[:, :2]) < 0.99).all(axis=1)],
            ]
        )
        origins = rng.normal(size=targets.shape) * 0.7 + (0.3, -0.2, 3.0)
        rays = core.Rays(origins, targets - origins)
        hits = mesh.intersect(rays)
        assert hits.hit.all(), (cells, int((~hits.hit).sum()))
        assert np.allclose(hits.t, core.Plane(size=2.0).intersect(rays).t, rtol=1e-12)


def test_a_placed_mesh_in_a_scene_hides_what_is_behind_it():
    """Through core.Instance and core.Scene, as the engine places a mesh object."""
    square = TriangleMesh([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], [(0, 1, 2), (0, 2, 3)])
    lifted = np.eye(4)
    lifted[2, 3] = 2.0
    scene = core.Scene(
        [
            core.Instance(core.Sphere(radius=1.0), None, "sphere"),
            core.Instance(square, lifted, "square"),
        ]
    )
    rays = core.Rays(
        np.array([[0.2, 0.1, 5.0], [3.0, 0.0, 5.0]]), np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]])
    )
    hits = scene.intersect(rays)
    assert hits.instance.tolist() == [1, -1]
    assert hits.t[0] == pytest.approx(3.0, abs=1e-12)
    assert hits.normal[0] == pytest.approx([0.0, 0.0, 1.0])


@pytest.mark.parametrize(
    "vertices, triangles, match",
    [
        ([(0, 0, 0), (1, 0, 0), (np.nan, 1, 0)], [(0, 1, 2)], "vertices"),
        ([(0, 0, 0), (1, 0, 0), (0, np.inf, 0)], [(0, 1, 2)], "vertices"),
        ([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 3)], "triangles"),
        ([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(-1, 1, 2)], "triangles"),
    ],
)
def test_bad_vertices_and_triangles_are_refused_by_name(vertices, triangles, match):
    with pytest.raises(ValueError, match=match):
        TriangleMesh(vertices, triangles)


def test_degenerate_triangles_are_never_hit():
    flat = TriangleMesh([(0, 0, 0), (1, 0, 0), (2, 0, 0)], [(0, 1, 2)])
    rays = core.Rays(np.array([[1.0, 0.0, 1.0]]), np.array([[0.0, 0.0, -1.0]]))
    assert not flat.intersect(rays).hit.any()
