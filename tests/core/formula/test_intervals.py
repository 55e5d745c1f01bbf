"""Interval enclosures by dense sampling: every sampled value lies inside, NaN only if flagged.

For every function and operator, over boxes of many sizes and places (tiny, wide, degenerate,
far from the origin, straddling poles, jumps, domain edges and periodic extrema), the values
that ``Formula.values`` computes at points of the box — the corners, the centre, the integers,
0 and ±1 inside it, and random points — all lie in the enclosure; a NaN at a point means the
box is flagged undefined; an empty enclosure means every point is NaN. The exact values
(mpmath) lie inside too.
"""

import warnings

import mpmath
import numpy as np
import pytest

from core.formula import parse
from harness import mp_formula

CASES_2D = [
    "x + y",
    "x - y",
    "x * y",
    "x / y",
    "1 / (x * y)",
    "x*y - y/x",
    "-x",
    "x*1e308*y",
    "sin(3*x + y)",
    "cos(x*y)",
    "sin(x)",
    "cos(x)",
    "tan(x + 0.5*y)",
    "tan(x)",
    "asin(x*y)",
    "acos(x - y)",
    "asin(x)",
    "atan(x/y)",
    "atan2(y, x)",
    "atan2(x*y - 1, x + y)",
    "sinh(2*x)",
    "cosh(x + y)",
    "tanh(3*x*y)",
    "exp(x*y)",
    "exp(800*x) - exp(800*y)",
    "log(x)",
    "log2(x*y)",
    "log10(x + y)",
    "sqrt(x - y)",
    "sqrt(x)",
    "cbrt(x*y - 1)",
    "abs(x - y)",
    "sign(x*y)",
    "sign(x)",
    "min(x, y, x*y)",
    "max(x^2, y - 1)",
    "clamp(x, -0.5, y)",
    "hypot(x, y)",
    "floor(2*x)",
    "ceil(x - y)",
    "floor(x)*ceil(y)",
    "mod(x, 0.7)",
    "mod(x, y)",
    "mod(x, -1.5)",
    "mod(3*x, 1)",
    "pow(x, y)",
    "x^y",
    "x^2",
    "x^3",
    "x^-1",
    "x^-2",
    "x^-3",
    "x^0",
    "x^0.5",
    "x^-0.5",
    "(x - y)^1.5",
    "y^(1/3)",
    "2^x",
    "(-2)^x",
    "x^(2*y)",
    "e^x",
    "pi*x - tau*y",
    "select(x < y, sqrt(x), log(y))",
    "select(x*y >= 0.5, floor(x), -ceil(y))",
    "select(x == y, 1, 0)",
    "select(x != 0, sin(x)/x, 1)",
    "select(x <= 0.1, x, 1/x)",
    "select(x > y, x^2, -y^2)",
    "select(sqrt(x) < y, 1, 2)",
    "sin(1/x)",
    "x*sin(1/x)",
    "log(abs(x)) * y",
    "exp(1/x)",
    "tan(1/(x - y))",
    "mod(1/x, 2)",
    "(1/x)^y",
    "0.1*x + 0.2*y - 0.3",
    "x*x - y*y*y",
]

CASES_3D = [
    "x^2 + y^2 + z^2 - 1",
    "sin(x)*cos(y) + sin(y)*cos(z) + sin(z)*cos(x)",
    "(x^2 + 9/4*y^2 + z^2 - 1)^3 - x^2*z^3 - 9/80*y^2*z^3",
    "x^4 - 5*x^2 + y^4 - 5*y^2 + z^4 - 5*z^2 + 11.8",
    "(sqrt(x^2 + y^2) - 1)^2 + z^2 - 0.0625",
    "hypot(hypot(x, y), z) - 1 + 0.1*floor(4*z)",
]

SPECIAL = np.array(
    [
        0.0,
        1.0,
        -1.0,
        0.5,
        -0.5,
        2.0,
        np.pi / 2,
        -np.pi / 2,
        np.pi,
        0.7,
        -0.7,
        1.5,
        -1.5,
        1e-300,
        -1e-300,
    ]
)


