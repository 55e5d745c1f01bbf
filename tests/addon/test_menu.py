"""addon/menu.py: Add › Analytic Surface lists the Add operators, implicit then parametric, then
the Formula submenu (the formula operators and every preset).

Menus are not drawn in background mode, so ``draw`` is called with a layout stand-in that records
what it is asked to show (the same calls Blender's UILayout receives).
"""

from types import SimpleNamespace

import pytest

EXPECTED_ENTRIES = [
    ("mesh.analytic_sphere_add", "Sphere"),
    ("mesh.analytic_plane_add", "Plane"),
    ("mesh.analytic_box_add", "Box"),  # issue 13: Box after Plane, Disc after it,
    ("mesh.analytic_disc_add", "Disc"),  # as Blender lists Plane, Cube, Circle
    ("mesh.analytic_cylinder_add", "Cylinder"),
    ("mesh.analytic_cone_add", "Cone"),
    ("mesh.analytic_torus_add", "Torus"),
    ("mesh.analytic_quadric_add", "Quadric"),
    ("mesh.analytic_superellipsoid_add", "Superellipsoid"),
    ("mesh.analytic_supertoroid_add", "Supertoroid"),
]

#: After a separator and a "Parametric" heading: the parametric families.
PARAMETRIC_ENTRIES = [
    ("mesh.analytic_parametric_sphere_add", "Parametric Sphere"),
    ("mesh.analytic_parametric_torus_add", "Parametric Torus"),
    ("mesh.analytic_revolution_add", "Revolution"),
    ("mesh.analytic_teapot_add", "Teapot"),
    ("mesh.analytic_mobius_add", "Möbius Strip"),
    ("mesh.analytic_klein_bottle_add", "Klein Bottle"),
]

#: Last, after a separator: the Analytic Boolean of the selection (issue 13).
BOOLEAN_ENTRY = ("object.analytic_boolean_add", "Boolean")

#: Issue 10: pick and the camera render add nothing, so they left the Add menu: the pick is in
#: Object › Snap (it places the 3D cursor), the render in the top bar's Render menu (issue 11:
#: Render with Analytic, through the engine as Render Image).
ELSEWHERE = [
    ("VIEW3D_MT_snap", "draw_snap_menu_entry", "view3d.analytic_pick"),
    ("TOPBAR_MT_render", "draw_render_menu_entry", "render.analytic_render"),
]


class RecordingLayout:
    """Stand-in for bpy.types.UILayout recording operator() and menu() calls.

    ``items`` records everything in drawing order: ("operator", idname), ("separator",) and
    ("label", text).
    """

    def __init__(self):
        self.operators = []
        self.menus = []
        self.items = []
        self.entries = []
        self.operator_context = "EXEC_REGION_WIN"

    def operator(self, idname, text="", icon="NONE", **_):
        self.operators.append((idname, text, icon))
        self.items.append(("operator", idname))
        entry = SimpleNamespace()
        self.entries.append(entry)
        return entry  # what Blender returns: the operator's properties, set per entry

    def menu(self, idname, text="", icon="NONE", **_):
        self.menus.append((idname, icon))
        self.items.append(("menu", idname))

    def separator(self, **_):
        self.items.append(("separator",))

    def label(self, text="", icon="NONE", **_):
        self.items.append(("label", text))


def test_submenu_lists_the_operators(bpy_module, addon_module):
    menu_class = bpy_module.types.VIEW3D_MT_analytic_surface_add
    assert menu_class.bl_label == "Analytic Surface"
    layout = RecordingLayout()
    menu_class.draw(SimpleNamespace(layout=layout), bpy_module.context)
    assert [(idname, text) for idname, text, _ in layout.operators] == (
        EXPECTED_ENTRIES + PARAMETRIC_ENTRIES + [BOOLEAN_ENTRY]
    )
    # Implicit entries, separator, "Parametric" heading, parametric entries, then the Formula
    # submenu after a separator, then the Boolean after another; nothing else.
    operator = lambda entries: [("operator", idname) for idname, _ in entries]  # noqa: E731
    assert layout.items == (
        operator(EXPECTED_ENTRIES)
        + [("separator",), ("label", "Parametric")]
        + operator(PARAMETRIC_ENTRIES)
        + [("separator",), ("menu", "VIEW3D_MT_analytic_formula_add")]
        + [("separator",), ("operator", BOOLEAN_ENTRY[0])]
    )
    assert all(icon != "NONE" for _, _, icon in layout.operators)
    # Entries open the redo panel like Blender's own primitives.
    assert layout.operator_context == "INVOKE_REGION_WIN"


