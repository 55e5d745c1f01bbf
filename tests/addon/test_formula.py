"""Formula families in Blender (issue 12, item 5): Add, edit, errors, parameters, animation.

The parametric formula family tessellates through the core; the tests use a parametric torus
typed as formulas with a named parameter (fast at tolerance 1e-2). Presets are in
test_formula_presets.py, hostile files in test_formula_hostile.py.
"""

import importlib
from types import SimpleNamespace

import numpy as np
import pytest

from tests.addon.fcurves import fcurve
from tests.addon.panel_layout import Layout, draw_panel

#: A torus of major radius R and minor radius r written as P(u, v).
TORUS = dict(
    formula_x="(R + r*cos(v))*cos(u)", formula_y="(R + r*cos(v))*sin(u)", formula_z="r*sin(v)"
)
TORUS_PARAMETERS = [{"name": "R", "value": 1.0}, {"name": "r", "value": 0.25}]


def _module(addon_module, name):
    return importlib.import_module(f"{addon_module.__name__}.addon.{name}")


def add_torus(bpy, r=0.25, **options):
    """The formula torus (R = 1, minor radius ``r``) added through its operator."""
    parameters = [{"name": "R", "value": 1.0}, {"name": "r", "value": r}]
    result = bpy.ops.mesh.analytic_parametric_formula_add(
        "EXEC_DEFAULT", True, **TORUS, formula_parameters=parameters, tolerance=1e-2, **options
    )
    assert result == {"FINISHED"}
    return bpy.context.object


def positions(obj):
    values = np.zeros(len(obj.data.vertices) * 3, dtype=np.float32)
    obj.data.vertices.foreach_get("co", values)
    return values.reshape(-1, 3).astype(np.float64)


def tube_radius(obj):
    """Largest |z| of the preview: the torus's minor radius, to the tessellation tolerance."""
    return float(np.abs(positions(obj)[:, 2]).max())


def labels(log):
    return [entry[1] for entry in log if entry[0] == "label"]


# -- Add ------------------------------------------------------------------------------------------
def test_add_stores_the_definition_and_previews_the_surface(clean_scene, addon_module):
    bpy = clean_scene
    obj = add_torus(bpy)
    props = obj.analytic_surface
    assert props.is_analytic and props.family == "PARAMETRIC_FORMULA"
    assert (props.formula_x, props.formula_y, props.formula_z) == tuple(TORUS.values())
    assert [(item.name, item.value) for item in props.formula_parameters] == [
        ("R", 1.0),
        ("r", 0.25),
    ]
    assert tuple(props.domain_u) == pytest.approx((0.0, 2 * np.pi))
    assert props.periodic_u and props.periodic_v and props.status == ""
    # The mesh lies on the torus: distance to the tube's centre circle is r within tolerance.
    points = positions(obj)
    rho = np.hypot(points[:, 0], points[:, 1]) - 1.0
    assert np.abs(np.hypot(rho, points[:, 2]) - 0.25).max() <= props.max_deviation + 1e-6
    assert props.face_count == len(obj.data.polygons) > 100
    assert obj.name.startswith("Analytic Parametric Formula")


def test_a_bad_text_in_the_add_operator_is_refused_with_its_position(clean_scene):
    bpy = clean_scene
    before = set(bpy.data.objects), set(bpy.data.meshes)
    with pytest.raises(RuntimeError, match=r"X\(u, v\): unknown function 'sinn' at column 7"):
        bpy.ops.mesh.analytic_parametric_formula_add(formula_x="u + v*sinn(u)")
    with pytest.raises(RuntimeError, match=r"Formula: unknown name 'w' at column 13"):
        bpy.ops.mesh.analytic_implicit_formula_add(formula="x^2 + y^2 + w")
    with pytest.raises(RuntimeError, match=r"Parameters: parameter 1 \('x'\).*variable"):
        bpy.ops.mesh.analytic_implicit_formula_add(formula_parameters=[{"name": "x", "value": 1.0}])
    with pytest.raises(RuntimeError, match=r"Box Max must exceed Box Min on every axis, not on Y"):
        bpy.ops.mesh.analytic_implicit_formula_add(box_min=(-1, 2, -1))
    with pytest.raises(RuntimeError, match=r"Periodic V is True but P\(u, v_max\)"):
        bpy.ops.mesh.analytic_parametric_formula_add(domain_v=(0.0, 3.0))
    assert (set(bpy.data.objects), set(bpy.data.meshes)) == before


