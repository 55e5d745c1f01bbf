"""``ImplicitFormula``: the surface F(x, y, z) = 0 of a user formula inside a box.

The surface is the zero set of F inside the axis-aligned box ``bounds = (lo, hi)`` (POV-Ray's
``contained_by``; the box faces themselves are not part of it: the surface is "open"). Points
where F < 0 are inside; the normal is the unit gradient ∇F/|∇F|, pointing outward, toward
increasing F.

Ray intersection by guaranteed root isolation
---------------------------------------------
Along a ray g(t) = F(o + t·d). Each ray is clipped to the box, then a frontier of t-segments is
refined in rounds, vectorised over all (ray, segment) pairs of a block of rays at once:

1. each round takes, per ray, its nearest ``IMPLICIT_FORMULA_SEGMENTS_PER_RAY`` pending segments
   and evaluates the interval enclosure of F and of ∇F over the segment's axis-aligned box
   (``Formula.interval_gradient``, outward rounded), and of g at the segment's midpoint;
2. a segment whose enclosure excludes 0 (or where F is NaN throughout) holds no root: it is
   discarded (a proof);
3. where the slope bound D ⊇ g'(T) = ∇F(T)·d excludes 0, an interval Newton step
   T ← T ∩ (m − G(m)/D) contracts it; an empty result is a proof of no root, a result strictly
   inside T a proof of exactly one root (the interval Newton existence theorem); a step that
   keeps more than ``IMPLICIT_FORMULA_NEWTON_CONTRACTION`` of T, or no Newton step at all, is
   followed by a bisection;
4. a segment on which F is defined with opposite signs of g at its two ends holds a crossing of
   F through 0 (a root, or a jump of a discontinuous F such as ``floor``, or a pole such as
   that of ``1/x``: the boundary of the inside region {F < 0}); a proven segment prunes every
   farther segment of its ray;
5. a segment narrower than the accuracy asked (``relative_tolerance`` times the box diagonal,
   never below the rounding floor of its points) whose enclosure still holds 0 is a leaf; when
   a leaf is the nearest pending segment of its ray, every nearer part of the ray has been
   proven empty and the leaf is the hit.

Normals are the unit gradient from the formula's forward-mode ``gradient``. Where the hit's
bracket may hold a jump of F (its interval partials are unbounded: ``floor``, ``sign``, a switch
of ``select``) or ∇F is zero or not finite there, ∇F says nothing about the crossing and the
normal is ±d̂ by the direction of the crossing (+d̂ where F rises through 0, else −d̂).

The hit's t is then polished by ``IMPLICIT_FORMULA_POLISH_STEPS`` real Newton steps on the exact
value (kept inside the leaf), and its error bound is the distance along the ray to the far end
of the leaf (or of a tighter bracket proven around the polished t), plus the point's rounding.

Honest reports
--------------
A leaf with no proof (no sign change, no Newton certificate: a tangential double root, the edge
of a NaN region where F tends to 0) is still reported as a hit, because F is zero there to
within what float64 intervals can resolve, and counted as ``unresolved`` in the statistics;
its bound reaches over the band after it where F cannot be told from 0. An unresolved leaf
whose enclosure is unbounded while evenly spaced sample points (all but two at most) have the
same proven sign is dismissed as a phantom of loose intervals and the search goes on past it
(``DISMISSED`` where nothing is found after it); a bounded enclosure is never dismissed, since
a double root such as that of (x² − 1)² looks the same at sample points. A ray still undecided
after ``max_rounds`` rounds is reported as a hit only where a root is proven on it, with an
error bound reaching back over the nearer unresolved segments; without a
proven root it is a miss. Both are counted (``ImplicitFormulaStats.limited``) and flagged per
ray in ``ImplicitFormulaStats.status``. NaN regions of F are "no surface there": they never
raise and no NumPy warning escapes.

Where F is zero on a whole region (``0*x``, ``floor(10*x) - floor(10*y)``) the first point of
the region is an unresolved hit whose bound reaches to the region's end. How often a leaf stays
unresolved depends on how tight the formula's intervals are: ``mod`` by an inexact literal
(``mod(x, 0.1)``: 0.1 is not a float) encloses the whole period even at a point, and an interval
divisor touching 0 gives [−∞, ∞] (``exp(-1/(x*x))`` near x = 0), so such formulas yield
unresolved leaves (flagged, never silent) where a tighter enclosure would prove or discard.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .. import extremes
from ..rays import Hits, Rays
from ..surface import Surface
from ..tolerances import (
    IMPLICIT_FORMULA_BAND_STEPS,
    IMPLICIT_FORMULA_BLOCK_RAYS,
    IMPLICIT_FORMULA_CLOSED_LEVELS,
    IMPLICIT_FORMULA_DISMISS_SAMPLES,
    IMPLICIT_FORMULA_MAX_RELATIVE_TOLERANCE,
    IMPLICIT_FORMULA_MAX_RESTARTS,
    IMPLICIT_FORMULA_MAX_ROUNDS,
    IMPLICIT_FORMULA_MAX_ROUNDS_LIMIT,
    IMPLICIT_FORMULA_MIN_RELATIVE_TOLERANCE,
    IMPLICIT_FORMULA_NEWTON_CONTRACTION,
    IMPLICIT_FORMULA_NEWTON_ROUNDINGS,
    IMPLICIT_FORMULA_POLISH_STEPS,
    IMPLICIT_FORMULA_RELATIVE_TOLERANCE,
    IMPLICIT_FORMULA_SEGMENTS_PER_RAY,
    IMPLICIT_FORMULA_SLOPE_ROUNDINGS,
    IMPLICIT_FORMULA_T_ULPS,
    POINT_ROUNDINGS,
    gamma,
)
from .formula import Formula, parse

VARIABLES = ("x", "y", "z")

#: Per-ray outcomes in ``ImplicitFormulaStats.status``.
MISS = 0  #: every part of the ray in the box was proven free of roots
CERTIFIED = 1  #: hit at a root proven unique in its leaf by interval Newton
SIGN_CHANGE = 2  #: hit at a proven crossing: F defined, of opposite signs at the leaf's ends
UNRESOLVED = 3  #: hit at a leaf holding 0 without proof (double root, NaN edge)
LIMITED_HIT = 4  #: round limit reached; hit at a proven root, nearer segments unresolved
LIMITED_MISS = 5  #: round limit reached with no proven root: reported as a miss
DISMISSED = 6  #: no root proven; the last leaf holding 0 was dismissed (see _resolve)
STATUS_NAMES = (
    "miss",
    "certified",
    "sign_change",
    "unresolved",
    "limited_hit",
    "limited_miss",
    "dismissed",
)


@dataclass
class ImplicitFormulaStats:
    """Statistics of one ``ImplicitFormula.intersect_with_stats`` call.

    Attributes
    ----------
    rays : int
        Rays asked.
    rounds : int
        Rounds of root isolation, summed over the call's blocks of rays.
    segments : int
        Segment enclosures evaluated (interval F and ∇F over a box).
    newton_steps : int
        Interval Newton contractions applied.
    certified, sign_changes, unresolved : int
        Hits by kind (see ``status``).
    limited : int
        Rays that reached ``max_rounds`` undecided (hit or miss).
    dismissed : int
        Unresolved leaves dismissed as phantoms of loose intervals (the search went on past
        them; a ray ending so has the status ``DISMISSED``).
    status : (N,) int8
        Per ray: ``MISS``, ``CERTIFIED``, ``SIGN_CHANGE``, ``UNRESOLVED``, ``LIMITED_HIT``,
        ``LIMITED_MISS`` or ``DISMISSED`` (names in ``STATUS_NAMES``).
    """

    rays: int = 0
    rounds: int = 0
    segments: int = 0
    newton_steps: int = 0
    certified: int = 0
    sign_changes: int = 0
    unresolved: int = 0
    limited: int = 0
    dismissed: int = 0
    status: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int8))


def _as_formula(expression, parameters):
    if isinstance(expression, Formula):
        if expression.variables != VARIABLES:
            raise ValueError(
                f"expression must be a formula of the variables x, y, z, got one "
                f"of {', '.join(expression.variables)}"
            )
        if parameters:
            expression = expression.with_parameters(**dict(parameters))
        return expression
    if not isinstance(expression, str):
        raise ValueError(
            f"expression must be a formula text or a Formula, got {type(expression).__name__}"
        )
    if parameters is not None and not hasattr(parameters, "items"):
        raise ValueError(f"parameters must be a mapping of names to numbers, got {parameters!r}")
    return parse(expression, VARIABLES, parameters)


def _as_bounds(bounds):
    try:
        lo, hi = bounds
        lo = np.array(lo, dtype=np.float64).reshape(-1)
        hi = np.array(hi, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"bounds must be a pair (lo, hi) of 3-vectors, got {bounds!r}") from None
    if lo.shape != (3,) or hi.shape != (3,):
        raise ValueError(
            f"bounds must be a pair (lo, hi) of 3-vectors, got shapes {lo.shape} and {hi.shape}"
        )
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise ValueError(f"bounds must be finite, got lo={lo.tolist()}, hi={hi.tolist()}")
    if not (lo < hi).all():
        raise ValueError(
            f"bounds must have lo < hi on every axis, got lo={lo.tolist()}, hi={hi.tolist()}"
        )
    with np.errstate(over="ignore"):
        diagonal = float(np.linalg.norm(hi - lo))
    if not np.isfinite(diagonal):
        raise ValueError(f"bounds are too large for float64: lo={lo.tolist()}, hi={hi.tolist()}")
    return lo, hi


class ImplicitFormula(Surface):
    """The surface F(x, y, z) = 0 of a formula inside an axis-aligned box.

    Parameters
    ----------
    expression : str or Formula
        F in the formula language (``core.formula``) of the variables x, y, z. F < 0 is inside.
    bounds : ((3,), (3,)) float
        The box ``(lo, hi)`` containing the surface (``contained_by``), lo < hi on every axis.
    parameters : Mapping of str to float, optional
        Named parameters of the formula and their values.
    relative_tolerance : float, optional
        Accuracy of each root: its certified t-interval is refined to at most this fraction of
        the box diagonal along the ray (default ``IMPLICIT_FORMULA_RELATIVE_TOLERANCE``), within
        [``IMPLICIT_FORMULA_MIN_RELATIVE_TOLERANCE``, ``IMPLICIT_FORMULA_MAX_RELATIVE_TOLERANCE``].
    max_rounds : int, optional
        Rounds of root isolation after which a ray is reported undecided (default
        ``IMPLICIT_FORMULA_MAX_ROUNDS``, at most ``IMPLICIT_FORMULA_MAX_ROUNDS_LIMIT``).

    Raises
    ------
    FormulaError
        For a text outside the language (a ``ValueError`` with the position).
    ValueError
        For a bad box, option, parameter, or a formula of other variables, naming the argument.
    """

    parts = ("surface",)
    cheap_nearest_t = False

    def __init__(
        self,
        expression: str,
        bounds: tuple[ArrayLike, ArrayLike] = ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0)),
        parameters: Mapping[str, float] | None = None,
        *,
        relative_tolerance: float = IMPLICIT_FORMULA_RELATIVE_TOLERANCE,
        max_rounds: int = IMPLICIT_FORMULA_MAX_ROUNDS,
    ) -> None:
        self.formula = _as_formula(expression, parameters)
        self.lo, self.hi = _as_bounds(bounds)
        self.diagonal = float(np.linalg.norm(self.hi - self.lo))
        if (
            isinstance(relative_tolerance, bool)
            or not isinstance(relative_tolerance, (int, float, np.integer, np.floating))
            or not (
                IMPLICIT_FORMULA_MIN_RELATIVE_TOLERANCE
                <= relative_tolerance
                <= IMPLICIT_FORMULA_MAX_RELATIVE_TOLERANCE
            )
        ):
            raise ValueError(
                f"relative_tolerance must be a number from "
                f"{IMPLICIT_FORMULA_MIN_RELATIVE_TOLERANCE} to "
                f"{IMPLICIT_FORMULA_MAX_RELATIVE_TOLERANCE}, "
                f"got {relative_tolerance!r}"
            )
        self.relative_tolerance = float(relative_tolerance)
        whole = isinstance(max_rounds, (int, np.integer)) and not isinstance(max_rounds, bool)
        if not whole or not 1 <= max_rounds <= IMPLICIT_FORMULA_MAX_ROUNDS_LIMIT:
            raise ValueError(
                f"max_rounds must be an integer from 1 to "
                f"{IMPLICIT_FORMULA_MAX_ROUNDS_LIMIT}, got {max_rounds!r}"
            )
        self.max_rounds = int(max_rounds)

    def __repr__(self):
        return (
            f"ImplicitFormula({self.formula.text!r}, bounds=({self.lo.tolist()}, "
            f"{self.hi.tolist()}), parameters={dict(self.formula.parameters)})"
        )

    @property
    def expression(self) -> str:
        """The formula text."""
        return self.formula.text

    @property
    def parameters(self) -> Mapping[str, float]:
        """Read-only parameter values."""
        return self.formula.parameters

    def with_parameters(self, **values: float) -> ImplicitFormula:
        """The same surface with some parameter values replaced (no re-parse)."""
        return ImplicitFormula(
            self.formula.with_parameters(**values),
            (self.lo, self.hi),
            relative_tolerance=self.relative_tolerance,
            max_rounds=self.max_rounds,
        )

    # -- the interface -------------------------------------------------------------------------
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The box ``(lo, hi)``, each (3,)."""
        return self.lo.copy(), self.hi.copy()

    def value(self, points: ArrayLike) -> np.ndarray:
        """F at (M, 3) points, shape (M,); NaN where F is undefined."""
        points = np.asarray(points, dtype=np.float64)
        with np.errstate(all="ignore"):
            return self.formula(points[..., 0], points[..., 1], points[..., 2])

    def gradient(self, points: ArrayLike) -> np.ndarray:
        """∇F at (M, 3) points, shape (M, 3) (exact forward-mode derivatives)."""
        points = np.asarray(points, dtype=np.float64)
        with np.errstate(all="ignore"):
            return self.formula.gradient(points[..., 0], points[..., 1], points[..., 2])[1]

    @property
    def closed(self) -> bool:
        """Whether {F < 0} is a solid the box leaves whole (a CSG operand).

        Proven by interval evaluation that F > 0, and defined, on all six faces of the box
        (see :func:`positive_on_box_faces`); computed once.
        """
        cached = self.__dict__.get("_closed")
        if cached is None:
            cached = positive_on_box_faces(self.formula, self.lo, self.hi)
            self.__dict__["_closed"] = cached
        return cached

    def contains(self, points: ArrayLike) -> np.ndarray:
        """(M,) bool: F < 0 inside the box."""
        points = np.asarray(points, dtype=np.float64)
        inside = ((points >= self.lo) & (points <= self.hi)).all(axis=-1)
        with np.errstate(invalid="ignore"):
            return inside & (self.value(points) < 0.0)

    def _new_stats(self, rays):
        return ImplicitFormulaStats(rays=len(rays), status=np.zeros(len(rays), dtype=np.int8))

    def _extreme(self, rays):
        """Rows beyond float64's comfortable range, rescaled (``core.extremes``), or None.

        Directions far from unit length are scaled by powers of two (t comes back exactly) and
        far origins are moved exactly to the ray's closest approach to the frame origin, as
        for the built-in primitives; the formula itself is never rescaled.
        """
        rows = extremes.extreme_rows(True, rays)
        if rows is None:
            return None, None
        return rows, extremes.Rescaled(rays, rows, 0)

    def occluded(self, rays: Rays) -> np.ndarray:
        """(N,) bool: whether a root of F lies on the ray in [t_min, t_max) inside the box.

        Stops at the first proven root of each ray (not necessarily the nearest).
        """
        rows, rescaled = self._extreme(rays)
        if rows is not None:
            out = np.zeros(len(rays), dtype=bool)
            rest = np.setdiff1d(np.arange(len(rays)), rows)
            out[rest] = self.occluded(rays.subset(rest))
            out[rows] = np.isfinite(rescaled.t(self.nearest_t(rescaled.rays)))
            return out
        out = np.zeros(len(rays), dtype=bool)
        with np.errstate(all="ignore"):
            for start in range(0, len(rays), IMPLICIT_FORMULA_BLOCK_RAYS):
                stop = min(start + IMPLICIT_FORMULA_BLOCK_RAYS, len(rays))
                result = self._resolve(
                    rays.origins[start:stop],
                    rays.directions[start:stop],
                    rays.t_min[start:stop],
                    rays.t_max[start:stop],
                    True,
                )
                out[start:stop] = result[5]
        return out

    def _intersect(self, rays, fields, stats):
        count = len(rays)
        rows, rescaled = self._extreme(rays)
        if rows is not None:
            rest = np.setdiff1d(np.arange(count), rows)
            hits = Hits.misses(count)
            for subset, sub_rays, back in (
                (rest, rays.subset(rest), None),
                (rows, rescaled.rays, rescaled),
            ):
                sub_stats = None if stats is None else self._new_stats(sub_rays)
                found = self._intersect(
                    Rays._trusted(
                        sub_rays.origins, sub_rays.directions, sub_rays.t_min, sub_rays.t_max, True
                    ),
                    fields,
                    sub_stats,
                )
                hits.put(subset, found if back is None else back.hits(found))
                if stats is not None:
                    _merge_stats(stats, sub_stats, subset)
                    if back is not None:
                        # A hit lost in mapping back (t beyond float64) is no hit.
                        lost = np.isin(stats.status[subset], _HIT_STATUSES) & ~hits.hit[subset]
                        stats.status[subset[lost]] = MISS
            return hits
        hits = Hits.misses(count)
        with np.errstate(all="ignore"):
            for start in range(0, count, IMPLICIT_FORMULA_BLOCK_RAYS):
                stop = min(start + IMPLICIT_FORMULA_BLOCK_RAYS, count)
                self._intersect_block(rays, start, stop, fields, stats, hits)
        return hits

    # -- one block -----------------------------------------------------------------------------
    def _intersect_block(self, rays, start, stop, fields, stats, hits):
        """Intersect rays ``start:stop``, writing their hits into ``hits`` and ``stats``."""
        o = rays.origins[start:stop]
        d = rays.directions[start:stop]
        t_min, t_max = rays.t_min[start:stop], rays.t_max[start:stop]
        lo, hi, certified, status, rounds, _, counts = self._resolve(o, d, t_min, t_max, False)
        rows = np.flatnonzero(np.isin(status, _HIT_STATUSES))
        if stats is not None:
            _count_block(stats, start, stop, status, rounds, counts)
        if rows.size == 0:
            return
        o, d = o[rows], d[rows]
        lo, hi, certified, status = lo[rows], hi[rows], certified[rows], status[rows]
        widened = status == UNRESOLVED
        if widened.any():
            changed = self._widen_unresolved(
                o, d, t_min[rows], t_max[rows], lo, hi, status, widened
            )
            if stats is not None:
                stats.status[start + rows[changed]] = SIGN_CHANGE
                stats.unresolved -= changed.size
                stats.sign_changes += changed.size
        t, bracket_lo, bracket_hi, grad, crossing = self._polish(o, d, lo, hi, certified, status)
        # The nearest root lies in [bracket_lo, bracket_hi]; t < t_max by construction.
        keep = t < t_max[rows]
        if stats is not None and not keep.all():
            _uncount_at_t_max(stats, status[~keep], start + rows[~keep])
        rows, o, d, t = rows[keep], o[keep], d[keep], t[keep]
        bracket_lo, bracket_hi, grad, crossing = (
            bracket_lo[keep],
            bracket_hi[keep],
            grad[keep],
            crossing[keep],
        )
        self._write_hits(
            hits, start + rows, fields, o, d, t, (bracket_lo, bracket_hi), grad, crossing
        )

    def _widen_unresolved(self, o, d, t_min, t_max, lo, hi, status, widened):
        """Widen the unproven leaves over the band where F cannot be told from 0, in place.

        ``widened`` (M,) bool marks the rows of ``status`` UNRESOLVED; their ``hi`` becomes
        the band's far end (``_band``), and a crossing proven across the band makes the row a
        sign-change hit (bracket [lo, band_hi]). Returns the rows changed, (K,) int.
        """
        clip_lo, clip_hi = self._clip(o[widened], d[widened], t_min[widened], t_max[widened])
        band_hi, proven = self._band(
            o[widened], d[widened], lo[widened], hi[widened], clip_lo, clip_hi
        )
        hi[widened] = band_hi
        changed = np.flatnonzero(widened)[proven]
        status[changed] = SIGN_CHANGE
        return changed

    def _write_hits(self, hits, out, fields, o, d, t, bracket, grad, crossing):
        """Write hits at ray parameters ``t`` (M,) into rows ``out`` (M,) of ``hits``.

        ``bracket`` (lo, hi), each (M,), holds each root; ``grad`` (M, 3) is ∇F at the root and
        ``crossing`` (M,) the sign of the slope of g through 0 there, for the normals.
        """
        bracket_lo, bracket_hi = bracket
        hits.t[out] = t
        hits.part[out] = 0
        hits.instance[out] = 0
        points = o + t[:, None] * d
        if "point" in fields:
            hits.point[out] = points
        if "normal" in fields:
            # Across a possible jump of F (floor, sign, a switch of select: the partials of
            # the bracket are unbounded) ∇F is not the normal of the crossing: use ±d̂.
            box_lo, box_hi = self._boxes(o, d, bracket_lo, bracket_hi)
            slopes = self.formula.interval_gradient(
                *((box_lo[:, i], box_hi[:, i]) for i in range(3))
            )
            jump = ~(np.isfinite(slopes.lo) & np.isfinite(slopes.hi)).all(axis=1)
            grad = np.where(jump[:, None], np.nan, grad)
            hits.normal[out] = _normals(grad, d, crossing)
        if "error" in fields:
            speed = np.linalg.norm(d, axis=1)
            reach = np.maximum(t - bracket_lo, bracket_hi - t) * speed
            rounding = gamma(POINT_ROUNDINGS) * np.linalg.norm(
                np.abs(o) + np.abs(t)[:, None] * np.abs(d), axis=1
            )
            hits.error[out] = reach + rounding

    # -- root isolation ------------------------------------------------------------------------
    def _clip(self, o, d, t_min, t_max):
        """Each ray's t-range inside the box and [t_min, t_max]: (t0, t1), empty where t0 > t1."""
        inverse = 1.0 / d
        ta = (self.lo - o) * inverse
        tb = (self.hi - o) * inverse
        near = np.where(d == 0.0, -np.inf, np.minimum(ta, tb))
        far = np.where(d == 0.0, np.inf, np.maximum(ta, tb))
        outside = ((d == 0.0) & ((o < self.lo) | (o > self.hi))).any(axis=1)
        enter, leave = near.max(axis=1), far.min(axis=1)
        # The slab quotients are rounded: widen by the rounding floor so that a root on a face
        # is not cut off (the widening reaches only rounding-level distances outside the box).
        floor = self._floor(o, d, np.maximum(np.abs(enter), np.abs(leave)))
        t0 = np.maximum(t_min, enter - floor)
        t1 = np.minimum(t_max, leave + floor)
        t1 = np.where(np.isfinite(t1), t1, np.nan)
        empty = outside | ~(t0 <= t1)
        return np.where(empty, np.nan, t0), np.where(empty, np.nan, t1)

    @staticmethod
    def _floor(o, d, t_abs):
        """Rounding floor of t along each ray: ulps of t and the point rounding, in t units."""
        scale = np.abs(d).max(axis=1)
        point = gamma(POINT_ROUNDINGS) * (np.abs(o).max(axis=1) / scale + t_abs)
        return IMPLICIT_FORMULA_T_ULPS * np.maximum(np.spacing(t_abs), point)

    def _boxes(self, o, d, t0, t1):
        """Axis-aligned boxes (lo, hi), each (M, 3), holding the exact o + t·d for t ∈ [t0, t1]."""
        a = o + t0[:, None] * d
        b = o + t1[:, None] * d
        slack = gamma(POINT_ROUNDINGS) * (
            np.abs(o) + np.maximum(np.abs(t0), np.abs(t1))[:, None] * np.abs(d)
        )
        return np.minimum(a, b) - slack, np.maximum(a, b) + slack

    def _point_enclosure(self, o, d, t):
        lo, hi = self._boxes(o, d, t, t)
        return self.formula.interval(*((lo[:, i], hi[:, i]) for i in range(3)))

    def _signs(self, o, d, t):
        """Proven sign of g at t: +1, −1, or 0 where unknown (undefined or holding 0)."""
        box = self._point_enclosure(o, d, t)
        sign = np.zeros(t.shape, dtype=np.int8)
        sign[(box.lo > 0.0) & ~box.undefined] = 1
        sign[(box.hi < 0.0) & ~box.undefined] = -1
        return sign, box

    def _resolve(self, o, d, t_min, t_max, any_hit):
        """``_isolate``, then a second look at each unresolved leaf.

        An unresolved leaf whose enclosure of F is unbounded (the interval arithmetic broke
        down: a divisor touching 0, an overflow) while its ``IMPLICIT_FORMULA_DISMISS_SAMPLES``
        evenly spaced points have the same proven sign (F, rigorously enclosed at each exact
        ray point, excludes 0) at all but at most two of them (the singular point itself may be
        a sample) is a phantom of loose intervals, not evidence of a
        surface: it is dismissed and the search goes on past it, at most
        ``IMPLICIT_FORMULA_MAX_RESTARTS`` times a ray. A ray whose last leaf is dismissed is a
        miss with the status ``DISMISSED``.

        Returns
        -------
        As ``_isolate``, with ``counts = (segments, newton_steps, dismissed)``.
        """
        lo, hi, certified, status, rounds, occluded, counts = self._isolate(
            o, d, t_min, t_max, any_hit
        )
        segments, newton_steps = counts
        dismissed_count = 0
        for _ in range(IMPLICIT_FORMULA_MAX_RESTARTS):
            rows = np.flatnonzero((status == UNRESOLVED) & occluded)
            if rows.size == 0:
                break
            dismiss = rows[self._phantoms(o[rows], d[rows], lo[rows], hi[rows])]
            if dismiss.size == 0:
                break
            dismissed_count += dismiss.size
            again = self._isolate(
                o[dismiss], d[dismiss], np.nextafter(hi[dismiss], np.inf), t_max[dismiss], any_hit
            )
            lo[dismiss], hi[dismiss], certified[dismiss], status[dismiss] = again[:4]
            occluded[dismiss] = again[5]
            rounds += again[4]
            segments += again[6][0]
            newton_steps += again[6][1]
            status[dismiss[status[dismiss] == MISS]] = DISMISSED
        # Out of restarts, what is still an unresolved leaf stays one (reported, flagged).
        return (
            lo,
            hi,
            certified,
            status,
            rounds,
            occluded,
            (segments, newton_steps, dismissed_count),
        )

    def _phantoms(self, o, d, lo, hi):
        """(M,) bool: unresolved leaves [lo, hi] (M,) on rays (o, d) that are phantoms.

        A phantom's enclosure of F is unbounded while all but at most two of its
        ``IMPLICIT_FORMULA_DISMISS_SAMPLES`` evenly spaced points have one proven sign (see
        ``_resolve``).
        """
        samples = (
            lo[:, None]
            + (hi - lo)[:, None] * np.linspace(0.0, 1.0, IMPLICIT_FORMULA_DISMISS_SAMPLES)[None, :]
        )
        repeat = np.repeat(np.arange(lo.size), IMPLICIT_FORMULA_DISMISS_SAMPLES)
        signs = self._signs(o[repeat], d[repeat], samples.reshape(-1))[0].reshape(lo.size, -1)
        box_lo, box_hi = self._boxes(o, d, lo, hi)
        leaf = self.formula.interval(*((box_lo[:, i], box_hi[:, i]) for i in range(3)))
        unbounded = ~(np.isfinite(leaf.lo) & np.isfinite(leaf.hi))
        # The singular point itself (where the enclosure breaks) may be a sample: it and one
        # more may stay unproven; every proven sample must agree.
        proven = (signs != 0).sum(axis=1)
        agree = (signs >= 0).all(axis=1) | (signs <= 0).all(axis=1)
        return unbounded & agree & (proven >= IMPLICIT_FORMULA_DISMISS_SAMPLES - 2)

    def _isolate(self, o, d, t_min, t_max, any_hit):
        """Isolate the nearest root of each ray of a block.

        Parameters
        ----------
        o, d : (B, 3) float
        t_min, t_max : (B,) float
        any_hit : bool
            Stop each ray at its first proven root (``occluded``).

        Returns
        -------
        lo, hi : (B,) float
            The leaf (or, at the round limit, the range) holding each hit's root; NaN for misses.
        certified : (B,) bool
            The root is proven unique in [lo, hi] (interval Newton).
        status : (B,) int8
        rounds : int
        occluded : (B,) bool
            A root is proven or a leaf found (any_hit mode), or the ray hit.
        counts : (segments, newton_steps)
        """
        count = len(o)
        t0, t1 = self._clip(o, d, t_min, t_max)
        target = self.relative_tolerance * self.diagonal / np.linalg.norm(d, axis=1)
        roots = _Roots.empty(count)
        front = self._first_segments(o, d, t0, t1)
        segments = newton_steps = 0
        rounds = 0
        while front.ray.size and rounds < self.max_rounds:
            rounds += 1
            front, rank = _finish_nearest(front, roots, any_hit, count)  # steps 1 and 2
            # Step 3: evaluate the nearest few open segments of every ray.
            active = ~front.leaf & (rank < IMPLICIT_FORMULA_SEGMENTS_PER_RAY)
            idle = ~active
            if not active.any():
                break
            segments += int(active.sum())
            children, steps = self._narrow(o, d, front.take(active), target)  # steps 3 to 5
            newton_steps += steps
            front = _Segments(
                *(
                    np.concatenate(column)
                    for column in zip(front.take(idle), *children, strict=True)
                )
            )
            front = _prune_beyond_proven(front, count)  # step 6
        if front.ray.size:
            _settle_at_round_limit(front, roots, count)
        return (
            roots.lo,
            roots.hi,
            roots.certified,
            roots.status,
            rounds,
            roots.occluded,
            (segments, newton_steps),
        )

    def _first_segments(self, o, d, t0, t1):
        """The first frontier of ``_isolate``: each ray's clipped range [t0, t1] (NaN: none)."""
        alive = np.flatnonzero(~np.isnan(t0))
        s_t0, s_t1 = t0[alive], t1[alive]
        s0, _ = self._signs(o[alive], d[alive], s_t0)
        s1, _ = self._signs(o[alive], d[alive], s_t1)
        return _Segments(
            alive,
            s_t0,
            s_t1,
            s0,
            s1,
            np.zeros(alive.size, dtype=bool),  # F proven defined on the segment
            np.zeros(alive.size, dtype=bool),  # a unique root proven in the segment
            np.zeros(alive.size, dtype=bool),  # narrower than the target, holds 0
        )

    def _narrow(self, o, d, active, target):
        """Steps 3 to 5 of ``_isolate`` on its ``active`` segments (``_Segments``).

        The segments' enclosures discard root-free ones, interval Newton contracts the
        monotone ones, and what is still wide is split.

        Returns
        -------
        children : list of _Segments
            The kept, contracted and split segments, in the frontier's layout.
        newton_steps : int
            Interval Newton contractions applied.
        """
        a_ray, a_t0, a_t1 = active.ray, active.t0, active.t1
        oo, dd = o[a_ray], d[a_ray]
        empty, a_defined, d_lo, d_hi, m, sm, g_m = self._enclose_segments(oo, dd, a_t0, a_t1)
        newton = (
            ~empty
            & a_defined
            & ~g_m.undefined
            & np.isfinite(g_m.lo)
            & np.isfinite(g_m.hi)
            & np.isfinite(d_lo)
            & np.isfinite(d_hi)
            & ((d_lo > 0.0) | (d_hi < 0.0))
        )
        # Step 4: interval Newton N = m − G(m)/D on the monotone segments.
        n_lo, n_hi = _newton_image(m, g_m, d_lo, d_hi)
        c_lo = np.where(newton, np.maximum(a_t0, n_lo), a_t0)
        c_hi = np.where(newton, np.minimum(a_t1, n_hi), a_t1)
        empty |= newton & ~(c_lo <= c_hi)
        new_cert = active.certified | (newton & (n_lo > a_t0) & (n_hi < a_t1))
        # Signs at the contracted ends are known only where an end did not move.
        c_s0 = np.where(c_lo == a_t0, active.s0, 0).astype(np.int8)
        c_s1 = np.where(c_hi == a_t1, active.s1, 0).astype(np.int8)
        width = c_hi - c_lo
        floor = self._floor(oo, dd, np.maximum(np.abs(c_lo), np.abs(c_hi)))
        narrow = width <= np.maximum(target[a_ray], floor)
        # A leaf is a narrow segment whose own enclosure holds 0. A wide segment that Newton
        # contracted to a narrow one has not had its enclosure taken: N(T) ∩ T may be
        # non-empty without a root (only a root-free N(T) ∩ T = ∅ is a proof), so it stays
        # open and the next round evaluates it.
        leaf_now = narrow & ((a_t1 - a_t0) <= np.maximum(target[a_ray], floor))
        # Step 5: split what is still wide: Newton's kept part where it contracted too little,
        # the whole segment where there was no Newton step.
        split = (
            ~empty
            & ~narrow
            & (~newton | (width > IMPLICIT_FORMULA_NEWTON_CONTRACTION * (a_t1 - a_t0)))
        )
        whole = ~empty & ~split
        mid = np.where(newton, 0.5 * (c_lo + c_hi), m)
        mid = np.where((mid > c_lo) & (mid < c_hi), mid, c_lo + 0.5 * width)
        s_mid = np.where(newton, 0, sm).astype(np.int8)
        if (split & newton).any():
            pick = split & newton
            s_mid[pick] = self._signs(oo[pick], dd[pick], mid[pick])[0]
        # Children: [c_lo, mid] and [mid, c_hi] of split segments, [c_lo, c_hi] of the rest.
        parts = [
            (whole, c_lo, c_hi, c_s0, c_s1, new_cert, leaf_now),
            (split, c_lo, mid, c_s0, s_mid, np.zeros_like(split), None),
            (split, mid, c_hi, s_mid, c_s1, np.zeros_like(split), None),
        ]
        return _children(a_ray, a_defined, parts), int(newton.sum())

    def _enclose_segments(self, oo, dd, a_t0, a_t1):
        """Step 3 of ``_isolate``: enclosures of g(t) = F(o + t·d) over segments [a_t0, a_t1].

        Returns
        -------
        empty : (A,) bool
            Segments proven free of roots (natural or mean-value enclosure excludes 0).
        defined : (A,) bool
            F proven defined over the segment.
        d_lo, d_hi : (A,) float
            The slope bound D ⊇ ∇F(T)·d, outward rounded.
        m : (A,) float
            The segment's midpoint.
        sign_m : (A,) int8
            The proven sign of g at m (``_signs``).
        g_m : Enclosure
            g's enclosure at m.
        """
        box_lo, box_hi = self._boxes(oo, dd, a_t0, a_t1)
        enclosure = self.formula.interval_gradient(
            *((box_lo[:, i], box_hi[:, i]) for i in range(3))
        )
        value = enclosure.value
        empty = (value.lo > 0.0) | (value.hi < 0.0) | np.isnan(value.lo)
        d_lo, d_hi = _slope_bound(enclosure, dd)
        m = 0.5 * (a_t0 + a_t1)
        m = np.where((m > a_t0) & (m < a_t1), m, a_t0 + 0.5 * (a_t1 - a_t0))
        sign_m, g_m = self._signs(oo, dd, m)
        # The centred (mean-value) form g(T) ⊆ G(m) + D·(T − m) at every point of T where F is
        # defined: second order in the width, where the natural enclosure over the segment's
        # axis box overestimates to first order (a ray near tangency).
        centred = ~g_m.undefined & np.isfinite(d_lo) & np.isfinite(d_hi)
        spread = np.stack(
            [d_lo * (a_t0 - m), d_lo * (a_t1 - m), d_hi * (a_t0 - m), d_hi * (a_t1 - m)]
        )
        spread_lo, spread_hi = spread.min(axis=0), spread.max(axis=0)
        rounding = gamma(IMPLICIT_FORMULA_NEWTON_ROUNDINGS) * (
            np.abs(spread_lo) + np.abs(spread_hi) + np.abs(g_m.lo) + np.abs(g_m.hi)
        )
        mv_lo = g_m.lo + spread_lo - rounding
        mv_hi = g_m.hi + spread_hi + rounding
        empty |= centred & ((mv_lo > 0.0) | (mv_hi < 0.0))
        return empty, ~value.undefined, d_lo, d_hi, m, sign_m, g_m

    # -- hit geometry --------------------------------------------------------------------------
    def _band(self, o, d, lo, hi, clip_lo, clip_hi):
        """The far end of the zero band after an unproven leaf [lo, hi], and a proof flag.

        The flag says whether a crossing is proven in [lo, end].

        Proven signs are sought on geometric ladders lo − w·2^k and hi + w·2^k (w the leaf
        width, inside the ray's clipped range). With s the nearest proven sign before the leaf,
        the band ends at the first point after it with the sign −s where F is proven defined
        over the whole bracket (a crossing, by the intermediate value theorem; no root lies
        before lo, which the isolation proved) — else at the first point after it with any
        proven sign (the band where F ≈ 0 within rounding: a touch or a near miss), else at
        the ray's exit.

        Returns
        -------
        end : (M,) float
        proven : (M,) bool
        """
        count = len(lo)
        steps = np.arange(IMPLICIT_FORMULA_BAND_STEPS)
        width = np.maximum(hi - lo, self._floor(o, d, np.maximum(np.abs(lo), np.abs(hi))))
        ladder = width[:, None] * np.exp2(steps)[None, :]
        left = np.maximum(lo[:, None] - ladder, clip_lo[:, None])
        right = np.minimum(hi[:, None] + ladder, clip_hi[:, None])
        rows = np.repeat(np.arange(count), steps.size)
        sl = self._signs(o[rows], d[rows], left.reshape(-1))[0].reshape(count, -1)
        sr = self._signs(o[rows], d[rows], right.reshape(-1))[0].reshape(count, -1)
        has_left = (sl != 0).any(axis=1)
        k_left = np.argmax(sl != 0, axis=1)
        s_left = np.where(has_left, sl[np.arange(count), k_left], 0)
        opposite = (sr == -s_left[:, None]) & (s_left[:, None] != 0)
        has_opposite = opposite.any(axis=1)
        k_right = np.argmax(opposite, axis=1)
        end = np.where(has_opposite, right[np.arange(count), k_right], clip_hi)
        start = left[np.arange(count), k_left]
        proven = np.zeros(count, dtype=bool)
        if has_opposite.any():
            box_lo, box_hi = self._boxes(
                o, d, np.where(has_opposite, start, lo), np.where(has_opposite, end, hi)
            )
            defined = ~self.formula.interval(
                *((box_lo[:, i], box_hi[:, i]) for i in range(3))
            ).undefined
            proven = has_opposite & defined
        any_sign = sr != 0
        band_end = np.where(
            any_sign.any(axis=1), right[np.arange(count), np.argmax(any_sign, axis=1)], clip_hi
        )
        return np.where(proven, end, np.maximum(band_end, hi)), proven

    def _polish(self, o, d, lo, hi, certified, status):
        """Newton-polished t in each leaf [lo, hi], a bracket of the nearest root, ∇F there.

        Returns
        -------
        t, bracket_lo, bracket_hi : (M,) float
        gradient : (M, 3) float
        crossing : (M,) float
            −1 where g is proven to fall through 0 at the root (F from + to −: entering the
            inside), +1 where it rises, 0 where unknown: the normal's fallback orientation.
        """
        t = 0.5 * (lo + hi)
        t = np.where((t >= lo) & (t <= hi), t, lo)
        for _ in range(IMPLICIT_FORMULA_POLISH_STEPS):
            points = o + t[:, None] * d
            value, grad = self.formula.gradient(points[:, 0], points[:, 1], points[:, 2])
            slope = np.einsum("ij,ij->i", grad, d)
            step = t - value / slope
            ok = np.isfinite(step) & (step >= lo) & (step <= hi)
            t = np.where(ok, step, t)
        points = o + t[:, None] * d
        value, grad = self.formula.gradient(points[:, 0], points[:, 1], points[:, 2])
        slope = np.einsum("ij,ij->i", grad, d)
        # A tight bracket around the polished t where the root is proven unique in the leaf:
        # opposite proven signs at t ± δ, δ a few times the Newton correction.
        delta = np.maximum(2.0 * np.abs(value / slope), self._floor(o, d, np.abs(t)))
        delta = np.where(np.isfinite(delta), delta, np.inf)
        below, above = t - delta, t + delta
        sb, _ = self._signs(o, d, np.where(np.isfinite(below), below, t))
        sa, _ = self._signs(o, d, np.where(np.isfinite(above), above, t))
        tight = (sb * sa < 0) & (below >= lo) & (above <= hi)
        # Without uniqueness the bracket must also prove [lo, t − δ] free of roots.
        loose = tight & ~certified
        if loose.any():
            box_lo, box_hi = self._boxes(o[loose], d[loose], lo[loose], below[loose])
            free = self.formula.interval(*((box_lo[:, i], box_hi[:, i]) for i in range(3)))
            tight[loose] = (free.lo > 0.0) | (free.hi < 0.0)
        bracket_lo = np.where(tight, below, lo)
        bracket_hi = np.where(tight, above, hi)
        sl, _ = self._signs(o, d, lo)
        sh, _ = self._signs(o, d, hi)
        crossing = np.where(sb * sa < 0, sa, np.where(sl * sh < 0, sh, 0)).astype(np.float64)
        return t, bracket_lo, bracket_hi, grad, crossing


