"""``ParametricFormula``: user formulas as members of the parametric family.

1. Twins: a sphere, a torus and a cylinder typed as formulas in the same (u, v) as
   ``ParametricSphere``, ``ParametricTorus`` and ``ParametricCylinder`` give the same hits, t,
   uv and normals (to ~1e-12) on random rays and on rays aimed at cell interiors; their second
   partials are the built-ins' analytic ones.
2. Guarantees: every cell's box, sphere and slab contain its piece (the check of
   tests/core/parametric/test_no_lost_hits.py), and rays at cell interiors of Enneper's
   surface, Dini's surface and a figure-8 Klein bottle agree with the dense-seeded brute-force
   reference of that test.
3. Tessellation: measured deviation ≤ tolerance (for the sphere and the Klein bottle also
   measured against the independent built-in surfaces).
4. Holes (NaN) and jumps (floor): correct hits, honest misses, no warnings.
5. Bad input raises ValueError naming the argument; formula errors keep their position.
"""

import warnings

import numpy as np
import pytest

from core import (
    FormulaError,
    KleinBottle,
    ParametricCylinder,
    ParametricSphere,
    ParametricTorus,
    Rays,
)
from core.formula.parametric import ParametricFormula
from core.tessellation import tessellate
from tests.core.parametric.test_no_lost_hits import _check_cells, _rays_at_cells, dense_reference

PI = np.pi

SPHERE = ("r*sin(v)*cos(u)", "r*sin(v)*sin(u)", "-r*cos(v)")
TORUS = ("(R + r*cos(v))*cos(u)", "(R + r*cos(v))*sin(u)", "r*sin(v)")
CYLINDER = ("r*cos(u)", "r*sin(u)", "v")
KLEIN = (
    "(r + cos(u/2)*sin(v) - sin(u/2)*sin(2*v))*cos(u)",
    "(r + cos(u/2)*sin(v) - sin(u/2)*sin(2*v))*sin(u)",
    "sin(u/2)*sin(v) + cos(u/2)*sin(2*v)",
)
ENNEPER = ("u - u^3/3 + u*v^2", "v - v^3/3 + v*u^2", "u^2 - v^2")
DINI = ("a*cos(u)*sin(v)", "a*sin(u)*sin(v)", "a*(cos(v) + log(tan(v/2))) + b*u")


def sphere_formula(**options):
    return ParametricFormula(
        SPHERE,
        domain=((0.0, 2.0 * PI), (0.0, PI)),
        parameters={"r": 1.3},
        periodic_u=True,
        **options,
    )


def torus_formula(**options):
    return ParametricFormula(
        TORUS,
        domain=((0.0, 2.0 * PI), (0.0, 2.0 * PI)),
        parameters={"R": 1.0, "r": 0.25},
        periodic_u=True,
        periodic_v=True,
        **options,
    )


def cylinder_formula(**options):
    return ParametricFormula(
        CYLINDER,
        domain=((0.0, 2.0 * PI), (-1.0, 1.0)),
        parameters={"r": 0.7},
        periodic_u=True,
        **options,
    )


def klein_formula(**options):
    return ParametricFormula(
        KLEIN,
        domain=((0.0, 2.0 * PI), (0.0, 2.0 * PI)),
        parameters={"r": 2.0},
        periodic_u=True,
        periodic_v=True,
        **options,
    )


def enneper_formula(**options):
    return ParametricFormula(ENNEPER, domain=((-1.5, 1.5), (-1.5, 1.5)), **options)


def dini_formula(**options):
    return ParametricFormula(
        DINI, domain=((0.0, 4.0 * PI), (0.1, 2.0)), parameters={"a": 1.0, "b": 0.2}, **options
    )


TWINS = {
    "sphere": (sphere_formula, lambda: ParametricSphere(1.3)),
    "torus": (torus_formula, lambda: ParametricTorus(1.0, 0.25)),
    "cylinder": (cylinder_formula, lambda: ParametricCylinder(0.7, 2.0)),
}

NAMED = {
    "sphere": sphere_formula,
    "torus": torus_formula,
    "cylinder": cylinder_formula,
    "klein": klein_formula,
    "enneper": enneper_formula,
    "dini": dini_formula,
}


def _random_rays(rng, count, reach):
    """Rays from a shell of radius 3·reach toward random points within reach of the origin."""
    origins = rng.normal(size=(count, 3))
    origins *= 3.0 * reach / np.linalg.norm(origins, axis=1)[:, None]
    targets = rng.uniform(-reach, reach, size=(count, 3))
    return origins, targets - origins


