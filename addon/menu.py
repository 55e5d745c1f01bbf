"""Where the add-on's operators sit in Blender's menus.

- *Add › Analytic Surface* (``VIEW3D_MT_add``, after a separator, as Blender's own groups are
  separated): one Add operator per family, the parametric ones under a "Parametric" heading, and
  the *Formula* submenu: Implicit Formula, Parametric Formula, then every preset of
  ``core.formula.presets`` as its own entry (the operator with ``preset`` set); last, *Boolean*:
  an Analytic Boolean of the selected analytic objects (``object.analytic_boolean_add``, see
  ``boolean``). Only operators that add objects belong here.
- *Object › Snap › Pick on Analytic Surface* (``VIEW3D_MT_snap``, beside "Cursor to Selected"):
  the pick places the 3D cursor (or an Empty) on the exact surface, which is what that menu does.
- *Render › Render with Analytic* (``TOPBAR_MT_render``, beside Render Image): renders the
  scene with the Analytic engine as Render Image (F12) does (``render.analytic_render``).
- *Object › Convert › Analytic Surface to Mesh* (``VIEW3D_MT_object_convert``): turns the preview
  into a plain, editable mesh (see ``edit_guard``).

The check of normals adds itself to the Object menu (``operators.normal_check``).
"""

import bpy

from . import definition
from .operators import add as operators_add


class VIEW3D_MT_analytic_surface_add(bpy.types.Menu):
    """Add an analytic surface: a primitive, a parametric surface, a formula or a Boolean."""

    # Add › Analytic Surface: one entry per family, the parametric ones under a "Parametric"
    # heading after a separator, then the Formula submenu and the Boolean.

    bl_idname = "VIEW3D_MT_analytic_surface_add"
    bl_label = "Analytic Surface"

    def draw(self, context):
        """List the Add operators in family order, the formula ones in their submenu."""
        layout = self.layout
        layout.operator_context = "INVOKE_REGION_WIN"
        parametric_started = False
        for operator_class in operators_add.classes:
            family = definition.FAMILIES[operator_class.surface_family]
            if family.formula:
                continue
            if family.parametric and not parametric_started:
                parametric_started = True
                layout.separator()
                layout.label(text="Parametric")
            layout.operator(operator_class.bl_idname, text=family.label, icon=family.icon)
        layout.separator()
        layout.menu(VIEW3D_MT_analytic_formula_add.bl_idname, icon="FCURVE")
        layout.separator()
        # Made from the selection (the active object is the Base), as Bool Tool's entries are.
        layout.operator("object.analytic_boolean_add", text="Boolean", icon="MOD_BOOLEAN")


def formula_operator(family):
    """The Add operator class of a formula family."""
    return next(cls for cls in operators_add.classes if cls.surface_family == family)


class VIEW3D_MT_analytic_formula_add(bpy.types.Menu):
    """Add a surface given by a formula, or one of the formula presets."""

    # Add › Analytic Surface › Formula: Implicit Formula and Parametric Formula, then each
    # family's presets under a heading (as Blender's Add › Mesh lists primitives: one entry per
    # surface; the redo panel's Preset field switches between them afterwards).

    bl_idname = "VIEW3D_MT_analytic_formula_add"
    bl_label = "Formula"

    def draw(self, context):
        """The two formula operators, then the presets of each (``preset`` set per entry)."""
        layout = self.layout
        layout.operator_context = "INVOKE_REGION_WIN"
        families = (definition.IMPLICIT_FORMULA, definition.PARAMETRIC_FORMULA)
        for family in families:
            record = definition.FAMILIES[family]
            layout.operator(formula_operator(family).bl_idname, text=record.label, icon=record.icon)
        for family, heading in zip(
            families, ("Implicit Presets", "Parametric Presets"), strict=True
        ):
            layout.separator()
            layout.label(text=heading)
            for name in definition.presets_of(family):
                entry = layout.operator(
                    formula_operator(family).bl_idname, text=definition.PRESETS[name].label
                )
                entry.preset = name


def draw_add_menu_entry(self, context):
    """Appended to ``VIEW3D_MT_add``: a separator, then the entry opening the submenu."""
    self.layout.separator()
    self.layout.menu(VIEW3D_MT_analytic_surface_add.bl_idname, icon="SURFACE_DATA")


def draw_snap_menu_entry(self, context):
    """Appended to ``VIEW3D_MT_snap`` (Object › Snap): the pick.

    It runs in the viewport's main region, whose view builds the ray under the mouse.
    """
    layout = self.layout
    layout.separator()
    layout.operator_context = "INVOKE_REGION_WIN"
    layout.operator("view3d.analytic_pick", icon="RESTRICT_SELECT_OFF")


def draw_render_menu_entry(self, context):
    """Appended to ``TOPBAR_MT_render``: Render with Analytic.

    It runs a render job in the Render window, as Render Image runs one.
    """
    layout = self.layout
    layout.separator()
    layout.operator_context = "INVOKE_DEFAULT"
    layout.operator("render.analytic_render", icon="RENDER_STILL")


#: (menu type name, draw function) appended on register, removed on unregister.
MENU_ENTRIES = (
    ("VIEW3D_MT_add", draw_add_menu_entry),
    ("VIEW3D_MT_snap", draw_snap_menu_entry),
    ("TOPBAR_MT_render", draw_render_menu_entry),
)

classes = (VIEW3D_MT_analytic_formula_add, VIEW3D_MT_analytic_surface_add)


def register():
    """Register the submenu and append the entries to Blender's menus."""
    for cls in classes:
        bpy.utils.register_class(cls)
    for menu_name, draw in MENU_ENTRIES:
        getattr(bpy.types, menu_name).append(draw)


def unregister():
    """Remove the entries from Blender's menus and unregister the submenu."""
    for menu_name, draw in reversed(MENU_ENTRIES):
        getattr(bpy.types, menu_name).remove(draw)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
