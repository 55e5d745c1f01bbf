"""Linked, made-local and overridden analytic objects: library data is never written.

Issue 10: an object linked from another file and made local (Object › Relations › Make Local ›
Selected Objects) keeps its mesh linked; a parameter edit wrote into that library mesh and Blender
died (also ``preview.regenerate`` on a linked object). Each test writes a library .blend, starts a
fresh file and links from it.
"""

import numpy as np
import pytest


def radii(mesh):
    positions = np.zeros(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", positions)
    return np.linalg.norm(positions.reshape(-1, 3).astype(np.float64), axis=1)


@pytest.fixture
def library(bpy_module, tmp_path):
    """(path, object name) of a saved file holding one analytic sphere of radius 1."""
    assert bpy_module.ops.mesh.analytic_sphere_add(radius=1.0) == {"FINISHED"}
    name = bpy_module.context.object.name
    path = str(tmp_path / "library.blend")
    bpy_module.ops.wm.save_as_mainfile(filepath=path)
    bpy_module.ops.wm.read_homefile(use_empty=True, use_factory_startup=False)
    return path, name


def link(bpy, library):
    path, name = library
    bpy.ops.wm.link(filepath=f"{path}/Object/{name}", directory=f"{path}/Object/", filename=name)
    obj = bpy.data.objects[name]
    assert obj.library is not None and obj.data.library is not None
    return obj


def make_local_object_only(bpy, obj):
    """Object › Relations › Make Local › Selected Objects: the object local, its mesh linked."""
    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    assert bpy.ops.object.make_local(type="SELECT_OBJECT") == {"FINISHED"}
    local = next(o for o in bpy.data.objects if o.name == obj.name and o.library is None)
    assert local.data.library is not None and local.data.users == 1
    return local


def test_edit_after_make_local_gives_the_object_a_local_mesh(bpy_module, library, tmp_path):
    obj = make_local_object_only(bpy_module, link(bpy_module, library))
    library_mesh = obj.data
    obj.analytic_surface.radius = 2.0  # used to write into the library mesh: segfault
    assert obj.data.library is None and obj.data != library_mesh
    np.testing.assert_allclose(radii(obj.data), 2.0, rtol=1e-6)
    np.testing.assert_allclose(radii(library_mesh), 1.0, rtol=1e-6)  # library data untouched
    assert obj.analytic_surface.status == ""
    # Saved and reopened, the definition and the mesh still agree.
    path = str(tmp_path / "main.blend")
    bpy_module.ops.wm.save_as_mainfile(filepath=path)
    bpy_module.ops.wm.open_mainfile(filepath=path)
    reopened = next(o for o in bpy_module.data.objects if o.library is None)
    assert reopened.analytic_surface.radius == pytest.approx(2.0)
    assert reopened.data.library is None
    np.testing.assert_allclose(radii(reopened.data), 2.0, rtol=1e-6)


def test_regenerate_after_make_local_gives_the_object_a_local_mesh(
    bpy_module, addon_module, library
):
    obj = make_local_object_only(bpy_module, link(bpy_module, library))
    library_mesh = obj.data
    assert addon_module.addon.preview.regenerate(obj) is True
    assert obj.data.library is None and obj.data != library_mesh


def test_linked_object_is_never_written(bpy_module, addon_module, library):
    obj = link(bpy_module, library)
    mesh, faces = obj.data, len(obj.data.polygons)
    status_key = addon_module.addon.preview.STATUS_KEY
    assert addon_module.addon.preview.regenerate(obj) is False  # used to segfault
    obj.analytic_surface.radius = 2.0  # Python may set it; the callback must not write
    assert obj.data == mesh and len(mesh.polygons) == faces
    np.testing.assert_allclose(radii(mesh), 1.0, rtol=1e-6)
    stored = obj.analytic_surface.keys()  # the ID properties of a bpy_struct
    assert status_key not in stored or obj.analytic_surface[status_key] == ""
    reason = addon_module.addon.preview.library_reason(obj)
    assert "linked from" in reason and "Make Local" in reason


def test_fully_local_object_edits_in_place(bpy_module, library):
    obj = link(bpy_module, library)
    obj.make_local()
    obj.data.make_local()
    mesh = obj.data
    obj.analytic_surface.radius = 1.5
    assert obj.data == mesh
    np.testing.assert_allclose(radii(mesh), 1.5, rtol=1e-6)


def test_library_override_refuses_the_edit_and_keeps_the_library_values(bpy_module, library):
    linked = link(bpy_module, library)
    override = linked.override_create(remap_local_usages=True)
    mesh = override.data
    override.analytic_surface.radius = 2.0
    # Not overridable: restored at once (it would be lost on reload), the mesh unchanged.
    assert override.analytic_surface.radius == pytest.approx(1.0)
    assert override.data == mesh
    np.testing.assert_allclose(radii(mesh), 1.0, rtol=1e-6)
    assert "library override" in override.analytic_surface.status


def test_a_linked_object_is_picked_rendered_and_checked_read_only(
    bpy_module, addon_module, library
):
    addon = addon_module.addon
    obj = link(bpy_module, library)
    if obj.name not in bpy_module.context.scene.collection.objects:
        bpy_module.context.scene.collection.objects.link(obj)
    bpy_module.context.view_layer.update()
    _scene, objects, problems = addon.analytic_scene.build_scene(
        bpy_module.context, for_render=True
    )
    assert objects == [obj] and not problems
    faces = len(obj.data.polygons)
    result = addon.normal_check.check_object(
        obj, bpy_module.context.evaluated_depsgraph_get(), bpy_module.context.scene, samples=30
    )
    assert not result.flagged, result.lines()
    assert len(obj.data.polygons) == faces and obj.data.library is not None
    # The panel says why it cannot be edited.
    assert "Make Local" in addon.preview.library_reason(obj)