def test_the_redo_panel_shows_the_preset_and_the_formula_fields(clean_scene, addon_module):
    bpy = clean_scene
    operators = _module(addon_module, "operators.add")
    family = _module(addon_module, "definition").FAMILIES["PARAMETRIC_FORMULA"]
    data = add_torus(bpy).analytic_surface
    # The redo panel's draw, with the values an operator would hold (same property names).
    operator = SimpleNamespace(
        **{name: getattr(data, name) for name in (*family.parameters, "tolerance")},
        preset="CUSTOM",
        align="WORLD",
        location=(0, 0, 0),
        rotation=(0, 0, 0),
        surface_family="PARAMETRIC_FORMULA",
    )
    log = []
    operator.layout = Layout(log)
    operators.AnalyticAddBase.draw(operator, bpy.context)
    names = [entry[1] for entry in log if entry[0] == "prop"]
    assert names[:8] == [
        "preset",
        "formula_x",
        "formula_y",
        "formula_z",
        "domain_u",
        "domain_v",
        "periodic_u",
        "periodic_v",
    ]
    # Parameters: one name and one value field per parameter, no add/remove outside an object.
    assert names[8:12] == ["name", "value", "name", "value"]
    assert not [entry for entry in log if entry[0] == "operator"]
    items = operators.preset_items("PARAMETRIC_FORMULA")
    assert items[0][0] == "CUSTOM" and len(items) == 8


def test_a_preset_fills_the_fields_once_and_redo_keeps_later_edits(
    clean_scene, addon_module, monkeypatch
):
    """Choosing a preset (menu entry or redo panel) fills the fields and its tolerance; edits
    made afterwards in the redo panel survive the next redo; "Custom" fills nothing."""
    monkeypatch.setitem(_module(addon_module, "definition").PRESET_TOLERANCES, "TANGLECUBE", 0.1)
    operators = _module(addon_module, "operators.add")
    presets = addon_module.core.formula.PRESETS

    class Stand(SimpleNamespace):
        """An operator's properties: what is assigned counts as set, as in Blender."""

        apply_preset = operators.AnalyticAddBase.apply_preset

        def __init__(self, **values):
            super().__init__(**values)
            object.__setattr__(self, "set_names", set())
            object.__setattr__(
                self,
                "properties",
                SimpleNamespace(is_property_set=lambda name: name in self.set_names),
            )

        def __setattr__(self, name, value):
            self.set_names.add(name)
            super().__setattr__(name, value)

    class Items(list):
        def add(self):
            self.append(SimpleNamespace(name="", value=0.0))
            return self[-1]

    definition = _module(addon_module, "definition")
    stand = Stand(
        preset="TANGLECUBE",
        applied_preset="",
        formula="x",
        box_min=(0, 0, 0),
        box_max=(1, 1, 1),
        formula_parameters=Items(),
        tolerance=1e-2,
    )
    stand.apply_preset()
    assert stand.formula == presets["TANGLECUBE"].formulas[0]
    assert tuple(stand.box_max) == presets["TANGLECUBE"].region[1]
    assert [(item.name, item.value) for item in stand.formula_parameters] == [("c", 11.8)]
    assert stand.tolerance == definition.PRESET_TOLERANCES["TANGLECUBE"] == 0.1
    stand.formula = "x^4 + y^4 + z^4 - c"  # edited in the redo panel
    stand.apply_preset()  # the redo: the same preset
    assert stand.formula == "x^4 + y^4 + z^4 - c"
    stand.preset = "CUSTOM"
    stand.apply_preset()
    assert stand.formula == "x^4 + y^4 + z^4 - c"
    stand.preset = "GENUS2"  # another preset: its own tolerance
    stand.apply_preset()
    assert stand.tolerance == definition.FAMILIES["IMPLICIT_FORMULA"].default_tolerance
    stand.tolerance = 3e-2  # chosen in the redo panel: kept
    stand.preset = "GYROID"
    stand.apply_preset()
    assert stand.formula == presets["GYROID"].formulas[0] and stand.tolerance == 3e-2
    # A caller's tolerance is kept too.
    given = Stand(
        preset="CHMUTOV",
        applied_preset="",
        formula="x",
        box_min=(0, 0, 0),
        box_max=(1, 1, 1),
        formula_parameters=Items(),
    )
    given.tolerance = 0.08
    given.apply_preset()
    assert given.tolerance == 0.08