def _angle_difference(a, b, period):
    """|a − b| modulo the period, (N,)."""
    d = np.mod(a - b, period)
    return np.minimum(d, period - d)


def _assert_same_hits(formula, builtin, origins, directions):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hits = formula.intersect(Rays(origins, directions))
    expected = builtin.intersect(Rays(origins, directions))
    np.testing.assert_array_equal(hits.hit, expected.hit)
    assert hits.hit.sum() > 0.2 * len(origins)
    h = hits.hit
    scale = np.linalg.norm(origins[h], axis=1) / np.linalg.norm(directions[h], axis=1)
    assert np.abs(hits.t[h] - expected.t[h]).max() <= 1e-12 * scale.max()
    assert np.abs(hits.point[h] - expected.point[h]).max() <= 1e-12 * scale.max()
    assert np.abs(hits.normal[h] - expected.normal[h]).max() <= 1e-12
    for k, ((lo, hi), periodic) in enumerate(zip(builtin.domain, builtin.periodic, strict=True)):
        if periodic:
            difference = _angle_difference(hits.uv[h, k], expected.uv[h, k], hi - lo)
        else:
            difference = np.abs(hits.uv[h, k] - expected.uv[h, k])
        assert difference.max() <= 1e-12 * (hi - lo)
    # The error bound covers the distance to the built-in's hit (itself within its bound).
    gap = np.linalg.norm(hits.point[h] - expected.point[h], axis=1)
    assert (gap <= hits.error[h] + expected.error[h]).all()
    return hits


# -- 1. twins ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(TWINS))
def test_twin_agrees_with_builtin_on_random_rays(name, rng):
    make_formula, make_builtin = TWINS[name]
    formula, builtin = make_formula(), make_builtin()
    lo, hi = builtin.bounds()
    origins, directions = _random_rays(rng, 1500, float(np.abs(np.concatenate([lo, hi])).max()))
    _assert_same_hits(formula, builtin, origins, directions)


@pytest.mark.parametrize("name", sorted(TWINS))
def test_twin_agrees_with_builtin_on_rays_at_cell_interiors(name, rng):
    make_formula, make_builtin = TWINS[name]
    formula, builtin = make_formula(), make_builtin()
    # Aimed at the interiors of the formula's own cells, and of the built-in's (other grids).
    for aimed in (formula, builtin):
        origins, directions = _rays_at_cells(aimed, rng, 400)
        hits = _assert_same_hits(formula, builtin, origins, directions)
        assert hits.hit.all()


def test_twins_evaluate_as_builtins(rng):
    u = rng.uniform(0.0, 2.0 * PI, 200)
    v = rng.uniform(0.0, PI, 200)
    for name, (make_formula, make_builtin) in TWINS.items():
        formula, builtin = make_formula(), make_builtin()
        (u_lo, u_hi), (v_lo, v_hi) = builtin.domain
        vv = v_lo + (v_hi - v_lo) * v / PI
        for mine, theirs in zip(
            formula._evaluate(u, vv), builtin._evaluate(u, vv, None), strict=True
        ):
            np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-14, err_msg=name)
        np.testing.assert_allclose(
            formula.mixed_partial(u, vv),
            builtin.mixed_partial(u, vv),
            rtol=0,
            atol=1e-14,
            err_msg=name,
        )
        np.testing.assert_allclose(
            formula.normal(u, vv), builtin.normal(u, vv), rtol=0, atol=1e-13, err_msg=name
        )
    # The torus's second partials, by hand: P_uu = −ρ(cos u, sin u, 0), P_vv = −r(cos v cos u,
    # cos v sin u, sin v), ρ = R + r cos v.
    torus = torus_formula()
    p_uu, _, p_vv = torus.second_partials(u, v)
    rho = 1.0 + 0.25 * np.cos(v)
    np.testing.assert_allclose(
        p_uu, -rho[:, None] * np.stack([np.cos(u), np.sin(u), 0 * u], axis=1), atol=1e-14
    )
    np.testing.assert_allclose(
        p_vv,
        -0.25 * np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)], axis=1),
        atol=1e-14,
    )


