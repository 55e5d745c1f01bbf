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

The plan is traced by ``core.render.trace`` (:class:`Render`) and shaded by
``core.render.shade``.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..deformed import DeformedSurface
from ..implicit import Plane
from ..scene import Instance, Scene
from ..surface import HIT_FIELDS
from ..tolerances import BOUNDS_ROUNDINGS, gamma
from .lights import Light

if TYPE_CHECKING:
    from .camera import Camera, CroppedCamera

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

#: Rows per tile. A tile is the unit of progress, cancellation and of the thread pool's work:
#: 32 rows of a 1920-pixel frame are 61,440 rays in 34 tiles (even work for two workers, and a
#: cancel waits for at most a fraction of a second). Measured on the 1080p scene of
#: scripts/bench_povray.py: one thread's CPU time is the same within noise for 16 to 128 rows.
DEFAULT_TILE_ROWS = 32

#: Albedo (linear RGB) of an object whose colour is not given: Blender's default material grey.
DEFAULT_ALBEDO = (0.8, 0.8, 0.8)

#: Scenes up to this many instances are culled per tile (each tile's camera rays meet only the
#: hierarchy of the instances in its slice of the view volume, each tile's shadow rays only
#: those whose box meets the rays' bounds); larger ones use one hierarchy for every tile.
TILE_CULLING_MAX_INSTANCES = 64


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
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels: the camera's (a cropped camera's border)."""
        return self.camera.size

    def describe(self) -> list[str]:
        """Human-readable lines: what will be traced and what is skipped, and why.

        Returns
        -------
        list of str
        """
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
        lines.append(self._traversal_line())
        lines.append(self._deformation_line(names))
        lines.append(
            "geometry (normal, uv, error) at hits: "
            + (", ".join(sorted(self.fields)) if self.fields else "no (depth/index need only t)")
        )
        lines.extend(self._light_lines(names))
        return lines

    def _traversal_line(self):
        """The line of ``describe`` that says how the camera rays traverse the instances."""
        if self.everything:
            return "traversal: every instance against every ray (no hierarchy)"
        tested = [instances.size for groups in self.tile_groups for instances, _ in groups]
        empty = sum(
            columns.size
            for groups, (start, stop) in zip(self.tile_groups, self.tiles, strict=True)
            for instances, columns in groups
            if instances.size == 0
        )
        return (
            f"traversal: {len(self.tiles)} tiles of {self.tile_rows} rows, each "
            "split by columns into groups of pixels inside the projected boxes of "
            "the same instances, each group through the bounding volume hierarchy "
            f"of those ({min(tested, default=0)} to {max(tested, default=0)} "
            f"instances per group; {empty} tile columns meet no box and are not "
            "traced)"
        )

    def _deformation_line(self, names):
        """The line of ``describe`` that names the instances whose rays are inverted."""
        return (
            f"deformation inversion: {len(self.deformed)} of {len(names)} instances"
            + (f" ({', '.join(names[i] for i in self.deformed)})" if self.deformed else "")
            + f"; skipped for {len(self.rigid)} rigid one"
            + ("" if len(self.rigid) == 1 else "s")
        )

    def _light_lines(self, names):
        """The lines of ``describe`` about shading: shadow rays, unshadowed and skipped lights."""
        lines = []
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
    scene: Scene,
    camera: Camera | CroppedCamera,
    passes: Iterable[str],
    lights: Sequence[Light] = (),
    world_color: ArrayLike = (0.05, 0.05, 0.05),
    albedo: ArrayLike | None = None,
    everything: bool = False,
    tile_rows: int = DEFAULT_TILE_ROWS,
) -> RenderPlan:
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

    Returns
    -------
    RenderPlan
    """
    passes = tuple(passes)
    unknown = sorted(set(passes) - set(PASSES))
    if unknown:
        raise ValueError(f"passes has unknown names {unknown}; known: {', '.join(PASSES)}")
    count = len(scene.instances)
    passes, lights, albedo, world_color = _checked_options(
        count, passes, lights, world_color, albedo, everything, tile_rows
    )

    boxes = [_widened(instance.bounds()) for instance in scene.instances]
    deformed = [
        index for index, instance in enumerate(scene.instances) if needs_inversion(instance)
    ]
    tiles = _tiles(camera.size[1], tile_rows) if passes else []
    width = camera.size[0]
    order, culled, tile_instances, tile_groups = _cull(
        boxes, camera, tiles, width, culls=not everything and bool(passes)
    )

    shadowed, unshadowed, skipped = _sorted_lights(lights) if "shaded" in passes else ([], [], [])
    fields = (
        HIT_FIELDS if everything else frozenset().union(*(PASS_FIELDS[name] for name in passes))
    )
    scenes = SubScenes(scene)
    if passes and not everything:
        _build_sub_scenes(scenes, tile_groups, shadowed)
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


def _tiles(height, tile_rows):
    """The row ranges of a render's tiles.

    Parameters
    ----------
    height : int
        The frame's rows.
    tile_rows : int
        Rows per tile (the last tile may have fewer).

    Returns
    -------
    list of (int, int)
        (start, stop) of each tile, top to bottom.
    """
    return [
        (start, min(start + int(tile_rows), height)) for start in range(0, height, int(tile_rows))
    ]


