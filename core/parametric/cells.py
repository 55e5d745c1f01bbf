"""Cells of a parametric surface with guaranteed bounds, and the rays that may meet them.

The domain (per patch for a patch set) is split into a grid of cells [u₀, u₁] × [v₀, v₁]
(``seed_resolution`` cells per patch). Each cell gets bounds PROVEN to contain its piece of
the surface, computed from bounds of the partials over the cell (``ParametricSurface.
_partial_bounds``: interval evaluation of the analytic partials, or the convex hull of a
Bézier piece's derivative control points):

* **box**: for every point, P(u, v) − P(c) = ∫ P_u(s, v_c) ds + ∫ P_v(u, s) ds along the
  L-shaped path from the centre c = (u_c, v_c) (first along u, then along v, inside the cell),
  so per coordinate k, |P_k(u, v) − P_k(c)| ≤ max|∂P_k/∂u|·Δu/2 + max|∂P_k/∂v|·Δv/2, the
  maxima over the cell. Bézier pieces use the convex hull of their control points instead.
* **sphere**: |P(u, v) − P(c)| ≤ ρ, the smaller of the box half-diagonal and
  max|P_u|·Δu/2 + max|P_v|·Δv/2.
* **slab**: for the unit normal n at the centre, |n·(P(u, v) − P(c))| ≤ δ = max|n·P_u|·Δu/2 +
  max|n·P_v|·Δv/2 (the same path; n·P_u vanishes at the centre, so δ is second order in the
  cell size). Bézier pieces: δ = max |n·(C − P(c))| over their control points C.
* **cones**: sin θ, θ the angle between n and the normal directions ∂P/∂u × ∂P/∂v of the
  piece, and sin θ_wide for the cell widened by ``PARAMETRIC_CELL_WIDE`` cells on every side.
  A proven bound (``_cone``, from the partials' boxes) exists but is 2–4× too wide to be of
  use; the cones used are the largest angle to normals sampled on a 3 × 3 grid, times
  ``PARAMETRIC_CONE_SAFETY``, capped by the proven one for the cell's own cone. They are
  therefore a measured heuristic, not a proof (the no-lost-hit test checks them); 1 where a
  normal reaches 90° (poles, collapsed edges).

A ray meets a cell's piece only inside the sphere and the slab, which gives the t-range
[t_lo, t_hi] of any root in it (``pair_test``): that, and the boxes, are proofs. When
|n·d̂| > sin θ the ray's signed distance to the tangent plane minus the piece's height is
monotone along the ray (the piece is a graph over the plane of n with slope at most tan θ), so
the ray meets the piece at most once: a root that Newton finds inside the cell is the cell's
only one. Pairs with |n·d̂| ≤ sin θ are *grazing*; likewise for the widened cell and θ_wide.

Each bound is evaluated in float64 and widened by γ(CELL_ROUNDINGS) of the coordinates'
magnitude to cover its own rounding. ``CellGrid.candidates`` finds the cells each ray's box
test passes with a ``core.accel.BVH`` over the cells' boxes, then applies the sphere and slab
(``pair_test``) to those pairs.

Why a BVH over the cells: the first version tested every ray against blocks of 4 × 4 cells
densely, then broadcast over each block's cells; that was cheap for a few dozen blocks, but the
seed grids grew for the no-lost-hits guarantee (the torus has 96 × 48 cells) and the dense
level took about 70 % of a torus intersection. Measured in one process on the same rays (same
hits): 30k rays on the torus 1.20 s → 0.79 s and on the teapot 6.4 s → 3.3 s against a BVH over
the blocks, and 6.3 s → 2.9 s (50k torus rays) for the blocks' BVH against the dense level.
"""

import numpy as np

from ..accel.bvh import BVH
from ..tolerances import (
    PARAMETRIC_CELL_WIDE,
    PARAMETRIC_CONE_SAFETY,
    PARAMETRIC_CONE_SINGULAR,
    gamma,
)
from .bezier import _hull_partial_bounds, sampled_partials

#: Roundings covered by the widening of every cell bound (box, sphere, slab): the interval
#: evaluation of a family's partials (a few dozen operations) and the bound's own sums.
CELL_ROUNDINGS = 64

