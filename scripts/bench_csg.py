"""Exact CSG against POV-Ray 3.7's CSG on one scene: time on one thread and pixel coverage.

    .venv/bpy-5.2.3/bin/python scripts/bench_csg.py [--quick] [--width 960 --height 540]
        [--repeat 2] [--out docs/benchmarks] [--mesh-only]

The scene (``SCENE``): a lens (the intersection of two spheres), a block drilled through by a
cylinder, a torus with its top cut off by a box, a union of a sphere and a capped cylinder minus
a smaller sphere, on a ground plane, with two point lights casting shadows — the same camera
rays, lights and placements as POV-Ray's ``intersection``/``difference``/``union`` of the same
primitives (the conventions of ``scripts/bench_povray.py``, whose camera, matrix and Targa
helpers this script imports). In one run it

1. renders the ``shaded`` pass (Lambert, two lights, shadow rays) and the ``index`` pass through
   ``core.render`` on one thread, best of ``--repeat``;
2. times ``povray +WT1`` on the same scene (start-up and parsing included), best of
   ``--repeat``, and renders it once more with flat per-object colours;
3. compares POV-Ray's coverage and object ids with our index pass pixel by pixel (they should
   agree except on silhouette pixels, where a ray grazes an edge), and writes the two shaded
   images side by side with the pixels whose object differs. (The two shaded images differ in
   brightness: POV-Ray's lights are not given in watts; only geometry is compared.)

4. measures the accuracy of the scene's CSG objects against a 60-digit mpmath reference (each
   leaf's exact roots, then the interval logic with exact inside tests: ``harness/mp_csg.py``)
   on ``--reference`` random rays per object: the largest distance between our
   hit and the exact one, the largest reported error bound, and whether every bound covers
   its error.

5. measures the **preview meshes** of the scene's CSG objects (``mesh_rows``):
   ``core.tessellation.tessellate`` of each object's formula (``core.csg.formula``) at
   tolerances of 5e-3 and 2e-3 times half its bounding box's largest side, with the octree's
   sharp-feature placement and without it (``sharp=False``, the smooth placement it replaced),
   in one process: faces, the measured largest deviation over the tolerance, whether every
   edge lies on exactly two faces (once each way), corners whose normal points against their
   face, CPU seconds.

``--mesh-only`` runs step 5 alone and rewrites the report with the render and accuracy
results already in ``csg_render.json``. Writes ``csg_render.json`` and ``csg_render.png`` into
``--out`` and the report ``docs/csg.md``. Without ``povray`` on the PATH (``apt-get install
povray``) only our side runs, and the report says so.
"""

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import pathlib  # noqa: E402
import shutil  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, REPO)


import core  # noqa: E402
from core.render import Camera, Light, Render, make_plan  # noqa: E402
from harness.geometry import look_at  # noqa: E402
from harness.mp_csg import exact_first  # noqa: E402
from harness.povray import (  # noqa: E402
    P,
    coverage,
    placed,
    pov_header,
    pov_matrix,
    pov_vector,
    run_povray,
)

LIGHTS = [("key", (3.0, -3.0, 4.0), 600.0), ("fill", (-4.0, -2.5, 5.0), 350.0)]
CAMERA_LOCATION = (0.0, -9.0, 3.0)
CAMERA_TARGET = (0.0, 0.0, -0.3)
CAMERA_LENS = 30.0
WORLD = (0.05, 0.05, 0.06)


def _leaf(kind, matrix=None, **parameters):
    """A primitive as (kind, parameters, world_from_local)."""
    return ("leaf", kind, parameters, np.eye(4) if matrix is None else matrix)


def _node(kind, matrix, *operands):
    return ("node", kind, operands, matrix)


