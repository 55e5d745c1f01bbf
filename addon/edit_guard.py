"""Edit Mode on an analytic object is refused; Convert to Mesh makes it a plain, editable mesh.

An analytic object's mesh is the preview of its definition, and pick and render use the
definition. Edits made in Edit Mode (or Sculpt Mode) would survive leaving it while pick and
render kept answering for the definition, and the next parameter edit would silently discard them.
So, as Blender refuses Edit Mode on data it cannot edit (linked data), the add-on refuses it:

- :func:`on_mode_change` (a message-bus subscription to ``Object.mode``) and
  :func:`on_depsgraph_update` (a ``depsgraph_update_post`` handler) notice an analytic object in
  Edit or Sculpt Mode and schedule :func:`leave_refused_modes` at once (operators must not run
  inside a depsgraph handler); that returns the objects to Object Mode, rebuilds their preview
  from the definition (so anything edited in the meantime is gone and the screen shows the
  definition again), leaves :data:`REFUSED_NOTE` as the panel's note and, in a window, shows it in
  a popup.
- *Object › Convert › Analytic Surface to Mesh* (``object.analytic_convert_to_mesh``) is the
  explicit way to edit the mesh: the object keeps its mesh and loses its definition (Undo brings
  it back); from then on it is an ordinary mesh, left out of pick and render.
"""

import bpy
from bpy.app.handlers import persistent

from . import boolean, handlers, preview

#: Modes in which the mesh can be changed, refused for analytic objects.
REFUSED_MODES = frozenset({"EDIT", "SCULPT"})

#: What the user is told when Edit Mode (or Sculpt Mode) is refused.
REFUSED_NOTE = (
    "An analytic surface is edited through its parameters, not as a mesh: "
    "{mode} was left. To edit the mesh, use Object > Convert > Analytic Surface to "
    "Mesh first (the definition is then removed)"
)


def objects_in_refused_modes(scene):
    """Analytic mesh objects of ``scene`` that are in Edit or Sculpt Mode."""
    if scene is None:
        return []
    return [
        obj
        for obj in scene.objects
        if obj.type == "MESH"
        and obj.mode in REFUSED_MODES
        and boolean.is_analytic_object(obj)
        and not preview.library_reason(obj)
    ]


@persistent
def on_depsgraph_update(scene, depsgraph=None):
    """``depsgraph_update_post`` handler: schedule :func:`leave_refused_modes` when needed."""
    if objects_in_refused_modes(scene) and not bpy.app.timers.is_registered(leave_refused_modes):
        bpy.app.timers.register(leave_refused_modes, first_interval=0.0)


#: Owner of the message-bus subscription to ``Object.mode``.
_MSGBUS_OWNER = object()


def on_mode_change(*_args):
    """Message-bus notification of a change of any object's mode (Tab, the mode menu).

    Entering Edit Mode does not always trigger a depsgraph update in a window; this always
    comes, and runs the same guard.
    """
    on_depsgraph_update(bpy.context.scene)


def subscribe_to_mode_changes():
    """Subscribe :func:`on_mode_change` to ``Object.mode`` (subscriptions end with the file)."""
    bpy.msgbus.clear_by_owner(_MSGBUS_OWNER)
    bpy.msgbus.subscribe_rna(
        key=(bpy.types.Object, "mode"), owner=_MSGBUS_OWNER, args=(), notify=on_mode_change
    )


@persistent
def on_load_post(*_args):
    """``load_post`` handler: a loaded file starts without message-bus subscriptions."""
    subscribe_to_mode_changes()


def _override(context):
    """Keyword arguments for ``temp_override`` that give mode_set a window and view layer."""
    window = context.window
    if window is None and context.window_manager is not None and context.window_manager.windows:
        window = context.window_manager.windows[0]
    return {"window": window} if window is not None else {}


