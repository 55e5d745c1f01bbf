r"""Meshes of the superellipsoid and the supertoroid from their explicit parameterisations.

Both are ``ImplicitFormula``\ s (core/formula/solids.py), which the interval octree can mesh;
but their pinched (exponent above 2) and boxy (exponent toward 0) shapes are where an octree
needs the most cells and its deviation is hardest to certify, while both have a classic explicit
parameterisation (A. H. Barr, "Superquadrics and angle-preserving transformations", IEEE CG&A
1(1), 1981) with the signed power spow(c, p) = sign(c)·|c|^p:

- superellipsoid (|x|^(2/e) + |y|^(2/e))^(e/n) + |z|^(2/n) = 1:
  P(ω, η) = (spow(cos η, n)·spow(cos ω, e), spow(cos η, n)·spow(sin ω, e), spow(sin η, n)),
  ω ∈ [0, 2π), η ∈ [−π/2, π/2] (poles at η = ±π/2);
- supertoroid (|G − R|)^(2/n) + |z|^(2/n) = r^(2/n) with G = (|x|^(2/e) + |y|^(2/e))^(e/2):
  G = R + r·spow(cos η, n), P = (G·spow(cos ω, e), G·spow(sin ω, e), r·spow(sin η, n)),
  ω, η ∈ [0, 2π).

Substituting P into the formulas gives exactly 1 and r^(2/n): every vertex is on the surface to
rounding. Barr's parameterisation crowds samples where the shape turns fastest (the rounded
edges of a boxy one, the tips of a pinched one), which is where a chord mesh needs them.

Normals are the exact gradient of F, which at P(ω, η) is along (Barr's dual superquadric)
N = (spow(cos η, 2−n)·spow(cos ω, 2−e), spow(cos η, 2−n)·spow(sin ω, 2−e), spow(sin η, 2−n)),
for both (derived by the chain rule on F; the common positive factors drop out on
normalising). Where an exponent exceeds 2 the shape has creases (the gradient is unbounded
there) and the normal is undefined; a corner there takes the normal a ``PARAMETRIC_CUSP_STEP``
of the domain into its own face (the limit from that face's side), as the parametric families
do at cusps.

Deviation: every sample point s between vertices (edge midpoints, face centroids, quad diagonal
midpoints, ``deviation.sample_points``) is bounded by a point on the surface, the closer of
P(parameters of s) and the Newton foot of s on F (kept only where F vanishes there to rounding,
then with |F|/|∇F| added): either distance is an upper bound of s's distance to the surface.
"""

import numpy as np

from ..formula.solids import Superellipsoid, Supertoroid
from ..tolerances import (
    PARAMETRIC_CUSP_STEP,
    PROJECTION_STEPS,
    SUPERQUADRIC_ON_SURFACE,
    TESSELLATION_COUNT_MARGIN,
    TESSELLATION_GROWTH,
    TESSELLATION_MAX_PASSES,
    TESSELLATION_MAX_SEGMENTS,
)
from .deviation import sample_points
from .implicit import circle_segments
from .mesh import Patch, grid_mesh

#: The types :func:`tessellate_superquadric` meshes.
SUPERQUADRIC_TYPES = (Superellipsoid, Supertoroid)

__all__ = ["tessellate_superquadric", "SUPERQUADRIC_TYPES"]


