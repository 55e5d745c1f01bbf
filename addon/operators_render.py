"""Render the analytic scene from the scene camera: ``render.analytic_camera``.

The operator is thin: it asks :mod:`analytic_scene` for the plan (what to trace for the chosen
passes, see ``core.render.plan``), traces it in tiles with ``core.render.Render`` on a pool of
worker threads (one per CPU core unless ``threads`` says otherwise) and only when every tile is
done writes one Blender Image per pass (raw float values: depth, normal, object index, uv,
linear shaded colour) and, with an output folder, one PNG per pass (display values, written
atomically). From Python or a background script (execute) it traces synchronously with
``window_manager.progress_*``.

Run from a menu (invoke) it is modal (:class:`ModalRender`): every timer tick hands tiles to the
workers and collects those that have finished, without ever waiting for one, so the tick costs
milliseconds and the interface stays responsive; the header shows the progress and Esc cancels
without writing anything. The workers run only ``core`` (NumPy on plain arrays built from the
scene before the first tile): no thread but Blender's main one touches ``bpy``. Blender supports
Python threads only when they end before the script that started them (the API manual's
"Troubleshooting Errors & Crashes"), so a finished or cancelled render joins its workers (a
cancel waits for the tiles already running, a fraction of a second) before the operator returns.
Processes (fork) are not used inside Blender.
"""

import os
import tempfile

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

from ..core import render as core_render
from ..core.render import budget
from ..core.tolerances import RENDER_MEMORY_FRACTION
from . import analytic_scene

#: Image names per pass.
IMAGE_NAMES = {identifier.lower(): f"Analytic {label}"
               for identifier, label, _ in analytic_scene.PASS_ITEMS}

#: The Output Folder resolves ``//`` against the .blend file (``bpy.path.abspath``). Blender
#: 4.5+ warns on ``//`` in operator paths unless the property says it supports it; 4.2 has no
#: such option (measured: ``is_path_supports_blend_relative`` exists in 5.2.3, not in 4.2.23).
_PATH_OPTIONS = ({"PATH_SUPPORTS_BLEND_RELATIVE"}
                 if "is_path_supports_blend_relative" in bpy.types.Property.bl_rna.properties
                 else set())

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


# -- refusals before any work ----------------------------------------------------------------
#: The operator's labels, as the refusals name its settings.
OUTPUT_LABEL = "Output Folder"
RESOLUTION_LABEL = "Resolution"


def output_folder_problem(output_dir):
    """Why PNGs cannot be written into ``output_dir`` (the Output Folder), or ``""``.

    Decided before tracing, so that a render is never traced only to fail at the end:

    - ``//`` is relative to the saved .blend file (Blender's rule); with no saved file there is
      no such folder, so it is refused (save the file or choose an absolute folder) rather than
      written into the process's current directory;
    - a path that is (or lies under) a file is refused;
    - the folder, or the nearest existing folder above one still to be made, must accept a new
      entry: a probe folder is made there and removed at once (``os.access`` says yes to root on
      read-only file systems).

    Nothing is created: a missing folder is made only when the render is written.
    """
    if not output_dir:
        return ""
    if output_dir.startswith("//") and not bpy.data.filepath:
        return (f"{OUTPUT_LABEL} '{output_dir}' is relative to the .blend file (//), which is "
                f"not saved yet: save the file or choose an absolute folder")
    folder = os.path.abspath(bpy.path.abspath(output_dir))
    existing = folder
    while not os.path.lexists(existing):
        existing = os.path.dirname(existing)
    if not os.path.isdir(existing):
        where = "is a file" if existing == folder else f"lies under the file '{existing}'"
        return f"{OUTPUT_LABEL} '{output_dir}' {where}, not a folder"
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".analytic-write-test-", dir=existing))
    except OSError as error:
        return (f"{OUTPUT_LABEL} '{output_dir}' cannot be written "
                f"({error.strerror or error} in '{existing}')")
    return ""


def _resolution_label(scene):
    settings = scene.render
    width, height = budget.frame_size(settings.resolution_x, settings.resolution_y,
                                      settings.resolution_percentage)
    return (width, height, f"{RESOLUTION_LABEL} {settings.resolution_x}×"
            f"{settings.resolution_y} at {settings.resolution_percentage}% "
            f"({width}×{height} pixels)")


def render_size_problem(scene, passes, threads=None, png=False):
    """Why the scene's resolution cannot be rendered in the memory there is, or ``""``.

    Checked before the scene is even built: the frame size follows Blender's rule (resolution ×
    percentage // 100); the estimate and the limit are ``core.render.budget``'s (the pass
    arrays, the tiles in flight, the Blender Images and, with an Output Folder (``png``), the
    PNGs, against ``RENDER_MEMORY_FRACTION`` of the available memory, and Blender's own Image
    size limit), with the cheapest surfaces and no shadows assumed (a lower bound of
    :func:`plan_size_problem`'s). Pure arithmetic: nothing is allocated.
    """
    width, height, label = _resolution_label(scene)
    try:
        budget.check(width, height, passes, threads, label=label, png=png)
    except budget.RenderTooLarge as error:
        return str(error)
    return ""