#: (name, tree, albedo): the objects; a tree is nested _node/_leaf tuples.
SCENE = [
    ("floor", _leaf("plane", placed((0.0, 0.0, -1.0))), (0.8, 0.8, 0.8)),
    (
        "lens",
        _node(
            "intersection",
            placed((-2.4, 0.3, 0.0), ("y", 0.4)),
            _leaf("sphere", placed((0.55, 0.0, 0.0)), radius=1.0),
            _leaf("sphere", placed((-0.55, 0.0, 0.0)), radius=1.0),
        ),
        (0.55, 0.75, 0.95),
    ),
    (
        "drilled block",
        _node(
            "difference",
            placed((0.0, 0.6, -0.4), ("z", 0.5)),
            _leaf("box", size=(0.8, 0.8, 0.6)),
            _leaf("cylinder", radius=0.35, depth=2.0),
            _leaf("cylinder", placed((0.0, 0.0, 0.0), ("x", np.pi / 2)), radius=0.2, depth=2.0),
        ),
        (0.9, 0.55, 0.3),
    ),
    (
        "cut torus",
        _node(
            "difference",
            placed((2.3, -0.2, -0.55), ("x", 0.3)),
            _leaf("torus", major_radius=0.8, minor_radius=0.3),
            _leaf("box", placed((0.0, 0.0, 0.6)), size=(1.5, 1.5, 0.55)),
        ),
        (0.35, 0.8, 0.45),
    ),
    (
        "capsule",
        _node(
            "difference",
            placed((0.3, 2.8, -0.2), ("y", 0.7)),
            _node(
                "union",
                np.eye(4),
                _leaf("sphere", placed((0.0, 0.0, 0.6)), radius=0.5),
                _leaf("cylinder", radius=0.5, depth=1.2),
                _leaf("sphere", placed((0.0, 0.0, -0.6)), radius=0.5),
            ),
            _leaf("sphere", placed((0.4, 0.0, 0.6)), radius=0.35),
        ),
        (0.85, 0.4, 0.75),
    ),
]

_PRIMITIVES = {
    "plane": lambda p: core.Plane(None),
    "sphere": lambda p: core.Sphere(p["radius"]),
    "box": lambda p: core.Box(p["size"]),
    "cylinder": lambda p: core.Cylinder(p["radius"], p["depth"]),
    "torus": lambda p: core.Torus(p["major_radius"], p["minor_radius"]),
}
_NODES = {"union": core.Union, "intersection": core.Intersection, "difference": core.Difference}


def surface_of(tree):
    """Our core surface of a tree: Instances of primitives and CSG nodes."""
    if tree[0] == "leaf":
        _, kind, parameters, matrix = tree
        return core.Instance(_PRIMITIVES[kind](parameters), matrix)
    _, kind, operands, matrix = tree
    return core.Instance(_NODES[kind](*map(surface_of, operands)), matrix)


def pov_of(tree):
    """POV-Ray text of a tree (Y and Z swapped as in ``bench_povray``), without a texture."""
    if tree[0] == "leaf":
        _, kind, p, matrix = tree
        if kind == "plane":
            body = "plane { y, 0"
        elif kind == "sphere":
            body = f"sphere {{ <0, 0, 0>, {p['radius']!r}"
        elif kind == "box":
            half = P @ np.asarray(p["size"], float)
            body = f"box {{ {pov_vector(-half)}, {pov_vector(half)}"
        elif kind == "cylinder":
            half = 0.5 * p["depth"]
            body = f"cylinder {{ <0, {-half!r}, 0>, <0, {half!r}, 0>, {p['radius']!r}"
        elif kind == "torus":
            body = f"torus {{ {p['major_radius']!r}, {p['minor_radius']!r}"
        else:
            raise ValueError(f"unknown primitive {kind!r}")
        return f"{body} {pov_matrix(matrix)} }}"
    _, kind, operands, matrix = tree
    inner = "\n  ".join(pov_of(operand) for operand in operands)
    return f"{kind} {{\n  {inner}\n  {pov_matrix(matrix)}\n}}"


def build(width, height):
    """(scene, camera, lights, albedo) in our core."""
    scene = core.Scene(
        [core.Instance(surface_of(tree), np.eye(4), name) for name, tree, _ in SCENE]
    )
    camera = Camera(
        matrix_world=tuple(map(tuple, look_at(CAMERA_LOCATION, CAMERA_TARGET))),
        lens=CAMERA_LENS,
        resolution_x=width,
        resolution_y=height,
        clip_start=0.01,
        clip_end=1e9,
    )
    lights = [
        Light("POINT", watts, location=location, name=name) for name, location, watts in LIGHTS
    ]
    return scene, camera, lights, [albedo for *_, albedo in SCENE]


