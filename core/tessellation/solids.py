"""Meshes of the solids and shapes without a builder in ``implicit``.

These are the box, the disc (annulus) and the partial primitives (``core.Partial``: a sweep
angle and z-limits, like PBRT-v4's shapes).

Every mesh is made of parameter grids (``mesh.grid_mesh``) whose iso-lines fall exactly on the
shape's edges: the box's faces are six planar quads; the disc is a polar grid (azimuth × radius);
a partial primitive is the grid of its own (u, v) parameterisation over the swept range only, so
its cut edges are grid lines on the limits (φ = 0, φ = phi_max, z = z_min, z = z_max), and its
end caps (a capped cylinder's or cone's) are polar sectors where the z range keeps them. A partial
shape gets no new caps over its cuts: it is an open surface, as PBRT's are. Coincident vertices of
the grids (the box's edges, a cap's rim on the side's rim) are welded, the corners keep their own
exact normals, so edges stay sharp.

Deviation
---------
Vertices lie on the surface, so the farthest points are between them. Two measures are taken and
the larger is kept as ``max_deviation``:

- the face samples projected onto the untrimmed surface (``deviation.measure_deviation``), which
  sees the sag of the curved directions;
- the sag of every boundary edge lying on a circle about Z (the disc's rims, the z-cuts, a cap's
  rim): its midpoint's distance to that circle. A flat disc's mesh lies in its plane, so the first
  measure alone would be 0 although the rim's chords cut corners; an annulus' inner chords pass
  through the hole, off the surface.

Segment counts start from the chord sag of circles (``implicit.circle_segments``) and grow in
the curved directions, by the measured ratio, until the larger measure is within the tolerance.
"""

import numpy as np

from ..implicit import Box, Cone, Cylinder, Disc, Partial, Sphere, Torus
from ..tolerances import (
    RIM_SAME_CIRCLE,
    TESSELLATION_COUNT_MARGIN,
    TESSELLATION_GROWTH,
    TESSELLATION_MAX_PASSES,
    TESSELLATION_MAX_SEGMENTS,
)
from .deviation import measure_deviation
from .implicit import circle_segments
from .mesh import Patch, PolyMesh, grid_mesh

#: Part indices of the capped cylinder and cone (``Cylinder.parts``, ``Cone.parts``).
_SIDE, _BOTTOM_CAP, _TOP_CAP = 0, 1, 2

__all__ = ["tessellate_solid", "SOLID_TYPES", "rim_deviation"]


# -- parameter grids -----------------------------------------------------------------------------
def _box_faces(box):
    """Six planar 1×1 patches, one per face in ``Box.parts`` order, wound outward."""
    patches = []
    size = box.size
    for part in range(6):
        axis, sign = part // 2, (1.0 if part % 2 else -1.0)
        # e_b × e_c = e_axis for the cyclic successors b, c: the +face takes (u, v) along (b, c),
        # the −face the same grid flipped.
        b, c = (axis + 1) % 3, (axis + 2) % 3

        def evaluate(u, v, axis=axis, sign=sign, b=b, c=c):
            u, v = np.broadcast_arrays(
                np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64)
            )
            points = np.empty(u.shape + (3,))
            points[..., axis] = sign * size[axis]
            points[..., b] = size[b] * (2.0 * u - 1.0)
            points[..., c] = size[c] * (2.0 * v - 1.0)
            normals = np.zeros_like(points)
            normals[..., axis] = sign
            return points, normals

        patches.append(Patch(evaluate, part=part, flip=sign < 0))
    return patches


