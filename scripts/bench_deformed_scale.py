"""Benchmark deformed surfaces (Simple Deform) against Blender's BVHTree.ray_cast loop.

    .venv/bpy-5.2.3/bin/python scripts/bench_deformed_scale.py [--quick] [--out docs/benchmarks]

Issue 9's target for the deformed family: ``DeformedSurface.intersect`` at least 0.5× the speed
of a Python loop of ``mathutils.bvhtree.BVHTree.ray_cast`` on a mesh of the same deformed
surface. In one process, for Twist, Bend, Taper and Stretch of an ellipsoid and of a torus:

- the mesh: S tessellated by ``core.tessellation.tessellate(S, 1e-3)``, its vertices mapped by
  ``DeformedSurface.deform`` (what Blender's modifier does to the preview mesh), loaded with
  ``BVHTree.FromPolygons`` (built once, not timed);
- rays from three sizes away aimed at points of the deformed bounds (most of them hit);
- the loop: ``tree.ray_cast(Vector(o), Vector(d))`` over the rays, best of ``--repeats``;
- ours: ``DeformedSurface.intersect(rays)`` (point, normal, uv, error) on the same rays, best
  of ``--repeats``, the pieces' BVH built before timing (it is built once per surface);
- before/after: the original whole-ray chord march (``method="march"``) on a small subset,
  timed once, and compared hit by hit with the new solver on that subset.

ratio = our rays per second ÷ the loop's rays per second (higher is better, goal 0.5). Writes
``scale_deformed.json`` into ``--out`` (the form the lead's ``scripts/report_scale.py`` reads) and
prints the same markdown. Times depend on the machine; the ratios are measured in one process.
"""

import argparse
import json
import pathlib
import platform
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core import Quadric, Rays, Torus  # noqa: E402
from core.deformed import DeformedSurface, SimpleDeform  # noqa: E402
from core.tessellation import tessellate  # noqa: E402
from harness.timing import best_time  # noqa: E402

try:
    import bpy  # noqa: F401  (gives mathutils)
    from mathutils import Vector
    from mathutils.bvhtree import BVHTree
except ImportError:  # pragma: no cover - needs bpy
    BVHTree = None

GOAL = 0.5
MESH_TOLERANCE = 1e-3

#: (mode, deform axis, factor, limits): Blender-like settings; factors in radians for Twist and
#: Bend, plain for Taper and Stretch.
#: The twist turns about X: a twist about Z maps the torus onto itself, and a sphere is mapped
#: onto itself by a twist about any axis through its centre, which ``DeformedSurface`` then
#: intersects as S directly (D(S) = S) — a shortcut, not the deformed intersector this measures.
#: So the round solid is an ellipsoid, and no row is such a case.
DEFORMATIONS = [
    ("TWIST", "X", np.pi / 2, (0.0, 1.0)),
    ("BEND", "Z", np.pi / 3, (0.0, 1.0)),
    ("TAPER", "Z", 0.6, (0.0, 1.0)),
    ("STRETCH", "Z", 0.4, (0.0, 1.0)),
]
SURFACES = [
    ("ellipsoid", lambda: Quadric.from_kind("ELLIPSOID", (1.0, 0.75, 0.5), None)),
    ("torus", lambda: Torus(1.0, 0.25)),
]


def deformed_surface(surface, mode, axis, factor, limits, **options):
    lo, hi = surface.bounds()
    limit_axis = SimpleDeform.limit_axis_of(mode, axis)
    deformation = SimpleDeform(mode, axis, factor, (lo[limit_axis], hi[limit_axis]), limits)
    return DeformedSurface(surface, [deformation], **options)


def aimed_rays(rng, count, lo, hi):
    """Unit rays from three sizes away aimed at random points of the box [lo, hi]."""
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    targets = centre + half * rng.uniform(-1.0, 1.0, size=(count, 3))
    return targets - 3.0 * float(np.max(half)) * 2.0 * directions, directions