def write_pov(path, camera):
    """The scene as a POV-Ray 3.7 file: shaded, or flat object ids with ``INDEX=1``."""
    lines = pov_header(
        camera,
        LIGHTS,
        ["Written by scripts/bench_csg.py: the same CSG, camera rays and lights as our render."],
    )
    for index, (name, tree, albedo) in enumerate(SCENE):
        flat = (index + 1) / 16.0
        lines.append(
            f"object {{ {pov_of(tree)}\n"
            f"  #if (INDEX) pigment {{ rgb <{flat!r}, 0, 0> }} finish {{ ambient 1 diffuse 0 }}\n"
            f"  #else pigment {{ rgb {pov_vector(albedo)} }} finish {{ ambient 0.05 diffuse 0.8 }}"
            f" #end\n}}  // {name}"
        )
    with open(path, "w") as handle:
        handle.write("\n".join(lines) + "\n")
    return path


def time_ours(scene, camera, lights, albedo, passes, repeat):
    """(best seconds, result) of ``repeat`` one-thread renders, the plan included."""
    best = None
    for _ in range(repeat):
        began = time.perf_counter()
        plan = make_plan(scene, camera, passes, lights, WORLD, albedo)
        result = Render(plan, threads=1).run()
        seconds = time.perf_counter() - began
        if best is None or seconds < best[0]:
            best = (seconds, result)
    return best


def side_by_side(path, ours_shaded, pov_rgba, mismatch):
    """Write ours | POV-Ray | where coverage differs, as one PNG (matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ours = np.clip(ours_shaded[..., :3], 0.0, 1.0) ** (1 / 2.2)
    theirs = (pov_rgba[..., :3] / 255.0) ** (1 / 2.2)
    figure, axes = plt.subplots(1, 3, figsize=(15, 3.4), dpi=100)
    for axis, image, title in (
        (axes[0], ours, "ours (core.csg)"),
        (axes[1], theirs, "POV-Ray 3.7"),
        (axes[2], mismatch, "object ids differ"),
    ):
        axis.imshow(image, cmap="gray_r" if image.ndim == 2 else None, interpolation="nearest")
        axis.set_title(title)
        axis.axis("off")
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


def accuracy(count, rng):
    """Per CSG object of the scene: distance errors against mpmath and the error bounds."""
    rows = []
    for name, tree, _ in SCENE[1:]:
        solid = surface_of(tree)
        lo, hi = solid.bounds()
        centre, size = 0.5 * (lo + hi), float(np.linalg.norm(hi - lo))
        direction = rng.normal(size=(count, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        target = centre + 0.45 * (hi - lo) * rng.uniform(-1.0, 1.0, size=(count, 3))
        rays = core.Rays(target - 2.0 * size * direction, direction)
        hits = solid.intersect(rays)
        exact = exact_first(solid, rays.origins, rays.directions)
        both = hits.hit & np.isfinite(exact)
        distance = np.abs(hits.t[both] - exact[both])  # unit directions
        rows.append(
            dict(
                object=name,
                rays=count,
                hits=int(hits.hit.sum()),
                hit_disagreements=int((hits.hit != np.isfinite(exact)).sum()),
                max_distance=float(distance.max()) if distance.size else 0.0,
                max_bound=float(hits.error[both].max()) if distance.size else 0.0,
                covered=bool(np.all(distance <= hits.error[both])),
            )
        )
    return rows


#: Relative tolerances of the preview-mesh rows (times half the largest side of the box).
MESH_TOLERANCES = (5e-3, 2e-3)


def mesh_quality(mesh):
    """(closed, against, against_area): whether every edge lies on exactly two faces, once in
    each direction; how many corners have a normal pointing against their face's (Newell)
    normal; and the fraction of the mesh's area on faces with such a corner."""
    face = np.repeat(np.arange(mesh.face_count), mesh.face_sizes)
    corner = np.arange(mesh.corner_verts.size)
    ends = np.repeat(mesh.loop_starts + mesh.face_sizes, mesh.face_sizes)
    following = np.where(
        corner + 1 == ends, np.repeat(mesh.loop_starts, mesh.face_sizes), corner + 1
    )
    closed = mesh.open_edge_count(oriented=True) == 0
    points = mesh.vertices[mesh.corner_verts]
    newell = np.add.reduceat(np.cross(points, points[following]), mesh.loop_starts)
    opposed = np.einsum("ij,ij->i", newell[face], mesh.corner_normals) < 0.0
    area = 0.5 * np.linalg.norm(newell, axis=1)
    turned = np.unique(face[opposed])
    return closed, int(opposed.sum()), float(area[turned].sum() / max(area.sum(), 1e-300))


