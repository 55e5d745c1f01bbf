"""addon/panel.py: the Object properties panel shows the current family's definition.

Panels are not drawn in background mode, so ``draw`` runs with a layout stand-in that records
the properties and labels it is asked to show.
"""

from types import SimpleNamespace

import pytest


class RecordingLayout:
    """Stand-in for bpy.types.UILayout: records prop(), label() and operator() calls of it and
    its columns.

    A prop entry is ("prop", name, layout, keyword arguments such as index and text); an
    operator entry is ("operator", bl_idname, keyword arguments such as text and icon).
    """

    def __init__(self, log=None, enabled=True):
        self.log = [] if log is None else log
        self.enabled = enabled
        self.active = True
        self.use_property_split = False
        self.use_property_decorate = False

    def column(self, **_):
        return RecordingLayout(self.log)

    def row(self, **_):
        return RecordingLayout(self.log)

    def box(self):
        box = RecordingLayout(self.log)
        self.log.append(("box", box))
        return box

    def separator(self, **_):
        self.log.append(("separator",))

    def prop(self, data, name, **options):
        self.log.append(("prop", name, self, options))

    def label(self, text="", icon="NONE"):
        self.log.append(("label", text, icon))

    def operator(self, operator, **options):
        self.log.append(("operator", operator, options))
        return SimpleNamespace()  # operator properties could be set on it


def draw_panel(bpy, obj):
    layout = RecordingLayout()
    bpy.types.OBJECT_PT_analytic_surface.draw(
        SimpleNamespace(layout=layout), SimpleNamespace(object=obj)
    )
    return layout.log


def shown_properties(log):
    """Property names in drawing order, a vector drawn field by field counted once."""
    names = [entry[1] for entry in log if entry[0] == "prop"]
    return [name for index, name in enumerate(names) if index == 0 or names[index - 1] != name]


def labels(log, icon=None):
    return [entry[1] for entry in log if entry[0] == "label" and icon in (None, entry[2])]


@pytest.fixture
def panel(bpy_module, addon_module):
    cls = bpy_module.types.OBJECT_PT_analytic_surface
    assert (cls.bl_space_type, cls.bl_region_type, cls.bl_context) == (
        "PROPERTIES",
        "WINDOW",
        "object",
    )
    return cls


def test_panel_polls_only_for_analytic_objects(bpy_module, panel):
    bpy_module.ops.mesh.primitive_cube_add()
    cube = bpy_module.context.object
    bpy_module.ops.mesh.analytic_sphere_add()
    sphere = bpy_module.context.object
    assert panel.poll(SimpleNamespace(object=sphere))
    assert not panel.poll(SimpleNamespace(object=cube))
    assert not panel.poll(SimpleNamespace(object=None))


CUTS = ["sweep_angle", "height_range"]


@pytest.mark.parametrize(
    "operator_name, arguments, parameters",
    [
        # Sphere, Cylinder, Cone and Torus end with their cuts (issue 13, partial shapes).
        ("analytic_sphere_add", {}, ["radius", *CUTS]),
        ("analytic_plane_add", {}, ["size"]),
        ("analytic_cylinder_add", {}, ["radius", "depth", "caps", *CUTS]),
        ("analytic_cone_add", {}, ["radius1", "radius2", "depth", "caps", *CUTS]),
        ("analytic_torus_add", {}, ["major_radius", "minor_radius", *CUTS]),
        (
            "analytic_quadric_add",
            dict(quadric_kind="HYPERBOLOID_ONE_SHEET"),
            ["quadric_kind", "semi_axes", "clip_box"],
        ),
        ("analytic_quadric_add", dict(quadric_kind="ELLIPSOID"), ["quadric_kind", "semi_axes"]),
        (
            "analytic_quadric_add",
            dict(quadric_kind="COEFFICIENTS"),
            [
                "quadric_kind",
                "quadric_diagonal",
                "quadric_off_diagonal",
                "quadric_linear",
                "quadric_constant",
                "clip_box",
            ],
        ),
    ],
)
def test_panel_shows_the_family_parameters_and_the_preview_figures(
    bpy_module, panel, operator_name, arguments, parameters
):
    getattr(bpy_module.ops.mesh, operator_name)(**arguments)
    obj = bpy_module.context.object
    log = draw_panel(bpy_module, obj)
    assert shown_properties(log) == ["family"] + parameters + ["tolerance", "face_count"]
    rna_properties = obj.analytic_surface.bl_rna.properties
    assert all(name in rna_properties for name in shown_properties(log))
    figures = [entry[2] for entry in log if entry[0] == "prop" and entry[1] == "face_count"]
    assert figures[0].enabled is False  # display only
    assert not labels(log, "ERROR")  # no error shown
    assert_figures_in_the_same_terms(log, obj)


