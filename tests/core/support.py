"""Helpers shared by the core tests (import as tests.core.support)."""

import numpy as np


def rays_toward(rng, count, box_lo, box_hi, distance):
    """Random rays aimed at points of a box from ``distance`` away, non-unit directions."""
    targets = rng.uniform(box_lo, box_hi, size=(count, 3))
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    origins = targets - distance * directions
    directions *= rng.uniform(0.3, 3.0, size=(count, 1))      # t is a ray parameter, not length
    return origins, directions
