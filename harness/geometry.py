"""Small geometry helpers of the scripts and tests: angles between normals, matrices."""

import numpy as np


def angles_rad(a, b):
    """Angle between corresponding rows of ``a`` and ``b``, in radians, accurate near 0.

    atan2(|a×b|, a·b) rather than arccos(a·b), which loses about 3e-4 rad near 0 (Kahan, "How
    Futile are Mindless Assessments of Roundoff", 2006, §12). Rows need not be unit length.

    Parameters
    ----------
    a, b : (..., 3) float
        Vectors (normals); broadcast against each other.

    Returns
    -------
    (...) float
        Angles in [0, π].
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.einsum("...i,...i", a, b))


def angles_degrees(a, b):
    """:func:`angles_rad` in degrees; same shapes."""
    return np.degrees(angles_rad(a, b))
