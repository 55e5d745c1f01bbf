"""addon/operators/add.py: the Add operators, end to end in headless Blender.

The parametric families (``PARAMETRIC_CASES``, at the end of the case lists) are checked against
``surface.point`` / ``surface.normal`` at each corner's (u, v) instead of an implicit F; see
the section "Parametric surfaces" below.

Every check compares Blender's data with the core's analytic surface built independently from the
same values (``addon_module.core``, the copy shipped in the zip): vertices on the surface, corner
normals equal to the normalized gradient, Blender's own primitive made with the same values lying
on the same surface, and refusal of bad values with the file unchanged.

Coefficient quadrics (``quadric_kind='COEFFICIENTS'``) are generated here from a canonical kind
moved by a rigid map and multiplied by a non-zero factor k: F(x) = k·F_kind(Rᵀ(x − t)). They are
checked against that general F (with the coefficients rounded to float32, as Blender stores them),
not against the add-on's classification. Orientation convention: the mesh keeps the *canonical*
orientation (∇F_kind outward, F_kind < 0 on the solid side), so its normals are
sign(k)·∇F/|∇F| at every corner; the hyperbolic paraboloid has no solid side and follows the
coefficients' own sign instead: +∇F/|∇F| whatever k.
"""

import math

import numpy as np
import pytest

from harness.geometry import angles_rad

FLOAT32_EPS = float(np.finfo(np.float32).eps)

#: Largest corner-normal error accepted, in radians. Blender 4.5+ stores float custom normals, so
#: only float32 rounding of normals and positions remains. 4.2–4.4 store int16 angles per corner
#: (``normals_split_custom_set``); measured on 4.2.23 over all cases and tolerances 1e-2..1e-4:
#: up to 0.029° (5.1e-4 rad).
FLOAT_NORMAL_BOUND = 1e-6
INT16_NORMAL_BOUND = math.radians(0.05)

#: 4.2's int16 normals are encoded in each vertex's own fan space, so at a vertex whose corners
#: carry normals far apart (the fan at a parametric pole, where each face gets its own limit
#: normal) they lose more: measured 4.6e-3 rad (0.27°) at a revolution capsule's poles.
INT16_FAN_NORMAL_BOUND = math.radians(0.5)
#: A vertex is such a fan when two of its corners' exact normals differ by more than this.
FAN_SPREAD = math.radians(1.0)


def fan_corners(corner_verts, corner_normals):
    """(L,) bool: corners whose vertex has corners with exact normals over FAN_SPREAD apart."""
    reference = np.zeros((corner_verts.max() + 1, 3))
    reference[corner_verts] = corner_normals  # one corner's normal per vertex
    spread = angles_rad(corner_normals, reference[corner_verts])
    worst = np.zeros(corner_verts.max() + 1)
    np.maximum.at(worst, corner_verts, spread)
    return worst[corner_verts] > FAN_SPREAD


def normal_bound(blender_version):
    return FLOAT_NORMAL_BOUND if blender_version >= (4, 5, 0) else INT16_NORMAL_BOUND


# (case id, operator name, operator arguments, family, core constructor name and arguments)
CASES = [
    ("sphere", "analytic_sphere_add", dict(radius=1.5), "SPHERE", ("Sphere", dict(radius=1.5))),
    ("plane", "analytic_plane_add", dict(size=3.0), "PLANE", ("Plane", dict(size=3.0))),
    (
        "cylinder",
        "analytic_cylinder_add",
        dict(radius=0.7, depth=2.5),
        "CYLINDER",
        ("Cylinder", dict(radius=0.7, depth=2.5, caps=True)),
    ),
    (
        "open-cylinder",
        "analytic_cylinder_add",
        dict(radius=1.0, depth=1.0, caps=False),
        "CYLINDER",
        ("Cylinder", dict(radius=1.0, depth=1.0, caps=False)),
    ),
    (
        "cone",
        "analytic_cone_add",
        dict(radius1=1.2, radius2=0.0, depth=2.0),
        "CONE",
        ("Cone", dict(radius1=1.2, radius2=0.0, depth=2.0, caps=True)),
    ),
    (
        "frustum",
        "analytic_cone_add",
        dict(radius1=0.5, radius2=1.0, depth=1.0),
        "CONE",
        ("Cone", dict(radius1=0.5, radius2=1.0, depth=1.0, caps=True)),
    ),
    (
        "torus",
        "analytic_torus_add",
        dict(major_radius=1.0, minor_radius=0.3),
        "TORUS",
        ("Torus", dict(major_radius=1.0, minor_radius=0.3)),
    ),
] + [
    (
        f"quadric-{kind.lower()}",
        "analytic_quadric_add",
        dict(quadric_kind=kind, semi_axes=axes, clip_box=box),
        "QUADRIC",
        ("from_kind", dict(kind=kind, semi_axes=axes, clip_box=box)),
    )
    for kind, axes, box in [
        ("ELLIPSOID", (1.0, 2.0, 0.5), (2.0, 2.0, 2.0)),
        ("HYPERBOLOID_ONE_SHEET", (0.5, 0.8, 1.0), (2.0, 2.0, 1.5)),
        ("HYPERBOLOID_TWO_SHEETS", (1.0, 1.0, 0.5), (2.0, 2.0, 1.5)),
        ("ELLIPTIC_PARABOLOID", (1.0, 1.0, 1.0), (1.5, 1.5, 2.0)),
        ("HYPERBOLIC_PARABOLOID", (1.0, 1.0, 1.0), (1.0, 1.0, 1.0)),
    ]
]


def rotation_matrix(axis, angle):
    """Rotation by ``angle`` about ``axis`` (Rodrigues)."""
    axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    cross = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * cross + (1.0 - np.cos(angle)) * cross @ cross


