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

Every step works on all cells of all patches at once (a *forest*: one quadtree per patch, the
leaves held as flat arrays ``part, level, i, j``), level by level, so the Python work per step
does not grow with the number of cells or patches:

* refinement evaluates each cell's five new samples only (edge midpoints and centre): its four
  corners are samples of its parent, handed down with their normals;
* balance and conformance compare images of the leaf levels at the depth actually reached, not
  at the deepest allowed level, max-pooled level by level;
* a set of Bézier patches is evaluated in one pass (``_bezier_sums``), the same contraction as
  each ``BezierPatch``'s own, so the values are bit for bit the patches';
* the deviation is measured once per mesh edge (the two faces of an interior edge share its
  midpoint); a sample is projected onto the surface only where its upper bound (the distance
  to the surface point at its own parameters) could fail the tolerance or be the largest
  deviation, and each foot-point iteration drops the samples that have converged.

The meshes are those of the per-cell, per-patch formulation this replaces (commit b8b8e21),
vertex for vertex; ``scripts/bench_tessellation_scale.py`` checks that and times both.
"""

import numpy as np

from ..parametric.base import ParametricSurface, singular_mask
from ..parametric.bezier import BezierPatch, grouped_patch_sums
from ..tolerances import (
    ADAPTIVE_ANGLE_TOLERANCE,
    ADAPTIVE_BASE_OPEN,
    ADAPTIVE_BASE_PERIODIC,
    ADAPTIVE_MAX_LEVEL,
    ADAPTIVE_MAX_REPAIRS,
    SEAM_RELATIVE_DISTANCE,
    TINY_POSITIVE,
)
from .deviation import foot_point_distances, measure_cells
from .mesh import PolyMesh

_PROBES = 17


class _Topology:
    """How the integer grid of a surface's domain is glued: seams, twists and poles."""

    def __init__(self, surface, level, sides=None):
        (self.u0, self.u1), (self.v0, self.v1) = surface.domain
        periodic_u, periodic_v = surface.periodic
        # A twisted seam (Möbius, Klein bottle: P(u_max, v) = P(u_min, v_min + v_max − v)) is
        # not "periodic" in the contract's sense, but it is glued all the same.
        twisted_u, twisted_v = getattr(surface, "twisted", (False, False))
        if twisted_v:
            raise ValueError(f"{type(surface).__name__}: a twisted v seam is not supported")
        periodic_u = periodic_u or twisted_u
        self.base = (
            ADAPTIVE_BASE_PERIODIC if periodic_u else ADAPTIVE_BASE_OPEN,
            ADAPTIVE_BASE_PERIODIC if periodic_v else ADAPTIVE_BASE_OPEN,
        )
        self.level = level
        self.nu, self.nv = self.base[0] << level, self.base[1] << level
        lo, hi = surface.bounds()
        size = float(np.max(np.abs(np.concatenate([lo, hi]))))
        same = SEAM_RELATIVE_DISTANCE * max(size, TINY_POSITIVE)
        s = np.linspace(0.0, 1.0, _PROBES)
        u = self.u0 + (self.u1 - self.u0) * s
        v = self.v0 + (self.v1 - self.v0) * s

        def close(a, b):
            return bool(np.all(np.linalg.norm(a - b, axis=-1) <= same))

        # The four domain sides at the probes (u = u0, u = u1, v = v0, v = v1), (4, _PROBES, 3),
        # unless given (evaluated for many patches at once).
        if sides is None:
            sides = np.stack(
                [
                    surface.point(self.u0, v),
                    surface.point(self.u1, v),
                    surface.point(u, self.v0),
                    surface.point(u, self.v1),
                ]
            )
        self.sides = sides
        at_u0, at_u1, at_v0, at_v1 = sides
        self.wrap_u = self.twist_u = False
        if periodic_u:
            self.wrap_u = True
            straight = close(at_u1, at_u0)
            twisted = close(at_u1, at_u0[::-1])
            self.twist_u = twisted and not straight
            if not (straight or twisted):
                raise ValueError(
                    f"{type(surface).__name__} says u is periodic, but P(u_max, v) "
                    f"matches P(u_min, v) neither plainly nor twisted"
                )
        self.wrap_v = bool(periodic_v)
        # Poles: a whole domain edge mapped to one point.
        self.pole_v0 = close(at_v0, at_v0[:1])
        self.pole_v1 = close(at_v1, at_v1[:1])
        self.pole_u0 = close(at_u0, at_u0[:1])
        self.pole_u1 = close(at_u1, at_u1[:1])

    def params(self, iu, iv):
        """Surface parameters of integer grid coordinates (half-integers allowed)."""
        return (
            self.u0 + (self.u1 - self.u0) * (iu / self.nu),
            self.v0 + (self.v1 - self.v0) * (iv / self.nv),
        )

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
        poles = (
            (self.pole_v0, iv == 0),
            (self.pole_v1, iv == self.nv),
            (self.pole_u0, iu == 0),
            (self.pole_u1, iu == self.nu),
        )
        for index, (is_pole, on_edge) in enumerate(poles):
            if is_pole:
                key = np.where(on_edge, -1 - index, key)
        return key


# -- the forest: every patch's quadtree in flat arrays ---------------------------------------------
#: Cell samples in cell units: corners (counter-clockwise), edge midpoints, centre.
_OFFSETS = np.array(
    [[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0], [1, 0.5], [0.5, 1], [0, 0.5], [0.5, 0.5]]
)
#: Children in the order ``_split`` makes them: (i, j) offsets within the parent.
_CHILDREN = ((0, 0), (1, 0), (0, 1), (1, 1))
#: For each child, the parent samples that are its four corners.
_SAMPLE_AT = {(int(2 * a), int(2 * b)): k for k, (a, b) in enumerate(_OFFSETS)}
_CHILD_CORNERS = np.array(
    [
        [_SAMPLE_AT[(a + x, b + y)] for x, y in ((0, 0), (1, 0), (1, 1), (0, 1))]
        for a, b in _CHILDREN
    ]
)
#: Cell edges and diagonals as pairs of corners (what a mesh edge of the cell spans).
_ENDS = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3]])


