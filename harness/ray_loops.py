"""Blender's ray casts one ray at a time in a Python loop: the baselines the reports time.

Used by scripts/accuracy_report.py (docs/accuracy.md) and scripts/bench_kernels.py. Needs
Blender's module (mathutils), imported when a loop runs.
"""

import numpy as np


def bvh_loop(tree, origins, directions):
    """``BVHTree.ray_cast`` per ray: (N, 3) points and normals, NaN where it misses."""
    from mathutils import Vector

    points = np.full((len(origins), 3), np.nan)
    normals = np.full((len(origins), 3), np.nan)
    for i, (o, d) in enumerate(zip(origins.tolist(), directions.tolist(), strict=True)):
        location, normal, _, _ = tree.ray_cast(Vector(o), Vector(d))
        if location is not None:
            points[i] = location
            normals[i] = normal
    return points, normals


def scene_loop(scene, depsgraph, origins, directions):
    """``Scene.ray_cast`` per ray: (N, 3) points and normals, NaN where it misses."""
    from mathutils import Vector

    points = np.full((len(origins), 3), np.nan)
    normals = np.full((len(origins), 3), np.nan)
    for i, (o, d) in enumerate(zip(origins.tolist(), directions.tolist(), strict=True)):
        found, location, normal, _, _, _ = scene.ray_cast(depsgraph, Vector(o), Vector(d))
        if found:
            points[i] = location
            normals[i] = normal
    return points, normals
