"""Analytic Boolean objects: exact union, intersection and difference of analytic objects.

An *Analytic Boolean* is a mesh object whose ``Object.analytic_boolean`` names its operands the
way Blender's Boolean modifier does: an **Operation** (Intersect, Union, Difference, in the
modifier's order), a **Base** object (the modifier's own object) and an **Object** or a
**Collection** operand (``operand_type``). Its exact solid is ``core.Intersection``,
``core.Union`` or ``core.Difference`` of the operands' world-space surfaces (the core's interval
logic along each ray, ``core/csg/``), so pick, the render engine and the normal check see the
exact CSG surface; its mesh is only the preview, built by ``core.tessellation.tessellate`` on
the tree (one implicit formula of the primitives meshed by the interval octree) in the
Boolean's own frame, within ``tolerance`` of the solid's size, the deviation measured.

Frames: the result lies where its operands lie in the world. The Boolean object's own transform
is only the frame its preview mesh is written in; the Add operator parents the operands to it
(keeping their world placement), so moving the Boolean moves the solid, as moving a base object
moves its Boolean modifier's result. A transform of the Boolean alone (its operands not its
children) regenerates the preview in the new frame.

What the user sees, as Blender's Boolean workflow does: the Add operator hides the operands from
renders and shows them as wire in the viewport. Objects that are operands of a Boolean shown in
the view layer are left out of the pick's scene (the Boolean's surface is what is seen there).
Edits of an operand (its definition, its transform, a keyframe) change its key
(:func:`solid_key`); the depsgraph and frame handlers regenerate every Boolean whose key changed.
Booleans nest (an operand may be a Boolean); a Boolean among its own operands, directly or
through others, is refused with the chain named (:func:`world_solid`), and the pointer fields
offer no object that would close a cycle.

Operands must be closed solids (``core.Sphere``, capped ``Cylinder``/``Cone``, ``Torus``, an
ellipsoid ``Quadric``, ...). An open surface (the Plane family's square, an uncapped cylinder, a
parametric patch set) is refused with a message naming it; an operand with a Simple Deform is
intersected exactly but cannot be meshed as one formula, so its Boolean says so in its status.
"""

import time
import traceback

import bpy
import numpy as np
from bpy.app.handlers import persistent
from bpy.props import (
    BoolProperty,
    EnumProperty,
    FloatProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)

from .. import core
from ..core.csg.crossings import check_solid
from ..core.tessellation import tessellate
from . import animation, definition, handlers, mesh_write, preview, world_surface

#: Operations as enum items, in the order and with the names of Blender's Boolean modifier.
OPERATIONS = (
    ("INTERSECT", "Intersect", "Keep the part of the Base inside every operand"),
    ("UNION", "Union", "Combine the Base and the operands into one solid"),
    ("DIFFERENCE", "Difference", "Subtract the operands from the Base"),
)

#: Operand kinds, as the Boolean modifier's Operand Type.
OPERAND_TYPES = (
    ("OBJECT", "Object", "One analytic object is the operand"),
    (
        "COLLECTION",
        "Collection",
        "Every analytic object of a collection (and its children) is an operand",
    ),
)

#: Core node of each operation.
_NODES = {"INTERSECT": core.Intersection, "UNION": core.Union, "DIFFERENCE": core.Difference}

#: Default relative tolerance of the preview, as the implicit formula family's (the preview is
#: meshed by the same interval octree).
DEFAULT_TOLERANCE = 5e-3

#: ID-property keys of what the preview stores beside ``preview``'s display keys.
BUILT_KEY = "_built_key"  #: repr of the :func:`solid_key` the mesh was built from
OPEN_EDGES_KEY = "_open_edges"  #: edges of the preview on one face only (0: watertight)
SECONDS_KEY = "_seconds"  #: CPU seconds of the last tessellation

#: Status of a Boolean whose operands are not chosen yet.
NO_OPERANDS = "Choose a Base and an operand (Object or Collection) to combine"


def is_boolean(obj):
    """True for an Analytic Boolean mesh object."""
    return obj is not None and obj.type == "MESH" and obj.analytic_boolean.is_boolean


def is_analytic_object(obj):
    """True for any object with an exact analytic surface: a definition or a Boolean."""
    return (
        obj is not None
        and obj.type == "MESH"
        and (obj.analytic_surface.is_analytic or obj.analytic_boolean.is_boolean)
    )


