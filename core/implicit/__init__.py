"""The implicit family F(x, y, z) = 0: quadrics and the torus."""

from .base import ImplicitSurface
from .box import Box
from .cone import Cone
from .cylinder import Cylinder
from .disc import Disc
from .partial import Partial
from .plane import Plane
from .quadric import KINDS as QUADRIC_KINDS, Quadric
from .sphere import Sphere
from .torus import Torus

__all__ = [
    "ImplicitSurface",
    "Box",
    "Disc",
    "Partial",
    "Sphere",
    "Plane",
    "Cylinder",
    "Cone",
    "Torus",
    "Quadric",
    "QUADRIC_KINDS",
]
