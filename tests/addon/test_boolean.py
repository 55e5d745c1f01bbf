"""addon/boolean.py: Analytic Boolean objects (exact CSG of analytic objects) in Blender.

The exact answers are the operands' own: a ray along the lens's axis enters the lens where it
enters the far sphere, a ray down a drilled hole meets nothing, and so on; the preview mesh's
deviation is the octree's measured bound, and watertightness is counted edge by edge.
"""

import importlib
import math
from types import SimpleNamespace

import numpy as np
import pytest

from tests.addon.panel_layout import Layout, error_labels

TOLERANCE = 1e-2  # coarse: each build is an octree tessellation of the CSG formula


@pytest.fixture
def boolean(addon_module):
    return importlib.import_module(addon_module.__name__ + ".addon.boolean")


@pytest.fixture
def scene_module(addon_module):
    return importlib.import_module(addon_module.__name__ + ".addon.analytic_scene")


def add_sphere(bpy, location, radius=1.0, name=None):
    bpy.ops.mesh.analytic_sphere_add(radius=radius, location=location)
    obj = bpy.context.object
    if name:
        obj.name = name
    return obj


def add_cylinder(bpy, location, radius=0.3, depth=4.0, caps=True):
    bpy.ops.mesh.analytic_cylinder_add(radius=radius, depth=depth, caps=caps, location=location)
    return bpy.context.object


def select(bpy, objects, active):
    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj in objects)
    bpy.context.view_layer.objects.active = active


def make(bpy, objects, active, operation):
    select(bpy, objects, active)
    result = bpy.ops.object.analytic_boolean_add(operation=operation, tolerance=TOLERANCE)
    assert result == {"FINISHED"}
    return bpy.context.object


def lens(bpy):
    a = add_sphere(bpy, (0.55, 0.0, 0.0), name="Right")
    b = add_sphere(bpy, (-0.55, 0.0, 0.0), name="Left")
    return make(bpy, [a, b], a, "INTERSECT"), a, b


def core_of(bpy):
    """The core shipped in the installed zip."""
    import sys

    return next(
        module for name, module in sys.modules.items() if name.endswith("analytic_surfaces.core")
    )


def first_hit(bpy, scene_module, origin, direction, for_render=False):
    """(name, t) of the first exact hit of the pick's scene, or (None, inf)."""
    scene, _, problems = scene_module.build_scene(bpy.context, for_render)
    assert not problems, problems
    hits = scene.intersect(core_of(bpy).Rays(np.array(origin, float), np.array(direction, float)))
    if not hits.hit[0]:
        return None, math.inf
    return scene.instances[int(hits.instance[0])].name, float(hits.t[0])


def test_lens_is_exact_and_its_preview_within_tolerance(bpy_module, boolean, scene_module):
    bpy = bpy_module
    obj, right, left = lens(bpy)
    props = obj.analytic_boolean
    assert boolean.is_boolean(obj) and props.operation == "INTERSECT" and not props.status
    assert props.base == right and props.operand == left
    # The preview: measured within the tolerance of the solid's size, every edge on two faces.
    allowed = props[boolean.preview.ALLOWED_DEVIATION_KEY]
    # Size: half the largest side of the core's box of the lens, the operands' common box (the
    # spheres' boxes meet in x ∈ [−0.45, 0.45], y, z ∈ [−1, 1]).
    assert allowed == pytest.approx(TOLERANCE * 1.0, rel=1e-6)
    assert 0 < props.max_deviation <= allowed
    assert props[boolean.OPEN_EDGES_KEY] == 0 and props.face_count == len(obj.data.polygons) > 0
    vertices = np.array([v.co[:] for v in obj.data.vertices]) + np.array(obj.location)
    assert np.all(np.linalg.norm(vertices - (0.55, 0, 0), axis=1) <= 1.0 + 2 * allowed)
    assert np.all(np.linalg.norm(vertices - (-0.55, 0, 0), axis=1) <= 1.0 + 2 * allowed)
    # Operands: hidden from renders, drawn as wire, parented (their world place kept).
    for operand, x in ((right, 0.55), (left, -0.55)):
        assert operand.hide_render and operand.display_type == "WIRE" and operand.parent == obj
        assert operand.matrix_world.translation.x == pytest.approx(x, abs=1e-6)
    # Exact: from +X the lens is entered on the left sphere's surface, at x = −0.55 + 1.
    name, t = first_hit(bpy, scene_module, (5.0, 0.0, 0.0), (-1.0, 0.0, 0.0))
    x_left = left.matrix_world.translation.x  # −0.55 as stored (float32)
    assert name == obj.name and t == pytest.approx(5.0 - (x_left + 1.0), abs=1e-12)
    # Beside the lens (inside one sphere only) nothing is hit: the operands are not in the pick.
    name, _ = first_hit(bpy, scene_module, (1.2, 0.0, 5.0), (0.0, 0.0, -1.0))
    assert name is None


