"""scripts/check_normals.py: the normal check as a pipeline guard, run in a subprocess.

bpy can be imported once per process, so each run is ``sys.executable scripts/check_normals.py``
on a .blend this test saves, installing the zip the session built (``--zip``). The verdicts are
the known, measured ones:

- a uniformly scaled sphere and torus: clean on every version (exit 0);
- a non-uniformly scaled sphere: Blender 4.2's ``Scene.ray_cast`` maps normals by the plain
  matrix, flagged there (exit 1); 5.2 uses the inverse transpose, clean;
- a twisted torus (Simple Deform): on 4.5+ the preview's float custom normals stay undeformed,
  ``mesh`` is flagged with the cause named (exit 1); 4.2's int16 normals follow it, clean.
"""

import os
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(REPO, "scripts", "check_normals.py")


def _run(*args):
    completed = subprocess.run(
        [sys.executable, SCRIPT] + [str(a) for a in args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    return completed.returncode, completed.stdout + completed.stderr


def _save(bpy, path, kind):
    """Build the case's scene with the Add operators and save it; returns the object names."""
    if kind == "clean":
        bpy.ops.mesh.analytic_sphere_add(
            radius=1.0, location=(0.5, -1.0, 2.0), rotation=(0.3, 0.2, 0.1)
        )
        bpy.context.object.scale = (2.0, 2.0, 2.0)
        bpy.ops.mesh.analytic_torus_add(major_radius=1.0, minor_radius=0.3, location=(4, 0, 0))
    elif kind == "non_uniform":
        bpy.ops.mesh.analytic_sphere_add(radius=1.0, rotation=(0.3, 0.2, 0.1))
        bpy.context.object.scale = (3.0, 1.0, 0.5)
    elif kind == "twisted":
        bpy.ops.mesh.analytic_torus_add(major_radius=1.0, minor_radius=0.3)
        obj = bpy.context.object
        obj.analytic_surface.tolerance = 2e-4
        modifier = obj.modifiers.new("SD", "SIMPLE_DEFORM")
        modifier.deform_method, modifier.deform_axis, modifier.angle = "TWIST", "Z", 1.0
    names = [obj.name for obj in bpy.context.scene.objects]
    bpy.ops.wm.save_as_mainfile(filepath=str(path), check_existing=False)
    return names


@pytest.mark.parametrize("kind", ["clean", "non_uniform", "twisted"])
def test_script_verdicts(bpy_module, extension_zip, blender_version, tmp_path, kind):
    path = tmp_path / (kind + ".blend")
    names = _save(bpy_module, path, kind)
    float_normals = blender_version >= (4, 5, 0)  # Blender stores float custom normals
    expected_flag = {"clean": False, "non_uniform": not float_normals, "twisted": float_normals}[
        kind
    ]
    code, output = _run(path, "--all", "--zip", extension_zip, "--samples", 120)
    print(output)
    assert code == (1 if expected_flag else 0), output
    for name in names:
        assert name + ": expected tessellation error" in output
    for method in ("mesh", "ray_cast", "naive"):
        assert "  " + method in output
    if kind == "non_uniform" and expected_flag:
        assert [line for line in output.splitlines() if "ray_cast" in line and "FLAGGED" in line]
    if kind == "twisted" and expected_flag:
        assert [line for line in output.splitlines() if "mesh" in line and "FLAGGED" in line]
        assert "note: Blender kept the preview's float custom normals" in output
    assert ("FLAGGED: 1 of 1 object(s)" in output) == expected_flag


def test_selected_objects_only_unless_all(bpy_module, extension_zip, tmp_path):
    bpy = bpy_module
    bpy.ops.mesh.analytic_sphere_add(radius=1.0, location=(-3, 0, 0))
    flagged_on_4_2 = bpy.context.object
    flagged_on_4_2.scale = (3.0, 1.0, 0.5)
    bpy.ops.mesh.analytic_torus_add(location=(3, 0, 0))  # the active, selected one
    flagged_on_4_2.select_set(False)
    path = tmp_path / "selection.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path), check_existing=False)
    code, output = _run(path, "--zip", extension_zip, "--samples", 60)
    assert code == 0, output
    assert "Torus: expected" in output and "Sphere: expected" not in output
    code, output = _run(path, "--all", "--zip", extension_zip, "--samples", 60)
    assert "Torus: expected" in output and "Sphere: expected" in output


def test_errors_exit_2(bpy_module, extension_zip, tmp_path):
    code, output = _run(tmp_path / "missing.blend", "--zip", extension_zip)
    assert code == 2 and "no .blend file" in output
    bpy_module.ops.mesh.primitive_cube_add()
    path = tmp_path / "plain.blend"
    bpy_module.ops.wm.save_as_mainfile(filepath=str(path), check_existing=False)
    code, output = _run(path, "--zip", extension_zip)
    assert code == 2 and "no analytic objects" in output
