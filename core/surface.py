"""The one interface every surface follows: families, ``Instance`` and ``Scene`` alike.

PBRT-v4 gives every shape the same three queries (bounds, intersect, intersect-predicate); this is
that interface in arrays. A caller holding any ``Surface`` — a sphere, a Bézier patch set, a
twisted torus, an instance of a scene of instances — asks it the same questions and gets the same
answers back:

``intersect(rays, fields=HIT_FIELDS) -> Hits``
    The nearest hit of each ray in [t_min, t_max). ``fields`` names the costly geometry the caller
    needs (``"point"``, ``"normal"``, ``"uv"``, ``"error"``); t, part and instance are always
    there. A field that was not asked for keeps its miss value (NaN, or inf for ``error``), so the
    return type never changes with the request.
``intersect_with_stats(rays, fields=HIT_FIELDS) -> (Hits, stats)``
    The same hits and the family's statistics of the call (``NewtonStats`` for parametric
    surfaces, ``TraversalStats`` for scenes, ...; ``None`` where a family keeps none). Statistics
    are returned when asked for, never left on the object.
``occluded(rays) -> (N,) bool``
    Whether any hit lies in range: the cheap any-hit predicate of shadow rays.
``nearest_t(rays) -> (N,) float``
    ``intersect(rays).t`` without geometry: what depth and index passes need.
``bounds() -> (lo, hi)``
    Axis-aligned bounds in the surface's frame, each (3,); infinite where it is unbounded.
``transformed(matrix) -> Instance``
    The surface placed in the world by a 4×4 world-from-local map.

Accuracy options belong to the surface (constructor keywords measured in docs/accuracy.md),
never to a call: the same surface answers every query with the same accuracy.

Subclasses implement ``_intersect(rays, fields, stats)`` (``stats`` is ``None`` or the object
returned by ``_new_stats(rays)``, to be filled in place), ``bounds`` and, where they can do it
cheaper than a full intersection, ``nearest_t`` and ``occluded``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:  # names of the hints only: importing them here would be circular
    from .affine import Affine
    from .csg.crossings import Crossings
    from .rays import Hits, Rays
    from .scene import Instance

#: The optional, costly fields of ``Hits`` a caller may ask ``intersect`` for.
HIT_FIELDS = frozenset(("point", "normal", "uv", "error"))


def as_fields(fields: Iterable[str]) -> frozenset[str]:
    """``fields`` as a frozenset of names from ``HIT_FIELDS``; raises ``ValueError`` naming it.

    Parameters
    ----------
    fields : iterable of str
        Any of ``"point"``, ``"normal"``, ``"uv"``, ``"error"``; ``()`` asks for t alone.
    """
    if isinstance(fields, frozenset) and fields <= HIT_FIELDS:
        return fields
    if isinstance(fields, str):
        fields = (fields,)
    try:
        asked = frozenset(fields)
    except TypeError:
        raise ValueError(
            f"fields must be an iterable of names from {sorted(HIT_FIELDS)}, got {fields!r}"
        ) from None
    unknown = asked - HIT_FIELDS
    if unknown:
        raise ValueError(
            f"fields has unknown names {sorted(map(str, unknown))}; "
            f"choose from {sorted(HIT_FIELDS)}"
        )
    return asked


class Surface:
    """Base of every core surface: the shared queries and their defaults (see the module)."""

    # -- the interface -------------------------------------------------------------------------
    def intersect(self, rays: Rays, fields: Iterable[str] = HIT_FIELDS) -> Hits:
        """The nearest hit of each ray in [t_min, t_max).

        Parameters
        ----------
        rays : Rays
            N rays in the surface's frame.
        fields : iterable of str, optional
            The geometry to compute (subset of ``HIT_FIELDS``, default all of it); the others
            keep their miss values.

        Returns
        -------
        Hits
            N rows; misses hold t = inf, NaN geometry, error inf, instance and part −1.
        """
        return self._intersect(rays, as_fields(fields), None)

    def intersect_with_stats(
        self, rays: Rays, fields: Iterable[str] = HIT_FIELDS
    ) -> tuple[Hits, Any]:
        """``(intersect(rays, fields), stats)``: the hits and this call's statistics.

        ``stats`` is the family's statistics object (``None`` where the family keeps none).
        """
        stats = self._new_stats(rays)
        hits = self._intersect(rays, as_fields(fields), stats)
        return hits, stats

    def nearest_t(self, rays: Rays) -> np.ndarray:
        """(N,) ray parameter of the nearest hit, ``inf`` where none: ``intersect(rays).t``."""
        return self._intersect(rays, frozenset(), None).t

    def occluded(self, rays: Rays) -> np.ndarray:
        """(N,) bool: whether any hit lies in [t_min, t_max)."""
        return np.isfinite(self.nearest_t(rays))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        raise NotImplementedError(f"{type(self).__name__} does not give its bounds")

    #: Whether the surface bounds a solid with an inside (``contains``): a CSG operand.
    closed = False

    def intervals(
        self, rays: Rays, max_crossings: int | None = None, fields: Iterable[str] = HIT_FIELDS
    ) -> Crossings:
        """Every crossing of each ray with this closed solid's boundary, in order.

        Parameters
        ----------
        rays : Rays
            N rays in the surface's frame.
        max_crossings : int, optional
            Most crossings per ray (``CSG_MAX_CROSSINGS``).
        fields : iterable of str, optional
            The geometry to compute, as for ``intersect``; ``error`` is always computed (the
            search steps past each crossing by it).

        Returns
        -------
        core.csg.Crossings
            t, geometry and the inside state after each crossing (see ``core.csg.crossings``).

        Raises
        ------
        ValueError
            For a surface that is not a closed solid (an open cylinder, a plane square).
        """
        from .csg.crossings import check_solid, search
        from .tolerances import CSG_MAX_CROSSINGS

        check_solid(self)
        return search(
            self,
            rays,
            CSG_MAX_CROSSINGS if max_crossings is None else max_crossings,
            as_fields(fields) | {"error"},
        )

    def transformed(self, matrix: ArrayLike | Affine) -> Instance:
        """The surface placed by a world-from-local ``matrix`` (4×4 or ``Affine``)."""
        from .scene import Instance

        return Instance(self, matrix)

    # -- what subclasses supply ----------------------------------------------------------------
    def _intersect(self, rays, fields, stats):
        raise NotImplementedError(f"{type(self).__name__} does not intersect rays")

    def _new_stats(self, rays):
        """A fresh statistics object for one call, or ``None`` (the default)."""
        return None

    # -- float64's range (core.extremes) -------------------------------------------------------
    def _lengths(self):
        """The surface's defining lengths, to place it in float64's range.

        By default the magnitudes of its finite bounds; families with radii and depths name
        those.
        """
        lo, hi = self.bounds()
        bounds = np.concatenate([lo, hi])
        return np.abs(bounds[np.isfinite(bounds)])

    def _can_scale(self):
        """Whether ``_scaled`` gives an exactly scaled copy (else only the rays are rescaled)."""
        return False

    def _scaled(self, exponent):
        """A copy of this surface scaled by 2^exponent (exact), with the same accuracy options."""
        raise NotImplementedError(f"{type(self).__name__} has no scaled copy")

    def _range(self):
        """``(ordinary, exponent)`` of ``core.extremes.length_range``, computed once.

        Always ordinary for a surface without a scaled copy.
        """
        cached = self.__dict__.get("_range_cache")
        if cached is None:
            from .extremes import length_range

            cached = length_range(self._lengths()) if self._can_scale() else (True, 0)
            self.__dict__["_range_cache"] = cached
        return cached

    #: Whether ``nearest_t`` is much cheaper than ``intersect`` (the implicit family's closed
    #: forms). A scene then finds nearest hits by t alone and computes geometry for the winners
    #: only; for surfaces whose t costs as much as their geometry it asks for both at once.
    cheap_nearest_t = False
