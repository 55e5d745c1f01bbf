"""core.render.Camera: Blender's view plane, pixel centres, depth as t, clipping, bad input."""

import numpy as np
import pytest

from core.render import Camera
from harness.geometry import look_at


def test_default_perspective_frame_is_sensor_over_lens_horizontally():
    camera = Camera(resolution_x=1920, resolution_y=1080)
    x_min, x_max, y_min, y_max = camera.view_plane()
    assert x_max == pytest.approx(0.5 * 36 / 50) and x_min == pytest.approx(-0.36)
    assert y_max == pytest.approx(0.36 * 1080 / 1920)


def test_auto_fit_spans_the_larger_dimension_with_the_sensor_width():
    portrait = Camera(resolution_x=1080, resolution_y=1920)
    assert portrait.fit() == "VERTICAL"
    assert portrait.view_plane()[3] == pytest.approx(0.36)  # sensor_width, not height
    vertical = Camera(sensor_fit="VERTICAL", resolution_x=1920, resolution_y=1080)
    assert vertical.view_plane()[3] == pytest.approx(0.5 * 24 / 50)
    horizontal = Camera(sensor_fit="HORIZONTAL", resolution_x=1080, resolution_y=1920)
    assert horizontal.view_plane()[1] == pytest.approx(0.36)


def test_shift_moves_the_plane_by_a_fraction_of_the_fitted_span():
    camera = Camera(shift_x=0.25, shift_y=-0.1, resolution_x=200, resolution_y=100)
    x_min, x_max, y_min, y_max = camera.view_plane()
    assert (x_min + x_max) / 2 == pytest.approx(0.25 * 0.72)
    assert (y_min + y_max) / 2 == pytest.approx(-0.1 * 0.72)


def test_percentage_and_pixel_aspect():
    camera = Camera(resolution_x=1001, resolution_y=500, resolution_percentage=33)
    assert camera.size == (330, 165)  # integer rule: 1001·33 // 100
    squeezed = Camera(resolution_x=100, resolution_y=100, pixel_aspect_x=1.0, pixel_aspect_y=2.0)
    assert squeezed.fit() == "VERTICAL"  # 1·100 < 2·100
    x_min, x_max, y_min, y_max = squeezed.view_plane()
    assert (x_max - x_min) * 2 == pytest.approx(y_max - y_min)


def test_orthographic_spans_ortho_scale():
    camera = Camera(kind="ORTHO", ortho_scale=4.0, resolution_x=400, resolution_y=200)
    assert camera.view_plane() == pytest.approx((-2.0, 2.0, -1.0, 1.0))
    rays = camera.rays()
    assert np.allclose(rays.directions, [0.0, 0.0, -1.0])
    assert rays.origins[:, 0].min() == pytest.approx(-2.0 + 0.005)  # pixel centre


def test_pixel_centres_row_zero_is_the_top():
    camera = Camera(resolution_x=4, resolution_y=2)
    x, y = camera.pixel_coordinates()
    x_min, x_max, y_min, y_max = camera.view_plane()
    assert x[0] == pytest.approx(x_min + (x_max - x_min) / 8) and y[0] > 0 > y[-1]
    assert x.shape == (8,)


def test_t_is_camera_depth_and_clipping_is_in_depth():
    matrix = look_at((3.0, -4.0, 2.0))
    camera = Camera(
        matrix_world=matrix, resolution_x=16, resolution_y=9, clip_start=0.5, clip_end=40.0
    )
    rays = camera.rays()
    t = 7.0
    points = rays.at(np.full(len(rays), t))
    camera_from_world = np.linalg.inv(np.array(matrix))
    local = points @ camera_from_world[:3, :3].T + camera_from_world[:3, 3]
    assert np.allclose(-local[:, 2], t)
    assert (rays.t_min == 0.5).all() and (rays.t_max == 40.0).all()


