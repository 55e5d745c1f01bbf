"""Benchmark (issue 9): parametric ``intersect`` against Blender's ``BVHTree.ray_cast`` loop.

For ``ParametricTorus(1, 0.25)`` and ``BezierPatches.teapot()``, in one process:

1. a mesh of the same surface at tessellation tolerance 1e-3 (``core.tessellation.tessellate``,
   as the add-on's preview meshes) loaded with ``mathutils.bvhtree.BVHTree.FromPolygons``
   (built once, not timed);
2. one ray set aimed at the surface: random surface points P(u, v) (random patch for the
   teapot), random directions, origins three bounding-box diagonals back from the point;
3. a Python loop of ``BVHTree.ray_cast`` over the rays (location and normal kept, as
   ``scripts/accuracy_report.py`` does), and our ``intersect`` on the same rays as one batch,
   with the surface built at ``residual_tolerance=1e-12`` (its cells built once, not timed):
   all fields (t, point, normal, uv, error) and t + point + normal (what ray_cast returns).

Ratio = our rays/s ÷ the loop's rays/s (goal ≥ 1, higher is better). Best of ``--repeats``
runs each. Writes ``docs/benchmarks/scale_parametric.json`` ({title, command, targets,
markdown}) and prints the markdown. Run with the venv that has bpy:
``.venv/bpy-5.2.3/bin/python scripts/bench_parametric_scale.py [--quick]``.
"""

import argparse
import json
import pathlib
import platform
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core import BezierPatches, ParametricTorus, Rays  # noqa: E402
from core.tessellation import tessellate  # noqa: E402
from harness.timing import best_time  # noqa: E402

try:  # Blender's module gives mathutils; the comparison needs it.
    import bpy  # noqa: F401
    from mathutils import Vector
    from mathutils.bvhtree import BVHTree
except ImportError:  # pragma: no cover - depends on the environment
    BVHTree = None

RESIDUAL = 1e-12
MESH_TOLERANCE = 1e-3
CASES = {
    "ParametricTorus(1, 0.25)": lambda: ParametricTorus(1.0, 0.25, residual_tolerance=RESIDUAL),
    "BezierPatches.teapot()": lambda: BezierPatches.teapot(residual_tolerance=RESIDUAL),
}


def aimed_rays(surface, count, seed):
    """Rays aimed at random points of the surface from three box diagonals away."""
    rng = np.random.default_rng(seed)
    (u_lo, u_hi), (v_lo, v_hi) = surface.domain
    u, v = rng.uniform(u_lo, u_hi, count), rng.uniform(v_lo, v_hi, count)
    part = None if surface._part_count == 1 else rng.integers(0, surface._part_count, count)
    targets = surface._evaluate(u, v, part)[0]
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    lo, hi = surface.bounds()
    origins = targets - 3.0 * np.linalg.norm(hi - lo) * directions
    return origins, directions


def bvh_loop(tree, origins, directions):
    points = np.full((len(origins), 3), np.nan)
    normals = np.full((len(origins), 3), np.nan)
    for i, (o, d) in enumerate(zip(origins.tolist(), directions.tolist(), strict=True)):
        location, normal, _, _ = tree.ray_cast(Vector(o), Vector(d))
        if location is not None:
            points[i] = location
            normals[i] = normal
    return points, normals


