"""addon/world_surface.py: the core's Simple Deform reproduces Blender's modifier exactly.

For every mode × axis × limits × locks (and with an origin object), the core map applied to the
undeformed preview mesh's vertices must equal Blender's evaluated vertices to float32 precision:
|Δ| ≤ FLOAT32_ULPS · ε₃₂ · (largest coordinate), ε₃₂ = 2⁻²³. Blender computes in float32 with
float32 matrices; measured: at most 3.3e-7 of the largest coordinate (about 3 ulps) over all cases.
"""

import itertools

import numpy as np
import pytest

FLOAT32_EPS = float(np.finfo(np.float32).eps)
FLOAT32_ULPS = 16


def _add_cylinder(bpy, location=(1.0, 2.0, 3.0)):
    bpy.ops.mesh.analytic_cylinder_add(
        radius=0.4, depth=2.0, location=location, rotation=(0.1, -0.4, 0.2)
    )
    return bpy.context.object


def _evaluated_vertices(bpy, obj, addon):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    return depsgraph, addon.world_surface.mesh_vertices(obj.evaluated_get(depsgraph).data)


@pytest.fixture
def addon(addon_module):
    """The installed add-on package (``addon.world_surface`` imported)."""
    import importlib

    importlib.import_module(addon_module.__name__ + ".addon.world_surface")
    return addon_module.addon


MODES = ["TWIST", "BEND", "TAPER", "STRETCH"]
LIMITS = [(0.0, 1.0), (0.2, 0.7)]
LOCKS = [(False, False, False), (True, False, True), (False, True, False)]


@pytest.mark.parametrize("mode", MODES)
def test_core_simple_deform_equals_blenders_modifier(bpy_module, addon, mode):
    bpy = bpy_module
    obj = _add_cylinder(bpy)
    origin = bpy.data.objects.new("Origin", None)
    bpy.context.collection.objects.link(origin)
    origin.location, origin.rotation_euler = (0.3, 0.1, -0.2), (0.3, 0.2, 0.5)
    origin.scale = (1.2, 0.8, 1.0)
    modifier = obj.modifiers.new("SD", "SIMPLE_DEFORM")
    preview = addon.world_surface.mesh_vertices(obj.data)
    worst = 0.0
    for axis, limits, lock, use_origin in itertools.product("XYZ", LIMITS, LOCKS, (False, True)):
        modifier.deform_method, modifier.deform_axis, modifier.limits = mode, axis, limits
        modifier.lock_x, modifier.lock_y, modifier.lock_z = lock
        modifier.origin = origin if use_origin else None
        if mode in ("TWIST", "BEND"):
            modifier.angle = 1.3
        else:
            modifier.factor = 0.6
        depsgraph, blender = _evaluated_vertices(bpy, obj, addon)
        (deformation,) = addon.world_surface.simple_deforms(obj, depsgraph, preview)
        ours = deformation.apply(preview)
        delta = np.abs(ours - blender).max() / np.abs(blender).max()
        worst = max(worst, delta)
        assert delta <= FLOAT32_ULPS * FLOAT32_EPS, (axis, limits, lock, use_origin, delta)
    print(f"{mode}: max |Δ| / max|x| = {worst:.2e}")


def test_stacked_modifiers_measure_limits_on_the_deformed_input(bpy_module, addon):
    bpy = bpy_module
    obj = _add_cylinder(bpy)
    first = obj.modifiers.new("Twist", "SIMPLE_DEFORM")
    first.deform_method, first.angle, first.deform_axis = "TWIST", 0.8, "Z"
    second = obj.modifiers.new("Bend", "SIMPLE_DEFORM")
    second.deform_method, second.angle = "BEND", 0.9
    second.deform_axis, second.limits = "X", (0.1, 0.9)
    third = obj.modifiers.new("Taper", "SIMPLE_DEFORM")
    third.deform_method, third.factor, third.deform_axis = "TAPER", 0.4, "Y"
    depsgraph, blender = _evaluated_vertices(bpy, obj, addon)
    surface = addon.world_surface.world_surface(obj, depsgraph)
    preview = addon.world_surface.mesh_vertices(obj.data)
    ours = surface.deform(preview)
    assert np.abs(ours - blender).max() <= FLOAT32_ULPS * FLOAT32_EPS * np.abs(blender).max()


