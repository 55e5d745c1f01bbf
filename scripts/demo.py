"""Demo: every analytic primitive in one scene, ray cast by the core and by Blender, compared.

Run by ``python3 scripts/dev.py demo`` (which builds the zip first), or inside a bpy venv::

    python scripts/demo.py --zip dist/analytic_surfaces-0.1.0.zip --out build/demo

Steps:

1. Blender's user folders are pointed at ``OUT/blender_user`` (made fresh) before bpy is imported,
   so the user's own Blender configuration is never read or written; the scene is reset to empty
   and the zip is installed as a user installs it (``extensions.package_install_files`` into the
   ``user_default`` repository, enabled on install).
2. Each primitive is added with its Add operator (sphere, plane, cylinder, cone, torus and every
   quadric kind), spread out, some rotated, the sphere with a non-uniform object scale; a camera
   is added and made the scene camera.
3. One ray per pixel of the camera (pinhole through ``Camera.view_frame`` corners) is intersected
   with a core ``Scene`` of ``Instance(surface, matrix_world)`` built from each object's stored
   definition, and cast again with ``Scene.ray_cast`` on the preview meshes. Both are timed.
4. Written to OUT: ``report.md`` (per object: hits, hit/miss disagreements and whether they lie on
   silhouettes, hit-point distance, normal angle, the core's error bound; speeds), ``report.json``
   (the same numbers), ``normals.png`` (the core's world normals as colours) and ``demo.blend``.
5. The extension is disabled before exit (Blender 4.2 can crash at exit when an add-on's classes
   are left registered). Any failure exits with status 1 and a message starting ``demo.py: error:``.

Normals: Blender's ``Scene.ray_cast`` returns the flat face normal of the preview mesh. Blender 4.2
maps it to world space by the plain 3×3 matrix, which is wrong under non-uniform scale, and 5.2 by
the inverse transpose; the report shows the angle to the normal as returned *and* to the face
normal mapped by the inverse transpose here, so that difference is visible, not hidden.
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np  # before bpy is fine: only bpy reads BLENDER_USER_RESOURCES

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)

from harness import blender  # noqa: E402  (stdlib only: bpy is not imported by it)
from harness.geometry import angles_degrees, angles_rad  # noqa: E402

MODULE = blender.MODULE

#: The demo scene: (object name, operator, operator arguments, object scale or None).
#: Front row y = -2.5, back row y = +2.5; angles in radians.
PRIMITIVES = [
    (
        "Sphere",
        "analytic_sphere_add",
        dict(radius=1.0, location=(-6.0, -2.5, 0.6), rotation=(0.0, 0.0, 0.6)),
        (1.4, 0.8, 0.6),
    ),
    (
        "Plane",
        "analytic_plane_add",
        dict(size=2.2, location=(-3.0, -2.5, 0.0), rotation=(0.35, 0.0, 0.4)),
        None,
    ),
    (
        "Cylinder",
        "analytic_cylinder_add",
        dict(radius=0.7, depth=1.8, location=(0.0, -2.5, 0.5), rotation=(1.1, 0.0, 0.5)),
        None,
    ),
    (
        "Cone",
        "analytic_cone_add",
        dict(
            radius1=0.9,
            radius2=0.0,
            depth=2.0,
            location=(3.0, -2.5, 0.8),
            rotation=(-0.3, 0.2, 0.0),
        ),
        None,
    ),
    (
        "Torus",
        "analytic_torus_add",
        dict(
            major_radius=1.0, minor_radius=0.3, location=(6.0, -2.5, 0.5), rotation=(0.9, 0.0, 0.3)
        ),
        None,
    ),
    (
        "Ellipsoid",
        "analytic_quadric_add",
        dict(
            quadric_kind="ELLIPSOID",
            semi_axes=(1.2, 0.6, 0.8),
            clip_box=(2.0, 2.0, 2.0),
            location=(-6.0, 2.5, 0.8),
            rotation=(0.0, 0.4, 0.8),
        ),
        None,
    ),
    (
        "Hyperboloid One Sheet",
        "analytic_quadric_add",
        dict(
            quadric_kind="HYPERBOLOID_ONE_SHEET",
            semi_axes=(0.5, 0.5, 0.8),
            clip_box=(1.2, 1.2, 1.0),
            location=(-3.0, 2.5, 1.0),
        ),
        None,
    ),
    (
        "Hyperboloid Two Sheets",
        "analytic_quadric_add",
        dict(
            quadric_kind="HYPERBOLOID_TWO_SHEETS",
            semi_axes=(0.6, 0.6, 0.4),
            clip_box=(1.0, 1.0, 1.2),
            location=(0.0, 2.5, 1.2),
            rotation=(0.3, 0.0, 0.0),
        ),
        None,
    ),
    (
        "Elliptic Paraboloid",
        "analytic_quadric_add",
        dict(
            quadric_kind="ELLIPTIC_PARABOLOID",
            semi_axes=(0.7, 0.7, 1.0),
            clip_box=(1.0, 1.0, 1.5),
            location=(3.0, 2.5, 0.0),
        ),
        None,
    ),
    (
        "Hyperbolic Paraboloid",
        "analytic_quadric_add",
        dict(
            quadric_kind="HYPERBOLIC_PARABOLOID",
            semi_axes=(1.0, 1.0, 1.0),
            clip_box=(1.0, 1.0, 1.0),
            location=(6.0, 2.5, 0.5),
            rotation=(0.0, 0.0, 0.5),
        ),
        None,
    ),
]

CAMERA_LOCATION = (0.0, -10.5, 10.0)
CAMERA_TARGET = (0.0, 0.0, 0.3)
CAMERA_LENS_MM = 33.0

#: The files the demo writes into OUT (besides the blender_user folder).
OUTPUTS = ("report.md", "report.json", "normals.png", "demo.blend")

#: Background colour of normals.png where the core's rays miss (linear RGBA).
BACKGROUND = (0.12, 0.12, 0.12, 1.0)


class DemoError(Exception):
    """A step of the demo failed; the message says which and why."""


#: The imported bpy module once ``run`` has imported it, so ``main`` can disable the extension
#: whatever happened.
state = {"bpy": None}


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--zip", required=True, help="the extension zip to install")
    parser.add_argument("--out", required=True, help="output folder (made when missing)")
    parser.add_argument("--width", type=int, default=200, help="camera rays across (default 200)")
    parser.add_argument("--height", type=int, default=150, help="camera rays down (default 150)")
    args = parser.parse_args(argv)
    if args.width < 2 or args.height < 2:
        parser.error("--width and --height must be at least 2")
    return args


def say(message):
    print("[demo] " + message, flush=True)


# --------------------------------------------------------------------------- Blender set-up


def isolate_user_folders(out):
    """Point Blender's user folders at a fresh OUT/blender_user; must run before ``import bpy``."""
    try:
        return blender.isolate_user_folder(os.path.join(out, "blender_user"))
    except blender.HarnessError as exc:
        raise DemoError(str(exc)) from None


