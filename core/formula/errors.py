"""The one exception of the formula language."""

from __future__ import annotations


class FormulaError(ValueError):
    """A formula text that cannot be accepted.

    Parameters
    ----------
    message : str
        What is wrong, in words a user can act on. When ``position`` is given the message ends
        with ``at column C`` (1-based, as editors count), then ``; hint`` when one is given.
    position : int or None
        0-based index of the offending character in the text; None when the problem is not at
        one place (an empty formula).
    text : str or None
        The formula text, kept for callers that underline the position.
    hint : str or None
        What is allowed instead (the names in scope, the function table, the right operator).

    Attributes
    ----------
    position, text : as above
    column : int or None
        ``position + 1``.
    reason : str
        The message without the position and the hint.
    """

    def __init__(
        self,
        message: str,
        position: int | None = None,
        text: str | None = None,
        hint: str | None = None,
    ) -> None:
        self.reason = message
        self.hint = hint
        self.position = position
        self.text = text
        self.column = None if position is None else position + 1
        if position is not None:
            message = f"{message} at column {position + 1}"
        if hint:
            message = f"{message}; {hint}"
        super().__init__(message)
