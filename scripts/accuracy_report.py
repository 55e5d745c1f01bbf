"""Accuracy report: what each accuracy choice costs in time, beside Blender's own ray casts.

Regenerates ``docs/accuracy.md`` and ``docs/accuracy.png`` (error versus time per million rays,
log-log). Everything is measured side by side in one run, on fixed seeded ray sets that include
hard cases (grazing rays, tiny far spheres, far and thin tori, cone generators):

* for each family (implicit, parametric, deformed) and each accuracy choice: the largest and
  median distance between the computed hit and the exact one, the largest and median angle
  between the computed normal and the exact normal, the hit/miss disagreements, all against
  60-digit mpmath references from the exact float64 inputs (``harness/reference.py``), on a
  reference subsample; and the time per million rays on a larger batch;
* Blender's own way of answering the same rays: ``BVHTree.ray_cast`` (``mathutils.bvhtree``, a
  Python loop) and ``Scene.ray_cast`` on Blender's primitive meshes
  (``bpy.ops.mesh.primitive_*_add``) at several tessellation levels, and Embree (``embreex``)
  on the same tessellations when it is installed (skipped with a note otherwise).

Speeds are also given as ratios to the ``BVHTree.ray_cast`` loop on the same family's middle
tessellation, measured in the same run, so they compare across machines.

Run inside the bpy venv: ``.venv/bpy-5.2.3/bin/python scripts/accuracy_report.py`` (or
``python3 scripts/dev.py bench``). ``--quick`` shrinks every batch (a smoke test).
"""

import argparse
import pathlib
import platform
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core import (  # noqa: E402
    DeformedSurface,
    Quadric,
    Rays,
    Sphere,
    Torus,
)
from core.deformed import SimpleDeform  # noqa: E402
from harness import catalogue  # noqa: E402
from harness.ray_loops import bvh_loop, scene_loop  # noqa: E402
from harness.reference import exact_nearest  # noqa: E402
from harness.timing import best_seconds  # noqa: E402

try:  # Blender's module: the comparators need it, the analytic measurements do not.
    import bpy
    from mathutils import Matrix
    from mathutils.bvhtree import BVHTree
except ImportError:  # pragma: no cover - depends on the environment
    bpy = None
try:
    from embreex import rtcore_scene as embree_scene
    from embreex.mesh_construction import TriangleMesh as EmbreeMesh
except ImportError:  # pragma: no cover
    embree_scene = None


# -- ray sets -----------------------------------------------------------------------------------


def _unit(v):
    return v / np.linalg.norm(v, axis=1)[:, None]


def general_rays(rng, count, lo, hi, distance):
    """Rays from ``distance`` away aimed at points of the box [lo, hi] widened 20%."""
    centre, half = 0.5 * (lo + hi), 0.6 * (hi - lo)
    targets = rng.uniform(centre - half, centre + half, (count, 3))
    directions = _unit(rng.normal(size=(count, 3)))
    return targets - distance * directions, directions


def grazing_sphere_rays(rng, count, radius, distance):
    """Rays passing at radius·(1 ± δ), δ log-uniform in [1e-12, 1e-2], from the centre."""
    normal = _unit(rng.normal(size=(count, 3)))
    along = _unit(np.cross(normal, rng.normal(size=(count, 3))))
    delta = 10.0 ** rng.uniform(-12, -2, count) * rng.choice([-1, 1], count)
    foot = normal * (radius * (1 + delta))[:, None]
    return foot - distance * along, along


def grazing_torus_rays(rng, count, R, r):
    u, v = rng.uniform(0, 2 * np.pi, (2, count))
    normal = np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)], axis=1)
    point = np.stack(
        [(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u), r * np.sin(v)], axis=1
    )
    along = _unit(np.cross(normal, rng.normal(size=(count, 3))))
    delta = 10.0 ** rng.uniform(-12, -2, count) * rng.choice([-1, 1], count)
    return point + (delta * r)[:, None] * normal - 3.0 * (R + r) * along, along


def generator_cone_rays(rng, count):
    """Rays parallel to a generator of Cone(1, 0, 2) (slope k = −1/2), from below."""
    angle = rng.uniform(0, 2 * np.pi, count)
    directions = _unit(np.stack([-0.5 * np.cos(angle), -0.5 * np.sin(angle), np.ones(count)], 1))
    origins = rng.uniform(-0.3, 0.3, (count, 3)) * [1, 1, 0] + [0, 0, -3.0]
    return origins, directions


def mixed(rng, count, lo, hi, hard):
    """Three quarters general rays from 5 sizes away, one quarter of the family's hard rays."""
    size = float(np.max(hi - lo))
    n_hard = count // 4
    o1, d1 = general_rays(rng, count - n_hard, lo, hi, 2.5 * size)
    o2, d2 = hard(rng, n_hard)
    return np.concatenate([o1, o2]), np.concatenate([d1, d2])


# -- the cases ------------------------------------------------------------------------------------


