"""General quadrics xᵀAx + b·x + c = 0, optionally clipped to a box; named canonical kinds."""

import numpy as np

from ..solvers import difference_of_products, solve_quadratic
from ..validation import finite_array, positive
from .base import ImplicitSurface, unit

#: The canonical kinds ``Quadric.from_kind`` builds, with their implicit functions in the
#: semi-axes (a, b, c). Each is oriented so that F < 0 is the solid side and ∇F points out.
KINDS = {
    "ELLIPSOID": "x²/a² + y²/b² + z²/c² − 1",
    "HYPERBOLOID_ONE_SHEET": "x²/a² + y²/b² − z²/c² − 1",
    "HYPERBOLOID_TWO_SHEETS": "x²/a² + y²/b² − z²/c² + 1",
    "ELLIPTIC_PARABOLOID": "x²/a² + y²/b² − z/c",
    "HYPERBOLIC_PARABOLOID": "z/c − x²/a² + y²/b²",
}
UNBOUNDED_KINDS = frozenset(KINDS) - {"ELLIPSOID"}


class Quadric(ImplicitSurface):
    """The quadric F(p) = pᵀAp + b·p + c = 0, kept inside an optional clip box.

    Parameters
    ----------
    A : (3, 3) float
        The quadratic part; it is symmetrised as (A + Aᵀ)/2.
    b : (3,) float
    c : float
    clip_box : (3,) float or None
        Half-extents (X, Y, Z) of the local box |x| ≤ X, |y| ≤ Y, |z| ≤ Z that keeps the part
        of the surface inside it (box faces included); ``None`` keeps the whole quadric.

    Notes
    -----
    The ray's quadratic has a = dᵀAd, b' = dᵀAo + b·d/2, c = F(o); its discriminant b'² − a·c is
    formed as an exact difference of products, and the roots in the stable Numerical-Recipes
    form. The normal is ∇F/|∇F| = (2Ap + b)/|2Ap + b|.
    """

    def __init__(self, A, b=(0.0, 0.0, 0.0), c=0.0, clip_box=None):
        A = finite_array("A", A, (3, 3))
        self.A = 0.5 * (A + A.T)
        self.b = finite_array("b", b, (3,))
        self.c = float(finite_array("c", c, ()))
        if not (self.A.any() or self.b.any()):
            raise ValueError("A and b are both zero: the quadric has no surface")
        if clip_box is None:
            self.clip_box = None
        else:
            box = finite_array("clip_box", clip_box, (3,))
            self.clip_box = np.array([positive(f"clip_box[{i}]", v) for i, v in enumerate(box)])
        self.kind = None
        self.semi_axes = None

    def __repr__(self):
        if self.kind is not None:
            return (f"Quadric.from_kind({self.kind!r}, semi_axes={tuple(map(float, self.semi_axes))!r}, "
                    f"clip_box={None if self.clip_box is None else tuple(map(float, self.clip_box))!r})")
        return f"Quadric(A={self.A.tolist()!r}, b={self.b.tolist()!r}, c={self.c!r})"

    @classmethod
    def from_kind(cls, kind, semi_axes=(1.0, 1.0, 1.0), clip_box=(1.0, 1.0, 1.0)):
        """A canonical quadric (see ``KINDS``) with positive semi-axes (a, b, c).

        The ellipsoid is bounded and ignores ``clip_box`` (pass None); the other kinds are
        unbounded and are clipped to ``clip_box`` half-extents.
        """
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
        a, b, c = (positive(name, value) for name, value in zip("abc", semi_axes))
        inv2 = np.array([1.0 / a ** 2, 1.0 / b ** 2, 1.0 / c ** 2])
        linear = np.zeros(3)
        constant = 0.0
        if kind == "ELLIPSOID":
            diagonal, constant = inv2, -1.0
        elif kind == "HYPERBOLOID_ONE_SHEET":
            diagonal, constant = inv2 * (1, 1, -1), -1.0
        elif kind == "HYPERBOLOID_TWO_SHEETS":
            diagonal, constant = inv2 * (1, 1, -1), 1.0
        elif kind == "ELLIPTIC_PARABOLOID":
            diagonal, linear = inv2 * (1, 1, 0), np.array([0.0, 0.0, -1.0 / c])
        else:  # HYPERBOLIC_PARABOLOID
            diagonal, linear = inv2 * (-1, 1, 0), np.array([0.0, 0.0, 1.0 / c])
        box = None if kind == "ELLIPSOID" else clip_box
        if kind != "ELLIPSOID" and clip_box is None:
            raise ValueError(f"clip_box is required for the unbounded kind {kind}")
        quadric = cls(np.diag(diagonal), linear, constant, clip_box=box)
        quadric.kind = kind
        quadric.semi_axes = np.array([a, b, c])
        return quadric

    def value(self, points):
        """F = pᵀAp + b·p + c, shape (N,)."""
        points = np.asarray(points, dtype=np.float64)
        return np.einsum("ij,jk,ik->i", points, self.A, points) + points @ self.b + self.c

    def gradient(self, points):
        """∇F = 2Ap + b, shape (N, 3)."""
        return 2.0 * np.asarray(points, dtype=np.float64) @ self.A + self.b

    def _in_box(self, points):
        if self.clip_box is None:
            return np.ones(points.shape[0], dtype=bool)
        return (np.abs(points) <= self.clip_box).all(axis=1)

    def contains(self, points):
        """(N,) bool: F ≤ 0 and inside the clip box (both closed)."""
        points = np.asarray(points, dtype=np.float64)
        return (self.value(points) <= 0.0) & self._in_box(points)

    def bounds(self):
        if self.clip_box is not None:
            return -self.clip_box, self.clip_box.copy()
        # A positive- (or negative-) definite A with a non-empty set is an ellipsoid:
        # (p − p₀)ᵀA(p − p₀) = k, whose extent along axis i is √(k·(A⁻¹)ᵢᵢ).
        eigenvalues = np.linalg.eigvalsh(self.A)
        if np.all(eigenvalues > 0) or np.all(eigenvalues < 0):
            inverse = np.linalg.inv(self.A)
            centre = -0.5 * inverse @ self.b
            k = -(self.c + 0.5 * self.b @ centre)
            if k / eigenvalues[0] >= 0:
                half = np.sqrt(np.maximum(k * np.diag(inverse), 0.0))
                return centre - half, centre + half
        return np.full(3, -np.inf), np.full(3, np.inf)

    def _candidates(self, rays):
        o, d = rays.origins, rays.directions
        Ad = d @ self.A
        a = np.einsum("ij,ij->i", Ad, d)
        half_b = np.einsum("ij,ij->i", Ad, o) + 0.5 * (d @ self.b)
        c = self.value(o)
        discriminant = difference_of_products(half_b, half_b, a, c)
        roots = solve_quadratic(a, half_b, c, discriminant=discriminant)
        if self.clip_box is not None:
            with np.errstate(invalid="ignore"):
                for column in range(2):
                    points = o + roots[:, column:column + 1] * d
                    roots[~self._in_box(points), column] = np.nan
        return roots, np.zeros(2, dtype=np.int64)

    def _normal(self, points, part):
        return unit(self.gradient(points))

    def _uv(self, points, part):
        return np.full((points.shape[0], 2), np.nan)

    def _part_residual(self, points, part):
        magnitude = np.abs(points)
        scale = (np.einsum("ij,jk,ik->i", magnitude, np.abs(self.A), magnitude)
                 + magnitude @ np.abs(self.b) + abs(self.c))
        return self.value(points), scale, self.gradient(points)
