"""ImplicitFormula: guaranteed root isolation against mpmath, the built-in twins, hard formulas.

References are independent of the code under test: exact polynomial roots along each ray in
mpmath for the formulas with closed twins (the ray's polynomial is interpolated from mpmath
values of the formula tree), and a dense float64 scan refined by mpmath bisection for the rest.
"""

import warnings

import mpmath
import numpy as np
import pytest

from core import Instance, Quadric, Rays, Scene, Sphere, Torus
from core.formula import FormulaError, parse
from core.formula.implicit import (
    CERTIFIED,
    DISMISSED,
    LIMITED_HIT,
    LIMITED_MISS,
    MISS,
    SIGN_CHANGE,
    UNRESOLVED,
    ImplicitFormula,
    ImplicitFormulaStats,
)
from harness import mp_formula

DPS = 50
BOX = ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))


# -- references ---------------------------------------------------------------------------------


def _mp_ray(o, d):
    return [mpmath.mpf(float(v)) for v in o], [mpmath.mpf(float(v)) for v in d]


def _mp_g(surface, mp_o, mp_d, t):
    point = [a + t * b for a, b in zip(mp_o, mp_d, strict=True)]
    return mp_formula.evaluate(surface.formula.tree, point, surface.formula.parameters)


def _mp_clip(surface, mp_o, mp_d):
    """The exact t-range of the ray inside the box, in mpmath (None where it misses)."""
    enter, leave = -mpmath.inf, mpmath.inf
    for a, b, lo, hi in zip(mp_o, mp_d, surface.lo, surface.hi, strict=True):
        if b == 0:
            if not lo <= a <= hi:
                return None
            continue
        ta, tb = (mpmath.mpf(lo) - a) / b, (mpmath.mpf(hi) - a) / b
        enter, leave = max(enter, min(ta, tb)), min(leave, max(ta, tb))
    return (max(enter, 0), leave) if max(enter, 0) <= leave else None


def polynomial_root(surface, o, d, degree):
    """Nearest root in the box of a polynomial F along the ray, exact to DPS digits."""
    with mpmath.workdps(DPS):
        mp_o, mp_d = _mp_ray(o, d)
        span = _mp_clip(surface, mp_o, mp_d)
        if span is None:
            return np.inf
        nodes = [mpmath.mpf(k) for k in range(degree + 1)]
        values = [_mp_g(surface, mp_o, mp_d, t) for t in nodes]
        matrix = mpmath.matrix([[t**j for j in range(degree + 1)] for t in nodes])
        coefficients = list(mpmath.lu_solve(matrix, mpmath.matrix(values)))  # ascending
        while coefficients and abs(coefficients[-1]) < mpmath.mpf(10) ** (-DPS + 10):
            coefficients.pop()
        roots = mpmath.polyroots(coefficients, maxsteps=400, extraprec=400, asc=True)
        real = [mpmath.re(r) for r in roots if abs(mpmath.im(r)) < mpmath.mpf(10) ** -30]
        inside = [r for r in real if span[0] <= r <= span[1]]
        return float(min(inside)) if inside else np.inf


def scan_root(surface, o, d, samples=20000, bisections=120):
    """Nearest crossing of F through 0 in the box: a dense float64 scan for the first bracket of
    opposite signs (or an exact zero), refined by bisection on mpmath signs. inf where none."""
    with mpmath.workdps(DPS):
        mp_o, mp_d = _mp_ray(o, d)
        span = _mp_clip(surface, mp_o, mp_d)
        if span is None:
            return np.inf
    t = np.linspace(float(span[0]), float(span[1]), samples)
    with np.errstate(all="ignore"):
        g = surface.value(o[None, :] + t[:, None] * d[None, :])
    sign = np.sign(g)
    for k in range(samples - 1):
        if sign[k] == 0:
            return t[k]
        if sign[k] * sign[k + 1] < 0:
            with mpmath.workdps(DPS):
                a, b = mpmath.mpf(t[k]), mpmath.mpf(t[k + 1])
                ga = _mp_g(surface, mp_o, mp_d, a)
                for _ in range(bisections):
                    m = (a + b) / 2
                    gm = _mp_g(surface, mp_o, mp_d, m)
                    if mpmath.isnan(gm):
                        break
                    if (gm < 0) == (ga < 0) and gm != 0:
                        a, ga = m, gm
                    else:
                        b = m
                return float((a + b) / 2)
    return np.inf


