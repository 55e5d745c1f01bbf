"""Object › Check Analytic Normals: compare exact normals with Blender's, report, change nothing."""

import bpy

from .. import normal_check

#: The results of the last run, for scripts and tests (the operator itself changes nothing).
last_results = []


class OBJECT_OT_analytic_check_normals(bpy.types.Operator):
    """Compare the exact normals of the selected (or all) analytic objects with Blender's."""

    # Blender's: the evaluated mesh normals and Scene.ray_cast normals; the naive transform
    # (plain 3×3 matrix) is reported for reference.

    bl_idname = "object.analytic_check_normals"
    bl_label = "Check Analytic Normals"
    bl_options = set()  # changes nothing: no undo step

    samples: bpy.props.IntProperty(
        name="Samples",
        default=normal_check.DEFAULT_SAMPLES,
        min=1,
        max=100000,
        description="Sample points per object",
    )

    @classmethod
    def poll(cls, context):
        """Any context with a scene."""
        return context.scene is not None

    def execute(self, context):
        """Check the objects, report each one's lines and a summary, keep the results."""
        objects = normal_check.analytic_objects(context)
        if not objects:
            self.report({"WARNING"}, "No analytic objects to check")
            return {"CANCELLED"}
        depsgraph = context.evaluated_depsgraph_get()
        results = normal_check.check_objects(objects, depsgraph, context.scene, self.samples)
        for result in results:
            # Not ERROR: called from a script, an ERROR report raises and hides the other objects.
            level = {"WARNING"} if result.flagged else {"INFO"}
            self.report(level, "\n".join(result.lines()))
        flagged = [r.name for r in results if r.flagged]
        summary = (
            f"Normal check: {len(flagged)} of {len(results)} object(s) flagged: "
            f"{', '.join(flagged)}"
            if flagged
            else f"Normal check: {len(results)} object(s) agree within the tessellation error"
        )
        self.report({"WARNING"} if flagged else {"INFO"}, summary)
        last_results[:] = results
        return {"FINISHED"}


def draw_object_menu_entry(self, context):
    """Appended to the 3D viewport's Object menu."""
    self.layout.operator(OBJECT_OT_analytic_check_normals.bl_idname, icon="NORMALS_FACE")


def draw_panel_entry(layout, obj):
    """The check's button in the analytic panel, and the known shading warning for ``obj``."""
    layout.operator(OBJECT_OT_analytic_check_normals.bl_idname, icon="NORMALS_FACE")
    warning = normal_check.shading_warning(obj)
    if warning:
        layout.label(text=warning, icon="ERROR")


classes = (OBJECT_OT_analytic_check_normals,)


def register():
    """Register the operator and its Object menu entry."""
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.VIEW3D_MT_object.append(draw_object_menu_entry)


def unregister():
    """Remove the menu entry and unregister the operator, in reverse order."""
    bpy.types.VIEW3D_MT_object.remove(draw_object_menu_entry)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
