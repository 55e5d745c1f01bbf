"""The core's hostile-input catalogue: bad inputs and legal extremes, each run and classified.

Two kinds of case, both generated from small tables so that every public constructor and query
meets every kind of bad value:

* **bad inputs** (``bad_cases``): None, text, complex numbers, NaN, ±inf, negatives and zeros
  where a length must be positive, out-of-range integers, ragged or mis-shaped arrays. The
  contract: a ``ValueError`` whose message names the argument.
* **legal extremes** (``extreme_cases``): every family's surfaces at sizes 1e-170 … 1e150, seen
  from far origins (up to 1e300), along directions of length 1e-200 and 1e200, under placements
  scaled by 1e±300 and translated by 1e308. The contract: a correct answer (the hit point within
  its own error bound of the reference, a unit normal within 1e-6 rad of the reference's, t
  consistent with the point) or an honest miss (a miss where the reference misses), and no
  warning escaping. The reference of a scaled case is the same surface and ray at unit size,
  scaled back exactly: scaling by a power-of-ten factor only rounds the inputs (relative 2⁻⁵³),
  and the unit-size hits are those the stability suite checks against mpmath.

``classify`` runs one case and names its outcome; tests/core/test_hostile.py asserts them and
``scripts/hostile_report.py`` prints the counts.
"""

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import core
from core import (
    Affine,
    BezierPatch,
    Cone,
    Cylinder,
    DeformedSurface,
    Instance,
    KleinBottle,
    Mobius,
    ParametricCone,
    ParametricCylinder,
    ParametricSphere,
    ParametricTorus,
    Plane,
    Quadric,
    Rays,
    Revolution,
    Scene,
    SimpleDeform,
    Sphere,
    Torus,
)
from harness.geometry import angles_rad

# -- bad inputs ------------------------------------------------------------------------------


#: Bad values by the kind of argument they attack.
def _bad_values():
    projective = np.eye(4)
    projective[3, 2] = 1.0
    return {
        "positive": [
            None,
            "1",
            b"1",
            1 + 2j,
            np.nan,
            np.inf,
            -np.inf,
            -1.0,
            0.0,
            -0.0,
            [1.0, 2.0],
            {},
            object(),
        ],
        "non_negative": [
            None,
            "1",
            1 + 2j,
            np.nan,
            np.inf,
            -np.inf,
            -1.0,
            -1e-300,
            [1.0, 2.0],
            object(),
        ],
        "finite": [None, "1", 1 + 2j, np.nan, np.inf, -np.inf, [1.0, 2.0], object()],
        "count": [None, "3", 1.5, np.nan, np.inf, -1, 10**9, 2 + 0j, [2, 3]],
        "vectors": [
            None,
            "abc",
            [1.0, 2.0],
            [[1.0, 2.0]],
            [[np.nan, 0.0, 0.0]],
            [[np.inf, 0.0, 0.0]],
            [[1j, 0.0, 0.0]],
            [[1.0, 2.0, 3.0], [1.0, 2.0]],
            np.zeros((2, 2, 3)),
        ],
        "matrix": [
            None,
            "eye",
            np.zeros((3, 3)),
            np.full((4, 4), np.nan),
            np.zeros((4, 4)),
            np.diag([1.0, 1.0, 0.0, 1.0]),
            projective,
            np.eye(4) * (1 + 1j),
            [[1.0, 0.0], [0.0, 1.0]],
        ],
        "choice": [None, "", "nonsense", 3, 1.5],
    }


BAD_VALUES = _bad_values()
# None means "the default" (or the identity, or an infinite plane) for optional arguments.
for _kind in ("positive", "count", "matrix"):
    BAD_VALUES[f"{_kind} or None"] = [v for v in BAD_VALUES[_kind] if v is not None]


@dataclass
class BadCase:
    label: str
    call: Callable
    argument: str


def _constructor_cases(name, build, arguments):
    """Cases for one constructor: ``build(**{argument: value})`` for every bad value.

    ``arguments`` maps each argument name to (kind, name in the message).
    """
    cases = []
    for argument, (kind, named) in arguments.items():
        for index, value in enumerate(BAD_VALUES[kind]):
            cases.append(
                BadCase(
                    f"{name}({argument}={_short(value)})#{index}",
                    lambda build=build, a=argument, v=value: build(**{a: v}),
                    named,
                )
            )
    return cases


