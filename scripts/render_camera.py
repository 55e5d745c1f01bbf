"""Render a .blend file's scene camera onto its analytic surfaces: Blender Images and PNG files.

With the headless Blender module (the venv of ``scripts/dev.py``)::

    .venv/bpy-5.2.3/bin/python scripts/render_camera.py scene.blend --passes depth,normal,shaded \
        --out build/render [--zip dist/analytic_surfaces-0.1.0.zip] [--everything] [--save]

or inside Blender, with the extension installed::

    blender -b scene.blend --python scripts/render_camera.py -- --passes shaded --out /tmp/r

Outside Blender the extension zip is installed like a user would (``--zip``, or built from this
checkout with Blender's builder) into a temporary Blender user folder, so the user's own
configuration is never touched. A thin wrapper over the render path F12 takes: the camera
operator's function (``addon.operators.render.render_camera``) sets Render Engine to Analytic and
the View Layer's pass toggles of ``--passes`` for one ``bpy.ops.render.render`` (the render
depsgraph, the engine's plan, its Render Result) and puts them back. It prints the plan (what
is traced and what is skipped), the engine's log line and the ray counts, writes
``analytic_<pass>.png`` per pass into ``--out`` and ``report.json``; with
``--save`` it also saves the .blend holding the Blender Images (``Analytic <Pass>``, raw float
values) as ``--out/render.blend``. Exit status 0 on success, 1 on an error (said on stderr).
"""

import argparse
import json
import os
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from harness import blender  # noqa: E402  (stdlib only: bpy is not imported by it)

PASSES = ("depth", "normal", "index", "uv", "shaded")


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("blend", nargs="?", help="the .blend file (inside Blender: the open one)")
    parser.add_argument(
        "--passes",
        default="shaded",
        help=f"comma-separated, of {','.join(PASSES)} (default shaded)",
    )
    parser.add_argument("--out", required=True, help="folder for the PNGs and report.json")
    parser.add_argument("--zip", help="extension zip to install (default: build this checkout)")
    parser.add_argument(
        "--everything",
        action="store_true",
        help="compute every pass and effect, no culling (benchmark baseline)",
    )
    parser.add_argument("--save", action="store_true", help="also save OUT/render.blend")
    args = parser.parse_args(argv)
    args.passes = [name.strip() for name in args.passes.split(",") if name.strip()]
    unknown = sorted(set(args.passes) - set(PASSES))
    if unknown:
        parser.error(f"unknown passes {unknown}; known: {','.join(PASSES)}")
    return args


def main(argv):
    started = blender.start_scene_script("render_camera.py", argv, parse_args)
    if started is None:
        return 1
    inside_blender, args = started
    import bpy

    try:
        blender.open_scene(bpy, args.blend, args.zip, inside_blender)
        operators = blender.extension("addon.operators.render")
        os.makedirs(args.out, exist_ok=True)
        report = operators.render_camera(
            bpy.context, args.passes, os.path.abspath(args.out), everything=args.everything
        )
        for line in report["plan"]:
            print("[render] plan: " + line, flush=True)
        for problem in report["problems"]:
            print("[render] left out: " + problem, flush=True)
        print("[render] engine: " + report["line"], flush=True)
        print("[render] " + operators.summary(report), flush=True)
        print("[render] counts: " + json.dumps(report["stats"]), flush=True)
        with open(os.path.join(args.out, "report.json"), "w") as handle:
            json.dump(report, handle, indent=1)
        if args.save:
            for image in bpy.data.images:
                if image.name.startswith("Analytic "):
                    image.pack()
            bpy.ops.wm.save_as_mainfile(
                filepath=os.path.abspath(os.path.join(args.out, "render.blend")), copy=True
            )
        return 0
    except Exception as error:  # say what failed, exit 1
        import traceback

        traceback.print_exc()
        print(f"render_camera.py: error: {error}", file=sys.stderr, flush=True)
        return 1
    finally:
        blender.close(bpy, inside_blender)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
