"""core.validation: every bad input is a ValueError that names the argument (issue 10).

Before: None, text, complex numbers and ragged lists reached ``float()`` or ``np.asarray`` and
escaped as TypeError or as a ValueError that did not say which argument was wrong, and a complex
NumPy array was silently cut to its real part.
"""

import warnings

import numpy as np
import pytest

from core import Cone, Quadric, Rays, Sphere, Torus
from core.validation import as_ray_bounds, as_vectors, finite_array, non_negative, positive

NOT_NUMBERS = [None, "1", b"1", 1j, [1.0], (1.0, 2.0), {}, object(), True]


@pytest.mark.parametrize("value", NOT_NUMBERS, ids=repr)
def test_scalars_that_are_not_real_numbers_are_refused_by_name(value):
    with pytest.raises(ValueError, match=r"^radius must be a positive finite number, got "):
        positive("radius", value)
    with pytest.raises(ValueError, match=r"^depth must be a non-negative finite number, got "):
        non_negative("depth", value)


@pytest.mark.parametrize(
    "value",
    [None, "abc", [[0, 0], [0, 0, 0]], np.array([[0, 0, 1j]]), [[0, 0, 1 + 0j]], object()],
    ids=repr,
)
def test_vectors_that_are_not_real_arrays_are_refused_by_name(value):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning: nothing is cut silently
        with pytest.raises(ValueError, match=r"^origins must be "):
            as_vectors("origins", value)


def test_bounds_and_fixed_shapes_name_the_argument():
    with pytest.raises(ValueError, match=r"^t_min must be a number or an array of numbers"):
        as_ray_bounds("t_min", None, 3)
    with pytest.raises(ValueError, match=r"^t_max must be a number"):
        as_ray_bounds("t_max", "far", 3)
    with pytest.raises(ValueError, match=r"^A must be an array of shape \(3, 3\), got None"):
        finite_array("A", None, (3, 3))


@pytest.mark.parametrize(
    "make, name",
    [
        (lambda: Sphere(None), "radius"),
        (lambda: Torus(1.0, "0.25"), "minor_radius"),
        (lambda: Cone(1.0, 1j, 2.0), "radius2"),
        (lambda: Quadric(None, [0, 0, 0], 1.0), "A"),
        (lambda: Rays(None, [0, 0, 1]), "origins"),
        (lambda: Rays([0, 0, 0], "up"), "directions"),
        (lambda: Rays([0, 0, 0], [0, 0, 1], t_max=None), "t_max"),
    ],
)
def test_public_constructors_name_the_bad_argument(make, name):
    with pytest.raises(ValueError, match=rf"^{name} must be"):
        make()


def test_good_inputs_still_pass_unchanged():
    assert positive("radius", np.float32(0.5)) == 0.5 and positive("radius", 2) == 2.0
    assert non_negative("depth", 0) == 0.0
    vectors = as_vectors("origins", [1, 2, 3])
    assert vectors.shape == (1, 3) and vectors.dtype == np.float64
    assert as_ray_bounds("t_min", 0, 2).tolist() == [0.0, 0.0]
