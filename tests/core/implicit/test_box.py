"""The Box primitive against exact (mpmath) face crossings, and its edges, normals and limits."""

import mpmath
import numpy as np
import pytest

from core import Box, Rays
from harness.mp_csg import _box_candidates
from harness.reference import DIGITS, _mpf_vector


def _exact_nearest(box, origins, directions):
    out = np.full(origins.shape[0], np.inf)
    with mpmath.mp.workdps(DIGITS):
        for i in range(origins.shape[0]):
            roots = [
                t
                for t in _box_candidates(box, _mpf_vector(origins[i]), _mpf_vector(directions[i]))
                if t >= 0
            ]
            if roots:
                out[i] = float(min(roots))
    return out


def test_hits_match_mpmath_within_their_bounds(rng):
    box = Box((0.5, 1.5, 2.0))
    directions = rng.normal(size=(400, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    origins = rng.uniform(-1.0, 1.0, size=(400, 3)) * [0.4, 1.2, 1.8] - 6.0 * directions
    origins[:50] = rng.uniform(-0.4, 0.4, size=(50, 3))  # from inside: the far face
    rays = Rays(origins, directions)
    hits = box.intersect(rays)
    exact = _exact_nearest(box, origins, directions)
    assert np.array_equal(hits.hit, np.isfinite(exact))
    rows = hits.hit
    assert rows.sum() > 350
    distance = np.abs(hits.t[rows] - exact[rows])
    assert np.all(distance <= hits.error[rows])
    assert np.all(hits.error[rows] < 1e-12)
    # The normal is the face's outward axis, and the point lies on that face.
    axis = np.argmax(np.abs(hits.normal[rows]), axis=1)
    on = hits.point[rows][np.arange(axis.size), axis]
    assert np.allclose(np.abs(on), box.size[axis])
    assert np.all(np.sign(on) == hits.normal[rows][np.arange(axis.size), axis])
    assert np.all((hits.uv[rows] >= 0.0) & (hits.uv[rows] <= 1.0))


def test_edges_and_corners_belong_to_the_box():
    box = Box((1.0, 1.0, 1.0))
    # Along an edge and exactly through a corner: no ray slips between two faces.
    rays = Rays(
        np.array([[-5.0, 1.0, 1.0], [-5.0, -5.0, -5.0], [-5.0, 1.0 + 1e-15, 0.0]]),
        np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 1.0], [1.0, 0.0, 0.0]]),
    )
    hits = box.intersect(rays)
    assert hits.t[0] == 4.0 and hits.t[1] == 4.0
    assert not hits.hit[2]
    assert box.contains(np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 1.0 + 1e-15]])).tolist() == [
        True,
        False,
    ]


def test_gradient_and_value_agree_with_the_faces():
    box = Box((1.0, 2.0, 3.0))
    points = np.array([[2.0, 0.0, 0.0], [0.0, -2.5, 0.0], [0.0, 0.5, -2.5]])
    assert box.value(points).tolist() == [1.0, 0.5, -0.5]
    assert box.gradient(points).tolist() == [[1, 0, 0], [0, -1, 0], [0, 0, -1]]
    assert box.closed


@pytest.mark.parametrize(
    "size", [(1.0, 0.0, 1.0), (1.0, -1.0, 1.0), (1.0, np.nan, 1.0), (1.0, 1.0)]
)
def test_bad_sizes_are_refused_by_name(size):
    with pytest.raises(ValueError, match="size"):
        Box(size)