def test_difference_drills_a_hole_and_the_render_scene_holds_the_boolean(
    bpy_module, addon_module, boolean, scene_module
):
    bpy = bpy_module
    ball = add_sphere(bpy, (0.0, 0.0, 0.0), name="Ball")
    drill = add_cylinder(bpy, (0.0, 0.0, 0.0))
    obj = make(bpy, [ball, drill], ball, "DIFFERENCE")
    assert not obj.analytic_boolean.status
    assert obj.analytic_boolean[boolean.OPEN_EDGES_KEY] == 0
    assert first_hit(bpy, scene_module, (0.0, 0.0, 5.0), (0.0, 0.0, -1.0))[0] is None
    name, t = first_hit(bpy, scene_module, (0.5, 0.0, 5.0), (0.0, 0.0, -1.0))
    assert name == obj.name and t == pytest.approx(5.0 - math.sqrt(0.75), abs=1e-12)
    # Inside the hole's wall: the cylinder's surface, its normal facing into the hole.
    scene, _, _ = scene_module.build_scene(bpy.context, False)
    hits = scene.intersect(core_of(bpy).Rays(np.array([0.0, 0.0, 0.5]), np.array([1.0, 0.0, 0.0])))
    assert hits.t[0] == pytest.approx(drill.analytic_surface.radius, abs=1e-12)  # float32 0.3
    assert np.allclose(hits.normal[0], (-1.0, 0.0, 0.0), atol=1e-12)
    # The render engine's scene: the Boolean, not its operands (hidden from renders).
    engine = importlib.import_module(addon_module.__name__ + ".addon.engine")
    depsgraph = bpy.context.evaluated_depsgraph_get()
    _, objects, problems = engine.build_scene(depsgraph)
    assert not problems and [o.name for o in objects] == [obj.name]


def test_an_operand_edit_and_move_update_the_result(bpy_module, boolean):
    bpy = bpy_module
    obj, right, left = lens(bpy)
    before = obj.analytic_boolean.get(boolean.BUILT_KEY)
    vertices_before = len(obj.data.vertices)
    right.analytic_surface.radius = 1.2  # an edit of an operand's definition
    bpy.context.view_layer.update()  # the depsgraph handler follows it
    assert obj.analytic_boolean.get(boolean.BUILT_KEY) != before
    assert not boolean.stale(obj, bpy.context.evaluated_depsgraph_get())
    far = max(v.co.x for v in obj.data.vertices) + obj.location.x
    assert far == pytest.approx(-0.55 + 1.0, abs=2e-2)  # still bounded by the left sphere
    near = min(v.co.x for v in obj.data.vertices) + obj.location.x
    assert near == pytest.approx(0.55 - 1.2, abs=2e-2)  # the larger right sphere reaches further
    assert len(obj.data.vertices) != vertices_before
    # Moving the Boolean moves its parented operands with it: the local preview is unchanged.
    key = obj.analytic_boolean.get(boolean.BUILT_KEY)
    local = np.array([v.co[:] for v in obj.data.vertices])
    obj.location.z += 2.0
    bpy.context.view_layer.update()
    assert right.matrix_world.translation.z == pytest.approx(2.0)
    assert np.array_equal(local, np.array([v.co[:] for v in obj.data.vertices]))
    assert obj.analytic_boolean.get(boolean.BUILT_KEY) == key  # nothing to rebuild
    # Moving one operand changes the solid.
    left.location.x -= 0.3
    bpy.context.view_layer.update()
    far = max(v.co.x for v in obj.data.vertices) + obj.location.x
    assert far == pytest.approx(-0.55 - 0.3 + 1.0, abs=2e-2)


