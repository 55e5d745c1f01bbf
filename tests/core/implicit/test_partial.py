"""Partial shapes (sweep angle, z-limits) and the disc against exact mpmath roots."""

import mpmath
import numpy as np
import pytest

from core import Cone, Cylinder, Disc, Partial, Rays, Sphere, Torus
from harness.reference import DIGITS, _candidates, _mpf_vector

mp = mpmath.mp


def _exact_partial(partial, origins, directions):
    """Nearest exact root of the whole primitive whose exact point is kept by the cut."""
    out = np.full(origins.shape[0], np.inf)
    with mp.workdps(DIGITS):
        for i in range(origins.shape[0]):
            best = None
            for t, _, p in _candidates(
                partial.surface, _mpf_vector(origins[i]), _mpf_vector(directions[i])
            ):
                phi = mp.atan2(p[1], p[0])
                phi = phi + 2 * mp.pi if phi < 0 else phi
                if (
                    t >= 0
                    and partial.z_min <= p[2] <= partial.z_max
                    and phi <= partial.phi_max
                    and (best is None or t < best)
                ):
                    best = t
            if best is not None:
                out[i] = float(best)
    return out


def _rays(rng, count=250, reach=1.2):
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    target = rng.uniform(-reach, reach, size=(count, 3))
    return Rays(target - 5.0 * direction, direction)


@pytest.mark.parametrize(
    "partial",
    [
        Partial(Sphere(1.0), 1.5 * np.pi, (-0.6, 0.8)),
        Partial(Cylinder(0.8, 2.0), 0.75 * np.pi),
        Partial(Cone(1.0, 0.2, 1.5), np.pi, (-0.5, 0.7)),
        Partial(Torus(1.0, 0.3), 1.2 * np.pi),
    ],
    ids=["sphere", "cylinder", "cone", "torus"],
)
def test_partial_hits_match_mpmath(partial, rng):
    rays = _rays(rng)
    hits = partial.intersect(rays)
    exact = _exact_partial(partial, rays.origins, rays.directions)
    assert np.array_equal(hits.hit, np.isfinite(exact))
    rows = hits.hit
    assert 40 < rows.sum() < len(rays)
    assert np.all(np.abs(hits.t[rows] - exact[rows]) <= hits.error[rows])
    # The whole primitive is hit at least as often, nearer or at the same t.
    whole = partial.surface.intersect(rays)
    assert np.all(whole.hit[rows]) and np.all(whole.t[rows] <= hits.t[rows])
    # Where the cut takes the near root away, the ray goes on to a farther one; on the convex
    # primitives that is the exit, seen from inside (the torus may enter again).
    behind = rows & (whole.t < hits.t)
    assert behind.any()
    if not isinstance(partial.surface, Torus):
        facing = np.einsum("ij,ij->i", hits.normal[behind], rays.directions[behind])
        assert np.all(facing > 0.0)
    assert not partial.closed


def test_partial_bounds_and_bad_options():
    lo, hi = Partial(Sphere(2.0), z_range=(-1.0, 0.5)).bounds()
    assert lo[2] == -1.0 and hi[2] == 0.5
    with pytest.raises(ValueError, match="phi_max"):
        Partial(Sphere(1.0), 0.0)
    with pytest.raises(ValueError, match="phi_max"):
        Partial(Sphere(1.0), 7.0)
    with pytest.raises(ValueError, match="z_range"):
        Partial(Sphere(1.0), z_range=(1.0, -1.0))
    with pytest.raises(ValueError, match="surface must be a whole implicit primitive"):
        Partial(Partial(Sphere(1.0)))


def test_annulus_rims_belong_to_it_and_uv_runs_outer_to_inner():
    disc = Disc(1.0, 0.5)
    rays = Rays(
        np.array(
            [
                [0.0, 0.0, 3.0],
                [0.5, 0.0, 3.0],
                [1.0, 0.0, 3.0],
                [0.75, 0.0, -3.0],
                [1.0 + 1e-12, 0.0, 3.0],
            ]
        ),
        np.array([[0.0, 0.0, -1.0]] * 3 + [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]),
    )
    hits = disc.intersect(rays)
    assert hits.hit.tolist() == [False, True, True, True, False]
    assert hits.uv[1].tolist() == pytest.approx([0.0, 1.0])
    assert hits.uv[2].tolist() == pytest.approx([0.0, 0.0])
    assert np.allclose(hits.normal[3], [0.0, 0.0, 1.0])
    assert not disc.closed
    with pytest.raises(ValueError, match="inner_radius must be below radius"):
        Disc(1.0, 1.0)
    with pytest.raises(ValueError, match="radius"):
        Disc(-1.0)
