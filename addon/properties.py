"""The analytic definition stored on an Object: ``Object.analytic_surface``.

The property group holds the family, every family's parameters (only the current family's are
used and shown), the relative tolerance, and read-only display values written by the preview
(face count, measured deviation, status). Because it is an ID property of the Object, it is saved
in the .blend, restored by undo, copied by duplicate and carried by append.

Editing a parameter from the UI or from Python calls :func:`preview.regenerate` through the update
callbacks; :func:`suspended_updates` lets code set several values and regenerate once. Every
parameter and the tolerance are animatable (not the family, see its declaration, nor the formula
texts: Blender has no F-Curves for text; a formula's named parameters are, item by item); keyed and
driven values reach the preview through :mod:`animation`'s handlers, since animation does not
run update callbacks.
"""

import contextlib
import re
import traceback

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    FloatVectorProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

from ..core.tolerances import SUPERELLIPSOID_EXPONENT_RANGE
from . import definition, preview

#: Nesting depth of :func:`suspended_updates`; update callbacks do nothing while it is > 0.
_suspended_depth = 0


@contextlib.contextmanager
def suspended_updates():
    """Set several definition values without regenerating after each one.

    Examples
    --------
    >>> with suspended_updates():
    ...     obj.analytic_surface.radius1 = 2.0
    ...     obj.analytic_surface.depth = 3.0
    >>> preview.regenerate(obj)
    """
    global _suspended_depth
    _suspended_depth += 1
    try:
        yield
    finally:
        _suspended_depth -= 1


def _on_definition_edit(self, context):
    """Update callback of every definition property: regenerate the owner's preview mesh.

    Never raises: an invalid definition keeps the old mesh and shows its error as the status
    (done by :func:`preview.regenerate`); an unexpected failure is printed and shown as well.
    """
    if _suspended_depth or not self.is_analytic:
        return
    obj = self.id_data
    if preview.library_reason(obj):
        return  # linked from a library: nothing may be written (see preview.library_reason)
    if preview.override_reason(obj):
        restore_from_library(obj)
        preview.set_status(self, preview.override_reason(obj))
        return
    try:
        # Linked duplicates (Alt+D) share the definition as they share the mesh: the edit is
        # theirs too (preview.linked_duplicates).
        sharing = preview.linked_duplicates(obj)
        if sharing:
            with suspended_updates():
                for other in sharing:
                    copy_definition(self, other.analytic_surface)
        preview.regenerate(obj, sharing)
    except Exception as error:  # an update callback must not raise into Blender's UI code
        traceback.print_exc()
        preview.set_status(self, f"Internal error: {error}")


def refresh(obj):
    """Regenerate ``obj`` as an edit of its definition would.

    For changes made with updates suspended, such as adding or removing a formula parameter.
    """
    _on_definition_edit(obj.analytic_surface, bpy.context)


def valid_values_for(family, values):
    """``values`` with the ones invalid for ``family`` replaced by that family's defaults.

    A value is taken as invalid when the family's check names it (the checks start their
    message with the parameter at fault, e.g. "radius must exceed 1.25" for a Klein bottle,
    "half_width must be less than radius" for a Möbius strip); it is replaced and the check
    run again, until the values pass or every parameter has its default.

    Parameters
    ----------
    family : str
        Family identifier.
    values : dict
        Its parameter values by name (see ``definition.family_values``).

    Returns
    -------
    values : dict
        Valid for the family (the defaults themselves are valid).
    replaced : list of (name, old value, default)
        In the order they were replaced.
    """
    record = definition.FAMILIES[family]
    values, replaced = dict(values), []
    for _ in range(len(record.parameters) + 1):
        try:
            definition.surface_from_values(family, values)
            return values, replaced
        except ValueError as error:
            message = str(error)
        named = [
            name
            for name in record.parameters
            if re.match(rf"{re.escape(name)}\b", message) and values[name] != record.default(name)
        ]
        todo = named[:1] or [
            name for name in record.parameters if values[name] != record.default(name)
        ]
        if not todo:
            break
        for name in todo:
            replaced.append((name, values[name], record.default(name)))
            values[name] = record.default(name)
    return values, replaced


