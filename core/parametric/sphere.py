"""The parametric sphere P(u, v) = r (sin v cos u, sin v sin u, −cos v): the example to follow."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..validation import positive
from . import interval as iv
from .base import ParametricSurface


class ParametricSphere(ParametricSurface):
    """Sphere of ``radius`` as P(u, v), u ∈ [0, 2π) the azimuth, v ∈ [0, π] from −Z to +Z.

    v runs from the south pole (v = 0) to the north pole (v = π) so that ∂P/∂u × ∂P/∂v points
    outward, matching the implicit ``Sphere`` (whose uv is (u/2π, v/π)). The poles are
    singular: ∂P/∂u = 0 there, and the normal's limit is ∓Z.

    ``residual_tolerance``, ``max_iterations`` and ``seed_resolution`` are the intersection's
    accuracy choices (see ``ParametricSurface._set_accuracy``; defaults in ``core.tolerances``).

    Parameters
    ----------
    radius : float
        Positive radius.
    residual_tolerance, max_iterations, seed_resolution : optional
        The intersection's accuracy choices (``ParametricSurface._set_accuracy``).
    """

    domain = ((0.0, 2.0 * np.pi), (0.0, np.pi))
    periodic = (True, False)
    seed_kind = "sphere"

    def __init__(
        self,
        radius: float = 1.0,
        *,
        residual_tolerance: float | None = None,
        max_iterations: int | None = None,
        seed_resolution: tuple[int, int] | None = None,
    ) -> None:
        self.radius = positive("radius", radius)
        self._set_accuracy(residual_tolerance, max_iterations, seed_resolution)

    def _scaled_args(self, exponent):
        return (np.ldexp(self.radius, exponent),)

    def __repr__(self):
        return f"ParametricSphere(radius={self.radius!r})"

    def mixed_partial(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """∂²P/∂u∂v, shape (..., 3), analytic: for the limit normal on collapsed edges."""
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        cos_v = np.cos(v)
        return self.radius * np.stack(
            [-cos_v * np.sin(u), cos_v * np.cos(u), np.zeros_like(u)], axis=-1
        )

    def _partial_bounds(self, u0, u1, v0, v1, part=None):
        """Interval bounds of the partials P_u and P_v over each cell (``interval``).

        P_u = r(−sin v sin u, sin v cos u, 0), P_v = r(cos v cos u, cos v sin u, sin v).
        """
        r = self.radius
        su, cu = iv.sin((u0, u1)), iv.cos((u0, u1))
        sv, cv = iv.sin((v0, v1)), iv.cos((v0, v1))
        zero = iv.point(np.zeros_like(u0))
        p_u = iv.stack([iv.scale(-r, iv.mul(sv, su)), iv.scale(r, iv.mul(sv, cu)), zero])
        p_v = iv.stack([iv.scale(r, iv.mul(cv, cu)), iv.scale(r, iv.mul(cv, su)), iv.scale(r, sv)])
        return p_u, p_v

    def _evaluate(self, u, v, part):
        r = self.radius
        sin_u, cos_u, sin_v, cos_v = np.sin(u), np.cos(u), np.sin(v), np.cos(v)
        point = r * np.stack([sin_v * cos_u, sin_v * sin_u, -cos_v], axis=-1)
        p_u = r * np.stack([-sin_v * sin_u, sin_v * cos_u, np.zeros_like(u)], axis=-1)
        p_v = r * np.stack([cos_v * cos_u, cos_v * sin_u, sin_v], axis=-1)
        return point, p_u, p_v

    def _singular_normal(self, u, v):
        # Only the poles are singular: −Z at v = 0, +Z at v = π (v nearer π means north).
        normal = np.zeros(u.shape + (3,))
        normal[..., 2] = np.where(v > 0.5 * np.pi, 1.0, -1.0)
        return normal

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        r = self.radius
        return np.full(3, -r), np.full(3, r)
