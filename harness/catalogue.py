"""The test surfaces: one definition of each shape the tests, benchmarks and reports share.

Each entry is a factory (a fresh surface per call, so no test can change another's); keyword
arguments go to the constructor (``precision``, ``formula``, ``solver``, ``residual_tolerance``
...), so a variant of a shared shape is the shared shape with an option. A test or script takes
the entries it needs by name with :func:`surfaces` (or one with options by :func:`surface`); a
case that only it needs (an open cylinder of its own size, a thin torus) stays in that file,
next to the reason for it.

The parameters are those the tests and reports were written with (and their reports were
generated with); changing one here changes every result that uses it. An entry whose name
carries its sizes ("torus (1, 0.3)") is a second size of a shape that several files share.
"""

from core import (
    BezierPatches,
    Cone,
    Cylinder,
    KleinBottle,
    Mobius,
    ParametricCone,
    ParametricCylinder,
    ParametricSphere,
    ParametricTorus,
    Plane,
    Quadric,
    Revolution,
    Sphere,
    Torus,
)

#: Vase profile (r, z) of the revolution surface, bottom to top: closed at both ends.
VASE_PROFILE = [(0.0, -1.0), (0.8, -0.7), (1.0, 0.0), (0.5, 0.6), (0.0, 1.0)]

#: Implicit surfaces: name → factory.
IMPLICIT = {
    "sphere": lambda **kw: Sphere(1.0, **kw),
    "sphere (1.3)": lambda **kw: Sphere(1.3, **kw),
    "plane": lambda **kw: Plane(2.0, **kw),
    "cylinder": lambda **kw: Cylinder(1.0, 2.0, **kw),
    "cone": lambda **kw: Cone(1.0, 0.0, 2.0, **kw),
    "frustum": lambda **kw: Cone(1.0, 0.4, 1.5, **kw),
    "torus": lambda **kw: Torus(1.0, 0.25, **kw),
    "torus (1, 0.3)": lambda **kw: Torus(1.0, 0.3, **kw),
    "torus (1, 0.6)": lambda **kw: Torus(1.0, 0.6, **kw),
    "ellipsoid": lambda **kw: Quadric.from_kind("ELLIPSOID", (3.0, 1.0, 0.5), None, **kw),
    "ellipsoid (2, 1, 0.5)": lambda **kw: Quadric.from_kind(
        "ELLIPSOID", (2.0, 1.0, 0.5), None, **kw
    ),
    "hyperboloid 1": lambda **kw: Quadric.from_kind(
        "HYPERBOLOID_ONE_SHEET", (1.0, 0.7, 1.2), (2.0, 2.0, 1.5), **kw
    ),
    "hyperboloid 2": lambda **kw: Quadric.from_kind(
        "HYPERBOLOID_TWO_SHEETS", (1.0, 1.0, 0.5), (2.0, 2.0, 2.0), **kw
    ),
    "paraboloid": lambda **kw: Quadric.from_kind(
        "ELLIPTIC_PARABOLOID", (1.0, 0.5, 1.0), (1.0, 1.0, 1.0), **kw
    ),
    "saddle": lambda **kw: Quadric.from_kind(
        "HYPERBOLIC_PARABOLOID", (1.0, 1.0, 1.0), (1.0, 1.0, 1.0), **kw
    ),
}

#: Parametric surfaces: name → factory.
PARAMETRIC = {
    "parametric sphere": lambda **kw: ParametricSphere(1.0, **kw),
    "parametric sphere (1.3)": lambda **kw: ParametricSphere(1.3, **kw),
    "parametric torus": lambda **kw: ParametricTorus(1.0, 0.25, **kw),
    "parametric torus (1, 0.3)": lambda **kw: ParametricTorus(1.0, 0.3, **kw),
    "parametric torus (1, 0.6)": lambda **kw: ParametricTorus(1.0, 0.6, **kw),
    "parametric cylinder": lambda **kw: ParametricCylinder(1.0, 2.0, **kw),
    "parametric cone": lambda **kw: ParametricCone(1.0, 0.0, 2.0, **kw),
    "revolution": lambda **kw: Revolution(VASE_PROFILE, **kw),
    "mobius": lambda **kw: Mobius(1.0, 0.4, **kw),
    "klein": lambda **kw: KleinBottle(2.0, **kw),
    "teapot": lambda **kw: BezierPatches.teapot(**kw),
}

CATALOGUE = {**IMPLICIT, **PARAMETRIC}


def _check(names):
    unknown = [name for name in names if name not in CATALOGUE]
    if unknown:
        raise ValueError(f"names not in the catalogue: {unknown}; known: {sorted(CATALOGUE)}")


def surface(name, **options):
    """One fresh surface of the catalogue, made with constructor ``options``.

    Parameters
    ----------
    name : str
        A catalogue name (a key of :data:`CATALOGUE`).
    **options
        Keyword arguments of the surface's constructor (``precision="float32"``,
        ``solver="sturm"``, ``residual_tolerance=1e-9`` ...).

    Returns
    -------
    core.Surface

    Raises
    ------
    ValueError
        Naming ``name`` when it is not in the catalogue.
    """
    _check([name])
    return CATALOGUE[name](**options)


def surfaces(*names):
    """Fresh surfaces of the catalogue, keyed by their catalogue names, in the order asked.

    Parameters
    ----------
    *names : str
        Catalogue names (keys of :data:`CATALOGUE`).

    Returns
    -------
    dict of str to surface
    """
    _check(names)
    return {name: CATALOGUE[name]() for name in names}


def labelled(pairs):
    """``{label: fresh surface}`` from ``(label, catalogue name)`` pairs (a report's labels)."""
    _check([name for _, name in pairs])
    return {label: CATALOGUE[name]() for label, name in pairs}