# -- edits in the panel ----------------------------------------------------------------------
def test_a_bad_edit_keeps_the_mesh_shows_the_error_at_its_column_and_undo_works(
    clean_scene, addon_module
):
    bpy = clean_scene
    obj = add_torus(bpy)
    name = obj.name
    bpy.ops.ed.undo_push(message="added")
    props = obj.analytic_surface
    props.formula_z = "0.5*r*sin(v)"  # a valid edit: flatter tube
    assert props.status == "" and tube_radius(obj) == pytest.approx(0.125, abs=3e-3)
    bpy.ops.ed.undo_push(message="flatter")
    mesh_before = positions(obj)
    props.formula_z = "0.5*r*sinn(v)"
    assert props.status.startswith("formula_z: unknown function 'sinn' at column 7")
    assert np.array_equal(positions(obj), mesh_before)  # the last valid surface stays
    # The panel: the message in UI terms, where it is, and the values still in force.
    shown = labels(draw_panel(bpy, obj))
    text = " ".join(shown)
    assert "Z(u, v): unknown function 'sinn' at column 7" in text
    assert "Z(u, v), column 7:" in shown and "0.5*r*▶sinn(v)" in shown
    assert "Z(u, v): 0.5*r*sin(v)" in shown
    # Pick and render see the stored (invalid) definition as a problem, never as a crash.
    _, objects, problems = _module(addon_module, "analytic_scene").build_scene(
        bpy.context, for_render=False
    )
    assert objects == [] and len(problems) == 1 and "sinn" in problems[0]
    bpy.ops.ed.undo_push(message="bad edit")
    bpy.ops.ed.undo()
    obj = bpy.data.objects[name]
    assert obj.analytic_surface.formula_z == "0.5*r*sin(v)"
    assert obj.analytic_surface.status == ""
    assert np.array_equal(positions(obj), mesh_before)
    bpy.ops.ed.undo()
    obj = bpy.data.objects[name]
    assert obj.analytic_surface.formula_z == "r*sin(v)"
    assert tube_radius(obj) == pytest.approx(0.25, abs=3e-3)


def test_parameters_are_added_renamed_removed_and_edited_from_the_panel(clean_scene, addon_module):
    bpy = clean_scene
    obj = add_torus(bpy)
    props = obj.analytic_surface
    log = draw_panel(bpy, obj)
    removes = [
        entry
        for entry in log
        if entry[0] == "operator" and entry[1] == "object.analytic_formula_parameter_remove"
    ]
    assert [entry[2].index for entry in removes] == [0, 1]
    assert ("operator", "object.analytic_formula_parameter_add") in [e[:2] for e in log]
    assert bpy.ops.object.analytic_formula_parameter_add() == {"FINISHED"}
    assert [item.name for item in props.formula_parameters] == ["R", "r", "a"]
    assert props.status == ""  # an unused parameter is harmless
    props.formula_parameters[2].value = 0.1
    props.formula_z = "(r + a)*sin(v)"  # now used: the tube is 0.35 tall
    assert tube_radius(obj) == pytest.approx(0.35, abs=3e-3)
    props.formula_parameters["a"].value = 0.2  # a value edit regenerates
    assert tube_radius(obj) == pytest.approx(0.45, abs=3e-3)
    props.formula_parameters["a"].name = "b"  # the formula no longer finds it
    assert props.status.startswith("formula_z: unknown name 'a' at column 6")
    assert tube_radius(obj) == pytest.approx(0.45, abs=3e-3)
    props.formula_parameters["b"].name = "a"
    assert props.status == ""
    assert bpy.ops.object.analytic_formula_parameter_remove(index=2) == {"FINISHED"}
    assert props.status.startswith("formula_z: unknown name 'a'")
    props.formula_z = "r*sin(v)"
    assert props.status == "" and tube_radius(obj) == pytest.approx(0.25, abs=3e-3)
    # Two parameters with one name are refused, naming the second.
    bpy.ops.object.analytic_formula_parameter_add()
    props.formula_parameters[2].name = "r"
    assert props.status.startswith("formula_parameters: parameter 3 ('r') has the same name")
    assert "Parameters: parameter 3" in " ".join(labels(draw_panel(bpy, obj)))


