"""Ordinary triangle meshes as a ``core.Surface``: exact ray–triangle hits, watertight.

What the render engine turns a Blender mesh object into (its evaluated triangles, in the
object's frame), so that mixed scenes are traced through the same structures as the analytic
surfaces: a ``core.Instance`` places it, ``core.Scene`` finds the nearest hit over all of them.
Pure NumPy, like the rest of ``core``.
"""

import numpy as np

from .accel import BVH, widen_boxes
from .rays import Hits
from .surface import Surface
from .tolerances import ERROR_SAFETY, POINT_ROUNDINGS, VALUE_ROUNDINGS, gamma


class TriangleMesh(Surface):
    """A mesh of triangles (an ordinary Blender mesh): a ``core.Surface`` in its own frame.

    Each ray meets the triangles its hierarchy (``core.accel.BVH`` over the triangles' boxes)
    lets through, by the watertight ray–triangle test of Woop, Benthin and Wald (2013, JCGT 2(1),
    "Watertight Ray/Triangle Intersection"; PBRT-v4 §6.5.3) in float64: the vertices are moved
    to the ray's frame (origin at the ray's origin, the direction's largest axis as z, sheared
    onto it), and a pair hits where the three edge functions have one sign (zero included:
    edges and corners belong to the triangles). An edge shared by two triangles gets the same
    edge function with the same or the opposite sign in both, so a ray through it never falls
    between them. The nearest hit wins. Normals are the faces' own (the mesh's winding, as
    Blender's flat face normal), uv is NaN (no surface parameters), ``part`` the triangle.

    The hit's ``error`` bounds its distance along the ray to the exact plane of its triangle as
    the implicit family does for F(p) = n·(p − v0): the residual |F(p̃)| plus the rounding of
    its evaluation (``VALUE_ROUNDINGS``) and of p̃ itself (``POINT_ROUNDINGS``), divided by the
    cosine between ray and normal, times ``ERROR_SAFETY``.

    Parameters
    ----------
    vertices : (n, 3) float
    triangles : (m, 3) int
        Vertex indices of each triangle.

    Raises
    ------
    ValueError
        If a vertex is not finite, or a triangle indexes no vertex (the argument named).
    """

    def __init__(self, vertices, triangles):
        vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
        if not np.isfinite(vertices).all():
            raise ValueError("vertices must be finite")
        if triangles.size and (triangles.min() < 0 or triangles.max() >= len(vertices)):
            raise ValueError("triangles must index vertices")
        self.corners = vertices[triangles]  # (m, 3, 3)
        self.face_normal = np.cross(
            self.corners[:, 1] - self.corners[:, 0], self.corners[:, 2] - self.corners[:, 0]
        )
        # Degenerate triangles (no area) are never hit.
        self.keep = np.flatnonzero(np.linalg.norm(self.face_normal, axis=1) > 0.0)
        lo, hi = widen_boxes(
            self.corners.min(axis=1)[self.keep], self.corners.max(axis=1)[self.keep]
        )
        self.bvh = BVH(lo, hi) if self.keep.size else None
        self._lo = vertices.min(axis=0) if len(vertices) else np.zeros(3)
        self._hi = vertices.max(axis=0) if len(vertices) else np.zeros(3)

    def bounds(self):
        """(lo (3,), hi (3,)): the vertices' axis-aligned box (zeros for an empty mesh)."""
        return self._lo.copy(), self._hi.copy()

    def _pairs(self, rays, ray, triangle):
        """(inside, t) of (ray, triangle) pairs: the watertight test (class docstring)."""
        directions = rays.directions[ray]
        # Permute so that z is the direction's largest axis (x, y keep the handedness).
        kz = np.argmax(np.abs(directions), axis=1)
        kx = (kz + 1) % 3
        ky = (kx + 1) % 3
        rows = np.arange(ray.size)
        d = directions[rows, kz]
        flip = d < 0.0
        kx[flip], ky[flip] = ky[flip], kx[flip].copy()
        shear_x = directions[rows, kx] / d
        shear_y = directions[rows, ky] / d
        relative = self.corners[triangle] - rays.origins[ray][:, None, :]  # (P, 3 corners, 3)
        px = np.take_along_axis(relative, kx[:, None, None], axis=2)[..., 0]
        py = np.take_along_axis(relative, ky[:, None, None], axis=2)[..., 0]
        pz = np.take_along_axis(relative, kz[:, None, None], axis=2)[..., 0]
        # Shear onto the ray: each corner's (x, y) seen along the ray, the same for every
        # triangle that shares the corner.
        px -= shear_x[:, None] * pz
        py -= shear_y[:, None] * pz
        (ax, bx, cx), (ay, by, cy) = px.T, py.T
        # Edge functions (the same products for a shared edge, at most with their sign swapped).
        u = cx * by - cy * bx
        v = ax * cy - ay * cx
        w = bx * ay - by * ax
        same_sign = ((u >= 0.0) & (v >= 0.0) & (w >= 0.0)) | ((u <= 0.0) & (v <= 0.0) & (w <= 0.0))
        det = u + v + w
        with np.errstate(divide="ignore", invalid="ignore"):
            # Scaled hit distance over the determinant: z of the sheared frame is t·d_z.
            t = (u * pz[:, 0] + v * pz[:, 1] + w * pz[:, 2]) / (det * d)
        inside = same_sign & (det != 0.0) & (t >= rays.t_min[ray]) & (t < rays.t_max[ray])
        return inside, t

    def _intersect(self, rays, fields, stats):
        count = len(rays)
        best = Hits.misses(count)
        if self.bvh is None or count == 0:
            return best
        ray, slot, _ = self.bvh.candidates(rays.origins, rays.directions, rays.t_min, rays.t_max)
        triangle = self.keep[slot]
        inside, t = self._pairs(rays, ray, triangle)
        ray, triangle, t = ray[inside], triangle[inside], t[inside]
        if ray.size == 0:
            return best
        # The nearest pair of each ray: sort by (ray, t), keep each ray's first.
        order = np.lexsort((t, ray))
        first = order[np.flatnonzero(np.diff(ray[order], prepend=-1))]
        rows, triangle, t = ray[first], triangle[first], t[first]
        best.t[rows] = t
        best.instance[rows] = 0
        best.part[rows] = triangle
        if fields:
            normal = self.face_normal[triangle]
            unit = normal / np.linalg.norm(normal, axis=1)[:, None]
            point = rays.origins[rows] + t[:, None] * rays.directions[rows]
            if "point" in fields:
                best.point[rows] = point
            if "normal" in fields:
                best.normal[rows] = unit
            if "error" in fields:
                # Distance of the rounded point to the exact plane, then along the ray.
                v0 = self.corners[triangle, 0]
                residual = np.abs(np.einsum("ij,ij->i", unit, point - v0))
                size = np.abs(point).max(axis=1)
                plane = (
                    residual
                    + gamma(VALUE_ROUNDINGS) * (size + np.abs(v0).max(axis=1))
                    + gamma(POINT_ROUNDINGS) * size
                )
                direction = rays.directions[rows]
                cosine = np.abs(np.einsum("ij,ij->i", unit, direction)) / np.linalg.norm(
                    direction, axis=1
                )
                best.error[rows] = ERROR_SAFETY * plane / cosine
        return best
