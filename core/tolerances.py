"""Every numerical tolerance of the core, in one documented place.

Nothing else in ``core`` writes a literal epsilon: algorithms import the names below, so each
accuracy choice can be found, documented and measured (see ``docs/`` for the measurements).

Floating-point error model
--------------------------
``MACHINE_EPSILON`` is the unit roundoff u = 2**-53 of IEEE float64 (half of ``np.finfo.eps``).
``gamma(n)`` is Higham's bound γₙ = n·u / (1 − n·u) on the relative error of n successive
roundings (Higham, *Accuracy and Stability of Numerical Algorithms*, §3.1; PBRT-v4 §6.8.1).
"""

import numpy as np

#: Unit roundoff of float64 (u = eps / 2).
MACHINE_EPSILON = float(np.finfo(np.float64).eps) / 2.0


def gamma(n):
    """Higham's γₙ = n·u / (1 − n·u): relative error bound of n chained float64 roundings."""
    return n * MACHINE_EPSILON / (1.0 - n * MACHINE_EPSILON)


#: float64's comfortable range for the kernels, as a binary exponent E: rays with |o|∞ ≤ 2^E and
#: |d|∞ in [2^−E, 2^E], and surfaces whose lengths lie in [2^−E, 2^E], take the fast path. The
#: kernels square lengths (a quadric's d·d) and raise them to the fourth power (the torus's
#: quartic): within 2^±E, even after a placement scaling by 2^±RANGE_PLACEMENT_EXPONENT, no
#: intermediate leaves [2^−1022, 2^1023]. Rays and surfaces outside it are solved exactly
#: rescaled by powers of two, far origins moved along the ray exactly (``core.extremes``).
RANGE_EXPONENT = 64

#: A placement (``Instance``, scene instance) is well scaled when its linear part and the inverse
#: have norms ≤ 2^RANGE_PLACEMENT_EXPONENT and its translation ≤ 2^RANGE_EXPONENT: the local
#: images of in-range rays then stay within the kernels' safe range without a check.
RANGE_PLACEMENT_EXPONENT = 32


#: Roundings in forming a hit point p = o + t·d and in mapping it through one affine transform:
#: one product and one sum per coordinate for the ray, three products and three sums for a
#: matrix row. Used to bound the point's own rounding error.
POINT_ROUNDINGS = 3
TRANSFORM_ROUNDINGS = 7

#: Roundings in evaluating an implicit function F at a point (the polynomials of the built-in
#: primitives have at most degree 4 with a handful of terms). Scales the bound on |F̃ − F|.
VALUE_ROUNDINGS = 12

#: Safety factor on the first-order hit error estimate |F| / |∇F·d̂|. The estimate is first order
#: in the residual; the factor covers the second-order term for all but grazing rays, where the
#: curvature term (below) takes over.
ERROR_SAFETY = 2.0

#: Newton polishing steps applied to every torus root on the quartic in the shifted frame
#: (notes: one step takes closed-form roots from 2e-6 to 2e-9 of a thin tube radius; a second
#: step costs ~10% and reaches the rounding floor).
TORUS_NEWTON_STEPS = 2

#: A quartic root's imaginary part, relative to the torus scale R + r, below which a complex
#: conjugate pair is taken as a (near-)double real root: a ray that grazes the tube. A double
#: root can only be located to about √u relative accuracy, so pairs closer than that to the real
#: axis are indistinguishable from a tangent contact in float64 and are kept as grazing hits.
TORUS_GRAZING_IMAG = 4.0 * np.sqrt(MACHINE_EPSILON)

#: Largest condition number of a 3×3 linear part accepted by ``Affine``: beyond it the inverse
#: has no correct digits left (1/u ≈ 9e15), so the matrix is treated as singular.
AFFINE_MAX_CONDITION = 1.0 / (64.0 * MACHINE_EPSILON)

#: Tessellation: largest number of refinement passes when the measured deviation of a
#: tessellation still exceeds the requested tolerance, and the growth factor of the segment
#: counts per pass.
TESSELLATION_MAX_PASSES = 8
TESSELLATION_GROWTH = 1.25

#: Tessellation: hard limit on the segments of one parameter direction, so a tiny tolerance on
#: a huge surface fails with a clear error instead of exhausting memory.
TESSELLATION_MAX_SEGMENTS = 4096

#: Newton projection of sample points onto an implicit surface when the deviation of a
#: tessellation is measured: the most iterations, and the largest move (relative to the mesh's
#: size) at which it stops early — a few ulps, below anything a deviation report resolves.
PROJECTION_STEPS = 8
PROJECTION_CONVERGED = 16.0 * MACHINE_EPSILON

#: Superquadric meshes (core/tessellation/superquadrics.py): a Newton foot of a sample point
#: counts as a point of the surface where |F| of the unit-size formula (values O(1) near the
#: surface) is at most this, a few hundred roundings of its sum of powers.
SUPERQUADRIC_ON_SURFACE = 256.0 * MACHINE_EPSILON

#: Rim measure of box, disc and partial meshes (core/tessellation/solids.py): a boundary edge
#: lies on a circle about Z where its ends' z and distance from the axis agree to this fraction
#: of their size (the roundings of cos, sin and the products that placed them).
RIM_SAME_CIRCLE = 64.0 * MACHINE_EPSILON

#: Quadric classification: eigenvalues of A below this fraction of the largest count as zero
#: (a paraboloid's missing square term), and a completed-square constant below it (relative to
#: the quadric's scale) makes a cone. A float64 eigen-decomposition is accurate to about
#: 1e-15·‖A‖, so a thousand times that separates rounding from a real, tiny eigenvalue.
QUADRIC_RELATIVE_ZERO = 1e-12

#: Parametric normals: |∂P/∂u × ∂P/∂v| below this fraction of |∂P/∂u|·|∂P/∂v| is treated as a
#: singular point (pole, apex, collapsed edge), where the surface's exact limit normal is used.
#: The cross product of two float64 vectors carries ~1e-16 relative rounding, so 1e-12 is far
#: above noise and far below any real (sin of) angle between the partials.
PARAMETRIC_SINGULAR = 1e-12

