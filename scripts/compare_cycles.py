"""Compare a .blend file's analytic camera render with Cycles: difference images and counts.

With the headless Blender module (the venv of ``scripts/dev.py``)::

    .venv/bpy-5.2.3/bin/python scripts/compare_cycles.py scene.blend --out build/compare \
        [--tolerance 3e-3 3e-4] [--zip dist/analytic_surfaces-0.1.0.zip]

or inside Blender: ``blender -b scene.blend --python scripts/compare_cycles.py -- --out DIR``.

The extension is installed and the file opened as ``scripts/render_camera.py`` does (the
helpers of ``harness/blender.py``: a throw-away Blender user folder, the zip from ``--zip`` or
built from this checkout). For each
``--tolerance`` (every analytic object's preview tolerance; none given: the file's own previews)
it renders the analytic passes index, depth and normal from the scene camera, and a one-sample
Cycles render of the preview meshes through pixel centres (``harness/cycles_reference.py``), and
compares them (``core/render/compare.py``). It writes to ``--out``:

- ``coverage_diff.png``: pixels where object coverage differs, red where only the analytic render
  covers, blue where only Cycles does, yellow where both cover different objects, over the grey
  silhouette of the pixels that agree;
- ``depth_diff.png``: |Δdepth| on a log colour scale (dark blue → red over three decades below
  the largest difference) where both cover the same object;
- ``compare.md`` and ``compare.json``: per tolerance the coverage mismatches (at and off
  silhouettes, by side) and the largest/median depth and normal differences.

With several tolerances the pictures of each are ``coverage_diff_<T>.png``/``depth_diff_<T>.png``
and the plain names hold the last one. The script changes the scene (materials, render settings)
in memory only; the .blend is not saved. Exit status 0 on success, 1 on an error.
"""

import argparse
import json
import os
import sys
import tempfile

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

# blender is stdlib only; cycles_reference takes bpy as an argument: neither imports bpy.
from harness import blender, cycles_reference  # noqa: E402
from harness.compare_report import markdown  # noqa: E402

PASSES = ("index", "depth", "normal")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("blend", nargs="?", help="the .blend file (inside Blender: the open one)")
    parser.add_argument("--out", required=True, help="folder for the pictures and the report")
    parser.add_argument(
        "--tolerance",
        type=float,
        nargs="+",
        default=None,
        help="preview tolerances to compare at (default: the file's previews)",
    )
    parser.add_argument("--zip", help="extension zip to install (default: build this checkout)")
    args = parser.parse_args(argv)
    if args.tolerance is not None and any(not (value > 0.0) for value in args.tolerance):
        parser.error("--tolerance values must be positive")
    return args


def say(message):
    print("[compare] " + message, flush=True)


def compare_once(bpy, folder, label):
    """Analytic render and Cycles reference of the current scene; the comparison and objects.

    The analytic passes are a real render with the Analytic engine (Blender's render.render,
    as the camera operator renders: ``operators_render.render_passes``)."""
    operators = blender.extension("addon.operators.render")
    compare = blender.extension("core.render.compare")
    result, frame, _report = operators.render_passes(bpy.context, list(PASSES))
    objects = frame.objects
    for problem in frame.problems:
        say("left out: " + problem)
    analytic = result.passes
    cycles = cycles_reference.cycles_passes(bpy, bpy.context.scene, objects, folder, tag=label)
    return compare.compare(analytic, cycles), analytic, cycles, objects


def main(argv):
    started = blender.start_scene_script("compare_cycles.py", argv, parse_args)
    if started is None:
        return 1
    inside_blender, args = started
    import bpy

    try:
        blender.open_scene(bpy, args.blend, args.zip, inside_blender)
        compare = blender.extension("core.render.compare")
        core_render = blender.extension("core.render")
        out = os.path.abspath(args.out)
        os.makedirs(out, exist_ok=True)
        work = tempfile.mkdtemp(prefix="analytic-compare-")
        tolerances = args.tolerance or [None]
        rows = []
        for tolerance in tolerances:
            if tolerance is not None:
                for obj in blender.extension("addon.analytic_scene").analytic_objects(
                    bpy.context, for_render=True
                ):
                    obj.analytic_surface.tolerance = tolerance  # regenerates the preview
                bpy.context.view_layer.update()
            label = "file previews" if tolerance is None else f"tolerance {tolerance:g}"
            result, analytic, cycles, objects = compare_once(
                bpy, work, "file" if tolerance is None else f"{tolerance:g}"
            )
            counts = dict(
                label=label,
                tolerance=tolerance,
                objects=[o.name for o in objects],
                **result["counts"],
            )
            rows.append(counts)
            say(
                f"{label}: {counts['mismatches']} coverage mismatches of {counts['pixels']} "
                f"pixels ({counts['at_silhouette']} at silhouettes, {counts['off_silhouette']} "
                f"off); |Δdepth| max {counts['depth_max']:.3g}, median "
                f"{counts['depth_median']:.3g}; normal max {counts['normal_max_deg']:.3g}°, "
                f"median {counts['normal_median_deg']:.3g}°"
            )
            pictures = dict(
                coverage_diff=compare.coverage_image(analytic["index"], cycles["index"]),
                depth_diff=compare.depth_image(
                    result["depth_error"], covered=analytic["index"] >= 0
                ),
            )
            low, high = compare.depth_scale_range(result["depth_error"])
            counts["depth_scale"] = [low, high]
            for name, rgba in pictures.items():
                if len(tolerances) > 1:
                    core_render.write_png(os.path.join(out, f"{name}_{tolerance:g}.png"), rgba)
                core_render.write_png(os.path.join(out, f"{name}.png"), rgba)
        text = markdown(rows)
        text += (
            "\nPictures (the last row): `coverage_diff.png` — red: only the analytic render "
            "covers, blue: only Cycles, yellow: different objects, grey: agreeing coverage; "
            f"`depth_diff.png` — |Δdepth| from {rows[-1]['depth_scale'][0]:.3g} (dark blue) "
            f"to {rows[-1]['depth_scale'][1]:.3g} (red), log scale.\n"
        )
        with open(os.path.join(out, "compare.md"), "w") as handle:
            handle.write(text)
        with open(os.path.join(out, "compare.json"), "w") as handle:
            json.dump(rows, handle, indent=1)
        say(f"wrote {out}/coverage_diff.png, depth_diff.png, compare.md, compare.json")
        return 0
    except Exception as error:  # say what failed, exit 1
        import traceback

        traceback.print_exc()
        print(f"compare_cycles.py: error: {error}", file=sys.stderr, flush=True)
        return 1
    finally:
        blender.close(bpy, inside_blender)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
