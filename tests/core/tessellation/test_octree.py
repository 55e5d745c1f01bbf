"""Octree tessellation of implicit formula surfaces: watertight, within tolerance, exact normals."""

import numpy as np
import pytest

from core import ImplicitFormula
from core.tessellation import PolyMesh, tessellate

SPHERE = ImplicitFormula("x^2 + y^2 + z^2 - 1", bounds=((-1.2,) * 3, (1.2,) * 3))


def _edges(mesh):
    faces = mesh.corner_verts.reshape(-1, 3)
    return np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)


def test_sphere_formula_is_a_closed_consistently_wound_mesh_within_tolerance():
    tolerance = 2e-3
    mesh = tessellate(SPHERE, tolerance)
    assert isinstance(mesh, PolyMesh) and mesh.face_count > 0
    assert mesh.max_deviation <= tolerance
    # Every directed edge appears once and its reverse once: closed and consistently oriented.
    directed = _edges(mesh)
    keys = directed[:, 0] * len(mesh.vertices) + directed[:, 1]
    reverse = directed[:, 1] * len(mesh.vertices) + directed[:, 0]
    assert np.unique(keys).size == keys.size
    assert np.array_equal(np.sort(keys), np.sort(reverse))
    radius = np.linalg.norm(mesh.vertices, axis=1)
    assert np.abs(radius - 1.0).max() < 1e-9
    corners = mesh.vertices[mesh.corner_verts]
    exact = corners / np.linalg.norm(corners, axis=1)[:, None]
    assert np.abs(mesh.corner_normals - exact).max() < 1e-9