def test_no_modifier_gives_an_affine_instance_with_the_evaluated_matrix(
    bpy_module, addon, addon_module
):
    bpy = bpy_module
    parent = bpy.data.objects.new("Parent", None)
    bpy.context.collection.objects.link(parent)
    parent.scale = (2.0, 1.0, 1.0)
    parent.rotation_euler = (0.0, 0.0, 0.7)
    obj = _add_cylinder(bpy)
    obj.parent = parent  # shear through parenting
    obj.rotation_euler = (0.5, 0.3, 0.0)
    bpy.context.view_layer.update()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    surface = addon.world_surface.world_surface(obj, depsgraph)
    assert isinstance(surface, addon_module.core.Instance)
    assert np.allclose(surface.world_from_local.matrix, np.array(obj.matrix_world), atol=1e-6)


@pytest.mark.parametrize(
    "kind, message",
    [
        ("SUBSURF", r"'Subdivision' \(SUBSURF\) is not supported"),
        ("VGROUP", "vertex group weights are not supported"),
    ],
)
def test_unsupported_modifiers_are_named(bpy_module, addon, kind, message):
    bpy = bpy_module
    obj = _add_cylinder(bpy)
    if kind == "SUBSURF":
        obj.modifiers.new("Subdivision", "SUBSURF")
    else:
        obj.vertex_groups.new(name="G")
        modifier = obj.modifiers.new("SD", "SIMPLE_DEFORM")
        modifier.vertex_group = "G"
    with pytest.raises(addon.world_surface.UnsupportedDeformation, match=message):
        addon.world_surface.world_surface(obj, bpy.context.evaluated_depsgraph_get())


def test_zero_scale_is_a_clear_error(bpy_module, addon):
    bpy = bpy_module
    obj = _add_cylinder(bpy)
    obj.scale = (1.0, 0.0, 1.0)
    bpy.context.view_layer.update()
    with pytest.raises(ValueError, match=f"'{obj.name}'.*singular"):
        addon.world_surface.world_surface(obj, bpy.context.evaluated_depsgraph_get())


# -- Hits on deformed surfaces versus Blender's ray casts on the evaluated preview ---------------

#: Preview tolerances (relative to the surface's size), coarse to fine.
CONVERGENCE_TOLERANCES = (1e-2, 1e-3, 1e-4)

#: A ray is an outlier when the core and Blender's hit are farther apart than this many
#: tolerances of the deformed world size (half the largest extent of ``bounds()``). The
#: preview's chord error is the tolerance times the *undeformed* size, stretched by the
#: deformation (‖J‖₂ up to about 2 for these bends and tapers); since ``bounds()`` became exact
#: (it was padded by up to 1.8× before), the three rays measured beyond 10 tolerances (at most
#: 12.3) were checked against a 1/256-step march: equal to 1e-15, Blender's mesh is the
#: difference.
OUTLIER_TOLERANCES = 20.0


