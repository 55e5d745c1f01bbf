"""Stability, category 9 for the Bézier patches (the teapot's collapsed lid and bottom edges), the
Möbius strip and the Klein bottle: poles and collapsed edges, folds with several preimages along
one ray (the NEAREST must win), seams including twisted ones, silhouettes, and Newton near
singular Jacobians.

Reference (independent of the intersector's seeding, tiling and acceptance): every crossing of
the ray with a dense chord mesh (``DENSE`` cells per parameter per patch, triangles widened by
0.25 in barycentric terms so that crossings just beyond a silhouette are kept), each refined by
plain undamped float64 Newton on (u, v, t) for 60 iterations, kept when its residual is at the
rounding floor (1e-13 of the size) with parameters inside the domain; the nearest t ≥ 0 wins. The
reference's own error off tangency is a few ulps over |n·d̂| (≲ 1e-13 of the size here), so each
case allows the hit's own ``error`` plus ``REFERENCE_SLACK`` = 1e-11 of the size. Hit/miss must
agree where the reference's nearest crossing has |n·d̂| ≥ ``CLEAR_SLOPE`` (1e-3, well outside
the √(residual tolerance) band where a silhouette decision is a matter of rounding).
"""

import numpy as np

from core import BezierPatch, BezierPatches, KleinBottle, Mobius, Rays
from tests.core.support import full_only, random_directions, sized

REFERENCE_SLACK = 1e-11
CLEAR_SLOPE = 1e-3


