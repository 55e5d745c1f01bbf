"""Instances under transforms and scenes of several instances."""

import numpy as np
import pytest

from core import Cylinder, Instance, Rays, Scene, Sphere, Torus
from harness.reference import exact_nearest
from tests.core.support import rays_toward


def _transform(rng, scale, mirror=False):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    matrix = np.eye(4)
    matrix[:3, :3] = q @ np.diag(scale)
    if mirror:
        matrix[:3, 0] *= -1
    matrix[:3, 3] = rng.normal(size=3) * 10
    return matrix


@pytest.mark.parametrize(
    "scale, mirror",
    [
        ((1, 1, 1), False),
        ((3, 1, 0.5), False),
        ((2, 0.5, 1), True),
        ((1e-3, 2e-3, 1e-3), False),
        ((1e3, 1e3, 5e2), False),
    ],
)
def test_instance_hits_equal_local_hits_of_mapped_rays(rng, scale, mirror):
    torus = Torus(1.0, 0.3)
    matrix = _transform(rng, scale, mirror)
    instance = Instance(torus, matrix, "t")
    local_o, local_d = rays_toward(rng, 120, [-1.3, -1.3, -0.3], [1.3, 1.3, 0.3], 5.0)
    world_o = local_o @ matrix[:3, :3].T + matrix[:3, 3]
    world_d = local_d @ matrix[:3, :3].T
    hits = instance.intersect(Rays(world_o, world_d))
    t_ref, _, _ = exact_nearest(torus, local_o, local_d)
    both = hits.hit & np.isfinite(t_ref)
    assert both.sum() > 30 and np.mean(hits.hit == np.isfinite(t_ref)) > 0.97
    assert np.allclose(hits.t[both], t_ref[both], rtol=1e-10, atol=0)
    # World normals are the covector map of the local normals: orthogonal to mapped tangents,
    # outward (the ray enters against the normal), unit.
    local_normal = torus.intersect(Rays(local_o, local_d)).normal[both]
    tangent = np.cross(local_normal, rng.normal(size=local_normal.shape))
    world_tangent = tangent @ matrix[:3, :3].T
    cosine = np.einsum("ij,ij->i", hits.normal[both], world_tangent)
    assert np.abs(cosine).max() < 1e-9 * np.linalg.norm(world_tangent, axis=1).max()
    assert np.all(np.einsum("ij,ij->i", hits.normal[both], world_d[both]) < 0)
    assert np.allclose(np.linalg.norm(hits.normal[both], axis=1), 1.0)


def test_instance_error_bound_holds_far_from_the_origin(rng):
    sphere = Sphere(0.5)
    matrix = np.diag([2.0, 1.0, 0.5, 1.0])
    matrix[:3, 3] = [1e4, -2e4, 3e3]
    instance = Instance(sphere, matrix)
    local_o, local_d = rays_toward(rng, 100, -0.45, 0.45, 3.0)
    world_o = local_o @ matrix[:3, :3].T + matrix[:3, 3]
    world_d = local_d @ matrix[:3, :3].T
    hits = instance.intersect(Rays(world_o, world_d))
    t_ref, p_ref, _ = exact_nearest(sphere, local_o, local_d)
    exact_world = p_ref @ matrix[:3, :3].T + matrix[:3, 3]
    assert np.array_equal(hits.hit, np.isfinite(t_ref)) and hits.hit.sum() > 50
    distance = np.linalg.norm(hits.point - exact_world, axis=1)[hits.hit]
    assert np.all(distance <= hits.error[hits.hit])


def test_scene_returns_nearest_instance_and_its_index():
    near_matrix = np.eye(4)
    near_matrix[:3, 3] = [0.0, 0.0, 5.0]
    far_matrix = np.eye(4)
    far_matrix[:3, 3] = [0.0, 0.0, 10.0]
    scene = Scene(
        [
            Instance(Sphere(1.0), far_matrix, "far"),
            Instance(Cylinder(1.0, 1.0), near_matrix, "near"),
        ]
    )
    rays = Rays([[0, 0, 0], [0, 0, 0], [5, 5, 0]], [[0, 0, 1], [0, 0.01, 1], [0, 0, 1]])
    hits = scene.intersect(rays)
    assert hits.instance.tolist() == [1, 1, -1]
    assert hits.t[0] == 4.5 and hits.part[0] == 1
    assert scene.occluded(rays).tolist() == [True, True, False]


def test_scene_refuses_non_instances():
    with pytest.raises(ValueError, match=r"instances\[0\] must be an Instance"):
        Scene([Sphere(1.0)])


