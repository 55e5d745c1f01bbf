"""addon/definition.py: property values ⇄ core surfaces, tolerance and size rules."""

from types import SimpleNamespace

import numpy as np
import pytest


@pytest.fixture
def definition(addon_module):
    return addon_module.addon.definition


@pytest.fixture
def core(addon_module):
    return addon_module.core


def test_families_in_menu_order_implicit_then_parametric_then_formulas(definition):
    # The solids of issue 13 come last (the family enum stores indices; the Add menu orders
    # them, tests/addon/test_solid_families.py).
    assert list(definition.FAMILIES) == [
        "SPHERE",
        "PLANE",
        "CYLINDER",
        "CONE",
        "TORUS",
        "QUADRIC",
        *PARAMETRIC_FAMILIES,
        *FORMULA_FAMILIES,
        *definition.SOLID_FAMILIES,
    ]
    assert [
        f.identifier for f in definition.FAMILIES.values() if f.parametric and not f.formula
    ] == PARAMETRIC_FAMILIES
    assert [f.identifier for f in definition.FAMILIES.values() if f.formula] == FORMULA_FAMILIES
    assert definition.FAMILIES["PARAMETRIC_FORMULA"].parametric


FORMULA_FAMILIES = ["IMPLICIT_FORMULA", "PARAMETRIC_FORMULA"]


PARAMETRIC_FAMILIES = [
    "PARAMETRIC_SPHERE",
    "PARAMETRIC_TORUS",
    "REVOLUTION",
    "TEAPOT",
    "MOBIUS",
    "KLEIN_BOTTLE",
]


def test_quadric_kinds_are_the_cores_then_coefficients(definition, core):
    assert [item[0] for item in definition.QUADRIC_KINDS] == [*core.QUADRIC_KINDS, "COEFFICIENTS"]


def test_family_values_reads_only_the_family_parameters(definition):
    source = SimpleNamespace(**definition.DEFAULTS, tolerance=1e-3)
    assert definition.family_values("CONE", source) == dict(
        radius1=1.0,
        radius2=0.0,
        depth=2.0,
        caps=True,
        sweep_angle=2 * np.pi,
        height_range=(0.0, 1.0),
    )
    quadric = definition.family_values("QUADRIC", source)
    assert quadric == dict(
        quadric_kind="ELLIPSOID",
        semi_axes=(1.0, 1.0, 1.0),
        quadric_diagonal=(1.0, 1.0, 1.0),
        quadric_off_diagonal=(0.0, 0.0, 0.0),
        quadric_linear=(0.0, 0.0, 0.0),
        quadric_constant=-1.0,
        clip_box=(2.0, 2.0, 2.0),
    )


@pytest.mark.parametrize(
    "family, values, expected",
    [
        ("SPHERE", dict(radius=2.0), "Sphere(radius=2.0)"),
        ("PLANE", dict(size=3.0), "Plane(size=3.0)"),
        (
            "CYLINDER",
            dict(radius=1.0, depth=2.0, caps=False),
            "Cylinder(radius=1.0, depth=2.0, caps=False)",
        ),
        (
            "CONE",
            dict(radius1=1.0, radius2=0.5, depth=2.0, caps=True),
            "Cone(radius1=1.0, radius2=0.5, depth=2.0, caps=True)",
        ),
        (
            "TORUS",
            dict(major_radius=1.0, minor_radius=0.25),
            "Torus(major_radius=1.0, minor_radius=0.25)",
        ),
    ],
)
def test_surface_from_values_builds_the_core_primitive(definition, family, values, expected):
    assert repr(definition.surface_from_values(family, values)) == expected


