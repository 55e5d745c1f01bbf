"""General quadrics xᵀAx + b·x + c = 0, optionally clipped to a box; named canonical kinds."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..solvers import difference_of_products, solve_quadratic, solve_quadratic_textbook
from ..tolerances import KERNEL_PRECISIONS, QUADRATIC_FORMULAS
from ..validation import finite_array, positive
from .base import ImplicitSurface, choice, nearest_candidate, unit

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

# Proper rotations re-framing a canonical quadric (old canonical coordinates from new ones).
# A quarter turn about z, p = (y', −x', z'), maps the kind with semi-axes (b, a, c) onto the kind
# with (a, b, c); a half turn about the line x = y, p = (y', x', −z'), maps the saddle
# z/c − x²/b² + y²/a² onto minus the saddle z/c − x²/a² + y²/b².
_QUARTER_TURN_Z = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
_HALF_TURN_XY = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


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
    formula : {"stable", "textbook"}
        Accuracy choice (docs/accuracy.md): ``"stable"`` (default) is described below;
        ``"textbook"`` forms b'² − a·c plainly and the roots as (−b' ± √Δ')/a.
    precision : {"float64", "float32"}
        The precision the roots are found in (points, normals and error bounds are float64).

    Notes
    -----
    The ray's quadratic has a = dᵀAd, b' = dᵀAo + b·d/2, c = F(o); its discriminant b'² − a·c is
    formed as an exact difference of products, and the roots in the stable Numerical-Recipes
    form. The normal is ∇F/|∇F| = (2Ap + b)/|2Ap + b|.
    """

    def __init__(
        self,
        A: ArrayLike,
        b: ArrayLike = (0.0, 0.0, 0.0),
        c: float = 0.0,
        clip_box: ArrayLike | None = None,
        *,
        formula: str = QUADRATIC_FORMULAS[0],
        precision: str = KERNEL_PRECISIONS[0],
    ) -> None:
        self.formula = choice("formula", formula, QUADRATIC_FORMULAS)
        self.precision = choice("precision", precision, KERNEL_PRECISIONS)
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

    @property
    def closed(self) -> bool:
        """Whether the quadric bounds a solid (a CSG operand).

        True for a non-empty ellipsoid that its clip box, if any, leaves whole. Other quadrics
        are open surfaces cut by the box.
        """
        cached = self.__dict__.get("_closed")
        if cached is None:
            eigenvalues = np.linalg.eigvalsh(self.A)
            cached = False
            if np.all(eigenvalues > 0.0):
                centre = -0.5 * np.linalg.solve(self.A, self.b)
                level = float(centre @ self.A @ centre - self.c)
                if level > 0.0:
                    half = np.sqrt(level * np.diag(np.linalg.inv(self.A)))
                    cached = bool(
                        self.clip_box is None or np.all(np.abs(centre) + half < self.clip_box)
                    )
            self.__dict__["_closed"] = cached
        return cached

    def __repr__(self):
        if self.kind is not None:
            semi_axes = tuple(map(float, self.semi_axes))
            clip_box = None if self.clip_box is None else tuple(map(float, self.clip_box))
            return (
                f"Quadric.from_kind({self.kind!r}, semi_axes={semi_axes!r}, clip_box={clip_box!r})"
            )
        return f"Quadric(A={self.A.tolist()!r}, b={self.b.tolist()!r}, c={self.c!r})"

    @classmethod
    def from_kind(
        cls,
        kind: str,
        semi_axes: ArrayLike = (1.0, 1.0, 1.0),
        clip_box: ArrayLike = (1.0, 1.0, 1.0),
        **options: Any,
    ) -> Quadric:
        """A canonical quadric (see ``KINDS``) with positive semi-axes (a, b, c).

        The ellipsoid is bounded and ignores ``clip_box`` (pass None); the other kinds are
        unbounded and are clipped to ``clip_box`` half-extents. ``options`` are the accuracy
        choices of the constructor (``formula``, ``precision``).
        """
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
        # strict=False keeps today's behaviour: semi_axes has no length check of its own (fewer
        # than three fail the unpacking, extra ones are ignored).
        a, b, c = (positive(name, value) for name, value in zip("abc", semi_axes, strict=False))
        with np.errstate(over="ignore", divide="ignore", under="ignore"):
            inv2 = 1.0 / np.array([a, b, c]) ** 2
        if not (np.isfinite(inv2).all() and (inv2 > 0.0).all()):
            raise ValueError(
                f"semi_axes {semi_axes!r} give coefficients 1/a² beyond float64's "
                f"range: make a unit quadric and scale it with an Instance"
            )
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
        quadric = cls(np.diag(diagonal), linear, constant, clip_box=box, **options)
        quadric.kind = kind
        quadric.semi_axes = np.array([a, b, c])
        return quadric

    @classmethod
    def from_coefficients(
        cls,
        A: ArrayLike,
        b: ArrayLike = (0.0, 0.0, 0.0),
        c: float = 0.0,
        clip_box: ArrayLike = (1.0, 1.0, 1.0),
        relative_zero: float | None = None,
    ) -> Quadric:
        """A general quadric, classified and placed: an ``Instance`` of a canonical kind.

        The quadric is named by ``classify_quadric``; its clip box (half-extents) is aligned with
        the quadric's principal axes and centred on its centre (the vertex of a paraboloid), so
        the result can be tessellated. ``relative_zero`` is passed to ``classify_quadric`` (raise
        it for coefficients that went through float32, e.g. Blender properties). Raises
        ``ValueError`` for empty or degenerate quadrics.
        """
        from ..scene import Instance

        kind, semi_axes, local_from_canonical = classify_quadric(A, b, c, relative_zero)
        canonical = cls.from_kind(kind, semi_axes, None if kind == "ELLIPSOID" else clip_box)
        return Instance(canonical, local_from_canonical, name=kind.lower())

    def value(self, points: ArrayLike) -> np.ndarray:
        """F = pᵀAp + b·p + c, shape (N,)."""
        points = np.asarray(points, dtype=np.float64)
        return np.einsum("ij,ij->i", points @ self.A, points) + points @ self.b + self.c

    def gradient(self, points: ArrayLike) -> np.ndarray:
        """∇F = 2Ap + b, shape (N, 3)."""
        return 2.0 * np.asarray(points, dtype=np.float64) @ self.A + self.b

    def _in_box(self, points):
        if self.clip_box is None:
            return np.ones(points.shape[0], dtype=bool)
        return (np.abs(points) <= self.clip_box).all(axis=1)

    def contains(self, points: ArrayLike) -> np.ndarray:
        """(N,) bool: F ≤ 0 and inside the clip box (both closed)."""
        points = np.asarray(points, dtype=np.float64)
        return (self.value(points) <= 0.0) & self._in_box(points)

    def _lengths(self):
        lengths = []
        for values in (self.clip_box, self.semi_axes):
            if values is not None:
                lengths.extend(values)
        # A general quadric's own length: where its constant balances its quadratic part.
        scale = float(np.abs(self.A).max())
        if self.c != 0.0 and scale > 0.0:
            lengths.append(np.sqrt(abs(self.c)) / np.sqrt(scale))
        return lengths

    def _scaled(self, exponent):
        # F'(y) = F(y·2^−k)·2^(2k−m): A·2^−m, b·2^(k−m), c·2^(2k−m), exact powers of two; m
        # brings the largest coefficient of A (else of b) to about 1, so that the ray's
        # quadratic a·t² + 2b·t + c cannot overflow where F's own coefficients would.
        lead = np.abs(self.A).max() or np.abs(self.b).max()
        m = int(np.frexp(lead)[1])
        quadric = Quadric(
            np.ldexp(self.A, -m),
            np.ldexp(self.b, exponent - m),
            np.ldexp(self.c, 2 * exponent - m),
            None if self.clip_box is None else np.ldexp(self.clip_box, exponent),
            formula=self.formula,
            precision=self.precision,
        )
        quadric.kind = self.kind
        quadric.semi_axes = None if self.semi_axes is None else np.ldexp(self.semi_axes, exponent)
        return quadric

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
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
        return self._roots(rays, sort=True)

    def _nearest(self, rays):
        # The nearest root in range needs no sorted roots.
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            t, part = self._roots(rays, sort=False)
        return (*nearest_candidate(t, part, rays.t_min, rays.t_max), None)

    def _roots(self, rays, sort):
        """``_candidates``: t (N, 2), ascending if ``sort`` (else t₀, t₁ as found)."""
        o, d = rays.origins, rays.directions
        A, b, c0 = self.A, self.b, self.c
        if self.precision == "float32":
            o32, d32 = o.astype(np.float32), d.astype(np.float32)
            A, b, c0 = A.astype(np.float32), b.astype(np.float32), np.float32(c0)
        else:
            o32, d32 = o, d
        Ad = d32 @ A
        a = np.einsum("ij,ij->i", Ad, d32)
        half_b = np.einsum("ij,ij->i", Ad, o32) + 0.5 * (d32 @ b)
        c = np.einsum("ij,ij->i", o32 @ A, o32) + o32 @ b + c0
        if self.formula == "textbook":
            roots = solve_quadratic_textbook(a, half_b, c)
        else:
            discriminant = difference_of_products(half_b, half_b, a, c)
            roots = solve_quadratic(a, half_b, c, discriminant=discriminant, sort=sort)
        roots = roots.astype(np.float64)
        if self.clip_box is not None:
            # Keep the roots whose point o + t·d lies in the box (faces included), tested one
            # coordinate at a time.
            inside = np.empty(len(roots), dtype=bool)
            with np.errstate(invalid="ignore"):
                for column in range(2):
                    t = roots[:, column]
                    inside[:] = True
                    for axis, half in enumerate(self.clip_box):
                        coordinate = d[:, axis] * t
                        coordinate += o[:, axis]
                        inside &= np.abs(coordinate, out=coordinate) <= half
                    t[~inside] = np.nan
        return roots, np.zeros(2, dtype=np.int64)

    def _normal(self, points, part):
        return unit(self.gradient(points))

    def _uv(self, points, part):
        return np.full((points.shape[0], 2), np.nan)

    def _ray_curvature(self, points, unit_directions, part):
        return np.einsum("ij,ij->i", unit_directions @ self.A, unit_directions)  # d̂ᵀAd̂

    def _part_residual(self, points, part):
        magnitude = np.abs(points)
        scale = (
            np.einsum("ij,ij->i", magnitude @ np.abs(self.A), magnitude)
            + magnitude @ np.abs(self.b)
            + abs(self.c)
        )
        A_points = points @ self.A
        value = np.einsum("ij,ij->i", A_points, points) + points @ self.b + self.c
        return value, scale, 2.0 * A_points + self.b


