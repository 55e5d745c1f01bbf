"""scripts/demo.py end to end: run it on the zip this session built and check what it writes.

bpy can be imported once per process and this one already has it, so the demo runs in a
subprocess with the same interpreter (``sys.executable``), once for the module. A second
subprocess opens the saved demo.blend with the extension enabled from the demo's own Blender user
folder and reads the definitions back.
"""

import json
import math
import os
import re
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEMO = os.path.join(REPO, "scripts", "demo.py")
MODULE = "bl_ext.user_default.analytic_surfaces"
WIDTH, HEIGHT = 200, 150  # the demo's default camera resolution
TIMEOUT_S = 180

#: Largest angle between the core's exact normal and a flat face of a preview at the default
#: relative tolerance 1e-3, away from edges (measured: 3.8° on both Blender versions; the angle
#: between a chord and the tangent of a circle at sagitta δ/r = 1e-3 is about √(8e-3) rad = 5.1°).
FACE_NORMAL_BOUND_DEG = 6.0

#: Blender 4.2's Scene.ray_cast maps normals by the plain matrix: on the demo's non-uniformly
#: scaled sphere the median angle is about 25° there (1° on 5.2).
BLENDER_42_SCALED_NORMAL_MEDIAN_DEG = 10.0


@pytest.fixture(scope="module")
def demo(extension_zip, tmp_path_factory):
    """(completed process, output folder) of one demo run on the session's zip."""
    out = str(tmp_path_factory.mktemp("demo"))
    proc = subprocess.run(
        [sys.executable, DEMO, "--zip", extension_zip, "--out", out],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=TIMEOUT_S,
    )
    return proc, out


@pytest.fixture(scope="module")
def report(demo):
    proc, out = demo
    assert proc.returncode == 0, f"demo.py failed (exit {proc.returncode}):\n{proc.stdout}"
    with open(os.path.join(out, "report.md"), encoding="utf-8") as fh:
        markdown = fh.read()
    with open(os.path.join(out, "report.json"), encoding="utf-8") as fh:
        data = json.load(fh)
    return markdown, data


def expected_families(addon_module):
    """Every implicit family the add-on offers, quadrics by kind, spelt as in the report's family
    column. (The demo adds the implicit primitives; the parametric and formula families and the
    solids of issue 13 are not in it yet.)"""
    definition = addon_module.addon.definition
    families = [
        identifier.title()
        for identifier, family in definition.FAMILIES.items()
        if identifier != "QUADRIC"
        and not family.parametric
        and not family.formula
        and identifier not in definition.SOLID_FAMILIES
    ]
    return families + ["Quadric " + kind for kind in addon_module.core.QUADRIC_KINDS]


def table_rows(markdown):
    """{object name: [cells]} of the report's per-object table."""
    rows = {}
    for line in markdown.splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if len(cells) == 14 and cells[0] not in ("object", "**all**") and cells[3].isdigit():
            rows[cells[0]] = cells
    return rows


def test_demo_exits_zero_and_says_where_its_files_are(demo):
    proc, out = demo
    assert proc.returncode == 0, f"demo.py failed (exit {proc.returncode}):\n{proc.stdout}"
    for name in ("report.md", "report.json", "normals.png", "demo.blend"):
        path = os.path.join(out, name)
        assert os.path.isfile(path), name
        assert "wrote " + path in proc.stdout
    assert not os.path.exists(os.path.join(out, "demo.blend1"))
    assert "demo.py: error" not in proc.stdout


def test_report_lists_every_primitive_with_core_hits(report, addon_module, blender_version):
    markdown, data = report
    rows = table_rows(markdown)
    families = [re.sub(r", scale \(.*\)$", "", cells[1]) for cells in rows.values()]
    assert sorted(families) == sorted(expected_families(addon_module))
    for name, cells in rows.items():
        assert int(cells[3]) > 0, f"{name}: no core hits"
        assert int(cells[4]) > 0, f"{name}: no Blender hits"
    assert "Blender {}.{}.{}".format(*blender_version) in markdown
    assert "--zip" in markdown and "--out" in markdown  # the command line
    assert "rays per second" in markdown
    # The JSON holds the same numbers as the table.
    assert {row["name"]: str(row["core_hits"]) for row in data["objects"]} == {
        name: cells[3] for name, cells in rows.items()
    }
    assert any(
        row["scale"] != [1.0, 1.0, 1.0] and len(set(row["scale"])) > 1 for row in data["objects"]
    ), "no object with non-uniform scale"


def test_core_and_blender_agree_on_hits_except_at_edges(report):
    _, data = report
    total = data["total"]
    assert total["rays"] == WIDTH * HEIGHT
    assert total["core_hits"] > 0.1 * total["rays"]  # the camera sees the scene
    assert total["disagreements"] <= 0.005 * total["rays"]
    assert total["agreement"] >= 0.995
    assert total["disagreements_off_edges"] == 0
    assert total["far_hits_off_edges"] == 0
    assert total["other_object_hits"] == 0
    for row in data["objects"]:
        assert abs(row["core_hits"] - row["blender_hits"]) <= max(3, 0.02 * row["core_hits"]), row
        assert row["both_hit"] >= 0.97 * row["core_hits"], row