def mesh_tree(surface, deformed):
    """BVHTree of S's 1e-3 tessellation with its vertices mapped by D."""
    mesh = tessellate(surface, MESH_TOLERANCE)
    vertices = deformed.deform(mesh.vertices)
    starts = np.concatenate([[0], np.cumsum(mesh.face_sizes)[:-1]])
    polygons = [
        mesh.corner_verts[s : s + n].tolist() for s, n in zip(starts, mesh.face_sizes, strict=True)
    ]
    return BVHTree.FromPolygons(vertices.tolist(), polygons), len(polygons)


def bvh_loop(tree, origins, directions):
    t = np.full(len(origins), np.inf)
    for i, (o, d) in enumerate(zip(origins.tolist(), directions.tolist(), strict=True)):
        location, _, _, distance = tree.ray_cast(Vector(o), Vector(d))
        if location is not None:
            t[i] = distance
    return t


def measure(name, make_surface, deformation, args, seed):
    surface = make_surface()
    mode, axis, factor, limits = deformation
    ours = deformed_surface(surface, mode, axis, factor, limits)
    march = deformed_surface(surface, mode, axis, factor, limits, method="march")
    assert not ours._invariant, f"{mode} of the {name} maps it onto itself: not a deformed case"
    lo, hi = ours.bounds()
    rng = np.random.default_rng(seed)
    origins, directions = aimed_rays(rng, args.rays, lo, hi)
    rays = Rays(origins, directions)
    ours.pieces()  # the pieces' BVH, built once per surface
    tree, faces = mesh_tree(surface, ours)
    loop_seconds, t_mesh = best_time(lambda: bvh_loop(tree, origins, directions), args.repeats)
    our_seconds, (hits, stats) = best_time(lambda: ours.intersect_with_stats(rays), args.repeats)
    subset = slice(0, args.march_rays)
    sub_rays = Rays(origins[subset], directions[subset])
    march_seconds, old = best_time(lambda: march.intersect(sub_rays), 1)
    new = hits.take(np.arange(args.march_rays))
    both = old.hit & new.hit
    row = {
        "case": f"{mode.lower()} {name}",
        "rays": args.rays,
        "faces": faces,
        "loop_us": 1e6 * loop_seconds / args.rays,
        "ours_us": 1e6 * our_seconds / args.rays,
        "march_us": 1e6 * march_seconds / args.march_rays,
        "ratio": loop_seconds / our_seconds,
        "march_ratio": (loop_seconds / args.rays) / (march_seconds / args.march_rays),
        "hit_fraction": float(hits.hit.mean()),
        "mesh_disagree": int(np.sum(hits.hit != np.isfinite(t_mesh))),
        "march_rays": args.march_rays,
        "march_disagree": int(np.sum(old.hit != new.hit)),
        "march_max_dt": float(np.max(np.abs(old.t[both] - new.t[both]))) if both.any() else 0.0,
        "samples_per_ray": stats.samples / args.rays,
        "evaluations_per_ray": stats.evaluations / args.rays,
        "march_ranges": stats.march_ranges,
    }
    print(
        f"  {row['case']:16s} loop {row['loop_us']:6.2f} µs/ray  ours {row['ours_us']:7.2f} "
        f"µs/ray  ratio {row['ratio']:.3f}  march {row['march_us']:9.1f} µs/ray "
        f"(ratio {row['march_ratio']:.2e})  disagree mesh {row['mesh_disagree']}, "
        f"march {row['march_disagree']}/{args.march_rays} (max |Δt| "
        f"{row['march_max_dt']:.1e})",
        flush=True,
    )
    return row