def _spow(base, power):
    """sign(base)·|base|^power, elementwise (0 for base 0 and a positive power)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.sign(base) * np.abs(base) ** power


def _cos_sin(turns):
    """The cosine and sine of 2π·turns, exactly 0 and ±1 at the quarter turns.

    cos(π/2) is 6e-17 in float64, which spow(·, 2 − e) would blow up into a wrong, finite
    normal at a crease.
    """
    angle = 2.0 * np.pi * turns
    quarters = 4.0 * turns
    exact = quarters == np.round(quarters)
    k = np.mod(np.round(quarters), 4.0)
    cos = np.where(exact, np.choose(k.astype(np.int64), [1.0, 0.0, -1.0, 0.0]), np.cos(angle))
    sin = np.where(exact, np.choose(k.astype(np.int64), [0.0, 1.0, 0.0, -1.0]), np.sin(angle))
    return cos, sin


class _Shape:
    """P(u, v), its exact normal and F for one superquadric, u, v ∈ [0, 1]."""

    def __init__(self, surface):
        self.surface = surface
        self.e, self.n = surface.e, surface.n
        self.torus = isinstance(surface, Supertoroid)
        if self.torus:
            self.R, self.r = surface.major_radius, surface.minor_radius

    def angles(self, u, v):
        """The tuple (cos ω, sin ω, cos η, sin η) at (u, v), exact at the quarter turns."""
        cos_omega, sin_omega = _cos_sin(u)
        if self.torus:
            cos_eta, sin_eta = _cos_sin(v)
        else:
            # η = π(v − ½) is the turn fraction (v − ½)/2: from the south pole to the north.
            cos_eta, sin_eta = _cos_sin(0.5 * (v - 0.5))
        return cos_omega, sin_omega, cos_eta, sin_eta

    def points(self, u, v):
        cw, sw, ce, se = self.angles(u, v)
        e, n = self.e, self.n
        if self.torus:
            ring = self.R + self.r * _spow(ce, n)
            return np.stack([ring * _spow(cw, e), ring * _spow(sw, e), self.r * _spow(se, n)], -1)
        ring = _spow(ce, n)
        return np.stack([ring * _spow(cw, e), ring * _spow(sw, e), _spow(se, n)], -1)

    def raw_normals(self, u, v):
        """Unit N(u, v) (module docstring), NaN where it is undefined (a crease).

        The powers are taken as logarithms and scaled by the largest before exponentiating, so
        a component like (10⁻⁶)^(2−8) near a pinched pole neither overflows nor loses the
        others: N's direction is exact wherever it is defined.
        """
        cw, sw, ce, se = self.angles(u, v)
        e, n = self.e, self.n

        def log_power(base, power):
            # log|base|^power, with |0|^0 = 1 (log 0) and NaN-free: −inf for 0^positive,
            # +inf for 0^negative (unbounded: the crease).
            with np.errstate(divide="ignore", invalid="ignore"):
                logs = np.log(np.abs(base))
                return np.where(power == 0.0, 0.0, power * logs)

        ring = log_power(ce, 2.0 - n)
        with np.errstate(invalid="ignore"):  # +inf + −inf: a crease meets a zero, NaN
            logs = np.stack(
                [
                    ring + log_power(cw, 2.0 - e),
                    ring + log_power(sw, 2.0 - e),
                    log_power(se, 2.0 - n),
                ],
                -1,
            )
        signs = np.stack([np.sign(ce) * np.sign(cw), np.sign(ce) * np.sign(sw), np.sign(se)], -1)
        with np.errstate(invalid="ignore"):
            largest = np.max(logs, axis=-1, keepdims=True)
            defined = np.isfinite(largest) & ~np.isnan(logs).any(axis=-1, keepdims=True)
            scaled = signs * np.exp(np.where(defined, logs - largest, 0.0))
            length = np.linalg.norm(scaled, axis=-1, keepdims=True)
            return np.where(defined & (length > 0.0), scaled / length, np.nan)

    def evaluate(self, u, v):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        return self.points(u, v), self.raw_normals(u, v)

    def value_gradient(self, points):
        """F and ∇F of the formula at (M, 3) points (F as in core/formula/solids.py)."""
        x, y, z = points[:, 0], points[:, 1], points[:, 2]
        e, n = self.e, self.n
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
            s = ax ** (2.0 / e) + ay ** (2.0 / e)
            # d|c|^p/dc = p·spow(c, p − 1)
            dsx = (2.0 / e) * _spow(x, 2.0 / e - 1.0)
            dsy = (2.0 / e) * _spow(y, 2.0 / e - 1.0)
            dz = (2.0 / n) * _spow(z, 2.0 / n - 1.0)
            if self.torus:
                g = s ** (e / 2.0)
                dg = (e / 2.0) * s ** (e / 2.0 - 1.0)
                h = g - self.R
                dh = (2.0 / n) * _spow(h, 2.0 / n - 1.0)
                value = np.abs(h) ** (2.0 / n) + az ** (2.0 / n) - self.r ** (2.0 / n)
                gradient = np.stack([dh * dg * dsx, dh * dg * dsy, dz], -1)
            else:
                dw = (e / n) * s ** (e / n - 1.0)
                value = s ** (e / n) + az ** (2.0 / n) - 1.0
                gradient = np.stack([dw * dsx, dw * dsy, dz], -1)
        return value, gradient


def _corner_normals(shape, mesh):
    """Fill the corners whose normal is undefined (a crease) with the limit from their face."""
    normals = mesh.corner_normals
    bad = ~np.isfinite(normals).all(axis=1)
    if not bad.any():
        return
    faces = np.repeat(np.arange(mesh.face_count), mesh.face_sizes)
    centre = np.add.reduceat(mesh.corner_uvs, mesh.loop_starts, axis=0) / mesh.face_sizes[:, None]
    uv = mesh.corner_uvs[bad]
    inward = np.sign(centre[faces[bad]] - uv)
    # A pole corner sits at its face's middle u: any side of it is inside the face.
    inward = np.where(inward == 0.0, 1.0, inward)
    moved = uv + PARAMETRIC_CUSP_STEP * inward
    normals[bad] = shape.raw_normals(moved[:, 0], moved[:, 1])


def _sample_parameters(mesh):
    """The (u, v) of each of ``sample_points``' samples: the same averages of corner (u, v)."""
    starts, sizes = mesh.loop_starts, mesh.face_sizes
    uvs = mesh.corner_uvs
    faces = np.repeat(np.arange(mesh.face_count), sizes)
    local = np.arange(uvs.shape[0]) - starts[faces]
    following = starts[faces] + (local + 1) % sizes[faces]
    edge_mid = 0.5 * (uvs + uvs[following])
    centroid = np.add.reduceat(uvs, starts, axis=0) / sizes[:, None]
    q = starts[np.flatnonzero(sizes == 4)]
    diagonals = np.concatenate([0.5 * (uvs[q] + uvs[q + 2]), 0.5 * (uvs[q + 1] + uvs[q + 3])])
    return np.concatenate([edge_mid, centroid, diagonals])