def test_hit_points_normals_and_error_bounds(report, blender_version):
    _, data = report
    for row in data["objects"]:
        name = row["name"]
        # Away from edges Blender's hit lies within the preview's deviation (stretched by grazing
        # incidence) of the exact one; typically well inside it.
        assert row["distance_median"] <= row["preview_deviation"] + 1e-5, name
        assert row["distance_max_off_edges"] <= 10 * row["preview_deviation"] + 1e-4, name
        assert row["face_normal_angle_median_deg"] <= FACE_NORMAL_BOUND_DEG / 2, name
        assert row["face_normal_angle_max_off_edges_deg"] <= FACE_NORMAL_BOUND_DEG, name
        assert 0 < row["core_error_median"] < 1e-9, name
        scaled = len(set(row["scale"])) > 1
        if blender_version[:2] == (4, 2) and scaled:
            # Reported, not hidden: 4.2 returns normals mapped by the plain 3×3 matrix.
            assert row["normal_angle_median_deg"] > BLENDER_42_SCALED_NORMAL_MEDIAN_DEG, name
        else:
            assert row["normal_angle_max_off_edges_deg"] <= FACE_NORMAL_BOUND_DEG, name
            assert math.isclose(
                row["normal_angle_median_deg"], row["face_normal_angle_median_deg"], abs_tol=1e-3
            ), name


def test_normals_png_shows_the_core_hits(report, demo, bpy_module):
    _, data = report
    _, out = demo
    path = os.path.join(out, "normals.png")
    with open(path, "rb") as fh:
        head = fh.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
    size = (int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big"))
    assert size == (WIDTH, HEIGHT)

    import numpy as np

    image = bpy_module.data.images.load(path)
    try:
        assert tuple(image.size) == (WIDTH, HEIGHT)
        pixels = np.zeros(WIDTH * HEIGHT * 4, dtype=np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy_module.data.images.remove(image)
    rgba = pixels.reshape(-1, 4)
    background = rgba[0, :3]  # a corner: the camera frames the objects with a margin
    coloured = np.any(np.abs(rgba[:, :3] - background) > 1.5 / 255, axis=1)
    # A normal's colour 0.5 + 0.5·n can never be the grey background, so every core hit shows.
    assert int(coloured.sum()) == data["total"]["core_hits"]
    assert np.all(rgba[:, 3] == 1.0)


_READ_BLEND = r"""
import importlib, json, sys
import bpy, addon_utils
module = sys.argv[1]
addon_utils.enable(module, default_set=True, handle_error=None)
try:
    assert module in bpy.context.preferences.addons, "extension not enabled"
    definition = importlib.import_module(module + ".addon.definition")
    bpy.ops.wm.open_mainfile(filepath=sys.argv[2])
    scene = bpy.context.scene
    objects = []
    for obj in scene.objects:
        props = getattr(obj, "analytic_surface", None)
        entry = {"name": obj.name, "type": obj.type, "analytic": bool(props and props.is_analytic)}
        if entry["analytic"]:
            values = definition.family_values(props.family, props)
            surface = definition.surface_from_values(props.family, values)
            entry.update(family=props.family, kind=getattr(surface, "kind", None),
                         faces=len(obj.data.polygons))
        objects.append(entry)
    print("RESULT " + json.dumps({"camera": scene.camera.name if scene.camera else None,
                                  "objects": objects}))
finally:
    addon_utils.disable(module, default_set=True)
"""


def test_demo_blend_holds_the_definitions(report, demo):
    _, data = report
    _, out = demo
    env = dict(os.environ)
    env["BLENDER_USER_RESOURCES"] = os.path.join(out, "blender_user")  # where the demo installed
    proc = subprocess.run(
        [sys.executable, "-c", _READ_BLEND, MODULE, os.path.join(out, "demo.blend")],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=TIMEOUT_S,
    )
    assert proc.returncode == 0, proc.stdout
    result = json.loads(proc.stdout.split("RESULT ", 1)[1].splitlines()[0])
    assert result["camera"] == "Camera"
    saved = {entry["name"]: entry for entry in result["objects"] if entry["analytic"]}
    assert sorted(saved) == sorted(row["name"] for row in data["objects"])
    for row in data["objects"]:
        entry = saved[row["name"]]
        assert entry["family"] == row["family"]
        assert entry["kind"] == (row["kind"] or None)
        assert entry["faces"] == row["faces"] > 0


def test_demo_fails_clearly_without_a_zip(tmp_path):
    missing = str(tmp_path / "missing.zip")
    proc = subprocess.run(
        [sys.executable, DEMO, "--zip", missing, "--out", str(tmp_path / "out")],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=TIMEOUT_S,
    )
    assert proc.returncode == 1
    assert "demo.py: error: no extension zip at " + missing in proc.stdout


def test_stored_preview_normals_are_the_exact_ones(report, blender_version):
    _, data = report
    # Float custom normals (4.5+) keep the exact normals to float32 rounding; 4.2's int16 split
    # normals lose up to ~0.03° (measured 5.3e-4 rad).
    bound = 1e-6 if blender_version >= (4, 5, 0) else 1e-3
    errors = [row["stored_normal_error_rad"] for row in data["objects"]]
    assert len(errors) == len(data["objects"]) and max(errors) < bound
    assert data["total"]["stored_normal_error_rad"] == max(errors)
