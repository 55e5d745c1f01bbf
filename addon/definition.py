"""Convert an analytic surface definition between Blender properties and core surfaces.

A *definition* is a family name, that family's parameter values and a relative tessellation
tolerance. The same parameter names are used by the Add operators (operator properties) and by the
``Object.analytic_surface`` property group, so both pass through :func:`surface_from_values`; this
module never imports bpy and knows nothing about meshes.

Tolerance
---------
``tolerance`` is *relative*: the largest allowed distance from the preview mesh to the surface, as
a fraction of the surface's size, where size is the largest half-extent of its local bounding box
(the radius of a sphere, ``major_radius + minor_radius`` of a torus, half the size of a plane;
for a coefficient quadric, of the axis-aligned box around its placed clip box or ellipsoid).
The default 1e-3 gives a mesh within 1 mm of a 1 m sphere, and the same face count at any scale,
as Blender's segment counts do. The absolute tolerance passed to the core is
``tolerance * size``; the measured deviation shown in the panel is absolute (local units).

Coefficient quadrics
--------------------
The quadric kind ``COEFFICIENTS`` takes F(x) = xᵀAx + b·x + c directly: the symmetric A as its
diagonal (``quadric_diagonal``: A_xx, A_yy, A_zz) and off-diagonal entries
(``quadric_off_diagonal``: A_xy, A_xz, A_yz, each appearing twice in xᵀAx, so F's x·y term is
2·A_xy·x·y), b as ``quadric_linear`` and c as ``quadric_constant``. The core classifies it
(``core.implicit.quadric.classify_quadric``) into one of the canonical kinds placed by a rigid
map, so :func:`surface_from_values` returns a ``core.Instance`` (canonical quadric,
local_from_canonical) rather than a bare surface; it tessellates, intersects, occludes and has
bounds like one. The clip box is aligned with the quadric's principal axes and centred on its
centre (a paraboloid's vertex), with Z along a hyperboloid's or paraboloid's axis and X along
the longer transverse semi-axis. The mesh and hit normals keep the *canonical* orientation
(F_kind < 0 on the solid side), whatever the overall sign of the given coefficients; only the
hyperbolic paraboloid, which has no solid side, takes its orientation from them (normal
+∇F/|∇F|). See :func:`classify_coefficients`.

Blender stores the coefficients as float32, and rounding them moves A's eigenvalues by about
1e-7·‖A‖: a rotated paraboloid's zero eigenvalue comes back as a tiny non-zero one, which the
core's float64 default threshold would read as a hyperboloid with semi-axes of 10⁷. The
classification here therefore uses :data:`COEFFICIENT_RELATIVE_ZERO`.

Parametric families
-------------------
The parametric surfaces P(u, v) of ``core.parametric`` are families too (``Family.parametric``):
the parametric sphere and torus (the same shapes as the implicit ones, parameterised), a surface
of revolution, Newell's Utah teapot, a Möbius strip and a figure-8 Klein bottle. They share the
parameter names of the others where the meaning is the same (``radius``, ``major_radius``,
``minor_radius``) and tessellate adaptively (``core.tessellation.tessellate``), with the exact
∂P/∂u × ∂P/∂v normals at the corners and (u, v) normalised to the domain as UVs.

- Revolution: the profile is at most :data:`MAX_PROFILE_POINTS` points (ρ, z) — radius from
  the Z axis and height — stored flat in ``profile`` (ρ₁, z₁, ρ₂, z₂, …); only the first
  ``profile_points`` are used, the rest are kept (raising the count brings them back). The core
  passes a Catmull–Rom spline through them (``core.Revolution``), bottom to top for an outward
  normal; a point with ρ = 0 at an end closes the surface there (a pole). A fixed small number
  of editable points is the simplest honest UI: every value the surface depends on is a visible
  property, checked like any other (radii ≥ 0, finite, consecutive points distinct, named by
  their 1-based number as the panel shows them).
- Teapot: ``height`` scales Newell's control points (3.15 tall, standing on z = 0) uniformly.
- The Möbius strip and the Klein bottle are non-orientable (the Klein bottle also passes
  through itself): their corner normals are those of the (u, v) each face was made from, so
  the two sides of the twisted seam carry opposite normals.

Adaptive tessellation costs more than the implicit families' grids, so each family has its own
default tolerance (``Family.default_tolerance``) chosen to keep an Add under about 2 s on two
cores, and the teapot a larger angle tolerance (:data:`ANGLE_TOLERANCES`).

Formula families
----------------
:data:`IMPLICIT_FORMULA` is F(x, y, z) = 0 inside the box ``box_min``..``box_max``
(``core.ImplicitFormula``, F < 0 inside); :data:`PARAMETRIC_FORMULA` is P(u, v) = (``formula_x``,
``formula_y``, ``formula_z``) over ``domain_u`` × ``domain_v`` with the seam flags
``periodic_u``/``periodic_v`` (``core.ParametricFormula``). Both take named parameters
(:data:`FORMULA_PARAMETERS`, (name, value) pairs; each value is an animatable property in
Blender). The texts are read by the core's own formula parser (``core.formula``): a stored text
is data, never code, whoever wrote the file. An error names the field it is in, and a text error
keeps its position (``formula_x: unknown function 'sinn' at column 7``). The presets of
``core.formula.presets`` are definitions of these two families (:func:`preset_values`).

Solids and shapes
-----------------
- Box: ``dimensions``, the full size along X, Y, Z (``core.Box`` takes half-extents, so it is
  ``Box(dimensions / 2)``). Full sizes, because that is what a Blender user reads everywhere
  else: the cube primitive's ``size`` is its edge length (2 by default) and the N panel's
  Dimensions are full sizes; the default 2 × 2 × 2 is Blender's default cube.
- Disc: ``radius`` and ``inner_radius`` (0: a full disc, else an annulus), in local XY facing +Z,
  like Blender's Circle with its fill (``core.Disc``).
- Superellipsoid: POV-Ray's ``superellipsoid { <e, n> }`` (``core.Superellipsoid``, of unit
  size) scaled to ``semi_axes`` along X, Y, Z (a ``core.Instance``), with ``exponent_e`` (the
  section in XY) and ``exponent_n`` (along Z) in ``SUPERELLIPSOID_EXPONENT_RANGE``
  (core/tolerances.py); 1 and 1 is an ellipsoid, small values approach a box.
- Supertoroid: ``major_radius``, ``minor_radius`` and the same two exponents
  (``core.Supertoroid``, Extra Objects' supertoroid as a solid).
- Partial shapes: the Sphere, Cylinder, Cone and Torus families (:data:`PARTIAL_FAMILIES`) take
  ``sweep_angle`` (PBRT's ``phimax``: the azimuth kept, from +X toward +Y, up to 360°) and
  ``height_range`` (the band of height kept, as two fractions from the bottom (0) to the top
  (1) of the primitive). New parameters on the existing families rather than new families,
  because a cut is a property of the same shape (the redo panel and the Object panel show it
  beside the radius, one family switch fewer); fractions rather than z values, so that the
  default (0, 1) means "the whole height" at any radius or depth and a cut stays where it is
  when the shape is resized. At the defaults the surface is the whole primitive itself, not a
  ``core.Partial`` of it, so existing objects mesh and intersect exactly as before. A cut
  primitive is ``core.Partial(whole, sweep_angle, (z_min, z_max))``: an open surface (no caps
  over the cuts, as PBRT's partial shapes have none); a capped cylinder's or cone's own caps
  are kept where the height band keeps their plane, as the core intersects them.

The Superellipsoid and Supertoroid are meshed on Barr's parameterisation
(``core.tessellation.superquadrics``), in well under a second at their default tolerance
(5e-3, the implicit formula's: a pinched exponent of 8 needs 40k faces at 1e-3) over most of the
exponent range; where a boxy section meets a pinched profile (one exponent 0.1 or less, the
other 3 or more) the grid's bound does not come down and the core refuses it with a message,
after up to tens of seconds at fine tolerances.
"""

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .. import core
from ..core.formula.presets import PRESETS
from ..core.implicit.quadric import classify_quadric
from ..core.parametric.teapot import teapot_control_points
from ..core.tessellation import tessellate
from .limits import (  # re-exported: importers read them as definition.<NAME>
    ANGLE_TOLERANCES as ANGLE_TOLERANCES,
    COEFFICIENT_RELATIVE_ZERO as COEFFICIENT_RELATIVE_ZERO,
    DEFAULT_TOLERANCE as DEFAULT_TOLERANCE,
    FLOAT32_MAX as FLOAT32_MAX,
    MAX_LENGTH as MAX_LENGTH,
    MAX_LEVELS as MAX_LEVELS,
    MAX_PROFILE_POINTS as MAX_PROFILE_POINTS,
    MAX_TOLERANCE as MAX_TOLERANCE,
    MIN_TOLERANCE as MIN_TOLERANCE,
    PRESET_TOLERANCES as PRESET_TOLERANCES,
)

