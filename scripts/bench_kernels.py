"""Benchmark: full-hit implicit kernels against Blender's ``BVHTree.ray_cast`` Python loop.

Issue 9, item 3 ("kernels that do only the work asked for"), target: full-hit
``Sphere.intersect`` at least 20× the speed of a Python loop of ``BVHTree.ray_cast`` on a
128×64 UV sphere. Everything is measured in one process:

* the baseline: ``BVHTree.FromPolygons`` on a 128-segment, 64-ring UV sphere built with NumPy
  (like ``bpy.ops.mesh.primitive_uv_sphere_add(segments=128, ring_count=64)``: two poles, 63
  latitude rings of 128 vertices, quads between them and triangle fans at the poles), cast in
  the same Python loop as ``scripts/accuracy_report.py`` (``bvh_loop``: one ``ray_cast`` per
  ray, its location and normal stored in NumPy arrays), in rounds with the full-hit sphere call
  (loop, then kernel, each the better of two runs): the ratio is taken per round, whose runs
  share the shared machine's load of the moment, and the median round is reported. Both run on
  one thread, so speeds are rays per CPU second of this process (the time other processes take
  on a shared machine left out); the wall-clock ratio is reported beside;
* ``Sphere(1.0).intersect(rays)`` with every field (point, normal, uv, error) on rays aimed from
  outside at points inside radius 0.9, so every ray hits both the mesh and the sphere; then the
  same rays asking for less (t + normal, t alone through ``nearest_t``, ``occluded``) and one
  field at a time, which shows where the full call's time goes;
* for context, the other implicit primitives on rays aimed at their bounding boxes (hit rates
  below 100%), full and t + normal, against the same loop.

Writes ``docs/benchmarks/scale_kernels.json`` (the issue-9 report format: title, command,
targets, markdown) and prints the same markdown. Run inside the bpy venv:
``.venv/bpy-5.2.3/bin/python scripts/bench_kernels.py`` (``--quick`` for a CI-sized run).
"""

import argparse
import json
import os
import pathlib
import platform
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core import Cone, Cylinder, Plane, Quadric, Rays, Sphere, Torus  # noqa: E402
from core.implicit.base import BLOCK_RAYS  # noqa: E402
from harness.ray_loops import bvh_loop  # noqa: E402  (the loop docs/accuracy.md times)

try:  # Blender's module gives mathutils; without it there is no baseline to compare with.
    import bpy  # noqa: F401
    from mathutils.bvhtree import BVHTree
except ImportError:  # pragma: no cover - depends on the environment
    BVHTree = None

GOAL = 20.0
SEGMENTS, RINGS = 128, 64

OTHERS = {
    "Plane(2)": Plane(2.0),
    "Cylinder(1, 2)": Cylinder(1.0, 2.0),
    "Cone(1, 0, 2)": Cone(1.0, 0.0, 2.0),
    "Torus(1, 0.25)": Torus(1.0, 0.25),
    "Quadric ellipsoid (3, 1, 0.5)": Quadric.from_kind("ELLIPSOID", (3.0, 1.0, 0.5), None),
    "Quadric hyperboloid, clipped": Quadric.from_kind(
        "HYPERBOLOID_ONE_SHEET", (1, 1, 1), (2, 2, 2)
    ),
}


def uv_sphere(segments, rings, radius=1.0):
    """Vertices (V, 3) and polygons (lists) of a UV sphere like Blender's: pole, rings, pole.

    ``rings − 1`` latitude loops of ``segments`` vertices between the two poles (as
    ``primitive_uv_sphere_add`` makes), triangle fans at the poles and quads between loops.
    """
    phi = np.arange(segments) * (2.0 * np.pi / segments)
    theta = np.arange(1, rings) * (np.pi / rings)
    loops = np.stack(
        [
            np.outer(np.sin(theta), np.cos(phi)),
            np.outer(np.sin(theta), np.sin(phi)),
            np.repeat(np.cos(theta)[:, None], segments, axis=1),
        ],
        axis=-1,
    )
    vertices = np.vstack([[0.0, 0.0, 1.0], loops.reshape(-1, 3), [0.0, 0.0, -1.0]]) * radius
    j = np.arange(segments)
    j_next = (j + 1) % segments
    faces = np.stack([np.zeros(segments, dtype=np.int64), 1 + j, 1 + j_next], axis=1).tolist()
    for ring in range(rings - 2):
        upper, lower = 1 + ring * segments, 1 + (ring + 1) * segments
        faces += np.stack([upper + j, lower + j, lower + j_next, upper + j_next], axis=1).tolist()
    south, last = len(vertices) - 1, 1 + (rings - 2) * segments
    faces += np.stack([last + j, np.full(segments, south), last + j_next], axis=1).tolist()
    return vertices, faces


