"""What every parametric surface P(u, v) shares: the contract of the parametric family.

A concrete surface supplies ``_evaluate`` — the point and its partials, analytic, never finite
differences — (``point`` and ``partials`` read it), its ``domain`` and which parameters are
``periodic``; the unit normal is ∂P/∂u × ∂P/∂v normalised, with the correct limit where the
cross product vanishes (poles, apexes, collapsed patch edges), supplied by ``_singular_normal``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .. import extremes
from ..rays import Hits
from ..surface import Surface
from ..tolerances import (
    ERROR_SAFETY,
    PARAMETRIC_CURVATURE_STEP,
    PARAMETRIC_EVAL_ROUNDINGS,
    PARAMETRIC_FALLBACK_PARTIAL_PAD,
    PARAMETRIC_GRAZING_REACH,
    PARAMETRIC_MAX_ITERATIONS,
    PARAMETRIC_RESIDUAL,
    PARAMETRIC_SEED_RESOLUTION,
    POINT_ROUNDINGS,
    gamma,
)

if TYPE_CHECKING:
    from ..rays import Rays


def _is_integer(value):
    """Whether ``value`` is a whole number (an int, or a float like 32.0; not a bool)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        return False
    return bool(np.isfinite(value)) and float(value).is_integer()


def _broadcast(u, v):
    return np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))


