"""The "Analytic" render engine: F12, Ctrl+F12 and ``blender -b … -E ANALYTIC -a``.

:class:`AnalyticRenderEngine` (``bl_idname = "ANALYTIC"``) maps Blender's engine API onto the
core's render plan (``core.render.make_plan`` / ``core.render.Render``):

1. **Scene.** ``render(depsgraph)`` reads everything from the depsgraph Blender made for this
   frame and view layer (:func:`build_scene`): each analytic object's definition from its
   *evaluated* copy (``obj.evaluated_get(depsgraph).analytic_surface``, so frame N renders frame
   N's keyed and driven parameters whatever the original holds), its evaluated ``matrix_world``
   and Simple Deform modifiers (:func:`evaluated_instance`), instances made by collections or
   geometry nodes, ordinary meshes as their evaluated triangles
   (``core.triangles.TriangleMesh``, so they occlude and shadow analytic objects), the
   evaluated camera (``camera_override`` or the scene camera), the lights, the world and each
   object's albedo (its material's Principled or Diffuse BSDF colour, else its viewport colour:
   :func:`material_albedo`).
2. **Passes.** The view layer's toggles (``use_pass_combined``, ``use_pass_z``,
   ``use_pass_normal``, ``use_pass_object_index``, ``use_pass_uv``) choose Blender's passes
   (:data:`PASSES`); :meth:`AnalyticRenderEngine.update_render_passes` registers the same ones,
   so the compositor and File Output nodes see them. Each maps to one core pass, and only the
   core passes of enabled Blender passes are planned (:func:`pass_selection`): with Combined
   off there is no shading and no shadow ray; with only Depth and Object Index no geometry is
   computed at hits. The render says what it computed and skipped in the Render window's stats
   line (``update_stats``), in an INFO ``report`` and in :data:`reports`.
3. **Border.** With ``render.use_border`` only the border's pixels are traced (Blender's rounding
   of the border to pixels, :func:`border_pixels`) through ``core.render.CroppedCamera``: the full
   camera's own rays of those pixels, so a border render equals that region of a full render.
   Blender makes the Render Result the border's size; without ``use_crop_to_border`` Blender
   itself puts it back into the full frame.
4. **Tiles.** The plan's tiles (bands of whole rows) are traced by :class:`BandRender` on as many
   workers as Performance › Threads says: worker *processes* (``core.render.workers``: fresh
   Python interpreters that import only the core, started once and kept for later renders, so
   that every core works without sharing one GIL), or threads where the plan cannot be sent to
   them (a user formula's surface) or they cannot start; the render's line says which. Each
   finished band is written into the Render Result at once
   (``begin_result`` / ``end_result`` of that band, so it shows as it finishes), then
   ``update_progress``. ``test_break()`` (Esc) is asked before every band: the render stops, the
   workers are joined, and the bands already written stay.

This is the add-on's one render path. *Render › Render with Analytic* runs Blender's
``render.render`` with this engine; the camera operator (``render.analytic_camera``) and
``scripts/render_camera.py`` run it too, synchronously, holding a :class:`Capture` that the
engine hands the plan and the whole-frame core images (which a Render Result cannot give back
to Python) for their Blender Images and PNG files.

The workers run only the core (NumPy on arrays built before the first tile); every bpy call
happens in the thread Blender calls ``render`` in.
"""

import collections
import contextlib
from dataclasses import dataclass

import bpy
import numpy as np

from .. import core
from ..core import render as core_render
from ..core.render import budget, workers as render_workers
from ..core.render.camera import CroppedCamera
from ..core.triangles import TriangleMesh
from . import analytic_scene, boolean, definition, render_output, world_surface


@dataclass(frozen=True)
class BlenderPass:
    """One of Blender's render passes and the core pass it is made from."""

    #: Blender's pass name (``RenderPass.name``) and its channels.
    name: str
    channels: int
    channel_ids: str
    kind: str
    #: ``ViewLayer`` toggle and its label in View Layer › Passes.
    toggle: str
    label: str
    #: The core pass (``core.render.PASSES``) it is written from.
    core: str


#: Blender's passes in Render Result order (Cycles' names, channels and toggles).
PASSES = (
    BlenderPass("Combined", 4, "RGBA", "COLOR", "use_pass_combined", "Combined", "shaded"),
    BlenderPass("Depth", 1, "Z", "VALUE", "use_pass_z", "Z", "depth"),
    BlenderPass("Normal", 3, "XYZ", "VECTOR", "use_pass_normal", "Normal", "normal"),
    BlenderPass("IndexOB", 1, "X", "VALUE", "use_pass_object_index", "Object Index", "index"),
    BlenderPass("UV", 3, "UVA", "VECTOR", "use_pass_uv", "UV", "uv"),
)

