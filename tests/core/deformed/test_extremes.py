"""Deformed surfaces at legal extremes (issue 10): huge bends and twists, tiny and huge rays and
surfaces. Each gives a correct answer, an honest miss or a ValueError naming the argument and
the documented limit (``core.tolerances``), with bounded memory (tracemalloc) and bounded work
(``DeformedStats`` counters, never wall time), and no RuntimeWarning.

The reference for bends is a brute-force scan: along a fine grid of t, the first sample where
some preimage candidate lies inside the solid S (``value ≤ 0``); its error is the grid step.
"""

import tracemalloc
import warnings

import numpy as np
import pytest

from core import Rays, Sphere, Torus
from core.deformed import DeformedSurface, SimpleDeform, surface as deformed_module
from core.tolerances import (
    DEFORM_BEND_MAX_TURNS,
    DEFORM_MAX_EXTENT,
    DEFORM_MAX_STEPS,
    DEFORM_MIN_SIZE,
    DEFORM_TWIST_MAX_TURNS,
)

#: The issue's ray set: 64 parallel rays x in [-0.9, 0.9], y = -5, z = 0.3, direction +y.
COUNT = 64


def _issue_rays(scale=1.0, direction_length=1.0, count=COUNT):
    x = np.linspace(-0.9, 0.9, count)
    origins = scale * np.stack([x, np.full(count, -5.0), np.full(count, 0.3)], axis=1)
    directions = np.tile([0.0, direction_length, 0.0], (count, 1))
    return origins, directions


def _bent_sphere(angle, radius=1.0, mode="BEND"):
    return DeformedSurface(
        Sphere(radius), [SimpleDeform(mode, "Z", angle, extent=(-radius, radius))]
    )


def _brute_first_inside(deformation, surface, origins, directions, t_grid):
    """First t of ``t_grid`` where some preimage of o + t·d lies inside S, inf if none (n,)."""
    first = np.full(origins.shape[0], np.inf)
    for row in range(origins.shape[0]):
        cands = deformation.preimages(origins[row] + t_grid[:, None] * directions[row])
        valid = np.isfinite(cands).all(axis=2)
        values = np.full(valid.shape, np.inf)
        values[valid] = surface.value(cands[valid])
        inside = (values <= 0.0).any(axis=1)
        if inside.any():
            first[row] = t_grid[np.argmax(inside)]
    return first


def _peak_bytes(call):
    """(result, tracemalloc peak in bytes) of ``call()``."""
    tracemalloc.start()
    try:
        result = call()
        return result, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


# -- huge bends: refused past the limit, bounded memory and work below it ---------------------


@pytest.mark.parametrize("angle", [1e4, -1e4, 1e6, 3.4e38])
def test_a_bend_past_the_limit_is_refused_by_name_at_once(angle):
    # Before: 1e4 rad took 102 s and a 5.4 GB peak for 64 rays, 1e6 did not finish in 10 min.
    def build():
        with pytest.raises(ValueError, match=rf"factor.*{DEFORM_BEND_MAX_TURNS} turns"):
            SimpleDeform("BEND", "Z", angle, extent=(-1.0, 1.0))

    _, peak = _peak_bytes(build)
    assert peak < 1 << 20  # refused before any work: < 1 MB


@pytest.mark.parametrize("angle", [1e7, -1e12, 3.4e38])
def test_a_twist_past_its_limit_is_refused_by_name(angle):
    # Before: 3.4e38 rad (Blender's limit) evaluated noise; four torus rays took 70 s.
    with pytest.raises(ValueError, match=rf"factor.*twist.*{DEFORM_TWIST_MAX_TURNS} turns"):
        SimpleDeform("TWIST", "Z", angle, extent=(-1.0, 1.0))


def test_the_limits_are_the_documented_ones_and_leave_other_modes_alone():
    SimpleDeform("BEND", "Z", 2.0 * np.pi * DEFORM_BEND_MAX_TURNS, extent=(-1.0, 1.0))
    SimpleDeform("TWIST", "Z", -2.0 * np.pi * DEFORM_TWIST_MAX_TURNS, extent=(-1.0, 1.0))
    for mode in ("TAPER", "STRETCH"):
        SimpleDeform(mode, "Z", 1e12, extent=(-1.0, 1.0))


