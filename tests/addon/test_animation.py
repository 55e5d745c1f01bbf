"""addon/animation.py: keyframed and driven parameters, and the preview mesh that follows them.

The torus minor radius is keyed 0.25 → 0.5 over frames 1 → 21 (Bézier, Blender's default); the
value expected at a frame is the F-curve's own ``evaluate``, never a hard-coded number.
"""

import importlib
import os

import numpy as np
import pytest

from tests.addon.fcurves import fcurve

MAJOR, START, END = 1.0, 0.25, 0.5
TOLERANCE = 1e-2


def _module(addon_module, name):
    return importlib.import_module(f"{addon_module.__name__}.addon.{name}")


@pytest.fixture
def animation(addon_module):
    module = _module(addon_module, "animation")
    module.clear_cache()
    module.stats.reset()
    return module


def vertex_positions(mesh):
    positions = np.zeros(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", positions)
    return positions.reshape(-1, 3).astype(np.float64)


def add_torus(bpy, name="Torus", location=(0.0, 0.0, 0.0)):
    assert bpy.ops.mesh.analytic_torus_add(
        major_radius=MAJOR, minor_radius=START, tolerance=TOLERANCE, location=location
    ) == {"FINISHED"}
    obj = bpy.context.object
    obj.name = name
    return obj


def key_minor_radius(bpy, obj):
    """Keys START at frame 1 and END at frame 21, and goes to frame 1."""
    props = obj.analytic_surface
    props.minor_radius = START
    assert props.keyframe_insert("minor_radius", frame=1)
    props.minor_radius = END
    assert props.keyframe_insert("minor_radius", frame=21)
    bpy.context.scene.frame_set(1)


def torus_distance(points, major, minor):
    """(N,) signed distance of points to the exact torus in XY around Z."""
    rho = np.hypot(points[:, 0], points[:, 1])
    return np.hypot(rho - major, points[:, 2]) - minor


def assert_preview_is(addon_module, obj, minor):
    """The mesh is the add-on's own tessellation of the torus (MAJOR, minor), within tolerance."""
    definition = _module(addon_module, "definition")
    built = definition.build_preview(
        "TORUS", {"major_radius": MAJOR, "minor_radius": minor}, TOLERANCE
    )
    vertices = vertex_positions(obj.data)
    assert vertices.shape == built.mesh.vertices.shape
    # Positions are stored as float32: equal to the build up to that rounding.
    assert np.abs(vertices - built.mesh.vertices).max() < 1e-6
    allowed = built.absolute_tolerance
    assert np.abs(torus_distance(vertices, MAJOR, minor)).max() <= allowed + 1e-6
    props = obj.analytic_surface
    assert props.status == "" and props.max_deviation <= allowed
    assert props["_in_force"]["minor_radius"] == pytest.approx(minor)


def test_every_parameter_is_animatable_but_the_family(bpy_module, addon_module):
    properties = _module(addon_module, "properties")
    rna = bpy_module.types.Object.bl_rna.properties["analytic_surface"].fixed_type.bl_rna
    definition = _module(addon_module, "definition")
    # Texts cannot be keyed (Blender has no string F-Curves), and the formula parameters are a
    # collection: each item's value is animatable instead.
    unkeyable = {"family", definition.FORMULA_PARAMETERS, *definition.FORMULA_TEXTS}
    for name in properties.definition_names():
        assert rna.properties[name].is_animatable == (name not in unkeyable), name
    item = rna.properties[definition.FORMULA_PARAMETERS].fixed_type.bl_rna
    assert item.properties["value"].is_animatable and not item.properties["name"].is_animatable
    # Read-only display values are not definition values and stay unanimatable.
    for name in ("face_count", "max_deviation", "status"):
        assert not rna.properties[name].is_animatable, name


def test_every_parameter_takes_a_keyframe_and_a_driver(clean_scene, addon_module, animation):
    bpy = clean_scene
    obj = add_torus(bpy)
    props = obj.analytic_surface
    definition = _module(addon_module, "definition")
    names = [
        name
        for name in _module(addon_module, "properties").definition_names()
        if name not in {"family", definition.FORMULA_PARAMETERS, *definition.FORMULA_TEXTS}
    ]
    for name in names:
        assert props.keyframe_insert(name, frame=1), name
        assert fcurve(obj, f"analytic_surface.{name}") is not None, name
    with pytest.raises(TypeError, match="not animatable"):
        props.keyframe_insert("family", frame=1)
    driven = props.driver_add("radius1")
    assert driven.data_path == "analytic_surface.radius1"


def test_keyframed_radius_is_interpolated_and_previewed_at_frame_11(
    clean_scene, addon_module, animation
):
    bpy = clean_scene
    obj = add_torus(bpy)
    key_minor_radius(bpy, obj)
    assert_preview_is(addon_module, obj, START)
    before = vertex_positions(obj.data)
    animation.stats.reset()
    bpy.context.scene.frame_set(11)
    expected = fcurve(obj, "analytic_surface.minor_radius").evaluate(11)
    assert START < expected < END
    assert obj.analytic_surface.minor_radius == pytest.approx(expected, abs=1e-7)
    assert_preview_is(addon_module, obj, obj.analytic_surface.minor_radius)
    assert animation.stats.regenerated["Torus"] == 1
    assert (
        vertex_positions(obj.data).shape != before.shape
        or np.abs(vertex_positions(obj.data) - before).max() > 0.05
    )


def test_scrubbing_regenerates_only_when_the_values_change(clean_scene, addon_module, animation):
    bpy = clean_scene
    scene = bpy.context.scene
    obj = add_torus(bpy)
    key_minor_radius(bpy, obj)
    animation.clear_cache()
    animation.stats.reset()
    seen = []
    for frame in (11, 1, 11, 1, 11, 11, 25, 30):
        scene.frame_set(frame)
        seen.append(
            (animation.stats.regenerations, animation.stats.tessellated, animation.stats.cache_hits)
        )
    assert seen == [
        (1, 1, 0),  # 11: new values, tessellated
        (2, 2, 0),  # 1: tessellated (the cache was cleared after the setup)
        (3, 2, 1),  # 11 again: from the cache
        (4, 2, 2),  # 1 again: from the cache
        (5, 2, 3),  # 11
        (5, 2, 3),  # 11 once more: nothing changed, nothing done
        (6, 3, 3),  # 25: past the last key, END
        (6, 3, 3),  # 30: a new frame, the same value: nothing done
    ]
    assert_preview_is(addon_module, obj, END)


def test_a_driver_on_a_parameter_follows_the_frame_and_its_inputs(
    clean_scene, addon_module, animation
):
    bpy = clean_scene
    scene = bpy.context.scene
    obj = add_torus(bpy)
    driver = obj.analytic_surface.driver_add("minor_radius").driver
    driver.expression = "frame / 40"
    for frame in (12, 16):
        scene.frame_set(frame)
        assert obj.analytic_surface.minor_radius == pytest.approx(frame / 40)
        assert_preview_is(addon_module, obj, obj.analytic_surface.minor_radius)
    assert animation.stats.regenerated["Torus"] == 2

    # A driver reading another object: moving it (no frame change) reshapes the torus, through
    # the depsgraph handler.
    empty = bpy.data.objects.new("Handle", None)
    scene.collection.objects.link(empty)
    empty.location.x = 0.3
    other = add_torus(bpy, "Driven", location=(4.0, 0.0, 0.0))
    driver = other.analytic_surface.driver_add("minor_radius").driver
    driver.type = "SCRIPTED"
    variable = driver.variables.new()
    variable.name = "x"
    variable.targets[0].id = empty
    variable.targets[0].data_path = "location.x"
    driver.expression = "x"
    bpy.context.view_layer.update()
    assert_preview_is(addon_module, other, other.analytic_surface.minor_radius)
    empty.location.x = 0.45
    bpy.context.view_layer.update()
    assert other.analytic_surface.minor_radius == pytest.approx(0.45)
    assert_preview_is(addon_module, other, 0.45)


def test_an_unanimated_object_is_never_regenerated_on_frame_change(
    clean_scene, addon_module, animation
):
    bpy = clean_scene
    scene = bpy.context.scene
    static = add_torus(bpy, "Static", location=(4.0, 0.0, 0.0))
    moving = add_torus(bpy, "Moving", location=(-4.0, 0.0, 0.0))
    assert moving.keyframe_insert("location", frame=1)
    moving.location.z = 2.0
    assert moving.keyframe_insert("location", frame=21)
    animated = add_torus(bpy, "Animated")
    key_minor_radius(bpy, animated)
    meshes = {obj.name: (obj.data, vertex_positions(obj.data)) for obj in (static, moving)}
    animation.stats.reset()
    for frame in (5, 11, 21, 1):
        scene.frame_set(frame)
    assert animation.stats.regenerated == {"Animated": 4}
    assert moving.matrix_world.translation.z == pytest.approx(0.0)
    for obj in (static, moving):
        mesh, positions = meshes[obj.name]
        assert obj.data == mesh and np.array_equal(vertex_positions(obj.data), positions)
        assert obj.analytic_surface.status == ""


@pytest.mark.parametrize("duplicate_animated", [True, False])
def test_linked_duplicates_share_the_animated_preview(
    clean_scene, addon_module, animation, duplicate_animated
):
    """Alt+D shares the definition: with its animation (copied by Alt+D) or without it."""
    bpy = clean_scene
    obj = add_torus(bpy)
    key_minor_radius(bpy, obj)
    bpy.ops.object.duplicate_move_linked()
    duplicate = bpy.context.object
    assert duplicate != obj and duplicate.data == obj.data
    assert duplicate.animation_data is not None and duplicate.animation_data.action is not None
    if not duplicate_animated:
        duplicate.animation_data_clear()
    animation.stats.reset()
    bpy.context.scene.frame_set(11)
    assert duplicate.data == obj.data  # still one mesh, written once
    assert animation.stats.regenerations == 1
    minor = obj.analytic_surface.minor_radius
    assert duplicate.analytic_surface.minor_radius == pytest.approx(minor)
    assert_preview_is(addon_module, duplicate, minor)


def test_edit_mode_is_respected_on_frame_change(clean_scene, addon_module, animation):
    bpy = clean_scene
    obj = add_torus(bpy)
    key_minor_radius(bpy, obj)
    before = vertex_positions(obj.data)
    bpy.ops.object.mode_set(mode="EDIT")
    animation.stats.reset()
    bpy.context.scene.frame_set(11)
    assert obj.analytic_surface.status == _module(addon_module, "preview").EDIT_MODE_STATUS
    assert animation.stats.regenerations == 0 and animation.stats.refused == 1
    bpy.ops.object.mode_set(mode="OBJECT")
    assert np.array_equal(vertex_positions(obj.data), before)


def test_the_camera_render_of_frames_1_11_21_sees_each_frames_radius(
    clean_scene, addon_module, animation
):
    bpy = clean_scene
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 40, 30
    obj = add_torus(bpy)
    key_minor_radius(bpy, obj)
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    camera.location = (0.0, -3.5, 2.5)
    camera.rotation_euler = (-camera.location).to_track_quat("-Z", "Y").to_euler()
    scene.camera = camera
    core = addon_module.core
    curve = fcurve(obj, "analytic_surface.minor_radius")
    depths = {}
    for frame in (1, 11, 21):
        scene.frame_set(frame)
        minor = obj.analytic_surface.minor_radius  # float32, as stored
        assert minor == pytest.approx(curve.evaluate(frame), abs=1e-7)
        assert_preview_is(addon_module, obj, minor)
        assert bpy.ops.render.analytic_camera(passes={"DEPTH"}) == {"FINISHED"}
        pixels = np.empty(40 * 30 * 4, np.float32)
        bpy.data.images["Analytic Depth"].pixels.foreach_get(pixels)
        depth = pixels.reshape(30, 40, 4)[::-1, :, 0].ravel()  # top row first, as the rays
        rays = (
            _module(addon_module, "analytic_scene")
            .camera_model(scene, camera, bpy.context.evaluated_depsgraph_get())
            .rays()
        )
        exact = core.Torus(major_radius=MAJOR, minor_radius=minor).intersect(rays).t
        hit = np.isfinite(exact)
        assert hit.sum() > 100
        assert np.array_equal(depth < 1e9, hit)  # the background is a large constant
        assert np.abs(depth[hit] - exact[hit]).max() < 1e-5
        depths[frame] = np.where(hit, exact, np.inf)
    # The three frames differ on many pixels of the tube, so the check above could fail.
    for a, b in ((1, 11), (11, 21)):
        changed = ~np.isclose(depths[a], depths[b], rtol=0.0, atol=0.02)
        assert changed.sum() > 50, (a, b)


def test_a_keyed_boolean_switches_at_its_key(clean_scene, addon_module, animation):
    """Booleans are animatable too (constant interpolation): a cylinder loses its caps."""
    bpy = clean_scene
    assert bpy.ops.mesh.analytic_cylinder_add(tolerance=TOLERANCE) == {"FINISHED"}
    obj = bpy.context.object
    props = obj.analytic_surface
    assert props.keyframe_insert("caps", frame=1)
    props.caps = False
    assert props.keyframe_insert("caps", frame=10)
    scene = bpy.context.scene
    faces = {}
    for frame in (1, 9, 10, 1):
        scene.frame_set(frame)
        faces.setdefault(frame, []).append((props.caps, len(obj.data.polygons)))
    assert faces[1][0] == faces[1][1] == faces[9][0] and faces[1][0][0] is True
    assert faces[10][0][0] is False and faces[10][0][1] < faces[1][0][1]
    assert animation.stats.regenerations == 3  # 1 (from the uncapped edit), 10, 1


def test_save_and_reload_keep_the_animation_and_the_handler(
    clean_scene, addon_module, animation, tmp_path
):
    bpy = clean_scene
    obj = add_torus(bpy)
    key_minor_radius(bpy, obj)
    bpy.context.scene.frame_set(11)
    path = str(tmp_path / "animated.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    assert "Torus" not in bpy.data.objects
    bpy.ops.wm.open_mainfile(filepath=path)
    assert animation.on_frame_change in bpy.app.handlers.frame_change_post
    obj = bpy.data.objects["Torus"]
    curve = fcurve(obj, "analytic_surface.minor_radius")
    assert [tuple(point.co) for point in curve.keyframe_points] == [
        (1.0, pytest.approx(START)),
        (21.0, pytest.approx(END)),
    ]
    assert_preview_is(addon_module, obj, curve.evaluate(11))
    animation.stats.reset()
    bpy.context.scene.frame_set(11)  # what the file shows is already in force
    assert animation.stats.regenerations == 0
    bpy.context.scene.frame_set(21)
    assert animation.stats.regenerated["Torus"] == 1
    assert_preview_is(addon_module, obj, END)
    assert os.path.isfile(path)


def test_an_invalid_keyed_value_keeps_the_mesh_and_is_not_retried(
    clean_scene, addon_module, animation
):
    bpy = clean_scene
    scene = bpy.context.scene
    obj = add_torus(bpy)
    props = obj.analytic_surface
    assert props.keyframe_insert("minor_radius", frame=1)
    props.minor_radius = -0.1  # refused by the torus check, which names it
    assert props.status != ""
    assert props.keyframe_insert("minor_radius", frame=21)
    scene.frame_set(1)
    assert_preview_is(addon_module, obj, START)
    before = vertex_positions(obj.data)
    animation.stats.reset()
    for frame in (21, 21, 22):
        scene.frame_set(frame)
    assert "Minor Radius" in _module(addon_module, "properties").ui_text(props.status)
    assert np.array_equal(vertex_positions(obj.data), before)
    assert animation.stats.refused == 1 and animation.stats.regenerations == 0
    scene.frame_set(1)  # the mesh shows frame 1's definition already: only the status clears
    assert animation.stats.regenerations == 0 and props.status == ""
    assert_preview_is(addon_module, obj, START)


def test_a_linked_animated_object_is_never_written(clean_scene, addon_module, animation, tmp_path):
    bpy = clean_scene
    obj = add_torus(bpy)
    key_minor_radius(bpy, obj)
    path = str(tmp_path / "library.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    with bpy.data.libraries.load(path, link=True) as (source, target):
        target.objects = ["Torus"]
    linked = target.objects[0]
    bpy.context.scene.collection.objects.link(linked)
    assert linked.library is not None
    before = vertex_positions(linked.data)
    animation.stats.reset()
    bpy.context.scene.frame_set(11)
    assert (
        linked.evaluated_get(bpy.context.evaluated_depsgraph_get()).analytic_surface.minor_radius
        > START
    )  # its animation runs
    assert animation.stats.regenerations == 0 and animation.stats.refused == 0
    assert np.array_equal(vertex_positions(linked.data), before)


def test_an_animation_render_shows_each_frames_preview(
    clean_scene, addon_module, animation, tmp_path
):
    """Cycles renders the preview mesh: its coverage of a top view follows the keyed radius."""
    bpy = clean_scene
    scene = bpy.context.scene
    obj = add_torus(bpy)
    props = obj.analytic_surface
    props.minor_radius = START
    assert props.keyframe_insert("minor_radius", frame=1)
    props.minor_radius = END
    assert props.keyframe_insert("minor_radius", frame=3)
    scene.frame_set(1)
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    camera.location = (0.0, 0.0, 5.0)
    camera.data.type, camera.data.ortho_scale = "ORTHO", 3.2
    scene.camera = camera
    scene.render.engine = "CYCLES"
    scene.cycles.samples = 1
    scene.render.film_transparent = True
    side = 32
    scene.render.resolution_x = scene.render.resolution_y = side
    scene.frame_start, scene.frame_end = 1, 3
    scene.render.filepath = str(tmp_path / "frame_")
    bpy.ops.render.render(animation=True)
    curve = fcurve(obj, "analytic_surface.minor_radius")
    pixel_area = (3.2 / side) ** 2
    for frame in (1, 2, 3):
        image = bpy.data.images.load(str(tmp_path / f"frame_{frame:04d}.png"))
        pixels = np.empty(side * side * 4, np.float32)
        image.pixels.foreach_get(pixels)
        covered = int((pixels.reshape(-1, 4)[:, 3] > 0.5).sum())
        # The annulus seen from above: area 4π·R·r.
        expected = 4.0 * np.pi * MAJOR * curve.evaluate(frame) / pixel_area
        assert abs(covered - expected) < 0.06 * expected, (frame, covered, expected)


def test_a_keyed_value_edited_by_hand_stays_until_the_frame_changes(
    clean_scene, addon_module, animation
):
    """As in Blender: an edit of an animated field shows until the next frame change."""
    bpy = clean_scene
    obj = add_torus(bpy)
    key_minor_radius(bpy, obj)
    obj.analytic_surface.minor_radius = 0.4  # the update callback regenerates
    animation.stats.reset()
    bpy.context.view_layer.update()  # a depsgraph update runs the handler
    assert obj.analytic_surface.minor_radius == pytest.approx(0.4)
    assert animation.stats.regenerations == 0
    assert_preview_is(addon_module, obj, 0.4)
    bpy.context.scene.frame_set(11)
    assert_preview_is(addon_module, obj, fcurve(obj, "analytic_surface.minor_radius").evaluate(11))


def test_writes_during_an_unlocked_render_in_a_window_are_refused(
    clean_scene, addon_module, animation, monkeypatch, capsys
):
    bpy = clean_scene
    scene = bpy.context.scene
    scene.render.use_lock_interface = False
    assert not animation.writes_allowed(scene, background=False, rendering=True)
    assert animation.writes_allowed(scene, background=False, rendering=False)
    assert animation.writes_allowed(scene, background=True, rendering=True)
    scene.render.use_lock_interface = True
    assert animation.writes_allowed(scene, background=False, rendering=True)

    obj = add_torus(bpy)
    key_minor_radius(bpy, obj)
    before = vertex_positions(obj.data)
    animation.stats.reset()
    monkeypatch.setattr(animation, "writes_allowed", lambda scene: False)
    scene.frame_set(11)
    scene.frame_set(12)
    assert animation.stats.refused_while_rendering == 2 and animation.stats.regenerations == 0
    assert capsys.readouterr().out.count("Lock Interface") == 1
    assert np.array_equal(vertex_positions(obj.data), before)
    monkeypatch.undo()
    scene.frame_set(11)
    assert animation.stats.regenerations == 1
    assert_preview_is(addon_module, obj, fcurve(obj, "analytic_surface.minor_radius").evaluate(11))


#: The Torus's sweep and height band at "the whole torus" (issue 13's partial shapes).
WHOLE_CUTS = {"sweep_angle": 2.0 * np.pi, "height_range": (0.0, 1.0)}


def test_the_cache_keeps_within_its_budget_dropping_the_oldest(
    clean_scene, addon_module, animation, monkeypatch
):
    def values(minor):
        # With the Torus's cuts at "whole" (issue 13 added them to its parameters).
        return {"major_radius": MAJOR, "minor_radius": minor, **WHOLE_CUTS}

    one = animation._size_of(animation.cached_build("TORUS", values(0.2), TOLERANCE))
    animation.clear_cache()
    animation.stats.reset()
    monkeypatch.setattr(animation, "CACHE_BYTES", int(2.5 * one))
    for minor in (0.2, 0.21, 0.22):  # the same face count: the same size each
        animation.cached_build("TORUS", values(minor), TOLERANCE)
    assert animation.stats.tessellated == 3 and len(animation._cache) == 2
    assert animation._cache_bytes <= animation.CACHE_BYTES
    animation.cached_build("TORUS", values(0.22), TOLERANCE)  # kept
    animation.cached_build("TORUS", values(0.2), TOLERANCE)  # dropped first: built again
    assert (animation.stats.tessellated, animation.stats.cache_hits) == (4, 1)
    with pytest.raises(ValueError, match="minor_radius"):
        animation.cached_build("TORUS", values(-1.0), TOLERANCE)
    assert animation.stats.tessellated == 4 and len(animation._cache) == 2


def test_definition_keys_compare_equal_for_equal_definitions_nan_included(addon_module, animation):
    """NaN ≠ NaN: a refused NaN definition must still match its key, or it is retried each frame
    (Blender's drivers give 0 for NaN, so a NaN comes only from a stored value)."""
    nan = float("nan")
    key = animation.definition_key(
        "TORUS", {"major_radius": 1.0, "minor_radius": nan, **WHOLE_CUTS}, nan
    )
    assert key == animation.definition_key(
        "TORUS", {"major_radius": 1.0, "minor_radius": nan, **WHOLE_CUTS}, nan
    )
    assert key != animation.definition_key(
        "TORUS", {"major_radius": 1.0, "minor_radius": 0.5, **WHOLE_CUTS}, nan
    )
    vector = animation.definition_key(
        "QUADRIC",
        dict(
            quadric_kind="ELLIPSOID",
            semi_axes=(1.0, nan, 2.0),
            quadric_diagonal=(1.0, 1.0, 1.0),
            quadric_off_diagonal=(0.0, 0.0, 0.0),
            quadric_linear=(0.0, 0.0, 0.0),
            quadric_constant=-1.0,
            clip_box=(1.0, 1.0, 1.0),
        ),
        1e-3,
    )
    assert vector[1][1] == ("semi_axes", (1.0, "nan", 2.0))
