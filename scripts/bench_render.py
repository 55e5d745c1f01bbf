"""Benchmark the analytic camera render against Cycles and against computing every effect.

    .venv/bpy-5.2.3/bin/python scripts/bench_render.py [--width 1920 --height 1080] [--threads 1]
        [--out docs/benchmarks]

A scene of ten analytic objects of every family the add-on offers (sphere, plane, cylinder, cone,
torus and quadrics), added with the Add operators, two lights (a sun and a point light) and a
camera. In one run it times:

- the analytic render of each pass alone, and of every pass together, as planned
  (``core.render.make_plan``: only what the passes need), through the Analytic engine as the
  camera operator renders (``addon.operators.render.render_passes``: Blender's ``render.render``);
- the same with ``everything=True`` (every pass, no culling, a shadow ray from every hit pixel
  to every light) — the time the plan saves;
- a one-sample CPU Cycles render of the preview meshes at the same resolution (its default
  materials; scene sync and BVH build included, as a user waits for them).

The extension is built from this checkout and installed like a user into a temporary Blender
user folder. Writes ``render.md`` (and ``render.json``) into ``--out``. A script, not a test:
numbers depend on the machine.
"""

import argparse
import importlib
import importlib.util
import json
import os
import platform
import sys
import tempfile
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from harness import blender  # noqa: E402  (stdlib only: bpy is not imported by it)
from harness.bench_scene import build_scene  # noqa: E402

MODULE = blender.MODULE
LOAD = [0.0]  # load average when the run started


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--width", type=int, default=1920)
    parser.add_argument("--height", type=int, default=1080)
    parser.add_argument("--out", default=os.path.join(REPO, "docs", "benchmarks"))
    parser.add_argument("--repeat", type=int, default=1, help="analytic timings: best of N")
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        help="render worker threads (default 1: CPU time is the render's cost; "
        "scripts/bench_povray.py measures 1 against 2 threads)",
    )
    return parser.parse_args(argv)


def time_analytic(bpy, passes, everything, repeat, threads=1):
    """Best of ``repeat`` renders of ``passes`` through the Analytic engine (the camera
    operator's path: Blender's render.render, the engine's plan, the Render Result)."""
    operators = importlib.import_module(MODULE + ".addon.operators.render")
    best = None
    for _ in range(repeat):
        began, began_cpu = time.perf_counter(), time.process_time()
        result, frame, _ = operators.render_passes(bpy.context, passes, everything, threads=threads)
        done, done_cpu = time.perf_counter(), time.process_time()
        plan = frame.plan
        # CPU time of this process (all its threads): what the render costs, and far less
        # disturbed than wall time by other work on a shared machine. "plan" is the rest of
        # the wall time beside the tiles: the scene, the plan and Blender's render pipeline.
        row = dict(
            passes=",".join(plan.passes),
            everything=everything,
            plan_seconds=(done - began) - result.stats["seconds"],
            wall_seconds=done - began,
            seconds=done_cpu - began_cpu,
            stats=result.stats,
            plan=plan.describe(),
        )
        if best is None or row["seconds"] < best["seconds"]:
            best = row
    stats = best["stats"]
    best["rays"] = stats["camera_rays"] + stats["shadow_rays"]
    best["rays_per_second"] = best["rays"] / best["seconds"]
    return best, result


def time_cycles(bpy, width, height):
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 1
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    path = os.path.join(tempfile.mkdtemp(prefix="bench-render-cycles-"), "cycles.png")
    scene.render.filepath = path
    began, began_cpu = time.perf_counter(), time.process_time()
    bpy.ops.render.render(write_still=True)
    seconds, cpu = time.perf_counter() - began, time.process_time() - began_cpu
    faces = sum(len(obj.data.polygons) for obj in scene.objects if obj.type == "MESH")
    return dict(
        seconds=seconds,
        cpu_seconds=cpu,
        rays_per_second=width * height / seconds,
        faces=faces,
        threads=scene.render.threads,
    )