def test_a_family_switch_to_a_formula_family_uses_its_defaults(clean_scene):
    bpy = clean_scene
    bpy.ops.mesh.analytic_sphere_add(radius=1.0)
    obj = bpy.context.object
    props = obj.analytic_surface
    props.tolerance = 1e-2
    props.family = "IMPLICIT_FORMULA"
    assert props.formula == "x^2 + y^2 + z^2 - 1"
    props.family = "PARAMETRIC_FORMULA"
    assert props.status == "", props.status
    assert tube_radius(obj) == pytest.approx(0.25, abs=3e-3)


# -- animation -------------------------------------------------------------------------------


def test_a_keyed_parameter_moves_the_preview_on_frame_changes(clean_scene, addon_module):
    bpy = clean_scene
    animation = _module(addon_module, "animation")
    obj = add_torus(bpy)
    item = obj.analytic_surface.formula_parameters["r"]
    path = item.path_from_id("value")
    assert path == "analytic_surface.formula_parameters[1].value"
    assert obj.keyframe_insert(path, frame=1)
    item.value = 0.4
    assert obj.keyframe_insert(path, frame=5)
    animation.stats.reset()
    scene = bpy.context.scene
    scene.frame_set(5)  # the mesh shows r = 0.4 already
    assert tube_radius(obj) == pytest.approx(0.4, abs=3e-3)
    scene.frame_set(1)
    assert tube_radius(obj) == pytest.approx(0.25, abs=3e-3)
    scene.frame_set(3)
    middle = float(np.float32(fcurve(obj, path).evaluate(3)))
    assert 0.26 < middle < 0.39 and tube_radius(obj) == pytest.approx(middle, abs=3e-3)
    scene.frame_set(1)  # from the cache
    assert tube_radius(obj) == pytest.approx(0.25, abs=3e-3)
    assert animation.stats.regenerated[obj.name] == 3
    assert animation.stats.tessellated == 2 and animation.stats.cache_hits == 1


def test_a_driven_parameter_follows_its_driver(clean_scene, addon_module):
    bpy = clean_scene
    obj = add_torus(bpy)
    empty = bpy.data.objects.new("Handle", None)
    bpy.context.scene.collection.objects.link(empty)
    empty.location.x = 0.3
    driver = obj.analytic_surface.formula_parameters["r"].driver_add("value").driver
    driver.type = "SCRIPTED"
    variable = driver.variables.new()
    variable.name = "hx"
    variable.targets[0].id = empty
    variable.targets[0].data_path = "location.x"
    driver.expression = "hx"  # a simple expression (no Python run)
    bpy.context.view_layer.update()
    assert tube_radius(obj) == pytest.approx(0.3, abs=3e-3)
    empty.location.x = 0.15
    bpy.context.view_layer.update()
    assert tube_radius(obj) == pytest.approx(0.15, abs=3e-3)


# -- stored in the .blend -------------------------------------------------------------------------
def test_the_definition_is_saved_and_reopened_with_its_keys(clean_scene, addon_module, tmp_path):
    bpy = clean_scene
    animation = _module(addon_module, "animation")
    obj = add_torus(bpy, r=0.2)
    name = obj.name
    path = obj.analytic_surface.formula_parameters["r"].path_from_id("value")
    obj.keyframe_insert(path, frame=1)
    obj.analytic_surface.formula_parameters["r"].value = 0.3
    obj.keyframe_insert(path, frame=9)
    bpy.context.scene.frame_set(1)
    mesh_before = positions(obj)
    file = str(tmp_path / "formula.blend")
    bpy.ops.wm.save_as_mainfile(filepath=file)
    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    animation.stats.reset()
    bpy.ops.wm.open_mainfile(filepath=file)
    obj = bpy.data.objects[name]
    props = obj.analytic_surface
    assert props.family == "PARAMETRIC_FORMULA" and props.formula_x == TORUS["formula_x"]
    assert [(item.name, round(item.value, 6)) for item in props.formula_parameters] == [
        ("R", 1.0),
        ("r", 0.2),
    ]
    assert np.array_equal(positions(obj), mesh_before)
    assert animation.stats.tessellated == 0  # a reopened file is not re-tessellated
    bpy.context.scene.frame_set(9)
    assert tube_radius(obj) == pytest.approx(0.3, abs=3e-3)


