"""The cylinder x² + y² = r², |z| ≤ depth/2, with optional flat caps."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..solvers import solve_quadratic, solve_quadratic_textbook
from ..tolerances import QUADRATIC_FORMULAS
from ..validation import positive
from .base import ImplicitSurface, _columns, _stable_roots, _take_nearer, azimuth, choice
from .caps import _cap_t, cap_candidates, cap_residual, cap_uv

SIDE, BOTTOM, TOP = 0, 1, 2


class Cylinder(ImplicitSurface):
    """Cylinder about the local Z axis, like ``mesh.primitive_cylinder_add``.

    Parameters
    ----------
    radius, depth : float
        Positive; the side spans |z| ≤ depth/2 and the end circles belong to the surface.
    caps : bool
        Whether the flat discs at z = ±depth/2 are part of the surface (a closed solid).
    formula : {"stable", "textbook"}
        Accuracy choice for the side's quadratic (docs/accuracy.md): ``"stable"`` (default)
        uses the geometric discriminant and the Numerical-Recipes roots; ``"textbook"`` the
        plain (−b' ± √(b'² − ac))/a.
    """

    parts = ("side", "bottom cap", "top cap")

    def __init__(
        self,
        radius: float = 1.0,
        depth: float = 2.0,
        caps: bool = True,
        *,
        formula: str = QUADRATIC_FORMULAS[0],
    ) -> None:
        self.formula = choice("formula", formula, QUADRATIC_FORMULAS)
        self.radius = positive("radius", radius)
        self.depth = positive("depth", depth)
        self.caps = bool(caps)

    def __repr__(self):
        return f"Cylinder(radius={self.radius!r}, depth={self.depth!r}, caps={self.caps!r})"

    @property
    def closed(self) -> bool:
        """A solid (a CSG operand) with its caps."""
        return self.caps

    @property
    def half_depth(self) -> float:
        """Half the depth: the cylinder spans z in [−half_depth, half_depth]."""
        return 0.5 * self.depth

    def value(self, points: ArrayLike) -> np.ndarray:
        """F = x² + y² − r² (the side's quadric; caps bound it), shape (N,)."""
        points = np.asarray(points, dtype=np.float64)
        return points[:, 0] ** 2 + points[:, 1] ** 2 - self.radius**2

    def gradient(self, points: ArrayLike) -> np.ndarray:
        """∇F = (2x, 2y, 0), shape (N, 3)."""
        gradient = 2.0 * np.asarray(points, dtype=np.float64)
        gradient[:, 2] = 0.0
        return gradient

    def contains(self, points: ArrayLike) -> np.ndarray:
        """(N,) bool: inside or on the solid ρ ≤ r, |z| ≤ depth/2."""
        points = np.asarray(points, dtype=np.float64)
        return (self.value(points) <= 0.0) & (np.abs(points[:, 2]) <= self.half_depth)

    def _lengths(self):
        return (self.radius, self.depth)

    def _scaled(self, exponent):
        return Cylinder(
            np.ldexp(self.radius, exponent),
            np.ldexp(self.depth, exponent),
            self.caps,
            formula=self.formula,
        )

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        r, h = self.radius, self.half_depth
        return np.array([-r, -r, -h]), np.array([r, r, h])

    def _candidates(self, rays):
        o, d, r = rays.origins, rays.directions, self.radius
        # Side: a circle in XY, with the sphere's geometric discriminant in 2D. A ray parallel
        # to the axis has a = 0 and no side roots (the foot is NaN): the caps catch it.
        o_xy, d_xy = o[:, :2], d[:, :2]
        a = np.einsum("ij,ij->i", d_xy, d_xy)
        half_b = np.einsum("ij,ij->i", o_xy, d_xy)
        rho = np.hypot(o_xy[:, 0], o_xy[:, 1])
        c = (rho - r) * (rho + r)
        with np.errstate(divide="ignore", invalid="ignore"):
            foot = o_xy - (half_b / a)[:, None] * d_xy
        foot_rho = np.hypot(foot[:, 0], foot[:, 1])
        discriminant = a * (r - foot_rho) * (r + foot_rho)
        if self.formula == "textbook":
            side = solve_quadratic_textbook(a, half_b, np.einsum("ij,ij->i", o_xy, o_xy) - r * r)
        else:
            side = solve_quadratic(a, half_b, c, discriminant=discriminant)
        with np.errstate(invalid="ignore"):
            z = o[:, 2:3] + side * d[:, 2:3]
            side = np.where(np.abs(z) <= self.half_depth, side, np.nan)
        columns = [side]
        parts = [SIDE, SIDE]
        if self.caps:
            columns.append(cap_candidates(rays, -self.half_depth, r)[:, None])
            columns.append(cap_candidates(rays, self.half_depth, r)[:, None])
            parts += [BOTTOM, TOP]
        return np.concatenate(columns, axis=1), np.array(parts, dtype=np.int64)

    def _nearest(self, rays):
        """``_candidates`` and the nearest in range, fused on component arrays (stable formula).

        The same operations as ``_candidates`` (einsum over two columns is p₀ + p₁ from +0.0),
        the candidates taken in its column order (side, bottom, top) so that ties go the same
        way.
        """
        if self.formula != "stable":
            return super()._nearest(rays)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            return self._stable_nearest(rays)

    def _stable_nearest(self, rays):
        r, half_depth = self.radius, self.half_depth
        ox, oy, oz = _columns(rays.origins)
        dx, dy, dz = _columns(rays.directions)
        t_min, t_max = rays.t_min, rays.t_max
        # Side: the circle in XY with the geometric discriminant, as in ``_candidates``.
        a = dx * dx
        a += dy * dy
        half_b = ox * dx
        half_b += oy * dy
        half_b += 0.0  # einsum's +0.0 (the sign is used)
        rho = np.hypot(ox, oy)
        c = rho - r
        rho += r
        c *= rho
        k = half_b / a
        foot_x = dx * k
        np.subtract(ox, foot_x, out=foot_x)
        np.multiply(dy, k, out=k)
        np.subtract(oy, k, out=k)
        foot_rho = np.hypot(foot_x, k)
        discriminant = r - foot_rho
        discriminant *= a
        foot_rho += r
        discriminant *= foot_rho
        t_hit = np.full(len(a), np.inf)
        part_hit = np.zeros(len(a), dtype=np.int64)
        take = np.empty(len(a), dtype=bool)
        for side in _stable_roots(a, half_b, c, discriminant):
            # In range and within |z| ≤ depth/2 (NaN and ±inf roots fail one or the other).
            z = dz * side
            z += oz
            np.less_equal(np.abs(z, out=z), half_depth, out=take)
            take &= side >= t_min
            take &= side < t_max
            _take_nearer(t_hit, part_hit, side, take, SIDE)
        if self.caps:
            for part, z_cap in ((BOTTOM, -half_depth), (TOP, half_depth)):
                t = _cap_t(ox, oy, oz, dx, dy, dz, z_cap, r, take)
                take &= t >= t_min
                take &= t < t_max
                _take_nearer(t_hit, part_hit, t, take, part)
        return t_hit, part_hit, None

    def _normal(self, points, part):
        normal = np.zeros_like(points)
        side = part == SIDE  # ρ = r > 0 there; caps may have ρ = 0
        x, y = points[:, 0], points[:, 1]
        rho = np.hypot(x, y)
        np.divide(x, rho, out=normal[:, 0], where=side)
        np.divide(y, rho, out=normal[:, 1], where=side)
        normal[part == BOTTOM, 2] = -1.0
        normal[part == TOP, 2] = 1.0
        return normal

    def _uv(self, points, part):
        u = azimuth(points[:, 0], points[:, 1])
        v = (points[:, 2] + self.half_depth) / self.depth
        uv = np.stack([u, v], axis=1)
        on_cap = part != SIDE
        uv[on_cap] = cap_uv(points[on_cap], self.radius)
        return uv

    def _ray_curvature(self, points, unit_directions, part):
        h = unit_directions[:, 0] ** 2 + unit_directions[:, 1] ** 2  # side: x² + y² − r²
        return np.where(part == SIDE, h, 0.0)  # caps are planes

    def _part_residual(self, points, part):
        squared = points[:, 0] ** 2 + points[:, 1] ** 2
        value = squared - self.radius**2
        scale = squared + self.radius**2
        gradient = self.gradient(points)
        for cap, sign in ((BOTTOM, -1.0), (TOP, 1.0)):
            rows = part == cap
            value[rows], scale[rows], gradient[rows] = cap_residual(
                points[rows], sign * self.half_depth, sign
            )
        return value, scale, gradient
