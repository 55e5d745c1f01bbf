"""A surface under nonlinear deformations (Simple Deform stacks) and an affine placement.

A world point x lies on D(S) when some preimage p ∈ D⁻¹(x) lies on S. A ray o + t·d is first
mapped into the object's local frame by the affine ``local_from_world`` (once per object; t is
unchanged, as in ``Instance``). There its preimage is a curve c(t) = D⁻¹(o + t·d) — several
curves where D is not injective (the branches of ``preimages``). The curve is followed in chords
(Barr 1986 follows the same curved ray): the step in t is bounded by the analytic Jacobian,
Δt = DEFORM_STEP_FRACTION · size(S) / |J⁻¹·d|, so a chord moves at most that fraction of S's
size. Each chord is intersected *exactly* with S by the surface's own ``intersect`` (so parts,
caps, finite extents and clip boxes behave exactly as for S), which brackets the crossing
between two ray parameters; the bracket is halved (a chord per half, the first half first, so
the nearest crossing wins) until its preimage is shorter than DEFORM_RELATIVE_TOLERANCE · size.
Both fractions are the family's accuracy choices (``step_fraction=``, ``relative_tolerance=``
of the constructor; measured for error and time in docs/accuracy.md).
Branches are followed by index (the same preimage formula) where that is continuous, else by the
nearest continuous candidate; where D folds (a bend past its centre), branches are born and die
in pairs between samples, and the chord from a birth (to a death), found by bisection in t, is
tested too, so a fold's near sheet is not stepped over.

Normals are S's exact normals at the preimage carried by J⁻ᵀ (Barr 1984), J the Jacobian of the
whole map (deformations, then the affine matrix), and renormalised. The error bound is the final
bracket's length along the ray, plus the last chord's own hit error (S's bound, large for a
grazing chord) stretched by ‖J‖₂, plus rounding.
"""

import numpy as np

from ..affine import Affine
from ..rays import Hits, Rays
from ..surface import Surface
from ..tolerances import (DEFORM_BOUNDS_SAMPLES, DEFORM_CONTINUITY, DEFORM_MAX_REFINEMENTS,
                          DEFORM_MAX_STEPS, DEFORM_RELATIVE_TOLERANCE, DEFORM_STEP_FRACTION,
                          POINT_ROUNDINGS, gamma)
from ..validation import positive


def _norm(vectors):
    return np.sqrt(np.einsum("...i,...i->...", vectors, vectors))


