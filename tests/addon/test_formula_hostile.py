"""A .blend whose stored formula was replaced by a payload opens, shows the error, runs nothing.

Issue 12: "A .blend whose stored formula string was replaced with a payload (written through the
raw property, as a hostile file would) opens, shows the error, and runs nothing." Each payload
is written into the raw ID property of a saved formula object (bypassing the UI and its update
callbacks, as a file written by another program would hold it), the file is reopened with
load_ui off and on, and everything the add-on does with an object is run on it. The proof that
nothing ran: the sentinel file the payload would create never exists, and no module is imported
that the same steps on a clean file did not import.
"""

import importlib
import sys

import numpy as np
import pytest

from tests.addon.panel_layout import draw_panel, error_labels


def _module(addon_module, name):
    return importlib.import_module(f"{addon_module.__name__}.addon.{name}")


#: (stored property, payload template; {sentinel} is the path the payload would create).
PAYLOADS = [
    ("formula", "__import__('os').system('touch {sentinel}')"),
    ("formula", "().__class__.__base__.__subclasses__()"),
    ("formula_x", "__import__('os').system('touch {sentinel}')"),
    ("formula_y", "().__class__.__base__.__subclasses__()"),
    (
        "formula_z",
        "[c for c in ().__class__.__base__.__subclasses__() if c.__name__ == "
        "'catch_warnings'][0]()._module.__builtins__['__import__']('os')"
        ".system('touch {sentinel}')",
    ),
    ("formula_x", "open('{sentinel}', 'w').write('ran')"),
    ("formula_x", "eval(\"__import__('os').system('touch {sentinel}')\")"),
    ("formula_x", "lambda: __import__('os').system('touch {sentinel}')"),
    ("formula_x", "u" + " " * 20_000 + "+ __import__('os')"),  # over the length limit
    ("parameter name", "__import__('os').system('touch {sentinel}')"),
    ("parameter name", "a" * 100_000),
]


def everything(bpy, addon_module, obj):
    """Panel, regenerate, pick/render scenes, normal check, engine scene: (errors, problems)."""
    log = draw_panel(bpy, obj)
    assert _module(addon_module, "preview").regenerate(obj) in (True, False)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    _, _, problems = _module(addon_module, "analytic_scene").build_scene(
        bpy.context, for_render=True
    )
    check = _module(addon_module, "normal_check").check_object(
        obj, depsgraph, bpy.context.scene, samples=10
    )
    _, _, engine_problems = _module(addon_module, "engine").build_scene(depsgraph)
    errors = error_labels(log)
    return errors, problems + engine_problems + [check.error]


def positions(obj):
    values = np.zeros(len(obj.data.vertices) * 3, dtype=np.float32)
    obj.data.vertices.foreach_get("co", values)
    return values


def saved_formula_object(bpy, path, implicit):
    """A formula object (implicit: a sphere of radius r; else a torus), saved to ``path``."""
    if implicit:
        assert bpy.ops.mesh.analytic_implicit_formula_add(
            formula="x^2 + y^2 + z^2 - R^2",
            formula_parameters=[{"name": "R", "value": 1.0}],
            tolerance=2e-2,
        ) == {"FINISHED"}
        bpy.ops.wm.save_as_mainfile(filepath=str(path))
        return bpy.context.object
    assert bpy.ops.mesh.analytic_parametric_formula_add(
        formula_x="(R + r*cos(v))*cos(u)",
        formula_y="(R + r*cos(v))*sin(u)",
        formula_z="r*sin(v)",
        formula_parameters=[{"name": "R", "value": 1.0}, {"name": "r", "value": 0.25}],
        tolerance=1e-2,
    ) == {"FINISHED"}
    obj = bpy.context.object
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return obj


@pytest.mark.parametrize("load_ui", [False, True], ids=["load_ui off", "load_ui on"])
@pytest.mark.parametrize(
    "field, template", PAYLOADS, ids=[f"{field}:{template[:28]}" for field, template in PAYLOADS]
)
def test_a_payload_in_a_saved_file_shows_the_error_and_runs_nothing(
    clean_scene, addon_module, tmp_path, field, template, load_ui
):
    bpy = clean_scene
    sentinel = tmp_path / "SENTINEL"
    payload = template.format(sentinel=sentinel)
    clean, hostile = tmp_path / "clean.blend", tmp_path / "hostile.blend"
    obj = saved_formula_object(bpy, clean, implicit=field == "formula")
    name, mesh_before = obj.name, positions(obj)
    # The payload goes into the raw ID property, as a hostile file holds it: no update runs.
    props = obj.analytic_surface
    if field == "parameter name":
        props.formula_parameters[0]["name"] = payload
    else:
        props[field] = payload
    assert props.status == ""
    bpy.ops.wm.save_as_mainfile(filepath=str(hostile))

    # The same steps on the clean file first: what they import legitimately is imported then.
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    bpy.ops.wm.open_mainfile(filepath=str(clean), load_ui=load_ui)
    assert everything(bpy, addon_module, bpy.data.objects[name]) == ([], [""])
    modules_before = set(sys.modules)

    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    bpy.ops.wm.open_mainfile(filepath=str(hostile), load_ui=load_ui)
    obj = bpy.data.objects[name]
    props = obj.analytic_surface
    stored = (
        props.formula_parameters[0].name if field == "parameter name" else getattr(props, field)
    )
    assert stored == payload  # the file does hold the payload
    # Opened: the error is the status at once (no edit needed), the mesh is the last valid one.
    expected = "formula_parameters: parameter 1" if field == "parameter name" else f"{field}: "
    assert props.status.startswith(expected), props.status
    assert np.array_equal(positions(obj), mesh_before)
    errors, problems = everything(bpy, addon_module, obj)
    assert errors and errors[0].split(":")[0] in (
        "Formula",
        "X(u, v)",
        "Y(u, v)",
        "Z(u, v)",
        "Parameters",
    )
    assert len([p for p in problems if p]) == 3 and all(name in p for p in problems if p)
    assert len(props.status) < 400  # the message quotes at most a part
    # Nothing ran: no sentinel, no module imported that the clean file's steps did not import.
    assert not sentinel.exists()
    assert set(sys.modules) - modules_before == set()
    # Repaired like any refused edit: a valid text brings the surface back.
    if field == "parameter name":
        props.formula_parameters[0].name = "R"
    else:
        setattr(
            props,
            field,
            {
                "formula": "x^2 + y^2 + z^2 - R^2",
                "formula_x": "(R + r*cos(v))*cos(u)",
                "formula_y": "(R + r*cos(v))*sin(u)",
                "formula_z": "r*sin(v)",
            }[field],
        )
    assert props.status == "" and np.array_equal(positions(obj), mesh_before)
