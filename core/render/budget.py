"""How much memory a camera render will take, decided before anything is traced.

A render of W×H pixels holds, at its peak (measured with tracemalloc and the peak resident set
size; ``scripts/measure_render_memory.py``, ``tests/core/render/test_budget.py``):

- **frame**: one full-frame array per pass for the whole render (``core.render.trace``'s pass
  layouts: depth 8, normal 24, object index 8, uv 16, shaded 24 bytes a pixel);
- **tiles**: while tracing, the working memory of the tiles being traced (one per worker
  thread, ``tile_rows`` rows of W camera rays each): per ray, the costliest kind of surface the
  camera sees, plus shadow rays per shadowed light (``RENDER_RAY_BYTES``), plus the images of
  the tiles done but not yet collected (up to two tiles in flight per worker); plus the caches
  parametric surfaces build on their first rays (``RENDER_PARAMETRIC_SURFACE_BYTES`` each);
- **images**: after tracing, one Blender float RGBA Image per pass (Blender's own allocation,
  which tracemalloc does not see), and while one pass is turned into Blender pixels
  (``RENDER_WRITE_BYTES_PER_PIXEL`` of temporaries) or, with an output folder, also into a PNG
  file (``RENDER_PNG_WRITE_BYTES_PER_PIXEL``).

The tracing and the writing do not overlap (the tiles are freed before the first Image is
made), so the estimate is ``frame + max(tiles, images)``. The constants (``core.tolerances``)
are upper bounds of what was measured.

:func:`check` compares the estimate with a limit: ``RENDER_MEMORY_FRACTION`` of the memory the
system says is available (``MemAvailable`` of ``/proc/meminfo`` on Linux, else ``os.sysconf``
available pages, else ``RENDER_MEMORY_FALLBACK``), and Blender's own limit on one Image (its
``pixels`` array has a C ``int`` length: W·H·4 ≤ 2³¹ − 1). It raises :class:`RenderTooLarge` (a
``ValueError``) naming the resolution, the estimate and the limit. Before the scene is built
(the add-on's first check) the surfaces and lights are not known yet and the cheapest kind with
no shadow is assumed, a lower bound of the final estimate, so that an absurd frame is refused
without building anything; :func:`check_plan` then decides on the plan itself. Pure arithmetic:
nothing is allocated for the frame.
"""

import math
import os
from dataclasses import dataclass

from ..tolerances import (
    BLENDER_IMAGE_MAX_VALUES,
    RENDER_BLENDER_IMAGE_BYTES_PER_PIXEL,
    RENDER_MEMORY_FALLBACK,
    RENDER_MEMORY_FRACTION,
    RENDER_PARAMETRIC_SURFACE_BYTES,
    RENDER_PNG_WRITE_BYTES_PER_PIXEL,
    RENDER_RAY_BYTES,
    RENDER_WRITE_BYTES_PER_PIXEL,
)
from .plan import _PASS_LAYOUT, DEFAULT_TILE_ROWS, PASSES
from .trace import thread_count


class RenderTooLarge(ValueError):
    """A render that would need more memory than the limit, or a frame Blender cannot hold."""


def frame_size(resolution_x, resolution_y, resolution_percentage):
    """The frame size in pixels: ``resolution · percentage // 100`` (Blender's integer rule).

    Parameters
    ----------
    resolution_x, resolution_y : int
        The render resolution.
    resolution_percentage : int
        Blender's percentage scale of it.

    Returns
    -------
    width, height : int
    """
    return (
        int(resolution_x) * int(resolution_percentage) // 100,
        int(resolution_y) * int(resolution_percentage) // 100,
    )


def pass_bytes_per_pixel(name):
    """The bytes a pixel takes in the full-frame array of a pass.

    Parameters
    ----------
    name : str
        A pass of ``core.render.PASSES``.

    Returns
    -------
    int

    Raises
    ------
    ValueError
        For an unknown pass.
    """
    if name not in _PASS_LAYOUT:
        raise ValueError(f"passes must be of {PASSES}, got {name!r}")
    shape, fill, dtype = _PASS_LAYOUT[name]
    return math.prod(shape) * _itemsize(dtype)


