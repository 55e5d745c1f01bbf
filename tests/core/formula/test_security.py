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
from harness.formula_payloads import SENTINEL, payloads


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
