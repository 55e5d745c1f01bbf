r"""Constructive solid geometry: exact union, intersection and difference of closed solids.

``Union(*solids)``, ``Intersection(*solids)`` and ``Difference(solid, *subtracted)`` are core
surfaces like any other (``intersect``, ``occluded``, ``nearest_t``, ``bounds``, ``contains``,
``intervals``), built from closed solids: ``Sphere``, ``Torus``, ``Box``, ``Cylinder`` and
``Cone`` with caps, ellipsoid ``Quadric``\ s, the half-space of an infinite ``Plane``, an
``Instance`` of any of them (each operand placed by its own affine map) and other trees.

- :mod:`crossings` — every crossing of a ray with a solid, in order, with the inside state after
  each (``Crossings``; ``search`` finds a primitive's by repeated exact ``intersect``).
- :mod:`tree` — the interval logic that combines operands' crossings (``CSG`` and its three
  kinds), coincident faces resolved as one event.
"""

from .crossings import Crossings, check_solid, search
from .tree import CSG, Difference, Intersection, Union

__all__ = ["Crossings", "check_solid", "search", "CSG", "Union", "Intersection", "Difference"]
