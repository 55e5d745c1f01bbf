"""Acceleration structures: a bounding volume hierarchy built and traversed in NumPy arrays."""

from .bvh import BVH, TraversalCounts, widen_boxes

__all__ = ["BVH", "TraversalCounts", "widen_boxes"]
