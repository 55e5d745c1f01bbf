"""Render plans: trace only what the scene and the requested passes call for.

:func:`make_plan` looks at the scene, the camera, the lights and the requested passes *before*
any ray is traced and decides:

- **camera rays** one per pixel, only if any pass is requested;
- **culling**: instances whose world bounds lie outside the camera's view volume are dropped
  for the camera rays (they still cast shadows). The frame is cut into tiles of whole rows, and
  each tile's columns into groups of pixels that lie inside the projected boxes of the same
  instances (the projection of a box is inside its projected corners' extent; a pixel of margin
  covers rounding); each group's camera rays are traced through the bounding volume hierarchy
  of just those instances (``core.Scene``: front to back, a ray tests an instance only if it
  crosses its box before its nearest hit so far), and pixels that no box reaches are not traced;
- **geometry** only the hit fields the passes need (``normal`` for the normal pass, ``uv`` for
  the uv pass, point + normal + error for ``shaded``), and then only for the nearest hit of each
  ray; ``depth`` and ``index`` alone find the nearest ray parameter without computing any
  geometry (the scene races the implicit family by t alone, the cheap half of PBRT's split);
- **deformation inversion** (the curved-ray march of ``core.DeformedSurface``, the expensive
  kind of test) only for the instances that are deformed; rigid ones (plain affine
  ``Instance`` placements) map each ray once and keep it straight;
- **shadow rays** only for ``shaded``, only toward lights that contribute (visible, positive
  energy) and cast shadows, and only from pixels the light actually reaches (facing it, inside a
  spot's cone); they are any-hit ``Scene.occluded`` queries (the BVH again) against the
  instances whose box meets the box of the shadow segments of a chunk of neighbouring pixels and
  their light (every instance for a sun), all lights of a tile together, with their origin moved
  off the surface by the hit's ``error`` bound along the normal (no epsilon). A plane is not
  tested against the shadow rays of its own pixels (see ``Render._blocked``). Scenes of more
  than ``TILE_CULLING_MAX_INSTANCES`` instances skip the per-tile culling: their own hierarchy
  does it.

The plan reports what it will do and skip (:meth:`RenderPlan.describe`); the render counts every
ray of each kind (:attr:`RenderResult.stats`). ``make_plan(..., everything=True)`` is the naive
baseline a benchmark compares against: every pass, no culling and no hierarchy (every instance
against every ray), geometry for every hit of every instance, a shadow ray from every hit pixel
to every light tested against every instance.

:class:`Render` traces a plan's tiles on a pool of threads (or forked processes in scripts).
It first asks glibc's allocator to keep freed memory (:func:`keep_freed_memory`): a tile's
temporaries are then reused pages, not new ones faulted in from the kernel.
"""

import ctypes
import mmap
import multiprocessing
import os
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, ThreadPoolExecutor, wait
from dataclasses import dataclass, field

import numpy as np

from ..deformed import DeformedSurface
from ..implicit import Plane
from ..rays import Hits, Rays, in_range
from ..scene import Instance, Scene
from ..surface import HIT_FIELDS
from ..tolerances import gamma
from .lights import Light

#: Passes a render can produce, in output order.
PASSES = ("depth", "normal", "index", "uv", "shaded")

#: The hit fields each pass needs (``core.Surface.intersect``); depth and index need t alone.
PASS_FIELDS = {
    "depth": frozenset(),
    "index": frozenset(),
    "normal": frozenset({"normal"}),
    "uv": frozenset({"uv"}),
    "shaded": frozenset({"point", "normal", "error"}),
}

#: Passes whose values need the hit's geometry, not only its t.
GEOMETRY_PASSES = frozenset(name for name, fields in PASS_FIELDS.items() if fields)

#: Roundings allowed for in the view-volume test of an instance's box: each box is widened by
#: γₙ times its coordinates' magnitude, so rounding never culls an instance the camera sees.
BOUNDS_ROUNDINGS = 8

#: Rows per tile. A tile is the unit of progress, cancellation and of the thread pool's work:
#: 32 rows of a 1920-pixel frame are 61,440 rays in 34 tiles (even work for two workers, and a
#: cancel waits for at most a fraction of a second). Measured on the 1080p scene of
#: scripts/bench_povray.py: one thread's CPU time is the same within noise for 16 to 128 rows.
DEFAULT_TILE_ROWS = 32

#: Scenes up to this many instances are culled per tile (each tile's camera rays meet only the
#: hierarchy of the instances in its slice of the view volume, each tile's shadow rays only
#: those whose box meets the rays' bounds); larger ones use one hierarchy for every tile.
TILE_CULLING_MAX_INSTANCES = 64

#: Chunks of image columns per tile whose shadow rays are culled together (see
#: ``Render._blocked``): more chunks give tighter boxes but more, smaller queries (measured on
#: the 1080p scene of scripts/bench_povray.py: 8 is fastest of 1 to 32).
SHADOW_CHUNKS = 8

#: What the render asks of glibc's allocator once per process (``keep_freed_memory``): blocks up
#: to this size come from the heap (``M_MMAP_THRESHOLD``, glibc's own ceiling for it) ...
HEAP_BLOCK_LIMIT = 32 << 20
#: ... and this much free memory stays at the top of the heap instead of going back to the
#: kernel (``M_TOP_PAD``). A tile's temporaries are megabytes each; without it the heap shrank
#: and grew again around them, and every new page was a page fault: about 110,000 faults and
#: 0.2–0.4 s of system time per 1080p frame of scripts/bench_povray.py (15–30% of its CPU
#: time), none with it.
HEAP_KEEP = 64 << 20


_HEAP_KEPT = []


def keep_freed_memory():
    """Ask glibc's ``malloc`` to keep freed memory for the next tile (once per process).

    Sets ``M_MMAP_THRESHOLD`` to :data:`HEAP_BLOCK_LIMIT` and ``M_TOP_PAD`` to
    :data:`HEAP_KEEP` with ``mallopt``, so the process holds up to that much freed heap
    instead of returning it to the kernel and faulting it in again. It is a setting of the
    whole process, made only where the C library is glibc (elsewhere ``mallopt`` is missing
    and nothing happens) and the user has not tuned the allocator (no ``GLIBC_TUNABLES`` or
    ``MALLOC_*_`` variable in the environment).

    Returns
    -------
    bool
        Whether the allocator took both settings (in this call or an earlier one).
    """
    if _HEAP_KEPT:
        return _HEAP_KEPT[0]
    kept = False
    tuned = any(
        name == "GLIBC_TUNABLES" or (name.startswith("MALLOC_") and name.endswith("_"))
        for name in os.environ
    )
    if not tuned and sys.platform.startswith("linux"):
        try:
            mallopt = ctypes.CDLL(None).mallopt
        except (OSError, AttributeError, TypeError):
            mallopt = None
        if mallopt is not None:
            mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
            m_top_pad, m_mmap_threshold = -2, -3  # glibc's <malloc.h>
            kept = (
                mallopt(m_mmap_threshold, HEAP_BLOCK_LIMIT) == 1
                and mallopt(m_top_pad, HEAP_KEEP) == 1
            )
    _HEAP_KEPT.append(kept)
    return kept


class RenderCancelled(Exception):
    """Raised when the progress callback asks to stop; no partial result is returned."""


