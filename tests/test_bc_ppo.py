"""train/bc_ppo.py: the anchor term's schedule, and that it pulls the policy's mean back to the anchor."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.vec_env import VecNormalize

from wmr_train import hyperparams
from wmr_train.bc_ppo import BCPPO
from wmr_train.cli import make_env
from wmr_train.cloning import mean_action

CONF = Path(__file__).resolve().parent.parent / "train" / "distill.yml"


def build(bc_coef: float) -> BCPPO:
    params = hyperparams.load(CONF)
    env = VecNormalize(make_env("native", 4, 0, params), **params.normalize_kwargs)
    kwargs = {**params.algorithm_kwargs, "bc_coef": bc_coef, "bc_anneal_steps": 1e6, "learning_rate": 1e-3, "batch_size": 128}
    return BCPPO(env=env, seed=0, device="cpu", **kwargs)


def test_the_coefficient_fades_linearly_to_zero_over_bc_anneal_steps() -> None:
    model = build(2.0)
    for steps, expected in ((0, 2.0), (250_000, 1.5), (1_000_000, 0.0), (3_000_000, 0.0)):
        model.num_timesteps = steps
        assert model.coefficient() == pytest.approx(expected)
    with pytest.raises(ValueError, match="bc_coef"):
        build(-1.0)


def test_the_anchor_term_pulls_the_mean_back_to_the_anchor() -> None:
    """The same PPO update from a policy pushed 0.3 off its anchor: with the term, the mean comes back."""
    distances = {}
    for bc_coef in (0.0, 100.0):
        th.manual_seed(0)
        model = build(bc_coef)
        model.set_anchor(model.policy)
        with th.no_grad():
            model.policy.action_net.bias += 0.3
        model.learn(512)  # one rollout of 4 robots x 128 steps, one PPO update (5 epochs of 4 minibatches)
        observations = th.as_tensor(model.rollout_buffer.observations.reshape(-1, 16))
        with th.no_grad():
            offset = mean_action(model.policy, observations) - mean_action(model.anchor, observations)
        distances[bc_coef] = float(np.sqrt((offset.numpy() ** 2).sum(axis=1).mean()))
    assert distances[0.0] > 0.3 > distances[100.0] and distances[100.0] < 0.5 * distances[0.0]
