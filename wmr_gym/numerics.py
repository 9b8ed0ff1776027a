"""Scalar-or-array arithmetic, so that the model's equations are written once.

The equations in :mod:`wmr_gym.dynamics`, :mod:`wmr_gym.disturbances`, :mod:`wmr_gym.trajectories`,
:mod:`wmr_gym.observation` and :mod:`wmr_gym.reward` use only arithmetic operators and the functions
of one of the two namespaces below. On Python floats (the single environment) they run through
:mod:`math`, at a few tens of nanoseconds an operation; on numpy arrays of shape (N,) (the vector
environment) through numpy, one call for all N robots.

Sums of sinusoids, sum_j A_j cos(W_j t + phi_j), are evaluated in the way that is cheapest for
each kind. On arrays they are carried as phasors z_j = exp(i (W_j t + phi_j)), a complex array
(K, N): their value and derivatives at t are real and imaginary parts of sums over the components,
and one period later they are z_j exp(i W_j dt), a product instead of a sine and a cosine (see
:mod:`wmr_gym.simulation` for the re-anchoring that bounds the round-off). On floats a Python
object per phasor costs more than math.cos, so ScalarMath evaluates the sinusoids directly from
t and carries no phasor (None): the functions below take both and use what their kind needs.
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
    log = staticmethod(math.log)
    sqrt = staticmethod(math.sqrt)
    abs = staticmethod(abs)
    log1p = staticmethod(math.log1p)
    asinh = staticmethod(math.asinh)
    maximum = staticmethod(max)
    uint64 = staticmethod(int)

    @staticmethod
    def clip(x: float, low: float, high: float) -> float:
        return low if x < low else high if x > high else x

    @staticmethod
    def where(condition: bool, a: float, b: float) -> float:
        return a if condition else b

    @staticmethod
    def push(value: float, queue: tuple[float, ...]) -> tuple[float, ...]:
        """(value, *queue): a queue of past values, newest first, with ``value`` in front."""
        return (value, *queue)

    @staticmethod
    def pick(history: tuple[float, ...], index: int) -> float:
        """history[index]."""
        return history[index]

    @staticmethod
    def sinc_of(sin_u: float, u: float) -> float:
        """sin(u) / u from a known sin(u), 1 at u = 0."""
        return sin_u / u if u != 0.0 else 1.0

    @staticmethod
    def phasors(*_: Any) -> None:
        """No phasors on floats (see the module docstring); so too for rotors and phasor_integrals."""
        return None

    rotors = phasor_integrals = phasors

    @staticmethod
    def turned(phasors: tuple, rotors: tuple) -> tuple:
        """Each group of phasors turned by its rotors: none on floats."""
        return (None,) * len(phasors)

    # strict=False: zip's length check costs more than these sums of one to three terms

    @staticmethod
    def cosine_sums(phasor: None, t: float, frequency: tuple, phase: tuple, weight_x: tuple, weight_y: tuple) -> tuple[float, float]:
        """(sum_j wx_j cos(W_j t + phi_j), sum_j wy_j cos(W_j t + phi_j))."""
        total_x = total_y = 0.0
        for w, phi, w_x, w_y in zip(frequency, phase, weight_x, weight_y, strict=False):
            c = math.cos(w * t + phi)
            total_x += w_x * c
            total_y += w_y * c
        return total_x, total_y

    @staticmethod
    def integral_sums(
        phasor: None, integral: None, t: float, dt: float, frequency: tuple, phase: tuple, weight_x: tuple, weight_y: tuple
    ) -> tuple[float, float]:
        """integral over [t, t + dt] of the two cosine_sums: sum_j w_j (sin(W_j (t + dt) + phi_j) - sin(W_j t + phi_j)) / W_j."""
        total_x = total_y = 0.0
        for w, phi, w_x, w_y in zip(frequency, phase, weight_x, weight_y, strict=False):
            gain = (math.sin(w * (t + dt) + phi) - math.sin(w * t + phi)) / w
            total_x += w_x * gain
            total_y += w_y * gain
        return total_x, total_y

    @staticmethod
    def sinusoid_sum(phasor: None, t: float, amplitude: tuple, frequency: tuple, phase: tuple) -> tuple[float, float, float]:
        """f = sum_j A_j cos(W_j t + phi_j) and its time derivatives f', f''."""
        value = rate = acceleration = 0.0
        for a, w, phi in zip(amplitude, frequency, phase, strict=False):
            angle = w * t + phi
            c = a * math.cos(angle)
            value += c
            rate -= a * w * math.sin(angle)
            acceleration -= c * w * w
        return value, rate, acceleration


