"""The plane z = 0: a square of side ``size`` in XY, or the whole plane for ``size=None``."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..tolerances import ERROR_SAFETY, POINT_ROUNDINGS, VALUE_ROUNDINGS, gamma
from ..validation import positive
from .base import ImplicitSurface, _abs_sum, _columns, _store, dot3


class Plane(ImplicitSurface):
    """Plane z = 0 of the local frame, like ``mesh.primitive_plane_add``; its normal is +Z.

    Parameters
    ----------
    size : float or None
        Side of the square |x|, |y| ≤ size/2 (edges included); ``None`` is the infinite plane.
    """

    def __init__(self, size: float | None = 2.0) -> None:
        self.size = None if size is None else positive("size", size)

    @property
    def closed(self) -> bool:
        """The infinite plane bounds the half-space z ≤ 0 (a CSG operand); a square does not."""
        return self.size is None

    def __repr__(self):
        return f"Plane(size={self.size!r})"

    def value(self, points: ArrayLike) -> np.ndarray:
        """F = z, shape (N,)."""
        return np.asarray(points, dtype=np.float64)[:, 2].copy()

    def gradient(self, points: ArrayLike) -> np.ndarray:
        """∇F = (0, 0, 1), shape (N, 3)."""
        gradient = np.zeros_like(np.asarray(points, dtype=np.float64))
        gradient[:, 2] = 1.0
        return gradient

    def contains(self, points: ArrayLike) -> np.ndarray:
        """(N,) bool: on or below the plane (the half-space z ≤ 0)."""
        return self.value(points) <= 0.0

    def _lengths(self):
        return () if self.size is None else (self.size,)

    def _scaled(self, exponent):
        return Plane(None if self.size is None else np.ldexp(self.size, exponent))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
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
            t = -o[:, 2] / d[:, 2]  # d_z = 0: ±inf or NaN, never kept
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

    # -- fused kernels: the formulas above on component arrays, bit for bit -------------------
    def _nearest(self, rays):
        ox, oy, oz = _columns(rays.origins)
        dx, dy, dz = _columns(rays.directions)
        t_min, t_max = rays.t_min, rays.t_max
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            t = np.negative(oz)
            t /= dz  # d_z = 0: ±inf or NaN, never kept
            take = t >= t_min
            take &= t < t_max
            if self.size is None or bool((t_min == -np.inf).any()):
                take &= np.isfinite(t)
            if self.size is not None:
                # Inside the square, edges included: |o + t·d| ≤ size/2 in x and y.
                half = 0.5 * self.size
                for o, d in ((ox, dx), (oy, dy)):
                    coordinate = d * t
                    coordinate += o
                    take &= np.abs(coordinate, out=coordinate) <= half
        return np.where(take, t, np.inf), np.zeros(len(t), np.int64), None

    def _block_geometry(self, origins, directions, t_hit, part, fields, hits, rows, state):
        ox, oy, oz = _columns(origins)
        dx, dy, dz = _columns(directions)
        px = dx * t_hit
        px += ox
        py = dy * t_hit
        py += oy
        pz = dz * t_hit
        pz += oz
        if "point" in fields:
            _store(hits.point, rows, px, py, pz)
        if "normal" in fields:
            hits.normal[rows] = (0.0, 0.0, 1.0)
        if "uv" in fields:
            scale = 1.0 if self.size is None else 1.0 / self.size
            offset = 0.0 if self.size is None else 0.5
            u = px * scale
            u += offset
            v = py * scale
            v += offset
            _store(hits.uv, rows, u, v)
        if "error" in fields:
            hits.error[rows] = self._plane_error(ox, oy, oz, dx, dy, dz, t_hit, px, py, pz)

    def _plane_error(self, ox, oy, oz, dx, dy, dz, t_hit, px, py, pz):
        """``ImplicitSurface._hit_error`` for F = z on component arrays, (M,).

        ∇F = (0, 0, 1): |∇F| = 1, ∇F·d = d_z exactly (einsum's sum (0 + 0·dₓ + d_z) + 0·d_y
        is d_z for d_z ≠ 0, which every hit has), curvature 0; the cap where the plane is finite.
        """
        speed = np.sqrt(dot3(dx, dy, dz, dx, dy, dz))
        rounding = _abs_sum(ox, oy, oz)
        reach = _abs_sum(dx, dy, dz)
        reach *= np.abs(t_hit)
        rounding += reach
        rounding *= gamma(POINT_ROUNDINGS)
        # V = |F| + γ₁₂·|F| + |∇F|·rounding, |∇F| = 1.
        value_error = np.abs(pz)
        scale = gamma(VALUE_ROUNDINGS) * value_error
        value_error += scale
        value_error += rounding
        slope = np.abs(dz)
        slope /= speed
        discriminant = slope * slope
        discriminant -= 0.0 * value_error  # 4·h·V with h = 0 (NaN stays NaN)
        along_ray = np.maximum(discriminant, 0.0)
        np.sqrt(along_ray, out=along_ray)
        along_ray += slope
        value_error *= 2.0
        np.divide(value_error, along_ray, out=along_ray)
        along_ray *= ERROR_SAFETY
        along_ray[~np.isfinite(along_ray)] = np.inf
        if self.size is not None:
            # The cap: |p − bounds| + the bounds' diagonal; outside [−h, h] is |x| − h exactly.
            lo, hi = self.bounds()
            half = 0.5 * self.size
            outside = [
                np.maximum(np.abs(px) - half, 0.0),
                np.maximum(np.abs(py) - half, 0.0),
                np.abs(pz),
            ]
            cap = dot3(*outside, *outside)
            np.sqrt(cap, out=cap)
            cap += float(np.linalg.norm(hi - lo))
            np.minimum(along_ray, cap, out=along_ray)
            np.copyto(along_ray, cap, where=discriminant < 0.0)
        along_ray += rounding
        return along_ray