def test_transformed_shortcut_and_bounds():
    matrix = np.diag([2.0, 3.0, 4.0, 1.0])
    placed = Sphere(1.0).transformed(matrix)
    lo, hi = placed.bounds()
    assert np.allclose(lo, [-2, -3, -4]) and np.allclose(hi, [2, 3, 4])
    with pytest.raises(ValueError, match="singular"):
        Sphere(1.0).transformed(np.diag([1.0, 0.0, 1.0, 1.0]))


# -- the hierarchy: a scene answers exactly what testing every instance would ----------------

from core import HIT_FIELDS, ParametricTorus, Plane, TraversalStats  # noqa: E402


def _brute_force(instances, rays):
    """Nearest hit over every instance, each tested on every ray (the old linear scene)."""
    best_t = np.full(len(rays), np.inf)
    best_index = np.full(len(rays), -1)
    for index, instance in enumerate(instances):
        t = instance.intersect(rays).t
        closer = t < best_t
        best_t[closer], best_index[closer] = t[closer], index
    return best_t, best_index


def _mixed_scene(rng, count):
    shared_sphere, shared_torus = Sphere(0.7), Torus(1.0, 0.25)
    surfaces = [shared_sphere, shared_torus, Cylinder(0.5, 1.5), ParametricTorus(0.8, 0.3)]
    instances = []
    for k in range(count):
        surface = surfaces[k % len(surfaces)] if k % 9 else Sphere(rng.uniform(0.2, 1.0))
        matrix = _transform(rng, rng.uniform(0.3, 2.0, size=3), mirror=bool(k % 2))
        matrix[:3, 3] = rng.uniform(-12, 12, size=3)
        instance = Instance(surface, matrix, f"i{k}")
        if k % 11 == 5:  # a nested placement of an instance
            instance = Instance(instance, _transform(rng, (1.0, 1.0, 1.0)), f"n{k}")
        instances.append(instance)
    return instances


