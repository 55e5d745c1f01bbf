"""Issue 13, "the new solids are in the Add menu": the Box, Disc, Superellipsoid and Supertoroid
families and the partial (swept, height-banded) Sphere, Cylinder, Cone and Torus, from their Add
operators to the pick and the render engine's scene.
"""

import importlib
from types import SimpleNamespace

import numpy as np
import pytest
from panel_layout import Layout

# (case id, operator, arguments, family, core surface built here from the core's constructors)
SOLID_CASES = [
    (
        "box",
        "analytic_box_add",
        dict(dimensions=(2.0, 1.0, 0.5)),
        "BOX",
        lambda core: core.Box((1.0, 0.5, 0.25)),
    ),
    ("disc", "analytic_disc_add", dict(radius=1.5), "DISC", lambda core: core.Disc(1.5, 0.0)),
    (
        "annulus",
        "analytic_disc_add",
        dict(radius=2.0, inner_radius=0.5),
        "DISC",
        lambda core: core.Disc(2.0, 0.5),
    ),
    (
        "superellipsoid",
        "analytic_superellipsoid_add",
        dict(semi_axes=(1.0, 1.0, 1.0), exponent_e=0.5, exponent_n=0.5, tolerance=1e-2),
        "SUPERELLIPSOID",
        lambda core: core.Superellipsoid(0.5, 0.5),
    ),
    (
        "supertoroid",
        "analytic_supertoroid_add",
        dict(major_radius=1.0, minor_radius=0.25, exponent_e=1.0, exponent_n=0.5, tolerance=1e-2),
        "SUPERTOROID",
        lambda core: core.Supertoroid(1.0, 0.25, 1.0, 0.5),
    ),
    (
        "partial-sphere",
        "analytic_sphere_add",
        dict(radius=1.0, sweep_angle=np.pi, height_range=(0.25, 1.0)),
        "SPHERE",
        lambda core: core.Partial(core.Sphere(1.0), np.pi, (-0.5, 1.0)),
    ),
    (
        "partial-cylinder",
        "analytic_cylinder_add",
        dict(radius=1.0, depth=2.0, sweep_angle=1.5 * np.pi, height_range=(0.0, 0.75)),
        "CYLINDER",
        lambda core: core.Partial(core.Cylinder(1.0, 2.0, True), 1.5 * np.pi, (-1.0, 0.5)),
    ),
    (
        "partial-cone",
        "analytic_cone_add",
        dict(radius1=1.0, radius2=0.0, depth=2.0, sweep_angle=np.pi / 2),
        "CONE",
        lambda core: core.Partial(core.Cone(1.0, 0.0, 2.0, True), np.pi / 2, (-1.0, 1.0)),
    ),
    (
        "partial-torus",
        "analytic_torus_add",
        dict(major_radius=1.0, minor_radius=0.25, height_range=(0.5, 1.0)),
        "TORUS",
        lambda core: core.Partial(core.Torus(1.0, 0.25), 2.0 * np.pi, (0.0, 0.25)),
    ),
]
IDS = [case[0] for case in SOLID_CASES]


def add(bpy, operator_name, **arguments):
    result = getattr(bpy.ops.mesh, operator_name)(**arguments)
    assert result == {"FINISHED"}
    return bpy.context.object


def definition_of(addon_module):
    return addon_module.addon.definition


@pytest.mark.parametrize("case", SOLID_CASES, ids=IDS)
def test_each_solid_adds_from_its_operator_within_tolerance(clean_scene, addon_module, case):
    bpy = clean_scene
    _, operator_name, arguments, family, expected = case
    obj = add(bpy, operator_name, **arguments)
    props = obj.analytic_surface
    assert (props.is_analytic, props.family, props.status) == (True, family, "")
    definition = definition_of(addon_module)
    values = definition.family_values(family, props)
    surface = definition.surface_from_values(family, values)
    core = addon_module.core
    reference = expected(core)
    inner = surface.surface if isinstance(surface, core.Instance) else surface
    assert repr(inner) == repr(reference)
    # The mesh in Blender is the core's tessellation, within the tolerance of the surface.
    size = definition.surface_size(surface)
    assert len(obj.data.polygons) == props.face_count > 0
    assert 0.0 <= props.max_deviation <= np.float32(props.tolerance * size) * (1 + 1e-6)
    positions = np.array([v.co for v in obj.data.vertices], dtype=np.float64)
    lo, hi = (np.asarray(c) for c in surface.bounds())
    assert np.all(positions >= lo - 1e-6) and np.all(positions <= hi + 1e-6)