#: Quadric kind whose surface is given by its coefficients (see the module docstring).
COEFFICIENTS = "COEFFICIENTS"

#: Quadric kinds as enum items (identifier, label, description): the canonical kinds of
#: ``core.Quadric.from_kind``, described by the core's implicit functions in the semi-axes
#: (a, b, c), then :data:`COEFFICIENTS`.
QUADRIC_KINDS = tuple(
    (kind, kind.replace("_", " ").title(), f"F = {formula}")
    for kind, formula in core.QUADRIC_KINDS.items()
) + (
    (
        COEFFICIENTS,
        "Coefficients",
        "F = xᵀAx + b·x + c with a symmetric A: classified as one of the kinds above, placed by a "
        "rotation and translation; the clip box is aligned with its principal axes and centred on "
        "its centre (a paraboloid's vertex)",
    ),
)

#: Parameters of a :data:`COEFFICIENTS` quadric (they are coefficients, not lengths).
COEFFICIENT_PARAMETERS = (
    "quadric_diagonal",
    "quadric_off_diagonal",
    "quadric_linear",
    "quadric_constant",
)


@dataclass(frozen=True)
class Family:
    """One family of analytic surfaces as the add-on offers it.

    Attributes
    ----------
    identifier : str
        Enum identifier stored in the property group (``'SPHERE'``, ...).
    label : str
        Name shown in menus and panels.
    icon : str
        Blender icon of the matching built-in primitive.
    parameters : tuple of str
        Property names of the family's parameters, in panel order.
    parametric : bool
        A parametric surface P(u, v) (listed under "Parametric" in the Add menu).
    defaults : mapping
        Defaults of this family's Add operator that differ from :data:`DEFAULTS` (the Klein
        bottle's radius must exceed 1.25).
    default_tolerance : float
        Default relative tolerance of its Add operator (see the module docstring).
    formula : bool
        A surface of the user's own formulas (listed under Add › Analytic Surface › Formula).
    """

    identifier: str
    label: str
    icon: str
    parameters: tuple
    parametric: bool = False
    defaults: dict = field(default_factory=dict)
    default_tolerance: float = DEFAULT_TOLERANCE
    formula: bool = False

    def default(self, name):
        """Default of parameter ``name`` for this family's Add operator."""
        if name == "tolerance":
            return self.default_tolerance
        return self.defaults.get(name, DEFAULTS.get(name))


#: Height of Newell's teapot as given (z from 0 to 3.15): ``height`` scales it by height / this.
TEAPOT_HEIGHT = 3.15

#: Families of the user's formulas.
IMPLICIT_FORMULA = "IMPLICIT_FORMULA"
PARAMETRIC_FORMULA = "PARAMETRIC_FORMULA"

#: Definition parameter holding a formula family's named parameters: in values, a tuple of
#: (name, value) pairs in panel order; in Blender, a collection of name + value items.
FORMULA_PARAMETERS = "formula_parameters"

#: The formula text properties and the variables each is a formula of.
FORMULA_TEXTS = {
    "formula": ("x", "y", "z"),
    "formula_x": ("u", "v"),
    "formula_y": ("u", "v"),
    "formula_z": ("u", "v"),
}

#: Largest number of named parameters of one formula surface (a panel list, not a program).
MAX_FORMULA_PARAMETERS = 32

#: Longest parameter name, in characters (errors quote the name: a stored name of any length
#: would make the panel's message as long).
MAX_PARAMETER_NAME = 64

