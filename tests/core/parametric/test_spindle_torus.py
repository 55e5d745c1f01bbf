"""Spindle and horn tori as P(u, v): the outer apple only, against the implicit torus."""

import numpy as np
import pytest

from core import ParametricTorus, Rays, Torus
from core.tessellation import tessellate
from harness.reference import exact_nearest


@pytest.mark.parametrize(
    "major, minor", [(1.0, 1.0), (0.6, 1.0), (0.2, 1.0)], ids=["horn", "spindle", "thin spindle"]
)
def test_apple_hits_match_the_exact_torus(major, minor, rng):
    surface = ParametricTorus(major, minor)
    v_max = np.arccos(-major / minor)
    assert surface.domain[1] == pytest.approx((-v_max, v_max))
    assert surface.periodic == (True, False)
    direction = rng.normal(size=(300, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    origins = rng.uniform(-0.8, 0.8, size=(300, 3)) * (major + minor) - 5.0 * direction
    rays = Rays(origins, direction)
    hits = surface.intersect(rays)
    # From outside, the nearest root of the quartic is always on the apple.
    t_exact, _, _ = exact_nearest(Torus(major, minor), origins, direction)
    assert np.array_equal(hits.hit, np.isfinite(t_exact)) and hits.hit.sum() > 150
    rows = hits.hit
    assert np.all(np.abs(hits.t[rows] - t_exact[rows]) <= hits.error[rows])
    # Outward normals, as the implicit torus's gradient.
    implicit = Torus(major, minor).intersect(rays)
    assert np.all(np.einsum("ij,ij->i", hits.normal[rows], implicit.normal[rows]) > 0.999)


def test_spindle_mesh_has_no_lemon_and_stays_within_tolerance():
    surface = ParametricTorus(0.6, 1.0)
    mesh = tessellate(surface, 1e-3)
    assert mesh.max_deviation <= 1e-3
    # Every vertex is on the apple: distance r from the core circle and ρ ≥ 0 side.
    rho = np.hypot(mesh.vertices[:, 0], mesh.vertices[:, 1])
    tube = np.hypot(rho - 0.6, mesh.vertices[:, 2])
    assert np.allclose(tube, 1.0, atol=1e-9)
    # No vertex lies inside the lemon (points nearer than r to the circle's far side).
    far_side = np.hypot(rho + 0.6, mesh.vertices[:, 2])
    assert np.all(far_side >= 1.0 - 1e-9)
