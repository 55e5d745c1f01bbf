"""Render plans: trace only what the scene and the requested passes call for.

:func:`make_plan` looks at the scene, the camera, the lights and the requested passes *before*
any ray is traced and decides:

- **camera rays** one per pixel, only if any pass is requested;
- **culling**: instances whose world bounds lie outside the camera's view volume are dropped, and
  every remaining instance is tested only by the camera rays that cross its bounds (slab test);
  instances are visited front to back, each ray's range shrinking to its nearest hit so far;
- **geometry** (normals, uv, error bounds) only when the ``normal``, ``uv`` or ``shaded`` pass
  needs it, and then only for rays that hit; ``depth`` and ``index`` alone find the nearest ray
  parameter without computing any geometry where the surface allows (its public ``nearest_t``:
  the implicit family's root finding, the cheap half of PBRT's split; ``intersect(rays).t``
  for surfaces without one);
- **deformation inversion** (the curved-ray march of ``core.DeformedSurface``, the expensive
  kind of test) only for the instances that are deformed; rigid ones (plain affine
  ``Instance`` placements) map each ray once and keep it straight;
- **shadow rays** only for ``shaded``, only toward lights that contribute (visible, positive
  energy) and cast shadows, and only from pixels the light actually reaches (facing it, inside a
  spot's cone); they are any-hit ``occluded`` queries, with their origin moved off the surface by
  the hit's ``error`` bound along the normal (no epsilon), also culled by bounds.

The plan reports what it will do and skip (:meth:`RenderPlan.describe`); the render counts every
ray of each kind (:attr:`RenderResult.stats`). ``make_plan(..., everything=True)`` is the naive
baseline a benchmark compares against: every pass, no culling, geometry for every hit of every
instance, a shadow ray from every hit pixel to every light.
"""

import time
from dataclasses import dataclass, field

import numpy as np

from ..deformed import DeformedSurface
from ..rays import Hits, Rays
from ..scene import Instance
from ..tolerances import gamma
from .lights import Light

#: Passes a render can produce, in output order.
PASSES = ("depth", "normal", "index", "uv", "shaded")

#: Passes whose values need the hit's geometry (normal, uv, error bound), not only its t.
GEOMETRY_PASSES = frozenset({"normal", "uv", "shaded"})

#: Roundings allowed for in the slab test of a ray against a box (a subtraction and a product per
#: axis, then the comparisons): each box is widened by γₙ times its coordinates' magnitude, so the
#: float test never rejects a ray that crosses the exact box (closed surfaces touching their own
#: bounds — a finite plane, a cap — are then always tested).
BOUNDS_ROUNDINGS = 8

#: Rows per tile; a render is done tile by tile so that progress can be reported and cancelled.
DEFAULT_TILE_ROWS = 32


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
    #: Instance indices to test, front to back, and those culled by the view volume.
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

    @property
    def size(self):
        return self.camera.size

    def describe(self):
        """Human-readable lines: what will be traced and what is skipped, and why."""
        width, height = self.size
        names = [instance.name or f"#{index}" for index, instance in enumerate(self.scene.instances)]
        lines = [f"passes: {', '.join(self.passes) or 'none'} at {width}×{height}"
                 + (" (everything: no culling, every effect)" if self.everything else "")]
        if not self.passes:
            lines.append("no pass requested: no rays")
            return lines
        lines.append(f"camera rays: {width * height}")
        lines.append(f"instances tested: {len(self.order)} of {len(names)}"
                     + (f"; culled by the view volume: {', '.join(names[i] for i in self.culled)}"
                        if self.culled else ""))
        lines.append(f"deformation inversion: {len(self.deformed)} of {len(names)} instances"
                     + (f" ({', '.join(names[i] for i in self.deformed)})" if self.deformed
                        else "")
                     + f"; skipped for {len(self.rigid)} rigid one"
                     + ("" if len(self.rigid) == 1 else "s"))
        lines.append("geometry (normal, uv, error) at hits: "
                     + ("yes" if self.needs_geometry else "no (depth/index need only t)"))
        if "shaded" in self.passes:
            lines.append("shadow rays toward: " + (", ".join(
                self.lights[i].name or self.lights[i].kind for i in self.shadowed) or "none"))
            if self.unshadowed:
                lines.append("lit without shadows (cast_shadow off): " + ", ".join(
                    self.lights[i].name or self.lights[i].kind for i in self.unshadowed))
            for index, reason in self.skipped_lights:
                lines.append(f"light {self.lights[index].name or self.lights[index].kind} "
                             f"skipped: {reason}")
            if any(light.kind == "AREA" for light in self.lights):
                lines.append("area lights approximated as points")
        else:
            lines.append("no shading: no shadow rays, lights ignored")
        return lines


