"""render.analytic_camera refuses, before any work, what it cannot finish (issues 10 and 11).

- a resolution whose estimated memory exceeds the limit, or whose frame exceeds what one Blender
  Image holds (16384² traced 131 s then died with MemoryError; 65536² at 32767% raised at once);
- an Output Folder that is a file, lies under one or cannot be written (NotADirectoryError came
  only after the whole render was traced);
- an Output Folder relative to the .blend file (``//``) while the file is not saved (it wrote
  into the process's current directory).

Every refusal is an ERROR report naming the setting by its UI label, and leaves the scene, the
images, the files and the undo history as they were. The operator renders through Blender's own
``render.render`` (issue 11): a refusal on the plan comes from inside that render, after
Blender has made its viewer image "Render Result" (as a refused F12 does); it must stay empty.
"""

import os
import time
import tracemalloc

import pytest


def _module(addon_module, name):
    import importlib

    return importlib.import_module(f"{addon_module.__name__}.{name}")


def _scene(bpy, width=48, height=36, percentage=100):
    from mathutils import Vector

    bpy.ops.mesh.analytic_torus_add(major_radius=1.0, minor_radius=0.35, location=(-0.6, 0, 0))
    bpy.ops.mesh.analytic_sphere_add(radius=0.7, location=(1.4, 0.6, 0.2))
    scene = bpy.context.scene
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    camera.location = (0.0, -7.0, 3.0)
    camera.rotation_euler = (-Vector(camera.location)).to_track_quat("-Z", "Y").to_euler()
    scene.camera = camera
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    scene.collection.objects.link(sun)
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = percentage
    # An image of the user's, and one of an earlier render, both to be left as they are.
    bpy.data.images.new("Mine", 4, 4)
    bpy.data.images.new("Analytic Shaded", 8, 8, float_buffer=True)
    bpy.context.view_layer.update()


def _state(bpy, addon_module):
    """What a refusal must leave as it was: objects, data, images, settings, the last report."""
    scene = bpy.context.scene
    report = _module(addon_module, "addon.render_output").last_report(bpy.context.window_manager)
    return dict(
        objects=sorted((obj.name, tuple(obj.location)) for obj in bpy.data.objects),
        meshes=sorted(mesh.name for mesh in bpy.data.meshes),
        images=sorted(
            (image.name, tuple(image.size))
            for image in bpy.data.images
            if image.type != "RENDER_RESULT"
        ),
        engine=scene.render.engine,
        toggles=(bpy.context.view_layer.use_pass_combined, bpy.context.view_layer.use_pass_z),
        resolution=(
            scene.render.resolution_x,
            scene.render.resolution_y,
            scene.render.resolution_percentage,
        ),
        camera=scene.camera.name,
        frame=scene.frame_current,
        report=report,
    )


def _refused(bpy, addon_module, match, **arguments):
    """Run the operator as the UI does (with undo); it must refuse fast and change nothing.

    Returns the error text and the operator's tracemalloc peak (bytes).
    """
    scene = bpy.context.scene
    scene.frame_current = 3
    bpy.ops.ed.undo_push(message="frame 3")
    scene.frame_current = 4
    bpy.ops.ed.undo_push(message="frame 4")
    before = _state(bpy, addon_module)
    tracemalloc.start()
    began = time.perf_counter()
    try:
        with pytest.raises(RuntimeError, match=match) as raised:
            bpy.ops.render.analytic_camera("EXEC_DEFAULT", True, **arguments)
        seconds = time.perf_counter() - began
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert str(raised.value).startswith("Error: Analytic render: ")
    assert seconds < 2.0, f"refused only after {seconds:.1f} s"
    assert _state(bpy, addon_module) == before
    viewer = [tuple(image.size) for image in bpy.data.images if image.type == "RENDER_RESULT"]
    assert viewer in ([], [(0, 0)])  # nothing was rendered into Blender's viewer image
    # No undo step was recorded: one undo goes back past "frame 4" to "frame 3".
    bpy.ops.ed.undo()
    assert bpy.context.scene.frame_current == 3
    return str(raised.value), peak


# -- Size ---------------------------------------------------------------------------------------


def test_a_frame_larger_than_a_blender_image_is_refused_at_once(clean_scene, addon_module):
    bpy = clean_scene
    _scene(bpy, 65536, 65536, 32767)
    message, peak = _refused(bpy, addon_module, "Resolution", passes={"SHADED"})
    assert "Resolution 65536×65536 at 32767% (21474181×21474181 pixels)" in message
    assert "a Blender Image holds at most 536,870,911" in message
    assert peak < 4 << 20  # nothing of the frame was allocated