@pytest.mark.parametrize("menu_name, function_name, idname", ELSEWHERE)
def test_pick_and_render_sit_where_they_belong(
    bpy_module, addon_module, menu_name, function_name, idname
):
    function = getattr(addon_module.addon.menu, function_name)
    draw_funcs = getattr(bpy_module.types, menu_name).draw._draw_funcs
    assert sum(f is function for f in draw_funcs) == 1
    layout = RecordingLayout()
    function(SimpleNamespace(layout=layout), bpy_module.context)
    assert layout.items == [("separator",), ("operator", idname)]
    assert layout.operator_context.startswith("INVOKE")
    assert hasattr(getattr(bpy_module.ops, idname.split(".")[0]), idname.split(".")[1])


def test_listed_operators_exist_and_poll_in_object_mode(bpy_module, addon_module):
    for idname, _ in EXPECTED_ENTRIES + PARAMETRIC_ENTRIES:
        category, name = idname.split(".")
        operator = getattr(getattr(bpy_module.ops, category), name)
        assert operator.poll(), idname


def test_add_menu_opens_the_submenu(bpy_module, addon_module):
    """VIEW3D_MT_add has our entry appended once, and it opens the submenu."""
    draw_funcs = bpy_module.types.VIEW3D_MT_add.draw._draw_funcs
    entries = [f for f in draw_funcs if f is addon_module.addon.menu.draw_add_menu_entry]
    assert len(entries) == 1
    layout = RecordingLayout()
    entries[0](SimpleNamespace(layout=layout), bpy_module.context)
    assert [idname for idname, _ in layout.menus] == ["VIEW3D_MT_analytic_surface_add"]
    # Issue 10: set apart from Blender's own groups by a separator, as they are from each other.
    assert layout.items[0] == ("separator",)


#: The Formula submenu's presets, by heading (issue 12's list).
IMPLICIT_PRESETS = ["Heart", "Barth Sextic", "Gyroid", "Tanglecube", "Chmutov Sextic", "Genus 2"]
PARAMETRIC_PRESETS = [
    "Enneper",
    "Dini",
    "Boy's Surface",
    "Breather",
    "Seashell",
    "Figure-8 Klein Bottle",
    "Torus Knot",
]


def test_formula_submenu_lists_the_formula_operators_and_every_preset(bpy_module, addon_module):
    menu_class = bpy_module.types.VIEW3D_MT_analytic_formula_add
    assert menu_class.bl_label == "Formula"
    layout = RecordingLayout()
    menu_class.draw(SimpleNamespace(layout=layout), bpy_module.context)
    implicit, parametric = (
        "mesh.analytic_implicit_formula_add",
        "mesh.analytic_parametric_formula_add",
    )
    assert layout.operators[:2] == [
        (implicit, "Implicit Formula", "META_BALL"),
        (parametric, "Parametric Formula", "SURFACE_NSURFACE"),
    ]
    assert [(idname, text) for idname, text, _ in layout.operators[2:]] == (
        [(implicit, label) for label in IMPLICIT_PRESETS]
        + [(parametric, label) for label in PARAMETRIC_PRESETS]
    )
    # The two plain entries set no preset (Custom); every preset entry sets its own.
    presets = addon_module.core.formula.PRESETS
    assert [vars(entry) for entry in layout.entries[:2]] == [{}, {}]
    assert [presets[entry.preset].label for entry in layout.entries[2:]] == (
        IMPLICIT_PRESETS + PARAMETRIC_PRESETS
    )
    headings = [item for item in layout.items if item[0] == "label"]
    assert headings == [("label", "Implicit Presets"), ("label", "Parametric Presets")]
    assert layout.operator_context == "INVOKE_REGION_WIN"
    for idname in (implicit, parametric):
        category, name = idname.split(".")
        assert getattr(getattr(bpy_module.ops, category), name).poll(), idname
