"""Blender-facing layer of Analytic Surfaces: everything that imports bpy.

Modules
-------
Pure layer, no bpy (plain values and arrays in, core surfaces and arrays out):

limits                  every limit and tolerance of the add-on, in one documented place
definition              property values ⇄ core surfaces
normal_geometry         the normal check's geometry: angles, face normals, projections
normal_report           the normal check's results and the text shown for them
render_output           a camera render's pass list, Blender Image pixels and stored report

Blender data → core inputs (read Blender data, write nothing):

world_surface           an object's world-space core surface (definition, Simple Deform, matrix)
analytic_scene          the shown analytic objects as a core.Scene, the camera, the world colour
normal_check            exact normals against Blender's (mesh, Scene.ray_cast), on sample points

Blender data writers and handlers:

mesh_write              NumPy arrays → Blender mesh, exact custom normals, UVs
handlers                app handlers added once on register, removed on unregister
preview                 keep an object's preview mesh in step with its definition
animation               frame and depsgraph handlers: previews follow keyframed and driven values
edit_guard              Edit Mode refused; Object › Convert › Analytic Surface to Mesh
boolean                 Analytic Boolean objects: exact CSG of analytic objects, panel, handlers

Registered classes (UI):

properties              ``Object.analytic_surface`` property group
operators               the operators' package (its modules below)
operators.add           Add operators (``mesh.analytic_<family>_add``)
operators.pick          ``view3d.analytic_pick``: pick on the exact surfaces
operators.render        Render with Analytic, and the camera operator (``render.analytic_camera``)
operators.normal_check  Object › Check Analytic Normals
engine                  the "Analytic" render engine (F12, passes, border, animation renders)
panel                   Object properties panel
menu                    Add › Analytic Surface submenu, Snap and Render menu entries

:func:`register` and :func:`unregister` install and fully remove everything (Blender 4.2 crashes
at exit if a class or menu entry outlives the add-on).
"""

from . import animation, boolean, edit_guard, engine, menu, panel, properties

# Private names: ``addon.normal_check`` is the check itself, not its operator.
from .operators import add as _add, normal_check as _normal_check, pick as _pick, render as _render

#: Modules in registration order; unregistered in reverse.
_modules = (
    properties,
    _add,
    _pick,
    _render,
    _normal_check,
    edit_guard,
    animation,
    engine,
    panel,
    boolean,
    menu,
)


def register():
    """Register every class, property and menu entry of the add-on.

    If a module fails to register, the ones before it are unregistered again before the error
    propagates, so a failed enable leaves nothing behind.
    """
    registered = []
    try:
        for module in _modules:
            module.register()
            registered.append(module)
    except Exception:
        for module in reversed(registered):
            module.unregister()
        raise


def unregister():
    """Remove everything :func:`register` added, in reverse order."""
    for module in reversed(_modules):
        module.unregister()
