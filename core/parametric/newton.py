"""Ray intersection of parametric surfaces: coarse-mesh seeds, then Newton on (u, v, t).

Two stages, split as PBRT-v4 splits root finding from geometry (``occluded`` uses only this
module; ``ParametricSurface.intersect`` adds normals and error bounds for the kept roots):

1. **Seeding.** The surface is sampled on a coarse (u, v) grid (``seed_resolution`` cells per
   patch), each cell split into two triangles, and the cells grouped into tiles with bounding
   boxes. Each ray is tested against the tiles' boxes, then (Möller–Trumbore) against the
   triangles of the tiles it meets. Every triangle it crosses gives a start (u, v, t): the
   barycentric interpolation of the corners' parameters and the ray parameter of the crossing.
   Triangles are widened by ``PARAMETRIC_SEED_WIDENING`` in barycentric terms so that rays
   grazing the exact surface just outside the chord mesh (silhouettes) still get seeds; a widened
   candidate in the same cell as an ordinary candidate of the same ray is a duplicate and dropped.
2. **Newton.** F(u, v, t) = P(u, v) − (o + t·d) = 0 is solved from every seed at once
   (vectorised over seeds; the loop is over iterations), the Jacobian [∂P/∂u, ∂P/∂v, −d] inverted
   by Cramer's rule (its inverse's rows are cross products of its columns over the determinant).
   Steps are limited to ``PARAMETRIC_MAX_STEP`` of the domain per parameter. A seed converges when
   |F| ≤ residual_tolerance · (size + |o| + |t|·|d|); converged roots are mapped into the domain
   (``surface.wrap``: periodic and twisted seams), kept when inside it and in [t_min, t_max), and
   the NEAREST kept root of each ray wins.

A ray with ordinary (unwidened) seeds none of which converged is a *failure*: it is reported as
a miss and counted in ``NewtonStats.failures``. That also counts rays that cross the chord mesh
where the exact surface bends away from it (no root exists there), which only a reference can
tell apart; rays with only widened seeds that did not converge are near misses of a silhouette,
counted separately in ``NewtonStats.widened_misses``.
"""

from dataclasses import dataclass

import numpy as np

from ..tolerances import (PARAMETRIC_DOMAIN_SLACK, PARAMETRIC_MAX_STEP, PARAMETRIC_SEED_TILES,
                          PARAMETRIC_SEED_WIDENING)

#: Work arrays are processed in blocks of about this many (ray, tile) or (ray, triangle) pairs,
#: so memory stays bounded for millions of rays (a memory choice, not an accuracy one).
_PAIR_BLOCK = 1 << 20


@dataclass
class NewtonStats:
    """What the last intersection cost and where it gave up.

    Attributes
    ----------
    rays : int
        Rays asked.
    seeds : int
        Newton starts (after dropping duplicate widened candidates).
    widened_seeds : int
        Of those, starts from widened triangles only.
    iterations : int
        Newton iterations over all seeds (one evaluation of P and its partials each).
    converged_seeds, failed_seeds : int
        Seeds whose iteration reached the residual tolerance, and those that did not.
    failures : int
        Rays with ordinary seeds none of which converged: reported as misses.
    widened_misses : int
        Rays with only widened seeds, none converged (near misses of a silhouette).
    hits : int
        Rays with an accepted root.
    residual_tolerance : float
    max_iterations : int
    """

    rays: int = 0
    seeds: int = 0
    widened_seeds: int = 0
    iterations: int = 0
    converged_seeds: int = 0
    failed_seeds: int = 0
    failures: int = 0
    widened_misses: int = 0
    hits: int = 0
    residual_tolerance: float = float("nan")
    max_iterations: int = 0

    @property
    def mean_iterations(self):
        """Newton iterations per seed (NaN when there were none)."""
        return self.iterations / self.seeds if self.seeds else float("nan")


def _cross(a, b):
    """Cross product over the last axis, broadcasting the others."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _dot(a, b):
    """Dot product over the last axis, broadcasting the others."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