def _on_family_edit(self, context):
    """Update callback of ``family``: keep the values valid for the new family, then regenerate.

    The others take the new family's defaults (a sphere's radius 1 is no Klein bottle's).

    Which values were replaced is kept as the note the panel shows until the next edit.
    """
    if _suspended_depth or not self.is_analytic or self.family not in definition.FAMILIES:
        _on_definition_edit(self, context)
        return
    obj = self.id_data
    if preview.library_reason(obj) or preview.override_reason(obj):
        _on_definition_edit(self, context)
        return
    values, replaced = valid_values_for(self.family, definition.family_values(self.family, self))
    with suspended_updates():
        for name, _old, default in replaced:
            set_value(self, name, default)
    _on_definition_edit(self, context)
    if replaced and not self.status:
        label = definition.FAMILIES[self.family].label
        self[preview.NOTE_KEY] = "; ".join(
            f"{parameter_label(name)} {_plain(old)} is not valid for a {label}: its default "
            f"{_plain(default)} is used"
            for name, old, default in replaced
        )


def _plain(value):
    """A parameter value as a note shows it.

    Numbers with %g, vectors in brackets, formula parameters as ``(a = 1, b = 2)``.
    """
    if isinstance(value, (tuple, list)) and all(isinstance(v, (tuple, list)) for v in value):
        return "(" + ", ".join(f"{name} = {float(v):g}" for name, v in value) + ")"
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(f"{float(v):g}" for v in value) + ")"
    return f"{value:g}" if isinstance(value, float) else str(value)


# Factories shared with the Add operators, so both use the same names, defaults and limits.


def parameter_property(name, update=None, family=None, animatable=False, remember=True):
    """Return the bpy property declaring definition parameter ``name``.

    Sizes have only a *soft* minimum of 0 (the profile count soft limits 2..8): a negative, zero
    or NaN value reaches the checks, which refuse it with a message naming the parameter (a hard
    minimum would silently clamp it). The property group's parameters are animatable (keyframes,
    drivers): animation does not run update callbacks, so :mod:`animation`'s frame and depsgraph
    handlers regenerate the preview when an evaluated value changes. The Add operators'
    properties are not (an operator's settings have no animation).

    Parameters
    ----------
    name : str
        A parameter name of :data:`definition.DEFAULTS`, or ``'tolerance'``.
    update : callable, optional
        Update callback (property groups use it; operators do not).
    family : definition.Family, optional
        Whose defaults to use (``Family.default``); the Add operators pass theirs, the property
        group uses :data:`definition.DEFAULTS` (its values are always written by the operator).
    animatable : bool, optional
        Declare it animatable (``options={'ANIMATABLE'}``): keyframes and drivers.
    remember : bool, optional
        False for an Add operator property that starts from its default at every invocation
        (``'SKIP_SAVE'``) instead of the last value used: the formula fields, which the
        Formula menu's preset entries fill.
    """
    extra = {
        "options": ({"ANIMATABLE"} if animatable else set())
        | (set() if remember else {"SKIP_SAVE"})
    }
    if name == definition.FORMULA_PARAMETERS:
        return formula_parameters_property(extra["options"] - {"ANIMATABLE"})
    if update is not None:
        extra["update"] = update
    default = definition.DEFAULTS.get(name) if family is None else family.default(name)
    if name == "tolerance":
        return _tolerance_property(
            definition.DEFAULT_TOLERANCE if family is None else default, extra
        )
    return _BUILDERS.get(name, _length_property)(name, default, extra)


def _tolerance_property(default, extra):
    """The ``tolerance`` property (a relative tolerance, no unit)."""
    return FloatProperty(
        name="Tolerance",
        description=(
            "Largest allowed distance from the preview mesh to the surface, as a fraction of "
            "the surface's size (its largest half-extent, e.g. the radius of a sphere). "
            "Smaller values cost time and faces: each halving roughly doubles them (a teapot "
            "or Klein bottle at 1e-4 takes many seconds)"
        ),
        default=default,
        soft_min=definition.MIN_TOLERANCE,
        soft_max=definition.MAX_TOLERANCE,
        step=0.01,
        precision=5,
        **extra,
    )


