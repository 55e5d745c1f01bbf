"""``Formula``: one parsed formula with its parameter values and its evaluation modes."""

from __future__ import annotations

import math
import numbers
import types
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from . import evaluate, interval_derivatives, intervals
from .syntax import Node, Variable, check_name, parse_tree, postorder


class Enclosure(NamedTuple):
    """An enclosure of F over boxes.

    Every non-NaN value of F at a point of a box lies in [lo, hi]. All three fields have the
    boxes' broadcast shape S.

    Attributes
    ----------
    lo, hi : (*S,) float
        Bounds of F over each box; NaN where F is NaN at every point of the box.
    undefined : (*S,) bool
        True where F may be NaN somewhere in the box.
    """

    lo: np.ndarray
    hi: np.ndarray
    undefined: np.ndarray


class GradientEnclosure(NamedTuple):
    """An enclosure of F and of its first partials over boxes.

    Attributes
    ----------
    value : Enclosure
        The enclosure of F.
    lo, hi : (*S, n) float
        Bounds of ∂F/∂(variable i), in the last axis, at every point of the box where it
        exists, as a mean-value bound (±inf across a possible jump of F in the box).
    """

    value: Enclosure
    lo: np.ndarray
    hi: np.ndarray


def _check_parameter(name, value):
    check_name(name, "parameter name")
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not math.isfinite(float(value))
    ):
        raise ValueError(f"parameters[{name!r}] must be a finite real number, got {value!r}")
    return float(value)


def _as_float_array(value, what):
    array = np.asarray(value)
    if array.dtype.kind not in "biuf":
        raise ValueError(f"{what} must be real numbers, got dtype {array.dtype}")
    return array.astype(np.float64, copy=False)