def classify_quadric(A, b=(0.0, 0.0, 0.0), c=0.0, relative_zero=None):
    """Name a general quadric: its canonical kind, semi-axes and the rigid map placing it.

    Diagonalise the symmetric part A = QΛQᵀ, complete the squares of the non-zero eigenvalues
    and read the kind off the signs (Hilbert and Cohn-Vossen, *Geometry and the Imagination*
    §1.3 classify the real quadrics this way).

    Parameters
    ----------
    A : (3, 3) float
    b : (3,) float
    c : float
    relative_zero : float, optional
        Eigenvalues below this fraction of the largest one count as zero; defaults to
        ``tolerances.QUADRIC_RELATIVE_ZERO``.

    Returns
    -------
    kind : str
        A key of ``KINDS``.
    semi_axes : (3,) float
    local_from_canonical : (4, 4) float
        A proper rigid map (rotation and translation) that carries the zero set of
        ``Quadric.from_kind(kind, semi_axes)`` onto that of ``Quadric(A, b, c)``. Canonical z is
        the axis of a hyperboloid or paraboloid and x its longer transverse semi-axis. The kind
        keeps its own orientation (F < 0 on the solid side), whatever the overall sign of the
        given coefficients; the saddle, which has no solid side, is oriented by them (its normal
        is +∇F/|∇F|).

    Raises
    ------
    ValueError
        For empty, degenerate (cones, cylinders, plane pairs) or planar quadrics, naming which.
    """
    zero = _relative_zero(relative_zero)
    A = finite_array("A", A, (3, 3))
    A = 0.5 * (A + A.T)
    b = finite_array("b", b, (3,))
    c = float(finite_array("c", c, ()))
    eigenvalues, Q = np.linalg.eigh(A)
    scale = np.abs(eigenvalues).max()
    if scale == 0.0:
        raise ValueError("A is zero: the quadric is a plane, not a quadric surface")
    nonzero = np.abs(eigenvalues) > zero * scale
    b_eigen = Q.T @ b
    # Complete the squares: y_i → y_i + b_i / (2 λ_i) for the non-zero eigenvalues.
    centre_eigen = np.where(nonzero, -b_eigen / np.where(nonzero, 2.0 * eigenvalues, 1.0), 0.0)
    constant = c + float(np.sum(np.where(nonzero, b_eigen * centre_eigen, 0.0)) / 2.0)
    kind, order, semi, flip_z = _named_kind(
        eigenvalues, nonzero, b_eigen, centre_eigen, constant, zero, scale
    )
    semi, local_from_canonical = _canonical_frame(
        kind, Q, order, flip_z, semi, Q @ centre_eigen, A, b
    )
    return kind, semi, local_from_canonical