def _length_vector(label, description, default, extra, **limits):
    """A vector of three lengths along local X, Y, Z (``XYZ_LENGTH``), with optional ``limits``."""
    return FloatVectorProperty(
        name=label,
        description=description,
        size=3,
        default=default,
        subtype="XYZ_LENGTH",
        unit="LENGTH",
        **limits,
        **extra,
    )


def _quadric_property(name, default, extra):
    """``quadric_kind``, and the ``semi_axes`` and ``clip_box`` lengths."""
    if name == "quadric_kind":
        return EnumProperty(
            name="Kind",
            description="Which quadric surface, or Coefficients of a general one",
            items=definition.QUADRIC_KINDS,
            default=default,
            **extra,
        )
    label, description = {
        "semi_axes": (
            "Semi Axes",
            "Semi-axes a, b, c of the quadric or superellipsoid along local X, Y, Z",
        ),
        "clip_box": (
            "Clip Box",
            (
                "Half-extents of the box the quadric is clipped to: the local box for a named "
                "kind; for Coefficients, a box along the quadric's principal axes centred "
                "on its centre (a paraboloid's vertex), Z along a hyperboloid's or "
                "paraboloid's axis, X along the longer transverse semi-axis (for a saddle, "
                "the one curving toward its normal). An ellipsoid is not clipped"
            ),
        ),
    }[name]
    return _length_vector(label, description, default, extra, soft_min=0.0)


def _coefficient_property(name, default, extra):
    """A quadric coefficient of F = xᵀAx + b·x + c (``definition.COEFFICIENT_PARAMETERS``)."""
    # Coefficients, not lengths: any sign, no unit. Blender stores them as float32.
    label, description = {
        "quadric_diagonal": (
            "Quadratic A",
            (
                "Diagonal entries A_xx, A_yy, A_zz of the symmetric matrix A in "
                "F = xᵀAx + b·x + c (the coefficients of x², y², z²)"
            ),
        ),
        "quadric_off_diagonal": (
            "Quadratic A (Mixed)",
            (
                "Off-diagonal entries A_xy, A_xz, A_yz of the symmetric matrix A in "
                "F = xᵀAx + b·x + c; each appears twice, so the x·y term of F is 2·A_xy·x·y"
            ),
        ),
        "quadric_linear": ("Linear b", "Linear coefficients b in F = xᵀAx + b·x + c"),
        "quadric_constant": ("Constant c", "Constant c in F = xᵀAx + b·x + c"),
    }[name]
    if name == "quadric_constant":
        return FloatProperty(
            name=label, description=description, default=default, step=10, precision=4, **extra
        )
    return FloatVectorProperty(
        name=label,
        description=description,
        size=3,
        default=default,
        subtype="XYZ" if name == "quadric_linear" else "NONE",
        step=10,
        precision=4,
        **extra,
    )


def _formula_property(name, default, extra):
    """A formula text, or a corner of the implicit formula's box."""
    if name in definition.FORMULA_TEXTS:
        # No maxlen: Blender would cut a longer text silently (another formula); the formula
        # language refuses a text over its length limit with a message instead.
        label, description = {
            "formula": (
                "Formula",
                (
                    "F(x, y, z) in the formula language: the surface is F = 0 inside the box, "
                    "F < 0 inside. Functions: sin cos tan asin acos atan atan2 sinh cosh tanh exp "
                    "log log2 log10 sqrt cbrt abs sign min max clamp hypot floor ceil mod pow "
                    "select; constants pi e tau; ^ or ** for powers; the parameters below by name"
                ),
            ),
            "formula_x": ("X(u, v)", "X coordinate of P(u, v) in the formula language"),
            "formula_y": ("Y(u, v)", "Y coordinate of P(u, v) in the formula language"),
            "formula_z": ("Z(u, v)", "Z coordinate of P(u, v) in the formula language"),
        }[name]
        # Not animatable whatever is asked: Blender has no F-Curves for text.
        extra["options"] = extra["options"] - {"ANIMATABLE"}
        return StringProperty(name=label, description=description, default=default, **extra)
    label, description = {
        "box_min": ("Box Min", "Lowest corner of the box the surface F = 0 is cut to"),
        "box_max": ("Box Max", "Highest corner of the box the surface F = 0 is cut to"),
    }[name]
    return _length_vector(label, description, default, extra)


