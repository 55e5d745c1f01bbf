"""Compare an analytic object's exact world normals with what Blender reports.

For sample points on the surface as the user sees it (definition, Simple Deform stack, evaluated
``matrix_world``; see :mod:`.world_surface`), the exact world normal J⁻ᵀ·n is compared with

1. ``mesh``: Blender's corner normals of the evaluated (depsgraph) mesh, taken to world space by
   the inverse transpose of ``matrix_world``;
2. ``ray_cast``: the normal ``Scene.ray_cast`` returns for a ray aimed at the sample point along
   the exact normal (Blender 4.2 maps it by the plain matrix: wrong under non-uniform scale);
3. ``naive``: the local normal mapped like a vector, J·n — the error the inverse transpose
   avoids; shown for reference, never flagged.

Sample points: random points inside random preview faces, each projected exactly onto the
analytic surface: the nearest hit along the interpolated preview normal line, searched both ways
(not the first hit of a ray from outside, which can be another part in front).

The mesh must be a tessellation of the definition: a sample farther than ``MISMATCH_FACTOR``
allowed deviations from the surface (or with no surface near it) flags the object as a
*mismatch* (a sphere definition on a cube mesh, a mesh left from before a refused edit). Objects
that are not meshes, and empty meshes, are reported as not checked (flagged), never a traceback.

Expected error: per sample, the angle between the exact normal and the normal of the facet
involved (the sample's own face for ``mesh``, the face hit for ``ray_cast``), computed here from
the evaluated world positions; for ``mesh``, which interpolates corner normals, also the largest
angle between the exact normals at the sample and at the corners it is interpolated from
(computed here by projecting the corners). A method is *flagged* when any sample exceeds its
expected error plus ``ANGLE_FLOOR_DEGREES`` (float32 storage and int16 custom normals). The
report shows the largest expected error beside each method's mean and largest angle.

Known finding, measured (see :data:`.normal_report.KEPT_NORMALS_NOTE`): on Blender 4.5+ the preview
stores exact float custom normals (``custom_normal``, FLOAT_VECTOR), and Simple Deform leaves them
as stored: the evaluated corner normals are the undeformed ones, so the shading of a deformed
preview is wrong and ``mesh`` is flagged. Blender 4.2's int16 custom normals are stored relative to
each corner's frame and follow the deformation. The check adds a note naming the cause when it
measures it (evaluated corner normals equal to the undeformed preview's); the panel warns from the
data alone (:func:`shading_warning`).

This module reads Blender data (meshes, matrices, ``Scene.ray_cast``); the pure geometry is in
:mod:`.normal_geometry`, the results and their text in :mod:`.normal_report`, the limits in
:mod:`.limits`.
"""

from dataclasses import dataclass

import numpy as np

from .. import core
from . import boolean, normal_geometry, normal_report, world_surface
from .limits import (
    ANGLE_FLOOR_DEGREES,
    DEFAULT_SAMPLES,
    FLOAT32_SLACK,
    JUNCTION_DEGREES,
    MISMATCH_FACTOR,
    RAY_OFFSET,
    SAMPLE_OFFSET,
)
from .normal_geometry import angles_degrees
from .normal_report import ObjectResult, verdict

#: Re-exported for the panel and tests, which read it as normal_check.SHADING_WARNING.
SHADING_WARNING = normal_report.SHADING_WARNING


def _array(collection, attribute, width, dtype):
    flat = np.empty(len(collection) * width, dtype=dtype)
    collection.foreach_get(attribute, flat)
    return flat.reshape(-1, width) if width > 1 else flat


@dataclass
class _Meshes:
    """What the check reads from Blender: the evaluated mesh and the preview mesh.

    Attributes
    ----------
    world_from_local : core.Affine
        The evaluated ``matrix_world``.
    positions : (V, 3) float64
        Evaluated vertex positions, local frame.
    corner_vert : (L,) int32
        Vertex of each corner (loop) of the evaluated mesh.
    corner_normals : (L, 3) float64
        Blender's evaluated corner normals, local frame.
    loop_start, loop_total : (F,) int32
        First corner and corner count of each face.
    preview : (V, 3) float64
        The preview mesh's own vertex positions (before modifiers).
    preview_normals : (L, 3) float64
        The preview mesh's own corner normals (as written, before modifiers).
    """

    world_from_local: core.Affine
    positions: np.ndarray
    corner_vert: np.ndarray
    corner_normals: np.ndarray
    loop_start: np.ndarray
    loop_total: np.ndarray
    preview: np.ndarray
    preview_normals: np.ndarray