# -- pick, render, normal check ----------------------------------------------------------------
def test_pick_the_render_scene_and_the_normal_check_use_the_formula(clean_scene, addon_module):
    bpy = clean_scene
    core = addon_module.core
    obj = add_torus(bpy, location=(0.5, 0.0, 0.2), rotation=(0.3, 0.0, 0.0))
    bpy.context.view_layer.update()
    scene, objects, problems = _module(addon_module, "analytic_scene").build_scene(
        bpy.context, for_render=True
    )
    assert objects == [obj] and problems == []
    rays = core.Rays(
        np.array([[0.5 + 1.0, 0.0, 5.0], [0.5, 0.0, 5.0]]),
        np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]]),
    )
    hits = scene.intersect(rays)
    reference = core.Instance(core.Torus(1.0, 0.25), np.array(obj.matrix_world)).intersect(rays)
    assert hits.hit.tolist() == [True, False] == reference.hit.tolist()
    assert abs(hits.t[0] - reference.t[0]) < 1e-9
    assert np.allclose(hits.normal[0], reference.normal[0], atol=1e-7)
    check = _module(addon_module, "normal_check").check_object(
        obj, bpy.context.evaluated_depsgraph_get(), bpy.context.scene, samples=30
    )
    assert not check.flagged, check.lines()
    assert sum(result.count for result in check.methods.values()) > 0


def test_a_render_of_frame_n_uses_frame_ns_parameter_values(clean_scene, addon_module):
    bpy = clean_scene
    core = addon_module.core
    engine = _module(addon_module, "engine")
    scene = bpy.context.scene
    obj = add_torus(bpy, r=0.2)
    path = obj.analytic_surface.formula_parameters["r"].path_from_id("value")
    obj.keyframe_insert(path, frame=1)
    obj.analytic_surface.formula_parameters["r"].value = 0.45
    obj.keyframe_insert(path, frame=3)
    scene.frame_set(1)
    from mathutils import Vector

    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    camera.location = (0.0, -3.5, 2.5)
    camera.rotation_euler = (-Vector(camera.location)).to_track_quat("-Z", "Y").to_euler()
    scene.camera = camera
    scene.render.resolution_x, scene.render.resolution_y = 40, 30
    scene.render.resolution_percentage = 100
    scene.render.engine = "ANALYTIC"
    engine.reports.clear()
    depths = {}
    fill = engine.AnalyticRenderEngine._fill_band

    def fill_and_read(self, result, rect, *args):
        fill(self, result, rect, *args)
        x, y, w, h = rect
        for render_pass in result.layers[0].passes:
            if render_pass.name == "Depth":
                values = np.array(render_pass.rect, dtype=np.float32).reshape(h, w)
                depths.setdefault(scene.frame_current, np.full((30, 40), np.nan))[
                    y : y + h, x : x + w
                ] = values

    bpy.context.view_layer.use_pass_z = True
    engine.AnalyticRenderEngine._fill_band = fill_and_read
    try:
        for frame in (1, 3):
            scene.frame_set(frame)
            bpy.ops.render.render()
    finally:
        engine.AnalyticRenderEngine._fill_band = fill
    camera_model = _module(addon_module, "analytic_scene").camera_model
    for frame, r in ((1, 0.2), (3, 0.45)):
        scene.frame_set(frame)
        rays = camera_model(scene, camera, bpy.context.evaluated_depsgraph_get()).rays()
        exact = core.Torus(1.0, float(np.float32(r))).intersect(rays).t.reshape(30, 40)[::-1]
        depth = depths[frame]
        hit = np.isfinite(exact)
        assert hit.sum() > 50 and np.array_equal(depth < 1e9, hit), frame
        assert np.abs(depth[hit] - exact[hit]).max() < 1e-5, frame
    assert ((depths[1] < 1e9) != (depths[3] < 1e9)).sum() > 20  # the frames differ


def implicit_formula_object(bpy, formula, box, parameters, location=(0, 0, 0)):
    """An implicit formula object added through its operator."""
    assert bpy.ops.mesh.analytic_implicit_formula_add(
        formula=formula,
        box_min=box[0],
        box_max=box[1],
        tolerance=2e-2,
        formula_parameters=[{"name": k, "value": v} for k, v in parameters.items()],
        location=location,
    ) == {"FINISHED"}
    return bpy.context.object


