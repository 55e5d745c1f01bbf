"""Ray intersection of parametric surfaces: guaranteed cells, then Newton on (u, v, t) per cell.

Two stages, split as PBRT-v4 splits root finding from geometry (``occluded`` uses only this
module; ``ParametricSurface.intersect`` adds normals and error bounds for the kept roots):

1. **Cells** (``cells``): the domain is split into cells with bounds proven to contain their
   piece of the surface (box, sphere, slab about the centre's tangent plane, normal cone).
   ``CellGrid.candidates`` gives every (ray, cell) pair whose ray may meet the piece, with the
   t-range [t_lo, t_hi] where that can happen and a start t_seed (the tangent-plane crossing).
   A ray that meets the surface meets it inside some cell's bounds, so it always has a pair.
2. **Front to back** (``find_roots``): in rounds, each ray's pending pair of smallest t_lo
   runs Newton on F(u, v, t) = P(u, v) − (o + t·d) = 0 from the cell's centre and t_seed. The
   pair is *resolved* when Newton converges to a root inside the cell and the pair is not
   grazing (then that root is the piece's only one, ``cells``), or when the cell is at the
   deepest level ``PARAMETRIC_CELL_LEVELS``. Otherwise the cell is split into four, and the
   quarters that the ray may still meet become pending pairs: no hit is given up for want of
   a seed. Any converged root in the domain and in [t_min, t_max) is a genuine root and
   lowers the ray's best t; pairs with t_lo ≥ best t are dropped. A root inside the cell
   widened by one cell on every side, with the ray steeper than the widened cell's normal
   cone, is that widened piece's only crossing: the widened cell becomes the ray's
   certificate, and pending pairs of cells inside it are dropped too (so the neighbours whose
   bounds the ray enters before its hit cost no Newton run). A ray is finished when no pair is
   pending: its best root is then the nearest.

Newton is vectorised over the round's pairs (the loop is over iterations): the Jacobian
[∂P/∂u, ∂P/∂v, −d] inverted by Cramer's rule (its inverse's rows are cross products of its
columns over the determinant), steps limited to ``PARAMETRIC_MAX_STEP`` of the domain per
parameter, a run stopped early when its iterate leaves the cell by more than
``PARAMETRIC_CELL_ESCAPE`` cell sizes. A run converges when
|F| ≤ residual_tolerance · (size + |o| + |t|·|d|); it then takes one more step (the polish).

A ray reported as a miss although some deepest-level cell's Newton did not converge inside it
is a *failure*, counted in ``NewtonStats.failures`` (honest accounting: such a ray may have a
root that Newton could not reach, or pass within the cell's bounds without meeting the piece).
"""

from dataclasses import dataclass

import numpy as np

from ..tolerances import (
    PARAMETRIC_CELL_ESCAPE,
    PARAMETRIC_CELL_LEVELS,
    PARAMETRIC_CELL_SLACK,
    PARAMETRIC_CELL_WIDE,
    PARAMETRIC_DOMAIN_SLACK,
    PARAMETRIC_MAX_STEP,
)
from .cells import Cells, pair_test


@dataclass
class NewtonStats:
    """What one intersection call cost and where it gave up.

    Attributes
    ----------
    rays : int
        Rays asked.
    pairs : int
        (ray, base cell) candidates from the cell grid.
    seeds : int
        Newton runs (one per processed pair).
    iterations : int
        Newton iterations over all runs (one evaluation of P and its partials each).
    converged_seeds, failed_seeds : int
        Runs that reached the residual tolerance, and those that did not.
    subdivided : int
        Cells split because their run did not resolve them.
    unresolved : int
        Deepest-level pairs whose run found no root inside the cell.
    rounds : int
        Front-to-back rounds.
    failures : int
        Rays reported as misses that had an unresolved deepest-level pair.
    hits : int
        Rays with an accepted root.
    residual_tolerance : float
    max_iterations : int
    """

    rays: int = 0
    pairs: int = 0
    seeds: int = 0
    iterations: int = 0
    converged_seeds: int = 0
    failed_seeds: int = 0
    subdivided: int = 0
    unresolved: int = 0
    rounds: int = 0
    failures: int = 0
    hits: int = 0
    residual_tolerance: float = float("nan")
    max_iterations: int = 0

    @property
    def mean_iterations(self) -> float:
        """Newton iterations per run (NaN when there were none)."""
        return self.iterations / self.seeds if self.seeds else float("nan")


