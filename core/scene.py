"""Surfaces placed in the world, and scenes of them behind a bounding volume hierarchy."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .accel import BVH, TraversalCounts, widen_boxes
from .affine import Affine, map_rows
from .rays import Hits, Rays
from .surface import HIT_FIELDS, Surface
from .tolerances import (
    POINT_ROUNDINGS,
    RANGE_EXPONENT,
    RANGE_PLACEMENT_EXPONENT,
    TRANSFORM_ROUNDINGS,
    gamma,
)

if TYPE_CHECKING:
    from .csg import Crossings


def _as_affine(matrix):
    return matrix if isinstance(matrix, Affine) else Affine(matrix)


def _box_corners(lo, hi):
    return np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )


def _world_hits(
    local, origins, directions, normal_matrix, stretch, inverse_stretch, local_offset, fields
):
    """World-space hits of M local hits found on rays mapped into local frames.

    Parameters
    ----------
    local : Hits
        M hits in the local frames (t is the same in both frames).
    origins, directions : (M, 3) float
        The world rays.
    normal_matrix : (3, 3) or (M, 3, 3) float
        M⁻ᵀ of each hit's placement (one for an ``Instance``, one per pair in a ``Scene``).
    stretch, inverse_stretch, local_offset : float or (M,) float
        ‖M‖₂, ‖M⁻¹‖₂ and |M⁻¹'s translation|₁ of each placement (for the error bound).
    fields : frozenset of str

    Returns
    -------
    Hits
        M rows; ``instance`` is 0 for hits, to be set by the caller.
    """
    # Computed on every row at once, misses included (their NaN and inf carry through), then
    # the misses' point set to NaN: cheaper than gathering and scattering the hit rows. The
    # local hits are this call's own temporaries, so their t, part and uv arrays are reused.
    count = len(local)
    miss = ~np.isfinite(local.t)
    any_miss = bool(miss.any())
    t = local.t
    hits = Hits(
        t=t,
        point=np.full((count, 3), np.nan),
        normal=np.full((count, 3), np.nan),
        uv=local.uv if "uv" in fields else np.full((count, 2), np.nan),
        error=np.full(count, np.inf),
        instance=np.where(miss, -1, 0).astype(np.int64),
        part=local.part,
    )
    if count == 0 or (any_miss and miss.all()):
        return hits
    with np.errstate(invalid="ignore", over="ignore"):
        if "point" in fields:
            point = hits.point
            for axis in range(3):
                np.multiply(directions[:, axis], t, out=point[:, axis])
                point[:, axis] += origins[:, axis]
            if any_miss:
                point[miss] = np.nan
        if "normal" in fields:
            mapped = map_rows(normal_matrix, local.normal)
            x, y, z = mapped[:, 0], mapped[:, 1], mapped[:, 2]
            mapped /= np.sqrt(x * x + y * y + z * z)[:, None]
            hits.normal = mapped
        if "error" in fields:
            error = _world_error(
                local.error, t, origins, directions, stretch, inverse_stretch, local_offset
            )
            if any_miss:
                error[miss] = np.inf
            hits.error = error
    return hits


def _world_error(local_error, t, origins, directions, stretch, inverse_stretch, local_offset):
    """The world error bound of hits found on rays mapped into local frames.

    The local bound stretched by ‖M‖, plus the rounding of the ray's map into the local
    frame (its image is a slightly perturbed ray) and of the world point. Each size is
    multiplied by its γ before the sums, so that coordinates near the float limit (a
    translation of 1e308) give a finite bound, not an overflow.

    Parameters
    ----------
    local_error : (M,) float
        The local hits' bounds.
    t : (M,) float
    origins, directions : (M, 3) float
        The world rays.
    stretch, inverse_stretch, local_offset : float or (M,) float
        ‖M‖₂, ‖M⁻¹‖₂ and |M⁻¹'s translation|₁ of each placement.

    Returns
    -------
    (M,) float
    """
    world_size = _abs_sum(origins * gamma(1))
    world_size += np.abs(t) * _abs_sum(directions * gamma(1))
    local_size = inverse_stretch * world_size
    local_size += local_offset * gamma(1)
    local_size *= gamma(TRANSFORM_ROUNDINGS) / gamma(1)
    local_size += local_error
    error = stretch * local_size
    error += world_size * (gamma(POINT_ROUNDINGS) / gamma(1))
    return error


def _well_scaled(world_from_local, local_from_world):
    """Whether a placement keeps in-range rays in the kernels' range (``core.extremes``).

    That is ‖M‖, ‖M⁻¹‖ ≤ 2^RANGE_PLACEMENT_EXPONENT and |M⁻¹'s translation|∞ ≤ 2^RANGE_EXPONENT.
    """
    limit = 2.0**RANGE_PLACEMENT_EXPONENT
    return bool(
        np.abs(world_from_local.linear).max() <= limit
        and np.abs(local_from_world.linear).max() <= limit
        and np.abs(local_from_world.translation).max() <= 2.0**RANGE_EXPONENT
    )


def _abs_sum(rows):
    """|x| + |y| + |z| of (M, 3) rows, by columns."""
    total = np.abs(rows[:, 0])
    total += np.abs(rows[:, 1])
    total += np.abs(rows[:, 2])
    return total


class Instance(Surface):
    """A surface placed in the world by an affine ``world_from_local`` map.

    Rays are mapped into the local frame by ``local_from_world`` (computed once, never per ray);
    directions are mapped, not renormalised, so t is the same in both frames. Hit points are
    o + t·d of the world ray; normals are mapped by the inverse transpose.

    Parameters
    ----------
    surface : Surface
        Any core surface in its local frame (a family's surface, a ``DeformedSurface``, another
        ``Instance`` or a ``Scene``).
    matrix : (4, 4) float or Affine, optional
        world_from_local (identity when omitted).
    name : str

    Raises
    ------
    ValueError
        If ``surface`` is not a core surface or the matrix is not an invertible affine map.
    """

    def __init__(
        self, surface: Surface, matrix: ArrayLike | Affine | None = None, name: str = ""
    ) -> None:
        if not isinstance(surface, Surface):
            raise ValueError(
                f"surface must be a core surface (a Surface), got {type(surface).__name__}"
            )
        self.surface = surface
        self.world_from_local = Affine.identity() if matrix is None else _as_affine(matrix)
        self.local_from_world = self.world_from_local.inverse()
        self.name = str(name)
        self._stretch = self.world_from_local.scale_bound()
        self._inverse_stretch = self.local_from_world.scale_bound()
        with np.errstate(over="ignore"):
            self._local_offset = float(np.abs(self.local_from_world.translation).sum())
        self._well_scaled = _well_scaled(self.world_from_local, self.local_from_world)

    def __repr__(self):
        return f"Instance({self.surface!r}, name={self.name!r})"

    @property
    def cheap_nearest_t(self) -> bool:
        """Whether the placed surface finds t without geometry (``Surface.cheap_nearest_t``)."""
        return self.surface.cheap_nearest_t

    def _local_rays(self, rays):
        return Rays._trusted(
            self.local_from_world.apply_points(rays.origins),
            self.local_from_world.apply_vectors(rays.directions),
            rays.t_min,
            rays.t_max,
            True if rays.in_range and self._well_scaled else None,
        )

    def occluded(self, rays: Rays) -> np.ndarray:
        """Whether any hit lies in [t_min, t_max).

        Parameters
        ----------
        rays : Rays
            N world-space rays.

        Returns
        -------
        (N,) bool
        """
        return self.surface.occluded(self._local_rays(rays))

    def nearest_t(self, rays: Rays) -> np.ndarray:
        """The ray parameter of the nearest hit of world-space rays.

        The rays are mapped into the local frame once and t is unchanged by the map, so this is
        the surface's own ``nearest_t`` of the mapped rays: no geometry.

        Parameters
        ----------
        rays : Rays
            N world-space rays.

        Returns
        -------
        (N,) float
            t of the nearest hit, ``inf`` where none.
        """
        return self.surface.nearest_t(self._local_rays(rays))

    def _new_stats(self, rays):
        return self.surface._new_stats(rays)

    # -- as a solid (a CSG operand) --------------------------------------------------------------
    @property
    def closed(self) -> bool:
        """An instance of a closed solid is one."""
        return getattr(self.surface, "closed", False)

    def contains(self, points: ArrayLike) -> np.ndarray:
        """The local solid's ``contains`` at the points mapped into its frame.

        Parameters
        ----------
        points : (N, 3) float
            World points.

        Returns
        -------
        (N,) bool
        """
        local = self.local_from_world.apply_points(np.asarray(points, dtype=np.float64))
        return self.surface.contains(local)

    def intervals(
        self, rays: Rays, max_crossings: int | None = None, fields: Iterable[str] = HIT_FIELDS
    ) -> Crossings:
        """The local solid's crossings of the mapped rays, their geometry mapped to the world.

        t is the same in both frames, so the order and the inside states carry over; points,
        normals (inverse transpose) and error bounds are mapped as ``intersect``'s.

        Parameters
        ----------
        rays : Rays
            N world-space rays.
        max_crossings : int, optional
            Most crossings per ray (``CSG_MAX_CROSSINGS``).
        fields : iterable of str
            Hit fields to compute (``HIT_FIELDS``); ``error`` is always computed.

        Returns
        -------
        Crossings
            Up to K crossings per ray, ordered by t, with world-space geometry.
        """
        from .csg.crossings import check_solid

        check_solid(self)
        fields = frozenset(fields) | {"error"}
        local = self.surface.intervals(self._local_rays(rays), max_crossings, fields - {"point"})
        width = local.width
        rows = np.repeat(np.arange(len(rays)), width)
        world = _world_hits(
            local.flat_hits(),
            rays.origins[rows],
            rays.directions[rows],
            self.world_from_local.normal_matrix,
            self._stretch,
            self._inverse_stretch,
            self._local_offset,
            fields,
        )
        return local.with_geometry(world)

    def _intersect(self, rays, fields, stats):
        """Nearest hits of world-space ``rays``, in world space (see ``Hits``)."""
        local = self.surface._intersect(self._local_rays(rays), fields - {"point"}, stats)
        return _world_hits(
            local,
            rays.origins,
            rays.directions,
            self.world_from_local.normal_matrix,
            self._stretch,
            self._inverse_stretch,
            self._local_offset,
            fields,
        )

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World-space axis-aligned bounds: the box of the 8 mapped corners of the local bounds.

        Returns
        -------
        lo, hi : (3,) float
            Infinite where the surface is unbounded.
        """
        lo, hi = self.surface.bounds()
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            return np.full(3, -np.inf), np.full(3, np.inf)
        mapped = self.world_from_local.apply_points(_box_corners(lo, hi))
        return mapped.min(axis=0), mapped.max(axis=0)


