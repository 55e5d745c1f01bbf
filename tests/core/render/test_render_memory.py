"""The render keeps its freed working memory: later frames take no page faults."""

import resource
import sys

import numpy as np
import pytest

import core
from core.render import Camera, Light, Render, make_plan
from core.render.trace import keep_freed_memory
from harness.geometry import look_at
from tests.core.render.test_render_plan import translation


def _plan(width, height):
    scene = core.Scene(
        [
            core.Instance(core.Plane(size=None), translation(0, 0, -1.0), "floor"),
            core.Instance(core.Torus(0.9, 0.3), translation(0, 0, -0.4), "torus"),
            core.Instance(core.Sphere(0.7), translation(-2.0, 0.6, -0.3), "sphere"),
        ]
    )
    camera = Camera(
        matrix_world=look_at((0.5, -8.0, 3.0), target=(0.0, 0.5, -0.5)),
        resolution_x=width,
        resolution_y=height,
    )
    lights = [
        Light("POINT", 600.0, location=(3.0, -3.0, 4.0)),
        Light("POINT", 350.0, location=(-4.0, -2.5, 5.0)),
    ]
    return make_plan(scene, camera, ["shaded", "depth"], lights)


def test_keeping_freed_memory_is_asked_once_and_answers_the_same():
    first = keep_freed_memory()
    assert isinstance(first, bool) and keep_freed_memory() is first


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's allocator only")
def test_a_second_frame_takes_almost_no_page_faults():
    if not keep_freed_memory():
        pytest.skip("the C library is not glibc, or the allocator is tuned by the environment")
    plan = _plan(960, 540)  # tiles of 30,720 rays: temporaries of 0.25 to 0.75 MB
    first = Render(plan, threads=1).run()
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    second = Render(plan, threads=1).run()
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
    assert np.array_equal(first.passes["shaded"], second.passes["shaded"])
    # The second frame's own images are 16 MB of new pages (measured: 3,500 faults); without
    # the kept heap every tile's temporaries were new pages too (measured: 85,000 faults).
    assert faults < 20000, faults
