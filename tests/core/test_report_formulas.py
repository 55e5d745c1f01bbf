"""The formulas report's pieces at tiny sizes (scripts/report_formulas.py), no Blender.

Each test runs one piece of the report and checks a property the report relies on: coverage
counting on synthetic masks, the POV-Ray function text against our own evaluation, accuracy rows
whose errors lie below their bounds, the mpmath root check (which must also fail where there is
no root), tessellation rows within tolerance, and the payload count. The POV-Ray tests skip,
with the reason, where ``povray`` is not installed.
"""

import shutil

import numpy as np
import pytest

from tests.core.support import script_module


@pytest.fixture(scope="module")
def report():
    return script_module("report_formulas")


POVRAY = shutil.which("povray")
needs_povray = pytest.mark.skipif(
    POVRAY is None,
    reason="povray is not installed (apt-get install povray): the POV-Ray comparison is skipped",
)


def test_coverage_counts_on_a_synthetic_image(report):
    ours = np.zeros((4, 5), bool)
    pov = np.zeros((4, 5), bool)
    ours[0, :3] = True  # 3 pixels both
    pov[0, :3] = True
    ours[1, :2] = True  # 2 ours only
    pov[2, 4] = True  # 1 POV-Ray only
    edges = np.zeros((4, 5), bool)
    edges[1, 0] = True  # one of the differing pixels is on a silhouette
    counts = report.coverage_counts(ours, pov, edges)
    assert counts == dict(
        pixels=20,
        both=3,
        ours_only=2,
        pov_only=1,
        neither=14,
        agreement=17 / 20,
        mismatch_off_silhouette=2,
    )
    with pytest.raises(ValueError, match="same shape"):
        report.coverage_counts(ours, pov[:3])


def test_coverage_picture_colours_lost_pixels_blue(report):
    ours = np.array([[True, True, False]])
    theirs = np.array([[True, False, True]])
    picture = report.coverage_picture([(theirs, ours), (ours, None)], gap=1)
    assert picture.shape == (1, 7, 4)
    np.testing.assert_allclose(picture[0, 0, :3], report.BOTH_GREY)
    np.testing.assert_allclose(picture[0, 1, :3], report.OURS_ONLY)  # lost by "theirs"
    np.testing.assert_allclose(picture[0, 2, :3], report.POV_ONLY)
    np.testing.assert_allclose(picture[0, 4, :3], report.BOTH_GREY)  # ours alone: grey


def test_pov_function_is_the_same_function_with_y_and_z_swapped(report):
    from core.formula import parse

    formula = parse(
        "x^2 - 3*y*z^3 + sin(k*x)*cos(y) - exp(-z)/2 + atan2(y, x)", parameters={"k": 1.7}
    )
    text = report.pov_function(formula)
    # The POV-Ray text of these operators is also our language: read it back and compare.
    again = parse(text)
    rng = np.random.default_rng(0)
    x, y, z = rng.uniform(-2.0, 2.0, size=(3, 50))
    np.testing.assert_allclose(again(x, z, y), formula(x, y, z), rtol=1e-14, atol=1e-14)
    assert "ln(" in report.pov_function(parse("log(x) + log10(y)"))
    with pytest.raises(ValueError, match="mod"):
        report.pov_function(parse("mod(x, 2)"))


def test_largest_gradient_of_a_sphere_is_at_the_corners(report):
    from core import ImplicitFormula

    surface = ImplicitFormula("x^2 + y^2 + z^2 - 0.81", ((-1, -1, -1), (1, 1, 1)))
    assert report.largest_gradient(surface, samples=5) == pytest.approx(2.0 * np.sqrt(3.0))


def test_accuracy_rows_errors_lie_below_their_bounds(report):
    cases = report.twin_cases()
    rows = report.accuracy_rows(40, cases=[cases[0], cases[1], cases[2]])
    assert [row["kind"] for row in rows] == ["IMPLICIT", "PARAMETRIC", "IMPLICIT"]
    for row in rows:
        for side in ("formula", "builtin"):
            errors = row[side]
            assert errors["hits"] > 5
            assert errors["bound_holds"] and errors["bound_misses"] == 0
            assert errors["disagree"] == 0
            assert errors["max_distance"] < 1e-12
            assert errors["max_angle_deg"] < 1e-9
        assert row["against_builtin"]["disagree"] == 0