#: Adaptive tessellation of parametric surfaces (core/tessellation/adaptive.py):
#: the base grid per periodic / open parameter, the deepest quadtree level below it (so at most
#: base·2**level segments per direction), the default largest angle between the normals of one
#: cell (radians; 0.2 rad ≈ 11°, about Blender's 32-segment sphere), and how many times cells
#: under failing deviation samples are split again before giving up.
ADAPTIVE_BASE_PERIODIC = 8
ADAPTIVE_BASE_OPEN = 4
ADAPTIVE_MAX_LEVEL = 8
ADAPTIVE_ANGLE_TOLERANCE = 0.2
ADAPTIVE_MAX_REPAIRS = 6
#: The deviation measurement's foot-point iteration stops for a sample once its last step moved
#: the point on the surface by less than this fraction of the surface's size. Gauss–Newton's
#: next step would then be smaller still by about distance × curvature (≪ 1), and a foot point
#: off by δ along the surface overstates the distance by about δ²/(2·distance), at most δ: the
#: measure can only err upward (the projected point lies on the surface), by far less than the
#: smallest tolerance the add-on accepts (1e-5 of the size).
ADAPTIVE_FOOT_POINT_CONVERGED = 1e-10

#: Seams and poles of a parameterisation are detected by evaluating the surface along its
#: domain edges: points within this fraction of the surface's size count as the same point.
SEAM_RELATIVE_DISTANCE = 1e-9

#: Gauss–Newton foot-point projection onto a parametric surface (deviation measurement):
#: iterations, and the Levenberg damping (relative to the trace of JᵀJ) that keeps the step
#: defined at poles where JᵀJ is singular.
FOOT_POINT_STEPS = 12
FOOT_POINT_DAMPING = 1e-12

#: Parametric intersection (``core.parametric``): Newton on P(u, v) − (o + t·d) = 0 for
#: (u, v, t), seeded per cell of a (u, v) grid with guaranteed bounds (``cells``). The defaults
#: below are the accuracy choices a surface gets unless its constructor or ``intersect`` is given
#: others; every one is measured for speed and failures in docs/benchmarks/parametric_intersect.md.
#:
#: A Newton root is accepted when |P(u, v) − (o + t·d)| ≤ PARAMETRIC_RESIDUAL · scale, with
#: scale = (the surface's bounds size) + |o| + |t|·|d|: the rounding floor of that residual is a
#: few ulps of the same scale, so 1e-13 (≈ 450 ulps) sits safely above it while leaving t good
#: to ~1e-13 relative for any ray not grazing the surface.
PARAMETRIC_RESIDUAL = 1e-13

#: Most Newton iterations per run. Runs from a cell's centre converge quadratically in 3–6;
#: a ray grazing the surface has a double root where Newton converges only linearly (halving
#: the error per step), which the remaining iterations allow for. A seed still above the
#: residual after this many is a failure: its ray is a miss unless another seed converged.
PARAMETRIC_MAX_ITERATIONS = 24

#: Largest Newton step in a parameter, as a fraction of that parameter's domain span: a step
#: near a singular Jacobian (a pole, a grazing ray) is scaled down to it instead of throwing the
#: iterate across the surface.
PARAMETRIC_MAX_STEP = 0.25

#: A cell whose Newton run does not resolve it (no root inside, or a grazing ray that may
#: cross the piece twice) is split into four, at most this many times below the seed grid;
#: a deepest-level cell takes the run's answer (counted in ``NewtonStats.unresolved`` when it
#: found no root inside). Five levels shrink a cell 32-fold in each parameter.
PARAMETRIC_CELL_LEVELS = 5

#: A cell's Newton run stops early when its iterate leaves the cell by more than this many
#: cell sizes in u or v: the root it is heading for is another cell's, which has its own pair.
PARAMETRIC_CELL_ESCAPE = 2.0

#: A cell also bounds the normal cone of its neighbourhood, the cell widened by this many cell
#: sizes on every side (1: the cell and its eight neighbours): a ray steeper than that cone
#: crosses the widened piece at most once, so a root Newton finds there (even outside the cell)
#: proves that no cell inside the widened one holds another, and their pairs are dropped.
PARAMETRIC_CELL_WIDE = 1.0

#: The single-crossing test of a (ray, cell) pair uses the largest angle between the cell's
#: centre normal and normals sampled on a 3 × 3 grid of the cell (or of its widened cell),
#: times this factor: between samples the normal turns by at most a few percent more on the
#: smooth pieces of a cell grid, so 1.5 covers it with room (capped by the interval cone,
#: which is a proof but 2–4× too wide to be useful).
PARAMETRIC_CONE_SAFETY = 1.5

#: A converged root counts as inside its cell when within this fraction of the cell's size of
#: it (a root on a shared edge converges to either side by rounding).
PARAMETRIC_CELL_SLACK = 1e-6

#: Cells: the (u, v) grid of each surface kind, (u cells, v cells) per patch or surface (the
#: ``seed_resolution`` accuracy choice). Finer grids cost more box tests but give tighter
#: bounds and narrower normal cones: fewer pairs per ray, fewer cell splits, Newton started
#: closer to the root. Torus and sphere measured in docs/benchmarks/scale_parametric.json
#: (torus at 20,000 rays: 32×16 4.7k rays/s, 64×32 9.8k, 96×48 10–14k, 128×64 10k).
PARAMETRIC_SEED_RESOLUTION = {
    "sphere": (64, 32),
    "torus": (96, 48),
    "cylinder": (32, 2),
    "cone": (32, 2),
    "revolution": (32, 4),  # v segments per profile span
    "bezier": (8, 8),  # per patch
    "mobius": (64, 4),
    "klein": (64, 32),
    "formula": (64, 32),  # user formulas (core.formula.parametric): as sphere, klein
}

#: A converged root's non-periodic parameter may lie outside the domain by this fraction of
#: the span and still count (it is then clamped): the parameters of a converged root carry an
#: error of about PARAMETRIC_RESIDUAL relative, so a ray through a rim (finite surfaces are
#: closed sets) is not lost to rounding. The over-reach is at most ~1e-10 of the span.
PARAMETRIC_DOMAIN_SLACK = 1e-10