def plan_size_problem(scene, plan, threads=None, png=False):
    """As :func:`render_size_problem`, for the plan's own surfaces and shadowed lights."""
    try:
        budget.check_plan(plan, threads, label=_resolution_label(scene)[2], png=png)
    except budget.RenderTooLarge as error:
        return str(error)
    return ""


def refusal(context, passes, output_dir="", threads=None):
    """The first reason to refuse a render before any work (see the two checks), or ``""``."""
    return (output_folder_problem(output_dir)
            or render_size_problem(context.scene, passes, threads, bool(output_dir)))


def planned(context, passes, output_dir="", everything=False, threads=None):
    """Refuse what cannot be rendered, else plan it: ``(plan, objects, problems)``.

    Raises
    ------
    ValueError
        The Output Folder cannot be written or the resolution needs more memory than the limit
        (checked before the scene is built, then on the plan, before anything is traced or
        created), or the plan's own refusals (no camera, a panoramic one).
    """
    problem = refusal(context, passes, output_dir, threads)
    if problem:
        raise ValueError(problem)
    plan, objects, problems = analytic_scene.plan_camera_render(context, passes, everything)
    problem = plan_size_problem(context.scene, plan, threads, bool(output_dir))
    if problem:
        raise ValueError(problem)
    return plan, objects, problems


def _write_failure(output_dir, error):
    """The report when the PNGs could not be written after all (the folder changed meanwhile)."""
    return (f"Analytic render: writing into {OUTPUT_LABEL} '{output_dir}' failed after the "
            f"render ({error}); the Blender Images written before it hold the passes")


def render_camera(context, passes, output_dir="", everything=False, progress=None, threads=None):
    """Plan, trace and write a camera render; the function the operator and scripts share.

    Parameters
    ----------
    passes : iterable of str
        Core pass names (``'depth'``, ``'normal'``, ``'index'``, ``'uv'``, ``'shaded'``).
    progress : callable(fraction) -> bool or None, optional
        Returning False cancels (``core.render.RenderCancelled``); nothing is written then.
    threads : int or None, optional
        Worker threads for the tiles (None: one per CPU core).

    Returns
    -------
    dict
        The report (see ``analytic_scene.report_dict``), also stored on the window manager.

    Raises
    ------
    ValueError
        Before any tracing, when :func:`planned` refuses (the Output Folder cannot be written,
        or the resolution needs more memory than the limit); nothing is created then.
    """
    plan, objects, problems = planned(context, passes, output_dir, everything, threads)
    result = core_render.Render(plan, threads).run(progress)
    _, files = write_images(result, output_dir)
    report = analytic_scene.report_dict(plan, result, objects, problems, files)
    analytic_scene.store_report(context.window_manager, report)
    return report


class ModalRender:
    """The modal operator's render: tiles on the worker pool, collected on timer ticks.

    Plain Python around ``core.render.Render`` (no ``bpy``), so its tick logic is tested
    without a window.

    Parameters
    ----------
    plan : core.render.RenderPlan
    threads : int or None
        Worker threads (None: one per CPU core).
    """

    def __init__(self, plan, threads=None):
        self.job = core_render.Render(plan, threads)

    @property
    def done(self):
        return self.job.done

    def tick(self):
        """Collect the tiles that have finished and hand out new ones; never waits for a tile.

        Returns
        -------
        float
            The fraction of tiles done.
        """
        self.job.advance(timeout=0.0)
        return self.job.progress

    def cancel(self):
        """Stop handing out tiles and join the workers (the running tiles end first)."""
        self.job.cancel(wait_for_tiles=True)

    def result(self):
        return self.job.result()


def _threads(value):
    """The operator's ``threads`` property (0: one per CPU core) as ``Render``'s argument."""
    return None if value <= 0 else int(value)


def summary(report):
    stats = report["stats"]
    rays = stats["camera_rays"] + stats["shadow_rays"]
    return (f"Analytic render {report['size'][0]}×{report['size'][1]}: "
            f"{stats['camera_rays']} camera rays, {stats['shadow_rays']} shadow rays "
            f"({stats['shadow_rays_skipped']} skipped), {stats['seconds']:.2f} s, "
            f"{rays / max(stats['seconds'], 1e-9):,.0f} rays/s on {stats['threads']} "
            f"thread{'' if stats['threads'] == 1 else 's'}")


