"""Formula surfaces pickle (for the render's worker processes) and answer the same after."""

import pickle

import numpy as np
import pytest

import core
from core.formula.presets import PRESETS


def rays_at(surface, count=12, seed=3):
    """Rays from outside the surface's bounds towards random points inside them."""
    rng = np.random.default_rng(seed)
    lo, hi = (np.asarray(corner, float) for corner in surface.bounds())
    targets = lo + rng.random((count, 3)) * (hi - lo)
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    return core.Rays(targets - 2.0 * np.linalg.norm(hi - lo) * directions, directions)


def parameters(surface):
    """The read-only parameters of an implicit or parametric formula surface."""
    if isinstance(surface, core.ParametricFormula):
        return surface.parameters
    return surface.formula.parameters


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_surface_pickles_without_loss(name):
    surface = PRESETS[name].surface()
    data = pickle.dumps(surface, protocol=pickle.HIGHEST_PROTOCOL)
    copy = pickle.loads(data)
    assert type(copy) is type(surface)
    assert dict(parameters(copy)) == dict(parameters(surface))
    # Lossless: the copy pickles to the same bytes (every field and tree node came back).
    assert pickle.dumps(copy, protocol=pickle.HIGHEST_PROTOCOL) == data


@pytest.mark.parametrize("name", ["HEART", "GYROID", "ENNEPER", "TORUS_KNOT"])
def test_a_pickled_formula_surface_intersects_the_same(name):
    surface = PRESETS[name].surface()
    copy = pickle.loads(pickle.dumps(surface, protocol=pickle.HIGHEST_PROTOCOL))
    rays = rays_at(surface, count=48)
    before, after = surface.intersect(rays), copy.intersect(rays)
    assert before.hit.sum() >= 4
    for field in ("t", "point", "normal"):
        assert np.array_equal(getattr(before, field), getattr(after, field), equal_nan=True)


def test_a_pickled_formula_keeps_its_parameters_read_only():
    formula = core.ImplicitFormula("x^2 + y^2 + z^2 - r^2", parameters={"r": 0.5})
    copy = pickle.loads(pickle.dumps(formula))
    with pytest.raises(TypeError):
        copy.formula.parameters["r"] = 2.0
    assert copy.formula.text == formula.formula.text
