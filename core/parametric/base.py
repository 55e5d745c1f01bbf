"""What every parametric surface P(u, v) shares: the contract of the parametric family.

A concrete surface supplies ``point`` and ``partials`` (analytic derivatives, never finite
differences), its ``domain`` and which parameters are ``periodic``; the unit normal is
∂P/∂u × ∂P/∂v normalised, with the correct limit where the cross product vanishes (poles,
apexes, collapsed patch edges), supplied by ``_singular_normal``.
"""

import numpy as np


class ParametricSurface:
    """Base of the parametric family P(u, v), (u, v) in ``domain``.

    Attributes
    ----------
    domain : ((u_min, u_max), (v_min, v_max))
    periodic : (bool, bool)
        Whether u and v wrap around (P(u_min, v) == P(u_max, v), and likewise for v).
    parts : tuple of str
        Part names for ``Hits.part``; a single patch has one.
    """

    domain = ((0.0, 1.0), (0.0, 1.0))
    periodic = (False, False)
    parts = ("surface",)

    def point(self, u, v):
        """P(u, v) for broadcastable parameter arrays, shape (..., 3)."""
        raise NotImplementedError

    def partials(self, u, v):
        """(∂P/∂u, ∂P/∂v), each of shape (..., 3), analytic."""
        raise NotImplementedError

    def normal(self, u, v):
        """Unit normal ∂P/∂u × ∂P/∂v / |…|, shape (..., 3); the limit where it vanishes.

        Never NaN and never a zero vector: where the cross product is zero or below the
        rounding level of the partials, ``_singular_normal`` gives the limit.
        """
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64),
                                   np.asarray(v, dtype=np.float64))
        p_u, p_v = self.partials(u, v)
        cross = np.cross(p_u, p_v)
        length = np.linalg.norm(cross, axis=-1)
        scale = np.linalg.norm(p_u, axis=-1) * np.linalg.norm(p_v, axis=-1)
        from ..tolerances import PARAMETRIC_SINGULAR
        singular = ~(length > PARAMETRIC_SINGULAR * scale)
        with np.errstate(invalid="ignore", divide="ignore"):
            normal = cross / length[..., None]
        if singular.any():
            normal[singular] = self._singular_normal(u[singular], v[singular])
        return normal

    def _singular_normal(self, u, v):
        """Limit of the unit normal at parameters where ∂P/∂u × ∂P/∂v vanishes, (M, 3)."""
        raise NotImplementedError(f"{type(self).__name__} has no singular points")

    def bounds(self):
        """Axis-aligned (lo (3,), hi (3,)) containing the whole surface."""
        raise NotImplementedError

    def transformed(self, matrix):
        """This surface placed by a world-from-local ``matrix`` (4×4 or ``Affine``)."""
        from ..scene import Instance
        return Instance(self, matrix)
