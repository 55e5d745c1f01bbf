"""Polygon meshes as flat arrays, and the grid builder every parameterised patch goes through."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np


@dataclass
class PolyMesh:
    """A polygon mesh in Blender's layout: faces as runs of corners.

    Attributes
    ----------
    vertices : (V, 3) float
    face_sizes : (F,) int
        Corners per face (3, 4, or n for an n-gon cap); faces are consecutive runs of corners.
    corner_verts : (L,) int
        Vertex index of each corner, L = face_sizes.sum().
    corner_normals : (L, 3) float
        Exact unit analytic normal at each corner (corners of one vertex differ at sharp rims).
    corner_uvs : (L, 2) float
    face_parts : (F,) int
        The surface part each face lies on (index into ``surface.parts``).
    tolerance : float
        The requested largest mesh-to-surface distance.
    max_deviation : float
        The measured largest distance, sampled at edge midpoints, face centroids and quad
        diagonal midpoints (see ``deviation.measure_deviation``).
    """

    vertices: np.ndarray
    face_sizes: np.ndarray
    corner_verts: np.ndarray
    corner_normals: np.ndarray
    corner_uvs: np.ndarray
    face_parts: np.ndarray
    tolerance: float = float("nan")
    max_deviation: float = float("nan")
    segments: dict = field(default_factory=dict)

    @property
    def face_count(self) -> int:
        """Number of faces F, an int."""
        return int(self.face_sizes.shape[0])

    @property
    def loop_starts(self) -> np.ndarray:
        """(F,) index of each face's first corner."""
        starts = np.zeros(self.face_count, dtype=np.int64)
        np.cumsum(self.face_sizes[:-1], out=starts[1:])
        return starts

    def open_edge_count(self, oriented: bool = False) -> int:
        """Number of edges not on exactly two faces: 0 for a closed (watertight) mesh.

        An edge is a pair of vertices consecutive in some face (the last corner followed by the
        first); it is open unless exactly two corners of the mesh run along it.

        Parameters
        ----------
        oriented : bool
            Also count as open an edge whose two faces run along it the same way (one of them
            wound against its neighbour), so that 0 means closed and consistently wound.

        Returns
        -------
        int
        """
        if self.face_count == 0:
            return 0
        corner = np.arange(self.corner_verts.shape[0])
        starts = np.repeat(self.loop_starts, self.face_sizes)
        ends = starts + np.repeat(self.face_sizes, self.face_sizes)
        following = np.where(corner + 1 == ends, starts, corner + 1)
        a, b = self.corner_verts, self.corner_verts[following]
        key = np.minimum(a, b) * np.int64(self.vertices.shape[0]) + np.maximum(a, b)
        keys, edge_of, uses = np.unique(key, return_inverse=True, return_counts=True)
        open_edges = uses != 2
        if oriented:
            # Of the two corners along a closed, consistently wound edge, one runs a → b with
            # a < b and the other back.
            rising = np.bincount(edge_of.reshape(-1), weights=a < b, minlength=keys.size)
            open_edges |= rising != 1
        return int(np.count_nonzero(open_edges))

    def with_faces(self, faces: PolyMesh) -> PolyMesh:
        """A mesh of these vertices with the faces of both, ``faces`` indexing these vertices."""
        return PolyMesh(
            vertices=self.vertices,
            face_sizes=np.concatenate([self.face_sizes, faces.face_sizes]),
            corner_verts=np.concatenate([self.corner_verts, faces.corner_verts]),
            corner_normals=np.concatenate([self.corner_normals, faces.corner_normals]),
            corner_uvs=np.concatenate([self.corner_uvs, faces.corner_uvs]),
            face_parts=np.concatenate([self.face_parts, faces.face_parts]),
        )

    @staticmethod
    def concatenate(meshes: Sequence[PolyMesh]) -> PolyMesh:
        """One mesh made of several (vertex indices re-based), shape-checked."""
        offset = 0
        corner_verts = []
        for mesh in meshes:
            corner_verts.append(mesh.corner_verts + offset)
            offset += mesh.vertices.shape[0]
        return PolyMesh(
            vertices=np.concatenate([m.vertices for m in meshes]),
            face_sizes=np.concatenate([m.face_sizes for m in meshes]),
            corner_verts=np.concatenate(corner_verts),
            corner_normals=np.concatenate([m.corner_normals for m in meshes]),
            corner_uvs=np.concatenate([m.corner_uvs for m in meshes]),
            face_parts=np.concatenate([m.face_parts for m in meshes]),
        )


@dataclass
class Patch:
    """A surface patch over the unit square of parameters (u, v) ∈ [0, 1]².

    ``evaluate(u, v) -> (points, normals)`` takes broadcastable arrays and returns (..., 3)
    points and exact unit normals; at a pole row it must return the limit normal for the given
    u. ``periodic_u``/``periodic_v`` weld the last column/row to the first. ``pole_v0``/``pole_v1``
    mark rows that collapse to one point (sphere poles, cone apex). The grid's faces wind so that
    ∂P/∂u × ∂P/∂v is their front, reversed with ``flip``.
    """

    evaluate: callable
    part: int = 0
    periodic_u: bool = False
    periodic_v: bool = False
    pole_v0: bool = False
    pole_v1: bool = False
    flip: bool = False
    uv_offset: tuple = (0.0, 0.0)
    uv_scale: tuple = (1.0, 1.0)