def _deviation(shape, mesh):
    """Largest upper bound of the samples' distances to the surface (see the module docstring)."""
    samples, _ = sample_points(mesh)
    parameters = _sample_parameters(mesh)
    on_surface = shape.points(parameters[:, 0], parameters[:, 1])
    bound = np.linalg.norm(samples - on_surface, axis=1)
    # Newton foot on F: q ← q − F·∇F/|∇F|².
    foot = samples.copy()
    for _ in range(PROJECTION_STEPS):
        value, gradient = shape.value_gradient(foot)
        squared = np.einsum("ij,ij->i", gradient, gradient)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            move = (value / squared)[:, None] * gradient
        # Where F or ∇F is not finite (a crease) the foot stays: that sample keeps P's bound.
        foot = foot - np.where(np.isfinite(move).all(axis=1, keepdims=True), move, 0.0)
    value, gradient = shape.value_gradient(foot)
    with np.errstate(divide="ignore", invalid="ignore"):
        residual = np.abs(value) / np.linalg.norm(gradient, axis=1)
    landed = (
        np.isfinite(foot).all(axis=1)
        & (np.abs(value) <= SUPERQUADRIC_ON_SURFACE)
        & np.isfinite(residual)
    )
    newton = np.where(landed, np.linalg.norm(samples - foot, axis=1) + residual, np.inf)
    return float(np.max(np.minimum(bound, newton), initial=0.0))


