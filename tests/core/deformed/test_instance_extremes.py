"""Affine deformations at the extremes, against mpmath: 1e-6 and 1e6 scales, shear, mirror, far
from the origin.

tests/core/test_scene.py covers rotation × non-uniform scale (1e-3…1e3), a mirror and a sphere
1e4 from the origin; tests/core/stability covers secondary rays under shear-free random
placements. Here the matrix is a product rotation · shear · scale (· mirror) placed 1e5 sizes
away, at scales 1e-6 and 1e6, for the quartic torus and the capped cylinder and cone. The
reference is ``exact_nearest`` (mpmath) in the local frame: t is unchanged by an affine map.
"""

import numpy as np
import pytest

from core import Cone, Cylinder, Instance, Rays, Torus
from harness.reference import exact_nearest
from tests.core.support import rays_toward

SURFACES = {
    "torus": (Torus(1.0, 0.3), [-1.3, -1.3, -0.3], [1.3, 1.3, 0.3]),
    "cylinder": (Cylinder(0.6, 1.5), [-0.6, -0.6, -0.75], [0.6, 0.6, 0.75]),
    "cone": (Cone(0.8, 0.2, 1.2), [-0.8, -0.8, -0.6], [0.8, 0.8, 0.6]),
}


def _matrix(rng, scale, mirror):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    shear = np.eye(3)
    shear[0, 1], shear[0, 2], shear[1, 2] = rng.uniform(-1.5, 1.5, 3)  # strong shear
    linear = scale * (q @ shear @ np.diag(rng.uniform(0.5, 2.0, 3)))
    if mirror:
        linear[:, 0] *= -1.0
    matrix = np.eye(4)
    matrix[:3, :3] = linear
    matrix[:3, 3] = scale * 1e5 * rng.uniform(-1.0, 1.0, 3)  # far from the origin
    return matrix


@pytest.mark.parametrize("name", sorted(SURFACES))
@pytest.mark.parametrize("scale", [1e-6, 1e6])
@pytest.mark.parametrize("mirror", [False, True])
def test_sheared_mirrored_far_instances_match_mpmath(rng, name, scale, mirror):
    surface, box_lo, box_hi = SURFACES[name]
    matrix = _matrix(rng, scale, mirror)
    assert (np.linalg.det(matrix[:3, :3]) < 0) == mirror
    instance = Instance(surface, matrix, name)
    local_o, local_d = rays_toward(rng, 80, box_lo, box_hi, 5.0)
    world_o = local_o @ matrix[:3, :3].T + matrix[:3, 3]
    world_d = local_d @ matrix[:3, :3].T
    hits = instance.intersect(Rays(world_o, world_d))
    t_ref, p_ref, _ = exact_nearest(surface, local_o, local_d)
    agree = hits.hit == np.isfinite(t_ref)
    assert agree.mean() > 0.95 and hits.hit.sum() > 30
    both = hits.hit & np.isfinite(t_ref)
    # t is the local ray parameter; the world origin's rounding (1e5 sizes away, relative
    # 1e-16) moves it by about 1e-11 of the size.
    assert np.allclose(hits.t[both], t_ref[both], rtol=1e-9, atol=0)
    exact_world = p_ref @ matrix[:3, :3].T + matrix[:3, 3]
    distance = np.linalg.norm(hits.point - exact_world, axis=1)
    assert np.all(distance[both] <= hits.error[both])
    # ... and the bound is tight: measured 9.9e-10 of the size (about 1e-14 of the coordinates).
    assert np.all(hits.error[both] < 2e-9 * scale)
    # Normals: the covector map (orthogonal to mapped tangents), unit, outward also when
    # mirrored (rays from outside enter against the normal).
    local_n = surface.intersect(Rays(local_o, local_d)).normal[both]
    tangent = np.cross(local_n, rng.normal(size=local_n.shape)) @ matrix[:3, :3].T
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    assert np.abs(np.einsum("ij,ij->i", hits.normal[both], tangent)).max() < 1e-8
    assert np.allclose(np.linalg.norm(hits.normal[both], axis=1), 1.0)
    assert np.all(np.einsum("ij,ij->i", hits.normal[both], world_d[both]) < 0)
