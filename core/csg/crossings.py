"""Ray crossings of closed solids: every boundary point along each ray, in order, with its side.

A closed solid S (a sphere, a capped cylinder, a torus, an infinite plane's half-space, an
``Instance`` of one, a CSG tree) divides each ray into intervals inside and outside. CSG needs all
of them, not only the nearest hit: :class:`Crossings` holds, for N rays, up to K crossings each
(padded with misses), the full hit geometry of each, and whether the ray is inside S just after
it (``after``) and at its start (``start``).

How the crossings of a primitive are found (:func:`search`): the surface's own ``intersect``,
repeated from just past each hit found (its t plus the hit's own error bound along the ray, so the
same root is never found twice and no root outside that bound is skipped), until no ray hits. So
the crossings have exactly ``intersect``'s accuracy and error bounds. The side of the solid
between two crossings is not read from the normal's sign — a grazing ray's normal is nearly
perpendicular to it, and two roots closer than their error bounds may be found as one — but from
``contains`` at the midpoint of the two crossings' t (and at the ray's start and beyond its last
crossing), so a tangent touch or a merged double root changes nothing, as it should.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..rays import Hits, Rays
from ..tolerances import CSG_MAX_CROSSINGS


@dataclass
class Crossings:
    """Up to K crossings of each of N rays with a closed solid's boundary, nearest first.

    Attributes
    ----------
    t : (N, K) float
        Ray parameters, ascending along each row; ``inf`` pads rows with fewer crossings.
    point, normal : (N, K, 3) float
        Hit points and the solid's outward unit normals there (NaN in padding).
    uv : (N, K, 2) float
    error : (N, K) float
        Bounds on |point − exact crossing| (``inf`` in padding).
    part : (N, K) int
        For a primitive, the part hit (its ``Hits.part``); for a CSG tree, the leaf operand hit
        (its index in the tree's ``leaves``). −1 in padding.
    after : (N, K) bool
        Whether the ray is inside the solid just after the crossing.
    start : (N,) bool
        Whether the ray starts inside the solid (at t_min).
    incomplete : (N,) bool
        Rays with more crossings than the search's limit; the ones beyond it are missing.
    """

    t: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    uv: np.ndarray
    error: np.ndarray
    part: np.ndarray
    after: np.ndarray
    start: np.ndarray
    incomplete: np.ndarray

    def __len__(self):
        return self.t.shape[0]

    @property
    def width(self) -> int:
        """K, the most crossings of any ray."""
        return self.t.shape[1]

    @property
    def entering(self) -> np.ndarray:
        """(N, K) bool: crossings where the ray goes from outside to inside."""
        before = np.concatenate([self.start[:, None], self.after], axis=1)[:, : self.width]
        return self.after & ~before & np.isfinite(self.t)

    @classmethod
    def empty(cls, count: int, width: int = 0, start: ArrayLike | None = None) -> Crossings:
        """``count`` rows of ``width`` padding crossings (inside at the start where ``start``)."""
        return cls(
            t=np.full((count, width), np.inf),
            point=np.full((count, width, 3), np.nan),
            normal=np.full((count, width, 3), np.nan),
            uv=np.full((count, width, 2), np.nan),
            error=np.full((count, width), np.inf),
            part=np.full((count, width), -1, dtype=np.int64),
            after=np.zeros((count, width), dtype=bool),
            start=(np.zeros(count, dtype=bool) if start is None else np.asarray(start, dtype=bool)),
            incomplete=np.zeros(count, dtype=bool),
        )

    def expanded(self, rows: ArrayLike, count: int) -> Crossings:
        """These crossings placed at ``rows`` among ``count`` rays, a new ``Crossings``.

        ``rows`` is (len(self),) int; the other rays get no crossing and start outside.
        """
        full = Crossings.empty(count, self.width)
        for name in ("t", "point", "normal", "uv", "error", "part", "after", "start", "incomplete"):
            getattr(full, name)[rows] = getattr(self, name)
        return full

    def column(self, k: int) -> Hits:
        """The k-th crossing of every ray as ``Hits`` (misses where a ray has fewer)."""
        return Hits(
            t=self.t[:, k].copy(),
            point=self.point[:, k].copy(),
            normal=self.normal[:, k].copy(),
            uv=self.uv[:, k].copy(),
            error=self.error[:, k].copy(),
            instance=np.where(np.isfinite(self.t[:, k]), 0, -1).astype(np.int64),
            part=self.part[:, k].copy(),
        )

    def first(self) -> Hits:
        """The nearest crossing of every ray as ``Hits`` (the solid's ``intersect``)."""
        if self.width == 0:
            return Hits.misses(len(self))
        return self.column(0)

    def flat_hits(self) -> Hits:
        """All N·K crossings as one ``Hits`` (row-major: ray r's crossing k at r·K + k)."""
        count = self.t.size
        return Hits(
            t=self.t.reshape(count),
            point=self.point.reshape(count, 3),
            normal=self.normal.reshape(count, 3),
            uv=self.uv.reshape(count, 2),
            error=self.error.reshape(count),
            instance=np.where(np.isfinite(self.t.reshape(count)), 0, -1),
            part=self.part.reshape(count),
        )

    def with_geometry(self, hits: Hits) -> Crossings:
        """The same crossings with the geometry of ``hits`` (N·K rows, as ``flat_hits``)."""
        shape = self.t.shape
        return Crossings(
            t=self.t,
            point=hits.point.reshape(*shape, 3),
            normal=hits.normal.reshape(*shape, 3),
            uv=hits.uv.reshape(*shape, 2),
            error=hits.error.reshape(shape),
            part=self.part,
            after=self.after,
            start=self.start,
            incomplete=self.incomplete,
        )


def check_solid(surface, what="surface"):
    """Raise ValueError unless ``surface`` is a closed solid (``surface.closed``)."""
    from ..surface import Surface

    if not isinstance(surface, Surface):
        raise ValueError(f"{what} must be a core surface (a Surface), got {type(surface).__name__}")
    if not getattr(surface, "closed", False):
        raise ValueError(
            f"{what} ({surface!r}) is not a closed solid: CSG needs solids with an inside, such "
            f"as a Sphere, a Torus, a Cylinder or Cone with caps=True, an ellipsoid Quadric, a "
            f"Box, an infinite Plane (size=None, the half-space z ≤ 0), an Instance of one, or "
            f"another CSG tree"
        )


def _probe(rays, t):
    """Points o + t·d of (N,) rays at (N,) parameters."""
    with np.errstate(invalid="ignore", over="ignore"):
        return rays.origins + t[:, None] * rays.directions


def _beyond(t):
    """A parameter past ``t`` by its own size (at least 1): beyond the last crossing."""
    with np.errstate(over="ignore"):
        return t + np.maximum(np.abs(t), 1.0)


def states(solid, rays, t):
    """``(start, after)``: inside the solid at each ray's start and just after each crossing.

    Read from ``solid.contains`` at midpoints between consecutive crossings (see the module).

    Parameters
    ----------
    solid : Surface
        A closed solid with ``contains(points)``.
    rays : Rays
        N rays.
    t : (N, K) float
        The crossings, ascending per row, ``inf`` padding.

    Returns
    -------
    start : (N,) bool
    after : (N, K) bool
    """
    count, width = t.shape
    found = np.isfinite(t)
    # Where each state is read: at t_min (or before the first crossing when t_min is −inf) ...
    first = t[:, 0] if width else np.full(count, np.inf)
    with np.errstate(invalid="ignore"):
        start_t = np.where(
            np.isfinite(rays.t_min),
            rays.t_min,
            np.where(np.isfinite(first), first - np.maximum(np.abs(first), 1.0), 0.0),
        )
    # ... and after crossing k: halfway to crossing k + 1, or to t_max, or beyond the last one.
    following = np.concatenate([t[:, 1:], np.full((count, 1), np.inf)], axis=1)
    t_max = np.broadcast_to(rays.t_max[:, None], t.shape)
    with np.errstate(invalid="ignore", over="ignore"):
        end = np.where(np.isfinite(t_max), 0.5 * (t + t_max), _beyond(t))
        probe_t = np.where(np.isfinite(following), 0.5 * (t + following), end)
    rows, columns = np.nonzero(found)
    probe_rows = np.concatenate([np.arange(count), rows])
    probe_t = np.concatenate([start_t, probe_t[rows, columns]])
    points = rays.origins[probe_rows] + probe_t[:, None] * rays.directions[probe_rows]
    finite = np.isfinite(points).all(axis=1)
    inside = np.zeros(probe_rows.size, dtype=bool)
    if finite.any():
        inside[finite] = solid.contains(points[finite])
    after = np.zeros(t.shape, dtype=bool)
    after[rows, columns] = inside[count:]
    return inside[:count], after


def search(solid, rays, max_crossings=CSG_MAX_CROSSINGS, fields=None):
    """Every crossing of ``rays`` with a closed primitive, by repeated ``intersect``.

    Parameters
    ----------
    solid : Surface
        A closed solid with ``intersect`` and ``contains``.
    rays : Rays
        N rays in the solid's frame.
    max_crossings : int
        Most crossings found per ray; rays with more are flagged ``incomplete``.
    fields : frozenset of str, optional
        The geometry asked of each ``intersect`` (all of it by default; must hold ``error``).

    Returns
    -------
    Crossings
    """
    _check_max_crossings(max_crossings)
    count = len(rays)
    speed = np.linalg.norm(rays.directions, axis=1)
    t_from = rays.t_min.copy()
    active = np.arange(count)
    columns = []
    while active.size and len(columns) < max_crossings:
        sub = _rays_from(rays, active, t_from)
        found = solid.intersect(sub) if fields is None else solid.intersect(sub, fields)
        columns.append((active, found))
        hit = found.hit
        active = active[hit]
        t_hit = found.t[hit]
        # Past the root by its own error bound along the ray (and at least a few ulps of t).
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            step = np.maximum(found.error[hit] / speed[active], 4.0 * np.spacing(np.abs(t_hit)))
        t_from[active] = t_hit + step
    incomplete = np.zeros(count, dtype=bool)
    if active.size:
        # The limit stopped the search: do these rays have more crossings?
        incomplete[active] = solid.occluded(_rays_from(rays, active, t_from))
    crossings = _stacked(columns, count)
    crossings.start, crossings.after = states(solid, rays, crossings.t)
    crossings.incomplete = incomplete
    return crossings


def _check_max_crossings(max_crossings):
    """Refuse a ``max_crossings`` that is not a positive integer, naming it."""
    if (
        isinstance(max_crossings, bool)
        or not isinstance(max_crossings, (int, np.integer))
        or max_crossings < 1
    ):
        raise ValueError(f"max_crossings must be a positive integer, got {max_crossings!r}")


def _rays_from(rays, active, t_from):
    """The ``active`` rays (K,) of ``rays`` from ``t_from`` (N,) on, to their own t_max."""
    return Rays._trusted(
        rays.origins[active],
        rays.directions[active],
        t_from[active],
        rays.t_max[active],
        rays.in_range,
    )


def _stacked(columns, count):
    """``Crossings`` of ``count`` rays, column k the hits of the k-th search round.

    ``columns`` holds (rows, hits) per round: the rays asked and their nearest hits.
    """
    crossings = Crossings.empty(count, len(columns))
    for k, (rows, found) in enumerate(columns):
        hit = found.hit
        rows = rows[hit]
        crossings.t[rows, k] = found.t[hit]
        crossings.point[rows, k] = found.point[hit]
        crossings.normal[rows, k] = found.normal[hit]
        crossings.uv[rows, k] = found.uv[hit]
        crossings.error[rows, k] = found.error[hit]
        crossings.part[rows, k] = found.part[hit]
    return crossings
