"""Parsing: precedence, names, limits and errors that name their position."""

import numpy as np
import pytest

from core.formula import FUNCTIONS, FormulaError, limits, parse
from core.formula.syntax import Binary, Call, Negate, Number, tokenize

XYZ = ("x", "y", "z")


def value(text, x=0.5, y=-1.25, z=2.0, **parameters):
    return float(parse(text, XYZ, parameters)(x, y, z))


@pytest.mark.parametrize(
    "text, expected",
    [
        ("-x^2", -(0.5**2)),
        ("-x**2", -(0.5**2)),
        ("2^-z", 0.25),
        ("2^3^2", 512.0),
        ("2**3**2", 512.0),
        ("(2^3)^2", 64.0),
        ("1 - 2 - 3", -4.0),
        ("8 / 4 / 2", 1.0),
        ("2 + 3 * 4", 14.0),
        ("-2^2 + 1", -3.0),
        ("--x", 0.5),
        ("+x", 0.5),
        ("- - -x", -0.5),
        ("2 * -x", -1.0),
        ("x^-1^2", 2.0),  # x^(-(1^2)) = x^-1, as in Python
        ("1e2 + .5 + 5. + 1.5e-1 + 2E+1", 100 + 0.5 + 5 + 0.15 + 20),
        ("pi + e + tau", np.pi + np.e + 2 * np.pi),
        ("min(x, y, z, 0)", -1.25),
        ("max(x, y)", 0.5),
        ("clamp(z, x, 1)", 1.0),
        ("select(x < y, 1, 2)", 2.0),
        ("select(x >= 0.5, 1, 2)", 1.0),
        ("select(x == 0.5, 1, 2)", 1.0),
        ("select(x != 0.5, 1, 2)", 2.0),
        ("select(x <= y + 2, 1, 2)", 1.0),
        ("select(x > y, select(z > 3, 1, 3), 2)", 3.0),
        ("select((x < y), 1, 2)", 2.0),
        ("  x\t+\ny\r", -0.75),
        ("r * x", 1.5),
    ],
)
def test_precedence_and_values_follow_python(text, expected):
    assert value(text, r=3.0) == pytest.approx(expected, rel=1e-15)


def test_float64_never_big_integers():
    assert value("9^9^9") == np.inf
    assert value("10^400") == np.inf
    assert value("-(10^400)") == -np.inf
    assert value("1e400") == np.inf
    assert value("2^1024 - 2^1024") != value("2^1024 - 2^1024")  # inf − inf is NaN
    assert value("1e-400") == 0.0


def test_tree_is_immutable_and_exactness_is_recorded():
    f = parse("x + 0.5 * 0.1", ("x",))
    node = f.tree
    assert isinstance(node, Binary) and node.op == "+"
    with pytest.raises(AttributeError):
        node.op = "-"
    with pytest.raises(AttributeError):
        f.text = "y"
    numbers = [n for n in (node.children[1].children) if isinstance(n, Number)]
    assert [n.exact for n in numbers] == [True, False]
    assert isinstance(parse("-x", ("x",)).tree, Negate)
    assert isinstance(parse("sin(x)", ("x",)).tree, Call)


def test_uv_family_and_parameters():
    f = parse("R*cos(u) + a*v", variables=("u", "v"), parameters={"R": 2.0, "a": 0.5})
    assert f.variables == ("u", "v")
    assert f.uses == {"u", "v"}
    assert float(f(0.0, 2.0)) == 3.0
    g = f.with_parameters(a=1.0)
    assert float(g(0.0, 2.0)) == 4.0 and float(f(0.0, 2.0)) == 3.0
    assert g.tree is f.tree
    with pytest.raises(ValueError, match="'b' is not a parameter"):
        f.with_parameters(b=1.0)
    with pytest.raises(ValueError, match=r"parameters\['a'\] must be a finite"):
        f.with_parameters(a=float("nan"))


@pytest.mark.parametrize(
    "variables, parameters, match",
    [
        (("x", "x"), {}, "distinct"),
        (("x", "_y"), {}, r"variables\[1\]"),
        (("x", "sin"), {}, "function"),
        (("x", "pi"), {}, "constant"),
        (("x", "lambda"), {}, "reserved"),
        (("x", "ｘ"), {}, "ASCII"),
        (("x",), {"x": 1.0}, "name of a variable"),
        (("x",), {"r": float("inf")}, r"parameters\['r'\]"),
        (("x",), {"r": "1"}, r"parameters\['r'\]"),
        (("x",), {"r": True}, r"parameters\['r'\]"),
        (("x",), {"__class__": 1.0}, "parameter name"),
    ],
)
def test_bad_variables_and_parameters_name_the_argument(variables, parameters, match):
    with pytest.raises(ValueError, match=match):
        parse("x", variables, parameters)