def _fused_evaluation(patch):
    """Whether ``patch._evaluate`` gives P and both partials in one call.

    True when ``point`` and ``partials`` are not overridden.
    """
    kind = type(patch)
    return (
        kind.point is ParametricSurface.point
        and kind.partials is ParametricSurface.partials
        and kind._evaluate is not ParametricSurface._evaluate
    )


def _ranges(starts, counts):
    """Concatenated index ranges [starts[k], starts[k] + counts[k]), (counts.sum(),) int64."""
    counts = np.asarray(counts, dtype=np.int64)
    offsets = np.cumsum(counts) - counts
    return np.arange(int(counts.sum()), dtype=np.int64) + np.repeat(starts - offsets, counts)


def _bezier_sums(controls, part, u, v):
    """(P, ∂P/∂u, ∂P/∂v) of Bézier patches ``controls`` (n, 4, 12) at (M,) parameters, each (M, 3).

    ``bezier.grouped_patch_sums``: the same contraction as each ``BezierPatch``'s own, so the
    values are the patches' own.
    """
    return tuple(grouped_patch_sums(controls, part, u, v)[:3])


def _bezier_controls(patches):
    """Stacked control points (n, 4, 12) when every patch is a ``BezierPatch``, else None."""
    if len(patches) > 1 and all(type(p) is BezierPatch for p in patches):
        return np.stack([p.control_points.reshape(4, 12) for p in patches])
    return None


def _topologies(patches, level):
    """``_Topology`` of every patch; the probes of a Bézier patch set in one evaluation."""
    controls = _bezier_controls(patches)
    if controls is None:
        return [_Topology(patch, level) for patch in patches]
    # The sides u = u0, u = u1, v = v0, v = v1 at the probes, as ``_Topology`` samples them.
    s = np.linspace(0.0, 1.0, _PROBES)
    full = np.ones_like(s)
    u, v = [], []
    for patch in patches:
        (u0, u1), (v0, v1) = patch.domain
        along_u, along_v = u0 + (u1 - u0) * s, v0 + (v1 - v0) * s
        u.append(np.concatenate([u0 * full, u1 * full, along_u, along_u]))
        v.append(np.concatenate([along_v, along_v, v0 * full, v1 * full]))
    u, v = np.concatenate(u), np.concatenate(v)
    part = np.repeat(np.arange(len(patches)), 4 * _PROBES)
    sides = _bezier_sums(controls, part, u, v)[0].reshape(len(patches), 4, _PROBES, 3)
    return [_Topology(patch, level, sides[k]) for k, patch in enumerate(patches)]