def measure(name, make, count, repeats):
    surface = make()
    start = time.perf_counter()
    mesh = tessellate(surface, MESH_TOLERANCE)
    tessellate_seconds = time.perf_counter() - start
    polygons = np.split(mesh.corner_verts, mesh.loop_starts[1:])
    tree = BVHTree.FromPolygons(mesh.vertices.tolist(), [p.tolist() for p in polygons])
    origins, directions = aimed_rays(surface, count, 7)
    rays = Rays(origins, directions)
    loop_seconds, (mesh_points, _) = best_time(lambda: bvh_loop(tree, origins, directions), repeats)
    start = time.perf_counter()
    surface._cell_grid()
    cells_seconds = time.perf_counter() - start
    full_seconds, (hits, stats) = best_time(lambda: surface.intersect_with_stats(rays), repeats)
    light_seconds, _ = best_time(
        lambda: surface.intersect(rays, fields=("point", "normal")), repeats
    )
    mesh_hit = np.isfinite(mesh_points[:, 0])
    both = mesh_hit & hits.hit
    distance = np.linalg.norm(mesh_points[both] - hits.point[both], axis=1)
    row = {
        "name": name,
        "faces": int(mesh.face_count),
        "tessellate_s": tessellate_seconds,
        "cells": len(surface._cell_grid().cells),
        "cells_s": cells_seconds,
        "rays": count,
        "loop_rate": count / loop_seconds,
        "full_rate": count / full_seconds,
        "light_rate": count / light_seconds,
        "hits": int(hits.hit.sum()),
        "mesh_hits": int(mesh_hit.sum()),
        "disagree": int((mesh_hit != hits.hit).sum()),
        "max_distance": float(distance.max()) if distance.size else float("nan"),
        "seeds_per_ray": stats.seeds / count,
        "iterations_per_seed": stats.mean_iterations,
        "subdivided_per_ray": stats.subdivided / count,
        "rounds": stats.rounds,
        "failures": stats.failures,
        "unresolved": stats.unresolved,
    }
    print(
        f"{name}: loop {row['loop_rate']:,.0f} rays/s, ours {row['full_rate']:,.0f} "
        f"(t+point+normal {row['light_rate']:,.0f}), "
        f"ratio {row['full_rate'] / row['loop_rate']:.3f}",
        flush=True,
    )
    return row


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="4,000 rays, one repeat")
    parser.add_argument("--rays", type=int, default=None)
    parser.add_argument("--repeats", type=int, default=None)
    parser.add_argument(
        "--out", default=str(ROOT / "docs" / "benchmarks" / "scale_parametric.json")
    )
    args = parser.parse_args()
    if BVHTree is None:
        raise SystemExit(
            "bench_parametric_scale needs Blender's module (bpy, for mathutils): "
            "run it with .venv/bpy-5.2.3/bin/python"
        )
    count = args.rays or (4_000 if args.quick else 20_000)
    repeats = args.repeats or (1 if args.quick else 2)
    rows = [measure(name, make, count, repeats) for name, make in CASES.items()]
    command = "python scripts/bench_parametric_scale.py" + (" --quick" if args.quick else "")
    targets = []
    for r in rows:
        ratio = r["full_rate"] / r["loop_rate"]
        targets.append(
            {
                "name": f"{r['name']} intersect vs BVHTree.ray_cast loop (1e-3 mesh)",
                "ratio": round(ratio, 4),
                "goal": 1.0,
                "better": "higher",
                "met": bool(ratio >= 1.0),
                "note": (
                    f"{r['full_rate']:,.0f} vs {r['loop_rate']:,.0f} rays/s, residual "
                    f"{RESIDUAL:g}, all fields; {r['seeds_per_ray']:.2f} Newton runs and "
                    f"{r['subdivided_per_ray']:.2f} cell splits per ray"
                ),
            }
        )
    lines = [
        "## Parametric intersection vs Blender's BVHTree loop",
        "",
        f"Generated by `{command}`; {count:,} rays per surface aimed at random surface points "
        "from three bounding-box diagonals away, random directions. Blender: "
        "`BVHTree.FromPolygons` on `core.tessellation.tessellate(surface, 1e-3)` (built once, "
        "not timed), a Python loop of `ray_cast`. Ours: `intersect` on the whole batch, surface "
        f"built with `residual_tolerance={RESIDUAL:g}` (its cells built once, timed apart). "
        f"Best of {repeats}; ratio = our rays/s ÷ the loop's, in the same process. Machine: "
        f"{platform.machine()}, Python {platform.python_version()}, NumPy {np.__version__} "
        "(2 shared cores: rates vary run to run, the ratios less).",
        "",
        "| surface | mesh faces | loop rays/s | ours rays/s (all fields) | ratio | ours rays/s "
        "(t, point, normal) | ratio | Newton runs/ray | it/run | cell splits/ray | rounds "
        "| failures | hit/miss differs from mesh | max distance to mesh hit |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['name']} | {r['faces']:,} | {r['loop_rate']:,.0f} | {r['full_rate']:,.0f} | "
            f"{r['full_rate'] / r['loop_rate']:.3f} | {r['light_rate']:,.0f} | "
            f"{r['light_rate'] / r['loop_rate']:.3f} | {r['seeds_per_ray']:.2f} | "
            f"{r['iterations_per_seed']:.2f} | {r['subdivided_per_ray']:.2f} | {r['rounds']} | "
            f"{r['failures']} | {r['disagree']} | {r['max_distance']:.1e} |"
        )
    lines += [
        "",
        "Cells: "
        + "; ".join(
            f"{r['name']} {r['cells']} cells built in {r['cells_s']:.3f} s, "
            f"mesh tessellated in {r['tessellate_s']:.2f} s"
            for r in rows
        )
        + ". The mesh answers the tessellation's question (hits within its chord error, "
        "silhouette rays may differ); ours are exact roots, and "
        "`tests/core/parametric/test_no_lost_hits.py` checks them against a dense-seeded "
        "reference.",
        "",
        "What limits the ratio (measured above): every ray that hits needs at least one Newton "
        "run of ~5 iterations, each a NumPy pass of some 60 array operations (P and its "
        "partials, Cramer's rule, the tests) over the active runs, and the cells whose bounds "
        "the ray enters before its hit must be resolved too: by a run that finds the same root "
        "inside their widened neighbourhood with the ray steeper than its normal cone, else by "
        "splitting them (Newton runs/ray and cell splits/ray). On the teapot the cones are "
        "wide (patches of 90°, collapsed edges where the cone is the whole hemisphere) and a "
        "certificate does not cross a patch edge, so rays near patch edges split cells down "
        "to the deepest level. The Blender loop is one C call per ray (~6 µs here including "
        "the Python loop); our per-ray budget at 1× is that, for the whole batch pipeline.",
    ]
    markdown = "\n".join(lines) + "\n"
    report = {
        "title": "Parametric intersect vs Blender BVHTree loop",
        "command": command,
        "targets": targets,
        "markdown": markdown,
    }
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(markdown)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
