"""Rays and Hits: shapes, broadcasting and clear errors."""

import numpy as np
import pytest

from core import Hits, Rays


def test_single_ray_is_a_batch_of_one():
    rays = Rays([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    assert rays.origins.shape == (1, 3) and len(rays) == 1
    assert rays.t_min.shape == (1,) and rays.t_max[0] == np.inf


def test_bounds_broadcast_or_match_rows():
    rays = Rays(np.zeros((3, 3)), np.ones((3, 3)), t_min=[0.0, 1.0, 2.0], t_max=5.0)
    assert rays.t_min.tolist() == [0.0, 1.0, 2.0] and rays.t_max.tolist() == [5.0] * 3


@pytest.mark.parametrize(
    "origins, directions, kwargs, message",
    [
        ([[0, 0, np.nan], [0, 0, 0]], [[0, 0, 1]] * 2, {}, r"origins has NaN.*row\(s\) 0"),
        ([[0, 0, 0]] * 3, [[0, 0, 1], [0, 0, 0], [0, 0, 0]], {}, r"zero-length.*row\(s\) 1, 2"),
        ([[0, 0, 0]], [[np.inf, 0, 1]], {}, "directions has NaN or infinite"),
        ([[0, 0]], [[0, 0, 1]], {}, r"origins must have shape \(3,\) or \(N, 3\)"),
        ([[0, 0, 0]] * 2, [[0, 0, 1]], {}, "same number of rows"),
        (
            [[0, 0, 0]],
            [[0, 0, 1]],
            {"t_min": [0.0, 1.0]},
            r"t_min must be a scalar or have shape \(1,\)",
        ),
        ([[0, 0, 0]], [[0, 0, 1]], {"t_max": np.nan}, "t_max is NaN"),
    ],
)
def test_bad_rays_raise_naming_argument_and_rows(origins, directions, kwargs, message):
    with pytest.raises(ValueError, match=message):
        Rays(origins, directions, **kwargs)


def test_denormal_and_negative_zero_directions_are_valid():
    rays = Rays([[0, 0, 0], [0, 0, 0]], [[5e-324, 0, 0], [-0.0, -0.0, 1.0]])
    assert len(rays) == 2


def test_misses_are_inf_nan_and_minus_one():
    hits = Hits.misses(2)
    assert not hits.hit.any() and (hits.instance == -1).all() and np.isnan(hits.uv).all()
