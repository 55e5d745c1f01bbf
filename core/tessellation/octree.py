"""Tessellation of implicit formula surfaces by an interval octree and manifold dual contouring.

``tessellate_formula(surface, tolerance)`` meshes the zero set of an ``ImplicitFormula`` F inside
its box in four steps, each vectorised over arrays of cells (no Python loop per cell):

1. **Culling by proof.** The box is split into a root grid of near-cubic cells, then each level
   bisects every kept cell into 8. A cell is dropped only when a guaranteed enclosure of F over
   it (the natural interval extension intersected with the mean-value form, both outward
   rounded) excludes 0, or F is NaN over all of it: then F has no zero in the closed cell, a
   proof. Everything else is kept, down to leaves of size h chosen from the tolerance.
2. **Crack-free polygonisation.** All leaves lie on one lattice. Each leaf gets one vertex per
   surface component of its corner signs (the marching-cubes polygons, with a face rule that
   reads only a face's own signs), and each lattice edge with a sign change gets one quad
   joining the vertices of the four cells around it (dual contouring; Schaefer, Ju and Warren,
   "Manifold dual contouring", 2007). Both cells of a lattice face pair its crossing edges
   alike, so every mesh edge lies on exactly two quads: watertight by construction inside the
   box. Ghost cells just outside the box carry vertices pinned to its walls, so the mesh
   reaches the walls. Quads wind so that their normal points from F < 0 to F ≥ 0 (outward). A
   cell with a corner where F is NaN has no vertex: the mesh stops at the edge of F's domain.
3. **Projection.** Each vertex starts at the mean of its component's edge crossings (linear
   interpolation of F) and takes Newton steps p ← p − F(p)·∇F(p)/|∇F(p)|² with the exact
   forward-mode gradient (the first-order foot point; a vertex on a wall moves within it). A
   step that is not finite or leaves the vertex's neighbourhood (``OCTREE_MAX_MOVE`` leaf
   diagonals), or a result not certified by a sign change of F within
   ``OCTREE_VERTEX_CERTIFY``·size, falls back to the root of F on one of its lattice edges, by
   bisection. Corner normals are the exact unit gradient (the faces' normal where ∇F = 0).
   **Sharp features** (a formula with a kinked function: a CSG tree's min and max, a box's
   abs): a vertex whose crossings' exact normals span two or three directions (a crease, a
   corner) starts instead at the minimiser of its QEF Σ (nᵢ·(x − pᵢ))² (Ju, Losasso,
   Schaefer and Warren, "Dual contouring of Hermite data", SIGGRAPH 2002; truncated SVD about
   the mass point), moved onto the crease by QEFs of Newton planes sampled around it
   (``_sharp_starts``, ``_crease_points``), then projected and certified as above (in the
   ball around it, ``_brackets_ball``, where F keeps one sign along its gradient). A quad
   folded along a crease is split along it (``_split_across_creases``); corners on the faces
   at a crease take the normal of the face's own operand (``_corner_normals``).
4. **Measurement and refinement.** The deviation is the largest distance from vertices, edge
   midpoints, face centroids and quad diagonal midpoints to the surface, each a certified upper
   bound (``foot_distance``; a foot on a crease is certified in the ball around it). Where
   many faces exceed the tolerance the leaves shrink (chord sag ∝ h²) and the mesh is rebuilt;
   where few do (a cusp, a node) those faces are split locally with conforming closure, new
   vertices projected onto F = 0 (onto the crease first, for an edge along one), until they measure
   within the tolerance or ``OCTREE_MAX_REFINEMENTS`` rounds are spent; the measured value is
   reported as it is.

Guarantees and limits: no part of the surface lies in a dropped cell. A component of the
surface whose inside {F < 0} (or outside) contains a ball of diameter √3·h holds a lattice
vertex of each sign and is meshed. A thinner piece inside kept leaves whose corners all share
one sign (a thin shell) is looked for by a witness search (``_witnesses``: Newton from the
cell's centre, then probes past the foot); where a point of the other sign is found away from
the resolved surface, the corners of those leaves take that sign and the band of such leaves
is meshed, its vertices moved onto F = 0 (both sides of a shell thinner than a leaf may land
on the same sheet). The search is a heuristic: ``segments`` of the returned mesh reports
``hidden``, the kept cells above the leaves whose leaves show no sign change (where a piece may
still hide, or the enclosure is merely loose). Near singular points of F (∇F = 0: cusps,
nodes) the local refinement may not reach the tolerance; the measured value is reported.
"""

import numpy as np

from ..formula.syntax import Call, postorder
from ..tolerances import (
    OCTREE_BLOCK_CELLS,
    OCTREE_CREASE_NORMAL_COS,
    OCTREE_CREASE_NORMAL_PROBE,
    OCTREE_EDGE_BISECTIONS,
    OCTREE_FOOT_CONVERGED,
    OCTREE_FOOT_SETTLED,
    OCTREE_FOOT_SLACK,
    OCTREE_FOOT_STEPS,
    OCTREE_LEAF_FACTOR,
    OCTREE_LOCAL_FRACTION,
    OCTREE_MAX_DEPTH,
    OCTREE_MAX_LEAVES,
    OCTREE_MAX_MOVE,
    OCTREE_MAX_PASSES,
    OCTREE_MAX_REFINEMENTS,
    OCTREE_MAX_SHRINK,
    OCTREE_MEAN_VALUE_LEVEL,
    OCTREE_MEAN_VALUE_ROUNDINGS,
    OCTREE_MIN_SHRINK,
    OCTREE_NEWTON_STEPS,
    OCTREE_QEF_CELL_MARGIN,
    OCTREE_QEF_TRUNCATION,
    OCTREE_REFINE_STALL,
    OCTREE_VERTEX_CERTIFY,
    OCTREE_WITNESS_PROBES,
    gamma,
)
from .mesh import PolyMesh

# -- the cube, its edges and the manifold dual-contouring table --------------------------------
#: Cube corners by bit code c = dx + 2·dy + 4·dz, as (8, 3) integer offsets.
_CORNERS = np.array([[c & 1, (c >> 1) & 1, (c >> 2) & 1] for c in range(8)], dtype=np.int64)

#: The 12 cube edges as (lower corner code, axis); the upper corner is lower | 2**axis.
_EDGES = np.array([(c, a) for a in range(3) for c in range(8) if not c >> a & 1], dtype=np.int64)
_EDGE_LOWER = _EDGES[:, 0]
_EDGE_UPPER = _EDGES[:, 0] | (1 << _EDGES[:, 1])
_EDGE_INDEX = {(int(c), int(a)): i for i, (c, a) in enumerate(_EDGES)}

#: The 26 neighbour offsets of a cell.
_NEIGHBOURS = np.array(
    [
        (i, j, k)
        for i in (-1, 0, 1)
        for j in (-1, 0, 1)
        for k in (-1, 0, 1)
        if (i, j, k) != (0, 0, 0)
    ],
    dtype=np.int64,
)

#: The same 26 directions as unit vectors (axes, face diagonals, cube diagonals).
_BALL = _NEIGHBOURS / np.linalg.norm(_NEIGHBOURS, axis=1)[:, None]


def _lateral(axis):
    """The two other axes (b, c) with b × c = axis (right-handed)."""
    return (axis + 1) % 3, (axis + 2) % 3


#: The four cells around a lattice edge along axis a, counter-clockwise seen from +a: the
#: offsets (ob, oc) to subtract along (b, c) from the edge's lower node, and the edge's local
#: index in each of those cells. (4, 2) and (3, 4).
_AROUND = np.array([(1, 1), (0, 1), (0, 0), (1, 0)], dtype=np.int64)
_AROUND_EDGE = np.array(
    [
        [_EDGE_INDEX[((ob << _lateral(a)[0]) | (oc << _lateral(a)[1]), a)] for ob, oc in _AROUND]
        for a in range(3)
    ],
    dtype=np.int64,
)


def _component_table():
    """The surface components of each sign configuration of a cube (manifold dual contouring).

    On each cube face the edges with a sign change are paired: two of them directly; four (the
    face's negative corners diagonal) so that each negative corner is cut off by its own pair.
    The rule reads only the face's own four signs, so both cells sharing a face pair its edges
    alike; the pairs, chained over the six faces, close into loops (the marching-cubes polygons
    with this face rule), one mesh vertex each (Schaefer, Ju and Warren, "Manifold dual
    contouring", IEEE TVCG 2007, use the same per-component vertices).

    Returns
    -------
    component : (256, 12) int
        Component of each edge for each configuration (bit c set: corner c has F < 0), −1 on
        edges without a sign change.
    count : (256,) int
        Components per configuration.
    """
    faces = []
    for a in range(3):
        b, c = _lateral(a)
        for side in (0, 1):
            ring = [
                (side << a) | (ob << b) | (oc << c) for ob, oc in ((0, 0), (1, 0), (1, 1), (0, 1))
            ]
            edges = [
                _EDGE_INDEX[(min(p, q), int(np.log2(p ^ q)))]
                for p, q in zip(ring, ring[1:] + ring[:1], strict=True)
            ]
            faces.append((ring, edges))  # edges[k] joins ring[k] and ring[k + 1]
    component = np.full((256, 12), -1, dtype=np.int64)
    count = np.zeros(256, dtype=np.int64)
    for config in range(256):
        negative = [config >> corner & 1 for corner in range(8)]
        crossing = [
            negative[lo] != negative[hi] for lo, hi in zip(_EDGE_LOWER, _EDGE_UPPER, strict=True)
        ]
        parent = list(range(12))

        def find(e, parent=parent):  # this configuration's union-find forest
            while parent[e] != e:
                e = parent[e]
            return e

        for ring, edges in faces:
            cut = [e for e in edges if crossing[e]]
            if len(cut) == 2:
                parent[find(cut[0])] = find(cut[1])
            elif len(cut) == 4:
                for k, corner in enumerate(ring):
                    if negative[corner]:
                        parent[find(edges[k - 1])] = find(edges[k])
        roots = {}
        for e in range(12):
            if crossing[e]:
                component[config, e] = roots.setdefault(find(e), len(roots))
        count[config] = len(roots)
    return component, count


_COMPONENT, _COMPONENT_COUNT = _component_table()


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
        # Ids cover one ghost layer of nodes outside the box on every side (index −1 .. N+1).
        self.span = self.cells + 3
        self.spacing = (hi - lo) / self.cells

    def coordinates(self, index):
        """(M, 3) points of (M, 3) integer lattice nodes (ghost nodes lie outside the box)."""
        points = self.lo + (self.hi - self.lo) * (index / self.cells)
        return np.where(index == self.cells, self.hi, points)

    def node_id(self, index):
        """(M,) int64 id of (M, 3) lattice nodes (or cells: a cell's id is its lowest node's)."""
        shifted = index + 1
        return shifted[:, 0] + self.span[0] * (shifted[:, 1] + self.span[1] * shifted[:, 2])


def _lattice_for(lo, hi, leaf_size):
    """The lattice whose leaves are at most ``leaf_size`` on every axis, near-cubic."""
    extent = hi - lo
    depth = max(0, int(np.floor(np.log2(extent.min() / leaf_size))) - 1)
    root = np.maximum(1, np.ceil(extent / (leaf_size * 2.0**depth))).astype(np.int64)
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
        block = cells[start : start + OCTREE_BLOCK_CELLS]
        box_lo = lattice.coordinates(block << shift)
        box_hi = lattice.coordinates((block + 1) << shift)
        # The natural enclosure first (cheaper); the mean-value form only where it holds 0.
        # lo = hi = NaN where F is NaN on the whole cell: no surface there either.
        natural = formula.interval(*((box_lo[:, a], box_hi[:, a]) for a in range(3)))
        holds = (natural.lo <= 0.0) & (natural.hi >= 0.0)
        if level >= OCTREE_MEAN_VALUE_LEVEL and holds.any():
            rows = np.flatnonzero(holds)
            holds[rows] = _mean_value_holds_zero(formula, box_lo[rows], box_hi[rows])
        keep[start : start + block.shape[0]] = holds
    return keep


