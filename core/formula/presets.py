"""Named example formulas: the classic implicit and parametric surfaces users ask for first.

Each :class:`Preset` is plain data — formula text, box or (u, v) domain, parameter values and
seam flags — and :meth:`Preset.surface` builds the core surface from it through the formula
language like any text a user types (nothing here is code the formula language does not check).
The add-on's Formula menu and ``scripts/report_formulas.py`` both read :data:`PRESETS`.

Sources of the formulas (the shapes are classical; the texts are written for this language):

* heart — Taubin's heart surface, (x² + 9/4 y² + z² − 1)³ − x² z³ − 9/80 y² z³ = 0.
* Barth sextic — W. Barth (1996), 65 nodes: 4(φ²x² − y²)(φ²y² − z²)(φ²z² − x²)
  − (1 + 2φ)(x² + y² + z² − 1)² = 0 with the golden ratio φ, shown inside a sphere-sized box.
* gyroid — Schoen's triply periodic minimal surface, sin x cos y + sin y cos z + sin z cos x = 0.
* tanglecube — x⁴ − 5x² + y⁴ − 5y² + z⁴ − 5z² + 11.8 = 0.
* Chmutov — T₆(x) + T₆(y) + T₆(z) = 0 with the Chebyshev polynomial T₆ (S. Chmutov's
  many-noded surfaces).
* genus 2 — a tube of radius ~ρ around the figure-eight curve x²(1 − x²) = y², z = 0.
* Enneper, Dini, seashell, breather — the formulas of Wolfram MathWorld's entries of those names;
  Boy's surface in Apéry's parametrisation (as in Wikipedia's "Boy's surface"); the figure-8
  Klein bottle as ``core.parametric.KleinBottle``.
* torus knot — a tube around the (p, q) torus knot, framed by the torus normal at the knot and
  the tangent of the torus perpendicular to the knot (both exact, so the tube never twists).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType

from .implicit import ImplicitFormula
from .parametric import ParametricFormula

IMPLICIT = "IMPLICIT"
PARAMETRIC = "PARAMETRIC"


@dataclass(frozen=True)
class Preset:
    """One named example surface.

    Attributes
    ----------
    name : str
        Identifier (upper case, used by the add-on's enum).
    label : str
        Name shown in menus.
    kind : str
        :data:`IMPLICIT` (``formulas`` holds F) or :data:`PARAMETRIC` (fx, fy, fz).
    formulas : tuple of str
        One text for an implicit preset, three for a parametric one.
    region : ((3,), (3,)) or ((2,), (2,)) tuple of float
        The box ``(lo, hi)`` of an implicit preset, the ``((u0, u1), (v0, v1))`` domain of a
        parametric one.
    parameters : Mapping of str to float
        Named parameters and their default values.
    periodic : (bool, bool)
        Seam flags (u, v) of a parametric preset.
    description : str
        One line for tooltips and the report.
    """

    name: str
    label: str
    kind: str
    formulas: tuple
    region: tuple
    parameters: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))
    periodic: tuple = (False, False)
    description: str = ""

    def surface(self, **parameters: float) -> ImplicitFormula | ParametricFormula:
        """The core surface, with some parameter values replaced.

        Returns
        -------
        ImplicitFormula or ParametricFormula
        """
        values = {**self.parameters, **parameters}
        if self.kind == IMPLICIT:
            return ImplicitFormula(self.formulas[0], bounds=self.region, parameters=values)
        return ParametricFormula(
            self.formulas,
            domain=self.region,
            parameters=values,
            periodic_u=self.periodic[0],
            periodic_v=self.periodic[1],
        )


def _preset(
    name, label, kind, formulas, region, parameters=None, periodic=(False, False), description=""
):
    formulas = (formulas,) if isinstance(formulas, str) else tuple(formulas)
    return Preset(
        name,
        label,
        kind,
        formulas,
        region,
        MappingProxyType(dict(parameters or {})),
        tuple(periodic),
        description,
    )


_PI = 3.141592653589793
_TAU = 2.0 * _PI

# The Chebyshev polynomial T6(s) = 32 s^6 - 48 s^4 + 18 s^2 - 1, written once per axis.
_T6 = "(32*{s}^6 - 48*{s}^4 + 18*{s}^2 - 1)"

# -- the torus knot tube, written out (the language has no local names) -------------------------
# c(u) = ((R + r cos qu) cos pu, (R + r cos qu) sin pu, r sin qu) lies on the torus (R, r);
# e_r is the torus normal there, e_phi and e_theta its two tangents, and the knot's tangent is
# A e_phi + C e_theta with A = p (R + r cos qu), C = q r. So b = (C e_phi - A e_theta) / L,
# L = |(A, C)|, is the unit vector perpendicular to both, and the tube is c + rho (cos v e_r +
# sin v b).
_A = "(p*(R + r*cos(q*u)))"
_C = "(q*r)"
_L = f"sqrt({_A}^2 + {_C}^2)"
_KNOT = (
    f"(R + r*cos(q*u))*cos(p*u) + rho*(cos(v)*cos(q*u)*cos(p*u)"
    f" + sin(v)*(-{_C}*sin(p*u) + {_A}*sin(q*u)*cos(p*u))/{_L})",
    f"(R + r*cos(q*u))*sin(p*u) + rho*(cos(v)*cos(q*u)*sin(p*u)"
    f" + sin(v)*({_C}*cos(p*u) + {_A}*sin(q*u)*sin(p*u))/{_L})",
    f"r*sin(q*u) + rho*(cos(v)*sin(q*u) - sin(v)*{_A}*cos(q*u)/{_L})",
)

# -- the breather (MathWorld), with w = sqrt(1 - a^2) written out -------------------------------
_W = "sqrt(1 - a^2)"
_DEN = f"(a*(({_W}*cosh(a*u))^2 + (a*sin({_W}*v))^2))"
_BREATHER = (
    f"-u + 2*(1 - a^2)*cosh(a*u)*sinh(a*u)/{_DEN}",
    f"2*{_W}*cosh(a*u)*(-{_W}*cos(v)*cos({_W}*v) - sin(v)*sin({_W}*v))/{_DEN}",
    f"2*{_W}*cosh(a*u)*(-{_W}*sin(v)*cos({_W}*v) + cos(v)*sin({_W}*v))/{_DEN}",
)

# -- Boy's surface (Apéry's parametrisation) ---------------------------------------------------
_BOY_DEN = "(2 - sqrt(2)*sin(3*u)*sin(2*v))"
_BOY = (
    f"(sqrt(2)*cos(v)^2*cos(2*u) + cos(u)*sin(2*v))/{_BOY_DEN}",
    f"(sqrt(2)*cos(v)^2*sin(2*u) - sin(u)*sin(2*v))/{_BOY_DEN}",
    f"3*cos(v)^2/{_BOY_DEN}",
)

_ALL = (
    # implicit: F(x, y, z) = 0 inside the box, F < 0 inside
    _preset(
        "HEART",
        "Heart",
        IMPLICIT,
        "(x^2 + 9/4*y^2 + z^2 - 1)^3 - x^2*z^3 - 9/80*y^2*z^3",
        ((-1.3, -0.9, -1.3), (1.3, 0.9, 1.4)),
        description="Taubin's heart, a sextic with two cusps",
    ),
    _preset(
        "BARTH_SEXTIC",
        "Barth Sextic",
        IMPLICIT,
        "4*(phi^2*x^2 - y^2)*(phi^2*y^2 - z^2)*(phi^2*z^2 - x^2)"
        " - (1 + 2*phi)*(x^2 + y^2 + z^2 - w^2)^2",
        ((-1.8, -1.8, -1.8), (1.8, 1.8, 1.8)),
        {"phi": 1.618033988749895, "w": 1.0},
        description="Barth's sextic with 65 double points (w = 1), cut by its box",
    ),
    _preset(
        "GYROID",
        "Gyroid",
        IMPLICIT,
        "sin(k*x)*cos(k*y) + sin(k*y)*cos(k*z) + sin(k*z)*cos(k*x) - level",
        ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0)),
        {"k": _PI, "level": 0.0},
        description="Schoen's gyroid, one period per unit of 2/k·π, in a box",
    ),
    _preset(
        "TANGLECUBE",
        "Tanglecube",
        IMPLICIT,
        "x^4 - 5*x^2 + y^4 - 5*y^2 + z^4 - 5*z^2 + c",
        ((-2.6, -2.6, -2.6), (2.6, 2.6, 2.6)),
        {"c": 11.8},
        description="A quartic of genus 5: a cube with tubes",
    ),
    _preset(
        "CHMUTOV",
        "Chmutov Sextic",
        IMPLICIT,
        " + ".join(_T6.format(s=s) for s in "xyz") + " + c",
        ((-1.05, -1.05, -1.05), (1.05, 1.05, 1.05)),
        {"c": 0.0},
        description="T6(x) + T6(y) + T6(z) = 0, a Chebyshev surface with many nodes",
    ),
    _preset(
        "GENUS2",
        "Genus 2",
        IMPLICIT,
        "(x^2*(1 - x^2) - y^2)^2 + z^2 - rho^2",
        ((-1.2, -0.7, -0.3), (1.2, 0.7, 0.3)),
        {"rho": 0.1},
        description="A tube around a figure-eight: a closed surface with two holes",
    ),
    # parametric: P(u, v) over the domain
    _preset(
        "ENNEPER",
        "Enneper",
        PARAMETRIC,
        ("u - u^3/3 + u*v^2", "v - v^3/3 + v*u^2", "u^2 - v^2"),
        ((-1.5, 1.5), (-1.5, 1.5)),
        description="Enneper's minimal surface, which passes through itself",
    ),
    _preset(
        "DINI",
        "Dini",
        PARAMETRIC,
        ("a*cos(u)*sin(v)", "a*sin(u)*sin(v)", "a*(cos(v) + log(tan(v/2))) + b*u"),
        ((0.0, 4.0 * _PI), (0.1, 2.0)),
        {"a": 1.0, "b": 0.2},
        description="Dini's twisted pseudosphere of constant negative curvature",
    ),
    _preset(
        "BOY",
        "Boy's Surface",
        PARAMETRIC,
        _BOY,
        ((0.0, _PI), (0.0, _PI)),
        description="An immersion of the projective plane (Apéry's parametrisation)",
    ),
    _preset(
        "BREATHER",
        "Breather",
        PARAMETRIC,
        _BREATHER,
        ((-13.2, 13.2), (-37.4, 37.4)),
        {"a": 0.4},
        description="The sine-Gordon breather of constant negative curvature",
    ),
    _preset(
        "SEASHELL",
        "Seashell",
        PARAMETRIC,
        (
            "2*(1 - exp(v/(6*pi)))*cos(v)*cos(u/2)^2",
            "2*(-1 + exp(v/(6*pi)))*sin(v)*cos(u/2)^2",
            "1 - exp(v/(3*pi)) - sin(u) + exp(v/(6*pi))*sin(u)",
        ),
        ((0.0, _TAU), (0.0, 6.0 * _PI)),
        description="A logarithmic spiral shell",
    ),
    _preset(
        "KLEIN_FIGURE8",
        "Figure-8 Klein Bottle",
        PARAMETRIC,
        (
            "(R + cos(u/2)*sin(v) - sin(u/2)*sin(2*v))*cos(u)",
            "(R + cos(u/2)*sin(v) - sin(u/2)*sin(2*v))*sin(u)",
            "sin(u/2)*sin(v) + cos(u/2)*sin(2*v)",
        ),
        ((0.0, _TAU), (0.0, _TAU)),
        {"R": 2.0},
        periodic=(True, True),
        description="The figure-8 immersion of the Klein bottle",
    ),
    _preset(
        "TORUS_KNOT",
        "Torus Knot",
        PARAMETRIC,
        _KNOT,
        ((0.0, _TAU), (0.0, _TAU)),
        {"R": 1.0, "r": 0.4, "rho": 0.12, "p": 2.0, "q": 3.0},
        periodic=(True, True),
        description="A tube around the (p, q) torus knot (a trefoil for 2, 3)",
    ),
)

#: Every preset by name, implicit ones first, in menu order.
PRESETS = MappingProxyType({preset.name: preset for preset in _ALL})


def preset(name):
    """The preset called ``name`` (:data:`PRESETS`), or ValueError listing the names."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(
            f"unknown formula preset {name!r}; expected one of {', '.join(PRESETS)}"
        ) from None
