"""The camera operator (render.analytic_camera) and Render › Render with Analytic
(render.analytic_render), both through the Analytic engine: camera rays vs view_frame, coverage
vs Cycles, Blender Images, PNG files, what F12 renders and nothing else, settings put back."""

import json
import os

import numpy as np
import pytest

from harness.geometry import angles_degrees


def _core_render(addon_module):
    import importlib

    return importlib.import_module(addon_module.__name__ + ".core.render")


def _scene_module(addon_module):
    import importlib

    return importlib.import_module(addon_module.__name__ + ".addon.analytic_scene")


def _output_module(addon_module):
    import importlib

    return importlib.import_module(addon_module.__name__ + ".addon.render_output")


def add_camera(bpy, location=(0.0, -7.0, 3.0), target=(0.0, 0.0, 0.0), **data):
    from mathutils import Vector

    cam_data = bpy.data.cameras.new("Camera")
    for name, value in data.items():
        setattr(cam_data, name, value)
    camera = bpy.data.objects.new("Camera", cam_data)
    bpy.context.scene.collection.objects.link(camera)
    camera.location = location
    camera.rotation_euler = (Vector(target) - Vector(location)).to_track_quat("-Z", "Y").to_euler()
    bpy.context.scene.camera = camera
    bpy.context.view_layer.update()
    return camera


def frame_rays(bpy, scene, camera):
    """Blender's own pixel-centre rays: bilinear over view_frame corners, mapped by matrix_world."""
    frame = np.array([tuple(corner) for corner in camera.data.view_frame(scene=scene)])
    top_right, bottom_right, bottom_left, top_left = frame
    render = scene.render
    width = render.resolution_x * render.resolution_percentage // 100
    height = render.resolution_y * render.resolution_percentage // 100
    u = (np.arange(width) + 0.5) / width
    v = (np.arange(height) + 0.5) / height
    uu, vv = np.meshgrid(u, v)
    top = top_left + (top_right - top_left) * uu[..., None]
    bottom = bottom_left + (bottom_right - bottom_left) * uu[..., None]
    local = top + (bottom - top) * vv[..., None]
    matrix = np.array(camera.matrix_world)
    world = local.reshape(-1, 3) @ matrix[:3, :3].T + matrix[:3, 3]
    return world, matrix[:3, 3]


@pytest.mark.parametrize(
    "settings",
    [
        dict(resolution_x=64, resolution_y=36),
        dict(resolution_x=36, resolution_y=64, shift_x=0.2, shift_y=-0.1),
        dict(resolution_x=50, resolution_y=40, sensor_fit="VERTICAL", lens=35.0),
        dict(resolution_x=50, resolution_y=40, sensor_fit="HORIZONTAL", resolution_percentage=50),
        dict(resolution_x=40, resolution_y=40, pixel_aspect_x=1.0, pixel_aspect_y=2.0),
        dict(resolution_x=48, resolution_y=30, type="ORTHO", ortho_scale=5.0, shift_x=0.1),
        dict(resolution_x=30, resolution_y=48, type="ORTHO", ortho_scale=3.0, pixel_aspect_x=2.0),
    ],
)
def test_camera_rays_match_view_frame(clean_scene, addon_module, settings):
    bpy = clean_scene
    scene = bpy.context.scene
    camera_keys = {"shift_x", "shift_y", "sensor_fit", "lens", "type", "ortho_scale"}
    camera = add_camera(bpy, **{k: v for k, v in settings.items() if k in camera_keys})
    for key, value in settings.items():
        if key not in camera_keys:
            setattr(scene.render, key, value)
    model = _scene_module(addon_module).camera_model(
        scene, camera, bpy.context.evaluated_depsgraph_get()
    )
    rays = model.rays()
    points, position = frame_rays(bpy, scene, camera)
    if camera.data.type == "PERSP":
        assert np.allclose(rays.origins, position)
        expected = (points - position) / np.linalg.norm(points - position, axis=1)[:, None]
        got = rays.directions / np.linalg.norm(rays.directions, axis=1)[:, None]
        assert np.abs(got - expected).max() < 1e-6
    else:
        axis = -np.array(camera.matrix_world)[:3, 2]
        offset = points - rays.origins
        off_axis = offset - (offset @ axis)[:, None] * axis
        assert np.abs(off_axis).max() < 1e-5
        assert np.allclose(rays.directions, axis, atol=1e-6)


