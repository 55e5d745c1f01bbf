"""Render › Render with Analytic, and the camera operator: both through the Analytic engine.

There is one render path, the engine's (``addon/engine.py``): Blender's own ``render.render``
runs ``AnalyticRenderEngine.render`` on the render depsgraph, which plans (``engine.prepare``)
and traces the frame tile by tile.

- *Render › Render with Analytic* (``render.analytic_render``) sets Render Properties › Render
  Engine to Analytic (and leaves it so, as choosing it there would: F12, Ctrl+F12 and the
  Properties' panels then use it too) and runs ``render.render`` as *Render Image* (F12) does:
  a render job, the Render window showing the tiles as they finish, Esc stops it.
- ``render.analytic_camera`` (scripts, F3) renders chosen passes into Blender Images
  (``Analytic <Pass>``, raw float values) and, with an Output Folder, one PNG per pass. It is a
  thin wrapper (:func:`render_camera`): it refuses what cannot be finished before any work
  (:func:`refusal`, then the plan's memory through the engine's :class:`engine.Capture`),
  sets the engine, the View Layer's pass toggles and the threads for one synchronous
  ``render.render`` of the view layer (compositing and the sequencer off for it), and puts
  them back; the engine hands the capture the whole-frame core images, which become the
  Images and PNGs. It blocks while it renders (the interactive render, with its Render window
  and Esc, is Render with Analytic); a ``progress`` callback can stop it, and then nothing is
  written.
"""

import contextlib
import os
import tempfile

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

from ...core import render as core_render
from ...core.render import budget
from ...core.tolerances import RENDER_MEMORY_FRACTION
from .. import engine, render_output

#: Image names per pass.
IMAGE_NAMES = {
    identifier.lower(): f"Analytic {label}" for identifier, label, _ in render_output.PASS_ITEMS
}

#: The Output Folder resolves ``//`` against the .blend file (``bpy.path.abspath``). Blender
#: 4.5+ warns on ``//`` in operator paths unless the property says it supports it; 4.2 has no
#: such option (measured: ``is_path_supports_blend_relative`` exists in 5.2.3, not in 4.2.23).
_PATH_OPTIONS = (
    {"PATH_SUPPORTS_BLEND_RELATIVE"}
    if "is_path_supports_blend_relative" in bpy.types.Property.bl_rna.properties
    else set()
)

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


def write_images(result, output_dir="", names=None):
    """Write each pass of a finished render as a Blender Image (and a PNG in ``output_dir``).

    ``names``: the core passes to write (default every pass of ``result``).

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
        if names is not None and name not in names:
            continue
        title = IMAGE_NAMES[name]
        image = bpy.data.images.get(title)
        if image is not None and (tuple(image.size) != (width, height) or not image.is_float):
            bpy.data.images.remove(image)
            image = None
        if image is None:
            image = bpy.data.images.new(title, width, height, alpha=True, float_buffer=True)
        # The colour space first: changing it later wipes the pixels.
        _set_colorspace(image, _LINEAR_SPACES if name == "shaded" else _RAW_SPACES)
        image.pixels.foreach_set(render_output.pass_pixels(name, array))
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
        return (
            f"{OUTPUT_LABEL} '{output_dir}' is relative to the .blend file (//), which is "
            f"not saved yet: save the file or choose an absolute folder"
        )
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
        return (
            f"{OUTPUT_LABEL} '{output_dir}' cannot be written "
            f"({error.strerror or error} in '{existing}')"
        )
    return ""


def _resolution_label(scene):
    settings = scene.render
    width, height = budget.frame_size(
        settings.resolution_x, settings.resolution_y, settings.resolution_percentage
    )
    return (
        width,
        height,
        f"{RESOLUTION_LABEL} {settings.resolution_x}×"
        f"{settings.resolution_y} at {settings.resolution_percentage}% "
        f"({width}×{height} pixels)",
    )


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
        budget.check(width, height, passes, threads, label=label, png=png, processes=True)
    except budget.RenderTooLarge as error:
        return str(error)
    return ""


def plan_size_problem(scene, plan, threads=None, png=False):
    """As :func:`render_size_problem`, for the plan's own surfaces and shadowed lights."""
    try:
        budget.check_plan(plan, threads, label=_resolution_label(scene)[2], png=png, processes=True)
    except budget.RenderTooLarge as error:
        return str(error)
    return ""