def _mean_value_holds_zero(formula, box_lo, box_hi):
    """(M,) bool: whether the mean-value enclosure of F over (M, 3) boxes may hold 0."""
    centre = 0.5 * (box_lo + box_hi)
    # The centre must be a point of the box for the mean-value form; in float64 it is.
    enclosure = formula.interval_gradient(*((box_lo[:, a], box_hi[:, a]) for a in range(3)))
    value = enclosure.value
    holds = (value.lo <= 0.0) & (value.hi >= 0.0)
    at_centre = formula.interval(*((centre[:, a], centre[:, a]) for a in range(3)))
    # Radius of the mean-value form Σ max|∂F/∂xᵢ|·rᵢ, rᵢ ≥ the largest |xᵢ − cᵢ| in the box.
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
    return holds & (~usable | ((mv_lo <= 0.0) & (mv_hi >= 0.0)))


def _cull(formula, lattice, max_leaves):
    """The leaves (L, 3) of the finest level that may hold a zero of F.

    Levels 0 … depth − 1 are culled by enclosures; the leaves are all children of the cells
    kept at depth − 1 (the signs at their corners, not another enclosure, decide where the mesh
    goes, so a last round of enclosures would only save point evaluations, at many times their
    cost). With depth 0 the root cells themselves are culled.
    """
    grid = np.stack(np.meshgrid(*(np.arange(n) for n in lattice.root), indexing="ij"), axis=-1)
    cells = grid.reshape(-1, 3)
    for level in range(max(lattice.depth, 1)):
        cells = cells[_enclosure_holds_zero(formula, lattice, cells, level)]
        if lattice.depth == 0:
            break
        if cells.shape[0] * 8 > max_leaves:
            raise ValueError(
                f"tolerance is too small for this formula surface: its octree would keep more "
                f"than {max_leaves} leaves (OCTREE_MAX_LEAVES)"
            )
        cells = ((cells[:, None, :] << 1) + _CORNERS[None, :, :]).reshape(-1, 3)
    return cells


# -- point evaluations ----------------------------------------------------------------------------
def _values(formula, points):
    with np.errstate(all="ignore"):
        return formula.values(points[:, 0], points[:, 1], points[:, 2])


def _gradient(formula, points):
    with np.errstate(all="ignore"):
        return formula.gradient(points[:, 0], points[:, 1], points[:, 2])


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
    return (
        ((below < 0.0) & (above > 0.0))
        | ((below > 0.0) & (above < 0.0))
        | (_values(formula, points) == 0.0)
    )


def _brackets_ball(formula, points, delta):
    """(M,) bool: whether F takes both signs (or is 0) among p and p + δ·d.

    Here d runs over the 26 unit directions of ``_BALL``.

    All probes lie in the ball of radius δ about p, which is convex: F, continuous on the
    segment joining two probes of opposite sign, vanishes on it, so a zero of F lies within δ of
    p. Unlike ``_brackets`` this also certifies a point on a crease or at a corner of a CSG
    solid, where F = max(F_a, F_b) keeps one sign along either operand's gradient through the
    point but is negative along the mean of the two outward normals. ``delta`` (M,) δ.
    """
    count = points.shape[0]
    probes = points[:, None, :] + delta[:, None, None] * _BALL[None, :, :]
    value = np.concatenate(
        [
            _values(formula, points)[:, None],
            _values(formula, probes.reshape(-1, 3)).reshape(count, -1),
        ],
        axis=1,
    )
    return ((value < 0.0).any(axis=1) & (value > 0.0).any(axis=1)) | (value == 0.0).any(axis=1)


def _unit(vectors):
    length = np.linalg.norm(vectors, axis=1)
    with np.errstate(all="ignore"):
        unit = vectors / length[:, None]
    good = np.isfinite(unit).all(axis=1) & (length > 0.0)
    return unit, good


def _newton(formula, points, free, steps, lo, hi, reach=None, settled=0.0):
    """Newton foot-point steps p ← p − F·g/|g|², g = ∇F on the ``free`` axes (0 on the others).

    A point on a wall of the box keeps that coordinate (``free`` False there), so it moves
    within the wall to the wall's curve of the surface. Steps are clipped to the box; where a
    step is not finite or would take the point farther than ``reach`` (M,) from where it began,
    the point stops; a point also stops once its step is at most ``settled`` or at the
    rounding level of its coordinates. Returns the points (M, 3), the path length (M,), the
    last step's length (M,) and whether every step was taken (M,).
    """
    start = points.copy()
    points = points.copy()
    path = np.zeros(points.shape[0])
    last = np.zeros(points.shape[0])
    ok = np.ones(points.shape[0], dtype=bool)
    active = np.arange(points.shape[0])
    for _ in range(steps):
        if active.size == 0:
            break
        value, gradient = _gradient(formula, points[active])
        gradient = np.where(free[active], gradient, 0.0)
        squared = np.einsum("ij,ij->i", gradient, gradient)
        with np.errstate(all="ignore"):
            # No free direction (a point pinned at a box corner) or a flat F: no step.
            ratio = np.where(squared > 0.0, value / squared, 0.0)
            moved = np.clip(points[active] - ratio[:, None] * gradient, lo, hi)
        length = np.linalg.norm(moved - points[active], axis=1)
        good = np.isfinite(moved).all(axis=1)
        if reach is not None:
            good &= np.linalg.norm(moved - start[active], axis=1) <= reach[active]
        ok[active[~good]] = False
        taken = active[good]
        points[taken] = moved[good]
        path[taken] += length[good]
        last[taken] = length[good]
        # Stop points whose step reached the rounding level of their coordinates.
        still = length[good] > np.maximum(
            4.0 * np.spacing(np.abs(moved[good]).max(axis=1)), settled
        )
        active = taken[still]
    return points, path, last, ok


def _free_axes(points, lo, hi):
    """(M, 3) bool: the axes on which a point is not on a wall of the box."""
    return (points > lo) & (points < hi)


def _witnesses(formula, lattice, cells, negative, scale=1):
    """(M,) bool: whether a point of the opposite sign to the corners is found in each cell.

    From the cell's centre, Newton steps toward F = 0, then probes past the foot along
    ∓∇F at distances h·2^−k (h the cell's diagonal), k < ``OCTREE_WITNESS_PROBES``; cells are
    ``scale`` leaves wide;
    a probe inside the cell with the opposite sign is a witness (a heuristic search: a cell
    without one may still hold a piece, and is counted in ``hidden``).
    """
    box_lo = lattice.coordinates(cells * scale)
    box_hi = lattice.coordinates((cells + 1) * scale)
    centre = 0.5 * (box_lo + box_hi)
    diagonal = np.linalg.norm(box_hi - box_lo, axis=1)
    free = np.ones(centre.shape, dtype=bool)
    foot, _, _, _ = _newton(
        formula,
        centre,
        free,
        OCTREE_NEWTON_STEPS,
        lattice.lo - diagonal.max(),
        lattice.hi + diagonal.max(),
        diagonal,
    )
    _, gradient = _gradient(formula, foot)
    direction, regular = _unit(gradient)
    # Toward the other sign: F decreases along −∇F (from positive corners), rises along +∇F.
    direction = np.where(negative[:, None], direction, -direction)
    found = np.zeros(cells.shape[0], dtype=bool)
    for k in range(OCTREE_WITNESS_PROBES):
        probe = foot + (diagonal * 2.0**-k)[:, None] * direction
        inside = ((probe >= box_lo) & (probe <= box_hi)).all(axis=1)
        value = _values(formula, probe)
        found |= regular & inside & np.where(negative, value > 0.0, value < 0.0)
    return found


def _sharp_starts(
    formula, lattice, cell_box, vertex_of, crossing, real, p0, p1, f0, mean, eligible
):
    """Starting points of the vertices at sharp features: the minimisers of their QEFs.

    Each vertex's component has edge crossings pᵢ with exact unit normals nᵢ = ∇F/|∇F| (at a
    crossing on one smooth piece of a CSG formula the gradient is that of the active operand).
    The quadratic error Σ (nᵢ·(x − pᵢ))² (Ju, Losasso, Schaefer and Warren, "Dual contouring
    of Hermite data", SIGGRAPH 2002) is minimised about the mass point m (the mean of the
    crossings): x = m + A⁺ Σ nᵢ nᵢ·(pᵢ − m), A = Σ nᵢ nᵢᵀ, with the pseudo-inverse's singular
    values below ``OCTREE_QEF_TRUNCATION`` of the largest dropped (Lindstrom 2000;
    Schaefer and Warren's "dual contouring: the secret sauce"), so that along a crease the
    vertex stays at m's place on it and on a smooth piece the QEF says nothing new. Where A
    has rank 2 (a crease) or 3 (a corner), the crossings are first bisected onto F = 0 and
    their normals taken there; the minimiser is kept if it lies within ``OCTREE_QEF_CELL_MARGIN``
    leaf spacings of the cell (else the rank-2 minimiser, else nothing: the feature is a
    neighbour's).

    Parameters
    ----------
    cell_box : (2, V, 3) float
        Each vertex's cell box (lower and upper corners).
    vertex_of : (E,) int
        The vertex of each crossing row.
    crossing, p0, p1 : (E, 3) float
        Linear-interpolation crossings and the lattice edges' ends; ``f0`` (E,) F at p0.
    real : (E,) bool
        Rows with a true sign change of F (not set by a witness).
    mean : (V, 3) float
        The mass points.
    eligible : (V,) bool
        Vertices that may move (not pinned to a wall, no witnessed edge).

    Returns
    -------
    start : (V, 3) float
        ``mean`` with the sharp vertices' minimisers in place.
    sharp : (V,) bool
    """
    vertex_count = mean.shape[0]
    start, sharp = mean.copy(), np.zeros(vertex_count, dtype=bool)
    # Step a: the rank of the normals at the interpolated crossings picks the candidates.
    rows = np.flatnonzero(real & eligible[vertex_of])
    if rows.size == 0:
        return start, sharp
    matrix, _ = _normal_matrix(formula, vertex_of[rows], crossing[rows], vertex_count)
    spread = np.linalg.eigvalsh(matrix)  # ascending, (V, 3)
    squared = OCTREE_QEF_TRUNCATION**2
    candidate = eligible & (spread[:, 1] > squared * spread[:, 2])
    if not candidate.any():
        return start, sharp
    # Step b: Hermite data of the candidates: crossings bisected onto F = 0, normals there.
    rows = rows[candidate[vertex_of[rows]]]
    matrix, members, mass, moment = _hermite_data(
        formula, vertex_of[rows], p0[rows], p1[rows], f0[rows], vertex_count
    )
    # Step c: the truncated pseudo-inverse, full rank and rank 2, about the mass point.
    ids = np.flatnonzero(candidate)
    full, two, keep = _qef_minimisers(matrix[ids], moment[ids], mass[ids], squared)
    margin = OCTREE_QEF_CELL_MARGIN * lattice.spacing
    box_lo, box_hi = cell_box[0][ids] - margin, cell_box[1][ids] + margin
    ranked = keep[:, 1] & (members[ids] >= 2)
    chosen = _nearby_minimiser(full, two, keep, ranked, mass[ids], box_lo, box_hi)
    # Step d: from there (or from the mass point, where the bisected crossings all lie on one
    # piece: the feature passes by the cell at a distance, seen only by the interpolated
    # crossings), local QEFs move the point onto the crease (``_crease_points``); it is a
    # sharp vertex where the closest probes still see two or three pieces.
    radius = np.full(ids.size, 0.5 * float(np.linalg.norm(lattice.spacing)))
    chosen, rank = _crease_points(formula, chosen, radius, box_lo, box_hi)
    found = rank >= 2
    start[ids[found]] = chosen[found]
    sharp[ids[found]] = True
    return start, sharp


