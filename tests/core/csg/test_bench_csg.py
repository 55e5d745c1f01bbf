"""scripts/bench_csg.py: the POV-Ray scene it writes is the same CSG, and its accuracy rows."""

import os
import shutil

import numpy as np
import pytest

from tests.core.support import script_module


@pytest.fixture(scope="module")
def bench():
    return script_module("bench_csg")


def test_pov_text_is_the_same_tree(bench):
    for name, tree, _ in bench.SCENE:
        text = bench.pov_of(tree)
        assert text.count("{") == text.count("}"), name
        leaves = str(tree).count("'leaf'")
        assert (
            sum(text.count(kind + " {") for kind in ("sphere", "box", "cylinder", "torus", "plane"))
            == leaves
        )


def test_accuracy_rows_cover_their_errors(bench):
    rows = bench.accuracy(6, np.random.default_rng(1))
    assert [row["object"] for row in rows] == [name for name, *_ in bench.SCENE[1:]]
    assert all(row["covered"] and row["hit_disagreements"] == 0 for row in rows)
    assert sum(row["hits"] for row in rows) > 0


@pytest.mark.skipif(
    shutil.which("povray") is None,
    reason="povray is not installed (apt-get install povray): the POV-Ray comparison cannot run",
)
def test_povray_sees_the_same_objects(bench, tmp_path):
    scene, camera, lights, albedo = bench.build(96, 54)
    plan = bench.make_plan(scene, camera, ["index"], lights, bench.WORLD, albedo)
    ours = bench.Render(plan, threads=1).run().passes["index"]
    pov_path = bench.write_pov(os.path.join(tmp_path, "scene.pov"), camera)
    _, shaded, _ = bench.run_povray(shutil.which("povray"), pov_path, 96, 54)
    _, index, _ = bench.run_povray(shutil.which("povray"), pov_path, 96, 54, index=True)
    comparison = bench.coverage(ours, shaded, index)
    assert comparison["id_mismatch_off_silhouette"] == 0
    assert comparison["id_mismatch"] <= 0.01 * comparison["pixels"]
    assert len(np.unique(ours)) == len(bench.SCENE)  # every object is in view