class ArrayMath:
    """The same functions, on numpy arrays."""

    cos = np.cos
    sin = np.sin
    tanh = np.tanh
    log = np.log
    sqrt = np.sqrt
    abs = np.abs
    log1p = np.log1p
    asinh = np.arcsinh
    maximum = np.maximum

    @staticmethod
    def uint64(value: np.ndarray) -> np.ndarray:
        return np.asarray(value, dtype=np.uint64)

    @staticmethod
    def push(value: np.ndarray, queue: np.ndarray) -> np.ndarray:
        """(L + 1, N): the queue (L, N) of past values, newest first, with ``value`` (N,) in front."""
        return np.concatenate((value[None], queue))

    @staticmethod
    def pick(history: np.ndarray, index: np.ndarray) -> np.ndarray:
        """history[index[i], i] for each robot i."""
        return np.take_along_axis(history, index[None], axis=0)[0]

    @staticmethod
    def turned(phasors: tuple[np.ndarray, ...], rotors: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
        """Each group of phasors turned by its rotors: z exp(i W dt)."""
        return tuple(z * r for z, r in zip(phasors, rotors, strict=True))

    @staticmethod
    def where(condition: np.ndarray, a: Batch, b: Batch) -> np.ndarray:
        """np.where, returning ``a`` itself when it is a full array and the condition holds everywhere
        (the common case, at the cost of one reduction instead of a selection)."""
        if isinstance(a, np.ndarray) and a.shape == condition.shape and condition.all():
            return a
        return np.where(condition, a, b)

    @staticmethod
    def hypot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """sqrt(x^2 + y^2): numpy's hypot guards against overflow at several times the cost, and
        the model's values are far from overflowing."""
        return np.sqrt(x * x + y * y)

    @staticmethod
    def clip(x: np.ndarray, low: float, high: float) -> np.ndarray:
        """np.clip's result, without its dispatch overhead."""
        return np.minimum(np.maximum(x, low), high)

    @staticmethod
    def sinc(u: np.ndarray) -> np.ndarray:
        """sin(u) / u, 1 at u = 0 (numpy's sinc is normalized by pi)."""
        return np.sinc(u / np.pi)

    @staticmethod
    def sinc_of(sin_u: np.ndarray, u: np.ndarray) -> np.ndarray:
        """sin(u) / u from a known sin(u), 1 at u = 0."""
        nonzero = u != 0.0
        if nonzero.all():
            return sin_u / u
        return np.where(nonzero, sin_u / np.where(nonzero, u, 1.0), 1.0)

    @staticmethod
    def phasors(frequency: np.ndarray, phase: np.ndarray, t: np.ndarray) -> np.ndarray:
        """exp(i (W_j t + phi_j)) of each component, (K, N)."""
        return np.exp(1j * (frequency * t + phase))

    @staticmethod
    def rotors(frequency: np.ndarray, dt: float) -> np.ndarray:
        """exp(i W_j dt): a phasor's factor over a time dt."""
        return np.exp(1j * (frequency * dt))

    @staticmethod
    def phasor_integrals(frequency: np.ndarray, dt: float) -> np.ndarray:
        """integral_0^dt exp(i W_j tau) dtau = dt exp(i W_j dt / 2) sinc(W_j dt / 2), exact as W_j -> 0."""
        return dt * np.exp(0.5j * (frequency * dt)) * ArrayMath.sinc(0.5 * frequency * dt)

    @staticmethod
    def cosine_sums(
        phasor: np.ndarray, t: np.ndarray, frequency: np.ndarray, phase: np.ndarray, weight_x: np.ndarray, weight_y: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(sum_j wx_j cos(W_j t + phi_j), sum_j wy_j cos(W_j t + phi_j)) from the phasors at t: sum_j w_j Re z_j."""
        part = phasor.real
        return _rows_added(weight_x * part), _rows_added(weight_y * part)

    @staticmethod
    def integral_sums(
        phasor: np.ndarray, integral: np.ndarray, t: np.ndarray, dt: float, frequency: np.ndarray, phase: np.ndarray,
        weight_x: np.ndarray, weight_y: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """integral over [t, t + dt] of the two cosine_sums, sum_j w_j Re(z_j(t) integral_0^dt exp(i W_j tau) dtau),
        from the phasors at t and ``integral`` (:meth:`phasor_integrals`)."""
        return ArrayMath.cosine_sums(phasor * integral, t, frequency, phase, weight_x, weight_y)

    @staticmethod
    def sinusoid_sum(
        phasor: np.ndarray, t: np.ndarray, amplitude: np.ndarray, frequency: np.ndarray, phase: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """f = sum_j A_j cos(W_j t + phi_j) and its time derivatives f', f'' from the phasors z_j at t:
        sum A Re z, -sum A W Im z, -sum A W^2 Re z; (K, N) -> (N,)."""
        c = amplitude * phasor.real
        rate = amplitude * frequency
        rate *= phasor.imag
        acceleration = c * frequency
        acceleration *= frequency
        return _rows_added(c), -_rows_added(rate), -_rows_added(acceleration)


def _rows_added(value: np.ndarray) -> np.ndarray:
    """The sum of the K rows of ``value`` (K, N): K - 1 additions, faster than a reduction over axis 0."""
    total = value[0]
    for row in value[1:]:
        total = total + row
    return total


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
