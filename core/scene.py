"""Surfaces placed in the world, and scenes of them."""

import numpy as np

from .affine import Affine
from .rays import Hits, Rays
from .tolerances import POINT_ROUNDINGS, TRANSFORM_ROUNDINGS, gamma


def _as_affine(matrix):
    return matrix if isinstance(matrix, Affine) else Affine(matrix)


class Instance:
    """A surface placed in the world by an affine ``world_from_local`` map.

    Rays are mapped into the local frame by ``local_from_world`` (computed once, never per ray);
    directions are mapped, not renormalised, so t is the same in both frames. Hit points are
    o + t·d of the world ray; normals are mapped by the inverse transpose.

    Parameters
    ----------
    surface : surface
        Any core surface in its local frame.
    matrix : (4, 4) float or Affine
        world_from_local.
    name : str
    """

    def __init__(self, surface, matrix=None, name=""):
        self.surface = surface
        self.world_from_local = Affine.identity() if matrix is None else _as_affine(matrix)
        self.local_from_world = self.world_from_local.inverse()
        self.name = str(name)

    def __repr__(self):
        return f"Instance({self.surface!r}, name={self.name!r})"

    def _local_rays(self, rays):
        return Rays._trusted(self.local_from_world.apply_points(rays.origins),
                             self.local_from_world.apply_vectors(rays.directions),
                             rays.t_min, rays.t_max)

    def occluded(self, rays):
        """(N,) bool: any hit in [t_min, t_max)."""
        return self.surface.occluded(self._local_rays(rays))

    def nearest_t(self, rays):
        """(N,) ray parameter of the nearest hit of world-space ``rays``, ``inf`` where none.

        The rays are mapped into the local frame once and t is unchanged by the map, so this is
        ``intersect(rays).t`` without any geometry where the surface has a ``nearest_t`` of its
        own (the implicit family, nested instances); other surfaces fall back to
        ``surface.intersect(...).t``.
        """
        local = self._local_rays(rays)
        query = getattr(self.surface, "nearest_t", None)
        return query(local) if query is not None else self.surface.intersect(local).t

    def intersect(self, rays):
        """Nearest hits of world-space ``rays``, in world space (see ``Hits``)."""
        local = self.surface.intersect(self._local_rays(rays))
        hits = Hits.misses(len(rays))
        rows = np.flatnonzero(local.hit)
        if rows.size == 0:
            return hits
        t = local.t[rows]
        origins, directions = rays.origins[rows], rays.directions[rows]
        hits.t[rows] = t
        hits.point[rows] = origins + t[:, None] * directions
        hits.normal[rows] = self.world_from_local.apply_normals(local.normal[rows])
        hits.uv[rows] = local.uv[rows]
        hits.part[rows] = local.part[rows]
        hits.instance[rows] = 0
        # Error: the local bound stretched by ‖M‖, plus the rounding of the ray's map into the
        # local frame (its image is a slightly perturbed ray) and of the world point itself.
        stretch = self.world_from_local.scale_bound()
        inverse_stretch = self.local_from_world.scale_bound()
        world_size = np.abs(origins).sum(axis=1) + np.abs(t) * np.abs(directions).sum(axis=1)
        local_size = (inverse_stretch * world_size
                      + np.abs(self.local_from_world.translation).sum())
        hits.error[rows] = (stretch * (local.error[rows] + gamma(TRANSFORM_ROUNDINGS) * local_size)
                            + gamma(POINT_ROUNDINGS) * world_size)
        return hits

    def bounds(self):
        """World-space axis-aligned bounds (the 8 mapped corners of the local bounds)."""
        lo, hi = self.surface.bounds()
        if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
            return np.full(3, -np.inf), np.full(3, np.inf)
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])
        mapped = self.world_from_local.apply_points(corners)
        return mapped.min(axis=0), mapped.max(axis=0)


class Scene:
    """A list of instances intersected together.

    ``Scene.intersect`` returns the nearest hit over all instances, with ``Hits.instance`` the
    index of the instance hit (−1 for a miss).
    """

    def __init__(self, instances=()):
        self.instances = list(instances)
        for index, instance in enumerate(self.instances):
            if not isinstance(instance, Instance):
                raise ValueError(f"instances[{index}] must be an Instance, got {type(instance).__name__}")

    def add(self, instance):
        if not isinstance(instance, Instance):
            raise ValueError(f"instance must be an Instance, got {type(instance).__name__}")
        self.instances.append(instance)
        return instance

    def __len__(self):
        return len(self.instances)

    def intersect(self, rays):
        """Nearest hit of each ray over all instances."""
        best = Hits.misses(len(rays))
        for index, instance in enumerate(self.instances):
            # Shrink t_max to the nearest hit so far: farther instances cannot win.
            limited = Rays._trusted(rays.origins, rays.directions, rays.t_min,
                                    np.minimum(rays.t_max, best.t))
            hits = instance.intersect(limited)
            closer = hits.t < best.t
            for field in ("t", "point", "normal", "uv", "error", "part"):
                getattr(best, field)[closer] = getattr(hits, field)[closer]
            best.instance[closer] = index
        return best

    def occluded(self, rays):
        """(N,) bool: any instance hit in range (stops testing rays already occluded)."""
        blocked = np.zeros(len(rays), dtype=bool)
        for instance in self.instances:
            open_rows = np.flatnonzero(~blocked)
            if open_rows.size == 0:
                break
            blocked[open_rows] = instance.occluded(rays.subset(open_rows))
        return blocked

    def bounds(self):
        if not self.instances:
            return np.full(3, np.inf), np.full(3, -np.inf)
        boxes = [instance.bounds() for instance in self.instances]
        return (np.min([lo for lo, _ in boxes], axis=0), np.max([hi for _, hi in boxes], axis=0))
