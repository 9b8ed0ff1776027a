"""PPO fine-tuning anchored to a distilled expert: PPO plus an annealed behaviour-cloning term.

With mu(s) the policy's deterministic action (the Gaussian's mean) and mu_0 the frozen policy the
run started from (``wmr train --init-from DIR``: the expert's clone of :mod:`wmr_train.cloning`),
every gradient step minimises

    L_PPO + c(t) E_s || mu(s) - mu_0(s) ||^2,   c(t) = bc_coef * max(0, 1 - t / bc_anneal_steps),

over a minibatch of the rollout's states (the states the learner visits now, where the clone
stands for the expert), t the model's step count (a resumed run continues the schedule). The
anchor keeps early PPO updates, whose value estimates and advantages are still noisy, from
undoing the distillation, and fades so PPO may improve on the expert. The term is added as the
CAPS terms are (:mod:`wmr_train.caps`): after the optimizer's ``zero_grad`` its backward pass runs,
so PPO's gradient clipping and step apply to the sum. YAML keys (``wmr train --algo bc-ppo``):
``bc_coef``, ``bc_anneal_steps``.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import PPO

from wmr_gym.validation import check_number
from wmr_train.caps import added_to_each_update


class BCPPO(PPO):
    """PPO + the anchor term above. bc_coef >= 0; bc_anneal_steps > 0 env steps; other arguments: PPO's.
    :meth:`set_anchor` must be called before learning when bc_coef > 0."""

    def __init__(self, *args: Any, bc_coef: float = 1.0, bc_anneal_steps: float = 1e6, **kwargs: Any) -> None:
        self.bc_coef = check_number("bc_coef", bc_coef, positive=False)
        self.bc_anneal_steps = check_number("bc_anneal_steps", bc_anneal_steps)
        self.anchor: Any = None
        super().__init__(*args, **kwargs)

    def set_anchor(self, policy: Any) -> None:
        """Freeze a copy of ``policy`` (an SB3 ActorCriticPolicy of this model's spaces) as mu_0."""
        anchor = copy.deepcopy(policy)
        anchor.set_training_mode(False)
        for parameter in anchor.parameters():
            parameter.requires_grad_(False)
        self.anchor = anchor

    def coefficient(self) -> float:
        """c(t) at the model's current step count."""
        return self.bc_coef * max(0.0, 1.0 - self.num_timesteps / self.bc_anneal_steps)

    def train(self) -> None:
        coefficient = self.coefficient()
        self.logger.record("train/bc_coef", coefficient)
        if coefficient == 0.0:
            return super().train()
        if self.anchor is None:
            raise ValueError("bc-ppo: no anchor policy; start the run with --init-from DIR (a distilled model)")
        from wmr_train.cloning import mean_action

        buffer = self.rollout_buffer
        observations = th.as_tensor(buffer.observations.reshape(-1, buffer.observations.shape[-1]), device=self.device)
        with th.no_grad():
            anchored = mean_action(self.anchor, observations)
        recorded: list[float] = []

        def anchor_gradient() -> None:
            rows = th.randint(len(observations), (min(self.batch_size, len(observations)),), device=self.device)
            loss = th.sum((mean_action(self.policy, observations[rows]) - anchored[rows]) ** 2, dim=-1).mean()
            (coefficient * loss).backward()
            recorded.append(loss.item())

        with added_to_each_update(self.policy.optimizer, anchor_gradient):
            super().train()
        if recorded:
            self.logger.record("train/bc_loss", float(np.mean(recorded)))
