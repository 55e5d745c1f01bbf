"""Parametric formula surfaces against their built-in twins: speed and agreement of the hits.

Usage: python scripts/bench_parametric_formula.py [--rays N] [--repeats R]

For a sphere, a torus and a cylinder typed as formulas (``core.formula.parametric``) in the
same (u, v) as ``ParametricSphere``, ``ParametricTorus`` and ``ParametricCylinder``, prints the
best-of-R intersection speed of both on N random rays (default 20,000) toward the surface, the
hit/miss disagreements and the largest differences of t, point and normal. Single thread,
float64, each surface's default seed grid, the cell grid built before timing.
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core import ParametricCylinder, ParametricSphere, ParametricTorus, Rays  # noqa: E402
from core.formula.parametric import ParametricFormula  # noqa: E402

PI = np.pi

TWINS = [
    (
        "sphere r=1.3",
        lambda: ParametricFormula(
            ("r*sin(v)*cos(u)", "r*sin(v)*sin(u)", "-r*cos(v)"),
            domain=((0.0, 2 * PI), (0.0, PI)),
            parameters={"r": 1.3},
            periodic_u=True,
        ),
        lambda: ParametricSphere(1.3),
        1.3,
    ),
    (
        "torus R=1, r=0.25",
        lambda: ParametricFormula(
            ("(R + r*cos(v))*cos(u)", "(R + r*cos(v))*sin(u)", "r*sin(v)"),
            domain=((0.0, 2 * PI), (0.0, 2 * PI)),
            parameters={"R": 1.0, "r": 0.25},
            periodic_u=True,
            periodic_v=True,
        ),
        lambda: ParametricTorus(1.0, 0.25),
        1.25,
    ),
    (
        "cylinder r=0.7, depth 2",
        lambda: ParametricFormula(
            ("r*cos(u)", "r*sin(u)", "v"),
            domain=((0.0, 2 * PI), (-1.0, 1.0)),
            parameters={"r": 0.7},
            periodic_u=True,
        ),
        lambda: ParametricCylinder(0.7, 2.0),
        1.0,
    ),
]


def best(function, repeats):
    """Best wall time of ``repeats`` calls and the last result."""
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
    args = parser.parse_args()
    rng = np.random.default_rng(1)
    print(
        "| surface | formula rays/s | built-in rays/s | ratio | hits | hit/miss differ | "
        "max Δt | max Δpoint | max Δnormal |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name, make_formula, make_builtin, reach in TWINS:
        formula, builtin = make_formula(), make_builtin()
        origins = rng.normal(size=(args.rays, 3))
        origins *= 3.0 * reach / np.linalg.norm(origins, axis=1)[:, None]
        directions = rng.uniform(-reach, reach, size=(args.rays, 3)) - origins
        rays = Rays(origins, directions)
        formula._cell_grid()
        builtin._cell_grid()
        time_formula, mine = best(lambda: formula.intersect(rays), args.repeats)
        time_builtin, theirs = best(lambda: builtin.intersect(rays), args.repeats)
        both = mine.hit & theirs.hit
        differ = int((mine.hit != theirs.hit).sum())
        dt = np.abs(mine.t[both] - theirs.t[both]).max(initial=0.0)
        dp = np.abs(mine.point[both] - theirs.point[both]).max(initial=0.0)
        dn = np.abs(mine.normal[both] - theirs.normal[both]).max(initial=0.0)
        print(
            f"| {name} | {args.rays / time_formula:,.0f} | {args.rays / time_builtin:,.0f} | "
            f"{time_formula / time_builtin:.2f} | {int(both.sum())} | {differ} | {dt:.1e} | "
            f"{dp:.1e} | {dn:.1e} |"
        )


if __name__ == "__main__":
    main()