def test_booleans_nest_and_cycles_are_refused(bpy_module, boolean, scene_module):
    bpy = bpy_module
    inner, right, left = lens(bpy)
    drill = add_cylinder(bpy, (0.0, 0.0, 0.0), radius=0.1)
    outer = make(bpy, [inner, drill], inner, "DIFFERENCE")
    assert not outer.analytic_boolean.status
    assert inner.hide_render and inner.display_type == "WIRE"
    assert first_hit(bpy, scene_module, (0.0, 0.0, 5.0), (0.0, 0.0, -1.0))[0] is None
    name, t = first_hit(bpy, scene_module, (0.2, 0.0, 5.0), (0.0, 0.0, -1.0))
    assert name == outer.name
    # The lens's top at x = 0.2 is the left sphere's (the farther centre): z = √(1 − 0.75²).
    x_left = left.matrix_world.translation.x
    assert t == pytest.approx(5.0 - math.sqrt(1.0 - (0.2 - x_left) ** 2), abs=1e-12)
    # The pointer fields do not offer a cycle; a cycle set from Python is refused by name.
    props = inner.analytic_boolean
    assert not boolean._operand_poll(props, outer) and not boolean._operand_poll(props, inner)
    assert boolean._operand_poll(props, drill)
    mesh_before = [v.co[:] for v in inner.data.vertices]
    props.operand = outer
    assert "cannot contain itself" in props.status and outer.name in props.status
    assert [v.co[:] for v in inner.data.vertices] == mesh_before  # the old mesh stays
    bpy.context.view_layer.update()  # handlers do not loop


def test_open_surfaces_and_plain_meshes_are_refused_and_nothing_is_left(bpy_module):
    bpy = bpy_module
    ball = add_sphere(bpy, (0.0, 0.0, 0.0))
    bpy.ops.mesh.analytic_plane_add(size=3.0)
    plane = bpy.context.object
    tube = add_cylinder(bpy, (0.0, 0.0, 0.0), caps=False)
    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.object
    counts = (len(bpy.data.objects), len(bpy.data.meshes), len(bpy.data.collections))
    for other, words in ((plane, "closed"), (tube, "closed"), (cube, "not analytic")):
        select(bpy, [ball, other], ball)
        with pytest.raises(RuntimeError, match=words):
            bpy.ops.object.analytic_boolean_add()
        assert (len(bpy.data.objects), len(bpy.data.meshes), len(bpy.data.collections)) == counts
        assert not ball.hide_render and ball.display_type != "WIRE" and ball.parent is None
    select(bpy, [ball], ball)
    with pytest.raises(RuntimeError, match="select the analytic objects"):
        bpy.ops.object.analytic_boolean_add()


def test_a_collection_operand_and_the_normal_check(bpy_module, addon_module, boolean):
    bpy = bpy_module
    ball = add_sphere(bpy, (0.0, 0.0, 0.0), name="Ball")
    bites = [add_sphere(bpy, (x, 0.0, 0.0), radius=0.4) for x in (-1.0, 1.0)]
    obj = make(bpy, [ball] + bites, ball, "DIFFERENCE")
    props = obj.analytic_boolean
    assert props.operand_type == "COLLECTION" and set(props.collection.objects) == set(bites)
    assert not props.status and props[boolean.OPEN_EDGES_KEY] == 0
    check = importlib.import_module(addon_module.__name__ + ".addon.normal_check")
    result = check.check_object(
        obj, bpy.context.evaluated_depsgraph_get(), bpy.context.scene, samples=100
    )
    assert not result.error and not result.mismatch, result.lines()
    assert result.methods["mesh"].count > 50