def random_rays(rng, count, radius=3.0, spread=1.0):
    origins = rng.normal(size=(count, 3))
    origins *= radius / np.linalg.norm(origins, axis=1)[:, None]
    targets = rng.uniform(-spread, spread, size=(count, 3))
    return origins, targets - origins


def intersect_quietly(surface, rays):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return surface.intersect_with_stats(rays)


def assert_matches_reference(surface, o, d, hits, t_ref, label):
    """Hit/miss agreement and |point − exact hit| ≤ the reported error bound."""
    speed = np.linalg.norm(d, axis=1)
    np.testing.assert_array_equal(hits.hit, np.isfinite(t_ref), err_msg=label)
    both = hits.hit
    distance = np.abs(hits.t[both] - t_ref[both]) * speed[both]
    assert (distance <= hits.error[both]).all(), (
        label,
        distance.max(),
        hits.error[both][np.argmax(distance)],
    )
    return distance


# -- formulas with closed twins ------------------------------------------------------------------

TWINS = [
    (
        "sphere",
        "x^2 + y^2 + z^2 - r^2",
        {"r": 0.9},
        ((-1.0,) * 3, (1.0,) * 3),
        lambda: Sphere(0.9),
        2,
    ),
    (
        "torus",
        "(x^2 + y^2 + z^2 + R^2 - r^2)^2 - 4*R^2*(x^2 + y^2)",
        {"R": 0.7, "r": 0.2},
        ((-0.9, -0.9, -0.2), (0.9, 0.9, 0.2)),
        lambda: Torus(0.7, 0.2),
        4,
    ),
    (
        "hyperboloid",
        "x^2/a^2 + y^2/b^2 - z^2/c^2 - 1",
        {"a": 0.5, "b": 0.7, "c": 0.6},
        BOX,
        lambda: Quadric.from_kind("HYPERBOLOID_ONE_SHEET", (0.5, 0.7, 0.6), (1.0, 1.0, 1.0)),
        2,
    ),
]


@pytest.mark.parametrize(
    "name, text, parameters, bounds, twin, degree", TWINS, ids=[case[0] for case in TWINS]
)
def test_twins_match_builtin_and_mpmath(name, text, parameters, bounds, twin, degree, rng):
    surface = ImplicitFormula(text, bounds=bounds, parameters=parameters)
    o, d = random_rays(rng, 400)
    rays = Rays(o, d)
    hits, stats = intersect_quietly(surface, rays)
    builtin = twin().intersect(rays)
    # Hit/miss agree with the built-in primitive; distances and normals agree closely.
    np.testing.assert_array_equal(hits.hit, builtin.hit)
    assert 100 < hits.hit.sum() < 400
    both = hits.hit
    assert np.abs(hits.t[both] - builtin.t[both]).max() < 1e-12
    normal_error = np.linalg.norm(hits.normal[both] - builtin.normal[both], axis=1)
    assert normal_error.max() < 1e-10
    # Against the exact roots: the error bound holds and is tight.
    t_ref = np.array([polynomial_root(surface, o[i], d[i], degree) for i in range(len(o))])
    distance = assert_matches_reference(surface, o, d, hits, t_ref, name)
    assert distance.max() < 1e-13
    assert np.median(hits.error[both]) < 1e-12
    # Every hit is certified (Newton) or a proven sign change; nothing undecided.
    assert stats.limited == 0 and stats.unresolved == 0
    assert stats.certified + stats.sign_changes == both.sum()
    assert stats.certified > both.sum() // 2


