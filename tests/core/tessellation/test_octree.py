"""Octree tessellation of implicit formula surfaces: watertight, within tolerance, exact normals."""

import numpy as np
import pytest

from core import ImplicitFormula, Sphere
from core.formula.presets import PRESETS
from core.tessellation import PolyMesh, tessellate

SPHERE = ImplicitFormula("x^2 + y^2 + z^2 - 1", bounds=((-1.2,) * 3, (1.2,) * 3))
TORUS = ImplicitFormula(
    "(sqrt(x^2 + y^2) - 1)^2 + z^2 - 0.0625", bounds=((-1.4, -1.4, -0.4), (1.4, 1.4, 0.4))
)


def _directed_edges(mesh):
    """(L, 2) directed edges (corner, next corner of the same face)."""
    starts = mesh.loop_starts
    face = np.repeat(np.arange(mesh.face_count), mesh.face_sizes)
    local = np.arange(mesh.corner_verts.size) - starts[face]
    following = starts[face] + (local + 1) % mesh.face_sizes[face]
    return np.stack([mesh.corner_verts, mesh.corner_verts[following]], axis=1)


def _samples(mesh):
    """Vertices, edge midpoints, face centroids and quad diagonal midpoints, (S, 3)."""
    edges = _directed_edges(mesh)
    points = [mesh.vertices, 0.5 * (mesh.vertices[edges[:, 0]] + mesh.vertices[edges[:, 1]])]
    corners = mesh.vertices[mesh.corner_verts]
    points.append(np.add.reduceat(corners, mesh.loop_starts, axis=0) / mesh.face_sizes[:, None])
    q = mesh.loop_starts[mesh.face_sizes == 4]
    points += [0.5 * (corners[q] + corners[q + 2]), 0.5 * (corners[q + 1] + corners[q + 3])]
    return np.concatenate(points)


def _faces_agree_with_gradient(mesh, formula):
    """Cosine between each face's (Newell) normal and ∇F at its centroid, (F,)."""
    edges = _directed_edges(mesh)
    a, b = mesh.vertices[edges[:, 0]], mesh.vertices[edges[:, 1]]
    newell = np.add.reduceat(np.cross(a, b), mesh.loop_starts, axis=0)
    centroid = np.add.reduceat(a, mesh.loop_starts, axis=0) / mesh.face_sizes[:, None]
    _, gradient = formula.gradient(centroid[:, 0], centroid[:, 1], centroid[:, 2])
    return np.einsum("ij,ij->i", newell, gradient) / (
        np.linalg.norm(newell, axis=1) * np.linalg.norm(gradient, axis=1)
    )


def _check_watertight(mesh, lo, hi):
    """Every edge off the box's walls is used once in each direction (closed and consistently
    wound); edges used once lie on a wall. Returns the number of wall edges."""
    edges = _directed_edges(mesh)
    count = len(mesh.vertices)
    keys = edges[:, 0] * count + edges[:, 1]
    assert np.unique(keys).size == keys.size, "an edge is used twice in the same direction"
    reverse = edges[:, 1] * count + edges[:, 0]
    lonely = ~np.isin(keys, reverse)
    ends = mesh.vertices[edges[lonely]]  # (B, 2, 3)
    on_wall = ((ends == lo) | (ends == hi)).all(axis=1).any(axis=1)
    assert on_wall.all(), f"{int((~on_wall).sum())} boundary edges off the box's walls"
    return int(lonely.sum())


def test_sphere_formula_is_closed_within_tolerance_with_exact_outward_normals():
    tolerance = 2e-3
    mesh = tessellate(SPHERE, tolerance)
    assert isinstance(mesh, PolyMesh) and mesh.face_count > 0
    assert _check_watertight(mesh, *SPHERE.bounds()) == 0
    assert mesh.max_deviation <= tolerance
    # Independent measure: the exact distance to the unit sphere at every sample.
    assert np.abs(np.linalg.norm(_samples(mesh), axis=1) - 1.0).max() <= tolerance
    assert np.abs(np.linalg.norm(mesh.vertices, axis=1) - 1.0).max() < 1e-9
    corners = mesh.vertices[mesh.corner_verts]
    exact = corners / np.linalg.norm(corners, axis=1)[:, None]
    assert np.abs(mesh.corner_normals - exact).max() < 1e-9
    # Faces wind outward: their (Newell) normal points away from the centre, toward F > 0.
    edges = _directed_edges(mesh)
    a, b = mesh.vertices[edges[:, 0]], mesh.vertices[edges[:, 1]]
    newell = np.add.reduceat(np.cross(a, b), mesh.loop_starts, axis=0)
    centroid = np.add.reduceat(corners, mesh.loop_starts, axis=0) / mesh.face_sizes[:, None]
    assert (np.einsum("ij,ij->i", newell, centroid) > 0.0).all()