def test_the_largest_blender_image_is_refused_on_this_machines_memory(clean_scene, addon_module):
    """23170² fits one Blender Image; every pass of it needs about 190 GB: the real limit says
    no."""
    bpy = clean_scene
    budget = _module(addon_module, "core.render.budget")
    passes = ["depth", "normal", "index", "uv", "shaded"]
    if budget.estimate(23170, 23170, passes).total <= budget.memory_limit()[0]:
        pytest.skip("this machine has the memory for every pass at 23170²")
    _scene(bpy, 23170, 23170)
    message, peak = _refused(
        bpy, addon_module, "needs an estimated", passes={name.upper() for name in passes}
    )
    assert "Resolution 23170×23170 at 100% (23170×23170 pixels) needs an estimated" in message
    assert "more than the limit of" in message and "iB available" in message
    assert peak < 4 << 20


@pytest.fixture
def eight_gib(addon_module, monkeypatch):
    """The system says 8 GiB are available (so the limit is 6.4 GiB), whatever this machine has."""
    budget = _module(addon_module, "core.render.budget")
    monkeypatch.setattr(budget, "available_memory", lambda: (8 << 30, "test figure"))
    return budget


def test_a_resolution_needing_more_memory_than_the_limit_is_refused(
    clean_scene, addon_module, eight_gib
):
    bpy = clean_scene
    _scene(bpy, 16384, 16384)
    message, peak = _refused(bpy, addon_module, "needs an estimated", passes={"SHADED"})
    assert "Resolution 16384×16384 at 100% (16384×16384 pixels) needs an estimated" in message
    assert "GiB" in message
    assert "limit of 6.4 GiB (80% of 8.0 GiB available, test figure)" in message
    assert peak < 4 << 20


def test_the_plans_surfaces_and_lights_count_before_tracing(
    clean_scene, addon_module, eight_gib, monkeypatch
):
    """A frame that passes the first check is refused on its plan (parametric, shadows)."""
    bpy = clean_scene
    _scene(bpy, 3000, 2000)
    bpy.ops.mesh.analytic_mobius_add(location=(0.0, 0.0, 1.5))
    budget = eight_gib
    first = budget.estimate(3000, 2000, ["shaded"], 64)
    # Between the first check's estimate and the plan's (the Möbius band's rays, the sun).
    available = int(first.total / 0.8) + (1 << 20)
    monkeypatch.setattr(budget, "available_memory", lambda: (available, "test figure"))
    message, _ = _refused(bpy, addon_module, "needs an estimated", passes={"SHADED"}, threads=64)
    assert "Resolution 3000×2000 at 100% (3000×2000 pixels)" in message


def test_normal_sizes_still_render_under_the_limit(clean_scene, addon_module, eight_gib, tmp_path):
    bpy = clean_scene
    _scene(bpy, 64, 48)
    result = bpy.ops.render.analytic_camera(passes={"SHADED", "DEPTH"}, output_dir=str(tmp_path))
    assert result == {"FINISHED"}
    assert tuple(bpy.data.images["Analytic Shaded"].size) == (64, 48)
    assert sorted(os.listdir(tmp_path)) == ["analytic_depth.png", "analytic_shaded.png"]


@pytest.mark.parametrize(
    "passes, threads, png",
    [
        ({"SHADED"}, 1, True),
        ({"DEPTH", "NORMAL", "INDEX", "UV", "SHADED"}, 2, True),
        ({"NORMAL"}, 1, False),
        ({"DEPTH", "NORMAL", "INDEX", "UV", "SHADED"}, 2, False),
    ],
)
def test_the_estimate_bounds_a_real_renders_peak(
    clean_scene, addon_module, tmp_path, passes, threads, png
):
    """The whole operator (plan, trace, Images, PNGs): tracemalloc's peak plus Blender's own
    float RGBA Images (16 bytes a pixel and pass, unseen by tracemalloc) and Render Result
    within the estimate."""
    bpy = clean_scene
    _scene(bpy, 512, 384)
    for image in list(bpy.data.images):
        bpy.data.images.remove(image)
    engine = _module(addon_module, "addon.engine")
    budget = _module(addon_module, "core.render.budget")
    names = sorted(name.lower() for name in passes)
    folder = str(tmp_path) if png else ""
    # The plan the operator's render will make (the same objects: all shown and rendered).
    plan = engine.prepare(
        bpy.context.evaluated_depsgraph_get(), passes=names, check_memory=False
    ).plan
    estimate = budget.plan_estimate(plan, threads, png)
    del plan
    tracemalloc.start()
    try:
        start = tracemalloc.get_traced_memory()[0]
        assert bpy.ops.render.analytic_camera(
            passes=passes, output_dir=folder, threads=threads
        ) == {"FINISHED"}
        measured = tracemalloc.get_traced_memory()[1] - start + 512 * 384 * 16 * len(passes)
    finally:
        tracemalloc.stop()
    # Blender's Render Result too (the render goes through render.render): float32 channels
    # of Combined (always there) and of each other enabled pass, also unseen by tracemalloc.
    channels = 4 + sum(
        spec.channels for spec in engine.PASSES if spec.core in names and spec.core != "shaded"
    )
    measured += 512 * 384 * 4 * channels
    print(f"{names} on {threads}: measured {measured:,} B, estimate {estimate.total:,} B")
    assert measured <= estimate.total <= 4 * measured
    assert len(os.listdir(tmp_path)) == (len(passes) if png else 0)