def assert_figures_in_the_same_terms(log, obj):
    """Issue 10: the deviation (metres) sat beside a relative tolerance, so it looked exceeded.
    Now both in metres, then both relative, and the deviation within what is allowed."""
    props = obj.analytic_surface
    deviation, allowed = [
        text for text in labels(log) if text.startswith(("Deviation ", "Relative "))
    ]
    assert deviation.startswith("Deviation ") and " allowed" in deviation
    assert allowed.startswith("Relative ") and f"of tolerance {props.tolerance:g}" in allowed
    relative = float(allowed.split()[1])
    assert 0.0 <= relative <= props.tolerance


def message_lines(log, icon="ERROR"):
    """The wrapped lines of the box whose first line has ``icon``, joined again."""
    lines, inside = [], False
    for entry in log:
        if entry[0] == "box":
            inside = False
        elif entry[0] == "label" and entry[2] == icon and not lines:
            inside = True
            lines.append(entry[1])
        elif inside and entry[0] == "label" and entry[2] == "BLANK1":
            lines.append(entry[1])
        elif inside and entry[0] != "label":
            inside = False
    return lines


def test_panel_shows_the_status_of_an_invalid_edit(bpy_module, panel):
    """Issue 10: the message used internal names and was cut off; the refused value stayed in
    the field with no sign of the value the mesh shows."""
    bpy_module.ops.mesh.analytic_torus_add()
    obj = bpy_module.context.object
    obj.analytic_surface.minor_radius = -1.0
    assert "minor_radius" in obj.analytic_surface.status  # scripts get the identifier
    log = draw_panel(bpy_module, obj)
    lines = message_lines(log)
    assert len(lines) >= 2 and all(len(line) <= 48 for line in lines)  # wrapped, not cut
    text = " ".join(lines)
    assert text == " ".join(
        obj.analytic_surface.status.replace("minor_radius", "Minor Radius").split()
    )
    assert "minor_radius" not in text
    assert "The mesh shows the values in force:" in labels(log, "INFO")
    assert "Minor Radius: 0.25" in labels(log, "BLANK1")


def test_status_labels_replace_identifiers_not_words(addon_module):
    ui_text = addon_module.addon.properties.ui_text
    assert (
        ui_text("half_width must be less than radius, got 1.0")
        == "Half Width must be less than Radius, got 1.0"
    )
    assert ui_text("radius must exceed 1.25") == "Radius must exceed 1.25"
    assert (
        ui_text("profile point 3: the radius (ρ) must not be negative")
        == "Profile point 3: the radius (ρ) must not be negative"
    )
    assert ui_text("semi_axes: a must be positive") == "Semi Axes: a must be positive"
    assert (
        ui_text("radius1 and radius2 cannot both be 0") == "Radius 1 and Radius 2 cannot both be 0"
    )