def test_torus_formula_matches_the_exact_torus_within_tolerance():
    tolerance = 2e-3
    mesh = tessellate(TORUS, tolerance)
    assert _check_watertight(mesh, *TORUS.bounds()) == 0
    assert mesh.max_deviation <= tolerance
    points = _samples(mesh)
    ring = np.hypot(points[:, 0], points[:, 1]) - 1.0
    distance = np.abs(np.hypot(ring, points[:, 2]) - 0.25)
    assert distance.max() <= tolerance
    # Faces wind toward F > 0 (outward), close to the exact normal.
    assert _faces_agree_with_gradient(mesh, TORUS.formula).min() > 0.9
    # The mesh covers the torus: every point of a ring of the exact torus is near a vertex.
    angle = np.linspace(0.0, 2.0 * np.pi, 97)
    probe = np.stack([1.25 * np.cos(angle), 1.25 * np.sin(angle), 0.0 * angle], axis=1)
    nearest = np.linalg.norm(probe[:, None, :] - mesh.vertices[None, :, :], axis=2).min(axis=1)
    assert nearest.max() <= mesh.segments["leaf_size"]


def _newton_distance(formula, points, steps=30):
    """Distance to the foot point by plain Newton p ← p − F∇F/|∇F|² (an independent measure)."""
    feet = points.copy()
    for _ in range(steps):
        value, gradient = formula.gradient(feet[:, 0], feet[:, 1], feet[:, 2])
        feet = feet - (value / np.einsum("ij,ij->i", gradient, gradient))[:, None] * gradient
    value = formula.values(feet[:, 0], feet[:, 1], feet[:, 2])
    _, gradient = formula.gradient(feet[:, 0], feet[:, 1], feet[:, 2])
    assert (np.abs(value) <= 1e-12 * np.linalg.norm(gradient, axis=1)).all()
    return np.linalg.norm(points - feet, axis=1)


def test_gyroid_in_its_box_is_watertight_inside_the_box_and_within_tolerance():
    surface = PRESETS["GYROID"].surface()
    lo, hi = surface.bounds()
    tolerance = 5e-3
    mesh = tessellate(surface, tolerance)
    assert _check_watertight(mesh, lo, hi) > 0  # the box cuts the gyroid
    assert mesh.max_deviation <= tolerance
    assert _newton_distance(surface.formula, _samples(mesh)).max() <= tolerance
    assert _faces_agree_with_gradient(mesh, surface.formula).min() > 0.9
    # Normals are the exact unit gradient.
    corners = mesh.vertices[mesh.corner_verts]
    _, gradient = surface.formula.gradient(corners[:, 0], corners[:, 1], corners[:, 2])
    exact = gradient / np.linalg.norm(gradient, axis=1)[:, None]
    assert np.abs(mesh.corner_normals - exact).max() < 1e-12


def test_formula_undefined_over_half_the_box_meshes_the_defined_half():
    # sqrt(x) is NaN for x < 0: "no surface there".
    surface = ImplicitFormula(
        "x^2 + y^2 + z^2 - 0.64 + 0*sqrt(x)", bounds=((-1.0,) * 3, (1.0,) * 3)
    )
    mesh = tessellate(surface, 5e-3)
    assert mesh.face_count > 0
    assert mesh.vertices[:, 0].min() >= 0.0
    assert np.abs(np.linalg.norm(mesh.vertices, axis=1) - 0.8).max() < 1e-9
    assert mesh.max_deviation <= 5e-3
    # The half sphere reaches to within two leaves of the domain's edge x = 0.
    assert mesh.vertices[:, 0].min() <= 2.0 * mesh.segments["leaf_size"]
    edges = _directed_edges(mesh)
    count = len(mesh.vertices)
    keys = edges[:, 0] * count + edges[:, 1]
    lonely = ~np.isin(keys, edges[:, 1] * count + edges[:, 0])
    # Open only along the edge of the domain.
    assert mesh.vertices[edges[lonely]].max(axis=1)[:, 0].max() <= 2.0 * mesh.segments["leaf_size"]


@pytest.mark.parametrize("expression", ["x^2 + y^2 + z^2 + 1", "(x - 5)^2 + y^2 + z^2 - 1"])
def test_a_box_without_surface_gives_an_empty_mesh(expression):
    mesh = tessellate(ImplicitFormula(expression), 1e-2)
    assert mesh.face_count == 0 and mesh.vertices.shape == (0, 3)
    assert mesh.max_deviation == 0.0