#: The last renders' reports (one dict per frame and view layer, newest last; see
#: :meth:`AnalyticRenderEngine.render`), read by tests and scripts.
reports = collections.deque(maxlen=64)


def last_report():
    """The newest render report (dict), or None."""
    return reports[-1] if reports else None


# -- passes ------------------------------------------------------------------------------------
def enabled_passes(view_layer):
    """The :data:`PASSES` whose View Layer toggle is on, in order."""
    return [spec for spec in PASSES if getattr(view_layer, spec.toggle)]


def pass_selection(view_layer, film_transparent=False):
    """What a render of ``view_layer`` writes and what it asks of the core.

    Parameters
    ----------
    view_layer : bpy.types.ViewLayer
    film_transparent : bool
        Film › Transparent: Combined's alpha is the coverage, so the core's depth (the ray
        parameter every camera ray finds anyway, no geometry) is planned with the shading.

    Returns
    -------
    written : list of BlenderPass
        The enabled passes.
    core_passes : tuple of str
        The core passes planned, in ``core.render.PASSES`` order.
    skipped : list of BlenderPass
        The passes whose toggle is off: nothing is traced for them.
    """
    written = enabled_passes(view_layer)
    wanted = {spec.core for spec in written}
    if film_transparent and "shaded" in wanted:
        wanted.add("depth")
    core_passes = tuple(name for name in core_render.PASSES if name in wanted)
    skipped = [spec for spec in PASSES if spec not in written]
    return written, core_passes, skipped


def pass_summary(written, core_passes, skipped):
    """One line naming the passes computed (with their core pass) and those skipped."""
    computed = ", ".join(f"{spec.name} ({spec.core})" for spec in written) or "none"
    line = f"computed {computed}"
    extra = sorted(set(core_passes) - {spec.core for spec in written})
    if extra:
        line += f" (also {', '.join(extra)} for Combined's alpha)"
    if skipped:
        line += (
            "; skipped "
            + ", ".join(f"{spec.name}" for spec in skipped)
            + " (off in View Layer › Passes)"
        )
    return line


def band_pixels(spec, images, pass_values, transparent):
    """Render Result pixels of one band of one pass: (rows · width, channels) float32.

    Blender's rows run bottom to top, the core's top to bottom: the band is flipped.

    Parameters
    ----------
    spec : BlenderPass
    images : dict of str → ndarray
        The band's core images (``core.render.RenderResult`` layouts, (h, w[, c])).
    pass_values : (n_instances + 1,) float
        ``Object.pass_index`` of each instance's object, then 0 for "nothing hit".
    transparent : bool
        Film › Transparent: Combined is 0 (alpha 0) where nothing is hit.
    """
    if spec.core == "shaded":
        shaded = images["shaded"]
        rgba = np.ones((*shaded.shape[:2], 4), np.float32)
        rgba[..., :3] = shaded
        if transparent:
            hit = np.isfinite(images["depth"])
            rgba[~hit] = 0.0
    elif spec.core == "depth":
        depth = images["depth"]
        rgba = np.where(np.isfinite(depth), depth, render_output.DEPTH_BACKGROUND)[..., None]
    elif spec.core == "normal":
        rgba = np.nan_to_num(images["normal"], nan=0.0)
    elif spec.core == "index":
        rgba = pass_values[images["index"]][..., None]  # index −1 picks the trailing 0
    else:  # uv: (u, v, 1) where the surface has parameters, 0 elsewhere
        uv = images["uv"]
        has = np.isfinite(uv).all(axis=-1)
        rgba = np.zeros((*uv.shape[:2], 3))
        rgba[has, :2] = uv[has]
        rgba[has, 2] = 1.0
    return np.ascontiguousarray(rgba[::-1], dtype=np.float32).reshape(-1, spec.channels)


# -- border ------------------------------------------------------------------------------------
def border_pixels(settings, width, height):
    """The border's pixels as Blender rounds them: (x0, x1, y0, y1), rows counted from the bottom.

    Blender multiplies the float border by the frame size in single precision and truncates
    (``render_init_from_main``); measured against Blender's own uncropped result on 4.2 and 5.2.
    Without ``use_border`` the whole frame.

    Raises
    ------
    ValueError
        If the border holds no pixel (naming Render › Format › Render Region).
    """
    if not settings.use_border:
        return 0, width, 0, height
    f32 = np.float32
    x0, x1 = (
        int(f32(value) * f32(width)) for value in (settings.border_min_x, settings.border_max_x)
    )
    y0, y1 = (
        int(f32(value) * f32(height)) for value in (settings.border_min_y, settings.border_max_y)
    )
    if x1 <= x0 or y1 <= y0:
        raise ValueError(f"the Render Region (border) holds no pixel of the {width}×{height} frame")
    return x0, x1, y0, y1


