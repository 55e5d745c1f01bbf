"""addon/engine.py: the "Analytic" render engine against Blender's render pipeline.

Renders go through ``bpy.ops.render.render`` as F12 and Ctrl+F12 do. What reaches Blender's
Render Result is read back from it: the engine's ``_fill_band`` is wrapped (:func:`capture`) so
that every band's passes are read out of the band's Render Result just before the band is handed
back to Blender, and the finished Render Result is saved (OpenEXR, PNG) by Blender itself and
loaded again.
"""

import importlib
import os
import types

import numpy as np
import pytest

from tests.addon.fcurves import fcurve

PASS_TOGGLES = (
    "use_pass_combined",
    "use_pass_z",
    "use_pass_normal",
    "use_pass_object_index",
    "use_pass_uv",
)


def add_camera(bpy, location=(0.0, -7.0, 3.0)):
    """A camera at ``location`` looking at the origin, made the scene camera."""
    from mathutils import Vector

    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    bpy.context.scene.collection.objects.link(camera)
    camera.location = location
    camera.rotation_euler = (-Vector(location)).to_track_quat("-Z", "Y").to_euler()
    bpy.context.scene.camera = camera
    bpy.context.view_layer.update()
    return camera


def _module(addon_module, name):
    return importlib.import_module(f"{addon_module.__name__}.addon.{name}")


@pytest.fixture
def engine(addon_module):
    module = _module(addon_module, "engine")
    module.reports.clear()
    return module


class Captured:
    """The Render Result's passes as the engine wrote them, assembled per frame."""

    def __init__(self):
        self.bands = []  # (frame, x, y, w, h, {pass name: (h, w, channels) bottom row first})

    def frames(self):
        return sorted({band[0] for band in self.bands})

    def image(self, name, frame=None):
        """(H, W, channels) of pass ``name``, top row first; NaN where nothing was written."""
        bands = [band for band in self.bands if frame is None or band[0] == frame]
        width = max(x + w for _, x, _, w, _, _ in bands)
        height = max(y + h for _, _, y, _, h, _ in bands)
        channels = bands[0][5][name].shape[2]
        image = np.full((height, width, channels), np.nan, np.float32)
        for _, x, y, w, h, passes in bands:
            image[y : y + h, x : x + w] = passes[name]
        return image[::-1]


@pytest.fixture
def capture(bpy_module, engine, monkeypatch):
    """Every band's passes, read out of the band's Render Result after the engine filled it."""
    bpy = bpy_module
    captured = Captured()
    fill = engine.AnalyticRenderEngine._fill_band

    def fill_and_read(self, result, rect, *args):
        fill(self, result, rect, *args)
        x, y, w, h = rect
        passes = {}
        for render_pass in result.layers[0].passes:
            values = np.array(render_pass.rect, dtype=np.float32)
            passes[render_pass.name] = values.reshape(h, w, render_pass.channels)
        captured.bands.append((bpy.context.scene.frame_current, x, y, w, h, passes))

    monkeypatch.setattr(engine.AnalyticRenderEngine, "_fill_band", fill_and_read)
    return captured


def build_scene(bpy, width=64, height=70):
    """Three analytic objects (pass indices 1, 2, 3), a point light, a sun and a camera."""
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    bpy.ops.mesh.analytic_torus_add(
        major_radius=1.0, minor_radius=0.35, location=(-0.6, 0, 0), rotation=(0.5, 0.0, 0.0)
    )
    bpy.ops.mesh.analytic_sphere_add(radius=0.7, location=(1.4, 0.6, 0.2))
    bpy.ops.mesh.analytic_cylinder_add(
        radius=0.4, depth=1.2, location=(0.4, -1.2, -0.3), rotation=(0.0, 1.2, 0.3)
    )
    objects = [obj for obj in scene.objects if obj.type == "MESH"]
    for index, obj in enumerate(objects, start=1):
        obj.pass_index = index
    for kind, location in (("POINT", (3.0, -3.0, 4.0)), ("SUN", (0.0, 0.0, 5.0))):
        light = bpy.data.objects.new(kind, bpy.data.lights.new(kind, kind))
        light.location = location
        light.data.energy = 500.0 if kind == "POINT" else 2.0
        scene.collection.objects.link(light)
    add_camera(bpy)
    scene.render.engine = "ANALYTIC"
    scene.render.threads_mode = "FIXED"
    scene.render.threads = 2
    return objects


def set_passes(view_layer, **toggles):
    """Every pass toggle off except those given True."""
    for name in PASS_TOGGLES:
        setattr(view_layer, name, bool(toggles.get(name, False)))