def _short(value):
    text = repr(value)
    return text if len(text) <= 30 else text[:27] + "..."


def _ray(o=(0.0, 0.0, -5.0), d=(0.0, 0.0, 1.0)):
    return Rays(np.array([o], float), np.array([d], float))


def _patch():
    u, v = np.meshgrid(np.linspace(-1, 1, 4), np.linspace(-1, 1, 4), indexing="ij")
    return np.stack([u, v, 0.1 * u * v], axis=-1)


def bad_cases():
    """Every bad-input case (``BadCase``), about three hundred."""
    positive = ("positive", None)
    cases = []

    def table(name, build, arguments):
        cases.extend(
            _constructor_cases(
                name, build, {a: (kind, named or a) for a, (kind, named) in arguments.items()}
            )
        )

    table("Sphere", lambda radius=1.0: Sphere(radius), {"radius": positive})
    table(
        "Sphere",
        lambda formula="stable": Sphere(1.0, formula=formula),
        {"formula": ("choice", None)},
    )
    table("Plane", lambda size=2.0: Plane(size), {"size": ("positive or None", None)})
    table(
        "Cylinder",
        lambda radius=1.0, depth=2.0: Cylinder(radius, depth),
        {"radius": positive, "depth": positive},
    )
    table(
        "Cone",
        lambda radius1=1.0, radius2=0.0, depth=2.0: Cone(radius1, radius2, depth),
        {"radius1": ("non_negative", None), "radius2": ("non_negative", None), "depth": positive},
    )
    table(
        "Torus",
        lambda major_radius=1.0, minor_radius=0.25, newton_steps=2: Torus(
            major_radius, minor_radius, newton_steps
        ),
        {"major_radius": positive, "minor_radius": positive, "newton_steps": ("count", None)},
    )
    table(
        "Torus",
        lambda solver="closed_form_newton": Torus(solver=solver),
        {"solver": ("choice", None)},
    )
    table(
        "Quadric.from_kind",
        lambda a=1.0: Quadric.from_kind("ELLIPSOID", (a, 1.0, 1.0), clip_box=None),
        {"a": positive},
    )
    table("Quadric", lambda c=-1.0: Quadric(np.eye(3), c=c), {"c": ("finite", None)})
    table("ParametricSphere", lambda radius=1.0: ParametricSphere(radius), {"radius": positive})
    table(
        "ParametricSphere",
        lambda residual_tolerance=1e-12: ParametricSphere(residual_tolerance=residual_tolerance),
        {"residual_tolerance": ("positive or None", None)},
    )
    table(
        "ParametricSphere",
        lambda max_iterations=24: ParametricSphere(max_iterations=max_iterations),
        {"max_iterations": ("count or None", None)},
    )
    table(
        "ParametricTorus",
        lambda major_radius=1.0, minor_radius=0.25: ParametricTorus(major_radius, minor_radius),
        {"major_radius": positive, "minor_radius": positive},
    )
    table(
        "ParametricCylinder",
        lambda radius=1.0, depth=2.0: ParametricCylinder(radius, depth),
        {"radius": positive, "depth": positive},
    )
    table(
        "ParametricCone",
        lambda radius1=1.0, depth=2.0: ParametricCone(radius1, 0.0, depth),
        {"radius1": ("non_negative", None), "depth": positive},
    )
    table(
        "Mobius",
        lambda radius=1.0, half_width=0.4: Mobius(radius, half_width),
        {"radius": positive, "half_width": positive},
    )
    table("KleinBottle", lambda radius=2.0: KleinBottle(radius), {"radius": positive})
    table(
        "Revolution",
        lambda profile=((1.0, -1.0), (1.0, 1.0)): Revolution(profile),
        {"profile": ("vectors", None)},
    )
    table(
        "BezierPatch",
        lambda control_points=None: BezierPatch(control_points),
        {"control_points": ("vectors", None)},
    )
    table(
        "SimpleDeform",
        lambda factor=0.5: SimpleDeform("TWIST", "Z", factor, (-1.0, 1.0)),
        {"factor": ("finite", None)},
    )
    table(
        "SimpleDeform",
        lambda mode="TWIST": SimpleDeform(mode, "Z", 0.5, (-1.0, 1.0)),
        {"mode": ("choice", None)},
    )
    table(
        "SimpleDeform",
        lambda axis="Z": SimpleDeform("TWIST", axis, 0.5, (-1.0, 1.0)),
        {"axis": ("choice", None)},
    )
    table(
        "DeformedSurface",
        lambda step_fraction=0.1: DeformedSurface(Sphere(1.0), [], step_fraction=step_fraction),
        {"step_fraction": ("positive or None", None)},
    )
    table("Affine", lambda matrix=np.eye(4): Affine(matrix), {"matrix": ("matrix", None)})
    # Solids and shapes of the CSG issue.
    table("Box", lambda a=1.0: core.Box((a, 1.0, 1.0)), {"a": ("positive", "size")})
    table(
        "Disc",
        lambda radius=1.0, inner_radius=0.0: core.Disc(radius, inner_radius),
        {"radius": positive, "inner_radius": ("non_negative", None)},
    )
    table(
        "Partial",
        lambda phi_max=1.0: core.Partial(Sphere(1.0), phi_max),
        {"phi_max": ("positive", None)},
    )
    table(
        "Superellipsoid",
        lambda e=1.0, n=1.0: core.Superellipsoid(e, n),
        {"e": ("positive", None), "n": ("positive", None)},
    )
    table(
        "Supertoroid",
        lambda major_radius=1.0, minor_radius=0.25: core.Supertoroid(major_radius, minor_radius),
        {"major_radius": positive, "minor_radius": positive},
    )
    table(
        "Instance",
        lambda matrix=np.eye(4): Instance(Sphere(1.0), matrix),
        {"matrix": ("matrix or None", None)},
    )
    table(
        "Rays",
        lambda origins=((0.0, 0.0, 0.0),): Rays(origins, [[0.0, 0.0, 1.0]]),
        {"origins": ("vectors", None)},
    )
    table(
        "Rays",
        lambda directions=((0.0, 0.0, 1.0),): Rays([[0.0, 0.0, 0.0]], directions),
        {"directions": ("vectors", None)},
    )
    from core.implicit.quadric import classify_quadric
    from core.render.camera import Camera
    from core.render.lights import Light
    from core.tessellation import tessellate

    table(
        "classify_quadric",
        lambda relative_zero=1e-12: classify_quadric(
            np.eye(3), c=-1.0, relative_zero=relative_zero
        ),
        {"relative_zero": ("positive or None", None)},
    )
    table(
        "Quadric.from_coefficients",
        lambda clip_box=(1.0, 1.0, 1.0): Quadric.from_coefficients(
            np.diag([1.0, 1.0, -1.0]), c=-1.0, clip_box=clip_box
        ),
        {"clip_box": ("vectors", None)},
    )
    table(
        "tessellate",
        lambda tolerance=1e-2: tessellate(Sphere(1.0), tolerance),
        {"tolerance": positive},
    )
    table(
        "tessellate",
        lambda angle_tolerance=0.2: tessellate(
            ParametricSphere(1.0), 1e-2, angle_tolerance=angle_tolerance
        ),
        {"angle_tolerance": positive},
    )
    table(
        "tessellate",
        lambda max_level=4: tessellate(ParametricSphere(1.0), 1e-2, max_level=max_level),
        {"max_level": ("count", None)},
    )
    table("Camera", lambda lens=50.0: Camera(lens=lens), {"lens": positive})
    table(
        "Camera",
        lambda sensor_width=36.0: Camera(sensor_width=sensor_width),
        {"sensor_width": positive},
    )
    table(
        "Camera",
        lambda clip_start=0.1: Camera(clip_start=clip_start),
        {"clip_start": ("non_negative", None)},
    )
    table(
        "Camera",
        lambda resolution_x=64: Camera(resolution_x=resolution_x, resolution_y=48),
        {"resolution_x": ("count", None)},
    )
    table(
        "Camera",
        lambda matrix_world=np.eye(4): Camera(matrix_world=matrix_world),
        {"matrix_world": ("vectors", None)},
    )
    table(
        "Camera",
        lambda resolution_percentage=100: Camera(
            resolution_x=64, resolution_y=48, resolution_percentage=resolution_percentage
        ),
        {"resolution_percentage": ("count", None)},
    )
    table("Camera", lambda kind="PERSP": Camera(kind=kind), {"kind": ("choice", None)})
    # Blender allows negative light energy (a light that darkens): only non-numbers are bad.
    table("Light", lambda energy=10.0: Light("POINT", energy), {"energy": ("finite", None)})
    table("Light", lambda kind="POINT": Light(kind, 10.0), {"kind": ("choice", None)})
    table(
        "Light",
        lambda location=(0.0, 0.0, 1.0): Light("POINT", 10.0, location=location),
        {"location": ("vectors", None)},
    )
    # Hand-written cases: arguments of no single kind.
    extra = [
        ("Instance(surface='sphere')", lambda: Instance("sphere"), "surface"),
        ("Instance(surface=None)", lambda: Instance(None), "surface"),
        ("Scene(['sphere'])", lambda: Scene(["sphere"]), "instance"),
        ("Rays(zero direction)", lambda: Rays([[0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]]), "directions"),
        (
            "Rays(t_min=nan)",
            lambda: Rays([[0.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]], t_min=np.nan),
            "t_min",
        ),
        (
            "Rays(t_max='far')",
            lambda: Rays([[0.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]], t_max="far"),
            "t_max",
        ),
        (
            "Rays(t_min=[0, 1] for 1 ray)",
            lambda: Rays([[0.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]], t_min=[0.0, 1.0]),
            "t_min",
        ),
        (
            "Rays(3 origins, 2 directions)",
            lambda: Rays(np.zeros((3, 3)), np.ones((2, 3))),
            "origins",
        ),
        ("intersect(fields=['bogus'])", lambda: Sphere(1.0).intersect(_ray(), ["bogus"]), "fields"),
        ("intersect(fields=3)", lambda: Sphere(1.0).intersect(_ray(), 3), "fields"),
        ("Cone(0, 0)", lambda: Cone(0.0, 0.0), "radius1"),
        ("Supertoroid(minor > major)", lambda: core.Supertoroid(1.0, 2.0), "minor_radius"),
        ("Mobius(half_width > radius)", lambda: Mobius(1.0, 2.0), "half_width"),
        ("KleinBottle(1.0)", lambda: KleinBottle(1.0), "radius"),
        ("Revolution(negative radius)", lambda: Revolution([(-1.0, 0.0), (1.0, 1.0)]), "profile"),
        (
            "SimpleDeform(extent lower > upper)",
            lambda: SimpleDeform("TWIST", "Z", 0.5, (1.0, -1.0)),
            "extent",
        ),
        ("DeformedSurface(Plane(None))", lambda: DeformedSurface(Plane(None), []), "surface"),
        (
            "DeformedSurface(torus of size 1e-60)",
            lambda: DeformedSurface(
                Torus(1e-60, 2.5e-61), [SimpleDeform("TWIST", "X", 0.7, (-1e-60, 1e-60))]
            ),
            "surface",
        ),
        (
            "DeformedSurface(torus of size 1e60)",
            lambda: DeformedSurface(
                Torus(1e60, 2.5e59), [SimpleDeform("TWIST", "X", 0.7, (-1e60, 1e60))]
            ),
            "surface",
        ),
        (
            "SimpleDeform(bend of 1e4 rad)",
            lambda: SimpleDeform("BEND", "Z", 1e4, (-1.0, 1.0)),
            "factor",
        ),
        (
            "SimpleDeform(twist of 3.4e38 rad)",
            lambda: SimpleDeform("TWIST", "Z", 3.4e38, (-1.0, 1.0)),
            "factor",
        ),
        ("ImplicitFormula('sinn(x)')", lambda: core.ImplicitFormula("sinn(x)"), "sinn"),
        (
            "ImplicitFormula('__import__(\"os\")')",
            lambda: core.ImplicitFormula('__import__("os")'),
            "column",
        ),
        (
            "ImplicitFormula(bounds reversed)",
            lambda: core.ImplicitFormula("x", bounds=((1.0, 1.0, 1.0), (-1.0, -1.0, -1.0))),
            "bounds",
        ),
        ("ImplicitFormula(bounds=None)", lambda: core.ImplicitFormula("x", bounds="box"), "bounds"),
        ("ImplicitFormula(variable u)", lambda: core.ImplicitFormula("u + x"), "u"),
        (
            "DeformedSurface(method='bogus')",
            lambda: DeformedSurface(Sphere(1.0), [], method="bogus"),
            "method",
        ),
        ("Quadric(A=0, b=0)", lambda: Quadric(np.zeros((3, 3))), "A"),
        ("Quadric(A=2x2)", lambda: Quadric(np.eye(2)), "A"),
        ("Quadric.from_kind('BOGUS')", lambda: Quadric.from_kind("BOGUS"), "kind"),
        (
            "Quadric.from_kind(semi-axis 1e-200)",
            lambda: Quadric.from_kind("ELLIPSOID", (1e-200, 1.0, 1.0), clip_box=None),
            "semi_axes",
        ),
        (
            "ParametricSphere(seed_resolution=(0, 4))",
            lambda: ParametricSphere(seed_resolution=(0, 4)),
            "seed_resolution",
        ),
        (
            "ParametricSphere(seed_resolution=(2**20, 2**20))",
            lambda: ParametricSphere(seed_resolution=(2**20, 2**20)),
            "seed_resolution",
        ),
    ]
    cases.extend(BadCase(label, call, named) for label, call, named in extra)
    return cases


