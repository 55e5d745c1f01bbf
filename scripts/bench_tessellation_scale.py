"""Benchmark (issue 9): tessellation at the add-on's defaults, before and after the forest rewrite.

Every family the add-on offers is tessellated exactly as its Add operator does it
(``addon/definition.py``: ``build_preview`` with the family's default parameters and default
relative tolerance, and the teapot's angle tolerance). For the parametric families the
tessellation code of commit ``BASELINE_COMMIT`` (``core/tessellation/adaptive.py`` read from git,
the last one before the vectorised forest) runs in the same process on the same surface,
interleaved with the current code, best of ``--repeats``; both meshes are compared (faces,
vertices bit for bit, measured deviation). The implicit families' code did not change; their
times are listed so that nothing got slower, with the implicit ``Sphere(1)`` at 1e-3 as a
yardstick of the machine's speed during the run.

Writes ``docs/benchmarks/scale_tessellation.json`` (the issue 9 format) and prints it.
Run inside the bpy venv (no Blender needed: only ``addon/definition.py`` is imported):
``python scripts/bench_tessellation_scale.py [--quick] [--repeats N]``; ``--quick`` takes one
repeat and leaves out the extra rows at the core's defaults.
"""

import argparse
import importlib
import json
import os
import pathlib
import platform
import subprocess
import sys
import time
import types

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: The last commit before the vectorised adaptive tessellation: the "before" of this benchmark.
BASELINE_COMMIT = "b8b8e21"
#: Name under which the repository root is imported as a package (``addon`` imports ``..core``).
PACKAGE = "_analytic_surfaces_bench"
TARGET_SECONDS = 1.0


def import_package():
    """``addon.definition`` and ``core`` as subpackages of PACKAGE, without ``addon/__init__``
    (which imports bpy) or the root ``__init__``."""
    for name, path in ((PACKAGE, ROOT), (PACKAGE + ".addon", ROOT / "addon")):
        module = types.ModuleType(name)
        module.__path__ = [str(path)]
        sys.modules[name] = module
    definition = importlib.import_module(PACKAGE + ".addon.definition")
    core = importlib.import_module(PACKAGE + ".core")
    core.tessellate = importlib.import_module(PACKAGE + ".core.tessellation").tessellate
    return definition, core


