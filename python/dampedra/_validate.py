"""Argument normalisation shared by the public functions: one place that turns user input
into what the core accepts (types, array layouts), with errors that name the argument.

The rules on values (finite, ranges, magnitudes, the attacker slower than the defender,
extents and grid sizes) live in the core's constructors, which raise the exceptions
exported here and from :mod:`dampedra` (subclasses of ``ValueError``); the checks below
raise the same classes for the parameters that only the Python layer sees (``dt``,
``t_max``, headings, integer counts)."""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from . import _core
from ._core import InvalidArgumentError, MagnitudeError, NonFiniteError, OutOfRangeError, ShapeError

__all__ = ["as_float_array", "box_bounds", "confidence_level", "finite_scalar", "real", "pair", "same_point_error", "positive_int", "nonnegative_int", "vector2",
           "points_array", "times_array", "IntegerError", "MAX_MAGNITUDE", "MIN_ACCEL", "InvalidArgumentError", "NonFiniteError",
           "MagnitudeError", "OutOfRangeError", "ShapeError"]

#: Largest accepted magnitude of any coordinate, velocity, thrust, damping or time (the
#: core's bound): squared lengths must not overflow (nor the squares of 1/scale
#: underflow); rescale the units of a problem that falls outside [MIN_ACCEL, MAX_MAGNITUDE].
MAX_MAGNITUDE: float = _core.MAX_MAGNITUDE
#: Smallest accepted thrust bound (the core's).
MIN_ACCEL: float = _core.MIN_ACCEL
#: Most steps one simulation may take (the core's).
MAX_STEPS: float = _core.MAX_STEPS


def check_steps(t_max: float, dt: float) -> None:
    """``t_max / dt`` within :data:`MAX_STEPS` (an OutOfRangeError naming ``t_max / dt``)."""
    if t_max / dt > MAX_STEPS:
        raise named_error(OutOfRangeError(f"t_max / dt = {t_max / dt:.3g} steps is too many (at most "
                                          f"{MAX_STEPS:.0e})"), "t_max / dt")


def named_error(exc: InvalidArgumentError, name: str) -> InvalidArgumentError:
    """``exc`` with its ``argument`` attribute naming the argument."""
    exc.argument = name  # type: ignore[attr-defined]
    return exc


def same_point_error(position: Any, where: str = "") -> InvalidArgumentError:
    """The error of a game state whose players start at the same point (the capture set
    ``x_A = x_D``: the game is over at t = 0), naming the defender."""
    x, y = position
    return named_error(OutOfRangeError(f"defender.position{where} equals attacker.position ({x:g}, {y:g}): the players "
                                  "start at the same point, where the game is already over (capture at t = 0); "
                                  "move one of them"), "defender")