_HIT_STATUSES = (CERTIFIED, SIGN_CHANGE, UNRESOLVED, LIMITED_HIT)


class _Segments(NamedTuple):
    """The frontier of ``ImplicitFormula._isolate``: one entry per pending segment of a ray.

    Attributes
    ----------
    ray : (S,) int
        The ray (row of the block) the segment lies on.
    t0, t1 : (S,) float
        The segment [t0, t1] of the ray's parameter.
    s0, s1 : (S,) int8
        Proven signs of g at t0 and t1: +1, −1, or 0 where unknown.
    defined : (S,) bool
        F proven defined on the segment.
    certified : (S,) bool
        A unique root proven in the segment.
    leaf : (S,) bool
        Narrower than the target and holding 0.
    """

    ray: np.ndarray
    t0: np.ndarray
    t1: np.ndarray
    s0: np.ndarray
    s1: np.ndarray
    defined: np.ndarray
    certified: np.ndarray
    leaf: np.ndarray

    def take(self, index):
        """The segments at ``index`` (an (S,) bool mask or an index array)."""
        return _Segments(*(column[index] for column in self))

    def proven(self):
        """(S,) bool: segments holding a proven root (unique, or a proven sign change)."""
        return self.certified | (self.defined & (self.s0 * self.s1 < 0))