class SeedMesh:
    """The coarse triangle mesh of a surface's (u, v) grid, in tiles, for seeding Newton.

    Attributes
    ----------
    origin, edge1, edge2 : (T, 3) float
        Triangle corner V0 and edges V1 − V0, V2 − V0.
    uv_origin, uv_edge1, uv_edge2 : (T, 2) float
        The same in parameter space.
    part, cell_i, cell_j : (T,) int
        Patch and grid cell of each triangle.
    tile_lo, tile_hi : (B, 3) float
        Tile boxes, widened to contain the widened triangles.
    tile_triangles : (B, K) int
        Triangles of each tile, −1 padding.
    size : float
        Magnitude of the surface's coordinates (scale of the residual test).
    """

    def __init__(self, surface, resolution):
        nu, nv = (int(n) for n in resolution)
        if nu < 1 or nv < 1:
            raise ValueError(f"seed_resolution must be two positive integers, got {resolution!r}")
        (u_lo, u_hi), (v_lo, v_hi) = surface.domain
        parts = surface._part_count
        self.resolution = (nu, nv)
        u = np.linspace(u_lo, u_hi, nu + 1)
        v = np.linspace(v_lo, v_hi, nv + 1)
        uu, vv, pp = np.meshgrid(u, v, np.arange(parts), indexing="ij")   # (nu+1, nv+1, parts)
        corners, _, _ = surface._evaluate(uu.ravel(), vv.ravel(), pp.ravel())
        grid = corners.reshape(nu + 1, nv + 1, parts, 3).transpose(2, 0, 1, 3)
        params = np.stack([uu, vv], axis=-1).transpose(2, 0, 1, 3)
        # Cells (part, i, j), two triangles each: (a, b, c) and (a, c, d) with a = (i, j),
        # b = (i+1, j), c = (i+1, j+1), d = (i, j+1).
        part, ci, cj = np.meshgrid(np.arange(parts), np.arange(nu), np.arange(nv), indexing="ij")
        part, ci, cj = part.ravel(), ci.ravel(), cj.ravel()
        a = (part, ci, cj)
        b = (part, ci + 1, cj)
        c = (part, ci + 1, cj + 1)
        d = (part, ci, cj + 1)
        first = [np.concatenate([grid[x], grid[y]]) for x, y in ((a, a), (b, c), (c, d))]
        first_uv = [np.concatenate([params[x], params[y]]) for x, y in ((a, a), (b, c), (c, d))]
        self.origin = first[0]
        self.edge1 = first[1] - first[0]
        self.edge2 = first[2] - first[0]
        self.uv_origin = first_uv[0]
        self.uv_edge1 = first_uv[1] - first_uv[0]
        self.uv_edge2 = first_uv[2] - first_uv[0]
        self.part = np.concatenate([part, part])
        self.cell_i = np.concatenate([ci, ci])
        self.cell_j = np.concatenate([cj, cj])
        lo, hi = surface.bounds()
        self.size = float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))
        if not np.isfinite(self.size):
            self.size = float(np.abs(grid).max())
        self._build_tiles(parts, nu, nv)

    def _build_tiles(self, parts, nu, nv):
        side = max(1, int(np.ceil(np.sqrt(parts * nu * nv / PARAMETRIC_SEED_TILES))))
        tiles_u, tiles_v = -(-nu // side), -(-nv // side)
        tile = (self.part * tiles_u + self.cell_i // side) * tiles_v + self.cell_j // side
        count = parts * tiles_u * tiles_v
        order = np.argsort(tile, kind="stable")
        sorted_tile = tile[order]
        starts = np.searchsorted(sorted_tile, np.arange(count))
        ends = np.searchsorted(sorted_tile, np.arange(count), side="right")
        width = int((ends - starts).max())
        slot = np.arange(order.size) - starts[sorted_tile]
        members = np.full((count, width), -1, dtype=np.int64)
        members[sorted_tile, slot] = order
        # Box of each tile: its triangles' corners, widened by the barycentric widening (a
        # widened triangle reaches 2·widening times its longest edge beyond its corners).
        v0, v1, v2 = self.origin, self.origin + self.edge1, self.origin + self.edge2
        tri_lo = np.minimum(np.minimum(v0, v1), v2)
        tri_hi = np.maximum(np.maximum(v0, v1), v2)
        longest = np.max([np.linalg.norm(e, axis=1) for e in
                          (self.edge1, self.edge2, self.edge2 - self.edge1)], axis=0)
        reach = 2.0 * PARAMETRIC_SEED_WIDENING * longest
        lo = np.full((count, 3), np.inf)
        hi = np.full((count, 3), -np.inf)
        np.minimum.at(lo, tile, tri_lo - reach[:, None])
        np.maximum.at(hi, tile, tri_hi + reach[:, None])
        self.tile_lo, self.tile_hi, self.tile_triangles = lo, hi, members
        # Triangle data packed per tile (padding slots NaN, which no test accepts).
        padded = np.maximum(members, 0)
        pad = (members < 0)[..., None]
        self.tile_origin = np.where(pad, np.nan, self.origin[padded])
        self.tile_edge1 = np.where(pad, np.nan, self.edge1[padded])
        self.tile_edge2 = np.where(pad, np.nan, self.edge2[padded])
        longest_edge = np.sqrt(np.maximum(_dot(self.tile_edge1, self.tile_edge1),
                                          _dot(self.tile_edge2, self.tile_edge2)))
        self.tile_reach = (1.0 + 2.0 * PARAMETRIC_SEED_WIDENING) * longest_edge
        self.tile_diagonal = np.linalg.norm(hi - lo, axis=1)

    # -- ray–tile and ray–triangle candidates ------------------------------------------------
    def _ray_tiles(self, origins, directions, t_min, t_max):
        """(ray, tile) pairs whose ray segment meets the tile's box."""
        rays_out, tiles_out = [], []
        tiles = self.tile_lo.shape[0]
        block = max(1, _PAIR_BLOCK // tiles)
        speed = np.linalg.norm(directions, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            for start in range(0, origins.shape[0], block):
                o = origins[start:start + block, None, :]
                d = directions[start:start + block, None, :]
                t1 = (self.tile_lo[None] - o) / d
                t2 = (self.tile_hi[None] - o) / d
                # fmin/fmax ignore the NaN of 0/0 (a ray in a slab's plane): that slab is then
                # unbounded, which only makes the test more generous.
                near = np.fmax.reduce(np.fmin(t1, t2), axis=2)
                far = np.fmin.reduce(np.fmax(t1, t2), axis=2)
                margin = self.tile_diagonal[None, :] / speed[start:start + block, None]
                keep = ((near <= far) & (far >= t_min[start:start + block, None] - margin)
                        & (near <= t_max[start:start + block, None] + margin))
                r, k = np.nonzero(keep)
                rays_out.append(r + start)
                tiles_out.append(k)
        return np.concatenate(rays_out), np.concatenate(tiles_out)

    def candidates(self, origins, directions, t_min, t_max):
        """Seed candidates: ray index, triangle, barycentric (b1, b2), t, and whether unwidened."""
        ray_of_pair, tile_of_pair = self._ray_tiles(origins, directions, t_min, t_max)
        width = self.tile_triangles.shape[1]
        block = max(1, _PAIR_BLOCK // width)
        speed = np.linalg.norm(directions, axis=1)
        widen = PARAMETRIC_SEED_WIDENING
        out = []
        for start in range(0, ray_of_pair.size, block):
            pair_ray = ray_of_pair[start:start + block]
            pair_tile = tile_of_pair[start:start + block]
            o, d = origins[pair_ray][:, None, :], directions[pair_ray][:, None, :]
            e1, e2 = self.tile_edge1[pair_tile], self.tile_edge2[pair_tile]
            # Möller–Trumbore (1997): barycentric coordinates and t by triple products, for
            # every triangle of the tile at once, (pairs, K).
            pvec = _cross(d, e2)
            with np.errstate(divide="ignore", invalid="ignore"):
                inv = 1.0 / _dot(e1, pvec)
                tvec = o - self.tile_origin[pair_tile]
                b1 = _dot(tvec, pvec) * inv
                qvec = _cross(tvec, e1)
                b2 = _dot(d, qvec) * inv
                t = _dot(e2, qvec) * inv
                # A seed may lie a widened triangle's reach outside [t_min, t_max) and still
                # converge to a root inside it.
                margin = self.tile_reach[pair_tile] / speed[pair_ray][:, None]
                widened = ((b1 >= -widen) & (b2 >= -widen) & (b1 + b2 <= 1.0 + widen)
                           & (t >= t_min[pair_ray][:, None] - margin)
                           & (t < t_max[pair_ray][:, None] + margin))
            pair, slot = np.nonzero(widened)
            b1, b2, t = b1[pair, slot], b2[pair, slot], t[pair, slot]
            inside = (b1 >= 0.0) & (b2 >= 0.0) & (b1 + b2 <= 1.0)
            out.append((pair_ray[pair], self.tile_triangles[pair_tile[pair], slot], b1, b2, t,
                        inside))
        if not out:
            empty = np.zeros(0)
            return (empty.astype(np.int64), empty.astype(np.int64), empty, empty, empty,
                    empty.astype(bool))
        return tuple(np.concatenate(column) for column in zip(*out))

    def drop_duplicate_widened(self, ray, tri, inside):
        """Mask of candidates to keep: a widened one in the same cell as an unwidened one goes.

        Only the same cell: widened candidates in neighbouring cells are kept, because a ray
        grazing the surface crosses it twice close together and the chord mesh's crossings can
        both lie nearer the far root, where Newton would send both seeds (measured on a
        sphere: 7 in 20 000 rays lost their near root when neighbours were dropped too).
        """
        nu, nv = self.resolution
        parts = int(self.part.max()) + 1 if self.part.size else 1
        cells = parts * nu * nv
        cell = (self.part[tri] * nu + self.cell_i[tri]) * nv + self.cell_j[tri]
        key = ray * cells + cell
        known = np.unique(key[inside])
        keep = inside.copy()
        widened = np.flatnonzero(~inside)
        if known.size == 0:
            keep[widened] = True
            return keep
        position = np.minimum(np.searchsorted(known, key[widened]), known.size - 1)
        keep[widened] = known[position] != key[widened]
        return keep


def find_roots(surface, rays, residual_tolerance, max_iterations, nearest=True):
    """Nearest accepted Newton root of each ray.

    Returns
    -------
    found : dict of arrays over the M rays hit
        ``ray`` (M,) int, ``t``, ``u``, ``v`` (M,) float, ``part`` (M,) int, ``residual`` (M,)
        float (|P(u, v) − (o + t·d)| at the root).
    stats : NewtonStats
    """
    mesh = surface._seed_mesh()
    origins, directions = rays.origins, rays.directions
    stats = NewtonStats(rays=len(rays), residual_tolerance=float(residual_tolerance),
                        max_iterations=int(max_iterations))
    ray, tri, b1, b2, t, inside = mesh.candidates(origins, directions, rays.t_min, rays.t_max)
    keep = mesh.drop_duplicate_widened(ray, tri, inside)
    ray, tri, b1, b2, t, inside = ray[keep], tri[keep], b1[keep], b2[keep], t[keep], inside[keep]
    uv = (mesh.uv_origin[tri] + b1[:, None] * mesh.uv_edge1[tri]
          + b2[:, None] * mesh.uv_edge2[tri])
    u, v = uv[:, 0].copy(), uv[:, 1].copy()
    part = mesh.part[tri]
    seeds = ray.size
    stats.seeds, stats.widened_seeds = int(seeds), int((~inside).sum())

    # Newton on F(u, v, t) = P(u, v) − o − t·d, all seeds at once.
    (u_lo, u_hi), (v_lo, v_hi) = surface.domain
    max_du, max_dv = PARAMETRIC_MAX_STEP * (u_hi - u_lo), PARAMETRIC_MAX_STEP * (v_hi - v_lo)
    o_all, d_all = origins[ray], directions[ray]
    base_scale = mesh.size + np.linalg.norm(o_all, axis=1)
    speed = np.linalg.norm(d_all, axis=1)
    converged = np.zeros(seeds, dtype=bool)
    residual = np.full(seeds, np.inf)
    active = np.arange(seeds)
    for _ in range(int(max_iterations)):
        if active.size == 0:
            break
        stats.iterations += int(active.size)
        o, d = o_all[active], d_all[active]
        ua, va, ta = u[active], v[active], t[active]
        point, p_u, p_v = surface._evaluate(ua, va, part[active])
        f = point - o - ta[:, None] * d
        norm_f = np.sqrt(_dot(f, f))
        done = norm_f <= residual_tolerance * (base_scale[active] + np.abs(ta) * speed[active])
        converged[active[done]] = True
        residual[active[done]] = norm_f[done]
        # Cramer's rule for J·Δ = −F with J = [P_u, P_v, −d]: rows of J⁻¹ are
        # (P_v × −d, −d × P_u, P_u × P_v) / det J.
        minus_d = -d
        row_u, row_v, row_t = _cross(p_v, minus_d), _cross(minus_d, p_u), _cross(p_u, p_v)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            inv = -1.0 / _dot(p_u, row_u)
            du, dv, dt = _dot(f, row_u) * inv, _dot(f, row_v) * inv, _dot(f, row_t) * inv
            limit = np.minimum(1.0, np.minimum(max_du / np.abs(du), max_dv / np.abs(dv)))
        limit = np.where(np.isnan(limit), 1.0, limit)
        ok = np.isfinite(du) & np.isfinite(dv) & np.isfinite(dt)
        # Seeds that just converged take this step too, as a polish: Newton's quadratic
        # convergence takes a residual below the tolerance to the rounding floor, so t is good
        # to a few ulps over |n·d̂| rather than to the tolerance. Their recorded residual is the
        # pre-step one, for the statistics only: on a grazing ray the step can move the root
        # far (or, on a near miss within the tolerance, there is no root to polish towards), so
        # ``_hit_error`` re-evaluates the residual at the reported (u, v, t) and bounds it to
        # second order along the ray.
        polish = done & ok & (limit == 1.0)
        step = ok & (polish | ~done)
        moved = active[step]
        u[moved] += limit[step] * du[step]
        v[moved] += limit[step] * dv[step]
        t[moved] += limit[step] * dt[step]
        active = active[~done & ok]
    stats.converged_seeds = int(converged.sum())
    stats.failed_seeds = int(seeds - stats.converged_seeds)

    # Map converged roots into the domain; keep those inside it and in [t_min, t_max).
    u_w, v_w = surface.wrap(u, v)
    accepted = converged.copy()
    for value, (lo, hi), periodic in ((u_w, (u_lo, u_hi), surface.periodic[0]),
                                      (v_w, (v_lo, v_hi), surface.periodic[1])):
        if not periodic:
            slack = PARAMETRIC_DOMAIN_SLACK * (hi - lo)
            accepted &= (value >= lo - slack) & (value <= hi + slack)
            np.clip(value, lo, hi, out=value)
    with np.errstate(invalid="ignore"):
        accepted &= (t >= rays.t_min[ray]) & (t < rays.t_max[ray])

    # Honest accounting of rays whose seeds all failed.
    count = len(rays)
    any_converged = np.zeros(count, dtype=bool)
    any_converged[ray[converged]] = True
    had_ordinary = np.zeros(count, dtype=bool)
    had_ordinary[ray[inside]] = True
    had_seed = np.zeros(count, dtype=bool)
    had_seed[ray] = True
    stats.failures = int((had_ordinary & ~any_converged).sum())
    stats.widened_misses = int((had_seed & ~had_ordinary & ~any_converged).sum())

    rows = np.flatnonzero(accepted)
    key_t = t[rows]
    order = np.lexsort((key_t, ray[rows]))
    rows = rows[order]
    first = np.concatenate([[True], ray[rows][1:] != ray[rows][:-1]]) if rows.size else \
        np.zeros(0, dtype=bool)
    rows = rows[first]
    stats.hits = int(rows.size)
    found = {"ray": ray[rows], "t": t[rows], "u": u_w[rows], "v": v_w[rows],
             "part": part[rows], "residual": residual[rows]}
    return found, stats
