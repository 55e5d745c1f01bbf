"""Measure the memory a camera render really takes, beside the estimate the operator refuses on.

With the headless Blender module::

    .venv/bpy-5.2.3/bin/python scripts/measure_render_memory.py [--sizes 256x192,1024x768]
        [--threads 1,2] [--scene simple|heavy] [--no-png] [--zip ZIP] [--json out.json]

For each size, thread count and pass set it renders a fixed scene (torus, sphere, cylinder, a
sun with shadows) through ``addon.operators.render.render_camera`` (the camera operator: Blender's
``render.render`` with the Analytic engine) with an output folder (none with ``--no-png``) and
prints:

- ``trace``: the tracemalloc peak above the start while ``core.render.Render`` traces;
- ``python``: the tracemalloc peak above the start of the whole render (trace, Blender Images,
  PNG files): NumPy and Python allocations only;
- ``rss``: the peak resident set size (``VmHWM``, reset through ``/proc/self/clear_refs``) above
  the resident size at the start, which also counts Blender's own image buffers;
- ``measured``: the larger of ``rss`` and ``python`` plus Blender's float RGBA Images (16 bytes
  a pixel and pass) and Render Result (float32 channels), which tracemalloc does not see;
- ``estimate`` / ``trace_estimate``: ``core.render.budget.plan_estimate`` of the same render's
  plan, whole and while tracing; neither may be below what was measured (exit status 1 if one is).

``--scene heavy`` renders parametric patches (teapot, Möbius band), a twisted torus (curved
rays), a ground plane and two lights instead.
"""

import argparse
import contextlib
import json
import os
import sys
import tempfile
import time
import tracemalloc

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from harness import blender as harness_blender  # noqa: E402  (stdlib only: bpy is not imported by it)

ALL = ("depth", "normal", "index", "uv", "shaded")


def _status_kib(field):
    with open("/proc/self/status") as handle:
        for line in handle:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise RuntimeError(f"{field} not in /proc/self/status")


def _reset_peak():
    with open("/proc/self/clear_refs", "w") as handle:
        handle.write("5")


def _trim():
    """Hand freed heap memory back to the system, so that the next peak is a new one."""
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6").malloc_trim(0)


def build_scene(bpy, kind):
    from mathutils import Vector

    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    if kind == "heavy":
        # Parametric patches, a twisted (curved-ray) torus, a ground plane, two lights.
        bpy.ops.mesh.analytic_teapot_add(location=(-0.8, 0.0, -0.5))
        bpy.ops.mesh.analytic_mobius_add(location=(1.4, 0.6, 0.2))
        bpy.ops.mesh.analytic_torus_add(
            major_radius=0.8, minor_radius=0.3, location=(0.4, -1.2, -0.3)
        )
        twist = bpy.context.active_object.modifiers.new("Twist", "SIMPLE_DEFORM")
        twist.deform_method, twist.deform_axis, twist.angle = "TWIST", "X", 0.8
        bpy.ops.mesh.analytic_plane_add(size=20.0, location=(0.0, 0.0, -1.0))
        lamp = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT"))
        bpy.context.scene.collection.objects.link(lamp)
        lamp.location = (2.0, -3.0, 4.0)
    else:
        bpy.ops.mesh.analytic_torus_add(
            major_radius=1.0, minor_radius=0.35, location=(-0.6, 0, 0), rotation=(0.5, 0.0, 0.0)
        )
        bpy.ops.mesh.analytic_sphere_add(radius=0.7, location=(1.4, 0.6, 0.2))
        bpy.ops.mesh.analytic_cylinder_add(
            radius=0.4, depth=1.2, location=(0.4, -1.2, -0.3), rotation=(0.0, 1.2, 0.3)
        )
    scene = bpy.context.scene
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    camera.location = (0.0, -7.0, 3.0)
    camera.rotation_euler = (-Vector(camera.location)).to_track_quat("-Z", "Y").to_euler()
    scene.camera = camera
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    scene.collection.objects.link(sun)
    sun.rotation_euler = (0.6, 0.2, 0.0)
    bpy.context.view_layer.update()


def measure(bpy, width, height, passes, threads, out):
    """One render's measured peaks and its estimate (``out`` empty: no PNG files)."""
    operators = harness_blender.extension("addon.operators.render")
    budget = harness_blender.extension("core.render.budget")
    core_render = harness_blender.extension("core.render")
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    for image in list(bpy.data.images):
        bpy.data.images.remove(image)
    # The trace alone (tracemalloc), then the whole render (tracemalloc and peak RSS).
    engine = harness_blender.extension("addon.engine")
    plan = engine.prepare(
        bpy.context.evaluated_depsgraph_get(), passes=list(passes), check_memory=False
    ).plan
    tracemalloc.start()
    start = tracemalloc.get_traced_memory()[0]
    core_render.Render(plan, threads).run()
    trace = tracemalloc.get_traced_memory()[1] - start
    tracemalloc.stop()
    estimate = budget.plan_estimate(plan, threads, png=bool(out))
    del plan
    for image in list(bpy.data.images):
        bpy.data.images.remove(image)
    _trim()
    tracemalloc.start()
    start = tracemalloc.get_traced_memory()[0]
    _reset_peak()
    rss_start = _status_kib("VmRSS")
    began = time.perf_counter()
    operators.render_camera(bpy.context, list(passes), out, threads=threads)
    seconds = time.perf_counter() - began
    rss = (_status_kib("VmHWM") - rss_start) * 1024
    python = tracemalloc.get_traced_memory()[1] - start
    tracemalloc.stop()
    # tracemalloc does not see Blender's own Image buffers (float RGBA, one per pass), nor the
    # Render Result of the render.render the operator runs (float32 channels of Combined, always
    # there, and of each other pass).
    channels = 4 + sum(
        spec.channels for spec in engine.PASSES if spec.core in passes and spec.core != "shaded"
    )
    blender = width * height * (16 * len(passes) + 4 * channels)
    measured = max(rss, python + blender)
    return dict(
        width=width,
        height=height,
        passes=list(passes),
        threads=threads,
        png=bool(out),
        seconds=round(seconds, 2),
        trace=trace,
        python=python,
        rss=rss,
        measured=measured,
        estimate=estimate.total,
        trace_estimate=estimate.trace,
        ratio=round(estimate.total / measured, 3),
        trace_ratio=round(estimate.trace / trace, 3),
    )


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="256x192,512x384,1024x768,2048x1536")
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--scene", choices=("simple", "heavy"), default="simple")
    parser.add_argument("--no-png", action="store_true", help="no output folder, no PNG files")
    parser.add_argument("--zip")
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    harness_blender.isolate_user_folder(prefix="analytic-render-user-")
    import bpy

    harness_blender.install_zip(bpy, args.zip or harness_blender.build_zip(validate=False))
    rows = []
    try:
        build_scene(bpy, args.scene)
        out = "" if args.no_png else tempfile.mkdtemp(prefix="analytic-render-memory-")
        for size in args.sizes.split(","):
            width, height = (int(value) for value in size.split("x"))
            for threads in (int(value) for value in args.threads.split(",")):
                for passes in (("shaded",), ("depth",), ALL):
                    row = measure(bpy, width, height, passes, threads, out)
                    rows.append(row)
                    print(json.dumps(row), flush=True)
    finally:
        harness_blender.disable_extension(bpy)
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(rows, handle, indent=1)
    bad = [
        row
        for row in rows
        if row["estimate"] < row["measured"] or row["trace_estimate"] < row["trace"]
    ]
    print(f"{len(rows)} renders, {len(bad)} above the estimate", flush=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
