"""addon/__init__.py register()/unregister(): everything appears, and everything goes away."""

import addon_utils
import pytest

OPERATOR_IDS = (
    "analytic_sphere_add",
    "analytic_plane_add",
    "analytic_cylinder_add",
    "analytic_cone_add",
    "analytic_torus_add",
    "analytic_quadric_add",
)


def registered_state(bpy):
    """What the add-on adds to Blender, as plain values."""
    add_menu_draw_funcs = getattr(bpy.types.VIEW3D_MT_add.draw, "_draw_funcs", [])
    return {
        "operators": tuple(name for name in OPERATOR_IDS if hasattr(bpy.types, f"MESH_OT_{name}")),
        "object_property": "analytic_surface" in bpy.types.Object.bl_rna.properties,
        # Registered property groups are not exposed as bpy.types attributes: ask the classes.
        "property_group": any(
            cls.__name__ == "AnalyticSurfaceProperties" and cls.is_registered
            for cls in bpy.types.PropertyGroup.__subclasses__()
        ),
        "panel": hasattr(bpy.types, "OBJECT_PT_analytic_surface"),
        "menu": hasattr(bpy.types, "VIEW3D_MT_analytic_surface_add"),
        "add_menu_entries": sum(f.__name__ == "draw_add_menu_entry" for f in add_menu_draw_funcs),
        # Issue 10: pick in Object › Snap, render in Render, Convert in Object › Convert, and the
        # Edit Mode guard's handler; issue 11: the animation handlers (frame, depsgraph, load);
        # issue 13: the Analytic Boolean's (depsgraph, frame) and its property and panel.
        "other_menu_entries": sum(
            f.__name__
            in ("draw_snap_menu_entry", "draw_render_menu_entry", "draw_convert_menu_entry")
            for menu in ("VIEW3D_MT_snap", "TOPBAR_MT_render", "VIEW3D_MT_object_convert")
            for f in getattr(getattr(bpy.types, menu).draw, "_draw_funcs", [])
        ),
        "convert_operator": hasattr(bpy.types, "OBJECT_OT_analytic_convert_to_mesh"),
        "boolean": (
            "analytic_boolean" in bpy.types.Object.bl_rna.properties,
            hasattr(bpy.types, "OBJECT_OT_analytic_boolean_add"),
            hasattr(bpy.types, "OBJECT_PT_analytic_boolean"),
        ),
        "handlers": sum(
            f.__name__ == "on_depsgraph_update" for f in bpy.app.handlers.depsgraph_update_post
        )
        + sum(f.__name__ == "on_load_post" for f in bpy.app.handlers.load_post)
        + sum(f.__name__ == "on_frame_change" for f in bpy.app.handlers.frame_change_post),
    }


EVERYTHING = {
    "operators": OPERATOR_IDS,
    "object_property": True,
    "property_group": True,
    "panel": True,
    "menu": True,
    "add_menu_entries": 1,
    "other_menu_entries": 3,
    "convert_operator": True,
    "handlers": 7,
    "boolean": (True, True, True),
}
NOTHING = {
    "operators": (),
    "object_property": False,
    "property_group": False,
    "panel": False,
    "menu": False,
    "add_menu_entries": 0,
    "other_menu_entries": 0,
    "convert_operator": False,
    "handlers": 0,
    "boolean": (False, False, False),
}


@pytest.fixture
def module_name(addon_module):
    return addon_module.__name__


def test_enabled_extension_registers_everything(bpy_module, addon_module):
    assert registered_state(bpy_module) == EVERYTHING
    assert [name for name in OPERATOR_IDS if not hasattr(bpy_module.ops.mesh, name)] == []


def test_disable_removes_everything_and_enable_restores(bpy_module, module_name):
    try:
        addon_utils.disable(module_name, default_set=True)
        assert registered_state(bpy_module) == NOTHING
    finally:
        addon_utils.enable(module_name, default_set=True)
    assert registered_state(bpy_module) == EVERYTHING


def test_register_twice_after_unregister_is_clean(bpy_module, addon_module):
    """unregister() then register() again (as a reload does) leaves one menu entry, not two."""
    package = addon_module.addon
    package.unregister()
    try:
        assert registered_state(bpy_module) == NOTHING
    finally:
        package.register()
    assert registered_state(bpy_module) == EVERYTHING


def test_definition_survives_disable_and_enable(bpy_module, module_name):
    """The stored ID properties stay on the object while the add-on is off."""
    bpy_module.ops.mesh.analytic_sphere_add(radius=1.5)
    name = bpy_module.context.object.name
    try:
        addon_utils.disable(module_name, default_set=True)
    finally:
        addon_utils.enable(module_name, default_set=True)
    props = bpy_module.data.objects[name].analytic_surface
    assert (props.is_analytic, props.family, props.radius) == (True, "SPHERE", 1.5)


def test_failed_register_leaves_nothing_behind(bpy_module, addon_module, monkeypatch):
    """A module failing to register rolls back the ones registered before it."""
    package = addon_module.addon
    package.unregister()
    try:

        def failing_register():
            raise RuntimeError("menu failed")

        monkeypatch.setattr(package.menu, "register", failing_register)
        with pytest.raises(RuntimeError, match="menu failed"):
            package.register()
        assert registered_state(bpy_module) == NOTHING
    finally:
        monkeypatch.undo()
        package.register()
    assert registered_state(bpy_module) == EVERYTHING
