"""Pick points on the exact analytic surfaces from the 3D viewport: ``view3d.analytic_pick``.

A modal operator. The ray through the mouse is built by ``bpy_extras.view3d_utils``
(``region_2d_to_origin_3d`` / ``region_2d_to_vector_3d``: perspective, orthographic and camera
views) and intersected with the world-space surfaces of every visible analytic object (their
definitions, not their preview meshes). Hovering shows the object, point, normal and distance of
the hit and the gap to Blender's own ``Scene.ray_cast`` on the preview mesh in the header and the
status bar; a left click places the 3D cursor at the exact hit (optionally aligned to the normal)
or adds an Empty there; Esc or a right click cancels.

The event handling lives in :class:`PickSession`, plain Python driven by the operator, so it can
be exercised with stand-in event and region objects where Blender has no window (the headless
module never calls ``modal``).
"""

from dataclasses import dataclass

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty
from bpy_extras import view3d_utils
from mathutils import Vector

from ... import core
from .. import analytic_scene, boolean

#: Window-manager ID property with the last hit placed (a dict), read by tests.
LAST_PICK_KEY = "analytic_surfaces_last_pick"


@dataclass
class PickHit:
    """An exact hit under the mouse (world space)."""

    name: str
    point: np.ndarray
    normal: np.ndarray
    distance: float
    error: float
    blender_gap: object  # float, or a str saying what Blender's ray cast found instead
    coord: tuple = (0, 0)  # the region pixel of the ray


def view_ray(region, rv3d, coord):
    """World-space (origin, unit direction) of the view ray through region pixel ``coord``.

    Exactly ``view3d_utils.region_2d_to_origin_3d`` and ``region_2d_to_vector_3d``, which read
    only ``region.width/height`` and ``rv3d.view_matrix``, ``perspective_matrix``,
    ``is_perspective`` (and ``view_perspective`` for the camera view).
    """
    origin = view3d_utils.region_2d_to_origin_3d(region, rv3d, coord)
    direction = view3d_utils.region_2d_to_vector_3d(region, rv3d, coord)
    return np.array(origin, dtype=np.float64), np.array(direction, dtype=np.float64)


def pick(scene, origin, direction):
    """The nearest exact hit of one ray on a ``core.Scene``: (instance index, Hits) or None."""
    hits = scene.intersect(core.Rays(origin, direction))
    if not hits.hit[0]:
        return None
    return int(hits.instance[0]), hits


def format_hit(hit):
    """The status-bar text for the hit under the mouse.

    Parameters
    ----------
    hit : PickHit or None
        The exact hit, or None where no analytic surface is under the mouse.

    Returns
    -------
    str
        The object's name, point, normal, distance and gap to Blender's mesh ray cast, with
        the keys that place or cancel; or the no-surface message.
    """
    if hit is None:
        return "Analytic pick: no analytic surface under the mouse (Esc/right click: cancel)"
    p, n = hit.point, hit.normal
    gap = f"{hit.blender_gap:.3g}" if isinstance(hit.blender_gap, float) else hit.blender_gap
    return (
        f"Analytic pick: {hit.name}  point ({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f})  "
        f"normal ({n[0]:.3f}, {n[1]:.3f}, {n[2]:.3f})  distance {hit.distance:.4f}  "
        f"gap to mesh ray cast {gap}  (click: place, Esc: cancel)"
    )