def canonical_coefficients(kind, semi_axes):
    """(A, b, c) of the canonical kinds, written out from their formulas (not from the core)."""
    a, b, c = 1.0 / np.asarray(semi_axes, dtype=np.float64) ** 2
    linear_z = 1.0 / semi_axes[2]
    return {
        "ELLIPSOID": (np.diag([a, b, c]), np.zeros(3), -1.0),
        "HYPERBOLOID_ONE_SHEET": (np.diag([a, b, -c]), np.zeros(3), -1.0),
        "HYPERBOLOID_TWO_SHEETS": (np.diag([a, b, -c]), np.zeros(3), 1.0),
        "ELLIPTIC_PARABOLOID": (np.diag([a, b, 0.0]), np.array([0.0, 0.0, -linear_z]), 0.0),
        "HYPERBOLIC_PARABOLOID": (np.diag([-a, b, 0.0]), np.array([0.0, 0.0, linear_z]), 0.0),
    }[kind]


def placed_coefficients(kind, semi_axes, rotation, shift, factor):
    """(A, b, c) of factor · F_kind(Rᵀ(x − t))."""
    A, b, c = canonical_coefficients(kind, semi_axes)
    shift = np.asarray(shift, dtype=np.float64)
    A_placed = rotation @ A @ rotation.T
    b_rotated = rotation @ b
    return (
        factor * A_placed,
        factor * (b_rotated - 2.0 * A_placed @ shift),
        factor * (shift @ A_placed @ shift - b_rotated @ shift + c),
    )


def coefficient_arguments(A, b, c):
    """Operator arguments of the coefficients (A symmetric)."""
    return dict(
        quadric_kind="COEFFICIENTS",
        quadric_diagonal=tuple(np.diag(A)),
        quadric_off_diagonal=(A[0, 1], A[0, 2], A[1, 2]),
        quadric_linear=tuple(b),
        quadric_constant=float(c),
    )


ROTATIONS = (rotation_matrix((1.0, 2.0, 3.0), 0.7), rotation_matrix((-2.0, 0.5, 1.0), 2.2))

# (kind, semi-axes, clip box, rotation, shift t, factor k). The clip boxes have X = Y so that they
# do not depend on which of the two transverse principal axes the classification calls x.
COEFFICIENT_CASES = [
    ("HYPERBOLOID_ONE_SHEET", (0.5, 0.8, 1.0), (1.5, 1.5, 1.5), 0, (0.5, -1.0, 2.0), 1.0),
    ("HYPERBOLOID_TWO_SHEETS", (0.6, 0.9, 0.4), (1.5, 1.5, 1.2), 1, (-1.0, 0.5, 0.3), -0.5),
    ("ELLIPTIC_PARABOLOID", (1.0, 0.7, 1.0), (1.2, 1.2, 1.5), 0, (1.0, 2.0, -0.5), 2.0),
    ("HYPERBOLIC_PARABOLOID", (1.0, 0.8, 0.5), (1.0, 1.0, 1.0), 1, (0.5, -1.0, 2.0), -1.0),
    ("ELLIPSOID", (1.0, 2.0, 0.5), (2.0, 2.0, 2.0), 0, (-0.5, 1.5, 1.0), 3.0),
]
CASES += [
    (
        f"coefficients-{kind.lower()}{'-negated' if factor < 0 else ''}",
        "analytic_quadric_add",
        dict(
            **coefficient_arguments(
                *placed_coefficients(kind, axes, ROTATIONS[rotation], shift, factor)
            ),
            clip_box=box,
        ),
        "QUADRIC",
        (
            "coefficients",
            dict(
                kind=kind,
                semi_axes=axes,
                clip_box=box,
                rotation=ROTATIONS[rotation],
                shift=shift,
                factor=factor,
            ),
        ),
    )
    for kind, axes, box, rotation, shift, factor in COEFFICIENT_CASES
]
CASE_IDS = [case[0] for case in CASES]

VASE = (0.0, 0.0, 0.5, 0.0, 0.6, 0.4, 0.35, 1.1, 0.3, 1.5, 0.45, 1.8, 0.5, 1.9, 0.55, 2.0)

# Parametric families: (case id, operator name, operator arguments, family, core constructor).
# The tolerances keep the slow surfaces (teapot, Klein bottle) to about a second per Add.
PARAMETRIC_CASES = [
    (
        "parametric-sphere",
        "analytic_parametric_sphere_add",
        dict(radius=1.5),
        "PARAMETRIC_SPHERE",
        ("ParametricSphere", dict(radius=1.5)),
    ),
    (
        "parametric-torus",
        "analytic_parametric_torus_add",
        dict(major_radius=1.0, minor_radius=0.3),
        "PARAMETRIC_TORUS",
        ("ParametricTorus", dict(major_radius=1.0, minor_radius=0.3)),
    ),
    (
        "revolution-vase",
        "analytic_revolution_add",
        dict(profile_points=6, profile=VASE),
        "REVOLUTION",
        ("Revolution", dict(profile=np.reshape(VASE[:12], (6, 2)))),
    ),
    (
        "revolution-capsule",
        "analytic_revolution_add",
        dict(profile_points=4, profile=(0.0, -1.0, 0.8, -0.5, 0.8, 0.5, 0.0, 1.0) + VASE[8:]),
        "REVOLUTION",
        ("Revolution", dict(profile=[[0.0, -1.0], [0.8, -0.5], [0.8, 0.5], [0.0, 1.0]])),
    ),
    (
        "teapot",
        "analytic_teapot_add",
        dict(height=1.5, tolerance=5e-3),
        "TEAPOT",
        ("teapot", dict(height=1.5)),
    ),
    (
        "mobius",
        "analytic_mobius_add",
        dict(radius=1.2, half_width=0.5),
        "MOBIUS",
        ("Mobius", dict(radius=1.2, half_width=0.5)),
    ),
    (
        "klein-bottle",
        "analytic_klein_bottle_add",
        dict(radius=2.5, tolerance=5e-3),
        "KLEIN_BOTTLE",
        ("KleinBottle", dict(radius=2.5)),
    ),
]
PARAMETRIC_IDS = [case[0] for case in PARAMETRIC_CASES]
ALL_CASES = CASES + PARAMETRIC_CASES
ALL_IDS = CASE_IDS + PARAMETRIC_IDS


