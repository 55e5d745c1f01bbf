"""Tessellation of implicit formula surfaces by an interval octree and marching tetrahedra.

``tessellate_formula(surface, tolerance)`` meshes the zero set of an ``ImplicitFormula`` F inside
its box in four steps, each vectorised over arrays of cells (no Python loop per cell):

1. **Culling by proof.** The box is split into a root grid of near-cubic cells, then each level
   bisects every kept cell into 8. A cell is dropped only when the guaranteed interval enclosure
   of F over it (the natural interval extension intersected with the mean-value form, both
   outward rounded) excludes 0, or F is NaN over all of it:
   then F has no zero in the closed cell, a proof. Everything else is kept, down to leaves of
   size h chosen from the tolerance.
2. **Crack-free polygonisation.** Every kept leaf is split into the six Kuhn tetrahedra around
   its main diagonal (the Freudenthal triangulation). All leaves lie on one lattice and split
   the same way, so neighbouring leaves share their lattice vertices, edges and triangles, and
   marching tetrahedra on the signs of F at the lattice vertices gives one vertex per lattice
   edge with a sign change, shared by every face around that edge: the mesh is watertight by
   construction inside the box. A dropped neighbour has one sign on its whole closed cell, so
   the surface never needs a face there. Faces wind so that their normal points from F < 0 to
   F ≥ 0, outward. A tetrahedron with a vertex where F is NaN makes no face ("no surface
   there"): the mesh stops at the edge of F's domain.
3. **Projection.** Each vertex starts at the linear interpolation of F along its lattice edge
   and takes Newton steps p ← p − F(p)·∇F(p)/|∇F(p)|² with the exact forward-mode gradient (the
   first-order foot point; Hartmann, "A marching method for the triangulation of surfaces",
   1998, uses the same projection). A step that is not finite or leaves the vertex's
   neighbourhood (``OCTREE_MAX_MOVE`` leaf diagonals) is refused and the vertex falls back to
   the root of F on its lattice edge by bisection. Corner normals are the exact unit gradient.
4. **Measurement.** The deviation is the largest distance from face centroids, edge midpoints
   and vertices to the surface, each measured by Newton foot-point iteration (the foot point
   lies on F = 0, so the distance to it bounds the distance to the surface from above). Where
   it exceeds the tolerance, the leaf size shrinks (chord sag ∝ h²) and the mesh is rebuilt.

Guarantees and limits: no part of the surface lies in a dropped cell. A component of the
surface whose inside {F < 0} (or outside) contains a ball of diameter √3·h holds a lattice
vertex of each sign and is meshed; thinner pieces inside a kept leaf can be missed by the signs
at the lattice vertices. ``segments`` of the returned mesh reports the leaf size, leaf count and
the leaves that hold 0 in their enclosure but show no sign change (where such a piece may hide).
"""

import numpy as np

from ..tolerances import (OCTREE_BLOCK_CELLS, OCTREE_EDGE_BISECTIONS, OCTREE_FOOT_CONVERGED,
                          OCTREE_FOOT_STEPS, OCTREE_LEAF_FACTOR, OCTREE_MAX_DEPTH,
                          OCTREE_MAX_LEAVES, OCTREE_MAX_MOVE, OCTREE_MAX_PASSES,
                          OCTREE_MAX_SHRINK, OCTREE_MEAN_VALUE_ROUNDINGS, OCTREE_MIN_SHRINK,
                          OCTREE_NEWTON_STEPS, OCTREE_VERTEX_CERTIFY, gamma)
from .mesh import PolyMesh

# -- the Kuhn triangulation of a cube and its marching-tetrahedra table -------------------------
#: Cube corners by bit code c = dx + 2·dy + 4·dz, as (8, 3) integer offsets.
_CORNERS = np.array([[c & 1, (c >> 1) & 1, (c >> 2) & 1] for c in range(8)], dtype=np.int64)

