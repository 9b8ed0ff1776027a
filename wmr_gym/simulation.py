"""One control period of the robot, from command to observation and reward, for any batch size.

The single environment runs these functions on Python floats, the vector environment on arrays of
shape (N,): one implementation of the physics for both (see :mod:`wmr_gym.numerics`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from wmr_gym.disturbances import Disturbance
from wmr_gym.dynamics import advance_pose, apply_wheel_limits, ground_velocity
from wmr_gym.numerics import Batch, math_for
from wmr_gym.observation import observation_terms
from wmr_gym.scenarios import EpisodeStart, WMRConfig
from wmr_gym.trajectories import Reference


@dataclass(slots=True)
class RobotState:
    """Step count and time [s]; pose (x, y, theta) and the heading's cosine and sine; applied
    (v, omega) and wheel speeds over the last step; the true wind (p_x, p_y) and ground velocity
    (x', y') of eq. 23 at time t."""

    steps: Any
    t: Batch
    x: Batch
    y: Batch
    theta: Batch
    cos_theta: Batch
    sin_theta: Batch
    v: Batch
    omega: Batch
    wheel_right: Batch
    wheel_left: Batch
    wind_x: Batch
    wind_y: Batch
    velocity_x: Batch
    velocity_y: Batch


@dataclass(slots=True)
class Feedback:
    """What the robot's new state shows: observation entries, reward, episode end, and the
    reference position and error for analysis."""

    terms: tuple[Batch, ...]
    reward: Batch
    terminated: Any
    truncated: Any
    ref_x: Batch
    ref_y: Batch
    error_x: Batch
    error_y: Batch


def initial_state(config: WMRConfig, start: EpisodeStart) -> RobotState:
    """Arrays (n,) of the robots' state at t = 0; the start's last action passes the wheel limits."""
    n = len(start.x)
    v, omega, right, left = apply_wheel_limits(config.geometry, start.v, start.omega)
    return _settled(np.zeros(n, dtype=np.int64), np.zeros(n), start.x, start.y, start.theta, v, omega, right, left, start.disturbance)


def advance(config: WMRConfig, state: RobotState, disturbance: Disturbance, v_cmd: Batch, omega_cmd: Batch) -> RobotState:
    """The state one period later with the command held: clip to the action box, wheel limits,
    eq. 23 integrated exactly, true ground velocity at the new time."""
    geometry = config.geometry
    xp = math_for(state.x)
    v_cmd = xp.clip(v_cmd, -geometry.max_speed, geometry.max_speed)
    omega_cmd = xp.clip(omega_cmd, -geometry.max_turn_rate, geometry.max_turn_rate)
    v, omega, right, left = apply_wheel_limits(geometry, v_cmd, omega_cmd)
    x, y, theta = advance_pose(state.x, state.y, state.theta, v, omega, disturbance, state.t, config.dt)
    steps = state.steps + 1
    return _settled(steps, steps * config.dt, x, y, theta, v, omega, right, left, disturbance)


def _settled(steps, t, x, y, theta, v, omega, right, left, disturbance: Disturbance) -> RobotState:
    """The state with its heading trigonometry, wind and ground velocity (eq. 23) at time t."""
    xp = math_for(theta)
    c, s = xp.cos(theta), xp.sin(theta)
    wind_x, wind_y = disturbance.wind(t)
    velocity_x, velocity_y = ground_velocity(c, s, v, disturbance, wind_x, wind_y)
    return RobotState(steps, t, x, y, theta, c, s, v, omega, right, left, wind_x, wind_y, velocity_x, velocity_y)


def feedback(config: WMRConfig, state: RobotState, reference: Reference, previous_v: Batch | None) -> Feedback:
    """Observation entries, reward and episode end of ``state``; previous_v (the applied speed of the
    step before, None at reset) gives v' for the effort term."""
    xp = math_for(state.x)
    ref_x, ref_y, ref_vx, ref_vy, ref_ax, ref_ay = reference.evaluate(state.t)
    error_x, error_y = state.x - ref_x, state.y - ref_y
    terms = observation_terms(
        error_x, error_y, state.velocity_x - ref_vx, state.velocity_y - ref_vy, state.cos_theta, state.sin_theta,
        ref_vx, ref_vy, ref_ax, ref_ay, state.v, state.omega,
    )  # fmt: skip
    v_rate = 0.0 * state.v if previous_v is None else (state.v - previous_v) / config.dt
    return Feedback(
        terms=terms,
        reward=config.reward(error_x, error_y, v_rate, state.omega),
        terminated=xp.hypot(error_x, error_y) > config.max_position_error,
        truncated=state.steps >= config.max_episode_steps,
        ref_x=ref_x,
        ref_y=ref_y,
        error_x=error_x,
        error_y=error_y,
    )


def disturbance_now(disturbance: Disturbance, state: RobotState) -> dict[str, Batch]:
    """The true disturbance acting over the last step (for plots, never for agents): slip
    velocities v_t, v_s (eq. 24), angular slip omega_s and wind p_x, p_y at time t (eq. 23)."""
    v_t, v_s = disturbance.slip_velocities(state.v)
    return {"v_t": v_t, "v_s": v_s, "omega_s": disturbance.omega_s + 0.0 * state.v, "p_x": state.wind_x, "p_y": state.wind_y}


def as_float32(terms: tuple[Batch, ...]) -> np.ndarray:
    """The observation vector (OBS_DIM,) or batch (N, OBS_DIM) from its entries."""
    observation = np.array(terms, dtype=np.float32)
    return observation if observation.ndim == 1 else observation.T  # (N, OBS_DIM), column-major: no copy
