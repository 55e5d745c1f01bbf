"""Adaptive, watertight tessellation of parametric surfaces P(u, v).

A quadtree over the parameter domain: cells split while their chord error (the distance of the
surface at edge midpoints, diagonals and centre from the flat cell) exceeds the tolerance or their
normals turn by more than the angle tolerance. The tree is then 2:1 balanced — neighbours differ
by at most one level — so a cell edge carries at most one "hanging" vertex of a finer neighbour;
such cells are fanned from their centre through that vertex, which leaves no T-junction crack.
Seams are welded through the parameterisation's own identification (plain periodic, or twisted
like a Möbius strip's u seam, detected by evaluating the surface), poles collapse to one vertex
and faces that collapse with them are dropped, so no zero-area face is made. Finally the
deviation is measured at every edge midpoint and face centroid by foot-point projection onto the
exact surface, and cells under failing samples are split again.
"""

import numpy as np

from ..tolerances import (ADAPTIVE_ANGLE_TOLERANCE, ADAPTIVE_BASE_OPEN, ADAPTIVE_BASE_PERIODIC,
                          ADAPTIVE_MAX_LEVEL, ADAPTIVE_MAX_REPAIRS, FOOT_POINT_DAMPING,
                          FOOT_POINT_STEPS, SEAM_RELATIVE_DISTANCE)
from .mesh import PolyMesh

_PROBES = 17


class _Topology:
    """How the integer grid of a surface's domain is glued: seams, twists and poles."""

    def __init__(self, surface, level):
        (self.u0, self.u1), (self.v0, self.v1) = surface.domain
        periodic_u, periodic_v = surface.periodic
        # A twisted seam (Möbius, Klein bottle: P(u_max, v) = P(u_min, v_min + v_max − v)) is
        # not "periodic" in the contract's sense, but it is glued all the same.
        twisted_u, twisted_v = getattr(surface, "twisted", (False, False))
        if twisted_v:
            raise ValueError(f"{type(surface).__name__}: a twisted v seam is not supported")
        periodic_u = periodic_u or twisted_u
        self.base = (ADAPTIVE_BASE_PERIODIC if periodic_u else ADAPTIVE_BASE_OPEN,
                     ADAPTIVE_BASE_PERIODIC if periodic_v else ADAPTIVE_BASE_OPEN)
        self.level = level
        self.nu, self.nv = self.base[0] << level, self.base[1] << level
        lo, hi = surface.bounds()
        size = float(np.max(np.abs(np.concatenate([lo, hi]))))
        same = SEAM_RELATIVE_DISTANCE * max(size, 1e-300)
        s = np.linspace(0.0, 1.0, _PROBES)
        u = self.u0 + (self.u1 - self.u0) * s
        v = self.v0 + (self.v1 - self.v0) * s

        def close(a, b):
            return bool(np.all(np.linalg.norm(a - b, axis=-1) <= same))

        self.wrap_u = self.twist_u = False
        if periodic_u:
            self.wrap_u = True
            straight = close(surface.point(self.u1, v), surface.point(self.u0, v))
            twisted = close(surface.point(self.u1, v), surface.point(self.u0, v[::-1]))
            self.twist_u = twisted and not straight
            if not (straight or twisted):
                raise ValueError(f"{type(surface).__name__} says u is periodic, but P(u_max, v) "
                                 f"matches P(u_min, v) neither plainly nor twisted")
        self.wrap_v = bool(periodic_v)
        # Poles: a whole domain edge mapped to one point.
        self.pole_v0 = close(surface.point(u, self.v0), surface.point(u[:1], self.v0))
        self.pole_v1 = close(surface.point(u, self.v1), surface.point(u[:1], self.v1))
        self.pole_u0 = close(surface.point(self.u0, v), surface.point(self.u0, v[:1]))
        self.pole_u1 = close(surface.point(self.u1, v), surface.point(self.u1, v[:1]))

    def params(self, iu, iv):
        """Surface parameters of integer grid coordinates (half-integers allowed)."""
        return (self.u0 + (self.u1 - self.u0) * (iu / self.nu),
                self.v0 + (self.v1 - self.v0) * (iv / self.nv))

    def canonical(self, iu, iv):
        """Integer keys identifying glued grid points: seams, twists and poles, (M,) int64."""
        iu, iv = np.asarray(iu, dtype=np.int64).copy(), np.asarray(iv, dtype=np.int64).copy()
        if self.wrap_u:
            wrapped = iu >= self.nu
            iu[wrapped] -= self.nu
            if self.twist_u:
                iv[wrapped] = self.nv - iv[wrapped]
        if self.wrap_v:
            iv[iv >= self.nv] -= self.nv
        key = iu * (self.nv + 1) + iv
        poles = ((self.pole_v0, iv == 0), (self.pole_v1, iv == self.nv),
                 (self.pole_u0, iu == 0), (self.pole_u1, iu == self.nu))
        for index, (is_pole, on_edge) in enumerate(poles):
            if is_pole:
                key = np.where(on_edge, -1 - index, key)
        return key