@dataclass
class TraversalStats:
    """What one ``Scene`` query cost.

    Attributes
    ----------
    rays : int
    node_tests : int
        Ray–box tests in the hierarchy (inner nodes and the leaves' own primitive boxes).
    instance_tests : int
        Ray–instance intersections actually run (pairs not culled by a nearer hit).
    instance_tests_per_instance : (n,) int
        The same per instance, in the scene's order.
    rounds : int
        Leaf batches of the nearest-first walk (one per step that reached leaves).
    geometry_evaluations : int
        Hits whose geometry (normal, uv, error) was computed.
    """

    rays: int = 0
    node_tests: int = 0
    instance_tests: int = 0
    instance_tests_per_instance: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    rounds: int = 0
    geometry_evaluations: int = 0


def _merge_t(best, rows, t, instances):
    """Race by t alone: where ``t`` beats ``best.t`` of its row, take t and the instance.

    Returns the rows taken (a row repeated in ``rows`` takes its nearest t, the first of
    equal ones).
    """
    if rows.size > 1 and np.all(rows[1:] >= rows[:-1]) and not np.all(rows[1:] > rows[:-1]):
        # Sorted rows with repeats (the hierarchy's leaf batches list each ray's pairs
        # together): the nearest t of each run of equal rows by one segmented minimum instead
        # of a sort. fmin ignores NaN as the sort (NaN last) does; the first position in its
        # run that reaches the minimum is the one the stable sort would put first.
        run_start = np.concatenate(([True], rows[1:] != rows[:-1]))
        starts = np.flatnonzero(run_start)
        run = np.cumsum(run_start) - 1
        run_min = np.fmin.reduceat(t, starts)
        at_min = np.flatnonzero(t == run_min[run])
        first = np.ones(at_min.size, dtype=bool)
        first[1:] = run[at_min][1:] != run[at_min][:-1]
        keep = at_min[first]
        rows, t, instances = rows[keep], t[keep], instances[keep]
    elif not np.all(rows[1:] > rows[:-1]):
        order = np.lexsort((t, rows))
        first = np.ones(order.size, dtype=bool)
        first[1:] = rows[order][1:] != rows[order][:-1]
        keep = order[first]
        rows, t, instances = rows[keep], t[keep], instances[keep]
    closer = t < best.t[rows]
    taken = rows[closer]
    best.t[taken] = t[closer]
    best.instance[taken] = instances[closer]
    return taken