def _unit_rows(vectors):
    length = np.linalg.norm(vectors, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return vectors / length[..., None], length


def singular_mask(p_u, p_v, cross_length=None):
    """Where ∂P/∂u × ∂P/∂v is too small to give a direction.

    Two tests, both relative (``PARAMETRIC_SINGULAR``): the sine of the angle between the
    partials, |P_u × P_v| / (|P_u|·|P_v|), is tiny (parallel partials, or an exact zero); or one
    partial is tiny beside the other. The second catches collapsed Bézier edges, where ∂P/∂u is
    the rounding residue of Σ Bᵢ′(u)·C with four equal C — about 1e-16 long and pointing anywhere,
    so its cross product with ∂P/∂v has a random direction although its sine is not small — and
    the sphere's pole at v = π, where sin v ≈ 1.2e-16.

    Parameters
    ----------
    p_u, p_v : (..., 3) float
        The partials ∂P/∂u and ∂P/∂v.
    cross_length : (...,) float, optional
        |p_u × p_v| when the caller has it already.

    Returns
    -------
    (...,) bool
        True where the normal is singular.
    """
    from ..tolerances import PARAMETRIC_SINGULAR

    size_u = np.linalg.norm(p_u, axis=-1)
    size_v = np.linalg.norm(p_v, axis=-1)
    if cross_length is None:
        cross_length = np.linalg.norm(np.cross(p_u, p_v), axis=-1)
    return ~(cross_length > PARAMETRIC_SINGULAR * size_u * size_v) | ~(
        np.minimum(size_u, size_v) > PARAMETRIC_SINGULAR * np.maximum(size_u, size_v)
    )


def _other_root_behind(signed_slope, bend, reach):
    """The distance back to the model's other root where the reported root may be its pair.

    The model's other root, s = 2(n·d̂)/(n·∂²P[w, w]): when it lies BEHIND the point the
    reported root may be the far one of a near-tangent pair (both seeds of a grazing ray can
    converge to it), and the nearest hit is up to |s| back (found by the stability suite: a
    sphere grazed at 6e-12 reported the exit, 7e-6 past the entry, with a bound of 2.5e-8).
    Only where that root could lie in the ray's range (the model's root, with the safety
    factor, after t_min) and within the model's reach, |κ·s| ≤ PARAMETRIC_GRAZING_REACH (a
    near-tangent pair closer than a seed cell, which the seeds cannot separate; beyond that
    the quadratic's far root is extrapolation, and distinct seeds find a real root there).

    Parameters
    ----------
    signed_slope : (M,) float
        n·d̂.
    bend : (M,) float
        n·∂²P[w, w] (``_ray_curvature``).
    reach : (M,) float
        (t − t_min)·|d|: how far back the ray's range reaches.

    Returns
    -------
    (M,) float
        |s| where the pair is possible, 0 elsewhere.
    """
    other = 2.0 * signed_slope / bend
    return np.where(
        np.isfinite(other)
        & (other < 0.0)
        & (-other * np.abs(bend) <= PARAMETRIC_GRAZING_REACH)
        & (-other <= ERROR_SAFETY * reach),
        -other,
        0.0,
    )


class ParametricSurface(Surface):
    """Base of the parametric family P(u, v), (u, v) in ``domain``.

    Attributes
    ----------
    domain : ((u_min, u_max), (v_min, v_max))
    periodic : (bool, bool)
        Whether u and v wrap around (P(u_min, v) == P(u_max, v), and likewise for v).
    parts : tuple of str
        Part names for ``Hits.part``; a single patch has one.
    """

    domain = ((0.0, 1.0), (0.0, 1.0))
    periodic = (False, False)
    parts = ("surface",)

    #: Key of ``PARAMETRIC_SEED_RESOLUTION`` giving the default cell grid of this kind.
    seed_kind = None
    #: Number of parts evaluated by ``_evaluate(u, v, part)`` (patches of a patch set).
    _part_count = 1

    # -- accuracy ------------------------------------------------------------------------------
    def _set_accuracy(self, residual_tolerance=None, max_iterations=None, seed_resolution=None):
        """Store the intersection accuracy choices (defaults from ``core.tolerances``).

        Parameters
        ----------
        residual_tolerance : float, optional
            Newton stops when |P(u, v) − (o + t·d)| ≤ it × (size + |o| + |t|·|d|).
        max_iterations : int, optional
            Most Newton iterations per run (one run per processed (ray, cell) pair).
        seed_resolution : (int, int), optional
            Cells in u and v (per patch) of the grid with guaranteed bounds that seeds Newton
            (``cells``); changing it rebuilds the cached grid.
        """
        from ..validation import positive

        self.residual_tolerance = positive(
            "residual_tolerance",
            PARAMETRIC_RESIDUAL if residual_tolerance is None else residual_tolerance,
        )
        from ..tolerances import PARAMETRIC_MAX_ITERATIONS_LIMIT, PARAMETRIC_MAX_SEED_CELLS

        iterations = PARAMETRIC_MAX_ITERATIONS if max_iterations is None else max_iterations
        if not _is_integer(iterations) or not 1 <= iterations <= PARAMETRIC_MAX_ITERATIONS_LIMIT:
            raise ValueError(
                f"max_iterations must be an integer from 1 to "
                f"{PARAMETRIC_MAX_ITERATIONS_LIMIT}, got {max_iterations!r}"
            )
        self.max_iterations = int(iterations)
        resolution = (
            PARAMETRIC_SEED_RESOLUTION[self.seed_kind]
            if seed_resolution is None
            else seed_resolution
        )
        try:
            resolution = tuple(resolution)
        except TypeError:
            resolution = ()
        if len(resolution) != 2 or not all(_is_integer(n) and n >= 1 for n in resolution):
            raise ValueError(
                f"seed_resolution must be two positive integers, got {seed_resolution!r}"
            )
        if resolution[0] * resolution[1] > PARAMETRIC_MAX_SEED_CELLS:
            raise ValueError(
                f"seed_resolution {tuple(resolution)!r} asks for "
                f"{resolution[0] * resolution[1]:,} cells per patch, more than the "
                f"{PARAMETRIC_MAX_SEED_CELLS:,} allowed"
            )
        self.seed_resolution = (int(resolution[0]), int(resolution[1]))
        self._seed_cache = None

    def _cell_grid(self):
        """The cached ``cells.CellGrid`` of the current ``seed_resolution`` (built on demand)."""
        from .cells import CellGrid

        if not hasattr(self, "seed_resolution"):
            self._set_accuracy()
        if self._seed_cache is None or self._seed_cache.resolution != self.seed_resolution:
            self._seed_cache = CellGrid(self, self.seed_resolution)
        return self._seed_cache

    # -- evaluation hooks of the intersector ---------------------------------------------------
    def _evaluate(self, u, v, part):
        """(P, ∂P/∂u, ∂P/∂v), each (..., 3), at broadcast parameters (of the given parts).

        Every concrete surface implements this one method, analytically; ``point`` and
        ``partials`` are views of it.
        """
        raise NotImplementedError(f"{type(self).__name__} does not evaluate itself")

    def _partials_at(self, u, v, part):
        return self.partials(u, v)

    def _partial_bounds(self, u0, u1, v0, v1, part):
        """Bounds of ∂P/∂u and ∂P/∂v over cells [u0, u1] × [v0, v1], each (M,) arrays.

        Returns ((pu_lo, pu_hi), (pv_lo, pv_hi)), each (M, 3): every value of the partials over
        the cell lies in these boxes (the cells' guaranteed bounds rest on them, see
        ``cells``). Every family of the core implements it by interval evaluation
        (``interval``) or a convex hull. This fallback, for surfaces that do not, samples the
        partials on a 5 × 5 grid of the cell and widens their range by half its width and by
        ``PARAMETRIC_FALLBACK_PARTIAL_PAD`` of the largest partial: a heuristic, not a proof.
        """
        s = np.linspace(0.0, 1.0, 5)
        uu = u0[:, None, None] + (u1 - u0)[:, None, None] * s[None, :, None]
        vv = v0[:, None, None] + (v1 - v0)[:, None, None] * s[None, None, :]
        uu, vv = np.broadcast_arrays(uu, vv)
        pp = None if part is None else np.broadcast_to(np.asarray(part)[:, None, None], uu.shape)
        _, p_u, p_v = self._evaluate(uu, vv, pp)
        out = []
        for partial in (p_u, p_v):
            flat = partial.reshape(partial.shape[0], -1, 3)
            lo, hi = flat.min(axis=1), flat.max(axis=1)
            pad = (
                0.5 * (hi - lo)
                + PARAMETRIC_FALLBACK_PARTIAL_PAD * np.abs(flat).max(axis=(1, 2))[:, None]
            )
            out.append((lo - pad, hi + pad))
        return tuple(out)

    def _cell_hull(self, u0, u1, v0, v1, part):
        """The control points (M, 4, 4, 3) of each cell's Bézier piece, or None.

        Their convex hull contains the piece. Bézier pieces have them (the subdivided control
        points); analytic families return None and their cells' boxes come from the partials'
        bounds.
        """
        return None

    def mixed_partial(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """The mixed partial ∂²P/∂u∂v: used for the limit normal on collapsed edges.

        Parameters
        ----------
        u, v : (...,) float
            Broadcastable parameter arrays.

        Returns
        -------
        (..., 3) float
        """
        raise NotImplementedError(f"{type(self).__name__} has no mixed partial")

    def _mixed_at(self, u, v, part):
        return self.mixed_partial(u, v)

    def wrap(self, u: ArrayLike, v: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The canonical parameters of the same points: periodic parameters into [lo, hi).

        Surfaces with a twisted seam (Möbius strip, Klein bottle), where P(u + period, v) is
        P(u, σ(v)) for a reflection σ, override this. Non-periodic parameters pass unchanged.

        Parameters
        ----------
        u, v : (...,) float
            Parameters of the same shape.

        Returns
        -------
        u, v : (...,) float
            New arrays, wrapped.
        """
        u = np.array(u, dtype=np.float64, copy=True)
        v = np.array(v, dtype=np.float64, copy=True)
        for value, (lo, hi), periodic in zip((u, v), self.domain, self.periodic, strict=True):
            if periodic:
                wrapped = lo + np.mod(value - lo, hi - lo)
                # mod of a tiny negative number rounds to the period itself: that is lo.
                value[...] = np.where(wrapped >= hi, lo, wrapped)
        return u, v

    def point(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """The surface point P(u, v).

        Parameters
        ----------
        u, v : (...,) float
            Broadcastable parameter arrays.

        Returns
        -------
        (..., 3) float
        """
        return self._evaluate(*_broadcast(u, v), None)[0]

    def partials(self, u: ArrayLike, v: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The analytic partials (∂P/∂u, ∂P/∂v).

        Parameters
        ----------
        u, v : (...,) float
            Broadcastable parameter arrays.

        Returns
        -------
        p_u, p_v : (..., 3) float
        """
        return self._evaluate(*_broadcast(u, v), None)[1:]

    def normal(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """The unit normal ∂P/∂u × ∂P/∂v / |…|; the limit where it vanishes.

        Never NaN and never a zero vector: where the cross product is zero or below the
        rounding level of the partials, ``_singular_normal`` gives the limit.

        Parameters
        ----------
        u, v : (...,) float
            Broadcastable parameter arrays.

        Returns
        -------
        (..., 3) float
        """
        return self._normal_at(u, v, None)

    def _normal_at(self, u, v, part):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        p_u, p_v = self._partials_at(u, v, part)
        cross = np.cross(p_u, p_v)
        length = np.linalg.norm(cross, axis=-1)
        singular = singular_mask(p_u, p_v, length)
        with np.errstate(invalid="ignore", divide="ignore"):
            normal = cross / length[..., None]
        if singular.any():
            if part is None:
                normal[singular] = self._singular_normal(u[singular], v[singular])
            else:
                part = np.broadcast_to(part, u.shape)
                normal[singular] = self._singular_normal_at(
                    u[singular], v[singular], part[singular]
                )
        return normal

    def _singular_normal(self, u, v):
        """Limit of the unit normal at parameters where ∂P/∂u × ∂P/∂v vanishes, (M, 3)."""
        return self._edge_limit_normal(u, v, None)

    def _singular_normal_at(self, u, v, part):
        return self._singular_normal(u, v)

    def _edge_limit_normal(self, u, v, part):
        """The normal's limit where one partial vanishes (a collapsed edge, a pole, an apex).

        If ∂P/∂u = 0 at (u, v) — the edge v = v₀ collapsed to a point — then
        ∂P/∂u(u, v₀ + h) = h·∂²P/∂u∂v + O(h²), so ∂P/∂u × ∂P/∂v → h·(∂²P/∂u∂v × ∂P/∂v) and the
        unit normal tends to sign(h)·(∂²P/∂u∂v × ∂P/∂v) normalised, h the side of approach:
        from inside the domain, i.e. h < 0 on the upper half of the v range, h > 0 on the lower.
        Likewise with u and v exchanged when ∂P/∂v = 0. Where that second-order term vanishes
        too (a cusp), the normal a step of 1e-6 of the span into the domain is the fallback.
        """
        u = np.asarray(u, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        p_u, p_v = self._partials_at(u, v, part)
        p_uv = self._mixed_at(u, v, part)
        (u_lo, u_hi), (v_lo, v_hi) = self.domain
        side_v = np.where(v > 0.5 * (v_lo + v_hi), -1.0, 1.0)
        side_u = np.where(u > 0.5 * (u_lo + u_hi), -1.0, 1.0)
        u_vanishes = (np.linalg.norm(p_u, axis=-1) <= np.linalg.norm(p_v, axis=-1))[..., None]
        limit = np.where(
            u_vanishes,
            side_v[..., None] * np.cross(p_uv, p_v),
            side_u[..., None] * np.cross(p_u, p_uv),
        )
        normal, length = _unit_rows(limit)
        scale = np.linalg.norm(p_uv, axis=-1) * np.maximum(
            np.linalg.norm(p_u, axis=-1), np.linalg.norm(p_v, axis=-1)
        )
        from ..tolerances import PARAMETRIC_CUSP_STEP, PARAMETRIC_SINGULAR

        cusp = ~(length > PARAMETRIC_SINGULAR * scale)
        if np.any(cusp):
            step = PARAMETRIC_CUSP_STEP
            u_in = np.where(u_vanishes[..., 0], u, u + side_u * step * (u_hi - u_lo))
            v_in = np.where(u_vanishes[..., 0], v + side_v * step * (v_hi - v_lo), v)
            q_u, q_v = self._partials_at(
                u_in[cusp], v_in[cusp], None if part is None else np.asarray(part)[cusp]
            )
            normal[cusp] = _unit_rows(np.cross(q_u, q_v))[0]
        return normal

    # -- extreme ranges (core.extremes) -------------------------------------------------------
    def _scaled_args(self, exponent):
        """The constructor's arguments for a copy scaled by 2^exponent, or None.

        None means no copy: such a surface is solved unscaled, only its rays rescaled.
        """
        return None

    def _can_scale(self):
        return self._scaled_args(0) is not None

    def _scaled(self, exponent):
        """A copy scaled by 2^exponent (exact), with the same accuracy choices."""
        residual, iterations = self._accuracy()
        return type(self)(
            *self._scaled_args(exponent),
            residual_tolerance=residual,
            max_iterations=iterations,
            seed_resolution=self.seed_resolution,
        )

    # -- queries -------------------------------------------------------------------------------
    def _accuracy(self):
        if not hasattr(self, "seed_resolution"):
            self._set_accuracy()
        return self.residual_tolerance, self.max_iterations

    def _new_stats(self, rays):
        from .newton import NewtonStats

        return NewtonStats()

    def occluded(self, rays: Rays) -> np.ndarray:
        """Whether a converged root lies in [t_min, t_max); no normals or errors.

        Parameters
        ----------
        rays : Rays
            N rays, in the surface's frame.

        Returns
        -------
        (N,) bool
        """
        solved = extremes.solve(self, rays, "occluded")
        if solved is not None:
            return solved
        from .newton import find_roots

        found, _ = find_roots(self, rays, *self._accuracy(), nearest=False)
        blocked = np.zeros(len(rays), dtype=bool)
        blocked[found["ray"]] = True
        return blocked

    def _intersect(self, rays, fields, stats):
        """The nearest hit of each ray in [t_min, t_max), by seeded Newton (see ``newton``).

        Parameters
        ----------
        rays : Rays
            N rays in the surface's local frame.
        fields : frozenset of str
            The geometry to compute (``Surface.intersect``).
        stats : NewtonStats or None
            Filled with the call's statistics when given (``intersect_with_stats``).

        Returns
        -------
        Hits
            t, point (o + t·d), normal (``normal(u, v)`` of the root), uv = (u, v) in
            ``domain``, error, part. Rays with a deepest-level cell whose Newton run found no
            root inside it, and no root elsewhere, are misses counted in ``stats.failures``.
        """
        solved = extremes.solve(self, rays, "intersect", fields, stats)
        if solved is not None:
            return solved
        from .newton import find_roots

        found, call_stats = find_roots(self, rays, *self._accuracy())
        if stats is not None:
            stats.__dict__.update(call_stats.__dict__)
        hits = Hits.misses(len(rays))
        rows = found["ray"]
        if rows.size:
            t = found["t"]
            hits.t[rows] = t
            hits.instance[rows] = 0
            hits.part[rows] = found["part"]
            if "uv" in fields:
                hits.uv[rows] = np.stack([found["u"], found["v"]], axis=1)
            if fields - {"uv"}:
                origins, directions = rays.origins[rows], rays.directions[rows]
                points = origins + t[:, None] * directions
                if "point" in fields:
                    hits.point[rows] = points
                if "normal" in fields or "error" in fields:
                    normal = self._normal_at(
                        found["u"], found["v"], None if self._part_count == 1 else found["part"]
                    )
                    if "normal" in fields:
                        hits.normal[rows] = normal
                    if "error" in fields:
                        hits.error[rows] = self._hit_error(
                            origins,
                            directions,
                            t,
                            points,
                            normal,
                            found["u"],
                            found["v"],
                            found["part"],
                            rays.t_min[rows],
                        )
        return hits

    def _hit_error(self, origins, directions, t, points, normal, u, v, part, t_min):
        """Conservative bound on |point − exact hit| for converged roots, shape (M,).

        The exact hit lies on the ray at some t*, so |point − exact| = |t − t*|·|d|. Along the
        ray the distance to the surface behaves as φ(s) = φ₀ + g·s + h·s² (s the distance from
        the reported point, g = n·d̂, 2h the normal curvature of the surface in the direction of
        d̂'s tangential part), |φ₀| ≤ V with V the residual |F|, F = P(u, v) − (o + t·d) AT THE
        REPORTED (u, v, t) — not the residual Newton stopped at: the polish step after it can
        move a grazing root far, and a loose tolerance stops Newton where the ray merely passes
        within the tolerance of the surface (found by the accuracy report: with
        residual_tolerance=1e-9 grazing rays on the torus reported a point at the tangency of a
        near miss, 0.66 from the exact hit behind it, with a bound of 1e-4). Terms:

        1. rounding of p = o + t·d: γ₃·(|o|₁ + |t|·|d|₁);
        2. ``ERROR_SAFETY`` × the nearest root of the model, 2V/(|g| + √(g² − 4|h|V)), V being
           |F| plus its rounding γ(PARAMETRIC_EVAL_ROUNDINGS)·(size + |o|₁ + |t|·|d|₁): the
           implicit quadrics' second-order bound; it is the first-order V/|g| when h = 0 and
           grows as the ray turns tangent. When g² < 4|h|V no root is certain near the point
           at all and only the cap, the bounds' size (the exact hit lies in them), bounds it.
           h comes from ∂²P along the tangential direction, a central difference of the
           analytic partials (``_ray_curvature``); where the Jacobian is singular (poles,
           collapsed edges) the model stays first order, the normal there being the limit
           normal;
        3. where the model's other root, 2(n·d̂)/(n·∂²P[w, w]), lies behind the point within
           the ray's range, the distance to it: the reported root may be the far one of a
           near-tangent pair, and the nearest hit is then that far back.
        """
        speed = np.linalg.norm(directions, axis=1)
        unit = directions / speed[:, None]
        # 1. The rounding of the point.
        extent = np.abs(origins).sum(axis=1) + np.abs(t) * np.abs(directions).sum(axis=1)
        rounding = gamma(POINT_ROUNDINGS) * extent
        # 2. The second-order model's nearest root about the point.
        size = self._cell_grid().size
        part_arg = None if self._part_count == 1 else part
        surface_point, p_u, p_v = self._evaluate(*_broadcast(u, v), part_arg)
        residual = np.linalg.norm(surface_point - (origins + t[:, None] * directions), axis=1)
        value_error = residual + gamma(PARAMETRIC_EVAL_ROUNDINGS) * (size + extent) + rounding
        signed_slope = np.einsum("ij,ij->i", normal, unit)
        slope = np.abs(signed_slope)
        bend = self._ray_curvature(u, v, part_arg, p_u, p_v, normal, unit)
        curvature = np.abs(bend)  # 2|h|: twice the model's |h| = ½|n·∂²P[w, w]|
        discriminant = slope * slope - 4.0 * curvature * value_error
        with np.errstate(divide="ignore", invalid="ignore"):
            second_order = 2.0 * value_error / (slope + np.sqrt(np.maximum(discriminant, 0.0)))
            along_ray = ERROR_SAFETY * second_order
            # 3. The model's other root, where it lies behind the point.
            behind = _other_root_behind(signed_slope, bend, (t - t_min) * speed)
            along_ray = np.maximum(along_ray, ERROR_SAFETY * (behind + second_order))
        along_ray = np.where(np.isfinite(along_ray), along_ray, np.inf)
        # The cap: the exact hit lies in the bounds.
        cap = self._bounds_cap(points)
        along_ray = np.where(discriminant < 0.0, cap, np.minimum(along_ray, cap))
        return rounding + along_ray

    def _bounds_cap(self, points):
        """A bound on the distance from points to any point of the surface's bounds, (M,).

        Parameters
        ----------
        points : (M, 3) float

        Returns
        -------
        (M,) float
            The distance to the box plus its diagonal.
        """
        lo, hi = self.bounds()
        outside = np.maximum(np.maximum(lo - points, points - hi), 0.0)
        return np.linalg.norm(outside, axis=1) + float(np.linalg.norm(hi - lo))

    def _ray_curvature(self, u, v, part, p_u, p_v, normal, unit):
        """n·∂²P[w, w] per hit, (M,), signed: the normal curvature along d̂'s tangential part.

        w = (a, b) solves P_u·a + P_v·b = d̂ − (n·d̂)n in least squares; then
        h = ½ n·∂²P[w, w], the second derivative of P along w taken as a central difference of
        the analytic first partials at ±λw (λ·|w| = ``PARAMETRIC_CURVATURE_STEP`` of the
        domain span; its truncation error is O(λ²) relative, covered by ``ERROR_SAFETY``).
        Where the Gram matrix of the partials is singular, 0 (first order).
        """
        guu = np.einsum("ij,ij->i", p_u, p_u)
        guv = np.einsum("ij,ij->i", p_u, p_v)
        gvv = np.einsum("ij,ij->i", p_v, p_v)
        bu = np.einsum("ij,ij->i", p_u, unit)
        bv = np.einsum("ij,ij->i", p_v, unit)
        det = guu * gvv - guv * guv
        singular = singular_mask(p_u, p_v)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            a = (gvv * bu - guv * bv) / det
            b = (guu * bv - guv * bu) / det
            (u_lo, u_hi), (v_lo, v_hi) = self.domain
            span = np.hypot(a / (u_hi - u_lo), b / (v_hi - v_lo))
            lam = PARAMETRIC_CURVATURE_STEP / span
            ok = ~singular & np.isfinite(lam) & (span > 0)
        h = np.zeros(u.shape)
        if not ok.any():
            return h
        a, b, lam = a[ok], b[ok], lam[ok]
        uu, vv = u[ok], v[ok]
        sub_part = None if part is None else np.asarray(part)[ok]
        _, pu_plus, pv_plus = self._evaluate(uu + lam * a, vv + lam * b, sub_part)
        _, pu_minus, pv_minus = self._evaluate(uu - lam * a, vv - lam * b, sub_part)
        second = ((pu_plus - pu_minus) * a[:, None] + (pv_plus - pv_minus) * b[:, None]) / (
            2.0 * lam[:, None]
        )
        value = np.einsum("ij,ij->i", normal[ok], second)
        h[ok] = np.where(np.isfinite(value), value, np.inf)
        return h

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """An axis-aligned box containing the whole surface.

        Returns
        -------
        lo, hi : (3,) float
        """
        raise NotImplementedError