def test_box_dimensions_are_full_sizes_like_blenders_cube(clean_scene, addon_module):
    """The default Box is Blender's default cube: 2 × 2 × 2, its eight corners at ±1."""
    bpy = clean_scene
    obj = add(bpy, "analytic_box_add")
    assert tuple(obj.analytic_surface.dimensions) == (2.0, 2.0, 2.0)
    corners = {tuple(v.co) for v in obj.data.vertices}
    assert corners == {(x, y, z) for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)}
    assert len(obj.data.polygons) == 6
    assert tuple(obj.dimensions) == (2.0, 2.0, 2.0)  # Blender's own measure agrees


def test_whole_defaults_keep_the_existing_meshes_identical(clean_scene, addon_module):
    """Sweep 360° and height (0, 1) are the whole primitive itself, not a Partial of it: the
    Sphere, Cylinder, Cone and Torus mesh exactly as the core meshes the uncut primitive."""
    core = addon_module.core
    definition = definition_of(addon_module)
    tessellate = importlib.import_module(addon_module.__name__ + ".core.tessellation").tessellate
    wholes = {
        "SPHERE": (dict(radius=1.0), core.Sphere(1.0)),
        "CYLINDER": (dict(radius=1.0, depth=2.0, caps=True), core.Cylinder(1.0, 2.0, True)),
        "CONE": (
            dict(radius1=1.0, radius2=0.0, depth=2.0, caps=True),
            core.Cone(1.0, 0.0, 2.0, True),
        ),
        "TORUS": (dict(major_radius=1.0, minor_radius=0.25), core.Torus(1.0, 0.25)),
    }
    for family, (values, whole) in wholes.items():
        record = definition.FAMILIES[family]
        full = {name: record.default(name) for name in record.parameters} | values
        # Also as Blender stores it: 2π in float32 reads back as 2π (intended_float).
        full["sweep_angle"] = float(np.float32(full["sweep_angle"]))
        full = definition.family_values(family, SimpleNamespace(**full))
        surface = definition.surface_from_values(family, full)
        assert type(surface) is type(whole) and repr(surface) == repr(whole)
        built = definition.build_preview(family, full, 1e-3)
        mesh = tessellate(whole, 1e-3 * definition.surface_size(whole))
        assert np.array_equal(built.mesh.vertices, mesh.vertices)
        assert np.array_equal(built.mesh.corner_verts, mesh.corner_verts)
        assert np.array_equal(built.mesh.corner_normals, mesh.corner_normals)


def test_redo_panel_shows_each_solids_fields(bpy_module, addon_module):
    definition = definition_of(addon_module)
    for name in ("box", "disc", "superellipsoid", "supertoroid", "sphere", "torus"):
        operator = getattr(bpy_module.types, f"MESH_OT_analytic_{name}_add")
        log = []
        stand_in = SimpleNamespace(
            layout=Layout(log),
            surface_family=operator.surface_family,
            tolerance=1e-3,
            align="WORLD",
            location=(0, 0, 0),
            rotation=(0, 0, 0),
            **definition.DEFAULTS,
        )
        operator.draw(stand_in, SimpleNamespace())
        shown = [entry[1] for entry in log if entry[0] == "prop"]
        assert shown == (
            list(definition.FAMILIES[operator.surface_family].parameters)
            + ["tolerance", "align", "location", "rotation"]
        )