def _nearby_minimiser(full, two, keep, ranked, mass, box_lo, box_hi):
    """Each vertex's start (M, 3): the full-rank minimiser if near its cell, else the rank-2 one.

    A minimiser is near when finite and inside the cell box widened by the margin
    (``box_lo``, ``box_hi``, (M, 3)). Only ``ranked`` (M,) vertices take one (the caller's
    test: the middle eigenvalue kept, two crossings or more), the rank-2 one where the largest
    eigenvalue is kept too (``keep`` (M, 3), ascending); the others stay at their ``mass``
    points.
    """

    def near(point):
        return np.isfinite(point).all(axis=1) & ((point >= box_lo) & (point <= box_hi)).all(axis=1)

    use_full = ranked & near(full)
    use_two = ranked & ~use_full & keep[:, 2] & near(two)
    return np.where(use_full[:, None], full, np.where(use_two[:, None], two, mass))


def _normal_matrix(formula, owner, points, vertex_count):
    """Σ nᵢ nᵢᵀ per vertex, (V, 3, 3), of the unit normals (E, 3) at ``points`` (E, 3).

    ``owner`` (E,) is the vertex of each point; a point where ∇F vanishes adds nothing.
    Returns the matrices and the normals (zero where ∇F vanishes).
    """
    _, gradient = _gradient(formula, points)
    normal, regular = _unit(gradient)
    normal = np.where(regular[:, None], normal, 0.0)
    outer = normal[:, :, None] * normal[:, None, :]
    matrix = np.zeros((vertex_count, 3, 3))
    np.add.at(matrix, owner, outer)
    return matrix, normal


def _hermite_data(formula, owner, p0, p1, f0, vertex_count):
    """The QEF of each vertex from its crossings bisected onto F = 0 and the normals there.

    Parameters
    ----------
    owner : (E,) int
        The vertex of each crossing.
    p0, p1 : (E, 3) float
        The crossing lattice edges' ends; ``f0`` (E,) F at p0.

    Returns
    -------
    matrix : (V, 3, 3) float
        A = Σ nᵢ nᵢᵀ.
    members : (V,) float
        Crossings per vertex.
    mass : (V, 3) float
        The mass points m, the means of the bisected crossings pᵢ.
    moment : (V, 3) float
        Σ nᵢ nᵢ·(pᵢ − m).
    """
    points = _bisect(formula, p0, p1, f0)
    matrix, normal = _normal_matrix(formula, owner, points, vertex_count)
    members = np.bincount(owner, minlength=vertex_count).astype(np.float64)
    mass = (
        np.stack([np.bincount(owner, points[:, k], vertex_count) for k in range(3)], axis=1)
        / np.maximum(members, 1.0)[:, None]
    )
    offset = np.einsum("ij,ij->i", normal, points - mass[owner])
    moment = np.zeros((vertex_count, 3))
    np.add.at(moment, owner, normal * offset[:, None])
    return matrix, members, mass, moment


def _qef_minimisers(matrix, moment, mass, squared):
    """The QEF minimisers x = m + A⁺ r about the mass points, full rank and rank 2.

    The pseudo-inverse of each (M, 3, 3) ``matrix`` drops the eigenvalues below ``squared``
    times the largest; ``moment`` r and ``mass`` m are (M, 3).

    Returns
    -------
    full, two : (M, 3) float
        The minimisers with every kept eigenvalue, and with the two largest only.
    keep : (M, 3) bool
        The kept eigenvalues, ascending.
    """
    value, vector = np.linalg.eigh(matrix)  # ascending
    keep = value > squared * value[:, 2:3]
    projected = np.einsum("mji,mj->mi", vector, moment)  # Qᵀ r
    with np.errstate(all="ignore"):
        scaled = np.where(keep, projected / np.where(keep, value, 1.0), 0.0)
    full = mass + np.einsum("mij,mj->mi", vector, scaled)
    two = mass + np.einsum("mij,mj->mi", vector[:, :, 1:], scaled[:, 1:])
    return full, two, keep


def _qef_step(normal, level, weight, points):
    """One truncated-pseudo-inverse QEF step about ``points`` (M, 3).

    The minimiser of Σ wᵢ (nᵢ·x − cᵢ)² nearest to each point, singular values of the normals below
    ``OCTREE_QEF_TRUNCATION`` of the largest dropped. ``normal`` (M, K, 3) unit, ``level``
    (M, K) cᵢ, ``weight`` (M, K). Returns the minimisers (M, 3) and the kept rank (M,).
    """
    weighted = normal * weight[..., None]
    matrix = np.einsum("mki,mkj->mij", weighted, normal)
    residual = level - np.einsum("mki,mi->mk", normal, points)
    moment = np.einsum("mki,mk->mi", weighted, residual)
    value, vector = np.linalg.eigh(matrix)  # ascending
    keep = value > OCTREE_QEF_TRUNCATION**2 * value[:, 2:3]
    projected = np.einsum("mji,mj->mi", vector, moment)
    with np.errstate(all="ignore"):
        scaled = np.where(keep, projected / np.where(keep, value, 1.0), 0.0)
    return points + np.einsum("mij,mj->mi", vector, scaled), keep.sum(axis=1)


def _crease_points(formula, points, radius, box_lo, box_hi):
    """Points (M, 3) near a crease or corner moved onto it by local QEFs.

    The Hermite crossings of a cell see the crease's pieces up to a leaf away, where their
    curvature bends the tangent planes off the crease by O(h²κ). Here each point takes
    Newton planes F(q) + ∇F(q)·(x − q) = 0 of the operand active at each of 26 probes q at
    distance ε around it (the ``_BALL`` directions; a probe whose plane lies farther than 2ε
    from it is ignored), solves their QEF about itself (``_qef_step``) and halves ε, from
    ``radius`` (M,) for ``OCTREE_NEWTON_STEPS`` rounds: the planes' own error shrinks as ε².
    A point that would leave its box (``box_lo``, ``box_hi`` (M, 3)) stops. Returns the
    points (M, 3) and the rank of their last QEF (M,): 2 or 3 where the last probes, closest
    to the point, still saw a crease or a corner.
    """
    points = points.copy()
    rank = np.zeros(points.shape[0], dtype=np.int64)
    for k in range(OCTREE_NEWTON_STEPS):
        step = (radius * 2.0**-k)[:, None, None]
        probe = points[:, None, :] + step * _BALL[None, :, :]
        value, gradient = _gradient(formula, probe.reshape(-1, 3))
        value = value.reshape(probe.shape[:2])
        normal, regular = _unit(gradient)
        normal, regular = normal.reshape(probe.shape), regular.reshape(probe.shape[:2])
        with np.errstate(all="ignore"):
            height = value / np.linalg.norm(gradient, axis=1).reshape(value.shape)
            level = np.einsum("mki,mki->mk", normal, probe) - height
        usable = regular & np.isfinite(level) & (np.abs(height) <= 2.0 * step[..., 0])
        normal = np.where(usable[..., None], normal, 0.0)
        level = np.where(usable, level, 0.0)
        moved, rank = _qef_step(normal, level, usable.astype(np.float64), points)
        good = np.isfinite(moved).all(axis=1) & ((moved >= box_lo) & (moved <= box_hi)).all(axis=1)
        points[good] = moved[good]
    return points, rank


def _dual_cells(lattice, leaves):
    """The kept leaves plus the ghost cells just outside the box next to them, sorted by id.

    A lattice edge on a wall of the box has ghost cells among the four around it; their mesh
    vertices are pinned to the wall, so the mesh reaches the box's faces.
    """
    cells = leaves
    wall = ((leaves == 0) | (leaves == lattice.cells - 1)).any(axis=1)
    if wall.any():
        near = (leaves[wall][:, None, :] + _NEIGHBOURS[None, :, :]).reshape(-1, 3)
        ghost = ((near < 0) | (near >= lattice.cells)).any(axis=1)
        cells = np.concatenate([leaves, near[ghost]])
    ids, first = np.unique(lattice.node_id(cells), return_index=True)
    return cells[first], ids


class _DualCells:
    """The dual cells of the kept leaves with the signs of F at their corners.

    Attributes
    ----------
    cells : (C, 3) int
        Lattice indices of the kept leaves and their ghost cells (``_dual_cells``), by id.
    ids : (C,) int
        Their lattice node ids, ascending.
    nodes : (P,) int
        The distinct lattice nodes at their corners, ascending.
    inverse : (C·8,) int
        Index into ``nodes`` of each corner, cell by cell.
    corner_node : (C, 8) int
        ``inverse`` by cell.
    values : (C, 8) float
        F at each cell's corners.
    valid : (C,) bool
        Cells with no corner where F is NaN.
    in_box : (C,) bool
        Cells inside the box (not ghosts).
    node_negative : (P,) bool
        Whether F < 0 at each node (or the sign a witness forced on it).
    negative : (C, 8) bool
        ``node_negative`` at each cell's corners.
    code : (C,) int
        The 8-bit sign code of each cell (bit k: corner k negative); 0 for an invalid cell.
    """

    def __init__(self, formula, lattice, leaves):
        self.cells, self.ids = _dual_cells(lattice, leaves)
        corner_index = (self.cells[:, None, :] + _CORNERS[None, :, :]).reshape(-1, 3)
        corner_id = lattice.node_id(corner_index)
        self.nodes, first, self.inverse = np.unique(
            corner_id, return_index=True, return_inverse=True
        )
        self.values = _values(formula, lattice.coordinates(corner_index[first]))[
            self.inverse
        ].reshape(-1, 8)
        self.valid = ~np.isnan(self.values).any(axis=1)
        node_negative = np.zeros(self.nodes.shape[0], dtype=bool)
        node_negative[self.inverse] = (self.values < 0.0).reshape(-1)
        self.corner_node = self.inverse.reshape(-1, 8)
        self.set_signs(node_negative)
        self.in_box = ((self.cells >= 0) & (self.cells < lattice.cells)).all(axis=1)

    def set_signs(self, node_negative):
        """Take ``node_negative`` (P,) bool as the nodes' signs; recompute corners and codes."""
        self.node_negative = node_negative
        self.negative = node_negative[self.corner_node]
        self.code = np.where(self.valid, (self.negative * (1 << np.arange(8))).sum(axis=1), 0)

    def changing(self):
        """(C,) bool: valid cells whose corners show a sign change."""
        return self.valid & ~((self.code == 0) | (self.code == 255))


def _culled_parents(lattice, dual):
    """The cells kept by the culling (the leaves' parents) and which of them hide the surface.

    Returns
    -------
    uniform : (C,) bool
        Valid leaves inside the box whose corners all share one sign.
    parents : (Q,) int
        Node ids of the leaves' parents, ascending.
    parent_of : (C_in,) int
        Index into ``parents`` of each leaf inside the box.
    changing : (Q,) bool
        Parents with at least one leaf showing a sign change.
    """
    code, in_box = dual.code, dual.in_box
    uniform = in_box & dual.valid & ((code == 0) | (code == 255))
    parents, parent_of = np.unique(lattice.node_id(dual.cells[in_box] >> 1), return_inverse=True)
    changing = np.zeros(parents.size, dtype=bool)
    changing[parent_of[~uniform[in_box]]] = True
    return uniform, parents, parent_of, changing