def _sector_patch(radius, inner_radius, z, phi_max, normal_z, part):
    """The flat sector inner ≤ ρ ≤ radius, 0 ≤ φ ≤ phi_max in the plane ``z``, facing ±Z.

    u is φ / phi_max, v runs from the outer rim (0) to the inner one (1), as PBRT's disk's v
    does: ∂P/∂u × ∂P/∂v is then +Z, and a downward cap is the same grid flipped.
    """

    def evaluate(u, v):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        phi = phi_max * u
        rho = np.where(v == 1.0, inner_radius, radius + (inner_radius - radius) * v)
        points = np.stack([rho * np.cos(phi), rho * np.sin(phi), np.full_like(u, z)], -1)
        normals = np.zeros_like(points)
        normals[..., 2] = normal_z
        return points, normals

    return Patch(
        evaluate,
        part=part,
        periodic_u=phi_max == 2.0 * np.pi,
        pole_v1=inner_radius == 0.0,
        flip=normal_z < 0,
    )


def _end_value(v, low, high, inside):
    """``inside`` (a function of v), but exactly ``low`` at v = 0 and ``high`` at v = 1."""
    return np.where(v == 0.0, low, np.where(v == 1.0, high, inside))


def _sphere_patch(radius, sin_low, sin_high, phi_max):
    """The sphere over 0 ≤ φ ≤ phi_max and sin(latitude) in [sin_low, sin_high].

    The end rows get z = radius · sin exactly (the z-limit itself), so the cut edges lie on it.
    """
    low, high = np.arcsin(sin_low), np.arcsin(sin_high)

    def evaluate(u, v):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        phi = phi_max * u
        s = _end_value(v, sin_low, sin_high, np.sin(low + (high - low) * v))
        c = np.sqrt(np.maximum((1.0 - s) * (1.0 + s), 0.0))  # (1 − s)(1 + s): no cancellation
        normals = np.stack([c * np.cos(phi), c * np.sin(phi), s], -1)
        return radius * normals, normals

    return Patch(
        evaluate,
        periodic_u=phi_max == 2.0 * np.pi,
        pole_v0=sin_low == -1.0,
        pole_v1=sin_high == 1.0,
    )


def _frustum_patch(radius1, radius2, depth, z_low, z_high, phi_max):
    """The side of a cylinder or cone over 0 ≤ φ ≤ phi_max and z_low ≤ z ≤ z_high.

    radius1 is at z = −depth/2, radius2 at +depth/2; z is exactly the limits on the end rows.
    """
    half = 0.5 * depth
    slope = (radius2 - radius1) / depth  # dρ/dz
    norm = np.sqrt(1.0 + slope * slope)

    def rho_at(z):
        return radius1 + slope * (z + half) if radius1 != radius2 else np.full_like(z, radius1)

    def evaluate(u, v):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        phi = phi_max * u
        z = _end_value(v, z_low, z_high, z_low + (z_high - z_low) * v)
        rho = rho_at(z)
        # The apex's radius is exactly 0 (rounding of the slope formula could leave ~1e-17).
        rho = np.where(
            (z == -half) & (radius1 == 0.0), 0.0, np.where((z == half) & (radius2 == 0.0), 0.0, rho)
        )
        points = np.stack([rho * np.cos(phi), rho * np.sin(phi), z], -1)
        normals = np.stack([np.cos(phi), np.sin(phi), np.full_like(phi, -slope)], -1) / norm
        return points, normals

    return Patch(
        evaluate,
        periodic_u=phi_max == 2.0 * np.pi,
        pole_v0=z_low == -half and radius1 == 0.0,
        pole_v1=z_high == half and radius2 == 0.0,
    )


