"""A surface under nonlinear deformations (Simple Deform stacks) and an affine placement.

A world point x lies on D(S) when some preimage p ∈ D⁻¹(x) lies on S. A ray o + t·d is first
mapped into the object's local frame by the affine ``local_from_world`` (once per object; t is
unchanged, as in ``Instance``). There its preimage is a curve c(t) = D⁻¹(o + t·d) — several
curves where D is not injective (the branches of ``preimages``). Barr (1986) follows the same
curved ray.

Pieces (``method="pieces"``, the default). S's local box is cut into cells; each cell S may meet
gets a conservative deformed box (its lattice's images padded by the sampled Jacobian bound,
``core.deformed.pieces``), and a ``core.accel.BVH`` over those boxes (built once per surface;
a few boxes are tested densely) gives each ray the t-ranges where D(S) can be at all.

- For a single-part implicit S (sphere, torus, unclipped quadrics: S = {F = 0}) the first root
  of g(t) = F(c(t)) in the ray's range is found directly (``_solve_zero_set``): sphere tracing
  on g (Hart 1996) with the distance of c(t) to S (exact for the sphere and torus) makes long
  steps far from S, each kept only where the chords to and from its middle lie in the root-free
  balls of their ends; near S the step is ``step_fraction``·size of preimage motion, a sign
  change brackets a root, a sampled extremum of |g| is searched for a dip through zero (a
  grazing ray's root pair), a branch ending where another begins is followed across, and the
  rare interval where a branch is born or dies next to S goes to the chord march. Brackets are
  refined by Illinois regula falsi to ``relative_tolerance``·size of preimage, and the final
  bracket's chord is intersected exactly with S (S's own solver gives the point, normal, uv,
  part and S's error bound, as the march's last chord does).
- Any other S (composite parts, caps, clip boxes, parametric surfaces) is followed by the chord
  march below, but only inside the pieces' merged ranges, front to back.

March (``method="march"``, the original method, kept as the measured baseline and the accuracy
report's fine reference). The curve is followed in chords: the step in t is bounded by the
analytic Jacobian, Δt = DEFORM_STEP_FRACTION · size(S) / |J⁻¹·d|, so a chord moves at most that
fraction of S's size. Each chord is intersected *exactly* with S by the surface's own
``intersect`` (so parts, caps, finite extents and clip boxes behave exactly as for S), which
brackets the crossing between two ray parameters; the bracket is halved (a chord per half, the
first half first, so the nearest crossing wins) until its preimage is shorter than
DEFORM_RELATIVE_TOLERANCE · size. Branches are followed by index (the same preimage formula)
where that is continuous, else by the nearest continuous candidate; where D folds (a bend past
its centre), branches are born and die in pairs between samples, and the chord from a birth (to
a death), found by bisection in t, is tested too, so a fold's near sheet is not stepped over.

Extremes (issue 10). Rays are followed with unit local directions (s = t·|d|, so a direction of
length 1e-200 or 1e200 never squares out of range) from where they enter the deformed bounds
(a far origin's size does not enter the steps). The deformed bounds are exact boxes of images
(``SimpleDeform.image_bounds``), not samples. Rays go in chunks of at most
``DEFORM_CANDIDATE_BUDGET`` (ray, candidate) entries and the nearest-candidate pairings in
chunks of ``DEFORM_PAIR_BUDGET``, so memory is bounded whatever the bend's candidate count K
(itself bounded by ``DEFORM_BEND_MAX_TURNS``). Where every deformation maps S onto itself (a
sphere twisted about any axis, a torus about Z) the ray meets S itself (``_invariant_hits``).
S must have a size in [``DEFORM_MIN_SIZE``, ``DEFORM_MAX_EXTENT``].

Both fractions are the family's accuracy choices (``step_fraction=``, ``relative_tolerance=``
of the constructor; measured for error and time in docs/accuracy.md).

Normals are S's exact normals at the preimage carried by J⁻ᵀ (Barr 1984), J the Jacobian of the
whole map (deformations, then the affine matrix), and renormalised. The error bound is the final
bracket's length along the ray, plus the last chord's own hit error (S's bound, large for a
grazing chord) stretched by ‖J‖_F ≥ ‖J‖₂, plus rounding. A surface placed by ``Instance``
(``Instance(DeformedSurface(S, deformations), matrix)``) gives the same hits as the ``matrix=``
argument, kept for compatibility.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .. import extremes
from ..accel import BVH, slab_crossings, widen_boxes
from ..affine import Affine
from ..implicit.base import ImplicitSurface
from ..rays import Hits, Rays
from ..surface import Surface
from ..tolerances import (
    DEFORM_CANDIDATE_BUDGET,
    DEFORM_CHORD_WIDENINGS,
    DEFORM_CONTINUITY,
    DEFORM_DENSE_PIECES,
    DEFORM_DISTANCE_SHRINK,
    DEFORM_EXTREMUM_SETTLED,
    DEFORM_MAX_EXTENT,
    DEFORM_MAX_REFINEMENTS,
    DEFORM_MAX_STEPS,
    DEFORM_METHODS,
    DEFORM_MIN_SIZE,
    DEFORM_OVER_RELAXATION,
    DEFORM_PAIR_BUDGET,
    DEFORM_PARABOLA_MIN_STEP,
    DEFORM_PROBE_STEP,
    DEFORM_RELATIVE_TOLERANCE,
    DEFORM_SINGULAR,
    DEFORM_STEP_FRACTION,
    DEFORM_STEP_LATTICE,
    DEFORM_STEP_LENGTH_SLACK,
    DEFORM_STEP_SAFETY,
    POINT_ROUNDINGS,
    gamma,
)
from ..validation import positive
from .pieces import piece_boxes

if TYPE_CHECKING:
    from .simple_deform import SimpleDeform


def _norm(vectors):
    return np.sqrt(np.einsum("...i,...i->...", vectors, vectors))


@dataclass
class DeformedStats:
    """What one ``intersect`` call of a ``DeformedSurface`` cost (``intersect_with_stats``).

    Attributes
    ----------
    rays : int
        Rays asked.
    pairs : int
        (ray, piece) box crossings found by the pieces' BVH.
    segments : int
        Merged t-ranges followed (front to back, a ray's next one only if it has no hit yet).
    rounds : int
        Front-to-back rounds (batched calls over the k-th segment of every unfinished ray).
    samples : int
        Points of the rays where every preimage branch was sampled (the zero-set solver).
    evaluations : int
        Further single-branch evaluations of F(D⁻¹(o + t·d)) in extremum searches and
        refinement.
    march_ranges : int
        t-ranges handed to the chord march (surfaces other than a single zero set, and the
        intervals where a branch is born or dies next to S, or whose chord meets S without a
        sign change).
    chords : int
        Chords of sampling intervals intersected exactly with S by the zero-set solver.
    """

    rays: int = 0
    pairs: int = 0
    segments: int = 0
    rounds: int = 0
    samples: int = 0
    evaluations: int = 0
    march_ranges: int = 0
    chords: int = 0


def _distance_below(surface, points, slope):
    """A lower bound of the distance from (n, 3) local points to S, (n,).

    Exact for the sphere (| |p| − r |) and the torus (| √((ρ − R)² + z²) − r |, ρ the distance
    from the axis), less one part in 10⁸ for rounding; elsewhere |F|/L_F with L_F the sampled
    bound of |∇F| (``_bounds_for_steps``).
    """
    from ..implicit import Sphere, Torus

    if isinstance(surface, Sphere):
        distance = np.abs(_norm(points) - surface.radius)
    elif isinstance(surface, Torus):
        ring = np.hypot(points[:, 0], points[:, 1]) - surface.major_radius
        distance = np.abs(np.hypot(ring, points[:, 2]) - surface.minor_radius)
    else:
        return np.abs(surface.value(points)) / slope
    return distance * (1.0 - DEFORM_DISTANCE_SHRINK)


def _safe_norm(vectors):
    """The lengths |v| of (n, 3) vectors, (n,), without under- or overflow.

    Squaring a component below 1e-154 or above 1e154 would under- or overflow: the vectors are
    scaled by their largest component first (inf only where |v| is).
    """
    scale = np.max(np.abs(vectors), axis=1)
    positive = scale > 0.0
    with np.errstate(all="ignore"):
        scaled = np.where(positive[:, None], vectors / np.where(positive, scale, 1.0)[:, None], 0.0)
        return scale * _norm(scaled)


def _nearest_candidates(starts, ends, start_mask=None, end_mask=None):
    """For each start candidate, the nearest end candidate of the same row.

    The (m, K, K) distance array is formed for at most ``DEFORM_PAIR_BUDGET`` entries at a time
    (rows in chunks), so memory stays bounded whatever m and K are; the result is the one of a
    single (m, K, K) ``argmin`` (the first minimum; 0 where no pair is allowed).

    Parameters
    ----------
    starts, ends : (m, K, 3) float
        Candidates (NaN rows: invalid; their distances count as infinite).
    start_mask, end_mask : (m, K) bool, optional
        Only pairs whose start and end are both allowed count (others infinite).

    Returns
    -------
    partner : (m, K) int
    distance : (m, K) float
        inf where no allowed valid pair exists.
    """
    m, k = starts.shape[:2]
    k_end = ends.shape[1]
    partner = np.zeros((m, k), dtype=np.int64)
    distance = np.full((m, k), np.inf)
    chunk = max(1, DEFORM_PAIR_BUDGET // max(1, k * k_end))
    for first in range(0, m, chunk):
        rows = slice(first, min(m, first + chunk))
        with np.errstate(invalid="ignore"):
            gap = _norm(starts[rows, :, None, :] - ends[rows, None, :, :])
        allowed = ~np.isnan(gap)
        if start_mask is not None:
            allowed &= start_mask[rows, :, None]
        if end_mask is not None:
            allowed &= end_mask[rows, None, :]
        gap = np.where(allowed, gap, np.inf)
        partner[rows] = np.argmin(gap, axis=2)
        distance[rows] = np.take_along_axis(gap, partner[rows][:, :, None], 2)[:, :, 0]
    return partner, distance


def _ball_cover(p0, v0, c0, p1, v1, c1):
    """How well two samples' root-free balls cover the chord between them, per row.

    Parameters
    ----------
    p0, p1 : (n, K, 3) float
        The preimages at the chord's ends.
    v0, v1 : (n, K) bool
        Where they are valid.
    c0, c1 : (n, K) float
        Their clearances (radii of their root-free balls).

    Returns
    -------
    (n,) float
        The smallest (c0 + c1) / |p1 − p0| over the branches valid at both ends (inf where
        none is): the chord lies in the union of the two balls where it is ≥ 1.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(v0 & v1, (c0 + c1) / _norm(p1 - p0), np.inf)
    return np.min(np.where(np.isnan(ratio), np.inf, ratio), axis=1)


def _accuracy_choices(method, step_fraction, relative_tolerance):
    """A deformed surface's accuracy choices, checked, with their defaults.

    Parameters
    ----------
    method : str or None
        One of ``DEFORM_METHODS`` (None: the first).
    step_fraction, relative_tolerance : float or None
        None: ``DEFORM_STEP_FRACTION`` and ``DEFORM_RELATIVE_TOLERANCE``.

    Returns
    -------
    method : str
    step_fraction, relative_tolerance : float

    Raises
    ------
    ValueError
        For an unknown method, a non-positive value or a step fraction above 1.
    """
    chosen = DEFORM_METHODS[0] if method is None else method
    if chosen not in DEFORM_METHODS:
        raise ValueError(
            f"method must be one of {', '.join(map(repr, DEFORM_METHODS))}, got {method!r}"
        )
    step_fraction = positive(
        "step_fraction", DEFORM_STEP_FRACTION if step_fraction is None else step_fraction
    )
    if step_fraction > 1.0:
        raise ValueError(
            f"step_fraction must be at most 1 (a chord no longer than the "
            f"surface's size), got {step_fraction!r}"
        )
    relative_tolerance = positive(
        "relative_tolerance",
        DEFORM_RELATIVE_TOLERANCE if relative_tolerance is None else relative_tolerance,
    )
    return chosen, step_fraction, relative_tolerance


def _finite_bounds(surface):
    """The local bounds of a surface that is to be deformed.

    Parameters
    ----------
    surface : Surface

    Returns
    -------
    lo, hi : (3,) float

    Raises
    ------
    ValueError
        Where the surface is unbounded.
    """
    lo, hi = (np.asarray(v, dtype=np.float64) for v in surface.bounds())
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise ValueError(
            "surface must be bounded to be deformed (an infinite plane or an "
            "unclipped quadric has no finite extent along the deform axis)"
        )
    return lo, hi


def _parabola_vertex(A, X, B, FA, FX, FB):
    """The vertex of the parabola through (A, FA), (X, FX), (B, FB), and its value.

    Parameters
    ----------
    A, X, B : (n,) float
        The abscissae, A < X < B.
    FA, FX, FB : (n,) float
        The values there.

    Returns
    -------
    u : (n,) float
        The vertex (NaN or inf where the points are collinear).
    curvature : (n,) float
        The parabola's second divided difference (positive: a minimum).
    promised : (n,) float
        The parabola's value at u.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        slope_ax = (FX - FA) / (X - A)
        curvature = ((FB - FX) / (B - X) - slope_ax) / (B - A)
        u = 0.5 * (A + X) - slope_ax / (2.0 * curvature)
        promised = FA + slope_ax * (u - A) + curvature * (u - A) * (u - X)
    return u, curvature, promised


def _safeguarded(u, A, X, B):
    """A parabolic step made safe: the larger side's bisection where ``u`` is not usable.

    Not usable: not finite, outside (A, B), or closer to X than ``DEFORM_PARABOLA_MIN_STEP``
    of the bracket.

    Parameters
    ----------
    u : (n,) float
        The proposed point.
    A, X, B : (n,) float
        The bracket and its smallest point.

    Returns
    -------
    (n,) float
    """
    width = B - A
    bad = ~np.isfinite(u) | (u <= A) | (u >= B) | (np.abs(u - X) < DEFORM_PARABOLA_MIN_STEP * width)
    wider_left = (X - A) > (B - X)
    return np.where(bad, np.where(wider_left, 0.5 * (A + X), 0.5 * (X + B)), u)


def _leaves_invariant(deformation, surface):
    """Whether ``deformation`` maps ``surface`` onto itself.

    True for a Twist about an axis S is rotationally symmetric about (the sphere: any axis
    through its centre; the torus: Z), in the object's own frame and with no locked coordinate.
    A twist only rotates each cross-section z' = const about that axis, so D(S) = S exactly,
    whatever the angle.
    """
    from ..implicit import Sphere, Torus
    from .simple_deform import SimpleDeform

    if not (
        isinstance(deformation, SimpleDeform)
        and deformation.mode == "TWIST"
        and deformation.frame is None
        and not deformation._locked[:2].any()
    ):
        return False
    return isinstance(surface, Sphere) or (isinstance(surface, Torus) and deformation.axis == "Z")


def _has_distance(surface):
    """Whether ``_distance_below`` is S's exact distance.

    Exact means valid everywhere, not only where the gradient bound was sampled.
    """
    from ..implicit import Sphere, Torus

    return isinstance(surface, (Sphere, Torus))


def _empty_result(n):
    """The solvers' per-row result for ``n`` rows, all misses.

    The fields: t, S's local hit (point, normal, uv, part), bracket width in t, S's own hit
    error (in S's frame, stretched by J to the world), and an error and a normal already in the
    deformed local frame (``_invariant_hits``; NaN normal elsewhere).
    """
    return {
        "t": np.full(n, np.inf),
        "point": np.full((n, 3), np.nan),
        "normal": np.full((n, 3), np.nan),
        "uv": np.full((n, 2), np.nan),
        "part": np.full(n, -1, dtype=np.int64),
        "width": np.full(n, np.inf),
        "local_error": np.zeros(n),
        "deformed_error": np.zeros(n),
        "deformed_normal": np.full((n, 3), np.nan),
    }


def _merge_ranges(ray, t_enter, t_exit):
    """Union of each ray's [t_enter, t_exit] ranges as disjoint segments, in t order.

    Returns
    -------
    seg_ray : (S,) int
    seg_a, seg_b : (S,) float
    rank : (S,) int
        The segment's position among its ray's segments (0 = nearest).
    """
    keep = t_enter <= t_exit
    ray, t_enter, t_exit = ray[keep], t_enter[keep], t_exit[keep]
    order = np.lexsort((t_enter, ray))
    ray, t_enter, t_exit = ray[order], t_enter[order], t_exit[order]
    if ray.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, np.zeros(0), np.zeros(0), empty
    # Ranks of the t values (equal values, equal ranks) make a grouped running maximum exact:
    # key = ray·M + rank is increasing across rays, so one cumulative maximum serves them all.
    _, dense = np.unique(np.concatenate([t_enter, t_exit]), return_inverse=True)
    span = int(dense.max()) + 1
    enter_key = ray * span + dense[: ray.size]
    reach = np.maximum.accumulate(ray * span + dense[ray.size :])
    start = np.ones(ray.size, dtype=bool)
    start[1:] = (ray[1:] != ray[:-1]) | (enter_key[1:] > reach[:-1])
    first = np.flatnonzero(start)
    seg_ray = ray[first]
    seg_a = t_enter[first]
    seg_b = np.maximum.reduceat(t_exit, first)
    new_ray = np.ones(first.size, dtype=bool)
    new_ray[1:] = seg_ray[1:] != seg_ray[:-1]
    group = np.cumsum(new_ray) - 1
    rank = np.arange(first.size) - np.flatnonzero(new_ray)[group]
    return seg_ray, seg_a, seg_b, rank


class DeformedSurface(Surface):
    """``surface`` deformed by ``deformations`` (in order, object-local) then placed by ``matrix``.

    Parameters
    ----------
    surface : implicit or parametric core surface
        S in its local frame; it must be bounded (finite ``bounds()``). Rays of any length and
        distance are solved exactly rescaled (``core.extremes``), but the deformed surface is
        not rescaled itself: its size must lie in [``DEFORM_MIN_SIZE``, ``DEFORM_MAX_EXTENT``]
        (1e-50 to 1e50: the solvers square local coordinates), or place a unit-size one with
        an ``Instance``. A surface every deformation maps onto itself (a twisted sphere) is
        intersected as S and has S's own range.
    deformations : sequence
        Maps of local points with ``apply``, ``jacobian`` and ``preimages`` (e.g.
        ``SimpleDeform``), applied in modifier-stack order.
    matrix : (4, 4) float or Affine, optional
        world_from_local applied after the deformations (the object's ``matrix_world``).
    name : str
    step_fraction : float, optional
        The curved-ray step: the largest move of the preimage per chord, as a fraction of S's
        size (default ``DEFORM_STEP_FRACTION`` = 1/32), in (0, 1]. The cost of the march is
        about proportional to 1 / step_fraction; a coarser step follows the curve less closely,
        so a chord can pass outside S where the curve crosses it (a lost hit, or a farther hit
        of the same ray) — the documented failure mode, rarer the finer the step.
    relative_tolerance : float, optional
        Hit refinement: the bracketing chord is halved until its preimage is shorter than this
        fraction of S's size (default ``DEFORM_RELATIVE_TOLERANCE`` = 1e-10; also the bracket of
        the bisection for a branch born or dying inside a step). The reported ``Hits.error`` is
        the final bracket's world length plus rounding, so it scales with this tolerance; each
        factor 2 finer costs one more halving (two chords) per hit.

    method : {'pieces', 'march'}, optional
        ``'pieces'`` (default): the ray is followed only inside the deformed boxes of the pieces
        of S it crosses (a BVH over them, built once per surface); for a single-part implicit S
        the first root of F(D⁻¹(o + t·d)) is bracketed there from sampled signs and extrema and
        refined by Illinois regula falsi, otherwise the chord march runs inside those ranges.
        ``'march'``: the chord march over the whole ray inside the deformed bounds (the
        original method, kept as the measured baseline and as a fine reference). Where every
        deformation maps S onto itself (a Twist of a sphere about any axis, of a torus about
        Z, in the object's frame without locks), ``'pieces'`` intersects S itself: D(S) = S,
        and the fields are S's at the preimage.

    Raises
    ------
    ValueError
        If the surface is unbounded, smaller than ``DEFORM_MIN_SIZE`` (largest half-extent)
        or reaching beyond ``DEFORM_MAX_EXTENT``, or its deformed image reaches beyond that
        (the solvers square local coordinates: 1e-50 to 1e50 leave room for a quartic F and
        for a deformation's stretch), the matrix is singular, ``step_fraction`` /
        ``relative_tolerance`` is not a positive finite number (``step_fraction`` above 1), or
        ``method`` is unknown.
    """

    def __init__(
        self,
        surface: Surface,
        deformations: Iterable[SimpleDeform] = (),
        matrix: ArrayLike | Affine | None = None,
        name: str = "",
        *,
        step_fraction: float | None = None,
        relative_tolerance: float | None = None,
        method: str | None = None,
    ) -> None:
        self.method, self.step_fraction, self.relative_tolerance = _accuracy_choices(
            method, step_fraction, relative_tolerance
        )
        self.surface = surface
        self.deformations = [d for d in deformations if not getattr(d, "is_identity", False)]
        self.world_from_local = (
            Affine.identity()
            if matrix is None
            else matrix
            if isinstance(matrix, Affine)
            else Affine(matrix)
        )
        self.local_from_world = self.world_from_local.inverse()
        self.name = str(name)
        lo, hi = _finite_bounds(surface)
        self._local_lo, self._local_hi = lo, hi
        #: Size of S: its largest half-extent, the scale of the step and the tolerance.
        self.size = 0.5 * float(np.max(hi - lo))
        #: Whether every deformation maps S onto itself (a sphere twisted about any axis, a
        #: torus about Z): then D(S) = S and the default method intersects rays with S
        #: directly (``_invariant_hits``), however fast the twist turns the preimage curve;
        #: ``method="march"`` still follows the curve (the measured baseline).
        self._invariant = (
            self.method == DEFORM_METHODS[0]
            and bool(self.deformations)
            and all(_leaves_invariant(deformation, surface) for deformation in self.deformations)
        )
        # S and its image in the solvers' range; the image's bounds.
        self._deformed_lo, self._deformed_hi = self._checked_image_bounds()
        #: Whether S is exactly the zero set of its ``value`` inside its bounds (a single-part,
        #: unclipped implicit surface): then the first root of F(D⁻¹(o + t·d)) is solved for
        #: directly; other surfaces are followed by chords inside the pieces' ranges.
        self._zero_set = (
            isinstance(surface, ImplicitSurface)
            and tuple(surface.parts) == ("surface",)
            and getattr(surface, "clip_box", None) is None
        )
        self._bvh = None
        self._step_bounds = None
        self._candidates = None

    def __repr__(self):
        return (
            f"DeformedSurface({self.surface!r}, {self.deformations!r}, name={self.name!r}, "
            f"step_fraction={self.step_fraction!r}, "
            f"relative_tolerance={self.relative_tolerance!r}, method={self.method!r})"
        )

    # -- the map -------------------------------------------------------------------------------
    def _checked_image_bounds(self):
        """The deformed local box of D(S), once S and it are checked to be in range.

        The solvers square local coordinates (S's F, distances of preimages): S and its
        image must lie in the range where that neither underflows nor overflows (not where
        the rays meet S itself). An invariant S (D(S) = S) is intersected directly and is
        not checked.

        Returns
        -------
        lo, hi : (3,) float

        Raises
        ------
        ValueError
            For a size below ``DEFORM_MIN_SIZE``, or S or its image reaching beyond
            ``DEFORM_MAX_EXTENT``.
        """
        lo, hi = self._local_lo, self._local_hi
        reach = float(np.max(np.abs(np.concatenate([lo, hi]))))
        if self._invariant:
            pass
        elif not self.size >= DEFORM_MIN_SIZE:
            raise ValueError(
                f"surface must have a size (largest half-extent) of at least "
                f"{DEFORM_MIN_SIZE:g} to be deformed, got {self.size!r}"
            )
        elif not reach <= DEFORM_MAX_EXTENT:
            raise ValueError(
                f"surface must lie within {DEFORM_MAX_EXTENT:g} of its origin to "
                f"be deformed, got bounds reaching {reach!r}"
            )
        with np.errstate(all="ignore"):
            deformed_lo, deformed_hi = self._deformed_bounds()
        image_reach = float(np.max(np.abs(np.concatenate([deformed_lo, deformed_hi]))))
        if not (image_reach <= DEFORM_MAX_EXTENT or self._invariant):
            raise ValueError(
                f"deformations must keep the surface within {DEFORM_MAX_EXTENT:g} "
                f"of its origin, got a deformed extent of {image_reach!r}"
            )
        return deformed_lo, deformed_hi

    def deform(self, points: ArrayLike) -> np.ndarray:
        """The deformations alone, object-local to deformed object-local.

        Parameters
        ----------
        points : (N, 3) float
            Undeformed local points p.

        Returns
        -------
        (N, 3) float
            D(p), the deformations applied in stack order.
        """
        points = np.asarray(points, dtype=np.float64)
        for deformation in self.deformations:
            points = deformation.apply(points)
        return points

    def apply(self, points: ArrayLike) -> np.ndarray:
        """The world images M · D(p) of undeformed local points.

        Parameters
        ----------
        points : (N, 3) float
            Undeformed local points p.

        Returns
        -------
        (N, 3) float
            World points.
        """
        return self.world_from_local.apply_points(self.deform(points))

    def local_jacobian(self, points: ArrayLike) -> np.ndarray:
        """The Jacobian ∂D/∂p of the deformations alone.

        Parameters
        ----------
        points : (N, 3) float
            Undeformed local points.

        Returns
        -------
        (N, 3, 3) float
            The product of the deformations' Jacobians, in stack order.
        """
        points = np.asarray(points, dtype=np.float64)
        jac = np.broadcast_to(np.eye(3), (points.shape[0], 3, 3)).copy()
        for deformation in self.deformations:
            jac = deformation.jacobian(points) @ jac
            points = deformation.apply(points)
        return jac

    def jacobian(self, points: ArrayLike) -> np.ndarray:
        """The Jacobian ∂(M·D)/∂p of the placed deformation.

        Parameters
        ----------
        points : (N, 3) float
            Undeformed local points.

        Returns
        -------
        (N, 3, 3) float
            The placement's linear part times :meth:`local_jacobian`.
        """
        return self.world_from_local.linear @ self.local_jacobian(points)

    def map_normals(self, points: ArrayLike, normals: ArrayLike) -> np.ndarray:
        """The world unit normals of D(S) from S's normals at undeformed points: J⁻ᵀ·n.

        Outward stays outward, also where det J < 0: the covector map keeps the sign of n·v for
        every tangent-or-not vector v carried by J.

        Parameters
        ----------
        points : (N, 3) float
            Undeformed local points on S.
        normals : (N, 3) float
            S's normals there.

        Returns
        -------
        (N, 3) float
            Unit world normals.
        """
        jac = self.jacobian(points)
        mapped = np.linalg.solve(np.swapaxes(jac, 1, 2), np.asarray(normals)[:, :, None])[:, :, 0]
        return mapped / _norm(mapped)[:, None]

    # -- as a solid (a CSG operand) --------------------------------------------------------------
    @property
    def closed(self) -> bool:
        """D(S) bounds a solid when S does: the image of S's inside (a CSG operand)."""
        return bool(getattr(self.surface, "closed", False))

    def contains(self, points: ArrayLike) -> np.ndarray:
        """Which world points lie in the solid D(S).

        A point is inside when one of its preimages (``preimages``, which D maps back onto the
        point to within ``DEFORM_RELATIVE_TOLERANCE`` of S's size) is inside S; where D folds
        (a bend past a half turn) the parts that overlap count once.

        Parameters
        ----------
        points : (N, 3) float
            World points.

        Returns
        -------
        (N,) bool
            Whether the preimage of each point under M·D lies in S's solid.
        """
        points = np.asarray(points, dtype=np.float64)
        local = self.local_from_world.apply_points(points)
        candidates = self.preimages(local)
        count, k = candidates.shape[:2]
        flat = candidates.reshape(-1, 3)
        finite = np.isfinite(flat).all(axis=1)
        inside = np.zeros(flat.shape[0], dtype=bool)
        if finite.any():
            image = self.deform(flat[finite])
            repeated = np.repeat(local, k, axis=0)[finite]
            reach = self.size + np.abs(repeated).max(axis=1)
            back = np.linalg.norm(image - repeated, axis=1) <= self.relative_tolerance * reach
            inside[np.flatnonzero(finite)[back]] = self.surface.contains(flat[finite][back])
        return inside.reshape(count, k).any(axis=1)

    def candidate_count(self) -> int:
        """The number K of preimage candidates ``preimages`` gives every point.

        Returns
        -------
        int
            Fixed by the deformations' parameters: 1 for twist, taper and stretch, about angle/π
            for a bend.
        """
        if self._candidates is None:
            self._candidates = int(self.preimages(np.zeros((1, 3))).shape[1])
        return self._candidates

    def preimages(self, points: ArrayLike) -> np.ndarray:
        """All preimages under the deformations of deformed local points.

        Parameters
        ----------
        points : (N, 3) float
            Deformed local points.

        Returns
        -------
        (N, K, 3) float
            Every candidate p with D(p) = x (:meth:`candidate_count`), NaN rows where one fails.
        """
        cands = np.asarray(points, dtype=np.float64)[:, None, :]
        for deformation in reversed(self.deformations):
            count, k = cands.shape[:2]
            more = deformation.preimages(cands.reshape(-1, 3))
            cands = more.reshape(count, k * more.shape[1], 3)
        return cands

    # -- bounds --------------------------------------------------------------------------------
    def _deformed_bounds(self):
        """A local box containing D(S).

        S's box carried through each deformation's exact ``image_bounds`` (a box containing the
        image of a box), in stack order.

        (Sampling D on a grid and padding by the distance between neighbouring images, as
        before, is not a bound where D turns fast: a bend of 100 rad turns 12.5 rad between
        the neighbours of a 9-point grid, and its sampled box missed 28 of 64 rays that hit.)
        """
        return self._image_box(self._local_lo, self._local_hi)

    def _image_box(self, lo, hi):
        """A deformed local box containing D(B) for the undeformed box B = [lo, hi]."""
        lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        for deformation in self.deformations:
            image_bounds = getattr(deformation, "image_bounds", None)
            if image_bounds is None:
                return self._sampled_box(lo, hi, deformation)
            lo, hi = image_bounds(lo, hi)
        return lo, hi

    def _sampled_box(self, lo, hi, deformation):
        """The box of a deformation without ``image_bounds`` and of those after it.

        Built from the Lipschitz-padded lattice of ``core.deformed.pieces`` (sampled ‖J‖).
        """
        rest = self.deformations[self.deformations.index(deformation) :]

        def deform(points):
            for step in rest:
                points = step.apply(points)
            return points

        def jacobian(points):
            jac = np.broadcast_to(np.eye(3), (points.shape[0], 3, 3)).copy()
            for step in rest:
                jac = step.jacobian(points) @ jac
                points = step.apply(points)
            return jac

        box_lo, box_hi, _, _ = piece_boxes(lo, hi, deform, jacobian)
        return box_lo.min(axis=0), box_hi.max(axis=0)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World axis-aligned bounds containing D(S).

        The exact local box of ``_deformed_bounds`` mapped by the placement (the box of its mapped
        corners).

        Returns
        -------
        lo, hi : (3,) float
        """
        lo, hi = self._deformed_lo, self._deformed_hi
        corners = np.array(
            [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        )
        mapped = self.world_from_local.apply_points(corners)
        return mapped.min(axis=0), mapped.max(axis=0)

    # -- queries -------------------------------------------------------------------------------
    def _intersect(self, rays, fields, stats):
        """Nearest hits of world-space ``rays`` with M·D(S), in world space (see ``Hits``)."""
        # Directions of length 1e-200 and origins at 1e200: solved exactly rescaled.
        solved = extremes.solve(self, rays, "intersect", fields, stats)
        if solved is not None:
            return solved
        count = len(rays)
        hits = Hits.misses(count)
        # 1. Unit local directions, s = t·|d|, and each ray's range in the deformed bounds.
        origins, unit, length, s_lo, s_hi, rows = self._local_segments(rays)
        if stats is not None:
            stats.rays += count
        if rows.size == 0:
            return hits
        # 2. Each origin moved to where its ray enters the deformed bounds (POV-Ray's torus
        # moves it to its bounding sphere): the solvers' ranges start at 0, and a far origin's
        # size (1e15) does not enter their steps and tolerances in t.
        base = origins[rows] + s_lo[rows, None] * unit[rows]
        unit, span = unit[rows], s_hi[rows] - s_lo[rows]
        found = self._solve_segments(base, unit, span, stats)
        # 3. Back to the ray's own parameter: t = (s_lo + s)/|d|, kept in [t_min, t_max).
        with np.errstate(all="ignore"):
            t = (s_lo[rows] + found["t"]) / length[rows]
            found["width"] = found["width"] / length[rows]
        t = np.maximum(t, rays.t_min[rows])
        ok = np.isfinite(found["t"]) & (t < rays.t_max[rows])
        rows, t, sub = rows[ok], t[ok], {key: value[ok] for key, value in found.items()}
        if rows.size == 0:
            return hits
        # 4. The hits' geometry in the world.
        self._world_geometry(hits, rays, rows, t, sub, fields)
        return hits

    def _local_segments(self, rays):
        """The rays in the local frame with unit directions, and their ranges in D(S)'s box.

        The solvers work in s = t·|d| along unit local directions: their steps and tolerances
        never see a direction's length (a length of 1e-200 or 1e200 under- or overflows when
        squared).

        Parameters
        ----------
        rays : Rays
            N world-space rays.

        Returns
        -------
        origins, unit : (N, 3) float
            Local origins and unit local directions (0 where unusable).
        length : (N,) float
            |local direction|.
        s_lo, s_hi : (N,) float
            Each ray's range in s inside the deformed bounds.
        rows : (R,) int
            The rays with a usable direction and a non-empty range.
        """
        origins = self.local_from_world.apply_points(rays.origins)
        directions = self.local_from_world.apply_vectors(rays.directions)
        length = _safe_norm(directions)
        usable = np.isfinite(length) & (length > 0.0) & np.isfinite(origins).all(axis=1)
        with np.errstate(all="ignore"):
            unit = np.where(usable[:, None], directions / length[:, None], 0.0)
            s_min = np.where(usable, rays.t_min * length, np.inf)
            s_max = np.where(usable, rays.t_max * length, -np.inf)
        # The range inside the deformed bounds.
        s_lo, s_hi = self._clip(origins, unit, s_min, s_max)
        rows = np.flatnonzero(usable & (s_lo < s_hi))
        return origins, unit, length, s_lo, s_hi, rows

    def _solve_segments(self, base, unit, span, stats):
        """The solver's result on the segments s in [0, span) from ``base`` along ``unit``.

        Parameters
        ----------
        base, unit : (R, 3) float
            Local segment starts and unit directions.
        span : (R,) float
            The segments' lengths.
        stats : DeformedStats or None

        Returns
        -------
        dict of (R, ...) arrays
            The per-row result (``_empty_result``), in s.
        """
        start = np.zeros(base.shape[0])
        # Rays in chunks of at most DEFORM_CANDIDATE_BUDGET preimage candidates (rows × K):
        # every sample holds K candidates per ray (a bend of θ rad has about θ/π), so memory
        # stays bounded whatever the number of rays and K.
        chunk = max(1, DEFORM_CANDIDATE_BUDGET // self.candidate_count())
        parts = []
        for first in range(0, base.shape[0], chunk):
            part = slice(first, first + chunk)
            solve = (
                self._invariant_hits
                if self._invariant
                else self._march
                if self.method == "march"
                else self._find
            )
            extra = () if self.method == "march" or self._invariant else (stats,)
            parts.append(solve(base[part], unit[part], start[part], span[part], *extra))
        found = {key: np.concatenate([part[key] for part in parts]) for key in parts[0]}
        return found

    def _world_geometry(self, hits, rays, rows, t, sub, fields):
        """Write the world geometry of the hits ``rows`` into ``hits``.

        Points on the world rays; normals by J⁻ᵀ of the whole map (M⁻ᵀ alone for a normal
        already in the deformed frame); error bounds from the bracket, S's own error carried
        by the map's stretch, and the rounding of the world point.

        Parameters
        ----------
        hits : Hits
            Written at ``rows``.
        rays : Rays
            The world rays.
        rows : (H,) int
        t : (H,) float
            The hits' ray parameters.
        sub : dict of (H, ...) arrays
            The solver's result at the hits.
        fields : frozenset of str
        """
        world_o, world_d = rays.origins[rows], rays.directions[rows]
        hits.t[rows] = t
        hits.part[rows] = sub["part"]
        hits.instance[rows] = 0
        if "point" in fields:
            hits.point[rows] = world_o + t[:, None] * world_d
        jac = self.jacobian(sub["point"]) if ("normal" in fields or "error" in fields) else None
        if "normal" in fields:
            mapped = np.linalg.solve(np.swapaxes(jac, 1, 2), sub["normal"][:, :, None])[:, :, 0]
            # A normal already in the deformed frame (D(S) = S: S's own normal at the hit) is
            # carried by M⁻ᵀ alone: J⁻ᵀ of a fast twist is ill-conditioned (κ ~ (k·ρ)²).
            direct = np.isfinite(sub["deformed_normal"]).all(axis=1)
            if direct.any():
                mapped[direct] = sub["deformed_normal"][direct] @ self.local_from_world.linear
            hits.normal[rows] = mapped / _safe_norm(mapped)[:, None]
        if "uv" in fields:
            hits.uv[rows] = sub["uv"]
        if "error" not in fields:
            return
        world_size = np.abs(world_o).sum(axis=1) + np.abs(t) * np.abs(world_d).sum(axis=1)
        # The last chord's own hit error (S's bound, in S's frame: a grazing chord's double
        # root) carried to the world by the largest stretch of the whole map there, bounded
        # by ‖J‖_F ≥ ‖J‖₂.
        stretch = np.sqrt(np.einsum("nij,nij->n", jac, jac))
        placement = float(np.sqrt(np.sum(self.world_from_local.linear**2)))
        hits.error[rows] = (
            sub["width"] * _safe_norm(world_d)
            + stretch * sub["local_error"]
            + placement * sub["deformed_error"]
            + gamma(POINT_ROUNDINGS) * world_size
        )

    def _invariant_hits(self, origins, directions, t_lo, t_hi):
        """Hits where every deformation maps S onto itself (``_leaves_invariant``).

        1. D(S) = S: the nearest hit of the (local) ray with D(S) is S's own exact hit x, with
           S's error bound, which is already an error in the deformed frame.
        2. S's fields are those of the preimage p = D⁻¹(x) (one candidate: a twist is a
           bijection), as for every deformed hit: its uv (a texture twists with the surface).
           The normal of D(S) at x is S's own normal at x (J⁻ᵀ·n_S(p) in exact arithmetic),
           taken directly. p is rounded to a few ulps of |x| (a rotation), added to the error
           bound.
        """
        result = _empty_result(origins.shape[0])
        hits = self.surface.intersect(Rays._trusted(origins, directions, t_lo, t_hi))
        rows = np.flatnonzero(hits.hit)
        if rows.size == 0:
            return result
        points = self.preimages(hits.point[rows])[:, 0]
        part = hits.part[rows]
        result["t"][rows] = hits.t[rows]
        result["point"][rows] = points
        # (S's normal at x is the hit's normal in the deformed frame; the preimage's own
        # normal is not needed)
        result["normal"][rows] = result["deformed_normal"][rows] = hits.normal[rows]
        result["uv"][rows] = self.surface._uv(points, part)
        result["part"][rows] = part
        result["width"][rows] = 0.0
        result["deformed_error"][rows] = hits.error[rows] + gamma(POINT_ROUNDINGS) * np.abs(
            hits.point[rows]
        ).sum(axis=1)
        return result

    # -- pieces: a BVH over deformed boxes of pieces of S --------------------------------------
    def _new_stats(self, rays):
        return DeformedStats()

    def pieces(self) -> tuple[np.ndarray, np.ndarray]:
        """The pieces' deformed boxes, in the deformed local frame.

        Built once (``core.deformed.pieces.piece_boxes``) and cached with their BVH.

        Returns
        -------
        lo, hi : (P, 3) float
        """
        self._pieces_bvh()
        return self._piece_lo, self._piece_hi

    def _pieces_bvh(self):
        if self._bvh is None:
            implicit = self._zero_set
            lo, hi, cell_lo, cell_hi = piece_boxes(
                self._local_lo,
                self._local_hi,
                self.deform,
                self.local_jacobian,
                self.surface.value if implicit else None,
                self.surface.gradient if implicit else None,
            )
            # Each piece's padded box is cut down to the exact box of its cell's image (both
            # contain D(piece); the padding grows with ‖J‖, which a bend or twist of many
            # turns makes large: ±76,548 for a unit sphere twisted by 1e6 rad).
            for index in range(lo.shape[0]):
                exact_lo, exact_hi = self._image_box(cell_lo[index], cell_hi[index])
                lo[index] = np.maximum(lo[index], exact_lo)
                hi[index] = np.minimum(hi[index], exact_hi)
            self._piece_lo, self._piece_hi = widen_boxes(lo, hi)
            self._bvh = BVH(self._piece_lo, self._piece_hi) if lo.shape[0] else False
        return self._bvh

    def _find(self, origins, directions, t_lo, t_hi, stats):
        """First hits inside the pieces' ranges, front to back: the ``_march`` result dict."""
        n = origins.shape[0]
        result = _empty_result(n)
        bvh = self._pieces_bvh()
        if bvh is False:
            return result
        # 1. Every (ray, piece) box crossing with its t-range.
        ray, t_enter, t_exit = self._piece_crossings(bvh, origins, directions, t_lo, t_hi)
        if ray.size == 0:
            return result
        if stats is not None:
            stats.pairs += int(ray.size)
        if self._zero_set:
            # 2. One range per ray, from its first box entry to its last exit: the root-free
            # steps cross the gaps between boxes in a step or two, cheaper than more rounds.
            self._solve_ray_ranges(result, origins, directions, ray, t_enter, t_exit, stats)
            return result
        # 2. The crossings merged into disjoint segments, each ray's followed front to back.
        seg_ray, seg_a, seg_b, rank = _merge_ranges(ray, t_enter, t_exit)
        self._march_segments(result, origins, directions, seg_ray, seg_a, seg_b, rank, stats)
        return result

    def _piece_crossings(self, bvh, origins, directions, t_lo, t_hi):
        """Every (ray, piece) pair whose ray segment crosses the piece's deformed box.

        Parameters
        ----------
        bvh : BVH
            The pieces' hierarchy (``_pieces_bvh``).
        origins, directions : (n, 3) float
        t_lo, t_hi : (n,) float

        Returns
        -------
        ray : (P,) int
        t_enter, t_exit : (P,) float
            Where the ray enters and leaves the box (the exit clipped to t_hi).
        """
        n = origins.shape[0]
        if len(bvh) <= DEFORM_DENSE_PIECES:
            # Few pieces: every ray against every piece, no walk.
            ray = np.repeat(np.arange(n), len(bvh))
            piece = np.tile(np.arange(len(bvh)), n)
        else:
            ray, piece, _ = bvh.candidates(origins, directions, t_lo, t_hi)
        crosses, t_enter, t_exit = slab_crossings(
            origins[ray],
            directions[ray],
            self._piece_lo[piece],
            self._piece_hi[piece],
            t_lo[ray],
            t_hi[ray],
        )
        ray, t_enter = ray[crosses], t_enter[crosses]
        t_exit = np.minimum(t_exit[crosses], t_hi[ray])
        return ray, t_enter, t_exit

    def _solve_ray_ranges(self, result, origins, directions, ray, t_enter, t_exit, stats):
        """Solve S's zero set on each ray's range from its first box entry to its last exit.

        Parameters
        ----------
        result : dict
            The per-row result, written at the rays solved.
        origins, directions : (n, 3) float
        ray : (P,) int
        t_enter, t_exit : (P,) float
            The rays' box crossings (``_piece_crossings``).
        stats : DeformedStats or None
        """
        n = origins.shape[0]
        first = np.full(n, np.inf)
        last = np.full(n, -np.inf)
        np.minimum.at(first, ray, t_enter)
        np.maximum.at(last, ray, t_exit)
        rows = np.flatnonzero(first <= last)
        if stats is not None:
            stats.rounds += 1
            stats.segments += int(rows.size)
        found = self._solve_zero_set(
            origins[rows], directions[rows], first[rows], last[rows], stats
        )
        for key in result:
            result[key][rows] = found[key]

    def _march_segments(self, result, origins, directions, seg_ray, seg_a, seg_b, rank, stats):
        """March each unfinished ray's segments in rounds, front to back.

        Round r follows each unfinished ray's r-th segment: the first hit of the first
        segment holding one is the ray's nearest hit (segments are disjoint and ordered).

        Parameters
        ----------
        result : dict
            The per-row result, written where a segment holds a hit.
        origins, directions : (n, 3) float
        seg_ray : (S,) int
        seg_a, seg_b : (S,) float
            The segments (``_merge_ranges``).
        rank : (S,) int
            Each segment's position among its ray's.
        stats : DeformedStats or None
        """
        for r in range(int(rank.max()) + 1 if rank.size else 0):
            pick = np.flatnonzero(rank == r)
            pick = pick[~np.isfinite(result["t"][seg_ray[pick]])]
            if pick.size == 0:
                continue
            rows = seg_ray[pick]
            if stats is not None:
                stats.rounds += 1
                stats.segments += int(pick.size)
            if stats is not None:
                stats.march_ranges += int(pick.size)
            found = self._march(origins[rows], directions[rows], seg_a[pick], seg_b[pick])
            ok = np.isfinite(found["t"])
            for key in result:
                result[key][rows[ok]] = found[key][ok]

    # -- the zero-set solver: first root of g(t) = F(D⁻¹(o + t·d)) ------------------------------
    def _branch_values(self, origins, directions, t, branch):
        """(g, preimage) of one branch at one t per row: F at candidate ``branch``, NaN if none."""
        cands = self.preimages(origins + t[:, None] * directions)
        points = cands[np.arange(t.size), branch]
        value = np.full(t.size, np.nan)
        ok = np.isfinite(points).all(axis=1)
        if ok.any():
            value[ok] = self.surface.value(points[ok])
        return value, points

    def _bounds_for_steps(self):
        """The bounds (L_F, L_v, box_lo, box_hi) of |∇F| and ‖J⁻¹‖₂ over S's widened box.

        The box is S's widened by a quarter (L_F, L_v are sampled up to its corners). Each is its
        largest value on a lattice times ``DEFORM_STEP_SAFETY``. L_F turns |F| into
        a distance to S (|F|/L_F, inside the widened box) for surfaces without an exact
        distance; L_v·|d| is the curve's speed where none was measured, and the speed that
        decides whether a branch born or dying in an interval is too far from S to meet it
        there. A singular Jacobian in the box (a folded bend) makes L_v infinite: such branches
        are then always settled by the chord march.
        """
        if self._step_bounds is None:
            centre = 0.5 * (self._local_lo + self._local_hi)
            half = 0.625 * (self._local_hi - self._local_lo)
            axes = [
                np.linspace(centre[i] - half[i], centre[i] + half[i], DEFORM_STEP_LATTICE)
                for i in range(3)
            ]
            flat = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
            slope = float(np.max(_safe_norm(self.surface.gradient(flat))))
            jac = self.local_jacobian(flat)
            with np.errstate(all="ignore"):
                singular = np.abs(np.linalg.det(jac)) <= DEFORM_SINGULAR
                inverse_norm = (
                    np.inf
                    if singular.any()
                    else float(np.max(1.0 / np.linalg.svd(jac, compute_uv=False)[:, -1]))
                )
            self._step_bounds = (
                DEFORM_STEP_SAFETY * slope,
                DEFORM_STEP_SAFETY * inverse_norm,
                centre - half,
                centre + half,
            )
        return self._step_bounds

    def _solve_zero_set(self, o, d, a, b, stats):
        """First crossing of S by the preimage curves on segments [a, b] (M rows).

        1. The sampling step: the preimage may move at most ``step_fraction``·size per sample,
           the move bounded by the speed |J⁻¹·d| at the segment's ends and middle.
        2. g_k(t) = F(D⁻¹_k(o + t·d)) is sampled on every branch k (the candidates of
           ``preimages``), front to back. Where every branch's |g| is large the step grows to
           the root-free distance of ``_bounds_for_steps`` (sphere tracing, Hart 1996, on g),
           so the curve is followed finely only near S. An interval between two samples is
           *smooth* for k where both samples are valid and no farther apart than the speed
           allows (D is continuous across the limit planes, so g is too); there a sign change
           brackets a root and ends the ray's search, and a sampled extremum of |g| between
           same-signed neighbours is searched for a dip through zero (a grazing ray's two
           close roots, which no sign test of the samples sees). An interval where a branch
           is born or dies, or jumps (a fold, the bend's preimage gap) is handed to the chord
           march over that interval alone, which handles those cases.
        3. Brackets are refined by Illinois regula falsi until their preimage is shorter than
           ``relative_tolerance``·size; the last bracket's chord is intersected exactly with S
           (its point, normal, uv, part and error bound, as in the march).
        """
        result = _empty_result(o.shape[0])
        # 1. The speed of every branch at the segments' ends: the first sampling step.
        probes, best = self._probe_speeds(o, d, a, b)
        # 2. Front-to-back samples of every branch, collecting brackets, dips and rough
        # intervals until a sign change.
        brackets, dips, rough, tolerance = self._sample_branches(o, d, a, b, probes, best, stats)
        # 3. Dips searched for a crossing; brackets refined; rough intervals marched.
        if dips:
            brackets.append(self._dip_bracket(o, d, dips, tolerance, stats))
        if brackets:
            self._close_brackets(result, o, d, brackets, tolerance, stats)
        if rough:
            self._march_rough(result, o, d, rough, stats)
        return result

    def _probe_speeds(self, o, d, a, b):
        """The speed |dc/dt| of every preimage branch at the ends of the segments [a, b].

        Parameters
        ----------
        o, d : (M, 3) float
            The rays in the deformed local frame.
        a, b : (M,) float
            The segments' ends in t.

        Returns
        -------
        probes : (M, 4, K, 3) float
            The K preimages at a, b, a + h and b + h (NaN where a branch has none).
        best : (M,) float
            The largest finite speed of each row, 0 where none was measured.
        """
        m = o.shape[0]
        # 1. The speed |dc/dt| of every branch at the segment's ends, by a forward difference
        # of the closed-form preimages (cheaper than a Jacobian solve, and the same number to
        # DEFORM_PROBE_STEP's relative size); replaced along the way by the speed measured
        # over the last interval (the march's step rule uses the local speed the same way), it
        # sets the sampling step, the continuity slack and the tolerance in t.
        h = DEFORM_PROBE_STEP * np.maximum(b - a, np.abs(a) + np.abs(b))
        probe_t = np.stack([a, b, a + h, b + h], axis=1)
        probes = self.preimages(
            (o[:, None, :] + probe_t[:, :, None] * d[:, None, :]).reshape(-1, 3)
        ).reshape(m, 4, -1, 3)
        with np.errstate(invalid="ignore"):
            speed = _norm(probes[:, 2:] - probes[:, :2]) / h[:, None, None]
        best = np.max(np.where(np.isfinite(speed), speed, 0.0), axis=(1, 2))
        return probes, best

    def _sample_branches(self, o, d, a, b, probes, best, stats):
        """Step 2 of ``_solve_zero_set``: the front-to-back samples of every branch.

        Each row is sampled from a toward b until a sign change brackets a root (see
        ``_solve_zero_set``); the events are collected for step 3.

        Parameters
        ----------
        o, d : (M, 3) float
            The rays in the deformed local frame.
        a, b : (M,) float
            The segments' ends in t.
        probes : (M, 4, K, 3) float
            ``_probe_speeds``' preimages (the first sample is ``probes[:, 0]``).
        best : (M,) float
            ``_probe_speeds``' speeds, updated in place by the speed measured over each
            accepted interval.
        stats : DeformedStats or None
            Counts samples and chords.

        Returns
        -------
        brackets : list of tuple
            (rows, t_a, t_b, g_a, g_b, p_a, p_b) batches of sign changes.
        dips : list of tuple
            (rows, branch, sign, t0, t1, t2, f0, f1, f2) batches of sampled extrema of |g|.
        rough : tuple of (P,) arrays, or None
            (rows, t_a, t_b) of the intervals the chord march settles; None if there are none.
        tolerance : (M,) float
            The bracket tolerance in t of each row (``relative_tolerance``·size / speed).
        """
        m = o.shape[0]
        size = self.size
        slope, inverse_norm, box_lo, box_hi = self._bounds_for_steps()
        s_lo, s_hi = self._local_lo, self._local_hi
        speed_d = inverse_norm * _norm(d)
        still = float(np.max(self._deformed_hi - self._deformed_lo)) / _norm(d)

        def scale(rows):
            """Preimage-length unit in t (size / speed) and the root-free steps' speed."""
            moving = best[rows] > 0.0
            length = np.where(moving, size / np.where(moving, best[rows], 1.0), still[rows])
            # The proposed root-free step uses the measured speed times DEFORM_STEP_SAFETY (the
            # sampled bound where none was measured); it is only a proposal: a step is kept
            # where the chord between its ends lies in their root-free balls (below).
            return length, np.where(moving, DEFORM_STEP_SAFETY * best[rows], speed_d[rows])

        # 2. Front-to-back samples of every branch; events are collected until a sign change.
        t_prev = a.copy()
        p_prev = probes[:, 0].copy()
        k = p_prev.shape[1]
        v_prev = np.isfinite(p_prev).all(axis=2)
        g_prev = self._values(p_prev, v_prev)

        def clearance(points, valid):
            """Lower bound of the distance to S of (n, K, 3) preimages, 0 where invalid."""
            with np.errstate(invalid="ignore"):
                away = _norm(np.maximum(np.maximum(s_lo - points, points - s_hi), 0.0))
                inside = np.all((points >= box_lo) & (points <= box_hi), axis=2)
            near = np.zeros(valid.shape)
            if valid.any():
                near[valid] = _distance_below(self.surface, points[valid], slope)
            if not exact_distance:  # |F|/L_F holds where L_F was sampled
                near = np.where(inside, near, 0.0)
            return np.where(valid, np.maximum(near, away), 0.0)

        exact_distance = _has_distance(self.surface)
        c_prev = clearance(p_prev, v_prev)
        t_old = np.full(m, np.nan)
        g_old = np.full((m, k), np.nan)
        smooth_old = np.zeros((m, k), dtype=bool)
        brackets, dips, rough_rows, rough_a, rough_b = [], [], [], [], []
        active = np.arange(m)
        samples = m
        cap = np.full(m, np.inf)  # the step after a rejected one (a rough long interval)
        last = np.zeros(m)  # the last accepted step
        beyond = np.full(m, np.inf)  # a halved step's discarded end: not stepped past
        for _ in range(DEFORM_MAX_STEPS):
            if active.size == 0:
                break
            rows = active
            tp, pp, vp, gp, clear = (
                t_prev[rows],
                p_prev[rows],
                v_prev[rows],
                g_prev[rows],
                c_prev[rows],
            )
            length, speed_r = scale(rows)
            fine = self.step_fraction * length
            # The root-free step of every valid branch (sphere tracing on g); the sampling step
            # where it is shorter.
            with np.errstate(invalid="ignore", divide="ignore"):
                free = clear / speed_r[:, None]
            free = np.where(vp & np.isfinite(free), free, 0.0)
            # Where no branch has a preimage (a bend does not cover all of space) there is no S:
            # the step doubles (a branch born inside it makes the interval rough, and a rough
            # interval longer than the sampling step is retried shorter).
            free = np.where(
                vp.any(axis=1), np.min(np.where(vp, free, np.inf), axis=1), 2.0 * last[rows]
            )
            # Over-relaxed (Keinert et al. 2014, "Enhanced sphere tracing"): the step is
            # DEFORM_OVER_RELAXATION × the root-free one, kept where the root-free balls of its
            # two ends still cover it, else retried at the root-free length.
            t_new = np.minimum(
                tp + np.minimum(np.maximum(fine, DEFORM_OVER_RELAXATION * free), cap[rows]),
                np.minimum(b[rows], beyond[rows]),
            )
            pn = self.preimages(o[rows] + t_new[:, None] * d[rows])
            vn = np.isfinite(pn).all(axis=2)
            gn = self._values(pn, vn)
            cn = clearance(pn, vn)
            samples += rows.size
            # A step longer than the sampling step is kept where, on every branch, the chords
            # from its start to its middle and from its middle to its end lie in the union of
            # their ends' root-free balls (|Δc| ≤ r₀ + r₁), whatever the speed estimate was
            # (the middle sample catches a curve that bends away from a single chord); where
            # only the first half is covered the step ends at its middle; else it is retried
            # shorter.
            long = t_new - tp > fine * (1.0 + DEFORM_STEP_LENGTH_SLACK)
            # (not for a step that will be retried anyway: a branch born or dying in it, and no
            # sign change)
            with np.errstate(invalid="ignore"):
                slack = (
                    DEFORM_CONTINUITY * best[rows] * (t_new - tp) + DEFORM_RELATIVE_TOLERANCE * size
                )
                linked = vp & vn & (_norm(pn - pp) <= slack[:, None])
                flipped = np.any(linked & ((gp == 0.0) | (np.sign(gp) != np.sign(gn))), axis=1)
            doomed = np.any((vp | vn) & ~linked, axis=1) & ~flipped
            long = np.flatnonzero(long & ~doomed)
            uncovered = np.zeros(rows.size, dtype=bool)
            cover = np.ones(rows.size)
            if long.size:
                t_mid = 0.5 * (tp[long] + t_new[long])
                pm = self.preimages(o[rows[long]] + t_mid[:, None] * d[rows[long]])
                vm = np.isfinite(pm).all(axis=2)
                cm = clearance(pm, vm)
                samples += long.size

                first = _ball_cover(pp[long], vp[long], clear[long], pm, vm, cm)
                second = _ball_cover(pm, vm, cm, pn[long], vn[long], cn[long])
                halve = (first >= 1.0) & (second < 1.0)
                if halve.any():
                    h_rows = long[halve]
                    # The next step ends at the latest at the end just measured (its sample may
                    # show what the first half's end does not).
                    beyond[rows[h_rows]] = t_new[h_rows]
                    t_new[h_rows], pn[h_rows], vn[h_rows], cn[h_rows] = (
                        t_mid[halve],
                        pm[halve],
                        vm[halve],
                        cm[halve],
                    )
                    gn[h_rows] = self._values(pm[halve], vm[halve])
                uncovered[long] = first < 1.0
                cover[long] = first
            with np.errstate(invalid="ignore"):
                move = _norm(pn - pp)
                allowed = (
                    DEFORM_CONTINUITY * best[rows] * (t_new - tp) + DEFORM_RELATIVE_TOLERANCE * size
                )
                smooth = vp & vn & (move <= allowed[:, None])
                change = smooth & ((gp == 0.0) | (np.sign(gp) != np.sign(gn)))
            rough = np.any((vp | vn) & ~smooth, axis=1)
            crossed = change.any(axis=1)
            # An interval not covered by its ends' root-free balls (a sampling step near S) may
            # hold a root pair that neither the signs nor a sampled extremum show: its chord is
            # intersected exactly with S (the march's own test); a chord that meets S there
            # makes the interval rough, and the march settles it.
            with np.errstate(invalid="ignore"):
                open_ = smooth & ~change & (clear + cn < move)
            open_ &= ~crossed[:, None]
            if open_.any():
                oi, ok_ = np.nonzero(open_)
                tau, _ = self._chords(pp[oi, ok_], pn[oi, ok_])
                met = np.zeros(rows.size, dtype=bool)
                met[oi[np.isfinite(tau)]] = True
                rough |= met
                if stats is not None:
                    stats.chords += int(oi.size)
            if rough.any():
                r = np.flatnonzero(rough)
                died, born = vp[r] & ~smooth[r], vn[r] & ~smooth[r]
                short = (t_new - tp)[r] <= fine[r] * (1.0 + DEFORM_STEP_LENGTH_SLACK)
                if k > 1 and short.any():
                    # A branch that ends where another begins, continuously (a bend's tail and
                    # its bent part meet at a limit plane; arctan2's turn changes index): one
                    # curve, followed across by its nearest candidate.
                    # (the (rows, K, K) distances in bounded chunks: a bend has K ≈ angle/π)
                    partner, gap = _nearest_candidates(pp[r], pn[r], died, born)
                    # (only over a sampling step: a longer interval is retried shorter first)
                    switch = died & short[:, None] & (gap <= allowed[r][:, None])
                    # How many switching branches claim each born one, (rows, K).
                    si, sk = np.nonzero(switch)
                    claims = np.bincount(si * k + partner[si, sk], minlength=r.size * k).reshape(
                        r.size, k
                    )
                    switch &= np.take_along_axis(claims, partner, 1) == 1
                    g_switch = np.take_along_axis(gn[r], partner, 1)
                    with np.errstate(invalid="ignore"):
                        flips = switch & ((gp[r] == 0.0) | (np.sign(gp[r]) != np.sign(g_switch)))
                    si, sk = np.nonzero(flips)
                    if si.size:
                        sj = partner[si, sk]
                        brackets.append(
                            (
                                rows[r[si]],
                                tp[r[si]],
                                t_new[r[si]],
                                gp[r[si], sk],
                                gn[r[si], sj],
                                pp[r[si], sk],
                                pn[r[si], sj],
                            )
                        )
                        crossed[r[si]] = True
                    died &= ~switch
                    born &= ~(claims == 1)
                # A branch born or dying farther from S than it can move in the interval cannot
                # meet S there (the far preimages of a bend, beyond its centre).
                # (the speed: the larger of the estimate and the sampled bound, infinite where D
                # folds, since a branch's speed grows without bound at a fold)
                reach = (np.maximum(speed_r[r], speed_d[rows][r]) * (t_new - tp)[r])[:, None]
                died &= ~(clear[r] > reach)
                if born.any():
                    points = pn[r][born]
                    below = np.where(
                        np.all((points >= box_lo) & (points <= box_hi), axis=1),
                        _distance_below(self.surface, points, slope),
                        0.0,
                    )
                    away_n = _norm(np.maximum(np.maximum(s_lo - points, points - s_hi), 0.0))
                    far = np.zeros(born.shape, dtype=bool)
                    far[born] = np.maximum(below, away_n) > reach[np.nonzero(born)[0], 0]
                    born &= ~far
                rough[r] = died.any(axis=1) | born.any(axis=1)
            # A rough interval longer than the sampling step is not accepted: the step from the
            # same sample is retried at a quarter of its length (down to the sampling step).
            shorter = rough & ~crossed & (t_new - tp > fine * (1.0 + DEFORM_STEP_LENGTH_SLACK))
            retry = shorter | (uncovered & ~crossed)
            if retry.any():
                cap[rows[retry]] = np.maximum(
                    np.where(shorter[retry], 0.25, 0.5 * np.minimum(cover[retry], 1.0))
                    * (t_new - tp)[retry],
                    fine[retry],
                )
                # Later steps land on the discarded end (its sample may show a sign change).
                beyond[rows[retry]] = np.minimum(beyond[rows[retry]], t_new[retry])
                take = ~retry
                keep_rows = rows[retry]
                (
                    rows,
                    tp,
                    pp,
                    vp,
                    gp,
                    t_new,
                    pn,
                    vn,
                    gn,
                    cn,
                    smooth,
                    change,
                    rough,
                    crossed,
                    move,
                ) = (
                    v[take]
                    for v in (
                        rows,
                        tp,
                        pp,
                        vp,
                        gp,
                        t_new,
                        pn,
                        vn,
                        gn,
                        cn,
                        smooth,
                        change,
                        rough,
                        crossed,
                        move,
                    )
                )
            else:
                keep_rows = rows[:0]
            cap[rows] = np.inf
            beyond[rows] = np.where(beyond[rows] > t_new, beyond[rows], np.inf)
            last[rows] = t_new - tp
            with np.errstate(invalid="ignore", divide="ignore"):
                measured = np.max(np.where(smooth, move, 0.0), axis=1) / (t_new - tp)
            best[rows] = np.where(np.isfinite(measured) & (measured > 0.0), measured, best[rows])
            # A sampled extremum of |g| at the previous sample (both its intervals smooth).
            sign = np.sign(gp)
            with np.errstate(invalid="ignore"):
                fm, fl, fr = sign * gp, sign * g_old[rows], sign * gn
                dip = (
                    smooth
                    & smooth_old[rows]
                    & ~change
                    & (sign != 0.0)
                    & (fm <= fl)
                    & (fm <= fr)
                    & (fm < np.maximum(fl, fr))
                )
            di, dk = np.nonzero(dip)
            if di.size:
                dips.append(
                    (
                        rows[di],
                        dk,
                        sign[di, dk],
                        t_old[rows][di],
                        tp[di],
                        t_new[di],
                        fl[di, dk],
                        fm[di, dk],
                        fr[di, dk],
                    )
                )
            ci, ck = np.nonzero(change)
            if ci.size:
                brackets.append(
                    (rows[ci], tp[ci], t_new[ci], gp[ci, ck], gn[ci, ck], pp[ci, ck], pn[ci, ck])
                )
            if rough.any():
                rough_rows.append(rows[rough])
                rough_a.append(tp[rough])
                rough_b.append(t_new[rough])
            t_old[rows], g_old[rows], smooth_old[rows] = tp, gp, smooth & ~change
            t_prev[rows], p_prev[rows], v_prev[rows], g_prev[rows] = t_new, pn, vn, gn
            c_prev[rows] = cn
            go = ~crossed & (t_new < b[rows])
            active = np.concatenate([rows[go], keep_rows])
        if stats is not None:
            stats.samples += int(samples)
        tolerance = self.relative_tolerance * scale(np.arange(m))[0]
        rough = (
            (np.concatenate(rough_rows), np.concatenate(rough_a), np.concatenate(rough_b))
            if rough_rows
            else None
        )
        return brackets, dips, rough, tolerance

    def _dip_bracket(self, o, d, dips, tolerance, stats):
        """The brackets of the sampled dips of |g| that cross zero (``_dip``).

        Parameters
        ----------
        o, d : (M, 3) float
        dips : list of tuple
            ``_sample_branches``' dip batches.
        tolerance : (M,) float
        stats : DeformedStats or None

        Returns
        -------
        tuple
            One bracket batch (rows, t_a, t_b, g_a, g_b, p_a, p_b), possibly empty.
        """
        rows, dk, sign, t0, t1, t2, f0, f1, f2 = (
            np.concatenate(c) for c in zip(*dips, strict=True)
        )
        found, ta, tb, fa, fb = self._dip(
            o[rows], d[rows], dk, sign, t0, t1, t2, f0, f1, f2, tolerance[rows], stats
        )
        rows, dk, ta, tb, fa, fb = (v[found] for v in (rows, dk, ta, tb, fa, fb))
        ends = self.preimages(
            np.concatenate([o[rows] + ta[:, None] * d[rows], o[rows] + tb[:, None] * d[rows]])
        )
        ends = ends[np.arange(2 * rows.size), np.concatenate([dk, dk])]
        return (rows, ta, tb, fa, fb, ends[: rows.size], ends[rows.size :])

    def _close_brackets(self, result, o, d, brackets, tolerance, stats):
        """Refine the brackets by Illinois regula falsi and store their roots in ``result``.

        Parameters
        ----------
        result : dict
            The per-row result (``_empty_result``), written where a bracket closes.
        o, d : (M, 3) float
        brackets : list of tuple
            Bracket batches (rows, t_a, t_b, g_a, g_b, p_a, p_b).
        tolerance : (M,) float
        stats : DeformedStats or None
        """
        bseg, ta, tb, fa, fb, pa, pb = (
            np.concatenate(column) for column in zip(*brackets, strict=True)
        )
        ta, tb, fa, fb, pa, pb = self._first_subinterval(
            o[bseg], d[bseg], ta, tb, fa, fb, pa, pb, stats
        )
        ta, tb, pa, pb, closed = self._illinois(
            o[bseg], d[bseg], ta, tb, fa, fb, pa, pb, tolerance[bseg], stats
        )
        c = closed
        self._store_roots(
            result,
            bseg[c],
            o[bseg[c]],
            d[bseg[c]],
            ta[c],
            tb[c],
            pa[c],
            pb[c],
            tolerance[bseg[c]],
        )

    def _march_rough(self, result, o, d, rough, stats):
        """March the rough intervals and keep each row's nearest marched hit where it is closer.

        Parameters
        ----------
        result : dict
            The per-row result, overwritten where a marched hit is nearer.
        o, d : (M, 3) float
        rough : tuple of (P,) arrays
            (rows, t_a, t_b) of the rough intervals.
        stats : DeformedStats or None
        """
        rows, rough_a, rough_b = rough
        if stats is not None:
            stats.march_ranges += int(rows.size)
        marched = self._march(o[rows], d[rows], rough_a, rough_b)
        order = np.lexsort((marched["t"], rows))
        first = np.ones(order.size, dtype=bool)
        first[1:] = rows[order][1:] != rows[order][:-1]
        pick = order[first]
        closer = pick[marched["t"][pick] < result["t"][rows[pick]]]
        for key in result:
            result[key][rows[closer]] = marched[key][closer]

    def _values(self, points, valid):
        """F at (n, K, 3) preimages where ``valid`` (n, K), NaN elsewhere."""
        values = np.full(valid.shape, np.nan)
        if valid.any():
            values[valid] = self.surface.value(points[valid])
        return values

    def _dip(self, o, d, branch, sign, ta, tx, tb, fa, fx, fb, tolerance, stats):
        """Search sampled extrema of s·g on [ta, tb] (s·g(tx) the smallest) for a crossing.

        Safeguarded successive parabolic interpolation (Brent 1973, ch. 5, without the golden
        section's bookkeeping: a step outside the bracket or too close to tx bisects the larger
        side). Stops with a crossing once s·g ≤ 0 at a point u (the bracket [ta, u] then holds
        the first root: s·g is decreasing from ta to the minimum), or without one once the
        parabola promises less than DEFORM_EXTREMUM_SETTLED·s·g(tx) of further decrease, the
        bracket is below the tolerance or DEFORM_MAX_REFINEMENTS points were taken.

        Parameters
        ----------
        o, d : (m, 3) float
            The rays in the deformed local frame.
        branch : (n,) int
            The preimage branch of each dip.
        sign : (n,) float
            s, the sign of g at the samples.
        ta, tx, tb : (n,) float
            The samples' t (tx the middle, the smallest s·g); overwritten.
        fa, fx, fb : (n,) float
            s·g at them; overwritten.
        tolerance : (n,) float
            The bracket width in t that ends a search.
        stats : DeformedStats or None
            Counts the evaluations of g.

        Returns
        -------
        found : (n,) bool
        t_a, t_b, g_a, g_b : (n,) float
            The root bracket with g's values (g, not s·g) at its ends, where found.
        """
        n = ta.size
        found = np.zeros(n, dtype=bool)
        crossing = np.full(n, np.nan)
        g_cross = np.full(n, np.nan)
        open_ = np.ones(n, dtype=bool)
        for _ in range(DEFORM_MAX_REFINEMENTS):
            rows = np.flatnonzero(open_)
            if rows.size == 0:
                break
            A, X, B = ta[rows], tx[rows], tb[rows]
            FA, FX, FB = fa[rows], fx[rows], fb[rows]
            # 1. The parabola through the three points, and whether its promise settles it.
            u, curvature, promised = _parabola_vertex(A, X, B, FA, FX, FB)
            settled = (
                (curvature > 0.0)
                & (promised > 0.0)
                & (FX - promised <= DEFORM_EXTREMUM_SETTLED * FX)
            )
            narrow = (B - A) <= tolerance[rows]
            stop = settled | narrow
            open_[rows[stop]] = False
            rows, keep = rows[~stop], ~stop
            if rows.size == 0:
                break
            A, X, B, FA, FX, FB, u = (
                A[keep],
                X[keep],
                B[keep],
                FA[keep],
                FX[keep],
                FB[keep],
                u[keep],
            )
            # 2. The next point: the vertex, or a bisection where it is not safe.
            u = _safeguarded(u, A, X, B)
            # 3. s·g there: a crossing, a lost branch, or a new bracket about the smallest.
            value, _ = self._branch_values(o[rows], d[rows], u, branch[rows])
            if stats is not None:
                stats.evaluations += int(rows.size)
            fu = sign[rows] * value
            lost = np.isnan(fu)
            hit = ~lost & (fu <= 0.0)
            found[rows[hit]] = True
            crossing[rows[hit]] = u[hit]
            g_cross[rows[hit]] = value[hit]
            open_[rows[hit | lost]] = False
            go = ~(hit | lost)
            rows, A, X, B, FA, FX, FB, u, fu = (v[go] for v in (rows, A, X, B, FA, FX, FB, u, fu))
            better = fu < FX
            below = u < X
            # The new bracket keeps the smallest value inside (the usual minimisation update).
            ta[rows] = np.where(better, np.where(below, A, X), np.where(below, u, A))
            fa[rows] = np.where(better, np.where(below, FA, FX), np.where(below, fu, FA))
            tb[rows] = np.where(better, np.where(below, X, B), np.where(below, B, u))
            fb[rows] = np.where(better, np.where(below, FX, FB), np.where(below, FB, fu))
            tx[rows] = np.where(better, u, X)
            fx[rows] = np.where(better, fu, FX)
        return found, ta, crossing, sign * fa, g_cross

    def _follow(self, o, d, t, ta, tb, pa, pb):
        """(g, preimage) at t of the curve through pa (at ta) and pb (at tb), (n,) and (n, 3).

        The valid candidate nearest to the straight interpolation of the two ends (the march's
        ``_refine`` follows its branch the same way), so a bracket may join two candidate
        formulas (a tail and the bent part at a limit plane). NaN where none is valid.
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            w = (t - ta) / (tb - ta)
        w = np.where(np.isfinite(w), w, 0.5)
        target = pa + w[:, None] * (pb - pa)
        # (points in chunks of at most DEFORM_CANDIDATE_BUDGET candidates)
        points = np.empty((t.size, 3))
        chunk = max(1, DEFORM_CANDIDATE_BUDGET // self.candidate_count())
        for first in range(0, t.size, chunk):
            rows = slice(first, first + chunk)
            cands = self.preimages(o[rows] + t[rows, None] * d[rows])
            gap = _norm(cands - target[rows, None, :])
            pick = np.argmin(np.where(np.isnan(gap), np.inf, gap), axis=1)
            points[rows] = cands[np.arange(cands.shape[0]), pick]
        value = np.full(t.size, np.nan)
        ok = np.isfinite(points).all(axis=1)
        if ok.any():
            value[ok] = self.surface.value(points[ok])
        return value, points

    def _first_subinterval(self, o, d, ta, tb, fa, fb, pa, pb, stats):
        """Shrink brackets longer than the default sampling step to their first sign change.

        A coarse ``step_fraction`` leaves brackets whose preimage is long enough to hold
        several roots, of which regula falsi would find any: such a bracket is sampled at the
        default step (DEFORM_STEP_FRACTION·size of preimage) and replaced by its first
        sub-interval with a sign change, so the nearest root is refined.
        """
        length = _norm(pb - pa)
        parts = np.ceil(length / (DEFORM_STEP_FRACTION * self.size))
        parts = np.where(np.isfinite(parts), np.clip(parts, 1, DEFORM_MAX_STEPS), 1).astype(int)
        split = np.flatnonzero(parts > 1)
        if split.size == 0:
            return ta, tb, fa, fb, pa, pb
        counts = parts[split] - 1
        row = np.repeat(split, counts)
        j = np.arange(row.size) - np.repeat(np.cumsum(counts) - counts, counts) + 1
        t = ta[row] + (tb - ta)[row] * (j / parts[row])
        value, points = self._follow(o[row], d[row], t, ta[row], tb[row], pa[row], pb[row])
        if stats is not None:
            stats.evaluations += int(row.size)
        # Per bracket, the first interior sample whose sign differs from g(ta) (NaN: skipped).
        with np.errstate(invalid="ignore"):
            flips = (value == 0.0) | (np.sign(value) == -np.sign(fa[row]))
        first = np.full(ta.size, -1)
        candidates = np.flatnonzero(flips)
        order = candidates[np.lexsort((j[candidates], row[candidates]))]
        firsts = (
            order[np.concatenate([[True], row[order][1:] != row[order][:-1]])]
            if order.size
            else order
        )
        first[row[firsts]] = firsts
        ta, tb, fa, fb, pa, pb = ta.copy(), tb.copy(), fa.copy(), fb.copy(), pa.copy(), pb.copy()
        # The new bracket: from the sample before the first flip to the flip.
        done = first >= 0
        at = first[done]
        rows = np.flatnonzero(done)
        previous = np.where(j[at] > 1, at - 1, -1)
        has_previous = (previous >= 0) & np.isfinite(value[np.maximum(previous, 0)])
        tb[rows], fb[rows], pb[rows] = t[at], value[at], points[at]
        p_rows, p_at = rows[has_previous], previous[has_previous]
        ta[p_rows], fa[p_rows], pa[p_rows] = t[p_at], value[p_at], points[p_at]
        return ta, tb, fa, fb, pa, pb

    def _illinois(self, o, d, ta, tb, fa, fb, pa, pb, tolerance, stats):
        """Illinois regula falsi (Dowell and Jarratt 1971) on brackets [ta, tb] of g.

        Each step takes the secant point, kept at least half the tolerance inside the bracket
        (so the bracket closes to the tolerance from both sides), and halves the value of an
        end kept twice in a row. Returns the final (ta, tb) and whether it closed (a step that
        left the branch, g NaN, gives up: the caller drops that bracket). The curve is followed
        by ``_follow`` from the bracket's end preimages ``pa``, ``pb`` (n, 3), returned updated.
        """
        ta, tb, fa, fb, pa, pb = ta.copy(), tb.copy(), fa.copy(), fb.copy(), pa.copy(), pb.copy()
        closed = np.ones(ta.size, dtype=bool)
        kept = np.zeros(ta.size, dtype=np.int64)  # −1: a kept last step, +1: b kept
        floor = 8.0 * np.finfo(float).eps * np.maximum(np.abs(ta), np.abs(tb))
        tolerance = np.maximum(tolerance, floor)
        reach = self.relative_tolerance * self.size
        exact = fa == 0.0
        tb[exact] = ta[exact]
        exact = fb == 0.0
        ta[exact] = tb[exact]
        for _ in range(DEFORM_MAX_REFINEMENTS):
            # Closed when the bracket's preimage is shorter than relative_tolerance·size (the
            # march's criterion), or its t-range is at the rounding of t.
            preimage = _norm(pb - pa)
            rows = np.flatnonzero(closed & (tb - ta > floor) & ~(preimage <= reach))
            if rows.size == 0:
                break
            A, B, FA, FB = ta[rows], tb[rows], fa[rows], fb[rows]
            # The t-length of the tolerance at the bracket's own speed.
            with np.errstate(divide="ignore", invalid="ignore"):
                local = (B - A) * reach / preimage[rows]
            local = np.where(
                np.isfinite(local), np.minimum(local, tolerance[rows]), tolerance[rows]
            )
            margin = np.minimum(0.5 * local, 0.25 * (B - A))
            with np.errstate(divide="ignore", invalid="ignore"):
                x = (A * FB - B * FA) / (FB - FA)
            x = np.where(np.isfinite(x), x, 0.5 * (A + B))
            x = np.clip(x, A + margin, B - margin)
            fx, px = self._follow(o[rows], d[rows], x, A, B, pa[rows], pb[rows])
            if stats is not None:
                stats.evaluations += int(rows.size)
            lost = np.isnan(fx)
            closed[rows[lost]] = False
            zero = fx == 0.0
            move_a = ~lost & ~zero & (np.sign(fx) == np.sign(FA))
            move_b = ~lost & ~zero & ~move_a
            # Illinois: an end kept twice in a row has its value halved.
            fb[rows] = np.where(move_a & (kept[rows] == 1), 0.5 * FB, FB)
            fa[rows] = np.where(move_b & (kept[rows] == -1), 0.5 * FA, FA)
            ta[rows] = np.where(move_a | zero, x, A)
            fa[rows] = np.where(move_a, fx, fa[rows])
            tb[rows] = np.where(move_b | zero, x, B)
            fb[rows] = np.where(move_b, fx, fb[rows])
            pa[rows] = np.where((move_a | zero)[:, None], px, pa[rows])
            pb[rows] = np.where((move_b | zero)[:, None], px, pb[rows])
            kept[rows] = np.where(move_a, 1, np.where(move_b, -1, 0))
        return ta, tb, pa, pb, closed

    def _store_roots(self, result, seg, o, d, ta, tb, pa, pb, tolerance):
        """Exact hit of S on the chord of each final bracket; keep the nearest per segment.

        The chord's exact intersection with S (S's own solver and error bound) gives the point,
        as the march's last chord does. A bracket closed on an exact zero of g (no chord) is
        widened to ``tolerance``; a chord that misses S (computed signs of g at a graze, where
        S's own solver sees no crossing) is widened 4× at a time around the bracket until it
        hits, as the march keeps its last hitting chord; the reported width is the chord's.
        """
        if seg.size == 0:
            return
        count = ta.size
        middle = 0.5 * (ta + tb)
        # A bracket closed on an exact zero of g (width at the rounding of t) has no chord.
        degenerate = tb - ta <= 16.0 * np.finfo(float).eps * np.maximum(np.abs(ta), np.abs(tb))
        lo = np.where(degenerate, middle - 0.5 * tolerance, ta)
        hi = np.where(degenerate, middle + 0.5 * tolerance, tb)
        t_hit = np.full(count, np.inf)
        width = np.full(count, np.inf)
        local_error = np.zeros(count)
        fields = {
            "point": np.full((count, 3), np.nan),
            "normal": np.full((count, 3), np.nan),
            "uv": np.full((count, 2), np.nan),
            "part": np.full(count, -1, dtype=np.int64),
        }
        todo = np.arange(count)
        for _ in range(DEFORM_CHORD_WIDENINGS + 1):
            if todo.size == 0:
                break
            _, start = self._follow(
                o[todo], d[todo], lo[todo], ta[todo], tb[todo], pa[todo], pb[todo]
            )
            _, end = self._follow(
                o[todo], d[todo], hi[todo], ta[todo], tb[todo], pa[todo], pb[todo]
            )
            tau, local = self._chords(start, end)
            got = np.isfinite(tau)
            rows = todo[got]
            t_hit[rows] = lo[rows] + tau[got] * (hi[rows] - lo[rows])
            width[rows] = (hi - lo)[rows]
            local_error[rows] = local.error[got]
            for field in fields:
                fields[field][rows] = getattr(local, field)[got]
            todo = todo[~got]
            grow = 2.0 * (hi[todo] - lo[todo])
            lo[todo], hi[todo] = middle[todo] - grow, middle[todo] + grow
        found = np.isfinite(t_hit)
        seg, t_hit = seg[found], t_hit[found]
        order = np.lexsort((t_hit, seg))
        first = np.ones(order.size, dtype=bool)
        first[1:] = seg[order][1:] != seg[order][:-1]
        pick = order[first]
        pick = pick[t_hit[pick] < result["t"][seg[pick]]]
        rows = seg[pick]
        result["t"][rows] = t_hit[pick]
        result["width"][rows] = width[found][pick]
        result["local_error"][rows] = local_error[found][pick]
        for field in fields:
            result[field][rows] = fields[field][found][pick]

    def _clip(self, origins, directions, t_min, t_max):
        """Ray parameters [t_lo, t_hi) inside the deformed local bounds (slab test)."""
        lo, hi = self._deformed_lo, self._deformed_hi
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / directions
            near = (lo - origins) * inv
            far = (hi - origins) * inv
        t0 = np.where(np.isnan(near), -np.inf, np.minimum(near, far))
        t1 = np.where(np.isnan(far), np.inf, np.maximum(near, far))
        # A zero direction component outside the slab gives ±inf pairs that exclude the ray.
        parallel = directions == 0.0
        outside = parallel & ((origins < lo) | (origins > hi))
        t0 = np.where(outside, np.inf, np.where(parallel, -np.inf, t0))
        t1 = np.where(outside, -np.inf, np.where(parallel, np.inf, t1))
        return np.maximum(t0.max(axis=1), t_min), np.minimum(t1.min(axis=1), t_max)

    def _speed(self, cands, directions):
        """|J⁻¹·d| per candidate preimage, (n, K); inf where the candidate is invalid."""
        n, k = cands.shape[:2]
        valid = np.isfinite(cands).all(axis=2)
        speed = np.full((n, k), np.inf)
        if valid.any():
            points = cands[valid]
            jac = self.local_jacobian(points)
            d = np.broadcast_to(directions[:, None, :], (n, k, 3))[valid]
            with np.errstate(all="ignore"):
                try:
                    moved = np.linalg.solve(jac, d[:, :, None])[:, :, 0]
                except np.linalg.LinAlgError:
                    moved = np.stack(
                        [np.linalg.lstsq(j, v, rcond=None)[0] for j, v in zip(jac, d, strict=True)]
                    )
            speed[valid] = np.where(np.isfinite(_norm(moved)), _norm(moved), np.inf)
        return speed

    def _chords(self, starts, ends):
        """Exact hits of S on chords starts → ends (M, 3): (τ in [0, 1), local Hits)."""
        directions = ends - starts
        ok = (
            np.isfinite(starts).all(axis=1)
            & np.isfinite(ends).all(axis=1)
            & np.any(directions != 0.0, axis=1)
        )
        tau = np.full(starts.shape[0], np.inf)
        local = Hits.misses(starts.shape[0])
        if ok.any():
            sub = self.surface.intersect(
                Rays._trusted(starts[ok], directions[ok], np.zeros(ok.sum()), np.ones(ok.sum()))
            )
            tau[ok] = sub.t
            for field in ("t", "point", "normal", "uv", "part", "error"):
                getattr(local, field)[ok] = getattr(sub, field)
        return tau, local

    def _march(self, origins, directions, t_lo, t_hi):
        """The first crossing of S by the preimage curves on [t_lo, t_hi], by exact chords.

        Every preimage branch is followed front to back; each step's chord between a branch's
        two samples is intersected exactly with S (the chord of a smooth curve is within
        ``step_fraction``·size of it), also across folds and the limit planes:

        1. The step: no branch's preimage moves more than ``step_fraction``·size (its speed
           |J⁻¹·d| at the step's start).
        2. Each current candidate is linked to its next one, the same branch (``_link_branches``).
        3. A chord that straddles a limit plane is split at the crossing (``_split_at_limits``).
        4. The chord candidates: both halves, and the chords of branches born or dying inside
           the step (``_chord_candidates``).
        5. The first chord hit of each row brackets its crossing; the other rows step on.
        6. The brackets are refined (``_refine``).

        Parameters
        ----------
        origins, directions : (n, 3) float
            The rays in the deformed local frame.
        t_lo, t_hi : (n,) float
            The intervals to march.

        Returns
        -------
        dict
            The per-row result (``_empty_result``), misses where no chord meets S.
        """
        n = origins.shape[0]
        size = self.size
        result = _empty_result(n)
        fraction = self.step_fraction
        fallback = fraction * float(np.max(self._deformed_hi - self._deformed_lo))
        t_cur = t_lo.copy()
        active = np.arange(n)
        cur = self.preimages(origins + t_cur[:, None] * directions)
        brackets = []
        for _ in range(DEFORM_MAX_STEPS):
            if active.size == 0:
                break
            o, d = origins[active], directions[active]
            # 1. The step: no branch's preimage moves more than step_fraction·size.
            speed = self._speed(cur, d)
            best = speed.max(axis=1, where=np.isfinite(speed), initial=0.0)
            step = np.where(
                best > 0.0, fraction * size / np.where(best > 0, best, 1), fallback / _norm(d)
            )
            t_next = np.minimum(t_cur + step, t_hi[active])
            nxt = self.preimages(o + t_next[:, None] * d)
            speed_next = self._speed(nxt, d)
            # 2. Each current candidate linked to its next one (the same branch).
            partner, linked, ends = self._link_branches(cur, nxt, speed, speed_next, t_cur, t_next)
            m, k = partner.shape
            # 3. Chords split where they straddle a limit plane.
            t0 = np.broadcast_to(t_cur[:, None], (m, k)).copy()
            t1 = np.broadcast_to(t_next[:, None], (m, k)).copy()
            tk, pk, linked, straddle, ends = self._split_at_limits(o, d, t0, t1, cur, ends, linked)
            # 4. The chord candidates of every (row, branch).
            t_all, t_left, t_right, p_left, p_right = self._chord_candidates(
                o, d, t_cur, t_next, t0, t1, tk, cur, nxt, pk, ends, straddle, partner, linked
            )
            # 5. The first chord hit of each row brackets its crossing; the rest step on.
            flat = t_all.reshape(m, -1)
            first = np.argmin(flat, axis=1)
            r = np.arange(m)
            hit = np.isfinite(flat[r, first])
            if hit.any():
                h = np.flatnonzero(hit)
                b, c = np.divmod(first[h], 4)
                brackets.append(
                    (
                        active[h],
                        t_left[h, b, c],
                        t_right[h, b, c],
                        p_left[h, b, c],
                        p_right[h, b, c],
                    )
                )
            keep = ~hit & (t_next < t_hi[active])
            active, t_cur, cur = active[keep], t_next[keep], nxt[keep]
        # 6. The brackets refined.
        for index, tl, tr, pl, pr in brackets:
            self._refine(result, index, origins[index], directions[index], tl, tr, pl, pr)
        return result

    def _link_branches(self, cur, nxt, speed, speed_next, t_cur, t_next):
        """Link each current candidate to its next one on the same branch.

        Each current candidate is paired with its nearest next candidate, and keeps its own
        index where that is continuous too (near a fold two branches are closer to each other
        than a step, and the nearest partner would jump between them).

        Parameters
        ----------
        cur, nxt : (m, K, 3) float
            The candidates at the step's start and end (NaN: invalid).
        speed, speed_next : (m, K) float
            Their speeds |J⁻¹·d| (inf where invalid).
        t_cur, t_next : (m,) float
            The step's ends.

        Returns
        -------
        partner : (m, K) int
            The next candidate of each current one.
        linked : (m, K) bool
            Where the pair is continuous (moved no more than the speeds allow).
        ends : (m, K, 3) float
            The linked next candidates, NaN where unlinked.
        """
        size = self.size
        # Pair each current candidate with its nearest next candidate (same branch).
        # (the (m, K, K) distances in bounded chunks: a bend has K ≈ angle/π)
        partner, distance = _nearest_candidates(cur, nxt)
        m, k = partner.shape
        rows = np.arange(m)[:, None]
        predicted = (t_next - t_cur)[:, None] * np.maximum(
            np.where(np.isfinite(speed), speed, 0.0),
            np.where(np.isfinite(speed_next), speed_next, 0.0)[rows, partner],
        )
        # The slack for a zero predicted move is the fixed DEFORM_RELATIVE_TOLERANCE, not the
        # chosen refinement tolerance: branch continuity is not an accuracy choice.
        linked = distance <= DEFORM_CONTINUITY * predicted + DEFORM_RELATIVE_TOLERANCE * size
        # A candidate keeps its own index (the same preimage formula, so the same branch)
        # when that is continuous too: near a fold two branches are closer to each other
        # than a step, and the nearest partner would jump between them.
        own = np.broadcast_to(np.arange(k)[None, :], (m, k))
        with np.errstate(invalid="ignore"):
            own_distance = _norm(cur - nxt)
        own_distance = np.where(np.isnan(own_distance), np.inf, own_distance)
        own_predicted = (t_next - t_cur)[:, None] * np.maximum(
            np.where(np.isfinite(speed), speed, 0.0),
            np.where(np.isfinite(speed_next), speed_next, 0.0),
        )
        keep_own = own_distance <= (
            DEFORM_CONTINUITY * own_predicted + DEFORM_RELATIVE_TOLERANCE * size
        )
        partner = np.where(keep_own, own, partner)
        linked = linked | keep_own
        ends = np.where(linked[:, :, None], nxt[rows, partner], np.nan)
        return partner, linked, ends

    def _split_at_limits(self, o, d, t0, t1, cur, ends, linked):
        """Split the chords that straddle a limit plane at the crossing.

        D's Jacobian jumps at the limit planes, so a chord must not straddle one: the crossing
        is found by bisection in t (``_kink``).

        Parameters
        ----------
        o, d : (m, 3) float
        t0, t1 : (m, K) float
            Each chord's ends in t.
        cur, ends : (m, K, 3) float
            Its ends' preimages.
        linked : (m, K) bool

        Returns
        -------
        tk : (m, K) float
            Where each chord is split (t1 where it is not).
        pk : (m, K, 3) float
            The preimage there.
        linked, straddle : (m, K) bool
            Updated: a branch with no point at the crossing is unlinked (a death and a birth).
        ends : (m, K, 3) float
            NaN where unlinked so.
        """
        m, k = linked.shape
        # Chords must not straddle a limit plane (D's Jacobian jumps there): split them at
        # the crossing, found by bisection in t.
        tk, pk = t1.copy(), ends.copy()
        straddle = linked & np.any(
            self.region(cur.reshape(-1, 3)) != self.region(ends.reshape(-1, 3)), axis=1
        ).reshape(m, k)
        if straddle.any():
            i, j = np.nonzero(straddle)
            tk[i, j], pk[i, j] = self._kink(o[i], d[i], t0[i, j], t1[i, j], cur[i, j], ends[i, j])
            # Between the two sides the ray may pass points with no preimage at all (a bend
            # does not cover all of space): then the branch ends inside this step and another
            # begins, and the kink search finds no point. Treat them as a death and a birth
            # (below), which bisect each branch's own end, so a crossing just before the gap
            # is not stepped over (found by stability category 10).
            lost = straddle & ~np.isfinite(pk).all(axis=2)
            if lost.any():
                linked = linked & ~lost
                straddle = straddle & ~lost
                ends = np.where(lost[:, :, None], np.nan, ends)
                pk = np.where(lost[:, :, None], np.nan, pk)
                tk = np.where(lost, t1, tk)
        return tk, pk, linked, straddle, ends

    def _chord_candidates(
        self, o, d, t_cur, t_next, t0, t1, tk, cur, nxt, pk, ends, straddle, partner, linked
    ):
        """The chord hits of every (row, branch) of a step, with their brackets.

        Four candidates per (row, branch): the chord's first half (to the limit crossing or
        the end), its second half, and the chords of a branch born or dying in the step
        (``_born_and_dying``).

        Parameters
        ----------
        o, d : (m, 3) float
        t_cur, t_next : (m,) float
            The step's ends.
        t0, t1, tk : (m, K) float
            Each chord's ends and split point (``_split_at_limits``).
        cur, nxt, pk, ends : (m, K, 3) float
            The candidates at the step's ends, at the split, and the linked ends.
        straddle : (m, K) bool
        partner : (m, K) int
        linked : (m, K) bool

        Returns
        -------
        t_all : (m, K, 4) float
            The hit's t of each candidate, inf where none.
        t_left, t_right : (m, K, 4) float
        p_left, p_right : (m, K, 4, 3) float
            Each candidate's bracket and its ends' preimages.
        """
        m, k = linked.shape
        tau_a, _ = self._chords(cur.reshape(-1, 3), pk.reshape(-1, 3))
        tau_b, _ = self._chords(
            pk.reshape(-1, 3), np.where(straddle[:, :, None], ends, np.nan).reshape(-1, 3)
        )
        tau_a, tau_b = tau_a.reshape(m, k), tau_b.reshape(m, k)
        with np.errstate(invalid="ignore"):
            t_a = np.where(np.isfinite(tau_a), t0 + tau_a * (tk - t0), np.inf)
            t_b = np.where(np.isfinite(tau_b), tk + tau_b * (t1 - tk), np.inf)
        # Chord candidates per (row, branch): [first half, second half, born, dying], each
        # with its bracket (t_left, t_right, p_left, p_right).
        t_all = np.stack([t_a, t_b, np.full((m, k), np.inf), np.full((m, k), np.inf)], 2)
        t_left = np.stack([t0, tk, t0, t0], 2)
        t_right = np.stack([tk, t1, t1, t1], 2)
        p_left = np.stack([cur, pk, cur, cur], 2)
        p_right = np.stack([pk, ends, nxt, nxt], 2)
        self._born_and_dying(
            o,
            d,
            t_cur,
            t_next,
            cur,
            nxt,
            partner,
            linked,
            t_all,
            t_left,
            t_right,
            p_left,
            p_right,
        )
        return t_all, t_left, t_right, p_left, p_right

    def _born_and_dying(
        self,
        origins,
        directions,
        t_cur,
        t_next,
        cur,
        nxt,
        partner,
        linked,
        t_all,
        t_left,
        t_right,
        p_left,
        p_right,
    ):
        """Chords of preimage branches that begin or end inside a step (written in place).

        Where D folds (a bend's points beyond its centre, k·r > 1, or its tails overlapping the
        bent part), preimage branches appear and vanish in pairs along the ray. A branch born
        between two samples has no chord from the previous sample, one that dies none to the
        next: bisect t for the instant its candidate appears (disappears) and add the chord from
        (to) there, so a hit just after a birth or just before a death is not stepped over.
        """
        m, k = linked.shape
        valid_cur = np.isfinite(cur).all(axis=2)
        valid_nxt = np.isfinite(nxt).all(axis=2)
        partnered = np.zeros((m, k), dtype=bool)
        i, j = np.nonzero(linked)
        partnered[i, partner[i, j]] = True
        for column, events in (
            (2, valid_nxt & ~partnered & ~valid_cur),
            (3, valid_cur & ~linked & ~valid_nxt),
        ):
            i, j = np.nonzero(events)
            if i.size == 0:
                continue
            born = column == 2
            # Bisect [t_invalid, t_valid] on the validity of candidate j.
            t_bad = np.where(born, t_cur[i], t_next[i])
            t_good = np.where(born, t_next[i], t_cur[i])
            p_good = nxt[i, j] if born else cur[i, j]
            t_good, p_good = self._bisect_validity(origins, directions, i, j, t_bad, t_good, p_good)
            if born:
                starts, ends, tl, tr = p_good, nxt[i, j], t_good, t_next[i]
            else:
                starts, ends, tl, tr = cur[i, j], p_good, t_cur[i], t_good
            tau, _ = self._chords(starts, ends)
            found = np.isfinite(tau)
            i, j, tl, tr, tau = i[found], j[found], tl[found], tr[found], tau[found]
            t_all[i, j, column] = tl + tau * (tr - tl)
            t_left[i, j, column], t_right[i, j, column] = tl, tr
            p_left[i, j, column], p_right[i, j, column] = starts[found], ends[found]

    def _bisect_validity(self, origins, directions, i, j, t_bad, t_good, p_good):
        """Bisect t between where candidate j of row i is invalid and where it is valid.

        Parameters
        ----------
        origins, directions : (m, 3) float
        i, j : (P,) int
            The rows and candidate indices.
        t_bad, t_good : (P,) float
            Where the candidate is invalid and valid.
        p_good : (P, 3) float
            The valid candidate at ``t_good``.

        Returns
        -------
        t_good : (P,) float
            The valid end, within ``relative_tolerance`` of the change (or after
            ``DEFORM_MAX_REFINEMENTS`` halvings).
        p_good : (P, 3) float
            The candidate there.
        """
        for _ in range(DEFORM_MAX_REFINEMENTS):
            tm = 0.5 * (t_bad + t_good)
            pm = self.preimages(origins[i] + tm[:, None] * directions[i])[np.arange(i.size), j]
            ok = np.isfinite(pm).all(axis=1)
            t_good, p_good = np.where(ok, tm, t_good), np.where(ok[:, None], pm, p_good)
            t_bad = np.where(ok, t_bad, tm)
            if np.all(
                np.abs(t_good - t_bad) <= self.relative_tolerance * np.maximum(np.abs(t_good), 1.0)
            ):
                break
        return t_good, p_good

    def region(self, points: ArrayLike) -> np.ndarray:
        """The region signature of undeformed points: one limit side per deformation.

        Parameters
        ----------
        points : (N, 3) float
            Undeformed local points.

        Returns
        -------
        (N, L) int
            A column of zeros, then each deformation's :meth:`SimpleDeform.region` of the point it
            receives.
        """
        points = np.asarray(points, dtype=np.float64)
        columns = [np.zeros(points.shape[0], dtype=np.int64)]
        for deformation in self.deformations:
            columns.append(deformation.region(points))
            points = deformation.apply(points)
        return np.stack(columns, axis=1)

    def _kink(self, origins, directions, tl, tr, pl, pr):
        """Where the preimage curve crosses a limit plane between tl and tr: (t, point)."""
        side = self.region(pl)
        for _ in range(DEFORM_MAX_REFINEMENTS):
            tm = 0.5 * (tl + tr)
            cands = self.preimages(origins + tm[:, None] * directions)
            gap = _norm(cands - (0.5 * (pl + pr))[:, None, :])
            pick = np.argmin(np.where(np.isnan(gap), np.inf, gap), axis=1)
            pm = cands[np.arange(tm.size), pick]
            same = np.all(self.region(pm) == side, axis=1)
            tl, pl = np.where(same, tm, tl), np.where(same[:, None], pm, pl)
            tr, pr = np.where(same, tr, tm), np.where(same[:, None], pr, pm)
        return tr, pr

    def _refine(self, result, index, origins, directions, tl, tr, pl, pr):
        """Halve bracketing chords down to the tolerance; store the last chord's exact hit."""
        tolerance = self.relative_tolerance * self.size
        tau, local = self._chords(pl, pr)
        open_ = np.ones(index.size, dtype=bool)
        for _ in range(DEFORM_MAX_REFINEMENTS):
            open_ &= _norm(pr - pl) > tolerance
            rows = np.flatnonzero(open_)
            if rows.size == 0:
                break
            tm = 0.5 * (tl[rows] + tr[rows])
            cands = self.preimages(origins[rows] + tm[:, None] * directions[rows])
            middle = 0.5 * (pl[rows] + pr[rows])
            gap = _norm(cands - middle[:, None, :])
            gap = np.where(np.isnan(gap), np.inf, gap)
            pick = np.argmin(gap, axis=1)
            pm = cands[np.arange(rows.size), pick]
            tau_a, hits_a = self._chords(pl[rows], pm)
            tau_b, hits_b = self._chords(pm, pr[rows])
            in_a, in_b = np.isfinite(tau_a), np.isfinite(tau_b) & ~np.isfinite(tau_a)
            a_rows, b_rows = rows[in_a], rows[in_b]
            tr[a_rows], pr[a_rows], tau[a_rows] = tm[in_a], pm[in_a], tau_a[in_a]
            tl[b_rows], pl[b_rows], tau[b_rows] = tm[in_b], pm[in_b], tau_b[in_b]
            for field in ("point", "normal", "uv", "part", "error"):
                getattr(local, field)[a_rows] = getattr(hits_a, field)[in_a]
                getattr(local, field)[b_rows] = getattr(hits_b, field)[in_b]
            open_[rows[~(in_a | in_b)]] = False  # the curve grazes: keep the last hit
        result["t"][index] = tl + tau * (tr - tl)
        result["width"][index] = tr - tl
        result["local_error"][index] = local.error
        for field in ("point", "normal", "uv", "part"):
            result[field][index] = getattr(local, field)
