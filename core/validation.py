"""Input checks shared by the core: each raises ``ValueError`` naming the argument and rows."""

import numpy as np


def _rows(mask, limit=5):
    """Format the first offending row indices of a boolean (N,) mask."""
    rows = np.flatnonzero(mask)
    shown = ", ".join(str(i) for i in rows[:limit])
    more = f" and {rows.size - limit} more" if rows.size > limit else ""
    return f"row(s) {shown}{more}"


def _float_array(name, values, what):
    """``values`` as a float64 array, or a ValueError naming ``name``.

    Refused: None, text, complex, ragged lists and other things that are not real numbers.
    """
    if values is None:
        raise ValueError(f"{name} must be {what}, got None")
    # Text is not a number, even where NumPy would parse it ("1" → 1.0). Sequences are made an
    # array once, and that array is what gets converted below.
    probe = values
    if not isinstance(values, np.ndarray) and not np.isscalar(values):
        try:
            probe = np.asarray(values)
        except (TypeError, ValueError):
            probe = values  # ragged: refused below
    if isinstance(probe, (str, bytes)) or (
        isinstance(probe, np.ndarray) and probe.dtype.kind in "US"
    ):
        raise ValueError(f"{name} must be {what}, got text {_short(values)}")
    try:
        # Complex input first: converting it to float would drop the imaginary part.
        if np.iscomplexobj(probe):
            raise ValueError(f"{name} must be real, got {_short(values)}")
        array = np.asarray(probe, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as error:
        if str(error).startswith(f"{name} must be"):
            raise
        raise ValueError(f"{name} must be {what}, got {_short(values)} ({error})") from None
    return array


def _short(value, limit=60):
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _real(name, value, what):
    """``value`` as a Python float, or a ValueError naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or value is None or isinstance(value, (str, bytes)):
        raise ValueError(f"{name} must be {what}, got {_short(value)}")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be {what}, got {_short(value)}") from None


def as_vectors(name, values):
    """Return ``values`` as a finite (N, 3) float64 array; a single (3,) vector becomes N=1.

    Raises
    ------
    ValueError
        When the shape is not (3,) or (N, 3), or any entry is NaN or infinite.
    """
    array = _float_array(name, values, "an array of 3-vectors")
    if array.ndim == 1:
        array = array.reshape(1, -1)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"{name} must have shape (3,) or (N, 3), got {np.shape(values)}")
    bad = ~np.isfinite(array).all(axis=1)
    if bad.any():
        raise ValueError(f"{name} has NaN or infinite values in {_rows(bad)}")
    return array


def as_ray_bounds(name, values, count):
    """Return a scalar or (N,) ray-parameter bound as an (N,) float64 array without NaN."""
    array = _float_array(name, values, "a number or an array of numbers")
    if array.ndim == 0:
        array = np.full(count, float(array))
    if array.shape != (count,):
        raise ValueError(f"{name} must be a scalar or have shape ({count},), got {array.shape}")
    bad = np.isnan(array)
    if bad.any():
        raise ValueError(f"{name} is NaN in {_rows(bad)}")
    return array


def positive(name, value):
    """Return ``value`` as a float, refusing NaN, infinity, zero, negatives and non-numbers."""
    value = _real(name, value, "a positive finite number")
    if not np.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return value


def non_negative(name, value):
    """Return ``value`` as a float, refusing NaN, infinity, negatives and non-numbers.

    Zero is allowed.
    """
    value = _real(name, value, "a non-negative finite number")
    if not np.isfinite(value) or value < 0.0:
        raise ValueError(f"{name} must be a non-negative finite number, got {value!r}")
    return value


def finite_array(name, values, shape):
    """Return ``values`` as a finite float64 array of exactly ``shape``."""
    array = _float_array(name, values, f"an array of shape {tuple(shape)}")
    if array.shape != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)}, got {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} has NaN or infinite values")
    return array
