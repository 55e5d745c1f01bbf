"""Surfaces of revolution: a Catmull–Rom profile (ρ(s), z(s)) revolved about Z."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..tolerances import PARAMETRIC_SEED_RESOLUTION
from ..validation import finite_array
from . import interval as iv
from .base import ParametricSurface
from .bezier import restriction_matrix


class Revolution(ParametricSurface):
    """The profile curve through ``profile`` points (ρ, z), revolved about the Z axis.

    P(u, s) = (ρ(s) cos u, ρ(s) sin u, z(s)), u ∈ [0, 2π) periodic, s ∈ [0, n − 1] the
    profile's parameter (s = i at the i-th point). The profile is the uniform Catmull–Rom spline
    through the points (tangents (p₍ᵢ₊₁₎ − p₍ᵢ₋₁₎)/2, one-sided at the ends), a C¹ piecewise cubic
    held per span as a cubic Bézier (control points pᵢ, pᵢ + mᵢ/3, pᵢ₊₁ − mᵢ₊₁/3, pᵢ₊₁), so
    derivatives are analytic and the convex hull bounds it.

    ∂P/∂u × ∂P/∂s = ρ·(z′ cos u, z′ sin u, −ρ′): the normal is outward when the profile runs
    upward along the outside of the solid (bottom to top, like the sphere's v). Ends on the axis
    (ρ = 0) are poles: ∂P/∂u = 0 there and the normal's limit is (z′ cos u, z′ sin u, −ρ′)
    normalised, from ``_edge_limit_normal``. The spline may overshoot to ρ < 0 between points
    when the profile turns sharply near the axis; the surface is still P(u, s), and its normal
    then flips with ρ.

    Parameters
    ----------
    profile : (n, 2) float
        n ≥ 2 points (ρ, z) with ρ ≥ 0, consecutive points distinct.
    """

    seed_kind = "revolution"
    periodic = (True, False)

    def __init__(
        self,
        profile: ArrayLike,
        *,
        residual_tolerance: float | None = None,
        max_iterations: int | None = None,
        seed_resolution: tuple[int, int] | None = None,
    ) -> None:
        from ..validation import _float_array

        points = _float_array("profile", profile, "an (n, 2) array of (rho, z) points")
        if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] < 2:
            raise ValueError(f"profile must have shape (n, 2) with n >= 2, got {np.shape(profile)}")
        points = finite_array("profile", points, points.shape)
        if (points[:, 0] < 0.0).any():
            rows = np.flatnonzero(points[:, 0] < 0.0)
            raise ValueError(f"profile has negative radii (rho) in row(s) {rows.tolist()}")
        repeated = ~np.any(np.diff(points, axis=0) != 0.0, axis=1)
        if repeated.any():
            raise ValueError(
                f"profile has repeated consecutive points at row(s) "
                f"{(np.flatnonzero(repeated) + 1).tolist()}"
            )
        self.profile = points
        count = points.shape[0]
        tangents = np.empty_like(points)
        tangents[1:-1] = 0.5 * (points[2:] - points[:-2])
        tangents[0] = points[1] - points[0]
        tangents[-1] = points[-1] - points[-2]
        # Per span: Bézier control points b0..b3 and the power-basis coefficients of the cubic.
        b0, b3 = points[:-1], points[1:]
        b1, b2 = b0 + tangents[:-1] / 3.0, b3 - tangents[1:] / 3.0
        self._bezier = np.stack([b0, b1, b2, b3], axis=1)  # (spans, 4, 2)
        self._power = np.stack(
            [b0, 3.0 * (b1 - b0), 3.0 * (b2 - 2.0 * b1 + b0), b3 - 3.0 * b2 + 3.0 * b1 - b0], axis=1
        )  # c0 + c1 τ + c2 τ² + c3 τ³
        self.domain = ((0.0, 2.0 * np.pi), (0.0, float(count - 1)))
        u_cells, per_span = PARAMETRIC_SEED_RESOLUTION["revolution"]
        if seed_resolution is None:
            seed_resolution = (u_cells, per_span * (count - 1))
        self._set_accuracy(residual_tolerance, max_iterations, seed_resolution)

    def _scaled_args(self, exponent):
        return (np.ldexp(self.profile, exponent),)

    def __repr__(self):
        return f"Revolution(profile={self.profile.tolist()!r})"

    def profile_at(self, s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ρ, z), (ρ′, z′) and (ρ″, z″) of the profile at parameters s, each (..., 2).

        Outside [0, n − 1] the end spans' cubics are extended (Newton may step there; roots
        outside the domain are rejected).
        """
        s = np.asarray(s, dtype=np.float64)
        span = np.clip(np.floor(s), 0, self._power.shape[0] - 1).astype(np.int64)
        tau = (s - span)[..., None]
        c = self._power[span]
        c0, c1, c2, c3 = c[..., 0, :], c[..., 1, :], c[..., 2, :], c[..., 3, :]
        value = c0 + tau * (c1 + tau * (c2 + tau * c3))
        first = c1 + tau * (2.0 * c2 + tau * 3.0 * c3)
        second = 2.0 * c2 + 6.0 * tau * c3
        return value, first, second

    def _profile_bounds(self, v0, v1):
        """Ranges over [v0, v1] of ρ, ρ′ and z′, each an interval of (M,) arrays.

        Per span the profile is a cubic Bézier: its restriction to the cell's part of the span
        has control points whose hull bounds (ρ, z), and their differences 3(bₖ₊₁ − bₖ) (over
        the restricted span's length) bound (ρ′, z′). A cell over several spans takes the union.
        """
        spans = self._bezier.shape[0]
        first = np.clip(np.floor(v0), 0, spans - 1).astype(np.int64)
        last = np.clip(np.ceil(v1) - 1, 0, spans - 1).astype(np.int64)
        last = np.maximum(last, first)
        rho = (np.full(v0.shape, np.inf), np.full(v0.shape, -np.inf))
        rho_s, z_s = (rho[0].copy(), rho[1].copy()), (rho[0].copy(), rho[1].copy())
        for step in range(int((last - first).max()) + 1 if v0.size else 0):
            span = first + step
            use = span <= last
            span = np.minimum(span, last)
            tau0 = np.clip(v0 - span, 0.0, 1.0)
            tau1 = np.clip(v1 - span, 0.0, 1.0)
            tau1 = np.maximum(tau1, tau0)
            pieces = np.einsum(
                "mki,mic->mkc", restriction_matrix(tau0, tau1), self._bezier[span]
            )  # (M, 4, 2)
            with np.errstate(divide="ignore", invalid="ignore"):
                slopes = 3.0 * (pieces[:, 1:] - pieces[:, :-1]) / (tau1 - tau0)[:, None, None]
            # A piece of zero length (the cell only touches this span) bounds by its value's
            # derivative at that point.
            degenerate = ~(tau1 > tau0)
            if degenerate.any():
                _, first_derivative, _ = self.profile_at(span[degenerate] + tau0[degenerate])
                slopes[degenerate] = first_derivative[:, None, :]
            for target, values in (
                (rho, pieces[..., 0]),
                (rho_s, slopes[..., 0]),
                (z_s, slopes[..., 1]),
            ):
                target[0][use] = np.minimum(target[0], values.min(axis=1))[use]
                target[1][use] = np.maximum(target[1], values.max(axis=1))[use]
        return rho, rho_s, z_s

    def _partial_bounds(self, u0, u1, v0, v1, part=None):
        """Interval bounds of the partials P_u and P_v over each cell (``interval``).

        P_u = ρ(−sin u, cos u, 0), P_v = (ρ′ cos u, ρ′ sin u, z′); the profile's bounds come
        from its Bézier spans (``_profile_bounds``).
        """
        su, cu = iv.sin((u0, u1)), iv.cos((u0, u1))
        rho, rho_s, z_s = self._profile_bounds(v0, v1)
        zero = iv.point(np.zeros_like(u0))
        return (
            iv.stack([iv.neg(iv.mul(rho, su)), iv.mul(rho, cu), zero]),
            iv.stack([iv.mul(rho_s, cu), iv.mul(rho_s, su), z_s]),
        )

    def _evaluate(self, u, v, part=None):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        (rho, z), (rho_s, z_s) = (np.moveaxis(a, -1, 0) for a in self.profile_at(v)[:2])
        cos_u, sin_u = np.cos(u), np.sin(u)
        point = np.stack([rho * cos_u, rho * sin_u, z], axis=-1)
        p_u = np.stack([-rho * sin_u, rho * cos_u, np.zeros_like(u)], axis=-1)
        p_v = np.stack([rho_s * cos_u, rho_s * sin_u, z_s], axis=-1)
        return point, p_u, p_v

    def mixed_partial(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """∂²P/∂u∂v, shape (..., 3), analytic: for the limit normal on collapsed edges."""
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        rho_s = self.profile_at(v)[1][..., 0]
        return np.stack([-rho_s * np.sin(u), rho_s * np.cos(u), np.zeros_like(u)], axis=-1)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        # Convex hull of each span's Bézier control points contains the span.
        rho = np.abs(self._bezier[..., 0]).max()
        z = self._bezier[..., 1]
        return np.array([-rho, -rho, z.min()]), np.array([rho, rho, z.max()])