def _named_kind(eigenvalues, nonzero, b_eigen, centre_eigen, constant, zero, scale):
    """The kind of a quadric in its eigenbasis, after completing the squares.

    Three non-zero eigenvalues (above ``zero`` times the largest, ``scale``) make a central quadric
    (``_central_kind``), two with a remaining linear term a paraboloid (``_paraboloid_kind``).

    Returns
    -------
    kind, order, semi, flip_z
        As ``_central_kind`` and ``_paraboloid_kind`` give them.

    Raises
    ------
    ValueError
        For a cone (a vanishing constant) or a degenerate quadric, naming which.
    """
    linear = np.where(nonzero, 0.0, b_eigen)
    count = int(nonzero.sum())
    size = max(1.0, float(np.abs(centre_eigen).max()))
    if count == 3:
        if abs(constant) <= zero * scale * size * size:
            raise ValueError(
                "the quadric is a cone (degenerate, F has a singular point): use the Cone primitive"
            )
        return _central_kind(eigenvalues, constant)
    if (
        count == 2
        and abs(linear).max() > zero * float(np.linalg.norm(b_eigen))
        and abs(linear).max() > 0.0
    ):
        return _paraboloid_kind(eigenvalues, nonzero, linear, constant, centre_eigen)
    raise ValueError(
        "the quadric is degenerate (a cylinder, a plane pair or a parabolic "
        "cylinder): only ellipsoids, hyperboloids and paraboloids are supported"
    )