def _batch_key(surface):
    """Instances whose surfaces have equal keys are intersected in one call.

    An implicit surface is its parameters and accuracy choices and nothing else (no caches, no
    state from earlier queries), so two of equal class and attributes give the same answers
    bit for bit: a thousand separately made ``Sphere(1.0)`` batch like one placed a thousand
    times. Every other surface batches only with itself (its identity).
    """
    from .implicit import ImplicitSurface

    if not isinstance(surface, ImplicitSurface):
        return ("identity", id(surface))
    items = []
    for name, value in sorted(vars(surface).items()):
        if isinstance(value, np.ndarray):
            value = (value.dtype.str, value.shape, value.tobytes())
        try:
            hash(value)
        except TypeError:
            return ("identity", id(surface))
        items.append((name, value))
    return (type(surface), tuple(items))


def _every_row(rows, count):
    """Whether ``rows`` is 0, 1, …, count − 1 (every ray once, in order)."""
    return (
        rows.size == count
        and count > 0
        and rows[0] == 0
        and rows[-1] == count - 1
        and bool(np.all(rows[1:] > rows[:-1]))
    )


def _single(instances):
    """The one instance index of a batch of pairs that all place the same instance, or None."""
    if instances.size and instances[0] == instances[-1] and np.all(instances == instances[0]):
        return int(instances[0])
    return None


