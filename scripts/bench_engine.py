"""Time the Analytic engine's F12 path beside the camera operator, on one scene in one process.

    .venv/bpy-5.2.3/bin/python scripts/bench_engine.py [--width 960 --height 540] [--repeat 3]
        [--json out.json]

The scene is ``scripts/bench_render.py``'s (ten analytic objects of every implicit family, a
sun, a point light, a camera), rendered on one thread (Performance › Threads: Fixed 1):

- **F12**: ``bpy.ops.render.render()`` with Render Engine Analytic and only View Layer ›
  Passes › Combined on (what F12 runs: Blender's render pipeline, the render depsgraph, the
  engine's plan, bands written into the Render Result);
- **operator**: ``bpy.ops.render.analytic_camera(passes={'SHADED'}, threads=1)`` (the camera
  operator: passes into Blender Images "Analytic <Pass>");
- **Depth only**: F12 with only the Depth pass on: the engine's log line (what the plan
  computed and skipped) and its ray counts.

Each figure is the run of least CPU time of ``--repeat`` (CPU seconds of this process, with its
wall seconds), the two renders taking turns so that load on a shared machine touches both
alike. The extension is built from
this checkout and installed into a temporary Blender user folder. A script, not a test.
"""

import argparse
import json
import os
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from harness import blender  # noqa: E402  (stdlib only: bpy is not imported by it)
from harness.bench_scene import build_scene  # noqa: E402


def set_passes(view_layer, **on):
    for name in (
        "use_pass_combined",
        "use_pass_z",
        "use_pass_normal",
        "use_pass_object_index",
        "use_pass_uv",
    ):
        setattr(view_layer, name, bool(on.get(name, False)))


def timed(call):
    began, began_cpu = time.perf_counter(), time.process_time()
    call()
    return time.perf_counter() - began, time.process_time() - began_cpu


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--width", type=int, default=960)
    parser.add_argument("--height", type=int, default=540)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    blender.isolate_user_folder(prefix="bench-engine-user-")
    import bpy

    try:
        blender.install_zip(bpy, blender.build_zip(validate=False))
        build_scene(bpy, args.width, args.height)
        engine = blender.extension("addon.engine")
        scene, view_layer = bpy.context.scene, bpy.context.view_layer
        scene.render.engine = "ANALYTIC"
        scene.render.threads_mode, scene.render.threads = "FIXED", 1

        def f12():
            set_passes(view_layer, use_pass_combined=True)
            bpy.ops.render.render()

        def operator():
            assert bpy.ops.render.analytic_camera(passes={"SHADED"}, threads=1) == {"FINISHED"}

        runs = {"f12": [], "operator": []}
        for _ in range(args.repeat):
            for name, call in (("f12", f12), ("operator", operator)):
                runs[name].append(timed(call))
        # The run of least CPU time (this process, all threads): far less disturbed by other
        # work on a shared machine than wall time; its wall time beside it.
        best = {name: min(values, key=lambda run: run[1]) for name, values in runs.items()}
        set_passes(view_layer, use_pass_z=True)
        depth_seconds = timed(bpy.ops.render.render)
        depth = engine.last_report()
        row = dict(
            bpy=bpy.app.version_string,
            size=[args.width, args.height],
            repeat=args.repeat,
            f12_wall=best["f12"][0],
            f12_cpu=best["f12"][1],
            operator_wall=best["operator"][0],
            operator_cpu=best["operator"][1],
            operator_over_f12_cpu=best["operator"][1] / best["f12"][1],
            depth_only_wall=depth_seconds[0],
            depth_only_line=depth["line"],
            depth_only_computed=depth["computed"],
            depth_only_skipped=depth["skipped"],
            depth_only_stats={
                key: depth["stats"][key]
                for key in ("camera_rays", "shadow_rays", "geometry_evaluations")
            },
            depth_only_plan=depth["plan"],
            runs=runs,
            load=os.getloadavg()[0],
        )
        print(json.dumps(row, indent=1), flush=True)
        if args.json:
            with open(args.json, "w") as handle:
                json.dump(row, handle, indent=1)
        return 0
    finally:
        blender.disable_extension(bpy)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
