"""Root finders against mpmath."""

import mpmath
import numpy as np

from core.solvers import (
    difference_of_products,
    largest_cubic_root,
    solve_quadratic,
    solve_quadratic_textbook,
    solve_quartic,
)

mp = mpmath.mp


def _exact_quadratic(a, half_b, c):
    with mp.workdps(50):
        a, b, c = mp.mpf(float(a)), 2 * mp.mpf(float(half_b)), mp.mpf(float(c))
        root = mp.sqrt(b * b - 4 * a * c)
        return sorted(float(x) for x in ((-b - root) / (2 * a), (-b + root) / (2 * a)))


def test_stable_quadratic_keeps_the_small_root_where_the_textbook_loses_it():
    # b² ≫ ac: −b + √(b² − 4ac) cancels in the textbook form.
    a, half_b, c = np.array([1.0]), np.array([-1e8]), np.array([1.0])
    exact = _exact_quadratic(1.0, -1e8, 1.0)
    stable = solve_quadratic(a, half_b, c)[0]
    textbook = solve_quadratic_textbook(a, half_b, c)[0]
    assert abs(stable[0] - exact[0]) <= np.spacing(exact[0])
    assert abs(textbook[0] - exact[0]) / exact[0] > 1e-3


def test_stable_quadratic_matches_mpmath_on_random_coefficients():
    rng = np.random.default_rng(3)
    a = 10.0 ** rng.uniform(-6, 6, 300)
    half_b = rng.choice([-1, 1], 300) * 10.0 ** rng.uniform(-6, 6, 300)
    c = -np.abs(rng.normal(size=300)) * 10.0 ** rng.uniform(-6, 6, 300)  # real roots
    roots = solve_quadratic(a, half_b, c)
    for i in range(300):
        exact = _exact_quadratic(a[i], half_b[i], c[i])
        assert np.allclose(roots[i], exact, rtol=4e-16, atol=0)


def test_linear_case_needs_no_special_case():
    roots = solve_quadratic(np.array([0.0]), np.array([2.0]), np.array([-8.0]))
    assert roots[0, 0] == 2.0 and np.isnan(roots[0, 1])


def test_no_real_roots_is_nan():
    assert np.isnan(solve_quadratic(np.array([1.0]), np.array([0.0]), np.array([1.0]))).all()


def test_difference_of_products_is_correctly_rounded_where_plain_cancels():
    a, b = np.array([1.0 + 2**-30]), np.array([1.0 - 2**-30])
    c = d = np.array([1.0])
    with mp.workdps(50):
        exact = float(mp.mpf(float(a[0])) * mp.mpf(float(b[0])) - 1)  # −2^−60
    assert difference_of_products(a, b, c, d)[0] == exact
    assert a[0] * b[0] - c[0] * d[0] != exact


def test_largest_cubic_root_in_all_root_configurations():
    cases = [(1, 2, 3), (-1, -1, 5), (0, 0, 0.5), (2, 2, 2)]  # three real, double…
    for roots in cases:
        a, b, c = np.poly(roots)[1:]
        found = largest_cubic_root(np.array([a]), np.array([b]), np.array([c]))[0]
        assert abs(found - max(roots)) < 1e-7 * max(1, abs(max(roots)))
    # One real root and a complex pair.
    a, b, c = np.poly([1.5, 1 + 2j, 1 - 2j]).real[1:]
    assert abs(largest_cubic_root(np.array([a]), np.array([b]), np.array([c]))[0] - 1.5) < 1e-14


def test_quartic_separated_real_roots_to_near_machine_precision():
    rng = np.random.default_rng(4)
    roots = np.sort(rng.uniform(-3, 3, (2000, 4)), axis=1)
    gaps = np.diff(roots, axis=1).min(axis=1)
    roots = roots[gaps > 0.1]
    coefficients = np.array([np.poly(r) for r in roots])[:, 1:]
    found = solve_quartic(*coefficients.T, newton_steps=2)
    assert np.abs(found - roots).max() < 1e-12


def test_quartic_with_complex_pairs_reports_only_real_roots():
    rng = np.random.default_rng(5)
    real = rng.uniform(-2, 2, (500, 2))
    pair = rng.uniform(-2, 2, 500) + 1j * rng.uniform(0.2, 2, 500)
    coefficients = np.array(
        [np.poly([r[0], r[1], p, np.conj(p)]).real for r, p in zip(real, pair, strict=True)]
    )[:, 1:]
    found = solve_quartic(*coefficients.T, newton_steps=2)
    assert np.isfinite(found).sum(axis=1).tolist() == [2] * 500
    assert np.abs(found[:, :2] - np.sort(real, axis=1)).max() < 1e-10
