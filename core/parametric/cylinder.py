"""The parametric cylinder side P(u, v) = (r cos u, r sin u, v), |v| ≤ depth/2."""

from __future__ import annotations

import numpy as np

from ..validation import positive
from . import interval as iv
from .base import ParametricSurface
from .caps import CappedSide


class ParametricCylinder(CappedSide, ParametricSurface):
    """Side of the cylinder of ``radius`` and ``depth`` about Z, as P(u, v).

    u ∈ [0, 2π) is the azimuth (periodic), v ∈ [−depth/2, depth/2] the height z itself (the
    implicit ``Cylinder``'s side uv is (u/2π, (z + depth/2)/depth)). ∂P/∂u × ∂P/∂v =
    r·(cos u, sin u, 0) is outward and never vanishes.

    ``caps=True`` adds the two discs as parts 1 and 2 of the same surface (``caps``).

    Parameters
    ----------
    radius : float
        Positive radius.
    depth : float
        Positive height along Z, centred on the origin.
    caps : bool
        Whether the end discs are parts of the surface.
    residual_tolerance, max_iterations, seed_resolution : optional
        The intersection's accuracy choices (``ParametricSurface._set_accuracy``).
    """

    periodic = (True, False)
    seed_kind = "cylinder"

    def __init__(
        self,
        radius: float = 1.0,
        depth: float = 2.0,
        caps: bool = False,
        *,
        residual_tolerance: float | None = None,
        max_iterations: int | None = None,
        seed_resolution: tuple[int, int] | None = None,
    ) -> None:
        self.radius = positive("radius", radius)
        self.depth = positive("depth", depth)
        half = 0.5 * self.depth
        self.domain = ((0.0, 2.0 * np.pi), (-half, half))
        self._set_caps(caps, self.radius, self.radius)
        self._set_accuracy(residual_tolerance, max_iterations, seed_resolution)

    def _scaled_args(self, exponent):
        return (np.ldexp(self.radius, exponent), np.ldexp(self.depth, exponent), self.caps)

    def __repr__(self):
        return (
            f"ParametricCylinder(radius={self.radius!r}, depth={self.depth!r}, caps={self.caps!r})"
        )

    def _side_evaluate(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        r = self.radius
        cos_u, sin_u = np.cos(u), np.sin(u)
        zero, one = np.zeros_like(u), np.ones_like(u)
        point = np.stack([r * cos_u, r * sin_u, v], axis=-1)
        p_u = np.stack([-r * sin_u, r * cos_u, zero], axis=-1)
        p_v = np.stack([zero, zero, one], axis=-1)
        return point, p_u, p_v

    def _side_bounds(self, u0, u1, v0, v1):
        """Interval bounds of P_u = r(−sin u, cos u, 0) and P_v = (0, 0, 1) over each cell."""
        r = self.radius
        su, cu = iv.sin((u0, u1)), iv.cos((u0, u1))
        zero, one = iv.point(np.zeros_like(u0)), iv.point(np.ones_like(u0))
        return (iv.stack([iv.scale(-r, su), iv.scale(r, cu), zero]), iv.stack([zero, zero, one]))

    def _side_mixed(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        return np.zeros(u.shape + (3,))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        r, h = self.radius, 0.5 * self.depth
        return np.array([-r, -r, -h]), np.array([r, r, h])
