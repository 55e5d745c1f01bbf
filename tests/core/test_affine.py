"""Affine maps: normals by the inverse transpose, inverses computed once, singular refused."""

import numpy as np
import pytest

from core import Affine


def _random_affine(rng, mirror=False):
    matrix = np.eye(4)
    matrix[:3, :3] = rng.normal(size=(3, 3)) @ np.diag(rng.uniform(0.1, 10, 3))
    if mirror != (np.linalg.det(matrix[:3, :3]) < 0):
        matrix[:3, 0] *= -1
    matrix[:3, 3] = rng.normal(size=3) * 100
    return Affine(matrix)


@pytest.mark.parametrize("mirror", [False, True])
def test_normals_stay_orthogonal_to_mapped_tangents_and_keep_their_side(rng, mirror):
    affine = _random_affine(rng, mirror)
    assert (affine.determinant < 0) == mirror
    normals = rng.normal(size=(100, 3))
    tangents = np.cross(normals, rng.normal(size=(100, 3)))
    outward = normals + 0.0
    mapped_normals = affine.apply_normals(normals)
    mapped_tangents = affine.apply_vectors(tangents)
    assert (
        np.abs(np.einsum("ij,ij->i", mapped_normals, mapped_tangents)).max()
        < 1e-10 * np.linalg.norm(mapped_tangents, axis=1).max()
    )
    # A vector on the outward side stays on it.
    probe = outward * 0.5 + tangents * 0.1
    assert np.all(np.einsum("ij,ij->i", mapped_normals, affine.apply_vectors(probe)) > 0)
    # The naive map of normals by the matrix itself is wrong under this non-uniform map.
    naive = affine.apply_vectors(normals)
    assert np.abs(np.einsum("ij,ij->i", naive, mapped_tangents)).max() > 1e-3


def test_inverse_and_composition(rng):
    a, b = _random_affine(rng), _random_affine(rng)
    points = rng.normal(size=(10, 3))
    assert np.allclose(a.inverse().apply_points(a.apply_points(points)), points, atol=1e-9)
    assert np.allclose((a @ b).apply_points(points), a.apply_points(b.apply_points(points)))


@pytest.mark.parametrize(
    "matrix, message",
    [
        (np.diag([1.0, 0.0, 1.0, 1.0]), "singular"),
        (np.diag([1.0, 1e-17, 1.0, 1.0]), "singular"),
        (np.eye(3), r"shape \(4, 4\)"),
        (np.full((4, 4), np.nan), "NaN"),
        (np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1.0]]), "last row"),
    ],
)
def test_bad_matrices_are_refused(matrix, message):
    with pytest.raises(ValueError, match=message):
        Affine(matrix)


def test_extreme_but_regular_scales_are_accepted():
    affine = Affine(np.diag([1e-6, 1e6, 1.0, 1.0]))
    assert np.allclose(affine.apply_normals(np.array([[1.0, 1.0, 0.0]])), [[1.0, 1e-12, 0.0]])
