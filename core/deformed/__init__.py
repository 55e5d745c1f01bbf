"""Deformed surfaces D(S): Blender's Simple Deform modifier and surfaces under deformation stacks.

Affine placement alone is ``core.Instance`` (rays mapped once, t unchanged, normals by M⁻ᵀ);
this package adds the nonlinear maps, whose rays become curves in the undeformed space.
"""

from .simple_deform import AXES, MODES, SimpleDeform
from .surface import DeformedSurface

__all__ = ["SimpleDeform", "DeformedSurface", "MODES", "AXES"]
