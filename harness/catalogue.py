"""The test surfaces: one definition of each shape the tests, benchmarks and reports share.

Each entry is a factory (a fresh surface per call, so no test can change another's). A test or
script takes the entries it needs by name with :func:`surfaces`; a case that only it needs (an
open cylinder of its own size, a thin torus) stays in that file, next to the reason for it.

The parameters are those the tests and reports were written with (and their reports were
generated with); changing one here changes every result that uses it.
"""

from core import (
    BezierPatches,
    Cone,
    Cylinder,
    KleinBottle,
    Mobius,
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
    "sphere": lambda: Sphere(1.0),
    "plane": lambda: Plane(2.0),
    "cylinder": lambda: Cylinder(1.0, 2.0),
    "cone": lambda: Cone(1.0, 0.0, 2.0),
    "torus": lambda: Torus(1.0, 0.25),
    "ellipsoid": lambda: Quadric.from_kind("ELLIPSOID", (3.0, 1.0, 0.5), None),
    "hyperboloid 2": lambda: Quadric.from_kind(
        "HYPERBOLOID_TWO_SHEETS", (1.0, 1.0, 0.5), (2.0, 2.0, 2.0)
    ),
    "paraboloid": lambda: Quadric.from_kind(
        "ELLIPTIC_PARABOLOID", (1.0, 0.5, 1.0), (1.0, 1.0, 1.0)
    ),
    "saddle": lambda: Quadric.from_kind("HYPERBOLIC_PARABOLOID", (1.0, 1.0, 1.0), (1.0, 1.0, 1.0)),
}

#: Parametric surfaces: name → factory (keyword arguments go to the constructor, e.g.
#: ``residual_tolerance``).
PARAMETRIC = {
    "parametric sphere": lambda **kw: ParametricSphere(1.0, **kw),
    "parametric torus": lambda **kw: ParametricTorus(1.0, 0.25, **kw),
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
