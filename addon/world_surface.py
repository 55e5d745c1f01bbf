"""An analytic object's world-space core surface: what the user sees in the viewport.

The surface is built from the object's stored definition (local frame), its Simple Deform
modifiers in stack order (as Blender evaluates them: each modifier's limits are measured on the
vertices it receives, which are the preview mesh's vertices deformed by the modifiers before it)
and its evaluated ``matrix_world`` (parenting, constraints, drivers). Without a Simple Deform the
result is a ``core.Instance`` (affine placement); with one, a ``core.DeformedSurface``.

Modifiers other than Simple Deform, and Simple Deform settings the core does not reproduce (a
vertex group), are refused with a :class:`UnsupportedDeformation` naming them; modifiers hidden
in the viewport are skipped, as the depsgraph skips them.
"""

import numpy as np

from .. import core
from ..core.deformed import SimpleDeform
from . import definition


class UnsupportedDeformation(ValueError):
    """The object's modifier stack holds something the core cannot reproduce (named in the text)."""


def matrix_array(matrix):
    """(4, 4) float64 array of a ``mathutils.Matrix``."""
    return np.array([list(row) for row in matrix], dtype=np.float64)


def mesh_vertices(mesh):
    """(N, 3) float64 vertex positions of a Blender mesh."""
    flat = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", flat)
    return flat.reshape(-1, 3).astype(np.float64)


def unsupported_modifiers(obj):
    """Descriptions of the object's viewport modifiers the core cannot reproduce, in stack order."""
    problems = []
    for modifier in obj.modifiers:
        if not modifier.show_viewport:
            continue
        if modifier.type != "SIMPLE_DEFORM":
            problems.append(f"modifier '{modifier.name}' ({modifier.type}) is not supported")
        elif modifier.vertex_group or modifier.invert_vertex_group:
            problems.append(f"modifier '{modifier.name}': vertex group weights are not supported")
    return problems


def simple_deforms(obj, depsgraph, vertices):
    """Core ``SimpleDeform`` maps of ``obj``'s viewport Simple Deform modifiers, in stack order.

    Parameters
    ----------
    obj : bpy.types.Object
        The original (not evaluated) object.
    depsgraph : bpy.types.Depsgraph
        For the evaluated matrices of the object and the modifiers' origin objects.
    vertices : (N, 3) float
        The preview mesh's vertices (the input of the first modifier).
    """
    own = matrix_array(obj.evaluated_get(depsgraph).matrix_world)
    deformations = []
    for modifier in obj.modifiers:
        if not modifier.show_viewport or modifier.type != "SIMPLE_DEFORM":
            continue
        mode, axis = modifier.deform_method, modifier.deform_axis
        factor = modifier.angle if mode in ("TWIST", "BEND") else modifier.factor
        origin = None
        if modifier.origin is not None and modifier.origin != obj:
            target = matrix_array(modifier.origin.evaluated_get(depsgraph).matrix_world)
            origin = np.linalg.solve(target, own)  # origin⁻¹ · object
        limit_axis = SimpleDeform.limit_axis_of(mode, axis)
        extent = SimpleDeform.extent_of(vertices, limit_axis, origin)
        try:
            deformation = SimpleDeform(
                mode,
                axis,
                factor,
                extent,
                tuple(modifier.limits),
                (modifier.lock_x, modifier.lock_y, modifier.lock_z),
                origin,
            )
        except ValueError as error:
            # The core names its argument; the report names the modifier and the field by
            # its UI label (a bend or twist past the core's turn limit, core.tolerances).
            label = "Angle" if mode in ("TWIST", "BEND") else "Factor"
            text = str(error).replace(f"factor (the {mode.lower()} angle)", label)
            raise ValueError(f"modifier '{modifier.name}': {text}") from None
        deformations.append(deformation)
        vertices = deformation.apply(vertices)
    return deformations


def world_surface(obj, depsgraph):
    """The world-space core surface of an analytic object as evaluated in ``depsgraph``.

    Returns
    -------
    core.Instance or core.DeformedSurface
        Named after the object; for an Analytic Boolean, the Instance of its exact CSG solid
        (``boolean.world_solid``).

    Raises
    ------
    UnsupportedDeformation
        If a viewport modifier or setting cannot be reproduced (the message names each).
    ValueError
        If the object is not analytic, its definition is invalid, its matrix is singular (a
        zero scale), a Simple Deform is beyond the core's limits (a Bend past
        ``DEFORM_BEND_MAX_TURNS`` or a Twist past ``DEFORM_TWIST_MAX_TURNS`` turns: the message
        names the modifier and its Angle) or the surface is outside the deformed family's size
        range; the message names the object.
    """
    from . import boolean  # it imports this module for its operands' surfaces

    if boolean.is_boolean(obj):
        return boolean.world_solid(obj, depsgraph)
    props = obj.analytic_surface
    if not props.is_analytic:
        raise ValueError(f"'{obj.name}' is not an analytic surface")
    problems = unsupported_modifiers(obj)
    if problems:
        raise UnsupportedDeformation(f"'{obj.name}': " + "; ".join(problems))
    try:
        surface = definition.surface_from_values(
            props.family, definition.family_values(props.family, props)
        )
        matrix = matrix_array(obj.evaluated_get(depsgraph).matrix_world)
        placement = core.Affine(matrix)
        deformations = simple_deforms(obj, depsgraph, mesh_vertices(obj.data))
        if not deformations:
            return core.Instance(surface, placement, obj.name)
        return core.DeformedSurface(surface, deformations, placement, obj.name)
    except UnsupportedDeformation:
        raise
    except ValueError as error:
        raise ValueError(f"'{obj.name}': {error}") from None
