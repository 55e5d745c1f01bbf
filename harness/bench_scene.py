"""The benchmark scene of scripts/bench_render.py and scripts/bench_engine.py.

Ten analytic objects on a plane, a camera, a sun and a point light, built with the extension's
Add operators (the extension must be installed: :mod:`harness.blender`).
"""

#: (family of ``bpy.ops.mesh.analytic_<family>_add``, operator arguments), in order.
OBJECTS = [
    ("plane", dict(size=14.0, location=(0, 0, -1.0))),
    ("sphere", dict(radius=0.8, location=(-2.6, 0.4, -0.2))),
    (
        "torus",
        dict(
            major_radius=0.9, minor_radius=0.3, location=(0.0, 0.0, -0.4), rotation=(0.6, 0.0, 0.0)
        ),
    ),
    ("cylinder", dict(radius=0.45, depth=1.6, location=(2.4, 0.8, -0.2))),
    ("cone", dict(radius1=0.6, radius2=0.0, depth=1.4, location=(-1.2, 2.4, -0.3))),
    ("cone", dict(radius1=0.5, radius2=0.25, depth=0.8, location=(1.2, -1.9, -0.6))),
    (
        "quadric",
        dict(
            quadric_kind="ELLIPSOID",
            semi_axes=(0.9, 0.5, 0.4),
            location=(2.9, -1.2, -0.55),
            rotation=(0.0, 0.0, 0.7),
        ),
    ),
    (
        "quadric",
        dict(
            quadric_kind="ELLIPTIC_PARABOLOID",
            semi_axes=(0.5, 0.5, 0.5),
            clip_box=(1.0, 1.0, 1.0),
            location=(0.6, 2.8, -1.0),
        ),
    ),
    (
        "quadric",
        dict(
            quadric_kind="HYPERBOLOID_ONE_SHEET",
            semi_axes=(0.35, 0.35, 0.6),
            clip_box=(1.0, 1.0, 0.7),
            location=(-3.0, -1.6, -0.3),
        ),
    ),
    ("sphere", dict(radius=0.35, location=(0.4, -0.6, 0.9))),
]


def build_scene(bpy, width, height):
    """Replace the open file by the benchmark scene at ``width`` × ``height`` pixels."""
    from mathutils import Vector

    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    for family, kwargs in OBJECTS:
        getattr(bpy.ops.mesh, f"analytic_{family}_add")(**kwargs)
    scene = bpy.context.scene
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    camera.location = (0.0, -9.0, 4.5)
    camera.rotation_euler = (
        (Vector((0, 0, -0.3)) - camera.location).to_track_quat("-Z", "Y").to_euler()
    )
    camera.data.lens = 32.0
    scene.camera = camera
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sun.data.energy = 1.5
    sun.rotation_euler = (0.6, 0.3, 0.4)
    point = bpy.data.objects.new("Point", bpy.data.lights.new("Point", "POINT"))
    point.data.energy = 400.0
    point.location = (3.0, -3.0, 4.0)
    for light in (sun, point):
        scene.collection.objects.link(light)
    world = bpy.data.worlds.new("World")
    world.color = (0.05, 0.05, 0.06)
    scene.world = world
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    bpy.context.view_layer.update()
