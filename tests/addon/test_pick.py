"""view3d.analytic_pick: its modal logic driven by stand-in events, regions and views.

The headless module never calls ``modal``; PickSession holds the operator's event handling, so it
is exercised here with plain stand-ins (what ``view3d_utils`` reads: region width/height, the
view's matrices) against the real scene. The GUI test (tests/gui) clicks in a real window.
"""

import importlib
from types import SimpleNamespace

import numpy as np
import pytest


def _pick_module(addon_module):
    return importlib.import_module(addon_module.__name__ + ".addon.operators.pick")


def view(
    location,
    target=(0.0, 0.0, 0.0),
    perspective=True,
    width=200,
    height=150,
    lens=50.0,
    ortho_scale=6.0,
):
    """A stand-in RegionView3D and region looking from ``location`` at ``target``."""
    from mathutils import Matrix, Vector

    rotation = (Vector(target) - Vector(location)).to_track_quat("-Z", "Y").to_matrix().to_4x4()
    view_matrix = (Matrix.Translation(location) @ rotation).inverted()
    aspect = width / height
    near, far = 0.1, 100.0
    if perspective:
        half = 0.5 * 36.0 / lens * near
        projection = Matrix(
            (
                (near / half, 0, 0, 0),
                (0, near * aspect / half, 0, 0),
                (0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)),
                (0, 0, -1, 0),
            )
        )
    else:
        half = ortho_scale / 2
        projection = Matrix(
            (
                (1 / half, 0, 0, 0),
                (0, aspect / half, 0, 0),
                (0, 0, -2 / (far - near), -(far + near) / (far - near)),
                (0, 0, 0, 1),
            )
        )
    rv3d = SimpleNamespace(
        view_matrix=view_matrix,
        perspective_matrix=projection @ view_matrix,
        is_perspective=perspective,
        view_perspective="PERSP" if perspective else "ORTHO",
    )
    return SimpleNamespace(width=width, height=height), rv3d


def event(kind, x=100, y=75, value="NOTHING"):
    return SimpleNamespace(type=kind, value=value, mouse_region_x=x, mouse_region_y=y)


def add_torus(bpy):
    bpy.ops.mesh.analytic_torus_add(
        major_radius=1.0, minor_radius=0.3, location=(0.2, 0.1, 0), rotation=(0.4, 0.0, 0.2)
    )
    bpy.context.view_layer.update()
    return bpy.context.active_object


@pytest.mark.parametrize("perspective", [True, False])
def test_hover_reports_the_exact_hit_of_the_view3d_utils_ray(
    clean_scene, addon_module, perspective
):
    bpy = clean_scene
    from bpy_extras import view3d_utils

    torus = add_torus(bpy)
    pick = _pick_module(addon_module)
    region, rv3d = view((0.5, -6.0, 3.0), target=(1.1, 0.1, 0.0), perspective=perspective)
    session = pick.PickSession(bpy.context)
    assert session.modal(bpy.context, event("MOUSEMOVE"), region, rv3d) == {"RUNNING_MODAL"}
    hit = session.hit
    assert hit is not None and hit.name == torus.name
    origin = np.array(view3d_utils.region_2d_to_origin_3d(region, rv3d, (100, 75)))
    direction = np.array(view3d_utils.region_2d_to_vector_3d(region, rv3d, (100, 75)))
    core = addon_module.core
    surface = core.Instance(core.Torus(1.0, 0.3), np.array(torus.matrix_world))
    expected = surface.intersect(core.Rays(origin, direction))
    assert np.allclose(hit.point, expected.point[0], atol=1e-12)
    assert np.allclose(hit.normal, expected.normal[0], atol=1e-12)
    # The preview mesh is within the tessellation tolerance of the exact surface.
    assert isinstance(hit.blender_gap, float) and hit.blender_gap < 1e-2
    assert torus.name in session.text and "gap to mesh ray cast" in session.text