def _thin_shell_band(formula, lattice, leaves, dual, uniform, parents, parent_of, changing):
    """Step 0: the leaves and forced signs that mesh a piece thinner than the lattice, or None.

    A piece thinner than the lattice (a thin shell) may lie inside leaves whose corners all
    have one sign s: where a point of sign −s is found in the leaf (``_witnesses``) and no
    corner of it belongs to a cell with a sign change (the piece is apart from the resolved
    surface), its corners take the sign −s, so the piece is meshed as the boundary of the band
    of such leaves, whose vertices Newton then moves onto F = 0.

    Returns
    -------
    None, or (grown, (forced_nodes, labels)): the leaves to mesh again, (L, 3) int, and the
    node ids (K,) with their forced signs (K,) bool (True: negative).
    """
    cells, code, in_box = dual.cells, dual.code, dual.in_box
    # One search per culled cell above the leaves whose leaves all share one sign.
    hidden_parent = np.flatnonzero(~changing)
    member = np.zeros(cells.shape[0], dtype=bool)
    member[np.flatnonzero(in_box)] = ~changing[parent_of]
    parent_cells = np.zeros((parents.size, 3), dtype=np.int64)
    parent_cells[parent_of] = cells[in_box] >> 1
    parent_negative = np.zeros(parents.size, dtype=bool)
    parent_negative[parent_of] = code[in_box] == 255
    found = np.zeros(parents.size, dtype=bool)
    scale = 2 if lattice.depth > 0 else 1
    if hidden_parent.size:
        found[hidden_parent] = _witnesses(
            formula, lattice, parent_cells[hidden_parent], parent_negative[hidden_parent], scale
        )
    # Then one per leaf of the parents where one was found: the band is the leaves'.
    candidate = np.zeros(cells.shape[0], dtype=bool)
    candidate[np.flatnonzero(in_box)] = found[parent_of]
    candidate = np.flatnonzero(candidate & member & uniform)
    witness = np.zeros(cells.shape[0], dtype=bool)
    if candidate.size:
        witness[candidate] = _witnesses(formula, lattice, cells[candidate], code[candidate] == 255)
    near_surface = np.zeros(dual.nodes.shape[0], dtype=bool)
    near_surface[dual.corner_node[dual.changing()]] = True
    flip = witness & ~near_surface[dual.corner_node].any(axis=1)
    if not flip.any():
        return None
    # Mesh again with the band's neighbours among the leaves (the band's boundary lies on their
    # faces), the witnessed corners' signs forced.
    flipped = cells[flip]
    near = (flipped[:, None, :] + _NEIGHBOURS[None, :, :]).reshape(-1, 3)
    near = near[((near >= 0) & (near < lattice.cells)).all(axis=1)]
    grown = np.unique(np.concatenate([leaves, near]), axis=0)
    forced_nodes, first_at = np.unique(
        dual.nodes[dual.corner_node[flip]].reshape(-1), return_index=True
    )
    labels = np.repeat(code[flip] == 0, 8)[first_at]
    return grown, (forced_nodes, labels)


class _VertexStarts:
    """Step 1: one vertex per (cell, component), first at the mean of its edge crossings.

    With ``sharp`` (step 1b), vertices at creases and corners start at their QEF minimisers
    (``_sharp_starts``) instead.

    Attributes
    ----------
    first : (C + 1,) int
        Index of each cell's first vertex (vertices are numbered cell by cell).
    count : int
        V, the number of vertices.
    vertex_of : (X,) int
        The vertex of each (cell, crossing edge) pair.
    f0, f1 : (X,) float
        F at the lower and upper end of each pair's edge.
    p0, p1 : (X, 3) float
        The edge's ends.
    free : (V, 3) bool
        The axes along which a vertex may move (a ghost cell's vertex is pinned to its wall).
    crease : (V,) bool
        Vertices placed at sharp features.
    points : (V, 3) float
        The start points, clipped to the box.
    """

    def __init__(self, formula, lattice, dual, lo, hi, sharp):
        cells, code, values, negative = dual.cells, dual.code, dual.values, dual.negative
        component = _COMPONENT[code]  # (C, 12)
        self.first = np.zeros(cells.shape[0] + 1, dtype=np.int64)
        np.cumsum(_COMPONENT_COUNT[code], out=self.first[1:])
        vertex_count = self.count = int(self.first[-1])
        cell_of, edge_of = np.nonzero(component >= 0)
        vertex_of = self.vertex_of = self.first[cell_of] + component[cell_of, edge_of]
        f0 = self.f0 = values[cell_of, _EDGE_LOWER[edge_of]]
        f1 = self.f1 = values[cell_of, _EDGE_UPPER[edge_of]]
        with np.errstate(all="ignore"):
            t = np.clip(f0 / (f0 - f1), 0.0, 1.0)
        # An edge whose signs were set by a witness (step 0) starts at its middle.
        real = (
            ((f0 < 0.0) == negative[cell_of, _EDGE_LOWER[edge_of]])
            & ((f1 < 0.0) == negative[cell_of, _EDGE_UPPER[edge_of]])
            & np.isfinite(t)
        )
        t = np.where(real, t, 0.5)
        p0 = self.p0 = lattice.coordinates(cells[cell_of] + _CORNERS[_EDGE_LOWER[edge_of]])
        p1 = self.p1 = lattice.coordinates(cells[cell_of] + _CORNERS[_EDGE_UPPER[edge_of]])
        crossing = p0 + t[:, None] * (p1 - p0)
        members = np.bincount(vertex_of, minlength=vertex_count).astype(np.float64)
        mean = (
            np.stack(
                [np.bincount(vertex_of, crossing[:, k], vertex_count) for k in range(3)], axis=1
            )
            / np.maximum(members, 1.0)[:, None]
        )
        vertex_cell = np.repeat(np.arange(cells.shape[0]), _COMPONENT_COUNT[code])
        # Vertices of ghost cells are pinned to the walls they lie beyond.
        outside = (cells[vertex_cell] < 0) | (cells[vertex_cell] >= lattice.cells)
        self.free = ~outside
        self.crease = np.zeros(vertex_count, dtype=bool)
        if sharp:
            # Step 1b: vertices at creases and corners start at their QEF minimisers.
            witnessed = np.zeros(vertex_count, dtype=bool)
            witnessed[vertex_of[~real]] = True
            cell_box = (
                lattice.coordinates(cells[vertex_cell]),
                lattice.coordinates(cells[vertex_cell] + 1),
            )
            mean, self.crease = _sharp_starts(
                formula,
                lattice,
                cell_box,
                vertex_of,
                crossing,
                real,
                p0,
                p1,
                f0,
                mean,
                self.free.all(axis=1) & ~witnessed,
            )
        self.points = np.clip(mean, lo, hi)


def _place_vertices(formula, lattice, lo, hi, starts):
    """Step 2: the vertices (V, 3) moved onto F = 0, and ∇F there (V, 3).

    Newton onto F = 0, certified by a sign change within OCTREE_VERTEX_CERTIFY·size; else the
    root on one of the vertex's lattice edges, by bisection.
    """
    vertex_count, free, crease = starts.count, starts.free, starts.crease
    f0, f1, p0, p1 = starts.f0, starts.f1, starts.p0, starts.p1
    size = 0.5 * float(np.max(hi - lo))
    reach = np.full(vertex_count, OCTREE_MAX_MOVE * float(np.linalg.norm(lattice.spacing)))
    vertices, _, _, ok = _newton(formula, starts.points, free, OCTREE_NEWTON_STEPS, lo, hi, reach)
    value, gradient = _gradient(formula, vertices)
    direction, regular = _unit(np.where(free, gradient, 0.0))
    whole, whole_regular = _unit(gradient)
    direction = np.where(regular[:, None], direction, whole)
    good = ok & (regular | whole_regular)
    if good.any():
        good[good] = _brackets(
            formula,
            vertices[good],
            direction[good],
            np.full(int(good.sum()), OCTREE_VERTEX_CERTIFY * size),
        )
    # A vertex on a crease or corner keeps one sign along the gradient through it: certify it
    # in the ball about it instead.
    again = np.flatnonzero(crease & ok & ~good)
    if again.size:
        good[again] = _brackets_ball(
            formula, vertices[again], np.full(again.size, OCTREE_VERTEX_CERTIFY * size)
        )
    if not good.all():
        edge_pick = np.full(vertex_count, -1, dtype=np.int64)
        edge_pick[starts.vertex_of] = np.arange(starts.vertex_of.size)  # any one crossing
        bad = np.flatnonzero(~good)
        pick = edge_pick[bad]
        real = (f0[pick] < 0.0) != (f1[pick] < 0.0)  # not an edge set by a witness
        root = _bisect(formula, p0[pick[real]], p1[pick[real]], f0[pick[real]])
        vertices[bad[real]] = np.clip(root, lo, hi)
        # A vertex of a witnessed band (no real crossing on its edges): the nearest root on
        # lines along ∇F and the axes from its start, within two leaf diagonals.
        if (~real).any():
            vertices[bad[~real]] = _project_new(
                formula, starts.points[bad[~real]], 2.0 * reach[bad[~real]], lo, hi, size
            )
        gradient[bad] = _gradient(formula, vertices[bad])[1]
    return vertices, gradient


def _edge_quads(lattice, dual, first):
    """Step 3: a quad (Q, 4) per crossing lattice edge of the kept leaves, wound outward.

    All such edges lie inside the box; NaN at an end means no crossing. ``first`` (C + 1,) is
    each cell's first vertex (``_VertexStarts.first``).
    """
    nodes, code, valid = dual.nodes, dual.code, dual.valid
    offsets = lattice.node_id(_CORNERS[_EDGE_LOWER]) - lattice.node_id(_CORNERS[:1])
    # Only leaves with a sign change at their corners hold crossing edges.
    crossing_leaves = dual.cells[dual.in_box & dual.changing()]
    edge_keys = np.unique(
        (lattice.node_id(crossing_leaves)[:, None] + offsets[None, :]) * 3 + _EDGES[None, :, 1]
    )
    edge_lower, axis = edge_keys // 3, edge_keys % 3
    lower_at = np.searchsorted(nodes, edge_lower)
    step = lattice.node_id(np.eye(3, dtype=np.int64)) - lattice.node_id(
        np.zeros((1, 3), dtype=np.int64)
    )
    upper_at = np.searchsorted(nodes, edge_lower + step[axis])
    flat_values = np.empty(nodes.shape[0])
    flat_values[dual.inverse] = dual.values.reshape(-1)
    fa, fb = flat_values[lower_at], flat_values[upper_at]
    na, nb = dual.node_negative[lower_at], dual.node_negative[upper_at]
    cut = ~np.isnan(fa) & ~np.isnan(fb) & (na != nb)
    edge_lower, axis, rising = edge_lower[cut], axis[cut], na[cut]
    b_step = step[(axis + 1) % 3]
    c_step = step[(axis + 2) % 3]
    quads = np.empty((edge_lower.size, 4), dtype=np.int64)
    present = np.ones(edge_lower.size, dtype=bool)
    cell_ids = dual.ids
    for k, (ob, oc) in enumerate(_AROUND):
        cell_id = edge_lower - ob * b_step - oc * c_step
        at = np.minimum(np.searchsorted(cell_ids, cell_id), cell_ids.size - 1)
        found = cell_ids[at] == cell_id
        comp = _COMPONENT[code[at], _AROUND_EDGE[axis, k]]
        present &= found & valid[at] & (comp >= 0)
        quads[:, k] = first[at] + np.maximum(comp, 0)
    quads = quads[present]
    return np.where(rising[present][:, None], quads, quads[:, ::-1])


