"""Keep an object's preview mesh in step with its analytic definition.

:func:`regenerate` is what the update callbacks and the Add operators call: read the definition
from ``obj.analytic_surface``, check and tessellate it through the core, and only then write the
mesh. An invalid definition leaves the old mesh and records its error as the status.
"""

import bpy

from . import definition, mesh_write

#: Status shown while the object is in Edit Mode (the edit mesh would overwrite our write).
EDIT_MODE_STATUS = "Leave Edit Mode to regenerate the preview"

#: ID-property keys of the property group's read-only display values.
FACE_COUNT_KEY = "_face_count"
MAX_DEVIATION_KEY = "_max_deviation"
STATUS_KEY = "_status"
#: Tolerance in local units the shown mesh was built with (relative tolerance × size).
ALLOWED_DEVIATION_KEY = "_allowed_deviation"
#: A remark on the last edit that is not an error (the defaults a family switch used), shown
#: by the panel until the next regeneration.
NOTE_KEY = "_note"
#: The definition the shown mesh was built from: {"family": str, parameter: value, ...,
#: "tolerance": float}; the panel shows it beside a refused edit ("in force").
IN_FORCE_KEY = "_in_force"


def set_status(props, message):
    """Set the read-only status string of a property group (``''`` means up to date)."""
    props[STATUS_KEY] = message


def library_reason(obj):
    """Why ``obj`` is library data whose definition may not be written at all, or ``''``.

    A linked object (``obj.library`` set) belongs to its library: Blender must never write into
    it, not its mesh (writing a linked mesh's geometry crashes Blender) and not even its ID
    properties, so there is no status to show either; the panel shows this reason instead. The
    reason names the library and how to edit the object (Make Local).
    """
    if obj.library is not None or not obj.is_editable:
        where = obj.library.filepath if obj.library is not None else "a library"
        return (
            f"'{obj.name}' is linked from {where}: make it local "
            f"(Object > Relations > Make Local) to edit it"
        )
    return ""


def override_reason(obj):
    """Why a library override's definition may not be edited, or ``''`` for other objects.

    The definition is not overridable (as Blender greys out non-overridable properties of an
    override): an edit would be lost when the file is reloaded while the regenerated mesh
    stayed, so the edit is refused (the update callback restores the library's values).
    """
    if obj.override_library is not None:
        return (
            f"'{obj.name}' is a library override: its analytic definition comes from the "
            f"library and cannot be overridden; make it local (Object > Relations > Make "
            f"Local) to edit it"
        )
    return ""


def own_mesh(obj):
    """Return ``obj``'s mesh, first giving ``obj`` a local copy if it may not be written in place.

    A linked duplicate shares the mesh but has its own definition; regenerating in place would
    change the other object's shape without changing its definition. A mesh linked from a
    library (the object made local, its mesh not) or a library-override mesh is library data:
    writing its geometry would crash Blender or be lost on reload, so the object gets a local
    copy, as Blender's Make Local would give it (the library's mesh is left as it is).

    Parameters
    ----------
    obj : bpy.types.Object
        A mesh object.

    Returns
    -------
    bpy.types.Mesh
        A mesh used by ``obj`` only.
    """
    mesh = obj.data
    users = mesh.users - (1 if mesh.use_fake_user else 0)
    library_data = (
        mesh.library is not None or mesh.override_library is not None or not mesh.is_editable
    )
    if users > 1 or library_data:
        mesh = mesh.copy()
        obj.data = mesh
    return mesh


def record(props, built):
    """Store a built preview's face count and measured deviation, and clear the status.

    Parameters
    ----------
    props : AnalyticSurfaceProperties
        The object's ``analytic_surface``.
    built : definition.Preview
        Result of :func:`definition.build_preview`.
    """
    props[FACE_COUNT_KEY] = int(built.mesh.face_count)
    props[MAX_DEVIATION_KEY] = float(built.mesh.max_deviation)
    props[ALLOWED_DEVIATION_KEY] = float(built.absolute_tolerance)
    if built.family:
        in_force = {"family": built.family, "tolerance": float(built.tolerance)}
        for name, value in built.values.items():
            if name == definition.FORMULA_PARAMETERS:
                value = dict(definition.parameter_pairs(value))  # names are unique once built
            in_force[name] = list(value) if isinstance(value, tuple) else value
        props[IN_FORCE_KEY] = in_force
    props[NOTE_KEY] = ""
    set_status(props, "")


#: Keys of the display values a linked duplicate shares with the object it was edited through.
SHARED_KEYS = (
    FACE_COUNT_KEY,
    MAX_DEVIATION_KEY,
    ALLOWED_DEVIATION_KEY,
    IN_FORCE_KEY,
    NOTE_KEY,
    STATUS_KEY,
)


def _is_library_data(mesh):
    return mesh.library is not None or mesh.override_library is not None or not mesh.is_editable


