"""Affine maps between frames: points, vectors and normals (covectors)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .tolerances import AFFINE_MAX_CONDITION


def map_rows(linear, vectors, translation=None):
    """``vectors @ linear.T (+ translation)`` for (N, 3) rows, one column at a time.

    The same sums as the matrix product, in the same order (x·m₀ + y·m₁ + z·m₂ + t), without
    NumPy's generic small-matrix product, which is 5–10× slower for an (N, 3) by (3, 3) product
    than these nine fused column operations (measured here: 13–35 ms against 2.3 ms for 100k
    rows).

    Parameters
    ----------
    linear : (3, 3) float, or (N, 3, 3) float for one matrix per row
    vectors : (N, 3) float
    translation : (3,) or (N, 3) float, optional

    Returns
    -------
    (N, 3) float
    """
    vectors = np.asarray(vectors, dtype=np.float64)
    # Column-major output: each column written (and later read by the kernels) contiguously.
    out = np.empty(vectors.shape, order="F")
    x, y, z = vectors[:, 0], vectors[:, 1], vectors[:, 2]
    per_row = np.ndim(linear) == 3
    for i in range(3):
        row = linear[:, i] if per_row else linear[i]
        m0, m1, m2 = (row[:, 0], row[:, 1], row[:, 2]) if per_row else (row[0], row[1], row[2])
        column = out[:, i]
        np.multiply(x, m0, out=column)
        column += y * m1
        column += z * m2
        if translation is not None:
            column += translation[..., i]
    return out


class Affine:
    """A 4×4 affine map, typically ``world_from_local``.

    Points map by the full matrix, vectors (ray directions) by its 3×3 linear part M, and normals
    by the inverse transpose M⁻ᵀ, because normals are covectors: they must stay orthogonal to
    tangents, which M carries (Barr 1984; PBRT-v4 §3.10.3). The inverse is computed once here,
    never per ray.

    Parameters
    ----------
    matrix : (4, 4) float
        Finite, with last row (0, 0, 0, 1) and an invertible linear part (condition number below
        ``tolerances.AFFINE_MAX_CONDITION``).

    Raises
    ------
    ValueError
        On a wrong shape, NaN/inf entries, a projective last row or a singular linear part.
    """

    def __init__(self, matrix: ArrayLike, _inverse: np.ndarray | None = None) -> None:
        from .validation import _float_array

        matrix = _float_array("matrix", matrix, "a 4x4 array")
        if matrix.shape != (4, 4):
            raise ValueError(f"matrix must have shape (4, 4), got {matrix.shape}")
        if not np.isfinite(matrix).all():
            raise ValueError("matrix has NaN or infinite entries")
        if not np.array_equal(matrix[3], [0.0, 0.0, 0.0, 1.0]):
            raise ValueError(f"matrix must be affine (last row 0 0 0 1), got last row {matrix[3]}")
        linear = matrix[:3, :3]
        if _inverse is None:
            condition = np.linalg.cond(linear)
            if not np.isfinite(condition) or condition > AFFINE_MAX_CONDITION:
                raise ValueError(
                    f"matrix is singular or nearly so (condition number {condition:.3g} of its "
                    f"3x3 part exceeds {AFFINE_MAX_CONDITION:.3g}): a zero or degenerate scale "
                    f"cannot be inverted"
                )
            _inverse = np.linalg.inv(matrix)
        self.matrix = matrix
        self._inverse_matrix = _inverse
        self.linear = linear
        self.translation = matrix[:3, 3]
        #: Inverse transpose of the linear part, the map of normals, times a power of two that
        #: brings its largest entry into [½, 1): normals are renormalised after the map, so the
        #: exact rescale changes no result, and a placement scaled by 1e-300 (M⁻ᵀ ~ 1e300)
        #: cannot overflow their squares.
        normal_matrix = _inverse[:3, :3].T
        exponent = int(np.frexp(np.abs(normal_matrix).max())[1])
        self.normal_matrix = np.ldexp(normal_matrix, -exponent)
        # det(M) from the scaled matrix: a scale of 1e300 must not overflow (only its sign and
        # size matter to callers; ±inf beyond float range, without a warning).
        exponent = int(np.frexp(np.abs(linear).max())[1])
        sign, log_scaled = np.linalg.slogdet(np.ldexp(linear, -exponent))
        with np.errstate(over="ignore", under="ignore"):
            self.determinant = float(sign * np.exp(log_scaled + 3 * exponent * np.log(2.0)))

    @classmethod
    def identity(cls) -> Affine:
        """The identity map, (4, 4) ``np.eye(4)``, with its inverse known exactly."""
        return cls(np.eye(4), _inverse=np.eye(4))

    def inverse(self) -> Affine:
        """The inverse map (``local_from_world`` for a ``world_from_local``)."""
        return Affine(self._inverse_matrix, _inverse=self.matrix)

    def __matmul__(self, other: Affine) -> Affine:
        """Composition: ``(a @ b).apply_points(p) == a.apply_points(b.apply_points(p))``."""
        return Affine(
            self.matrix @ other.matrix, _inverse=other._inverse_matrix @ self._inverse_matrix
        )

    def apply_points(self, points: ArrayLike) -> np.ndarray:
        """Map (N, 3) points: M·p + translation."""
        return map_rows(self.linear, points, self.translation)

    def apply_vectors(self, vectors: ArrayLike) -> np.ndarray:
        """Map (N, 3) vectors (directions, tangents): M·v, lengths not renormalised."""
        return map_rows(self.linear, vectors)

    def apply_normals(self, normals: ArrayLike) -> np.ndarray:
        """Map (N, 3) normals by M⁻ᵀ and renormalise to unit length.

        Outward normals stay outward, also under mirrors (det < 0): the covector map preserves
        the sign of n·v for every vector v mapped by M.
        """
        mapped = map_rows(self.normal_matrix, normals)
        return mapped / np.linalg.norm(mapped, axis=1, keepdims=True)

    def scale_bound(self) -> float:
        """Largest stretch factor ‖M‖₂ of the linear part (bounds how far errors grow)."""
        return float(np.linalg.norm(self.linear, 2))
