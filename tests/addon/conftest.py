"""Add-on tests run against the BUILT ZIP, installed into headless bpy the way a user installs it.

At import time (before any test module imports bpy) this conftest:

1. points Blender's user folders (``BLENDER_USER_RESOURCES``) at a fresh temporary folder
   (``harness.blender.isolate_user_folder``, which clears the ``BLENDER_USER_*`` overrides), so the
   run never reads or writes the developer's own Blender configuration, whatever HOME is;
2. imports bpy (when that fails, every test module in tests/addon is reported as skipped with the
   reason, unless ``ANALYTIC_SURFACES_REQUIRE_BPY=1`` is set, as ``scripts/dev.py test`` does,
   in which case it is an error);
3. builds the zip with Blender's own builder (``harness.blender.build_zip``) into that folder;
4. installs it with ``bpy.ops.extensions.package_install_files(..., repo="user_default",
   enable_on_install=True)`` and checks that ``bl_ext.user_default.analytic_surfaces`` is enabled.

Fixtures: ``bpy_module`` (session), ``addon_module`` (the installed package, with ``.core`` and
``.addon`` imported), ``extension_zip`` (path of the built zip), ``blender_version`` (tuple) and
``clean_scene`` (autouse: an empty scene before every test, extension still enabled).

At exit (pytest_unconfigure) the extension is disabled, because bpy 4.2 can segfault at exit when
operators, timers or handlers are left registered.
"""

import importlib
import os
import shutil
import tempfile
import traceback

import pytest

from harness import blender

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MODULE = blender.MODULE

_REQUIRE_BPY = os.environ.get("ANALYTIC_SURFACES_REQUIRE_BPY") == "1"
_HOW_TO = "run `python3 scripts/dev.py test` (it makes a venv with bpy)"


class _State:
    tmp = None  # session folder: Blender user resources + the built zip
    bpy = None
    skip_reason = None  # bpy not importable in a plain Python run
    error = None  # build or install failed: every add-on test fails with this
    zip_path = None


def _bootstrap():
    _State.tmp = tempfile.mkdtemp(prefix="analytic-surfaces-bpy-")
    try:
        blender.isolate_user_folder(os.path.join(_State.tmp, "blender-user"))
    except blender.HarnessError as exc:  # bpy imported already: isolation would be a lie
        _State.error = str(exc)
        return

    try:
        import bpy
    except ImportError as exc:
        reason = f"bpy not importable ({exc}): {_HOW_TO}"
        if _REQUIRE_BPY:
            _State.error = reason
        else:
            _State.skip_reason = reason
        return
    _State.bpy = bpy

    try:
        _State.zip_path = blender.build_zip(os.path.join(_State.tmp, "dist"))
        blender.install_zip(bpy, _State.zip_path)
    except Exception:
        _State.error = "building/installing the extension failed:\n" + traceback.format_exc()


def _is_enabled():
    return blender.is_enabled(_State.bpy)


def _ensure_enabled():
    if not _is_enabled():
        import addon_utils

        addon_utils.enable(MODULE, default_set=True, handle_error=None)
        if not _is_enabled():
            raise RuntimeError("could not re-enable " + MODULE)


_bootstrap()


class _SkippedModule(pytest.Module):
    def collect(self):
        pytest.skip(_State.skip_reason, allow_module_level=True)


def pytest_pycollect_makemodule(module_path, parent):
    # Reported as "SKIPPED [1] tests/addon/test_x.py: bpy not importable ..." with -ra, before the
    # module (which may `import bpy` at the top) is imported.
    if _State.skip_reason is not None:
        return _SkippedModule.from_parent(parent, path=module_path)
    return None


def pytest_report_header(config):
    if _State.bpy is not None:
        return (
            f"bpy {_State.bpy.app.version_string} ({os.path.dirname(_State.bpy.__file__)});"
            f" extension {MODULE} from {_State.zip_path}"
        )
    return "bpy: " + (_State.skip_reason or _State.error or "?").splitlines()[0]


def pytest_unconfigure(config):
    bpy = _State.bpy
    if bpy is not None and MODULE in bpy.context.preferences.addons:
        import addon_utils

        addon_utils.disable(MODULE, default_set=True)
    if _State.tmp is not None:
        shutil.rmtree(_State.tmp, ignore_errors=True)


# --------------------------------------------------------------------------- fixtures


def _fail_if_broken():
    if _State.error is not None:
        pytest.fail(_State.error, pytrace=False)


@pytest.fixture(scope="session")
def bpy_module():
    """The imported bpy module (after the extension was installed and enabled)."""
    _fail_if_broken()
    return _State.bpy


@pytest.fixture(scope="session")
def extension_zip():
    """Path of the zip that Blender's builder made from this checkout for this session."""
    _fail_if_broken()
    return _State.zip_path


@pytest.fixture(scope="session")
def blender_version(bpy_module):
    """``bpy.app.version``, e.g. (5, 2, 3) or (4, 2, 23)."""
    return tuple(bpy_module.app.version)


@pytest.fixture(scope="session")
def addon_module(bpy_module):
    """The installed package ``bl_ext.user_default.analytic_surfaces``.

    Its ``core`` and ``addon`` subpackages are imported, so tests can use ``addon_module.core``
    (the copy shipped in the zip, not the checkout's top-level ``core``) and ``addon_module.addon``.
    """
    package = importlib.import_module(MODULE)
    importlib.import_module(MODULE + ".core")
    importlib.import_module(MODULE + ".addon")
    return package


@pytest.fixture(autouse=True)
def clean_scene(bpy_module):
    """An empty scene before each test; the extension stays enabled.

    ``read_homefile(use_empty=True, use_factory_startup=False)`` keeps the preferences (and so the
    enabled extensions); should it ever not, the extension is enabled again.
    """
    bpy_module.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    _ensure_enabled()
    yield bpy_module
