"""Vectorised polynomial root finders with the rounding-error care the references recommend.

All functions work on (N,) arrays of coefficients at once (no per-ray Python loop) and return
NaN for "no root", so callers can mask with ``np.isfinite``.
"""

import numpy as np

from .tolerances import TORUS_GRAZING_IMAG

# Veltkamp's splitting constant 2**27 + 1 for float64 (Dekker 1971).
_SPLITTER = 134217729.0


def two_product(a, b):
    """Exact product: ``a*b == p + e`` with p the rounded product (Dekker 1971, no FMA needed)."""
    p = a * b
    a_big = _SPLITTER * a
    a_hi = a_big - (a_big - a)
    a_lo = a - a_hi
    b_big = _SPLITTER * b
    b_hi = b_big - (b_big - b)
    b_lo = b - b_hi
    e = ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo
    return p, e


def difference_of_products(a, b, c, d):
    """a·b − c·d without catastrophic cancellation.

    Both products are formed exactly as rounded value plus error term (``two_product``), so the
    only rounding that matters is the final one, as in Kahan's FMA algorithm (PBRT-v4
    ``DifferenceOfProducts``; Jeannerod, Louvet and Muller 2013).
    """
    p1, e1 = two_product(a, b)
    p2, e2 = two_product(c, d)
    return (p1 - p2) + (e1 - e2)


def solve_quadratic(a, half_b, c, discriminant=None):
    """Real roots of a·t² + 2·half_b·t + c = 0, ascending, NaN where missing.

    Uses the Numerical-Recipes form q = −(b' + sign(b')·√Δ'), t₀ = q/a, t₁ = c/q, which never
    subtracts nearly equal numbers (Press et al., *Numerical Recipes* §5.6; Ray Tracing Gems
    ch. 7). Δ' = b'² − a·c is a difference of products unless the caller supplies a better one
    (a sphere computes it geometrically). ``a == 0`` needs no special case: q = −2b', t₀ = ±∞ is
    dropped and t₁ = −c/(2b') is the linear root.

    Parameters
    ----------
    a, half_b, c : (N,) float
    discriminant : (N,) float, optional
        Δ' = half_b² − a·c computed accurately by the caller.

    Returns
    -------
    roots : (N, 2) float
        Sorted roots; a double root appears twice; NaN where Δ' < 0 or the root is not finite.
    """
    if discriminant is None:
        discriminant = difference_of_products(half_b, half_b, a, c)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        root_disc = np.sqrt(discriminant)            # NaN where Δ' < 0
        q = -(half_b + np.copysign(root_disc, half_b))
        t0 = q / a
        t1 = c / q
    roots = np.stack([t0, t1], axis=-1)
    roots[~np.isfinite(roots)] = np.nan
    return np.sort(roots, axis=-1)                   # NaN sorts last


