"""Render the analytic scene from the scene camera: ``render.analytic_camera``.

The operator is thin: it asks :mod:`analytic_scene` for the plan (what to trace for the chosen
passes, see ``core.render.plan``), traces it tile by tile with ``core.render.Render`` and only
when every tile is done writes one Blender Image per pass (raw float values: depth, normal,
object index, uv, linear shaded colour) and, with an output folder, one PNG per pass (display
values, written atomically). Run from a menu (invoke) it is modal: it traces one tile per timer
tick, shows the progress in the header, and Esc cancels without writing anything. From Python or
a background script (execute) it traces synchronously with ``window_manager.progress_*``.
"""

import os

import bpy
from bpy.props import BoolProperty, EnumProperty, StringProperty

from ..core import render as core_render
from . import analytic_scene

#: Image names per pass.
IMAGE_NAMES = {identifier.lower(): f"Analytic {label}"
               for identifier, label, _ in analytic_scene.PASS_ITEMS}

#: Colour spaces tried for the raw images (names differ across Blender versions).
_RAW_SPACES = ("Non-Color",)
_LINEAR_SPACES = ("Linear Rec.709", "Linear")


def _set_colorspace(image, names):
    for name in names:
        try:
            image.colorspace_settings.name = name
            return
        except TypeError:
            continue


def write_images(result, output_dir=""):
    """Write each pass of a finished render as a Blender Image (and a PNG in ``output_dir``).

    Returns
    -------
    images : dict pass → bpy.types.Image
    files : list of str, the PNG files written
    """
    width, height = result.plan.size
    images, files = {}, []
    folder = bpy.path.abspath(output_dir) if output_dir else ""
    if folder:
        os.makedirs(folder, exist_ok=True)
    for name, array in result.passes.items():
        title = IMAGE_NAMES[name]
        image = bpy.data.images.get(title)
        if image is not None and (tuple(image.size) != (width, height) or not image.is_float):
            bpy.data.images.remove(image)
            image = None
        if image is None:
            image = bpy.data.images.new(title, width, height, alpha=True, float_buffer=True)
        # The colour space first: changing it later wipes the pixels.
        _set_colorspace(image, _LINEAR_SPACES if name == "shaded" else _RAW_SPACES)
        image.pixels.foreach_set(analytic_scene.pass_pixels(name, array))
        image.update()
        images[name] = image
        if folder:
            path = os.path.join(folder, f"analytic_{name}.png")
            core_render.write_png(path, core_render.visualize(name, array))
            files.append(path)
    return images, files


def render_camera(context, passes, output_dir="", everything=False, progress=None):
    """Plan, trace and write a camera render; the function the operator and scripts share.

    Parameters
    ----------
    passes : iterable of str
        Core pass names (``'depth'``, ``'normal'``, ``'index'``, ``'uv'``, ``'shaded'``).
    progress : callable(fraction) -> bool or None, optional
        Returning False cancels (``core.render.RenderCancelled``); nothing is written then.

    Returns
    -------
    dict
        The report (see ``analytic_scene.report_dict``), also stored on the window manager.
    """
    plan, objects, problems = analytic_scene.plan_camera_render(context, passes, everything)
    result = core_render.Render(plan).run(progress)
    _, files = write_images(result, output_dir)
    report = analytic_scene.report_dict(plan, result, objects, problems, files)
    analytic_scene.store_report(context.window_manager, report)
    return report


def summary(report):
    stats = report["stats"]
    rays = stats["camera_rays"] + stats["shadow_rays"]
    return (f"Analytic render {report['size'][0]}×{report['size'][1]}: "
            f"{stats['camera_rays']} camera rays, {stats['shadow_rays']} shadow rays "
            f"({stats['shadow_rays_skipped']} skipped), {stats['seconds']:.2f} s, "
            f"{rays / max(stats['seconds'], 1e-9):,.0f} rays/s")


class RENDER_OT_analytic_camera(bpy.types.Operator):
    """Cast one ray per pixel from the scene camera onto the analytic surfaces and write passes"""

    bl_idname = "render.analytic_camera"
    bl_label = "Analytic Camera Render"
    bl_options = {"REGISTER"}

    passes: EnumProperty(
        name="Passes", description="Images to compute; nothing else is traced",
        items=analytic_scene.PASS_ITEMS, options={"ENUM_FLAG"}, default={"SHADED"})
    output_dir: StringProperty(
        name="Output Folder", description="Also write one PNG per pass here (empty: none)",
        subtype="DIR_PATH", default="")
    everything: BoolProperty(
        name="Compute Everything", description="Benchmark baseline: every pass and effect, no "
        "culling (the result is the same, only slower)", default=False,
        options={"SKIP_SAVE"})

    _timer = None
    _job = None

    @classmethod
    def poll(cls, context):
        if context.scene is None or context.scene.camera is None:
            cls.poll_message_set("The scene needs a camera")
            return False
        return True

    def _passes(self):
        return [identifier.lower() for identifier, _, _ in analytic_scene.PASS_ITEMS
                if identifier in self.passes]

    def execute(self, context):
        window_manager = context.window_manager
        window_manager.progress_begin(0.0, 1.0)
        try:
            report = render_camera(context, self._passes(), self.output_dir, self.everything,
                                   progress=lambda fraction: window_manager.progress_update(
                                       fraction) or True)
        except ValueError as error:
            self.report({"ERROR"}, f"Analytic render: {error}")
            return {"CANCELLED"}
        finally:
            window_manager.progress_end()
        for problem in report["problems"]:
            self.report({"WARNING"}, f"Left out: {problem}")
        self.report({"INFO"}, summary(report))
        return {"FINISHED"}

    def invoke(self, context, event):
        if context.window is None or bpy.app.background:
            return self.execute(context)
        try:
            plan, self._objects, self._problems = analytic_scene.plan_camera_render(
                context, self._passes(), self.everything)
        except ValueError as error:
            self.report({"ERROR"}, f"Analytic render: {error}")
            return {"CANCELLED"}
        self._job = core_render.Render(plan)
        window_manager = context.window_manager
        self._timer = window_manager.event_timer_add(0.01, window=context.window)
        window_manager.modal_handler_add(self)
        self._header(context, "Analytic render: 0% (Esc cancels)")
        return {"RUNNING_MODAL"}

    def _header(self, context, text):
        if context.area is not None:
            context.area.header_text_set(text)

    def _finish(self, context):
        context.window_manager.event_timer_remove(self._timer)
        self._timer = None
        self._header(context, None)

    def modal(self, context, event):
        if event.type in {"ESC", "RIGHTMOUSE"} and event.value == "PRESS":
            self._finish(context)
            self.report({"WARNING"}, "Analytic render cancelled: nothing was written")
            return {"CANCELLED"}
        if event.type != "TIMER":  # any timer tick advances the render by one tile
            return {"PASS_THROUGH"}
        fraction = self._job.step()
        if not self._job.done:
            self._header(context, f"Analytic render: {fraction:.0%} (Esc cancels)")
            return {"RUNNING_MODAL"}
        self._finish(context)
        result = self._job.result()
        _, files = write_images(result, self.output_dir)
        report = analytic_scene.report_dict(result.plan, result, self._objects, self._problems,
                                            files)
        analytic_scene.store_report(context.window_manager, report)
        self.report({"INFO"}, summary(report))
        return {"FINISHED"}


classes = (RENDER_OT_analytic_camera,)


#: Blender's own helper: registers ``classes`` in order, unregisters them in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)