@dataclass
class RenderPlan:
    """What a render will trace, decided before tracing (see the module docstring)."""

    scene: object
    camera: object
    passes: tuple
    lights: tuple
    world_color: np.ndarray
    albedo: np.ndarray
    everything: bool
    needs_geometry: bool
    #: Instance indices the camera rays are traced against (inside the view volume), and those
    #: culled by the view volume.
    order: list
    culled: list
    #: World bounds of each instance, widened for rounding (see ``BOUNDS_ROUNDINGS``).
    boxes: list
    #: Lights traced with shadow rays, lit without them (``cast_shadow`` off), and skipped.
    shadowed: list
    unshadowed: list
    skipped_lights: list
    #: Instance indices that need curved-ray inversion (deformed) and those that are rigid.
    deformed: list = field(default_factory=list)
    rigid: list = field(default_factory=list)
    tile_rows: int = DEFAULT_TILE_ROWS
    #: Hit fields asked of the camera rays (subset of ``core.HIT_FIELDS``).
    fields: frozenset = frozenset()
    #: (start, stop) image rows of each tile; the instances each tile's camera rays are traced
    #: against (those whose projected box covers some of the tile's pixels); and the tile's
    #: groups: (instances (k,) int, columns (m,) int), the columns of the tile whose pixels
    #: lie in the projected boxes of exactly those instances (k = 0: nothing to trace).
    tiles: list = field(default_factory=list)
    tile_instances: list = field(default_factory=list)
    tile_groups: list = field(default_factory=list)
    #: Whether shadow rays are traced against only the instances whose boxes meet their bounds.
    shadow_culling: bool = False
    #: Scenes of subsets of ``scene`` (one hierarchy each, built once, shared by the workers).
    scenes: object = None
    #: World corners of the widened boxes, (n, 8, 3), NaN for unbounded instances.
    corners: np.ndarray = None

    @property
    def size(self):
        return self.camera.size

    def describe(self):
        """Human-readable lines: what will be traced and what is skipped, and why."""
        width, height = self.size
        names = [
            instance.name or f"#{index}" for index, instance in enumerate(self.scene.instances)
        ]
        lines = [
            f"passes: {', '.join(self.passes) or 'none'} at {width}×{height}"
            + (" (everything: no culling, every effect)" if self.everything else "")
        ]
        if not self.passes:
            lines.append("no pass requested: no rays")
            return lines
        lines.append(f"camera rays: {width * height}")
        lines.append(
            f"instances tested: {len(self.order)} of {len(names)}"
            + (
                f"; culled by the view volume: {', '.join(names[i] for i in self.culled)}"
                if self.culled
                else ""
            )
        )
        if self.everything:
            lines.append("traversal: every instance against every ray (no hierarchy)")
        else:
            tested = [instances.size for groups in self.tile_groups for instances, _ in groups]
            empty = sum(
                columns.size
                for groups, (start, stop) in zip(self.tile_groups, self.tiles, strict=True)
                for instances, columns in groups
                if instances.size == 0
            )
            lines.append(
                f"traversal: {len(self.tiles)} tiles of {self.tile_rows} rows, each "
                "split by columns into groups of pixels inside the projected boxes of "
                "the same instances, each group through the bounding volume hierarchy "
                f"of those ({min(tested, default=0)} to {max(tested, default=0)} "
                f"instances per group; {empty} tile columns meet no box and are not "
                "traced)"
            )
        lines.append(
            f"deformation inversion: {len(self.deformed)} of {len(names)} instances"
            + (f" ({', '.join(names[i] for i in self.deformed)})" if self.deformed else "")
            + f"; skipped for {len(self.rigid)} rigid one"
            + ("" if len(self.rigid) == 1 else "s")
        )
        lines.append(
            "geometry (normal, uv, error) at hits: "
            + (", ".join(sorted(self.fields)) if self.fields else "no (depth/index need only t)")
        )
        if "shaded" in self.passes:
            lines.append(
                "shadow rays toward: "
                + (
                    ", ".join(self.lights[i].name or self.lights[i].kind for i in self.shadowed)
                    or "none"
                )
                + (
                    ""
                    if self.everything
                    else " (any-hit, bounding volume hierarchy over "
                    + (
                        "the instances whose box meets the box of a chunk's shadow segments, of "
                        "all "
                        if self.shadow_culling
                        else "all "
                    )
                    + f"{len(names)} instances)"
                )
            )
            if self.unshadowed:
                lines.append(
                    "lit without shadows (cast_shadow off): "
                    + ", ".join(self.lights[i].name or self.lights[i].kind for i in self.unshadowed)
                )
            for index, reason in self.skipped_lights:
                lines.append(
                    f"light {self.lights[index].name or self.lights[index].kind} skipped: {reason}"
                )
            if any(light.kind == "AREA" for light in self.lights):
                lines.append("area lights approximated as points")
        else:
            lines.append("no shading: no shadow rays, lights ignored")
        return lines


def make_plan(
    scene,
    camera,
    passes,
    lights=(),
    world_color=(0.05, 0.05, 0.05),
    albedo=None,
    everything=False,
    tile_rows=DEFAULT_TILE_ROWS,
):
    """Plan a camera render.

    Parameters
    ----------
    scene : core.Scene
        World-space instances.
    camera : core.render.Camera
    passes : iterable of str
        A subset of :data:`PASSES`.
    lights : sequence of Light
    world_color : (3,) float
        Linear RGB of a uniform world (background and unoccluded ambient light).
    albedo : (n_instances, 3) float, optional
        Diffuse colour of each instance (default 0.8 grey).
    everything : bool
        The naive baseline: all passes, no culling, no hierarchy, all shadow rays.
    tile_rows : int
        Rows per tile (:data:`DEFAULT_TILE_ROWS`).

    Raises
    ------
    ValueError
        Unknown passes, lights that are not :class:`Light`, a wrongly shaped albedo, a
        ``tile_rows`` below 1.
    """
    passes = tuple(passes)
    unknown = sorted(set(passes) - set(PASSES))
    if unknown:
        raise ValueError(f"passes has unknown names {unknown}; known: {', '.join(PASSES)}")
    if everything:
        passes = PASSES
    passes = tuple(name for name in PASSES if name in passes)
    lights = tuple(lights)
    for index, light in enumerate(lights):
        if not isinstance(light, Light):
            raise ValueError(f"lights[{index}] must be a Light, got {type(light).__name__}")
    if isinstance(tile_rows, bool) or int(tile_rows) != tile_rows or tile_rows < 1:
        raise ValueError(f"tile_rows must be a positive integer, got {tile_rows!r}")
    count = len(scene.instances)
    albedo = (
        np.full((count, 3), 0.8)
        if albedo is None
        else np.asarray(albedo, dtype=np.float64).reshape(-1, 3)
    )
    if albedo.shape != (count, 3):
        raise ValueError(f"albedo must have shape ({count}, 3), got {albedo.shape}")
    world_color = np.asarray(world_color, dtype=np.float64)
    if world_color.shape != (3,) or not np.isfinite(world_color).all():
        raise ValueError(f"world_color must be 3 finite numbers, got {world_color!r}")

    boxes = [_widened(instance.bounds()) for instance in scene.instances]
    deformed = [
        index for index, instance in enumerate(scene.instances) if needs_inversion(instance)
    ]
    height = camera.size[1]
    tiles = (
        [(start, min(start + int(tile_rows), height)) for start in range(0, height, int(tile_rows))]
        if passes
        else []
    )
    order, culled = list(range(count)), []
    width = camera.size[0]
    tile_instances = [np.arange(count) for _ in tiles]
    tile_groups = [[(np.arange(count), np.arange(width))] for _ in tiles]
    if not everything and passes:
        corners = _camera_corners(boxes, camera)
        visible = np.flatnonzero(_in_view(corners, camera))
        culled = sorted(set(range(count)) - set(visible.tolist()))
        order = visible.tolist()
        # Per tile, the pixels each instance's projected box covers: a few box projections
        # per tile instead of hierarchy walks per ray (skipped for large scenes, whose
        # hierarchy culls as well and whose sub-hierarchies would cost more to build).
        if count <= TILE_CULLING_MAX_INSTANCES:
            rects = _pixel_rects(corners, camera)
            tile_groups = [_column_groups(rects, visible, rows, width) for rows in tiles]
        else:
            tile_groups = [[(visible, np.arange(width))] for _ in tiles]
        tile_instances = [
            np.unique(np.concatenate([instances for instances, _ in groups])).astype(np.int64)
            for groups in tile_groups
        ]

    shadowed, unshadowed, skipped = [], [], []
    if "shaded" in passes:
        for index, light in enumerate(lights):
            if not light.visible:
                skipped.append((index, "hidden from the render"))
            elif not light.contributes:
                skipped.append((index, "no energy or black colour"))
            elif light.cast_shadow:
                shadowed.append(index)
            else:
                unshadowed.append(index)
    fields = (
        HIT_FIELDS if everything else frozenset().union(*(PASS_FIELDS[name] for name in passes))
    )
    scenes = SubScenes(scene)
    if passes and not everything:
        # Build the hierarchies now, before any worker thread asks for them.
        for indices in {
            tuple(instances.tolist()) for groups in tile_groups for instances, _ in groups
        }:
            scenes.of(np.array(indices, dtype=np.int64))
        if shadowed:
            scenes.of(np.arange(count))
    return RenderPlan(
        scene=scene,
        camera=camera,
        passes=passes,
        lights=lights,
        world_color=world_color,
        albedo=albedo,
        everything=everything,
        needs_geometry=bool(fields),
        order=order,
        culled=culled,
        boxes=boxes,
        shadowed=shadowed,
        unshadowed=unshadowed,
        skipped_lights=skipped,
        deformed=deformed,
        rigid=[i for i in range(count) if i not in deformed],
        tile_rows=int(tile_rows),
        fields=fields,
        tiles=tiles,
        tile_instances=tile_instances,
        tile_groups=tile_groups,
        shadow_culling=count <= TILE_CULLING_MAX_INSTANCES,
        scenes=scenes,
        corners=_box_corners(boxes),
    )


