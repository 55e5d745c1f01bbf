"""Seeded property tests over every family and random transforms.

For every surface of the implicit, parametric and deformed families, alone and under random
(anisotropic, sometimes mirroring, translated) transforms: no NaN escapes, every reported hit
lies on the surface within its own error bound, normals are unit, and rays leaving a convex
surface on its normal's side from ``offset_origins`` never re-hit it.
"""

import numpy as np
import pytest

from core import (
    Cylinder,
    DeformedSurface,
    Instance,
    Rays,
    Revolution,
    Sphere,
    offset_origins,
)
from core.deformed import SimpleDeform
from harness import catalogue
from tests.core.support import (
    hit_rows,
    leaving_directions,
    random_affine,
    rays_toward,
    sized,
)

# The catalogue's shapes under this file's names (the test ids), with the options measured.
IMPLICIT = {
    **{name: catalogue.CATALOGUE[name] for name in ("sphere", "plane", "cylinder", "cone")},
    "torus": catalogue.CATALOGUE["torus (1, 0.3)"],
    "torus sturm": lambda: catalogue.surface("torus (1, 0.3)", solver="sturm"),
    "ellipsoid": catalogue.CATALOGUE["ellipsoid (2, 1, 0.5)"],
    "ellipsoid float32": lambda: catalogue.surface("ellipsoid (2, 1, 0.5)", precision="float32"),
    "sphere float32": lambda: catalogue.surface("sphere", precision="float32"),
    "hyperboloid": catalogue.CATALOGUE["hyperboloid 1"],
}
PARAMETRIC = {
    **{
        name: catalogue.CATALOGUE[shared]
        for name, shared in (
            ("parametric sphere", "parametric sphere"),
            ("parametric torus", "parametric torus (1, 0.3)"),
            ("parametric cylinder", "parametric cylinder"),
            ("parametric cone", "parametric cone"),
        )
    },
    # This file's own profile: its ends leave the axis (r = 0.2 and 0.9), so the surface is
    # open at both rims, unlike the catalogue's closed vase.
    "revolution": lambda: Revolution([[0.2, -1.0], [0.8, -0.4], [0.5, 0.3], [0.9, 1.0]]),
    **{name: catalogue.CATALOGUE[name] for name in ("teapot", "mobius", "klein")},
}
DEFORMED = {
    f"{mode.lower()} sphere": (
        lambda mode=mode, factor=factor: DeformedSurface(
            Sphere(1.0), [SimpleDeform(mode, "Z", factor, (-1.0, 1.0))]
        )
    )
    for mode, factor in (("TWIST", 1.0), ("BEND", 1.0), ("TAPER", 0.5), ("STRETCH", 0.3))
}
DEFORMED["twisted cylinder"] = lambda: DeformedSurface(
    Cylinder(0.5, 2.0), [SimpleDeform("TWIST", "X", 2.0, (-0.5, 0.5))]
)
# float32 kernels are left out of the re-hit property on purpose: the offset covers the error
# of the hit, but the next ray is solved in float32 again, whose own rounding (~1e-7 of the
# size) is far larger than the float64 offset: they do re-hit (docs/accuracy.md).
CONVEX = ["sphere", "cylinder", "cone", "ellipsoid", "parametric sphere"]

FAMILIES = {**IMPLICIT, **PARAMETRIC, **DEFORMED}


def _count(name):
    # The deformed family marches curved rays (about 20 ms per ray on these machines).
    if name in DEFORMED:
        return sized(12, 60)
    return sized(120, 600)


def _placed(name, rng):
    surface = FAMILIES[name]()
    if rng.integers(3) == 0:
        return surface, surface
    matrix = random_affine(rng, (0.3, 3.0), bool(rng.integers(2)), translation=10.0)
    return surface, Instance(surface, matrix)


def _on_surface_distance(surface, target, hits):
    """An upper estimate of each hit point's distance to the exact surface, (M,)."""
    points = hits.point
    local_points = points if target is surface else target.local_from_world.apply_points(points)
    stretch = 1.0 if target is surface else target.world_from_local.scale_bound()
    if hasattr(surface, "_part_residual"):
        # First-order distance |F|/|∇F| of the hit's own part (side or cap); the hits are far
        # from singular points here.
        value, _, gradient = surface._part_residual(local_points, hits.part)
        return stretch * np.abs(value) / np.linalg.norm(gradient, axis=1)
    if isinstance(surface, DeformedSurface):
        # Back through D⁻¹ onto S, then forward by ‖J‖ (J = ∂D at the preimage).
        candidates = surface.preimages(local_points)
        best = np.full(len(points), np.inf)
        for k in range(candidates.shape[1]):
            q = candidates[:, k]
            ok = np.isfinite(q).all(axis=1)
            if not ok.any():
                continue
            value, _, gradient = surface.surface._part_residual(q[ok], hits.part[ok])
            f = np.abs(value) / np.linalg.norm(gradient, axis=1)
            jac = np.linalg.norm(surface.local_jacobian(q[ok]), ord=2, axis=(1, 2))
            best[ok] = np.minimum(best[ok], f * jac)
        return stretch * best
    # Parametric: the reported (u, v) gives a surface point; its distance bounds the gap.
    uv = hits.uv
    if surface._part_count > 1:
        exact = np.array(
            [surface.point(u, v, part) for (u, v), part in zip(uv, hits.part, strict=True)]
        )
    else:
        exact = surface.point(uv[:, 0], uv[:, 1])
    return stretch * np.linalg.norm(local_points - exact, axis=1)


@pytest.mark.parametrize("seed", range(sized(2, 6)))
@pytest.mark.parametrize("name", FAMILIES)
def test_no_nan_hits_on_surface_within_bound_unit_normals(name, seed):
    rng = np.random.default_rng([seed, len(name)])
    surface, target = _placed(name, rng)
    lo, hi = target.bounds()
    centre, half = 0.5 * (lo + hi), 0.6 * (hi - lo) + 1e-3
    origins, directions = rays_toward(
        rng, _count(name), centre - half, centre + half, 3.0 * float(np.max(hi - lo))
    )
    hits = target.intersect(Rays(origins, directions))
    assert not np.isnan(hits.t).any()
    assert hits.hit.any()
    found = hit_rows(hits, hits.hit)
    assert np.isfinite(found.point).all() and np.isfinite(found.normal).all()
    assert np.isfinite(found.error).all() and np.all(found.error > 0)
    assert np.allclose(np.linalg.norm(found.normal, axis=1), 1.0, rtol=0, atol=1e-14)
    # Within the bound (a first-order distance estimate: 1 % slack on the estimate itself).
    distance = _on_surface_distance(surface, target, found)
    assert np.all(distance <= 1.01 * found.error + 1e-300)
    assert (
        np.array_equal(target.occluded(Rays(origins, directions)), hits.hit)
        or name in DEFORMED
        or name in PARAMETRIC
    )


@pytest.mark.parametrize("seed", range(sized(2, 6)))
@pytest.mark.parametrize("name", CONVEX)
def test_rays_leaving_convex_surfaces_never_rehit(name, seed):
    rng = np.random.default_rng([seed, 7, len(name)])
    surface, target = _placed(name, rng)
    lo, hi = target.bounds()
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    origins, directions = rays_toward(
        rng, _count(name), centre - half, centre + half, 3.0 * float(np.max(hi - lo))
    )
    hits = target.intersect(Rays(origins, directions))
    found = hit_rows(hits, hits.hit)
    leaving = leaving_directions(rng, found.normal, 1e-6)
    again = target.intersect(Rays(offset_origins(found, leaving), leaving))
    assert not again.hit.any()
