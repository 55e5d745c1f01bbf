"""Add operators: one per family, behaving like Blender's own mesh primitives.

The parametric families (``Family.parametric``) have Add operators of the same kind; their
defaults, including the relative tolerance, are the family's own (``Family.default``).

Each operator has Blender's parameter names and defaults (``mesh.primitive_uv_sphere_add(radius=r)``
and ``mesh.analytic_sphere_add(radius=r)`` give vertices on the same sphere), a relative
``tolerance`` instead of segment counts, the usual Align/Location/Rotation options of
``AddObjectHelper``, and a redo panel (``{'REGISTER', 'UNDO'}``).

The formula families (``Family.formula``) have a ``preset`` enum (Custom, then the presets of
``core.formula.presets``): the Formula menu's preset entries call the operator with it, and the
redo panel offers it too. A preset fills the formula fields, box or domain, parameters and its
tolerance (``definition.preset_tolerance``; a tolerance the caller gave or changed in the redo
panel is kept) once (``apply_preset``); what is edited afterwards in the redo panel is kept.
The formula fields are not remembered between invocations (``SKIP_SAVE``): each Add starts
from its entry.

The operators are thin: property values → :func:`definition.build_preview` (all checks happen in
the core, *before* anything is created) → a new mesh written by :mod:`preview` → the object added by
``object_data_add``. An invalid value cancels with an error report and leaves the file unchanged.
The redo panel lays out the parameters as the Object panel does (:func:`panel.draw_parameters`):
only those of the chosen quadric kind, a coefficient quadric's matrix entries by name, and the
kind its coefficients are classified as.
"""

import bpy
import numpy as np
from bpy.props import EnumProperty, StringProperty
from bpy_extras.object_utils import AddObjectHelper, object_data_add

from .. import definition, mesh_write, panel, preview, properties
from ..properties import parameter_property, set_value, store_definition


class AnalyticAddBase(AddObjectHelper):
    """Shared ``poll`` and ``execute`` of the Add operators.

    Subclasses set :attr:`surface_family`; this mixin is never registered itself, so its
    docstring is no tooltip.
    """

    bl_options = {"REGISTER", "UNDO"}

    #: Family identifier of the surface this operator adds (a key of ``definition.FAMILIES``).
    surface_family = ""

    @classmethod
    def poll(cls, context):
        """Object Mode only.

        In Edit Mode ``object_data_add`` would join the mesh into the edited one.
        """
        if not super().poll(context):
            return False
        if context.mode != "OBJECT":
            cls.poll_message_set("Switch to Object Mode to add an analytic surface")
            return False
        return True

    def draw(self, context):
        """Redo panel: the family's parameters as in the Object panel, tolerance, placement."""
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        if definition.FAMILIES[self.surface_family].formula:
            layout.prop(self, "preset")
        panel.draw_parameters(layout, self, self.surface_family)
        layout.prop(self, "tolerance")
        for name in ("align", "location", "rotation"):
            layout.prop(self, name)

    def execute(self, context):
        """Check the definition, then create the mesh and the object carrying the definition."""
        family = definition.FAMILIES[self.surface_family]
        if family.formula:
            self.apply_preset()
        values = definition.family_values(family.identifier, self)
        # The tessellation can take seconds (a teapot at a fine tolerance): the window's cursor
        # says Blender is busy meanwhile (progress_begin is harmless without a window).
        window_manager = context.window_manager
        window_manager.progress_begin(0, 1)
        try:
            built = definition.build_preview(family.identifier, values, self.tolerance)
        except ValueError as error:
            # The formula families and the solids name the field by its label ("X(u, v):
            # unknown function 'sinn' at column 7", "Dimensions must be ..."), as do the cuts
            # of a partial primitive ("Sweep must be ..."); the others keep the identifiers
            # their scripts match.
            message = str(error)
            if (
                family.formula
                or family.identifier in definition.SOLID_FAMILIES
                or message.startswith(definition.PARTIAL_PARAMETERS)
            ):
                message = properties.ui_text(message)
            self.report({"ERROR"}, f"Cannot add {family.label}: {message}")
            return {"CANCELLED"}
        finally:
            window_manager.progress_end()
        space_data = context.space_data
        if self.align == "VIEW" and (space_data is None or space_data.type != "VIEW_3D"):
            self.report({"ERROR"}, "Align to View needs a 3D Viewport")
            return {"CANCELLED"}

        # object_data_add replaces `align` by the user preference unless `rotation` is set, so an
        # explicit align (from Python, or changed in the redo panel) would be ignored. Marking
        # rotation as set keeps it; object_data_add then computes rotation from align.
        if self.properties.is_property_set("align") and not self.properties.is_property_set(
            "rotation"
        ):
            self.rotation = self.rotation

        # Write the mesh before adding the object: with the "Enter Edit Mode" preference the new
        # object is in Edit Mode afterwards, and mesh data written then would be lost.
        # Named "Analytic <Family>" (the object takes the mesh's name), so the outliner tells
        # analytic objects from Blender's own primitives ("Torus").
        mesh = bpy.data.meshes.new(f"Analytic {family.label}")
        try:
            mesh_write.write_tessellation(mesh, built.mesh)
        except ValueError as error:  # refused arrays: a report, nothing left behind
            bpy.data.meshes.remove(mesh)
            self.report({"ERROR"}, f"Cannot add {family.label}: {error}")
            return {"CANCELLED"}
        except Exception:
            bpy.data.meshes.remove(mesh)  # leave nothing behind
            raise
        obj = object_data_add(context, mesh, operator=self)
        store_definition(obj.analytic_surface, family.identifier, values, self.tolerance)
        preview.record(obj.analytic_surface, built)
        return {"FINISHED"}

    def apply_preset(self):
        """Fill the formula fields from ``preset`` when it was just chosen.

        A preset is chosen from a Formula menu entry or in the redo panel. It is then
        remembered in ``applied_preset``, so the fields edited afterwards in the redo panel are
        kept on the next redo. "Custom" fills nothing.
        """
        if self.preset == CUSTOM or self.preset == self.applied_preset:
            return
        _family, values = definition.preset_values(self.preset)
        for name, value in values.items():
            set_value(self, name, value)
        # The preset's tolerance too (definition.PRESET_TOLERANCES), unless one was chosen:
        # given by the caller, or changed in the redo panel from the previous preset's.
        previous = (
            definition.preset_tolerance(self.applied_preset)
            if self.applied_preset in definition.PRESETS
            else None
        )
        chosen = self.properties.is_property_set("tolerance") and (
            previous is None or np.float32(self.tolerance) != np.float32(previous)
        )
        if not chosen:
            self.tolerance = definition.preset_tolerance(self.preset)
        self.applied_preset = self.preset