def run_bad(case):
    """Outcome of a bad-input case: 'named' (the contract), 'unnamed', 'accepted' or
    'raised <Type>'."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            case.call()
        except ValueError as error:
            return "named" if case.argument in str(error) else "unnamed"
        except Exception as error:  # noqa: BLE001 - the classification itself
            return f"raised {type(error).__name__}"
    return "accepted"


# -- legal extremes --------------------------------------------------------------------------


#: Unit-size surfaces of every family (by their size s), each hit by a +x ray from far left.
def _unit_surfaces():
    return {
        "Sphere": lambda s: Sphere(s),
        "Cylinder": lambda s: Cylinder(s, 2.0 * s),
        "Cone": lambda s: Cone(s, 0.25 * s, 2.0 * s),
        "Torus": lambda s: Torus(s, 0.25 * s),
        "Ellipsoid": lambda s: Quadric.from_kind(
            "ELLIPSOID", (s, 0.75 * s, 0.5 * s), clip_box=None
        ),
        "ParametricSphere": lambda s: ParametricSphere(s),
        "ParametricTorus": lambda s: ParametricTorus(s, 0.25 * s),
        "ParametricCylinder": lambda s: ParametricCylinder(s, 2.0 * s),
        "Box": lambda s: core.Box((s, 0.75 * s, 0.5 * s)),
        "Partial sphere": lambda s: core.Partial(Sphere(s), 1.5 * np.pi, (-0.8 * s, 0.8 * s)),
    }


SIZES = (1e-170, 1e-100, 1.0, 1e100, 1e150)

#: Sizes each surface is tried at, where not ``SIZES``: an ellipsoid of semi-axis 1e-170 has
#: coefficients 1/a² beyond float64 (``Quadric.from_kind`` refuses it by name, a bad-input
#: case). Blender's Simple Deform is not scale-invariant — it divides by at least FLT_EPSILON of
#: extent and leaves a bend of curvature below 1e-6 straight — so a deformed surface its
#: deformation changes (a torus twisted about X, or bent) is compared with its unit-size twin
#: only where Blender's rules scale; its own extreme sizes (1e-50 to 1e50, refused by name
#: outside) are tested in tests/core/deformed/test_extremes.py. A sphere twisted about an axis
#: through its centre is the sphere itself and keeps the sphere's range. A parametric formula
#: is not rescaled (its values are the user's own): it is tried at 1e-20 to 1e20; at 1e±100 the
#: squares of its normals leave float64 (a limit stated in ``ParametricFormula``'s docstring).
SURFACE_SIZES = {
    "Ellipsoid": (1e-100, 1.0, 1e100, 1e150),
    "Twisted torus": (1e-4, 1.0, 1e4),
    "ImplicitFormula sphere": (1e-100, 1.0, 1e100),
    "ParametricFormula sphere": (1e-20, 1.0, 1e20),
    "Bent torus": (1e-4, 1.0, 1e4),
}

#: Ray kinds: (label, origin distance in sizes, direction length); the distance and length are
#: clamped so that o and t stay finite floats.
RAY_KINDS = (
    ("near", 3.0, 1.0),
    ("far", 1e200, 1.0),
    ("tiny d", 3.0, 1e-200),
    ("huge d", 3.0, 1e200),
    ("miss", 3.0, 1.0),
)


@dataclass
class ExtremeCase:
    label: str
    surface: Callable  # () -> Surface at the case's size
    rays: Callable  # () -> Rays
    reference: Callable  # () -> (hit, point, normal) scaled back to the case's size


def _ray_pair(size, kind, offset=(0.01, 0.02)):
    """Origins, direction of one ray of ``kind`` toward a surface of ``size`` along +x, and the
    same ray at unit size (the reference's)."""
    label, distance, length = kind
    y, z = offset if label != "miss" else (3.0, 3.0)
    distance = min(distance * size, 1e300) / size
    origin = np.array([-distance * size, y * size, z * size])
    unit_origin = np.array([-3.0 if distance < 1e3 else -distance, y, z])
    return origin, np.array([length, 0.0, 0.0]), unit_origin


def _reference(build, unit_origin):
    hits = build(1.0).intersect(_ray(unit_origin, (1.0, 0.0, 0.0)))
    return bool(hits.hit[0]), hits.point[0], hits.normal[0], hits.error[0]


def extreme_cases():
    """Every legal-extreme case (``ExtremeCase``)."""
    cases = []
    surfaces = _unit_surfaces()
    surfaces["BezierPatch(x)"] = lambda s: Instance(BezierPatch(_patch() * s), _x_facing())
    surfaces["Plane(x)"] = lambda s: Instance(Plane(2.0 * s), _x_facing())
    surfaces["Twisted sphere"] = lambda s: DeformedSurface(
        Sphere(s), [SimpleDeform("TWIST", "X", 0.7, (-s, s))]
    )
    surfaces["ImplicitFormula sphere"] = lambda s: core.ImplicitFormula(
        "x^2 + y^2 + z^2 - r^2", bounds=((-2 * s,) * 3, (2 * s,) * 3), parameters={"r": s}
    )
    surfaces["ParametricFormula sphere"] = lambda s: core.ParametricFormula(
        ("r*sin(pi*v)*cos(2*pi*u)", "r*sin(pi*v)*sin(2*pi*u)", "-r*cos(pi*v)"),
        domain=((0.0, 1.0), (0.0, 1.0)),
        parameters={"r": s},
        periodic_u=True,
    )
    surfaces["Twisted torus"] = lambda s: DeformedSurface(
        Torus(s, 0.25 * s), [SimpleDeform("TWIST", "X", 0.7, (-1.25 * s, 1.25 * s))]
    )
    surfaces["Bent torus"] = lambda s: DeformedSurface(
        Torus(s, 0.25 * s), [SimpleDeform("BEND", "Y", 0.5, (-0.25 * s, 0.25 * s))]
    )
    for name, build in surfaces.items():
        for size in SURFACE_SIZES.get(name, SIZES):
            for kind in RAY_KINDS:
                origin, direction, unit_origin = _ray_pair(size, kind)
                # A hit whose t is beyond float64 (3e150 sizes along a 1e-200 direction) or
                # below its normal range can only be an honest miss.
                with np.errstate(over="ignore", under="ignore"):
                    t_size = abs(origin[0]) / direction[0]
                representable = bool(np.finfo(float).tiny < t_size < np.finfo(float).max)
                cases.append(
                    ExtremeCase(
                        f"{name} size {size:g}, {kind[0]} ray",
                        lambda build=build, size=size: build(size),
                        lambda o=origin, d=direction: _ray(o, d),
                        lambda build=build, u=unit_origin, size=size, r=representable: (
                            _scaled_reference(_reference(build, u), size, r)
                        ),
                    )
                )
    # Placements at the float limits: a unit sphere scaled, or translated to 1e308.
    for scale in (1e300, 1e154, 1e-154, 1e-300):
        cases.append(
            ExtremeCase(
                f"Instance(Sphere(1), scale {scale:g})",
                lambda scale=scale: Instance(Sphere(1.0), np.diag([scale, scale, scale, 1.0])),
                lambda scale=scale: _ray(
                    (-3.0 * scale, 0.01 * scale, 0.02 * scale), (1.0, 0.0, 0.0)
                ),
                lambda scale=scale: _scaled_reference(
                    _reference(lambda s: Sphere(s), (-3.0, 0.01, 0.02)), scale
                ),
            )
        )
        cases.append(
            ExtremeCase(
                f"Scene of Instance(Sphere(1), scale {scale:g})",
                lambda scale=scale: Scene(
                    [Instance(Sphere(1.0), np.diag([scale, scale, scale, 1.0]))]
                ),
                lambda scale=scale: _ray(
                    (-3.0 * scale, 0.01 * scale, 0.02 * scale), (1.0, 0.0, 0.0)
                ),
                lambda scale=scale: _scaled_reference(
                    _reference(lambda s: Sphere(s), (-3.0, 0.01, 0.02)), scale
                ),
            )
        )
    for shift in (1e15, 1e100, 1e308):
        placement = np.eye(4)
        placement[0, 3] = shift
        cases.append(
            ExtremeCase(
                f"Instance(Sphere(1), translated {shift:g})",
                lambda m=placement: Instance(Sphere(1.0), m),
                lambda shift=shift: _ray((shift, 0.01, -5.0), (0.0, 0.0, 1.0)),
                lambda shift=shift: _shifted_reference(shift),
            )
        )
    return cases


def _x_facing():
    """world_from_local turning local +z (a plane's normal) into world −x, placed at x = 0."""
    return np.array(
        [[0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    )


def _scaled_reference(reference, size, representable=True):
    hit, point, normal, error = reference
    return hit and representable, point * size, normal, error * size


def _shifted_reference(shift):
    hits = Sphere(1.0).intersect(_ray((0.0, 0.01, -5.0), (0.0, 0.0, 1.0)))
    point = hits.point[0] + np.array([shift, 0.0, 0.0])
    return bool(hits.hit[0]), point, hits.normal[0], hits.error[0] + np.spacing(shift)


def run_extreme(case):
    """Outcome of a legal-extreme case: 'correct', 'honest miss', or what went wrong."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            surface = case.surface()
            rays = case.rays()
            hits = surface.intersect(rays)
            t_only = surface.nearest_t(rays)
            blocked = surface.occluded(rays)
        except Exception as error:  # noqa: BLE001 - the classification itself
            return f"raised {type(error).__name__}: {error}"
    hit, point, normal, error = case.reference()
    if not hits.hit[0]:
        if hit:
            return "false miss"
        return "honest miss" if not blocked[0] and np.isinf(t_only[0]) else "queries disagree"
    if not hit:
        return "false hit"
    if not (t_only[0] == hits.t[0] and blocked[0]):
        return "queries disagree"
    if not (
        np.isfinite(hits.normal[0]).all()
        and np.isfinite(hits.point[0]).all()
        and np.isfinite(hits.error[0])
    ):
        return "non-finite geometry"
    if abs(np.linalg.norm(hits.normal[0]) - 1.0) > 1e-12:
        return "normal not unit"
    # The point: within both bounds (ours and the reference's) plus the rounding of scaling
    # the inputs by a power of ten (relative 2⁻⁵² of the point's size).
    allowed = (hits.error[0] + error + 8.0 * np.finfo(float).eps * np.abs(point).max()) * 1.001
    if np.abs(hits.point[0] - point).max() > allowed:
        return f"point off by {np.abs(hits.point[0] - point).max():.3g} > bound {allowed:.3g}"
    if angles_rad(hits.normal[0], normal) > 1e-6:
        return "normal off"
    # t: o + t·d is the point, to the rounding of t (evaluated exactly in rationals).
    from fractions import Fraction

    o, d = rays.origins[0], rays.directions[0]
    exact = [
        Fraction(float(a)) + Fraction(float(hits.t[0])) * Fraction(float(b))
        for a, b in zip(o, d, strict=True)
    ]
    slack = float(np.spacing(hits.t[0])) * np.abs(d).max() + allowed
    if (
        max(abs(float(e - Fraction(float(p)))) for e, p in zip(exact, hits.point[0], strict=True))
        > slack
    ):
        return "t inconsistent with point"
    return "correct"


#: Outcomes that meet the contract.
BAD_CONTRACT = ("named",)
EXTREME_CONTRACT = ("correct", "honest miss")


def summary():
    """(tried, {outcome: count}) for both kinds of case, and the failing labels."""
    counts, failing = {"bad": {}, "extreme": {}}, []
    for case in bad_cases():
        outcome = run_bad(case)
        counts["bad"][outcome] = counts["bad"].get(outcome, 0) + 1
        if outcome not in BAD_CONTRACT:
            failing.append((case.label, outcome))
    for case in extreme_cases():
        outcome = run_extreme(case)
        key = outcome.split(":")[0] if outcome.startswith("raised") else outcome
        key = "point off" if key.startswith("point off") else key
        counts["extreme"][key] = counts["extreme"].get(key, 0) + 1
        if outcome not in EXTREME_CONTRACT:
            failing.append((case.label, outcome))
    return counts, failing


__all__ = ["bad_cases", "extreme_cases", "run_bad", "run_extreme", "summary"]
