"""Object properties panel showing and editing an object's analytic definition.

:func:`draw_parameters` lays out a family's parameters; the panel and the Add operators' redo
panels both use it, so the two look the same.
"""

import re
import textwrap

import bpy
import numpy as np
from bpy.props import IntProperty

from . import definition, preview, properties
from .operators import normal_check as operators_normal_check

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
                matrix.prop(
                    data, name, index=index, text=f"Quadratic A {component}" if first else component
                )
        elif name == "profile":
            _draw_profile(column, data)
        elif name == definition.FORMULA_PARAMETERS:
            _draw_formula_parameters(column, data)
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


def _draw_formula_parameters(layout, data):
    """A formula family's named parameters: one row of name and value per parameter.

    On an object (``Object.analytic_surface``) each row has a remove button and an Add
    Parameter button follows; each value is keyed like any field there (I over it, or its
    context menu). In an Add operator's redo panel the names and values are edited in place.
    """
    on_object = isinstance(getattr(data, "id_data", None), bpy.types.Object)
    layout.label(text="Parameters")
    rows = layout.column(align=True)
    for index, item in enumerate(getattr(data, definition.FORMULA_PARAMETERS)):
        row = rows.row(align=True)
        row.prop(item, "name", text="")
        row.prop(item, "value", text="")
        if on_object:
            remove = row.operator(
                OBJECT_OT_analytic_formula_parameter_remove.bl_idname, text="", icon="X"
            )
            remove.index = index
    if on_object:
        layout.operator(OBJECT_OT_analytic_formula_parameter_add.bl_idname, icon="ADD")


#: Formula text fields of a status that names one (``formula_x: ... at column 7; ...``).
_FORMULA_ERROR = re.compile(r"^(formula(?:_[xyz])?): .*? at column (\d+)\b")

#: Characters of the text shown before and after the position of a formula error.
EXCERPT_BEFORE, EXCERPT_AFTER = 16, 24


def formula_error_excerpt(props, status):
    """Where in its text a formula error is: ``(label, column, excerpt)``, or None.

    ``excerpt`` is the text around the position with ``▶`` before the offending character
    (``…x + y*▶sinn(z)``), so the place is seen without counting columns.
    """
    match = _FORMULA_ERROR.match(status or "")
    if match is None:
        return None
    name, column = match.group(1), int(match.group(2))
    text = getattr(props, name, "")
    if not isinstance(text, str):
        return None
    position = min(column - 1, len(text))
    start, stop = max(0, position - EXCERPT_BEFORE), position + EXCERPT_AFTER
    excerpt = (
        ("…" if start > 0 else "")
        + text[start:position]
        + "▶"
        + text[position:stop]
        + ("…" if stop < len(text) else "")
    )
    return properties.parameter_label(name), column, excerpt


def _classified_kind(data):
    """The canonical kind the coefficients of ``data`` describe, or None if they are invalid."""
    values = {name: getattr(data, name) for name in definition.COEFFICIENT_PARAMETERS}
    values = {
        name: tuple(value) if name in definition.VECTOR_PARAMETERS else value
        for name, value in values.items()
    }
    try:
        return definition.classify_coefficients(values)[0]
    except ValueError:
        return None


#: Characters per line of a wrapped message when the region's width is unknown (background).
DEFAULT_WRAP_CHARACTERS = 48

#: Approximate width of one character of the UI font at UI scale 1, in pixels (for wrapping).
CHARACTER_PIXELS = 7.0


def wrap_width(context):
    """Characters per line that fit the panel's region.

    Without a region (as in background mode) it is :data:`DEFAULT_WRAP_CHARACTERS`.
    """
    region = getattr(context, "region", None)
    if region is None or not getattr(region, "width", 0):
        return DEFAULT_WRAP_CHARACTERS
    scale = bpy.context.preferences.system.ui_scale or 1.0
    return max(20, int(region.width / (CHARACTER_PIXELS * scale)) - 4)


