"""High-precision reference for CSG: each operand's exact crossings, then the interval logic.

Every leaf's candidate roots come from ``harness.reference`` (mpmath at 60 digits, from the
exact float64 inputs), with the world ray taken into the leaf's frame by the exact inverse of its
placement. The tree's inside state is evaluated with exact predicates at the midpoints between
consecutive candidates (of all leaves), so the reference's crossings are the t where that state
changes — independent of the float64 code's merge.
"""

import mpmath
import numpy as np

from core import Box, Cylinder, Instance, Quadric, Sphere, Torus
from core.csg import CSG
from harness.reference import DIGITS, _candidates, _mpf_vector

mp = mpmath.mp


def _leaf_inside(surface, p):
    x, y, z = p
    if isinstance(surface, Sphere):
        return x * x + y * y + z * z <= mp.mpf(surface.radius) ** 2
    if isinstance(surface, Box):
        return all(abs(c) <= mp.mpf(float(s)) for c, s in zip(p, surface.size, strict=True))
    if isinstance(surface, Cylinder):
        return x * x + y * y <= mp.mpf(surface.radius) ** 2 and abs(z) <= mp.mpf(surface.depth) / 2
    if isinstance(surface, Torus):
        R, r = mp.mpf(surface.major_radius), mp.mpf(surface.minor_radius)
        s = x * x + y * y + z * z + R * R - r * r
        return s * s - 4 * R * R * (x * x + y * y) <= 0
    if isinstance(surface, Quadric):
        A = [[mp.mpf(float(v)) for v in row] for row in surface.A]
        b = _mpf_vector(surface.b)
        value = sum(p[i] * A[i][j] * p[j] for i in range(3) for j in range(3))
        return value + sum(b[i] * p[i] for i in range(3)) + mp.mpf(surface.c) <= 0
    raise TypeError(type(surface))


def _box_candidates(box, o, d):
    found = []
    for axis in range(3):
        if d[axis] == 0:
            continue
        for sign in (-1, 1):
            t = (sign * mp.mpf(float(box.size[axis])) - o[axis]) / d[axis]
            p = [o[i] + t * d[i] for i in range(3)]
            if all(abs(p[i]) <= mp.mpf(float(box.size[i])) for i in range(3) if i != axis):
                found.append(t)
    return found


class _Leaf:
    """A primitive and the exact local_from_world map of its placement (mp matrices)."""

    def __init__(self, surface, matrix):
        self.surface = surface
        m = mp.matrix([[mp.mpf(float(v)) for v in row[:3]] for row in matrix[:3]])
        self.inverse = m**-1
        self.translation = mp.matrix([mp.mpf(float(v)) for v in matrix[:3, 3]])

    def local(self, o, d):
        o_local = self.inverse * (mp.matrix(o) - self.translation)
        d_local = self.inverse * mp.matrix(d)
        return [o_local[i] for i in range(3)], [d_local[i] for i in range(3)]

    def roots(self, o, d):
        o_local, d_local = self.local(o, d)
        if isinstance(self.surface, Box):
            return _box_candidates(self.surface, o_local, d_local)
        return [t for t, _, _ in _candidates(self.surface, o_local, d_local)]

    def inside(self, point):
        local = self.inverse * (mp.matrix(point) - self.translation)
        return _leaf_inside(self.surface, [local[i] for i in range(3)])


def _compile(surface, matrix=None):
    """The tree as nested ('node', everywhere, complemented, children) / ('leaf', _Leaf)."""
    matrix = np.eye(4) if matrix is None else matrix
    if isinstance(surface, Instance):
        return _compile(surface.surface, matrix @ surface.world_from_local.matrix)
    if isinstance(surface, CSG):
        return (
            "node",
            surface.everywhere,
            list(surface.complemented),
            [_compile(child, matrix) for child in surface.operands],
        )
    return ("leaf", _Leaf(surface, matrix))


def _inside(node, point):
    if node[0] == "leaf":
        return node[1].inside(point)
    _, everywhere, complemented, children = node
    states = [
        _inside(child, point) != flip for child, flip in zip(children, complemented, strict=True)
    ]
    return all(states) if everywhere else any(states)


def _leaves(node):
    if node[0] == "leaf":
        return [node[1]]
    return [leaf for child in node[3] for leaf in _leaves(child)]


def exact_crossings(solid, origin, direction, t_min=0.0):
    """The exact crossings (t as mpf, ascending) of one world ray with a CSG tree, from t_min."""
    tree = _compile(solid)
    with mp.workdps(DIGITS):
        o, d = _mpf_vector(origin), _mpf_vector(direction)
        lo = mp.mpf(float(t_min))
        roots = sorted({t for leaf in _leaves(tree) for t in leaf.roots(o, d) if t >= lo})

        def state(t):
            return _inside(tree, [o[i] + t * d[i] for i in range(3)])

        crossings = []
        previous = state(lo)
        for k, t in enumerate(roots):
            after = (t + roots[k + 1]) / 2 if k + 1 < len(roots) else t + 1 + abs(t)
            now = state(after)
            if now != previous:
                crossings.append(t)
            previous = now
        return crossings


def exact_first(solid, origins, directions, t_min=0.0):
    """(N,) float64 t of the nearest exact crossing of each ray (inf where none)."""
    out = np.full(origins.shape[0], np.inf)
    for i in range(origins.shape[0]):
        found = exact_crossings(solid, origins[i], directions[i], t_min)
        if found:
            out[i] = float(found[0])
    return out
