"""Tracing a render plan: tiles of camera rays on a pool of threads or forked processes.

:class:`Render` traces a plan's tiles (``core.render.plan``) on a pool of threads (or forked
processes in scripts), with progress and cancellation, and hands out the pass images once
every tile is done; the shaded pass's Lambert radiance and shadow rays are
``core.render.shade``'s. It first asks glibc's allocator to keep freed memory
(:func:`keep_freed_memory`): a tile's temporaries are then reused pages, not new ones faulted
in from the kernel.
"""

from __future__ import annotations

import ctypes
import itertools
import mmap
import multiprocessing
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, ThreadPoolExecutor, wait
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..rays import Hits, Rays
from . import workers as workers_module
from .plan import _PASS_LAYOUT, RenderPlan, _is_plane
from .shade import Shading

if TYPE_CHECKING:
    from ..surface import Surface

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
    """The number of tile workers: ``threads``, or ``os.cpu_count()`` for None; at least 1.

    Parameters
    ----------
    threads : int or None

    Returns
    -------
    int

    Raises
    ------
    ValueError
        When ``threads`` is not a positive integer or None.
    """
    if threads is None:
        return max(1, os.cpu_count() or 1)
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"threads must be a positive integer or None, got {threads!r}")
    return int(threads)


def _pass_shapes(passes, width, height):
    """(name, (H, W, ...) shape, dtype) of every pass's full-frame image."""
    return [
        (name, (height, width, *_PASS_LAYOUT[name][0]), _PASS_LAYOUT[name][2]) for name in passes
    ]


def _pass_images(passes, width, height, shared):
    """The full-frame image of every pass, unfilled.

    Every tile writes every row of its own for every pass, so the images need no fill.
    Forked workers write theirs into memory shared with this process (an anonymous shared
    map made before the fork): a tile then sends back only its counts.

    Parameters
    ----------
    passes : tuple of str
    width, height : int
    shared : bool
        Whether the images live in shared anonymous maps (forked workers).

    Returns
    -------
    dict of str to (H, W, ...) array
    """
    images = {}
    for name, shape, dtype in _pass_shapes(passes, width, height):
        if shared:
            size = int(np.prod(shape)) * np.dtype(dtype).itemsize
            images[name] = np.frombuffer(
                mmap.mmap(-1, max(size, 1)), dtype=dtype, count=int(np.prod(shape))
            ).reshape(shape)
        else:
            images[name] = np.empty(shape, dtype=dtype)
    return images