def _dense_roots(surface, origin, direction, dense):
    """All refined crossings (t, u, v, part, |n·d̂|) of one ray with the dense chord mesh."""
    (u_lo, u_hi), (v_lo, v_hi) = surface.domain
    uu, vv = np.meshgrid(
        np.linspace(u_lo, u_hi, dense + 1), np.linspace(v_lo, v_hi, dense + 1), indexing="ij"
    )
    found = []
    size = float(np.linalg.norm(np.maximum(*(np.abs(b) for b in surface.bounds()))))
    for part in range(surface._part_count):
        grid, _, _ = surface._evaluate(uu, vv, np.full(uu.shape, part))
        a, b, c, d = grid[:-1, :-1], grid[1:, :-1], grid[1:, 1:], grid[:-1, 1:]
        pa, pb, pc, pd = (
            np.stack([uu, vv], -1)[s]
            for s in (
                (slice(None, -1), slice(None, -1)),
                (slice(1, None), slice(None, -1)),
                (slice(1, None), slice(1, None)),
                (slice(None, -1), slice(1, None)),
            )
        )
        v0 = np.concatenate([a, a]).reshape(-1, 3)
        e1 = np.concatenate([b - a, c - a]).reshape(-1, 3)
        e2 = np.concatenate([c - a, d - a]).reshape(-1, 3)
        q0 = np.concatenate([pa, pa]).reshape(-1, 2)
        f1 = np.concatenate([pb - pa, pc - pa]).reshape(-1, 2)
        f2 = np.concatenate([pc - pa, pd - pa]).reshape(-1, 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            p = np.cross(direction, e2)
            inv = 1.0 / np.einsum("ij,ij->i", e1, p)
            s = origin - v0
            b1 = np.einsum("ij,ij->i", s, p) * inv
            q = np.cross(s, e1)
            b2 = (q @ direction) * inv
            t = np.einsum("ij,ij->i", e2, q) * inv
            keep = (b1 >= -0.25) & (b2 >= -0.25) & (b1 + b2 <= 1.25) & np.isfinite(t)
        params = q0[keep] + b1[keep, None] * f1[keep] + b2[keep, None] * f2[keep]
        u, v, tt = params[:, 0].copy(), params[:, 1].copy(), t[keep].copy()
        pp = np.full(u.shape, part)
        for _ in range(60):
            point, p_u, p_v = surface._evaluate(u, v, pp)
            f = point - origin - tt[:, None] * direction
            jac = np.stack([p_u, p_v, np.broadcast_to(-direction, p_u.shape)], axis=-1)
            with np.errstate(all="ignore"):
                step = (
                    np.linalg.solve(jac + 0.0, -f[..., None])[..., 0]
                    if len(u)
                    else np.zeros((0, 3))
                )
            step = np.where(np.isfinite(step), step, 0.0)
            u, v, tt = u + step[:, 0], v + step[:, 1], tt + step[:, 2]
        point, p_u, p_v = surface._evaluate(u, v, pp)
        residual = np.linalg.norm(point - origin - tt[:, None] * direction, axis=1)
        uw, vw = surface.wrap(u, v)
        # The intersector's own rim slack (PARAMETRIC_DOMAIN_SLACK, 1e-10 of the span): a ray
        # through a rim is a hit within it.
        su, sv = 1e-10 * (u_hi - u_lo), 1e-10 * (v_hi - v_lo)
        inside = (uw >= u_lo - su) & (uw <= u_hi + su) & (vw >= v_lo - sv) & (vw <= v_hi + sv)
        good = (residual <= 1e-13 * (size + np.linalg.norm(origin))) & inside & (tt >= 0.0)
        normal = surface._normal_at(np.clip(uw, u_lo, u_hi), np.clip(vw, v_lo, v_hi), pp)
        slope = np.abs(normal @ direction) / np.linalg.norm(direction)
        found += list(zip(tt[good], slope[good], strict=True))
    return found


def _check(surface, origins, directions, dense, min_roots=None):
    """The contract against the dense reference; returns the reference's crossing counts."""
    hits = surface.intersect(Rays(origins, directions))
    lo, hi = surface.bounds()
    size = float(np.linalg.norm(hi - lo))
    speed = np.linalg.norm(directions, axis=1)
    counts = []
    assert not np.isnan(hits.t[hits.hit]).any()
    assert np.allclose(np.linalg.norm(hits.normal[hits.hit], axis=1), 1.0, atol=1e-14, rtol=0)
    for i in range(len(origins)):
        roots = _dense_roots(surface, origins[i], directions[i], dense)
        counts.append(len({round(t * speed[i], 9) for t, _ in roots}))
        if not roots:
            # Only a silhouette graze the dense mesh could not refine, or a rim crossing within
            # the rounding of the rim (1e-9 of the span), may be reported.
            if hits.hit[i]:
                slope = abs(hits.normal[i] @ directions[i]) / speed[i]
                (u_lo, u_hi), (v_lo, v_hi) = surface.domain
                u, v = hits.uv[i]
                on_rim = min(abs(v - v_lo), abs(v - v_hi)) <= 1e-9 * (v_hi - v_lo) or min(
                    abs(u - u_lo), abs(u - u_hi)
                ) <= 1e-9 * (u_hi - u_lo)
                assert slope < CLEAR_SLOPE or on_rim, (i, slope, hits.uv[i])
            continue
        t_ref, slope_ref = min(roots)
        if slope_ref >= CLEAR_SLOPE:
            assert hits.hit[i], (i, t_ref, slope_ref)
        if hits.hit[i]:
            # Nearest wins: a farther preimage would be off by the gap between the sheets.
            error = abs(hits.t[i] - t_ref) * speed[i]
            assert error <= hits.error[i] + REFERENCE_SLACK * size, (i, error, hits.error[i])
    if min_roots is not None:
        assert max(counts) >= min_roots  # the case really has several preimages per ray
    return counts


def _towards(rng, count, targets, distance):
    directions = random_directions(rng, count)
    return targets - distance * directions, directions


# -- Bézier: collapsed edges ------------------------------------------------------------------


def _dome_patch():
    """A bicubic patch whose v = 1 edge collapses to the apex (0, 0, 1): four equal controls."""
    control = np.zeros((4, 4, 3))
    for i in range(4):
        angle = np.pi * i / 3.0
        for j in range(4):
            radius = 1.0 - j / 3.0
            control[i, j] = [radius * np.cos(angle), radius * np.sin(angle), 1.0 - (1 - j / 3) ** 2]
    return control


def test_bezier_collapsed_edge_apex_and_silhouette(rng):
    patch = BezierPatch(_dome_patch())
    count = sized(12, 60)
    # Down onto the collapsed edge (the apex), where ∂P/∂u = 0 along the whole edge: offsets of
    # 1e-12…1e-3 from it, nearly vertical.
    offset = 10.0 ** rng.uniform(-12, -3, (count, 1)) * random_directions(rng, count) * [1, 1, 0]
    origins = np.array([0.0, 0.0, 3.0]) + offset
    directions = np.column_stack([rng.uniform(-1e-3, 1e-3, (count, 2)), -np.ones(count)])
    _check(patch, origins, directions, sized(128, 256))
    # Slanted rays at the apex and across the open rims (silhouettes of the patch's boundary).
    origins, directions = _towards(
        rng, count, np.array([0.0, 0.0, 1.0]) + rng.uniform(-0.05, 0.05, (count, 3)), 3.0
    )
    _check(patch, origins, directions, sized(128, 256))


def test_teapot_lid_knob_and_bottom_collapsed_edges(rng):
    teapot = BezierPatches.teapot()
    count = sized(3, 30)
    # Straight down the axis through the lid knob's collapsed edge (several patches meet at
    # one point: x = y = 0, z = 3.15), then the lid and the body's bottom — nearest wins.
    offset = 10.0 ** rng.uniform(-12, -3, (count, 1)) * random_directions(rng, count) * [1, 1, 0]
    down = np.column_stack([rng.uniform(-1e-4, 1e-4, (count, 2)), -np.ones(count)])
    _check(teapot, np.array([0.0, 0.0, 5.0]) + offset, down, sized(16, 64))
    # Up the axis into the collapsed bottom centre.
    _check(teapot, np.array([0.0, 0.0, -2.0]) + offset, -down, sized(16, 64))


@full_only
def test_teapot_random_rays_nearest_of_many_sheets(rng):
    teapot = BezierPatches.teapot()
    lo, hi = teapot.bounds()
    origins, directions = _towards(rng, 40, rng.uniform(lo, hi, (40, 3)), 8.0)
    _check(teapot, origins, directions, 48, min_roots=3)


# -- Möbius strip: the twisted seam, the rim, several sheets ------------------------------------


def test_mobius_twisted_seam_rim_and_nearest_sheet(rng):
    strip = Mobius(1.0, 0.4)
    count = sized(12, 60)
    # Onto the twisted seam u = 0 (the half-plane y = 0, x > 0), where P(2π, v) = P(0, −v).
    targets = np.column_stack(
        [1.0 + rng.uniform(-0.35, 0.35, count), np.zeros(count), np.zeros(count)]
    )
    _check(strip, *_towards(rng, count, targets, 3.0), sized(96, 256))
    # Through the rim |v| = w (silhouette of the boundary) at random u.
    u = rng.uniform(0, 2 * np.pi, count)
    rim = strip.point(u, 0.4 * rng.choice([-1, 1], count))
    _check(strip, *_towards(rng, count, rim, 3.0), sized(96, 256))
    # Along the axis and nearly horizontal through the hole: rays meeting several sheets.
    origins = np.column_stack(
        [rng.uniform(-2, 2, count), np.full(count, -3.0), rng.uniform(-0.1, 0.1, count)]
    )
    directions = np.column_stack(
        [rng.uniform(-0.2, 0.2, count), np.ones(count), rng.uniform(-0.05, 0.05, count)]
    )
    _check(strip, origins, directions, sized(96, 256), min_roots=2)


# -- Klein bottle: self-intersection (folds with several preimages), twisted seam --------------


def test_klein_bottle_self_intersection_and_twisted_seam(rng):
    bottle = KleinBottle(2.0)
    count = sized(8, 40)
    # Rays through the figure-eight's self-intersection circle (q = z = 0: radius 2 in the XY
    # plane), where two sheets cross and Newton's Jacobian turns ill-conditioned between them.
    angle = rng.uniform(0, 2 * np.pi, count)
    on_fold = np.column_stack([2.0 * np.cos(angle), 2.0 * np.sin(angle), np.zeros(count)])
    _check(
        bottle,
        *_towards(rng, count, on_fold + rng.uniform(-1e-6, 1e-6, (count, 3)), 6.0),
        sized(96, 192),
    )
    # Onto the twisted seam u = 0 (y = 0, x > 0), and horizontal rays crossing many sheets.
    seam = np.column_stack(
        [2.0 + rng.uniform(-1, 1, count), np.zeros(count), rng.uniform(-1, 1, count)]
    )
    _check(bottle, *_towards(rng, count, seam, 6.0), sized(96, 192))
    origins = np.column_stack(
        [np.full(count, -6.0), rng.uniform(-2.5, 2.5, count), rng.uniform(-0.8, 0.8, count)]
    )
    directions = np.column_stack([np.ones(count), rng.uniform(-0.1, 0.1, (count, 2))])
    _check(bottle, origins, directions, sized(96, 192), min_roots=4)