def markdown(rows, args, command):
    lines = [
        "## Deformed surfaces (Simple Deform) vs Blender's BVHTree.ray_cast loop",
        "",
        f"`{command}` — Python {platform.python_version()}, NumPy {np.__version__}, "
        f"{platform.machine()}; {args.rays} rays per case, best of {args.repeats}.",
        "",
        "Each case: S (sphere r=1, torus R=1 r=0.25) under one Simple Deform over S's whole "
        "extent (Twist Z 90°, Bend Z 60°, Taper Z 0.6, Stretch Z 0.4). The loop casts "
        "`BVHTree.ray_cast` in Python over a mesh of D(S) (S tessellated at 1e-3, vertices mapped "
        "by D; BVH built once, not timed); *ours* is `DeformedSurface.intersect` on the same rays "
        "(points, normals, uv, error bounds; the pieces' BVH built once, not timed). *ratio* = "
        "our rays/s ÷ the loop's (goal ≥ 0.5). *march*: the original whole-ray chord march "
        f'(`method="march"`) on the first {args.march_rays} rays, timed once; *disagree* counts '
        "hit/miss differences (against the mesh: its silhouettes; against the march: both "
        "follow the same curves).",
        "",
        "| case | loop µs/ray | ours µs/ray | ratio | met | march µs/ray | march ratio | "
        "speed-up over march | disagree mesh | disagree march | max \\|Δt\\| vs march | "
        "samples/ray |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['loop_us']:.2f} | {r['ours_us']:.2f} | {r['ratio']:.3f} | "
            f"{'yes' if r['ratio'] >= GOAL else 'no'} | {r['march_us']:.0f} | "
            f"{r['march_ratio']:.1e} | {r['march_us'] / r['ours_us']:.0f}× | "
            f"{r['mesh_disagree']}/{r['rays']} | {r['march_disagree']}/{r['march_rays']} | "
            f"{r['march_max_dt']:.1e} | {r['samples_per_ray']:.1f} |"
        )
    ratios = np.array([r["ratio"] for r in rows])
    samples = np.array([r["samples_per_ray"] for r in rows])
    evaluations = np.array([r["evaluations_per_ray"] for r in rows])
    lines += [
        "",
        f"Geometric mean ratio {np.exp(np.mean(np.log(ratios))):.3f} (goal {GOAL}); the old "
        f"march's geometric mean ratio "
        f"{np.exp(np.mean(np.log([r['march_ratio'] for r in rows]))):.1e}.",
        "",
        "What limits the ratio (measured above): every ray still evaluates the closed-form "
        f"preimages and F at {samples.min():.1f}–{samples.max():.1f} points of its curve "
        f"(sphere-traced steps, the middle samples that certify long steps, sampling steps next "
        f"to S) plus {evaluations.min():.1f}–{evaluations.max():.1f} refinement evaluations, "
        "each a dozen NumPy passes over the batch; the bend's several preimage candidates "
        "multiply that work, and its branch switches at the limit planes are crossed at the "
        "sampling step. The loop pays one C BVH traversal per ray plus Python's call overhead.",
    ]
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rays", type=int, default=20_000)
    parser.add_argument("--march-rays", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="CI-sized run")
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "docs" / "benchmarks")
    args = parser.parse_args(argv)
    if args.quick:
        args.rays, args.march_rays, args.repeats = 2000, 40, 1
    if BVHTree is None:
        print("bpy is not importable: run with the bpy venv's Python", file=sys.stderr)
        return 1
    command = "python scripts/bench_deformed_scale.py" + (" --quick" if args.quick else "")
    rows = []
    for s_index, (name, make_surface) in enumerate(SURFACES):
        for d_index, deformation in enumerate(DEFORMATIONS):
            rows.append(
                measure(name, make_surface, deformation, args, seed=9000 + 10 * s_index + d_index)
            )
    targets = [
        {
            "name": f"deformed {r['case']}: intersect vs BVHTree.ray_cast loop",
            "ratio": round(r["ratio"], 4),
            "goal": GOAL,
            "better": "higher",
            "met": bool(r["ratio"] >= GOAL),
            "note": (
                f"{r['ours_us']:.1f} µs/ray vs the loop's {r['loop_us']:.2f} µs/ray on a "
                f"{r['faces']}-face mesh; the old march {r['march_us']:.0f} µs/ray "
                f"(ratio {r['march_ratio']:.1e}); {r['samples_per_ray']:.1f} samples of "
                f"F(D⁻¹(o + t·d)) per ray"
            ),
        }
        for r in rows
    ]
    text = markdown(rows, args, command)
    report = {
        "title": "Deformed surfaces vs BVHTree.ray_cast",
        "command": command,
        "targets": targets,
        "markdown": text,
        "rows": rows,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "scale_deformed.json").write_text(json.dumps(report, indent=1))
    print(text)
    print(f"wrote {args.out / 'scale_deformed.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
