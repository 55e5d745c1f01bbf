"""Stability, category 11: zero, negative-zero and denormal direction components; NaN and inf
rejected clearly (a ValueError naming the argument and the rows)."""

import numpy as np
import pytest

from core import Instance, Quadric, Rays, Sphere, Torus, offset_origins
from harness.catalogue import surfaces
from harness.reference import exact_nearest

SURFACES = list(
    surfaces("sphere", "plane", "cylinder", "cone", "torus", "ellipsoid (2, 1, 0.5)").values()
)
DENORMAL = 5e-324  # the smallest subnormal float64
SMALL = 2.2250738585072014e-308 / 4  # a subnormal


@pytest.mark.parametrize("surface", SURFACES, ids=lambda s: type(s).__name__)
def test_zero_negative_zero_and_denormal_components(surface):
    # Components 0, −0, ±5e-324 and a subnormal in every position: no NaN may escape, and
    # the answer is the exact one (the reference sees the same float64 inputs). A denormal
    # component changes nothing measurable, so the axis-aligned answer is exact here.
    base = np.array([[0.3, -0.2, -5.0], [0.1, 0.05, 5.0], [-5.0, 0.2, 0.1]])
    axis = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    origins, directions = [], []
    for o, d in zip(base, axis, strict=True):
        for value in (0.0, -0.0, DENORMAL, -DENORMAL, SMALL):
            for k in range(3):
                if d[k] == 0.0:
                    dd = d.copy()
                    dd[k] = value
                    origins.append(o)
                    directions.append(dd)
    origins, directions = np.array(origins), np.array(directions)
    hits = surface.intersect(Rays(origins, directions))
    assert not np.isnan(hits.t).any()
    assert np.isfinite(hits.point[hits.hit]).all() and np.isfinite(hits.normal[hits.hit]).all()
    assert np.isfinite(hits.error[hits.hit]).all()
    t_ref, p_ref, _ = exact_nearest(surface, origins, directions)
    assert np.array_equal(hits.hit, np.isfinite(t_ref))
    both = hits.hit
    assert np.all(np.linalg.norm(hits.point[both] - p_ref[both], axis=1) <= hits.error[both])
    assert np.array_equal(surface.occluded(Rays(origins, directions)), hits.hit)
    # A direction made only of denormals is still a direction (not zero-length).
    tiny = surface.intersect(Rays([[0.0, 0.0, -5.0]], [[0.0, 0.0, DENORMAL]]))
    assert not np.isnan(tiny.t).any()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("argument", ["origins", "directions"])
def test_nan_and_inf_are_rejected_naming_argument_and_rows(bad, argument):
    origins = np.zeros((4, 3))
    directions = np.tile([0.0, 0.0, 1.0], (4, 1))
    (origins if argument == "origins" else directions)[2, 1] = bad
    with pytest.raises(ValueError, match=rf"{argument} has NaN or infinite values in row\(s\) 2"):
        Rays(origins, directions)


def test_zero_directions_and_nan_bounds_are_rejected():
    with pytest.raises(ValueError, match=r"directions has zero-length vectors in row\(s\) 1"):
        Rays(np.zeros((2, 3)), [[0.0, 0.0, 1.0], [0.0, -0.0, 0.0]])
    with pytest.raises(ValueError, match=r"t_min is NaN in row\(s\) 0"):
        Rays(np.zeros((2, 3)), [[0.0, 0.0, 1.0]] * 2, t_min=[np.nan, 0.0])
    with pytest.raises(ValueError, match="matrix has NaN or infinite"):
        Instance(Sphere(1.0), np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="solver must be one of"):
        Torus(1.0, 0.25, solver="eigen")
    with pytest.raises(ValueError, match="formula must be one of"):
        Sphere(1.0, formula="fast")
    with pytest.raises(ValueError, match="precision must be one of"):
        Quadric(np.eye(3), c=-1.0, precision="float16")


def test_huge_but_finite_inputs_give_misses_or_bounded_hits_never_nan():
    # 1e200 origins: squares overflow to inf inside the kernels; the answer must still be a
    # clean miss or a hit with a finite bound — numerical trouble is not an error.
    origins = np.array([[1e200, 0.0, 0.0], [0.0, -1e154, 0.0], [3.0, 0.0, 0.0]])
    directions = np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1e200, 0.0, 0.0]])
    for surface in SURFACES:
        with np.errstate(all="ignore"):
            hits = surface.intersect(Rays(origins, directions))
        assert not np.isnan(hits.t).any()
        assert np.all(np.isfinite(hits.error[hits.hit]))
    with np.errstate(all="ignore"):
        hits = Sphere(1.0).intersect(Rays(origins[2:], directions[2:]))
    assert np.all(np.isfinite(offset_origins(hits, directions[2:])[hits.hit]))
