"""Every limit and tolerance of the add-on, in one documented place.

The add-on's own numbers live here, not in core/tolerances.py: they bound what a Blender user may
type (tolerance range, lengths, profile points), follow from how Blender stores data (float32
properties and positions, int16 custom normals) or tune the preview and the normal check. None is
a tolerance of the core's numerical algorithms, which stay in ``core.tolerances``. Modules import
the names from here; ``definition`` and ``normal_check`` re-export theirs for their importers.
This module never imports bpy.

Definitions and previews (used by :mod:`.definition`)
-----------------------------------------------------
Tolerance range, largest length, float32 range, the coefficient quadric's zero threshold, profile
size and the tessellation settings that differ from the core's defaults.

Normal check (used by :mod:`.normal_check`)
-------------------------------------------
Angle floor, sample projection offsets, mismatch factor and slack, junction angle, sample count.
"""

import numpy as np

# -- definitions and previews -------------------------------------------------------------------
#: Default relative tolerance (fraction of the surface's size, see :mod:`.definition`).
DEFAULT_TOLERANCE = 1e-3

#: Accepted range of the relative tolerance. Below the minimum the mesh gets needlessly large
#: (a sphere at 1e-5 has about 250k faces); above the maximum it no longer looks like the surface.
MIN_TOLERANCE = 1e-5
MAX_TOLERANCE = 0.1

#: Largest accepted length parameter (local units). Blender clamps an infinite property value to
#: FLT_MAX ≈ 3.4e38, which the core would accept as finite; mesh positions are float32, whose
#: spacing at 1e6 is already 0.06, so anything larger cannot be previewed meaningfully.
MAX_LENGTH = 1e6

#: Largest float32, to which Blender clamps an infinite property value.
FLOAT32_MAX = float(np.finfo(np.float32).max)

#: Eigenvalues of A below this fraction of the largest count as zero when a coefficient quadric
#: is classified (and a completed-square constant below it makes a cone). Blender stores the
#: coefficients as float32 (unit roundoff u = 2⁻²⁴ ≈ 6e-8), which moves the eigenvalues by up to
#: about √3·u·‖A‖ (measured: 1e-8..1e-7·‖A‖ for rotated paraboloids); 32·u ≈ 1.9e-6 stays above
#: that rounding. An eigenvalue ratio below it (a semi-axis ratio above about 700) cannot be told
#: from rounding in float32 input anyway. The core's own default (1e-12) is meant for float64.
COEFFICIENT_RELATIVE_ZERO = 32.0 * 2.0**-24

#: Largest number of profile points of a surface of revolution (``profile`` holds twice as many
#: values).
MAX_PROFILE_POINTS = 8

#: Angle tolerance (radians of normal turn across one quadtree cell) passed to the core's
#: adaptive tessellation, where it differs from the core's default (0.2). The teapot's collapsed
#: patch edges (lid knob, bottom centre) turn the normal through a full circle around a point, so
#: 0.2 rad refines them to level 6: 41k faces and about 3.5 s of CPU at the default tolerance.
#: 0.5 rad gives 13k faces in about 1.4 s; the chord tolerance still holds (the deviation is
#: measured), and the corner normals are exact either way, so the angle criterion only decides
#: how far apart the exact normals that shading interpolates between may be.
ANGLE_TOLERANCES = {"TEAPOT": 0.5}

#: Deepest quadtree level (``max_level`` of ``core.tessellation.tessellate``) where it differs
#: from the core's default (8). A formula surface often has singular curves (the breather's
#: cuspidal edges, a pole of a seashell) along which the normal is undefined, so the angle
#: criterion refines every cell they cross down to the deepest level: the breather preset gave
#: 369k faces in 5.8 s at level 8 and the default tolerance; at level 6, 64k faces in 1.1 s,
#: within the tolerance (the deviation is measured). A tolerance this level cannot reach is
#: tried again at the core's full depth, so a fine tolerance stays possible, only slower.
#: Timed for every preset in tests/addon/test_formula_presets.py.
MAX_LEVELS = {"PARAMETRIC_FORMULA": 6}

#: Relative tolerance a preset's Add starts from where it differs from its family's default
#: (``Family.default_tolerance``), to keep the Add under about 2 s. None is needed with the
#: core's octree of commit 2bef2ae: at the implicit default 5e-3 every implicit preset is meshed
#: within its tolerance in at most 1.34 s (Chmutov; Barth sextic 1.01 s, tanglecube 0.64 s,
#: heart 0.25 s, genus 2 0.25 s, gyroid 0.10 s; bpy 5.2.3's Python, one process per case), while
#: its first version took 19 s for the Barth sextic and 22 s for the Chmutov sextic at 2e-2.
#: (At 1e-2 that octree measured the heart at 3.1 times its tolerance, so coarser is not
#: always closer to the tolerance: the deviation is shown beside what is allowed.)
PRESET_TOLERANCES = {}


# -- the normal check -------------------------------------------------------------------------
#: Added to the expected tessellation error before flagging: float32 positions and Blender
#: 4.2's int16 custom normals (about 0.02°) stay below it.
ANGLE_FLOOR_DEGREES = 0.05

#: Sample projection: the local ray through a face's interior point starts this fraction of the
#: surface's size off the preview and runs twice as far (the preview is within its tolerance
#: of the surface, 1e-3 of the size by default). Ray casts start RAY_OFFSET of the (world-scaled)
#: size off the exact point.
SAMPLE_OFFSET = 0.05
RAY_OFFSET = 1e-2

#: A sample farther from the analytic surface than this many times the preview's allowed
#: deviation (tolerance × size, or the recorded largest deviation if larger) means the mesh is
#: not a tessellation of the definition (e.g. a sphere definition on a cube mesh, or a mesh left
#: from before a refused edit). The distance is measured along the interpolated normal through
#: the sample, which exceeds the nearest distance only by the small angle between the two.
MISMATCH_FACTOR = 4.0

#: Float32 vertex positions: relative slack added to the mismatch distance (2⁻²⁰ of the size).
FLOAT32_SLACK = 2.0**-20

#: A corner vertex whose projected exact normal is farther than this from the normal the preview
#: wrote for it lies where two parts of the surface meet (see :func:`.normal_check.check_object`).
JUNCTION_DEGREES = 10.0

#: Default number of sample points per object.
DEFAULT_SAMPLES = 200
