"""The parametric cone side P(u, v) = (w(v) cos u, w(v) sin u, v), w linear in the height v."""

from __future__ import annotations

import numpy as np

from ..validation import non_negative, positive
from . import interval as iv
from .base import ParametricSurface
from .caps import CappedSide


class ParametricCone(CappedSide, ParametricSurface):
    """Side of the cone (or frustum) about Z from ``radius1`` at z = −depth/2 to ``radius2``.

    u ∈ [0, 2π) the azimuth (periodic), v ∈ [−depth/2, depth/2] the height z, w(v) = k·v + m with
    k = (r₂ − r₁)/depth and m = (r₁ + r₂)/2, as the implicit ``Cone``. ∂P/∂u × ∂P/∂v =
    w·(cos u, sin u, −k) is outward. At an apex (a zero radius) ∂P/∂u = 0: the normal's limit
    along the generator of azimuth u is (cos u, sin u, −k)/√(1 + k²), the side normal there,
    from ``_edge_limit_normal`` (∂²P/∂u∂v = k·(−sin u, cos u, 0)). The implicit cone returns the
    axis at the apex instead (its normal is a function of the point, and the apex has no
    azimuth); the parametric one knows the azimuth of the generator hit.

    ``caps=True`` adds the discs of non-zero radius as further parts (``caps``).

    Parameters
    ----------
    radius1, radius2 : float
        Radii (≥ 0, not both 0) at z = −depth/2 and z = +depth/2.
    depth : float
        Positive height along Z, centred on the origin.
    caps : bool
        Whether the end discs of non-zero radius are parts of the surface.
    residual_tolerance, max_iterations, seed_resolution : optional
        The intersection's accuracy choices (``ParametricSurface._set_accuracy``).
    """

    periodic = (True, False)
    seed_kind = "cone"

    def __init__(
        self,
        radius1: float = 1.0,
        radius2: float = 0.0,
        depth: float = 2.0,
        caps: bool = False,
        *,
        residual_tolerance: float | None = None,
        max_iterations: int | None = None,
        seed_resolution: tuple[int, int] | None = None,
    ) -> None:
        self.radius1 = non_negative("radius1", radius1)
        self.radius2 = non_negative("radius2", radius2)
        if self.radius1 == 0.0 and self.radius2 == 0.0:
            raise ValueError("radius1 and radius2 cannot both be zero: the cone would be a line")
        self.depth = positive("depth", depth)
        self.slope = (self.radius2 - self.radius1) / self.depth
        self.mid_radius = 0.5 * (self.radius1 + self.radius2)
        half = 0.5 * self.depth
        self.domain = ((0.0, 2.0 * np.pi), (-half, half))
        self._set_caps(caps, self.radius1, self.radius2)
        self._set_accuracy(residual_tolerance, max_iterations, seed_resolution)

    def _scaled_args(self, exponent):
        return tuple(
            np.ldexp(length, exponent) for length in (self.radius1, self.radius2, self.depth)
        ) + (self.caps,)

    def __repr__(self):
        return (
            f"ParametricCone(radius1={self.radius1!r}, radius2={self.radius2!r}, "
            f"depth={self.depth!r}, caps={self.caps!r})"
        )

    def _side_evaluate(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        k = self.slope
        w = k * v + self.mid_radius
        cos_u, sin_u = np.cos(u), np.sin(u)
        point = np.stack([w * cos_u, w * sin_u, v], axis=-1)
        p_u = np.stack([-w * sin_u, w * cos_u, np.zeros_like(u)], axis=-1)
        p_v = np.stack([k * cos_u, k * sin_u, np.ones_like(u)], axis=-1)
        return point, p_u, p_v

    def _side_bounds(self, u0, u1, v0, v1):
        """Interval bounds of the partials P_u and P_v over each cell (``interval``).

        P_u = w(−sin u, cos u, 0), P_v = (k cos u, k sin u, 1), w = k·v + m.
        """
        k = self.slope
        su, cu = iv.sin((u0, u1)), iv.cos((u0, u1))
        w = iv.offset(self.mid_radius, iv.scale(k, (v0, v1)))
        zero, one = iv.point(np.zeros_like(u0)), iv.point(np.ones_like(u0))
        return (
            iv.stack([iv.neg(iv.mul(w, su)), iv.mul(w, cu), zero]),
            iv.stack([iv.scale(k, cu), iv.scale(k, su), one]),
        )

    def _side_mixed(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        k = self.slope
        return np.stack([-k * np.sin(u), k * np.cos(u), np.zeros_like(u)], axis=-1)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        r, h = max(self.radius1, self.radius2), 0.5 * self.depth
        return np.array([-r, -r, -h]), np.array([r, r, h])
