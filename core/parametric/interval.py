"""Interval arithmetic over NumPy arrays, for bounds of P(u, v) and its partials over a cell.

An interval is a pair of arrays (lo, hi) with lo ≤ hi elementwise. The operations are the
textbook ones (Moore, "Interval Analysis", 1966): sums add endpoints, products take the
extremes of the four endpoint products, cos and sin take the endpoint values and ±1 where an
extremum of the function lies inside. They are evaluated in round-to-nearest float64, not with
outward rounding: each result may lie a few ulps inside the exact bound, which the caller
covers by widening its final bound by γₙ of its magnitude (``cells.CELL_ROUNDINGS``).
"""

import numpy as np

TWO_PI = 2.0 * np.pi


def add(a, b):
    """[a] + [b]."""
    return a[0] + b[0], a[1] + b[1]


def sub(a, b):
    """[a] − [b]."""
    return a[0] - b[1], a[1] - b[0]


def scale(k, a):
    """k·[a] for a scalar or array k (of any sign)."""
    x, y = k * a[0], k * a[1]
    return np.minimum(x, y), np.maximum(x, y)


def offset(k, a):
    """The interval [a] shifted by k."""
    return k + a[0], k + a[1]


def mul(a, b):
    """[a]·[b]: the extremes of the four endpoint products."""
    p1, p2, p3, p4 = a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1]
    return (
        np.minimum(np.minimum(p1, p2), np.minimum(p3, p4)),
        np.maximum(np.maximum(p1, p2), np.maximum(p3, p4)),
    )


def neg(a):
    """−[a]."""
    return -a[1], -a[0]


def point(x):
    """The degenerate interval [x, x]."""
    x = np.asarray(x, dtype=np.float64)
    return x, x


def cos(a):
    """The range of cos over [lo, hi]: endpoint values, 1 at 2πk inside, −1 at π + 2πk."""
    lo, hi = a
    c_lo, c_hi = np.cos(lo), np.cos(hi)
    low, high = np.minimum(c_lo, c_hi), np.maximum(c_lo, c_hi)
    has_max = np.ceil(lo / TWO_PI) <= np.floor(hi / TWO_PI)
    has_min = np.ceil((lo - np.pi) / TWO_PI) <= np.floor((hi - np.pi) / TWO_PI)
    full = (hi - lo) >= TWO_PI
    return np.where(has_min | full, -1.0, low), np.where(has_max | full, 1.0, high)


def sin(a):
    """The range of sin over [lo, hi], as cos(x − π/2)."""
    return cos((a[0] - 0.5 * np.pi, a[1] - 0.5 * np.pi))


def magnitude(a):
    """The largest |x| over [lo, hi]."""
    return np.maximum(np.abs(a[0]), np.abs(a[1]))


def stack(components):
    """Three intervals (one per coordinate) as (lo (..., 3), hi (..., 3))."""
    lo = np.stack(
        [
            np.broadcast_to(c[0], np.broadcast(*[x[0] for x in components]).shape)
            for c in components
        ],
        axis=-1,
    )
    hi = np.stack([np.broadcast_to(c[1], lo.shape[:-1]) for c in components], axis=-1)
    return lo, hi
