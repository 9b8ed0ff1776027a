"""Trained policies as agents of the benchmark (``wmr_baselines.make_agent("ppo")``, ``wmr bench --model``).

``LearnedAgent`` satisfies stable-baselines3's predictor protocol on *raw* env observations: it
applies the observation statistics stored with the model, runs the policy, and maps its actions to
(v [m/s], omega [rad/s]) with the card's ``action_map``:

============ =================================================================================
kind         env action
============ =================================================================================
``identity`` the policy's action as it is (a policy trained on the env's own action box)
``rescale``  ``scale * clip(a, -1, 1)`` (:func:`wmr_gym.actions.to_physical`: the YAML's RescaledAction, or an env
             trained with ``action_scale="normalized"``, whose scale is the env's bounds)
``residual`` a base agent's command plus ``bound * clip(a, -1, 1)`` (:mod:`wmr_train.action_map`);
             the base's state is carried, and the policy may also see the base's command
``acceleration`` u = (v', omega) commanded, v integrated by eq. 12 (:mod:`wmr_train.action_map`)
``velocity`` ``rescale``'s command, the policy also seeing the errors in log scale with an ``error_scale``
             (:mod:`wmr_train.action_map`)
============ =================================================================================

Any algorithm of :data:`wmr_train.model_store.ALGORITHMS` loads the same way; a recurrent policy's
state is passed through. The model directory is read by :func:`wmr_train.model_store.read_model`,
which runs no code from it. Importing this module is cheap (no torch).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from wmr_gym.observation import OBS_DIM, checked_observations
from wmr_train.card import ModelFileError

SHIPPED_MODEL = Path(__file__).with_name("models") / "ppo"
RESIDUAL_STSMC_MODEL = SHIPPED_MODEL.with_name("residual-stsmc")
DISTILLED_MODEL = SHIPPED_MODEL.with_name("distilled")
DISTILLED_REALISTIC_MODEL = SHIPPED_MODEL.with_name("distilled-realistic")
TQC_MODEL = SHIPPED_MODEL.with_name("tqc")


def mode_of(policy: Any) -> Any:
    """A function of a float32 batch returning the policy's deterministic action, what ``policy.predict(batch,
    deterministic=True)`` returns bit for bit, without its per-call checks, switch to eval mode and (for PPO) its
    distribution object, most of its cost at the benchmark's batch sizes (the policy is in eval mode already):

    - a feed-forward actor-critic policy with a diagonal Gaussian (PPO's and A2C's ``MlpPolicy``): the mean, clipped to
      the action box;
    - an off-policy actor (SAC, TD3, TQC, CrossQ: a policy with an ``actor`` and a box of actions): its ``_predict``,
      unscaled from its squashed [-1, 1] as ``predict`` does, else clipped.

    None for any other policy (a recurrent one), which keeps its own ``predict``."""
    import torch
    from gymnasium import spaces
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy

    low, high, shape = policy.action_space.low, policy.action_space.high, policy.action_space.shape
    if type(policy) is ActorCriticPolicy and isinstance(policy.action_dist, DiagGaussianDistribution) and not policy.squash_output:

        def mode(batch: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                features = BasePolicy.extract_features(policy, torch.as_tensor(batch, device=policy.device), policy.pi_features_extractor)
                mean = policy.action_net(policy.mlp_extractor.forward_actor(features))
            return np.clip(mean.cpu().numpy().reshape(-1, *shape), low, high)

        return mode
    if isinstance(policy, BasePolicy) and getattr(policy, "actor", None) is not None and isinstance(policy.action_space, spaces.Box):

        def actor_mode(batch: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                actions = policy._predict(torch.as_tensor(batch, device=policy.device), deterministic=True)
            actions = actions.cpu().numpy().reshape(-1, *shape)
            return policy.unscale_action(actions) if policy.squash_output else np.clip(actions, low, high)

        return actor_mode
    return None


ELEMENTWISE_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus")
"""torch.nn activations an actor's layers may hold for :func:`ensemble_mode` (parameterless, elementwise)."""


