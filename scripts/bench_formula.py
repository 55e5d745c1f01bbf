"""Speed of formula evaluation against the same NumPy expression written by hand.

Usage: python scripts/bench_formula.py [--points N] [--repeats R]

Prints, for the sphere x^2 + y^2 + z^2 - r^2 and the gyroid on N points (default 1,000,000),
the best-of-R wall time of the formula's values, gradient and interval evaluation, and of the
hand-written NumPy equivalents, with their ratio. Single thread, float64.
"""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core.formula import parse  # noqa: E402


def best(function, repeats):
    """Best wall time of ``repeats`` calls, in seconds."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    rng = np.random.default_rng(1)
    x, y, z = rng.uniform(-2.0, 2.0, size=(3, args.points))
    r = 1.0

    sphere = parse("x^2 + y^2 + z^2 - r^2", ("x", "y", "z"), {"r": r})
    gyroid = parse("sin(x)*cos(y) + sin(y)*cos(z) + sin(z)*cos(x)", ("x", "y", "z"))
    assert np.array_equal(sphere(x, y, z), x * x + y * y + z * z - r * r)

    def hand_gradient():
        value = x * x + y * y + z * z - r * r
        return value, np.stack([2.0 * x, 2.0 * y, 2.0 * z], axis=-1)

    rows = [
        ("sphere values", lambda: sphere(x, y, z), lambda: x * x + y * y + z * z - r * r),
        ("sphere gradient", lambda: sphere.gradient(x, y, z), hand_gradient),
        (
            "gyroid values",
            lambda: gyroid(x, y, z),
            lambda: np.sin(x) * np.cos(y) + np.sin(y) * np.cos(z) + np.sin(z) * np.cos(x),
        ),
    ]
    print(f"{args.points:,} points, best of {args.repeats}, NumPy {np.__version__}")
    print(f"{'case':<18}{'formula ms':>12}{'by hand ms':>12}{'ratio':>8}")
    for name, formula, hand in rows:
        t_formula, t_hand = best(formula, args.repeats), best(hand, args.repeats)
        print(f"{name:<18}{1e3 * t_formula:>12.1f}{1e3 * t_hand:>12.1f}{t_formula / t_hand:>8.2f}")
    boxes = args.points // 10
    lo = rng.uniform(-2.0, 2.0, size=(3, boxes))
    hi = lo + 0.01
    t_interval = best(
        lambda: sphere.interval((lo[0], hi[0]), (lo[1], hi[1]), (lo[2], hi[2])), args.repeats
    )
    print(
        f"sphere interval: {boxes:,} boxes in {1e3 * t_interval:.1f} ms "
        f"({boxes / t_interval / 1e6:.2f} M boxes/s)"
    )
    t_interval_gradient = best(
        lambda: sphere.interval_gradient((lo[0], hi[0]), (lo[1], hi[1]), (lo[2], hi[2])),
        args.repeats,
    )
    print(
        f"sphere interval gradient: {boxes:,} boxes in {1e3 * t_interval_gradient:.1f} ms "
        f"({boxes / t_interval_gradient / 1e6:.2f} M boxes/s)"
    )
    # The largest formula the limits allow: parse time and evaluation on the same points.
    longest = "+".join(["x*y"] * 1024)
    t_parse = best(lambda: parse(longest, ("x", "y", "z")), args.repeats)
    chain = parse(longest, ("x", "y", "z"))
    t_chain = best(lambda: chain(x[:100_000], y[:100_000], z[:100_000]), 3)
    print(
        f"a {len(longest):,}-character formula of {chain.node_count:,} nodes: parsed in "
        f"{1e3 * t_parse:.1f} ms, evaluated on 100,000 points in {1e3 * t_chain:.0f} ms"
    )


if __name__ == "__main__":
    main()