class PlacedQuadric:
    """The general F of a coefficient case, as stored (float32), with the placed bounds.

    ``value`` and ``gradient`` are those of F = xᵀAx + b·x + c from the float32-rounded
    coefficients; ``bounds`` are the axis-aligned bounds of the canonical clipped quadric moved by
    the case's rigid map; ``orientation`` is the sign of ∇F·n on the mesh: sign(k), or +1 for
    the hyperbolic paraboloid.
    """

    def __init__(self, core, kind, semi_axes, clip_box, rotation, shift, factor):
        A, b, c = placed_coefficients(kind, semi_axes, rotation, shift, factor)
        stored = lambda v: np.asarray(v, dtype=np.float32).astype(np.float64)  # noqa: E731
        xx, yy, zz = stored(np.diag(A))
        xy, xz, yz = stored([A[0, 1], A[0, 2], A[1, 2]])
        self.general = core.Quadric(
            np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]), stored(b), float(stored(c))
        )
        local_from_canonical = np.eye(4)
        local_from_canonical[:3, :3], local_from_canonical[:3, 3] = rotation, shift
        canonical = core.Quadric.from_kind(
            kind, semi_axes, None if kind == "ELLIPSOID" else clip_box
        )
        self.placed = core.Instance(canonical, local_from_canonical)
        self.orientation = 1.0 if kind == "HYPERBOLIC_PARABOLOID" else float(np.sign(factor))

    def value(self, points):
        return self.general.value(points)

    def gradient(self, points):
        return self.general.gradient(points)

    def bounds(self):
        return self.placed.bounds()


def core_surface(core, constructor):
    name, arguments = constructor
    if name == "teapot":
        # Newell's control points (the core's copy), scaled to the height: 3.15 tall as given.
        control = core.BezierPatches.teapot().control_points
        return core.BezierPatches(control * (arguments["height"] / 3.15))
    if name == "coefficients":
        return PlacedQuadric(core, **arguments)
    if name == "from_kind":
        arguments = dict(arguments)
        return core.Quadric.from_kind(arguments.pop("kind"), **arguments)
    return getattr(core, name)(**arguments)


def unit_rows(vectors):
    return vectors / np.linalg.norm(vectors, axis=1, keepdims=True)