def _operators(addon_module):
    import importlib

    return importlib.import_module(addon_module.__name__ + ".addon.operators.render")


def _engine(addon_module):
    import importlib

    return importlib.import_module(addon_module.__name__ + ".addon.engine")


def _analytic_scene(bpy, segments_scale=1.0):
    bpy.ops.mesh.analytic_torus_add(
        major_radius=1.0, minor_radius=0.35, location=(-0.6, 0, 0), rotation=(0.5, 0.0, 0.0)
    )
    bpy.ops.mesh.analytic_sphere_add(radius=0.7, location=(1.4, 0.6, 0.2))
    bpy.ops.mesh.analytic_cylinder_add(
        radius=0.4, depth=1.2, location=(0.4, -1.2, -0.3), rotation=(0.0, 1.2, 0.3)
    )
    return [obj for obj in bpy.context.scene.objects if obj.type == "MESH"]


def _set_tolerance(objects, tolerance):
    for obj in objects:
        obj.analytic_surface.tolerance = tolerance  # regenerates the preview mesh


def _reference(addon_module):
    """harness/cycles_reference.py: development material, not in the zip (takes bpy as given)."""
    from harness import cycles_reference

    return cycles_reference


def _compare(addon_module):
    import importlib

    return importlib.import_module(addon_module.__name__ + ".core.render.compare")


def test_coverage_depth_and_normals_converge_to_cycles(clean_scene, addon_module, tmp_path):
    bpy = clean_scene
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 96, 72
    objects = _analytic_scene(bpy)
    add_camera(bpy)
    result, frame, _ = _operators(addon_module).render_passes(
        bpy.context, ["index", "depth", "normal"]
    )
    analytic, built = result.passes, frame.objects
    reference, compare = _reference(addon_module), _compare(addon_module)
    rows = []
    for tolerance in (3e-2, 3e-3, 3e-4):
        _set_tolerance(objects, tolerance)
        bpy.context.view_layer.update()
        # Cycles renders `built` in instance order: its index is the analytic index.
        colour = reference.cycles_image(
            bpy, scene, built, "color", str(tmp_path / f"c{tolerance}.exr")
        )
        covered = colour[..., 3] > 0.5
        cycles_index = np.where(
            covered, np.rint(colour[..., 0] * reference.INDEX_LEVELS).astype(int) - 1, -1
        )
        mismatch = cycles_index != analytic["index"]
        edges = compare.silhouette_mask(analytic["index"])
        depth = reference.cycles_image(
            bpy, scene, built, "depth", str(tmp_path / f"d{tolerance}.exr")
        )
        normal = reference.cycles_image(
            bpy, scene, built, "normal", str(tmp_path / f"n{tolerance}.exr")
        )
        same = ~mismatch & (analytic["index"] >= 0) & ~edges
        depth_error = np.abs(depth[..., 0] - analytic["depth"])[same]
        cycles_normal = normal[..., :3] * 2.0 - 1.0
        cycles_normal /= np.linalg.norm(cycles_normal, axis=-1, keepdims=True)
        # Cycles' true normal faces the camera; compare up to sign (two-sided shading).
        angle = angles_degrees(cycles_normal[same], analytic["normal"][same], unsigned=True)
        rows.append(
            dict(
                tolerance=tolerance,
                mismatches=int(mismatch.sum()),
                off_silhouette=int((mismatch & ~edges).sum()),
                depth_max=float(depth_error.max()),
                normal_mean=float(angle.mean()),
            )
        )
    print(json.dumps(rows, indent=1))
    assert all(row["off_silhouette"] == 0 for row in rows), rows
    assert rows[-1]["mismatches"] <= rows[0]["mismatches"]
    assert rows[-1]["mismatches"] <= 0.01 * analytic["index"].size
    assert rows[-1]["depth_max"] < rows[0]["depth_max"] and rows[-1]["depth_max"] < 2e-3
    assert rows[-1]["normal_mean"] < rows[0]["normal_mean"] and rows[-1]["normal_mean"] < 1.0