def test_redo_with_new_values_rebuilds_the_object(clean_scene, addon_module):
    """What the redo panel does: undo the Add, run it again with the changed values."""
    bpy = clean_scene
    bpy.ops.ed.undo_push(message="before")
    bpy.ops.mesh.analytic_disc_add("EXEC_DEFAULT", True, radius=1.0)
    name = bpy.context.object.name
    bpy.ops.ed.undo()
    assert name not in bpy.data.objects and len(bpy.data.objects) == 0
    bpy.ops.mesh.analytic_disc_add("EXEC_DEFAULT", True, radius=1.0, inner_radius=0.5)
    obj = bpy.context.object
    props = obj.analytic_surface
    assert len(bpy.data.objects) == 1
    assert (props.family, props.radius, props.inner_radius) == ("DISC", 1.0, 0.5)
    rho = np.hypot(*np.array([v.co[:2] for v in obj.data.vertices]).T)
    assert rho.min() == pytest.approx(0.5, abs=1e-6)
    assert rho.max() == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize(
    "operator_name, arguments, label",
    [
        ("analytic_box_add", dict(dimensions=(1.0, 0.0, 1.0)), "Dimensions"),
        ("analytic_disc_add", dict(radius=1.0, inner_radius=1.5), "Inner Radius"),
        ("analytic_disc_add", dict(radius=-1.0), "Radius"),
        ("analytic_superellipsoid_add", dict(exponent_e=9.0), "Exponent E"),
        ("analytic_superellipsoid_add", dict(exponent_n=0.0), "Exponent N"),
        ("analytic_superellipsoid_add", dict(semi_axes=(1.0, -1.0, 1.0)), "Semi Axes"),
        ("analytic_supertoroid_add", dict(major_radius=0.2, minor_radius=0.3), "Minor Radius"),
        ("analytic_sphere_add", dict(sweep_angle=0.0), "Sweep"),
        ("analytic_torus_add", dict(height_range=(0.6, 0.4)), "Height Range"),
        ("analytic_cylinder_add", dict(height_range=(-0.5, 1.0)), "Height Range"),
    ],
)
def test_bad_values_are_refused_by_their_label_and_the_scene_is_unchanged(
    clean_scene, addon_module, operator_name, arguments, label
):
    bpy = clean_scene
    objects, meshes = len(bpy.data.objects), len(bpy.data.meshes)
    with pytest.raises(RuntimeError) as raised:
        getattr(bpy.ops.mesh, operator_name)(**arguments)
    message = str(raised.value)
    assert "Cannot add" in message and f": {label} " in message, message
    assert (len(bpy.data.objects), len(bpy.data.meshes)) == (objects, meshes)


def test_the_pick_and_the_engine_scene_hit_the_exact_box(clean_scene, addon_module):
    """A ray from the test hits the analytic box where core.Box says, through the scene the pick
    and the render engine build (not the mesh)."""
    bpy = clean_scene
    core = addon_module.core
    obj = add(bpy, "analytic_box_add", dimensions=(2.0, 1.0, 0.5), location=(1.0, 2.0, 3.0))
    obj.rotation_euler = (0.3, 0.2, 0.1)
    bpy.context.view_layer.update()
    analytic_scene = importlib.import_module(addon_module.__name__ + ".addon.analytic_scene")
    for for_render in (False, True):
        scene, objects, problems = analytic_scene.build_scene(bpy.context, for_render)
        assert (objects, problems) == ([obj], [])
        # The object's placement is Blender's (float32) matrix_world, read in float64.
        world_from_local = core.Affine(np.array(obj.matrix_world, dtype=np.float64))
        origins = np.array([[1.0, 2.0, 10.0], [1.2, 1.9, -10.0], [6.0, 2.1, 3.0]])
        directions = np.array([1.0, 2.0, 3.0]) - origins
        rays = core.Rays(origins, directions)
        hits = scene.intersect(rays)
        # The same rays against core.Box itself, mapped into its local frame here.
        local_from_world = world_from_local.inverse()
        local = core.Rays(
            local_from_world.apply_points(origins), local_from_world.apply_vectors(directions)
        )
        expected = core.Box((1.0, 0.5, 0.25)).intersect(local)
        assert hits.hit.all() and expected.hit.all()
        assert np.allclose(hits.t, expected.t, rtol=1e-12, atol=0)
        normals = world_from_local.apply_normals(expected.normal)
        assert np.allclose(hits.normal, normals, atol=1e-12)