def core_reference(bpy, addon_module, passes):
    """The engine's plan of the same scene (the viewport's depsgraph, ``passes`` given), traced
    by the core directly: no Render Result, no bands."""
    frame = _module(addon_module, "engine").prepare(
        bpy.context.evaluated_depsgraph_get(), passes=passes
    )
    result = addon_module.core.render.Render(frame.plan, 1).run()
    return result, frame.objects


# -- registration ------------------------------------------------------------------------------
def _engines(bpy):
    """bl_idname → bl_label of the registered Python render engines (Render Engine's list)."""
    return {
        cls.bl_idname: cls.bl_label
        for cls in bpy.types.RenderEngine.__subclasses__()
        if getattr(cls, "is_registered", False) and hasattr(cls, "bl_idname")
    }


def test_engine_is_registered_and_listed(clean_scene, addon_module, engine):
    bpy = clean_scene
    assert _engines(bpy).get("ANALYTIC") == "Analytic"
    scene = bpy.context.scene
    scene.render.engine = "ANALYTIC"  # a TypeError unless Blender lists it
    assert scene.render.engine == "ANALYTIC"
    assert engine.AnalyticRenderEngine.bl_use_preview is False
    assert hasattr(bpy.types, "VIEWLAYER_PT_analytic_passes")
    import addon_utils

    try:
        addon_utils.disable(addon_module.__name__, default_set=True)
        assert "ANALYTIC" not in _engines(bpy)
        assert not hasattr(bpy.types, "VIEWLAYER_PT_analytic_passes")
        with pytest.raises(TypeError):
            bpy.context.scene.render.engine = "ANALYTIC"
    finally:
        addon_utils.enable(addon_module.__name__, default_set=True)
    assert _engines(bpy).get("ANALYTIC") == "Analytic"
    bpy.context.scene.render.engine = "ANALYTIC"


def test_enabled_passes_are_registered_for_the_compositor(clean_scene, engine):
    bpy = clean_scene
    scene = bpy.context.scene
    scene.render.engine = "ANALYTIC"
    view_layer = bpy.context.view_layer
    set_passes(view_layer, use_pass_combined=True, use_pass_z=True, use_pass_uv=True)
    if hasattr(scene, "compositing_node_group"):  # Blender 5
        tree = bpy.data.node_groups.new("Compositor", "CompositorNodeTree")
        scene.compositing_node_group = tree
    else:  # Blender 4.2
        scene.use_nodes = True
        tree = scene.node_tree
    node = tree.nodes.new("CompositorNodeRLayers")
    view_layer.update_render_passes()
    shown = {socket.name for socket in node.outputs if socket.enabled}
    assert {"Depth", "UV"} <= shown and "Normal" not in shown and "IndexOB" not in shown
    set_passes(view_layer, use_pass_combined=True, use_pass_normal=True, use_pass_object_index=True)
    view_layer.update_render_passes()
    shown = {socket.name for socket in node.outputs if socket.enabled}
    assert {"Normal", "IndexOB"} <= shown and "Depth" not in shown and "UV" not in shown


