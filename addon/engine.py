"""The "Analytic" render engine: F12, Ctrl+F12 and ``blender -b … -E ANALYTIC -a``.

:class:`AnalyticRenderEngine` (``bl_idname = "ANALYTIC"``) maps Blender's engine API onto the
core's render plan (``core.render.make_plan`` / ``core.render.Render``):

1. **Scene.** ``render(depsgraph)`` reads everything from the depsgraph Blender made for this
   frame and view layer (:func:`build_scene`): each analytic object's definition from its
   *evaluated* copy (``obj.evaluated_get(depsgraph).analytic_surface``, so frame N renders frame
   N's keyed and driven parameters whatever the original holds), its evaluated ``matrix_world``
   and Simple Deform modifiers (:func:`evaluated_instance`), instances made by collections or
   geometry nodes, ordinary meshes as their evaluated triangles (:class:`TriangleMesh`, so they
   occlude and shadow analytic objects), the evaluated camera (``camera_override`` or the scene
   camera), the lights, the world and each object's albedo (its material's Principled or
   Diffuse BSDF colour, else its viewport colour: :func:`material_albedo`).
2. **Passes.** The view layer's toggles (``use_pass_combined``, ``use_pass_z``,
   ``use_pass_normal``, ``use_pass_object_index``, ``use_pass_uv``) choose Blender's passes
   (:data:`PASSES`); :meth:`AnalyticRenderEngine.update_render_passes` registers the same ones,
   so the compositor and File Output nodes see them. Each maps to one core pass, and only the
   core passes of enabled Blender passes are planned (:func:`pass_selection`): with Combined
   off there is no shading and no shadow ray; with only Depth and Object Index no geometry is
   computed at hits. The render says what it computed and skipped in the Render window's stats
   line (``update_stats``), in an INFO ``report`` and in :data:`reports`.
3. **Border.** With ``render.use_border`` only the border's pixels are traced (Blender's rounding
   of the border to pixels, :func:`border_pixels`) through :class:`CroppedCamera`: the full
   camera's own rays of those pixels, so a border render equals that region of a full render.
   Blender makes the Render Result the border's size; without ``use_crop_to_border`` Blender
   itself puts it back into the full frame.
4. **Tiles.** The plan's tiles (bands of whole rows) are traced on worker threads (Performance ›
   Threads) by :class:`BandRender`; each finished band is written into the Render Result at once
   (``begin_result`` / ``end_result`` of that band, so it shows as it finishes), then
   ``update_progress``. ``test_break()`` (Esc) is asked before every band: the render stops, the
   workers are joined, and the bands already written stay.

The workers run only the core (NumPy on arrays built before the first tile); every bpy call
happens in the thread Blender calls ``render`` in.
"""

import collections
import types
from dataclasses import dataclass

import bpy
import numpy as np

from .. import core
from ..core import render as core_render
from ..core.accel import BVH, widen_boxes
from ..core.render import budget
from ..core.rays import Hits
from ..core.surface import Surface
from ..core.tolerances import ERROR_SAFETY, POINT_ROUNDINGS, VALUE_ROUNDINGS, gamma
from . import analytic_scene, definition, world_surface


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
        line += "; skipped " + ", ".join(f"{spec.name}" for spec in skipped) + \
            " (off in View Layer › Passes)"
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
        rgba = np.where(np.isfinite(depth), depth, analytic_scene.DEPTH_BACKGROUND)[..., None]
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
    x0, x1 = (int(f32(value) * f32(width)) for value in (settings.border_min_x,
                                                          settings.border_max_x))
    y0, y1 = (int(f32(value) * f32(height)) for value in (settings.border_min_y,
                                                           settings.border_max_y))
    if x1 <= x0 or y1 <= y0:
        raise ValueError(f"the Render Region (border) holds no pixel of the {width}×{height} "
                         f"frame")
    return x0, x1, y0, y1


