"""Tessellation of analytic surfaces to a distance tolerance, with exact normals and UVs.

``tessellate(surface, tolerance)`` picks segment counts from the tolerance (the largest allowed
distance between mesh and surface) instead of raw counts, measures the result and refines until
the measured deviation is within the tolerance.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..csg.formula import csg_formula
from ..csg.tree import CSG
from ..formula.implicit import ImplicitFormula
from ..implicit import Cone, Cylinder, Plane, Quadric, Sphere, Torus
from ..parametric import ParametricSurface
from ..scene import Instance
from ..tolerances import (
    TESSELLATION_COARSEN_BELOW,
    TESSELLATION_COUNT_MARGIN,
    TESSELLATION_GROWTH,
    TESSELLATION_MAX_PASSES,
    TESSELLATION_MAX_SEGMENTS,
)
from ..validation import positive
from . import implicit
from .adaptive import tessellate_parametric, tessellate_patches
from .deviation import measure_deviation
from .mesh import PolyMesh, grid_mesh
from .octree import tessellate_formula
from .solids import SOLID_TYPES, tessellate_solid
from .superquadrics import SUPERQUADRIC_TYPES, tessellate_superquadric

if TYPE_CHECKING:
    from ..surface import Surface

_BUILDERS = {
    Sphere: implicit.sphere,
    Plane: implicit.plane,
    Cylinder: implicit.cylinder,
    Cone: implicit.cone,
    Torus: implicit.torus,
    Quadric: implicit.quadric,
}

__all__ = ["tessellate", "PolyMesh", "measure_deviation"]


def _build(patches, add_caps, segments):
    meshes = [grid_mesh(patch, *segments) for patch in patches]
    mesh = meshes[0] if len(meshes) == 1 else PolyMesh.concatenate(meshes)
    if add_caps is not None:
        mesh = add_caps(mesh, segments[0])
    return mesh


def tessellate(
    surface: Surface,
    tolerance: float,
    progress: Callable[[float, str], object] | None = None,
    **options: Any,
) -> PolyMesh:
    """A polygon mesh of ``surface`` whose largest distance to it is at most ``tolerance``.

    Parameters
    ----------
    surface : Sphere, Plane, Cylinder, Cone, Torus, Quadric (from ``Quadric.from_kind``), any
        ``ParametricSurface`` (adaptive quadtree, see ``adaptive.tessellate_parametric``, whose
        ``angle_tolerance`` and ``max_level`` may be passed as ``options``; a surface with
        ``patches``, such as ``BezierPatches``, goes through ``adaptive.tessellate_patches``),
        an ``ImplicitFormula`` (interval octree and marching tetrahedra, see
        ``octree.tessellate_formula``, whose ``max_leaves`` may be passed as an option), a CSG
        tree (meshed as its formula, ``core.csg.formula``), a ``Box``, ``Disc`` or ``Partial``
        (``solids.tessellate_solid``), a ``Superellipsoid`` or ``Supertoroid``
        (``superquadrics.tessellate_superquadric``), or an ``Instance`` of one of them.
    tolerance : float
        Largest allowed distance between mesh and surface, in the surface's length unit.
    progress : callable or None
        Called as ``progress(fraction, stage)`` — ``fraction`` a float in [0, 1] that only
        grows, ``stage`` a short word — between the steps of an adaptive tessellation, and once
        with ``(1.0, 'done')`` at the end of any tessellation; for a caller that shows progress.

    Returns
    -------
    PolyMesh
        With exact corner normals and UVs, ``max_deviation`` (measured) ≤ ``tolerance``, and
        ``segments`` the (u, v) resolution chosen.

    Raises
    ------
    ValueError
        For a non-positive tolerance, an untessellable surface, or a tolerance so small for the
        surface's size that more than ``TESSELLATION_MAX_SEGMENTS`` segments would be needed.
    """
    tolerance = positive("tolerance", tolerance)
    if progress is not None and not callable(progress):
        raise ValueError(f"progress must be callable or None, got {progress!r}")
    if isinstance(surface, Instance):
        return _tessellate_instance(surface, tolerance, progress=progress, **options)
    if isinstance(surface, CSG):
        # A CSG tree is meshed as the one formula of its primitives (core.csg.formula).
        surface = csg_formula(surface)
    if isinstance(surface, SUPERQUADRIC_TYPES):
        # Superellipsoid and supertoroid: Barr's parameterisation (superquadrics.py).
        return tessellate_superquadric(surface, tolerance, progress=progress)
    if isinstance(surface, ImplicitFormula):
        mesh = tessellate_formula(surface, tolerance, progress=progress, **options)
        if progress is not None:
            progress(1.0, "done")
        return mesh
    if isinstance(surface, SOLID_TYPES):
        # Box, Disc and partial primitives: parameter grids cut on their edges (solids.py).
        return tessellate_solid(surface, tolerance, progress=progress)
    if isinstance(surface, ParametricSurface):
        patches = getattr(surface, "patches", None)  # a patch set, e.g. BezierPatches
        if patches is not None:
            return tessellate_patches(patches, tolerance, progress=progress, **options)
        return tessellate_parametric(surface, tolerance, progress=progress, **options)
    mesh = _tessellate_primitive(surface, tolerance)
    if progress is not None:
        progress(1.0, "done")
    return mesh


def _tessellate_primitive(surface, tolerance):
    """A grid mesh of a primitive with a ``_BUILDERS`` entry, refined to ``tolerance``.

    Raises
    ------
    ValueError
        For a surface of a type without a builder.
    """
    builder = _BUILDERS.get(type(surface))
    if builder is None:
        raise ValueError(f"cannot tessellate a {type(surface).__name__}")
    patches, add_caps, segments, curved = builder(surface, tolerance)
    mesh, deviation, segments = _refine_segments(
        surface, tolerance, patches, add_caps, list(segments), curved
    )
    mesh.tolerance = tolerance
    mesh.max_deviation = deviation
    mesh.segments = {"u": segments[0], "v": segments[1]}
    return mesh


def _refine_segments(surface, tolerance, patches, add_caps, segments, curved):
    """Segment counts refined until the measured deviation meets ``tolerance``.

    Chord sag scales as 1/n²: each pass scales the curved directions' counts by
    √(deviation/tolerance) (at least ``TESSELLATION_GROWTH``), and a first mesh well within the
    tolerance is coarsened once toward it (kept only if the coarser one passes too).

    Parameters
    ----------
    surface : Surface
        The surface measured against (``measure_deviation``).
    tolerance : float
    patches : list of ParametricSurface
        The grids' patches (a ``_BUILDERS`` entry's).
    add_caps : callable(mesh, segments_u) or None
    segments : list of int
        Starting (u, v) counts.
    curved : (bool, bool)
        Which directions bend (only those are refined).

    Returns
    -------
    mesh : PolyMesh
    deviation : float
    segments : list of int
    """
    accepted = None
    accepted_coarsened = False
    for _ in range(TESSELLATION_MAX_PASSES):
        if max(segments) > TESSELLATION_MAX_SEGMENTS:
            raise ValueError(
                f"tolerance {tolerance:g} is too small for this surface: it needs more than "
                f"{TESSELLATION_MAX_SEGMENTS} segments per direction"
            )
        mesh = _build(patches, add_caps, segments)
        deviation = measure_deviation(surface, mesh)
        # Chord sag scales as 1/n²: the ratio deviation/tolerance says how far off n is.
        factor = float(np.sqrt(deviation / tolerance))
        if deviation <= tolerance:
            accepted = (mesh, deviation, segments)
            # A starting guess well below the tolerance (the quadrics' is generic) is coarsened
            # once toward it; the finer mesh stays if the coarser one fails.
            smaller = _coarser(segments, curved, factor)
            if factor > TESSELLATION_COARSEN_BELOW or smaller == segments or accepted_coarsened:
                break
            accepted_coarsened = True
            segments = smaller
            continue
        if accepted is not None:
            break
        factor = max(TESSELLATION_GROWTH, factor * TESSELLATION_COUNT_MARGIN)
        segments = _finer(segments, curved, factor)
    if accepted is None:
        raise ValueError(
            f"tessellation did not reach tolerance {tolerance:g} in "
            f"{TESSELLATION_MAX_PASSES} refinements (last deviation {deviation:g})"
        )
    return accepted


def _coarser(segments, curved, factor):
    """Counts for a mesh coarsened toward the tolerance (``factor`` = √(deviation/tolerance) < 1).

    Each curved direction's count n becomes ⌈n·factor·``TESSELLATION_COUNT_MARGIN``⌉, at least 3.
    """
    return [
        max(3, int(np.ceil(n * factor * TESSELLATION_COUNT_MARGIN))) if bent else n
        for n, bent in zip(segments, curved, strict=True)
    ]


def _finer(segments, curved, factor):
    """Counts for the next, finer pass: each curved count n times ``factor``, rounded up."""
    return [
        int(np.ceil(n * factor)) if bent else n for n, bent in zip(segments, curved, strict=True)
    ]


def _tessellate_instance(instance, tolerance, progress=None, **options):
    """Tessellate a placed surface: its local mesh mapped by world_from_local.

    The local tessellation is made to ``tolerance / ‖M‖`` so that, stretched by at most ‖M‖, it
    stays within ``tolerance``; for a rigid map ‖M‖ = 1 and the deviation is measured exactly.
    ``max_deviation`` is the local measurement times ‖M‖, a bound.
    """
    world_from_local = instance.world_from_local
    stretch = world_from_local.scale_bound()
    mesh = tessellate(instance.surface, tolerance / stretch, progress=progress, **options)
    corners = np.arange(mesh.corner_verts.shape[0])
    if world_from_local.determinant < 0:
        # A mirror turns every face's winding inside out: reverse each face's corners.
        starts = np.repeat(mesh.loop_starts, mesh.face_sizes)
        sizes = np.repeat(mesh.face_sizes, mesh.face_sizes)
        corners = starts + (sizes - 1 - (corners - starts))
    return PolyMesh(
        vertices=world_from_local.apply_points(mesh.vertices),
        face_sizes=mesh.face_sizes,
        corner_verts=mesh.corner_verts[corners],
        corner_normals=world_from_local.apply_normals(mesh.corner_normals[corners]),
        corner_uvs=mesh.corner_uvs[corners],
        face_parts=mesh.face_parts,
        tolerance=tolerance,
        max_deviation=mesh.max_deviation * stretch,
        segments=mesh.segments,
    )
