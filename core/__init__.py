"""Analytic Surfaces core: ray intersection, normals and tessellation in pure NumPy.

Never imports bpy or mathutils. Inside Blender it is reached as ``from .. import core``; tests and
scripts import it as the top-level package ``core`` with the repository root on ``sys.path``.
"""

from .affine import Affine
from .deformed import DeformedSurface, SimpleDeform
from .formula import (Formula, FormulaError, ImplicitFormula, ImplicitFormulaStats,
                      ParametricFormula, Superellipsoid, Supertoroid)
from .formula import parse as parse_formula
from .csg import CSG, Crossings, Difference, Intersection, Union
from .implicit import QUADRIC_KINDS, Box, Cone, Disc, Partial, Cylinder, ImplicitSurface, Plane, Quadric, Sphere, Torus
from .parametric import (BezierPatch, BezierPatches, KleinBottle, Mobius, NewtonStats,
                         ParametricCone, ParametricCylinder, ParametricSphere, ParametricSurface,
                         ParametricTorus, Revolution)
from .rays import Hits, Rays
from .offset import offset_origins
from .scene import Instance, Scene, TraversalStats
from .surface import HIT_FIELDS, Surface

__all__ = ["Surface", "HIT_FIELDS", "TraversalStats", "Rays", "Hits", "Affine", "Scene", "Instance", "offset_origins", "ImplicitSurface", "Sphere", "Plane",
           "Cylinder", "Cone", "Torus", "Quadric", "QUADRIC_KINDS",
           "ParametricSurface", "ParametricSphere",
           "ParametricTorus", "ParametricCylinder", "ParametricCone", "Revolution", "BezierPatch",
           "BezierPatches", "Mobius", "KleinBottle", "NewtonStats",
           "DeformedSurface", "SimpleDeform", "Formula", "FormulaError", "parse_formula",
           "ImplicitFormula", "ImplicitFormulaStats", "ParametricFormula",
           "Box", "Disc", "Partial", "Superellipsoid", "Supertoroid", "CSG", "Crossings", "Union", "Intersection", "Difference"]
