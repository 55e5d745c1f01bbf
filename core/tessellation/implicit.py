"""Parameterisations of the implicit primitives for tessellation, and their starting resolutions.

Each builder, ``builder(surface, tolerance)``, returns ``(patches, add_caps, segments, curved)``:
the grid patches (list of ``mesh.Patch``), a function ``add_caps(mesh, segments_u)`` adding cap
faces or None, the starting (u, v) segment counts (int, int) for ``tolerance``, and which of
(u, v) are curved directions (bool, bool), the ones ``core.tessellation`` refines. Vertex
positions follow Blender's own primitives (UV sphere, cylinder, cone, torus, plane with the
same parameters), so the two can be compared.
"""

import numpy as np

from ..implicit.quadric import UNBOUNDED_KINDS
from .mesh import Patch, disk_cap


def circle_segments(radius, tolerance):
    """Fewest segments whose chords stay within ``tolerance`` of a circle: r(1 − cos(π/n)) ≤ tol."""
    if tolerance >= radius:
        return 3
    return max(3, int(np.ceil(np.pi / np.arccos(1.0 - tolerance / radius))))


def _ring_ids(segments_u, row, nu_vertices_before=0):
    return nu_vertices_before + np.arange(segments_u)


# -- sphere and ellipsoid ------------------------------------------------------------------------
def _ellipsoid_patch(a, b, c):
    def evaluate(u, v):
        phi = 2.0 * np.pi * u
        lat = np.pi * (v - 0.5)
        cos_lat = np.where((v == 0.0) | (v == 1.0), 0.0, np.cos(lat))
        sin_lat = np.where(v == 0.0, -1.0, np.where(v == 1.0, 1.0, np.sin(lat)))
        points = np.stack([a * cos_lat * np.cos(phi), b * cos_lat * np.sin(phi), c * sin_lat], -1)
        gradient = points / np.array([a * a, b * b, c * c])
        return points, gradient / np.linalg.norm(gradient, axis=-1, keepdims=True)

    return Patch(evaluate, periodic_u=True, pole_v0=True, pole_v1=True)


