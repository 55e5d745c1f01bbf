"""The cells' guaranteed bounds, and no lost hits against a dense-seeded brute-force reference.

1. Every cell's box, sphere and slab (``core.parametric.cells``) contain points sampled densely
   over the cell, for every family (interval bounds of the partials, Bézier hulls), on the
   base grid and on subdivided cells.
2. Rays aimed at random points in the INTERIOR of random cells (not only silhouettes), from
   outside the bounds, in directions from head-on to within 5° of tangent: every ray's hit/miss
   and t agree with a reference that runs Newton from every point of a dense (u, v) grid
   (200 × 200 per patch) near the ray and keeps the nearest converged root.
"""

import numpy as np
import pytest

from core import (
    BezierPatches,
    ParametricCone,
    ParametricCylinder,
    ParametricTorus,
    Rays,
)
from core.parametric.cells import Cells
from harness.catalogue import PARAMETRIC

# The catalogue's parametric shapes under this file's names (the test ids), and this file's own
# open cylinder and frustum sizes.
FAMILIES = {
    "sphere": PARAMETRIC["parametric sphere (1.3)"],
    "torus": PARAMETRIC["parametric torus"],
    "thick torus": PARAMETRIC["parametric torus (1, 0.6)"],
    "cylinder": lambda: ParametricCylinder(0.7, 2.0),
    "cone": lambda: ParametricCone(1.0, 0.2, 1.5),
    **{name: PARAMETRIC[name] for name in ("revolution", "mobius", "klein", "teapot")},
}


def _samples(cells, count):
    """(M, count², 2) parameters on a grid over each cell, boundary included."""
    s = np.linspace(0.0, 1.0, count)
    u = cells.u0[:, None, None] + (cells.u1 - cells.u0)[:, None, None] * s[None, :, None]
    v = cells.v0[:, None, None] + (cells.v1 - cells.v0)[:, None, None] * s[None, None, :]
    u, v = np.broadcast_arrays(u, v)
    return u.reshape(len(cells), -1), v.reshape(len(cells), -1)


def _check_cells(surface, cells):
    u, v = _samples(cells, 9)
    part = None if surface._part_count == 1 else np.broadcast_to(cells.part[:, None], u.shape)
    points = surface._evaluate(u.ravel(), v.ravel(), None if part is None else part.ravel())[0]
    points = points.reshape(len(cells), -1, 3)
    assert (points >= cells.lo[:, None, :]).all() and (points <= cells.hi[:, None, :]).all()
    offsets = points - cells.centre[:, None, :]
    assert (np.linalg.norm(offsets, axis=2) <= cells.rho[:, None]).all()
    height = np.abs(np.einsum("mki,mi->mk", offsets, cells.normal))
    assert (height <= cells.delta[:, None]).all()
    # The slab is a real gain over the sphere: second order in the cell size.
    assert np.median(cells.delta / cells.rho) < 0.5


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_cell_bounds_contain_their_piece(name):
    surface = FAMILIES[name]()
    grid = surface._cell_grid()
    _check_cells(surface, grid.cells)
    # Subdivided cells (as the intersector makes them) and their blocks.
    c = grid.cells
    rows = np.arange(0, len(c), 7)
    for _ in range(2):
        u0, u1, v0, v1 = c.u0[rows], c.u1[rows], c.v0[rows], c.v1[rows]
        um, vm = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
        c = Cells(
            surface,
            np.tile(c.part[rows], 4),
            np.concatenate([u0, um, u0, um]),
            np.concatenate([um, u1, um, u1]),
            np.concatenate([v0, v0, vm, vm]),
            np.concatenate([vm, vm, v1, v1]),
            np.tile(c.level[rows] + 1, 4),
            grid.size,
        )
        _check_cells(surface, c)
        rows = np.arange(len(c))
    # Every cell with a box is in the BVH that finds the rays' cells, under its own box.
    c = grid.cells
    empty = np.any(c.lo > c.hi, axis=1)
    assert np.array_equal(
        np.sort(np.concatenate([grid._bvh_cells, grid._every_ray_cells])), np.flatnonzero(~empty)
    )
    leaf = grid.bvh.node_left < 0
    for node in np.flatnonzero(leaf):
        members = grid._bvh_cells[
            grid.bvh.order[
                grid.bvh.node_start[node] : grid.bvh.node_start[node] + grid.bvh.node_count[node]
            ]
        ]
        assert (c.lo[members] >= grid.bvh.node_lo[node]).all()
        assert (c.hi[members] <= grid.bvh.node_hi[node]).all()


# -- rays at cell interiors against a dense-seeded reference -----------------------------------


def _rays_at_cells(surface, rng, count):
    """Rays from outside the bounds aimed at random interior points of random base cells."""
    cells = surface._cell_grid().cells
    pick = rng.integers(0, len(cells), count)
    a, b = rng.uniform(0.05, 0.95, size=(2, count))
    u = cells.u0[pick] + a * (cells.u1[pick] - cells.u0[pick])
    v = cells.v0[pick] + b * (cells.v1[pick] - cells.v0[pick])
    part = None if surface._part_count == 1 else cells.part[pick]
    target, p_u, p_v = surface._evaluate(u, v, part)
    normal = np.cross(p_u, p_v)
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    # Directions from head-on (along ∓n) to 85° from it, either side of the surface.
    tangent = rng.normal(size=(count, 3))
    tangent -= np.einsum("ij,ij->i", tangent, normal)[:, None] * normal
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    angle = np.radians(rng.uniform(0.0, 85.0, count))
    side = np.where(rng.random(count) < 0.5, -1.0, 1.0)[:, None]
    directions = side * (np.cos(angle)[:, None] * normal) + np.sin(angle)[:, None] * tangent
    lo, hi = surface.bounds()
    origins = target - 2.0 * np.linalg.norm(hi - lo) * directions
    return origins, directions * rng.uniform(0.5, 2.0, size=(count, 1))