def operand_objects(obj):
    """The operands of a Boolean in order: its Base, then its Object or its Collection's objects.

    The Boolean itself and repeats are left out; objects of other types are kept (the build
    refuses them by name).

    Returns
    -------
    list of bpy.types.Object
    """
    props = obj.analytic_boolean
    found = [props.base] if props.base is not None else []
    if props.operand_type == "OBJECT":
        found += [props.operand] if props.operand is not None else []
    elif props.collection is not None:
        found += sorted(props.collection.all_objects, key=lambda other: other.name)
    unique = []
    for other in found:
        if other != obj and other not in unique:
            unique.append(other)
    return unique


def uses(obj, other):
    """True if Boolean ``obj`` has ``other`` among its operands, directly or through Booleans."""
    seen, pending = set(), [obj]
    while pending:
        current = pending.pop()
        if current.name in seen or not is_boolean(current):
            continue
        seen.add(current.name)
        for operand in operand_objects(current):
            if operand == other:
                return True
            pending.append(operand)
    return False


def consumed_operands(objects):
    """Names of the objects that are operands of the Booleans among ``objects``."""
    return {operand.name for obj in objects if is_boolean(obj) for operand in operand_objects(obj)}


def _world_matrix(obj, depsgraph):
    """The evaluated world matrix of ``obj``, as a (4, 4) float array.

    An operand hidden from a render is not in a render's depsgraph; its own matrix, kept up to
    date by the view layer, is used then.
    """
    try:
        return world_surface.matrix_array(obj.evaluated_get(depsgraph).matrix_world)
    except (ReferenceError, RuntimeError):
        return world_surface.matrix_array(obj.matrix_world)


def world_solid(obj, depsgraph, chain=()):
    """The exact world-space solid of a Boolean, as a named ``core.Instance``.

    The instance places the CSG solid by the Boolean's world matrix; its ``surface`` is the
    solid in the Boolean's own frame.

    Parameters
    ----------
    obj : bpy.types.Object
        An Analytic Boolean.
    depsgraph : bpy.types.Depsgraph
        For the operands' evaluated matrices and modifiers.
    chain : tuple of str
        Names of the Booleans this one is an operand of (for the cycle check).

    Raises
    ------
    ValueError
        Naming the Boolean and the operand at fault: no operands, an operand that is not an
        analytic object, one that is not a closed solid or cannot be built, a cycle.
    """
    props = obj.analytic_boolean
    chain = chain + (obj.name,)
    operands = operand_objects(obj)
    if props.base is None or len(operands) < 2:
        raise ValueError(f"'{obj.name}': {NO_OPERANDS[0].lower()}{NO_OPERANDS[1:]}")
    solids = []
    for operand in operands:
        if operand.name in chain:
            path = " → ".join(chain[chain.index(operand.name) :] + (operand.name,))
            raise ValueError(f"'{obj.name}': a Boolean cannot contain itself ({path})")
        if is_boolean(operand):
            solid = world_solid(operand, depsgraph, chain)
        elif is_analytic_object(operand):
            solid = world_surface.world_surface(operand, depsgraph)
        else:
            raise ValueError(
                f"'{obj.name}': operand '{operand.name}' is not an analytic object "
                f"(only analytic surfaces and Booleans can be combined exactly)"
            )
        try:
            check_solid(solid, operand.name)
        except ValueError as error:
            raise ValueError(f"'{obj.name}': operand {error}") from None
        solids.append(solid)
    # The node is in world coordinates; it is placed back in the Boolean's own frame, so that
    # the Instance's ``surface`` is the solid in the frame its preview mesh is written in (as
    # an analytic object's Instance holds its local surface).
    node = _NODES[props.operation](*solids)
    world_from_local = _world_matrix(obj, depsgraph)
    try:
        local = core.Instance(node, core.Affine(np.linalg.inv(world_from_local)))
        return core.Instance(local, core.Affine(world_from_local), obj.name)
    except (np.linalg.LinAlgError, ValueError) as error:
        raise ValueError(
            f"'{obj.name}': its transform cannot be inverted (a zero scale?): {error}"
        ) from None