def _torus_patch(major, minor, theta_low, theta_high, phi_max, sin_low=None, sin_high=None):
    """The torus over 0 ≤ φ ≤ phi_max and tube angle θ in [theta_low, theta_high].

    ``sin_low``/``sin_high`` (when given) are sin θ at the ends exactly (the z-limits / minor),
    so the cut edges lie on z = z_min, z_max; cos θ there keeps the sign of cos θ_end.
    """
    whole = theta_high - theta_low == 2.0 * np.pi

    def evaluate(u, v):
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        phi = phi_max * u
        theta = theta_low + (theta_high - theta_low) * v
        s, c = np.sin(theta), np.cos(theta)
        for end, exact in ((0.0, sin_low), (1.0, sin_high)):
            if exact is not None:
                angle = theta_low if end == 0.0 else theta_high
                s = np.where(v == end, exact, s)
                c = np.where(
                    v == end,
                    np.copysign(np.sqrt(max((1.0 - exact) * (1.0 + exact), 0.0)), np.cos(angle)),
                    c,
                )
        ring = major + minor * c
        normals = np.stack([c * np.cos(phi), c * np.sin(phi), s], -1)
        points = np.stack([ring * np.cos(phi), ring * np.sin(phi), minor * s], -1)
        return points, normals

    return Patch(evaluate, periodic_u=phi_max == 2.0 * np.pi, periodic_v=whole)


def _tube_arcs(minor, z_min, z_max):
    """The ranges of tube angle θ with z = minor·sin θ in [z_min, z_max].

    Each is (θ_low, θ_high, sin_low or None, sin_high or None), θ measured from the outer
    equator.
    """
    low = max(z_min / minor, -1.0)
    high = min(z_max / minor, 1.0)
    if low <= -1.0 and high >= 1.0:
        return [(0.0, 2.0 * np.pi, None, None)]
    if high >= 1.0:  # one arc over the top: θ from asin(low) to π − it
        return [(np.arcsin(low), np.pi - np.arcsin(low), low, low)]
    if low <= -1.0:  # one arc under the bottom
        return [(np.pi - np.arcsin(high), 2.0 * np.pi + np.arcsin(high), high, high)]
    # Two arcs: the outer one (−π/2 < θ < π/2) and the inner one (π/2 < θ < 3π/2).
    return [
        (np.arcsin(low), np.arcsin(high), low, high),
        (np.pi - np.arcsin(high), np.pi - np.arcsin(low), high, low),
    ]


# -- per-shape plans: (patches, base segments (u, v) per patch, curved (u, v)) --------------------
def _plan_partial_sphere(surface, whole, tolerance, fraction):
    """The plan of a partial sphere: one latitude-longitude patch over its z band."""
    phi_max = surface.phi_max
    r = whole.radius
    sin_low = max(surface.z_min / r, -1.0)
    sin_high = min(surface.z_max / r, 1.0)
    if not sin_low < sin_high:
        raise ValueError(
            f"z_range ({surface.z_min:g}, {surface.z_max:g}) leaves nothing of "
            f"the sphere of radius {r:g}"
        )
    n = circle_segments(r, 0.5 * tolerance)
    span = (np.arcsin(sin_high) - np.arcsin(sin_low)) / np.pi
    return [
        (
            _sphere_patch(r, sin_low, sin_high, phi_max),
            [max(1, int(np.ceil(n * fraction))), max(1, int(np.ceil(0.5 * n * span)))],
            (True, True),
        )
    ]


def _plan_partial_frustum(surface, whole, tolerance, fraction):
    """The plan of a partial cylinder or cone: its side, and the caps the z range keeps."""
    phi_max = surface.phi_max
    if isinstance(whole, Cylinder):
        r1 = r2 = whole.radius
    else:
        r1, r2 = whole.radius1, whole.radius2
    half = 0.5 * whole.depth
    z_low, z_high = max(surface.z_min, -half), min(surface.z_max, half)
    if not z_low < z_high:
        raise ValueError(
            f"z_range ({surface.z_min:g}, {surface.z_max:g}) leaves nothing of "
            f"the {type(whole).__name__.lower()} of depth {whole.depth:g}"
        )
    u = max(1, int(np.ceil(circle_segments(max(r1, r2), tolerance) * fraction)))
    plan = [(_frustum_patch(r1, r2, whole.depth, z_low, z_high, phi_max), [u, 1], (True, False))]
    # The primitive's own caps, where the (closed) z range keeps their plane.
    if whole.caps and r1 > 0.0 and z_low == -half:
        plan.append(
            (_sector_patch(r1, 0.0, -half, phi_max, -1.0, _BOTTOM_CAP), [u, 1], (True, False))
        )
    if whole.caps and r2 > 0.0 and z_high == half:
        plan.append((_sector_patch(r2, 0.0, half, phi_max, 1.0, _TOP_CAP), [u, 1], (True, False)))
    return plan


