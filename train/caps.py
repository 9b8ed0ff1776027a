"""CAPS: PPO with the smoothness regularisation of Mysore et al., "Regularizing Action Policies for
Smooth Control with Reinforcement Learning", ICRA 2021.

With mu(s) the policy's deterministic action (the Gaussian's mean), CAPS adds to the policy loss

    lambda_T L_T + lambda_S L_S,   L_T = E || mu(s_t) - mu(s_t+1) ||,   L_S = E || mu(s) - mu(s~) ||,
    s~ ~ N(s, sigma^2 I),

the temporal term over consecutive states of one episode and the spatial term over a perturbed
copy of each state (|| . ||: the Euclidean norm, as the paper's distance). The states are the
policy's inputs, here VecNormalize-normalised observations, so sigma is in units of each entry's
running standard deviation.

``CAPSPPO`` is stable-baselines3's PPO whose every gradient step minimises the PPO loss plus these
terms: during ``train()`` the optimizer's ``zero_grad`` is followed by the backward pass of the
CAPS loss on a minibatch of the same size drawn from the rollout (consecutive pairs that do not
cross an episode boundary), so PPO's own backward pass adds to the same gradients and PPO's
gradient clipping and step apply to the sum. The minibatch is drawn with torch's generator,
seeded by SB3's ``set_random_seed``, so runs stay reproducible. YAML keys (``wmr train --algo
caps-ppo``): ``caps_temporal`` (lambda_T), ``caps_spatial`` (lambda_S), ``caps_sigma``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import PPO

from wmr_gym.validation import check_number


@contextlib.contextmanager
def added_to_each_update(optimizer: th.optim.Optimizer, add_gradient: Callable[[], None]) -> Iterator[None]:
    """While the block runs (PPO's ``train``), every ``optimizer.zero_grad()`` is followed by ``add_gradient()``,
    which backpropagates an extra loss term: its gradient joins PPO's loss in the minibatch's step."""
    plain_zero_grad = optimizer.zero_grad

    def zero_grad_then_add(*args: Any, **kwargs: Any) -> None:
        plain_zero_grad(*args, **kwargs)
        add_gradient()

    optimizer.zero_grad = zero_grad_then_add
    try:
        yield
    finally:
        del optimizer.zero_grad  # back to the class's method


def caps_terms(mean_action: Callable[[th.Tensor], th.Tensor], observation: th.Tensor, next_observation: th.Tensor,
               perturbed: th.Tensor) -> tuple[th.Tensor, th.Tensor]:  # fmt: skip
    """(L_T, L_S): mean Euclidean distance between mu(s_t) and mu(s_t+1), and between mu(s) and mu(s~)."""
    action = mean_action(observation)
    temporal = th.linalg.vector_norm(action - mean_action(next_observation), dim=-1).mean()
    spatial = th.linalg.vector_norm(action - mean_action(perturbed), dim=-1).mean()
    return temporal, spatial


class CAPSPPO(PPO):
    """PPO + CAPS (see the module docstring). caps_temporal, caps_spatial: lambda_T, lambda_S (>= 0);
    caps_sigma: the spatial perturbation's standard deviation (> 0); other arguments: PPO's."""

    def __init__(self, *args: Any, caps_temporal: float = 0.0, caps_spatial: float = 0.0, caps_sigma: float = 0.05, **kwargs: Any) -> None:
        self.caps_temporal = check_number("caps_temporal", caps_temporal, positive=False)
        self.caps_spatial = check_number("caps_spatial", caps_spatial, positive=False)
        self.caps_sigma = check_number("caps_sigma", caps_sigma)
        super().__init__(*args, **kwargs)

    def mean_action(self, observation: th.Tensor) -> th.Tensor:
        """mu(s): the deterministic action (before SB3 clips it to the action space)."""
        return self.policy.get_distribution(observation).mode()

    def _consecutive_pairs(self) -> tuple[th.Tensor, th.Tensor]:
        """(s_t, s_t+1) of the rollout (n_steps, n_envs, ...) where s_t+1 is not a new episode's first state."""
        buffer = self.rollout_buffer
        observations = buffer.observations.reshape(buffer.buffer_size, buffer.n_envs, -1)
        same_episode = buffer.episode_starts[1:] == 0  # (n_steps - 1, n_envs)
        current, following = observations[:-1][same_episode], observations[1:][same_episode]
        return th.as_tensor(current, device=self.device), th.as_tensor(following, device=self.device)

    def train(self) -> None:
        if self.caps_temporal == 0.0 and self.caps_spatial == 0.0:
            return super().train()
        current, following = self._consecutive_pairs()  # before PPO's train() flattens the buffer
        recorded: list[tuple[float, float]] = []

        def caps_gradient() -> None:
            rows = th.randint(len(current), (min(self.batch_size, len(current)),), device=self.device)
            observation = current[rows]
            perturbed = observation + self.caps_sigma * th.randn_like(observation)
            temporal, spatial = caps_terms(self.mean_action, observation, following[rows], perturbed)
            (self.caps_temporal * temporal + self.caps_spatial * spatial).backward()
            recorded.append((temporal.item(), spatial.item()))

        with added_to_each_update(self.policy.optimizer, caps_gradient):
            super().train()
        if recorded:
            temporal, spatial = np.mean(recorded, axis=0)
            self.logger.record("train/caps_temporal", float(temporal))
            self.logger.record("train/caps_spatial", float(spatial))