def leave_refused_modes(context=None):
    """Return analytic objects in Edit or Sculpt Mode to Object Mode and rebuild their previews.

    The timer callback scheduled by :func:`on_depsgraph_update`; returns None (run once).

    Returns
    -------
    None
    """
    context = bpy.context if context is None else context
    objects = objects_in_refused_modes(context.scene)
    if not objects:
        return None
    modes = sorted({obj.mode for obj in objects})
    names = [obj.name for obj in objects]
    with context.temp_override(**_override(context)):
        if bpy.ops.object.mode_set.poll():
            bpy.ops.object.mode_set(mode="OBJECT")
    mode_text = " and ".join("Edit Mode" if mode == "EDIT" else "Sculpt Mode" for mode in modes)
    note = REFUSED_NOTE.format(mode=mode_text)
    for name in names:
        obj = bpy.data.objects.get(name)
        if obj is None or obj.mode in REFUSED_MODES:
            continue
        preview.regenerate(obj, preview.linked_duplicates(obj))
        obj.analytic_surface[preview.NOTE_KEY] = note
    _popup(context, note)
    return None


def _popup(context, text):
    """Show ``text`` in a popup where there is a window (not in background mode)."""
    if bpy.app.background or context.window_manager is None or not context.window_manager.windows:
        return

    def draw(menu, _context):
        for line in _wrap(text):
            menu.layout.label(text=line)

    with context.temp_override(**_override(context)):
        context.window_manager.popup_menu(draw, title="Analytic Surface", icon="INFO")


def _wrap(text, width=70):
    import textwrap

    return textwrap.wrap(text, width)


class OBJECT_OT_analytic_convert_to_mesh(bpy.types.Operator):
    """Turn the selected analytic surfaces into plain meshes, keeping the mesh."""

    # The analytic definition is removed: then Edit Mode, pick and render treat the objects as
    # ordinary meshes. Undo restores it.

    bl_idname = "object.analytic_convert_to_mesh"
    bl_label = "Analytic Surface to Mesh"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        """At least one analytic object (surface or Boolean) selected."""
        if not [obj for obj in context.selected_objects if boolean.is_analytic_object(obj)]:
            cls.poll_message_set("Select an analytic surface object")
            return False
        return True

    def execute(self, context):
        """Remove the definitions of the selected analytic objects, library data excepted."""
        converted, refused = [], []
        for obj in context.selected_objects:
            if not boolean.is_analytic_object(obj):
                continue
            reason = preview.library_reason(obj) or preview.override_reason(obj)
            if reason:
                refused.append(reason)
                continue
            if obj.type == "MESH" and obj.data.users > 1:
                # Its linked duplicates stay analytic on the shared mesh: this one gets its own.
                preview.own_mesh(obj)
            # An Analytic Boolean keeps its operands as they are (hidden from renders, wire).
            for props, flag in (
                (obj.analytic_surface, "is_analytic"),
                (obj.analytic_boolean, "is_boolean"),
            ):
                setattr(props, flag, False)
                for key in list(props.keys()):
                    if key.startswith("_"):  # display values, in force, note
                        del props[key]
            converted.append(obj.name)
        for reason in refused:
            self.report({"WARNING"}, f"Not converted: {reason}")
        if not converted:
            return {"CANCELLED"}
        self.report(
            {"INFO"},
            f"Converted to plain meshes (the analytic definitions are removed; "
            f"Undo restores them): {', '.join(converted)}",
        )
        return {"FINISHED"}


def draw_convert_menu_entry(self, context):
    """Appended to Object › Convert (``VIEW3D_MT_object_convert``)."""
    self.layout.operator(OBJECT_OT_analytic_convert_to_mesh.bl_idname, icon="MESH_DATA")


classes = (OBJECT_OT_analytic_convert_to_mesh,)


#: The guard's ``(handler list, function)`` pairs.
_HANDLERS = (
    (bpy.app.handlers.depsgraph_update_post, on_depsgraph_update),
    (bpy.app.handlers.load_post, on_load_post),
)


def register():
    """Register the operator, its menu entry and the handler."""
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.VIEW3D_MT_object_convert.append(draw_convert_menu_entry)
    handlers.add_handlers(_HANDLERS)
    subscribe_to_mode_changes()


def unregister():
    """Remove everything :func:`register` added (and a pending timer)."""
    bpy.msgbus.clear_by_owner(_MSGBUS_OWNER)
    handlers.remove_handlers(_HANDLERS)
    if bpy.app.timers.is_registered(leave_refused_modes):
        bpy.app.timers.unregister(leave_refused_modes)
    bpy.types.VIEW3D_MT_object_convert.remove(draw_convert_menu_entry)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
