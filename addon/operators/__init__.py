"""The add-on's operators, thin layers over the pure layer.

Each turns properties into plain values, calls the pure layer and the Blender readers and
writers, and reports.

Modules
-------
add           Add operators (``mesh.analytic_<family>_add``)
pick          ``view3d.analytic_pick``: pick on the exact surfaces
render        Render with Analytic, and the camera operator (``render.analytic_camera``)
normal_check  Object › Check Analytic Normals

Each module has ``register``/``unregister``; ``addon/__init__.py`` calls them in order.
"""
