"""Formula surfaces report: accuracy against closed twins, speed against POV-Ray, tessellation.

    .venv/bpy-5.2.3/bin/python scripts/report_formulas.py [--quick] [--out docs]

Writes ``formulas.md``, ``formulas.json`` and pictures under ``formulas/`` into ``--out``
(default ``docs``). In one run, on one thread (BLAS pinned to one thread, as in
``harness/povray.py``, whose camera, POV-Ray runner and Targa reader it imports):

1. **Accuracy** of formula surfaces that have closed twins: a sphere, a torus, an ellipsoid and
   a hyperboloid of one sheet in a box, typed as ``ImplicitFormula`` (and the first three as
   ``ParametricFormula``), against 60-digit mpmath nearest hits of the twin primitive from the
   exact float64 rays (``harness/reference.py``; each formula is the same mathematical
   surface as its twin: coefficients are powers of two or the same named floats), and against
   the built-in ``core.Sphere``/``core.Torus``/``core.Quadric`` on the same rays: largest
   distance and normal-angle errors, hit/miss disagreements, and whether every hit's reported
   ``error`` bound covers its true distance error.
2. **Speed against POV-Ray 3.7's isosurface** on the same functions (a sphere, a torus, a gyroid
   and two presets), the same box (``contained_by { box }``, ``open`` since our box faces are
   not surface), the same camera rays (``harness.povray.pov_camera``) and resolution, one thread
   each (``+WT1``), at the same accuracy: POV-Ray's ``accuracy`` a stops its bisection when the
   t-interval along its unit-length ray is shorter than a; ours is given
   ``relative_tolerance = a / box diagonal``, whose leaves are at most a long along the ray
   (``ImplicitFormula``'s step 5). POV-Ray's ``max_gradient`` is 1.05 times the largest |∇F|
   found at the nodes of a 49³ grid over the box (exact gradients from the formula), so it
   finds the whole surface: the hit agreement checks it. Timed in interleaved rounds, best of
   ``--repeat``: ours from plan to finished image; POV-Ray's wall time (start-up and parse
   included) and its own ``Trace Time``.
3. **Lost pieces**: a high-frequency gyroid whose gradient exceeds POV-Ray's default
   ``max_gradient`` 1.1 almost everywhere, rendered by POV-Ray with the default, by POV-Ray
   with a sufficient ``max_gradient``, and by us; pixels POV-Ray's default misses while we hit
   are counted, and a sample of them is verified by mpmath (the formula evaluated at 50 digits
   changes sign across our hit, inside the box: a root is there).
4. **Pictures** of every preset (``core.formula.PRESETS``) rendered through the core (shaded,
   one light), and **tessellation** of every preset by ``core.tessellation.tessellate`` (the
   adaptive quadtree for parametric presets, the interval octree for implicit ones) at three
   tolerances relative to its size: faces, the measured largest deviation, seconds. Where
   ``tessellate`` refuses an ``ImplicitFormula`` (a tree without the octree), the implicit
   rows say "not measured: octree tessellation not merged".
5. **Payloads**: the hostile formulas of ``harness/formula_payloads.py`` (proved refused by
   ``tests/core/formula/test_security.py``), each parsed
   again here and counted as refused (that test proves nothing ran).

Without ``povray`` on the PATH (``apt-get install povray``) the POV-Ray parts are skipped with a
message. ``--quick`` shrinks every size (a smoke test of the whole report in seconds).
"""

import os

# One thread means one core: pin BLAS/OpenMP pools before NumPy is imported.
for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import pathlib  # noqa: E402
import platform  # noqa: E402
import re  # noqa: E402
import shutil  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import mpmath  # noqa: E402

import core  # noqa: E402
from core import ImplicitFormula, ParametricFormula, Quadric, Rays, Sphere, Torus  # noqa: E402
from core.formula import PRESETS, FormulaError, parse  # noqa: E402
from core.formula.presets import IMPLICIT, PARAMETRIC  # noqa: E402
from core.formula.syntax import (  # noqa: E402
    Binary,
    Call,
    Compare,
    Negate,
    Number,
    Parameter,
    Variable,
    postorder,
)
from core.render import Camera, Light, Render, make_plan, visualize, write_png  # noqa: E402
from core.render.compare import silhouette_mask  # noqa: E402
from harness import mp_formula, povray as pov  # noqa: E402  (pov: camera mapping, runner, Targa)
from harness.geometry import angles_degrees, look_at  # noqa: E402
from harness.reference import exact_nearest  # noqa: E402

#: POV-Ray 3.7's isosurface defaults (``IsoSurface::IsoSurface`` in isosurf.cpp).
POV_DEFAULT_ACCURACY = 0.001
POV_DEFAULT_MAX_GRADIENT = 1.1
#: The margin put on the largest sampled |∇F| to give POV-Ray a max_gradient that finds all.
POV_GRADIENT_MARGIN = 1.05
#: Grid nodes per axis where |∇F| is sampled for that max_gradient.
GRADIENT_SAMPLES = 49
#: World colour (linear RGB) of every render.
WORLD = (0.05, 0.05, 0.06)
ALBEDO = (0.8, 0.55, 0.3)

PI = np.pi