class _Roots(NamedTuple):
    """The results of ``ImplicitFormula._isolate`` for the B rays of a block, filled in place.

    Attributes
    ----------
    lo, hi : (B,) float
        The leaf holding each hit's root; NaN for misses.
    certified : (B,) bool
    status : (B,) int8
    occluded : (B,) bool
    """

    lo: np.ndarray
    hi: np.ndarray
    certified: np.ndarray
    status: np.ndarray
    occluded: np.ndarray

    @classmethod
    def empty(cls, count):
        """``count`` rays, none decided: NaN leaves, status ``MISS``."""
        return cls(
            np.full(count, np.nan),
            np.full(count, np.nan),
            np.zeros(count, dtype=bool),
            np.zeros(count, dtype=np.int8),
            np.zeros(count, dtype=bool),
        )


def _finish_nearest(front, roots, any_hit, count):
    """Steps 1 and 2 of ``_isolate``: the rays whose nearest pending segment decides them.

    Step 1 orders the frontier by ray, then t0, and ranks segments within their ray. Step 2:
    a ray whose nearest pending segment is a leaf is done (every nearer part was discarded),
    and is written to ``roots``; in any-hit mode so is a ray with any proven segment.

    Returns
    -------
    front : _Segments
        The segments of the rays still undecided, in that order.
    rank : (S,) int
        Each segment's rank within its ray (0 the nearest).
    """
    order = np.lexsort((front.t0, front.ray))
    front = front.take(order)
    ray, leaf, certified = front.ray, front.leaf, front.certified
    first = np.r_[True, ray[1:] != ray[:-1]]
    group_start = np.maximum.accumulate(np.where(first, np.arange(ray.size), 0))
    rank = np.arange(ray.size) - group_start
    proven = front.proven()
    done_here = first & leaf
    finished = np.zeros(count, dtype=bool)
    finished[ray[done_here]] = True
    r = ray[done_here]
    roots.lo[r], roots.hi[r] = front.t0[done_here], front.t1[done_here]
    roots.certified[r] = certified[done_here]
    roots.status[r] = np.where(
        certified[done_here],
        CERTIFIED,
        np.where(proven[done_here], SIGN_CHANGE, UNRESOLVED),
    )
    roots.occluded[r] = True
    if any_hit:
        roots.occluded[ray[proven]] = True
        finished[ray[proven]] = True
    keep = ~finished[ray]
    return front.take(keep), rank[keep]