# -- a full render -------------------------------------------------------------------------------
def test_render_writes_combined_and_every_enabled_pass_like_the_core(
    clean_scene, addon_module, engine, capture, tmp_path
):
    bpy = clean_scene
    objects = build_scene(bpy)
    scene = bpy.context.scene
    set_passes(bpy.context.view_layer, **{name: True for name in PASS_TOGGLES})
    bpy.ops.render.render()
    report = engine.last_report()
    assert report["error"] == "" and not report["cancelled"]
    assert report["written"] == ["Combined", "Depth", "Normal", "IndexOB", "UV"]
    assert report["computed"] == ["depth", "normal", "index", "uv", "shaded"]
    assert report["skipped"] == [] and report["tiles"] == 3 == report["bands_written"]
    width, height = 64, 70
    channels = {"Combined": 4, "Depth": 1, "Normal": 3, "IndexOB": 1, "UV": 3}
    for name, count in channels.items():
        image = capture.image(name)
        assert image.shape == (height, width, count), name
        assert np.isfinite(image).all(), name  # every pixel written

    reference, built = core_reference(
        bpy, addon_module, ["depth", "normal", "index", "uv", "shaded"]
    )
    passes = reference.passes
    hit = np.isfinite(passes["depth"])
    assert 500 < hit.sum() < width * height - 500
    depth = capture.image("Depth")[..., 0]
    assert np.array_equal(depth < 1e9, hit)  # coverage, pixel for pixel
    assert np.all(depth[~hit] == 1e10)
    assert np.abs(depth[hit] - passes["depth"][hit]).max() <= 1e-6 * passes["depth"][hit].max()
    by_name = {obj.name: obj.pass_index for obj in objects}
    expected_index = np.array([by_name[obj.name] for obj in built] + [0])[passes["index"]]
    assert np.array_equal(capture.image("IndexOB")[..., 0], expected_index)
    assert set(np.unique(expected_index)) == {0, 1, 2, 3}
    normal = capture.image("Normal")
    assert np.abs(normal[hit] - passes["normal"][hit]).max() < 1e-6
    assert np.all(normal[~hit] == 0.0)
    uv = capture.image("UV")
    has_uv = np.isfinite(passes["uv"]).all(axis=-1)
    assert has_uv.sum() > 100
    assert np.abs(uv[has_uv, :2] - passes["uv"][has_uv]).max() < 1e-5
    assert np.all(uv[has_uv, 2] == 1.0) and np.all(uv[~has_uv] == 0.0)
    combined = capture.image("Combined")
    assert np.abs(combined[..., :3] - passes["shaded"]).max() < 1e-5
    assert np.all(combined[..., 3] == 1.0)
    assert reference.stats["shadow_rays"] > 0 and report["stats"]["shadow_rays"] > 0

    # The Render Result Blender keeps holds the same Combined (saved by Blender, linear EXR).
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_mode = "RGBA"
    path = str(tmp_path / "combined.exr")
    bpy.data.images["Render Result"].save_render(path)
    saved = bpy.data.images.load(path)
    assert tuple(saved.size) == (width, height)
    pixels = np.empty(width * height * 4, np.float32)
    saved.pixels.foreach_get(pixels)
    assert np.abs(pixels.reshape(height, width, 4)[::-1] - combined).max() < 2e-3  # half float


def test_transparent_film_has_coverage_alpha_and_hidden_objects_stay_out(
    clean_scene, addon_module, engine, capture
):
    bpy = clean_scene
    objects = build_scene(bpy, 40, 30)
    hidden = objects[1]
    hidden.hide_render = True
    scene = bpy.context.scene
    scene.render.film_transparent = True
    set_passes(bpy.context.view_layer, use_pass_combined=True)
    bpy.ops.render.render()
    report = engine.last_report()
    assert hidden.name not in report["objects"] and len(report["objects"]) == 2
    # Combined's alpha needs the coverage: the depth (t alone) is planned with the shading.
    assert report["computed"] == ["depth", "shaded"] and report["written"] == ["Combined"]
    assert "also depth for Combined's alpha" in report["summary"]
    hidden.hide_render = False
    reference, built = core_reference(bpy, addon_module, ["depth", "shaded"])
    kept = np.array([obj.name != hidden.name for obj in built] + [False])
    hit = np.isfinite(reference.passes["depth"])
    assert hit.sum() > 50
    combined = capture.image("Combined")
    alpha = combined[..., 3]
    assert set(np.unique(alpha)) == {0.0, 1.0}
    # Where the reference (with the hidden object) hits a kept object, the engine hits too;
    # where it hits nothing, the engine's pixels are empty (0, 0, 0, 0).
    index = addon_module.core.render.render(
        engine.prepare(bpy.context.evaluated_depsgraph_get(), passes=["index"]).plan
    ).passes["index"]
    assert np.all(alpha[kept[index]] == 1.0)
    assert np.all(combined[~hit] == 0.0)
    assert (alpha[hit] == 0.0).sum() > 0  # the hidden object's pixels show what is behind