def make_plan(scene, camera, passes, lights=(), world_color=(0.05, 0.05, 0.05), albedo=None,
              everything=False, tile_rows=DEFAULT_TILE_ROWS):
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
        The naive baseline: all passes, no culling, all shadow rays.

    Raises
    ------
    ValueError
        Unknown passes, lights that are not :class:`Light`, a wrongly shaped albedo.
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
    count = len(scene.instances)
    albedo = (np.full((count, 3), 0.8) if albedo is None
              else np.asarray(albedo, dtype=np.float64).reshape(-1, 3))
    if albedo.shape != (count, 3):
        raise ValueError(f"albedo must have shape ({count}, 3), got {albedo.shape}")
    world_color = np.asarray(world_color, dtype=np.float64)
    if world_color.shape != (3,) or not np.isfinite(world_color).all():
        raise ValueError(f"world_color must be 3 finite numbers, got {world_color!r}")

    boxes = [_widened(instance.bounds()) for instance in scene.instances]
    deformed = [index for index, instance in enumerate(scene.instances)
                if needs_inversion(instance)]
    order, culled = list(range(count)), []
    if not everything and passes:
        visible = [_box_in_view(box, camera) for box in boxes]
        culled = [index for index in order if not visible[index]]
        order = [index for index in order if visible[index]]
        position = camera.world_from_camera()[:3, 3]
        order.sort(key=lambda index: _box_distance(boxes[index], position))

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
    return RenderPlan(scene=scene, camera=camera, passes=passes, lights=lights,
                      world_color=world_color, albedo=albedo, everything=everything,
                      needs_geometry=everything or bool(GEOMETRY_PASSES & set(passes)),
                      order=order, culled=culled, boxes=boxes, shadowed=shadowed,
                      unshadowed=unshadowed, skipped_lights=skipped,
                      deformed=deformed, rigid=[i for i in range(count) if i not in deformed],
                      tile_rows=int(tile_rows))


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


