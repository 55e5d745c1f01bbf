"""scripts/compare_cycles.py on a saved scene: difference images and counts against Cycles.

The script runs in a subprocess (as a user runs it); this test then makes its own comparison of
the same scene in-process, with the shared Cycles helper but its own counting, and checks that the
report says the same and that coverage differs only at silhouettes.
"""

import importlib
import json
import os
import re
import subprocess
import sys

import numpy as np

from harness import cycles_reference

WIDTH, HEIGHT = 48, 36
TOLERANCE = 3e-3
SCRIPT = os.path.join(os.path.dirname(__file__), "..", "..", "scripts", "compare_cycles.py")


def _tiny_scene(bpy):
    from mathutils import Vector

    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = WIDTH, HEIGHT
    bpy.ops.mesh.analytic_torus_add(
        major_radius=1.0, minor_radius=0.35, location=(-0.6, 0, 0), rotation=(0.5, 0.0, 0.0)
    )
    bpy.ops.mesh.analytic_sphere_add(radius=0.7, location=(1.4, 0.6, 0.2))
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    camera.location = (0.0, -7.0, 3.0)
    camera.rotation_euler = (-Vector(camera.location)).to_track_quat("-Z", "Y").to_euler()
    scene.camera = camera
    bpy.context.view_layer.update()


def _own_counts(bpy, addon_module, folder):
    """Mismatch counts computed here: analytic index vs the Cycles colour-coded index."""
    scene_module = importlib.import_module(addon_module.__name__ + ".addon.analytic_scene")
    for obj in scene_module.analytic_objects(bpy.context, for_render=True):
        obj.analytic_surface.tolerance = TOLERANCE
    bpy.context.view_layer.update()
    # The engine's plan of the shown scene, traced by the core here (not the script's path).
    engine = importlib.import_module(addon_module.__name__ + ".addon.engine")
    frame = engine.prepare(bpy.context.evaluated_depsgraph_get(), passes=["index"])
    objects = frame.objects
    index = addon_module.core.render.render(frame.plan).passes["index"]
    colour = cycles_reference.cycles_image(
        bpy, bpy.context.scene, objects, "color", os.path.join(folder, "own.exr")
    )
    cycles = np.where(
        colour[..., 3] > 0.5,
        np.rint(colour[..., 0] * cycles_reference.INDEX_LEVELS).astype(int) - 1,
        -1,
    )
    mismatch = cycles != index
    # A pixel is at a silhouette when one of its 4 neighbours shows something else.
    edge = np.zeros_like(mismatch)
    edge[:, :-1] |= index[:, :-1] != index[:, 1:]
    edge[:, 1:] |= index[:, 1:] != index[:, :-1]
    edge[:-1] |= index[:-1] != index[1:]
    edge[1:] |= index[1:] != index[:-1]
    return dict(
        mismatches=int(mismatch.sum()),
        at_silhouette=int((mismatch & edge).sum()),
        off_silhouette=int((mismatch & ~edge).sum()),
        covered=int((index >= 0).sum()),
    )


def test_compare_cycles_writes_difference_images_and_counts(
    clean_scene, addon_module, extension_zip, tmp_path
):
    bpy = clean_scene
    _tiny_scene(bpy)
    blend = str(tmp_path / "tiny.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend, copy=True)
    out = tmp_path / "out"
    done = subprocess.run(
        [
            sys.executable,
            SCRIPT,
            blend,
            "--out",
            str(out),
            "--tolerance",
            str(TOLERANCE),
            "--zip",
            extension_zip,
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert {"coverage_diff.png", "depth_diff.png", "compare.md", "compare.json"} <= set(
        os.listdir(out)
    )

    # The pictures are PNGs Blender reads, of the render's size.
    for name in ("coverage_diff.png", "depth_diff.png"):
        with open(out / name, "rb") as handle:
            assert handle.read(8) == b"\x89PNG\r\n\x1a\n"
        image = bpy.data.images.load(str(out / name))
        assert tuple(image.size) == (WIDTH, HEIGHT), name
        bpy.data.images.remove(image)

    own = _own_counts(bpy, addon_module, str(tmp_path))
    row = json.loads((out / "compare.json").read_text())[0]
    assert row["tolerance"] == TOLERANCE and row["pixels"] == WIDTH * HEIGHT
    for key in ("mismatches", "at_silhouette", "off_silhouette"):
        assert row[key] == own[key], (key, row, own)
    assert row["covered_analytic"] == own["covered"]
    assert own["off_silhouette"] == 0, own  # mismatches only at silhouettes
    assert own["mismatches"] <= 0.02 * own["covered"]
    assert row["compared"] > 0 and row["depth_max"] < 1e-2 and row["normal_median_deg"] < 3.0

    # compare.md states the same counts in its table row.
    text = (out / "compare.md").read_text()
    cells = [line for line in text.splitlines() if line.startswith("| tolerance")][0]
    numbers = [cell.strip() for cell in cells.strip("|").split("|")]
    assert numbers[1:5] == [
        str(WIDTH * HEIGHT),
        str(own["mismatches"]),
        str(own["at_silhouette"]),
        str(own["off_silhouette"]),
    ], cells

    # The coverage picture colours exactly the mismatching pixels (not grey, not black).
    pixels = addon_module.core.render.images.read_png(str(out / "coverage_diff.png"))[..., :3]
    grey = round(0.45 * 255)
    plain = (pixels == 0).all(axis=-1) | (pixels == grey).all(axis=-1)
    assert int((~plain).sum()) == own["mismatches"]
    assert re.search(r"\[compare\] tolerance 0\.003: \d+ coverage mismatches", done.stdout)