def mesh_triangles(evaluated):
    """(vertices (n, 3), triangles (m, 3)) of an evaluated mesh object, in its own frame."""
    mesh = evaluated.to_mesh()
    try:
        mesh.calc_loop_triangles()
        vertices = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
        mesh.vertices.foreach_get("co", vertices)
        triangles = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
        mesh.loop_triangles.foreach_get("vertices", triangles)
    finally:
        evaluated.to_mesh_clear()
    return vertices.reshape(-1, 3).astype(np.float64), triangles.reshape(-1, 3)


# -- the scene, from the engine's depsgraph ----------------------------------------------------
def evaluated_instance(obj, depsgraph):
    """The world ``core.Instance`` of an analytic object with its definition *as evaluated*.

    ``world_surface.world_surface`` reads the original object's definition, which a render's
    own depsgraph does not write back (animation writes evaluated values to the original only
    for the viewport's depsgraph); this reads ``obj.evaluated_get(depsgraph).analytic_surface``
    and is otherwise the same (evaluated matrix, Simple Deform modifiers).

    Raises
    ------
    ValueError
        If the definition is invalid, a modifier is not supported or the matrix is singular;
        the message names the object.
    """
    if boolean.is_boolean(obj):
        return boolean.world_solid(obj, depsgraph)
    evaluated = obj.evaluated_get(depsgraph)
    props = evaluated.analytic_surface
    problems = world_surface.unsupported_modifiers(obj)
    if problems:
        raise world_surface.UnsupportedDeformation(f"'{obj.name}': " + "; ".join(problems))
    try:
        surface = definition.surface_from_values(
            props.family, definition.family_values(props.family, props)
        )
        placement = core.Affine(world_surface.matrix_array(evaluated.matrix_world))
        deformations = world_surface.simple_deforms(
            obj, depsgraph, world_surface.mesh_vertices(obj.data)
        )
    except world_surface.UnsupportedDeformation:
        raise
    except ValueError as error:
        raise ValueError(f"'{obj.name}': {error}") from None
    if not deformations:
        return core.Instance(surface, placement, obj.name)
    return core.Instance(
        core.DeformedSurface(surface, deformations, placement, obj.name), None, obj.name
    )


def build_scene(depsgraph):
    """(core.Scene, objects, problems) of what ``depsgraph`` renders.

    Analytic objects drawn directly first (the depsgraph's non-instance entries: a render
    depsgraph holds only what renders), then instances of analytic objects
    (``analytic_scene.depsgraph_instances``, each placed by ``analytic_scene.placed_at``, as the
    pick's scene places them); then ordinary meshes, drawn or instanced, as their evaluated
    triangles (:class:`TriangleMesh`, one per mesh object, placed by each entry's matrix).
    Objects that cannot be built are left out and described in ``problems``. Curves, text and
    other object types are not rendered.
    """
    instances, objects, problems = [], [], []
    _add_analytic(depsgraph, instances, objects, problems)
    _add_meshes(depsgraph, instances, objects, problems)
    return core.Scene(instances), objects, problems


def _add_analytic(depsgraph, instances, objects, problems):
    """Analytic objects drawn directly, then their instances, appended to the lists.

    Each object is built once (:func:`evaluated_instance`), however often it is instanced; an
    object that cannot be built, or an instance with a singular matrix, is a problem instead.
    """
    built = {}

    def instance(obj):
        if obj.name not in built:
            try:
                built[obj.name] = evaluated_instance(obj, depsgraph)
            except ValueError as error:
                built[obj.name] = None
                problems.append(str(error))
        return built[obj.name]

    for entry in depsgraph.object_instances:
        if entry.is_instance:
            continue
        obj = entry.object.original
        if not boolean.is_analytic_object(obj) or obj.hide_render:
            continue
        if instance(obj) is not None:
            instances.append(built[obj.name])
            objects.append(obj)
    for obj, matrix, parent in analytic_scene.depsgraph_instances(depsgraph, for_render=True):
        if instance(obj) is None:
            continue
        try:
            instances.append(
                analytic_scene.placed_at(built[obj.name], matrix, f"{obj.name} in {parent}")
            )
            objects.append(obj)
        except ValueError as error:  # a singular instance matrix
            problems.append(f"'{obj.name}' instanced by '{parent}': {error}")