#: Normals sampled per parameter for a cell's cone (corners, edge midpoints and the centre).
_CONE_SAMPLES = 3


def _unit(vectors):
    length = np.sqrt(np.einsum("...i,...i->...", vectors, vectors))
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = vectors / length[..., None]
    bad = ~(length > 0.0) | ~np.isfinite(unit).all(axis=-1)
    if bad.any():
        unit[bad] = np.array([0.0, 0.0, 1.0])
    return unit, length


def _sampled_cone(surface, normal, u0, u1, v0, v1, part):
    """The sine of PARAMETRIC_CONE_SAFETY × the largest sampled angle to the normal, (M,).

    The angle is between n and the unit normals sampled on a 3 × 3 grid of each cell
    [u0, u1] × [v0, v1]; 1 where a sampled normal is 90° or more away. Samples where
    ∂P/∂u × ∂P/∂v vanishes (poles) are skipped.
    """
    s = np.linspace(0.0, 1.0, _CONE_SAMPLES)
    uu = u0[:, None, None] + (u1 - u0)[:, None, None] * s[None, :, None]
    vv = v0[:, None, None] + (v1 - v0)[:, None, None] * s[None, None, :]
    uu, vv = np.broadcast_arrays(uu, vv)
    pp = None if part is None else np.broadcast_to(np.asarray(part)[:, None, None], uu.shape)
    _, p_u, p_v = surface._evaluate(
        uu.reshape(-1), vv.reshape(-1), None if pp is None else pp.reshape(-1)
    )
    samples = _CONE_SAMPLES * _CONE_SAMPLES
    return _cone_of(normal, p_u.reshape(u0.size, samples, 3), p_v.reshape(u0.size, samples, 3))


