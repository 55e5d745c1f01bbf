"""The manifest passes Blender's validator and the built zip holds exactly the extension."""

import os
import sys
import zipfile

import pytest

from harness import extension_build

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MODULE = "bl_ext.user_default.analytic_surfaces"

# What a user's zip may hold at its top level; everything else is development material.
ALLOWED_TOP_LEVEL = {"__init__.py", "blender_manifest.toml", "LICENSE", "addon", "core"}
REQUIRED = (
    "__init__.py",
    "blender_manifest.toml",
    "LICENSE",
    "core/__init__.py",
    "addon/__init__.py",
)
FORBIDDEN_PREFIXES = (
    "tests/",
    "scripts/",
    "harness/",
    "docs/",
    ".venv/",
    ".cache/",
    ".ci/",
    ".git/",
    "requirements/",
    "build/",
    "dist/",
)


@pytest.fixture(scope="module")
def zip_names(extension_zip):
    with zipfile.ZipFile(extension_zip) as zf:
        return zf.namelist()


def test_blender_validate_passes_on_the_repo(bpy_module):
    eb = extension_build
    ext = eb.find_blender_ext(None)
    out = eb.validate(REPO, ext, sys.executable)  # raises ExtensionBuildError on failure
    assert "Success" in out


def test_blender_validate_passes_on_the_built_zip(bpy_module, extension_zip):
    eb = extension_build
    ext = eb.find_blender_ext(None)
    eb.validate(extension_zip, ext, sys.executable)


def test_zip_name_is_id_and_version(extension_zip):
    assert os.path.basename(extension_zip) == "analytic_surfaces-0.1.0.zip"


@pytest.mark.parametrize("name", REQUIRED)
def test_zip_contains(zip_names, name):
    assert name in zip_names


def test_zip_holds_no_development_files(zip_names):
    bad = [
        n
        for n in zip_names
        if n.startswith(FORBIDDEN_PREFIXES)
        or "__pycache__/" in n
        or n.endswith(".pyc")
        or any(part.startswith(".") for part in n.split("/"))
    ]
    assert bad == []


def test_zip_top_level_is_only_the_extension(zip_names):
    top = {n.split("/", 1)[0] for n in zip_names}
    assert top <= ALLOWED_TOP_LEVEL, f"unexpected in the zip: {sorted(top - ALLOWED_TOP_LEVEL)}"


def test_no_python_file_mentions_bl_info(extension_zip):
    # Any .py containing `bl_info` makes Blender treat the package as a legacy add-on.
    with zipfile.ZipFile(extension_zip) as zf:
        offenders = [n for n in zf.namelist() if n.endswith(".py") and b"bl_info" in zf.read(n)]
    assert offenders == []


def test_installed_extension_is_enabled(bpy_module):
    assert MODULE in bpy_module.context.preferences.addons
    assert MODULE in sys.modules


def test_installed_from_the_user_repository(bpy_module, addon_module):
    repo_dir = bpy_module.utils.user_resource("EXTENSIONS", path="user_default")
    installed = os.path.realpath(os.path.dirname(addon_module.__file__))
    assert installed == os.path.realpath(os.path.join(repo_dir, "analytic_surfaces"))
    assert os.environ["BLENDER_USER_RESOURCES"] in repo_dir  # not the developer's own Blender


def test_addon_module_reaches_core_and_addon(addon_module):
    assert addon_module.__name__ == MODULE
    assert addon_module.core.__name__ == MODULE + ".core"
    assert addon_module.addon.__name__ == MODULE + ".addon"
    assert callable(addon_module.register) and callable(addon_module.unregister)


def test_still_enabled_after_scene_reset(bpy_module, clean_scene):
    bpy_module.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    assert MODULE in bpy_module.context.preferences.addons
    assert len(bpy_module.data.objects) == 0