# ------------------------------------------------------------------------------ cameras
def frame_camera(lo, hi, width, height, view=(1.0, -1.9, 1.1), lens=50.0):
    """A perspective camera looking at the centre of the box [lo, hi] from the side ``view``,
    far enough that the box's bounding sphere fits the frame's short side."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    centre, radius = 0.5 * (lo + hi), 0.5 * np.linalg.norm(hi - lo)
    view = np.asarray(view, float) / np.linalg.norm(view)
    # Half of the short side's field of view (sensor 36 mm across the long side).
    half = np.arctan(0.5 * 36.0 * min(width, height) / max(width, height) / lens)
    eye = centre + view * radius / np.sin(half) * 1.02
    return Camera(
        matrix_world=look_at(eye, centre),
        lens=lens,
        resolution_x=width,
        resolution_y=height,
        clip_start=1e-3,
        clip_end=1e9,
    )


def key_light(camera, radius):
    """One point light above and to the right of the camera, casting no shadows."""
    world_from_camera = camera.world_from_camera()
    position = world_from_camera[:3, 3] + radius * (
        1.5 * world_from_camera[:3, 0] + 2.0 * world_from_camera[:3, 1]
    )
    distance = np.linalg.norm(position - np.asarray(camera.world_from_camera())[:3, 3]) + radius
    return Light(
        "POINT",
        4.0 * np.pi * distance**2 * 1.2,
        location=tuple(position),
        cast_shadow=False,
        name="key",
    )


def render_core(surface, camera, passes=("shaded", "index"), light=None):
    """Render one surface at the origin through ``core.render`` on one thread.

    Returns
    -------
    seconds : float
        Wall time from plan to finished image.
    passes : dict
        The requested passes, images (H, W[, 3]) row 0 at the top.
    """
    lo, hi = surface.bounds()
    if light is None:
        light = key_light(camera, 0.5 * float(np.linalg.norm(hi - lo)))
    scene = core.Scene([core.Instance(surface, np.eye(4), "formula")])
    began = time.perf_counter()
    plan = make_plan(scene, camera, list(passes), [light], WORLD, [ALBEDO])
    result = Render(plan, threads=1).run()
    return time.perf_counter() - began, result.passes


# ------------------------------------------------------------------------------ POV-Ray text
#: Our function names → POV-Ray 3.7's (``log`` is base 10 there, ``ln`` natural).
_POV_FUNCTIONS = {
    name: name
    for name in (
        "sin",
        "cos",
        "tan",
        "asin",
        "acos",
        "atan",
        "atan2",
        "sinh",
        "cosh",
        "tanh",
        "exp",
        "sqrt",
        "abs",
        "floor",
        "ceil",
        "pow",
        "min",
        "max",
    )
}
_POV_FUNCTIONS.update(log="ln", log10="log")

#: Our variables (x, y, z) in POV-Ray's left-handed Y-up frame: POV (X, Y, Z) = (x, z, y)
#: (``harness.povray.P``), so F(x, y, z) is written F(X, Z, Y).
_POV_VARIABLES = {"x": "x", "y": "z", "z": "y"}


def pov_function(formula):
    """POV-Ray 3.7 function text of a ``core.formula.Formula`` of x, y, z, in POV-Ray's frame.

    Numbers are written with ``repr`` (exact float64 round trip), parameters by value, ``^`` as
    ``pow``; the tree is walked children first (no recursion).

    Raises
    ------
    ValueError
        For a function without an equal in POV-Ray's function language (``mod``, which is
        fmod there, ``select``, ``sign``, ...) or a non-finite number.
    """
    text = {}
    for node in postorder(formula.tree):
        args = [text[id(child)] for child in node.children]
        if isinstance(node, Number):
            if not np.isfinite(node.value):
                raise ValueError(f"formula has a non-finite number {node.value!r}")
            out = f"({node.value!r})"
        elif isinstance(node, Variable):
            out = _POV_VARIABLES[node.name]
        elif isinstance(node, Parameter):
            out = f"({float(formula.parameters[node.name])!r})"
        elif isinstance(node, Negate):
            out = f"(-{args[0]})"
        elif isinstance(node, Binary):
            out = (
                f"pow({args[0]}, {args[1]})"
                if node.op == "^"
                else f"({args[0]} {node.op} {args[1]})"
            )
        elif isinstance(node, Call) and node.name in _POV_FUNCTIONS:
            out = f"{_POV_FUNCTIONS[node.name]}({', '.join(args)})"
        elif isinstance(node, Call) and node.name == "log2":
            out = f"(ln({args[0]}) / ln(2))"
        else:
            what = node.name if isinstance(node, Call) else type(node).__name__
            assert isinstance(node, (Call, Compare))
            raise ValueError(f"formula uses {what!r}, which has no POV-Ray equal here")
        text[id(node)] = out
    return text[id(formula.tree)]


def write_isosurface_pov(path, surface, camera, light, accuracy, max_gradient):
    """A POV-Ray 3.7 scene of one open isosurface: the same box, camera rays and light."""
    P = pov.P
    vector = pov.pov_vector
    location, direction, right, up = pov.pov_camera(camera)
    lo, hi = P @ surface.lo, P @ surface.hi
    lines = [
        "// Written by scripts/report_formulas.py (Y and Z swapped: POV-Ray is left-handed).",
        "#version 3.7;",
        "global_settings { assumed_gamma 1.0 max_trace_level 1 }",
        f"camera {{ perspective location {vector(location)} direction {vector(direction)} "
        f"right {vector(right)} up {vector(up)} }}",
        "background { rgbt <0, 0, 0, 1> }",
        f"light_source {{ {vector(P @ np.asarray(light.location))} rgb 1 shadowless }}",
        f"isosurface {{ function {{ {pov_function(surface.formula)} }}",
        f"  contained_by {{ box {{ {vector(np.minimum(lo, hi))}, "
        f"{vector(np.maximum(lo, hi))} }} }}",
        f"  open accuracy {accuracy!r} max_gradient {max_gradient!r}",
        f"  pigment {{ rgb {vector(ALBEDO)} }} finish {{ ambient 0.05 diffuse 0.8 }}",
        "}",
    ]
    with open(path, "w") as handle:
        handle.write("\n".join(lines) + "\n")
    return path


def povray_times(log):
    """POV-Ray's own timers from its log: {'Parse': s, 'Trace': s, ...} (seconds)."""
    return {
        k: float(v)
        for k, v in re.findall(
            r"^\s*(Parse|Bounding|Photon|Radiosity|Trace|Elapsed) Time:?\s+.*?(\d+\.\d+) seconds",
            log,
            re.MULTILINE,
        )
    }


def povray_gradient_warning(log):
    """POV-Ray's max_gradient warning: (largest gradient it met, "holes" or "slow"), or None.

    POV-Ray warns "may contain holes" when it met a difference quotient along a ray above the
    max_gradient it was given, and "faster rendering" when the largest it met was well below.
    """
    found = re.search(r"maximum gradient found was (\d+(?:\.\d+)?)", log)
    if not found:
        return None
    return float(found.group(1)), ("holes" if "contain holes" in log else "slow")