def test_an_implicit_formula_object_is_picked_and_rendered_from_its_definition(
    clean_scene, addon_module
):
    bpy = clean_scene
    core = addon_module.core
    engine = _module(addon_module, "engine")
    obj = implicit_formula_object(
        bpy,
        "x^2 + y^2 + z^2 - r^2",
        ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0)),
        {"r": 0.75},
        location=(0.2, 0, 0),
    )
    bpy.context.view_layer.update()
    scene, objects, problems = _module(addon_module, "analytic_scene").build_scene(
        bpy.context, for_render=True
    )
    assert objects == [obj] and problems == []
    rng = np.random.default_rng(12)
    origins = rng.uniform(-0.6, 0.6, (200, 3)) + np.array([0.2, 0.0, 4.0])
    directions = np.tile([0.0, 0.0, -1.0], (200, 1)) + rng.uniform(-0.05, 0.05, (200, 3))
    rays = core.Rays(origins, directions)
    hits = scene.intersect(rays)
    reference = core.Instance(core.Sphere(0.75), np.array(obj.matrix_world)).intersect(rays)
    assert hits.hit.sum() > 100 and np.array_equal(hits.hit, reference.hit)
    assert np.abs(hits.t[hits.hit] - reference.t[hits.hit]).max() < 1e-7
    assert np.abs(hits.normal[hits.hit] - reference.normal[hits.hit]).max() < 1e-6
    # The engine's scene of the render holds the same surface.
    render_scene, render_objects, render_problems = engine.build_scene(
        bpy.context.evaluated_depsgraph_get()
    )
    assert [o.name for o in render_objects] == [obj.name] and render_problems == []
    assert np.array_equal(render_scene.intersect(rays).hit, reference.hit)
    # Its preview is the octree's mesh of the sphere, within the tolerance.
    radii = np.linalg.norm(positions(obj), axis=1)
    assert np.abs(radii - 0.75).max() <= obj.analytic_surface.max_deviation + 1e-6
    check = _module(addon_module, "normal_check").check_object(
        obj, bpy.context.evaluated_depsgraph_get(), bpy.context.scene, samples=30
    )
    assert not check.flagged, check.lines()


def test_an_implicit_formula_with_nothing_to_mesh_is_refused(clean_scene, addon_module):
    """F = 0 outside the box: no faces, a report, nothing created. (The genus 2 preset at 2e-2,
    thinner than the octree's first cells, gave an empty mesh too; the octree now halves its
    leaves there, so it meshes.)"""
    bpy = clean_scene
    definition = _module(addon_module, "definition")
    _family, genus2 = definition.preset_values("GENUS2")
    assert len(definition.build_preview("IMPLICIT_FORMULA", genus2, 2e-2).mesh.face_sizes) > 0
    with pytest.raises(RuntimeError, match="no part of the surface was found"):
        bpy.ops.mesh.analytic_implicit_formula_add(formula="x^2 + y^2 + z^2 - 100")
    assert len(bpy.data.objects) == 0 and len(bpy.data.meshes) == 0


def test_a_tolerance_the_shallow_tree_cannot_reach_is_met_at_full_depth(clean_scene, addon_module):
    """The formula family tessellates to level 6 first (fast on singular curves); a tolerance
    that level cannot reach is still met, by the core's deeper tree: a narrow bump on a square."""
    definition = _module(addon_module, "definition")
    core = addon_module.core
    values = dict(
        formula_x="u",
        formula_y="v",
        formula_z="0.2*exp(-(u^2 + v^2)/w^2)",
        domain_u=(-1.0, 1.0),
        domain_v=(-1.0, 1.0),
        periodic_u=False,
        periodic_v=False,
        formula_parameters=(("w", 0.02),),
    )
    surface = definition.surface_from_values("PARAMETRIC_FORMULA", values)
    tolerance = 1e-3
    absolute = tolerance * definition.surface_size(surface)
    shallow = definition.MAX_LEVELS["PARAMETRIC_FORMULA"]
    with pytest.raises(ValueError, match=f"deepest level \\({shallow}\\)"):
        core.tessellation.tessellate(surface, absolute, max_level=shallow)
    built = definition.build_preview("PARAMETRIC_FORMULA", values, tolerance)
    assert built.mesh.max_deviation <= absolute
    assert built.mesh.segments["max_level"] > shallow
