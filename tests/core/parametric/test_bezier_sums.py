"""A patch set's grouped evaluation gives each patch's own values, bit for bit."""

import numpy as np

from core import BezierPatches
from core.parametric.bezier import _patch_sums
from core.parametric.teapot import teapot_control_points


def test_grouped_sums_are_the_patches_own(rng):
    patches = BezierPatches(teapot_control_points())
    count = 3000
    index = rng.integers(0, patches._part_count, count)
    u, v = rng.uniform(0.0, 1.0, size=(2, count))
    grouped = patches._grouped_sums(index, u, v)
    for patch in range(patches._part_count):
        rows = np.flatnonzero(index == patch)
        for value, own in zip(
            grouped, _patch_sums(patches.control_points[patch], u[rows], v[rows]), strict=True
        ):
            assert np.array_equal(value[rows], own)