def test_quadric_from_values(definition, core):
    surface = definition.surface_from_values(
        "QUADRIC",
        dict(
            quadric_kind="HYPERBOLOID_ONE_SHEET",
            semi_axes=(1.0, 2.0, 3.0),
            clip_box=(4.0, 4.0, 2.0),
        ),
    )
    assert isinstance(surface, core.Quadric) and surface.kind == "HYPERBOLOID_ONE_SHEET"
    np.testing.assert_array_equal(surface.semi_axes, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(surface.clip_box, [4.0, 4.0, 2.0])


def test_semi_axis_errors_name_semi_axes(definition):
    with pytest.raises(ValueError, match="^semi_axes: b must be"):
        definition.surface_from_values(
            "QUADRIC",
            dict(quadric_kind="ELLIPSOID", semi_axes=(1.0, 0.0, 1.0), clip_box=(1.0, 1.0, 1.0)),
        )


@pytest.mark.parametrize(
    "family, values, named",
    [
        ("SPHERE", dict(radius=3.4e38), "radius must be at most"),
        (
            "QUADRIC",
            dict(quadric_kind="ELLIPSOID", semi_axes=(1.0, 1.0, 1.0), clip_box=(1.0, 2e6, 1.0)),
            "clip_box must be at most",
        ),
    ],
)
def test_lengths_beyond_float32_meshes_are_refused(definition, family, values, named):
    with pytest.raises(ValueError, match=named):
        definition.surface_from_values(family, values)


def test_unknown_family_is_refused(definition):
    with pytest.raises(ValueError, match="family must be one of SPHERE"):
        definition.surface_from_values("BLOB", {})


@pytest.mark.parametrize("tolerance", [0.0, -1e-3, 5e-6, 0.2, float("nan"), float("inf")])
def test_tolerance_outside_its_range_is_refused(definition, tolerance):
    with pytest.raises(ValueError, match="tolerance must be between 1e-05 and 0.1"):
        definition.check_tolerance(tolerance)


@pytest.mark.parametrize("limit", [1e-5, 0.1])
def test_tolerance_at_a_limit_stored_as_float32_is_accepted(definition, limit):
    """Issue 10: 0.1 typed into the float32 field reads 0.10000000149 and was refused."""
    stored = float(np.float32(limit))
    assert stored != limit
    assert definition.check_tolerance(stored) == limit
    # The next float32 beyond the limit is refused.
    beyond = float(np.nextafter(np.float32(limit), np.float32(0.0 if limit == 1e-5 else 1.0)))
    with pytest.raises(ValueError, match="tolerance must be between"):
        definition.check_tolerance(beyond)


def test_tolerance_at_the_limit_from_the_panel(bpy_module):
    assert bpy_module.ops.mesh.analytic_sphere_add() == {"FINISHED"}
    props = bpy_module.context.object.analytic_surface
    props.tolerance = 0.1
    assert props.tolerance != 0.1 and props.status == ""


@pytest.mark.parametrize(
    "family, values, size",
    [
        ("SPHERE", dict(radius=2.0), 2.0),
        ("PLANE", dict(size=3.0), 1.5),
        ("CYLINDER", dict(radius=0.5, depth=4.0, caps=True), 2.0),
        ("TORUS", dict(major_radius=1.0, minor_radius=0.25), 1.25),
    ],
)
def test_size_is_the_largest_half_extent(definition, family, values, size):
    assert definition.surface_size(definition.surface_from_values(family, values)) == size


def test_preview_uses_tolerance_times_size_and_stays_within_it(definition):
    built = definition.build_preview("TORUS", dict(major_radius=2.0, minor_radius=0.5), 2e-3)
    assert built.absolute_tolerance == pytest.approx(2e-3 * 2.5)
    assert 0.0 < built.mesh.max_deviation <= built.absolute_tolerance


def test_same_relative_tolerance_gives_the_same_mesh_at_any_scale(definition):
    small = definition.build_preview("SPHERE", dict(radius=0.01), 1e-3).mesh
    large = definition.build_preview("SPHERE", dict(radius=100.0), 1e-3).mesh
    assert small.face_count == large.face_count
    np.testing.assert_allclose(large.vertices, 1e4 * small.vertices, rtol=1e-12, atol=1e-12)


# -- Coefficient quadrics -------------------------------------------------------------------------


def rotation_matrix(axis, angle):
    """Rotation by ``angle`` about ``axis`` (Rodrigues)."""
    axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    cross = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * cross + (1.0 - np.cos(angle)) * cross @ cross


def placed_coefficients(core, kind, semi_axes, rotation, translation, scale=1.0):
    """(A, b, c) of scale · F_canonical(Rᵀ(x − t)): the canonical kind moved by a rigid map."""
    canonical = core.Quadric.from_kind(kind, semi_axes, None if kind == "ELLIPSOID" else (1, 1, 1))
    translation = np.asarray(translation, dtype=np.float64)
    A = rotation @ canonical.A @ rotation.T
    b = rotation @ canonical.b - 2.0 * A @ translation
    c = translation @ A @ translation - (rotation @ canonical.b) @ translation + canonical.c
    return scale * A, scale * b, scale * c


def coefficient_values(A, b, c, clip_box=(1.0, 1.0, 1.0), float32=True):
    """Definition values of a coefficient quadric, rounded to float32 as Blender stores them."""
    rounded = (
        (lambda v: tuple(float(x) for x in np.float32(v)))
        if float32
        else (lambda v: tuple(float(x) for x in v))
    )
    return dict(
        quadric_kind="COEFFICIENTS",
        semi_axes=(1.0, 1.0, 1.0),
        quadric_diagonal=rounded(np.diag(A)),
        quadric_off_diagonal=rounded([A[0, 1], A[0, 2], A[1, 2]]),
        quadric_linear=rounded(b),
        quadric_constant=rounded([c])[0],
        clip_box=clip_box,
    )


def general_quadric(core, values):
    """core.Quadric(A, b, c) of the values: F and ∇F exactly as the definition states them."""
    xx, yy, zz = values["quadric_diagonal"]
    xy, xz, yz = values["quadric_off_diagonal"]
    A = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    return core.Quadric(A, values["quadric_linear"], values["quadric_constant"])


ROTATION = rotation_matrix((1.0, 2.0, 3.0), 0.7)
SHIFT = (0.5, -1.0, 2.0)


@pytest.mark.parametrize(
    "kind, semi_axes",
    [
        ("HYPERBOLOID_ONE_SHEET", (0.5, 0.8, 1.0)),
        ("ELLIPTIC_PARABOLOID", (1.0, 0.7, 1.0)),
        ("HYPERBOLIC_PARABOLOID", (1.0, 0.6, 1.5)),
    ],
)
def test_float32_coefficients_of_a_moved_quadric_keep_their_kind(definition, core, kind, semi_axes):
    """Rounded to float32, a rotated paraboloid's zero eigenvalue becomes ~1e-8·‖A‖; it must
    still be a paraboloid (the core's float64 default threshold reads it as a hyperboloid)."""
    values = coefficient_values(*placed_coefficients(core, kind, semi_axes, ROTATION, SHIFT))
    instance = definition.surface_from_values("QUADRIC", values)
    assert isinstance(instance, core.Instance) and instance.surface.kind == kind
    rigid = instance.world_from_local.matrix
    np.testing.assert_allclose(rigid[:3, :3] @ rigid[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rigid[:3, :3]) == pytest.approx(1.0)
    assert definition.classify_coefficients(values)[0] == kind


def test_coefficients_default_to_the_unit_sphere(definition, core):
    values = {name: definition.DEFAULTS[name] for name in definition.FAMILIES["QUADRIC"].parameters}
    values["quadric_kind"] = "COEFFICIENTS"
    instance = definition.surface_from_values("QUADRIC", values)
    assert instance.surface.kind == "ELLIPSOID"
    np.testing.assert_allclose(instance.surface.semi_axes, 1.0)
    lower, upper = instance.bounds()
    np.testing.assert_allclose(lower, -1.0, atol=1e-12)
    np.testing.assert_allclose(upper, 1.0, atol=1e-12)


@pytest.mark.parametrize("scale", [1.0, -2.0], ids=["as-is", "negated"])
def test_coefficient_quadric_is_what_ray_casts_intersect(definition, core, scale):
    """The surface built for ray casting, placed by a matrix_world, is hit on the general F = 0;
    its normals keep the canonical orientation: +∇F/|∇F| when F is a positive multiple of the
    canonical function, −∇F/|∇F| for the negated coefficients."""
    values = coefficient_values(
        *placed_coefficients(
            core, "HYPERBOLOID_TWO_SHEETS", (0.6, 0.9, 0.4), ROTATION, SHIFT, scale
        ),
        clip_box=(1.5, 1.5, 1.5),
    )
    surface = definition.surface_from_values("QUADRIC", values)
    world_from_local = np.eye(4)
    world_from_local[:3, :3] = rotation_matrix((0.0, 1.0, 1.0), 0.4) * 2.0  # scaled, rotated
    world_from_local[:3, 3] = (3.0, 0.0, -1.0)
    scene = core.Scene([core.Instance(surface, world_from_local, "placed")])
    # Rays from far away toward points of the quadric's bounding box.
    rng = np.random.default_rng(7)
    lower, upper = surface.bounds()
    targets_local = rng.uniform(lower, upper, size=(400, 3))
    targets = targets_local @ world_from_local[:3, :3].T + world_from_local[:3, 3]
    origins = targets + 40.0 * rng.normal(size=(400, 3))
    hits = scene.intersect(core.Rays(origins, targets - origins))
    assert hits.hit.mean() > 0.2 and (hits.instance[hits.hit] == 0).all()

    local_from_world = np.linalg.inv(world_from_local)
    points = hits.point[hits.hit] @ local_from_world[:3, :3].T + local_from_world[:3, 3]
    general = general_quadric(core, values)
    gradient = general.gradient(points)
    distance = np.abs(general.value(points)) / np.linalg.norm(gradient, axis=1)
    assert distance.max() < 1e-9
    world_gradient = gradient @ local_from_world[:3, :3]  # normals map by the inverse transpose
    expected = np.sign(scale) * world_gradient / np.linalg.norm(world_gradient, axis=1)[:, None]
    np.testing.assert_allclose(hits.normal[hits.hit], expected, atol=1e-9)


@pytest.mark.parametrize(
    "diagonal, constant, named",
    [
        ((1.0, 1.0, -1.0), 0.0, "cone"),
        ((1.0, 1.0, 0.0), -1.0, "cylinder"),
        ((1.0, 1.0, 1.0), 1.0, "imaginary ellipsoid"),
        ((0.0, 0.0, 0.0), 1.0, "plane"),
    ],
)
def test_degenerate_coefficients_are_refused_naming_what_they_are(
    definition, diagonal, constant, named
):
    values = coefficient_values(np.diag(diagonal), np.zeros(3), constant)
    with pytest.raises(ValueError, match=named):
        definition.surface_from_values("QUADRIC", values)
    with pytest.raises(ValueError, match=named):
        definition.classify_coefficients(values)


def test_a_rotated_float32_cone_is_still_a_cone(definition, core):
    A, b, c = placed_coefficients(core, "HYPERBOLOID_ONE_SHEET", (1.0, 1.0, 1.0), ROTATION, SHIFT)
    c += 1.0  # the hyperboloid's constant −1 removed: the asymptotic cone
    with pytest.raises(ValueError, match="cone"):
        definition.surface_from_values("QUADRIC", coefficient_values(A, b, c))


@pytest.mark.parametrize(
    "name, value",
    [
        ("quadric_linear", (0.0, float("nan"), 0.0)),
        ("quadric_off_diagonal", (float(np.finfo(np.float32).max), 0.0, 0.0)),  # Blender's inf
        ("quadric_constant", float("nan")),
    ],
)
def test_non_finite_coefficients_are_refused_by_name(definition, name, value):
    values = coefficient_values(np.eye(3), np.zeros(3), -1.0)
    values[name] = value
    with pytest.raises(ValueError, match=f"^{name} must be finite"):
        definition.surface_from_values("QUADRIC", values)


def test_coefficient_quadrics_beyond_float32_meshes_are_refused(definition):
    huge_sphere = coefficient_values(np.eye(3) * 1e-14, np.zeros(3), -1.0)  # radius 1e7
    with pytest.raises(ValueError, match=r"reaches 1e\+07 from the origin"):
        definition.surface_from_values("QUADRIC", huge_sphere)


def test_coefficients_are_not_checked_as_lengths(definition):
    """Coefficients scale F, not the surface: 1e7·(x² + y² + z² − 1) is the unit sphere."""
    values = coefficient_values(np.eye(3) * 1e7, np.zeros(3), -1e7)
    values["semi_axes"] = (2e6, 1.0, 1.0)  # unused by the coefficient kind
    assert definition.surface_from_values("QUADRIC", values).surface.kind == "ELLIPSOID"


def test_shown_parameters_follow_the_quadric_kind(definition):
    assert definition.shown_parameters("QUADRIC", "ELLIPSOID") == ["quadric_kind", "semi_axes"]
    assert definition.shown_parameters("QUADRIC", "HYPERBOLIC_PARABOLOID") == [
        "quadric_kind",
        "semi_axes",
        "clip_box",
    ]
    assert definition.shown_parameters("QUADRIC", "COEFFICIENTS") == [
        "quadric_kind",
        "quadric_diagonal",
        "quadric_off_diagonal",
        "quadric_linear",
        "quadric_constant",
        "clip_box",
    ]
    assert definition.shown_parameters("CONE") == [
        "radius1",
        "radius2",
        "depth",
        "caps",
        "sweep_angle",
        "height_range",
    ]


@pytest.mark.parametrize(
    "kind, semi_axes",
    [
        ("HYPERBOLOID_ONE_SHEET", (0.5, 0.8, 1.0)),
        ("HYPERBOLOID_TWO_SHEETS", (0.9, 0.6, 0.4)),
        ("ELLIPTIC_PARABOLOID", (0.7, 1.0, 1.0)),
    ],
)
def test_clip_box_x_is_the_longer_transverse_semi_axis_whatever_the_sign(
    definition, core, kind, semi_axes
):
    """F and −F clip the same region: X along the longer transverse semi-axis, Z the axis."""
    box = (1.6, 0.5, 1.2)
    A, b, c = placed_coefficients(core, kind, semi_axes, ROTATION, SHIFT)
    bounds = []
    for sign in (1.0, -1.0):
        instance = definition.surface_from_values(
            "QUADRIC", coefficient_values(sign * A, sign * b, sign * c, clip_box=box)
        )
        semi = instance.surface.semi_axes
        assert instance.surface.kind == kind and semi[0] >= semi[1]
        np.testing.assert_allclose(sorted(semi[:2]), sorted(semi_axes[:2]), rtol=1e-5)
        bounds.append(np.concatenate(instance.bounds()))
    np.testing.assert_allclose(bounds[0], bounds[1], atol=1e-6)
    # The same region as the canonical kind with a ≥ b moved by the known map (axis = local z).
    swap = semi_axes[0] < semi_axes[1]
    rotation = ROTATION @ (
        np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]) if swap else np.eye(3)
    )
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = rotation, SHIFT
    ordered = (semi_axes[1], semi_axes[0], semi_axes[2]) if swap else semi_axes
    expected = core.Instance(core.Quadric.from_kind(kind, ordered, box), matrix).bounds()
    np.testing.assert_allclose(bounds[0], np.concatenate(expected), atol=1e-5)