def _slope_bound(enclosure, dd):
    """The slope bound D ⊇ ∇F(T)·d, (d_lo, d_hi) each (A,), outward rounded.

    ``enclosure`` is the ``GradientEnclosure`` over the segments' boxes, ``dd`` (A, 3) their
    directions; a zero direction component adds nothing, even against an infinite partial.
    """
    d_lo = np.zeros(dd.shape[0])
    d_hi = np.zeros(dd.shape[0])
    magnitude = np.zeros(dd.shape[0])
    for i in range(3):
        di = dd[:, i]
        p, q = di * enclosure.lo[:, i], di * enclosure.hi[:, i]
        term_lo = np.where(di == 0.0, 0.0, np.minimum(p, q))
        term_hi = np.where(di == 0.0, 0.0, np.maximum(p, q))
        d_lo += term_lo
        d_hi += term_hi
        magnitude += np.maximum(np.abs(term_lo), np.abs(term_hi))
    widen = gamma(IMPLICIT_FORMULA_SLOPE_ROUNDINGS) * magnitude
    d_lo -= widen
    d_hi += widen
    return d_lo, d_hi


def _newton_image(m, g_m, d_lo, d_hi):
    """The interval Newton image N = m − G(m)/D, (n_lo, n_hi) each (A,), outward rounded."""
    quotients = np.stack([g_m.lo / d_lo, g_m.lo / d_hi, g_m.hi / d_lo, g_m.hi / d_hi])
    q_lo, q_hi = quotients.min(axis=0), quotients.max(axis=0)
    slack = gamma(IMPLICIT_FORMULA_NEWTON_ROUNDINGS) * (
        np.abs(m) + np.maximum(np.abs(q_lo), np.abs(q_hi))
    )
    return m - q_hi - slack, m - q_lo + slack