#: The families: the implicit ones, then the parametric ones, then the formula ones, then the
#: solids of issue 13. This is the order of the family enum's stored numbers, so a family is
#: only ever appended; the Add menu's order is ``operators.add.classes``.
FAMILIES = {
    family.identifier: family
    for family in (
        Family("SPHERE", "Sphere", "MESH_UVSPHERE", ("radius", "sweep_angle", "height_range")),
        Family("PLANE", "Plane", "MESH_PLANE", ("size",)),
        Family(
            "CYLINDER",
            "Cylinder",
            "MESH_CYLINDER",
            ("radius", "depth", "caps", "sweep_angle", "height_range"),
        ),
        Family(
            "CONE",
            "Cone",
            "MESH_CONE",
            ("radius1", "radius2", "depth", "caps", "sweep_angle", "height_range"),
        ),
        Family(
            "TORUS",
            "Torus",
            "MESH_TORUS",
            ("major_radius", "minor_radius", "sweep_angle", "height_range"),
        ),
        Family(
            "QUADRIC",
            "Quadric",
            "SPHERE",
            ("quadric_kind", "semi_axes", *COEFFICIENT_PARAMETERS, "clip_box"),
        ),
        Family(
            "PARAMETRIC_SPHERE",
            "Parametric Sphere",
            "SURFACE_NSPHERE",
            ("radius",),
            parametric=True,
        ),
        Family(
            "PARAMETRIC_TORUS",
            "Parametric Torus",
            "SURFACE_NTORUS",
            ("major_radius", "minor_radius"),
            parametric=True,
        ),
        Family(
            "REVOLUTION", "Revolution", "MOD_SCREW", ("profile_points", "profile"), parametric=True
        ),
        Family(
            "TEAPOT",
            "Teapot",
            "SURFACE_NSURFACE",
            ("height",),
            parametric=True,
            default_tolerance=2e-3,
        ),
        Family(
            "MOBIUS", "Möbius Strip", "SURFACE_NCURVE", ("radius", "half_width"), parametric=True
        ),
        Family(
            "KLEIN_BOTTLE",
            "Klein Bottle",
            "SURFACE_NCYLINDER",
            ("radius",),
            parametric=True,
            defaults={"radius": 2.0},
            default_tolerance=2e-3,
        ),
        # Formula families: see "Formula families" in the module docstring. The default
        # tolerances keep an Add of every preset under about 2 s (test_formula_presets.py).
        Family(
            IMPLICIT_FORMULA,
            "Implicit Formula",
            "META_BALL",
            ("formula", "box_min", "box_max", FORMULA_PARAMETERS),
            default_tolerance=5e-3,
            formula=True,
        ),
        Family(
            PARAMETRIC_FORMULA,
            "Parametric Formula",
            "SURFACE_NSURFACE",
            (
                "formula_x",
                "formula_y",
                "formula_z",
                "domain_u",
                "domain_v",
                "periodic_u",
                "periodic_v",
                FORMULA_PARAMETERS,
            ),
            parametric=True,
            default_tolerance=2e-3,
            formula=True,
        ),
        # Solids and shapes of issue 13 (see "Solids and shapes" in the module docstring).
        # Appended, not inserted in menu order: the family enum stores each family's index,
        # so an earlier family keeps its number in saved files; the Add menu orders them
        # (``operators.add.classes``).
        Family("BOX", "Box", "MESH_CUBE", ("dimensions",)),
        Family("DISC", "Disc", "MESH_CIRCLE", ("radius", "inner_radius")),
        Family(
            "SUPERELLIPSOID",
            "Superellipsoid",
            "META_CUBE",
            ("semi_axes", "exponent_e", "exponent_n"),
            default_tolerance=5e-3,
        ),
        Family(
            "SUPERTOROID",
            "Supertoroid",
            "MESH_TORUS",
            ("major_radius", "minor_radius", "exponent_e", "exponent_n"),
            default_tolerance=5e-3,
        ),
    )
}

#: The solids and shapes of issue 13 with families of their own; their Add reports name the
#: fields by their UI labels (``Dimensions must be ...``), as the formula families' do.
SOLID_FAMILIES = ("BOX", "DISC", "SUPERELLIPSOID", "SUPERTOROID")

#: The parameters that cut a primitive of :data:`PARTIAL_FAMILIES`.
PARTIAL_PARAMETERS = ("sweep_angle", "height_range")

#: Families whose primitive can be cut to a sector and a height band (``core.Partial``); their
#: ``sweep_angle`` and ``height_range`` are the last parameters (see the module docstring).
PARTIAL_FAMILIES = ("SPHERE", "CYLINDER", "CONE", "TORUS")

#: Full turn: a ``sweep_angle`` of this keeps every azimuth.
FULL_TURN = 2.0 * np.pi

#: Families whose exact normal is undefined along creases (an exponent above 2): the core's
#: mesh gives those corners the limit normal from their face; any corner still undefined takes
#: its face's normal, as the formula families' do (:func:`_fill_undefined_normals`).
CREASED_FAMILIES = ("SUPERELLIPSOID", "SUPERTOROID")

#: Default value of every parameter; equal to Blender's primitive operators where they exist.
DEFAULTS = {
    "radius": 1.0,
    "size": 2.0,
    "depth": 2.0,
    "caps": True,
    "radius1": 1.0,
    "radius2": 0.0,
    "major_radius": 1.0,
    "minor_radius": 0.25,
    "quadric_kind": "ELLIPSOID",
    "semi_axes": (1.0, 1.0, 1.0),
    "clip_box": (2.0, 2.0, 2.0),
    # The unit sphere x² + y² + z² − 1 = 0.
    "quadric_diagonal": (1.0, 1.0, 1.0),
    "quadric_off_diagonal": (0.0, 0.0, 0.0),
    "quadric_linear": (0.0, 0.0, 0.0),
    "quadric_constant": -1.0,
    "half_width": 0.4,
    "height": 2.0,  # the teapot, about as tall as Blender's default objects are wide
    # A vase standing on z = 0: closed bottom (ρ = 0), bulge, neck, lip; the last two points are
    # kept for a larger profile_points.
    "profile_points": 6,
    "profile": (0.0, 0.0, 0.5, 0.0, 0.6, 0.4, 0.35, 1.1, 0.3, 1.5, 0.45, 1.8, 0.5, 1.9, 0.55, 2.0),
    # Formula families: the unit sphere as F, and a torus (major radius 1, minor 0.25) as P.
    "formula": "x^2 + y^2 + z^2 - 1",
    "box_min": (-1.2, -1.2, -1.2),
    "box_max": (1.2, 1.2, 1.2),
    "formula_x": "(1 + 0.25*cos(v))*cos(u)",
    "formula_y": "(1 + 0.25*cos(v))*sin(u)",
    "formula_z": "0.25*sin(v)",
    "domain_u": (0.0, 6.283185307179586),
    "domain_v": (0.0, 6.283185307179586),
    "periodic_u": True,
    "periodic_v": True,
    FORMULA_PARAMETERS: (),
    # Solids and shapes: Blender's default cube (2 × 2 × 2), a disc of radius 1 with no hole,
    # POV-Ray's superellipsoid <1, 1> (a sphere), the whole sweep and height of a primitive.
    "dimensions": (2.0, 2.0, 2.0),
    "inner_radius": 0.0,
    "exponent_e": 1.0,
    "exponent_n": 1.0,
    "sweep_angle": FULL_TURN,
    "height_range": (0.0, 1.0),
}

#: Parameters holding vectors (read as tuples of float): 3-vectors, ranges and ``profile``.
VECTOR_PARAMETERS = frozenset(
    name
    for name, value in DEFAULTS.items()
    if isinstance(value, tuple) and name != FORMULA_PARAMETERS
)

#: Boolean parameters.
BOOLEAN_PARAMETERS = frozenset(name for name, value in DEFAULTS.items() if isinstance(value, bool))