def test_saddle_is_oriented_by_the_coefficients_sign(definition, core):
    """A hyperbolic paraboloid has no solid side: its normals are +∇F/|∇F| of the coefficients,
    so negating them all flips the mesh normals (for the other kinds nothing changes)."""
    A, b, c = placed_coefficients(core, "HYPERBOLIC_PARABOLOID", (1.0, 0.8, 0.5), ROTATION, SHIFT)
    for sign in (1.0, -1.0):
        values = coefficient_values(sign * A, sign * b, sign * c)
        mesh = definition.build_preview("QUADRIC", values, 1e-2).mesh
        general = general_quadric(core, values)
        corners = mesh.vertices[mesh.corner_verts]
        gradient = general.gradient(corners)
        along = np.einsum("ij,ij->i", mesh.corner_normals, gradient)
        cosine = along / np.linalg.norm(gradient, axis=1)
        assert cosine.min() > 1.0 - 1e-9


def test_other_kinds_keep_the_solid_side_whatever_the_sign(definition, core):
    A, b, c = placed_coefficients(core, "ELLIPSOID", (1.0, 2.0, 0.5), ROTATION, SHIFT)
    for sign in (1.0, -1.0):
        mesh = definition.build_preview(
            "QUADRIC", coefficient_values(sign * A, sign * b, sign * c), 1e-2
        ).mesh
        outward = mesh.vertices[mesh.corner_verts] - np.asarray(SHIFT)
        assert (np.einsum("ij,ij->i", mesh.corner_normals, outward) > 0).all()


