"""High-precision reference intersections with mpmath, from the exact float64 inputs.

Every input float converts to an mpf exactly, so the reference answers the very question the
float64 code was asked; 60 significant digits leave margin for the cancellation a far-away
quartic suffers (24 digits at distance 1e6).
"""

import mpmath
import numpy as np

from core import Cone, Cylinder, Plane, Quadric, Sphere, Torus

mp = mpmath.mp
DIGITS = 60


def _mpf_vector(row):
    return [mp.mpf(float(x)) for x in row]


def _real_polynomial_roots(coefficients):
    """Real roots of a polynomial with mpf coefficients (highest degree first)."""
    while coefficients and coefficients[0] == 0:
        coefficients = coefficients[1:]
    if len(coefficients) < 2:
        return []
    roots = mp.polyroots(coefficients[::-1], maxsteps=400, extraprec=400, asc=True)
    scale = max(abs(r) for r in roots) + 1
    return [mp.re(r) for r in roots if abs(mp.im(r)) <= mp.mpf(10) ** (-40) * scale]


def _quadratic_roots(a, b, c):
    """Real roots of a t² + b t + c (exactly, at DIGITS precision)."""
    if a == 0:
        return [] if b == 0 else [-c / b]
    disc = b * b - 4 * a * c
    if disc < 0:
        return []
    root = mp.sqrt(disc)
    return [(-b - root) / (2 * a), (-b + root) / (2 * a)]


def _candidates(surface, o, d):
    """(t, part, point) candidates of the exact surface along o + t d (mpf)."""

    def at(t):
        return [o[i] + t * d[i] for i in range(3)]

    found = []
    if isinstance(surface, Sphere):
        r2 = mp.mpf(surface.radius) ** 2
        a = sum(x * x for x in d)
        b = 2 * sum(o[i] * d[i] for i in range(3))
        c = sum(x * x for x in o) - r2
        found = [(t, 0) for t in _quadratic_roots(a, b, c)]
    elif isinstance(surface, Plane):
        if d[2] != 0:
            t = -o[2] / d[2]
            p = at(t)
            half = None if surface.size is None else mp.mpf(surface.size) / 2
            if half is None or (abs(p[0]) <= half and abs(p[1]) <= half):
                found = [(t, 0)]
    elif isinstance(surface, (Cylinder, Cone)):
        h = mp.mpf(surface.depth) / 2
        if isinstance(surface, Cylinder):
            r1 = r2 = mp.mpf(surface.radius)
        else:
            r1, r2 = mp.mpf(surface.radius1), mp.mpf(surface.radius2)
        k = (r2 - r1) / mp.mpf(surface.depth)
        m = (r1 + r2) / 2
        w0 = k * o[2] + m
        a = d[0] ** 2 + d[1] ** 2 - (k * d[2]) ** 2
        b = 2 * (o[0] * d[0] + o[1] * d[1] - k * d[2] * w0)
        c = o[0] ** 2 + o[1] ** 2 - w0**2
        for t in _quadratic_roots(a, b, c):
            if abs(at(t)[2]) <= h:
                found.append((t, 0))
        if surface.caps and d[2] != 0:
            for part, z, radius in ((1, -h, r1), (2, h, r2)):
                t = (z - o[2]) / d[2]
                p = at(t)
                if radius > 0 and p[0] ** 2 + p[1] ** 2 <= radius**2:
                    found.append((t, part))
    elif isinstance(surface, Torus):
        R, r = mp.mpf(surface.major_radius), mp.mpf(surface.minor_radius)
        g = sum(x * x for x in o)
        hh = sum(o[i] * d[i] for i in range(3))
        dd = sum(x * x for x in d)
        K = g + R * R - r * r
        planar_dd = d[0] ** 2 + d[1] ** 2
        planar_od = o[0] * d[0] + o[1] * d[1]
        planar_oo = o[0] ** 2 + o[1] ** 2
        # (dd t² + 2 hh t + K)² − 4R²(planar_dd t² + 2 planar_od t + planar_oo)
        coefficients = [
            dd * dd,
            4 * dd * hh,
            4 * hh * hh + 2 * dd * K - 4 * R * R * planar_dd,
            4 * hh * K - 8 * R * R * planar_od,
            K * K - 4 * R * R * planar_oo,
        ]
        found = [(t, 0) for t in _real_polynomial_roots(coefficients)]
    elif isinstance(surface, Quadric):
        A = [[mp.mpf(float(x)) for x in row] for row in surface.A]
        bq = _mpf_vector(surface.b)
        cq = mp.mpf(surface.c)
        Ad = [sum(A[i][j] * d[j] for j in range(3)) for i in range(3)]
        Ao = [sum(A[i][j] * o[j] for j in range(3)) for i in range(3)]
        a = sum(Ad[i] * d[i] for i in range(3))
        b = 2 * sum(Ad[i] * o[i] for i in range(3)) + sum(bq[i] * d[i] for i in range(3))
        c = sum(Ao[i] * o[i] for i in range(3)) + sum(bq[i] * o[i] for i in range(3)) + cq
        for t in _quadratic_roots(a, b, c):
            p = at(t)
            if surface.clip_box is None or all(abs(p[i]) <= surface.clip_box[i] for i in range(3)):
                found.append((t, 0))
    else:
        raise TypeError(type(surface))
    return [(t, part, at(t)) for t, part in found]


