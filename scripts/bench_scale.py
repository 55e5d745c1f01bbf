"""Benchmark: how a scene's cost grows with its instances (issue 9's scale targets).

Grids of unit spheres, 1 to 10,000 instances, each hit by the same number of rays aimed from a
camera-like eye at random points of the grid's box. The per-ray time of every scene is given as
a ratio to the one-instance scene measured in the same process (targets: ≤ 5× at 1,000
instances, ≤ 10× at 10,000), with the hierarchy's build time for 10,000 instances (target
≤ 1 s). For comparison in the same run: the linear scan the scene did before the hierarchy
(every instance tested on every ray, on a subset of the rays), and 1,000 *distinct* sphere
objects (equal, and of different radii, which cannot be batched into one call per step).

Writes ``docs/benchmarks/scale_instances.json`` (read by ``scripts/report_scale.py``).

Run: ``.venv/bpy-5.2.3/bin/python scripts/bench_scale.py [--quick]``.
"""

import argparse
import json
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core import Instance, Rays, Scene, Sphere  # noqa: E402

COUNTS = (1, 10, 100, 1000, 10000)
SPACING = 3.0


def grid_instances(count, surfaces="shared"):
    """``count`` spheres on a cubic grid of spacing 3.

    ``surfaces``: ``"shared"`` places one ``Sphere(1.0)`` object everywhere; ``"separate"``
    makes a new, equal ``Sphere(1.0)`` per instance (as one Blender object each would);
    ``"distinct"`` gives every instance its own radius in [0.9, 1.0], so no two can be batched.
    """
    side = int(np.ceil(count ** (1.0 / 3.0) - 1e-9))
    sphere = Sphere(1.0)
    instances = []
    for k in range(count):
        matrix = np.eye(4)
        matrix[:3, 3] = SPACING * np.array([k % side, (k // side) % side, k // (side * side)])
        surface = {
            "shared": lambda: sphere,
            "separate": lambda: Sphere(1.0),
            "distinct": lambda: Sphere(0.9 + 0.1 * k / max(count - 1, 1)),
        }[surfaces]()
        instances.append(Instance(surface, matrix, f"sphere{k}"))
    return instances


def camera_rays(scene, count, rng):
    """Rays from an eye outside the grid to random points of its box (unit directions)."""
    lo, hi = scene.bounds()
    centre, size = 0.5 * (lo + hi), float(np.linalg.norm(hi - lo))
    view = np.array([0.3, -1.0, 0.5]) / np.linalg.norm([0.3, -1.0, 0.5])
    eye = centre + 1.5 * max(size, 2.0) * view
    targets = rng.uniform(lo, hi, size=(count, 3))
    directions = targets - eye
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    return Rays(np.tile(eye, (count, 1)), directions)


def linear_scan(instances, rays):
    """What ``Scene.intersect`` did before the hierarchy: every instance on every ray."""
    best_t = np.full(len(rays), np.inf)
    for instance in instances:
        limited = rays.limited(best_t)
        t = instance.intersect(limited).t
        np.minimum(best_t, t, out=best_t)
    return best_t


def profile_stages(scene, rays):
    """Where one ``scene.intersect_with_stats(rays)`` spends its time, by cProfile (shares of
    the profiled total; the profiler's own cost inflates the many small calls alike).

    Returns
    -------
    dict
        ``total`` seconds and the shares of: ``walk`` (``BVH.nearest_first``: the hierarchy's
        steps, the generator's own frames only), ``box_tests`` (the slab tests inside it),
        ``pairs`` (intersecting the (ray, instance) pairs of each leaf batch: the mapped rays,
        the surfaces' t, the race) and ``rest`` (the winners' geometry, set-up).
    """
    import cProfile
    import pstats

    profiler = cProfile.Profile()
    profiler.enable()
    scene.intersect_with_stats(rays)
    profiler.disable()
    stats = pstats.Stats(profiler).stats

    def cumulative(function_name, file_part):
        return sum(
            value[3]
            for (file, _, name), value in stats.items()
            if name == function_name and file_part in file
        )

    def own(function_name, file_part):
        return sum(
            value[2]
            for (file, _, name), value in stats.items()
            if name == function_name and file_part in file
        )

    total = cumulative("intersect_with_stats", "surface.py")
    walk = cumulative("nearest_first", "bvh.py")
    box = own("_slab_gathered", "bvh.py") + own("_slab", "bvh.py")
    pairs = cumulative("evaluate", "scene.py")
    return {
        "total": total,
        "walk": walk / total,
        "box_tests": box / total,
        "pairs": pairs / total,
        "rest": 1.0 - (walk + pairs) / total,
    }


def best_of(function, repeats):
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return min(times), result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="20k rays, one repeat (CI)")
    parser.add_argument("--rays", type=int, default=None)
    parser.add_argument(
        "--output", default=str(ROOT / "docs" / "benchmarks" / "scale_instances.json")
    )
    args = parser.parse_args()
    count = args.rays or (20_000 if args.quick else 100_000)
    repeats = 2 if args.quick else 5
    rng = np.random.default_rng(9)

    # Build every scene first, then time them in interleaved rounds (one query of each per
    # round, best of the rounds), so a change of the machine's load hits all of them alike.
    scenes, build_seconds, ray_sets = {}, {}, {}
    for instances_count in COUNTS:
        instances = grid_instances(instances_count)
        build_seconds[instances_count], scenes[instances_count] = best_of(
            lambda: Scene(instances).build(), repeats
        )
        ray_sets[instances_count] = camera_rays(scenes[instances_count], count, rng)
    seconds = {n: np.inf for n in COUNTS}
    results = {}
    round_ratios = {1000: [], 10000: []}
    for _ in range(repeats):
        round_seconds = {}
        for n in COUNTS:
            elapsed, results[n] = best_of(lambda: scenes[n].intersect_with_stats(ray_sets[n]), 1)
            seconds[n] = min(seconds[n], elapsed)
            round_seconds[n] = elapsed
        for n in round_ratios:
            round_ratios[n].append(round_seconds[n] / round_seconds[1])
    stages = profile_stages(scenes[1000], ray_sets[1000])
    rows = []
    for instances_count in COUNTS:
        scene, rays = scenes[instances_count], ray_sets[instances_count]
        hits, stats = results[instances_count]
        linear = None
        if instances_count <= 1000:
            instances = scene.instances
            subset = rays.subset(np.arange(min(count, 200_000 // instances_count)))
            linear_seconds, t_linear = best_of(lambda: linear_scan(instances, subset), 1)
            assert np.array_equal(np.isfinite(t_linear), hits.hit[: len(subset)])
            linear = linear_seconds / len(subset)
        elapsed = seconds[instances_count]
        rows.append(
            {
                "instances": instances_count,
                "rays": count,
                "seconds": elapsed,
                "per_ray": elapsed / count,
                "build_seconds": build_seconds[instances_count],
                "hit_fraction": float(hits.hit.mean()),
                "instance_tests_per_ray": stats.instance_tests / count,
                "node_tests_per_ray": stats.node_tests / count,
                "linear_per_ray": linear,
            }
        )
        print(
            f"{instances_count:6d} instances: {count / elapsed / 1e6:7.3f} M rays/s, "
            f"build {build_seconds[instances_count] * 1e3:7.1f} ms, "
            f"{stats.instance_tests / count:5.2f} instance tests/ray, "
            f"{stats.node_tests / count:6.1f} box tests/ray"
            + (f", linear scan {1e-6 / linear:7.3f} M rays/s" if linear else ""),
            flush=True,
        )

    # 1,000 spheres made one by one (equal: batched by value), and of 1,000 different radii
    # (nothing to batch: one intersection call per surface met per step).
    other = {}
    for kind in ("separate", "distinct"):
        scene = Scene(grid_instances(1000, kind)).build()
        rays = camera_rays(scene, count, rng)
        other[kind], _ = best_of(lambda: scene.intersect(rays), 1)
        print(f"  1000 {kind} spheres: {count / other[kind] / 1e6:7.3f} M rays/s", flush=True)

    one = rows[0]["per_ray"]
    by_count = {row["instances"]: row for row in rows}
    targets = [
        {
            "name": "1,000 instances: per-ray time / one instance",
            "better": "lower",
            "goal": 5.0,
            "ratio": by_count[1000]["per_ray"] / one,
        },
        {
            "name": "10,000 instances: per-ray time / one instance",
            "better": "lower",
            "goal": 10.0,
            "ratio": by_count[10000]["per_ray"] / one,
        },
        {
            "name": "hierarchy build for 10,000 instances (s)",
            "better": "lower",
            "goal": 1.0,
            "ratio": by_count[10000]["build_seconds"],
        },
    ]
    for target in targets:
        target["met"] = bool(target["ratio"] <= target["goal"])
        target["note"] = ""
    targets[2]["note"] = "seconds, not a ratio: Scene(instances).build() incl. stacking placements"
    for target, n in zip(targets[:2], (1000, 10000), strict=True):
        target["note"] = (
            f"{1e-6 / by_count[n]['per_ray']:.3f} M rays/s against "
            f"{1e-6 / one:.2f} M rays/s for one instance; the ratio of each of "
            f"the {repeats} rounds ranged {min(round_ratios[n]):.2f}–"
            f"{max(round_ratios[n]):.2f} (issue 9 measured 0.001 at 1,000 and "
            f"0.67 for one before the hierarchy)"
        )

    lines = [
        "### Instances: one scene, 1 to 10,000 unit spheres",
        "",
        f"{count:,} rays from an eye outside the grid to random points of its box (spacing "
        f"{SPACING:g}, radius 1), best of {repeats} interleaved rounds (each round times every "
        "scene once); per-ray time relative to the one-instance scene in the same run. *Linear* "
        "is the scan of every instance per ray that `Scene.intersect` did before the hierarchy (on "
        "a subset of the rays).",
        "",
        "| instances | M rays/s | per-ray time ÷ 1 instance | build (ms) | instance tests/ray "
        "| box tests/ray | hit fraction | linear scan, M rays/s | hierarchy ÷ linear |",
        "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in rows:
        linear = row["linear_per_ray"]
        lines.append(
            f"| {row['instances']:,} | {1e-6 / row['per_ray']:.3f} | {row['per_ray'] / one:.2f} "
            f"| {row['build_seconds'] * 1e3:.1f} | {row['instance_tests_per_ray']:.2f} "
            f"| {row['node_tests_per_ray']:.1f} | {row['hit_fraction']:.2f} | "
            + (f"{1e-6 / linear:.4f} | {linear / row['per_ray']:.1f}× |" if linear else "— | — |")
        )
    lines += [
        "",
        "The rows above place one `Sphere(1.0)` object 1 to 10,000 times (as linked duplicates "
        "or collection instances would). 1,000 spheres made one by one, `Sphere(1.0)` each "
        "(equal implicit surfaces batch by value, as one Blender object each would be): "
        f"{count / other['separate'] / 1e6:.3f} M rays/s, "
        f"{other['separate'] / count / one:.1f}× the one-instance per-ray time. 1,000 spheres "
        "of 1,000 different radii (nothing to batch: every step makes one call per surface "
        f"met, the worst case): {count / other['distinct'] / 1e6:.3f} M rays/s, "
        f"{other['distinct'] / count / one:.1f}×.",
        "",
        "How: `core.accel.BVH` (binned SAH, built a level at a time) over the instances' "
        "widened world boxes; every ray walks it nearest child first with its own stack, one "
        "node per ray per NumPy step, pruned by the nearest hit found so far; instances that "
        "place one surface are intersected in one call per step; implicit surfaces race by t "
        "alone (a leaf batch's repeated rows by one segmented minimum) and only the winner's "
        "geometry is computed.",
        "",
        f"Where the 1,000-instance query spends its time (cProfile of one query, shares of its "
        f"{stages['total']:.2f} s under the profiler): the hierarchy walk "
        f"{100 * stages['walk']:.0f}% (of which the slab tests themselves "
        f"{100 * stages['box_tests']:.0f}%: the rest is gathering node boxes, choosing the "
        f"near child, pushing and popping the stacks and compressing the list of walking rays), "
        f"intersecting the leaves' (ray, instance) pairs {100 * stages['pairs']:.0f}%, the "
        f"winners' geometry and set-up {100 * stages['rest']:.0f}%. The walk costs some 30 "
        f"NumPy passes per box test over the walking rays and "
        f"{by_count[1000]['node_tests_per_ray']:.0f} box tests per ray: one instance needs one "
        "box test and one intersection, so the ratio is set by the walk's passes.",
    ]
    report = {
        "title": "Instances",
        "command": "scripts/bench_scale.py" + (" --quick" if args.quick else ""),
        "rows": rows,
        "targets": targets,
        "separate_1000_per_ray": other["separate"] / count,
        "distinct_1000_per_ray": other["distinct"] / count,
        "round_ratios": round_ratios,
        "profile_1000": stages,
        "markdown": "\n".join(lines),
    }
    pathlib.Path(args.output).write_text(json.dumps(report, indent=1) + "\n")
    print("\n".join(lines))
    for target in targets:
        print(
            f"target {target['name']}: {target['ratio']:.2f} (goal {target['goal']}) "
            f"{'met' if target['met'] else 'MISSED'}"
        )


if __name__ == "__main__":
    main()
