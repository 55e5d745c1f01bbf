"""Every parametric surface: analytic partials against finite differences, unit normals,
bounds, seams (``wrap``) and refused arguments."""

import numpy as np
import pytest

from core import (
    BezierPatch,
    BezierPatches,
    KleinBottle,
    Mobius,
    ParametricCone,
    ParametricCylinder,
    ParametricSphere,
    ParametricTorus,
    Revolution,
)
from core.parametric.teapot import teapot_control_points
from harness.catalogue import PARAMETRIC

# This file's own vase: six points, with a waist and a lip (the catalogue's has five), so the
# spline's partials are checked on a profile that turns twice.
VASE = [(0.0, -1.0), (0.8, -0.7), (1.0, 0.0), (0.5, 0.5), (0.7, 1.0), (0.0, 1.2)]


def surfaces():
    """The catalogue's parametric shapes, with this file's own sizes and variants.

    Its own: a sphere of radius 1.5, a long thin cylinder, a widening frustum, its vase and one
    teapot patch.
    """
    return {
        "sphere": ParametricSphere(1.5),
        "torus": PARAMETRIC["parametric torus"](),
        "cylinder": ParametricCylinder(0.7, 3.0),
        "cone": PARAMETRIC["parametric cone"](),
        "frustum": ParametricCone(0.4, 1.1, 1.5),
        "revolution": Revolution(VASE),
        "patch": BezierPatch(teapot_control_points()[5]),
        **{name: PARAMETRIC[name]() for name in ("teapot", "mobius", "klein")},
    }


SURFACES = surfaces()


def _sample(surface, rng, count=200):
    (u_lo, u_hi), (v_lo, v_hi) = surface.domain
    u = rng.uniform(u_lo, u_hi, count)
    v = rng.uniform(v_lo, v_hi, count)
    extra = {"part": rng.integers(0, 32, count)} if isinstance(surface, BezierPatches) else {}
    return u, v, extra


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_partials_match_central_differences(name, rng):
    surface = SURFACES[name]
    u, v, extra = _sample(surface, rng)
    h = 1e-6
    p_u, p_v = surface.partials(u, v, **extra)
    f_u = (surface.point(u + h, v, **extra) - surface.point(u - h, v, **extra)) / (2 * h)
    f_v = (surface.point(u, v + h, **extra) - surface.point(u, v - h, **extra)) / (2 * h)
    p_uv = surface.mixed_partial(u, v, **extra)
    f_uv = (surface.partials(u, v + h, **extra)[0] - surface.partials(u, v - h, **extra)[0]) / (
        2 * h
    )
    scale = 1.0 + np.abs(surface.point(u, v, **extra)).max()
    # Central differences are O(h²) ≈ 1e-12 plus rounding ε/h ≈ 1e-10 of the scale.
    assert np.abs(p_u - f_u).max() < 1e-8 * scale
    assert np.abs(p_v - f_v).max() < 1e-8 * scale
    assert np.abs(p_uv - f_uv).max() < 1e-8 * scale


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_normals_are_unit_and_follow_the_cross_product(name, rng):
    surface = SURFACES[name]
    u, v, extra = _sample(surface, rng)
    normal = surface.normal(u, v, **extra)
    assert np.isfinite(normal).all()
    assert np.allclose(np.linalg.norm(normal, axis=1), 1.0, atol=1e-14)
    p_u, p_v = surface.partials(u, v, **extra)
    cross = np.cross(p_u, p_v)
    assert (np.einsum("ij,ij->i", cross, normal) > 0).all()


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_bounds_contain_the_surface_and_its_corners(name, rng):
    surface = SURFACES[name]
    u, v, extra = _sample(surface, rng, 2000)
    (u_lo, u_hi), (v_lo, v_hi) = surface.domain
    u = np.concatenate([u, [u_lo, u_lo, u_hi, u_hi]])
    v = np.concatenate([v, [v_lo, v_hi, v_lo, v_hi]])
    if extra:
        extra = {"part": np.concatenate([extra["part"], [0, 1, 2, 3]])}
    points = surface.point(u, v, **extra)
    lo, hi = surface.bounds()
    slack = 1e-12 * (1.0 + np.abs(hi - lo).max())
    assert (points >= lo - slack).all() and (points <= hi + slack).all()


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_wrap_maps_parameters_to_the_same_point(name, rng):
    surface = SURFACES[name]
    if isinstance(surface, BezierPatches):
        pytest.skip("patches have no seams")
    (u_lo, u_hi), (v_lo, v_hi) = surface.domain
    u = rng.uniform(u_lo - 2 * (u_hi - u_lo), u_hi + 2 * (u_hi - u_lo), 300)
    v = rng.uniform(v_lo, v_hi, 300)
    if surface.periodic[1]:
        v = rng.uniform(v_lo - 2 * (v_hi - v_lo), v_hi + 2 * (v_hi - v_lo), 300)
    twisted = getattr(surface, "twisted", (False, False))[0]
    if not (surface.periodic[0] or twisted):
        u = rng.uniform(u_lo, u_hi, 300)
    u_w, v_w = surface.wrap(u, v)
    assert (u_w >= u_lo).all() and (u_w < u_hi).all()
    assert (v_w >= v_lo).all() and (v_w <= v_hi).all()
    assert np.allclose(surface.point(u_w, v_w), surface.point(u, v), atol=1e-12)


