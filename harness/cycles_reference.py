"""A Cycles reference for the analytic camera render: the preview meshes through pixel centres.

Three one-sample CPU Cycles renders of emission-only materials (no lighting, no bounces, a box
filter 0.01 pixels wide, so each pixel's one ray goes through its centre as the analytic camera's
does) give the passes of ``core.render.compare``: an object-index colour, the depth
(Camera Data › View Z Depth, Cycles' Z) and the true normal (n/2 + 1/2). Used by
``scripts/compare_cycles.py`` and the add-on tests only, so it lives in the development harness,
not in the extension's zip; it changes the scene's render settings and
the objects' materials (object-linked slots), so run it on a scene you can throw away.
"""

import os

import numpy as np

#: Object-index encoding of the colour render: red = (index + 1) / INDEX_LEVELS.
INDEX_LEVELS = 256.0


def emission_material(bpy, name, mode, color=(1.0, 1.0, 1.0)):
    """A material emitting, unlit: a flat colour, the shading normal (n/2 + 1/2) or the depth."""
    material = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):  # always on (and deprecated) since 5.0
        material.use_nodes = True
    tree = material.node_tree
    tree.nodes.clear()
    output = tree.nodes.new("ShaderNodeOutputMaterial")
    emission = tree.nodes.new("ShaderNodeEmission")
    tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])
    emission.inputs["Strength"].default_value = 1.0
    if mode == "color":
        emission.inputs["Color"].default_value = (*color, 1.0)
    elif mode == "normal":
        geometry = tree.nodes.new("ShaderNodeNewGeometry")
        half = tree.nodes.new("ShaderNodeVectorMath")
        half.operation = "MULTIPLY_ADD"
        half.inputs[1].default_value = (0.5, 0.5, 0.5)
        half.inputs[2].default_value = (0.5, 0.5, 0.5)
        tree.links.new(geometry.outputs["True Normal"], half.inputs[0])
        tree.links.new(half.outputs["Vector"], emission.inputs["Color"])
    elif mode == "depth":
        camera = tree.nodes.new("ShaderNodeCameraData")
        tree.links.new(camera.outputs["View Z Depth"], emission.inputs["Color"])
    else:
        raise ValueError(f"mode must be 'color', 'normal' or 'depth', got {mode!r}")
    return material


def _assign(obj, material):
    """Make ``material`` the object's only visible material, on object-linked slots."""
    if not obj.material_slots:
        obj.data.materials.append(None)
    for slot in obj.material_slots:
        slot.link = "OBJECT"
        slot.material = material


def index_color(index):
    """Emission colour encoding an instance index (see :data:`INDEX_LEVELS`)."""
    return ((index + 1) / INDEX_LEVELS, 0.5, 0.25)


def cycles_image(bpy, scene, objects, mode, path):
    """One-sample CPU Cycles render through pixel centres of emission-only materials.

    ``objects[i]`` emits ``index_color(i)`` in ``mode='color'``. Returns (H, W, 4) float, rows
    top-first: RGB is the emitted value, alpha the coverage. The EXR is written to ``path``.
    """
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 1
    scene.cycles.use_denoising = False
    scene.cycles.pixel_filter_type = "BOX"
    scene.cycles.filter_width = 0.01  # every pixel's one ray goes through its centre
    scene.cycles.max_bounces = 0
    scene.render.film_transparent = True
    scene.view_settings.view_transform = (
        "Raw"
        if "Raw"
        in [
            item.identifier
            for item in scene.view_settings.bl_rna.properties["view_transform"].enum_items
        ]
        else "Standard"
    )
    scene.view_settings.look = "None"
    for index, obj in enumerate(objects):
        _assign(obj, emission_material(bpy, f"{mode}{index}", mode, index_color(index)))
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    image = bpy.data.images.load(path)
    image.colorspace_settings.name = "Non-Color"
    width, height = image.size
    pixels = np.empty(width * height * 4, dtype=np.float32)
    image.pixels.foreach_get(pixels)
    bpy.data.images.remove(image)
    return pixels.reshape(height, width, 4)[::-1].astype(np.float64)


def cycles_passes(bpy, scene, objects, folder, tag="cycles"):
    """The Cycles reference as ``core.render.compare`` passes (index, depth, normal).

    Only ``objects`` (in instance order) are rendered: every other object is hidden from the
    render meanwhile (lights too: emission needs none), and shown again afterwards.

    Returns
    -------
    dict
        ``index`` (H, W) int (−1: background), ``depth`` (H, W) (inf), ``normal`` (H, W, 3)
        unit (NaN); EXRs ``<tag>_<mode>.exr`` are left in ``folder``.
    """
    keep = {obj.name for obj in objects}
    hidden = [
        obj
        for obj in scene.objects
        if obj.name not in keep and obj.type != "CAMERA" and not obj.hide_render
    ]
    for obj in hidden:
        obj.hide_render = True
    try:
        images = {
            mode: cycles_image(bpy, scene, objects, mode, os.path.join(folder, f"{tag}_{mode}.exr"))
            for mode in ("color", "depth", "normal")
        }
    finally:
        for obj in hidden:
            obj.hide_render = False
    covered = images["color"][..., 3] > 0.5
    index = np.where(covered, np.rint(images["color"][..., 0] * INDEX_LEVELS).astype(int) - 1, -1)
    depth = np.where(covered, images["depth"][..., 0], np.inf)
    normal = images["normal"][..., :3] * 2.0 - 1.0
    with np.errstate(invalid="ignore", divide="ignore"):
        normal = normal / np.linalg.norm(normal, axis=-1, keepdims=True)
    normal[~covered] = np.nan
    return dict(index=index, depth=depth, normal=normal)