class _Forest:
    """The patches of one tessellation with their topologies, as arrays indexed by patch.

    Parameters
    ----------
    patches : list of ParametricSurface
    topologies : list of _Topology
        One per patch, all with the same ``level`` (the deepest quadtree level).
    """

    def __init__(self, patches, topologies):
        self.patches = list(patches)
        self.topologies = list(topologies)
        self.level = self.topologies[0].level
        t = self.topologies
        self.u0 = np.array([x.u0 for x in t], dtype=np.float64)
        self.u1 = np.array([x.u1 for x in t], dtype=np.float64)
        self.v0 = np.array([x.v0 for x in t], dtype=np.float64)
        self.v1 = np.array([x.v1 for x in t], dtype=np.float64)
        self.nu = np.array([x.nu for x in t], dtype=np.int64)
        self.nv = np.array([x.nv for x in t], dtype=np.int64)
        self.wrap_u = np.array([x.wrap_u for x in t])
        self.twist_u = np.array([x.twist_u for x in t])
        self.wrap_v = np.array([x.wrap_v for x in t])
        self.poles = np.array([[x.pole_v0, x.pole_v1, x.pole_u0, x.pole_u1] for x in t])
        # Global vertex keys: part·stride + local key + 4 (local pole keys are −4..−1).
        self.stride = int(((self.nu + 1) * (self.nv + 1)).max()) + 4
        # Patches glued alike share level images (one 3-D array per group).
        signatures = [(x.base, x.wrap_u, x.twist_u, x.wrap_v) for x in t]
        unique = sorted(set(signatures), key=signatures.index)
        self.group_of = np.array([unique.index(s) for s in signatures], dtype=np.int64)
        self.groups = []
        self.index_in_group = np.zeros(len(t), dtype=np.int64)
        for g, signature in enumerate(unique):
            members = np.flatnonzero(self.group_of == g)
            self.index_in_group[members] = np.arange(members.size)
            self.groups.append((signature, members))
        self.fused = [_fused_evaluation(p) for p in self.patches]
        # Normals from the partials (as ``ParametricSurface.normal`` does) where not overridden.
        self.plain_normal = all(
            type(p).normal is ParametricSurface.normal
            and type(p)._normal_at is ParametricSurface._normal_at
            for p in self.patches
        )
        # A set of Bézier patches is evaluated in one pass: the Bernstein bases of all points at
        # once, then one (n, 4) @ (4, 12) product per patch, as ``BezierPatch`` contracts them.
        self.bezier = _bezier_controls(self.patches)
        size = 0.0
        for patch in self.patches:
            lo, hi = patch.bounds()
            size = max(size, float(np.max(np.abs(np.concatenate([lo, hi])))))
        self.size = size if np.isfinite(size) and size > 0.0 else 1.0

    # -- evaluation, grouped by patch ------------------------------------------------------------
    def _grouped(self, part, evaluate, u, v):
        """Run ``evaluate(patch_index, u, v) -> tuple of (n, 3)`` per patch; results in order."""
        if len(self.patches) == 1:
            return evaluate(0, u, v)
        ordered = bool(np.all(part[1:] >= part[:-1]))
        order = None if ordered else np.argsort(part, kind="stable")
        counts = np.bincount(part, minlength=len(self.patches))
        ends = np.cumsum(counts)
        us, vs = (u, v) if ordered else (u[order], v[order])
        pieces = []
        for p in np.flatnonzero(counts):
            lo, hi = ends[p] - counts[p], ends[p]
            pieces.append(evaluate(int(p), us[lo:hi], vs[lo:hi]))
        results = []
        for k in range(len(pieces[0])):
            joined = np.concatenate([piece[k] for piece in pieces])
            if not ordered:
                out = np.empty_like(joined)
                out[order] = joined
                joined = out
            results.append(joined)
        return tuple(results)

    def _evaluate_one(self, p, u, v):
        patch = self.patches[p]
        if self.fused[p]:
            return tuple(patch._evaluate(u, v, None))
        return (patch.point(u, v), *patch.partials(u, v))

    def _bezier_evaluate(self, part, u, v):
        return _bezier_sums(self.bezier, part, u, v)

    def evaluate(self, part, u, v):
        """(P, ∂P/∂u, ∂P/∂v) at (M,) parameters of patches ``part``, each (M, 3)."""
        if self.bezier is not None:
            return self._bezier_evaluate(part, u, v)
        return self._grouped(part, self._evaluate_one, u, v)

    def point(self, part, u, v):
        """P at (M,) parameters of patches ``part``, (M, 3)."""
        if self.bezier is not None:
            return self._bezier_evaluate(part, u, v)[0]
        return self._grouped(part, lambda p, a, b: (self.patches[p].point(a, b),), u, v)[0]

    def _own_normal(self, part, u, v):
        return self._grouped(part, lambda p, a, b: (self.patches[p].normal(a, b),), u, v)[0]

    def _normal_from_partials(self, part, u, v, p_u, p_v):
        """Unit normals as ``ParametricSurface._normal_at`` makes them from the partials.

        Where the partials are singular, the patches' own ``normal`` (its limit).
        """
        cross = np.cross(p_u, p_v)
        length = np.linalg.norm(cross, axis=-1)
        singular = singular_mask(p_u, p_v, length)
        with np.errstate(invalid="ignore", divide="ignore"):
            normal = cross / length[..., None]
        if singular.any():
            normal[singular] = self._own_normal(part[singular], u[singular], v[singular])
        return normal

    def normal(self, part, u, v):
        """Unit normals (limits at singular points, see ``ParametricSurface.normal``), (M, 3)."""
        if not self.plain_normal:
            return self._own_normal(part, u, v)
        _, p_u, p_v = self.evaluate(part, u, v)
        return self._normal_from_partials(part, u, v, p_u, p_v)

    def point_and_normal(self, part, u, v):
        """P and the unit normal from one evaluation, each (M, 3)."""
        if not self.plain_normal:
            return self.point(part, u, v), self._own_normal(part, u, v)
        point, p_u, p_v = self.evaluate(part, u, v)
        return point, self._normal_from_partials(part, u, v, p_u, p_v)

    # -- the integer grid ----------------------------------------------------------------------
    def params(self, part, iu, iv):
        """Surface parameters of integer grid coordinates (half-integers allowed)."""
        return (
            self.u0[part] + (self.u1 - self.u0)[part] * (iu / self.nu[part]),
            self.v0[part] + (self.v1 - self.v0)[part] * (iv / self.nv[part]),
        )

    def canonical(self, part, iu, iv):
        """Per-patch keys of glued grid points (``_Topology.canonical`` for every patch), int64."""
        iu, iv = np.asarray(iu, dtype=np.int64).copy(), np.asarray(iv, dtype=np.int64).copy()
        nu, nv = self.nu[part], self.nv[part]
        wrapped = self.wrap_u[part] & (iu >= nu)
        iu[wrapped] -= nu[wrapped]
        twisted = wrapped & self.twist_u[part]
        iv[twisted] = nv[twisted] - iv[twisted]
        wrapped_v = self.wrap_v[part] & (iv >= nv)
        iv[wrapped_v] -= nv[wrapped_v]
        key = iu * (nv + 1) + iv
        on_edges = (iv == 0, iv == nv, iu == 0, iu == nu)
        for index, on_edge in enumerate(on_edges):
            key = np.where(self.poles[part, index] & on_edge, -1 - index, key)
        return key

    def cell_size(self, level):
        """Side of cells of ``level`` in finest grid units."""
        return np.left_shift(1, self.level - level)


def _split(part, level, i, j, mask):
    """Replace the masked cells by their four children (kept cells first, then children)."""
    keep = ~mask
    child_i = (2 * i[mask])[:, None] + np.array([a for a, _ in _CHILDREN])
    child_j = (2 * j[mask])[:, None] + np.array([b for _, b in _CHILDREN])
    return (
        np.concatenate([part[keep], np.repeat(part[mask], 4)]),
        np.concatenate([level[keep], np.repeat(level[mask] + 1, 4)]),
        np.concatenate([i[keep], child_i.ravel()]),
        np.concatenate([j[keep], child_j.ravel()]),
    )


def _sample_params(forest, part, level, i, j, offsets):
    """Parameters of cell samples at ``offsets`` (k, 2) in cell units, each (C, k)."""
    size = forest.cell_size(level)
    su = (i * size)[:, None] + size[:, None] * offsets[None, :, 0]
    sv = (j * size)[:, None] + size[:, None] * offsets[None, :, 1]
    return forest.params(part[:, None], su, sv)