def _cross(a, b):
    """Cross product over the last axis, broadcasting the others."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _dot(a, b):
    """Dot product over the last axis, broadcasting the others."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _newton(
    surface, part, u, v, t, o, d, scale, speed, escape, residual_tolerance, max_iterations, stats
):
    """Newton runs from (u, v, t), all at once; arrays are updated in place.

    Parameters
    ----------
    part : (M,) int or None
    u, v, t : (M,) float
        Starts; overwritten with the last iterates.
    o, d : (M, 3) float
    scale, speed : (M,) float
        size + |o|, and |d|, for the residual test.
    escape : (4, M) float
        u and v limits (low u, high u, low v, high v) beyond which a run stops.

    Returns
    -------
    converged : (M,) bool
    residual : (M,) float
        |F| where the run converged (before the polish step), inf elsewhere.
    """
    (u_lo, u_hi), (v_lo, v_hi) = surface.domain
    max_du, max_dv = PARAMETRIC_MAX_STEP * (u_hi - u_lo), PARAMETRIC_MAX_STEP * (v_hi - v_lo)
    count = u.size
    converged = np.zeros(count, dtype=bool)
    residual = np.full(count, np.inf)
    active = np.arange(count)
    ua, va, ta = u.copy(), v.copy(), t.copy()
    oa, da, sa, pa, ea = o, d, scale + np.abs(t) * speed, part, escape
    for _ in range(int(max_iterations)):
        if active.size == 0:
            break
        stats.iterations += int(active.size)
        point, p_u, p_v = surface._evaluate(ua, va, pa)
        f = point - oa - ta[:, None] * da
        norm_f = np.sqrt(_dot(f, f))
        done = norm_f <= residual_tolerance * sa
        # Cramer's rule for J·Δ = −F with J = [P_u, P_v, −d]: rows of J⁻¹ are
        # (P_v × −d, −d × P_u, P_u × P_v) / det J.
        row_u, row_v, row_t = _cross(da, p_v), _cross(p_u, da), _cross(p_u, p_v)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            inv = -1.0 / _dot(p_u, row_u)
            du, dv, dt = _dot(f, row_u) * inv, _dot(f, row_v) * inv, _dot(f, row_t) * inv
            limit = np.minimum(1.0, np.minimum(max_du / np.abs(du), max_dv / np.abs(dv)))
        limit = np.where(np.isnan(limit), 1.0, limit)
        ok = np.isfinite(du) & np.isfinite(dv) & np.isfinite(dt)
        # Runs that just converged take this step too, as a polish: Newton's quadratic
        # convergence takes a residual below the tolerance to the rounding floor, so t is good
        # to a few ulps over |n·d̂| rather than to the tolerance. Their recorded residual is the
        # pre-step one; ``_hit_error`` re-evaluates the residual at the reported root.
        polish = done & ok & (limit == 1.0)
        step = np.where(ok & (polish | ~done), limit, 0.0)
        with np.errstate(invalid="ignore"):
            ua += np.where(ok, step * du, 0.0)
            va += np.where(ok, step * dv, 0.0)
            ta += np.where(ok, step * dt, 0.0)
        if done.any():
            rows = active[done]
            converged[rows] = True
            residual[rows] = norm_f[done]
            u[rows], v[rows], t[rows] = ua[done], va[done], ta[done]
        # Runs that stepped out of their cell's neighbourhood stop (the cell is subdivided).
        inside = (ua >= ea[0]) & (ua <= ea[1]) & (va >= ea[2]) & (va <= ea[3])
        go_on = ~done & ok & inside
        if not go_on.all():
            active = active[go_on]
            ua, va, ta = ua[go_on], va[go_on], ta[go_on]
            oa, da, sa = oa[go_on], da[go_on], sa[go_on]
            ea = ea[:, go_on]
            pa = None if pa is None else pa[go_on]
        sa = scale[active] + np.abs(ta) * speed[active]
    return converged, residual


#: After the first two rounds, up to this many pending pairs of a ray run in one round.
_BATCH_LATER = 8


