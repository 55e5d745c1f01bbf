"""The Möbius strip P(u, v) = ((R + v cos ½u) cos u, (R + v cos ½u) sin u, v sin ½u)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..validation import positive
from . import interval as iv
from .base import ParametricSurface

TWO_PI = 2.0 * np.pi


def twisted_wrap(u, v, reflect):
    """Map u into [0, 2π) across a twisted seam: each turn of u applies ``reflect`` to v once."""
    u = np.asarray(u, dtype=np.float64)
    v = np.array(v, dtype=np.float64, copy=True)
    turns = np.floor(u / TWO_PI)
    odd = np.mod(turns, 2.0) == 1.0
    v[odd] = reflect(v[odd])
    u = u - turns * TWO_PI
    # mod of a tiny negative number rounds to the period itself: that is 0.
    return np.where(u >= TWO_PI, 0.0, u), v


class Mobius(ParametricSurface):
    """Möbius strip of ``radius`` R (centre circle in XY around Z) and ``half_width`` w.

    u ∈ [0, 2π) around the centre circle, v ∈ [−w, w] across the strip; the strip turns half a
    turn about its centre line per revolution. The seam is twisted: P(u + 2π, v) = P(u, −v),
    so u is not periodic in the contract's sense (``periodic`` is (False, False)); ``wrap``
    maps any u into [0, 2π) with v ↦ −v per turn, and ``twisted = (True, False)`` records it.
    The strip is non-orientable: ``normal(u, v)`` is ∂P/∂u × ∂P/∂v of these parameters, and
    the two sides of the seam carry opposite normals. Regular for w < R.

    Parameters
    ----------
    radius : float
        Positive radius R of the centre circle.
    half_width : float
        Positive half width w of the strip, below R.
    residual_tolerance, max_iterations, seed_resolution : optional
        The intersection's accuracy choices (``ParametricSurface._set_accuracy``).
    """

    domain = ((0.0, TWO_PI), (-1.0, 1.0))
    periodic = (False, False)
    twisted = (True, False)
    seed_kind = "mobius"

    def __init__(
        self,
        radius: float = 1.0,
        half_width: float = 0.4,
        *,
        residual_tolerance: float | None = None,
        max_iterations: int | None = None,
        seed_resolution: tuple[int, int] | None = None,
    ) -> None:
        self.radius = positive("radius", radius)
        self.half_width = positive("half_width", half_width)
        if not self.half_width < self.radius:
            raise ValueError(
                f"half_width must be less than radius, got {half_width!r} >= {radius!r}"
            )
        self.domain = ((0.0, TWO_PI), (-self.half_width, self.half_width))
        self._set_accuracy(residual_tolerance, max_iterations, seed_resolution)

    def _scaled_args(self, exponent):
        return (np.ldexp(self.radius, exponent), np.ldexp(self.half_width, exponent))

    def __repr__(self):
        return f"Mobius(radius={self.radius!r}, half_width={self.half_width!r})"

    def _evaluate(self, u, v, part=None):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        cos_u, sin_u = np.cos(u), np.sin(u)
        cos_h, sin_h = np.cos(0.5 * u), np.sin(0.5 * u)
        rho = self.radius + v * cos_h
        rho_u = -0.5 * v * sin_h
        point = np.stack([rho * cos_u, rho * sin_u, v * sin_h], axis=-1)
        p_u = np.stack(
            [rho_u * cos_u - rho * sin_u, rho_u * sin_u + rho * cos_u, 0.5 * v * cos_h], axis=-1
        )
        p_v = np.stack([cos_h * cos_u, cos_h * sin_u, sin_h], axis=-1)
        return point, p_u, p_v

    def _partial_bounds(self, u0, u1, v0, v1, part=None):
        """Interval bounds of the partials P_u and P_v over each cell (``interval``).

        P_u = (ρ_u cos u − ρ sin u, ρ_u sin u + ρ cos u, ½ v cos ½u) and
        P_v = (cos ½u cos u, cos ½u sin u, sin ½u), ρ = R + v cos ½u, ρ_u = −½ v sin ½u.
        """
        su, cu = iv.sin((u0, u1)), iv.cos((u0, u1))
        sh, ch = iv.sin((0.5 * u0, 0.5 * u1)), iv.cos((0.5 * u0, 0.5 * u1))
        v = (v0, v1)
        rho = iv.offset(self.radius, iv.mul(v, ch))
        rho_u = iv.scale(-0.5, iv.mul(v, sh))
        p_u = iv.stack(
            [
                iv.sub(iv.mul(rho_u, cu), iv.mul(rho, su)),
                iv.add(iv.mul(rho_u, su), iv.mul(rho, cu)),
                iv.scale(0.5, iv.mul(v, ch)),
            ]
        )
        p_v = iv.stack([iv.mul(ch, cu), iv.mul(ch, su), sh])
        return p_u, p_v

    def mixed_partial(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """∂²P/∂u∂v, shape (..., 3), analytic: for the limit normal on collapsed edges."""
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        cos_u, sin_u = np.cos(u), np.sin(u)
        cos_h, sin_h = np.cos(0.5 * u), np.sin(0.5 * u)
        return np.stack(
            [
                -0.5 * sin_h * cos_u - cos_h * sin_u,
                -0.5 * sin_h * sin_u + cos_h * cos_u,
                0.5 * cos_h,
            ],
            axis=-1,
        )

    def wrap(self, u: ArrayLike, v: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(u, v) arrays mapped into the domain across the twisted seam (v mirrored)."""
        return twisted_wrap(u, v, np.negative)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        extent, w = self.radius + self.half_width, self.half_width
        return np.array([-extent, -extent, -w]), np.array([extent, extent, w])
