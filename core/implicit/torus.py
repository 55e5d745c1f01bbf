"""The torus (ρ − R)² + z² = r² in XY around Z, solved as a quartic in a shifted, scaled frame."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..solvers import solve_polynomial_sturm, solve_quadratic, solve_quartic
from ..tolerances import STURM_BRACKET_MARGIN, TORUS_NEWTON_STEPS, TORUS_SOLVERS
from ..validation import positive
from .base import ImplicitSurface, _columns, azimuth, dot3, nearest_candidate, unit


class Torus(ImplicitSurface):
    """Torus of ``major_radius`` R and ``minor_radius`` r, like ``mesh.primitive_torus_add``.

    F(p) = (|p|² + R² − r²)² − 4R²(x² + y²). Spindle and horn tori (r ≥ R) are accepted: the
    surface is then the whole zero set of F, including its inner part.

    The quartic's coefficients are badly conditioned when the ray starts far away, whatever the
    solver (notes: an eigenvalue solver missed 160 of 296 hits at distance 1e5). So, following
    POV-Ray's torus.cpp since 3.6 (Lars Hassing's fix), the origin is first moved to where the
    ray enters the bounding sphere of radius R + r, lengths are scaled by R + r so coefficients
    are of order one, the quartic is formed and solved there, and the moved distance is added
    back.

    Parameters
    ----------
    major_radius, minor_radius : float
        Positive R and r.
    newton_steps : int
        Newton steps polishing every closed-form root (``solver="closed_form_newton"``).
    solver : {"closed_form_newton", "closed_form", "sturm"}
        The accuracy choice for the quartic (measured in docs/accuracy.md):
        ``"closed_form_newton"`` (default) Ferrari's closed form then ``newton_steps`` Newton
        steps; ``"closed_form"`` Ferrari only (faster, loses digits on thin tori);
        ``"sturm"`` a Sturm sequence isolating every real root in the bounding sphere's chord,
        refined by bisection and Illinois regula falsi (POV-Ray's ``sturm`` option): the root
        count is certified by Sturm's theorem, slower, and it never keeps a complex pair as a
        grazing double root (a ray within ~√ε of tangency may then be a miss).
    """

    closed = True

    def __init__(
        self,
        major_radius: float = 1.0,
        minor_radius: float = 0.25,
        newton_steps: int = TORUS_NEWTON_STEPS,
        *,
        solver: str = TORUS_SOLVERS[0],
    ) -> None:
        self.major_radius = positive("major_radius", major_radius)
        self.minor_radius = positive("minor_radius", minor_radius)
        from ..tolerances import TORUS_MAX_NEWTON_STEPS

        whole = (
            isinstance(newton_steps, (int, float, np.integer, np.floating))
            and not isinstance(newton_steps, (bool, np.bool_))
            and bool(np.isfinite(newton_steps))
            and float(newton_steps).is_integer()
        )
        if not whole or not 0 <= newton_steps <= TORUS_MAX_NEWTON_STEPS:
            raise ValueError(
                f"newton_steps must be an integer from 0 to "
                f"{TORUS_MAX_NEWTON_STEPS}, got {newton_steps!r}"
            )
        self.newton_steps = int(newton_steps)
        if solver not in TORUS_SOLVERS:
            raise ValueError(f"solver must be one of {', '.join(TORUS_SOLVERS)}, got {solver!r}")
        self.solver = solver

    def __repr__(self):
        options = "" if self.solver == TORUS_SOLVERS[0] else f", solver={self.solver!r}"
        return (
            f"Torus(major_radius={self.major_radius!r}, "
            f"minor_radius={self.minor_radius!r}{options})"
        )

    def value(self, points: ArrayLike) -> np.ndarray:
        """F at (N, 3) points, shape (N,)."""
        points = np.asarray(points, dtype=np.float64)
        R, r = self.major_radius, self.minor_radius
        squared = np.einsum("ij,ij->i", points, points)
        return (squared + R * R - r * r) ** 2 - 4.0 * R * R * (
            points[:, 0] ** 2 + points[:, 1] ** 2
        )

    def gradient(self, points: ArrayLike) -> np.ndarray:
        """∇F = 4(|p|² + R² − r²)·p − 8R²·(x, y, 0), shape (N, 3)."""
        points = np.asarray(points, dtype=np.float64)
        R, r = self.major_radius, self.minor_radius
        squared = np.einsum("ij,ij->i", points, points)
        gradient = 4.0 * (squared + R * R - r * r)[:, None] * points
        gradient[:, :2] -= 8.0 * R * R * points[:, :2]
        return gradient

    def contains(self, points: ArrayLike) -> np.ndarray:
        """(N,) bool: inside or on the solid torus (F ≤ 0)."""
        return self.value(points) <= 0.0

    def _lengths(self):
        return (self.major_radius, self.minor_radius)

    def _scaled(self, exponent):
        return Torus(
            np.ldexp(self.major_radius, exponent),
            np.ldexp(self.minor_radius, exponent),
            self.newton_steps,
            solver=self.solver,
        )

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(lo, hi)``, each (3,), in the surface's frame."""
        extent = self.major_radius + self.minor_radius
        return (
            np.array([-extent, -extent, -self.minor_radius]),
            np.array([extent, extent, self.minor_radius]),
        )

    def _candidates(self, rays):
        return self._roots(rays, sort=True)

    def _nearest(self, rays):
        # The nearest root in range needs no sorted roots.
        with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
            t, part = self._roots(rays, sort=False)
        return (*nearest_candidate(t, part, rays.t_min, rays.t_max), None)

    def _roots(self, rays, sort):
        """``_candidates``: t (N, 4), ascending if ``sort`` (else in the solver's order)."""
        R, r = self.major_radius, self.minor_radius
        scale = R + r
        # On component arrays; ``dot3`` sums as the einsums of the (N, 3) formulas did, and a
        # dot product whose sign reaches a ``copysign`` adds 0.0 as einsum's +0.0 start does.
        dx, dy, dz = _columns(rays.directions)
        ox, oy, oz = _columns(rays.origins)
        speed = np.sqrt(dot3(dx, dy, dz, dx, dy, dz))
        ux, uy, uz = dx / speed, dy / speed, dz / speed
        # Step 1: distance s (along the unit direction) to the bounding sphere of radius R + r.
        half_b = dot3(ox, oy, oz, ux, uy, uz)
        half_b += 0.0
        distance = np.sqrt(dot3(ox, oy, oz, ox, oy, oz))
        c = (distance - scale) * (distance + scale)
        fx, fy, fz = ox - half_b * ux, oy - half_b * uy, oz - half_b * uz
        foot = np.sqrt(dot3(fx, fy, fz, fx, fy, fz))
        entry = solve_quadratic(
            np.ones_like(speed), half_b, c, discriminant=(scale - foot) * (scale + foot)
        )
        t = np.full((len(rays), 4), np.nan)
        # Rays that miss the bounding sphere cannot hit: no quartic is formed for them.
        finite = np.isfinite(entry[:, 0])
        rows = slice(None) if finite.all() else np.flatnonzero(finite)
        if not isinstance(rows, slice):
            entry, speed = entry[rows], speed[rows]
            ox, oy, oz, ux, uy, uz = (v[rows] for v in (ox, oy, oz, ux, uy, uz))
        # Move to the entry point unless the origin is already inside the sphere.
        inside = (entry[:, 0] <= 0.0) & (entry[:, 1] >= 0.0)
        shift = np.where(inside, 0.0, entry[:, 0])
        # Step 2: the quartic in σ = (s − shift)/(R + r), in lengths scaled by R + r.
        px, py, pz = ((o + shift * u) / scale for o, u in ((ox, ux), (oy, uy), (oz, uz)))
        R_s, r_s = R / scale, r / scale
        h = dot3(px, py, pz, ux, uy, uz)
        h += 0.0
        K = dot3(px, py, pz, px, py, pz) + R_s * R_s - r_s * r_s
        rho = np.hypot(px, py)
        planar_speed = ux**2 + uy**2
        planar_dot = px * ux + py * uy
        # c0 = K² − 4R²ρ² = (K − 2Rρ)(K + 2Rρ), and K − 2Rρ = (ρ − R)² + z² − r² factors again
        # as (tube distance − r)(tube distance + r): exact near the surface.
        tube = np.hypot(rho - R_s, pz)
        c3 = 4.0 * h
        c2 = 4.0 * h * h + 2.0 * K - 4.0 * R_s * R_s * planar_speed
        c1 = 4.0 * h * K - 8.0 * R_s * R_s * planar_dot
        c0 = (tube - r_s) * (tube + r_s) * (K + 2.0 * R_s * rho)
        if self.solver == "sturm":
            # Every real root lies on the bounding sphere's chord [entry₀, entry₁].
            lo = (entry[:, 0] - shift) / scale - STURM_BRACKET_MARGIN
            hi = (entry[:, 1] - shift) / scale + STURM_BRACKET_MARGIN
            monic = np.stack([np.ones_like(c3), c3, c2, c1, c0], axis=1)
            sigma = solve_polynomial_sturm(monic, lo, hi)
        else:
            steps = self.newton_steps if self.solver == "closed_form_newton" else 0
            sigma = solve_quartic(c3, c2, c1, c0, steps, sort=sort)
        t[rows] = (shift[:, None] + sigma * scale) / speed[:, None]
        return t, np.zeros(4, dtype=np.int64)

    def _normal(self, points, part):
        return unit(self.gradient(points))

    def _uv(self, points, part):
        """u: angle around Z / 2π; v: angle around the tube / 2π, both in [0, 1)."""
        rho = np.hypot(points[:, 0], points[:, 1])
        u = azimuth(points[:, 0], points[:, 1])
        v = azimuth(rho - self.major_radius, points[:, 2])
        return np.stack([u, v], axis=1)

    def _part_residual(self, points, part):
        R, r = self.major_radius, self.minor_radius
        squared = np.einsum("ij,ij->i", points, points)
        planar = points[:, 0] ** 2 + points[:, 1] ** 2
        scale = (squared + R * R + r * r) ** 2 + 4.0 * R * R * planar
        return self.value(points), scale, self.gradient(points)
