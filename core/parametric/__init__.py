"""The parametric family P(u, v): points, analytic partials, cross-product normals."""

from .base import ParametricSurface
from .sphere import ParametricSphere

__all__ = ["ParametricSurface", "ParametricSphere"]