def test_pole_normal_is_the_limit():
    # ∂P/∂u vanishes at the sphere's poles: the normal is the limit, −Z at v = 0, +Z at π.
    normal = sphere_formula().normal(np.array([0.3, 2.0]), np.array([0.0, PI]))
    np.testing.assert_allclose(normal, [[0, 0, -1], [0, 0, 1]], atol=1e-9)


def test_with_parameters_is_the_new_surface(rng):
    moved = torus_formula().with_parameters(R=1.5)
    assert dict(moved.parameters) == {"R": 1.5, "r": 0.25}
    origins, directions = _random_rays(rng, 600, 1.75)
    _assert_same_hits(moved, ParametricTorus(1.5, 0.25), origins, directions)
    with pytest.raises(ValueError, match="'k' is not a parameter"):
        torus_formula().with_parameters(k=1.0)


def test_accuracy_options_are_passed_through(rng):
    formula = torus_formula(residual_tolerance=1e-9, max_iterations=40, seed_resolution=(32, 16))
    assert (formula.residual_tolerance, formula.max_iterations) == (1e-9, 40)
    assert formula._cell_grid().resolution == (32, 16)
    origins, directions = _random_rays(rng, 200, 1.25)
    _, stats = formula.intersect_with_stats(Rays(origins, directions))
    assert (stats.residual_tolerance, stats.max_iterations) == (1e-9, 40)
    assert formula.with_parameters(r=0.3).seed_resolution == (32, 16)


# -- 2. guaranteed cells and no lost hits ----------------------------------------------------


@pytest.mark.parametrize("name", sorted(NAMED))
def test_cell_bounds_contain_their_piece(name):
    surface = NAMED[name]()
    grid = surface._cell_grid()
    _check_cells(surface, grid.cells)
    lo, hi = surface.bounds()
    u, v = np.meshgrid(np.linspace(*surface.domain[0], 301), np.linspace(*surface.domain[1], 301))
    points = surface.point(u, v).reshape(-1, 3)
    assert (points >= lo).all() and (points <= hi).all() and surface.bounds_proven


@pytest.mark.parametrize("name, count", [("enneper", 120), ("dini", 120), ("klein", 120)])
def test_no_lost_hits_on_rays_at_cell_interiors(name, count, rng):
    surface = NAMED[name](residual_tolerance=1e-12)
    origins, directions = _rays_at_cells(surface, rng, count)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hits, stats = surface.intersect_with_stats(Rays(origins, directions))
    expected = dense_reference(surface, origins, directions)
    assert np.isfinite(expected).all()
    assert hits.hit.all(), np.flatnonzero(~hits.hit)
    relative = np.abs(hits.t - expected) / expected
    assert relative.max() < 1e-9, (np.argmax(relative), relative.max())
    assert stats.failures == 0


def test_klein_formula_is_the_builtin_klein_bottle(rng):
    formula = klein_formula()
    assert formula.periodic == (False, True) and formula.twisted == (True, False)
    builtin = KleinBottle(2.0)
    origins, directions = _random_rays(rng, 800, 3.0)
    hits = _assert_same_hits(formula, builtin, origins, directions)
    # Across the twisted seam the wrapped parameters name the same point.
    u, v = formula.wrap(np.array([2.0 * PI + 0.4]), np.array([1.0]))
    np.testing.assert_allclose(
        formula.point(u, v), formula.point([2.0 * PI + 0.4], [1.0]), atol=1e-14
    )
    assert 0.0 <= u[0] < 2.0 * PI and hits.hit.any()


# -- 3. tessellation -------------------------------------------------------------------------


def _mesh_samples(mesh):
    """Edge midpoints and face centroids of a mesh, (S, 3), with the (normalised) uv of the
    nearest corner of each, (S, 2): the points where a mesh strays farthest."""
    sizes = mesh.face_sizes
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    face = np.repeat(np.arange(sizes.size), sizes)
    corners = np.arange(mesh.corner_verts.size)
    following = starts[face] + (corners - starts[face] + 1) % sizes[face]
    points = mesh.vertices[mesh.corner_verts]
    midpoints = 0.5 * (points[corners] + points[following])
    centroids = np.add.reduceat(points, starts) / sizes[:, None]
    return (
        np.concatenate([midpoints, centroids]),
        np.concatenate([mesh.corner_uvs, mesh.corner_uvs[starts]]),
    )


