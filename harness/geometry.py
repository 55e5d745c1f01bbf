"""Small geometry helpers of the scripts and tests: angles between normals, matrices."""

import numpy as np


def angles_rad(a, b, unsigned=False):
    """Angle between corresponding rows of ``a`` and ``b``, in radians, accurate near 0.

    atan2(|a×b|, a·b) rather than arccos(a·b), which loses about 3e-4 rad near 0 (Kahan, "How
    Futile are Mindless Assessments of Roundoff", 2006, §12). Rows need not be unit length.

    Parameters
    ----------
    a, b : (..., 3) float
        Vectors (normals); broadcast against each other. Computed in their own precision
        (float32 rows stay float32, as Blender stores them).
    unsigned : bool
        Angle between the lines rather than the vectors, atan2(|a×b|, |a·b|) in [0, π/2]: for
        normals whose orientation is not defined (one-sided parametric surfaces).

    Returns
    -------
    (...) float
        Angles in [0, π].
    """
    cosine = np.einsum("...i,...i", a, b)
    if unsigned:
        cosine = np.abs(cosine)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), cosine)


def angles_degrees(a, b, unsigned=False):
    """:func:`angles_rad` in degrees; same shapes."""
    return np.degrees(angles_rad(a, b, unsigned))


def look_at(position, target=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0)):
    """A camera's ``matrix_world`` looking from ``position`` at ``target``.

    Blender's camera convention: columns right, up, back (the camera looks down its −Z) and the
    position; ``up`` must not be parallel to the view direction.

    Parameters
    ----------
    position, target, up : (3,) float
        World coordinates.

    Returns
    -------
    tuple of 4 tuples of 4 floats
        The 4×4 ``world_from_camera`` matrix, rows first (as ``Camera(matrix_world=...)`` takes it).
    """
    position = np.asarray(position, float)
    forward = np.asarray(target, float) - position
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    world_from_camera = np.eye(4)
    world_from_camera[:3, 0], world_from_camera[:3, 1] = right, np.cross(right, forward)
    world_from_camera[:3, 2], world_from_camera[:3, 3] = -forward, position
    return tuple(map(tuple, world_from_camera))
