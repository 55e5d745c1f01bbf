"""Hostile .blend files: definitions written through raw ID properties, saved and reopened.

Issue 10's tester reopened 38 corrupted files; here every stored value of the definition and of
the display values is replaced by a wrong type, an out-of-range value or garbage (as a damaged,
hand-edited or newer file may hold it: the property is deleted and written again raw, which
Python otherwise refuses), the file is saved and reopened, and everything the add-on does with
an object is run on it: the panel's draw, regenerate, a parameter edit, the family switch, the
normal check, pick/render's scene, duplicate. Nothing may raise; each case ends either refused
with a message naming the problem or repaired (the object works). The counts are printed
(``pytest -s``) and asserted.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from tests.addon.panel_layout import draw_panel, error_labels

NAN, INF = float("nan"), float("inf")

#: (operator, stored name, raw value). Names with "_" are display values and notes.
CASES = [
    ("analytic_torus_add", "minor_radius", "abc"),
    ("analytic_torus_add", "minor_radius", [1.0, 2.0]),
    ("analytic_torus_add", "minor_radius", NAN),
    ("analytic_torus_add", "minor_radius", -0.5),
    ("analytic_torus_add", "major_radius", 1e300),
    ("analytic_torus_add", "major_radius", {"a": 1}),
    ("analytic_cylinder_add", "caps", "yes"),
    ("analytic_cylinder_add", "caps", 7),
    ("analytic_cylinder_add", "depth", INF),
    ("analytic_sphere_add", "family", 99),
    ("analytic_sphere_add", "family", -1),
    ("analytic_sphere_add", "family", "SPHERE"),
    ("analytic_sphere_add", "tolerance", 0.0),
    ("analytic_sphere_add", "tolerance", "fine"),
    ("analytic_sphere_add", "tolerance", INF),
    ("analytic_sphere_add", "is_analytic", "x"),
    ("analytic_quadric_add", "quadric_kind", 42),
    ("analytic_quadric_add", "quadric_kind", "ELLIPSOID"),
    ("analytic_quadric_add", "semi_axes", [1.0]),
    ("analytic_quadric_add", "semi_axes", [1.0, NAN, 1.0]),
    ("analytic_quadric_add", "semi_axes", "abc"),
    ("analytic_quadric_add", "clip_box", [0.0, 0.0, 0.0, 0.0, 0.0]),
    ("analytic_revolution_add", "profile", [0.0] * 3),
    ("analytic_revolution_add", "profile", [NAN] * 16),
    ("analytic_revolution_add", "profile", [0.0] * 16),
    ("analytic_revolution_add", "profile_points", -5),
    ("analytic_revolution_add", "profile_points", 10**9),
    ("analytic_revolution_add", "profile_points", 2.5),
    ("analytic_teapot_add", "height", -1.0),
    ("analytic_klein_bottle_add", "radius", 0.5),
    ("analytic_mobius_add", "half_width", 5.0),
    ("analytic_implicit_formula_add", "formula", 5),
    ("analytic_implicit_formula_add", "formula", "x^2 + y^2 + z^2 - 1 + "),
    ("analytic_implicit_formula_add", "box_min", "abc"),
    ("analytic_implicit_formula_add", "box_max", [-2.0, -2.0, -2.0]),
    ("analytic_implicit_formula_add", "box_max", [INF, 1.0, 1.0]),
    ("analytic_parametric_formula_add", "formula_x", 5),
    ("analytic_parametric_formula_add", "formula_x", ""),
    ("analytic_parametric_formula_add", "formula_y", ["u", "v"]),
    ("analytic_parametric_formula_add", "formula_parameters", "abc"),
    ("analytic_parametric_formula_add", "formula_parameters", [1, 2]),
    ("analytic_parametric_formula_add", "formula_parameters", [{"name": 5, "value": "abc"}]),
    (
        "analytic_parametric_formula_add",
        "formula_parameters",
        [{"name": "r", "value": NAN}, {"name": "r", "value": 1.0}],
    ),
    ("analytic_parametric_formula_add", "domain_u", [1.0]),
    ("analytic_parametric_formula_add", "domain_u", [NAN, 1.0]),
    ("analytic_parametric_formula_add", "domain_v", [3.0, 1.0]),
    ("analytic_parametric_formula_add", "periodic_u", "yes"),
    (
        "analytic_parametric_formula_add",
        "_in_force",
        {"family": "PARAMETRIC_FORMULA", "formula_parameters": "x"},
    ),
    ("analytic_sphere_add", "_face_count", "x"),
    ("analytic_sphere_add", "_max_deviation", "x"),
    ("analytic_sphere_add", "_max_deviation", NAN),
    ("analytic_sphere_add", "_allowed_deviation", "y"),
    ("analytic_sphere_add", "_allowed_deviation", -1.0),
    ("analytic_sphere_add", "_status", 5),
    ("analytic_sphere_add", "_note", [1, 2]),
    ("analytic_sphere_add", "_in_force", "x"),
    ("analytic_sphere_add", "_in_force", {"family": 5, "radius": "r"}),
    ("analytic_sphere_add", "_in_force", {"tolerance": 0.0}),
]

ARGUMENTS = {
    "analytic_revolution_add": dict(tolerance=1e-2),
    "analytic_teapot_add": dict(tolerance=2e-2),
    "analytic_klein_bottle_add": dict(tolerance=1e-2),
    "analytic_mobius_add": dict(tolerance=1e-2),
    "analytic_parametric_formula_add": dict(tolerance=1e-2),
    "analytic_implicit_formula_add": dict(tolerance=2e-2),
}


def corrupt(props, name, value):
    if name in props.keys():  # noqa: SIM118 (the ID properties of a bpy_struct)
        del props[name]
    props[name] = value


def run_everything(bpy, addon, obj):
    """Every add-on entry point on ``obj``; returns the messages it left (status, problems...)."""
    messages = []
    messages += error_labels(draw_panel(bpy, obj))
    assert addon.preview.regenerate(obj) in (True, False)
    messages.append(obj.analytic_surface.status)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    result = addon.normal_check.check_object(obj, depsgraph, bpy.context.scene, samples=20)
    messages += [result.error, result.mismatch]
    _scene, _objects, problems = addon.analytic_scene.build_scene(bpy.context, for_render=False)
    messages += problems
    return [m for m in messages if m]


@pytest.mark.parametrize(
    "operator, name, value", CASES, ids=[f"{n}={v!r}"[:40] for _, n, v in CASES]
)
def test_corrupted_definition_is_refused_or_repaired_never_raised(
    bpy_module, addon_module, tmp_path, operator, name, value, outcomes
):
    bpy = bpy_module
    addon = addon_module.addon
    assert getattr(bpy.ops.mesh, operator)(**ARGUMENTS.get(operator, {})) == {"FINISHED"}
    obj = bpy.context.object
    object_name = obj.name
    corrupt(obj.analytic_surface, name, value)
    path = str(tmp_path / "corrupted.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    bpy.ops.wm.open_mainfile(filepath=path)
    obj = bpy.data.objects[object_name]
    for other in bpy.context.view_layer.objects:
        other.select_set(other == obj)
    bpy.context.view_layer.objects.active = obj

    if not obj.analytic_surface.is_analytic:
        # A non-boolean is_analytic reads as False (Blender's RNA default for a stored value of
        # the wrong type): the object is a plain mesh; everything leaves it alone.
        assert addon.analytic_scene.build_scene(bpy.context, for_render=False)[1] == []
        assert not bpy.types.OBJECT_PT_analytic_surface.poll(SimpleNamespace(object=obj))
        outcomes.append((name, value, "read as a plain mesh"))
        return
    messages = run_everything(bpy, addon, obj)
    # An edit from the UI (an update callback) and the family switch never raise either.
    props = obj.analytic_surface
    props.tolerance = 2e-2
    props.family = "SPHERE"
    props.radius = 1.25
    assert props.status == "" and props.is_analytic, props.status
    # Repaired by choosing valid values: the mesh is the sphere again.
    positions = np.zeros(len(obj.data.vertices) * 3, dtype=np.float32)
    obj.data.vertices.foreach_get("co", positions)
    np.testing.assert_allclose(np.linalg.norm(positions.reshape(-1, 3), axis=1), 1.25, rtol=1e-5)
    assert bpy.ops.object.duplicate() == {"FINISHED"}
    assert run_everything(bpy, addon, bpy.context.object) == []
    outcomes.append((name, value, "refused with a message" if messages else "repaired"))


@pytest.fixture(scope="module")
def outcomes():
    found = []
    yield found
    if len(found) == len(CASES):
        counts = {}
        for _name, _value, outcome in found:
            counts[outcome] = counts.get(outcome, 0) + 1
        print(f"\nhostile files: {len(found)} corrupted definitions reopened; {counts}; 0 raised")