def test_unknown_family_in_a_file_is_said_not_raised(bpy_module, panel, tmp_path):
    """Issue 10: an out-of-range family enum in a .blend made every redraw raise."""
    bpy_module.ops.mesh.analytic_sphere_add()
    obj = bpy_module.context.object
    name, positions = obj.name, len(obj.data.vertices)
    obj.analytic_surface["family"] = 99  # raw write, as a damaged or newer file holds it
    path = str(tmp_path / "odd.blend")
    bpy_module.ops.wm.save_as_mainfile(filepath=path)
    bpy_module.ops.wm.open_mainfile(filepath=path)
    obj = bpy_module.data.objects[name]
    log = draw_panel(bpy_module, obj)  # used to raise ValueError
    assert "unknown Family (value 99)" in " ".join(message_lines(log))
    assert shown_properties(log) == ["family"]
    obj.analytic_surface.radius = 2.0  # editing does not raise either; the mesh is kept
    assert "family must be one of" in obj.analytic_surface.status
    assert len(obj.data.vertices) == positions
    obj.analytic_surface.family = "SPHERE"  # choosing one repairs it
    assert obj.analytic_surface.status == "" and not message_lines(draw_panel(bpy_module, obj))


def test_unknown_quadric_kind_in_a_file_is_said_not_raised(bpy_module, panel):
    bpy_module.ops.mesh.analytic_quadric_add(quadric_kind="HYPERBOLOID_ONE_SHEET")
    obj = bpy_module.context.object
    obj.analytic_surface["quadric_kind"] = 42
    log = draw_panel(bpy_module, obj)
    assert "unknown quadric Kind (value 42)" in " ".join(message_lines(log))


def operators(log):
    return [entry[1] for entry in log if entry[0] == "operator"]


def test_panel_draws_the_normal_check_button(bpy_module, panel):
    bpy_module.ops.mesh.analytic_sphere_add()
    log = draw_panel(bpy_module, bpy_module.context.object)
    assert operators(log) == ["object.analytic_check_normals"]
    assert log[-1][0] == "operator"  # below the definition and the preview figures
    assert hasattr(bpy_module.ops.object, "analytic_check_normals")


def test_panel_warns_when_simple_deform_keeps_float_normals(bpy_module, panel, blender_version):
    """Blender 4.5+ keeps float custom normals undeformed under Simple Deform (measured in
    tests/addon/test_normal_check.py); 4.2's int16 normals follow it, so no warning there."""
    bpy_module.ops.mesh.analytic_torus_add()
    obj = bpy_module.context.object
    modifier = obj.modifiers.new("SD", "SIMPLE_DEFORM")
    modifier.deform_method, modifier.angle = "TWIST", 1.0
    warnings = labels(draw_panel(bpy_module, obj), "ERROR")
    if blender_version >= (4, 5, 0):
        assert len(warnings) == 1 and "Simple Deform" in warnings[0]
    else:
        assert warnings == []
    modifier.show_viewport = False  # hidden: the preview is not deformed
    assert labels(draw_panel(bpy_module, obj), "ERROR") == []


# -- Coefficient quadrics -------------------------------------------------------------------------

# z = x² − y² turned 30° about z and raised by 0.5: a hyperbolic paraboloid.
SADDLE = dict(
    quadric_kind="COEFFICIENTS",
    quadric_diagonal=(0.5, -0.5, 0.0),
    quadric_off_diagonal=(-0.8660254, 0.0, 0.0),
    quadric_linear=(0.0, 0.0, -1.0),
    quadric_constant=0.5,
    clip_box=(1.0, 1.0, 1.0),
)


def coefficient_rows(log):
    """(name, index, text) of the coefficient fields drawn one by one."""
    return [
        (entry[1], entry[3].get("index"), entry[3].get("text"))
        for entry in log
        if entry[0] == "prop" and "index" in entry[3]
    ]


