"""Stressors beyond the paper's slip and wind: measurement noise, latency, actuator lag, model mismatch.

The paper (section IV) measures perfectly and actuates instantly with the controller's own r and b.
A real robot does none of these; each stressor below is an environment argument, off (zero) by
default, and with all of them off the environment is bit for bit the default one, which reproduces
runs stored before the stressors existed (``tests/test_default_reference.py``). The paper is silent
on all four, so every formula here is our decision (README, assumptions 17-20):

- **Measurement noise** (``position_noise`` [m], ``heading_noise`` [rad], ``velocity_noise`` [m/s]):
  the observation is built from p + n_p, theta + n_theta and the ground velocity of eq. 23 plus
  n_v, each component independent N(0, sigma^2) at every observation (reset included). Reward,
  termination and ``info`` keep the true values. The normals are a counter-based stream: a key
  drawn per episode from the env's own generator (so the seed fixes them) hashed with the step
  count and the channel by SplitMix64 (Steele et al., OOPSLA 2014) and mapped by Box-Muller. So the
  noise of robot i at step k is the same in the single and the vector env whatever the order of
  autoresets, and N robots cost one numpy pass.
- **Latency** (``latency``, an integer k >= 0 of control periods): the command of step j acts over
  period j + k. The k pending commands are part of the state (``RobotState.pending_v/_omega``,
  newest first); at reset they hold the start's last command (v, omega), as if the robot had been
  commanded it for the last k periods.
- **Actuator lag** (``actuator_lag``, tau [s]): each wheel's speed w follows its commanded speed u
  (eq. 2-3 inverted with the nominal r, b) by w' = (u - w) / tau. With u held over the period the
  exact discretisation is w_{k+1} = u + (w_k - u) a with a = exp(-dt / tau), and the wheel's mean
  speed over the period is u + (w_k - u) (tau / dt) (1 - a); the mean is what the period applies
  (so the heading change, the integral of omega, is exact). The wheel limit then clips the mean and
  the lag's state (the motor cannot exceed it, so the lag does not wind up).
- **Model mismatch** (``model_mismatch``, a fraction m in [0, 1)): the robot's true wheel radius
  and half track are r (1 + delta_r) and b (1 + delta_b) while the controllers, the action box and
  the wheel-speed map keep the nominal r, b. The wheels turn at the speeds the nominal map asks for
  (eq. 2-3 inverted), the robot moves with the true body velocity (eq. 2-3 with the true r, b), and
  the observed applied (v, omega) is the odometry of the wheel speeds with the nominal r, b.

Per episode: the ``"random"`` scenario draws each stressor's level uniformly in [0, its argument]
(latency: an integer in {0, ..., k}; delta_r, delta_b: each in [-m, m]); ``"paper"`` and
``"nominal"`` apply the arguments themselves (delta_r = +m, delta_b = -m: a larger wheel and a
narrower track, both making the robot faster than the controller thinks).

Each argument has an upper bound (:data:`LARGEST_LEVELS`), far beyond any real robot's and the benchmark's sweeps,
that keeps the observation finite and the pending commands' memory bounded; a larger one is a ValueError naming it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import cached_property
from typing import Any

import numpy as np

from wmr_gym.dynamics import RobotGeometry, apply_wheel_limits, body_to_wheels, wheels_to_body
from wmr_gym.numerics import Batch, math_for
from wmr_gym.sampling import UniformDraws
from wmr_gym.validation import check_integer, check_number

NOISE_CHANNELS = 5
"""Measured quantities with noise: x, y, theta, x', y'."""

LARGEST_LEVELS = {"position_noise": 100.0, "heading_noise": 100.0, "velocity_noise": 100.0, "latency": 10_000,
                  "actuator_lag": 100.0}
"""Upper bounds of the stressor arguments: noise of 100 m, rad or m/s (a standard deviation beyond which an
observation says nothing, and ``1e308`` would overflow it to infinity), 10,000 periods of latency (100 s, ten
horizons; its pending commands are state), a lag of 100 s; ``model_mismatch`` is below 1."""
SAMPLE_DRAWS = 8
"""Uniform numbers :func:`sample` consumes per robot (only when a stressor is on)."""


@dataclass(frozen=True)
class StressorLevels:
    """The stressor arguments of the environment (see the module docstring), all off by default."""

    position_noise: float = 0.0
    heading_noise: float = 0.0
    velocity_noise: float = 0.0
    latency: int = 0
    actuator_lag: float = 0.0
    model_mismatch: float = 0.0

    def __post_init__(self) -> None:
        for name in ("position_noise", "heading_noise", "velocity_noise", "actuator_lag"):
            check_number(name, getattr(self, name), positive=False, maximum=LARGEST_LEVELS[name])
        check_integer("latency", self.latency, 0, LARGEST_LEVELS["latency"])
        check_number("model_mismatch", self.model_mismatch, positive=False)
        if not self.model_mismatch < 1.0:
            raise ValueError(f"model_mismatch must be a fraction in [0, 1), got {self.model_mismatch!r}")

    @cached_property
    def noisy(self) -> bool:
        """Whether a measurement noise is on (else :func:`measure` draws no normals)."""
        return any(level != 0 for level in (self.position_noise, self.heading_noise, self.velocity_noise))

    @cached_property
    def actuated(self) -> bool:
        """Whether latency, lag or mismatch is on (else :func:`actuate` is the wheel limits alone)."""
        return any(level != 0 for level in (self.latency, self.actuator_lag, self.model_mismatch))

    @cached_property
    def active(self) -> bool:
        """Whether any stressor is on (else the environment takes its stressor-free path)."""
        return self.noisy or self.actuated


STRESSOR_ARGUMENTS = tuple(f.name for f in fields(StressorLevels))
"""The environment arguments of the stressors."""


@dataclass(slots=True)
class Stressors:
    """One episode's stressors per robot (a float, or an array (N,)): noise standard deviations
    [m, rad, m/s], latency [periods, int], the lag's decay a = exp(-dt / tau) and mean weight
    (tau / dt)(1 - a) [-], true-to-nominal ratios of r and b [-], and the noise key (uint64)."""

    position_noise: Batch
    heading_noise: Batch
    velocity_noise: Batch
    latency: Any
    lag_decay: Batch
    lag_mean_weight: Batch
    r_scale: Batch
    b_scale: Batch
    noise_key: Any


def none(n: int) -> Stressors:
    """n robots without stressors."""
    zeros = np.zeros(n)
    return Stressors(zeros, zeros.copy(), zeros.copy(), np.zeros(n, dtype=np.int64), zeros.copy(), zeros.copy(), np.ones(n),
                     np.ones(n), np.zeros(n, dtype=np.uint64))  # fmt: skip


def lag_weights(tau: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Per lag tau [s] (>= 0): the decay a = exp(-dt / tau) and the period's mean weight (tau / dt)(1 - a) of the exactly
    discretised first-order lag (module docstring), both 0 at tau = 0 (the wheel follows its command within the period)."""
    periods = np.where(tau > 0.0, dt / np.where(tau > 0.0, tau, 1.0), np.inf)  # dt / tau
    decay = np.exp(-periods)
    return decay, (1.0 - decay) / periods


