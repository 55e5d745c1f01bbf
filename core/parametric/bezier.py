"""Bicubic Bézier patches P(u, v) = Σᵢ Σⱼ Bᵢ(u) Bⱼ(v) Cᵢⱼ, one or a set (the Utah teapot)."""

import numpy as np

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
        along_u = np.einsum("mi,mijk->mjk", bu, control)
        along_du = np.einsum("mi,mijk->mjk", du, control)
    return (np.einsum("mj,mjk->mk", bv, along_u), np.einsum("mj,mjk->mk", bv, along_du),
            np.einsum("mj,mjk->mk", dv, along_u), np.einsum("mj,mjk->mk", dv, along_du))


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

    def __init__(self, control_points, *, residual_tolerance=None, max_iterations=None,
                 seed_resolution=None):
        self.control_points = finite_array("control_points", control_points, (4, 4, 3))
        self._set_accuracy(residual_tolerance, max_iterations, seed_resolution)

    def __repr__(self):
        return f"BezierPatch(control_points={self.control_points.tolist()!r})"

    def _evaluate(self, u, v, part=None):
        shape, u, v = _flat(u, v)
        point, p_u, p_v, _ = _patch_sums(self.control_points, u, v)
        return (point.reshape(shape + (3,)), p_u.reshape(shape + (3,)),
                p_v.reshape(shape + (3,)))

    def mixed_partial(self, u, v):
        shape, u, v = _flat(u, v)
        return _patch_sums(self.control_points, u, v)[3].reshape(shape + (3,))

    def bounds(self):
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

    def __init__(self, control_points, *, residual_tolerance=None, max_iterations=None,
                 seed_resolution=None):
        array = np.asarray(control_points, dtype=np.float64)
        if array.ndim != 4 or array.shape[1:] != (4, 4, 3) or array.shape[0] < 1:
            raise ValueError(f"control_points must have shape (n, 4, 4, 3) with n >= 1, "
                             f"got {np.shape(control_points)}")
        self.control_points = finite_array("control_points", array, array.shape)
        self._part_count = array.shape[0]
        self.parts = tuple(f"patch {i}" for i in range(array.shape[0]))
        self._set_accuracy(residual_tolerance, max_iterations, seed_resolution)

    @classmethod
    def teapot(cls, **accuracy):
        """Newell's Utah teapot, 32 patches (``core.parametric.teapot``), Z up, 3.15 tall."""
        from .teapot import teapot_control_points
        return cls(teapot_control_points(), **accuracy)

    def __repr__(self):
        return f"BezierPatches(<{self._part_count} patches>)"

    @property
    def patches(self):
        return [BezierPatch(c) for c in self.control_points]

    def _sums(self, u, v, part):
        u, v, part = np.broadcast_arrays(np.asarray(u, dtype=np.float64),
                                         np.asarray(v, dtype=np.float64),
                                         np.asarray(0 if part is None else part))
        index = part.ravel().astype(np.int64)
        if index.size and (index.min() < 0 or index.max() >= self._part_count):
            raise ValueError(f"part must be a patch index in [0, {self._part_count}), "
                             f"got values in [{index.min()}, {index.max()}]")
        sums = _patch_sums(self.control_points[index], u.ravel(), v.ravel())
        return [s.reshape(u.shape + (3,)) for s in sums]

    def _evaluate(self, u, v, part):
        return tuple(self._sums(u, v, part)[:3])

    def _partials_at(self, u, v, part):
        return tuple(self._sums(u, v, part)[1:3])

    def _mixed_at(self, u, v, part):
        return self._sums(u, v, part)[3]

    def _singular_normal_at(self, u, v, part):
        return self._edge_limit_normal(u, v, part)

    def point(self, u, v, part=0):
        return self._sums(u, v, part)[0]

    def partials(self, u, v, part=0):
        return tuple(self._sums(u, v, part)[1:3])

    def mixed_partial(self, u, v, part=0):
        return self._sums(u, v, part)[3]

    def normal(self, u, v, part=0):
        return self._normal_at(u, v, part)

    def bounds(self):
        flat = self.control_points.reshape(-1, 3)
        return flat.min(axis=0), flat.max(axis=0)
