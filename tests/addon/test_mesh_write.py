"""addon/mesh_write.py: plain arrays → Blender mesh, on a hand-made square pyramid."""

import numpy as np
import pytest

from harness.geometry import angles_rad

# A square pyramid: one quad base (facing -Z) and four triangles, 5 vertices, 16 corners.
PYRAMID_VERTICES = np.array(
    [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0], [0.0, 0.0, 1.5]]
)
PYRAMID_FACE_SIZES = np.array([4, 3, 3, 3, 3])
PYRAMID_CORNER_VERTS = np.array([0, 3, 2, 1, 0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4])


def unit_rows(vectors):
    return vectors / np.linalg.norm(vectors, axis=1, keepdims=True)


def read(collection, name, count, width, dtype=np.float64):
    values = np.zeros(count * width, dtype=dtype)
    collection.foreach_get(name, values)
    return values.reshape(count, width) if width > 1 else values


@pytest.fixture
def mesh_write(addon_module):
    return addon_module.addon.mesh_write


@pytest.fixture
def corner_normals():
    """Deliberately non-planar, per-corner-distinct unit normals (seeded)."""
    rng = np.random.default_rng(7)
    return unit_rows(rng.normal(size=(16, 3)) + [0.0, 0.0, 1.0])


def write_pyramid(bpy, mesh_write, normals, uvs=None):
    mesh = bpy.data.meshes.new("pyramid")
    mesh_write.write_mesh(
        mesh,
        PYRAMID_VERTICES,
        PYRAMID_FACE_SIZES,
        PYRAMID_CORNER_VERTS,
        corner_normals=normals,
        corner_uvs=uvs,
    )
    return mesh


def test_topology_and_positions_round_trip(bpy_module, mesh_write, corner_normals):
    mesh = write_pyramid(bpy_module, mesh_write, corner_normals)
    assert (len(mesh.vertices), len(mesh.loops), len(mesh.polygons)) == (5, 16, 5)
    np.testing.assert_array_equal(read(mesh.vertices, "co", 5, 3), PYRAMID_VERTICES)
    np.testing.assert_array_equal(
        read(mesh.loops, "vertex_index", 16, 1, np.int32), PYRAMID_CORNER_VERTS
    )
    np.testing.assert_array_equal(
        read(mesh.polygons, "loop_total", 5, 1, np.int32), PYRAMID_FACE_SIZES
    )
    np.testing.assert_array_equal(
        read(mesh.polygons, "loop_start", 5, 1, np.int32), [0, 4, 7, 10, 13]
    )
    assert len(mesh.edges) == 8  # update(calc_edges=True) made the 4 base + 4 slanted edges
    assert mesh.validate() is False  # validate() returns True when it had to fix something


def test_faces_are_smooth_shaded(bpy_module, mesh_write, corner_normals):
    mesh = write_pyramid(bpy_module, mesh_write, corner_normals)
    assert all(polygon.use_smooth for polygon in mesh.polygons)


def test_custom_normals_are_the_given_ones(bpy_module, mesh_write, corner_normals, blender_version):
    mesh = write_pyramid(bpy_module, mesh_write, corner_normals)
    assert mesh.has_custom_normals
    stored = np.array([corner.vector for corner in mesh.corner_normals])
    error = angles_rad(stored, corner_normals).max()
    if blender_version >= (4, 5, 0):
        # Float custom normals: only float32 rounding of the unit vectors.
        assert error < 1e-6
        attribute = mesh.attributes["custom_normal"]
        assert (attribute.domain, attribute.data_type) == ("CORNER", "FLOAT_VECTOR")
    else:
        # normals_split_custom_set stores two int16 angles per corner, relative to each corner's
        # automatic normal; the error grows with the angle between the two (measured on 4.2.23:
        # 0.014° at 1°, 0.03° at 5°, 0.24° at 20°). These normals are tilted arbitrarily.
        assert error < np.radians(0.25)


def test_uvs_are_written_to_the_uv_map(bpy_module, mesh_write, corner_normals):
    uvs = np.random.default_rng(3).random((16, 2))
    mesh = write_pyramid(bpy_module, mesh_write, corner_normals, uvs)
    assert [layer.name for layer in mesh.uv_layers] == ["UVMap"]
    np.testing.assert_allclose(read(mesh.uv_layers["UVMap"].data, "uv", 16, 2), uvs, atol=6e-8)


def test_rewriting_replaces_everything(bpy_module, mesh_write, corner_normals):
    """A second write leaves one UV map and one normal layer, sized for the new geometry."""
    mesh = write_pyramid(bpy_module, mesh_write, corner_normals, np.zeros((16, 2)))
    triangle = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    up = np.tile([0.0, 0.0, 1.0], (3, 1))
    mesh_write.write_mesh(
        mesh, triangle, [3], [0, 1, 2], corner_normals=up, corner_uvs=triangle[:, :2]
    )
    assert (len(mesh.vertices), len(mesh.loops), len(mesh.polygons)) == (3, 3, 1)
    assert len(mesh.uv_layers) == 1
    stored = np.array([corner.vector for corner in mesh.corner_normals])
    np.testing.assert_allclose(stored, up, atol=1e-6)


def test_without_normals_blender_computes_them(bpy_module, mesh_write):
    mesh = write_pyramid(bpy_module, mesh_write, None)
    assert not mesh.has_custom_normals
    assert "custom_normal" not in mesh.attributes


def test_n_gons_are_kept(bpy_module, mesh_write):
    """A hexagon stays one face of six corners (caps are n-gons)."""
    angles = np.linspace(0.0, 2.0 * np.pi, 6, endpoint=False)
    hexagon = np.stack([np.cos(angles), np.sin(angles), np.zeros(6)], axis=1)
    mesh = bpy_module.data.meshes.new("hexagon")
    mesh_write.write_mesh(
        mesh, hexagon, [6], np.arange(6), corner_normals=np.tile([0, 0, 1.0], (6, 1))
    )
    assert [len(polygon.vertices) for polygon in mesh.polygons] == [6]


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(corner_verts=PYRAMID_CORNER_VERTS[:-1]), "face_sizes sums to"),
        (
            dict(corner_verts=np.where(PYRAMID_CORNER_VERTS == 4, 9, PYRAMID_CORNER_VERTS)),
            "corner_verts must index",
        ),
        (dict(face_sizes=[4, 3, 3, 3, 2, 1]), "face_sizes must be >= 3"),
        (dict(vertices=PYRAMID_VERTICES[:, :2]), "vertices must have shape"),
        (
            dict(vertices=np.where(PYRAMID_VERTICES == 1.5, np.nan, PYRAMID_VERTICES)),
            "vertices has non-finite values in rows \\[4\\]",
        ),
        (dict(corner_normals=np.ones((15, 3))), "corner_normals needs 16 rows"),
        (dict(corner_uvs=np.ones((16, 3))), "corner_uvs must have shape"),
    ],
)
def test_bad_arrays_raise_and_leave_the_mesh_untouched(
    bpy_module, mesh_write, corner_normals, change, message
):
    mesh = write_pyramid(bpy_module, mesh_write, corner_normals)
    arguments = dict(
        vertices=PYRAMID_VERTICES,
        face_sizes=PYRAMID_FACE_SIZES,
        corner_verts=PYRAMID_CORNER_VERTS,
        corner_normals=corner_normals,
        corner_uvs=None,
    )
    arguments.update(change)
    with pytest.raises(ValueError, match=message):
        mesh_write.write_mesh(mesh, **arguments)
    assert (len(mesh.vertices), len(mesh.loops), len(mesh.polygons)) == (5, 16, 5)
