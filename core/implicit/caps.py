"""Flat circular caps z = const, |(x, y)| ≤ radius, shared by the cylinder and the cone."""

import numpy as np


def cap_candidates(rays, z_cap, radius):
    """Ray parameters where rays cross the disk z = z_cap, ρ ≤ radius (rim included), (N,).

    NaN where the ray is parallel to the cap, misses the disk, or the radius is zero.
    """
    o, d = rays.origins, rays.directions
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (z_cap - o[:, 2]) / d[:, 2]
        x = o[:, 0] + t * d[:, 0]
        y = o[:, 1] + t * d[:, 1]
        inside = (x * x + y * y <= radius * radius) & np.isfinite(t)
    return np.where(inside & (radius > 0.0), t, np.nan)


def cap_uv(points, radius):
    """Planar (u, v) of cap points: the disk mapped into the unit square, (M, 2)."""
    return points[:, :2] / (2.0 * radius) + 0.5


def cap_residual(points, z_cap, outward_sign):
    """Residual, rounding scale and gradient of the cap plane ±(z − z_cap) = 0."""
    gradient = np.zeros_like(points)
    gradient[:, 2] = outward_sign
    return outward_sign * (points[:, 2] - z_cap), np.abs(points[:, 2]) + abs(z_cap), gradient


def _cap_t(ox, oy, oz, dx, dy, dz, z_cap, radius, inside):
    """``cap_candidates`` on component arrays: t of the plane z = z_cap, (M,).

    Writes into ``inside`` (an (M,) bool array, overwritten) whether it lies on the disk. The same
    operations as ``cap_candidates``; a non-finite t gives a non-finite or NaN (x, y), which is not
    inside.
    """
    t = np.subtract(z_cap, oz)
    t /= dz
    x = dx * t
    x += ox
    x *= x
    y = dy * t
    y += oy
    y *= y
    x += y
    np.less_equal(x, radius * radius, out=inside)
    if not radius > 0.0:
        inside[:] = False
    return t
