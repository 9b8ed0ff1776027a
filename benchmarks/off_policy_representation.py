"""What an off-policy learner needs to learn WMRSlip-v0 from scratch: the control period and the errors in log scale.

SAC with the hyperparameters of ``train/sac.yml`` (seed 0, its 8 training robots), trained at control period ``--dt``
(10 s episodes: 10 / dt periods, the objective reward's horizon alike) through the velocity map
(:class:`wmr_train.action_map.VecVelocityAction`) with or without its log-scale error features (``--error-scale``, 0:
none, which steps exactly as the env's normalized box). Every ``--chunk`` steps the deterministic policy drives the 20
first robots of the training-time evaluation range (seeds 1,000,000 + i) at the benchmark's 0.01 s, evaluated every
period (``--hold K``: each action held K periods instead), and the script prints and records J_lambda (minus the
objective return times 0.1 m dt), the IAE (rectangle rule on the observed errors) and the P_avg it implies.

The search of ``train/sac.yml``'s comments ran SBX's SAC (JAX; ``pip install sbx-rl``, not a dependency of wmr-gym),
faster here than stable-baselines3's at the same hyperparameters (``benchmarks/sbx_speed.py``), with ``--backend sbx``;
``--backend torch`` runs SB3's. ``--set NAME=VALUE`` replaces one of the YAML's hyperparameters (the run's
name says which). Writes ``docs/results/off-policy-representation/<name>.jsonl`` (``--out``), one line per chunk,
from which ``python -m wmr_bench.published --tables-only`` makes the table of docs/learning.md.

    .venv/bin/python -m benchmarks.off_policy_representation --backend sbx --dt 0.02 --error-scale 0.005 --steps 500000
"""

from __future__ import annotations

import argparse
import copy
import json
import re
import time
from pathlib import Path

import numpy as np
import yaml
from stable_baselines3.common.vec_env import VecNormalize

from wmr_files.atomic import write_text
from wmr_gym.observation import Obs
from wmr_gym.reward import OBJECTIVE_UNIT
from wmr_gym.sb3 import make_sb3_vec_env
from wmr_train import hyperparams
from wmr_train.action_map import VecVelocityAction
from wmr_train.cli import EVALUATION_SEEDS, TRAINING_SEEDS

BENCHMARK_DT = 0.01
EPISODE_SECONDS = 10.0


def env_kwargs(params: hyperparams.Hyperparameters, dt: float) -> dict:
    """The YAML's env at control period ``dt`` over 10 s episodes."""
    horizon = round(EPISODE_SECONDS / dt)
    reward = {**params.env_kwargs["reward"], "objective_horizon": horizon}
    return {**params.env_kwargs, "dt": dt, "max_episode_steps": horizon, "reward": reward}


def robots(params: hyperparams.Hyperparameters, n: int, seed: int, dt: float, mapping: dict) -> VecVelocityAction:
    """``n`` robots from ``seed`` at period ``dt`` acting through the velocity map of keyword arguments ``mapping``."""
    return VecVelocityAction(make_sb3_vec_env(n, seed=seed, **env_kwargs(params, dt)), **mapping)


def velocity_map(args: argparse.Namespace) -> dict:
    """The velocity map's keyword arguments the command line gives (0: the feature left out; the box: the env's unless given)."""
    box = {name: value for name, value in (("max_speed", args.max_speed), ("max_turn_rate", args.max_turn_rate)) if value}
    return {**box, "error_scale": args.error_scale or None, "error_memory": args.error_memory or None}


def evaluate(model, train_env: VecNormalize, params: hyperparams.Hyperparameters, mapping: dict, hold: int, n: int = 20):
    """(J_lambda, IAE, P_avg, diverged episodes) of the deterministic policy on ``n`` evaluation robots at 0.01 s."""
    env = VecNormalize(robots(params, n, EVALUATION_SEEDS, BENCHMARK_DT, mapping), training=False, norm_reward=False)
    env.obs_rms = train_env.obs_rms
    observation, done = env.reset(), np.zeros(n, dtype=bool)
    total, iae, length, period = np.zeros(n), np.zeros(n), np.zeros(n), 0
    while not done.all():
        if period % hold == 0:
            action, _ = model.predict(observation, deterministic=True)
        observation, reward, ended, _ = env.step(action)
        raw = env.get_original_obs()
        iae += np.where(done | ended, 0.0, np.abs(raw[:, Obs.ERROR_X]) + np.abs(raw[:, Obs.ERROR_Y])) * BENCHMARK_DT
        total += np.where(done, 0.0, reward)
        length += ~done
        done |= ended
        period += 1
    j = -total * OBJECTIVE_UNIT * BENCHMARK_DT  # the objective reward's unit e_u (wmr_gym.reward)
    effort_weight = params.env_kwargs["reward"]["objective_lambda"] * EPISODE_SECONDS  # lambda t_f
    diverged = int((length < round(EPISODE_SECONDS / BENCHMARK_DT)).sum())  # ended before the horizon
    return float(j.mean()), float(iae.mean()), float((j.mean() - iae.mean()) / effort_weight), diverged