# -- Parametric families --------------------------------------------------------------------------

VASE = (0.0, 0.0, 0.5, 0.0, 0.6, 0.4, 0.35, 1.1, 0.3, 1.5, 0.45, 1.8, 0.5, 1.9, 0.55, 2.0)


def profile_values(count=6, profile=VASE, **changes):
    flat = list(profile)
    for index, value in changes.items():  # p3_rho=..., p2_z=...
        number, component = index[1:].split("_")
        flat[2 * (int(number) - 1) + (component == "z")] = value
    return dict(profile_points=count, profile=tuple(flat))


@pytest.mark.parametrize(
    "family, values, expected",
    [
        ("PARAMETRIC_SPHERE", dict(radius=2.0), "ParametricSphere(radius=2.0)"),
        (
            "PARAMETRIC_TORUS",
            dict(major_radius=1.0, minor_radius=0.25),
            "ParametricTorus(major_radius=1.0, minor_radius=0.25)",
        ),
        ("MOBIUS", dict(radius=1.0, half_width=0.4), "Mobius(radius=1.0, half_width=0.4)"),
        ("KLEIN_BOTTLE", dict(radius=2.0), "KleinBottle(radius=2.0)"),
        ("TEAPOT", dict(height=2.0), "BezierPatches(<32 patches>)"),
    ],
)
def test_surface_from_values_builds_the_core_parametric_surface(
    definition, family, values, expected
):
    assert repr(definition.surface_from_values(family, values)) == expected


