"""The development harness (harness/): isolation of Blender's user folder, the shared helpers, and
that the copies it replaced do not come back (issue 14)."""

import os
import pathlib
import re
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from harness import blender, catalogue
from harness.geometry import angles_degrees, angles_rad, look_at
from harness.timing import best_seconds, best_time

REPO = pathlib.Path(__file__).resolve().parents[2]


def test_isolation_clears_every_user_override(tmp_path):
    # Regression: render_camera.py and bench_render.py set BLENDER_USER_RESOURCES only, so a
    # developer's BLENDER_USER_SCRIPTS (or another override) still won there. Run in a fresh
    # interpreter: this one may have imported bpy already.
    env = dict(os.environ, PYTHONPATH=str(REPO))
    for name in blender.OVERRIDING_VARS:
        env[name] = str(tmp_path / "developer" / name)
    code = (
        "import json, os\n"
        "from harness import blender\n"
        f"folder = blender.isolate_user_folder({str(tmp_path / 'user')!r})\n"
        "print(json.dumps([folder, os.environ['BLENDER_USER_RESOURCES'],"
        " [n for n in blender.OVERRIDING_VARS if n in os.environ], os.path.isdir(folder)]))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout
    folder, resources, left, made = __import__("json").loads(out)
    assert folder == resources == str(tmp_path / "user")
    assert left == []
    assert made


def test_scene_scripts_start_alike(monkeypatch, capsys):
    # render_camera.py and compare_cycles.py began with the same eight lines (issue 14).
    def parse_args(argv):
        return SimpleNamespace(blend=argv[0] if argv else None, rest=argv)

    monkeypatch.delitem(sys.modules, "bpy", raising=False)
    assert blender.start_scene_script("x.py", [], parse_args) is None
    assert "x.py: error: give the .blend file" in capsys.readouterr().err
    # Inside Blender only the arguments after -- are the script's, and nothing is isolated.
    monkeypatch.setitem(sys.modules, "bpy", object())
    inside, args = blender.start_scene_script("x.py", ["blender", "--", "a.blend"], parse_args)
    assert inside and args.rest == ["a.blend"]


def test_isolation_refuses_after_bpy(monkeypatch):
    monkeypatch.setitem(sys.modules, "bpy", object())
    with pytest.raises(blender.HarnessError, match="bpy was imported"):
        blender.isolate_user_folder()


def test_no_script_isolates_or_builds_by_hand():
    # The copies issue 14 removed: BLENDER_USER_RESOURCES set by hand, extension_build loaded by
    # file path, a script loaded or imported as a library, `tests.` imported from a script.
    patterns = {
        "sets BLENDER_USER_RESOURCES": re.compile(r"environ\[\"BLENDER_USER_RESOURCES\"\]\s*="),
        "loads a file as a module": re.compile(r"spec_from_file_location"),
        "imports the tests": re.compile(r"^\s*(from|import) tests\.", re.M),
    }
    scripts = sorted((REPO / "scripts").glob("*.py"))
    # A script imported by another as a library (render_camera.py by measure_render_memory.py).
    names = "|".join(path.stem for path in scripts)
    patterns["imports another script"] = re.compile(
        rf"^\s*(from ({names}) import|import ({names})\b)", re.M
    )
    patterns["puts tests/ on sys.path"] = re.compile(r"\"tests\"\s*[/,]\s*\"core\"")
    offenders = []
    for path in [*scripts, REPO / "tests/addon/conftest.py"]:
        text = path.read_text()
        offenders += [f"{path.name}: {what}" for what, rx in patterns.items() if rx.search(text)]
    assert offenders == []


def test_angles_are_accurate_near_zero_and_unsigned():
    rng = np.random.default_rng(7)
    a = rng.normal(size=(50, 3))
    tiny = 1e-9
    turned = a + tiny * np.cross(a, rng.normal(size=(50, 3)))
    expected = np.linalg.norm(turned - a, axis=1) / np.linalg.norm(a, axis=1)  # chord ≈ angle
    assert np.allclose(angles_rad(a, turned), expected, rtol=1e-6)
    assert np.all(np.abs(angles_rad(a, -a) - np.pi) < 1e-12)
    assert np.all(angles_degrees(a, -a, unsigned=True) < 1e-9)


def test_look_at_is_a_rotation_looking_at_the_target():
    world_from_camera = np.array(look_at((3.0, -4.0, 2.0), target=(0.5, 0.0, -1.0)))
    linear = world_from_camera[:3, :3]
    assert np.allclose(linear.T @ linear, np.eye(3), atol=1e-15)
    assert np.isclose(np.linalg.det(linear), 1.0)
    view = np.array([0.5, 0.0, -1.0]) - (3.0, -4.0, 2.0)
    assert np.allclose(-linear[:, 2], view / np.linalg.norm(view))


def test_best_time_returns_the_minimum_and_the_last_value():
    calls = []
    seconds, value = best_time(lambda: calls.append(1) or len(calls), repeats=4)
    assert (len(calls), value) == (4, 4) and 0.0 <= seconds < 1.0
    assert best_seconds(lambda: None, 2) >= 0.0


def test_catalogue_gives_fresh_surfaces_and_names_unknown_ones():
    first, second = catalogue.surfaces("sphere")["sphere"], catalogue.surfaces("sphere")["sphere"]
    assert first is not second and first.radius == second.radius == 1.0
    with pytest.raises(ValueError, match="not in the catalogue"):
        catalogue.surfaces("sphere", "no such shape")


def test_catalogue_surface_passes_its_options_to_the_constructor():
    # A variant of a shared shape is the shape with an option (the accuracy report's methods,
    # the stability suite's float32 and Sturm cases): same sizes, the option applied.
    plain = catalogue.surface("torus (1, 0.3)")
    sturm = catalogue.surface("torus (1, 0.3)", solver="sturm")
    assert (sturm.major_radius, sturm.minor_radius) == (plain.major_radius, plain.minor_radius)
    assert sturm.solver == "sturm" and plain.solver != "sturm"
    assert catalogue.surface("sphere", precision="float32").precision == "float32"
    with pytest.raises(ValueError, match="not in the catalogue"):
        catalogue.surface("no such shape", precision="float32")