def test_the_engine_scene_sees_the_cut_away_part_of_a_partial_sphere_as_empty(
    clean_scene, addon_module
):
    bpy = clean_scene
    core = addon_module.core
    add(bpy, "analytic_sphere_add", radius=1.0, sweep_angle=np.pi)  # the half with y ≥ 0
    analytic_scene = importlib.import_module(addon_module.__name__ + ".addon.analytic_scene")
    scene, _, _ = analytic_scene.build_scene(bpy.context, True)
    rays = core.Rays(
        np.array([[0.0, 5.0, 0.0], [0.0, -5.0, 0.0]]), np.array([[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    )
    hits = scene.intersect(rays)
    # From +Y the near side is kept (t = 4); from −Y the near side is cut away and the ray
    # meets the inside of the kept half (t = 6), as PBRT's partial sphere does.
    assert np.allclose(hits.t, [4.0, 6.0], rtol=1e-12)


def test_the_solids_are_in_the_add_menu_in_blenders_order_with_its_icons(bpy_module, addon_module):
    menu_class = bpy_module.types.VIEW3D_MT_analytic_surface_add
    operators = []

    class Recording:
        operator_context = ""

        def operator(self, idname, text="", icon="NONE", **_):
            operators.append((idname, text, icon))
            return SimpleNamespace()

        def separator(self, **_):
            pass

        def label(self, **_):
            pass

        def menu(self, *_, **__):
            pass

    menu_class.draw(SimpleNamespace(layout=Recording()), bpy_module.context)
    names = [idname.split(".")[1] for idname, _, _ in operators]
    order = [
        "analytic_sphere_add",
        "analytic_plane_add",
        "analytic_box_add",
        "analytic_disc_add",
        "analytic_cylinder_add",
        "analytic_cone_add",
        "analytic_torus_add",
        "analytic_quadric_add",
        "analytic_superellipsoid_add",
        "analytic_supertoroid_add",
    ]
    assert names[: len(order)] == order
    icons = {idname: icon for idname, _, icon in operators}
    assert icons["mesh.analytic_box_add"] == "MESH_CUBE"
    assert icons["mesh.analytic_disc_add"] == "MESH_CIRCLE"
    # Every icon is one Blender knows (an unknown one would raise when the menu is drawn).
    known = bpy_module.types.UILayout.bl_rna.functions["prop"].parameters["icon"].enum_items.keys()
    assert {icon for _, _, icon in operators} <= set(known)


def test_the_earlier_families_keep_their_stored_enum_numbers(bpy_module, addon_module):
    """A .blend stores the family enum's number: the solids are appended, so a file saved before
    them still reads as the same family (Sphere 0, ..., Parametric Formula 13)."""
    items = (
        bpy_module.types.Object.bl_rna.properties["analytic_surface"]
        .fixed_type.bl_rna.properties["family"]
        .enum_items
    )
    numbers = {item.identifier: item.value for item in items}
    earlier = [
        "SPHERE",
        "PLANE",
        "CYLINDER",
        "CONE",
        "TORUS",
        "QUADRIC",
        "PARAMETRIC_SPHERE",
        "PARAMETRIC_TORUS",
        "REVOLUTION",
        "TEAPOT",
        "MOBIUS",
        "KLEIN_BOTTLE",
        "IMPLICIT_FORMULA",
        "PARAMETRIC_FORMULA",
    ]
    assert [numbers[name] for name in earlier] == list(range(14))
    assert sorted(numbers[name] for name in ("BOX", "DISC", "SUPERELLIPSOID", "SUPERTOROID")) == [
        14,
        15,
        16,
        17,
    ]


def test_a_pinched_superellipsoid_adds_without_freezing(clean_scene, addon_module):
    """Issue 13 regression: exponents of 8 kept the octree refining for minutes (Blender
    frozen); on Barr's grid the Add is within the tolerance, with finite exact normals."""
    bpy = clean_scene
    obj = add(bpy, "analytic_superellipsoid_add", exponent_e=8.0, exponent_n=8.0)
    props = obj.analytic_surface
    assert props.status == "" and 0 < props.face_count < 50_000
    assert props.max_deviation <= np.float32(props.tolerance * 1.0625) * (1 + 1e-6)
    definition = definition_of(addon_module)
    built = definition.build_preview(
        "SUPERELLIPSOID", definition.family_values("SUPERELLIPSOID", props), props.tolerance
    )
    assert np.isfinite(built.mesh.corner_normals).all()