def _twin_distance(name, surface, mesh):
    """Distances of the mesh's samples to the surface, measured independently of the
    tessellator's own measure: closed forms for the sphere and the torus, the built-in
    ``KleinBottle`` for the Klein bottle, foot points on the formula surface otherwise."""
    samples, uv = _mesh_samples(mesh)
    if name == "sphere":
        return np.abs(np.linalg.norm(samples, axis=1) - 1.3)
    if name == "torus":
        ring = np.hypot(samples[:, 0], samples[:, 1]) - 1.0
        return np.abs(np.hypot(ring, samples[:, 2]) - 0.25)
    from core.tessellation.adaptive import _Topology, foot_point_distance

    target = KleinBottle(2.0) if name == "klein" else surface
    (u0, u1), (v0, v1) = surface.domain
    return foot_point_distance(
        target, samples, u0 + (u1 - u0) * uv[:, 0], v0 + (v1 - v0) * uv[:, 1], _Topology(target, 0)
    )


@pytest.mark.parametrize(
    "name, tolerance",
    [("enneper", 1e-3), ("dini", 1e-3), ("klein", 1e-3), ("sphere", 1e-3), ("torus", 1e-2)],
)
def test_tessellation_within_tolerance(name, tolerance):
    surface = NAMED[name]()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mesh = tessellate(surface, tolerance)
    assert mesh.max_deviation <= tolerance
    # Vertices lie on the surface at their own parameters (the mesh's uv is normalised).
    uv = mesh.corner_uvs
    (u0, u1), (v0, v1) = surface.domain
    points = surface.point(u0 + (u1 - u0) * uv[:, 0], v0 + (v1 - v0) * uv[:, 1])
    np.testing.assert_allclose(mesh.vertices[mesh.corner_verts], points, atol=1e-12)
    distance = _twin_distance(name, surface, mesh)
    assert np.isfinite(distance).all() and distance.max() <= tolerance
    assert distance.max() > 0.05 * tolerance  # the samples are off the vertices


# -- 4. holes and jumps ----------------------------------------------------------------------


def _down_rays(rng, count, half):
    xy = rng.uniform(-half, half, size=(count, 2))
    origins = np.column_stack([xy, np.full(count, 3.0)])
    return xy, origins, np.tile([0.0, 0.0, -1.0], (count, 1))


def test_hole_is_no_surface_and_raises_nothing(rng):
    # z = sqrt(1 − u² − v²) over a square wider than the disc: NaN outside it.
    dome = ParametricFormula(
        ("u", "v", "sqrt(1 - u^2 - v^2)"),
        domain=((-1.2, 1.2), (-1.2, 1.2)),
        seed_resolution=(24, 24),
    )
    xy, origins, directions = _down_rays(rng, 1500, 1.2)
    radius = np.hypot(xy[:, 0], xy[:, 1])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hits = dome.intersect(Rays(origins, directions))
        blocked = dome.occluded(Rays(origins, directions))
        normals = dome.normal(np.array([0.0, 2.0]), np.array([0.0, 0.0]))
    inside = radius < 1.0
    assert not hits.hit[~inside].any() and not blocked[~inside].any()
    assert hits.hit[inside].all() and blocked[inside].all()
    z = np.sqrt(1.0 - radius[inside] ** 2)
    assert np.abs(hits.t[inside] - (3.0 - z)).max() <= 1e-12
    np.testing.assert_allclose(normals[0], [0.0, 0.0, 1.0])
    assert np.isnan(normals[1]).all()  # no surface there: no normal either
    assert dome.bounds()[1][2] >= 1.0 and dome.bounds()[0][2] <= 0.0


def _hemisphere_nearest(origins, directions):
    """Nearest t ≥ 0 of each ray on the unit sphere's upper half z ≥ 0 (closed form), inf if
    none."""
    a = np.einsum("ij,ij->i", directions, directions)
    b = 2.0 * np.einsum("ij,ij->i", origins, directions)
    c = np.einsum("ij,ij->i", origins, origins) - 1.0
    disc = b * b - 4.0 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    nearest = np.full(len(origins), np.inf)
    for t in ((-b - root) / (2.0 * a), (-b + root) / (2.0 * a)):
        z = origins[:, 2] + t * directions[:, 2]
        take = (disc >= 0.0) & (t >= 0.0) & (z >= 0.0) & np.isinf(nearest)
        nearest[take] = t[take]
    return nearest