def _children(a_ray, a_defined, parts):
    """Step 5's children of the active segments as frontier pieces, a list of ``_Segments``.

    ``parts`` holds (select, t0, t1, s0, s1, certified, leaf) per kind of child, each (A,) over
    the active segments on rays ``a_ray`` (A,), whose enclosures gave ``a_defined`` (A,); a
    ``leaf`` of None makes no child a leaf.
    """
    children = []
    for select, c0, c1, e0, e1, cert, is_leaf in parts:
        if not select.any():
            continue
        if is_leaf is None:
            # A narrow half of a split is left open: its own enclosure decides it.
            is_leaf = np.zeros(select.size, dtype=bool)
        children.append(
            _Segments(
                a_ray[select],
                c0[select],
                c1[select],
                e0[select],
                e1[select],
                a_defined[select],
                cert[select],
                is_leaf[select],
            )
        )
    return children


def _prune_beyond_proven(front, count):
    """Step 6 of ``_isolate``: drop every segment beyond a proven one or a leaf of its ray."""
    proven = front.proven() | front.leaf
    if not proven.any():
        return front
    reach = np.full(count, np.inf)
    np.minimum.at(reach, front.ray[proven], front.t1[proven])
    keep = front.t0 < reach[front.ray]
    keep |= proven & (front.t0 == reach[front.ray])  # a zero-width proven leaf stays
    return front.take(keep)


