"""MemoryEstimate.describe: the line the refusal and the add-on show is the figures alone.

Regression: a docstring that had landed inside ``describe``'s parenthesised return (commit
ede3d97) was concatenated into the text, so every refusal read "needs an estimated One
line: the total and its parts ...1.5 GiB (...)".
"""

import pytest

from core.render import budget

GIB = 1024**3


def test_describe_is_the_total_and_its_parts():
    estimate = budget.MemoryEstimate(1920, 1080, ("depth",), 2, GIB, GIB // 2, GIB // 4)
    assert estimate.describe() == (
        "1.5 GiB (pass arrays 1.0 GiB, tiles in flight 512.0 MiB on 2 threads, "
        "Blender Images and files 256.0 MiB)"
    )


def test_the_refusal_quotes_the_figures_not_the_docstring():
    with pytest.raises(budget.RenderTooLarge) as refused:
        budget.check(1920, 1080, ["depth", "shaded"], threads=1, available=1024)
    message = str(refused.value)
    assert "One line" not in message
    assert "needs an estimated " in message
    needed = message.split("needs an estimated ", 1)[1]
    assert needed[0].isdigit(), message