def _deformed_hits_versus_blender(bpy, addon, obj, rng, count=160):
    """Core hits of the world surface vs ``Scene.ray_cast`` on the evaluated mesh, per tolerance.

    Returns, per tolerance, (hit/miss agreement, largest and median hit distance over rays both
    hit away from grazing, relative to the surface's world size, number of such rays, the
    second largest distance, the number of rays farther than OUTLIER_TOLERANCES tolerances). The
    surface is rebuilt per tolerance: Blender's limits are measured on the preview's vertices.
    """
    core = addon.world_surface.core
    depsgraph = bpy.context.evaluated_depsgraph_get()
    surface = addon.world_surface.world_surface(obj, depsgraph)
    lo, hi = surface.bounds()
    size = 0.5 * float(np.max(hi - lo))
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    # Aim at points near the surface: evaluated preview vertices, jittered.
    evaluated = obj.evaluated_get(depsgraph)
    world = np.array(evaluated.matrix_world)
    vertices = addon.world_surface.mesh_vertices(evaluated.data)
    vertices = vertices @ world[:3, :3].T + world[:3, 3]
    targets = vertices[rng.integers(len(vertices), size=count)]
    targets += rng.normal(scale=0.05 * size, size=targets.shape)
    origins = targets - 4.0 * size * directions
    rays = core.Rays(origins, directions)
    results = []
    for tolerance in CONVERGENCE_TOLERANCES:
        obj.analytic_surface.tolerance = tolerance
        depsgraph = bpy.context.evaluated_depsgraph_get()
        depsgraph.update()
        surface = addon.world_surface.world_surface(obj, depsgraph)
        hits = surface.intersect(rays)
        blender_hit = np.zeros(count, dtype=bool)
        blender_point = np.full((count, 3), np.nan)
        for i in range(count):
            found, location, _n, _i, _o, _m = bpy.context.scene.ray_cast(
                depsgraph, tuple(origins[i]), tuple(directions[i])
            )
            blender_hit[i] = found
            if found:
                blender_point[i] = location
        both = hits.hit & blender_hit
        facing = both & (np.abs(np.einsum("ij,ij->i", hits.normal, directions)) > 0.3)
        distance = np.linalg.norm(hits.point - blender_point, axis=1)[facing] / size
        results.append(
            (
                float(np.mean(hits.hit == blender_hit)),
                float(distance.max()),
                float(np.median(distance)),
                int(facing.sum()),
                float(np.sort(distance)[-2]),  # all but the largest
                int(np.sum(distance > OUTLIER_TOLERANCES * tolerance)),
            )
        )
    return results


@pytest.mark.parametrize(
    "mode, axis, factor",
    [("TWIST", "Z", 1.2), ("BEND", "X", 0.9), ("TAPER", "Z", 0.6), ("STRETCH", "Y", 0.4)],
)
def test_deformed_hits_converge_to_blenders_ray_casts(bpy_module, addon, mode, axis, factor):
    bpy = bpy_module
    bpy.ops.mesh.analytic_torus_add(
        major_radius=1.0, minor_radius=0.35, location=(1.0, -2.0, 0.5), rotation=(0.4, 0.1, 0.3)
    )
    obj = bpy.context.object
    obj.scale = (1.5, 1.0, 0.8)
    modifier = obj.modifiers.new("SD", "SIMPLE_DEFORM")
    modifier.deform_method, modifier.deform_axis, modifier.limits = mode, axis, (0.1, 0.9)
    if mode in ("TWIST", "BEND"):
        modifier.angle = factor
    else:
        modifier.factor = factor
    bpy.context.view_layer.update()
    results = _deformed_hits_versus_blender(bpy, addon, obj, np.random.default_rng(7))
    print(
        mode,
        [
            f"tol {t:g}: agree {a:.4f} max {m:.2e} 2nd {s:.2e} median {md:.2e} ({n})"
            for t, (a, m, md, n, s, _) in zip(CONVERGENCE_TOLERANCES, results, strict=True)
        ],
    )
    agreement, largest, median, typical = ([r[i] for r in results] for i in (0, 1, 2, 4))
    assert all(r[3] > 80 for r in results)
    # The difference shrinks as the tessellation grows and stays within a few tolerances, for all
    # rays (one BEND ray on Blender 4.2 / NumPy 1.26 used to miss the fold's near sheet: the
    # march's kink search met the bend's preimage gap; pinned in tests/core/deformed).
    assert typical[0] > typical[1] > typical[2] and median[0] > median[1] > median[2]
    for tolerance, outliers in zip(CONVERGENCE_TOLERANCES, (r[5] for r in results), strict=True):
        assert outliers == 0, (tolerance, outliers)
    assert agreement[-1] >= agreement[0] and agreement[-1] > 0.98


# -- Simple Deform at legal extremes (issue 10) ---------------------------------------------------


def _add_camera(bpy, location=(0.0, -7.0, 0.0)):
    from mathutils import Vector

    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    bpy.context.scene.collection.objects.link(camera)
    camera.location = location
    camera.rotation_euler = (
        (Vector((0.0, 0.0, 0.0)) - Vector(location)).to_track_quat("-Z", "Y").to_euler()
    )
    bpy.context.scene.camera = camera
    bpy.context.view_layer.update()
    return camera


