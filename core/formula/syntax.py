"""Tokenizer, evaluation-tree nodes and the Pratt parser of the formula language.

The text is read character by character by our own tokenizer and parsed by our own
recursive-descent (Pratt) parser; Python's compiler, ``eval``, ``exec`` and ``ast`` are never
involved. Only plain ASCII is accepted, so look-alike Unicode letters (full-width ``ｅｖａｌ``)
cannot even form a name. The result is a tree of immutable nodes whose only leaves are float
numbers, variables (by index) and parameters (by name).
"""

import difflib
import keyword
from decimal import Decimal, InvalidOperation

from .errors import FormulaError
from .functions import CONSTANTS, FUNCTIONS, arity_text
from .limits import MAX_FORMULA_LENGTH, MAX_NESTING_DEPTH, MAX_NODE_COUNT

# ---------------------------------------------------------------------------------------------
# Tokens
# ---------------------------------------------------------------------------------------------

NUMBER, NAME, OP, END = "number", "name", "operator", "end"

#: Operators, longest first so that ``**`` wins over ``*`` and ``<=`` over ``<``.
_OPERATORS = ("**", "<=", ">=", "==", "!=", "+", "-", "*", "/", "^", "<", ">", "(", ")", ",")

#: Characters that are not in the language, with what to write instead.
_FORBIDDEN_HINTS = {
    ".": "attribute access is not part of the formula language",
    "[": "subscripts are not part of the formula language",
    "]": "subscripts are not part of the formula language",
    "{": "braces are not part of the formula language",
    "}": "braces are not part of the formula language",
    "'": "strings are not part of the formula language",
    '"': "strings are not part of the formula language",
    "%": "write mod(a, b) for the remainder",
    "=": "write == to compare; keyword arguments and assignment are not part of the language",
    ":": "assignment, slices and lambdas are not part of the formula language",
    ";": "a formula is one expression",
    "@": "write * for multiplication",
    "&": "write nested select(...) for logic",
    "|": "write nested select(...) for logic",
    "~": "bitwise operators are not part of the formula language",
    "!": "write != for 'not equal'",
    "#": "comments are not part of the formula language",
    "\\": "backslashes are not part of the formula language",
    "`": "backquotes are not part of the formula language",
    "$": "'$' is not part of the formula language",
    "?": "write select(cond, a, b) for a choice",
}

_WHITESPACE = " \t\r\n"
_DIGITS = "0123456789"
_NAME_START = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
_NAME_PART = _NAME_START + _DIGITS + "_"


class Token:
    """One token: its kind, its text and the 0-based position of its first character."""

    __slots__ = ("kind", "text", "position")

    def __init__(self, kind, text, position):
        self.kind, self.text, self.position = kind, text, position

    def describe(self):
        """The token as an error message names it."""
        if self.kind == END:
            return "end of formula"
        if self.kind == NUMBER:
            return f"number '{self.text}'"
        if self.kind == NAME:
            return f"name '{self.text}'"
        return f"'{self.text}'"


def tokenize(text):
    """Split a formula into tokens.

    Parameters
    ----------
    text : str
        The formula (already checked to be a str within ``MAX_FORMULA_LENGTH``).

    Returns
    -------
    list of Token
        Ending with one ``END`` token.

    Raises
    ------
    FormulaError
        At the first character that is not part of the language.
    """
    tokens = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        # Skip whitespace.
        if c in _WHITESPACE:
            i += 1
            continue
        # Refuse anything outside printable ASCII before looking at it further.
        if not (" " <= c <= "~"):
            _refuse_non_ascii(text, i)
        # Numbers: digits, one optional fraction, one optional exponent.
        if c in _DIGITS or (c == "." and i + 1 < n and text[i + 1] in _DIGITS):
            j = _number_end(text, i)
            tokens.append(Token(NUMBER, text[i:j], i))
            i = j
            continue
        # Names: ASCII letters, digits and inner underscores; never a leading underscore.
        if c in _NAME_START:
            j = _name_end(text, i)
            tokens.append(Token(NAME, text[i:j], i))
            i = j
            continue
        if c == "_":
            raise FormulaError("names may not start with '_'", i, text)
        # Operators and punctuation.
        for op in _OPERATORS:
            if text.startswith(op, i):
                tokens.append(Token(OP, op, i))
                i += len(op)
                break
        else:
            raise FormulaError(f"unexpected character '{c}'", i, text, _FORBIDDEN_HINTS.get(c))
    tokens.append(Token(END, "", n))
    return tokens