def _cell_error(points, normals):
    """Largest chord error and normal turn of cells from their 9 samples, each (C,).

    points : (C, 9, 3) at ``_OFFSETS``; normals : (C, 4, 3) at the corners.
    """
    corners = points[:, :4]
    chord_mid = 0.5 * (corners + np.roll(corners, -1, axis=1))
    sag = np.linalg.norm(points[:, 4:8] - chord_mid, axis=-1).max(axis=1)
    centre = points[:, 8]
    for a, b in ((0, 2), (1, 3)):
        diagonal_mid = 0.5 * (corners[:, a] + corners[:, b])
        sag = np.maximum(sag, np.linalg.norm(centre - diagonal_mid, axis=-1))
    sag = np.maximum(sag, np.linalg.norm(centre - corners.mean(axis=1), axis=-1))
    # Normal turn between the two ends of every cell edge and diagonal (what a mesh edge spans).
    cosine = np.einsum("ckj,ckj->ck", normals[:, _ENDS[:, 0]], normals[:, _ENDS[:, 1]])
    turn = np.arccos(np.clip(cosine, -1.0, 1.0)).max(axis=1)
    return sag, turn


def _evaluate_samples(forest, part, level, i, j, which, normals=False):
    """Points (and normals) of the cells' samples ``which`` (indices into ``_OFFSETS``)."""
    u, v = _sample_params(forest, part, level, i, j, _OFFSETS[which])
    flat_part = np.repeat(part, len(which))
    shape = (part.size, len(which), 3)
    if not normals:
        return forest.point(flat_part, u.ravel(), v.ravel()).reshape(shape)
    points, normal = forest.point_and_normal(flat_part, u.ravel(), v.ravel())
    return points.reshape(shape), normal.reshape(shape)


def _initial_leaves(forest, tolerance, angle_tolerance, max_level):
    """Leaves (part, level, i, j) split by the chord and angle criteria, level by level.

    A child's corners are samples of its parent (corner, edge midpoint or centre), so only its
    four edge midpoints and centre are evaluated, with their normals (for the children's
    corners, should it split) from the same partials.
    """
    parts, rows_i, rows_j = [], [], []
    for p, topology in enumerate(forest.topologies):
        base_u, base_v = topology.base
        j, i = np.meshgrid(np.arange(base_v), np.arange(base_u))
        parts.append(np.full(i.size, p, dtype=np.int64))
        rows_i.append(i.ravel())
        rows_j.append(j.ravel())
    part, i, j = np.concatenate(parts), np.concatenate(rows_i), np.concatenate(rows_j)
    level = np.zeros(part.size, dtype=np.int64)
    # Samples of the active cells (the last ``active`` rows): all 9 points, corner normals.
    corners, corner_normals = _evaluate_samples(forest, part, level, i, j, np.arange(4), True)
    active = part.size
    while active:
        rows = slice(part.size - active, part.size)
        inner, inner_normals = _evaluate_samples(
            forest, part[rows], level[rows], i[rows], j[rows], np.arange(4, 9), True
        )
        points = np.concatenate([corners, inner], axis=1)
        sag, turn = _cell_error(points, corner_normals)
        split_rows = ((sag > tolerance) | (turn > angle_tolerance)) & (level[rows] < max_level)
        if not split_rows.any():
            break
        s = np.flatnonzero(split_rows)
        split = np.zeros(part.size, dtype=bool)
        split[part.size - active + s] = True
        # Every child's corners (points and normals) from its parent's samples.
        normals = np.concatenate([corner_normals[s], inner_normals[s]], axis=1)
        corners = points[s][:, _CHILD_CORNERS].reshape(-1, 4, 3)
        corner_normals = normals[:, _CHILD_CORNERS].reshape(-1, 4, 3)
        active = 4 * s.size
        part, level, i, j = _split(part, level, i, j, split)
    return part, level, i, j


# -- 2:1 balance ----------------------------------------------------------------------------------
def _neighbour_max(image, signature):
    """Largest level among the four edge neighbours of each cell of (G, NU, NV) level images."""
    _, wrap_u, twist_u, wrap_v = signature
    g, nu, nv = image.shape
    padded_u = np.full((g, nu + 2, nv), -1, dtype=np.int8)
    padded_u[:, 1:-1] = image
    if wrap_u:
        padded_u[:, 0] = image[:, -1, ::-1] if twist_u else image[:, -1]
        padded_u[:, -1] = image[:, 0, ::-1] if twist_u else image[:, 0]
    padded_v = np.full((g, nu, nv + 2), -1, dtype=np.int8)
    padded_v[:, :, 1:-1] = image
    if wrap_v:
        padded_v[:, :, 0] = image[:, :, -1]
        padded_v[:, :, -1] = image[:, :, 0]
    return np.maximum.reduce(
        [padded_u[:, :-2], padded_u[:, 2:], padded_v[:, :, :-2], padded_v[:, :, 2:]]
    )