def draw_message(layout, text, icon="ERROR", width=DEFAULT_WRAP_CHARACTERS):
    """The whole of ``text`` in a box, wrapped to ``width`` characters, ``icon`` on line one.

    Blender's labels do not wrap (a long status was cut off mid-word); one label per line does.
    Returns the box's column, for more lines below the message.
    """
    column = layout.box().column(align=True)
    for number, line in enumerate(textwrap.wrap(text, width) or [""]):
        column.label(text=line, icon=icon if number == 0 else "BLANK1")
    return column


def format_length(context, value):
    """A length in the scene's units (``0.977 mm``), as Blender's fields show lengths."""
    units = getattr(getattr(context, "scene", None), "unit_settings", None)
    if units is None or units.system == "NONE":
        return f"{value:.3g}"
    return bpy.utils.units.to_string(
        units.system, "LENGTH", value * units.scale_length, precision=3
    )


def _shown_value(props, name, value):
    """A stored value as the panel shows it: enums by label, vectors in brackets."""
    if name == "family":
        family = definition.FAMILIES.get(value)
        return family.label if family else repr(value)
    if name == "quadric_kind":
        return next(
            (label for ident, label, _ in definition.QUADRIC_KINDS if ident == value), repr(value)
        )
    if isinstance(value, (list, tuple)) or hasattr(value, "__len__") and not isinstance(value, str):
        return "(" + ", ".join(f"{float(v):g}" for v in value) + ")"
    if isinstance(value, bool) or name == "caps":
        return "on" if value else "off"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def stored_in_force(props):
    """The stored definition in force as a dict.

    It is ``{}`` if absent or not a dict (a damaged file).
    """
    stored = props.get(preview.IN_FORCE_KEY)
    if not hasattr(stored, "to_dict"):
        return {}
    return stored.to_dict()


def stored_number(props, key):
    """A stored display value as a finite float, or None if absent or not a finite number."""
    value = props.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if np.isfinite(value) else None


def stored_text(props, key):
    """A stored display text, or ``''`` if absent or not text."""
    value = props.get(key)
    return value if isinstance(value, str) else ""


def values_in_force(props):
    """The definition values that differ from the ones the mesh was built from.

    Parameters
    ----------
    props : AnalyticSurfaceProperties
        An object's ``analytic_surface``, with the values in force stored by
        ``preview.record``.

    Returns
    -------
    list of (str, str)
        (UI label, value in force as shown) per differing value; empty if nothing is stored or
        nothing differs. Stored entries that do not compare (a damaged file) are left out.
    """
    stored = stored_in_force(props)
    differing = []
    for name in properties.definition_names():
        if name not in stored:
            continue
        current, used = getattr(props, name), stored[name]
        try:
            if name == definition.FORMULA_PARAMETERS:
                current = sorted(definition.parameter_pairs(current))
                used = sorted(definition.parameter_pairs(used))
                same = current == used
                differing += (
                    []
                    if same
                    else [
                        (
                            properties.parameter_label(name),
                            ", ".join(f"{key} = {value:g}" for key, value in used) or "none",
                        )
                    ]
                )
                continue
            if name in definition.VECTOR_PARAMETERS:
                same = tuple(float(v) for v in current) == tuple(float(v) for v in used)
            elif isinstance(current, float):
                same = float(current) == float(used) or (current != current and used != used)
            else:
                same = current == type(current)(used)
            shown = _shown_value(props, name, used)
        except (TypeError, ValueError):
            continue
        if not same:
            differing.append((properties.parameter_label(name), shown))
    return differing