def _refuse_non_ascii(text, i):
    """Raise the FormulaError for the character ``text[i]`` outside printable ASCII."""
    c = text[i]
    shown = repr(c)[1:-1] if not c.isprintable() else c
    raise FormulaError(
        f"character '{shown}' (U+{ord(c):04X}) is not allowed",
        i,
        text,
        "formulas are written in plain ASCII",
    )


def _name_end(text, i):
    """End (exclusive) of the name starting at ``text[i]``: letters, digits, underscores."""
    j, n = i + 1, len(text)
    while j < n and text[j] in _NAME_PART:
        j += 1
    return j


def _number_end(text, i):
    """End (exclusive) of the number starting at ``text[i]``.

    A number is digits, one optional fraction and one optional exponent.

    Raises
    ------
    FormulaError
        For an exponent without digits, or a number run into a name or a second point.
    """
    n = len(text)
    j = i
    while j < n and text[j] in _DIGITS:
        j += 1
    if j < n and text[j] == ".":
        j += 1
        while j < n and text[j] in _DIGITS:
            j += 1
    if j < n and text[j] in "eE":
        k = j + 1
        if k < n and text[k] in "+-":
            k += 1
        if k < n and text[k] in _DIGITS:
            while k < n and text[k] in _DIGITS:
                k += 1
            j = k
        else:
            raise FormulaError(
                f"malformed number '{text[i:k]}'",
                i,
                text,
                "an exponent needs digits, as in 1e-3",
            )
    if j < n and (text[j] in _NAME_PART or text[j] == "."):
        raise FormulaError(
            f"malformed number '{text[i : j + 1]}'",
            i,
            text,
            "write * between a number and a name",
        )
    return j


# ---------------------------------------------------------------------------------------------
# Evaluation-tree nodes
# ---------------------------------------------------------------------------------------------


class Node:
    """Base of the immutable evaluation-tree nodes.

    Every node has ``position`` (0-based index in the text) and ``children`` (a tuple of
    nodes). Attributes cannot be set after construction. Nodes compare by identity; their
    ``repr`` is not recursive, so a long chain never overflows the stack.
    """

    __slots__ = ("position", "children")

    def __setattr__(self, name, value):
        raise AttributeError(f"{type(self).__name__} is immutable")

    def _init(self, **fields):
        for name, value in fields.items():
            object.__setattr__(self, name, value)

    def __reduce__(self):
        # Pickled for the render's worker processes (core.render.workers): rebuilt from its
        # fields past the immutability (pickle's default would set them one by one).
        fields = {
            name: getattr(self, name)
            for cls in type(self).__mro__
            for name in getattr(cls, "__slots__", ())
        }
        return (_rebuilt_node, (type(self), fields))

    def __repr__(self):
        return f"<{type(self).__name__} at {self.position}>"


def _rebuilt_node(cls, fields):
    """A node of class ``cls`` with ``fields`` (what :meth:`Node.__reduce__` pickles)."""
    node = cls.__new__(cls)
    node._init(**fields)
    return node


class Number(Node):
    """A float64 constant. ``exact`` says whether ``value`` is exactly the number written."""

    __slots__ = ("value", "exact")

    def __init__(self, value, exact, position):
        self._init(value=float(value), exact=bool(exact), position=position, children=())


class Variable(Node):
    """The variable ``name``, the ``index``-th of the family's variables."""

    __slots__ = ("name", "index")

    def __init__(self, name, index, position):
        self._init(name=name, index=index, position=position, children=())


class Parameter(Node):
    """The named parameter ``name``; its value is bound by the Formula, not stored here."""

    __slots__ = ("name",)

    def __init__(self, name, position):
        self._init(name=name, position=position, children=())


