"""The blocked, fused implicit kernels give the generic formulas' results bit for bit.

``ImplicitSurface`` finds each block's nearest root from ``_candidates`` and its geometry from
``_normal``, ``_uv`` and ``_hit_error``; a surface may replace both steps with fused kernels on
component arrays (the sphere does). Those must change speed only: every field equal to the
last bit, for every block size (block boundaries inside the batch), every subset of fields,
with misses among hits, t windows, rays from inside, grazing rays and far origins.
"""

import numpy as np
import pytest

from core import Cone, Cylinder, Plane, Quadric, Rays, Sphere, Torus
from core.implicit import base
from core.implicit.base import ImplicitSurface, azimuth, nearest_candidate
from core.surface import HIT_FIELDS
from tests.core.implicit.test_primitives import PRIMITIVES
from tests.core.support import perpendicular, random_directions, rays_toward

FIELD_SETS = [
    HIT_FIELDS,
    frozenset(),
    frozenset({"normal"}),
    frozenset({"uv"}),
    frozenset({"error"}),
    frozenset({"point", "error"}),
]


def generic(surface_class):
    """``surface_class`` through the generic steps of ``ImplicitSurface`` only (the reference)."""
    return type(
        f"Generic{surface_class.__name__}",
        (surface_class,),
        {"_nearest": ImplicitSurface._nearest, "_block_geometry": ImplicitSurface._block_geometry},
    )


GenericSphere, GenericPlane = generic(Sphere), generic(Plane)
GenericCylinder, GenericCone = generic(Cylinder), generic(Cone)


def _ray_sets(rng, radius, count=1500):
    """Hard and easy rays for a sphere of ``radius``: (name, Rays)."""
    size = np.full(3, 1.2 * radius)
    sets = [("aimed", Rays(*rays_toward(rng, count, -size, size, 6.0 * radius)))]
    far_o, far_d = rays_toward(rng, count, -size, size, 1e6 * radius)
    sets.append(("far", Rays(far_o, far_d)))
    inside = rng.uniform(-0.9 * radius, 0.9 * radius, (count, 3)) / np.sqrt(3.0)
    sets.append(("inside", Rays(inside, rng.normal(size=(count, 3)))))
    t_min = np.where(rng.random(count) < 0.5, 0.0, rng.uniform(0.0, 12.0 * radius, count))
    t_max = np.where(
        rng.random(count) < 0.3, np.inf, t_min + rng.uniform(0.0, 12.0 * radius, count)
    )
    o, d = rays_toward(rng, count, -size, size, 6.0 * radius)
    sets.append(("windows", Rays(o, d, t_min, t_max)))
    sets.append(("unbounded below", Rays(o, d, -np.inf, np.inf)))
    # Grazing: lines at distance r(1 + δ) from the centre, δ from −1e-6 to +1e-6.
    d = random_directions(rng, count)
    offset = radius * (1.0 + rng.choice([-1e-6, -1e-12, 0.0, 1e-12, 1e-6], count))
    sets.append(("grazing", Rays(perpendicular(d, rng) * offset[:, None] - 4 * radius * d, d)))
    # Aimed at the poles of each axis: hit points whose coordinates round beyond ±r (the
    # error bound's cap then needs the distance outside the bounds).
    axis = rng.integers(0, 3, count)
    d = np.zeros((count, 3))
    d[np.arange(count), axis] = rng.choice([-1.0, 1.0], count)
    d += rng.normal(scale=1e-9, size=(count, 3))
    sets.append(("poles", Rays(-5.0 * radius * d, d)))
    # Axis-parallel rays with exact zero components on a grid.
    o = np.round(rng.uniform(-2, 2, (count, 3)) * 4) / 4 * radius
    d = np.zeros((count, 3))
    d[np.arange(count), axis] = 1.0
    sets.append(("grid", Rays(o, d)))
    return sets


def _assert_same_hits(hits, expected):
    for name in ("t", "point", "normal", "uv", "error", "instance", "part"):
        got, want = getattr(hits, name), getattr(expected, name)
        assert got.shape == want.shape and got.dtype == want.dtype, name
        np.testing.assert_array_equal(got, want, err_msg=name, strict=True)