def random_boxes(rng, count):
    """(lo, hi) of ``count`` intervals of many sizes, places and kinds."""
    kind = rng.integers(0, 8, count)
    centre = np.where(
        kind == 0,
        rng.uniform(-3, 3, count),
        np.where(
            kind == 1,
            rng.uniform(-1e3, 1e3, count),
            rng.choice(SPECIAL, count) + rng.choice([0.0, 1e-15, -1e-15, 1e-8, -1e-8], count),
        ),
    )
    width = 10.0 ** rng.uniform(-15, 1.3, count)
    width = np.where(kind == 4, 0.0, width)  # degenerate boxes
    lo = centre - width * rng.uniform(0, 1, count)
    hi = lo + width
    # Boxes that start or end exactly at a special value (0, ±1, ±π/2, ...).
    edge = rng.choice(SPECIAL, count)
    lo, hi = np.where(kind == 5, edge, lo), np.where(kind == 5, edge + width, hi)
    lo, hi = np.where(kind == 6, edge - width, lo), np.where(kind == 6, edge, hi)
    # Boxes near the top of the float range, where sums and products overflow.
    top = float(np.finfo(np.float64).max)
    huge = rng.uniform(-1.0, 1.0, count) * top
    lo = np.where(kind == 7, huge, lo)
    step = np.abs(huge) * np.minimum(width, 1.0) * 1e-2
    with np.errstate(over="ignore"):
        hi = np.where(kind == 7, np.where(huge > top - step, top, huge + step), hi)
    return lo, hi


def samples(rng, lo, hi, count):
    """(B, count) points of each box [lo, hi]: endpoints, specials and integers inside, random."""
    b = lo.shape[0]
    t = rng.uniform(0, 1, (b, count))
    out = lo[:, None] + t * (hi - lo)[:, None]
    out[:, 0], out[:, 1], out[:, 2] = lo, hi, lo + 0.5 * (hi - lo)
    inside = (SPECIAL[None, :] >= lo[:, None]) & (SPECIAL[None, :] <= hi[:, None])
    special = np.where(inside, SPECIAL[None, :], out[:, 2:3])
    out[:, 3 : 3 + SPECIAL.size] = special
    k = np.floor(lo)[:, None] + np.arange(1, 4)[None, :]
    out[:, -3:] = np.where(k <= hi[:, None], k, lo[:, None])
    return np.clip(out, lo[:, None], hi[:, None])


