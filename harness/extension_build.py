"""Validate and build the extension zip with Blender's own builder (stdlib only).

Blender ships its extension command line, ``blender_ext.py``, inside the bpy wheel at
``<site-packages>/bpy/<X.Y>/scripts/addons_core/bl_pkg/cli/blender_ext.py``. Running it with a
Python that has bpy installed is the same as ``blender --command extension validate|build`` with a
real Blender: like Blender, we pass the tag list Blender ships
(``_bpy_internal/extensions/tags.py``) so unknown tags fail here too.

Used by ``scripts/dev.py`` (which may run under any python3, so this module imports only the
standard library and keeps to old syntax) and by ``harness.blender.build_zip`` (the tests' and
scripts' build)::

    from harness import extension_build
    extension_build.validate(repo_root)
    zip_path = extension_build.build(repo_root, out_dir)
"""

import glob
import os
import re
import subprocess
import sys

_CLI_GLOB = os.path.join(
    "bpy", "[0-9]*.[0-9]*", "scripts", "addons_core", "bl_pkg", "cli", "blender_ext.py"
)


class ExtensionBuildError(RuntimeError):
    """Blender's validator or builder refused the package; the message holds its output."""


def _site_packages_of(python_exe):
    """The purelib/platlib folders of another interpreter (for example a venv's python)."""
    code = (
        "import sysconfig, json; p = sysconfig.get_paths(); "
        "print(json.dumps(sorted({p['purelib'], p['platlib']})))"
    )
    out = subprocess.check_output([python_exe, "-c", code], universal_newlines=True)
    import json

    return json.loads(out)


def _search_dirs(where):
    if where is None:
        # The running interpreter: its sys.path (bpy may come from a venv or PYTHONPATH).
        return [p for p in sys.path if p and os.path.isdir(p)]
    where = os.fspath(where)
    if os.path.isdir(where):
        return [where]
    if os.path.isfile(where):
        return _site_packages_of(where)
    raise FileNotFoundError(
        f"find_blender_ext: {where!r} is neither a Python executable nor a site-packages folder"
    )


def find_blender_ext(where=None):
    """Path of ``blender_ext.py`` inside an installed bpy wheel.

    Parameters
    ----------
    where : path to a Python executable, or to a site-packages folder, or None
        None searches the running interpreter's ``sys.path`` (without importing bpy).

    Raises FileNotFoundError when no bpy with the extension CLI is installed there.
    """
    dirs = _search_dirs(where)
    for d in dirs:
        hits = sorted(glob.glob(os.path.join(d, _CLI_GLOB)))
        if hits:
            return hits[-1]
    raise FileNotFoundError(
        "blender_ext.py not found: no bpy wheel with bpy/<X.Y>/scripts/addons_core/bl_pkg/cli/ in "
        + ", ".join(dirs)
        + " (run `python3 scripts/dev.py setup` to make the venv)"
    )


def _python_for(blender_ext, python):
    """blender_ext.py needs Python 3.11+ (tomllib); by default the interpreter bpy belongs to."""
    if python is not None:
        return os.fspath(python)
    # <prefix>/lib/pythonX.Y/site-packages/bpy/X.Y/scripts/... -> the venv's bin/python if any.
    parts = os.path.abspath(blender_ext).split(os.sep)
    if "lib" in parts:
        prefix = os.sep.join(parts[: len(parts) - 1 - parts[::-1].index("lib")])
        for name in ("bin/python3", "bin/python", "Scripts/python.exe"):
            candidate = os.path.join(prefix, name)
            if os.path.isfile(candidate):
                return candidate
    return sys.executable


def _tags_file(blender_ext):
    # bl_pkg/cli/blender_ext.py -> scripts/modules/_bpy_internal/extensions/tags.py
    scripts = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(blender_ext))))
    path = os.path.join(scripts, "modules", "_bpy_internal", "extensions", "tags.py")
    return path if os.path.isfile(path) else None


def _run(args, blender_ext, python):
    blender_ext = os.fspath(blender_ext) if blender_ext else find_blender_ext(python)
    cmd = [_python_for(blender_ext, python), blender_ext] + args
    tags = _tags_file(blender_ext)
    if tags:
        cmd[3:3] = ["--valid-tags", tags]  # after the sub-command name
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if proc.returncode != 0:
        raise ExtensionBuildError(
            "{} failed (exit {}):\n{}".format(" ".join(cmd[1:3]), proc.returncode, proc.stdout)
        )
    return proc.stdout


def read_manifest_id_version(src):
    """(id, version) from ``blender_manifest.toml`` (a plain parse: works without tomllib)."""
    path = os.path.join(os.fspath(src), "blender_manifest.toml")
    with open(path, encoding="utf-8") as fh:
        text = fh.read().split("\n[", 1)[0]  # top-level keys only
    found = {}
    for key in ("id", "version"):
        m = re.search(rf'^\s*{key}\s*=\s*"([^"]*)"', text, re.MULTILINE)
        if not m:
            raise ExtensionBuildError(f'{path}: no top-level {key} = "..."')
        found[key] = m.group(1)
    return found["id"], found["version"]


def validate(src, blender_ext=None, python=None):
    """Run Blender's ``validate`` on a source folder or a built zip; raise on failure.

    Returns the validator's output. ``blender_ext`` defaults to ``find_blender_ext(python)``.
    """
    return _run(["validate", os.fspath(src)], blender_ext, python)


def build(src, out_dir, blender_ext=None, python=None):
    """Build ``<out_dir>/<id>-<version>.zip`` with Blender's builder and return its path.

    ``out_dir`` is created when missing; an older zip of the same name is replaced.
    """
    src = os.path.abspath(os.fspath(src))
    out_dir = os.path.abspath(os.fspath(out_dir))
    os.makedirs(out_dir, exist_ok=True)
    ext_id, version = read_manifest_id_version(src)
    zip_path = os.path.join(out_dir, f"{ext_id}-{version}.zip")
    if os.path.exists(zip_path):
        os.remove(zip_path)
    _run(["build", "--source-dir", src, "--output-filepath", zip_path], blender_ext, python)
    if not os.path.isfile(zip_path):
        raise ExtensionBuildError("build reported success but wrote no " + zip_path)
    return zip_path


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--python", help="interpreter with bpy installed (default: this one)")
    parser.add_argument(
        "--src", default=os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    )
    parser.add_argument(
        "--out", default=None, help="build into this folder (default: validate only)"
    )
    ns = parser.parse_args()
    ext = find_blender_ext(ns.python)
    print(validate(ns.src, ext, ns.python), end="")
    if ns.out:
        print(build(ns.src, ns.out, ext, ns.python))
