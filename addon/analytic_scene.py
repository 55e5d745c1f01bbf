"""What the pick sees, and the pieces of Blender data the render engine shares with it.

Turns Blender data into plain core inputs, the thin layer between bpy and the pure core:

- the pick's scene (:func:`build_scene`): the analytic objects the viewport shows, each
  object's world-space surface from :func:`world_surface.world_surface` (its definition,
  evaluated ``matrix_world`` and Simple Deform modifiers); instances of them
  (:func:`depsgraph_instances`, :func:`placed_at`, also used by the engine);
- the camera (:func:`camera_model`) and the world colour (:func:`world_color`) that the render
  engine reads.

What a render hands back to Blender (pass list, Image pixels, stored report) is in
:mod:`.render_output`.

Renders build their scene, lights and albedo in ``engine`` only (``engine.prepare``), from
the depsgraph Blender renders.
"""

from .. import core
from ..core import render as core_render
from . import boolean, world_surface


def analytic_objects(context, for_render):
    """The analytic objects of the view layer that are shown (viewport) or rendered.

    Analytic Booleans are analytic objects; in the viewport, the operands of a shown Boolean
    are left out (they are drawn as wire: the Boolean's surface is what is seen there).
    """
    objects = []
    for obj in context.view_layer.objects:
        if not boolean.is_analytic_object(obj):
            continue
        shown = (not obj.hide_render) if for_render else obj.visible_get()
        if shown:
            objects.append(obj)
    if not for_render:
        consumed = boolean.consumed_operands(objects)
        objects = [obj for obj in objects if obj.name not in consumed]
    return objects


def instance_of(obj, depsgraph):
    """The world-space ``core.Instance`` of one analytic object, named after it.

    Raises
    ------
    ValueError
        If its definition is invalid or cannot be reproduced; the message names the object.
    """
    surface = world_surface.world_surface(obj, depsgraph)
    if isinstance(surface, core.Instance):
        return surface
    return core.Instance(surface, None, obj.name)


def placed_at(instance, matrix, name):
    """An object's world surface (:func:`instance_of`) placed by another world matrix instead.

    For an instance of the object (a collection instance, a geometry-nodes instance): Blender
    draws the object's evaluated mesh (Simple Deform applied in the object's own frame) moved by
    the instance's ``matrix_world``, so the definition and deformations stay and only the
    placement changes.
    """
    surface = instance.surface
    if isinstance(surface, core.DeformedSurface):
        deformed = core.DeformedSurface(
            surface.surface,
            surface.deformations,
            matrix,
            name,
            step_fraction=surface.step_fraction,
            relative_tolerance=surface.relative_tolerance,
        )
        return core.Instance(deformed, None, name)
    return core.Instance(surface, matrix, name)


def depsgraph_instances(depsgraph, for_render):
    """(object, world matrix, instancer name) of every analytic object shown as an instance.

    ``depsgraph.object_instances`` lists what Blender draws, including objects instanced by a
    collection instance or geometry nodes whose own collection is hidden or excluded (those are
    not in the view layer's objects). Objects drawn directly (``is_instance`` False) are left to
    :func:`analytic_objects`. For a render, instances whose instancer or object is disabled for
    rendering are left out.
    """
    found = []
    for entry in depsgraph.object_instances:
        if not entry.is_instance:
            continue
        obj = entry.object.original
        if not boolean.is_analytic_object(obj):
            continue
        parent = entry.parent.original if entry.parent is not None else None
        if for_render and (obj.hide_render or (parent is not None and parent.hide_render)):
            continue
        # Copy now: the iterator's matrices are only valid during the step.
        found.append(
            (obj, world_surface.matrix_array(entry.matrix_world), parent.name if parent else "?")
        )
    return found


def build_scene(context, for_render):
    """(core.Scene, objects, problems): every shown analytic object that can be built.

    Objects drawn directly, then the instances of analytic objects (collection instances,
    geometry nodes; :func:`depsgraph_instances`), each named "<object> in <instancer>" and
    listed with its object in ``objects``. Objects whose surface cannot be built are left out
    and described in ``problems`` (once per object).
    """
    depsgraph = context.evaluated_depsgraph_get()
    instances, objects, problems = [], [], []
    built = {}
    for obj in analytic_objects(context, for_render):
        try:
            built[obj.name] = instance_of(obj, depsgraph)
            instances.append(built[obj.name])
            objects.append(obj)
        except ValueError as error:
            built[obj.name] = None
            problems.append(str(error))
    for obj, matrix, parent in depsgraph_instances(depsgraph, for_render):
        if obj.name not in built:
            try:
                built[obj.name] = instance_of(obj, depsgraph)
            except ValueError as error:
                built[obj.name] = None
                problems.append(str(error))
        if built[obj.name] is None:
            continue
        try:
            instances.append(placed_at(built[obj.name], matrix, f"{obj.name} in {parent}"))
            objects.append(obj)
        except ValueError as error:  # a singular instance matrix
            problems.append(f"'{obj.name}' instanced by '{parent}': {error}")
    return core.Scene(instances), objects, problems


def camera_model(scene, camera_object, depsgraph):
    """``core.render.Camera`` of a camera object and the scene's render size."""
    data = camera_object.data
    if data.type not in core_render.camera.CAMERA_TYPES:
        raise ValueError(
            f"camera '{camera_object.name}' is {data.type}: only perspective and "
            f"orthographic cameras are supported"
        )
    settings = scene.render
    return core_render.Camera(
        kind=data.type,
        lens=data.lens,
        sensor_width=data.sensor_width,
        sensor_height=data.sensor_height,
        sensor_fit=data.sensor_fit,
        ortho_scale=data.ortho_scale,
        shift_x=data.shift_x,
        shift_y=data.shift_y,
        clip_start=data.clip_start,
        clip_end=data.clip_end,
        resolution_x=settings.resolution_x,
        resolution_y=settings.resolution_y,
        resolution_percentage=settings.resolution_percentage,
        pixel_aspect_x=settings.pixel_aspect_x,
        pixel_aspect_y=settings.pixel_aspect_y,
        matrix_world=tuple(
            map(
                tuple,
                world_surface.matrix_array(camera_object.evaluated_get(depsgraph).matrix_world),
            )
        ),
    )


def world_color(scene):
    """Linear RGB of the world: its Background node's colour × strength, else ``World.color``."""
    world = scene.world
    if world is None:
        return (0.0, 0.0, 0.0)
    tree = world.node_tree if getattr(world, "use_nodes", True) else None
    if tree is not None:
        for node in tree.nodes:
            if node.type == "BACKGROUND" and not node.inputs["Color"].is_linked:
                strength = node.inputs["Strength"].default_value
                return tuple(float(c) * strength for c in node.inputs["Color"].default_value[:3])
    return tuple(float(c) for c in world.color)
