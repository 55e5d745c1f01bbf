"""Normals where ∂P/∂u × ∂P/∂v vanishes: the limit, never NaN or zero, checked against the
normal a tiny step into the interior."""

import numpy as np
import pytest

from core import BezierPatches, ParametricCone, ParametricSphere, Revolution
from core.parametric.base import singular_mask
from harness.geometry import angles_rad


def _check_limit(normal_at, u, v, du, dv, step=1e-7):
    """Normal at the singular (u, v) against the normal a step (du, dv)·step inside."""
    exact = normal_at(u, v)
    inside = normal_at(u + step * du, v + step * dv)
    assert np.isfinite(exact).all()
    assert np.allclose(np.linalg.norm(exact, axis=-1), 1.0, atol=1e-14)
    # The interior normal converges to the limit linearly in the step.
    assert angles_rad(exact, inside).max() < 1e-5


def _is_singular(partials, u, v):
    return singular_mask(*partials(u, v))


U = np.linspace(0.0, 2.0 * np.pi, 13)


def test_sphere_poles():
    sphere = ParametricSphere(2.0)
    for v, direction, z in ((0.0, 1.0, -1.0), (np.pi, -1.0, 1.0)):
        assert _is_singular(sphere.partials, U, np.full_like(U, v)).all()
        _check_limit(sphere.normal, U, np.full_like(U, v), 0.0, direction)
        assert np.allclose(sphere.normal(U, np.full_like(U, v)), [0.0, 0.0, z])


@pytest.mark.parametrize("radius1, radius2", [(1.0, 0.0), (0.0, 0.7)])
def test_cone_apex_takes_the_generator_normal(radius1, radius2):
    cone = ParametricCone(radius1, radius2, 2.0)
    v = 1.0 if radius2 == 0.0 else -1.0
    apex_v = np.full_like(U, v)
    assert _is_singular(cone.partials, U, apex_v).all()
    _check_limit(cone.normal, U, apex_v, 0.0, -v)
    k = cone.slope
    expected = np.stack([np.cos(U), np.sin(U), np.full_like(U, -k)], axis=1) / np.hypot(1.0, k)
    assert np.allclose(cone.normal(U, apex_v), expected, atol=1e-14)


def test_revolution_poles():
    vase = Revolution([(0.0, -1.0), (0.8, -0.7), (1.0, 0.0), (0.6, 0.8), (0.0, 1.0)])
    for v, direction in ((0.0, 1.0), (4.0, -1.0)):
        at = np.full_like(U, v)
        assert _is_singular(vase.partials, U, at).all()
        _check_limit(vase.normal, U, at, 0.0, direction)
    assert (vase.normal(U, np.zeros_like(U))[:, 2] < 0).all()  # bottom faces down
    assert (vase.normal(U, np.full_like(U, 4.0))[:, 2] > 0).all()  # top faces up


@pytest.mark.parametrize("part", [20, 21, 22, 23, 28, 29, 30, 31])
def test_teapot_collapsed_edges(part):
    teapot = BezierPatches.teapot()
    u = np.linspace(0.0, 1.0, 11)
    v = np.zeros_like(u)

    def partials(a, b):
        return teapot.partials(a, b, part=part)

    assert _is_singular(partials, u, v).all()
    _check_limit(lambda a, b: teapot.normal(a, b, part=part), u, v, 0.0, 1.0)
    # Lid knob's top faces up, the bottom's centre faces down.
    z = teapot.normal(u, v, part=part)[:, 2]
    assert np.allclose(z, 1.0 if part < 28 else -1.0, atol=1e-6)


def test_singular_points_inside_intersection_give_limit_normals():
    # Rays straight down the axis hit the sphere's poles and the cone's apex exactly.
    from core import Rays

    rays = Rays([[0.0, 0.0, 5.0], [0.0, 0.0, -5.0]], [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    hits = ParametricSphere(1.0).intersect(rays)
    assert hits.hit.all() and np.allclose(hits.t, 4.0, rtol=1e-12)
    assert np.allclose(hits.normal, [[0, 0, 1], [0, 0, -1]], atol=1e-12)
    cone = ParametricCone(1.0, 0.0, 2.0)
    hits = cone.intersect(rays.subset([0]))
    assert hits.hit.all() and np.isclose(hits.t[0], 4.0, rtol=1e-9)
    assert np.isfinite(hits.normal).all()
    assert np.isclose(np.linalg.norm(hits.normal[0]), 1.0)
