"""Distillation of an expert agent into the actor of a PPO ``MlpPolicy``: behaviour cloning, then DAgger.

The expert is any object with stable-baselines3's ``predict`` on raw WMRSlip-v0 observations,
returning physical commands (v [m/s], omega [rad/s]) and, if it has one, its state (a classical
agent of ``wmr_baselines``, a stored learned agent, an MPC): this module never resolves it by name
(``wmr distill --expert NAME`` does, in ``wmr_cli.distill``). The student acts in the conf file's
action map, and the expert's command u becomes the target through that map's inverse (``ToAction``):
for the YAML's RescaledAction, ``scale * clip(a, -1, 1)``, the target is ``clip(u / scale, -1, 1)``
(:func:`rescale_inverse`); for the acceleration map of eq. 12 (the policy commands v'), the v' that
takes the observed applied speed to the expert's v in one period (``AccelerationMap.action_of``); for a
residual over a classical base that the policy observes, the expert's command less the base's, over the
residual's bound (``ResidualMap.action_of``).

The recipe (:func:`distill`), all on the conf file's env (its wrappers and reward options):

1. **Behaviour cloning.** The expert drives ``n_envs`` robots for ``bc_steps`` steps; every
   (observation, target) pair is kept, with the rewards and episode ends.
2. **DAgger** (Ross, Gordon, Bagnell 2011, with beta = 0 after the first round): for each of
   ``dagger_rounds`` rounds the student's deterministic policy (the Gaussian's mean, trained on all
   pairs so far) drives fresh robots for ``dagger_steps`` steps and the expert relabels every state
   the student visits; the pairs join the data set and the student is trained again on all of it.
   A stateful expert (STSMC's integrator) carries its state along the student's own rollout: its
   state at a visited observation is the one its own commands along that path would give, reset at
   each episode start.
3. **Value head**: fitted to the expert's discounted returns (the conf file's gamma) on the
   behaviour-cloning rollouts, in the units PPO's value uses (rewards divided by VecNormalize's
   running return scale), steps whose discounted tail the rollout does not hold (within
   ``5 / (1 - gamma)`` steps of a time-limit truncation or of the rollout's end) left out.

The supervised loops are plain torch (Adam on the mean squared error): the ``imitation`` package's
latest release (1.0.1) requires ``gymnasium~=0.29`` and ``stable-baselines3~=2.2.1``, and this
project runs Gymnasium 1.x and stable-baselines3 2.9, so it cannot be installed beside them.

Observations enter the network through VecNormalize's statistics, updated by every rollout and
frozen for training: each stored (raw) observation is normalized with the final statistics, which
are stored with the model. Robots of round r (round 0: the expert's) are seeded
``DISTILLATION_SEEDS + 10_000 seed + n_envs r + i``, apart from PPO's training and evaluation
robots and from the benchmark's held-out seeds.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

from wmr_gym.observation import OBS_DIM
from wmr_gym.validation import check_number

DEFAULT_RECIPE = Path(__file__).with_name("distill.yml")
"""The shipped recipe of ``wmr distill`` (installed with this package: package data)."""
DISTILLATION_SEEDS = 3_000_000
ROBOTS_PER_SEED = 10_000
TAIL_HORIZONS = 5.0
"""Value targets need the reward's discounted tail: steps within TAIL_HORIZONS / (1 - gamma) of a
truncation or of the rollout's end are not value targets (the tail left out weighs gamma^k < 1e-2 at gamma 0.98)."""