class CroppedCamera:
    """The pixels ``columns`` × ``rows`` of a ``core.render.Camera``, as a camera of that size.

    What ``core.render.make_plan`` and ``Render`` ask of a camera (``size``, ``rays``,
    ``view_plane``, ``world_from_camera``, ``is_perspective``, the clipping range) for only those
    pixels. Its rays are the full camera's rays of those pixels, bit for bit; its view plane is
    the full plane's sub-rectangle (used only for culling, which has a pixel of margin).

    Parameters
    ----------
    camera : core.render.Camera
    columns : (int, int)
        First and past-the-last image column.
    rows : (int, int)
        First and past-the-last image row, counted from the top (the core's reading order).
    """

    def __init__(self, camera, columns, rows):
        width, height = camera.size
        (c0, c1), (r0, r1) = columns, rows
        if not (0 <= c0 < c1 <= width and 0 <= r0 < r1 <= height):
            raise ValueError(f"columns {columns} and rows {rows} must lie in the "
                             f"{width}×{height} frame")
        self.camera = camera
        self.columns = (int(c0), int(c1))
        self.rows = (int(r0), int(r1))

    @property
    def size(self):
        return self.columns[1] - self.columns[0], self.rows[1] - self.rows[0]

    @property
    def is_perspective(self):
        return self.camera.is_perspective

    @property
    def clip_start(self):
        return self.camera.clip_start

    @property
    def clip_end(self):
        return self.camera.clip_end

    def world_from_camera(self):
        return self.camera.world_from_camera()

    def view_plane(self):
        """(x_min, x_max, y_min, y_max) of the cropped pixels in camera space."""
        x_min, x_max, y_min, y_max = self.camera.view_plane()
        width, height = self.camera.size
        column, row = (x_max - x_min) / width, (y_max - y_min) / height
        return (x_min + self.columns[0] * column, x_min + self.columns[1] * column,
                y_max - self.rows[1] * row, y_max - self.rows[0] * row)

    def rays(self, rows=None, columns=None):
        """The full camera's rays of the cropped pixels of ``rows`` and ``columns`` (cropped
        indices, 0 = top left), bit for bit (``Camera.rays`` of a subset gives the same sums)."""
        rows = np.arange(self.size[1]) if rows is None else np.asarray(rows)
        columns = np.arange(self.size[0]) if columns is None else np.asarray(columns)
        return self.camera.rays(rows + self.rows[0], columns + self.columns[0])