def refusal(context, passes, output_dir="", threads=None):
    """The first reason to refuse a render before any work (see the two checks), or ``""``."""
    return output_folder_problem(output_dir) or render_size_problem(
        context.scene, passes, threads, bool(output_dir)
    )


def _write_failure(output_dir, error):
    """The report when the PNGs could not be written after all (the folder changed meanwhile)."""
    return (
        f"Analytic render: writing into {OUTPUT_LABEL} '{output_dir}' failed after the "
        f"render ({error}); the Blender Images written before it hold the passes"
    )


# -- the one render path: Blender's render.render with the Analytic engine ------------------
#: The engine's pass toggles by core pass (``engine.PASSES``).
_TOGGLES = {spec.core: spec.toggle for spec in engine.PASSES}


@contextlib.contextmanager
def engine_settings(context, passes, threads=None):
    """The scene set up for one render of ``passes`` by the Analytic engine, then put back.

    Render Engine Analytic, the View Layer's pass toggles of ``passes`` (core names) and none
    other, Performance › Threads (``None``: Auto, one per CPU core), compositing and the
    sequencer off (the passes are the engine's own, not a composite or a strip). Every value is
    restored afterwards, whatever happens.
    """
    settings, view_layer = context.scene.render, context.view_layer
    saved_settings = {
        name: getattr(settings, name)
        for name in ("engine", "threads_mode", "threads", "use_compositing", "use_sequencer")
    }
    saved_toggles = {toggle: getattr(view_layer, toggle) for toggle in _TOGGLES.values()}
    try:
        settings.engine = engine.AnalyticRenderEngine.bl_idname
        if threads is None:
            settings.threads_mode = "AUTO"
        else:
            settings.threads_mode, settings.threads = "FIXED", int(threads)
        settings.use_compositing = settings.use_sequencer = False
        for name, toggle in _TOGGLES.items():
            setattr(view_layer, toggle, name in passes)
        yield
    finally:
        for name, value in saved_settings.items():
            setattr(settings, name, value)
        for toggle, value in saved_toggles.items():
            setattr(view_layer, toggle, value)


def render_passes(context, passes, everything=False, progress=None, threads=None, check_plan=None):
    """Render ``passes`` of the scene camera and the view layer through the Analytic engine.

    Blender's ``render.render`` (F12's operator, synchronously) with :func:`engine_settings`;
    the engine's :class:`engine.Capture` brings back what the Render Result cannot give to
    Python. Renders what F12 renders: the render depsgraph (objects hidden only in the
    viewport render), the Render Region, frame ``scene.frame_current``.

    Parameters
    ----------
    passes : iterable of str
        Core pass names (``'depth'``, ``'normal'``, ``'index'``, ``'uv'``, ``'shaded'``).
    everything : bool
        Every pass and effect, no culling (``make_plan``'s benchmark baseline).
    progress : callable(fraction) -> bool, optional
        Called after every band; returning False stops the render.
    threads : int or None
        Worker threads (None: one per CPU core).
    check_plan : callable(plan), optional
        Raises ``ValueError`` to refuse the plan before any ray is traced.

    Returns
    -------
    result : core.render.RenderResult
        Whole-frame arrays of the planned passes (``result.plan``).
    frame : engine.Frame
        The plan, the objects in instance order, the objects left out (``problems``).
    report : dict
        The engine's report of the render (``engine.reports``).

    Raises
    ------
    ValueError
        The engine's refusal (no camera, a panoramic one, an empty Render Region, the plan's
        memory), without the "Analytic render: " of its report.
    core.render.RenderCancelled
        When ``progress`` stopped it: nothing is returned, the Render Result holds the bands
        done.
    """
    passes = list(passes)
    capture = engine.Capture(everything, progress, check_plan)
    with engine_settings(context, passes, threads), engine.capturing(capture):
        try:
            bpy.ops.render.render(layer=context.view_layer.name)
        except RuntimeError as error:  # the engine's ERROR report: its text is in the capture
            if capture.report is None:  # Blender refused to start (a render job is running)
                raise ValueError(f"Blender did not start the render ({error})") from None
            if not capture.report["error"]:
                raise
    report = capture.report
    if report is None:
        raise ValueError(
            "Blender did not run the Analytic engine for the view layer "
            f"'{context.view_layer.name}'"
        )
    if report["error"]:
        raise ValueError(report["error"].removeprefix("Analytic render: "))
    if capture.result is None:
        raise core_render.RenderCancelled(
            f"cancelled after {report['bands_written']} of {report['tiles']} bands"
        )
    return capture.result, capture.frame, report


