"""Vectorised polynomial root finders with the rounding-error care the references recommend.

All functions work on (N,) arrays of coefficients at once (no per-ray Python loop) and return
NaN for "no root", so callers can mask with ``np.isfinite``.
"""

import numpy as np

from .tolerances import (
    STURM_MAX_BISECTIONS,
    STURM_MAX_REGULA_FALSI,
    STURM_RELATIVE_ZERO,
    TORUS_GRAZING_IMAG,
)

# Veltkamp's splitting constant 2**s + 1, s = ceil(precision / 2): 2**27 + 1 for float64's 53
# bits, 2**12 + 1 for float32's 24 (Dekker 1971).
_SPLITTER = 134217729.0
_SPLITTER_32 = np.float32(4097.0)


def two_product(a, b):
    """Exact product: ``a*b == p + e`` with p the rounded product (Dekker 1971, no FMA needed).

    Works in the precision of its arguments (float64, or float32 with its own splitter).
    """
    p = a * b
    splitter = _SPLITTER_32 if np.asarray(p).dtype == np.float32 else _SPLITTER
    a_big = splitter * a
    a_hi = a_big - (a_big - a)
    a_lo = a - a_hi
    b_big = splitter * b
    b_hi = b_big - (b_big - b)
    b_lo = b - b_hi
    e = ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo
    return p, e


def two_sum(a, b):
    """Exact sum: ``a + b == s + e`` with s the rounded sum (Knuth's TwoSum, no branch)."""
    s = a + b
    b_virtual = s - a
    e = (a - (s - b_virtual)) + (b - b_virtual)
    return s, e


def dot2(*pairs):
    """Σ aᵢ·bᵢ as accurately as if computed in twice the working precision.

    Ogita, Rump and Oishi 2005, ``Dot2``: every product and partial sum is kept as value plus
    error term.

    ``pairs`` are (a, b) array pairs of one shape; returns that shape.
    """
    (a, b), rest = pairs[0], pairs[1:]
    total, error = two_product(a, b)
    for a, b in rest:
        product, product_error = two_product(a, b)
        total, sum_error = two_sum(total, product)
        error = error + (sum_error + product_error)
    return total + error


def difference_of_products(a, b, c, d):
    """a·b − c·d without catastrophic cancellation.

    Both products are formed exactly as rounded value plus error term (``two_product``), so the
    only rounding that matters is the final one, as in Kahan's FMA algorithm (PBRT-v4
    ``DifferenceOfProducts``; Jeannerod, Louvet and Muller 2013).
    """
    p1, e1 = two_product(a, b)
    p2, e2 = two_product(c, d)
    return (p1 - p2) + (e1 - e2)


def solve_quadratic(a, half_b, c, discriminant=None, sort=True):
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
    sort : bool
        Whether to sort the two roots (a caller that sorts later, or takes the nearest in a
        range, need not).

    Returns
    -------
    roots : (N, 2) float
        Sorted roots (or t₀, t₁ as found); a double root appears twice; NaN where Δ' < 0 or the
        root is not finite.
    """
    if discriminant is None:
        discriminant = difference_of_products(half_b, half_b, a, c)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        root_disc = np.sqrt(discriminant)  # NaN where Δ' < 0
        q = -(half_b + np.copysign(root_disc, half_b))
        t0 = q / a
        t1 = c / q
    roots = np.stack([t0, t1], axis=-1)
    roots[~np.isfinite(roots)] = np.nan
    return np.sort(roots, axis=-1) if sort else roots  # NaN sorts last


def solve_quadratic_textbook(a, half_b, c):
    """The textbook (−b ± √(b² − 4ac)) / 2a, kept only as the accuracy report's baseline."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        root_disc = np.sqrt(half_b * half_b - a * c)
        roots = np.stack([(-half_b - root_disc) / a, (-half_b + root_disc) / a], axis=-1)
    roots[~np.isfinite(roots)] = np.nan
    return np.sort(roots, axis=-1)


def _horner(coefficients, x):
    """Value and derivative of monic polynomials at x, one polynomial per entry.

    coefficients : sequence of k (M,) arrays, of x^(k−1) … x^0 after the leading 1; x : (M,).

    Starts from the first step's exact result for finite x (derivative 0·x + 1 = 1, value
    1·x + c = x + c); a non-finite x gives a non-finite value or step, which callers reject.
    """
    value = x + coefficients[0]
    derivative = np.ones_like(x)
    for coefficient in coefficients[1:]:
        derivative *= x
        derivative += value
        value *= x
        value += coefficient
    return value, derivative


