"""The engine's tiles on worker processes (core.render.workers) inside Blender, and its fallback.

Inside Blender the core is ``bl_ext.user_default.analytic_surfaces.core``: the workers must
import it under that name (not the extension's ``__init__``, which imports bpy) for the pickled
plan to load there. The pixels are checked against the core's own one-thread render in
tests/addon/test_engine.py (whose scene renders on two threads); here, what ran them.
"""

import importlib

import pytest
from test_engine import build_scene, core_reference


@pytest.fixture
def engine(addon_module):
    module = importlib.import_module(f"{addon_module.__name__}.addon.engine")
    module.reports.clear()
    return module


def test_a_two_thread_render_runs_on_worker_processes(clean_scene, addon_module, engine):
    bpy = clean_scene
    build_scene(bpy)
    set_depth_only(bpy)
    bpy.ops.render.render()
    report = engine.last_report()
    assert report["error"] == ""
    assert report["stats"]["workers"] == "worker processes"
    assert "on 2 worker processes" in report["line"]
    reference, _ = core_reference(bpy, addon_module, ["depth"])
    assert report["stats"]["camera_rays"] == reference.stats["camera_rays"]
    workers = addon_module.core.render.workers
    assert workers.shared_pool(2).size == 2


def test_a_formula_object_renders_on_the_workers_as_on_one_thread(
    clean_scene, addon_module, engine
):
    bpy = clean_scene
    build_scene(bpy)
    bpy.ops.mesh.analytic_implicit_formula_add()
    set_depth_only(bpy)
    bpy.ops.render.render()
    report = engine.last_report()
    assert report["error"] == ""
    assert report["stats"]["workers"] == "worker processes"
    reference, objects = core_reference(bpy, addon_module, ["depth"])
    assert any("Formula" in obj.name for obj in objects)
    assert report["stats"]["pixels_hit"] == reference.stats["pixels_hit"] > 0


def test_unregistering_the_engine_stops_the_workers(clean_scene, addon_module, engine):
    bpy = clean_scene
    build_scene(bpy)
    set_depth_only(bpy)
    bpy.ops.render.render()
    workers = addon_module.core.render.workers
    processes = [worker.process for worker in workers.shared_pool(2)._workers]
    engine.unregister()
    try:
        assert all(process.wait(timeout=10) is not None for process in processes)
    finally:
        engine.register()


def set_depth_only(bpy):
    """Only the Depth pass: the cheapest render that still runs every tile."""
    view_layer = bpy.context.view_layer
    for name in ("use_pass_combined", "use_pass_normal", "use_pass_object_index", "use_pass_uv"):
        setattr(view_layer, name, False)
    view_layer.use_pass_z = True
