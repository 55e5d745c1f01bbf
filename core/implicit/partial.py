"""Partial implicit primitives: a sweep angle and z-limits, like PBRT-v4's shapes.

PBRT's sphere, cylinder and disk take ``phimax`` (the azimuth swept from +X toward +Y) and z
limits; :class:`Partial` gives them to any implicit primitive that lists all of a ray's roots
(sphere, cylinder, cone, torus, quadric): the primitive's candidates are kept only where the hit
lies in the swept sector 0 ≤ φ ≤ phi_max and in z_min ≤ z ≤ z_max (both closed), so the ray
goes on to the next root where the nearer one is cut away. Normals, uv and error bounds are the
primitive's own. A partial shape is open: it bounds no solid (not a CSG operand).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..validation import finite_array
from .base import ImplicitSurface

if TYPE_CHECKING:
    from ..surface import Surface


class Partial(ImplicitSurface):
    """The part of ``surface`` with azimuth in [0, phi_max] and z in [z_min, z_max].

    Parameters
    ----------
    surface : ImplicitSurface
        The whole primitive (its ``_candidates`` list every root along a ray).
    phi_max : float
        Swept angle in radians, in (0, 2π]; 2π keeps every azimuth.
    z_range : (float, float), optional
        ``(z_min, z_max)``, z_min < z_max (infinite ends allowed); the whole height by default.
    """

    def __init__(
        self,
        surface: Surface,
        phi_max: float = 2.0 * np.pi,
        z_range: tuple[float, float] = (-np.inf, np.inf),
    ) -> None:
        if not isinstance(surface, ImplicitSurface) or isinstance(surface, Partial):
            raise ValueError(
                f"surface must be a whole implicit primitive, got {type(surface).__name__}"
            )
        self.surface = surface
        self.parts = surface.parts
        phi = (
            float(phi_max)
            if isinstance(phi_max, (int, float, np.floating)) and not isinstance(phi_max, bool)
            else np.nan
        )
        if not 0.0 < phi <= 2.0 * np.pi:
            raise ValueError(f"phi_max must be an angle in (0, 2π] radians, got {phi_max!r}")
        self.phi_max = phi
        z_range = np.asarray(z_range, dtype=np.float64) if np.ndim(z_range) == 1 else None
        if (
            z_range is None
            or z_range.shape != (2,)
            or np.isnan(z_range).any()
            or not (z_range[0] < z_range[1])
        ):
            raise ValueError(f"z_range must be (z_min, z_max) with z_min < z_max, got {z_range!r}")
        self.z_min, self.z_max = float(z_range[0]), float(z_range[1])
        finite_array("z_range", z_range[np.isfinite(z_range)], (int(np.isfinite(z_range).sum()),))

    def __repr__(self):
        return (
            f"Partial({self.surface!r}, phi_max={self.phi_max!r}, "
            f"z_range=({self.z_min!r}, {self.z_max!r}))"
        )

    # -- the primitive's own queries -----------------------------------------------------------
    def value(self, points: ArrayLike) -> np.ndarray:
        """F of the whole primitive at (N, 3) points, (N,) (the cut does not change F)."""
        return self.surface.value(points)

    def gradient(self, points: ArrayLike) -> np.ndarray:
        """∇F of the whole primitive at (N, 3) points, (N, 3)."""
        return self.surface.gradient(points)

    def _lengths(self):
        return self.surface._lengths()

    def _scaled(self, exponent):
        z = np.ldexp(np.array([self.z_min, self.z_max]), exponent)
        return Partial(self.surface._scaled(exponent), self.phi_max, tuple(z))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        lo, hi = self.surface.bounds()
        lo, hi = lo.copy(), hi.copy()
        lo[2], hi[2] = max(lo[2], self.z_min), min(hi[2], self.z_max)
        return lo, hi

    def _kept(self, points):
        """(M,) bool: points inside the sector and the z range."""
        z = points[..., 2]
        kept = (z >= self.z_min) & (z <= self.z_max)
        if self.phi_max < 2.0 * np.pi:
            phi = np.arctan2(points[..., 1], points[..., 0])
            phi = np.where(phi < 0.0, phi + 2.0 * np.pi, phi)
            kept &= phi <= self.phi_max
        return kept

    def _candidates(self, rays):
        t, part = self.surface._candidates(rays)
        points = rays.origins[:, None, :] + t[..., None] * rays.directions[:, None, :]
        return np.where(self._kept(points), t, np.nan), part

    def _normal(self, points, part):
        return self.surface._normal(points, part)

    def _uv(self, points, part):
        return self.surface._uv(points, part)

    def _part_residual(self, points, part):
        return self.surface._part_residual(points, part)

    def _ray_curvature(self, points, unit_directions, part):
        return self.surface._ray_curvature(points, unit_directions, part)
