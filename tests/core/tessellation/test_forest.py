"""The vectorised quadtree forest: batched evaluation, balance, conformance, foot points,
progress."""

import numpy as np
import pytest

from core import ParametricTorus, Sphere
from core.parametric import BezierPatches, KleinBottle, Mobius, Revolution
from core.tessellation import tessellate
from core.tessellation.adaptive import (
    _bezier_controls,
    _bezier_sums,
    _conform,
    _directed_links,
    _Forest,
    _initial_leaves,
    _shared_sides,
    _topologies,
    _Topology,
)
from core.tessellation.deviation import foot_point_distances
from core.tolerances import ADAPTIVE_ANGLE_TOLERANCE


def test_batched_bezier_evaluation_is_each_patchs_own(rng):
    teapot = BezierPatches.teapot()
    patches = teapot.patches
    part = rng.integers(0, len(patches), 500)
    u, v = rng.uniform(0.0, 1.0, 500), rng.uniform(0.0, 1.0, 500)
    point, p_u, p_v = _bezier_sums(_bezier_controls(patches), part, u, v)
    for k in np.unique(part):
        rows = part == k
        own = patches[k]._evaluate(u[rows], v[rows], None)
        # Bit for bit: the same contraction in the same order.
        assert np.array_equal(point[rows], own[0])
        assert np.array_equal(p_u[rows], own[1]) and np.array_equal(p_v[rows], own[2])


def test_batched_topologies_match_one_by_one():
    patches = BezierPatches.teapot().patches
    for batched, patch in zip(_topologies(patches, 8), patches, strict=True):
        alone = _Topology(patch, 8)
        assert np.array_equal(batched.sides, alone.sides)
        assert (batched.pole_u0, batched.pole_u1, batched.pole_v0, batched.pole_v1) == (
            alone.pole_u0,
            alone.pole_u1,
            alone.pole_v0,
            alone.pole_v1,
        )


def _leaf_boxes(forest, cells):
    """Each leaf's [u0, u1) × [v0, v1) in finest grid units, (C, 4) int."""
    part, level, i, j = cells
    size = forest.cell_size(level)
    return np.stack([i * size, (i + 1) * size, j * size, (j + 1) * size], 1)


def _edge_neighbours(forest, cells):
    """(a, b) leaves sharing a stretch of edge, by comparing every pair of boxes (brute force).

    b lies right of a (a's u1 = b's u0, plainly or across the u seam, twisted or not) or
    above it (v1 = v0, plainly or across a periodic v seam), with overlapping spans.
    """
    topology = forest.topologies[0]
    box = _leaf_boxes(forest, cells)
    u0, u1, v0, v1 = (box[:, k] for k in range(4))

    def overlap(lo_a, hi_a, lo_b, hi_b):
        return np.minimum(hi_a[:, None], hi_b[None]) > np.maximum(lo_a[:, None], lo_b[None])

    along_v = overlap(v0, v1, v0, v1)
    right = along_v & (u1[:, None] == u0[None])
    if topology.wrap_u:
        across = (u1[:, None] == topology.nu) & (u0[None] == 0)
        if topology.twist_u:
            right |= across & overlap(v0, v1, topology.nv - v1, topology.nv - v0)
        else:
            right |= across & along_v
    above = overlap(u0, u1, u0, u1) & (v1[:, None] == v0[None])
    if topology.wrap_v:
        above |= overlap(u0, u1, u0, u1) & (v1[:, None] == topology.nv) & (v0[None] == 0)
    return np.argwhere(right | above)


VASE = [(0.0, 0.0), (0.6, 0.05), (0.8, 0.5), (0.35, 1.2), (0.5, 1.6), (0.45, 1.7)]