def _add_meshes(depsgraph, instances, objects, problems):
    """Ordinary meshes, drawn directly or instanced, as their evaluated triangles.

    One :class:`TriangleMesh` per mesh object, placed by each entry's matrix; NaN or infinite
    vertices, or a zero scale, are problems instead.
    """
    meshes = {}
    for entry in depsgraph.object_instances:
        obj = entry.object.original
        if obj.type != "MESH" or boolean.is_analytic_object(obj) or obj.hide_render:
            continue
        parent = entry.parent.original if entry.is_instance and entry.parent else None
        if parent is not None and parent.hide_render:
            continue
        if obj.name not in meshes:
            try:
                meshes[obj.name] = TriangleMesh(*mesh_triangles(entry.object))
            except ValueError as error:  # NaN or infinite vertices
                meshes[obj.name] = None
                problems.append(f"mesh '{obj.name}': {error}")
        if meshes[obj.name] is None:
            continue
        name = obj.name if parent is None else f"{obj.name} in {parent.name}"
        try:
            instances.append(
                core.Instance(
                    meshes[obj.name], world_surface.matrix_array(entry.matrix_world), name
                )
            )
            objects.append(obj)
        except ValueError as error:  # a zero scale
            problems.append(f"mesh '{name}': {error}")


def light_of(obj, depsgraph):
    """``core.render.Light`` of a light object as ``depsgraph`` evaluates it.

    The energy is the animated one and the placement the evaluated ``matrix_world``;
    ``visible`` is False when the light is disabled for renders.
    """
    evaluated = obj.evaluated_get(depsgraph)
    data = evaluated.data
    matrix = world_surface.matrix_array(evaluated.matrix_world)
    axis = -matrix[:3, 2]
    return core_render.Light(
        kind=data.type,
        energy=float(data.energy),
        color=tuple(data.color),
        location=tuple(matrix[:3, 3]),
        direction=tuple(axis / np.linalg.norm(axis)) if np.any(axis) else (0.0, 0.0, -1.0),
        spot_size=float(getattr(data, "spot_size", core_render.Light.spot_size)),
        spot_blend=float(getattr(data, "spot_blend", core_render.Light.spot_blend)),
        cast_shadow=bool(data.use_shadow),
        visible=not obj.original.hide_render,
        name=obj.original.name,
    )


def depsgraph_lights(depsgraph):
    """``core.render.Light`` of every light object the depsgraph draws (instances aside).

    A render's depsgraph holds only what renders: a light disabled for renders is not in it.
    """
    return [
        light_of(entry.object, depsgraph)
        for entry in depsgraph.object_instances
        if not entry.is_instance and entry.object.type == "LIGHT"
    ]


#: Shader nodes whose unlinked colour input is the diffuse albedo, by node type.
_ALBEDO_INPUTS = {"BSDF_PRINCIPLED": "Base Color", "BSDF_DIFFUSE": "Color"}


#: Albedo of objects whose material gives none (and of objects without a material): the core's.
DEFAULT_ALBEDO = core_render.plan.DEFAULT_ALBEDO


def viewport_albedo(obj):
    """The active material's viewport colour, else :data:`DEFAULT_ALBEDO`.

    A colour with a NaN or infinite channel (Python can store one) would make NaN pixels:
    :data:`DEFAULT_ALBEDO` is used instead (see :func:`albedo_problem`).
    """
    material = obj.active_material
    if material is None:
        return DEFAULT_ALBEDO
    color = tuple(float(c) for c in material.diffuse_color[:3])
    return color if np.isfinite(color).all() else DEFAULT_ALBEDO


def albedo_problem(obj):
    """Why :func:`viewport_albedo` did not use ``obj``'s material colour, or ``''``."""
    material = obj.active_material
    if (
        material is not None
        and not np.isfinite(np.array(material.diffuse_color[:3], dtype=np.float64)).all()
    ):
        # Read after the render's "Left out: ": what is left out is the colour.
        return (
            f"the colour of '{obj.name}': material '{material.name}' has a non-finite "
            f"viewport colour {tuple(material.diffuse_color[:3])}, the default grey is used"
        )
    return ""