def actor_layers(policy: Any) -> list[Any] | None:
    """The layers of an off-policy policy's deterministic action on its flat observation, in order: SAC's and TQC's
    ``latent_pi`` and ``mu`` then the squashing tanh (the mode of the squashed Gaussian), TD3's ``mu`` (ending in its
    tanh); each an ``nn.Linear`` or one of :data:`ELEMENTWISE_ACTIVATIONS`. None for any other policy (CrossQ's batch
    normalization, gSDE, a features extractor that is not a flattening)."""
    import torch
    from stable_baselines3.common.distributions import SquashedDiagGaussianDistribution
    from stable_baselines3.common.torch_layers import FlattenExtractor

    actor = getattr(policy, "actor", None)
    if (actor is None or not getattr(policy, "squash_output", False) or getattr(actor, "use_sde", False)
            or type(getattr(actor, "features_extractor", None)) is not FlattenExtractor):  # fmt: skip
        return None
    if isinstance(getattr(actor, "latent_pi", None), torch.nn.Sequential) and isinstance(actor.mu, torch.nn.Linear) \
            and isinstance(actor.action_dist, SquashedDiagGaussianDistribution):  # fmt: skip
        layers = [*actor.latent_pi, actor.mu, torch.nn.Tanh()]
    elif not hasattr(actor, "latent_pi") and isinstance(getattr(actor, "mu", None), torch.nn.Sequential):
        layers = list(actor.mu)
    else:
        return None
    plain = all(type(layer) is torch.nn.Linear or (type(layer).__name__ in ELEMENTWISE_ACTIVATIONS and not list(layer.parameters()))
                for layer in layers)  # fmt: skip
    return layers if plain else None