@dataclass(frozen=True)
class DistillSettings:
    """The budget and optimizer of :func:`distill` (every count per robot is in env steps)."""

    seed: int = 0
    n_envs: int = 64
    bc_steps: int = 1000
    dagger_rounds: int = 3
    dagger_steps: int = 500
    dagger_beta: float = 0.0
    """p of DAgger's mixture: in round i (1, 2, ...) each robot-step is driven by the expert's command with
    probability p^i, else by the student's (Ross et al. 2011, beta_i = p^(i-1) with their round 1 our round 0);
    0: every DAgger round is the student's alone."""
    epochs: int = 15
    batch_size: int = 512
    learning_rate: float = 1e-3
    value_epochs: int = 15
    difference_weight: float = 0.0
    """Weight of the error of each step's change of speed (the commanded acceleration, eq. 42's v',
    times dt) against that of the action (:func:`action_loss`)."""
    speed_weight: float = 10.0
    """Weight of the speed's squared error against the turn rate's (1): the policy commands v itself,
    so an error of its v from one step to the next is an acceleration v' = dv / dt, the first term of
    P_avg (eq. 42); 0.01 of the [-1, 1] box (0.06 m/s) already reads as 6 m/s^2."""

    def __post_init__(self) -> None:
        for name in ("n_envs", "bc_steps", "epochs", "batch_size", "value_epochs"):
            if int(getattr(self, name)) != getattr(self, name) or getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)!r}")
        for name in ("dagger_rounds", "dagger_steps"):
            if int(getattr(self, name)) != getattr(self, name) or getattr(self, name) < 0:
                raise ValueError(f"{name} must be a non-negative integer, got {getattr(self, name)!r}")
        if self.dagger_rounds and not self.dagger_steps:
            raise ValueError("dagger_steps must be at least 1 when dagger_rounds > 0")
        check_number("learning_rate", self.learning_rate)
        check_number("speed_weight", self.speed_weight)
        check_number("difference_weight", self.difference_weight, positive=False)
        if not 0.0 <= check_number("dagger_beta", self.dagger_beta, positive=False) <= 1.0:
            raise ValueError(f"dagger_beta must be in [0, 1], got {self.dagger_beta!r}")

    def round_seed(self, round_index: int) -> int:
        """The seed of robot 0 in round ``round_index`` (robot i: this + i)."""
        return DISTILLATION_SEEDS + ROBOTS_PER_SEED * self.seed + self.n_envs * round_index


@dataclass
class Rollout:
    """One round's data, arrays (steps, n_envs, ...): the policy's inputs unnormalized (the 16 observations, then what
    the action map adds), the expert's targets in
    the policy's action map (2), the env's raw rewards (survival bonus included), episode ends, and
    which ends were time-limit truncations."""

    observations: np.ndarray
    targets: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    truncated: np.ndarray


ToAction = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""The student's action map inverted: (the policy's unnormalized inputs (n, 16 + what the map adds), the env's commands
(v, omega) (n, 2)) -> the policy's actions in [-1, 1]^2 that the map turns into those commands (:func:`rescale_inverse`,
``wmr_train.action_map.AccelerationMap.action_of``, ``ResidualMap.action_of``, which reads the base's command there)."""


def rescale_inverse(scale: np.ndarray) -> ToAction:
    """The inverse of the RescaledAction map u = scale * clip(a, -1, 1): a = clip(u / scale, -1, 1)."""
    return lambda raw, command: np.clip(command / scale, -1.0, 1.0)


@dataclass(frozen=True)
class ExpertView:
    """What the expert sees and is told in :func:`collect` (``wmr distill``): ``observation``, a function returning the
    (n, 16) observations it sees instead of the student's (``--teacher-view noise-free``: the env's privileged
    ``noise_free_observation``, assumption 37; None: the student's own); ``sent``, a function returning the (n, 2)
    commands the robots were last sent (the residual map's record, ``VecMappedAction.last_sent``), which an expert
    predicting over the commands in flight (one with ``with_sent``, :class:`wmr_baselines.prediction.Predicted`) is
    told before it acts: in a rollout another driver sent them, not the expert."""

    observation: Callable[[], np.ndarray] | None = None
    sent: Callable[[], np.ndarray] | None = None
    name: str = "observation"