def install_extension(bpy, zip_path):
    """Install and enable the zip like a user; return (core, definition) of the installed copy."""
    try:
        blender.install_zip(bpy, zip_path)
    except blender.HarnessError as exc:
        raise DemoError(str(exc)) from None
    return blender.extension("core"), blender.extension("addon.definition")


def add_primitives(bpy):
    """Add every demo primitive with its operator; return the objects in PRIMITIVES order."""
    objects = []
    for name, operator, arguments, scale in PRIMITIVES:
        before = set(bpy.data.objects)
        result = getattr(bpy.ops.mesh, operator)("EXEC_DEFAULT", **arguments)
        added = [obj for obj in bpy.data.objects if obj not in before]
        if result != {"FINISHED"} or len(added) != 1:
            raise DemoError(
                f"bpy.ops.mesh.{operator}({arguments}) returned {sorted(result)} "
                f"and added {len(added)} objects"
            )
        obj = added[0]
        if not obj.analytic_surface.is_analytic:
            raise DemoError(f"{obj.name} has no analytic definition after bpy.ops.mesh.{operator}")
        obj.name = name
        if scale is not None:
            obj.scale = scale
        objects.append(obj)
    return objects


def add_camera(bpy, width, height):
    from mathutils import Vector

    data = bpy.data.cameras.new("Camera")
    data.lens = CAMERA_LENS_MM
    camera = bpy.data.objects.new("Camera", data)
    bpy.context.scene.collection.objects.link(camera)
    camera.location = CAMERA_LOCATION
    forward = Vector(CAMERA_TARGET) - Vector(CAMERA_LOCATION)
    camera.rotation_euler = forward.to_track_quat("-Z", "Y").to_euler()
    scene = bpy.context.scene
    scene.camera = camera
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
    return camera