@dataclass
class _Projection:
    """How points of the preview are put onto the exact surface.

    Attributes
    ----------
    local_surface : core surface
        The analytic surface in the object's local frame.
    normals_to_world : callable
        ``(points (S, 3), normals (S, 3)) -> (S, 3)``: exact local normals to unit world
        normals (J⁻ᵀ·n, :func:`.normal_geometry.world_maps`).
    offset : float
        How far along each normal line the surface is searched, local units.
    """

    local_surface: object
    normals_to_world: object
    offset: float

    def project(self, points, normals):
        """The surface point nearest each point along its normal line (distance, point, normal).

        The nearer of the first hits going out and going in. (A single ray from outside takes
        the first hit along it, which on the teapot can be another part lying in front: the lid
        over the body's rim, 178° off.)
        """
        return normal_geometry.project_along_normals(
            self.local_surface, points, normals, self.offset
        )


def _not_checkable(obj):
    """Why ``obj`` cannot be checked (not a mesh, an empty mesh), or ``''``."""
    if obj.type != "MESH":
        return (
            f"'{obj.name}' is a {obj.type.title()} object: only mesh objects "
            f"preview an analytic surface"
        )
    if len(obj.data.polygons) == 0:
        return (
            f"'{obj.name}' has an empty mesh: there are no preview faces to compare "
            f"(edit a parameter to regenerate the preview)"
        )
    return ""


def _read_meshes(obj, depsgraph):
    """Read the evaluated mesh (freed again at once) and the preview mesh of ``obj``."""
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        world_from_local = core.Affine(world_surface.matrix_array(evaluated.matrix_world))
        positions = _array(mesh.vertices, "co", 3, np.float32).astype(np.float64)
        corner_vert = _array(mesh.loops, "vertex_index", 1, np.int32)
        corner_normals = _array(mesh.corner_normals, "vector", 3, np.float32).astype(np.float64)
        loop_start = _array(mesh.polygons, "loop_start", 1, np.int32)
        loop_total = _array(mesh.polygons, "loop_total", 1, np.int32)
    finally:
        evaluated.to_mesh_clear()
    return _Meshes(
        world_from_local,
        positions,
        corner_vert,
        corner_normals,
        loop_start,
        loop_total,
        world_surface.mesh_vertices(obj.data),
        _array(obj.data.corner_normals, "vector", 3, np.float32).astype(np.float64),
    )


def _sample_faces(meshes, samples, seed):
    """Random preview faces, three corners of each and interior barycentric weights.

    Returns
    -------
    faces : (S,) int
        Distinct faces, ``S = min(samples, face count)``.
    corners : (S, 3) int
        Each face's first, middle and last corner.
    weights : (S, 3) float64
        Barycentric weights of those corners (Dirichlet(4, 4, 4): inside the face).
    guess_p, guess_n : (S, 3) float64
        The sample points on the preview and their interpolated unit preview normals.
    """
    rng = np.random.default_rng(seed)
    loop_start, loop_total = meshes.loop_start, meshes.loop_total
    faces = rng.choice(len(loop_start), size=min(samples, len(loop_start)), replace=False)
    corners = np.stack(
        [
            loop_start[faces],
            loop_start[faces] + loop_total[faces] // 2,
            loop_start[faces] + loop_total[faces] - 1,
        ],
        axis=1,
    )
    weights = rng.dirichlet(np.full(3, 4.0), size=faces.size)
    guess_p = np.einsum("fk,fki->fi", weights, meshes.preview[meshes.corner_vert[corners]])
    guess_n = np.einsum("fk,fki->fi", weights, meshes.preview_normals[corners])
    guess_n /= np.linalg.norm(guess_n, axis=1, keepdims=True)
    return faces, corners, weights, guess_p, guess_n