def test_render_operator_writes_images_pngs_and_a_report(clean_scene, addon_module, tmp_path):
    bpy = clean_scene
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 40, 30
    _analytic_scene(bpy)
    add_camera(bpy)
    light = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    scene.collection.objects.link(light)
    hidden = bpy.data.objects.new("Hidden", bpy.data.lights.new("Hidden", "POINT"))
    scene.collection.objects.link(hidden)
    hidden.hide_render = True
    result = bpy.ops.render.analytic_camera(
        passes={"DEPTH", "NORMAL", "INDEX", "UV", "SHADED"}, output_dir=str(tmp_path)
    )
    assert result == {"FINISHED"}
    report = _output_module(addon_module).last_report(bpy.context.window_manager)
    assert report["size"] == [40, 30] and len(report["objects"]) == 3
    # The render depsgraph holds only what renders: the hidden light is not even planned.
    shadows = next(line for line in report["plan"] if line.startswith("shadow rays toward"))
    assert "Sun" in shadows and not any("Hidden" in line for line in report["plan"])
    assert report["stats"]["camera_rays"] == 1200
    assert report["line"].startswith("Analytic 40×30 done: computed Combined (shaded), ")
    for name in ("depth", "normal", "index", "uv", "shaded"):
        assert os.path.isfile(tmp_path / f"analytic_{name}.png")
        labels = dict(
            depth="Depth", normal="Normal", index="Object Index", uv="UV", shaded="Shaded"
        )
        image = bpy.data.images[f"Analytic {labels[name]}"]
        assert tuple(image.size) == (40, 30)
    pixels = np.empty(40 * 30 * 4, np.float32)
    bpy.data.images["Analytic Object Index"].pixels.foreach_get(pixels)
    assert set(np.unique(pixels.reshape(-1, 4)[:, 0])) <= {-1.0, 0.0, 1.0, 2.0}


def test_render_without_camera_is_refused(clean_scene, addon_module):
    bpy = clean_scene
    assert not bpy.ops.render.analytic_camera.poll()
    assert not bpy.ops.render.analytic_render.poll()


def test_depth_only_plan_skips_geometry_and_lights(clean_scene, addon_module):
    bpy = clean_scene
    bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 20, 20
    _analytic_scene(bpy)
    add_camera(bpy)
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    bpy.context.scene.collection.objects.link(sun)
    assert bpy.ops.render.analytic_camera(passes={"DEPTH"}) == {"FINISHED"}
    stats = _output_module(addon_module).last_report(bpy.context.window_manager)["stats"]
    assert stats["geometry_evaluations"] == 0 and stats["shadow_rays"] == 0


def test_cancelled_render_writes_nothing(clean_scene, addon_module, tmp_path):
    bpy = clean_scene
    bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 20, 200
    _analytic_scene(bpy)
    add_camera(bpy)
    operators = _operators(addon_module)
    seen = []

    def progress(fraction):
        seen.append(fraction)
        return fraction < 0.5

    with pytest.raises(_core_render(addon_module).RenderCancelled):
        operators.render_camera(bpy.context, ["depth"], str(tmp_path), progress=progress)
    assert os.listdir(tmp_path) == [] and "Analytic Depth" not in bpy.data.images
    # 7 bands of 32 rows: asked after each band, stopped after the fourth.
    assert seen == pytest.approx([1 / 7, 2 / 7, 3 / 7, 4 / 7])
    report = _engine(addon_module).last_report()
    assert report["cancelled"] and report["bands_written"] == 4


