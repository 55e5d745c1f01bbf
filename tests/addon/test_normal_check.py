"""addon/normal_check.py and its operator: verdicts on Blender 5.2 and 4.2, bad input reported.

Known, measured behaviour the check must report, not hide: Blender 4.2's ``Scene.ray_cast``
maps normals by the plain matrix (wrong under non-uniform scale), 5.2 by the inverse transpose.
"""

import importlib

import pytest


@pytest.fixture
def check(addon_module):
    return importlib.import_module(addon_module.__name__ + ".addon.normal_check")


@pytest.fixture
def operator_module(addon_module):
    return importlib.import_module(addon_module.__name__ + ".addon.operators.normal_check")


def _sphere(bpy, scale=(1.0, 1.0, 1.0), tolerance=1e-4):
    bpy.ops.mesh.analytic_sphere_add(
        radius=1.0, location=(0.5, -1.0, 2.0), rotation=(0.3, 0.2, 0.1)
    )
    obj = bpy.context.object
    obj.analytic_surface.tolerance = tolerance
    obj.scale = scale
    bpy.context.view_layer.update()
    return obj


def _run(bpy, check, obj, samples=150):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    return check.check_object(obj, depsgraph, bpy.context.scene, samples)


def test_uniform_scale_agrees_everywhere(bpy_module, check):
    result = _run(bpy_module, check, _sphere(bpy_module))
    assert not result.error and not result.flagged, result.lines()
    assert result.methods["mesh"].count > 100 and result.methods["ray_cast"].count > 100
    assert result.methods["naive"].max < 1e-3  # the naive map is right when uniform


def test_non_uniform_scale_flags_ray_cast_on_4_2_only(bpy_module, check, blender_version):
    result = _run(bpy_module, check, _sphere(bpy_module, scale=(3.0, 1.0, 0.5)))
    print("\n".join(result.lines()))
    assert not result.error
    assert not result.methods["mesh"].flagged
    assert result.methods["naive"].max > 10.0  # what the inverse transpose avoids
    if blender_version < (4, 5, 0):
        assert result.methods["ray_cast"].flagged and result.methods["ray_cast"].max > 10.0
    else:
        assert not result.methods["ray_cast"].flagged


@pytest.mark.parametrize(
    "mode, axis, factor",
    [("TWIST", "Z", 1.0), ("BEND", "Z", 0.8), ("TAPER", "Z", 0.5), ("STRETCH", "Z", 0.3)],
)
def test_simple_deform_normals(bpy_module, check, mode, axis, factor, blender_version):
    bpy = bpy_module
    bpy.ops.mesh.analytic_torus_add(major_radius=1.0, minor_radius=0.3)
    obj = bpy.context.object
    obj.analytic_surface.tolerance = 2e-4
    modifier = obj.modifiers.new("SD", "SIMPLE_DEFORM")
    modifier.deform_method, modifier.deform_axis = mode, axis
    if mode in ("TWIST", "BEND"):
        modifier.angle = factor
    else:
        modifier.factor = factor
    result = _run(bpy, check, obj)
    print("\n".join(result.lines()))
    assert not result.error
    assert result.methods["ray_cast"].count > 50
    # Ray casts hit the deformed facets: within the tessellation error.
    assert not result.methods["ray_cast"].flagged
    assert result.expected < 5.0
    mesh = result.methods["mesh"]
    if check.has_float_custom_normals(obj.data):
        # Known finding (4.5+): Simple Deform leaves the float custom normals as stored, so the
        # evaluated normals are the undeformed ones; flagged, with the cause named.
        assert mesh.flagged and mesh.max > 5.0
        assert (
            len(result.notes) == 1
            and "kept the preview's float custom normals" in result.notes[0]
            and "note:" in "\n".join(result.lines())
        )
        assert check.shading_warning(obj) == check.SHADING_WARNING
    else:
        # 4.2: int16 custom normals are stored per corner frame and follow the deformation.
        assert blender_version < (4, 5, 0)
        assert not mesh.flagged and mesh.max < 0.5 and not result.notes
        assert check.shading_warning(obj) == ""


def test_no_note_and_no_warning_without_deformation(bpy_module, check):
    obj = _sphere(bpy_module, scale=(3.0, 1.0, 0.5))
    result = _run(bpy_module, check, obj)
    assert not result.notes and check.shading_warning(obj) == ""