class Negate(Node):
    """Unary minus of its one child."""

    __slots__ = ()

    def __init__(self, operand, position):
        self._init(position=position, children=(operand,))


class Binary(Node):
    """``op`` in + − * / ^ applied to two children (``**`` is stored as ``^``)."""

    __slots__ = ("op",)

    def __init__(self, op, left, right, position):
        self._init(op=op, position=position, children=(left, right))


class Compare(Node):
    """A comparison ``op`` in < <= > >= == != of two children; only select's condition."""

    __slots__ = ("op",)

    def __init__(self, op, left, right, position):
        self._init(op=op, position=position, children=(left, right))


class Call(Node):
    """A call of the table function ``name`` (or ``select``) with its argument children."""

    __slots__ = ("name",)

    def __init__(self, name, args, position):
        self._init(name=name, position=position, children=tuple(args))


def postorder(root):
    """The nodes of a tree, children before parents, without recursion.

    Parameters
    ----------
    root : Node

    Returns
    -------
    list of Node
        Each node once per occurrence, in evaluation order.
    """
    out, stack = [], [(root, False)]
    while stack:
        node, expanded = stack.pop()
        if expanded:
            out.append(node)
            continue
        stack.append((node, True))
        for child in reversed(node.children):
            stack.append((child, False))
    return out


# ---------------------------------------------------------------------------------------------
# Parser
# ---------------------------------------------------------------------------------------------

#: Binding powers (higher binds tighter). Unary minus sits between * and ^, as in Python:
#: -x^2 is -(x^2) and 2^-x is 2^(-x). ^ is right-associative. Comparisons do not chain.
_COMPARE_BP, _ADD_BP, _MUL_BP, _UNARY_BP, _POW_BP = 10, 20, 30, 40, 50
_INFIX = {
    "<": _COMPARE_BP,
    "<=": _COMPARE_BP,
    ">": _COMPARE_BP,
    ">=": _COMPARE_BP,
    "==": _COMPARE_BP,
    "!=": _COMPARE_BP,
    "+": _ADD_BP,
    "-": _ADD_BP,
    "*": _MUL_BP,
    "/": _MUL_BP,
    "^": _POW_BP,
    "**": _POW_BP,
}

_CONSTANT_TEXT = {"pi": "π", "e": "e", "tau": "τ = 2π"}