def test_render_camera_script_renders_a_saved_file(
    clean_scene, addon_module, extension_zip, tmp_path
):
    import subprocess
    import sys

    bpy = clean_scene
    bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 32, 24
    _analytic_scene(bpy)
    add_camera(bpy)
    blend = str(tmp_path / "scene.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend, copy=True)
    script = os.path.join(os.path.dirname(__file__), "..", "..", "scripts", "render_camera.py")
    out = tmp_path / "out"
    done = subprocess.run(
        [
            sys.executable,
            script,
            blend,
            "--passes",
            "depth,index",
            "--out",
            str(out),
            "--zip",
            extension_zip,
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "[render] plan: geometry (normal, uv, error) at hits: no" in done.stdout
    assert (
        "[render] engine: Analytic 32×24 done: computed Depth (depth), IndexOB (index); "
        "skipped Combined, Normal, UV"
    ) in done.stdout
    assert sorted(os.listdir(out)) == ["analytic_depth.png", "analytic_index.png", "report.json"]
    report = json.loads((out / "report.json").read_text())
    assert report["stats"]["camera_rays"] == 32 * 24 and len(report["objects"]) == 3


def test_plan_inverts_deformation_only_for_the_deformed_object(clean_scene, addon_module):
    bpy = clean_scene
    bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 24, 18
    bpy.ops.mesh.analytic_torus_add(major_radius=1.0, minor_radius=0.35, location=(-0.8, 0, 0))
    twisted = bpy.context.active_object
    modifier = twisted.modifiers.new("Twist", "SIMPLE_DEFORM")
    modifier.deform_method, modifier.deform_axis, modifier.angle = "TWIST", "Z", 0.8
    bpy.ops.mesh.analytic_sphere_add(radius=0.7, location=(1.4, 0.6, 0.2))
    rigid = bpy.context.active_object
    add_camera(bpy)
    frame = _engine(addon_module).prepare(bpy.context.evaluated_depsgraph_get(), passes=["depth"])
    plan, names = frame.plan, [obj.name for obj in frame.objects]
    assert plan.deformed == [names.index(twisted.name)]
    assert plan.rigid == [names.index(rigid.name)]
    assert (
        f"deformation inversion: 1 of 2 instances ({twisted.name}); skipped for 1 rigid one"
        in plan.describe()
    )
    stats = _core_render(addon_module).render(plan).stats
    assert 0 < stats["inversion_tests"] < stats["instance_tests"]


# -- one path: what F12 renders, through Blender's render.render ----------------------------------
def _settings(bpy):
    scene, view_layer = bpy.context.scene, bpy.context.view_layer
    render = scene.render
    return dict(
        engine=render.engine,
        threads=(render.threads_mode, render.threads),
        compositing=render.use_compositing,
        sequencer=render.use_sequencer,
        toggles=tuple(
            getattr(view_layer, name)
            for name in (
                "use_pass_combined",
                "use_pass_z",
                "use_pass_normal",
                "use_pass_object_index",
                "use_pass_uv",
            )
        ),
    )


def test_the_operator_renders_what_f12_renders_and_puts_the_settings_back(
    clean_scene, addon_module
):
    """An object hidden only in the viewport renders (F12 renders it), one disabled for
    renders does not; the engine, pass toggles, threads and compositing are restored."""
    bpy = clean_scene
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 32, 24
    objects = _analytic_scene(bpy)
    torus, sphere, cylinder = objects
    torus.hide_set(True)  # the eye in the Outliner: viewport only
    sphere.hide_render = True  # the camera in the Outliner: renders
    add_camera(bpy)
    scene.render.engine = "CYCLES"
    scene.render.threads_mode, scene.render.threads = "FIXED", 3
    bpy.context.view_layer.use_pass_normal = True
    before = _settings(bpy)
    assert bpy.ops.render.analytic_camera(passes={"DEPTH", "INDEX"}, threads=1) == {"FINISHED"}
    report = _output_module(addon_module).last_report(bpy.context.window_manager)
    assert report["objects"] == [torus.name, cylinder.name]
    assert report["passes"] == ["depth", "index"] and report["stats"]["threads"] == 1
    engine_report = _engine(addon_module).last_report()
    assert engine_report["written"] == ["Depth", "IndexOB"]
    assert engine_report["skipped"] == ["Combined", "Normal", "UV"]
    assert _settings(bpy) == before
    index = np.empty(32 * 24 * 4, np.float32)
    bpy.data.images["Analytic Object Index"].pixels.foreach_get(index)
    assert set(np.unique(index.reshape(-1, 4)[:, 0])) == {-1.0, 0.0, 1.0}
    # A refusal by the engine (a panoramic camera) puts them back too.
    scene.camera.data.type = "PANO"
    with pytest.raises(RuntimeError, match="Analytic render: camera 'Camera' is PANO"):
        bpy.ops.render.analytic_camera(passes={"DEPTH"})
    assert _settings(bpy) == before


def test_render_with_analytic_sets_the_engine_and_renders_like_f12(clean_scene, addon_module):
    bpy = clean_scene
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 24, 16
    _analytic_scene(bpy)
    add_camera(bpy)
    scene.render.engine = "CYCLES"
    engine = _engine(addon_module)
    engine.reports.clear()
    assert bpy.ops.render.analytic_render() == {"FINISHED"}
    assert scene.render.engine == "ANALYTIC"  # kept, as choosing it in the panel
    (report,) = engine.reports
    assert report["error"] == "" and report["size"] == [24, 16] and len(report["objects"]) == 3
    assert report["written"] == ["Combined"]  # the View Layer's passes, as F12
    assert bpy.data.images["Render Result"].type == "RENDER_RESULT"
    assert bpy.ops.render.analytic_render("INVOKE_DEFAULT") == {"FINISHED"}  # no window: exec
    assert len(engine.reports) == 2
    scene.camera.data.type = "PANO"  # the engine's error is the report
    with pytest.raises(RuntimeError, match="only perspective and orthographic cameras"):
        bpy.ops.render.analytic_render()


def test_a_render_blender_refuses_to_start_is_a_value_error(clean_scene, addon_module):
    """render.render itself refuses (no camera: the operator's poll is passed by), before the
    engine runs: render_passes says so, and the settings are put back."""
    bpy = clean_scene
    _analytic_scene(bpy)
    before = _settings(bpy)
    with pytest.raises(ValueError, match="Blender did not start the render .*camera"):
        _operators(addon_module).render_passes(bpy.context, ["depth"])
    assert _settings(bpy) == before


def test_the_operator_renders_the_render_region_as_f12_does(clean_scene, addon_module):
    """A Render Region (border) renders only its pixels: the Images are the region's size and
    equal that part of a full render (the old operator ignored the region)."""
    bpy = clean_scene
    settings = bpy.context.scene.render
    settings.resolution_x, settings.resolution_y = 40, 30
    _analytic_scene(bpy)
    add_camera(bpy)

    def depth():
        image = bpy.data.images["Analytic Depth"]
        width, height = image.size
        pixels = np.empty(width * height * 4, np.float32)
        image.pixels.foreach_get(pixels)
        return pixels.reshape(height, width, 4)[::-1, :, 0]

    assert bpy.ops.render.analytic_camera(passes={"DEPTH"}) == {"FINISHED"}
    full = depth()
    settings.use_border = True
    settings.border_min_x, settings.border_max_x = 0.25, 0.75
    settings.border_min_y, settings.border_max_y = 0.2, 0.6
    x0, x1, y0, y1 = _engine(addon_module).border_pixels(settings, 40, 30)
    assert bpy.ops.render.analytic_camera(passes={"DEPTH"}) == {"FINISHED"}
    region = depth()
    assert region.shape == (y1 - y0, x1 - x0) == (12, 20)
    assert np.array_equal(region, full[30 - y1 : 30 - y0, x0:x1])
    assert (region < 1e9).sum() > 20
