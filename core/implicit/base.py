"""What every implicit surface shares: nearest-hit selection, the any-hit predicate, hit errors.

A concrete surface supplies the cheap root finding (``_candidates``) and the costlier geometry of
the hits it keeps (``_normal``, ``_uv``, ``_part_residual``), the split PBRT-v4 makes between
``Intersect``/``IntersectP`` and ``InteractionFromIntersection``: ``occluded`` never computes
geometry, ``intersect`` computes it only for the rays that hit and only the fields asked for.

Every query runs in blocks of ``BLOCK_RAYS`` rays: a kernel's dozens of temporaries then stay in
the CPU's cache instead of streaming N-long arrays through memory once per NumPy operation (the
measured cost of the unblocked kernels: 2–4× their arithmetic). A surface may replace the two
steps of a block with a fused kernel on x, y, z component arrays (the sphere does):
``_nearest(rays) -> (t, part, state)`` and ``_block_geometry(...)``, which receives ``state``
(per-ray arrays the root finding already had) for its hits; the results must stay those of the
generic steps, bit for bit (tests/core/implicit/test_kernels.py checks it).
"""

from __future__ import annotations

import numpy as np

from .. import extremes
from ..rays import Hits, Rays
from ..surface import Surface
from ..tolerances import ERROR_SAFETY, POINT_ROUNDINGS, VALUE_ROUNDINGS, gamma

#: Rays per block of every implicit kernel: 16k rays make each float64 temporary 128 KiB, so the
#: twenty or so live at once fit a core's L2 cache (measured in scripts/bench_kernels.py; 8k–64k
#: are within a few percent of each other, 1M-ray temporaries are 2× slower per operation).
BLOCK_RAYS = 16384