class _Parser:
    """One parse of one text; use :func:`parse_tree`."""

    def __init__(self, text, variables, parameters):
        self.text = text
        self.variables = {name: i for i, name in enumerate(variables)}
        self.parameters = set(parameters)
        self.tokens = tokenize(text)
        self.index = 0
        self.depth = 0
        self.node_count = 0

    # --- helpers -------------------------------------------------------------------------
    def error(self, message, position, hint=None):
        return FormulaError(message, position, self.text, hint)

    def peek(self):
        return self.tokens[self.index]

    def advance(self):
        token = self.tokens[self.index]
        self.index += 1
        return token

    def expect(self, op, context):
        token = self.peek()
        if token.kind == OP and token.text == op:
            return self.advance()
        raise self.error(f"expected '{op}' {context}, found {token.describe()}", token.position)

    def node(self, cls, *args):
        # Count every node against the limit as it is made.
        self.node_count += 1
        if self.node_count > MAX_NODE_COUNT:
            raise self.error(f"formula has more than {MAX_NODE_COUNT} terms", args[-1])
        return cls(*args)

    def names_in_scope(self):
        parts = []
        if self.variables:
            parts.append("variables " + ", ".join(self.variables))
        if self.parameters:
            parts.append("parameters " + ", ".join(sorted(self.parameters)))
        parts.append("constants " + ", ".join(CONSTANTS))
        return "; ".join(parts)

    # --- grammar ---------------------------------------------------------------------------
    def parse(self):
        if self.peek().kind == END:
            raise FormulaError("the formula is empty", None, self.text)
        tree = self.expression(0)
        token = self.peek()
        if token.kind != END:
            raise self.unexpected(token)
        return tree

    def unexpected(self, token):
        if token.kind in (NAME, NUMBER) or (token.kind == OP and token.text == "("):
            return self.error(
                f"unexpected {token.describe()}", token.position, "write * for multiplication"
            )
        return self.error(f"unexpected {token.describe()}", token.position)

    def expression(self, min_bp):
        """Pratt loop: a prefix term, then infix operators binding tighter than ``min_bp``."""
        start = self.peek()
        self.depth += 1
        if self.depth > MAX_NESTING_DEPTH:
            raise self.error(
                f"formula nests deeper than {MAX_NESTING_DEPTH} levels", start.position
            )
        left = self.prefix()
        while True:
            token = self.peek()
            if token.kind != OP or token.text not in _INFIX:
                break
            bp = _INFIX[token.text]
            if bp <= min_bp:
                break
            self.advance()
            if bp == _POW_BP:
                # Right operand at one less than ^ so a following ^ nests to the right.
                right = self.expression(_POW_BP - 1)
                left = self.node(Binary, "^", left, right, token.position)
            elif bp == _COMPARE_BP:
                right = self.expression(_COMPARE_BP)
                left = self.node(Compare, token.text, left, right, token.position)
                following = self.peek()
                if following.kind == OP and _INFIX.get(following.text) == _COMPARE_BP:
                    raise self.error(
                        "comparisons cannot be chained",
                        following.position,
                        "nest select(...) instead",
                    )
            else:
                right = self.expression(bp)
                left = self.node(Binary, token.text, left, right, token.position)
        self.depth -= 1
        return left

    def prefix(self):
        token = self.advance()
        if token.kind == NUMBER:
            return self.number(token)
        if token.kind == NAME:
            return self.name(token)
        if token.kind == OP and token.text == "-":
            operand = self.expression(_UNARY_BP)
            return self.node(Negate, operand, token.position)
        if token.kind == OP and token.text == "+":
            return self.expression(_UNARY_BP)
        if token.kind == OP and token.text == "(":
            inner = self.expression(0)
            closing = self.peek()
            if not (closing.kind == OP and closing.text == ")"):
                if closing.kind == END:
                    raise self.error("unclosed '('", token.position)
                raise self.error(
                    f"expected ')' to close '(' at column {token.position + 1}, "
                    f"found {closing.describe()}",
                    closing.position,
                )
            self.advance()
            return inner
        if token.kind == END:
            raise self.error("formula ends too early", token.position)
        if token.kind == OP and token.text in ("*", "**"):
            raise self.error(
                f"unexpected '{token.text}'",
                token.position,
                "starred and keyword arguments are not part of the language",
            )
        raise self.error(f"unexpected {token.describe()}", token.position)

    def number(self, token):
        # float() of a token made only of digits, '.', 'e' and a sign: never code.
        value = float(token.text)
        try:
            exact = Decimal(token.text) == Decimal(value)
        except InvalidOperation:  # inf from an overlong exponent
            exact = False
        return self.node(Number, value, exact, token.position)

    def name(self, token):
        name, position = token.text, token.position
        following = self.peek()
        is_call = following.kind == OP and following.text == "("
        if keyword.iskeyword(name):
            raise self.error(f"'{name}' is not part of the formula language", position)
        if is_call:
            return self.call(token)
        if name in self.variables:
            return self.node(Variable, name, self.variables[name], position)
        if name in self.parameters:
            return self.node(Parameter, name, position)
        if name in CONSTANTS:
            value, exact_value = CONSTANTS[name], False
            return self.node(Number, value, exact_value, position)
        if name in FUNCTIONS or name == "select":
            raise self.error(f"function '{name}' must be called", position, f"write {name}(...)")
        raise self.error(
            f"unknown name '{name}'",
            position,
            self.suggest(
                name,
                list(self.variables) + sorted(self.parameters) + list(CONSTANTS),
                "the names are " + self.names_in_scope(),
            ),
        )

    def suggest(self, name, candidates, fallback):
        close = difflib.get_close_matches(name, candidates, n=1, cutoff=0.75)
        if close:
            return f"did you mean '{close[0]}'?"
        return fallback

    def call(self, token):
        name, position = token.text, token.position
        if name not in FUNCTIONS and name != "select":
            if name in self.variables or name in self.parameters or name in CONSTANTS:
                raise self.error(
                    f"'{name}' is not a function", position, "write * for multiplication"
                )
            raise self.error(
                f"unknown function '{name}'",
                position,
                self.suggest(
                    name,
                    list(FUNCTIONS) + ["select"],
                    "the functions are " + ", ".join(FUNCTIONS) + ", select",
                ),
            )
        self.advance()  # the '('
        args = []
        closing = self.peek()
        if not (closing.kind == OP and closing.text == ")"):
            while True:
                args.append(self.expression(0))
                separator = self.peek()
                if separator.kind == OP and separator.text == ",":
                    self.advance()
                    continue
                if separator.kind == OP and separator.text == ")":
                    break
                if separator.kind == END:
                    raise self.error(f"unclosed '(' of {name}", position + len(name))
                raise self.error(
                    f"expected ',' or ')' in the arguments of {name}, found {separator.describe()}",
                    separator.position,
                )
        self.advance()  # the ')'
        low, high = (3, 3) if name == "select" else FUNCTIONS[name].arity
        if not (low <= len(args) <= (high if high is not None else len(args))):
            raise self.error(f"{name} takes {arity_text(low, high)}, got {len(args)}", position)
        return self.node(Call, name, args, position)


