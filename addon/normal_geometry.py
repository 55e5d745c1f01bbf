"""Pure geometry of the normal check (:mod:`.normal_check`): no Blender data, no bpy.

Angles between normals, face normals of a polygon mesh given as arrays, local → world maps of a
placed or deformed surface, and the exact projection of points onto a surface along their normal
lines.
"""

import numpy as np

from .. import core


def angles_degrees(a, b):
    """Angle between matching rows of ``a`` and ``b``, accurate near 0° and 180°.

    atan2(|a × b|, a · b) rather than arccos of the normalised dot product, which loses half the
    digits near 0 (Kahan, "How Futile are Mindless Assessments of Roundoff in Floating-Point
    Computation?", 2006).

    Parameters
    ----------
    a, b : (n, 3) float
        Non-zero vectors, of any length.

    Returns
    -------
    (n,) float
        Degrees in [0, 180].
    """
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    return np.degrees(np.arctan2(cross, np.einsum("ij,ij->i", a, b)))


def world_maps(surface):
    """(points, normals, naive) maps local → world for an Instance or a DeformedSurface.

    Parameters
    ----------
    surface : core.Instance or core.DeformedSurface

    Returns
    -------
    points : callable, (n, 3) local points → (n, 3) world points
    normals : callable, (points, normals) → (n, 3) exact world normals (M⁻ᵀ·n or J⁻ᵀ·n)
    naive : callable, (points, normals) → (n, 3) normals mapped like vectors (M·n or J·n)
    """
    if isinstance(surface, core.Instance):
        affine = surface.world_from_local
        return (
            affine.apply_points,
            lambda p, n: affine.apply_normals(n),
            lambda p, n: affine.apply_vectors(n),
        )
    return (
        surface.apply,
        surface.map_normals,
        lambda p, n: np.einsum("nij,nj->ni", surface.jacobian(p), n),
    )


def face_normals(positions, corner_vert, loop_start, loop_total, faces):
    """Newell normals (unnormalised) of the given faces.

    Newell's method (Sutherland, Sproull and Schumacker, "A Characterization of Ten Hidden-Surface
    Algorithms", 1974) is exact for planar faces and a least-squares normal for non-planar ones.

    Parameters
    ----------
    positions : (V, 3) float
    corner_vert : (L,) int
        Vertex of each corner.
    loop_start, loop_total : (P,) int
        First corner and corner count of each face.
    faces : (F,) int
        The faces wanted.

    Returns
    -------
    (F, 3) float
    """
    normals = np.zeros((faces.size, 3))
    for total in np.unique(loop_total[faces]):
        rows = np.flatnonzero(loop_total[faces] == total)
        corners = loop_start[faces[rows]][:, None] + np.arange(total)[None, :]
        p = positions[corner_vert[corners]]
        q = np.roll(p, -1, axis=1)
        normals[rows] = np.stack(
            [
                ((p[..., 1] - q[..., 1]) * (p[..., 2] + q[..., 2])).sum(1),
                ((p[..., 2] - q[..., 2]) * (p[..., 0] + q[..., 0])).sum(1),
                ((p[..., 0] - q[..., 0]) * (p[..., 1] + q[..., 1])).sum(1),
            ],
            1,
        )
    return normals


def triangle_error(positions, corner_vert, loop_start, loop_total, faces, exact):
    """Largest angle to ``exact`` of the triangles (i, i+1, i+2) of each face, (F,) degrees.

    Blender ray casts triangles, so a non-planar quad answers with one of its two triangle
    splits' normals, not the face normal; these triangles cover both splits.

    Parameters
    ----------
    positions, corner_vert, loop_start, loop_total, faces
        As for :func:`face_normals`.
    exact : (F, 3) float
        The normal each face is compared with.

    Returns
    -------
    (F,) float
    """
    worst = np.zeros(faces.size)
    for total in np.unique(loop_total[faces]):
        rows = np.flatnonzero(loop_total[faces] == total)
        corners = loop_start[faces[rows]][:, None] + np.arange(total)[None, :]
        p = positions[corner_vert[corners]]
        a, b, c = p, np.roll(p, -1, axis=1), np.roll(p, -2, axis=1)
        normals = np.cross(b - a, c - b)
        for i in range(total):
            worst[rows] = np.maximum(worst[rows], angles_degrees(normals[:, i], exact[rows]))
    return worst


def project_along_normals(surface, points, normals, reach):
    """Nearest surface point along each normal line within ``reach``, in the surface's frame.

    The nearer of the first hits going out (along ``normals``) and going in (against them).

    Parameters
    ----------
    surface : core surface
    points, normals : (n, 3) float
        Start points and unit directions.
    reach : float
        Largest distance searched each way.

    Returns
    -------
    distance : (n,) float, inf where nothing is within reach
    point, normal : (n, 3) float, the hit's point and exact normal (NaN where none)
    """
    outward = surface.intersect(core.Rays(points, normals, t_max=reach))
    inward = surface.intersect(core.Rays(points, -normals, t_max=reach))
    take_out = (outward.t <= inward.t)[:, None]
    distance = np.minimum(outward.t, inward.t)  # unit directions: t is the distance
    return (
        distance,
        np.where(take_out, outward.point, inward.point),
        np.where(take_out, outward.normal, inward.normal),
    )