def expert_view(venv: Any, name: str = "observation") -> ExpertView:
    """The :class:`ExpertView` of ``wmr train``'s env ``venv`` (the native vector env under its wrappers): the commands
    sent from its residual map when that map records them, and with ``name`` ``"noise-free"`` the robots' noise-free
    observation (``WMRSlipVectorEnv.noise_free_observation``)."""
    from wmr_train.action_map import VecMappedAction

    mapped, inner = None, venv
    while True:
        if mapped is None and isinstance(inner, VecMappedAction):
            mapped = inner
        if hasattr(inner, "venv"):
            inner = inner.venv
        elif hasattr(inner, "vector_env"):
            inner = inner.vector_env
        else:
            break
    sent = mapped.last_sent if mapped is not None and getattr(mapped.action_map, "tracks_sent", False) else None
    if name == "observation":
        return ExpertView(sent=sent)
    if name != "noise-free" or not hasattr(inner, "noise_free_observation"):
        raise ValueError(f"teacher view {name!r}: 'observation', or 'noise-free' on the native vector env (wmr distill's)")
    return ExpertView(observation=inner.noise_free_observation, sent=sent, name=name)


def expert_targets(expert: Any, raw: np.ndarray, state: Any, starts: np.ndarray, to_action: ToAction,
                   seen: np.ndarray | None = None) -> tuple[np.ndarray, Any]:  # fmt: skip
    """The expert's commands (n, 2) for the policy's unnormalized inputs (n, 16 + what the map adds; the expert sees the
    16 observations, or ``seen`` (n, 16) when given) as targets in the student's map (``to_action``), and its next state."""
    seen = raw[:, :OBS_DIM] if seen is None else seen
    command, state = expert.predict(seen, state=state, episode_start=starts, deterministic=True)
    command = np.asarray(command, dtype=np.float64).reshape(len(raw), 2)
    if not np.isfinite(command).all():
        raise ValueError("the expert returned a non-finite command")
    return np.asarray(to_action(raw.astype(np.float64), command), dtype=np.float32), state


def collect(venv: VecNormalize, expert: Any, to_action: ToAction, steps: int, seed: int,
            actor: Callable[[np.ndarray], np.ndarray] | None = None, beta: float = 0.0,
            view: ExpertView | None = None) -> Rollout:  # fmt: skip
    """Drive ``venv`` (robots reseeded from ``seed``) for ``steps`` steps with ``actor`` (normalized
    observations (n, 16) -> actions (n, 2) in the policy's map), or with the expert's targets when
    ``actor`` is None; with ``beta``, each robot-step takes the expert's target instead of the actor's
    with that probability (drawn from ``numpy.random.default_rng(seed)``). The expert labels every observation
    the robots visit, its state carried along this rollout; ``view``: what it sees and is told (:class:`ExpertView`)."""
    view = ExpertView() if view is None else view
    told = view.sent is not None and callable(getattr(expert, "with_sent", None))
    venv.seed(seed)
    observation = venv.reset()
    n = venv.num_envs
    starts = np.ones(n, dtype=bool)
    state = None
    mixing = np.random.default_rng(seed)
    data: dict[str, list[np.ndarray]] = {key: [] for key in ("observations", "targets", "rewards", "dones", "truncated")}
    for _ in range(steps):
        raw = venv.get_original_obs()  # the policy's input unnormalized: the observation, then what the map adds
        if told and state is not None:  # the expert's record of the commands in flight: what was sent (restarted rows reset anyway)
            sent = view.sent()
            state = expert.with_sent(state, sent[:, 0], sent[:, 1])
        seen = None if view.observation is None else view.observation()
        target, state = expert_targets(expert, raw, state, starts, to_action, seen)
        action = target if actor is None else np.asarray(actor(observation), dtype=np.float32)
        if actor is not None and beta > 0.0:
            action = np.where(mixing.random((n, 1)) < beta, target, action)
        observation, _, done, infos = venv.step(action)
        data["observations"].append(np.array(raw, dtype=np.float32))
        data["targets"].append(target)
        data["rewards"].append(np.array(venv.get_original_reward(), dtype=np.float64))
        data["dones"].append(np.array(done, dtype=bool))
        data["truncated"].append(np.array([bool(info.get("TimeLimit.truncated", False)) for info in infos]))
        starts = np.array(done, dtype=bool)
    return Rollout(**{key: np.stack(values) for key, values in data.items()})