class DeformedSurface(Surface):
    """``surface`` deformed by ``deformations`` (in order, object-local) then placed by ``matrix``.

    Parameters
    ----------
    surface : implicit or parametric core surface
        S in its local frame; it must be bounded (finite ``bounds()``).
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

    Raises
    ------
    ValueError
        If the surface is unbounded, the matrix is singular, or ``step_fraction`` /
        ``relative_tolerance`` is not a positive finite number (``step_fraction`` above 1).
    """

    def __init__(self, surface, deformations=(), matrix=None, name="", *, step_fraction=None,
                 relative_tolerance=None):
        self.step_fraction = positive(
            "step_fraction", DEFORM_STEP_FRACTION if step_fraction is None else step_fraction)
        if self.step_fraction > 1.0:
            raise ValueError(f"step_fraction must be at most 1 (a chord no longer than the "
                             f"surface's size), got {self.step_fraction!r}")
        self.relative_tolerance = positive(
            "relative_tolerance",
            DEFORM_RELATIVE_TOLERANCE if relative_tolerance is None else relative_tolerance)
        self.surface = surface
        self.deformations = [d for d in deformations if not getattr(d, "is_identity", False)]
        self.world_from_local = (Affine.identity() if matrix is None
                                 else matrix if isinstance(matrix, Affine) else Affine(matrix))
        self.local_from_world = self.world_from_local.inverse()
        self.name = str(name)
        lo, hi = (np.asarray(v, dtype=np.float64) for v in surface.bounds())
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            raise ValueError("surface must be bounded to be deformed (an infinite plane or an "
                             "unclipped quadric has no finite extent along the deform axis)")
        self._local_lo, self._local_hi = lo, hi
        #: Size of S: its largest half-extent, the scale of the step and the tolerance.
        self.size = 0.5 * float(np.max(hi - lo))
        self._deformed_lo, self._deformed_hi = self._deformed_bounds()

    def __repr__(self):
        return (f"DeformedSurface({self.surface!r}, {self.deformations!r}, name={self.name!r}, "
                f"step_fraction={self.step_fraction!r}, "
                f"relative_tolerance={self.relative_tolerance!r})")

    # -- the map -------------------------------------------------------------------------------
    def deform(self, points):
        """The deformations alone (object-local to deformed object-local), (N, 3)."""
        points = np.asarray(points, dtype=np.float64)
        for deformation in self.deformations:
            points = deformation.apply(points)
        return points

    def apply(self, points):
        """World image of (N, 3) undeformed local points: M · D(p)."""
        return self.world_from_local.apply_points(self.deform(points))

    def local_jacobian(self, points):
        """∂D/∂p of the deformations at (N, 3) undeformed points, (N, 3, 3)."""
        points = np.asarray(points, dtype=np.float64)
        jac = np.broadcast_to(np.eye(3), (points.shape[0], 3, 3)).copy()
        for deformation in self.deformations:
            jac = deformation.jacobian(points) @ jac
            points = deformation.apply(points)
        return jac

    def jacobian(self, points):
        """∂(M·D)/∂p at (N, 3) undeformed points, (N, 3, 3)."""
        return self.world_from_local.linear @ self.local_jacobian(points)

    def map_normals(self, points, normals):
        """World unit normals of D(S) from S's normals at undeformed points: J⁻ᵀ·n, (N, 3).

        Outward stays outward, also where det J < 0: the covector map keeps the sign of n·v for
        every tangent-or-not vector v carried by J.
        """
        jac = self.jacobian(points)
        mapped = np.linalg.solve(np.swapaxes(jac, 1, 2), np.asarray(normals)[:, :, None])[:, :, 0]
        return mapped / _norm(mapped)[:, None]

    def preimages(self, points):
        """All preimages under the deformations of (N, 3) deformed local points: (N, K, 3)."""
        cands = np.asarray(points, dtype=np.float64)[:, None, :]
        for deformation in reversed(self.deformations):
            count, k = cands.shape[:2]
            more = deformation.preimages(cands.reshape(-1, 3))
            cands = more.reshape(count, k * more.shape[1], 3)
        return cands

    # -- bounds --------------------------------------------------------------------------------
    def _deformed_bounds(self):
        n = DEFORM_BOUNDS_SAMPLES
        axes = [np.linspace(self._local_lo[i], self._local_hi[i], n) for i in range(3)]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
        images = self.deform(grid.reshape(-1, 3)).reshape(n, n, n, 3)
        pad = 0.0
        for axis in range(3):
            steps = np.diff(images, axis=axis)
            pad = max(pad, float(_norm(steps).max()) if steps.size else 0.0)
        flat = images.reshape(-1, 3)
        return flat.min(axis=0) - pad, flat.max(axis=0) + pad

    def bounds(self):
        """World axis-aligned bounds containing D(S) (sampled, padded by a Lipschitz bound)."""
        lo, hi = self._deformed_lo, self._deformed_hi
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])
        mapped = self.world_from_local.apply_points(corners)
        return mapped.min(axis=0), mapped.max(axis=0)

    # -- queries -------------------------------------------------------------------------------
    def _intersect(self, rays, fields, stats):
        """Nearest hits of world-space ``rays`` with M·D(S), in world space (see ``Hits``)."""
        count = len(rays)
        hits = Hits.misses(count)
        origins = self.local_from_world.apply_points(rays.origins)
        directions = self.local_from_world.apply_vectors(rays.directions)
        t_lo, t_hi = self._clip(origins, directions, rays.t_min, rays.t_max)
        rows = np.flatnonzero(t_lo < t_hi)
        if rows.size == 0:
            return hits
        found = self._march(origins[rows], directions[rows], t_lo[rows], t_hi[rows])
        ok = np.isfinite(found["t"])
        rows, sub = rows[ok], {key: value[ok] for key, value in found.items()}
        if rows.size == 0:
            return hits
        t = sub["t"]
        world_o, world_d = rays.origins[rows], rays.directions[rows]
        hits.t[rows] = t
        hits.part[rows] = sub["part"]
        hits.instance[rows] = 0
        if "point" in fields:
            hits.point[rows] = world_o + t[:, None] * world_d
        if "normal" in fields:
            hits.normal[rows] = self.map_normals(sub["point"], sub["normal"])
        if "uv" in fields:
            hits.uv[rows] = sub["uv"]
        if "error" not in fields:
            return hits
        world_size = (np.abs(world_o).sum(axis=1) + np.abs(t) * np.abs(world_d).sum(axis=1))
        # The last chord's own hit error (S's bound, in S's frame: a grazing chord's double
        # root) carried to the world by the largest stretch ‖J‖₂ of the whole map there.
        stretch = np.linalg.norm(self.jacobian(sub["point"]), ord=2, axis=(1, 2))
        hits.error[rows] = (sub["width"] * _norm(world_d) + stretch * sub["local_error"]
                            + gamma(POINT_ROUNDINGS) * world_size)
        return hits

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
                    moved = np.stack([np.linalg.lstsq(j, v, rcond=None)[0]
                                      for j, v in zip(jac, d)])
            speed[valid] = np.where(np.isfinite(_norm(moved)), _norm(moved), np.inf)
        return speed

    def _chords(self, starts, ends):
        """Exact hits of S on chords starts → ends (M, 3): (τ in [0, 1), local Hits)."""
        directions = ends - starts
        ok = np.isfinite(starts).all(axis=1) & np.isfinite(ends).all(axis=1) & \
            np.any(directions != 0.0, axis=1)
        tau = np.full(starts.shape[0], np.inf)
        local = Hits.misses(starts.shape[0])
        if ok.any():
            sub = self.surface.intersect(Rays._trusted(starts[ok], directions[ok],
                                                       np.zeros(ok.sum()), np.ones(ok.sum())))
            tau[ok] = sub.t
            for field in ("t", "point", "normal", "uv", "part", "error"):
                getattr(local, field)[ok] = getattr(sub, field)
        return tau, local

    def _march(self, origins, directions, t_lo, t_hi):
        n = origins.shape[0]
        size = self.size
        result = {"t": np.full(n, np.inf), "point": np.full((n, 3), np.nan),
                  "normal": np.full((n, 3), np.nan), "uv": np.full((n, 2), np.nan),
                  "part": np.full(n, -1, dtype=np.int64), "width": np.full(n, np.inf),
                  "local_error": np.zeros(n)}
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
            speed = self._speed(cur, d)
            best = speed.max(axis=1, where=np.isfinite(speed), initial=0.0)
            step = np.where(best > 0.0, fraction * size / np.where(best > 0, best, 1),
                            fallback / _norm(d))
            t_next = np.minimum(t_cur + step, t_hi[active])
            nxt = self.preimages(o + t_next[:, None] * d)
            speed_next = self._speed(nxt, d)
            # Pair each current candidate with its nearest next candidate (same branch).
            gap = _norm(cur[:, :, None, :] - nxt[:, None, :, :])           # (m, K, K)
            gap = np.where(np.isnan(gap), np.inf, gap)
            partner = np.argmin(gap, axis=2)
            m, k = partner.shape
            rows = np.arange(m)[:, None]
            distance = gap[rows, np.arange(k)[None, :], partner]
            predicted = (t_next - t_cur)[:, None] * np.maximum(
                np.where(np.isfinite(speed), speed, 0.0),
                np.where(np.isfinite(speed_next), speed_next, 0.0)[rows, partner])
            # The slack for a zero predicted move is the fixed DEFORM_RELATIVE_TOLERANCE, not the
            # chosen refinement tolerance: branch continuity is not an accuracy choice.
            linked = distance <= DEFORM_CONTINUITY * predicted + DEFORM_RELATIVE_TOLERANCE * size
            # A candidate keeps its own index (the same preimage formula, so the same branch)
            # when that is continuous too: near a fold two branches are closer to each other
            # than a step, and the nearest partner would jump between them.
            own = np.broadcast_to(np.arange(k)[None, :], (m, k))
            own_distance = gap[rows, own, own]
            own_predicted = (t_next - t_cur)[:, None] * np.maximum(
                np.where(np.isfinite(speed), speed, 0.0),
                np.where(np.isfinite(speed_next), speed_next, 0.0))
            keep_own = own_distance <= (DEFORM_CONTINUITY * own_predicted
                                        + DEFORM_RELATIVE_TOLERANCE * size)
            partner = np.where(keep_own, own, partner)
            linked = linked | keep_own
            ends = np.where(linked[:, :, None], nxt[rows, partner], np.nan)
            # Chords must not straddle a limit plane (D's Jacobian jumps there): split them at
            # the crossing, found by bisection in t.
            t0 = np.broadcast_to(t_cur[:, None], (m, k)).copy()
            t1 = np.broadcast_to(t_next[:, None], (m, k)).copy()
            tk, pk = t1.copy(), ends.copy()
            straddle = linked & np.any(self.region(cur.reshape(-1, 3)) !=
                                       self.region(ends.reshape(-1, 3)), axis=1).reshape(m, k)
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
            tau_a, _ = self._chords(cur.reshape(-1, 3), pk.reshape(-1, 3))
            tau_b, _ = self._chords(pk.reshape(-1, 3), np.where(straddle[:, :, None], ends,
                                                                 np.nan).reshape(-1, 3))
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
            self._born_and_dying(o, d, t_cur, t_next, cur, nxt, partner, linked,
                                 t_all, t_left, t_right, p_left, p_right)
            flat = t_all.reshape(m, -1)
            first = np.argmin(flat, axis=1)
            r = np.arange(m)
            hit = np.isfinite(flat[r, first])
            if hit.any():
                h = np.flatnonzero(hit)
                b, c = np.divmod(first[h], 4)
                brackets.append((active[h], t_left[h, b, c], t_right[h, b, c],
                                 p_left[h, b, c], p_right[h, b, c]))
            keep = ~hit & (t_next < t_hi[active])
            active, t_cur, cur = active[keep], t_next[keep], nxt[keep]
        for index, tl, tr, pl, pr in brackets:
            self._refine(result, index, origins[index], directions[index], tl, tr, pl, pr)
        return result

    def _born_and_dying(self, origins, directions, t_cur, t_next, cur, nxt, partner, linked,
                        t_all, t_left, t_right, p_left, p_right):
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
        for column, events in ((2, valid_nxt & ~partnered & ~valid_cur),
                               (3, valid_cur & ~linked & ~valid_nxt)):
            i, j = np.nonzero(events)
            if i.size == 0:
                continue
            born = column == 2
            # Bisect [t_invalid, t_valid] on the validity of candidate j.
            t_bad = np.where(born, t_cur[i], t_next[i])
            t_good = np.where(born, t_next[i], t_cur[i])
            p_good = nxt[i, j] if born else cur[i, j]
            for _ in range(DEFORM_MAX_REFINEMENTS):
                tm = 0.5 * (t_bad + t_good)
                pm = self.preimages(origins[i] + tm[:, None] * directions[i])[np.arange(i.size), j]
                ok = np.isfinite(pm).all(axis=1)
                t_good, p_good = np.where(ok, tm, t_good), np.where(ok[:, None], pm, p_good)
                t_bad = np.where(ok, t_bad, tm)
                if np.all(np.abs(t_good - t_bad) <= self.relative_tolerance *
                          np.maximum(np.abs(t_good), 1.0)):
                    break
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

    def region(self, points):
        """Region signature of (N, 3) undeformed points: one limit side per deformation, (N, L)."""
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
            open_[rows[~(in_a | in_b)]] = False           # the curve grazes: keep the last hit
        result["t"][index] = tl + tau * (tr - tl)
        result["width"][index] = tr - tl
        result["local_error"][index] = local.error
        for field in ("point", "normal", "uv", "part"):
            result[field][index] = getattr(local, field)