#: The preset item meaning "the formula fields as given".
CUSTOM = "CUSTOM"


def preset_items(family):
    """Enum items of a formula family's presets: Custom, then ``core.formula.presets``'s."""
    items = [(CUSTOM, "Custom", "The formula fields as they are")]
    for name in definition.presets_of(family):
        preset = definition.PRESETS[name]
        items.append((name, preset.label, preset.description))
    return items


def _operator_class(family_identifier, class_name, description):
    """Make the Add operator class of one family, declaring its parameters as properties."""
    family = definition.FAMILIES[family_identifier]
    annotations = {
        name: parameter_property(name, family=family, remember=not family.formula)
        for name in family.parameters
    }
    annotations["tolerance"] = parameter_property("tolerance", family=family)
    if family.formula:
        annotations["preset"] = EnumProperty(
            name="Preset",
            description=(
                "A classic surface to start from: it replaces the formula fields "
                "(Custom keeps them)"
            ),
            items=preset_items(family_identifier),
            default=CUSTOM,
            options={"SKIP_SAVE"},
        )
        annotations["applied_preset"] = StringProperty(
            name="Applied Preset",
            description="The preset the formula fields were filled from",
            default="",
            options={"HIDDEN", "SKIP_SAVE"},
        )
    return type(
        class_name,
        (AnalyticAddBase, bpy.types.Operator),
        {
            "bl_idname": f"mesh.analytic_{family_identifier.lower()}_add",
            "bl_label": f"Analytic {family.label}",
            "bl_description": description,
            "surface_family": family_identifier,
            "__annotations__": annotations,
            "__doc__": description,
        },
    )