@pytest.mark.parametrize("count", [1, 3, 40])
def test_scene_equals_testing_every_instance(rng, count):
    instances = _mixed_scene(rng, count)
    scene = Scene(instances)
    # Rays aimed at points of the instances' boxes, from 30 away; a quarter end at their target.
    boxes = np.array([instance.bounds() for instance in instances])  # (n, 2, 3)
    pick = rng.integers(0, count, size=1500)
    targets = rng.uniform(boxes[pick, 0], boxes[pick, 1])
    directions = rng.normal(size=(1500, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    origins = targets - 30.0 * directions
    rays = Rays(origins, directions, t_max=np.where(np.arange(1500) % 4 == 0, 30.0, np.inf))
    t_ref, index_ref = _brute_force(instances, rays)
    hits, stats = scene.intersect_with_stats(rays)
    assert isinstance(stats, TraversalStats) and stats.rays == 1500
    assert np.array_equal(hits.hit, np.isfinite(t_ref)) and hits.hit.sum() > 200
    both = hits.hit
    assert np.allclose(hits.t[both], t_ref[both], rtol=1e-12, atol=0)
    # The index agrees except at exact ties of two instances (none expected here).
    assert np.array_equal(hits.instance, index_ref)
    # Geometry of the winner equals the winner's own full hit.
    for index in np.unique(hits.instance[both])[:10]:
        rows = np.flatnonzero(hits.instance == index)
        own = instances[index].intersect(rays.subset(rows))
        assert np.allclose(hits.point[rows], own.point, rtol=1e-12, atol=1e-12)
        assert np.allclose(hits.normal[rows], own.normal, atol=1e-9)
        assert np.all(hits.error[rows] > 0) and np.all(np.isfinite(hits.error[rows]))
    # The cheap queries agree with it.
    assert np.array_equal(scene.nearest_t(rays), hits.t)
    assert np.array_equal(scene.occluded(rays), hits.hit)
    # Front to back: far fewer instance tests than rays × instances for a scene of many.
    if count == 40:
        assert stats.instance_tests < 0.25 * 1500 * count
        assert stats.instance_tests_per_instance.sum() == stats.instance_tests


def test_scene_with_an_unbounded_plane_and_a_thousand_shared_spheres(rng):
    sphere = Sphere(0.4)
    instances = [Instance(Plane(None), np.eye(4), "floor")]
    for k in range(1000):
        matrix = np.eye(4)
        matrix[:3, 3] = [k % 10, (k // 10) % 10, 1.0 + k // 100]
        instances.append(Instance(sphere, matrix, f"s{k}"))
    scene = Scene(instances)
    origins, directions = rays_toward(rng, 2000, [0, 0, 0], [10, 10, 11], 25.0)
    rays = Rays(origins, directions)
    t_ref, index_ref = _brute_force(instances, rays)
    hits = scene.intersect(rays)
    assert hits.hit.sum() > 20 and np.array_equal(hits.instance, index_ref)
    assert np.allclose(hits.t[hits.hit], t_ref[hits.hit], rtol=1e-12, atol=0)
    assert np.array_equal(scene.occluded(rays), np.isfinite(t_ref))


def test_fields_compute_only_what_is_asked(rng):
    scene = Scene(_mixed_scene(rng, 8))
    origins, directions = rays_toward(rng, 500, [-12, -12, -12], [12, 12, 12], 30.0)
    rays = Rays(origins, directions)
    full = scene.intersect(rays)
    t_only = scene.intersect(rays, fields=())
    normal_only = scene.intersect(rays, fields=("normal",))
    assert np.array_equal(t_only.t, full.t) and np.array_equal(t_only.instance, full.instance)
    assert np.isnan(t_only.point).all() and np.isinf(t_only.error).all()
    assert np.array_equal(normal_only.normal[full.hit], full.normal[full.hit])
    assert np.isnan(normal_only.uv).all() and np.isnan(normal_only.point).all()
    with pytest.raises(ValueError, match="fields has unknown names"):
        scene.intersect(rays, fields=("colour",))
    assert HIT_FIELDS == {"point", "normal", "uv", "error"}


def test_adding_an_instance_rebuilds_the_hierarchy():
    scene = Scene([Instance(Sphere(1.0), np.eye(4))])
    rays = Rays([[10.0, 0.0, -5.0]], [[0.0, 0.0, 1.0]])
    assert not scene.intersect(rays).hit[0]
    matrix = np.eye(4)
    matrix[:3, 3] = [10.0, 0.0, 0.0]
    scene.add(Instance(Sphere(1.0), matrix))
    hits = scene.intersect(rays)
    assert hits.hit[0] and hits.instance[0] == 1 and hits.t[0] == 4.0


def test_empty_scene_and_empty_batches():
    empty = Scene()
    rays = Rays(np.zeros((4, 3)), np.ones((4, 3)))
    assert not empty.intersect(rays).hit.any() and not empty.occluded(rays).any()
    scene = Scene([Instance(Sphere(1.0))])
    none = Rays(np.zeros((0, 3)), np.zeros((0, 3)))
    assert len(scene.intersect(none)) == 0 and scene.occluded(none).shape == (0,)


def test_instance_refuses_what_is_not_a_surface():
    with pytest.raises(ValueError, match="surface must be a core surface"):
        Instance("sphere")


def test_merge_closer_keeps_the_nearest_of_repeated_rows():
    from core import Hits

    best = Hits.misses(3)
    best.t[:] = [5.0, np.inf, 1.0]
    other = Hits.misses(4)
    other.t[:] = [4.0, 3.0, 7.0, 2.0]
    other.instance[:] = [10, 11, 12, 13]
    taken = best.merge_closer(np.array([0, 0, 1, 2]), other)
    assert sorted(taken.tolist()) == [0, 1]
    assert best.t.tolist() == [3.0, 7.0, 1.0] and best.instance.tolist() == [11, 12, -1]


def test_equal_implicit_surfaces_batch_together_and_unequal_ones_do_not(rng):
    instances = [Instance(Sphere(1.0), _transform(rng, (1, 1, 1))) for _ in range(20)]
    instances += [
        Instance(Sphere(2.0), _transform(rng, (1, 1, 1))),
        Instance(Sphere(1.0, formula="textbook"), _transform(rng, (1, 1, 1))),
        Instance(ParametricTorus(1.0, 0.3)),
        Instance(ParametricTorus(1.0, 0.3)),
    ]
    scene = Scene(instances)
    # Twenty separately made Sphere(1.0) form one group; radius, formula and every parametric
    # surface (which keeps caches) stay apart.
    assert len(scene._index.surfaces) == 5
    origins, directions = rays_toward(rng, 800, [-20, -20, -20], [20, 20, 20], 40.0)
    rays = Rays(origins, directions)
    t_ref, index_ref = _brute_force(instances, rays)
    hits = scene.intersect(rays)
    assert hits.hit.sum() > 20 and np.array_equal(hits.instance, index_ref)
    assert np.allclose(hits.t[hits.hit], t_ref[hits.hit], rtol=1e-12, atol=0)