#: Roundings in evaluating P(u, v) (trigonometric terms, a 4×4 Bernstein sum, a cubic spline):
#: scales the bound on the rounding part of the final residual in the hit error.
PARAMETRIC_EVAL_ROUNDINGS = 32

#: Limit normal at a cusp of a parametrisation (both the first partial and the second-order
#: term of the cross product vanish): the normal this fraction of the span into the domain is
#: used instead, an approximation of the limit to about this relative step.
PARAMETRIC_CUSP_STEP = 1e-6

#: Parametric formula surfaces (core/formula/parametric.py): ``bounds()`` is the union of the
#: formulas' interval enclosures over a grid of this many cells per parameter; a cell whose
#: enclosure is infinite (a pole such as 1/u, or interval overestimation of a bounded formula
#: like sin(u)/u) is split in four up to this many times, and what is still infinite then is
#: bounded by samples on a grid of this many points per parameter (then not a proof:
#: ``ParametricFormula.bounds_proven`` says which).
PARAMETRIC_FORMULA_BOUNDS_CELLS = 64
PARAMETRIC_FORMULA_BOUNDS_LEVELS = 4
PARAMETRIC_FORMULA_BOUNDS_SAMPLES = 9

# -- deformed surfaces (core/deformed) --------------------------------------------------------

#: Constants of Blender's Simple Deform modifier (MOD_simpledeform.cc), reproduced, not chosen:
#: the limit range is divided by at least FLT_EPSILON (2**-23), and a bend whose normalised
#: factor is below 1e-6 in magnitude leaves the mesh unchanged.
BLENDER_FLT_EPSILON = 2.0**-23
BLENDER_BEND_EPS = 1e-6

#: Simple Deform inverse: a 2×2 cross-section map (twist/taper/stretch) or a stretch slope whose
#: |determinant| is below this is treated as singular there (the deformation folds or collapses
#: the surface; those points get no preimage). Far above float64 rounding (~1e-16), far below
#: any determinant of a deformation a user would make (a taper to 1e-12 of the size).
DEFORM_SINGULAR = 1e-12

#: Ray marching along D⁻¹(o + t·d): the largest move of the preimage per step, as a fraction of
#: the undeformed surface's size (largest half-extent). The step in t is this divided by the
#: local speed |J⁻¹·d| (the analytic Jacobian), so the curve is followed in chords no longer
#: than 1/32 of the surface: two crossings closer than that along a chord are still found (the
#: chord's exact intersection returns its nearest hit), a curve that crosses S between a
#: chord's ends while the chord grazes past may be missed — the documented failure mode.
DEFORM_STEP_FRACTION = 1.0 / 32.0

#: Hard limit on march steps per ray (a deformation of extreme stretch fails as misses, with a
#: bounded cost, instead of running forever).
DEFORM_MAX_STEPS = 4096

#: Chord continuity: consecutive preimages belong to the same branch of D⁻¹ when their distance
#: is at most this factor times the move predicted by the Jacobian; a larger jump is a branch
#: change (a fold or an overlap of the bend's tails), never bridged by a chord.
DEFORM_CONTINUITY = 4.0

#: Hit refinement: the bracketing chord is halved until its preimage length falls below this
#: fraction of the surface's size (or ``DEFORM_MAX_REFINEMENTS`` halvings). The exact hit lies
#: on the ray inside the final bracket, so the reported error is the bracket's world length
#: plus rounding: about 1e-10 of the size with the default, near float64's useful limit for a
#: curve built from trigonometric functions of the coordinates.
DEFORM_RELATIVE_TOLERANCE = 1e-10
DEFORM_MAX_REFINEMENTS = 60

#: Pieces of S for the deformed family's BVH (``DeformedSurface(method="pieces")``, the
#: default): S's local box is cut into DEFORM_PIECES_PER_AXIS³ cells, each sampled on a lattice
#: of DEFORM_PIECE_LATTICE + 1 points per edge. A cell's deformed box is the box of the images of
#: its lattice points, padded by DEFORM_LIPSCHITZ_SAFETY × the largest ‖J‖_F sampled in the cell
#: × the lattice spacing's half-diagonal (every point of a lattice cube lies within that
#: half-diagonal of one of its corners). Where S is the zero set of its ``value`` (a single-part
#: implicit surface), a lattice cube is kept only when min |F| over its corners is at most
#: DEFORM_LIPSCHITZ_SAFETY × max |∇F| over them × the half-diagonal (a Lipschitz bound, with the
#: gradient sampled): cells that S cannot meet give no box, and rays skip them.
DEFORM_PIECES_PER_AXIS = 2
DEFORM_PIECE_LATTICE = 16
DEFORM_LIPSCHITZ_SAFETY = 2.0

#: Up to this many pieces, rays are tested against every piece's box at once instead of
#: traversing the pieces' BVH (whose per-level bookkeeping costs more than a few box tests).
DEFORM_DENSE_PIECES = 16

#: The zero-set solver's root-free steps (sphere tracing on F(D⁻¹(o + t·d))): the bounds of
#: |∇F| and ‖J⁻¹‖₂ over S's box widened by a quarter (``DeformedSurface._bounds_for_steps``)
#: are their largest values on a lattice of DEFORM_STEP_LATTICE points per axis times
#: DEFORM_STEP_SAFETY (both vary smoothly at the lattice's spacing of 1/16 of the box: the
#: sampled maxima are within a few per cent); a step is proposed with the measured speed of
#: the curve times DEFORM_STEP_SAFETY and kept only where the chords to and from its middle
#: lie in the root-free balls of their ends (the proposal needs no bound to be safe).
DEFORM_STEP_LATTICE = 17
DEFORM_STEP_SAFETY = 1.25

#: The curve's speed |dc/dt| at a segment's ends (the first sampling step's scale; later steps
#: use the speed measured over the last interval) is a forward difference over this fraction of
#: the segment's extent in t: far above rounding (~1e-16 / 1e-7), far below the speed's
#: variation.
DEFORM_PROBE_STEP = 1e-7