def _domain_property(name, default, extra):
    """A parametric formula's ``domain_u``/``domain_v`` range or ``periodic_u``/``periodic_v``."""
    if name in ("domain_u", "domain_v"):
        letter = name[-1]
        return FloatVectorProperty(
            name=f"{letter.upper()} Range",
            description=f"Smallest and largest {letter} of P(u, v)",
            size=2,
            default=default,
            subtype="NONE",
            **extra,
        )
    letter = name[-1]
    return BoolProperty(
        name=f"Periodic {letter.upper()}",
        description=(
            f"The sides at the smallest and largest {letter} are glued (a closed "
            f"surface there); checked by evaluating P along them"
            + (
                "; glued with v reversed, as in a Möbius strip, is recognised"
                if letter == "u"
                else ""
            )
        ),
        default=default,
        **extra,
    )


def _revolution_property(name, default, extra):
    """The surface of revolution's ``profile_points`` count and ``profile``."""
    if name == "profile_points":
        return IntProperty(
            name="Profile Points",
            description=(
                f"Number of profile points (ρ, z) used, 2 to "
                f"{definition.MAX_PROFILE_POINTS}; the others are kept"
            ),
            default=default,
            soft_min=2,
            soft_max=definition.MAX_PROFILE_POINTS,
            **extra,
        )
    return FloatVectorProperty(
        name="Profile",
        description=(
            "Profile points (ρ, z), bottom to top: distance from the Z axis and height. A "
            "smooth (Catmull-Rom) curve through them is revolved about Z; ρ = 0 at an end "
            "closes the surface there"
        ),
        size=2 * definition.MAX_PROFILE_POINTS,
        default=default,
        subtype="NONE",
        unit="LENGTH",
        **extra,
    )


def _solid_property(name, default, extra):
    """The solids' ``caps``, the box's ``dimensions``, the superquadric exponents."""
    if name == "caps":
        return BoolProperty(
            name="Caps", description="Close the ends with flat disks", default=default, **extra
        )
    if name == "dimensions":
        description = (
            "Full size of the box along local X, Y, Z (Blender's default cube is 2 × 2 × 2)"
        )
        return _length_vector("Dimensions", description, default, extra, soft_min=0.0)
    low, high = SUPERELLIPSOID_EXPONENT_RANGE
    label, description = {
        "exponent_e": (
            "Exponent E",
            "East-west exponent e (the section in local XY): 1 "
            "round, toward 0 square, 2 a diamond, above 2 pinched",
        ),
        "exponent_n": (
            "Exponent N",
            "North-south exponent n (the section along local Z): "
            "1 round, toward 0 square, 2 a diamond, above 2 pinched",
        ),
    }[name]
    return FloatProperty(
        name=label,
        description=f"{description} ({low:g} to {high:g})",
        default=default,
        soft_min=low,
        soft_max=high,
        step=10,
        precision=3,
        **extra,
    )


def _partial_property(name, default, extra):
    """The partial shapes' ``sweep_angle`` and ``height_range``."""
    if name == "sweep_angle":
        return FloatProperty(
            name="Sweep",
            description="Azimuth kept, from local +X toward +Y (360° keeps the "
            "whole shape; less leaves an open sector, as PBRT's phimax)",
            default=default,
            soft_min=0.0,
            soft_max=definition.FULL_TURN,
            subtype="ANGLE",
            unit="ROTATION",
            **extra,
        )
    return FloatVectorProperty(
        name="Height Range",
        description="Band of height kept, as fractions from the "
        "bottom (0) to the top (1) of the shape; (0, 1) keeps all of it",
        size=2,
        default=default,
        soft_min=0.0,
        soft_max=1.0,
        subtype="NONE",
        step=5,
        precision=3,
        **extra,
    )