def test_only_the_enabled_passes_are_computed(clean_scene, addon_module, engine, capture):
    bpy = clean_scene
    build_scene(bpy, 32, 24)
    view_layer = bpy.context.view_layer
    set_passes(view_layer, use_pass_z=True)
    bpy.ops.render.render()
    report = engine.last_report()
    assert report["computed"] == ["depth"]
    assert report["skipped"] == ["Combined", "Normal", "IndexOB", "UV"]
    assert "skipped Combined, Normal, IndexOB, UV" in report["line"]
    stats = report["stats"]
    assert stats["camera_rays"] == 32 * 24
    assert stats["geometry_evaluations"] == 0 and stats["shadow_rays"] == 0
    assert "no shading: no shadow rays, lights ignored" in report["plan"]
    assert "geometry (normal, uv, error) at hits: no (depth/index need only t)" in report["plan"]
    assert set(capture.bands[0][5]) == {"Combined", "Depth"}  # Blender always has Combined

    set_passes(view_layer, use_pass_combined=True, use_pass_object_index=True)
    bpy.ops.render.render()
    report = engine.last_report()
    assert report["computed"] == ["index", "shaded"]
    assert report["stats"]["shadow_rays"] > 0
    assert "normal" not in report["plan"][4] and "uv" not in report["plan"][4]
    assert set(capture.bands[-1][5]) == {"Combined", "IndexOB"}

    set_passes(view_layer)  # every pass off: nothing is traced, nothing written
    bands = len(capture.bands)
    bpy.ops.render.render()
    report = engine.last_report()
    assert report["computed"] == [] and report["tiles"] == 0
    assert report["stats"]["camera_rays"] == 0 and len(capture.bands) == bands
    assert "no pass requested: no rays" in report["plan"]


# -- ordinary meshes ---------------------------------------------------------------------------
def test_meshes_are_the_cores_triangle_meshes(addon_module, engine):
    """The engine builds ordinary meshes as core.triangles.TriangleMesh (tests/core/
    test_triangles.py tests it) and crops with core.render.CroppedCamera."""
    assert engine.TriangleMesh is addon_module.core.triangles.TriangleMesh
    assert engine.CroppedCamera is addon_module.core.render.CroppedCamera


def test_a_mesh_in_front_hides_an_analytic_object(clean_scene, addon_module, engine, capture):
    bpy = clean_scene
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 48, 36
    bpy.ops.mesh.analytic_sphere_add(radius=1.0)
    sphere = bpy.context.object
    sphere.pass_index = 1
    camera = add_camera(bpy, location=(0.0, -6.0, 0.0))
    bpy.ops.mesh.primitive_plane_add(
        size=1.0, location=(0.3, -2.0, 0.1), rotation=(np.pi / 2, 0.0, 0.2)
    )
    plane = bpy.context.object
    plane.pass_index = 2
    bpy.context.view_layer.update()
    light = bpy.data.objects.new("Light", bpy.data.lights.new("Light", "POINT"))
    light.location, light.data.energy = (0.0, -5.0, 2.0), 300.0
    scene.collection.objects.link(light)
    scene.render.engine = "ANALYTIC"
    set_passes(
        bpy.context.view_layer, use_pass_combined=True, use_pass_z=True, use_pass_object_index=True
    )
    bpy.ops.render.render()
    report = engine.last_report()
    assert report["objects"] == [sphere.name, plane.name]
    assert report["stats"]["shadow_rays"] > 0
    core = addon_module.core
    rays = (
        _module(addon_module, "analytic_scene")
        .camera_model(scene, camera, bpy.context.evaluated_depsgraph_get())
        .rays()
    )
    sphere_t = core.Sphere(radius=1.0).intersect(rays).t.reshape(36, 48)
    plane_t = (
        core.Plane(size=1.0)
        .transformed(np.array(plane.matrix_world))
        .intersect(rays)
        .t.reshape(36, 48)
    )
    in_front = np.isfinite(plane_t) & (plane_t < sphere_t)
    assert in_front.sum() > 30 and (np.isfinite(sphere_t) & ~in_front).sum() > 100
    depth = capture.image("Depth")[..., 0]
    index = capture.image("IndexOB")[..., 0]
    assert np.array_equal(index, np.where(in_front, 2, np.where(np.isfinite(sphere_t), 1, 0)))
    nearest = np.minimum(sphere_t, plane_t)
    hit = np.isfinite(nearest)
    assert np.array_equal(depth < 1e9, hit)
    assert np.abs(depth[hit] - nearest[hit]).max() < 1e-5
    # Both are shaded by the light: the plane faces it, the sphere's lit side is seen.
    combined = capture.image("Combined")
    assert np.isfinite(combined).all()
    assert (combined[in_front, :3].max(axis=1) > 0.0).mean() > 0.9
    assert (combined[(index == 1), :3].max(axis=1) > 0.0).sum() > 50


def test_a_mesh_with_a_nan_vertex_is_left_out_with_a_warning(clean_scene, engine, capture):
    bpy = clean_scene
    build_scene(bpy, 24, 16)
    bpy.ops.mesh.primitive_cube_add(location=(0.0, -2.0, 0.0))
    cube = bpy.context.object
    cube.data.vertices[0].co = (float("nan"), 0.0, 0.0)
    set_passes(bpy.context.view_layer, use_pass_z=True)
    bpy.ops.render.render()
    report = engine.last_report()
    assert report["error"] == "" and cube.name not in report["objects"]
    assert report["problems"] == [f"mesh '{cube.name}': vertices must be finite"]
    assert len(report["objects"]) == 3 and report["bands_written"] == 1


