"""stable-baselines3's VecEnv interface over the native vector environment.

SB3 expects a finished episode's robot to be reset within the step that ended it, its last
observation in ``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]`` for time-outs:
the vector environment's ``"SameStep"`` autoreset gives exactly that, so this adapter only converts
the formats. ``make_sb3_vec_env`` adds SB3's ``VecMonitor`` for episode statistics.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from wmr_gym.vector_env import WMRSlipVectorEnv


class SB3VectorEnv(VecEnv):
    """A ``WMRSlipVectorEnv`` (SameStep autoreset) seen as an SB3 ``VecEnv``."""

    def __init__(self, vector_env: WMRSlipVectorEnv) -> None:
        if vector_env.metadata["autoreset_mode"] is not AutoresetMode.SAME_STEP:
            raise ValueError("SB3VectorEnv needs a WMRSlipVectorEnv built with autoreset_mode='SameStep'")
        self.vector_env = vector_env
        super().__init__(vector_env.num_envs, vector_env.single_observation_space, vector_env.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else self._seeds
        options = self._options[0] or None
        observation, _ = self.vector_env.reset(seed=seeds, options=options)
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return observation

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        observation, reward, terminated, truncated, info = self.vector_env.step(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i] = {"terminal_observation": info["final_obs"][i], "TimeLimit.truncated": bool(truncated[i] and not terminated[i])}
        return observation, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.vector_env.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.vector_env, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.vector_env, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any) -> list[Any]:
        result = getattr(self.vector_env, method_name)(*method_args, **method_kwargs)
        return [result] * len(self._get_indices(indices))

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))

    def _get_indices(self, indices: Any) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else list(indices)


def make_sb3_vec_env(num_envs: int, seed: int | None = None, **env_kwargs: Any) -> VecMonitor:
    """``num_envs`` robots of WMRSlip-v0 (keywords as the env's) as a monitored SB3 VecEnv; robot i
    is seeded ``seed + i`` at the first reset."""
    venv = SB3VectorEnv(WMRSlipVectorEnv(num_envs=num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **env_kwargs))
    if seed is not None:
        venv.seed(seed)
    return VecMonitor(venv)
