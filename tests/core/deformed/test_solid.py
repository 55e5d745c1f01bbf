"""A deformed closed solid as a CSG operand: its inside test and its crossings."""

import numpy as np

from core import Box, DeformedSurface, Difference, Rays, SimpleDeform, Sphere


def _twisted_block():
    twist = SimpleDeform("TWIST", "Z", 1.2, extent=(-1.0, 1.0))
    return DeformedSurface(Box((0.5, 0.5, 1.0)), [twist])


def _untwisted(block, points):
    """Points turned back by the twist angle at their height (the angle read from D itself)."""
    z = np.clip(points[:, 2], -1.0, 1.0)
    probe = block.deform(np.stack([np.ones_like(z), np.zeros_like(z), z], axis=1))
    theta = -np.arctan2(probe[:, 1], probe[:, 0])
    c, s = np.cos(theta), np.sin(theta)
    return np.stack(
        [c * points[:, 0] - s * points[:, 1], s * points[:, 0] + c * points[:, 1], points[:, 2]],
        axis=1,
    )


def test_inside_is_the_preimage_inside(rng):
    block = _twisted_block()
    assert block.closed
    points = rng.uniform(-1.2, 1.2, size=(5000, 3))
    back = _untwisted(block, points)
    expected = np.all(np.abs(back) <= [0.5, 0.5, 1.0], axis=1)
    assert np.array_equal(block.contains(points), expected)
    assert 0.05 < expected.mean() < 0.5


def test_sphere_minus_a_twisted_block(rng):
    block = _twisted_block()
    solid = Difference(Sphere(1.0), block)
    direction = rng.normal(size=(200, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    rays = Rays(rng.uniform(-0.6, 0.6, size=(200, 3)) - 4.0 * direction, direction)
    hits = solid.intersect(rays)
    rows = np.flatnonzero(hits.hit)
    assert rows.size > 100
    point = hits.point[rows]
    # Every hit is on the sphere or on the twisted block's boundary (its preimage on a face).
    on_sphere = np.abs(np.linalg.norm(point, axis=1) - 1.0) <= 1e-9
    back = np.abs(_untwisted(block, point))
    on_block = np.any(np.abs(back - [0.5, 0.5, 1.0]) <= 1e-7, axis=1) & np.all(
        back <= np.array([0.5, 0.5, 1.0]) + 1e-7, axis=1
    )
    assert np.all(on_sphere | on_block) and on_block.any() and on_sphere.any()
    # Outward normals: a step along +n leaves the solid, along −n enters it.
    step = 1e-6
    outside = ~solid.contains(point + step * hits.normal[rows])
    inside = solid.contains(point - step * hits.normal[rows])
    assert (outside & inside).mean() > 0.97
    # Down the axis the block removes the whole core of the ball.
    axis = Rays(np.array([[0.0, 0.0, 5.0]]), np.array([[0.0, 0.0, -1.0]]))
    assert not solid.intersect(axis).hit[0]