def _relative_zero(relative_zero):
    """``classify_quadric``'s eigenvalue threshold: the option, checked, or the default."""
    from ..tolerances import QUADRIC_RELATIVE_ZERO

    if relative_zero is None:
        return QUADRIC_RELATIVE_ZERO
    from ..validation import positive

    zero = positive("relative_zero", relative_zero)
    if not zero < 1.0:
        raise ValueError(
            f"relative_zero must be below 1 (a fraction of the largest "
            f"eigenvalue), got {relative_zero!r}"
        )
    return zero


def _central_kind(eigenvalues, constant):
    """Kind of a central quadric Σ λ_i y_i² + k = 0 (k ≠ 0) from the signs of λ_i / −k.

    Returns
    -------
    kind : str
    order : list of int
        The eigen axes that become canonical x, y, z (z the axis of a hyperboloid).
    semi : (3,) float
        Semi-axes per eigen axis (not yet in ``order``).
    flip_z : bool
        Always False (the canonical z keeps the eigenvector's sign).
    """
    ratios = eigenvalues / -constant  # Σ ratios_i · y_i² = 1
    positive_axes = np.flatnonzero(ratios > 0)
    negative_axes = np.flatnonzero(ratios < 0)
    semi = 1.0 / np.sqrt(np.abs(ratios))
    if len(positive_axes) == 3:
        kind, order = "ELLIPSOID", [0, 1, 2]
    elif len(positive_axes) == 2:
        kind, order = "HYPERBOLOID_ONE_SHEET", [*positive_axes, *negative_axes]
    elif len(positive_axes) == 1:
        kind, order = "HYPERBOLOID_TWO_SHEETS", [*negative_axes, *positive_axes]
    else:
        raise ValueError("the quadric has no real points (an imaginary ellipsoid)")
    return kind, order, semi, False