def _plan_partial_torus(surface, whole, tolerance, fraction):
    """The plan of a partial torus: one patch per range of tube angle the z range keeps."""
    R, r = whole.major_radius, whole.minor_radius
    arcs = (
        _tube_arcs(r, surface.z_min, surface.z_max)
        if surface.z_min < r and surface.z_max > -r
        else []
    )
    if not arcs:
        raise ValueError(
            f"z_range ({surface.z_min:g}, {surface.z_max:g}) leaves nothing of "
            f"the torus of minor radius {r:g}"
        )
    u = max(1, int(np.ceil(circle_segments(R + r, 0.5 * tolerance) * fraction)))
    n = circle_segments(r, 0.5 * tolerance)
    return [
        (
            _torus_patch(R, r, low, high, surface.phi_max, s_low, s_high),
            [u, max(1, int(np.ceil(n * (high - low) / (2.0 * np.pi))))],
            (True, True),
        )
        for low, high, s_low, s_high in arcs
    ]


def _plan(surface, tolerance):
    """The patches of ``surface`` and each one's starting (u, v) segments and curved directions.

    Returns
    -------
    list of (Patch, [segments_u, segments_v], (curved_u, curved_v))
        Patches sharing an edge share the segment count along it (a cap's u and its side's u).
    """
    if isinstance(surface, Box):
        return [(patch, [1, 1], (False, False)) for patch in _box_faces(surface)]
    if isinstance(surface, Disc):
        n = circle_segments(surface.radius, tolerance)
        return [
            (
                _sector_patch(surface.radius, surface.inner_radius, 0.0, 2.0 * np.pi, 1.0, 0),
                [n, 1],
                (True, False),
            )
        ]
    whole = surface.surface
    fraction = surface.phi_max / (2.0 * np.pi)
    if isinstance(whole, Sphere):
        return _plan_partial_sphere(surface, whole, tolerance, fraction)
    if isinstance(whole, (Cylinder, Cone)):
        return _plan_partial_frustum(surface, whole, tolerance, fraction)
    if isinstance(whole, Torus):
        return _plan_partial_torus(surface, whole, tolerance, fraction)
    raise ValueError(
        f"cannot tessellate a partial {type(whole).__name__}: only partial spheres, "
        f"cylinders, cones and tori have a parameterisation here"
    )


#: The types :func:`tessellate_solid` meshes (``core.tessellation.tessellate`` dispatches them).
SOLID_TYPES = (Box, Disc, Partial)