def test_operator_reports_and_changes_nothing(bpy_module, operator_module):
    bpy = bpy_module
    obj = _sphere(bpy, scale=(3.0, 1.0, 0.5))
    before = (obj.matrix_world.copy(), len(obj.data.vertices), obj.data.vertices[0].co.copy())
    assert bpy.ops.object.analytic_check_normals(samples=50) == {"FINISHED"}
    (result,) = operator_module.last_results
    assert result.name == obj.name and result.methods["mesh"].count > 0
    assert obj.matrix_world == before[0] and len(obj.data.vertices) == before[1]
    assert obj.data.vertices[0].co == before[2]


def test_unsupported_modifier_is_reported_by_name(bpy_module, check, operator_module):
    bpy = bpy_module
    obj = _sphere(bpy)
    obj.modifiers.new("Bevel", "BEVEL")
    result = _run(bpy, check, obj)
    assert result.flagged and "'Bevel' (BEVEL) is not supported" in result.error
    assert bpy.ops.object.analytic_check_normals() == {"FINISHED"}
    assert operator_module.last_results[0].error


def test_zero_scale_is_reported(bpy_module, check):
    obj = _sphere(bpy_module, scale=(1.0, 0.0, 1.0))
    result = _run(bpy_module, check, obj)
    assert "singular" in result.error and obj.name in result.error


def test_no_analytic_objects_cancels(bpy_module):
    assert bpy_module.ops.object.analytic_check_normals() == {"CANCELLED"}


def test_menu_and_panel_entries(bpy_module, operator_module):
    bpy = bpy_module
    assert operator_module.draw_object_menu_entry in bpy.types.VIEW3D_MT_object._dyn_ui_initialize()


# -- Issue 10: no traceback, no silent wrong answer ----------------------------------------------


def test_default_teapot_is_not_flagged(bpy_module, check):
    """The first hit of a ray from outside was another part (lid over the rim): 178° 'expected'
    and FLAGGED; the teapot's 0.5 rad angle tolerance spreads its corner normals by degrees."""
    assert bpy_module.ops.mesh.analytic_teapot_add() == {"FINISHED"}
    result = _run(bpy_module, check, bpy_module.context.object, samples=200)
    assert not result.flagged, result.lines()
    assert result.methods["mesh"].count == 200 and result.expected < 30.0


def test_a_sphere_definition_on_a_cube_mesh_is_flagged(bpy_module, check):
    obj = _sphere(bpy_module, tolerance=1e-3)
    bpy_module.ops.mesh.primitive_cube_add(size=2.0)
    cube = bpy_module.context.object
    obj.data = cube.data
    bpy_module.data.objects.remove(cube)
    bpy_module.context.view_layer.update()
    result = _run(bpy_module, check, obj)
    assert result.flagged and "does not match the definition (Sphere)" in result.mismatch
    assert any("FLAGGED: the mesh does not match" in line for line in result.lines())


def test_a_mesh_left_from_a_refused_edit_is_a_mismatch(bpy_module, check):
    obj = _sphere(bpy_module, tolerance=1e-3)
    with check_suspended(bpy_module, obj):
        obj.analytic_surface.radius = 1.5  # the mesh keeps radius 1
    result = _run(bpy_module, check, obj)
    assert result.flagged and "does not match" in result.mismatch


def check_suspended(bpy, obj):
    import importlib

    module = importlib.import_module(type(obj.analytic_surface).__module__)
    return module.suspended_updates()


def test_an_empty_mesh_is_reported_not_nan(bpy_module, check):
    obj = _sphere(bpy_module)
    obj.data = bpy_module.data.meshes.new("empty")
    result = _run(bpy_module, check, obj)
    assert result.flagged and "empty mesh" in result.error
    assert "nan" not in " ".join(result.lines())


@pytest.mark.parametrize("kind", ["EMPTY", "CURVE"])
def test_a_non_mesh_flagged_analytic_is_reported(bpy_module, check, operator_module, kind):
    bpy = bpy_module
    data = None if kind == "EMPTY" else bpy.data.curves.new("curve", "CURVE")
    obj = bpy.data.objects.new("Odd", data)
    bpy.context.collection.objects.link(obj)
    obj.analytic_surface.is_analytic = True  # as a hand-edited or corrupted file may have it
    result = _run(bpy, check, obj)
    assert result.flagged and f"is a {kind.title()} object" in result.error
    assert bpy.ops.object.analytic_check_normals() == {"FINISHED"}  # used to raise
    assert operator_module.last_results[0].error == result.error