def check_enclosure(f, boxes, points):
    """Assert every sampled value lies in the enclosure; return how many were checked."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        enclosure = f.interval(*[(lo[:, None], hi[:, None]) for lo, hi in boxes])
        values = f(*points)
    enclosure = type(enclosure)(*[np.broadcast_to(a, values.shape) for a in enclosure])
    lo, hi, undefined = enclosure
    nan = np.isnan(values)
    # A NaN at a point only in a box flagged undefined.
    bad_nan = nan & ~undefined
    assert not bad_nan.any(), _report(f, boxes, points, values, enclosure, bad_nan)
    # An empty enclosure only where every point is NaN.
    empty = np.isnan(lo)
    bad_empty = empty & ~nan
    assert not bad_empty.any(), _report(f, boxes, points, values, enclosure, bad_empty)
    outside = ~nan & ~((lo <= values) & (values <= hi))
    assert not outside.any(), _report(f, boxes, points, values, enclosure, outside)
    return int((~nan).sum())


def _report(f, boxes, points, values, enclosure, mask):
    index = tuple(np.argwhere(mask)[0])
    row = index[0]
    return (
        f"{f.text}: box "
        + ", ".join(f"[{lo[row]!r}, {hi[row]!r}]" for lo, hi in boxes)
        + " point "
        + ", ".join(repr(p[index]) for p in points)
        + f" value {values[index]!r} enclosure [{enclosure.lo[index]!r}, "
        f"{enclosure.hi[index]!r}] undefined {enclosure.undefined[index]}"
    )


@pytest.mark.parametrize("text", CASES_2D)
def test_dense_samples_lie_in_the_enclosure_2d(text, rng):
    f = parse(text, ("x", "y"))
    boxes = [random_boxes(rng, 400) for _ in range(2)]
    points = [samples(rng, lo, hi, 48) for lo, hi in boxes]
    # Pair the samples of y in a shuffled order, and add the box corners explicitly.
    points[1] = rng.permuted(points[1], axis=1)
    points[1][:, :4] = np.stack([boxes[1][0], boxes[1][1], boxes[1][0], boxes[1][1]], axis=1)
    points[0][:, :4] = np.stack([boxes[0][0], boxes[0][0], boxes[0][1], boxes[0][1]], axis=1)
    assert check_enclosure(f, boxes, points) > 0


@pytest.mark.parametrize("text", CASES_3D)
def test_dense_samples_lie_in_the_enclosure_3d(text, rng):
    f = parse(text, ("x", "y", "z"))
    boxes = [random_boxes(rng, 300) for _ in range(3)]
    points = [rng.permuted(samples(rng, lo, hi, 48), axis=1) for lo, hi in boxes]
    assert check_enclosure(f, boxes, points) > 0


@pytest.mark.parametrize("text", CASES_2D + CASES_3D)
def test_exact_values_lie_in_the_enclosure(text, rng):
    variables = ("x", "y", "z") if "z" in text else ("x", "y")
    f = parse(text, variables)
    boxes = [random_boxes(rng, 12) for _ in variables]
    points = [samples(rng, lo, hi, 24)[:, ::4] for lo, hi in boxes]
    enclosure = f.interval(*[(lo[:, None], hi[:, None]) for lo, hi in boxes])
    with mpmath.workdps(40):
        for index in np.ndindex(points[0].shape):
            exact = mp_formula.evaluate(f.tree, [mpmath.mpf(p[index]) for p in points], {})
            if mpmath.isnan(exact):
                continue
            lo, hi = enclosure.lo[index[0], 0], enclosure.hi[index[0], 0]
            # Compare in mpmath: the exact value may lie between two floats.
            assert mpmath.mpf(lo) <= exact <= mpmath.mpf(hi), (text, index, lo, hi, exact)


@pytest.mark.parametrize(
    "text, box, lo, hi",
    [
        ("x^2", (1.0, 2.0), 1.0, 4.0),
        ("x^2", (-1.0, 2.0), 0.0, 4.0),
        ("x*x", (-1.0, 2.0), 0.0, 4.0),  # seen as the square it is
        ("x*(x + 0)", (-1.0, 2.0), -2.0, 4.0),  # other dependencies are not
        ("sin(x)", (0.0, np.pi), 0.0, 1.0),
        ("cos(x)", (-0.5, 0.5), np.cos(0.5), 1.0),
        ("exp(x)", (0.0, 1.0), 1.0, np.e),
        ("sqrt(x)", (4.0, 9.0), 2.0, 3.0),
        ("floor(x)", (0.5, 2.5), 0.0, 2.0),
        ("mod(x, 1)", (0.25, 0.5), 0.25, 0.5),
        ("abs(x) - 1", (-3.0, 2.0), -1.0, 2.0),
        ("atan2(1, x)", (1.0, 2.0), np.arctan2(1, 2), np.pi / 4),
        ("x^0.5", (0.0, 4.0), 0.0, 2.0),
        ("select(x < 0, -x, x^2)", (-1.0, 2.0), -2.0, 4.0),  # hull of both branches' ranges
    ],
)
def test_enclosures_are_tight(text, box, lo, hi):
    enclosure = parse(text, ("x",)).interval(box)
    assert not enclosure.undefined
    assert enclosure.lo <= lo <= hi <= enclosure.hi
    # Outward rounding costs ulps, not digits.
    assert lo - enclosure.lo <= 1e-14 * max(1.0, abs(lo))
    assert enclosure.hi - hi <= 1e-14 * max(1.0, abs(hi))


@pytest.mark.parametrize(
    "text, box, lo, hi, undefined",
    [
        ("sqrt(x)", (-1.0, 4.0), 0.0, 2.0, True),
        ("sqrt(x)", (-2.0, -1.0), np.nan, np.nan, True),
        ("log(x)", (0.0, 1.0), -np.inf, 0.0, True),
        ("log(x)", (-1.0, 0.0), np.nan, np.nan, True),
        ("asin(x)", (0.5, 2.0), np.arcsin(0.5), np.pi / 2, True),
        ("1/x", (-1.0, 1.0), -np.inf, np.inf, False),
        ("x/x", (-1.0, 1.0), -np.inf, np.inf, True),
        ("tan(x)", (1.0, 2.0), -np.inf, np.inf, False),
        ("mod(1, x)", (0.0, 0.0), np.nan, np.nan, True),
        ("(-8)^x", (0.2, 0.4), np.nan, np.nan, True),
        ("x^(1/3)", (-8.0, 8.0), 0.0, 2.0, True),
        # An infinite endpoint may be reached by a sub-expression (sin(1/x) at 0): flagged.
        ("sin(x)", (-np.inf, np.inf), -1.0, 1.0, True),
        ("atan(x)", (-np.inf, np.inf), -np.pi / 2, np.pi / 2, False),
        ("exp(x)", (-np.inf, 0.0), 0.0, 1.0, False),
        ("select(x < 0, sqrt(-1), 1)", (1.0, 2.0), 1.0, 1.0, False),
        ("select(x < 0, sqrt(-1), 1)", (-1.0, 2.0), 1.0, 1.0, True),
    ],
)
def test_domain_edges_are_flagged(text, box, lo, hi, undefined):
    enclosure = parse(text, ("x",)).interval(box)
    assert bool(enclosure.undefined) == undefined
    if np.isnan(lo):
        assert np.isnan(enclosure.lo) and np.isnan(enclosure.hi)
    else:
        assert enclosure.lo <= lo and hi <= enclosure.hi
        assert np.isinf(lo) or abs(enclosure.lo - lo) <= 1e-14 * max(1.0, abs(lo))
        assert np.isinf(hi) or abs(enclosure.hi - hi) <= 1e-14 * max(1.0, abs(hi))


def test_shapes_parameters_and_bad_boxes():
    f = parse("a*x + y", ("x", "y"), {"a": 2.0})
    lo = np.zeros((4, 1))
    enclosure = f.interval((lo, lo + 1.0), (np.zeros(3), np.ones(3)))
    assert enclosure.lo.shape == enclosure.hi.shape == enclosure.undefined.shape == (4, 3)
    assert np.all(enclosure.lo <= 0.0) and np.all(enclosure.hi >= 3.0)
    assert enclosure.undefined.dtype == bool
    assert float(f.with_parameters(a=-1.0).interval((0.0, 1.0), (0.0, 0.0)).lo) <= -1.0
    for boxes, match in [
        (((1.0, 0.0), (0.0, 1.0)), "box of x must have lo <= hi"),
        (((0.0, np.nan), (0.0, 1.0)), "box of x"),
        (((0.0, 1.0), (np.inf, np.inf)), "box of y"),
        (((0.0, 1.0),), "expected 2"),
        (((0.0, 1.0, 2.0), (0.0, 1.0)), r"\(lo, hi\) pair"),
    ]:
        with pytest.raises(ValueError, match=match):
            f.interval(*boxes)


def test_widening_at_the_top_of_the_float_range():
    # Regression: np.spacing(largest float) is inf, which once widened a lower bound of
    # 1.8e308 to -inf.
    top = float(np.finfo(np.float64).max)
    enclosure = parse("1e400 + 0.1", ("x",)).interval((0.0, 1.0))
    assert 1e308 < enclosure.lo < top and enclosure.hi == np.inf
    enclosure = parse("x + 1", ("x",)).interval((top, top))
    assert 1e308 < enclosure.lo <= top and enclosure.hi == np.inf
    enclosure = parse("x - 1", ("x",)).interval((-top, -top))
    assert enclosure.lo == -np.inf and -top <= enclosure.hi < -1e308


def test_values_known_to_be_non_negative_keep_a_zero_lower_bound():
    # Outward rounding of an exact 0 gave −4e−323, and a fractional power of the sum of squares
    # then read as "may be undefined" (a negative base): the superellipsoid's faces could not
    # be proven outside it.
    from core.formula import parse

    squares = parse("abs(x)^2 + y*y", variables=("x", "y", "z"))
    enclosure = squares.interval((-1.0, 1.0), (-0.5, 0.5), (0.0, 0.0))
    assert enclosure.lo == 0.0 and not enclosure.undefined
    root = parse("(x^2 + y^2)^0.75", variables=("x", "y", "z"))
    enclosure = root.interval((-1.0, 1.0), (-1.0, 1.0), (0.0, 0.0))
    assert enclosure.lo == 0.0 and not enclosure.undefined and enclosure.hi >= 2.0**0.75
    # A product of opposite signs may still be negative: no clamp there.
    assert (
        parse("x*y", variables=("x", "y", "z")).interval((-1.0, 1.0), (0.5, 1.0), (0.0, 0.0)).lo
        <= -1.0
    )