def real(value: Any, name: str) -> float:
    """A real number as a Python float (type coercion only; the core checks the value)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    return float(value)


def finite_scalar(value: Any, name: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    """A finite Python float, or ``TypeError`` / an :class:`InvalidArgumentError` naming ``name``
    (for the parameters no core constructor owns)."""
    v = real(value, name)
    if not math.isfinite(v):
        raise named_error(NonFiniteError(f"{name} must be finite, got {v}"), name)
    if abs(v) > MAX_MAGNITUDE:
        raise named_error(MagnitudeError(f"{name} must be at most {MAX_MAGNITUDE:g} in magnitude (rescale the units), "
                                    f"got {v}"), name)
    if positive and not v > 0.0:
        raise named_error(OutOfRangeError(f"{name} must be > 0, got {v}"), name)
    if nonnegative and not v >= 0.0:
        raise named_error(OutOfRangeError(f"{name} must be >= 0, got {v}"), name)
    return v


class IntegerError(OutOfRangeError, TypeError):  # type: ignore[misc]
    """A non-integer given where an integer is needed (both a ``ValueError`` and a
    ``TypeError``: ``2.7`` is the wrong type and no accepted value)."""


def positive_int(value: Any, name: str, *, minimum: int = 1, allow_none: bool = False) -> Any:
    """An integer ``>= minimum`` (default 1) as a Python int; ``None`` passes through with
    ``allow_none``. A non-integer (``2.7``, even ``2.0``, booleans, strings) is an
    :class:`IntegerError`, a smaller integer an :class:`OutOfRangeError`, both naming
    ``name``; never truncated nor wrapped in another error.
    The one integer check of the package (thread counts, sizes, chunk sizes, seeds)."""
    if value is None and allow_none:
        return None
    what = f"an integer >= {minimum}" + (" or None" if allow_none else "")
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Integral, np.integer)):
        raise named_error(IntegerError(f"{name} must be {what}, got {type(value).__name__} {value!r}"), name)
    v = int(value)
    if v < minimum:
        raise named_error(OutOfRangeError(f"{name} must be {what}, got {v}"), name)
    return v


def confidence_level(value: Any, name: str = "confidence") -> float:
    """A confidence level in the open interval (0, 1) (NonFiniteError for NaN, else
    OutOfRangeError, naming ``name``)."""
    if isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool):
        v = float(value)
        if math.isnan(v):
            raise named_error(NonFiniteError(f"{name} must be in (0, 1), got nan"), name)
        if 0.0 < v < 1.0:
            return v
    raise named_error(OutOfRangeError(f"{name} must be in (0, 1), got {value!r}"), name)


def box_bounds(value: Any, name: str, shape: tuple) -> np.ndarray:
    """Bounds ``(lo, hi)`` (rows of ``shape``, last axis 2) as a float array: ShapeError,
    NonFiniteError or OutOfRangeError (``lo > hi``) naming ``name``."""
    try:
        b = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        b = np.empty(0)
    if b.shape != shape:
        raise named_error(ShapeError(f"{name} must have the layout {'((xmin, xmax), (ymin, ymax))' if len(shape) == 2 else '(min, max)'}, got {value!r}"), name)
    if not np.all(np.isfinite(b)):
        raise named_error(NonFiniteError(f"{name} must be finite, got {value!r}"), name)
    if np.any(b[..., 0] > b[..., 1]):
        raise named_error(OutOfRangeError(f"{name} must have min <= max, got {value!r}"), name)
    return b


def nonnegative_int(value: Any, name: str) -> int:
    """An integer ``>= 0`` (seeds, restarts); see :func:`positive_int`."""
    return int(positive_int(value, name, minimum=0))


def pair(value: Any, name: str) -> tuple[float, float]:
    """A 2-vector of real numbers as a tuple of floats (shape and type only; the core checks
    the values)."""
    arr = as_float_array(value, name)
    if arr.shape != (2,):
        raise named_error(ShapeError(f"{name} must have shape (2,), got {arr.shape}"), name)
    return float(arr[0]), float(arr[1])


def as_float_array(value: Any, name: str) -> np.ndarray:
    """A C-contiguous float64 array of real numbers (``TypeError``/``ValueError`` naming ``name``)."""
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be array-like of numbers, got {type(value).__name__}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged sequences
        raise named_error(ShapeError(f"{name} must be a rectangular array of numbers: {exc}"), name) from None
    if arr.dtype == object or arr.dtype.kind not in "biuf":
        raise TypeError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    if arr.dtype.kind == "b":
        raise TypeError(f"{name} must hold real numbers, got booleans")
    return np.require(arr.astype(np.float64, copy=False), requirements="C")


def vector2(value: Any, name: str) -> tuple[float, float]:
    """A finite 2-vector as a tuple of floats."""
    v = pair(value, name)
    if not all(math.isfinite(c) for c in v):
        raise named_error(NonFiniteError(f"{name} must be finite, got {list(v)}"), name)
    if max(abs(c) for c in v) > MAX_MAGNITUDE:
        raise named_error(MagnitudeError(f"{name} must be at most {MAX_MAGNITUDE:g} in magnitude (rescale the units), "
                                    f"got {list(v)}"), name)
    return v


def points_array(value: Any, name: str = "points") -> np.ndarray:
    """A C-contiguous float64 array of shape ``(..., 2)`` with finite entries."""
    arr = as_float_array(value, name)
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise named_error(ShapeError(f"{name} must have shape (..., 2), got {arr.shape}"), name)
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0][:-1]
        raise named_error(NonFiniteError(f"{name} must be finite; first bad point at index "
                                    f"{tuple(int(i) for i in bad)}"), name)
    if arr.size and np.max(np.abs(arr)) > MAX_MAGNITUDE:
        raise named_error(MagnitudeError(f"{name} must be at most {MAX_MAGNITUDE:g} in magnitude (rescale the units)"),
                     name)
    return arr


def times_array(value: Any, name: str = "t", *, nonnegative: bool = True) -> np.ndarray:
    """A C-contiguous float64 array of finite (by default non-negative) times."""
    arr = as_float_array(value, name)
    if not np.all(np.isfinite(arr)):
        raise named_error(NonFiniteError(f"{name} must be finite"), name)
    if arr.size and np.max(np.abs(arr)) > MAX_MAGNITUDE:
        raise named_error(MagnitudeError(f"{name} must be at most {MAX_MAGNITUDE:g} in magnitude"), name)
    if nonnegative and arr.size and np.min(arr) < 0.0:
        raise named_error(OutOfRangeError(f"{name} must be >= 0, got minimum {np.min(arr)}"), name)
    return arr