# -- ordinary meshes ---------------------------------------------------------------------------
class TriangleMesh(Surface):
    """An ordinary Blender mesh as its triangles: a ``core.Surface`` in the object's frame.

    Each ray meets the triangles its hierarchy (``core.accel.BVH`` over the triangles' boxes)
    lets through, by the watertight ray–triangle test of Woop, Benthin and Wald (2013, JCGT 2(1),
    "Watertight Ray/Triangle Intersection"; PBRT-v4 §6.5.3) in float64: the vertices are moved
    to the ray's frame (origin at the ray's origin, the direction's largest axis as z, sheared
    onto it), and a pair hits where the three edge functions have one sign (zero included:
    edges and corners belong to the triangles). An edge shared by two triangles gets the same
    edge function with the same or the opposite sign in both, so a ray through it never falls
    between them. The nearest hit wins. Normals are the faces' own (the mesh's winding, as
    Blender's flat face normal), uv is NaN (no surface parameters), ``part`` the triangle.

    The hit's ``error`` bounds its distance along the ray to the exact plane of its triangle as
    the implicit family does for F(p) = n·(p − v0): the residual |F(p̃)| plus the rounding of
    its evaluation (``VALUE_ROUNDINGS``) and of p̃ itself (``POINT_ROUNDINGS``), divided by the
    cosine between ray and normal, times ``ERROR_SAFETY``.

    Parameters
    ----------
    vertices : (n, 3) float
    triangles : (m, 3) int
        Vertex indices of each triangle.
    """

    def __init__(self, vertices, triangles):
        vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
        if not np.isfinite(vertices).all():
            raise ValueError("vertices must be finite")
        if triangles.size and (triangles.min() < 0 or triangles.max() >= len(vertices)):
            raise ValueError("triangles must index vertices")
        self.corners = vertices[triangles]                           # (m, 3, 3)
        self.face_normal = np.cross(self.corners[:, 1] - self.corners[:, 0],
                                    self.corners[:, 2] - self.corners[:, 0])
        # Degenerate triangles (no area) are never hit.
        self.keep = np.flatnonzero(np.linalg.norm(self.face_normal, axis=1) > 0.0)
        lo, hi = widen_boxes(self.corners.min(axis=1)[self.keep],
                             self.corners.max(axis=1)[self.keep])
        self.bvh = BVH(lo, hi) if self.keep.size else None
        self._lo = vertices.min(axis=0) if len(vertices) else np.zeros(3)
        self._hi = vertices.max(axis=0) if len(vertices) else np.zeros(3)

    def bounds(self):
        return self._lo.copy(), self._hi.copy()

    def _pairs(self, rays, ray, triangle):
        """(inside, t) of (ray, triangle) pairs: the watertight test (class docstring)."""
        directions = rays.directions[ray]
        # Permute so that z is the direction's largest axis (x, y keep the handedness).
        kz = np.argmax(np.abs(directions), axis=1)
        kx = (kz + 1) % 3
        ky = (kx + 1) % 3
        rows = np.arange(ray.size)
        d = directions[rows, kz]
        flip = d < 0.0
        kx[flip], ky[flip] = ky[flip], kx[flip].copy()
        shear_x = directions[rows, kx] / d
        shear_y = directions[rows, ky] / d
        relative = self.corners[triangle] - rays.origins[ray][:, None, :]   # (P, 3 corners, 3)
        px = np.take_along_axis(relative, kx[:, None, None], axis=2)[..., 0]
        py = np.take_along_axis(relative, ky[:, None, None], axis=2)[..., 0]
        pz = np.take_along_axis(relative, kz[:, None, None], axis=2)[..., 0]
        # Shear onto the ray: each corner's (x, y) seen along the ray, the same for every
        # triangle that shares the corner.
        px -= shear_x[:, None] * pz
        py -= shear_y[:, None] * pz
        (ax, bx, cx), (ay, by, cy) = px.T, py.T
        # Edge functions (the same products for a shared edge, at most with their sign swapped).
        u = cx * by - cy * bx
        v = ax * cy - ay * cx
        w = bx * ay - by * ax
        same_sign = (((u >= 0.0) & (v >= 0.0) & (w >= 0.0))
                     | ((u <= 0.0) & (v <= 0.0) & (w <= 0.0)))
        det = u + v + w
        with np.errstate(divide="ignore", invalid="ignore"):
            # Scaled hit distance over the determinant: z of the sheared frame is t·d_z.
            t = (u * pz[:, 0] + v * pz[:, 1] + w * pz[:, 2]) / (det * d)
        inside = (same_sign & (det != 0.0) & (t >= rays.t_min[ray]) & (t < rays.t_max[ray]))
        return inside, t

    def _intersect(self, rays, fields, stats):
        count = len(rays)
        best = Hits.misses(count)
        if self.bvh is None or count == 0:
            return best
        ray, slot, _ = self.bvh.candidates(rays.origins, rays.directions, rays.t_min,
                                           rays.t_max)
        triangle = self.keep[slot]
        inside, t = self._pairs(rays, ray, triangle)
        ray, triangle, t = ray[inside], triangle[inside], t[inside]
        if ray.size == 0:
            return best
        # The nearest pair of each ray: sort by (ray, t), keep each ray's first.
        order = np.lexsort((t, ray))
        first = order[np.flatnonzero(np.diff(ray[order], prepend=-1))]
        rows, triangle, t = ray[first], triangle[first], t[first]
        best.t[rows] = t
        best.instance[rows] = 0
        best.part[rows] = triangle
        if fields:
            normal = self.face_normal[triangle]
            unit = normal / np.linalg.norm(normal, axis=1)[:, None]
            point = rays.origins[rows] + t[:, None] * rays.directions[rows]
            if "point" in fields:
                best.point[rows] = point
            if "normal" in fields:
                best.normal[rows] = unit
            if "error" in fields:
                # Distance of the rounded point to the exact plane, then along the ray.
                v0 = self.corners[triangle, 0]
                residual = np.abs(np.einsum("ij,ij->i", unit, point - v0))
                size = np.abs(point).max(axis=1)
                plane = (residual + gamma(VALUE_ROUNDINGS) * (size + np.abs(v0).max(axis=1))
                         + gamma(POINT_ROUNDINGS) * size)
                direction = rays.directions[rows]
                cosine = np.abs(np.einsum("ij,ij->i", unit, direction)) / np.linalg.norm(
                    direction, axis=1)
                best.error[rows] = ERROR_SAFETY * plane / cosine
        return best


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
def _matrix(matrix):
    return np.array([list(row) for row in matrix], dtype=np.float64)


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
    evaluated = obj.evaluated_get(depsgraph)
    props = evaluated.analytic_surface
    problems = world_surface.unsupported_modifiers(obj)
    if problems:
        raise world_surface.UnsupportedDeformation(f"'{obj.name}': " + "; ".join(problems))
    try:
        surface = definition.surface_from_values(
            props.family, definition.family_values(props.family, props))
        placement = core.Affine(_matrix(evaluated.matrix_world))
        deformations = world_surface.simple_deforms(obj, depsgraph,
                                                    world_surface.mesh_vertices(obj.data))
    except world_surface.UnsupportedDeformation:
        raise
    except ValueError as error:
        raise ValueError(f"'{obj.name}': {error}") from None
    if not deformations:
        return core.Instance(surface, placement, obj.name)
    return core.Instance(core.DeformedSurface(surface, deformations, placement, obj.name),
                         None, obj.name)


