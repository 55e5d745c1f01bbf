"""Object properties panel showing and editing an object's analytic definition.

:func:`draw_parameters` lays out a family's parameters; the panel and the Add operators' redo
panels both use it, so the two look the same.
"""

import bpy

from . import definition, operators_normal_check

#: Component labels of the coefficient vectors, drawn one field per row (Blender's own vectors
#: label their rows "Location X", "Y", "Z"; A's entries need two letters).
_COMPONENT_LABELS = {
    "quadric_diagonal": ("xx", "yy", "zz"),
    "quadric_off_diagonal": ("xy", "xz", "yz"),
}


def draw_parameters(layout, data, family):
    """Draw the parameters of ``family`` that shape the surface, reading them from ``data``.

    For a coefficient quadric, A is drawn as one aligned block of its six entries (xx, yy, zz,
    then xy, xz, yz), followed by b, c, the clip box, and "Classified as: <kind>" (or nothing if
    the coefficients cannot be classified: the error is then the status or the report). A
    surface of revolution shows its used profile points as "Point k ρ" and "z" pairs.

    Parameters
    ----------
    layout : bpy.types.UILayout
    data : AnalyticSurfaceProperties or Add operator
        Anything with the definition properties.
    family : str
        Family identifier.
    """
    quadric_kind = data.quadric_kind if family == "QUADRIC" else None
    coefficients = quadric_kind == definition.COEFFICIENTS
    classified = _classified_kind(data) if coefficients else None
    column = layout.column()
    matrix = None
    for name in definition.shown_parameters(family, quadric_kind):
        if name in _COMPONENT_LABELS:
            if matrix is None:
                matrix = column.column(align=True)
            for index, component in enumerate(_COMPONENT_LABELS[name]):
                first = name == "quadric_diagonal" and index == 0
                matrix.prop(data, name, index=index,
                            text=f"Quadratic A {component}" if first else component)
        elif name == "profile":
            _draw_profile(column, data)
        elif name == "clip_box" and coefficients:
            box = column.column()
            box.active = classified != "ELLIPSOID"  # an ellipsoid is not clipped
            box.prop(data, name)
        else:
            column.prop(data, name)
        if name == "quadric_kind" and classified is not None:
            column.label(text=f"Classified as: {definition.kind_label(classified)}", icon="INFO")


def _draw_profile(layout, data):
    """The used profile points of a surface of revolution, one aligned block per point (ρ, z).

    Only the first ``profile_points`` are drawn (the rest are kept but do not shape the
    surface); an out-of-range count draws none, and the status says why.
    """
    count = data.profile_points
    if not 2 <= count <= definition.MAX_PROFILE_POINTS:
        return
    for number in range(1, count + 1):
        point = layout.column(align=True)
        point.prop(data, "profile", index=2 * number - 2, text=f"Point {number} ρ")
        point.prop(data, "profile", index=2 * number - 1, text="z")


def _classified_kind(data):
    """The canonical kind the coefficients of ``data`` describe, or None if they are invalid."""
    values = {name: getattr(data, name) for name in definition.COEFFICIENT_PARAMETERS}
    values = {name: tuple(value) if name in definition.VECTOR_PARAMETERS else value
              for name, value in values.items()}
    try:
        return definition.classify_coefficients(values)[0]
    except ValueError:
        return None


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
        draw_parameters(layout, props, props.family)
        layout.prop(props, "tolerance")

        info = layout.column(align=True)
        info.enabled = False  # display only
        info.prop(props, "face_count")
        info.prop(props, "max_deviation")
        if props.status:
            layout.label(text=props.status, icon="ERROR")
        operators_normal_check.draw_panel_entry(layout, context.object)


classes = (OBJECT_PT_analytic_surface,)


#: Blender's own helper: registers ``classes`` in order, unregisters them in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)