def material_albedo(obj):
    """Diffuse colour of ``obj``: its material's surface shader colour, else the viewport colour.

    The shader linked to the active Material Output's Surface (a Principled BSDF's Base Color,
    a Diffuse BSDF's Color) when that input is a plain colour; otherwise (a texture, another
    shader, no node tree) :func:`viewport_albedo` (the material's viewport colour, or the
    default grey). A non-finite colour also falls back there.
    """
    material = obj.active_material
    tree = getattr(material, "node_tree", None) if material is not None else None
    # Blender 5 materials always use their nodes (``use_nodes`` is deprecated there).
    if tree is not None and (bpy.app.version >= (5, 0, 0) or material.use_nodes):
        output = tree.get_output_node("ALL")
        links = output.inputs["Surface"].links if output is not None else ()
        if links:
            shader = links[0].from_node
            socket = shader.inputs.get(_ALBEDO_INPUTS.get(shader.type, ""))
            if socket is not None and not socket.is_linked:
                color = tuple(float(c) for c in socket.default_value[:3])
                if np.isfinite(color).all():
                    return color
    return viewport_albedo(obj)


@dataclass
class Frame:
    """Everything one render of a frame and view layer needs, made before any ray is traced."""

    plan: object
    objects: list
    problems: list
    written: list
    core_passes: tuple
    skipped: list
    #: Border pixels (x0, x1, y0, y1), rows from the bottom, and the full frame's size.
    border: tuple
    full_size: tuple
    transparent: bool
    view_layer: str


def _mib(count):
    return f"{count / 2**20:,.0f} MiB"


def refuse_memory(needed, label):
    """Refuse (``ValueError``) a render whose estimated peak exceeds ``budget.memory_limit()``.

    ``core.render.budget`` bounds the camera operator's Blender Images, made after the tiles are
    freed (the operator checks with it, :class:`Capture`); an engine's Render Result is held by
    Blender while the tiles are traced, so the peak here is all three parts at once (pass
    arrays, tiles in flight, Render Result and pixel temporaries). The budget's image part (a
    float RGBA Image per pass and the operator's whole-frame pixel temporaries) is more than a
    Render Result takes (its passes' channels in float32, written band by band): an upper bound,
    as the budget means it to be.

    Parameters
    ----------
    needed : core.render.budget.MemoryEstimate
    label : str
        The resolution as the message names it (the Format panel's labels).
    """
    peak = needed.frame + needed.tiles + needed.images
    limit, text = budget.memory_limit()
    if peak > limit:
        raise ValueError(
            f"{label} needs an estimated {_mib(peak)} (pass arrays "
            f"{_mib(needed.frame)}, tiles in flight {_mib(needed.tiles)} on "
            f"{needed.threads} threads, Render Result and pixel copies "
            f"{_mib(needed.images)}), more "
            f"than the limit of {text}; lower the Resolution or its %, render a "
            f"Render Region, turn passes off or use fewer Threads"
        )


def explicit_selection(passes, film_transparent=False):
    """As :func:`pass_selection`, for core pass names given instead of the View Layer's toggles.

    Parameters
    ----------
    passes : iterable of str
        Core pass names (``core.render.PASSES``); each is written as its Blender pass.

    Raises
    ------
    ValueError
        For a name that is not a core pass.
    """
    wanted = set(passes)
    unknown = sorted(wanted - set(core_render.PASSES))
    if unknown:
        raise ValueError(f"passes must be of {core_render.PASSES}, got {unknown}")
    written = [spec for spec in PASSES if spec.core in wanted]
    if film_transparent and "shaded" in wanted:
        wanted.add("depth")
    core_passes = tuple(name for name in core_render.PASSES if name in wanted)
    return written, core_passes, [spec for spec in PASSES if spec not in written]