def discounted_returns(rollout: Rollout, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """(returns G_t = r_t + gamma G_t+1 within each episode, (steps, n_envs); the mask of steps whose
    return the rollout holds: not within TAIL_HORIZONS / (1 - gamma) steps before a truncation or the end)."""
    steps, n = rollout.rewards.shape
    returns = np.zeros((steps, n))
    valid = np.ones((steps, n), dtype=bool)
    tail = TAIL_HORIZONS / (1.0 - gamma)
    following = np.zeros(n)
    to_cut = np.zeros(n)  # steps to the next truncation or the rollout's end in this episode (inf: it terminates first)
    for t in range(steps - 1, -1, -1):
        done, truncated = rollout.dones[t], rollout.truncated[t]
        following = rollout.rewards[t] + gamma * np.where(done, 0.0, following)
        to_cut = np.where(truncated, 0.0, np.where(done, np.inf, to_cut + 1 if t < steps - 1 else 0.0))
        returns[t] = following
        valid[t] = to_cut >= tail
    return returns, valid


def _normalized(venv: VecNormalize, observations: np.ndarray) -> th.Tensor:
    flat = observations.reshape(-1, observations.shape[-1]).astype(np.float64)
    return th.as_tensor(venv.normalize_obs(flat), dtype=th.float32)


def mean_action(policy: Any, observation: th.Tensor) -> th.Tensor:
    """The Gaussian's mean (the deterministic action, before SB3 clips it to the action space)."""
    latent = policy.mlp_extractor.forward_actor(policy.extract_features(observation, policy.pi_features_extractor))
    return policy.action_net(latent)


def state_value(policy: Any, observation: th.Tensor) -> th.Tensor:
    latent = policy.mlp_extractor.forward_critic(policy.extract_features(observation, policy.vf_features_extractor))
    return policy.value_net(latent).squeeze(-1)


def fit(loss_of: Callable[[th.Tensor], th.Tensor], parameters: list[th.nn.Parameter], rows: int, settings: DistillSettings,
        generator: th.Generator, epochs: int) -> float:  # fmt: skip
    """Adam on ``loss_of(minibatch row indices)`` over ``rows`` rows, minibatches drawn by ``generator``,
    the learning rate decaying linearly to zero over the epochs (a regression to the millimetre
    needs the late small steps); returns the last epoch's mean loss."""
    optimizer = th.optim.Adam(parameters, lr=settings.learning_rate)
    schedule = th.optim.lr_scheduler.LambdaLR(optimizer, lambda epoch: 1.0 - epoch / epochs)
    loss_sum = 0.0
    for _ in range(epochs):
        order = th.randperm(rows, generator=generator)
        loss_sum, batches = 0.0, 0
        for first in range(0, rows, settings.batch_size):
            loss = loss_of(order[first:first + settings.batch_size])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            loss_sum, batches = loss_sum + loss.item(), batches + 1
        loss_sum /= batches
        schedule.step()
    return loss_sum


def consecutive_pairs(rollout: Rollout) -> tuple[np.ndarray, np.ndarray]:
    """(observations (m, 2, 16), targets (m, 2, 2)) of the consecutive steps (t, t + 1) of one episode."""
    same_episode = ~rollout.dones[:-1]  # (steps - 1, n_envs): step t + 1 continues step t's episode
    pair = lambda a: np.stack((a[:-1][same_episode], a[1:][same_episode]), axis=1)  # noqa: E731
    return pair(rollout.observations), pair(rollout.targets)


def action_loss(student: th.Tensor, expert: th.Tensor, weights: th.Tensor, difference_weight: float) -> th.Tensor:
    """On consecutive pairs (m, 2, 2) of the student's and the expert's actions: the weighted squared
    error of each action, plus ``difference_weight`` times the squared error of the step's change of
    speed v_t+1 - v_t (the commanded acceleration v' times dt, eq. 42's first term: matched, the
    student's v' is the expert's). The turn rate's change is not priced: P_avg holds omega, not its
    rate, and a sliding-mode expert's omega switches from step to step."""
    change = (student[:, 1, 0] - student[:, 0, 0]) - (expert[:, 1, 0] - expert[:, 0, 0])
    return ((student - expert) ** 2 * weights).mean() + difference_weight * (change**2).mean()


def actor_parameters(policy: Any) -> list[th.nn.Parameter]:
    """The mean's parameters: the actor's layers and action head (the log-std and the critic excluded)."""
    extractor = [] if policy.share_features_extractor else list(policy.pi_features_extractor.parameters())
    return [*extractor, *policy.mlp_extractor.policy_net.parameters(), *policy.action_net.parameters()]


def critic_parameters(policy: Any) -> list[th.nn.Parameter]:
    return [*policy.mlp_extractor.value_net.parameters(), *policy.value_net.parameters()]


def distill(model: PPO, expert: Any, to_action: ToAction, settings: DistillSettings,
            progress: Callable[[str], None] | None = None, view: ExpertView | None = None) -> dict[str, Any]:  # fmt: skip
    """Distil ``expert`` into ``model``'s policy in place (its env: the conf file's, under VecNormalize,
    whose statistics the rollouts update; ``to_action``: the inverse of that env's action map). Returns the
    record for the model card: data set size, losses, the expert's and the student's mean return per round, seeds, wall time."""
    venv = model.get_vec_normalize_env()
    if venv is None:
        raise ValueError("the model must train on a VecNormalize env: its statistics are stored with the distilled policy")
    policy = model.policy
    generator = th.Generator().manual_seed(settings.seed)
    began = time.perf_counter()
    say = progress or (lambda _: None)
    venv.training = True

    def student(observation: np.ndarray) -> np.ndarray:
        with th.no_grad():
            return mean_action(policy, th.as_tensor(observation, dtype=th.float32)).numpy()

    rounds: list[Rollout] = [collect(venv, expert, to_action, settings.bc_steps, settings.round_seed(0), view=view)]
    record: dict[str, Any] = {"rounds": [], "teacher_view": (view or ExpertView()).name}

    weights = th.tensor([settings.speed_weight, 1.0])

    def train_actor() -> float:
        venv.training = False  # frozen statistics while training (rollouts update them again)
        observations, targets = (np.concatenate(parts) for parts in zip(*(consecutive_pairs(r) for r in rounds), strict=True))
        inputs, targets = _normalized(venv, observations).reshape(-1, 2, observations.shape[-1]), th.as_tensor(targets)

        def loss_of(rows: th.Tensor) -> th.Tensor:
            return action_loss(mean_action(policy, inputs[rows].reshape(-1, inputs.shape[-1])).reshape(-1, 2, 2), targets[rows],
                               weights, settings.difference_weight)  # fmt: skip

        loss = fit(loss_of, actor_parameters(policy), len(inputs), settings, generator, settings.epochs)
        venv.training = True
        return loss

    for index in range(settings.dagger_rounds + 1):
        loss = train_actor()
        latest = rounds[-1]
        entry = {"round": index, "driver": "expert" if index == 0 else "student", "expert_share": settings.dagger_beta ** index,
                 "pairs": int(latest.targets[..., 0].size),
                 "seed": f"{settings.round_seed(index)} + robot index", "mean_reward_per_step": float(latest.rewards.mean()),
                 "episode_ends": int(latest.dones.sum()), "actor_mse_after": loss}  # fmt: skip
        record["rounds"].append(entry)
        say(f"distill: round {index} ({entry['driver']}), {sum(r.targets.shape[0] * r.targets.shape[1] for r in rounds)} pairs, "
            f"mean reward per step {entry['mean_reward_per_step']:.4f}, {entry['episode_ends']} episode ends, actor MSE {loss:.2e}")
        if index < settings.dagger_rounds:
            rounds.append(collect(venv, expert, to_action, settings.dagger_steps, settings.round_seed(index + 1), actor=student,
                                  beta=settings.dagger_beta ** (index + 1), view=view))  # fmt: skip

    venv.training = False
    returns, valid = discounted_returns(rounds[0], model.gamma)
    if not valid.any():
        raise ValueError(f"bc_steps {settings.bc_steps} leaves no value target: the returns need {TAIL_HORIZONS / (1.0 - model.gamma):.0f} "
                         f"steps of tail; give more steps")  # fmt: skip
    scaled = returns / np.sqrt(venv.ret_rms.var + venv.epsilon)  # PPO's value is of VecNormalize's scaled rewards
    inputs = _normalized(venv, rounds[0].observations)[th.as_tensor(valid.reshape(-1))]
    values = th.as_tensor(scaled.reshape(-1)[valid.reshape(-1)], dtype=th.float32)
    value_loss = fit(lambda rows: th.nn.functional.mse_loss(state_value(policy, inputs[rows]), values[rows]), critic_parameters(policy),
                     len(inputs), settings, generator, settings.value_epochs)  # fmt: skip
    venv.training = True
    record.update({
        "dataset_pairs": int(sum(r.targets.shape[0] * r.targets.shape[1] for r in rounds)),
        "value_targets": int(valid.sum()),
        "value_mse": value_loss,
        "settings": dataclasses.asdict(settings),
        "wall_time_s": round(time.perf_counter() - began, 1),
    })  # fmt: skip
    return record


def init_from(model: PPO, directory: Any, action_map: dict[str, Any]) -> dict[str, Any]:
    """Start ``model`` (built from a conf file, not yet trained) from the stored model ``directory``:
    its policy weights and its observation and return statistics; the log-std is reset to the conf
    file's ``log_std_init``, so the conf file sets the initial exploration. Refused, with
    ModelFileError, unless the stored model reads the same observation layout and acts through the
    same ``action_map``, and its network has the conf file's shape. Returns the record for the card."""
    from wmr_train.card import ModelFileError, layout
    from wmr_train.model_store import POLICY, read_model, sha256

    stored = read_model(directory)
    stored.refuse_snapshots("be trained from")
    if stored.card.get("observation_layout") != layout():
        raise ModelFileError(f"cannot start from {directory}: it reads the observation layout {stored.card.get('observation_layout')}, "
                             f"the current env's is {layout()}; distil or train it again")  # fmt: skip
    if stored.card.get("action_map") != action_map:
        raise ModelFileError(f"cannot start from {directory}: it acts through action map {stored.card.get('action_map')}, "
                             f"the conf file's env through {action_map}")  # fmt: skip
    statistics = stored.normalization(model.observation_space.shape[0])
    if statistics is None:
        raise ModelFileError(f"cannot start from {directory}: it holds no observation statistics")
    log_std_init = float(model.policy_kwargs.get("log_std_init", 0.0))
    try:
        model.policy.load_state_dict(stored.tensors(POLICY))
    except (RuntimeError, ValueError, KeyError) as error:
        reason = f"{type(error).__name__}: {error}"
        raise ModelFileError(f"cannot start from {directory}: its network differs from the conf file's ({reason})") from None
    with th.no_grad():
        model.policy.log_std.fill_(log_std_init)
    statistics.apply_to(model.get_vec_normalize_env())
    return {"path": str(directory), "card_sha256": sha256(stored.directory / "card.json"), "log_std_init": log_std_init,
            "distillation": stored.card.get("distillation")}  # fmt: skip


def anchor_policy(record: dict[str, Any]) -> Any:
    """The policy a bc-ppo run started from, for a resumed run: the model at the card's ``init_from``
    path, refused unless its card is the one the run started from."""
    from wmr_train.card import ModelFileError
    from wmr_train.model_store import read_model, sha256

    stored = read_model(record["path"])
    if sha256(stored.directory / "card.json") != record["card_sha256"]:
        raise ModelFileError(f"cannot resume: the model this run started from, {record['path']}, has changed since")
    return stored.policy()