# --------------------------------------------------------------------------- rays


def camera_rays(scene, camera, width, height):
    """Origins and directions (world) of one ray per pixel centre, rows bottom to top.

    ``view_frame`` gives the frame corners in camera space (top-right, bottom-right, bottom-left,
    top-left); with the camera's matrix_world this reproduces Blender's own camera rays.
    """
    frame = np.array([tuple(corner) for corner in camera.data.view_frame(scene=scene)])
    right, top, depth = frame[0]
    left, bottom = frame[2][0], frame[2][1]
    u = left + (np.arange(width) + 0.5) / width * (right - left)
    v = bottom + (np.arange(height) + 0.5) / height * (top - bottom)
    uu, vv = np.meshgrid(u, v)  # (height, width): row 0 is the bottom row, as in bpy images
    local = np.stack([uu.ravel(), vv.ravel(), np.full(uu.size, depth)], axis=1)
    matrix = np.array(camera.matrix_world)
    directions = local @ matrix[:3, :3].T
    origins = np.broadcast_to(matrix[:3, 3], directions.shape).copy()
    return origins, directions


def core_scene(core, definition, objects):
    """A core Scene with one Instance per object, from its stored definition and matrix_world."""
    instances = []
    for obj in objects:
        props = obj.analytic_surface
        values = definition.family_values(props.family, props)
        surface = definition.surface_from_values(props.family, values)
        instances.append(core.Instance(surface, np.array(obj.matrix_world), obj.name))
    return core.Scene(instances)


def stored_normal_errors(bpy, definition, objects):
    """Largest angle (rad) between each preview's evaluated corner normals and the exact ones.

    The exact ones are the core tessellation's corner normals for the stored definition; Blender's
    are ``mesh.corner_normals`` of the evaluated mesh (float ``custom_normal`` on 4.5+, int16 split
    normals on 4.2). Angles by atan2(|a×b|, a·b), which stays exact for tiny angles.
    """
    depsgraph = bpy.context.evaluated_depsgraph_get()
    errors = []
    for obj in objects:
        props = obj.analytic_surface
        built = definition.build_preview(
            props.family, definition.family_values(props.family, props), props.tolerance
        )
        mesh = obj.evaluated_get(depsgraph).data
        stored = np.empty(len(mesh.corner_normals) * 3, dtype=np.float64)
        mesh.corner_normals.foreach_get("vector", stored)
        stored = stored.reshape(-1, 3)
        exact = built.mesh.corner_normals
        if stored.shape != exact.shape:
            raise DemoError(
                f"{obj.name}: the preview has {len(stored)} corners, its definition "
                f"tessellates to {len(exact)}"
            )
        errors.append(float(angles_rad(stored, exact).max()))
    return errors


def blender_ray_cast(bpy, objects, origins, directions):
    """Scene.ray_cast for every ray (a Python loop); returns arrays and the seconds it took."""
    scene = bpy.context.scene
    depsgraph = bpy.context.evaluated_depsgraph_get()
    index_of = {obj.name: k for k, obj in enumerate(objects)}
    count = len(origins)
    instance = np.full(count, -1, dtype=np.int64)
    point = np.full((count, 3), np.nan)
    normal = np.full((count, 3), np.nan)
    origin_list, direction_list = origins.tolist(), directions.tolist()
    scene.ray_cast(depsgraph, origin_list[0], direction_list[0])  # builds the BVH trees
    start = time.perf_counter()
    for row in range(count):
        hit, location, hit_normal, _face, obj, _matrix = scene.ray_cast(
            depsgraph, origin_list[row], direction_list[row]
        )
        if hit:
            instance[row] = index_of.get(obj.name, -2)  # -2: some other object (none expected)
            point[row] = location
            normal[row] = hit_normal
    seconds = time.perf_counter() - start
    return instance, point, normal, seconds


