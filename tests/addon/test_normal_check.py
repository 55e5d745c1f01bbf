"""addon/normal_check.py and its operator: verdicts on Blender 5.2 and 4.2, bad input reported.

Known, measured behaviour the check must report, not hide: Blender 4.2's ``Scene.ray_cast``
maps normals by the plain matrix (wrong under non-uniform scale), 5.2 by the inverse transpose.
"""

import importlib

import numpy as np
import pytest


@pytest.fixture
def check(addon_module):
    return importlib.import_module(addon_module.__name__ + ".addon.normal_check")


@pytest.fixture
def operator_module(addon_module):
    return importlib.import_module(addon_module.__name__ + ".addon.operators_normal_check")


def _sphere(bpy, scale=(1.0, 1.0, 1.0), tolerance=1e-4):
    bpy.ops.mesh.analytic_sphere_add(radius=1.0, location=(0.5, -1.0, 2.0),
                                     rotation=(0.3, 0.2, 0.1))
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
    assert result.methods["naive"].max < 1e-3          # the naive map is right when uniform


def test_non_uniform_scale_flags_ray_cast_on_4_2_only(bpy_module, check, blender_version):
    result = _run(bpy_module, check, _sphere(bpy_module, scale=(3.0, 1.0, 0.5)))
    print("\n".join(result.lines()))
    assert not result.error
    assert not result.methods["mesh"].flagged
    assert result.methods["naive"].max > 10.0            # what the inverse transpose avoids
    if blender_version < (4, 5, 0):
        assert result.methods["ray_cast"].flagged and result.methods["ray_cast"].max > 10.0
    else:
        assert not result.methods["ray_cast"].flagged


@pytest.mark.parametrize("mode, axis, factor", [("TWIST", "Z", 1.0), ("BEND", "Z", 0.8),
                                                 ("TAPER", "Z", 0.5), ("STRETCH", "Z", 0.3)])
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
        assert len(result.notes) == 1 and "kept the preview's float custom normals" in \
            result.notes[0] and "note:" in "\n".join(result.lines())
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