def build_cases():
    """Each case: the exact surface (for mpmath), its ray set, the methods and Blender's mesh."""
    # The shared test surfaces (harness.catalogue), each method's options passed on; the tiny
    # sphere, the thin torus and this ellipsoid are the report's own hard cases.
    shape = catalogue.surface
    ellipsoid_axes = (1.5, 1.0, 0.5)
    cases = [
        {
            "name": "sphere",
            "family": "implicit",
            "exact": shape("sphere"),
            "hard": lambda rng, n: grazing_sphere_rays(rng, n, 1.0, 3.0),
            "methods": {
                "stable float64 (default)": shape("sphere"),
                "textbook float64": shape("sphere", formula="textbook"),
                "stable float32": shape("sphere", precision="float32"),
                "textbook float32": shape("sphere", formula="textbook", precision="float32"),
            },
            "mesh": ("uv_sphere", [(32, 16), (128, 64), (512, 256)]),
        },
        {
            "name": "sphere r=1e-3 at 1e6 (hard)",
            "family": "implicit",
            "exact": Sphere(1e-3),
            "rays": lambda rng, n: _far_tiny(rng, n),
            "methods": {
                "stable float64 (default)": Sphere(1e-3),
                "textbook float64": Sphere(1e-3, formula="textbook"),
                "stable float32": Sphere(1e-3, precision="float32"),
            },
        },
        {
            "name": "ellipsoid (quadric)",
            "family": "implicit",
            "exact": Quadric.from_kind("ELLIPSOID", ellipsoid_axes, None),
            "hard": lambda rng, n: _scaled(grazing_sphere_rays(rng, n, 1.0, 3.0), ellipsoid_axes),
            "methods": {
                "stable float64 (default)": Quadric.from_kind("ELLIPSOID", ellipsoid_axes, None),
                "textbook float64": Quadric.from_kind(
                    "ELLIPSOID", ellipsoid_axes, None, formula="textbook"
                ),
                "stable float32": Quadric.from_kind(
                    "ELLIPSOID", ellipsoid_axes, None, precision="float32"
                ),
            },
            "mesh": ("uv_sphere", [(32, 16), (128, 64), (512, 256)]),
            "scale": ellipsoid_axes,
        },
        {
            "name": "cylinder",
            "family": "implicit",
            "exact": shape("cylinder"),
            "hard": lambda rng, n: _cylinder_grazing(rng, n),
            "methods": {
                "stable (default)": shape("cylinder"),
                "textbook": shape("cylinder", formula="textbook"),
            },
            "mesh": ("cylinder", [32, 128, 512]),
        },
        {
            "name": "cone",
            "family": "implicit",
            "exact": shape("cone"),
            "hard": generator_cone_rays,
            "methods": {
                "stable (default)": shape("cone"),
                "textbook": shape("cone", formula="textbook"),
            },
            "mesh": ("cone", [32, 128, 512]),
        },
        {
            "name": "torus",
            "family": "implicit",
            "exact": shape("torus"),
            "hard": lambda rng, n: grazing_torus_rays(rng, n, 1.0, 0.25),
            "methods": {
                "closed form + Newton (default)": shape("torus"),
                "closed form": shape("torus", solver="closed_form"),
                "Sturm": shape("torus", solver="sturm"),
            },
            "mesh": ("torus", [(48, 12), (192, 48), (768, 192)]),
        },
        {
            "name": "torus at 1e5 (hard)",
            "family": "implicit",
            "exact": shape("torus"),
            "rays": lambda rng, n: general_rays(
                rng, n, np.array([-1.25, -1.25, -0.25]), np.array([1.25, 1.25, 0.25]), 1e5
            ),
            "methods": {
                "closed form + Newton (default)": shape("torus"),
                "closed form": shape("torus", solver="closed_form"),
                "Sturm": shape("torus", solver="sturm"),
            },
        },
        {
            "name": "thin torus r/R=1e-3 (hard)",
            "family": "implicit",
            "exact": Torus(1.0, 1e-3),
            "rays": lambda rng, n: _thin_torus_rays(rng, n),
            "methods": {
                "closed form + Newton (default)": Torus(1.0, 1e-3),
                "closed form": Torus(1.0, 1e-3, solver="closed_form"),
                "Sturm": Torus(1.0, 1e-3, solver="sturm"),
            },
        },
        {
            "name": "parametric sphere",
            "family": "parametric",
            "exact": shape("sphere"),
            "hard": lambda rng, n: grazing_sphere_rays(rng, n, 1.0, 3.0),
            "methods": {
                "Newton, residual 1e-13 (default)": shape("parametric sphere"),
                "Newton, residual 1e-9": shape("parametric sphere", residual_tolerance=1e-9),
            },
            "slow": True,
        },
        {
            "name": "parametric torus",
            "family": "parametric",
            "exact": shape("torus"),
            "hard": lambda rng, n: grazing_torus_rays(rng, n, 1.0, 0.25),
            "methods": {
                "Newton, residual 1e-13 (default)": shape("parametric torus"),
                "Newton, residual 1e-9": shape("parametric torus", residual_tolerance=1e-9),
            },
            "slow": True,
        },
        {
            # A twist about the sphere's own axis maps the sphere onto itself: the exact answer
            # is the sphere's, while the intersector still follows the curved ray D⁻¹(o + t·d).
            "name": "twisted sphere (deformed)",
            "family": "deformed",
            "exact": shape("sphere"),
            "hard": lambda rng, n: grazing_sphere_rays(rng, n, 1.0, 3.0),
            "methods": _curved_ray_settings(
                lambda **choice: DeformedSurface(
                    shape("sphere"), [SimpleDeform("TWIST", "Z", 1.0, (-1.0, 1.0))], **choice
                )
            ),
            "slow": True,
            "very_slow": True,
        },
        _bent_torus_case(),
    ]
    return cases