def test_rim_of_a_hole_is_found_from_every_side(rng):
    # Regression: cells whose centre lies in the hole had NaN bounds and were dropped, so
    # slanted rays lost the dome's pieces near its rim (measured on 4000 such rays: 28 lost,
    # only 6 counted as failures; 274 at an 8 × 8 grid). Now such cells are bounded by the
    # formulas' enclosure
    # (``_cell_enclosure``) and split until their defined part is reached.
    dome = ParametricFormula(("u", "v", "sqrt(1 - u^2 - v^2)"), domain=((-1.2, 1.2), (-1.2, 1.2)))
    count = 2000
    radius = np.sqrt(rng.uniform(0.9**2, 1.0, count))
    angle = rng.uniform(0.0, 2.0 * PI, count)
    targets = np.column_stack(
        [radius * np.cos(angle), radius * np.sin(angle), np.sqrt(1.0 - radius * radius)]
    )
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    origins = targets - 3.0 * directions
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hits, stats = dome.intersect_with_stats(Rays(origins, directions))
    expected = _hemisphere_nearest(origins, directions)
    assert np.isfinite(expected).all() and hits.hit.all()
    # Exact where the nearest hit is not within a deepest-level cell of the rim (z ≥ 0.05:
    # 1 − r ≥ 1.25e-3, a deepest cell is 1.2e-3 wide), where P's slope is infinite.
    z = origins[:, 2] + expected * directions[:, 2]
    clear = z >= 0.05
    assert clear.mean() > 0.9
    assert np.abs(hits.t[clear] - expected[clear]).max() <= 1e-9
    assert stats.failures == 0


def test_tessellating_a_hole_is_refused_not_a_nan_mesh():
    # Regression: the adaptive tessellator returned vertices at NaN and max_deviation NaN.
    dome = ParametricFormula(("u", "v", "sqrt(1 - u^2 - v^2)"), domain=((-1.2, 1.2), (-1.2, 1.2)))
    with pytest.raises(
        ValueError, match="ParametricFormula is undefined .NaN. at .* mesh vertices"
    ):
        tessellate(dome, 1e-2)
    # Restricted to where it is defined (a square inside the disc), it tessellates.
    inner = ParametricFormula(("u", "v", "sqrt(1 - u^2 - v^2)"), domain=((-0.6, 0.6), (-0.6, 0.6)))
    mesh = tessellate(inner, 1e-3)
    assert np.isfinite(mesh.vertices).all() and mesh.max_deviation <= 1e-3


def test_cells_at_a_hole_contain_their_defined_piece():
    dome = ParametricFormula(
        ("u", "v", "sqrt(1 - u^2 - v^2)"),
        domain=((-1.2, 1.2), (-1.2, 1.2)),
        seed_resolution=(16, 16),
    )
    cells = dome._cell_grid().cells
    s = np.linspace(0.0, 1.0, 33)
    u = cells.u0[:, None, None] + (cells.u1 - cells.u0)[:, None, None] * s[None, :, None]
    v = cells.v0[:, None, None] + (cells.v1 - cells.v0)[:, None, None] * s[None, None, :]
    u, v = np.broadcast_arrays(u, v)
    points = dome.point(u.reshape(len(cells), -1), v.reshape(len(cells), -1))
    defined = np.isfinite(points).all(axis=2)
    # Cells with the centre in the hole but part of the dome inside: bounded, not dropped.
    rim = cells.hole & defined.any(axis=1)
    assert rim.sum() >= 8 and np.isfinite(cells.rho[rim]).all()
    assert (cells.sin_cone[cells.hole] == 1.0).all()
    inside = (points >= cells.lo[:, None]) & (points <= cells.hi[:, None])
    assert inside.all(axis=2)[defined].all()
    distance = np.linalg.norm(points - cells.centre[:, None], axis=2)
    assert (distance <= cells.rho[:, None])[defined].all()
    height = np.abs(np.einsum("mki,mi->mk", points - cells.centre[:, None], cells.normal))
    assert (height <= cells.delta[:, None])[defined].all()
    # Cells wholly in the hole keep no ray (no sphere).
    assert np.isnan(cells.rho[cells.hole & ~defined.any(axis=1)]).all()