def _quad_mesh(formula, lo, hi, vertices, gradient, quads, crease):
    """The PolyMesh of the quads, with the crease flags (V′,) of the vertices it keeps.

    Vertex normals are the unit ∇F, or where it vanishes or is undefined the area-weighted
    normal of the vertex's quads; vertices no quad uses are dropped and the rest renumbered;
    quads that fold at a crease are split (``_split_across_creases``).
    """
    normals, regular = _unit(gradient)
    if not regular.all():
        # Where ∇F vanishes or is undefined (a node, a cusp, a jump) the vertex takes the
        # area-weighted normal of its quads, which wind outward.
        corners = vertices[quads]
        face_normal = np.cross(corners[:, 2] - corners[:, 0], corners[:, 3] - corners[:, 1])
        accumulated = np.zeros_like(vertices)
        for k in range(4):
            np.add.at(accumulated, quads[:, k], face_normal)
        fallback, fallback_good = _unit(accumulated)
        normals = np.where(regular[:, None], normals, fallback)
        normals[~regular & ~fallback_good] = (0.0, 0.0, 1.0)
    # Drop vertices no quad uses (components whose quads were left out) and renumber.
    used = np.zeros(vertices.shape[0], dtype=bool)
    used[quads] = True
    renumber = np.cumsum(used) - 1
    vertices, normals, crease = vertices[used], normals[used], crease[used]
    faces = _split_across_creases(renumber[quads], crease)
    mask = faces >= 0
    corner_verts = faces[mask]
    corner_normals = _corner_normals(formula, vertices, faces, normals, crease)[mask]
    uv = (vertices[:, :2] - lo[:2]) / (hi - lo)[:2]
    mesh = PolyMesh(
        vertices=vertices,
        face_sizes=mask.sum(axis=1).astype(np.int64),
        corner_verts=corner_verts,
        corner_normals=corner_normals,
        corner_uvs=uv[corner_verts],
        face_parts=np.zeros(faces.shape[0], dtype=np.int64),
    )
    return mesh, crease


def _polygonise(surface, lattice, leaves, forced=None, sharp=True):
    """The quad mesh of the zero set over the kept leaves (manifold dual contouring).

    One vertex per surface component of each cell (``_component_table``), one quad per lattice
    edge with a sign change inside the box, joining the vertices of the four cells around it:
    a face-adjacent pair of cells pairs a lattice face's crossing edges alike, so every mesh
    edge off the box's walls lies on exactly two quads. Quads wind counter-clockwise about the
    edge's direction from F < 0 to F ≥ 0, so their normals point outward. A cell with a corner
    where F is NaN has no vertex and the quads around it are left out.

    With ``sharp``, vertices at creases and corners start at their QEF minimisers
    (``_sharp_starts``) instead of the mean of their crossings, and their corners take the
    normal of their own face's operand (``_corner_normals``).

    Returns
    -------
    PolyMesh, the number of kept leaves whose corners show no sign change, and (V,) bool: the
    mesh's vertices placed at sharp features.
    """
    formula = surface.formula
    lo, hi = surface.lo, surface.hi
    dual = _DualCells(formula, lattice, leaves)
    uniform, parents, parent_of, changing = _culled_parents(lattice, dual)
    hidden = int((~changing).sum())
    # Step 0: a piece thinner than the lattice, witnessed inside leaves of one sign.
    if forced is not None:
        node_negative = dual.node_negative
        node_negative[np.searchsorted(dual.nodes, forced[0])] = forced[1]
        dual.set_signs(node_negative)
    elif uniform.any():
        band = _thin_shell_band(
            formula, lattice, leaves, dual, uniform, parents, parent_of, changing
        )
        if band is not None:
            mesh, _, crease = _polygonise(surface, lattice, band[0], band[1], sharp)
            return mesh, hidden, crease
    starts = _VertexStarts(formula, lattice, dual, lo, hi, sharp)  # steps 1 and 1b
    vertices, gradient = _place_vertices(formula, lattice, lo, hi, starts)  # step 2
    quads = _edge_quads(lattice, dual, starts.first)  # step 3
    mesh, crease = _quad_mesh(formula, lo, hi, vertices, gradient, quads, starts.crease)
    return mesh, hidden, crease


def _split_across_creases(quads, crease):
    """(F, 4) faces: the (Q, 4) quads that fold at a crease split into two triangles.

    Each is split along a diagonal (−1 in the 4th slot of a triangle).

    A quad with crease vertices at two opposite corners only folds along that diagonal, its
    two other corners one on each side; kept whole, its other diagonal (and Blender's choice of
    triangulation) would cut across the crease. A quad with three crease vertices (the crease
    runs diagonally through the lattice) is split along the diagonal from its fourth corner:
    the other diagonal would leave a sliver of three crease points whose facing flips with the
    crease's curvature. The split edge is the quad's own diagonal, so the mesh stays watertight.
    """
    mark = crease[quads]
    count = mark.sum(axis=1)
    # The corner k (0 or 1) from which the diagonal k — k + 2 is cut.
    along = [(count == 2) & mark[:, d] & mark[:, d + 2] for d in (0, 1)]
    lone = np.argmin(mark, axis=1)  # the one corner off the crease
    along = [along[d] | ((count == 3) & (lone % 2 == d)) for d in (0, 1)]
    split = along[0] | along[1]
    if not split.any():
        return quads
    # Rotate so that the diagonal runs from corner 0 to corner 2, then fan: (0, 1, 2), (0, 2, 3).
    rolled = np.where(along[1][:, None], np.roll(quads, -1, axis=1), quads)[split]
    minus = np.full(rolled.shape[0], -1)
    return np.concatenate(
        [
            quads[~split],
            np.stack([rolled[:, 0], rolled[:, 1], rolled[:, 2], minus], axis=1),
            np.stack([rolled[:, 0], rolled[:, 2], rolled[:, 3], minus], axis=1),
        ]
    )


# -- measurement --------------------------------------------------------------------------------
def foot_distance(formula, points, lo, hi, settled=0.0):
    """Certified upper bounds on the distance from (M, 3) points to the surface inside the box.

    Newton foot-point steps (``_newton``; a point on a wall moves within it) trace a path from
    each point to a foot f; where f lies in the box and F changes sign across f along the
    (wall-tangent) gradient within δ = 4·|last step| + ``OCTREE_FOOT_CONVERGED``·size
    (``_brackets``), a zero of F lies within δ of f and the path length plus δ bounds the
    distance from above. That holds also at a root of F of higher multiplicity (the heart's
    triple curve), where Newton converges only linearly. Elsewhere the bound is inf.

    Returns
    -------
    distance : (M,) float
    """
    size = 0.5 * float(np.max(hi - lo))
    free = _free_axes(points, lo, hi)
    feet, path, last, ok = _newton(
        formula, points, free, OCTREE_FOOT_STEPS, lo, hi, settled=settled
    )
    _, gradient = _gradient(formula, feet)
    direction, regular = _unit(np.where(free, gradient, 0.0))
    # A point pinned on all axes (a box corner) or at a zero of the wall-tangent gradient is
    # bracketed along the whole gradient.
    whole, whole_regular = _unit(gradient)
    direction = np.where(regular[:, None], direction, whole)
    direction[~regular & ~whole_regular] = (0.0, 0.0, 1.0)
    delta = 4.0 * last + OCTREE_FOOT_CONVERGED * size
    certified = ok & _brackets(formula, feet, direction, delta)
    # A foot on a crease or at a corner of a CSG solid changes sign along no gradient through
    # it: look in the ball of radius δ about it instead.
    again = np.flatnonzero(ok & ~certified)
    if again.size:
        certified[again] = _brackets_ball(formula, feet[again], delta[again])
    return np.where(certified, path + delta, np.inf)