def sample(draws: UniformDraws, n: int, levels: StressorLevels, dt: float, randomized: bool) -> Stressors:
    """The stressors of n episodes: drawn in [0, level] when ``randomized``, else at the levels.

    Consumes SAMPLE_DRAWS columns of ``draws`` in every scenario when a stressor is on, none when
    all are off (so the stressor-free episodes are drawn exactly as before the stressors existed).
    """
    if not levels.active:
        return none(n)
    u = draws.uniform(0.0, 1.0, SAMPLE_DRAWS)
    share = u[:5] if randomized else np.ones((5, n))
    mismatch = levels.model_mismatch * (2.0 * u[5:7] - 1.0 if randomized else np.array([[1.0], [-1.0]]) * np.ones((2, n)))
    latency = np.minimum(np.floor(share[3] * (levels.latency + 1)), levels.latency).astype(np.int64)
    decay, mean_weight = lag_weights(levels.actuator_lag * share[4], dt)
    return Stressors(
        position_noise=levels.position_noise * share[0],
        heading_noise=levels.heading_noise * share[1],
        velocity_noise=levels.velocity_noise * share[2],
        latency=latency,
        lag_decay=decay,
        lag_mean_weight=mean_weight,
        r_scale=1.0 + mismatch[0],
        b_scale=1.0 + mismatch[1],
        noise_key=(u[7] * 2.0**53).astype(np.uint64),
    )


@dataclass(frozen=True)
class Wheelbase:
    """The robot's true wheel radius r and half track b [m], one value per robot (eq. 2-3)."""

    r: Batch
    b: Batch


def true_wheelbase(geometry: RobotGeometry, stressors: Stressors) -> Wheelbase:
    """The nominal r, b scaled by the episode's model mismatch."""
    return Wheelbase(geometry.r * stressors.r_scale, geometry.b * stressors.b_scale)


@dataclass(slots=True)
class Actuation:
    """What one period applies: the true body velocity (v, omega) and the wheel speeds over the
    period, and the actuators' state after it (pending commands, newest first; the lagged motor
    speeds)."""

    v: Batch
    omega: Batch
    wheel_right: Batch
    wheel_left: Batch
    pending_v: Any
    pending_omega: Any
    motor_right: Batch
    motor_left: Batch


def initial_actuation(geometry: RobotGeometry, levels: StressorLevels, stressors: Stressors, v: np.ndarray, omega: np.ndarray) -> Actuation:
    """The start's last command (arrays (n,)) as applied in steady state: through the wheel limits,
    the motors at those wheel speeds, the last ``levels.latency`` commands all equal to it."""
    v_applied, omega_applied, right, left = apply_wheel_limits(geometry, v, omega)
    if levels.active:
        v_applied, omega_applied = wheels_to_body(true_wheelbase(geometry, stressors), right, left)
    pending = np.ones((levels.latency, 1))
    return Actuation(v_applied, omega_applied, right, left, pending * v, pending * omega, right, left)