def _check_types(tree, text):
    """Comparisons only as select's condition, and select's condition always a comparison."""
    stack = [(tree, False)]
    while stack:
        node, is_condition = stack.pop()
        if isinstance(node, Compare) and not is_condition:
            raise FormulaError(
                "a comparison can only be the condition of select(...)",
                node.position,
                text,
                "write select(a < b, value, otherwise)",
            )
        if is_condition and not isinstance(node, Compare):
            raise FormulaError(
                "the condition of select must be a comparison",
                node.position,
                text,
                "such as select(x < 0, -x, x)",
            )
        for i, child in enumerate(node.children):
            stack.append((child, isinstance(node, Call) and node.name == "select" and i == 0))


def parse_tree(text, variables, parameters):
    """Parse a formula text into an evaluation tree.

    Parameters
    ----------
    text : str
    variables : tuple of str
        The family's variable names, in the order the evaluators take their arrays.
    parameters : iterable of str
        The parameter names in scope.

    Returns
    -------
    tree : Node
    node_count : int

    Raises
    ------
    FormulaError
        On any text outside the language or its limits.
    """
    if not isinstance(text, str):
        raise FormulaError(f"a formula must be a str, got {type(text).__name__}")
    if len(text) > MAX_FORMULA_LENGTH:
        raise FormulaError(
            f"formula is longer than {MAX_FORMULA_LENGTH} characters", MAX_FORMULA_LENGTH, None
        )
    parser = _Parser(text, variables, parameters)
    tree = parser.parse()
    _check_types(tree, text)
    return tree, parser.node_count


def check_name(name, what):
    """Refuse a variable or parameter name that the tokenizer could not read as one name.

    Parameters
    ----------
    name : object
    what : str
        The argument as the error names it (``"variables[1]"``, ``"parameters['r']"``).

    Raises
    ------
    ValueError
        When ``name`` is not an ASCII identifier, starts with '_', is a Python keyword, a
        constant, a function or ``select``.
    """
    if (
        not isinstance(name, str)
        or not name
        or name[0] not in _NAME_START
        or any(c not in _NAME_PART for c in name)
    ):
        raise ValueError(
            f"{what} must be an ASCII name of letters, digits and '_' starting "
            f"with a letter, got {name!r}"
        )
    if keyword.iskeyword(name):
        raise ValueError(f"{what} {name!r} is a reserved word")
    if name in CONSTANTS or name in FUNCTIONS or name == "select":
        raise ValueError(f"{what} {name!r} is the name of a constant or function")


__all__ = [
    "tokenize",
    "parse_tree",
    "postorder",
    "check_name",
    "Node",
    "Number",
    "Variable",
    "Parameter",
    "Negate",
    "Binary",
    "Compare",
    "Call",
]
