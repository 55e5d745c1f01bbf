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
    return importlib.import_module(addon_module.__name__ + ".addon.operators_pick")


def view(location, target=(0.0, 0.0, 0.0), perspective=True, width=200, height=150,
         lens=50.0, ortho_scale=6.0):
    """A stand-in RegionView3D and region looking from ``location`` at ``target``."""
    from mathutils import Matrix, Vector
    rotation = (Vector(target) - Vector(location)).to_track_quat("-Z", "Y").to_matrix().to_4x4()
    view_matrix = (Matrix.Translation(location) @ rotation).inverted()
    aspect = width / height
    near, far = 0.1, 100.0
    if perspective:
        half = 0.5 * 36.0 / lens * near
        projection = Matrix(((near / half, 0, 0, 0), (0, near * aspect / half, 0, 0),
                             (0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)),
                             (0, 0, -1, 0)))
    else:
        half = ortho_scale / 2
        projection = Matrix(((1 / half, 0, 0, 0), (0, aspect / half, 0, 0),
                             (0, 0, -2 / (far - near), -(far + near) / (far - near)),
                             (0, 0, 0, 1)))
    rv3d = SimpleNamespace(view_matrix=view_matrix, perspective_matrix=projection @ view_matrix,
                           is_perspective=perspective, view_perspective="PERSP" if perspective
                           else "ORTHO")
    return SimpleNamespace(width=width, height=height), rv3d


def event(kind, x=100, y=75, value="NOTHING"):
    return SimpleNamespace(type=kind, value=value, mouse_region_x=x, mouse_region_y=y)


def add_torus(bpy):
    bpy.ops.mesh.analytic_torus_add(major_radius=1.0, minor_radius=0.3, location=(0.2, 0.1, 0),
                                    rotation=(0.4, 0.0, 0.2))
    bpy.context.view_layer.update()
    return bpy.context.active_object


@pytest.mark.parametrize("perspective", [True, False])
def test_hover_reports_the_exact_hit_of_the_view3d_utils_ray(clean_scene, addon_module,
                                                             perspective):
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
    assert session.modal(bpy.context, event("LEFTMOUSE", value="PRESS"), region,
                         rv3d) == {"FINISHED"}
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
    assert session.modal(bpy.context, event("LEFTMOUSE", value="PRESS"), region,
                         rv3d) == {"RUNNING_MODAL"}
    assert session.hit is None and "no analytic surface" in session.text
    assert session.modal(bpy.context, event("RIGHTMOUSE", value="PRESS"), region,
                         rv3d) == {"CANCELLED"}


def test_empty_action_adds_an_empty_at_the_hit(clean_scene, addon_module):
    bpy = clean_scene
    add_torus(bpy)
    pick = _pick_module(addon_module)
    region, rv3d = view((0.5, -6.0, 3.0), target=(1.1, 0.1, 0.0), perspective=False)
    session = pick.PickSession(bpy.context, action="EMPTY")
    assert session.modal(bpy.context, event("LEFTMOUSE", value="PRESS"), region,
                         rv3d) == {"FINISHED"}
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
    source = inspect.getsource(menu.VIEW3D_MT_analytic_surface_add.draw)
    assert "view3d.analytic_pick" in source and "render.analytic_camera" in source
