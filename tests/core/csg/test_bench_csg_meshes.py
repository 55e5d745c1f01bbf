"""scripts/bench_csg.py's preview-mesh rows: measured honestly, and the report section they make."""

import pytest

from tests.core.support import script_module


@pytest.fixture(scope="module")
def bench():
    return script_module("bench_csg")


def test_mesh_rows_measure_the_lens_both_ways(bench):
    rows = bench.mesh_rows(names={"lens"}, tolerances=(2e-2,))
    assert [(row["object"], row["sharp"]) for row in rows] == [("lens", True), ("lens", False)]
    sharp, before = rows
    assert sharp["closed"] and before["closed"]
    assert sharp["ratio"] <= 1.0 and sharp["faces"] > 100
    assert sharp["faces"] < before["faces"]
    section = "\n".join(bench.mesh_markdown(rows, "scripts/bench_csg.py --mesh-only"))
    assert "## Preview meshes" in section and "--mesh-only" in section
    assert f"| lens | 0.02 | sharp | {sharp['faces']:,} | {sharp['ratio']:.3f} | yes |" in section


def test_mesh_quality_sees_an_open_or_turned_face(bench):
    from core import Instance, Intersection, Sphere
    from core.tessellation import PolyMesh, tessellate

    lens = Intersection(
        Sphere(1.0),
        Instance(Sphere(1.0), [[1, 0, 0, 0.5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
    )
    mesh = tessellate(lens, 2e-2)
    assert bench.mesh_quality(mesh) == (True, 0, 0.0)
    # One face fewer: open. Its corner normals reversed: against their faces.
    keep = mesh.face_count - 1
    corners = int(mesh.face_sizes[:keep].sum())
    opened = PolyMesh(
        vertices=mesh.vertices,
        face_sizes=mesh.face_sizes[:keep],
        corner_verts=mesh.corner_verts[:corners],
        corner_normals=mesh.corner_normals[:corners],
        corner_uvs=mesh.corner_uvs[:corners],
        face_parts=mesh.face_parts[:keep],
    )
    assert bench.mesh_quality(opened)[0] is False
    turned = PolyMesh(
        vertices=mesh.vertices,
        face_sizes=mesh.face_sizes,
        corner_verts=mesh.corner_verts,
        corner_normals=-mesh.corner_normals,
        corner_uvs=mesh.corner_uvs,
        face_parts=mesh.face_parts,
    )
    assert bench.mesh_quality(turned)[1:] == (mesh.corner_verts.size, pytest.approx(1.0))