@pytest.mark.parametrize(
    "text, position, fragment",
    [
        ("x + y*sinn(z)", 6, "unknown function 'sinn' at column 7; did you mean 'sin'?"),
        ("x + frob(z)", 4, "unknown function 'frob' at column 5; the functions are sin, cos"),
        ("(x + y) * z)", 11, "unexpected ')' at column 12"),
        ("x + q", 4, "unknown name 'q' at column 5; the names are variables x, y, z"),
        ("x + pii", 4, "unknown name 'pii' at column 5; did you mean 'pi'?"),
        ("sin(x, y)", 0, "sin takes 1 argument, got 2 at column 1"),
        ("atan2(x)", 0, "atan2 takes 2 arguments, got 1"),
        ("min(x)", 0, "min takes 2 or more arguments, got 1"),
        ("clamp(x, y)", 0, "clamp takes 3 arguments"),
        ("select(x < 1, 2)", 0, "select takes 3 arguments"),
        ("sin", 0, "function 'sin' must be called at column 1; write sin(...)"),
        ("x(2)", 0, "'x' is not a function"),
        ("2x", 0, "malformed number '2x'"),
        ("2 x", 2, "unexpected name 'x' at column 3; write * for multiplication"),
        ("x (y)", 0, "'x' is not a function at column 1; write * for multiplication"),
        ("(x)(y)", 3, "unexpected '(' at column 4; write * for multiplication"),
        ("1e", 0, "malformed number '1e'"),
        ("1.2.3", 0, "malformed number"),
        ("x +", 3, "formula ends too early at column 4"),
        ("(x + y", 0, "unclosed '(' at column 1"),
        ("sin(x", 3, "unclosed '(' of sin at column 4"),
        ("sin(x y)", 6, "expected ',' or ')' in the arguments of sin, found name 'y'"),
        ("x < y", 2, "a comparison can only be the condition of select(...) at column 3"),
        ("select(x, 1, 2)", 7, "the condition of select must be a comparison at column 8"),
        ("select(x < 1 < 2, 1, 2)", 13, "comparisons cannot be chained at column 14"),
        ("1 + select(x < 1, y < 2, 3)", 20, "a comparison can only be the condition"),
        ("x % 2", 2, "unexpected character '%' at column 3; write mod(a, b)"),
        ("x = 2", 2, "write == to compare"),
        ("x ! y", 2, "write != for 'not equal'"),
        ("x & y", 2, "unexpected character '&'"),
        ("x +* y", 3, "unexpected '*' at column 4"),
        ("", None, "the formula is empty"),
        ("   ", None, "the formula is empty"),
        ("x ^ y ^", 7, "formula ends too early"),
        ("if", 0, "'if' is not part of the formula language at column 1"),
        ("x é", 2, "character 'é' (U+00E9) is not allowed at column 3"),
        ("x\x00", 1, "(U+0000) is not allowed at column 2"),
    ],
)
def test_errors_name_the_position(text, position, fragment):
    with pytest.raises(FormulaError) as caught:
        parse(text, XYZ)
    error = caught.value
    assert isinstance(error, ValueError)
    assert error.position == position
    assert fragment in str(error), str(error)
    if position is not None:
        assert error.column == position + 1
        assert error.text == text


def test_tokens_carry_positions():
    tokens = tokenize("a1 <= 2.5e-3*(b)")
    assert [(t.kind, t.text, t.position) for t in tokens] == [
        ("name", "a1", 0),
        ("operator", "<=", 3),
        ("number", "2.5e-3", 6),
        ("operator", "*", 12),
        ("operator", "(", 13),
        ("name", "b", 14),
        ("operator", ")", 15),
        ("end", "", 16),
    ]


def test_every_table_function_parses_with_its_arity():
    for name, entry in FUNCTIONS.items():
        low, _ = entry.arity
        text = f"{name}({', '.join(['x'] * low)})"
        assert parse(text, ("x",)).node_count == low + 1


def test_limits_accept_up_to_and_refuse_beyond():
    depth = limits.MAX_NESTING_DEPTH
    # Each '(' and each unary sign opens one level below the top expression.
    assert float(parse("(" * (depth - 1) + "x" + ")" * (depth - 1), ("x",))(2.0)) == 2.0
    with pytest.raises(FormulaError, match=f"nests deeper than {depth} levels"):
        parse("(" * depth + "x" + ")" * depth, ("x",))
    assert float(parse("-" * (depth - 1) + "x", ("x",))(2.0)) == -2.0
    with pytest.raises(FormulaError, match="nests deeper"):
        parse("-" * depth + "x", ("x",))
    nodes = limits.MAX_NODE_COUNT
    terms = (nodes + 1) // 2
    chain = parse("+".join(["x"] * terms), ("x",))
    assert chain.node_count == 2 * terms - 1 <= nodes
    assert float(chain(1.0)) == terms  # a left-deep tree of ~4096 nodes, no recursion
    with pytest.raises(FormulaError, match=f"more than {nodes} terms"):
        parse("+".join(["x"] * (terms + 1)), ("x",))
    length = limits.MAX_FORMULA_LENGTH
    parse(" " * (length - 1) + "x", ("x",))
    with pytest.raises(FormulaError, match=f"longer than {length} characters") as caught:
        parse(" " * length + "x", ("x",))
    assert caught.value.position == length


def test_non_str_formulas_are_refused():
    for bad in (b"x", None, 1.0, ["x"]):
        with pytest.raises(FormulaError, match="must be a str"):
            parse(bad, ("x",))


def test_the_package_documentation_examples_run():
    import doctest

    import core.formula

    result = doctest.testmod(core.formula)
    assert result.attempted >= 10 and result.failed == 0