class _Pending:
    """Pending (ray, cell) pairs as parallel arrays."""

    names = (
        "ray",
        "part",
        "u0",
        "u1",
        "v0",
        "v1",
        "level",
        "t_lo",
        "t_seed",
        "grazing",
        "grazing_wide",
    )

    def __init__(self, **arrays):
        for name in self.names:
            setattr(self, name, arrays[name])

    def take(self, rows):
        return _Pending(**{name: getattr(self, name)[rows] for name in self.names})

    @staticmethod
    def join(a, b):
        return _Pending(
            **{
                name: np.concatenate([getattr(a, name), getattr(b, name)])
                for name in _Pending.names
            }
        )

    @property
    def size(self):
        return self.ray.size


def find_roots(surface, rays, residual_tolerance, max_iterations, nearest=True):
    """The nearest accepted Newton root of each ray (any accepted root when ``nearest`` is False).

    1. The (ray, base cell) pairs whose ray may meet the cell's piece (``CellGrid.candidates``).
    2. Rounds until no pair is pending: pairs that can no longer give a nearer root are
       dropped, each ray's nearest pending pairs run Newton from their seeds, the genuine
       roots are kept, and the cells whose piece may hold another crossing are split into
       quarters that become pending pairs.
    3. Each hit ray's best root.

    Parameters
    ----------
    surface : ParametricSurface
        Its cell grid (``_cell_grid``) seeds Newton.
    rays : Rays
        N rays in the surface's frame.
    residual_tolerance : float
        Newton accepts a root when |P(u, v) − (o + t·d)| ≤ it × (size + |o| + |t|·|d|).
    max_iterations : int
        Most Newton iterations per run (one run per processed (ray, cell) pair).
    nearest : bool
        False: stop at the first accepted root of each ray (``occluded``).

    Returns
    -------
    found : dict of arrays over the M rays hit
        ``ray`` (M,) int, ``t``, ``u``, ``v`` (M,) float, ``part`` (M,) int, ``residual`` (M,)
        float (|P(u, v) − (o + t·d)| at the root, before the polish step).
    stats : NewtonStats
    """
    grid = surface._cell_grid()
    origins, directions = rays.origins, rays.directions
    t_min, t_max = rays.t_min, rays.t_max
    count = len(rays)
    speed = np.sqrt(_dot(directions, directions))
    scale_all = grid.size + np.sqrt(_dot(origins, origins))
    stats = NewtonStats(
        rays=count, residual_tolerance=float(residual_tolerance), max_iterations=int(max_iterations)
    )
    # 1. The base pairs.
    pending = _base_pairs(grid, origins, directions, speed, t_min, t_max, stats)
    roots = _Roots(count)
    # 2. Rounds (a few: most rays finish in the first two).
    while pending.size:
        pending = _drop_settled(surface, pending, roots, nearest)
        if not pending.size:
            break
        stats.rounds += 1
        now, pending = _next_batch(pending, stats.rounds)
        u, v, t, converged, residual = _run_seeds(
            surface,
            now,
            origins,
            directions,
            scale_all,
            speed,
            residual_tolerance,
            max_iterations,
            stats,
        )
        split = _keep_roots(
            surface, now, u, v, t, converged, residual, t_min, t_max, roots, nearest, stats
        )
        if split.size:
            stats.subdivided += int(split.size)
            children = _split(
                surface,
                grid,
                now,
                split,
                origins,
                directions,
                speed,
                t_min,
                np.minimum(t_max, roots.t),
            )
            pending = _Pending.join(pending, children)
    # 3. The best roots.
    return roots.found(stats), stats


class _Roots:
    """Each ray's best root so far, and the region certified to hold no other (``find_roots``).

    Attributes
    ----------
    t, u, v, residual : (N,) float
        The best root (t = inf: none yet) and its residual before the polish step.
    part : (N,) int
    unresolved : (N,) bool
        Rays with a deepest-level cell whose piece may hold a crossing that was not found.
    cert : tuple of (N,) arrays
        Per ray, a parameter rectangle (part, u0, u1, v0, v1) that the ray crosses at most
        once, at a root already found: no pending cell inside it can hold another (part −1:
        none yet).
    """

    def __init__(self, count):
        self.t = np.full(count, np.inf)
        self.u = np.zeros(count)
        self.v = np.zeros(count)
        self.part = np.zeros(count, dtype=np.int64)
        self.residual = np.full(count, np.inf)
        self.unresolved = np.zeros(count, dtype=bool)
        self.cert = (
            np.full(count, -1, dtype=np.int64),
            np.zeros(count),
            np.zeros(count),
            np.zeros(count),
            np.zeros(count),
        )

    def found(self, stats):
        """The roots of the rays hit, as ``find_roots`` returns them; completes ``stats``.

        Parameters
        ----------
        stats : NewtonStats
            Given its failed seeds, failures and hits.

        Returns
        -------
        dict of (M,) arrays
            ``ray``, ``t``, ``u``, ``v``, ``part``, ``residual`` of the M rays hit.
        """
        stats.failed_seeds = stats.seeds - stats.converged_seeds
        hit = np.isfinite(self.t)
        stats.failures = int((self.unresolved & ~hit).sum())
        rows = np.flatnonzero(hit)
        stats.hits = int(rows.size)
        return {
            "ray": rows,
            "t": self.t[rows],
            "u": self.u[rows],
            "v": self.v[rows],
            "part": self.part[rows],
            "residual": self.residual[rows],
        }


