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
6. pick's F9 panel (issue 10): F9 over the viewport pops up the last operation's properties
   (screenshot); the pick is the last registered operator, with *Action* and *Align to Normal*.
   In the viewport's redo panel (Adjust Last Operation, the HUD region), a click on *Align to
   Normal* and a Ctrl+Wheel on *Action* each re-run the pick (undo, then ``execute``): the cursor
   turns Z along the hit's normal; then the pick is re-run as Add Empty: one Empty at the hit,
   Z along the normal, and still one pick in the operator list (the cursor stays where the
   first re-run put it: the redo's undo does not move the 3D cursor, as observed in 4.3.2).
   The popup itself is only looked at (pick_f9.png): Python cannot read a popup's contents;
7. Tab over the viewport with the torus active: Edit Mode is refused (issue 10): the add-on's
   timer returns it to Object Mode within a second and leaves its note;
8. Alt+D over the viewport, Return: a linked duplicate that shares the mesh and the definition
   (issue 10). Its *Minor Radius* is typed into the Object properties panel (Return over the
   field, Ctrl+A, the value, Return): the original's definition follows, and the one shared mesh
   is exactly the tessellation of the new definition;
9. Shift+A "analytic sphere" (radius 1), then Ctrl+Wheel over the panel's *Family* steps it
   (wrapping past the formula families) to the Klein Bottle (issue 10), for which radius 1 is
   invalid: the Klein bottle's default radius
   is used, with a note and no error, and the mesh is rebuilt as that definition's tessellation;
10. keyframes (issue 11), on the torus alone: I over *Minor Radius* (found by the Copy Data Path
   walk) at frame 1 keys 0.35 (an F-curve ``analytic_surface.minor_radius`` in the object's
   action); at frame 3 (``scene.frame_set``) 0.6 is typed into the field and I keys it; frames
   1, 2, 3 then evaluate 0.35 < 0.475 < 0.6 and each preview mesh is exactly that frame's
   tessellation, frame 1's differing from frame 3's (keyframe.png: the keyed field). The scene
   is saved as scene.blend (transparent film, RGBA PNG) for run.sh's render-farm command line;
   then, in the Render Properties tab (set from the script) of the maximized Properties editor,
   the Copy Data Path walk finds *Render Engine* and Ctrl+Wheel Down steps it (Eevee, Workbench,
   Cycles, ...) until it is Analytic, at most six steps (engine_choice.png);
11. Analytic Boolean (issue 13; after the keyframes, before the engine choice): two
   overlapping analytic spheres selected, Shift+A over the viewport, type "analytic boolean",
   Enter: the Add menu's *Boolean* makes their exact Difference; its preview is within its
   tolerance and watertight, its operands hidden from renders and drawn as wire
   (boolean.png); the three objects are then removed;
12. F3, type "render with analytic", Enter: Render › Render with Analytic (issue 11: the one
   render path, Blender's ``render.render`` with the Analytic engine) starts a render job shown
   in the Render window; once the job is over and the engine stored its report, an Image Editor
   must show "Render Result", and the screen is captured with ImageMagick's
   ``import -window root``;
13. F12 (issue 11): with the Analytic engine chosen by Ctrl+Wheel (step 10), a real F12 over
   the viewport renders frame 3 as a
   job in a Render window; once the engine's report is stored and the job is over, an Image
   Editor must show "Render Result", the report must be the torus at frame 3 at the scene's
   size, and the Render Result (saved with ``save_render`` and read back, since its pixels
   cannot be read in Python) must be that size with exactly the engine's ``pixels_hit`` pixels
   of non-zero alpha (engine_f12.png).

Panel fields are found with real input too: the Properties editor is maximized (Ctrl+Space) and
the pointer walks up its region, pressing Ctrl+Shift+C (Copy Data Path) at each stop, until the
clipboard holds the wanted property's path (e.g. ``analytic_surface.family``).

Writes /ci/out/result.json ({"passed": ..., "checks": ...}), screenshots and a log; any failure
prints the traceback and exits with status 2 so the test fails loudly instead of hanging.
"""

import json
import os
import subprocess
import time
import traceback

import bpy
import numpy as np

OUT = "/ci/out"
MODULE = "bl_ext.user_default.analytic_surfaces"
LOG = open(os.path.join(OUT, "gui.log"), "w")  # noqa: SIM115 (open for the whole session)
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
        json.dump(
            {
                "passed": passed,
                "message": message,
                "checks": checks,
                "blender": bpy.app.version_string,
            },
            handle,
            indent=1,
            default=str,
        )


def xdotool(*args):
    subprocess.run(["xdotool", *args], check=True, timeout=20)


def shot(name):
    subprocess.run(["import", "-window", "root", os.path.join(OUT, name)], timeout=30)


def viewport():
    window = bpy.context.window_manager.windows[0]
    area = max(
        (a for a in window.screen.areas if a.type == "VIEW_3D"), key=lambda a: a.width * a.height
    )
    region = next(r for r in area.regions if r.type == "WINDOW")
    return window, area, region, area.spaces.active.region_3d


def screen_xy(window, region, x, y):
    """X11 screen coordinates of region pixel (x, y) (Blender counts y from the bottom)."""
    return window.x + region.x + x, window.height - 1 - (region.y + y) - window.y


def analytic_objects():
    return [
        o for o in bpy.context.scene.objects if o.type == "MESH" and o.analytic_surface.is_analytic
    ]


def properties_area():
    window = bpy.context.window_manager.windows[0]
    return window, next(a for a in window.screen.areas if a.type == "PROPERTIES")


def toggle_maximized_properties():
    """Ctrl+Space over the Properties editor: maximize it (or go back to the layout)."""
    window, area = properties_area()
    x, y = window.x + area.x + area.width // 2, window.height - 1 - (area.y + area.height // 2)
    xdotool("mousemove", str(x), str(y))
    xdotool("key", "ctrl+space")


def mesh_matches_definition(obj):
    """Whether ``obj``'s mesh is exactly the tessellation of its stored definition.

    Returns
    -------
    ok : bool
    detail : dict
        Vertex and face counts of both, and the largest position difference (or why the
        definition has no tessellation).
    """
    definition = importlib_module("addon.definition")
    props = obj.analytic_surface
    values = definition.family_values(props.family, props)
    try:
        built = definition.build_preview(props.family, values, props.tolerance)
    except ValueError as error:  # the stored definition is invalid: no mesh can match it
        return False, {"definition_error": str(error)}
    mesh = obj.data
    positions = np.empty(3 * len(mesh.vertices), dtype=np.float32)
    mesh.vertices.foreach_get("co", positions)
    positions = positions.reshape(-1, 3)
    expected = np.asarray(built.mesh.vertices, dtype=np.float32)
    detail = {
        "vertices": len(positions),
        "expected_vertices": len(expected),
        "faces": len(mesh.polygons),
        "expected_faces": len(built.mesh.face_sizes),
    }
    ok = positions.shape == expected.shape and detail["faces"] == detail["expected_faces"]
    if ok:
        detail["largest_difference"] = float(np.max(np.abs(positions - expected)))
        ok = detail["largest_difference"] == 0.0
    return ok, detail


def scan_step(path, then_delay=0.3):
    """A repeated step: walk the pointer up the maximized Properties region, Ctrl+Shift+C at each
    stop, until the clipboard holds ``path``; the pointer is then left over that field."""

    def step_scan():
        wm = bpy.context.window_manager
        scan = state.get("scan")
        if scan is None or scan["path"] != path:
            window, area = properties_area()
            region = next(r for r in area.regions if r.type == "WINDOW")
            scan = state["scan"] = {
                "path": path,
                "y": region.y + 5,
                "stops": 0,
                "window": window,
                "region": region,
            }
        elif wm.clipboard == path:  # the last stop's Ctrl+Shift+C copied the wanted path
            say(f"found {path} at screen {scan['at']} after {scan['stops']} stops")
            checks.setdefault("panel_fields", {})[path] = scan["at"]
            del state["scan"]
            return then_delay
        window, region = scan["window"], scan["region"]
        if scan["y"] > region.y + region.height:
            fail(f"no field with data path {path} in the Object properties panel")
        wm.clipboard = ""
        at = (window.x + region.x + region.width // 2, window.height - 1 - scan["y"])
        xdotool("mousemove", str(at[0]), str(at[1]))
        xdotool("key", "ctrl+shift+c")  # Copy Data Path of the field under the pointer
        scan.update(at=at, y=scan["y"] + 10, stops=scan["stops"] + 1)
        state["next"] -= 1  # run this step again
        return 0.12

    step_scan.__name__ = f"step_scan_{path.rsplit('.', 1)[-1]}"
    return step_scan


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
    # The pick's redo undoes to the last undo step: make it one without the cube.
    bpy.ops.ed.undo_push(message="GUI test setup")
    say(
        f"window {window.width}x{window.height} at ({window.x},{window.y}); viewport region "
        f"{region.width}x{region.height} at ({region.x},{region.y})"
    )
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
        fail(
            f"expected one analytic torus after the Add menu, found "
            f"{checks['torus_added_from_menu']}"
        )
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
    pick = importlib_module("addon.operators.pick")
    last = wm.get(pick.LAST_PICK_KEY)
    if last is None:
        fail("the click did not place anything (no pick recorded)")
    last = {
        key: (list(value) if hasattr(value, "__len__") and not isinstance(value, str) else value)
        for key, value in last.items()
    }
    checks["reported_pick"] = last
    core = importlib_module("core")
    import numpy as np
    from bpy_extras import view3d_utils

    coord = tuple(last["coord"])
    checks["clicked_pixel"] = list(state["pixel"])
    if coord != tuple(state["pixel"]):
        fail(f"the operator saw pixel {coord}, the pointer was moved to {state['pixel']}")
    origin = np.array(view3d_utils.region_2d_to_origin_3d(region, rv3d, coord))
    direction = np.array(view3d_utils.region_2d_to_vector_3d(region, rv3d, coord))
    torus = bpy.data.objects[state["torus"]]
    props = torus.analytic_surface
    surface = core.Instance(
        core.Torus(props.major_radius, props.minor_radius), np.array(torus.matrix_world), torus.name
    )
    hits = core.Scene([surface]).intersect(core.Rays(origin, direction))
    if not hits.hit[0]:
        fail("the core's ray through the clicked pixel misses the torus")
    gap = float(np.linalg.norm(hits.point[0] - np.array(last["point"])))
    cursor_gap = float(np.linalg.norm(np.array(bpy.context.scene.cursor.location) - hits.point[0]))
    checks["core_hit"] = [float(c) for c in hits.point[0]]
    checks["reported_vs_core_distance"] = gap
    checks["cursor_vs_core_distance"] = cursor_gap
    checks["mesh_ray_cast_gap"] = last.get("blender_gap")
    say(
        f"pick: reported {last['point']} core {checks['core_hit']} |diff| {gap:.3g}, "
        f"cursor {cursor_gap:.3g}, gap to mesh ray cast {last.get('blender_gap')}"
    )
    if last["object"] != torus.name or gap > 1e-12 or cursor_gap > 1e-6:
        fail("the reported hit is not the core's hit for the clicked pixel's ray")
    return 0.5


def step_f9():
    xdotool("key", "F9")  # Adjust Last Operation: a popup of the last operator's properties
    return 1.0


def step_check_f9():
    shot("pick_f9.png")
    wm = bpy.context.window_manager
    last = wm.operators[-1] if len(wm.operators) else None
    names = (
        [p.identifier for p in last.properties.bl_rna.properties if p.identifier != "rna_type"]
        if last is not None
        else []
    )
    checks["f9_last_operator"] = last.bl_idname if last is not None else None
    checks["f9_properties"] = names
    if (
        last is None
        or last.bl_idname != "VIEW3D_OT_analytic_pick"
        or names != ["action", "align_to_normal"]
    ):
        fail(
            f"after the pick, the last operator is {checks['f9_last_operator']} with "
            f"properties {names}, not the pick's Action and Align to Normal"
        )
    if (last.properties.action, last.properties.align_to_normal) != ("CURSOR", False):
        fail(f"the pick ran with {last.properties.action}, {last.properties.align_to_normal}")
    say(f"F9: {last.bl_idname} exposes {names}")
    xdotool("key", "Escape")  # close the popup
    return 0.5


def hud_region():
    window, area, region, rv3d = viewport()
    hud = next((r for r in area.regions if r.type == "HUD"), None)
    if hud is None or hud.width <= 1:
        fail("no redo panel (Adjust Last Operation) in the viewport after the pick")
    return window, hud


def hud_xy(window, hud, above_bottom):
    """Screen point in the redo panel's right column, ``above_bottom`` pixels over its bottom."""
    return (
        str(window.x + hud.x + int(0.55 * hud.width)),
        str(window.height - 1 - (hud.y + above_bottom)),
    )


#: Rows of the expanded redo panel, in pixels above its bottom edge (Blender 4.3.2, UI scale 1,
#: measured on its screenshot: Align to Normal's row centre 16 px, Action's 40 px).
HUD_ALIGN_ROW, HUD_ACTION_ROW = 16, 40


def step_hud_expand():
    window, hud = hud_region()
    checks["hud_collapsed"] = [hud.x, hud.y, hud.width, hud.height]
    if hud.height < 2 * HUD_ACTION_ROW:  # collapsed to its header: click it open
        xdotool(
            "mousemove",
            str(window.x + hud.x + hud.width // 2),
            str(window.height - 1 - (hud.y + hud.height // 2)),
        )
        xdotool("click", "1")
    return 0.8


def step_hud_align():
    window, hud = hud_region()
    checks["hud_expanded"] = [hud.x, hud.y, hud.width, hud.height]
    state["pick_before_redo"] = bpy.context.window_manager[
        importlib_module("addon.operators.pick").LAST_PICK_KEY
    ].to_dict()
    xdotool("mousemove", *hud_xy(window, hud, HUD_ALIGN_ROW))
    xdotool("click", "1")  # Align to Normal: the pick is undone and run again (execute)
    return 1.0


def _z_axis(euler):
    return np.array(euler.to_matrix().col[2])


def step_check_align():
    wm = bpy.context.window_manager
    last = wm.operators[-1]
    pick = state["pick_before_redo"]
    point, normal = np.array(pick["point"]), np.array(pick["normal"])
    cursor = bpy.context.scene.cursor
    location_gap = float(np.linalg.norm(np.array(cursor.location) - point))
    alignment = float(_z_axis(cursor.rotation_euler) @ normal)
    checks["redo_align"] = {
        "operator": last.bl_idname,
        "action": last.properties.action,
        "align_to_normal": last.properties.align_to_normal,
        "cursor_vs_hit": location_gap,
        "cursor_z_dot_normal": alignment,
    }
    shot("pick_redo_align.png")
    if last.bl_idname != "VIEW3D_OT_analytic_pick" or not last.properties.align_to_normal:
        fail(
            f"the click on Align to Normal in the redo panel did not re-run the pick: "
            f"{checks['redo_align']}"
        )
    if location_gap > 1e-6 or alignment < 1.0 - 1e-6:
        fail(f"the re-run pick did not turn the cursor along the normal: {checks['redo_align']}")
    say(f"redo panel: Align to Normal re-ran the pick, cursor Z . normal = {alignment:.9f}")
    window, hud = hud_region()
    xdotool("mousemove", *hud_xy(window, hud, HUD_ACTION_ROW))  # over Action
    return 0.5


def step_wheel_action():
    xdotool("keydown", "ctrl", "click", "5", "keyup", "ctrl")  # Action: next item (Add Empty)
    return 1.0


def step_check_empty():
    wm = bpy.context.window_manager
    last = wm.operators[-1]
    pick = state["pick_before_redo"]
    point, normal = np.array(pick["point"]), np.array(pick["normal"])
    empty = bpy.data.objects.get(f"Hit {state['torus']}")
    empties = [o.name for o in bpy.data.objects if o.type == "EMPTY"]
    picks = [o.bl_idname for o in wm.operators if o.bl_idname == "VIEW3D_OT_analytic_pick"]
    checks["redo_empty"] = {
        "operator": last.bl_idname,
        "action": last.properties.action,
        "align_to_normal": last.properties.align_to_normal,
        "empty": empty.name if empty is not None else None,
        "empties": empties,
        "pick_operators": len(picks),
    }
    shot("pick_redo_empty.png")
    if (
        last.bl_idname != "VIEW3D_OT_analytic_pick"
        or last.properties.action != "EMPTY"
        or empty is None
        or empty.type != "EMPTY"
    ):
        fail(
            f"Ctrl+Wheel on Action in the redo panel did not re-run the pick as Add Empty: "
            f"{checks['redo_empty']}"
        )
    empty_gap = float(np.linalg.norm(np.array(empty.location) - point))
    alignment = float(_z_axis(empty.rotation_euler) @ normal)
    checks["redo_empty"].update(empty_vs_hit=empty_gap, empty_z_dot_normal=alignment)
    # A redo replaces the last run (undo, then execute): one pick, one Empty. (The 3D cursor
    # is not restored by undo in Blender, so it stays where the previous run put it.)
    if empty_gap > 1e-6 or alignment < 1.0 - 1e-6 or len(empties) != 1 or len(picks) != 1:
        fail(f"the re-run pick (Add Empty, aligned) is wrong: {checks['redo_empty']}")
    state["empty"] = empty.name
    say(f"redo panel: Action re-ran the pick as {empty.name} at the hit, Z along the normal")
    return 0.3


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
        fail(
            f"Tab on the analytic torus: mode {torus.mode}, note {note!r}, timer pending "
            f"{checks['tab_timer_pending']}"
        )
    say("Tab refused: back in Object Mode with the note")
    xdotool("key", "Escape")  # close the popup
    return 0.5


def step_alt_d():
    torus = bpy.data.objects[state["torus"]]
    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj == torus)
    bpy.context.view_layer.objects.active = torus
    cx, cy = state["centre"]
    xdotool("mousemove", str(cx), str(cy))
    xdotool("key", "alt+d")  # Duplicate Linked, then moving it with the pointer
    return 0.6


def step_alt_d_confirm():
    xdotool("key", "Return")  # confirm the move (the pointer did not move: in place)
    return 0.6


def definition_of(obj):
    definition = importlib_module("addon.definition")
    props = obj.analytic_surface
    return (props.family, definition.family_values(props.family, props), props.tolerance)


def step_check_alt_d():
    torus = bpy.data.objects[state["torus"]]
    duplicate = bpy.context.view_layer.objects.active
    preview = importlib_module("addon.preview")
    checks["alt_d"] = {
        "objects": [o.name for o in analytic_objects()],
        "active": duplicate.name if duplicate else None,
    }
    if duplicate is None or duplicate == torus or not duplicate.analytic_surface.is_analytic:
        fail(f"Alt+D gave no new analytic object: {checks['alt_d']}")
    checks["alt_d"].update(
        shared_mesh=duplicate.data == torus.data,
        mesh_users=torus.data.users,
        linked_duplicates=[o.name for o in preview.linked_duplicates(duplicate)],
    )
    if (
        duplicate.data != torus.data
        or definition_of(duplicate) != definition_of(torus)
        or checks["alt_d"]["linked_duplicates"] != [torus.name]
    ):
        fail(f"Alt+D: the duplicate does not share the mesh and definition: {checks['alt_d']}")
    state["duplicate"] = duplicate.name
    say(f"Alt+D: {duplicate.name} shares {torus.data.name} and the definition with {torus.name}")
    toggle_maximized_properties()
    return 0.8


def step_edit_minor_radius():
    xdotool("key", "Return")  # text editing of the field under the pointer
    return 0.3


def step_type_minor_radius():
    xdotool("key", "ctrl+a")
    xdotool("type", "--delay", "40", "0.35")
    return 0.3


def step_enter_minor_radius():
    xdotool("key", "Return")
    return 1.0


def step_check_linked_edit():
    torus = bpy.data.objects[state["torus"]]
    duplicate = bpy.data.objects[state["duplicate"]]
    ok, detail = mesh_matches_definition(torus)
    checks["alt_d_edit"] = {
        "duplicate_minor_radius": duplicate.analytic_surface.minor_radius,
        "original_minor_radius": torus.analytic_surface.minor_radius,
        "shared_mesh": duplicate.data == torus.data,
        "status": [torus.analytic_surface.status, duplicate.analytic_surface.status],
        "face_counts": [torus.analytic_surface.face_count, duplicate.analytic_surface.face_count],
        "mesh_vs_definition": detail,
    }
    if abs(duplicate.analytic_surface.minor_radius - 0.35) > 1e-6:
        fail(f"typing 0.35 into Minor Radius did not set it: {checks['alt_d_edit']}")
    if (
        definition_of(torus) != definition_of(duplicate)
        or duplicate.data != torus.data
        or any(checks["alt_d_edit"]["status"])
    ):
        fail(f"the edit of the linked duplicate was not shared: {checks['alt_d_edit']}")
    if not ok or checks["alt_d_edit"]["face_counts"] != [len(torus.data.polygons)] * 2:
        fail(f"the shared mesh is not the new definition's tessellation: {checks['alt_d_edit']}")
    say(
        f"Alt+D edit: minor radius 0.35 on {duplicate.name} is {torus.name}'s too; the shared "
        f"mesh is its tessellation ({detail['vertices']} vertices)"
    )
    xdotool("click", "--repeat", "8", "--delay", "30", "5")  # scroll to the panel's message
    return 0.6


def scroll_back_up():
    """Undo the scroll of the panel, so that the next scan starts from the same view."""
    xdotool("click", "--repeat", "8", "--delay", "30", "4")


def step_linked_edit_shot():
    shot("alt_d_linked_edit.png")
    scroll_back_up()
    toggle_maximized_properties()  # back to the layout, for the viewport
    return 0.8


def step_add_sphere_menu():
    cx, cy = state["centre"]
    xdotool("mousemove", str(cx), str(cy))
    xdotool("key", "shift+a")
    return 0.8


def step_type_sphere():
    xdotool("type", "--delay", "60", "analytic sphere")
    return 1.0


def step_enter_sphere():
    xdotool("key", "Return")
    return 1.5


def step_check_sphere():
    sphere = bpy.context.view_layer.objects.active
    props = sphere.analytic_surface if sphere is not None else None
    checks["sphere_added_from_menu"] = (sphere.name, props.family, props.radius) if sphere else None
    if sphere is None or not props.is_analytic or props.family != "SPHERE" or props.radius != 1.0:
        fail(
            f"Shift+A 'analytic sphere' did not add a sphere of radius 1: "
            f"{checks['sphere_added_from_menu']}"
        )
    state["sphere"] = sphere.name
    toggle_maximized_properties()
    return 0.8


def step_wheel_family():
    # Ctrl+Wheel Up over an enum field steps to the previous item: Sphere is the first family,
    # so it wraps to the last and goes on up to the Klein Bottle (after it come the formula
    # families): one wheel step per family, each given time to rebuild the mesh.
    props = bpy.data.objects[state["sphere"]].analytic_surface
    items = [item.identifier for item in props.bl_rna.properties["family"].enum_items]
    steps = (items.index("SPHERE") - items.index("KLEIN_BOTTLE")) % len(items)
    state["family_wheel_steps"] = steps
    xdotool(
        "keydown", "ctrl", "click", "--repeat", str(steps), "--delay", "1500", "4", "keyup", "ctrl"
    )
    return 1.0 + 2.0 * steps


def step_check_family():
    obj = bpy.data.objects[state["sphere"]]
    props = obj.analytic_surface
    klein = importlib_module("addon.definition").FAMILIES["KLEIN_BOTTLE"]
    note = props.get(importlib_module("addon.preview").NOTE_KEY, "")
    ok, detail = mesh_matches_definition(obj)
    checks["family_switch"] = {
        "family": props.family,
        "radius": props.radius,
        "status": props.status,
        "note": note,
        "face_count": props.face_count,
        "mesh_vs_definition": detail,
    }
    if props.family != "KLEIN_BOTTLE":
        fail(
            f"Ctrl+Wheel over Family did not switch to the Klein Bottle: {checks['family_switch']}"
        )
    if (
        props.status
        or props.radius != klein.default("radius")
        or "is not valid for a Klein Bottle" not in note
    ):
        fail(
            f"switching a radius-1 sphere to a Klein Bottle did not use its default radius "
            f"without error: {checks['family_switch']}"
        )
    if not ok or props.face_count != len(obj.data.polygons):
        fail(
            f"the mesh was not rebuilt as the Klein bottle's tessellation: "
            f"{checks['family_switch']}"
        )
    say(
        f"family switch: Klein Bottle with radius {props.radius:g}, note {note!r}, "
        f"mesh rebuilt ({detail['vertices']} vertices)"
    )
    # Scroll the panel down so that the note shows in the screenshot.
    xdotool("click", "--repeat", "8", "--delay", "30", "5")
    return 0.6


def step_family_shot():
    shot("family_switch.png")
    scroll_back_up()
    toggle_maximized_properties()
    return 0.8


# ------------------------------------------------------------ keyframes (issue 11)
def minor_radius_fcurve(obj):
    """The F-curve of ``analytic_surface.minor_radius`` in ``obj``'s action, or None."""
    action = obj.animation_data.action if obj.animation_data is not None else None
    if action is None:
        return None
    return action.fcurves.find("analytic_surface.minor_radius")


def mesh_positions(obj):
    mesh = obj.data
    positions = np.empty(3 * len(mesh.vertices), dtype=np.float32)
    mesh.vertices.foreach_get("co", positions)
    return positions.reshape(-1, 3), len(mesh.polygons)


def step_keyframe_prepare():
    # The torus alone from here on (the Klein bottle traces slowly; the linked duplicate would
    # share the animated definition).
    for name in ("duplicate", "sphere", "empty"):
        bpy.data.objects.remove(bpy.data.objects[state.pop(name)])
    torus = bpy.data.objects[state["torus"]]
    for obj in bpy.context.view_layer.objects:
        obj.select_set(obj == torus)
    bpy.context.view_layer.objects.active = torus
    if torus.animation_data is not None:
        fail(f"{torus.name} has animation data before any keyframe was inserted")
    bpy.context.scene.frame_set(1)
    toggle_maximized_properties()
    return 0.8


def step_key_frame_1():
    xdotool("key", "i")  # Insert Keyframe on the field under the pointer (Minor Radius)
    return 0.8


def step_check_key_frame_1():
    torus = bpy.data.objects[state["torus"]]
    fcurve = minor_radius_fcurve(torus)
    keys = [tuple(k.co) for k in fcurve.keyframe_points] if fcurve is not None else None
    checks["keyframe_1"] = {"fcurve": fcurve is not None, "keys": keys}
    if fcurve is None or len(keys) != 1 or keys[0][0] != 1.0 or abs(keys[0][1] - 0.35) > 1e-6:
        fail(f"I over Minor Radius at frame 1 did not key 0.35: {checks['keyframe_1']}")
    say(f"I over Minor Radius: F-curve analytic_surface.minor_radius, keys {keys}")
    bpy.context.scene.frame_set(3)
    xdotool("key", "Return")  # text editing of the field under the pointer
    return 0.3


def step_type_keyed_value():
    xdotool("key", "ctrl+a")
    xdotool("type", "--delay", "40", "0.6")
    return 0.3


def step_enter_keyed_value():
    xdotool("key", "Return")
    return 0.8


def step_key_frame_3():
    torus = bpy.data.objects[state["torus"]]
    checks["typed_at_frame_3"] = torus.analytic_surface.minor_radius
    if abs(torus.analytic_surface.minor_radius - 0.6) > 1e-6:
        fail(f"typing 0.6 into Minor Radius at frame 3 gave {checks['typed_at_frame_3']}")
    xdotool("key", "i")
    return 0.8


def step_check_keyframes():
    torus = bpy.data.objects[state["torus"]]
    props = torus.analytic_surface
    fcurve = minor_radius_fcurve(torus)
    keys = [tuple(k.co) for k in fcurve.keyframe_points] if fcurve is not None else None
    checks["keyframes"] = {"keys": keys}
    if keys is None or len(keys) != 2 or keys[1][0] != 3.0 or abs(keys[1][1] - 0.6) > 1e-6:
        fail(f"I over Minor Radius at frame 3 did not key 0.6: {checks['keyframes']}")
    # Frame changes: the preview mesh follows the keyed radius (animation handlers).
    frames = {}
    for frame in (1, 2, 3):  # ends at frame 3: the screenshot and F12 show it
        bpy.context.scene.frame_set(frame)
        ok, detail = mesh_matches_definition(torus)
        positions, faces = mesh_positions(torus)
        frames[frame] = {
            "minor_radius": props.minor_radius,
            "faces": faces,
            "vertices": len(positions),
            "mesh_is_tessellation": ok,
            "largest_abs_coordinate": float(np.abs(positions).max()),
            "positions": positions,
        }
    checks["keyframes"]["frames"] = {
        f: {k: v for k, v in d.items() if k != "positions"} for f, d in frames.items()
    }
    radii = [frames[f]["minor_radius"] for f in (1, 2, 3)]
    if (
        abs(radii[0] - 0.35) > 1e-6
        or abs(radii[2] - 0.6) > 1e-6
        or not radii[0] < radii[1] < radii[2]
    ):
        fail(f"frame changes did not evaluate the keyed minor radius: {checks['keyframes']}")
    if not all(frames[f]["mesh_is_tessellation"] for f in frames):
        fail(f"a frame's preview mesh is not its definition's tessellation: {checks['keyframes']}")
    one, three = frames[1]["positions"], frames[3]["positions"]
    if (
        one.shape == three.shape
        and frames[1]["faces"] == frames[3]["faces"]
        and np.array_equal(one, three)
    ):
        fail(f"the preview mesh did not change between frames 1 and 3: {checks['keyframes']}")
    say(
        f"keyframes: minor radius {radii} at frames 1, 2, 3; preview extents "
        f"{[round(frames[f]['largest_abs_coordinate'], 4) for f in (1, 2, 3)]}"
    )
    return 0.5


def step_keyframe_shot():
    shot("keyframe.png")  # the maximized panel: Minor Radius keyed (yellow) at frame 3
    # The animated torus, for the render-farm command line that run.sh runs afterwards
    # (`blender -b scene.blend -E ANALYTIC -o //out/frame_#### -s 1 -e 3 -a`): transparent film
    # and RGBA PNGs, so that each frame's coverage is its alpha.
    scene = bpy.context.scene
    render = scene.render
    saved = (
        render.film_transparent,
        render.image_settings.file_format,
        render.image_settings.color_mode,
    )
    render.film_transparent = True
    render.image_settings.file_format = "PNG"
    render.image_settings.color_mode = "RGBA"
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(OUT, "scene.blend"), copy=True)
    (
        render.film_transparent,
        render.image_settings.file_format,
        render.image_settings.color_mode,
    ) = saved
    checks["scene_blend"] = os.path.join(OUT, "scene.blend")
    toggle_maximized_properties()  # back to the layout, for the viewport
    return 0.8


# ------------------------------------------------- an Analytic Boolean from the Add menu (issue 13)
def step_boolean_prepare():
    """Two overlapping analytic spheres above the torus, both selected, the first active (the
    Base); then Shift+A over the viewport."""
    window, area, region, _ = viewport()
    layer = bpy.context.view_layer
    state["before_boolean"] = (
        layer.objects.active.name if layer.objects.active else None,
        [obj.name for obj in bpy.context.selected_objects],
    )
    spheres = []
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.object.select_all(action="DESELECT")
        for x in (-0.35, 0.35):
            bpy.ops.mesh.analytic_sphere_add(radius=0.6, location=(x, 0.0, 1.6))
            spheres.append(bpy.context.object)
    for sphere in spheres:
        sphere.select_set(True)
    bpy.context.view_layer.objects.active = spheres[0]
    state["boolean_operands"] = [sphere.name for sphere in spheres]
    cx, cy = state["centre"]
    xdotool("mousemove", str(cx), str(cy))
    xdotool("key", "shift+a")
    return 0.8


def step_type_boolean():
    xdotool("type", "--delay", "60", "analytic boolean")
    return 1.0


def step_enter_boolean():
    xdotool("key", "Return")
    return 1.5


def step_check_boolean():
    """The Add menu's Boolean made an exact Difference of the two spheres: its preview within
    its tolerance and watertight, its operands hidden from renders and drawn as wire. Then the
    three objects are removed (:func:`step_boolean_shot`), so that the render steps see the
    scene they expect."""
    obj = bpy.context.view_layer.objects.active
    props = obj.analytic_boolean if obj is not None else None
    operands = [bpy.data.objects.get(name) for name in state["boolean_operands"]]
    allowed = props.get("_allowed_deviation") if props is not None else None
    checks["boolean_from_menu"] = (
        None
        if props is None
        else {
            "name": obj.name,
            "is_boolean": props.is_boolean,
            "operation": props.operation,
            "base": getattr(props.base, "name", None),
            "operand": getattr(props.operand, "name", None),
            "faces": props.face_count,
            "deviation": props.max_deviation,
            "allowed": allowed,
            "open_edges": props.get("_open_edges"),
            "status": props.status,
            "operands_hidden_wire": [(o.hide_render, o.display_type) for o in operands],
        }
    )
    ok = (
        props is not None
        and props.is_boolean
        and props.operation == "DIFFERENCE"
        and [props.base, props.operand] == operands
        and props.face_count > 0
        and not props.status
        and isinstance(allowed, float)
        and props.max_deviation <= allowed
        and props.get("_open_edges") == 0
        and all(o.hide_render and o.display_type == "WIRE" for o in operands)
    )
    if not ok:
        fail(
            f"Shift+A 'analytic boolean' did not make the Boolean of the two spheres: "
            f"{checks['boolean_from_menu']}"
        )
    say(f"Analytic Boolean from the Add menu: {checks['boolean_from_menu']}")
    state["boolean_objects"] = [obj.name] + state["boolean_operands"]
    return 1.0


def step_boolean_shot():
    """The viewport once it has redrawn: the Boolean, its operands as wire (boolean.png); then
    the three objects go and the selection is as before."""
    shot("boolean.png")
    for other in [bpy.data.objects[name] for name in state["boolean_objects"]]:
        bpy.data.objects.remove(other)
    active, selected = state["before_boolean"]  # as the later steps expect it
    for name in selected:
        bpy.data.objects[name].select_set(True)
    bpy.context.view_layer.objects.active = bpy.data.objects.get(active) if active else None
    return 0.5


# ------------------------------------------------- Render Engine by input events (issue 11)
def step_engine_prepare():
    window, area = properties_area()
    area.spaces.active.context = "RENDER"  # the Render Properties tab
    checks["engine_before"] = bpy.context.scene.render.engine
    toggle_maximized_properties()
    return 0.8


def step_engine_wheel():
    """Repeated: Ctrl+Wheel Down over Render Engine steps to the next engine, until Analytic."""
    scene = bpy.context.scene
    wheels = state.setdefault("engine_wheels", [])
    if scene.render.engine == "ANALYTIC":
        checks["engine_by_ctrl_wheel"] = {"before": checks["engine_before"], "steps": wheels}
        say(
            f"Render Engine: Ctrl+Wheel over the field went {checks['engine_before']} -> "
            f"{' -> '.join(wheels)}"
        )
        shot("engine_choice.png")
        return 0.3
    if len(wheels) >= 6:
        fail(f"Ctrl+Wheel over Render Engine never reached Analytic: {wheels}")
    xdotool("keydown", "ctrl", "click", "5", "keyup", "ctrl")
    state["next"] -= 1  # run this step again, after Blender has handled the wheel

    def record():
        wheels.append(scene.render.engine)

    bpy.app.timers.register(record, first_interval=0.3)
    return 0.5


def step_engine_back():
    window, area = properties_area()
    area.spaces.active.context = "OBJECT"
    toggle_maximized_properties()
    return 0.8


def step_render_menu():
    state["menu_reports"] = len(importlib_module("addon.engine").reports)
    xdotool("key", "F3")  # menu search: finds Render › Render with Analytic
    return 0.8


def step_type_render():
    xdotool("type", "--delay", "60", "render with analytic")
    return 1.0


def step_enter_render():
    shot("render_menu_search.png")
    xdotool("key", "Return")  # invoke: render.render('INVOKE_DEFAULT'), a job, the Render window
    state["render_started"] = time.time()
    return 0.5


def step_wait_render():
    """Repeat until the menu's render job has finished and the engine stored its report."""
    reports = list(importlib_module("addon.engine").reports)[state["menu_reports"] :]
    running = bpy.app.is_job_running("RENDER")
    if running or not reports or "line" not in reports[-1]:
        waited = time.time() - state["render_started"]
        if waited > 60 or (not running and not reports and waited > 5):
            fail(
                f"Render with Analytic gave no finished render after {waited:.1f} s (job "
                f"running {running}, reports {reports})"
            )
        state["next"] -= 1  # run this step again
        return 0.5
    state["report"] = reports[-1]
    return 0.5


def step_render():
    window, area, region, rv3d = viewport()
    report = state["report"]
    checks["render_from_menu_seconds"] = round(time.time() - state["render_started"], 2)
    checks["render_plan"] = report.get("plan")
    checks["render_stats"] = report.get("stats")
    checks["render_from_menu_line"] = report.get("line")
    shown = [
        a.type
        for w in bpy.context.window_manager.windows
        for a in w.screen.areas
        if a.type == "IMAGE_EDITOR"
        and a.spaces.active.image is not None
        and a.spaces.active.image.name == "Render Result"
    ]
    if (
        report.get("error")
        or report.get("cancelled")
        or "Combined" not in report.get("written", [])
        or report["stats"]["camera_rays"] == 0
        or not shown
        or bpy.context.scene.render.engine != "ANALYTIC"
    ):
        fail(
            f"unexpected render from the menu: report {report}, Render Result shown in "
            f"{shown}, engine {bpy.context.scene.render.engine}"
        )
    say("render from the menu: " + report["line"])
    area.header_text_set(
        f"Analytic pick: {state['torus']} at ({', '.join(f'{c:.4f}' for c in checks['core_hit'])})"
        f" = core hit of pixel {state['pixel']} (|diff| {checks['reported_vs_core_distance']:.1e})"
    )
    return 2.0


def step_screenshot():
    shot("screenshot.png")
    checks["screenshot"] = os.path.join(OUT, "screenshot.png")
    return 0.2


# ----------------------------------------------------------------- F12 (issue 11)
def step_f12():
    scene = bpy.context.scene
    # Render Properties › Render Engine was chosen by Ctrl+Wheel (step_engine_wheel).
    if scene.render.engine != "ANALYTIC":
        fail(f"the render engine is {scene.render.engine} before F12")
    scene.render.film_transparent = True  # misses are alpha 0: coverage is the alpha
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"
    checks["f12_engine"] = scene.render.engine
    state["f12_reports"] = len(importlib_module("addon.engine").reports)
    state["f12_started"] = time.time()
    cx, cy = state["centre"]
    xdotool("mousemove", str(cx), str(cy))
    xdotool("key", "F12")  # render.render(invoke): a job, the Render window shows it
    return 1.0


def step_wait_f12():
    """Repeat until the F12 render job has finished and the engine stored its report."""
    reports = list(importlib_module("addon.engine").reports)[state["f12_reports"] :]
    running = bpy.app.is_job_running("RENDER")
    if running or not reports or "line" not in reports[-1]:
        waited = time.time() - state["f12_started"]
        if waited > 60 or (not running and not reports and waited > 5):
            fail(
                f"F12 gave no finished Analytic render after {waited:.1f} s (engine "
                f"{bpy.context.scene.render.engine}, job running {running}, reports {reports})"
            )
        state["next"] -= 1  # run this step again
        return 0.5
    state["f12_report"] = reports[-1]
    checks["f12_seconds"] = round(time.time() - state["f12_started"], 2)
    return 0.5


def step_check_f12():
    scene = bpy.context.scene
    report = state["f12_report"]
    result = bpy.data.images.get("Render Result")
    shown = [
        (w.screen.name, a.type)
        for w in bpy.context.window_manager.windows
        for a in w.screen.areas
        if a.type == "IMAGE_EDITOR"
        and a.spaces.active.image is not None
        and a.spaces.active.image.name == "Render Result"
    ]
    expected = [
        scene.render.resolution_x * scene.render.resolution_percentage // 100,
        scene.render.resolution_y * scene.render.resolution_percentage // 100,
    ]
    checks["f12"] = {
        "report_line": report.get("line"),
        "error": report.get("error"),
        "objects": report.get("objects"),
        "frame": report.get("frame"),
        "size": report.get("size"),
        "expected_size": expected,
        "windows": len(bpy.context.window_manager.windows),
        "render_result_shown_in": shown,
        "pixels_hit": report.get("stats", {}).get("pixels_hit"),
    }
    if result is None or result.type != "RENDER_RESULT" or not shown:
        fail(f"after F12 no Image Editor shows the Render Result: {checks['f12']}")
    if (
        report.get("error")
        or report.get("cancelled")
        or report.get("size") != expected
        or report.get("objects") != [state["torus"]]
        or report.get("frame") != 3
    ):
        fail(
            f"F12's Analytic render report is not the torus at frame 3, full size: {checks['f12']}"
        )
    # With Blender's Auto threads on a machine of several cores the tiles run on worker
    # processes (core.render.workers: this Blender's Python, importing the installed core).
    workers = report.get("stats", {}).get("workers")
    checks["f12"]["workers"] = workers
    if (os.cpu_count() or 1) > 1 and workers != "worker processes":
        fail(f"F12's tiles did not run on worker processes: {workers!r}")
    # Render Result pixels cannot be read in Python: save it and read the file back.
    path = os.path.join(OUT, "f12_render_result.png")
    result.save_render(filepath=path)
    image = bpy.data.images.load(path)
    size = list(image.size)
    pixels = np.array(image.pixels[:], dtype=np.float32).reshape(size[1], size[0], 4)
    bpy.data.images.remove(image)
    covered = int((pixels[..., 3] > 0).sum())
    checks["f12"].update(
        saved_size=size, covered_pixels=covered, coverage=round(covered / (size[0] * size[1]), 4)
    )
    if size != expected:
        fail(f"the saved Render Result is {size}, not {expected}: {checks['f12']}")
    if covered == 0 or covered != checks["f12"]["pixels_hit"]:
        fail(f"the Render Result's covered pixels are not the torus's hits: {checks['f12']}")
    say(
        f"F12: {report['line']}; Render Result {size[0]}x{size[1]}, {covered} covered pixels "
        f"= the engine's hits"
    )
    return 1.0


def step_f12_shot():
    shot("engine_f12.png")
    _write_result(True)
    say("PASSED")
    return 0.2


def step_quit():
    bpy.ops.wm.quit_blender()
    return None


def importlib_module(name):
    import importlib

    return importlib.import_module(f"{MODULE}.{name}")


STEPS = [
    step_setup,
    step_add_menu,
    step_type_torus,
    step_enter_torus,
    step_check_torus,
    step_pick_menu,
    step_type_pick,
    step_enter_pick,
    step_move_to_torus,
    step_hover_shot,
    step_check_pick,
    step_f9,
    step_check_f9,
    step_hud_expand,
    step_hud_align,
    step_check_align,
    step_wheel_action,
    step_check_empty,
    step_tab,
    step_check_tab,
    step_alt_d,
    step_alt_d_confirm,
    step_check_alt_d,
    scan_step("analytic_surface.minor_radius"),
    step_edit_minor_radius,
    step_type_minor_radius,
    step_enter_minor_radius,
    step_check_linked_edit,
    step_linked_edit_shot,
    step_add_sphere_menu,
    step_type_sphere,
    step_enter_sphere,
    step_check_sphere,
    scan_step("analytic_surface.family"),
    step_wheel_family,
    step_check_family,
    step_family_shot,
    step_keyframe_prepare,
    scan_step("analytic_surface.minor_radius"),
    step_key_frame_1,
    step_check_key_frame_1,
    step_type_keyed_value,
    step_enter_keyed_value,
    step_key_frame_3,
    step_check_keyframes,
    step_keyframe_shot,
    step_boolean_prepare,
    step_type_boolean,
    step_enter_boolean,
    step_check_boolean,
    step_boolean_shot,
    step_engine_prepare,
    scan_step("render.engine"),
    step_engine_wheel,
    step_engine_back,
    step_render_menu,
    step_type_render,
    step_enter_render,
    step_wait_render,
    step_render,
    step_screenshot,
    step_f12,
    step_wait_f12,
    step_check_f12,
    step_f12_shot,
    step_quit,
]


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
bpy.app.timers.register(watchdog, first_interval=200.0)