def render_camera(context, passes, output_dir="", everything=False, progress=None, threads=None):
    """Refuse, render and write a camera render; the function the operator and scripts share.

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
        The report (see ``render_output.report_dict``, with the engine's ``line``), also
        stored on the window manager.

    Raises
    ------
    ValueError
        Before any tracing, when the Output Folder cannot be written or the resolution (then
        the plan) needs more memory than the limit; or the engine's own refusals. Nothing is
        created then.
    """
    passes = [name for name in core_render.PASSES if name in set(passes)]
    problem = refusal(context, passes, output_dir, threads)
    if problem:
        raise ValueError(problem)
    scene, png = context.scene, bool(output_dir)

    def check_plan(plan):
        problem = plan_size_problem(scene, plan, threads, png)
        if problem:
            raise ValueError(problem)

    result, frame, engine_report = render_passes(
        context, passes, everything, progress, threads, check_plan
    )
    # Film › Transparent plans the depth with the shading (Combined's alpha): not asked for.
    _, files = write_images(result, output_dir, None if everything else passes)
    report = render_output.report_dict(result.plan, result, frame.objects, frame.problems, files)
    report["line"] = engine_report["line"]
    render_output.store_report(context.window_manager, report)
    return report


def _threads(value):
    """The operator's ``threads`` property (0: one per CPU core) as ``Render``'s argument."""
    return None if value <= 0 else int(value)


def summary(report):
    """The one-line INFO report of a finished render: size, passes, rays and time."""
    stats = report["stats"]
    rays = stats["camera_rays"] + stats["shadow_rays"]
    return (
        f"Analytic render {report['size'][0]}×{report['size'][1]}: "
        f"{stats['camera_rays']} camera rays, {stats['shadow_rays']} shadow rays "
        f"({stats['shadow_rays_skipped']} skipped), {stats['seconds']:.2f} s, "
        f"{rays / max(stats['seconds'], 1e-9):,.0f} rays/s on {stats['threads']} "
        f"thread{'' if stats['threads'] == 1 else 's'}"
    )


def _has_camera(cls, context):
    if context.scene is None or context.scene.camera is None:
        cls.poll_message_set("The scene needs a camera")
        return False
    return True