def test_albedo_is_the_materials_shader_colour_else_its_viewport_colour(clean_scene, engine):
    bpy = clean_scene
    objects = build_scene(bpy, 16, 12)
    principled, textured, plain = objects
    for obj, name in zip(objects, ("Principled", "Textured", "Plain"), strict=True):
        material = bpy.data.materials.new(name)
        material.diffuse_color = (1.0, 0.0, 0.0, 1.0)
        if bpy.app.version < (5, 0, 0):
            material.use_nodes = name != "Plain"  # Blender 5 materials always have nodes
        obj.data.materials.append(material)
    shader = principled.active_material.node_tree.nodes["Principled BSDF"]
    shader.inputs["Base Color"].default_value = (0.2, 0.5, 0.9, 1.0)
    tree = textured.active_material.node_tree
    texture = tree.nodes.new("ShaderNodeTexChecker")
    tree.links.new(texture.outputs["Color"], tree.nodes["Principled BSDF"].inputs["Base Color"])
    if bpy.app.version >= (5, 0, 0):
        plain.active_material.node_tree.nodes.clear()  # no shader: the viewport colour
    frame = engine.prepare(bpy.context.evaluated_depsgraph_get())
    by_name = dict(
        zip([obj.name for obj in frame.objects], frame.plan.albedo.tolist(), strict=True)
    )
    assert by_name[principled.name] == pytest.approx([0.2, 0.5, 0.9])
    assert by_name[textured.name] == pytest.approx([1.0, 0.0, 0.0])  # linked: viewport colour
    assert by_name[plain.name] == pytest.approx([1.0, 0.0, 0.0])


# -- border ------------------------------------------------------------------------------------
def test_border_pixels_follow_blenders_rounding(engine):
    """Measured with Blender's uncropped Render Result (4.2.23 and 5.2.3): truncation in float32."""
    f32 = np.float32
    settings = types.SimpleNamespace(
        use_border=True,
        border_min_x=f32(0.2371),
        border_max_x=f32(0.7752),
        border_min_y=f32(0.1361),
        border_max_y=f32(0.6659),
    )
    assert engine.border_pixels(settings, 37, 23) == (8, 28, 3, 15)
    settings.use_border = False
    assert engine.border_pixels(settings, 37, 23) == (0, 37, 0, 23)
    settings.use_border, settings.border_max_x = True, f32(0.24)
    with pytest.raises(ValueError, match="Render Region"):
        engine.border_pixels(settings, 37, 23)


def _saved_size(bpy, scene, path):
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"
    bpy.data.images["Render Result"].save_render(path)
    image = bpy.data.images.load(path)
    size = tuple(image.size)
    pixels = np.empty(size[0] * size[1] * 4, np.float32)
    image.pixels.foreach_get(pixels)
    return size, pixels.reshape(size[1], size[0], 4)[::-1]


def test_border_render_equals_the_region_of_a_full_render(clean_scene, engine, capture, tmp_path):
    bpy = clean_scene
    build_scene(bpy, 60, 50)
    scene = bpy.context.scene
    set_passes(
        bpy.context.view_layer,
        use_pass_combined=True,
        use_pass_z=True,
        use_pass_object_index=True,
        use_pass_normal=True,
    )
    bpy.ops.render.render()
    full = {name: capture.image(name) for name in ("Combined", "Depth", "IndexOB", "Normal")}
    full_report = engine.last_report()
    settings = scene.render
    settings.use_border = True
    settings.border_min_x, settings.border_max_x = 0.3, 0.85
    settings.border_min_y, settings.border_max_y = 0.2, 0.7
    settings.use_crop_to_border = True
    x0, x1, y0, y1 = engine.border_pixels(settings, 60, 50)
    assert (x1 - x0, y1 - y0) == (33, 25)
    capture.bands.clear()
    bpy.ops.render.render()
    report = engine.last_report()
    assert report["size"] == [33, 25] and report["full_size"] == [60, 50]
    assert report["stats"]["camera_rays"] == 33 * 25
    top, bottom = 50 - y1, 50 - y0  # reading-order rows of the border
    for name, image in full.items():
        region = image[top:bottom, x0:x1]
        got = capture.image(name)
        assert got.shape == region.shape, name
        if name in ("Depth", "IndexOB"):
            assert np.array_equal(got >= 1e9, region >= 1e9), name
        assert np.allclose(got, region, rtol=1e-6, atol=1e-6), name
    assert (full["Depth"][top:bottom, x0:x1] < 1e9).sum() > 100  # the region shows objects
    assert report["stats"]["camera_rays"] < full_report["stats"]["camera_rays"] / 3
    # Blender's Render Result is the border's size when cropped, the frame's size otherwise,
    # with the border's pixels in place and nothing elsewhere.
    size, _ = _saved_size(bpy, scene, str(tmp_path / "cropped.png"))
    assert size == (33, 25)
    settings.use_crop_to_border = False
    bpy.ops.render.render()
    size, pixels = _saved_size(bpy, scene, str(tmp_path / "uncropped.png"))
    assert size == (60, 50)
    inside = np.zeros((50, 60), bool)
    inside[top:bottom, x0:x1] = True
    assert np.all(pixels[inside, 3] == 1.0) and np.all(pixels[~inside, 3] == 0.0)