def test_grazing_rays_on_a_formula_sphere():
    surface = ImplicitFormula("x^2 + y^2 + z^2 - 1", bounds=((-2.0,) * 3, (2.0,) * 3))
    offsets = np.array([1.0 - 1e-3, 1.0 - 1e-8, 1.0 - 1e-12, 1.0 + 1e-12, 1.0 + 1e-8, 1.0 + 1e-3])
    o = np.stack([np.full(offsets.size, -3.0), offsets, np.zeros(offsets.size)], axis=1)
    d = np.tile([1.0, 0.0, 0.0], (offsets.size, 1))
    hits, stats = intersect_quietly(surface, Rays(o, d))
    t_ref = np.array([polynomial_root(surface, o[i], d[i], 2) for i in range(len(o))])
    assert_matches_reference(surface, o, d, hits, t_ref, "grazing")
    assert np.isfinite(t_ref[:3]).all() and np.isinf(t_ref[3:]).all()
    assert stats.limited == 0


def test_tangent_double_root_is_reported_with_a_covering_bound():
    # The ray y = 1 touches the unit sphere at (0, 1, 0): g(t) = (t − 3)², a double root that
    # no sign change or Newton step can prove.
    surface = ImplicitFormula("x^2 + y^2 + z^2 - 1", bounds=((-2.0,) * 3, (2.0,) * 3))
    hits, stats = intersect_quietly(surface, Rays([[-3.0, 1.0, 0.0]], [[1.0, 0.0, 0.0]]))
    assert stats.status[0] == UNRESOLVED and stats.unresolved == 1
    assert hits.hit[0]
    assert np.linalg.norm(hits.point[0] - [0.0, 1.0, 0.0]) <= hits.error[0] < 1e-6


# -- hard formulas -------------------------------------------------------------------------------

HARD = [
    # NaN outside r = 0.5 (most of the box): the surface r = 0.4 lies inside the defined ball.
    ("nan_most_of_box", "sqrt(0.25 - x^2 - y^2 - z^2) - 0.3"),
    # Discontinuous terraces: the boundary of F < 0 includes the jumps of floor.
    ("floor_terraces", "z - 0.3*floor(3*x + 0.5)"),
    # Gradients of 1e12 everywhere.
    ("steep_plane", "1e12*(x - 0.3) + 1e11*sin(5*y)"),
    # Flat almost everywhere, slope 1e12 at the surface.
    ("steep_tanh", "tanh(1e12*(x - 0.3*y + 0.1*z)) - 0.5"),
]


@pytest.mark.parametrize("name, text", HARD, ids=[case[0] for case in HARD])
def test_hard_formulas_against_an_mpmath_scan(name, text, rng):
    surface = ImplicitFormula(text, bounds=BOX)
    o, d = random_rays(rng, 40, spread=0.7)
    hits, stats = intersect_quietly(surface, Rays(o, d))
    t_ref = np.array([scan_root(surface, o[i], d[i]) for i in range(len(o))])
    assert_matches_reference(surface, o, d, hits, t_ref, name)
    assert hits.hit.sum() >= 8
    assert stats.limited == 0
    # Unit normals wherever there is a hit.
    np.testing.assert_allclose(np.linalg.norm(hits.normal[hits.hit], axis=1), 1.0, rtol=1e-12)


def test_nan_everywhere_is_an_honest_miss():
    surface = ImplicitFormula("sqrt(-1 - x^2) + log(-abs(y) - 1)", bounds=BOX)
    o = np.array([[-3.0, 0.1, 0.2], [0.0, 0.0, 0.0]])
    hits, stats = intersect_quietly(surface, Rays(o, [[1.0, 0.0, 0.0], [0.3, 0.4, 0.5]]))
    assert not hits.hit.any()
    assert (stats.status == MISS).all()


def test_nan_edge_where_f_tends_to_zero_is_flagged():
    # sqrt(0.25 − r²) is 0 only on r = 0.5, the edge of its NaN region: no sign change exists.
    surface = ImplicitFormula("sqrt(0.25 - x^2 - y^2 - z^2)", bounds=BOX)
    o = np.array([[-3.0, 0.0, 0.0], [-3.0, 0.3, 0.1]])
    hits, stats = intersect_quietly(surface, Rays(o, [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]))
    assert (stats.status == UNRESOLVED).all() and stats.unresolved == 2
    radius = np.linalg.norm(hits.point, axis=1)
    assert (np.abs(radius - 0.5) <= hits.error).all()