class RENDER_OT_analytic_render(bpy.types.Operator):
    """Render the scene camera's image with the Analytic engine, as Render Image (F12) does."""

    bl_idname = "render.analytic_render"
    bl_label = "Render with Analytic"
    bl_description = (
        "Render the active scene's camera with the Analytic engine, as Render "
        "Image (F12) does: a render job shown in the Render window, Esc stops "
        "it. Render Properties › Render Engine is set to Analytic"
    )
    bl_options = {"REGISTER"}

    @classmethod
    def poll(cls, context):
        """Available where the scene has a camera (the reason is the tooltip otherwise)."""
        return _has_camera(cls, context)

    def _use_engine(self, context):
        settings = context.scene.render
        if settings.engine != engine.AnalyticRenderEngine.bl_idname:
            previous = settings.engine
            settings.engine = engine.AnalyticRenderEngine.bl_idname
            self.report({"INFO"}, f"Render Engine set to Analytic (was {previous})")

    def _render(self, context, *how):
        self._use_engine(context)
        try:
            result = bpy.ops.render.render(*how)
        except RuntimeError as error:  # the engine's ERROR report (e.g. a panoramic camera)
            self.report({"ERROR"}, str(error).removeprefix("Error: ").strip())
            return {"CANCELLED"}
        # A job started from a window runs on after this operator ({'RUNNING_MODAL'}).
        return {"FINISHED"} if result & {"FINISHED", "RUNNING_MODAL"} else {"CANCELLED"}

    def invoke(self, context, event):
        """From a window: Blender's render job, the Render window showing the bands."""
        return self._render(context, "INVOKE_DEFAULT")

    def execute(self, context):
        """From a script: the render runs to the end before this returns."""
        return self._render(context)


class RENDER_OT_analytic_camera(bpy.types.Operator):
    """Render chosen passes with the Analytic engine into Blender Images (and PNG files).

    Refused before any work (nothing traced or created, the scene as it was) when the resolution
    needs more memory than ``RENDER_MEMORY_FRACTION`` (80%) of what the system says is
    available, or more pixels than one Blender Image holds (W·H·4 ≤ 2³¹ − 1), and when the
    Output Folder cannot be written: a file, a folder that refuses a new entry, or ``//`` while
    the .blend file is not saved.
    """

    bl_idname = "render.analytic_camera"
    bl_label = "Analytic Camera Render"
    bl_description = (
        "Render the chosen passes of the scene camera with the Analytic engine "
        "into Blender Images (Analytic <Pass>) and, with an Output Folder, PNG "
        "files. Refused before any work when the resolution needs more "
        f"memory than {RENDER_MEMORY_FRACTION:.0%} of what is available (or more "
        "pixels than a Blender Image holds), or when the Output Folder cannot be "
        "written (// needs a saved .blend file)"
    )
    bl_options = {"REGISTER"}

    passes: EnumProperty(
        name="Passes",
        description="Images to compute; nothing else is traced",
        items=render_output.PASS_ITEMS,
        options={"ENUM_FLAG"},
        default={"SHADED"},
    )
    output_dir: StringProperty(
        name="Output Folder",
        description="Also write one PNG per pass here (empty: none). "
        "// is relative to the saved .blend file (refused while the file is unsaved); a file, "
        "or a folder that cannot be written, is refused before the render starts",
        subtype="DIR_PATH",
        default="",
        options=_PATH_OPTIONS,
    )
    everything: BoolProperty(
        name="Compute Everything",
        description="Benchmark baseline: every pass and effect, no "
        "culling (the result is the same, only slower)",
        default=False,
        options={"SKIP_SAVE"},
    )
    threads: IntProperty(
        name="Threads",
        description="Worker threads tracing tiles at once (0: one per CPU core)",
        default=0,
        min=0,
        soft_max=64,
    )

    @classmethod
    def poll(cls, context):
        """Available where the scene has a camera (the reason is the tooltip otherwise)."""
        return _has_camera(cls, context)

    def _passes(self):
        return [
            identifier.lower()
            for identifier, _, _ in render_output.PASS_ITEMS
            if identifier in self.passes
        ]

    def execute(self, context):
        """Render the chosen passes, store the Images (and PNGs), and report what was done."""
        window_manager = context.window_manager
        window_manager.progress_begin(0.0, 1.0)
        try:
            report = render_camera(
                context,
                self._passes(),
                self.output_dir,
                self.everything,
                progress=lambda fraction: window_manager.progress_update(fraction) or True,
                threads=_threads(self.threads),
            )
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


classes = (RENDER_OT_analytic_render, RENDER_OT_analytic_camera)


#: Blender's own helper: registers ``classes`` in order, unregisters them in reverse.
register, unregister = bpy.utils.register_classes_factory(classes)