def _build_sub_scenes(scenes, tile_groups, shadowed):
    """Build the hierarchies a render will ask for now, before any worker thread does.

    Parameters
    ----------
    scenes : SubScenes
    tile_groups : list of list of ((k,) int, (c,) int)
        Each tile's groups of instances and columns (``_cull``).
    shadowed : list
        The lights traced with shadow rays: if any, the whole scene's hierarchy is built too.
    """
    for indices in {tuple(instances.tolist()) for groups in tile_groups for instances, _ in groups}:
        scenes.of(np.array(indices, dtype=np.int64))
    if shadowed:
        scenes.of(np.arange(len(scenes.scene.instances)))


def _checked_options(count, passes, lights, world_color, albedo, everything, tile_rows):
    """``make_plan``'s options checked: (passes, lights, albedo (count, 3), world_color (3,)).

    Raises
    ------
    ValueError
        Naming the option: a light that is not a ``Light``, a tile height that is not a
        positive integer, an albedo of the wrong shape, a world colour not 3 finite numbers.
    """
    if everything:
        passes = PASSES
    passes = tuple(name for name in PASSES if name in passes)
    lights = tuple(lights)
    for index, light in enumerate(lights):
        if not isinstance(light, Light):
            raise ValueError(f"lights[{index}] must be a Light, got {type(light).__name__}")
    if isinstance(tile_rows, bool) or int(tile_rows) != tile_rows or tile_rows < 1:
        raise ValueError(f"tile_rows must be a positive integer, got {tile_rows!r}")
    albedo = (
        np.tile(np.asarray(DEFAULT_ALBEDO), (count, 1))
        if albedo is None
        else np.asarray(albedo, dtype=np.float64).reshape(-1, 3)
    )
    if albedo.shape != (count, 3):
        raise ValueError(f"albedo must have shape ({count}, 3), got {albedo.shape}")
    world_color = np.asarray(world_color, dtype=np.float64)
    if world_color.shape != (3,) or not np.isfinite(world_color).all():
        raise ValueError(f"world_color must be 3 finite numbers, got {world_color!r}")
    return passes, lights, albedo, world_color


def _cull(boxes, camera, tiles, width, culls):
    """The view-volume culling of ``make_plan``: what each tile's camera rays are traced against.

    Parameters
    ----------
    boxes : list of (lo (3,), hi (3,))
        Widened world bounds of the instances.
    camera : Camera
    tiles : list of (row_start, row_end)
    width : int
        Image columns.
    culls : bool
        False traces every instance for every pixel (the baseline, or nothing requested).

    Returns
    -------
    order : list of int
        Instances the camera may see.
    culled : list of int
        Instances outside the view volume.
    tile_instances : list of (k,) int
        Per tile, the instances any of its pixels may meet.
    tile_groups : list of list of ((k,) int, (c,) int)
        Per tile, groups of (instances, image columns) traced together.
    """
    count = len(boxes)
    order, culled = list(range(count)), []
    tile_instances = [np.arange(count) for _ in tiles]
    tile_groups = [[(np.arange(count), np.arange(width))] for _ in tiles]
    if culls:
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
    return order, culled, tile_instances, tile_groups


def _sorted_lights(lights):
    """(shadowed, unshadowed, skipped) light indices; ``skipped`` pairs each with its reason."""
    shadowed, unshadowed, skipped = [], [], []
    for index, light in enumerate(lights):
        if not light.visible:
            skipped.append((index, "hidden from the render"))
        elif not light.contributes:
            skipped.append((index, "no energy or black colour"))
        elif light.cast_shadow:
            shadowed.append(index)
        else:
            unshadowed.append(index)
    return shadowed, unshadowed, skipped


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

    def __getstate__(self):
        # Sent to a worker process (core.render.workers) without the lock or the built
        # subsets: each worker builds the subsets its tiles ask for.
        return {"scene": self.scene}

    def __setstate__(self, state):
        self.__init__(state["scene"])

    def of(self, indices):
        """The scene of some instances, built.

        Parameters
        ----------
        indices : (k,) int
            Ascending instance indices.

        Returns
        -------
        core.Scene
        """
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


_PASS_LAYOUT = {
    "depth": ((), np.inf, np.float64),
    "normal": ((3,), np.nan, np.float64),
    "index": ((), -1, np.int64),
    "uv": ((2,), np.nan, np.float64),
    "shaded": ((3,), 0.0, np.float64),
}


def _is_plane(surface):
    """Whether ``surface`` (an instance, possibly nested) places a ``core.Plane``."""
    while isinstance(surface, Instance):
        surface = surface.surface
    return isinstance(surface, Plane)


def needs_inversion(surface):
    """Whether a surface is deformed: a curved-ray march.

    True for a ``core.DeformedSurface`` with at least one deformation, also when placed by
    (nested) ``Instance`` s; False for rigid (affine) placements of any surface.

    Parameters
    ----------
    surface : core.Surface

    Returns
    -------
    bool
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
