"""Action maps: how a policy's [-1, 1]^2 action becomes the env's (v, omega).

Three maps, each usable by any stable-baselines3 algorithm through an env wrapper (a single env:
``ResidualAction``, ``AccelerationAction``, ``VelocityAction``, usable as rl-zoo3's ``env_wrapper``; an SB3 VecEnv:
``VecResidualAction``, ``VecAccelerationAction``, ``VecVelocityAction``, which ``wmr train`` applies to the native vector
env), and by the trained agent, which rebuilds the map from its card (:func:`from_description`):

- **Residual** over a classical agent (``ResidualMap``): (v, omega) = base(obs) + bound * a, with
  a clipped to [-1, 1]^2, the base any ``wmr_baselines.make_agent`` name with optional gains, the
  bound [m/s, rad/s] per axis. A zero policy acts exactly as the base. With ``base_limit`` (the env's
  action box) the base's command is clipped to it first: the env clips it there anyway, but a
  flatness law's command, singular at v = 0, can lie far beyond (BSMC's turn rate at a standing
  start: hundreds of rad/s), where no residual within its bound would change what is applied. The base sees the raw
  observation and keeps its own state (STSMC's integral term), reset at each episode's start.
  With ``observe_base`` the policy also sees the base's command: its input is the observation
  followed by (v_base, omega_base), so that a residual can act on what the base is about to do
  (for instance smooth its jumps), which it could otherwise only re-derive from the observation.
  With ``history`` H the policy also sees the commands sent in the last H periods (each through the env's
  action box, newest first; before the base's command): under a latency of up to H periods, the commands in
  flight, which no observation shows; with ``observation_history`` K, the K observations before this one (newest
  first, after the observation): over them a policy can average out the measurement noise (assumption 36). At an
  episode's start the commands sent are the start's last command (the applied (v, omega) observed, which the env holds
  pending) and the earlier observations the first one. A delay-compensated base (``LAW-predicted``,
  :class:`wmr_baselines.prediction.Predicted`) is told each period what was sent, its own command plus the
  residual (``Predicted.with_sent``), so that it predicts over the commands the robot received.
- **Acceleration** (``AccelerationMap``), the dynamic extension of eq. 12: the policy commands
  u = (v', omega) = (a_0 max_acceleration, a_1 max_turn_rate) and the map integrates
  v_k = v_{k-1} + v' dt by explicit Euler from the observed applied speed (``Obs.APPLIED_SPEED``),
  as the flatness agents do (assumption 11), so wheel saturation cannot wind it up. The effort
  P_avg of eq. 42 is then the mean of what the policy commands, |u|^2, wherever the wheel limits
  do not cut in. With ``error_scale`` the policy's input is the observation followed by its errors
  in log scale (``ErrorFeatures``).
- **Velocity** (``VelocityMap``): (v, omega) = (a_0 max_speed, a_1 max_turn_rate), the plain rescaling of
  :func:`wmr_gym.actions.to_physical`, with the acceleration map's ``error_scale`` features: what a learner from
  scratch commands when it should see millimetres and decimetres alike (docs/learning.md). With ``error_memory`` tau
  [s] (either command map) the policy also sees the world-frame errors' exponentially weighted mean over the last tau
  seconds in the same log scale (``ErrorMemory``; the map's state, restarted with each episode). With
  ``reference_motion`` (either command map) it also sees the reference's own unicycle motion (v_r, w_r, v_r') of
  eq. 10-11 (``ReferenceMotion``): the feedforward every law of this package computes from the observation, which an
  MLP would otherwise have to approximate, a ratio, to the precision of a millimetre in steady state.

A map turns a raw observation batch into the policy's input and a context (``prepare``, which
advances the base agent's state) and the policy's action into the env's command (``command``).
A map's ``describe()`` is plain JSON; the model card records it and the fingerprint hashes it
(:func:`wmr_gym.fingerprint.fingerprint`), so a model is never run through another map than its own.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from wmr_gym.actions import normalized_action_space, to_physical
from wmr_gym.dynamics import RobotGeometry
from wmr_gym.observation import OBS_DIM, OBSERVATION_LIMIT, Obs
from wmr_gym.validation import check_number
from wmr_train.action_scaling import physical_config


class ResidualMap:
    """(v, omega) = base(obs) + bound * clip(a, -1, 1); ``base``: a ``make_agent`` name, ``base_gains``
    its keyword arguments, ``bound``: (v [m/s], omega [rad/s]) the residual's reach per axis."""

    kind = "residual"

    def __init__(self, base: str, bound: Any, base_gains: dict[str, Any] | None = None, observe_base: bool = False,
                 base_limit: Any = None, history: int = 0, observation_history: int = 0, dt: float = 0.01) -> None:  # fmt: skip
        from wmr_baselines import make_agent
        from wmr_baselines.prediction import Predicted

        if not isinstance(observe_base, bool):
            raise ValueError(f"residual observe_base must be true or false, got {observe_base!r}")
        for name, value in (("history", history), ("observation_history", observation_history)):
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_HISTORY:
                raise ValueError(f"residual {name} must be an integer number of periods in [0, {MAX_HISTORY}], got {value!r}")
        self.observe_base = observe_base
        self.history, self.observation_history = history, observation_history
        self.extra_observations = OBS_DIM * observation_history + 2 * history + (2 if observe_base else 0)

        from wmr_baselines import LEARNED

        if not isinstance(base, str):
            raise ValueError(f"residual base must be an agent name (wmr_baselines.make_agent), got {base!r}")
        if base in LEARNED:  # a learned base may be a residual itself, down to this very model: a classical law only
            raise ValueError(f"residual base must be a classical agent, not the learned agent {base!r}")
        if np.shape(bound) != (2,):
            raise ValueError(f"residual bound must be 2 numbers (v [m/s], omega [rad/s]), got {bound!r}")
        self.bound = np.array([check_number("residual bound", float(b), positive=False) for b in bound])
        if base_limit is not None and np.shape(base_limit) != (2,):
            raise ValueError(f"residual base_limit must be 2 numbers (v [m/s], omega [rad/s]), got {base_limit!r}")
        self.base_limit = None if base_limit is None else np.array([check_number("residual base_limit", float(b)) for b in base_limit])
        self.base_name = base
        self.base_gains = dict(base_gains or {})
        self.base = make_agent(base, dt=dt, **self.base_gains)
        self.predicted_base = isinstance(self.base, Predicted)
        self.tracks_sent = history > 0 or observation_history > 0 or self.predicted_base
        """Whether the map's state carries the commands sent (then: the base's state, the last max(H, 1) commands
        (v, omega), newest first, the last K observations, newest first); else the map's state is the base's alone,
        as before the histories existed."""
        geometry = self.base.loop.geometry if self.predicted_base else RobotGeometry()
        self.box = np.array([geometry.max_speed, geometry.max_turn_rate])
        self._base_dim = int(getattr(self.base, "state_dim", 0))
        self._sent_depth = max(history, 1)

    def extra_bounds(self, action_space: spaces.Box, observation_space: spaces.Box | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The box of what the policy sees beside the observation: the earlier observations, the observation space's
        (``observation_space``, needed with ``observation_history``), then the commands sent and the base's command with
        ``observe_base``, the env's action space per command."""
        count = self.history + (1 if self.observe_base else 0)
        low, high = np.tile(action_space.low, count), np.tile(action_space.high, count)
        if self.observation_history:
            if observation_space is None:
                raise ValueError("a residual map with observation_history needs the observation space for its policy's input box")
            low = np.concatenate((np.tile(observation_space.low, self.observation_history), low))
            high = np.concatenate((np.tile(observation_space.high, self.observation_history), high))
        return low, high

    def describe(self) -> dict[str, Any]:
        described = {"kind": self.kind, "base": self.base_name, "base_gains": self.base_gains, "bound": [float(b) for b in self.bound]}
        if self.observe_base:
            described["observe_base"] = True
        if self.base_limit is not None:
            described["base_limit"] = [float(b) for b in self.base_limit]
        if self.history:
            described["history"] = self.history
        if self.observation_history:
            described["observation_history"] = self.observation_history
        return described

    def prepare(self, observation: np.ndarray, state: Any, episode_start: np.ndarray | None):
        """(policy input (n, 16 [+ 2]), context: the base's command (n, 2), the base's next state) for raw
        observations (n, 16). With :attr:`tracks_sent` the context is the pair (the base's command, the map's next
        state), into which :meth:`command` writes the command it sends."""
        if not self.tracks_sent:
            base, state = self.base.predict(observation, state=state, episode_start=episode_start)
            return self._policy_input(observation, None, self._limited(base)), self._limited(base), state
        n, depth, seen = len(observation), self._sent_depth, OBS_DIM * self.observation_history
        if state is None:
            base_state, sent, past, starts = None, np.zeros((n, 2 * depth)), np.zeros((n, seen)), np.ones(n, dtype=bool)
        else:
            state = np.asarray(state, dtype=np.float64).reshape(n, self._base_dim + 2 * depth + seen)
            base_state = state[:, : self._base_dim] if self._base_dim else None
            sent, past = state[:, self._base_dim : self._base_dim + 2 * depth].copy(), state[:, self._base_dim + 2 * depth :].copy()
            starts = np.zeros(n, dtype=bool) if episode_start is None else np.asarray(episode_start, dtype=bool).reshape(n)
        # at an episode's start the env holds the start's last command pending, observed as the applied (v, omega)
        sent[starts] = np.tile(observation[starts][:, [Obs.APPLIED_SPEED, Obs.APPLIED_TURN_RATE]], depth)
        past[starts] = np.tile(observation[starts], self.observation_history)
        if self.predicted_base and base_state is not None:
            base_state = self.base.with_sent(base_state, sent[:, 0], sent[:, 1])
        base, base_state = self.base.predict(observation, state=base_state, episode_start=starts if state is not None else None)
        base = self._limited(base)
        parts = [np.zeros((n, 0))] if base_state is None else [np.asarray(base_state, dtype=np.float64)]
        following = np.concatenate((observation, past[:, : seen - OBS_DIM]), axis=1) if seen else past  # this one joins the past
        next_state = np.concatenate((*parts, sent, following), axis=1)
        policy_input = self._policy_input(np.concatenate((observation, past), axis=1), sent[:, : 2 * self.history], base)
        return policy_input, (base, next_state), next_state

    def last_sent(self, state: np.ndarray) -> np.ndarray:
        """The newest command sent (n, 2) that the map's ``state`` (with :attr:`tracks_sent`) holds."""
        return np.asarray(state)[:, self._base_dim : self._base_dim + 2]

    def _limited(self, base: np.ndarray) -> np.ndarray:
        base = base.astype(np.float64)
        if self.base_limit is not None:  # what the env applies of it (it clips out-of-box commands): a residual then always acts
            base = np.clip(base, -self.base_limit, self.base_limit)
        return base

    def _policy_input(self, observation: np.ndarray, sent: np.ndarray | None, base: np.ndarray) -> np.ndarray:
        """The observation, then the commands sent (newest first), then the base's command with ``observe_base`` (last:
        :meth:`action_of` reads it there)."""
        parts = [observation, *([sent] if sent is not None and sent.shape[1] else []), *([base] if self.observe_base else [])]
        return np.concatenate(parts, axis=1) if len(parts) > 1 else observation

    def command(self, observation: np.ndarray, context: Any, action: np.ndarray) -> np.ndarray:
        """The env's (v, omega) (n, 2) float32: the base's command plus the bounded residual; with :attr:`tracks_sent`,
        recorded (through the env's action box, which it then passes) as the newest command sent in the map's state."""
        base, state = context if self.tracks_sent else (context, None)
        command = (base + self.bound * np.clip(action, -1.0, 1.0)).astype(np.float32)
        if state is not None:
            sent = state[:, self._base_dim : self._base_dim + 2 * self._sent_depth]
            sent[:, 2:] = sent[:, :-2].copy()
            sent[:, :2] = np.clip(command, -self.box, self.box).astype(np.float32)
        return command

    def action_of(self, policy_input: np.ndarray, command: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`command`: the action (n, 2) in [-1, 1]^2 whose command is ``command`` (v, omega) (n, 2),
        (command - base) / bound, clipped where a command is beyond the residual's reach. The base's command is read
        from the policy's input (its last two entries), so the map must observe it (``observe_base``): a stateful
        base's command along a rollout is the wrapper's, not one recomputed here."""
        if not self.observe_base:
            raise ValueError("a residual map is inverted only with observe_base: true (the base's command is then in the policy's input)")
        base = policy_input[:, -2:]
        return np.clip((command - base) / self.bound, -1.0, 1.0)


MAX_HISTORY = 100
"""The longest history of commands sent (periods) a residual map carries: one second at dt = 0.01 s."""

ERROR_FEATURES = (Obs.ERROR_X, Obs.ERROR_Y, Obs.ROBOT_ERROR_X, Obs.ROBOT_ERROR_Y, Obs.VELOCITY_ERROR_X, Obs.VELOCITY_ERROR_Y)
"""The observation entries a map with an ``error_scale`` adds in log scale (:class:`ErrorFeatures`)."""
ERROR_RATE = 10.0
"""[1/s]: the velocity errors' scale is ``error_scale`` times this rate (an error closed in a tenth of a second)."""


class ErrorFeatures:
    """What a map with an ``error_scale`` [m] adds to the policy's input: asinh(e / error_scale) of the world- and
    robot-frame position errors, and asinh(e' / (error_scale :data:`ERROR_RATE`)) of the velocity errors, linear
    within the scale and logarithmic beyond, so that one network resolves the millimetres of a tracker in steady state
    and the decimetres of a start alike (normalized linearly, a 0.5 mm error is a hundredth of the errors' spread)."""

    def __init__(self, error_scale: float) -> None:
        self.error_scale = check_number("error_scale", error_scale)
        # each of ERROR_FEATURES' scale: error_scale [m] for the positions, times ERROR_RATE for the velocities [m/s]
        self.scales = np.array([self.error_scale] * 4 + [self.error_scale * ERROR_RATE] * 2)

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """(n, 6) features of raw observations (n, 16)."""
        return np.arcsinh(observation[:, list(ERROR_FEATURES)] / self.scales)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The box of the features: asinh of the saturated observation (``OBSERVATION_LIMIT``) over its scale."""
        high = np.arcsinh(OBSERVATION_LIMIT / self.scales)
        return -high, high


class ErrorMemory:
    """What a map with an ``error_memory`` tau [s] adds to the policy's input after its :class:`ErrorFeatures`: the
    world-frame position errors' exponentially weighted mean over the last tau seconds, in the same log scale,
    asinh(z / error_scale), with z_k = a z_{k-1} + (1 - a) e_k, a = exp(-dt / tau), and z = 0 before an episode's
    first period. z is a leaky integral of the errors (times 1 / tau): over it a feedback policy can act as a PI law
    does and cancel a slowly varying disturbance (slip, wind) that a law of the current error alone meets with a
    standing error. Its recursion is the exact discretization of tau z' = e - z for e held over a period, so a policy
    trained at one control period sees the same memory at a shorter one."""

    def __init__(self, error_memory: float, error_scale: float, dt: float) -> None:
        self.error_memory = check_number("error_memory", error_memory)
        self.error_scale = error_scale
        self.decay = math.exp(-dt / self.error_memory)

    def __call__(self, observation: np.ndarray, state: Any, episode_start: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """(the features (n, 2), the next state: z (n, 2)) of raw observations (n, 16) and the state before (None: all
        robots start)."""
        errors = observation[:, list(MEMORY_ERRORS)]
        if state is None:
            state = np.zeros_like(errors)
        else:
            state = np.array(state, dtype=np.float64).reshape(errors.shape)
            if episode_start is not None:
                state[np.asarray(episode_start, dtype=bool).reshape(-1)] = 0.0
        state = self.decay * state + (1.0 - self.decay) * errors
        return np.arcsinh(state / self.error_scale), state

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The box of the features: a mean of saturated errors (``OBSERVATION_LIMIT``) in log scale."""
        high = np.full(len(MEMORY_ERRORS), np.arcsinh(OBSERVATION_LIMIT / self.error_scale))
        return -high, high


MEMORY_ERRORS = (Obs.ERROR_X, Obs.ERROR_Y)
"""The observation entries whose weighted mean a map with an ``error_memory`` adds (:class:`ErrorMemory`): the
world-frame errors of the flat outputs x, y (eq. 8)."""


REFERENCE_MOTION_LIMITS = (RobotGeometry().max_speed, RobotGeometry().max_turn_rate, 100.0)
"""Where :class:`ReferenceMotion` clips v_r [m/s], w_r [rad/s] and v_r' [m/s^2]: the wheels' reach in speed and
turn rate (a reference beyond it cannot be tracked), and a tangential acceleration 10 times the flatness agents'
bound (the randomized references stay within 5 m/s^2)."""


class ReferenceMotion:
    """What a map with ``reference_motion`` adds to the policy's input: the reference's unicycle motion read from the
    observation's p_r' and p_r'' (:func:`wmr_baselines.robot_frame.robot_frame`): its speed v_r = |p_r'| (eq. 10),
    turn rate w_r = (x_r' y_r'' - y_r' x_r'') / v_r^2 (eq. 11) and tangential acceleration v_r', each clipped to
    :data:`REFERENCE_MOTION_LIMITS`. They are the reference's own inputs (v_r, the dynamic extension's u_1 = v_r' of
    eq. 12, w_r), no control law: the policy still has to learn every feedback gain."""

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """(n, 3) features (v_r, w_r, v_r') of raw observations (n, 16)."""
        from wmr_baselines.robot_frame import robot_frame

        frame = robot_frame(observation)
        high = np.array(REFERENCE_MOTION_LIMITS)
        return np.clip(np.stack((frame.v_r, frame.w_r, frame.v_r_rate), axis=1), -high, high)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The box of the features: v_r in [0, its limit], the others within their limits."""
        high = np.array(REFERENCE_MOTION_LIMITS)
        return np.array([0.0, -high[1], -high[2]]), high


class CommandMap:
    """A map whose command is the policy's action scaled per axis, its input the observation, with an ``error_scale``
    followed by its :class:`ErrorFeatures`, with an ``error_memory`` also the errors' weighted mean
    (:class:`ErrorMemory`), with ``reference_motion`` then the reference's motion (:class:`ReferenceMotion`);
    subclasses say what the scaled action commands (:meth:`command`)."""

    kind = ""
    scale_names = ("", "")

    def __init__(self, scale: tuple[float, float], error_scale: float | None, dt: float, error_memory: float | None = None,
                 reference_motion: bool = False) -> None:  # fmt: skip
        self.scale = np.array([check_number(name, value) for name, value in zip(self.scale_names, scale, strict=True)])
        self.features = None if error_scale is None else ErrorFeatures(error_scale)
        self.error_scale = None if error_scale is None else self.features.error_scale
        self.dt = check_number("dt", dt)
        if error_memory is not None and error_scale is None:
            raise ValueError("error_memory needs an error_scale: the errors' mean is seen in the errors' log scale")
        self.memory = None if error_memory is None else ErrorMemory(error_memory, self.error_scale, self.dt)
        if not isinstance(reference_motion, bool):
            raise ValueError(f"reference_motion must be true or false, got {reference_motion!r}")
        self.motion = ReferenceMotion() if reference_motion else None
        self.extra_observations = ((0 if error_scale is None else len(ERROR_FEATURES)) + (0 if error_memory is None else len(MEMORY_ERRORS))
                                   + (len(REFERENCE_MOTION_LIMITS) if reference_motion else 0))  # fmt: skip

    def describe(self) -> dict[str, Any]:
        described = {"kind": self.kind, **{name: float(value) for name, value in zip(self.scale_names, self.scale, strict=True)}}
        if self.error_scale is not None:
            described["error_scale"] = self.error_scale
        if self.memory is not None:
            described["error_memory"] = self.memory.error_memory
        if self.motion is not None:
            described["reference_motion"] = True
        return described

    def extra_bounds(self, action_space: spaces.Box) -> tuple[np.ndarray, np.ndarray]:
        """The box of the error features (:meth:`ErrorFeatures.bounds`), then of the memory's (:meth:`ErrorMemory.bounds`),
        then of the reference's motion (:meth:`ReferenceMotion.bounds`), each where the map has it."""
        boxes = [part.bounds() for part in (self.features, self.memory, self.motion) if part is not None]
        return np.concatenate([low for low, _ in boxes]), np.concatenate([high for _, high in boxes])

    def prepare(self, observation: np.ndarray, state: Any, episode_start: np.ndarray | None):
        """(the observation, followed by its error features with an ``error_scale``, the errors' mean with an
        ``error_memory`` and the reference's motion with ``reference_motion``, as the policy's input; no context; the
        memory's next state, else the state as given)."""
        if self.extra_observations == 0:
            return observation, None, state
        parts = [observation] + ([] if self.features is None else [self.features(observation)])
        if self.memory is not None:
            remembered, state = self.memory(observation, state, episode_start)
            parts.append(remembered)
        if self.motion is not None:
            parts.append(self.motion(observation))
        return np.concatenate(parts, axis=1), None, state


class VelocityMap(CommandMap):
    """(v, omega) = clip(a, -1, 1) * (max_speed [m/s], max_turn_rate [rad/s]): the env's own body-velocity command
    (eq. 1's inputs), rescaled as :func:`wmr_gym.actions.to_physical`, by default at the env's bounds (6 m/s,
    40 rad/s); with ``error_scale`` the policy also sees the errors in log scale (:class:`ErrorFeatures`)."""

    kind = "velocity"
    scale_names = ("max_speed", "max_turn_rate")

    def __init__(self, max_speed: float = RobotGeometry().max_speed, max_turn_rate: float = RobotGeometry().max_turn_rate,
                 error_scale: float | None = None, dt: float = 0.01, error_memory: float | None = None,
                 reference_motion: bool = False) -> None:  # fmt: skip
        super().__init__((max_speed, max_turn_rate), error_scale, dt, error_memory, reference_motion)

    def command(self, observation: np.ndarray, context: Any, action: np.ndarray) -> np.ndarray:
        return to_physical(action, self.scale)

    def action_of(self, observation: np.ndarray, command: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`command`: command / scale, clipped where a command is beyond the box."""
        return np.clip(command / self.scale, -1.0, 1.0)


class AccelerationMap(CommandMap):
    """u = (v', omega) = clip(a, -1, 1) * (max_acceleration [m/s^2], max_turn_rate [rad/s]);
    v = observed applied v + v' dt (eq. 12). With ``error_scale`` [m] the policy also sees the errors in log scale
    (:class:`ErrorFeatures`)."""

    kind = "acceleration"
    scale_names = ("max_acceleration", "max_turn_rate")

    def __init__(self, max_acceleration: float = 10.0, max_turn_rate: float = 40.0, error_scale: float | None = None,
                 dt: float = 0.01, error_memory: float | None = None, reference_motion: bool = False) -> None:  # fmt: skip
        super().__init__((max_acceleration, max_turn_rate), error_scale, dt, error_memory, reference_motion)

    def command(self, observation: np.ndarray, context: Any, action: np.ndarray) -> np.ndarray:
        u = np.clip(action, -1.0, 1.0) * self.scale
        v = observation[:, Obs.APPLIED_SPEED] + u[:, 0] * self.dt  # eq. 12, explicit Euler
        return np.stack((v, u[:, 1]), axis=1).astype(np.float32)

    def action_of(self, observation: np.ndarray, command: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`command`: the action (n, 2) in [-1, 1]^2 whose command is ``command`` (v, omega)
        (n, 2) from ``observation``, v' = (v - applied v) / dt (eq. 12), clipped where a command is out of reach."""
        rate = (command[:, 0] - observation[:, Obs.APPLIED_SPEED]) / self.dt
        return np.clip(np.stack((rate, command[:, 1]), axis=1) / self.scale, -1.0, 1.0)


MAPS = {ResidualMap.kind: ResidualMap, AccelerationMap.kind: AccelerationMap, VelocityMap.kind: VelocityMap}


def from_description(description: dict[str, Any], dt: float) -> ResidualMap | CommandMap:
    """The map a card's ``action_map`` describes; ValueError naming what is wrong."""
    if not isinstance(description, dict) or description.get("kind") not in MAPS:
        raise ValueError(f"action_map must be a mapping with kind one of {sorted(MAPS)}, got {description!r}")
    kwargs = {key: value for key, value in description.items() if key != "kind"}
    try:
        return MAPS[description["kind"]](**kwargs, dt=dt)
    except TypeError as error:
        raise ValueError(f"action_map {description!r}: {error}") from None


def _check_action_space(space: spaces.Box) -> None:
    if not isinstance(space, spaces.Box) or space.shape != (2,):
        raise ValueError(f"env action space must be a Box of shape (2,) (v, omega), got {space}")


def policy_observation_space(observation_space: spaces.Box, action_space: spaces.Box, action_map: Any) -> spaces.Box:
    """The policy's input space: the env's, followed by the box of what the map adds (the base's command, the errors
    in log scale)."""
    if action_map.extra_observations == 0:
        return observation_space
    extra_low, extra_high = (action_map.extra_bounds(action_space, observation_space) if isinstance(action_map, ResidualMap)
                             else action_map.extra_bounds(action_space))  # fmt: skip
    low = np.concatenate((observation_space.low, extra_low)).astype(np.float32)
    high = np.concatenate((observation_space.high, extra_high)).astype(np.float32)
    return spaces.Box(low, high, dtype=np.float32)


class MappedAction(gym.Wrapper):
    """A single WMRSlip-v0 env acting from [-1, 1]^2 through an action map (raw observations in)."""

    def __init__(self, env: gym.Env, action_map: ResidualMap | CommandMap) -> None:
        super().__init__(env)
        _check_action_space(env.action_space)
        self.action_map = action_map
        self.action_space = normalized_action_space()
        self.observation_space = policy_observation_space(env.observation_space, env.action_space, action_map)
        self._observation: np.ndarray | None = None
        self._context: Any = None
        self._state: Any = None

    def _prepared(self, observation: np.ndarray) -> np.ndarray:
        self._observation = observation[None].astype(np.float64)
        policy_input, self._context, self._state = self.action_map.prepare(self._observation, self._state, None)
        return policy_input[0].astype(np.float32)

    def reset(self, **kwargs: Any):
        observation, info = self.env.reset(**kwargs)
        self._state = None
        return self._prepared(observation), info

    def step(self, action: Any):
        if self._observation is None:
            raise RuntimeError("call reset() before step()")
        command = self.action_map.command(self._observation, self._context, np.asarray(action, dtype=np.float64)[None])
        observation, reward, terminated, truncated, info = self.env.step(command[0])
        return self._prepared(observation), reward, terminated, truncated, info


class VecMappedAction(VecEnvWrapper):
    """An SB3 VecEnv of WMRSlip-v0 robots acting from [-1, 1]^2 (n_envs, 2) through an action map;
    a robot whose episode ended (SB3 resets it in the same step) restarts the map's state, and its
    ``terminal_observation`` becomes the policy's input too (for SB3's bootstrap of truncations)."""

    def __init__(self, venv: VecEnv, action_map: ResidualMap | CommandMap) -> None:
        _check_action_space(venv.action_space)
        self.action_map = action_map
        super().__init__(venv, observation_space=policy_observation_space(venv.observation_space, venv.action_space, action_map),
                         action_space=normalized_action_space())  # fmt: skip
        self._observation: np.ndarray | None = None
        self._context: Any = None
        self._state: Any = None

    def _prepared(self, observation: np.ndarray, episode_start: np.ndarray) -> np.ndarray:
        self._observation = np.asarray(observation, dtype=np.float64)
        policy_input, self._context, self._state = self.action_map.prepare(self._observation, self._state, episode_start)
        return policy_input.astype(np.float32)

    def reset(self) -> np.ndarray:
        self._state = None
        return self._prepared(self.venv.reset(), np.ones(self.num_envs, dtype=bool))

    def last_sent(self) -> np.ndarray:
        """The commands (n, 2) sent in the last period (a residual map that records them: ``ResidualMap.tracks_sent``;
        after a reset, the start's last command)."""
        if not getattr(self.action_map, "tracks_sent", False) or self._state is None:
            raise ValueError("last_sent needs a reset residual map that records the commands sent (history, observation_history or a "
                             "-predicted base)")  # fmt: skip
        return self.action_map.last_sent(self._state)

    def step_async(self, actions: np.ndarray) -> None:
        if self._observation is None:
            raise RuntimeError("call reset() before step()")
        self.venv.step_async(self.action_map.command(self._observation, self._context, np.asarray(actions, dtype=np.float64)))

    def step_wait(self):
        observation, reward, done, info = self.venv.step_wait()
        if self.action_map.extra_observations:
            for i in np.flatnonzero(done):
                if "terminal_observation" in info[i]:
                    last = np.asarray(info[i]["terminal_observation"], dtype=np.float64)[None]
                    state = None if self._state is None else self._state[i : i + 1]
                    info[i]["terminal_observation"] = self.action_map.prepare(last, state, None)[0][0].astype(np.float32)
        return self._prepared(observation, np.asarray(done, dtype=bool)), reward, done, info


def _dt(env_or_venv: Any) -> float:
    return physical_config(env_or_venv).dt


class ResidualAction(MappedAction):
    """``MappedAction`` with a :class:`ResidualMap` (YAML: ``wmr_train.action_map.ResidualAction: {base, bound}``)."""

    def __init__(self, env: gym.Env, base: str, bound: Any, base_gains: dict[str, Any] | None = None, observe_base: bool = False,
                 base_limit: Any = None, history: int = 0, observation_history: int = 0) -> None:  # fmt: skip
        super().__init__(env, ResidualMap(base, bound, base_gains, observe_base, base_limit, history, observation_history, dt=_dt(env)))


class VecResidualAction(VecMappedAction):
    def __init__(self, venv: VecEnv, base: str, bound: Any, base_gains: dict[str, Any] | None = None, observe_base: bool = False,
                 base_limit: Any = None, history: int = 0, observation_history: int = 0) -> None:  # fmt: skip
        super().__init__(venv, ResidualMap(base, bound, base_gains, observe_base, base_limit, history, observation_history, dt=_dt(venv)))


class AccelerationAction(MappedAction):
    """``MappedAction`` with an :class:`AccelerationMap` (YAML: ``wmr_train.action_map.AccelerationAction``)."""

    def __init__(self, env: gym.Env, max_acceleration: float = 10.0, max_turn_rate: float = 40.0, error_scale: float | None = None,
                 error_memory: float | None = None, reference_motion: bool = False) -> None:  # fmt: skip
        super().__init__(env, AccelerationMap(max_acceleration, max_turn_rate, error_scale, dt=_dt(env), error_memory=error_memory,
                                              reference_motion=reference_motion))  # fmt: skip


class VecAccelerationAction(VecMappedAction):
    def __init__(self, venv: VecEnv, max_acceleration: float = 10.0, max_turn_rate: float = 40.0, error_scale: float | None = None,
                 error_memory: float | None = None, reference_motion: bool = False) -> None:  # fmt: skip
        super().__init__(venv, AccelerationMap(max_acceleration, max_turn_rate, error_scale, dt=_dt(venv), error_memory=error_memory,
                                               reference_motion=reference_motion))  # fmt: skip


class VelocityAction(MappedAction):
    """``MappedAction`` with a :class:`VelocityMap` (YAML: ``wmr_train.action_map.VelocityAction``)."""

    def __init__(self, env: gym.Env, max_speed: float = RobotGeometry().max_speed, max_turn_rate: float = RobotGeometry().max_turn_rate,
                 error_scale: float | None = None, error_memory: float | None = None, reference_motion: bool = False) -> None:  # fmt: skip
        super().__init__(env, VelocityMap(max_speed, max_turn_rate, error_scale, dt=_dt(env), error_memory=error_memory,
                                          reference_motion=reference_motion))  # fmt: skip


class VecVelocityAction(VecMappedAction):
    def __init__(self, venv: VecEnv, max_speed: float = RobotGeometry().max_speed, max_turn_rate: float = RobotGeometry().max_turn_rate,
                 error_scale: float | None = None, error_memory: float | None = None, reference_motion: bool = False) -> None:  # fmt: skip
        super().__init__(venv, VelocityMap(max_speed, max_turn_rate, error_scale, dt=_dt(venv), error_memory=error_memory,
                                           reference_motion=reference_motion))  # fmt: skip


VEC_FORMS = {ResidualAction: VecResidualAction, AccelerationAction: VecAccelerationAction, VelocityAction: VecVelocityAction}
"""Each single-env wrapper's VecEnv form, for ``wmr train`` on the native vector env."""


def action_map_of(venv: VecEnv) -> ResidualMap | CommandMap | None:
    """The action map a wrapped VecEnv applies, or None."""
    while True:
        if isinstance(venv, VecMappedAction):
            return venv.action_map
        if not hasattr(venv, "venv"):
            return None
        venv = venv.venv