def _itemsize(dtype):
    import numpy as np

    return np.dtype(dtype).itemsize


def _format(count):
    """Bytes as a short human figure (binary units, like Blender's own memory statistics)."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(count) < 1024.0 or unit == "PiB":
            return f"{count:.0f} {unit}" if unit == "B" else f"{count:.1f} {unit}"
        count /= 1024.0
    return f"{count:.1f} EiB"  # pragma: no cover  (the loop returns at PiB)


def surface_kind(surface):
    """Which ``RENDER_RAY_BYTES`` entry applies to a surface.

    Parameters
    ----------
    surface : core.Surface

    Returns
    -------
    {'implicit', 'parametric', 'deformed'}
    """
    from ..deformed import DeformedSurface
    from ..parametric import ParametricSurface

    if isinstance(surface, DeformedSurface):
        return "deformed"
    if isinstance(surface, ParametricSurface):
        return "parametric"
    return "implicit"


def _surfaces_below(surface):
    """The surface and, for a deformed one, the surface it deforms."""
    inner = getattr(surface, "surface", None) if surface_kind(surface) == "deformed" else None
    return [surface] + ([] if inner is None else _surfaces_below(inner))


def ray_bytes(surfaces=(), shadowed_lights=0):
    """Working bytes of a tile per camera ray (see ``RENDER_RAY_BYTES``).

    Parameters
    ----------
    surfaces : iterable of core.Surface
        The surfaces the camera rays are traced against (none: the implicit figure).
    shadowed_lights : int
        Lights traced with shadow rays.

    Returns
    -------
    int
        The camera bytes and shadow bytes of the costliest kind among ``surfaces``, the two
        added for a deformed parametric surface (both kinds' work on the same rays).
    """
    kinds = [[surface_kind(part) for part in _surfaces_below(surface)] for surface in surfaces]
    camera, shadow = RENDER_RAY_BYTES["implicit"]
    for parts in kinds:
        camera = max(camera, sum(RENDER_RAY_BYTES[kind][0] for kind in set(parts)))
        shadow = max(shadow, sum(RENDER_RAY_BYTES[kind][1] for kind in set(parts)))
    return camera + shadow * int(shadowed_lights)


@dataclass(frozen=True)
class MemoryEstimate:
    """Upper bound of a render's memory, in bytes, by part (see the module docstring)."""

    width: int
    height: int
    passes: tuple
    threads: int
    frame: int
    tiles: int
    images: int

    @property
    def trace(self):
        """Bytes while tracing: the frame arrays and the tiles in flight."""
        return self.frame + self.tiles

    @property
    def total(self):
        """Bytes at the render's peak: ``frame + max(tiles, images)``."""
        return self.frame + max(self.tiles, self.images)

    def describe(self):
        """One line: the total and its parts (pass arrays, tiles in flight, Blender Images).

        Returns
        -------
        str
        """
        return (
            f"{_format(self.total)} (pass arrays {_format(self.frame)}, tiles in flight "
            f"{_format(self.tiles)} on {self.threads} thread"
            f"{'' if self.threads == 1 else 's'}, Blender Images and files "
            f"{_format(self.images)})"
        )


def estimate(
    width,
    height,
    passes,
    threads=None,
    tile_rows=DEFAULT_TILE_ROWS,
    surfaces=(),
    shadowed_lights=0,
    png=False,
    processes=False,
):
    """Upper bound of the memory a render of ``width``×``height`` pixels takes.

    Parameters
    ----------
    width, height : int
        Frame size in pixels (see :func:`frame_size`).
    passes : iterable of str
        Core pass names.
    threads : int or None
        Worker threads (None: one per CPU core, as ``Render``).
    tile_rows : int
        Rows per tile (``core.render.plan.DEFAULT_TILE_ROWS``).
    surfaces : iterable of core.Surface
        The surfaces the camera rays meet (empty: the cheapest kind is assumed).
    shadowed_lights : int
        Lights traced with shadow rays (counted only with the shaded pass).
    processes : bool
        Whether the tiles run on worker processes (``Render(processes="spawn")``, as the
        add-on renders): each worker writes its tiles' rows into pass arrays of its own before
        sending them, so the workers together hold one more frame of them (counted in
        ``frame``), and each builds its own parametric caches.
    png : bool
        Whether each pass is also written as a PNG file (the add-on's Output Folder).

    Returns
    -------
    MemoryEstimate
    """
    width, height = int(width), int(height)
    passes = tuple(passes)
    pixels = width * height
    threads = thread_count(threads)
    if not passes:
        return MemoryEstimate(width, height, passes, threads, 0, 0, 0)
    pass_bytes = sum(pass_bytes_per_pixel(name) for name in passes)
    frame = pixels * pass_bytes
    # Worker processes run only where there are several workers (Render(processes="spawn")).
    spawned = processes and threads > 1
    if spawned:
        # The workers' own pass arrays, together one more frame, kept until their next render.
        frame *= 2
    lights = int(shadowed_lights) if "shaded" in passes else 0
    tiles = _tile_bytes(
        width, height, tile_rows, threads, pass_bytes, list(surfaces), lights, spawned
    )
    images = pixels * (
        RENDER_BLENDER_IMAGE_BYTES_PER_PIXEL * len(passes)
        + (RENDER_PNG_WRITE_BYTES_PER_PIXEL if png else RENDER_WRITE_BYTES_PER_PIXEL)
    )
    return MemoryEstimate(width, height, passes, threads, frame, tiles, images)


def _tile_bytes(width, height, tile_rows, threads, pass_bytes, surfaces, lights, spawned):
    """The bytes of the tiles in flight and of the parametric surfaces' caches.

    One tile is traced per worker; up to two are in flight per worker (``Render._submit``),
    the others holding only their tile images until collected.

    Parameters
    ----------
    width, height : int
    tile_rows : int
    threads : int
        Worker threads (at least 1).
    pass_bytes : int
        Bytes per pixel of the requested passes' images.
    surfaces : list of core.Surface
    lights : int
        Lights traced with shadow rays.
    spawned : bool
        Whether the tiles run on worker processes (a cache per worker).

    Returns
    -------
    int
    """
    tile_count = -(-height // tile_rows)
    traced = min(tile_count, threads)
    waiting = min(tile_count, 1 if threads == 1 else 2 * threads) - traced
    traced_rows = min(traced * tile_rows, height)
    waiting_rows = min(waiting * tile_rows, height - traced_rows)
    caches = RENDER_PARAMETRIC_SURFACE_BYTES * len(
        {
            id(part)
            for surface in surfaces
            for part in _surfaces_below(surface)
            if surface_kind(part) == "parametric"
        }
    )
    if spawned:
        caches *= threads  # each worker process builds its own
    return (
        traced_rows * width * ray_bytes(surfaces, lights)
        + waiting_rows * width * pass_bytes
        + caches
    )


def plan_estimate(plan, threads=None, png=False, processes=False):
    """The :func:`estimate` of a render plan: its size, passes, surfaces and lights.

    Parameters
    ----------
    plan : core.render.RenderPlan
    threads : int, optional
        Worker threads (None: one per CPU core, as ``Render``).
    png : bool
        Whether each pass is also written as a PNG file.
    processes : bool
        Whether the tiles run on worker processes (see :func:`estimate`).

    Returns
    -------
    MemoryEstimate
    """
    width, height = plan.size
    instances = plan.scene.instances
    return estimate(
        width,
        height,
        plan.passes,
        threads,
        plan.tile_rows,
        surfaces=[instances[index].surface for index in plan.order],
        shadowed_lights=len(plan.shadowed),
        png=png,
        processes=processes,
    )


def available_memory():
    """The memory the system says a new allocation can take without swapping.

    ``MemAvailable`` of ``/proc/meminfo`` (Linux), else ``os.sysconf`` available physical pages
    times the page size, else ``RENDER_MEMORY_FALLBACK`` (source ``'fallback'``).

    Returns
    -------
    bytes : int
    source : str
        Where the number comes from.
    """
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024, "MemAvailable in /proc/meminfo"
    except (OSError, ValueError, IndexError):
        pass
    try:
        pages, page_size = os.sysconf("SC_AVPHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
        if pages > 0 and page_size > 0:
            return pages * page_size, "available physical pages (os.sysconf)"
    except (AttributeError, ValueError, OSError):
        pass
    return RENDER_MEMORY_FALLBACK, "fallback (the system does not say)"


def memory_limit(available=None):
    """The most a render may take: ``RENDER_MEMORY_FRACTION`` of the available memory.

    Parameters
    ----------
    available : int, optional
        Available bytes (default: :func:`available_memory`).

    Returns
    -------
    bytes : int
    text : str
        The limit and how it was found, for messages.
    """
    amount, source = available_memory() if available is None else (available, "given")
    limit = int(amount * RENDER_MEMORY_FRACTION)
    return limit, (
        f"{_format(limit)} ({RENDER_MEMORY_FRACTION:.0%} of {_format(amount)} available, {source})"
    )


def _refuse_image_size(width, height, label):
    if width * height * 4 > BLENDER_IMAGE_MAX_VALUES:
        raise RenderTooLarge(
            f"{label} is {width * height:,} pixels: a Blender Image holds at most "
            f"{BLENDER_IMAGE_MAX_VALUES // 4:,} (its pixels array of 4 values a pixel has a "
            f"C int length); lower the resolution or its percentage"
        )


def _refuse_memory(needed, label, available):
    limit, text = memory_limit(available)
    if needed.total > limit:
        raise RenderTooLarge(
            f"{label} needs an estimated {needed.describe()}, more than the "
            f"limit of {text}; lower the resolution or its percentage, "
            f"render fewer passes or use fewer threads"
        )
    return needed


def check(width, height, passes, threads=None, available=None, label=None, **scene):
    """Refuse a render that cannot fit, before anything is allocated; return its estimate.

    Parameters
    ----------
    width, height, passes, threads
        As :func:`estimate` (``surfaces``, ``shadowed_lights``, ``png`` and ``processes`` may
        be given as keywords).
    available : int or None
        Bytes available (None: :func:`available_memory`); tests pass a figure.
    label : str or None
        How the resolution is named in the message (default ``'W×H'``).

    Returns
    -------
    MemoryEstimate

    Raises
    ------
    RenderTooLarge
        When W·H·4 exceeds Blender's Image limit, or the estimate exceeds the memory limit.
    """
    width, height = int(width), int(height)
    label = label or f"{width}×{height}"
    _refuse_image_size(width, height, label)
    return _refuse_memory(estimate(width, height, passes, threads, **scene), label, available)


def check_plan(plan, threads=None, available=None, label=None, png=False, processes=False):
    """The :func:`check` of a render plan (its surfaces and lights counted).

    Parameters
    ----------
    plan : core.render.RenderPlan
    threads : int, optional
        Worker threads (None: one per CPU core).
    available : int, optional
        Available bytes (default: :func:`available_memory`).
    label : str, optional
        What the refusal calls the render (default ``"W×H"``).
    png : bool
        Whether each pass is also written as a PNG file.
    processes : bool
        Whether the tiles run on worker processes (see :func:`estimate`).

    Returns
    -------
    MemoryEstimate

    Raises
    ------
    RenderTooLarge
        When the frame exceeds Blender's image limit or the estimate exceeds the memory limit.
    """
    width, height = plan.size
    label = label or f"{width}×{height}"
    _refuse_image_size(width, height, label)
    return _refuse_memory(plan_estimate(plan, threads, png, processes), label, available)
