"""addon/'s layers (issue 14): the module map, the bpy-free modules, one home per helper and limit.

The structural checks read the source (``ast``), so they fail on the file that breaks the rule;
the behavioural ones run the bpy-free helpers of the installed extension.
"""

import ast
import importlib
import os
import pathlib
import re

import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ADDON = os.path.join(REPO, "addon")

#: Modules of addon/ that must not import Blender (directly or through another addon module).
PURE_MODULES = {"limits", "definition", "normal_geometry", "normal_report", "render_output"}

BLENDER_MODULES = {"bpy", "bpy_extras", "mathutils", "addon_utils"}


def _modules():
    """Module names of addon/ relative to it ("engine", "operators.pick"), without __init__."""
    names = []
    for folder, _dirs, files in os.walk(ADDON):
        for file in files:
            if file.endswith(".py"):
                relative = os.path.relpath(os.path.join(folder, file), ADDON)[:-3]
                name = relative.replace(os.sep, ".")
                if name != "__init__":
                    names.append(name.removesuffix(".__init__"))
    return sorted(names)


def _tree(name):
    path = os.path.join(ADDON, *name.split("."))
    path = path + ".py" if os.path.exists(path + ".py") else os.path.join(path, "__init__.py")
    with open(path, encoding="utf-8") as file:
        return ast.parse(file.read(), path)


def _imports(name):
    """(absolute module names, addon modules) imported anywhere in module ``name``."""
    absolute, local = set(), set()
    package = name.split(".")[:-1]
    for node in ast.walk(_tree(name)):
        if isinstance(node, ast.Import):
            absolute.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                absolute.add(node.module.split(".")[0])
                continue
            base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
            if node.level > len(package) + 1:
                continue  # ``from .. import core``: outside addon/
            if node.module:
                local.add(".".join([*base, node.module]))
            else:
                local.update(".".join([*base, alias.name]) for alias in node.names)
    return absolute, local


def _module_map():
    """Module names listed in addon/__init__.py's docstring map (first word of a line)."""
    doc = ast.get_docstring(_tree("__init__"))
    section = doc.split("Modules\n-------", 1)[1]
    return sorted(set(re.findall(r"^([a-z_.]+) {2,}\S", section, re.MULTILINE)))


def test_module_map_lists_every_module_of_addon():
    assert _module_map() == _modules()


def test_pure_modules_never_reach_blender():
    known = set(_modules())
    for name in sorted(PURE_MODULES):
        absolute, local = _imports(name)
        assert not absolute & BLENDER_MODULES, (
            f"addon/{name}.py imports {absolute & BLENDER_MODULES}"
        )
        outside = {module for module in local if module in known} - PURE_MODULES
        assert not outside, f"addon/{name}.py imports add-on modules that use bpy: {outside}"


def test_module_map_says_which_modules_are_pure():
    doc = ast.get_docstring(_tree("__init__"))
    pure_section = doc.split("Pure layer", 1)[1].split("\n\n", 2)[1]
    listed = set(re.findall(r"^([a-z_.]+) {2,}\S", pure_section, re.MULTILINE))
    assert listed == PURE_MODULES


def _sources():
    for name in _modules():
        path = os.path.join(ADDON, *name.split("."))
        path = path + ".py" if os.path.exists(path + ".py") else os.path.join(path, "__init__.py")
        with open(path, encoding="utf-8") as file:
            yield name, file.read()


def test_one_matrix_conversion_and_one_angle_helper():
    """Copies removed by issue 14 stay removed: mathutils.Matrix → array in world_surface only,
    the angle between normals in normal_geometry only, the inverse transpose left to core.Affine."""
    matrix = [name for name, text in _sources() if "list(row) for row in" in text]
    angles = [name for name, text in _sources() if "arctan2(" in text]
    inverse = [name for name, text in _sources() if re.search(r"linalg\.inv\([^)]*\)\.T", text)]
    assert (matrix, angles, inverse) == (["world_surface"], ["normal_geometry"], [])


def test_app_handlers_are_added_and_removed_in_one_place():
    """The copies of the add-once/remove-if-there loop (animation, boolean, edit_guard) stay in
    handlers.py: no other module appends to or removes from a handler list itself."""
    by_hand = re.compile(r"handlers(\.\w+)?\.(append|remove)\(")
    assert [name for name, text in _sources() if by_hand.search(text)] == ["handlers"]


def test_limits_are_defined_only_in_limits():
    """Upper-case names holding numbers are assigned in addon/limits.py and nowhere else among
    the modules that used to hold them (definition, normal_check)."""
    limits = {
        target.id
        for node in _tree("limits").body
        if isinstance(node, ast.Assign)
        for target in node.targets
        if isinstance(target, ast.Name)
    }
    assert {"MAX_LENGTH", "COEFFICIENT_RELATIVE_ZERO", "ANGLE_FLOOR_DEGREES"} <= limits
    for name in ("definition", "normal_check"):
        assigned = {
            target.id
            for node in _tree(name).body
            if isinstance(node, ast.Assign)
            for target in node.targets
            if isinstance(target, ast.Name)
        }
        assert not assigned & limits, f"addon/{name}.py redefines {assigned & limits}"