def test_a_bend_at_the_limit_hits_what_the_brute_force_scan_finds_in_bounded_memory():
    angle = 2.0 * np.pi * DEFORM_BEND_MAX_TURNS
    deformed = _bent_sphere(angle)
    origins, directions = _issue_rays()
    (hits, stats), peak = _peak_bytes(
        lambda: deformed.intersect_with_stats(Rays(origins, directions))
    )
    # Memory: (rays, K, 3) candidates and their pairings stay within the budgets (measured:
    # 31 MB; 155 MB before the rays were chunked, 5.4 GB at 1e4 rad before the pairings were).
    assert peak < 64 << 20
    # Work: every candidate evaluation is a sample or an evaluation of all K candidates
    # (measured: 10.4 samples and 355 evaluations a ray, K = 512).
    count = deformed.candidate_count()
    assert count <= 2 + 2 * (DEFORM_BEND_MAX_TURNS + 2)
    assert stats.samples <= 16 * COUNT
    assert (stats.samples + stats.evaluations) * count <= 3e5 * COUNT
    # Accuracy: the same hits as the brute-force scan, to its grid step.
    step = 2e-3
    reference = _brute_first_inside(
        deformed.deformations[0], deformed.surface, origins, directions, np.arange(3.0, 7.0, step)
    )
    assert np.array_equal(hits.hit, np.isfinite(reference)) and hits.hit.all()
    assert np.all(np.abs(hits.t - reference) <= step)


def test_chunked_rays_give_the_same_hits_with_less_memory(monkeypatch):
    deformed = _bent_sphere(300.0)
    origins, directions = _issue_rays(count=32)
    rays = Rays(origins, directions)
    whole, peak_whole = _peak_bytes(lambda: deformed.intersect(rays))
    # A budget of a few rays' candidates: the rays go in chunks of 4.
    monkeypatch.setattr(deformed_module, "DEFORM_CANDIDATE_BUDGET", 4 * deformed.candidate_count())
    chunked, peak_chunked = _peak_bytes(lambda: deformed.intersect(rays))
    for field in ("t", "point", "normal", "error"):
        assert np.array_equal(getattr(whole, field), getattr(chunked, field), equal_nan=True)
    assert peak_chunked < peak_whole


def test_nearest_candidates_in_chunks_equal_one_argmin(rng, monkeypatch):
    m, k = 7, 40
    starts, ends = rng.normal(size=(m, k, 3)), rng.normal(size=(m, k, 3))
    starts[rng.random((m, k)) < 0.2] = np.nan
    ends[rng.random((m, k)) < 0.2] = np.nan
    start_mask, end_mask = rng.random((m, k)) < 0.7, rng.random((m, k)) < 0.7
    with np.errstate(invalid="ignore"):
        gap = deformed_module._norm(starts[:, :, None, :] - ends[:, None, :, :])
    gap = np.where(np.isnan(gap) | ~start_mask[:, :, None] | ~end_mask[:, None, :], np.inf, gap)
    expected = np.argmin(gap, axis=2)
    monkeypatch.setattr(deformed_module, "DEFORM_PAIR_BUDGET", k * k)  # a row at a time
    partner, distance = deformed_module._nearest_candidates(starts, ends, start_mask, end_mask)
    assert np.array_equal(partner, expected)
    assert np.array_equal(distance, np.take_along_axis(gap, expected[:, :, None], 2)[:, :, 0])


def test_a_bend_of_100_rad_keeps_the_hits_its_sampled_bounds_cut_off():
    # Before: the bounds sampled D on a 9-point grid, whose neighbours a 100 rad bend turns by
    # 12.5 rad; the box reached x = ±0.52 of the true ±1.0 and 28 of 64 rays missed.
    deformed = _bent_sphere(100.0)
    origins, directions = _issue_rays()
    hits = deformed.intersect(Rays(origins, directions))
    step = 2e-3
    reference = _brute_first_inside(
        deformed.deformations[0], deformed.surface, origins, directions, np.arange(3.0, 7.0, step)
    )
    assert np.isfinite(reference).all() and hits.hit.all()
    assert np.all(np.abs(hits.t - reference) <= step)
    lo, hi = deformed.bounds()
    assert lo[0] <= -0.99 and hi[0] >= 0.99