# -- animation -----------------------------------------------------------------------------------


def _keyed_torus(bpy):
    """A torus whose minor radius is keyed 0.25 at frame 1 → 0.5 at frame 3, seen by a camera."""
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 40, 30
    assert bpy.ops.mesh.analytic_torus_add(major_radius=1.0, minor_radius=0.25, tolerance=1e-2) == {
        "FINISHED"
    }
    obj = bpy.context.object
    props = obj.analytic_surface
    assert props.keyframe_insert("minor_radius", frame=1)
    props.minor_radius = 0.5
    assert props.keyframe_insert("minor_radius", frame=3)
    scene.frame_set(1)
    camera = add_camera(bpy, location=(0.0, -3.5, 2.5))
    scene.render.engine = "ANALYTIC"
    set_passes(bpy.context.view_layer, use_pass_combined=True, use_pass_z=True)
    return obj, camera


def _exact_depth(bpy, addon_module, camera, minor):
    rays = (
        _module(addon_module, "analytic_scene")
        .camera_model(bpy.context.scene, camera, bpy.context.evaluated_depsgraph_get())
        .rays()
    )
    t = addon_module.core.Torus(major_radius=1.0, minor_radius=minor).intersect(rays).t
    return t.reshape(30, 40)


def test_animation_render_writes_each_frame_with_its_keyed_radius(
    clean_scene, addon_module, engine, capture, tmp_path
):
    bpy = clean_scene
    scene = bpy.context.scene
    obj, camera = _keyed_torus(bpy)
    scene.frame_start, scene.frame_end = 1, 3
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = str(tmp_path / "frame_####")
    bpy.ops.render.render(animation=True)
    for frame in (1, 2, 3):
        path = tmp_path / f"frame_{frame:04d}.png"
        assert path.is_file(), path
        assert tuple(bpy.data.images.load(str(path)).size) == (40, 30)
    assert capture.frames() == [1, 2, 3]
    assert [report["frame"] for report in engine.reports] == [1, 2, 3]
    curve = fcurve(obj, "analytic_surface.minor_radius")
    depths = {}
    for frame in (1, 2, 3):
        minor = float(np.float32(curve.evaluate(frame)))  # stored as float32
        exact = _exact_depth(bpy, addon_module, camera, minor)
        depth = capture.image("Depth", frame)[..., 0]
        hit = np.isfinite(exact)
        assert hit.sum() > 100
        assert np.array_equal(depth < 1e9, hit), frame
        assert np.abs(depth[hit] - exact[hit]).max() < 1e-5, frame
        depths[frame] = np.where(hit, exact, np.inf)
    # One pixel on the tube, and the frames differ on many pixels (so the checks could fail).
    row, column = np.argwhere(np.isfinite(depths[1]))[0]
    assert len({float(depths[frame][row, column]) for frame in (1, 2, 3)}) == 3
    for a, b in ((1, 2), (2, 3)):
        assert (~np.isclose(depths[a], depths[b], rtol=0.0, atol=0.02)).sum() > 50, (a, b)