def aimed_at_sphere(rng, count, inner=0.9, distance=5.0):
    """Rays from ``distance`` away aimed at points uniform in the ball of radius ``inner``.

    Inside 0.9 every ray hits the unit sphere and its 128×64 mesh (whose faces lie beyond
    cos(π/64)·cos(π/128) ≈ 0.998 of the radius).
    """
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    targets = rng.normal(size=(count, 3))
    targets *= (inner * rng.random(count) ** (1.0 / 3.0) / np.linalg.norm(targets, axis=1))[:, None]
    return targets - distance * directions, directions


def aimed_at_bounds(surface, rng, count, distance=5.0):
    """Rays from ``distance`` away aimed at the surface's bounding box widened 20%
    (``scripts/bench_intersect.py``'s rays)."""
    lo, hi = surface.bounds()
    lo, hi = np.where(lo == hi, lo - 0.1, lo) * 1.2, np.where(lo == hi, hi + 0.1, hi) * 1.2
    targets = rng.uniform(lo, hi, size=(count, 3))
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    return targets - distance * directions, directions


def timed(function, repeats=1):
    """(wall-clock seconds, CPU seconds of this process) of the best of ``repeats`` calls (by
    CPU seconds)."""
    best = None
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        function()
        result = (time.perf_counter() - start, time.process_time() - start_cpu)
        best = result if best is None or result[1] < best[1] else best
    return best


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick",
        action="store_true",
        help="CI-sized batches (20k loop rays, 100k kernel rays, 1 repeat)",
    )
    parser.add_argument("--loop-rays", type=int, default=None)
    parser.add_argument("--rays", type=int, default=None)
    parser.add_argument("--repeats", type=int, default=None)
    parser.add_argument(
        "--rounds",
        type=int,
        default=None,
        help="rounds of (loop, full-hit call) for the target (5; 3 with --quick)",
    )
    parser.add_argument(
        "--out", type=pathlib.Path, default=ROOT / "docs" / "benchmarks" / "scale_kernels.json"
    )
    args = parser.parse_args(argv)
    if BVHTree is None:
        raise SystemExit(
            "bench_kernels.py needs Blender's bpy module (mathutils.bvhtree): run "
            "it with .venv/bpy-5.2.3/bin/python"
        )
    loop_count = args.loop_rays or (20_000 if args.quick else 200_000)
    count = args.rays or (100_000 if args.quick else 1_000_000)
    repeats = args.repeats or (1 if args.quick else 3)
    rounds = args.rounds or (3 if args.quick else 5)
    rng = np.random.default_rng(9)

    vertices, faces = uv_sphere(SEGMENTS, RINGS)
    tree = BVHTree.FromPolygons(vertices.tolist(), faces)
    loop_rays = aimed_at_sphere(rng, loop_count)
    points, _ = bvh_loop(tree, *loop_rays)
    loop_hits = float(np.isfinite(points[:, 0]).mean())

    sphere = Sphere(1.0)
    rays = Rays(*aimed_at_sphere(rng, count))
    full = sphere.intersect(rays)
    assert full.hit.all(), "every ray aimed inside radius 0.9 must hit the unit sphere"
    # The target pair in rounds (loop, then kernel): the two runs of a round share the shared
    # machine's load of the moment, so the ratio is taken per round and its median reported.
    # Both run on one thread (NumPy's element-wise ufuncs do), so CPU seconds measure the work
    # of each without the time other processes take from this one; wall-clock is given beside.
    # Each runs twice per round, the better run counting: a first call may pay the system's
    # first touch of freshly mapped output memory (measured on this VM: 1.1 ms per MB never
    # touched before against 0.14 ms per MB rewritten; a full-hit call returns 96 bytes a ray).
    loop_times, full_times = [], []
    for _ in range(rounds):
        loop_times.append(timed(lambda: bvh_loop(tree, *loop_rays), 2))
        full_times.append(timed(lambda: sphere.intersect(rays), 2))
    loop_seconds = [cpu for _, cpu in loop_times]
    full_seconds = [cpu for _, cpu in full_times]
    round_ratios = [
        (count / full) / (loop_count / loop)
        for loop, full in zip(loop_seconds, full_seconds, strict=True)
    ]
    wall_ratios = [
        (count / full) / (loop_count / loop)
        for (loop, _), (full, _) in zip(loop_times, full_times, strict=True)
    ]
    ratio = float(np.median(round_ratios))
    wall_ratio = float(np.median(wall_ratios))
    loop_speed = loop_count / float(np.median(loop_seconds))
    steps = [
        ("intersect, all fields (the target)", None),
        ("intersect, t + normal", lambda: sphere.intersect(rays, fields=("normal",))),
        ("intersect, t + point", lambda: sphere.intersect(rays, fields=("point",))),
        ("intersect, t + uv", lambda: sphere.intersect(rays, fields=("uv",))),
        ("intersect, t + error", lambda: sphere.intersect(rays, fields=("error",))),
        ("intersect, fields=() (t, part)", lambda: sphere.intersect(rays, fields=())),
        ("nearest_t (t alone)", lambda: sphere.nearest_t(rays)),
        ("occluded", lambda: sphere.occluded(rays)),
    ]
    sphere_rows = []
    for name, function in steps:
        seconds = (
            float(np.median(full_seconds))
            if function is None
            else min(timed(function)[1] for _ in range(repeats))
        )
        sphere_rows.append((name, count / seconds))
        print(f"  Sphere(1) {name:38s} {count / seconds / 1e6:7.2f} M rays/s", flush=True)

    other_rows = []
    for name, surface in OTHERS.items():
        other = Rays(*aimed_at_bounds(surface, rng, count))
        rate = float(np.isfinite(surface.nearest_t(other)).mean())
        speeds = [
            count / min(timed(function)[1] for _ in range(repeats))
            for function in (
                lambda: surface.intersect(other),
                lambda: surface.intersect(other, fields=("normal",)),
                lambda: surface.nearest_t(other),
            )
        ]
        other_rows.append((name, rate, *speeds))
        print(
            f"  {name:32s} hit {rate:5.1%}  full {speeds[0] / 1e6:6.2f}  t+normal "
            f"{speeds[1] / 1e6:6.2f}  t {speeds[2] / 1e6:6.2f} M rays/s",
            flush=True,
        )

    print(
        f"  BVHTree.ray_cast loop: {loop_speed / 1e6:.3f} M rays/s per CPU second (median; "
        f"runs {', '.join(f'{loop_count / s / 1e6:.3f}' for s in loop_seconds)}); full-hit "
        f"sphere ÷ loop per round: CPU {', '.join(f'{r:.1f}' for r in round_ratios)}, median "
        f"{ratio:.1f}; wall-clock {', '.join(f'{r:.1f}' for r in wall_ratios)}, median "
        f"{wall_ratio:.1f}",
        flush=True,
    )

    command = ".venv/bpy-5.2.3/bin/python scripts/bench_kernels.py" + (
        " --quick" if args.quick else ""
    )
    markdown = _markdown(
        command,
        count,
        loop_count,
        repeats,
        loop_speed,
        loop_times,
        full_times,
        round_ratios,
        ratio,
        wall_ratios,
        wall_ratio,
        loop_hits,
        sphere_rows,
        other_rows,
        len(faces),
    )
    note = (
        f"median over {rounds} rounds (BVHTree.ray_cast Python loop on {loop_count:,} rays, "
        f"then full-hit Sphere(1).intersect with all fields on {count:,} rays; 128×64 UV "
        f"sphere via FromPolygons; one process, one thread) of the per-round speed ratio in "
        f"CPU seconds: {', '.join(f'{r:.1f}' for r in round_ratios)}; in wall-clock seconds "
        f"on the shared machine: {', '.join(f'{r:.1f}' for r in wall_ratios)} (median "
        f"{wall_ratio:.1f})"
    )
    report = {
        "title": "Implicit kernels against Blender's BVHTree.ray_cast loop",
        "command": command,
        "targets": [
            {
                "name": "Full-hit Sphere.intersect vs BVHTree.ray_cast loop (128×64 UV sphere)",
                "ratio": round(ratio, 2),
                "goal": GOAL,
                "better": "higher",
                "met": bool(ratio >= GOAL),
                "note": note,
            }
        ],
        "markdown": markdown,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1, ensure_ascii=False) + "\n")
    print(markdown)
    print(f"wrote {args.out}")


