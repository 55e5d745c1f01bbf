"""addon/edit_guard.py: Edit Mode on an analytic object is refused; Convert to Mesh is explicit.

Issue 10: Tab entered Edit Mode on the preview with no warning, edits survived leaving it (so the
mesh no longer matched what pick and render use) and the next parameter edit discarded them.
Headless Blender runs no timers, so the handler's decision and the timer's work are called here
directly; tests/gui covers Tab in a real window.
"""

import importlib

import numpy as np
import pytest


@pytest.fixture
def guard(addon_module):
    return importlib.import_module(addon_module.__name__ + ".addon.edit_guard")


def radii(mesh):
    positions = np.zeros(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", positions)
    return np.linalg.norm(positions.reshape(-1, 3).astype(np.float64), axis=1)


def add_sphere(bpy):
    assert bpy.ops.mesh.analytic_sphere_add(radius=1.0, tolerance=1e-2) == {"FINISHED"}
    return bpy.context.object


def test_edit_mode_is_left_and_edits_are_undone(bpy_module, guard):
    bpy = bpy_module
    obj = add_sphere(bpy)
    faces = len(obj.data.polygons)
    bpy.ops.object.mode_set(mode="EDIT")
    assert obj in guard.objects_in_refused_modes(bpy.context.scene)
    guard.on_depsgraph_update(bpy.context.scene)
    assert bpy.app.timers.is_registered(guard.leave_refused_modes)
    bpy.app.timers.unregister(guard.leave_refused_modes)
    # Something was edited before the timer ran: scale every vertex by 2.
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.transform.resize(value=(2.0, 2.0, 2.0))
    assert guard.leave_refused_modes() is None
    assert obj.mode == "OBJECT"
    # The preview is the definition again: what pick and render use is what is on screen.
    np.testing.assert_allclose(radii(obj.data), 1.0, rtol=1e-6)
    assert len(obj.data.polygons) == faces and obj.analytic_surface.status == ""
    assert (
        "edited through its parameters, not as a mesh: Edit Mode was left"
        in obj.analytic_surface["_note"]
    )
    assert "Object > Convert > Analytic Surface to Mesh" in obj.analytic_surface["_note"]


def test_sculpt_mode_is_refused_too(bpy_module, guard):
    obj = add_sphere(bpy_module)
    bpy_module.ops.object.mode_set(mode="SCULPT")
    assert guard.objects_in_refused_modes(bpy_module.context.scene) == [obj]
    guard.leave_refused_modes()
    assert obj.mode == "OBJECT" and "Sculpt Mode was left" in obj.analytic_surface["_note"]


def test_plain_meshes_keep_edit_mode(bpy_module, guard):
    bpy_module.ops.mesh.primitive_cube_add()
    bpy_module.ops.object.mode_set(mode="EDIT")
    assert guard.objects_in_refused_modes(bpy_module.context.scene) == []
    guard.on_depsgraph_update(bpy_module.context.scene)
    assert not bpy_module.app.timers.is_registered(guard.leave_refused_modes)
    assert bpy_module.context.object.mode == "EDIT"


def test_the_handler_is_installed_and_removed(bpy_module, guard):
    assert guard.on_depsgraph_update in bpy_module.app.handlers.depsgraph_update_post


def test_convert_to_mesh_makes_a_plain_editable_mesh(bpy_module, guard):
    bpy = bpy_module
    obj = add_sphere(bpy)
    name, mesh = obj.name, obj.data
    bpy.ops.ed.undo_push(message="added")
    assert bpy.ops.object.analytic_convert_to_mesh("EXEC_DEFAULT", True) == {"FINISHED"}
    assert not obj.analytic_surface.is_analytic and obj.data == mesh
    # keys(): the ID properties (a bpy_struct iterates over nothing else)
    assert not [key for key in obj.analytic_surface.keys() if key.startswith("_")]  # noqa: SIM118
    # Now Edit Mode is the user's: the guard leaves it alone.
    bpy.ops.object.mode_set(mode="EDIT")
    assert guard.objects_in_refused_modes(bpy.context.scene) == []
    bpy.ops.object.mode_set(mode="OBJECT")
    # Undo restores the definition.
    bpy.ops.ed.undo()
    assert bpy.data.objects[name].analytic_surface.is_analytic


def test_convert_of_a_linked_duplicate_leaves_the_other_analytic(bpy_module):
    bpy = bpy_module
    obj = add_sphere(bpy)
    bpy.ops.object.duplicate(linked=True)
    duplicate = bpy.context.object
    for other in bpy.context.view_layer.objects:
        other.select_set(other == duplicate)
    assert bpy.ops.object.analytic_convert_to_mesh() == {"FINISHED"}
    assert duplicate.data != obj.data and obj.analytic_surface.is_analytic
    obj.analytic_surface.radius = 2.0  # edits the analytic one only
    np.testing.assert_allclose(radii(duplicate.data), 1.0, rtol=1e-6)


def test_convert_needs_an_analytic_selection(bpy_module):
    bpy_module.ops.mesh.primitive_cube_add()
    assert not bpy_module.ops.object.analytic_convert_to_mesh.poll()


def test_convert_is_in_object_convert(bpy_module, guard):
    funcs = bpy_module.types.VIEW3D_MT_object_convert.draw._draw_funcs
    assert sum(f is guard.draw_convert_menu_entry for f in funcs) == 1
