"""core.render plans: only what is asked for is traced, and skipping changes no pixel."""

import os

import numpy as np
import pytest

import core
from core.render import (
    Camera,
    Light,
    Render,
    RenderCancelled,
    make_plan,
    render,
    visualize,
    write_png,
)
from core.render.images import read_png
from harness.geometry import look_at


def translation(x, y, z):
    matrix = np.eye(4)
    matrix[:3, 3] = x, y, z
    return matrix


def scene_and_camera(width=64, height=48):
    scene = core.Scene(
        [
            core.Instance(core.Torus(1.0, 0.3), translation(0, 0, 0), "torus"),
            core.Instance(core.Sphere(0.6), translation(2.2, 0.5, 0), "sphere"),
            core.Instance(core.Plane(size=20.0), translation(0, 0, -0.6), "floor"),
            core.Instance(core.Sphere(0.5), translation(0, 0, 30.0), "behind"),  # above the view
        ]
    )
    camera = Camera(matrix_world=look_at((0.0, -7.0, 3.0)), resolution_x=width, resolution_y=height)
    return scene, camera


LIGHTS = (
    Light("SUN", 2.0, direction=(-0.3, 0.4, -1.0), name="sun"),
    Light("POINT", 800.0, location=(3.0, -3.0, 5.0), name="point"),
)


def test_no_pass_traces_nothing():
    scene, camera = scene_and_camera()
    result = render(make_plan(scene, camera, []))
    assert result.passes == {} and result.stats["camera_rays"] == 0


def test_unknown_pass_is_refused():
    scene, camera = scene_and_camera()
    with pytest.raises(ValueError, match="passes"):
        make_plan(scene, camera, ["depth", "beauty"])


def test_depth_alone_computes_no_geometry_and_equals_the_full_render():
    scene, camera = scene_and_camera()
    depth = render(make_plan(scene, camera, ["depth", "index"]))
    assert depth.stats["geometry_evaluations"] == 0 and depth.stats["shadow_rays"] == 0
    full = render(make_plan(scene, camera, [], LIGHTS, everything=True))
    assert np.array_equal(depth.passes["depth"], full.passes["depth"])
    assert np.array_equal(depth.passes["index"], full.passes["index"])
    assert full.stats["geometry_evaluations"] >= full.stats["pixels_hit"] > 0


def test_plan_and_everything_give_the_same_shaded_image_with_fewer_rays():
    scene, camera = scene_and_camera()
    lights = LIGHTS + (
        Light("POINT", 500.0, location=(0, 0, 4), visible=False, name="hidden"),
        Light(
            "SPOT",
            900.0,
            location=(0, -3, 4),
            direction=(0, 0.6, -1),
            spot_size=0.6,
            cast_shadow=False,
            name="spot",
        ),
    )
    plan = make_plan(scene, camera, ["shaded"], lights)
    assert plan.shadowed == [0, 1] and plan.unshadowed == [3]
    assert plan.skipped_lights == [(2, "hidden from the render")]
    assert [scene.instances[i].name for i in plan.culled] == ["behind"]
    text = "\n".join(plan.describe())
    assert "culled" in text and "hidden" in text and "without shadows" in text
    lean = render(plan)
    naive = render(make_plan(scene, camera, ["shaded"], lights, everything=True))
    assert np.allclose(lean.passes["shaded"], naive.passes["shaded"], rtol=0, atol=1e-12)
    assert lean.stats["shadow_rays"] < naive.stats["shadow_rays"]
    assert lean.stats["instance_tests"] < naive.stats["instance_tests"]
    # A light that is hidden or casts no shadow gets no shadow ray.
    hit = lean.stats["pixels_hit"]
    assert lean.stats["shadow_rays"] + lean.stats["shadow_rays_skipped"] == 2 * hit
    assert naive.stats["shadow_rays"] == len(lights) * hit


def test_an_instance_outside_the_view_still_casts_its_shadow():
    floor = core.Instance(core.Plane(size=None), np.eye(4), "floor")
    blocker = core.Instance(core.Sphere(1.0), translation(0, 0, 50), "blocker")  # out of view
    camera = Camera(matrix_world=look_at((0.0, -6.0, 6.0)), resolution_x=32, resolution_y=32)
    plan = make_plan(
        core.Scene([floor, blocker]),
        camera,
        ["shaded"],
        [Light("POINT", 1000.0, location=(0, 0, 100))],
    )
    assert plan.culled == [1]
    shaded = render(plan).passes["shaded"]
    centre = shaded[16, 16]
    assert np.allclose(centre, 0.8 * plan.world_color)  # only the world: in the shadow