def dense_reference(surface, origins, directions, per_patch=200, residual=1e-12):
    """Nearest root of each ray by Newton from every dense-grid seed near it (no cells).

    Seeds: the points of a per_patch × per_patch grid of each patch within two grid steps of
    the ray line, each started at its own parameters and its projection on the ray. Newton runs 40
    iterations (steps limited to 1/16 of the domain); a root counts when converged, in the
    domain and at t ≥ 0. Returns t (inf for a miss).
    """
    (u_lo, u_hi), (v_lo, v_hi) = surface.domain
    u, v = np.meshgrid(
        np.linspace(u_lo, u_hi, per_patch + 1),
        np.linspace(v_lo, v_hi, per_patch + 1),
        indexing="ij",
    )
    u, v = u.ravel(), v.ravel()
    parts = surface._part_count
    part = np.repeat(np.arange(parts), u.size)
    u, v = np.tile(u, parts), np.tile(v, parts)
    points = surface._evaluate(u, v, None if parts == 1 else part)[0]
    # The hit point of a ray lies within half a grid cell's diagonal of a grid point: seeds
    # within two of the largest grid steps of the ray line cover every crossing.
    grid = points.reshape(parts, per_patch + 1, per_patch + 1, 3)
    step = 2.0 * max(
        np.linalg.norm(np.diff(grid, axis=1), axis=-1).max(),
        np.linalg.norm(np.diff(grid, axis=2), axis=-1).max(),
    )
    lo, hi = surface.bounds()
    size = float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))
    best = np.full(len(origins), np.inf)
    for i, (o, d) in enumerate(zip(origins, directions, strict=True)):
        w = points - o
        t0 = w @ d / (d @ d)
        near = np.linalg.norm(w - t0[:, None] * d, axis=1) < step
        if not near.any():
            continue
        uu, vv, tt = u[near].copy(), v[near].copy(), t0[near].copy()
        pp = None if parts == 1 else part[near]
        converged = np.zeros(uu.size, dtype=bool)
        for _ in range(40):
            p, p_u, p_v = surface._evaluate(uu, vv, pp)
            f = p - o - tt[:, None] * d
            converged = np.linalg.norm(f, axis=1) <= residual * (
                size + np.linalg.norm(o) + np.abs(tt) * np.linalg.norm(d)
            )
            # Cramer's rule on [P_u, P_v, −d]·Δ = −F (inf where singular: that seed stops).
            minus_d = np.broadcast_to(-d, p_u.shape)
            with np.errstate(all="ignore"):
                det = np.einsum("ij,ij->i", p_u, np.cross(p_v, minus_d))
                delta = np.stack(
                    [
                        np.einsum("ij,ij->i", -f, np.cross(p_v, minus_d)),
                        np.einsum("ij,ij->i", p_u, np.cross(-f, minus_d)),
                        np.einsum("ij,ij->i", p_u, np.cross(p_v, -f)),
                    ],
                    axis=1,
                )
                delta /= det[:, None]
            delta = np.where(np.isfinite(delta), delta, 0.0)
            scale = np.minimum(1.0, (u_hi - u_lo) / 16.0 / np.maximum(np.abs(delta[:, 0]), 1e-300))
            scale = np.minimum(
                scale, (v_hi - v_lo) / 16.0 / np.maximum(np.abs(delta[:, 1]), 1e-300)
            )
            uu += scale * delta[:, 0]
            vv += scale * delta[:, 1]
            tt += scale * delta[:, 2]
        uw, vw = surface.wrap(uu, vv)
        ok = converged & (tt >= 0.0)
        for value, (a, b), periodic in (
            (uw, (u_lo, u_hi), surface.periodic[0]),
            (vw, (v_lo, v_hi), surface.periodic[1]),
        ):
            if not periodic:
                ok &= (value >= a - 1e-10 * (b - a)) & (value <= b + 1e-10 * (b - a))
        if ok.any():
            best[i] = tt[ok].min()
    return best


@pytest.mark.parametrize(
    "name, make, count",
    [
        ("torus", lambda: ParametricTorus(1.0, 0.25, residual_tolerance=1e-12), 300),
        ("teapot", lambda: BezierPatches.teapot(residual_tolerance=1e-12), 120),
    ],
)
def test_no_lost_hits_on_rays_at_cell_interiors(name, make, count, rng):
    surface = make()
    origins, directions = _rays_at_cells(surface, rng, count)
    hits, stats = surface.intersect_with_stats(Rays(origins, directions))
    expected = dense_reference(surface, origins, directions)
    # Every ray is aimed at a point of the surface: all hit, in both.
    assert np.isfinite(expected).all()
    assert hits.hit.all(), np.flatnonzero(~hits.hit)
    relative = np.abs(hits.t - expected) / expected
    assert relative.max() < 1e-9, (np.argmax(relative), relative.max())
    assert stats.failures == 0
