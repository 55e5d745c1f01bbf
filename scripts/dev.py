#!/usr/bin/env python3
"""Analytic Surfaces developer entry point (runs with any python3; standard library only).

    python3 scripts/dev.py demo                         build the zip, run scripts/demo.py
    python3 scripts/dev.py test [--bpy 5.2.3|4.2.23] [pytest args...]
    python3 scripts/dev.py build [--bpy VERSION]        validate + build dist/<id>-<version>.zip
    python3 scripts/dev.py setup [--bpy VERSION]        only make .venv/bpy-<VERSION>/
    python3 scripts/dev.py bench [--bpy VERSION]        regenerate docs/benchmarks/, docs/accuracy.*
    python3 scripts/dev.py lint [ruff check args...]    ruff check . and ruff format --check .

Each bpy version needs its own Python (the wheels are built for exactly one): bpy 5.2.3 needs
Python 3.13 (the default, the main target), bpy 4.2.23 needs Python 3.11 (the oldest Blender the
extension supports; used as the default when no 3.13 is found). The interpreter is searched on
PATH, in pyenv's versions and in /usr/bin, /usr/local/bin. The venv is .venv/bpy-<VERSION>/ with
the pins of requirements/bpy-<VERSION>.txt; the bpy wheel is cached in .cache/wheels/. Re-running
is fast: the install is skipped while the venv's stamp matches the requirements file.
`lint` needs no bpy: it makes .venv/tools/ with the python3 running dev.py and the pins of
requirements/tools.txt (ruff), the same way and with the same stamp.
"""

import glob
import hashlib
import os
import shutil
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)
from harness import extension_build  # noqa: E402  (stdlib only; harness/__init__.py imports nothing)

# bpy version -> the one Python minor version its wheel is built for.
BPY_PYTHON = {"5.2.3": "3.13", "4.2.23": "3.11"}
DEFAULT_BPY = "5.2.3"
FALLBACK_BPY = "4.2.23"

VENV_ROOT = os.path.join(REPO, ".venv")
TOOLS_VENV = os.path.join(VENV_ROOT, "tools")
TOOLS_REQUIREMENTS = os.path.join(REPO, "requirements", "tools.txt")
WHEEL_CACHE = os.path.join(REPO, ".cache", "wheels")
DIST = os.path.join(REPO, "dist")
STAMP_NAME = ".dev-py-stamp"
# Report generators run by `dev.py bench`, each writing into docs/benchmarks/ (except
# accuracy_report.py: docs/accuracy.md and docs/accuracy.png).
BENCHMARKS = (
    "bench_intersect.py",
    "report_tessellation.py",
    "bench_parametric.py",
    "accuracy_report.py",
    "bench_render.py",
    "bench_scale.py",
    "bench_kernels.py",
    "bench_parametric_scale.py",
    "bench_deformed_scale.py",
    "bench_povray.py",
    "bench_tessellation_scale.py",
    "report_scale.py",
)


class DevError(Exception):
    pass


def say(msg):
    print("[dev.py] " + msg, flush=True)


def run(cmd, **kw):
    say("$ " + " ".join(cmd))
    return subprocess.call(cmd, **kw)


# --------------------------------------------------------------------------- finding Python


