"""Analytic Surfaces core: ray intersection, normals and tessellation in pure NumPy.

Never imports bpy or mathutils. Inside Blender it is reached as ``from .. import core``; tests and
scripts import it as the top-level package ``core`` with the repository root on ``sys.path``.
"""

from .affine import Affine
from .csg import CSG, Crossings, Difference, Intersection, Union
from .deformed import DeformedSurface, SimpleDeform
from .formula import (
    Formula,
    FormulaError,
    ImplicitFormula,
    ImplicitFormulaStats,
    ParametricFormula,
    Superellipsoid,
    Supertoroid,
    parse as parse_formula,
)
from .implicit import (
    QUADRIC_KINDS,
    Box,
    Cone,
    Cylinder,
    Disc,
    ImplicitSurface,
    Partial,
    Plane,
    Quadric,
    Sphere,
    Torus,
)
from .offset import offset_origins
from .parametric import (
    BezierPatch,
    BezierPatches,
    KleinBottle,
    Mobius,
    NewtonStats,
    ParametricCone,
    ParametricCylinder,
    ParametricSphere,
    ParametricSurface,
    ParametricTorus,
    Revolution,
)
from .rays import Hits, Rays
from .scene import Instance, Scene, TraversalStats
from .surface import HIT_FIELDS, Surface

__all__ = [
    "Surface",
    "HIT_FIELDS",
    "TraversalStats",
    "Rays",
    "Hits",
    "Affine",
    "Scene",
    "Instance",
    "offset_origins",
    "ImplicitSurface",
    "Sphere",
    "Plane",
    "Cylinder",
    "Cone",
    "Torus",
    "Quadric",
    "QUADRIC_KINDS",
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
    "DeformedSurface",
    "SimpleDeform",
    "Formula",
    "FormulaError",
    "parse_formula",
    "ImplicitFormula",
    "ImplicitFormulaStats",
    "ParametricFormula",
    "Box",
    "Disc",
    "Partial",
    "Superellipsoid",
    "Supertoroid",
    "CSG",
    "Crossings",
    "Union",
    "Intersection",
    "Difference",
]