def mesh_arrays(mesh):
    """Vertices (float32 as stored), face sizes, corner vertices and corner normals of a mesh."""
    vertices = np.zeros(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", vertices)
    face_sizes = np.zeros(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", face_sizes)
    corner_verts = np.zeros(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", corner_verts)
    normals = np.zeros(len(mesh.loops) * 3, dtype=np.float32)
    mesh.corner_normals.foreach_get("vector", normals)
    return (
        vertices.reshape(-1, 3).astype(np.float64),
        face_sizes,
        corner_verts,
        normals.reshape(-1, 3).astype(np.float64),
    )


def surface_distance(surface, points):
    """First-order distance |F| / |∇F| of points to an implicit surface (0 where F is 0)."""
    value = np.abs(surface.value(points))
    slope = np.linalg.norm(surface.gradient(points), axis=1)
    return np.divide(value, slope, out=np.zeros_like(value), where=value > 0)


def project_to_surface(surface, points, steps=6):
    """Newton steps along the gradient onto F = 0."""
    for _ in range(steps):
        gradient = surface.gradient(points)
        points = (
            points
            - (surface.value(points) / np.einsum("ij,ij->i", gradient, gradient))[:, None]
            * gradient
        )
    return points


def analytic_corner_normals(surface, family, values, vertices, face_sizes, corner_verts):
    """The exact normal of every corner, from the core's gradient (not from its tessellation).

    * Cap faces of cylinders and cones (flat at z = ±depth/2) take (0, 0, ±1).
    * At a cone apex the gradient vanishes; the smooth normal there is the one of the face's own
      generator, i.e. the normalized gradient at a surface point inside the face.
    * Everywhere else: the normalized gradient at the corner's vertex.
    """
    face_of_corner = np.repeat(np.arange(len(face_sizes)), face_sizes)
    points = vertices[corner_verts]
    gradient = surface.gradient(points)
    length = np.linalg.norm(gradient, axis=1)
    normals = gradient / np.where(length > 0, length, 1.0)[:, None]

    if family in ("CYLINDER", "CONE") and values.get("caps", True):
        half_depth = 0.5 * values["depth"]
        z = points[:, 2]
        z_min = np.full(len(face_sizes), np.inf)
        z_max = np.full(len(face_sizes), -np.inf)
        np.minimum.at(z_min, face_of_corner, z)
        np.maximum.at(z_max, face_of_corner, z)
        flat = (z_max - z_min < 1e-6) & (np.abs(np.abs(z_max) - half_depth) < 1e-6)
        cap_corner = flat[face_of_corner]
        normals[cap_corner] = 0.0
        normals[cap_corner, 2] = np.sign(z[cap_corner])
    else:
        cap_corner = np.zeros(len(points), dtype=bool)

    singular = (length < 1e-9) & ~cap_corner
    if singular.any():
        face_centroids = np.zeros((len(face_sizes), 3))
        np.add.at(face_centroids, face_of_corner, points)
        face_centroids /= face_sizes[:, None]
        inside = 0.5 * (points[singular] + face_centroids[face_of_corner[singular]])
        normals[singular] = unit_rows(surface.gradient(project_to_surface(surface, inside)))
    return normals


@pytest.fixture
def core(addon_module):
    return addon_module.core


def add(bpy, operator_name, **arguments):
    result = getattr(bpy.ops.mesh, operator_name)(**arguments)
    assert result == {"FINISHED"}
    return bpy.context.object


def evaluated_mesh(bpy, obj):
    return obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data


@pytest.mark.parametrize("case", ALL_CASES, ids=ALL_IDS)
def test_object_carries_its_definition(bpy_module, case):
    _, operator_name, arguments, family, _ = case
    arguments = {name: value for name, value in arguments.items() if name != "tolerance"}
    obj = add(bpy_module, operator_name, tolerance=2e-3, **arguments)
    props = obj.analytic_surface
    assert obj.type == "MESH" and obj.select_get() and bpy_module.context.object == obj
    assert (props.is_analytic, props.family, props.status) == (True, family, "")
    assert props.tolerance == pytest.approx(2e-3)
    for name, value in arguments.items():
        stored = getattr(props, name)
        if isinstance(value, tuple):
            assert tuple(stored) == pytest.approx(value), name
        else:
            assert stored == pytest.approx(value) if isinstance(value, float) else stored == value
    assert props.face_count == len(obj.data.polygons) > 0


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_vertices_lie_on_the_surface(bpy_module, core, case):
    _, operator_name, arguments, _, constructor = case
    surface = core_surface(core, constructor)
    vertices = mesh_arrays(evaluated_mesh(bpy_module, add(bpy_module, operator_name, **arguments)))[
        0
    ]
    size = float(np.max(np.abs(np.concatenate(surface.bounds()))))
    # Positions are float32: a few units in the last place of the largest coordinate.
    assert surface_distance(surface, vertices).max() < 8 * FLOAT32_EPS * size


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_corner_normals_are_the_analytic_normals(bpy_module, core, blender_version, case):
    _, operator_name, arguments, family, constructor = case
    surface = core_surface(core, constructor)
    obj = add(bpy_module, operator_name, **arguments)
    vertices, face_sizes, corner_verts, normals = mesh_arrays(evaluated_mesh(bpy_module, obj))
    expected = analytic_corner_normals(
        surface, family, arguments, vertices, face_sizes, corner_verts
    )
    # Coefficient quadrics keep the canonical orientation: sign(k)·∇F/|∇F| (module docstring).
    orientation = getattr(surface, "orientation", 1.0)
    error = angles_rad(normals, orientation * expected)
    assert error.max() < normal_bound(blender_version)
    assert all(polygon.use_smooth for polygon in obj.data.polygons)
    if orientation != 1.0 or arguments.get("quadric_kind") == "COEFFICIENTS":
        # The same side at every corner, across sheets and clip-box cuts alike.
        signs = np.sign(np.einsum("ij,ij->i", normals, expected))
        assert (signs == orientation).all()


@pytest.mark.parametrize("case", ALL_CASES, ids=ALL_IDS)
def test_measured_deviation_is_within_the_tolerance(bpy_module, core, case):
    """The panel's deviation is at most tolerance × size (largest half-extent of the bounds)."""
    _, operator_name, arguments, family, constructor = case
    lower, upper = core_surface(core, constructor).bounds()
    size = 0.5 * float(np.max(np.asarray(upper) - np.asarray(lower)))
    arguments = {name: value for name, value in arguments.items() if name != "tolerance"}
    props = add(bpy_module, operator_name, tolerance=5e-3, **arguments).analytic_surface
    assert 0.0 <= props.max_deviation <= 5e-3 * size
    if family != "PLANE":
        assert props.max_deviation > 0.0  # measured, not a placeholder


@pytest.mark.parametrize("case", ALL_CASES, ids=ALL_IDS)
def test_uv_map_is_written(bpy_module, case):
    _, operator_name, arguments, _, _ = case
    mesh = add(bpy_module, operator_name, **arguments).data
    assert mesh.uv_layers.active is not None and mesh.uv_layers.active.name == "UVMap"
    uvs = np.zeros(len(mesh.loops) * 2)
    mesh.uv_layers.active.data.foreach_get("uv", uvs)
    assert np.isfinite(uvs).all() and np.ptp(uvs) > 0


def test_smaller_tolerance_gives_more_faces(bpy_module):
    coarse = add(bpy_module, "analytic_torus_add", tolerance=1e-2).analytic_surface
    fine = add(bpy_module, "analytic_torus_add", tolerance=1e-4).analytic_surface
    assert fine.face_count > 4 * coarse.face_count
    assert fine.max_deviation < coarse.max_deviation


# -- Same values, same shape as Blender's own primitives ------------------------------------------

BLENDER_PRIMITIVES = [
    ("primitive_uv_sphere_add", dict(radius=1.7), ("Sphere", dict(radius=1.7))),
    ("primitive_plane_add", dict(size=3.0), ("Plane", dict(size=3.0))),
    (
        "primitive_cylinder_add",
        dict(radius=0.8, depth=2.4),
        ("Cylinder", dict(radius=0.8, depth=2.4)),
    ),
    (
        "primitive_cone_add",
        dict(radius1=1.1, radius2=0.3, depth=1.6),
        ("Cone", dict(radius1=1.1, radius2=0.3, depth=1.6)),
    ),
    ("primitive_cone_add", dict(), ("Cone", dict())),  # both defaults
    (
        "primitive_torus_add",
        dict(major_radius=1.2, minor_radius=0.4),
        ("Torus", dict(major_radius=1.2, minor_radius=0.4)),
    ),
    ("primitive_torus_add", dict(), ("Torus", dict())),  # both defaults
]


@pytest.mark.parametrize(
    "primitive", BLENDER_PRIMITIVES, ids=[f"{p[0]}-{i}" for i, p in enumerate(BLENDER_PRIMITIVES)]
)
def test_blender_primitive_lies_on_the_same_surface(bpy_module, core, primitive):
    operator_name, arguments, constructor = primitive
    getattr(bpy_module.ops.mesh, operator_name)(**arguments)
    vertices = mesh_arrays(bpy_module.context.object.data)[0]
    surface = core_surface(core, constructor)
    size = float(np.max(np.abs(np.concatenate(surface.bounds()))))
    assert surface_distance(surface, vertices).max() < 1e-5 * size


@pytest.mark.parametrize(
    "ours, theirs",
    [
        (("analytic_sphere_add", dict()), ("primitive_uv_sphere_add", dict())),
        (("analytic_plane_add", dict()), ("primitive_plane_add", dict())),
        (("analytic_cylinder_add", dict()), ("primitive_cylinder_add", dict())),
        (("analytic_cone_add", dict()), ("primitive_cone_add", dict())),
        (("analytic_torus_add", dict()), ("primitive_torus_add", dict())),
    ],
    ids=["sphere", "plane", "cylinder", "cone", "torus"],
)
def test_defaults_give_the_bounding_box_of_blenders_primitive(bpy_module, ours, theirs):
    """Called with no arguments, ours and Blender's fill the same box, up to where either
    tessellation happens to place its vertices (Blender's 32 segments are the coarser)."""

    def box(obj):
        corners = np.array([tuple(corner) for corner in obj.bound_box])
        return corners.min(axis=0), corners.max(axis=0)

    our_lower, our_upper = box(add(bpy_module, ours[0], **ours[1]))
    getattr(bpy_module.ops.mesh, theirs[0])(**theirs[1])
    their_lower, their_upper = box(bpy_module.context.object)
    np.testing.assert_allclose(our_lower, their_lower, atol=2e-2)
    np.testing.assert_allclose(our_upper, their_upper, atol=2e-2)


SHARED_PARAMETERS = [
    ("analytic_sphere_add", "primitive_uv_sphere_add", ["radius"]),
    ("analytic_plane_add", "primitive_plane_add", ["size"]),
    ("analytic_cylinder_add", "primitive_cylinder_add", ["radius", "depth"]),
    ("analytic_cone_add", "primitive_cone_add", ["radius1", "radius2", "depth"]),
    ("analytic_torus_add", "primitive_torus_add", ["major_radius", "minor_radius"]),
]


@pytest.mark.parametrize(
    "ours, theirs, names", SHARED_PARAMETERS, ids=[p[0] for p in SHARED_PARAMETERS]
)
def test_parameter_names_and_defaults_are_blenders(bpy_module, ours, theirs, names):
    our_rna = getattr(bpy_module.ops.mesh, ours).get_rna_type().properties
    their_rna = getattr(bpy_module.ops.mesh, theirs).get_rna_type().properties
    for name in names + ["align", "location", "rotation"]:
        assert name in our_rna, name
        if our_rna[name].type == "FLOAT" and our_rna[name].array_length == 0:
            assert our_rna[name].default == pytest.approx(their_rna[name].default), name
    assert "tolerance" in our_rna


@pytest.mark.parametrize("operator_name", sorted({case[1] for case in ALL_CASES}))
def test_operators_register_undo_and_redo_panel(bpy_module, operator_name):
    operator_class = getattr(bpy_module.types, "MESH_OT_" + operator_name)
    assert {"REGISTER", "UNDO"} <= set(operator_class.bl_options)
    assert getattr(bpy_module.ops.mesh, operator_name).idname() == "MESH_OT_" + operator_name


def test_torus_lies_in_xy_around_z(bpy_module):
    vertices = mesh_arrays(
        add(bpy_module, "analytic_torus_add", major_radius=1.0, minor_radius=0.25).data
    )[0]
    radial = np.linalg.norm(vertices[:, :2], axis=1)
    within = 1e-3 * 1.25  # default relative tolerance × size (major + minor radius)
    assert np.abs(vertices[:, 2]).max() == pytest.approx(0.25, abs=within)
    assert radial.min() == pytest.approx(0.75, abs=within)
    assert radial.max() == pytest.approx(1.25, abs=within)


# -- Placement: location, rotation, align -------------------------------------------------------


def test_location_and_rotation_place_the_object(bpy_module):
    obj = add(
        bpy_module, "analytic_cylinder_add", location=(1.0, -2.0, 3.0), rotation=(0.1, 0.2, 0.3)
    )
    assert tuple(obj.location) == pytest.approx((1.0, -2.0, 3.0))
    assert tuple(obj.rotation_euler) == pytest.approx((0.1, 0.2, 0.3))


def test_default_location_is_the_3d_cursor(bpy_module):
    bpy_module.context.scene.cursor.location = (0.5, 1.5, -1.0)
    assert tuple(add(bpy_module, "analytic_sphere_add").location) == pytest.approx((0.5, 1.5, -1.0))


def test_align_to_3d_cursor(bpy_module):
    bpy_module.context.scene.cursor.rotation_euler = (0.3, 0.2, 0.1)
    obj = add(bpy_module, "analytic_torus_add", align="CURSOR")
    assert tuple(obj.rotation_euler) == pytest.approx((0.3, 0.2, 0.1), abs=1e-6)


def test_align_to_view(bpy_module):
    """align='VIEW' in a 3D viewport takes the view rotation (object_data_add alone would reset
    an explicit align to the user preference)."""
    window = bpy_module.context.window
    area = next(area for area in window.screen.areas if area.type == "VIEW_3D")
    region = next(region for region in area.regions if region.type == "WINDOW")
    view_rotation = area.spaces.active.region_3d.view_matrix.to_3x3().inverted()
    with bpy_module.context.temp_override(window=window, area=area, region=region):
        obj = add(bpy_module, "analytic_sphere_add", align="VIEW")
    rotation = obj.matrix_world.to_3x3()
    np.testing.assert_allclose(np.array(rotation), np.array(view_rotation), atol=1e-6)
    assert np.abs(np.array(rotation) - np.eye(3)).max() > 0.1  # the default view is not the world


def test_align_to_view_without_a_viewport_is_refused(bpy_module):
    with pytest.raises(RuntimeError, match="Align to View needs a 3D Viewport"):
        bpy_module.ops.mesh.analytic_sphere_add(align="VIEW")
    assert (len(bpy_module.data.objects), len(bpy_module.data.meshes)) == (0, 0)


# -- Bad values are refused before anything is created -------------------------------------------

NAN, INF = float("nan"), float("inf")
BAD_VALUES = [
    ("analytic_sphere_add", dict(radius=0.0), "radius"),
    ("analytic_sphere_add", dict(radius=-1.0), "radius"),
    ("analytic_sphere_add", dict(radius=NAN), "radius"),
    ("analytic_sphere_add", dict(radius=INF), "radius"),  # Blender clamps inf to FLT_MAX
    ("analytic_sphere_add", dict(tolerance=0.0), "tolerance"),
    ("analytic_sphere_add", dict(tolerance=NAN), "tolerance"),
    ("analytic_sphere_add", dict(tolerance=0.5), "tolerance"),
    ("analytic_plane_add", dict(size=0.0), "size"),
    ("analytic_plane_add", dict(size=-2.0), "size"),
    ("analytic_cylinder_add", dict(radius=-0.1), "radius"),
    ("analytic_cylinder_add", dict(depth=0.0), "depth"),
    ("analytic_cylinder_add", dict(depth=NAN), "depth"),
    ("analytic_cone_add", dict(radius1=-1.0), "radius1"),
    ("analytic_cone_add", dict(radius2=-1.0), "radius2"),
    ("analytic_cone_add", dict(radius1=0.0, radius2=0.0), "radius1 and radius2"),
    ("analytic_cone_add", dict(depth=-2.0), "depth"),
    ("analytic_torus_add", dict(major_radius=0.0), "major_radius"),
    ("analytic_torus_add", dict(minor_radius=-0.25), "minor_radius"),
    ("analytic_torus_add", dict(minor_radius=NAN), "minor_radius"),
    ("analytic_quadric_add", dict(semi_axes=(1.0, 0.0, 1.0)), "semi_axes"),
    ("analytic_quadric_add", dict(semi_axes=(1.0, 1.0, NAN)), "semi_axes"),
    (
        "analytic_quadric_add",
        dict(quadric_kind="ELLIPTIC_PARABOLOID", clip_box=(1.0, -1.0, 1.0)),
        "clip_box",
    ),
    (
        "analytic_quadric_add",
        dict(quadric_kind="HYPERBOLOID_TWO_SHEETS", semi_axes=(1, 1, 1), clip_box=(1.0, 1.0, 1.0)),
        "clip_box",
    ),
    # Coefficients that are not an ellipsoid, hyperboloid or paraboloid, named in the report.
    (
        "analytic_quadric_add",
        dict(quadric_kind="COEFFICIENTS", quadric_diagonal=(1, 1, -1), quadric_constant=0.0),
        "is a cone",
    ),
    (
        "analytic_quadric_add",
        dict(quadric_kind="COEFFICIENTS", quadric_diagonal=(1, 1, 0), quadric_constant=-1.0),
        "cylinder",
    ),
    (
        "analytic_quadric_add",
        dict(quadric_kind="COEFFICIENTS", quadric_diagonal=(1, 1, 1), quadric_constant=1.0),
        "imaginary ellipsoid",
    ),
    # The cone x² + y² = z² rotated and shifted: float32 rounding must not make it a hyperboloid.
    (
        "analytic_quadric_add",
        dict(
            **coefficient_arguments(
                *(lambda A, b, c: (A, b, c + 1.0))(
                    *placed_coefficients(
                        "HYPERBOLOID_ONE_SHEET",
                        (1.0, 1.0, 1.0),
                        ROTATIONS[0],
                        (0.5, -1.0, 2.0),
                        1.0,
                    )
                )
            )
        ),
        "is a cone",
    ),
    (
        "analytic_quadric_add",
        dict(quadric_kind="COEFFICIENTS", quadric_linear=(0, NAN, 0)),
        "quadric_linear must be finite",
    ),
    (
        "analytic_quadric_add",
        dict(quadric_kind="COEFFICIENTS", quadric_off_diagonal=(INF, 0, 0)),
        "quadric_off_diagonal must be finite",
    ),
    (
        "analytic_quadric_add",
        dict(
            quadric_kind="COEFFICIENTS",
            quadric_diagonal=(1, 1, -1),
            quadric_constant=-1.0,
            clip_box=(1.0, 0.0, 1.0),
        ),
        "clip_box",
    ),
    # Parametric families.
    ("analytic_parametric_sphere_add", dict(radius=0.0), "radius"),
    ("analytic_parametric_sphere_add", dict(radius=NAN), "radius"),
    ("analytic_parametric_torus_add", dict(minor_radius=NAN), "minor_radius"),
    ("analytic_parametric_torus_add", dict(tolerance=0.0), "tolerance"),
    ("analytic_revolution_add", dict(profile_points=1), "profile_points"),
    ("analytic_revolution_add", dict(profile_points=9), "profile_points"),
    ("analytic_revolution_add", dict(profile=(0.0, 0.0, -0.5) + VASE[3:]), "profile point 2"),
    (
        "analytic_revolution_add",
        dict(profile=(0.0, 0.0, 0.0, 0.0) + VASE[4:]),
        "profile points 1 and 2 are the same",
    ),
    # Issue 10: a profile on the axis gave NaN normals and the operator raised a traceback.
    (
        "analytic_revolution_add",
        dict(profile_points=2, profile=(0.0, 0.0, 0.0, 1.0) + VASE[4:]),
        "every point lies on the Z axis",
    ),
    (
        "analytic_revolution_add",
        dict(profile_points=3, profile=(0.0, 0.0, 0.0, 1.0, 0.0, 2.0) + VASE[6:]),
        "every point lies on the Z axis",
    ),
    ("analytic_teapot_add", dict(height=0.0), "height"),
    ("analytic_teapot_add", dict(height=-1.0), "height"),
    ("analytic_mobius_add", dict(radius=1.0, half_width=1.0), "half_width"),
    ("analytic_mobius_add", dict(half_width=NAN), "half_width"),
    ("analytic_klein_bottle_add", dict(radius=1.0), "radius must exceed 1.25"),
]


@pytest.mark.parametrize(
    "operator_name, arguments, named",
    BAD_VALUES,
    ids=[f"{o[9:-4]}-{'-'.join(f'{k}={v}' for k, v in a.items())}" for o, a, _ in BAD_VALUES],
)
def test_bad_values_are_refused_and_nothing_is_created(bpy_module, operator_name, arguments, named):
    add(bpy_module, "analytic_sphere_add")  # something already there stays as it is
    before = (
        len(bpy_module.data.objects),
        len(bpy_module.data.meshes),
        bpy_module.context.object.name,
    )
    with pytest.raises(RuntimeError, match=named):
        getattr(bpy_module.ops.mesh, operator_name)(**arguments)
    after = (
        len(bpy_module.data.objects),
        len(bpy_module.data.meshes),
        bpy_module.context.object.name,
    )
    assert after == before


def test_refusal_is_reported_as_an_error_and_cancels(bpy_module):
    """Called without raising on reports (as the UI does), the operator returns CANCELLED."""
    # A Python call raises on an ERROR report; EXEC_DEFAULT through the override still runs the
    # same execute, so the report text is what the user sees in the status bar.
    with pytest.raises(RuntimeError) as raised:
        bpy_module.ops.mesh.analytic_torus_add(minor_radius=0.0)
    message = str(raised.value)
    assert message.startswith("Error: Cannot add Torus: minor_radius")
    assert len(bpy_module.data.meshes) == 0


# -- Undo -----------------------------------------------------------------------------------------


def test_add_is_undone_and_redone(bpy_module):
    bpy_module.ops.ed.undo_push(message="before")
    bpy_module.ops.mesh.analytic_cone_add("EXEC_DEFAULT", True, radius1=0.5, depth=3.0)
    name = bpy_module.context.object.name
    bpy_module.ops.ed.undo()
    assert name not in bpy_module.data.objects
    bpy_module.ops.ed.redo()
    props = bpy_module.data.objects[name].analytic_surface
    assert (props.family, props.radius1, props.depth) == ("CONE", 0.5, 3.0)
    assert len(bpy_module.data.objects[name].data.polygons) == props.face_count


def test_enter_edit_mode_preference_keeps_mesh_and_normals(bpy_module, core, blender_version):
    """With "Enter Edit Mode" on, the object ends in Edit Mode with the mesh already written."""
    preferences = bpy_module.context.preferences.edit
    preferences.use_enter_edit_mode = True
    try:
        obj = add(bpy_module, "analytic_sphere_add", radius=1.5)
        assert obj.mode == "EDIT"
        bpy_module.ops.object.mode_set(mode="OBJECT")
    finally:
        preferences.use_enter_edit_mode = False
    vertices, face_sizes, corner_verts, normals = mesh_arrays(evaluated_mesh(bpy_module, obj))
    assert len(face_sizes) == obj.analytic_surface.face_count
    expected = analytic_corner_normals(
        core.Sphere(radius=1.5), "SPHERE", {}, vertices, face_sizes, corner_verts
    )
    assert angles_rad(normals, expected).max() < normal_bound(blender_version)


def test_operators_do_not_poll_in_edit_mode(bpy_module):
    """object_data_add would join the new mesh into the edited object, losing its identity."""
    bpy_module.ops.mesh.primitive_cube_add()
    bpy_module.ops.object.mode_set(mode="EDIT")
    assert not bpy_module.ops.mesh.analytic_sphere_add.poll()


# -- Parametric surfaces --------------------------------------------------------------------------
# The mesh Blender holds is compared with the core's tessellation of the same surface (built here
# from the core, at the same absolute tolerance): the same faces and vertices, and through its
# corner (u, v) every vertex is checked to be P(u, v) and every corner normal to be the exact
# ∂P/∂u × ∂P/∂v normal there. The Möbius strip and the Klein bottle are one-sided (and the
# bottle passes through itself), so there is no outside to check, only these per-corner facts.


def corner_parameters(surface, mesh):
    """(u, v) of every corner from the tessellation's UVs (normalised to the domain), and the
    patch index of every corner (0 for single surfaces)."""
    (u0, u1), (v0, v1) = surface.domain
    uv = mesh.corner_uvs
    part = np.repeat(mesh.face_parts, mesh.face_sizes)
    return u0 + (u1 - u0) * uv[:, 0], v0 + (v1 - v0) * uv[:, 1], part


def evaluate(surface, what, u, v, part):
    if isinstance(surface, surface_types(surface)):
        return getattr(surface, what)(u, v, part)
    return getattr(surface, what)(u, v)


def surface_types(surface):
    return type(surface) if hasattr(surface, "patches") else ()


def exact_corner_normals(surface, mesh, u, v, part, size):
    """surface.normal at each corner's (u, v); on a pole (a collapsed domain edge, where the
    partial along it vanishes) the limit normal of the corner's own face: the face's mean u
    (or v) with the corner's v (or u), as the normal's limit along that face."""
    p_u, p_v = evaluate(surface, "partials", u, v, part)
    on_v_pole = np.linalg.norm(p_u, axis=1) < 1e-9 * size
    on_u_pole = np.linalg.norm(p_v, axis=1) < 1e-9 * size
    starts = mesh.loop_starts
    face_of = np.repeat(np.arange(mesh.face_count), mesh.face_sizes)
    mean_u = (np.add.reduceat(u, starts) / mesh.face_sizes)[face_of]
    mean_v = (np.add.reduceat(v, starts) / mesh.face_sizes)[face_of]
    return evaluate(
        surface, "normal", np.where(on_v_pole, mean_u, u), np.where(on_u_pole, mean_v, v), part
    )


def blender_uvs(mesh):
    uvs = np.zeros(len(mesh.loops) * 2, dtype=np.float32)
    mesh.uv_layers.active.data.foreach_get("uv", uvs)
    return uvs.reshape(-1, 2).astype(np.float64)


def core_tessellation(bpy, addon_module, surface, family, obj):
    """The core's own tessellation at the object's absolute tolerance (and the add-on's
    documented angle tolerance for the family, if any)."""
    from importlib import import_module

    tessellate = import_module(addon_module.__name__ + ".core.tessellation").tessellate
    lower, upper = surface.bounds()
    size = 0.5 * float(np.max(np.asarray(upper) - np.asarray(lower)))
    options = {}
    angle = addon_module.addon.definition.ANGLE_TOLERANCES.get(family)
    if angle is not None:
        options["angle_tolerance"] = angle
    return tessellate(surface, obj.analytic_surface.tolerance * size, **options), size


@pytest.mark.parametrize("case", PARAMETRIC_CASES, ids=PARAMETRIC_IDS)
def test_parametric_mesh_lies_on_the_surface_with_exact_normals(
    bpy_module, addon_module, core, blender_version, case
):
    _, operator_name, arguments, family, constructor = case
    surface = core_surface(core, constructor)
    obj = add(bpy_module, operator_name, **arguments)
    vertices, face_sizes, corner_verts, normals = mesh_arrays(evaluated_mesh(bpy_module, obj))
    expected, size = core_tessellation(bpy_module, addon_module, surface, family, obj)

    # Blender holds the core's tessellation: same faces, vertices to float32.
    np.testing.assert_array_equal(face_sizes, expected.face_sizes)
    np.testing.assert_array_equal(corner_verts, expected.corner_verts)
    np.testing.assert_allclose(vertices, expected.vertices, rtol=0, atol=4 * FLOAT32_EPS * size)
    np.testing.assert_allclose(blender_uvs(obj.data), expected.corner_uvs, rtol=0, atol=1e-7)

    # Every corner's vertex is P(u, v) at the corner's parameters.
    u, v, part = corner_parameters(surface, expected)
    on_surface = evaluate(surface, "point", u, v, part)
    assert np.abs(vertices[corner_verts] - on_surface).max() < 8 * FLOAT32_EPS * size

    # Every corner normal is the exact ∂P/∂u × ∂P/∂v normal there (or its limit at a pole).
    exact = exact_corner_normals(surface, expected, u, v, part, size)
    fan = fan_corners(corner_verts, expected.corner_normals)
    bound = np.where(
        fan & (blender_version < (4, 5, 0)), INT16_FAN_NORMAL_BOUND, normal_bound(blender_version)
    )
    assert np.all(angles_rad(normals, exact) < bound)
    assert np.all(angles_rad(normals, expected.corner_normals) < bound)
    assert all(polygon.use_smooth for polygon in obj.data.polygons)

    # The measured deviation is within the tolerance.
    props = obj.analytic_surface
    assert 0.0 < props.max_deviation <= props.tolerance * size
    assert props.face_count == expected.face_count


def edge_use_counts(face_sizes, corner_verts):
    """How many faces use each undirected edge."""
    starts = np.zeros(len(face_sizes), dtype=np.int64)
    np.cumsum(face_sizes[:-1], out=starts[1:])
    face_of = np.repeat(np.arange(len(face_sizes)), face_sizes)
    following = (
        starts[face_of]
        + (np.arange(len(corner_verts)) - starts[face_of] + 1) % (face_sizes[face_of])
    )
    edges = np.sort(np.stack([corner_verts, corner_verts[following]], axis=1), axis=1)
    return np.unique(edges, axis=0, return_counts=True)[1]


@pytest.mark.parametrize(
    "operator_name, arguments, implicit",
    [
        ("analytic_parametric_sphere_add", dict(radius=1.5), ("Sphere", dict(radius=1.5))),
        (
            "analytic_parametric_torus_add",
            dict(major_radius=1.0, minor_radius=0.3),
            ("Torus", dict(major_radius=1.0, minor_radius=0.3)),
        ),
    ],
    ids=["sphere", "torus"],
)
def test_parametric_sphere_and_torus_are_the_implicit_ones_closed_and_outward(
    bpy_module, core, blender_version, operator_name, arguments, implicit
):
    """The same shapes as the implicit primitives: vertices on F = 0, normals ∇F/|∇F| (outward),
    and a closed mesh (every edge shared by two faces: seams welded, poles collapsed)."""
    surface = core_surface(core, implicit)
    obj = add(bpy_module, operator_name, **arguments)
    vertices, face_sizes, corner_verts, normals = mesh_arrays(evaluated_mesh(bpy_module, obj))
    size = float(np.max(np.abs(np.concatenate(surface.bounds()))))
    assert surface_distance(surface, vertices).max() < 8 * FLOAT32_EPS * size
    gradient = unit_rows(surface.gradient(vertices[corner_verts]))
    assert angles_rad(normals, gradient).max() < normal_bound(blender_version) + 1e-6
    assert (edge_use_counts(face_sizes, corner_verts) == 2).all()


@pytest.mark.parametrize(
    "family",
    ["PARAMETRIC_SPHERE", "PARAMETRIC_TORUS", "REVOLUTION", "TEAPOT", "MOBIUS", "KLEIN_BOTTLE"],
)
def test_parametric_defaults_are_the_familys_own_and_add(bpy_module, addon_module, family):
    """Called with no arguments every parametric Add works; its defaults are the family's
    (the Klein bottle's radius 2, the teapot's and bottle's larger tolerance)."""
    definition = addon_module.addon.definition
    entry = definition.FAMILIES[family]
    operator = getattr(bpy_module.ops.mesh, f"analytic_{family.lower()}_add")
    rna = operator.get_rna_type().properties
    for name in (*entry.parameters, "tolerance"):
        default = entry.default(name)
        if isinstance(default, tuple):
            assert tuple(rna[name].default_array) == pytest.approx(default), name
        else:
            assert rna[name].default == pytest.approx(default), name
    obj = add(bpy_module, f"analytic_{family.lower()}_add")
    props = obj.analytic_surface
    assert (props.family, props.status) == (family, "")
    assert props.tolerance == pytest.approx(entry.default("tolerance"))
    assert props.face_count == len(obj.data.polygons) > 0


def test_mobius_normals_flip_across_the_twisted_seam(bpy_module, core):
    """One-sided: where the strip's two ends meet (u = 0 and u = 2π, v ↦ −v) the corners of the
    two sides lie at the same points with opposite normals. (The core's tessellation does not
    weld this twisted seam today, Mobius.periodic being (False, False): the points coincide as
    separate vertices, so this is checked by position.)"""
    obj = add(bpy_module, "analytic_mobius_add", radius=1.0, half_width=0.4, tolerance=1e-2)
    vertices, face_sizes, corner_verts, normals = mesh_arrays(evaluated_mesh(bpy_module, obj))
    uvs = blender_uvs(obj.data)
    start = np.flatnonzero(uvs[:, 0] == 0.0)
    end = np.flatnonzero(uvs[:, 0] == 1.0)
    assert start.size > 2 and end.size > 2
    gap = np.linalg.norm(
        vertices[corner_verts[start]][:, None] - vertices[corner_verts[end]][None], axis=2
    )
    nearest = gap.argmin(axis=1)
    assert gap[np.arange(start.size), nearest].max() < 1e-6
    np.testing.assert_allclose(uvs[end[nearest], 1], 1.0 - uvs[start, 1], atol=1e-6)
    cosine = np.einsum("ij,ij->i", normals[start], normals[end[nearest]])
    assert cosine.max() < -0.999


def test_new_objects_can_be_told_from_blender_primitives_by_name(bpy_module):
    """Issue 10: in the outliner an analytic torus was "Torus", like Blender's own."""
    bpy_module.ops.mesh.primitive_torus_add()
    plain = bpy_module.context.object
    assert bpy_module.ops.mesh.analytic_torus_add() == {"FINISHED"}
    analytic = bpy_module.context.object
    assert plain.name == "Torus"
    assert analytic.name == "Analytic Torus" and analytic.data.name == "Analytic Torus"
    assert bpy_module.ops.mesh.analytic_klein_bottle_add(tolerance=1e-2) == {"FINISHED"}
    assert bpy_module.context.object.name == "Analytic Klein Bottle"