def _operand_key(operand, depsgraph, chain, local_from_world):
    """What an operand's surface depends on, as plain values (see :func:`solid_key`)."""
    placement = local_from_world @ _world_matrix(operand, depsgraph)
    matrix = tuple(round(float(value), 12) for value in placement.flat)
    if is_boolean(operand):
        if operand.name in chain:
            return (operand.name, "cycle")
        return (operand.name, matrix, solid_key(operand, depsgraph, chain))
    if not is_analytic_object(operand):
        return (operand.name, operand.type, "not analytic")
    modifiers = tuple(
        (
            modifier.name,
            modifier.type,
            modifier.show_viewport,
            tuple(
                repr(getattr(modifier, name, None))
                for name in (
                    "deform_method",
                    "deform_axis",
                    "angle",
                    "factor",
                    "limits",
                    "origin",
                    "lock_x",
                    "lock_y",
                    "lock_z",
                    "vertex_group",
                )
            ),
        )
        for modifier in operand.modifiers
    )
    return (operand.name, matrix, animation.key_of(operand.analytic_surface), modifiers)


def solid_key(obj, depsgraph, chain=()):
    """A hashable key of everything a Boolean's preview depends on.

    Its operation and tolerance, and for each operand its name, placement in the Boolean's frame
    (the preview is written there: moving the Boolean with its parented operands changes
    nothing), definition key (``animation.key_of``) and modifier settings, or a nested Boolean's
    key. Equal keys give the same preview, so the handlers regenerate only where a key changed.
    """
    props = obj.analytic_boolean
    chain = chain + (obj.name,)
    try:
        local_from_world = np.linalg.inv(_world_matrix(obj, depsgraph))
    except np.linalg.LinAlgError:
        local_from_world = np.full((4, 4), np.nan)  # a zero scale: the build says so
    return (
        props.operation,
        round(float(props.tolerance), 12),
        tuple(
            _operand_key(operand, depsgraph, chain, local_from_world)
            for operand in operand_objects(obj)
        ),
    )


def open_edges(mesh):
    """Number of edges of a ``core`` PolyMesh that do not lie on exactly two faces."""
    return mesh.open_edge_count()


def build(obj, depsgraph):
    """Check a Boolean and tessellate its solid in its own frame; touches nothing in Blender.

    Returns
    -------
    (mesh, allowed, seconds) : (core PolyMesh, float, float)
        The preview, the absolute tolerance it was built with (relative tolerance × half the
        largest side of the solid's local box) and the CPU seconds it took.

    Raises
    ------
    ValueError
        As :func:`world_solid`, for an invalid tolerance, an empty or unbounded solid, or a
        solid the formula mesher cannot take; the message names the Boolean.
    """
    local = world_solid(obj, depsgraph).surface
    relative = definition.check_tolerance(obj.analytic_boolean.tolerance)
    lo, hi = (np.asarray(bound, dtype=np.float64) for bound in local.bounds())
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError(
            f"'{obj.name}': the result is unbounded (an operand such as a "
            f"half-space reaches infinity); intersect it with a bounded solid"
        )
    if np.any(hi < lo):
        raise ValueError(f"'{obj.name}': the result is empty (the operands do not overlap)")
    allowed = relative * max(0.5 * float(np.max(hi - lo)), 1e-300)
    started = time.process_time()
    try:
        mesh = tessellate(local, allowed)
    except ValueError as error:
        raise ValueError(f"'{obj.name}': {error}") from None
    seconds = time.process_time() - started
    if mesh.face_count == 0:
        raise ValueError(f"'{obj.name}': the result is empty (the operands do not overlap)")
    if not (np.all(np.isfinite(mesh.vertices)) and np.all(np.isfinite(mesh.corner_normals))):
        raise ValueError(f"'{obj.name}': the preview mesh has non-finite positions or normals")
    return mesh, allowed, seconds


def regenerate(obj, depsgraph=None):
    """Rebuild a Boolean's preview; an invalid Boolean keeps its mesh and shows why.

    Returns
    -------
    bool
        True if the mesh was rewritten.
    """
    if preview.library_reason(obj):
        return False
    props = obj.analytic_boolean
    if obj.mode == "EDIT":
        preview.set_status(props, preview.EDIT_MODE_STATUS)
        return False
    depsgraph = depsgraph if depsgraph is not None else bpy.context.evaluated_depsgraph_get()
    key = repr(solid_key(obj, depsgraph))
    try:
        mesh, allowed, seconds = build(obj, depsgraph)
    except ValueError as error:
        props[BUILT_KEY] = key  # not retried until something it depends on changes
        preview.set_status(props, str(error))
        return False
    write(obj, mesh, allowed, seconds)
    props[BUILT_KEY] = key
    return True


