"""``ParametricFormula``: a parametric surface P(u, v) = (fx, fy, fz) typed by the user.

The three coordinate formulas are read by the formula language (``core.formula``: its own
parser, never ``eval``) with the variables ``u``, ``v`` and shared named parameters. The
surface is an ordinary member of the parametric family (``core.parametric``): the same cell
grid with guaranteed bounds, the same seeded Newton intersection and the same adaptive
tessellation as the built-in surfaces. Only the hooks differ, and each comes from one
evaluation mode of the formulas' tree:

* ``_evaluate`` — P, ∂P/∂u and ∂P/∂v from forward-mode jets (``Formula.gradient``);
  ``mixed_partial`` and the hit error's normal curvature (``_ray_curvature``) from the second
  partials (``Formula.hessian``). No finite differences anywhere.
* ``_partial_bounds`` — bounds of ∂P/∂u, ∂P/∂v over a cell by interval forward mode
  (``Formula.interval_gradient``, outward rounded), on which the cells' boxes, spheres and slabs
  rest (``core.parametric.cells``). Where those bounds are infinite (a jump of ``floor`` or
  ``select``, an infinite slope at the edge of a hole such as ``sqrt(1 - u^2)``) the cell's
  bounds come from the enclosure of P itself (``Formula.interval``) clipped to ``bounds()``
  instead: still a proof, only looser.
* ``bounds`` — the union of the interval enclosures of P over a grid of cells.

NaN means "no surface here", as everywhere in the formula language: a point where any
coordinate is NaN (or overflows to ±inf) is a hole. Newton runs that reach one stop; a cell
whose centre lies in one is bounded by the enclosure of P over it (``_cell_enclosure``, used
by ``cells``) and split until its defined part is reached; no exception or NumPy warning
escapes. The limit is the deepest level of cells (see ``ParametricFormula``).

Seams: ``periodic_u`` / ``periodic_v`` say that the domain's opposite sides are glued. The
gluing is checked by evaluating P along the sides, and a u seam glued with v reversed, P(u₁, v)
= P(u₀, v₀ + v₁ − v) (a Möbius strip, the figure-8 Klein bottle), is recognised as *twisted*
(``twisted = (True, False)``, as ``core.parametric.Mobius`` and ``KleinBottle`` declare it).
"""

from __future__ import annotations

import numbers
import types
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..parametric.base import ParametricSurface, singular_mask
from ..tolerances import (
    PARAMETRIC_FORMULA_BOUNDS_CELLS,
    PARAMETRIC_FORMULA_BOUNDS_LEVELS,
    PARAMETRIC_FORMULA_BOUNDS_SAMPLES,
    SEAM_RELATIVE_DISTANCE,
    TINY_POSITIVE,
)
from .errors import FormulaError
from .formula import parse

if TYPE_CHECKING:
    from ..rays import Rays

#: The parameter names of a parametric formula, in the order the evaluators take them.
VARIABLES = ("u", "v")

#: Names of the three coordinate formulas in messages (``formulas[i] (fx)``).
_COORDINATES = ("fx", "fy", "fz")

#: Points compared along each domain side when checking a seam (as the tessellator probes).
_SEAM_PROBES = 17


def _check_domain(domain):
    """``domain`` as ((u0, u1), (v0, v1)) floats with finite u0 < u1, v0 < v1, or ValueError."""
    expected = "((u_min, u_max), (v_min, v_max)) of finite numbers with min < max"
    try:
        pairs = [tuple(pair) for pair in domain]
    except TypeError:
        raise ValueError(f"domain must be {expected}, got {domain!r}") from None
    if len(pairs) != 2 or any(len(pair) != 2 for pair in pairs):
        raise ValueError(f"domain must be {expected}, got {domain!r}")
    checked = []
    for name, pair in zip(VARIABLES, pairs, strict=True):
        values = []
        for value in pair:
            if (
                isinstance(value, (bool, np.bool_))
                or not isinstance(value, numbers.Real)
                or not np.isfinite(float(value))
            ):
                raise ValueError(f"domain of {name} must hold finite numbers, got {pair!r}")
            values.append(float(value))
        if not values[0] < values[1]:
            raise ValueError(f"domain of {name} must have {name}_min < {name}_max, got {pair!r}")
        checked.append(tuple(values))
    return tuple(checked)


