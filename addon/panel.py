"""Object properties panel showing and editing an object's analytic definition."""

import bpy

from . import definition


class OBJECT_PT_analytic_surface(bpy.types.Panel):
    """Analytic surface definition of the active object (Object properties tab)."""

    bl_label = "Analytic Surface"
    bl_idname = "OBJECT_PT_analytic_surface"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        """Shown for objects created as analytic surfaces."""
        obj = context.object
        return obj is not None and obj.analytic_surface.is_analytic

    def draw(self, context):
        """Family, the family's parameters, tolerance, then the preview's face count and error."""
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False  # not animatable
        props = context.object.analytic_surface

        layout.prop(props, "family")
        column = layout.column()
        for name in definition.FAMILIES[props.family].parameters:
            if name == "clip_box" and props.quadric_kind == "ELLIPSOID":
                continue  # the ellipsoid is bounded: the core ignores its clip box
            column.prop(props, name)
        layout.prop(props, "tolerance")

        info = layout.column(align=True)
        info.enabled = False  # display only
        info.prop(props, "face_count")
        info.prop(props, "max_deviation")
        if props.status:
            layout.label(text=props.status, icon="ERROR")


classes = (OBJECT_PT_analytic_surface,)


def register():
    """Register the panel."""
    for cls in classes:
        bpy.utils.register_class(cls)


def unregister():
    """Unregister the panel."""
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
