"""A stored model used from plain stable-baselines3 code: the algorithm and the VecEnv stack it needs.

A policy trained by ``wmr train`` sees normalized observations and acts in [-1, 1]^2; run on a bare
env it reads the wrong scale and commands a sixth of the speed it means, silently (SB3's
``evaluate_policy`` of the zip alone scored a return of 63 where the agent scores 992). So the
model comes with its env::

    from stable_baselines3.common.evaluation import evaluate_policy
    from wmr_train.agent import SHIPPED_MODEL
    from wmr_train.sb3_export import load_for_sb3

    model, venv = load_for_sb3(SHIPPED_MODEL, n_envs=4, seed=100_000)
    mean_return, std_return = evaluate_policy(model, venv, n_eval_episodes=8)

``venv`` is the native vector env with the card's env kwargs, under the card's action map
(``VecRescaledAction`` for ``rescale``) and a frozen ``VecNormalize`` holding the stored statistics
(``training=False``, rewards not normalized, so returns are the env's own). ``model`` is the
card's SB3 algorithm whose policy is the stored one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from wmr_train.card import ModelFileError
from wmr_train.model_store import read_model


def load_for_sb3(directory: str | Path, n_envs: int = 1, seed: int | None = None, device: str = "cpu") -> tuple[Any, Any]:
    """(SB3 algorithm, SB3 VecEnv) for the stored model at ``directory``; robot i seeded ``seed + i``."""
    from stable_baselines3.common.vec_env import VecNormalize

    from wmr_gym.sb3 import make_sb3_vec_env
    from wmr_train.action_scaling import VecRescaledAction

    stored = read_model(directory)
    stored.refuse_snapshots("be exported to SB3, whose policy is one network")
    venv = make_sb3_vec_env(n_envs, seed=seed, **{**stored.card["env_kwargs"], "action_scale": "physical"})  # the action map rescales
    action_map = stored.card["action_map"]
    if action_map.get("kind") == "rescale":
        venv = VecRescaledAction(venv, *action_map["scale"])
    elif action_map.get("kind") != "identity":
        raise ModelFileError(f"{directory}: action map {action_map!r} has no SB3 VecEnv form")
    statistics = stored.normalization()
    if statistics is not None:
        venv = statistics.apply_to(VecNormalize(venv, training=False, norm_reward=False))
        venv.training, venv.norm_reward = False, False
    policy = stored.policy(device)
    model = stored.algorithm(type(policy), venv, device=device, _init_setup_model=False)  # the stored policy, not a new one
    model.policy = policy
    return model, venv
