"""Measure how far a tessellation strays from its exact surface."""

import numpy as np

from ..tolerances import PROJECTION_CONVERGED, PROJECTION_STEPS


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


def measure_deviation(surface, mesh):
    """Largest distance from the mesh's sample points to the surface, a float.

    Vertices lie on the surface by construction, so the samples between them (edge midpoints,
    face centroids, quad diagonal midpoints) are where the mesh strays farthest.
    """
    points, parts = sample_points(mesh)
    projected = project_to_surface(surface, points, parts)
    return float(np.max(np.linalg.norm(points - projected, axis=1), initial=0.0))