def _settle_at_round_limit(front, roots, count):
    """Rays still undecided at the round limit, written to ``roots``.

    A ray is a hit only at a proven root, with the range reaching back over the nearer
    unresolved segments (``LIMITED_HIT``); else ``LIMITED_MISS``.
    """
    ray = front.ray
    proven = front.proven() | front.leaf
    undecided = np.unique(ray)
    nearest = np.full(count, np.inf)
    np.minimum.at(nearest, ray, front.t0)
    reach = np.full(count, np.inf)
    if proven.any():
        np.minimum.at(reach, ray[proven], front.t1[proven])
    has = np.isfinite(reach[undecided])
    hit_rays = undecided[has]
    roots.lo[hit_rays] = nearest[hit_rays]
    roots.hi[hit_rays] = reach[hit_rays]
    roots.status[hit_rays] = LIMITED_HIT
    roots.occluded[hit_rays] = True
    roots.status[undecided[~has]] = LIMITED_MISS


def _count_block(stats, start, stop, status, rounds, counts):
    """Add one block's isolation to ``stats``: rounds, ``counts`` and the hits by status."""
    stats.rounds += rounds
    stats.segments += counts[0]
    stats.newton_steps += counts[1]
    stats.dismissed += counts[2]
    stats.status[start:stop] = status
    stats.certified += int((status == CERTIFIED).sum())
    stats.sign_changes += int((status == SIGN_CHANGE).sum())
    stats.unresolved += int((status == UNRESOLVED).sum())
    stats.limited += int(np.isin(status, (LIMITED_HIT, LIMITED_MISS)).sum())


