"""Write plain NumPy mesh arrays into a Blender mesh datablock.

This is the only place that turns arrays into mesh data. It knows nothing about analytic surfaces:
it takes vertex positions, faces as (sizes, corner vertex indices), and per-corner normals and UVs,
all in the object's local frame, and replaces the mesh's geometry with them in bulk
(``foreach_set``, no Python loop over elements).

Exact normals
-------------
Blender 4.5 and later store float custom normals: a ``FLOAT_VECTOR`` attribute named
``custom_normal`` on the ``CORNER`` domain is used as given, so the shaded normals are the analytic
ones to float32 precision. Blender 4.2–4.4 only have ``Mesh.normals_split_custom_set``, which stores
each normal as two int16 angles in the corner's local space: the error is about 0.02°.
"""

import bpy
import numpy as np

#: Blender stores float custom normals (``custom_normal`` FLOAT_VECTOR attribute) from 4.5 on.
HAS_FLOAT_CUSTOM_NORMALS = bpy.app.version >= (4, 5, 0)

#: Name of the attribute that holds float custom normals (Blender 4.5+).
CUSTOM_NORMAL_ATTRIBUTE = "custom_normal"

#: Name given to the UV map written from ``corner_uvs``.
UV_MAP_NAME = "UVMap"


def _as_array(name, values, dtype, columns=None):
    """Return ``values`` as a C-contiguous array, checking its shape.

    Parameters
    ----------
    name : str
        Argument name used in error messages.
    values : array_like
        Input values.
    dtype : numpy dtype
        Wanted element type.
    columns : int, optional
        Wanted number of columns; ``None`` means a 1-D array.

    Returns
    -------
    numpy.ndarray
        The converted array.

    Raises
    ------
    ValueError
        If the shape is wrong or the values are not finite.
    """
    array = np.ascontiguousarray(values, dtype=dtype)
    if columns is None:
        if array.ndim != 1:
            raise ValueError(f"{name} must be a 1-D array, got shape {array.shape}")
    elif array.ndim != 2 or array.shape[1] != columns:
        raise ValueError(f"{name} must have shape (n, {columns}), got {array.shape}")
    if array.dtype.kind == "f" and not np.all(np.isfinite(array)):
        bad_rows = np.flatnonzero(~np.all(np.isfinite(array.reshape(len(array), -1)), axis=1))
        raise ValueError(f"{name} has non-finite values in rows {bad_rows[:10].tolist()}")
    return array


def write_mesh(mesh, vertices, face_sizes, corner_verts, corner_normals=None, corner_uvs=None):
    """Replace all geometry of ``mesh`` with the given faces, smooth shaded.

    Materials and the datablock itself are kept; every other geometry layer (old attributes,
    UV maps, custom normals) is cleared first.

    Parameters
    ----------
    mesh : bpy.types.Mesh
        Mesh datablock to overwrite (must not be in Edit Mode).
    vertices : (V, 3) float
        Vertex positions in the object's local frame (stored as float32).
    face_sizes : (F,) int
        Number of corners of each face (3 or more).
    corner_verts : (L,) int
        Vertex index of every face corner, faces consecutive; ``L == face_sizes.sum()``.
    corner_normals : (L, 3) float, optional
        Unit shading normal per corner in the local frame. ``None`` keeps Blender's own normals.
    corner_uvs : (L, 2) float, optional
        UV coordinates per corner, written to a UV map named ``UVMap``.

    Raises
    ------
    ValueError
        If an array has the wrong shape, non-finite values, or indices out of range. The mesh is
        left untouched in that case.
    """
    positions_local = _as_array("vertices", vertices, np.float32, 3)
    face_sizes = _as_array("face_sizes", face_sizes, np.int32)
    corner_verts = _as_array("corner_verts", corner_verts, np.int32)
    # Check everything before touching the mesh.
    _check_topology(face_sizes, corner_verts, len(positions_local))
    corner_normals = _corner_layer("corner_normals", corner_normals, 3, len(corner_verts))
    corner_uvs = _corner_layer("corner_uvs", corner_uvs, 2, len(corner_verts))

    _build_faces(mesh, positions_local, face_sizes, corner_verts)
    # Smooth shading: faces without a "sharp_face" attribute are smooth.
    sharp_face = mesh.attributes.get("sharp_face")
    if sharp_face is not None:
        mesh.attributes.remove(sharp_face)
    _write_corner_layers(mesh, corner_normals, corner_uvs)
    # Refresh cached normals and bounds; without it the shaded normals can stay stale.
    mesh.update()