def test_shadow_rays_offset_by_the_error_bound_never_self_shadow_a_convex_surface():
    rng = np.random.default_rng(6)
    for trial in range(5):
        centre = rng.uniform(-1, 1, 3)
        sphere = core.Instance(core.Sphere(rng.uniform(0.3, 2.0)), translation(*centre), "s")
        direction = rng.normal(size=3)
        camera = Camera(
            matrix_world=look_at(centre + rng.normal(size=3) * 6, target=centre),
            resolution_x=40,
            resolution_y=40,
        )
        sun = Light("SUN", 1.0, direction=tuple(direction))
        plan = make_plan(
            core.Scene([sphere]), camera, ["shaded", "normal"], [sun], world_color=(0, 0, 0)
        )
        result = render(plan)
        normal = result.passes["normal"]
        hit = np.isfinite(normal).all(axis=-1)
        facing = hit & (normal @ (-direction / np.linalg.norm(direction)) > 0)
        assert facing.any()
        assert (result.passes["shaded"][facing].max(axis=-1) > 0).all(), trial


def test_lambert_sun_on_a_plane_is_albedo_over_pi_times_strength_cosine():
    plane = core.Instance(core.Plane(size=None), np.eye(4), "floor")
    camera = Camera(
        matrix_world=look_at((0.0, 0.0, 5.0), up=(0, 1, 0)), resolution_x=4, resolution_y=4
    )
    tilt = np.radians(30.0)
    sun = Light("SUN", 3.0, color=(1.0, 0.5, 0.25), direction=(0.0, np.sin(tilt), -np.cos(tilt)))
    result = render(
        make_plan(
            core.Scene([plane]),
            camera,
            ["shaded"],
            [sun],
            world_color=(0.1, 0.1, 0.1),
            albedo=[(0.5, 0.5, 0.5)],
        )
    )
    expected = 0.5 / np.pi * 3.0 * np.cos(tilt) * np.array([1.0, 0.5, 0.25]) + 0.05
    assert np.allclose(result.passes["shaded"], expected)


def test_point_light_falls_off_with_the_square_of_distance_and_spot_cone_cuts():
    plane = core.Instance(core.Plane(size=None), np.eye(4), "floor")
    camera = Camera(
        matrix_world=look_at((0.0, 0.0, 5.0), up=(0, 1, 0)),
        resolution_x=3,
        resolution_y=3,
        kind="ORTHO",
        ortho_scale=3.0,
    )
    for height in (1.0, 2.0):
        point = Light("POINT", 100.0, location=(0, 0, height))
        centre = render(
            make_plan(
                core.Scene([plane]),
                camera,
                ["shaded"],
                [point],
                world_color=(0, 0, 0),
                albedo=[(1, 1, 1)],
            )
        ).passes["shaded"][1, 1]
        assert centre[0] == pytest.approx(100 / (4 * np.pi) / height**2 / np.pi)
    spot = Light(
        "SPOT", 100.0, location=(0, 0, 1), direction=(0, 0, -1), spot_size=0.5, spot_blend=0.0
    )
    shaded = render(
        make_plan(core.Scene([plane]), camera, ["shaded"], [spot], world_color=(0, 0, 0))
    ).passes["shaded"]
    assert shaded[1, 1, 0] > 0 and shaded[0, 0, 0] == 0  # corner lies outside the cone


def test_progress_is_reported_and_cancelling_returns_nothing():
    scene, camera = scene_and_camera(32, 100)
    seen = []
    render(make_plan(scene, camera, ["depth"], tile_rows=10), progress=seen.append)
    assert seen == pytest.approx([i / 10 for i in range(1, 11)])
    job = Render(make_plan(scene, camera, ["depth"], tile_rows=10))
    with pytest.raises(RenderCancelled):
        job.run(progress=lambda fraction: fraction < 0.3)
    with pytest.raises(RenderCancelled):
        job.result()


def test_png_round_trip_and_no_partial_file(tmp_path):
    scene, camera = scene_and_camera(20, 10)
    result = render(make_plan(scene, camera, ["normal", "index", "depth", "uv"]))
    for name, image in result.passes.items():
        rgba = visualize(name, image)
        path = write_png(str(tmp_path / f"{name}.png"), rgba)
        back = read_png(path)
        assert back.shape == (10, 20, 4)
        assert np.array_equal(back, np.round(rgba * 255).astype(np.uint8))
    assert not [name for name in os.listdir(tmp_path) if name.endswith(".partial")]


