"""Train any stable-baselines3 algorithm on WMRSlip-v0 and store it for the benchmark.

What it shows: the native vector env as an SB3 VecEnv (``wmr_gym.sb3.make_sb3_vec_env``) with
``action_scale="normalized"`` (the policy acts in [-1, 1]^2, which the env maps onto its 6 m/s and
40 rad/s box; README "Action and observation boxes"), observation normalisation (VecNormalize),
training robots seeded from 2,000,000 (never the benchmark's held-out 100,000..), and the trained
model stored as a model directory of data only (``wmr_train.model_store``), which every loader of
this project reads:

    python examples/train_sb3.py --algo SAC --steps 50000 --out runs/sac
    python examples/evaluate_against_baselines.py --model runs/sac
    wmr bench --model sac=runs/sac --agents fsmc,stsmc --scenarios paper,random --difficulties 1

How long (2-core x86_64, 2026-12-15, other jobs running, load average 3 to 5): about 5 s for
``--steps 300`` (the test's size), 21-43 s for the default PPO run of 100 k steps, 85-137 s for
``--algo SAC --steps 50000``. Neither run tracks yet: on the benchmark's 100 held-out episodes the
default PPO scores IAE 22.0 and SAC at 50 k steps 36.6 (12 of 100 diverged), against FBTC's 5.08
and FSMC's 0.170. The shipped PPO (IAE 0.041) took 12 M steps with tuned hyperparameters
(``train/ppo.yml``, ``wmr train``).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

import stable_baselines3
import torch
from stable_baselines3.common.vec_env import VecNormalize

from wmr_gym import ENV_ID, WMRConfig
from wmr_gym.env import action_scale_of
from wmr_gym.sb3 import make_sb3_vec_env
from wmr_train.card import CARD_VERSION, fingerprint, layout, library_versions
from wmr_train.cli import TRAINING_SEEDS
from wmr_train.model_store import save_model

ALGORITHMS = ("PPO", "A2C", "SAC", "TD3", "DDPG")
"""stable-baselines3's algorithms for a continuous action box."""


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--algo", choices=ALGORITHMS, default="PPO", help="the SB3 algorithm (default: %(default)s)")
    parser.add_argument("--steps", type=int, default=100_000, help="env steps to train (default: %(default)s)")
    parser.add_argument("--n-envs", type=int, default=8, help="robots stepped together (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of torch and SB3; robot i is seeded 2,000,000 + seed + i (as wmr train)")
    parser.add_argument("--out", type=Path, default=Path("runs/example"), help="model directory to write (default: %(default)s)")
    args = parser.parse_args(argv)

    torch.set_num_threads(1)  # a small MLP trains fastest on one thread
    env_kwargs = {"action_scale": "normalized"}  # else WMRSlip-v0's defaults: the randomized scenario at difficulty 1
    venv = make_sb3_vec_env(args.n_envs, seed=TRAINING_SEEDS + args.seed, **env_kwargs)
    venv = VecNormalize(venv, norm_obs=True, norm_reward=True)
    algorithm = getattr(stable_baselines3, args.algo)
    extra = {"n_steps": 128, "batch_size": 256} if args.algo == "PPO" else {}  # PPO: update every 128 x n_envs steps
    model = algorithm("MlpPolicy", venv, seed=args.seed, device="cpu", verbose=0, **extra)
    model.learn(total_timesteps=args.steps)

    scale = action_scale_of(WMRConfig.from_kwargs(**env_kwargs))  # (max_speed, max_turn_rate) a normalized action is multiplied by
    action_map = {"kind": "rescale", "scale": [float(s) for s in scale]}  # how a loader maps the policy's actions to (v, omega)
    card = {  # what the loaders check: env kwargs and their fingerprint, the observation layout, the action map
        "card_version": CARD_VERSION,
        "command": "python examples/train_sb3.py " + shlex.join(sys.argv[1:] if argv is None else argv),
        "seed": args.seed,
        "training_seeds": f"{TRAINING_SEEDS + args.seed} + robot index",
        "env_id": ENV_ID,
        "env_kwargs": env_kwargs,
        "fingerprint": fingerprint(env_kwargs, action_map),
        "observation_layout": layout(),
        "action_map": action_map,
        "libraries": library_versions(),
    }
    out = save_model(model, args.out, card)
    print(f"trained {args.algo} for {model.num_timesteps} steps; stored in {out}")


if __name__ == "__main__":
    main()