def local_face_normals(bpy, core, objects, instance, origins, directions):
    """Blender's face normals in world space by the inverse transpose, for rays that hit.

    ``Object.ray_cast`` works in the object's local frame in every Blender version: the same ray,
    mapped by ``matrix_world``⁻¹, gives the local normal of the face hit, which is mapped back by
    the inverse transpose here (``core.Affine.apply_normals``). Compared with what
    ``Scene.ray_cast`` returns, this shows how Blender maps normals (the plain matrix in 4.2)
    apart from the tessellation.
    """
    depsgraph = bpy.context.evaluated_depsgraph_get()
    result = np.full((len(instance), 3), np.nan)
    for k, obj in enumerate(objects):
        rows = np.flatnonzero(instance == k)
        if rows.size == 0:
            continue
        world_from_local = core.Affine(np.array(obj.matrix_world))
        local_from_world = world_from_local.inverse()
        local_origins = local_from_world.apply_points(origins[rows])
        local_directions = local_from_world.apply_vectors(directions[rows])
        local_normals = np.full((rows.size, 3), np.nan)
        for i, (origin, direction) in enumerate(
            zip(local_origins.tolist(), local_directions.tolist(), strict=True)
        ):
            hit, _location, normal, _face = obj.ray_cast(origin, direction, depsgraph=depsgraph)
            if hit:
                local_normals[i] = normal
        result[rows] = world_from_local.apply_normals(local_normals)
    return result


#: A pixel is on an *edge* of the core's image when a pixel of its 3×3 neighbourhood shows another
#: object (or background) in either result, or the core's normal there turns by more than
#: EDGE_NORMAL_DEG (a cap rim, a cone tip), or its depth t jumps by more than EDGE_DEPTH_JUMP
#: relative (an open rim in front of the surface's far side, an object in front of another).
#: Tessellation moves silhouettes, rims and creases by up to its tolerance, so rays there may
#: disagree; anywhere else a disagreement would be a bug.
EDGE_NORMAL_DEG = 20.0
EDGE_DEPTH_JUMP = 0.05


def _neighbours(image):
    """The 8 shifted copies of an (H, W, ...) image (edge-padded), one per 3×3 neighbour."""
    height, width = image.shape[:2]
    pad = [(1, 1), (1, 1)] + [(0, 0)] * (image.ndim - 2)
    padded = np.pad(image, pad, mode="edge")
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            if dy != 1 or dx != 1:
                yield padded[dy : dy + height, dx : dx + width]


def edge_mask(core_hits, blender_instance, width, height):
    """(N,) bool: the ray's pixel is on an edge (see EDGE_NORMAL_DEG)."""
    core_ids = core_hits.instance.reshape(height, width)
    blender_ids = blender_instance.reshape(height, width)
    t = np.where(core_hits.hit, core_hits.t, 0.0).reshape(height, width)
    normal = np.nan_to_num(core_hits.normal).reshape(height, width, 3)
    cos_limit = math.cos(math.radians(EDGE_NORMAL_DEG))
    edge = np.zeros((height, width), dtype=bool)
    for ids in (core_ids, blender_ids):
        for other in _neighbours(ids):
            edge |= other != ids
    for other in _neighbours(t):
        edge |= np.abs(other - t) > EDGE_DEPTH_JUMP * np.maximum(np.abs(t), np.abs(other))
    for other in _neighbours(normal):
        edge |= (np.einsum("ijk,ijk->ij", other, normal) < cos_limit) & (core_ids >= 0)
    return edge.ravel()


# --------------------------------------------------------------------------- comparison


