"""Spawned render workers (core.render.workers): same images as one thread, honest failures."""

import os
import signal

import numpy as np
import pytest

import core
from core.formula.presets import preset
from core.render import Camera, Light, Render, make_plan, workers
from harness.geometry import look_at


def translation(x, y, z):
    matrix = np.eye(4)
    matrix[:3, 3] = (x, y, z)
    return matrix


def small_scene(extra=()):
    """A floor, a sphere, a torus and a cone (plus ``extra`` instances) seen by a camera."""
    instances = [
        core.Instance(core.Plane(size=None), translation(0, 0, -1.0), "floor"),
        core.Instance(core.Sphere(0.8), translation(-1.0, 0.0, 0.0), "sphere"),
        core.Instance(core.Torus(0.7, 0.2), translation(1.0, 0.5, 0.0), "torus"),
        core.Instance(core.Cone(0.5, 0.0, 1.0), translation(0.3, -1.2, -0.5), "cone"),
        *extra,
    ]
    camera = Camera(
        matrix_world=look_at((0.0, -6.0, 3.0), (0.0, 0.0, 0.0)),
        lens=35.0,
        resolution_x=48,
        resolution_y=36,
    )
    return core.Scene(instances), camera


LIGHTS = [Light("POINT", 800.0, location=(3.0, -3.0, 4.0), name="key")]
PASSES = ["shaded", "index", "depth", "normal", "uv"]


@pytest.fixture
def pool():
    """A pool of its own (not the shared one), stopped after the test."""
    own = workers.WorkerPool()
    yield own
    own.close()


def spawned(plan, pool, threads=2):
    """A spawned render on ``pool`` instead of the interpreter's shared pool."""
    job = Render(plan, threads=threads, processes="spawn")
    job._spawned = pool.ensure(threads)
    return job


def test_spawned_workers_give_the_images_of_one_thread(pool):
    scene, camera = small_scene()
    plan = make_plan(scene, camera, PASSES, LIGHTS, tile_rows=5)
    serial = Render(plan, threads=1).run()
    job = spawned(plan, pool)
    result = job.run()
    assert result.stats["workers"] == "worker processes"
    assert result.stats["camera_rays"] == serial.stats["camera_rays"] == 48 * 36
    assert result.stats["shadow_rays"] == serial.stats["shadow_rays"] > 0
    for name in plan.passes:
        assert np.array_equal(result.passes[name], serial.passes[name], equal_nan=True), name
    # A second render on the same live workers: its own plan, not the first one's.
    other_scene, other_camera = small_scene(
        [core.Instance(core.Sphere(0.3), translation(0.0, 0.0, 1.5), "top")]
    )
    other = make_plan(other_scene, other_camera, ["index"], tile_rows=7)
    assert np.array_equal(
        spawned(other, pool).run().passes["index"], Render(other, threads=1).run().passes["index"]
    )
    assert pool.size == 2


def test_the_shared_pool_is_what_processes_spawn_uses():
    scene, camera = small_scene()
    plan = make_plan(scene, camera, ["depth"], tile_rows=6)
    try:
        result = Render(plan, threads=2, processes="spawn").run()
        assert result.stats["workers"] == "worker processes"
        assert workers.shared_pool(2).size == 2
    finally:
        workers.shutdown()
    assert np.array_equal(result.passes["depth"], Render(plan, threads=1).run().passes["depth"])


def test_formula_surfaces_travel_to_the_workers_and_render_the_same():
    implicit = core.ImplicitFormula(
        "x^4 + y^4 + z^4 - a", bounds=((-1, -1, -1), (1, 1, 1)), parameters={"a": 0.2}
    )
    parametric = preset("ENNEPER").surface()
    scene, camera = small_scene(
        [
            core.Instance(implicit, translation(0, 0, 1.2), "implicit formula"),
            core.Instance(parametric, translation(0.0, 1.5, 0.0) @ np.diag([0.3] * 3 + [1]), "p"),
        ]
    )
    plan = make_plan(scene, camera, ["index", "depth", "normal"], tile_rows=6)
    job = Render(plan, threads=2, processes="spawn")
    result = job.run()
    assert result.stats["workers"] == "worker processes"
    serial = Render(plan, threads=1).run()
    names = [instance.name for instance in scene.instances]
    seen = set(np.unique(serial.passes["index"]).tolist())
    assert {names.index("implicit formula"), names.index("p")} <= seen
    for name in plan.passes:
        assert np.array_equal(result.passes[name], serial.passes[name], equal_nan=True), name


class Unpicklable(core.Sphere):
    """A sphere holding a lambda: its plan cannot be pickled for the workers."""

    def __init__(self, radius):
        super().__init__(radius)
        self.note = lambda: "not picklable"


def test_an_unpicklable_plan_runs_on_threads_and_says_why():
    scene, camera = small_scene([core.Instance(Unpicklable(0.3), translation(0, 0, 1.5), "odd")])
    plan = make_plan(scene, camera, ["index", "depth"], tile_rows=6)
    job = Render(plan, threads=2, processes="spawn")
    assert job.stats["workers"].startswith("threads: the plan cannot be sent to worker processes")
    result = job.run()
    serial = Render(plan, threads=1).run()
    for name in plan.passes:
        assert np.array_equal(result.passes[name], serial.passes[name]), name


