"""A bounding volume hierarchy over axis-aligned boxes, built and traversed in whole arrays.

Build: binned surface-area heuristic (Wald 2007, "On fast construction of SAH-based bounding
volume hierarchies"; PBRT-v4 §7.3.2), one tree level at a time for every node of the level at
once, so the Python loop runs over levels (about log₂ n of them), never over nodes.

Traversal: a frontier of (ray, node) pairs for the whole batch (the breadth-first "ray stream"
of Wald, Benthin and Boulos 2007, here in NumPy): every step tests all pairs against their
nodes' boxes, replaces the inner nodes that survive by their two children and emits the
primitives of the leaves, with the distance at which the ray enters the leaf's box.

Conservative by construction: boxes are widened by their own rounding when built
(``BVH_BOX_ROUNDINGS``) and the slab test's far distance is stretched by 2γ₃ (PBRT-v4 §6.8.2,
"Robust ray–bounds intersections"), so a ray that crosses an exact box is never rejected; a ray
lying in a slab's boundary plane (0·∞ in the slab test) keeps that slab unbounded.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..tolerances import BVH_BINS, BVH_BOX_ROUNDINGS, BVH_LEAF_SIZE, gamma


@dataclass
class TraversalCounts:
    """What one traversal cost: box tests of (ray, node) pairs and the leaf pairs it emitted."""

    node_tests: int = 0
    leaf_pairs: int = 0


def widen_boxes(
    lo: ArrayLike, hi: ArrayLike, roundings: int = BVH_BOX_ROUNDINGS
) -> tuple[np.ndarray, np.ndarray]:
    """Boxes grown by the rounding of their own corners: γₙ·max(|lo|, |hi|) on every side.

    Parameters
    ----------
    lo, hi : (n, 3) float
        Corners computed in floating point (e.g. mapped by a matrix).

    Returns
    -------
    lo, hi : (n, 3) float
    """
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    margin = gamma(roundings) * np.maximum(np.abs(lo), np.abs(hi))
    return lo - margin, hi + margin


def _surface_area(lo, hi):
    extent = np.maximum(hi - lo, 0.0)
    return 2.0 * (
        extent[..., 0] * extent[..., 1]
        + extent[..., 1] * extent[..., 2]
        + extent[..., 2] * extent[..., 0]
    )


def _segments(starts, counts):
    """Positions start..start+count−1 of every segment, concatenated, and their segment id."""
    total = int(counts.sum())
    segment = np.repeat(np.arange(counts.size), counts)
    offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    return np.repeat(starts, counts) + offsets, segment


class BVH:
    """A binary BVH over n boxes.

    Parameters
    ----------
    lo, hi : (n, 3) float
        Finite primitive boxes (widened by the caller for any rounding of their own).
    leaf_size : int
        Most primitives per leaf (``BVH_LEAF_SIZE``).
    bins : int
        SAH bins per axis (``BVH_BINS``).

    Attributes
    ----------
    node_lo, node_hi : (m, 3) float
        Node boxes.
    node_left : (m,) int
        Index of the left child (the right one follows it); −1 for a leaf.
    node_start, node_count : (m,) int
        A leaf's primitives: ``order[start:start + count]``.
    order : (n,) int
        Primitive indices, grouped by leaf.
    depth : int
        Levels of the tree.
    """

    def __init__(
        self, lo: ArrayLike, hi: ArrayLike, leaf_size: int = BVH_LEAF_SIZE, bins: int = BVH_BINS
    ) -> None:
        lo = np.asarray(lo, dtype=np.float64).reshape(-1, 3)
        hi = np.asarray(hi, dtype=np.float64).reshape(-1, 3)
        if lo.shape != hi.shape:
            raise ValueError(f"lo and hi must have the same shape, got {lo.shape} and {hi.shape}")
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            raise ValueError("BVH boxes must be finite (keep unbounded surfaces out of the tree)")
        if int(leaf_size) < 1:
            raise ValueError(f"leaf_size must be a positive integer, got {leaf_size!r}")
        self.leaf_size, self.bins = int(leaf_size), int(bins)
        self.prim_lo, self.prim_hi = lo, hi
        self._build(lo, hi)
        # Component rows (3, ·) for the traversal's gathers.
        self._node_lo, self._node_hi = (
            np.ascontiguousarray(self.node_lo.T),
            np.ascontiguousarray(self.node_hi.T),
        )
        self._prim_lo, self._prim_hi = np.ascontiguousarray(lo.T), np.ascontiguousarray(hi.T)

    def __len__(self):
        return self.order.size

    # -- build ---------------------------------------------------------------------------------
    def _build(self, lo, hi):
        count = lo.shape[0]
        centroid = 0.5 * (lo + hi)
        order = np.arange(count)
        node_lo, node_hi, node_left, node_start, node_count = [], [], [], [], []
        # The current level: node ids, and each node's range in ``order``.
        level_ids = np.array([0])
        level_start = np.array([0])
        level_count = np.array([count])
        next_id, depth = 1, 0
        node_left = np.full(max(2 * count, 1), -1, dtype=np.int64)
        node_start = np.zeros(max(2 * count, 1), dtype=np.int64)
        node_count = np.zeros(max(2 * count, 1), dtype=np.int64)
        node_lo = np.zeros((max(2 * count, 1), 3))
        node_hi = np.zeros((max(2 * count, 1), 3))
        if count == 0:
            node_lo[0], node_hi[0] = np.inf, -np.inf
        while level_ids.size and count:
            depth += 1
            positions, segment = _segments(level_start, level_count)
            members = order[positions]
            firsts = np.cumsum(level_count) - level_count
            # Node boxes of the whole level at once (each node's range is contiguous).
            node_lo[level_ids] = np.minimum.reduceat(lo[members], firsts, axis=0)
            node_hi[level_ids] = np.maximum.reduceat(hi[members], firsts, axis=0)
            node_start[level_ids] = level_start
            node_count[level_ids] = level_count
            split = level_count > self.leaf_size
            if not split.any():
                break
            # Only the nodes that split go on; their members' positions, in node order.
            split_nodes = np.flatnonzero(split)
            positions, segment = _segments(level_start[split_nodes], level_count[split_nodes])
            members = order[positions]
            goes_right, sort_value = self._partition(
                centroid[members], lo[members], hi[members], segment, level_count[split_nodes]
            )
            permutation = np.lexsort((sort_value, goes_right, segment))
            order[positions] = members[permutation]
            goes_right = goes_right[permutation]
            left_count = level_count[split_nodes] - np.bincount(
                segment, weights=goes_right, minlength=split_nodes.size
            ).astype(np.int64)
            # Median fallback (no SAH split separated the centroids): halve the sorted range.
            stuck = (left_count == 0) | (left_count == level_count[split_nodes])
            left_count = np.where(stuck, level_count[split_nodes] // 2, left_count)
            children = next_id + 2 * np.arange(split_nodes.size)
            next_id += 2 * split_nodes.size
            node_left[level_ids[split_nodes]] = children
            level_ids = np.stack([children, children + 1], axis=1).ravel()
            starts = level_start[split_nodes]
            level_start = np.stack([starts, starts + left_count], axis=1).ravel()
            level_count = np.stack(
                [left_count, level_count[split_nodes] - left_count], axis=1
            ).ravel()
        used = max(next_id, 1)
        self.node_lo, self.node_hi = node_lo[:used], node_hi[:used]
        self.node_left = node_left[:used]
        self.node_start, self.node_count = node_start[:used], node_count[:used]
        self.order, self.depth = order, depth

    def _partition(self, centroid, lo, hi, segment, counts):
        """Binned SAH for every splitting node: (goes_right (k,) bool, sort value (k,) float).

        For each node, axis and one of ``bins − 1`` planes between the bins of the centroids'
        extent, the SAH cost count_left·area_left + count_right·area_right; the cheapest plane
        wins. Where every centroid falls in one bin (coincident centres) no plane separates
        them: goes_right is all False and the caller halves the node by the sort value (the
        centroid along the node's widest axis).
        """
        nodes, bins = counts.size, self.bins
        c_lo = np.minimum.reduceat(centroid, np.cumsum(counts) - counts, axis=0)
        c_hi = np.maximum.reduceat(centroid, np.cumsum(counts) - counts, axis=0)
        extent = c_hi - c_lo
        with np.errstate(divide="ignore", invalid="ignore"):
            scaled = (centroid - c_lo[segment]) / extent[segment] * bins
        bin_index = np.clip(np.nan_to_num(scaled, nan=0.0, posinf=0.0), 0, bins - 1).astype(
            np.int64
        )  # (k, 3)
        # Per (node, axis, bin): count and box of the primitives whose centroid falls in it.
        key = (segment[:, None] * 3 + np.arange(3)) * bins + bin_index  # (k, 3)
        cells = nodes * 3 * bins
        bin_count = np.bincount(key.ravel(), minlength=cells).reshape(nodes, 3, bins)
        bin_lo = np.full((cells, 3), np.inf)
        bin_hi = np.full((cells, 3), -np.inf)
        np.minimum.at(bin_lo, key.ravel(), np.repeat(lo, 3, axis=0))
        np.maximum.at(bin_hi, key.ravel(), np.repeat(hi, 3, axis=0))
        bin_lo = bin_lo.reshape(nodes, 3, bins, 3)
        bin_hi = bin_hi.reshape(nodes, 3, bins, 3)
        # Sweep from both sides: planes s = 1..bins−1 put bins [0, s) left and [s, bins) right.
        left_count = np.cumsum(bin_count, axis=2)[..., :-1]
        right_count = np.cumsum(bin_count[..., ::-1], axis=2)[..., ::-1][..., 1:]
        left_area = _surface_area(
            np.minimum.accumulate(bin_lo, axis=2), np.maximum.accumulate(bin_hi, axis=2)
        )[..., :-1]
        right_area = _surface_area(
            np.minimum.accumulate(bin_lo[:, :, ::-1], axis=2)[:, :, ::-1],
            np.maximum.accumulate(bin_hi[:, :, ::-1], axis=2)[:, :, ::-1],
        )[..., 1:]
        with np.errstate(invalid="ignore"):
            cost = left_count * left_area + right_count * right_area
        cost = np.where((left_count > 0) & (right_count > 0), cost, np.inf)
        best = np.argmin(cost.reshape(nodes, -1), axis=1)
        best_axis, best_plane = best // (bins - 1), best % (bins - 1) + 1
        valid = np.isfinite(cost.reshape(nodes, -1)[np.arange(nodes), best])
        axis = best_axis[segment]
        goes_right = valid[segment] & (
            bin_index[np.arange(segment.size), axis] >= best_plane[segment]
        )
        widest = np.argmax(extent, axis=1)[segment]
        sort_value = centroid[np.arange(segment.size), np.where(valid[segment], axis, widest)]
        return goes_right, sort_value

    # -- traversal -----------------------------------------------------------------------------
    def candidates(
        self,
        origins: np.ndarray,
        directions: np.ndarray,
        t_min: np.ndarray,
        t_max: np.ndarray,
        counts: TraversalCounts | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every (ray, primitive) pair whose ray segment crosses the primitive's leaf box.

        Parameters
        ----------
        origins, directions : (N, 3) float
        t_min, t_max : (N,) float
            The ray ranges; a box is kept when the ray is inside it anywhere in
            [t_min, t_max] (closed, conservatively).
        counts : TraversalCounts, optional
            Incremented with the box tests made and the pairs emitted.

        Returns
        -------
        ray, primitive : (P,) int
        t_enter : (P,) float
            Where the ray enters the leaf's box (≥ t_min, lowered by the slab test's rounding):
            no point of the primitive's box lies on the ray before it.
        """
        ray = np.arange(origins.shape[0])
        node = np.zeros(ray.size, dtype=np.int64)
        components = _RayComponents(origins, directions)
        out_ray, out_prim, out_t = [], [], []
        if self.order.size == 0:
            ray = ray[:0]
        while ray.size:
            keep, near, _ = _slab(
                components,
                ray,
                self._node_lo[:, node],
                self._node_hi[:, node],
                t_min[ray],
                t_max[ray],
            )
            if counts is not None:
                counts.node_tests += int(ray.size)
            ray, node, near = ray[keep], node[keep], near[keep]
            left = self.node_left[node]
            leaf = left < 0
            if leaf.any():
                # Each primitive of a reached leaf against its own box: pairs are box crossings.
                pair_ray, prim, enter = self._leaf_crossings(
                    components, ray[leaf], node[leaf], t_min, t_max, counts
                )
                out_ray.append(pair_ray)
                out_prim.append(prim)
                out_t.append(enter)
            inner = ~leaf
            ray = np.repeat(ray[inner], 2)
            node = (left[inner][:, None] + np.array([0, 1])).ravel()
        if not out_ray:
            empty = np.zeros(0, dtype=np.int64)
            return empty, empty, np.zeros(0)
        ray, prim, t_enter = (
            np.concatenate(out_ray),
            np.concatenate(out_prim),
            np.concatenate(out_t),
        )
        if counts is not None:
            counts.leaf_pairs += int(ray.size)
        return ray, prim, t_enter

    def _leaf_crossings(self, components, leaf_ray, leaf_node, t_min, t_max, counts):
        """The (ray, primitive) pairs of reached leaves whose primitive box the ray crosses.

        Parameters
        ----------
        components : _RayComponents
            The N rays.
        leaf_ray, leaf_node : (L,) int
            The rays that reached a leaf, and the leaf.
        t_min, t_max : (N,) float
        counts : TraversalCounts or None
            Incremented with the box tests made.

        Returns
        -------
        ray, primitive : (P,) int
        t_enter : (P,) float
        """
        slots, pair = _segments(self.node_start[leaf_node], self.node_count[leaf_node])
        pair_ray, prim = leaf_ray[pair], self.order[slots]
        crossing, enter, _ = _slab(
            components,
            pair_ray,
            self._prim_lo[:, prim],
            self._prim_hi[:, prim],
            t_min[pair_ray],
            t_max[pair_ray],
        )
        if counts is not None:
            counts.node_tests += int(pair_ray.size)
        return pair_ray[crossing], prim[crossing], enter[crossing]

    def nearest_first(
        self,
        origins: np.ndarray,
        directions: np.ndarray,
        t_min: np.ndarray,
        t_limit: np.ndarray,
        counts: TraversalCounts | None = None,
    ) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """Walk the tree for every ray at once, nearest child first, pruned by ``t_limit``.

        A generator of leaf batches for nearest-hit queries: each ray keeps its own stack (the
        depth-first, near-child-first order of PBRT-v4 §7.3.5, here one node per ray per step,
        as in the "while-while" traversal of Aila and Laine 2009). The caller intersects each
        batch and lowers ``t_limit`` in place where it finds hits; nodes entered beyond a ray's
        current ``t_limit`` are then skipped, so a ray that hits stops walking.

        Parameters
        ----------
        origins, directions : (N, 3) float
        t_min : (N,) float
        t_limit : (N,) float
            The ray ranges' ends, **read on every step**: lower them in place to prune.
        counts : TraversalCounts, optional

        Yields
        ------
        ray, primitive : (P,) int
        t_enter : (P,) float
            Pairs whose primitive box the ray crosses before ``t_limit``.
        last : (P,) bool
            Whether the ray's walk ends with this leaf (nothing left on its stack): a hit found
            among this batch's pairs of that ray is then its nearest, whatever comes later.
        """
        count = origins.shape[0]
        if self.order.size == 0 or count == 0:
            return
        components = _RayComponents(origins, directions)
        if self.node_left[0] < 0:
            # The root is a leaf (a scene of a few instances): one batch, nothing after it.
            yield from self._root_leaf_pairs(components, count, t_min, t_limit, counts)
            return
        # Each ray's walk state: its current node and the stack of far children it left.
        depth = self.depth + 2
        stack, stack_t, pointer, current, current_t, active = self._start_walk(
            components, count, depth, t_min, t_limit, counts
        )
        # NumPy note: np.take and np.compress are used below instead of fancy and boolean
        # indexing, measured 3.7x (take along an axis of (3, m) rows) and 5x (compress) faster
        # for these array sizes; the results are the same elements.
        take, compress = np.take, np.compress
        while active.size:
            # Rays without a current node pop one from their stack.
            node = take(current, active)
            popping = node < 0
            if popping.any():
                rows = compress(popping, active)
                row_pointer = take(pointer, rows) - 1
                pointer[rows] = row_pointer
                slot = rows * depth + row_pointer
                current[rows] = take(stack, slot)
                current_t[rows] = take(stack_t, slot)
                node = take(current, active)
            # Skip the node where a hit nearer than its entry is known.
            live = take(current_t, active) <= take(t_limit, active)
            current[active] = -1
            ray = compress(live, active)
            node = compress(live, node)
            left = take(self.node_left, node)
            leaf = left < 0
            if leaf.any():
                leaf_ray, leaf_node = compress(leaf, ray), compress(leaf, node)
                slots, pair = _segments(
                    take(self.node_start, leaf_node), take(self.node_count, leaf_node)
                )
                pair_ray, prim = take(leaf_ray, pair), take(self.order, slots)
                hit, enter, _ = _slab(
                    components,
                    pair_ray,
                    take(self._prim_lo, prim, axis=1),
                    take(self._prim_hi, prim, axis=1),
                    take(t_min, pair_ray),
                    take(t_limit, pair_ray),
                )
                if counts is not None:
                    counts.node_tests += int(pair_ray.size)
                    counts.leaf_pairs += int(hit.sum())
                if hit.any():
                    # A ray whose stack is empty meets nothing after this leaf.
                    hit_ray = compress(hit, pair_ray)
                    yield (
                        hit_ray,
                        compress(hit, prim),
                        compress(hit, enter),
                        take(pointer, hit_ray) == 0,
                    )
                inner = ~leaf
                ray, left = compress(inner, ray), compress(inner, left)
            if ray.size:
                # Both children against the ray's components, gathered once for the two.
                o = [take(row, ray) for row in components.origin]
                inv = [take(row, ray) for row in components.inverse]
                fix = components.any_parallel and bool(take(components.parallel, ray).any())
                lo_t, hi_t = take(t_min, ray), take(t_limit, ray)
                right = left + 1
                hit_a, t_a, _ = _slab_gathered(
                    o,
                    inv,
                    take(self._node_lo, left, axis=1),
                    take(self._node_hi, left, axis=1),
                    lo_t,
                    hi_t,
                    fix,
                )
                hit_b, t_b, _ = _slab_gathered(
                    o,
                    inv,
                    take(self._node_lo, right, axis=1),
                    take(self._node_hi, right, axis=1),
                    lo_t,
                    hi_t,
                    fix,
                )
                if counts is not None:
                    counts.node_tests += 2 * int(ray.size)
                # The nearer child hit becomes the current node; the farther, if both hit,
                # waits on the stack.
                b_first = hit_b & (~hit_a | (t_b < t_a))
                near_node = np.where(b_first, right, left)
                near_t = np.where(b_first, t_b, t_a)
                any_hit = hit_a | hit_b
                rows = compress(any_hit, ray)
                current[rows] = compress(any_hit, near_node)
                current_t[rows] = compress(any_hit, near_t)
                both = hit_a & hit_b
                if both.any():
                    rows = compress(both, ray)
                    far_node = compress(both, np.where(b_first, left, right))
                    far_t = compress(both, np.where(b_first, t_a, t_b))
                    row_pointer = take(pointer, rows)
                    slot = rows * depth + row_pointer
                    stack[slot] = far_node
                    stack_t[slot] = far_t
                    pointer[rows] = row_pointer + 1
            # Rays go on while they have a current node or a stacked one.
            active = compress((take(current, active) >= 0) | (take(pointer, active) > 0), active)

    def _root_leaf_pairs(self, components, count, t_min, t_limit, counts):
        """The one batch of a tree whose root is a leaf: every ray against each primitive.

        Every ray's segment is tested against each of the root's primitives' boxes; nothing is
        left to walk after them, so every pair is its ray's last.

        Parameters
        ----------
        components : _RayComponents
            The rays.
        count : int
            N, their number.
        t_min, t_limit : (N,) float
        counts : TraversalCounts or None

        Yields
        ------
        ray, primitive : (P,) int
        t_enter : (P,) float
        last : (P,) bool
            All True.
        """
        prims = self.order[: self.node_count[0]]
        ray = np.tile(np.arange(count), prims.size)
        prim = np.repeat(prims, count)
        hit, enter, _ = _slab(
            components,
            ray,
            self._prim_lo[:, prim],
            self._prim_hi[:, prim],
            t_min[ray],
            t_limit[ray],
        )
        if counts is not None:
            counts.node_tests += int(ray.size)
            counts.leaf_pairs += int(hit.sum())
        if prims.size > 1:
            order = np.argsort(ray[hit], kind="stable")
            ray, prim, enter = ray[hit][order], prim[hit][order], enter[hit][order]
        else:
            ray, prim, enter = ray[hit], prim[hit], enter[hit]
        if ray.size:
            yield ray, prim, enter, np.ones(ray.size, dtype=bool)

    def _start_walk(self, components, count, depth, t_min, t_limit, counts):
        """The walk's state before its first step: the rays that cross the root's box.

        Each ray holds its current node (−1: take the next from its stack) and a stack of the
        far children it left for later, as one flat array: entry k of ray r at r·depth + k.
        The near child becomes the current node directly (no push and pop for it).

        Parameters
        ----------
        components : _RayComponents
            The rays.
        count : int
            N, their number.
        depth : int
            Stack entries per ray (the tree's depth and a margin).
        t_min, t_limit : (N,) float
        counts : TraversalCounts or None

        Returns
        -------
        stack : (N · depth,) int
        stack_t : (N · depth,) float
            The stacked nodes and the t where their ray enters them.
        pointer : (N,) int
            Each ray's stack size.
        current : (N,) int
            Each ray's current node: the root where the ray crosses its box, else −1.
        current_t : (N,) float
            Where the ray enters its current node.
        active : (A,) int
            The rays with a node to visit.
        """
        stack = np.zeros(count * depth, dtype=np.int64)
        stack_t = np.zeros(count * depth)
        pointer = np.zeros(count, dtype=np.int64)
        current = np.full(count, -1, dtype=np.int64)
        current_t = np.zeros(count)
        everyone = np.arange(count)
        crosses, enter, _ = _slab(
            components,
            everyone,
            self._node_lo[:, np.zeros(count, int)],
            self._node_hi[:, np.zeros(count, int)],
            t_min,
            t_limit,
        )
        if counts is not None:
            counts.node_tests += count
        active = np.flatnonzero(crosses)
        current[active] = 0
        current_t[active] = enter[active]
        return stack, stack_t, pointer, current, current_t, active


class _RayComponents:
    """Origins and inverse directions as contiguous component arrays (x, y, z rows).

    Also which rays have an infinite inverse component (a zero or subnormal direction
    component), the only rays for which the slab test can meet 0·∞.
    """

    def __init__(self, origins, directions):
        self.origin = np.ascontiguousarray(origins.T)
        with np.errstate(divide="ignore", over="ignore"):
            self.inverse = np.ascontiguousarray((1.0 / directions).T)
        self.parallel = ~np.isfinite(self.inverse).all(axis=0)
        self.any_parallel = bool(self.parallel.any())


def slab_crossings(
    origins: np.ndarray,
    directions: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    t_min: np.ndarray,
    t_max: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hierarchy's robust slab test for K (ray, box) pairs.

    For callers with boxes of their own (a deformed surface's pieces).

    Parameters
    ----------
    origins, directions : (K, 3) float
    lo, hi : (K, 3) float
        Each pair's box.
    t_min, t_max : (K,) float

    Returns
    -------
    crosses : (K,) bool
        Whether the segment [t_min, t_max] meets the closed box (conservatively).
    t_enter, t_exit : (K,) float
        Where the ray enters (≥ t_min, lowered for rounding) and leaves (raised for rounding,
        not limited by t_max) the box.
    """
    components = _RayComponents(origins, directions)
    return _slab(
        components,
        np.arange(origins.shape[0]),
        np.ascontiguousarray(lo.T),
        np.ascontiguousarray(hi.T),
        t_min,
        t_max,
    )


def _slab(rays, ray, lo, hi, t_min, t_max):
    """The robust slab test of K rays against K boxes.

    Parameters
    ----------
    rays : _RayComponents
    ray : (K,) int
        Indices into ``rays``.
    lo, hi : (3, K) float
        The boxes as component rows.
    t_min, t_max : (K,) float

    Returns
    -------
    crosses : (K,) bool
    t_enter, t_exit : (K,) float
    """
    fix = rays.any_parallel and bool(np.take(rays.parallel, ray).any())
    return _slab_gathered(
        [np.take(row, ray) for row in rays.origin],
        [np.take(row, ray) for row in rays.inverse],
        lo,
        hi,
        t_min,
        t_max,
        fix,
    )


def _slab_gathered(origin, inverse, lo, hi, t_min, t_max, fix):
    """The slab test on gathered ray components (lists of three (K,) arrays).

    The far distance is stretched and the near one shrunk by 2γ₃ of their size, which covers
    the rounding of (lo − o)·(1/d) (PBRT-v4 §6.8.2); 0·∞ (a ray in a slab's boundary plane,
    parallel to it: only where ``fix``) leaves that slab unbounded.
    """
    near = far = None
    for axis in range(3):
        o, inv = origin[axis], inverse[axis]
        with np.errstate(invalid="ignore"):
            t_a = np.subtract(lo[axis], o)
            t_a *= inv
            t_b = np.subtract(hi[axis], o)
            t_b *= inv
        axis_near = np.minimum(t_a, t_b)
        axis_far = np.maximum(t_a, t_b, out=t_b)
        if fix:
            axis_near[np.isnan(axis_near)] = -np.inf
            axis_far[np.isnan(axis_far)] = np.inf
        if near is None:
            near, far = axis_near, axis_far
        else:
            np.maximum(near, axis_near, out=near)
            np.minimum(far, axis_far, out=far)
    widen = 2.0 * gamma(3)
    with np.errstate(invalid="ignore"):
        # ±∞ − ∞ is NaN only for a parallel ray outside its slab (near = +∞): rejected below.
        near -= widen * np.abs(near)
        far += widen * np.abs(far)
        np.maximum(near, t_min, out=near)
        return (near <= far) & (near <= t_max), near, far