def family_values(family, source):
    """Read a family's parameter values from any object with those attributes.

    Parameters
    ----------
    family : str
        Family identifier, a key of :data:`FAMILIES`.
    source : object
        Operator, property group or namespace having the parameters as attributes.

    Returns
    -------
    dict
        Parameter name to plain Python value (vectors as tuples of float).
    """
    values = {}
    for name in _family(family).parameters:
        value = getattr(source, name)
        if name in VECTOR_PARAMETERS:
            value = tuple(float(component) for component in value)
        elif name == "quadric_constant":
            value = float(value)
        elif name == FORMULA_PARAMETERS:
            value = tuple((key, intended_float(number)) for key, number in parameter_pairs(value))
        if name in ("domain_u", "domain_v", "height_range"):
            value = tuple(intended_float(component) for component in value)
        if name == "sweep_angle":
            value = intended_float(value)  # 2π stored as float32 reads back as 2π
        values[name] = value
    return values


#: Multiples of this are recognised in float32 values (:func:`intended_float`): π/12 covers
#: the ranges of periodic parameterisations (2π, π, 4π, 6π, π/2, π/3, π/4, π/6).
_PI_STEP = np.pi / 12.0


def intended_float(value):
    """The float64 a float32 property value stands for: a multiple of π/12 or a short decimal.

    Blender stores a FloatProperty as float32, so 2π comes back as 6.2831854820251465, 1.7e-7
    beyond 2π: the seam check of a periodic domain (which compares P at both ends to float64
    accuracy) then fails, and a preset's k = π would not be π. A stored value is therefore read
    as the multiple of π/12 with the same float32 value if there is one, else as the shortest
    decimal with that float32 value (0.1 for 0.10000000149). Either differs from the stored value
    by less than its float32 rounding, so nothing a user can set is changed.

    Parameters
    ----------
    value : float

    Returns
    -------
    float
    """
    value = float(value)
    if not abs(value) <= FLOAT32_MAX:  # NaN, inf, beyond float32: not a float32 value
        return value
    stored = np.float32(value)
    if float(stored) != value:
        return value  # not a float32 value: already what was meant (a float64 from Python)
    multiple = round(value / _PI_STEP) * _PI_STEP
    if multiple != 0.0 and np.float32(multiple) == stored:
        return float(multiple)
    return float(str(stored))  # NumPy prints the shortest decimal that reads back as it


def parameter_pairs(items):
    """A formula family's named parameters as a tuple of (name, value) pairs.

    Parameters
    ----------
    items : iterable
        Blender collection items with ``name`` and ``value`` (``Object.analytic_surface
        .formula_parameters``), (name, value) pairs, or a mapping of names to values (the
        stored "in force" record).

    Returns
    -------
    tuple of (str, float)
        In the given order; duplicates are kept (:func:`surface_from_values` refuses them).
    """
    if hasattr(items, "items") and not hasattr(items, "foreach_get"):
        items = items.items()  # a mapping (a Blender collection also has .items(): pairs)
    pairs = []
    for item in items:
        if isinstance(item, (tuple, list)):
            name, value = item
        else:
            name, value = item.name, item.value
        pairs.append((str(name), float(value)))
    return tuple(pairs)


def surface_from_values(family, values):
    """Build the core surface of a definition, in the object's local frame.

    This is what anything that intersects an object's analytic surface should use (wrapped in
    ``core.Instance(surface, matrix_world)`` for world-space rays).

    Parameters
    ----------
    family : str
        Family identifier, a key of :data:`FAMILIES`.
    values : mapping
        Parameter values by name (see :func:`family_values`).

    Returns
    -------
    core surface or core.Instance
        ``core.Sphere``, ``core.Plane``, ... built from the values; for a :data:`COEFFICIENTS`
        quadric a ``core.Instance`` of its canonical quadric (see :func:`coefficient_quadric`),
        which has the same ``intersect``, ``occluded`` and ``bounds`` and tessellates the same way.

    Raises
    ------
    ValueError
        If a value is invalid; the message names the parameter (raised by the core constructors),
        or, for coefficients that are not an ellipsoid, hyperboloid or paraboloid, what they are.
    """
    family = _family(family).identifier
    if _family(family).formula:
        return formula_surface(family, values)
    if _family(family).parametric:
        return _parametric_surface(family, values)
    coefficients = family == "QUADRIC" and values["quadric_kind"] == COEFFICIENTS
    _check_lengths(
        {
            name: value
            for name, value in values.items()
            if name not in COEFFICIENT_PARAMETERS and not (coefficients and name == "semi_axes")
        }
    )
    if family in PARTIAL_FAMILIES:
        return partial_surface(_whole_primitive(family, values), values)
    if family == "PLANE":
        return core.Plane(size=values["size"])
    if family in SOLID_FAMILIES:
        return _solid_surface(family, values)
    if coefficients:
        return coefficient_quadric(values)
    try:
        return core.Quadric.from_kind(
            values["quadric_kind"], semi_axes=values["semi_axes"], clip_box=values["clip_box"]
        )
    except ValueError as error:
        message = str(error)
        if message[:2] in ("a ", "b ", "c "):  # the core names the semi-axes a, b, c
            raise ValueError(f"semi_axes: {message}") from None
        raise


def _whole_primitive(family, values):
    """The whole sphere, cylinder, cone or torus of a definition (before any cut)."""
    if family == "SPHERE":
        return core.Sphere(radius=values["radius"])
    if family == "CYLINDER":
        return core.Cylinder(radius=values["radius"], depth=values["depth"], caps=values["caps"])
    if family == "CONE":
        return core.Cone(
            radius1=values["radius1"],
            radius2=values["radius2"],
            depth=values["depth"],
            caps=values["caps"],
        )
    return core.Torus(major_radius=values["major_radius"], minor_radius=values["minor_radius"])


def is_whole(values):
    """Whether a definition's ``sweep_angle`` and ``height_range`` keep the whole primitive.

    Values without them (an older script's) keep it too.
    """
    sweep = values.get("sweep_angle", FULL_TURN)
    band = tuple(values.get("height_range", (0.0, 1.0)))
    return sweep == FULL_TURN and band == (0.0, 1.0)