MESH_OT_analytic_sphere_add = _operator_class(
    "SPHERE",
    "MESH_OT_analytic_sphere_add",
    "Add an analytic sphere (same shape as a UV sphere of the same radius)",
)
MESH_OT_analytic_plane_add = _operator_class(
    "PLANE",
    "MESH_OT_analytic_plane_add",
    "Add an analytic square plane in local XY",
)
MESH_OT_analytic_cylinder_add = _operator_class(
    "CYLINDER",
    "MESH_OT_analytic_cylinder_add",
    "Add an analytic cylinder along local Z",
)
MESH_OT_analytic_cone_add = _operator_class(
    "CONE",
    "MESH_OT_analytic_cone_add",
    "Add an analytic cone (or frustum) along local Z",
)
MESH_OT_analytic_torus_add = _operator_class(
    "TORUS",
    "MESH_OT_analytic_torus_add",
    "Add an analytic torus in local XY around Z",
)
MESH_OT_analytic_quadric_add = _operator_class(
    "QUADRIC",
    "MESH_OT_analytic_quadric_add",
    "Add an analytic quadric (ellipsoid, hyperboloid, paraboloid, or given by its coefficients) "
    "clipped to a box",
)
MESH_OT_analytic_parametric_sphere_add = _operator_class(
    "PARAMETRIC_SPHERE",
    "MESH_OT_analytic_parametric_sphere_add",
    "Add a parametric sphere P(u, v), adaptively tessellated (same shape as the analytic sphere)",
)
MESH_OT_analytic_parametric_torus_add = _operator_class(
    "PARAMETRIC_TORUS",
    "MESH_OT_analytic_parametric_torus_add",
    "Add a parametric torus P(u, v) in local XY around Z, adaptively tessellated",
)
MESH_OT_analytic_revolution_add = _operator_class(
    "REVOLUTION",
    "MESH_OT_analytic_revolution_add",
    "Add a surface of revolution: a smooth profile through up to 8 points (ρ, z) revolved about Z",
)
MESH_OT_analytic_teapot_add = _operator_class(
    "TEAPOT",
    "MESH_OT_analytic_teapot_add",
    "Add the Utah teapot: Newell's 32 bicubic Bézier patches, standing on local XY",
)
MESH_OT_analytic_mobius_add = _operator_class(
    "MOBIUS",
    "MESH_OT_analytic_mobius_add",
    "Add a Möbius strip around local Z (one-sided: normals flip across its twisted seam)",
)
MESH_OT_analytic_klein_bottle_add = _operator_class(
    "KLEIN_BOTTLE",
    "MESH_OT_analytic_klein_bottle_add",
    "Add a figure-8 Klein bottle around local Z (one-sided, passes through itself)",
)

MESH_OT_analytic_box_add = _operator_class(
    "BOX",
    "MESH_OT_analytic_box_add",
    "Add an analytic box of the given full dimensions (the default is Blender's default cube)",
)
MESH_OT_analytic_disc_add = _operator_class(
    "DISC",
    "MESH_OT_analytic_disc_add",
    "Add an analytic disc, or an annulus with an inner radius, in local XY facing +Z",
)
MESH_OT_analytic_superellipsoid_add = _operator_class(
    "SUPERELLIPSOID",
    "MESH_OT_analytic_superellipsoid_add",
    "Add POV-Ray's superellipsoid: rounded box to ellipsoid to pinched star, by two exponents",
)
MESH_OT_analytic_supertoroid_add = _operator_class(
    "SUPERTOROID",
    "MESH_OT_analytic_supertoroid_add",
    "Add a supertoroid: a torus whose ring and tube sections are superellipses",
)

MESH_OT_analytic_implicit_formula_add = _operator_class(
    "IMPLICIT_FORMULA",
    "MESH_OT_analytic_implicit_formula_add",
    "Add a surface F(x, y, z) = 0 of your own formula inside a box (or a preset); the text is "
    "read by the add-on's own formula parser and never run as code",
)
MESH_OT_analytic_parametric_formula_add = _operator_class(
    "PARAMETRIC_FORMULA",
    "MESH_OT_analytic_parametric_formula_add",
    "Add a parametric surface P(u, v) of your own formulas (or a preset); the texts are read by "
    "the add-on's own formula parser and never run as code",
)

#: Add operators in menu order: Blender's (Plane, Cube, Circle, ...) puts the Box after the
#: Plane and the Disc after it, the superquadrics after the Torus and Quadric.
classes = (
    MESH_OT_analytic_sphere_add,
    MESH_OT_analytic_plane_add,
    MESH_OT_analytic_box_add,
    MESH_OT_analytic_disc_add,
    MESH_OT_analytic_cylinder_add,
    MESH_OT_analytic_cone_add,
    MESH_OT_analytic_torus_add,
    MESH_OT_analytic_quadric_add,
    MESH_OT_analytic_superellipsoid_add,
    MESH_OT_analytic_supertoroid_add,
    MESH_OT_analytic_parametric_sphere_add,
    MESH_OT_analytic_parametric_torus_add,
    MESH_OT_analytic_revolution_add,
    MESH_OT_analytic_teapot_add,
    MESH_OT_analytic_mobius_add,
    MESH_OT_analytic_klein_bottle_add,
    MESH_OT_analytic_implicit_formula_add,
    MESH_OT_analytic_parametric_formula_add,
)


#: Blender's own helper: registers ``classes`` in order, unregisters them in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)
