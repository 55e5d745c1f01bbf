"""Helpers shared by the core tests (import as tests.core.support)."""

import importlib.util
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]


def script_module(name):
    """A fresh module of ``scripts/<name>.py``, for the tests of a report or benchmark script.

    The scripts are programs, not a package, so each is loaded from its file; the module is
    also entered in ``sys.modules`` under ``name`` (unless one is there already), as
    dataclasses and pickling need.
    """
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(name, module)
    spec.loader.exec_module(module)
    return module


def rays_toward(rng, count, box_lo, box_hi, distance):
    """Random rays aimed at points of a box from ``distance`` away, non-unit directions."""
    targets = rng.uniform(box_lo, box_hi, size=(count, 3))
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    origins = targets - distance * directions
    directions *= rng.uniform(0.3, 3.0, size=(count, 1))  # t is a ray parameter, not length
    return origins, directions


def full_run():
    """Whether the full stability suite is requested (ANALYTIC_SURFACES_FULL=1), else the fast
    subset: the same cases with fewer seeded variants and rays."""
    import os

    return os.environ.get("ANALYTIC_SURFACES_FULL", "") not in ("", "0")


def sized(fast, full):
    """``full`` in a full run, ``fast`` otherwise (counts of rays, seeds, variants)."""
    return full if full_run() else fast


def random_directions(rng, count):
    """Unit directions uniform on the sphere, (count, 3)."""
    directions = rng.normal(size=(count, 3))
    return directions / np.linalg.norm(directions, axis=1)[:, None]


def perpendicular(vectors, rng):
    """A unit vector perpendicular to each row of ``vectors`` (random about it), (N, 3)."""
    other = rng.normal(size=vectors.shape)
    other -= (
        np.einsum("ij,ij->i", other, vectors)[:, None]
        * vectors
        / np.einsum("ij,ij->i", vectors, vectors)[:, None]
    )
    return other / np.linalg.norm(other, axis=1)[:, None]


def hit_rows(hits, rows):
    """The ``Hits`` of the given rows only (a boolean mask or index array)."""
    from core import Hits

    return Hits(
        *(
            getattr(hits, name)[rows]
            for name in ("t", "point", "normal", "uv", "error", "instance", "part")
        )
    )


def leaving_directions(rng, normals, min_cosine=1e-6):
    """Random unit directions on the normal's side of each hit: n·d ≥ ``min_cosine``, (N, 3)."""
    directions = random_directions(rng, normals.shape[0])
    cosine = np.einsum("ij,ij->i", directions, normals)
    directions -= np.minimum(cosine - min_cosine, 0.0)[:, None] * normals * 2.0
    directions = np.where(
        (np.einsum("ij,ij->i", directions, normals) >= min_cosine)[:, None], directions, normals
    )
    return directions / np.linalg.norm(directions, axis=1)[:, None]


def random_affine(rng, scale_range=(0.2, 5.0), mirror=False, translation=3.0):
    """A random world-from-local 4×4: rotation, anisotropic scale in ``scale_range`` (log-uniform),
    an optional mirror, a shear-free placement ``translation`` away (uniform per axis)."""
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    scales = np.exp(rng.uniform(np.log(scale_range[0]), np.log(scale_range[1]), 3))
    if mirror:
        scales[rng.integers(3)] *= -1
    matrix = np.eye(4)
    matrix[:3, :3] = q @ np.diag(scales) @ np.linalg.qr(rng.normal(size=(3, 3)))[0]
    matrix[:3, 3] = rng.uniform(-translation, translation, 3)
    return matrix


def full_only(test):
    """Mark a test as part of the full stability set only (ANALYTIC_SURFACES_FULL=1)."""
    import pytest

    return pytest.mark.skipif(
        not full_run(), reason="full stability set: run with ANALYTIC_SURFACES_FULL=1"
    )(test)
