"""Shading a traced tile: Lambert radiance and the shadow rays toward each light.

:class:`Shading` is the shading half of ``core.render.trace.Render`` (a base class of it): the
shaded pass of a tile's hit pixels (Lambert, ``core.render.lights``) and the any-hit shadow
queries culled per chunk of neighbouring pixels (:func:`_chunk_blockers`), as
``core.render.plan`` describes.
"""

import numpy as np

from ..rays import Rays, in_range
from ..tolerances import BOUNDS_ROUNDINGS, gamma
from .plan import _box_corners, _widened_boxes

#: Chunks of image columns per tile whose shadow rays are culled together (see
#: ``Render._blocked``): more chunks give tighter boxes but more, smaller queries (measured on
#: the 1080p scene of scripts/bench_povray.py: 8 is fastest of 1 to 32).
SHADOW_CHUNKS = 8


class Shading:
    """Lambert shading and shadow rays of a :class:`core.render.trace.Render`'s tiles.

    Reads the render's ``plan``, ``_planes`` (the instances that are planes) and ``_box_lo`` /
    ``_box_hi`` (the instances' widened world boxes); see ``core.render.plan`` for what the
    shadow rays skip.
    """

    def _shade(self, frame, hit, tile_height, stats, out):
        """Write the Lambert radiance of a tile's pixels into ``out`` (count, 3).

        The world's colour where nothing is hit.
        """
        plan = self.plan
        count = frame.t.size
        rows = np.flatnonzero(hit)
        if rows.size < count:
            out[:] = plan.world_color
            if rows.size == 0:
                return
        # Every pixel hit (most tiles): the tile's arrays themselves, no gathers.
        every = rows.size == count
        # (M, 3) column-major views of the (3, M) component rows.
        origins = (frame.origin if every else np.take(frame.origin, rows, axis=1)).T
        normals = (frame.shading_normal if every else np.take(frame.shading_normal, rows, axis=1)).T
        # The naive baseline traces a shadow ray from every hit pixel toward every light and only
        # then decides what it needs; the plan traces only where the light reaches.
        considered = range(len(plan.lights)) if plan.everything else plan.shadowed + plan.unshadowed
        lighting = []
        for index in considered:
            strength, _, lit = plan.lights[index].irradiance(origins, normals)
            shadowed = plan.everything or index in plan.shadowed
            if shadowed and not plan.everything:
                # Every lit pixel's shadow ray counts as traced, also where the culling finds
                # that nothing can block it.
                lit_count = int(np.count_nonzero(lit))
                stats["shadow_rays"] += lit_count
                stats["shadow_rays_skipped"] += int(rows.size - lit_count)
            lighting.append((index, strength, lit if shadowed else None))
        # Shadow rays of every light together: which of each light's lit pixels are blocked.
        shadowed = [(index, lit) for index, _, lit in lighting if lit is not None]
        if plan.everything:
            blocked = self._blocked_every_instance(origins, shadowed, stats)
        else:
            blocked = self._blocked(frame, origins, rows, every, tile_height, shadowed, stats)
        # Radiance ρ·(W + Σ E·c/π): each light's white irradiance (M,) times its colour c.
        strengths, colours = [], []
        for index, strength, _lit in lighting:
            if index in plan.shadowed:  # (the baseline traces toward every light)
                strength[blocked[index]] = 0.0
            if index in plan.shadowed or index in plan.unshadowed:
                strengths.append(strength)
                colours.append(np.asarray(plan.lights[index].color, dtype=np.float64) / np.pi)
        if strengths:
            radiance = np.column_stack(strengths) @ np.array(colours)
            radiance += plan.world_color
        else:
            radiance = np.broadcast_to(plan.world_color, (rows.size, 3))
        if every:
            np.multiply(np.take(plan.albedo, frame.instance, axis=0), radiance, out=out)
        else:
            out[rows] = np.take(plan.albedo, np.take(frame.instance, rows), axis=0) * radiance

    def _shadow_rays(self, origins, traced):
        """Shadow rays from ``origins[rows]`` toward light ``index`` for each (index, rows).

        ``rows`` None takes every origin. Toward a point-like light the ray is the segment to
        it, t in [0, 1); toward a sun the ray has no end. Directions are L − p, the numbers
        ``Light.irradiance`` forms. The rays of all the lights are one batch, in that order.
        """
        plan = self.plan
        if len(traced) == 1 and traced[0][1] is None:
            points = origins
        else:
            every = np.arange(origins.shape[0])
            # A gather of each component: column-major (k, 3) rays.
            points = np.take(
                origins.T,
                np.concatenate([every if rows is None else rows for _, rows in traced]),
                axis=1,
            ).T
        size = points.shape[0]
        directions = np.empty((size, 3), order="F")
        t_max = np.empty(size)
        offset = 0
        for index, rows in traced:
            light = plan.lights[index]
            end = offset + (origins.shape[0] if rows is None else rows.size)
            if light.kind == "SUN":
                direction = np.asarray(light.direction, dtype=np.float64)
                directions[offset:end] = -(direction / np.linalg.norm(direction))
                t_max[offset:end] = np.inf
            else:
                np.subtract(
                    np.asarray(light.location, dtype=np.float64),
                    points[offset:end],
                    out=directions[offset:end],
                )
                t_max[offset:end] = 1.0
            offset = end
        # Checked once here (core.rays.in_range), so that no surface checks them again.
        return Rays._trusted(
            points, directions, np.zeros(size), t_max, in_range(points, directions)
        )

    def _blocked_every_instance(self, origins, shadowed, stats):
        """The naive baseline: every shadow ray tested against every instance in turn.

        A shadow ray from every hit pixel to every light, tested against every instance, without
        bounds. Returns {light: (k,) rows blocked}.
        """
        plan = self.plan
        blocked = {}
        for index, _ in shadowed:
            shadow = self._shadow_rays(origins, [(index, None)])
            stats["shadow_rays"] += len(shadow)
            closed = np.zeros(len(shadow), bool)
            for instance in plan.scene.instances:
                open_rows = np.flatnonzero(~closed)
                if open_rows.size == 0:
                    break
                closed[open_rows] = instance.occluded(shadow.subset(open_rows))
            blocked[index] = np.flatnonzero(closed)
        return blocked

    def _blocked(self, frame, origins, rows, every, tile_height, shadowed, stats):
        """Which lit pixels of each shadowing light are blocked, as {light: (k,) rows}.

        ``rows`` are the tile's hit pixels (``origins`` their shadow-ray origins, ``every``
        when they are all of the tile's pixels). Only lit pixels get a shadow ray. The frame's
        columns are cut into :data:`SHADOW_CHUNKS` chunks of neighbouring pixels; the box
        around the hit origins of a chunk and a point-like light bounds every shadow segment
        of the chunk, and its rays are tested only against the instances that pass two
        conservative tests (:func:`_chunk_blockers`): the instance's box meets that box, and,
        seen from the light, the box's projection meets the projection of the chunk's origins
        and lies nearer than the farthest of them. Rays of every light whose chunks keep the
        same instances are traced together, in one any-hit ``occluded`` query of those
        instances' scene (their BVH; a lone instance directly). Rays toward a sun have no end
        and are tested against every instance, as are all rays of large scenes.

        A plane (``core.Plane`` placed by instances, finite or not) is not tested against the
        shadow rays of its own pixels: such a ray starts on the side of the plane its shading
        normal points to (moved there by the error bound) and is traced only where that
        normal faces the light, so the light lies on the same side and the segment, a straight
        line that meets the plane's own plane once, at most at its start, cannot cross it. Only
        a light within rounding of the plane itself could be decided otherwise, and it
        contributes E ∝ cosθ ≈ 0 there. The floor under a scene is most pixels: its shadow
        rays skip the plane that is tested against every ray (it has no box to cull by).
        """
        # 1. The chunk of each hit pixel, and each chunk's box of hit origins.
        chunks = (
            self._chunk_boxes(frame, rows, every, tile_height) if self.plan.shadow_culling else None
        )
        # 2. The lights' shadow rays grouped by the instances that may block them.
        groups = self._shadow_groups(frame, rows, every, shadowed, chunks)
        # 3. Each group traced in one any-hit query.
        return self._trace_shadow_groups(groups, origins, shadowed)

    def _chunk_boxes(self, frame, rows, every, tile_height):
        """The chunk of each hit pixel of a tile, and each chunk's box of hit origins.

        Per-column extremes of the tile's origin array (NaN where nothing is hit), then per
        chunk of columns (:meth:`_chunk_columns`).

        Parameters
        ----------
        frame : _TileHits
            The tile's hits (``origin`` (3, tile pixels), NaN where nothing is hit).
        rows : (h,) int
            The tile's hit pixels.
        every : bool
            Whether ``rows`` are all of the tile's pixels.
        tile_height : int

        Returns
        -------
        chunk_starts : (K,) int
            The first column of each chunk.
        chunk_lo, chunk_hi : (K, 3) float
            Each chunk's box of hit origins (NaN for a chunk with no hit).
        present : (C,) int
            The chunks with hits.
        pixel_chunk : (h,) int
            The chunk of each hit pixel.
        """
        width = self.plan.size[0]
        chunk_starts, chunk_of_column = self._chunk_columns()
        by_column = frame.origin.reshape(3, tile_height, width)
        chunk_lo = np.fmin.reduceat(np.fmin.reduce(by_column, axis=1), chunk_starts, axis=1).T
        chunk_hi = np.fmax.reduceat(np.fmax.reduce(by_column, axis=1), chunk_starts, axis=1).T
        present = np.flatnonzero(
            np.isfinite(chunk_lo).all(axis=1) & np.isfinite(chunk_hi).all(axis=1)
        )
        pixel_chunk = (
            np.tile(chunk_of_column, tile_height) if every else chunk_of_column[rows % width]
        )
        return chunk_starts, chunk_lo, chunk_hi, present, pixel_chunk

    def _shadow_groups(self, frame, rows, every, shadowed, chunks):
        """The shadow rays of every light grouped by the instances that may block them.

        Rays toward a sun, and all rays where shadow culling is off, may be blocked by every
        instance; the others by the instances :func:`_chunk_blockers` keeps for their chunk,
        less a plane for the rays of its own pixels.

        Parameters
        ----------
        frame : _TileHits
        rows : (h,) int
            The tile's hit pixels.
        every : bool
            Whether ``rows`` are all of the tile's pixels.
        shadowed : list of (int, (h,) bool)
            Each shadowing light's index and its lit pixels among ``rows``.
        chunks : tuple or None
            :meth:`_chunk_boxes` of the tile (None without shadow culling).

        Returns
        -------
        dict
            Key: the blockers' mask as bytes; value: (instance indices (k,) int, [(light,
            (h,) bool selected pixels), ...]).
        """
        plan = self.plan
        count = len(plan.scene.instances)
        everyone = np.arange(count)
        groups = {}
        own = {}
        pick_instance = frame.instance if every else frame.instance[rows]
        if chunks is not None:
            chunk_starts, chunk_lo, chunk_hi, present, pixel_chunk = chunks
        for index, lit in shadowed:
            light = plan.lights[index]
            if not plan.shadow_culling or light.kind == "SUN":
                groups.setdefault(everyone.tobytes(), (everyone, []))[1].append((index, lit))
                continue
            blockers = _chunk_blockers(
                chunk_lo[present],
                chunk_hi[present],
                np.asarray(light.location, dtype=np.float64),
                self._box_lo,
                self._box_hi,
                plan.corners,
            )
            by_blockers = {}
            for chunk, instances in zip(present, blockers, strict=True):
                key = instances.tobytes()
                by_blockers.setdefault(key, (instances, []))[1].append(chunk)
            for key, (instances, chunks) in by_blockers.items():
                if len(chunks) == present.size:
                    selected = lit  # every chunk: all of the light's lit pixels
                else:
                    member = np.zeros(len(chunk_starts), bool)
                    member[chunks] = True
                    selected = lit & member[pixel_chunk]
                # A plane never blocks the shadow rays of its own pixels (see _own_planes).
                for plane in self._planes:
                    if not instances[plane]:
                        continue
                    if plane not in own:
                        own[plane] = pick_instance == plane
                    from_plane = selected & own[plane]
                    if from_plane.any():
                        others = instances.copy()
                        others[plane] = False
                        groups.setdefault(others.tobytes(), (np.flatnonzero(others), []))[1].append(
                            (index, from_plane)
                        )
                        selected = selected & ~own[plane]
                groups.setdefault(key, (np.flatnonzero(instances), []))[1].append((index, selected))
        return groups

    def _trace_shadow_groups(self, groups, origins, shadowed):
        """Trace each group's shadow rays against its instances (any hit).

        Parameters
        ----------
        groups : dict
            :meth:`_shadow_groups`.
        origins : (h, 3) float
            The shadow rays' origins.
        shadowed : list of (int, (h,) bool)

        Returns
        -------
        dict of (k,) int
            The blocked rows of each shadowing light.
        """
        plan = self.plan
        blocked = {index: [] for index, _ in shadowed}
        for instances, members in groups.values():
            if instances.size == 0:
                continue  # nothing can block these rays
            traced = [(index, np.flatnonzero(selected)) for index, selected in members]
            traced = [(index, light_rows) for index, light_rows in traced if light_rows.size]
            if not traced:
                continue
            shadow = self._shadow_rays(
                origins,
                [
                    (index, None if light_rows.size == origins.shape[0] else light_rows)
                    for index, light_rows in traced
                ],
            )
            if instances.size == 1:  # no hierarchy to walk
                hits = plan.scene.instances[int(instances[0])].occluded(shadow)
            else:
                hits = plan.scenes.of(instances).occluded(shadow)
            offset = 0
            for index, light_rows in traced:
                blocked[index].append(light_rows[hits[offset : offset + light_rows.size]])
                offset += light_rows.size
        return {
            index: np.concatenate(parts) if parts else np.zeros(0, np.int64)
            for index, parts in blocked.items()
        }

    def _chunk_columns(self):
        """(chunk starts (K,) int, chunk of each image column (width,) int) of the frame."""
        width = self.plan.size[0]
        chunk_columns = -(-width // SHADOW_CHUNKS)
        starts = np.arange(0, width, chunk_columns)
        return starts, np.arange(width) // chunk_columns


def _chunk_blockers(lo, hi, light, box_lo, box_hi, corners):
    """(K, n) bool: instances that may block a segment from an origin in [lo, hi] to ``light``.

    For each of K boxes of shadow-ray origins, both tests are conservative (an instance they
    reject meets none of the segments):

    1. its box meets the box around the origins' box and the light (widened for rounding);
    2. seen from the light along the axis ±e_k nearest to the direction of the origins' box,
       where every corner of that box and of the instance's lies strictly in front of the
       light (depth > 0): the central projection from the light maps each segment to its
       origin's image, inside the hull of the images of the origins' box corners, and a box to
       the hull of its corners' images; so the instance can meet a segment only if the two
       rectangles around those images meet, and only if its nearest corner is not deeper than
       the deepest corner of the origins' box. Images and depths are padded by the rounding of
       (x − L)/depth: γₙ of the coordinates' size over the depth. Instances behind the light,
       unbounded ones and origins not all in front of it keep test 1 alone.

    Parameters
    ----------
    lo, hi : (K, 3) float
        Boxes of the shadow rays' origins.
    light : (3,) float
    box_lo, box_hi : (n, 3) float
        Widened world boxes of the instances (infinite for unbounded ones).
    corners : (n, 8, 3) float
        Their corners (NaN for unbounded instances).

    Returns
    -------
    (K, n) bool
        True where instance j may block a segment of chunk i.
    """
    # 1. The instances whose box meets the box around the origins' box and the light.
    near, far = _widened_boxes(np.minimum(lo, light), np.maximum(hi, light))
    meets = np.all((box_lo[None] <= far[:, None]) & (box_hi[None] >= near[:, None]), axis=2)
    # 2. Those of them whose projection from the light meets the origins'.
    if lo.shape[0]:
        _project_from_light(meets, lo, hi, light, corners)
    return meets


def _project_from_light(meets, lo, hi, light, corners):
    """Test 2 of :func:`_chunk_blockers`: clear ``meets`` where the projections are apart.

    Parameters
    ----------
    meets : (K, n) bool
        Test 1's verdict, narrowed in place for the instances ahead of the light.
    lo, hi : (K, 3) float
        Boxes of the shadow rays' origins (K ≥ 1).
    light : (3,) float
    corners : (n, 8, 3) float
        The instances' box corners (NaN for unbounded instances, which are left alone).
    """
    origin_corners = _box_corners(list(zip(lo, hi, strict=True))) - light  # (K, 8, 3)
    centre = 0.5 * (lo + hi) - light
    axes = np.argmax(np.abs(centre), axis=1)
    rounding = gamma(BOUNDS_ROUNDINGS)
    scale = np.abs(light).max()
    bounded = np.flatnonzero(np.isfinite(corners).all(axis=(1, 2)))
    if bounded.size == 0:
        return
    corner_relative = corners[bounded] - light  # (b, 8, 3)
    corner_pad = rounding * (np.abs(corner_relative).max(axis=(1, 2)) + scale)  # (b,)

    # The chunks seen along the same axis together (usually all of them).
    for axis in np.unique(axes):
        chunks = np.flatnonzero(axes == axis)
        sign = np.where(centre[chunks, axis] > 0.0, 1.0, -1.0)  # (k,)
        depth = sign[:, None] * origin_corners[chunks, :, axis]  # (k, 8)
        chunks, sign, depth = (values[depth.min(axis=1) > 0.0] for values in (chunks, sign, depth))
        if chunks.size == 0:
            continue
        others = [i for i in range(3) if i != axis]
        # (k, 2) rectangles of the chunks' origin boxes.
        chunk_lo, chunk_hi = _padded_images(origin_corners[chunks], depth, others, rounding, scale)
        corner_depth = sign[:, None, None] * corner_relative[None, :, :, axis]  # (k, b, 8)
        ahead = (corner_depth > 0.0).all(axis=2)  # (k, b)
        with np.errstate(divide="ignore", invalid="ignore"):
            box_image_lo, box_image_hi = _padded_images(
                corner_relative[None], corner_depth, others, rounding, scale
            )
        overlap = np.all(
            (box_image_lo <= chunk_hi[:, None]) & (box_image_hi >= chunk_lo[:, None]), axis=2
        )
        # Depths carry the rounding of x − L: γₙ of the coordinates' size on either side.
        origin_pad = rounding * (np.abs(origin_corners[chunks]).max(axis=(1, 2)) + scale)
        nearer = corner_depth.min(axis=2) - corner_pad <= (depth.max(axis=1) + origin_pad)[:, None]
        # Instances ahead of the light keep the projection's verdict, the others test 1's.
        kept = meets[chunks[:, None], bounded]
        meets[chunks[:, None], bounded] = kept & (~ahead | (overlap & nearer))


def _padded_images(points, depths, others, rounding, scale):
    """The rectangle around the images x/depth of points relative to the light, padded.

    The padding is the rounding of (x − L)/depth (see :func:`_chunk_blockers`): γₙ of the
    coordinates' size over the depth.

    Parameters
    ----------
    points : (..., 8, 3) float
        Box corners relative to the light.
    depths : (..., 8) float
        Their depths along the projection axis (positive).
    others : list of int
        The two axes across the projection axis.
    rounding : float
        γₙ (``gamma(BOUNDS_ROUNDINGS)``).
    scale : float
        |light|∞, the light's share of the coordinates' size.

    Returns
    -------
    lo, hi : (..., 2) float
    """
    image = points[..., others] / depths[..., None]
    size = np.abs(image).max(axis=-2)
    pad = rounding * (
        (np.abs(points).max(axis=(-2, -1)) + scale)[..., None]
        / depths.min(axis=-1)[..., None]
        * (1.0 + size)
        + size
    )
    return image.min(axis=-2) - pad, image.max(axis=-2) + pad