def _length_property(name, default, extra):
    """A length (radius, size, depth ...): soft minimum 0, unit LENGTH."""
    label, description = {
        "radius": ("Radius", "Radius"),
        "inner_radius": ("Inner Radius", "Radius of the hole in the disc (0: a full disc)"),
        "half_width": (
            "Half Width",
            ("Half the width of the Möbius strip, across its centre circle (less than the radius)"),
        ),
        "height": (
            "Height",
            (
                f"Height of the teapot along local Z (Newell's Utah teapot, "
                f"{definition.TEAPOT_HEIGHT} tall as given, scaled uniformly; it stands on z = 0)"
            ),
        ),
        "size": ("Size", "Edge length of the square plane"),
        "depth": ("Depth", "Height along local Z"),
        "radius1": ("Radius 1", "Radius of the base circle (bottom, z = -depth/2)"),
        "radius2": ("Radius 2", "Radius of the top circle (z = depth/2)"),
        "major_radius": ("Major Radius", "Distance from the torus center to the tube center"),
        "minor_radius": ("Minor Radius", "Radius of the torus tube"),
    }[name]
    return FloatProperty(
        name=label,
        description=description,
        default=default,
        soft_min=0.0,
        subtype="DISTANCE",
        unit="LENGTH",
        **extra,
    )


#: The builder of each definition parameter's property; any other name is a length.
_BUILDERS = {
    **dict.fromkeys(("quadric_kind", "semi_axes", "clip_box"), _quadric_property),
    **dict.fromkeys(definition.COEFFICIENT_PARAMETERS, _coefficient_property),
    **dict.fromkeys((*definition.FORMULA_TEXTS, "box_min", "box_max"), _formula_property),
    **dict.fromkeys(("domain_u", "domain_v", "periodic_u", "periodic_v"), _domain_property),
    **dict.fromkeys(("profile_points", "profile"), _revolution_property),
    **dict.fromkeys(("caps", "dimensions", "exponent_e", "exponent_n"), _solid_property),
    **dict.fromkeys(("sweep_angle", "height_range"), _partial_property),
}


def _stored(key, default):
    """Getter of a read-only display value kept as an ID property under ``key``.

    A stored value of another type (a damaged file) reads as ``default``: a getter that
    returned it would raise inside Blender's drawing on every redraw.
    """
    kind = type(default)

    def getter(self):
        value = self.get(key, default)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        return value if isinstance(value, kind) and not isinstance(value, bool) else default

    return getter


def _parameter(name):
    """A definition parameter of the property group: animatable, regenerating when edited."""
    return parameter_property(name, _on_definition_edit, animatable=True)


def _on_formula_parameter_edit(self, context):
    """Update callback of a named formula parameter: regenerate the object that owns it.

    The same item type serves the Add operators' parameters, which belong to no object.
    """
    obj = self.id_data
    if isinstance(obj, bpy.types.Object) and obj.analytic_surface.is_analytic:
        _on_definition_edit(obj.analytic_surface, context)


class AnalyticFormulaParameter(bpy.types.PropertyGroup):
    """One named parameter of a formula surface: a name the formulas use and its value.

    The value is an ordinary animatable float: keyframes (I over the field), drivers and the
    Graph Editor work on it as on any parameter (data path
    ``analytic_surface.formula_parameters[i].value``).
    """

    name: StringProperty(
        name="Name",
        description="Name by which the formulas use this parameter",
        default="a",
        options=set(),
        update=_on_formula_parameter_edit,
    )
    value: FloatProperty(
        name="Value",
        description="Value of the parameter",
        default=1.0,
        options={"ANIMATABLE"},
        update=_on_formula_parameter_edit,
    )