#: Over-relaxed root-free steps (Keinert et al. 2014): each is proposed at this multiple of the
#: root-free distance over the estimated speed, and kept under the same test as every long step
#: (the chords to and from its middle in the root-free balls of their ends; else it ends at its
#: middle or is retried shorter). Along a surface at a constant distance it saves steps.
DEFORM_OVER_RELAXATION = 1.8

#: The deformed family's two solvers: "pieces" (default: the ray is followed only inside the
#: boxes of pieces of S that it crosses; for a single-part implicit S the first root of
#: F(D⁻¹(o + t·d)) is bracketed from sampled signs and extrema and refined by Illinois regula
#: falsi; for other surfaces the chord march runs inside those ranges) and "march" (today's
#: chord march over the whole ray inside the deformed bounds: the measured baseline and the
#: accuracy report's fine reference).
DEFORM_METHODS = ("pieces", "march")

#: A sampled extremum of F(D⁻¹(o + t·d)) between two samples of the same sign is searched by
#: safeguarded parabolic interpolation; the search stops with "no crossing" once the parabola
#: through its three best points promises less than this fraction of the best value's
#: magnitude as further decrease (the model is exact for a quadratic), or after
#: DEFORM_MAX_REFINEMENTS evaluations.
DEFORM_EXTREMUM_SETTLED = 1e-3

#: The zero-set solver's last chord (S's exact hit on the chord of the final bracket) is widened
#: 4× at a time, at most this many times, where S's own solver sees no crossing on it (computed
#: signs of F at a graze); a bracket whose chord still misses is dropped.
DEFORM_CHORD_WIDENINGS = 12

# -- accuracy choices of the implicit family and secondary rays (docs/accuracy.md) -----------

#: The named accuracy choices, each measured for error and time in docs/accuracy.md; the first
#: of each tuple is the default (today's behaviour, chosen from those measurements).
#: ``formula``: the quadratic of spheres, cylinders, cones and general quadrics — "stable"
#: (geometric or difference-of-products discriminant, Numerical-Recipes roots) or "textbook"
#: ((−b ± √(b² − 4ac))/2a, kept as the report's baseline: it loses hit/miss decisions on small
#: far spheres and the linear root of a cone ray along a generator).
#: ``precision``: the sphere and quadric kernels in "float64" or "float32" (the hit point, its
#: normal and its error bound are always formed in float64 from the float32 root, so the bound
#: stays honest: it measures the residual of the point actually returned).
#: ``solver``: the torus quartic — "closed_form_newton" (Ferrari + TORUS_NEWTON_STEPS Newton
#: steps), "closed_form" (Ferrari only) or "sturm" (a Sturm sequence with bisection and Illinois
#: regula falsi, POV-Ray's ``sturm`` option: slower, certified root counts, no grazing guess).
QUADRATIC_FORMULAS = ("stable", "textbook")
KERNEL_PRECISIONS = ("float64", "float32")
TORUS_SOLVERS = ("closed_form_newton", "closed_form", "sturm")

#: Sturm chain: a coefficient below this fraction of its chain member's largest one is taken
#: as zero, so a member whose leading term is rounding noise drops a degree instead of
#: dividing by noise (POV-Ray's polysolve uses an absolute SMALL_ENOUGH of 1e-10 after
#: normalising; relative to order-one coefficients of the torus's scaled frame this is the same
#: idea with a bound far below any real coefficient and above the ~1e-16 rounding of a member).
STURM_RELATIVE_ZERO = 1e-13

#: Sturm root isolation: at most this many bisections on the root count (each halves a bracket
#: of width ≤ 2 in the torus's scaled frame, so 64 reach the rounding level of any root), then
#: at most this many Illinois regula-falsi steps in each isolating bracket (superlinear; a
#: bisection follows any step that fails to halve the bracket, so 64 also bound the worst case).
STURM_MAX_BISECTIONS = 64
STURM_MAX_REGULA_FALSI = 64

#: The torus's Sturm search interval is the chord of its bounding sphere (scaled frame, length
#: ≤ 2) widened by this much at both ends: a root on the sphere itself (the outer equator, hit
#: tangentially) must not fall on the interval's open end because of the chord's own rounding
#: (~1e-16). Roots in the margin are discarded by nothing else: the true surface has none there.
STURM_BRACKET_MARGIN = 1e-9

#: Secondary rays (``core.offset.offset_origins``): the origin moves along the normal by
#: OFFSET_SAFETY × the hit's error bound, plus the rounding of that addition
#: (gamma(OFFSET_ROUNDINGS) × |p|₁). The exact hit lies within ``error`` of p, so the moved
#: origin is at least (OFFSET_SAFETY − 1)·error beyond the tangent plane at the exact hit: a
#: convex surface lies behind that plane and is never re-hit by a ray leaving on the normal's
#: side; a surface farther than OFFSET_SAFETY·error + rounding away is still found.
OFFSET_SAFETY = 2.0
OFFSET_ROUNDINGS = 2

#: Bounding volume hierarchy (``core.accel``): most primitives per leaf, SAH bins per axis, and
#: the roundings a primitive's box corners may carry (corners mapped through a 4×4 matrix: three
#: products and three sums per coordinate, and the mapping of the surface's own bounds), by which
#: every box is widened before the tree is built so that no crossing ray is rejected.
BVH_LEAF_SIZE = 4
BVH_BINS = 12
BVH_BOX_ROUNDINGS = 16