def _cell_corners(topology, level, i, j):
    size = 1 << (topology.level - level)
    return i * size, j * size, size


def _cell_error(surface, topology, level, i, j):
    """Largest chord error and normal turn of cells, each (C,)."""
    iu, iv, size = _cell_corners(topology, level, i, j)
    offsets = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0], [1, 0.5], [0.5, 1], [0, 0.5],
                        [0.5, 0.5]])
    su = iu[:, None] + size[:, None] * offsets[None, :, 0]
    sv = iv[:, None] + size[:, None] * offsets[None, :, 1]
    u, v = topology.params(su, sv)
    points = surface.point(u, v)                                   # (C, 9, 3)
    normals = surface.normal(u, v)
    corners = points[:, :4]
    chord_mid = 0.5 * (corners + np.roll(corners, -1, axis=1))
    sag = np.linalg.norm(points[:, 4:8] - chord_mid, axis=-1).max(axis=1)
    centre = points[:, 8]
    for a, b in ((0, 2), (1, 3)):
        sag = np.maximum(sag, np.linalg.norm(centre - 0.5 * (corners[:, a] + corners[:, b]), axis=-1))
    sag = np.maximum(sag, np.linalg.norm(centre - corners.mean(axis=1), axis=-1))
    # Normal turn between the two ends of every cell edge and diagonal (what a mesh edge spans).
    ends = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3]])
    cosine = np.einsum("ckj,ckj->ck", normals[:, ends[:, 0]], normals[:, ends[:, 1]])
    turn = np.arccos(np.clip(cosine, -1.0, 1.0)).max(axis=1)
    return sag, turn


def _split(level, i, j, mask):
    """Replace the masked cells by their four children."""
    keep = ~mask
    child_level = np.repeat(level[mask] + 1, 4)
    child_i = (2 * i[mask])[:, None] + np.array([0, 1, 0, 1])
    child_j = (2 * j[mask])[:, None] + np.array([0, 0, 1, 1])
    return (np.concatenate([level[keep], child_level]),
            np.concatenate([i[keep], child_i.ravel()]),
            np.concatenate([j[keep], child_j.ravel()]))