def _paraboloid_kind(eigenvalues, nonzero, linear, constant, centre_eigen):
    """Kind of λ₁y₁² + λ₂y₂² + slope·y₃ + k = 0 (one zero eigenvalue, slope ≠ 0).

    Moves ``centre_eigen`` (3,) along the zero eigenvalue's axis to the vertex (in place), and
    returns (kind, order, semi, flip_z) as :func:`_central_kind` does; ``flip_z`` turns an
    elliptic paraboloid opening toward −y₃ so that canonical z is its axis.
    """
    axis = int(np.flatnonzero(~nonzero)[0])
    slope = linear[axis]  # λ₁y₁² + λ₂y₂² + slope·y₃ + k = 0
    centre_eigen[axis] = -constant / slope
    others = [i for i in range(3) if i != axis]
    curvature = -eigenvalues[others] / slope  # y₃ = Σ curvature_i · y_i²
    semi = np.empty(3)
    semi[axis] = 1.0
    if curvature[0] * curvature[1] > 0:
        semi[others] = 1.0 / np.sqrt(np.abs(curvature))
        return "ELLIPTIC_PARABOLOID", [*others, axis], semi, bool(curvature[0] < 0)
    # Canonical z/c = x²/a² − y²/b²: x on the positive-curvature axis.
    pos, neg = others if curvature[0] > 0 else others[::-1]
    semi[[pos, neg]] = 1.0 / np.sqrt(np.abs(curvature[[others.index(pos), others.index(neg)]]))
    return "HYPERBOLIC_PARABOLOID", [pos, neg, axis], semi, False


def _canonical_frame(kind, Q, order, flip_z, semi, centre, A, b):
    """(semi_axes (3,), local_from_canonical (4, 4)): the right-handed frame of a classified kind.

    Canonical axes (x, y, z) are the eigenvectors ``Q[:, order]``; the choices the
    eigen-decomposition leaves to chance (eigenvector order and signs, the overall sign of F)
    are fixed so that the clip box and the normals depend on the surface alone.
    """
    # Canonical axes (x, y, z) are the eigenvectors in ``order``; make the frame right-handed.
    rotation = Q[:, order]
    if flip_z:
        rotation[:, 2] *= -1.0
        rotation[:, 1] *= -1.0
    if np.linalg.det(rotation) < 0:
        rotation[:, 0] *= -1.0
    semi = semi[order]
    # Fix the choices the eigen-decomposition leaves to chance (eigenvector order and signs,
    # the overall sign of F), so the clip box and the normals depend on the surface alone:
    if kind in ("HYPERBOLOID_ONE_SHEET", "HYPERBOLOID_TWO_SHEETS", "ELLIPTIC_PARABOLOID"):
        # canonical x along the longer transverse semi-axis (a quarter turn about z swaps them);
        if semi[0] < semi[1]:
            rotation = rotation @ _QUARTER_TURN_Z
            semi = semi[[1, 0, 2]]
    elif kind == "HYPERBOLIC_PARABOLOID" and (2.0 * A @ centre + b) @ rotation[:, 2] < 0.0:
        # the saddle has no solid side: its normal is +∇F of the given coefficients. −F_kind is
        # again a saddle, with a and b swapped, turned half a turn about the line x = y.
        rotation = rotation @ _HALF_TURN_XY
        semi = semi[[1, 0, 2]]
    local_from_canonical = np.eye(4)
    local_from_canonical[:3, :3] = rotation
    local_from_canonical[:3, 3] = centre
    return semi, local_from_canonical
