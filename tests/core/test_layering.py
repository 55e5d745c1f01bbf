"""The layering at run time: importing the core never loads Blender's modules.

tests/core runs inside the bpy venv, where ``import bpy`` succeeds, so a stray Blender import in
core/ would pass every other core test. Here a fresh interpreter (no pytest, no conftest, nothing
imported before) imports ``core`` and every one of its submodules, then reports what landed in
``sys.modules``. ruff's banned-api rule (pyproject.toml, TID251) checks the same thing statically.
"""

import json
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BLENDER_MODULES = ("bpy", "bpy_extras", "mathutils")

# Run in the child: import core and walk every submodule (an import error fails the walk), then
# print the submodules imported and the loaded modules that are Blender's or below them.
CHILD = """
import json, pkgutil, sys
sys.path.insert(0, {repo!r})
import core

def fail(name):
    raise ImportError("could not import " + name)

walked = ["core"]
for info in pkgutil.walk_packages(core.__path__, "core.", onerror=fail):
    __import__(info.name)
    walked.append(info.name)
blender = sorted(m for m in sys.modules if m.split(".")[0] in {banned!r})
print(json.dumps({{"walked": walked, "blender": blender}}))
"""


def _import_core_in_fresh_interpreter():
    """Run CHILD in a new ``sys.executable``; return its report (dict of two lists)."""
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    env.pop("PYTHONSTARTUP", None)
    proc = subprocess.run(
        [sys.executable, "-c", CHILD.format(repo=REPO, banned=BLENDER_MODULES)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, "importing core failed:\n" + proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_importing_every_core_module_loads_no_blender_module():
    report = _import_core_in_fresh_interpreter()
    # The walk really went through the tree: every package's modules, down to the leaves.
    walked = set(report["walked"])
    for name in (
        "core.rays",
        "core.implicit.torus",
        "core.parametric",
        "core.deformed.surface",
        "core.render.plan",
        "core.tessellation",
        "core.formula.syntax",
    ):
        assert name in walked, name + " was not imported by the walk"
    on_disk = {
        os.path.relpath(os.path.join(root, f), REPO)[:-3].replace(os.sep, ".")
        for root, _dirs, files in os.walk(os.path.join(REPO, "core"))
        for f in files
        if f.endswith(".py")
    }
    on_disk = {m[: -len(".__init__")] if m.endswith(".__init__") else m for m in on_disk}
    assert on_disk <= walked, f"modules missed by the walk: {sorted(on_disk - walked)}"
    assert report["blender"] == [], f"importing core loaded {report['blender']}"