def polish_roots(coefficients, roots, steps):
    """Newton steps on a monic polynomial, per root, keeping a step only if it lowers |p|.

    Parameters
    ----------
    coefficients : (N, k) float
        The monic polynomial x^k + c[0]·x^(k−1) + … + c[k−1].
    roots : (N, m) float
        Approximate roots (NaN and infinite entries are left alone).
    steps : int
        Newton iterations.
    """
    roots = roots.copy()
    polynomial = [coefficients[:, column] for column in range(coefficients.shape[1])]
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        # One root column at a time, every row: a NaN or infinite root gives a NaN step, which
        # is never taken (cheaper than gathering the finite roots and scattering them back).
        for column in range(roots.shape[1]):
            x = roots[:, column].copy()
            value, derivative = _horner(polynomial, x)
            for _ in range(steps):
                candidate = value / derivative
                np.subtract(x, candidate, out=candidate)
                new_value, new_derivative = _horner(polynomial, candidate)
                better = np.isfinite(candidate)
                better &= np.abs(new_value) < np.abs(value)
                np.copyto(x, candidate, where=better)
                np.copyto(value, new_value, where=better)
                np.copyto(derivative, new_derivative, where=better)
            roots[:, column] = x
    return roots


def largest_cubic_root(a, b, c):
    """Largest real root of the monic cubic x³ + a·x² + b·x + c (always exists), shape (N,).

    Depressed cubic via x = y − a/3, then the trigonometric form when three roots are real and
    Cardano's formula in its cancellation-free orientation otherwise (Numerical Recipes §5.6),
    followed by two Newton steps on the original cubic.
    """
    shift = a / 3.0
    p = b - a * shift
    q = (2.0 * shift * shift - b) * shift + c  # 2a³/27 − ab/3 + c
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