#: A hit of both on the same object is *far* when the two points are more than FAR_FACTOR times
#: (the preview's measured deviation + Blender's float32 rounding of the hit point) apart; grazing
#: rays stretch the deviation along the ray, and one may pass a rim that the other hits.
FAR_FACTOR = 10.0
FLOAT32_EPS = 2.0**-23


def _stat(values, reducer):
    return float(reducer(values)) if values.size else None


def compare(objects, core_hits, blender, width, height):
    """Per-object and overall numbers of the comparison (plain Python values)."""
    bl_instance, bl_point, bl_normal, bl_normal_it = blender
    core_instance = core_hits.instance
    edge = edge_mask(core_hits, bl_instance, width, height)
    distance_all = np.linalg.norm(core_hits.point - bl_point, axis=1)  # NaN unless both hit
    with np.errstate(invalid="ignore"):
        rounding = FLOAT32_EPS * np.abs(np.nan_to_num(bl_point)).sum(axis=1)
    rows, far_total, far_off_total = [], 0, 0
    for k, obj in enumerate(objects):
        core_k, bl_k = core_instance == k, bl_instance == k
        both = core_k & bl_k
        disagree = core_k != bl_k
        distance = distance_all[both]
        angle = angles_degrees(core_hits.normal[both], bl_normal[both])
        angle_it = angles_degrees(core_hits.normal[both], bl_normal_it[both])
        props = obj.analytic_surface
        deviation = float(props.max_deviation) * float(max(abs(s) for s in obj.scale))
        far = np.zeros_like(both)
        far[both] = distance > FAR_FACTOR * (deviation + rounding[both])
        inner = ~edge[both]
        far_total += int(far.sum())
        far_off_total += int((far & ~edge).sum())
        rows.append(
            {
                "name": obj.name,
                "family": props.family,
                "kind": props.quadric_kind if props.family == "QUADRIC" else "",
                "scale": [round(float(s), 6) for s in obj.scale],
                "faces": len(obj.data.polygons),
                "preview_deviation": deviation,
                "core_hits": int(core_k.sum()),
                "blender_hits": int(bl_k.sum()),
                "both_hit": int(both.sum()),
                "disagreements": int(disagree.sum()),
                "disagreements_off_edges": int((disagree & ~edge).sum()),
                "far_hits": int(far.sum()),
                "far_hits_off_edges": int((far & ~edge).sum()),
                "distance_median": _stat(distance, np.median),
                "distance_max": _stat(distance, np.max),
                "normal_angle_median_deg": _stat(angle, np.median),
                "normal_angle_max_deg": _stat(angle, np.max),
                "face_normal_angle_median_deg": _stat(angle_it, np.median),
                "face_normal_angle_max_deg": _stat(angle_it, np.max),
                "distance_max_off_edges": _stat(distance[inner], np.max),
                "normal_angle_max_off_edges_deg": _stat(angle[inner], np.max),
                "face_normal_angle_max_off_edges_deg": _stat(angle_it[inner], np.max),
                "core_error_median": _stat(core_hits.error[core_k], np.median),
                "core_error_max": _stat(core_hits.error[core_k], np.max),
            }
        )
    disagree = core_instance != bl_instance
    total = {
        "rays": int(core_instance.size),
        "core_hits": int((core_instance >= 0).sum()),
        "blender_hits": int((bl_instance >= 0).sum()),
        "other_object_hits": int((bl_instance == -2).sum()),
        "edge_rays": int(edge.sum()),
        "disagreements": int(disagree.sum()),
        "disagreements_off_edges": int((disagree & ~edge).sum()),
        "far_hits": far_total,
        "far_hits_off_edges": far_off_total,
        "agreement": float(1.0 - disagree.mean()),
    }
    return rows, total


# --------------------------------------------------------------------------- outputs


def write_normals_png(bpy, path, core_hits, width, height):
    """The core's world normals as colours (0.5 + 0.5·n), misses in BACKGROUND; 8-bit PNG."""
    rgba = np.tile(np.array(BACKGROUND, dtype=np.float32), (width * height, 1))
    hit = core_hits.hit
    rgba[hit, :3] = 0.5 + 0.5 * core_hits.normal[hit]
    image = bpy.data.images.new("Core normals", width, height, alpha=True, float_buffer=False)
    image.colorspace_settings.name = "Non-Color"  # before the pixels: changing it wipes them
    image.pixels.foreach_set(rgba.ravel())
    image.filepath_raw = path
    image.file_format = "PNG"
    image.save()
    return image