def largest_gradient(surface, samples=GRADIENT_SAMPLES):
    """Largest |∇F| at the nodes of a samples³ grid over the surface's box (NaN skipped)."""
    axes = [np.linspace(surface.lo[i], surface.hi[i], samples) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    with np.errstate(all="ignore"):
        length = np.linalg.norm(surface.gradient(grid), axis=1)
    return float(np.nanmax(length))


def coverage_counts(ours_hit, pov_hit, edges=None):
    """Pixel counts of two coverage masks.

    Parameters
    ----------
    ours_hit, pov_hit : (H, W) bool
    edges : (H, W) bool, optional
        Silhouette pixels (of our render), where one ray per pixel may fall either way.

    Returns
    -------
    dict
        ``pixels``, ``both``, ``ours_only``, ``pov_only``, ``neither``, ``agreement``
        (fraction of pixels with the same answer) and, with ``edges``,
        ``mismatch_off_silhouette``.
    """
    ours_hit, pov_hit = np.asarray(ours_hit, bool), np.asarray(pov_hit, bool)
    if ours_hit.shape != pov_hit.shape:
        raise ValueError(
            f"ours_hit and pov_hit must have the same shape, got {ours_hit.shape} "
            f"and {pov_hit.shape}"
        )
    counts = dict(
        pixels=int(ours_hit.size),
        both=int((ours_hit & pov_hit).sum()),
        ours_only=int((ours_hit & ~pov_hit).sum()),
        pov_only=int((pov_hit & ~ours_hit).sum()),
        neither=int((~ours_hit & ~pov_hit).sum()),
    )
    counts["agreement"] = (counts["both"] + counts["neither"]) / max(1, counts["pixels"])
    if edges is not None:
        counts["mismatch_off_silhouette"] = int(((ours_hit != pov_hit) & ~edges).sum())
    return counts


#: Colours of the coverage pictures (display RGB).
BOTH_GREY = (0.6, 0.6, 0.6)
OURS_ONLY = (0.2, 0.55, 1.0)
POV_ONLY = (1.0, 0.25, 0.2)


def coverage_picture(panels, gap=4):
    """Side-by-side display RGBA of coverage masks: [(hit (H, W) bool, reference or None)].

    Grey where a panel hits and its reference does too (or has none), blue where only the
    reference hits (the panel lost it), red where only the panel hits; black elsewhere.
    """
    height, width = panels[0][0].shape
    out = np.ones((height, len(panels) * width + gap * (len(panels) - 1), 4))
    out[..., :3] = 1.0
    for k, (hit, reference) in enumerate(panels):
        rgb = np.zeros((height, width, 3))
        reference = hit if reference is None else reference
        rgb[hit & reference] = BOTH_GREY
        rgb[~hit & reference] = OURS_ONLY
        rgb[hit & ~reference] = POV_ONLY
        out[:, k * (width + gap) : k * (width + gap) + width, :3] = rgb
    return out


def _povray_round(povray, pov_path, width, height):
    seconds, image, log = pov.run_povray(povray, pov_path, width, height)
    return seconds, image[..., 3] > 127, log


def speed_case(
    name, surface, width, height, repeat, povray, folder, accuracy=POV_DEFAULT_ACCURACY, samples=10
):
    """One function: ours and POV-Ray at the same accuracy, interleaved rounds, best of each."""
    diagonal = float(np.linalg.norm(surface.hi - surface.lo))
    ours_surface = ImplicitFormula(
        surface.formula, (surface.lo, surface.hi), relative_tolerance=accuracy / diagonal
    )
    camera = frame_camera(surface.lo, surface.hi, width, height)
    light = key_light(camera, 0.5 * diagonal)
    gradient = largest_gradient(surface)
    max_gradient = float(f"{POV_GRADIENT_MARGIN * gradient:.4g}")
    slug = re.sub(r"[^a-z0-9]+", "_", name.lower())
    pov_path = write_isosurface_pov(
        os.path.join(folder, f"{slug}.pov"), ours_surface, camera, light, accuracy, max_gradient
    )
    ours_times, default_times, pov_walls, pov_traces = [], [], [], []
    passes, default_passes, pov_hit, log = None, None, None, ""
    for _ in range(repeat):
        seconds, passes = render_core(ours_surface, camera, light=light)
        ours_times.append(seconds)
        # Ours at its default accuracy (relative_tolerance 1e-12), in the same rounds.
        seconds, default_passes = render_core(surface, camera, light=light)
        default_times.append(seconds)
        wall, pov_hit, log = _povray_round(povray, pov_path, width, height)
        pov_walls.append(wall)
        pov_traces.append(povray_times(log).get("Trace", float("nan")))
    ours_hit = passes["index"] >= 0
    default_hit = default_passes["index"] >= 0
    counts = coverage_counts(ours_hit, pov_hit, silhouette_mask(passes["index"]))
    default_counts = coverage_counts(default_hit, pov_hit, silhouette_mask(default_passes["index"]))
    # Pixels only we hit (silhouettes): a sample is checked by mpmath for a root at our hit,
    # with the root isolation's status of each, and traced again at the default accuracy.
    statuses = {}
    checked, verified = verify_pixels(
        ours_surface, camera, ours_hit & ~pov_hit, samples, statuses=statuses
    )
    default_checked, default_verified = verify_pixels(surface, camera, ours_hit & ~pov_hit, samples)
    row = dict(
        case=name,
        formula=surface.expression,
        box=[surface.lo.tolist(), surface.hi.tolist()],
        size=[width, height],
        accuracy=accuracy,
        relative_tolerance=accuracy / diagonal,
        largest_sampled_gradient=gradient,
        max_gradient=max_gradient,
        ours_seconds=min(ours_times),
        ours_rounds=ours_times,
        povray_wall=min(pov_walls),
        povray_rounds=pov_walls,
        povray_trace=min(pov_traces),
        povray_trace_rounds=pov_traces,
        povray_warning_gradient=povray_gradient_warning(log),
        coverage=counts,
        ours_only_checked=checked,
        ours_only_verified=verified,
        ours_only_statuses=statuses,
        ours_only_sampled=sum(statuses.values()),
        ours_only_default_hits=default_checked,
        ours_only_default_verified=default_verified,
        ours_default_seconds=min(default_times),
        ours_default_rounds=default_times,
        default_coverage=default_counts,
    )
    row["ratio_default_trace"] = row["ours_default_seconds"] / row["povray_trace"]
    row["ratio_wall"] = row["ours_seconds"] / row["povray_wall"]
    row["ratio_trace"] = row["ours_seconds"] / row["povray_trace"]
    return row, passes


def verify_root(surface, origin, direction, t, relative=1e-7, digits=50):
    """mpmath check that F changes sign across o + t·d inside the box: a root lies there.

    F (the formula tree, ``harness/mp_formula.py``) is evaluated at ``digits``
    digits at t ∓ δ, δ = ``relative`` times the box diagonal over |d|, from the exact float64
    ray; both points must lie in the box. Returns True where the signs are opposite.
    """
    diagonal = float(np.linalg.norm(surface.hi - surface.lo))
    with mpmath.workdps(digits):
        o = [mpmath.mpf(float(v)) for v in origin]
        d = [mpmath.mpf(float(v)) for v in direction]
        delta = mpmath.mpf(relative * diagonal) / mpmath.sqrt(sum(v * v for v in d))
        signs = []
        for tt in (mpmath.mpf(float(t)) - delta, mpmath.mpf(float(t)) + delta):
            point = [o[i] + tt * d[i] for i in range(3)]
            if any(point[i] < surface.lo[i] or point[i] > surface.hi[i] for i in range(3)):
                return False
            value = mp_formula.evaluate(surface.formula.tree, point, surface.formula.parameters)
            signs.append(mpmath.sign(value))
    return bool(signs[0] * signs[1] < 0)


def verify_pixels(surface, camera, mask, samples, seed=12, statuses=None):
    """Trace ``samples`` random pixels of ``mask`` again and check each hit by ``verify_root``.

    Parameters
    ----------
    statuses : dict, optional
        Filled with the count of each ``ImplicitFormulaStats.status`` name over the sample.

    Returns
    -------
    hit_again, verified : int
        How many of the sampled pixels' rays hit again, and at how many of those mpmath finds
        the sign change of a root.
    """
    from core.formula.implicit import STATUS_NAMES

    pixels = np.argwhere(mask)
    if not len(pixels) or samples <= 0:
        return 0, 0
    rng = np.random.default_rng(seed)
    pick = pixels[rng.choice(len(pixels), size=min(samples, len(pixels)), replace=False)]
    rays = camera.rays()
    flat = pick[:, 0] * camera.size[0] + pick[:, 1]
    sample_rays = Rays(rays.origins[flat], rays.directions[flat])
    hits, stats = surface.intersect_with_stats(sample_rays)
    if statuses is not None:
        for code in stats.status:
            statuses[STATUS_NAMES[code]] = statuses.get(STATUS_NAMES[code], 0) + 1
    verified = sum(
        verify_root(surface, sample_rays.origins[i], sample_rays.directions[i], hits.t[i])
        for i in range(len(flat))
        if hits.hit[i]
    )
    return int(hits.hit.sum()), int(verified)


def lost_pieces(width, height, povray, folder, samples, out_dir, k=12.0):
    """POV-Ray's default max_gradient against ours on a gyroid of frequency k."""
    surface = ImplicitFormula(
        "sin(k*x)*cos(k*y) + sin(k*y)*cos(k*z) + sin(k*z)*cos(k*x)",
        bounds=((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0)),
        parameters={"k": k},
    )
    camera = frame_camera(surface.lo, surface.hi, width, height)
    diagonal = float(np.linalg.norm(surface.hi - surface.lo))
    light = key_light(camera, 0.5 * diagonal)
    gradient = largest_gradient(surface)
    enough = float(f"{POV_GRADIENT_MARGIN * gradient:.4g}")
    ours_seconds, passes = render_core(surface, camera, light=light)
    ours_hit = passes["index"] >= 0
    runs = {}
    for label, max_gradient in (("default", POV_DEFAULT_MAX_GRADIENT), ("enough", enough)):
        path = write_isosurface_pov(
            os.path.join(folder, f"lost_{label}.pov"),
            surface,
            camera,
            light,
            POV_DEFAULT_ACCURACY,
            max_gradient,
        )
        wall, hit, log = _povray_round(povray, path, width, height)
        runs[label] = dict(
            max_gradient=max_gradient,
            seconds=wall,
            hit=hit,
            warning_gradient=povray_gradient_warning(log),
            coverage=coverage_counts(ours_hit, hit, silhouette_mask(passes["index"])),
        )
    # Pixels POV-Ray's default misses and we hit: verify a sample by mpmath.
    lost_mask = ours_hit & ~runs["default"]["hit"]
    hit_again, verified = verify_pixels(surface, camera, lost_mask, samples)
    picture = coverage_picture(
        [(runs["default"]["hit"], ours_hit), (runs["enough"]["hit"], ours_hit), (ours_hit, None)]
    )
    write_png(os.path.join(out_dir, "lost_pieces.png"), picture)
    write_png(os.path.join(out_dir, "lost_pieces_ours.png"), visualize("shaded", passes["shaded"]))
    return dict(
        formula=surface.expression,
        parameters=dict(surface.parameters),
        box=[surface.lo.tolist(), surface.hi.tolist()],
        size=[width, height],
        largest_sampled_gradient=gradient,
        ours_seconds=ours_seconds,
        ours_pixels=int(ours_hit.sum()),
        povray={
            label: {key: value for key, value in run.items() if key != "hit"}
            for label, run in runs.items()
        },
        lost_by_default=int(lost_mask.sum()),
        sampled=min(samples, int(lost_mask.sum())),
        sampled_hit_again=hit_again,
        verified=verified,
    )


# ------------------------------------------------------------------------------ accuracy
def twin_cases():
    """(name, formula surface, built-in twin, kind) for each closed twin.

    Each formula is the same mathematical surface as its twin: the sphere and torus take the
    twin's radii as parameters; the quadrics' coefficients 1/a² are powers of two, exact in
    both.
    """
    sphere, torus = Sphere(0.9), Torus(1.0, 0.25)
    ellipsoid = Quadric.from_kind("ELLIPSOID", (1.0, 0.5, 0.25), None)
    hyperboloid = Quadric.from_kind("HYPERBOLOID_ONE_SHEET", (0.5, 0.5, 1.0), (1.25, 1.25, 1.0))
    torus_text = "(x^2 + y^2 + z^2 + R^2 - r^2)^2 - 4*R^2*(x^2 + y^2)"
    return [
        (
            "sphere r=0.9",
            ImplicitFormula("x^2 + y^2 + z^2 - r^2", ((-1, -1, -1), (1, 1, 1)), {"r": 0.9}),
            sphere,
            IMPLICIT,
        ),
        (
            "sphere r=0.9",
            ParametricFormula(
                ("r*sin(v)*cos(u)", "r*sin(v)*sin(u)", "-r*cos(v)"),
                ((0.0, 2 * PI), (0.0, PI)),
                {"r": 0.9},
                periodic_u=True,
            ),
            sphere,
            PARAMETRIC,
        ),
        (
            "torus R=1, r=0.25",
            ImplicitFormula(
                torus_text, ((-1.3, -1.3, -0.3), (1.3, 1.3, 0.3)), {"R": 1.0, "r": 0.25}
            ),
            torus,
            IMPLICIT,
        ),
        (
            "torus R=1, r=0.25",
            ParametricFormula(
                ("(R + r*cos(v))*cos(u)", "(R + r*cos(v))*sin(u)", "r*sin(v)"),
                ((0.0, 2 * PI), (0.0, 2 * PI)),
                {"R": 1.0, "r": 0.25},
                periodic_u=True,
                periodic_v=True,
            ),
            torus,
            PARAMETRIC,
        ),
        (
            "ellipsoid (1, 0.5, 0.25)",
            ImplicitFormula(
                "x^2/a^2 + y^2/b^2 + z^2/c^2 - 1",
                ((-1.1, -0.6, -0.3), (1.1, 0.6, 0.3)),
                {"a": 1.0, "b": 0.5, "c": 0.25},
            ),
            ellipsoid,
            IMPLICIT,
        ),
        (
            "ellipsoid (1, 0.5, 0.25)",
            ParametricFormula(
                ("a*sin(v)*cos(u)", "b*sin(v)*sin(u)", "-c*cos(v)"),
                ((0.0, 2 * PI), (0.0, PI)),
                {"a": 1.0, "b": 0.5, "c": 0.25},
                periodic_u=True,
            ),
            ellipsoid,
            PARAMETRIC,
        ),
        (
            "hyperboloid (0.5, 0.5, 1) in a box",
            ImplicitFormula(
                "x^2/a^2 + y^2/b^2 - z^2/c^2 - 1",
                ((-1.25, -1.25, -1.0), (1.25, 1.25, 1.0)),
                {"a": 0.5, "b": 0.5, "c": 1.0},
            ),
            hyperboloid,
            IMPLICIT,
        ),
    ]


def twin_rays(surface, count, seed):
    """Rays from 3 box diagonals away aimed at uniform points of the box widened by 10 %."""
    lo, hi = (np.asarray(v, float) for v in surface.bounds())
    centre, half = 0.5 * (lo + hi), 0.55 * (hi - lo)
    rng = np.random.default_rng(seed)
    origins = rng.normal(size=(count, 3))
    origins *= 1.5 * np.linalg.norm(hi - lo) / np.linalg.norm(origins, axis=1)[:, None]
    origins += centre
    targets = centre + rng.uniform(-1.0, 1.0, size=(count, 3)) * half
    return Rays(origins, targets - origins)


def _errors(hits, rays, exact_t, exact_point, exact_normal, unsigned):
    exact_hit = np.isfinite(exact_t)
    both = hits.hit & exact_hit
    distance = np.linalg.norm(hits.point[both] - exact_point[both], axis=1)
    angle = angles_degrees(hits.normal[both], exact_normal[both], unsigned)
    outward = np.einsum("ij,ij->i", hits.normal[both], exact_normal[both]) > 0
    return dict(
        hits=int(both.sum()),
        disagree=int((hits.hit != exact_hit).sum()),
        max_distance=float(distance.max(initial=0.0)),
        median_distance=float(np.median(distance)) if distance.size else float("nan"),
        max_angle_deg=float(angle.max(initial=0.0)),
        median_angle_deg=float(np.median(angle)) if angle.size else float("nan"),
        bound_holds=bool((distance <= hits.error[both]).all()),
        bound_misses=int((distance > hits.error[both]).sum()),
        median_bound=float(np.median(hits.error[both])) if both.any() else float("nan"),
        outward=int(outward.sum()),
    )


def accuracy_rows(count, seed=3, cases=None):
    """Accuracy of each formula surface and its built-in twin against mpmath on ``count`` rays.

    The exact normal is the twin's gradient at the exact (mpmath, rounded once) hit point. The
    parametric formulas' normals follow ∂P/∂u × ∂P/∂v (maybe inward): their angle is
    taken up to sign, and ``outward`` counts the hits whose normal faces out.
    """
    rows = []
    for index, (name, surface, twin, kind) in enumerate(cases or twin_cases()):
        rays = twin_rays(surface, count, seed + index)
        exact_t, exact_point, _ = exact_nearest(twin, rays.origins, rays.directions)
        exact_normal = np.full_like(exact_point, np.nan)
        hit = np.isfinite(exact_t)
        gradient = twin.gradient(exact_point[hit])
        exact_normal[hit] = gradient / np.linalg.norm(gradient, axis=1)[:, None]
        began = time.perf_counter()
        hits = surface.intersect(rays)
        seconds = time.perf_counter() - began
        began = time.perf_counter()
        twin_hits = twin.intersect(rays)
        twin_seconds = time.perf_counter() - began
        both = hits.hit & twin_hits.hit
        row = dict(
            case=name,
            kind=kind,
            rays=count,
            text=(surface.expression if kind == IMPLICIT else list(surface.formulas)),
            twin=type(twin).__name__,
            seconds=seconds,
            twin_seconds=twin_seconds,
            formula=_errors(hits, rays, exact_t, exact_point, exact_normal, kind == PARAMETRIC),
            builtin=_errors(twin_hits, rays, exact_t, exact_point, exact_normal, False),
            against_builtin=dict(
                disagree=int((hits.hit != twin_hits.hit).sum()),
                max_distance=float(
                    np.linalg.norm(hits.point[both] - twin_hits.point[both], axis=1).max(
                        initial=0.0
                    )
                ),
            ),
        )
        rows.append(row)
    return rows


# ------------------------------------------------------------------------------ presets
#: Picture sizes tried for each preset, largest first: the largest whose predicted time (from
#: a pilot render) fits the per-picture budget is used.
PICTURE_SIZES = ((320, 240), (240, 180), (160, 120))
PILOT_SIZE = (8, 6)


def preset_picture(preset, out_dir, budget, sizes=PICTURE_SIZES):
    """A shaded core render of one preset, at the largest size that fits ``budget`` seconds.

    A pilot render of ``PILOT_SIZE`` pixels predicts the cost of each size (time per pixel);
    where none fits, the picture is drawn from the preset's tessellation instead (matplotlib),
    and the row says so with the measured time per ray.
    """
    surface = preset.surface()
    lo, hi = surface.bounds()
    small = PILOT_SIZE[0] * PILOT_SIZE[1]
    pilot_seconds, _ = render_core(surface, frame_camera(lo, hi, *PILOT_SIZE))
    overhead, per_pixel = 0.0, pilot_seconds / small
    larger = (4 * PILOT_SIZE[0], 4 * PILOT_SIZE[1])
    if per_pixel * larger[0] * larger[1] <= budget / 2:
        # A second pilot: cost = overhead + pixels × per-pixel cost, fitted through both
        # (the plan and the tiles' fixed costs dominate a 48-pixel render).
        seconds, _ = render_core(surface, frame_camera(lo, hi, *larger))
        per_pixel = max(seconds - pilot_seconds, 0.0) / (larger[0] * larger[1] - small)
        overhead = max(pilot_seconds - per_pixel * small, 0.0)
    path = os.path.join(out_dir, f"preset_{preset.name.lower()}.png")
    row = dict(
        name=preset.name,
        label=preset.label,
        kind=preset.kind,
        formulas=list(preset.formulas),
        region=[list(r) for r in preset.region],
        parameters=dict(preset.parameters),
        pilot_seconds_per_pixel=per_pixel,
        picture=os.path.relpath(path, out_dir),
    )
    for width, height in sizes:
        if overhead + per_pixel * width * height <= budget:
            seconds, passes = render_core(surface, frame_camera(lo, hi, width, height))
            write_png(path, visualize("shaded", passes["shaded"]))
            row.update(
                method="core render",
                size=[width, height],
                seconds=seconds,
                pixels_hit=int((passes["index"] >= 0).sum()),
            )
            return row
    if preset.kind == PARAMETRIC:
        row.update(
            method="tessellation (ray tracing over budget)",
            size=list(sizes[-1]),
            seconds=None,
            pixels_hit=None,
        )
        draw_mesh(surface, path, sizes[-1], float(np.linalg.norm(hi - lo)) * 3e-3)
        return row
    # An implicit preset has no tessellation to draw yet: the smallest size, over budget.
    seconds, passes = render_core(surface, frame_camera(lo, hi, *sizes[-1]))
    write_png(path, visualize("shaded", passes["shaded"]))
    row.update(
        method="core render (over budget)",
        size=list(sizes[-1]),
        seconds=seconds,
        pixels_hit=int((passes["index"] >= 0).sum()),
    )
    return row


def draw_mesh(surface, path, size, tolerance):
    """A picture of ``tessellate(surface, tolerance)`` through matplotlib (Lambert by normals)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from core.tessellation import tessellate

    mesh = tessellate(surface, tolerance)
    starts = mesh.loop_starts
    polygons = [
        mesh.vertices[mesh.corner_verts[s : s + n]]
        for s, n in zip(starts, mesh.face_sizes, strict=True)
    ]
    normals = np.add.reduceat(mesh.corner_normals, starts, axis=0)
    normals /= np.linalg.norm(normals, axis=1)[:, None] + 1e-300
    light = np.array([0.4, -0.6, 0.7]) / np.linalg.norm([0.4, -0.6, 0.7])
    shade = 0.15 + 0.85 * np.abs(normals @ light)
    colours = np.clip(shade[:, None] * np.array(ALBEDO)[None, :], 0, 1)
    figure = plt.figure(figsize=(size[0] / 100, size[1] / 100), dpi=100)
    axes = figure.add_subplot(projection="3d")
    axes.add_collection3d(Poly3DCollection(polygons, facecolors=colours, linewidths=0))
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    for setter, a, b in zip((axes.set_xlim, axes.set_ylim, axes.set_zlim), lo, hi, strict=True):
        setter(a, b)
    axes.set_box_aspect(hi - lo)
    from core.render.images import linear_to_srgb

    background = tuple(float(v) for v in linear_to_srgb(np.array(WORLD)))
    axes.set_axis_off()
    axes.set_facecolor(background)
    figure.subplots_adjust(0, 0, 1, 1)
    figure.savefig(path, facecolor=background)
    plt.close(figure)


#: Tessellation tolerances, as fractions of each preset's box diagonal, by kind: the parametric
#: tessellator's normal-angle criterion (``ADAPTIVE_ANGLE_TOLERANCE``) decides alone above
#: about 1e-3 (the same mesh at every tolerance); the octree takes 0.2-1.6 s per preset at
#: 3e-3 on this machine.
TESSELLATION_FRACTIONS = {IMPLICIT: (3e-2, 1e-2, 3e-3), PARAMETRIC: (1e-3, 3e-4, 1e-4)}


def tessellation_rows(fractions=TESSELLATION_FRACTIONS, names=None):
    """``core.tessellation.tessellate`` of every preset at each tolerance: faces, deviation, s.

    ``fractions`` maps a preset kind to its tolerances (fractions of the box diagonal), or is
    one sequence for both. An implicit preset that ``tessellate`` refuses (no octree
    tessellator for ``ImplicitFormula`` merged) gets rows with ``faces`` None and the reason. A
    mesh is ``within`` tolerance only if it has faces: every preset has a surface in its box,
    so an empty mesh lost it (``empty``), whatever deviation it reports.
    """
    from core.tessellation import tessellate

    if not isinstance(fractions, dict):
        fractions = {IMPLICIT: tuple(fractions), PARAMETRIC: tuple(fractions)}
    rows = []
    for name, preset in PRESETS.items():
        if names is not None and name not in names:
            continue
        surface = preset.surface()
        lo, hi = surface.bounds()
        size = float(np.linalg.norm(np.asarray(hi) - np.asarray(lo)))
        for fraction in fractions[preset.kind]:
            tolerance = fraction * size
            row = dict(
                name=name,
                label=preset.label,
                kind=preset.kind,
                fraction=fraction,
                tolerance=tolerance,
                size=size,
            )
            began = time.perf_counter()
            try:
                mesh = tessellate(surface, tolerance)
            except ValueError as error:
                row.update(
                    faces=None,
                    max_deviation=None,
                    seconds=None,
                    reason=(
                        "not measured: octree tessellation not merged"
                        if preset.kind == IMPLICIT
                        else "not measured"
                    ),
                    error=str(error)[:200],
                )
            else:
                extra = {
                    key: value
                    for key, value in mesh.segments.items()
                    if isinstance(value, (int, float, np.integer, np.floating))
                }
                row.update(
                    faces=mesh.face_count,
                    vertices=int(mesh.vertices.shape[0]),
                    max_deviation=float(mesh.max_deviation),
                    seconds=time.perf_counter() - began,
                    empty=mesh.face_count == 0,
                    within=bool(mesh.face_count > 0 and mesh.max_deviation <= tolerance),
                    segments={key: float(value) for key, value in extra.items()},
                )
            rows.append(row)
    return rows


def tessellation_chart(rows, path):
    """Faces and deviation/tolerance against tolerance (fraction of the diagonal), log-log."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (left, right) = plt.subplots(1, 2, figsize=(9.6, 3.8), dpi=100)
    colours = plt.get_cmap("tab20").colors
    highest = 1.0
    for index, name in enumerate(dict.fromkeys(row["name"] for row in rows)):
        mine = [row for row in rows if row["name"] == name and row["faces"]]
        if not mine:
            continue
        # Implicit presets solid (octree), parametric dashed (quadtree).
        style = dict(
            color=colours[index % len(colours)],
            marker="o",
            ls="-" if mine[0]["kind"] == IMPLICIT else "--",
            label=mine[0]["label"],
        )
        x = [row["fraction"] for row in mine]
        ratio = [row["max_deviation"] / row["tolerance"] for row in mine]
        highest = max(highest, max(ratio))
        left.loglog(x, [row["faces"] for row in mine], **style)
        right.semilogx(x, ratio, **style)
    left.set_xlabel("tolerance / box diagonal")
    left.set_ylabel("faces")
    left.invert_xaxis()
    right.axhline(1.0, color="k", lw=0.8, ls="--")
    right.set_xlabel("tolerance / box diagonal")
    right.set_ylabel("measured deviation / tolerance")
    right.set_ylim(0.0, 1.05 * highest + 0.05)
    right.invert_xaxis()
    left.legend(fontsize=7)
    for axes in (left, right):
        axes.grid(True, which="both", alpha=0.3)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


# ------------------------------------------------------------------------------ payloads
def payload_counts():
    """The hostile formulas of harness/formula_payloads.py: how many, how many refused."""
    from harness.formula_payloads import payloads

    listed = payloads(os.path.join(tempfile.gettempdir(), "report_formulas_sentinel"))
    refused = 0
    for _, text in listed:
        try:
            parse(text, variables=("x", "y", "z"))
        except FormulaError:
            refused += 1
    return dict(payloads=len(listed), refused=refused)


# ------------------------------------------------------------------------------ the report
SPEED_CASES = (
    ("sphere", "x^2 + y^2 + z^2 - 0.81", ((-1, -1, -1), (1, 1, 1)), None),
    (
        "torus",
        "(x^2 + y^2 + z^2 + 0.49 - 0.04)^2 - 1.96*(x^2 + y^2)",
        ((-0.9, -0.9, -0.2), (0.9, 0.9, 0.2)),
        None,
    ),
    (
        "gyroid k=6",
        "sin(6*x)*cos(6*y) + sin(6*y)*cos(6*z) + sin(6*z)*cos(6*x)",
        ((-1, -1, -1), (1, 1, 1)),
        None,
    ),
    ("preset tanglecube", None, None, "TANGLECUBE"),
    ("preset genus 2", None, None, "GENUS2"),
)


def speed_surfaces():
    """(name, ImplicitFormula) of :data:`SPEED_CASES`."""
    out = []
    for name, text, box, preset in SPEED_CASES:
        out.append((name, PRESETS[preset].surface() if preset else ImplicitFormula(text, box)))
    return out


def _warning(value):
    """A max_gradient warning for the tables: "3.92 (slow)", or – without one."""
    return "–" if value is None else f"{value[0]:.3g} ({value[1]})"


def _g(value, digits=3):
    if value is None:
        return "–"
    if isinstance(value, float) and not np.isfinite(value):
        return "–"
    return f"{value:.{digits}g}" if isinstance(value, float) else f"{value:,}"


def markdown(report):
    """The report as Markdown (docs/formulas.md)."""
    lines = [
        "# Formula surfaces: accuracy, speed against POV-Ray, tessellation",
        "",
        f"Generated by `{report['command']}` in one run on {report['machine']} "
        f"({report['cpus']} CPU cores shared with other work; 1-minute load "
        f"{report['load'][0]:.2f} at the start, {report['load'][1]:.2f} at the end), Python "
        f"{report['python']}, NumPy {report['numpy']}, {report['povray_version'] or 'no POV-Ray'}."
        f" Total {report['seconds']:.0f} s. Times are wall seconds on one thread; only ratios "
        "measured in this run are results.",
        "",
    ]
    # -- summary
    summary = report["summary"]
    lines += ["## Summary", ""]
    lines += [f"- {item}" for item in summary]
    lines.append("")
    # -- accuracy
    lines += [
        "## Accuracy against closed twins",
        "",
        f"Each formula is the same mathematical surface as a built-in primitive. Rays: "
        f"{report['accuracy'][0]['rays']:,} per case, from 1.5 box diagonals away aimed at "
        "uniform points of the box widened by 10 % (fixed seeds). Reference: 60-digit mpmath "
        "nearest hits of the twin from the exact float64 rays (`harness/reference.py`); the "
        "exact normal is the twin's gradient at that point. *distance*: |point − exact point|; "
        "*angle*: between the normal and the exact normal (up to sign for the parametric "
        "formulas, whose ∂P/∂u × ∂P/∂v may face inward: *outward* counts hits facing "
        "out); "
        "*disagree*: rays where one hits and the other misses; *bound holds*: every hit's "
        "`Hits.error` is at least its true distance error. *vs built-in*: hit/miss differences "
        "and largest point distance between the formula and the built-in on the same rays.",
        "",
        "| case | surface | hits | disagree (mpmath) | largest distance | median distance | "
        "largest angle (°) | bound holds | median bound | outward | vs built-in | seconds |",
        "|---|---|---:|---:|---:|---:|---:|---|---:|---:|---|---:|",
    ]
    for row in report["accuracy"]:
        for label, errors, seconds in (
            (
                f"{'ImplicitFormula' if row['kind'] == IMPLICIT else 'ParametricFormula'}",
                row["formula"],
                row["seconds"],
            ),
            (f"built-in {row['twin']}", row["builtin"], row["twin_seconds"]),
        ):
            against = (
                f"{row['against_builtin']['disagree']} differ, "
                f"{row['against_builtin']['max_distance']:.1e}"
                if label[0] != "b"
                else ""
            )
            holds = "yes" if errors["bound_holds"] else f"**no** ({errors['bound_misses']})"
            lines.append(
                f"| {row['case']} | {label} | {errors['hits']:,} | {errors['disagree']} | "
                f"{errors['max_distance']:.2e} | {errors['median_distance']:.1e} | "
                f"{errors['max_angle_deg']:.1e} | {holds}"
                f" | {errors['median_bound']:.1e} | {errors['outward']:,} | {against} | "
                f"{seconds:.3f} |"
            )
    lines.append("")
    # -- speed
    lines += ["## Speed against POV-Ray 3.7's isosurface", ""]
    if report["speed"] is None:
        lines += [f"Not measured: {report['skipped']}.", ""]
    else:
        lines += [
            "Same function (translated from our tree by `pov_function`, Y and Z swapped for "
            "POV-Ray's frame), same box (`contained_by { box } open`: our box faces are not "
            "surface), same camera rays (`harness/povray.py`'s `pov_camera`), same "
            "resolution, one point light without shadows, one thread each (`+WT1`, no "
            "antialiasing). **Same accuracy**: POV-Ray's `accuracy` a = "
            f"{report['speed'][0]['accuracy']} (its default) stops its bisection once the "
            "bracket along its unit ray is shorter than a; ours gets `relative_tolerance` = a / "
            "box diagonal, so its leaves are at most a long too (ours then polishes the root by "
            "Newton steps; POV-Ray returns the bracket's far end). POV-Ray's "
            f"`max_gradient` is {POV_GRADIENT_MARGIN} × the largest |∇F| at the nodes of a "
            f"{GRADIENT_SAMPLES}³ grid over the box, so that it finds the whole surface (the "
            "coverage columns check it; *POV-Ray warns* quotes its own max_gradient warning: "
            '"slow" when the largest difference quotient it met along its rays was well '
            'below the max_gradient given, "holes" when above; – when it gave none). '
            "*ours-only*: up to 10 random pixels that we hit and POV-Ray does not, traced "
            "again: the root isolation's status of each (`ImplicitFormulaStats.status`) and "
            "at how many mpmath finds F changing sign across our hit (as in the next "
            "section). Ours: plan and render of the shaded and index passes. "
            f"POV-Ray: wall time (start-up and parse included) and its own *Trace Time*. Best "
            f"of {report['repeat']} interleaved rounds each.",
            "",
            "| function | size | max_gradient | ours s | POV-Ray wall s | POV-Ray trace s | "
            "ours / POV wall | ours / POV trace | pixels hit (ours / POV) | differ (off "
            "silhouettes) | ours-only: sampled, status, roots proven | ours at 1e-12: s, "
            "/ POV trace, differ | POV-Ray warns |",
            "|---|---|---:|---:|---:|---:|---:|---:|---|---|---|---|---|",
        ]
        for row in report["speed"]:
            c, cd = row["coverage"], row["default_coverage"]
            status = ", ".join(f"{v} {k}" for k, v in sorted(row["ours_only_statuses"].items()))
            lines.append(
                f"| {row['case']} | {row['size'][0]}×{row['size'][1]} | {row['max_gradient']:.4g}"
                f" | {row['ours_seconds']:.2f} | {row['povray_wall']:.2f} | "
                f"{row['povray_trace']:.3f} | {row['ratio_wall']:.2f} | {row['ratio_trace']:.1f}"
                f" | {c['both'] + c['ours_only']:,} / {c['both'] + c['pov_only']:,} | "
                f"{c['ours_only'] + c['pov_only']} ({c['mismatch_off_silhouette']}) | "
                f"{row['ours_only_sampled']}: {status or '–'}; {row['ours_only_verified']} "
                f"proven | {row['ours_default_seconds']:.2f}, {row['ratio_default_trace']:.1f}, "
                f"{cd['ours_only'] + cd['pov_only']} ({cd['mismatch_off_silhouette']}) | "
                f"{_warning(row['povray_warning_gradient'])} |"
            )
        lines.append("")
        unresolved = sum(row["ours_only_statuses"].get("unresolved", 0) for row in report["speed"])
        sampled = sum(row["ours_only_sampled"] for row in report["speed"])
        proven = sum(row["ours_only_verified"] for row in report["speed"])
        again = sum(row["ours_only_default_hits"] for row in report["speed"])
        if sampled == 0:
            lines.append(
                "**No pixel only we hit.** At the matched accuracy every pixel ours hits, "
                "POV-Ray hits too. (An earlier run found 32–62 silhouette pixels per function "
                "that only we hit, all *unresolved* leaves without a root: interval Newton had "
                "cut a wide segment to a narrow sliver that was taken as a leaf without its own "
                "enclosure; fixed in `core/formula/implicit.py` with a regression test.) The "
                "*ours at 1e-12* column is our default accuracy in the same rounds, with its "
                "own coverage difference against POV-Ray."
            )
        else:
            lines.append(
                f"**The pixels only we hit.** Of {sampled} sampled silhouette pixels that ours "
                f"hits at the matched accuracy and POV-Ray misses, {unresolved} are "
                f"*unresolved* leaves of the root isolation and mpmath proves a root at "
                f"{proven}; traced again at our default accuracy (`relative_tolerance` 1e-12), "
                f"{again} of them hit. The *ours at 1e-12* column is our default accuracy in "
                "the same rounds, with its own coverage difference against POV-Ray."
            )
        lines.append("")
        lines.append(
            "Formulas: "
            + "; ".join(f"{row['case']}: `{row['formula']}`" for row in report["speed"])
            + "."
        )
        lines.append("")
    # -- lost pieces
    lines += ["## Where POV-Ray's default max_gradient loses pieces", ""]
    lost = report["lost_pieces"]
    if lost is None:
        lines += [f"Not measured: {report['skipped']}.", ""]
    else:
        default, enough = lost["povray"]["default"], lost["povray"]["enough"]
        lines += [
            f"`{lost['formula']}` with k = {lost['parameters']['k']:g} in the box "
            f"[−1, 1]³ at {lost['size'][0]}×{lost['size'][1]}: its gradient reaches "
            f"{lost['largest_sampled_gradient']:.3g} (sampled), far above POV-Ray's default "
            f"`max_gradient` {POV_DEFAULT_MAX_GRADIENT}.",
            "",
            "![coverage: POV-Ray default | POV-Ray with enough max_gradient | ours]"
            "(formulas/lost_pieces.png)",
            "",
            "Left: POV-Ray with its default `max_gradient` 1.1; middle: POV-Ray with "
            f"`max_gradient` {enough['max_gradient']:.4g}; right: ours. Grey: hit by that "
            "render and by ours; blue: hit by ours, missed by that render; red: hit by that "
            "render only. Our shaded render of the same frame:",
            "",
            "![ours, shaded](formulas/lost_pieces_ours.png)",
            "",
            "| renderer | max_gradient | pixels hit | ours hit, it missed | it hit, ours missed "
            "| differ off silhouettes | POV-Ray warns | seconds |",
            "|---|---:|---:|---:|---:|---:|---|---:|",
        ]
        for label, run in (("POV-Ray, default", default), ("POV-Ray, enough", enough)):
            c = run["coverage"]
            lines.append(
                f"| {label} | {run['max_gradient']:.4g} | {c['both'] + c['pov_only']:,}"
                f" | {c['ours_only']:,} | {c['pov_only']:,} | "
                f"{c['mismatch_off_silhouette']:,} | "
                f"{_warning(run['warning_gradient'])} | "
                f"{run['seconds']:.2f} |"
            )
        lines.append(
            f"| ours | – | {lost['ours_pixels']:,} | – | – | – | – | {lost['ours_seconds']:.2f} |"
        )
        lines += [
            "",
            f"Verification: of the {lost['lost_by_default']:,} pixels POV-Ray's default misses "
            f"and we hit, {lost['sampled']} chosen at random were traced again "
            f"({lost['sampled_hit_again']} hit) and at {lost['verified']} of them the formula, "
            "evaluated by mpmath at 50 digits from the exact float64 ray "
            "(`harness/mp_formula.py`), has opposite signs at t ∓ 1e-7 box "
            "diagonals, both points inside the box: a root of F lies there, and POV-Ray's "
            "default lost it.",
            "",
        ]
    # -- presets
    lines += [
        "## Presets",
        "",
        "Every preset of `core.formula.PRESETS`, rendered through `core.render` (shaded "
        "pass, one light without shadows, one thread) at the largest size whose cost, "
        "predicted by pilot renders of 8×6 and 32×24 pixels, fits the per-picture budget "
        f"({report['picture_budget']:g} s); a preset over budget at every size is drawn "
        "from its tessellation by matplotlib instead, and says so.",
        "",
    ]
    cells = []
    for row in report["presets"]:
        cells.append(f"![{row['label']}](formulas/{row['picture']})<br>{row['label']}")
    for start in range(0, len(cells), 4):
        chunk = cells[start : start + 4]
        if start == 0:
            lines.append("| " + " | ".join([""] * len(chunk)) + " |")
            lines.append("|" + "---|" * len(chunk))
        lines.append("| " + " | ".join(chunk) + " |")
    lines += [
        "",
        "| preset | kind | picture | size | render s | predicted s per pixel | pixels hit |",
        "|---|---|---|---|---:|---:|---:|",
    ]
    for row in report["presets"]:
        lines.append(
            f"| {row['label']} | {row['kind'].lower()} | {row['method']} | "
            f"{row['size'][0]}×{row['size'][1]} | {_g(row['seconds'])} | "
            f"{row['pilot_seconds_per_pixel']:.2e} | {_g(row['pixels_hit'])} |"
        )
    lines.append("")
    # -- tessellation
    lines += [
        "## Tessellation",
        "",
        "`core.tessellation.tessellate(preset.surface(), tolerance)` at tolerances of "
        + "; ".join(
            f"{', '.join(f'{f:g}' for f in fractions)} ({kind.lower()})"
            for kind, fractions in report["tessellation_fractions"].items()
        )
        + " times each preset's box diagonal (the parametric tessellator's normal-angle "
        "criterion alone decides above about 1e-3). Parametric presets go through the "
        "adaptive quadtree "
        "(`core/tessellation/adaptive.py`), implicit ones through the interval octree "
        "(`core/tessellation/octree.py`). *deviation*: the largest mesh-to-surface "
        "distance the tessellator itself measured (parametric: edge midpoints, face "
        "centroids and quad diagonal midpoints projected on the exact surface; octree: "
        "its certified foot-point bounds, see `core/tessellation/octree.py`). *hidden*: "
        "octree leaves whose enclosure holds 0 but whose lattice corners show no sign "
        "change (where a thin piece may be lost). A mesh is *within* tolerance only "
        "if it has faces: every preset has a surface in its box.",
        "",
        "![faces and deviation versus tolerance](formulas/tessellation.png)",
        "",
        "| preset | kind | tolerance | faces | deviation | deviation / tolerance | "
        "within | hidden | seconds |",
        "|---|---|---:|---:|---:|---:|---|---:|---:|",
    ]
    for row in report["tessellation"]:
        if row["faces"] is None:
            lines.append(
                f"| {row['label']} | {row['kind'].lower()} | {row['tolerance']:.2e} | "
                f"{row['reason']} | – | – | – | – | – |"
            )
        else:
            hidden = row["segments"].get("hidden")
            within = (
                "yes" if row["within"] else ("**no: empty mesh**" if row["empty"] else "**no**")
            )
            lines.append(
                f"| {row['label']} | {row['kind'].lower()} | {row['tolerance']:.2e} | "
                f"{row['faces']:,} | {row['max_deviation']:.2e} | "
                f"{row['max_deviation'] / row['tolerance']:.2f} | {within} | "
                f"{'–' if hidden is None else f'{hidden:,.0f}'} | "
                f"{row['seconds']:.2f} |"
            )
    lines.append("")
    # -- payloads
    p = report["payloads"]
    lines += [
        "## Hostile formulas",
        "",
        f"{p['payloads']} hostile formulas are listed in "
        "`harness/formula_payloads.py` (escapes through dunder attributes, "
        "`__import__`, lambda, comprehensions, f-strings, walrus, subscripts, keyword "
        "arguments, `open`/`eval`/`exec`, bytes, full-width and Cyrillic look-alikes, "
        "10,000 nested parentheses, a 1 MB formula, deep unary chains, ...); parsed again "
        f"by this report, {p['refused']} of {p['payloads']} are refused with a "
        "`FormulaError`. The test proves that nothing ran for each (no sentinel file, "
        "no new module, tripwires on eval/exec/compile/open/__import__ never called).",
        "",
    ]
    return "\n".join(lines)


def summarise(report):
    """The few numbers a closing note quotes."""
    items = []
    accuracy = report["accuracy"]
    formulas = [row["formula"] for row in accuracy]
    items.append(
        "Accuracy (formula surfaces against mpmath, "
        f"{sum(e['hits'] for e in formulas):,} hits over {len(accuracy)} twin cases): largest "
        f"distance error {max(e['max_distance'] for e in formulas):.1e}, largest normal error "
        f"{max(e['max_angle_deg'] for e in formulas):.1e}°; error bounds cover the true error "
        f"on {'every' if all(e['bound_holds'] for e in formulas) else 'NOT every'} hit; "
        f"{sum(e['disagree'] for e in formulas)} hit/miss disagreements with mpmath."
    )
    if report["speed"]:
        walls = [row["ratio_wall"] for row in report["speed"]]
        traces = [row["ratio_trace"] for row in report["speed"]]
        items.append(
            f"Speed against POV-Ray 3.7's isosurface at the same accuracy, one thread: ours / "
            f"POV-Ray = {min(walls):.2f}–{max(walls):.2f}× by wall time (POV-Ray's start-up "
            f"included) and {min(traces):.1f}–{max(traces):.1f}× against its trace time alone "
            f"(above 1 is slower), over {len(walls)} functions; at our default accuracy "
            f"(1e-12) {min(r['ratio_default_trace'] for r in report['speed']):.1f}–"
            f"{max(r['ratio_default_trace'] for r in report['speed']):.1f}× its trace time. Hit "
            f"agreement {min(row['coverage']['agreement'] for row in report['speed']) * 100:.2f}"
            " % of pixels or better at the matched accuracy (see the section), "
            f"{min(r['default_coverage']['agreement'] for r in report['speed']) * 100:.2f} % "
            "at our default accuracy."
        )
    lost = report["lost_pieces"]
    if lost:
        items.append(
            f"POV-Ray's default max_gradient misses {lost['lost_by_default']:,} pixels of a "
            f"gyroid (k = {lost['parameters']['k']:g}) that ours hits; {lost['verified']} of "
            f"{lost['sampled']} sampled are proven roots by mpmath."
        )
    tess = [row for row in report["tessellation"] if row["faces"] is not None]
    missing = sorted({row["label"] for row in report["tessellation"] if row["faces"] is None})
    empty = sorted({row["label"] for row in tess if row["empty"]})
    if tess:
        items.append(
            f"Tessellation: {len({row['name'] for row in tess})} presets at "
            f"{max(len(f) for f in report['tessellation_fractions'].values())} tolerances each, "
            f"measured deviation within the tolerance in {sum(row['within'] for row in tess)} "
            f"of {len(tess)} meshes"
            + (f"; empty meshes (surface lost): {', '.join(empty)}" if empty else "")
            + (f"; not measured: {', '.join(missing)}" if missing else "")
            + "."
        )
    p = report["payloads"]
    items.append(f"Payloads: {p['refused']} of {p['payloads']} hostile formulas refused.")
    return items


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="tiny sizes: a smoke test")
    parser.add_argument("--out", default=str(ROOT / "docs"))
    parser.add_argument("--rays", type=int, default=1200, help="rays per accuracy case")
    parser.add_argument("--speed-size", type=int, nargs=2, default=(320, 240))
    parser.add_argument("--lost-size", type=int, nargs=2, default=(320, 240))
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--picture-budget",
        type=float,
        default=15.0,
        help="seconds allowed for each preset picture (predicted by a pilot)",
    )
    parser.add_argument("--samples", type=int, default=40, help="lost pixels verified by mpmath")
    parser.add_argument("--povray", default=shutil.which("povray"))
    parser.add_argument(
        "--from-json",
        action="store_true",
        help="rewrite formulas.md, the summary and the tessellation chart "
        "from --out's formulas.json without measuring anything",
    )
    parser.add_argument(
        "--parts", nargs="*", default=["accuracy", "speed", "lost", "presets", "tessellation"]
    )
    args = parser.parse_args(argv)
    if args.from_json:
        out = pathlib.Path(args.out)
        with open(out / "formulas.json") as handle:
            report = json.load(handle)
        report["summary"] = summarise(report)
        if report["tessellation"]:
            tessellation_chart(report["tessellation"], str(out / "formulas" / "tessellation.png"))
        with open(out / "formulas.json", "w") as handle:
            json.dump(report, handle, indent=1)
            handle.write("\n")
        with open(out / "formulas.md", "w") as handle:
            handle.write(markdown(report) + "\n")
        print("\n".join(report["summary"]))
        return 0
    sizes = PICTURE_SIZES
    fractions = TESSELLATION_FRACTIONS
    if args.quick:
        args.rays, args.repeat, args.samples = 60, 1, 5
        args.speed_size, args.lost_size = (48, 36), (64, 48)
        args.picture_budget, sizes = 2.0, ((32, 24),)
        fractions = {IMPLICIT: (3e-2,), PARAMETRIC: (3e-2,)}
    began, load_start = time.perf_counter(), os.getloadavg()[0]
    out = pathlib.Path(args.out)
    pictures = out / "formulas"
    pictures.mkdir(parents=True, exist_ok=True)
    povray = args.povray if args.povray and os.path.exists(args.povray) else None
    if povray is None:
        print(
            "[formulas] povray is not installed (apt-get install povray): the POV-Ray parts "
            "are skipped",
            flush=True,
        )
    # The command as run, the output folder aside.
    shown, skip = [], False
    for word in argv if argv is not None else sys.argv[1:]:
        if skip:
            skip = False
        elif word == "--out":
            skip = True
        elif not word.startswith("--out="):
            shown.append(word)
    report = dict(
        command=" ".join([".venv/bpy-5.2.3/bin/python scripts/report_formulas.py", *shown]),
        machine=platform.machine(),
        cpus=os.cpu_count(),
        python=platform.python_version(),
        numpy=np.__version__,
        repeat=args.repeat,
        picture_budget=args.picture_budget,
        tessellation_fractions={kind: list(f) for kind, f in fractions.items()},
        povray_version=None,
        speed=None,
        lost_pieces=None,
        accuracy=[],
        presets=[],
        tessellation=[],
    )
    report["skipped"] = (
        "POV-Ray is not installed (`apt-get install povray`)"
        if povray is None
        else "not requested in this run (`--parts`)"
    )
    if povray:
        import subprocess

        version = subprocess.run([povray, "--version"], capture_output=True, text=True)
        report["povray_version"] = next(
            (
                line.strip()
                for line in (version.stderr + version.stdout).splitlines()
                if "POV-Ray" in line
            ),
            "POV-Ray",
        )
    if "accuracy" in args.parts:
        report["accuracy"] = accuracy_rows(args.rays)
        print(f"[formulas] accuracy: {len(report['accuracy'])} cases", flush=True)
    folder = tempfile.mkdtemp(prefix="report-formulas-")
    if povray and "speed" in args.parts:
        report["speed"] = []
        for name, surface in speed_surfaces():
            row, passes = speed_case(name, surface, *args.speed_size, args.repeat, povray, folder)
            report["speed"].append(row)
            print(
                f"[formulas] speed {name}: ours {row['ours_seconds']:.2f} s, POV-Ray "
                f"{row['povray_wall']:.2f} s wall / {row['povray_trace']:.3f} s trace, "
                f"coverage {row['coverage']}",
                flush=True,
            )
    if povray and "lost" in args.parts:
        report["lost_pieces"] = lost_pieces(
            *args.lost_size, povray, folder, args.samples, str(pictures)
        )
        print(
            f"[formulas] lost pieces: {report['lost_pieces']['lost_by_default']} pixels, "
            f"{report['lost_pieces']['verified']}/{report['lost_pieces']['sampled']} verified",
            flush=True,
        )
    if "presets" in args.parts:
        for preset in PRESETS.values():
            row = preset_picture(preset, str(pictures), args.picture_budget, sizes)
            report["presets"].append(row)
            print(
                f"[formulas] picture {preset.name}: {row['method']} {row['size']} "
                f"{_g(row['seconds'])} s",
                flush=True,
            )
    if "tessellation" in args.parts:
        report["tessellation"] = tessellation_rows(fractions)
        tessellation_chart(report["tessellation"], str(pictures / "tessellation.png"))
        print(f"[formulas] tessellation: {len(report['tessellation'])} rows", flush=True)
    report["payloads"] = payload_counts()
    report["seconds"] = time.perf_counter() - began
    report["load"] = [load_start, os.getloadavg()[0]]
    report["summary"] = summarise(report) if report["accuracy"] else []
    text = markdown(report) if report["accuracy"] else ""
    with open(out / "formulas.json", "w") as handle:
        json.dump(report, handle, indent=1)
        handle.write("\n")
    if text:
        with open(out / "formulas.md", "w") as handle:
            handle.write(text + "\n")
    print("\n".join(report["summary"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