class Render(Shading):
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
    processes : bool or {"fork", "spawn"}
        Worker processes instead of threads: no shared GIL.

        - ``"spawn"``: ``threads`` fresh interpreters that import only the core
          (``core.render.workers``, shared by every render of this process and kept alive
          between renders); a tile sends back its rows of the images. Safe inside Blender, and
          what the add-on uses. Where the plan cannot be pickled (a user formula's surface) or
          the workers cannot start, the render runs on threads instead and says why in
          ``stats["workers"]``.
        - ``"fork"`` (or True): forked workers (``ProcessPoolExecutor``, ``fork`` start
          method); the images are then memory shared with the workers (an anonymous shared
          map), so a tile sends back only its counts, and :meth:`run` traces tiles in this
          process too, beside ``threads − 1`` forked workers. For scripts only: forking
          Blender, or any process whose other threads hold locks, is unsafe.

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
      which ``seconds_camera`` / ``seconds_shading``; ``threads``;
    - ``workers``: what traced the tiles ("threads", "forked processes", "worker processes"
      or "threads: " and why worker processes were not used); ``worker_start_seconds``: time
      spent starting worker processes for this render (0 when they were already running).
    """

    def __init__(
        self, plan: RenderPlan, threads: int | None = None, processes: bool | str = False
    ) -> None:
        keep_freed_memory()
        self.plan = plan
        self.threads = thread_count(threads)
        if processes not in (False, True, "fork", "spawn"):
            raise ValueError(f"processes must be False, 'fork' or 'spawn', got {processes!r}")
        #: Forked workers (shared images; scripts only) and spawned ones (core.render.workers).
        self.processes = processes is True or processes == "fork"
        self._spawn = processes == "spawn" and self.threads > 1
        workers = "forked processes" if self.processes else "threads"
        #: Workers in the pool: ``threads``, or one fewer when :meth:`run` traces tiles in
        #: this process beside forked ones.
        self._workers = self.threads
        if self.processes and "fork" not in multiprocessing.get_all_start_methods():
            raise ValueError("processes=True needs the 'fork' start method (Linux, macOS)")
        self._plan_bytes, self._spawned = None, None
        # Names this render's plan in the workers (never id(self): ids are reused).
        self._render_key = next(_RENDER_KEYS)
        if self._spawn:
            self._plan_bytes, why = workers_module.plan_bytes(plan)
            self._spawn = self._plan_bytes is not None
            workers = "worker processes" if self._spawn else f"threads: {why}"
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
            workers=workers,
            worker_start_seconds=0.0,
        )
        # Spawned workers write into a shared frame where the system has one (Linux: an
        # anonymous memory file), so a tile sends back only its counts; else through the pipe.
        self._shared_frame = None
        if self._spawn:
            self._shared_frame = workers_module.SharedFrame.create(
                _pass_shapes(plan.passes, width, height)
            )
        if self._shared_frame is not None:
            self._images = self._shared_frame.images
        else:
            self._images = _pass_images(plan.passes, width, height, shared=self.processes)

    @property
    def done(self) -> bool:
        """Whether every tile has been traced and collected."""
        return self.finished >= len(self.tiles)

    @property
    def progress(self) -> float:
        """Fraction of tiles collected, a float in [0, 1] (1 for a render without tiles)."""
        return 1.0 if not self.tiles else self.finished / len(self.tiles)

    def step(self) -> float:
        """Trace the next tile in the calling thread.

        Returns
        -------
        float
            The fraction done afterwards.
        """
        if self._running:
            raise RuntimeError("step() cannot run while tiles are in flight on the pool")
        if self.cancelled:
            raise RenderCancelled("the render was cancelled")
        if self.next_tile < len(self.tiles):
            tile = self.next_tile
            self.next_tile += 1
            self._collected(self._trace_tile(tile))
        return self.progress

    def advance(self, timeout: float | None = 0.0) -> int:
        """Keep the pool busy and collect the tiles that have finished.

        Parameters
        ----------
        timeout : float or None
            Longest wait for at least one tile to finish: 0 never blocks (a UI timer tick),
            None waits for one.

        Returns
        -------
        int
            The number of tiles collected.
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
        """One step of a forked render's :meth:`run`.

        This process traces the next tile itself while ``threads − 1`` forked workers trace theirs
        (one fork fewer, and no core waits for results), then collects what the workers finished.
        """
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

    def cancel(self, wait_for_tiles: bool = True) -> None:
        """Stop: no tile is started any more and the result is refused.

        Tiles already running finish in their threads (a tile cannot be interrupted).

        Parameters
        ----------
        wait_for_tiles : bool
            False returns at once and lets the running tiles end in the background.
        """
        self.cancelled = True
        for future in self._running:
            future.cancel()
        self._running.clear()
        self._close(wait_for_tiles)

    def run(self, progress: Callable[[float], object] | None = None) -> RenderResult:
        """Trace every tile and return the :class:`RenderResult`.

        Parameters
        ----------
        progress : callable, optional
            ``progress(fraction)`` is called after each tile; when it returns False the render stops
            with :class:`RenderCancelled` and no result (so nothing half-done can be written).

        Returns
        -------
        RenderResult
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

    def result(self) -> RenderResult:
        """The finished :class:`RenderResult`.

        Returns
        -------
        RenderResult

        Raises
        ------
        RenderCancelled
            If the render was cancelled or is not finished.
        """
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
            elif self._spawned is not None:
                future = self._pool.submit(
                    self._spawned.trace,
                    self._render_key,
                    self._plan_bytes,
                    tile,
                    None if self._shared_frame is None else self._shared_frame.spec,
                )
            else:
                future = self._pool.submit(self._trace_tile, tile)
            self._running[future] = tile

    def _new_pool(self):
        if self._spawn and self._spawned is None:
            # Spawned workers, each driven by one pool thread that waits on its pipe. If they
            # cannot start, the tiles run on the threads themselves, and the stats say why.
            try:
                self._spawned = workers_module.shared_pool(self._workers)
                self.stats["worker_start_seconds"] = self._spawned.start_seconds
            except workers_module.WorkerError as error:
                self._spawn = False
                self.stats["workers"] = f"threads: worker processes did not start ({error})"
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
        if self._shared_frame is not None:
            # No worker maps the frame any more (the images stay mapped); a cancelled tile
            # still in flight sends its rows through the pipe.
            self._shared_frame.close()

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


#: Keys of renders whose tiles run in spawned workers (core.render.workers).
_RENDER_KEYS = itertools.count()

#: Renders whose tiles run in forked processes, by id (a forked worker finds its render here).
_FORKED = {}


def _forked_tile(key, tile):
    """Trace one tile of the render ``_FORKED[key]`` in a forked worker process.

    The tile's rows go straight into the render's shared images; only its counts and times
    travel back through the pool's pipe.
    """
    return _FORKED[key]._trace_tile(tile)


def render(
    plan: RenderPlan,
    progress: Callable[[float], object] | None = None,
    threads: int | None = None,
    processes: bool | str = False,
) -> RenderResult:
    """Run a plan to the end (see :meth:`Render.run`).

    Parameters
    ----------
    plan : RenderPlan
    progress : callable, optional
        Called with the fraction done after each tile; False cancels.
    threads : int, optional
        Tile workers (None: one per CPU core).
    processes : {False, True, 'fork', 'spawn'}
        Where the workers run (see :class:`Render`).

    Returns
    -------
    RenderResult
    """
    return Render(plan, threads, processes).run(progress)


def nearest_t(surface: Surface, rays: Rays) -> np.ndarray:
    """The ray parameter of the nearest hit in range — no geometry.

    The surface's public ``nearest_t(rays)`` where it has one (implicit surfaces, and
    ``Instance``, which maps the rays once and asks its surface the same); otherwise
    ``intersect(rays).t`` (parametric, deformed).

    Parameters
    ----------
    surface : core.Surface
    rays : Rays
        N rays in the surface's frame.

    Returns
    -------
    (N,) float
        ``inf`` where none.
    """
    query = getattr(surface, "nearest_t", None)
    return query(rays) if query is not None else surface.intersect(rays).t