def solve_quartic(c3, c2, c1, c0, newton_steps, sort=True):
    """Real roots of the monic quartic x⁴ + c3·x³ + c2·x² + c1·x + c0, ascending, shape (N, 4).

    Ferrari's method: depress the quartic, take the largest root m of the resolvent cubic (it is
    never below p/2, so √(2m − p) is real), split into two quadratics solved in the stable form,
    then polish every root with Newton on the original quartic. A complex pair whose imaginary
    part is below ``TORUS_GRAZING_IMAG`` (callers scale the variable to order one first) is kept
    as a double root: a grazing contact that float64 cannot tell from a near miss.

    Returns NaN for missing roots. ``sort=False`` leaves them in the order found (a caller
    taking the nearest root in a range needs no order).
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
        # Unsorted: the four roots are polished one by one and sorted together at the end.
        pair = solve_quadratic(ones, half_b, const, discriminant=discriminant, sort=False)
        grazing = (discriminant < 0.0) & (np.sqrt(np.abs(discriminant)) <= TORUS_GRAZING_IMAG)
        pair[grazing] = -half_b[grazing, None]
        roots.append(pair)
    y = np.concatenate(roots, axis=-1)
    x = y - shift[:, None]
    coefficients = np.stack([c3, c2, c1, c0], axis=-1)
    x = polish_roots(coefficients, x, newton_steps)
    return np.sort(x, axis=-1) if sort else x


# -- certified real roots: Sturm sequence, bisection and regula falsi ---------------------------


def _polynomial_values(coefficients, x):
    """Values of polynomials at x: coefficients (M, ..., k) highest degree first, x (M,)."""
    value = np.zeros(coefficients.shape[:-1])
    x = x.reshape(x.shape + (1,) * (value.ndim - 1))
    for column in range(coefficients.shape[-1]):
        value = value * x + coefficients[..., column]
    return value


def _normalised(polynomial, drop_small=True):
    """Rows scaled by their largest |coefficient| (a positive factor: signs are unchanged).

    Coefficients below ``STURM_RELATIVE_ZERO`` of it set to zero when ``drop_small``;
    all-zero rows stay zero.
    """
    scale = np.abs(polynomial).max(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        scaled = np.where(scale > 0.0, polynomial / scale, 0.0)
    if drop_small:
        scaled[np.abs(scaled) <= STURM_RELATIVE_ZERO] = 0.0
    return scaled


def _negated_remainder(numerator, denominator):
    """−(numerator mod denominator) per row, both (M, k) highest degree first (same width).

    The denominator's degree is per row (its leading zeros are skipped); a zero denominator
    gives a zero remainder, which ends that row's Sturm chain.
    """
    numerator = numerator.copy()
    width = numerator.shape[1]
    nonzero = denominator != 0.0
    lead_index = np.where(nonzero.any(axis=1), np.argmax(nonzero, axis=1), width)
    degree_den = width - 1 - lead_index  # −1 for the zero polynomial
    rows = np.arange(numerator.shape[0])
    lead = denominator[rows, np.minimum(lead_index, width - 1)]
    for shift in range(width - 1, -1, -1):
        # Eliminate the numerator's term of degree (shift + degree_den) where it exists.
        column = width - 1 - (shift + degree_den)
        active = (degree_den >= 0) & (column >= 0) & (column < width)
        if not active.any():
            continue
        col = np.clip(column, 0, width - 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            factor = np.where(active, numerator[rows, col] / lead, 0.0)
        # numerator −= factor · x^shift · denominator
        for j in range(width):
            source = j + shift  # denominator column moved left
            if source < width:
                numerator[:, j] -= factor * denominator[:, source]
        numerator[rows[active], col[active]] = 0.0  # exactly eliminated
    remainder = np.where((degree_den >= 0)[:, None], numerator, 0.0)
    remainder[degree_den == 0] = 0.0  # division by a constant: exact
    return -remainder


def sturm_sequence(coefficients):
    """The Sturm chain p₀ = p, p₁ = p′, pₖ₊₁ = −(pₖ₋₁ mod pₖ) of polynomials, per row.

    Parameters
    ----------
    coefficients : (M, n + 1) float
        p highest degree first.

    Returns
    -------
    chain : (M, n + 1, n + 1) float
        Chain members (each scaled by a positive factor, which leaves sign counts unchanged;
        from p₂ on, coefficients below ``STURM_RELATIVE_ZERO`` of a member's largest are zero, as
        POV-Ray's ``buildsturm``/``modp`` do with their SMALL_ENOUGH); absent members are zero.
    """
    count, width = coefficients.shape
    degree = width - 1
    chain = np.zeros((count, width, width))
    # p itself and p′ keep every coefficient (the roots are refined on p: dropping a small
    # coefficient would move them); only the derived members, whose leading terms may be pure
    # rounding noise, drop negligible terms.
    chain[:, 0] = _normalised(coefficients, drop_small=False)
    derivative = np.zeros_like(coefficients)
    derivative[:, 1:] = coefficients[:, :-1] * np.arange(degree, 0, -1)
    chain[:, 1] = _normalised(derivative, drop_small=False)
    for k in range(2, width):
        chain[:, k] = _normalised(_negated_remainder(chain[:, k - 2], chain[:, k - 1]))
    return chain


def sign_changes(chain, x):
    """Sign changes of a Sturm chain at x, zeros skipped, shape (M,)."""
    values = _polynomial_values(chain, x)
    signs = np.sign(values)
    changes = np.zeros(x.shape, dtype=np.int64)
    last = np.zeros(x.shape)
    for k in range(signs.shape[1]):
        current = signs[:, k]
        changes += current * last < 0.0
        last = np.where(current != 0.0, current, last)
    return changes


def solve_polynomial_sturm(coefficients, lo, hi):
    """Every distinct real root of each polynomial in (lo, hi], certified by a Sturm sequence.

    Sturm's theorem counts the distinct real roots in (a, b] as V(a) − V(b), the sign changes
    of the chain at the ends. Each root k is isolated by bisection on that count (vectorised
    over rays and roots: the loop is over iterations, never rays), then refined in its isolating
    bracket by the Illinois variant of regula falsi (Dowell and Jarratt 1971) until its estimate
    stops moving — POV-Ray's ``sturm`` option does the same
    (polysolve: sbisect, then regula falsi). A multiple or clustered root that no bracket
    separates from its neighbours is bisected down to the rounding level.

    Parameters
    ----------
    coefficients : (M, n + 1) float
        Highest degree first.
    lo, hi : (M,) float
        The search interval; roots outside it are not reported.

    Returns
    -------
    roots : (M, n) float
        Ascending, NaN for missing ones; a multiple root appears once.
    """
    count, width = coefficients.shape
    degree = width - 1
    roots = np.full((count, degree), np.nan)
    if count == 0:
        return roots
    chain = sturm_sequence(coefficients)
    v_lo = sign_changes(chain, lo)
    number = np.clip(v_lo - sign_changes(chain, hi), 0, degree)
    ray, index = np.nonzero(np.arange(degree)[None, :] < number[:, None])
    if ray.size == 0:
        return roots
    members = chain[ray]
    a, b, f_a, f_b, isolated = _isolate_by_count(members, lo[ray], hi[ray], index + 1, v_lo[ray])
    x = 0.5 * (a + b)
    rows = np.flatnonzero(isolated)
    x[rows] = _illinois(members[rows, 0], a[rows], b[rows], f_a[rows], f_b[rows])
    roots[ray, index] = x
    # A multiple root counted once; clustered roots bisected to one point appear once each.
    return np.sort(roots, axis=1)


def _isolate_by_count(members, lo, hi, target, base):
    """Bisect each bracket on the Sturm count until it holds one simple root.

    Bisection on the count until the bracket (a, b] holds root ``target − 1`` (0-based) and no
    other, with a sign change of p across it (a simple root). Counts and values at the ends are
    carried along.

    Parameters
    ----------
    members : (K, n + 1, n + 1) float
        The Sturm chain of each root's polynomial (``sturm_sequence``), p itself first.
    lo, hi : (K,) float
        The search interval of each root's polynomial.
    target : (K,) int
        The count, over (lo, x], at which each root is reached (root k: k + 1).
    base : (K,) int
        Sign changes of the chain at ``lo``.

    Returns
    -------
    a, b : (K,) float
        The final brackets.
    f_a, f_b : (K,) float
        p at their ends.
    isolated : (K,) bool
        Where the bracket isolates a simple root (else a multiple or clustered root, bisected
        to the rounding level).
    """
    a, b = lo.copy(), hi.copy()
    count_a = base - sign_changes(members, a)  # roots in (lo, a]: < target
    count_b = base - sign_changes(members, b)  # roots in (lo, b]: ≥ target
    f_a = _polynomial_values(members[:, 0], a)
    f_b = _polynomial_values(members[:, 0], b)
    isolated = np.zeros(a.size, dtype=bool)
    rows = np.arange(a.size)
    # Each bisection halves the bracket: STURM_MAX_BISECTIONS for a bracket of order one, and
    # one more per doubling of the widest bracket beyond that (a wide Cauchy bound).
    widest = float(np.max(hi - lo))
    extra = int(np.ceil(np.log2(widest))) if np.isfinite(widest) and widest > 1.0 else 0
    for _ in range(STURM_MAX_BISECTIONS + extra):
        simple = (
            (count_a[rows] == target[rows] - 1)
            & (count_b[rows] == target[rows])
            & (f_a[rows] * f_b[rows] < 0.0)
        )
        isolated[rows[simple]] = True
        mid = 0.5 * (a[rows] + b[rows])
        tiny = ~((mid > a[rows]) & (mid < b[rows]))  # bracket at the rounding level
        go = ~(simple | tiny)
        rows, mid = rows[go], mid[go]
        if rows.size == 0:
            break
        count_mid = base[rows] - sign_changes(members[rows], mid)
        f_mid = _polynomial_values(members[rows, 0], mid)
        reached = count_mid >= target[rows]
        right, left = rows[reached], rows[~reached]
        b[right], count_b[right], f_b[right] = mid[reached], count_mid[reached], f_mid[reached]
        a[left], count_a[left], f_a[left] = mid[~reached], count_mid[~reached], f_mid[~reached]
    return a, b, f_a, f_b, isolated


def _illinois(p, ra, rb, fa, fb):
    """The root of each p in its isolating bracket [ra, rb] by Illinois regula falsi, (K,).

    It keeps the bracket, converges superlinearly (order 1.44; Dowell and Jarratt 1971) and
    stops once its estimate stops moving; the root is the end of the final bracket with the
    smaller |p|.

    Parameters
    ----------
    p : (K, n + 1) float
        Coefficients, highest degree first.
    ra, rb : (K,) float
        Brackets with a sign change of p across them (updated in place).
    fa, fb : (K,) float
        p at ``ra`` and ``rb`` (updated in place).
    """
    side = np.zeros(ra.size, dtype=np.int64)
    previous = np.full(ra.size, np.nan)
    live = np.arange(ra.size)
    for _ in range(STURM_MAX_REGULA_FALSI):
        if live.size == 0:
            break
        la, lb, lfa, lfb = ra[live], rb[live], fa[live], fb[live]
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            c = (la * lfb - lb * lfa) / (lfb - lfa)
        c = np.where((c > la) & (c < lb), c, 0.5 * (la + lb))
        fc = _polynomial_values(p[live], c)
        move_a = np.sign(fc) == np.sign(lfa)  # root in (c, b]
        lfb = np.where(move_a & (side[live] == 1), 0.5 * lfb, lfb)  # Illinois halving
        lfa = np.where(~move_a & (side[live] == -1), 0.5 * lfa, lfa)
        la, lfa = np.where(move_a, c, la), np.where(move_a, fc, lfa)
        lb, lfb = np.where(move_a, lb, c), np.where(move_a, lfb, fc)
        side[live] = np.where(move_a, 1, -1)
        # Converged: p(c) is exactly zero, or c repeats the previous estimate to within an ulp
        # (Illinois converges superlinearly; below the rounding level of p its sign is noise
        # and the estimate stops moving).
        exact = (fc == 0.0) | (np.abs(c - previous[live]) <= np.spacing(np.abs(c)))
        previous[live] = c
        la, lb = np.where(exact, c, la), np.where(exact, c, lb)
        lfa, lfb = np.where(exact, fc, lfa), np.where(exact, fc, lfb)
        ra[live], rb[live], fa[live], fb[live] = la, lb, lfa, lfb
        mid = 0.5 * (la + lb)
        live = live[(mid > la) & (mid < lb)]
    return np.where(np.abs(fa) <= np.abs(fb), ra, rb)
