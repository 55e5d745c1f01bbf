"""The formula presets build, and their hits lie on their surfaces."""

import numpy as np
import pytest

from core import Rays
from core.formula.presets import IMPLICIT, PARAMETRIC, PRESETS, preset

REQUIRED = {
    "HEART",
    "BARTH_SEXTIC",
    "GYROID",
    "TANGLECUBE",
    "CHMUTOV",
    "GENUS2",
    "ENNEPER",
    "DINI",
    "BOY",
    "BREATHER",
    "SEASHELL",
    "KLEIN_FIGURE8",
    "TORUS_KNOT",
}


def _rays_at(surface, count=12, seed=3):
    """Rays from outside the bounds aimed at points near the bounds' centre."""
    lo, hi = (np.asarray(b, dtype=float) for b in surface.bounds())
    centre, size = 0.5 * (lo + hi), float(np.linalg.norm(hi - lo))
    rng = np.random.default_rng(seed)
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    target = centre + 0.1 * size * rng.uniform(-1.0, 1.0, size=(count, 3))
    return Rays(target - 2.0 * size * direction, direction)


def test_the_issue_presets_are_all_there():
    assert REQUIRED <= set(PRESETS)
    assert all(p.kind == IMPLICIT for p in list(PRESETS.values())[:6])
    assert {p.kind for p in PRESETS.values()} == {IMPLICIT, PARAMETRIC}


def test_unknown_preset_names_the_choices():
    with pytest.raises(ValueError, match="unknown formula preset 'HART'.*HEART"):
        preset("HART")


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_hits_lie_on_the_surface(name):
    surface = PRESETS[name].surface()
    rays = _rays_at(surface)
    hits = surface.intersect(rays)
    assert hits.hit.any(), f"{name}: no ray aimed at its middle hit it"
    point = hits.point[hits.hit]
    lo, hi = (np.asarray(b) for b in surface.bounds())
    scale = float(np.max(hi - lo))
    assert np.all(point >= lo - 1e-9 * scale) and np.all(point <= hi + 1e-9 * scale)
    assert np.allclose(np.linalg.norm(hits.normal[hits.hit], axis=1), 1.0)
    if PRESETS[name].kind == IMPLICIT:
        # |F| at the hit within the slope times the certified distance error
        value = surface.value(point)
        slope = np.linalg.norm(surface.gradient(point), axis=1)
        assert np.all(np.abs(value) <= slope * hits.error[hits.hit] + 1e-12)
    else:
        # the hit point is P(u, v) at the hit's parameters (uv in the domain's own units)
        u, v = hits.uv[hits.hit].T
        exact = np.stack([f(u, v) for f in surface._formulas], axis=-1)
        assert np.allclose(exact, point, atol=1e-6 * scale)


def test_parameters_override_the_defaults():
    thin = preset("GENUS2").surface(rho=0.05)
    assert thin.parameters["rho"] == 0.05
    assert preset("GENUS2").parameters["rho"] == 0.1