def tessellate_superquadric(surface, tolerance, progress=None):
    """A grid mesh of a ``Superellipsoid`` or ``Supertoroid`` within ``tolerance`` of it.

    Parameters
    ----------
    surface : core.Superellipsoid or core.Supertoroid
    tolerance : float
        Largest allowed distance, positive (checked by the caller, ``tessellate``).
    progress : callable or None
        Called once as ``progress(1.0, 'done')``.

    Returns
    -------
    PolyMesh
        Exact corner normals (see the module docstring at creases), ``max_deviation`` the
        measured bound (≤ tolerance), ``segments`` the (u, v) counts.

    Raises
    ------
    ValueError
        For a tolerance needing more than ``TESSELLATION_MAX_SEGMENTS`` segments.
    """
    shape = _Shape(surface)
    patch, segments = _first_grid(shape, tolerance)
    deviation = best = np.inf
    misses = 0
    for _ in range(TESSELLATION_MAX_PASSES):
        if max(segments) > TESSELLATION_MAX_SEGMENTS:
            break
        mesh = grid_mesh(patch, *segments)
        _corner_normals(shape, mesh)
        deviation = _deviation(shape, mesh)
        misses += deviation >= best
        if misses == 2:
            # A second finer grid no closer than the best: the parameterisation crosses some
            # region faster than any grid here resolves (a boxy section on a knife-edge
            # profile), and finer grids would only cost memory. (One miss is allowed: at a
            # crease the bound need not shrink at every step.)
            raise ValueError(
                f"tessellation cannot reach tolerance {tolerance:g}: two finer "
                f"grids (the last {segments[0]} × {segments[1]}) came no closer than "
                f"deviation {best:g}; try other exponents"
            )
        best = min(best, deviation)
        if deviation <= tolerance:
            mesh.tolerance = tolerance
            mesh.max_deviation = deviation
            mesh.segments = {"u": segments[0], "v": segments[1]}
            if progress is not None:
                progress(1.0, "done")
            return mesh
        segments = _grown(segments, deviation, tolerance, misses)
    raise ValueError(
        f"tessellation did not reach tolerance {tolerance:g} within "
        f"{TESSELLATION_MAX_SEGMENTS} segments per direction (last deviation "
        f"{deviation:g})"
    )


def _first_grid(shape, tolerance):
    """The shape's parameter patch and its first (u, v) segment counts, from the chord sag.

    A supertoroid's grid is periodic both ways, its counts those of its major and minor
    circles; a superellipsoid's has poles at v = 0 and v = 1 and half as many rows.
    """
    if shape.torus:
        patch = Patch(shape.evaluate, periodic_u=True, periodic_v=True)
        segments = [
            circle_segments(shape.R + shape.r, 0.5 * tolerance),
            circle_segments(shape.r, 0.5 * tolerance),
        ]
    else:
        patch = Patch(shape.evaluate, periodic_u=True, pole_v0=True, pole_v1=True)
        around = circle_segments(1.0, 0.5 * tolerance)
        segments = [around, max(2, around // 2)]
    return patch, segments


def _grown(segments, deviation, tolerance, misses):
    """The next pass's (u, v) segment counts.

    Chord sag scales as 1/n²: grow both directions by √(deviation / tolerance), times
    ``TESSELLATION_COUNT_MARGIN``; once a grid missed, that law does not hold here, so by the
    least growth ``TESSELLATION_GROWTH`` only from then on.
    """
    factor = (
        TESSELLATION_GROWTH
        if misses
        else max(
            TESSELLATION_GROWTH,
            TESSELLATION_COUNT_MARGIN * float(np.sqrt(deviation / tolerance)),
        )
    )
    return [int(np.ceil(count * factor)) for count in segments]