def grid_mesh(patch, segments_u, segments_v):
    """Tessellate a patch as a (segments_v × segments_u) grid of quads.

    Seams of periodic parameters are welded (one vertex, two UVs); pole rows become a single
    vertex and their quads triangles, so no zero-area face is made. Corner normals come from the
    patch at each corner's (u, v); at a pole the corner takes the face's middle u, so a cone
    apex gets the normal of each face's own generator, as Blender's smooth cone does.

    Returns
    -------
    PolyMesh
    """
    nu, nv = int(segments_u), int(segments_v)
    u = np.linspace(0.0, 1.0, nu + 1)
    v = np.linspace(0.0, 1.0, nv + 1)
    ids, node_u, node_v = _grid_vertex_ids(patch, u, v)
    vertices, _ = patch.evaluate(np.array(node_u), np.array(node_v))
    corner_rc = _grid_cell_corners(nu, nv, patch.flip)
    corner_ids = ids[corner_rc[..., 0], corner_rc[..., 1]]  # (cells, 4)
    corner_u = u[corner_rc[..., 1]]
    corner_v = v[corner_rc[..., 0]]
    # Pole corners take the middle u of their face.
    cell_mid_u = np.repeat(0.5 * (u[:-1] + u[1:])[None, :], nv, axis=0).reshape(-1)
    pole = np.zeros_like(corner_ids, dtype=bool)
    if patch.pole_v0:
        pole |= corner_rc[..., 0] == 0
    if patch.pole_v1:
        pole |= corner_rc[..., 0] == nv
    corner_u = np.where(pole, cell_mid_u[:, None], corner_u)
    # Drop the repeated pole corner of each triangle: keep corners whose id differs from the
    # previous corner's (cyclically), which leaves 3 corners where a pole collapsed an edge.
    keep = corner_ids != np.roll(corner_ids, 1, axis=1)
    face_sizes = keep.sum(axis=1)
    corner_verts = corner_ids[keep]
    corner_u, corner_v = corner_u[keep], corner_v[keep]
    _, corner_normals = patch.evaluate(corner_u, corner_v)
    corner_uvs = np.stack([corner_u, corner_v], axis=1) * np.asarray(patch.uv_scale) + np.asarray(
        patch.uv_offset
    )
    return PolyMesh(
        vertices=vertices,
        face_sizes=face_sizes,
        corner_verts=corner_verts,
        corner_normals=corner_normals,
        corner_uvs=corner_uvs,
        face_parts=np.full(face_sizes.shape[0], patch.part, dtype=np.int64),
    )


def _grid_vertex_ids(patch, u, v):
    """Vertex ids of the (nv + 1, nu + 1) grid nodes at ``u``, ``v``, welding seams and poles.

    A periodic parameter's last row or column repeats its first; a pole row is one vertex.

    Returns
    -------
    ids : (nv + 1, nu + 1) int
    node_u, node_v : list of float
        The parameters of each vertex, in id order.
    """
    nu, nv = u.size - 1, v.size - 1
    ids = np.empty((nv + 1, nu + 1), dtype=np.int64)
    next_id = 0
    node_u, node_v = [], []
    for row in range(nv + 1):
        if patch.periodic_v and row == nv:
            ids[row] = ids[0]
            continue
        if (row == 0 and patch.pole_v0) or (row == nv and patch.pole_v1):
            ids[row] = next_id
            node_u.append(0.0)
            node_v.append(v[row])
            next_id += 1
            continue
        columns = nu if patch.periodic_u else nu + 1
        ids[row, :columns] = next_id + np.arange(columns)
        if patch.periodic_u:
            ids[row, nu] = ids[row, 0]
        node_u.extend(u[:columns])
        node_v.extend([v[row]] * columns)
        next_id += columns
    return ids, node_u, node_v


def _grid_cell_corners(nu, nv, flip):
    """(nv·nu, 4, 2) int: the (row, col) grid nodes at the corners of each cell, row-major.

    Cell (row, col) has corners (r,c) (r,c+1) (r+1,c+1) (r+1,c), counter-clockwise seen from
    the side ∂P/∂u × ∂P/∂v points to; ``flip`` reverses them.
    """
    rows, cols = np.meshgrid(np.arange(nv), np.arange(nu), indexing="ij")
    corner_rc = np.stack(
        [
            np.stack([rows, cols], -1),
            np.stack([rows, cols + 1], -1),
            np.stack([rows + 1, cols + 1], -1),
            np.stack([rows + 1, cols], -1),
        ],
        axis=2,
    )
    corner_rc = corner_rc.reshape(-1, 4, 2)  # (cells, 4, [row, col])
    if flip:
        corner_rc = corner_rc[:, ::-1]
    return corner_rc


def disk_cap(ring_ids, ring_points, z_normal, part, radius):
    """One n-gon closing a ring of existing vertices, facing ``z_normal`` (+1 up, −1 down).

    ``ring_ids`` are in increasing azimuth order; a downward cap reverses them so its winding
    faces −Z. Corners get the exact cap normal (0, 0, ±1) and planar UVs.
    """
    order = ring_ids if z_normal > 0 else ring_ids[::-1]
    points = ring_points if z_normal > 0 else ring_points[::-1]
    count = order.shape[0]
    normals = np.zeros((count, 3))
    normals[:, 2] = z_normal
    return PolyMesh(
        vertices=np.zeros((0, 3)),
        face_sizes=np.array([count]),
        corner_verts=order.copy(),
        corner_normals=normals,
        corner_uvs=points[:, :2] / (2.0 * radius) + 0.5,
        face_parts=np.array([part]),
    )
