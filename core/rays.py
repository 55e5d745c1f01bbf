"""Batches of rays and the hits found along them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .tolerances import RANGE_EXPONENT
from .validation import _rows, as_ray_bounds, as_vectors


def in_range(
    origins: np.ndarray, directions: np.ndarray, direction_scale: np.ndarray | None = None
) -> np.ndarray:
    """Whether every ray lies in float64's comfortable range: |o|∞ ≤ 2^E, |d|∞ ∈ [2^−E, 2^E].

    E is ``core.tolerances.RANGE_EXPONENT``. Rays outside it (an origin at 1e200, a direction of
    length 1e-200) are solved by ``core.extremes`` in an exactly rescaled form.

    Parameters
    ----------
    origins, directions : (N, 3) float
    direction_scale : (N,) float, optional
        ``max |d|`` per row, when the caller has it.
    """
    if origins.shape[0] == 0:
        return True
    if direction_scale is None:
        direction_scale = np.abs(directions).max(axis=1)
    limit = 2.0**RANGE_EXPONENT
    return bool(
        direction_scale.max() <= limit
        and direction_scale.min() >= 1.0 / limit
        and origins.max() <= limit
        and -origins.min() <= limit
    )


class Rays:
    """N rays o + t·d with a parameter range [t_min, t_max).

    Parameters
    ----------
    origins : (N, 3) or (3,) float
        Ray origins o.
    directions : (N, 3) or (3,) float
        Ray directions d. They need not be unit length: t is the ray parameter, so an affine map
        of the ray leaves t unchanged. Zero-length directions are refused.
    t_min, t_max : float or (N,) float
        The half-open range [t_min, t_max) in which hits count. ``t_min`` means exactly what it
        says: no margin is added to it.

    Raises
    ------
    ValueError
        On NaN or infinite coordinates, zero directions, NaN bounds or mismatched shapes; the
        message names the argument and the offending rows.
    """

    def __init__(
        self,
        origins: ArrayLike,
        directions: ArrayLike,
        t_min: ArrayLike = 0.0,
        t_max: ArrayLike = np.inf,
    ) -> None:
        self.origins = as_vectors("origins", origins)
        self.directions = as_vectors("directions", directions)
        count = self.origins.shape[0]
        if self.directions.shape[0] != count:
            raise ValueError(
                f"origins and directions must have the same number of rows, "
                f"got {count} and {self.directions.shape[0]}"
            )
        scale = np.abs(self.directions).max(axis=1) if count else np.zeros(0)
        zero = scale == 0.0
        if zero.any():
            raise ValueError(f"directions has zero-length vectors in {_rows(zero)}")
        self.t_min = as_ray_bounds("t_min", t_min, count)
        self.t_max = as_ray_bounds("t_max", t_max, count)
        #: True when every ray is within ``in_range``'s window (the kernels' fast path), None
        #: where unknown (derived rays: the surface checks).
        self.in_range = in_range(self.origins, self.directions, scale)

    def __len__(self) -> int:
        return self.origins.shape[0]

    @classmethod
    def _trusted(cls, origins, directions, t_min, t_max, in_range=None):
        """Build rays from arrays already checked (internal: transforms of valid rays).

        ``in_range`` is True only where the caller knows the rays lie in ``in_range``'s window
        (a subset of such rays, or their image under a well-scaled placement); None lets the
        surface check.
        """
        rays = cls.__new__(cls)
        rays.origins, rays.directions, rays.t_min, rays.t_max = origins, directions, t_min, t_max
        rays.in_range = in_range
        return rays

    def subset(self, mask: np.ndarray) -> Rays:
        """The rays selected by a boolean (N,) mask or an index array."""
        return Rays._trusted(
            self.origins[mask],
            self.directions[mask],
            self.t_min[mask],
            self.t_max[mask],
            self.in_range,
        )

    def at(self, t: np.ndarray) -> np.ndarray:
        """Points o + t·d for an (N,) array of ray parameters, shape (N, 3)."""
        return self.origins + t[:, None] * self.directions

    def limited(self, t_max: np.ndarray) -> Rays:
        """The same rays with the range end ``min(self.t_max, t_max)`` (a nearer hit found)."""
        return Rays._trusted(
            self.origins, self.directions, self.t_min, np.minimum(self.t_max, t_max), self.in_range
        )


@dataclass
class Hits:
    """The nearest hit of each of N rays.

    Attributes
    ----------
    t : (N,) float
        Ray parameter of the nearest hit in [t_min, t_max); ``np.inf`` where none.
    point : (N, 3) float
        o + t·d; NaN where no hit.
    normal : (N, 3) float
        Unit geometric normal: outward for closed solids, the surface's own orientation for open
        ones; never flipped toward the ray. NaN where no hit.
    uv : (N, 2) float
        Surface parameters where the family has them, NaN elsewhere.
    error : (N,) float
        Conservative bound on |point − exact hit|; ``np.inf`` where no hit.
    instance : (N,) int
        Index of the hit instance in a ``Scene``; 0 for a single surface, −1 where no hit.
    part : (N,) int
        Which part of a composite surface was hit (e.g. side 0, caps 1 and 2); −1 where no hit.
    """

    t: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    uv: np.ndarray
    error: np.ndarray
    instance: np.ndarray
    part: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        """(N,) bool: whether the ray hit anything in range."""
        return np.isfinite(self.t)

    def __len__(self) -> int:
        return self.t.shape[0]

    @classmethod
    def misses(cls, count: int) -> Hits:
        """N rays that hit nothing."""
        return cls(
            t=np.full(count, np.inf),
            point=np.full((count, 3), np.nan),
            normal=np.full((count, 3), np.nan),
            uv=np.full((count, 2), np.nan),
            error=np.full(count, np.inf),
            instance=np.full(count, -1, dtype=np.int64),
            part=np.full(count, -1, dtype=np.int64),
        )

    # -- row helpers: what hand-copied field loops used to do ---------------------------------
    _FIELDS = ("t", "point", "normal", "uv", "error", "instance", "part")

    def take(self, rows: np.ndarray) -> Hits:
        """The hits of the selected rows (a boolean (N,) mask or an index array), a new Hits."""
        return Hits(*(getattr(self, name)[rows] for name in Hits._FIELDS))

    def put(self, rows: np.ndarray, other: Hits) -> None:
        """Write every field of ``other`` (M rows) into the rows ``rows`` (M indices) in place."""
        for name in Hits._FIELDS:
            getattr(self, name)[rows] = getattr(other, name)

    def merge_closer(self, rows: np.ndarray, other: Hits) -> None:
        """Keep, for each row, the closer of its hit and ``other``'s hits for it, in place.

        Parameters
        ----------
        rows : (M,) int
            The row of ``self`` each of ``other``'s M hits belongs to; a row may repeat (several
            candidates of one ray): the nearest of them is taken, the first on a tie.
        other : Hits
            M hits.

        Returns
        -------
        (K,) int
            The rows of ``self`` that took a closer hit from ``other``.
        """
        rows = np.asarray(rows, dtype=np.int64)
        if rows.size == 0:
            return rows
        candidates = np.arange(rows.size)
        # Strictly increasing rows (the usual batch) are unique without a sort.
        if not np.all(rows[1:] > rows[:-1]) and np.unique(rows).size != rows.size:
            order = np.lexsort((other.t, rows))
            first = np.ones(order.size, dtype=bool)
            first[1:] = rows[order][1:] != rows[order][:-1]
            candidates = order[first]
        closer = candidates[other.t[candidates] < self.t[rows[candidates]]]
        self.put(rows[closer], other.take(closer))
        return rows[closer]
