"""Accuracy options with upper limits: legal-looking values never ask for unbounded work.

Issue 10 measured ``Torus(newton_steps=10**9)`` at 30 s a ray, ``seed_resolution=(20000, 20000)``
ending in MemoryError and ``angle_tolerance=0`` running past 90 s; each is now a ValueError
naming the option and its range (limits in ``core.tolerances``).
"""

import numpy as np
import pytest

from core import BezierPatches, ParametricSphere, ParametricTorus, Torus
from core.tessellation import tessellate
from core.tolerances import (
    ADAPTIVE_MAX_LEVEL_LIMIT,
    PARAMETRIC_MAX_ITERATIONS_LIMIT,
    PARAMETRIC_MAX_SEED_CELLS,
    TORUS_MAX_NEWTON_STEPS,
)


@pytest.mark.parametrize(
    "steps", [10**9, TORUS_MAX_NEWTON_STEPS + 1, -1, 2.5, True, None, "2", np.nan]
)
def test_torus_newton_steps_out_of_range_are_refused(steps):
    with pytest.raises(ValueError, match=r"^newton_steps must be an integer from 0 to 16"):
        Torus(1.0, 0.25, newton_steps=steps)


def test_torus_newton_steps_in_range_are_kept():
    assert Torus(1.0, 0.25, newton_steps=0).newton_steps == 0
    assert Torus(1.0, 0.25, newton_steps=np.int64(TORUS_MAX_NEWTON_STEPS)).newton_steps == 16


@pytest.mark.parametrize("resolution", [(20000, 20000), (PARAMETRIC_MAX_SEED_CELLS + 1, 1)])
def test_seed_grids_too_large_are_refused_before_any_memory_is_taken(resolution):
    with pytest.raises(ValueError, match=r"^seed_resolution .* cells per patch, more than"):
        ParametricTorus(1.0, 0.25, seed_resolution=resolution)


@pytest.mark.parametrize("resolution", [(0, 1), (2.5, 4), (True, 4), "ab", 8, (4,)])
def test_seed_grids_that_are_not_two_positive_integers_are_refused(resolution):
    with pytest.raises(ValueError, match=r"^seed_resolution must be two positive integers"):
        ParametricSphere(1.0, seed_resolution=resolution)


@pytest.mark.parametrize("iterations", [10**9, PARAMETRIC_MAX_ITERATIONS_LIMIT + 1, 0, 1.5, False])
def test_newton_iterations_out_of_range_are_refused(iterations):
    with pytest.raises(ValueError, match=r"^max_iterations must be an integer from 1 to 1000"):
        ParametricSphere(1.0, max_iterations=iterations)


def test_whole_floats_are_still_accepted_where_they_were():
    surface = ParametricSphere(1.0, seed_resolution=(16.0, 8.0), max_iterations=12.0)
    assert surface.seed_resolution == (16, 8) and surface.max_iterations == 12


@pytest.mark.parametrize("angle", [0.0, -0.1, np.nan, np.inf, 4.0, "0.2", None])
def test_tessellation_angle_tolerance_outside_zero_to_pi_is_refused(angle):
    with pytest.raises(ValueError, match=r"^angle_tolerance must be an angle in \(0, π\]"):
        tessellate(ParametricSphere(1.0), 1e-2, angle_tolerance=angle)
    with pytest.raises(ValueError, match=r"^angle_tolerance must be an angle"):
        tessellate(BezierPatches.teapot(), 1e-2, angle_tolerance=angle)


@pytest.mark.parametrize("level", [ADAPTIVE_MAX_LEVEL_LIMIT + 1, -1, 2.0, True])
def test_tessellation_levels_beyond_the_limit_are_refused(level):
    with pytest.raises(ValueError, match=r"^max_level must be an integer from 0 to 10"):
        tessellate(ParametricSphere(1.0), 1e-2, max_level=level)