def draw_status(layout, context, props):
    """Draw a refused edit: the whole reason in UI terms, then the values still in force.

    For a formula the place of the error in its text is shown between the two.
    """
    column = draw_message(layout, properties.ui_text(props.status), "ERROR", wrap_width(context))
    place = formula_error_excerpt(props, props.status)
    if place is not None:
        label, column_number, excerpt = place
        column.label(text=f"{label}, column {column_number}:", icon="BLANK1")
        column.label(text=excerpt, icon="BLANK1")
    in_force = values_in_force(props)
    if in_force:
        column.separator()
        column.label(text="The mesh shows the values in force:", icon="INFO")
        for label, value in in_force:
            for line in textwrap.wrap(f"{label}: {value}", wrap_width(context) - 2):
                column.label(text=line, icon="BLANK1")


def draw_figures(layout, context, props):
    """Draw the face count, then the deviation and the tolerance in the same terms.

    Both are shown absolute and relative, so a deviation within the tolerance never looks like
    it exceeds it.
    """
    info = layout.column(align=True)
    info.enabled = False  # display only
    info.prop(props, "face_count")
    deviation = float(props.max_deviation)
    allowed = stored_number(props, preview.ALLOWED_DEVIATION_KEY) or 0.0
    tolerance = stored_in_force(props).get("tolerance")
    if (
        isinstance(tolerance, bool)
        or not isinstance(tolerance, (int, float))
        or not tolerance > 0.0
    ):
        tolerance = float(props.tolerance)
    if allowed > 0.0 and tolerance > 0.0 and np.isfinite(deviation):
        size = allowed / tolerance
        info.label(
            text=f"Deviation {format_length(context, deviation)} of "
            f"{format_length(context, allowed)} allowed"
        )
        info.label(text=f"Relative {deviation / size:.3g} of tolerance {tolerance:g}")
    else:  # a file from before the allowed deviation was stored
        info.label(text=f"Deviation {format_length(context, deviation)}")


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
        """Family, the family's parameters, tolerance, then the preview's face count and error.

        Never raises on stored data: an unknown family or quadric kind (a damaged or newer
        file) is said in the panel, and drawing goes on with what can be shown.
        """
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False  # not animatable
        obj = context.object
        props = obj.analytic_surface
        width = wrap_width(context)

        linked = preview.library_reason(obj)
        if linked:
            draw_message(layout, linked, "LIBRARY_DATA_DIRECT", width)
        layout.prop(props, "family")
        if not draw_unknown_values(layout, props, width):
            return
        draw_parameters(layout, props, props.family)
        layout.prop(props, "tolerance")
        draw_figures(layout, context, props)
        draw_object_state(layout, context, obj, width)
        operators_normal_check.draw_panel_entry(layout, obj)


def draw_unknown_values(layout, props, width):
    """Say which stored family or quadric kind is unknown (a damaged or newer file).

    Returns
    -------
    bool
        False when the family is unknown: there are no parameters to draw then.
    """
    if props.family not in definition.FAMILIES:
        draw_message(
            layout,
            (
                f"This file stores an unknown Family (value "
                f"{props.get('family')!r}): choose one above. The mesh is "
                f"kept as it is until then."
            ),
            "ERROR",
            width,
        )
        return False
    if props.family == "QUADRIC" and props.quadric_kind not in dict(
        (ident, None) for ident, _, _ in definition.QUADRIC_KINDS
    ):
        draw_message(
            layout,
            (
                f"This file stores an unknown quadric Kind (value "
                f"{props.get('quadric_kind')!r}): choose one below."
            ),
            "ERROR",
            width,
        )
    return True


def draw_object_state(layout, context, obj, width):
    """Draw what holds for the object now: shared mesh, Edit Mode, a refused edit or a note."""
    props = obj.analytic_surface
    sharing = preview.linked_duplicates(obj)
    if sharing:
        draw_message(
            layout,
            (
                f"Linked duplicate: the mesh and this definition are shared "
                f"with {len(sharing)} other object(s); an edit applies to all. "
                f"Object > Relations > Make Single User > Object & Data "
                f"separates them"
            ),
            "LINKED",
            width,
        )
    if obj.mode == "EDIT" and not props.status:
        draw_message(layout, preview.EDIT_MODE_STATUS, "INFO", width)
    if props.status:
        draw_status(layout, context, props)
    elif stored_text(props, preview.NOTE_KEY):
        draw_message(layout, stored_text(props, preview.NOTE_KEY), "INFO", width)