def test_verify_root_proves_a_root_and_refuses_a_point_without_one(report):
    from core import ImplicitFormula, Rays

    surface = ImplicitFormula("x^2 + y^2 + z^2 - 0.81", ((-1, -1, -1), (1, 1, 1)))
    origin, direction = np.array([0.1, -3.0, 0.2]), np.array([0.0, 1.0, 0.0])
    hits = surface.intersect(Rays(origin[None], direction[None]))
    assert hits.hit[0]
    assert report.verify_root(surface, origin, direction, hits.t[0])
    assert not report.verify_root(surface, origin, direction, hits.t[0] + 0.05)
    # A root outside the box is no root of the surface.
    wide = ImplicitFormula("x^2 + y^2 + z^2 - 0.81", ((-1, -0.5, -1), (1, 1, 1)))
    assert not report.verify_root(wide, origin, direction, hits.t[0])


def test_tessellation_rows_are_within_tolerance(report):
    rows = report.tessellation_rows(fractions=(3e-2,), names={"GYROID", "GENUS2", "ENNEPER"})
    assert [row["name"] for row in rows] == ["GYROID", "GENUS2", "ENNEPER"]
    for row in rows:
        if row["faces"] is None:
            # Only an implicit preset may be unmeasured, and only for want of a tessellator.
            assert row["kind"] == "IMPLICIT" and "octree" in row["reason"]
        elif row["faces"] == 0:
            # Every preset has a surface in its box: an empty mesh lost it and is never
            # "within tolerance", whatever deviation it reports.
            assert row["empty"] and not row["within"]
        else:
            assert row["faces"] > 10
            assert 0.0 < row["max_deviation"] <= row["tolerance"] and row["within"]
    assert rows[-1]["faces"] > 10  # the parametric one is always measured


def test_preset_picture_falls_back_to_the_tessellation_over_budget(report, tmp_path):
    from core.formula import PRESETS
    from core.render.images import read_png

    rendered = report.preset_picture(PRESETS["GENUS2"], str(tmp_path), 60.0, ((24, 18),))
    assert rendered["method"] == "core render" and rendered["pixels_hit"] > 0
    assert read_png(tmp_path / rendered["picture"]).shape == (18, 24, 4)
    drawn = report.preset_picture(PRESETS["ENNEPER"], str(tmp_path), 0.0, ((24, 18),))
    assert drawn["method"].startswith("tessellation")
    assert (tmp_path / drawn["picture"]).stat().st_size > 100


def test_payload_count_is_the_security_tests_list(report):
    from harness.formula_payloads import payloads

    counts = report.payload_counts()
    assert counts["payloads"] == len(payloads("/tmp/x")) >= 30
    assert counts["refused"] == counts["payloads"]


def test_accuracy_part_writes_markdown_and_json(report, tmp_path):
    assert (
        report.main(["--quick", "--rays", "30", "--parts", "accuracy", "--out", str(tmp_path)]) == 0
    )
    text = (tmp_path / "formulas.md").read_text()
    assert "| sphere r=0.9 | ImplicitFormula |" in text
    assert "Not measured: not requested in this run" in text
    assert "hostile formulas refused" in text
    assert "--out" not in text.splitlines()[2]
    # --from-json rewrites the same Markdown from the JSON alone, measuring nothing.
    (tmp_path / "formulas.md").unlink()
    assert report.main(["--from-json", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "formulas.md").read_text() == text


@needs_povray
def test_povray_finds_the_same_sphere_at_the_same_accuracy(report, tmp_path):
    name, surface = report.speed_surfaces()[0]
    row, passes = report.speed_case(name, surface, 40, 30, 1, POVRAY, str(tmp_path))
    coverage = row["coverage"]
    assert coverage["both"] > 50
    assert coverage["mismatch_off_silhouette"] == 0
    assert row["relative_tolerance"] == pytest.approx(1e-3 / np.sqrt(12.0))
    assert row["povray_trace"] > 0.0 and row["ours_seconds"] > 0.0
    # At our default accuracy the coverage is POV-Ray's off silhouettes too.
    assert row["default_coverage"]["mismatch_off_silhouette"] == 0
    assert row["ours_only_sampled"] == sum(row["ours_only_statuses"].values())


@needs_povray
def test_povray_default_max_gradient_loses_gyroid_pieces_we_find(report, tmp_path):
    lost = report.lost_pieces(48, 36, POVRAY, str(tmp_path), 4, str(tmp_path))
    assert lost["lost_by_default"] > 20
    assert lost["povray"]["default"]["coverage"]["pov_only"] == 0
    assert lost["povray"]["enough"]["coverage"]["mismatch_off_silhouette"] == 0
    assert lost["sampled"] == 4 and lost["verified"] == lost["sampled_hit_again"] == 4
    assert lost["povray"]["default"]["warning_gradient"][1] == "holes"
    assert (tmp_path / "lost_pieces.png").stat().st_size > 100