@pytest.mark.parametrize("radius", [1.0, 1.5, 1e-3, 1e3, 1e-160])
def test_fused_sphere_equals_the_generic_steps_bit_for_bit(radius, rng):
    fused, generic = Sphere(radius), GenericSphere(radius)
    for _name, rays in _ray_sets(rng, radius):
        for fields in FIELD_SETS:
            _assert_same_hits(fused.intersect(rays, fields), generic.intersect(rays, fields))
        np.testing.assert_array_equal(fused.nearest_t(rays), generic.intersect(rays).t)
        np.testing.assert_array_equal(fused.occluded(rays), generic.occluded(rays))


@pytest.mark.parametrize("size", [2.0, 1e-3, 1e4, None])
def test_fused_plane_equals_the_generic_steps_bit_for_bit(size, rng):
    fused, generic_plane = Plane(size), GenericPlane(size)
    for _name, rays in _ray_sets(rng, 1.0 if size is None else 0.5 * size):
        for fields in FIELD_SETS:
            _assert_same_hits(fused.intersect(rays, fields), generic_plane.intersect(rays, fields))
        np.testing.assert_array_equal(fused.nearest_t(rays), generic_plane.intersect(rays).t)
        np.testing.assert_array_equal(fused.occluded(rays), generic_plane.occluded(rays))


@pytest.mark.parametrize(
    "arguments",
    [
        ("Cylinder", (1.0, 2.0)),
        ("Cylinder", (0.5, 3.0, False)),
        ("Cylinder", (1e-3, 5e-3)),
        ("Cone", (1.0, 0.0, 2.0)),
        ("Cone", (0.0, 0.8, 1.0)),
        ("Cone", (1.0, 0.4, 1.5)),
        ("Cone", (1.0, 0.5, 2.0, False)),
        ("Cone", (2e3, 1e3, 1e3)),
    ],
)
def test_fused_cylinders_and_cones_equal_the_generic_steps_bit_for_bit(arguments, rng):
    kind, values = arguments
    fused = {"Cylinder": Cylinder, "Cone": Cone}[kind](*values)
    reference = {"Cylinder": GenericCylinder, "Cone": GenericCone}[kind](*values)
    lo, hi = fused.bounds()
    for _name, rays in _ray_sets(rng, 0.5 * float(np.max(hi - lo))):
        for fields in (HIT_FIELDS, frozenset()):
            _assert_same_hits(fused.intersect(rays, fields), reference.intersect(rays, fields))
        np.testing.assert_array_equal(fused.nearest_t(rays), reference.intersect(rays).t)
    # Rays along the cone's generators (a = 0: the linear root) and through its apex.
    if kind == "Cone" and fused.radius2 == 0.0:
        apex = np.array([0.0, 0.0, fused.half_depth])
        angle = rng.uniform(0.0, 2.0 * np.pi, 500)
        rim = np.stack(
            [
                np.cos(angle) * fused.radius1,
                np.sin(angle) * fused.radius1,
                np.full(500, -fused.half_depth),
            ],
            axis=1,
        )
        along = apex - rim
        rays = Rays(rim - rng.uniform(0.5, 2.0, (500, 1)) * along, along)
        _assert_same_hits(fused.intersect(rays), reference.intersect(rays))


@pytest.mark.parametrize(
    "name",
    [
        "torus",
        "torus closed form",
        "torus sturm",
        "thin torus",
        "spindle torus",
        "ellipsoid",
        "hyperboloid",
        "saddle",
        "ellipsoid float32",
    ],
)
def test_unsorted_nearest_roots_equal_the_sorted_candidates(name, rng):
    # Torus and quadric find the nearest root without sorting; the generic step takes it from
    # the sorted ``_candidates``.
    make = {
        "torus": lambda cls: cls(1.0, 0.25),
        "torus closed form": lambda cls: cls(1.0, 0.25, solver="closed_form"),
        "torus sturm": lambda cls: cls(1.0, 0.25, solver="sturm"),
        "thin torus": lambda cls: cls(1.0, 1e-3),
        "spindle torus": lambda cls: cls(0.5, 0.8),
        "ellipsoid": lambda cls: cls.from_kind("ELLIPSOID", (3.0, 1.0, 0.5), None),
        "hyperboloid": lambda cls: cls.from_kind(
            "HYPERBOLOID_ONE_SHEET", (1.0, 0.7, 1.2), (2.0, 2.0, 1.5)
        ),
        "saddle": lambda cls: cls.from_kind(
            "HYPERBOLIC_PARABOLOID", (1.0, 1.0, 1.0), (1.0, 1.0, 1.0)
        ),
        "ellipsoid float32": lambda cls: cls.from_kind(
            "ELLIPSOID", (3.0, 1.0, 0.5), None, precision="float32"
        ),
    }[name]
    kind = Torus if "torus" in name else Quadric
    fused, reference = make(kind), make(generic(kind))
    lo, hi = fused.bounds()
    for _, rays in _ray_sets(rng, 0.5 * float(np.max(hi - lo)), count=400):
        _assert_same_hits(fused.intersect(rays), reference.intersect(rays))
        np.testing.assert_array_equal(fused.nearest_t(rays), reference.intersect(rays).t)