def write_report(out, rows, cycles, args, bpy, full_result):
    os.makedirs(out, exist_ok=True)
    render = importlib.import_module(MODULE + ".core.render")
    render.write_png(
        os.path.join(out, "render_shaded.png"),
        render.visualize("shaded", full_result.passes["shaded"][::2, ::2]),
    )
    with open(os.path.join(out, "render.json"), "w") as handle:
        json.dump(dict(rows=rows, cycles=cycles), handle, indent=1)
    planned_all = next(
        r for r in rows if r["passes"] == "depth,normal,index,uv,shaded" and not r["everything"]
    )
    naive = next(r for r in rows if r["everything"])
    shaded = next(r for r in rows if r["passes"] == "shaded" and not r["everything"])
    depth = next(r for r in rows if r["passes"] == "depth" and not r["everything"])
    lines = [
        "# Camera render benchmark",
        "",
        f"Generated by `scripts/bench_render.py` on {platform.machine()} with "
        f"{os.cpu_count()} CPU cores, bpy {bpy.app.version_string}, Python "
        f"{platform.python_version()}. Scene: ten analytic objects (plane, 2 spheres, torus, "
        f"cylinder, cone, frustum, ellipsoid, paraboloid, one-sheet hyperboloid), a sun and a "
        f"point light, {args.width}×{args.height} pixels, one camera ray per pixel. Load "
        f"average {LOAD[0]:.1f} at the start, {os.getloadavg()[0]:.1f} at the end (a shared "
        f"machine makes times noisy; each analytic time is the best of {args.repeat}).",
        "",
        "![shaded](render_shaded.png)",
        "",
        "## Analytic render, per requested pass (as planned) and computing every effect",
        "",
        f"Times are CPU seconds of the NumPy render on {args.threads} worker thread(s), wall "
        "seconds in brackets.",
        "",
        "| passes | plan | CPU s (wall) | camera rays | shadow rays | skipped shadow rays | "
        "instance tests (of) | geometry evaluations | rays/s |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in rows:
        s = row["stats"]
        lines.append(
            f"| {row['passes']} | {'everything' if row['everything'] else 'planned'} | "
            f"{row['seconds']:.2f} ({row['wall_seconds']:.2f}) | {s['camera_rays']:,} | "
            f"{s['shadow_rays']:,} | "
            f"{s['shadow_rays_skipped']:,} | {s['instance_tests']:,} "
            f"({s['instance_tests_without_culling']:,}) | {s['geometry_evaluations']:,} | "
            f"{row['rays_per_second']:,.0f} |"
        )
    lines += [
        "",
        f"- Time saved by the plan for all five passes: {naive['seconds']:.2f} s → "
        f"{planned_all['seconds']:.2f} s ({naive['seconds'] / planned_all['seconds']:.2f}×); "
        f"for the shaded image alone {naive['seconds'] / shaded['seconds']:.2f}×, for depth "
        f"alone {naive['seconds'] / depth['seconds']:.2f}× faster than computing everything.",
        "- Geometry evaluations: hits whose normal, uv and error bound were computed (0 for depth "
        "or index alone: the implicit roots only). Instance tests: camera ray × object pairs "
        "intersected after bounds culling, against rays × objects.",
        "- Plan of the shaded render: " + "; ".join(shaded["plan"]),
        "",
        "## Cycles, one sample, preview meshes, same resolution and run",
        "",
        f"{cycles['seconds']:.2f} s wall, {cycles['cpu_seconds']:.2f} s CPU over all its "
        f"threads, for {args.width * args.height:,} pixels "
        f"({cycles['rays_per_second']:,.0f} camera samples/s, {cycles['faces']:,} faces, CPU, "
        f"{cycles['threads']} threads, default materials, sync and BVH build included). The "
        f"analytic shaded render took {shaded['seconds']:.2f} s CPU, "
        f"{shaded['seconds'] / cycles['cpu_seconds']:.2f}× Cycles' CPU time, in pure NumPy on "
        f"the exact surfaces; depth alone {depth['seconds']:.2f} s. Cycles also bounces light (its "
        f"default bounces with "
        f"one sample), which the Lambert render does not.",
        "",
    ]
    with open(os.path.join(out, "render.md"), "w") as handle:
        handle.write("\n".join(lines))
    print("\n".join(lines), flush=True)


def main(argv):
    args = parse_args(argv)
    LOAD[0] = os.getloadavg()[0]
    blender.isolate_user_folder(prefix="bench-render-user-")
    import bpy

    try:
        blender.install_zip(bpy, blender.build_zip(validate=False))
        build_scene(bpy, args.width, args.height)
        rows = []
        for passes in (
            ["depth"],
            ["index"],
            ["normal"],
            ["uv"],
            ["shaded"],
            ["depth", "normal", "index", "uv", "shaded"],
        ):
            row, result = time_analytic(bpy, passes, False, args.repeat, args.threads)
            rows.append(row)
            print(f"[bench] {row['passes']}: {row['seconds']:.2f} s", flush=True)
        full_result = result
        row, _ = time_analytic(bpy, [], True, args.repeat, args.threads)
        rows.append(row)
        print(f"[bench] everything: {row['seconds']:.2f} s", flush=True)
        cycles = time_cycles(bpy, args.width, args.height)
        print(f"[bench] cycles: {cycles['seconds']:.2f} s", flush=True)
        write_report(args.out, rows, cycles, args, bpy, full_result)
        return 0
    finally:
        blender.disable_extension(bpy)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
