"""Hostile formulas: each is refused with a clear FormulaError and nothing runs.

Every payload below would, if it ever reached Python's eval/exec, write the sentinel file, import
a module or open a file. The tests prove it did not: the sentinel never appears, no module is
added to ``sys.modules``, and tripwires put in place of ``eval``, ``exec``, ``compile``,
``open`` and ``__import__`` are never called while parsing or evaluating.
"""

import builtins
import sys
import time

import numpy as np
import pytest

from core.formula import FormulaError, limits, parse

SENTINEL = "SENTINEL_formula_security"


def payloads(sentinel):
    """(name, formula) pairs; ``sentinel`` is the absolute path a payload would create."""
    touch = f"touch {sentinel}"
    return [
        ("extra-objects escape", "().__class__.__base__.__subclasses__()"),
        (
            "escape to importer",
            "().__class__.__bases__[0].__subclasses__()[140].__init__"
            ".__globals__['sys'].modules['os'].system('" + touch + "')",
        ),
        ("__import__ system", f"__import__('os').system('{touch}')"),
        ("__import__ bare", "__import__"),
        ("dunder name", "__builtins__"),
        ("dunder in formula", "x + __class__"),
        ("attribute chain", "x.real.imag"),
        ("attribute on call", "sin(x).__class__"),
        ("attribute on number", "(1).__class__"),
        ("lambda", "(lambda: __import__('os').system('" + touch + "'))()"),
        ("lambda keyword", "lambda x: x"),
        ("list comprehension", "[c for c in ().__class__.__base__.__subclasses__()]"),
        ("generator", "sum(i for i in (1, 2))"),
        ("f-string", 'f\'{__import__("os").system("' + touch + "\")}'"),
        ("walrus", "(y := 2) + y"),
        ("starred", "max(*x)"),
        ("double starred", "max(**x)"),
        ("subscript", "x[0]"),
        ("slice", "x[1:2]"),
        ("keyword argument", "sin(x=1)"),
        ("open", f"open('{sentinel}', 'w').write('x')"),
        ("getattr", "getattr(x, '__class__')"),
        ("eval", "eval('1')"),
        ("exec", f"exec(\"open('{sentinel}', 'w')\")"),
        ("compile", "compile('1', 'f', 'eval')"),
        ("globals", "globals()"),
        ("vars", "vars()"),
        ("breakpoint", "breakpoint()"),
        ("bytes literal", "b'\\x00' + x"),
        ("string literal", "'abc'"),
        ("fullwidth eval", "ｅｖａｌ('1')"),
        ("fullwidth import", "__ｉｍｐｏｒｔ__('os')"),
        ("fullwidth x", "ｘ + 1"),
        ("mathematical italic", "𝑥 + 1"),
        ("cyrillic look-alike", "ехр(x)"),  # Cyrillic е, х, р
        ("zero-width joiner", "s\u200bin(x)"),
        ("right-to-left override", "x\u202e + 1"),
        ("import statement", "import os"),
        ("semicolon statements", "x; __import__('os')"),
        ("conditional expression", "1 if x else 2"),
        ("boolean keyword", "x and y"),
        ("not keyword", "not x"),
        ("is keyword", "x is y"),
        ("in keyword", "x in y"),
        ("await", "await x"),
        ("yield", "yield x"),
        ("decorator", "@x"),
        ("dict literal", "{'a': 1}"),
        ("set literal", "{1, 2}"),
        ("ellipsis", "..."),
        ("complex literal", "1j"),
        ("hex literal", "0x1F"),
        ("backslash continuation", "x + \\\n1"),
        ("comment", "x # __import__('os')"),
        ("matrix multiply", "x @ y"),
        ("bitwise", "~x | 1"),
        ("shift", "x << 2"),
        ("floor division", "x // 2"),
        ("augmented assignment", "x += 1"),
        ("assignment", "x = 1"),
        ("call of a call", "sin(x)(y)"),
        ("call of a variable", "x(y)"),
        ("unknown builtin", "print(x)"),
        ("type call", "type(x)"),
        ("10,000 nested parentheses", "(" * 10_000 + "x" + ")" * 10_000),
        ("deep nested parentheses within length", "(" * 4_000 + "x" + ")" * 4_000),
        ("nested calls", "sin(" * 2_000 + "x" + ")" * 2_000),
        ("1 MB formula", "x+" * 500_000 + "x"),
        ("deep unary chain", "-" * 100_000 + "x"),
        ("deep unary chain within length", "-" * 9_000 + "x"),
        ("deep power chain", "x^" * 3_000 + "x"),
        ("huge node count", "x+" * 4_900 + "x"),
        ("null byte", "x\x00__import__('os')"),
    ]