def override(text: str) -> tuple[str, object]:
    """``NAME=VALUE`` of ``--set`` as (NAME, VALUE read as YAML)."""
    name, equals, value = text.partition("=")
    if not equals or not name.isidentifier():
        raise argparse.ArgumentTypeError(f"--set takes NAME=VALUE, got {text!r}")
    return name, yaml.safe_load(value)


def slug(value: object) -> str:
    """A ``--set`` value as part of a file name: a float as %g, anything else its JSON with every run of other characters
    than letters, digits, '.', '+' and '-' one '_' (``{"net_arch": [256, 256]}``: ``net_arch_256_256``)."""
    text = f"{value:g}" if isinstance(value, float) else json.dumps(value)
    return re.sub(r"[^A-Za-z0-9.+-]+", "_", text).strip("_")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--backend", choices=("sbx", "torch"), default="torch")
    p.add_argument("--conf-file", type=Path, default=Path("train/sac.yml"))
    p.add_argument("--dt", type=float, default=0.02, help="training control period [s]")
    p.add_argument("--error-scale", type=float, default=0.005, help="the velocity map's error_scale [m]; 0: no features")
    p.add_argument("--error-memory", type=float, default=0.0,
                   help="the velocity map's error_memory [s], the errors' weighted mean as an input too; 0: none")  # fmt: skip
    p.add_argument("--max-speed", type=float, default=0.0, help="the velocity map's max_speed [m/s]; 0: the env's box")
    p.add_argument("--max-turn-rate", type=float, default=0.0, help="the velocity map's max_turn_rate [rad/s]; 0: the env's box")
    p.add_argument("--steps", type=int, default=500_000)
    p.add_argument("--chunk", type=int, default=50_000)
    p.add_argument("--hold", type=int, default=1, help="periods each evaluation action is held")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", type=override,
                   help="a hyperparameter of the YAML replaced (VALUE read as YAML), e.g. target_entropy=-6.0; repeatable")  # fmt: skip
    p.add_argument("--out", type=Path, default=Path("docs/results/off-policy-representation"))
    args = p.parse_args()
    if args.backend == "sbx":
        from sbx import SAC
    else:
        import torch
        from stable_baselines3 import SAC

        torch.set_num_threads(1)
    params = hyperparams.load(args.conf_file)
    # each --set read as the YAML's own entry would be (a schedule 'lin_<x>', a 'dict(...)' policy_kwargs)
    kwargs = dict(params.algorithm_kwargs) | hyperparams.interpret({**params.raw, **dict(args.set)}).algorithm_kwargs
    kwargs.pop("policy", None)
    training_robots = robots(params, params.n_envs, TRAINING_SEEDS + args.seed, args.dt, velocity_map(args))
    train_env = VecNormalize(training_robots, **params.normalize_kwargs)
    changed = "".join(f"-{key}{slug(value)}" for key, value in args.set)
    given = (("memory", args.error_memory), ("speed", args.max_speed), ("turn", args.max_turn_rate))
    mapped = "".join(f"-{label}{value:g}" for label, value in given if value)
    name = f"sac-{args.backend}-dt{args.dt:g}-features{args.error_scale:g}{mapped}-hold{args.hold}{changed}-seed{args.seed}"
    model = SAC("MlpPolicy", train_env, seed=args.seed, **copy.deepcopy(kwargs))  # SBX adds to a policy_kwargs it is given
    if callable(kwargs["learning_rate"]):  # a schedule spans --steps, not each chunk's learn() (which restarts SB3's progress)
        model.lr_schedule = lambda _progress: kwargs["learning_rate"](1.0 - model.num_timesteps / args.steps)
    lines, began = [], time.perf_counter()
    while model.num_timesteps < args.steps:
        model.learn(args.chunk, reset_num_timesteps=False)
        j, iae, effort, diverged = evaluate(model, train_env, params, velocity_map(args), args.hold)
        line = {"steps": int(model.num_timesteps), "wall_s": round(time.perf_counter() - began, 1), "J": j, "IAE": iae, "P_avg": effort,
                "diverged": diverged}  # fmt: skip
        print(name, json.dumps(line), flush=True)
        lines.append(json.dumps({"run": name, "conf_file": str(args.conf_file), **({"set": dict(args.set)} if args.set else {}), **line}))
        write_text(args.out / f"{name}.jsonl", "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