@pytest.mark.parametrize("tolerance", [0.0, -1e-3, float("nan"), float("inf"), "fine", None])
def test_bad_tolerance_is_refused_by_name(tolerance):
    with pytest.raises(ValueError, match="tolerance"):
        tessellate(SPHERE, tolerance)


def test_a_tolerance_needing_too_many_leaves_is_refused_by_name():
    with pytest.raises(ValueError, match="tolerance .* too small.*OCTREE_MAX_LEAVES"):
        tessellate(SPHERE, 1e-4, max_leaves=2000)


def test_kept_cells_where_the_lattice_sees_no_sign_change_are_reported():
    # A shell 1.25e-3 thick, far thinner than the leaves: the culling keeps every cell around
    # it (a proof that nothing else holds surface) and reports those whose leaves show no sign
    # change at their corners, where the lattice alone cannot resolve it.
    shell = ImplicitFormula("abs(x^2 + y^2 + z^2 - 0.64) - 1e-3", bounds=((-1.0,) * 3, (1.0,) * 3))
    mesh = tessellate(shell, 5e-3)
    # ``hidden`` counts the kept cells above the leaves (eight leaves each) without a sign
    # change: here nearly all of them.
    assert mesh.segments["hidden"] >= 0.5 * mesh.segments["leaves"] / 8
    assert mesh.max_deviation <= 5e-3


def test_thin_shell_is_found_whole():
    # 1.25e-3 thick, far thinner than the leaves (~0.09): witnesses inside the leaves around it
    # turn the band of leaves into a mesh whose vertices Newton puts on the shell's sheets.
    shell = ImplicitFormula("abs(x^2 + y^2 + z^2 - 0.64) - 1e-3", bounds=((-1.0,) * 3, (1.0,) * 3))
    tolerance = 5e-3
    mesh = tessellate(shell, tolerance)
    assert mesh.max_deviation <= tolerance
    radius = np.linalg.norm(_samples(mesh), axis=1)
    sheets = np.minimum(np.abs(radius - np.sqrt(0.639)), np.abs(radius - np.sqrt(0.641)))
    assert sheets.max() <= tolerance
    # No piece lost: every vertex of the exact sphere twin's mesh has a shell vertex near it.
    twin = tessellate(Sphere(0.8), tolerance)
    nearest = np.linalg.norm(twin.vertices[:, None, :] - mesh.vertices[None, :, :], axis=2).min(
        axis=1
    )
    assert nearest.max() <= mesh.segments["leaf_size"]


def test_a_face_across_a_node_gets_a_vertex_on_the_node():
    # A quad over the apex of the double cone x² + y² = z² (a node: F = 0, ∇F = 0 there), as
    # left by refinement that cannot reach the apex (Barth's sextic has 65 such nodes): its
    # nearest vertex moves onto the apex, found by Newton on ∇F = 0 with the exact Hessian.
    from core.tessellation.octree import _snap_to_singular

    cone = ImplicitFormula("x^2 + y^2 - z^2", bounds=((-1.0,) * 3, (1.0,) * 3))
    vertices = np.array(
        [[0.011, 0.0, 0.011], [0.0, 0.012, -0.012], [-0.013, 0.0, 0.013], [0.0, -0.01, 0.01]]
    )
    faces = np.array([[0, 1, 2, 3]])
    moved = _snap_to_singular(cone, vertices, faces, np.array([True]))
    assert moved is not None
    assert np.linalg.norm(moved[3]) < 1e-12  # the nearest vertex, on the apex
    assert np.array_equal(moved[:3], vertices[:3])


def test_a_tube_thinner_than_the_first_leaves_is_not_an_empty_mesh():
    # Found by the formulas report: the genus-2 preset (a tube of radius 0.1) at a coarse
    # tolerance gave leaves of 0.22, no sign change anywhere, and an empty mesh measured 0.
    from core.formula.presets import PRESETS

    surface = PRESETS["GENUS2"].surface()
    lo, hi = surface.bounds()
    tolerance = 1e-2 * float(np.linalg.norm(hi - lo))
    mesh = tessellate(surface, tolerance)
    assert len(mesh.face_sizes) > 100
    assert 0.0 < mesh.max_deviation <= tolerance


def test_an_edge_bridging_the_hearts_notch_is_split_into_the_notch():
    # The edge joining the two lobes over the heart's top notch had its midpoint projected
    # sideways onto a lobe, onto its own end: splitting changed nothing, and the mesh stayed
    # 3.4x over the tolerance after every refinement round.
    surface = PRESETS["HEART"].surface()
    lo, hi = surface.bounds()
    tolerance = 3e-3 * float(np.linalg.norm(hi - lo))
    mesh = tessellate(surface, tolerance)
    assert mesh.max_deviation <= tolerance
