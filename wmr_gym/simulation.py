"""One control period of the robot, from command to observation and reward, for any batch size.

The single environment runs these functions on Python floats, the vector environment on arrays of
shape (N,): one implementation of the physics for both (see :mod:`wmr_gym.numerics`).

What a step knew is carried over rather than recomputed: the state holds the phasors
exp(i (W t + phi)) of the reference's and the wind's sinusoids at its time t (arrays only: on
floats the sinusoids are evaluated directly and the phasor fields are None, see
:mod:`wmr_gym.numerics`), and the heading's cosine and sine; a step turns each by its rotor
(exp(i W dt), exp(i Omega dt)) instead of evaluating sines and cosines. Each turn rounds at about 1e-16, so every :data:`ANCHOR_PERIOD`
periods the caller asks for an anchored step, which computes them directly from t and theta: the
round-off then never accumulates over more than ANCHOR_PERIOD products (README, Performance).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from wmr_gym.disturbances import Disturbance
from wmr_gym.dynamics import exact_step, ground_velocity
from wmr_gym.numerics import Batch, math_for
from wmr_gym.observation import observation_terms
from wmr_gym.scenarios import EpisodeStart, WMRConfig
from wmr_gym.stressors import Stressors, actuate, initial_actuation, measure
from wmr_gym.trajectories import Reference

ANCHOR_PERIOD = 64
"""Periods between anchored steps (sinusoids and heading trigonometry computed directly)."""


@dataclass(slots=True)
class RobotState:
    """Step count and time [s]; pose (x, y, theta) and the heading's cosine and sine; applied
    (v, omega) and wheel speeds over the last step; the true wind (p_x, p_y) and ground velocity
    (x', y') of eq. 23 at time t; the phasors exp(i (W t + phi)) at t of the reference's sinusoids
    per axis and of the wind's, with the episode's rotors exp(i W dt) and the wind's step integrals
    integral_0^dt exp(i W tau) dtau (per component, see :mod:`wmr_gym.numerics`; None on floats);
    the actuators' state (:mod:`wmr_gym.stressors`): the commands still pending under latency,
    newest first ((latency, N)), and the lagged motor speeds."""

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
    ref_phasor_x: Any
    ref_phasor_y: Any
    wind_phasor: Any
    ref_rotor_x: Any
    ref_rotor_y: Any
    wind_rotor: Any
    wind_step: Any
    pending_v: Any
    pending_omega: Any
    motor_right: Batch
    motor_left: Batch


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
    a = initial_actuation(config.geometry, config.stressors, start.stressors, start.v, start.omega)
    v = a.v
    zeros = np.zeros(n)
    sinusoids = sinusoids_at(config, start.reference, start.disturbance, zeros)
    c, s = np.cos(start.theta), np.sin(start.theta)
    wind_x, wind_y = start.disturbance.wind_at(sinusoids["wind_phasor"], zeros)
    velocity_x, velocity_y = ground_velocity(c, s, v, start.disturbance, wind_x, wind_y)
    return RobotState(np.zeros(n, dtype=np.int64), zeros, start.x, start.y, start.theta, c, s, v, a.omega, a.wheel_right, a.wheel_left,
                      wind_x, wind_y, velocity_x, velocity_y, **sinusoids, pending_v=a.pending_v, pending_omega=a.pending_omega,
                      motor_right=a.motor_right, motor_left=a.motor_left)  # fmt: skip


def sinusoids_at(config: WMRConfig, reference: Reference, disturbance: Disturbance, t: Batch) -> dict[str, Any]:
    """The state's phasors at time t, computed directly, and the episode's rotors and step integrals."""
    xp = math_for(t)
    dt = config.dt
    return dict(
        zip(("ref_phasor_x", "ref_phasor_y", "wind_phasor"), _phasors_at(reference, disturbance, t), strict=True),
        ref_rotor_x=xp.rotors(reference.frequency_x, dt),
        ref_rotor_y=xp.rotors(reference.frequency_y, dt),
        wind_rotor=xp.rotors(disturbance.wind_frequency, dt),
        wind_step=xp.phasor_integrals(disturbance.wind_frequency, dt),
    )


def _phasors_at(reference: Reference, disturbance: Disturbance, t: Batch) -> tuple[Any, Any, Any]:
    """exp(i (W t + phi)) of the reference's x and y sinusoids and of the wind's, computed directly."""
    xp = math_for(t)
    return (
        xp.phasors(reference.frequency_x, reference.phase_x, t),
        xp.phasors(reference.frequency_y, reference.phase_y, t),
        xp.phasors(disturbance.wind_frequency, disturbance.wind_phase, t),
    )


def advance(
    config: WMRConfig, state: RobotState, disturbance: Disturbance, reference: Reference, stressors: Stressors, v_cmd: Batch,
    omega_cmd: Batch, anchor: bool = False,
) -> RobotState:  # fmt: skip
    """The state one period later with the command held: clip to the action box, the actuators
    (latency, lag, wheel limits, true r and b: :func:`wmr_gym.stressors.actuate`), eq. 23 integrated
    exactly, true ground velocity at the new time. The phasors and the heading's trigonometry are
    turned by their rotors, or, when ``anchor``, computed directly."""
    geometry = config.geometry
    xp = math_for(state.x)
    v_cmd = xp.clip(v_cmd, -geometry.max_speed, geometry.max_speed)
    omega_cmd = xp.clip(omega_cmd, -geometry.max_turn_rate, geometry.max_turn_rate)
    a = actuate(geometry, config.stressors, stressors, state, v_cmd, omega_cmd)
    v, omega, right, left = a.v, a.omega, a.wheel_right, a.wheel_left
    drift_x, drift_y = disturbance.displacement_at(state.wind_phasor, state.wind_step, state.t, config.dt)
    x, y, theta, c, s = exact_step(state.x, state.y, state.theta, state.cos_theta, state.sin_theta, v, omega, disturbance, config.dt,
                                   drift_x, drift_y)  # fmt: skip
    steps = state.steps + 1
    t = steps * config.dt
    if anchor:
        c, s = xp.cos(theta), xp.sin(theta)
        phasor_x, phasor_y, wind_phasor = _phasors_at(reference, disturbance, t)
    else:
        phasor_x, phasor_y, wind_phasor = xp.turned(
            (state.ref_phasor_x, state.ref_phasor_y, state.wind_phasor), (state.ref_rotor_x, state.ref_rotor_y, state.wind_rotor)
        )
    wind_x, wind_y = disturbance.wind_at(wind_phasor, t)
    velocity_x, velocity_y = ground_velocity(c, s, v, disturbance, wind_x, wind_y)
    return RobotState(steps, t, x, y, theta, c, s, v, omega, right, left, wind_x, wind_y, velocity_x, velocity_y, phasor_x, phasor_y,
                      wind_phasor, state.ref_rotor_x, state.ref_rotor_y, state.wind_rotor, state.wind_step, a.pending_v, a.pending_omega,
                      a.motor_right, a.motor_left)  # fmt: skip


def feedback(config: WMRConfig, state: RobotState, reference: Reference, previous_v: Batch | None, stressors: Stressors) -> Feedback:
    """Observation entries, reward and episode end of ``state``; previous_v (the applied speed of the
    step before, None at reset) gives v' for the effort term. The observation is what the sensors
    measure (:func:`wmr_gym.stressors.measure`), its world-frame error clipped at the bound no episode
    reaches (:mod:`wmr_gym.bounds`); reward, episode end and errors are the true ones."""
    xp = math_for(state.x)
    ref_x, ref_y, ref_vx, ref_vy, ref_ax, ref_ay = reference.at(state.t, state.ref_phasor_x, state.ref_phasor_y)
    error_x, error_y = state.x - ref_x, state.y - ref_y
    seen = measure(config.geometry, config.stressors, stressors, state)
    limit = config.observation_limits.error  # never reached within an episode (wmr_gym.bounds)
    terms = observation_terms(
        xp.clip(seen.x - ref_x, -limit, limit), xp.clip(seen.y - ref_y, -limit, limit), seen.velocity_x - ref_vx,
        seen.velocity_y - ref_vy, seen.cos_theta, seen.sin_theta, ref_vx, ref_vy, ref_ax, ref_ay, seen.v, seen.omega,
    )  # fmt: skip
    v_rate = 0.0 * state.v if previous_v is None else (state.v - previous_v) / config.dt
    reward = config.reward(error_x, error_y, v_rate, state.omega)
    terminated = xp.hypot(error_x, error_y) > config.max_position_error
    if config.reward.objective_lambda is not None:  # a diverged episode is charged the rest of its horizon
        reward = reward + xp.where(terminated, config.reward.divergence_charge(error_x, error_y, state.steps), 0.0)
    return Feedback(
        terms=terms,
        reward=reward,
        terminated=terminated,
        truncated=state.steps < 0 if config.max_episode_steps is None else state.steps >= config.max_episode_steps,  # None: never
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