def partial_surface(whole, values):
    """``whole`` cut to its ``sweep_angle`` and ``height_range`` (``core.Partial``).

    When they keep all of it, ``whole`` itself is returned, so an uncut primitive is exactly
    what it was before.

    Parameters
    ----------
    whole : core.Sphere, core.Cylinder, core.Cone or core.Torus
    values : mapping
        ``sweep_angle`` (radians, in (0, 2π]) and ``height_range`` (two fractions
        0 ≤ low < high ≤ 1 of the primitive's height, from its bottom).

    Returns
    -------
    core surface
        ``whole`` or ``core.Partial(whole, sweep_angle, (z_min, z_max))`` with
        z = bottom + fraction · (top − bottom) of ``whole.bounds()``.

    Raises
    ------
    ValueError
        Naming ``sweep_angle`` or ``height_range``.
    """
    if is_whole(values):
        return whole
    sweep = float(values["sweep_angle"])
    if not 0.0 < sweep <= FULL_TURN:  # NaN fails too
        raise ValueError(
            f"sweep_angle must be above 0° and at most 360°, got {np.degrees(sweep):g}°"
        )
    low, high = (float(f) for f in values["height_range"])
    if not 0.0 <= low < high <= 1.0:  # NaN fails too
        raise ValueError(
            f"height_range must be two fractions of the height from 0 to 1, the "
            f"first below the second, got ({low:g}, {high:g})"
        )
    bottom, top = (float(corner[2]) for corner in whole.bounds())
    # The ends of the band exactly at the primitive's own ends where the fraction is 0 or 1.
    z_min = bottom if low == 0.0 else bottom + low * (top - bottom)
    z_max = top if high == 1.0 else bottom + high * (top - bottom)
    return core.Partial(whole, phi_max=sweep, z_range=(z_min, z_max))


def _solid_surface(family, values):
    """The core surface of a Box, Disc, Superellipsoid or Supertoroid definition."""
    if family == "BOX":
        dimensions = np.asarray(values["dimensions"], dtype=np.float64)
        if dimensions.shape != (3,) or not (dimensions > 0.0).all():  # NaN fails too
            raise ValueError(
                f"dimensions must be three positive lengths (the box's full size "
                f"along X, Y, Z), got {_plain_vector(values['dimensions'])}"
            )
        return core.Box(size=0.5 * dimensions)
    if family == "DISC":
        return core.Disc(radius=values["radius"], inner_radius=values["inner_radius"])
    try:
        if family == "SUPERTOROID":
            return core.Supertoroid(
                values["major_radius"],
                values["minor_radius"],
                e=values["exponent_e"],
                n=values["exponent_n"],
            )
        semi_axes = np.asarray(values["semi_axes"], dtype=np.float64)
        if semi_axes.shape != (3,) or not (semi_axes > 0.0).all():  # NaN fails too
            raise ValueError(
                f"semi_axes must be three positive lengths, got "
                f"{_plain_vector(values['semi_axes'])}"
            )
        unit = core.Superellipsoid(e=values["exponent_e"], n=values["exponent_n"])
    except ValueError as error:
        # The core names the exponents e and n (POV-Ray's names); the fields are exponent_e/_n.
        message = str(error)
        if message[:2] in ("e ", "n "):
            raise ValueError(f"exponent_{message[0]}{message[1:]}") from None
        raise
    # The unit superellipsoid scaled to its semi-axes along local X, Y, Z.
    return core.Instance(unit, np.diag([*semi_axes, 1.0]))


def _plain_vector(vector):
    """A vector in a message: ``(1, -2, 3)``."""
    return "(" + ", ".join(f"{float(c):g}" for c in vector) + ")"


def _parametric_surface(family, values):
    """The ``core.parametric`` surface of a parametric family's values (module docstring)."""
    if family == "REVOLUTION":
        return core.Revolution(profile_from_values(values))
    _check_lengths(values)
    if family == "PARAMETRIC_SPHERE":
        return core.ParametricSphere(radius=values["radius"])
    if family == "PARAMETRIC_TORUS":
        return core.ParametricTorus(
            major_radius=values["major_radius"], minor_radius=values["minor_radius"]
        )
    if family == "TEAPOT":
        height = float(values["height"])
        if not height > 0.0:  # NaN too
            raise ValueError(f"height must be positive, got {values['height']!r}")
        return core.BezierPatches(teapot_control_points() * (height / TEAPOT_HEIGHT))
    if family == "MOBIUS":
        return core.Mobius(radius=values["radius"], half_width=values["half_width"])
    return core.KleinBottle(radius=values["radius"])


def profile_from_values(values):
    """The (k, 2) profile (ρ, z) of a surface of revolution's values, checked.

    Parameters
    ----------
    values : mapping
        With ``profile_points`` k (2 ≤ k ≤ :data:`MAX_PROFILE_POINTS`) and ``profile``, the flat
        (ρ₁, z₁, ρ₂, z₂, …) of which the first 2k values are used.

    Returns
    -------
    (k, 2) float64

    Raises
    ------
    ValueError
        For a count out of range, naming the point (numbered from 1, as the panel shows them)
        that is not finite, too large, has a negative radius or repeats the previous one, and
        for a profile lying entirely on the axis (every ρ = 0: no surface, no normals).
    """
    count = values["profile_points"]
    if not (isinstance(count, int) and 2 <= count <= MAX_PROFILE_POINTS):
        raise ValueError(
            f"profile_points must be between 2 and {MAX_PROFILE_POINTS}, got {count!r}"
        )
    flat = np.asarray(values["profile"], dtype=np.float64)
    if flat.shape != (2 * MAX_PROFILE_POINTS,):
        raise ValueError(f"profile must hold {2 * MAX_PROFILE_POINTS} values, got {flat.shape}")
    points = flat[: 2 * count].reshape(count, 2)
    for number, (rho, z) in enumerate(points, start=1):
        if not (np.isfinite(rho) and np.isfinite(z)):
            raise ValueError(f"profile point {number} must be finite, got ({rho:g}, {z:g})")
        if max(abs(rho), abs(z)) > MAX_LENGTH:
            raise ValueError(
                f"profile point {number} must be at most {MAX_LENGTH:g} in size, "
                f"got ({rho:g}, {z:g})"
            )
        if rho < 0.0:
            raise ValueError(
                f"profile point {number}: the radius (ρ) must not be negative, got {rho:g}"
            )
        if number > 1 and (rho, z) == tuple(points[number - 2]):
            raise ValueError(f"profile points {number - 1} and {number} are the same point")
    if not (points[:, 0] > 0.0).any():
        raise ValueError(
            "profile: every point lies on the Z axis (all radii ρ are 0), which "
            "revolves into a line, not a surface; give at least one point a "
            "radius above 0"
        )
    return points