def write(obj, mesh, allowed, seconds):
    """Write a built preview into the Boolean's own mesh and record its figures."""
    props = obj.analytic_boolean
    mesh_write.write_tessellation(preview.own_mesh(obj), mesh)
    props[preview.FACE_COUNT_KEY] = int(mesh.face_count)
    props[preview.MAX_DEVIATION_KEY] = float(mesh.max_deviation)
    props[preview.ALLOWED_DEVIATION_KEY] = float(allowed)
    props[OPEN_EDGES_KEY] = open_edges(mesh)
    props[SECONDS_KEY] = float(seconds)
    preview.set_status(props, "")


def stale(obj, depsgraph):
    """True if a Boolean's preview was built from something that has changed since."""
    return obj.analytic_boolean.get(BUILT_KEY) != repr(solid_key(obj, depsgraph))


#: True while :func:`follow_all` runs (our own mesh writes trigger depsgraph updates).
_running = False


def follow_all(scene, depsgraph=None):
    """Regenerate every Boolean of ``scene`` whose key changed.

    The order does not matter: a Boolean's solid and key are built from its operands'
    definitions (a nested Boolean's recursively), never from another Boolean's preview mesh.

    Returns
    -------
    list of str
        Names of the Booleans rebuilt or refused.
    """
    global _running
    if _running or scene is None:
        return []
    _running = True
    looked_at = []
    try:
        depsgraph = depsgraph if depsgraph is not None else bpy.context.evaluated_depsgraph_get()
        booleans = [
            obj for obj in scene.objects if is_boolean(obj) and not preview.library_reason(obj)
        ]
        for obj in booleans:
            try:
                if stale(obj, depsgraph):
                    regenerate(obj, depsgraph)
                    looked_at.append(obj.name)
            except Exception as error:  # a handler must not raise into Blender
                traceback.print_exc()
                preview.set_status(obj.analytic_boolean, f"Internal error: {error}")
    finally:
        _running = False
    return looked_at


@persistent
def on_depsgraph_update(scene, depsgraph=None):
    """``depsgraph_update_post``: Booleans follow their operands' edits."""
    if not _running:
        follow_all(scene, depsgraph)


@persistent
def on_frame_change(scene, depsgraph=None):
    """``frame_change_post``: Booleans follow animated operands."""
    follow_all(scene, depsgraph)


def _on_edit(self, context):
    """Update callback of the Boolean's own fields: regenerate (never raises into the UI)."""
    if not self.is_boolean:
        return
    obj = self.id_data
    try:
        if not preview.library_reason(obj):
            regenerate(obj)
    except Exception as error:
        traceback.print_exc()
        preview.set_status(self, f"Internal error: {error}")


def _operand_poll(self, candidate):
    """Offer analytic objects that would not make a cycle (not the Boolean, not its users)."""
    owner = self.id_data
    return (
        is_analytic_object(candidate)
        and candidate != owner
        and not (is_boolean(candidate) and uses(candidate, owner))
    )


def _stored(key, default):
    def getter(self):
        value = self.get(key, default)
        return value if isinstance(value, type(default)) else default

    return getter


def tolerance_property(**update):
    """The Boolean's Tolerance field, shared by its property group and its Add operator.

    Parameters
    ----------
    **update
        ``update=callback`` for the property group; nothing for the operator.
    """
    return FloatProperty(
        name="Tolerance",
        default=DEFAULT_TOLERANCE,
        min=definition.MIN_TOLERANCE,
        max=definition.MAX_TOLERANCE,
        precision=5,
        step=0.01,
        description="Largest allowed distance of the preview mesh from the exact solid, as a "
        "fraction of the solid's size (half its largest side)",
        **update,
    )