def test_jump_gives_the_steps(rng):
    stairs = ParametricFormula(
        ("u", "v", "floor(4*u)/4"), domain=((-1.0, 1.0), (-1.0, 1.0)), seed_resolution=(16, 16)
    )
    xy, origins, directions = _down_rays(rng, 300, 1.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hits = stairs.intersect(Rays(origins, directions))
    inside = (np.abs(xy) <= 1.0).all(axis=1)
    assert not hits.hit[~inside].any() and hits.hit[inside].all()
    assert np.abs(hits.t[inside] - (3.0 - np.floor(4.0 * xy[inside, 0]) / 4.0)).max() <= 1e-12


def test_unbounded_formula_gets_sampled_bounds():
    # sin(u)/u has no finite interval near u = 0 (0/0 there): the bounds are partly sampled.
    surface = ParametricFormula(("u", "v", "sin(u)/u"), domain=((-1.0, 1.0), (0.0, 1.0)))
    assert not surface.bounds_proven
    lo, hi = surface.bounds()
    assert lo[2] <= np.sin(1.0) and hi[2] >= 0.999 and np.isfinite(lo).all()


# -- 5. bad input ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "formulas, match",
    [
        (("u", "v"), "formulas must be three"),
        (("u", "v", "0", "1"), "formulas must be three"),
        ("u, v, 0", "formulas must be three"),
        (None, "formulas must be three"),
        (("u", 2.0, "0"), r"formulas\[1\] \(fy\) must be a formula text"),
    ],
)
def test_formulas_must_be_three_texts(formulas, match):
    with pytest.raises(ValueError, match=match):
        ParametricFormula(formulas)


@pytest.mark.parametrize(
    "domain, match",
    [
        (((0.0, 1.0),), "domain must be"),
        ("0, 1", "domain must be"),
        (5.0, "domain must be"),
        (((1.0, 0.0), (0.0, 1.0)), "domain of u must have u_min < u_max"),
        (((0.0, 1.0), (2.0, 2.0)), "domain of v must have v_min < v_max"),
        (((0.0, np.inf), (0.0, 1.0)), "domain of u must hold finite numbers"),
        (((0.0, 1.0), (np.nan, 1.0)), "domain of v must hold finite numbers"),
        (((False, 1.0), (0.0, 1.0)), "domain of u must hold finite numbers"),
        (((0.0, 1.0, 2.0), (0.0, 1.0)), "domain must be"),
    ],
)
def test_bad_domain(domain, match):
    with pytest.raises(ValueError, match=match):
        ParametricFormula(("u", "v", "0"), domain=domain)


def test_formula_errors_name_the_coordinate_and_keep_the_position():
    with pytest.raises(FormulaError, match=r"formulas\[0\] \(fx\): unknown name 'x'") as caught:
        ParametricFormula(("x + u", "v", "0"))
    assert caught.value.position == 0 and caught.value.text == "x + u"
    with pytest.raises(
        FormulaError,
        match=r"formulas\[2\] \(fz\): unknown function 'sinn' "
        r"at column 5",
    ) as caught:
        ParametricFormula(("u", "v", "u + sinn(v)"))
    assert caught.value.position == 4 and isinstance(caught.value, ValueError)
    with pytest.raises(FormulaError, match=r"formulas\[1\] \(fy\)"):
        ParametricFormula(("u", "__import__('os')", "0"))


@pytest.mark.parametrize(
    "options, match",
    [
        ({"parameters": {"r": float("nan")}}, r"parameters\['r'\]"),
        ({"parameters": {"u": 1.0}}, r"parameters\['u'\]"),
        ({"periodic_u": 1}, "periodic_u must be True or False"),
        ({"periodic_v": "yes"}, "periodic_v must be True or False"),
        ({"periodic_u": True}, "periodic_u is True but"),
        ({"periodic_v": True}, "periodic_v is True but"),
        ({"residual_tolerance": -1.0}, "residual_tolerance"),
        ({"max_iterations": 0}, "max_iterations"),
        ({"seed_resolution": (0, 4)}, "seed_resolution"),
    ],
)
def test_bad_options(options, match):
    with pytest.raises(ValueError, match=match):
        ParametricFormula(("u", "v", "r*u*v" if "parameters" in options else "u*v"), **options)


def test_surface_undefined_everywhere_is_refused():
    with pytest.raises(ValueError, match="formulas: P.*undefined"):
        ParametricFormula(("u", "v", "sqrt(-1 - u^2)"))
    with pytest.raises(ValueError, match="formulas: P.*undefined .NaN or infinite"):
        ParametricFormula(("u", "v", "9^9^9*u"))
    with pytest.raises(ValueError, match=r"formulas: P\(u, v\) is the single point \[1.0, 2.0"):
        ParametricFormula(("1", "2", "k"), parameters={"k": 3.0})
