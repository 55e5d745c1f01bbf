"""A stand-in for Blender's UILayout that records what the add-on's panel draws.

Shared by the tests that draw ``OBJECT_PT_analytic_surface`` outside a window: each call of the
panel's ``draw`` appends ("prop", name, text), ("label", text, icon) and ("operator", idname,
properties) entries to one log.
"""

from types import SimpleNamespace


class Layout:
    """Records what a panel draws (a stand-in for UILayout)."""

    def __init__(self, log):
        self.log, self.enabled, self.active = log, True, True
        self.use_property_split = self.use_property_decorate = False

    def column(self, **_):
        return Layout(self.log)

    row = column

    def box(self):
        return Layout(self.log)

    def separator(self, **_):
        pass

    def prop(self, data, name, **options):
        getattr(data, name)  # what Blender reads to draw the field
        self.log.append(("prop", name, options.get("text")))

    def label(self, text="", icon="NONE"):
        self.log.append(("label", text, icon))

    def operator(self, idname, **_):
        entry = SimpleNamespace()
        self.log.append(("operator", idname, entry))
        return entry


def draw_panel(bpy, obj):
    """The log of the Analytic Surface panel drawn for ``obj``."""
    log = []
    bpy.types.OBJECT_PT_analytic_surface.draw(
        SimpleNamespace(layout=Layout(log)),
        SimpleNamespace(object=obj, region=None, scene=bpy.context.scene),
    )
    return log


def error_labels(log):
    """The texts of the labels drawn with the ERROR icon."""
    return [entry[1] for entry in log if entry[0] == "label" and entry[2] == "ERROR"]
