"""Tolerances live in core/tolerances.py only (issue 14): no small float literal elsewhere."""

import ast
import pathlib

CORE = pathlib.Path(__file__).resolve().parents[2] / "core"

#: Small constants that are data or a standard's number, not accuracy choices: the teapot's
#: control points (Newell's data set) and the sRGB transfer function's threshold (IEC 61966-2-1).
NOT_TOLERANCES = {("parametric/teapot.py", 0.002), ("render/images.py", 0.0031308)}


def small_literals(source):
    """(line, value) of every float literal 0 < |x| < 1e-2 in ``source`` (docstrings aside)."""
    return [
        (node.lineno, node.value)
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.Constant)
        and isinstance(node.value, float)
        and 0.0 < abs(node.value) < 1e-2
    ]


def test_the_scan_sees_an_epsilon():
    assert small_literals(
        "def f(x):\n    '''1e-9 in a docstring is text.'''\n    return x < 1e-9\n"
    ) == [(3, 1e-9)]


def test_core_writes_no_epsilon_outside_tolerances_py():
    found = []
    for path in sorted(CORE.rglob("*.py")):
        name = path.relative_to(CORE).as_posix()
        if name == "tolerances.py":
            continue
        found += [
            f"{name}:{line} {value!r}"
            for line, value in small_literals(path.read_text(encoding="utf-8"))
            if (name, value) not in NOT_TOLERANCES
        ]
    assert found == [], "name these in core/tolerances.py: " + ", ".join(found)
