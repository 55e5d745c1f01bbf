"""The comparison report's text (harness/compare_report.py) over the core's counts."""

import numpy as np

from core.render.compare import compare
from harness.compare_report import markdown


def _render(index, depth):
    index = np.asarray(index)
    normal = np.zeros((*index.shape, 3))
    normal[..., 2] = 1.0
    return dict(index=index, depth=np.asarray(depth, float), normal=normal)


def test_markdown_row_states_the_cores_counts():
    # A 3×3 frame, instance 0 everywhere but one corner the reference misses; depth differs by
    # 0.25 at the centre. The analytic render covers every pixel with one instance, so it has no
    # silhouette (edge padding): the 8 agreeing pixels are all compared.
    index = np.zeros((3, 3), int)
    analytic = _render(index, np.ones((3, 3)))
    reference_index = index.copy()
    reference_index[0, 0] = -1
    depth = np.ones((3, 3))
    depth[1, 1] = 1.25
    reference = _render(reference_index, depth)
    counts = compare(analytic, reference)["counts"]
    assert counts["mismatches"] == 1 and counts["reference_only"] == 0
    text = markdown([dict(label="corner", **counts)], title="T")
    lines = text.splitlines()
    assert lines[0] == "# T"
    row = lines[-1].split("|")[1:-1]
    assert [cell.strip() for cell in row[:9]] == [
        "corner",
        "9",
        "1",
        str(counts["at_silhouette"]),
        str(counts["off_silhouette"]),
        "1",
        "0",
        "0",
        str(counts["compared"]),
    ]
    assert counts["compared"] == 8 and counts["off_silhouette"] == 1
    assert row[9].strip() == "0.25"


def test_markdown_writes_a_dash_where_nothing_was_compared():
    index = np.full((2, 2), -1)
    counts = compare(
        _render(index, np.full((2, 2), np.inf)), _render(index, np.full((2, 2), np.inf))
    )["counts"]
    assert counts["compared"] == 0 and np.isnan(counts["depth_max"])
    row = markdown([dict(label="empty", **counts)]).splitlines()[-1].split("|")[1:-1]
    assert [cell.strip() for cell in row[9:]] == ["–"] * 5