def formula_parameters_property(options=frozenset()):
    """The collection of named parameters (property group and Add operators).

    The collection itself is not animatable; each item's ``value`` is.
    """
    return CollectionProperty(
        type=AnalyticFormulaParameter,
        name="Parameters",
        description="Named parameters the formulas use, each with a value that can be keyed",
        options=set(options),
    )


class AnalyticSurfaceProperties(bpy.types.PropertyGroup):
    """Analytic definition of an Object: family, parameters, tolerance and display values."""

    is_analytic: BoolProperty(
        name="Analytic Surface",
        description="This object's mesh is the preview of an analytic surface",
        default=False,
        options={"HIDDEN"},
    )
    family: EnumProperty(
        name="Family",
        description="Kind of analytic surface",
        items=[
            (f.identifier, f.label, f"Analytic {f.label.lower()}", f.icon, index)
            for index, f in enumerate(definition.FAMILIES.values())
        ],
        default="SPHERE",
        # Not animatable, deliberately: a family switch carries over the values valid for the
        # new family and gives the others its defaults (_on_family_edit), and animation never
        # runs update callbacks, so a keyed family would jump to parameter values that may not
        # fit it. The parameters, booleans and the quadric kind included, are animatable.
        options=set(),
        update=_on_family_edit,
    )
    radius: _parameter("radius")
    size: _parameter("size")
    depth: _parameter("depth")
    caps: _parameter("caps")
    radius1: _parameter("radius1")
    radius2: _parameter("radius2")
    major_radius: _parameter("major_radius")
    minor_radius: _parameter("minor_radius")
    quadric_kind: _parameter("quadric_kind")
    semi_axes: _parameter("semi_axes")
    quadric_diagonal: _parameter("quadric_diagonal")
    quadric_off_diagonal: _parameter("quadric_off_diagonal")
    quadric_linear: _parameter("quadric_linear")
    quadric_constant: _parameter("quadric_constant")
    clip_box: _parameter("clip_box")
    half_width: _parameter("half_width")
    height: _parameter("height")
    profile_points: _parameter("profile_points")
    profile: _parameter("profile")
    formula: _parameter("formula")
    box_min: _parameter("box_min")
    box_max: _parameter("box_max")
    formula_x: _parameter("formula_x")
    formula_y: _parameter("formula_y")
    formula_z: _parameter("formula_z")
    domain_u: _parameter("domain_u")
    domain_v: _parameter("domain_v")
    periodic_u: _parameter("periodic_u")
    periodic_v: _parameter("periodic_v")
    formula_parameters: formula_parameters_property()
    dimensions: _parameter("dimensions")
    inner_radius: _parameter("inner_radius")
    exponent_e: _parameter("exponent_e")
    exponent_n: _parameter("exponent_n")
    sweep_angle: _parameter("sweep_angle")
    height_range: _parameter("height_range")
    #: Active row of the parameter list in the panel (not part of the definition).
    formula_parameter_index: IntProperty(name="Active Parameter", default=0, min=0, options=set())
    tolerance: _parameter("tolerance")

    # Read-only display values (getter only), written by preview.regenerate; not animatable
    # (no keyframe on a measured figure).
    face_count: IntProperty(
        name="Faces",
        description="Number of faces of the preview mesh",
        get=_stored(preview.FACE_COUNT_KEY, 0),
        options=set(),
    )
    max_deviation: FloatProperty(
        name="Largest Deviation",
        description="Measured largest distance from the preview mesh to the surface (local units)",
        get=_stored(preview.MAX_DEVIATION_KEY, 0.0),
        subtype="DISTANCE",
        unit="LENGTH",
        precision=6,
        options=set(),
    )
    status: StringProperty(
        name="Status",
        description="Why the last edit was not applied; empty when the preview is up to date",
        get=_stored(preview.STATUS_KEY, ""),
        options=set(),
    )


