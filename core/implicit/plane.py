"""The plane z = 0: a square of side ``size`` in XY, or the whole plane for ``size=None``."""

import numpy as np

from ..validation import positive
from .base import ImplicitSurface


class Plane(ImplicitSurface):
    """Plane z = 0 of the local frame, like ``mesh.primitive_plane_add``; its normal is +Z.

    Parameters
    ----------
    size : float or None
        Side of the square |x|, |y| ≤ size/2 (edges included); ``None`` is the infinite plane.
    """

    def __init__(self, size=2.0):
        self.size = None if size is None else positive("size", size)

    def __repr__(self):
        return f"Plane(size={self.size!r})"

    def value(self, points):
        """F = z, shape (N,)."""
        return np.asarray(points, dtype=np.float64)[:, 2].copy()

    def gradient(self, points):
        """∇F = (0, 0, 1), shape (N, 3)."""
        gradient = np.zeros_like(np.asarray(points, dtype=np.float64))
        gradient[:, 2] = 1.0
        return gradient

    def contains(self, points):
        """(N,) bool: on or below the plane (the half-space z ≤ 0)."""
        return self.value(points) <= 0.0

    def bounds(self):
        half = np.inf if self.size is None else 0.5 * self.size
        return np.array([-half, -half, 0.0]), np.array([half, half, 0.0])

    def _inside_square(self, points):
        if self.size is None:
            return np.ones(points.shape[0], dtype=bool)
        half = 0.5 * self.size
        return (np.abs(points[:, 0]) <= half) & (np.abs(points[:, 1]) <= half)

    def _candidates(self, rays):
        o, d = rays.origins, rays.directions
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -o[:, 2] / d[:, 2]                     # d_z = 0: ±inf or NaN, never kept
        t = np.where(np.isfinite(t), t, np.nan)
        with np.errstate(invalid="ignore"):
            points = o + t[:, None] * d
        t = np.where(self._inside_square(points), t, np.nan)
        return t[:, None], np.zeros(1, dtype=np.int64)

    def _normal(self, points, part):
        return self.gradient(points)

    def _uv(self, points, part):
        scale = 1.0 if self.size is None else 1.0 / self.size
        offset = 0.0 if self.size is None else 0.5
        return points[:, :2] * scale + offset

    def _part_residual(self, points, part):
        return points[:, 2], np.abs(points[:, 2]), self.gradient(points)
