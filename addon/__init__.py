"""Blender-facing layer of Analytic Surfaces: everything that imports bpy.

Modules
-------
definition     property values ⇄ core surfaces (no bpy)
mesh_write     NumPy arrays → Blender mesh, exact custom normals, UVs
preview        keep an object's preview mesh in step with its definition
properties     ``Object.analytic_surface`` property group
operators_add  Add operators (``mesh.analytic_<family>_add``)
panel          Object properties panel
menu           Add › Analytic Surface submenu
operators_pick / operators_render  pick on the exact surfaces, camera render (analytic_scene)
edit_guard     Edit Mode refused on analytic objects; Object › Convert › Analytic Surface to Mesh
animation      frame and depsgraph handlers: previews follow keyframed and driven parameters
engine         the "Analytic" render engine (F12, passes, border, animation renders)
boolean        Analytic Boolean objects: exact CSG of analytic objects, their panel and handlers

:func:`register` and :func:`unregister` install and fully remove everything (Blender 4.2 crashes
at exit if a class or menu entry outlives the add-on).
"""

from . import (
    animation,
    boolean,
    edit_guard,
    engine,
    menu,
    operators_add,
    operators_normal_check,
    operators_pick,
    operators_render,
    panel,
    properties,
)

#: Modules in registration order; unregistered in reverse.
_modules = (
    properties,
    operators_add,
    operators_pick,
    operators_render,
    operators_normal_check,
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
