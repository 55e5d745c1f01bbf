"""The disc (or annulus) inner ≤ ρ ≤ radius in the plane z = 0, like PBRT's ``disk``.

An open surface (it bounds no solid) with normal +Z; ``inner_radius`` > 0 makes an annulus. Both
rims belong to it, as the edges of a finite plane do.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..validation import non_negative, positive
from .base import ImplicitSurface, azimuth


class Disc(ImplicitSurface):
    """The disc ρ = |(x, y)| ≤ ``radius`` (ρ ≥ ``inner_radius``) in the XY plane.

    Parameters
    ----------
    radius : float
        Outer radius, positive.
    inner_radius : float
        Inner radius, 0 ≤ inner_radius < radius (0: a full disc).
    """

    def __init__(self, radius: float = 1.0, inner_radius: float = 0.0) -> None:
        self.radius = positive("radius", radius)
        self.inner_radius = non_negative("inner_radius", inner_radius)
        if not self.inner_radius < self.radius:
            raise ValueError(
                f"inner_radius must be below radius ({self.radius!r}), got {self.inner_radius!r}"
            )

    def __repr__(self):
        return f"Disc(radius={self.radius!r}, inner_radius={self.inner_radius!r})"

    def value(self, points: ArrayLike) -> np.ndarray:
        """F = z (the plane; the radii bound it), shape (N,)."""
        return np.asarray(points, dtype=np.float64)[:, 2].copy()

    def gradient(self, points: ArrayLike) -> np.ndarray:
        """∇F = (0, 0, 1), shape (N, 3)."""
        gradient = np.zeros_like(np.asarray(points, dtype=np.float64))
        gradient[:, 2] = 1.0
        return gradient

    def _lengths(self):
        return (self.radius, self.inner_radius) if self.inner_radius else (self.radius,)

    def _scaled(self, exponent):
        return Disc(np.ldexp(self.radius, exponent), np.ldexp(self.inner_radius, exponent))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        r = self.radius
        return np.array([-r, -r, 0.0]), np.array([r, r, 0.0])

    def _candidates(self, rays):
        o, d = rays.origins, rays.directions
        t = -o[:, 2] / d[:, 2]  # d_z = 0: ±inf or NaN, never kept
        x = o[:, 0] + t * d[:, 0]
        y = o[:, 1] + t * d[:, 1]
        squared = x * x + y * y
        on = np.isfinite(t) & (squared <= self.radius**2) & (squared >= self.inner_radius**2)
        return np.where(on, t, np.nan)[:, None], np.zeros(1, dtype=np.int64)

    def _normal(self, points, part):
        return self.gradient(points)

    def _uv(self, points, part):
        # PBRT's disk: u the azimuth, v from the outer rim (0) to the inner one (1).
        rho = np.hypot(points[:, 0], points[:, 1])
        v = (self.radius - rho) / (self.radius - self.inner_radius)
        return np.stack([azimuth(points[:, 0], points[:, 1]), v], axis=1)

    def _part_residual(self, points, part):
        return points[:, 2], np.abs(points[:, 2]), self.gradient(points)
