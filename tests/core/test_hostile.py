"""The core's hostile-input suite (harness/hostile_cases.py): every case meets the contract.

Bad inputs must raise a ValueError naming the argument; legal extremes must give a correct
answer or an honest miss with no warning escaping. Each case is its own test, so a failure
names the case and its outcome.
"""

import pytest

from harness.hostile_cases import (
    BAD_CONTRACT,
    EXTREME_CONTRACT,
    bad_cases,
    extreme_cases,
    run_bad,
    run_extreme,
)

BAD = bad_cases()
EXTREMES = extreme_cases()


def test_the_catalogue_is_large_and_covers_every_family():
    assert len(BAD) >= 300 and len(EXTREMES) >= 250
    labels = " ".join(case.label for case in BAD + EXTREMES)
    for name in (
        "Sphere",
        "Plane",
        "Cylinder",
        "Cone",
        "Torus",
        "Quadric",
        "Ellipsoid",
        "ParametricSphere",
        "ParametricTorus",
        "BezierPatch",
        "Revolution",
        "Mobius",
        "KleinBottle",
        "SimpleDeform",
        "DeformedSurface",
        "Twisted sphere",
        "Affine",
        "Instance",
        "Scene",
        "Rays",
        "intersect",
    ):
        assert name in labels, name


@pytest.mark.parametrize("case", BAD, ids=[case.label for case in BAD])
def test_bad_input_is_a_value_error_naming_the_argument(case):
    assert run_bad(case) in BAD_CONTRACT


@pytest.mark.parametrize("case", EXTREMES, ids=[case.label for case in EXTREMES])
def test_legal_extreme_is_a_correct_answer_or_an_honest_miss(case):
    assert run_extreme(case) in EXTREME_CONTRACT


def test_the_classification_can_fail():
    """The classifier is not a rubber stamp: a wrong answer and an unnamed error are caught."""
    import numpy as np

    from core import Sphere
    from harness.hostile_cases import BadCase, ExtremeCase, _ray

    def unnamed():
        raise ValueError("something was wrong")

    assert run_bad(BadCase("unnamed", unnamed, "radius")) == "unnamed"
    assert run_bad(BadCase("accepted", lambda: Sphere(1.0), "radius")) == "accepted"
    wrong = ExtremeCase(
        "sphere of radius 1 against a reference of radius 2",
        lambda: Sphere(1.0),
        lambda: _ray((-3.0, 0.0, 0.0), (1.0, 0.0, 0.0)),
        lambda: (True, np.array([-2.0, 0.0, 0.0]), np.array([-1.0, 0.0, 0.0]), 0.0),
    )
    assert run_extreme(wrong).startswith("point off")
    miss = ExtremeCase(
        "a miss where the reference hits",
        lambda: Sphere(1.0),
        lambda: _ray((-3.0, 5.0, 0.0), (1.0, 0.0, 0.0)),
        lambda: (True, np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.0),
    )
    assert run_extreme(miss) == "false miss"