def _cone_of(normal, p_u, p_v):
    """The sampled cone of ``_sampled_cone`` from partials (M, K, 3) at K samples per cell."""
    cross = np.cross(p_u, p_v)
    length = np.linalg.norm(cross, axis=2)
    scale = np.linalg.norm(p_u, axis=2) * np.linalg.norm(p_v, axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        cosine = np.einsum("mki,mi->mk", cross, normal) / length
    cosine = np.where(length > PARAMETRIC_CONE_SINGULAR * scale, cosine, 1.0)
    angle = np.arccos(np.clip(cosine.min(axis=1), -1.0, 1.0)) * PARAMETRIC_CONE_SAFETY
    return np.where(angle < 0.5 * np.pi, np.sin(np.minimum(angle, 0.5 * np.pi)), 1.0)


def _cone(a, b, n, pu_box, pv_box, margin):
    """The sine of a bound on the angle between n and every normal of the cell, (M,).

    The normals are ∂P/∂u × ∂P/∂v with the partials in the given boxes; 1 where the bound
    reaches 90°.

    With a = P_u(c), b = P_v(c) (so n ∝ a × b) and E_u = P_u − a, E_v = P_v − b over the cell,
    N = a × b + a × E_v + E_u × b + E_u × E_v. Its part along n is at least
    |a × b| − max|E_v·(n × a)| − max|E_u·(b × n)| − |E_u|·|E_v|, and its part across n (only the
    n-components of E_u and E_v turn a × E_v and E_u × b out of the n direction) at most
    |a|·max|n·E_v| + |b|·max|n·E_u| + |E_u|·|E_v|, the maxima over the boxes (``_box_dot``).
    tan θ ≤ across / along.
    """
    (u_lo, u_hi), (v_lo, v_hi) = pu_box, pv_box
    e_u = (u_lo - a, u_hi - a)
    e_v = (v_lo - b, v_hi - b)
    size_eu = np.linalg.norm(np.maximum(np.abs(e_u[0]), np.abs(e_u[1])), axis=1)
    size_ev = np.linalg.norm(np.maximum(np.abs(e_v[0]), np.abs(e_v[1])), axis=1)

    def most(vector, box):
        low, high = _box_dot(vector, *box)
        return np.maximum(np.abs(low), np.abs(high))

    n_cross_a, b_cross_n = np.cross(n, a), np.cross(b, n)
    along = (
        np.linalg.norm(np.cross(a, b), axis=1)
        - most(n_cross_a, e_v)
        - most(b_cross_n, e_u)
        - size_eu * size_ev
    )
    across = (
        np.linalg.norm(a, axis=1) * most(n, e_v)
        + np.linalg.norm(b, axis=1) * most(n, e_u)
        + size_eu * size_ev
    )
    # Rounding of these sums, relative to the terms' magnitude.
    scale = (np.linalg.norm(a, axis=1) + size_eu) * (np.linalg.norm(b, axis=1) + size_ev)
    along = along - gamma(CELL_ROUNDINGS) * scale
    across = across + gamma(CELL_ROUNDINGS) * scale
    with np.errstate(invalid="ignore", divide="ignore"):
        tangent = across / along
        sine = tangent / np.sqrt(1.0 + tangent * tangent)
    return np.where((along > 0.0) & np.isfinite(sine), np.minimum(sine, 1.0), 1.0)


def _box_dot(n, lo, hi):
    """Range of n·x over the box [lo, hi] (per row): (low (M,), high (M,))."""
    a, b = n * lo, n * hi
    return np.minimum(a, b).sum(axis=-1), np.maximum(a, b).sum(axis=-1)


#: The arrays of ``Cells`` made before the normal cones (those ``select`` filters).
_BOUND_FIELDS = (
    "part",
    "u0",
    "u1",
    "v0",
    "v1",
    "level",
    "centre",
    "normal",
    "lo",
    "hi",
    "rho",
    "delta",
    "hole",
)


class Cells:
    """Arrays describing M cells: parameters and guaranteed bounds (see the module docstring).

    Attributes
    ----------
    part : (M,) int
    u0, u1, v0, v1 : (M,) float
    level : (M,) int
        Subdivisions below the base grid.
    centre, normal : (M, 3) float
        P at the cell's centre, and the unit normal there (any unit vector where singular).
    rho, delta, sin_cone : (M,) float
        Sphere radius, slab half-thickness, sine of the normal cone's half-angle.
    lo, hi : (M, 3) float
        Box.
    hole : (M,) bool
        The centre lies in a hole of the surface (P is NaN there): the bounds are the
        surface's enclosure of the piece (``_cell_enclosure``), with no slab and a full cone.

    Parameters
    ----------
    surface : ParametricSurface
    part : (M,) int
        Part (patch) of each cell.
    u0, u1, v0, v1 : (M,) float
        The cells' parameter rectangles.
    level : (M,) int
        Subdivisions below the base grid.
    size : float
        Magnitude of the surface's coordinates (scale of the rounding terms).
    select : callable, optional
        Given the cells with their bounds (no cones yet), the rows to keep: only those get
        normal cones (the costly part), and the object describes only them (``kept``).
    """

    def __init__(self, surface, part, u0, u1, v0, v1, level, size, select=None):
        self.part, self.u0, self.u1, self.v0, self.v1 = part, u0, u1, v0, v1
        self.level = level
        part_arg = None if surface._part_count == 1 else part
        # 1. P and its partials at each cell's centre (a centre in a hole: its enclosure's).
        centre, p_u, p_v, hole, box_lo, box_hi = _centres(surface, u0, u1, v0, v1, part_arg)
        normal, _ = _unit(np.cross(p_u, p_v))
        # 2. Box, sphere and slab of each cell's piece.
        pieces = surface._cell_hull(u0, u1, v0, v1, part_arg)
        if pieces is None:
            (pu_lo, pu_hi), (pv_lo, pv_hi) = surface._partial_bounds(u0, u1, v0, v1, part_arg)
        else:
            (pu_lo, pu_hi), (pv_lo, pv_hi) = _hull_partial_bounds(pieces, u0, u1, v0, v1)
        lo, hi, rho, delta, margin = _piece_bounds(
            pieces, u0, u1, v0, v1, centre, normal, (pu_lo, pu_hi), (pv_lo, pv_hi), size
        )
        if hole.any():
            margin = _enclose_holes(hole, box_lo, box_hi, lo, hi, rho, delta, margin)
        self.hole = hole
        self.centre, self.normal = centre, normal
        self.lo, self.hi = lo - margin[:, None], hi + margin[:, None]
        self.rho, self.delta = rho + margin, delta + margin
        if select is not None:
            # 3. Only the cells that ``select`` keeps (by their bounds) get normal cones.
            rows = select(self)
            self._keep(rows)
            part, u0, u1, v0, v1 = self.part, self.u0, self.u1, self.v0, self.v1
            part_arg = None if surface._part_count == 1 else part
            normal, margin = self.normal, margin[rows]
            p_u, p_v = p_u[rows], p_v[rows]
            pu_lo, pu_hi, pv_lo, pv_hi = pu_lo[rows], pu_hi[rows], pv_lo[rows], pv_hi[rows]
            pieces = None if pieces is None else pieces[rows]
        # 4. Normal cones about n, over the cell and over the widened cell.
        self.sin_cone, self.sin_wide = _normal_cones(
            surface,
            pieces,
            u0,
            u1,
            v0,
            v1,
            part_arg,
            normal,
            (p_u, p_v),
            ((pu_lo, pu_hi), (pv_lo, pv_hi)),
            margin,
        )
        self.sin_cone[self.hole] = self.sin_wide[self.hole] = 1.0

    def _keep(self, rows):
        """Keep only the cells ``rows`` (before their normal cones are made).

        Parameters
        ----------
        rows : (K,) int
            Remembered as ``kept``.
        """
        self.kept = rows
        for name in _BOUND_FIELDS:
            setattr(self, name, getattr(self, name)[rows])

    def __len__(self):
        return self.part.size


def _centres(surface, u0, u1, v0, v1, part):
    """P and its partials at the centres of M cells; the holes' enclosures.

    A centre in a hole (P is NaN there: no surface, as user formulas allow) gives no
    bounds about it. Such cells take the enclosure of their piece from the surface's
    ``_cell_enclosure(u0, u1, v0, v1, part) -> (lo, hi)`` (M, 3) where it has one: the
    box, its centre and half-diagonal as the sphere, no slab and a full normal cone, so
    a ray that may meet a defined part of the piece reaches it through the quarters.
    An empty enclosure (NaN: no surface in the whole cell) keeps no ray.

    Parameters
    ----------
    surface : ParametricSurface
    u0, u1, v0, v1 : (M,) float
        The cells' parameter rectangles.
    part : (M,) int or None
        Their parts (None for a one-part surface).

    Returns
    -------
    centre, p_u, p_v : (M, 3) float
        P and its partials at the centres; a hole's centre is its enclosure's.
    hole : (M,) bool
        The cells whose centre lies in a hole (all False without ``_cell_enclosure``).
    box_lo, box_hi : (H, 3) float or None
        The holes' enclosures (None where there is no hole).
    """
    centre, p_u, p_v = surface._evaluate(0.5 * (u0 + u1), 0.5 * (v0 + v1), part)
    hole = ~np.isfinite(centre).all(axis=1)
    enclosure = getattr(surface, "_cell_enclosure", None)
    if not hole.any() or enclosure is None:
        return centre, p_u, p_v, np.zeros(hole.shape, dtype=bool), None, None
    box_lo, box_hi = enclosure(
        u0[hole], u1[hole], v0[hole], v1[hole], None if part is None else part[hole]
    )
    centre[hole] = 0.5 * (box_lo + box_hi)
    return centre, p_u, p_v, hole, box_lo, box_hi


def _piece_bounds(pieces, u0, u1, v0, v1, centre, normal, pu_box, pv_box, size):
    """The box, sphere and slab of M cells' pieces, before their rounding margin.

    From the partials' bounds where the surface has no control points (a Taylor bound about
    the centre), else from the convex hull of each piece's control points.

    Parameters
    ----------
    pieces : (M, 4, 4, 3) float or None
        The pieces' control points (``_cell_hull``).
    u0, u1, v0, v1 : (M,) float
    centre, normal : (M, 3) float
        P and the unit normal at each cell's centre.
    pu_box, pv_box : ((M, 3), (M, 3)) float
        Bounds (lo, hi) of ∂P/∂u and ∂P/∂v over each cell.
    size : float
        Magnitude of the surface's coordinates.

    Returns
    -------
    lo, hi : (M, 3) float
        The box.
    rho, delta : (M,) float
        Sphere radius about the centre, slab half-thickness about the tangent plane.
    margin : (M,) float
        The rounding margin ``CELL_ROUNDINGS`` roundings of the coordinates, added by the
        caller.
    """
    (pu_lo, pu_hi), (pv_lo, pv_hi) = pu_box, pv_box
    hu, hv = 0.5 * (u1 - u0), 0.5 * (v1 - v0)
    mu = np.maximum(np.abs(pu_lo), np.abs(pu_hi))
    mv = np.maximum(np.abs(pv_lo), np.abs(pv_hi))
    extent = mu * hu[:, None] + mv * hv[:, None]
    margin = gamma(CELL_ROUNDINGS) * (size + np.abs(centre).max(axis=1))
    if pieces is None:
        lo, hi = centre - extent, centre + extent
        rho = np.minimum(
            np.linalg.norm(extent, axis=1),
            np.linalg.norm(mu, axis=1) * hu + np.linalg.norm(mv, axis=1) * hv,
        )
        su, sv = _box_dot(normal, pu_lo, pu_hi), _box_dot(normal, pv_lo, pv_hi)
        delta = (
            np.maximum(np.abs(su[0]), np.abs(su[1])) * hu
            + np.maximum(np.abs(sv[0]), np.abs(sv[1])) * hv
        )
    else:
        # Convex hull of the piece's control points (K per cell): box, sphere and slab.
        hull = pieces.reshape(-1, 16, 3)
        lo, hi = hull.min(axis=1), hull.max(axis=1)
        offsets = hull - centre[:, None, :]
        rho = np.sqrt(np.einsum("mki,mki->mk", offsets, offsets)).max(axis=1)
        delta = np.abs(np.einsum("mki,mi->mk", offsets, normal)).max(axis=1)
    return lo, hi, rho, delta, margin


def _enclose_holes(hole, box_lo, box_hi, lo, hi, rho, delta, margin):
    """Give the hole cells their enclosure's bounds (in place), no slab; the new margins.

    Parameters
    ----------
    hole : (M,) bool
    box_lo, box_hi : (H, 3) float
        The holes' enclosures (NaN: no surface in the cell, which then keeps no ray).
    lo, hi : (M, 3) float
    rho, delta : (M,) float
        Overwritten at the holes.
    margin : (M,) float

    Returns
    -------
    (M,) float
        ``margin`` with a hole's non-finite margin made 0.
    """
    empty = ~(np.isfinite(box_lo).all(axis=1) & np.isfinite(box_hi).all(axis=1))
    lo[hole] = np.where(empty[:, None], np.inf, box_lo)
    hi[hole] = np.where(empty[:, None], -np.inf, box_hi)
    rho[hole] = np.where(empty, np.nan, 0.5 * np.linalg.norm(box_hi - box_lo, axis=1))
    delta[hole] = np.inf
    return np.where(hole, np.where(np.isfinite(margin), margin, 0.0), margin)


def _normal_cones(surface, pieces, u0, u1, v0, v1, part, normal, partials, partial_boxes, margin):
    """The sines of the normal cones about n over each cell and over the widened cell.

    The widened cell is the cell widened by PARAMETRIC_CELL_WIDE cell sizes on every side
    (clipped to a non-periodic domain). The interval cone (``_cone``) is a proof but 2–4×
    too wide (the boxes of rotating partials); the cone used is the angle to the normals
    sampled on a grid of the (widened) cell, times PARAMETRIC_CONE_SAFETY, capped by the
    interval cone.

    Parameters
    ----------
    surface : ParametricSurface
    pieces : (M, 4, 4, 3) float or None
        The pieces' control points (``_cell_hull``).
    u0, u1, v0, v1 : (M,) float
    part : (M,) int or None
    normal : (M, 3) float
    partials : ((M, 3), (M, 3)) float
        ∂P/∂u and ∂P/∂v at the centres.
    partial_boxes : (((M, 3), (M, 3)), ((M, 3), (M, 3))) float
        Their bounds (lo, hi) over the cells.
    margin : (M,) float
        The cells' rounding margin.

    Returns
    -------
    sin_cone, sin_wide : (M,) float
        The cell's cone, and the widened cell's (at least the cell's).
    """
    p_u, p_v = partials
    wide = PARAMETRIC_CELL_WIDE
    (d_ulo, d_uhi), (d_vlo, d_vhi) = surface.domain
    w_u0, w_u1 = u0 - wide * (u1 - u0), u1 + wide * (u1 - u0)
    w_v0, w_v1 = v0 - wide * (v1 - v0), v1 + wide * (v1 - v0)
    if not surface.periodic[0]:
        w_u0, w_u1 = np.maximum(w_u0, d_ulo), np.minimum(w_u1, d_uhi)
    if not surface.periodic[1]:
        w_v0, w_v1 = np.maximum(w_v0, d_vlo), np.minimum(w_v1, d_vhi)
    proven = _cone(p_u, p_v, normal, *partial_boxes, margin)
    if pieces is None:
        own = _sampled_cone(surface, normal, u0, u1, v0, v1, part)
    else:
        own = _cone_of(normal, *sampled_partials(pieces, u0, u1, v0, v1, _CONE_SAMPLES))
    sin_cone = np.minimum(own, proven)
    if pieces is None:
        wide_cone = _sampled_cone(surface, normal, w_u0, w_u1, w_v0, w_v1, part)
    else:
        wide_pieces = surface._cell_hull(w_u0, w_u1, w_v0, w_v1, part)
        wide_cone = _cone_of(
            normal, *sampled_partials(wide_pieces, w_u0, w_u1, w_v0, w_v1, _CONE_SAMPLES)
        )
    return sin_cone, np.maximum(wide_cone, sin_cone)


def pair_test(o, d, speed, centre, normal, rho, delta, sin_cone, sin_wide, t_min, t_max):
    """Which rays may meet which cells' pieces, and where along the ray.

    All arguments broadcast against each other (shapes written ``...`` below).

    Parameters
    ----------
    o, d : (..., 3) float
        Ray origins and directions.
    speed : (...,) float
        |d|.
    centre, normal : (..., 3) float
        The cells' centre points and unit normals there.
    rho, delta, sin_cone, sin_wide : (...,) float
        Sphere radius, slab half-thickness, sines of the normal cone's and the widened cell's
        cone's half-angles.
    t_min, t_max : (...,) float
        The rays' segments.

    Returns
    -------
    keep : (...,) bool
        The ray's segment [t_min, t_max] meets the sphere and the slab together.
    t_lo, t_hi : (...,) float
        The t-range of that meeting, widened for rounding: every root in the piece is inside.
    t_seed : (...,) float
        Where the ray crosses the tangent plane (clipped into [t_lo, t_hi]): Newton's start.
    grazing, grazing_wide : (...,) bool
        |n·d̂| ≤ sin θ: the ray may cross the piece more than once; likewise for the widened
        cell's cone.
    """
    w0, w1, w2 = (centre[..., k] - o[..., k] for k in range(3))
    d0, d1, d2 = d[..., 0], d[..., 1], d[..., 2]
    n0, n1, n2 = normal[..., 0], normal[..., 1], normal[..., 2]
    wd = w0 * d0 + w1 * d1 + w2 * d2
    ww = w0 * w0 + w1 * w1 + w2 * w2
    nd = n0 * d0 + n1 * d1 + n2 * d2
    nw = n0 * w0 + n1 * w1 + n2 * w2
    dd = speed * speed
    # Sphere: the line passes within rho of the centre (Hearn–Baker form of the
    # discriminant, |w|² − (w·d)²/|d|² = |w⊥|²), for t within rho/|d| of the closest approach.
    perp = np.maximum(ww - wd * wd / dd, 0.0)
    reach = np.sqrt(np.maximum(rho * rho - perp, 0.0)) / speed
    closest = wd / dd
    # Rounding of the t values: γ of the magnitudes involved, over the speed.
    slack = gamma(CELL_ROUNDINGS) * (np.sqrt(ww) + rho) / speed
    t_lo = closest - reach - slack
    t_hi = closest + reach + slack
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t_plane = nw / nd
        half = delta / np.abs(nd)
        slab_lo = np.where(np.isfinite(t_plane), t_plane - half - slack, -np.inf)
        slab_hi = np.where(np.isfinite(t_plane), t_plane + half + slack, np.inf)
    t_lo = np.maximum(np.maximum(t_lo, slab_lo), t_min)
    t_hi = np.minimum(np.minimum(t_hi, slab_hi), t_max)
    keep = (perp <= rho * rho) & (t_lo <= t_hi)
    t_seed = np.where(
        np.isfinite(t_plane), np.minimum(np.maximum(t_plane, t_lo), t_hi), 0.5 * (t_lo + t_hi)
    )
    slope = np.abs(nd)
    return keep, t_lo, t_hi, t_seed, slope <= sin_cone * speed, slope <= sin_wide * speed


class CellGrid:
    """The base cells of a surface and the BVH over their boxes.

    Built once per surface and resolution.

    Parameters
    ----------
    surface : ParametricSurface
    resolution : (int, int)
        Cells in u and v per part.

    Attributes
    ----------
    resolution : (int, int)
    cells : Cells
        Base cells, ordered (part, i, j).
    size : float
        Magnitude of the surface's coordinates (scale of the residual test).
    """

    def __init__(self, surface, resolution):
        nu, nv = (int(n) for n in resolution)
        if nu < 1 or nv < 1:
            raise ValueError(f"seed_resolution must be two positive integers, got {resolution!r}")
        self.resolution = (nu, nv)
        (u_lo, u_hi), (v_lo, v_hi) = surface.domain
        parts = surface._part_count
        lo, hi = surface.bounds()
        self.size = float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))
        u = np.linspace(u_lo, u_hi, nu + 1)
        v = np.linspace(v_lo, v_hi, nv + 1)
        part, ci, cj = (
            a.ravel()
            for a in np.meshgrid(np.arange(parts), np.arange(nu), np.arange(nv), indexing="ij")
        )
        self.cells = Cells(
            surface,
            part,
            u[ci],
            u[ci + 1],
            v[cj],
            v[cj + 1],
            np.zeros(part.size, dtype=np.int64),
            self.size,
        )
        # The cells' boxes in a BVH (core.accel): a ray is tested against the cells along its
        # path. A cell whose box is empty (a hole: no surface) is left out; one with an
        # unbounded box (never made by the families) is a candidate of every ray.
        c = self.cells
        finite = np.isfinite(c.lo).all(axis=1) & np.isfinite(c.hi).all(axis=1)
        empty = np.any(c.lo > c.hi, axis=1)
        self._bvh_cells = np.flatnonzero(finite & ~empty)
        self._every_ray_cells = np.flatnonzero(~finite & ~empty)
        self.bvh = BVH(c.lo[self._bvh_cells], c.hi[self._bvh_cells])

    def candidates(self, origins, directions, speed, t_min, t_max):
        """The (ray, base cell) pairs whose ray may meet the cell's piece, with their t-ranges.

        Parameters
        ----------
        origins, directions : (N, 3) float
        speed : (N,) float
            |directions|.
        t_min, t_max : (N,) float

        Returns
        -------
        ray, cell : (P,) int
            In the order of rays.
        t_lo, t_hi, t_seed : (P,) float
        grazing, grazing_wide : (P,) bool
            See ``pair_test``.
        """
        # Pairs whose segment crosses the cell's box, from the BVH (its robust slab test,
        # PBRT-v4 §6.8.2), then the cell's sphere and slab (``pair_test``): both are proofs.
        ray, prim, _ = self.bvh.candidates(origins, directions, t_min, t_max)
        cell = self._bvh_cells[prim]
        if self._every_ray_cells.size:
            count = origins.shape[0]
            ray = np.concatenate([ray, np.repeat(np.arange(count), self._every_ray_cells.size)])
            cell = np.concatenate([cell, np.tile(self._every_ray_cells, count)])
        order = np.lexsort((cell, ray))
        ray, cell = ray[order], cell[order]
        c = self.cells
        keep, t_lo, t_hi, t_seed, grazing, grazing_wide = pair_test(
            origins[ray],
            directions[ray],
            speed[ray],
            c.centre[cell],
            c.normal[cell],
            c.rho[cell],
            c.delta[cell],
            c.sin_cone[cell],
            c.sin_wide[cell],
            t_min[ray],
            t_max[ray],
        )
        k = np.flatnonzero(keep)
        return (ray[k], cell[k], t_lo[k], t_hi[k], t_seed[k], grazing[k], grazing_wide[k])