def test_phantoms_of_loose_intervals_are_dismissed_and_the_search_goes_on():
    # 1/(x·x) over a box touching x = 0 encloses [−∞, ∞], so exp(−1/x²) − 0.3 holds 0 in every
    # enclosure there although F = −0.3 at x = 0; its real roots are at |x| = 1/√(ln(1/0.3)).
    surface = ImplicitFormula("exp(-1/(x*x)) - 0.3", bounds=BOX)
    o = np.array([[-0.5, 0.1, 0.2], [-0.5, -3.0, 0.1]])
    d = np.array([[1.0, 0.0, 0.0], [1.0, 6.0, 0.0]])
    hits, stats = intersect_quietly(surface, Rays(o, d))
    assert stats.dismissed >= 2
    root = 1.0 / np.sqrt(np.log(1.0 / 0.3))
    assert hits.hit[0] and stats.status[0] in (CERTIFIED, SIGN_CHANGE)
    assert abs(hits.point[0, 0] - root) <= hits.error[0] < 1e-11
    # A ray crossing x = 0 with |x| < 0.2 inside the box has no root: a miss, flagged.
    assert not hits.hit[1] and stats.status[1] == DISMISSED
    np.testing.assert_array_equal(surface.occluded(Rays(o, d)), [True, False])


def test_double_roots_are_never_dismissed():
    # (r² − 0.5)² ≥ 0 touches 0 on the sphere r = √0.5 from both sides: at sample points near
    # it F is proven positive, but its enclosure is bounded, so the touch is kept.
    surface = ImplicitFormula("(x^2 + y^2 + z^2 - 0.5)^2", bounds=BOX)
    hits, stats = intersect_quietly(surface, Rays([[-3.0, 0.1, 0.2]], [[1.0, 0.0, 0.0]]))
    assert hits.hit[0] and stats.status[0] == UNRESOLVED and stats.dismissed == 0
    assert abs(np.linalg.norm(hits.point[0]) - np.sqrt(0.5)) <= hits.error[0] < 1e-6


def test_jump_normals_face_the_crossing():
    # The riser x = 1/6 of the terraces: ∇F = (0, 0, 1) says nothing about it.
    surface = ImplicitFormula("z - 0.3*floor(3*x + 0.5)", bounds=BOX)
    hits, _ = intersect_quietly(surface, Rays([[-3.0, 0.0, 0.1]], [[1.0, 0.0, 0.0]]))
    assert abs(hits.point[0, 0] - 1.0 / 6.0) <= hits.error[0]
    np.testing.assert_allclose(hits.normal[0], [-1.0, 0.0, 0.0])


# -- thin features -------------------------------------------------------------------------------

THIN = [
    ("thin_shell", "abs(x^2 + y^2 + z^2 - 0.64) - 1e-3"),
    ("thin_gyroid", "abs(sin(6*x)*cos(6*y) + sin(6*y)*cos(6*z) + sin(6*z)*cos(6*x)) - 0.02"),
]


def _march(surface, o, d, steps):
    """A fixed-step sampler (what a guessed max_gradient amounts to): first sign change."""
    found = np.zeros(len(o), dtype=bool)
    for i in range(len(o)):
        with mpmath.workdps(DPS):
            span = _mp_clip(surface, *_mp_ray(o[i], d[i]))
        if span is None:
            continue
        t = np.linspace(float(span[0]), float(span[1]), steps)
        g = surface.value(o[i] + t[:, None] * d[i])
        found[i] = (np.sign(g[:-1]) * np.sign(g[1:]) <= 0).any()
    return found


@pytest.mark.parametrize("name, text", THIN, ids=[case[0] for case in THIN])
def test_thin_features_lose_no_piece(name, text, rng):
    surface = ImplicitFormula(text, bounds=BOX)
    o, d = random_rays(rng, 60, spread=0.9)
    if name == "thin_shell":
        # Half the rays graze the shell: aimed at its outer radius from random directions.
        side = np.cross(d[:30], rng.normal(size=(30, 3)))
        side /= np.linalg.norm(side, axis=1)[:, None]
        d[:30] = (0.8 + rng.uniform(-1e-3, 1e-3, (30, 1))) * side - o[:30]
    hits, stats = intersect_quietly(surface, Rays(o, d))
    t_ref = np.array([scan_root(surface, o[i], d[i], samples=40000) for i in range(len(o))])
    assert_matches_reference(surface, o, d, hits, t_ref, name)
    assert stats.limited == 0
    # The premise: a 64-step sampler really loses pieces that the isolation finds.
    marched = _march(surface, o, d, 64)
    assert (hits.hit & ~marched).sum() >= 3


