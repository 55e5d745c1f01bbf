"""Stability, category 7: quartics with clustered, multiple and widely spread roots.

The published accuracy test set of Orellana and De Michele, "Algorithm 1010: Boosting
Efficiency in Solving Quartic Equations with No Compromise in Accuracy", ACM TOMS 46(2),
article 20 (2020), https://doi.org/10.1145/3386241: its 24 cases as shipped in the authors'
test driver (github.com/cridemichel/quarticpp, accuracytest.cpp); cases 14–18 are Strobach's
(J. Comput. Appl. Math. 234, 2010). Each case is given by its exact roots (cases 23 and 24 by
coefficients); the monic coefficients are formed exactly in mpmath and rounded to float64.

Reference: the real roots of those *rounded* coefficients, by mpmath at 80 digits — what a
solver can be asked for. Bound for a root x of multiplicity m: 8·(κₘ·u)^(1/m)·|x| with
κₘ = Σ|cᵢ||x|ⁱ / (|x|ᵐ·|p⁽ᵐ⁾(x)|/m!), the condition of that root under relative coefficient
perturbations of u (Wilkinson; for m = 1 the usual κ = Σ|cᵢ||x|ⁱ / |x·p′(x)|); the factor 8
covers the few roundings of the solver itself. A solver must find every distinct real root
within its bound and report nothing farther than that from a real root.

The torus only ever hands the solvers quartics in its shifted, scaled frame (coefficients of
order one): cases whose coefficients spread over 13 or more orders of magnitude are outside
what either solver is built for, and the ones they lose are listed in LOST — an expected
failure each (strict: if one starts passing, the list must be updated).
"""

import mpmath
import numpy as np
import pytest

from core.solvers import solve_polynomial_sturm, solve_quartic
from core.tolerances import MACHINE_EPSILON as U

mp = mpmath.mp

# Roots of cases 1–22 (real, or (real, imaginary) for a complex root), as the driver gives them.
CASES = {
    1: ["1e9", "1e6", "1e3", "1"],
    2: ["2.003", "2.002", "2.001", "2"],
    3: ["1e53", "1e50", "1e49", "1e47"],
    4: ["1e14", "2", "1", "-1"],
    5: ["-2e7", "1e7", "1", "-1"],
    6: ["1e7", "-1e6", ("1", "1"), ("1", "-1")],
    7: ["-7", "-4", ("-1e6", "1e5"), ("-1e6", "-1e5")],
    8: ["1e8", "11", ("1e3", "1"), ("1e3", "-1")],
    9: [("1e7", "1e6"), ("1e7", "-1e6"), ("1", "2"), ("1", "-2")],
    10: [("1e4", "3"), ("1e4", "-3"), ("-7", "1e3"), ("-7", "-1e3")],
    11: [("1.001", "4.998"), ("1.001", "-4.998"), ("1.000", "5.001"), ("1.000", "-5.001")],
    12: [("1e3", "3"), ("1e3", "-3"), ("1e3", "1"), ("1e3", "-1")],
    13: [("2", "1e4"), ("2", "-1e4"), ("1", "1e3"), ("1", "-1e3")],
    14: ["1000", "1000", "1000", "1000"],
    15: ["1000", "1000", "1000", "2**-48"],
    16: [("1", "0.1"), ("1", "-0.1"), ("1e16", "1e7"), ("1e16", "-1e7")],
    17: ["10000", "10001", "10010", "10100"],
    18: [("4e5", "3e2"), ("4e5", "-3e2"), ("3e4", "7e3"), ("3e4", "-7e3")],
    19: ["1e44", "1e30", "1e30", "1.0"],
    20: ["1e14", "1e7", "1e7", "1.0"],
    21: ["1e15", "1e7", "1e7", "1.0"],
    22: ["1e154", "1e152", "10.0", "1.0"],
}

#: (case, solver) pairs the solvers lose, with what goes wrong (measured).
LOST = {
    (1, "closed_form"): "roots 1…1e9: 5 digits lost on the root 1 (1.2e-11)",
    (3, "closed_form"): "spread 1e47…1e53: resolvent cubic overflows",
    (3, "sturm"): "spread 1e47…1e53: the float64 Sturm chain loses its signs",
    (4, "closed_form"): "root 1e14 beside 1, 2, −1: two roots lost",
    (4, "sturm"): "root 1e14 beside 1, 2, −1: chain signs lost near 0",
    (5, "closed_form"): "roots ±1 beside −2e7, 1e7: 1.1e-14 relative, 12× the bound",
    (6, "sturm"): "roots 1e7, −1e6: chain signs lost, both roots misplaced",
    (8, "closed_form"): "roots 1e8 and 11: root 11 to 4.7e-9 only",
    (16, "closed_form"): "complex pair 1 ± 0.1i kept as a grazing double root",
    (19, "closed_form"): "spread 1e44: overflow",
    (19, "sturm"): "spread 1e44: chain signs lost",
    (20, "closed_form"): "spread 1e14 with a double root: lost",
    (20, "sturm"): "spread 1e14 with a double root: chain signs lost",
    (21, "closed_form"): "spread 1e15 with a double root: lost",
    (21, "sturm"): "spread 1e15 with a double root: chain signs lost",
    (22, "closed_form"): "spread 1e154: overflow",
    (22, "sturm"): "spread 1e154: overflow",
    (24, "closed_form"): "spread 1e60 (S = 1e30): overflow",
    (24, "sturm"): "spread 1e60 (S = 1e30): chain signs lost",
}