#: The six Kuhn tetrahedra: for each permutation (a, b, c) of the axes, the monotone path
#: 0 → e_a → e_a + e_b → (1, 1, 1). Rows are cube-corner codes, (6, 4).
_KUHN = np.array([[0, 1 << a, (1 << a) | (1 << b), 7]
                  for a, b in ((0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1))], dtype=np.int64)

#: The seven lattice-edge directions from an edge's lower end (every Kuhn edge is monotone).
_DIRECTIONS = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, 0, 1], [0, 1, 1],
                        [1, 1, 1]], dtype=np.int64)


def _direction_code(offset):
    return int(np.flatnonzero((_DIRECTIONS == offset).all(axis=1))[0])


def _build_table():
    """Marching-tetrahedra triangles per (Kuhn tetrahedron, sign case).

    Returns
    -------
    count : (6, 16) int
        Triangles (0, 1 or 2) of each tetrahedron for each case (bit i set: corner i has F < 0).
    edges : (6, 16, 2, 3, 2) int
        Per triangle, its three edges as (lower, upper) cube-corner codes, wound so the
        triangle's normal points from the negative corners to the positive ones.
    """
    count = np.zeros((6, 16), dtype=np.int64)
    edges = np.zeros((6, 16, 2, 3, 2), dtype=np.int64)
    for t in range(6):
        corners = _KUHN[t]
        position = _CORNERS[corners].astype(np.float64)
        for case in range(1, 15):
            negative = [i for i in range(4) if case >> i & 1]
            positive = [i for i in range(4) if not case >> i & 1]
            if len(negative) == 1 or len(positive) == 1:
                lone = negative[0] if len(negative) == 1 else positive[0]
                others = [i for i in range(4) if i != lone]
                triangles = [[(lone, others[0]), (lone, others[1]), (lone, others[2])]]
            else:
                (a, b), (c, d) = negative, positive
                # The quad a–c, a–d, b–d, b–c (consecutive edges share a corner), as two triangles.
                triangles = [[(a, c), (a, d), (b, d)], [(a, c), (b, d), (b, c)]]
            toward_positive = position[positive].mean(axis=0) - position[negative].mean(axis=0)
            for s, triangle in enumerate(triangles):
                mid = [0.5 * (position[p] + position[q]) for p, q in triangle]
                if np.dot(np.cross(mid[1] - mid[0], mid[2] - mid[0]), toward_positive) < 0.0:
                    triangle = [triangle[0], triangle[2], triangle[1]]
                for e, (p, q) in enumerate(triangle):
                    # Kuhn corners are ordered componentwise, so the lower end is min(p, q).
                    edges[t, case, s, e] = (corners[min(p, q)], corners[max(p, q)])
            count[t, case] = len(triangles)
    return count, edges


_TRIANGLE_COUNT, _TRIANGLE_EDGES = _build_table()
#: Direction code of the lattice edge between two cube corners (lower, upper), (8, 8); −1 if none.
_EDGE_DIRECTION = np.full((8, 8), -1, dtype=np.int64)
for _lower in range(8):
    for _upper in range(8):
        _step = _CORNERS[_upper] - _CORNERS[_lower]
        if (_step >= 0).all() and _step.any():
            _EDGE_DIRECTION[_lower, _upper] = _direction_code(_step)