#: What ``blender -b scene.blend -E ANALYTIC -o //out/frame_#### -s 1 -e 3 -a`` does, in a fresh
#: process with the bpy module: install the extension, open the file, set the engine, output
#: path and frame range as the options do, render the animation.
WORKER = """
import sys
import bpy
import addon_utils
zip_path, blend, module = sys.argv[1:4]
assert bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                                enable_on_install=True) == {"FINISHED"}
bpy.ops.wm.open_mainfile(filepath=blend, load_ui=False)
scene = bpy.context.scene
scene.render.engine = "ANALYTIC"                      # -E ANALYTIC
scene.render.filepath = "//out/frame_####"            # -o //out/frame_####
scene.frame_start, scene.frame_end = 1, 3             # -s 1 -e 3
bpy.ops.render.render(animation=True)                 # -a
engine = sys.modules[module + ".addon.engine"]
print("frames", [report["frame"] for report in engine.reports])
addon_utils.disable(module, default_set=True)         # bpy 4.2 can crash at exit otherwise
"""


def test_a_render_farm_worker_renders_the_saved_file(
    clean_scene, addon_module, extension_zip, tmp_path
):
    import subprocess
    import sys

    bpy = clean_scene
    obj, camera = _keyed_torus(bpy)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"  # the worker's -E chooses the engine
    scene.render.film_transparent = True
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"
    blend = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "worker-user"))
    done = subprocess.run(
        [sys.executable, "-c", WORKER, extension_zip, str(blend), addon_module.__name__],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "frames [1, 2, 3]" in done.stdout
    out = tmp_path / "out"
    assert sorted(os.listdir(out)) == [f"frame_{frame:04d}.png" for frame in (1, 2, 3)]
    coverage = []
    for frame in (1, 2, 3):
        image = bpy.data.images.load(str(out / f"frame_{frame:04d}.png"))
        assert tuple(image.size) == (40, 30)
        pixels = np.empty(40 * 30 * 4, np.float32)
        image.pixels.foreach_get(pixels)
        coverage.append(int((pixels.reshape(-1, 4)[:, 3] > 0.5).sum()))
    assert coverage[0] < coverage[1] < coverage[2], coverage  # the tube grows with its radius


def test_an_openexr_multilayer_animation_holds_every_enabled_pass(clean_scene, engine, tmp_path):
    bpy = clean_scene
    build_scene(bpy, 24, 16)
    scene = bpy.context.scene
    set_passes(
        bpy.context.view_layer,
        use_pass_combined=True,
        use_pass_z=True,
        use_pass_normal=True,
        use_pass_uv=True,
    )
    scene.frame_start, scene.frame_end = 1, 2
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):  # Blender 5: multilayer is a media type
        settings.media_type = "MULTI_LAYER_IMAGE"
    settings.file_format = "OPEN_EXR_MULTILAYER"
    scene.render.filepath = str(tmp_path / "frame_####")
    bpy.ops.render.render(animation=True)
    for frame in (1, 2):
        path = tmp_path / f"frame_{frame:04d}.exr"
        header = path.read_bytes()[:4096]  # the channel list is in the plain-text header
        layer = bpy.context.view_layer.name.encode()
        for channel in (b"Combined.R", b"Combined.A", b"Depth.Z", b"Normal.X", b"UV.U"):
            assert layer + b"." + channel + b"\0" in header, (frame, channel)
        assert b"IndexOB" not in header  # off: not registered, not written


def test_the_plan_reads_the_evaluated_definition_not_the_original(
    clean_scene, addon_module, engine
):
    """The engine builds each surface from the depsgraph's evaluated copy.

    Blender writes animated values back to the original object for the viewport's depsgraph
    (and, measured, in background renders too), so the two are made to differ by hand: after
    frame 3 is evaluated, the original's radius is changed by a raw ID-property write (no
    update, no depsgraph tag), which leaves the evaluated copy at frame 3's keyed value.
    """
    bpy = clean_scene
    scene = bpy.context.scene
    obj, camera = _keyed_torus(bpy)
    scene.frame_set(3)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    obj.analytic_surface["minor_radius"] = 0.3
    assert obj.evaluated_get(depsgraph).analytic_surface.minor_radius == pytest.approx(0.5)
    assert obj.analytic_surface.minor_radius == pytest.approx(0.3)
    frame = engine.prepare(depsgraph)
    (instance,) = frame.plan.scene.instances
    assert instance.surface.minor_radius == pytest.approx(0.5)
    # The camera operator's scene reads the original: what a render of frame N must not do.
    original = _module(addon_module, "analytic_scene").instance_of(obj, depsgraph)
    assert original.surface.minor_radius == pytest.approx(0.3)