def prepare(depsgraph, camera_object=None, passes=None, everything=False, check_memory=True):
    """Plan the render of ``depsgraph``'s frame and view layer (see the module docstring).

    Parameters
    ----------
    depsgraph : bpy.types.Depsgraph
        The render's (``RenderEngine.render``), or a viewport's (what it shows) for scripts.
    camera_object : bpy.types.Object, optional
        The engine's ``camera_override``; default the scene camera.
    passes : iterable of str, optional
        Core pass names instead of the View Layer's pass toggles (:func:`explicit_selection`).
    everything : bool
        ``core.render.make_plan``'s benchmark baseline: every pass and effect, no culling.
    check_memory : bool
        Refuse with :func:`refuse_memory` (the camera operator checks with its own figures).

    Raises
    ------
    ValueError
        Without a camera, for a panoramic one, an empty border, invalid scene values, or when
        the render would need more memory than there is (:func:`refuse_memory`).
    """
    scene = depsgraph.scene_eval
    view_layer = depsgraph.view_layer
    camera_object = camera_object or depsgraph.scene.camera
    if camera_object is None:
        raise ValueError("the scene has no camera")
    camera = camera_object.evaluated_get(depsgraph)
    settings = scene.render
    written, core_passes, skipped = (
        pass_selection(view_layer, settings.film_transparent)
        if passes is None
        else explicit_selection(passes, settings.film_transparent)
    )
    full = analytic_scene.camera_model(scene, camera, depsgraph)
    width, height = full.size
    border, cropped = _bordered(full, settings)
    # Memory: refused before the scene is built (cheapest surfaces, no shadows), then on the plan.
    threads = _threads(settings)
    label = (
        f"Resolution {settings.resolution_x}×{settings.resolution_y} at "
        f"{settings.resolution_percentage}% ({cropped.size[0]}×{cropped.size[1]} pixels "
        f"traced)"
    )
    if check_memory:
        refuse_memory(budget.estimate(*cropped.size, core_passes, threads, processes=True), label)
    core_scene, objects, problems = build_scene(depsgraph)
    problems = problems + sorted({albedo_problem(obj) for obj in objects} - {""})
    plan = core_render.make_plan(
        core_scene,
        cropped,
        core_passes,
        depsgraph_lights(depsgraph),
        analytic_scene.world_color(scene),
        albedo=[material_albedo(obj) for obj in objects] or None,
        everything=everything,
    )
    if check_memory:
        refuse_memory(budget.plan_estimate(plan, threads, processes=True), label)
    return Frame(
        plan=plan,
        objects=objects,
        problems=problems,
        written=written,
        core_passes=tuple(plan.passes),
        skipped=skipped,
        border=border,
        full_size=(width, height),
        transparent=bool(settings.film_transparent),
        view_layer=view_layer.name,
    )


def _bordered(full, settings):
    """(border pixels, camera) of the Render Region: the full camera's own rays of its pixels.

    Without ``use_border`` (or a border over the whole frame) the camera is ``full`` itself.
    """
    width, height = full.size
    border = border_pixels(settings, width, height)
    x0, x1, y0, y1 = border
    if border == (0, width, 0, height):
        return border, full
    return border, CroppedCamera(full, (x0, x1), (height - y1, height - y0))


# -- the camera operator's hold on the next render ---------------------------------------------
class Capture:
    """What the camera operator (``render.analytic_camera``) asks of the engine's next render.

    The operator renders through Blender's own ``render.render`` (so it sees exactly what F12
    renders: the render depsgraph, render visibility and modifiers); while a capture is active
    (:func:`capturing`) the engine hands it what the Render Result cannot give back to Python:
    the plan, the objects and the whole-frame core images.

    Parameters
    ----------
    everything : bool
        Plan every pass and effect, no culling (``make_plan``'s benchmark baseline).
    progress : callable(fraction) -> bool, optional
        Called after every band; returning False stops the render (nothing is kept).
    check_plan : callable(plan), optional
        Called on the plan before any ray is traced; a ``ValueError`` refuses the render
        (the operator's memory figures) and becomes the render's error.
    """

    def __init__(self, everything=False, progress=None, check_plan=None):
        self.everything = bool(everything)
        self.progress = progress
        self.check_plan = check_plan
        #: Set by the render: its :class:`Frame`, the finished ``core.render.RenderResult``
        #: (None when cancelled or refused), its report (see :data:`reports`).
        self.frame = None
        self.result = None
        self.report = None

    def stopped(self, fraction):
        """Whether ``progress`` asks to stop at ``fraction``."""
        return self.progress is not None and self.progress(fraction) is False


_captures = []


@contextlib.contextmanager
def capturing(capture):
    """Hand ``capture`` to the renders made inside the ``with`` (the innermost one wins)."""
    _captures.append(capture)
    try:
        yield capture
    finally:
        _captures.remove(capture)


def _capture():
    return _captures[-1] if _captures else None


class BandRender(core_render.Render):
    """``core.render.Render`` that also keeps each collected tile's band until it is taken.

    ``Render`` gathers finished tiles into whole-frame images for its result; the engine needs
    each band as it finishes, to write it into the Render Result at once. ``_collected`` is the
    one place every finished tile passes through (from :meth:`step` and :meth:`advance`).
    """

    def __init__(self, plan, threads=None):
        # Worker processes on several cores (the plan pickled to them), threads otherwise
        # (core.render.Render falls back by itself and says why in stats["workers"]).
        super().__init__(plan, threads, processes="spawn")
        self._bands = []

    def _collected(self, traced):
        super()._collected(traced)
        tile = traced[0]
        start, stop = self.tiles[tile]
        # Tiles write their rows straight into the whole-frame images: the band is a view.
        self._bands.append(
            (start, stop, {name: image[start:stop] for name, image in self._images.items()})
        )

    def take_bands(self):
        """The (start row, stop row, images) of the tiles collected since the last call."""
        bands, self._bands = self._bands, []
        return bands


