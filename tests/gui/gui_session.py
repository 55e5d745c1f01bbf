"""Runs inside a real Blender 4.3 window (tests/gui/run.sh): real key presses and clicks.

Steps, each from a ``bpy.app.timers`` callback so that Blender's event loop runs between them
(xdotool's events must reach the window):

1. the extension (installed like a user by run.sh) is enabled; the default cube is removed and
   the viewport gets a known view;
2. Shift+A over the viewport, type "analytic torus", Enter: the Add menu's search runs
   ``mesh.analytic_torus_add`` (a real menu, real keys);
3. F3 (menu search), type "pick on analytic", Enter: the pick operator starts (modal) from its
   menu, Object › Snap (issue 10: it left the Add menu);
4. the pointer moves to the pixel where a known point of the torus projects and clicks: the
   operator places the 3D cursor at its exact hit;
5. the reported hit is compared with the core's hit of the ray through that pixel
   (``view3d_utils`` on this window's region and view), exactly;
6. Tab over the viewport with the torus active: Edit Mode is refused (issue 10): the add-on's
   timer returns it to Object Mode within a second and leaves its note;
7. F3, type "analytic camera render", Enter: the camera render (now in the Render menu) runs
   modally (a tile per timer tick) until it stores its report; its shaded image is shown in an
   Image Editor, and the screen is captured with ImageMagick's ``import -window root``.

Writes /ci/out/result.json ({"passed": ..., "checks": ...}), screenshots and a log; any failure
prints the traceback and exits with status 2 so the test fails loudly instead of hanging.
"""

import json
import os
import subprocess
import sys
import time
import traceback

import bpy

OUT = "/ci/out"
MODULE = "bl_ext.user_default.analytic_surfaces"
LOG = open(os.path.join(OUT, "gui.log"), "w")
checks = {}
state = {}


def say(message):
    line = f"[gui] {message}"
    print(line, flush=True)
    LOG.write(line + "\n")
    LOG.flush()


def fail(message):
    say("FAILED: " + message)
    _write_result(False, message)
    shot("failure.png")
    os._exit(2)


def _write_result(passed, message=""):
    with open(os.path.join(OUT, "result.json"), "w") as handle:
        json.dump({"passed": passed, "message": message, "checks": checks,
                   "blender": bpy.app.version_string}, handle, indent=1, default=str)


def xdotool(*args):
    subprocess.run(["xdotool", *args], check=True, timeout=20)


def shot(name):
    subprocess.run(["import", "-window", "root", os.path.join(OUT, name)], timeout=30)


def viewport():
    window = bpy.context.window_manager.windows[0]
    area = max((a for a in window.screen.areas if a.type == "VIEW_3D"),
               key=lambda a: a.width * a.height)
    region = next(r for r in area.regions if r.type == "WINDOW")
    return window, area, region, area.spaces.active.region_3d


def screen_xy(window, region, x, y):
    """X11 screen coordinates of region pixel (x, y) (Blender counts y from the bottom)."""
    return window.x + region.x + x, window.height - 1 - (region.y + y) - window.y


def analytic_objects():
    return [o for o in bpy.context.scene.objects
            if o.type == "MESH" and o.analytic_surface.is_analytic]