class PickSession:
    """State of one pick: the scene built once at the start, the last hit, the outcome.

    Parameters
    ----------
    context : bpy.types.Context
        For the scene, depsgraph and view layer (the objects are built once here).
    action : ``'CURSOR'`` or ``'EMPTY'``
    align_to_normal : bool
    """

    def __init__(self, context, action="CURSOR", align_to_normal=False):
        self.scene, self.objects, self.problems = analytic_scene.build_scene(
            context, for_render=False
        )
        self.action = action
        self.align_to_normal = align_to_normal
        self.hit = None
        self.text = format_hit(None)

    def hover(self, context, region, rv3d, coord):
        """Intersect the ray through ``coord``; update :attr:`hit` and :attr:`text`.

        An ordinary (non-analytic) object in front of the exact hit hides it, as it hides the
        surface on screen: ``Scene.ray_cast`` finds it nearer, and there is no hit.
        """
        origin, direction = view_ray(region, rv3d, coord)
        found = pick(self.scene, origin, direction)
        if found is None:
            self.hit = None
            self.text = format_hit(None)
            return None
        index, hits = found
        name = self.scene.instances[index].name
        point = hits.point[0]
        distance = float(hits.t[0] * np.linalg.norm(direction))
        blender = self._blender_ray_cast(context, origin, direction)
        blocker = blender[1]
        if (
            blocker is not None
            and not boolean.is_analytic_object(blocker)
            and blender[2] < distance
        ):
            self.hit = None
            self.text = (
                f"Analytic pick: '{blocker.name}' (not an analytic surface) is in front "
                f"of '{name}' here (Esc/right click: cancel)"
            )
            return None
        self.hit = PickHit(
            name=name,
            point=point,
            normal=hits.normal[0],
            distance=distance,
            error=float(hits.error[0]),
            blender_gap=self._blender_gap(blender, name, point),
            coord=tuple(int(c) for c in coord),
        )
        self.text = format_hit(self.hit)
        return self.hit

    @staticmethod
    def _blender_ray_cast(context, origin, direction):
        """``Scene.ray_cast`` along the same ray: (location or None, object or None, distance)."""
        depsgraph = context.evaluated_depsgraph_get()
        found, location, _, _, obj, _ = context.scene.ray_cast(
            depsgraph, Vector(origin), Vector(direction)
        )
        if not found:
            return None, None, np.inf
        location = np.array(location)
        return location, obj, float(np.linalg.norm(location - origin))

    @staticmethod
    def _blender_gap(blender, name, point):
        """Distance to ``Scene.ray_cast``'s hit on the preview mesh, or what it hit instead."""
        location, obj, _ = blender
        if location is None:
            return "(mesh: miss)"
        if obj is None or obj.name != name:
            return f"(mesh: hit {obj.name if obj else '?'})"
        return float(np.linalg.norm(location - point))

    def modal(self, context, event, region, rv3d):
        """Handle one event; returns the operator's result set."""
        if event.type in {"ESC", "RIGHTMOUSE"} and event.value == "PRESS":
            return {"CANCELLED"}
        coord = (event.mouse_region_x, event.mouse_region_y)
        if event.type == "MOUSEMOVE":
            self.hover(context, region, rv3d, coord)
            return {"RUNNING_MODAL"}
        if event.type == "LEFTMOUSE" and event.value == "PRESS":
            if self.hover(context, region, rv3d, coord) is None:
                return {"RUNNING_MODAL"}
            self.place(context)
            return {"FINISHED"}
        return {"PASS_THROUGH"}  # navigation keeps working

    def place(self, context):
        """Put the 3D cursor (or a new Empty) at the exact hit, optionally Z along the normal."""
        place_hit(context, self.hit, self.action, self.align_to_normal)


def place_hit(context, hit, action, align_to_normal):
    """Put the 3D cursor (or a new Empty) at ``hit``, optionally Z along its normal.

    The hit is stored under :data:`LAST_PICK_KEY`, which redo re-applies.

    Parameters
    ----------
    context : bpy.types.Context
    hit : PickHit
        The exact hit to place at.
    action : {"CURSOR", "EMPTY"}
        Move the 3D cursor, or add an Empty named after the hit object.
    align_to_normal : bool
        Point the cursor's (or Empty's) Z axis along the hit's normal.
    """
    rotation = Vector(hit.normal).to_track_quat("Z", "Y").to_euler() if align_to_normal else None
    if action == "EMPTY":
        empty = bpy.data.objects.new(f"Hit {hit.name}", None)
        context.collection.objects.link(empty)
        empty.location = Vector(hit.point)
        if rotation is not None:
            empty.rotation_euler = rotation
        target = empty.name
    else:
        cursor = context.scene.cursor
        cursor.location = Vector(hit.point)
        if rotation is not None:
            cursor.rotation_mode = "XYZ"
            cursor.rotation_euler = rotation
        target = "3D cursor"
    context.window_manager[LAST_PICK_KEY] = {
        "object": hit.name,
        "point": [float(x) for x in hit.point],
        "normal": [float(x) for x in hit.normal],
        "distance": hit.distance,
        "error": hit.error,
        "target": target,
        "coord": list(hit.coord),
        "blender_gap": hit.blender_gap if isinstance(hit.blender_gap, float) else -1.0,
    }


#: Marker size as a fraction of the view distance (constant on screen while zooming).
MARKER_FRACTION = 0.03

#: Marker colour (RGBA): Blender's 3D-cursor red.
MARKER_COLOR = (1.0, 0.3, 0.2, 1.0)


def marker_lines(point, normal, size):
    """Line segments of the hover marker: a cross in the tangent plane and the normal.

    Parameters
    ----------
    point, normal : (3,) float
        The exact hit and its unit normal (world space).
    size : float
        Half-length of the cross arms; the normal line is twice as long.

    Returns
    -------
    (6, 3) float64
        Three segments as consecutive point pairs (for a ``'LINES'`` batch).
    """
    point = np.asarray(point, dtype=np.float64)
    normal = np.asarray(normal, dtype=np.float64)
    normal = normal / np.linalg.norm(normal)
    # A tangent: the normal crossed with the world axis it is least aligned with.
    axis = np.eye(3)[int(np.argmin(np.abs(normal)))]
    first = np.cross(normal, axis)
    first /= np.linalg.norm(first)
    second = np.cross(normal, first)
    return np.array(
        [
            point - size * first,
            point + size * first,
            point - size * second,
            point + size * second,
            point,
            point + 2.0 * size * normal,
        ]
    )


