"""Instances under transforms and scenes of several instances."""

import numpy as np
import pytest

from core import Cylinder, Instance, Rays, Scene, Sphere, Torus

from tests.core.reference import exact_nearest
from tests.core.support import rays_toward


def _transform(rng, scale, mirror=False):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    matrix = np.eye(4)
    matrix[:3, :3] = q @ np.diag(scale)
    if mirror:
        matrix[:3, 0] *= -1
    matrix[:3, 3] = rng.normal(size=3) * 10
    return matrix


@pytest.mark.parametrize("scale, mirror", [((1, 1, 1), False), ((3, 1, 0.5), False),
                                           ((2, 0.5, 1), True), ((1e-3, 2e-3, 1e-3), False),
                                           ((1e3, 1e3, 5e2), False)])
def test_instance_hits_equal_local_hits_of_mapped_rays(rng, scale, mirror):
    torus = Torus(1.0, 0.3)
    matrix = _transform(rng, scale, mirror)
    instance = Instance(torus, matrix, "t")
    local_o, local_d = rays_toward(rng, 120, [-1.3, -1.3, -0.3], [1.3, 1.3, 0.3], 5.0)
    world_o = local_o @ matrix[:3, :3].T + matrix[:3, 3]
    world_d = local_d @ matrix[:3, :3].T
    hits = instance.intersect(Rays(world_o, world_d))
    t_ref, _, _ = exact_nearest(torus, local_o, local_d)
    both = hits.hit & np.isfinite(t_ref)
    assert both.sum() > 30 and np.mean(hits.hit == np.isfinite(t_ref)) > 0.97
    assert np.allclose(hits.t[both], t_ref[both], rtol=1e-10, atol=0)
    # World normals are the covector map of the local normals: orthogonal to mapped tangents,
    # outward (the ray enters against the normal), unit.
    local_normal = torus.intersect(Rays(local_o, local_d)).normal[both]
    tangent = np.cross(local_normal, rng.normal(size=local_normal.shape))
    world_tangent = tangent @ matrix[:3, :3].T
    cosine = np.einsum("ij,ij->i", hits.normal[both], world_tangent)
    assert np.abs(cosine).max() < 1e-9 * np.linalg.norm(world_tangent, axis=1).max()
    assert np.all(np.einsum("ij,ij->i", hits.normal[both], world_d[both]) < 0)
    assert np.allclose(np.linalg.norm(hits.normal[both], axis=1), 1.0)


def test_instance_error_bound_holds_far_from_the_origin(rng):
    sphere = Sphere(0.5)
    matrix = np.diag([2.0, 1.0, 0.5, 1.0])
    matrix[:3, 3] = [1e4, -2e4, 3e3]
    instance = Instance(sphere, matrix)
    local_o, local_d = rays_toward(rng, 100, -0.45, 0.45, 3.0)
    world_o = local_o @ matrix[:3, :3].T + matrix[:3, 3]
    world_d = local_d @ matrix[:3, :3].T
    hits = instance.intersect(Rays(world_o, world_d))
    t_ref, p_ref, _ = exact_nearest(sphere, local_o, local_d)
    exact_world = p_ref @ matrix[:3, :3].T + matrix[:3, 3]
    assert np.array_equal(hits.hit, np.isfinite(t_ref)) and hits.hit.sum() > 50
    distance = np.linalg.norm(hits.point - exact_world, axis=1)[hits.hit]
    assert np.all(distance <= hits.error[hits.hit])


def test_scene_returns_nearest_instance_and_its_index():
    near_matrix = np.eye(4)
    near_matrix[:3, 3] = [0.0, 0.0, 5.0]
    far_matrix = np.eye(4)
    far_matrix[:3, 3] = [0.0, 0.0, 10.0]
    scene = Scene([Instance(Sphere(1.0), far_matrix, "far"),
                   Instance(Cylinder(1.0, 1.0), near_matrix, "near")])
    rays = Rays([[0, 0, 0], [0, 0, 0], [5, 5, 0]], [[0, 0, 1], [0, 0.01, 1], [0, 0, 1]])
    hits = scene.intersect(rays)
    assert hits.instance.tolist() == [1, 1, -1]
    assert hits.t[0] == 4.5 and hits.part[0] == 1
    assert scene.occluded(rays).tolist() == [True, True, False]


def test_scene_refuses_non_instances():
    with pytest.raises(ValueError, match=r"instances\[0\] must be an Instance"):
        Scene([Sphere(1.0)])


def test_transformed_shortcut_and_bounds():
    matrix = np.diag([2.0, 3.0, 4.0, 1.0])
    placed = Sphere(1.0).transformed(matrix)
    lo, hi = placed.bounds()
    assert np.allclose(lo, [-2, -3, -4]) and np.allclose(hi, [2, 3, 4])
    with pytest.raises(ValueError, match="singular"):
        Sphere(1.0).transformed(np.diag([1.0, 0.0, 1.0, 1.0]))
