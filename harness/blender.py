"""Isolated Blender user folder, build of the zip and its install, shared by scripts and tests.

Stdlib only (``bpy`` is passed in, never imported here): :func:`isolate_user_folder` must run
before ``import bpy``, because only bpy reads ``BLENDER_USER_RESOURCES``, once, at import.
"""

import importlib
import os
import shutil
import sys
import tempfile

from harness import extension_build

#: The repository root (the extension's source folder).
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXTENSION_ID = "analytic_surfaces"
REPO_MODULE = "user_default"
#: The installed extension's package name inside Blender.
MODULE = f"bl_ext.{REPO_MODULE}.{EXTENSION_ID}"

#: Variables that would win over BLENDER_USER_RESOURCES or add other extension repositories:
#: always cleared, so every script and test run is isolated alike.
OVERRIDING_VARS = (
    "BLENDER_USER_CONFIG",
    "BLENDER_USER_SCRIPTS",
    "BLENDER_USER_EXTENSIONS",
    "BLENDER_USER_DATAFILES",
    "BLENDER_SYSTEM_SCRIPTS",
    "BLENDER_SYSTEM_EXTENSIONS",
)


class HarnessError(RuntimeError):
    """Isolating, building or installing failed; the message says why."""


def isolate_user_folder(resources=None, prefix="analytic-surfaces-user-"):
    """Point Blender's user folders at a fresh folder; must run before ``import bpy``.

    Parameters
    ----------
    resources : str, optional
        The folder to use: removed first when it exists, then made. Default: a new temporary
        folder named with ``prefix``.
    prefix : str
        Prefix of the temporary folder when ``resources`` is not given.

    Returns
    -------
    str
        The folder ``BLENDER_USER_RESOURCES`` now names.
    """
    if "bpy" in sys.modules:
        raise HarnessError("bpy was imported before the user folders could be isolated")
    if resources is None:
        resources = tempfile.mkdtemp(prefix=prefix)
    else:
        if os.path.isdir(resources):
            shutil.rmtree(resources)
        os.makedirs(resources)
    for name in OVERRIDING_VARS:
        os.environ.pop(name, None)
    os.environ["BLENDER_USER_RESOURCES"] = resources
    return resources


def build_zip(dist_dir=None, validate=True):
    """Validate (optionally) and build the zip of this checkout with Blender's own builder.

    Uses the bpy wheel of this interpreter. ``dist_dir`` defaults to a new temporary folder.
    Returns the zip's path.
    """
    if dist_dir is None:
        dist_dir = tempfile.mkdtemp(prefix="analytic-surfaces-dist-")
    blender_ext = extension_build.find_blender_ext(None)  # this interpreter's bpy wheel
    if validate:
        extension_build.validate(REPO, blender_ext, sys.executable)
    return extension_build.build(REPO, dist_dir, blender_ext, sys.executable)


def is_enabled(bpy):
    """Whether the extension is enabled in ``bpy``'s preferences and imported."""
    return MODULE in bpy.context.preferences.addons and MODULE in sys.modules


def install_zip(bpy, zip_path):
    """Install and enable ``zip_path`` as a user does (``package_install_files``).

    Raises
    ------
    HarnessError
        The install raised, did not finish, or left the extension disabled.
    """
    try:
        result = bpy.ops.extensions.package_install_files(
            filepath=zip_path, repo=REPO_MODULE, enable_on_install=True
        )
    except Exception as exc:
        raise HarnessError(f"installing {zip_path} failed: {exc}") from exc
    if result != {"FINISHED"}:
        raise HarnessError(f"installing {zip_path} returned {sorted(result)}")
    if not is_enabled(bpy):
        raise HarnessError(
            f"{MODULE} was installed from {zip_path} but is not enabled (see "
            "Blender's messages above)"
        )


def extension(name):
    """A module of the installed extension, e.g. ``extension("addon.analytic_scene")``."""
    return importlib.import_module(f"{MODULE}.{name}")


def disable_extension(bpy):
    """Disable the extension (bpy 4.2 can segfault at exit with its classes registered)."""
    if bpy is not None and MODULE in bpy.context.preferences.addons:
        import addon_utils

        addon_utils.disable(MODULE, default_set=True)


def script_argv(argv):
    """``(inside_blender, argv)``: inside Blender only the arguments after ``--`` are the script's.

    For the scripts that run both as ``blender -b file.blend --python script.py -- ARGS`` and as
    ``python script.py file.blend ARGS`` with the bpy wheel.
    """
    inside_blender = "bpy" in sys.modules
    if inside_blender:
        argv = argv[argv.index("--") + 1 :] if "--" in argv else []
    return inside_blender, argv


def start_scene_script(script, argv, parse_args):
    """Parse a scene script's arguments and, outside Blender, isolate the user folder.

    The start of the scripts that open a ``.blend`` (render_camera.py, compare_cycles.py); runs
    before ``import bpy``. Outside Blender the file must be named.

    Parameters
    ----------
    script : str
        The script's file name, for the error message.
    argv : list of str
        ``sys.argv[1:]`` (inside Blender, the whole command line: see :func:`script_argv`).
    parse_args : callable
        The script's parser: the argument list → a namespace with ``blend``.

    Returns
    -------
    tuple (bool, argparse.Namespace) or None
        ``(inside_blender, args)``; None when no ``.blend`` was given outside Blender (the error
        is printed on stderr).
    """
    inside_blender, argv = script_argv(argv)
    args = parse_args(argv)
    if not inside_blender:
        if not args.blend:
            print(f"{script}: error: give the .blend file", file=sys.stderr)
            return None
        isolate_user_folder(prefix="analytic-render-user-")
    return inside_blender, args


def open_scene(bpy, blend, zip_path, inside_blender):
    """Outside Blender: install the extension (``zip_path``, or built) and open ``blend``.

    Inside Blender the open file is used. Either way the extension ends enabled.
    """
    import addon_utils

    if not inside_blender:
        install_zip(bpy, build_zip(validate=False) if zip_path is None else zip_path)
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(blend), load_ui=False)
    if MODULE not in bpy.context.preferences.addons:
        addon_utils.enable(MODULE, default_set=True)


def close(bpy, inside_blender):
    """Outside Blender: disable the extension again (bpy 4.2 crashes at exit otherwise)."""
    if not inside_blender:
        disable_extension(bpy)
