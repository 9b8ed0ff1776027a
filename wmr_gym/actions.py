"""The action box: physical (v [m/s], omega [rad/s]) or normalized [-1, 1]^2, and the one map between them.

``action_scale="physical"`` (the default) takes body velocities as in ROS ``cmd_vel``, within
|v| <= r * wheel_speed_limit and |omega| <= r * wheel_speed_limit / b (eq. 2-3 at the wheel limit).
``action_scale="normalized"`` takes a in [-1, 1]^2, what stable-baselines3 and Gymnasium's checkers
recommend (a Gaussian policy starts at mean 0 with unit noise), and maps it linearly,

    v = clip(a_0, -1, 1) * max_speed,    omega = clip(a_1, -1, 1) * max_turn_rate,

rounded to float32 (the action box's type), so a = 0 is standing still and a = +-1 the box's edges.
The env then applies its clipping and wheel limits as for a physical command; ``info`` and the
observation report the applied (v, omega) in physical units either way. ``wmr_train``'s rescaling
wrappers (a scale below the bounds) apply this same map.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from wmr_gym.dynamics import RobotGeometry
from wmr_gym.numerics import ArrayMath

ACTION_SCALES = ("physical", "normalized")
"""Accepted values of the env's ``action_scale`` argument."""


def normalized_action_space() -> spaces.Box:
    """A new [-1, 1]^2 box (each env its own: a space carries its sampling generator)."""
    return spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)



def physical_action_space(geometry: RobotGeometry) -> spaces.Box:
    """The box of (v, omega) commands [m/s, rad/s] the wheel limits allow."""
    high = np.array([geometry.max_speed, geometry.max_turn_rate], dtype=np.float32)
    return spaces.Box(-high, high, dtype=np.float32)


def to_physical(normalized_action: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """(..., 2) actions in [-1, 1] (clipped there first) -> (v, omega) = action * scale, float32."""
    return (ArrayMath.clip(normalized_action, -1.0, 1.0) * scale).astype(np.float32)