def choice(name, value, choices):
    """Return ``value`` if it is one of ``choices`` (an accuracy option), else raise naming it."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def _norm(vectors):
    return np.sqrt(np.einsum("ij,ij->i", vectors, vectors))


def unit(vectors):
    """Rows of ``vectors`` scaled to unit length, shape (N, 3)."""
    return vectors / _norm(vectors)[:, None]


def dot3(ax, ay, az, bx, by, bz):
    """a·b of component arrays, summed as ``np.einsum("ij,ij->i")`` sums three columns.

    einsum adds the x and z products first, then y: ``(ax·bx + az·bz) + ay·by``. The kernels on
    component arrays use the same order, so their results equal the (N, 3) formulas bit for bit,
    but for the sign of a zero: einsum starts from +0.0, so where every product is −0.0 it
    returns +0.0 and this −0.0. A caller whose result feeds a ``copysign`` adds 0.0 (which
    turns −0.0 into +0.0 and changes nothing else).
    """
    total = ax * bx
    total += az * bz
    total += ay * by
    return total


def nearest_candidate(t, part, t_min, t_max):
    """The nearest candidate in [t_min, t_max) of each row, and its part.

    Parameters
    ----------
    t : (N, k) float
        Candidate ray parameters, NaN where none.
    part : (k,) or (N, k) int
    t_min, t_max : (N,) float

    Returns
    -------
    t_hit : (N,) float
        The smallest candidate in range; ``inf`` where none. Ties keep the first column, as
        ``argmin`` does.
    part_hit : (N,) int
        Its part (0 where none).
    """
    count, columns = t.shape
    t_hit = np.full(count, np.inf)
    part_hit = np.zeros(count, dtype=np.int64)
    part = np.asarray(part)
    take = np.empty(count, dtype=bool)
    scratch = np.empty(count, dtype=bool)
    for column in range(columns):
        candidate = t[:, column]
        # In range and strictly nearer than the best so far (NaN compares false: no candidate).
        np.greater_equal(candidate, t_min, out=take)
        take &= np.less(candidate, t_max, out=scratch)
        take &= np.less(candidate, t_hit, out=scratch)
        np.copyto(t_hit, candidate, where=take)
        np.copyto(part_hit, part[column] if part.ndim == 1 else part[:, column], where=take)
    return t_hit, part_hit


def _block_rays(rays, start, stop):
    if start == 0 and stop == len(rays):
        return rays
    return Rays._trusted(
        rays.origins[start:stop],
        rays.directions[start:stop],
        rays.t_min[start:stop],
        rays.t_max[start:stop],
    )


def _blocks(count):
    for start in range(0, count, BLOCK_RAYS):
        yield start, min(start + BLOCK_RAYS, count)


class ImplicitSurface(Surface):
    """Base of the implicit family F(x, y, z) = 0 in the surface's local frame.

    Subclasses implement:

    ``_candidates(rays) -> (t, part)``
        t : (N, k) candidate ray parameters, NaN where there is none or the root lies outside the
        surface's bounded region; part : (k,) or (N, k) int, the part each column belongs to.
    ``_normal(points, part) -> (M, 3)`` unit outward normals at hit points.
    ``_uv(points, part) -> (M, 2)`` surface parameters (NaN where the family has none).
    ``_part_residual(points, part) -> (F, scale, gradient)``
        The defining function of each hit's part at the points, a magnitude bounding its rounding
        error as ``gamma(VALUE_ROUNDINGS) * scale``, and its gradient, for the hit error bound.
    ``value``, ``gradient``, ``contains``, ``bounds``.

    and may replace, with fused kernels giving the same results, ``_nearest`` (the nearest
    candidate in range of a block of rays) and ``_block_geometry`` (the asked fields of a
    block's hits).
    """

    #: Names of the parts, index = part id in ``Hits.part``.
    parts = ("surface",)

    #: The roots come from closed forms: t alone is far cheaper than the hit's geometry.
    cheap_nearest_t = True

    # -- the two steps of a block --------------------------------------------------------------
    def _valid_candidates(self, rays):
        # Overflow, underflow and 0/0 inside a kernel (subnormal directions, 1e200 origins) end
        # as NaN or inf candidates, which are misses: numerical trouble is not an error.
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            t, part = self._candidates(rays)
        part = np.broadcast_to(part, t.shape)
        with np.errstate(invalid="ignore"):
            valid = (t >= rays.t_min[:, None]) & (t < rays.t_max[:, None])
        return np.where(valid, t, np.inf), part

    def _nearest(self, rays):
        """Nearest candidate in [t_min, t_max) of a block of rays: ``(t, part, state)``.

        t, part : (B,) float and int
            ``t`` is ``inf`` where there is none (``-inf`` only for a candidate at
            ``t_min = -inf``).
        state : tuple of (B,) arrays, or None
            What the geometry step may reuse (``_block_geometry`` gets its hits' rows).
        """
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            t, part = self._candidates(rays)
        return (*nearest_candidate(t, part, rays.t_min, rays.t_max), None)

    def _block_geometry(self, origins, directions, t_hit, part, fields, hits, rows, state):
        """Write the asked ``fields`` of M hits into ``hits`` at ``rows``.

        Parameters
        ----------
        origins, directions : (M, 3) float
            The hit rays.
        t_hit : (M,) float
            Their nearest hits (finite).
        part : (M,) int
        fields : frozenset of str
            Non-empty subset of point, normal, uv, error.
        hits : Hits
            The call's output.
        rows : slice or (M,) int
            Where the M hits go in ``hits``.
        state : tuple of (M,) arrays, or None
            ``_nearest``'s state for these hits.
        """
        points = origins + t_hit[:, None] * directions
        if "point" in fields:
            hits.point[rows] = points
        if "normal" in fields:
            hits.normal[rows] = self._normal(points, part)
        if "uv" in fields:
            hits.uv[rows] = self._uv(points, part)
        if "error" in fields:
            hits.error[rows] = self._hit_error(origins, directions, t_hit, points, part)

    # -- queries -------------------------------------------------------------------------------
    def nearest_t(self, rays: Rays) -> np.ndarray:
        """Ray parameter of the nearest hit in [t_min, t_max), no geometry: the cheap query.

        The root finding of :meth:`intersect` without its normals, uv or error bounds (PBRT's
        split): what a depth or object-index pass needs.

        Parameters
        ----------
        rays : Rays
            N rays in the surface's local frame.

        Returns
        -------
        t : (N,) float
            Equal to ``intersect(rays).t``: ``inf`` where there is no hit.
        """
        solved = extremes.solve(self, rays, "nearest_t")
        if solved is not None:
            return solved
        t = np.empty(len(rays))
        for start, stop in _blocks(len(rays)):
            t[start:stop] = self._nearest(_block_rays(rays, start, stop))[0]
        t[~np.isfinite(t)] = np.inf  # a candidate at t_min = −inf is no hit
        return t

    def occluded(self, rays: Rays) -> np.ndarray:
        """(N,) bool: whether any hit lies in [t_min, t_max); no normals or errors are computed."""
        solved = extremes.solve(self, rays, "occluded")
        if solved is not None:
            return solved
        occluded = np.empty(len(rays), dtype=bool)
        for start, stop in _blocks(len(rays)):
            # Candidates in range are < t_max ≤ inf: the nearest is below inf iff there is one.
            np.less(
                self._nearest(_block_rays(rays, start, stop))[0], np.inf, out=occluded[start:stop]
            )
        return occluded

    def _intersect(self, rays, fields, stats):
        """The nearest hit of each ray in [t_min, t_max), geometry only for ``fields``.

        Parameters
        ----------
        rays : Rays
            N rays in the surface's local frame.
        fields : frozenset of str
            Which of point, normal, uv and error to compute (``Surface.intersect``).
        stats : None
            The implicit family keeps no statistics.

        Returns
        -------
        Hits
            t, part (and the asked geometry) of the nearest hit; misses hold inf/NaN/−1.
        """
        solved = extremes.solve(self, rays, "intersect", fields, stats)
        if solved is not None:
            return solved
        count = len(rays)
        hits = _output_hits(count, fields)
        for start, stop in _blocks(count):
            block = _block_rays(rays, start, stop)
            t_hit, part, state = self._nearest(block)
            hit = np.isfinite(t_hit)
            if hit.all():
                # Every ray hits (the common case of rays aimed at the surface): slices, no
                # gather or scatter.
                rows, kept, t_kept = slice(start, stop), slice(None), t_hit
                hits.part[rows] = part
                hits.instance[rows] = 0
            else:
                local = np.flatnonzero(hit)
                rows, kept = start + local, local
                t_kept = t_hit[local]
                t_hit[~hit] = np.inf
                part[~hit] = -1
                hits.part[start:stop] = part
                hits.instance[start:stop] = hit.astype(np.int64) - 1  # 0 hit, −1 miss
                _fill_misses(hits, fields, slice(start, stop))
            hits.t[start:stop] = t_hit
            if fields and t_kept.size:
                if state is not None and isinstance(kept, np.ndarray):
                    state = tuple(array[kept] for array in state)
                with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
                    self._block_geometry(
                        block.origins[kept],
                        block.directions[kept],
                        t_kept,
                        part[kept],
                        fields,
                        hits,
                        rows,
                        state,
                    )
        return hits

    # -- error bound ---------------------------------------------------------------------------
    def _hit_error(self, origins, directions, t_hit, points, part):
        """Conservative estimate of |point − exact hit| for each kept hit, shape (M,).

        Two terms (PBRT-v4 §6.8 bounds the same two effects):

        1. rounding of p = o + t·d itself: γ₃·(|o| + |t|·|d|) per coordinate;
        2. the root's own error along the ray: the exact hit lies where F = 0, at most
           V = |F(p)| + (its rounding) + |∇F|·(term 1) away in value at the exact ray point,
           i.e. V / |∇F · d̂| away in distance to first order, or the nearest root of the
           ray's quadratic F + g·s + h·s² for quadrics (``_ray_curvature``), times
           ``ERROR_SAFETY``.

        Near a grazing contact ∇F · d̂ → 0 and the root is genuinely ill-conditioned, so the
        estimate grows; it is capped by the size of the surface's bounds (the exact hit lies in
        them), never reported as a falsely small number.
        """
        # On component arrays (``dot3`` sums as the einsum of the (M, 3) formulas does).
        dx, dy, dz = _columns(directions)
        speed = np.sqrt(dot3(dx, dy, dz, dx, dy, dz))
        # Term 1: the rounding of p = o + t·d.
        rounding = _point_rounding(origins, dx, dy, dz, t_hit)
        # Term 2: the root's own error along the ray.
        value_error, (gx, gy, gz) = self._value_error(points, part, rounding)
        slope = dot3(gx, gy, gz, dx, dy, dz)
        np.abs(slope, out=slope)
        slope /= speed
        along_ray, discriminant = self._root_reach(
            points, directions / speed[:, None], part, slope, value_error
        )
        self._cap_by_bounds(points, along_ray, discriminant)
        along_ray += rounding
        return along_ray

    def _value_error(self, points, part, rounding):
        """Bound V on |F| at the exact ray points, (M,), and ∇F's components there.

        F at the exact ray point o + t·d, not at its rounded image p: they differ by at most
        |∇F|·``rounding``, which matters for grazing rays, where a tiny residual still means a
        long way along the ray (found by the stability suite: a 1e-3 sphere grazed at 1e-12
        reported 3.5e-12 for a true error of 5.5e-12). V adds F's own rounding,
        ``gamma(VALUE_ROUNDINGS)`` times the part's scale.
        """
        value, scale, grad = self._part_residual(points, part)
        gx, gy, gz = _columns(grad)
        value_error = np.abs(value)
        value_error += gamma(VALUE_ROUNDINGS) * scale
        gradient_length = dot3(gx, gy, gz, gx, gy, gz)
        np.sqrt(gradient_length, out=gradient_length)
        gradient_length *= rounding
        value_error += gradient_length
        return value_error, (gx, gy, gz)

    def _root_reach(self, points, unit, part, slope, value_error):
        """Distance (M,) from p within which the exact root lies, and the discriminant (M,).

        Second order along the ray: F(p + s·d̂) = F + g·s + h·s² exactly for a quadric
        (h = d̂ᵀAd̂, ``_ray_curvature`` at the unit directions ``unit`` (M, 3)). The root
        nearest p then lies within 2V/(|g| + √(g² − 4|h|V)) for any |F| ≤ V (``value_error``,
        g the ``slope`` |∇F·d̂|), which is the first-order V/|g| when h = 0 and grows as the ray
        turns tangent; when g² < 4|h|V (a negative discriminant) no root is certain near p at
        all (a point off by more than the curvature allows: a float32 root seen from 1e6, a
        near-tangent ray) and only the cap by the bounds does (found by the accuracy report:
        first order claimed 2.8e-4 for a true 2e-3 on a float32 sphere of radius 1e-3 seen
        from 1e6). Times ``ERROR_SAFETY``; inf where not finite. ``value_error`` is consumed.
        """
        curvature = np.abs(self._ray_curvature(points, unit, part))
        curvature *= 4.0
        curvature *= value_error
        discriminant = slope * slope
        discriminant -= curvature
        along_ray = np.maximum(discriminant, 0.0)
        np.sqrt(along_ray, out=along_ray)
        along_ray += slope
        value_error *= 2.0
        np.divide(value_error, along_ray, out=along_ray)
        along_ray *= ERROR_SAFETY
        along_ray[~np.isfinite(along_ray)] = np.inf
        return along_ray, discriminant

    def _cap_by_bounds(self, points, along_ray, discriminant):
        """Cap ``along_ray`` (M,) in place by the bounds, where they are finite.

        The exact hit lies in the bounds, at most |p − bounds| + their diagonal from p; where
        the ``discriminant`` is negative the cap is the bound.
        """
        lo, hi = self.bounds()
        if np.isfinite(lo).all() and np.isfinite(hi).all():
            outside = []
            for low, high, p in zip(lo, hi, _columns(points), strict=True):
                below = low - p
                np.maximum(below, p - high, out=below)
                outside.append(np.maximum(below, 0.0, out=below))
            cap = dot3(*outside, *outside)
            np.sqrt(cap, out=cap)
            cap += float(np.linalg.norm(hi - lo))
            np.minimum(along_ray, cap, out=along_ray)
            np.copyto(along_ray, cap, where=discriminant < 0.0)

    # -- extreme ranges (core.extremes): every primitive gives a scaled copy ------------------
    def _can_scale(self):
        return True

    def _ray_curvature(self, points, unit_directions, part):
        """The second-order term h of F(p + s·d̂) = F(p) + (∇F·d̂)·s + h·s² + …, (M,).

        Quadrics override it with their exact d̂ᵀAd̂; the default 0 keeps the first-order
        estimate (the torus, whose quartic's higher terms this does not model).
        """
        return np.zeros(points.shape[0])


def _output_hits(count, fields):
    """Hits for ``count`` rays, to be filled block by block.

    t, part, instance and the asked geometry are left uninitialised (every block writes all of
    its rows); the geometry not asked holds its miss values.
    """

    def geometry(name, shape, miss):
        return np.empty(shape) if name in fields else np.full(shape, miss)

    return Hits(
        t=np.empty(count),
        point=geometry("point", (count, 3), np.nan),
        normal=geometry("normal", (count, 3), np.nan),
        uv=geometry("uv", (count, 2), np.nan),
        error=geometry("error", count, np.inf),
        instance=np.empty(count, dtype=np.int64),
        part=np.empty(count, dtype=np.int64),
    )


def _fill_misses(hits, fields, rows):
    """Miss values into the asked geometry of ``rows`` (the hits among them are written next)."""
    for name in fields:
        getattr(hits, name)[rows] = np.inf if name == "error" else np.nan


# -- helpers of the fused kernels: component arrays ------------------------------------------


def _columns(vectors):
    """The x, y, z columns of (M, 3) ``vectors`` as three (M,) arrays."""
    return vectors[:, 0], vectors[:, 1], vectors[:, 2]


def _store(target, rows, *columns):
    """Write (M,) ``columns`` into the rows ``rows`` of ``target`` ((N,) or (N, k) array)."""
    if len(columns) == 1 and target.ndim == 1:
        target[rows] = columns[0]
        return
    # Interleave in a block-sized buffer (in cache), then one contiguous copy: column by column
    # straight into a large (N, 3) array is 1.5× slower (strided writes to memory).
    target[rows] = _interleaved(*columns)


def _interleaved(*columns):
    """(M, k) array of k (M,) columns."""
    block = np.empty((columns[0].shape[0], len(columns)))
    for index, column in enumerate(columns):
        block[:, index] = column
    return block


def _abs_sum(x, y, z):
    """|x| + |y| + |z| summed in that order (``np.abs(v).sum(axis=1)``'s order), (M,)."""
    total = np.abs(x)
    total += np.abs(y)
    total += np.abs(z)
    return total


def _point_rounding(origins, dx, dy, dz, t_hit):
    """The rounding of p = o + t·d, (M,): gamma(POINT_ROUNDINGS)·Σ (|o| + |t|·|d|)."""
    ox, oy, oz = _columns(origins)
    rounding = _abs_sum(ox, oy, oz)
    reach = _abs_sum(dx, dy, dz)
    reach *= np.abs(t_hit)
    rounding += reach
    rounding *= gamma(POINT_ROUNDINGS)
    return rounding


def azimuth(x, y):
    """The turn u = atan2(y, x)/2π wrapped into [0, 1), (M,).

    Equal to ``np.mod(np.arctan2(y, x) / (2π), 1.0)`` bit for bit (the quotient lies in
    [−½, ½], where ``mod`` adds 1 to negative values, −0 included as +0), at an eighth of
    ``np.mod``'s cost.
    """
    u = np.arctan2(y, x)
    u /= 2.0 * np.pi
    u += u < 0.0
    return u


def _nearest_of_two(t0, t1, t_min, t_max):
    """The nearer of two candidate arrays in [t_min, t_max), ``inf`` where neither, (M,).

    Non-finite candidates are none (``solve_quadratic`` turns them into NaN); the order of t0
    and t1 does not matter, so the quadratic's roots need no sort.
    """
    # +inf is never below t_max, NaN never compares: only −inf needs a test, where some
    # t_min is −inf.
    unbounded_below = bool((t_min == -np.inf).any())
    take = t0 >= t_min
    take &= t0 < t_max
    if unbounded_below:
        take &= np.isfinite(t0)
    t_hit = np.where(take, t0, np.inf)
    np.greater_equal(t1, t_min, out=take)
    take &= t1 < t_max
    take &= t1 < t_hit
    if unbounded_below:
        take &= np.isfinite(t1)
    np.copyto(t_hit, t1, where=take)
    return t_hit


def _stable_roots(a, half_b, c, discriminant):
    """The two roots of a·t² + 2b'·t + c in ``solve_quadratic``'s form, unsorted, (M,) each.

    q = −(b' + sign(b')·√Δ'), t₀ = q/a, t₁ = c/q (Numerical Recipes §5.6): the same operations
    as ``solve_quadratic``, whose sort and NaN clean-up a nearest-root search does not need
    (its range tests reject NaN, and ±inf fails them or the callers' bounded-region tests).
    ``discriminant`` is overwritten.
    """
    q = np.sqrt(discriminant, out=discriminant)
    np.copysign(q, half_b, out=q)
    q += half_b
    np.negative(q, out=q)
    return q / a, np.divide(c, q, out=c)


def _take_nearer(t_hit, part_hit, t, take, part):
    """Where ``take`` and ``t`` is strictly nearer than ``t_hit``, take ``t`` and ``part``.

    Strict, so that of equal candidates the first considered stays (``argmin``'s choice).
    ``take`` is overwritten.
    """
    take &= t < t_hit
    np.copyto(t_hit, t, where=take)
    if part:
        part_hit[take] = part