class AnalyticBooleanProperties(bpy.types.PropertyGroup):
    """``Object.analytic_boolean``: the operation and operands of an Analytic Boolean."""

    is_boolean: BoolProperty(
        name="Analytic Boolean",
        default=False,
        options={"HIDDEN"},
        description="This object's mesh is the preview of an exact Boolean of analytic objects",
    )
    operation: EnumProperty(
        name="Operation",
        items=OPERATIONS,
        default="DIFFERENCE",
        update=_on_edit,
        description="How the Base and the operands are combined",
    )
    operand_type: EnumProperty(
        name="Operand Type",
        items=OPERAND_TYPES,
        default="OBJECT",
        update=_on_edit,
        options=set(),
        description="Whether one object or a collection's objects are combined with the Base",
    )
    base: PointerProperty(
        type=bpy.types.Object,
        name="Base",
        poll=_operand_poll,
        update=_on_edit,
        description="The analytic object the operands are combined with (a Boolean modifier's "
        "own object)",
    )
    operand: PointerProperty(
        type=bpy.types.Object,
        name="Object",
        poll=_operand_poll,
        update=_on_edit,
        description="Analytic object to combine with the Base",
    )
    collection: PointerProperty(
        type=bpy.types.Collection,
        name="Collection",
        update=_on_edit,
        description="Collection whose analytic objects are combined with the Base",
    )
    tolerance: tolerance_property(update=_on_edit)
    face_count: IntProperty(
        name="Faces",
        get=_stored(preview.FACE_COUNT_KEY, 0),
        options=set(),
        description="Number of faces of the preview mesh",
    )
    max_deviation: FloatProperty(
        name="Largest Deviation",
        get=_stored(preview.MAX_DEVIATION_KEY, 0.0),
        subtype="DISTANCE",
        unit="LENGTH",
        precision=6,
        options=set(),
        description="Measured largest distance from the preview mesh to the solid (local units)",
    )
    status: StringProperty(
        name="Status",
        get=_stored(preview.STATUS_KEY, ""),
        options=set(),
        description="Why the last change was not applied; empty when the preview is up to date",
    )


def _hide_operand(operand):
    """Hide an operand from renders and show it as wire, as Blender's Boolean workflow does."""
    operand.hide_render = True
    operand.display_type = "WIRE"


class OBJECT_OT_analytic_boolean_add(bpy.types.Operator):
    """Subtract the selected analytic objects from the active one, join or intersect them."""

    bl_idname = "object.analytic_boolean_add"
    bl_label = "Analytic Boolean"
    bl_options = {"REGISTER", "UNDO"}

    operation: EnumProperty(
        name="Operation",
        items=OPERATIONS,
        default="DIFFERENCE",
        description="How the Base and the operands are combined",
    )
    tolerance: tolerance_property()

    @classmethod
    def poll(cls, context):
        """Object Mode only, as for the Add operators."""
        if context.mode != "OBJECT":
            cls.poll_message_set("Switch to Object Mode to add an Analytic Boolean")
            return False
        return True

    def execute(self, context):
        """Make the Boolean of the selection (active = Base); nothing is left on an error."""
        base = context.active_object
        others = [obj for obj in context.selected_objects if obj != base]
        if base is None or not base.select_get() or not others:
            self.report(
                {"ERROR"},
                "Analytic Boolean: select the analytic objects to combine, "
                "the Base last (active), as for Blender's Bool Tool",
            )
            return {"CANCELLED"}
        refused = [obj.name for obj in [base] + others if not is_analytic_object(obj)]
        if refused:
            self.report(
                {"ERROR"},
                "Analytic Boolean: not analytic objects: "
                + ", ".join(f"'{name}'" for name in refused),
            )
            return {"CANCELLED"}
        global _running
        was_running, _running = _running, True  # our own updates: no handler rebuild meanwhile
        try:
            return self._make(context, base, others)
        finally:
            _running = was_running

    def _make(self, context, base, others):
        name = f"Analytic Boolean {base.name}"
        mesh = bpy.data.meshes.new(name)
        obj = bpy.data.objects.new(name, mesh)
        made = []
        try:
            context.collection.objects.link(obj)
            obj.matrix_world = _translation(base.matrix_world)
            props = obj.analytic_boolean
            props.is_boolean = False  # no update callback while the fields are set
            props.operation, props.tolerance, props.base = self.operation, self.tolerance, base
            if len(others) == 1:
                props.operand_type, props.operand = "OBJECT", others[0]
            else:
                collection = bpy.data.collections.new(f"{name} Operands")
                made.append(collection)
                for other in others:
                    collection.objects.link(other)
                props.operand_type, props.collection = "COLLECTION", collection
            props.is_boolean = True
            context.view_layer.update()
            depsgraph = context.evaluated_depsgraph_get()
            # The octree can take seconds: the window's cursor says Blender is busy meanwhile.
            context.window_manager.progress_begin(0, 1)
            try:
                built, allowed, seconds = build(obj, depsgraph)
            finally:
                context.window_manager.progress_end()
        except Exception as error:  # leave nothing behind
            bpy.data.objects.remove(obj)
            bpy.data.meshes.remove(mesh)
            for collection in made:
                bpy.data.collections.remove(collection)
            if not isinstance(error, ValueError):
                raise
            self.report({"ERROR"}, f"Cannot add Analytic Boolean: {error}")
            return {"CANCELLED"}
        write(obj, built, allowed, seconds)
        for operand in operand_objects(obj):
            _hide_operand(operand)
            if operand.parent is None:
                world = operand.matrix_world.copy()
                operand.parent = obj
                operand.matrix_parent_inverse = obj.matrix_world.inverted()
                operand.matrix_world = world
        context.view_layer.update()
        props[BUILT_KEY] = repr(solid_key(obj, context.evaluated_depsgraph_get()))
        for selected in context.selected_objects:
            selected.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        self.report(
            {"INFO"},
            f"Analytic Boolean '{obj.name}': {built.face_count:,} faces, "
            f"largest deviation {built.max_deviation:.3g} of {allowed:.3g} "
            f"allowed",
        )
        return {"FINISHED"}