#: Camera render memory (``core.render.budget``): a render is refused before tracing when its
#: estimate exceeds RENDER_MEMORY_FRACTION of the memory the system says is available
#: (RENDER_MEMORY_FALLBACK where it says nothing), or when its frame exceeds what one Blender
#: Image holds (``Image.pixels`` has a C int length: at most 2³¹ − 1 values, 4 a pixel).
#: The byte counts are upper bounds of the peaks measured with tracemalloc (``budget`` and
#: ``scripts/measure_render_memory.py``; checked in tests/core/render/test_budget.py):
#: RENDER_RAY_BYTES[kind] = (camera, shadow): the working memory of a tile, per camera ray, of
#: the costliest kind of surface the camera sees (implicit, parametric, deformed), plus shadow
#: bytes per shadowed light (measured up to 1.2 KB + 1.4 KB a light for 200 spheres, 3.4 KB +
#: 1.2 KB for a twisted torus; the parametric figures, 4.2 KB + 1.0 KB for the teapot before the
#: cells' BVH replaced the broadcast over cell blocks, are now 6.5–9.8× below the old constants'
#: estimate for the teapot, a Möbius band and a torus, hence half of them);
#: RENDER_PARAMETRIC_SURFACE_BYTES: the caches a parametric surface builds on its first
#: rays (measured 0.44 MB each for 100 parametric spheres); RENDER_WRITE_BYTES_PER_PIXEL and
#: RENDER_PNG_WRITE_BYTES_PER_PIXEL: the temporaries of turning one pass into Blender pixels
#: (measured up to 55 B in NumPy, the normal pass, and Blender's own copy of the pixels as it
#: sets them, 16 B, seen in the peak resident size) and, with an output folder, the larger of
#: that and of turning it into a PNG file afterwards (132 B);
#: RENDER_BLENDER_IMAGE_BYTES_PER_PIXEL: Blender's own float RGBA Image (4 float32).
RENDER_MEMORY_FRACTION = 0.8
RENDER_MEMORY_FALLBACK = 2 << 30
RENDER_RAY_BYTES = {"implicit": (1536, 1536), "parametric": (2560, 1024), "deformed": (4096, 2048)}
RENDER_PARAMETRIC_SURFACE_BYTES = 1 << 20
RENDER_WRITE_BYTES_PER_PIXEL = 80
RENDER_PNG_WRITE_BYTES_PER_PIXEL = 192
RENDER_BLENDER_IMAGE_BYTES_PER_PIXEL = 16
BLENDER_IMAGE_MAX_VALUES = 2**31 - 1

#: Upper limits of accuracy options, so that a legal-looking value cannot ask for unbounded work
#: or memory (issue 10 measured 30 s a ray at ``Torus(newton_steps=10**9)`` and a MemoryError at
#: ``seed_resolution=(20000, 20000)``). Each is far beyond any setting that improves accuracy:
#: Newton on the torus reaches the rounding floor in 2 steps, parametric Newton converges in
#: 4–6 iterations from its seeds, the default seed grids have at most a few thousand cells, and
#: adaptive tessellation stops refining at ADAPTIVE_MAX_LEVEL = 8.
TORUS_MAX_NEWTON_STEPS = 16
PARAMETRIC_MAX_ITERATIONS_LIMIT = 1000
PARAMETRIC_MAX_SEED_CELLS = 1 << 20
ADAPTIVE_MAX_LEVEL_LIMIT = 10

# -- deformed surfaces at legal extremes (issue 10; core/deformed) -----------------------------

#: Largest Simple Deform Bend, in turns (|angle| ≤ 2π × this). A bend of θ radians over its
#: limits wraps the limit range θ/2π times around the bend centre, so a deformed point has
#: about θ/π preimages on the bent part (``SimpleDeform.preimages``: K = 2 + 2·(turns + 2)),
#: and every one must be followed: the work of a ray grows with K (issue 10 measured 102 s and
#: 5.4 GB for 64 rays at 1e4 rad, 1,592 turns, before the candidate pairings were chunked).
#: 256 turns (1,608 rad, K ≤ 518) keep a ray's work within a few hundred candidate pairings per
#: step; Blender's own Angle slider stops at one turn (±360°), and past a few turns a bend of a
#: mesh with tens of vertices along the limit axis draws a scribble, not a surface. A larger
#: angle is refused (``ValueError`` naming ``factor`` and this limit), never approximated.
DEFORM_BEND_MAX_TURNS = 256

#: Largest Simple Deform Twist, in turns (|angle| ≤ 2π × this = 6.59e6 rad). A twist has one
#: preimage, but its angle θ = k·z is rounded to about |θ|·2⁻⁵³: at this limit a point moves by
#: up to 7e-10 of its distance from the axis, a few times DEFORM_RELATIVE_TOLERANCE; far past
#: it the map is noise (at 3.4e38 rad, Blender's own limit, θ's rounding is 4e22 rad), every
#: sampling interval looks like a fold and a ray cost 17 s in the chord march. A sphere
#: twisted about its own axis by 1e6 rad is unchanged and keeps all its hits.
DEFORM_TWIST_MAX_TURNS = 1 << 20

#: Bounded memory of the candidate pairings: the nearest-candidate searches between the K
#: preimages of two samples form (rows, K, K) distance arrays; they are formed for at most
#: this many (row, candidate, candidate) entries at a time (8 bytes each, and a 3-vector
#: difference: about 100 MB at this budget), whatever the number of rays.
DEFORM_PAIR_BUDGET = 1 << 22

#: Bounded memory of the preimage candidates: a ray's sample holds K candidates (one for
#: twist, taper and stretch; about angle/π for a bend), so rays are intersected in chunks of
#: at most this many (ray, candidate) entries, and the curve-following evaluations of many
#: points likewise (a (rows, K, 3) float array is then at most 6 MB).
DEFORM_CANDIDATE_BUDGET = 1 << 18

#: Roundings in ``SimpleDeform.image_bounds`` (the exact box of a deformed box from the images
#: of its extreme points): the map's own evaluation (a sine and cosine of k·a, a product and
#: two sums, and the frame's mapping), by which the box is widened relative to the largest
#: term of the map (its points, their images, and a bend's 2·sin²(θ/2)/k and sin θ/k).
DEFORM_BOX_ROUNDINGS = 64

