"""CSG trees tessellate through their formula: watertight, on the surface, honest deviation."""

import numpy as np

from core import Instance, Intersection, Sphere
from core.tessellation import tessellate


def _lens():
    right, left = np.eye(4), np.eye(4)
    right[0, 3], left[0, 3] = 0.6, -0.6
    return Intersection(Instance(Sphere(1.0), right), Instance(Sphere(1.0), left))


def test_a_lens_mesh_is_watertight_and_within_its_measured_deviation():
    lens = _lens()
    mesh = tessellate(lens, 4e-3)
    # Watertight: every edge is shared by exactly two faces.
    starts = np.concatenate([[0], np.cumsum(mesh.face_sizes)[:-1]])
    ends = starts + mesh.face_sizes
    corner = np.arange(mesh.corner_verts.size)
    following = np.where(
        corner + 1 == np.repeat(ends, mesh.face_sizes),
        np.repeat(starts, mesh.face_sizes),
        corner + 1,
    )
    edges = np.sort(np.stack([mesh.corner_verts, mesh.corner_verts[following]], axis=1), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)
    # Vertices on the exact lens boundary: on one sphere and inside the other.
    v = mesh.vertices
    to_right, to_left = (
        np.linalg.norm(v - [0.6, 0, 0], axis=1),
        np.linalg.norm(v + [0.6, 0, 0], axis=1),
    )
    on_right = np.abs(to_right - 1.0) <= 1e-9
    on_left = np.abs(to_left - 1.0) <= 1e-9
    assert np.all((on_right & (to_left <= 1.0 + 1e-9)) | (on_left & (to_right <= 1.0 + 1e-9)))
    # The reported deviation is the measured one, and within the tolerance here; centroids of
    # the faces lie within it of the exact surface.
    assert mesh.max_deviation <= mesh.tolerance
    centroid = np.add.reduceat(v[mesh.corner_verts], starts) / mesh.face_sizes[:, None]
    distance = (
        np.maximum(
            np.linalg.norm(centroid - [0.6, 0, 0], axis=1),
            np.linalg.norm(centroid + [0.6, 0, 0], axis=1),
        )
        - 1.0
    )
    assert np.all(np.abs(distance) <= mesh.max_deviation + 1e-12)