def _draw_marker(operator):
    """POST_VIEW draw handler of the running pick: the marker at the hovered exact hit."""
    try:
        session = operator._session
    except ReferenceError:  # the operator is gone (e.g. a file was loaded while picking)
        return
    context = bpy.context
    if session is None or session.hit is None or context.region_data is None:
        return
    try:
        import gpu
        from gpu_extras.batch import batch_for_shader

        size = MARKER_FRACTION * float(context.region_data.view_distance)
        lines = marker_lines(session.hit.point, session.hit.normal, size)
        shader = gpu.shader.from_builtin("UNIFORM_COLOR")
        batch = batch_for_shader(shader, "LINES", {"pos": [tuple(p) for p in lines]})
        gpu.state.line_width_set(2.0)
        gpu.state.depth_test_set("NONE")  # drawn over the preview it lies on
        shader.uniform_float("color", MARKER_COLOR)
        batch.draw(shader)
        gpu.state.line_width_set(1.0)
    except Exception:  # a draw handler must never raise on every redraw
        if not getattr(operator, "_marker_failed", False):
            import traceback

            traceback.print_exc()
            operator._marker_failed = True


def _status(context, text):
    if context.area is not None:
        context.area.header_text_set(text)
    workspace = getattr(context, "workspace", None)
    if workspace is not None and context.window is not None:
        workspace.status_text_set(text)


class VIEW3D_OT_analytic_pick(bpy.types.Operator):
    """Pick a point on the exact analytic surfaces under the mouse; click to place the cursor."""

    bl_idname = "view3d.analytic_pick"
    bl_label = "Pick on Analytic Surface"
    bl_options = {"REGISTER", "UNDO"}

    action: EnumProperty(
        name="Action",
        items=(
            ("CURSOR", "Place 3D Cursor", "Move the 3D cursor to the hit"),
            ("EMPTY", "Add Empty", "Add an Empty at the hit"),
        ),
        default="CURSOR",
    )
    align_to_normal: BoolProperty(
        name="Align to Normal",
        description="Point the cursor's (or Empty's) Z axis along the surface normal",
        default=False,
    )

    _session = None
    _marker = None

    @classmethod
    def poll(cls, context):
        """A 3D Viewport only: the ray is built from its view."""
        if context.area is None or context.area.type != "VIEW_3D":
            cls.poll_message_set("Run it from a 3D Viewport")
            return False
        return True

    def invoke(self, context, event):
        """Start the pick: build the scene once, show the hit under the mouse, go modal."""
        if context.region is None or context.region_data is None:
            self.report({"ERROR"}, "Analytic pick needs the 3D Viewport's main region")
            return {"CANCELLED"}
        self._session = PickSession(context, self.action, self.align_to_normal)
        for problem in self._session.problems:
            self.report({"WARNING"}, f"Left out: {problem}")
        self._session.hover(
            context,
            context.region,
            context.region_data,
            (event.mouse_region_x, event.mouse_region_y),
        )
        _status(context, self._session.text)
        self._marker = bpy.types.SpaceView3D.draw_handler_add(
            _draw_marker, (self,), "WINDOW", "POST_VIEW"
        )
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _remove_marker(self, context):
        marker = getattr(self, "_marker", None)
        if marker is not None:
            bpy.types.SpaceView3D.draw_handler_remove(marker, "WINDOW")
            self._marker = None
        if context.area is not None:
            context.area.tag_redraw()

    def execute(self, context):
        """Place the last picked hit again with the current options.

        This is what redo and F9 (Adjust Last Operation) run, so *Action* and *Align to Normal*
        can be changed afterwards. The hit itself is picked by :meth:`invoke`; without one
        there is nothing to place.
        """
        last = context.window_manager.get(LAST_PICK_KEY)
        if last is None:
            self.report(
                {"ERROR"},
                "Nothing picked yet: run Pick on Analytic Surface from the "
                "3D Viewport (Object > Snap) and click a surface",
            )
            return {"CANCELLED"}
        hit = PickHit(
            name=last["object"],
            point=np.array(last["point"], dtype=np.float64),
            normal=np.array(last["normal"], dtype=np.float64),
            distance=float(last["distance"]),
            error=float(last["error"]),
            blender_gap=float(last["blender_gap"]),
            coord=tuple(last["coord"]),
        )
        place_hit(context, hit, self.action, self.align_to_normal)
        return {"FINISHED"}

    def modal(self, context, event):
        """Follow the mouse until a click places the hit or Esc/right click cancels."""
        result = self._session.modal(context, event, context.region, context.region_data)
        if context.area is not None:
            context.area.tag_redraw()  # the marker follows the mouse
        if result & {"FINISHED", "CANCELLED"}:
            self._remove_marker(context)
            _status(context, None)
            if "FINISHED" in result:
                self.report(
                    {"INFO"}, self._session.text.replace("  (click: place, Esc: cancel)", "")
                )
        else:
            _status(context, self._session.text)
        return result


classes = (VIEW3D_OT_analytic_pick,)


#: Blender's own helper: registers ``classes`` in order, unregisters them in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)
