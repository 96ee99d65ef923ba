"""Argument normalisation shared by the public functions: one place that turns user input
into what the core accepts, with errors that name the argument."""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

__all__ = ["as_float_array", "finite_scalar", "vector2", "points_array", "times_array", "MAX_MAGNITUDE", "MIN_ACCEL"]

#: Largest accepted magnitude of any coordinate, velocity, thrust, damping or time.
#: Squared lengths must not overflow (nor the squares of 1/scale underflow); rescale the
#: units of a problem that falls outside [MIN_ACCEL, MAX_MAGNITUDE].
MAX_MAGNITUDE = 1e150
#: Smallest accepted thrust bound.
MIN_ACCEL = 1e-150


def finite_scalar(value: Any, name: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    """A finite Python float, or ``TypeError``/``ValueError`` naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    if abs(v) > MAX_MAGNITUDE:
        raise ValueError(f"{name} must be at most {MAX_MAGNITUDE:g} in magnitude (rescale the units), got {v}")
    if positive and not v > 0.0:
        raise ValueError(f"{name} must be > 0, got {v}")
    if nonnegative and not v >= 0.0:
        raise ValueError(f"{name} must be >= 0, got {v}")
    return v


def as_float_array(value: Any, name: str) -> np.ndarray:
    """A C-contiguous float64 array of real numbers (``TypeError``/``ValueError`` naming ``name``)."""
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be array-like of numbers, got {type(value).__name__}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged sequences
        raise ValueError(f"{name} must be a rectangular array of numbers: {exc}") from None
    if arr.dtype == object or arr.dtype.kind not in "biuf":
        raise TypeError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    if arr.dtype.kind == "b":
        raise TypeError(f"{name} must hold real numbers, got booleans")
    return np.require(arr.astype(np.float64, copy=False), requirements="C")


def vector2(value: Any, name: str) -> tuple[float, float]:
    """A finite 2-vector as a tuple of floats."""
    arr = as_float_array(value, name)
    if arr.shape != (2,):
        raise ValueError(f"{name} must have shape (2,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if np.max(np.abs(arr)) > MAX_MAGNITUDE:
        raise ValueError(f"{name} must be at most {MAX_MAGNITUDE:g} in magnitude (rescale the units), got {arr.tolist()}")
    return float(arr[0]), float(arr[1])


def points_array(value: Any, name: str = "points") -> np.ndarray:
    """A C-contiguous float64 array of shape ``(..., 2)`` with finite entries."""
    arr = as_float_array(value, name)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (..., 2), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0][:-1]
        raise ValueError(f"{name} must be finite; first bad point at index {tuple(int(i) for i in bad)}")
    if arr.size and np.max(np.abs(arr)) > MAX_MAGNITUDE:
        raise ValueError(f"{name} must be at most {MAX_MAGNITUDE:g} in magnitude (rescale the units)")
    return arr


def times_array(value: Any, name: str = "t", *, nonnegative: bool = True) -> np.ndarray:
    """A C-contiguous float64 array of finite (by default non-negative) times."""
    arr = as_float_array(value, name)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    if arr.size and np.max(np.abs(arr)) > MAX_MAGNITUDE:
        raise ValueError(f"{name} must be at most {MAX_MAGNITUDE:g} in magnitude")
    if nonnegative and arr.size and np.min(arr) < 0.0:
        raise ValueError(f"{name} must be >= 0, got minimum {np.min(arr)}")
    return arr