def test_camera_scale_is_ignored_as_in_cycles():
    matrix = np.array(look_at((0.0, -5.0, 0.0)))
    scaled = matrix.copy()
    scaled[:3, :3] *= 3.0
    a = Camera(matrix_world=tuple(map(tuple, matrix)), resolution_x=8, resolution_y=8).rays()
    b = Camera(matrix_world=tuple(map(tuple, scaled)), resolution_x=8, resolution_y=8).rays()
    assert np.allclose(a.directions, b.directions) and np.allclose(a.origins, b.origins)


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(kind="PANO"), "kind"),
        (dict(sensor_fit="FILL"), "sensor_fit"),
        (dict(lens=0.0), "lens"),
        (dict(clip_start=2.0, clip_end=1.0), "clip_start"),
        (dict(resolution_percentage=0), "resolution_percentage"),
        (dict(ortho_scale=float("nan")), "ortho_scale"),
    ],
)
def test_bad_parameters_are_named(kwargs, word):
    with pytest.raises(ValueError, match=word):
        Camera(**kwargs)


# -- CroppedCamera (a border's pixels) ------------------------------------------------------------
def test_cropped_camera_rays_are_the_full_cameras_rays():
    from core.render import CroppedCamera

    camera = Camera(resolution_x=20, resolution_y=10, shift_x=0.1)
    cropped = CroppedCamera(camera, (3, 11), (2, 7))
    assert cropped.size == (8, 5)
    full = camera.rays()
    pick = (np.arange(2, 7)[:, None] * 20 + np.arange(3, 11)).ravel()
    rays = cropped.rays()
    assert np.array_equal(rays.origins, full.origins[pick])
    assert np.array_equal(rays.directions, full.directions[pick])
    part = cropped.rays(np.array([1, 3]))
    assert np.array_equal(part.directions, full.directions[pick.reshape(5, 8)[[1, 3]].ravel()])
    columns = cropped.rays(np.array([0]), np.array([2, 5]))
    assert np.array_equal(columns.directions, full.directions[[2 * 20 + 5, 2 * 20 + 8]])
    x_min, x_max, y_min, y_max = camera.view_plane()
    sub = cropped.view_plane()
    assert np.allclose(
        sub,
        (
            x_min + 3 * (x_max - x_min) / 20,
            x_min + 11 * (x_max - x_min) / 20,
            y_max - 7 * (y_max - y_min) / 10,
            y_max - 2 * (y_max - y_min) / 10,
        ),
    )
    assert np.array_equal(cropped.world_from_camera(), camera.world_from_camera())
    assert (cropped.clip_start, cropped.clip_end, cropped.is_perspective) == (
        camera.clip_start,
        camera.clip_end,
        True,
    )


@pytest.mark.parametrize(
    "columns, rows", [((3, 21), (0, 1)), ((5, 5), (0, 1)), ((0, 1), (-1, 4)), ((0, 1), (4, 11))]
)
def test_a_crop_outside_the_frame_or_empty_is_refused(columns, rows):
    from core.render import CroppedCamera

    with pytest.raises(ValueError, match="columns .* and rows .* must lie in the 20×10 frame"):
        CroppedCamera(Camera(resolution_x=20, resolution_y=10), columns, rows)


def test_a_cropped_plan_traces_the_region_of_the_full_render():
    from core import Instance, Scene, Sphere
    from core.render import CroppedCamera, make_plan, render

    camera = Camera(resolution_x=24, resolution_y=16, matrix_world=look_at((0.0, -5.0, 1.0)))
    scene = Scene([Instance(Sphere(radius=1.2), None, "sphere")])
    full = render(make_plan(scene, camera, ["depth", "index"])).passes
    cropped = render(
        make_plan(scene, CroppedCamera(camera, (5, 17), (3, 12)), ["depth", "index"])
    ).passes
    assert np.array_equal(cropped["index"], full["index"][3:12, 5:17])
    assert np.array_equal(cropped["depth"], full["depth"][3:12, 5:17])
    assert np.isfinite(cropped["depth"]).sum() > 20
