"""Flat caps for the parametric cylinder and cone: two more parts of the same P(u, v).

A capped side is one parametric surface of up to three parts (``Hits.part``: 0 the side,
then the bottom cap at z = −depth/2 and the top cap at z = +depth/2, a cap of radius 0 left
out), all over the side's domain u ∈ [0, 2π), v ∈ [−depth/2, depth/2]. A cap is the disc in
polar form, ρ(v) running linearly across the domain's v from the rim to the centre:

    bottom: P(u, v) = (ρ cos u, ρ sin u, −depth/2),  ρ = r₁ (v − v₀)/(v₁ − v₀)  (ρ′ > 0)
    top:    P(u, v) = (ρ cos u, ρ sin u, +depth/2),  ρ = r₂ (v₁ − v)/(v₁ − v₀)  (ρ′ < 0)

so that ∂P/∂u × ∂P/∂v = ρρ′·(0, 0, −1) points out of the solid (−Z below, +Z above), and the
rim ρ = r meets the side's end circle. The cap's centre ρ = 0 is a pole (∂P/∂u = 0) whose normal
is ∓Z. With its caps the side bounds a solid, but the parametric family has no inside test, so
it is not a CSG operand (the implicit ``Cylinder``/``Cone`` are).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from . import interval as iv
from .base import ParametricSurface

SIDE = 0


class CappedSide:
    """Mixin of ``ParametricCylinder`` and ``ParametricCone``: a side with caps as parts.

    The side P(u, v) comes from ``_side_evaluate``/``_side_bounds``/``_side_mixed``; its caps
    are extra parts.
    """

    def _set_caps(self, caps, bottom_radius, top_radius):
        """Store ``caps`` and the cap parts (a radius of 0 has no cap)."""
        self.caps = bool(caps)
        self._caps = []  # (part, sign of z, radius)
        names = ["side"]
        if self.caps:
            for sign, radius, name in (
                (-1.0, bottom_radius, "bottom cap"),
                (1.0, top_radius, "top cap"),
            ):
                if radius > 0.0:
                    self._caps.append((len(names), sign, radius))
                    names.append(name)
        self.parts = tuple(names)
        self._part_count = len(names)

    @property
    def patches(self) -> list[CapPatch] | None:
        """The parts as single-part surfaces (side first), tessellated as a patch set.

        None without caps (the side alone).
        """
        if not self._caps:
            return None
        return [CapPatch(self, part) for part in range(self._part_count)]

    def _cap_profile(self, sign, radius, v):
        """ρ(v) and ρ′ of one cap (see the module)."""
        (_, _), (v0, v1) = self.domain
        slope = radius / (v1 - v0)
        if sign < 0.0:
            return slope * (v - v0), slope
        return slope * (v1 - v), -slope

    def _evaluate(self, u, v, part=None):
        point, p_u, p_v = self._side_evaluate(u, v)
        if part is None or not self._caps:
            return point, p_u, p_v
        u, v, part = np.broadcast_arrays(
            np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64), np.asarray(part)
        )
        cos_u, sin_u, zero = np.cos(u), np.sin(u), np.zeros_like(u)
        for cap, sign, radius in self._caps:
            on = (part == cap)[..., None]
            if not on.any():
                continue
            rho, d_rho = self._cap_profile(sign, radius, v)
            z = np.full_like(u, sign * 0.5 * self.depth)
            point = np.where(on, np.stack([rho * cos_u, rho * sin_u, z], axis=-1), point)
            p_u = np.where(on, np.stack([-rho * sin_u, rho * cos_u, zero], axis=-1), p_u)
            p_v = np.where(on, np.stack([d_rho * cos_u, d_rho * sin_u, zero], axis=-1), p_v)
        return point, p_u, p_v

    def _partials_at(self, u, v, part):
        return self._evaluate(u, v, part)[1:]

    def _partial_bounds(self, u0, u1, v0, v1, part=None):
        p_u, p_v = self._side_bounds(u0, u1, v0, v1)
        if part is None or not self._caps:
            return p_u, p_v
        su, cu = iv.sin((u0, u1)), iv.cos((u0, u1))
        zero = iv.point(np.zeros_like(u0))
        (_, _), (d0, d1) = self.domain
        for cap, sign, radius in self._caps:
            on = (np.asarray(part) == cap)[..., None]
            if not on.any():
                continue
            slope = radius / (d1 - d0)
            rho = (
                iv.scale(slope, iv.offset(-d0, (v0, v1)))
                if sign < 0.0
                else iv.scale(-slope, iv.offset(-d1, (v0, v1)))
            )
            d_rho = slope if sign < 0.0 else -slope
            cap_u = iv.stack([iv.neg(iv.mul(rho, su)), iv.mul(rho, cu), zero])
            cap_v = iv.stack([iv.scale(d_rho, cu), iv.scale(d_rho, su), zero])
            p_u = (np.where(on, cap_u[0], p_u[0]), np.where(on, cap_u[1], p_u[1]))
            p_v = (np.where(on, cap_v[0], p_v[0]), np.where(on, cap_v[1], p_v[1]))
        return p_u, p_v

    def mixed_partial(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """∂²P/∂u∂v, shape (..., 3), analytic: for the limit normal on collapsed edges."""
        return self._side_mixed(u, v)

    def _mixed_at(self, u, v, part):
        mixed = self._side_mixed(u, v)
        if part is None or not self._caps:
            return mixed
        u, v, part = np.broadcast_arrays(
            np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64), np.asarray(part)
        )
        for cap, sign, radius in self._caps:
            on = (part == cap)[..., None]
            _, d_rho = self._cap_profile(sign, radius, v)
            cap_mixed = d_rho * np.stack([-np.sin(u), np.cos(u), np.zeros_like(u)], axis=-1)
            mixed = np.where(on, cap_mixed, mixed)
        return mixed

    def _singular_normal_at(self, u, v, part):
        normal = self._singular_normal(u, v)
        if part is None or not self._caps:
            return normal
        part = np.broadcast_to(np.asarray(part), np.shape(u))
        for cap, sign, _ in self._caps:
            normal = np.where((part == cap)[..., None], np.array([0.0, 0.0, sign]), normal)
        return normal


class CapPatch(ParametricSurface):
    """One part of a capped side as a single-part parametric surface (for tessellation).

    Made by :meth:`CappedSide.patches`; its P(u, v) is the whole surface's at that part, over
    the same domain and seams.
    """

    def __init__(self, whole, part):
        self.whole, self.part = whole, part
        self.domain, self.periodic, self.seed_kind = whole.domain, whole.periodic, whole.seed_kind
        self._set_accuracy()

    def __repr__(self):
        return f"{self.whole!r}.patches[{self.part}]"

    def _parts(self, u):
        return np.full(np.shape(u), self.part)

    def _evaluate(self, u, v, _=None):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        return self.whole._evaluate(u, v, self._parts(u))

    def _partial_bounds(self, u0, u1, v0, v1, _=None):
        return self.whole._partial_bounds(u0, u1, v0, v1, self._parts(u0))

    def mixed_partial(self, u, v):
        """∂²P/∂u∂v, shape (..., 3), analytic: for the limit normal on collapsed edges."""
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        return self.whole._mixed_at(u, v, self._parts(u))

    def _singular_normal(self, u, v):
        return self.whole._singular_normal_at(u, v, self._parts(u))

    def bounds(self):
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        return self.whole.bounds()