def _flattened(instances):
    """Each instance's innermost surface, and its placement flattened onto that surface.

    Parameters
    ----------
    instances : list of Instance

    Returns
    -------
    surfaces : list of Surface
    placements : list of Instance
        The instance itself, or a new one whose map is the product of the nested maps.
    """
    surfaces, placements = [], []
    for instance in instances:
        placement, surface = instance, instance.surface
        if isinstance(surface, Instance):
            # Flatten nested placements into one map onto the innermost surface.
            matrix = instance.world_from_local
            while isinstance(surface, Instance):
                matrix = matrix @ surface.world_from_local
                surface = surface.surface
            placement = Instance(surface, matrix)
        surfaces.append(surface)
        placements.append(placement)
    return surfaces, placements


class _Index:
    """The scene's hierarchy and its instances' placements stacked as arrays (built once).

    Nested instances are flattened into one world-from-local map onto their innermost surface;
    instances sharing that surface (the same object, or equal implicit surfaces: see
    ``_batch_key``) form a group, intersected in one call per step whatever the number of
    instances in it.
    """

    def __init__(self, instances):
        count = len(instances)
        # 1. Nested placements flattened; instances grouped by their surface.
        surfaces, placements = _flattened(instances)
        keys, self.group, self.surfaces = {}, np.zeros(count, dtype=np.int64), []
        for index, surface in enumerate(surfaces):
            key = _batch_key(surface)
            if key not in keys:
                keys[key] = len(self.surfaces)
                self.surfaces.append(surface)
            self.group[index] = keys[key]
        # 2. The placements stacked (their inverses and norms were computed once per Instance).
        self.local_linear = np.array([p.local_from_world.linear for p in placements]).reshape(
            count, 3, 3
        )
        self.local_translation = np.array(
            [p.local_from_world.translation for p in placements]
        ).reshape(count, 3)
        self.normal_matrix = np.array(
            [p.world_from_local.normal_matrix for p in placements]
        ).reshape(count, 3, 3)
        self.stretch = np.array([p._stretch for p in placements])
        self.inverse_stretch = np.array([p._inverse_stretch for p in placements])
        self.local_offset = np.array([p._local_offset for p in placements])
        self.well_scaled = np.array([p._well_scaled for p in placements], dtype=bool)
        self.all_well_scaled = bool(self.well_scaled.all())
        # 3. World boxes, and the hierarchy over the bounded ones.
        lo, hi = self._world_boxes(placements)
        bounded = np.isfinite(lo).all(axis=1) & np.isfinite(hi).all(axis=1)
        self.unbounded = np.flatnonzero(~bounded)
        self.bounded = np.flatnonzero(bounded)
        box_lo, box_hi = widen_boxes(lo[self.bounded], hi[self.bounded])
        self.bvh = BVH(box_lo, box_hi)
        # Shortcuts for the common scene: every instance bounded (the tree's primitive k is
        # instance k), one surface behind all of them.
        self.all_bounded = self.unbounded.size == 0
        self.one_group = len(self.surfaces) == 1

    def _world_boxes(self, placements):
        """The instances' world boxes: each surface's local box once, mapped by every placement.

        Parameters
        ----------
        placements : list of Instance
            The flattened placements, one per instance.

        Returns
        -------
        lo, hi : (n, 3) float
            The box of the 8 mapped corners; (−inf, inf) for an unbounded surface.
        """
        count = len(placements)
        world_linear = np.array([p.world_from_local.linear for p in placements]).reshape(
            count, 3, 3
        )
        world_translation = np.array([p.world_from_local.translation for p in placements]).reshape(
            count, 3
        )
        lo = np.full((count, 3), -np.inf)
        hi = np.full((count, 3), np.inf)
        for group, surface in enumerate(self.surfaces):
            members = np.flatnonzero(self.group == group)
            local_lo, local_hi = (np.asarray(v, dtype=np.float64) for v in surface.bounds())
            if not (np.isfinite(local_lo).all() and np.isfinite(local_hi).all()):
                continue
            corners = _box_corners(local_lo, local_hi)  # (8, 3)
            mapped = (
                np.einsum("kij,cj->kci", world_linear[members], corners)
                + world_translation[members][:, None, :]
            )
            lo[members], hi[members] = mapped.min(axis=1), mapped.max(axis=1)
        return lo, hi

    def local_rays(self, instances, origins, directions, t_min, t_max, in_range=None):
        """Rays of K (ray, instance) pairs mapped into their instances' local frames.

        ``in_range``: the world rays' ``Rays.in_range``; the local rays keep it where every
        placement involved is well scaled (else their surface checks them).
        """
        single = _single(instances)
        if single is not None:
            linear = self.local_linear[single]
            flag = True if in_range and self.well_scaled[single] else None
            return Rays._trusted(
                map_rows(linear, origins, self.local_translation[single]),
                map_rows(linear, directions),
                t_min,
                t_max,
                flag,
            )
        linear = self.local_linear[instances]
        flag = True if in_range and self.all_well_scaled else None
        return Rays._trusted(
            map_rows(linear, origins, self.local_translation[instances]),
            map_rows(linear, directions),
            t_min,
            t_max,
            flag,
        )