def lagged(command: Any, motor: Any, weight: Any) -> Any:
    """u + (w - u) weight: the lag's (module docstring) mean speed over the period (``weight`` the mean weight) or its motor
    speed at the period's end (``weight`` the decay a), from the motor speed w at its start under the command u; on
    floats, arrays or CasADi symbols (:mod:`wmr_bench.bound` models the real loop with it)."""
    return command + (motor - command) * weight


def actuate(geometry: RobotGeometry, levels: StressorLevels, stressors: Stressors, state: Any, v_cmd: Batch, omega_cmd: Batch,
            ) -> Actuation:  # fmt: skip
    """One period's actuation of the (action-box clipped) command, from the actuators' ``state``
    (a ``RobotState``): latency, the nominal wheel map (eq. 2-3 inverted), actuator lag, wheel limits,
    and the true body velocity (eq. 2-3 with the true r, b). Without latency, lag and mismatch: the wheel limits alone."""
    if not levels.actuated:
        v, omega, right, left = apply_wheel_limits(geometry, v_cmd, omega_cmd)
        return Actuation(v, omega, right, left, state.pending_v, state.pending_omega, state.motor_right, state.motor_left)
    xp = math_for(v_cmd)
    history_v, history_omega = xp.push(v_cmd, state.pending_v), xp.push(omega_cmd, state.pending_omega)
    depth = levels.latency
    right_cmd, left_cmd = body_to_wheels(geometry, xp.pick(history_v, stressors.latency), xp.pick(history_omega, stressors.latency))
    limit = geometry.wheel_speed_limit
    wheels, motors = [], []
    for command, motor in ((right_cmd, state.motor_right), (left_cmd, state.motor_left)):
        wheels.append(xp.clip(lagged(command, motor, stressors.lag_mean_weight), -limit, limit))  # the period's mean speed
        motors.append(xp.clip(lagged(command, motor, stressors.lag_decay), -limit, limit))  # w_{k+1} = u + (w_k - u) exp(-dt / tau)
    v, omega = wheels_to_body(true_wheelbase(geometry, stressors), *wheels)
    return Actuation(v, omega, *wheels, history_v[:depth], history_omega[:depth], *motors)


@dataclass(slots=True)
class Measurement:
    """What the robot's sensors report: pose (x, y) with the heading's cosine and sine, ground
    velocity (x', y'), and the odometry of the applied wheel speeds (v, omega) with the nominal r, b.
    Attribute names are ``RobotState``'s, which is its own measurement without stressors."""

    x: Batch
    y: Batch
    cos_theta: Batch
    sin_theta: Batch
    velocity_x: Batch
    velocity_y: Batch
    v: Batch
    omega: Batch


def measure(geometry: RobotGeometry, levels: StressorLevels, stressors: Stressors, state: Any) -> Any:
    """The measurement of ``state`` (a ``RobotState``): the state itself without stressors; without
    noise, the state with the heading's trigonometry of theta and the odometry of the wheel speeds."""
    if not levels.active:
        return state
    xp = math_for(state.x)
    v, omega = wheels_to_body(geometry, state.wheel_right, state.wheel_left)
    if not levels.noisy:
        return Measurement(state.x, state.y, xp.cos(state.theta), xp.sin(state.theta), state.velocity_x, state.velocity_y, v, omega)
    n_x, n_y, n_theta, n_vx, n_vy = standard_normals(xp, stressors.noise_key, state.steps)
    theta = state.theta + stressors.heading_noise * n_theta
    return Measurement(
        x=state.x + stressors.position_noise * n_x,
        y=state.y + stressors.position_noise * n_y,
        cos_theta=xp.cos(theta),
        sin_theta=xp.sin(theta),
        velocity_x=state.velocity_x + stressors.velocity_noise * n_vx,
        velocity_y=state.velocity_y + stressors.velocity_noise * n_vy,
        v=v,
        omega=omega,
    )


_MASK = 2**64 - 1
_GAMMA = 0x9E3779B97F4A7C15  # SplitMix64's increment, 2^64 / golden ratio


def _splitmix64(z: Any) -> Any:
    """SplitMix64's output function of a 64-bit integer (Python int or uint64 array)."""
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


def standard_normals(xp: Any, key: Any, steps: Any) -> tuple[Batch, ...]:
    """NOISE_CHANNELS independent N(0, 1) per robot for observation number ``steps`` of the episode
    with noise ``key``: the uniforms u_j = SplitMix64(key + (16 steps + j) gamma) in (0, 1], two per
    normal, Box-Muller sqrt(-2 ln u_1) cos(2 pi u_2)."""
    base = xp.uint64(steps) * 16
    uniforms = [((_splitmix64((key + (base + j) * _GAMMA) & _MASK) >> 11) + 1) * 2.0**-53 for j in range(2 * NOISE_CHANNELS)]
    return tuple(xp.sqrt(-2.0 * xp.log(u_1)) * xp.cos(2.0 * math.pi * u_2) for u_1, u_2 in zip(uniforms[::2], uniforms[1::2], strict=True))
