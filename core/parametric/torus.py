"""The parametric torus P(u, v) = ((R + r cos v) cos u, (R + r cos v) sin u, r sin v)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..validation import positive
from . import interval as iv
from .base import ParametricSurface


class ParametricTorus(ParametricSurface):
    """Ring torus of ``major_radius`` R and ``minor_radius`` r in XY around Z, as P(u, v).

    u ∈ [0, 2π) is the angle around Z, v ∈ [0, 2π) the angle around the tube measured from the
    outer equator towards +Z, both periodic: the same (u, v) as the implicit ``Torus``'s uv
    (which divides them by 2π). ∂P/∂u × ∂P/∂v = r(R + r cos v)·(cos v cos u, cos v sin u, sin v)
    is the outward normal, as the implicit torus's gradient, and never vanishes for r < R.

    Spindle and horn tori (r ≥ R): the whole circle of v would also cover the inner "lemon"
    (where R + r cos v < 0 and the cross product points inward), which is not the boundary of
    the solid. Their v runs over the outer "apple" only, |v| ≤ v_max = arccos(−R/r) (π for the
    horn torus), between the two points on the axis where ρ = R + r cos v = 0: there ∂P/∂u = 0
    and the surface has a conical point (a pinch at the origin for the horn torus), whose normal
    is taken as the limit along the meridian, (cos v cos u, cos v sin u, sin v). v is then not
    periodic; ``domain`` and ``periodic`` are the instance's.

    Parameters
    ----------
    major_radius : float
        Positive radius R of the centre circle of the tube.
    minor_radius : float
        Positive radius r of the tube.
    residual_tolerance, max_iterations, seed_resolution : optional
        The intersection's accuracy choices (``ParametricSurface._set_accuracy``).
    """

    domain = ((0.0, 2.0 * np.pi), (0.0, 2.0 * np.pi))
    periodic = (True, True)
    seed_kind = "torus"

    def __init__(
        self,
        major_radius: float = 1.0,
        minor_radius: float = 0.25,
        *,
        residual_tolerance: float | None = None,
        max_iterations: int | None = None,
        seed_resolution: tuple[int, int] | None = None,
    ) -> None:
        self.major_radius = positive("major_radius", major_radius)
        self.minor_radius = positive("minor_radius", minor_radius)
        if self.minor_radius >= self.major_radius:
            # Spindle or horn torus: the apple between the two axis points (see the class).
            v_max = float(np.arccos(-self.major_radius / self.minor_radius))
            self.domain = ((0.0, 2.0 * np.pi), (-v_max, v_max))
            self.periodic = (True, False)
        self._set_accuracy(residual_tolerance, max_iterations, seed_resolution)

    def _scaled_args(self, exponent):
        return (np.ldexp(self.major_radius, exponent), np.ldexp(self.minor_radius, exponent))

    def __repr__(self):
        return (
            f"ParametricTorus(major_radius={self.major_radius!r}, "
            f"minor_radius={self.minor_radius!r})"
        )

    def _evaluate(self, u, v, part=None):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        R, r = self.major_radius, self.minor_radius
        sin_u, cos_u, sin_v, cos_v = np.sin(u), np.cos(u), np.sin(v), np.cos(v)
        rho = R + r * cos_v
        point = np.stack([rho * cos_u, rho * sin_u, r * sin_v], axis=-1)
        p_u = np.stack([-rho * sin_u, rho * cos_u, np.zeros_like(u)], axis=-1)
        p_v = r * np.stack([-sin_v * cos_u, -sin_v * sin_u, cos_v], axis=-1)
        return point, p_u, p_v

    def _partial_bounds(self, u0, u1, v0, v1, part=None):
        """Interval bounds of the partials P_u and P_v over each cell (``interval``).

        P_u = (−ρ sin u, ρ cos u, 0), P_v = r(−sin v cos u, −sin v sin u, cos v),
        ρ = R + r cos v.
        """
        R, r = self.major_radius, self.minor_radius
        su, cu = iv.sin((u0, u1)), iv.cos((u0, u1))
        sv, cv = iv.sin((v0, v1)), iv.cos((v0, v1))
        rho = iv.offset(R, iv.scale(r, cv))
        zero = iv.point(np.zeros_like(u0))
        p_u = iv.stack([iv.neg(iv.mul(rho, su)), iv.mul(rho, cu), zero])
        p_v = iv.stack(
            [iv.scale(-r, iv.mul(sv, cu)), iv.scale(-r, iv.mul(sv, su)), iv.scale(r, cv)]
        )
        return p_u, p_v

    def _singular_normal(self, u, v):
        # ρ = 0 only at the apple's two axis points: the meridian's limit direction.
        return np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)], axis=-1)

    def mixed_partial(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """∂²P/∂u∂v, shape (..., 3), analytic: for the limit normal on collapsed edges."""
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        scale = -self.minor_radius * np.sin(v)
        return np.stack([-scale * np.sin(u), scale * np.cos(u), np.zeros_like(u)], axis=-1)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        extent = self.major_radius + self.minor_radius
        return (
            np.array([-extent, -extent, -self.minor_radius]),
            np.array([extent, extent, self.minor_radius]),
        )