# -- the lattice --------------------------------------------------------------------------------
class _Lattice:
    """The finest lattice of the octree: ``cells`` (3,) per axis, coordinates of integer nodes.

    ``coordinate(axis, i) = lo + extent·(i / cells)`` (clipped to the box) is monotone in i, so a
    coarse cell's box [coordinate(I·2^k), coordinate((I+1)·2^k)] contains, as float64 sets, every
    lattice node the leaves inside it evaluate: the culling proof covers exactly those points.
    """

    def __init__(self, lo, hi, root, depth):
        self.lo, self.hi = lo, hi
        self.root = np.asarray(root, dtype=np.int64)
        self.depth = int(depth)
        self.cells = self.root << self.depth
        self.nodes = self.cells + 1
        self.spacing = (hi - lo) / self.cells

    def coordinates(self, index):
        """(M, 3) points of (M, 3) integer lattice nodes."""
        points = self.lo + (self.hi - self.lo) * (index / self.cells)
        return np.minimum(points, self.hi)

    def node_id(self, index):
        """(M,) int64 id of (M, 3) lattice nodes."""
        return index[:, 0] + self.nodes[0] * (index[:, 1] + self.nodes[1] * index[:, 2])

    def node_index(self, node):
        """(M, 3) lattice nodes of (M,) ids."""
        i = node % self.nodes[0]
        rest = node // self.nodes[0]
        return np.stack([i, rest % self.nodes[1], rest // self.nodes[1]], axis=1)


def _lattice_for(lo, hi, leaf_size):
    """The lattice whose leaves are at most ``leaf_size`` on every axis, near-cubic."""
    extent = hi - lo
    depth = max(0, int(np.floor(np.log2(extent.min() / leaf_size))) - 1)
    root = np.maximum(1, np.ceil(extent / (leaf_size * 2.0 ** depth))).astype(np.int64)
    return _Lattice(lo, hi, root, depth)


def _enclosure_holds_zero(formula, lattice, cells, level):
    """(M,) bool: whether F may vanish in the (M, 3) cells of ``level`` (a proof where False).

    Two guaranteed enclosures of F over each cell are intersected: the natural interval
    extension (``Formula.interval``) and the mean-value form F(c) + ∇F(cell)·(cell − c) around
    the cell's centre c, with F(c) enclosed by the interval of the point c and ∇F(cell) by
    ``Formula.interval_gradient`` (Moore, *Methods and Applications of Interval Analysis*, 1979,
    §6.1: second order in the cell's width where the natural form is first order, which matters
    for formulas such as x⁴ − 5x², whose natural enclosure repeats x).
    """
    shift = lattice.depth - level
    keep = np.empty(cells.shape[0], dtype=bool)
    for start in range(0, cells.shape[0], OCTREE_BLOCK_CELLS):
        block = cells[start:start + OCTREE_BLOCK_CELLS]
        box_lo = lattice.coordinates(block << shift)
        box_hi = lattice.coordinates((block + 1) << shift)
        centre = 0.5 * (box_lo + box_hi)
        # The centre must be a point of the box for the mean-value form; in float64 it is.
        enclosure = formula.interval_gradient(*((box_lo[:, a], box_hi[:, a]) for a in range(3)))
        value = enclosure.value
        # lo = hi = NaN where F is NaN on the whole cell: no surface there either.
        holds = (value.lo <= 0.0) & (value.hi >= 0.0)
        at_centre = formula.interval(*((centre[:, a], centre[:, a]) for a in range(3)))
        # Radius of the mean-value form Σ max|∂F/∂xᵢ|·rᵢ, rᵢ ≥ the largest |xᵢ − cᵢ| in the cell.
        radius = np.maximum(centre - box_lo, box_hi - centre)
        slope = np.maximum(np.abs(enclosure.lo), np.abs(enclosure.hi))
        with np.errstate(invalid="ignore", over="ignore"):
            spread = np.where(radius > 0.0, slope * radius, 0.0).sum(axis=1)
            spread = spread * (1.0 + gamma(OCTREE_MEAN_VALUE_ROUNDINGS))
            mv_lo = at_centre.lo - spread
            mv_hi = at_centre.hi + spread
            mv_lo = mv_lo - gamma(OCTREE_MEAN_VALUE_ROUNDINGS) * np.abs(mv_lo)
            mv_hi = mv_hi + gamma(OCTREE_MEAN_VALUE_ROUNDINGS) * np.abs(mv_hi)
        # Only where F is defined at the centre (the form relates defined points).
        usable = ~at_centre.undefined & np.isfinite(mv_lo) & np.isfinite(mv_hi)
        holds &= ~usable | ((mv_lo <= 0.0) & (mv_hi >= 0.0))
        keep[start:start + block.shape[0]] = holds
    return keep


def _cull(formula, lattice, max_leaves):
    """The leaves (L, 3) of the finest level whose enclosure of F may hold 0."""
    grid = np.stack(np.meshgrid(*(np.arange(n) for n in lattice.root), indexing="ij"), axis=-1)
    cells = grid.reshape(-1, 3)
    for level in range(lattice.depth + 1):
        cells = cells[_enclosure_holds_zero(formula, lattice, cells, level)]
        if level == lattice.depth:
            break
        if cells.shape[0] > max_leaves:
            raise ValueError(
                f"tolerance is too small for this formula surface: its octree would keep more "
                f"than {max_leaves} leaves (OCTREE_MAX_LEAVES)")
        cells = ((cells[:, None, :] << 1) + _CORNERS[None, :, :]).reshape(-1, 3)
    if cells.shape[0] > max_leaves:
        raise ValueError(
            f"tolerance is too small for this formula surface: its octree keeps "
            f"{cells.shape[0]} leaves, more than {max_leaves} (OCTREE_MAX_LEAVES)")
    return cells


# -- marching tetrahedra ------------------------------------------------------------------------
def _values(formula, points):
    with np.errstate(all="ignore"):
        return formula.values(points[:, 0], points[:, 1], points[:, 2])


def _gradient(formula, points):
    with np.errstate(all="ignore"):
        return formula.gradient(points[:, 0], points[:, 1], points[:, 2])


def _march(formula, lattice, leaves):
    """Triangles of the zero set over the kept leaves, as lattice-edge keys.

    Returns
    -------
    triangles : (T, 3) int64
        Per triangle its three lattice edges, key = 7·(lower node id) + direction code.
    nodes : (N,) int64
        Sorted ids of the lattice nodes evaluated, with ``node_values`` (N,) F there.
    node_values : (N,) float
    hidden : int
        Leaves with F defined at all corners and no sign change among them (where the
        enclosure still holds 0: a piece thinner than the lattice may hide there).
    """
    corner_index = (leaves[:, None, :] + _CORNERS[None, :, :]).reshape(-1, 3)
    corner_id = lattice.node_id(corner_index)
    nodes, inverse = np.unique(corner_id, return_inverse=True)
    first = np.zeros(nodes.shape[0], dtype=np.int64)
    first[inverse] = np.arange(corner_id.shape[0])
    node_values = _values(formula, lattice.coordinates(corner_index[first]))
    values = node_values[inverse].reshape(-1, 8)                     # (L, 8)
    undefined = np.isnan(values)
    negative = values < 0.0
    # Case code of each Kuhn tetrahedron: bit i set where its corner i has F < 0.
    tet_negative = negative[:, _KUHN]                                  # (L, 6, 4)
    case = (tet_negative * (1 << np.arange(4))).sum(axis=2)            # (L, 6)
    tet_undefined = undefined[:, _KUHN].any(axis=2)
    count = np.where(tet_undefined, 0, _TRIANGLE_COUNT[np.arange(6)[None, :], case])
    any_negative = negative.any(axis=1)
    all_negative = negative.all(axis=1)
    hidden = int((~undefined.any(axis=1) & (any_negative == all_negative)).sum())
    base_id = lattice.node_id(leaves)                                  # (L,)
    triangles = []
    for slot in range(2):
        leaf, tet = np.nonzero(count > slot)
        corner_pairs = _TRIANGLE_EDGES[tet, case[leaf, tet], slot]        # (M, 3, 2)
        lower = corner_pairs[..., 0]
        direction = _EDGE_DIRECTION[lower, corner_pairs[..., 1]]
        offset = _CORNERS[lower]                                         # (M, 3, 3)
        lower_id = base_id[leaf][:, None] + offset[..., 0] + lattice.nodes[0] * (
            offset[..., 1] + lattice.nodes[1] * offset[..., 2])
        triangles.append(lower_id * 7 + direction)
    return np.concatenate(triangles), nodes, node_values, hidden


def _edge_ends(lattice, keys, nodes, node_values):
    """Coordinates (E, 3) and F values (E,) of both ends of lattice edges given by key."""
    lower = keys // 7
    upper_index = lattice.node_index(lower) + _DIRECTIONS[keys % 7]
    upper = lattice.node_id(upper_index)
    a = lattice.coordinates(lattice.node_index(lower))
    b = lattice.coordinates(upper_index)
    fa = node_values[np.searchsorted(nodes, lower)]
    fb = node_values[np.searchsorted(nodes, upper)]
    return a, b, fa, fb


def _bisect(formula, a, b, fa):
    """Roots of F on segments [a, b] with a sign change, by bisection: (E, 3)."""
    lo, hi = a.copy(), b.copy()
    lo_negative = fa < 0.0
    for _ in range(OCTREE_EDGE_BISECTIONS):
        mid = 0.5 * (lo + hi)
        mid_negative = _values(formula, mid) < 0.0
        same = (mid_negative == lo_negative)[:, None]
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    return 0.5 * (lo + hi)


def _brackets(formula, points, direction, delta):
    """(M,) bool: whether F changes sign between p − δ·n and p + δ·n (or is 0 at p).

    Where it does, a zero of F lies within δ of p (F continuous on the segment), so p is
    certified to be within δ of the surface. ``direction`` (M, 3) unit n, ``delta`` (M,) δ.
    """
    below = _values(formula, points - delta[:, None] * direction)
    above = _values(formula, points + delta[:, None] * direction)
    return ((below < 0.0) & (above > 0.0)) | ((below > 0.0) & (above < 0.0)) | \
        (_values(formula, points) == 0.0)


def _project_vertices(formula, a, b, fa, fb, reach, certify):
    """Mesh vertices on F = 0 from their lattice edges: Newton from the linear interpolation.

    A vertex is kept where Newton stayed within ``reach`` of its start and F changes sign
    within ``certify`` of it along ∇F; otherwise it is the root of F on its lattice edge, by
    bisection (the edge has a sign change by construction).

    Returns
    -------
    points : (E, 3) float
    gradient : (E, 3) float
        ∇F at the points.
    """
    with np.errstate(all="ignore"):
        t = np.clip(fa / (fa - fb), 0.0, 1.0)
    t = np.where(np.isfinite(t), t, 0.5)
    start = a + t[:, None] * (b - a)
    points = start.copy()
    good = np.ones(points.shape[0], dtype=bool)
    for _ in range(OCTREE_NEWTON_STEPS):
        value, gradient = _gradient(formula, points)
        squared = np.einsum("ij,ij->i", gradient, gradient)
        with np.errstate(all="ignore"):
            step = (value / squared)[:, None] * gradient
            moved = points - step
        ok = np.isfinite(moved).all(axis=1) & (np.linalg.norm(moved - start, axis=1) <= reach)
        good &= ok
        points = np.where(good[:, None], moved, points)
    value, gradient = _gradient(formula, points)
    normal, regular = _unit(gradient)
    good &= regular
    if good.any():
        good[good] = _brackets(formula, points[good], normal[good],
                               np.full(int(good.sum()), certify))
    if not good.all():
        bad = ~good
        root = _bisect(formula, a[bad], b[bad], fa[bad])
        points[bad] = root
        gradient[bad] = _gradient(formula, root)[1]
    return points, gradient


def _unit(vectors):
    length = np.linalg.norm(vectors, axis=1)
    with np.errstate(all="ignore"):
        unit = vectors / length[:, None]
    good = np.isfinite(unit).all(axis=1) & (length > 0.0)
    return unit, good


def _polygonise(surface, lattice, leaves):
    """The PolyMesh of the zero set over the kept leaves, and the count of hidden leaves."""
    formula = surface.formula
    triangles, nodes, node_values, hidden = _march(formula, lattice, leaves)
    keys, corner_verts = np.unique(triangles.reshape(-1), return_inverse=True)
    a, b, fa, fb = _edge_ends(lattice, keys, nodes, node_values)
    reach = OCTREE_MAX_MOVE * float(np.linalg.norm(lattice.spacing))
    size = 0.5 * float(np.max(surface.hi - surface.lo))
    vertices, gradient = _project_vertices(formula, a, b, fa, fb, reach,
                                           OCTREE_VERTEX_CERTIFY * size)
    normals, good = _unit(gradient)
    faces = corner_verts.reshape(-1, 3)
    if not good.all():
        # Where ∇F vanishes or is undefined (a node, a cusp, a jump) the vertex takes the
        # area-weighted normal of its faces, which wind outward.
        corners = vertices[faces]
        face_normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        accumulated = np.zeros_like(vertices)
        for k in range(3):
            np.add.at(accumulated, faces[:, k], face_normal)
        fallback, fallback_good = _unit(accumulated)
        normals = np.where(good[:, None], normals, fallback)
        normals[~good & ~fallback_good] = (0.0, 0.0, 1.0)
    extent = surface.hi - surface.lo
    uv = (vertices[:, :2] - surface.lo[:2]) / extent[:2]
    face_count = faces.shape[0]
    mesh = PolyMesh(
        vertices=vertices, face_sizes=np.full(face_count, 3, dtype=np.int64),
        corner_verts=corner_verts.astype(np.int64), corner_normals=normals[corner_verts],
        corner_uvs=uv[corner_verts], face_parts=np.zeros(face_count, dtype=np.int64))
    return mesh, hidden


# -- measurement --------------------------------------------------------------------------------
def foot_distance(formula, points, size):
    """Certified upper bounds on the distance from (M, 3) points to the surface F = 0.

    Newton foot-point steps p ← p − F(p)·∇F(p)/|∇F(p)|², ``OCTREE_FOOT_STEPS`` of them, trace a
    path from each point to a foot f; where F changes sign across f along ∇F within
    δ = 4·|last step| + ``OCTREE_FOOT_CONVERGED``·size (so a zero of F lies within δ of f:
    ``_brackets``), the path length plus δ bounds the distance from above. That holds also at
    a root of F of higher multiplicity (the heart's triple curve), where Newton converges only
    linearly. Elsewhere the bound is inf.

    Returns
    -------
    distance : (M,) float
    """
    feet = points.copy()
    path = np.zeros(points.shape[0])
    last = np.zeros(points.shape[0])
    for _ in range(OCTREE_FOOT_STEPS):
        value, gradient = _gradient(formula, feet)
        squared = np.einsum("ij,ij->i", gradient, gradient)
        with np.errstate(all="ignore"):
            step = (value / squared)[:, None] * gradient
        finite = np.isfinite(step).all(axis=1)
        step[~finite] = 0.0
        feet -= step
        last = np.linalg.norm(step, axis=1)
        path += last
    _, gradient = _gradient(formula, feet)
    normal, regular = _unit(gradient)
    normal[~regular] = (0.0, 0.0, 1.0)
    delta = 4.0 * last + OCTREE_FOOT_CONVERGED * size
    certified = _brackets(formula, feet, normal, delta)
    return np.where(certified, path + delta, np.inf)


def face_deviation(surface, mesh):
    """Largest distance to the surface per face, (F,) float, from its samples.

    Samples: the centroid, the three edge midpoints and the three vertices of each triangle,
    each bounded from above by ``foot_distance`` and by its distance to the nearest vertex of
    the face (vertices lie on F = 0 to within ``OCTREE_VERTEX_CERTIFY``·size).
    """
    faces = mesh.corner_verts.reshape(-1, 3)
    corners = mesh.vertices[faces]                                      # (F, 3, 3)
    centroid = corners.mean(axis=1)
    midpoints = 0.5 * (corners + np.roll(corners, -1, axis=1))          # (F, 3, 3)
    samples = np.concatenate([centroid[:, None, :], midpoints, corners], axis=1)  # (F, 7, 3)
    size = 0.5 * float(np.max(surface.hi - surface.lo))
    distance = foot_distance(surface.formula, samples.reshape(-1, 3), size).reshape(-1, 7)
    to_vertex = np.linalg.norm(samples[:, :, None, :] - corners[:, None, :, :], axis=3).min(axis=2)
    distance = np.minimum(distance, to_vertex + OCTREE_VERTEX_CERTIFY * size)
    return distance.max(axis=1)


# -- the entry point ----------------------------------------------------------------------------
def tessellate_formula(surface, tolerance, progress=None, max_leaves=OCTREE_MAX_LEAVES):
    """A watertight triangle mesh of an ``ImplicitFormula``'s zero set inside its box.

    Parameters
    ----------
    surface : ImplicitFormula
    tolerance : float
        Largest allowed distance between mesh and surface, positive (checked by the caller).
    progress : callable or None
        Called as ``progress(fraction, stage)`` with stages 'culling', 'meshing', 'measuring'.
    max_leaves : int
        Most octree leaves kept (default ``OCTREE_MAX_LEAVES``).

    Returns
    -------
    PolyMesh
        Triangles; ``max_deviation`` measured (see the module docstring) — at most
        ``tolerance`` unless ``OCTREE_MAX_PASSES`` refinements could not reach it, in which case
        the measured value is reported as it is; ``segments`` holds ``leaf_size`` (largest
        leaf edge), ``leaves``, ``hidden`` (kept leaves without a sign change) and ``passes``.
        A box without surface gives an empty mesh.

    Raises
    ------
    ValueError
        If the tolerance needs more than ``max_leaves`` leaves or a deeper octree than
        ``OCTREE_MAX_DEPTH``.
    """
    lo, hi = surface.lo, surface.hi
    extent = hi - lo
    size = 0.5 * float(extent.max())
    leaf_size = min(OCTREE_LEAF_FACTOR * np.sqrt(tolerance * size), float(extent.min()))
    result = None
    for passes in range(1, OCTREE_MAX_PASSES + 1):
        lattice = _lattice_for(lo, hi, leaf_size)
        try:
            if lattice.depth > OCTREE_MAX_DEPTH or np.prod(lattice.root) > max_leaves:
                raise ValueError(f"tolerance {tolerance:g} is too small for this formula "
                                 f"surface: leaves of {leaf_size:.3g} need an octree deeper "
                                 f"than OCTREE_MAX_DEPTH = {OCTREE_MAX_DEPTH} levels")
            if progress is not None:
                progress(min(0.9, 0.2 * (passes - 1)), "culling")
            leaves = _cull(surface.formula, lattice, max_leaves)
        except ValueError:
            if result is None:
                raise
            break           # a refinement beyond the limits: keep the last mesh, as measured
        if progress is not None:
            progress(min(0.9, 0.2 * (passes - 1) + 0.1), "meshing")
        mesh, hidden = _polygonise(surface, lattice, leaves)
        if progress is not None:
            progress(min(0.9, 0.2 * (passes - 1) + 0.15), "measuring")
        deviation = float(face_deviation(surface, mesh).max(initial=0.0))
        if result is None or deviation < result[1]:
            result = (mesh, deviation, lattice, leaves.shape[0], hidden, passes)
        if deviation <= tolerance:
            break
        shrink = np.clip(np.sqrt(tolerance / deviation), OCTREE_MAX_SHRINK, OCTREE_MIN_SHRINK)
        leaf_size = float(lattice.spacing.max()) * shrink
    mesh, deviation, lattice, leaf_count, hidden, passes = result
    mesh.tolerance = float(tolerance)
    mesh.max_deviation = deviation
    mesh.segments = {"leaf_size": float(lattice.spacing.max()), "leaves": int(leaf_count),
                     "hidden": int(hidden), "passes": int(passes)}
    return mesh