def test_click_places_the_cursor_aligned_and_escape_cancels(clean_scene, addon_module):
    bpy = clean_scene
    add_torus(bpy)
    pick = _pick_module(addon_module)
    region, rv3d = view((0.5, -6.0, 3.0), target=(1.1, 0.1, 0.0))
    cursor = bpy.context.scene.cursor
    start = tuple(cursor.location)
    session = pick.PickSession(bpy.context)
    assert session.modal(bpy.context, event("ESC", value="PRESS"), region, rv3d) == {"CANCELLED"}
    assert tuple(cursor.location) == start
    session = pick.PickSession(bpy.context, align_to_normal=True)
    assert session.modal(bpy.context, event("WHEELUPMOUSE"), region, rv3d) == {"PASS_THROUGH"}
    assert session.modal(bpy.context, event("LEFTMOUSE", value="PRESS"), region, rv3d) == {
        "FINISHED"
    }
    assert np.allclose(cursor.location, session.hit.point, atol=1e-6)
    z_axis = np.array(cursor.matrix.to_3x3().col[2])
    assert np.allclose(z_axis, session.hit.normal, atol=1e-6)
    last = bpy.context.window_manager[pick.LAST_PICK_KEY]
    assert last["target"] == "3D cursor"


def test_click_on_nothing_keeps_running_right_click_cancels(clean_scene, addon_module):
    bpy = clean_scene
    add_torus(bpy)
    pick = _pick_module(addon_module)
    region, rv3d = view((0.0, -6.0, 0.0), target=(0.0, 0.0, 40.0))  # looking above it
    session = pick.PickSession(bpy.context)
    assert session.modal(bpy.context, event("LEFTMOUSE", value="PRESS"), region, rv3d) == {
        "RUNNING_MODAL"
    }
    assert session.hit is None and "no analytic surface" in session.text
    assert session.modal(bpy.context, event("RIGHTMOUSE", value="PRESS"), region, rv3d) == {
        "CANCELLED"
    }


def test_empty_action_adds_an_empty_at_the_hit(clean_scene, addon_module):
    bpy = clean_scene
    add_torus(bpy)
    pick = _pick_module(addon_module)
    region, rv3d = view((0.5, -6.0, 3.0), target=(1.1, 0.1, 0.0), perspective=False)
    session = pick.PickSession(bpy.context, action="EMPTY")
    assert session.modal(bpy.context, event("LEFTMOUSE", value="PRESS"), region, rv3d) == {
        "FINISHED"
    }
    empties = [obj for obj in bpy.context.scene.objects if obj.type == "EMPTY"]
    assert len(empties) == 1 and np.allclose(empties[0].location, session.hit.point, atol=1e-6)


def test_hidden_objects_are_not_picked(clean_scene, addon_module):
    bpy = clean_scene
    torus = add_torus(bpy)
    torus.hide_set(True)
    pick = _pick_module(addon_module)
    region, rv3d = view((0.5, -6.0, 3.0), target=(1.1, 0.1, 0.0))
    session = pick.PickSession(bpy.context)
    session.modal(bpy.context, event("MOUSEMOVE"), region, rv3d)
    assert session.hit is None


def test_pick_operator_needs_a_viewport_and_is_in_the_menu(clean_scene, addon_module):
    bpy = clean_scene
    assert not bpy.ops.view3d.analytic_pick.poll()  # no area in background mode
    menu = importlib.import_module(addon_module.__name__ + ".addon.menu")
    import inspect

    # Issue 10: in Object › Snap (it places the 3D cursor), no longer in Add.
    assert "view3d.analytic_pick" in inspect.getsource(menu.draw_snap_menu_entry)
    assert "view3d.analytic_pick" not in inspect.getsource(menu.VIEW3D_MT_analytic_surface_add)


def camera_view(bpy, camera, width, height):
    """A stand-in region and RegionView3D in camera view (Numpad 0) framing ``camera`` exactly.

    The region is the camera frame (what the render sees): the view matrix is the camera's
    inverse world matrix and the perspective matrix Blender's own camera projection for that
    size, ``Object.calc_matrix_camera``.
    """
    depsgraph = bpy.context.evaluated_depsgraph_get()
    view_matrix = camera.matrix_world.inverted()
    projection = camera.calc_matrix_camera(depsgraph, x=width, y=height)
    rv3d = SimpleNamespace(
        view_matrix=view_matrix,
        perspective_matrix=projection @ view_matrix,
        is_perspective=camera.data.type == "PERSP",
        view_perspective="CAMERA",
    )
    return SimpleNamespace(width=width, height=height), rv3d