class Formula:
    """A parsed formula F(variables; parameters) with values, derivatives and intervals.

    Build one with :func:`parse`. A Formula is immutable: :meth:`with_parameters` returns a new
    one sharing the same evaluation tree, so animating a parameter never re-parses the text.

    Attributes
    ----------
    text : str
        The formula as written.
    variables : tuple of str
        The variable names, in the order every method takes its arrays.
    parameters : Mapping of str to float
        Read-only parameter values.
    node_count : int
        Number of nodes in the evaluation tree.
    uses : frozenset of str
        The variables the formula actually uses.
    tree : Node
        The root of the immutable evaluation tree (``core.formula.syntax`` nodes).
    """

    __slots__ = ("text", "variables", "parameters", "node_count", "uses", "tree", "_program")

    def __init__(
        self,
        text: str,
        tree: Node,
        node_count: int,
        variables: tuple[str, ...],
        parameters: Mapping[str, float],
    ) -> None:
        object.__setattr__(self, "text", text)
        object.__setattr__(self, "tree", tree)
        object.__setattr__(self, "node_count", node_count)
        object.__setattr__(self, "variables", tuple(variables))
        object.__setattr__(self, "parameters", types.MappingProxyType(dict(parameters)))
        program = tuple(postorder(tree))
        object.__setattr__(self, "_program", program)
        object.__setattr__(
            self, "uses", frozenset(node.name for node in program if isinstance(node, Variable))
        )

    def __setattr__(self, name, value):
        raise AttributeError("Formula is immutable; use with_parameters")

    def __reduce__(self):
        # Pickled for the render's worker processes (core.render.workers): the parsed tree and
        # the parameters as a plain dict (a mappingproxy cannot be pickled); __init__ rebuilds
        # the rest. The text is never parsed again.
        return (
            Formula,
            (self.text, self.tree, self.node_count, self.variables, dict(self.parameters)),
        )

    def __repr__(self):
        return (
            f"Formula({self.text!r}, variables={self.variables}, "
            f"parameters={dict(self.parameters)})"
        )

    def with_parameters(self, **values: float) -> Formula:
        """The same formula with some parameter values replaced.

        Parameters
        ----------
        **values : float
            New finite values of existing parameters.

        Returns
        -------
        Formula

        Raises
        ------
        ValueError
            For a name that is not a parameter of this formula, or a non-finite value.
        """
        updated = dict(self.parameters)
        for name, value in values.items():
            if name not in updated:
                raise ValueError(
                    f"parameters: {name!r} is not a parameter of this formula "
                    f"(its parameters are {', '.join(updated) or 'none'})"
                )
            updated[name] = _check_parameter(name, value)
        return Formula(self.text, self.tree, self.node_count, self.variables, updated)

    # --- inputs ----------------------------------------------------------------------------
    def _coordinates(self, coordinates):
        if len(coordinates) != len(self.variables):
            raise ValueError(
                f"expected {len(self.variables)} coordinate arrays "
                f"({', '.join(self.variables)}), got {len(coordinates)}"
            )
        arrays = [
            _as_float_array(c, name) for c, name in zip(coordinates, self.variables, strict=True)
        ]
        try:
            shape = np.broadcast_shapes(*[a.shape for a in arrays])
        except ValueError:
            raise ValueError(
                "coordinate arrays "
                + ", ".join(
                    f"{name} {a.shape}" for name, a in zip(self.variables, arrays, strict=True)
                )
                + " do not broadcast together"
            ) from None
        return [np.broadcast_to(a, shape) for a in arrays], shape

    def _boxes(self, boxes):
        if len(boxes) != len(self.variables):
            raise ValueError(
                f"expected {len(self.variables)} (lo, hi) boxes "
                f"({', '.join(self.variables)}), got {len(boxes)}"
            )
        arrays = []
        for box, name in zip(boxes, self.variables, strict=True):
            if len(box) != 2:
                raise ValueError(f"the box of {name} must be a (lo, hi) pair")
            arrays.append(_as_float_array(box[0], f"{name} lo"))
            arrays.append(_as_float_array(box[1], f"{name} hi"))
        try:
            shape = np.broadcast_shapes(*[a.shape for a in arrays])
        except ValueError:
            raise ValueError("box bounds do not broadcast together") from None
        arrays = [np.broadcast_to(a, shape) for a in arrays]
        pairs = []
        for i, name in enumerate(self.variables):
            lo, hi = arrays[2 * i], arrays[2 * i + 1]
            bad = np.isnan(lo) | np.isnan(hi) | (lo > hi) | (lo == np.inf) | (hi == -np.inf)
            if bad.any():
                rows = np.argwhere(bad)[:5].tolist()
                raise ValueError(
                    f"the box of {name} must have lo <= hi, no NaN, and contain "
                    f"a real number; bad at index {rows}"
                )
            pairs.append((lo, hi))
        return pairs, shape

    # --- evaluation modes ------------------------------------------------------------------
    def values(self, *coordinates: ArrayLike) -> np.ndarray:
        """F at points.

        Parameters
        ----------
        *coordinates : array_like
            One array per variable (``variables`` order), broadcasting to a shape S.

        Returns
        -------
        values : (*S,) float64 ndarray
            NaN where F is undefined ("no surface here"); ±inf where it overflows.
        """
        arrays, shape = self._coordinates(coordinates)
        out = evaluate.values(self._program, arrays, self.parameters)
        if (
            isinstance(out, np.ndarray)
            and out.shape == shape
            and out.dtype == np.float64
            and out.flags.owndata
            and not any(out is a for a in arrays)
        ):
            return out  # a fresh result array: no copy needed
        return np.array(np.broadcast_to(out, shape), dtype=np.float64)

    __call__ = values

    def gradient(self, *coordinates: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """F and its exact first partials at points (forward-mode derivatives).

        Parameters
        ----------
        *coordinates : array_like
            One array per variable, broadcasting to a shape S.

        Returns
        -------
        values : (*S,) float64 ndarray
        gradient : (*S, n) float64 ndarray
            ∂F/∂(variable i) in the last axis; NaN wherever the value is NaN.
        """
        values, gradient, _ = self._jets(coordinates, 1)
        return values, gradient

    def hessian(self, *coordinates: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """F with its exact first and second partials at points.

        Parameters
        ----------
        *coordinates : array_like
            One array per variable, broadcasting to a shape S.

        Returns
        -------
        values : (*S,) float64 ndarray
        gradient : (*S, n) float64 ndarray
        hessian : (*S, n, n) float64 ndarray
            Symmetric second partials ∂²F/∂i∂j; NaN wherever the value is NaN.
        """
        return self._jets(coordinates, 2)

    def _jets(self, coordinates, order):
        arrays, shape = self._coordinates(coordinates)
        n = len(arrays)
        jet = evaluate.jets(self._program, arrays, self.parameters, order)
        values = np.array(np.broadcast_to(jet.v, shape), dtype=np.float64)
        undefined = np.isnan(values)
        gradient = np.zeros(shape + (n,))
        for i, partial in (jet.d or {}).items():
            gradient[..., i] = partial
        gradient[undefined] = np.nan
        hessian = None
        if order >= 2:
            hessian = np.zeros(shape + (n, n))
            for (i, j), partial in (jet.h or {}).items():
                hessian[..., i, j] = partial
            hessian[undefined] = np.nan
        return values, gradient, hessian

    def interval(self, *boxes: tuple[ArrayLike, ArrayLike]) -> Enclosure:
        """A guaranteed enclosure of F over boxes (interval arithmetic, outward rounded).

        Parameters
        ----------
        *boxes : (array_like, array_like)
            Per variable a ``(lo, hi)`` pair; all bounds broadcast to a shape S. Each must
            have lo ≤ hi and contain a real number (infinite extents are allowed).

        Returns
        -------
        Enclosure
            ``lo``, ``hi`` : (*S,) float64 — every non-NaN value of F over the box, exact or as
            :meth:`values` computes it, lies in [lo, hi]; NaN where F is NaN throughout.
            ``undefined`` : (*S,) bool — F may be NaN somewhere in the box.
        """
        pairs, shape = self._boxes(boxes)
        result = intervals.intervals(self._program, pairs, self.parameters)
        lo = np.array(np.broadcast_to(result.lo, shape), dtype=np.float64)
        hi = np.array(np.broadcast_to(result.hi, shape), dtype=np.float64)
        undefined = np.array(np.broadcast_to(result.undefined, shape), dtype=bool)
        return Enclosure(lo, hi, undefined | np.isnan(lo))

    def interval_gradient(self, *boxes: tuple[ArrayLike, ArrayLike]) -> GradientEnclosure:
        """Guaranteed enclosures of F and of its first partials over boxes.

        Parameters
        ----------
        *boxes : (array_like, array_like)
            Per variable a ``(lo, hi)`` pair, as for :meth:`interval`.

        Returns
        -------
        GradientEnclosure
            ``value`` : the Enclosure of F (as :meth:`interval` gives it).
            ``lo``, ``hi`` : (*S, n) float64 — for any two points p, q of a box where F is
            defined, F(p) − F(q) ∈ Σᵢ (pᵢ − qᵢ)·[lo_i, hi_i]; every existing partial at a
            point of the box lies in [lo_i, hi_i]. Where the box may hold a jump of F (floor,
            ceil, sign, mod, the cut of atan2, a switch of select) the bounds are ±inf.
        """
        pairs, shape = self._boxes(boxes)
        n = len(pairs)
        jet = interval_derivatives.interval_jets(self._program, pairs, self.parameters)
        value = jet.v
        lo = np.array(np.broadcast_to(value.lo, shape), dtype=np.float64)
        hi = np.array(np.broadcast_to(value.hi, shape), dtype=np.float64)
        undefined = np.array(np.broadcast_to(value.undefined, shape), dtype=bool)
        grad_lo, grad_hi = np.zeros(shape + (n,)), np.zeros(shape + (n,))
        for i, partial in jet.d.items():
            p_lo = np.broadcast_to(partial.lo, shape)
            p_hi = np.broadcast_to(partial.hi, shape)
            # An empty partial where F has values (a fractional power at a negative base
            # that is defined only at integers) bounds nothing: take the whole line.
            grad_lo[..., i] = np.where(np.isnan(p_lo), -np.inf, p_lo)
            grad_hi[..., i] = np.where(np.isnan(p_hi), np.inf, p_hi)
        return GradientEnclosure(Enclosure(lo, hi, undefined | np.isnan(lo)), grad_lo, grad_hi)


def parse(
    text: str,
    variables: Sequence[str] = ("x", "y", "z"),
    parameters: Mapping[str, float] | None = None,
) -> Formula:
    """Parse a formula of the given variables and parameters.

    Parameters
    ----------
    text : str
        The formula (see ``core.formula`` for the language).
    variables : sequence of str
        The family's variable names in the order the evaluation methods take them:
        ``("x", "y", "z")`` for implicit F, ``("u", "v")`` for parametric P.
    parameters : Mapping of str to float, optional
        Named parameters in scope and their finite values.

    Returns
    -------
    Formula

    Raises
    ------
    FormulaError
        For a text outside the language or its limits, with the 0-based ``position``.
    ValueError
        For a bad variable or parameter name or value (naming the argument).
    """
    variables = tuple(variables)
    for i, name in enumerate(variables):
        check_name(name, f"variables[{i}]")
    if len(set(variables)) != len(variables):
        raise ValueError(f"variables must be distinct, got {variables}")
    checked = {}
    for name, value in dict(parameters or {}).items():
        checked[name] = _check_parameter(name, value)
        if name in variables:
            raise ValueError(f"parameters[{name!r}] has the name of a variable")
    tree, node_count = parse_tree(text, variables, checked)
    return Formula(text, tree, node_count, variables, checked)
