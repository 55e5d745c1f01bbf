"""Blender's Simple Deform modifier (Twist, Bend, Taper, Stretch) as an analytic map D(p).

The formulas follow Blender's MOD_simpledeform.cc (read, not copied), so that D applied to the
undeformed preview mesh's vertices gives Blender's evaluated vertices to float32 precision:

1. Points are taken into the *deform frame*: the origin object's local frame when an origin is
   set (q = origin⁻¹ · object · p), else the object's local frame.
2. Lock axes (Twist, Taper, Stretch only; never the deform axis) clamp the coordinate to 0 and
   keep the clamped amount ``dcut``, which is added back after the deformation.
3. The limit axis (the deform axis; for Bend the axis the angle runs along: Z for deform axis X
   and Y, X for Z) is clamped to [L0, L1] = lower + (upper − lower)·limits, with lower/upper
   the extent of the *input mesh's vertices* along it; the clamped amount is ``dcut`` again.
   The factor (angle or factor) is divided by max(FLT_EPSILON, L1 − L0).
4. Twist/Taper/Stretch work in a cyclic relabelling (x', y', z') with z' the deform axis:
   Twist rotates (x', y') by θ = k·z'; Taper scales them by 1 + k·z'; Stretch by
   k·z'² − k + 1 and z' by 1 + k. Bend rotates the (a, r) plane (a the limit axis, r the
   remaining one) about the centre (a, r) = (0, 1/k) by θ = k·a; beyond the limits it continues
   along the tangent.

``preimages`` inverts D in closed form: Twist/Taper/Stretch have one preimage (where the 2×2
cross-section map and the stretch slope are regular); Bend has several candidates (both tails,
and the bent part at each angle θ + nπ within the limits), each exact where valid, NaN elsewhere.
D is not injective where a bend's tails overlap or its angle exceeds 2π, or where taper/stretch
scale the cross-section through zero; there the candidates list every preimage.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..affine import Affine
from ..tolerances import (
    BLENDER_BEND_EPS,
    BLENDER_FLT_EPSILON,
    DEFORM_BEND_MAX_TURNS,
    DEFORM_BOX_ROUNDINGS,
    DEFORM_SINGULAR,
    DEFORM_TWIST_MAX_TURNS,
    gamma,
)

MODES = ("TWIST", "BEND", "TAPER", "STRETCH")
AXES = ("X", "Y", "Z")

#: Bend's (a, r, w) axis indices per deform axis: a carries the angle (and the limits), r is
#: bent around the centre, w (the deform axis) is unchanged.
_BEND_AXES = {0: (2, 1, 0), 1: (2, 0, 1), 2: (0, 1, 2)}


def _box_corners(lo, hi):
    """The 8 corners (8, 3) of the box [lo, hi]."""
    return np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])],
        dtype=np.float64,
    )


def _quarter_turns(theta_lo, theta_hi, phase=0.0):
    """The angles θ in [θ_lo, θ_hi] with θ + phase a multiple of π/2, (n,) float.

    The first four at most: four consecutive ones already give every direction ±x, ±y.
    """
    quarter = 0.5 * np.pi
    first = np.ceil((theta_lo + phase) / quarter)
    count = int(min(4.0, np.floor((theta_hi + phase) / quarter) - first + 1.0))
    return (first + np.arange(max(count, 0))) * quarter - phase


def _cyclic(axis):
    """(x', y', z') indices of the relabelling with z' the deform axis."""
    return ((axis + 1) % 3, (axis + 2) % 3, axis)


def _checked_factor(mode, factor):
    """A Simple Deform's factor, checked.

    A bend's preimage count grows with its angle (about angle/π candidates per point):
    beyond DEFORM_BEND_MAX_TURNS the work is refused, not approximated. A twist's angle
    is rounded to about |angle|·2⁻⁵³ rad: beyond DEFORM_TWIST_MAX_TURNS the map is
    refused rather than evaluated as noise.

    Parameters
    ----------
    mode : str
        One of ``MODES``.
    factor : float

    Returns
    -------
    float

    Raises
    ------
    ValueError
        For a non-finite factor, or an angle beyond its mode's limit.
    """
    from ..validation import _real

    value = _real("factor", factor, "a finite number")
    if not np.isfinite(value):
        raise ValueError(f"factor must be finite, got {factor!r}")
    turns = {"BEND": DEFORM_BEND_MAX_TURNS, "TWIST": DEFORM_TWIST_MAX_TURNS}.get(mode)
    if turns is not None and abs(value) > 2.0 * np.pi * turns:
        raise ValueError(
            f"factor (the {mode.lower()} angle) must be at most {turns} turns "
            f"({2.0 * np.pi * turns:.6g} rad) in magnitude, "
            f"got {value!r}"
        )
    return value


def _checked_range(extent, limits):
    """A Simple Deform's extent and limits, checked; the lower limit clamped as Blender does.

    Parameters
    ----------
    extent : (float, float)
        (lower, upper) along the limit axis.
    limits : (float, float)
        Fractions of the extent.

    Returns
    -------
    extent : (float, float)
    limits : (float, float)
        The lower limit clamped to [0, 1] and to at most the upper one.

    Raises
    ------
    ValueError
        For non-finite values or an extent with lower > upper.
    """
    lower, upper = (float(value) for value in extent)
    if not (np.isfinite(lower) and np.isfinite(upper)) or lower > upper:
        raise ValueError(f"extent must be finite with lower <= upper, got {extent!r}")
    limit_lo, limit_hi = (float(value) for value in limits)
    if not (np.isfinite(limit_lo) and np.isfinite(limit_hi)):
        raise ValueError(f"limits must be finite, got {limits!r}")
    limit_lo = min(max(limit_lo, 0.0), 1.0)
    limit_lo = min(limit_lo, limit_hi)
    return (lower, upper), (limit_lo, limit_hi)


class SimpleDeform:
    """One Simple Deform modifier, as a map of object-local points.

    Parameters
    ----------
    mode : {'TWIST', 'BEND', 'TAPER', 'STRETCH'}
    axis : {'X', 'Y', 'Z'}
        Blender's ``deform_axis``.
    factor : float
        ``angle`` (radians) for Twist and Bend, ``factor`` for Taper and Stretch.
    extent : (float, float)
        (lower, upper): the extent of the modifier's input vertices along the limit axis in
        the deform frame; see :meth:`extent_of`.
    limits : (float, float)
        Blender's ``limits``, fractions of the extent (lower is clamped to [0, 1] and to at most
        upper, as Blender does).
    lock : (bool, bool, bool)
        ``lock_x``, ``lock_y``, ``lock_z`` (ignored for Bend and for the deform axis).
    origin : (4, 4) float or Affine, optional
        deform_frame_from_local, i.e. ``origin.matrix_world⁻¹ @ object.matrix_world``.

    Raises
    ------
    ValueError
        On an unknown mode or axis, non-finite numbers, an extent with lower > upper, a Bend
        whose ``factor`` exceeds ``DEFORM_BEND_MAX_TURNS`` turns in magnitude (a bend of θ rad
        gives each point about θ/π preimages to follow) or a Twist beyond
        ``DEFORM_TWIST_MAX_TURNS`` turns (its angle's rounding would exceed the deformed
        family's tolerance); see ``core.tolerances``.
    """

    def __init__(
        self,
        mode: str,
        axis: str,
        factor: float,
        extent: tuple[float, float],
        limits: tuple[float, float] = (0.0, 1.0),
        lock: tuple[bool, bool, bool] = (False, False, False),
        origin: ArrayLike | Affine | None = None,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        if axis not in AXES:
            raise ValueError(f"axis must be one of X, Y, Z, got {axis!r}")
        self.mode, self.axis = mode, axis
        self.factor = _checked_factor(mode, factor)
        (lower, upper), (limit_lo, limit_hi) = _checked_range(extent, limits)
        self.limits = (limit_lo, limit_hi)
        self.extent = (lower, upper)
        self.lock = tuple(bool(flag) for flag in lock)
        if len(self.lock) != 3:
            raise ValueError(f"lock must have 3 flags, got {lock!r}")
        self.frame = (
            None if origin is None else origin if isinstance(origin, Affine) else Affine(origin)
        )

        axis_index = AXES.index(axis)
        if mode == "BEND":
            self._a, self._r, self._w = _BEND_AXES[axis_index]
            self.limit_axis = self._a
            self._locked = np.zeros(3, dtype=bool)
        else:
            self._perm = _cyclic(axis_index)
            self.limit_axis = axis_index
            locked = [self.lock[i] and i != axis_index for i in range(3)]
            self._locked = np.array([locked[i] for i in self._perm])  # in (x', y', z') order
        self.bounds_lo = lower + (upper - lower) * limit_lo
        self.bounds_hi = lower + (upper - lower) * limit_hi
        self.k = self.factor / max(BLENDER_FLT_EPSILON, self.bounds_hi - self.bounds_lo)
        #: Blender leaves the mesh unchanged for a bend of (normalised) factor below BEND_EPS.
        self.is_identity = mode == "BEND" and abs(self.k) < BLENDER_BEND_EPS

    def __repr__(self):
        return (
            f"SimpleDeform({self.mode!r}, {self.axis!r}, factor={self.factor!r}, "
            f"extent={self.extent!r}, limits={self.limits!r}, lock={self.lock!r})"
        )

    # -- frames --------------------------------------------------------------------------------
    @staticmethod
    def extent_of(
        vertices: ArrayLike, limit_axis: int, origin: ArrayLike | Affine | None = None
    ) -> tuple[float, float]:
        """The extent of input vertices along the limit axis, in the deform frame.

        Parameters
        ----------
        vertices : (N, 3) float
            The modifier's input vertices, object-local.
        limit_axis : int
            Index of the limit axis (:meth:`limit_axis_of`).
        origin : (4, 4) float or Affine, optional
            deform_frame_from_local (see the class); None: the object's local frame.

        Returns
        -------
        lower, upper : float
            The smallest and largest coordinate along ``limit_axis``.
        """
        vertices = np.asarray(vertices, dtype=np.float64)
        if origin is not None:
            origin = origin if isinstance(origin, Affine) else Affine(origin)
            vertices = origin.apply_points(vertices)
        values = vertices[:, limit_axis]
        return float(values.min()), float(values.max())

    @staticmethod
    def limit_axis_of(mode: str, axis: str) -> int:
        """The index of the axis Blender measures the limits along.

        Parameters
        ----------
        mode : {'TWIST', 'BEND', 'TAPER', 'STRETCH'}
        axis : {'X', 'Y', 'Z'}
            Blender's ``deform_axis``.

        Returns
        -------
        int
            The deform axis, except for Bend: Z for deform axis X and Y, X for Z.
        """
        index = AXES.index(axis)
        if mode == "BEND":
            return _BEND_AXES[index][0]
        return index

    def _to_frame(self, points):
        return points if self.frame is None else self.frame.apply_points(points)

    def _from_frame(self, points):
        return points if self.frame is None else self.frame.inverse().apply_points(points)

    def _frame_linear(self):
        return np.eye(3) if self.frame is None else self.frame.linear

    # -- the map -------------------------------------------------------------------------------
    def apply(self, points: ArrayLike) -> np.ndarray:
        """The deformed points D(p).

        Parameters
        ----------
        points : (N, 3) float
            Object-local points.

        Returns
        -------
        (N, 3) float
            Their images, object-local.
        """
        points = np.asarray(points, dtype=np.float64)
        if self.is_identity:
            return points.copy()
        q = self._to_frame(points)
        out = self._bend(q)[0] if self.mode == "BEND" else self._cyclic_map(q)[0]
        return self._from_frame(out)

    def jacobian(self, points: ArrayLike) -> np.ndarray:
        """The Jacobian ∂D/∂p (one-sided at the limits).

        Parameters
        ----------
        points : (N, 3) float
            Object-local points.

        Returns
        -------
        (N, 3, 3) float
            ∂D/∂p at each point, object-local.
        """
        points = np.asarray(points, dtype=np.float64)
        if self.is_identity:
            return np.broadcast_to(np.eye(3), (points.shape[0], 3, 3)).copy()
        q = self._to_frame(points)
        jac = self._bend(q)[1] if self.mode == "BEND" else self._cyclic_map(q)[1]
        linear = self._frame_linear()
        return np.linalg.inv(linear) @ jac @ linear

    def preimages(self, points: ArrayLike) -> np.ndarray:
        """Every p with D(p) = x.

        Parameters
        ----------
        points : (N, 3) float
            Deformed object-local points x.

        Returns
        -------
        (N, K, 3) float
            The K candidates of each point (K = 1 except for Bend), NaN rows where a candidate
            fails.
        """
        points = np.asarray(points, dtype=np.float64)
        if self.is_identity:
            return points[:, None, :].copy()
        q = self._to_frame(points)
        cands = self._bend_inverse(q) if self.mode == "BEND" else self._cyclic_inverse(q)[:, None]
        count, k = cands.shape[:2]
        flat = self._from_frame(cands.reshape(-1, 3))
        return flat.reshape(count, k, 3)

    def image_bounds(self, lo: ArrayLike, hi: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """A box containing D(B) for the box B = [lo, hi] of object-local points.

        Exact up to rounding (not sampled): each mode's image of a box is extreme at the
        images of finitely many points of B, which are mapped and boxed.

        1. B is taken into the deform frame (the box of its mapped corners contains it).
        2. Along the limit axis the map is piecewise smooth with kinks at the limits: the
           candidate coordinates are B's ends and the limits inside B. Bend and Twist rotate
           by θ = k·(clamped coordinate): for fixed θ the image is affine in the other
           coordinates, so its extremes lie at B's corners; over θ a corner's image is
           ρ·(cos, sin)(θ + φ), extreme at the range's ends or where θ + φ is a multiple of
           π/2 (for Bend φ = 0: the rotation is about the bend centre, the radius enters
           linearly). Taper scales linearly in the coordinate, Stretch quadratically (extreme
           also at 0).
        3. The images' box is widened by ``DEFORM_BOX_ROUNDINGS`` roundings of the largest
           term of the map, and taken back to the object frame.

        Parameters
        ----------
        lo, hi : (3,) float

        Returns
        -------
        lo, hi : (3,) float
        """
        lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        if self.is_identity:
            return lo.copy(), hi.copy()
        # 1. The box in the deform frame.
        frame_points = self._to_frame(_box_corners(lo, hi))
        flo, fhi = frame_points.min(axis=0), frame_points.max(axis=0)
        # 2. Candidate coordinates per axis, then the per-corner angles of a rotation.
        axis = self.limit_axis
        values = [[flo[i], fhi[i]] for i in range(3)]
        along = values[axis]
        for limit in (self.bounds_lo, self.bounds_hi):
            if flo[axis] < limit < fhi[axis]:
                along.append(limit)
        c_lo = min(max(flo[axis], self.bounds_lo), self.bounds_hi)
        c_hi = min(max(fhi[axis], self.bounds_lo), self.bounds_hi)
        k = self.k
        theta_lo, theta_hi = sorted((k * c_lo, k * c_hi))
        if self.mode == "BEND":
            along.extend(_quarter_turns(theta_lo, theta_hi) / k)
        elif self.mode == "STRETCH" and c_lo < 0.0 < c_hi:
            along.append(0.0)
        grid = np.stack(np.meshgrid(*values, indexing="ij"), axis=-1).reshape(-1, 3)
        if self.mode == "TWIST":
            extra = self._twist_extremes(values, theta_lo, theta_hi)
            if extra:
                grid = np.concatenate([grid, np.array(extra)])
        images = self._bend(grid)[0] if self.mode == "BEND" else self._cyclic_map(grid)[0]
        pad = gamma(DEFORM_BOX_ROUNDINGS) * self._map_scale(grid, images)
        box_lo, box_hi = images.min(axis=0) - pad, images.max(axis=0) + pad
        # 3. Back to the object frame.
        if self.frame is None:
            return box_lo, box_hi
        back = self._from_frame(_box_corners(box_lo, box_hi))
        return back.min(axis=0), back.max(axis=0)

    def _twist_extremes(self, values, theta_lo, theta_hi):
        """The points of a box where a twist's image may be extreme besides its corners.

        A corner (x', y') at polar angle φ is extreme at θ + φ a multiple of π/2.

        Parameters
        ----------
        values : list of 3 lists of float
            The candidate coordinates per axis, in the deform frame.
        theta_lo, theta_hi : float
            The range of the twist's angle over the box.

        Returns
        -------
        list of (3,) float
            The corners' positions along the deform axis where θ + φ is a multiple of π/2.
        """
        k = self.k
        perm = list(self._perm)
        extra = []
        for x_value in values[perm[0]]:
            for y_value in values[perm[1]]:
                # (a locked coordinate is not rotated: its part of the corner is 0)
                phase = np.arctan2(
                    0.0 if self._locked[1] else y_value, 0.0 if self._locked[0] else x_value
                )
                for theta in _quarter_turns(theta_lo, theta_hi, phase):
                    point = np.empty(3)
                    point[perm[0]], point[perm[1]], point[perm[2]] = x_value, y_value, theta / k
                    extra.append(point)
        return extra

    def _map_scale(self, grid, images):
        """The largest term of the map over sampled points: the scale of its rounding.

        The points, their images, and a bend's terms 2·sin²(θ/2)/k and sin θ/k, which are at
        most 2/|k| but about |a| for a small θ (not the bend radius 1/k itself).

        Parameters
        ----------
        grid, images : (n, 3) float
            Points in the deform frame and their images.

        Returns
        -------
        float
        """
        scale = max(float(np.max(np.abs(images))), float(np.max(np.abs(grid))))
        if self.mode == "BEND":
            k = self.k
            theta = k * np.clip(grid[:, self.limit_axis], self.bounds_lo, self.bounds_hi)
            half = np.sin(0.5 * theta)
            scale += float(np.max((2.0 * half * half + np.abs(np.sin(theta))) / abs(k)))
        return scale

    def region(self, points: ArrayLike) -> np.ndarray:
        """Which side of the limits local points lie on.

        D is smooth inside each region; its Jacobian jumps across the limit planes, so a chord of
        the curved ray must not straddle them (the march inserts the crossing point).

        Parameters
        ----------
        points : (N, 3) float
            Object-local points.

        Returns
        -------
        (N,) int
            −1 below the lower limit, 0 within, 1 above the upper limit.
        """
        points = np.asarray(points, dtype=np.float64)
        if self.is_identity:
            return np.zeros(points.shape[0], dtype=np.int64)
        a = self._to_frame(points)[:, self.limit_axis]
        return np.where(a < self.bounds_lo, -1, np.where(a > self.bounds_hi, 1, 0))

    # -- Twist, Taper, Stretch -----------------------------------------------------------------
    def _cross_section(self, cz):
        """(2, 2) linear map A(c_z) of (x', y') and dA/dc_z, both (N, 2, 2)."""
        k = self.k
        n = cz.shape[0]
        a = np.zeros((n, 2, 2))
        da = np.zeros((n, 2, 2))
        if self.mode == "TWIST":
            cos, sin = np.cos(k * cz), np.sin(k * cz)
            a[:, 0, 0], a[:, 0, 1], a[:, 1, 0], a[:, 1, 1] = cos, -sin, sin, cos
            da[:, 0, 0], da[:, 0, 1] = -k * sin, -k * cos
            da[:, 1, 0], da[:, 1, 1] = k * cos, -k * sin
        else:
            if self.mode == "TAPER":
                scale, slope = 1.0 + k * cz, np.full_like(cz, k)
            else:
                scale, slope = k * cz * cz - k + 1.0, 2.0 * k * cz
            a[:, 0, 0] = a[:, 1, 1] = scale
            da[:, 0, 0] = da[:, 1, 1] = slope
        return a, da

    def _z_scale(self):
        return 1.0 + self.k if self.mode == "STRETCH" else 1.0

    def _cyclic_map(self, q):
        perm = list(self._perm)
        r = q[:, perm]
        locked = self._locked
        c = r.copy()
        c[:, locked] = 0.0
        c[:, 2] = np.clip(r[:, 2], self.bounds_lo, self.bounds_hi)
        cut = r - c
        a, da = self._cross_section(c[:, 2])
        out = np.empty_like(r)
        out[:, :2] = np.einsum("nij,nj->ni", a, c[:, :2]) + cut[:, :2]
        out[:, 2] = c[:, 2] * self._z_scale() + cut[:, 2]
        # Jacobian in (x', y', z'): J_f · diag(m) + diag(1 − m), m = 1 where not clamped.
        inside = np.ones_like(r)
        inside[:, locked] = 0.0
        inside[:, 2] = (r[:, 2] >= self.bounds_lo) & (r[:, 2] <= self.bounds_hi)
        jf = np.zeros((r.shape[0], 3, 3))
        jf[:, :2, :2] = a
        jf[:, :2, 2] = np.einsum("nij,nj->ni", da, c[:, :2])
        jf[:, 2, 2] = self._z_scale()
        jac = jf * inside[:, None, :] + np.eye(3) * (1.0 - inside)[:, None, :]
        back = np.empty_like(out)
        back[:, perm] = out
        # Undo the relabelling: J_q = Pᵀ J P with P the permutation matrix.
        perm_matrix = np.eye(3)[perm]
        return back, perm_matrix.T @ jac @ perm_matrix

    def _cyclic_inverse(self, x):
        perm = list(self._perm)
        r = x[:, perm]
        lo, hi, s = self.bounds_lo, self.bounds_hi, self._z_scale()
        z = r[:, 2].copy()
        if s <= DEFORM_SINGULAR:
            z[:] = np.nan  # stretch folds z: no inverse
        elif s != 1.0:
            below, above = r[:, 2] < lo * s, r[:, 2] > hi * s
            z = np.where(
                below, r[:, 2] - lo * s + lo, np.where(above, r[:, 2] - hi * s + hi, r[:, 2] / s)
            )
        cz = np.clip(z, lo, hi)
        a, _ = self._cross_section(cz)
        m = a.copy()
        for column in (0, 1):
            if self._locked[column]:
                m[:, :, column] = np.eye(2)[:, column]
        det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            x0 = (m[:, 1, 1] * r[:, 0] - m[:, 0, 1] * r[:, 1]) / det
            x1 = (m[:, 0, 0] * r[:, 1] - m[:, 1, 0] * r[:, 0]) / det
        singular = ~(np.abs(det) > DEFORM_SINGULAR)
        result = np.stack([x0, x1, z], axis=1)
        result[singular] = np.nan
        back = np.empty_like(result)
        back[:, perm] = result
        return back

    # -- Bend ----------------------------------------------------------------------------------
    def _bend(self, q):
        ia, ir, iw = self._a, self._r, self._w
        k = self.k
        a, r = q[:, ia], q[:, ir]
        ca = np.clip(a, self.bounds_lo, self.bounds_hi)
        cut = a - ca
        theta = k * ca
        cos, sin = np.cos(theta), np.sin(theta)
        out = q.copy()
        # (1 − cos θ)/k as 2·sin²(θ/2)/k and −(r − 1/k)·sin θ as sin θ/k − r·sin θ: no
        # cancellation against the bend radius 1/k, which is far larger than the object for a
        # small angle or a small object (Blender's divisor is at least FLT_EPSILON).
        half = np.sin(0.5 * theta)
        out[:, ir] = r * cos + 2.0 * half * half / k + sin * cut
        out[:, ia] = sin / k - r * sin + cos * cut
        inside = (a >= self.bounds_lo) & (a <= self.bounds_hi)
        along = np.where(inside, 1.0 - k * r, 1.0)
        jac = np.zeros((q.shape[0], 3, 3))
        jac[:, ia, ia], jac[:, ir, ia] = cos * along, sin * along
        jac[:, ia, ir], jac[:, ir, ir] = -sin, cos
        jac[:, iw, iw] = 1.0
        return out, jac

    def _bend_inverse(self, x):
        """Candidates (N, K, 3) in the deform frame: lower tail, upper tail, bent part θ + nπ."""
        ia, ir = self._a, self._r
        k, lo, hi = self.k, self.bounds_lo, self.bounds_hi
        centre = 1.0 / k
        xa, xr = x[:, ia], x[:, ir]
        va, vr = xa, xr - centre  # relative to the bend centre
        cands = []

        def candidate(a_value, r_value, valid):
            p = x.copy()
            p[:, ia] = a_value
            p[:, ir] = r_value
            p[~valid] = np.nan
            cands.append(p)

        # Tails: v = R·e_r(θ_L) + cut·e_a(θ_L), e_r = (−sin, cos), e_a = (cos, sin) in (a, r);
        # r = R + 1/k and cut formed without cancelling 1/k (as in ``_bend``).
        for limit, sign in ((lo, -1.0), (hi, 1.0)):
            theta = k * limit
            cos, sin, half = np.cos(theta), np.sin(theta), np.sin(0.5 * theta)
            r_value = -xa * sin + xr * cos + 2.0 * half * half / k
            cut = xa * cos + xr * sin - sin / k
            candidate(limit + cut, r_value, sign * cut > 0.0)
        # Bent part: v = R·e_r(θ) with R = ±|v| and θ = k·a within the limits. Where R and 1/k
        # have opposite signs, r = R + 1/k cancels: r = (|v|² − 1/k²)/(R − 1/k) instead, with
        # |v|² − 1/k² = x_a² + x_r·(x_r − 2/k) (exact algebra, no cancellation of 1/k).
        rho = np.hypot(va, vr)
        theta_lo, theta_hi = sorted((k * lo, k * hi))
        for radial_sign in (1.0, -1.0):
            radial = radial_sign * rho
            if radial_sign * centre < 0.0:
                with np.errstate(divide="ignore", invalid="ignore"):
                    r_value = (xa * xa + xr * (xr - 2.0 * centre)) / (radial - centre)
            else:
                r_value = radial + centre
            base = np.arctan2(-radial_sign * va, radial_sign * vr)
            first = int(np.ceil((theta_lo - np.pi) / (2.0 * np.pi)))
            last = int(np.floor((theta_hi + np.pi) / (2.0 * np.pi)))
            for turn in range(first, last + 1):
                theta = base + 2.0 * np.pi * turn
                candidate(theta / k, r_value, (theta >= theta_lo) & (theta <= theta_hi))
        return np.stack(cands, axis=1)
