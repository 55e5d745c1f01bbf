"""Caps of the parametric cylinder and cone: the same hits, parts and normals as the implicit."""

import numpy as np
import pytest

from core import Cone, Cylinder, ParametricCone, ParametricCylinder, Rays
from core.tessellation import tessellate


def _rays(rng, count=300):
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return Rays(rng.uniform(-0.8, 0.8, size=(count, 3)) - 5.0 * direction, direction)


@pytest.mark.parametrize(
    "parametric, implicit",
    [
        (ParametricCylinder(0.7, 1.6, caps=True), Cylinder(0.7, 1.6)),
        (ParametricCone(0.8, 0.3, 1.5, caps=True), Cone(0.8, 0.3, 1.5)),
        (ParametricCone(0.0, 0.6, 1.2, caps=True), Cone(0.0, 0.6, 1.2)),
    ],
    ids=["cylinder", "frustum", "cone apex down"],
)
def test_capped_sides_hit_like_the_implicit_solids(parametric, implicit, rng):
    rays = _rays(rng)
    ours, exact = parametric.intersect(rays), implicit.intersect(rays)
    assert np.array_equal(ours.hit, exact.hit)
    rows = ours.hit
    assert np.all(np.abs(ours.t[rows] - exact.t[rows]) <= ours.error[rows] + exact.error[rows])
    on_caps = rows & (exact.part > 0)
    assert on_caps.sum() >= 15
    # Part names by index agree (a missing zero-radius cap shifts nothing the other way).
    names = np.array(parametric.parts)[ours.part[rows]]
    assert list(names) == list(np.array(implicit.parts)[exact.part[rows]])
    assert np.allclose(ours.normal[rows], exact.normal[rows], atol=1e-9)


def test_a_zero_radius_end_has_no_cap():
    assert ParametricCone(0.8, 0.0, 1.5, caps=True).parts == ("side", "bottom cap")
    assert ParametricCylinder(1.0, 2.0).parts == ("side",)


def test_capped_mesh_has_outward_flat_caps():
    mesh = tessellate(ParametricCylinder(0.5, 1.0, caps=True), 1e-3)
    assert set(np.unique(mesh.face_parts)) == {0, 1, 2}
    assert mesh.max_deviation <= 1e-3
    corner_part = np.repeat(mesh.face_parts, mesh.face_sizes)
    for part, sign in ((1, -1.0), (2, 1.0)):
        normals = mesh.corner_normals[corner_part == part]
        assert np.allclose(normals, [0.0, 0.0, sign], atol=1e-12)
        z = mesh.vertices[mesh.corner_verts[corner_part == part], 2]
        assert np.allclose(z, sign * 0.5)