def _level_image(topology, level, i, j):
    """The level of the leaf covering each finest grid cell, (nu, nv) int8."""
    image = np.zeros((topology.nu, topology.nv), dtype=np.int8)
    for lv in np.unique(level):
        size = 1 << (topology.level - lv)
        coarse = np.full((topology.nu // size, topology.nv // size), -1, dtype=np.int8)
        rows = level == lv
        coarse[i[rows], j[rows]] = lv
        image = np.maximum(image, np.repeat(np.repeat(coarse, size, 0), size, 1))
    return image


def _neighbour_max(topology, image):
    """Largest level among the four edge neighbours of each finest cell, glued like the surface."""
    padded_u = np.full((image.shape[0] + 2, image.shape[1]), -1, dtype=np.int8)
    padded_u[1:-1] = image
    if topology.wrap_u:
        padded_u[0] = image[-1, ::-1] if topology.twist_u else image[-1]
        padded_u[-1] = image[0, ::-1] if topology.twist_u else image[0]
    padded_v = np.full((image.shape[0], image.shape[1] + 2), -1, dtype=np.int8)
    padded_v[:, 1:-1] = image
    if topology.wrap_v:
        padded_v[:, 0] = image[:, -1]
        padded_v[:, -1] = image[:, 0]
    return np.maximum.reduce([padded_u[:-2], padded_u[2:], padded_v[:, :-2], padded_v[:, 2:]])


def _balance(topology, level, i, j):
    """Split leaves until no leaf has an edge neighbour more than one level finer."""
    while True:
        neighbour = _neighbour_max(topology, _level_image(topology, level, i, j))
        split = np.zeros(level.shape, dtype=bool)
        for lv in np.unique(level):
            size = 1 << (topology.level - lv)
            block = neighbour.reshape(topology.nu // size, size, topology.nv // size, size)
            block_max = block.max(axis=(1, 3))
            rows = np.flatnonzero(level == lv)
            split[rows] = block_max[i[rows], j[rows]] > lv + 1
        if not split.any():
            return level, i, j
        level, i, j = _split(level, i, j, split)


def _build_mesh(surface, topology, level, i, j):
    """Faces of the balanced leaves, welded through the topology; returns (mesh, face_cell)."""
    iu, iv, size = _cell_corners(topology, level, i, j)
    half = size // 2
    # Boundary of each cell counter-clockwise in (u, v): corner, edge midpoint, corner, ...
    ring_u = np.stack([iu, iu + half, iu + size, iu + size, iu + size, iu + half, iu, iu], 1)
    ring_v = np.stack([iv, iv, iv, iv + half, iv + size, iv + size, iv + size, iv + half], 1)
    corner_slots = np.array([True, False, True, False, True, False, True, False])
    ring_key = topology.canonical(ring_u.ravel(), ring_v.ravel()).reshape(ring_u.shape)
    corner_keys = np.unique(ring_key[:, corner_slots])
    present = corner_slots[None, :] | (np.isin(ring_key, corner_keys) & (size[:, None] > 1))
    hanging = (present & ~corner_slots[None, :]).any(axis=1)

    face_u, face_v, face_cell, face_sizes = [], [], [], []
    # Plain cells: one quad (poles may collapse it to a triangle below).
    plain = np.flatnonzero(~hanging)
    face_u.append(ring_u[plain][:, corner_slots].ravel())
    face_v.append(ring_v[plain][:, corner_slots].ravel())
    face_cell.append(np.repeat(plain, 4))
    face_sizes.append(np.full(plain.size, 4))
    # Cells with hanging vertices: a fan of triangles from the centre through every present
    # boundary vertex.
    fanned = np.flatnonzero(hanging)
    centre_u, centre_v = iu[fanned] + half[fanned], iv[fanned] + half[fanned]
    for slot in range(8):
        nxt = np.array([(slot + k) % 8 for k in range(1, 8)])
        here = present[fanned, slot]
        # The next present slot after this one, cyclically.
        following = present[fanned][:, nxt]
        step = nxt[np.argmax(following, axis=1)]
        rows = fanned[here]
        tri_u = np.stack([centre_u[here], ring_u[rows, slot], ring_u[rows, step[here]]], 1)
        tri_v = np.stack([centre_v[here], ring_v[rows, slot], ring_v[rows, step[here]]], 1)
        face_u.append(tri_u.ravel())
        face_v.append(tri_v.ravel())
        face_cell.append(np.repeat(rows, 3))
        face_sizes.append(np.full(rows.size, 3))
    corner_u = np.concatenate(face_u)
    corner_v = np.concatenate(face_v)
    corner_cell = np.concatenate(face_cell)
    sizes = np.concatenate(face_sizes)
    keys = topology.canonical(corner_u, corner_v)

    # Drop corners repeated by a pole collapse, then faces left with fewer than 3 corners.
    starts = np.zeros(sizes.size, dtype=np.int64)
    np.cumsum(sizes[:-1], out=starts[1:])
    face_of = np.repeat(np.arange(sizes.size), sizes)
    previous = np.roll(np.arange(keys.size), 1)
    previous[starts] = starts + sizes - 1
    keep = keys != keys[previous]
    sizes = np.bincount(face_of[keep], minlength=sizes.size)
    good_face = sizes >= 3
    keep &= good_face[face_of]
    sizes = sizes[good_face]
    corner_u, corner_v, keys, corner_cell = (corner_u[keep], corner_v[keep], keys[keep],
                                             corner_cell[keep])
    unique_keys, corner_verts = np.unique(keys, return_inverse=True)
    first = np.zeros(unique_keys.size, dtype=np.int64)
    first[corner_verts[::-1]] = np.arange(corner_verts.size)[::-1]
    vertex_u, vertex_v = topology.params(corner_u[first], corner_v[first])
    vertices = surface.point(vertex_u, vertex_v)

    # Corner parameters and normals from each face's own (unwrapped) parameters; a corner on a
    # pole takes its face's centre u (v) so that the limit normal belongs to that face.
    u, v = topology.params(corner_u.astype(np.float64), corner_v.astype(np.float64))
    starts = np.zeros(sizes.size, dtype=np.int64)
    np.cumsum(sizes[:-1], out=starts[1:])
    face_mean_u = np.add.reduceat(u, starts) / sizes
    face_mean_v = np.add.reduceat(v, starts) / sizes
    face_of = np.repeat(np.arange(sizes.size), sizes)
    on_v_pole = keys <= -1
    on_v_pole &= (keys >= -2)
    on_u_pole = keys <= -3
    normal_u = np.where(on_v_pole, face_mean_u[face_of], u)
    normal_v = np.where(on_u_pole, face_mean_v[face_of], v)
    corner_normals = surface.normal(normal_u, normal_v)
    uvs = np.stack([corner_u / topology.nu, corner_v / topology.nv], axis=1)
    face_cell_index = corner_cell[starts]
    mesh = PolyMesh(vertices=vertices, face_sizes=sizes, corner_verts=corner_verts,
                    corner_normals=corner_normals, corner_uvs=uvs,
                    face_parts=np.zeros(sizes.size, dtype=np.int64))
    return mesh, face_cell_index, np.stack([u, v], axis=1)


def foot_point_distance(surface, points, u, v, topology):
    """Distance from (M, 3) points to the surface by Gauss–Newton from parameters (u, v).

    The projected point lies on the surface, so the distance to it bounds the true distance
    from above; the better of the start and the projection is returned.
    """
    start = np.linalg.norm(surface.point(u, v) - points, axis=1)
    for _ in range(FOOT_POINT_STEPS):
        residual = surface.point(u, v) - points
        p_u, p_v = surface.partials(u, v)
        a = np.einsum("ij,ij->i", p_u, p_u)
        b = np.einsum("ij,ij->i", p_u, p_v)
        c = np.einsum("ij,ij->i", p_v, p_v)
        damping = FOOT_POINT_DAMPING * (a + c) + 1e-300
        a, c = a + damping, c + damping
        g_u = np.einsum("ij,ij->i", p_u, residual)
        g_v = np.einsum("ij,ij->i", p_v, residual)
        determinant = a * c - b * b
        u = u - (c * g_u - b * g_v) / determinant
        v = v - (a * g_v - b * g_u) / determinant
        if not topology.wrap_u:
            u = np.clip(u, topology.u0, topology.u1)
        if not topology.wrap_v:
            v = np.clip(v, topology.v0, topology.v1)
    projected = np.linalg.norm(surface.point(u, v) - points, axis=1)
    return np.minimum(start, np.where(np.isfinite(projected), projected, np.inf))


def _measure(surface, topology, mesh, corner_params):
    """Per-face largest deviation at edge midpoints and the centroid, (F,)."""
    starts = mesh.loop_starts
    sizes = mesh.face_sizes
    face_of = np.repeat(np.arange(mesh.face_count), sizes)
    following = starts[face_of] + (np.arange(face_of.size) - starts[face_of] + 1) % sizes[face_of]
    corners = mesh.vertices[mesh.corner_verts]
    edge_points = 0.5 * (corners + corners[following])
    edge_params = 0.5 * (corner_params + corner_params[following])
    centroid = np.add.reduceat(corners, starts, axis=0) / sizes[:, None]
    centroid_params = np.add.reduceat(corner_params, starts, axis=0) / sizes[:, None]
    points = np.concatenate([edge_points, centroid])
    params = np.concatenate([edge_params, centroid_params])
    distance = foot_point_distance(surface, points, params[:, 0], params[:, 1], topology)
    per_face = np.zeros(mesh.face_count)
    np.maximum.at(per_face, face_of, distance[:face_of.size])
    return np.maximum(per_face, distance[face_of.size:])


def _normal_turn(mesh):
    """Largest angle between the corner normals at the two ends of any face edge (radians)."""
    starts = mesh.loop_starts
    sizes = mesh.face_sizes
    face_of = np.repeat(np.arange(mesh.face_count), sizes)
    following = starts[face_of] + (np.arange(face_of.size) - starts[face_of] + 1) % sizes[face_of]
    cosine = np.einsum("ij,ij->i", mesh.corner_normals, mesh.corner_normals[following])
    return float(np.arccos(np.clip(cosine, -1.0, 1.0)).max(initial=0.0))


def _initial_leaves(surface, topology, tolerance, angle_tolerance, max_level):
    """Quadtree leaves (level, i, j) split by the chord and angle criteria, level by level."""
    base_u, base_v = topology.base
    j, i = np.meshgrid(np.arange(base_v), np.arange(base_u))
    level, i, j = np.zeros(i.size, dtype=np.int64), i.ravel(), j.ravel()
    active = np.ones(level.size, dtype=bool)
    while active.any():
        rows = np.flatnonzero(active)
        sag, turn = _cell_error(surface, topology, level[rows], i[rows], j[rows])
        split = np.zeros(level.size, dtype=bool)
        split[rows] = ((sag > tolerance) | (turn > angle_tolerance)) & (level[rows] < max_level)
        if not split.any():
            break
        count = level.size - split.sum()
        level, i, j = _split(level, i, j, split)
        active = np.zeros(level.size, dtype=bool)
        active[count:] = True
    return level, i, j


def _failing_cells(deviation, face_cell, level, tolerance, max_level):
    failing = np.zeros(level.size, dtype=bool)
    failing[face_cell[deviation > tolerance]] = True
    return failing & (level < max_level)


def _finish(mesh, tolerance, deviation, leaves, max_level, surface_name):
    measured = float(deviation.max(initial=0.0))
    if measured > tolerance:
        raise ValueError(f"tolerance {tolerance:g} is too small for {surface_name}: "
                         f"the deepest level ({max_level}) reaches {measured:g}")
    mesh.tolerance = tolerance
    mesh.max_deviation = measured
    level = leaves[0]
    mesh.segments = {"leaves": int(level.size), "max_level": int(level.max()),
                     "max_normal_turn": _normal_turn(mesh)}
    return mesh


def tessellate_parametric(surface, tolerance, angle_tolerance=ADAPTIVE_ANGLE_TOLERANCE,
                          max_level=ADAPTIVE_MAX_LEVEL):
    """Adaptive watertight mesh of a parametric surface within ``tolerance``.

    Parameters
    ----------
    surface : ParametricSurface
    tolerance : float
        Largest allowed distance between mesh and surface (measured at every edge midpoint and
        face centroid after meshing).
    angle_tolerance : float
        Largest turn, in radians, of the exact normal across one quadtree cell.
    max_level : int
        Deepest quadtree level below the base grid.

    Returns
    -------
    PolyMesh
        ``segments`` holds the leaf count, the deepest level used and ``max_normal_turn``, the
        largest angle between the corner normals of the two ends of any mesh edge.
    """
    topology = _Topology(surface, max_level)
    leaves = _initial_leaves(surface, topology, tolerance, angle_tolerance, max_level)
    # Balance, mesh, measure; split the cells under failing samples and repeat.
    for _ in range(ADAPTIVE_MAX_REPAIRS + 1):
        leaves = _balance(topology, *leaves)
        mesh, face_cell, corner_params = _build_mesh(surface, topology, *leaves)
        deviation = _measure(surface, topology, mesh, corner_params)
        failing = _failing_cells(deviation, face_cell, leaves[0], tolerance, max_level)
        if not failing.any():
            break
        leaves = _split(*leaves, failing)
    return _finish(mesh, tolerance, deviation, leaves, max_level, type(surface).__name__)


# -- patch sets -----------------------------------------------------------------------------------
#: Domain sides of a patch: (fixed parameter, at its max?) — u = u0, u = u1, v = v0, v = v1.
_SIDES = ((0, False), (0, True), (1, False), (1, True))


def _side_curve(surface, topology, side, t):
    """Points of one domain side at fractions t along it, (len(t), 3)."""
    fixed, at_max = _SIDES[side]
    if fixed == 0:
        u = topology.u1 if at_max else topology.u0
        return surface.point(np.full_like(t, u), topology.v0 + (topology.v1 - topology.v0) * t)
    v = topology.v1 if at_max else topology.v0
    return surface.point(topology.u0 + (topology.u1 - topology.u0) * t, np.full_like(t, v))


def _shared_sides(patches, topologies):
    """Pairs of patch sides lying on the same curve: (a, side_a, b, side_b, reversed)."""
    t = np.linspace(0.0, 1.0, 5)
    curves = []
    for index, (patch, topology) in enumerate(zip(patches, topologies)):
        lo, hi = patch.bounds()
        same = SEAM_RELATIVE_DISTANCE * max(float(np.max(np.abs(np.concatenate([lo, hi])))), 1.0)
        for side in range(4):
            fixed, _ = _SIDES[side]
            periodic = topology.wrap_u if fixed == 0 else topology.wrap_v
            points = _side_curve(patch, topology, side, t)
            if periodic or np.all(np.linalg.norm(points - points[0], axis=1) <= same):
                continue                                       # a seam or a collapsed side
            curves.append((index, side, points, same))
    links = []
    for x in range(len(curves)):
        for y in range(x + 1, len(curves)):
            a, side_a, pa, same = curves[x]
            b, side_b, pb, _ = curves[y]
            if a == b:
                continue
            if np.all(np.linalg.norm(pa - pb, axis=1) <= same):
                links.append((a, side_a, b, side_b, False))
            elif np.all(np.linalg.norm(pa - pb[::-1], axis=1) <= same):
                links.append((a, side_a, b, side_b, True))
    return links


def _side_cells(topology, leaves, side):
    """Leaves touching a domain side, with their span [k0, k1] along it in finest units."""
    level, i, j = leaves
    size = 1 << (topology.level - level)
    fixed, at_max = _SIDES[side]
    if fixed == 0:
        touch = ((i + 1) * size == topology.nu) if at_max else (i == 0)
        start = j * size
        length = topology.nv
    else:
        touch = ((j + 1) * size == topology.nv) if at_max else (j == 0)
        start = i * size
        length = topology.nu
    rows = np.flatnonzero(touch)
    return rows, start[rows], start[rows] + size[rows], length


def _conform(topologies, leaves, links):
    """Split border cells until every shared side has the same vertices from both patches."""
    leaves = list(leaves)
    while True:
        leaves = [_balance(topology, *cells) for topology, cells in zip(topologies, leaves)]
        changed = False
        for a, side_a, b, side_b, reverse in links:
            for x, side_x, y, side_y in ((a, side_a, b, side_b), (b, side_b, a, side_a)):
                _, y0, y1, length = _side_cells(topologies[y], leaves[y], side_y)
                points = np.unique(np.concatenate([y0, y1]))
                if reverse:
                    points = np.sort(length - points)
                rows, x0, x1, x_length = _side_cells(topologies[x], leaves[x], side_x)
                if x_length != length:
                    raise ValueError("patches sharing a side must have the same base grid")
                inside = (np.searchsorted(points, x1, "left")
                          - np.searchsorted(points, x0, "right")) > 0
                if inside.any():
                    split = np.zeros(leaves[x][0].size, dtype=bool)
                    split[rows[inside]] = True
                    leaves[x] = _split(*leaves[x], split)
                    changed = True
        if not changed:
            return leaves


def tessellate_patches(patches, tolerance, angle_tolerance=ADAPTIVE_ANGLE_TOLERANCE,
                       max_level=ADAPTIVE_MAX_LEVEL):
    """One watertight mesh of several patches that share border curves (e.g. the teapot).

    Each patch gets its own adaptive quadtree. Sides lying on the same curve (found by
    evaluating the patches, in either direction) are then conformed: a border cell is split
    wherever the patch across has a vertex inside its side, and balance and conformance are
    repeated until both sides of every shared curve carry the same vertices, which are welded by
    position. Interiors stay adaptive; ``face_parts`` holds the patch index.
    """
    topologies = [_Topology(patch, max_level) for patch in patches]
    leaves = [_initial_leaves(patch, topology, tolerance, angle_tolerance, max_level)
              for patch, topology in zip(patches, topologies)]
    links = _shared_sides(patches, topologies)
    for _ in range(ADAPTIVE_MAX_REPAIRS + 1):
        leaves = _conform(topologies, leaves, links)
        built = [_build_mesh(patch, topology, *cells)
                 for patch, topology, cells in zip(patches, topologies, leaves)]
        deviations = [_measure(patch, topology, mesh, params)
                      for patch, topology, (mesh, _, params) in zip(patches, topologies, built)]
        failing = [_failing_cells(deviation, face_cell, cells[0], tolerance, max_level)
                   for deviation, (_, face_cell, _), cells in zip(deviations, built, leaves)]
        if not any(f.any() for f in failing):
            break
        leaves = [_split(*cells, f) if f.any() else cells for cells, f in zip(leaves, failing)]
    meshes = []
    for index, ((mesh, _, _), deviation, cells) in enumerate(zip(built, deviations, leaves)):
        mesh.face_parts[:] = index
        meshes.append(_finish(mesh, tolerance, deviation, cells, max_level, f"patch {index}"))
    merged = PolyMesh.concatenate(meshes)
    # Weld the shared sides' vertices, which are the same points evaluated on both patches.
    size = float(np.abs(merged.vertices).max(initial=1.0))
    quantum = SEAM_RELATIVE_DISTANCE * size
    keys = np.round(merged.vertices / quantum).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    merged.vertices = merged.vertices[first]
    merged.corner_verts = inverse.reshape(-1)[merged.corner_verts]
    merged.tolerance = tolerance
    merged.max_deviation = max(mesh.max_deviation for mesh in meshes)
    merged.segments = {"patches": len(patches), "shared_sides": len(links),
                       "leaves": sum(cells[0].size for cells in leaves),
                       "max_level": max(m.segments["max_level"] for m in meshes),
                       "max_normal_turn": max(m.segments["max_normal_turn"] for m in meshes)}
    return merged