def _mismatch(obj, distance, size, offset_local):
    """Whether the preview is a tessellation of the definition: the limit, who keeps it, why not.

    Parameters
    ----------
    obj : bpy.types.Object
        The analytic object (surface or Boolean), for its tolerance and measured deviation.
    distance : (S,) float64
        Each sample's distance to the surface along its normal line (inf where none was found).
    size : float
        Half the largest extent of the local bounds.
    offset_local : float
        How far along the normal line the surface was searched.

    Returns
    -------
    limit : float
        ``MISMATCH_FACTOR`` allowed deviations plus the float32 slack.
    keep : (S,) bool
        Samples within the limit.
    mismatch : str
        The report text when some sample is not (``''`` when all are).
    """
    props = obj.analytic_boolean if boolean.is_boolean(obj) else obj.analytic_surface
    kind = "Boolean" if boolean.is_boolean(obj) else props.family.replace("_", " ").title()
    allowed = max(float(props.tolerance) * size, float(props.max_deviation))
    limit = MISMATCH_FACTOR * allowed + FLOAT32_SLACK * size
    keep = distance <= limit
    if keep.all():
        return limit, keep, ""
    far = distance[~keep]
    largest = (
        f"the largest {float(far.max()):.3g}"
        if np.isfinite(far).all()
        else f"{int((~np.isfinite(far)).sum())} with no surface within {offset_local:.3g}"
    )
    mismatch = (
        f"the mesh does not match the definition ({kind}):"
        f" {int((~keep).sum())} of {keep.size} sample points lie farther than {limit:.3g} "
        f"from the surface ({largest}); edit a parameter to regenerate the preview"
    )
    return limit, keep, mismatch


def _surface_samples(obj, meshes, projection, size, samples, seed):
    """Sample the preview's faces, put the samples on the exact surface, keep those near it.

    The mesh must be a tessellation of the definition: every sample within a few allowed
    deviations of the surface (:func:`_mismatch`); the others are left out of the comparison.

    Returns
    -------
    faces, corners, weights
        Those of :func:`_sample_faces`, for the samples kept.
    local_p, local_n : (S, 3) float64
        The kept samples' exact points and unit normals on the surface, local frame.
    limit : float
        The distance limit of the mismatch test.
    mismatch : str
        Why the mesh is not a tessellation of the definition, or ``''``.
    """
    faces, corners, weights, guess_p, guess_n = _sample_faces(meshes, samples, seed)
    distance, hit_point, hit_normal = projection.project(guess_p, guess_n)
    limit, keep, mismatch = _mismatch(obj, distance, size, projection.offset)
    kept = (faces[keep], corners[keep], weights[keep], hit_point[keep], hit_normal[keep])
    return (*kept, limit, mismatch)


def _corner_spread(meshes, projection, limit, corners, exact):
    """Largest angle (degrees) between each sample's exact normal and its corners' exact ones.

    Interpolated corner normals (the mesh method) are within the largest angle between the
    exact normal at the sample and the exact normals at the three corners it is interpolated
    from (a normalised convex combination of unit vectors within 90° of a direction is no
    farther from it than the farthest of them). Those exact corner normals are computed here,
    independently of Blender, by projecting the preview's corner vertices onto the surface;
    with the teapot's 0.5 rad angle tolerance the spread reaches a few degrees.

    Returns
    -------
    (S,) float64
        0 where no corner of the sample was found on the surface within ``limit``.
    """
    count = corners.shape[0]
    corner_p = meshes.preview[meshes.corner_vert[corners]].reshape(-1, 3)
    corner_n = meshes.preview_normals[corners].reshape(-1, 3)
    corner_n = corner_n / np.linalg.norm(corner_n, axis=1, keepdims=True)
    corner_distance, corner_hit, corner_normal = projection.project(corner_p, corner_n)
    found = corner_distance <= limit
    # A corner where two parts meet (the teapot's handle on its body) projects onto either; where
    # the exact normal found is not the one the preview wrote for that corner's own face (more
    # than JUNCTION_DEGREES apart), the written one, mapped exactly, is that face's limit.
    junction = found & (
        angles_degrees(np.where(found[:, None], corner_normal, 1.0), corner_n) > JUNCTION_DEGREES
    )
    corner_normal = np.where(junction[:, None], corner_n, corner_normal)
    corner_exact = np.full((corner_p.shape[0], 3), np.nan)
    if found.any():
        corner_exact[found] = projection.normals_to_world(corner_hit[found], corner_normal[found])
    spread = angles_degrees(
        np.where(found[:, None], corner_exact, 1.0), np.repeat(exact, 3, axis=0)
    ).reshape(count, 3)
    return np.where(found.reshape(count, 3), spread, 0.0).max(axis=1) if count else spread[:, 0]