def quadric_coefficients(values):
    """The (A, b, c) of a coefficient quadric's values, checked to be finite.

    Parameters
    ----------
    values : mapping
        With ``quadric_diagonal`` (A_xx, A_yy, A_zz), ``quadric_off_diagonal`` (A_xy, A_xz,
        A_yz), ``quadric_linear`` (b) and ``quadric_constant`` (c).

    Returns
    -------
    A : (3, 3) float64, symmetric
    b : (3,) float64
    c : float

    Raises
    ------
    ValueError
        Naming the parameter holding a NaN or infinite value. Blender clamps an infinite property
        value to the float32 maximum, so that magnitude counts as infinite too.
    """
    for name in COEFFICIENT_PARAMETERS:
        components = np.atleast_1d(np.asarray(values[name], dtype=np.float64))
        if not (np.abs(components) < FLOAT32_MAX).all():  # NaN fails the comparison
            shown = values[name] if components.size > 1 else float(components[0])
            raise ValueError(f"{name} must be finite, got {shown!r}")
    xx, yy, zz = values["quadric_diagonal"]
    xy, xz, yz = values["quadric_off_diagonal"]
    A = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], dtype=np.float64)
    linear = np.array(values["quadric_linear"], dtype=np.float64)
    return A, linear, float(values["quadric_constant"])


def classify_coefficients(values):
    """Classify a coefficient quadric: ``classify_quadric`` at :data:`COEFFICIENT_RELATIVE_ZERO`.

    The core fixes the frame choices the eigen-decomposition leaves open (canonical x along the
    longer transverse semi-axis; the saddle oriented by +∇F of the given coefficients), so the
    clip box and the normals do not depend on the overall sign of the coefficients or on the
    signs of the eigenvectors LAPACK returns. The other kinds keep the canonical orientation
    whatever the sign of F: the normal leaves the solid side, where F_kind < 0.

    Returns
    -------
    kind : str
        A canonical kind, a key of ``core.QUADRIC_KINDS``.
    semi_axes : (3,) float
    local_from_canonical : (4, 4) float
        Proper rigid map placing ``core.Quadric.from_kind(kind, semi_axes)`` on F = 0.

    Raises
    ------
    ValueError
        For non-finite coefficients (naming the parameter) and for empty or degenerate quadrics
        (cones, cylinders, plane pairs, imaginary ellipsoids), naming what they are.
    """
    A, b, c = quadric_coefficients(values)
    return classify_quadric(A, b, c, relative_zero=COEFFICIENT_RELATIVE_ZERO)


def coefficient_quadric(values):
    """The placed canonical quadric of a :data:`COEFFICIENTS` definition.

    ``core.Quadric.from_coefficients(A, b, c, clip_box)`` classified at
    :data:`COEFFICIENT_RELATIVE_ZERO`, because the coefficients come from float32 properties
    (see the module docstring).

    Returns
    -------
    core.Instance
        ``Instance(canonical_quadric, local_from_canonical)``: the canonical quadric clipped to
        ``clip_box`` half-extents along its principal axes (Z along the axis of a hyperboloid or
        paraboloid, X along the longer transverse semi-axis), centred on its centre (the vertex
        of a paraboloid; an ellipsoid ignores the clip box), placed by a rigid map.

    Raises
    ------
    ValueError
        See :func:`classify_coefficients`; also for an invalid clip box and for a surface reaching
        farther than :data:`MAX_LENGTH` from the origin.
    """
    A, b, c = quadric_coefficients(values)
    instance = core.Quadric.from_coefficients(
        A, b, c, clip_box=values["clip_box"], relative_zero=COEFFICIENT_RELATIVE_ZERO
    )
    kind = instance.surface.kind
    reach = float(np.max(np.abs(np.concatenate(instance.bounds()))))
    if not reach <= MAX_LENGTH:
        raise ValueError(
            f"the quadric ({kind_label(kind)}) reaches {reach:g} from the origin, more than "
            f"{MAX_LENGTH:g}: its centre or size is too large for a preview mesh"
        )
    return instance


def formula_parameters(values):
    """The named parameters of a formula definition as a dict, checked.

    Returns
    -------
    dict of str to float

    Raises
    ------
    ValueError
        Starting with ``formula_parameters`` and naming the parameter by its 1-based number as
        the panel lists them: more than :data:`MAX_FORMULA_PARAMETERS`, a name longer than
        :data:`MAX_PARAMETER_NAME` characters, a name the formula
        language refuses (not an ASCII identifier, a constant or function, a variable of the
        family), a name given twice, a value that is not finite (or the float32 maximum, to
        which Blender clamps an infinite value).
    """
    pairs = parameter_pairs(values.get(FORMULA_PARAMETERS, ()))
    if len(pairs) > MAX_FORMULA_PARAMETERS:
        raise ValueError(
            f"{FORMULA_PARAMETERS}: at most {MAX_FORMULA_PARAMETERS} parameters, got {len(pairs)}"
        )
    checked = {}
    for number, (name, value) in enumerate(pairs, start=1):
        if len(name) > MAX_PARAMETER_NAME:
            raise ValueError(
                f"{FORMULA_PARAMETERS}: parameter {number} "
                f"({name[: MAX_PARAMETER_NAME // 2]!r}…, {len(name)} characters) "
                f"needs a name of at most {MAX_PARAMETER_NAME} characters"
            )
        where = f"{FORMULA_PARAMETERS}: parameter {number} ({name!r})"
        if name in checked:
            raise ValueError(f"{where} has the same name as an earlier one")
        if not abs(value) < FLOAT32_MAX:  # NaN fails the comparison
            raise ValueError(f"{where} must be finite, got {value:g}")
        checked[name] = value
    return checked


def _parsed(name, text, variables, parameters):
    """Parse one formula text, its errors naming the property (``formula_x: unknown ...``).

    The parse is ``core.formula.parse``: the project's own tokenizer and parser, never Python's
    ``eval``, ``exec`` or ``compile`` (a stored text is data from whoever wrote the file).
    """
    if not isinstance(text, str):
        raise ValueError(f"{name} must be a formula text, got {type(text).__name__}")
    try:
        return core.parse_formula(text, variables=variables, parameters=parameters)
    except core.FormulaError as error:
        # The same error (position, text and hint kept), naming the field it came from.
        raise core.FormulaError(
            f"{name}: {error.reason}", error.position, error.text, error.hint
        ) from None


def _checked_parameters(values, variables):
    """:func:`formula_parameters`, also refused by the formula language's own name rules."""
    parameters = formula_parameters(values)
    for number, (name, value) in enumerate(parameters.items(), start=1):
        try:
            core.parse_formula("0", variables=variables, parameters={name: value})
        except ValueError as error:
            message = str(error).replace(f"parameters[{name!r}]", "it")
            raise ValueError(
                f"{FORMULA_PARAMETERS}: parameter {number} ({name!r}): {message}"
            ) from None
    return parameters


def _checked_range(name, pair, size):
    """A box corner or a (min, max) range as floats, finite and within :data:`MAX_LENGTH`."""
    components = np.asarray(pair, dtype=np.float64).reshape(-1)
    if components.shape != (size,):
        raise ValueError(f"{name} must hold {size} numbers, got {len(components)}")
    if not (np.abs(components) <= MAX_LENGTH).all():  # NaN and inf fail the comparison
        raise ValueError(
            f"{name} must be finite and at most {MAX_LENGTH:g} in size, got "
            f"({', '.join(f'{c:g}' for c in components)})"
        )
    return tuple(float(c) for c in components)