# --------------------------------------------------------------------------------- steps
def step_setup():
    bpy.context.preferences.view.show_splash = False
    checks["extension_enabled"] = MODULE in bpy.context.preferences.addons
    if not checks["extension_enabled"]:
        fail(f"{MODULE} is not enabled after `extension install-file`")
    for obj in list(bpy.context.scene.objects):
        if obj.type == "MESH":
            bpy.data.objects.remove(obj)
    window, area, region, rv3d = viewport()
    from mathutils import Euler, Vector
    rv3d.view_perspective = "PERSP"
    rv3d.view_location = Vector((0.0, 0.0, 0.0))
    rv3d.view_rotation = Euler((1.05, 0.0, 0.5)).to_quaternion()
    rv3d.view_distance = 5.0
    bpy.context.scene.render.resolution_percentage = 25
    say(f"window {window.width}x{window.height} at ({window.x},{window.y}); viewport region "
        f"{region.width}x{region.height} at ({region.x},{region.y})")
    cx, cy = screen_xy(window, region, region.width // 2, region.height // 2)
    state["centre"] = (cx, cy)
    xdotool("mousemove", str(cx), str(cy))
    return 1.0


def step_add_menu():
    xdotool("key", "shift+a")
    return 0.8


def step_type_torus():
    xdotool("type", "--delay", "60", "analytic torus")
    return 1.0


def step_enter_torus():
    shot("add_menu_search.png")
    xdotool("key", "Return")
    return 1.5


def step_check_torus():
    objects = analytic_objects()
    checks["torus_added_from_menu"] = [(o.name, o.analytic_surface.family) for o in objects]
    if len(objects) != 1 or objects[0].analytic_surface.family != "TORUS":
        fail(f"expected one analytic torus after the Add menu, found {checks['torus_added_from_menu']}")
    state["torus"] = objects[0].name
    say(f"added {objects[0].name} through Shift+A › search › Enter")
    cx, cy = state["centre"]
    xdotool("mousemove", str(cx), str(cy))
    return 0.5


def step_pick_menu():
    xdotool("key", "F3")  # menu search: finds Object › Snap › Pick on Analytic Surface
    return 0.8


def step_type_pick():
    xdotool("type", "--delay", "60", "pick on analytic")
    return 1.0


def step_enter_pick():
    shot("pick_menu_search.png")
    xdotool("key", "Return")
    return 1.0


def step_move_to_torus():
    window, area, region, rv3d = viewport()
    from bpy_extras import view3d_utils
    from mathutils import Vector
    torus = bpy.data.objects[state["torus"]]
    # The front of the tube's centre circle, nearest the viewer.
    target = torus.matrix_world @ Vector((0.0, -1.0, 0.0))
    x, y = view3d_utils.location_3d_to_region_2d(region, rv3d, target)
    state["pixel"] = (int(round(x)), int(round(y)))
    sx, sy = screen_xy(window, region, *state["pixel"])
    say(f"clicking region pixel {state['pixel']} = screen ({sx}, {sy})")
    xdotool("mousemove", str(sx), str(sy))
    return 0.8


def step_hover_shot():
    shot("pick_hover.png")
    window, area, region, rv3d = viewport()
    xdotool("click", "1")
    return 1.0


def step_check_pick():
    window, area, region, rv3d = viewport()
    wm = bpy.context.window_manager
    pick = importlib_module("addon.operators_pick")
    last = wm.get(pick.LAST_PICK_KEY)
    if last is None:
        fail("the click did not place anything (no pick recorded)")
    last = {key: (list(value) if hasattr(value, "__len__") and not isinstance(value, str)
                  else value) for key, value in last.items()}
    checks["reported_pick"] = last
    core = importlib_module("core")
    from bpy_extras import view3d_utils
    import numpy as np
    coord = tuple(last["coord"])
    checks["clicked_pixel"] = list(state["pixel"])
    if coord != tuple(state["pixel"]):
        fail(f"the operator saw pixel {coord}, the pointer was moved to {state['pixel']}")
    origin = np.array(view3d_utils.region_2d_to_origin_3d(region, rv3d, coord))
    direction = np.array(view3d_utils.region_2d_to_vector_3d(region, rv3d, coord))
    torus = bpy.data.objects[state["torus"]]
    props = torus.analytic_surface
    surface = core.Instance(core.Torus(props.major_radius, props.minor_radius),
                            np.array(torus.matrix_world), torus.name)
    hits = core.Scene([surface]).intersect(core.Rays(origin, direction))
    if not hits.hit[0]:
        fail("the core's ray through the clicked pixel misses the torus")
    gap = float(np.linalg.norm(hits.point[0] - np.array(last["point"])))
    cursor_gap = float(np.linalg.norm(np.array(bpy.context.scene.cursor.location)
                                      - hits.point[0]))
    checks["core_hit"] = [float(c) for c in hits.point[0]]
    checks["reported_vs_core_distance"] = gap
    checks["cursor_vs_core_distance"] = cursor_gap
    checks["mesh_ray_cast_gap"] = last.get("blender_gap")
    say(f"pick: reported {last['point']} core {checks['core_hit']} |diff| {gap:.3g}, "
        f"cursor {cursor_gap:.3g}, gap to mesh ray cast {last.get('blender_gap')}")
    if last["object"] != torus.name or gap > 1e-12 or cursor_gap > 1e-6:
        fail("the reported hit is not the core's hit for the clicked pixel's ray")
    return 0.5


def step_tab():
    torus = bpy.data.objects[state["torus"]]
    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj == torus)
    bpy.context.view_layer.objects.active = torus
    cx, cy = state["centre"]
    xdotool("mousemove", str(cx), str(cy))
    xdotool("key", "Tab")  # Edit Mode: refused by the add-on (addon/edit_guard.py)
    return 1.5