def test_twisted_seams_flip_v():
    mobius, klein = Mobius(1.0, 0.4), KleinBottle(2.0)
    v = np.linspace(-0.4, 0.4, 9)
    assert np.allclose(mobius.point(0.0, v), mobius.point(2 * np.pi, -v), atol=1e-15)
    v = np.linspace(0.0, 2 * np.pi, 9)
    assert np.allclose(klein.point(0.0, v), klein.point(2 * np.pi, -v), atol=1e-14)
    # Non-orientable: the normal comes back reversed after one turn.
    assert np.allclose(mobius.normal(0.0, 0.1), -mobius.normal(2 * np.pi, -0.1), atol=1e-14)


def test_teapot_has_the_published_shape():
    control = teapot_control_points()
    assert control.shape == (32, 4, 4, 3)
    teapot = BezierPatches.teapot()
    lo, hi = teapot.bounds()
    assert np.allclose(lo, [-3.0, -2.0, 0.0]) and np.allclose(hi, [3.525, 2.0, 3.15])
    # Lid top and bottom centre are collapsed edges: v = 0 of patches 20–23 and 28–31.
    for part in (20, 21, 22, 23, 28, 29, 30, 31):
        column = control[part, :, 0]
        assert np.all(column == column[0])

    # Outward: the body's normals point away from the axis, the bottom's down, the lid's up.
    def radial(p):
        return teapot.point(0.5, 0.5, part=p) * np.array([1.0, 1.0, 0.0])

    for part in range(4, 12):
        assert np.dot(teapot.normal(0.5, 0.5, part=part), radial(part)) > 0
    for part in range(28, 32):
        assert teapot.normal(0.5, 0.5, part=part)[2] < 0
    for part in range(24, 28):
        assert teapot.normal(0.5, 0.5, part=part)[2] > 0
    assert len(teapot.patches) == 32 and teapot.parts[31] == "patch 31"


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: ParametricSphere(-1.0), "radius"),
        (lambda: ParametricTorus(1.0, 0.0), "minor_radius"),
        (lambda: ParametricTorus(0.2, -0.5), "minor_radius"),
        (lambda: ParametricTorus(float("nan"), 0.1), "major_radius"),
        (lambda: ParametricCylinder(1.0, -2.0), "depth"),
        (lambda: ParametricCylinder(0.0, 2.0), "radius"),
        (lambda: ParametricCone(0.0, 0.0, 1.0), "radius1 and radius2"),
        (lambda: ParametricCone(-1.0, 0.0, 1.0), "radius1"),
        (lambda: Revolution([(1.0, 0.0)]), "profile"),
        (lambda: Revolution([(1.0, 0.0), (-0.5, 1.0)]), "profile"),
        (lambda: Revolution([(1.0, 0.0), (1.0, 0.0), (0.5, 1.0)]), "profile"),
        (lambda: Revolution([(1.0, 0.0), (np.inf, 1.0)]), "profile"),
        (lambda: BezierPatch(np.zeros((3, 4, 3))), "control_points"),
        (lambda: BezierPatches(np.full((2, 4, 4, 3), np.nan)), "control_points"),
        (lambda: Mobius(1.0, 1.5), "half_width"),
        (lambda: KleinBottle(1.0), "radius"),
        (lambda: ParametricSphere(1.0, residual_tolerance=0.0), "residual_tolerance"),
        (lambda: ParametricSphere(1.0, max_iterations=0), "max_iterations"),
        (lambda: ParametricSphere(1.0, seed_resolution=(0, 4)), "seed_resolution"),
    ],
)
def test_bad_arguments_are_refused_by_name(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_bezier_patch_part_index_is_checked():
    with pytest.raises(ValueError, match="part"):
        BezierPatches.teapot().point(0.5, 0.5, part=32)
