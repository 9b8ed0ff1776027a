"""Scalar-or-array arithmetic, so that the model's equations are written once.

The equations in :mod:`wmr_gym.dynamics`, :mod:`wmr_gym.disturbances`, :mod:`wmr_gym.trajectories`,
:mod:`wmr_gym.observation` and :mod:`wmr_gym.reward` use only arithmetic operators and the functions
of one of the two namespaces below. On Python floats (the single environment) they run through
:mod:`math`, at a few tens of nanoseconds an operation; on numpy arrays of shape (N,) (the vector
environment) through numpy, one call for all N robots.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

import numpy as np

Batch = float | np.ndarray
"""One value per robot: a Python float for one robot, or an array of shape (N,)."""


class ScalarMath:
    """The functions the model needs, on Python floats."""

    cos = staticmethod(math.cos)
    sin = staticmethod(math.sin)
    tanh = staticmethod(math.tanh)
    hypot = staticmethod(math.hypot)
    abs = staticmethod(abs)

    @staticmethod
    def sinc(u: float) -> float:
        """sin(u) / u, 1 at u = 0."""
        return math.sin(u) / u if u != 0.0 else 1.0

    @staticmethod
    def clip(x: float, low: float, high: float) -> float:
        return low if x < low else high if x > high else x

    @staticmethod
    def where(condition: bool, a: float, b: float) -> float:
        return a if condition else b


class ArrayMath:
    """The same functions, on numpy arrays."""

    cos = np.cos
    sin = np.sin
    tanh = np.tanh
    hypot = np.hypot
    abs = np.abs
    clip = np.clip
    where = np.where

    @staticmethod
    def sinc(u: np.ndarray) -> np.ndarray:
        """sin(u) / u, 1 at u = 0 (numpy's sinc is normalized by pi)."""
        return np.sinc(u / np.pi)


def math_for(value: Batch) -> type[ScalarMath] | type[ArrayMath]:
    """The namespace that computes on ``value``'s kind."""
    return ScalarMath if isinstance(value, float) else ArrayMath


def robot_slice(record: Any, index: Any) -> Any:
    """A copy of a dataclass of arrays (robot index last) keeping the robots at ``index``."""
    return type(record)(**{f.name: getattr(record, f.name)[..., index] for f in fields(record)})


def copy_robots(target: Any, source: Any, index: Any, source_index: Any = None) -> None:
    """target's robots at ``index`` = source's robots at ``source_index`` (default: the same index),
    for dataclasses of arrays with the robot index last."""
    taken = index if source_index is None else source_index
    for f in fields(target):
        getattr(target, f.name)[..., index] = getattr(source, f.name)[..., taken]


def single_robot(record: Any) -> Any:
    """The first robot of a dataclass of arrays as Python numbers (per-component fields as tuples)."""
    return type(record)(**{f.name: _python(getattr(record, f.name)[..., 0]) for f in fields(record)})


def _python(value: np.ndarray) -> Any:
    item = value.tolist()
    return tuple(item) if isinstance(item, list) else item