def _check_flag(name, value):
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _parse_formulas(formulas, parameters):
    """The three coordinate texts parsed in (u, v) with ``parameters``: a tuple of Formula."""
    if isinstance(formulas, (str, bytes)) or not hasattr(formulas, "__len__"):
        raise ValueError(f"formulas must be three formula texts (fx, fy, fz), got {formulas!r}")
    formulas = tuple(formulas)
    if len(formulas) != 3:
        raise ValueError(f"formulas must be three formula texts (fx, fy, fz), got {len(formulas)}")
    parsed = []
    for i, (text, coordinate) in enumerate(zip(formulas, _COORDINATES, strict=True)):
        label = f"formulas[{i}] ({coordinate})"
        if not isinstance(text, str):
            raise ValueError(f"{label} must be a formula text, got {text!r}")
        try:
            parsed.append(parse(text, variables=VARIABLES, parameters=parameters))
        except FormulaError as error:
            # The same error (position, text, hint kept), naming the coordinate it came from.
            raise FormulaError(
                f"{label}: {error.reason}", error.position, error.text, error.hint
            ) from None
    return tuple(parsed)


class ParametricFormula(ParametricSurface):
    """The parametric surface P(u, v) = (fx(u, v), fy(u, v), fz(u, v)) over ``domain``.

    Rays of any length and distance are solved exactly rescaled (``core.extremes``); the surface
    itself is not (its values are the user's formulas): keep its coordinates within about 1e±20
    of unit size, or place a unit-size one with an ``Instance`` (at 1e±100 the squares of its
    normals leave float64).

    Parameters
    ----------
    formulas : (str, str, str)
        fx, fy, fz in the formula language (``core.formula``) of the variables ``u`` and ``v``
        and the names in ``parameters``. A text the language refuses raises
        :class:`~core.formula.FormulaError` (a ``ValueError``) naming the coordinate
        (``formulas[2] (fz): unknown name 'x' at column 5; ...``) with its 0-based
        ``position`` in that text.
    domain : ((float, float), (float, float))
        ((u_min, u_max), (v_min, v_max)), finite, min < max.
    parameters : Mapping of str to float, optional
        Named parameters shared by the three formulas, with finite values.
    periodic_u, periodic_v : bool
        Whether the sides u = u_min and u = u_max (v = v_min and v = v_max) are glued. Checked
        by evaluating P along them: a u seam glued with v reversed is a twisted seam
        (``twisted``); a v seam must be plain. ValueError when the sides do not match.
    residual_tolerance, max_iterations, seed_resolution
        The parametric family's accuracy choices (``ParametricSurface._set_accuracy``; the
        default grid is ``PARAMETRIC_SEED_RESOLUTION['formula']``).

    Attributes
    ----------
    formulas : (str, str, str)
        The texts as written.
    parameters : Mapping of str to float
        Read-only parameter values.
    domain, periodic, twisted
        As for every parametric surface.
    bounds_proven : bool
        Whether ``bounds()`` is a proof (interval enclosures everywhere) or, where interval
        evaluation stays infinite (a pole like 1/u, or ``sin(u)/u`` at 0), partly sampled; the
        surface beyond sampled bounds may then be missed by the intersector.

    Notes
    -----
    Holes: NaN (and ±inf) values of P are no surface. Every guaranteed cell bound is a bound
    of the defined values. A cell whose centre lies in a hole is bounded by the enclosure of
    P over it, with no slab and a full normal cone, and split (its Newton run cannot start
    there) down to ``PARAMETRIC_CELL_LEVELS``: a piece of surface inside a deepest-level cell
    whose centre is in the hole (a sliver at the rim, 1/32 of a seed cell wide) can still be
    missed, and is counted in ``NewtonStats.unresolved`` (and ``failures`` when the ray then
    misses; a ray with a farther hit reports that one). Jumps (``floor``, ``select``) and the
    infinite slope at a rim make cells loose: correct, but rays near them cost more Newton runs.
    """

    seed_kind = "formula"
    twisted = (False, False)

    def __init__(
        self,
        formulas: Sequence[str],
        domain: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 1.0), (0.0, 1.0)),
        parameters: Mapping[str, float] | None = None,
        *,
        periodic_u: bool = False,
        periodic_v: bool = False,
        residual_tolerance: float | None = None,
        max_iterations: int | None = None,
        seed_resolution: tuple[int, int] | None = None,
    ) -> None:
        domain = _check_domain(domain)
        periodic = (_check_flag("periodic_u", periodic_u), _check_flag("periodic_v", periodic_v))
        self._set_accuracy(residual_tolerance, max_iterations, seed_resolution)
        self._setup(_parse_formulas(formulas, parameters), domain, periodic)

    def _setup(self, parsed, domain, periodic):
        """Store the parsed formulas and derive bounds and seams (constructor's second half)."""
        self._formulas = parsed
        self.formulas = tuple(f.text for f in parsed)
        self.parameters = parsed[0].parameters
        self.domain = domain
        self._declared_periodic = periodic
        self._bounds, self.bounds_proven = self._enclose()
        self.periodic, self.twisted = self._seams(periodic)
        self._seed_cache = None

    def with_parameters(self, **values: float) -> ParametricFormula:
        """The same surface with some parameter values replaced (no re-parse).

        Parameters
        ----------
        **values : float
            New finite values of existing parameters.

        Returns
        -------
        ParametricFormula
            With the same domain, seam options and accuracy choices.
        """
        parsed = tuple(f.with_parameters(**values) for f in self._formulas)
        copy = object.__new__(type(self))
        copy._set_accuracy(self.residual_tolerance, self.max_iterations, self.seed_resolution)
        copy._setup(parsed, self.domain, self._declared_periodic)
        return copy

    def __getstate__(self):
        # Pickled for the render's worker processes (core.render.workers): the read-only
        # parameters travel as a plain dict (a mappingproxy cannot be pickled).
        state = dict(self.__dict__)
        state["parameters"] = dict(self.parameters)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state, parameters=types.MappingProxyType(state["parameters"]))

    def __repr__(self):
        return (
            f"ParametricFormula({self.formulas!r}, domain={self.domain!r}, "
            f"parameters={dict(self.parameters)!r}, periodic_u={self._declared_periodic[0]},"
            f" periodic_v={self._declared_periodic[1]})"
        )

    # -- evaluation ----------------------------------------------------------------------------
    def _values(self, u, v):
        """P at broadcast parameters, (..., 3); NaN rows wherever a coordinate is not finite."""
        point = np.stack([f.values(u, v) for f in self._formulas], axis=-1)
        hole = ~np.isfinite(point).all(axis=-1)
        point[hole] = np.nan
        return point

    def _evaluate(self, u, v, part=None):
        """(P, ∂P/∂u, ∂P/∂v), each (..., 3), by forward-mode jets; NaN rows in holes."""
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        jets = [f.gradient(u, v) for f in self._formulas]
        point = np.stack([value for value, _ in jets], axis=-1)
        p_u = np.stack([gradient[..., 0] for _, gradient in jets], axis=-1)
        p_v = np.stack([gradient[..., 1] for _, gradient in jets], axis=-1)
        hole = ~np.isfinite(point).all(axis=-1)
        if hole.any():
            point[hole] = p_u[hole] = p_v[hole] = np.nan
        return point, p_u, p_v

    def second_partials(
        self, u: ArrayLike, v: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P_uu, P_uv, P_vv), each (..., 3): exact second partials (``Formula.hessian``)."""
        u, v = np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))
        hessians = [f.hessian(u, v)[2] for f in self._formulas]
        return tuple(
            np.stack([h[..., i, j] for h in hessians], axis=-1) for i, j in ((0, 0), (0, 1), (1, 1))
        )

    def mixed_partial(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """∂²P/∂u∂v, (..., 3), exact (the limit normal on collapsed edges uses it)."""
        return self.second_partials(u, v)[1]

    def _ray_curvature(self, u, v, part, p_u, p_v, normal, unit):
        """n·∂²P[w, w] per hit, (M,), from the exact second partials.

        ``ParametricSurface._ray_curvature`` with the exact second partials instead of a
        difference of the first ones.

        w = (a, b) solves P_u·a + P_v·b = d̂ − (n·d̂)n in least squares, and
        ∂²P[w, w] = P_uu a² + 2 P_uv ab + P_vv b². Where the Gram matrix of the partials is
        singular, 0 (first order); where the value is not finite, inf.
        """
        guu = np.einsum("ij,ij->i", p_u, p_u)
        guv = np.einsum("ij,ij->i", p_u, p_v)
        gvv = np.einsum("ij,ij->i", p_v, p_v)
        bu = np.einsum("ij,ij->i", p_u, unit)
        bv = np.einsum("ij,ij->i", p_v, unit)
        det = guu * gvv - guv * guv
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            a = (gvv * bu - guv * bv) / det
            b = (guu * bv - guv * bu) / det
        ok = ~singular_mask(p_u, p_v) & np.isfinite(a) & np.isfinite(b)
        h = np.zeros(np.shape(u))
        if not ok.any():
            return h
        p_uu, p_uv, p_vv = self.second_partials(np.asarray(u)[ok], np.asarray(v)[ok])
        a, b = a[ok, None], b[ok, None]
        with np.errstate(invalid="ignore", over="ignore"):
            second = p_uu * (a * a) + p_uv * (2.0 * a * b) + p_vv * (b * b)
            value = np.einsum("ij,ij->i", normal[ok], second)
        h[ok] = np.where(np.isfinite(value), value, np.inf)
        return h

    # -- guaranteed bounds ----------------------------------------------------------------------
    def _enclosures(self, u0, u1, v0, v1):
        """Interval enclosure of P over cells, (lo (M, 3), hi (M, 3)), and an (M,) bool.

        The bool says that P is NaN throughout the cell (some coordinate's enclosure is empty).
        """
        lo, hi, empty = [], [], False
        for f in self._formulas:
            box = f.interval((u0, u1), (v0, v1))
            lo.append(box.lo)
            hi.append(box.hi)
            empty = empty | np.isnan(box.lo)
        return np.stack(lo, axis=-1), np.stack(hi, axis=-1), empty

    def _enclose(self):
        """(lo, hi) containing every defined point of P, and whether that is proven.

        Steps: enclose P over a grid of cells; split the cells whose enclosure is infinite,
        a few levels; bound what is still infinite by samples (not a proof).
        """
        (u_lo, u_hi), (v_lo, v_hi) = self.domain
        n = PARAMETRIC_FORMULA_BOUNDS_CELLS
        edges_u, edges_v = np.linspace(u_lo, u_hi, n + 1), np.linspace(v_lo, v_hi, n + 1)
        i, j = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n), indexing="ij"))
        u0, u1, v0, v1 = edges_u[i], edges_u[i + 1], edges_v[j], edges_v[j + 1]
        total_lo, total_hi = np.full(3, np.inf), np.full(3, -np.inf)
        for level in range(PARAMETRIC_FORMULA_BOUNDS_LEVELS + 1):
            lo, hi, empty = self._enclosures(u0, u1, v0, v1)
            finite = ~empty & np.isfinite(lo).all(axis=1) & np.isfinite(hi).all(axis=1)
            if finite.any():
                total_lo = np.minimum(total_lo, lo[finite].min(axis=0))
                total_hi = np.maximum(total_hi, hi[finite].max(axis=0))
            rest = ~empty & ~finite
            u0, u1, v0, v1 = u0[rest], u1[rest], v0[rest], v1[rest]
            if not rest.any() or level == PARAMETRIC_FORMULA_BOUNDS_LEVELS:
                break
            # Split the cells that stay infinite into four.
            um, vm = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
            u0, u1 = np.concatenate([u0, um, u0, um]), np.concatenate([um, u1, um, u1])
            v0, v1 = np.concatenate([v0, v0, vm, vm]), np.concatenate([vm, vm, v1, v1])
        proven = u0.size == 0
        if not proven:
            # Sample what interval evaluation could not bound.
            s = np.linspace(0.0, 1.0, PARAMETRIC_FORMULA_BOUNDS_SAMPLES)
            uu = (u0[:, None, None] + (u1 - u0)[:, None, None] * s[None, :, None]).ravel()
            vv = v0[:, None, None] + (v1 - v0)[:, None, None] * s[None, None, :]
            uu, vv = np.broadcast_arrays(uu.reshape(-1, s.size, 1), vv)
            points = self._values(uu.ravel(), vv.ravel())
            points = points[np.isfinite(points).all(axis=1)]
            if points.size:
                total_lo = np.minimum(total_lo, points.min(axis=0))
                total_hi = np.maximum(total_hi, points.max(axis=0))
        if not (np.isfinite(total_lo).all() and np.isfinite(total_hi).all()):
            raise ValueError(
                f"formulas: P(u, v) is undefined (NaN or infinite) over the whole "
                f"domain {self.domain!r}; there is no surface to show"
            )
        if (total_lo == total_hi).all():
            raise ValueError(
                f"formulas: P(u, v) is the single point {total_lo.tolist()} over "
                f"the whole domain; there is no surface to show"
            )
        return (total_lo, total_hi), proven

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned (lo (3,), hi (3,)) containing every defined point of the surface.

        Made of interval enclosures; see ``bounds_proven``.
        """
        lo, hi = self._bounds
        return lo.copy(), hi.copy()

    def _cell_enclosure(self, u0, u1, v0, v1, part=None):
        """Enclosure (lo (M, 3), hi (M, 3)) of the defined points of P over cells.

        Clipped to ``bounds()``; NaN rows where P is NaN throughout a cell (``cells`` bounds the
        cells whose centre lies in a hole by it).
        """
        lo, hi, empty = self._enclosures(u0, u1, v0, v1)
        total_lo, total_hi = self._bounds
        lo, hi = np.fmax(lo, total_lo), np.fmin(hi, total_hi)
        lo[empty], hi[empty] = np.nan, np.nan
        return lo, hi

    def _partial_bounds(self, u0, u1, v0, v1, part=None):
        """Bounds of ∂P/∂u and ∂P/∂v over cells, ((pu_lo, pu_hi), (pv_lo, pv_hi)), each (M, 3).

        From interval forward mode (``Formula.interval_gradient``): every existing partial at a
        point of the cell lies inside, and P(p) − P(q) ∈ Σ (p − q)·[bounds] for defined points
        p, q, which is what ``cells`` builds its box, sphere and slab on. Cells where those
        bounds are infinite get equivalent bounds from the enclosure E of P over the cell
        clipped to ``bounds()``: with c = P(centre) and r = max(E_hi − c, c − E_lo),
        ∂P/∂u ∈ [−r/h_u, r/h_u], ∂P/∂v ∈ [0, 0] (h_u the half width), so that the cells' box
        c ± r, sphere |r| and slab Σ|n_k| r_k still contain the piece (the normal cones from
        them are then wide, i.e. the rays grazing: conservative).
        """
        u0, u1, v0, v1 = (np.asarray(a, dtype=np.float64) for a in (u0, u1, v0, v1))
        pu_lo, pu_hi, pv_lo, pv_hi = (np.empty(u0.shape + (3,)) for _ in range(4))
        for k, f in enumerate(self._formulas):
            bounds = f.interval_gradient((u0, u1), (v0, v1))
            pu_lo[..., k], pu_hi[..., k] = bounds.lo[..., 0], bounds.hi[..., 0]
            pv_lo[..., k], pv_hi[..., k] = bounds.lo[..., 1], bounds.hi[..., 1]
        loose = ~(
            np.isfinite(pu_lo).all(axis=-1)
            & np.isfinite(pu_hi).all(axis=-1)
            & np.isfinite(pv_lo).all(axis=-1)
            & np.isfinite(pv_hi).all(axis=-1)
        )
        if loose.any():
            a0, a1, b0, b1 = u0[loose], u1[loose], v0[loose], v1[loose]
            lo, hi, _ = self._enclosures(a0, a1, b0, b1)
            total_lo, total_hi = self._bounds
            # fmax/fmin: an empty (NaN) enclosure takes the surface's bounds.
            lo, hi = np.fmax(lo, total_lo), np.fmin(hi, total_hi)
            centre = self._values(0.5 * (a0 + a1), 0.5 * (b0 + b1))
            reach = np.maximum(hi - centre, centre - lo)
            slope = reach / (0.5 * (a1 - a0))[:, None]
            pu_lo[loose], pu_hi[loose] = -slope, slope
            pv_lo[loose] = pv_hi[loose] = 0.0
        return (pu_lo, pu_hi), (pv_lo, pv_hi)

    # -- seams ----------------------------------------------------------------------------------
    def _seams(self, declared):
        """(periodic, twisted) pairs from the declared seams, checked along the sides."""
        periodic_u, periodic_v = declared
        (u0, u1), (v0, v1) = self.domain
        lo, hi = self._bounds
        same = SEAM_RELATIVE_DISTANCE * max(
            float(np.max(np.abs(np.concatenate([lo, hi])))), TINY_POSITIVE
        )
        s = np.linspace(0.0, 1.0, _SEAM_PROBES)
        u, v = u0 + (u1 - u0) * s, v0 + (v1 - v0) * s

        def close(a, b):
            # Both in a hole is the same (no surface either side).
            holes = np.isnan(a).any(axis=1) & np.isnan(b).any(axis=1)
            with np.errstate(invalid="ignore"):
                near = np.linalg.norm(a - b, axis=1) <= same
            return bool(np.all(near | holes))

        twisted_u = False
        if periodic_u:
            low, high = self._values(u0, v), self._values(u1, v)
            if not close(high, low):
                if not close(high, low[::-1]):
                    raise ValueError(
                        f"periodic_u is True but P(u_max, v) matches P(u_min, v) "
                        f"neither plainly nor with v reversed (domain of u "
                        f"{self.domain[0]!r})"
                    )
                twisted_u, periodic_u = True, False
        if periodic_v:
            low, high = self._values(u, v0), self._values(u, v1)
            if not close(high, low):
                raise ValueError(
                    f"periodic_v is True but P(u, v_max) does not match "
                    f"P(u, v_min) (domain of v {self.domain[1]!r}); a twisted "
                    f"seam is supported in u only: exchange u and v"
                )
        return (periodic_u, periodic_v), (twisted_u, False)

    def wrap(self, u: ArrayLike, v: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Canonical parameters of the same points: periodic parameters into [lo, hi).

        Across a twisted u seam each turn of u reflects v ↦ v_min + v_max − v.
        """
        if not self.twisted[0]:
            return super().wrap(u, v)
        (u_lo, u_hi), (v_lo, v_hi) = self.domain
        period = u_hi - u_lo
        u = np.asarray(u, dtype=np.float64)
        v = np.array(v, dtype=np.float64, copy=True)
        turns = np.floor((u - u_lo) / period)
        odd = np.mod(turns, 2.0) == 1.0
        v[odd] = v_lo + v_hi - v[odd]
        u = u - turns * period
        # mod of a tiny negative number rounds to the period itself: that is u_lo.
        u = np.where(u >= u_hi, u_lo, u)
        if self.periodic[1]:
            v = v_lo + np.mod(v - v_lo, v_hi - v_lo)
            v = np.where(v >= v_hi, v_lo, v)
        return u, v

    # -- queries: holes are no surface, never warnings -------------------------------------------
    def _intersect(self, rays, fields, stats):
        with np.errstate(all="ignore"):
            return super()._intersect(rays, fields, stats)

    def occluded(self, rays: Rays) -> np.ndarray:
        """(N,) bool: any hit in range (``Surface.occluded``), with floating-point warnings off."""
        with np.errstate(all="ignore"):
            return super().occluded(rays)

    def _cell_grid(self):
        with np.errstate(all="ignore"):
            return super()._cell_grid()


__all__ = ["ParametricFormula", "VARIABLES"]