def mesh_rows(names=None, tolerances=MESH_TOLERANCES, modes=(True, False)):
    """Preview meshes of the scene's CSG objects: one row per object, tolerance and mode."""
    from core.csg.formula import csg_formula
    from core.tessellation import tessellate

    rows = []
    for name, tree, _ in SCENE[1:]:
        if names is not None and name not in names:
            continue
        formula = csg_formula(surface_of(tree))
        lo, hi = surface_of(tree).bounds()
        half = 0.5 * float(np.max(hi - lo))
        for relative in tolerances:
            for sharp in modes:
                tolerance = relative * half
                began = time.process_time()
                mesh = tessellate(formula, tolerance, sharp=sharp)
                seconds = time.process_time() - began
                closed, against, against_area = mesh_quality(mesh)
                rows.append(
                    dict(
                        object=name,
                        relative=relative,
                        sharp=sharp,
                        faces=int(mesh.face_count),
                        ratio=float(mesh.max_deviation / tolerance),
                        closed=closed,
                        against=against,
                        against_area=against_area,
                        seconds=seconds,
                    )
                )
                print(f"[bench_csg] mesh {rows[-1]}", flush=True)
    return rows


def mesh_markdown(rows, command):
    """The "Preview meshes" section of docs/csg.md (``command`` the run that measured it)."""
    lines = [
        "## Preview meshes",
        "",
        f"Measured by `.venv/bpy-5.2.3/bin/python {command.strip()}`: "
        "`core.tessellation.tessellate` of each object's formula (`core.csg.formula`: min, max "
        "and negation of its primitives' defining functions) by the interval octree, at "
        "tolerance = rel × half the largest side of its box; one process, CPU seconds. "
        "*Sharp*: vertices at creases and corners placed by the QEF of their edge crossings "
        'and exact normals (Ju et al., "Dual contouring of Hermite data", 2002), then moved '
        "onto the crease by local QEFs; *before*: the same octree with `sharp=False`, each "
        "vertex Newton-projected from the mean of its crossings (it cuts across the creases, "
        "and the refinement there explodes). Deviation: the octree's certified measurement "
        "(`face_deviation`). Closed: every edge on exactly two faces, once each way. Against: "
        "corners whose normal points against their face's own (Newell) normal, and the share "
        "of the mesh's area on faces with such a corner.",
        "",
        "| object | rel tol | placement | faces | max deviation / tolerance | closed | "
        "against | against, area | seconds |",
        "| --- | ---: | --- | ---: | ---: | --- | ---: | ---: | ---: |",
    ]
    for row in rows:
        lines.append(
            f"| {row['object']} | {row['relative']:g} | "
            f"{'sharp' if row['sharp'] else 'before'} | {row['faces']:,} | "
            f"{row['ratio']:.3f} | {'yes' if row['closed'] else 'NO'} | "
            f"{row['against']:,} | {100 * row['against_area']:.2f} % | "
            f"{row['seconds']:.2f} |"
        )
    lines += [
        "",
        "Corner normals are exact: ∇F at a vertex off the creases; at a crease vertex (and on "
        "the faces around it) the normal of the face's own operand, the one whose surface its "
        "centroid lies nearest where that surface bounds the solid, carried to the vertex by a "
        "Taylor step from probes around it "
        "(exact for quadric operands, second order for a torus; checked against closed-form "
        "operand normals in `tests/core/tessellation/test_octree_creases.py`). With the sharp "
        "placement, the faces with a corner against them are mostly faces the local refinement "
        "made next to a crease, and slivers along a crease (where the lattice runs along it, "
        "all four vertices of a quad land on it); they hold the share of the area in the "
        "table.",
        "",
        "Limits: where sharp features lie closer together than a leaf (a box poking through "
        "another), the octree meshes once more with leaves half as large and keeps the better "
        "measured mesh; where a wall is thinner than a leaf (a sphere minus a cube whose edges "
        "pass just inside it), the local refinement stops once two rounds no longer lower the "
        "measured deviation. Such meshes can stay over their tolerance, and report the "
        "deviation as measured (`tests/core/tessellation/test_octree_creases.py`).",
    ]
    return lines


