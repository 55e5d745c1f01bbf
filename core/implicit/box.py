"""The axis-aligned box |x| ≤ X, |y| ≤ Y, |z| ≤ Z: six closed faces, a closed solid.

Like ``mesh.primitive_cube_add`` with ``scale`` = half-extents (Blender's default cube is
``Box((1, 1, 1))``). Each face is a part (−X, +X, −Y, +Y, −Z, +Z); a ray's candidate on a face is
the root of its plane, kept where the other two coordinates lie in the face (edges and corners
included, so no ray slips between two faces).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..validation import finite_array
from .base import ImplicitSurface

#: The faces in part order: (axis, sign) of the outward normal.
FACES = tuple((axis, sign) for axis in range(3) for sign in (-1.0, 1.0))


class Box(ImplicitSurface):
    """The box of half-extents ``size`` centred at the origin.

    Parameters
    ----------
    size : (3,) float
        Positive half-extents (X, Y, Z).

    Notes
    -----
    F(p) = max_i (|p_i| − size_i): F ≤ 0 inside, F = 0 on the faces; the gradient is the
    outward normal of the face F's maximum comes from.
    """

    parts = ("-X face", "+X face", "-Y face", "+Y face", "-Z face", "+Z face")
    closed = True

    def __init__(self, size: ArrayLike = (1.0, 1.0, 1.0)) -> None:
        size = finite_array("size", size, (3,))
        if not np.all(size > 0.0):
            raise ValueError(f"size must be three positive half-extents, got {size.tolist()}")
        self.size = size

    def __repr__(self):
        return f"Box(size={self.size.tolist()})"

    def value(self, points: ArrayLike) -> np.ndarray:
        """F = max_i (|p_i| − size_i), shape (N,)."""
        points = np.asarray(points, dtype=np.float64)
        return np.max(np.abs(points) - self.size, axis=1)

    def gradient(self, points: ArrayLike) -> np.ndarray:
        """∇F: the outward unit normal of the nearest face's plane, shape (N, 3)."""
        points = np.asarray(points, dtype=np.float64)
        axis = np.argmax(np.abs(points) - self.size, axis=1)
        gradient = np.zeros_like(points)
        rows = np.arange(points.shape[0])
        gradient[rows, axis] = np.where(points[rows, axis] < 0.0, -1.0, 1.0)
        return gradient

    def contains(self, points: ArrayLike) -> np.ndarray:
        """(N,) bool: inside or on the box (closed)."""
        points = np.asarray(points, dtype=np.float64)
        return np.all(np.abs(points) <= self.size, axis=1)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        return -self.size.copy(), self.size.copy()

    def _lengths(self):
        return tuple(self.size)

    def _scaled(self, exponent):
        return Box(np.ldexp(self.size, exponent))

    def _candidates(self, rays):
        o, d = rays.origins, rays.directions
        columns = []
        for axis, sign in FACES:
            t = (sign * self.size[axis] - o[:, axis]) / d[:, axis]
            on_face = np.isfinite(t)
            for other in range(3):
                if other != axis:
                    coordinate = o[:, other] + t * d[:, other]
                    on_face &= np.abs(coordinate) <= self.size[other]
            columns.append(np.where(on_face, t, np.nan))
        return np.stack(columns, axis=1), np.arange(6, dtype=np.int64)

    def _normal(self, points, part):
        normal = np.zeros_like(points)
        axis = part // 2
        normal[np.arange(points.shape[0]), axis] = np.where(part % 2 == 1, 1.0, -1.0)
        return normal

    def _uv(self, points, part):
        # The face's two other coordinates mapped to [0, 1]², in increasing axis order.
        axis = part // 2
        rows = np.arange(points.shape[0])
        first = np.where(axis == 0, 1, 0)
        second = np.where(axis == 2, 1, 2)
        u = (points[rows, first] / self.size[first] + 1.0) * 0.5
        v = (points[rows, second] / self.size[second] + 1.0) * 0.5
        return np.stack([u, v], axis=1)

    def _ray_curvature(self, points, unit_directions, part):
        return np.zeros(points.shape[0])  # faces are planes

    def _part_residual(self, points, part):
        axis = part // 2
        sign = np.where(part % 2 == 1, 1.0, -1.0)
        rows = np.arange(points.shape[0])
        coordinate = points[rows, axis]
        half = self.size[axis]
        gradient = np.zeros_like(points)
        gradient[rows, axis] = sign
        return sign * coordinate - half, np.abs(coordinate) + half, gradient
