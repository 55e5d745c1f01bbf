"""The sphere |p|² = r², centred at the local origin."""

import numpy as np

from ..solvers import solve_quadratic, solve_quadratic_textbook
from ..tolerances import KERNEL_PRECISIONS, QUADRATIC_FORMULAS
from ..validation import positive
from .base import ImplicitSurface, _norm, choice, unit


def sphere_uv(points):
    """(u, v) of points on a sphere: u = azimuth / 2π in [0, 1), v = 0 at −Z to 1 at +Z, (M, 2)."""
    u = np.mod(np.arctan2(points[:, 1], points[:, 0]) / (2.0 * np.pi), 1.0)
    rho = np.hypot(points[:, 0], points[:, 1])
    v = 0.5 + np.arctan2(points[:, 2], rho) / np.pi
    return np.stack([u, v], axis=1)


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

    def __init__(self, radius=1.0, *, formula=QUADRATIC_FORMULAS[0],
                 precision=KERNEL_PRECISIONS[0]):
        self.radius = positive("radius", radius)
        self.formula = choice("formula", formula, QUADRATIC_FORMULAS)
        self.precision = choice("precision", precision, KERNEL_PRECISIONS)

    def __repr__(self):
        options = "".join(f", {name}={getattr(self, name)!r}"
                          for name, default in (("formula", QUADRATIC_FORMULAS[0]),
                                                ("precision", KERNEL_PRECISIONS[0]))
                          if getattr(self, name) != default)
        return f"Sphere(radius={self.radius!r}{options})"

    def value(self, points):
        """F = |p|² − r² at (N, 3) points, shape (N,)."""
        return np.einsum("ij,ij->i", points, points) - self.radius ** 2

    def gradient(self, points):
        """∇F = 2p, shape (N, 3)."""
        return 2.0 * np.asarray(points, dtype=np.float64)

    def contains(self, points):
        """(N,) bool: inside or on the sphere (a closed set)."""
        return self.value(points) <= 0.0

    def bounds(self):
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
        c = (distance - r) * (distance + r)            # |o|² − r² without cancellation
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
        return squared - self.radius ** 2, squared + self.radius ** 2, 2.0 * points

    def _ray_curvature(self, points, unit_directions, part):
        return np.ones(points.shape[0])                 # F = |p|² − r²: h = |d̂|² = 1