def ensemble_mode(policies: list[Any]) -> Any:
    """A function of the members' normalized float32 inputs (K, n, inputs) returning each member's deterministic action
    (K, n, 2), what :func:`mode_of` of each returns, in one batched pass: each linear layer of the K members as one
    batched matrix product (``torch.baddbmm``) instead of K small ones (the per-call cost dominates at these sizes).
    None unless every member is an off-policy actor of :func:`actor_layers` with the same layers and action box."""
    import torch

    stacks = [actor_layers(policy) for policy in policies]
    if any(stack is None for stack in stacks):
        return None
    shapes = {tuple((type(layer).__name__, tuple(getattr(layer, "weight", torch.empty(0)).shape), getattr(layer, "bias", None) is None)
                    for layer in stack) for stack in stacks}  # fmt: skip
    boxes = {(policy.action_space.low.tobytes(), policy.action_space.high.tobytes()) for policy in policies}
    if len(shapes) != 1 or len(boxes) != 1:
        return None
    layers: list[Any] = []
    for same in zip(*stacks, strict=True):
        if type(same[0]) is torch.nn.Linear:
            weight = torch.stack([layer.weight.detach() for layer in same]).transpose(1, 2).contiguous()  # (K, in, out)
            bias = None if same[0].bias is None else torch.stack([layer.bias.detach() for layer in same]).unsqueeze(1)
            layers.append((weight, bias))
        else:
            layers.append(same[0])
    first = policies[0]

    def mode(inputs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            x = torch.as_tensor(inputs, device=first.device)
            for layer in layers:
                if isinstance(layer, tuple):
                    weight, bias = layer
                    x = torch.bmm(x, weight) if bias is None else torch.baddbmm(bias, x, weight)
                else:
                    x = layer(x)
        return first.unscale_action(x.cpu().numpy())

    return mode


def shipped_model_available(name: str = "ppo") -> bool:
    """Whether the shipped model's card of the registered learned agent ``name`` (``ppo``,
    ``residual-stsmc``, ``distilled``, ``distilled-realistic``, ``tqc``) is present (its files are checked when it is loaded)."""
    from wmr_train.model_store import CARD

    models = {"ppo": SHIPPED_MODEL, "residual-stsmc": RESIDUAL_STSMC_MODEL, "distilled": DISTILLED_MODEL,
              "distilled-realistic": DISTILLED_REALISTIC_MODEL, "tqc": TQC_MODEL}  # fmt: skip
    return (models[name] / CARD).is_file()


def action_map(card: dict[str, Any]) -> Any:
    """The card's map from policy actions (n, 2) to env actions (n, 2) float32; ModelFileError if unknown."""
    from wmr_gym.actions import to_physical

    spec = card.get("action_map")
    kind = spec.get("kind") if isinstance(spec, dict) else None
    if kind == "identity":
        return lambda action: np.asarray(action, dtype=np.float32)
    if kind == "rescale":
        scale = np.asarray(spec.get("scale"), dtype=np.float64)
        if scale.shape != (2,) or not (np.isfinite(scale).all() and (scale > 0).all()):
            raise ModelFileError(f"action_map scale must be two positive numbers, got {spec.get('scale')!r}")
        return lambda action: to_physical(action, scale)
    raise ModelFileError(f"action_map {spec!r} is not one of: identity, rescale (with a scale), residual, acceleration, velocity")


def observation_map(card: dict[str, Any], model: Path, dt: float, expected: dict[str, Any] | None) -> Any:
    """The card's ``wmr_train.action_map`` map (residual, acceleration, velocity), which also shapes the policy's
    input, or None for a plain action map; ModelFileError if the card's map lacks an entry of
    ``expected`` (for instance ``{"kind": "residual", "base": "stsmc"}``) or is malformed."""
    spec = card.get("action_map")
    mismatched = {key: value for key, value in (expected or {}).items() if not isinstance(spec, dict) or spec.get(key) != value}
    if mismatched:
        raise ModelFileError(f"model {model} acts through action map {spec}, not the expected {expected}: it was trained "
                             f"for another action mode or base agent; use its own agent or retrain")  # fmt: skip
    from wmr_train.action_map import MAPS, from_description

    if not isinstance(spec, dict) or spec.get("kind") not in MAPS:
        return None
    try:
        return from_description(spec, dt)
    except ValueError as error:
        raise ModelFileError(f"model {model}: {error}") from None


FEEDBACK_MAPS = ("identity", "rescale", "velocity")
"""The action maps whose command is the policy's action alone, with no state and no period in it: such a policy is a
state feedback (v, omega) = pi(observation), which may run at a shorter control period than it was trained at."""


def deployed_dt(card: dict[str, Any], dt: Any) -> float:
    """The control period [s] a model runs at: ``dt``, if it is the period the model was trained with (its card's
    ``env_kwargs``), or shorter for a policy of :data:`FEEDBACK_MAPS` (trained at a coarser period, for instance 0.02 s
    where the benchmark steps 0.01 s, it is evaluated at every period of the env); ValueError otherwise. A residual's base
    agent and the acceleration map integrate over the period, and a longer period than trained is never accepted."""
    trained_dt = card["env_kwargs"].get("dt", 0.01)
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    spec = card.get("action_map")
    feedback = isinstance(spec, dict) and spec.get("kind") in FEEDBACK_MAPS
    if math.isclose(dt, trained_dt) or (feedback and dt < trained_dt):
        return float(dt)
    shorter = " or a shorter one" if feedback else ""
    raise ValueError(f"dt must be the control period the model was trained with ({trained_dt} s){shorter}, got {dt!r}")


class LearnedAgent:
    """A stored policy acting on raw WMRSlip-v0 observations.

    :param model_path: a model directory (:mod:`wmr_train.model_store`); default: the shipped PPO
        ``train/models/ppo/``.
    :param dt: the env's control period [s]: the one the model was trained with, or a shorter one for a policy
        commanding (v, omega) itself (:func:`deployed_dt`).
    :param device: torch device.
    :param name: the name shown in tables and plots.
    :param expected_action_map: entries the card's ``action_map`` must have (a registered residual
        agent names its base), else ModelFileError.

    With a residual or acceleration map the state passed between calls is the pair (the map's
    state: the base agent's, the policy's state).
    """

    def __init__(self, model_path: str | Path | None = None, dt: float = 0.01, device: str = "cpu", name: str = "ppo",
                 expected_action_map: dict[str, Any] | None = None) -> None:  # fmt: skip
        from wmr_train.model_store import Normalization, read_model

        self.name = name
        self.model_path = SHIPPED_MODEL if model_path is None else Path(model_path)
        if not self.model_path.exists():
            raise ModelFileError(f"model {self.model_path} is missing; train one with `wmr train` (see `wmr train --help`)")
        stored = read_model(self.model_path)
        self.card = stored.card
        self.dt = deployed_dt(self.card, dt)
        self.mapped = observation_map(self.card, self.model_path, self.dt, expected_action_map)
        self.to_env_action = action_map(self.card) if self.mapped is None else None
        inputs = OBS_DIM + (0 if self.mapped is None else self.mapped.extra_observations)
        self.normalization = stored.normalization(inputs)
        self.policy = stored.policy(device)
        self._mode = mode_of(self.policy)
        members = stored.snapshots(self.policy, device, inputs)
        self.snapshots = [(policy, normalization, mode_of(policy)) for policy, normalization in members]
        self._members = [(self.policy, self.normalization, self._mode), *self.snapshots]  # (policy, statistics, mode) each
        policies = [policy for policy, _, _ in self._members]
        for policy in policies:
            if policy.observation_space.shape != (inputs,) or policy.action_space.shape != (2,):
                spaces = f"{policy.observation_space.shape} -> {policy.action_space.shape}"
                raise ModelFileError(f"{self.model_path}: policy spaces {spaces} are not WMRSlip-v0's")
        if self.snapshots and getattr(self.policy, "lstm_actor", None) is not None:
            raise ModelFileError(f"{self.model_path}: a snapshot ensemble's members must be feed-forward policies")
        self._ensemble = ensemble_mode(policies) if self.snapshots else None
        members_statistics = [statistics for _, statistics, _ in self._members]
        self._stacked = None if self._ensemble is None else Normalization.stacked(members_statistics)  # the batched pass's

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """:param observation: (16,) or (n, 16) raw observations (``wmr_gym.observation.Obs`` layout).
        :return: actions (2,) or (n, 2) float32 (v [m/s], omega [rad/s]), and the policy's state
            (None for a feed-forward policy)."""
        checked, single = checked_observations(observation)  # refused unless finite real numbers; saturated at 1e9
        batch = checked.astype(np.float32)
        starts = None if episode_start is None else np.asarray(episode_start, dtype=bool).reshape(-1)
        if self.mapped is None:
            action, state = self._policy_actions(batch, state, starts, deterministic)
            action = self.to_env_action(action)
        else:
            map_state, policy_state = (None, None) if state is None else state
            raw = batch.astype(np.float64)
            policy_input, context, map_state = self.mapped.prepare(raw, map_state, starts)
            action, policy_state = self._policy_actions(policy_input.astype(np.float32), policy_state, starts, deterministic)
            action, state = self.mapped.command(raw, context, np.asarray(action, dtype=np.float64)), (map_state, policy_state)
        return (action[0] if single else action), state

    def _policy_actions(self, batch: np.ndarray, state: Any, starts: np.ndarray | None, deterministic: bool) -> tuple[np.ndarray, Any]:
        """The policy's actions (n, 2) and state for a float32 batch (n, inputs) of unnormalized policy inputs, each
        normalized by its policy's statistics: its mode directly where :func:`mode_of` has one, else SB3's ``predict``;
        of a snapshot ensemble (:mod:`wmr_train.snapshot_ensemble`) the mean of its members' deterministic actions."""
        if not self.snapshots:
            return _member_actions(self.policy, self.normalization, self._mode, batch, state, starts, deterministic)
        if not deterministic:
            raise ValueError(f"{self.model_path} is a snapshot ensemble, whose action is its members' mean: it acts deterministically only")
        if self._ensemble is not None:  # one batched pass over the members (ensemble_mode)
            if self._stacked is not None:  # every member's statistics at once
                inputs = self._stacked.normalize(batch)
            else:
                inputs = np.stack([batch if statistics is None else statistics.normalize(batch) for _, statistics, _ in self._members])
            actions = self._ensemble(inputs.astype(np.float32, copy=False))
        else:
            actions = [_member_actions(*member, batch, None, starts, True)[0] for member in self._members]
        return np.mean(actions, axis=0, dtype=np.float64).astype(np.float32), state


def _member_actions(policy: Any, normalization: Any, mode: Any, batch: np.ndarray, state: Any, starts: np.ndarray | None,
                    deterministic: bool) -> tuple[np.ndarray, Any]:  # fmt: skip
    """One policy's actions for unnormalized inputs ``batch``, normalized by its ``normalization`` (if any) first."""
    if normalization is not None:
        batch = normalization.normalize(batch)
    if deterministic and mode is not None:
        return mode(batch), state
    return policy.predict(batch, state=state, episode_start=starts, deterministic=deterministic)


# The registered learned agents: pyproject's entry-point group ``wmr_gym.agents`` names these factories, and
# ``wmr_baselines.make_agent("ppo")`` builds them through it (wmr_baselines never imports this package).


def ppo(**kwargs: Any) -> LearnedAgent:
    """``ppo``: the shipped PPO model, or any stored model by ``model_path=`` (imports torch)."""
    return LearnedAgent(**kwargs)


def residual_stsmc(model_path: Any = None, **kwargs: Any) -> LearnedAgent:
    """``residual-stsmc``: a stored model acting through a residual over STSMC (default the shipped
    ``train/models/residual-stsmc/``); a model with another action map is refused."""
    model = RESIDUAL_STSMC_MODEL if model_path is None else model_path
    return LearnedAgent(model, name="residual-stsmc", expected_action_map={"kind": "residual", "base": "stsmc"}, **kwargs)


def distilled(model_path: Any = None, **kwargs: Any) -> LearnedAgent:
    """``distilled``: a stored model distilled from an expert and fine-tuned by PPO (default the shipped
    ``train/models/distilled/``; its card names the expert, :mod:`wmr_train.cloning`)."""
    return LearnedAgent(DISTILLED_MODEL if model_path is None else model_path, name="distilled", **kwargs)


def distilled_realistic(model_path: Any = None, **kwargs: Any) -> LearnedAgent:
    """``distilled-realistic``: the real loop's learned agent (default the shipped ``train/models/distilled-realistic/``:
    a residual over the delay-compensated STSMC distilled on a domain-randomized WMRSlipRealistic-v0, docs/distillation.md);
    a model with another action map than a residual over ``stsmc-predicted`` is refused."""
    return LearnedAgent(DISTILLED_REALISTIC_MODEL if model_path is None else model_path, name="distilled-realistic",
                        expected_action_map={"kind": "residual", "base": "stsmc-predicted"}, **kwargs)  # fmt: skip


def tqc(model_path: Any = None, **kwargs: Any) -> LearnedAgent:
    """``tqc``: TQC learned from scratch (default the shipped ``train/models/tqc/``: no expert data, no classical base, no
    demonstrations; the leaderboard's best training seed on the selection episodes, its card's ``selection``)."""
    return LearnedAgent(TQC_MODEL if model_path is None else model_path, name="tqc", **kwargs)
