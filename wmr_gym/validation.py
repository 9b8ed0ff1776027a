"""Argument checks shared by the environment, the agents, the benchmark and the training code: a bad
value raises an error that names the parameter and the accepted values, never a silent NaN later.

One rule for every number: a real number is a Python ``int`` or ``float`` or a numpy integer or
floating scalar, never a ``bool`` (nor ``numpy.bool_``), never a string or a 0-d array; an integer
is a Python ``int`` or a numpy integer, never a ``bool`` and never a float (``3.0`` is refused).
A value of the wrong type raises :class:`ArgumentTypeError` (a ``TypeError`` that is also a
``ValueError``, so callers that catch bad arguments as ``ValueError`` keep working); a value of the
right type outside its range raises ``ValueError``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

REALS = (int, float, np.integer, np.floating)
INTEGERS = (int, np.integer)


class ArgumentTypeError(TypeError, ValueError):
    """An argument of the wrong type (a string, None, a bool where a number is expected, ...)."""


def is_real(value: Any) -> bool:
    """Whether ``value`` is a real number by the module's rule (a bool is not)."""
    return isinstance(value, REALS) and not isinstance(value, (bool, np.bool_))


def is_integer(value: Any) -> bool:
    """Whether ``value`` is an integer by the module's rule (a bool is not)."""
    return isinstance(value, INTEGERS) and not isinstance(value, (bool, np.bool_))


def _describe(low: float, high: float, low_open: bool = False) -> str:
    if low == -math.inf and high == math.inf:
        return ""
    if high == math.inf:
        return f" {'>' if low_open else '>='} {low:g}"
    return f" in {'(' if low_open else '['}{low:g}, {high:g}]"


def check_real(name: str, value: Any, low: float = -math.inf, high: float = math.inf, *, low_open: bool = False) -> float:
    """``value`` as a float if it is a finite real number in [low, high] ((low, high] when
    ``low_open``); ArgumentTypeError for a non-number, ValueError naming ``name`` and the range otherwise."""
    if not is_real(value):
        raise ArgumentTypeError(f"{name} must be a finite number{_describe(low, high, low_open)}, got {type(value).__name__} {value!r}")
    number = float(value)
    if not math.isfinite(number) or number < low or number > high or (low_open and number == low):
        raise ValueError(f"{name} must be a finite number{_describe(low, high, low_open)}, got {value!r}")
    return number


def check_number(name: str, value: Any, *, positive: bool = True, maximum: float = math.inf) -> float:
    """``value`` as a float; ValueError naming ``name`` unless it is a finite real number (not a
    bool) that is > 0, or >= 0 when ``positive`` is False, and at most ``maximum``."""
    kind = "positive" if positive else "non-negative"
    try:
        return check_real(name, value, 0.0, maximum, low_open=positive)
    except ArgumentTypeError:
        raise ArgumentTypeError(f"{name} must be a {kind} finite number, got {type(value).__name__} {value!r}") from None
    except ValueError:
        limit = "" if maximum == math.inf else f" at most {maximum:g}"
        raise ValueError(f"{name} must be a {kind} finite number{limit}, got {value!r}") from None


def check_integer(name: str, value: Any, low: int, high: int | None = None) -> int:
    """``value`` as an int if it is an integer (int or numpy integer, not a bool) in [low, high]."""
    span = f">= {low}" if high is None else f"in [{low}, {high}]"
    if not is_integer(value):
        raise ArgumentTypeError(f"{name} must be an integer {span}, got {type(value).__name__} {value!r}")
    if value < low or (high is not None and value > high):
        raise ValueError(f"{name} must be an integer {span}, got {value!r}")
    return int(value)


def check_range(name: str, bounds: Any, minimum: float = 0.0, maximum: float = math.inf) -> tuple[float, float]:
    """(low, high) as floats; ValueError naming ``name`` unless ``bounds`` is a pair of finite real
    numbers with minimum < low <= high <= maximum (minimum <= low when minimum > 0)."""
    span = f"{'0 <' if minimum == 0.0 else f'{minimum:g} <='} low <= high {'< inf' if maximum == math.inf else f'<= {maximum:g}'}"
    if isinstance(bounds, (str, bytes)) or not isinstance(bounds, (Sequence, np.ndarray)) or len(bounds) != 2:
        raise ArgumentTypeError(f"{name} must be a pair (low, high) with {span}, got {bounds!r}")
    if not all(is_real(b) for b in bounds):
        raise ArgumentTypeError(f"{name} must be a pair of numbers (low, high) with {span}, got {bounds!r}")
    low, high = float(bounds[0]), float(bounds[1])
    above_minimum = low > minimum if minimum == 0.0 else low >= minimum
    if not (math.isfinite(low) and math.isfinite(high) and above_minimum and low <= high <= maximum):
        raise ValueError(f"{name} must be a range {span}, got {bounds!r}")
    return low, high


def check_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """``value`` if it is one of the strings ``choices``; ValueError naming ``name`` and the choices."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"unknown {name} {value!r}; accepted: {', '.join(choices)}")
    return str(value)


def check_real_array(name: str, value: Any, shape: tuple[int | None, ...]) -> np.ndarray:
    """``value`` as a float64 array of ``shape`` (None: any length) of finite real numbers;
    ArgumentTypeError for strings, objects, complex or bool entries and for masked arrays (a masked
    entry has no value), ValueError for a wrong shape or a NaN or infinite entry. An ndarray subclass is
    read as the plain array of its values; float16 and float32 convert to float64 exactly, longdouble
    to the nearest float64 (one beyond float64's range is infinite, so refused)."""
    if np.ma.isMaskedArray(value):
        raise ArgumentTypeError(f"{name} must not be a masked array (a masked entry has no value); pass np.ma.filled(...) or a plain array")
    array = np.asarray(value)  # a plain ndarray: subclasses' arithmetic (np.matrix, ...) is not ours
    if array.dtype.kind not in "iuf":
        raise ArgumentTypeError(f"{name} must hold real numbers, got dtype {array.dtype} ({type(value).__name__})")
    if array.ndim != len(shape) or any(size is not None and size != actual for size, actual in zip(shape, array.shape, strict=True)):
        expected = "(" + ", ".join("n" if size is None else str(size) for size in shape) + ("," if len(shape) == 1 else "") + ")"
        raise ValueError(f"{name} must have shape {expected}, got shape {array.shape}")
    array = array.astype(np.float64, copy=False)
    finite = np.isfinite(array)
    if not finite.all():
        where = f" (rows {np.flatnonzero(~finite.reshape(len(array), -1).all(axis=1))[:10].tolist()})" if array.ndim > 1 else ""
        raise ValueError(f"{name} must be finite; got NaN or inf{where}")
    return array
