"""addon/definition.py: property values ⇄ core surfaces, tolerance and size rules."""

from types import SimpleNamespace

import numpy as np
import pytest


@pytest.fixture
def definition(addon_module):
    return addon_module.addon.definition


@pytest.fixture
def core(addon_module):
    return addon_module.core


def test_six_families_in_menu_order(definition):
    assert list(definition.FAMILIES) == ["SPHERE", "PLANE", "CYLINDER", "CONE", "TORUS",
                                         "QUADRIC"]


def test_quadric_kinds_are_the_cores(definition, core):
    assert [item[0] for item in definition.QUADRIC_KINDS] == list(core.QUADRIC_KINDS)


def test_family_values_reads_only_the_family_parameters(definition):
    source = SimpleNamespace(**definition.DEFAULTS, tolerance=1e-3)
    assert definition.family_values("CONE", source) == dict(radius1=1.0, radius2=0.0, depth=2.0,
                                                            caps=True)
    quadric = definition.family_values("QUADRIC", source)
    assert quadric == dict(quadric_kind="ELLIPSOID", semi_axes=(1.0, 1.0, 1.0),
                           clip_box=(2.0, 2.0, 2.0))


@pytest.mark.parametrize("family, values, expected", [
    ("SPHERE", dict(radius=2.0), "Sphere(radius=2.0)"),
    ("PLANE", dict(size=3.0), "Plane(size=3.0)"),
    ("CYLINDER", dict(radius=1.0, depth=2.0, caps=False), "Cylinder(radius=1.0, depth=2.0, caps=False)"),
    ("CONE", dict(radius1=1.0, radius2=0.5, depth=2.0, caps=True),
     "Cone(radius1=1.0, radius2=0.5, depth=2.0, caps=True)"),
    ("TORUS", dict(major_radius=1.0, minor_radius=0.25), "Torus(major_radius=1.0, minor_radius=0.25)"),
])
def test_surface_from_values_builds_the_core_primitive(definition, family, values, expected):
    assert repr(definition.surface_from_values(family, values)) == expected


def test_quadric_from_values(definition, core):
    surface = definition.surface_from_values(
        "QUADRIC", dict(quadric_kind="HYPERBOLOID_ONE_SHEET", semi_axes=(1.0, 2.0, 3.0),
                        clip_box=(4.0, 4.0, 2.0)))
    assert isinstance(surface, core.Quadric) and surface.kind == "HYPERBOLOID_ONE_SHEET"
    np.testing.assert_array_equal(surface.semi_axes, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(surface.clip_box, [4.0, 4.0, 2.0])


def test_semi_axis_errors_name_semi_axes(definition):
    with pytest.raises(ValueError, match="^semi_axes: b must be"):
        definition.surface_from_values(
            "QUADRIC", dict(quadric_kind="ELLIPSOID", semi_axes=(1.0, 0.0, 1.0),
                            clip_box=(1.0, 1.0, 1.0)))


@pytest.mark.parametrize("family, values, named", [
    ("SPHERE", dict(radius=3.4e38), "radius must be at most"),
    ("QUADRIC", dict(quadric_kind="ELLIPSOID", semi_axes=(1.0, 1.0, 1.0),
                     clip_box=(1.0, 2e6, 1.0)), "clip_box must be at most"),
])
def test_lengths_beyond_float32_meshes_are_refused(definition, family, values, named):
    with pytest.raises(ValueError, match=named):
        definition.surface_from_values(family, values)


def test_unknown_family_is_refused(definition):
    with pytest.raises(ValueError, match="family must be one of SPHERE"):
        definition.surface_from_values("BLOB", {})


@pytest.mark.parametrize("tolerance", [0.0, -1e-3, 5e-6, 0.2, float("nan"), float("inf")])
def test_tolerance_outside_its_range_is_refused(definition, tolerance):
    with pytest.raises(ValueError, match="tolerance must be between 1e-05 and 0.1"):
        definition.check_tolerance(tolerance)


@pytest.mark.parametrize("family, values, size", [
    ("SPHERE", dict(radius=2.0), 2.0),
    ("PLANE", dict(size=3.0), 1.5),
    ("CYLINDER", dict(radius=0.5, depth=4.0, caps=True), 2.0),
    ("TORUS", dict(major_radius=1.0, minor_radius=0.25), 1.25),
])
def test_size_is_the_largest_half_extent(definition, family, values, size):
    assert definition.surface_size(definition.surface_from_values(family, values)) == size


def test_preview_uses_tolerance_times_size_and_stays_within_it(definition):
    built = definition.build_preview("TORUS", dict(major_radius=2.0, minor_radius=0.5), 2e-3)
    assert built.absolute_tolerance == pytest.approx(2e-3 * 2.5)
    assert 0.0 < built.mesh.max_deviation <= built.absolute_tolerance


def test_same_relative_tolerance_gives_the_same_mesh_at_any_scale(definition):
    small = definition.build_preview("SPHERE", dict(radius=0.01), 1e-3).mesh
    large = definition.build_preview("SPHERE", dict(radius=100.0), 1e-3).mesh
    assert small.face_count == large.face_count
    np.testing.assert_allclose(large.vertices, 1e4 * small.vertices, rtol=1e-12, atol=1e-12)
