"""Every preset of the Formula menu is added at its family's default tolerance, within ~2 s.

The Formula submenu's preset entries call the formula Add operators with ``preset`` set
(test_menu.py); here each one is run as the entry runs it. The time of each Add is printed
(``pytest -s``) and must stay under :data:`MAX_ADD_SECONDS` (the goal is ~2 s on a quiet machine;
the bound leaves room for a busy one), at the tolerance the preset starts from
(``definition.preset_tolerance``). Implicit presets need an implicit tessellation
(``core.tessellation.tessellate`` of an ``ImplicitFormula``); without one they are skipped with
that reason.
"""

import time

import numpy as np
import pytest

#: Upper bound of one preset Add, seconds of wall time (goal: about 2 s).
MAX_ADD_SECONDS = 4.0

IMPLICIT = ["HEART", "BARTH_SEXTIC", "GYROID", "TANGLECUBE", "CHMUTOV", "GENUS2"]
PARAMETRIC = ["ENNEPER", "DINI", "BOY", "BREATHER", "SEASHELL", "KLEIN_FIGURE8", "TORUS_KNOT"]


@pytest.fixture(scope="module")
def timings():
    found = {}
    yield found
    if found:
        print(
            "\npreset Add times (s): "
            + ", ".join(
                f"{name} {seconds:.2f} ({faces} faces)" for name, (seconds, faces) in found.items()
            )
        )


def implicit_tessellation_missing(addon_module):
    core = addon_module.core
    surface = core.ImplicitFormula("x^2 + y^2 + z^2 - 1", bounds=((-1.2,) * 3, (1.2,) * 3))
    try:
        core.tessellation.tessellate(surface, 0.05)
    except ValueError as error:
        if "cannot tessellate" in str(error):
            return str(error)
        raise
    return ""


def test_the_presets_are_issue_12s_list(addon_module):
    presets = addon_module.core.formula.PRESETS
    definition = addon_module.addon.definition
    assert definition.presets_of("IMPLICIT_FORMULA") == IMPLICIT
    assert definition.presets_of("PARAMETRIC_FORMULA") == PARAMETRIC
    assert set(presets) == set(IMPLICIT + PARAMETRIC)


@pytest.mark.parametrize("name", IMPLICIT + PARAMETRIC)
def test_each_preset_is_added_as_its_menu_entry_adds_it(clean_scene, addon_module, name, timings):
    bpy = clean_scene
    core = addon_module.core
    definition = addon_module.addon.definition
    preset = core.formula.PRESETS[name]
    implicit = preset.kind == "IMPLICIT"
    if implicit:
        missing = implicit_tessellation_missing(addon_module)
        if missing:
            pytest.skip(f"no implicit tessellation in the core yet: {missing}")
    family = "IMPLICIT_FORMULA" if implicit else "PARAMETRIC_FORMULA"
    operator = (
        bpy.ops.mesh.analytic_implicit_formula_add
        if implicit
        else bpy.ops.mesh.analytic_parametric_formula_add
    )
    start = time.perf_counter()
    assert operator(preset=name) == {"FINISHED"}
    seconds = time.perf_counter() - start
    obj = bpy.context.object
    props = obj.analytic_surface
    timings[name] = (seconds, props.face_count)
    assert props.family == family and props.status == ""
    assert props.tolerance == pytest.approx(definition.preset_tolerance(name))
    # The stored definition is the preset's.
    _family, values = definition.preset_values(name)
    stored = definition.family_values(family, props)
    assert stored.keys() == values.keys()
    for key, value in values.items():
        if isinstance(value, (str, bool)):
            assert stored[key] == value, key
        elif key == definition.FORMULA_PARAMETERS:
            assert [k for k, _ in stored[key]] == [k for k, _ in value]
            assert np.allclose([v for _, v in stored[key]], [v for _, v in value], rtol=1e-7)
        else:
            assert np.allclose(stored[key], value, rtol=1e-7), key
    # The mesh is within its tolerance of the preset's own core surface (every vertex checked
    # against it: on the parametric surface by its (u, v), on F = 0 by the value of F).
    assert props.face_count == len(obj.data.polygons) > 500
    assert props.max_deviation <= props.get("_allowed_deviation") * (1 + 1e-9)
    surface = preset.surface()
    mesh = obj.data
    points = np.zeros(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", points)
    points = points.reshape(-1, 3).astype(np.float64)
    if not implicit:
        # Corner UVs are (u, v) normalised to the domain (across a seam a corner may carry the
        # other side's value, which is the same point): P at them is the corner's vertex, to
        # the float32 rounding of the UVs and positions Blender stores.
        (u0, u1), (v0, v1) = surface.domain
        uv = np.zeros(len(mesh.loops) * 2, dtype=np.float32)
        mesh.uv_layers[0].data.foreach_get("uv", uv)
        uv = uv.reshape(-1, 2).astype(np.float64)
        corner_verts = np.zeros(len(mesh.loops), dtype=np.int32)
        mesh.loops.foreach_get("vertex_index", corner_verts)
        exact = surface.point(u0 + uv[:, 0] * (u1 - u0), v0 + uv[:, 1] * (v1 - v0))
        gap = np.linalg.norm(exact - points[corner_verts], axis=1)
        assert np.nanmax(gap) < 1e-3 * props.get("_allowed_deviation") / props.tolerance
    else:
        # |F| / |∇F| estimates the distance to F = 0 (to first order); a vertex on a node of
        # the surface (∇F = 0 there, e.g. one of Barth's 65) must have F = 0 exactly.
        gradient = np.linalg.norm(surface.gradient(points), axis=1)
        value = np.abs(surface.value(points))
        with np.errstate(divide="ignore", invalid="ignore"):
            distance = np.where(gradient > 0, value / gradient, np.where(value == 0, 0, np.inf))
        assert distance.max() <= props.get("_allowed_deviation")
    assert seconds < MAX_ADD_SECONDS, f"{name}: {seconds:.2f} s"
