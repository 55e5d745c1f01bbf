"""addon/analytic_scene.py: what pick and render see includes instances of analytic objects.

Issue 10: analytic objects shown through a collection instance were not rendered (0 pixels, no
message) while Blender's ``Scene.ray_cast`` hit them. Renders build their scene in the engine
(``engine.build_scene``, from the render depsgraph, issue 11), with the same instance placement
(``depsgraph_instances``, ``placed_at``); these tests check both.
"""

import importlib

import numpy as np
import pytest


@pytest.fixture
def scene_module(addon_module):
    return importlib.import_module(addon_module.__name__ + ".addon.analytic_scene")


@pytest.fixture
def engine(addon_module):
    return importlib.import_module(addon_module.__name__ + ".addon.engine")


def render_objects(bpy, addon_module, passes=("depth",)):
    """The objects (and problems) of a real render of the scene: the camera operator, which
    renders through render.render and the engine."""
    operators = importlib.import_module(addon_module.__name__ + ".addon.operators.render")
    _result, frame, _report = operators.render_passes(bpy.context, list(passes))
    return frame.objects, frame.problems


def add_camera(bpy):
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    bpy.context.scene.collection.objects.link(camera)
    camera.location = (0.0, -6.0, 0.0)
    camera.rotation_euler = (1.5707963, 0.0, 0.0)
    bpy.context.scene.camera = camera
    bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 16, 12


def instanced_sphere(bpy, location=(3.0, 0.0, 0.0), modifier=False):
    """An analytic sphere in an excluded collection, shown by a collection-instance Empty."""
    library = bpy.data.collections.new("Parts")
    bpy.context.scene.collection.children.link(library)
    layer_collection = bpy.context.view_layer.layer_collection.children["Parts"]
    bpy.context.view_layer.active_layer_collection = layer_collection
    assert bpy.ops.mesh.analytic_sphere_add(radius=1.0, location=(0.0, 0.0, 0.0)) == {"FINISHED"}
    sphere = bpy.context.object
    if modifier:
        deform = sphere.modifiers.new("Taper", "SIMPLE_DEFORM")
        deform.deform_method, deform.factor = "TAPER", 0.5
    layer_collection.exclude = True  # not in the view layer's objects any more
    bpy.context.view_layer.active_layer_collection = bpy.context.view_layer.layer_collection
    empty = bpy.data.objects.new("Instancer", None)
    empty.instance_type = "COLLECTION"
    empty.instance_collection = library
    empty.location = location
    bpy.context.scene.collection.objects.link(empty)
    bpy.context.view_layer.update()
    return sphere, empty


@pytest.mark.parametrize("for_render", [False, True])
def test_collection_instances_are_in_the_scene(
    bpy_module, addon_module, scene_module, engine, for_render
):
    bpy = bpy_module
    sphere, empty = instanced_sphere(bpy)
    assert sphere.name not in bpy.context.view_layer.objects
    depsgraph = bpy.context.evaluated_depsgraph_get()
    core_scene, objects, problems = (
        engine.build_scene(depsgraph)
        if for_render
        else scene_module.build_scene(bpy.context, False)
    )
    assert objects == [sphere] and not problems
    assert core_scene.instances[0].name == f"{sphere.name} in {empty.name}"
    # A ray straight down onto the instance hits the exact sphere placed by the instance.
    core = addon_module.core
    hits = core_scene.intersect(core.Rays(np.array([3.2, 0.1, 5.0]), np.array([0.0, 0.0, -1.0])))
    expected_z = np.sqrt(1.0 - 0.2**2 - 0.1**2)
    assert hits.hit[0] and hits.point[0] == pytest.approx([3.2, 0.1, expected_z], abs=1e-12)
    # Blender's own ray cast on the drawn mesh agrees (within the tessellation tolerance).
    found, location, *_ = bpy.context.scene.ray_cast(
        bpy.context.evaluated_depsgraph_get(), (3.2, 0.1, 5.0), (0.0, 0.0, -1.0)
    )
    assert found and abs(location[2] - expected_z) < 2e-3


def test_instances_disabled_for_render_are_left_out_of_a_render(
    bpy_module, addon_module, scene_module
):
    bpy = bpy_module
    sphere, empty = instanced_sphere(bpy, location=(0.0, 0.0, 0.0))
    add_camera(bpy)
    assert render_objects(bpy, addon_module)[0] == [sphere]
    empty.hide_render = True
    assert render_objects(bpy, addon_module)[0] == []
    assert len(scene_module.build_scene(bpy.context, for_render=False)[1]) == 1


def test_a_deformed_instance_keeps_its_deformation(bpy_module, addon_module, scene_module):
    bpy = bpy_module
    sphere, empty = instanced_sphere(bpy, modifier=True)
    core_scene, objects, problems = scene_module.build_scene(bpy.context, for_render=False)
    assert objects == [sphere] and not problems
    core = addon_module.core
    ray = core.Rays(np.array([3.0, -5.0, 0.5]), np.array([0.0, 1.0, 0.0]))
    hits = core_scene.intersect(ray)
    found, location, *_ = bpy.context.scene.ray_cast(
        bpy.context.evaluated_depsgraph_get(), (3.0, -5.0, 0.5), (0.0, 1.0, 0.0)
    )
    assert hits.hit[0] and found
    assert np.linalg.norm(hits.point[0] - np.array(location)) < 5e-3


def test_a_nan_material_colour_is_reported_and_the_default_used(bpy_module, addon_module, engine):
    """Issue 10: a NaN material colour gave NaN pixels without a warning."""
    bpy = bpy_module
    assert bpy.ops.mesh.analytic_sphere_add() == {"FINISHED"}
    sphere = bpy.context.object
    material = bpy.data.materials.new("Odd")
    material.diffuse_color = (float("nan"), 0.5, 0.5, 1.0)
    if bpy.app.version < (5, 0, 0):
        material.use_nodes = False  # the viewport colour is the albedo
    sphere.data.materials.append(material)
    add_camera(bpy)
    assert engine.viewport_albedo(sphere) == engine.DEFAULT_ALBEDO
    objects, problems = render_objects(bpy, addon_module, ["shaded"])
    assert objects == [sphere]
    assert any("material 'Odd' has a non-finite viewport colour" in p for p in problems)
