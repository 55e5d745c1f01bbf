"""core.accel.BVH: the build partitions every primitive once, and traversal is conservative.

The reference for traversal is the brute-force slab test of every ray against every box; the
hierarchy must return exactly the same (ray, primitive) pairs (never fewer: a crossing ray
rejected would lose a hit; not more, since leaves test each primitive's own box).
"""

import numpy as np
import pytest

from core.accel import BVH, TraversalCounts, widen_boxes


def _boxes(rng, count, spread=100.0, size=1.0):
    centre = rng.uniform(-spread, spread, size=(count, 3))
    half = rng.uniform(0.1, 1.0, size=(count, 3)) * size
    return centre - half, centre + half


def _brute_pairs(lo, hi, origins, directions, t_min, t_max):
    """Every (ray, box) pair whose segment [t_min, t_max] meets the closed box, in exact
    reasoning per axis (a parallel ray is inside the slab or not)."""
    pairs = set()
    for r in range(origins.shape[0]):
        o, d = origins[r], directions[r]
        near = np.full(lo.shape[0], t_min[r])
        far = np.full(lo.shape[0], t_max[r])
        for axis in range(3):
            if d[axis] == 0.0:
                inside = (lo[:, axis] <= o[axis]) & (o[axis] <= hi[:, axis])
                far = np.where(inside, far, -np.inf)
                continue
            t_a = (lo[:, axis] - o[axis]) / d[axis]
            t_b = (hi[:, axis] - o[axis]) / d[axis]
            near = np.maximum(near, np.minimum(t_a, t_b))
            far = np.minimum(far, np.maximum(t_a, t_b))
        for box in np.flatnonzero(near <= far):
            pairs.add((r, int(box)))
    return pairs


@pytest.mark.parametrize("count", [1, 2, 3, 17, 500])
def test_every_primitive_lies_in_exactly_one_leaf_and_boxes_nest(rng, count):
    lo, hi = _boxes(rng, count)
    bvh = BVH(lo, hi)
    leaves = np.flatnonzero(bvh.node_left < 0)
    members = np.concatenate(
        [
            bvh.order[s : s + c]
            for s, c in zip(bvh.node_start[leaves], bvh.node_count[leaves], strict=True)
        ]
    )
    assert np.array_equal(np.sort(members), np.arange(count))
    assert bvh.node_count[leaves].max() <= bvh.leaf_size
    for node in range(bvh.node_left.size):
        prims = bvh.order[bvh.node_start[node] : bvh.node_start[node] + bvh.node_count[node]]
        assert np.all(bvh.node_lo[node] <= lo[prims]) and np.all(hi[prims] <= bvh.node_hi[node])
        if bvh.node_left[node] >= 0:
            left = bvh.node_left[node]
            assert bvh.node_count[left] + bvh.node_count[left + 1] == bvh.node_count[node]


def test_coincident_boxes_still_split_to_leaves(rng):
    # No SAH plane separates equal centroids: the median fallback halves the node.
    lo = np.zeros((64, 3))
    hi = np.ones((64, 3))
    bvh = BVH(lo, hi)
    assert bvh.node_count[bvh.node_left < 0].max() <= bvh.leaf_size


@pytest.mark.parametrize("walk", ["candidates", "nearest_first"])
def test_traversal_returns_exactly_the_crossing_pairs(rng, walk):
    lo, hi = _boxes(rng, 300, spread=20.0, size=3.0)
    count = 400
    origins = rng.uniform(-30, 30, size=(count, 3))
    directions = rng.normal(size=(count, 3))
    # Axis-parallel rays, rays in the boundary planes of boxes (0·∞ in the slab test), rays
    # starting inside boxes, finite ranges.
    directions[:40, 1:] = 0.0
    directions[40:80, 0] = 0.0
    origins[80:120, 0] = lo[:40, 0]
    directions[80:120, 0] = 0.0
    origins[120:160] = 0.5 * (lo[40:80] + hi[40:80])
    t_min = np.where(np.arange(count) % 7 == 0, -5.0, 0.0)
    t_max = np.where(np.arange(count) % 5 == 0, 10.0, np.inf)
    bvh = BVH(lo, hi)
    if walk == "candidates":
        ray, prim, _ = bvh.candidates(origins, directions, t_min, t_max)
    else:
        batches = list(bvh.nearest_first(origins, directions, t_min, t_max.copy()))
        ray = np.concatenate([b[0] for b in batches])
        prim = np.concatenate([b[1] for b in batches])
    got = set(zip(ray.tolist(), prim.tolist(), strict=True))
    expected = _brute_pairs(lo, hi, origins, directions, t_min, t_max)
    assert len(expected) > 300
    assert got == expected


def test_lowering_the_limit_prunes_the_walk(rng):
    lo, hi = _boxes(rng, 2000, spread=50.0)
    origins = rng.uniform(-60, 60, size=(500, 3))
    directions = rng.normal(size=(500, 3))
    bvh = BVH(lo, hi)
    full, pruned = TraversalCounts(), TraversalCounts()
    list(bvh.nearest_first(origins, directions, np.zeros(500), np.full(500, np.inf), full))
    limit = np.full(500, np.inf)
    seen = 0
    for ray, _prim, enter, _ in bvh.nearest_first(
        origins, directions, np.zeros(500), limit, pruned
    ):
        # Pretend each first pair is a hit at its entry: nothing farther may come back.
        assert np.all(enter <= limit[ray])
        np.minimum.at(limit, ray, enter)
        seen += ray.size
    assert pruned.node_tests < full.node_tests and seen > 0


def test_widened_boxes_contain_the_exact_ones():
    lo = np.array([[1e8, -1e-8, 0.0]])
    hi = np.array([[1e8 + 1.0, 1e-8, 0.0]])
    wide_lo, wide_hi = widen_boxes(lo, hi)
    assert np.all(wide_lo <= lo) and np.all(wide_hi >= hi) and wide_lo[0, 0] < lo[0, 0]


def test_bad_boxes_are_refused():
    with pytest.raises(ValueError, match="finite"):
        BVH([[0, 0, -np.inf]], [[1, 1, 1]])
    with pytest.raises(ValueError, match="same shape"):
        BVH(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="leaf_size"):
        BVH(np.zeros((2, 3)), np.ones((2, 3)), leaf_size=0)


def test_empty_hierarchy_returns_nothing():
    bvh = BVH(np.zeros((0, 3)), np.zeros((0, 3)))
    ray, prim, t = bvh.candidates(
        np.zeros((3, 3)), np.ones((3, 3)), np.zeros(3), np.full(3, np.inf)
    )
    assert ray.size == prim.size == t.size == 0
    assert (
        list(bvh.nearest_first(np.zeros((3, 3)), np.ones((3, 3)), np.zeros(3), np.full(3, np.inf)))
        == []
    )