#: The range of sizes the deformed family resolves: S's size (largest half-extent) at least
#: DEFORM_MIN_SIZE, and S and its deformed image within DEFORM_MAX_EXTENT of the local origin.
#: The solvers square local coordinates (S's F, a quartic for the torus, and distances of
#: preimages), so coordinates must stay far inside float64's normal range (1e±308, squares
#: 1e±154, fourth powers 1e±77); measured: every mode on a sphere and a torus gives its hits
#: without a warning from 1e-55 to 1e60, and the torus loses hits below 1e-60 and overflows
#: above. Blender's float32 objects (at most 3.4e38, at least 1.2e-38) lie well inside. A
#: surface outside is refused (``ValueError`` naming ``surface``), never answered wrongly.
DEFORM_MIN_SIZE = 1e-50
DEFORM_MAX_EXTENT = 1e50

# -- formula language (core.formula) --------------------------------------------------------

#: Longest formula text accepted, in characters. A formula is typed by a person or stored in a
#: .blend file; 10,000 characters is far beyond any preset (the Barth sextic is ~150) and keeps
#: tokenizing and parsing a hostile text well under a millisecond per kilobyte.
FORMULA_MAX_LENGTH = 10_000

#: Deepest syntactic nesting accepted: parentheses, function arguments, unary signs and the
#: right-hand side of ``^`` each open one level. The parser is recursive-descent, so this bounds
#: its Python stack use (about three frames per level), far from the interpreter's limit of 1000.
FORMULA_MAX_NESTING_DEPTH = 64

#: Largest number of nodes in the evaluation tree (numbers, names, operators, calls). Long
#: left-associative chains such as ``x + x + ... + x`` do not nest the parser; they are bounded
#: here. Every evaluator walks the tree iteratively, so tree depth itself costs no stack.
FORMULA_MAX_NODE_COUNT = 4096

#: Outward widening, in units in the last place, of an interval endpoint computed by one
#: correctly rounded IEEE operation (+ − × ÷ √): the exact result lies within half an ulp of the
#: rounded one, so one ulp outward encloses it.
FORMULA_ARITHMETIC_ULPS = 1

#: Outward widening, in ulps, of an endpoint computed by a NumPy transcendental function (sin,
#: exp, log, pow, atan2, ...). NumPy does not promise correct rounding: its SIMD kernels are
#: documented to ≤ 4 ulp. An enclosure must hold both the exact value and NumPy's own value at
#: every interior point, each up to 4 ulp from exact, hence 8.
FORMULA_FUNCTION_ULPS = 8

#: Above this magnitude the interval of sin, cos and tan is taken as their whole range: the
#: spacing of float64 there (2^-22 at 2^30) makes locating extrema by period arithmetic
#: unreliable, and a formula this far from the origin has no resolvable period anyway.
FORMULA_PERIODIC_ARGUMENT_LIMIT = 2.0**30

#: Relative margin, in units of float64 epsilon, by which a periodic extremum or pole test is
#: widened so that rounding in ``(x − p) / period`` cannot hide an extremum inside the interval.
FORMULA_PERIODIC_MARGIN_EPS = 16.0


# -- implicit formula surfaces (core.formula.implicit) --------------------------------------

#: Default accuracy of a root of an ``ImplicitFormula``: the certified t-interval of each hit is
#: refined until its length along the ray is at most this fraction of the box diagonal (the
#: core's closed forms reach ~1e-12 relative; docs/accuracy.md), then polished by Newton.
IMPLICIT_FORMULA_RELATIVE_TOLERANCE = 1e-12

#: Range of the ``relative_tolerance`` option: below the smallest the rounding floor of the
#: ray points decides anyway; above the largest a "hit" would be a guess, not a root.
IMPLICIT_FORMULA_MIN_RELATIVE_TOLERANCE = 1e-15
IMPLICIT_FORMULA_MAX_RELATIVE_TOLERANCE = 1e-2

#: Default and upper limit of rounds of the root isolation (each round evaluates the nearest
#: pending segments of every ray once). Bisection alone needs ~40 rounds to go from the box to
#: 1e-12 of it; interval Newton converges quadratically once a root is isolated. 200 leaves
#: room for the interval overestimation of wide boxes; a ray still undecided at the limit is
#: reported in the statistics, never guessed.
IMPLICIT_FORMULA_MAX_ROUNDS = 200
IMPLICIT_FORMULA_MAX_ROUNDS_LIMIT = 10_000

#: Pending segments of one ray evaluated per round: the nearest ones, so the first certified root
#: ends the ray's search while a few farther candidates are discarded in the same pass. Measured
#: with scripts/bench_implicit_formula.py (20,000 rays): 2 needs twice the rounds of 8 on the
#: torus and gyroid; 8 is as fast as 4 or faster on every case and evaluates ≤ 10 % more
#: segments.
IMPLICIT_FORMULA_SEGMENTS_PER_RAY = 8

#: Rays per block of the root isolation: large enough that each round's interval evaluation
#: runs on long arrays (16,384 rays ran 1.3–1.7× faster than 4,096 on the torus, gyroid and
#: thin shell), small enough to bound the frontier (at most SEGMENTS_PER_RAY × 2 new segments
#: per ray per round, ~260k).
IMPLICIT_FORMULA_BLOCK_RAYS = 16384

#: An interval Newton step that keeps more than this fraction of its segment is followed by a
#: bisection of what it kept (the classical safeguard of interval Newton against slow steps).
IMPLICIT_FORMULA_NEWTON_CONTRACTION = 0.5

#: Real Newton steps on the exact value polishing each hit inside its certified segment.
IMPLICIT_FORMULA_POLISH_STEPS = 3

#: Rounding floor of a leaf segment, in units in the last place of its t: no segment is asked to
#: be narrower than this many ulps of its ray parameter or of the point rounding along the ray.
IMPLICIT_FORMULA_T_ULPS = 8

#: Roundings in the slope bound ∇F·d over a segment (three products, two sums) and in one
#: interval Newton step m − G(m)/D (a quotient and a difference): outward widening by γₙ.
IMPLICIT_FORMULA_SLOPE_ROUNDINGS = 5
IMPLICIT_FORMULA_NEWTON_ROUNDINGS = 4

#: Steps of the geometric ladders (leaf width × 2^k) on which an unproven leaf looks for proven
#: signs to bracket the band where F cannot be told from 0: 64 doublings span any float64 ray.
IMPLICIT_FORMULA_BAND_STEPS = 64

