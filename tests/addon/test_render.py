"""render.analytic_camera against Blender: camera rays vs view_frame, coverage vs Cycles, images."""

import json
import os

import numpy as np
import pytest


def _core_render(addon_module):
    import importlib
    return importlib.import_module(addon_module.__name__ + ".core.render")


def _scene_module(addon_module):
    import importlib
    return importlib.import_module(addon_module.__name__ + ".addon.analytic_scene")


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


@pytest.mark.parametrize("settings", [
    dict(resolution_x=64, resolution_y=36),
    dict(resolution_x=36, resolution_y=64, shift_x=0.2, shift_y=-0.1),
    dict(resolution_x=50, resolution_y=40, sensor_fit="VERTICAL", lens=35.0),
    dict(resolution_x=50, resolution_y=40, sensor_fit="HORIZONTAL", resolution_percentage=50),
    dict(resolution_x=40, resolution_y=40, pixel_aspect_x=1.0, pixel_aspect_y=2.0),
    dict(resolution_x=48, resolution_y=30, type="ORTHO", ortho_scale=5.0, shift_x=0.1),
    dict(resolution_x=30, resolution_y=48, type="ORTHO", ortho_scale=3.0, pixel_aspect_x=2.0),
])
def test_camera_rays_match_view_frame(clean_scene, addon_module, settings):
    bpy = clean_scene
    scene = bpy.context.scene
    camera_keys = {"shift_x", "shift_y", "sensor_fit", "lens", "type", "ortho_scale"}
    camera = add_camera(bpy, **{k: v for k, v in settings.items() if k in camera_keys})
    for key, value in settings.items():
        if key not in camera_keys:
            setattr(scene.render, key, value)
    model = _scene_module(addon_module).camera_model(scene, camera,
                                                     bpy.context.evaluated_depsgraph_get())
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


def _analytic_scene(bpy, segments_scale=1.0):
    bpy.ops.mesh.analytic_torus_add(major_radius=1.0, minor_radius=0.35, location=(-0.6, 0, 0),
                                    rotation=(0.5, 0.0, 0.0))
    bpy.ops.mesh.analytic_sphere_add(radius=0.7, location=(1.4, 0.6, 0.2))
    bpy.ops.mesh.analytic_cylinder_add(radius=0.4, depth=1.2, location=(0.4, -1.2, -0.3),
                                       rotation=(0.0, 1.2, 0.3))
    return [obj for obj in bpy.context.scene.objects if obj.type == "MESH"]


def _set_tolerance(objects, tolerance):
    for obj in objects:
        obj.analytic_surface.tolerance = tolerance  # regenerates the preview mesh


def _reference(addon_module):
    import importlib
    return importlib.import_module(addon_module.__name__ + ".addon.cycles_reference")


def _compare(addon_module):
    import importlib
    return importlib.import_module(addon_module.__name__ + ".core.render.compare")


