"""General quadrics: classified into canonical kinds and placed by a rigid map."""

import numpy as np
import pytest

from core import Instance, Quadric, Rays
from core.implicit.quadric import KINDS, classify_quadric
from core.tessellation import tessellate

BOXES = {"HYPERBOLIC_PARABOLOID": (1.0, 1.0, 8.0)}


def _placed_coefficients(quadric, rng, sign):
    """Coefficients of a canonical quadric moved by a random rigid map, times ``sign``."""
    rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    if np.linalg.det(rotation) < 0:
        rotation[:, 0] *= -1
    matrix = np.eye(4)
    matrix[:3, :3] = rotation
    matrix[:3, 3] = rng.normal(size=3)
    inverse = np.linalg.inv(matrix)
    L, t = inverse[:3, :3], inverse[:3, 3]
    A = L.T @ quadric.A @ L
    b = L.T @ (2 * quadric.A @ t + quadric.b)
    c = t @ quadric.A @ t + quadric.b @ t + quadric.c
    return sign * A, sign * b, sign * c


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("sign", [1.0, -2.5])
def test_classification_recovers_kind_and_surface(kind, sign, rng):
    canonical = Quadric.from_kind(kind, rng.uniform(0.5, 2.0, 3), (2.0, 2.0, 2.0))
    A, b, c = _placed_coefficients(canonical, rng, sign)
    found_kind, semi_axes, local_from_canonical = classify_quadric(A, b, c)
    assert found_kind == kind
    assert np.isclose(np.linalg.det(local_from_canonical[:3, :3]), 1.0)
    placed = Quadric.from_coefficients(A, b, c, clip_box=BOXES.get(kind, (2.0, 2.0, 2.0)))
    assert isinstance(placed, Instance)
    mesh = tessellate(placed, 1e-2)
    general = Quadric(A, b, c)
    gradient = general.gradient(mesh.vertices)
    distance = np.abs(general.value(mesh.vertices)) / np.linalg.norm(gradient, axis=1)
    assert distance.max() < 1e-12
    # Ray hits of the placed canonical quadric lie on the general one too.
    origins = rng.normal(size=(200, 3)) * 5
    hits = placed.intersect(Rays(origins, -origins + rng.normal(size=(200, 3))))
    assert hits.hit.sum() > 10
    p = hits.point[hits.hit]
    assert np.all(
        np.abs(general.value(p)) / np.linalg.norm(general.gradient(p), axis=1)
        <= hits.error[hits.hit]
    )


@pytest.mark.parametrize(
    "A, b, c, message",
    [
        (np.diag([1.0, 1.0, -1.0]), (0, 0, 0), 0.0, "cone"),
        (np.diag([1.0, 1.0, 0.0]), (0, 0, 0), -1.0, "degenerate"),
        (np.diag([1.0, 1.0, 1.0]), (0, 0, 0), 1.0, "no real points"),
        (np.zeros((3, 3)), (0, 0, 1), 0.0, "plane"),
        (np.full((3, 3), np.nan), (0, 0, 0), 0.0, "A has NaN"),
    ],
)
def test_degenerate_and_empty_quadrics_are_named(A, b, c, message):
    with pytest.raises(ValueError, match=message):
        classify_quadric(A, b, c)


@pytest.mark.parametrize(
    "kind",
    [
        "HYPERBOLOID_ONE_SHEET",
        "HYPERBOLOID_TWO_SHEETS",
        "ELLIPTIC_PARABOLOID",
        "HYPERBOLIC_PARABOLOID",
    ],
)
def test_frame_does_not_depend_on_the_sign_of_the_coefficients(kind, rng):
    canonical = Quadric.from_kind(kind, (0.6, 1.4, 0.9), (2.0, 2.0, 2.0))
    A, b, c = _placed_coefficients(canonical, rng, 1.0)
    plus = classify_quadric(A, b, c)
    minus = classify_quadric(-A, -b, -c)
    assert plus[0] == minus[0] == kind
    semi = plus[1]
    if kind != "HYPERBOLIC_PARABOLOID":
        # x along the longer transverse semi-axis, and the same placed region either way.
        assert semi[0] >= semi[1]
        assert np.allclose(plus[1], minus[1]) and np.allclose(plus[2], minus[2])
    else:
        # The saddle is oriented by the given F: its canonical z is +∇F at the vertex.
        for (A_s, b_s), (_, _, frame) in (((A, b), plus), ((-A, -b), minus)):
            gradient = 2.0 * A_s @ frame[:3, 3] + b_s
            assert gradient @ frame[:3, 2] > 0


def test_float32_rounded_paraboloid_needs_the_raised_zero_threshold(rng):
    canonical = Quadric.from_kind("ELLIPTIC_PARABOLOID", (1.0, 0.7, 1.0), (2.0, 2.0, 2.0))
    A, b, c = (
        np.float32(x).astype(np.float64)
        if np.ndim(x) == 0
        else np.asarray(x, np.float32).astype(np.float64)
        for x in _placed_coefficients(canonical, rng, 1.0)
    )
    assert classify_quadric(A, b, c, relative_zero=2e-6)[0] == "ELLIPTIC_PARABOLOID"
    placed = Quadric.from_coefficients(A, b, c, relative_zero=2e-6)
    assert placed.surface.kind == "ELLIPTIC_PARABOLOID"
