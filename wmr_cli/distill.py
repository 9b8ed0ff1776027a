"""``wmr distill``: one seed of the distil-then-fine-tune recipe in one command.

1. The expert, an agent of ``wmr_baselines.make_agent`` by name (``--expert``: a tuned classical agent,
   a learned agent, any registered name), built for the conf file's env (its control period, and for a
   ``-predicted`` expert its nominal latency and actuator lag: ``make_agent(name, env=env)``), is distilled
   into a PPO ``MlpPolicy`` by behaviour cloning
   and DAgger, its value head fitted to the expert's returns (:mod:`wmr_train.cloning`); the result,
   with its observation statistics, is stored as ``OUT/distilled/``.
2. PPO fine-tunes it (``wmr train --algo bc-ppo --init-from OUT/distilled``, :mod:`wmr_train.bc_ppo`)
   on the conf file's effort-aware reward, writing the run directory ``OUT`` as ``wmr train`` does
   (its selected model ``OUT/ppo/``). ``--total-steps 0`` stops after step 1 (``OUT/ppo/`` is then
   the distilled model).

Rerunning the same command continues a killed run: a complete ``OUT/distilled/`` is kept (its card
must name the same expert and seed), and ``OUT/last_model/`` is resumed. The expert is resolved here,
not in ``wmr_train``, which does not import the agents' package.
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import sys
from pathlib import Path

DISTILLED = "distilled"
TEACHER_VIEWS = ("observation", "noise-free")
"""``--teacher-view``: the expert sees the student's observation, or the robots' observation without measurement noise
(``WMRSlipVectorEnv.noise_free_observation``: privileged, for the teacher of a student that sees the noisy one)."""


def parser() -> argparse.ArgumentParser:
    from wmr_train.cloning import DEFAULT_RECIPE, DistillSettings
    from wmr_train.importing import json_object

    defaults = DistillSettings()
    p = argparse.ArgumentParser(prog="wmr distill", formatter_class=argparse.ArgumentDefaultsHelpFormatter,
                                description="Distil an expert agent into a PPO policy (behaviour cloning, DAgger), then "
                                            "fine-tune it with PPO anchored to it (one training seed).")  # fmt: skip
    p.add_argument("--expert", default="bsmc-tuned", help="the expert: any agent name of wmr_baselines.make_agent")
    p.add_argument("--expert-gains", type=json_object, default={}, help="JSON keyword arguments of the expert (e.g. '{\"lam\": 1e-7}')")
    p.add_argument("--teacher-view", choices=TEACHER_VIEWS, default="observation",
                   help="what the expert sees: the student's observation, or the env's privileged noise-free one (a teacher only)")
    p.add_argument("--seed", type=int, default=0, help="seed of the distillation robots, torch, and the fine-tuning run")
    p.add_argument("--conf-file", type=Path, default=DEFAULT_RECIPE, help="rl-zoo3 YAML: env, reward, network, fine-tuning PPO")
    p.add_argument("--out", type=Path, default=Path("runs/distill"), help="run directory")
    p.add_argument("--n-envs", type=int, default=defaults.n_envs, help="robots per distillation round")
    p.add_argument("--bc-steps", type=int, default=defaults.bc_steps, help="steps per robot of the expert's round")
    p.add_argument("--dagger-rounds", type=int, default=defaults.dagger_rounds, help="rounds driven by the student")
    p.add_argument("--dagger-steps", type=int, default=defaults.dagger_steps, help="steps per robot of each DAgger round")
    p.add_argument("--dagger-beta", type=float, default=defaults.dagger_beta,
                   help="DAgger's mixture: in round i the expert drives each robot-step with probability BETA^i (0: the student alone)")
    p.add_argument("--epochs", type=int, default=defaults.epochs, help="passes over the data set after each round")
    p.add_argument("--speed-weight", type=float, default=defaults.speed_weight, help="weight of the speed's error against the turn rate's")
    p.add_argument("--difference-weight", type=float, default=defaults.difference_weight,
                   help="weight of the error of each step's change of action (the commanded acceleration)")  # fmt: skip
    p.add_argument("--total-steps", type=int, help="PPO fine-tuning env steps (default: YAML n_timesteps; 0: distil only)")
    p.add_argument("--eval-freq", type=int, default=100_000, help="env steps between held-out evaluations of the fine-tuning")
    p.add_argument("--eval-episodes", type=int, default=20, help="held-out episodes per evaluation")
    p.add_argument("--checkpoint-freq", type=int, default=250_000, help="env steps between checkpoints of the fine-tuning (0: none)")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--no-progress-bar", action="store_true", help="hide the fine-tuning progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    from wmr_files.output_manifest import claim_run_folder, exclusive
    from wmr_train.card import ModelFileError

    command = "wmr distill " + shlex.join(argv)
    try:
        with exclusive(args.out):  # the distillation step; the fine-tuning's wmr train takes the lock itself
            claim_run_folder(args.out, command)
            distilled = distil(args, command)
            if args.total_steps == 0:
                from wmr_files.atomic import replace_directory_atomically

                replace_directory_atomically(args.out / "ppo", lambda temporary: shutil.copytree(distilled, temporary, dirs_exist_ok=True))
                print(f"wmr distill: distilled only -> {args.out / 'ppo'}")
                return 0
        from wmr_train.cli import LAST
        from wmr_train.cli import main as train_main

        common = ["--conf-file", str(args.conf_file), "--seed", str(args.seed), "--out", str(args.out), "--algo", "bc-ppo",
                  "--eval-freq", str(args.eval_freq), "--eval-episodes", str(args.eval_episodes), "--threads", str(args.threads),
                  "--checkpoint-freq", str(args.checkpoint_freq),
                  *(["--total-steps", str(args.total_steps)] if args.total_steps is not None else []),
                  *(["--no-progress-bar"] if args.no_progress_bar else [])]  # fmt: skip
        start = ["--resume", str(args.out / LAST)] if (args.out / LAST).exists() else ["--init-from", str(distilled)]
        return train_main([*common, *start])
    except (ValueError, ModelFileError) as error:
        print(f"wmr distill: error: {error}", file=sys.stderr)
        return 2


def distil(args: argparse.Namespace, command: str) -> Path:
    """Step 1: ``OUT/distilled/`` (kept if a complete one of the same expert and seed is there)."""
    import gymnasium as gym
    import numpy as np
    import torch
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    import wmr_gym
    from wmr_baselines import make_agent
    from wmr_train import hyperparams
    from wmr_train.action_map import AccelerationMap, ResidualMap, action_map_of
    from wmr_train.bc_ppo import BCPPO
    from wmr_train.cli import make_env, plain_action_map, training_card
    from wmr_train.cloning import DistillSettings, distill, expert_view, rescale_inverse
    from wmr_train.model_store import read_model, save_model

    target = args.out / DISTILLED
    if (target / "card.json").is_file():
        card = read_model(target).card
        made = card.get("distillation", {})
        view = made.get("teacher_view", "observation")
        if (made.get("expert") != args.expert or made.get("expert_gains", {}) != args.expert_gains or card.get("seed") != args.seed
                or view != args.teacher_view):  # fmt: skip
            raise ValueError(f"{target} holds a distillation of {made.get('expert')!r} {made.get('expert_gains', {})} seeing its {view} "
                             f"with seed {card.get('seed')}, not of {args.expert!r} {args.expert_gains} seeing its {args.teacher_view} "
                             f"with seed {args.seed}; choose another --out")  # fmt: skip
        print(f"wmr distill: keeping {target}")
        return target
    settings = DistillSettings(seed=args.seed, n_envs=args.n_envs, bc_steps=args.bc_steps, dagger_rounds=args.dagger_rounds,
                               dagger_steps=args.dagger_steps, dagger_beta=args.dagger_beta, epochs=args.epochs,
                               speed_weight=args.speed_weight, difference_weight=args.difference_weight)  # fmt: skip
    if args.threads < 1:
        raise ValueError(f"--threads must be at least 1, got {args.threads}")
    params = hyperparams.load(args.conf_file)
    if params.normalize_kwargs is None:
        raise ValueError(f"{args.conf_file}: normalize must be set: the distilled policy is stored with its observation statistics")
    torch.set_num_threads(args.threads)
    set_random_seed(args.seed)
    loop = gym.make(wmr_gym.ENV_ID, **params.env_kwargs)  # the conf file's env: its dt, and a -predicted expert's nominal loop
    try:
        expert = make_agent(args.expert, env=loop, **args.expert_gains)
    except TypeError as error:
        raise ValueError(f"--expert-gains: {error}") from None
    finally:
        loop.close()
    env = make_env("native", settings.n_envs, settings.round_seed(0), params)
    mapped = action_map_of(env)
    plain = plain_action_map(env, params) if mapped is None else None
    if plain is not None and plain["kind"] == "rescale":
        action_map, to_action = plain, rescale_inverse(np.asarray(plain["scale"]))
    elif isinstance(mapped, AccelerationMap) or (isinstance(mapped, ResidualMap) and mapped.observe_base):
        action_map, to_action = mapped.describe(), mapped.action_of
    else:
        raise ValueError(f"{args.conf_file}: the student must act through a rescale, an acceleration or a residual action map that "
                         f"observes its base (observe_base: true), not {mapped.describe()}")  # fmt: skip
    model = BCPPO(env=VecNormalize(env, **params.normalize_kwargs), seed=args.seed, device="cpu", **params.algorithm_kwargs)
    view = expert_view(env, args.teacher_view)
    record = distill(model, expert, to_action, settings, progress=lambda line: print(line, flush=True), view=view)
    card = {
        **training_card(command, args.seed, settings.n_envs, params, args.conf_file, action_map),
        "distillation": {"expert": args.expert, "expert_gains": args.expert_gains, "expert_agent": repr(expert), **record},
        "wall_time_s": record["wall_time_s"],
    }
    save_model(model, target, card)
    print(f"wmr distill: {record['dataset_pairs']} pairs from {args.expert} in {record['wall_time_s']:.0f} s -> {target}")
    return target
