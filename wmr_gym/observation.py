"""The observation layout, named once: every agent reads the observation through these indices.

The observation holds what a feedback controller may know, never the disturbance itself. World-frame
errors follow the paper's convention e = actual - reference (e_1, e_2 of eq. 22 and 26-27); the
robot-frame errors follow Kanayama's, reference - actual rotated into the robot frame. The
"measured" ground velocity is the robot's true x', y' (eq. 23, slip and wind included) at the
observation's time, as an odometry-plus-IMU or motion-capture estimate would give it; with the
stressors of :mod:`wmr_gym.stressors` on, position, heading and ground velocity carry measurement
noise and the applied (v, omega) is the wheels' odometry with the nominal r, b.
"""

from __future__ import annotations

import enum

import numpy as np

from wmr_gym.numerics import Batch, math_for
from wmr_gym.validation import check_real_array


class Obs(enum.IntEnum):
    """Index of each observation entry (units in brackets)."""

    ERROR_X = 0  # e_1 = x - x_r [m]
    ERROR_Y = 1  # e_2 = y - y_r [m]
    VELOCITY_ERROR_X = 2  # e_1' = x' - x_r', x' measured [m/s]
    VELOCITY_ERROR_Y = 3  # e_2' = y' - y_r' [m/s]
    COS_HEADING = 4  # cos(theta) [-]
    SIN_HEADING = 5  # sin(theta) [-]
    REF_VELOCITY_X = 6  # x_r' [m/s]
    REF_VELOCITY_Y = 7  # y_r' [m/s]
    REF_ACCELERATION_X = 8  # x_r'' [m/s^2]
    REF_ACCELERATION_Y = 9  # y_r'' [m/s^2]
    APPLIED_SPEED = 10  # v applied over the last step, after wheel limits [m/s]
    APPLIED_TURN_RATE = 11  # omega applied over the last step [rad/s]
    ROBOT_ERROR_X = 12  # x_e: (reference - actual) along the robot's heading [m]
    ROBOT_ERROR_Y = 13  # y_e: (reference - actual) to the robot's left [m]
    SIN_HEADING_ERROR = 14  # sin(theta_e), theta_e = atan2(y_r', x_r') - theta [-]
    COS_HEADING_ERROR = 15  # cos(theta_e) [-]


OBS_DIM = len(Obs)

OBSERVATION_LIMIT = 1e9
"""Magnitude at which agents saturate each observation entry (m, m/s, m/s^2): far beyond anything
the environment produces within its limits (errors end at 1e4 m, reference accelerations stay below
1e8 m/s^2), and low enough that no product in a control law overflows float64."""


def checked_observations(observation: object) -> tuple[np.ndarray, bool]:
    """An agent's input: (the batch (n, OBS_DIM) as float64, each entry saturated at
    +-OBSERVATION_LIMIT, and whether a single observation (OBS_DIM,) was given).

    TypeError (also a ValueError) unless the entries are real numbers; ValueError for a shape other
    than (OBS_DIM,) or (n, OBS_DIM), or a NaN or infinite entry."""
    single = np.ndim(observation) == 1
    batch = check_real_array("observation", np.atleast_2d(observation) if single else observation, (None, OBS_DIM))
    return np.clip(batch, -OBSERVATION_LIMIT, OBSERVATION_LIMIT), single


def observation_terms(
    error_x: Batch,
    error_y: Batch,
    velocity_error_x: Batch,
    velocity_error_y: Batch,
    cos_theta: Batch,
    sin_theta: Batch,
    ref_velocity_x: Batch,
    ref_velocity_y: Batch,
    ref_acceleration_x: Batch,
    ref_acceleration_y: Batch,
    v: Batch,
    omega: Batch,
) -> tuple[Batch, ...]:
    """The observation's entries in :class:`Obs` order, from the heading's cosine c and sine s.

    theta_e = theta_r - theta with theta_r = atan2(y_r', x_r'), by the angle-difference identities:
    sin(theta_e) = (y_r' c - x_r' s) / |p_r'|, cos(theta_e) = (x_r' c + y_r' s) / |p_r'|, and
    theta_r = 0 (atan2's convention) where the reference is at rest.
    """
    xp = math_for(cos_theta)
    c, s = cos_theta, sin_theta
    ref_speed = xp.hypot(ref_velocity_x, ref_velocity_y)
    moving = ref_speed > 0.0
    inverse_speed = 1.0 / xp.where(moving, ref_speed, 1.0)
    return (
        error_x,
        error_y,
        velocity_error_x,
        velocity_error_y,
        c,
        s,
        ref_velocity_x,
        ref_velocity_y,
        ref_acceleration_x,
        ref_acceleration_y,
        v,
        omega,
        -(c * error_x + s * error_y),
        s * error_x - c * error_y,
        xp.where(moving, (ref_velocity_y * c - ref_velocity_x * s) * inverse_speed, -s),
        xp.where(moving, (ref_velocity_x * c + ref_velocity_y * s) * inverse_speed, c),
    )