def _uncount_at_t_max(stats, status, rows):
    """Take back the hits whose polished root fell on t_max exactly, outside [t_min, t_max).

    ``status`` (K,) is theirs before, ``rows`` (K,) their rays; they become misses
    (``LIMITED_MISS`` for a ``LIMITED_HIT``).
    """
    for code, name in (
        (CERTIFIED, "certified"),
        (SIGN_CHANGE, "sign_changes"),
        (UNRESOLVED, "unresolved"),
        (LIMITED_HIT, None),
    ):
        if name is not None:
            setattr(stats, name, getattr(stats, name) - int((status == code).sum()))
    stats.status[rows] = np.where(status == LIMITED_HIT, LIMITED_MISS, MISS)


def _merge_stats(stats, part, rows):
    """Add the statistics ``part`` of the rays ``rows`` of a call into ``stats``."""
    for name in (
        "rounds",
        "segments",
        "newton_steps",
        "certified",
        "sign_changes",
        "unresolved",
        "limited",
        "dismissed",
    ):
        setattr(stats, name, getattr(stats, name) + getattr(part, name))
    stats.status[rows] = part.status


def _normals(grad, d, crossing):
    """Unit ∇F, (M, 3), or ±d̂ where ∇F is zero or not finite.

    ∇F fails at a jump of F or a NaN edge; there the sign follows the crossing (g rising
    through 0: +d̂, falling or unknown: −d̂, facing the ray).
    """
    length = np.linalg.norm(grad, axis=1)
    good = np.isfinite(length) & (length > 0.0) & np.isfinite(grad).all(axis=1)
    unit_d = d / np.linalg.norm(d, axis=1)[:, None]
    fallback = np.where((crossing > 0)[:, None], unit_d, -unit_d)
    with np.errstate(all="ignore"):
        normal = grad / length[:, None]
    # A gradient whose square overflows but whose direction is fine: rescale first.
    big = ~good & np.isfinite(grad).all(axis=1) & (np.abs(grad).max(axis=1) > 0.0)
    if big.any():
        scaled = grad[big] / np.abs(grad[big]).max(axis=1)[:, None]
        normal[big] = scaled / np.linalg.norm(scaled, axis=1)[:, None]
        good = good | big
    return np.where(good[:, None], normal, fallback)