@pytest.mark.parametrize("mode", ["TWIST", "BEND", "TAPER", "STRETCH"])
def test_image_bounds_contain_every_image_of_the_box(rng, mode):
    for trial in range(24):
        factor = (
            rng.choice([0.3, -1.3, 7.0, 100.0, 1600.0, 1e6])
            if mode == "TWIST"
            else rng.choice([0.3, -1.3, 7.0, 100.0, 1600.0])
            if mode == "BEND"
            else rng.uniform(-2.0, 2.0)
        )
        limits = tuple(np.sort(rng.uniform(0.0, 1.0, 2))) if trial % 3 == 0 else (0.0, 1.0)
        origin = None
        if trial % 4 == 0:
            origin = np.eye(4)
            origin[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0] * rng.uniform(0.5, 2.0)
            origin[:3, 3] = 0.3 * rng.normal(size=3)
        deformation = SimpleDeform(
            mode, "XYZ"[trial % 3], factor, (-1.0, 1.2), limits, tuple(rng.random(3) < 0.3), origin
        )
        lo = rng.uniform(-1.5, 0.0, 3)
        hi = lo + rng.uniform(0.1, 2.0, 3)
        box_lo, box_hi = deformation.image_bounds(lo, hi)
        images = deformation.apply(lo + rng.random((20000, 3)) * (hi - lo))
        assert np.all(images >= box_lo) and np.all(images <= box_hi), (trial, factor)


# -- huge twists -------------------------------------------------------------------------------


@pytest.mark.parametrize("angle", [1e2, 1e3, 1e4, 1e6])
def test_a_sphere_twisted_about_its_axis_keeps_every_hit(angle):
    # A twist about the sphere's own axis leaves it unchanged (issue 10: the add-on's render
    # lost 216 → 190 → 32 → 0 of 216 pixels at these angles).
    deformed = _bent_sphere(angle, mode="TWIST")
    origins, directions = _issue_rays()
    hits = deformed.intersect(Rays(origins, directions))
    plain = Sphere(1.0).intersect(Rays(origins, directions))
    assert hits.hit.all() and plain.hit.all()
    assert np.all(np.abs(hits.t - plain.t) <= hits.error + plain.error)


@pytest.mark.parametrize("mode, angle", [("TWIST", 1e6), ("TWIST", 6.5e6), ("BEND", 1600.0)])
def test_a_torus_twisted_or_bent_by_a_huge_angle_costs_bounded_work(mode, angle):
    torus = Torus(1.0, 0.25)
    axis = "X" if mode == "TWIST" else "Z"
    limit_axis = SimpleDeform.limit_axis_of(mode, axis)
    lo, hi = torus.bounds()
    deformed = DeformedSurface(
        torus, [SimpleDeform(mode, axis, angle, (lo[limit_axis], hi[limit_axis]))]
    )
    count = 4
    origins = np.stack(
        [np.linspace(-2.7, -0.3, count), np.full(count, -5.0), np.full(count, 0.1)], axis=1
    )
    directions = np.tile([0.3, 1.0, 0.05], (count, 1))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hits, stats = deformed.intersect_with_stats(Rays(origins, directions))
    # Memory: a sample holds K candidates per ray (K = 1 for a twist; the bend's K is bounded
    # by the turn limit), in chunks of at most DEFORM_CANDIDATE_BUDGET.
    assert deformed.candidate_count() <= 2 + 2 * (DEFORM_BEND_MAX_TURNS + 2)
    # A sampling step takes at most two samples (its end and its middle); a ray takes at most
    # DEFORM_MAX_STEPS steps and gives up as a miss (the documented failure of extreme
    # stretch: a twist of 1e6 rad moves the preimage 4e5 times faster than the ray).
    assert stats.samples <= count * (1 + 2 * DEFORM_MAX_STEPS)
    assert stats.evaluations <= 1000 * count and stats.march_ranges <= count
    assert np.all(np.isfinite(hits.normal[hits.hit]))


# -- tiny and huge rays, far origins -------------------------------------------------------------


@pytest.mark.parametrize(
    "mode, factor", [("TWIST", 1.3), ("BEND", 1.3), ("TAPER", 0.5), ("STRETCH", 0.4)]
)
@pytest.mark.parametrize("length", [1e-200, 1e-100, 1e100, 1e200, 1e300])
def test_direction_lengths_change_only_t(mode, factor, length):
    # Before: 1e-200 raised "divide by zero" warnings and 1e200 gave infinite error bounds
    # (|d|² under- and overflowed).
    deformed = _bent_sphere(factor, mode=mode)
    origins, directions = _issue_rays(count=8)
    unit = deformed.intersect(Rays(origins, directions))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scaled = deformed.intersect(Rays(origins, directions * length))
    assert unit.hit.any() and np.array_equal(unit.hit, scaled.hit)
    hit = unit.hit
    assert np.allclose(scaled.t[hit] * length, unit.t[hit], rtol=1e-12, atol=0.0)
    assert np.allclose(scaled.point[hit], unit.point[hit], rtol=0.0, atol=1e-12)
    assert np.allclose(scaled.normal[hit], unit.normal[hit], rtol=0.0, atol=1e-12)
    assert np.all(scaled.error[hit] <= 1e-9)