def _one_deformed_three_rigid():
    torus = core.Torus(1.0, 0.3)
    lo, hi = torus.bounds()
    twist = core.SimpleDeform("TWIST", "Z", 1.2, (lo[2], hi[2]))
    return core.Scene(
        [
            core.Instance(core.Sphere(0.6), translation(2.2, 0.5, 0), "sphere"),
            core.Instance(
                core.DeformedSurface(torus, [twist], translation(-1.5, 0, 0)), None, "Torus.001"
            ),
            core.Instance(core.Torus(1.0, 0.3), translation(0.5, 1.5, 0), "torus"),
            core.Instance(core.Plane(size=20.0), translation(0, 0, -0.6), "floor"),
        ]
    )


def test_deformation_inversion_only_for_the_deformed_instance():
    from core.render.plan import needs_inversion

    scene = _one_deformed_three_rigid()
    _, camera = scene_and_camera(32, 24)
    plan = make_plan(scene, camera, ["depth", "shaded"], LIGHTS)
    assert plan.deformed == [1] and plan.rigid == [0, 2, 3]
    assert [needs_inversion(instance) for instance in scene.instances] == [
        False,
        True,
        False,
        False,
    ]
    assert (
        "deformation inversion: 1 of 4 instances (Torus.001); skipped for 3 rigid ones"
        in plan.describe()
    )
    result = render(plan)
    stats = result.stats
    # Only the deformed instance's camera rays were marched along curves (shadow rays go to
    # Scene.occluded, which reports no per-instance counts).
    assert 0 < stats["inversion_tests"] < stats["instance_tests"]
    assert result.passes["depth"][np.isfinite(result.passes["depth"])].size == stats["pixels_hit"]
    rigid = make_plan(core.Scene([scene.instances[0], scene.instances[2]]), camera, ["depth"])
    assert rigid.deformed == [] and render(rigid).stats["inversion_tests"] == 0
    assert "deformation inversion: 0 of 2 instances; skipped for 2 rigid ones" in rigid.describe()


def test_threads_give_the_same_images_and_counts_as_one_thread():
    scene, camera = scene_and_camera(48, 40)
    plan = make_plan(
        scene, camera, ["depth", "normal", "index", "uv", "shaded"], LIGHTS, tile_rows=4
    )
    one = Render(plan, threads=1).run()
    two = Render(plan, threads=2).run()
    assert one.stats["threads"] == 1 and two.stats["threads"] == 2
    for name in plan.passes:
        assert np.array_equal(one.passes[name], two.passes[name], equal_nan=True), name
    for name in (
        "camera_rays",
        "instance_tests",
        "node_tests",
        "geometry_evaluations",
        "pixels_hit",
        "shadow_rays",
        "shadow_rays_skipped",
    ):
        assert one.stats[name] == two.stats[name], name


def test_threaded_progress_reports_every_tile_and_cancel_refuses_the_result():
    scene, camera = scene_and_camera(32, 100)
    seen = []
    render(make_plan(scene, camera, ["depth"], tile_rows=10), progress=seen.append, threads=2)
    assert seen == pytest.approx([i / 10 for i in range(1, 11)])
    job = Render(make_plan(scene, camera, ["depth"], tile_rows=10), threads=2)
    with pytest.raises(RenderCancelled):
        job.run(progress=lambda fraction: fraction < 0.3)
    assert job.cancelled and job._pool is None  # the workers were joined
    with pytest.raises(RenderCancelled):
        job.result()
    with pytest.raises(RenderCancelled):
        job.advance()


def test_advance_collects_tiles_without_waiting_and_equals_run():
    scene, camera = scene_and_camera(40, 30)
    plan = make_plan(scene, camera, ["shaded", "index"], LIGHTS, tile_rows=3)
    job = Render(plan, threads=2)
    assert job.advance(timeout=0.0) >= 0 and len(job._running) <= 2 * job.threads
    while not job.done:
        job.advance(timeout=None)
    assert job._pool is None
    expected = Render(plan, threads=1).run()
    assert np.array_equal(job.result().passes["shaded"], expected.passes["shaded"])
    assert np.array_equal(job.result().passes["index"], expected.passes["index"])


def test_threads_and_tile_rows_are_checked():
    scene, camera = scene_and_camera(8, 8)
    plan = make_plan(scene, camera, ["depth"])
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="threads"):
            Render(plan, threads=bad)
    with pytest.raises(ValueError, match="tile_rows"):
        make_plan(scene, camera, ["depth"], tile_rows=0)