def _base_pairs(grid, origins, directions, speed, t_min, t_max, stats):
    """The (ray, base cell) pairs whose ray may meet the cell's piece, as pending pairs.

    Parameters
    ----------
    grid : CellGrid
    origins, directions : (N, 3) float
    speed : (N,) float
        |directions|.
    t_min, t_max : (N,) float
    stats : NewtonStats
        Given the number of pairs.

    Returns
    -------
    _Pending
    """
    ray, cell, t_lo, _, t_seed, grazing, grazing_wide = grid.candidates(
        origins, directions, speed, t_min, t_max
    )
    stats.pairs = int(ray.size)
    base = grid.cells
    return _Pending(
        ray=ray,
        part=base.part[cell],
        u0=base.u0[cell],
        u1=base.u1[cell],
        v0=base.v0[cell],
        v1=base.v1[cell],
        level=base.level[cell],
        t_lo=t_lo,
        t_seed=t_seed,
        grazing=grazing,
        grazing_wide=grazing_wide,
    )


def _drop_settled(surface, pending, roots, nearest):
    """The pending pairs that may still give a ray's root.

    Dropped: pairs behind the ray's best root (or of rays already blocked, for occlusion), and
    pairs whose cell lies in a region certified to hold no other crossing.

    Parameters
    ----------
    surface : ParametricSurface
    pending : _Pending
    roots : _Roots
    nearest : bool
        As for ``find_roots``.

    Returns
    -------
    _Pending
        ``pending`` itself where no pair is dropped.
    """
    best_t = roots.t[pending.ray]
    alive = pending.t_lo < best_t if nearest else ~np.isfinite(best_t)
    alive &= ~_covered(surface, pending, roots.cert)
    if not alive.all():
        pending = pending.take(np.flatnonzero(alive))
    return pending


def _next_batch(pending, round_number):
    """Split the pending pairs into those that run in this round and those that wait.

    Each ray's nearest pending pairs (by t_lo) run now: one per ray in the first two rounds
    (most rays finish there), then up to ``_BATCH_LATER`` at a time, so that the few rays with
    many pairs (near poles, grazing) need few rounds.

    Parameters
    ----------
    pending : _Pending
        At least one pair.
    round_number : int
        The round, counted from 1.

    Returns
    -------
    now, waiting : _Pending
    """
    order = np.lexsort((pending.t_lo, pending.ray))
    ray_sorted = pending.ray[order]
    starts = np.empty(order.size, dtype=bool)
    starts[0] = True
    np.not_equal(ray_sorted[1:], ray_sorted[:-1], out=starts[1:])
    group_start = np.maximum.accumulate(np.where(starts, np.arange(order.size), 0))
    rank = np.arange(order.size) - group_start
    first = rank < (1 if round_number <= 2 else _BATCH_LATER)
    return pending.take(order[first]), pending.take(order[~first])