def parameter_label(name):
    """The UI label of a definition property (``'minor_radius'`` → ``'Minor Radius'``)."""
    properties = AnalyticSurfaceProperties.bl_rna.properties
    return properties[name].name if name in properties else name


def ui_text(message):
    """A status message with the internal parameter names replaced by their UI labels.

    The checks name parameters by identifier (``minor_radius must be ...``), which is what a
    script needs (the stored status keeps them); the panel shows the labels the user sees
    beside the fields (``Minor Radius must be ...``). Identifiers with an underscore or a digit
    are replaced wherever they stand as words; plain words (``radius``, ``size``, ``height``)
    only where they start the message or a clause, or follow "than", so ordinary words in the
    text stay as they are.
    """
    names = sorted(definition_names(), key=len, reverse=True)
    special = [n for n in names if "_" in n or any(c.isdigit() for c in n)]
    plain = [n for n in names if n not in special]
    if special:
        message = re.sub(
            r"\b(" + "|".join(map(re.escape, special)) + r")\b",
            lambda match: parameter_label(match.group(1)),
            message,
        )
    message = re.sub(
        r"(^|: |; |than )(" + "|".join(map(re.escape, plain)) + r")\b",
        lambda match: match.group(1) + parameter_label(match.group(2)),
        message,
    )
    return message


def definition_names():
    """Names of the stored definition: ``family``, every parameter and ``tolerance``."""
    return ("family", *definition.DEFAULTS, "tolerance")


def set_value(props, name, value):
    """Set one definition value of a property group or Add operator.

    No update runs while :func:`suspended_updates` is active.

    Parameters
    ----------
    props : AnalyticSurfaceProperties or bpy.types.Operator
        Where the value is set.
    name : str
        A definition name (see :func:`definition_names`).
    value : object
        The value; the formula parameters take (name, value) pairs (or the items of another
        collection) and replace the whole collection, keeping it when the pairs are equal.
    """
    if name == definition.FORMULA_PARAMETERS:
        pairs = definition.parameter_pairs(value)
        collection = getattr(props, name)
        if definition.parameter_pairs(collection) == pairs:
            return  # unchanged: keep the items (and the F-Curves that address them)
        collection.clear()
        for key, number in pairs:
            item = collection.add()
            item.name, item.value = key, number
        return
    setattr(props, name, value)


def copy_definition(source, target):
    """Set every definition value of property group ``target`` to ``source``'s (no update)."""
    with suspended_updates():
        for name in definition_names():
            value = getattr(source, name)
            set_value(target, name, tuple(value) if name in definition.VECTOR_PARAMETERS else value)


def restore_from_library(obj):
    """Give a library override back its library's definition (see ``preview.override_reason``).

    Python can set the non-overridable definition of an override (the UI greys it out); the
    value would be lost on reload, so it is put back at once and the mesh is left as it is.
    """
    reference = obj.override_library.reference if obj.override_library is not None else None
    if reference is None or not hasattr(reference, "analytic_surface"):
        return
    copy_definition(reference.analytic_surface, obj.analytic_surface)


def store_definition(props, family, values, tolerance):
    """Write a definition into a property group without regenerating.

    Parameters
    ----------
    props : AnalyticSurfaceProperties
        Target, e.g. ``obj.analytic_surface``.
    family : str
        Family identifier.
    values : mapping
        The family's parameter values by name.
    tolerance : float
        Relative tolerance.
    """
    with suspended_updates():
        props.is_analytic = True
        props.family = family
        for name, value in values.items():
            set_value(props, name, value)
        props.tolerance = tolerance


classes = (AnalyticFormulaParameter, AnalyticSurfaceProperties)


def register():
    """Register the property group and add ``Object.analytic_surface``."""
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Object.analytic_surface = PointerProperty(
        type=AnalyticSurfaceProperties,
        name="Analytic Surface",
        description="Analytic definition this object's mesh previews",
    )


def unregister():
    """Remove ``Object.analytic_surface`` and unregister the property group."""
    del bpy.types.Object.analytic_surface
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
