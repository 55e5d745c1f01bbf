"""The sphere |p|² = r², centred at the local origin."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..solvers import solve_quadratic, solve_quadratic_textbook
from ..tolerances import (
    ERROR_SAFETY,
    KERNEL_PRECISIONS,
    POINT_ROUNDINGS,
    QUADRATIC_FORMULAS,
    VALUE_ROUNDINGS,
    gamma,
)
from ..validation import positive
from .base import (
    ImplicitSurface,
    _abs_sum,
    _columns,
    _nearest_of_two,
    _norm,
    _store,
    azimuth,
    choice,
    dot3,
    unit,
)


def sphere_uv(points):
    """(u, v) of points on a sphere: u = azimuth / 2π in [0, 1), v = 0 at −Z to 1 at +Z, (M, 2)."""
    return np.stack(_sphere_uv(points[:, 0], points[:, 1], points[:, 2]), axis=1)


def _sphere_uv(x, y, z):
    """``sphere_uv`` of component arrays: the (M,) arrays u and v."""
    u = azimuth(x, y)
    v = np.arctan2(z, np.hypot(x, y))
    v /= np.pi
    v += 0.5
    return u, v


class Sphere(ImplicitSurface):
    """Sphere of ``radius`` about the local origin, like ``mesh.primitive_uv_sphere_add``.

    F(p) = |p|² − r²; the normal is p / |p| (outward).

    Parameters
    ----------
    radius : float
        Positive.
    formula : {"stable", "textbook"}
        The accuracy choice for the ray's quadratic (measured in docs/accuracy.md):
        ``"stable"`` (default) takes the discriminant geometrically, r² − |l|² with l the foot
        of the perpendicular from the centre (Hearn and Baker; Ray Tracing Gems ch. 7), and the
        roots in the Numerical-Recipes form; ``"textbook"`` is (−b ± √(b² − 4ac))/2a, which
        loses hit/miss decisions for small, far spheres.
    precision : {"float64", "float32"}
        The precision the root is found in. Points, normals and error bounds are always formed
        in float64 from that root, so the bound measures the point actually returned.
    """

    closed = True

    def __init__(
        self,
        radius: float = 1.0,
        *,
        formula: str = QUADRATIC_FORMULAS[0],
        precision: str = KERNEL_PRECISIONS[0],
    ) -> None:
        self.radius = positive("radius", radius)
        self.formula = choice("formula", formula, QUADRATIC_FORMULAS)
        self.precision = choice("precision", precision, KERNEL_PRECISIONS)

    def __repr__(self):
        options = "".join(
            f", {name}={getattr(self, name)!r}"
            for name, default in (
                ("formula", QUADRATIC_FORMULAS[0]),
                ("precision", KERNEL_PRECISIONS[0]),
            )
            if getattr(self, name) != default
        )
        return f"Sphere(radius={self.radius!r}{options})"

    def value(self, points: ArrayLike) -> np.ndarray:
        """F = |p|² − r² at (N, 3) points, shape (N,)."""
        return np.einsum("ij,ij->i", points, points) - self.radius**2

    def gradient(self, points: ArrayLike) -> np.ndarray:
        """∇F = 2p, shape (N, 3)."""
        return 2.0 * np.asarray(points, dtype=np.float64)

    def contains(self, points: ArrayLike) -> np.ndarray:
        """(N,) bool: inside or on the sphere (a closed set)."""
        return self.value(points) <= 0.0

    def _lengths(self):
        return (self.radius,)

    def _scaled(self, exponent):
        return Sphere(
            np.ldexp(self.radius, exponent), formula=self.formula, precision=self.precision
        )

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        r = self.radius
        return np.full(3, -r), np.full(3, r)

    def _candidates(self, rays):
        # Compute quadratic coefficients in half-b form: a t² + 2 b' t + c.
        o, d, r = rays.origins, rays.directions, self.radius
        if self.precision == "float32":
            o, d, r = o.astype(np.float32), d.astype(np.float32), np.float32(r)
        a = np.einsum("ij,ij->i", d, d)
        half_b = np.einsum("ij,ij->i", o, d)
        if self.formula == "textbook":
            c = np.einsum("ij,ij->i", o, o) - r * r
            roots = solve_quadratic_textbook(a, half_b, c)
            return roots.astype(np.float64), np.zeros(2, dtype=np.int64)
        distance = _norm(o)
        c = (distance - r) * (distance + r)  # |o|² − r² without cancellation
        # Geometric discriminant (Hearn and Baker; Ray Tracing Gems ch. 7): b'² − a·c equals
        # a·(r² − |l|²) with l the foot of the perpendicular from the centre to the ray line.
        foot = o - (half_b / a)[:, None] * d
        foot_distance = _norm(foot)
        discriminant = a * (r - foot_distance) * (r + foot_distance)
        roots = solve_quadratic(a, half_b, c, discriminant=discriminant)
        return roots.astype(np.float64), np.zeros(2, dtype=np.int64)

    def _normal(self, points, part):
        return unit(points)

    def _uv(self, points, part):
        return sphere_uv(points)

    def _part_residual(self, points, part):
        squared = np.einsum("ij,ij->i", points, points)
        return squared - self.radius**2, squared + self.radius**2, 2.0 * points

    def _ray_curvature(self, points, unit_directions, part):
        return np.ones(points.shape[0])  # F = |p|² − r²: h = |d̂|² = 1

    # -- fused kernels: the root (stable float64 choice) and the geometry (every choice) -------
    def _nearest(self, rays):
        if self.formula != "stable" or self.precision != "float64":
            return super()._nearest(rays)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            return self._stable_nearest(rays)

    def _stable_nearest(self, rays):
        """``_candidates``' stable roots and the nearest in range, on component arrays.

        The same operations in the same order as ``_candidates`` (``dot3`` for its einsums), so
        t is bit for bit the same; the two roots need no sort: the nearest in range is the
        smaller in range. The state passed on to the geometry is (|d|²,).
        """
        r = self.radius
        ox, oy, oz = _columns(rays.origins)
        dx, dy, dz = _columns(rays.directions)
        a = dot3(dx, dy, dz, dx, dy, dz)
        half_b = dot3(ox, oy, oz, dx, dy, dz)
        half_b += 0.0  # einsum's +0.0 for a zero b' (its sign is used)
        # c = |o|² − r² as (|o| − r)(|o| + r), without cancellation.
        distance = dot3(ox, oy, oz, ox, oy, oz)
        np.sqrt(distance, out=distance)
        c = distance - r
        distance += r
        c *= distance
        # Geometric discriminant (Hearn and Baker; Ray Tracing Gems ch. 7): b'² − a·c equals
        # a·(r² − |l|²) with l = o − (b'/a)·d the foot of the perpendicular from the centre.
        k = half_b / a
        fx = dx * k
        np.subtract(ox, fx, out=fx)
        fy = dy * k
        np.subtract(oy, fy, out=fy)
        np.multiply(dz, k, out=k)
        np.subtract(oz, k, out=k)
        foot = dot3(fx, fy, k, fx, fy, k)
        np.sqrt(foot, out=foot)
        discriminant = r - foot
        discriminant *= a
        foot += r
        discriminant *= foot
        # Numerical-Recipes roots (solve_quadratic): q = −(b' + sign(b')·√Δ'), t₀ = q/a,
        # t₁ = c/q; a non-finite root is none.
        np.sqrt(discriminant, out=discriminant)
        np.copysign(discriminant, half_b, out=discriminant)
        discriminant += half_b
        q = np.negative(discriminant, out=discriminant)
        t0 = np.divide(q, a, out=fx)
        t1 = np.divide(c, q, out=c)
        t_hit = _nearest_of_two(t0, t1, rays.t_min, rays.t_max)
        return t_hit, np.zeros(len(t_hit), np.int64), (a,)

    def _block_geometry(self, origins, directions, t_hit, part, fields, hits, rows, state):
        # Every accuracy choice forms its geometry in float64 from the root: the generic
        # formulas (``ImplicitSurface._block_geometry``, ``_hit_error`` with this sphere's
        # residual and curvature) on component arrays, in their order of operations.
        ox, oy, oz = _columns(origins)
        dx, dy, dz = _columns(directions)
        # Hit point p = o + t·d.
        px = dx * t_hit
        px += ox
        py = dy * t_hit
        py += oy
        pz = dz * t_hit
        pz += oz
        if "point" in fields:
            _store(hits.point, rows, px, py, pz)
        squared = dot3(px, py, pz, px, py, pz)
        if "normal" in fields:
            # p/|p|, divided into a block buffer then copied once.
            normal = np.empty((t_hit.shape[0], 3))
            length = np.sqrt(squared)
            for index, p in enumerate((px, py, pz)):
                np.divide(p, length, out=normal[:, index])
            hits.normal[rows] = normal
        if "uv" in fields:
            _store(hits.uv, rows, *_sphere_uv(px, py, pz))
        if "error" in fields:
            speed_squared = dot3(dx, dy, dz, dx, dy, dz) if state is None else state[0]
            hits.error[rows] = self._stable_error(
                ox, oy, oz, dx, dy, dz, speed_squared, t_hit, px, py, pz, squared
            )

    def _stable_error(self, ox, oy, oz, dx, dy, dz, speed_squared, t_hit, px, py, pz, squared):
        """``ImplicitSurface._hit_error`` for the sphere on component arrays, (M,).

        F = |p|² − r², ∇F = 2p, curvature h = |d̂|² = 1 and the bounds' cap, in the generic
        bound's order of operations (so the bound is the same to the last bit).
        """
        r = self.radius
        # 1. Rounding of p = o + t·d: γ₃·(|o|₁ + |t|·|d|₁).
        rounding = _abs_sum(ox, oy, oz)
        reach = _abs_sum(dx, dy, dz)
        reach *= np.abs(t_hit)
        rounding += reach
        rounding *= gamma(POINT_ROUNDINGS)
        # 2. The residual V = |F(p)| + γ₁₂·(|p|² + r²) + |∇F|·rounding at the exact ray point.
        value_error = squared - r**2
        np.abs(value_error, out=value_error)
        scale = squared + r**2
        scale *= gamma(VALUE_ROUNDINGS)
        value_error += scale
        gx, gy, gz = 2.0 * px, 2.0 * py, 2.0 * pz
        gradient_length = dot3(gx, gy, gz, gx, gy, gz)
        np.sqrt(gradient_length, out=gradient_length)
        gradient_length *= rounding
        value_error += gradient_length
        # Slope g = |∇F·d̂| and the second-order distance 2V/(g + √(g² − 4hV)), h = 1.
        slope = dot3(gx, gy, gz, dx, dy, dz)
        np.abs(slope, out=slope)
        slope /= np.sqrt(speed_squared, out=gx)
        discriminant = slope * slope
        discriminant -= 4.0 * value_error  # 4·h·V with h = 1
        along_ray = np.maximum(discriminant, 0.0)
        np.sqrt(along_ray, out=along_ray)
        along_ray += slope
        value_error *= 2.0
        np.divide(value_error, along_ray, out=along_ray)
        along_ray *= ERROR_SAFETY
        # The cap: the exact hit lies in the bounds [−r, r]³, so it is at most
        # |p − bounds| + their diagonal away. A non-finite estimate (0/0, V/0) is no estimate:
        # fmin takes the cap there, as min(inf, cap) would.
        cap = float(np.linalg.norm(np.full(3, 2.0 * r)))
        np.abs(px, out=gy)
        np.abs(py, out=gz)
        farthest = np.maximum(gy, gz)
        np.maximum(farthest, np.abs(pz, out=slope), out=farthest)
        if (farthest <= r).all():
            # Every point lies in the bounds: |p − bounds| = √0 = 0 and the cap is the diagonal.
            np.fmin(along_ray, cap, out=along_ray)
            along_ray[discriminant < 0.0] = cap
        else:
            # max(−r − p, p − r) = |p| − r exactly (negation is exact), clamped at 0.
            outside = [np.maximum(np.subtract(a, r, out=a), 0.0, out=a) for a in (gy, gz, slope)]
            cap_rows = dot3(*outside, *outside)
            np.sqrt(cap_rows, out=cap_rows)
            cap_rows += cap
            np.fmin(along_ray, cap_rows, out=along_ray)
            np.copyto(along_ray, cap_rows, where=discriminant < 0.0)
        along_ray += rounding
        return along_ray