def _expected_errors(meshes, world_positions, projection, limit, faces, corners, exact):
    """The error each sample may show, in degrees: of its facet, and for the mesh method.

    Per sample, the angle of its own facet (world normal computed here from the evaluated
    positions) to the exact normal; for the mesh method, which interpolates corner normals, the
    larger of that and the spread of the exact normals at its corners (:func:`_corner_spread`).

    Returns
    -------
    expected, expected_mesh : (S,) float64
    """
    facet = normal_geometry.face_normals(
        world_positions, meshes.corner_vert, meshes.loop_start, meshes.loop_total, faces
    )
    expected = angles_degrees(facet, exact)
    spread = _corner_spread(meshes, projection, limit, corners, exact)
    return expected, np.maximum(expected, spread)


def _mesh_method(result, meshes, corners, weights, exact, expected_mesh, deformed):
    """Method 1: Blender's evaluated corner normals interpolated in the face, to world by M⁻ᵀ.

    Sets ``result.methods["mesh"]``; when it is flagged on a deformed surface (``deformed``: the
    world surface is not a plain ``core.Instance``), adds the note naming the known cause if it
    is measured.
    """
    mesh_normals = meshes.world_from_local.apply_normals(
        np.einsum("fk,fki->fi", weights, meshes.corner_normals[corners])
    )
    angles = angles_degrees(mesh_normals, exact)
    result.methods["mesh"] = verdict(angles, expected_mesh)
    if result.methods["mesh"].flagged and deformed:
        # Diagnose the known cause: the evaluated corner normals are the preview's own, as
        # written before the modifiers (both in the object's local frame, same corners).
        kept = angles_degrees(
            np.einsum("fk,fki->fi", weights, meshes.corner_normals[corners]),
            np.einsum("fk,fki->fi", weights, meshes.preview_normals[corners]),
        )
        if kept.size and kept.max() <= ANGLE_FLOOR_DEGREES:
            result.notes.append(normal_report.KEPT_NORMALS_NOTE.format(float(kept.max())))


def _ray_cast_method(obj, depsgraph, scene, meshes, world_positions, exact_points, exact, size):
    """Method 2: ``Scene.ray_cast`` aimed at the exact points along the exact normal.

    Its expected error is that of the facet it hit (and of that facet's triangles). Rays that
    hit another object, or nothing, are left out.

    Returns
    -------
    MethodResult
    """
    offset = RAY_OFFSET * size * meshes.world_from_local.scale_bound()
    got, want, hit_faces = [], [], []
    for point, normal in zip(exact_points, exact, strict=True):
        found, _location, hit_normal, index, hit_object, _m = scene.ray_cast(
            depsgraph, tuple(point + offset * normal), tuple(-normal)
        )
        if found and hit_object is not None and hit_object.name == obj.name:
            got.append(hit_normal)
            want.append(normal)
            hit_faces.append(index)
    if not got:
        return verdict(np.array([]), np.array([]))
    got, want = np.array(got, dtype=np.float64), np.array(want)
    hit_faces = np.array(hit_faces)
    topology = (meshes.corner_vert, meshes.loop_start, meshes.loop_total)
    hit_facet = normal_geometry.face_normals(world_positions, *topology, hit_faces)
    facet_error = np.maximum(
        angles_degrees(hit_facet, want),
        normal_geometry.triangle_error(world_positions, *topology, hit_faces, want),
    )
    return verdict(angles_degrees(got, want), facet_error)


