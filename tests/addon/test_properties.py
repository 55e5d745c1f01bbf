"""addon/properties.py and addon/preview.py: the stored definition lives with the object.

Editing regenerates the preview; invalid edits keep the old mesh and show why; the definition
survives save/reload, undo/redo, duplicate, linked duplicate and append.
"""

import numpy as np
import pytest


def vertex_positions(mesh):
    positions = np.zeros(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", positions)
    return positions.reshape(-1, 3).astype(np.float64)


def corner_normals(mesh):
    normals = np.zeros(len(mesh.loops) * 3, dtype=np.float32)
    mesh.corner_normals.foreach_get("vector", normals)
    return normals.reshape(-1, 3).astype(np.float64)


def radii(mesh):
    return np.linalg.norm(vertex_positions(mesh), axis=1)


def add_sphere(bpy, **arguments):
    assert bpy.ops.mesh.analytic_sphere_add(**arguments) == {"FINISHED"}
    return bpy.context.object


def select_only(bpy, obj):
    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj


# -- Editing --------------------------------------------------------------------------------------


def test_editing_a_parameter_regenerates_the_mesh(bpy_module):
    obj = add_sphere(bpy_module, radius=1.0)
    props = obj.analytic_surface
    deviation_before = props.max_deviation
    props.radius = 2.5
    np.testing.assert_allclose(radii(obj.data), 2.5, rtol=1e-6)
    # The tolerance is relative, so the face count stays and the deviation scales with the size.
    assert props.face_count == len(obj.data.polygons)
    assert props.max_deviation == pytest.approx(2.5 * deviation_before, rel=1e-6)
    assert props.status == ""


def test_editing_the_tolerance_changes_face_count_and_deviation(bpy_module):
    obj = add_sphere(bpy_module)
    props = obj.analytic_surface
    faces_before = props.face_count
    props.tolerance = 1e-4
    assert props.face_count == len(obj.data.polygons) > 5 * faces_before
    assert 0.0 < props.max_deviation <= 1e-4 * props.radius


def test_editing_the_family_rebuilds_as_the_new_family(bpy_module, addon_module):
    obj = add_sphere(bpy_module)
    props = obj.analytic_surface
    props.major_radius, props.minor_radius = 2.0, 0.5
    props.family = "TORUS"
    torus = addon_module.core.Torus(major_radius=2.0, minor_radius=0.5)
    vertices = vertex_positions(obj.data)
    distance = np.abs(torus.value(vertices)) / np.linalg.norm(torus.gradient(vertices), axis=1)
    assert distance.max() < 1e-6
    assert props.face_count == len(obj.data.polygons)


def test_vector_parameters_regenerate(bpy_module):
    bpy_module.ops.mesh.analytic_quadric_add(quadric_kind="ELLIPSOID", semi_axes=(1.0, 1.0, 1.0))
    obj = bpy_module.context.object
    obj.analytic_surface.semi_axes = (2.0, 1.0, 0.5)
    extent = np.abs(vertex_positions(obj.data)).max(axis=0)
    np.testing.assert_allclose(extent, [2.0, 1.0, 0.5], atol=2e-3)


@pytest.mark.parametrize(
    "name, bad_value, named",
    [
        ("radius", 0.0, "radius"),
        ("radius", -1.0, "radius"),
        ("radius", float("nan"), "radius"),
        ("tolerance", 0.0, "tolerance"),
    ],
)
def test_invalid_edit_keeps_the_mesh_and_shows_the_error(bpy_module, name, bad_value, named):
    obj = add_sphere(bpy_module, radius=1.0)
    props = obj.analytic_surface
    positions_before = vertex_positions(obj.data)
    faces_before = props.face_count
    setattr(props, name, bad_value)  # must not raise
    assert named in props.status
    np.testing.assert_array_equal(vertex_positions(obj.data), positions_before)
    assert props.face_count == faces_before
    # A valid edit afterwards clears the status and applies.
    setattr(props, name, 1.5 if name == "radius" else 2e-3)
    assert props.status == ""
    assert props.face_count == len(obj.data.polygons)


@pytest.mark.parametrize(
    "edits, named",
    [
        ([("quadric_constant", 1.0)], "imaginary ellipsoid"),
        ([("quadric_diagonal", (1.0, 1.0, 0.0))], "cylinder"),
        ([("quadric_diagonal", (1.0, 1.0, -1.0)), ("quadric_constant", 0.0)], "is a cone"),
    ],
    ids=["imaginary", "cylinder", "cone"],
)
def test_degenerate_coefficient_edit_keeps_the_mesh_and_names_it(bpy_module, edits, named):
    """Editing coefficients (from the unit sphere) into a degenerate quadric is refused like
    any invalid value: the previous mesh stays and the status says what the quadric is."""
    assert bpy_module.ops.mesh.analytic_quadric_add(quadric_kind="COEFFICIENTS") == {"FINISHED"}
    obj = bpy_module.context.object
    props = obj.analytic_surface
    np.testing.assert_allclose(radii(obj.data), 1.0, rtol=1e-6)  # the default is the unit sphere
    for name, value in edits[:-1]:
        setattr(props, name, value)
        assert props.status == ""
    positions_before, faces_before = vertex_positions(obj.data), props.face_count
    setattr(props, *edits[-1])  # must not raise
    assert named in props.status
    np.testing.assert_array_equal(vertex_positions(obj.data), positions_before)
    assert props.face_count == faces_before == len(obj.data.polygons)


def test_unexpected_failure_in_a_callback_is_shown_not_raised(
    bpy_module, addon_module, monkeypatch
):
    obj = add_sphere(bpy_module)

    def broken(_obj, sharing=()):
        raise RuntimeError("boom")

    monkeypatch.setattr(addon_module.addon.preview, "regenerate", broken)
    obj.analytic_surface.radius = 2.0
    assert obj.analytic_surface.status == "Internal error: boom"


def test_display_values_are_read_only(bpy_module):
    props = add_sphere(bpy_module).analytic_surface
    for name, value in (("face_count", 3), ("max_deviation", 0.0), ("status", "x")):
        with pytest.raises(AttributeError):
            setattr(props, name, value)


def test_suspended_updates_regenerate_once_on_request(bpy_module, addon_module):
    addon = addon_module.addon
    bpy_module.ops.mesh.analytic_cone_add()
    obj = bpy_module.context.object
    props = obj.analytic_surface
    before = vertex_positions(obj.data)
    with addon.properties.suspended_updates():
        props.radius1 = 2.0
        props.depth = 4.0
    np.testing.assert_array_equal(vertex_positions(obj.data), before)
    assert addon.preview.regenerate(obj) is True
    vertices = vertex_positions(obj.data)
    assert np.linalg.norm(vertices[:, :2], axis=1).max() == pytest.approx(2.0, rel=1e-6)
    assert np.abs(vertices[:, 2]).max() == pytest.approx(2.0, rel=1e-6)


def test_edit_mode_keeps_the_mesh_and_says_why(bpy_module, addon_module):
    obj = add_sphere(bpy_module)
    bpy_module.ops.object.mode_set(mode="EDIT")
    obj.analytic_surface.radius = 3.0
    assert obj.analytic_surface.status == addon_module.addon.preview.EDIT_MODE_STATUS
    bpy_module.ops.object.mode_set(mode="OBJECT")
    np.testing.assert_allclose(radii(obj.data), 1.0, rtol=1e-6)
    obj.analytic_surface.radius = 3.0
    np.testing.assert_allclose(radii(obj.data), 3.0, rtol=1e-6)


def test_objects_without_a_definition_are_left_alone(bpy_module):
    bpy_module.ops.mesh.primitive_cube_add()
    cube = bpy_module.context.object
    assert not cube.analytic_surface.is_analytic
    cube.analytic_surface.radius = 5.0  # no regeneration for a plain mesh
    assert len(cube.data.vertices) == 8


# -- Duplicates -----------------------------------------------------------------------------------


def test_duplicate_keeps_the_definition_and_its_own_mesh(bpy_module):
    original = add_sphere(bpy_module, radius=1.25)
    select_only(bpy_module, original)
    bpy_module.ops.object.duplicate(linked=False)
    copy = bpy_module.context.object
    assert copy != original and copy.data != original.data
    props = copy.analytic_surface
    assert (props.is_analytic, props.family, props.radius) == (True, "SPHERE", 1.25)
    assert props.face_count == original.analytic_surface.face_count
    copy.analytic_surface.radius = 2.0
    np.testing.assert_allclose(radii(original.data), 1.25, rtol=1e-6)
    np.testing.assert_allclose(radii(copy.data), 2.0, rtol=1e-6)


def test_linked_duplicates_share_the_definition_as_they_share_the_mesh(bpy_module):
    """Issue 10: editing an Alt+D duplicate silently broke the link. Like Blender's own object
    data, the definition is shared: an edit of one is an edit of all, in one shared mesh."""
    original = add_sphere(bpy_module, radius=1.0)
    select_only(bpy_module, original)
    bpy_module.ops.object.duplicate(linked=True)
    linked = bpy_module.context.object
    assert linked.data == original.data and original.data.users == 2
    linked.analytic_surface.radius = 2.0
    assert linked.data == original.data and original.data.users == 2
    assert original.analytic_surface.radius == pytest.approx(2.0)
    np.testing.assert_allclose(radii(original.data), 2.0, rtol=1e-6)
    for obj in (original, linked):
        assert obj.analytic_surface.face_count == len(obj.data.polygons)
        assert obj.analytic_surface.status == ""
    # A refused edit is refused for both, with the same status; the shared mesh is kept.
    original.analytic_surface.family = "TORUS"
    original.analytic_surface.minor_radius = -1.0
    assert linked.analytic_surface.family == "TORUS"
    assert "minor_radius" in linked.analytic_surface.status == original.analytic_surface.status
    assert linked.data == original.data


def test_an_edit_on_a_mesh_shared_with_another_definition_says_it_split(bpy_module):
    """Two objects on one mesh with different definitions (mesh assigned by hand) cannot share
    an edit: the edited one gets its own mesh, and the note says so."""
    first = add_sphere(bpy_module, radius=1.0)
    second = add_sphere(bpy_module, radius=1.0)
    second.analytic_surface.radius = 1.5
    second.data = first.data  # now 1.5 in force for second's record, mesh of radius 1
    first.analytic_surface.radius = 1.25
    assert first.data != second.data
    np.testing.assert_allclose(radii(first.data), 1.25, rtol=1e-6)
    np.testing.assert_allclose(radii(second.data), 1.0, rtol=1e-6)
    note = first.analytic_surface["_note"]
    assert f"shared with '{second.name}'" in note and "now has its own mesh" in note


# -- Files ----------------------------------------------------------------------------------------


def test_definition_and_normals_survive_save_and_reload(bpy_module, tmp_path):
    bpy_module.ops.mesh.analytic_torus_add(major_radius=1.5, minor_radius=0.4, tolerance=2e-3)
    obj = bpy_module.context.object
    name = obj.name
    stored = {
        key: getattr(obj.analytic_surface, key)
        for key in (
            "family",
            "major_radius",
            "minor_radius",
            "tolerance",
            "face_count",
            "max_deviation",
            "status",
        )
    }
    normals = corner_normals(obj.data)
    path = str(tmp_path / "saved.blend")
    bpy_module.ops.wm.save_as_mainfile(filepath=path)
    bpy_module.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    assert name not in bpy_module.data.objects
    bpy_module.ops.wm.open_mainfile(filepath=path)
    reloaded = bpy_module.data.objects[name]
    assert {key: getattr(reloaded.analytic_surface, key) for key in stored} == stored
    assert reloaded.analytic_surface.is_analytic
    np.testing.assert_array_equal(corner_normals(reloaded.data), normals)
    # Still live after loading: editing regenerates.
    reloaded.analytic_surface.minor_radius = 0.2
    assert np.abs(vertex_positions(reloaded.data)[:, 2]).max() == pytest.approx(0.2, abs=1e-3)


def test_append_from_another_file_keeps_the_definition(bpy_module, tmp_path):
    bpy_module.ops.mesh.analytic_cylinder_add(radius=0.6, depth=1.8, caps=False)
    name = bpy_module.context.object.name
    path = str(tmp_path / "library.blend")
    bpy_module.ops.wm.save_as_mainfile(filepath=path)
    bpy_module.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    bpy_module.ops.wm.append(
        filepath=f"{path}/Object/{name}", directory=f"{path}/Object/", filename=name
    )
    appended = bpy_module.data.objects[name]
    assert appended.library is None and appended.name in bpy_module.context.scene.objects
    props = appended.analytic_surface
    assert (props.is_analytic, props.family, props.radius, props.depth, props.caps) == (
        True,
        "CYLINDER",
        pytest.approx(0.6),
        pytest.approx(1.8),
        False,
    )
    props.radius = 1.0
    radial = np.linalg.norm(vertex_positions(appended.data)[:, :2], axis=1)
    np.testing.assert_allclose(radial, 1.0, rtol=1e-6)


# -- Undo -----------------------------------------------------------------------------------------


def test_undo_restores_definition_and_mesh_and_redo_reapplies(bpy_module):
    add_sphere(bpy_module, radius=1.0)
    name = bpy_module.context.object.name
    bpy_module.ops.ed.undo_push(message="sphere added")
    bpy_module.data.objects[name].analytic_surface.radius = 3.0
    bpy_module.ops.ed.undo_push(message="radius 3")

    bpy_module.ops.ed.undo()
    obj = bpy_module.data.objects[name]  # references go stale across undo: look up again
    assert obj.analytic_surface.radius == 1.0
    np.testing.assert_allclose(radii(obj.data), 1.0, rtol=1e-6)
    assert obj.analytic_surface.face_count == len(obj.data.polygons)

    bpy_module.ops.ed.redo()
    obj = bpy_module.data.objects[name]
    assert obj.analytic_surface.radius == 3.0
    np.testing.assert_allclose(radii(obj.data), 3.0, rtol=1e-6)


# -- The same life cycle for every Add operator --------------------------------------------------

# (operator, arguments, an edit (name, value), core constructor of the edited surface)
LIFECYCLE = [
    ("analytic_sphere_add", dict(radius=1.2), ("radius", 0.8), ("Sphere", dict(radius=0.8))),
    ("analytic_plane_add", dict(size=1.0), ("size", 4.0), ("Plane", dict(size=4.0))),
    (
        "analytic_cylinder_add",
        dict(radius=0.5),
        ("depth", 3.0),
        ("Cylinder", dict(radius=0.5, depth=3.0)),
    ),
    (
        "analytic_cone_add",
        dict(radius2=0.25),
        ("radius1", 2.0),
        ("Cone", dict(radius1=2.0, radius2=0.25)),
    ),
    (
        "analytic_torus_add",
        dict(minor_radius=0.3),
        ("major_radius", 2.0),
        ("Torus", dict(major_radius=2.0, minor_radius=0.3)),
    ),
    (
        "analytic_quadric_add",
        dict(quadric_kind="ELLIPTIC_PARABOLOID", clip_box=(1.0, 1.0, 1.0)),
        ("semi_axes", (0.5, 1.0, 2.0)),
        (
            "from_kind",
            dict(kind="ELLIPTIC_PARABOLOID", semi_axes=(0.5, 1.0, 2.0), clip_box=(1.0, 1.0, 1.0)),
        ),
    ),
    # z = x² + y², then A_xy = 0.5: an elliptic paraboloid turned 45° about z.
    (
        "analytic_quadric_add",
        dict(
            quadric_kind="COEFFICIENTS",
            quadric_diagonal=(1.0, 1.0, 0.0),
            quadric_linear=(0.0, 0.0, -1.0),
            quadric_constant=0.0,
            clip_box=(1.0, 1.0, 1.0),
        ),
        ("quadric_off_diagonal", (0.5, 0.0, 0.0)),
        (
            "coefficients",
            dict(
                A=[[1.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 0.0]],
                b=(0.0, 0.0, -1.0),
                c=0.0,
                clip_box=(1.0, 1.0, 1.0),
            ),
        ),
    ),
]
VASE = (0.0, 0.0, 0.5, 0.0, 0.6, 0.4, 0.35, 1.1, 0.3, 1.5, 0.45, 1.8, 0.5, 1.9, 0.55, 2.0)
# The parametric families, at tolerances that keep each Add to a fraction of a second.
LIFECYCLE += [
    (
        "analytic_parametric_sphere_add",
        dict(radius=1.2, tolerance=5e-3),
        ("radius", 0.8),
        ("ParametricSphere", dict(radius=0.8)),
    ),
    (
        "analytic_parametric_torus_add",
        dict(minor_radius=0.3, tolerance=5e-3),
        ("major_radius", 2.0),
        ("ParametricTorus", dict(major_radius=2.0, minor_radius=0.3)),
    ),
    # Raising the count brings back the stored seventh point.
    (
        "analytic_revolution_add",
        dict(profile_points=6, profile=VASE, tolerance=5e-3),
        ("profile_points", 7),
        ("Revolution", dict(profile=np.reshape(VASE[:14], (7, 2)))),
    ),
    (
        "analytic_teapot_add",
        dict(height=2.0, tolerance=2e-2),
        ("height", 3.0),
        ("teapot", dict(height=3.0)),
    ),
    (
        "analytic_mobius_add",
        dict(radius=1.0, tolerance=5e-3),
        ("half_width", 0.2),
        ("Mobius", dict(radius=1.0, half_width=0.2)),
    ),
    (
        "analytic_klein_bottle_add",
        dict(radius=2.0, tolerance=1e-2),
        ("radius", 3.0),
        ("KleinBottle", dict(radius=3.0)),
    ),
]
LIFECYCLE_IDS = [
    case[0][9:-4] + ("-" + case[1]["quadric_kind"].lower() if "quadric_kind" in case[1] else "")
    for case in LIFECYCLE
]


def stored_definition(addon_module, obj):
    """The object's definition as plain values: family, its parameters and the tolerance."""
    props = obj.analytic_surface
    values = addon_module.addon.definition.family_values(props.family, props)
    return props.is_analytic, props.family, values, round(props.tolerance, 9)


def core_surface(addon_module, constructor):
    name, arguments = constructor
    core = addon_module.core
    arguments = dict(arguments)
    if name == "teapot":  # Newell's control points, 3.15 tall, scaled to the height
        control = core.BezierPatches.teapot().control_points
        return core.BezierPatches(control * (arguments["height"] / 3.15))
    if name == "from_kind":
        return core.Quadric.from_kind(arguments.pop("kind"), **arguments)
    return getattr(core, name)(**arguments)


def matches_surface(addon_module, constructor, obj):
    """Whether obj's mesh is the core's own tessellation of the surface at obj's tolerance.

    Vertices on F = 0 alone would not see a depth or size change of a cylinder or plane, so the
    mesh is compared with ``tessellate(surface, tolerance × size)`` made here from the core.
    """
    from importlib import import_module

    tessellate = import_module(addon_module.__name__ + ".core.tessellation").tessellate
    name, arguments = constructor
    if name == "coefficients":
        # F from the coefficients themselves; the mesh from the core's placed canonical quadric.
        core = addon_module.core
        surface = core.Quadric(arguments["A"], arguments["b"], arguments["c"])
        tessellated = core.Quadric.from_coefficients(**arguments)
    else:
        surface = tessellated = core_surface(addon_module, constructor)
    lower, upper = tessellated.bounds()
    size = 0.5 * float(np.max(np.asarray(upper) - np.asarray(lower)))
    angle = addon_module.addon.definition.ANGLE_TOLERANCES.get(obj.analytic_surface.family)
    options = {} if angle is None else dict(angle_tolerance=angle)
    expected = tessellate(tessellated, obj.analytic_surface.tolerance * size, **options)
    vertices = vertex_positions(obj.data)
    if vertices.shape != expected.vertices.shape:
        return False
    if hasattr(surface, "domain"):  # parametric: each corner's vertex is P at its (u, v)
        (u0, u1), (v0, v1) = surface.domain
        u = u0 + (u1 - u0) * expected.corner_uvs[:, 0]
        v = v0 + (v1 - v0) * expected.corner_uvs[:, 1]
        if hasattr(surface, "patches"):
            points = surface.point(u, v, np.repeat(expected.face_parts, expected.face_sizes))
        else:
            points = surface.point(u, v)
        distance = np.linalg.norm(vertices[expected.corner_verts] - points, axis=1)
        return distance.max() < 1e-6 * size and np.allclose(
            vertices, expected.vertices, rtol=0.0, atol=1e-6 * size
        )
    value = np.abs(surface.value(vertices))
    slope = np.linalg.norm(surface.gradient(vertices), axis=1)
    distance = np.divide(value, slope, out=np.zeros_like(value), where=value > 0)
    return distance.max() < 1e-6 * size and np.allclose(
        vertices, expected.vertices, rtol=0.0, atol=1e-6 * size
    )


def add_case(bpy, case):
    operator_name, arguments, _, _ = case
    assert getattr(bpy.ops.mesh, operator_name)(**arguments) == {"FINISHED"}
    return bpy.context.object


@pytest.mark.parametrize("case", LIFECYCLE, ids=LIFECYCLE_IDS)
def test_every_family_regenerates_on_edit(bpy_module, addon_module, case):
    obj = add_case(bpy_module, case)
    name, value = case[2]
    assert not matches_surface(addon_module, case[3], obj)
    setattr(obj.analytic_surface, name, value)
    assert matches_surface(addon_module, case[3], obj)
    assert obj.analytic_surface.face_count == len(obj.data.polygons)
    assert obj.analytic_surface.status == ""


@pytest.mark.parametrize("case", LIFECYCLE, ids=LIFECYCLE_IDS)
def test_every_family_survives_save_reload_and_append(bpy_module, addon_module, tmp_path, case):
    obj = add_case(bpy_module, case)
    name, definition = obj.name, stored_definition(addon_module, obj)
    path = str(tmp_path / "file.blend")
    bpy_module.ops.wm.save_as_mainfile(filepath=path)
    bpy_module.ops.wm.open_mainfile(filepath=path)
    assert stored_definition(addon_module, bpy_module.data.objects[name]) == definition
    bpy_module.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    bpy_module.ops.wm.append(
        filepath=f"{path}/Object/{name}", directory=f"{path}/Object/", filename=name
    )
    assert stored_definition(addon_module, bpy_module.data.objects[name]) == definition


@pytest.mark.parametrize("case", LIFECYCLE, ids=LIFECYCLE_IDS)
def test_every_family_duplicates_with_its_definition(bpy_module, addon_module, case):
    obj = add_case(bpy_module, case)
    definition = stored_definition(addon_module, obj)
    select_only(bpy_module, obj)
    bpy_module.ops.object.duplicate()
    assert bpy_module.context.object != obj
    assert stored_definition(addon_module, bpy_module.context.object) == definition


@pytest.mark.parametrize("case", LIFECYCLE, ids=LIFECYCLE_IDS)
def test_every_family_edit_is_undone(bpy_module, addon_module, case):
    obj = add_case(bpy_module, case)
    name, definition = obj.name, stored_definition(addon_module, obj)
    positions = vertex_positions(obj.data)
    bpy_module.ops.ed.undo_push(message="added")
    setattr(obj.analytic_surface, *case[2])
    bpy_module.ops.ed.undo_push(message="edited")
    bpy_module.ops.ed.undo()
    restored = bpy_module.data.objects[name]
    assert stored_definition(addon_module, restored) == definition
    np.testing.assert_array_equal(vertex_positions(restored.data), positions)


@pytest.mark.parametrize(
    "edits, named",
    [
        (dict(profile=(0.0, 0.0, 0.5, 0.0, -0.6) + VASE[5:]), "profile point 3"),
        (dict(profile_points=9), "profile_points must be between 2 and 8"),
        # Issue 10: NaN normals reached the mesh write ("Internal error").
        (
            dict(profile=(0.0, 0.0, 0.0, 1.0) + VASE[4:], profile_points=2),
            "every point lies on the Z axis",
        ),
    ],
    ids=["negative-rho", "too-many-points", "on-the-axis"],
)
def test_invalid_profile_edit_keeps_the_mesh_and_names_the_point(bpy_module, edits, named):
    assert bpy_module.ops.mesh.analytic_revolution_add(tolerance=1e-2) == {"FINISHED"}
    obj = bpy_module.context.object
    *valid, last = edits.items()
    for name, value in valid:  # each valid on its own
        setattr(obj.analytic_surface, name, value)
        assert obj.analytic_surface.status == ""
    before = vertex_positions(obj.data)
    setattr(obj.analytic_surface, *last)
    assert named in obj.analytic_surface.status
    np.testing.assert_array_equal(vertex_positions(obj.data), before)


def test_switching_family_uses_the_new_family_defaults_where_a_value_is_invalid(bpy_module):
    """Issue 10: a sphere's radius 1 is no Klein bottle (radius > 1.25): the switch used to be
    refused; now the Klein bottle's default radius is used, and the panel's note says so."""
    obj = add_sphere(bpy_module, tolerance=1e-2)
    props = obj.analytic_surface
    before = len(obj.data.polygons)
    props.family = "KLEIN_BOTTLE"
    assert props.status == "" and props.radius == pytest.approx(2.0)
    assert props.face_count == len(obj.data.polygons) != before
    assert "Radius 1 is not valid for a Klein Bottle: its default 2 is used" in props["_note"]
    # The next edit clears the note.
    props.radius = 2.5
    assert props["_note"] == ""


def test_switching_family_keeps_the_values_that_are_valid(bpy_module):
    obj = add_sphere(bpy_module, radius=1.5, tolerance=1e-2)
    props = obj.analytic_surface
    props.family = "PARAMETRIC_SPHERE"
    assert props.status == "" and props.radius == pytest.approx(1.5) and not props["_note"]
    props.half_width = 3.0  # not a parametric sphere's parameter: kept, unused
    props.family = "MOBIUS"  # half width 3 ≥ radius 1.5: the Möbius strip's default is used
    assert props.status == "" and props.radius == pytest.approx(1.5)
    assert props.half_width == pytest.approx(0.4)
    assert "Half Width 3 is not valid for a Möbius Strip" in props["_note"]


def test_switching_family_of_a_dependent_pair_replaces_only_the_one_named(bpy_module):
    obj = add_sphere(bpy_module, tolerance=1e-2)
    props = obj.analytic_surface
    props.radius, props.half_width = 0.5, 0.8  # no Möbius strip: half width ≥ radius
    props.family = "MOBIUS"
    assert props.status == ""
    assert (props.radius, props.half_width) == (pytest.approx(0.5), pytest.approx(0.4))
