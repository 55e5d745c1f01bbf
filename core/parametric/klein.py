"""The figure-8 Klein bottle: a figure-8 tube swept around Z, turning half a turn per sweep."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..validation import positive
from . import interval as iv
from .base import ParametricSurface
from .mobius import TWO_PI, twisted_wrap

#: Largest distance of the figure-8 cross-section from its centre along any direction:
#: max over v of √(sin²v + sin²2v) = 5/4 (at sin²v = 5/8).
FIGURE8_REACH = 1.25


class KleinBottle(ParametricSurface):
    """The figure-8 immersion of the Klein bottle with ring ``radius`` r.

    With c = cos ½u, s = sin ½u and q = c sin v − s sin 2v:
    P(u, v) = ((r + q) cos u, (r + q) sin u, s sin v + c sin 2v), u, v ∈ [0, 2π).

    v is periodic. u has a twisted seam, P(u + 2π, v) = P(u, −v) (= P(u, 2π − v)): ``wrap``
    maps u into [0, 2π) reflecting v per turn, ``periodic`` is (False, True) and
    ``twisted = (True, False)``. The surface passes through itself along a circle (an
    immersion, not an embedding), so a ray can meet it at several (u, v) with one point; it is
    non-orientable, so ``normal(u, v)`` is that of the parameters found. ``radius`` must exceed
    the figure-8's reach 5/4 so the tube stays off the axis (then ∂P/∂u × ∂P/∂v never
    vanishes).

    Parameters
    ----------
    radius : float
        Ring radius r, above the figure-8's reach 5/4.
    residual_tolerance, max_iterations, seed_resolution : optional
        The intersection's accuracy choices (``ParametricSurface._set_accuracy``).
    """

    domain = ((0.0, TWO_PI), (0.0, TWO_PI))
    periodic = (False, True)
    twisted = (True, False)
    seed_kind = "klein"

    def __init__(
        self,
        radius: float = 2.0,
        *,
        residual_tolerance: float | None = None,
        max_iterations: int | None = None,
        seed_resolution: tuple[int, int] | None = None,
    ) -> None:
        self.radius = positive("radius", radius)
        if not self.radius > FIGURE8_REACH:
            raise ValueError(
                f"radius must exceed {FIGURE8_REACH} (the figure-8's reach), got {radius!r}"
            )
        self._set_accuracy(residual_tolerance, max_iterations, seed_resolution)

    def __repr__(self):
        return f"KleinBottle(radius={self.radius!r})"

    def _terms(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        c, s = np.cos(0.5 * u), np.sin(0.5 * u)
        sin_v, sin_2v, cos_v, cos_2v = np.sin(v), np.sin(2.0 * v), np.cos(v), np.cos(2.0 * v)
        q = c * sin_v - s * sin_2v
        z = s * sin_v + c * sin_2v
        q_v = c * cos_v - 2.0 * s * cos_2v
        z_v = s * cos_v + 2.0 * c * cos_2v
        # ∂q/∂u = −z/2 and ∂z/∂u = q/2: the cross-section turns at half the sweep rate.
        return u, np.cos(u), np.sin(u), q, z, q_v, z_v

    def _evaluate(self, u, v, part=None):
        u, cos_u, sin_u, q, z, q_v, z_v = self._terms(u, v)
        rho = self.radius + q
        q_u, z_u = -0.5 * z, 0.5 * q
        point = np.stack([rho * cos_u, rho * sin_u, z], axis=-1)
        p_u = np.stack([q_u * cos_u - rho * sin_u, q_u * sin_u + rho * cos_u, z_u], axis=-1)
        p_v = np.stack([q_v * cos_u, q_v * sin_u, z_v], axis=-1)
        return point, p_u, p_v

    def _partial_bounds(self, u0, u1, v0, v1, part=None):
        """Interval bounds over each cell of the partials of ``_evaluate`` (``interval``).

        P_u = (q_u cos u − ρ sin u, q_u sin u + ρ cos u, z_u), P_v = (q_v cos u, q_v sin u, z_v),
        ρ = r + q, q_u = −z/2, z_u = q/2.
        """
        su, cu = iv.sin((u0, u1)), iv.cos((u0, u1))
        s, c = iv.sin((0.5 * u0, 0.5 * u1)), iv.cos((0.5 * u0, 0.5 * u1))
        sv, cv = iv.sin((v0, v1)), iv.cos((v0, v1))
        s2v, c2v = iv.sin((2.0 * v0, 2.0 * v1)), iv.cos((2.0 * v0, 2.0 * v1))
        q = iv.sub(iv.mul(c, sv), iv.mul(s, s2v))
        z = iv.add(iv.mul(s, sv), iv.mul(c, s2v))
        q_v = iv.sub(iv.mul(c, cv), iv.scale(2.0, iv.mul(s, c2v)))
        z_v = iv.add(iv.mul(s, cv), iv.scale(2.0, iv.mul(c, c2v)))
        rho = iv.offset(self.radius, q)
        q_u, z_u = iv.scale(-0.5, z), iv.scale(0.5, q)
        p_u = iv.stack(
            [
                iv.sub(iv.mul(q_u, cu), iv.mul(rho, su)),
                iv.add(iv.mul(q_u, su), iv.mul(rho, cu)),
                z_u,
            ]
        )
        p_v = iv.stack([iv.mul(q_v, cu), iv.mul(q_v, su), z_v])
        return p_u, p_v

    def mixed_partial(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """∂²P/∂u∂v, shape (..., 3), analytic: for the limit normal on collapsed edges."""
        u, cos_u, sin_u, q, z, q_v, z_v = self._terms(u, v)
        q_uv, z_uv = -0.5 * z_v, 0.5 * q_v
        return np.stack([q_uv * cos_u - q_v * sin_u, q_uv * sin_u + q_v * cos_u, z_uv], axis=-1)

    def wrap(self, u: ArrayLike, v: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(u, v) arrays mapped into the domain: u across the twisted seam, v modulo 2π."""
        u, v = twisted_wrap(u, v, np.negative)
        v = np.mod(v, TWO_PI)
        return u, np.where(v >= TWO_PI, 0.0, v)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        extent = self.radius + FIGURE8_REACH
        return (
            np.array([-extent, -extent, -FIGURE8_REACH]),
            np.array([extent, extent, FIGURE8_REACH]),
        )