class SubScenes:
    """Scenes of subsets of one scene's instances: each built once, shared by every thread.

    ``of(indices)`` returns the ``core.Scene`` of ``scene.instances[indices]`` (the scene itself
    for all of them) with its hierarchy built; a lock makes the first build of each subset
    happen once however many workers ask for it at the same time. The scene itself keeps the
    hierarchy it has (it is built only if it has none).
    """

    def __init__(self, scene):
        self.scene = scene
        self._built = {}
        self._lock = threading.Lock()

    def of(self, indices):
        """The scene of the instances ``indices`` ((k,) int, ascending), built."""
        key = indices.tobytes() if indices.size != len(self.scene.instances) else None
        with self._lock:
            scene = self._built.get(key)
            if scene is None:
                if key is None:
                    scene = self.scene
                    # Reading the property consults the hierarchy: builds it if there is none.
                    scene.cheap_nearest_t  # noqa: B018
                else:
                    scene = Scene([self.scene.instances[i] for i in indices]).build()
                self._built[key] = scene
        return scene


# ------------------------------------------------------------------------------------ render
@dataclass
class RenderResult:
    """Finished render: one array per requested pass, and what was traced.

    ``passes`` maps a pass name to an image in reading order (row 0 at the top):

    - ``depth`` (H, W): camera-space depth (Cycles' Z pass), ``inf`` where nothing is hit;
    - ``normal`` (H, W, 3): unit world-space geometric normal, NaN where nothing is hit;
    - ``index`` (H, W) int: index of the instance hit, −1 where none;
    - ``uv`` (H, W, 2): the surface's parameters, NaN where it has none or nothing is hit;
    - ``shaded`` (H, W, 3): linear RGB radiance (Lambert, see ``core.render.lights``).

    ``stats`` counts rays of each kind and the seconds spent, see :class:`Render`.
    """

    passes: dict
    stats: dict
    plan: RenderPlan


def _tile_stats():
    return dict(
        camera_rays=0,
        instance_tests=0,
        instance_tests_without_culling=0,
        node_tests=0,
        geometry_evaluations=0,
        inversion_tests=0,
        pixels_hit=0,
        shadow_rays=0,
        shadow_rays_skipped=0,
        seconds_camera=0.0,
        seconds_shading=0.0,
    )


class _TileHits:
    """The nearest hits of one tile's pixels (row-major), only the fields its passes read.

    ``t`` and ``instance`` always; ``normal`` (geometric, (count, 3)) for the normal pass,
    ``uv`` for the uv pass; for the shaded pass the shading normal (the geometric one turned
    toward the camera) and the shadow-ray origin (off the surface by the hit's ``error`` bound
    along the shading normal, so the exact surface lies behind it), each as (3, count)
    component rows: the shading works on whole components, and a gather of shadow-ray origins
    gives the column-major (k, 3) rays the scene reads fastest. Pixels that are missed or not
    traced keep the miss values (inf, −1, NaN).
    """

    def __init__(self, passes, count, covered=False):
        # ``covered``: every pixel will be written (the traced groups cover the tile), so the
        # arrays need no miss values first.
        def new(shape, fill, dtype=np.float64):
            return np.empty(shape, dtype) if covered else np.full(shape, fill, dtype)

        self.count = count
        self.t = new(count, np.inf)
        self.instance = new(count, -1, np.int64)
        self.normal = new((count, 3), np.nan) if "normal" in passes else None
        self.uv = new((count, 2), np.nan) if "uv" in passes else None
        self.shaded = "shaded" in passes
        self.shading_normal = new((3, count), np.nan) if self.shaded else None
        self.origin = new((3, count), np.nan) if self.shaded else None

    def take(self, pixels, rays, hits):
        """Write the ``hits`` of the camera ``rays`` of ``pixels`` (index array or slice)."""
        self.t[pixels] = hits.t
        self.instance[pixels] = hits.instance
        if self.normal is not None:
            self.normal[pixels] = hits.normal
        if self.uv is not None:
            self.uv[pixels] = hits.uv
        if not self.shaded:
            return
        # Shade the side the camera sees: geometric normals are never flipped toward the ray.
        # n·d summed x, y, z in this order (NaN for misses: not facing).
        normal, direction, point = hits.normal, rays.directions, hits.point
        facing = normal[:, 0] * direction[:, 0]
        facing += normal[:, 1] * direction[:, 1]
        facing += normal[:, 2] * direction[:, 2]
        flip = np.where(facing > 0.0, -1.0, 1.0)
        whole = isinstance(pixels, slice)
        for axis in range(3):
            shading_normal = self.shading_normal[axis] if whole else np.empty(flip.size)
            np.multiply(normal[:, axis], flip, out=shading_normal)
            origin = self.origin[axis] if whole else np.empty(flip.size)
            np.multiply(shading_normal, hits.error, out=origin)
            origin += point[:, axis]
            if not whole:
                self.shading_normal[axis, pixels] = shading_normal
                self.origin[axis, pixels] = origin