def exact_nearest(surface, origins, directions, t_min=0.0, t_max=np.inf):
    """Reference nearest hits: t (N,) float (inf for none), point (N, 3), part (N,)."""
    count = origins.shape[0]
    t_min = np.broadcast_to(t_min, (count,))
    t_max = np.broadcast_to(t_max, (count,))
    t_out = np.full(count, np.inf)
    points = np.full((count, 3), np.nan)
    parts = np.full(count, -1)
    with mp.workdps(DIGITS):
        for i in range(count):
            o, d = _mpf_vector(origins[i]), _mpf_vector(directions[i])
            lo = mp.mpf(float(t_min[i]))
            hi = mp.inf if np.isinf(t_max[i]) else mp.mpf(float(t_max[i]))
            best = None
            for t, part, p in _candidates(surface, o, d):
                if lo <= t < hi and (best is None or t < best[0]):
                    best = (t, part, p)
            if best is not None:
                t_out[i] = float(best[0])
                points[i] = [float(x) for x in best[2]]
                parts[i] = best[1]
    return t_out, points, parts


def exact_distance_to_hit(surface, origins, directions, t, t_min=0.0):
    """|point − exact hit| in mpmath for computed hits, (N,) float."""
    _, exact_points, _ = exact_nearest(surface, origins, directions, t_min)
    computed = origins + t[:, None] * directions
    return np.linalg.norm(computed - exact_points, axis=1)


def exact_nearest_placed(surface, world_from_local, origins, directions, t_min=0.0):
    """Reference nearest hits of world rays on ``surface`` placed by a 4×4 ``world_from_local``.

    The matrix entries (float64) are the exact map; the world rays are taken into the local
    frame with its exact inverse at DIGITS precision, so t is the exact world answer.
    Returns t (N,), world points (N, 3), part (N,).
    """
    count = origins.shape[0]
    t_out = np.full(count, np.inf)
    points = np.full((count, 3), np.nan)
    parts = np.full(count, -1)
    with mp.workdps(DIGITS):
        matrix = mp.matrix([[mp.mpf(float(x)) for x in row[:3]] for row in world_from_local[:3]])
        translation = [mp.mpf(float(x)) for x in world_from_local[:3, 3]]
        inverse = matrix**-1
        lo = mp.mpf(float(t_min))
        for i in range(count):
            o, d = _mpf_vector(origins[i]), _mpf_vector(directions[i])
            shifted = [o[k] - translation[k] for k in range(3)]
            o_local = [sum(inverse[r, k] * shifted[k] for k in range(3)) for r in range(3)]
            d_local = [sum(inverse[r, k] * d[k] for k in range(3)) for r in range(3)]
            best = None
            for t, part, _ in _candidates(surface, o_local, d_local):
                if lo <= t and (best is None or t < best[0]):
                    best = (t, part)
            if best is not None:
                t_out[i] = float(best[0])
                points[i] = [float(o[k] + best[0] * d[k]) for k in range(3)]
                parts[i] = best[1]
    return t_out, points, parts