#: The deformed family's curved-ray settings measured: (label, DeformedSurface keywords).
CURVED_RAY_SETTINGS = [
    ("step 1/32, tolerance 1e-10 (default)", {}),
    ("step 1/8, tolerance 1e-10", {"step_fraction": 1 / 8}),
    ("step 1/2, tolerance 1e-10", {"step_fraction": 1 / 2}),
    ("step 1/32, tolerance 1e-5", {"relative_tolerance": 1e-5}),
]


def _curved_ray_settings(make):
    return {label: make(**choice) for label, choice in CURVED_RAY_SETTINGS}


def _bent_torus_case():
    """A Bend of a torus across its limits: no closed form, so the reference is the same march
    with a much finer setting (step 1/512 of the size, brackets refined to 1e-13)."""
    surface = catalogue.surface("torus (1, 0.3)")
    lo, hi = surface.bounds()
    axis = SimpleDeform.limit_axis_of("BEND", "Z")
    bend = [SimpleDeform("BEND", "Z", 0.8, (lo[axis], hi[axis]), (0.1, 0.8))]
    reference = DeformedSurface(
        surface, bend, step_fraction=1 / 512, relative_tolerance=1e-13, method="march"
    )
    return {
        "name": "bent torus (deformed)",
        "family": "deformed",
        "exact": None,
        "reference_surface": reference,
        "bounds": reference.bounds(),
        "hard": lambda rng, n: _grazing_deformed(rng, n, reference, 1.0, 0.3),
        "methods": _curved_ray_settings(lambda **choice: DeformedSurface(surface, bend, **choice)),
        "slow": True,
        "very_slow": True,
    }


def _grazing_deformed(rng, count, deformed, R, r):
    """Rays tangent to D(S) at mapped torus points, moved 1e-12…1e-2 of r off along the normal."""
    u, v = rng.uniform(0, 2 * np.pi, (2, count))
    normal = np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)], axis=1)
    point = np.stack(
        [(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u), r * np.sin(v)], axis=1
    )
    world, world_n = deformed.apply(point), deformed.map_normals(point, normal)
    along = _unit(np.cross(world_n, rng.normal(size=(count, 3))))
    delta = 10.0 ** rng.uniform(-12, -2, count) * rng.choice([-1, 1], count)
    return world + (delta * r)[:, None] * world_n - 3.0 * along, along


def _scaled(rays, axes):
    origins, directions = rays
    return origins * np.asarray(axes), directions * np.asarray(axes)


def _far_tiny(rng, count):
    return general_rays(rng, count, np.full(3, -1e-3), np.full(3, 1e-3), 1e6)


def _thin_torus_rays(rng, count):
    angle = rng.uniform(0, 2 * np.pi, count)
    targets = np.stack([np.cos(angle), np.sin(angle), np.zeros(count)], 1)
    targets += rng.uniform(-1.2e-3, 1.2e-3, (count, 3))
    directions = _unit(rng.normal(size=(count, 3)))
    return targets - 4.0 * directions, directions


def _cylinder_grazing(rng, count):
    angle = rng.uniform(0, 2 * np.pi, count)
    delta = 10.0 ** rng.uniform(-12, -2, count) * rng.choice([-1, 1], count)
    radial = np.stack([np.cos(angle), np.sin(angle), np.zeros(count)], 1)
    along = np.stack([-np.sin(angle), np.cos(angle), rng.uniform(-0.05, 0.05, count)], 1)
    origins = radial * (1 + delta)[:, None] - 3.0 * along
    origins[:, 2] = rng.uniform(-0.5, 0.5, count)
    return origins, _unit(along)


# -- measuring ------------------------------------------------------------------------------------


def exact_normals(surface, points, parts):
    """Unit normals of the exact surface at the (float64-rounded) exact hit points."""
    _, _, gradient = surface._part_residual(points, parts)
    return gradient / np.linalg.norm(gradient, axis=1)[:, None]


def errors(hits_point, hits_normal, hit, t_ref, p_ref, n_ref):
    """Distance and normal-angle errors where both hit, and hit/miss disagreements."""
    ref_hit = np.isfinite(t_ref)
    both = hit & ref_hit
    distance = np.linalg.norm(hits_point[both] - p_ref[both], axis=1)
    cosine = np.clip(np.einsum("ij,ij->i", hits_normal[both], n_ref[both]), -1.0, 1.0)
    # arccos loses digits near 1: use the chord |n − n_ref| = 2 sin(θ/2).
    chord = np.linalg.norm(hits_normal[both] - n_ref[both], axis=1)
    angle = 2.0 * np.arcsin(np.clip(chord / 2.0, 0.0, 1.0))
    del cosine
    return {
        "max_distance": float(distance.max()) if distance.size else np.nan,
        "median_distance": float(np.median(distance)) if distance.size else np.nan,
        "max_angle": float(np.degrees(angle.max())) if angle.size else np.nan,
        "median_angle": float(np.degrees(np.median(angle))) if angle.size else np.nan,
        "disagree": int(np.sum(hit != ref_hit)),
        "compared": int(hit.size),
    }