def markdown(report):
    """docs/csg.md from the measured report."""
    lines = [
        "# Exact CSG: accuracy and speed against POV-Ray",
        "",
        "`core.Union`, `core.Intersection` and `core.Difference` combine closed solids by "
        "interval logic along each ray (see `core/csg/`). Measured by "
        f"`.venv/bpy-5.2.3/bin/python {report['command'].strip()}` on this machine; the scene: "
        + ", ".join(report["objects"])
        + " (a lens of two spheres, a block drilled by two "
        "cylinders, a torus cut by a box, a capsule minus a sphere), two point lights with "
        "shadows.",
        "",
        "## Accuracy against mpmath",
        "",
        "Each leaf's exact roots at 60 digits from the float64 inputs, then the interval logic "
        "with exact inside tests (`harness/mp_csg.py`), on random rays aimed at each "
        "object:",
        "",
        "| object | rays | hits | hit/miss disagreements | max distance error | "
        "max error bound | every bound covers its error |",
        "| --- | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for row in report.get("accuracy", []):
        lines.append(
            f"| {row['object']} | {row['rays']} | {row['hits']} | "
            f"{row['hit_disagreements']} | {row['max_distance']:.2e} | "
            f"{row['max_bound']:.2e} | {'yes' if row['covered'] else 'NO'} |"
        )
    lines += ["", "## Speed and coverage against POV-Ray 3.7", ""]
    pov = report["povray"]
    if pov is None:
        lines.append(
            f"POV-Ray was not installed: ours alone took {report['ours_seconds']:.2f} s "
            f"for the shaded {report['width']}×{report['height']} frame on one thread."
        )
    else:
        comparison = pov["comparison"]
        lines += [
            f"Shaded {report['width']}×{report['height']} frame (two lights, shadow rays), one "
            f"thread each, best of {len(pov['rounds'])}: ours {report['ours_seconds']:.2f} s "
            f"(plan included), POV-Ray `+WT1` {pov['seconds']:.2f} s (start-up and parsing "
            f"included): **{pov['ratio']:.2f}×** POV-Ray's time.",
            "",
            f"Object ids pixel by pixel (POV-Ray rendered again with flat colours): "
            f"{comparison['id_mismatch']} of {comparison['pixels']:,} pixels differ, "
            f"{comparison['id_mismatch_off_silhouette']} of them away from a silhouette; "
            f"coverage differs on {comparison['coverage_mismatch']} pixels (the floor plane "
            "covers the whole frame).",
            "",
            "![ours, POV-Ray, and the pixels whose object differs](benchmarks/csg_render.png)",
            "",
            "(The shaded images differ in brightness only: POV-Ray's lights are not given in "
            "watts.)",
        ]
    if report.get("meshes"):
        lines += [""] + mesh_markdown(
            report["meshes"], report.get("mesh_command", report["command"])
        )
    lines += [
        "",
        "## How",
        "",
        "A primitive's crossings are found by its own exact `intersect`, repeated from just "
        "past each hit (its t plus its own error bound along the ray), so they keep "
        "`intersect`'s accuracy; the inside state between crossings is read from `contains` at "
        "midpoints, so a tangent touch changes nothing. A node merges its operands' crossings in "
        "order of t; crossings within each other's error bounds are one event (coincident "
        "faces: no film over a hole as deep as its block, no wall between touching solids). "
        "Rays that miss an operand's widened box skip it.",
        "",
    ]
    return "\n".join(lines)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="320×180, one repeat")
    parser.add_argument("--width", type=int, default=960)
    parser.add_argument("--height", type=int, default=540)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--povray", default=shutil.which("povray"))
    parser.add_argument("--out", default=os.path.join(REPO, "docs", "benchmarks"))
    parser.add_argument(
        "--reference",
        type=int,
        default=200,
        help="random rays per object for the mpmath accuracy check",
    )
    parser.add_argument("--report", default=os.path.join(REPO, "docs", "csg.md"))
    parser.add_argument(
        "--mesh-only",
        action="store_true",
        help="measure the preview meshes only; keep the render and accuracy "
        "results of csg_render.json",
    )
    args = parser.parse_args(argv)
    if args.mesh_only:
        path = os.path.join(args.out, "csg_render.json")
        if not os.path.exists(path):
            parser.error(f"--mesh-only needs the results of a full run in {path}")
        with open(path) as handle:
            report = json.load(handle)
        report["meshes"] = mesh_rows()
        report["mesh_command"] = "scripts/bench_csg.py " + " ".join(a for a in argv if a != "--out")
        with open(path, "w") as handle:
            json.dump(report, handle, indent=1)
        with open(args.report, "w") as handle:
            handle.write(markdown(report))
        return 0
    if args.quick:
        args.width, args.height, args.repeat, args.reference = 320, 180, 1, 30
    scene, camera, lights, albedo = build(args.width, args.height)
    ours_seconds, shaded = time_ours(scene, camera, lights, albedo, ["shaded"], args.repeat)
    _, indexed = time_ours(scene, camera, lights, albedo, ["index"], 1)
    index_image = indexed.passes["index"]
    print(f"[bench_csg] ours shaded, 1 thread: {ours_seconds:.2f} s", flush=True)
    report = dict(
        command="scripts/bench_csg.py " + " ".join(a for a in argv if a != "--out"),
        width=args.width,
        height=args.height,
        ours_seconds=ours_seconds,
        objects=[name for name, *_ in SCENE],
        povray=None,
    )
    os.makedirs(args.out, exist_ok=True)
    if args.povray and os.path.exists(args.povray):
        folder = tempfile.mkdtemp(prefix="bench-csg-")
        pov_path = write_pov(os.path.join(folder, "scene.pov"), camera)
        times = []
        for _ in range(args.repeat):
            seconds, pov_shaded, _ = run_povray(args.povray, pov_path, args.width, args.height)
            times.append(seconds)
        _, pov_index, _ = run_povray(args.povray, pov_path, args.width, args.height, index=True)
        comparison = coverage(index_image, pov_shaded, pov_index)
        # Object ids as ``coverage`` reads them: where they differ (misses are id −1).
        pov_ids = np.where(
            pov_index[..., 3] > 127,
            np.rint(pov_index[..., 0].astype(float) / 255.0 * 16.0).astype(int) - 1,
            -1,
        )
        mismatch = pov_ids != index_image
        side_by_side(
            os.path.join(args.out, "csg_render.png"), shaded.passes["shaded"], pov_shaded, mismatch
        )
        report["povray"] = dict(
            seconds=min(times),
            rounds=times,
            comparison=comparison,
            ratio=ours_seconds / min(times),
            pov_file=pathlib.Path(pov_path).read_text(),
        )
        print(
            f"[bench_csg] povray +WT1: {min(times):.2f} s; ours / POV-Ray "
            f"{ours_seconds / min(times):.2f}; {comparison}",
            flush=True,
        )
    else:
        print(
            "[bench_csg] povray is not installed (apt-get install povray): only our render "
            "was timed",
            flush=True,
        )
    report["accuracy"] = accuracy(args.reference, np.random.default_rng(13))
    for row in report["accuracy"]:
        print(f"[bench_csg] {row}", flush=True)
    report["meshes"] = mesh_rows()
    with open(os.path.join(args.out, "csg_render.json"), "w") as handle:
        json.dump(report, handle, indent=1)
    with open(args.report, "w") as handle:
        handle.write(markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