def _workers_label(job):
    """What traced the tiles, for the render's line: "worker processes", "threads (why)"."""
    workers = job.stats["workers"]
    if job.threads == 1:
        return "thread"
    if workers.startswith("threads: "):
        return f"threads ({workers.removeprefix('threads: ')})"
    return workers


def _threads(settings):
    """Performance › Threads (Blender's count in Auto mode), at least 1."""
    return max(1, int(getattr(settings, "threads", 1) or 1))


class AnalyticRenderEngine(bpy.types.RenderEngine):
    """Renders analytic objects exactly, through the core's render plan (module docstring)."""

    bl_idname = "ANALYTIC"
    bl_label = "Analytic"
    bl_use_preview = False
    bl_use_postprocess = True
    bl_use_shading_nodes_custom = False
    #: No viewport drawing of its own: Material Preview and Rendered shading use EEVEE.
    bl_use_eevee_viewport = True

    def update_render_passes(self, scene=None, renderlayer=None):
        """Register the enabled passes of ``renderlayer`` (compositor and File Output nodes)."""
        for spec in enabled_passes(renderlayer):
            self.register_pass(
                scene, renderlayer, spec.name, spec.channels, spec.channel_ids, spec.kind
            )

    def render(self, depsgraph):
        """Render ``depsgraph``'s frame and view layer into the Render Result, band by band.

        1. the frame is planned (:func:`prepare`; a refusal is an ERROR report and nothing is
           written); 2. its tiles are traced and each band written as it finishes
           (:meth:`_trace_bands`); 3. the render's line is reported (:meth:`_finish`).
        """
        report = {
            "frame": depsgraph.scene_eval.frame_current,
            "view_layer": depsgraph.view_layer.name,
            "error": "",
            "cancelled": False,
            "bands_written": 0,
        }
        reports.append(report)
        capture = _capture()
        if capture is not None:
            capture.report = report
        try:
            frame = self._prepared(depsgraph, capture)
        except ValueError as error:
            self._fail(report, error)
            return
        summary = pass_summary(frame.written, frame.core_passes, frame.skipped)
        self._describe(report, frame, summary)
        job = BandRender(frame.plan, _threads(depsgraph.scene_eval.render))
        try:
            self._trace_bands(job, frame, report, capture, summary)
        except render_workers.WorkerError as error:
            # A worker process failed (its traceback or exit status is in the message): no
            # result, the bands written so far stay (``finally`` stops the job), and Blender
            # goes on.
            self._fail(report, error)
            return
        finally:
            if not job.done or report["cancelled"]:
                job.cancel()
        self._finish(job, frame, report, capture, summary)

    def _prepared(self, depsgraph, capture):
        """Step 1: :func:`prepare` of the frame, as a capturing operator asks for it."""
        if capture is None:
            return prepare(depsgraph, self.camera_override)
        frame = prepare(
            depsgraph,
            self.camera_override,
            everything=capture.everything,
            check_memory=capture.check_plan is None,
        )
        capture.frame = frame
        if capture.check_plan is not None:
            capture.check_plan(frame.plan)
        return frame

    def _fail(self, report, error):
        """An ERROR report (and the Render window's error) for a render that stops."""
        message = f"Analytic render: {error}"
        report["error"] = message
        self.error_set(message)
        self.report({"ERROR"}, message)

    def _describe(self, report, frame, summary):
        """What the plan computes and leaves out, in the report.

        Each problem of the scene (a mesh with NaN vertices, an unsupported object) is also a
        WARNING report.
        """
        plan = frame.plan
        report.update(
            size=list(plan.size),
            full_size=list(frame.full_size),
            border=list(frame.border),
            written=[spec.name for spec in frame.written],
            computed=list(frame.core_passes),
            skipped=[spec.name for spec in frame.skipped],
            summary=summary,
            plan=plan.describe(),
            objects=[obj.name for obj in frame.objects],
            problems=frame.problems,
            tiles=len(plan.tiles),
        )
        for problem in frame.problems:
            self.report({"WARNING"}, f"Left out: {problem}")

    def _trace_bands(self, job, frame, report, capture, summary):
        """Step 2: trace the tiles and write each finished band, until done or stopped.

        Esc (``test_break``) is asked before every wait and a capturing operator's progress
        after every band; either sets ``report["cancelled"]``.
        """
        tiles = len(frame.plan.tiles)
        pass_values = np.array([float(obj.pass_index) for obj in frame.objects] + [0.0])
        self.update_stats("", f"Analytic | {summary}")
        while not job.done:
            if self._escape_pressed():
                report["cancelled"] = True
                return
            if job.threads == 1:
                job.step()
            else:
                job.advance(timeout=None)
            for start, stop, images in job.take_bands():
                self._write_band(frame, start, stop, images, pass_values)
                report["bands_written"] += 1
                # The operator's progress is asked after every band (as Render.run asks).
                if capture is not None and capture.stopped(report["bands_written"] / tiles):
                    report["cancelled"] = True
                    break
            self.update_progress(job.progress)
            self.update_stats("", f"Analytic | band {report['bands_written']}/{tiles} | {summary}")
            if report["cancelled"]:
                return

    def _finish(self, job, frame, report, capture, summary):
        """Step 3: the render's counts into the report, and its line (stats and INFO)."""
        plan = frame.plan
        report["stats"] = dict(job.stats)
        if capture is not None and not report["cancelled"]:
            capture.result = job.result()
        state = "cancelled" if report["cancelled"] else "done"
        line = (
            f"Analytic {plan.size[0]}×{plan.size[1]} {state}: {summary}; "
            f"{job.stats['camera_rays']} camera rays, {job.stats['shadow_rays']} shadow rays, "
            f"{job.stats['seconds']:.2f} s on {job.threads} {_workers_label(job)}"
        )
        report["line"] = line
        self.update_stats("", line)
        self.report({"INFO"}, line)

    def _escape_pressed(self):
        """``test_break()``: Esc in the Render window, or Blender quitting."""
        return self.test_break()

    def _write_band(self, frame, start, stop, images, pass_values):
        """Write image rows [start, stop) (from the top) of every enabled pass, and show them."""
        width, height = frame.plan.size
        rect = (0, height - stop, width, stop - start)  # Blender's rows count from the bottom
        result = self.begin_result(*rect, layer=frame.view_layer)
        try:
            self._fill_band(result, rect, frame, images, pass_values)
        finally:
            self.end_result(result)

    def _fill_band(self, result, rect, frame, images, pass_values):
        """Copy a band's pixels into the passes of ``result`` (the band's own Render Result)."""
        layer = result.layers[0]
        for spec in frame.written:
            layer.passes[spec.name].rect.foreach_set(
                band_pixels(spec, images, pass_values, frame.transparent).ravel()
            )