# -- the Surface interface -----------------------------------------------------------------------


def test_queries_agree_and_respect_the_ray_range(rng):
    surface = ImplicitFormula("x^2 + y^2 + z^2 - 0.81", bounds=BOX)
    o, d = random_rays(rng, 200)
    t_min = rng.uniform(0.0, 1.2, 200)
    t_max = rng.uniform(0.8, 2.0, 200)
    rays = Rays(o, d, t_min, t_max)
    hits = surface.intersect(rays)
    reference = Sphere(0.9).intersect(rays)
    np.testing.assert_array_equal(hits.hit, reference.hit)
    assert (hits.t[hits.hit] >= t_min[hits.hit]).all()
    assert (hits.t[hits.hit] < t_max[hits.hit]).all()
    np.testing.assert_array_equal(surface.nearest_t(rays), hits.t)
    np.testing.assert_array_equal(surface.occluded(rays), hits.hit)
    only_t = surface.intersect(rays, fields=())
    np.testing.assert_array_equal(only_t.t, hits.t)
    assert np.isnan(only_t.point).all() and np.isinf(only_t.error).all()
    assert np.isnan(hits.uv).all()
    np.testing.assert_array_equal(hits.part[hits.hit], 0)
    np.testing.assert_array_equal(hits.instance, np.where(hits.hit, 0, -1))
    lo, hi = surface.bounds()
    np.testing.assert_array_equal(lo, -1.0)
    np.testing.assert_array_equal(hi, 1.0)
    assert surface.cheap_nearest_t is False


