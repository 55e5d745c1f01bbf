"""Speed of ``ImplicitFormula`` ray intersection against the built-in closed forms.

Usage: python scripts/bench_implicit_formula.py [--rays N] [--repeats R] [--out PATH]

Casts N random rays (default 20,000; origins on a sphere of radius 3 aimed at random points of
the box, about 60 % hits) at formula surfaces and at their built-in twins in the same process:
a sphere (vs ``Sphere``), a torus (vs ``Torus``), and, without a twin, a gyroid and a thin
spherical shell. Reports the best-of-R wall time as rays/s, the ratio to the twin, the root
isolation's statistics and the largest distance to the twin's hits, and writes them to
docs/benchmarks/implicit_formula.json (``--out``). Single thread, float64.
"""

import argparse
import json
import os
import platform
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core import Rays, Sphere, Torus  # noqa: E402
from core.formula.implicit import ImplicitFormula  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def best(function, repeats):
    """Best wall time of ``repeats`` calls, in seconds, and the last result."""
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return min(times), result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rays", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--out", default=os.path.join(ROOT, "docs", "benchmarks", "implicit_formula.json")
    )
    args = parser.parse_args()
    rng = np.random.default_rng(7)
    origins = rng.normal(size=(args.rays, 3))
    origins *= 3.0 / np.linalg.norm(origins, axis=1)[:, None]
    rays = Rays(origins, rng.uniform(-1.0, 1.0, size=(args.rays, 3)) - origins)
    cube = ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0))
    cases = [
        ("sphere", ImplicitFormula("x^2 + y^2 + z^2 - 0.81", bounds=cube), Sphere(0.9)),
        (
            "torus",
            ImplicitFormula(
                "(x^2 + y^2 + z^2 + 0.49 - 0.04)^2 - 1.96*(x^2 + y^2)",
                bounds=((-0.9, -0.9, -0.2), (0.9, 0.9, 0.2)),
            ),
            Torus(0.7, 0.2),
        ),
        (
            "gyroid",
            ImplicitFormula(
                "sin(6*x)*cos(6*y) + sin(6*y)*cos(6*z) + sin(6*z)*cos(6*x)", bounds=cube
            ),
            None,
        ),
        ("thin_shell", ImplicitFormula("abs(x^2 + y^2 + z^2 - 0.64) - 1e-3", bounds=cube), None),
    ]
    print(
        f"{args.rays:,} rays, best of {args.repeats}, NumPy {np.__version__}, "
        f"{platform.processor() or platform.machine()}"
    )
    print(
        f"{'case':<12}{'rays/s':>12}{'twin rays/s':>14}{'ratio':>8}{'hits':>8}"
        f"{'rounds':>8}{'seg/ray':>9}{'max |Δp|':>11}"
    )
    rows = []
    for name, surface, twin in cases:
        elapsed, (hits, stats) = best(lambda: surface.intersect_with_stats(rays), args.repeats)
        row = {
            "case": name,
            "formula": surface.expression,
            "rays": args.rays,
            "seconds": elapsed,
            "rays_per_second": args.rays / elapsed,
            "hits": int(hits.hit.sum()),
            "rounds": stats.rounds,
            "segments_per_ray": stats.segments / args.rays,
            "certified": stats.certified,
            "sign_changes": stats.sign_changes,
            "unresolved": stats.unresolved,
            "limited": stats.limited,
            "median_error": float(np.median(hits.error[hits.hit])),
        }
        twin_text = ratio_text = delta_text = "-"
        if twin is not None:
            twin_elapsed, reference = best(lambda: twin.intersect(rays), args.repeats)
            both = hits.hit & reference.hit
            row.update(
                twin_rays_per_second=args.rays / twin_elapsed,
                slowdown=elapsed / twin_elapsed,
                hit_agreement=float((hits.hit == reference.hit).mean()),
                max_point_distance=float(
                    np.linalg.norm(hits.point[both] - reference.point[both], axis=1).max()
                ),
            )
            twin_text = f"{row['twin_rays_per_second']:,.0f}"
            ratio_text = f"{row['slowdown']:.0f}x"
            delta_text = f"{row['max_point_distance']:.1e}"
        rows.append(row)
        print(
            f"{name:<12}{row['rays_per_second']:>12,.0f}{twin_text:>14}{ratio_text:>8}"
            f"{row['hits']:>8}{row['rounds']:>8}{row['segments_per_ray']:>9.1f}"
            f"{delta_text:>11}"
        )
    with open(args.out, "w") as handle:
        json.dump(
            {
                "command": "python scripts/bench_implicit_formula.py "
                f"--rays {args.rays} --repeats {args.repeats}",
                "numpy": np.__version__,
                "python": platform.python_version(),
                "machine": platform.machine(),
                "cases": rows,
            },
            handle,
            indent=2,
        )
        handle.write("\n")
    print(f"wrote {os.path.relpath(args.out, ROOT)}")


if __name__ == "__main__":
    main()