def _face_samples(mesh):
    """The sample points of ``face_deviation`` and where each face finds its own.

    Returns
    -------
    faces : (F, W) int
        Corner k's vertex of face f, wrapping for faces with fewer than W corners.
    corners : (F, W, 3) float
    following : (F, W) int
        The vertex after each corner.
    edge_of : (F, W) int
        Index of each corner's edge (to the next corner) among the distinct edges.
    vertex_of : (F, W) int
        Index of each corner's vertex among the used vertices.
    centroid : (F, 3) float
    samples : (U + E + F + 2F, 3) float
        The used vertices, the edges' midpoints, the centroids and the diagonals' midpoints
        (zero for faces of fewer than 4 corners).
    """
    sizes = mesh.face_sizes
    width = int(sizes.max())
    starts = mesh.loop_starts
    local = np.arange(width)[None, :]
    # Corner k of face f, wrapping for faces with fewer than ``width`` corners.
    corner_at = starts[:, None] + local % sizes[:, None]
    faces = mesh.corner_verts[corner_at]  # (F, W)
    corners = mesh.vertices[faces]  # (F, W, 3)
    following = np.roll(faces, -1, axis=1)
    following = np.where(local == (sizes[:, None] - 1), faces[:, :1], following)
    # Unique undirected edges, measured once each.
    lower, upper = np.minimum(faces, following), np.maximum(faces, following)
    edge_key = lower * mesh.vertices.shape[0] + upper
    keys, edge_of = np.unique(edge_key, return_inverse=True)
    edge_of = edge_of.reshape(faces.shape)
    edge_points = 0.5 * (
        mesh.vertices[keys // mesh.vertices.shape[0]] + mesh.vertices[keys % mesh.vertices.shape[0]]
    )
    centroid = corners.sum(axis=1) / width
    diagonals = np.zeros((faces.shape[0], 2, 3))
    if width == 4:
        diagonals = np.stack(
            [0.5 * (corners[:, 0] + corners[:, 2]), 0.5 * (corners[:, 1] + corners[:, 3])], axis=1
        )
    used, vertex_of = np.unique(faces, return_inverse=True)
    vertex_of = vertex_of.reshape(faces.shape)
    samples = np.concatenate([mesh.vertices[used], edge_points, centroid, diagonals.reshape(-1, 3)])
    return faces, corners, following, edge_of, vertex_of, centroid, samples


def face_deviation(surface, mesh, tolerance=0.0):
    """Largest distance to the surface per face, (F,) float, from its samples.

    Samples: each vertex, each edge's midpoint, each face's centroid and, of a quad, both
    diagonals' midpoints, each bounded from above by ``foot_distance`` and by its distance to
    the nearest corner of its face (vertices lie on F = 0 to within
    ``OCTREE_VERTEX_CERTIFY``·size).
    """
    lo, hi = surface.lo, surface.hi
    size = 0.5 * float(np.max(hi - lo))
    sizes = mesh.face_sizes
    if sizes.size == 0:
        return np.zeros(0)
    faces, corners, following, edge_of, vertex_of, centroid, samples = _face_samples(mesh)
    width = faces.shape[1]
    quads = sizes == 4
    # Newton may stop once its step is far below the tolerance: the bound adds 4× that step.
    distance = foot_distance(surface.formula, samples, lo, hi, OCTREE_FOOT_SETTLED * tolerance)
    # Used vertices and distinct edges: np.unique's inverse takes every index up to its count.
    n_v, n_e, n_f = int(vertex_of.max()) + 1, int(edge_of.max()) + 1, faces.shape[0]
    d_vertex = distance[:n_v][vertex_of]  # (F, W)
    d_edge = distance[n_v : n_v + n_e][edge_of]  # (F, W)
    d_centroid = distance[n_v + n_e : n_v + n_e + n_f]
    d_diagonal = distance[n_v + n_e + n_f :].reshape(-1, 2)
    # Each sample's distance to its face's nearest corner bounds it too.
    slack = OCTREE_VERTEX_CERTIFY * size
    half_edge = 0.5 * np.linalg.norm(corners - mesh.vertices[following], axis=2)
    d_edge = np.minimum(d_edge, half_edge + slack)
    d_centroid = np.minimum(
        d_centroid, np.linalg.norm(corners - centroid[:, None, :], axis=2).min(axis=1) + slack
    )
    if width == 4:
        half_diagonal = 0.5 * np.stack(
            [
                np.linalg.norm(corners[:, 0] - corners[:, 2], axis=1),
                np.linalg.norm(corners[:, 1] - corners[:, 3], axis=1),
            ],
            axis=1,
        )
        d_diagonal = np.minimum(d_diagonal, half_diagonal + slack)
    d_diagonal = np.where(quads[:, None], d_diagonal, 0.0)
    return np.maximum.reduce(
        [d_vertex.max(axis=1), d_edge.max(axis=1), d_centroid, d_diagonal.max(axis=1)]
    )


# -- local refinement ---------------------------------------------------------------------------
def _face_arrays(mesh):
    """Faces as (F, 4) corner arrays (a triangle repeats no corner: its 4th slot is −1)."""
    sizes = mesh.face_sizes
    starts = mesh.loop_starts
    local = np.arange(4)[None, :]
    corner_at = starts[:, None] + np.minimum(local, sizes[:, None] - 1)
    faces = mesh.corner_verts[corner_at]
    return np.where(local < sizes[:, None], faces, -1)


def _line_root(formula, points, direction, reach):
    """The nearest sign change of F on the lines p ± t·n, t ≤ ``reach``, bisected to a root.

    The ladder t = reach·2^−k (k < ``OCTREE_EDGE_BISECTIONS``) on both sides brackets the
    nearest root found; bisection then halves the bracket ``OCTREE_EDGE_BISECTIONS`` times.
    Returns the roots (M, 3) and whether one was found (M,).
    """
    count = points.shape[0]
    ladder = reach[:, None] * np.exp2(-np.arange(OCTREE_EDGE_BISECTIONS))[None, :]  # (M, K)
    here = _values(formula, points) < 0.0
    best = np.full(count, np.inf)
    end = points.copy()
    for side in (1.0, -1.0):
        probe = points[:, None, :] + side * ladder[..., None] * direction[:, None, :]
        value = _values(formula, probe.reshape(-1, 3)).reshape(count, -1)
        change = ~np.isnan(value) & ((value < 0.0) != here[:, None])
        # The smallest t with a sign change (the ladder decreases along its axis).
        last = change.shape[1] - 1 - np.argmax(change[:, ::-1], axis=1)
        t = np.where(change.any(axis=1), ladder[np.arange(count), last], np.inf)
        closer = t < best
        best = np.where(closer, t, best)
        end[closer] = probe[np.arange(count), last][closer]
    found = np.isfinite(best)
    roots = points.copy()
    if found.any():
        fa = _values(formula, points[found])
        roots[found] = _bisect(formula, points[found], end[found], fa)
    return roots, found


def _project_new(formula, points, reach, lo, hi, size):
    """New vertices (M, 3) moved onto F = 0 (wall points stay on their wall).

    Newton first; where it is not certified within ``OCTREE_VERTEX_CERTIFY``·size (``_brackets``)
    — a root of higher multiplicity converges slowly — the nearest sign change along ∇F within
    ``reach`` is bisected (``_line_root``); a point with neither keeps Newton's place, and the
    measurement then judges it.
    """
    free = _free_axes(points, lo, hi)
    moved, _, _, ok = _newton(formula, points, free, OCTREE_NEWTON_STEPS, lo, hi, reach)
    moved = np.where(ok[:, None], moved, points)
    _, gradient = _gradient(formula, moved)
    direction, regular = _unit(np.where(free, gradient, 0.0))
    certified = regular & _brackets(
        formula, moved, direction, np.full(points.shape[0], OCTREE_VERTEX_CERTIFY * size)
    )
    if not certified.all():
        # Lines along ∇F, then along the free axes (on a symmetry axis of F, ∇F may run along
        # a line that never meets the surface: the heart's cusp); the nearest root wins.
        bad = np.flatnonzero(~certified)
        _, start_gradient = _gradient(formula, points[bad])
        lines = [np.where(free[bad], start_gradient, 0.0)]
        lines += [np.where(free[bad], np.eye(3)[k], 0.0) for k in range(3)]
        nearest = np.full(bad.size, np.inf)
        for line in lines:
            line, line_regular = _unit(line)
            roots, found = _line_root(formula, points[bad], line, reach[bad])
            roots = np.clip(roots, lo, hi)
            distance = np.where(
                found & line_regular, np.linalg.norm(roots - points[bad], axis=1), np.inf
            )
            closer = distance < nearest
            nearest[closer] = distance[closer]
            moved[bad[closer]] = roots[closer]
    return moved


def _vertex_normals(formula, vertices, faces):
    """Unit ∇F at the vertices, (V, 3), or the faces' normal where ∇F fails.

    Where ∇F vanishes or is undefined (a node, a cusp), the area-weighted normal of the
    vertex's faces (which wind outward).
    """
    _, gradient = _gradient(formula, vertices)
    normals, regular = _unit(gradient)
    if regular.all():
        return normals
    accumulated = np.zeros_like(vertices)
    sizes = (faces >= 0).sum(axis=1)
    for k in range(4):
        here = faces[:, k]
        following = np.where(k + 1 < sizes, faces[:, (k + 1) % 4], faces[:, 0])
        previous = faces[:, k - 1] if k > 0 else faces[np.arange(len(faces)), sizes - 1]
        has = here >= 0
        cross = np.cross(
            vertices[following[has]] - vertices[here[has]],
            vertices[previous[has]] - vertices[here[has]],
        )
        np.add.at(accumulated, here[has], cross)
    fallback, fallback_good = _unit(accumulated)
    normals = np.where(regular[:, None], normals, fallback)
    normals[~regular & ~fallback_good] = (0.0, 0.0, 1.0)
    return normals


def _probe_operands(formula, v, centroid, radius):
    """The operands' normals at crease vertices and their distances from faces' centroids.

    F's gradient g and Hessian H are taken at the 26 probes q = v + radius·``_BALL`` about
    each vertex v (M, 3), ``radius`` (M,), and carried back to v by one Taylor step
    g + H·(v − q). Each probe's operand's distance from the face's ``centroid`` c (M, 3) comes
    from its quadratic model m = F(q) + g·d + ½dᵀHd, d = c − q, as |m| / |g + Hd|, with its
    foot c − m·(g + Hd)/|g + Hd|² (see ``_corner_normals``).

    Returns
    -------
    carried : (M·26, 3) float
        The normals carried to v, not normalised.
    away : (M·26,) float
        The model distances from c.
    off : (M·26,) float
        |F| / |∇F| at each foot (how far the foot is from F = 0).
    """
    probe = (v[:, None, :] + radius[:, None, None] * _BALL[None, :, :]).reshape(-1, 3)
    with np.errstate(all="ignore"):
        value, gradient, hessian = formula.hessian(probe[:, 0], probe[:, 1], probe[:, 2])
        carried = gradient + np.einsum(
            "mij,mj->mi", hessian, np.repeat(v, len(_BALL), axis=0) - probe
        )
        centre = np.repeat(centroid, len(_BALL), axis=0)
        d = centre - probe
        hd = np.einsum("mij,mj->mi", hessian, d)
        model = value + np.einsum("mi,mi->m", gradient + 0.5 * hd, d)
        slope = gradient + hd
        squared = np.einsum("mi,mi->m", slope, slope)
        away = np.abs(model) / np.sqrt(squared)
        foot = centre - (model / squared)[:, None] * slope
        at_foot, foot_gradient = _gradient(formula, foot)
        off = np.abs(at_foot) / np.linalg.norm(foot_gradient, axis=1)
    return carried, away, off


def _corner_normals(formula, vertices, faces, normals, crease):
    """Corner normals (F, 4, 3) of (F, 4) faces (−1 slots get any value).

    Each corner takes ``normals`` (V, 3) of its vertex, except on the faces with a ``crease`` (V,)
    vertex, whose corners take their own face's operand normal (a vertex next to a crease vertex may
    lie a hair off the crease, on the other operand).

    At a vertex v on a crease ∇F is the gradient of whichever operand rounding makes active,
    the wrong one for the faces on the other side. Around each corner at a crease vertex, F's
    gradient g and Hessian H are taken at 26 probes q (the ``_BALL`` directions) at
    ``OCTREE_CREASE_NORMAL_PROBE`` times the distance to the face's nearest other corner, each
    carried back to v by one Taylor step g + H·(v − q) (exact where the operand active at q is a
    quadric, second order in |q − v| otherwise): the normals at v of the operands that meet
    there. The face's own operand is the one whose surface its centroid c lies nearest where
    that surface bounds the solid: each operand's distance from c is taken from its quadratic
    Taylor model about q, m = F(q) + g·d + ½dᵀHd, as |m| / |g + Hd| with d = c − q (exact for
    a quadric), and its foot c − m·(g + Hd)/|g + Hd|² counts only where F there is within half
    that distance of 0 (a sliver along a crease spanning a removed part — a box's top over a
    hole's rim — lies nearer to the removed piece of its plane than to the hole's wall, but
    only the wall is there). Its normal replaces ∇F at v where the two differ by more than the
    angle of ``OCTREE_CREASE_NORMAL_COS``.
    """
    corner = normals[np.maximum(faces, 0)]
    touching = ((faces >= 0) & crease[np.maximum(faces, 0)]).any(axis=1)
    face_at, slot_at = np.nonzero((faces >= 0) & touching[:, None])
    if face_at.size == 0:
        return corner
    v = vertices[faces[face_at, slot_at]]
    rows = faces[face_at]
    ring = vertices[np.maximum(rows, 0)]
    weight = (rows >= 0)[..., None]
    centroid = (ring * weight).sum(axis=1) / weight.sum(axis=1)
    others = np.where(rows >= 0, np.linalg.norm(ring - v[:, None, :], axis=2), np.inf)
    others[others == 0.0] = np.inf
    radius = OCTREE_CREASE_NORMAL_PROBE * others.min(axis=1)
    sized = np.isfinite(radius)  # a face collapsed onto v keeps ∇F there
    radius = np.where(sized, radius, 0.0)
    count = v.shape[0]
    carried, away, off = _probe_operands(formula, v, centroid, radius)
    estimate, good = _unit(carried)
    estimate, good = estimate.reshape(count, -1, 3), good.reshape(count, -1)
    away = np.where(good & np.isfinite(away.reshape(count, -1)), away.reshape(count, -1), np.inf)
    slack = OCTREE_FOOT_SLACK * np.where(sized, others.min(axis=1), 0.0)[:, None]
    bounding = off.reshape(count, -1) <= 0.5 * away + slack
    # Among the operands whose foot bounds the solid; where none does, the nearest.
    away = np.where(bounding.any(axis=1)[:, None], np.where(bounding, away, np.inf), away)
    pick = np.argmin(away, axis=1)
    best = estimate[np.arange(count), pick]
    at_vertex = corner[face_at, slot_at]
    differs = (
        sized
        & np.isfinite(away[np.arange(count), pick])
        & (np.einsum("ij,ij->i", best, at_vertex) < OCTREE_CREASE_NORMAL_COS)
    )
    corner[face_at[differs], slot_at[differs]] = best[differs]
    return corner


def _mesh_from_faces(surface, vertices, faces, crease=None):
    """PolyMesh of (F, 4) faces (−1 in the 4th slot for a triangle) with exact normals.

    Corners at ``crease`` (V,) vertices take their own face's operand normal
    (``_corner_normals``).
    """
    lo, hi = surface.lo, surface.hi
    sizes = (faces >= 0).sum(axis=1)
    corner_verts = faces[faces >= 0]
    normals = _vertex_normals(surface.formula, vertices, faces)
    if crease is not None and crease.any():
        corner_normals = _corner_normals(surface.formula, vertices, faces, normals, crease)[
            faces >= 0
        ]
    else:
        corner_normals = normals[corner_verts]
    uv = (vertices[:, :2] - lo[:2]) / (hi - lo)[:2]
    return PolyMesh(
        vertices=vertices,
        face_sizes=sizes.astype(np.int64),
        corner_verts=corner_verts,
        corner_normals=corner_normals,
        corner_uvs=uv[corner_verts],
        face_parts=np.zeros(sizes.shape[0], dtype=np.int64),
    )


def _edges_to_split(faces, bad, count):
    """The edges of the ``bad`` faces, to be split at their midpoints.

    Parameters
    ----------
    faces : (F, 4) int
        −1 in the 4th slot for a triangle.
    bad : (F,) bool
    count : int
        V, the number of vertices (edge keys are ``min·V + max`` of their ends).

    Returns
    -------
    sizes : (F,) int
        Corners per face.
    following : (F, 4) int
        The corner after each corner (the first after the last).
    split_keys : (E,) int
        Keys of the edges to split, ascending.
    midpoint_of : (F, 4) int
        The new vertex on each face's edge from corner k to the next, V + its index in
        ``split_keys``; −1 where the edge is not split.
    """
    sizes = (faces >= 0).sum(axis=1)
    following = np.where(
        np.arange(4)[None, :] + 1 < sizes[:, None], np.roll(faces, -1, axis=1), faces[:, :1]
    )
    edge_key = np.minimum(faces, following) * count + np.maximum(faces, following)
    edge_key = np.where(faces >= 0, edge_key, -1)
    split_keys = np.unique(edge_key[bad][faces[bad] >= 0])
    at = np.minimum(np.searchsorted(split_keys, edge_key), max(split_keys.size - 1, 0))
    split = (faces >= 0) & (split_keys.size > 0) & (split_keys[at] == edge_key)
    midpoint_of = np.where(split, count + at, -1)  # (F, 4)
    return sizes, following, split_keys, midpoint_of


def _crease_midpoints(formula, vertices, a, b, reach, crease, lo, hi):
    """The middles (E, 3) of edges (a, b), those along a crease moved onto it, and which (E,).

    The midpoint of an edge along a crease (both ends crease vertices) is moved onto the crease
    by local QEFs first (``_crease_points``): Newton alone would drop it onto one side, and the
    split faces would cut the crease again. Only a point that stays in the middle half of its
    edge and still sees a crease is taken: two crease vertices on different features (two
    edges of a box where it pokes through another) have no crease between them.
    """
    middle = 0.5 * (vertices[a] + vertices[b])
    on_crease = np.zeros(a.size, dtype=bool)
    along = np.flatnonzero(crease[a] & crease[b])
    if along.size:
        middle = middle.copy()
        half = 0.5 * reach[along][:, None]
        moved, rank = _crease_points(
            formula,
            middle[along],
            0.5 * reach[along],
            np.maximum(middle[along] - half, lo),
            np.minimum(middle[along] + half, hi),
        )
        inner = np.minimum(
            np.linalg.norm(moved - vertices[a[along]], axis=1),
            np.linalg.norm(moved - vertices[b[along]], axis=1),
        )
        take = (rank >= 2) & (inner >= 0.25 * reach[along])
        middle[along[take]] = moved[take]
        on_crease[along[take]] = True
    return middle, on_crease


def _notch_roots(formula, vertices, a, b, middle, midpoints, reach, lo, hi):
    """``midpoints`` (E, 3) of edges (a, b) with those projected onto an end replaced, in place.

    A midpoint projected onto (next to) one of its own edge's ends splits nothing: the nearest
    root of an edge bridging a notch (the heart's top: the edge joins the two lobes) lies
    sideways on a lobe, at an end. Take the root along ∇F at the middle instead, which falls
    into the notch, where there is one away from the ends.
    """
    at_end = (
        np.minimum(
            np.linalg.norm(midpoints - vertices[a], axis=1),
            np.linalg.norm(midpoints - vertices[b], axis=1),
        )
        < 0.25 * reach
    )
    if at_end.any():
        rows = np.flatnonzero(at_end)
        _, gradient = _gradient(formula, middle[rows])
        line, regular = _unit(np.where(_free_axes(middle[rows], lo, hi), gradient, 0.0))
        roots, found = _line_root(formula, middle[rows], line, reach[rows])
        roots = np.clip(roots, lo, hi)
        away = (
            np.minimum(
                np.linalg.norm(roots - vertices[a[rows]], axis=1),
                np.linalg.norm(roots - vertices[b[rows]], axis=1),
            )
            >= 0.25 * reach[rows]
        )
        use = found & regular & away
        midpoints[rows[use]] = roots[use]
    return midpoints


def _split_faces(faces, following, sizes, bad, touched, midpoint_of, centre_of):
    """The faces after the split, (F', 4): the untouched ones first, then the children.

    A bad triangle becomes four red triangles, a bad quad four quads around its centre, and a
    face with only some edges split is fanned from its centre over each edge.
    """
    pieces = [faces[~touched]]
    # Red triangles.
    red = np.flatnonzero(bad & (sizes == 3))
    v, m = faces[red], midpoint_of[red]
    minus = np.full(red.size, -1)
    pieces += [
        np.stack([v[:, 0], m[:, 0], m[:, 2], minus], axis=1),
        np.stack([m[:, 0], v[:, 1], m[:, 1], minus], axis=1),
        np.stack([m[:, 2], m[:, 1], v[:, 2], minus], axis=1),
        np.stack([m[:, 0], m[:, 1], m[:, 2], minus], axis=1),
    ]
    # Bad quads: four quads around the centre.
    quad = np.flatnonzero(bad & (sizes == 4))
    v, m, o = faces[quad], midpoint_of[quad], centre_of[quad]
    pieces += [np.stack([v[:, k], m[:, k], o, m[:, k - 1]], axis=1) for k in range(4)]
    # Closure: fan from the centre over each edge, split or not.
    fan = np.flatnonzero(touched & ~bad)
    for k in range(4):
        here = fan[sizes[fan] > k]
        v0 = faces[here, k]
        v1 = following[here, k]
        mk = midpoint_of[here, k]
        o = centre_of[here]
        cut = mk >= 0
        minus = np.full(here.size, -1)
        pieces.append(np.stack([o, v0, np.where(cut, mk, v1), minus], axis=1))
        pieces.append(np.stack([o[cut], mk[cut], v1[cut], minus[cut]], axis=1))
    return np.concatenate(pieces)


def _refine(surface, vertices, faces, bad, crease):
    """Split the ``bad`` faces and close the split conformingly; new vertices on F = 0.

    Every edge of a bad face is split at its midpoint, projected onto the surface; the split is
    decided per edge, so both faces of an edge share its midpoint and the mesh stays watertight.
    A bad triangle becomes four (its corners and midpoints), a bad quad four quads around its
    projected centre; a face with only some edges split is fanned into triangles from its
    projected centre. Children keep their parent's winding.

    ``crease`` (V,) bool marks the vertices at sharp features; the midpoint of an edge between
    two of them is one too where it is moved onto a crease between them.

    Returns
    -------
    vertices : (V', 3) float
    faces : (F', 4) int
    new : (F',) bool
        The faces made here (to be measured); the others come first, in their old order.
    kept : (F,) bool
        The old faces left as they were.
    crease : (V',) bool
    """
    formula, lo, hi = surface.formula, surface.lo, surface.hi
    size = 0.5 * float(np.max(hi - lo))
    count = vertices.shape[0]
    # Step 1: the edges to split and their midpoints, projected onto the surface.
    sizes, following, split_keys, midpoint_of = _edges_to_split(faces, bad, count)
    a, b = split_keys // count, split_keys % count
    reach = np.linalg.norm(vertices[a] - vertices[b], axis=1)
    middle, on_crease = _crease_midpoints(formula, vertices, a, b, reach, crease, lo, hi)
    midpoints = _project_new(formula, middle, reach, lo, hi, size)
    midpoints = _notch_roots(formula, vertices, a, b, middle, midpoints, reach, lo, hi)
    # Step 2: centres of bad quads and of closure faces.
    touched = (midpoint_of >= 0).any(axis=1)
    centred = touched & ~(bad & (sizes == 3))
    centre_faces = np.flatnonzero(centred)
    corner_points = vertices[np.maximum(faces[centre_faces], 0)]
    weight = (faces[centre_faces] >= 0)[..., None]
    centroid = (corner_points * weight).sum(axis=1) / weight.sum(axis=1)
    spread = np.linalg.norm(corner_points - centroid[:, None, :], axis=2).max(axis=1)
    centres = _project_new(formula, centroid, spread, lo, hi, size)
    centre_of = np.full(faces.shape[0], -1, dtype=np.int64)
    centre_of[centre_faces] = count + split_keys.size + np.arange(centre_faces.size)
    # Step 3: the children.
    new_faces = _split_faces(faces, following, sizes, bad, touched, midpoint_of, centre_of)
    new = np.zeros(new_faces.shape[0], dtype=bool)
    new[int((~touched).sum()) :] = True
    crease = np.concatenate([crease, on_crease, np.zeros(centres.shape[0], bool)])
    return np.concatenate([vertices, midpoints, centres]), new_faces, new, ~touched, crease


def _refine_rounds(
    surface, vertices, faces, deviation, tolerance, report, done, crease, stall=False
):
    """Up to ``OCTREE_MAX_REFINEMENTS`` rounds of ``_refine`` on the faces over the tolerance.

    Each round measures only the new faces. With ``stall`` (a formula with sharp features) the
    rounds also stop once two of them have not lowered the largest deviation by the fraction
    ``OCTREE_REFINE_STALL`` (features the splits cannot resolve, such as a wall thinner than a leaf:
    each round would only multiply the faces). Returns vertices, faces, deviation, the rounds made
    and the crease vertices (``_refine``).
    """
    bad = deviation > tolerance
    rounds = 0
    history = [float(deviation.max(initial=0.0))]
    while bad.any() and rounds < OCTREE_MAX_REFINEMENTS:
        if stall and len(history) >= 3 and history[-1] > (1.0 - OCTREE_REFINE_STALL) * history[-3]:
            break
        rounds += 1
        report(min(0.95, 0.5 + 0.04 * (done + rounds)), "refining")
        vertices, faces, new, kept, crease = _refine(surface, vertices, faces, bad, crease)
        measured = np.zeros(faces.shape[0])
        measured[~new] = deviation[kept]
        part = _mesh_from_faces(surface, vertices, faces[new])
        measured[new] = face_deviation(surface, part, tolerance)
        deviation, bad = measured, measured > tolerance
        history.append(float(deviation.max(initial=0.0)))
    return vertices, faces, deviation, rounds, crease


def _snap_to_singular(surface, vertices, faces, bad):
    """Vertices with each ``bad`` face's nearest vertex moved onto a singular point of F.

    A face with no singular point of F found near it keeps its vertices; the result is None
    when no face finds one.

    Newton on ∇F = 0 with the exact Hessian (``Formula.hessian``) from the face's centroid,
    ``OCTREE_NEWTON_STEPS`` steps; a limit within twice the face's diameter where F changes
    sign along some axis within ``OCTREE_VERTEX_CERTIFY``·size is taken as a point of the
    surface where ∇F = 0. Cones and cusps are made of lines or curves through such a point, so faces
    fanned from it follow the surface where faces across it cannot.
    """
    formula, lo, hi = surface.formula, surface.lo, surface.hi
    size = 0.5 * float(np.max(hi - lo))
    rows = np.flatnonzero(bad)
    corners = faces[rows]
    weight = (corners >= 0)[..., None]
    points = vertices[np.maximum(corners, 0)]
    centroid = (points * weight).sum(axis=1) / weight.sum(axis=1)
    diameter = np.linalg.norm(points - centroid[:, None, :], axis=2).max(axis=1) * 2.0
    p = centroid.copy()
    with np.errstate(all="ignore"):
        for _ in range(OCTREE_NEWTON_STEPS):
            _, gradient, hessian = formula.hessian(p[:, 0], p[:, 1], p[:, 2])
            singular = np.abs(np.linalg.det(hessian)) <= 0.0
            hessian[singular] = np.eye(3)
            step = np.linalg.solve(hessian, gradient[..., None])[..., 0]
            p = np.where(np.isfinite(step).all(axis=1)[:, None] & ~singular[:, None], p - step, p)
    near = np.linalg.norm(p - centroid, axis=1) <= 2.0 * diameter
    inside = ((p >= lo) & (p <= hi)).all(axis=1)
    on_surface = np.zeros(rows.size, dtype=bool)
    delta = np.full(rows.size, OCTREE_VERTEX_CERTIFY * size)
    for axis in np.eye(3):
        on_surface |= _brackets(formula, p, np.broadcast_to(axis, p.shape), delta)
    found = near & inside & on_surface
    if not found.any():
        return None
    distance = np.where(
        corners[found] >= 0, np.linalg.norm(points[found] - p[found][:, None, :], axis=2), np.inf
    )
    nearest = corners[found][np.arange(int(found.sum())), np.argmin(distance, axis=1)]
    moved = vertices.copy()
    moved[nearest] = p[found]
    return moved


# -- the entry point ----------------------------------------------------------------------------
#: Functions of the formula language whose value or slope jumps: only through them can F = 0
#: have a crease or a corner where ∇F ≠ 0 (a CSG formula's min and max, a box's abs).
_KINKED = frozenset({"abs", "sign", "min", "max", "clamp", "floor", "ceil", "mod", "select"})


def _has_kinks(formula):
    """Whether the formula calls a function of ``_KINKED`` (min, max, abs …).

    Else F is smooth where defined and the surface's only sharp points are nodes, ∇F = 0,
    which ``_snap_to_singular`` handles.
    """
    return any(isinstance(node, Call) and node.name in _KINKED for node in postorder(formula.tree))


def _check_lattice(lattice, tolerance, leaf_size, max_leaves):
    """Refuse a lattice deeper than ``OCTREE_MAX_DEPTH`` or with more roots than ``max_leaves``.

    Raises
    ------
    ValueError
        Naming the tolerance, for a lattice beyond either limit.
    """
    if lattice.depth > OCTREE_MAX_DEPTH or np.prod(lattice.root) > max_leaves:
        raise ValueError(
            f"tolerance {tolerance:g} is too small for this formula "
            f"surface: leaves of {leaf_size:.3g} need an octree deeper "
            f"than OCTREE_MAX_DEPTH = {OCTREE_MAX_DEPTH} levels"
        )


def _widespread_shrink(deviation, tolerance):
    """The factor to shrink every leaf by where bad faces are everywhere, else None.

    Bad faces everywhere (more than ``OCTREE_LOCAL_FRACTION`` of them) mean leaves too large
    for the surface's curvature: shrink them all (chord sag ∝ h²) from a high quantile of the
    (F,) ``deviation``, within [``OCTREE_MAX_SHRINK``, ``OCTREE_MIN_SHRINK``].
    """
    bad = deviation > tolerance
    widespread = bad.mean() > OCTREE_LOCAL_FRACTION if bad.size else False
    if not widespread:
        return None
    finite = deviation[np.isfinite(deviation)]
    typical = float(np.quantile(finite, 1.0 - OCTREE_LOCAL_FRACTION)) if finite.size else np.inf
    return np.clip(np.sqrt(tolerance / typical), OCTREE_MAX_SHRINK, OCTREE_MIN_SHRINK)


def _refine_locally(surface, mesh, deviation, tolerance, report, crease, sharp):
    """Steps 2 and 3 of ``tessellate_formula``: the few bad faces split until within tolerance.

    Bad faces near a singular point, a cusp or a tight fold are split locally
    (``_refine_rounds``). Faces still over the tolerance may span a singular point of F (a
    node's apex, a cusp), which no projected midpoint reaches: their nearest vertex is moved
    onto it (``_snap_to_singular``) and refined again, kept only if the measured deviation
    improves.

    Returns
    -------
    mesh : PolyMesh
    worst : float
        The largest measured deviation of its faces.
    refinements : int
        The rounds of ``_refine`` made.
    """
    vertices, faces = mesh.vertices, _face_arrays(mesh)
    vertices, faces, deviation, refinements, crease = _refine_rounds(
        surface, vertices, faces, deviation, tolerance, report, 0, crease, sharp
    )
    if (deviation > tolerance).any():
        moved = _snap_to_singular(surface, vertices, faces, deviation > tolerance)
        if moved is not None:
            trial = face_deviation(surface, _mesh_from_faces(surface, moved, faces), tolerance)
            snapped = _refine_rounds(
                surface, moved, faces, trial, tolerance, report, refinements, crease, sharp
            )
            if snapped[2].max(initial=0.0) < deviation.max(initial=0.0):
                vertices, faces, deviation = snapped[:3]
                refinements += snapped[3]
                crease = snapped[4]
    if vertices is not mesh.vertices:
        mesh = _mesh_from_faces(surface, vertices, faces, crease)
    return mesh, float(deviation.max(initial=0.0)), refinements


def _reported(best, tolerance):
    """The best pass's mesh with its tolerance, measured deviation and ``segments`` record."""
    mesh, worst, lattice, leaf_count, hidden, passes, refinements = best
    mesh.tolerance = float(tolerance)
    mesh.max_deviation = worst
    mesh.segments = {
        "leaf_size": float(lattice.spacing.max()),
        "leaves": int(leaf_count),
        "hidden": int(hidden),
        "passes": int(passes),
        "refinements": int(refinements),
    }
    return mesh


def tessellate_formula(surface, tolerance, progress=None, max_leaves=OCTREE_MAX_LEAVES, sharp=True):
    """A watertight mesh of an ``ImplicitFormula``'s zero set inside its box.

    Parameters
    ----------
    surface : ImplicitFormula
    tolerance : float
        Largest allowed distance between mesh and surface, positive (checked by the caller).
    progress : callable or None
        Called as ``progress(fraction, stage)`` with stages 'culling', 'meshing', 'measuring',
        'refining'.
    max_leaves : int
        Most octree leaves kept (default ``OCTREE_MAX_LEAVES``).
    sharp : bool
        Place vertices at creases and corners by their QEFs (``_sharp_starts``), with corner
        normals of each face's own operand there (default; used only for a formula with a
        function whose slope jumps, ``_KINKED``); False gives the smooth placement alone (for
        comparison).

    Returns
    -------
    PolyMesh
        Quads, and triangles where faces were refined or split along a crease;
        ``max_deviation`` measured (see the
        module docstring) — at most ``tolerance`` unless the refinements allowed by
        ``OCTREE_MAX_PASSES`` and ``OCTREE_MAX_REFINEMENTS`` could not reach it (a singular
        point of F, say), in which case the measured value is reported as it is; ``segments``
        holds ``leaf_size`` (largest leaf edge), ``leaves``, ``hidden`` (kept cells above the
        leaves whose leaves show no sign change), ``passes`` and ``refinements``. A box without
        surface gives an empty mesh.

    Raises
    ------
    ValueError
        If the tolerance needs more than ``max_leaves`` leaves or a deeper octree than
        ``OCTREE_MAX_DEPTH``.
    """
    extent = surface.hi - surface.lo
    size = 0.5 * float(extent.max())
    sharp = bool(sharp) and _has_kinks(surface.formula)
    leaf_size = min(OCTREE_LEAF_FACTOR * np.sqrt(tolerance * size), float(extent.min()))

    def report(fraction, stage):
        if progress is not None:
            progress(fraction, stage)

    return _reported(
        _best_pass(surface, tolerance, report, max_leaves, sharp, leaf_size), tolerance
    )


def _best_pass(surface, tolerance, report, max_leaves, sharp, leaf_size):
    """The passes of ``tessellate_formula`` from leaves of ``leaf_size``; the best one measured.

    Returns
    -------
    (mesh, worst, lattice, leaf count, hidden, passes, refinements)
        The pass with the smallest largest deviation ``worst`` (``_reported`` records it).

    Raises
    ------
    ValueError
        If even the first lattice is beyond the limits (``_check_lattice``).
    """
    lo, hi = surface.lo, surface.hi
    retried = False
    best = None
    for passes in range(1, OCTREE_MAX_PASSES + 1):
        lattice = _lattice_for(lo, hi, leaf_size)
        last = passes == OCTREE_MAX_PASSES
        try:
            _check_lattice(lattice, tolerance, leaf_size, max_leaves)
            report(0.1 * (passes - 1), "culling")
            leaves = _cull(surface.formula, lattice, max_leaves)
        except ValueError:
            if best is None:
                raise
            break  # a refinement beyond the limits: keep the last mesh, as measured
        report(0.1 * (passes - 1) + 0.05, "meshing")
        mesh, hidden, crease = _polygonise(surface, lattice, leaves, sharp=sharp)
        if len(mesh.face_sizes) == 0 and hidden and not last:
            # Cells whose enclosure holds 0 but no sign change at all: the surface may be a
            # piece thinner than the leaves (a tube of radius 0.1 in leaves of 0.22 at a
            # coarse tolerance gave an empty mesh measured 0). Halve the leaves and look again
            # rather than report nothing.
            leaf_size = 0.5 * float(lattice.spacing.max())
            continue
        report(0.1 * (passes - 1) + 0.08, "measuring")
        deviation = face_deviation(surface, mesh, tolerance)
        # Step 1: bad faces everywhere: shrink every leaf and mesh again.
        shrink = None if last else _widespread_shrink(deviation, tolerance)
        if shrink is not None:
            leaf_size = float(lattice.spacing.max()) * shrink
            continue
        # Steps 2 and 3: the few bad faces are split locally until within the tolerance.
        mesh, worst, refinements = _refine_locally(
            surface, mesh, deviation, tolerance, report, crease, sharp
        )
        if best is None or worst < best[1]:
            best = (mesh, worst, lattice, leaves.shape[0], hidden, passes, refinements)
        if sharp and worst > tolerance and not retried and not last:
            # Step 4: sharp features closer together than a leaf (two boxes, one poking
            # through the other) leave faces across several of them that local splits do not
            # resolve: mesh once more with leaves half as large, and keep the better measured.
            retried = True
            leaf_size = 0.5 * float(lattice.spacing.max())
            continue
        break
    return best