@pytest.mark.parametrize(
    "mode, factor", [("TWIST", 1.3), ("BEND", 1.3), ("TAPER", 0.5), ("STRETCH", 0.4)]
)
@pytest.mark.parametrize("length", [1.0, 1e-200])
def test_origins_1e15_away_hit_within_their_error_bound(mode, factor, length):
    # Before: a miss after 3.6 s (t ≈ 1e15 entered the solver's steps and tolerances).
    deformed = _bent_sphere(factor, mode=mode)
    near_o, near_d = _issue_rays(count=8)
    near = deformed.intersect(Rays(near_o, near_d))
    far_o = near_o.copy()
    far_o[:, 1] = -1e15
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        far = deformed.intersect(Rays(far_o, near_d * length))
    assert near.hit.any() and np.array_equal(near.hit, far.hit)
    hit = far.hit
    # Points carry the rounding of t ≈ 1e15 (ulp 0.125): the bound must cover it, and stay
    # of that order.
    assert np.all(np.linalg.norm(far.point[hit] - near.point[hit], axis=1) <= far.error[hit])
    assert np.all(far.error[hit] < 2.0)


# -- tiny and huge surfaces ----------------------------------------------------------------------


@pytest.mark.parametrize("radius", [DEFORM_MIN_SIZE / 10, 1e-100, 1e-170])
def test_a_surface_below_the_size_range_is_refused_by_name(radius):
    with pytest.raises(ValueError, match=r"surface must have a size .* at least 1e-50"):
        _bent_sphere(0.7, radius=radius, mode="BEND")


@pytest.mark.parametrize("radius", [DEFORM_MAX_EXTENT * 10, 1e100, 1e200])
def test_a_surface_beyond_the_extent_range_is_refused_by_name(radius):
    with pytest.raises(ValueError, match=r"surface must lie within 1e\+50"):
        _bent_sphere(0.7, radius=radius, mode="BEND")


@pytest.mark.parametrize("radius", [1e-170, 1e-100, 1e100, 1e150])
def test_a_twist_that_leaves_s_unchanged_has_s_own_size_range(radius):
    # The rays meet S itself (core.extremes rescales them for S), so the deformed family's
    # size range does not apply; normals come from S at the hit, exact at any angle.
    deformed = _bent_sphere(1e6, radius=radius, mode="TWIST")
    origins, directions = _issue_rays(scale=radius, count=8)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hits = deformed.intersect(Rays(origins, directions))
    plain = Sphere(1.0).intersect(Rays(origins / radius, directions))
    assert hits.hit.all() and plain.hit.all()
    assert np.allclose(hits.t / radius, plain.t, rtol=1e-12, atol=0.0)
    assert np.allclose(hits.normal, plain.normal, atol=1e-14)
    assert np.all(hits.error <= 1e-12 * radius)


def test_a_deformation_stretching_the_image_beyond_the_range_is_refused_by_name():
    with pytest.raises(ValueError, match=r"deformations must keep the surface within 1e\+50"):
        _bent_sphere(0.4, radius=1e30, mode="STRETCH")  # image ≈ 3.5e59


#: Stretch widens the cross-section by k·z² − k + 1 with k = factor / extent: an object of
#: size L grows to about factor·L²/2, beyond the range for L = 1e30 (refused, above).
SIZES = [
    (mode, size)
    for mode in ("TWIST", "BEND", "TAPER", "STRETCH")
    for size in (1e-50, 1e-30, 1e30, 1e45)
    if mode != "STRETCH" or size < 1.0
]


