"""Timing helpers of the benchmarks and reports."""

import time


def best_time(function, repeats=3):
    """Best wall time of ``repeats`` calls of ``function()``, in seconds, and its last result.

    Parameters
    ----------
    function : callable
        Called with no arguments.
    repeats : int
        Number of calls (at least 1).

    Returns
    -------
    tuple of (float, object)
        The shortest ``time.perf_counter`` interval and the value of the last call.
    """
    best, value = float("inf"), None
    for _ in range(repeats):
        began = time.perf_counter()
        value = function()
        best = min(best, time.perf_counter() - began)
    return best, value


def best_seconds(function, repeats):
    """Best wall time of ``repeats`` calls of ``function()``, in seconds (the results dropped)."""
    return best_time(function, repeats)[0]
