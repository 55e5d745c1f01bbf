"""Rays and surfaces beyond float64's comfortable range, solved in an exactly rescaled form.

The kernels square lengths (a quadric's d·d, o·o − r²) and raise them to the fourth power (the
torus's quartic). An origin at 1e200, a direction of length 1e-200 or a sphere of radius 1e-170
overflow or underflow there and end as NaN normals, false misses or wrong roots. Three exact
reformulations bring such rows back into ``core.tolerances.RANGE_EXPONENT``'s window, where the
kernels are accurate, and the answers are mapped back:

1. **Surface scale.** The surface, the origins and the directions are scaled by s = 2^−e, with
   2^e the surface's length scale: multiplying by a power of two changes no significand, and
   o + t·d ↦ s·o + t·(s·d) keeps t (the remedy of LAPACK's scaled norms, xLASSQ).
2. **Direction scale.** Each direction is scaled by 2^m to |d|∞ ∈ [1, 2), with t ↦ t·2^−m:
   exact too, so t comes back unchanged.
3. **Far origins.** An origin more than 2^E lengths away cannot be moved toward the surface in
   floating point: o + t·d rounds by ulp(|o|), more than the surface's size. It is moved exactly
   instead: τ, the parameter of the ray's closest approach to the surface's frame origin, is a
   rational number of the (dyadic) inputs, o + τ·d is evaluated in rationals and rounded once,
   and the hit is solved from there with t' = t − τ. The new origin lies within half an ulp of
   the exact ray, so the hit comes out as accurate as for a near origin, and t = τ + t' is
   rounded once.

Only the rows that need it take this path (a Python loop over rationals for far origins: tens
of microseconds a ray); the flag ``Rays.in_range`` lets in-range batches skip even the check.
"""

from fractions import Fraction

import numpy as np

from .rays import Hits, Rays
from .tolerances import RANGE_EXPONENT, RANGE_PLACEMENT_EXPONENT, gamma

#: The window of unchecked rays: in-range rays seen through a well-scaled placement.
_LOCAL_LIMIT = 2.0 ** (RANGE_EXPONENT + RANGE_PLACEMENT_EXPONENT)


def length_range(lengths):
    """``(ordinary, exponent)`` of a surface with the given positive lengths.

    Parameters
    ----------
    lengths : iterable of float
        The surface's defining lengths (radii, depths, ...); zeros are ignored.

    Returns
    -------
    ordinary : bool
        Whether every length lies in [2^−E, 2^E].
    exponent : int
        e with 2^e the length scale (the largest length in [2^(e−1), 2^e)); 0 when ordinary.
    """
    values = np.abs(np.asarray([float(v) for v in lengths], dtype=np.float64))
    values = values[(values > 0.0) & np.isfinite(values)]
    if values.size == 0:
        return True, 0
    limit = 2.0**RANGE_EXPONENT
    if values.min() >= 1.0 / limit and values.max() <= limit:
        return True, 0
    return False, int(np.frexp(values.max())[1])


def extreme_rows(ordinary, rays):
    """(K,) int rows of ``rays`` that need the rescaled path, or None when there are none.

    Parameters
    ----------
    ordinary : bool
        The surface's ``length_range``: an extreme surface sends every row.
    rays : Rays
    """
    count = len(rays)
    if not ordinary:
        return np.arange(count) if count else None
    if rays.in_range or count == 0:
        return None
    scale = np.abs(rays.directions).max(axis=1)
    reach = np.abs(rays.origins).max(axis=1)
    extreme = (scale > _LOCAL_LIMIT) | (scale < 1.0 / _LOCAL_LIMIT) | (reach > _LOCAL_LIMIT)
    rows = np.flatnonzero(extreme)
    return rows if rows.size else None


def _closest_approach(origin, direction):
    """Rational τ minimising |o + τ·d| and the rounded point o + τ·d, for one ray (3,) each."""
    o = [Fraction(float(v)) for v in origin]
    d = [Fraction(float(v)) for v in direction]
    tau = -sum(a * b for a, b in zip(o, d, strict=True)) / sum(b * b for b in d)
    return tau, [float(a + tau * b) for a, b in zip(o, d, strict=True)]