def test_each_tile_traces_only_the_instances_in_its_rows():
    scene, camera = scene_and_camera(64, 48)
    plan = make_plan(scene, camera, ["index"], tile_rows=4)
    names = [instance.name for instance in scene.instances]
    # The culled instance is in no tile; some tiles skip the sphere, all hold the torus or floor.
    assert not any(names.index("behind") in tile for tile in plan.tile_instances)
    assert any(names.index("sphere") not in tile for tile in plan.tile_instances)
    assert any(names.index("sphere") in tile for tile in plan.tile_instances)
    index = render(plan).passes["index"]
    # Nothing was lost: the same image as tracing every instance everywhere.
    assert np.array_equal(
        index, render(make_plan(scene, camera, [], everything=True)).passes["index"]
    )
    for (start, stop), tile in zip(plan.tiles, plan.tile_instances, strict=True):
        assert set(np.unique(index[start:stop])) - {-1} <= set(tile.tolist())
    text = "\n".join(plan.describe())
    assert "12 tiles of 4 rows" in text and "bounding volume hierarchy" in text


def forked_images_equal_serial_ones():
    """The check of the test below, run in a fresh interpreter by it."""
    scene, camera = scene_and_camera(40, 30)
    plan = make_plan(scene, camera, ["shaded", "index", "depth"], LIGHTS, tile_rows=5)
    forked = Render(plan, threads=2, processes=True).run()
    serial = Render(plan, threads=1).run()
    assert forked.stats["processes"] and forked.stats["camera_rays"] == 1200
    for name in plan.passes:
        assert np.array_equal(forked.passes[name], serial.passes[name]), name
    print("forked and serial images equal")


def test_forked_processes_give_the_same_images():
    # In a fresh interpreter: this pytest process may already hold other threads (the bpy
    # module's, when the add-on tests ran first), and fork() from a multi-threaded process can
    # deadlock the child (Python 3.12+ warns about it).
    import subprocess
    import sys

    root = os.path.dirname(
        os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    )
    code = (
        f"import sys; sys.path.insert(0, {root!r}); "
        "from tests.core.render.test_render_plan import forked_images_equal_serial_ones; "
        "forked_images_equal_serial_ones()"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=root, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "forked and serial images equal" in result.stdout


def test_culled_shadow_rays_find_every_shadow_of_random_scenes():
    # Shadows culled by chunk boxes and light-space projections against every instance tested
    # for every shadow ray (the naive baseline): the same image, pixel for pixel.
    rng = np.random.default_rng(9)
    for trial in range(4):
        instances = [core.Instance(core.Plane(size=None), translation(0, 0, -1.0), "floor")]
        for k in range(6):
            surface = (
                core.Sphere(rng.uniform(0.2, 0.6))
                if k % 2
                else core.Torus(rng.uniform(0.3, 0.6), rng.uniform(0.05, 0.2))
            )
            instances.append(core.Instance(surface, translation(*rng.uniform(-2, 2, 3)), f"o{k}"))
        scene = core.Scene(instances)
        camera = Camera(
            matrix_world=look_at(rng.uniform(-1, 1, 3) + (0, -8, 4)),
            resolution_x=48,
            resolution_y=36,
        )
        lights = [
            Light("POINT", 500.0, location=tuple(rng.uniform(-4, 4, 2)) + (6.0,)),
            Light("POINT", 300.0, location=tuple(rng.uniform(-1, 1, 3))),
        ]  # among them
        plan = make_plan(scene, camera, ["shaded"], lights, tile_rows=6)
        lean, naive = (
            render(plan),
            render(make_plan(scene, camera, ["shaded"], lights, everything=True)),
        )
        assert np.allclose(lean.passes["shaded"], naive.passes["shaded"], rtol=0, atol=1e-12), trial


@pytest.mark.parametrize(
    "settings",
    [
        dict(kind="ORTHO", ortho_scale=7.0, shift_x=0.15),
        dict(shift_y=-0.2, pixel_aspect_x=1.0, pixel_aspect_y=1.6, sensor_fit="VERTICAL"),
        dict(lens=18.0, resolution_x=30, resolution_y=50),
    ],
)
def test_column_groups_lose_no_pixel_under_other_cameras(settings):
    scene, _ = scene_and_camera()
    camera = Camera(
        matrix_world=look_at((1.0, -7.0, 2.5)),
        **dict(dict(resolution_x=56, resolution_y=40), **settings),
    )
    plan = make_plan(scene, camera, ["index", "depth"], tile_rows=5)
    assert any(len(groups) > 1 for groups in plan.tile_groups)
    lean = render(plan)
    naive = render(make_plan(scene, camera, [], everything=True))
    assert np.array_equal(lean.passes["index"], naive.passes["index"])
    assert np.array_equal(lean.passes["depth"], naive.passes["depth"])