# -- welding and the rim measure ----------------------------------------------------------------
def _welded(mesh):
    """``mesh`` with bit-identical vertex positions merged (the corners keep their normals)."""
    unique, inverse = np.unique(mesh.vertices, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    mesh.vertices = unique
    mesh.corner_verts = inverse[mesh.corner_verts]
    return mesh


def _boundary_edges(mesh):
    """(E, 2) vertex pairs of the edges used by exactly one face."""
    starts = mesh.loop_starts
    sizes = mesh.face_sizes
    face_of_corner = np.repeat(np.arange(mesh.face_count), sizes)
    local = np.arange(mesh.corner_verts.shape[0]) - starts[face_of_corner]
    following = starts[face_of_corner] + (local + 1) % sizes[face_of_corner]
    edges = np.sort(np.stack([mesh.corner_verts, mesh.corner_verts[following]], 1), axis=1)
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    return unique[counts == 1]


def rim_deviation(mesh):
    """Largest distance from a boundary edge's midpoint to the circle about Z its ends lie on.

    Only boundary edges whose two ends have the same z and the same distance ρ from the Z axis
    (to within rounding of that size) are arcs of such a circle: the disc's rims, z-cuts, caps'
    rims. The distance of the midpoint (at that z) to the circle is |ρ − ρ_mid|.

    Parameters
    ----------
    mesh : PolyMesh

    Returns
    -------
    float
        0.0 where there is no such edge.
    """
    edges = _boundary_edges(mesh)
    if edges.shape[0] == 0:
        return 0.0
    a, b = mesh.vertices[edges[:, 0]], mesh.vertices[edges[:, 1]]
    rho_a, rho_b = np.hypot(a[:, 0], a[:, 1]), np.hypot(b[:, 0], b[:, 1])
    scale = np.maximum(np.abs(a).max(axis=1), np.abs(b).max(axis=1))
    same = RIM_SAME_CIRCLE * scale  # rounding of the end points
    on_circle = (np.abs(a[:, 2] - b[:, 2]) <= same) & (np.abs(rho_a - rho_b) <= same)
    middle = 0.5 * (a + b)
    sag = np.abs(0.5 * (rho_a + rho_b) - np.hypot(middle[:, 0], middle[:, 1]))
    return float(np.max(sag[on_circle], initial=0.0))


def _build(plan, segments):
    meshes = [
        grid_mesh(patch, *counts) for (patch, _, _), counts in zip(plan, segments, strict=True)
    ]
    mesh = meshes[0] if len(meshes) == 1 else PolyMesh.concatenate(meshes)
    return _welded(mesh)


def tessellate_solid(surface, tolerance, progress=None):
    """A mesh of a ``Box``, ``Disc`` or ``Partial`` within ``tolerance`` of it.

    See the module docstring for how each is gridded.

    Parameters
    ----------
    surface : core.Box, core.Disc or core.Partial (of a Sphere, Cylinder, Cone or Torus)
    tolerance : float
        Largest allowed distance, positive (checked by the caller, ``tessellate``).
    progress : callable or None
        Called once as ``progress(1.0, 'done')``.

    Returns
    -------
    PolyMesh
        Exact corner normals, ``max_deviation`` the larger of the two measures (≤ tolerance),
        ``segments`` the first patch's (u, v) counts.

    Raises
    ------
    ValueError
        For a partial primitive other than those above, a z range that leaves nothing, or a
        tolerance needing more than ``TESSELLATION_MAX_SEGMENTS`` segments.
    """
    plan = _plan(surface, tolerance)
    segments = [list(counts) for _, counts, _ in plan]
    deviation = np.inf
    for _ in range(TESSELLATION_MAX_PASSES):
        if max(max(counts) for counts in segments) > TESSELLATION_MAX_SEGMENTS:
            break
        mesh = _build(plan, segments)
        deviation = max(measure_deviation(surface, mesh), rim_deviation(mesh))
        if deviation <= tolerance:
            mesh.tolerance = tolerance
            mesh.max_deviation = deviation
            mesh.segments = {"u": segments[0][0], "v": segments[0][1]}
            if progress is not None:
                progress(1.0, "done")
            return mesh
        # Chord sag scales as 1/n²: grow every curved direction by √(deviation / tolerance).
        factor = max(
            TESSELLATION_GROWTH, TESSELLATION_COUNT_MARGIN * float(np.sqrt(deviation / tolerance))
        )
        segments = [
            [
                int(np.ceil(n * factor)) if bent else n
                for n, bent in zip(counts, curved, strict=True)
            ]
            for counts, (_, _, curved) in zip(segments, plan, strict=True)
        ]
    raise ValueError(
        f"tessellation did not reach tolerance {tolerance:g} within "
        f"{TESSELLATION_MAX_SEGMENTS} segments per direction (last deviation "
        f"{deviation:g})"
    )