def _run_seeds(
    surface, now, origins, directions, scale_all, speed, residual_tolerance, max_iterations, stats
):
    """Newton from the seed of each pair of the round: the cell's centre and ``t_seed``.

    Runs of cells above the deepest level stop once they leave the cell widened by
    ``PARAMETRIC_CELL_ESCAPE`` cell sizes; deepest-level runs are not stopped (they take
    whatever root they reach: at a pole or apex the free parameter wanders far before the run
    converges).

    Parameters
    ----------
    surface : ParametricSurface
    now : _Pending
        The P pairs of the round.
    origins, directions : (N, 3) float
    scale_all, speed : (N,) float
        size + |o| and |d| of every ray.
    residual_tolerance : float
    max_iterations : int
    stats : NewtonStats
        Given the seeds, iterations and converged seeds.

    Returns
    -------
    u, v, t : (P,) float
        The last iterates (the root where converged).
    converged : (P,) bool
    residual : (P,) float
        As ``_newton`` returns them.
    """
    r = now.ray
    u, v, t = 0.5 * (now.u0 + now.u1), 0.5 * (now.v0 + now.v1), now.t_seed.copy()
    width_u, width_v = now.u1 - now.u0, now.v1 - now.v0
    reach = np.where(now.level >= int(PARAMETRIC_CELL_LEVELS), np.inf, PARAMETRIC_CELL_ESCAPE)
    escape = np.stack(
        [
            now.u0 - reach * width_u,
            now.u1 + reach * width_u,
            now.v0 - reach * width_v,
            now.v1 + reach * width_v,
        ]
    )
    stats.seeds += int(r.size)
    converged, residual = _newton(
        surface,
        now.part if surface._part_count > 1 else None,
        u,
        v,
        t,
        origins[r],
        directions[r],
        scale_all[r],
        speed[r],
        escape,
        residual_tolerance,
        max_iterations,
        stats,
    )
    stats.converged_seeds += int(converged.sum())
    return u, v, t, converged, residual


def _keep_roots(surface, now, u, v, t, converged, residual, t_min, t_max, roots, nearest, stats):
    """Keep the round's genuine roots in ``roots``; the pairs whose cells must be split.

    1. A converged root inside the cell, or inside the widened cell (raw parameters, before
       wrapping).
    2. Genuine roots: in the domain (after wrapping periodic and twisted seams); valid ones
       are also in range, and the round's nearest valid root of each ray replaces the ray's
       best where it is nearer.
    3. A root in the widened cell with the ray steeper than the widened cell's cone is the
       widened piece's only crossing: the widened cell becomes the ray's certificate.
    4. Resolved pairs: the piece's only crossing was found (inside the cell, or inside the
       widened cell with the ray steeper than its cone, so the cell itself has none) —
       whether or not it lies in [t_min, t_max) — or the cell is at the deepest level. The
       others are split.

    Parameters
    ----------
    surface : ParametricSurface
    now : _Pending
        The P pairs of the round.
    u, v, t : (P,) float
    converged : (P,) bool
    residual : (P,) float
        ``_run_seeds``' results.
    t_min, t_max : (N,) float
    roots : _Roots
        Updated in place.
    nearest : bool
        As for ``find_roots``: False splits no cell of a ray already blocked.
    stats : NewtonStats
        Given the unresolved pairs.

    Returns
    -------
    (S,) int
        The pairs of ``now`` whose cells are split.
    """
    (u_lo, u_hi), (v_lo, v_hi) = surface.domain
    r = now.ray
    width_u, width_v = now.u1 - now.u0, now.v1 - now.v0
    # 1. Inside the cell, or the widened cell.
    slack_u, slack_v = PARAMETRIC_CELL_SLACK * width_u, PARAMETRIC_CELL_SLACK * width_v
    in_cell = (
        (u >= now.u0 - slack_u)
        & (u <= now.u1 + slack_u)
        & (v >= now.v0 - slack_v)
        & (v <= now.v1 + slack_v)
    )
    wide_u, wide_v = PARAMETRIC_CELL_WIDE * width_u, PARAMETRIC_CELL_WIDE * width_v
    in_wide = (
        (u >= now.u0 - wide_u)
        & (u <= now.u1 + wide_u)
        & (v >= now.v0 - wide_v)
        & (v <= now.v1 + wide_v)
    )
    # 2. Genuine roots: in the domain (after wrapping periodic and twisted seams) and in range.
    u_w, v_w = surface.wrap(u, v)
    genuine = converged.copy()
    for value, (lo, hi), periodic in (
        (u_w, (u_lo, u_hi), surface.periodic[0]),
        (v_w, (v_lo, v_hi), surface.periodic[1]),
    ):
        if not periodic:
            slack = PARAMETRIC_DOMAIN_SLACK * (hi - lo)
            genuine &= (value >= lo - slack) & (value <= hi + slack)
            np.clip(value, lo, hi, out=value)
    with np.errstate(invalid="ignore"):
        valid = genuine & (t >= t_min[r]) & (t < t_max[r])
    # The round's nearest valid root of each ray, where it beats the ray's best.
    candidate = np.where(valid, t, np.inf)
    previous = roots.t[r]
    np.minimum.at(roots.t, r, candidate)
    winners = np.flatnonzero(valid & (candidate < previous) & (candidate == roots.t[r]))
    rows = r[winners]
    roots.u[rows], roots.v[rows] = u_w[winners], v_w[winners]
    roots.part[rows], roots.residual[rows] = now.part[winners], residual[winners]
    # 3. The certificates.
    certified = np.flatnonzero(genuine & in_wide & ~now.grazing_wide)
    rows = r[certified]
    cert = roots.cert
    cert[0][rows] = now.part[certified]
    cert[1][rows] = now.u0[certified] - wide_u[certified]
    cert[2][rows] = now.u1[certified] + wide_u[certified]
    cert[3][rows] = now.v0[certified] - wide_v[certified]
    cert[4][rows] = now.v1[certified] + wide_v[certified]
    # 4. Resolved pairs; the rest are split.
    deepest = now.level >= int(PARAMETRIC_CELL_LEVELS)
    resolved = genuine & ((in_cell & ~now.grazing) | (in_wide & ~now.grazing_wide)) | deepest
    lost = deepest & ~(genuine & in_wide)
    stats.unresolved += int(lost.sum())
    roots.unresolved[r[lost]] = True
    split = np.flatnonzero(~resolved)
    if not nearest:
        split = split[~np.isfinite(roots.t[r[split]])]
    return split