def load_baseline():
    """The adaptive tessellation module of BASELINE_COMMIT, or (None, reason)."""
    try:
        source = subprocess.run(
            ["git", "-C", str(ROOT), "show", f"{BASELINE_COMMIT}:core/tessellation/adaptive.py"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError) as error:
        return None, f"git show {BASELINE_COMMIT} failed: {error}"
    name = f"{PACKAGE}.core.tessellation._adaptive_{BASELINE_COMMIT}"
    module = types.ModuleType(name)
    module.__package__ = f"{PACKAGE}.core.tessellation"
    module.__file__ = f"<{BASELINE_COMMIT}:core/tessellation/adaptive.py>"
    sys.modules[name] = module
    exec(compile(source, module.__file__, "exec"), module.__dict__)
    return module, None


def default_values(family):
    return {name: family.default(name) for name in family.parameters}


def timed(function):
    """(wall-clock seconds, result); the CPU seconds of the call go to ``timed.cpu``."""
    start, start_cpu = time.perf_counter(), time.process_time()
    result = function()
    timed.cpu = time.process_time() - start_cpu
    return time.perf_counter() - start, result


def same_mesh(a, b):
    """Same faces, vertices bit for bit (in sorted order) and measured deviation."""
    if a.face_count != b.face_count or a.vertices.shape != b.vertices.shape:
        return False
    sort_a = a.vertices[np.lexsort(a.vertices.T[::-1])]
    sort_b = b.vertices[np.lexsort(b.vertices.T[::-1])]
    return bool(
        np.array_equal(sort_a, sort_b)
        and np.array_equal(np.sort(a.face_sizes), np.sort(b.face_sizes))
        and abs(a.max_deviation - b.max_deviation) <= 1e-12 * max(a.max_deviation, 1e-300)
    )


def cases(definition, core, quick):
    """(label, kind, tessellate-now, tessellate-before or None, tolerance, angle) per row."""
    rows = []
    for family in definition.FAMILIES.values():
        values = default_values(family)
        surface = definition.surface_from_values(family.identifier, values)
        absolute = family.default_tolerance * definition.surface_size(surface)
        options = {}
        if family.identifier in definition.ANGLE_TOLERANCES:
            options["angle_tolerance"] = definition.ANGLE_TOLERANCES[family.identifier]

        def now(family=family, values=values):
            return definition.build_preview(
                family.identifier, values, family.default_tolerance
            ).mesh

        before = None
        if family.parametric:
            before = (surface, absolute, options)
        rows.append(
            (
                f"{family.label} (add-on default)",
                "parametric" if family.parametric else "implicit",
                now,
                before,
                absolute,
                options.get("angle_tolerance"),
            )
        )
    if not quick:
        teapot = core.BezierPatches.teapot()
        rows.append(
            (
                "Teapot at the core's defaults (0.2 rad), tolerance 1e-2",
                "parametric",
                lambda: core.tessellate(teapot, 1e-2),
                (teapot, 1e-2, {}),
                1e-2,
                None,
            )
        )
    return rows


def run_before(module, surface, tolerance, options):
    patches = getattr(surface, "patches", None)
    if patches is not None:
        return module.tessellate_patches(patches, tolerance, **options)
    return module.tessellate_parametric(surface, tolerance, **options)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one repeat, add-on defaults only")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--out", type=pathlib.Path, default=ROOT / "docs" / "benchmarks" / "scale_tessellation.json"
    )
    args = parser.parse_args(argv)
    repeats = 1 if args.quick else args.repeats
    if repeats < 1:
        raise ValueError(f"repeats must be at least 1, got {args.repeats}")
    definition, core = import_package()
    baseline, missing = load_baseline()
    yardstick_surface = core.Sphere(1.0)
    load_before = os.getloadavg()

    results = []
    yardstick = []
    for label, kind, now, before, tolerance, angle in cases(definition, core, args.quick):
        times_now, times_before, cpu_now = [], [], []
        mesh_now = mesh_before = None
        for _ in range(repeats):
            yardstick.append(timed(lambda: core.tessellate(yardstick_surface, 1e-3))[0])
            if before is not None and baseline is not None:
                elapsed, mesh_before = timed(lambda: run_before(baseline, *before))
                times_before.append(elapsed)
            elapsed, mesh_now = timed(now)
            times_now.append(elapsed)
            cpu_now.append(timed.cpu)
        row = dict(
            label=label,
            kind=kind,
            tolerance=tolerance,
            angle=angle,
            faces=mesh_now.face_count,
            deviation=mesh_now.max_deviation,
            now=min(times_now),
            cpu=min(cpu_now),
            before=min(times_before) if times_before else None,
            same=same_mesh(mesh_now, mesh_before) if mesh_before is not None else None,
        )
        assert row["deviation"] <= tolerance, row
        results.append(row)
        print(
            f"{label}: {row['now']:.3f} s"
            + (f", before {row['before']:.3f} s, same mesh {row['same']}" if row["before"] else ""),
            flush=True,
        )
    load_after = os.getloadavg()
    yardstick_s = min(yardstick)

    teapot = next(r for r in results if r["label"].startswith("Teapot (add-on"))
    parametric = [
        r for r in results if r["before"] is not None and r["label"].endswith("(add-on default)")
    ]
    targets = [
        {
            "name": "teapot at the add-on default: seconds ≤ 1",
            "ratio": round(teapot["now"], 3),
            "goal": TARGET_SECONDS,
            "better": "lower",
            "met": bool(teapot["now"] <= TARGET_SECONDS),
            "note": (
                f"{teapot['faces']:,} faces, tolerance {teapot['tolerance']:.3g} (2e-3 of the "
                f"size), angle tolerance {teapot['angle']} rad; best of {repeats}"
                + (
                    f"; {BASELINE_COMMIT} took {teapot['before']:.3f} s in the same process "
                    f"(×{teapot['before'] / teapot['now']:.1f})"
                    if teapot["before"]
                    else ""
                )
                + f"; {teapot['cpu']:.3f} CPU s; {teapot['now'] / yardstick_s:.1f}× the "
                "yardstick Sphere(1) at 1e-3"
            ),
        }
    ]
    if parametric:
        slowest = min(parametric, key=lambda r: r["before"] / r["now"])
        ratio = slowest["before"] / slowest["now"]
        targets.append(
            {
                "name": "every parametric family at its add-on default no slower than before "
                f"(time at {BASELINE_COMMIT} / now, same process; smallest)",
                "ratio": round(ratio, 2),
                "goal": 1.0,
                "better": "higher",
                "met": bool(ratio >= 1.0),
                "note": f"smallest for {slowest['label']}; all meshes identical to "
                f"{BASELINE_COMMIT}'s: {all(r['same'] for r in parametric)}",
            }
        )
    else:
        targets.append(
            {
                "name": "every parametric family no slower than before",
                "ratio": 0.0,
                "goal": 1.0,
                "better": "higher",
                "met": False,
                "note": f"not measured: {missing}",
            }
        )

    lines = [
        "## Tessellation at the add-on's defaults",
        "",
        f"Command: `python scripts/bench_tessellation_scale.py{' --quick' if args.quick else ''}`"
        f" (best of {repeats}, wall-clock). Each family is tessellated as its Add operator does "
        "(`addon/definition.py` `build_preview`, default parameters and relative tolerance). "
        f"*Before* is `core/tessellation/adaptive.py` of commit {BASELINE_COMMIT} loaded from git "
        "and run in the same process, interleaved with *now*, on the same surface; *same mesh* "
        "compares faces, vertices bit for bit and the measured deviation. The implicit families' "
        "code is unchanged (no *before*). Yardstick: implicit `Sphere(1)` at 1e-3 took "
        f"{yardstick_s * 1e3:.1f} ms (best of the run); load average {load_before[0]:.1f} → "
        f"{load_after[0]:.1f} on {os.cpu_count()} CPUs ({platform.machine()}, Python "
        f"{platform.python_version()}, NumPy {np.__version__}).",
        "",
        "| surface | kind | tolerance | angle, rad | faces | measured deviation | before, s | "
        "now, s | now, CPU s | before / now | same mesh |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in results:
        before = f"{r['before']:.3f}" if r["before"] is not None else "–"
        speedup = f"×{r['before'] / r['now']:.1f}" if r["before"] is not None else "–"
        same = {True: "yes", False: "**no**", None: "–"}[r["same"]]
        angle = (
            f"{r['angle']:g}"
            if r["angle"] is not None
            else ("0.2" if r["kind"] == "parametric" else "–")
        )
        lines.append(
            f"| {r['label']} | {r['kind']} | {r['tolerance']:.3g} | {angle} | "
            f"{r['faces']:,} | {r['deviation']:.3g} | {before} | {r['now']:.3f} | "
            f"{r['cpu']:.3f} | {speedup} | {same} |"
        )
    lines += ["", "| target | value | goal | met |", "|---|---:|---:|---|"]
    for t in targets:
        lines.append(
            f"| {t['name']} | {t['ratio']} | {'≤' if t['better'] == 'lower' else '≥'} "
            f"{t['goal']} | {'yes' if t['met'] else 'no'} |"
        )
    markdown = "\n".join(lines) + "\n"
    command = "python scripts/bench_tessellation_scale.py" + (" --quick" if args.quick else "")
    report = {
        "title": "Tessellation at the add-on's defaults",
        "command": command,
        "targets": targets,
        "markdown": markdown,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2, ensure_ascii=False) + "\n")
    print(markdown)
    print(json.dumps(targets, indent=2, ensure_ascii=False))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
