"""The parametric family P(u, v): points, analytic partials, cross-product normals."""

from .base import ParametricSurface
from .bezier import BezierPatch, BezierPatches
from .cone import ParametricCone
from .cylinder import ParametricCylinder
from .klein import KleinBottle
from .mobius import Mobius
from .newton import NewtonStats
from .revolution import Revolution
from .sphere import ParametricSphere
from .torus import ParametricTorus

__all__ = [
    "ParametricSurface",
    "ParametricSphere",
    "ParametricTorus",
    "ParametricCylinder",
    "ParametricCone",
    "Revolution",
    "BezierPatch",
    "BezierPatches",
    "Mobius",
    "KleinBottle",
    "NewtonStats",
]