@pytest.mark.parametrize("mode, size", SIZES)
@pytest.mark.parametrize("name", ["sphere", "torus"])
def test_surfaces_across_the_size_range_hit_like_the_brute_force_scan(mode, name, size):
    # Blender's extent divisor is at least FLT_EPSILON, so a tiny object's bend radius 1/k is
    # 1e7 times larger than it: before, the bend's inverse lost the object in r + 1/k (a
    # Sphere(1e-40) bent by 0.7 rad missed all of 16 hitting rays).
    surface = Sphere(size) if name == "sphere" else Torus(size, 0.25 * size)
    lo, hi = surface.bounds()
    limit_axis = SimpleDeform.limit_axis_of(mode, "Z")
    deformation = SimpleDeform(mode, "Z", 0.7, (lo[limit_axis], hi[limit_axis]))
    deformed = DeformedSurface(surface, [deformation])
    box_lo, box_hi = deformed.bounds()
    count = 12
    origins = np.stack(
        [
            np.linspace(-0.9, 0.9, count) * box_hi[0],
            np.full(count, box_lo[1] - 4.0 * (box_hi[1] - box_lo[1])),
            np.full(count, 0.1 * box_hi[2]),
        ],
        axis=1,
    )
    directions = np.tile([0.0, 1.0, 0.0], (count, 1))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hits = deformed.intersect(Rays(origins, directions))
    span = 6.0 * (box_hi[1] - box_lo[1])
    step = span / 20000
    reference = _brute_first_inside(
        deformation, surface, origins, directions, np.arange(0.0, span, step)
    )
    assert hits.hit.sum() >= count // 2
    assert np.array_equal(hits.hit, np.isfinite(reference))
    assert np.all(np.abs(hits.t[hits.hit] - reference[hits.hit]) <= step)
    assert np.all(np.isfinite(hits.normal[hits.hit]))
    extent = float(np.max(box_hi - box_lo))
    assert np.all(hits.error[hits.hit] <= 1e-8 * extent)


@pytest.mark.parametrize(
    "surface, axis", [(Sphere(0.8), "X"), (Sphere(0.8), "Z"), (Torus(1.0, 0.3), "Z")]
)
def test_a_twist_that_leaves_s_unchanged_gives_the_general_solvers_hits(rng, surface, axis):
    # D(S) = S for a sphere twisted about any axis and a torus about Z: rays meet S itself
    # (before: a twist of 1e4 rad made the preimage spin 5,000 times per unit and the step cap
    # lost 20 of 124 camera-like rays; 1e6 lost all). At an ordinary angle the general solver
    # must agree, fields included (uv of the preimage: a texture twists with the surface).
    lo, hi = surface.bounds()
    axis_index = "XYZ".index(axis)
    deformation = SimpleDeform(
        "TWIST", axis, 1.3, (lo[axis_index], hi[axis_index]), limits=(0.2, 0.9)
    )
    fast = DeformedSurface(surface, [deformation])
    general = DeformedSurface(surface, [deformation])
    assert fast._invariant
    general._invariant = False
    origins = rng.uniform(-3.0, 3.0, (200, 3))
    directions = rng.uniform(-0.5, 0.5, (200, 3)) - 0.3 * origins
    rays = Rays(origins, directions)
    a, b = fast.intersect(rays), general.intersect(rays)
    assert a.hit.sum() > 50 and np.array_equal(a.hit, b.hit)
    hit = a.hit
    assert np.all(
        np.abs(a.t[hit] - b.t[hit]) * np.linalg.norm(directions[hit], axis=1)
        <= a.error[hit] + b.error[hit]
    )
    assert np.allclose(a.normal[hit], b.normal[hit], atol=1e-8)
    assert np.allclose(a.uv[hit], b.uv[hit], atol=1e-8)
    assert np.all(a.error[hit] <= 1e-12)


def test_a_twist_that_changes_s_is_not_taken_for_invariant():
    torus = Torus(1.0, 0.3)
    assert not DeformedSurface(torus, [SimpleDeform("TWIST", "X", 1.0, (-1.3, 1.3))])._invariant
    locked = SimpleDeform("TWIST", "Z", 1.0, (-1.0, 1.0), lock=(True, False, False))
    assert not DeformedSurface(Sphere(1.0), [locked])._invariant
    moved = SimpleDeform("TWIST", "Z", 1.0, (-1.0, 1.0), origin=np.diag([1.0, 1.0, 1.0, 1.0]))
    assert not DeformedSurface(Sphere(1.0), [moved])._invariant
    bend = SimpleDeform("BEND", "Z", 1.0, (-1.0, 1.0))
    assert not DeformedSurface(Sphere(1.0), [bend])._invariant
    # The march stays the curved-ray baseline, also where D(S) = S.
    twist = SimpleDeform("TWIST", "Z", 1.0, (-1.0, 1.0))
    assert DeformedSurface(Sphere(1.0), [twist])._invariant
    assert not DeformedSurface(Sphere(1.0), [twist], method="march")._invariant
