"""Origins of secondary rays (reflection, shadow, refraction) that leave a hit point.

A secondary ray started exactly at a computed hit point can re-hit the surface it leaves: the
point is off the exact surface by up to its error bound, on either side. The cure is not an
epsilon on ``t_min`` (too small at some scales, too large at others, and it hides a nearby
second surface) but moving the origin off the surface by the hit's own bound, along the normal,
to the side the new ray leaves on (PBRT-v4 §6.8.6, ``OffsetRayOrigin``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .rays import Hits
from .tolerances import OFFSET_ROUNDINGS, OFFSET_SAFETY, gamma
from .validation import as_vectors


def offset_origins(hits: Hits, directions: ArrayLike) -> np.ndarray:
    """Origins for rays leaving the hits of ``hits`` along ``directions``, shape (N, 3).

    Each hit point p moves to p + s·δ·n with n the hit's unit normal, s = +1 where the new
    direction leaves on the normal's side (n·d ≥ 0; a tangent direction counts as outside) and
    −1 where it enters the other side, and

        δ = OFFSET_SAFETY · error + gamma(OFFSET_ROUNDINGS) · |p|₁,

    the hit's error bound (the exact hit lies within it) times a safety factor, plus the
    rounding of the addition itself. The moved origin then lies beyond the tangent plane at the
    exact hit by at least (OFFSET_SAFETY − 1)·error: a ray leaving a convex surface on its
    normal's side never re-hits it, while any other surface farther than δ is still found.
    Use the result with ``t_min=0``: ``Rays(offset_origins(hits, d), d)``.

    Parameters
    ----------
    hits : Hits
        N hits (world space for a ``Scene``/``Instance``, the surface's frame otherwise).
    directions : (N, 3) or (3,) float
        Directions of the new rays (any non-zero length).

    Returns
    -------
    origins : (N, 3) float
        NaN in the rows of misses (there is no point to leave from).

    Raises
    ------
    ValueError
        When ``directions`` has NaN/inf values or a row count other than ``len(hits)``.
    """
    directions = as_vectors("directions", directions)
    count = len(hits)
    if directions.shape[0] == 1 and count != 1:
        directions = np.broadcast_to(directions, (count, 3))
    if directions.shape[0] != count:
        raise ValueError(
            f"directions must have {count} rows (one per hit), got {directions.shape[0]}"
        )
    points, normals = hits.point, hits.normal
    side = np.where(np.einsum("ij,ij->i", normals, directions) < 0.0, -1.0, 1.0)
    with np.errstate(invalid="ignore"):
        delta = OFFSET_SAFETY * hits.error + gamma(OFFSET_ROUNDINGS) * np.abs(points).sum(axis=1)
        origins = points + (side * delta)[:, None] * normals
    origins[~hits.hit] = np.nan
    return origins
