"""Lights and Lambert shading: the direct light a diffuse surface receives from Blender's lamps.

Units follow Blender's light properties: ``energy`` is the power in watts of a point, spot or area
light and the strength (irradiance, W/m²) of a sun.

- Point: radiant intensity I = P / (4π) in every direction; irradiance E = I·cosθ / d².
- Spot: a point light (Blender defines a spot's power as that of the point light it is cut from)
  times Blender's spot attenuation: zero outside the cone of full angle ``spot_size``, smoothed
  over the outer ``spot_blend`` fraction of (1 − cos(spot_size/2)) (Cycles' ``spot_attenuation``).
- Sun: E = strength·cosθ, direction only.
- Area: **approximated as a point** at its centre emitting one-sidedly like a Lambertian panel,
  I(θₗ) = P/π · cos θₗ (θₗ from the light's −Z axis), so its size, shape and soft shadows are
  ignored; the approximation is exact in the limit of a small light far from the surface.

A Lambertian surface of albedo ρ reflects radiance ρ/π·E. The world adds ρ·W for a uniform world
colour W, *unoccluded* (no ambient occlusion): the radiance a diffuse surface receives from a
uniform, unobstructed environment. Pixels that hit nothing show W.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

LIGHT_KINDS = ("POINT", "SUN", "SPOT", "AREA")


@dataclass(frozen=True)
class Light:
    """One lamp in world space.

    Attributes
    ----------
    kind : str
        ``'POINT'``, ``'SUN'``, ``'SPOT'`` or ``'AREA'`` (Blender's ``Light.type``).
    energy : float
        Watts (point, spot, area) or W/m² (sun).
    color : (3,) float
        Linear RGB.
    location : (3,) float
        World position (unused by a sun).
    direction : (3,) float
        Where the light points: the light object's −Z axis in world space (unused by a point).
    spot_size, spot_blend : float
        Full cone angle (radians) and blend of a spot.
    cast_shadow : bool
        ``Light.use_shadow``: whether shadow rays are traced toward it.
    visible : bool
        False for a light hidden from the render: it contributes nothing.
    name : str
    """

    kind: str
    energy: float
    color: tuple = (1.0, 1.0, 1.0)
    location: tuple = (0.0, 0.0, 0.0)
    direction: tuple = (0.0, 0.0, -1.0)
    spot_size: float = np.pi / 4
    spot_blend: float = 0.15
    cast_shadow: bool = True
    visible: bool = True
    name: str = ""

    def __post_init__(self):
        if self.kind not in LIGHT_KINDS:
            raise ValueError(f"kind must be one of {LIGHT_KINDS}, got {self.kind!r}")
        from ..validation import _float_array, _real

        for name in ("energy", "spot_size", "spot_blend"):
            if not np.isfinite(_real(name, getattr(self, name), "a finite number")):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")
        for name in ("color", "location", "direction"):
            value = _float_array(name, getattr(self, name), "3 finite numbers")
            if value.shape != (3,) or not np.isfinite(value).all():
                raise ValueError(f"{name} must be 3 finite numbers, got {getattr(self, name)!r}")
        if self.kind != "POINT" and not np.any(np.asarray(self.direction) != 0.0):
            raise ValueError("direction must not be zero")

    @property
    def contributes(self) -> bool:
        """Whether the light can add any light at all (visible, positive energy and colour)."""
        return bool(self.visible and self.energy > 0.0 and np.max(self.color) > 0.0)

    def illumination(
        self, points: ArrayLike, normals: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unshadowed irradiance at ``points`` with unit shading ``normals``, and shadow rays.

        Parameters
        ----------
        points, normals : (N, 3) float

        Returns
        -------
        irradiance : (N, 3) float
            Colour times E (W/m²); zero where the light does not reach (behind the surface,
            outside a spot's cone, behind an area light).
        to_light : (N, 3) float
            Shadow-ray directions: toward the light's position (point, spot, area: a ray
            parameter t in [0, 1) spans the way to the light) or toward the sun (t in [0, ∞)).
        lit : (N,) bool
            Where the irradiance is positive: only there is a shadow ray worth tracing.
        """
        strength, to_light, lit = self.irradiance(points, normals)
        return strength[:, None] * np.asarray(self.color, dtype=np.float64), to_light, lit

    def irradiance(
        self, points: ArrayLike, normals: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The irradiance E (W/m²) at points for white light: the colourless illumination.

        :meth:`illumination` before the colour is applied.

        Parameters
        ----------
        points, normals : (N, 3) float

        Returns
        -------
        strength : (N,) float
            E·cosθ where the light reaches, 0 elsewhere.
        to_light, lit
            As for :meth:`illumination`.
        """
        points = np.asarray(points, dtype=np.float64)
        normals = np.asarray(normals, dtype=np.float64)
        direction = np.asarray(self.direction, dtype=np.float64)
        direction = direction / np.linalg.norm(direction)
        # Dot products are summed x, y, z in this order, column by column: the same numbers
        # whatever the arrays' memory layout (einsum's sums depend on it).
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.kind == "SUN":
                to_light = np.broadcast_to(-direction, points.shape).copy()
                cosine = _dot(normals, -direction)
                strength = float(self.energy) * cosine
            else:
                # L − p by columns (column-major: each column contiguous for the sums below).
                location = np.asarray(self.location, dtype=np.float64)
                to_light = np.empty(points.shape, order="F")
                for axis in range(3):
                    np.subtract(location[axis], points[:, axis], out=to_light[:, axis])
                x, y, z = to_light[:, 0], to_light[:, 1], to_light[:, 2]
                distance2 = x * x
                distance2 += y * y
                distance2 += z * z
                distance = np.sqrt(distance2)
                # cosθ = n·(L − p)/|L − p|, without forming the unit vectors (N, 3).
                cosine = normals[:, 0] * x
                cosine += normals[:, 1] * y
                cosine += normals[:, 2] * z
                cosine /= distance
                if self.kind == "POINT":
                    strength = (self.energy / (4.0 * np.pi)) * cosine
                    strength /= distance2
                else:
                    unit = to_light / distance[:, None]
                    if self.kind == "AREA":
                        intensity = self.energy / np.pi * np.maximum(_dot(unit, -direction), 0.0)
                    else:
                        intensity = np.full(points.shape[0], self.energy / (4.0 * np.pi))
                    if self.kind == "SPOT":
                        intensity = intensity * spot_attenuation(
                            -_dot(unit, direction), self.spot_size, self.spot_blend
                        )
                    strength = intensity * cosine / distance2
            # Reached where the surface faces the light and the light is positive and finite.
            lit = cosine > 0.0
            lit &= strength > 0.0
            lit &= np.isfinite(strength)
        strength[~lit] = 0.0
        return strength, to_light, lit


def _dot(rows, vector):
    """(N,) row · vector of (N, 3) rows and a (3,) vector, summed x, y, z in this order."""
    total = rows[:, 0] * vector[0]
    total += rows[:, 1] * vector[1]
    total += rows[:, 2] * vector[2]
    return total


def spot_attenuation(cos_angle: ArrayLike, spot_size: float, spot_blend: float) -> np.ndarray:
    """Blender's spot cone: 0 outside, smoothstep over the blend band, 1 inside.

    Parameters
    ----------
    cos_angle : (N,) float
        The cosine between the spot's axis and the direction to the point.
    spot_size : float
        The cone's full angle, radians.
    spot_blend : float
        Blender's blend fraction of the cone.

    Returns
    -------
    (N,) float
    """
    cos_half = np.cos(0.5 * spot_size)
    smooth = (1.0 - cos_half) * spot_blend
    inside = cos_angle - cos_half
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.clip(inside / smooth, 0.0, 1.0) if smooth > 0.0 else np.ones_like(inside)
    ramp = x * x * (3.0 - 2.0 * x)
    return np.where(inside > 0.0, ramp, 0.0)