def test_saved_and_reloaded_booleans_are_up_to_date(bpy_module, boolean, tmp_path):
    bpy = bpy_module
    obj, _, _ = lens(bpy)
    name, faces = obj.name, obj.analytic_boolean.face_count
    path = str(tmp_path / "lens.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    obj = bpy.data.objects[name]
    assert boolean.is_boolean(obj) and obj.analytic_boolean.base.name == "Right"
    assert not boolean.stale(obj, bpy.context.evaluated_depsgraph_get())
    assert obj.analytic_boolean.face_count == faces == len(obj.data.polygons)


def test_convert_to_mesh_removes_the_boolean(bpy_module, boolean):
    bpy = bpy_module
    obj, _, _ = lens(bpy)
    select(bpy, [obj], obj)
    assert bpy.ops.object.analytic_convert_to_mesh() == {"FINISHED"}
    assert not boolean.is_boolean(obj) and len(obj.data.polygons) > 0
    assert boolean.preview.FACE_COUNT_KEY not in obj.analytic_boolean


def test_f12_with_the_analytic_engine_renders_the_hole(bpy_module, addon_module, monkeypatch):
    """A drilled ball seen from above through Blender's own render call: the hole's pixels are
    empty, the ring's depths are the sphere's exact ones, and the operands are not rendered."""
    bpy = bpy_module
    engine = importlib.import_module(addon_module.__name__ + ".addon.engine")
    ball = add_sphere(bpy, (0.0, 0.0, 0.0), name="Ball")
    drill = add_cylinder(bpy, (0.0, 0.0, 0.0), radius=0.3)
    make(bpy, [ball, drill], ball, "DIFFERENCE")
    scene = bpy.context.scene
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    camera.location = (0.0, 0.0, 6.0)  # looking down −Z, the drill's axis
    camera.data.type, camera.data.ortho_scale = "ORTHO", 2.5
    scene.camera = camera
    scene.render.engine = "ANALYTIC"
    scene.render.resolution_x = scene.render.resolution_y = 33
    scene.render.resolution_percentage = 100
    view_layer = bpy.context.view_layer
    view_layer.use_pass_combined, view_layer.use_pass_z = False, True
    bands = []
    fill = engine.AnalyticRenderEngine._fill_band

    def fill_and_read(self, result, rect, *args):
        fill(self, result, rect, *args)
        x, y, w, h = rect
        depth = next(p for p in result.layers[0].passes if p.name == "Depth")
        bands.append((x, y, np.array(depth.rect, dtype=np.float32).reshape(h, w)))

    monkeypatch.setattr(engine.AnalyticRenderEngine, "_fill_band", fill_and_read)
    bpy.ops.render.render()
    depth = np.full((33, 33), np.nan, np.float32)
    for x, y, values in bands:
        depth[y : y + values.shape[0], x : x + values.shape[1]] = values
    assert not np.isnan(depth).any()
    pixel = 2.5 / 33  # pixel centres at (i − 16) · pixel
    assert depth[16, 16] == 1e10  # the hole: nothing, not the drill
    for i in (16 + 6, 16 - 6, 16 + 10):  # on the ring, 0.45 .. 0.76 from the axis
        x = (i - 16) * pixel
        assert depth[16, i] == pytest.approx(6.0 - math.sqrt(1.0 - x * x), abs=1e-5)
    assert depth[0, 0] == 1e10  # outside the ball


def draw_boolean_panel(bpy, obj):
    log = []
    bpy.types.OBJECT_PT_analytic_boolean.draw(
        SimpleNamespace(layout=Layout(log)),
        SimpleNamespace(object=obj, region=None, scene=bpy.context.scene),
    )
    return log


def test_the_panel_shows_fields_figures_and_the_reason_of_a_refusal(bpy_module, boolean):
    bpy = bpy_module
    obj, right, left = lens(bpy)
    assert bpy.types.OBJECT_PT_analytic_boolean.poll(SimpleNamespace(object=obj))
    assert not bpy.types.OBJECT_PT_analytic_boolean.poll(SimpleNamespace(object=right))
    log = draw_boolean_panel(bpy, obj)
    fields = [entry[1] for entry in log if entry[0] == "prop"]
    assert fields[:5] == ["operation", "operand_type", "base", "operand", "tolerance"]
    labels = [entry[1] for entry in log if entry[0] == "label"]
    assert any(text.startswith("Deviation") and "within" in text for text in labels), labels
    assert "Watertight (every edge on two faces)" in labels and not error_labels(log)
    obj.analytic_boolean.operand_type = "COLLECTION"  # no collection chosen: refused
    log = draw_boolean_panel(bpy, obj)
    assert "collection" in [entry[1] for entry in log if entry[0] == "prop"]
    assert any("choose a base" in text.lower() for text in error_labels(log)), log


def test_a_deformed_operand_is_exact_but_not_meshed_and_says_so(bpy_module, boolean, scene_module):
    bpy = bpy_module
    obj, right, left = lens(bpy)
    faces = obj.analytic_boolean.face_count
    twist = right.modifiers.new("Twist", "SIMPLE_DEFORM")
    twist.deform_method, twist.angle = "TWIST", 0.5
    bpy.context.view_layer.update()
    status = obj.analytic_boolean.status
    assert "has no formula" in status and obj.name in status, status
    assert obj.analytic_boolean.face_count == faces == len(obj.data.polygons)  # mesh kept
    # The exact solid still answers (a twist about Z keeps the spheres' Z axis line).
    name, _ = first_hit(bpy, scene_module, (0.0, 0.0, 5.0), (0.0, 0.0, -1.0))
    assert name == obj.name


def test_a_keyframed_operand_moves_the_result_on_frame_change(bpy_module, boolean):
    bpy = bpy_module
    obj, right, left = lens(bpy)
    scene = bpy.context.scene
    props = right.analytic_surface
    props.radius = 1.0
    props.keyframe_insert("radius", frame=1)
    props.radius = 1.3
    props.keyframe_insert("radius", frame=11)
    scene.frame_set(1)
    near_1 = min(v.co.x for v in obj.data.vertices) + obj.location.x
    scene.frame_set(11)
    near_11 = min(v.co.x for v in obj.data.vertices) + obj.location.x
    x_right = right.matrix_world.translation.x
    assert near_1 == pytest.approx(x_right - 1.0, abs=2e-2)
    assert near_11 == pytest.approx(x_right - 1.3, abs=2e-2)
    assert not obj.analytic_boolean.status


def test_a_file_with_a_cycle_and_a_non_analytic_operand_opens_and_says_why(
    bpy_module, boolean, tmp_path
):
    """Fields set behind the pointers' polls (a script, a damaged file): nothing raises on save,
    load, depsgraph updates or panel drawing; each Boolean names what is wrong."""
    bpy = bpy_module
    first, right, left = lens(bpy)
    second = make(bpy, [first, add_cylinder(bpy, (0.0, 0.0, 0.0), radius=0.1)], first, "DIFFERENCE")
    empty = bpy.data.objects.new("Empty", None)
    bpy.context.collection.objects.link(empty)
    first.analytic_boolean.operand = second  # first → second → first
    names = first.name, second.name
    path = str(tmp_path / "hostile.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.open_mainfile(filepath=path)
    first, second = (bpy.data.objects[name] for name in names)
    bpy.context.view_layer.update()
    for obj in (first, second):
        assert "cannot contain itself" in obj.analytic_boolean.status, obj.analytic_boolean.status
        draw_boolean_panel(bpy, obj)
    first.analytic_boolean.operand = bpy.data.objects["Empty"]
    assert "'Empty' is not an analytic object" in first.analytic_boolean.status
    bpy.context.view_layer.update()
    assert "'Empty' is not an analytic object" in first.analytic_boolean.status