def _check_topology(face_sizes, corner_verts, vertex_count):
    """Raise ValueError, naming the argument, unless the faces are a valid corner list.

    Parameters
    ----------
    face_sizes : (F,) int32
        Corners per face; each at least 3, summing to ``L``.
    corner_verts : (L,) int32
        Vertex of each corner; each in ``[0, vertex_count)``.
    vertex_count : int
        Number of vertices.
    """
    corner_count = len(corner_verts)
    if len(face_sizes) and face_sizes.min() < 3:
        bad = np.flatnonzero(face_sizes < 3)
        raise ValueError(f"face_sizes must be >= 3, faces {bad[:10].tolist()} are smaller")
    if int(face_sizes.sum(dtype=np.int64)) != corner_count:
        raise ValueError(
            f"corner_verts has {corner_count} entries but face_sizes sums to {face_sizes.sum()}"
        )
    if corner_count and (corner_verts.min() < 0 or corner_verts.max() >= vertex_count):
        bad = np.flatnonzero((corner_verts < 0) | (corner_verts >= vertex_count))
        raise ValueError(
            f"corner_verts must index the {vertex_count} vertices, corners {bad[:10].tolist()} "
            f"do not"
        )


def _corner_layer(name, values, columns, corner_count):
    """``values`` as a checked (L, columns) float32 array, one row per corner, or None.

    Raises
    ------
    ValueError
        Naming ``name`` when the shape, the values or the row count are wrong.
    """
    if values is None:
        return None
    values = _as_array(name, values, np.float32, columns)
    if len(values) != corner_count:
        raise ValueError(f"{name} needs {corner_count} rows, got {len(values)}")
    return values


def _build_faces(mesh, positions_local, face_sizes, corner_verts):
    """Replace ``mesh``'s geometry by these vertices and faces, in bulk (``foreach_set``)."""
    face_count = len(face_sizes)
    mesh.clear_geometry()
    mesh.vertices.add(len(positions_local))
    mesh.loops.add(len(corner_verts))
    mesh.polygons.add(face_count)
    mesh.vertices.foreach_set("co", positions_local.ravel())
    mesh.loops.foreach_set("vertex_index", corner_verts)
    loop_starts = np.zeros(face_count, dtype=np.int32)
    np.cumsum(face_sizes[:-1], out=loop_starts[1:])
    mesh.polygons.foreach_set("loop_start", loop_starts)
    mesh.update(calc_edges=True)


def _write_corner_layers(mesh, corner_normals, corner_uvs):
    """Write the UV map and the custom normals (float on Blender 4.5+, int16 before)."""
    if corner_uvs is not None:
        uv_layer = mesh.uv_layers.new(name=UV_MAP_NAME)
        uv_layer.data.foreach_set("uv", corner_uvs.ravel())
    if corner_normals is not None:
        if HAS_FLOAT_CUSTOM_NORMALS:
            attribute = mesh.attributes.new(CUSTOM_NORMAL_ATTRIBUTE, "FLOAT_VECTOR", "CORNER")
            attribute.data.foreach_set("vector", corner_normals.ravel())
        else:
            mesh.normals_split_custom_set(corner_normals)


def write_tessellation(mesh, tessellation):
    """Write a core tessellation (see ``core.tessellation.tessellate``) into ``mesh``.

    Parameters
    ----------
    mesh : bpy.types.Mesh
        Mesh datablock to overwrite.
    tessellation : object
        Has ``vertices``, ``face_sizes``, ``corner_verts``, ``corner_normals`` and ``corner_uvs``.
    """
    write_mesh(
        mesh,
        tessellation.vertices,
        tessellation.face_sizes,
        tessellation.corner_verts,
        corner_normals=tessellation.corner_normals,
        corner_uvs=tessellation.corner_uvs,
    )
