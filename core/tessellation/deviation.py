"""Measure how far a tessellation strays from its exact surface: the one place for deviation.

Two measures, one per way a mesh knows its surface:

- :func:`measure_deviation`: the samples of :func:`sample_points` (edge midpoints, face
  centroids, quad diagonal midpoints) projected onto an implicit part's zero set by Newton
  steps (:func:`project_to_surface`): the implicit, solid and segment-count meshes;
- :func:`measure_cells`: per face of an adaptive parametric mesh, the samples' foot points on
  the patches found by Gauss–Newton from their parameters (:func:`foot_point_distances`,
  :func:`sample_distances`). The patches are a ``tessellation.adaptive`` forest, read through
  its ``evaluate``/``point`` methods, parameter ranges and ``size``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..tolerances import (
    ADAPTIVE_FOOT_POINT_CONVERGED,
    FOOT_POINT_DAMPING,
    FOOT_POINT_STEPS,
    PROJECTION_CONVERGED,
    PROJECTION_STEPS,
    TINY_POSITIVE,
)

if TYPE_CHECKING:
    from ..surface import Surface
    from .mesh import PolyMesh


def project_to_surface(surface, points, parts):
    """Move (M, 3) points onto the surface part's zero set by Newton steps along the gradient.

    p ← p − F(p)·∇F(p)/|∇F(p)|², the first-order foot point, ``PROJECTION_STEPS`` times. The
    result lies on the surface, so |p − projection| is an upper bound on the distance from p to
    the (untrimmed) surface; for spheres, cylinders and planes it is the distance itself.
    """
    projected = points.copy()
    size = float(np.abs(points).max(initial=0.0)) or 1.0
    for _ in range(PROJECTION_STEPS):
        value, _, gradient = surface._part_residual(projected, parts)
        squared = np.einsum("ij,ij->i", gradient, gradient)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(squared > 0.0, value / squared, 0.0)
        move = step[:, None] * gradient
        projected = projected - move
        # Newton converges quadratically: stop once the last move is at the rounding level.
        if np.abs(move).max(initial=0.0) <= PROJECTION_CONVERGED * size:
            break
    return projected


def sample_points(mesh):
    """Edge midpoints, face centroids and quad diagonal midpoints of every face.

    Returns
    -------
    points : (S, 3) float
    parts : (S,) int
        The part of the face each sample came from.
    """
    starts = mesh.loop_starts
    sizes = mesh.face_sizes
    corners = mesh.vertices[mesh.corner_verts]  # (L, 3)
    face_of_corner = np.repeat(np.arange(mesh.face_count), sizes)
    # The next corner of the same face, cyclically.
    local = np.arange(corners.shape[0]) - starts[face_of_corner]
    following = starts[face_of_corner] + (local + 1) % sizes[face_of_corner]
    edge_mid = 0.5 * (corners + corners[following])
    centroid = np.add.reduceat(corners, starts, axis=0) / sizes[:, None]
    quads = np.flatnonzero(sizes == 4)
    q = starts[quads]
    diagonals = np.concatenate(
        [0.5 * (corners[q] + corners[q + 2]), 0.5 * (corners[q + 1] + corners[q + 3])]
    )
    points = np.concatenate([edge_mid, centroid, diagonals])
    parts = np.concatenate(
        [mesh.face_parts[face_of_corner], mesh.face_parts, np.tile(mesh.face_parts[quads], 2)]
    )
    return points, parts


def measure_deviation(surface: Surface, mesh: PolyMesh) -> float:
    """Largest distance from the mesh's sample points to the surface, a float.

    Vertices lie on the surface by construction, so the samples between them (edge midpoints,
    face centroids, quad diagonal midpoints) are where the mesh strays farthest.

    Parameters
    ----------
    surface : Surface
        The surface the mesh approximates, in the mesh's frame.
    mesh : PolyMesh
        Its mesh.

    Returns
    -------
    float
        The largest distance, 0.0 for a mesh without faces.
    """
    points, parts = sample_points(mesh)
    projected = project_to_surface(surface, points, parts)
    return float(np.max(np.linalg.norm(points - projected, axis=1), initial=0.0))


def foot_point_distances(forest, part, points, u, v):
    """Distance from (M, 3) points to patches ``part`` by Gauss–Newton from parameters (u, v).

    At most ``FOOT_POINT_STEPS`` steps; a sample stops once its last step moved its surface
    point by no more than ``ADAPTIVE_FOOT_POINT_CONVERGED`` of the surface's size (see there:
    the distance then errs by far less than any tolerance, and only upward). The projected
    point lies on the surface, so the distance to it bounds the true distance from above; the
    better of the start and the projection is returned.
    """
    u, v = np.array(u, dtype=np.float64), np.array(v, dtype=np.float64)
    start = None
    active = np.arange(points.shape[0])
    converged = ADAPTIVE_FOOT_POINT_CONVERGED * forest.size
    for _ in range(FOOT_POINT_STEPS):
        if active.size == 0:
            break
        pa, ua, va = part[active], u[active], v[active]
        point, p_u, p_v = forest.evaluate(pa, ua, va)
        residual = point - points[active]
        if start is None:
            start = np.linalg.norm(residual, axis=1)
        a = np.einsum("ij,ij->i", p_u, p_u)
        b = np.einsum("ij,ij->i", p_u, p_v)
        c = np.einsum("ij,ij->i", p_v, p_v)
        damping = FOOT_POINT_DAMPING * (a + c) + TINY_POSITIVE
        a, c = a + damping, c + damping
        g_u = np.einsum("ij,ij->i", p_u, residual)
        g_v = np.einsum("ij,ij->i", p_v, residual)
        determinant = a * c - b * b
        new_u = ua - (c * g_u - b * g_v) / determinant
        new_v = va - (a * g_v - b * g_u) / determinant
        new_u = np.where(forest.wrap_u[pa], new_u, np.clip(new_u, forest.u0[pa], forest.u1[pa]))
        new_v = np.where(forest.wrap_v[pa], new_v, np.clip(new_v, forest.v0[pa], forest.v1[pa]))
        u[active], v[active] = new_u, new_v
        move = np.linalg.norm(p_u * (new_u - ua)[:, None] + p_v * (new_v - va)[:, None], axis=1)
        active = active[~(move <= converged)]  # NaN moves stay (and fail)
    if start is None:
        start = np.linalg.norm(forest.point(part, u, v) - points, axis=1)
    projected = np.linalg.norm(forest.point(part, u, v) - points, axis=1)
    return np.minimum(start, np.where(np.isfinite(projected), projected, np.inf))


def sample_distances(forest, part, points, u, v, tolerance):
    """Deviation of (M, 3) samples from parameters (u, v), projected only where it matters.

    The distance from a sample to the surface point at its own parameters, |P(u, v) − x|, is
    already an upper bound on its distance to the surface. Samples whose bound exceeds the
    tolerance are projected (``foot_point_distances``: they decide which cells split), and so
    are, in rounds, all samples whose bound exceeds the largest projected distance so far —
    so the largest value returned is the largest foot-point distance over all samples, as if
    every sample had been projected. The rest keep their bound (≤ both the tolerance and that
    largest distance). Returns (M,).
    """
    bound = np.linalg.norm(forest.point(part, u, v) - points, axis=1)
    distance = bound.copy()
    projected = np.zeros(bound.size, dtype=bool)
    todo = ~(bound <= tolerance)  # NaN bounds are projected too
    if not todo.any() and bound.size:
        # Nothing fails: start the search for the largest from the largest bounds.
        todo[np.argsort(bound)[-min(64, bound.size) :]] = True
    while todo.any():
        rows = np.flatnonzero(todo)
        distance[rows] = foot_point_distances(forest, part[rows], points[rows], u[rows], v[rows])
        projected[rows] = True
        finite = distance[projected]
        largest = float(np.max(finite[np.isfinite(finite)], initial=-np.inf))
        todo = ~projected & (bound > largest)
    return distance


def measure_cells(forest, mesh, corner_params, corner_part, tolerance):
    """Per-face deviation at edge midpoints and the centroid, (F,).

    An edge shared by two faces (same two vertices) is measured once, from the parameters of
    the first face that has it. A face's value is its largest foot-point distance where that
    exceeds the tolerance or is the mesh's largest; otherwise it may be an upper bound of it
    that is itself within the tolerance (``sample_distances``).
    """
    starts = mesh.loop_starts
    sizes = mesh.face_sizes
    face_of = np.repeat(np.arange(mesh.face_count), sizes)
    following = starts[face_of] + (np.arange(face_of.size) - starts[face_of] + 1) % sizes[face_of]
    a, b = mesh.corner_verts, mesh.corner_verts[following]
    edge_key = np.minimum(a, b) * mesh.vertices.shape[0] + np.maximum(a, b)
    _, first, inverse = np.unique(edge_key, return_index=True, return_inverse=True)
    corners = mesh.vertices[mesh.corner_verts]
    edge_points = 0.5 * (corners[first] + corners[following[first]])
    edge_params = 0.5 * (corner_params[first] + corner_params[following[first]])
    centroid = np.add.reduceat(corners, starts, axis=0) / sizes[:, None]
    centroid_params = np.add.reduceat(corner_params, starts, axis=0) / sizes[:, None]
    points = np.concatenate([edge_points, centroid])
    params = np.concatenate([edge_params, centroid_params])
    sample_part = np.concatenate([corner_part[first], corner_part[starts]])
    # Samples in patch order, so that every evaluation slices them without sorting.
    order = np.argsort(sample_part, kind="stable")
    distance = np.empty(sample_part.size)
    distance[order] = sample_distances(
        forest, sample_part[order], points[order], params[order, 0], params[order, 1], tolerance
    )
    per_face = np.maximum.reduceat(distance[: first.size][inverse.reshape(-1)], starts)
    return np.maximum(per_face, distance[first.size :])