def formula_surface(family, values):
    """The core surface of a formula family's values.

    Parameters
    ----------
    family : str
        :data:`IMPLICIT_FORMULA` or :data:`PARAMETRIC_FORMULA`.
    values : mapping
        ``formula`` (F of x, y, z), ``box_min`` and ``box_max`` (3,) for the implicit family;
        ``formula_x``, ``formula_y``, ``formula_z`` (of u, v), ``domain_u`` and ``domain_v``
        (min, max), ``periodic_u`` and ``periodic_v`` for the parametric one; and
        :data:`FORMULA_PARAMETERS` for both.

    Returns
    -------
    core.ImplicitFormula or core.ParametricFormula

    Raises
    ------
    core.FormulaError
        For a text outside the formula language: a ``ValueError`` whose message starts with
        the field (``formula_y: unknown function 'sinn' at column 7; did you mean 'sin'?``)
        and whose ``position`` is the 0-based index in that text.
    ValueError
        For bad parameters, box or domain, or seams that do not match, naming the field.
    """
    if family == IMPLICIT_FORMULA:
        variables = FORMULA_TEXTS["formula"]
        parameters = _checked_parameters(values, variables)
        lo = _checked_range("box_min", values["box_min"], 3)
        hi = _checked_range("box_max", values["box_max"], 3)
        thin = [axis for axis, low, high in zip("XYZ", lo, hi, strict=True) if not low < high]
        if thin:
            raise ValueError(f"box_max must exceed box_min on every axis, not on {', '.join(thin)}")
        formula = _parsed("formula", values["formula"], variables, parameters)
        return core.ImplicitFormula(formula, bounds=(lo, hi))
    variables = FORMULA_TEXTS["formula_x"]
    parameters = _checked_parameters(values, variables)
    domain = []
    for name in ("domain_u", "domain_v"):
        low, high = _checked_range(name, values[name], 2)
        if not low < high:
            raise ValueError(
                f"{name} must have its minimum below its maximum, got ({low:g}, {high:g})"
            )
        domain.append((low, high))
    texts = []
    for name in ("formula_x", "formula_y", "formula_z"):
        _parsed(name, values[name], variables, parameters)  # errors name the field
        texts.append(values[name])
    return core.ParametricFormula(
        texts,
        domain=tuple(domain),
        parameters=parameters,
        periodic_u=bool(values["periodic_u"]),
        periodic_v=bool(values["periodic_v"]),
    )


def preset_values(name):
    """A preset's definition values for its family (``core.formula.presets.PRESETS``).

    Returns
    -------
    family : str
        :data:`IMPLICIT_FORMULA` or :data:`PARAMETRIC_FORMULA`.
    values : dict
        The family's parameter values (see :func:`formula_surface`).
    """
    preset = PRESETS[name]
    pairs = tuple((key, float(value)) for key, value in preset.parameters.items())
    if preset.kind == "IMPLICIT":
        lo, hi = preset.region
        return IMPLICIT_FORMULA, {
            "formula": preset.formulas[0],
            "box_min": tuple(lo),
            "box_max": tuple(hi),
            FORMULA_PARAMETERS: pairs,
        }
    (u0, u1), (v0, v1) = preset.region
    fx, fy, fz = preset.formulas
    return PARAMETRIC_FORMULA, {
        "formula_x": fx,
        "formula_y": fy,
        "formula_z": fz,
        "domain_u": (u0, u1),
        "domain_v": (v0, v1),
        "periodic_u": bool(preset.periodic[0]),
        "periodic_v": bool(preset.periodic[1]),
        FORMULA_PARAMETERS: pairs,
    }


def preset_tolerance(name):
    """The relative tolerance a preset's Add starts from.

    Parameters
    ----------
    name : str
        A preset's name (see :func:`preset_values`).

    Returns
    -------
    float
        Its entry in :data:`PRESET_TOLERANCES`, else its family's default tolerance.
    """
    family, _values = preset_values(name)
    return PRESET_TOLERANCES.get(name, FAMILIES[family].default_tolerance)


def presets_of(family):
    """Names of the presets of one formula family, in menu order."""
    kind = "IMPLICIT" if family == IMPLICIT_FORMULA else "PARAMETRIC"
    return [name for name, preset in PRESETS.items() if preset.kind == kind]


def kind_label(kind):
    """Display name of a quadric kind: ``'HYPERBOLOID_ONE_SHEET'`` → ``'Hyperboloid One Sheet'``."""
    return next(label for identifier, label, _ in QUADRIC_KINDS if identifier == kind)


def shown_parameters(family, quadric_kind=None):
    """Names of the parameters that shape the surface, in panel order.

    Parameters
    ----------
    family : str
        Family identifier.
    quadric_kind : str, optional
        The quadric kind, for ``'QUADRIC'``: the ellipsoid has no clip box, the coefficient
        kind shows its coefficients instead of semi-axes.
    """
    names = list(_family(family).parameters)
    if family != "QUADRIC":
        return names
    if quadric_kind == COEFFICIENTS:
        return ["quadric_kind", *COEFFICIENT_PARAMETERS, "clip_box"]
    names = ["quadric_kind", "semi_axes"]
    if quadric_kind != "ELLIPSOID":  # bounded: the core ignores its clip box
        names.append("clip_box")
    return names


def check_tolerance(tolerance):
    """Return the relative tolerance as a float after checking its range.

    Raises
    ------
    ValueError
        Unless ``MIN_TOLERANCE <= tolerance <= MAX_TOLERANCE`` (NaN is refused too), compared
        in float32: Blender stores the property as float32, so the limit 0.1 typed into the
        field reads back as 0.10000000149; a value that rounds to a limit is that limit.
    """
    tolerance = float(tolerance)
    stored = np.float32(tolerance)
    if not np.float32(MIN_TOLERANCE) <= stored <= np.float32(MAX_TOLERANCE):  # NaN fails
        raise ValueError(
            f"tolerance must be between {MIN_TOLERANCE:g} and {MAX_TOLERANCE:g} "
            f"(a fraction of the surface's size), got {tolerance:g}"
        )
    return min(max(tolerance, MIN_TOLERANCE), MAX_TOLERANCE)


def surface_size(surface):
    """Largest half-extent of a surface's local bounding box: the scale of a relative tolerance.

    Raises
    ------
    ValueError
        If the surface is unbounded (a quadric needs a clip box) or flat to a point.
    """
    lower_local, upper_local = (np.asarray(corner, dtype=np.float64) for corner in surface.bounds())
    size = 0.5 * float(np.max(upper_local - lower_local))
    if not np.isfinite(size):
        raise ValueError("clip_box is needed: the surface is unbounded")
    if size <= 0.0:
        raise ValueError("the surface has no extent")
    return size