def _coefficients(case):
    """Monic coefficients (x⁴ first) rounded to float64, from exact roots or the driver's own."""
    with mp.workdps(80):
        if case == 23:
            return [1.0, 1.0, 1.0, 3.0 / 8.0, 0.001]
        if case == 24:
            S = mp.mpf("1e30")
            return [1.0, float(-(1 + 1 / S)), float(1 / S - S * S), float(S * S + S), float(-S)]
        roots = [
            mp.mpc(*r) if isinstance(r, tuple) else mp.mpc(mp.mpf(2) ** -48 if r == "2**-48" else r)
            for r in CASES[case]
        ]
        poly = [mp.mpc(1)]
        for root in roots:
            poly = [
                a - root * b for a, b in zip(poly + [mp.mpc(0)], [mp.mpc(0)] + poly, strict=True)
            ]
        return [float(mp.re(c)) for c in poly]


_REFERENCES = {}


def _horner(coefficients, x):
    value = mp.mpf(0)
    for c in coefficients:
        value = value * x + c
    return value


def _reference(coefficients):
    """Distinct real roots of the float64 polynomial with their bound (cached per case)."""
    key = tuple(coefficients)
    if key not in _REFERENCES:
        _REFERENCES[key] = _compute_reference(coefficients)
    return _REFERENCES[key]


def _compute_reference(coefficients):
    with mp.workdps(80):
        c = [mp.mpf(x) for x in coefficients]
        roots = mp.polyroots(c[::-1], maxsteps=1000, extraprec=1000, asc=True)
        real = sorted(mp.re(r) for r in roots if abs(mp.im(r)) <= mp.mpf(10) ** -50 * abs(r))
        groups = []
        for r in real:
            if groups and abs(r - groups[-1][0]) <= mp.mpf(10) ** -40 * abs(r):
                groups[-1][1] += 1
            else:
                groups.append([r, 1])
        result = []
        for root, multiplicity in groups:
            derivative = c
            for _ in range(multiplicity):
                derivative = [
                    derivative[i] * (len(derivative) - 1 - i) for i in range(len(derivative) - 1)
                ]
            size = sum(abs(ci) * abs(root) ** (4 - i) for i, ci in enumerate(c))
            height = (
                abs(_horner(derivative, root))
                / mp.factorial(multiplicity)
                * abs(root) ** multiplicity
            )
            kappa = size / height
            bound = 8 * (kappa * U) ** (mp.mpf(1) / multiplicity) * abs(root)
            result.append((root, float(bound)))
        return result


def _solve(solver, coefficients):
    array = np.array([coefficients])
    with np.errstate(all="ignore"):
        if solver == "sturm":
            cauchy = 1.0 + max(abs(x) for x in coefficients[1:])
            found = solve_polynomial_sturm(array, np.array([-cauchy]), np.array([cauchy]))[0]
        else:
            steps = 2 if solver == "closed_form_newton" else 0
            found = solve_quartic(*array[:, 1:].T, newton_steps=steps)[0]
    return found[np.isfinite(found)]


SOLVERS = ["closed_form", "sturm"]
PARAMS = [
    pytest.param(
        case,
        solver,
        id=f"case{case}-{solver}",
        marks=[pytest.mark.xfail(strict=True, reason=LOST[(case, solver)])]
        if (case, solver) in LOST
        else [],
    )
    for case in range(1, 25)
    for solver in SOLVERS
]


@pytest.mark.parametrize("case, solver", PARAMS)
def test_published_quartic_case(case, solver):
    # "closed_form" here is solve_quartic with its Newton polish (the Torus default uses it).
    coefficients = _coefficients(case)
    reference = _reference(coefficients)
    found = _solve("closed_form_newton" if solver == "closed_form" else solver, coefficients)
    with mp.workdps(80):
        for root, bound in reference:
            assert any(abs(mp.mpf(float(x)) - root) <= bound for x in found), (
                f"root {mp.nstr(root, 17)} not found within {bound:.2g}: {found}"
            )
        for x in found:
            assert any(abs(mp.mpf(float(x)) - root) <= bound for root, bound in reference), (
                f"spurious root {x!r}"
            )