def _translation(matrix):
    """The translation part of a world matrix, as a matrix (the Boolean's frame)."""
    result = matrix.copy()
    result.identity()
    result.translation = matrix.translation
    return result


class OBJECT_PT_analytic_boolean(bpy.types.Panel):
    """Operation, operands and tolerance of the active Analytic Boolean (Object properties)."""

    bl_label = "Analytic Boolean"
    bl_idname = "OBJECT_PT_analytic_boolean"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        """Shown for Analytic Boolean objects."""
        return is_boolean(context.object)

    def draw(self, context):
        """The fields as the Boolean modifier lays them out, then the preview's figures."""
        from . import panel
        from .operators import normal_check as operators_normal_check

        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        obj = context.object
        props = obj.analytic_boolean
        width = panel.wrap_width(context)
        linked = preview.library_reason(obj)
        if linked:
            panel.draw_message(layout, linked, "LIBRARY_DATA_DIRECT", width)
        layout.row().prop(props, "operation", expand=True)
        layout.row().prop(props, "operand_type", expand=True)
        layout.prop(props, "base")
        layout.prop(props, "operand" if props.operand_type == "OBJECT" else "collection")
        layout.prop(props, "tolerance")
        info = layout.column(align=True)
        info.enabled = False  # display only
        info.prop(props, "face_count")
        allowed = props.get(preview.ALLOWED_DEVIATION_KEY)
        if isinstance(allowed, float) and allowed > 0.0:
            verdict = "within" if props.max_deviation <= allowed else "over"
            info.label(
                text=f"Deviation {panel.format_length(context, props.max_deviation)}, "
                f"{verdict} {panel.format_length(context, allowed)} allowed"
            )
        edges = props.get(OPEN_EDGES_KEY)
        if isinstance(edges, int):
            info.label(
                text="Watertight (every edge on two faces)"
                if edges == 0
                else f"{edges:,} open edges"
            )
        if props.status:
            panel.draw_message(layout, props.status, "ERROR", width)
        operators_normal_check.draw_panel_entry(layout, obj)


_HANDLERS = (
    (bpy.app.handlers.depsgraph_update_post, on_depsgraph_update),
    (bpy.app.handlers.frame_change_post, on_frame_change),
)

classes = (AnalyticBooleanProperties, OBJECT_OT_analytic_boolean_add, OBJECT_PT_analytic_boolean)


def register():
    """Register the property group (``Object.analytic_boolean``), the operator and handlers."""
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Object.analytic_boolean = PointerProperty(type=AnalyticBooleanProperties)
    handlers.add_handlers(_HANDLERS)


def unregister():
    """Remove what :func:`register` added."""
    handlers.remove_handlers(_HANDLERS)
    del bpy.types.Object.analytic_boolean
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
