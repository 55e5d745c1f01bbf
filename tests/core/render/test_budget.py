"""core.render.budget: the memory estimate is an upper bound of what a render takes, and refuses."""

import builtins
import tracemalloc

import numpy as np
import pytest

import core
from core import tolerances
from core.render import Camera, Light, Render, budget, make_plan
from core.render.images import visualize, write_png
from harness.geometry import look_at

ALL = ("depth", "normal", "index", "uv", "shaded")


def _placed(x, y, z):
    matrix = np.eye(4)
    matrix[:3, 3] = x, y, z
    return matrix


SUN = Light("SUN", 2.0, direction=(-0.3, 0.4, -1.0), name="sun")
POINT = Light("POINT", 800.0, location=(3.0, -3.0, 5.0), name="point")


def _instances(kind):
    """A floor under every pixel and, by ``kind``, the surfaces the camera sees."""
    floor = [core.Instance(core.Plane(size=None), _placed(0, 0, -0.6), "floor")]
    if kind == "implicit":
        return floor + [
            core.Instance(core.Torus(1.0, 0.3), _placed(0, 0, 0), "torus"),
            core.Instance(core.Sphere(0.6), _placed(2.2, 0.5, 0), "sphere"),
            core.Instance(core.Cylinder(0.4, 1.2), _placed(-1.8, 0.5, 0), "tube"),
        ]
    if kind == "many":  # more than TILE_CULLING_MAX_INSTANCES: one hierarchy for every tile
        return floor + [
            core.Instance(
                core.Sphere(0.15), _placed(-3 + 0.4 * (i % 15), -1 + 0.4 * (i // 15), 0), f"s{i}"
            )
            for i in range(120)
        ]
    if kind == "parametric":
        return floor + [core.Instance(core.Mobius(), _placed(0.5, 0, 0.3), "mobius")]
    if kind == "deformed":
        twisted = core.DeformedSurface(
            core.Torus(0.8, 0.3),
            [core.SimpleDeform("TWIST", "X", 0.8, (-1.1, 1.1))],
            _placed(0.4, -1.2, 0),
        )
        return floor + [core.Instance(twisted, np.eye(4), "twisted")]
    raise ValueError(kind)


def _plan(width, height, passes, kind="implicit", lights=(SUN, POINT)):
    camera = Camera(matrix_world=look_at((0.0, -7.0, 3.0)), resolution_x=width, resolution_y=height)
    return make_plan(core.Scene(_instances(kind)), camera, passes, lights)


def _peak(function):
    """tracemalloc peak above the start, in bytes, of ``function()``."""
    tracemalloc.start()
    try:
        start = tracemalloc.get_traced_memory()[0]
        function()
        return tracemalloc.get_traced_memory()[1] - start
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize(
    "width, height, passes, threads, kind, lights",
    [
        (96, 72, ("shaded",), 1, "implicit", 2),
        (320, 240, ALL, 1, "implicit", 2),
        (640, 200, ("shaded",), 1, "implicit", 2),
        (640, 200, ALL, 2, "implicit", 2),
        (200, 640, ("depth",), 2, "implicit", 2),
        (256, 64, ("shaded",), 1, "many", 2),
        (256, 64, ("shaded",), 1, "parametric", 2),
        (512, 64, ALL, 2, "parametric", 1),
        (256, 64, ("shaded",), 1, "deformed", 2),
        (512, 96, ("depth", "normal"), 2, "deformed", 0),
    ],
)
def test_trace_estimate_bounds_the_measured_peak(width, height, passes, threads, kind, lights):
    plan = _plan(width, height, passes, kind, (SUN, POINT)[:lights])
    measured = _peak(lambda: Render(plan, threads).run())
    estimate = budget.plan_estimate(plan, threads)
    print(
        f"{width}×{height} {kind} {passes} threads={threads}: measured {measured:,} B, "
        f"estimate {estimate.trace:,} B ({estimate.trace / measured:.2f}×)"
    )
    assert measured <= estimate.trace
    # An honest bound, not a useless one: within a few times the measured peak (measured up
    # to 5.0×: the implicit figures are set by the 120-sphere scene, few-instance scenes need
    # less).
    assert estimate.trace <= 8 * measured


@pytest.mark.parametrize("name", ALL)
def test_write_estimate_bounds_the_conversion_to_png(name, tmp_path):
    """The PNG of one pass (core's part of writing) stays within the Output Folder's bound."""
    plan = _plan(256, 192, [name], lights=())
    image = Render(plan, 1).run().passes[name]
    measured = _peak(lambda: write_png(str(tmp_path / "pass.png"), visualize(name, image)))
    assert measured <= tolerances.RENDER_PNG_WRITE_BYTES_PER_PIXEL * image.shape[0] * image.shape[1]


def test_estimate_parts_follow_the_frame_passes_threads_and_surfaces():
    implicit_camera, implicit_shadow = tolerances.RENDER_RAY_BYTES["implicit"]
    one = budget.estimate(1920, 1080, ["depth"], 1)
    assert one.frame == 1920 * 1080 * 8
    assert one.tiles == 32 * 1920 * implicit_camera
    assert one.images == 1920 * 1080 * (16 + tolerances.RENDER_WRITE_BYTES_PER_PIXEL)
    assert budget.estimate(1920, 1080, ["depth"], 1, png=True).images == 1920 * 1080 * (
        16 + tolerances.RENDER_PNG_WRITE_BYTES_PER_PIXEL
    )
    assert one.total == one.frame + max(one.tiles, one.images)
    every = budget.estimate(1920, 1080, ALL, 1)
    assert every.frame == 1920 * 1080 * (8 + 24 + 8 + 16 + 24)
    # Four workers trace four tiles; four more wait with their tile images.
    assert budget.estimate(1920, 1080, ["depth"], 4).tiles == 4 * one.tiles + 4 * 32 * 1920 * 8
    # A frame of fewer rows than the workers' tiles has only its own rows in flight.
    assert budget.estimate(1920, 40, ["depth"], 16).tiles == 40 * 1920 * implicit_camera
    # Shadow rays count with the shaded pass only; the costliest surface kind decides.
    assert budget.estimate(100, 32, ["shaded"], 1, shadowed_lights=2).tiles == 3200 * (
        implicit_camera + 2 * implicit_shadow
    )
    assert budget.estimate(100, 32, ["depth"], 1, shadowed_lights=2).tiles == 3200 * (
        implicit_camera
    )
    mobius = core.Mobius()
    # The costliest kind's figures, each the larger of the implicit floor's and the kind's own.
    camera, shadow = (
        max(p, i)
        for p, i in zip(
            tolerances.RENDER_RAY_BYTES["parametric"],
            tolerances.RENDER_RAY_BYTES["implicit"],
            strict=True,
        )
    )
    assert budget.estimate(
        100, 32, ["shaded"], 1, surfaces=[core.Sphere(), mobius, mobius], shadowed_lights=1
    ).tiles == (3200 * (camera + shadow) + tolerances.RENDER_PARAMETRIC_SURFACE_BYTES)
    twisted = core.DeformedSurface(mobius, [core.SimpleDeform("TWIST", "Z", 0.5, (-1, 1))])
    deformed = tolerances.RENDER_RAY_BYTES["deformed"]
    assert budget.ray_bytes([twisted]) == (
        tolerances.RENDER_RAY_BYTES["parametric"][0] + deformed[0]
    )
    assert budget.estimate(1920, 1080, [], 4).total == 0
    with pytest.raises(ValueError, match="passes"):
        budget.estimate(10, 10, ["beauty"])


def test_frame_size_is_blenders_integer_rule():
    assert budget.frame_size(1920, 1080, 50) == (960, 540)
    assert budget.frame_size(65536, 65536, 32767) == (21474181, 21474181)
    assert budget.frame_size(333, 333, 33) == (109, 109)


def test_check_refuses_naming_the_resolution_the_estimate_and_the_limit():
    with pytest.raises(budget.RenderTooLarge) as raised:
        budget.check(16384, 16384, ["shaded"], 2, available=24 << 30, label="Res 16384×16384")
    message = str(raised.value)
    assert isinstance(raised.value, ValueError)
    assert "Res 16384×16384" in message and "needs an estimated" in message
    assert "GiB" in message and "limit of 19.2 GiB (80% of 24.0 GiB available, given)" in message
    accepted = budget.check(1920, 1080, ["shaded"], 2, available=24 << 30)
    assert accepted.total < 1 << 30


def test_check_refuses_frames_larger_than_a_blender_image_whatever_the_memory():
    side = 23171  # 23171² · 4 values > 2³¹ − 1
    assert side * side * 4 > tolerances.BLENDER_IMAGE_MAX_VALUES >= 23170 * 23170 * 4
    with pytest.raises(budget.RenderTooLarge, match="a Blender Image holds at most"):
        budget.check(side, side, ["depth"], 1, available=1 << 60)
    assert budget.check(1, 23170 * 23170, ["depth"], 1, available=1 << 60).width == 1


def test_check_of_an_absurd_frame_allocates_nothing():
    peak = _peak(
        lambda: pytest.raises(budget.RenderTooLarge, budget.check, 21474181, 21474181, ALL, 64)
    )
    assert peak < 1 << 20


def test_available_memory_reads_the_system_or_falls_back(monkeypatch):
    amount, source = budget.available_memory()
    assert amount > 0 and isinstance(amount, int) and source

    real_open = builtins.open

    def no_meminfo(path, *args, **kwargs):
        if path == "/proc/meminfo":
            raise FileNotFoundError(path)
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", no_meminfo)
    monkeypatch.setattr(budget.os, "sysconf", lambda name: 4096 if name == "SC_PAGE_SIZE" else 1000)
    assert budget.available_memory() == (4096 * 1000, "available physical pages (os.sysconf)")

    def no_sysconf(name):
        raise ValueError(name)

    monkeypatch.setattr(budget.os, "sysconf", no_sysconf)
    assert budget.available_memory()[0] == tolerances.RENDER_MEMORY_FALLBACK
    assert "fallback" in budget.memory_limit()[1]


def test_check_plan_counts_the_plans_surfaces_and_lights():
    plan = _plan(400, 300, ["shaded"], "parametric")
    estimate = budget.check_plan(plan, 1, available=1 << 40)
    camera, shadow = (
        max(p, i)
        for p, i in zip(
            tolerances.RENDER_RAY_BYTES["parametric"],
            tolerances.RENDER_RAY_BYTES["implicit"],
            strict=True,
        )
    )
    assert estimate.tiles == (
        32 * 400 * (camera + 2 * shadow) + tolerances.RENDER_PARAMETRIC_SURFACE_BYTES
    )
    with pytest.raises(budget.RenderTooLarge, match="400×300 needs an estimated"):
        budget.check_plan(plan, 1, available=estimate.total)  # 80% of it is not enough


def test_worker_processes_count_their_own_pass_arrays_and_caches():
    threads = budget.estimate(1920, 1080, ALL, 2, surfaces=[core.Mobius()])
    processes = budget.estimate(1920, 1080, ALL, 2, surfaces=[core.Mobius()], processes=True)
    # One more frame of pass arrays (the workers' rows, kept until their next render) ...
    assert processes.frame == 2 * threads.frame
    # ... and a parametric cache per worker.
    assert processes.tiles - threads.tiles == tolerances.RENDER_PARAMETRIC_SURFACE_BYTES
    # One worker is no worker process: the render traces in the calling thread.
    assert budget.estimate(1920, 1080, ALL, 1, processes=True) == budget.estimate(
        1920, 1080, ALL, 1
    )