class Render:
    """Execute a plan tile by tile: :meth:`step` traces one tile, :meth:`run` all of them.

    ``stats`` (counts of each ray kind):

    - ``camera_rays``; ``instance_tests`` (camera ray × instance pairs actually intersected)
      against ``instance_tests_without_culling`` (rays × all instances);
    - ``geometry_evaluations``: hits whose normal/uv/error were computed (at least the pixels hit,
      more where a farther instance was hit first);
    - ``inversion_tests``: ray × instance pairs (camera and shadow) of deformed instances, the
      curved-ray march; every other test is a straight ray in the instance's frame;
    - ``shadow_rays`` (any-hit queries traced), ``shadow_rays_skipped`` (hit pixels × shadowing
      lights not traced because the light cannot reach them), ``shadow_instance_tests``;
    - ``seconds``, and ``seconds_camera`` / ``seconds_shading``.
    """

    def __init__(self, plan):
        self.plan = plan
        width, height = plan.size
        self.tiles = [(start, min(start + plan.tile_rows, height))
                      for start in range(0, height, plan.tile_rows)] if plan.passes else []
        self.next_tile = 0
        self._deformed = frozenset(plan.deformed)
        self.stats = dict(camera_rays=0, instance_tests=0, instance_tests_without_culling=0,
                          geometry_evaluations=0, inversion_tests=0, pixels_hit=0,
                          shadow_rays=0,
                          shadow_rays_skipped=0, shadow_instance_tests=0, seconds=0.0,
                          seconds_camera=0.0, seconds_shading=0.0)
        self._images = {}
        for name in plan.passes:
            shape, fill, dtype = _PASS_LAYOUT[name]
            self._images[name] = np.full((height, width, *shape), fill, dtype=dtype)

    @property
    def done(self):
        return self.next_tile >= len(self.tiles)

    @property
    def progress(self):
        return 1.0 if not self.tiles else self.next_tile / len(self.tiles)

    def step(self):
        """Trace the next tile; returns the fraction done afterwards."""
        if self.done:
            return 1.0
        start, stop = self.tiles[self.next_tile]
        began = time.perf_counter()
        self._trace_tile(start, stop)
        self.stats["seconds"] += time.perf_counter() - began
        self.next_tile += 1
        return self.progress

    def run(self, progress=None):
        """Trace every tile and return the :class:`RenderResult`.

        ``progress(fraction)`` is called after each tile; when it returns False the render stops
        with :class:`RenderCancelled` and no result (so nothing half-done can be written).
        """
        while not self.done:
            fraction = self.step()
            if progress is not None and progress(fraction) is False:
                raise RenderCancelled(f"cancelled at {fraction:.0%}")
        return self.result()

    def result(self):
        if not self.done:
            raise RenderCancelled("the render is not finished")
        return RenderResult(passes=dict(self._images), stats=dict(self.stats), plan=self.plan)

    # -- tracing -------------------------------------------------------------------------------
    def _trace_tile(self, start, stop):
        plan, stats = self.plan, self.stats
        width = plan.size[0]
        began = time.perf_counter()
        rays = plan.camera.rays(np.arange(start, stop))
        count = len(rays)
        stats["camera_rays"] += count
        stats["instance_tests_without_culling"] += count * len(plan.scene.instances)
        best = Hits.misses(count)
        for index in plan.order:
            instance = plan.scene.instances[index]
            t_max = np.minimum(rays.t_max, best.t)
            if plan.everything:
                rows = np.flatnonzero(rays.t_min < t_max)
            else:
                rows = np.flatnonzero(_crosses_box(rays.origins, rays.directions, rays.t_min,
                                                   t_max, plan.boxes[index]))
            if rows.size == 0:
                continue
            stats["instance_tests"] += rows.size
            if index in self._deformed:
                stats["inversion_tests"] += rows.size
            sub = Rays._trusted(rays.origins[rows], rays.directions[rows], rays.t_min[rows],
                                t_max[rows])
            if plan.needs_geometry:
                hits = instance.intersect(sub)
                stats["geometry_evaluations"] += int(hits.hit.sum())
                closer = hits.t < best.t[rows]
                target = rows[closer]
                for name in ("t", "point", "normal", "uv", "error", "part"):
                    getattr(best, name)[target] = getattr(hits, name)[closer]
            else:
                t = nearest_t(instance, sub)
                closer = t < best.t[rows]
                target = rows[closer]
                best.t[target] = t[closer]
            best.instance[target] = index
        hit = np.isfinite(best.t)
        stats["pixels_hit"] += int(hit.sum())
        stats["seconds_camera"] += time.perf_counter() - began

        images, tile = self._images, slice(start, stop)
        shape = (stop - start, width)
        if "depth" in images:
            images["depth"][tile] = best.t.reshape(shape)
        if "normal" in images:
            images["normal"][tile] = best.normal.reshape(*shape, 3)
        if "index" in images:
            images["index"][tile] = best.instance.reshape(shape)
        if "uv" in images:
            images["uv"][tile] = best.uv.reshape(*shape, 2)
        if "shaded" in images:
            began = time.perf_counter()
            images["shaded"][tile] = self._shade(rays, best, hit).reshape(*shape, 3)
            stats["seconds_shading"] += time.perf_counter() - began

    def _shade(self, rays, best, hit):
        plan, stats = self.plan, self.stats
        color = np.broadcast_to(plan.world_color, (len(rays), 3)).copy()
        rows = np.flatnonzero(hit)
        if rows.size == 0:
            return color
        points, normals = best.point[rows], best.normal[rows]
        # Shade the side the camera sees: geometric normals are never flipped toward the ray.
        facing = np.einsum("ij,ij->i", normals, rays.directions[rows]) > 0.0
        normals = np.where(facing[:, None], -normals, normals)
        # Secondary-ray origin: off the surface by the hit's error bound along the normal, so the
        # exact surface (within `error` of the point) lies behind it.
        origins = points + best.error[rows][:, None] * normals
        irradiance = np.zeros((rows.size, 3))
        # The naive baseline traces a shadow ray from every hit pixel toward every light and only
        # then decides what it needs; the plan traces only where the light reaches.
        considered = range(len(plan.lights)) if plan.everything else plan.shadowed + plan.unshadowed
        for index in considered:
            light = plan.lights[index]
            light_irradiance, to_light, lit = light.illumination(origins, normals)
            if plan.everything or index in plan.shadowed:
                trace = np.ones(rows.size, bool) if plan.everything else lit
                stats["shadow_rays_skipped"] += int(rows.size - trace.sum())
                traced = np.flatnonzero(trace)
                if traced.size:
                    shadow = Rays._trusted(origins[traced], to_light[traced],
                                           np.zeros(traced.size),
                                           np.full(traced.size, np.inf if light.kind == "SUN"
                                                   else 1.0))
                    stats["shadow_rays"] += traced.size
                    blocked = np.zeros(rows.size, bool)
                    blocked[traced] = self._occluded(shadow)
                    if index in plan.shadowed:
                        lit = lit & ~blocked
            if index in plan.shadowed or index in plan.unshadowed:
                irradiance += np.where(lit[:, None], light_irradiance, 0.0)
        albedo = plan.albedo[best.instance[rows]]
        color[rows] = albedo / np.pi * irradiance + albedo * plan.world_color
        return color

    def _occluded(self, rays):
        plan = self.plan
        blocked = np.zeros(len(rays), bool)
        # Every instance can cast a shadow, also those culled from the camera's view.
        for index in range(len(plan.scene.instances)):
            open_rows = np.flatnonzero(~blocked)
            if open_rows.size == 0:
                break
            if not plan.everything:
                crossing = _crosses_box(rays.origins[open_rows], rays.directions[open_rows],
                                        rays.t_min[open_rows], rays.t_max[open_rows],
                                        plan.boxes[index])
                open_rows = open_rows[crossing]
                if open_rows.size == 0:
                    continue
            self.stats["shadow_instance_tests"] += open_rows.size
            if index in self._deformed:
                self.stats["inversion_tests"] += open_rows.size
            blocked[open_rows] = plan.scene.instances[index].occluded(rays.subset(open_rows))
        return blocked