def check_object(obj, depsgraph, scene, samples=DEFAULT_SAMPLES, seed=0):
    """Check one analytic object; never changes anything in Blender.

    Samples are points inside random faces of the preview, projected exactly onto the analytic
    surface along the interpolated preview normal (:func:`_surface_samples`).

    Parameters
    ----------
    obj : bpy.types.Object
        An analytic surface or Boolean object.
    depsgraph : bpy.types.Depsgraph
        For the evaluated mesh, matrix and modifiers.
    scene : bpy.types.Scene
        Whose ``ray_cast`` is compared.
    samples : int
        Sample faces (at most the face count).
    seed : int
        Seed of the sample faces and weights.

    Returns
    -------
    ObjectResult
        With ``error`` set (and nothing compared) when the surface cannot be built.
    """
    result = ObjectResult(obj.name, error=_not_checkable(obj))
    if result.error:
        return result
    try:
        surface = world_surface.world_surface(obj, depsgraph)
    except ValueError as error:
        result.error = str(error)
        return result
    local_surface = surface.surface
    to_world, normals_to_world, naive_to_world = normal_geometry.world_maps(surface)
    meshes = _read_meshes(obj, depsgraph)
    lo, hi = (np.asarray(v) for v in local_surface.bounds())
    size = 0.5 * float(np.max(hi - lo))

    projection = _Projection(local_surface, normals_to_world, SAMPLE_OFFSET * size)
    faces, corners, weights, local_p, local_n, limit, result.mismatch = _surface_samples(
        obj, meshes, projection, size, samples, seed
    )
    exact_points = to_world(local_p)
    exact = normals_to_world(local_p, local_n)

    world_positions = meshes.world_from_local.apply_points(meshes.positions)
    expected, expected_mesh = _expected_errors(
        meshes, world_positions, projection, limit, faces, corners, exact
    )
    result.expected = float(expected.max()) if expected.size else float("nan")

    # 1. Blender's evaluated corner normals; 2. Scene.ray_cast; 3. the naive map J·n (reference).
    deformed = not isinstance(surface, core.Instance)
    _mesh_method(result, meshes, corners, weights, exact, expected_mesh, deformed)
    result.methods["ray_cast"] = _ray_cast_method(
        obj, depsgraph, scene, meshes, world_positions, exact_points, exact, size
    )
    naive = angles_degrees(naive_to_world(local_p, local_n), exact)
    result.methods["naive"] = verdict(naive, expected, flag=False)
    return result


def check_objects(objects, depsgraph, scene, samples=DEFAULT_SAMPLES):
    """Check several objects; returns the list of :class:`ObjectResult`."""
    return [check_object(obj, depsgraph, scene, samples) for obj in objects]


def has_float_custom_normals(mesh):
    """Whether ``mesh`` stores float custom normals (Blender 4.5+'s FLOAT_VECTOR attribute)."""
    attribute = mesh.attributes.get("custom_normal")
    return attribute is not None and attribute.data_type == "FLOAT_VECTOR"


def shading_warning(obj):
    """:data:`SHADING_WARNING` when ``obj``'s preview shading is known to be wrong, else ``''``.

    That is an analytic mesh object with float custom normals and a Simple Deform modifier shown
    in the viewport (the known finding above); cheap enough for a panel's ``draw``.
    """
    if obj is None or obj.type != "MESH" or not obj.analytic_surface.is_analytic:
        return ""
    deformed = any(m.show_viewport and m.type == "SIMPLE_DEFORM" for m in obj.modifiers)
    return normal_report.SHADING_WARNING if deformed and has_float_custom_normals(obj.data) else ""


def analytic_objects(context, selected_only=True):
    """Selected analytic objects, or all analytic objects of the scene when none is selected.

    Objects flagged analytic whatever their type (a damaged file may flag a curve), so that the
    check reports them rather than passing over them.
    """

    def flagged(obj):
        return obj.analytic_surface.is_analytic or obj.analytic_boolean.is_boolean

    pool = context.selected_objects if selected_only else []
    chosen = [obj for obj in pool if flagged(obj)]
    if not chosen:
        chosen = [obj for obj in context.scene.objects if flagged(obj)]
    return chosen