def sphere(surface, tolerance):
    """Builder of a ``core.Sphere``: one UV patch, pole to pole (see the module's builders)."""
    r = surface.radius
    segments = circle_segments(r, 0.5 * tolerance)
    rings = max(2, circle_segments(r, 0.5 * tolerance) // 2)
    return [_ellipsoid_patch(r, r, r)], None, (segments, rings), (True, True)


# -- plane -----------------------------------------------------------------------------------------
def plane(surface, tolerance):
    """Builder of a finite ``core.Plane``: one flat patch, 1 × 1 segments, nothing curved."""
    if surface.size is None:
        raise ValueError("an infinite plane (size=None) cannot be tessellated: give it a size")
    half = 0.5 * surface.size

    def evaluate(u, v):
        u, v = np.broadcast_arrays(u, v)
        points = np.stack([half * (2.0 * u - 1.0), half * (2.0 * v - 1.0), np.zeros_like(u)], -1)
        normals = np.zeros_like(points)
        normals[..., 2] = 1.0
        return points, normals

    return [Patch(evaluate)], None, (1, 1), (False, False)


# -- cylinder and cone -----------------------------------------------------------------------------
def _frustum_patch(radius_bottom, radius_top, depth):
    half = 0.5 * depth
    slope = (radius_top - radius_bottom) / depth
    norm = np.sqrt(1.0 + slope * slope)

    def evaluate(u, v):
        u, v = np.broadcast_arrays(u, v)
        phi = 2.0 * np.pi * u
        w = radius_bottom + (radius_top - radius_bottom) * v
        points = np.stack([w * np.cos(phi), w * np.sin(phi), -half + depth * v], -1)
        normals = np.stack([np.cos(phi), np.sin(phi), np.full_like(phi, -slope)], -1) / norm
        return points, normals

    return Patch(evaluate, periodic_u=True, pole_v0=radius_bottom == 0.0, pole_v1=radius_top == 0.0)


def _frustum(radius_bottom, radius_top, depth, caps, tolerance):
    segments = circle_segments(max(radius_bottom, radius_top), tolerance)
    patch = _frustum_patch(radius_bottom, radius_top, depth)

    def add_caps(mesh, segments_u):
        if not caps:
            return mesh
        bottom_count = 1 if radius_bottom == 0.0 else segments_u
        if radius_bottom > 0.0:
            ring = np.arange(segments_u)
            mesh = mesh.with_faces(disk_cap(ring, mesh.vertices[ring], -1.0, 1, radius_bottom))
        if radius_top > 0.0:
            ring = bottom_count + np.arange(segments_u)
            mesh = mesh.with_faces(disk_cap(ring, mesh.vertices[ring], 1.0, 2, radius_top))
        return mesh

    return [patch], add_caps, (segments, 1), (True, False)


def cylinder(surface, tolerance):
    """Builder of a ``core.Cylinder``: its side as a frustum, with caps if it has them."""
    return _frustum(surface.radius, surface.radius, surface.depth, surface.caps, tolerance)


def cone(surface, tolerance):
    """Builder of a ``core.Cone``: its side as a frustum, with caps if it has them."""
    return _frustum(surface.radius1, surface.radius2, surface.depth, surface.caps, tolerance)


# -- torus -----------------------------------------------------------------------------------
def torus(surface, tolerance):
    """Builder of a ``core.Torus``: one doubly periodic patch, both directions curved."""
    R, r = surface.major_radius, surface.minor_radius

    def evaluate(u, v):
        phi, theta = 2.0 * np.pi * u, 2.0 * np.pi * v
        normals = np.stack(
            [
                np.cos(theta) * np.cos(phi),
                np.cos(theta) * np.sin(phi),
                np.sin(theta) * np.ones_like(phi),
            ],
            -1,
        )
        ring = R + r * np.cos(theta)
        points = np.stack(
            [ring * np.cos(phi), ring * np.sin(phi), r * np.sin(theta) * np.ones_like(phi)], -1
        )
        return points, normals

    segments = (circle_segments(R + r, 0.5 * tolerance), circle_segments(r, 0.5 * tolerance))
    return [Patch(evaluate, periodic_u=True, periodic_v=True)], None, segments, (True, True)


# -- quadrics --------------------------------------------------------------------------------
def _radial_limit(phi, a, b, X, Y):
    """Largest ρ with |a·ρ·cos φ| ≤ X and |b·ρ·sin φ| ≤ Y (inf where a factor vanishes)."""
    with np.errstate(divide="ignore"):
        return np.minimum(X / np.abs(a * np.cos(phi)), Y / np.abs(b * np.sin(phi)))


def _unit_gradient(quadric, points):
    shape = points.shape
    gradient = quadric.gradient(points.reshape(-1, 3)).reshape(shape)
    return gradient / np.linalg.norm(gradient, axis=-1, keepdims=True)


def _hyperboloid_one_patch(surface, a, b, c, box):
    """The one-sheet hyperboloid's patch, u the azimuth, v the height within the clip ``box``.

    Raises
    ------
    ValueError
        For a clip box that does not contain the waist ellipse.
    """
    X, Y, Z = box
    if X < a or Y < b:
        raise ValueError(
            f"clip_box ({X:g}, {Y:g}) must contain the waist ellipse with "
            f"semi-axes ({a:g}, {b:g}) of the hyperboloid"
        )

    def evaluate(u, v):
        u, v = np.broadcast_arrays(u, v)
        phi = 2.0 * np.pi * u
        # z range of this column: the box's Z, or where the section leaves the box in x, y.
        rho = _radial_limit(phi, a, b, X, Y)
        z_max = np.minimum(Z, c * np.sqrt(np.maximum(rho * rho - 1.0, 0.0)))
        z = z_max * (2.0 * v - 1.0)
        s = np.sqrt(1.0 + (z / c) ** 2)
        points = np.stack([a * s * np.cos(phi), b * s * np.sin(phi), z], -1)
        return points, _unit_gradient(surface, points)

    return Patch(evaluate, periodic_u=True)


def _sheet_patches(surface, two_sheets, a, b, c, box):
    """The patches of a two-sheet hyperboloid (two) or an elliptic paraboloid (one).

    u is the azimuth, v the radius from the pole (the sheet's vertex) to the clip ``box``.

    Raises
    ------
    ValueError
        For a two-sheet hyperboloid whose clip box does not reach past its vertices.
    """
    X, Y, Z = box
    if two_sheets and Z <= c:
        raise ValueError(
            f"clip_box Z = {Z:g} must exceed the vertex distance c = {c:g}: "
            f"the two-sheet hyperboloid lies in |z| ≥ c"
        )
    rho_z = np.sqrt((Z / c) ** 2 - 1.0) if two_sheets else np.sqrt(Z / c)

    def sheet(sign):
        def evaluate(u, v):
            u, v = np.broadcast_arrays(u, v)
            phi = 2.0 * np.pi * u
            rho = np.minimum(_radial_limit(phi, a, b, X, Y), rho_z) * v
            z = sign * c * np.sqrt(1.0 + rho * rho) if two_sheets else c * rho * rho
            points = np.stack([a * rho * np.cos(phi), b * rho * np.sin(phi), z], -1)
            return points, _unit_gradient(surface, points)

        return Patch(evaluate, periodic_u=True, pole_v0=True, flip=sign < 0)

    return [sheet(1.0), sheet(-1.0)] if two_sheets else [sheet(1.0)]


def _saddle_patch(surface, a, b, c, box):
    """The hyperbolic paraboloid z = c(x²/a² − y²/b²) over the clip ``box``'s x-y rectangle.

    Raises
    ------
    ValueError
        For a clip box too low for the saddle (it is trimmed in x and y only).
    """
    X, Y, Z = box
    z_needed = c * max(X * X / (a * a), Y * Y / (b * b))
    if Z < z_needed:
        raise ValueError(
            f"clip_box Z = {Z:g} must be at least c·max(X²/a², Y²/b²) = "
            f"{z_needed:g}: the saddle is trimmed in x and y only"
        )

    def evaluate(u, v):
        u, v = np.broadcast_arrays(u, v)
        x, y = X * (2.0 * u - 1.0), Y * (2.0 * v - 1.0)
        points = np.stack([x, y, c * (x * x / (a * a) - y * y / (b * b))], -1)
        return points, _unit_gradient(surface, points)

    return Patch(evaluate)


def quadric(surface, tolerance):
    """Builder of a ``core.Quadric`` made by ``Quadric.from_kind``: its kind's patch.

    Raises
    ------
    ValueError
        For a quadric not made by ``from_kind`` (no kind to parameterise).
    """
    if surface.kind is None:
        raise ValueError(
            "only quadrics made by Quadric.from_kind can be tessellated "
            "(a general coefficient quadric has no parameterisation here)"
        )
    a, b, c = surface.semi_axes
    kind = surface.kind
    size = float(max(a, b, c) if surface.clip_box is None else np.max(surface.clip_box))
    start = circle_segments(size, 0.5 * tolerance)
    if kind == "ELLIPSOID":
        start = circle_segments(max(a, b, c), 0.5 * tolerance)
        return [_ellipsoid_patch(a, b, c)], None, (start, max(2, start // 2)), (True, True)
    box = surface.clip_box
    if kind == "HYPERBOLOID_ONE_SHEET":
        patches = [_hyperboloid_one_patch(surface, a, b, c, box)]
    elif kind in ("HYPERBOLOID_TWO_SHEETS", "ELLIPTIC_PARABOLOID"):
        patches = _sheet_patches(surface, kind == "HYPERBOLOID_TWO_SHEETS", a, b, c, box)
    else:  # HYPERBOLIC_PARABOLOID
        patches = [_saddle_patch(surface, a, b, c, box)]
    return patches, None, (start, start), (True, True)


assert UNBOUNDED_KINDS  # the kinds above cover every unbounded kind of core.implicit.quadric