def render(plan, progress=None):
    """Run a plan to the end (see :meth:`Render.run`)."""
    return Render(plan).run(progress)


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


def needs_inversion(surface):
    """Whether ``surface`` (an instance, possibly nested) is deformed: a curved-ray march.

    True for a ``core.DeformedSurface`` with at least one deformation, also when placed by
    (nested) ``Instance`` s; False for rigid (affine) placements of any surface.
    """
    while isinstance(surface, Instance):
        surface = surface.surface
    return isinstance(surface, DeformedSurface) and bool(surface.deformations)


def _widened(box):
    lo, hi = (np.asarray(corner, dtype=np.float64) for corner in box)
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        return np.full(3, -np.inf), np.full(3, np.inf)
    pad = gamma(BOUNDS_ROUNDINGS) * np.maximum(np.abs(lo), np.abs(hi))
    return lo - pad, hi + pad


def _crosses_box(origins, directions, t_min, t_max, box):
    """(N,) bool: whether each ray's segment [t_min, t_max) meets the closed box (slab test).

    Infinite boxes are crossed by every ray. Where a direction component is zero the slab is
    either the whole line or nothing; NaNs from 0·∞ are ignored by fmin/fmax (conservative).
    """
    lo, hi = box
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        return t_min < t_max
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = 1.0 / directions
        t0 = (lo - origins) * inverse
        t1 = (hi - origins) * inverse
    near = np.fmax.reduce(np.fmin(t0, t1), axis=1)
    far = np.fmin.reduce(np.fmax(t0, t1), axis=1)
    near = np.fmax(near, t_min)
    far = np.fmin(far, t_max)
    return (near <= far) & (t_min < t_max)


def _box_in_view(box, camera):
    """False only when the box is certainly outside the camera's view volume."""
    lo, hi = box
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        return True
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    camera_from_world = np.linalg.inv(camera.world_from_camera())
    local = corners @ camera_from_world[:3, :3].T + camera_from_world[:3, 3]
    depth = -local[:, 2]
    x_min, x_max, y_min, y_max = camera.view_plane()
    if (depth < camera.clip_start).all() or (depth >= camera.clip_end).all():
        return False
    scale = depth if camera.is_perspective else np.ones_like(depth)
    # Each side plane: all corners beyond it → outside. (A perspective plane through the eye
    # is x = x_max·depth; points behind the eye satisfy the same linear inequalities.)
    if (local[:, 0] > x_max * scale).all() or (local[:, 0] < x_min * scale).all():
        return False
    if (local[:, 1] > y_max * scale).all() or (local[:, 1] < y_min * scale).all():
        return False
    return True


def _box_distance(box, position):
    lo, hi = box
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        return np.inf  # unbounded instances last: the others shrink their rays' range first
    return float(np.linalg.norm(np.clip(position, lo, hi) - position))
