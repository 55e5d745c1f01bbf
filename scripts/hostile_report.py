"""Print the counts of the core's hostile-input suite on this Python and NumPy.

    python scripts/hostile_report.py            (any interpreter with numpy; the venvs of
                                                 scripts/dev.py give both Blender versions')

Runs every case of harness/hostile_cases.py (those tests/core/test_hostile.py asserts) and prints
how many were tried and each outcome:
the numbers quoted for issue 10. Exit 1 when a case breaks the contract.
"""

import platform
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from harness import hostile_cases  # noqa: E402


def main():
    counts, failing = hostile_cases.summary()
    print(f"Python {platform.python_version()}, NumPy {np.__version__}")
    for kind, outcomes in counts.items():
        tried = sum(outcomes.values())
        shown = ", ".join(f"{outcome} {count}" for outcome, count in sorted(outcomes.items()))
        print(f"{kind}: {tried} tried: {shown}")
    for label, outcome in failing:
        print(f"BREAKS THE CONTRACT: {label}: {outcome}")
    return 1 if failing else 0


if __name__ == "__main__":
    sys.exit(main())
