"""``PolyMesh.open_edge_count``: the one watertightness count (issue 14).

Checked on hand-made meshes whose open edges are known, against a plain per-face edge count on
meshes the tessellators make, and with ``oriented`` on a face wound the wrong way.
"""

from collections import Counter

import numpy as np
import pytest

from core import Difference, Plane, Sphere, Torus
from core.tessellation import PolyMesh, tessellate

# A unit cube's 8 corners and its 6 faces, each wound counter-clockwise seen from outside.
CUBE_VERTICES = np.array(
    [[x, y, z] for z in (0.0, 1.0) for y in (0.0, 1.0) for x in (0.0, 1.0)], dtype=float
)
CUBE_FACES = [
    [0, 2, 3, 1],  # z = 0
    [4, 5, 7, 6],  # z = 1
    [0, 1, 5, 4],  # y = 0
    [2, 6, 7, 3],  # y = 1
    [0, 4, 6, 2],  # x = 0
    [1, 3, 7, 5],  # x = 1
]


def polymesh(vertices, faces):
    """A PolyMesh of ``faces`` (lists of vertex indices) with placeholder normals and uvs."""
    corner_verts = np.array([v for face in faces for v in face], dtype=np.int64)
    count = corner_verts.size
    return PolyMesh(
        vertices=np.asarray(vertices, dtype=float),
        face_sizes=np.array([len(face) for face in faces], dtype=np.int64),
        corner_verts=corner_verts,
        corner_normals=np.tile([0.0, 0.0, 1.0], (count, 1)),
        corner_uvs=np.zeros((count, 2)),
        face_parts=np.zeros(len(faces), dtype=np.int64),
    )


def counted(mesh, oriented=False):
    """Open edges counted face by face in plain Python (the definition, independently)."""
    uses, rising = Counter(), Counter()
    starts = np.concatenate([[0], np.cumsum(mesh.face_sizes)[:-1]])
    for start, size in zip(starts, mesh.face_sizes, strict=True):
        face = mesh.corner_verts[start : start + size].tolist()
        for a, b in zip(face, face[1:] + face[:1], strict=True):
            edge = (min(a, b), max(a, b))
            uses[edge] += 1
            rising[edge] += a < b
    return sum(1 for e in uses if uses[e] != 2 or (oriented and rising[e] != 1))


def test_a_closed_cube_has_no_open_edge():
    cube = polymesh(CUBE_VERTICES, CUBE_FACES)
    assert cube.open_edge_count() == 0
    assert cube.open_edge_count(oriented=True) == 0


def test_a_missing_face_opens_its_four_edges():
    assert polymesh(CUBE_VERTICES, CUBE_FACES[1:]).open_edge_count() == 4


def test_a_face_wound_against_its_neighbours_is_open_only_when_oriented():
    faces = [face[::-1] if k == 2 else face for k, face in enumerate(CUBE_FACES)]
    cube = polymesh(CUBE_VERTICES, faces)
    assert cube.open_edge_count() == 0
    assert cube.open_edge_count(oriented=True) == 4


def test_mixed_triangles_and_quads_and_an_edge_on_three_faces():
    # A square pyramid (4 triangles and a quad base) is closed; a fin on one base edge puts
    # that edge on three faces and adds the fin's two free edges.
    vertices = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1], [0.5, -1, 0]]
    pyramid = [[0, 3, 2, 1], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]
    assert polymesh(vertices, pyramid).open_edge_count(oriented=True) == 0
    assert polymesh(vertices, pyramid + [[0, 5, 1]]).open_edge_count() == 3


def test_no_faces_no_open_edges():
    assert polymesh(np.zeros((0, 3)), []).open_edge_count() == 0


@pytest.mark.parametrize(
    "surface, tolerance",
    [
        (Sphere(1.0), 1e-2),
        (Torus(1.0, 0.3), 1e-2),
        (Plane(2.0), 1e-2),
        (Difference(Sphere(1.0), Torus(0.8, 0.4)), 2e-2),
    ],
    ids=["sphere", "torus", "plane", "sphere-minus-torus"],
)
def test_tessellated_meshes_agree_with_the_plain_count(surface, tolerance):
    mesh = tessellate(surface, tolerance)
    for oriented in (False, True):
        assert mesh.open_edge_count(oriented) == counted(mesh, oriented)
    if isinstance(surface, Plane):
        # The square's rim: 2(u + v) edges of its u × v grid.
        assert mesh.open_edge_count() == 2 * (mesh.segments["u"] + mesh.segments["v"])
    else:
        assert mesh.open_edge_count(oriented=True) == 0