@pytest.mark.parametrize("kind", ["PERSP", "ORTHO"])
def test_camera_view_ray_is_the_render_cameras_pixel_ray_and_hits_exactly(
    clean_scene, addon_module, kind
):
    bpy = clean_scene
    from bpy_extras import view3d_utils
    from mathutils import Vector

    torus = add_torus(bpy)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 40, 30
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    camera.data.type, camera.data.ortho_scale = kind, 5.0
    camera.data.shift_x = 0.05
    # view3d_utils starts camera-view orthographic rays at the middle of the clip range (NDC
    # depth 0), not at the camera: keep that in front of the torus.
    camera.data.clip_start, camera.data.clip_end = 0.1, 10.0
    camera.location = (0.5, -6.0, 3.0)
    camera.rotation_euler = (
        (Vector((0.2, 0.1, 0.0)) - camera.location).to_track_quat("-Z", "Y").to_euler()
    )
    scene.camera = camera
    bpy.context.view_layer.update()

    scene_module = importlib.import_module(addon_module.__name__ + ".addon.analytic_scene")
    model = scene_module.camera_model(scene, camera, bpy.context.evaluated_depsgraph_get())
    region, rv3d = camera_view(bpy, camera, 80, 60)  # twice the render: pixel centres are ints
    pick = _pick_module(addon_module)
    core = addon_module.core
    engine = importlib.import_module(addon_module.__name__ + ".addon.engine")
    plan = engine.prepare(bpy.context.evaluated_depsgraph_get(), passes=["index", "depth"]).plan
    passes = addon_module.core.render.render(plan).passes
    rows, columns = np.nonzero(passes["index"] >= 0)
    assert rows.size > 20
    pixels = [(rows[i], columns[i]) for i in np.linspace(0, rows.size - 1, 5).astype(int)]
    pixels.append((0, 0))  # a corner: nothing there
    assert passes["index"][0, 0] == -1
    camera_from_world = np.array(camera.matrix_world.inverted())
    checked = 0
    for row, column in pixels:
        coord = (2 * column + 1, 2 * (30 - 1 - row) + 1)  # region y runs up from the bottom
        origin, direction = pick.view_ray(region, rv3d, coord)
        assert np.array_equal(
            origin, np.array(view3d_utils.region_2d_to_origin_3d(region, rv3d, coord))
        )
        assert np.array_equal(
            direction, np.array(view3d_utils.region_2d_to_vector_3d(region, rv3d, coord))
        )
        # The same line as the render camera's ray through that pixel's centre (to float32:
        # view3d_utils inverts mathutils' single-precision perspective matrix).
        rays = model.rays(np.array([row]))
        render_origin, render_direction = rays.origins[column], rays.directions[column]
        render_direction = render_direction / np.linalg.norm(render_direction)
        assert np.abs(direction / np.linalg.norm(direction) - render_direction).max() < 1e-5
        offset = origin - render_origin
        assert np.linalg.norm(offset - (offset @ render_direction) * render_direction) < 1e-5
        # The pick's hit is the core's exact hit of that ray.
        session = pick.PickSession(bpy.context)
        session.modal(bpy.context, event("MOUSEMOVE", *coord), region, rv3d)
        expected = core.Instance(core.Torus(1.0, 0.3), np.array(torus.matrix_world)).intersect(
            core.Rays(origin, direction)
        )
        if not expected.hit[0]:
            assert session.hit is None
            continue
        checked += 1
        assert session.hit is not None and session.hit.name == torus.name
        assert np.allclose(session.hit.point, expected.point[0], atol=1e-12)
        assert np.allclose(session.hit.normal, expected.normal[0], atol=1e-12)
        # And the render's depth pass holds that hit's camera-space depth, up to the float32
        # direction above (≤ 1e-5), lengthened where the ray grazes the torus.
        depth = -(camera_from_world[:3, :3] @ session.hit.point + camera_from_world[:3, 3])[2]
        assert abs(depth - passes["depth"][row, column]) < 1e-3
    assert checked == 5


# -- Issue 10 -----------------------------------------------------------------------------------


