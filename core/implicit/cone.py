"""The cone (or frustum) ρ = r(z), linear from radius1 at z = −depth/2 to radius2 at +depth/2."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..solvers import difference_of_products, dot2, solve_quadratic, solve_quadratic_textbook
from ..tolerances import QUADRATIC_FORMULAS
from ..validation import non_negative, positive
from .base import ImplicitSurface, _columns, _stable_roots, _take_nearer, azimuth, choice
from .caps import _cap_t, cap_candidates, cap_residual, cap_uv

SIDE, BOTTOM, TOP = 0, 1, 2


class Cone(ImplicitSurface):
    """Cone about the local Z axis, like ``mesh.primitive_cone_add``.

    The side is x² + y² = w(z)² with w(z) = k·z + m, k = (r₂ − r₁)/depth, m = (r₁ + r₂)/2,
    for |z| ≤ depth/2. With ``caps`` the discs of non-zero radius close it.

    Parameters
    ----------
    radius1, radius2 : float
        Non-negative radii at the bottom and the top, not both zero.
    depth : float
        Positive height.
    caps : bool
        Whether the end discs belong to the surface.
    formula : {"stable", "textbook"}
        Accuracy choice for the side's quadratic (docs/accuracy.md): ``"stable"`` (default)
        factors c as (ρ − w)(ρ + w) and takes the Numerical-Recipes roots (a ray along a
        generator gets its linear root); ``"textbook"`` the plain (−b' ± √(b'² − ac))/a, which
        has no root there.
    """

    parts = ("side", "bottom cap", "top cap")

    def __init__(
        self,
        radius1: float = 1.0,
        radius2: float = 0.0,
        depth: float = 2.0,
        caps: bool = True,
        *,
        formula: str = QUADRATIC_FORMULAS[0],
    ) -> None:
        self.formula = choice("formula", formula, QUADRATIC_FORMULAS)
        self.radius1 = non_negative("radius1", radius1)
        self.radius2 = non_negative("radius2", radius2)
        if self.radius1 == 0.0 and self.radius2 == 0.0:
            raise ValueError("radius1 and radius2 cannot both be zero: the cone would be a line")
        self.depth = positive("depth", depth)
        self.caps = bool(caps)
        self.slope = (self.radius2 - self.radius1) / self.depth
        self.mid_radius = 0.5 * (self.radius1 + self.radius2)

    @property
    def closed(self) -> bool:
        """A solid (a CSG operand) with its caps."""
        return self.caps

    def __repr__(self):
        return (
            f"Cone(radius1={self.radius1!r}, radius2={self.radius2!r}, "
            f"depth={self.depth!r}, caps={self.caps!r})"
        )

    @property
    def half_depth(self) -> float:
        """Half the depth: the cone spans z in [−half_depth, half_depth]."""
        return 0.5 * self.depth

    def _radius_at(self, z):
        return self.slope * z + self.mid_radius

    def value(self, points: ArrayLike) -> np.ndarray:
        """F = x² + y² − w(z)², shape (N,)."""
        points = np.asarray(points, dtype=np.float64)
        return points[:, 0] ** 2 + points[:, 1] ** 2 - self._radius_at(points[:, 2]) ** 2

    def gradient(self, points: ArrayLike) -> np.ndarray:
        """∇F = (2x, 2y, −2k·w(z)), shape (N, 3)."""
        gradient = 2.0 * np.asarray(points, dtype=np.float64)
        gradient[:, 2] = -2.0 * self.slope * self._radius_at(gradient[:, 2] / 2.0)
        return gradient

    def contains(self, points: ArrayLike) -> np.ndarray:
        """(N,) bool: inside or on the solid cone."""
        points = np.asarray(points, dtype=np.float64)
        return (self.value(points) <= 0.0) & (np.abs(points[:, 2]) <= self.half_depth)

    def _lengths(self):
        return (self.radius1, self.radius2, self.depth)

    def _scaled(self, exponent):
        return Cone(
            np.ldexp(self.radius1, exponent),
            np.ldexp(self.radius2, exponent),
            np.ldexp(self.depth, exponent),
            self.caps,
            formula=self.formula,
        )

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        r, h = max(self.radius1, self.radius2), self.half_depth
        return np.array([-r, -r, -h]), np.array([r, r, h])

    def _candidates(self, rays):
        o, d, k = rays.origins, rays.directions, self.slope
        w_origin = self._radius_at(o[:, 2])
        a = d[:, 0] ** 2 + d[:, 1] ** 2 - (k * d[:, 2]) ** 2
        half_b = o[:, 0] * d[:, 0] + o[:, 1] * d[:, 1] - k * d[:, 2] * w_origin
        rho = np.hypot(o[:, 0], o[:, 1])
        # c = x² + y² − w² in doubled precision (Dot2): it cancels near the surface, and at the
        # apex the double root needs c exact (a hypot-based (ρ − w)(ρ + w) missed 30% of the
        # rays through the apex in the stability suite, and had t only to √u).
        c = dot2((o[:, 0], o[:, 0]), (o[:, 1], o[:, 1]), (-w_origin, w_origin))
        # A ray parallel to a generator has a = 0: the stable form returns the linear root
        # −c/(2b') as t₁ and drops t₀ = ±∞, with no epsilon test (notes: POV-Ray's exact a != 0
        # test returns a wrong root there).
        if self.formula == "textbook":
            side = solve_quadratic_textbook(a, half_b, rho * rho - w_origin * w_origin)
        else:
            side = solve_quadratic(a, half_b, c)
        with np.errstate(invalid="ignore"):
            z = o[:, 2:3] + side * d[:, 2:3]
            side = np.where(np.abs(z) <= self.half_depth, side, np.nan)
        columns = [side]
        parts = [SIDE, SIDE]
        if self.caps:
            columns.append(cap_candidates(rays, -self.half_depth, self.radius1)[:, None])
            columns.append(cap_candidates(rays, self.half_depth, self.radius2)[:, None])
            parts += [BOTTOM, TOP]
        return np.concatenate(columns, axis=1), np.array(parts, dtype=np.int64)

    def _nearest(self, rays):
        """``_candidates`` and the nearest in range, fused on component arrays (stable formula).

        The same operations as ``_candidates``, the candidates taken in its column order (side,
        bottom, top) so that ties go the same way.
        """
        if self.formula != "stable":
            return super()._nearest(rays)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            return self._stable_nearest(rays)

    def _stable_nearest(self, rays):
        k, half_depth = self.slope, self.half_depth
        ox, oy, oz = _columns(rays.origins)
        dx, dy, dz = _columns(rays.directions)
        t_min, t_max = rays.t_min, rays.t_max
        w_origin = self._radius_at(oz)
        k_dz = k * dz
        a = dx**2 + dy**2 - k_dz**2
        half_b = ox * dx + oy * dy - k_dz * w_origin
        # c = x² + y² − w² in doubled precision (Dot2), as in ``_candidates``; Δ' = b'² − a·c
        # as an exact difference of products (``solve_quadratic``'s default).
        c = dot2((ox, ox), (oy, oy), (-w_origin, w_origin))
        discriminant = difference_of_products(half_b, half_b, a, c)
        t_hit = np.full(len(a), np.inf)
        part_hit = np.zeros(len(a), dtype=np.int64)
        take = np.empty(len(a), dtype=bool)
        for side in _stable_roots(a, half_b, c, discriminant):
            z = dz * side
            z += oz
            np.less_equal(np.abs(z, out=z), half_depth, out=take)
            take &= side >= t_min
            take &= side < t_max
            _take_nearer(t_hit, part_hit, side, take, SIDE)
        if self.caps:
            for part, z_cap, radius in (
                (BOTTOM, -half_depth, self.radius1),
                (TOP, half_depth, self.radius2),
            ):
                t = _cap_t(ox, oy, oz, dx, dy, dz, z_cap, radius, take)
                take &= t >= t_min
                take &= t < t_max
                _take_nearer(t_hit, part_hit, t, take, part)
        return t_hit, part_hit, None

    def side_normal(self, points: ArrayLike) -> np.ndarray:
        """Unit outward side normal (cos φ, sin φ, −k)/√(1 + k²), (M, 3).

        It depends only on the azimuth φ, so it stays exact arbitrarily close to the apex; at
        the apex itself (ρ = 0) it is the limit along the axis, pointing away from the base.
        """
        k = self.slope
        rho = np.hypot(points[:, 0], points[:, 1])
        length = np.sqrt(1.0 + k * k)
        normal = np.empty((points.shape[0], 3))
        with np.errstate(divide="ignore", invalid="ignore"):
            for index in range(2):
                np.divide(points[:, index], rho, out=normal[:, index])
                normal[:, index] /= length
        normal[:, 2] = -k / length
        apex = rho == 0.0
        normal[apex] = (0.0, 0.0, -np.sign(k) if k != 0.0 else 1.0)
        return normal

    def _normal(self, points, part):
        normal = self.side_normal(points)
        normal[part == BOTTOM] = (0.0, 0.0, -1.0)
        normal[part == TOP] = (0.0, 0.0, 1.0)
        return normal

    def _uv(self, points, part):
        u = azimuth(points[:, 0], points[:, 1])
        v = (points[:, 2] + self.half_depth) / self.depth
        uv = np.stack([u, v], axis=1)
        for cap, radius in ((BOTTOM, self.radius1), (TOP, self.radius2)):
            rows = part == cap
            uv[rows] = cap_uv(points[rows], radius)
        return uv

    def _ray_curvature(self, points, unit_directions, part):
        h = (
            unit_directions[:, 0] ** 2
            + unit_directions[:, 1] ** 2
            - (self.slope * unit_directions[:, 2]) ** 2
        )  # x² + y² − w(z)²
        return np.where(part == SIDE, h, 0.0)

    def _part_residual(self, points, part):
        w = self._radius_at(points[:, 2])
        squared = points[:, 0] ** 2 + points[:, 1] ** 2
        value = squared - w * w
        scale = squared + w * w + (np.abs(self.slope * points[:, 2]) + self.mid_radius) ** 2
        gradient = self.gradient(points)
        for cap, sign in ((BOTTOM, -1.0), (TOP, 1.0)):
            rows = part == cap
            value[rows], scale[rows], gradient[rows] = cap_residual(
                points[rows], sign * self.half_depth, sign
            )
        return value, scale, gradient