def build_scene(depsgraph):
    """(core.Scene, objects, problems) of what ``depsgraph`` renders.

    Analytic objects drawn directly first (the depsgraph's non-instance entries: a render
    depsgraph holds only what renders), then instances of analytic objects
    (``analytic_scene.depsgraph_instances``, each placed by ``analytic_scene.placed_at``), as the
    camera operator orders them; then ordinary meshes, drawn or instanced, as their evaluated
    triangles (:class:`TriangleMesh`, one per mesh object, placed by each entry's matrix).
    Objects that cannot be built are left out and described in ``problems``. Curves, text and
    other object types are not rendered.
    """
    instances, objects, problems, built = [], [], [], {}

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
        if obj.type != "MESH" or not obj.analytic_surface.is_analytic or obj.hide_render:
            continue
        if instance(obj) is not None:
            instances.append(built[obj.name])
            objects.append(obj)
    for obj, matrix, parent in analytic_scene.depsgraph_instances(depsgraph, for_render=True):
        if instance(obj) is None:
            continue
        try:
            instances.append(analytic_scene.placed_at(built[obj.name], matrix,
                                                      f"{obj.name} in {parent}"))
            objects.append(obj)
        except ValueError as error:  # a singular instance matrix
            problems.append(f"'{obj.name}' instanced by '{parent}': {error}")
    # Ordinary meshes, drawn directly or instanced, as their evaluated triangles.
    meshes = {}
    for entry in depsgraph.object_instances:
        obj = entry.object.original
        if obj.type != "MESH" or obj.analytic_surface.is_analytic or obj.hide_render:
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
            instances.append(core.Instance(meshes[obj.name], _matrix(entry.matrix_world), name))
            objects.append(obj)
        except ValueError as error:  # a zero scale
            problems.append(f"mesh '{name}': {error}")
    return core.Scene(instances), objects, problems


def depsgraph_lights(depsgraph):
    """``core.render.Light`` of every light the depsgraph renders (evaluated: animated energy)."""
    lights = [entry.object for entry in depsgraph.object_instances
              if not entry.is_instance and entry.object.type == "LIGHT"]
    # analytic_scene.scene_lights reads only ``context.view_layer.objects``.
    view = types.SimpleNamespace(view_layer=types.SimpleNamespace(objects=lights))
    return analytic_scene.scene_lights(view, depsgraph)


#: Shader nodes whose unlinked colour input is the diffuse albedo, by node type.
_ALBEDO_INPUTS = {"BSDF_PRINCIPLED": "Base Color", "BSDF_DIFFUSE": "Color"}