class Rescaled:
    """The rows of a batch of rays, rescaled into range for a surface scaled by 2^−e.

    Parameters
    ----------
    rays : Rays
        The whole batch.
    rows : (K,) int
        The rows to rescale.
    exponent : int
        e: the surface is solved scaled by 2^−e (0: unscaled).

    Attributes
    ----------
    rays : Rays
        K rays in range (flagged ``in_range``) for the scaled surface.
    """

    def __init__(self, rays, rows, exponent):
        self.exponent = exponent
        origins = np.ldexp(rays.origins[rows], -exponent)
        directions = rays.directions[rows]
        _, direction_exponent = np.frexp(np.abs(directions).max(axis=1))
        # d' = d·2^(1 − e_d) has |d'|∞ in [1, 2); with o' = o·2^−e, t = t'·2^m.
        self.m = 1 - direction_exponent + exponent
        directions = np.ldexp(directions, (1 - direction_exponent)[:, None])
        with np.errstate(over="ignore", under="ignore"):
            t_min = np.ldexp(rays.t_min[rows], -self.m)
            t_max = np.ldexp(rays.t_max[rows], -self.m)
        # Far origins: moved exactly to the ray's closest approach to the frame origin.
        self.far = np.flatnonzero(np.abs(origins).max(axis=1) > 2.0**RANGE_EXPONENT)
        self.tau = []
        for row in self.far:
            tau, moved = _closest_approach(origins[row], directions[row])
            self.tau.append(tau)
            origins[row] = moved
            t_min[row] = _shifted(t_min[row], tau)
            t_max[row] = _shifted(t_max[row], tau)
        self.origins = origins
        self.rays = Rays._trusted(origins, directions, t_min, t_max, True)

    def t(self, t_scaled):
        """(K,) t of the original rays from the rescaled rays' t."""
        t_scaled = np.array(t_scaled, dtype=np.float64)
        for index, tau in zip(self.far, self.tau, strict=True):
            if np.isfinite(t_scaled[index]):
                t_scaled[index] = float(tau + Fraction(float(t_scaled[index])))
        with np.errstate(over="ignore", under="ignore"):
            t = np.ldexp(t_scaled, self.m)
        # A hit whose t is no longer a normal float (it overflowed, or underflowed from a
        # nonzero value) is out of float64's range: no hit, honestly.
        lost = ~np.isfinite(t) | ((np.abs(t) < np.finfo(np.float64).tiny) & (t_scaled != 0.0))
        t[lost] = np.inf
        return t

    def hits(self, scaled):
        """The K hits of the original rays from the rescaled rays' ``scaled`` hits."""
        t = self.t(scaled.t)
        hit = np.isfinite(t)
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):
            point = np.ldexp(scaled.point, self.exponent)
            # The moved origins' own rounding (half an ulp per coordinate) joins the bound.
            moved = np.zeros(len(t))
            moved[self.far] = gamma(1) * np.abs(self.origins[self.far]).sum(axis=1)
            error = np.ldexp(scaled.error + moved, self.exponent)
        scaled.t = t
        scaled.point = np.where(hit[:, None], point, np.nan)
        scaled.normal[~hit] = np.nan
        scaled.uv[~hit] = np.nan
        scaled.error = np.where(hit, error, np.inf)
        scaled.part[~hit] = -1
        scaled.instance[~hit] = -1
        return scaled


def _shifted(bound, tau):
    """The float nearest to bound − τ (rounded once); infinite bounds stay infinite."""
    if not np.isfinite(bound):
        return bound
    return float(Fraction(float(bound)) - tau)


def solve(surface, rays, query, *args):
    """Run ``query(surface, rays, *args)`` with extreme rows solved rescaled.

    Parameters
    ----------
    surface : Surface
        Its ``_range()`` -> (ordinary, exponent) and ``_scaled(k)`` (a copy scaled by 2^k) are
        ``core.Surface``'s.
    rays : Rays
    query : {'intersect', 'nearest_t', 'occluded'}
        ``'intersect'`` takes ``fields`` in ``args`` and returns Hits.

    Returns
    -------
    The query's result, or None when no row is extreme (the caller takes its fast path).
    """
    ordinary, exponent = surface._range()
    rows = extreme_rows(ordinary, rays)
    if rows is None:
        return None
    target = surface if exponent == 0 else surface._scaled(-exponent)
    rescaled = Rescaled(rays, rows, exponent)
    rest = np.ones(len(rays), dtype=bool)
    rest[rows] = False
    rest_rows = np.flatnonzero(rest)
    rest_rays = Rays._trusted(
        rays.origins[rest_rows],
        rays.directions[rest_rows],
        rays.t_min[rest_rows],
        rays.t_max[rest_rows],
        True,
    )
    if query == "intersect":
        result = Hits.misses(len(rays))
        if rest_rows.size:
            result.put(rest_rows, surface._intersect(rest_rays, *args))
        result.put(rows, rescaled.hits(target._intersect(rescaled.rays, *args)))
        return result
    if query == "nearest_t":
        result = np.full(len(rays), np.inf)
        if rest_rows.size:
            result[rest_rows] = surface.nearest_t(rest_rays)
        result[rows] = rescaled.t(target.nearest_t(rescaled.rays))
        return result
    result = np.zeros(len(rays), dtype=bool)
    if rest_rows.size:
        result[rest_rows] = surface.occluded(rest_rays)
    result[rows] = np.isfinite(rescaled.t(target.nearest_t(rescaled.rays)))
    return result