def _covered(surface, pending, cert):
    """Which pending cells lie inside their ray's certificate rectangle, (P,) bool.

    Same part; periodic parameters compared modulo the period.
    """
    part, u0, u1, v0, v1 = (c[pending.ray] for c in cert)
    inside = part == pending.part
    for lo, hi, c_lo, c_hi, (d_lo, d_hi), periodic in (
        (pending.u0, pending.u1, u0, u1, surface.domain[0], surface.periodic[0]),
        (pending.v0, pending.v1, v0, v1, surface.domain[1], surface.periodic[1]),
    ):
        if periodic:
            period = d_hi - d_lo
            shift = np.floor((lo - c_lo) / period) * period
            lo, hi = lo - shift, hi - shift
        inside &= (lo >= c_lo) & (hi <= c_hi)
    return inside


def _split(surface, grid, now, rows, origins, directions, speed, t_min, t_max):
    """Quarters of the cells of pairs ``rows`` that their rays may still meet, as pending."""
    part, u0, u1, v0, v1, level = _quarters(now, rows)
    ray = np.tile(now.ray[rows], 4)

    def meets(cells):
        # The quarters the ray may meet (bounds only; the cones do not change ``keep``).
        none = np.zeros(len(cells))
        keep = pair_test(
            origins[ray],
            directions[ray],
            speed[ray],
            cells.centre,
            cells.normal,
            cells.rho,
            cells.delta,
            none,
            none,
            t_min[ray],
            t_max[ray],
        )[0]
        return np.flatnonzero(keep)

    cells = Cells(surface, part, u0, u1, v0, v1, level, grid.size, select=meets)
    k = cells.kept
    ray = ray[k]
    _, t_lo, _, t_seed, grazing, grazing_wide = pair_test(
        origins[ray],
        directions[ray],
        speed[ray],
        cells.centre,
        cells.normal,
        cells.rho,
        cells.delta,
        cells.sin_cone,
        cells.sin_wide,
        t_min[ray],
        t_max[ray],
    )
    return _Pending(
        ray=ray,
        part=part[k],
        u0=u0[k],
        u1=u1[k],
        v0=v0[k],
        v1=v1[k],
        level=level[k],
        t_lo=t_lo,
        t_seed=t_seed,
        grazing=grazing,
        grazing_wide=grazing_wide,
    )


def _quarters(now, rows):
    u0, u1, v0, v1 = now.u0[rows], now.u1[rows], now.v0[rows], now.v1[rows]
    um, vm = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
    return (
        np.tile(now.part[rows], 4),
        np.concatenate([u0, um, u0, um]),
        np.concatenate([um, u1, um, u1]),
        np.concatenate([v0, v0, vm, vm]),
        np.concatenate([vm, vm, v1, v1]),
        np.tile(now.level[rows] + 1, 4),
    )