def _balance_split(forest, part, level, i, j):
    """Leaves with an edge neighbour more than one level finer, (C,) bool.

    The leaf levels are painted into one image per group of alike-glued patches at the depth
    reached (the deepest leaf level), the neighbours' maximum taken per image cell, and each
    leaf compares the largest neighbour level over its block with its own.
    """
    depth = int(level.max())
    split = np.zeros(part.size, dtype=bool)
    for g, (signature, members) in enumerate(forest.groups):
        in_group = forest.group_of[part] == g
        if not in_group.any():
            continue
        rows = np.flatnonzero(in_group) if len(forest.groups) > 1 else np.arange(part.size)
        gi = forest.index_in_group[part[rows]]
        base_u, base_v = signature[0]
        nu, nv = base_u << depth, base_v << depth
        image = np.empty((members.size, nu, nv), dtype=np.int8)
        by_level = []
        for lv in np.unique(level[rows]):
            size = 1 << (depth - int(lv))
            sel = rows[level[rows] == lv]
            view = image.reshape(members.size, nu // size, size, nv // size, size)
            view[gi[level[rows] == lv], i[sel], :, j[sel], :] = lv
            by_level.append((int(lv), size, sel, gi[level[rows] == lv]))
        # Block maxima of the neighbour levels for every level, by 2 × 2 max-pooling down
        # from the finest (four strided views: far faster than a reduction over two axes).
        pooled = {depth: _neighbour_max(image, signature)}
        for lv in range(depth - 1, int(level[rows].min()) - 1, -1):
            finer = pooled[lv + 1]
            pooled[lv] = np.maximum(
                np.maximum(finer[:, 0::2, 0::2], finer[:, 1::2, 0::2]),
                np.maximum(finer[:, 0::2, 1::2], finer[:, 1::2, 1::2]),
            )
        for lv, _size, sel, g_sel in by_level:
            split[sel] = pooled[lv][g_sel, i[sel], j[sel]] > lv + 1
    return split


# -- patch sets: shared sides ---------------------------------------------------------------------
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
    """Pairs of patch sides lying on the same curve: (a, side_a, b, side_b, reversed).

    Every side is sampled at 5 points; two sides of different patches are shared where all their
    samples agree within the first one's ``SEAM_RELATIVE_DISTANCE`` of its patch size, in the
    same or in the reversed direction (the same direction wins). Pairs come in (a, b) order.
    """
    t = np.linspace(0.0, 1.0, 5)
    owners, sides, curves, sames = [], [], [], []
    for index, (patch, topology) in enumerate(zip(patches, topologies, strict=True)):
        lo, hi = patch.bounds()
        same = SEAM_RELATIVE_DISTANCE * max(float(np.max(np.abs(np.concatenate([lo, hi])))), 1.0)
        for side in range(4):
            fixed, _ = _SIDES[side]
            periodic = topology.wrap_u if fixed == 0 else topology.wrap_v
            probes = getattr(topology, "sides", None)
            if probes is not None and (_PROBES - 1) % (t.size - 1) == 0:
                points = probes[side][:: (_PROBES - 1) // (t.size - 1)]  # the same parameters
            else:
                points = _side_curve(patch, topology, side, t)
            if periodic or np.all(np.linalg.norm(points - points[0], axis=1) <= same):
                continue  # a seam or a collapsed side
            owners.append(index)
            sides.append(side)
            curves.append(points)
            sames.append(same)
    if not curves:
        return []
    owners, sides, sames = np.array(owners), np.array(sides), np.array(sames)
    curves = np.array(curves)  # (K, 5, 3)
    links = []
    block = 256  # rows of the pair matrix at once
    for start in range(0, len(curves), block):
        x = np.arange(start, min(start + block, len(curves)))
        forward = np.linalg.norm(curves[x, None] - curves[None], axis=-1)  # (b, K, 5)
        backward = np.linalg.norm(curves[x, None] - curves[None, :, ::-1], axis=-1)
        same = sames[x, None, None]
        plain = np.all(forward <= same, axis=2)
        flipped = np.all(backward <= same, axis=2) & ~plain
        candidate = (x[:, None] < np.arange(len(curves))[None]) & (owners[x, None] != owners[None])
        for a, b in zip(*np.nonzero(candidate & (plain | flipped)), strict=True):
            xa = x[a]
            links.append(
                (
                    int(owners[xa]),
                    int(sides[xa]),
                    int(owners[b]),
                    int(sides[b]),
                    bool(flipped[a, b]),
                )
            )
    return links


def _side_table(forest, part, level, i, j):
    """Leaves touching a domain side: (leaf, side key part·4 + side, k0, k1), sorted by key.

    [k0, k1] is the leaf's span along the side in finest grid units.
    """
    size = forest.cell_size(level)
    nu, nv = forest.nu[part], forest.nv[part]
    touches = (i == 0, (i + 1) * size == nu, j == 0, (j + 1) * size == nv)
    leaves, keys, k0 = [], [], []
    for side, touch in enumerate(touches):
        rows = np.flatnonzero(touch)
        leaves.append(rows)
        keys.append(part[rows] * 4 + side)
        k0.append((j if side < 2 else i)[rows] * size[rows])
    leaves, keys, k0 = np.concatenate(leaves), np.concatenate(keys), np.concatenate(k0)
    k1 = k0 + forest.cell_size(level[leaves])
    order = np.argsort(keys, kind="stable")
    return leaves[order], keys[order], k0[order], k1[order]


def _side_lengths(forest, parts, sides):
    return np.where(np.asarray(sides) < 2, forest.nv[parts], forest.nu[parts])


def _conform_split(forest, cells, links):
    """Leaves whose side has a vertex of the patch across strictly inside it, (C,) bool."""
    leaf, key, k0, k1 = _side_table(forest, *cells)
    target, source, reverse = links
    lo = np.searchsorted(key, source, "left")
    hi = np.searchsorted(key, source, "right")
    rows = _ranges(lo, hi - lo)
    link = np.repeat(np.arange(source.size), hi - lo)
    length = _side_lengths(forest, source[link] // 4, source[link] % 4)
    points = np.concatenate([k0[rows], k1[rows]])
    link, length = np.tile(link, 2), np.tile(length, 2)
    points = np.where(reverse[link], length - points, points)
    span = int(forest.stride)  # > every side length
    required = np.unique(target[link] * span + points)
    inside = (
        np.searchsorted(required, key * span + k1, "left")
        - np.searchsorted(required, key * span + k0, "right")
    ) > 0
    split = np.zeros(cells[0].size, dtype=bool)
    split[leaf[inside]] = True
    return split


def _directed_links(forest, links):
    """Shared sides both ways as arrays (target side key, source side key, reversed)."""
    if not links:
        return None
    a, side_a, b, side_b, reverse = (np.array(column) for column in zip(*links, strict=True))
    if np.any(_side_lengths(forest, a, side_a) != _side_lengths(forest, b, side_b)):
        raise ValueError("patches sharing a side must have the same base grid")
    return (
        np.concatenate([a * 4 + side_a, b * 4 + side_b]),
        np.concatenate([b * 4 + side_b, a * 4 + side_a]),
        np.concatenate([reverse, reverse]),
    )


def _conform(forest, cells, links):
    """2:1 balance the leaves and, for patch sets, conform shared sides, until both hold.

    Both rules only split cells that any refinement satisfying them must split, so repeating
    them reaches the same (least) tree in whatever order the splits are made.
    """
    while True:
        split = _balance_split(forest, *cells)
        if not split.any() and links is not None:
            split = _conform_split(forest, cells, links)
        if not split.any():
            return cells
        cells = _split(*cells, split)


# -- meshing --------------------------------------------------------------------------------------
#: The corner slots of a cell's boundary ring (corner, edge midpoint, corner, ...).
_RING_CORNERS = np.array([True, False, True, False, True, False, True, False])


def _cell_rings(forest, part, size, iu, iv):
    """Each leaf's boundary ring of 8 lattice points, counter-clockwise in (u, v).

    Parameters
    ----------
    forest : _Forest
    part, size, iu, iv : (C,) int
        Each leaf's patch, edge length and lower corner in lattice units.

    Returns
    -------
    ring_u, ring_v : (C, 8) int
        Corner, edge midpoint, corner, … of each leaf's boundary.
    present : (C, 8) bool
        The ring's points that are mesh vertices: the corners, and the midpoints where a
        smaller neighbour has a corner (a hanging vertex).
    hanging : (C,) bool
        Leaves with a hanging vertex.
    """
    half = size // 2
    ring_u = np.stack([iu, iu + half, iu + size, iu + size, iu + size, iu + half, iu, iu], 1)
    ring_v = np.stack([iv, iv, iv, iv + half, iv + size, iv + size, iv + size, iv + half], 1)
    ring_part = np.repeat(part, 8)
    ring_key = (
        forest.canonical(ring_part, ring_u.ravel(), ring_v.ravel()) + ring_part * forest.stride + 4
    ).reshape(ring_u.shape)
    corner_keys = np.unique(ring_key[:, _RING_CORNERS])
    present = _RING_CORNERS[None, :] | (np.isin(ring_key, corner_keys) & (size[:, None] > 1))
    hanging = (present & ~_RING_CORNERS[None, :]).any(axis=1)
    return ring_u, ring_v, present, hanging


def _leaf_faces(ring_u, ring_v, present, hanging, centre_u, centre_v):
    """The faces of the leaves as runs of lattice corners, leaf by leaf kind.

    A leaf without hanging vertices is one quad (poles may collapse it to a triangle later);
    one with hanging vertices is a fan of triangles from its centre (``centre_u``,
    ``centre_v``, (C,) int) through every present boundary vertex.

    Returns
    -------
    corner_u, corner_v : (L,) int
        The corners' lattice parameters.
    corner_cell : (L,) int
        The leaf of each corner.
    sizes : (F,) int
        Corners per face.
    """
    face_u, face_v, face_cell, face_sizes = [], [], [], []
    # Plain cells: one quad.
    plain = np.flatnonzero(~hanging)
    face_u.append(ring_u[plain][:, _RING_CORNERS].ravel())
    face_v.append(ring_v[plain][:, _RING_CORNERS].ravel())
    face_cell.append(np.repeat(plain, 4))
    face_sizes.append(np.full(plain.size, 4))
    # Cells with hanging vertices: the fans.
    fanned = np.flatnonzero(hanging)
    centre_u, centre_v = centre_u[fanned], centre_v[fanned]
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
    return (
        np.concatenate(face_u),
        np.concatenate(face_v),
        np.concatenate(face_cell),
        np.concatenate(face_sizes),
    )


def _face_starts(sizes):
    """(F,) int: the index of each face's first corner, for (F,) corner counts ``sizes``."""
    starts = np.zeros(sizes.size, dtype=np.int64)
    np.cumsum(sizes[:-1], out=starts[1:])
    return starts


def _collapsed_corners(keys, sizes):
    """Corners to keep, (L,) bool, and the faces' new sizes (F′,) after a pole collapse.

    A corner repeating the one before it (the same vertex key, at a pole) is dropped, then the
    faces left with fewer than 3 corners.
    """
    starts = _face_starts(sizes)
    face_of = np.repeat(np.arange(sizes.size), sizes)
    previous = np.roll(np.arange(keys.size), 1)
    previous[starts] = starts + sizes - 1
    keep = keys != keys[previous]
    sizes = np.bincount(face_of[keep], minlength=sizes.size)
    good_face = sizes >= 3
    keep &= good_face[face_of]
    return keep, sizes[good_face]


def _face_normals_at_corners(forest, corner_part, corner_u, corner_v, local, sizes):
    """Corner parameters and exact normals from each face's own (unwrapped) parameters.

    A corner on a pole takes its face's centre u (v) so that the limit normal belongs to that
    face. One evaluation is made per distinct (patch, u, v): corners of one vertex off the
    poles and seams share their parameters exactly; every pole corner has its own.

    Returns
    -------
    u, v : (L,) float
        The corners' parameters.
    corner_normals : (L, 3) float
    """
    u, v = forest.params(corner_part, corner_u.astype(np.float64), corner_v.astype(np.float64))
    starts = _face_starts(sizes)
    face_mean_u = np.add.reduceat(u, starts) / sizes
    face_mean_v = np.add.reduceat(v, starts) / sizes
    face_of = np.repeat(np.arange(sizes.size), sizes)
    on_v_pole = (local <= -1) & (local >= -2)
    on_u_pole = local <= -3
    normal_u = np.where(on_v_pole, face_mean_u[face_of], u)
    normal_v = np.where(on_u_pole, face_mean_v[face_of], v)
    grid = (corner_part * (forest.nu.max() + 1) + corner_u) * (forest.nv.max() + 1) + corner_v
    pole = on_v_pole | on_u_pole
    grid = np.where(pole, -1 - np.arange(grid.size), grid)
    _, distinct, again = np.unique(grid, return_index=True, return_inverse=True)
    corner_normals = forest.normal(corner_part[distinct], normal_u[distinct], normal_v[distinct])[
        again.reshape(-1)
    ]
    return u, v, corner_normals


def _build_mesh(forest, part, level, i, j):
    """Faces of the balanced leaves, welded through each patch's topology.

    Returns
    -------
    mesh : PolyMesh
        Faces grouped by patch (``face_parts``), each patch's faces in leaf order.
    face_cell : (F,) int
        The leaf each face belongs to.
    corner_params : (L, 2) float
        Each corner's (u, v) in its face's own, unwrapped parameters.
    corner_part : (L,) int
    """
    # Step 1: the faces of the leaves, as runs of lattice corners.
    size = forest.cell_size(level)
    iu, iv = i * size, j * size
    half = size // 2
    ring_u, ring_v, present, hanging = _cell_rings(forest, part, size, iu, iv)
    corner_u, corner_v, corner_cell, sizes = _leaf_faces(
        ring_u, ring_v, present, hanging, iu + half, iv + half
    )
    if len(forest.patches) > 1:
        # Group the faces by patch, keeping each patch's own order.
        starts = _face_starts(sizes)
        order = np.argsort(part[corner_cell[starts]], kind="stable")
        corners = _ranges(starts[order], sizes[order])
        corner_u, corner_v, corner_cell = corner_u[corners], corner_v[corners], corner_cell[corners]
        sizes = sizes[order]
    corner_part = part[corner_cell]
    local = forest.canonical(corner_part, corner_u, corner_v)
    keys = local + corner_part * forest.stride + 4
    # Step 2: drop corners repeated by a pole collapse, then faces left with fewer than 3.
    keep, sizes = _collapsed_corners(keys, sizes)
    corner_u, corner_v, keys, local, corner_cell, corner_part = (
        corner_u[keep],
        corner_v[keep],
        keys[keep],
        local[keep],
        corner_cell[keep],
        corner_part[keep],
    )
    # Step 3: weld corners of one key into one vertex, evaluated at its first corner.
    unique_keys, corner_verts = np.unique(keys, return_inverse=True)
    first = np.zeros(unique_keys.size, dtype=np.int64)
    first[corner_verts[::-1]] = np.arange(corner_verts.size)[::-1]
    vertex_part = corner_part[first]
    vertex_u, vertex_v = forest.params(vertex_part, corner_u[first], corner_v[first])
    vertices = forest.point(vertex_part, vertex_u, vertex_v)
    # Step 4: corner parameters, normals and uvs.
    u, v, corner_normals = _face_normals_at_corners(
        forest, corner_part, corner_u, corner_v, local, sizes
    )
    uvs = np.stack([corner_u / forest.nu[corner_part], corner_v / forest.nv[corner_part]], axis=1)
    face_cell_index = corner_cell[_face_starts(sizes)]
    mesh = PolyMesh(
        vertices=vertices,
        face_sizes=sizes,
        corner_verts=corner_verts,
        corner_normals=corner_normals,
        corner_uvs=uvs,
        face_parts=part[face_cell_index],
    )
    return mesh, face_cell_index, np.stack([u, v], axis=1), corner_part


def foot_point_distance(surface, points, u, v, topology):
    """Distance from (M, 3) points to the surface by Gauss–Newton from parameters (u, v).

    The projected point lies on the surface, so the distance to it bounds the true distance
    from above; the better of the start and the projection is returned, (M,).
    """
    points = np.asarray(points, dtype=np.float64)
    forest = _Forest([surface], [topology])
    return foot_point_distances(
        forest,
        np.zeros(points.shape[0], dtype=np.int64),
        points,
        np.asarray(u, dtype=np.float64),
        np.asarray(v, dtype=np.float64),
    )


def _normal_turn(mesh):
    """Largest angle between the corner normals at the two ends of any face edge (radians)."""
    starts = mesh.loop_starts
    sizes = mesh.face_sizes
    face_of = np.repeat(np.arange(mesh.face_count), sizes)
    following = starts[face_of] + (np.arange(face_of.size) - starts[face_of] + 1) % sizes[face_of]
    cosine = np.einsum("ij,ij->i", mesh.corner_normals, mesh.corner_normals[following])
    return float(np.arccos(np.clip(cosine, -1.0, 1.0)).max(initial=0.0))


def _tessellate_forest(forest, tolerance, angle_tolerance, max_level, links, names, progress):
    """Refine, conform, mesh, measure and repair; returns (mesh, deviation, leaves)."""

    def report(fraction, stage):
        if progress is not None:
            progress(fraction, stage)

    report(0.0, "refining")
    cells = _initial_leaves(forest, tolerance, angle_tolerance, max_level)
    directed = _directed_links(forest, links)
    # Balance (and conform), mesh, measure; split the cells under failing samples and repeat.
    for repair in range(ADAPTIVE_MAX_REPAIRS + 1):
        # Round r spans [0.3 + 0.6·(1 − 2⁻ʳ), 0.3 + 0.6·(1 − 2⁻ʳ⁻¹)): fractions only grow.
        fraction, share = 0.3 + 0.6 * (1.0 - 0.5**repair), 0.3 * 0.5**repair
        report(fraction, "conforming" if directed is not None else "balancing")
        cells = _conform(forest, cells, directed)
        report(fraction + share / 3.0, "meshing")
        mesh, face_cell, corner_params, corner_part = _build_mesh(forest, *cells)
        report(fraction + 2.0 * share / 3.0, "measuring")
        deviation = measure_cells(forest, mesh, corner_params, corner_part, tolerance)
        failing = np.zeros(cells[0].size, dtype=bool)
        failing[face_cell[deviation > tolerance]] = True
        failing &= cells[1] < max_level
        if not failing.any():
            break
        cells = _split(*cells, failing)
    # A surface undefined (NaN) at some vertices — a user formula with a hole — has no
    # honest mesh of this kind (no trimming at the hole's rim): refused, never NaN vertices.
    undefined = ~np.isfinite(mesh.vertices).all(axis=1)
    if undefined.any():
        raise ValueError(
            f"{names[0]} is undefined "
            f"(NaN) at {int(undefined.sum())} of {undefined.size} mesh vertices: "
            f"surfaces with holes cannot be tessellated; restrict the domain to "
            f"where the surface is defined"
        )
    # The deviation of each patch; the first one still above the tolerance fails.
    per_part = np.zeros(len(forest.patches))
    np.maximum.at(per_part, mesh.face_parts, deviation)
    too_far = np.flatnonzero(per_part > tolerance)
    if too_far.size:
        raise ValueError(
            f"tolerance {tolerance:g} is too small for {names[too_far[0]]}: "
            f"the deepest level ({max_level}) reaches {per_part[too_far[0]]:g}"
        )
    mesh.tolerance = tolerance
    mesh.max_deviation = float(deviation.max(initial=0.0))
    mesh.segments = {
        "leaves": int(cells[1].size),
        "max_level": int(cells[1].max()),
        "max_normal_turn": _normal_turn(mesh),
    }
    return mesh


def _check_options(angle_tolerance, max_level):
    """Refuse bad angle tolerances and levels with a ValueError naming the argument.

    Angles must lie in (0, π] and levels at most ``ADAPTIVE_MAX_LEVEL_LIMIT`` (each level
    quadruples the cells).
    """
    from ..tolerances import ADAPTIVE_MAX_LEVEL_LIMIT

    try:
        angle = float(angle_tolerance)
    except (TypeError, ValueError):
        angle = np.nan
    if isinstance(angle_tolerance, (bool, str, bytes)) or not (0.0 < angle <= np.pi):
        raise ValueError(
            f"angle_tolerance must be an angle in (0, π] radians, got {angle_tolerance!r}"
        )
    if (
        isinstance(max_level, bool)
        or not isinstance(max_level, (int, np.integer))
        or not 0 <= max_level <= ADAPTIVE_MAX_LEVEL_LIMIT
    ):
        raise ValueError(
            f"max_level must be an integer from 0 to {ADAPTIVE_MAX_LEVEL_LIMIT}, got {max_level!r}"
        )
    return angle, int(max_level)


def tessellate_parametric(
    surface,
    tolerance,
    angle_tolerance=ADAPTIVE_ANGLE_TOLERANCE,
    max_level=ADAPTIVE_MAX_LEVEL,
    progress=None,
):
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
    progress : callable or None
        Called as ``progress(fraction, stage)`` between the steps — ``fraction`` a float in
        [0, 1] that only grows, ``stage`` one of 'refining', 'balancing', 'conforming',
        'meshing', 'measuring', 'done' — for a caller that shows progress.

    Returns
    -------
    PolyMesh
        ``segments`` holds the leaf count, the deepest level used and ``max_normal_turn``, the
        largest angle between the corner normals of the two ends of any mesh edge.

    Raises
    ------
    ValueError
        If ``angle_tolerance`` is not in (0, π] or ``max_level`` not an integer from 0 to
        ``ADAPTIVE_MAX_LEVEL_LIMIT``.
    """
    angle_tolerance, max_level = _check_options(angle_tolerance, max_level)
    forest = _Forest([surface], [_Topology(surface, max_level)])
    mesh = _tessellate_forest(
        forest, tolerance, angle_tolerance, max_level, [], [type(surface).__name__], progress
    )
    if progress is not None:
        progress(1.0, "done")
    return mesh


def tessellate_patches(
    patches,
    tolerance,
    angle_tolerance=ADAPTIVE_ANGLE_TOLERANCE,
    max_level=ADAPTIVE_MAX_LEVEL,
    progress=None,
):
    """One watertight mesh of several patches that share border curves (e.g. the teapot).

    Each patch gets its own adaptive quadtree (all refined together). Sides lying on the same
    curve (found by evaluating the patches, in either direction) are then conformed: a border
    cell is split wherever the patch across has a vertex inside its side, and balance and
    conformance are repeated until both sides of every shared curve carry the same vertices,
    which are welded by position. Interiors stay adaptive; ``face_parts`` holds the patch index.

    Parameters
    ----------
    patches : list of ParametricSurface
    tolerance, angle_tolerance, max_level, progress
        As for ``tessellate_parametric``.

    Returns
    -------
    PolyMesh
        ``segments`` also holds the patch count and the number of shared sides.
    """
    angle_tolerance, max_level = _check_options(angle_tolerance, max_level)
    patches = list(patches)
    topologies = _topologies(patches, max_level)
    forest = _Forest(patches, topologies)
    links = _shared_sides(patches, topologies)
    merged = _tessellate_forest(
        forest,
        tolerance,
        angle_tolerance,
        max_level,
        links,
        [f"patch {index}" for index in range(len(patches))],
        progress,
    )
    # Weld the shared sides' vertices, which are the same points evaluated on both patches.
    size = float(np.abs(merged.vertices).max(initial=1.0))
    quantum = SEAM_RELATIVE_DISTANCE * size
    keys = np.round(merged.vertices / quantum).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    merged.vertices = merged.vertices[first]
    merged.corner_verts = inverse.reshape(-1)[merged.corner_verts]
    merged.segments = {"patches": len(patches), "shared_sides": len(links), **merged.segments}
    if progress is not None:
        progress(1.0, "done")
    return merged