def test_coverage_depth_and_normals_converge_to_cycles(clean_scene, addon_module, tmp_path):
    bpy = clean_scene
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 96, 72
    objects = _analytic_scene(bpy)
    add_camera(bpy)
    plan, built, _ = _scene_module(addon_module).plan_camera_render(
        bpy.context, ["index", "depth", "normal"])
    analytic = _core_render(addon_module).render(plan).passes
    reference, compare = _reference(addon_module), _compare(addon_module)
    rows = []
    for tolerance in (3e-2, 3e-3, 3e-4):
        _set_tolerance(objects, tolerance)
        bpy.context.view_layer.update()
        # Cycles renders `built` in instance order: its index is the analytic index.
        colour = reference.cycles_image(bpy, scene, built, "color",
                                        str(tmp_path / f"c{tolerance}.exr"))
        covered = colour[..., 3] > 0.5
        cycles_index = np.where(
            covered, np.rint(colour[..., 0] * reference.INDEX_LEVELS).astype(int) - 1, -1)
        mismatch = cycles_index != analytic["index"]
        edges = compare.silhouette_mask(analytic["index"])
        depth = reference.cycles_image(bpy, scene, built, "depth",
                                       str(tmp_path / f"d{tolerance}.exr"))
        normal = reference.cycles_image(bpy, scene, built, "normal",
                                        str(tmp_path / f"n{tolerance}.exr"))
        same = ~mismatch & (analytic["index"] >= 0) & ~edges
        depth_error = np.abs(depth[..., 0] - analytic["depth"])[same]
        cycles_normal = normal[..., :3] * 2.0 - 1.0
        cycles_normal /= np.linalg.norm(cycles_normal, axis=-1, keepdims=True)
        # Cycles' true normal faces the camera; compare up to sign (two-sided shading).
        cosine = np.abs(np.einsum("ijk,ijk->ij", cycles_normal, analytic["normal"]))[same]
        angle = np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))
        rows.append(dict(tolerance=tolerance, mismatches=int(mismatch.sum()),
                         off_silhouette=int((mismatch & ~edges).sum()),
                         depth_max=float(depth_error.max()), normal_mean=float(angle.mean())))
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
    result = bpy.ops.render.analytic_camera(passes={"DEPTH", "NORMAL", "INDEX", "UV", "SHADED"},
                                            output_dir=str(tmp_path))
    assert result == {"FINISHED"}
    report = _scene_module(addon_module).last_report(bpy.context.window_manager)
    assert report["size"] == [40, 30] and len(report["objects"]) == 3
    assert any("Hidden skipped: hidden from the render" in line for line in report["plan"])
    assert report["stats"]["camera_rays"] == 1200
    for name in ("depth", "normal", "index", "uv", "shaded"):
        assert os.path.isfile(tmp_path / f"analytic_{name}.png")
        image = bpy.data.images[f"Analytic {dict(depth='Depth', normal='Normal', index='Object Index', uv='UV', shaded='Shaded')[name]}"]
        assert tuple(image.size) == (40, 30)
    pixels = np.empty(40 * 30 * 4, np.float32)
    bpy.data.images["Analytic Object Index"].pixels.foreach_get(pixels)
    assert set(np.unique(pixels.reshape(-1, 4)[:, 0])) <= {-1.0, 0.0, 1.0, 2.0}


def test_render_without_camera_is_refused(clean_scene, addon_module):
    bpy = clean_scene
    assert not bpy.ops.render.analytic_camera.poll()


def test_depth_only_plan_skips_geometry_and_lights(clean_scene, addon_module):
    bpy = clean_scene
    bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 20, 20
    _analytic_scene(bpy)
    add_camera(bpy)
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    bpy.context.scene.collection.objects.link(sun)
    assert bpy.ops.render.analytic_camera(passes={"DEPTH"}) == {"FINISHED"}
    stats = _scene_module(addon_module).last_report(bpy.context.window_manager)["stats"]
    assert stats["geometry_evaluations"] == 0 and stats["shadow_rays"] == 0


def test_cancelled_render_writes_nothing(clean_scene, addon_module, tmp_path):
    bpy = clean_scene
    bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 20, 200
    _analytic_scene(bpy)
    add_camera(bpy)
    operators = __import__(addon_module.__name__ + ".addon.operators_render",
                           fromlist=["render_camera"])
    with pytest.raises(_core_render(addon_module).RenderCancelled):
        operators.render_camera(bpy.context, ["depth"], str(tmp_path),
                                progress=lambda fraction: fraction < 0.5)
    assert os.listdir(tmp_path) == [] and "Analytic Depth" not in bpy.data.images


