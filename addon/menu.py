"""The Add › Analytic Surface submenu of the 3D viewport."""

import bpy

from . import definition, operators_add


class VIEW3D_MT_analytic_surface_add(bpy.types.Menu):
    """Add › Analytic Surface: one entry per family, the parametric ones under a "Parametric"
    heading after a separator, then the pick and render tools."""

    bl_idname = "VIEW3D_MT_analytic_surface_add"
    bl_label = "Analytic Surface"

    def draw(self, context):
        """List the Add operators in family order, then the tools."""
        layout = self.layout
        layout.operator_context = "INVOKE_REGION_WIN"
        parametric_started = False
        for operator_class in operators_add.classes:
            family = definition.FAMILIES[operator_class.surface_family]
            if family.parametric and not parametric_started:
                parametric_started = True
                layout.separator()
                layout.label(text="Parametric")
            layout.operator(operator_class.bl_idname, text=family.label, icon=family.icon)
        layout.separator()
        layout.operator("view3d.analytic_pick", icon="RESTRICT_SELECT_OFF")
        layout.operator("render.analytic_camera", icon="RENDER_STILL")


def draw_add_menu_entry(self, context):
    """Appended to ``VIEW3D_MT_add``: the entry opening the submenu."""
    self.layout.menu(VIEW3D_MT_analytic_surface_add.bl_idname, icon="SURFACE_DATA")


classes = (VIEW3D_MT_analytic_surface_add,)


def register():
    """Register the submenu and append it to Add."""
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.VIEW3D_MT_add.append(draw_add_menu_entry)


def unregister():
    """Remove the submenu from Add and unregister it."""
    bpy.types.VIEW3D_MT_add.remove(draw_add_menu_entry)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
