"""The planned, tiled, culled shaded render against a straightforward reference.

The reference shades every pixel of the frame in one batch, in the plainest NumPy: the whole
scene's nearest hits (``Scene.intersect``, every field), the normal turned toward the camera,
the shadow-ray origin moved off the surface by the hit's error bound, and for each light
Lambert's law written out (E = P/(4π)·cosθ/d² for a point light, E = S·cosθ for a sun) with a
shadow ray tested against the whole scene (``Scene.occluded``, no chunks, no culling).
"""

import numpy as np
import pytest

import core
from core.render import Camera, Light, Render, make_plan
from harness.geometry import look_at
from tests.core.render.test_render_plan import translation

#: Largest difference allowed between the render and the reference, in linear radiance (the
#: pixels here are below 2). The two compute the same formulas with sums grouped differently
#: (a few roundings of values below 10, about 1e-15); a pixel that took a different shadow or
#: side of the surface would differ by 1e-3 or more.
REFERENCE_TOLERANCE = 1e-12


def reference_shaded(scene, camera, lights, albedo, world, shadows=True):
    """(H, W, 3) Lambert radiance of every pixel, shaded in one batch (see the module)."""
    width, height = camera.size
    rays = camera.rays()
    hits = scene.intersect(rays)
    color = np.tile(np.asarray(world, float), (width * height, 1))
    hit = hits.hit
    direction = rays.directions[hit]
    normal = hits.normal[hit]
    normal[np.sum(normal * direction, axis=1) > 0.0] *= -1.0
    origin = hits.point[hit] + normal * hits.error[hit][:, None]
    radiance = np.tile(np.asarray(world, float), (origin.shape[0], 1))
    for light in lights:
        if light.kind == "SUN":
            toward = -np.asarray(light.direction, float) / np.linalg.norm(light.direction)
            to_light = np.tile(toward, (origin.shape[0], 1))
            cosine = normal @ toward
            irradiance = light.energy * cosine
            t_max = np.inf
        else:
            to_light = np.asarray(light.location, float) - origin
            distance = np.linalg.norm(to_light, axis=1)
            cosine = np.sum(normal * to_light, axis=1) / distance
            irradiance = light.energy / (4.0 * np.pi) * cosine / distance**2
            t_max = 1.0
        lit = cosine > 0.0
        reached = lit.copy()
        if shadows:
            shadow = core.Rays(origin[lit], to_light[lit], 0.0, t_max)
            reached[np.flatnonzero(lit)[scene.occluded(shadow)]] = False
        radiance[reached] += irradiance[reached, None] * np.asarray(light.color, float) / np.pi
    color[hit] = np.asarray(albedo, float)[hits.instance[hit]] * radiance
    return color.reshape(height, width, 3)


def _scene():
    rng = np.random.default_rng(21)
    wall = translation(1.3, 2.6, -0.2)
    wall[:3, :3] = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]  # local +Z to world +Y
    instances = [
        core.Instance(core.Plane(size=None), translation(0, 0, -1.0), "floor"),
        core.Instance(core.Torus(0.9, 0.3), translation(0, 0, -0.4), "torus"),
        core.Instance(core.Sphere(0.7), translation(-2.0, 0.6, -0.3), "sphere"),
        core.Instance(core.Cylinder(0.4, 1.5), translation(2.0, 0.8, -0.25), "tube"),
        core.Instance(core.Cone(0.6, 0.0, 1.2), translation(-0.8, 2.2, -0.4), "cone"),
        # A square whose normal (+Y) points away from the camera: its back is seen,
        # and shaded on that side.
        core.Instance(core.Plane(size=1.4), wall, "wall"),
        # Above the view: seen by no camera ray, it still casts a shadow.
        core.Instance(core.Sphere(0.8), translation(1.0, -1.0, 6.0), "above"),
    ]
    albedo = rng.uniform(0.2, 0.9, (len(instances), 3))
    return core.Scene(instances), albedo


