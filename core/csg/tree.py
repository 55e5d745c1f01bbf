"""CSG trees: exact union, intersection and difference of closed solids.

A ray's crossings with each operand are known exactly (:mod:`crossings`), so those of the
combination follow by interval logic along the ray (Roth 1982, "Ray casting for modeling solids";
POV-Ray's ``union``/``intersection``/``difference`` do the same with their inside tests): merge
the operands' crossings in order of t, keep each operand's inside state, and wherever the
combination's state changes the ray crosses the combination's boundary there.

``Difference(a, b, c)`` is ``a ∩ ¬b ∩ ¬c``: a subtracted operand takes part complemented, so its
crossings enter where it leaves, and its outward normal is reversed there — the surface of a hole
faces into the removed part, away from the remaining solid, as an outward normal must.

Coincident faces (a union of two boxes sharing a face, a hole as deep as its block) give
crossings of different operands at the same place, computed with independent rounding. Crossings
whose t lie within each other's error bounds along the ray are one event: the operands' states are
all updated, and the combination changes (or not) once, so no spurious face appears between two
touching solids and no sliver of zero thickness remains. Within such an event the crossing that
gives the hit its geometry is the first in order of (t, operand) among those that moved the
combination's way: deterministic, whatever the rounding.

Every node is itself a closed solid (``closed``, ``contains``, ``intervals``), so trees nest, and
``Instance(node, matrix)`` places a subtree. ``Hits.part`` of a tree's hit is the index of the leaf
operand hit in ``leaves`` (depth first, left to right).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..accel.bvh import slab_crossings, widen_boxes
from ..rays import Hits
from ..surface import HIT_FIELDS, Surface
from ..tolerances import CSG_MAX_CROSSINGS
from .crossings import Crossings, check_solid

if TYPE_CHECKING:
    from ..rays import Rays


def _box_union(boxes):
    return (np.min([lo for lo, _ in boxes], axis=0), np.max([hi for _, hi in boxes], axis=0))


def _box_intersection(boxes):
    return (np.max([lo for lo, _ in boxes], axis=0), np.min([hi for _, hi in boxes], axis=0))


def _tree_of(operand):
    r"""The CSG tree an operand is or places (through ``Instance``\ s), else None."""
    while not isinstance(operand, CSG) and hasattr(operand, "world_from_local"):
        operand = operand.surface
    return operand if isinstance(operand, CSG) else None


def _sorted_crossings(children, operand_of, rays):
    """All operands' crossings side by side, each row sorted by (t, operand).

    A crossing that leaves its operand's state as it was (a tangent touch, a double root found
    once) cannot change the combination: it takes no part in the merge (its t becomes inf).

    Returns
    -------
    order : (N, W) int
        The sorting permutation of each row's columns.
    t_sorted : (N, W) float
    after_sorted : (N, W) bool
        The operand's inside state after each crossing.
    error_sorted : (N, W) float
        Error bounds along the ray, in t units (length over the ray's speed): they decide
        which crossings are one event.
    """
    t = np.concatenate([child.t for child in children], axis=1)
    before = np.concatenate(
        [
            np.concatenate([child.start[:, None], child.after], axis=1)[:, : child.width]
            for child in children
        ],
        axis=1,
    )
    after = np.concatenate([child.after for child in children], axis=1)
    t[after == before] = np.inf
    error = np.concatenate([child.error for child in children], axis=1)
    order = np.lexsort((np.broadcast_to(operand_of, t.shape), t), axis=-1)
    t_sorted = np.take_along_axis(t, order, axis=1)
    after_sorted = np.take_along_axis(after, order, axis=1)
    error_sorted = np.take_along_axis(error, order, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        error_sorted = error_sorted / np.linalg.norm(rays.directions, axis=1)[:, None]
    return order, t_sorted, after_sorted, error_sorted


class CSG(Surface):
    r"""A boolean combination of closed solids.

    The base of :class:`Union`, :class:`Intersection` and :class:`Difference`.

    Parameters
    ----------
    operands : sequence of Surface
        Closed solids (``closed`` true): primitives, ``Instance``\ s of them, other trees.
    complemented : sequence of bool
        Which operands take part complemented (the subtracted ones of a difference).
    everywhere : bool
        The combination: inside where *every* effective operand is (intersection) or where
        *any* is (union).
    max_crossings : int, optional
        Most crossings searched per ray and primitive operand (``CSG_MAX_CROSSINGS``).
    """

    closed = True
    cheap_nearest_t = False

    def __init__(
        self,
        operands: Sequence[Surface],
        complemented: Sequence[bool],
        everywhere: bool,
        max_crossings: int = CSG_MAX_CROSSINGS,
    ) -> None:
        operands = tuple(operands)
        if len(operands) < 1:
            raise ValueError(f"{type(self).__name__} needs at least one operand")
        for index, operand in enumerate(operands):
            check_solid(operand, f"operand {index}")
        whole = isinstance(max_crossings, (int, np.integer)) and not isinstance(max_crossings, bool)
        if not whole or max_crossings < 2:
            raise ValueError(f"max_crossings must be an integer ≥ 2, got {max_crossings!r}")
        self.operands = operands
        self.complemented = np.asarray(complemented, dtype=bool)
        self.everywhere = bool(everywhere)
        self.max_crossings = int(max_crossings)
        # Leaves in depth-first order, and where each operand's leaves start among them.
        self.leaves, self._leaf_offset = [], []
        for operand in operands:
            self._leaf_offset.append(len(self.leaves))
            tree = _tree_of(operand)
            self.leaves.extend(tree.leaves if tree is not None else [operand])
        self._leaf_offset = np.asarray(self._leaf_offset, dtype=np.int64)
        self._is_tree = np.array([_tree_of(operand) is not None for operand in operands])

    def __repr__(self):
        return f"{type(self).__name__}({', '.join(map(repr, self.operands))})"

    # -- point queries -----------------------------------------------------------------------
    def _combine(self, inside):
        """(N,) combination of (N, m) operand states (complements applied)."""
        effective = inside ^ self.complemented
        return effective.all(axis=1) if self.everywhere else effective.any(axis=1)

    def contains(self, points: ArrayLike) -> np.ndarray:
        """(N,) bool: inside or on the combination (each operand's ``contains``, combined)."""
        points = np.asarray(points, dtype=np.float64)
        inside = np.stack([operand.contains(points) for operand in self.operands], axis=1)
        return self._combine(inside)

    # -- ray queries -----------------------------------------------------------------------------
    def intervals(
        self, rays: Rays, max_crossings: int | None = None, fields: Iterable[str] = HIT_FIELDS
    ) -> Crossings:
        """Every crossing of each ray with the combination's boundary (see the module).

        Parameters
        ----------
        rays : Rays
            N rays in the tree's frame.
        max_crossings : int, optional
            Per primitive operand (default: the tree's own ``max_crossings``).
        fields : iterable of str, optional
            The geometry to compute, as for ``intersect`` (``error`` always).

        Returns
        -------
        Crossings
            ``part`` holds the leaf operand hit; ``incomplete`` where an operand's search hit
            its limit.
        """
        limit = self.max_crossings if max_crossings is None else max_crossings
        fields = frozenset(fields) | {"error"}
        count = len(rays)
        # Which rays meet each operand's box in range (widened for rounding, so no ray that
        # meets the exact box is dropped): a ray that misses a bounded operand's box is outside
        # it all along, with no crossing.
        meets = np.ones((len(self.operands), count), dtype=bool)
        for index, operand in enumerate(self.operands):
            lo, hi = operand.bounds()
            if np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and count:
                lo, hi = widen_boxes(lo[None], hi[None])
                meets[index] = slab_crossings(
                    rays.origins,
                    rays.directions,
                    np.broadcast_to(lo, (count, 3)),
                    np.broadcast_to(hi, (count, 3)),
                    rays.t_min,
                    rays.t_max,
                )[0]
        # Rays that can be inside the combination somewhere: inside every non-complemented
        # operand's box (intersection, difference) or any operand's (union). The others have
        # no crossing and are outside all along.
        kept = ~self.complemented
        relevant = meets[kept].all(axis=0) if self.everywhere else meets.any(axis=0)
        if self.everywhere and not kept.any():
            relevant = np.ones(count, dtype=bool)
        rows = np.flatnonzero(relevant)
        if rows.size < count:
            sub = rays.subset(rows)
            result = self._intervals_of(sub, meets[:, rows], limit, fields)
            return result.expanded(rows, count)
        return self._intervals_of(rays, meets, limit, fields)

    def _intervals_of(self, rays, meets, limit, fields):
        """``intervals`` of rays that may be inside; ``meets`` (m, N): which meet each box."""
        children = []
        for operand, hits_box in zip(self.operands, meets, strict=True):
            if hits_box.all():
                children.append(operand.intervals(rays, limit, fields))
            else:
                rows = np.flatnonzero(hits_box)
                children.append(
                    operand.intervals(rays.subset(rows), limit, fields).expanded(rows, len(rays))
                )
        return self._merge(children, rays)

    def _merge(self, children, rays):
        """The combination's crossings from its operands' (the interval logic, see the module)."""
        count, m = len(rays), len(children)
        widths = [child.width for child in children]
        width = sum(widths)
        starts = (
            np.stack([child.start for child in children], axis=1)
            if m
            else np.zeros((count, 0), bool)
        )
        result = Crossings.empty(count, width, self._combine(starts))
        result.incomplete = np.any([child.incomplete for child in children], axis=0)
        if width == 0:
            return result
        operand_of = np.repeat(np.arange(m), widths)
        order, t_sorted, after_sorted, error_sorted = _sorted_crossings(children, operand_of, rays)
        source, emitted = self._events(
            result, starts, order, t_sorted, operand_of[order], after_sorted, error_sorted
        )
        self._gather(result, children, operand_of, source, emitted)
        return result

    def _events(self, result, starts, order, t_sorted, operand_sorted, after_sorted, error_sorted):
        """Walk the sorted crossings (N, W) event by event; the combination's changes.

        Crossings whose t lie within each other's error bounds are one event (see the module):
        every operand's state is updated, and where the combination's state changes the first
        crossing of the event that moved the combination's way is emitted, with its new state
        written to ``result.after``.

        Returns
        -------
        source : (N, W) int
            The column (in the operands' side-by-side crossings) of each emitted crossing; −1
            after the last.
        emitted : (N,) int
            Crossings emitted per ray.
        """
        count, width = t_sorted.shape
        rows = np.arange(count)
        state = starts.copy()  # each operand's own inside state
        before_event = result.start.copy()  # the combination's, before the event
        rise = np.full(count, -1, dtype=np.int64)  # first column of the event moving in
        fall = np.full(count, -1, dtype=np.int64)  # ... and out
        emitted = np.zeros(count, dtype=np.int64)
        source = np.full((count, width), -1, dtype=np.int64)  # column in t of each output
        for j in range(width):
            valid = np.isfinite(t_sorted[:, j])
            if not valid.any():
                break
            vrows = rows[valid]
            operand = operand_sorted[valid, j]
            # The operand's state as the combination sees it (complemented where subtracted),
            # before and after this crossing.
            was = state[vrows, operand] ^ self.complemented[operand]
            state[vrows, operand] = after_sorted[valid, j]
            now = after_sorted[valid, j] ^ self.complemented[operand]
            # The first crossing of the event that moved its operand in, or out.
            moved_in = vrows[now & ~was & (rise[vrows] < 0)]
            rise[moved_in] = order[moved_in, j]
            moved_out = vrows[~now & was & (fall[vrows] < 0)]
            fall[moved_out] = order[moved_out, j]
            # Does the event go on with the next crossing (within both error bounds)?
            if j + 1 < width:
                gap = t_sorted[valid, j + 1] - t_sorted[valid, j]
                bound = error_sorted[valid, j] + error_sorted[valid, j + 1]
                ends = ~(np.isfinite(t_sorted[valid, j + 1]) & (gap <= bound))
            else:
                ends = np.ones(vrows.size, dtype=bool)
            closing = vrows[ends]
            if not closing.size:
                continue
            now_combined = self._combine(state[closing])
            changed = now_combined != before_event[closing]
            out = closing[changed]
            pick = np.where(now_combined[changed], rise[out], fall[out])
            source[out, emitted[out]] = pick
            result.after[out, emitted[out]] = now_combined[changed]
            emitted[out] += 1
            before_event[closing] = now_combined
            rise[closing] = -1
            fall[closing] = -1
        return source, emitted

    def _gather(self, result, children, operand_of, source, emitted):
        """Fill ``result`` with the emitted crossings' geometry, gathered from their operands.

        The parts become leaf indices of the tree, and the normals of complemented operands'
        crossings are reversed.
        """
        count = source.shape[0]
        kept = int(emitted.max()) if count else 0
        source = source[:, :kept]
        result.after = result.after[:, :kept]
        out_rows, out_cols = np.nonzero(source >= 0)
        column = source[out_rows, out_cols]
        child = operand_of[column]
        for name in ("t", "point", "normal", "uv", "error", "part"):
            stacked = np.concatenate([getattr(c, name) for c in children], axis=1)
            target = np.full(
                (count, kept) + stacked.shape[2:],
                -1 if name == "part" else (np.inf if name in ("t", "error") else np.nan),
                dtype=stacked.dtype,
            )
            target[out_rows, out_cols] = stacked[out_rows, column]
            setattr(result, name, target)
        # Leaf indices for the tree; reversed normals on complemented operands' crossings.
        result.part[out_rows, out_cols] = (
            np.where(self._is_tree[child], result.part[out_rows, out_cols], 0)
            + self._leaf_offset[child]
        )
        flip = self.complemented[child]
        result.normal[out_rows[flip], out_cols[flip]] *= -1.0

    def _intersect(self, rays, fields, stats):
        crossings = self.intervals(rays, fields=fields)
        hits = crossings.first()
        keep = Hits.misses(len(rays))
        keep.t, keep.instance, keep.part = hits.t, hits.instance, hits.part
        for name in fields:
            setattr(keep, name, getattr(hits, name))
        return keep

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds: of the union of the operands, their overlap, or the minuend."""
        boxes = [
            operand.bounds()
            for operand, out in zip(self.operands, self.complemented, strict=True)
            if not out
        ]
        if not boxes:
            return np.full(3, -np.inf), np.full(3, np.inf)
        return _box_intersection(boxes) if self.everywhere else _box_union(boxes)


class Union(CSG):
    """Inside any operand: ``Union(a, b, ...)``.

    Parameters
    ----------
    *solids : Surface
        Closed solids.
    max_crossings : int, optional
        See :class:`CSG`.
    """

    def __init__(self, *solids: Surface, max_crossings: int = CSG_MAX_CROSSINGS) -> None:
        super().__init__(
            solids, [False] * len(solids), everywhere=False, max_crossings=max_crossings
        )


class Intersection(CSG):
    """Inside every operand: ``Intersection(a, b, ...)`` (a lens is two spheres').

    Parameters
    ----------
    *solids : Surface
        Closed solids.
    max_crossings : int, optional
        See :class:`CSG`.
    """

    def __init__(self, *solids: Surface, max_crossings: int = CSG_MAX_CROSSINGS) -> None:
        super().__init__(
            solids, [False] * len(solids), everywhere=True, max_crossings=max_crossings
        )


class Difference(CSG):
    """Inside ``solid`` and outside every one of ``subtracted``: ``Difference(block, hole)``.

    Parameters
    ----------
    solid : Surface
        The closed solid to cut from.
    *subtracted : Surface
        Closed solids removed from it; their surfaces face into the removed part.
    max_crossings : int, optional
        See :class:`CSG`.
    """

    def __init__(
        self, solid: Surface, *subtracted: Surface, max_crossings: int = CSG_MAX_CROSSINGS
    ) -> None:
        super().__init__(
            (solid,) + subtracted,
            [False] + [True] * len(subtracted),
            everywhere=True,
            max_crossings=max_crossings,
        )