def _probe(exe, want):
    """The real executable path of ``exe`` if it is Python ``want`` with venv, else None."""
    code = "import sys, venv; print('%d.%d' % sys.version_info[:2]); print(sys.executable)"
    try:
        out = subprocess.run(
            [exe, "-c", code],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            timeout=30,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    lines = out.stdout.split()
    if out.returncode != 0 or len(lines) < 2 or lines[0] != want:
        return None
    return lines[1]


def _pyenv_roots():
    roots = []
    try:
        out = subprocess.run(
            ["pyenv", "root"],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            timeout=30,
        )
        if out.returncode == 0 and out.stdout.strip():
            roots.append(out.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    for root in (os.environ.get("PYENV_ROOT"), os.path.expanduser("~/.pyenv")):
        if root and root not in roots:
            roots.append(root)
    return roots


def python_candidates(want):
    """Places to look for Python ``want`` ("3.13"), in order of preference."""
    names = ["python" + want, "python3", "python"]
    found = [shutil.which(n) for n in names]
    for root in _pyenv_roots():
        pattern = os.path.join(root, "versions", want + "*", "bin", "python" + want)
        found += sorted(glob.glob(pattern), reverse=True)
    for d in ("/usr/bin", "/usr/local/bin", "/opt/homebrew/bin"):
        found.append(os.path.join(d, "python" + want))
    seen, result = set(), []
    for exe in found:
        if exe and exe not in seen and os.path.isfile(exe) and os.access(exe, os.X_OK):
            seen.add(exe)
            result.append(exe)
    return result


def find_python(want):
    for exe in python_candidates(want):
        real = _probe(exe, want)
        if real:
            return real
    return None


def choose_bpy(requested):
    """(bpy version, base python) for an explicit --bpy or the default with its fallback."""
    if requested is not None:
        if requested not in BPY_PYTHON:
            raise DevError(
                "unknown --bpy {!r}: choose one of {}".format(
                    requested, ", ".join(sorted(BPY_PYTHON))
                )
            )
        exe = find_python(BPY_PYTHON[requested])
        if exe is None:
            raise DevError(
                f"bpy {requested} needs Python {BPY_PYTHON[requested]} (its wheel is built for "
                "that version only), and none was found on PATH, in pyenv's versions or in "
                f"/usr/bin, /usr/local/bin. Install Python {BPY_PYTHON[requested]} (for example "
                f"`pyenv install {BPY_PYTHON[requested]}`)."
            )
        return requested, exe
    exe = find_python(BPY_PYTHON[DEFAULT_BPY])
    if exe is not None:
        return DEFAULT_BPY, exe
    exe = find_python(BPY_PYTHON[FALLBACK_BPY])
    if exe is not None:
        say(
            f"note: no Python {BPY_PYTHON[DEFAULT_BPY]} found, so using bpy {FALLBACK_BPY} on "
            f"Python {BPY_PYTHON[FALLBACK_BPY]} (the oldest supported Blender) instead of the main "
            f"target bpy {DEFAULT_BPY}."
        )
        return FALLBACK_BPY, exe
    raise DevError(
        "no suitable Python found. The headless Blender module is a wheel for one Python version: "
        f"bpy {DEFAULT_BPY} (Blender 5.2, the main target) needs Python "
        f"{BPY_PYTHON[DEFAULT_BPY]}; bpy {FALLBACK_BPY} (Blender 4.2, the oldest supported) needs "
        f"Python {BPY_PYTHON[FALLBACK_BPY]}. Searched PATH, pyenv's versions, /usr/bin and "
        f"/usr/local/bin. Install one of them (for example `pyenv install "
        f"{BPY_PYTHON[DEFAULT_BPY]}`)."
    )


# --------------------------------------------------------------------------- the venv


def venv_python(venv):
    for name in ("bin/python", "Scripts/python.exe"):
        p = os.path.join(venv, name)
        if os.path.isfile(p):
            return p
    return os.path.join(venv, "bin", "python")


def _stamp_text(requirements, base_python):
    with open(requirements, "rb") as fh:
        digest = hashlib.sha256(fh.read()).hexdigest()
    return f"requirements-sha256={digest}\nbase-python={base_python}\n"


def _bpy_wheel_cached(version, pyver):
    tag = "cp" + pyver.replace(".", "")
    return glob.glob(os.path.join(WHEEL_CACHE, f"bpy-{version}-{tag}-*.whl"))


def ensure_venv(version, base_python):
    """Make .venv/bpy-<version>/ with the pinned requirements; return its python."""
    pyver = BPY_PYTHON[version]
    venv = os.path.join(VENV_ROOT, "bpy-" + version)
    requirements = os.path.join(REPO, "requirements", f"bpy-{version}.txt")
    if not os.path.isfile(requirements):
        raise DevError("missing " + os.path.relpath(requirements, REPO))
    py = venv_python(venv)
    if os.path.isdir(venv) and _probe(py, pyver) is None:
        say(f"{os.path.relpath(venv, REPO)} is broken or not Python {pyver}: making it again")
        shutil.rmtree(venv)
    if not os.path.isdir(venv):
        say(f"creating {os.path.relpath(venv, REPO)} with {base_python}")
        if run([base_python, "-m", "venv", venv]) != 0:
            raise DevError(
                f"could not create the venv with {base_python} (on Debian/Ubuntu "
                f"install python{pyver}-venv)"
            )
        py = venv_python(venv)

    stamp = os.path.join(venv, STAMP_NAME)
    want = _stamp_text(requirements, base_python)
    try:
        with open(stamp, encoding="utf-8") as fh:
            if fh.read() == want:
                return py
    except OSError:
        pass

    pip = [py, "-m", "pip", "--disable-pip-version-check"]
    quiet = [] if sys.stdout.isatty() else ["--progress-bar", "off"]
    os.makedirs(WHEEL_CACHE, exist_ok=True)
    if not _bpy_wheel_cached(version, pyver):
        say(f"downloading the bpy {version} wheel (about 400 MB) into .cache/wheels/")
        if run(pip + ["download", "--no-deps", "-d", WHEEL_CACHE, "bpy==" + version] + quiet) != 0:
            raise DevError(f"pip could not download bpy=={version}")
    say(f"installing {os.path.relpath(requirements, REPO)} into {os.path.relpath(venv, REPO)}")
    # bpy first, from the cache only: with --find-links alone pip prefers the index's copy of
    # the same version and downloads the 400 MB wheel again.
    cmd = (
        pip
        + ["install", "--no-deps", "--no-index", "--find-links", WHEEL_CACHE, "bpy==" + version]
        + quiet
    )
    if run(cmd) != 0:
        raise DevError(f"pip could not install bpy=={version} from .cache/wheels/")
    cmd = pip + ["install", "--find-links", WHEEL_CACHE, "-r", requirements] + quiet
    if run(cmd) != 0:
        raise DevError(f"pip install -r {os.path.relpath(requirements, REPO)} failed")
    with open(stamp, "w", encoding="utf-8") as fh:
        fh.write(want)
    return py


def ensure_tools_venv():
    """Make .venv/tools/ with requirements/tools.txt (ruff); return the venv's folder.

    The base interpreter is the one running dev.py: the tools need no particular Python.
    """
    if not os.path.isfile(TOOLS_REQUIREMENTS):
        raise DevError("missing " + os.path.relpath(TOOLS_REQUIREMENTS, REPO))
    base_python = sys.executable
    py = venv_python(TOOLS_VENV)
    if os.path.isdir(TOOLS_VENV) and not os.path.isfile(py):
        say(f"{os.path.relpath(TOOLS_VENV, REPO)} is broken: making it again")
        shutil.rmtree(TOOLS_VENV)
    if not os.path.isdir(TOOLS_VENV):
        say(f"creating {os.path.relpath(TOOLS_VENV, REPO)} with {base_python}")
        if run([base_python, "-m", "venv", TOOLS_VENV]) != 0:
            raise DevError(
                f"could not create the venv with {base_python} (on Debian/Ubuntu "
                "install python3-venv)"
            )
        py = venv_python(TOOLS_VENV)
    stamp = os.path.join(TOOLS_VENV, STAMP_NAME)
    want = _stamp_text(TOOLS_REQUIREMENTS, base_python)
    try:
        with open(stamp, encoding="utf-8") as fh:
            if fh.read() == want:
                return TOOLS_VENV
    except OSError:
        pass
    say(
        f"installing {os.path.relpath(TOOLS_REQUIREMENTS, REPO)} into "
        f"{os.path.relpath(TOOLS_VENV, REPO)}"
    )
    quiet = [] if sys.stdout.isatty() else ["--progress-bar", "off"]
    cmd = [
        py,
        "-m",
        "pip",
        "--disable-pip-version-check",
        "install",
        "-r",
        TOOLS_REQUIREMENTS,
    ] + quiet
    if run(cmd) != 0:
        raise DevError(f"pip install -r {os.path.relpath(TOOLS_REQUIREMENTS, REPO)} failed")
    with open(stamp, "w", encoding="utf-8") as fh:
        fh.write(want)
    return TOOLS_VENV


def tool_path(venv, name):
    """The console script ``name`` (``ruff``) installed in ``venv``."""
    for sub in ("bin", "Scripts"):
        for exe in (name, name + ".exe"):
            p = os.path.join(venv, sub, exe)
            if os.path.isfile(p):
                return p
    raise DevError(f"{name} is not installed in {os.path.relpath(venv, REPO)}")


# --------------------------------------------------------------------------- commands


def split_bpy_arg(args):
    """Take ``--bpy X`` / ``--bpy=X`` out of args (not after ``--``); return (version, rest)."""
    version, rest, i = None, [], 0
    while i < len(args):
        a = args[i]
        if a == "--":
            rest += args[i:]
            break
        if a == "--bpy":
            if i + 1 >= len(args):
                raise DevError("--bpy needs a version: " + ", ".join(sorted(BPY_PYTHON)))
            version = args[i + 1]
            i += 2
            continue
        if a.startswith("--bpy="):
            version = a.split("=", 1)[1]
        else:
            rest.append(a)
        i += 1
    return version, rest


def env_for_tests(version):
    env = dict(os.environ)
    # tests/addon/conftest.py fails (instead of skipping) when bpy cannot be imported.
    env["ANALYTIC_SURFACES_REQUIRE_BPY"] = "1"
    env["ANALYTIC_SURFACES_BPY"] = version
    env.pop("PYTHONHOME", None)
    env.pop("PYTHONPATH", None)
    return env


def do_build(py):
    ext = extension_build.find_blender_ext(py)
    say(f"validating {REPO} with Blender's {os.path.relpath(ext, REPO)}")
    print(extension_build.validate(REPO, ext, py), end="", flush=True)
    zip_path = extension_build.build(REPO, DIST, ext, py)
    say("built " + os.path.relpath(zip_path, REPO))
    return zip_path


def main(argv):
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(__doc__)
        return 0 if argv else 2
    command, args = argv[0], argv[1:]
    if command not in ("demo", "test", "build", "setup", "bench", "lint"):
        raise DevError(f"unknown command {command!r}: use demo, test, build, setup, bench or lint")
    if command == "lint":
        # No bpy: ruff from .venv/tools/, over the whole tree unless told which paths: the lint
        # rules, then the formatting (both must pass; both run, so one log shows both).
        ruff = tool_path(ensure_tools_venv(), "ruff")
        checked = run([ruff, "check"] + (args or ["."]), cwd=REPO)
        # (arguments are ruff check's: with them, only the check runs)
        formatted = 0 if args else run([ruff, "format", "--check", "."], cwd=REPO)
        return checked or formatted
    requested, rest = split_bpy_arg(args)
    if command in ("build", "setup", "bench") and rest:
        raise DevError("{} takes only --bpy VERSION, not {}".format(command, " ".join(rest)))
    version, base = choose_bpy(requested)
    say(f"bpy {version} on Python {BPY_PYTHON[version]} ({base})")
    py = ensure_venv(version, base)

    if command == "setup":
        say("ready: " + os.path.relpath(py, REPO))
        return 0
    if command == "build":
        do_build(py)
        return 0
    if command == "bench":
        for script in BENCHMARKS:
            code = run([py, os.path.join(REPO, "scripts", script)], cwd=REPO)
            if code:
                return code
        return 0
    if command == "test":
        return run([py, "-m", "pytest"] + rest, cwd=REPO, env=env_for_tests(version))
    # demo
    demo = os.path.join(REPO, "scripts", "demo.py")
    zip_path = do_build(py)
    out = os.path.join(REPO, "build", "demo")
    os.makedirs(out, exist_ok=True)
    return run(
        [py, demo, "--zip", zip_path, "--out", out] + rest, cwd=REPO, env=env_for_tests(version)
    )


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except (DevError, extension_build.ExtensionBuildError, FileNotFoundError) as exc:
        print(f"dev.py: error: {exc}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        sys.exit(130)