# -- Output Folder ------------------------------------------------------------------------------


def test_a_folder_that_fails_during_the_render_is_reported(
    clean_scene, addon_module, tmp_path, monkeypatch
):
    """Checked before tracing, the folder can still fail later (removed, disk full): a report."""
    bpy = clean_scene
    _scene(bpy)
    operators = _module(addon_module, "addon.operators.render")

    def full_disk(path, rgba):
        raise OSError(28, "No space left on device", path)

    monkeypatch.setattr(operators.core_render, "write_png", full_disk)
    with pytest.raises(RuntimeError, match="failed after the render") as raised:
        bpy.ops.render.analytic_camera(passes={"DEPTH"}, output_dir=str(tmp_path))
    assert f"Output Folder '{tmp_path}'" in str(raised.value)
    assert "No space left on device" in str(raised.value)
    assert os.listdir(tmp_path) == []


def test_an_output_folder_that_is_a_file_is_refused_before_tracing(
    clean_scene, addon_module, tmp_path
):
    bpy = clean_scene
    _scene(bpy)
    blocker = tmp_path / "notes.txt"
    blocker.write_text("mine")
    message, _ = _refused(
        bpy, addon_module, "Output Folder", passes={"DEPTH"}, output_dir=str(blocker)
    )
    assert f"Output Folder '{blocker}' is a file, not a folder" in message
    message, _ = _refused(
        bpy, addon_module, "Output Folder", passes={"DEPTH"}, output_dir=str(blocker / "renders")
    )
    assert f"lies under the file '{blocker}'" in message
    assert blocker.read_text() == "mine" and os.listdir(tmp_path) == ["notes.txt"]


def test_an_output_folder_that_cannot_be_written_is_refused(clean_scene, addon_module):
    bpy = clean_scene
    _scene(bpy)
    # /proc takes no new entry, even for root (whom permission bits do not stop).
    message, _ = _refused(
        bpy,
        addon_module,
        "cannot be written",
        passes={"DEPTH"},
        output_dir="/proc/analytic-renders",
    )
    assert "Output Folder '/proc/analytic-renders' cannot be written" in message
    assert not os.path.exists("/proc/analytic-renders")


def test_a_blend_relative_folder_needs_a_saved_file(
    clean_scene, addon_module, tmp_path, monkeypatch
):
    bpy = clean_scene
    _scene(bpy)
    working = tmp_path / "working"
    working.mkdir()
    monkeypatch.chdir(working)
    assert bpy.data.filepath == ""
    message, _ = _refused(bpy, addon_module, "not saved", passes={"DEPTH"}, output_dir="//renders")
    assert "Output Folder '//renders' is relative to the .blend file (//)" in message
    assert "save the file or choose an absolute folder" in message
    assert os.listdir(working) == []  # nothing written into the current directory
    # Saved, // is the .blend file's folder (Blender's rule).
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "scene.blend"))
    assert bpy.ops.render.analytic_camera(passes={"DEPTH"}, output_dir="//renders") == {"FINISHED"}
    assert os.listdir(tmp_path / "renders") == ["analytic_depth.png"]
    assert os.listdir(working) == []


def test_a_missing_output_folder_is_made_only_when_the_render_is_written(
    clean_scene, addon_module, tmp_path
):
    bpy = clean_scene
    _scene(bpy)
    operators = _module(addon_module, "addon.operators.render")
    folder = tmp_path / "new" / "renders"
    assert operators.output_folder_problem(str(folder)) == ""
    assert not (tmp_path / "new").exists() and os.listdir(tmp_path) == []  # probe removed
    assert bpy.ops.render.analytic_camera(passes={"INDEX"}, output_dir=str(folder)) == {"FINISHED"}
    assert os.listdir(folder) == ["analytic_index.png"]
