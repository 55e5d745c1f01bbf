"""Check the analytic normals of a .blend against Blender's own, from the command line.

Run with the Python of a bpy venv (``python3 scripts/dev.py setup`` makes it)::

    .venv/bpy-5.2.3/bin/python scripts/check_normals.py scene.blend [--all] [--zip ZIP]
                                                          [--samples N]

It is the check of *Object › Check Analytic Normals* (``addon/normal_check.py``, called here, not
repeated), run headless so that it can guard a pipeline:

1. Blender's user folders are pointed at a fresh temporary folder before bpy is imported (your
   own Blender configuration is never read or written), and the extension zip is installed there
   as a user installs it (``harness/blender.py``). Without ``--zip`` the zip is built from this
   checkout with Blender's own builder (``harness/extension_build.py``).
2. The .blend is opened; the selected analytic objects are checked, or all of them with
   ``--all`` (or when none is selected).
3. Per object and method (``mesh``: evaluated corner normals; ``ray_cast``: ``Scene.ray_cast``;
   ``naive``: the plain-matrix map, for reference) it prints the mean and largest angle to the
   exact world normals, the expected tessellation error and the verdict, with notes on known
   causes.

Exit status: 0 when nothing is flagged, 1 when an object is flagged or could not be checked
(unsupported modifier, singular transform), 2 when the check could not run (no such file, no
analytic object, the extension did not install).
"""

import argparse
import os
import shutil
import sys
import tempfile

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from harness import blender  # noqa: E402  (stdlib only: bpy is not imported by it)

#: The imported bpy module once ``run`` has imported it, so ``main`` can disable the extension
#: whatever happened.
state = {"bpy": None}


class CheckError(Exception):
    """The check could not run; the message says why."""


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("blend", help="the .blend file to check")
    parser.add_argument(
        "--all", action="store_true", help="check every analytic object, not only the selected ones"
    )
    parser.add_argument(
        "--zip", help="the extension zip to install (default: build one from this checkout)"
    )
    parser.add_argument(
        "--samples",
        type=int,
        default=None,
        help="sample points per object (default: the operator's)",
    )
    args = parser.parse_args(argv)
    if args.samples is not None and args.samples < 1:
        parser.error("--samples must be at least 1")
    return args


def say(message):
    print("[check_normals] " + message, flush=True)


def run(args, tmp):
    blend = os.path.abspath(args.blend)
    if not os.path.isfile(blend):
        raise CheckError("no .blend file at " + blend)
    zip_path = (
        os.path.abspath(args.zip) if args.zip else blender.build_zip(os.path.join(tmp, "dist"))
    )
    if not os.path.isfile(zip_path):
        raise CheckError(
            f"no extension zip at {zip_path} (build it with `python3 scripts/dev.py build`)"
        )
    try:
        blender.isolate_user_folder(os.path.join(tmp, "blender_user"))
    except blender.HarnessError as exc:
        raise CheckError(str(exc)) from None

    import bpy

    state["bpy"] = bpy
    say(f"Blender {bpy.app.version_string}; extension from {zip_path}")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    try:
        blender.install_zip(bpy, zip_path)
    except blender.HarnessError as exc:
        raise CheckError(str(exc)) from None
    check = blender.extension("addon.normal_check")

    bpy.ops.wm.open_mainfile(filepath=blend)
    context = bpy.context
    context.view_layer.update()  # matrix_world is stale until then
    objects = check.analytic_objects(context, selected_only=not args.all)
    if not objects:
        raise CheckError("no analytic objects in " + blend)
    samples = check.DEFAULT_SAMPLES if args.samples is None else args.samples
    say(f"checking {os.path.basename(blend)} ({len(objects)} object(s), {samples} samples each)")
    results = check.check_objects(
        objects, context.evaluated_depsgraph_get(), context.scene, samples
    )
    for result in results:
        print("\n".join(result.lines()), flush=True)
    flagged = [result.name for result in results if result.flagged]
    if flagged:
        say(
            "FLAGGED: {} of {} object(s): {}".format(len(flagged), len(results), ", ".join(flagged))
        )
        return 1
    say(f"ok: {len(results)} object(s) agree within the tessellation error")
    return 0


def main(argv):
    args = parse_args(argv)
    tmp = tempfile.mkdtemp(prefix="analytic-surfaces-check-")
    try:
        status = run(args, tmp)
    except CheckError as exc:
        print(f"check_normals.py: error: {exc}", file=sys.stderr, flush=True)
        status = 2
    except Exception:
        import traceback

        traceback.print_exc()
        print(
            "check_normals.py: error: unexpected failure (traceback above)",
            file=sys.stderr,
            flush=True,
        )
        status = 2
    try:
        blender.disable_extension(state["bpy"])  # Blender 4.2 can crash at exit otherwise
    except Exception as exc:
        print(
            f"check_normals.py: error: disabling {blender.MODULE} failed: {exc}",
            file=sys.stderr,
            flush=True,
        )
        status = 2
    shutil.rmtree(tmp, ignore_errors=True)
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