def test_revolution_uses_the_first_profile_points_only(definition, core):
    surface = definition.surface_from_values("REVOLUTION", profile_values(4))
    assert isinstance(surface, core.Revolution)
    np.testing.assert_array_equal(surface.profile, np.reshape(VASE[:8], (4, 2)))
    assert surface.domain[1] == (0.0, 3.0)
    # Unused points may hold anything, even values that would be refused.
    surface = definition.surface_from_values(
        "REVOLUTION", profile_values(2, p3_rho=-1.0, p8_z=float("nan"))
    )
    np.testing.assert_array_equal(surface.profile, [[0.0, 0.0], [0.5, 0.0]])


@pytest.mark.parametrize(
    "values, named",
    [
        (profile_values(1), "profile_points must be between 2 and 8, got 1"),
        (profile_values(9), "profile_points must be between 2 and 8, got 9"),
        (profile_values(6, p3_rho=-0.1), r"profile point 3: the radius \(ρ\) must not be negative"),
        (profile_values(6, p2_z=float("nan")), "profile point 2 must be finite"),
        (profile_values(6, p6_z=2e6), "profile point 6 must be at most 1e\\+06"),
        (profile_values(6, p4_rho=0.6, p4_z=0.4), "profile points 3 and 4 are the same point"),
    ],
)
def test_bad_profiles_are_refused_naming_the_point(definition, values, named):
    with pytest.raises(ValueError, match=named):
        definition.surface_from_values("REVOLUTION", values)


