"""wmr_train.agent: a learned agent's deterministic actions are its SB3 policy's own, through the direct mode path."""

from pathlib import Path

import gymnasium
import numpy as np
import pytest

from wmr_baselines import make_agent
from wmr_train.agent import mode_of

LEADERBOARD = Path(__file__).resolve().parents[1] / "data" / "leaderboard"


@pytest.mark.parametrize("name", ["ppo", "residual-stsmc", "tqc", "sac", "td3"])
def test_the_direct_mode_is_what_sb3_predict_returns_bit_for_bit(name):
    """PPO's Gaussian mean, and the off-policy actors' (the shipped tqc's own policy, the leaderboard's SAC and TD3)."""
    from wmr_train.agent import LearnedAgent

    agent = make_agent(name) if name in ("ppo", "residual-stsmc", "tqc") else LearnedAgent(LEADERBOARD / name / "seed_0")
    assert agent._mode is not None
    inputs = agent.policy.observation_space.shape[0]
    batch = np.random.default_rng(0).normal(0.0, 3.0, (257, inputs)).astype(np.float32)  # wide enough to reach the box's edges
    direct = agent._mode(batch)
    expected, _ = agent.policy.predict(batch, deterministic=True)
    assert direct.dtype == expected.dtype and np.array_equal(direct, expected)
    assert np.array_equal(agent._mode(batch[:1]), agent.policy.predict(batch[:1], deterministic=True)[0])


def test_other_policies_keep_their_own_predict():
    from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy

    box = gymnasium.spaces.Box(-1.0, 1.0, (16,), np.float32)
    action = gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert mode_of(RecurrentActorCriticPolicy(box, action, lambda _: 0.0)) is None
