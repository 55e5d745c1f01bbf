"""Bicubic Bézier patches P(u, v) = Σᵢ Σⱼ Bᵢ(u) Bⱼ(v) Cᵢⱼ, one or a set (the Utah teapot)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..validation import finite_array
from .base import ParametricSurface


def bernstein(t):
    """Cubic Bernstein basis and its derivative at t, each (..., 4)."""
    t = np.asarray(t, dtype=np.float64)
    s = 1.0 - t
    basis = np.stack([s * s * s, 3.0 * t * s * s, 3.0 * t * t * s, t * t * t], axis=-1)
    slope = 3.0 * np.stack([-s * s, s * s - 2.0 * t * s, 2.0 * t * s - t * t, t * t], axis=-1)
    return basis, slope


def _patch_sums(control, u, v):
    """P, P_u, P_v, P_uv for (M,) parameters; control (4, 4, 3) or (M, 4, 4, 3)."""
    bu, du = bernstein(u)
    bv, dv = bernstein(v)
    # Contract u first (a matrix product for a single patch), then v: two-operand sums only,
    # many times faster than a three-operand einsum.
    if control.ndim == 3:
        along_u = (bu @ control.reshape(4, 12)).reshape(-1, 4, 3)
        along_du = (du @ control.reshape(4, 12)).reshape(-1, 4, 3)
    else:
        flat = control.reshape(-1, 4, 12)
        along_u = np.matmul(bu[:, None, :], flat).reshape(-1, 4, 3)
        along_du = np.matmul(du[:, None, :], flat).reshape(-1, 4, 3)
    bv, dv = bv[:, None, :], dv[:, None, :]
    return (
        np.matmul(bv, along_u)[:, 0],
        np.matmul(bv, along_du)[:, 0],
        np.matmul(dv, along_u)[:, 0],
        np.matmul(dv, along_du)[:, 0],
    )


def grouped_patch_sums(controls, part, u, v):
    """P, P_u, P_v, P_uv of patches ``controls`` (n, 4, 12) at (M,) parameters of ``part``.

    The Bernstein bases are computed once for all points, then contracted patch by patch on
    the points sorted by patch: the same operations per point as ``_patch_sums`` of that
    patch, so the same values bit for bit. Each result (M, 3), in the order of the points.
    """
    order = np.argsort(part, kind="stable")
    counts = np.bincount(part, minlength=controls.shape[0])
    ends = np.cumsum(counts)
    bu, du = bernstein(u[order])
    bv, dv = bernstein(v[order])
    along_u = np.empty((part.size, 12))
    along_du = np.empty((part.size, 12))
    for patch in np.flatnonzero(counts):
        rows = slice(ends[patch] - counts[patch], ends[patch])
        along_u[rows] = bu[rows] @ controls[patch]
        along_du[rows] = du[rows] @ controls[patch]
    along_u = along_u.reshape(-1, 4, 3)
    along_du = along_du.reshape(-1, 4, 3)
    bv, dv = bv[:, None, :], dv[:, None, :]
    sums = (
        np.matmul(bv, along_u)[:, 0],
        np.matmul(bv, along_du)[:, 0],
        np.matmul(dv, along_u)[:, 0],
        np.matmul(dv, along_du)[:, 0],
    )
    out = []
    for value in sums:
        target = np.empty_like(value)
        target[order] = value
        out.append(target)
    return out


def restriction_matrix(a, b):
    """(M, 4, 4) matrices from a cubic's control points on [0, 1] to those on [a, b].

    ``a`` and ``b`` are (M,); each matrix gives the control points of the restriction.

    Row k is the blossom f(a, …, a, b, …, b) with 3 − k a's and k b's (Ramshaw's polar form;
    de Casteljau's algorithm with a different parameter per level): the coefficient of cᵢ in
    f(t₁, t₂, t₃) is the sum, over the i-element subsets of {t₁, t₂, t₃}, of the product of
    the chosen t's and of (1 − t) for the others.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    p, q = 1.0 - a, 1.0 - b
    rows = [
        [p * p * p, 3.0 * a * p * p, 3.0 * a * a * p, a * a * a],
        [p * p * q, 2.0 * a * p * q + p * p * b, a * a * q + 2.0 * a * p * b, a * a * b],
        [p * q * q, a * q * q + 2.0 * p * b * q, 2.0 * a * b * q + p * b * b, a * b * b],
        [q * q * q, 3.0 * b * q * q, 3.0 * b * b * q, b * b * b],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def sub_patches(control, u0, u1, v0, v1):
    """Control points (M, 4, 4, 3) of the pieces [u0, u1] × [v0, v1] of patches ``control``.

    ``control`` is (4, 4, 3) or (M, 4, 4, 3); the convex hull of each result contains its piece.
    """
    mu, mv = restriction_matrix(u0, u1), restriction_matrix(v0, v1)
    m = mu.shape[0]
    flat = np.broadcast_to(control.reshape(-1, 4, 12), (m, 4, 12))
    along_u = np.matmul(mu, flat).reshape(m, 4, 4, 3)  # rows restricted in u
    return np.matmul(mv[:, None], along_u)  # then columns in v


def sampled_partials(pieces, u0, u1, v0, v1, samples):
    """∂P/∂u, ∂P/∂v of pieces (M, 4, 4, 3) on a samples × samples grid of each, (M, S², 3)."""
    basis, slope = bernstein(np.linspace(0.0, 1.0, samples))
    m = pieces.shape[0]
    flat = pieces.reshape(m, 4, 12)
    d_u = np.matmul(slope, flat).reshape(m, samples, 4, 3)  # (M, S, 4, 3) over v's index
    p_u = np.matmul(basis[None, None], d_u) / (u1 - u0)[:, None, None, None]
    along = np.matmul(basis, flat).reshape(m, samples, 4, 3)
    p_v = np.matmul(slope[None, None], along) / (v1 - v0)[:, None, None, None]
    return p_u.reshape(m, samples * samples, 3), p_v.reshape(m, samples * samples, 3)


def _hull_partial_bounds(pieces, u0, u1, v0, v1):
    """Boxes of ∂P/∂u and ∂P/∂v over pieces from their control points.

    The derivative of a Bézier patch is a Bézier patch of the differences, 3(Cᵢ₊₁ⱼ − Cᵢⱼ), in the
    piece's own parameter; divided by the piece's span for the patch's parameter.
    """
    d_u = 3.0 * (pieces[:, 1:] - pieces[:, :-1]) / (u1 - u0)[:, None, None, None]
    d_v = 3.0 * (pieces[:, :, 1:] - pieces[:, :, :-1]) / (v1 - v0)[:, None, None, None]
    flat_u, flat_v = d_u.reshape(d_u.shape[0], 12, 3), d_v.reshape(d_v.shape[0], 12, 3)
    return ((flat_u.min(axis=1), flat_u.max(axis=1)), (flat_v.min(axis=1), flat_v.max(axis=1)))


def _flat(u, v):
    u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
    return u.shape, u.ravel(), v.ravel()


class BezierPatch(ParametricSurface):
    """One bicubic Bézier patch of 4×4 ``control_points`` Cᵢⱼ (i along u, j along v).

    (u, v) ∈ [0, 1]², not periodic. ∂P/∂u × ∂P/∂v gives the patch's own orientation. Where an
    edge is collapsed to a point (four equal control points in a row or column) the partial
    along it vanishes, and the normal is the limit from ``_edge_limit_normal`` with the
    analytic ∂²P/∂u∂v. Bounds are the control points' box (the convex hull property).

    Parameters
    ----------
    control_points : (4, 4, 3) float
    """

    seed_kind = "bezier"

    def __init__(
        self,
        control_points: ArrayLike,
        *,
        residual_tolerance: float | None = None,
        max_iterations: int | None = None,
        seed_resolution: tuple[int, int] | None = None,
    ) -> None:
        self.control_points = finite_array("control_points", control_points, (4, 4, 3))
        self._set_accuracy(residual_tolerance, max_iterations, seed_resolution)

    def _scaled_args(self, exponent):
        return (np.ldexp(self.control_points, exponent),)

    def __repr__(self):
        return f"BezierPatch(control_points={self.control_points.tolist()!r})"

    def _evaluate(self, u, v, part=None):
        shape, u, v = _flat(u, v)
        point, p_u, p_v, _ = _patch_sums(self.control_points, u, v)
        return (point.reshape(shape + (3,)), p_u.reshape(shape + (3,)), p_v.reshape(shape + (3,)))

    def mixed_partial(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """∂²P/∂u∂v, shape (..., 3), analytic: for the limit normal on collapsed edges."""
        shape, u, v = _flat(u, v)
        return _patch_sums(self.control_points, u, v)[3].reshape(shape + (3,))

    def _cell_hull(self, u0, u1, v0, v1, part=None):
        return sub_patches(self.control_points, u0, u1, v0, v1)

    def _partial_bounds(self, u0, u1, v0, v1, part=None):
        return _hull_partial_bounds(
            sub_patches(self.control_points, u0, u1, v0, v1), u0, u1, v0, v1
        )

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        flat = self.control_points.reshape(-1, 3)
        return flat.min(axis=0), flat.max(axis=0)


class BezierPatches(ParametricSurface):
    """A set of bicubic Bézier patches intersected together; ``Hits.part`` is the patch index.

    Every patch has the domain [0, 1]²; ``point``, ``partials``, ``normal`` and
    ``mixed_partial`` take the patch index as ``part`` (a scalar or an array broadcast with u
    and v). ``patches`` gives each as a ``BezierPatch`` (for tessellation). The seed grid is
    ``seed_resolution`` cells per patch, and one Newton run covers all patches: the nearest
    root over the patches wins, so a ray through a shared edge gets one hit.

    Parameters
    ----------
    control_points : (n, 4, 4, 3) float
        n ≥ 1 patches.
    """

    seed_kind = "bezier"

    def __init__(
        self,
        control_points: ArrayLike,
        *,
        residual_tolerance: float | None = None,
        max_iterations: int | None = None,
        seed_resolution: tuple[int, int] | None = None,
    ) -> None:
        array = np.asarray(control_points, dtype=np.float64)
        if array.ndim != 4 or array.shape[1:] != (4, 4, 3) or array.shape[0] < 1:
            raise ValueError(
                f"control_points must have shape (n, 4, 4, 3) with n >= 1, "
                f"got {np.shape(control_points)}"
            )
        self.control_points = finite_array("control_points", array, array.shape)
        self._part_count = array.shape[0]
        self.parts = tuple(f"patch {i}" for i in range(array.shape[0]))
        self._set_accuracy(residual_tolerance, max_iterations, seed_resolution)

    @classmethod
    def teapot(cls, **accuracy: Any) -> BezierPatches:
        """Newell's Utah teapot, 32 patches (``core.parametric.teapot``), Z up, 3.15 tall."""
        from .teapot import teapot_control_points

        return cls(teapot_control_points(), **accuracy)

    def _scaled_args(self, exponent):
        return (np.ldexp(self.control_points, exponent),)

    def __repr__(self):
        return f"BezierPatches(<{self._part_count} patches>)"

    @property
    def patches(self) -> list[BezierPatch]:
        """One ``BezierPatch`` per patch of the set, a list (what the tessellation meshes)."""
        return [BezierPatch(c) for c in self.control_points]

    def _sums(self, u, v, part):
        u, v, part = np.broadcast_arrays(
            np.asarray(u, dtype=np.float64),
            np.asarray(v, dtype=np.float64),
            np.asarray(0 if part is None else part),
        )
        index = part.ravel().astype(np.int64)
        if index.size and (index.min() < 0 or index.max() >= self._part_count):
            raise ValueError(
                f"part must be a patch index in [0, {self._part_count}), "
                f"got values in [{index.min()}, {index.max()}]"
            )
        sums = self._grouped_sums(index, u.ravel(), v.ravel())
        return [s.reshape(u.shape + (3,)) for s in sums]

    def _grouped_sums(self, index, u, v, mixed=True):
        """``_patch_sums`` per patch, each patch in one matrix product with its own controls.

        Gathering 48 control values per point would cost more than the sums.
        """
        if index.size < 4 * self._part_count:
            return _patch_sums(self.control_points[index], u, v)
        return grouped_patch_sums(self.control_points.reshape(self._part_count, 4, 12), index, u, v)

    def _evaluate(self, u, v, part):
        return tuple(self._sums(u, v, part)[:3])

    def _partials_at(self, u, v, part):
        return tuple(self._sums(u, v, part)[1:3])

    def _mixed_at(self, u, v, part):
        return self._sums(u, v, part)[3]

    def _singular_normal_at(self, u, v, part):
        return self._edge_limit_normal(u, v, part)

    def _cell_hull(self, u0, u1, v0, v1, part):
        control = self.control_points[np.asarray(part, dtype=np.int64)]
        return sub_patches(control, u0, u1, v0, v1)

    def _partial_bounds(self, u0, u1, v0, v1, part):
        control = self.control_points[np.asarray(part, dtype=np.int64)]
        return _hull_partial_bounds(sub_patches(control, u0, u1, v0, v1), u0, u1, v0, v1)

    def point(self, u: ArrayLike, v: ArrayLike, part: ArrayLike = 0) -> np.ndarray:
        """P(u, v) on patch ``part`` (broadcastable index arrays), shape (..., 3)."""
        return self._sums(u, v, part)[0]

    def partials(
        self, u: ArrayLike, v: ArrayLike, part: ArrayLike = 0
    ) -> tuple[np.ndarray, np.ndarray]:
        """(∂P/∂u, ∂P/∂v) on patch ``part``, each of shape (..., 3), analytic."""
        return tuple(self._sums(u, v, part)[1:3])

    def mixed_partial(self, u: ArrayLike, v: ArrayLike, part: ArrayLike = 0) -> np.ndarray:
        """∂²P/∂u∂v on patch ``part``, shape (..., 3): for the limit normal on collapsed edges."""
        return self._sums(u, v, part)[3]

    def normal(self, u: ArrayLike, v: ArrayLike, part: ArrayLike = 0) -> np.ndarray:
        """Unit normal on patch ``part``, shape (..., 3); the limit where the partials vanish."""
        return self._normal_at(u, v, part)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        flat = self.control_points.reshape(-1, 3)
        return flat.min(axis=0), flat.max(axis=0)
