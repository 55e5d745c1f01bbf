"""The tessellators' growth factors come from core/tolerances.py, not from literals (issue 14).

``tessellate_solid`` and ``tessellate_superquadric`` grew their grids by ``1.05·√(d/t)``
written out, the same 5 % margin as ``TESSELLATION_COUNT_MARGIN``; a literal equal to one of
the named growth factors in a tessellator is such a leak.
"""

import ast
import pathlib

from core import tolerances

TESSELLATION = pathlib.Path(tolerances.__file__).resolve().parent / "tessellation"
FACTORS = {
    name: getattr(tolerances, name)
    for name in ("TESSELLATION_COUNT_MARGIN", "TESSELLATION_GROWTH", "TESSELLATION_COARSEN_BELOW")
}


def literal_copies(source):
    """(line, name) of every float literal in ``source`` equal to one of ``FACTORS``."""
    return [
        (node.lineno, name)
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.Constant) and isinstance(node.value, float)
        for name, value in FACTORS.items()
        if node.value == value
    ]


def test_the_scan_sees_a_copied_margin():
    margin = tolerances.TESSELLATION_COUNT_MARGIN
    assert literal_copies(f"factor = max(1.25, {margin!r} * ratio)\n") == [
        (1, "TESSELLATION_GROWTH"),
        (1, "TESSELLATION_COUNT_MARGIN"),
    ]


def test_no_tessellator_writes_a_growth_factor_out():
    found = [
        f"{path.name}:{line} {name}"
        for path in sorted(TESSELLATION.glob("*.py"))
        for line, name in literal_copies(path.read_text(encoding="utf-8"))
    ]
    assert not found, "literal growth factors (use core.tolerances): " + ", ".join(found)
