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
    ray, cell, t_lo, _, t_seed, grazing, grazing_wide = grid.candidates(
        origins, directions, speed, t_min, t_max
    )
    stats.pairs = int(ray.size)
    base = grid.cells
    pending = _Pending(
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
    (u_lo, u_hi), (v_lo, v_hi) = surface.domain
    multi = surface._part_count > 1
    best_t = np.full(count, np.inf)
    best_u = np.zeros(count)
    best_v = np.zeros(count)
    best_part = np.zeros(count, dtype=np.int64)
    best_residual = np.full(count, np.inf)
    unresolved_ray = np.zeros(count, dtype=bool)
    max_level = int(PARAMETRIC_CELL_LEVELS)
    # Per ray, a parameter rectangle (part, u0, u1, v0, v1) that the ray crosses at most once,
    # at a root already found: no pending cell inside it can hold another.
    cert = (
        np.full(count, -1, dtype=np.int64),
        np.zeros(count),
        np.zeros(count),
        np.zeros(count),
        np.zeros(count),
    )
    while pending.size:
        # Drop pairs behind the best root (or of rays already blocked, for occlusion).
        alive = pending.t_lo < best_t[pending.ray] if nearest else ~np.isfinite(best_t[pending.ray])
        # ... and pairs whose cell lies in a region certified to hold no other crossing.
        alive &= ~_covered(surface, pending, cert)
        if not alive.all():
            pending = pending.take(np.flatnonzero(alive))
            if not pending.size:
                break
        stats.rounds += 1
        # Each ray's nearest pending pairs (by t_lo) run now, the rest wait: one per ray in
        # the first rounds (most rays finish there), then more at a time, so that the few
        # rays with many pairs (near poles, grazing) need few rounds.
        order = np.lexsort((pending.t_lo, pending.ray))
        ray_sorted = pending.ray[order]
        starts = np.empty(order.size, dtype=bool)
        starts[0] = True
        np.not_equal(ray_sorted[1:], ray_sorted[:-1], out=starts[1:])
        group_start = np.maximum.accumulate(np.where(starts, np.arange(order.size), 0))
        rank = np.arange(order.size) - group_start
        first = rank < (1 if stats.rounds <= 2 else _BATCH_LATER)
        now = pending.take(order[first])
        pending = pending.take(order[~first])

        r = now.ray
        u, v, t = 0.5 * (now.u0 + now.u1), 0.5 * (now.v0 + now.v1), now.t_seed.copy()
        width_u, width_v = now.u1 - now.u0, now.v1 - now.v0
        # Deepest-level runs are not stopped (they take whatever root they reach: at a pole
        # or apex the free parameter wanders far before the run converges).
        reach = np.where(now.level >= max_level, np.inf, PARAMETRIC_CELL_ESCAPE)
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
            now.part if multi else None,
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
        # A converged root inside the cell (raw parameters, before wrapping).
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
        # Genuine roots: in the domain (after wrapping periodic and twisted seams) and in range.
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
        previous = best_t[r]
        np.minimum.at(best_t, r, candidate)
        winners = np.flatnonzero(valid & (candidate < previous) & (candidate == best_t[r]))
        rows = r[winners]
        best_u[rows], best_v[rows] = u_w[winners], v_w[winners]
        best_part[rows], best_residual[rows] = now.part[winners], residual[winners]

        # A root in the widened cell with the ray steeper than the widened cell's cone is
        # the widened piece's only crossing: the widened cell becomes the ray's certificate.
        certified = np.flatnonzero(genuine & in_wide & ~now.grazing_wide)
        rows = r[certified]
        cert[0][rows] = now.part[certified]
        cert[1][rows] = now.u0[certified] - wide_u[certified]
        cert[2][rows] = now.u1[certified] + wide_u[certified]
        cert[3][rows] = now.v0[certified] - wide_v[certified]
        cert[4][rows] = now.v1[certified] + wide_v[certified]
        deepest = now.level >= max_level
        # Resolved: the piece's only crossing was found (inside the cell, or inside the
        # widened cell with the ray steeper than its cone, so the cell itself has none) —
        # whether or not it lies in [t_min, t_max).
        resolved = genuine & ((in_cell & ~now.grazing) | (in_wide & ~now.grazing_wide)) | deepest
        lost = deepest & ~(genuine & in_wide)
        stats.unresolved += int(lost.sum())
        unresolved_ray[r[lost]] = True
        split = np.flatnonzero(~resolved)
        if not nearest:
            split = split[~np.isfinite(best_t[r[split]])]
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
                np.minimum(t_max, best_t),
            )
            pending = _Pending.join(pending, children)
    stats.failed_seeds = stats.seeds - stats.converged_seeds
    hit = np.isfinite(best_t)
    stats.failures = int((unresolved_ray & ~hit).sum())
    rows = np.flatnonzero(hit)
    stats.hits = int(rows.size)
    found = {
        "ray": rows,
        "t": best_t[rows],
        "u": best_u[rows],
        "v": best_v[rows],
        "part": best_part[rows],
        "residual": best_residual[rows],
    }
    return found, stats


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
