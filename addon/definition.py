"""Convert an analytic surface definition between Blender properties and core surfaces.

A *definition* is a family name, that family's parameter values and a relative tessellation
tolerance. The same parameter names are used by the Add operators (operator properties) and by the
``Object.analytic_surface`` property group, so both pass through :func:`surface_from_values`; this
module never imports bpy and knows nothing about meshes.

Tolerance
---------
``tolerance`` is *relative*: the largest allowed distance from the preview mesh to the surface, as
a fraction of the surface's size, where size is the largest half-extent of its local bounding box
(the radius of a sphere, ``major_radius + minor_radius`` of a torus, half the size of a plane).
The default 1e-3 gives a mesh within 1 mm of a 1 m sphere, and the same face count at any scale,
as Blender's segment counts do. The absolute tolerance passed to the core is
``tolerance * size``; the measured deviation shown in the panel is absolute (local units).
"""

from dataclasses import dataclass

import numpy as np

from .. import core
from ..core.tessellation import tessellate

#: Default relative tolerance (fraction of the surface's size, see the module docstring).
DEFAULT_TOLERANCE = 1e-3

#: Accepted range of the relative tolerance. Below the minimum the mesh gets needlessly large
#: (a sphere at 1e-5 has about 250k faces); above the maximum it no longer looks like the surface.
MIN_TOLERANCE = 1e-5
MAX_TOLERANCE = 0.1

#: Largest accepted length parameter (local units). Blender clamps an infinite property value to
#: FLT_MAX ≈ 3.4e38, which the core would accept as finite; mesh positions are float32, whose
#: spacing at 1e6 is already 0.06, so anything larger cannot be previewed meaningfully.
MAX_LENGTH = 1e6

#: Quadric kinds of ``core.Quadric.from_kind`` as enum items (identifier, label, description);
#: the descriptions are the core's implicit functions in the semi-axes (a, b, c).
QUADRIC_KINDS = tuple(
    (kind, kind.replace("_", " ").title(), f"F = {formula}")
    for kind, formula in core.QUADRIC_KINDS.items()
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
    """

    identifier: str
    label: str
    icon: str
    parameters: tuple


#: The six families, in menu order.
FAMILIES = {
    family.identifier: family
    for family in (
        Family("SPHERE", "Sphere", "MESH_UVSPHERE", ("radius",)),
        Family("PLANE", "Plane", "MESH_PLANE", ("size",)),
        Family("CYLINDER", "Cylinder", "MESH_CYLINDER", ("radius", "depth", "caps")),
        Family("CONE", "Cone", "MESH_CONE", ("radius1", "radius2", "depth", "caps")),
        Family("TORUS", "Torus", "MESH_TORUS", ("major_radius", "minor_radius")),
        Family("QUADRIC", "Quadric", "SPHERE", ("quadric_kind", "semi_axes", "clip_box")),
    )
}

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
}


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
        if name in ("semi_axes", "clip_box"):
            value = tuple(float(component) for component in value)
        values[name] = value
    return values


def surface_from_values(family, values):
    """Build the core surface of a definition, in the object's local frame.

    Parameters
    ----------
    family : str
        Family identifier, a key of :data:`FAMILIES`.
    values : mapping
        Parameter values by name (see :func:`family_values`).

    Returns
    -------
    core surface
        ``core.Sphere``, ``core.Plane``, ... built from the values.

    Raises
    ------
    ValueError
        If a value is invalid; the message names the parameter (raised by the core constructors).
    """
    family = _family(family).identifier
    _check_lengths(values)
    if family == "SPHERE":
        return core.Sphere(radius=values["radius"])
    if family == "PLANE":
        return core.Plane(size=values["size"])
    if family == "CYLINDER":
        return core.Cylinder(radius=values["radius"], depth=values["depth"], caps=values["caps"])
    if family == "CONE":
        return core.Cone(
            radius1=values["radius1"],
            radius2=values["radius2"],
            depth=values["depth"],
            caps=values["caps"],
        )
    if family == "TORUS":
        return core.Torus(major_radius=values["major_radius"], minor_radius=values["minor_radius"])
    try:
        return core.Quadric.from_kind(
            values["quadric_kind"], semi_axes=values["semi_axes"], clip_box=values["clip_box"]
        )
    except ValueError as error:
        message = str(error)
        if message[:2] in ("a ", "b ", "c "):  # the core names the semi-axes a, b, c
            raise ValueError(f"semi_axes: {message}") from None
        raise


def check_tolerance(tolerance):
    """Return the relative tolerance as a float after checking its range.

    Raises
    ------
    ValueError
        Unless ``MIN_TOLERANCE <= tolerance <= MAX_TOLERANCE`` (NaN is refused too).
    """
    tolerance = float(tolerance)
    if not MIN_TOLERANCE <= tolerance <= MAX_TOLERANCE:
        raise ValueError(
            f"tolerance must be between {MIN_TOLERANCE:g} and {MAX_TOLERANCE:g} "
            f"(a fraction of the surface's size), got {tolerance!r}"
        )
    return tolerance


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
    surface : core surface
        The analytic surface, local frame.
    mesh : core tessellation
        Result of ``core.tessellation.tessellate``.
    absolute_tolerance : float
        Tolerance handed to the core, in local units.
    """

    surface: object
    mesh: object
    absolute_tolerance: float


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
        If any parameter or the tolerance is invalid; nothing in Blender has been touched then.
    """
    surface = surface_from_values(family, values)
    relative_tolerance = check_tolerance(tolerance)
    absolute_tolerance = relative_tolerance * surface_size(surface)
    return Preview(surface, tessellate(surface, absolute_tolerance), absolute_tolerance)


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
