"""Interval enclosures of the partials: sampled gradients lie inside, and the mean-value bound
F(p) − F(q) ∈ Σ (pᵢ − qᵢ)·[∂ᵢF] holds for sampled pairs, including across jumps."""

import warnings

import mpmath
import numpy as np
import pytest

from core.formula import parse
from harness import mp_formula
from tests.core.formula.test_intervals import CASES_2D, CASES_3D, random_boxes, samples


def _check(f, boxes, points, rng):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        enclosure = f.interval_gradient(*[(lo[:, None], hi[:, None]) for lo, hi in boxes])
        plain = f.interval(*[(lo[:, None], hi[:, None]) for lo, hi in boxes])
        _, gradient = f.gradient(*points)
    # The value enclosure is the plain interval evaluation's.
    assert np.array_equal(enclosure.value.lo, plain.lo, equal_nan=True)
    assert np.array_equal(enclosure.value.hi, plain.hi, equal_nan=True)
    lo = np.broadcast_to(enclosure.lo, gradient.shape)
    hi = np.broadcast_to(enclosure.hi, gradient.shape)
    # Every partial computed at a sampled point (where it is a number) lies in the bounds.
    known = ~np.isnan(gradient)
    outside = known & ~((lo <= gradient) & (gradient <= hi))
    if outside.any():
        b, k, i = np.argwhere(outside)[0]
        raise AssertionError(
            f"{f.text}: box {[(bl[b], bh[b]) for bl, bh in boxes]} point "
            f"{[p[b, k] for p in points]} ∂{i} = {gradient[b, k, i]!r} not in "
            f"[{lo[b, k, i]!r}, {hi[b, k, i]!r}]"
        )
    # Mean-value bound between sampled pairs, on exact values (mpmath) where F is defined at
    # both points: F(p) − F(q) ∈ Σ (pᵢ − qᵢ)·[∂ᵢF]. 2,200 bits hold the sum of any two
    # float64 values exactly, so the reference does not cancel where float64 would.
    rows = rng.choice(len(boxes[0][0]), size=15, replace=False)
    with mpmath.workprec(2200):
        for b in rows:
            for k in range(3):
                p = [mpmath.mpf(float(c[b, 2 * k + 3])) for c in points]
                q = [mpmath.mpf(float(c[b, 2 * k + 4])) for c in points]
                fp = mp_formula.evaluate(f.tree, p, {})
                fq = mp_formula.evaluate(f.tree, q, {})
                if mpmath.isnan(fp) or mpmath.isnan(fq) or mpmath.isinf(fp) or mpmath.isinf(fq):
                    continue
                low = high = mpmath.mpf(0)
                for i in range(len(points)):
                    step = p[i] - q[i]
                    if step == 0:
                        continue
                    ends = [
                        step * mpmath.mpf(float(enclosure.lo[b, 0, i])),
                        step * mpmath.mpf(float(enclosure.hi[b, 0, i])),
                    ]
                    low, high = low + min(ends), high + max(ends)
                assert low <= fp - fq <= high, (f.text, b, p, q, fp - fq, low, high)
    return int(known.sum())


@pytest.mark.parametrize("text", CASES_2D)
def test_partials_are_enclosed_2d(text, rng):
    f = parse(text, ("x", "y"))
    boxes = [random_boxes(rng, 300) for _ in range(2)]
    points = [samples(rng, lo, hi, 40) for lo, hi in boxes]
    points[1] = rng.permuted(points[1], axis=1)
    assert _check(f, boxes, points, rng) > 0


@pytest.mark.parametrize("text", CASES_3D)
def test_partials_are_enclosed_3d(text, rng):
    f = parse(text, ("x", "y", "z"))
    boxes = [random_boxes(rng, 200) for _ in range(3)]
    points = [rng.permuted(samples(rng, lo, hi, 40), axis=1) for lo, hi in boxes]
    assert _check(f, boxes, points, rng) > 0


@pytest.mark.parametrize(
    "text, box, expected",
    [
        ("x^2", (1.0, 2.0), (2.0, 4.0)),
        ("sin(x)", (0.0, 1.0), (np.cos(1.0), 1.0)),
        ("1/x", (-1.0, 1.0), (-np.inf, np.inf)),  # a pole: F jumps from -inf to inf
        ("1/x", (1.0, 2.0), (-1.0, -0.25)),
        ("tan(x)", (1.0, 2.0), (-np.inf, np.inf)),
        ("select(x < 0.5, 1, 0)", (0.0, 1.0), (-np.inf, np.inf)),
        ("floor(x) + x", (0.25, 0.75), (1.0, 1.0)),  # no jump inside: floor contributes 0
        ("floor(x) + x", (0.5, 1.5), (-np.inf, np.inf)),  # a jump at 1
        ("sign(x)", (-1.0, 1.0), (-np.inf, np.inf)),
        ("abs(x)", (-1.0, 1.0), (-1.0, 1.0)),  # a kink: hull of the slopes
        ("mod(x, 1)", (0.25, 0.5), (1.0, 1.0)),
        ("mod(x, 1)", (0.75, 1.25), (-np.inf, np.inf)),
        ("select(x < 0, -x, 2*x)", (-1.0, 1.0), (-np.inf, np.inf)),
        ("select(x < 0, -x, 2*x)", (0.5, 1.0), (2.0, 2.0)),
        ("max(x, 0)", (-1.0, 1.0), (0.0, 1.0)),
        ("hypot(x, 0)", (-1.0, 1.0), (-1.0, 1.0)),
    ],
)
def test_partial_bounds_are_tight_or_infinite_across_jumps(text, box, expected):
    enclosure = parse(text, ("x",)).interval_gradient(box)
    lo, hi = float(enclosure.lo[0]), float(enclosure.hi[0])
    assert lo <= expected[0] and expected[1] <= hi
    assert np.isinf(expected[0]) or expected[0] - lo <= 1e-14 * max(1.0, abs(expected[0]))
    assert np.isinf(expected[1]) or hi - expected[1] <= 1e-14 * max(1.0, abs(expected[1]))


def test_shapes_and_structural_zeros():
    f = parse("x*y + 2", ("x", "y", "z"))
    out = f.interval_gradient(
        (np.zeros((4, 1)), np.ones((4, 1))), (np.zeros(3), np.ones(3)), (0.0, 1.0)
    )
    assert out.value.lo.shape == (4, 3) and out.lo.shape == out.hi.shape == (4, 3, 3)
    assert np.all(out.lo[..., 2] == 0.0) and np.all(out.hi[..., 2] == 0.0)
    assert np.all(out.lo[..., 0] <= 0.0) and np.all(out.hi[..., 0] >= 1.0)