def material_albedo(obj):
    """Diffuse colour of ``obj``: its material's surface shader colour, else the viewport colour.

    The shader linked to the active Material Output's Surface (a Principled BSDF's Base Color,
    a Diffuse BSDF's Color) when that input is a plain colour; otherwise (a texture, another
    shader, no node tree) ``analytic_scene.albedo_of`` (the material's viewport colour, or the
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
    return analytic_scene.albedo_of(obj)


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
    return f"{count / 2 ** 20:,.0f} MiB"


def refuse_memory(needed, label):
    """Refuse (``ValueError``) a render whose estimated peak exceeds ``budget.memory_limit()``.

    ``core.render.budget`` bounds the camera operator's render, whose Blender Images are made
    after the tiles are freed; an engine's Render Result is held by Blender while the tiles are
    traced, so the peak here is all three parts at once (pass arrays, tiles in flight, Render
    Result and pixel temporaries). The budget's image part (a float RGBA Image per pass and the
    operator's whole-frame pixel temporaries) is more than a Render Result takes (its passes'
    channels in float32, written band by band): an upper bound, as the budget means it to be.

    Parameters
    ----------
    needed : core.render.budget.MemoryEstimate
    label : str
        The resolution as the message names it (the Format panel's labels).
    """
    peak = needed.frame + needed.tiles + needed.images
    limit, text = budget.memory_limit()
    if peak > limit:
        raise ValueError(f"{label} needs an estimated {_mib(peak)} (pass arrays "
                         f"{_mib(needed.frame)}, tiles in flight {_mib(needed.tiles)} on "
                         f"{needed.threads} threads, Render Result and pixel copies "
                         f"{_mib(needed.images)}), more "
                         f"than the limit of {text}; lower the Resolution or its %, render a "
                         f"Render Region, turn passes off or use fewer Threads")


def prepare(depsgraph, camera_object=None):
    """Plan the render of ``depsgraph``'s frame and view layer (see the module docstring).

    Parameters
    ----------
    depsgraph : bpy.types.Depsgraph
    camera_object : bpy.types.Object, optional
        The engine's ``camera_override``; default the scene camera.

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
    written, core_passes, skipped = pass_selection(view_layer, settings.film_transparent)
    full = analytic_scene.camera_model(scene, camera, depsgraph)
    width, height = full.size
    border = border_pixels(settings, width, height)
    x0, x1, y0, y1 = border
    cropped = (full if border == (0, width, 0, height)
               else CroppedCamera(full, (x0, x1), (height - y1, height - y0)))
    # Memory: refused before the scene is built (cheapest surfaces, no shadows), then on the plan.
    threads = _threads(settings)
    label = (f"Resolution {settings.resolution_x}×{settings.resolution_y} at "
             f"{settings.resolution_percentage}% ({cropped.size[0]}×{cropped.size[1]} pixels "
             f"traced)")
    refuse_memory(budget.estimate(*cropped.size, core_passes, threads), label)
    core_scene, objects, problems = build_scene(depsgraph)
    problems = problems + sorted({analytic_scene.albedo_problem(obj) for obj in objects} - {""})
    plan = core_render.make_plan(
        core_scene, cropped, core_passes, depsgraph_lights(depsgraph),
        analytic_scene.world_color(scene),
        albedo=[material_albedo(obj) for obj in objects] or None)
    refuse_memory(budget.plan_estimate(plan, threads), label)
    return Frame(plan=plan, objects=objects, problems=problems, written=written,
                 core_passes=core_passes, skipped=skipped, border=border,
                 full_size=(width, height), transparent=bool(settings.film_transparent),
                 view_layer=view_layer.name)


class BandRender(core_render.Render):
    """``core.render.Render`` that also keeps each collected tile's band until it is taken.

    ``Render`` gathers finished tiles into whole-frame images for its result; the engine needs
    each band as it finishes, to write it into the Render Result at once. ``_collected`` is the
    one place every finished tile passes through (from :meth:`step` and :meth:`advance`).
    """

    def __init__(self, plan, threads=None):
        super().__init__(plan, threads)
        self._bands = []

    def _collected(self, traced):
        super()._collected(traced)
        tile = traced[0]
        start, stop = self.tiles[tile]
        # Tiles write their rows straight into the whole-frame images: the band is a view.
        self._bands.append((start, stop, {name: image[start:stop]
                                          for name, image in self._images.items()}))

    def take_bands(self):
        """The (start row, stop row, images) of the tiles collected since the last call."""
        bands, self._bands = self._bands, []
        return bands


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
            self.register_pass(scene, renderlayer, spec.name, spec.channels, spec.channel_ids,
                               spec.kind)

    def render(self, depsgraph):
        """Render ``depsgraph``'s frame and view layer into the Render Result, band by band."""
        report = {"frame": depsgraph.scene_eval.frame_current,
                  "view_layer": depsgraph.view_layer.name, "error": "", "cancelled": False,
                  "bands_written": 0}
        reports.append(report)
        try:
            frame = prepare(depsgraph, self.camera_override)
        except ValueError as error:
            message = f"Analytic render: {error}"
            report["error"] = message
            self.error_set(message)
            self.report({"ERROR"}, message)
            return
        plan = frame.plan
        summary = pass_summary(frame.written, frame.core_passes, frame.skipped)
        report.update(size=list(plan.size), full_size=list(frame.full_size),
                      border=list(frame.border), written=[spec.name for spec in frame.written],
                      computed=list(frame.core_passes),
                      skipped=[spec.name for spec in frame.skipped], summary=summary,
                      plan=plan.describe(), objects=[obj.name for obj in frame.objects],
                      problems=frame.problems, tiles=len(plan.tiles))
        for problem in frame.problems:
            self.report({"WARNING"}, f"Left out: {problem}")
        pass_values = np.array([float(obj.pass_index) for obj in frame.objects] + [0.0])
        job = BandRender(plan, _threads(depsgraph.scene_eval.render))
        try:
            self.update_stats("", f"Analytic | {summary}")
            while not job.done:
                if self._escape_pressed():
                    report["cancelled"] = True
                    break
                if job.threads == 1:
                    job.step()
                else:
                    job.advance(timeout=None)
                for start, stop, images in job.take_bands():
                    self._write_band(frame, start, stop, images, pass_values)
                    report["bands_written"] += 1
                self.update_progress(job.progress)
                self.update_stats("", f"Analytic | band {report['bands_written']}/"
                                      f"{len(plan.tiles)} | {summary}")
        finally:
            if not job.done:
                job.cancel()
        report["stats"] = dict(job.stats)
        state = "cancelled" if report["cancelled"] else "done"
        line = (f"Analytic {plan.size[0]}×{plan.size[1]} {state}: {summary}; "
                f"{job.stats['camera_rays']} camera rays, {job.stats['shadow_rays']} shadow rays, "
                f"{job.stats['seconds']:.2f} s")
        report["line"] = line
        self.update_stats("", line)
        self.report({"INFO"}, line)

    def _escape_pressed(self):
        """``test_break()``: Esc in the Render window, or Blender quitting."""
        return self.test_break()

    def _write_band(self, frame, start, stop, images, pass_values):
        """Write image rows [start, stop) (from the top) of every enabled pass, and show them."""
        width, height = frame.plan.size
        rect = (0, height - stop, width, stop - start)    # Blender's rows count from the bottom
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
                band_pixels(spec, images, pass_values, frame.transparent).ravel())


class VIEWLAYER_PT_analytic_passes(bpy.types.Panel):
    """View Layer › Passes for the Analytic engine: the toggles it reads."""

    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "view_layer"
    bl_label = "Passes"
    COMPAT_ENGINES = {AnalyticRenderEngine.bl_idname}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES

    def draw(self, context):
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
    return [panel for panel in bpy.types.Panel.__subclasses__()
            if "BLENDER_RENDER" in getattr(panel, "COMPAT_ENGINES", ())
            and panel.__name__ not in _EXCLUDED_PANELS]


def register():
    _register_classes()
    for panel in _compatible_panels():
        panel.COMPAT_ENGINES.add(AnalyticRenderEngine.bl_idname)


def unregister():
    for panel in _compatible_panels():
        panel.COMPAT_ENGINES.discard(AnalyticRenderEngine.bl_idname)
    _unregister_classes()