def test_an_ordinary_mesh_in_front_hides_the_surface(clean_scene, addon_module):
    """The pick went through ordinary meshes in front; Scene.ray_cast (and the screen) do not."""
    bpy = clean_scene
    torus = add_torus(bpy)
    pick = _pick_module(addon_module)
    region, rv3d = view((0.5, -6.0, 3.0), target=(1.1, 0.1, 0.0))
    session = pick.PickSession(bpy.context)
    assert session.hover(bpy.context, region, rv3d, (100, 75)) is not None  # unobstructed
    bpy.ops.mesh.primitive_cube_add(size=0.6, location=(0.8, -3.0, 1.5))
    cube = bpy.context.object
    bpy.context.view_layer.update()
    session = pick.PickSession(bpy.context)
    assert session.hover(bpy.context, region, rv3d, (100, 75)) is None
    assert f"'{cube.name}' (not an analytic surface) is in front of '{torus.name}'" in session.text
    start = tuple(bpy.context.scene.cursor.location)
    assert session.modal(bpy.context, event("LEFTMOUSE", value="PRESS"), region, rv3d) == {
        "RUNNING_MODAL"
    }
    assert tuple(bpy.context.scene.cursor.location) == start


def view3d_override(bpy):
    window = bpy.context.window_manager.windows[0]
    area = next((a for a in window.screen.areas if a.type == "VIEW_3D"), None)
    if area is None:
        pytest.skip("no 3D Viewport in this screen")
    region = next(r for r in area.regions if r.type == "WINDOW")
    return bpy.context.temp_override(window=window, area=area, region=region)


def test_redo_places_the_last_pick_again_with_the_new_options(clean_scene, addon_module):
    """F9 showed an empty panel: the operator had no execute, so it could not be redone."""
    bpy = clean_scene
    add_torus(bpy)
    pick = _pick_module(addon_module)
    region, rv3d = view((0.5, -6.0, 3.0), target=(1.1, 0.1, 0.0))
    session = pick.PickSession(bpy.context)
    session.modal(bpy.context, event("LEFTMOUSE", value="PRESS"), region, rv3d)
    point, normal = session.hit.point, session.hit.normal
    with view3d_override(bpy):
        assert bpy.ops.view3d.analytic_pick(
            "EXEC_DEFAULT", action="EMPTY", align_to_normal=True
        ) == {"FINISHED"}
    (empty,) = [obj for obj in bpy.context.scene.objects if obj.type == "EMPTY"]
    assert np.allclose(empty.location, point, atol=1e-6)
    bpy.context.view_layer.update()
    assert np.allclose(np.array(empty.matrix_world.to_3x3().col[2]), normal, atol=1e-6)


def test_redo_without_a_pick_is_refused_with_a_message(clean_scene, addon_module):
    bpy = clean_scene
    pick = _pick_module(addon_module)
    bpy.context.window_manager.pop(pick.LAST_PICK_KEY, None)
    with view3d_override(bpy), pytest.raises(RuntimeError, match="Nothing picked yet"):
        bpy.ops.view3d.analytic_pick("EXEC_DEFAULT")


def test_hover_marker_is_a_cross_in_the_tangent_plane_and_the_normal(addon_module):
    """Issue 10: no marker in the viewport; the draw handler draws these segments (GPU drawing
    itself needs a window: tests/gui shows it in pick_hover.png)."""
    pick = _pick_module(addon_module)
    point, normal = np.array([0.2, -1.0, 0.5]), np.array([0.0, -0.6, 0.8])
    lines = pick.marker_lines(point, normal, 0.1)
    assert lines.shape == (6, 3)
    arms = lines[1::2] - lines[0::2]
    np.testing.assert_allclose(np.linalg.norm(arms, axis=1), [0.2, 0.2, 0.2], atol=1e-12)
    np.testing.assert_allclose(arms[:2] @ normal, 0.0, atol=1e-12)  # cross: tangent
    np.testing.assert_allclose(arms[0] @ arms[1], 0.0, atol=1e-12)
    np.testing.assert_allclose(arms[2], 0.2 * normal, atol=1e-12)  # then along the normal
    np.testing.assert_allclose(lines[0:4].mean(axis=0), point, atol=1e-12)
