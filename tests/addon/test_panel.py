"""addon/panel.py: the Object properties panel shows the current family's definition.

Panels are not drawn in background mode, so ``draw`` runs with a layout stand-in that records
the properties and labels it is asked to show.
"""

from types import SimpleNamespace

import pytest


class RecordingLayout:
    """Stand-in for bpy.types.UILayout: records prop() and label() calls of it and its columns."""

    def __init__(self, log=None, enabled=True):
        self.log = [] if log is None else log
        self.enabled = enabled
        self.use_property_split = False
        self.use_property_decorate = False

    def column(self, **_):
        return RecordingLayout(self.log)

    def prop(self, data, name, **_):
        self.log.append(("prop", name, self))

    def label(self, text="", icon="NONE"):
        self.log.append(("label", text, icon))


def draw_panel(bpy, obj):
    layout = RecordingLayout()
    bpy.types.OBJECT_PT_analytic_surface.draw(SimpleNamespace(layout=layout),
                                              SimpleNamespace(object=obj))
    return layout.log


def shown_properties(log):
    return [entry[1] for entry in log if entry[0] == "prop"]


@pytest.fixture
def panel(bpy_module, addon_module):
    cls = bpy_module.types.OBJECT_PT_analytic_surface
    assert (cls.bl_space_type, cls.bl_region_type, cls.bl_context) == ("PROPERTIES", "WINDOW",
                                                                       "object")
    return cls


def test_panel_polls_only_for_analytic_objects(bpy_module, panel):
    bpy_module.ops.mesh.primitive_cube_add()
    cube = bpy_module.context.object
    bpy_module.ops.mesh.analytic_sphere_add()
    sphere = bpy_module.context.object
    assert panel.poll(SimpleNamespace(object=sphere))
    assert not panel.poll(SimpleNamespace(object=cube))
    assert not panel.poll(SimpleNamespace(object=None))


@pytest.mark.parametrize("operator_name, arguments, parameters", [
    ("analytic_sphere_add", {}, ["radius"]),
    ("analytic_plane_add", {}, ["size"]),
    ("analytic_cylinder_add", {}, ["radius", "depth", "caps"]),
    ("analytic_cone_add", {}, ["radius1", "radius2", "depth", "caps"]),
    ("analytic_torus_add", {}, ["major_radius", "minor_radius"]),
    ("analytic_quadric_add", dict(quadric_kind="HYPERBOLOID_ONE_SHEET"),
     ["quadric_kind", "semi_axes", "clip_box"]),
    ("analytic_quadric_add", dict(quadric_kind="ELLIPSOID"), ["quadric_kind", "semi_axes"]),
])
def test_panel_shows_the_family_parameters_and_the_preview_figures(bpy_module, panel,
                                                                   operator_name, arguments,
                                                                   parameters):
    getattr(bpy_module.ops.mesh, operator_name)(**arguments)
    obj = bpy_module.context.object
    log = draw_panel(bpy_module, obj)
    assert shown_properties(log) == (["family"] + parameters
                                     + ["tolerance", "face_count", "max_deviation"])
    rna_properties = obj.analytic_surface.bl_rna.properties
    assert all(name in rna_properties for name in shown_properties(log))
    figures = [entry[2] for entry in log if entry[0] == "prop" and entry[1] == "face_count"]
    assert figures[0].enabled is False  # display only
    assert not [entry for entry in log if entry[0] == "label"]  # no error shown


def test_panel_shows_the_status_of_an_invalid_edit(bpy_module, panel):
    bpy_module.ops.mesh.analytic_torus_add()
    obj = bpy_module.context.object
    obj.analytic_surface.minor_radius = -1.0
    labels = [entry for entry in draw_panel(bpy_module, obj) if entry[0] == "label"]
    assert len(labels) == 1
    _, text, icon = labels[0]
    assert icon == "ERROR" and "minor_radius" in text