def test_extreme_rays_are_solved_rescaled():
    # Directions of length 1e±200 and an origin at 1e200 (found: t was off by 5e199 with an
    # error bound of 2e-15 before these rows took core.extremes' exact rescaling).
    surface = ImplicitFormula("x^2 + y^2 + z^2 - 0.25", bounds=BOX)
    o = np.array(
        [[1e200, 0.1, 0.0], [3.0, 0.1, 0.0], [3.0, 0.1, 0.0], [3.0, 0.0, 0.0], [1e200, 0.6, 0.0]]
    )
    d = np.array(
        [
            [-1.0, 0.0, 0.0],
            [-1e-200, 0.0, 0.0],
            [-1e200, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
        ]
    )
    rays = Rays(o, d)
    hits, stats = intersect_quietly(surface, rays)
    reference = Sphere(0.5).intersect(rays)
    np.testing.assert_array_equal(hits.hit, [True, True, True, True, False])
    np.testing.assert_allclose(hits.t[:4], reference.t[:4], rtol=1e-14)
    np.testing.assert_allclose(hits.point[:4], reference.point[:4], atol=1e-14)
    assert (
        np.linalg.norm(hits.point[:4] - reference.point[:4], axis=1)
        <= hits.error[:4] + reference.error[:4]
    ).all()
    assert stats.status.tolist() == [CERTIFIED] * 4 + [MISS]
    np.testing.assert_array_equal(surface.nearest_t(rays), hits.t)
    np.testing.assert_array_equal(surface.occluded(rays), hits.hit)


def test_a_root_at_t_max_is_no_hit_in_hits_or_stats():
    # [t_min, t_max) is half open: the plane x = 0.5 at t = 0.5 is out of range for t_max = 0.5.
    surface = ImplicitFormula("x - 0.5", bounds=BOX)
    rays = Rays([[0.0, 0.0, 0.0]] * 2, [[1.0, 0.0, 0.0]] * 2, t_max=[0.5, 0.6])
    hits, stats = surface.intersect_with_stats(rays)
    assert hits.t[0] == np.inf and hits.t[1] == 0.5
    assert stats.status.tolist() == [MISS, CERTIFIED] and stats.certified == 1


def test_normals_point_toward_increasing_f():
    surface = ImplicitFormula("x^2 + y^2 + z^2 - 0.25", bounds=BOX)
    hits = surface.intersect(
        Rays([[-3.0, 0.0, 0.0], [0.0, 0.0, 0.0]], [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    )
    np.testing.assert_allclose(hits.normal, [[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], atol=1e-15)
    assert surface.contains([[0.0, 0.0, 0.0]])[0] and not surface.contains([[0.6, 0.0, 0.0]])[0]


def test_box_clips_the_surface():
    # The plane x = 0.5 exists everywhere, but only inside the box.
    surface = ImplicitFormula("x - 0.5", bounds=((0.0, 0.0, 0.0), (1.0, 1.0, 1.0)))
    hits = surface.intersect(Rays([[-1.0, 0.5, 0.5], [-1.0, 1.5, 0.5]], [[1.0, 0.0, 0.0]] * 2))
    assert hits.hit.tolist() == [True, False]
    assert abs(hits.t[0] - 1.5) <= hits.error[0]


def test_stats_account_for_every_ray(rng):
    surface = ImplicitFormula("x^2 + y^2 + z^2 - 0.81", bounds=BOX)
    o, d = random_rays(rng, 100)
    hits, stats = surface.intersect_with_stats(Rays(o, d))
    assert isinstance(stats, ImplicitFormulaStats) and stats.rays == 100
    assert stats.status.shape == (100,)
    hit_kinds = np.isin(stats.status, (CERTIFIED, SIGN_CHANGE, UNRESOLVED, LIMITED_HIT))
    np.testing.assert_array_equal(hit_kinds, hits.hit)
    assert stats.segments > 0 and stats.rounds > 0 and stats.newton_steps > 0


def test_round_limit_is_reported_not_guessed(rng):
    exact = ImplicitFormula("x^2 + y^2 + z^2 - 0.81", bounds=BOX)
    limited = ImplicitFormula("x^2 + y^2 + z^2 - 0.81", bounds=BOX, max_rounds=4)
    o, d = random_rays(rng, 100)
    rays = Rays(o, d)
    hits, stats = limited.intersect_with_stats(rays)
    assert stats.limited > 0
    assert np.isin(stats.status, (LIMITED_HIT, LIMITED_MISS)).sum() == stats.limited
    # A limited hit still covers the exact nearest hit with its error bound.
    truth = exact.intersect(rays)
    rows = stats.status == LIMITED_HIT
    assert truth.hit[rows].all()
    distance = np.linalg.norm(hits.point[rows] - truth.point[rows], axis=1)
    assert (distance <= hits.error[rows]).all()
    # A limited miss never claims a hit.
    assert not hits.hit[stats.status == LIMITED_MISS].any()


def test_with_parameters_and_instances(rng):
    surface = ImplicitFormula("x^2 + y^2 + z^2 - r^2", bounds=BOX, parameters={"r": 0.5})
    bigger = surface.with_parameters(r=0.8)
    o, d = random_rays(rng, 50)
    rays = Rays(o, d)
    np.testing.assert_allclose(bigger.nearest_t(rays), Sphere(0.8).nearest_t(rays), rtol=1e-13)
    matrix = np.diag([2.0, 2.0, 2.0, 1.0])
    placed = surface.transformed(matrix).intersect(rays)
    np.testing.assert_array_equal(placed.hit, Sphere(1.0).intersect(rays).hit)


def test_in_a_scene_with_a_builtin(rng):
    formula = ImplicitFormula("x^2 + y^2 + z^2 - 0.25", bounds=BOX)
    left = np.eye(4)
    left[0, 3] = -0.6
    right = np.eye(4)
    right[0, 3] = 0.6
    scene = Scene([Instance(formula, left), Instance(Sphere(0.5), right)])
    twin = Scene([Instance(Sphere(0.5), left), Instance(Sphere(0.5), right)])
    o, d = random_rays(rng, 200, spread=1.2)
    rays = Rays(o, d)
    hits, reference = scene.intersect(rays), twin.intersect(rays)
    np.testing.assert_array_equal(hits.instance, reference.instance)
    np.testing.assert_allclose(hits.t[hits.hit], reference.t[hits.hit], rtol=1e-13)
    np.testing.assert_allclose(hits.normal[hits.hit], reference.normal[hits.hit], atol=1e-12)
    np.testing.assert_array_equal(scene.occluded(rays), reference.hit)


# -- bad input -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "bounds",
    [
        ((0.0, 0.0, 0.0), (1.0, 0.0, 1.0)),  # empty along y
        ((1.0, 0.0, 0.0), (0.0, 1.0, 1.0)),  # lo > hi
        ((0.0, 0.0), (1.0, 1.0)),  # not 3-vectors
        ((0.0, 0.0, np.nan), (1.0, 1.0, 1.0)),
        ((0.0, 0.0, -np.inf), (1.0, 1.0, 1.0)),
        ((-1e308, 0.0, 0.0), (1e308, 1.0, 1.0)),  # diagonal overflows
        "box",
        None,
        3.0,
    ],
)
def test_bad_bounds_are_refused(bounds):
    with pytest.raises(ValueError, match="bounds"):
        ImplicitFormula("x", bounds=bounds)


def test_bad_formula_names_its_position():
    with pytest.raises(FormulaError) as error:
        ImplicitFormula("x + y*sinn(z)")
    assert error.value.position == 6 and "sinn" in str(error.value)
    with pytest.raises(FormulaError) as error:
        ImplicitFormula("x^2 + u")
    assert error.value.position == 6 and "u" in str(error.value)


def test_other_variables_and_options_are_refused():
    with pytest.raises(ValueError, match="expression"):
        ImplicitFormula(parse("u + v", ("u", "v")))
    with pytest.raises(ValueError, match="expression"):
        ImplicitFormula(42)
    with pytest.raises(ValueError, match="parameters"):
        ImplicitFormula("x - r", parameters={"r": np.nan})
    with pytest.raises(ValueError, match="parameters"):
        ImplicitFormula("x - r", parameters=[1.0])
    for bad in (0.0, 1.0, np.nan, -1e-12, True, "1e-12"):
        with pytest.raises(ValueError, match="relative_tolerance"):
            ImplicitFormula("x", relative_tolerance=bad)
    for bad in (0, -1, 10**9, 2.5, True, None):
        with pytest.raises(ValueError, match="max_rounds"):
            ImplicitFormula("x", max_rounds=bad)


# -- a defect found on the way -------------------------------------------------------------------


def test_interval_derivative_of_an_integer_power_keeps_its_sign():
    # d(z²)/dz = 2z over z ∈ [−0.6, −0.5] lies in [−1.2, −1.0]; the exponent c − 1 used to be
    # widened into a fractional interval, which gave [−1.2, 1.2] and stalled interval Newton on
    # half of every quadric.
    for text in ("z^2", "z*z", "pow(z, 2)"):
        bounds = parse(text).interval_gradient((0.0, 0.0), (0.0, 0.0), (-0.6, -0.5))
        assert -1.2 - 1e-12 <= bounds.lo[2] and bounds.hi[2] <= -1.0 + 1e-12, text
    cube = parse("z^3").interval_gradient((0.0, 0.0), (0.0, 0.0), (-0.6, -0.5))
    assert 0.75 - 1e-12 <= cube.lo[2] and cube.hi[2] <= 1.08 + 1e-12


def test_a_newton_sliver_without_a_root_is_not_a_hit():
    # Found by the formulas report: at a coarse tolerance, interval Newton cut a wide segment
    # of a ray that passes the sphere by (F ≥ 0.28 all along) down to a narrow sliver, which
    # was taken as a leaf without its own enclosure and reported as an unresolved hit
    # (F = 0.33 there). N(T) ∩ T ≠ ∅ is no proof of a root.
    import numpy as np

    from core import ImplicitFormula, Rays

    surface = ImplicitFormula(
        "x^2 + y^2 + z^2 - 0.81", ((-1, -1, -1), (1, 1, 1)), relative_tolerance=1e-3 / np.sqrt(12)
    )
    rays = Rays(
        np.array([[2.809410267414758, -5.337879508088041, 3.0903512941562346]]),
        np.array([[-0.5392718101299385, 0.7758222632072299, -0.3628486419448077]]),
    )
    hits, stats = surface.intersect_with_stats(rays)
    assert not hits.hit[0] and stats.unresolved == 0