def linked_duplicates(obj):
    """The other analytic objects that share ``obj``'s mesh *and* its definition (Alt+D).

    A linked duplicate (Alt+D) shares the object data, as Blender's own linked duplicates do;
    here that data is the preview of one definition, so the duplicates share the definition too:
    an edit of one is an edit of all (see :func:`regenerate`). Objects that use the same mesh
    with a different definition in force (or without one), are not in the list.

    Returns
    -------
    list of bpy.types.Object
    """
    mesh = obj.data if obj.type == "MESH" else None
    if mesh is None or mesh.users < 2 or _is_library_data(mesh):
        return []
    mine = obj.analytic_surface.get(IN_FORCE_KEY)
    if not hasattr(mine, "to_dict"):  # absent, or not a dict in a damaged file
        return []
    mine = mine.to_dict()
    others = []
    for other in _users_of(mesh):
        if other == obj or library_reason(other) or override_reason(other):
            continue
        theirs = other.analytic_surface.get(IN_FORCE_KEY)
        if (
            other.analytic_surface.is_analytic
            and hasattr(theirs, "to_dict")
            and theirs.to_dict() == mine
        ):
            others.append(other)
    return others


def _users_of(mesh):
    """Objects whose data is ``mesh`` (Blender keeps no back-pointer, so all are looked at)."""
    return [other for other in bpy.data.objects if other.data == mesh]


def shared_mesh_note(obj, others):
    """The note left when an edit gave ``obj`` its own copy of a mesh other objects use."""
    names = ", ".join(f"'{other.name}'" for other in others[:3]) + (
        f" and {len(others) - 3} more" if len(others) > 3 else ""
    )
    return (
        f"The mesh was shared with {names}, whose definition differs: '{obj.name}' now has "
        f"its own mesh; the others keep theirs"
    )


def write_preview(obj, built, sharing=()):
    """Write a built preview into ``obj``'s mesh and record it (see :func:`record`).

    With ``sharing`` (its linked duplicates, :func:`linked_duplicates`) the shared mesh is
    written in place and they get the same display values; otherwise ``obj`` gets a mesh of its
    own first if others use it (:func:`own_mesh`), and the note says so.
    """
    mesh = obj.data
    users = [other for other in _users_of(mesh) if other != obj] if mesh.users > 1 else []
    if sharing and not _is_library_data(mesh) and set(users) == set(sharing):
        mesh_write.write_tessellation(mesh, built.mesh)
        record(obj.analytic_surface, built)
        return
    mesh_write.write_tessellation(own_mesh(obj), built.mesh)
    record(obj.analytic_surface, built)
    if users and not _is_library_data(mesh):
        obj.analytic_surface[NOTE_KEY] = shared_mesh_note(obj, users)


def share_display_values(obj, sharing):
    """Copy ``obj``'s display values (face count, deviation, in force, status) to ``sharing``."""
    props = obj.analytic_surface
    for other in sharing:
        for key in SHARED_KEYS:
            if key in props:
                other.analytic_surface[key] = props[key]


def regenerate(obj, sharing=(), build=None):
    """Rebuild ``obj``'s preview mesh from its definition.

    Parameters
    ----------
    obj : bpy.types.Object
        Mesh object whose ``analytic_surface.is_analytic`` is set.
    sharing : sequence of bpy.types.Object, optional
        Its linked duplicates (:func:`linked_duplicates`), already given ``obj``'s definition:
        the shared mesh is rebuilt in place and they get the same status and figures.
    build : callable(family, values, tolerance) -> definition.Preview, optional
        What checks and tessellates the definition (default :func:`definition.build_preview`);
        the frame handler passes its cache by definition (``animation.cached_build``).

    Returns
    -------
    bool
        True if the mesh was rebuilt; False if the definition is invalid or the object is in
        Edit Mode or a library override (:func:`override_reason`), in which case the mesh is
        unchanged and the reason is the status, or if the object is linked from a library, in
        which case nothing at all is written (the reason is :func:`library_reason`).
    """
    if library_reason(obj):
        return False  # library data: not even the status may be written
    props = obj.analytic_surface
    if override_reason(obj):
        set_status(props, override_reason(obj))
        return False
    if obj.type != "MESH":
        set_status(props, f"Only mesh objects can preview a surface, this is a {obj.type}")
        return False
    if obj.mode == "EDIT":
        set_status(props, EDIT_MODE_STATUS)
        share_display_values(obj, sharing)
        return False
    try:
        built = (build or definition.build_preview)(
            props.family, definition.family_values(props.family, props), props.tolerance
        )
    except ValueError as error:
        set_status(props, str(error))
        share_display_values(obj, sharing)
        return False
    write_preview(obj, built, sharing)
    share_display_values(obj, sharing)
    return True