class RENDER_OT_analytic_camera(bpy.types.Operator):
    """Cast one ray per pixel from the scene camera onto the analytic surfaces and write passes.

    Refused before any work (nothing traced or created, the scene as it was) when the resolution
    needs more memory than ``RENDER_MEMORY_FRACTION`` (80%) of what the system says is
    available, or more pixels than one Blender Image holds (W·H·4 ≤ 2³¹ − 1), and when the
    Output Folder cannot be written: a file, a folder that refuses a new entry, or ``//`` while
    the .blend file is not saved.
    """

    bl_idname = "render.analytic_camera"
    bl_label = "Analytic Camera Render"
    bl_description = ("Cast one ray per pixel from the scene camera onto the analytic surfaces "
                      "and write passes. Refused before any work when the resolution needs more "
                      f"memory than {RENDER_MEMORY_FRACTION:.0%} of what is available (or more "
                      "pixels than a Blender Image holds), or when the Output Folder cannot be "
                      "written (// needs a saved .blend file)")
    bl_options = {"REGISTER"}

    passes: EnumProperty(
        name="Passes", description="Images to compute; nothing else is traced",
        items=analytic_scene.PASS_ITEMS, options={"ENUM_FLAG"}, default={"SHADED"})
    output_dir: StringProperty(
        name="Output Folder", description="Also write one PNG per pass here (empty: none). "
        "// is relative to the saved .blend file (refused while the file is unsaved); a file, "
        "or a folder that cannot be written, is refused before the render starts",
        subtype="DIR_PATH", default="", options=_PATH_OPTIONS)
    everything: BoolProperty(
        name="Compute Everything", description="Benchmark baseline: every pass and effect, no "
        "culling (the result is the same, only slower)", default=False,
        options={"SKIP_SAVE"})
    threads: IntProperty(
        name="Threads", description="Worker threads tracing tiles at once (0: one per CPU core)",
        default=0, min=0, soft_max=64)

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
                                       fraction) or True, threads=_threads(self.threads))
        except ValueError as error:
            self.report({"ERROR"}, f"Analytic render: {error}")
            return {"CANCELLED"}
        except OSError as error:  # the folder changed during the render (it was checked before)
            self.report({"ERROR"}, _write_failure(self.output_dir, error))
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
        try:  # refusals come before anything is traced or created
            plan, self._objects, self._problems = planned(
                context, self._passes(), self.output_dir, self.everything,
                _threads(self.threads))
        except ValueError as error:
            self.report({"ERROR"}, f"Analytic render: {error}")
            return {"CANCELLED"}
        self._job = ModalRender(plan, _threads(self.threads))
        window_manager = context.window_manager
        self._timer = window_manager.event_timer_add(0.02, window=context.window)
        window_manager.modal_handler_add(self)
        self._header(context, "Analytic render: 0% (Esc cancels)")
        return {"RUNNING_MODAL"}

    def _header(self, context, text):
        if context.area is not None:
            context.area.header_text_set(text)

    def _finish(self, context):
        if self._timer is not None:
            context.window_manager.event_timer_remove(self._timer)
        self._timer = None
        self._header(context, None)

    def cancel(self, context):
        """Blender ends the operator (file load, quit): join the workers, write nothing."""
        if self._job is not None:
            self._job.cancel()
        self._finish(context)

    def modal(self, context, event):
        if event.type in {"ESC", "RIGHTMOUSE"} and event.value == "PRESS":
            self._job.cancel()
            self._finish(context)
            self.report({"WARNING"}, "Analytic render cancelled: nothing was written")
            return {"CANCELLED"}
        if event.type != "TIMER":  # a timer tick collects finished tiles, never waits for one
            return {"PASS_THROUGH"}
        try:
            fraction = self._job.tick()
        except Exception as error:  # a tile failed: the workers are joined, nothing written
            self._job.cancel()
            self._finish(context)
            self.report({"ERROR"}, f"Analytic render failed: {error}")
            return {"CANCELLED"}
        if not self._job.done:
            self._header(context, f"Analytic render: {fraction:.0%} (Esc cancels)")
            return {"RUNNING_MODAL"}
        self._finish(context)
        result = self._job.result()
        try:
            _, files = write_images(result, self.output_dir)
        except OSError as error:  # the folder changed during the render (it was checked before)
            self.report({"ERROR"}, _write_failure(self.output_dir, error))
            return {"CANCELLED"}
        report = analytic_scene.report_dict(result.plan, result, self._objects, self._problems,
                                            files)
        analytic_scene.store_report(context.window_manager, report)
        self.report({"INFO"}, summary(report))
        return {"FINISHED"}


classes = (RENDER_OT_analytic_camera,)


#: Blender's own helper: registers ``classes`` in order, unregisters them in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)