def test_coefficients_are_drawn_by_name_with_their_classification(bpy_module, panel):
    assert bpy_module.ops.mesh.analytic_quadric_add(**SADDLE) == {"FINISHED"}
    log = draw_panel(bpy_module, bpy_module.context.object)
    assert coefficient_rows(log) == [
        ("quadric_diagonal", 0, "Quadratic A xx"),
        ("quadric_diagonal", 1, "yy"),
        ("quadric_diagonal", 2, "zz"),
        ("quadric_off_diagonal", 0, "xy"),
        ("quadric_off_diagonal", 1, "xz"),
        ("quadric_off_diagonal", 2, "yz"),
    ]
    # The six entries of A share one aligned column.
    assert len({id(entry[2]) for entry in log if entry[0] == "prop" and "index" in entry[3]}) == 1
    assert labels(log, "INFO") == ["Classified as: Hyperbolic Paraboloid"]
    # Read-only info directly under the kind.
    names = [entry[1] if entry[0] == "prop" else entry[0] for entry in log]
    assert log[names.index("quadric_kind") + 1][1] == "Classified as: Hyperbolic Paraboloid"


def test_clip_box_is_inactive_when_the_coefficients_are_an_ellipsoid(bpy_module, panel):
    bpy_module.ops.mesh.analytic_quadric_add(quadric_kind="COEFFICIENTS")  # the unit sphere
    obj = bpy_module.context.object
    log = draw_panel(bpy_module, obj)
    assert labels(log, "INFO") == ["Classified as: Ellipsoid"]
    clip_box = next(entry for entry in log if entry[0] == "prop" and entry[1] == "clip_box")
    assert clip_box[2].active is False
    obj.analytic_surface.quadric_diagonal = (1.0, 1.0, -1.0)
    log = draw_panel(bpy_module, obj)
    assert labels(log, "INFO") == ["Classified as: Hyperboloid One Sheet"]
    clip_box = next(entry for entry in log if entry[0] == "prop" and entry[1] == "clip_box")
    assert clip_box[2].active is True


def test_degenerate_coefficients_show_the_error_and_no_classification(bpy_module, panel):
    bpy_module.ops.mesh.analytic_quadric_add(quadric_kind="COEFFICIENTS")
    obj = bpy_module.context.object
    obj.analytic_surface.quadric_diagonal = (1.0, 1.0, 0.0)  # x² + y² − 1: a cylinder
    log = draw_panel(bpy_module, obj)
    assert not [text for text in labels(log, "INFO") if text.startswith("Classified as")]
    (error,) = labels(log, "ERROR")
    assert "cylinder" in error


def test_redo_panel_draws_like_the_object_panel(bpy_module, addon_module):
    """The Add operator's redo panel shows the kind's parameters (the same layout), then the
    tolerance and placement; the parameters of other kinds are left out."""
    operator = bpy_module.types.MESH_OT_analytic_quadric_add
    definition = addon_module.addon.definition
    stand_in = SimpleNamespace(
        layout=RecordingLayout(),
        surface_family="QUADRIC",
        **{name: definition.DEFAULTS[name] for name in definition.FAMILIES["QUADRIC"].parameters},
    )
    stand_in.__dict__.update(SADDLE)
    operator.draw(stand_in, SimpleNamespace())
    log = stand_in.layout.log
    assert shown_properties(log) == [
        "quadric_kind",
        "quadric_diagonal",
        "quadric_off_diagonal",
        "quadric_linear",
        "quadric_constant",
        "clip_box",
        "tolerance",
        "align",
        "location",
        "rotation",
    ]
    assert labels(log) == ["Classified as: Hyperbolic Paraboloid"]
    stand_in.layout = RecordingLayout()
    stand_in.quadric_kind = "HYPERBOLOID_TWO_SHEETS"
    operator.draw(stand_in, SimpleNamespace())
    assert shown_properties(stand_in.layout.log) == [
        "quadric_kind",
        "semi_axes",
        "clip_box",
        "tolerance",
        "align",
        "location",
        "rotation",
    ]
    assert not labels(stand_in.layout.log)