@dataclass(frozen=True)
class Preview:
    """A checked definition with its tessellation.

    Attributes
    ----------
    surface : core surface or core.Instance
        The analytic surface, local frame (see :func:`surface_from_values`).
    mesh : core tessellation
        Result of ``core.tessellation.tessellate``.
    absolute_tolerance : float
        Tolerance handed to the core, in local units.
    family, values, tolerance
        The definition it was built from (what is "in force" once it is written).
    """

    surface: object
    mesh: object
    absolute_tolerance: float
    family: str = ""
    values: dict = field(default_factory=dict)
    tolerance: float = DEFAULT_TOLERANCE


def build_preview(family, values, tolerance):
    """Check a definition and tessellate it.

    Parameters
    ----------
    family : str
        Family identifier.
    values : mapping
        Parameter values by name.
    tolerance : float
        Relative tolerance (see the module docstring).

    Returns
    -------
    Preview
        Surface, tessellation and the absolute tolerance used.

    Raises
    ------
    ValueError
        If any parameter or the tolerance is invalid, or the surface is degenerate (its mesh has
        NaN positions or normals); nothing in Blender has been touched then.
    """
    surface = surface_from_values(family, values)
    relative_tolerance = check_tolerance(tolerance)
    absolute_tolerance = relative_tolerance * surface_size(surface)
    options = {}
    if family in ANGLE_TOLERANCES:
        options["angle_tolerance"] = ANGLE_TOLERANCES[family]
    try:
        mesh = (
            tessellate(surface, absolute_tolerance, max_level=MAX_LEVELS[family], **options)
            if family in MAX_LEVELS
            else tessellate(surface, absolute_tolerance, **options)
        )
    except ValueError:
        if family not in MAX_LEVELS:
            raise
        # The shallower tree cannot reach the tolerance: the core's full depth may (slower).
        mesh = tessellate(surface, absolute_tolerance, **options)
    if _family(family).formula or family in CREASED_FAMILIES:
        mesh = _fill_undefined_normals(mesh)
    if mesh.face_count == 0:
        # An implicit formula whose zero set misses the box, or whose every piece is thinner
        # than the octree's cells at this tolerance (the core says so in ``segments``).
        leaf = getattr(mesh, "segments", {}) or {}
        leaf = leaf.get("leaf_size") if isinstance(leaf, dict) else None
        cells = f" of {leaf:.3g}" if isinstance(leaf, float) else ""
        raise ValueError(
            f"no part of the surface was found at this tolerance: F = 0 may not pass through "
            f"the box, or every piece of it is thinner than the cells{cells} this tolerance "
            f"uses; try a smaller tolerance or another box"
        )
    _check_finite_mesh(family, mesh)
    return Preview(surface, mesh, absolute_tolerance, family, dict(values), relative_tolerance)


def _fill_undefined_normals(mesh):
    """Give corners whose exact normal is undefined the normal of their face.

    A user's formula often has singular points where ∂P/∂u × ∂P/∂v = 0: the breather's cuspidal
    edges, a cone point, a pole. The tessellation's exact corner normal is NaN there, which no
    mesh can carry; those corners (only those) take their face's geometric normal (Newell's
    method: the sum of the cross products of consecutive corner positions, M. Newell, as in
    Sutherland, Sproull & Schumacker 1974), as Blender shades a face without custom normals.
    Corners of a face with no area keep NaN, and the mesh is then refused as degenerate.

    Parameters
    ----------
    mesh : core.tessellation.PolyMesh

    Returns
    -------
    PolyMesh
        ``mesh`` itself when every normal is defined, else a copy with the filled normals.
    """
    normals = np.asarray(mesh.corner_normals, dtype=np.float64)
    undefined = ~np.isfinite(normals).all(axis=1)
    if not undefined.any():
        return mesh
    sizes = np.asarray(mesh.face_sizes, dtype=np.int64)
    starts = np.cumsum(sizes) - sizes
    face_of_corner = np.repeat(np.arange(len(sizes)), sizes)
    corner = np.arange(len(face_of_corner))
    following = corner + 1
    ends = starts + sizes
    following[following == ends[face_of_corner]] = starts[face_of_corner][
        following == ends[face_of_corner]
    ]
    points = np.asarray(mesh.vertices, dtype=np.float64)[np.asarray(mesh.corner_verts)]
    face_normals = np.zeros((len(sizes), 3))
    np.add.at(face_normals, face_of_corner, np.cross(points, points[following]))
    with np.errstate(invalid="ignore", divide="ignore"):
        face_normals /= np.linalg.norm(face_normals, axis=1, keepdims=True)
    filled = normals.copy()
    filled[undefined] = face_normals[face_of_corner[undefined]]
    return dataclasses.replace(mesh, corner_normals=filled)


def _check_finite_mesh(family, mesh):
    """Refuse a tessellation with NaN or infinite positions, normals or UVs (a degenerate surface).

    A last line of defence behind the parameter checks: a surface that degenerates in a way they
    do not name yields a ValueError (a report, the scene unchanged), never a mesh write that fails.
    """
    for name in ("vertices", "corner_normals", "corner_uvs"):
        array = getattr(mesh, name, None)
        if array is None:
            continue
        rows = np.asarray(array, dtype=np.float64).reshape(len(array), -1)
        bad = ~np.isfinite(rows).all(axis=1)
        if bad.any():
            what = {
                "vertices": "positions",
                "corner_normals": "normals",
                "corner_uvs": "UV coordinates",
            }[name]
            raise ValueError(
                f"the {_family(family).label} is degenerate: its mesh has undefined {what} at "
                f"{int(bad.sum())} of {len(rows)} "
                f"{'vertices' if name == 'vertices' else 'corners'}"
            )


def _check_lengths(values):
    """Refuse length parameters beyond :data:`MAX_LENGTH`; NaN and signs are left to the core."""
    for name, value in values.items():
        if isinstance(value, (bool, str)):
            continue
        components = np.atleast_1d(np.asarray(value, dtype=np.float64))
        too_large = np.abs(components) > MAX_LENGTH
        if too_large.any():
            shown = value if components.size > 1 else float(components[0])
            raise ValueError(f"{name} must be at most {MAX_LENGTH:g} in size, got {shown!r}")


def _family(identifier):
    """Look up a :class:`Family`, with a clear error for unknown identifiers."""
    try:
        return FAMILIES[identifier]
    except KeyError:
        raise ValueError(
            f"family must be one of {', '.join(FAMILIES)}, got {identifier!r}"
        ) from None