def _g(value, digits=2):
    """A number for the report: ``digits`` significant digits, scientific when tiny or huge."""
    if value is None:
        return "–"
    if value == 0:
        return "0"
    return (
        "{:.{}g}".format(value, digits)
        if abs(value) < 1e-3 or abs(value) >= 1e4
        else "{:.{}f}".format(value, max(0, digits - 1 - int(math.floor(math.log10(abs(value))))))
    )


def report_markdown(info, rows, total):
    lines = [
        "# Analytic Surfaces demo: core versus Blender ray casts",
        "",
        "- Blender {} (bpy module, background mode), Python {}, NumPy {}".format(
            info["blender_version"], info["python_version"], info["numpy_version"]
        ),
        "- Command: `{}`{}".format(
            info["command"],
            " (run by `python3 scripts/dev.py demo --bpy {}`)".format(info["dev_py_bpy"])
            if info["dev_py_bpy"]
            else "",
        ),
        "- Rays: {} × {} = {} camera rays, one per pixel centre of the scene camera, against {} "
        "analytic objects".format(info["width"], info["height"], total["rays"], len(rows)),
        "- Core: `Scene([Instance(surface, matrix_world), ...]).intersect(rays)` on the stored "
        "definitions. Blender: `Scene.ray_cast(depsgraph, origin, direction)` on the preview "
        "meshes (the Add operators' default relative tolerance, 1e-3).",
        "",
        "| object | family | faces | core hits | Blender hits | hit/miss disagree (off edges) "
        "| far hits (off edges) | distance median | distance max | normal ° median | normal ° max "
        "| face normal ° median | face normal ° max | core error median |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: "
        "| ---: |",
    ]
    for row in rows:
        family = row["family"].title() + (" " + row["kind"] if row["kind"] else "")
        if row["scale"] != [1.0, 1.0, 1.0]:
            family += ", scale ({})".format(", ".join(f"{s:g}" for s in row["scale"]))
        lines.append(
            "| {} | {} | {} | {} | {} | {} ({}) | {} ({}) | {} | {} | {} | {} | {} | {} "
            "| {} |".format(
                row["name"],
                family,
                row["faces"],
                row["core_hits"],
                row["blender_hits"],
                row["disagreements"],
                row["disagreements_off_edges"],
                row["far_hits"],
                row["far_hits_off_edges"],
                _g(row["distance_median"]),
                _g(row["distance_max"]),
                _g(row["normal_angle_median_deg"]),
                _g(row["normal_angle_max_deg"]),
                _g(row["face_normal_angle_median_deg"]),
                _g(row["face_normal_angle_max_deg"]),
                _g(row["core_error_median"]),
            )
        )
    lines += (
        [
            "| **all** | | | {} | {} | {} ({}) | {} ({}) | | | | | | | |".format(
                total["core_hits"],
                total["blender_hits"],
                total["disagreements"],
                total["disagreements_off_edges"],
                total["far_hits"],
                total["far_hits_off_edges"],
            ),
            "",
            "The core and Blender agree on hit/miss, and on which object, for {:.2%} of the "
            "rays.".format(total["agreement"]),
            "",
            "- *Edges*: a ray's pixel is on an edge when its 3×3 neighbourhood shows "
            "another object "
            "(or background) in either result, the core's normal turns by more than {:g}° "
            "(cap rims) "
            "or the core's depth jumps by more than {:g}% (open rims, occlusion); {} of the "
            "{} rays "
            "are. The preview mesh moves silhouettes, rims and creases by up to its tolerance, so "
            "rays there may disagree; a disagreement *off* an edge would be a bug.".format(
                EDGE_NORMAL_DEG, 100 * EDGE_DEPTH_JUMP, total["edge_rays"], total["rays"]
            ),
            "- *Distance*: between the core's hit point and Blender's, in world units, "
            "where both hit "
            f"the same object. *Far hits* are those more than {FAR_FACTOR:g}× the preview's "
            "measured "
            "deviation apart: grazing rays at rims, where one of the two passes the rim and "
            "hits the "
            "far side.",
            "- *Normal*: angle between the core's exact normal and the normal `Scene.ray_cast` "
            "returns (the flat face normal of the preview). *Face normal*: the local face normal "
            "that `Object.ray_cast` returns for the same ray, mapped to world space by the inverse "
            "transpose of `matrix_world`. The two differ only under non-uniform scale on "
            "Blender 4.2, "
            "which maps normals by the plain matrix (5.2 uses the inverse transpose). Maxima far "
            "above the median are rays on edges: cap rims (up to 90°) and far hits.",
            "- *Core error*: median of the core's bound `Hits.error` on |point − exact hit|.",
            "",
            "## Stored normals",
            "",
            "Largest angle between each preview mesh's evaluated corner normals "
            "(`mesh.corner_normals`)"
            " and the exact analytic corner normals of its tessellation: float `custom_normal` "
            "attributes on Blender 4.5+, int16 split normals on 4.2–4.4.",
            "",
            "| object | largest angle, rad |",
            "| --- | ---: |",
        ]
        + ["| {} | {:.2g} |".format(row["name"], row["stored_normal_error_rad"]) for row in rows]
        + [
            "",
            "## Speed",
            "",
            "| method | rays | seconds | rays per second |",
            "| --- | ---: | ---: | ---: |",
            "| core `Scene.intersect` (one NumPy batch over {} instances) | {} | {:.4f} | "
            "{:,.0f} |".format(
                len(rows), total["rays"], info["core_seconds"], total["rays"] / info["core_seconds"]
            ),
            "| Blender `Scene.ray_cast` (Python loop) | {} | {:.4f} | {:,.0f} |".format(
                total["rays"], info["blender_seconds"], total["rays"] / info["blender_seconds"]
            ),
            "",
            "Core: best of {} runs. Blender: one loop after a first call that builds its "
            "BVH trees; "
            "the loop includes the calls and copying their results.".format(info["core_repeats"]),
            "",
            "## Files",
            "",
            "- `normals.png`: the core's world normals as colours (0.5 + 0.5·n), {} × {}, "
            "grey where "
            "its rays miss.".format(info["width"], info["height"]),
            "- `demo.blend`: the scene; every object keeps its definition in "
            "`analytic_surface`, and "
            "the camera is the scene camera the rays came from.",
            "- `report.json`: the numbers of this report.",
            "",
        ]
    )
    return "\n".join(lines)