@pytest.mark.parametrize("tile_rows", [1, 7, 32])
def test_shaded_render_equals_the_straightforward_reference(tile_rows):
    scene, albedo = _scene()
    camera = Camera(
        matrix_world=look_at((0.5, -8.0, 3.0), target=(0.0, 0.5, -0.5)),
        lens=30.0,
        resolution_x=96,
        resolution_y=64,
    )
    lights = [
        Light("POINT", 600.0, location=(3.0, -3.0, 4.0)),
        Light("POINT", 350.0, color=(1.0, 0.8, 0.6), location=(-4.0, -2.5, 5.0)),
        Light("SUN", 1.5, direction=(-0.3, 0.5, -1.0)),
    ]
    world = (0.05, 0.05, 0.06)
    plan = make_plan(scene, camera, ["shaded"], lights, world, albedo, tile_rows=tile_rows)
    assert plan.culled  # the sphere above the view is culled from the camera rays
    shaded = Render(plan, threads=1).run().passes["shaded"]
    expected = reference_shaded(scene, camera, lights, albedo, world)
    assert np.abs(shaded - expected).max() <= REFERENCE_TOLERANCE
    # Not vacuous: the wall is lit on the side the camera sees; shadows darken many lit
    # pixels, the culled sphere's among them.
    index = scene.intersect(camera.rays()).instance.reshape(64, 96)
    wall = index == 5
    assert wall.sum() > 50 and (shaded[wall].sum(axis=-1) > 2 * sum(world)).all()
    darker = (
        shaded.sum(axis=-1)
        < reference_shaded(scene, camera, lights, albedo, world, shadows=False).sum(axis=-1) - 1e-3
    )
    assert darker.sum() > 200
    without_above = reference_shaded(
        core.Scene(scene.instances[:-1]), camera, lights, albedo[:-1], world
    )
    assert (np.abs(shaded - without_above).max(axis=-1) > 1e-3).sum() > 20


def test_planes_shadow_each_other_but_not_their_own_pixels():
    # A tilted square panel between a point light and the floor: the panel's own pixels are
    # lit (a plane is not tested against its own shadow rays), the floor under it is not.
    panel = translation(0.3, 0.5, 0.8)
    tilt = np.radians(25.0)
    panel[:3, :3] = [[1, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]]
    scene = core.Scene(
        [
            core.Instance(core.Plane(size=1.6), panel, "panel"),
            core.Instance(core.Plane(size=None), translation(0, 0, -1.0), "floor"),
        ]
    )
    albedo = [(0.6, 0.7, 0.9), (0.8, 0.8, 0.8)]
    camera = Camera(
        matrix_world=look_at((2.0, -6.0, 4.0), target=(0.0, 0.5, -0.5)),
        resolution_x=80,
        resolution_y=60,
    )
    lights = [Light("POINT", 400.0, location=(0.5, 1.0, 4.0))]
    world = (0.02, 0.02, 0.02)
    plan = make_plan(scene, camera, ["shaded"], lights, world, albedo, tile_rows=8)
    shaded = Render(plan, threads=1).run().passes["shaded"]
    assert (
        np.abs(shaded - reference_shaded(scene, camera, lights, albedo, world)).max()
        <= REFERENCE_TOLERANCE
    )
    index = scene.intersect(camera.rays()).instance.reshape(60, 80)
    brightness = shaded.sum(axis=-1)
    unlit = brightness <= np.sum(world) * 0.8 + 1e-12  # the world's light alone
    assert (index == 0).sum() > 100 and not unlit[index == 0].any()
    # The panel's shadow: floor pixels unlit here and lit without the panel.
    alone = reference_shaded(core.Scene(scene.instances[1:]), camera, lights, albedo[1:], world)
    lit_alone = alone.sum(axis=-1) > np.sum(world) * 0.8 + 1e-3
    assert (unlit & lit_alone & (index == 1)).sum() > 100