def thread_count(threads):
    """The number of tile workers: ``threads``, or ``os.cpu_count()`` for None; at least 1."""
    if threads is None:
        return max(1, os.cpu_count() or 1)
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"threads must be a positive integer or None, got {threads!r}")
    return int(threads)


class Render:
    """Execute a plan tile by tile, on a pool of threads.

    The frame is cut into tiles of ``plan.tile_rows`` rows. :meth:`run` traces them all on
    ``threads`` worker threads (``concurrent.futures.ThreadPoolExecutor``; NumPy releases the
    GIL inside its large array loops, so tiles of whole rows run on several cores at once) and
    reports progress after each finished tile; :meth:`step` traces the next tile in the calling
    thread; :meth:`advance` keeps the pool busy and collects finished tiles without blocking
    (what a UI timer calls); :meth:`cancel` stops. A tile writes its own rows of the pass
    images (no other tile touches them) and returns its own counts, merged by the thread that
    collects it; the images are complete, and handed out, only when every tile is done.

    Parameters
    ----------
    plan : RenderPlan
    threads : int or None
        Workers (default ``os.cpu_count()``); 1 traces in the calling thread.
    processes : bool
        Forked worker processes instead of threads (``ProcessPoolExecutor``, ``fork`` start
        method): no GIL at all; the images are then memory shared with the workers (an
        anonymous shared map), so a tile sends back only its counts, and :meth:`run` traces
        tiles in this process too, beside ``threads − 1`` forked workers. For scripts only:
        forking Blender, or any process whose other threads hold locks, is unsafe.

    ``stats`` (counts of each ray kind):

    - ``camera_rays``; ``instance_tests`` (camera ray × instance intersections actually run:
      the scene's BVH drops pairs whose box the ray misses or enters beyond a nearer hit)
      against ``instance_tests_without_culling`` (rays × all instances); ``node_tests``: ray ×
      box tests in the hierarchy;
    - ``geometry_evaluations``: hits whose geometry (the ``fields`` of the plan) was computed;
    - ``inversion_tests``: camera ray × instance intersections of deformed instances, the
      curved-ray march; every other test is a straight ray in the instance's frame;
    - ``shadow_rays`` (any-hit queries traced), ``shadow_rays_skipped`` (hit pixels × shadowing
      lights not traced because the light cannot reach them);
    - ``seconds``: wall time from the first tile's start to the last tile's end;
      ``seconds_tiles``: the tiles' own times summed over the workers (thread seconds), of
      which ``seconds_camera`` / ``seconds_shading``; ``threads``.
    """

    def __init__(self, plan, threads=None, processes=False):
        keep_freed_memory()
        self.plan = plan
        self.threads = thread_count(threads)
        self.processes = bool(processes)
        #: Workers in the pool: ``threads``, or one fewer when :meth:`run` traces tiles in
        #: this process beside forked ones.
        self._workers = self.threads
        if self.processes and "fork" not in multiprocessing.get_all_start_methods():
            raise ValueError("processes=True needs the 'fork' start method (Linux, macOS)")
        width, height = plan.size
        self.tiles = list(plan.tiles)
        self.next_tile = 0
        self.finished = 0
        self.cancelled = False
        self._pool = None
        self._running = {}
        self._began = None
        self._ended = None
        self._deformed = frozenset(plan.deformed)
        self._planes = [
            index for index, instance in enumerate(plan.scene.instances) if _is_plane(instance)
        ]
        self._box_lo = np.array([box[0] for box in plan.boxes]).reshape(-1, 3)
        self._box_hi = np.array([box[1] for box in plan.boxes]).reshape(-1, 3)
        self.stats = dict(
            _tile_stats(),
            seconds=0.0,
            seconds_tiles=0.0,
            threads=self.threads,
            processes=self.processes,
        )
        # Every tile writes every row of its own for every pass, so the images need no fill.
        # Forked workers write theirs into memory shared with this process (an anonymous
        # shared map made before the fork): a tile then sends back only its counts.
        self._images = {}
        for name in plan.passes:
            shape, _, dtype = _PASS_LAYOUT[name]
            shape = (height, width, *shape)
            if self.processes:
                size = int(np.prod(shape)) * np.dtype(dtype).itemsize
                self._images[name] = np.frombuffer(
                    mmap.mmap(-1, max(size, 1)), dtype=dtype, count=int(np.prod(shape))
                ).reshape(shape)
            else:
                self._images[name] = np.empty(shape, dtype=dtype)

    @property
    def done(self):
        return self.finished >= len(self.tiles)

    @property
    def progress(self):
        return 1.0 if not self.tiles else self.finished / len(self.tiles)

    def step(self):
        """Trace the next tile in the calling thread; returns the fraction done afterwards."""
        if self._running:
            raise RuntimeError("step() cannot run while tiles are in flight on the pool")
        if self.cancelled:
            raise RenderCancelled("the render was cancelled")
        if self.next_tile < len(self.tiles):
            tile = self.next_tile
            self.next_tile += 1
            self._collected(self._trace_tile(tile))
        return self.progress

    def advance(self, timeout=0.0):
        """Keep the pool busy and collect the tiles that have finished; returns their count.

        Parameters
        ----------
        timeout : float or None
            Longest wait for at least one tile to finish: 0 never blocks (a UI timer tick),
            None waits for one.
        """
        if self.cancelled:
            raise RenderCancelled("the render was cancelled")
        self._submit()
        if not self._running:
            return 0
        finished = self._collect(timeout)
        self._submit()
        if self.done:
            self._close()
        return finished

    def _trace_beside_workers(self):
        """One step of a forked render's :meth:`run`: this process traces the next tile itself
        while ``threads − 1`` forked workers trace theirs (one fork fewer, and no core waits
        for results), then collects what the workers finished."""
        if self.cancelled:
            raise RenderCancelled("the render was cancelled")
        self._submit()
        if self.next_tile < len(self.tiles):
            tile = self.next_tile
            self.next_tile += 1
            self._collected(self._trace_tile(tile))
            self._collect(0.0)
        elif self._running:
            self._collect(None)  # the workers' last tiles
        if self.done:
            self._close()

    def _collect(self, timeout):
        """Collect the pool's finished tiles (waiting up to ``timeout``); returns their count."""
        if not self._running:
            return 0
        finished, _ = wait(self._running, timeout=timeout, return_when=FIRST_COMPLETED)
        for future in finished:
            del self._running[future]
            try:
                self._collected(future.result())
            except BaseException:
                self.cancel()
                raise
        return len(finished)

    def cancel(self, wait_for_tiles=True):
        """Stop: no tile is started any more and the result is refused.

        Tiles already running finish in their threads (a tile cannot be interrupted);
        ``wait_for_tiles=False`` returns at once and lets them end in the background.
        """
        self.cancelled = True
        for future in self._running:
            future.cancel()
        self._running.clear()
        self._close(wait_for_tiles)

    def run(self, progress=None):
        """Trace every tile and return the :class:`RenderResult`.

        ``progress(fraction)`` is called after each tile; when it returns False the render stops
        with :class:`RenderCancelled` and no result (so nothing half-done can be written).
        """
        # Forked workers: this process traces tiles too, beside threads − 1 of them.
        beside = self.processes and self.threads > 1 and self._pool is None
        if beside:
            self._workers = self.threads - 1
        try:
            while not self.done:
                before = self.finished
                if self.threads == 1:
                    self.step()
                elif beside:
                    self._trace_beside_workers()
                else:
                    self.advance(timeout=None)
                for finished in range(before + 1, self.finished + 1):
                    fraction = finished / len(self.tiles)
                    if progress is not None and progress(fraction) is False:
                        self.cancel()
                        raise RenderCancelled(f"cancelled at {fraction:.0%}")
        finally:
            if not self.done:
                self.cancel()
        return self.result()

    def result(self):
        if self.cancelled or not self.done:
            raise RenderCancelled("the render is not finished")
        return RenderResult(passes=dict(self._images), stats=dict(self.stats), plan=self.plan)

    # -- the pool ------------------------------------------------------------------------------
    def _submit(self):
        # Twice as many tiles in flight as workers: a worker never waits for the next tick.
        while self.next_tile < len(self.tiles) and len(self._running) < 2 * self._workers:
            if self._pool is None:
                self._pool = self._new_pool()
            tile = self.next_tile
            self.next_tile += 1
            if self.processes:
                future = self._pool.submit(_forked_tile, id(self), tile)
            else:
                future = self._pool.submit(self._trace_tile, tile)
            self._running[future] = tile

    def _new_pool(self):
        if not self.processes:
            return ThreadPoolExecutor(
                max_workers=self._workers, thread_name_prefix="analytic-render"
            )
        # Forked workers inherit this render (the plan, its scenes and hierarchies) through
        # _FORKED; each writes its tiles into the shared images and returns their counts.
        _FORKED[id(self)] = self
        return ProcessPoolExecutor(
            max_workers=self._workers, mp_context=multiprocessing.get_context("fork")
        )

    def _close(self, wait_for_tiles=True):
        if self._pool is not None:
            self._pool.shutdown(wait=wait_for_tiles, cancel_futures=True)
            self._pool = None
        _FORKED.pop(id(self), None)

    def _collected(self, traced):
        tile, began, ended, counts, images = traced
        start, stop = self.tiles[tile]
        for name, image in images.items():
            self._images[name][start:stop] = image
        for name, value in counts.items():
            self.stats[name] += value
        self.stats["seconds_tiles"] += ended - began
        self._began = began if self._began is None else min(self._began, began)
        self._ended = ended if self._ended is None else max(self._ended, ended)
        self.stats["seconds"] = self._ended - self._began
        self.finished += 1

    # -- tracing (runs in a worker: touches only its own rows and counts) ----------------------
    def _trace_tile(self, tile):
        plan = self.plan
        start, stop = self.tiles[tile]
        stats = _tile_stats()
        began = time.perf_counter()
        width = plan.size[0]
        image_rows = np.arange(start, stop)
        count = (stop - start) * width
        stats["camera_rays"] += count
        stats["instance_tests_without_culling"] += count * len(plan.scene.instances)
        # The tile's groups partition its columns: where each has instances to trace, every
        # pixel is written once.
        frame = _TileHits(
            plan.passes,
            count,
            covered=plan.everything
            or all(instances.size for instances, _ in plan.tile_groups[tile]),
        )
        if plan.everything:
            rays = plan.camera.rays(image_rows)
            frame.take(slice(None), rays, self._camera_every_instance(rays, stats))
        else:
            for instances, columns in plan.tile_groups[tile]:
                if instances.size == 0:
                    continue  # no instance's box projects onto these pixels
                # Each group's camera rays are made for its own pixels (no gather), and only
                # the fields the passes read are written into the tile's arrays.
                whole = columns.size == width
                rays = plan.camera.rays(image_rows, None if whole else columns)
                pixels = (
                    slice(None)
                    if whole
                    else (np.arange(stop - start)[:, None] * width + columns).ravel()
                )
                frame.take(pixels, rays, self._camera_scene(rays, instances, stats))
        hit = np.isfinite(frame.t)
        stats["pixels_hit"] += int(hit.sum())
        stats["seconds_camera"] += time.perf_counter() - began

        # The tile's rows go straight into the render's images (tiles own disjoint rows; with
        # forked workers the images are memory shared with the parent), the shaded pass
        # computed in place: a tile hands back only its counts.
        shape = (stop - start, width)
        images = self._images
        if "depth" in plan.passes:
            images["depth"][start:stop] = frame.t.reshape(shape)
        if "normal" in plan.passes:
            images["normal"][start:stop] = frame.normal.reshape(*shape, 3)
        if "index" in plan.passes:
            images["index"][start:stop] = frame.instance.reshape(shape)
        if "uv" in plan.passes:
            images["uv"][start:stop] = frame.uv.reshape(*shape, 2)
        if "shaded" in plan.passes:
            shading = time.perf_counter()
            # Rows of a C-contiguous image: the reshape is a view, never a copy.
            self._shade(
                frame, hit, stop - start, stats, images["shaded"][start:stop].reshape(count, 3)
            )
            stats["seconds_shading"] += time.perf_counter() - shading
        return tile, began, time.perf_counter(), stats, {}

    def _camera_scene(self, rays, instances, stats):
        """Nearest hits through the hierarchy of the tile's ``instances`` (k,) int.

        A single instance (most pixels of a scene on a ground plane) has no hierarchy to walk:
        it is intersected directly, in one pass (a scene would race it by t, then compute the
        geometry of the same hit again).
        """
        plan = self.plan
        if instances.size == 1:
            index = int(instances[0])
            best = plan.scene.instances[index].intersect(rays, plan.fields)
            hit = best.hit
            best.instance[hit] = index
            stats["instance_tests"] += len(rays)
            stats["geometry_evaluations"] += int(hit.sum()) if plan.fields else 0
            if index in self._deformed:
                stats["inversion_tests"] += len(rays)
            return best
        best, traversal = plan.scenes.of(instances).intersect_with_stats(rays, plan.fields)
        stats["instance_tests"] += traversal.instance_tests
        stats["node_tests"] += traversal.node_tests
        stats["geometry_evaluations"] += traversal.geometry_evaluations
        if self._deformed:
            deformed = np.isin(instances, plan.deformed)
            stats["inversion_tests"] += int(traversal.instance_tests_per_instance[deformed].sum())
        # The tile scene's instance k is the plan's scene instance instances[k].
        hit = best.instance >= 0
        best.instance[hit] = instances[best.instance[hit]]
        return best

    def _camera_every_instance(self, rays, stats):
        """The naive baseline: every instance against every ray, all geometry, no hierarchy."""
        plan = self.plan
        count = len(rays)
        best = Hits.misses(count)
        for index, instance in enumerate(plan.scene.instances):
            t_max = np.minimum(rays.t_max, best.t)
            rows = np.flatnonzero(rays.t_min < t_max)
            if rows.size == 0:
                continue
            stats["instance_tests"] += rows.size
            if index in self._deformed:
                stats["inversion_tests"] += rows.size
            hits = instance.intersect(
                Rays._trusted(
                    rays.origins[rows],
                    rays.directions[rows],
                    rays.t_min[rows],
                    t_max[rows],
                    rays.in_range,
                )
            )
            stats["geometry_evaluations"] += int(hits.hit.sum())
            hits.instance[hits.hit] = index
            best.merge_closer(rows, hits)
        return best

    def _shade(self, frame, hit, tile_height, stats, out):
        """Write the Lambert radiance of a tile's pixels into ``out`` (count, 3): the world's
        colour where nothing is hit."""
        plan = self.plan
        count = frame.t.size
        rows = np.flatnonzero(hit)
        if rows.size < count:
            out[:] = plan.world_color
            if rows.size == 0:
                return
        # Every pixel hit (most tiles): the tile's arrays themselves, no gathers.
        every = rows.size == count
        # (M, 3) column-major views of the (3, M) component rows.
        origins = (frame.origin if every else np.take(frame.origin, rows, axis=1)).T
        normals = (frame.shading_normal if every else np.take(frame.shading_normal, rows, axis=1)).T
        # The naive baseline traces a shadow ray from every hit pixel toward every light and only
        # then decides what it needs; the plan traces only where the light reaches.
        considered = range(len(plan.lights)) if plan.everything else plan.shadowed + plan.unshadowed
        lighting = []
        for index in considered:
            strength, _, lit = plan.lights[index].irradiance(origins, normals)
            shadowed = plan.everything or index in plan.shadowed
            if shadowed and not plan.everything:
                # Every lit pixel's shadow ray counts as traced, also where the culling finds
                # that nothing can block it.
                lit_count = int(np.count_nonzero(lit))
                stats["shadow_rays"] += lit_count
                stats["shadow_rays_skipped"] += int(rows.size - lit_count)
            lighting.append((index, strength, lit if shadowed else None))
        # Shadow rays of every light together: which of each light's lit pixels are blocked.
        shadowed = [(index, lit) for index, _, lit in lighting if lit is not None]
        if plan.everything:
            blocked = self._blocked_every_instance(origins, shadowed, stats)
        else:
            blocked = self._blocked(frame, origins, rows, every, tile_height, shadowed, stats)
        # Radiance ρ·(W + Σ E·c/π): each light's white irradiance (M,) times its colour c.
        strengths, colours = [], []
        for index, strength, _lit in lighting:
            if index in plan.shadowed:  # (the baseline traces toward every light)
                strength[blocked[index]] = 0.0
            if index in plan.shadowed or index in plan.unshadowed:
                strengths.append(strength)
                colours.append(np.asarray(plan.lights[index].color, dtype=np.float64) / np.pi)
        if strengths:
            radiance = np.column_stack(strengths) @ np.array(colours)
            radiance += plan.world_color
        else:
            radiance = np.broadcast_to(plan.world_color, (rows.size, 3))
        if every:
            np.multiply(np.take(plan.albedo, frame.instance, axis=0), radiance, out=out)
        else:
            out[rows] = np.take(plan.albedo, np.take(frame.instance, rows), axis=0) * radiance

    def _shadow_rays(self, origins, traced):
        """Shadow rays from ``origins[rows]`` toward light ``index`` for each (index, rows).

        ``rows`` None takes every origin. Toward a point-like light the ray is the segment to
        it, t in [0, 1); toward a sun the ray has no end. Directions are L − p, the numbers
        ``Light.irradiance`` forms. The rays of all the lights are one batch, in that order.
        """
        plan = self.plan
        if len(traced) == 1 and traced[0][1] is None:
            points = origins
        else:
            every = np.arange(origins.shape[0])
            # A gather of each component: column-major (k, 3) rays.
            points = np.take(
                origins.T,
                np.concatenate([every if rows is None else rows for _, rows in traced]),
                axis=1,
            ).T
        size = points.shape[0]
        directions = np.empty((size, 3), order="F")
        t_max = np.empty(size)
        offset = 0
        for index, rows in traced:
            light = plan.lights[index]
            end = offset + (origins.shape[0] if rows is None else rows.size)
            if light.kind == "SUN":
                direction = np.asarray(light.direction, dtype=np.float64)
                directions[offset:end] = -(direction / np.linalg.norm(direction))
                t_max[offset:end] = np.inf
            else:
                np.subtract(
                    np.asarray(light.location, dtype=np.float64),
                    points[offset:end],
                    out=directions[offset:end],
                )
                t_max[offset:end] = 1.0
            offset = end
        # Checked once here (core.rays.in_range), so that no surface checks them again.
        return Rays._trusted(
            points, directions, np.zeros(size), t_max, in_range(points, directions)
        )

    def _blocked_every_instance(self, origins, shadowed, stats):
        """The naive baseline: a shadow ray from every hit pixel to every light, tested
        against every instance in turn, without bounds. Returns {light: (k,) rows blocked}."""
        plan = self.plan
        blocked = {}
        for index, _ in shadowed:
            shadow = self._shadow_rays(origins, [(index, None)])
            stats["shadow_rays"] += len(shadow)
            closed = np.zeros(len(shadow), bool)
            for instance in plan.scene.instances:
                open_rows = np.flatnonzero(~closed)
                if open_rows.size == 0:
                    break
                closed[open_rows] = instance.occluded(shadow.subset(open_rows))
            blocked[index] = np.flatnonzero(closed)
        return blocked

    def _blocked(self, frame, origins, rows, every, tile_height, shadowed, stats):
        """Which lit pixels of each shadowing light are blocked, as {light: (k,) rows}.

        ``rows`` are the tile's hit pixels (``origins`` their shadow-ray origins, ``every``
        when they are all of the tile's pixels). Only lit pixels get a shadow ray. The frame's
        columns are cut into :data:`SHADOW_CHUNKS` chunks of neighbouring pixels; the box
        around the hit origins of a chunk and a point-like light bounds every shadow segment
        of the chunk, and its rays are tested only against the instances that pass two
        conservative tests (:func:`_chunk_blockers`): the instance's box meets that box, and,
        seen from the light, the box's projection meets the projection of the chunk's origins
        and lies nearer than the farthest of them. Rays of every light whose chunks keep the
        same instances are traced together, in one any-hit ``occluded`` query of those
        instances' scene (their BVH; a lone instance directly). Rays toward a sun have no end
        and are tested against every instance, as are all rays of large scenes.

        A plane (``core.Plane`` placed by instances, finite or not) is not tested against the
        shadow rays of its own pixels: such a ray starts on the side of the plane its shading
        normal points to (moved there by the error bound) and is traced only where that
        normal faces the light, so the light lies on the same side and the segment, a straight
        line that meets the plane's own plane once, at most at its start, cannot cross it. Only
        a light within rounding of the plane itself could be decided otherwise, and it
        contributes E ∝ cosθ ≈ 0 there. The floor under a scene is most pixels: its shadow
        rays skip the plane that is tested against every ray (it has no box to cull by).
        """
        plan = self.plan
        count = len(plan.scene.instances)
        everyone = np.arange(count)
        # Chunk of each hit pixel, and each chunk's box of hit origins: per-column extremes of
        # the tile's origin array (NaN where nothing is hit), then per chunk of columns.
        groups = {}
        own = {}
        pick_instance = frame.instance if every else frame.instance[rows]
        if plan.shadow_culling:
            width = plan.size[0]
            chunk_starts, chunk_of_column = self._chunk_columns()
            by_column = frame.origin.reshape(3, tile_height, width)
            chunk_lo = np.fmin.reduceat(np.fmin.reduce(by_column, axis=1), chunk_starts, axis=1).T
            chunk_hi = np.fmax.reduceat(np.fmax.reduce(by_column, axis=1), chunk_starts, axis=1).T
            present = np.flatnonzero(
                np.isfinite(chunk_lo).all(axis=1) & np.isfinite(chunk_hi).all(axis=1)
            )
            pixel_chunk = (
                np.tile(chunk_of_column, tile_height) if every else chunk_of_column[rows % width]
            )
        for index, lit in shadowed:
            light = plan.lights[index]
            if not plan.shadow_culling or light.kind == "SUN":
                groups.setdefault(everyone.tobytes(), (everyone, []))[1].append((index, lit))
                continue
            blockers = _chunk_blockers(
                chunk_lo[present],
                chunk_hi[present],
                np.asarray(light.location, dtype=np.float64),
                self._box_lo,
                self._box_hi,
                plan.corners,
            )
            by_blockers = {}
            for chunk, instances in zip(present, blockers, strict=True):
                key = instances.tobytes()
                by_blockers.setdefault(key, (instances, []))[1].append(chunk)
            for key, (instances, chunks) in by_blockers.items():
                if len(chunks) == present.size:
                    selected = lit  # every chunk: all of the light's lit pixels
                else:
                    member = np.zeros(len(chunk_starts), bool)
                    member[chunks] = True
                    selected = lit & member[pixel_chunk]
                # A plane never blocks the shadow rays of its own pixels (see _own_planes).
                for plane in self._planes:
                    if not instances[plane]:
                        continue
                    if plane not in own:
                        own[plane] = pick_instance == plane
                    from_plane = selected & own[plane]
                    if from_plane.any():
                        others = instances.copy()
                        others[plane] = False
                        groups.setdefault(others.tobytes(), (np.flatnonzero(others), []))[1].append(
                            (index, from_plane)
                        )
                        selected = selected & ~own[plane]
                groups.setdefault(key, (np.flatnonzero(instances), []))[1].append((index, selected))
        blocked = {index: [] for index, _ in shadowed}
        for instances, members in groups.values():
            if instances.size == 0:
                continue  # nothing can block these rays
            traced = [(index, np.flatnonzero(selected)) for index, selected in members]
            traced = [(index, light_rows) for index, light_rows in traced if light_rows.size]
            if not traced:
                continue
            shadow = self._shadow_rays(
                origins,
                [
                    (index, None if light_rows.size == origins.shape[0] else light_rows)
                    for index, light_rows in traced
                ],
            )
            if instances.size == 1:  # no hierarchy to walk
                hits = plan.scene.instances[int(instances[0])].occluded(shadow)
            else:
                hits = plan.scenes.of(instances).occluded(shadow)
            offset = 0
            for index, light_rows in traced:
                blocked[index].append(light_rows[hits[offset : offset + light_rows.size]])
                offset += light_rows.size
        return {
            index: np.concatenate(parts) if parts else np.zeros(0, np.int64)
            for index, parts in blocked.items()
        }

    def _chunk_columns(self):
        """(chunk starts (K,) int, chunk of each image column (width,) int) of the frame."""
        width = self.plan.size[0]
        chunk_columns = -(-width // SHADOW_CHUNKS)
        starts = np.arange(0, width, chunk_columns)
        return starts, np.arange(width) // chunk_columns


#: Renders whose tiles run in forked processes, by id (a forked worker finds its render here).
_FORKED = {}


def _forked_tile(key, tile):
    """Trace one tile of the render ``_FORKED[key]`` in a forked worker process.

    The tile's rows go straight into the render's shared images; only its counts and times
    travel back through the pool's pipe.
    """
    return _FORKED[key]._trace_tile(tile)


def render(plan, progress=None, threads=None, processes=False):
    """Run a plan to the end (see :meth:`Render.run`)."""
    return Render(plan, threads, processes).run(progress)


_PASS_LAYOUT = {
    "depth": ((), np.inf, np.float64),
    "normal": ((3,), np.nan, np.float64),
    "index": ((), -1, np.int64),
    "uv": ((2,), np.nan, np.float64),
    "shaded": ((3,), 0.0, np.float64),
}


# ------------------------------------------------------------------------------------ helpers
def nearest_t(surface, rays):
    """Ray parameter of the nearest hit in range, (N,), ``inf`` where none — no geometry.

    The surface's public ``nearest_t(rays)`` where it has one (implicit surfaces, and
    ``Instance``, which maps the rays once and asks its surface the same); otherwise
    ``intersect(rays).t`` (parametric, deformed).
    """
    query = getattr(surface, "nearest_t", None)
    return query(rays) if query is not None else surface.intersect(rays).t


def _is_plane(surface):
    """Whether ``surface`` (an instance, possibly nested) places a ``core.Plane``."""
    while isinstance(surface, Instance):
        surface = surface.surface
    return isinstance(surface, Plane)


def needs_inversion(surface):
    """Whether ``surface`` (an instance, possibly nested) is deformed: a curved-ray march.

    True for a ``core.DeformedSurface`` with at least one deformation, also when placed by
    (nested) ``Instance`` s; False for rigid (affine) placements of any surface.
    """
    while isinstance(surface, Instance):
        surface = surface.surface
    return isinstance(surface, DeformedSurface) and bool(surface.deformations)


def _widened_boxes(lo, hi):
    """(k, 3) boxes widened like :func:`_widened` (unbounded ones stay unbounded)."""
    pad = gamma(BOUNDS_ROUNDINGS) * np.maximum(np.abs(lo), np.abs(hi))
    return lo - pad, hi + pad


def _widened(box):
    lo, hi = (np.asarray(corner, dtype=np.float64) for corner in box)
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        return np.full(3, -np.inf), np.full(3, np.inf)
    pad = gamma(BOUNDS_ROUNDINGS) * np.maximum(np.abs(lo), np.abs(hi))
    return lo - pad, hi + pad


def _box_corners(boxes):
    """(n, 8, 3) world corners of the boxes; NaN for unbounded ones."""
    lo = np.array([box[0] for box in boxes]).reshape(-1, 3)
    hi = np.array([box[1] for box in boxes]).reshape(-1, 3)
    pick = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    corners = np.where(pick[None, :, :] == 0, lo[:, None, :], hi[:, None, :])
    bounded = np.isfinite(lo).all(axis=1) & np.isfinite(hi).all(axis=1)
    corners[~bounded] = np.nan
    return corners


def _camera_corners(boxes, camera):
    """(n, 8, 3) camera-space corners of the boxes; NaN for unbounded ones."""
    corners = _box_corners(boxes)
    bounded = np.isfinite(corners).all(axis=(1, 2))
    corners[~bounded] = 0.0
    camera_from_world = np.linalg.inv(camera.world_from_camera())
    local = corners @ camera_from_world[:3, :3].T + camera_from_world[:3, 3]
    local[~bounded] = np.nan
    return local


def _chunk_blockers(lo, hi, light, box_lo, box_hi, corners):
    """(K, n) bool: instances that may block a segment from an origin in [lo, hi] to ``light``.

    For each of K boxes of shadow-ray origins, both tests are conservative (an instance they
    reject meets none of the segments):

    1. its box meets the box around the origins' box and the light (widened for rounding);
    2. seen from the light along the axis ±e_k nearest to the direction of the origins' box,
       where every corner of that box and of the instance's lies strictly in front of the
       light (depth > 0): the central projection from the light maps each segment to its
       origin's image, inside the hull of the images of the origins' box corners, and a box to
       the hull of its corners' images; so the instance can meet a segment only if the two
       rectangles around those images meet, and only if its nearest corner is not deeper than
       the deepest corner of the origins' box. Images and depths are padded by the rounding of
       (x − L)/depth: γₙ of the coordinates' size over the depth. Instances behind the light,
       unbounded ones and origins not all in front of it keep test 1 alone.

    Parameters
    ----------
    lo, hi : (K, 3) float
        Boxes of the shadow rays' origins.
    light : (3,) float
    box_lo, box_hi : (n, 3) float
        Widened world boxes of the instances (infinite for unbounded ones).
    corners : (n, 8, 3) float
        Their corners (NaN for unbounded instances).
    """
    near, far = _widened_boxes(np.minimum(lo, light), np.maximum(hi, light))
    meets = np.all((box_lo[None] <= far[:, None]) & (box_hi[None] >= near[:, None]), axis=2)
    if lo.shape[0] == 0:
        return meets
    origin_corners = _box_corners(list(zip(lo, hi, strict=True))) - light  # (K, 8, 3)
    centre = 0.5 * (lo + hi) - light
    axes = np.argmax(np.abs(centre), axis=1)
    rounding = gamma(BOUNDS_ROUNDINGS)
    scale = np.abs(light).max()
    bounded = np.flatnonzero(np.isfinite(corners).all(axis=(1, 2)))
    if bounded.size == 0:
        return meets
    corner_relative = corners[bounded] - light  # (b, 8, 3)
    corner_pad = rounding * (np.abs(corner_relative).max(axis=(1, 2)) + scale)  # (b,)

    def rectangle(points, depths, others):
        # Images x/depth of points relative to the light, padded for rounding (see above).
        image = points[..., others] / depths[..., None]
        size = np.abs(image).max(axis=-2)
        pad = rounding * (
            (np.abs(points).max(axis=(-2, -1)) + scale)[..., None]
            / depths.min(axis=-1)[..., None]
            * (1.0 + size)
            + size
        )
        return image.min(axis=-2) - pad, image.max(axis=-2) + pad

    # The chunks seen along the same axis together (usually all of them).
    for axis in np.unique(axes):
        chunks = np.flatnonzero(axes == axis)
        sign = np.where(centre[chunks, axis] > 0.0, 1.0, -1.0)  # (k,)
        depth = sign[:, None] * origin_corners[chunks, :, axis]  # (k, 8)
        chunks, sign, depth = (values[depth.min(axis=1) > 0.0] for values in (chunks, sign, depth))
        if chunks.size == 0:
            continue
        others = [i for i in range(3) if i != axis]
        chunk_lo, chunk_hi = rectangle(origin_corners[chunks], depth, others)  # (k, 2)
        corner_depth = sign[:, None, None] * corner_relative[None, :, :, axis]  # (k, b, 8)
        ahead = (corner_depth > 0.0).all(axis=2)  # (k, b)
        with np.errstate(divide="ignore", invalid="ignore"):
            box_image_lo, box_image_hi = rectangle(corner_relative[None], corner_depth, others)
        overlap = np.all(
            (box_image_lo <= chunk_hi[:, None]) & (box_image_hi >= chunk_lo[:, None]), axis=2
        )
        # Depths carry the rounding of x − L: γₙ of the coordinates' size on either side.
        origin_pad = rounding * (np.abs(origin_corners[chunks]).max(axis=(1, 2)) + scale)
        nearer = corner_depth.min(axis=2) - corner_pad <= (depth.max(axis=1) + origin_pad)[:, None]
        # Instances ahead of the light keep the projection's verdict, the others test 1's.
        kept = meets[chunks[:, None], bounded]
        meets[chunks[:, None], bounded] = kept & (~ahead | (overlap & nearer))
    return meets


def _pixel_rects(corners, camera):
    """(n, 4) int: columns [c0, c1) and rows [r0, r1) of the pixels whose rays can cross each box.

    A ray through a pixel centre meets a box only where the centre lies in the box's projection,
    the convex hull of its projected corners (all in front of a perspective camera), so within
    the corners' extent; one pixel more on every side covers any rounding. Boxes that are
    unbounded or reach behind the eye get the whole frame.
    """
    width, height = camera.size
    x_min, x_max, y_min, y_max = camera.view_plane()
    depth = -corners[..., 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        if camera.is_perspective:
            ok = np.isfinite(depth).all(axis=1) & (depth > 0.0).all(axis=1)
            x, y = corners[..., 0] / depth, corners[..., 1] / depth
        else:
            ok = np.isfinite(depth).all(axis=1)
            x, y = corners[..., 0], corners[..., 1]
        # Pixel c's centre is at u = c + ½ (and row r's at v = r + ½, from the top).
        u = (x - x_min) * (width / (x_max - x_min))
        v = (y_max - y) * (height / (y_max - y_min))
        rects = np.column_stack(
            [
                np.floor(u.min(axis=1) - 1.5),
                np.floor(u.max(axis=1) + 1.5),
                np.floor(v.min(axis=1) - 1.5),
                np.floor(v.max(axis=1) + 1.5),
            ]
        )
    rects[~ok] = (0, width, 0, height)
    rects[:, :2] = np.clip(rects[:, :2], 0, width)
    rects[:, 2:] = np.clip(rects[:, 2:], 0, height)
    return rects.astype(np.int64)


def _column_groups(rects, candidates, rows, width):
    """The tile's columns grouped by the set of instances whose pixel rectangle covers them.

    Returns
    -------
    list of (instances (k,) int, columns (m,) int)
        Every column of the tile in exactly one group; k = 0 where no rectangle reaches.
    """
    start, stop = rows
    rect = rects[candidates]
    present = candidates[(rect[:, 2] < stop) & (rect[:, 3] > start) & (rect[:, 0] < rect[:, 1])]
    rect = rects[present]
    edges = np.unique(np.concatenate([[0, width], rect[:, 0], rect[:, 1]]))
    low, high = edges[:-1], edges[1:]
    covers = (rect[None, :, 0] <= low[:, None]) & (rect[None, :, 1] >= high[:, None])
    groups = {}
    for segment in range(low.size):
        instances = present[covers[segment]]
        entry = groups.setdefault(instances.tobytes(), (instances, []))
        entry[1].append(np.arange(low[segment], high[segment]))
    return [(instances, np.concatenate(columns)) for instances, columns in groups.values()]


def _in_view(corners, camera, rows=None):
    """(n,) bool: False only where a box is certainly outside the view volume.

    ``corners`` (n, 8, 3) camera-space box corners (NaN: unbounded, always in view); ``rows``
    (start, stop) restricts the view volume to those image rows, widened by a pixel on either
    side (far more than any rounding of the corners).
    """
    x_min, x_max, y_min, y_max = camera.view_plane()
    if rows is not None:
        pixel = (y_max - y_min) / camera.size[1]
        y_max, y_min = y_max - (rows[0] - 1) * pixel, y_max - (rows[1] + 1) * pixel
    x, y, depth = corners[..., 0], corners[..., 1], -corners[..., 2]
    scale = depth if camera.is_perspective else np.ones_like(depth)
    with np.errstate(invalid="ignore"):
        # Each bounding plane: all corners beyond it → outside. (A perspective plane through the
        # eye is x = x_max·depth; points behind the eye satisfy the same linear inequalities.)
        outside = (
            (depth < camera.clip_start).all(axis=1)
            | (depth >= camera.clip_end).all(axis=1)
            | (x > x_max * scale).all(axis=1)
            | (x < x_min * scale).all(axis=1)
            | (y > y_max * scale).all(axis=1)
            | (y < y_min * scale).all(axis=1)
        )
    return ~outside