class Scene(Surface):
    """Instances intersected together through a bounding volume hierarchy.

    ``Scene.intersect`` returns the nearest hit over all instances, with ``Hits.instance`` the
    index of the instance hit (−1 for a miss). The hierarchy (``core.accel.BVH``, binned SAH)
    is built over the instances' world boxes on the first query and again after ``add``;
    instances with unbounded surfaces (an infinite plane) are tested against every ray.

    Every ray walks the hierarchy nearest child first (``BVH.nearest_first``), one node per ray
    per NumPy step; the (ray, instance) pairs of the leaves reached in a step are intersected
    together, and each hit found lowers the ray's range end, so boxes entered beyond it are
    never walked. Instances that place the same surface (or equal implicit surfaces) are
    intersected in one call per step for the whole group, so a thousand placements of one
    sphere cost about what one does. Where the surface's t is much cheaper than its geometry
    (the implicit family), nearest hits are raced by t alone and the geometry is computed
    once, for the winning instance of each ray — except for a ray's last candidates, which
    get their geometry at once.

    Parameters
    ----------
    instances : iterable of Instance

    Raises
    ------
    ValueError
        If an element is not an ``Instance``.
    """

    def __init__(self, instances: Iterable[Instance] = ()) -> None:
        self.instances = list(instances)
        for index, instance in enumerate(self.instances):
            if not isinstance(instance, Instance):
                raise ValueError(
                    f"instances[{index}] must be an Instance, got {type(instance).__name__}"
                )
        self._index_cache = None

    def add(self, instance: Instance) -> Instance:
        """Append an instance (the hierarchy is rebuilt on the next query).

        Parameters
        ----------
        instance : Instance

        Returns
        -------
        Instance
            ``instance`` itself.
        """
        if not isinstance(instance, Instance):
            raise ValueError(f"instance must be an Instance, got {type(instance).__name__}")
        self.instances.append(instance)
        self._index_cache = None
        return instance

    def __len__(self):
        return len(self.instances)

    def __repr__(self):
        return f"Scene({len(self.instances)} instances)"

    @property
    def _index(self):
        if self._index_cache is None or self._index_cache.group.size != len(self.instances):
            self._index_cache = _Index(self.instances)
        return self._index_cache

    def build(self) -> Scene:
        """Build the hierarchy now (queries build it when needed).

        Returns
        -------
        Scene
            The scene itself.
        """
        self._index_cache = _Index(self.instances)
        return self

    @property
    def cheap_nearest_t(self) -> bool:
        """Whether every instance finds t without geometry (``Surface.cheap_nearest_t``)."""
        return all(surface.cheap_nearest_t for surface in self._index.surfaces)

    def _new_stats(self, rays):
        return TraversalStats(
            rays=len(rays), instance_tests_per_instance=np.zeros(len(self.instances), int)
        )

    # -- queries -------------------------------------------------------------------------------
    def _groups(self, instance):
        """(group, positions) of a batch of pairs, grouped by the surface they place."""
        index = self._index
        if index.one_group:
            # One surface behind every instance: the whole batch, as views.
            yield 0, slice(None)
            return
        group = index.group[instance]
        if np.all(group == group[0]):
            yield int(group[0]), slice(None)
            return
        order = np.argsort(group, kind="stable")
        cuts = np.flatnonzero(np.diff(group[order])) + 1
        for positions in np.split(order, cuts):
            yield int(group[positions[0]]), positions

    def _batches(self, rays, t_limit, stats):
        """The pair batches of a traversal, as (rows, instances, last).

        Every unbounded instance with every ray, then the hierarchy's leaves nearest first
        (``BVH.nearest_first``, pruned by ``t_limit``); ``last`` marks where the ray has nothing
        left to test after the batch.
        """
        index = self._index
        for instance in index.unbounded:
            rows = np.flatnonzero(t_limit > rays.t_min)
            yield rows, np.full(rows.size, instance), np.zeros(rows.size, dtype=bool)
        counts = TraversalCounts()
        for ray, prim, _, last in index.bvh.nearest_first(
            rays.origins, rays.directions, rays.t_min, t_limit, counts
        ):
            if stats is not None:
                stats.rounds += 1
            yield ray, prim if index.all_bounded else index.bounded[prim], last
        if stats is not None:
            stats.node_tests += counts.node_tests

    def _intersect(self, rays, fields, stats):
        """Nearest hit of each ray over all instances (see the class)."""
        index = self._index
        best = Hits.misses(len(rays))
        if not self.instances or len(rays) == 0:
            return best
        # Surfaces whose t is cheap are raced by t alone; their geometry comes at the end.
        by_t = [surface.cheap_nearest_t or not fields for surface in index.surfaces]
        winner_by_t = np.zeros(len(rays), dtype=bool)
        t_limit = rays.t_max.copy()

        def evaluate(group, pair_rows, pair_instances, last):
            # The race by t pays only while a nearer hit may still come; a ray's last
            # candidates get their geometry at once (one intersection instead of two).
            race = by_t[group] and not (fields and last.all())
            # Every ray once, in order (a scene of a few instances): views, not gathers.
            gather = slice(None) if _every_row(pair_rows, len(rays)) else pair_rows
            local = index.local_rays(
                pair_instances,
                rays.origins[gather],
                rays.directions[gather],
                rays.t_min[gather],
                t_limit[gather],
                rays.in_range,
            )
            if stats is not None:
                stats.instance_tests += pair_rows.size
                # bincount, not np.add.at (an unbuffered scatter, many times slower)
                stats.instance_tests_per_instance += np.bincount(
                    pair_instances, minlength=len(self.instances)
                )
            surface = index.surfaces[group]
            if race:
                taken = _merge_t(best, pair_rows, surface.nearest_t(local), pair_instances)
                winner_by_t[taken] = True
            else:
                local_hits = surface._intersect(local, fields - {"point"}, None)
                world = self._to_world(local_hits, rays, gather, pair_instances, fields)
                taken = best.merge_closer(pair_rows, world)
                winner_by_t[taken] = False
            t_limit[taken] = np.minimum(t_limit[taken], best.t[taken])

        for rows, instances, last in self._batches(rays, t_limit, stats):
            for group, positions in self._groups(instances):
                evaluate(group, rows[positions], instances[positions], last[positions])

        # Geometry of the winners found by t alone: one intersection each, on the winning
        # instance over the ray's own range, which returns that same nearest root.
        pending = np.flatnonzero(winner_by_t & np.isfinite(best.t))
        if stats is not None:
            stats.geometry_evaluations += int(np.isfinite(best.t).sum()) if fields else 0
        if fields and pending.size:
            self._winners_geometry(best, rays, pending, fields)
        return best

    def _winners_geometry(self, best, rays, pending, fields):
        """Give the hits found by t alone their geometry (written into ``best``).

        Parameters
        ----------
        best : Hits
            The nearest hits; ``t`` and ``instance`` are set at ``pending``.
        rays : Rays
            The world rays.
        pending : (P,) int
            The rays whose hit was found by t alone.
        fields : frozenset of str
        """
        index = self._index
        for group, positions in self._groups(best.instance[pending]):
            rows = pending[positions]
            instances = best.instance[rows]
            local = index.local_rays(
                instances,
                rays.origins[rows],
                rays.directions[rows],
                rays.t_min[rows],
                rays.t_max[rows],
                rays.in_range,
            )
            local_hits = index.surfaces[group]._intersect(local, fields - {"point"}, None)
            best.put(rows, self._to_world(local_hits, rays, rows, instances, fields))

    def _to_world(self, local_hits, rays, rows, instances, fields):
        index = self._index
        single = _single(instances)
        which = instances if single is None else single
        world = _world_hits(
            local_hits,
            rays.origins[rows],
            rays.directions[rows],
            index.normal_matrix[which],
            index.stretch[which],
            index.inverse_stretch[which],
            index.local_offset[which],
            fields,
        )
        world.instance[world.hit] = instances[world.hit]
        return world

    def nearest_t(self, rays: Rays) -> np.ndarray:
        """The nearest t over all instances; no geometry.

        Parameters
        ----------
        rays : Rays
            N world-space rays.

        Returns
        -------
        (N,) float
            ``inf`` where none.
        """
        return self._intersect(rays, frozenset(), None).t

    def occluded(self, rays: Rays) -> np.ndarray:
        """Whether any instance is hit in range (a ray stops being tested once blocked).

        Parameters
        ----------
        rays : Rays
            N world-space rays.

        Returns
        -------
        (N,) bool
        """
        index = self._index
        blocked = np.zeros(len(rays), dtype=bool)
        if not self.instances or len(rays) == 0:
            return blocked
        # A blocked ray's range is closed (t_limit = −inf), so the walk drops it at once.
        t_limit = rays.t_max.copy()
        for rows, instances, _ in self._batches(rays, t_limit, None):
            open_pairs = ~blocked[rows]
            rows, instances = rows[open_pairs], instances[open_pairs]
            for group, positions in self._groups(instances) if rows.size else ():
                pair_rows, pair_instances = rows[positions], instances[positions]
                local = index.local_rays(
                    pair_instances,
                    rays.origins[pair_rows],
                    rays.directions[pair_rows],
                    rays.t_min[pair_rows],
                    rays.t_max[pair_rows],
                    rays.in_range,
                )
                hit_rows = pair_rows[index.surfaces[group].occluded(local)]
                blocked[hit_rows] = True
                t_limit[hit_rows] = -np.inf
        return blocked

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The world bounds of all instances; empty (inf, −inf) for an empty scene.

        Returns
        -------
        lo, hi : (3,) float
        """
        if not self.instances:
            return np.full(3, np.inf), np.full(3, -np.inf)
        boxes = [instance.bounds() for instance in self.instances]
        return (np.min([lo for lo, _ in boxes], axis=0), np.max([hi for _, hi in boxes], axis=0))


__all__ = ["Instance", "Scene", "TraversalStats", "HIT_FIELDS"]
