"""Acceleration structures: a bounding volume hierarchy built and traversed in NumPy arrays."""

from .bvh import BVH, TraversalCounts, slab_crossings, widen_boxes

__all__ = ["BVH", "TraversalCounts", "slab_crossings", "widen_boxes"]