def test_no_dead_import_fallback_in_analytic_scene():
    tree = _tree("analytic_scene")
    handlers = [
        node
        for node in ast.walk(tree)
        if isinstance(node, ast.ExceptHandler)
        and isinstance(node.type, ast.Name)
        and node.type.id == "ImportError"
    ]
    assert handlers == []


def test_cycles_reference_is_development_material():
    assert not os.path.exists(os.path.join(ADDON, "cycles_reference.py"))
    from harness import cycles_reference

    assert cycles_reference.INDEX_LEVELS == 256.0


@pytest.fixture
def pure(addon_module):
    def load(name):
        return importlib.import_module(f"{addon_module.__name__}.addon.{name}")

    return load


def test_handlers_are_added_once_and_removed_where_they_are(pure):
    handlers = pure("handlers")
    first, second = [], [print]
    handlers.add_handlers([(first, len), (first, len), (second, print)])
    assert first == [len] and second == [print]
    handlers.remove_handlers([(first, len), (second, len)])
    assert first == [] and second == [print]


def test_re_exported_limits_are_the_limits(pure):
    limits = pure("limits")
    assert pure("definition").MAX_LENGTH is limits.MAX_LENGTH
    assert pure("normal_check").DEFAULT_SAMPLES is limits.DEFAULT_SAMPLES
    assert pure("normal_check").SHADING_WARNING is pure("normal_report").SHADING_WARNING


def test_light_defaults_come_from_the_core(pure, addon_module, bpy_module):
    """A point light has no spot settings in Blender: the engine takes the core Light's defaults
    (defined once, in core/render/lights.py), not a copy of them."""
    bpy = bpy_module
    light = addon_module.core.render.Light
    engine = pure("engine")
    source = pathlib.Path(engine.__file__).read_text(encoding="utf-8")
    assert "0.15" not in source and "np.pi / 4" not in source
    obj = bpy.data.objects.new("Point", bpy.data.lights.new("Point", "POINT"))
    bpy.context.scene.collection.objects.link(obj)
    made = engine.light_of(obj, bpy.context.evaluated_depsgraph_get())
    assert (made.spot_blend, made.spot_size) == (light.spot_blend, light.spot_size)


def test_angles_degrees_is_accurate_near_zero_and_straight(pure):
    angles = pure("normal_geometry").angles_degrees
    tiny = 1e-9
    a = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 2.0], [1.0, 1.0, 0.0]])
    b = np.array([[np.cos(tiny), np.sin(tiny), 0.0], [0.0, 0.0, -5.0], [0.0, 3.0, 0.0]])
    result = angles(a, b)
    # arccos of the normalised dot product would give 0 for the first row (cos 1e-9 rounds to 1).
    assert result[0] == pytest.approx(np.degrees(tiny), rel=1e-12)
    assert result[1:] == pytest.approx([180.0, 45.0], abs=1e-12)


def test_face_normals_of_a_square_and_a_triangle(pure):
    geometry = pure("normal_geometry")
    positions = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0], [0, 0, 3]], dtype=float)
    corner_vert = np.array([0, 1, 2, 3, 0, 4, 1])
    loop_start, loop_total = np.array([0, 4]), np.array([4, 3])
    normals = geometry.face_normals(
        positions, corner_vert, loop_start, loop_total, np.array([0, 1])
    )
    # Newell's normal is twice the face's area along the right-hand normal of its corner order:
    # the square (area 4) gives (0, 0, 8); the triangle 0, 4, 1 in the XZ plane (area 3), (0, 6, 0).
    assert normals == pytest.approx(np.array([[0.0, 0.0, 8.0], [0.0, 6.0, 0.0]]))


def test_verdict_flags_only_past_the_expected_error_plus_the_floor(pure):
    report, limits = pure("normal_report"), pure("limits")
    floor = limits.ANGLE_FLOOR_DEGREES
    expected = np.array([1.0, 2.0])
    within = report.verdict(expected + 0.5 * floor, expected)
    beyond = report.verdict(expected + np.array([0.0, 2.0 * floor]), expected)
    reference = report.verdict(expected + 10.0, expected, flag=False)
    assert (within.flagged, beyond.flagged, reference.flagged) == (False, True, False)
    assert beyond.max == pytest.approx(2.0 + 2.0 * floor) and beyond.expected == 2.0
    assert report.verdict(np.array([]), np.array([])).count == 0


def test_package_attributes_name_the_modules_themselves(addon_module):
    """Importing the operators' package must not rebind ``addon.normal_check`` (the check) to its
    operator module, as ``from .operators import normal_check`` in addon/__init__.py once did."""
    addon = addon_module.addon
    assert hasattr(addon.normal_check, "check_object")
    assert addon.operators.normal_check.__name__.endswith(".addon.operators.normal_check")
    assert hasattr(addon.operators.normal_check, "OBJECT_OT_analytic_check_normals")
