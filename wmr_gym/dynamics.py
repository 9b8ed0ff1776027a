"""Uncertain kinematics of the differential-drive WMR (paper eq. 1-4 and 23-25).

Every function takes one value per robot (:data:`wmr_gym.numerics.Batch`: a float, or an array of
shape (N,)), so one implementation serves the single environment and the vector environment.
No Gymnasium here. Units: metres, seconds, radians; wheel speeds in rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

from wmr_gym.disturbances import Disturbance
from wmr_gym.numerics import Batch, math_for
from wmr_gym.validation import check_real

GEOMETRY_LIMITS = {"r": (0.005, 2.0), "b": (0.005, 5.0), "wheel_speed_limit": (0.0, 1000.0)}
"""Accepted [low, high] of the wheel radius [m], half track [m] and wheel speed limit [rad/s] (low 0: exclusive)."""


@dataclass(frozen=True)
class RobotGeometry:
    """Wheel radius ``r`` [m], half wheel track ``b`` [m] (2b between the wheels, paper section II)
    and the limit [rad/s] at which each wheel's speed saturates.

    The default limit of 60 rad/s allows |v| <= 6 m/s and |omega| <= 40 rad/s: the paper scenario's
    wind of 3 m/s per axis makes the flatness controllers command |v| up to about 4 m/s.
    Limits (:data:`GEOMETRY_LIMITS`): r in [0.005, 2] m, b in [0.005, 5] m, wheel_speed_limit in
    (0, 1000] rad/s, so |v| <= 2000 m/s and |omega| <= 4e5 rad/s at the extremes.
    """

    r: float = 0.1
    b: float = 0.15
    wheel_speed_limit: float = 60.0

    def __post_init__(self) -> None:
        for name, (low, high) in GEOMETRY_LIMITS.items():
            object.__setattr__(self, name, check_real(name, getattr(self, name), low, high, low_open=low == 0.0))

    @cached_property
    def max_speed(self) -> float:
        """Largest forward speed [m/s] the wheels allow (both wheels at the limit)."""
        return self.r * self.wheel_speed_limit

    @cached_property
    def max_turn_rate(self) -> float:
        """Largest turn rate [rad/s] the wheels allow (wheels at opposite limits)."""
        return self.r * self.wheel_speed_limit / self.b


def body_to_wheels(geometry: RobotGeometry, v: Batch, omega: Batch) -> tuple[Batch, Batch]:
    """Right and left wheel speeds (omega_r, omega_l): eq. 2-3 solved for the wheels."""
    return (v + geometry.b * omega) / geometry.r, (v - geometry.b * omega) / geometry.r


def wheels_to_body(geometry: RobotGeometry, right: Batch, left: Batch) -> tuple[Batch, Batch]:
    """Body velocities (v, omega) from wheel speeds: eq. 2 and eq. 3."""
    return 0.5 * geometry.r * (right + left), 0.5 * geometry.r * (right - left) / geometry.b


def apply_wheel_limits(geometry: RobotGeometry, v: Batch, omega: Batch) -> tuple[Batch, Batch, Batch, Batch]:
    """Commanded (v, omega) -> wheel speeds, each clipped at the limit on its own, -> applied (v, omega).

    Returns (v, omega, omega_r, omega_l) as applied. Clipping each wheel separately (not scaling
    both) is what a wheel's motor driver does; it can change the commanded curvature.
    """
    xp = math_for(v)
    limit = geometry.wheel_speed_limit
    right, left = body_to_wheels(geometry, v, omega)
    right, left = xp.clip(right, -limit, limit), xp.clip(left, -limit, limit)
    v, omega = wheels_to_body(geometry, right, left)
    return v, omega, right, left


def ground_velocity(
    cos_theta: Batch, sin_theta: Batch, v: Batch, disturbance: Disturbance, wind_x: Batch, wind_y: Batch
) -> tuple[Batch, Batch]:
    """World-frame velocity (x', y') of eq. 23 with slip v_t = k_t v, v_s = k_s v (eq. 24) and the
    wind (p_x, p_y) = disturbance.wind(t), given the heading's cosine and sine."""
    along = v * (1.0 + disturbance.k_t)
    across = v * disturbance.k_s
    return along * cos_theta + across * sin_theta + wind_x, along * sin_theta - across * cos_theta + wind_y


def advance_pose(
    x: Batch, y: Batch, theta: Batch, v: Batch, omega: Batch, disturbance: Disturbance, t: Batch, dt: float
) -> tuple[Batch, Batch, Batch]:
    """Pose (x, y, theta) after ``dt`` of eq. 23 with (v, omega) held from time t, integrated exactly
    (:func:`exact_step` with the heading's trigonometry and the wind's integral computed directly)."""
    xp = math_for(theta)
    drift_x, drift_y = disturbance.wind_displacement(t, t + dt)
    return exact_step(x, y, theta, xp.cos(theta), xp.sin(theta), v, omega, disturbance, dt, drift_x, drift_y)[:3]


def exact_step(
    x: Batch, y: Batch, theta: Batch, cos_theta: Batch, sin_theta: Batch, v: Batch, omega: Batch, disturbance: Disturbance,
    dt: float, drift_x: Batch, drift_y: Batch, xp: Any = None,
) -> tuple[Batch, Batch, Batch, Batch, Batch]:  # fmt: skip
    """(x, y, theta, cos theta, sin theta) after ``dt`` of eq. 23 with (v, omega) held, given the
    heading's cosine and sine and the wind's integral (drift_x, drift_y) over the step.

    With the action held and constant slip the heading is linear in time (eq. 23, third row):
    theta(t + tau) = theta + Omega tau, Omega = omega + omega_s. In complex form z = x + i y eq. 23
    reads z' = (a - i c) exp(i theta) + p(t) with a = (1 + k_t) v and c = k_s v, whose integral over
    the step is (a - i c) dt exp(i (theta + h)) sinc(h), h = Omega dt / 2, plus the wind's own
    closed-form integral. sinc keeps the straight-line limit Omega -> 0 exact. exp(i (theta + h))
    and the new heading's exp(i (theta + 2 h)) are exp(i theta) turned by h and by h again: one
    cosine and one sine per step. ``xp``: the namespace of cos, sin and sinc_of (default: ``math_for(theta)``;
    :mod:`wmr_bench.bound` passes one of CasADi symbols, so its whole-episode problem steps by this very function).
    """
    xp = math_for(theta) if xp is None else xp
    half_turn = 0.5 * (omega + disturbance.omega_s) * dt
    cos_half, sin_half = xp.cos(half_turn), xp.sin(half_turn)
    chord = dt * xp.sinc_of(sin_half, half_turn)
    cos_mid = cos_theta * cos_half - sin_theta * sin_half
    sin_mid = sin_theta * cos_half + cos_theta * sin_half
    along = chord * v * (1.0 + disturbance.k_t)
    across = chord * v * disturbance.k_s
    return (
        x + along * cos_mid + across * sin_mid + drift_x,
        y + along * sin_mid - across * cos_mid + drift_y,
        theta + 2.0 * half_turn,
        cos_mid * cos_half - sin_mid * sin_half,
        sin_mid * cos_half + cos_mid * sin_half,
    )