@pytest.mark.parametrize(
    "family, values, named",
    [
        ("PARAMETRIC_SPHERE", dict(radius=0.0), "radius"),
        ("PARAMETRIC_SPHERE", dict(radius=3.4e38), "radius must be at most"),
        ("PARAMETRIC_TORUS", dict(major_radius=1.0, minor_radius=0.0), "minor_radius"),
        ("MOBIUS", dict(radius=1.0, half_width=1.0), "half_width must be less than radius"),
        ("MOBIUS", dict(radius=1.0, half_width=-0.2), "half_width"),
        ("KLEIN_BOTTLE", dict(radius=1.0), "radius must exceed 1.25"),
        ("TEAPOT", dict(height=0.0), "height must be positive"),
        ("TEAPOT", dict(height=float("nan")), "height must be positive"),
        ("TEAPOT", dict(height=2e6), "height must be at most"),
    ],
)
def test_bad_parametric_values_are_refused_by_name(definition, family, values, named):
    with pytest.raises(ValueError, match=named):
        definition.surface_from_values(family, values)


def test_teapot_height_scales_newells_control_points(definition):
    from importlib import import_module

    module = import_module(definition.__name__.rsplit(".", 2)[0] + ".core.parametric.teapot")
    newell = module.teapot_control_points()
    assert np.ptp(newell[..., 2]) == definition.TEAPOT_HEIGHT
    surface = definition.surface_from_values("TEAPOT", dict(height=1.0))
    np.testing.assert_allclose(surface.control_points, newell / 3.15, rtol=1e-15)
    lower, upper = surface.bounds()
    assert (lower[2], upper[2]) == pytest.approx((0.0, 1.0))


@pytest.mark.parametrize(
    "family, values, size",
    [
        ("PARAMETRIC_SPHERE", dict(radius=2.0), 2.0),
        ("PARAMETRIC_TORUS", dict(major_radius=1.0, minor_radius=0.25), 1.25),
        ("MOBIUS", dict(radius=1.0, half_width=0.4), 1.4),
        ("KLEIN_BOTTLE", dict(radius=2.0), 3.25),
        ("TEAPOT", dict(height=3.15), 3.2625),  # spout tip x = 3.525 to handle x = −3
    ],
)
def test_parametric_size_is_the_largest_half_extent(definition, family, values, size):
    assert definition.surface_size(definition.surface_from_values(family, values)) == (
        pytest.approx(size)
    )


