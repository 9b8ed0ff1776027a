"""Rescaling wrappers: a policy on [-1, 1]^2 acting on a physical WMRSlip-v0 env (v [m/s], omega [rad/s]).

PPO's Gaussian policy starts at mean 0 with unit-scale noise and SB3 clips its samples to the
action space, so the policy is given the box [-1, 1]^2 and the wrapper rescales linearly,

    v = a_0 * max_speed,    omega = a_1 * max_turn_rate,

with ``max_speed`` and ``max_turn_rate`` defaulting to the env's own bounds (r * wheel_speed_limit
and r * wheel_speed_limit / b: 6 m/s and 40 rad/s). Smaller values give the policy a finer
resolution of the commands it needs and tamer initial exploration; the env still applies its own
clipping and wheel limits afterwards. The map is symmetric (the env's box is), so a = 0 is standing
still. It is the env's own (:func:`wmr_gym.actions.to_physical`): at the env's bounds these wrappers
act exactly as the env built with ``action_scale="normalized"``, which needs no wrapper; they remain
for a scale below the bounds and for the configurations and model cards that name them.

``RescaledAction`` wraps a single env (usable as rl-zoo3's ``env_wrapper``); ``VecRescaledAction``
wraps an SB3 VecEnv (the native vector env adapter); ``wmr_train.agent.LearnedAgent`` applies the same map.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from wmr_gym.actions import normalized_action_space, to_physical


def physical_config(env_or_venv: Any) -> Any:
    """The WMRSlip config of a single env or an SB3 VecEnv; ValueError unless it takes physical (v, omega)
    actions, which every wrapper of this package outputs (a normalized env would scale them again)."""
    config = env_or_venv.unwrapped.config if isinstance(env_or_venv, gym.Env) else env_or_venv.get_attr("config")[0]
    if config.action_scale != "physical":
        raise ValueError(f"this wrapper outputs physical (v, omega); build the env with action_scale='physical' (the default), "
                         f"not {config.action_scale!r}, or drop the wrapper")  # fmt: skip
    return config


def action_scale(env_action_space: spaces.Box, max_speed: float | None = None, max_turn_rate: float | None = None) -> np.ndarray:
    """(max_speed, max_turn_rate) [m/s, rad/s]: each given value, or the env's bound; ValueError if
    a value is not positive and finite or exceeds the env's bound (the env would clip it anyway)."""
    if not isinstance(env_action_space, spaces.Box) or env_action_space.shape != (2,):
        raise ValueError(f"env action space must be a Box of shape (2,) (v, omega), got {env_action_space}")
    bounds = np.asarray(env_action_space.high, dtype=np.float64)
    if not np.allclose(env_action_space.low, -bounds):
        raise ValueError(f"env action space must be symmetric about 0, got low {env_action_space.low}, high {bounds}")
    scale = bounds.copy()
    for index, (name, value) in enumerate((("max_speed", max_speed), ("max_turn_rate", max_turn_rate))):
        if value is None:
            continue
        if not isinstance(value, (int, float)) or not math.isfinite(value) or not 0 < value <= bounds[index]:
            raise ValueError(f"{name} must be a number in (0, {bounds[index]:g}] (the env's bound), got {value!r}")
        scale[index] = float(value)
    return scale


class RescaledAction(gym.ActionWrapper):
    """A WMRSlip-v0 env acting from [-1, 1]^2; see the module docstring for the map."""

    def __init__(self, env: gym.Env, max_speed: float | None = None, max_turn_rate: float | None = None) -> None:
        super().__init__(env)
        physical_config(env)
        self.scale = action_scale(env.action_space, max_speed, max_turn_rate)
        self.action_space = normalized_action_space()

    def action(self, action: Any) -> np.ndarray:
        return to_physical(np.asarray(action, dtype=np.float64), self.scale)


class VecRescaledAction(VecEnvWrapper):
    """An SB3 VecEnv of WMRSlip-v0 robots acting from [-1, 1]^2 (n_envs, 2); same map."""

    def __init__(self, venv: VecEnv, max_speed: float | None = None, max_turn_rate: float | None = None) -> None:
        physical_config(venv)
        self.scale = action_scale(venv.action_space, max_speed, max_turn_rate)
        super().__init__(venv, action_space=normalized_action_space())

    def step_async(self, actions: np.ndarray) -> None:
        self.venv.step_async(to_physical(np.asarray(actions, dtype=np.float64), self.scale))

    def step_wait(self):
        return self.venv.step_wait()

    def reset(self) -> np.ndarray:
        return self.venv.reset()