#: Points of an unresolved leaf at which F is enclosed to tell a phantom of loose intervals (the
#: same proven sign at every point: an interval divisor touching 0, say) from a touch of the
#: surface, and how many phantoms one ray may pass before its last leaf is reported as it is.
IMPLICIT_FORMULA_DISMISS_SAMPLES = 9
IMPLICIT_FORMULA_MAX_RESTARTS = 8


# -- constructive solids (core.csg) -----------------------------------------------------------
#: Most crossings searched per ray and primitive operand of a CSG tree (``core.csg.search``):
#: a torus has 4, a convex solid 2; formula solids may have more. Rays with more are flagged
#: ``Crossings.incomplete`` (and counted), never silently cut.
CSG_MAX_CROSSINGS = 32

#: Halvings of a box face's sides when proving that a formula's surface stays inside its box
#: (``ImplicitFormula.closed``, a CSG operand): 7 gives cells of 1/128 of a side, at most
#: 6·4⁷ enclosures in the worst case, more work only where F is near 0 on a face.
IMPLICIT_FORMULA_CLOSED_LEVELS = 7

#: Accepted exponents (e, n) of ``Superellipsoid``: below 1/64 the powers 2/e exceed 128 and
#: the shape is a cube to float64's eye; above 8 its corners pinch to lines.
SUPERELLIPSOID_EXPONENT_RANGE = (1.0 / 64.0, 8.0)

#: The box of a CSG tree's formula (``core.csg.formula``) is its bounds grown by this fraction
#: of their largest side on every side, so the tree's boundary lies strictly inside it.
CSG_FORMULA_BOX_MARGIN = 1.0 / 16.0

# -- Octree tessellation of implicit formula surfaces (core/tessellation/octree.py) -------------
#: The first leaf size h of the octree, as a multiple of sqrt(tolerance · size) (size: half the
#: box's largest extent). A smooth surface of curvature radius ρ meshed by chords of length ≈ h
#: strays by about h²/(8ρ) from it, so h ≈ sqrt(8ρ·tolerance); this factor takes ρ ≈ size/4,
#: the scale of the presets' features. Measured deviation then decides whether to refine.
OCTREE_LEAF_FACTOR = 1.2

#: Largest number of octree leaves kept (cells whose interval of F may hold 0) and deepest level
#: below the root grid: a tolerance that would need more raises a ValueError naming it instead
#: of exhausting memory or time (about 1 µs–8 µs per interval evaluation of a preset formula).
OCTREE_MAX_LEAVES = 1_500_000
OCTREE_MAX_DEPTH = 12

#: Cells in which interval enclosures are evaluated at once (bounds the temporaries' memory).
OCTREE_BLOCK_CELLS = 262_144

#: Passes of the measure-and-refine loop: after a pass in which more than OCTREE_LOCAL_FRACTION
#: of the faces measure above the tolerance, the leaf size shrinks by sqrt(tolerance / d) (chord
#: sag ∝ h²; d the deviation that fraction of faces exceeds), at least by OCTREE_MIN_SHRINK and
#: at most by OCTREE_MAX_SHRINK; fewer bad faces are split locally instead, up to
#: OCTREE_MAX_REFINEMENTS rounds (each halves their edges).
OCTREE_MAX_PASSES = 5
OCTREE_MIN_SHRINK = 0.8
OCTREE_MAX_SHRINK = 0.25
OCTREE_LOCAL_FRACTION = 0.2
OCTREE_MAX_REFINEMENTS = 10

#: Newton steps p ← p − F·∇F/|∇F|² moving each mesh vertex onto F = 0, and the farthest a vertex
#: may move from its lattice-edge start, in leaf diagonals (a step past it, or a non-finite
#: step, is refused and the vertex falls back to its bisected lattice-edge root).
OCTREE_NEWTON_STEPS = 6
OCTREE_MAX_MOVE = 1.0

#: Bisection steps along a lattice edge or a line (the fallback root of a vertex whose Newton
#: iteration was refused or not certified): 2^-30 of a leaf, below any tolerance the octree is
#: asked for; also the rungs of the ladder t = reach·2^-k on which a line looks for a sign change.
OCTREE_EDGE_BISECTIONS = 30

#: A vertex is certified on the surface when F changes sign within this fraction of the box's
#: size of it along ∇F (else it falls back to its lattice-edge root).
OCTREE_VERTEX_CERTIFY = 1e-9

#: Deviation measurement: Newton foot-point steps per sample point, and the floor of the
#: bracket δ (relative to the box's size) across the foot within which F must change sign for
#: the path length + δ to count as a certified distance bound (see ``octree.foot_distance``);
#: an uncertified sample is bounded by its distance to the nearest vertex of its face.
OCTREE_FOOT_STEPS = 12
OCTREE_FOOT_CONVERGED = 1e-12

#: A foot-point iteration of the deviation measurement stops once its step is below this
#: fraction of the tolerance (the certified bound then adds at most 4e-4 of the tolerance).
OCTREE_FOOT_SETTLED = 1e-4

#: Roundings in the mean-value enclosure F(c) + Σ ∂F/∂xᵢ·(xᵢ − cᵢ) of a cell (three products,
#: three sums, the radius): its spread and both ends are widened outward by γₙ.
OCTREE_MEAN_VALUE_ROUNDINGS = 8

#: The mean-value enclosure is tried from this octree level on (below it cells are so wide that
#: it rarely beats the natural one, and it costs about three natural enclosures).
OCTREE_MEAN_VALUE_LEVEL = 2

#: Probes of the witness search for pieces thinner than a leaf (``octree._witnesses``): past the
#: Newton foot of a culled cell's centre at distances d·2^-k, k < this, d the cell's diagonal
#: (2^-16 of a cell reaches far below any shell the tolerance can show).
OCTREE_WITNESS_PROBES = 16

