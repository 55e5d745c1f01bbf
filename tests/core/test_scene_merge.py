"""The race of a leaf batch's repeated rows by t (``core.scene._merge_t``).

The hierarchy's leaf batches list each ray's (ray, instance) pairs together, so their rows are
sorted with repeats; the segmented minimum that races them must choose what the stable sort by
(row, t) that it replaces chose: the nearest t of each row, the first of equal ones.
"""

import numpy as np

from core.rays import Hits
from core.scene import _merge_t


def _merge_by_sort(count, rows, t, instances):
    """The reference: the stable sort by (row, t) that ``_merge_t`` used for every batch."""
    best = Hits.misses(count)
    order = np.lexsort((t, rows))
    first = np.ones(order.size, dtype=bool)
    first[1:] = rows[order][1:] != rows[order][:-1]
    keep = order[first]
    closer = t[keep] < best.t[rows[keep]]
    best.t[rows[keep][closer]] = t[keep][closer]
    best.instance[rows[keep][closer]] = instances[keep][closer]
    return best, rows[keep][closer]


def test_sorted_repeated_rows_race_as_the_stable_sort_does(rng):
    count = 300
    rows = np.sort(rng.integers(0, count, size=2000))
    # Ties (equal t in one row: the first wins), misses (inf), NaN, runs of one.
    t = rng.choice([1.0, 2.0, 2.0, 3.5, np.inf, np.nan], size=rows.size)
    t[::7] = rng.uniform(0, 4, size=t[::7].size)
    instances = np.arange(rows.size)
    expected, expected_taken = _merge_by_sort(count, rows, t, instances)
    best = Hits.misses(count)
    taken = _merge_t(best, rows, t, instances)
    assert np.array_equal(np.sort(taken), np.sort(expected_taken))
    assert np.array_equal(best.t, expected.t) and np.array_equal(best.instance, expected.instance)
    # A row already holding a nearer hit keeps it.
    best = Hits.misses(count)
    best.t[:] = 1.5
    reference = Hits.misses(count)
    reference.t[:] = 1.5
    _merge_t(best, rows, t, instances)
    order = np.lexsort((t, rows))
    first = np.ones(order.size, dtype=bool)
    first[1:] = rows[order][1:] != rows[order][:-1]
    keep = order[first]
    closer = t[keep] < 1.5
    reference.t[rows[keep][closer]] = t[keep][closer]
    reference.instance[rows[keep][closer]] = instances[keep][closer]
    assert np.array_equal(best.t, reference.t)
    assert np.array_equal(best.instance, reference.instance)
