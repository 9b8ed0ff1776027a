"""Argument checks shared by the environment, the agents and the training code: a bad value raises
a ValueError that names the parameter, never a silent NaN later."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def check_number(name: str, value: Any, *, positive: bool = True) -> float:
    """``value`` as a float; ValueError naming ``name`` unless it is a finite real number (not a
    bool) that is > 0, or >= 0 when ``positive`` is False."""
    ok = isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (value <= 0 if positive else value < 0):
        raise ValueError(f"{name} must be a {'positive' if positive else 'non-negative'} finite number, got {value!r}")
    return float(value)


def check_range(name: str, bounds: Any) -> tuple[float, float]:
    """(low, high) as floats; ValueError naming ``name`` unless 0 < low <= high < inf."""
    try:
        low, high = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (low, high), got {bounds!r}") from None
    if not (0 < low <= high < math.inf):
        raise ValueError(f"{name} must be a range 0 < low <= high < inf, got {bounds!r}")
    return low, high