def step_check_tab():
    torus = bpy.data.objects[state["torus"]]
    note = torus.analytic_surface.get("_note", "")
    checks["tab_mode_after"] = torus.mode
    checks["tab_note"] = note
    guard = importlib_module("addon.edit_guard")
    checks["tab_timer_pending"] = bpy.app.timers.is_registered(guard.leave_refused_modes)
    shot("tab_refused.png")
    if torus.mode != "OBJECT" or "Edit Mode was left" not in note:
        fail(f"Tab on the analytic torus: mode {torus.mode}, note {note!r}, timer pending "
             f"{checks['tab_timer_pending']}")
    say("Tab refused: back in Object Mode with the note")
    xdotool("key", "Escape")  # close the popup
    return 0.5


def step_render_menu():
    wm = bpy.context.window_manager
    scene_module = importlib_module("addon.analytic_scene")
    if scene_module.REPORT_KEY in wm:
        del wm[scene_module.REPORT_KEY]
    xdotool("key", "F3")  # menu search: finds Render › Analytic Camera Render
    return 0.8


def step_type_render():
    xdotool("type", "--delay", "60", "analytic camera render")
    return 1.0


def step_enter_render():
    shot("render_menu_search.png")
    xdotool("key", "Return")  # invoke: modal, one tile per timer tick, progress in the header
    state["render_started"] = time.time()
    return 0.5


def step_wait_render():
    """Repeat until the modal render has finished (it stores its report), at most 60 s."""
    report = importlib_module("addon.analytic_scene").last_report(bpy.context.window_manager)
    if report is None:
        if time.time() - state["render_started"] > 60:
            fail("the camera render started from the menu did not finish within 60 s")
        state["next"] -= 1  # run this step again
        return 0.5
    state["report"] = report
    return 0.1


def step_render():
    window, area, region, rv3d = viewport()
    report = state["report"]
    checks["render_from_menu_seconds"] = round(time.time() - state["render_started"], 2)
    checks["render_plan"] = report["plan"]
    checks["render_stats"] = report["stats"]
    if report["passes"] != ["shaded"] or report["stats"]["camera_rays"] == 0:
        fail(f"unexpected render report {report}")
    say("render: " + "; ".join(report["plan"]))
    # Show the shaded render where the Properties editor was.
    screen = window.screen
    target = next((a for a in screen.areas if a.type == "PROPERTIES"), None)
    if target is not None:
        target.type = "IMAGE_EDITOR"
        target.spaces.active.image = bpy.data.images["Analytic Shaded"]
        with bpy.context.temp_override(window=window, area=target,
                                       region=next(r for r in target.regions
                                                   if r.type == "WINDOW")):
            bpy.ops.image.view_all(fit_view=True)
    area.header_text_set(
        f"Analytic pick: {state['torus']} at ({', '.join(f'{c:.4f}' for c in checks['core_hit'])})"
        f" = core hit of pixel {state['pixel']} (|diff| {checks['reported_vs_core_distance']:.1e})")
    return 2.0


def step_screenshot():
    shot("screenshot.png")
    checks["screenshot"] = os.path.join(OUT, "screenshot.png")
    _write_result(True)
    say("PASSED")
    return 0.2


def step_quit():
    bpy.ops.wm.quit_blender()
    return None


def importlib_module(name):
    import importlib
    return importlib.import_module(f"{MODULE}.{name}")


STEPS = [step_setup, step_add_menu, step_type_torus, step_enter_torus, step_check_torus,
         step_pick_menu, step_type_pick, step_enter_pick, step_move_to_torus, step_hover_shot,
         step_check_pick, step_tab, step_check_tab, step_render_menu, step_type_render, step_enter_render,
         step_wait_render, step_render, step_screenshot, step_quit]


def run_next():
    try:
        step = STEPS[state.setdefault("next", 0)]
        state["next"] += 1
        say(f"step {step.__name__}")
        delay = step()
        return delay
    except SystemExit:
        raise
    except Exception:
        traceback.print_exc()
        LOG.write(traceback.format_exc())
        fail("exception in a step (traceback above)")


def watchdog():
    fail(f"timed out in step {STEPS[state.get('next', 1) - 1].__name__}")


bpy.context.preferences.view.show_splash = False
bpy.app.timers.register(run_next, first_interval=3.0)
bpy.app.timers.register(watchdog, first_interval=150.0)