def test_the_ray_sets_reach_both_branches_of_the_sphere_error_cap(rng):
    # The cap has a shortcut for blocks whose points all lie in the bounds; the pole rays
    # must round outside them, or the general branch would go untested.
    for radius in (1.0, 1e-3):
        rays = dict(_ray_sets(rng, radius))
        points = Sphere(radius).intersect(rays["poles"]).point
        assert (np.abs(points) > radius).any()
        points = Sphere(radius).intersect(rays["aimed"]).point
        assert (np.abs(points[np.isfinite(points[:, 0])]) <= radius).all()


@pytest.mark.parametrize("block", [1, 7, 256, 1000])
@pytest.mark.parametrize("name", ["sphere", "cylinder", "cone", "torus", "hyperboloid 1", "plane"])
def test_results_do_not_depend_on_the_block_size(name, block, rng, monkeypatch):
    surface = PRIMITIVES[name]
    lo, hi = surface.bounds()
    lo, hi = np.where(lo == hi, lo - 0.1, lo), np.where(lo == hi, hi + 0.1, hi)
    rays = Rays(*rays_toward(rng, 600, 1.2 * lo, 1.2 * hi, 6.0))
    whole = surface.intersect(rays)
    t_only = surface.nearest_t(rays)
    partial = surface.intersect(rays, fields=("normal", "error"))
    monkeypatch.setattr(base, "BLOCK_RAYS", block)
    _assert_same_hits(surface.intersect(rays), whole)
    _assert_same_hits(surface.intersect(rays, fields=("normal", "error")), partial)
    np.testing.assert_array_equal(surface.nearest_t(rays), t_only)
    np.testing.assert_array_equal(surface.nearest_t(rays), whole.t)
    assert 0 < whole.hit.sum() < len(rays)  # hits and misses in the batch


def test_nearest_candidate_is_argmin_over_the_valid_candidates(rng):
    t = rng.uniform(-2.0, 6.0, (4000, 4))
    t[rng.random(t.shape) < 0.3] = np.nan
    t[rng.random(t.shape) < 0.05] = np.inf
    t[:, 3] = np.where(rng.random(4000) < 0.2, t[:, 1], t[:, 3])  # ties: the first column
    part = np.array([0, 1, 2, 3])
    t_min = np.where(rng.random(4000) < 0.5, 0.0, rng.uniform(-1.0, 2.0, 4000))
    t_max = np.where(rng.random(4000) < 0.3, np.inf, t_min + rng.uniform(0.0, 4.0, 4000))
    t_hit, part_hit = nearest_candidate(t, part, t_min, t_max)
    with np.errstate(invalid="ignore"):
        valid = (t >= t_min[:, None]) & (t < t_max[:, None])
    masked = np.where(valid, t, np.inf)
    nearest = np.argmin(masked, axis=1)
    np.testing.assert_array_equal(t_hit, masked[np.arange(4000), nearest])
    hit = np.isfinite(t_hit)
    np.testing.assert_array_equal(part_hit[hit], part[nearest[hit]])
    assert hit.any() and not hit.all()


def test_azimuth_equals_mod_of_arctan2(rng):
    x, y = rng.normal(size=(2, 20000))
    x[:6] = [1.0, -1.0, -1.0, 0.0, -0.0, -1.0]
    y[:6] = [0.0, 0.0, -0.0, -0.0, -0.0, -1e-300]  # ±0 and the wrap at u = 1
    u = azimuth(x, y)
    np.testing.assert_array_equal(u, np.mod(np.arctan2(y, x) / (2.0 * np.pi), 1.0), strict=True)
    assert not np.signbit(u).any()