def measure_analytic(case, args, rng_seed):
    rng = np.random.default_rng(rng_seed)
    lo, hi = case["bounds"] if "bounds" in case else case["exact"].bounds()
    make = case.get("rays") or (lambda r, n: mixed(r, n, lo, hi, case["hard"]))
    ref_count = args.reference // (4 if case.get("very_slow") else 1)
    ref_origins, ref_directions = make(rng, ref_count)
    if case.get("exact") is None:  # no closed form: a much finer setting's answer
        ref_hits = case["reference_surface"].intersect(Rays(ref_origins, ref_directions))
        t_ref = np.where(ref_hits.hit, ref_hits.t, np.inf)
        p_ref, n_ref = ref_hits.point, ref_hits.normal
    else:
        t_ref, p_ref, part_ref = exact_nearest(case["exact"], ref_origins, ref_directions)
        n_ref = np.full_like(p_ref, np.nan)
        ok = np.isfinite(t_ref)
        n_ref[ok] = exact_normals(case["exact"], p_ref[ok], part_ref[ok])
    ok = np.isfinite(t_ref)
    batch = max(args.rays // (1000 if case.get("very_slow") else 10 if case.get("slow") else 1), 20)
    repeats = 1 if case.get("very_slow") else args.repeats
    time_origins, time_directions = make(rng, batch)
    time_rays = Rays(time_origins, time_directions)
    rows = []
    for method, surface in case["methods"].items():
        hits = surface.intersect(Rays(ref_origins, ref_directions))
        row = errors(hits.point, hits.normal, hits.hit, t_ref, p_ref, n_ref)
        bound_ok = hits.hit & ok
        row["bound_holds"] = bool(
            np.all(
                np.linalg.norm(hits.point[bound_ok] - p_ref[bound_ok], axis=1)
                <= hits.error[bound_ok]
            )
        )
        seconds = best_seconds(lambda: surface.intersect(time_rays), repeats)
        row.update(
            case=case["name"],
            family=case["family"],
            method=method,
            kind="analytic",
            seconds_per_million=seconds / batch * 1e6,
            batch=batch,
        )
        rows.append(row)
        print(
            f"  {case['name']:30s} {method:34s} max {row['max_distance']:.2e}  "
            f"median {row['median_distance']:.2e}  {row['max_angle']:.1e}°  "
            f"disagree {row['disagree']}/{row['compared']}  "
            f"{row['seconds_per_million']:.3g} s/M",
            flush=True,
        )
    return rows, (ref_origins, ref_directions, t_ref, p_ref, n_ref), (time_origins, time_directions)


# -- Blender's comparators ------------------------------------------------------------------------


def blender_mesh(kind, level, scale=None):
    """A Blender primitive at the origin, the same surface as the core's defaults."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if kind == "uv_sphere":
        bpy.ops.mesh.primitive_uv_sphere_add(segments=level[0], ring_count=level[1], radius=1.0)
    elif kind == "torus":
        bpy.ops.mesh.primitive_torus_add(
            major_segments=level[0], minor_segments=level[1], major_radius=1.0, minor_radius=0.25
        )
    elif kind == "cylinder":
        bpy.ops.mesh.primitive_cylinder_add(vertices=level, radius=1.0, depth=2.0)
    elif kind == "cone":
        bpy.ops.mesh.primitive_cone_add(vertices=level, radius1=1.0, radius2=0.0, depth=2.0)
    obj = bpy.context.active_object
    if scale is not None:
        obj.data.transform(Matrix.Diagonal((*scale, 1.0)))
        obj.data.update()
    bpy.context.view_layer.update()
    return obj


def embree_build(triangles):
    """Embree's scene (its BVH) over float32 triangles; built once, not timed."""
    scene = embree_scene.EmbreeScene()
    EmbreeMesh(scene, triangles.astype(np.float32))
    return scene


def embree_cast(scene, face_normals, origins, directions):
    """Embree's nearest hits; normals are the hit triangle's own (outward) face normal."""
    result = scene.run(origins.astype(np.float32), directions.astype(np.float32), output=1)
    hit = result["geomID"] >= 0
    points = np.full((len(origins), 3), np.nan)
    points[hit] = origins[hit] + result["tfar"][hit, None].astype(np.float64) * directions[hit]
    normals = np.full((len(origins), 3), np.nan)
    normals[hit] = face_normals[result["primID"][hit]]
    return hit, points, normals


def bvh_row(tree, case, method, kind, level, faces, reference, timing):
    """Errors and time of a ``BVHTree.ray_cast`` Python loop over the reference and timing rays."""
    ref_origins, ref_directions, t_ref, p_ref, n_ref = reference
    points, normals = bvh_loop(tree, ref_origins, ref_directions)
    hit = np.isfinite(points[:, 0])
    row = errors(points, normals, hit, t_ref, p_ref, n_ref)
    count = len(timing[0])
    seconds = best_seconds(lambda: bvh_loop(tree, *timing), 1)
    row.update(
        case=case["name"],
        family=case["family"],
        method=method,
        kind=kind,
        level=str(level),
        faces=faces,
        seconds_per_million=seconds / count * 1e6,
        batch=count,
        bound_holds=None,
    )
    return row


#: Tolerances of ``core.tessellation.tessellate`` (the add-on's preview meshes) measured with
#: Blender's BVHTree, as a fraction of the surface's size (≈ 1 for every meshed case).
TESSELLATION_TOLERANCES = (1e-2, 1e-3, 1e-4)


def measure_tessellation(case, reference, timing, args):
    """``BVHTree.FromPolygons`` on our own tessellations at several tolerances, ray_cast loop."""
    rows = []
    if bpy is None or "mesh" not in case or case.get("exact") is None:
        return rows
    from core.tessellation import tessellate

    count = min(args.blender_rays, len(timing[0]))
    for tolerance in TESSELLATION_TOLERANCES:
        mesh = tessellate(case["exact"], tolerance)
        polygons = np.split(mesh.corner_verts, mesh.loop_starts[1:])
        tree = BVHTree.FromPolygons(mesh.vertices.tolist(), [p.tolist() for p in polygons])
        rows.append(
            bvh_row(
                tree,
                case,
                f"BVHTree on tessellate(tol={tolerance:g})",
                "tessellation",
                tolerance,
                mesh.face_count,
                reference,
                (timing[0][:count], timing[1][:count]),
            )
        )
        _print_row(case, rows[-1])
    return rows


def _print_row(case, r):
    print(
        f"  {case['name']:30s} {r['method']:34s} max {r['max_distance']:.2e}  "
        f"median {r['median_distance']:.2e}  {r['max_angle']:.1e}°  "
        f"disagree {r['disagree']}/{r['compared']}  "
        f"{r['seconds_per_million']:.3g} s/M",
        flush=True,
    )


def measure_blender(case, reference, timing, args):
    rows = []
    if bpy is None or "mesh" not in case:
        return rows
    kind, levels = case["mesh"]
    ref_origins, ref_directions, t_ref, p_ref, n_ref = reference
    count = min(args.blender_rays, len(timing[0]))
    time_origins, time_directions = timing[0][:count], timing[1][:count]
    for level in levels:
        obj = blender_mesh(kind, level, case.get("scale"))
        depsgraph = bpy.context.evaluated_depsgraph_get()
        tree = BVHTree.FromObject(obj, depsgraph)
        faces = len(obj.data.polygons)
        label = f"{kind} {level if isinstance(level, int) else '×'.join(map(str, level))}"
        rows.append(
            bvh_row(
                tree,
                case,
                f"BVHTree.ray_cast {label}",
                "bvh",
                level,
                faces,
                reference,
                (time_origins, time_directions),
            )
        )
        scene = bpy.context.scene
        points, normals = scene_loop(scene, depsgraph, ref_origins, ref_directions)
        hit = np.isfinite(points[:, 0])
        row = errors(points, normals, hit, t_ref, p_ref, n_ref)
        seconds = best_seconds(
            lambda: scene_loop(scene, depsgraph, time_origins, time_directions), 1
        )
        row.update(
            case=case["name"],
            family=case["family"],
            method=f"Scene.ray_cast {label}",
            kind="scene",
            level=str(level),
            faces=faces,
            seconds_per_million=seconds / count * 1e6,
            batch=count,
            bound_holds=None,
        )
        rows.append(row)
        if embree_scene is not None:
            mesh = obj.data
            mesh.calc_loop_triangles()
            vertices = np.array([v.co[:] for v in mesh.vertices])
            tris = np.array([t.vertices[:] for t in mesh.loop_triangles])
            triangles = vertices[tris]
            face_normals = np.array([t.normal[:] for t in mesh.loop_triangles])
            embree = embree_build(triangles)
            hit, points, normals = embree_cast(embree, face_normals, ref_origins, ref_directions)
            row = errors(points, normals, hit, t_ref, p_ref, n_ref)
            big = len(timing[0])
            seconds = best_seconds(
                lambda: embree_cast(embree, face_normals, timing[0], timing[1]), args.repeats
            )
            row.update(
                case=case["name"],
                family=case["family"],
                method=f"Embree {label}",
                kind="embree",
                level=str(level),
                faces=faces,
                seconds_per_million=seconds / big * 1e6,
                batch=big,
                bound_holds=None,
            )
            rows.append(row)
        for r in rows[-(3 if embree_scene is not None else 2) :]:
            _print_row(case, r)
    return rows


# -- output ---------------------------------------------------------------------------------------


def ratio_to_bvh(rows):
    """Each row's time over the BVHTree loop's on the same case's middle tessellation."""
    baseline = {}
    for row in rows:
        if row["kind"] == "bvh":
            baseline.setdefault(row["case"], []).append(row["seconds_per_million"])
    reference = {case: sorted(values)[len(values) // 2] for case, values in baseline.items()}
    # Hard cases and families without a mesh use the matching plain case's BVH loop.
    fallback = {
        "sphere r=1e-3 at 1e6 (hard)": "sphere",
        "torus at 1e5 (hard)": "torus",
        "thin torus r/R=1e-3 (hard)": "torus",
        "parametric sphere": "sphere",
        "parametric torus": "torus",
        "twisted sphere (deformed)": "sphere",
        "bent torus (deformed)": "torus",
    }
    for row in rows:
        base = reference.get(row["case"]) or reference.get(fallback.get(row["case"], ""))
        row["vs_bvh"] = row["seconds_per_million"] / base if base else np.nan


def chart(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"implicit": "tab:blue", "parametric": "tab:green", "deformed": "tab:purple"}
    markers = {"analytic": "o", "bvh": "s", "scene": "D", "embree": "^", "tessellation": "P"}
    fig, axes = plt.subplots(1, 2, figsize=(17, 7.5), sharex=True)
    for ax, key, title in (
        (axes[0], "max_distance", "largest distance error"),
        (axes[1], "median_distance", "median distance error"),
    ):
        for row in rows:
            value = row[key]
            if not np.isfinite(value):
                continue
            value = max(value, 1e-18)  # exact answers drawn on the floor
            color = (
                colors[row["family"]]
                if row["kind"] == "analytic"
                else {
                    "bvh": "tab:red",
                    "scene": "tab:orange",
                    "embree": "tab:gray",
                    "tessellation": "tab:brown",
                }[row["kind"]]
            )
            hollow = "default" not in row["method"] and row["kind"] == "analytic"
            ax.scatter(
                row["seconds_per_million"],
                value,
                marker=markers[row["kind"]],
                s=46,
                facecolors="none" if hollow else color,
                edgecolors=color,
                linewidths=1.4,
            )
            if row["kind"] == "analytic" and key == "max_distance":
                ax.annotate(
                    f"{row['case']}: {row['method'].replace(' (default)', '*')}",
                    (row["seconds_per_million"], value),
                    fontsize=5.5,
                    xytext=(3, 2),
                    textcoords="offset points",
                    color=color,
                )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("seconds per million rays (this machine)")
        ax.set_ylabel(f"{title} vs mpmath (scene units, size ≈ 1)")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.25)
    from matplotlib.lines import Line2D

    legend = [
        Line2D([], [], marker="o", ls="", color=c, label=f"core, {f}") for f, c in colors.items()
    ]
    legend += [
        Line2D(
            [],
            [],
            marker="o",
            ls="",
            markerfacecolor="none",
            color="black",
            label="core, non-default choice",
        )
    ]
    legend += [
        Line2D([], [], marker="s", ls="", color="tab:red", label="BVHTree.ray_cast loop"),
        Line2D([], [], marker="D", ls="", color="tab:orange", label="Scene.ray_cast loop"),
        Line2D([], [], marker="^", ls="", color="tab:gray", label="Embree (embreex)"),
        Line2D(
            [],
            [],
            marker="P",
            ls="",
            color="tab:brown",
            label="BVHTree.ray_cast loop on core.tessellation meshes",
        ),
    ]
    axes[1].legend(handles=legend, fontsize=8, loc="lower right")
    fig.suptitle(
        "Accuracy versus time: exact surfaces (core) and Blender's meshes "
        "(errors of 0 drawn at 1e-18)"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=130)


def _fmt(x, digits=2):
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "**no**"
    if not np.isfinite(x):
        return "—"
    return "0" if x == 0 else f"{x:.{digits}e}"


def write_markdown(rows, path, args, notes):
    lines = [
        "# Accuracy versus time",
        "",
        "Generated by `scripts/accuracy_report.py` (run it in the bpy venv: "
        "`.venv/bpy-5.2.3/bin/python scripts/accuracy_report.py`, or "
        "`python3 scripts/dev.py bench`). Every number below comes from one run on one machine: "
        f"Python {platform.python_version()}, NumPy {np.__version__}, "
        f"{'Blender ' + bpy.app.version_string if bpy else 'no bpy'}, {platform.machine()}.",
        "",
        "![accuracy versus time](accuracy.png)",
        "",
        "## How it is measured",
        "",
        "- Rays: fixed seeds. Each plain case mixes general rays (from 2.5 sizes away, aimed at "
        "the bounding box widened 20%) with a quarter of the family's hard rays: grazing rays "
        "at 1e-12…1e-2 of the radius from tangency (spheres, cylinder, torus tube), rays "
        "parallel to a cone generator. The *(hard)* cases are hard throughout: a sphere of "
        "radius 1e-3 seen from 1e6, a torus seen from 1e5, a torus with r/R = 1e-3.",
        f"- Errors: against 60-digit mpmath nearest hits from the exact float64 inputs "
        f"(`harness/reference.py`) on {args.reference} rays per case (a quarter of that for "
        "the deformed family). *distance*: |computed point − exact point| where both hit; "
        "*angle*: between the computed normal and the exact surface normal at the exact point; "
        "*disagree*: rays where one answer hits and the other misses (for meshes these lie "
        "along silhouettes and rims); *bound holds*: every computed point lies within its own "
        "`Hits.error` of the exact one.",
        f"- Time: best of {args.repeats} on {args.rays:,} rays for the implicit family (1/10 of "
        "that for the parametric, 1/1000 and one repeat for the deformed), seconds per million "
        "rays, "
        "`intersect` with normals and error bounds. Blender's loops are Python loops over "
        f"{args.blender_rays:,} rays of the same set (BVH built once, not timed); Embree gets "
        "the whole batch in one call (its BVH also built once, not timed; float32 like "
        "Blender's meshes).",
        "- The deformed family's curved-ray settings (`DeformedSurface(step_fraction=, "
        "relative_tolerance=)`): the twisted sphere maps onto itself, so mpmath on the sphere is "
        "exact; the bent torus has no closed form and is measured against the same march at a "
        "much finer setting (step 1/512, tolerance 1e-13), whose hard rays graze D(S) at mapped "
        "torus points.",
        "- *BVHTree on tessellate(tol=…)*: the add-on's own preview meshes "
        "(`core.tessellation.tessellate(surface, tol)`, measured deviation ≤ tol) loaded with "
        "`BVHTree.FromPolygons` and cast in the same Python `ray_cast` loop, against the exact "
        "surface.",
        "- *× BVH*: time over the `BVHTree.ray_cast` loop on the same surface's middle "
        "tessellation in this run (for hard and mesh-less cases: the matching plain case's). "
        "Below 1 is faster than Blender's own loop.",
        "",
    ]
    for note in notes:
        lines.append(f"> {note}")
        lines.append("")
    lines += [
        "## Results",
        "",
        "| case | method | largest distance | median distance | largest angle (°) | "
        "median angle (°) | disagree | bound holds | s / M rays | × BVH |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['case']} | {row['method']} | {_fmt(row['max_distance'])} | "
            f"{_fmt(row['median_distance'])} | {_fmt(row['max_angle'])} | "
            f"{_fmt(row['median_angle'])} | {row['disagree']}/{row['compared']} | "
            f"{_fmt(row.get('bound_holds'))} | {row['seconds_per_million']:.3g} | "
            f"{_fmt(row['vs_bvh'], 2) if np.isfinite(row['vs_bvh']) else '—'} |"
        )
    lines += ["", "## Reading it", ""]
    lines += [deformed_reading(rows) if item is DEFORMED_READING else item for item in READING]
    path.write_text("\n".join(lines) + "\n")


#: Stands in READING for the deformed family's bullet, which quotes this run's rows.
DEFORMED_READING = object()


def deformed_reading(rows):
    """The deformed family's bullet of "Reading it", from the measured rows."""
    by = {(row["case"], row["method"]): row for row in rows if row.get("kind") == "analytic"}
    labels = [label for label, _ in CURVED_RAY_SETTINGS]
    steps = labels[:3]
    bent = [by.get(("bent torus (deformed)", label)) for label in labels]
    twisted = [by.get(("twisted sphere (deformed)", label)) for label in labels]
    if None in bent or None in twisted:
        return "- **Deformed: step and tolerance.** (not measured in this run)"
    lost = ", ".join(str(row["disagree"]) for row in bent[:3])
    kept = [label for label, row in zip(labels, bent, strict=True) if row["bound_holds"]]
    broken = [label for label, row in zip(labels, bent, strict=True) if not row["bound_holds"]]
    same = len({_fmt(row["max_distance"]) for row in twisted}) == 1
    return (
        "- **Deformed: step and tolerance.** The solver is issue 9's: the pieces' conservative "
        "boxes, then bracketed roots of F(D⁻¹(o + t·d)) (`DeformedSurface`), its times here "
        "taken on batches of a few hundred rays, where its set-up dominates "
        "(`scripts/bench_deformed_scale.py` times 20,000-ray batches against Blender's loop). "
        "A coarser step follows the preimage curve less closely: grazing rays whose preimage "
        f"dips shallowly into S are lost (bent torus: {lost} disagreements of "
        f"{bent[0]['compared']} at steps {', '.join(step.split(',')[0][5:] for step in steps)}), "
        "and a ray that skips a dip takes a farther crossing, which its bound (the accuracy "
        "of the crossing found) does not cover: the bound holds for "
        + ("; ".join(kept) if kept else "no setting")
        + (f" and not for {'; '.join(broken)}" if broken else "")
        + ". "
        + (
            "The twisted sphere maps onto itself, which the solver recognises and intersects "
            "as S itself, so its rows measure that shortcut (the same digits at every "
            "setting). "
            if same
            else ""
        )
        + "The refinement tolerance sets the bound; the error is second order in the bracket. "
        "Defaults stay: step 1/32, tolerance 1e-10 (`DEFORM_STEP_FRACTION`, "
        "`DEFORM_RELATIVE_TOLERANCE`)."
    )


READING = [
    "- **Defaults.** Each default is the choice that keeps the error bound true and the digits "
    'on the hard cases at a moderate cost. `formula="stable"`: the textbook formula loses '
    "hit/miss decisions on the far tiny sphere (see its *disagree* column) and has no root "
    'at all for a ray along a cone generator. `precision="float64"`: float32 keeps ~7 digits '
    "and, in NumPy, is not faster here (the casts cost what the narrower arithmetic saves: see "
    "the *s / M rays* column); secondary rays from float32 hits re-hit their own surface "
    "(the offset covers the hit's error, not the next float32 solve's). It is kept as a "
    'measured option, not a recommendation. Torus `solver="closed_form_newton"`: Sturm gives '
    "the same digits on these rays at several times the cost (its value is certainty about root "
    "counts); closed form alone loses digits on thin tori.",
    "- **Where the bound itself fails** (*bound holds* = no): float32 roots seen from 1e6 "
    "are off by ~0.06 (float32's spacing there), more than a 1e-3 sphere's size, so the "
    "answer can be the wrong root of the pair, which no residual-based bound can detect — "
    "float32 is for nearby primary rays only. A parametric surface with a loose residual "
    "tolerance (1e-9) can converge to a point off the surface on grazing rays (torus row): "
    "the parametric family's own bound does not cover that yet.",
    "- **Where digits are still lost.** Grazing rays: a tangent ray has a double root, so "
    "about √ε of the radius (~1e-8) is the honest limit, and `Hits.error` grows to say so "
    "(the contract holds for every default choice). A spindle torus's axis meets "
    "its two singular points (double roots, √ε). The published quartic test set "
    "(`tests/core/stability/test_stability_quartics.py`) lists the cases each solver loses: "
    "coefficient spreads of 1e13 and more, which the torus never produces because it solves "
    "in a shifted, scaled frame. Parametric Newton stops at its residual tolerance: about "
    "√(tolerance) of the size on grazing rays.",
    "- **Blender's meshes** answer a different question, the tessellation's: their distance "
    "error is the mesh's chord error (≈ r(1 − cos(π/n))) and much more on grazing rays, "
    "their normals are flat-face normals (degrees, not 1e-9 degrees), and their hit/miss "
    "answers differ from the surface's along silhouettes (*disagree*). A finer tessellation "
    "buys error linearly in faces and costs BVH build time and memory; Embree is the fast "
    "way to cast many rays at a mesh (one call, C++); the core's implicit defaults keep "
    "~1e-10 of the size on these hard ray sets (1e-15 median) at a fraction of the cost of "
    "Blender's own Python `BVHTree.ray_cast` loop (*× BVH* column); the parametric family "
    "(Newton) and above all the deformed family (curved-ray march) cost more than that loop.",
    DEFORMED_READING,  # filled in from the measured rows (deformed_reading)
    "- **Our tessellations in Blender's BVH** behave like Blender's primitives of the same "
    "face count: the median error tracks the requested tolerance, the largest is set by "
    "grazing rays and silhouettes (hit/miss flips), normals are flat-face normals. The "
    "tessellation tolerance buys accuracy of the preview only; rays on the exact surface are "
    "both more accurate and, for the implicit family, faster than the loop.",
    "- **Found by the stability suite and fixed**: a deformed hit's bound left out the last "
    "chord's own (grazing) hit error; the hit error bound of a grazing ray did "
    "not cover the rounding of the hit point seen through the grazing slope (a 1e-3 sphere "
    "grazed at 1e-12 claimed 3.5e-12 for a true 5.5e-12); rays exactly through a cone's apex "
    "missed 30% of the time (c = ρ² − w² is now formed in doubled precision).",
]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rays", type=int, default=200_000, help="timing batch (implicit)")
    parser.add_argument("--reference", type=int, default=400, help="mpmath-checked rays per case")
    parser.add_argument("--blender-rays", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="tiny batches (smoke test)")
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "docs")
    parser.add_argument("--cases", nargs="*", help="only the cases whose name starts so")
    parser.add_argument("--no-blender", action="store_true", help="skip Blender and Embree")
    parser.add_argument(
        "--render-only",
        action="store_true",
        help="redraw accuracy.md/.png from the last run's accuracy.json",
    )
    args = parser.parse_args(argv)
    if args.quick:
        args.rays, args.reference, args.blender_rays, args.repeats = 4000, 60, 2000, 1
    notes = []
    if bpy is None:
        notes.append(
            "bpy is not importable here: Blender's comparators were skipped. Run the "
            "script with the bpy venv's Python."
        )
    if embree_scene is None:
        message = (
            "embreex is not installed: the Embree comparator was skipped "
            "(`pip install embreex` adds it; it installs cleanly for Python 3.13)."
        )
        print("note: " + message)
        notes.append(message)
    import json

    if args.render_only:
        saved = json.loads((args.out / "accuracy.json").read_text())
        rows, notes = saved["rows"], saved["notes"]
        for key in ("rays", "reference", "blender_rays", "repeats"):
            setattr(args, key, saved["args"][key])
        chart(rows, args.out / "accuracy.png")
        write_markdown(rows, args.out / "accuracy.md", args, notes)
        return 0
    rows = []
    for index, case in enumerate(build_cases()):
        if args.cases and not any(case["name"].startswith(prefix) for prefix in args.cases):
            continue
        print(f"{case['family']}: {case['name']}", flush=True)
        analytic, reference, timing = measure_analytic(case, args, 1000 + index)
        rows += analytic
        if not args.no_blender:
            rows += measure_blender(case, reference, timing, args)
            rows += measure_tessellation(case, reference, timing, args)
    ratio_to_bvh(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "accuracy.json").write_text(
        json.dumps(
            {
                "rows": rows,
                "notes": notes,
                "args": {
                    key: getattr(args, key)
                    for key in ("rays", "reference", "blender_rays", "repeats")
                },
            },
            indent=1,
            default=float,
        )
    )
    chart(rows, args.out / "accuracy.png")
    write_markdown(rows, args.out / "accuracy.md", args, notes)
    print(f"wrote {args.out / 'accuracy.md'} and {args.out / 'accuracy.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