def test_parametric_defaults_are_valid_and_the_family_own(definition):
    """Every family's defaults build; the Klein bottle's radius and the slow families'
    tolerances are their own."""
    for family in definition.FAMILIES.values():
        values = {name: family.default(name) for name in family.parameters}
        definition.surface_from_values(family.identifier, values)
        assert definition.MIN_TOLERANCE <= family.default("tolerance") <= (definition.MAX_TOLERANCE)
    klein = definition.FAMILIES["KLEIN_BOTTLE"]
    assert (klein.default("radius"), definition.DEFAULTS["radius"]) == (2.0, 1.0)
    assert definition.FAMILIES["SPHERE"].default("tolerance") == definition.DEFAULT_TOLERANCE
    assert definition.FAMILIES["TEAPOT"].default("tolerance") > definition.DEFAULT_TOLERANCE


@pytest.mark.parametrize(
    "family, values",
    [
        ("PARAMETRIC_TORUS", dict(major_radius=2.0, minor_radius=0.5)),
        ("MOBIUS", dict(radius=1.0, half_width=0.4)),
        ("REVOLUTION", profile_values(6)),
    ],
)
def test_parametric_preview_stays_within_the_tolerance(definition, family, values):
    built = definition.build_preview(family, values, 5e-3)
    size = definition.surface_size(built.surface)
    assert built.absolute_tolerance == pytest.approx(5e-3 * size)
    assert 0.0 < built.mesh.max_deviation <= built.absolute_tolerance


def test_same_relative_tolerance_gives_the_same_parametric_mesh_at_any_scale(definition):
    small = definition.build_preview("MOBIUS", dict(radius=0.01, half_width=0.004), 5e-3).mesh
    large = definition.build_preview("MOBIUS", dict(radius=100.0, half_width=40.0), 5e-3).mesh
    assert small.face_count == large.face_count
    np.testing.assert_allclose(large.vertices, 1e4 * small.vertices, rtol=1e-9, atol=1e-9)


def test_teapot_preview_uses_its_angle_tolerance(definition, monkeypatch):
    calls = []
    real = definition.tessellate
    monkeypatch.setattr(
        definition,
        "tessellate",
        lambda surface, tolerance, **options: (
            calls.append(options) or real(surface, tolerance, **options)
        ),
    )
    definition.build_preview("TEAPOT", dict(height=2.0), 2e-2)
    definition.build_preview("MOBIUS", dict(radius=1.0, half_width=0.4), 2e-2)
    assert calls == [dict(angle_tolerance=definition.ANGLE_TOLERANCES["TEAPOT"]), {}]


def test_shown_parameters_of_the_parametric_families(definition):
    assert definition.shown_parameters("REVOLUTION") == ["profile_points", "profile"]
    assert definition.shown_parameters("MOBIUS") == ["radius", "half_width"]
    assert definition.shown_parameters("TEAPOT") == ["height"]


def test_profile_on_the_axis_is_refused(definition):
    """Issue 10: every ρ = 0 revolves into a line (NaN normals); refused, not a traceback."""
    for count in (2, 3):
        values = dict(
            profile_points=count, profile=tuple(v for k in range(8) for v in (0.0, float(k)))
        )
        with pytest.raises(ValueError, match="every point lies on the Z axis"):
            definition.build_preview("REVOLUTION", values, 1e-3)


def test_a_mesh_with_nan_normals_is_refused_before_anything_is_written(definition, monkeypatch):
    """The last line of defence: a degenerate surface the checks do not name is a ValueError."""
    real = definition.tessellate

    def broken(surface, tolerance, **options):
        mesh = real(surface, tolerance, **options)
        mesh.corner_normals[3] = np.nan
        return mesh

    monkeypatch.setattr(definition, "tessellate", broken)
    with pytest.raises(
        ValueError, match="Sphere is degenerate: its mesh has undefined normals at 1 of"
    ):
        definition.build_preview("SPHERE", dict(radius=1.0), 1e-2)