def test_a_render_too_large_for_the_memory_is_refused_before_any_work(
    clean_scene, addon_module, engine, capture, monkeypatch
):
    bpy = clean_scene
    build_scene(bpy, 1920, 1080)
    set_passes(bpy.context.view_layer, **{name: True for name in PASS_TOGGLES})
    budget = importlib.import_module(addon_module.__name__ + ".core.render.budget")
    monkeypatch.setattr(budget, "available_memory", lambda: (100 * 2**20, "the test"))
    built = []
    monkeypatch.setattr(engine, "build_scene", lambda depsgraph: built.append(1))
    with pytest.raises(
        RuntimeError,
        match=r"Resolution 1920×1080 at 100% \(1920×1080 pixels "
        r"traced\) needs an estimated .* more than the limit "
        r"of 80.0 MiB",
    ):
        bpy.ops.render.render()
    assert built == [] and capture.bands == []  # refused before the scene is built
    monkeypatch.undo()
    # A Render Region of a tenth of each side fits.
    settings = bpy.context.scene.render
    settings.use_border = True
    settings.border_min_x, settings.border_max_x = 0.4, 0.5
    settings.border_min_y, settings.border_max_y = 0.4, 0.5
    monkeypatch.setattr(budget, "available_memory", lambda: (100 * 2**20, "the test"))
    bpy.ops.render.render()
    report = engine.last_report()
    assert report["error"] == "" and report["size"] == [192, 108]


# -- Esc and errors ------------------------------------------------------------------------------
def test_test_break_stops_after_the_first_band(clean_scene, engine, capture, monkeypatch):
    bpy = clean_scene
    build_scene(bpy, 40, 100)  # 4 bands of 32 rows
    scene = bpy.context.scene
    scene.render.threads = 1
    set_passes(bpy.context.view_layer, use_pass_combined=True, use_pass_z=True)
    asked = []

    def escape_pressed(self):
        asked.append(self.test_break())  # Blender's own answer: no Esc in a headless render
        return len(asked) > 1  # Esc pressed while the first band was traced

    monkeypatch.setattr(engine.AnalyticRenderEngine, "_escape_pressed", escape_pressed)
    bpy.ops.render.render()
    report = engine.last_report()
    assert report["cancelled"] and report["bands_written"] == 1 and report["tiles"] == 4
    assert report["stats"]["camera_rays"] == 40 * 32
    assert "cancelled" in report["line"] and asked == [False, False]
    assert len(capture.bands) == 1
    _, x, y, w, h, passes = capture.bands[0]
    assert (x, y, w, h) == (0, 100 - 32, 40, 32)  # the top band, in Blender's rows
    assert passes["Depth"].shape == (32, 40, 1)


def test_a_panoramic_camera_is_an_error_report_and_nothing_is_written(clean_scene, engine, capture):
    bpy = clean_scene
    build_scene(bpy, 32, 24)
    bpy.context.scene.camera.data.type = "PANO"
    with pytest.raises(RuntimeError, match="only perspective and orthographic cameras"):
        bpy.ops.render.render()  # the engine's ERROR report, as Blender passes it on
    report = engine.last_report()
    assert report["error"].startswith("Analytic render: camera 'Camera' is PANO")
    assert capture.bands == []


def test_blenders_output_panels_show_for_the_engine(clean_scene, engine):
    """Output › Format (resolution), Frame Range and Output are Blender's panels: with Analytic
    selected they must show, as for Blender's own engines (found missing in a real window)."""
    bpy = clean_scene
    for name in ("RENDER_PT_format", "RENDER_PT_frame_range", "RENDER_PT_output"):
        panel = getattr(bpy.types, name)
        assert "ANALYTIC" in panel.COMPAT_ENGINES, name


def test_passes_given_by_name_are_planned_instead_of_the_view_layers(clean_scene, engine):
    """prepare(passes=...) (the scripts' and tests' reference plans): core names, checked."""
    bpy = clean_scene
    build_scene(bpy, 16, 12)
    set_passes(bpy.context.view_layer, use_pass_combined=True)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    frame = engine.prepare(depsgraph, passes=["index", "depth"])
    assert frame.core_passes == ("depth", "index") == tuple(frame.plan.passes)
    assert [spec.name for spec in frame.written] == ["Depth", "IndexOB"]
    assert [spec.name for spec in frame.skipped] == ["Combined", "Normal", "UV"]
    written, core_passes, _ = engine.explicit_selection(["shaded"], film_transparent=True)
    assert [spec.name for spec in written] == ["Combined"] and core_passes == ("depth", "shaded")
    assert engine.prepare(depsgraph, everything=True).plan.passes == engine.core_render.PASSES
    with pytest.raises(ValueError, match=r"passes must be of .* got \['shade'\]"):
        engine.prepare(depsgraph, passes=["shade"])