#: Sharp features of the octree's dual contouring (``octree._sharp_starts``; Ju, Losasso,
#: Schaefer and Warren, "Dual contouring of Hermite data", SIGGRAPH 2002): the QEF
#: Σ (nᵢ·(x − pᵢ))² of a vertex's edge crossings is solved about their mass point with the
#: singular values of the normals' matrix below this fraction of the largest truncated
#: (Lindstrom, "Out-of-core simplification of large polygonal models", SIGGRAPH 2000); a rank of
#: 2 or more (a crease, a corner) starts the vertex at the minimiser instead of the mass point.
OCTREE_QEF_TRUNCATION = 0.1

#: The QEF minimiser is used only within this many leaf spacings outside its own cell (beyond,
#: the feature belongs to a neighbour: the vertex starts at the mass point as on a smooth piece).
OCTREE_QEF_CELL_MARGIN = 1.0

#: Corner normals at a crease vertex (``octree._corner_normals``): the operands' normals there
#: are read at 26 probes around the vertex at this fraction of the distance to its face's nearest
#: other corner; that of the operand whose surface the face's centroid lies nearest (where that
#: surface bounds the solid) replaces ∇F at the vertex where the two differ by more than the
#: angle whose cosine is OCTREE_CREASE_NORMAL_COS (a shallower crease keeps ∇F).
OCTREE_CREASE_NORMAL_PROBE = 0.1
OCTREE_CREASE_NORMAL_COS = 0.996

#: Local refinement of a formula with sharp features (``octree._refine_rounds``) stops once two
#: rounds have lowered the largest measured deviation by less than this fraction.
OCTREE_REFINE_STALL = 0.05

#: Ray curvature in the parametric hit error bound (``ParametricSurface._ray_curvature``): step
#: of the central difference of the analytic partials, as a fraction of the domain span. Small
#: enough that the O(step²) truncation is far below ``ERROR_SAFETY``, large enough that the
#: rounding of the partials' difference (u/step relative, 1e-11 here) stays below it too (the
#: usual balance of a central difference's truncation against its rounding, step ≈ u^(1/3);
#: Press et al., *Numerical Recipes*, 3rd ed., §5.7).
PARAMETRIC_CURVATURE_STEP = 1e-5

#: Reach of the quadratic model in the parametric hit error bound (``ParametricSurface``): the
#: model's other root s behind a hit counts toward its bound only where |κ·s| is at most this
#: (a near-tangent pair closer than a seed cell, which the seeds cannot separate; beyond it the
#: model's far root is extrapolation and distinct seeds find a real root there). Found by the
#: stability suite (a sphere grazed at 6e-12 reported its exit 7e-6 past the entry).
PARAMETRIC_GRAZING_REACH = 0.1

#: Segment-count tessellation (``core.tessellation.tessellate``): chord sag scales as 1/n², so
#: n·√(deviation/tolerance) segments would meet the tolerance exactly; the new count is that
#: estimate times this margin (5 %), so a pass lands inside the tolerance rather than on it.
TESSELLATION_COUNT_MARGIN = 1.05

#: A first mesh accepted with √(deviation/tolerance) at most this (deviation ≤ 0.49·tolerance)
#: is coarsened once toward the tolerance; above it, the saving (≤ 30 % of the segments per
#: direction) is not worth another build and measure.
TESSELLATION_COARSEN_BELOW = 0.7

#: Smallest positive float64 added to (or taken as the floor of) a quantity that is then a
#: divisor or a scale, so that zero stays finite: a zero-size surface's seam distance
#: (``tessellation.adaptive``, ``formula.parametric``), a CSG box margin (``csg.formula``), the
#: damping of the foot-point iteration's 2×2 system at a degenerate Jacobian
#: (``tessellation.adaptive``). It is a normal float64 (about 4.5e7 times the smallest,
#: 2.2e-308), and a sum with it leaves every operand above 1e-284 unchanged.
TINY_POSITIVE = 1e-300

#: Roundings allowed for in the view-volume test of an instance's box (``core.render``): each
#: box is widened by γₙ times its coordinates' magnitude, so rounding never culls an instance
#: the camera sees.
BOUNDS_ROUNDINGS = 8

#: Deformed march (``deformed.surface``): a step counts as longer than the sampling step only
#: where it exceeds it by more than this fraction, so a step that equals the sampling step up to
#: the roundings of t_new − t_prev (a few ulps of t) is not retried as too long.
DEFORM_STEP_LENGTH_SLACK = 1e-9

#: Deformed march: the closed-form distances from a point to a sphere or torus (``deformed.
#: surface._distance_below``) are shrunk by this fraction, which covers their few roundings
#: (norm, hypot, difference) many times over, so that they stay lower bounds.
DEFORM_DISTANCE_SHRINK = 1e-8

#: Deformed dips (``DeformedSurface._dip``, safeguarded parabolic interpolation; Brent,
#: *Algorithms for Minimization without Derivatives*, 1973, ch. 5): a parabola's step that lands
#: closer to the current best point than this fraction of the bracket is rejected, and the
#: larger side is bisected instead, so that the bracket keeps shrinking.
DEFORM_PARABOLA_MIN_STEP = 1e-3

#: Fallback bounds of a parametric surface's partials (``ParametricSurface._partial_bounds``,
#: for surfaces without interval or hull bounds): the 5 × 5 sampled range is widened by half its
#: width and by this fraction of the largest partial. A heuristic, not a proof (every family of
#: the core overrides it).
PARAMETRIC_FALLBACK_PARTIAL_PAD = 1e-3

#: Sampled normal cones of parametric cells (``cells._cone_of``): a sample whose
#: |∂P/∂u × ∂P/∂v| is below this fraction of |∂P/∂u|·|∂P/∂v| (a pole, where the cross product
#: is rounding residue pointing anywhere) is skipped. Far above that residue (1e-16 relative),
#: far below the sine of any angle between the partials at a regular sample.
PARAMETRIC_CONE_SINGULAR = 1e-9

#: Crease corner normals (``octree._corner_normals``): the test "F at an operand's foot is within
#: half the centroid's distance from that operand" is granted this fraction of the distance to
#: the face's nearest other corner on top, so that a centroid lying on the operand (both sides
#: zero up to rounding) still passes.
OCTREE_FOOT_SLACK = 1e-6