@pytest.mark.parametrize(
    "surface, tolerance, angle",
    [
        (Revolution(VASE), 1e-2, 0.5),  # u periodic
        (Mobius(1.0, 0.4), 1e-2, ADAPTIVE_ANGLE_TOLERANCE),  # u twisted
        (KleinBottle(2.0), 3e-2, 0.6),  # u twisted, v periodic
    ],
)
def test_balanced_neighbours_differ_by_at_most_one_level(surface, tolerance, angle):
    forest = _Forest([surface], [_Topology(surface, 8)])
    cells = _initial_leaves(forest, tolerance, angle, 8)
    unbalanced = cells[1].size
    cells = _conform(forest, cells, None)
    level = cells[1]
    assert level.max() > level.min() and level.size >= unbalanced
    pairs = _edge_neighbours(forest, cells)
    assert len(pairs) >= level.size  # u wraps: every leaf has a right
    assert np.abs(level[pairs[:, 0]] - level[pairs[:, 1]]).max() <= 1


def test_conformed_teapot_sides_carry_the_same_vertices_from_both_patches():
    patches = BezierPatches.teapot().patches[:12]  # rim and body: many shared sides
    topologies = _topologies(patches, 8)
    forest = _Forest(patches, topologies)
    links = _shared_sides(patches, topologies)
    assert len(links) >= 8
    cells = _initial_leaves(forest, 5e-3, 0.3, 8)
    cells = _conform(forest, cells, _directed_links(forest, links))
    box = _leaf_boxes(forest, cells)

    def side_vertices(p, side):
        rows = cells[0] == p
        b = box[rows]
        touch = [b[:, 0] == 0, b[:, 1] == forest.nu[p], b[:, 2] == 0, b[:, 3] == forest.nv[p]][side]
        ends = b[touch][:, 2:] if side < 2 else b[touch][:, :2]
        return set(ends.ravel().tolist())

    for a, side_a, b, side_b, reverse in links:
        mine = side_vertices(a, side_a)
        theirs = side_vertices(b, side_b)
        length = forest.nv[b] if side_b < 2 else forest.nu[b]
        if reverse:
            theirs = {int(length) - k for k in theirs}
        assert mine == theirs


def test_foot_points_stop_early_but_only_ever_overestimate(rng):
    """Against the torus's exact distance | √((ρ − R)² + z²) − r |."""
    major, minor = 1.0, 0.25
    torus = ParametricTorus(major, minor)
    forest = _Forest([torus], [_Topology(torus, 8)])
    (u0, u1), (v0, v1) = torus.domain
    u, v = rng.uniform(u0, u1, 2000), rng.uniform(v0, v1, 2000)
    offset = rng.uniform(-3e-3, 3e-3, 2000)
    points = torus.point(u, v) + offset[:, None] * torus.normal(u, v)
    # Start where a mesh sample would: a little off in the parameters.
    start_u = u + rng.uniform(-0.02, 0.02, 2000)
    start_v = v + rng.uniform(-0.02, 0.02, 2000)
    measured = foot_point_distances(
        forest, np.zeros(2000, dtype=np.int64), points, start_u, start_v
    )
    rho = np.hypot(points[:, 0], points[:, 1])
    exact = np.abs(np.hypot(rho - major, points[:, 2]) - minor)
    assert np.all(measured >= exact - 1e-15)
    assert np.max(measured - exact) < 1e-12


def test_progress_reports_growing_fractions_and_finishes():
    calls = []
    mesh = tessellate(BezierPatches.teapot(), 2e-2, progress=lambda f, s: calls.append((f, s)))
    fractions = [f for f, _ in calls]
    assert fractions == sorted(fractions) and 0.0 <= fractions[0] and len(calls) >= 5
    assert calls[-1] == (1.0, "done")
    assert {"refining", "conforming", "meshing", "measuring"} <= {s for _, s in calls}
    assert mesh.max_deviation <= 2e-2
    implicit = []
    tessellate(Sphere(1.0), 1e-2, progress=lambda f, s: implicit.append((f, s)))
    assert implicit == [(1.0, "done")]


def test_progress_must_be_callable():
    with pytest.raises(ValueError, match="progress"):
        tessellate(Sphere(1.0), 1e-2, progress=3)
