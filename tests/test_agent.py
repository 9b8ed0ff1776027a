"""wmr_train.agent: a learned agent's deterministic actions are its SB3 policy's own, through the direct mode path."""

import gymnasium
import numpy as np
import pytest

from wmr_baselines import make_agent
from wmr_train.agent import mode_of


@pytest.mark.parametrize("name", ["ppo", "residual-stsmc"])
def test_the_direct_mode_is_what_sb3_predict_returns_bit_for_bit(name):
    agent = make_agent(name)
    assert agent._mode is not None
    inputs = agent.policy.observation_space.shape[0]
    batch = np.random.default_rng(0).normal(0.0, 3.0, (257, inputs)).astype(np.float32)  # wide enough to reach the box's edges
    direct = agent._mode(batch)
    expected, _ = agent.policy.predict(batch, deterministic=True)
    assert direct.dtype == expected.dtype and np.array_equal(direct, expected)
    assert np.array_equal(agent._mode(batch[:1]), agent.policy.predict(batch[:1], deterministic=True)[0])


def test_other_policies_keep_their_own_predict():
    from stable_baselines3.sac.policies import SACPolicy

    box = gymnasium.spaces.Box(-1.0, 1.0, (16,), np.float32)
    action = gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert mode_of(SACPolicy(box, action, lambda _: 0.0)) is None
