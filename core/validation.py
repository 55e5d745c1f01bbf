"""Input checks shared by the core: each raises ``ValueError`` naming the argument and rows."""

import numpy as np


def _rows(mask, limit=5):
    """Format the first offending row indices of a boolean (N,) mask."""
    rows = np.flatnonzero(mask)
    shown = ", ".join(str(i) for i in rows[:limit])
    more = f" and {rows.size - limit} more" if rows.size > limit else ""
    return f"row(s) {shown}{more}"


def as_vectors(name, values):
    """Return ``values`` as a finite (N, 3) float64 array; a single (3,) vector becomes N=1.

    Raises
    ------
    ValueError
        When the shape is not (3,) or (N, 3), or any entry is NaN or infinite.
    """
    array = np.asarray(values, dtype=np.float64)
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
    array = np.asarray(values, dtype=np.float64)
    if array.ndim == 0:
        array = np.full(count, float(array))
    if array.shape != (count,):
        raise ValueError(f"{name} must be a scalar or have shape ({count},), got {array.shape}")
    bad = np.isnan(array)
    if bad.any():
        raise ValueError(f"{name} is NaN in {_rows(bad)}")
    return array


def positive(name, value):
    """Return ``value`` as a float, refusing NaN, infinity, zero and negatives."""
    value = float(value)
    if not np.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return value


def non_negative(name, value):
    """Return ``value`` as a float, refusing NaN, infinity and negatives (zero is allowed)."""
    value = float(value)
    if not np.isfinite(value) or value < 0.0:
        raise ValueError(f"{name} must be a non-negative finite number, got {value!r}")
    return value


def finite_array(name, values, shape):
    """Return ``values`` as a finite float64 array of exactly ``shape``."""
    array = np.asarray(values, dtype=np.float64)
    if array.shape != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)}, got {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} has NaN or infinite values")
    return array