def _depth_pass(bpy, addon):
    """The depth of a real render (render.render with the engine) and its objects, problems."""
    import importlib

    operators = importlib.import_module(addon.__name__ + ".operators.render")
    result, frame, _report = operators.render_passes(bpy.context, ["depth"])
    return result.passes["depth"], frame.objects, frame.problems


@pytest.mark.parametrize("angle", [1e2, 1e3, 1e4, 1e6])
def test_a_sphere_twisted_about_its_axis_keeps_every_pixel(bpy_module, addon, angle):
    """A twist about the sphere's own axis leaves it unchanged: the camera render must cover
    the same pixels at the same depths (issue 10 measured 216 → 190 → 32 → 0 of 216 pixels)."""
    bpy = bpy_module
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 18, 12
    bpy.ops.mesh.analytic_sphere_add(radius=1.0, location=(0.0, 0.0, 0.0))
    sphere = bpy.context.object
    _add_camera(bpy, (0.0, -4.0, 0.0))
    plain, _, problems = _depth_pass(bpy, addon)
    assert not problems
    modifier = sphere.modifiers.new("Twist", "SIMPLE_DEFORM")
    modifier.deform_method, modifier.deform_axis, modifier.angle = "TWIST", "Z", angle
    bpy.context.view_layer.update()
    twisted, objects, problems = _depth_pass(bpy, addon)
    assert objects == [sphere] and not problems
    covered = np.isfinite(plain)
    assert covered.sum() >= 100  # 124 of the 216 pixels
    assert np.array_equal(np.isfinite(twisted), covered)
    assert np.allclose(twisted[covered], plain[covered], rtol=0.0, atol=1e-8)


@pytest.mark.parametrize("mode, angle", [("BEND", 1e4), ("BEND", -1e6), ("TWIST", 3.4e38)])
def test_a_deform_past_the_core_limit_is_left_out_of_pick_and_render_by_name(
    bpy_module, addon, tmp_path, mode, angle
):
    """Pick and the camera render report the object's modifier and its Angle and leave the
    scene unchanged; the other objects are still picked and rendered."""
    import importlib

    bpy = bpy_module
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 16, 12
    bpy.ops.mesh.analytic_sphere_add(radius=1.0, location=(-1.2, 0.0, 0.0))
    sphere = bpy.context.object
    modifier = sphere.modifiers.new("Huge Deform", "SIMPLE_DEFORM")
    modifier.deform_method, modifier.deform_axis, modifier.angle = mode, "Z", angle
    bpy.ops.mesh.analytic_torus_add(major_radius=0.6, minor_radius=0.2, location=(1.2, 0.0, 0.0))
    torus = bpy.context.object
    _add_camera(bpy)

    def images():  # Blender's viewer image "Render Result" aside (render.render makes it)
        return len([image for image in bpy.data.images if image.type != "RENDER_RESULT"])

    before = (
        sorted(obj.name for obj in bpy.data.objects),
        len(sphere.data.vertices),
        modifier.angle,
        tuple(sphere.matrix_world.translation),
        images(),
    )
    expected = (
        f"'{sphere.name}': modifier 'Huge Deform': Angle must be at most "
        f"{256 if mode == 'BEND' else 1 << 20} turns"
    )
    # Pick: the session's problems become the operator's "Left out: …" warnings.
    pick = importlib.import_module(addon.__name__ + ".operators.pick")
    session = pick.PickSession(bpy.context)
    assert len(session.problems) == 1 and session.problems[0].startswith(expected)
    assert session.objects == [torus]
    # The camera render: the same report, in the operator's stored report.
    assert bpy.ops.render.analytic_camera(passes={"DEPTH"}, output_dir=str(tmp_path)) == {
        "FINISHED"
    }
    output_module = importlib.import_module(addon.__name__ + ".render_output")
    report = output_module.last_report(bpy.context.window_manager)
    assert report["objects"] == [torus.name]
    assert any(problem.startswith(expected) for problem in report["problems"])
    after = (
        sorted(obj.name for obj in bpy.data.objects),
        len(sphere.data.vertices),
        modifier.angle,
        tuple(sphere.matrix_world.translation),
        images() - 1,
    )  # the render's own Depth image
    assert after == before