def _markdown(
    command,
    count,
    loop_count,
    repeats,
    loop_speed,
    loop_times,
    full_times,
    round_ratios,
    ratio,
    wall_ratios,
    wall_ratio,
    loop_hits,
    sphere_rows,
    other_rows,
    faces,
):
    lines = [
        "### Full-hit sphere against Blender's BVHTree loop, and the other implicit kernels",
        "",
        f"Generated by `{command}` at commit {_commit()}, one process: NumPy {np.__version__}, "
        f"Python {platform.python_version()}, {platform.machine()} with {os.cpu_count()} cores "
        f"(shared; load average {os.getloadavg()[0]:.1f} when the report was written), float64, "
        f"kernels in blocks of {BLOCK_RAYS:,} rays.",
        "",
        f"Baseline: a Python loop of `BVHTree.ray_cast` (the loop of scripts/accuracy_report.py, "
        f"location and normal stored per ray) on a {SEGMENTS}×{RINGS} UV sphere of {faces:,} "
        f"faces built with `BVHTree.FromPolygons`, {loop_count:,} rays aimed from 5 units away at "
        f"points inside radius 0.9 ({loop_hits:.0%} hit). `Sphere(1.0)` on {count:,} rays of "
        "the same kind (every ray hits). The target is measured in rounds, the loop then the "
        "full-hit call, each the better of two runs (a first call may pay the system's first "
        "touch of fresh output memory), and the ratio taken per round (the runs of a round "
        "share the shared machine's load of the moment); the median round counts. Both run on "
        "one thread, so "
        "speeds are rays per CPU second of this process, which leaves out the time the other "
        "processes of the shared machine take; the wall-clock ratio is given beside (other "
        "processes also evict the kernels' blocks from the caches they share, which CPU time "
        "does not remove).",
        "",
        "| round | loop, M rays/CPU s | full-hit intersect, M rays/CPU s | ratio (CPU) "
        "| ratio (wall-clock) |",
        "|---:|---:|---:|---:|---:|",
        *(
            f"| {index + 1} | {loop_count / loop[1] / 1e6:.3f} | {count / full[1] / 1e6:.2f} | "
            f"{round_ratio:.1f} | {wall:.1f} |"
            for index, (loop, full, round_ratio, wall) in enumerate(
                zip(loop_times, full_times, round_ratios, wall_ratios, strict=True)
            )
        ),
        "",
        f"The rows below give the full call's median speed and, for the other queries, the best "
        f"of {repeats} runs, in rays per CPU second, each over the loop's median "
        f"({loop_speed / 1e6:.3f} M rays/CPU s); the rows asking for fewer fields show what each "
        "field costs.",
        "",
        "| Sphere(1) query | M rays/s | × BVHTree loop |",
        "|---|---:|---:|",
    ]
    for name, speed in sphere_rows:
        lines.append(f"| {name} | {speed / 1e6:.2f} | {speed / loop_speed:.1f} |")
    verdict = "met" if ratio >= GOAL else "missed"
    lines += ["", *_time_split(dict(sphere_rows))]
    lines += [
        "",
        f"**Target (issue 9): full-hit `Sphere.intersect` ≥ {GOAL:.0f}× the loop: "
        f"{ratio:.1f}× ({verdict}; median of the rounds in CPU time, from "
        f"{min(round_ratios):.1f}× to {max(round_ratios):.1f}×; in wall-clock time "
        f"{wall_ratio:.1f}×).** Before this work (main at b8b8e21, issue 9's measurement) it "
        "was 6.8×.",
        "",
        "Other implicit primitives for context, on rays aimed from 5 units away at their bounding "
        f"boxes widened 20% ({count:,} rays, hit rates below 100%), against the same sphere-mesh "
        "loop. They are timed after the target pair, so a change in the shared machine's load "
        "between them and the loop's runs moves their × loop; only the target's ratio comes from "
        "interleaved runs.",
        "",
        "| primitive | hit rate | full, M rays/s | × loop | t + normal, M rays/s | × loop "
        "| nearest_t, M rays/s | × loop |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, rate, full, normal, t_only in other_rows:
        lines.append(
            f"| {name} | {rate:.1%} | {full / 1e6:.2f} | {full / loop_speed:.1f} | "
            f"{normal / 1e6:.2f} | {normal / loop_speed:.1f} | {t_only / 1e6:.2f} | "
            f"{t_only / loop_speed:.1f} |"
        )
    lines.append("")
    return "\n".join(lines)


def _commit():
    import subprocess

    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=ROOT,
            text=True,
            capture_output=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _time_split(speeds):
    """Where the full call's time goes, from the rows above: each field's extra time over the
    t-only intersect (ns per ray), the root finding itself, and the output of t, part and
    instance."""
    ns = {name: 1e9 / speed for name, speed in speeds.items()}
    full = ns["intersect, all fields (the target)"]
    bare = ns["intersect, fields=() (t, part)"]
    root = ns["nearest_t (t alone)"]
    parts = [
        ("root finding (nearest_t)", root),
        ("Hits output: t, part, instance, and NaN fills of the fields not asked", bare - root),
    ]
    for field in ("point", "normal", "uv", "error"):
        parts.append(
            (
                f"{field} (t + {field} over t alone; includes forming the point)",
                ns[f"intersect, t + {field}"] - bare,
            )
        )
    lines = [
        f"Where the full call's {full:.0f} ns per ray go (differences of the rows above; "
        "each field's row also pays for the hit point and for NaN fills of the fields it "
        "does not ask, so the parts need not add up):",
        "",
        "| part | ns per ray |",
        "|---|---:|",
    ]
    lines += [f"| {name} | {value:.0f} |" for name, value in parts]
    return lines


if __name__ == "__main__":
    main()