def _parameter_owner(context):
    """The active analytic object of a formula family, or None."""
    obj = getattr(context, "object", None)
    if obj is None or not obj.analytic_surface.is_analytic:
        return None
    family = definition.FAMILIES.get(obj.analytic_surface.family)
    return obj if family is not None and family.formula else None


def _new_parameter_name(used):
    """The first of a, b, c, ... (then p1, p2, ...) that is free and no variable's name."""
    taken = set(used) | {"x", "y", "z", "u", "v", "e"}
    for name in "abcdfghkmnpqrstw":
        if name not in taken:
            return name
    return next(f"p{n}" for n in range(1, 10**4) if f"p{n}" not in taken)


class OBJECT_OT_analytic_formula_parameter_add(bpy.types.Operator):
    """Add a named parameter to the formulas (value 1); use it in a formula by its name."""

    bl_idname = "object.analytic_formula_parameter_add"
    bl_label = "Add Parameter"
    bl_options = {"REGISTER", "UNDO", "INTERNAL"}

    @classmethod
    def poll(cls, context):
        """An editable analytic formula surface is active (not linked, not an override)."""
        obj = _parameter_owner(context)
        if obj is None or preview.library_reason(obj) or preview.override_reason(obj):
            cls.poll_message_set("Select an editable analytic formula surface")
            return False
        return True

    def execute(self, context):
        """Append a parameter with a free name and value 1, then regenerate the surface once."""
        obj = context.object
        props = obj.analytic_surface
        collection = props.formula_parameters
        if len(collection) >= definition.MAX_FORMULA_PARAMETERS:
            self.report({"ERROR"}, f"Parameters: at most {definition.MAX_FORMULA_PARAMETERS}")
            return {"CANCELLED"}
        with properties.suspended_updates():
            item = collection.add()
            item.name = _new_parameter_name(entry.name for entry in collection if entry != item)
            item.value = 1.0
            props.formula_parameter_index = len(collection) - 1
        properties.refresh(obj)
        return {"FINISHED"}


class OBJECT_OT_analytic_formula_parameter_remove(bpy.types.Operator):
    """Remove this parameter; a formula that still uses it shows an error."""

    # The surface stays as it is until the formula no longer uses the removed name.

    bl_idname = "object.analytic_formula_parameter_remove"
    bl_label = "Remove Parameter"
    bl_options = {"REGISTER", "UNDO", "INTERNAL"}

    index: IntProperty(
        name="Index",
        description="Which parameter (0-based)",
        min=0,
        options={"HIDDEN", "SKIP_SAVE"},
    )

    @classmethod
    def poll(cls, context):
        """As for adding a parameter."""
        return OBJECT_OT_analytic_formula_parameter_add.poll(context)

    def execute(self, context):
        """Remove the parameter at ``index``, then regenerate the surface once."""
        obj = context.object
        props = obj.analytic_surface
        if not 0 <= self.index < len(props.formula_parameters):
            self.report({"ERROR"}, f"Parameters: there is no parameter {self.index + 1}")
            return {"CANCELLED"}
        with properties.suspended_updates():
            props.formula_parameters.remove(self.index)
            props.formula_parameter_index = max(
                0, min(props.formula_parameter_index, len(props.formula_parameters) - 1)
            )
        properties.refresh(obj)
        return {"FINISHED"}


classes = (
    OBJECT_OT_analytic_formula_parameter_add,
    OBJECT_OT_analytic_formula_parameter_remove,
    OBJECT_PT_analytic_surface,
)


#: Blender's own helper: registers ``classes`` in order, unregisters them in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)
