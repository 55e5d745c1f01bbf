"""nearest_t: the geometry-free nearest-hit query equals intersect().t, bit for bit."""

import numpy as np
import pytest

from core import Instance, ParametricTorus, Rays, Torus
from tests.core.implicit.test_primitives import PRIMITIVES, _rays
from tests.core.support import rays_toward


def _ranged(origins_directions, rng):
    """The rays with random [t_min, t_max) windows (some empty, some unbounded)."""
    origins, directions = origins_directions
    count = len(origins)
    t_min = np.where(rng.random(count) < 0.5, 0.0, rng.uniform(0.0, 8.0, count))
    t_max = np.where(rng.random(count) < 0.3, np.inf, t_min + rng.uniform(0.0, 8.0, count))
    return Rays(origins, directions, t_min, t_max)


@pytest.mark.parametrize("name", PRIMITIVES)
def test_nearest_t_equals_intersect_t(name, rng):
    surface = PRIMITIVES[name]
    for rays in (Rays(*_rays(surface, rng)), _ranged(_rays(surface, rng), rng)):
        t = surface.nearest_t(rays)
        assert t.shape == (len(rays),) and t.dtype == np.float64
        np.testing.assert_array_equal(t, surface.intersect(rays).t)
        assert np.isfinite(t).any() and np.isinf(t).any()  # both hits and misses were tried


def test_instance_nearest_t_maps_the_rays_once_and_equals_intersect_t(rng):
    matrix = np.array(
        [[2.0, 0.3, 0.0, 1.0], [0.0, 0.7, -0.4, -2.0], [0.1, 0.0, 1.5, 0.5], [0.0, 0.0, 0.0, 1.0]]
    )
    instance = Instance(Torus(1.0, 0.3), matrix, "torus")
    lo, hi = instance.bounds()
    rays = _ranged(rays_toward(rng, 400, lo, hi, 8.0), rng)
    t = instance.nearest_t(rays)
    np.testing.assert_array_equal(t, instance.intersect(rays).t)
    assert np.isfinite(t).sum() > 50
    nested = Instance(instance, np.diag([1.0, 2.0, 1.0, 1.0]))
    np.testing.assert_array_equal(nested.nearest_t(rays), nested.intersect(rays).t)


def test_instance_of_a_parametric_surface_has_the_same_nearest_t(rng):
    # One interface (core.Surface): every family answers nearest_t, equal to intersect().t.
    instance = Instance(ParametricTorus(1.0, 0.3), np.diag([1.5, 1.0, 1.0, 1.0]))
    assert not instance.surface.cheap_nearest_t
    lo, hi = instance.bounds()
    rays = Rays(*rays_toward(rng, 50, lo, hi, 6.0))
    np.testing.assert_array_equal(instance.nearest_t(rays), instance.intersect(rays).t)