def solve_quadratic_textbook(a, half_b, c):
    """The textbook (−b ± √(b² − 4ac)) / 2a, kept only as the accuracy report's baseline."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        root_disc = np.sqrt(half_b * half_b - a * c)
        roots = np.stack([(-half_b - root_disc) / a, (-half_b + root_disc) / a], axis=-1)
    roots[~np.isfinite(roots)] = np.nan
    return np.sort(roots, axis=-1)


def _horner(coefficients, x):
    """Value and derivative of monic polynomials at x, one polynomial per entry.

    coefficients : (M, k) of x^(k−1) … x^0 after the leading 1; x : (M,).
    """
    value = np.ones_like(x)
    derivative = np.zeros_like(x)
    for column in range(coefficients.shape[1]):
        derivative = derivative * x + value
        value = value * x + coefficients[:, column]
    return value, derivative


def polish_roots(coefficients, roots, steps):
    """Newton steps on a monic polynomial, per root, keeping a step only if it lowers |p|.

    Parameters
    ----------
    coefficients : (N, k) float
        The monic polynomial x^k + c[0]·x^(k−1) + … + c[k−1].
    roots : (N, m) float
        Approximate roots (NaN entries are left alone, and cost nothing).
    steps : int
        Newton iterations.
    """
    roots = roots.copy()
    rows, columns = np.nonzero(np.isfinite(roots))
    x = roots[rows, columns]
    polynomial = coefficients[rows]
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        value, derivative = _horner(polynomial, x)
        for _ in range(steps):
            candidate = x - value / derivative
            new_value, new_derivative = _horner(polynomial, candidate)
            better = np.isfinite(candidate) & (np.abs(new_value) < np.abs(value))
            x = np.where(better, candidate, x)
            value = np.where(better, new_value, value)
            derivative = np.where(better, new_derivative, derivative)
    roots[rows, columns] = x
    return roots


def largest_cubic_root(a, b, c):
    """Largest real root of the monic cubic x³ + a·x² + b·x + c (always exists), shape (N,).

    Depressed cubic via x = y − a/3, then the trigonometric form when three roots are real and
    Cardano's formula in its cancellation-free orientation otherwise (Numerical Recipes §5.6),
    followed by two Newton steps on the original cubic.
    """
    shift = a / 3.0
    p = b - a * shift
    q = (2.0 * shift * shift - b) * shift + c        # 2a³/27 − ab/3 + c
    half_q = 0.5 * q
    third_p = p / 3.0
    discriminant = half_q * half_q + third_p * third_p * third_p
    with np.errstate(invalid="ignore", divide="ignore"):
        # Three real roots: y = 2·√(−p/3)·cos(φ/3), the largest for k = 0.
        radius = np.sqrt(np.maximum(-third_p, 0.0))
        cos_phi = np.clip(-half_q / (radius * radius * radius), -1.0, 1.0)
        y_trig = 2.0 * radius * np.cos(np.arccos(cos_phi) / 3.0)
        # One real root: u³ = −q/2 − sign(q)·√D keeps the larger magnitude, v = −p/(3u).
        u = np.cbrt(-half_q - np.copysign(np.sqrt(np.maximum(discriminant, 0.0)), half_q))
        y_cardano = np.where(u != 0.0, u - third_p / u, 0.0)
    y = np.where(discriminant <= 0.0, y_trig, y_cardano)
    y = np.where(np.isfinite(y), y, 0.0)
    coefficients = np.stack([a, b, c], axis=-1)
    return polish_roots(coefficients, (y - shift)[:, None], 2)[:, 0]


def solve_quartic(c3, c2, c1, c0, newton_steps):
    """Real roots of the monic quartic x⁴ + c3·x³ + c2·x² + c1·x + c0, ascending, shape (N, 4).

    Ferrari's method: depress the quartic, take the largest root m of the resolvent cubic (it is
    never below p/2, so √(2m − p) is real), split into two quadratics solved in the stable form,
    then polish every root with Newton on the original quartic. A complex pair whose imaginary
    part is below ``TORUS_GRAZING_IMAG`` (callers scale the variable to order one first) is kept
    as a double root: a grazing contact that float64 cannot tell from a near miss.

    Returns NaN for missing roots.
    """
    # Depress: x = y − c3/4 gives y⁴ + p·y² + q·y + r.
    shift = c3 / 4.0
    shift2 = shift * shift
    p = c2 - 6.0 * shift2
    q = c1 - 2.0 * c2 * shift + 8.0 * shift2 * shift
    r = c0 - c1 * shift + c2 * shift2 - 3.0 * shift2 * shift2
    # Resolvent: (y² + m)² = (2m − p)·y² − q·y + (m² − r) must be a perfect square:
    # m³ − (p/2)·m² − r·m + (p·r/2 − q²/8) = 0.
    m = largest_cubic_root(-0.5 * p, -r, 0.5 * p * r - 0.125 * q * q)
    m = np.maximum(m, 0.5 * p)
    slope = np.sqrt(2.0 * m - p)
    # u with u² = m² − r: q/(2·slope) unless slope is tiny (symmetric, q ≈ 0), then the root.
    u_sqrt = np.copysign(np.sqrt(np.maximum(m * m - r, 0.0)), q)
    with np.errstate(invalid="ignore", divide="ignore"):
        u_div = q / (2.0 * slope)
    u = np.where(slope * slope > np.abs(u_sqrt), u_div, u_sqrt)
    # (y² − slope·y + m + u)(y² + slope·y + m − u) = 0
    ones = np.ones_like(m)
    roots = []
    for half_b, const in ((-0.5 * slope, m + u), (0.5 * slope, m - u)):
        discriminant = half_b * half_b - const
        pair = solve_quadratic(ones, half_b, const, discriminant=discriminant)
        grazing = (discriminant < 0.0) & (np.sqrt(np.abs(discriminant)) <= TORUS_GRAZING_IMAG)
        pair[grazing] = -half_b[grazing, None]
        roots.append(pair)
    y = np.concatenate(roots, axis=-1)
    x = y - shift[:, None]
    coefficients = np.stack([c3, c2, c1, c0], axis=-1)
    x = polish_roots(coefficients, x, newton_steps)
    return np.sort(x, axis=-1)
