"""What every implicit surface shares: nearest-hit selection, the any-hit predicate, hit errors.

A concrete surface supplies the cheap root finding (``_candidates``) and the costlier geometry of
the hits it keeps (``_normal``, ``_uv``, ``_part_residual``), the split PBRT-v4 makes between
``Intersect``/``IntersectP`` and ``InteractionFromIntersection``: ``occluded`` never computes
geometry, ``intersect`` computes it only for the rays that hit.
"""

import numpy as np

from ..rays import Hits
from ..surface import Surface
from ..tolerances import ERROR_SAFETY, POINT_ROUNDINGS, VALUE_ROUNDINGS, gamma


def choice(name, value, choices):
    """Return ``value`` if it is one of ``choices`` (an accuracy option), else raise naming it."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def _norm(vectors):
    return np.sqrt(np.einsum("ij,ij->i", vectors, vectors))


def unit(vectors):
    """Rows of ``vectors`` scaled to unit length, shape (N, 3)."""
    return vectors / _norm(vectors)[:, None]


class ImplicitSurface(Surface):
    """Base of the implicit family F(x, y, z) = 0 in the surface's local frame.

    Subclasses implement:

    ``_candidates(rays) -> (t, part)``
        t : (N, k) candidate ray parameters, NaN where there is none or the root lies outside the
        surface's bounded region; part : (k,) or (N, k) int, the part each column belongs to.
    ``_normal(points, part) -> (M, 3)`` unit outward normals at hit points.
    ``_uv(points, part) -> (M, 2)`` surface parameters (NaN where the family has none).
    ``_part_residual(points, part) -> (F, scale, gradient)``
        The defining function of each hit's part at the points, a magnitude bounding its rounding
        error as ``gamma(VALUE_ROUNDINGS) * scale``, and its gradient, for the hit error bound.
    ``value``, ``gradient``, ``contains``, ``bounds``.
    """

    #: Names of the parts, index = part id in ``Hits.part``.
    parts = ("surface",)

    #: The roots come from closed forms: t alone is far cheaper than the hit's geometry.
    cheap_nearest_t = True

    # -- queries -------------------------------------------------------------------------------
    def _valid_candidates(self, rays):
        # Overflow, underflow and 0/0 inside a kernel (subnormal directions, 1e200 origins) end
        # as NaN or inf candidates, which are misses: numerical trouble is not an error.
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            t, part = self._candidates(rays)
        part = np.broadcast_to(part, t.shape)
        with np.errstate(invalid="ignore"):
            valid = (t >= rays.t_min[:, None]) & (t < rays.t_max[:, None])
        return np.where(valid, t, np.inf), part

    def nearest_t(self, rays):
        """Ray parameter of the nearest hit in [t_min, t_max), no geometry: the cheap query.

        The root finding of :meth:`intersect` without its normals, uv or error bounds (PBRT's
        split): what a depth or object-index pass needs.

        Parameters
        ----------
        rays : Rays
            N rays in the surface's local frame.

        Returns
        -------
        t : (N,) float
            Equal to ``intersect(rays).t``: ``inf`` where there is no hit.
        """
        t, _ = self._valid_candidates(rays)
        return t.min(axis=1) if t.shape[1] else np.full(len(rays), np.inf)

    def occluded(self, rays):
        """(N,) bool: whether any hit lies in [t_min, t_max); no normals or errors are computed."""
        t, _ = self._valid_candidates(rays)
        return np.isfinite(t).any(axis=1)

    def _intersect(self, rays, fields, stats):
        """The nearest hit of each ray in [t_min, t_max), geometry only for ``fields``.

        Parameters
        ----------
        rays : Rays
            N rays in the surface's local frame.
        fields : frozenset of str
            Which of point, normal, uv and error to compute (``Surface.intersect``).
        stats : None
            The implicit family keeps no statistics.

        Returns
        -------
        Hits
            t, part (and the asked geometry) of the nearest hit; misses hold inf/NaN/−1.
        """
        count = len(rays)
        t, part = self._valid_candidates(rays)
        nearest = np.argmin(t, axis=1)
        rows = np.arange(count)
        t_hit = t[rows, nearest]
        hits = Hits.misses(count)
        hit_rows = np.flatnonzero(np.isfinite(t_hit))
        if hit_rows.size == 0:
            return hits
        t_kept = t_hit[hit_rows]
        part_kept = part[hit_rows, nearest[hit_rows]]
        origins = rays.origins[hit_rows]
        directions = rays.directions[hit_rows]
        hits.t[hit_rows] = t_kept
        if fields:
            points = origins + t_kept[:, None] * directions
            if "point" in fields:
                hits.point[hit_rows] = points
            if "normal" in fields:
                hits.normal[hit_rows] = self._normal(points, part_kept)
            if "uv" in fields:
                hits.uv[hit_rows] = self._uv(points, part_kept)
            if "error" in fields:
                hits.error[hit_rows] = self._hit_error(origins, directions, t_kept, points,
                                                       part_kept)
        hits.instance[hit_rows] = 0
        hits.part[hit_rows] = part_kept
        return hits

    # -- error bound ---------------------------------------------------------------------------
    def _hit_error(self, origins, directions, t_hit, points, part):
        """Conservative estimate of |point − exact hit| for each kept hit, shape (M,).

        Two terms (PBRT-v4 §6.8 bounds the same two effects):

        1. rounding of p = o + t·d itself: γ₃·(|o| + |t|·|d|) per coordinate;
        2. the root's own error along the ray: the exact hit lies where F = 0, at most
           V = |F(p)| + (its rounding) + |∇F|·(term 1) away in value at the exact ray point,
           i.e. V / |∇F · d̂| away in distance to first order, or the nearest root of the
           ray's quadratic F + g·s + h·s² for quadrics (``_ray_curvature``), times
           ``ERROR_SAFETY``.

        Near a grazing contact ∇F · d̂ → 0 and the root is genuinely ill-conditioned, so the
        estimate grows; it is capped by the size of the surface's bounds (the exact hit lies in
        them), never reported as a falsely small number.
        """
        speed = _norm(directions)
        rounding = gamma(POINT_ROUNDINGS) * (np.abs(origins).sum(axis=1)
                                            + np.abs(t_hit) * np.abs(directions).sum(axis=1))
        value, scale, grad = self._part_residual(points, part)
        # F at the exact ray point o + t·d, not at its rounded image p: they differ by at most
        # |∇F|·rounding, which matters for grazing rays, where a tiny residual still means a
        # long way along the ray (found by the stability suite: a 1e-3 sphere grazed at 1e-12
        # reported 3.5e-12 for a true error of 5.5e-12).
        value_error = (np.abs(value) + gamma(VALUE_ROUNDINGS) * scale
                       + _norm(grad) * rounding)
        slope = np.abs(np.einsum("ij,ij->i", grad, directions)) / speed
        # Second order along the ray: F(p + s·d̂) = F + g·s + h·s² exactly for a quadric
        # (h = d̂ᵀAd̂). The root nearest p then lies within 2V/(|g| + √(g² − 4|h|V)) for any
        # |F| ≤ V, which is the first-order V/|g| when h = 0 and grows as the ray turns
        # tangent; when g² < 4|h|V no root is certain near p at all (a point off by more than
        # the curvature allows: a float32 root seen from 1e6, a near-tangent ray) and only the
        # cap below bounds it (found by the accuracy report: first order claimed 2.8e-4 for a
        # true 2e-3 on a float32 sphere of radius 1e-3 seen from 1e6).
        curvature = np.abs(self._ray_curvature(points, directions / speed[:, None], part))
        discriminant = slope * slope - 4.0 * curvature * value_error
        with np.errstate(divide="ignore", invalid="ignore"):
            second_order = 2.0 * value_error / (slope + np.sqrt(np.maximum(discriminant, 0.0)))
            along_ray = ERROR_SAFETY * second_order
        along_ray = np.where(np.isfinite(along_ray), along_ray, np.inf)
        lo, hi = self.bounds()
        if np.isfinite(lo).all() and np.isfinite(hi).all():
            outside = np.maximum(np.maximum(lo - points, points - hi), 0.0)
            cap = _norm(outside) + float(np.linalg.norm(hi - lo))
            along_ray = np.where(discriminant < 0.0, cap, np.minimum(along_ray, cap))
        return rounding + along_ray

    def _ray_curvature(self, points, unit_directions, part):
        """h with F(p + s·d̂) = F(p) + (∇F·d̂)·s + h·s² (+ higher orders), per hit, (M,).

        Quadrics override it with their exact d̂ᵀAd̂; the default 0 keeps the first-order
        estimate (the torus, whose quartic's higher terms this does not model)."""
        return np.zeros(points.shape[0])