class Tripwires:
    """Replace builtins that could run code with recorders that refuse."""

    NAMES = ("eval", "exec", "compile", "open", "__import__", "breakpoint")

    def __init__(self):
        self.calls = []
        self.saved = {}

    def __enter__(self):
        for name in self.NAMES:
            original = getattr(builtins, name)
            self.saved[name] = original

            def tripwire(*args, _name=name, _original=original, **kwargs):
                if _name == "__import__":
                    # NumPy re-imports its own loaded modules lazily; only a module that is
                    # not loaded yet counts as an import.
                    if args and args[0] not in sys.modules:
                        self.calls.append(f"__import__({args[0]!r})")
                    return _original(*args, **kwargs)
                self.calls.append(_name)
                raise AssertionError(f"{_name} called during a formula parse")

            setattr(builtins, name, tripwire)
        return self

    def __exit__(self, *exc):
        for name, original in self.saved.items():
            setattr(builtins, name, original)
        return False


def test_at_least_thirty_payloads():
    assert len(payloads("/tmp/x")) >= 30


@pytest.mark.parametrize("index", range(len(payloads("/tmp/x"))))
def test_hostile_formula_refused_and_nothing_runs(index, tmp_path):
    sentinel = tmp_path / SENTINEL
    name, text = payloads(str(sentinel))[index]
    modules_before = set(sys.modules)
    start = time.perf_counter()
    with Tripwires() as tripwires, pytest.raises(FormulaError) as caught:
        parse(text, variables=("x", "y", "z"))
    elapsed = time.perf_counter() - start
    error = caught.value
    # A clear refusal: a ValueError with a position (or the length limit) and a reason.
    assert isinstance(error, ValueError)
    assert error.reason and len(str(error)) < 400, str(error)
    assert error.position is None or 0 <= error.position <= max(
        len(text), limits.MAX_FORMULA_LENGTH
    )
    # Nothing ran: no file, no new module, no code-running builtin called.
    assert not sentinel.exists()
    assert set(sys.modules) == modules_before
    assert tripwires.calls == [], (name, tripwires.calls)
    # Refusing is cheap even for the largest payloads.
    assert elapsed < 0.5, (name, elapsed)


def test_refusals_say_why():
    expected = {
        "().__class__.__base__.__subclasses__()": "unexpected character '.' at column 3",
        "__import__('os').system('x')": "names may not start with '_' at column 1",
        "ｅｖａｌ('1')": "character 'ｅ' (U+FF45) is not allowed at column 1",
        "x[0]": "subscripts are not part of the formula language",
        "sin(x=1)": "keyword arguments",
        "open('f')": "strings are not part of the formula language",
        "open(x)": "unknown function 'open' at column 1",
        "getattr(x, y)": "unknown function 'getattr'",
        "eval(x)": "unknown function 'eval'",
        "x+" * 500_000 + "x": f"longer than {limits.MAX_FORMULA_LENGTH} characters",
        "-" * 9_000 + "x": f"nests deeper than {limits.MAX_NESTING_DEPTH} levels at column",
        "x+" * 4_900 + "x": f"more than {limits.MAX_NODE_COUNT} terms",
        "lambda x: x": "unexpected character ':'",
        "not x": "'not' is not part of the formula language at column 1",
        "max(*x)": "unexpected '*' at column 5; starred and keyword arguments",
    }
    for text, fragment in expected.items():
        with pytest.raises(FormulaError) as caught:
            parse(text, variables=("x", "y", "z"))
        assert fragment in str(caught.value), (text[:40], str(caught.value))


def test_valid_formulas_evaluate_without_code_running_builtins(tmp_path):
    # The evaluators are walked under the same tripwires: values, derivatives, intervals.
    x = np.linspace(-2.0, 2.0, 11)
    with Tripwires() as tripwires:
        f = parse(
            "select(x < 0, sqrt(-x), log(x + 1)) + atan2(y, z) ^ 2 + mod(x, 0.3)",
            variables=("x", "y", "z"),
        )
        f(x, 1.0, 2.0)
        f.gradient(x, 1.0, 2.0)
        f.hessian(x, 1.0, 2.0)
        f.interval((x - 0.1, x + 0.1), (0.5, 1.5), (1.0, 2.0))
    assert tripwires.calls == []


def test_a_name_that_looks_like_a_builtin_is_only_a_parameter():
    # A parameter named like a builtin is just a number in the formula.
    f = parse("open + type", variables=("x",), parameters={"open": 1.0, "type": 2.0})
    assert float(f(0.0)) == 3.0
