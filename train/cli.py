"""``wmr train`` / ``python -m wmr_train``: train an agent on WMRSlip-v0 from the hyperparameter YAML.

``--algo`` picks the algorithm: ``ppo`` (and its variants ``caps-ppo``, ``bc-ppo``), or the off-policy ``sac``,
``td3`` (stable-baselines3), ``tqc`` and ``crossq`` (sb3-contrib), each with its YAML ``train/<algo>.yml``
(``--conf-file`` to give another); ``--backend sbx`` trains SAC, TD3, TQC or CrossQ with SBX, the JAX port of SB3,
faster on a CPU, into the same model format (:mod:`wmr_train.sbx_backend`). The run directory (``--out``) receives,
each model a directory of data (:mod:`wmr_train.model_store`: its card, policy and optimizer tensors, observation statistics and, for an
off-policy run's last model and checkpoints, the replay buffer's arrays, with the card's SHA-256 of each)

- ``ppo/`` (PPO and its variants) or ``<algo>/``: the selected model (the best held-out evaluation when
  evaluating, else the last);
- ``last_model/`` and ``best_model/``: the last and the best policies;
- ``checkpoints/``: periodic ``<ppo or algo>_<N>_steps/``;
- ``logs/segment_<first step>/``: ``progress.csv`` and TensorBoard events (one segment per run,
  so a resumed run adds a segment instead of overwriting the CSV);
- ``evaluations/evaluations.npz``: SB3's record of this segment's evaluations.

Seeds: the training robots are seeded ``TRAINING_SEEDS + seed + i`` and the evaluation robots
``EVALUATION_SEEDS + seed + i`` (i < number of envs), far from the small seeds a benchmark draws,
so evaluation and benchmark episodes are held out from training. ``--resume DIR`` loads a stored
model (weights, optimizer state, statistics; nothing is unpickled) and continues its step count up
to ``--total-steps``. Training is deterministic for a
given seed on CPU with ``--threads 1``: a card's command rebuilds its model bit for bit.

To ship a run's model: copy its ``ppo/`` directory to ``train/models/ppo/`` (``make_agent("ppo")``'s default), an
off-policy one's ``<algo>/`` to ``train/models/<algo>/``.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import shlex
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

import wmr_gym
from wmr_files.atomic import replace_directory_atomically
from wmr_files.output_manifest import claim_run_folder, exclusive
from wmr_files.provenance import git_commit
from wmr_gym.env import action_scale_of
from wmr_gym.scenarios import WMRConfig
from wmr_train import hyperparams, sbx_backend
from wmr_train.action_map import VEC_FORMS, action_map_of
from wmr_train.action_scaling import RescaledAction, VecRescaledAction
from wmr_train.callbacks import BEST_MODEL, Checkpoints, HeldOutEvaluation
from wmr_train.card import CARD_VERSION, ModelFileError, fingerprint, layout, library_versions
from wmr_train.model_store import POLICY, load_optimizer_state, load_replay_arrays, read_model, rewrite_card, save_model
from wmr_train.shaping import SurvivalBonus, VecSurvivalBonus

TRAINING_SEEDS = 2_000_000
EVALUATION_SEEDS = 1_000_000
SELECTED, LAST = "ppo", "last_model"
OFF_POLICY = {"sac": ("stable_baselines3", "SAC"), "td3": ("stable_baselines3", "TD3"), "tqc": ("sb3_contrib", "TQC"),
              "crossq": ("sb3_contrib", "CrossQ")}  # fmt: skip
"""The off-policy algorithms of ``--algo``: their module and class."""
ALGORITHMS = ("ppo", "caps-ppo", "bc-ppo", *OFF_POLICY)
VEC_ENVS = ("native", "dummy")
VEC_COUNTERPARTS = {RescaledAction: VecRescaledAction, SurvivalBonus: VecSurvivalBonus, **VEC_FORMS}
"""Env wrappers the native vector env can apply, and their VecEnv form."""


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows defaults, except None ones (their help says where the value comes from)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        return action.help if action.default is None else super()._get_help_string(action)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="wmr train",
        description="Train an agent (PPO and its variants, SAC, TD3, TQC, CrossQ) on WMRSlip-v0 with the hyperparameters of an "
                    "rl-zoo3 YAML file.",
        formatter_class=_HelpFormatter,
    )
    p.add_argument("--conf-file", type=Path, default=None,
                   help="rl-zoo3 YAML (entry WMRSlip-v0); default: train/<algo>.yml, PPO's for its variants")
    p.add_argument("--total-steps", type=int, help="env steps in all, a resumed model's included (default: YAML n_timesteps)")
    p.add_argument("--algo", choices=ALGORITHMS, default="ppo",
                   help="ppo; caps-ppo: PPO with the CAPS smoothness terms (wmr_train.caps); bc-ppo: PPO anchored to a distilled "
                        "model; sac, td3 (stable-baselines3), tqc, crossq (sb3-contrib): off-policy, from scratch")  # fmt: skip
    p.add_argument("--backend", choices=sbx_backend.BACKENDS, default="torch",
                   help="torch: stable-baselines3's (sb3-contrib's); sbx: SBX's SAC, TD3, TQC or CrossQ (JAX, pip install "
                        "'wmr-gym[sbx]'), stored as the same torch policy")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="seed of torch, numpy, the training and the evaluation robots")
    p.add_argument("--n-envs", type=int, default=None, help="parallel robots (default: YAML n_envs)")
    p.add_argument("--out", type=Path, default=None, help="run directory (default: runs/ppo, an off-policy algorithm's runs/<algo>)")
    p.add_argument("--resume", type=Path, default=None, help="model directory to continue (RUN/last_model), keeping its step count")
    p.add_argument("--init-from", type=Path, default=None,
                   help="start from this model's weights and statistics (a distilled expert, wmr distill), at step 0")  # fmt: skip
    p.add_argument("--eval-freq", type=int, default=100_000, help="env steps between held-out evaluations (0: none, keep the last model)")
    p.add_argument("--eval-episodes", type=int, default=20, help="held-out episodes per evaluation")
    p.add_argument("--eval-dt", type=float, default=None,
                   help="control period [s] of the held-out evaluations, at most the YAML's dt (default: the YAML's): a policy "
                        "trained at a coarser period is then chosen at the period it is benchmarked at, over episodes as long")  # fmt: skip
    p.add_argument("--checkpoint-freq", type=int, default=250_000, help="env steps between checkpoints (0: none)")
    p.add_argument("--vec-env", choices=VEC_ENVS, default="native", help="native: wmr_gym's vector env; dummy: SB3 DummyVecEnv")
    p.add_argument("--threads", type=int, default=1, help="CPU threads of torch (of XLA too with --backend sbx; 1 is fastest)")
    p.add_argument("--device", default="cpu", help="torch device")
    p.add_argument("--no-progress-bar", action="store_true", help="hide the progress bar")
    p.add_argument("--verbose", action="store_true", help="print SB3's training tables")
    seeds = p.add_argument_group("several seeds (wmr_bench.seeds): one run directory OUT/seed_<s> each, in parallel local processes")
    seeds.add_argument("--seeds", help="train these seeds, e.g. 0-4 or 0,2,7; --resume DIR then continues the killed multi-seed run in DIR")
    seeds.add_argument("--ray", action="store_true", help="run the seeds as tasks of a local Ray instance")
    seeds.add_argument("--ray-address", help="run the seeds on an existing Ray cluster, HOST:PORT or 'auto'")
    seeds.add_argument("--num-cpus", type=int, help="seeds at a time: local processes or CPUs of a local Ray instance (default: every CPU)")
    seeds.add_argument("--serial", action="store_true", help="train the seeds one after the other in this process")
    return p


def main(argv: list[str] | None = None, several_seeds: Callable[[argparse.Namespace, list[str]], int] | None = None) -> int:
    """``wmr train``: one training run; with ``--seeds``, ``several_seeds(args, argv)`` runs them (the ``wmr`` command
    passes :func:`wmr_bench.seeds.train_seeds`, which runs on the benchmark's engine, a floor above this package)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser().parse_args(argv)
    if args.conf_file is None:
        args.conf_file = hyperparams.conf_file(args.algo)
    if args.out is None:
        args.out = Path("runs") / selected_name(args.algo)
    try:
        if args.seeds is not None:
            if several_seeds is None:
                raise ValueError("--seeds trains several seeds on an engine of wmr_bench: run it as `wmr train --seeds ...`")
            return several_seeds(args, argv)
        if args.ray_address is not None or args.num_cpus is not None or args.serial or args.ray:
            raise ValueError("--ray, --ray-address, --num-cpus and --serial apply to several seeds (--seeds) only")
        with exclusive(args.out):
            train(args, command="wmr train " + shlex.join(argv))
    except (ValueError, ModelFileError) as error:
        print(f"wmr train: error: {' '.join(str(error).split())}", file=sys.stderr)
        return 2
    except OSError as error:  # a full disk, a permission refused
        print(f"wmr train: error: {error.strerror or type(error).__name__} ({error.filename or args.out})", file=sys.stderr)
        return 1
    return 0


MAX_THREADS = 256


def check_device(name: str) -> str:
    """``name`` if torch can put a tensor on that device; ValueError naming ``--device`` otherwise."""
    try:
        torch.empty(1, device=torch.device(name))
    except (RuntimeError, AssertionError, ValueError) as error:
        reason = " ".join(str(error).split())[:160]
        raise ValueError(f"--device {name[:40]!r} is not a device torch can use here ({reason})") from None
    return name


def train(args: argparse.Namespace, command: str) -> Path:
    """Run one training segment as ``args`` say; returns the selected model's path."""
    params = hyperparams.load(args.conf_file)
    n_envs = params.n_envs if args.n_envs is None else args.n_envs
    total_steps = params.n_timesteps if args.total_steps is None else args.total_steps
    limits = (("--n-envs", n_envs, 1), ("--total-steps", total_steps, 1), ("--threads", args.threads, 1),
              ("--eval-freq", args.eval_freq, 0), ("--eval-episodes", args.eval_episodes, 1),
              ("--checkpoint-freq", args.checkpoint_freq, 0))
    for name, value, minimum in limits:
        if value < minimum:
            raise ValueError(f"{name} must be at least {minimum}, got {value}")
    if args.threads > MAX_THREADS or n_envs > hyperparams.MAX_N_ENVS or total_steps > hyperparams.MAX_TIMESTEPS:
        raise ValueError(f"--threads must be at most {MAX_THREADS}, --n-envs at most {hyperparams.MAX_N_ENVS} and --total-steps at most "
                         f"{hyperparams.MAX_TIMESTEPS:.0e}; got {args.threads}, {n_envs}, {total_steps}")  # fmt: skip
    check_device(args.device)
    backend = getattr(args, "backend", "torch")
    algorithm = sbx_backend.algorithm(args.algo, params.algorithm_kwargs, args.threads) if backend == "sbx" else _algorithm(args.algo)
    if backend == "sbx" and getattr(args, "init_from", None) is not None:
        raise ValueError("--init-from loads a torch policy into the run; --backend sbx trains from scratch")
    eval_params = dataclasses.replace(params, env_kwargs=evaluation_env(params.env_kwargs, args.eval_dt))
    if params.normalize_kwargs is None:
        raise ValueError(f"{args.conf_file}: normalize must be set: the agent applies the saved VecNormalize statistics")
    torch.set_num_threads(args.threads)
    set_random_seed(args.seed)
    out = claim_run_folder(args.out, command)

    env = make_env(args.vec_env, n_envs, TRAINING_SEEDS + args.seed, params)
    mapped = action_map_of(env)
    action_map = plain_action_map(env, params) if mapped is None else mapped.describe()
    env = VecNormalize(env, **params.normalize_kwargs)
    kwargs = copy.deepcopy(params.algorithm_kwargs)  # SBX adds to the policy_kwargs it is given
    try:
        model = algorithm(env=env, seed=args.seed, device=args.device, verbose=int(args.verbose), **kwargs)
    except TypeError as error:
        reason = " ".join(str(error).split())
        raise ValueError(f"{args.conf_file}: a hyperparameter is not one --algo {args.algo} takes ({reason})") from None
    previous: dict[str, Any] = {}
    initial = getattr(args, "init_from", None)
    if initial is not None and args.resume is not None:
        raise ValueError("--init-from starts a run, --resume continues one: give one of them")
    if args.resume is not None:
        previous = _resume(model, args.resume, action_map, args.seed)
    started_from = _start_from(model, initial, previous, action_map)
    start_steps = model.num_timesteps
    if total_steps <= start_steps:
        raise ValueError(f"--total-steps {total_steps} must exceed the resumed model's {start_steps} steps")

    card = {
        **training_card(command, args.seed, n_envs, params, args.conf_file, action_map),
        "vec_env": args.vec_env,
        "training_seeds": f"{TRAINING_SEEDS + args.seed} + robot index",
        "evaluation_seeds": f"{EVALUATION_SEEDS + args.seed} + robot index",
        **({"evaluation_dt": args.eval_dt} if args.eval_dt is not None else {}),
        **({"init_from": started_from} if started_from else {}),
    }
    if backend == "sbx":
        card.update(backend="sbx", libraries=library_versions(sbx_backend.LIBRARIES))
    segments = completed_segments(previous.get("segments", []), start_steps)
    card["segments"] = [*segments, {"command": command, "from_step": start_steps, "to_step": None, "wall_time_s": None}]  # in progress
    wall_time_before = previous.get("wall_time_s") or 0.0  # the resumed model's training time (a checkpoint's included)
    formats = ["csv", "tensorboard", *(["stdout"] if args.verbose else [])]
    model.set_logger(configure(str(out / "logs" / f"segment_{start_steps}"), formats))
    callbacks = []
    if args.checkpoint_freq:
        callbacks.append(Checkpoints(max(args.checkpoint_freq // n_envs, 1), out / "checkpoints", card, selected_name(args.algo),
                                     wall_time_before))  # fmt: skip
    evaluation = None
    if args.eval_freq:
        eval_seed = EVALUATION_SEEDS + args.seed
        eval_env = make_env(args.vec_env, min(args.eval_episodes, 20), eval_seed, eval_params)
        eval_env = VecNormalize(eval_env, **{**params.normalize_kwargs, "training": False, "norm_reward": False})
        evaluation = HeldOutEvaluation(eval_env, eval_seed, out, card, max(args.eval_freq // n_envs, 1), args.eval_episodes, verbose=1)
        if args.resume is not None and (out / BEST_MODEL).exists():
            evaluation.best_mean_reward = read_model(out / BEST_MODEL).card.get("evaluation", {}).get("mean_reward", -np.inf)
        if args.resume is not None:
            evaluation.continue_record(start_steps)
        callbacks.append(evaluation)

    began = time.perf_counter()
    model.learn(total_steps - start_steps, callback=callbacks, reset_num_timesteps=False, progress_bar=not args.no_progress_bar)
    wall_time = time.perf_counter() - began

    card.update({
        "total_steps": int(model.num_timesteps),
        "wall_time_s": round(wall_time_before + wall_time, 1),
        "segments": [*segments, {"command": command, "from_step": start_steps, "to_step": int(model.num_timesteps),
                                                      "wall_time_s": round(wall_time, 1)}],
    })  # fmt: skip
    save_model(model, out / LAST, {**card, "model_steps": int(model.num_timesteps)}, with_buffer=True)
    selected = LAST
    if evaluation is not None and (out / BEST_MODEL).exists():
        best = read_model(out / BEST_MODEL)
        rewrite_card(best, **{**card, **{k: best.card[k] for k in ("model_steps", "evaluation")}})
        selected = BEST_MODEL
    chosen = out / selected_name(args.algo)
    if selected == LAST:  # the policy as the last model holds it, without an off-policy run's replay buffer
        save_model(model, chosen, {**card, "model_steps": int(model.num_timesteps)})
    else:
        replace_directory_atomically(chosen, lambda temporary: shutil.copytree(out / selected, temporary, dirs_exist_ok=True))
    trained = f"{model.num_timesteps} steps" if start_steps == 0 else \
        f"{model.num_timesteps} steps (resumed at {start_steps}: {model.num_timesteps - start_steps})"  # fmt: skip
    print(f"wmr train: {trained} in {wall_time:.0f} s; selected {selected} -> {chosen}")
    return chosen


def evaluation_env(env_kwargs: dict[str, Any], eval_dt: float | None) -> dict[str, Any]:
    """The env ``env_kwargs`` at control period ``eval_dt`` (None: the training period) over episodes as long: its
    ``max_episode_steps`` and its objective reward's ``objective_horizon`` rescaled to the new period, and an objective
    reward in log error (``objective_error_scale``, a training reward) back to the ranked one, so that every model is
    evaluated and chosen on J_lambda. ValueError unless 0 < ``eval_dt`` <= the env's dt, a whole number of evaluation
    periods per training period, and a finite episode."""
    reward = env_kwargs.get("reward")
    if isinstance(reward, dict) and reward.get("objective_error_scale") is not None:
        env_kwargs = {**env_kwargs, "reward": {key: value for key, value in reward.items() if key != "objective_error_scale"}}
    if eval_dt is None:
        return env_kwargs
    config = WMRConfig.from_kwargs(**env_kwargs)
    ratio = config.dt / eval_dt if isinstance(eval_dt, float) and eval_dt > 0 else 0.0
    if not (ratio >= 1.0 and abs(ratio - round(ratio)) < 1e-9) or config.max_episode_steps is None:
        raise ValueError(f"--eval-dt must divide the YAML's dt ({config.dt} s) a whole number of times and the YAML's episodes be "
                         f"finite (max_episode_steps), got {eval_dt!r}")  # fmt: skip
    steps = round(ratio)
    kwargs = {**env_kwargs, "dt": eval_dt, "max_episode_steps": config.max_episode_steps * steps}
    reward = kwargs.get("reward")
    if isinstance(reward, dict) and reward.get("objective_lambda") is not None:
        kwargs["reward"] = {**reward, "objective_horizon": config.reward.objective_horizon * steps}
    return kwargs


def selected_name(algo: str) -> str:
    """The run's folder of its selected model, and its checkpoints' prefix: ``ppo`` for PPO and its variants, else the algorithm."""
    return algo if algo in OFF_POLICY else SELECTED


def completed_segments(segments: list[dict[str, Any]], resumed_at: int) -> list[dict[str, Any]]:
    """A resumed model's segments: a checkpoint's card ends with its segment in progress (``to_step`` None), which
    was killed; it ran up to the step the model resumes at, so the card keeps every segment's command."""
    if segments and segments[-1].get("to_step") is None:
        return [*segments[:-1], {**segments[-1], "to_step": int(resumed_at), "interrupted": True}]
    return list(segments)


def training_card(command: str, seed: int, n_envs: int, params: hyperparams.Hyperparameters, conf_file: Path,
                  action_map: dict[str, Any]) -> dict[str, Any]:  # fmt: skip
    """The card fields of every model a training command writes: its command and seed, the env it learned on (kwargs,
    fingerprint, observation layout, action map), its hyperparameters, and the code and libraries that trained it."""
    return {
        "card_version": CARD_VERSION,
        "command": command,
        "seed": seed,
        "n_envs": n_envs,
        "env_id": wmr_gym.ENV_ID,
        "env_kwargs": params.env_kwargs,
        "fingerprint": fingerprint(params.env_kwargs, action_map),
        "observation_layout": layout(),
        "action_map": action_map,
        "hyperparameters": params.raw,
        "conf_file": str(conf_file),
        "libraries": library_versions(),
        "git_commit": git_commit(Path(__file__).parent) or "unknown",  # the code that trains, not what is committed meanwhile
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def make_env(kind: str, n_envs: int, seed: int, params: hyperparams.Hyperparameters) -> VecEnv:
    """``n_envs`` robots, robot i seeded ``seed + i``, with the YAML's env wrappers (VecEnv forms
    for the native vector env); the caller adds VecNormalize. The evaluation env is built the same
    way, as rl-zoo3 builds it (and as SB3's statistics synchronization requires)."""
    wrappers = params.wrappers
    if kind == "dummy":
        def wrap(env: gym.Env) -> gym.Env:
            for wrapper, kwargs in wrappers:
                env = wrapper(env, **kwargs)
            return env

        return make_vec_env(wmr_gym.ENV_ID, n_envs=n_envs, seed=seed, env_kwargs=params.env_kwargs, wrapper_class=wrap)
    from wmr_gym.sb3 import make_sb3_vec_env

    venv: VecEnv = make_sb3_vec_env(n_envs, seed=seed, **params.env_kwargs)
    for wrapper, kwargs in wrappers:
        if wrapper not in VEC_COUNTERPARTS:
            raise ValueError(f"env_wrapper {wrapper.__name__} has no VecEnv form for --vec-env native; use --vec-env dummy")
        venv = VEC_COUNTERPARTS[wrapper](venv, **kwargs)
    return venv


def plain_action_map(env: VecEnv, params: hyperparams.Hyperparameters) -> dict[str, Any]:
    """The card's action map of a policy acting on the env's box: ``rescale`` by the (max_speed, max_turn_rate) its
    [-1, 1] actions are multiplied by (the YAML's RescaledAction's, or the env's bounds when its ``env_kwargs`` give
    ``action_scale: normalized``), or ``identity`` for a policy commanding (v, omega) itself."""
    scale = action_scale_of(WMRConfig.from_kwargs(**params.env_kwargs))
    if scale is None:  # a normalized env has no RescaledAction beside it: the wrapper refuses one
        while not isinstance(env, VecRescaledAction) and hasattr(env, "venv"):
            env = env.venv
        scale = env.scale if isinstance(env, VecRescaledAction) else None
    return {"kind": "identity"} if scale is None else {"kind": "rescale", "scale": [float(s) for s in scale]}


def _algorithm(name: str) -> type:
    if name in OFF_POLICY:
        import importlib

        module, attribute = OFF_POLICY[name]
        return getattr(importlib.import_module(module), attribute)
    if name == "caps-ppo":
        from wmr_train.caps import CAPSPPO

        return CAPSPPO
    if name == "bc-ppo":
        from wmr_train.bc_ppo import BCPPO

        return BCPPO
    return PPO


def _start_from(model: PPO, directory: Path | None, previous: dict[str, Any], action_map: dict[str, Any]) -> dict[str, Any] | None:
    """``--init-from``: load ``directory`` into ``model`` (:func:`wmr_train.cloning.init_from`); a bc-ppo
    run anchors to it, and a resumed bc-ppo run to the model its card started from. A run started so
    keeps the model's observation and return statistics fixed: the policy it starts from is a function
    of the inputs those statistics make, and a drift of them would move it on raw observations,
    which the anchor, comparing normalized inputs, cannot see. Returns the card's record."""
    from wmr_train.bc_ppo import BCPPO
    from wmr_train.cloning import anchor_policy, init_from

    record = previous.get("init_from")
    if directory is not None:
        record = init_from(model, directory, action_map)
    if record is not None:
        model.get_vec_normalize_env().training = False
    if isinstance(model, BCPPO):
        if record is None:
            raise ValueError("--algo bc-ppo anchors to the model it starts from: give --init-from DIR (a distilled model)")
        model.set_anchor(model.policy if directory is not None else anchor_policy(record))
    return record


def _resume(model: PPO, directory: Path, action_map: dict[str, Any], seed: int) -> dict[str, Any]:
    """Load a stored model's weights, optimizer state, statistics and step count into ``model``
    (built from the YAML), its random generators reseeded ``seed`` + its steps (an SBX model's PRNG keys then
    restored); returns its card. Nothing is unpickled (:mod:`wmr_train.model_store`).
    The model must be of ``model``'s algorithm and backend and act through the YAML's ``action_map``."""
    stored = read_model(directory)
    stored.refuse_snapshots("be resumed")
    if stored.card["algorithm"] != type(model).__name__:
        raise ModelFileError(f"cannot resume {directory}: it is a {stored.card['algorithm']} model, this run trains {type(model).__name__}")
    backend = "sbx" if sbx_backend.is_sbx(model) else "torch"
    if stored.card.get("backend", "torch") != backend:
        raise ModelFileError(f"cannot resume {directory} with --backend {backend}: it was trained with --backend "
                             f"{stored.card.get('backend', 'torch')}")  # fmt: skip
    if stored.card["action_map"] != action_map:
        raise ModelFileError(f"cannot resume {directory}: it acts through action map {stored.card['action_map']}, "
                             f"the conf file's env through {action_map}")  # fmt: skip
    statistics = stored.normalization(model.observation_space.shape[0])
    if statistics is None:
        raise ModelFileError(f"cannot resume {directory}: it holds no observation statistics")
    model.set_random_seed(seed + int(stored.card["num_timesteps"]))
    try:
        if backend == "sbx":
            sbx_backend.load_state(model, stored.sbx_state())
        else:
            model.policy.load_state_dict(stored.tensors(POLICY))
            load_optimizer_state(model, stored.optimizer_state())
    except ModelFileError as error:
        raise ModelFileError(f"cannot resume {directory}: {error}") from None
    except (RuntimeError, ValueError, KeyError) as error:
        raise ModelFileError(f"cannot resume {directory}: its network differs from the YAML's ({type(error).__name__}: {error})") from None
    statistics.apply_to(model.get_vec_normalize_env())
    buffer = stored.replay_buffer()
    if getattr(model, "replay_buffer", None) is not None:
        if buffer is None:
            raise ModelFileError(f"cannot resume {directory}: it holds no replay buffer (resume an off-policy run from RUN/last_model "
                                 f"or a checkpoint)")  # fmt: skip
        load_replay_arrays(model, buffer)
    model.num_timesteps = int(stored.card["num_timesteps"])
    model._n_updates = int(stored.card.get("n_updates", 0))
    return stored.card