def command_line(argv):
    """This run's command, with paths under the working directory made relative."""
    cwd = os.getcwd()

    def shown(arg):
        if os.path.isabs(arg) and os.path.commonpath([cwd, arg]) == cwd:
            return os.path.relpath(arg, cwd)
        return arg

    script = shown(os.path.abspath(__file__))
    return " ".join(["python", script] + [shown(arg) for arg in argv])


# --------------------------------------------------------------------------- main


def run(args, argv):
    out = os.path.abspath(args.out)
    zip_path = os.path.abspath(args.zip)
    if not os.path.isfile(zip_path):
        raise DemoError(
            f"no extension zip at {zip_path} (build it with `python3 scripts/dev.py build`)"
        )
    os.makedirs(out, exist_ok=True)
    for name in OUTPUTS + ("demo.blend1",):  # no stale results after a failure, no .blend1 backup
        path = os.path.join(out, name)
        if os.path.isfile(path):
            os.remove(path)
    resources = isolate_user_folders(out)
    say("Blender user folders: " + resources)

    import bpy

    state["bpy"] = bpy
    say(f"Blender {bpy.app.version_string} ({os.path.dirname(bpy.__file__)})")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    core, definition = install_extension(bpy, zip_path)
    say("installed and enabled " + MODULE)

    objects = add_primitives(bpy)
    camera = add_camera(bpy, args.width, args.height)
    bpy.context.view_layer.update()  # matrix_world is stale until then
    say("added " + ", ".join(obj.name for obj in objects))

    origins, directions = camera_rays(bpy.context.scene, camera, args.width, args.height)
    scene = core_scene(core, definition, objects)
    rays = core.Rays(origins, directions)
    repeats, core_seconds = 3, math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        core_hits = scene.intersect(rays)
        core_seconds = min(core_seconds, time.perf_counter() - start)
    bl_instance, bl_point, bl_normal, blender_seconds = blender_ray_cast(
        bpy, objects, origins, directions
    )
    bl_normal_it = local_face_normals(bpy, core, objects, bl_instance, origins, directions)
    rows, total = compare(
        objects,
        core_hits,
        (bl_instance, bl_point, bl_normal, bl_normal_it),
        args.width,
        args.height,
    )
    for row, error in zip(rows, stored_normal_errors(bpy, definition, objects), strict=True):
        row["stored_normal_error_rad"] = error
    total["stored_normal_error_rad"] = max(row["stored_normal_error_rad"] for row in rows)
    if total["core_hits"] == 0:
        raise DemoError("no camera ray hit any object: the camera misses the scene")

    info = {
        "blender_version": bpy.app.version_string,
        "python_version": "{}.{}.{}".format(*sys.version_info[:3]),
        "numpy_version": np.__version__,
        "command": command_line(argv),
        # scripts/dev.py sets this for the demo and the tests.
        "dev_py_bpy": os.environ.get("ANALYTIC_SURFACES_BPY", ""),
        "width": args.width,
        "height": args.height,
        "core_seconds": core_seconds,
        "core_repeats": repeats,
        "blender_seconds": blender_seconds,
    }
    report_path = os.path.join(out, "report.md")
    with open(report_path, "w", encoding="utf-8") as fh:
        fh.write(report_markdown(info, rows, total))
    json_path = os.path.join(out, "report.json")
    with open(json_path, "w", encoding="utf-8") as fh:
        json.dump({"info": info, "objects": rows, "total": total}, fh, indent=2)
        fh.write("\n")
    png_path = os.path.join(out, "normals.png")
    write_normals_png(bpy, png_path, core_hits, args.width, args.height)
    blend_path = os.path.join(out, "demo.blend")
    result = bpy.ops.wm.save_as_mainfile(filepath=blend_path, check_existing=False)
    if result != {"FINISHED"} or not os.path.isfile(blend_path):
        raise DemoError(f"saving {blend_path} returned {sorted(result)}")

    width = max(len(row["name"]) for row in rows)
    for row in rows:
        say(
            "{:<{}}  core {:>5}  Blender {:>5}  disagree {:>3} ({} off edges)  "
            "distance median {}  normal median {}°".format(
                row["name"],
                width,
                row["core_hits"],
                row["blender_hits"],
                row["disagreements"],
                row["disagreements_off_edges"],
                _g(row["distance_median"]),
                _g(row["normal_angle_median_deg"]),
            )
        )
    say("agreement on hit/miss: {:.2%} of {} rays".format(total["agreement"], total["rays"]))
    say(
        "stored preview normals vs exact: largest angle {:.2g} rad".format(
            total["stored_normal_error_rad"]
        )
    )
    say(
        "speed: core {:,.0f} rays/s (batch), Blender Scene.ray_cast {:,.0f} rays/s (Python "
        "loop)".format(total["rays"] / core_seconds, total["rays"] / blender_seconds)
    )
    for path in (report_path, json_path, png_path, blend_path):
        say("wrote " + path)


def main(argv):
    args = parse_args(argv)
    status = 0
    try:
        run(args, argv)
    except DemoError as exc:
        print(f"demo.py: error: {exc}", file=sys.stderr, flush=True)
        status = 1
    except Exception:
        import traceback

        traceback.print_exc()
        print("demo.py: error: unexpected failure (traceback above)", file=sys.stderr, flush=True)
        status = 1
    try:
        blender.disable_extension(state["bpy"])
    except Exception as exc:
        print(f"demo.py: error: disabling {MODULE} failed: {exc}", file=sys.stderr, flush=True)
        status = 1
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