def test_render_camera_script_renders_a_saved_file(clean_scene, addon_module, extension_zip,
                                                   tmp_path):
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
    done = subprocess.run([sys.executable, script, blend, "--passes", "depth,index",
                           "--out", str(out), "--zip", extension_zip],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "[render] plan: geometry (normal, uv, error) at hits: no" in done.stdout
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
    plan, built, _ = _scene_module(addon_module).plan_camera_render(bpy.context, ["depth"])
    names = [obj.name for obj in built]
    assert plan.deformed == [names.index(twisted.name)]
    assert plan.rigid == [names.index(rigid.name)]
    assert (f"deformation inversion: 1 of 2 instances ({twisted.name}); skipped for 1 rigid one"
            in plan.describe())
    stats = _core_render(addon_module).render(plan).stats
    assert 0 < stats["inversion_tests"] < stats["instance_tests"]


def _operators(addon_module):
    return __import__(addon_module.__name__ + ".addon.operators_render",
                      fromlist=["ModalRender"])


def test_modal_ticks_collect_tiles_from_the_workers_and_write_at_the_end(clean_scene,
                                                                        addon_module):
    import time
    from types import SimpleNamespace
    bpy = clean_scene
    bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 40, 200
    _analytic_scene(bpy)
    add_camera(bpy)
    operators = _operators(addon_module)
    plan, objects, problems = _scene_module(addon_module).plan_camera_render(
        bpy.context, ["depth", "index"])
    headers, reports = [], []
    stand_in = SimpleNamespace(
        _job=operators.ModalRender(plan, threads=2), _objects=objects, _problems=problems,
        output_dir="", _header=lambda context, text: headers.append(text),
        _finish=lambda context: headers.append(None),
        report=lambda kind, text: reports.append((kind, text)))
    modal = operators.RENDER_OT_analytic_camera.modal
    timer, key = SimpleNamespace(type="TIMER", value="NOTHING"), SimpleNamespace(
        type="A", value="PRESS")
    assert modal(stand_in, bpy.context, key) == {"PASS_THROUGH"}  # input is never held up
    ticks, state = 0, {"RUNNING_MODAL"}
    while state == {"RUNNING_MODAL"}:
        state = modal(stand_in, bpy.context, timer)
        ticks += 1
        time.sleep(0.002)
    # 7 tiles, at most 4 in flight (2 per worker): no single tick can collect them all.
    assert state == {"FINISHED"} and ticks > 1  # tiles came back over several ticks
    assert headers[-1] is None and reports[-1][0] == {"INFO"}
    assert "on 2 threads" in reports[-1][1]
    expected = _core_render(addon_module).Render(plan, threads=1).run()
    pixels = np.empty(40 * 200 * 4, np.float32)
    bpy.data.images["Analytic Object Index"].pixels.foreach_get(pixels)
    index = pixels.reshape(200, 40, 4)[::-1, :, 0]
    assert np.array_equal(index, expected.passes["index"])


def test_modal_escape_joins_the_workers_and_writes_nothing(clean_scene, addon_module):
    from types import SimpleNamespace
    bpy = clean_scene
    bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 20, 200
    _analytic_scene(bpy)
    add_camera(bpy)
    operators = _operators(addon_module)
    plan, objects, problems = _scene_module(addon_module).plan_camera_render(
        bpy.context, ["depth"])
    job = operators.ModalRender(plan, threads=2)
    reports = []
    stand_in = SimpleNamespace(_job=job, _objects=objects, _problems=problems, output_dir="",
                               _header=lambda context, text: None,
                               _finish=lambda context: None,
                               report=lambda kind, text: reports.append((kind, text)))
    modal = operators.RENDER_OT_analytic_camera.modal
    modal(stand_in, bpy.context, SimpleNamespace(type="TIMER", value="NOTHING"))
    assert modal(stand_in, bpy.context, SimpleNamespace(type="ESC", value="PRESS")) == {
        "CANCELLED"}
    assert job.job._pool is None and not job.job._running  # no worker outlives the operator
    assert "nothing was written" in reports[-1][1]
    assert "Analytic Depth" not in bpy.data.images
    with pytest.raises(_core_render(addon_module).RenderCancelled):
        job.result()