class VIEWLAYER_PT_analytic_passes(bpy.types.Panel):
    """View Layer › Passes for the Analytic engine: the toggles it reads."""

    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "view_layer"
    bl_label = "Passes"
    COMPAT_ENGINES = {AnalyticRenderEngine.bl_idname}

    @classmethod
    def poll(cls, context):
        """Shown only while the Analytic engine is the scene's renderer."""
        return context.engine in cls.COMPAT_ENGINES

    def draw(self, context):
        """The view layer's pass toggles the engine can write."""
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        column = layout.column(heading="Include", align=True)
        for spec in PASSES:
            column.prop(context.view_layer, spec.toggle, text=spec.label)


classes = (AnalyticRenderEngine, VIEWLAYER_PT_analytic_passes)

#: Blender's own helper: registers ``classes`` in order, unregisters them in reverse.
_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)

#: Blender's panels the engine shows as Blender's own renderers do (Output › Format, Frame
#: Range, Output path, Color Management, ...): every panel that lists the reference engine
#: ``BLENDER_RENDER`` in ``COMPAT_ENGINES``, as Blender's "Custom Render Engine" template does,
#: but for the view-layer pass panels (the engine draws its own).
_EXCLUDED_PANELS = {"VIEWLAYER_PT_filter", "VIEWLAYER_PT_layer_passes"}


def _compatible_panels():
    return [
        panel
        for panel in bpy.types.Panel.__subclasses__()
        if "BLENDER_RENDER" in getattr(panel, "COMPAT_ENGINES", ())
        and panel.__name__ not in _EXCLUDED_PANELS
    ]


def register():
    """Register the engine and its panel, and show Blender's output panels for it."""
    _register_classes()
    for panel in _compatible_panels():
        panel.COMPAT_ENGINES.add(AnalyticRenderEngine.bl_idname)


def unregister():
    """Undo :func:`register` and stop the render worker processes."""
    for panel in _compatible_panels():
        panel.COMPAT_ENGINES.discard(AnalyticRenderEngine.bl_idname)
    _unregister_classes()
    # The worker processes belong to this copy of the core: a re-enabled add-on starts its own.
    render_workers.shutdown()