def positive_on_box_faces(formula, lo, hi, levels=IMPLICIT_FORMULA_CLOSED_LEVELS):
    """Whether F > 0 and F is defined everywhere on the faces of the box [lo, hi] (a proof).

    Each face is covered by cells; a cell is proven when the interval enclosure of F over it
    (``Formula.interval``, outward rounded) is defined and has lo > 0, and split in four
    otherwise, down to ``levels`` halvings of the face. True only if every cell is proven: the
    surface F = 0 then never meets the box's boundary, so the inside {F < 0} is closed inside
    the box. False as soon as a finest cell is not proven (F ≤ 0 somewhere on a face, or the
    intervals too loose to tell).

    Parameters
    ----------
    formula : Formula
        F of x, y, z.
    lo, hi : (3,) float
        The box.
    levels : int
        Most halvings of a face's sides.

    Returns
    -------
    bool
    """
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        for side in (lo[axis], hi[axis]):
            if not _face_positive(formula, lo, hi, axis, others, side, levels):
                return False
    return True


def _face_positive(formula, lo, hi, axis, others, side, levels):
    """Whether F > 0 and is defined on the box's face at ``side`` of ``axis`` (a proof).

    The face's cells (lo, hi per remaining axis ``others``, one row per cell) start as the
    whole face; each round evaluates F's enclosure over them and splits the unproven ones in
    four (``_quarters``), at most ``levels`` times.
    """
    cell_lo = np.array([[lo[others[0]], lo[others[1]]]])
    cell_hi = np.array([[hi[others[0]], hi[others[1]]]])
    for level in range(levels + 1):
        boxes = [None, None, None]
        boxes[axis] = (np.full(len(cell_lo), side), np.full(len(cell_lo), side))
        boxes[others[0]] = (cell_lo[:, 0], cell_hi[:, 0])
        boxes[others[1]] = (cell_lo[:, 1], cell_hi[:, 1])
        enclosure = formula.interval(*boxes)
        open_cells = enclosure.undefined | ~(enclosure.lo > 0.0)
        if not open_cells.any():
            return True
        if level == levels:
            return False
        cell_lo, cell_hi = _quarters(cell_lo[open_cells], cell_hi[open_cells])
    return True


def _quarters(cell_lo, cell_hi):
    """The four quarters of each 2-D cell (lo (M, 2), hi (M, 2)), as (lo (4M, 2), hi (4M, 2))."""
    middle = 0.5 * (cell_lo + cell_hi)
    quarters = []
    for low_u in (True, False):
        for low_v in (True, False):
            q_lo = np.stack(
                [
                    np.where(low_u, cell_lo[:, 0], middle[:, 0]),
                    np.where(low_v, cell_lo[:, 1], middle[:, 1]),
                ],
                axis=1,
            )
            q_hi = np.stack(
                [
                    np.where(low_u, middle[:, 0], cell_hi[:, 0]),
                    np.where(low_v, middle[:, 1], cell_hi[:, 1]),
                ],
                axis=1,
            )
            quarters.append((q_lo, q_hi))
    return np.concatenate([q[0] for q in quarters]), np.concatenate([q[1] for q in quarters])