class OnlyHere(core.Sphere):
    """A surface the workers cannot import (its module is this test file): unpickling fails."""


def test_a_failing_worker_raises_with_its_traceback_and_is_replaced(pool):
    scene, camera = small_scene([core.Instance(OnlyHere(0.3), translation(0, 0, 1.5), "here")])
    plan = make_plan(scene, camera, ["depth"], tile_rows=6)
    with pytest.raises(workers.WorkerError, match="ModuleNotFoundError|No module named"):
        spawned(plan, pool).run()
    # The pool goes on: a render it can send works on the same (or replaced) workers.
    scene, camera = small_scene()
    good = make_plan(scene, camera, ["depth"], tile_rows=6)
    assert np.array_equal(
        spawned(good, pool).run().passes["depth"], Render(good, threads=1).run().passes["depth"]
    )


def test_a_killed_worker_is_reported_with_its_exit_status(pool):
    scene, camera = small_scene()
    plan = make_plan(scene, camera, ["depth"], tile_rows=2)
    pool.ensure(2)
    for worker in pool._workers:
        os.kill(worker.process.pid, signal.SIGKILL)
        worker.process.wait()
    job = Render(plan, threads=2, processes="spawn")
    job._spawned = pool  # not ensure(): the dead workers stay in the pool for this render
    with pytest.raises(workers.WorkerError, match="exit status -9"):
        job.run()
    assert pool.size == 0
    # The next render starts new workers.
    assert np.array_equal(
        spawned(plan, pool).run().passes["depth"], Render(plan, threads=1).run().passes["depth"]
    )


def test_workers_stop_when_shut_down(pool):
    pool.ensure(2)
    processes = [worker.process for worker in pool._workers]
    pool.close()
    assert all(process.poll() is not None for process in processes)
    assert pool.size == 0


def test_processes_must_be_a_known_kind():
    scene, camera = small_scene()
    plan = make_plan(scene, camera, ["depth"])
    with pytest.raises(ValueError, match="processes must be"):
        Render(plan, threads=2, processes="threads")


def test_a_program_that_is_not_python_is_never_started(tmp_path):
    pool = workers.WorkerPool(executable=str(tmp_path / "blender"))
    with pytest.raises(workers.WorkerError, match="not a Python interpreter"):
        pool.ensure(1)


def test_a_worker_that_never_says_ready_is_killed(tmp_path, monkeypatch):
    # A "python" that swallows its input and never answers: the start times out.
    silent = tmp_path / "python-silent"
    silent.write_text("#!/bin/sh\nexec sleep 30\n")
    silent.chmod(0o755)
    monkeypatch.setattr(workers, "WORKER_START_TIMEOUT", 0.5)
    pool = workers.WorkerPool(executable=str(silent))
    with pytest.raises(workers.WorkerError, match="did not say it was ready within 0.5 s"):
        pool.ensure(1)
    assert pool.size == 0


def test_render_falls_back_to_threads_when_workers_cannot_start(monkeypatch):
    def refuse(count):
        raise workers.WorkerError("no interpreter here")

    monkeypatch.setattr(workers, "shared_pool", refuse)
    scene, camera = small_scene()
    plan = make_plan(scene, camera, ["depth"], tile_rows=6)
    result = Render(plan, threads=2, processes="spawn").run()
    assert result.stats["workers"] == (
        "threads: worker processes did not start (no interpreter here)"
    )
    assert np.array_equal(result.passes["depth"], Render(plan, threads=1).run().passes["depth"])


@pytest.mark.skipif(
    workers.SharedFrame.create([("depth", (1, 1), np.float64)]) is None,
    reason="no anonymous shared memory here (os.memfd_create and /proc are Linux's)",
)
def test_workers_write_into_the_shared_frame_or_else_send_their_rows(pool):
    scene, camera = small_scene()
    plan = make_plan(scene, camera, PASSES, LIGHTS, tile_rows=5)
    serial = Render(plan, threads=1).run()
    job = spawned(plan, pool)
    assert job._shared_frame is not None
    sent = []
    collected = job._collected
    job._collected = lambda traced: (sent.append(traced[4]), collected(traced))
    result = job.run()
    assert sent and all(images == {} for images in sent)  # nothing came through the pipe
    for name in plan.passes:
        assert np.array_equal(result.passes[name], serial.passes[name], equal_nan=True), name
    # A worker that cannot map the frame (here: a descriptor that does not exist) sends rows.
    job = spawned(plan, pool)
    pid, _, size, layout = job._shared_frame.spec
    job._shared_frame.spec = (pid, 2**30, size, layout)
    sent.clear()
    collected = job._collected
    job._collected = lambda traced: (sent.append(traced[4]), collected(traced))
    result = job.run()
    assert sent and all(set(images) == set(plan.passes) for images in sent)
    for name in plan.passes:
        assert np.array_equal(result.passes[name], serial.passes[name], equal_nan=True), name
