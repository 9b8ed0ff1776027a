"""wmr_train.caps: the CAPS terms on known inputs, and their effect inside PPO's gradient steps."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

from wmr_gym.sb3 import make_sb3_vec_env
from wmr_train.action_scaling import VecRescaledAction
from wmr_train.caps import CAPSPPO, caps_terms


def test_caps_terms_on_a_linear_policy() -> None:
    weights = th.tensor([[3.0, 0.0], [0.0, 4.0]])

    def mean_action(s: th.Tensor) -> th.Tensor:
        return s @ weights.T

    observation = th.tensor([[1.0, 0.0], [0.0, 1.0]])
    following = th.tensor([[1.0, 1.0], [0.0, 0.0]])  # mu moves by (0, 4) and (0, -4)
    perturbed = th.tensor([[2.0, 1.0], [0.0, 1.0]])  # mu moves by (3, 4) and (0, 0)
    temporal, spatial = caps_terms(mean_action, observation, following, perturbed)
    assert temporal.item() == pytest.approx(4.0)
    assert spatial.item() == pytest.approx((5.0 + 0.0) / 2)


def env() -> VecNormalize:
    return VecNormalize(VecRescaledAction(make_sb3_vec_env(4, seed=3)), gamma=0.98)


def temporal_distance(model: PPO, observations: np.ndarray) -> float:
    with th.no_grad():
        action = model.policy.get_distribution(th.as_tensor(observations)).mode().numpy()
    return float(np.linalg.norm(np.diff(action, axis=0), axis=1).mean())


def test_caps_makes_the_policy_smoother_than_ppo_from_the_same_seed() -> None:
    th.set_num_threads(1)
    kwargs = dict(n_steps=64, batch_size=128, n_epochs=4, seed=0, device="cpu")
    plain = PPO("MlpPolicy", env(), **kwargs).learn(512)
    smooth = CAPSPPO("MlpPolicy", env(), caps_temporal=50.0, caps_spatial=50.0, **kwargs).learn(512)
    venv = make_sb3_vec_env(4, seed=3)
    raw = venv.reset()
    trajectory = []
    for _ in range(50):
        trajectory.append(plain.get_env().normalize_obs(raw)[0])
        raw, _, _, _ = venv.step(np.tile([1.0, 0.5], (4, 1)))
    states = np.array(trajectory, dtype=np.float32)
    assert temporal_distance(smooth, states) < 0.5 * temporal_distance(plain, states)
    with pytest.raises(ValueError, match="caps_sigma"):
        CAPSPPO("MlpPolicy", env(), caps_sigma=0.0)