@pytest.mark.parametrize("operator_name", ["analytic_sphere_add", "analytic_cone_add"])
def test_redo_panel_of_the_other_families(bpy_module, addon_module, operator_name):
    operator = getattr(bpy_module.types, "MESH_OT_" + operator_name)
    definition = addon_module.addon.definition
    stand_in = SimpleNamespace(
        layout=RecordingLayout(), surface_family=operator.surface_family, **definition.DEFAULTS
    )
    operator.draw(stand_in, SimpleNamespace())
    assert shown_properties(stand_in.layout.log) == (
        list(definition.FAMILIES[operator.surface_family].parameters)
        + ["tolerance", "align", "location", "rotation"]
    )


# -- Parametric families --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "operator_name, arguments, parameters",
    [
        ("analytic_parametric_sphere_add", dict(tolerance=1e-2), ["radius"]),
        ("analytic_parametric_torus_add", dict(tolerance=1e-2), ["major_radius", "minor_radius"]),
        ("analytic_revolution_add", dict(tolerance=1e-2), ["profile_points", "profile"]),
        ("analytic_teapot_add", dict(tolerance=2e-2), ["height"]),
        ("analytic_mobius_add", dict(tolerance=1e-2), ["radius", "half_width"]),
        ("analytic_klein_bottle_add", dict(tolerance=1e-2), ["radius"]),
    ],
)
def test_panel_shows_the_parametric_parameters_and_the_preview_figures(
    bpy_module, panel, operator_name, arguments, parameters
):
    getattr(bpy_module.ops.mesh, operator_name)(**arguments)
    obj = bpy_module.context.object
    log = draw_panel(bpy_module, obj)
    known = obj.analytic_surface.bl_rna.properties
    shown = [name for name in shown_properties(log) if name in known]
    assert shown[: len(parameters) + 3] == (["family"] + parameters + ["tolerance", "face_count"])
    assert obj.analytic_surface.face_count > 0 and obj.analytic_surface.max_deviation > 0.0
    assert not labels(log, "ERROR")
    assert_figures_in_the_same_terms(log, obj)


def test_profile_shows_only_the_used_points_as_rho_and_z(bpy_module, panel):
    bpy_module.ops.mesh.analytic_revolution_add(profile_points=3, tolerance=1e-2)
    obj = bpy_module.context.object
    fields = [
        (entry[3]["index"], entry[3]["text"])
        for entry in draw_panel(bpy_module, obj)
        if entry[0] == "prop" and entry[1] == "profile"
    ]
    assert fields == [
        (0, "Point 1 ρ"),
        (1, "z"),
        (2, "Point 2 ρ"),
        (3, "z"),
        (4, "Point 3 ρ"),
        (5, "z"),
    ]
    obj.analytic_surface.profile_points = 5
    assert (
        len(
            [
                entry
                for entry in draw_panel(bpy_module, obj)
                if entry[0] == "prop" and entry[1] == "profile"
            ]
        )
        == 10
    )


def test_panel_says_a_linked_duplicate_shares_its_definition(bpy_module, panel):
    bpy_module.ops.mesh.analytic_sphere_add()
    obj = bpy_module.context.object
    assert not message_lines(draw_panel(bpy_module, obj), "LINKED")
    bpy_module.ops.object.duplicate(linked=True)
    text = " ".join(message_lines(draw_panel(bpy_module, bpy_module.context.object), "LINKED"))
    assert "shared with 1 other object(s); an edit applies to all" in text


def test_panel_notes_the_defaults_a_family_switch_used(bpy_module, panel):
    bpy_module.ops.mesh.analytic_sphere_add(tolerance=1e-2)
    obj = bpy_module.context.object
    obj.analytic_surface.family = "KLEIN_BOTTLE"
    text = " ".join(message_lines(draw_panel(bpy_module, obj), "INFO"))
    assert "Radius 1 is not valid for a Klein Bottle: its default 2 is used" in text
