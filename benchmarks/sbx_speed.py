"""Training speed of SBX's SAC or CrossQ (JAX) against stable-baselines3's SAC or sb3-contrib's CrossQ (torch), as a
ratio in one process.

Both train ``--algo`` with the hyperparameters and the representation of ``train/<algo>.yml`` (SAC's: 8 robots, 2
gradient steps per vector step, 128 x 128, the velocity map with the log-scale errors, 0.02 s; CrossQ's the same with
its 128 x 128 actor and 256 x 256 critic) from seed 0, past ``learning_starts`` (and SBX's compilation) first; then they
alternate, ``--rounds`` chunks of ``--chunk`` env steps each, so that the load of a shared machine hits both alike. One
torch thread; JAX on its default CPU settings. Needs ``pip install sbx-rl`` (not a dependency of wmr-gym). Writes
``docs/results/performance/sbx_speed.json`` (SAC) or ``sbx_speed_crossq.json`` (``--out``) with the machine and the date.

    python -m benchmarks.sbx_speed
    python -m benchmarks.sbx_speed --algo crossq
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from stable_baselines3.common.vec_env import VecNormalize

from benchmarks.off_policy_representation import robots
from wmr_files.atomic import write_text
from wmr_train import hyperparams
from wmr_train.cli import TRAINING_SEEDS


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--chunk", type=int, default=8000)
    p.add_argument("--rounds", type=int, default=4)
    p.add_argument("--algo", choices=("sac", "crossq"), default="sac")
    p.add_argument("--out", type=Path, help="default: docs/results/performance/sbx_speed.json, sbx_speed_crossq.json for CrossQ")
    args = p.parse_args()
    import sb3_contrib
    import sbx
    import stable_baselines3
    import torch

    torch.set_num_threads(1)
    out = args.out or Path("docs/results/performance") / ("sbx_speed.json" if args.algo == "sac" else f"sbx_speed_{args.algo}.json")
    torch_library, name = (stable_baselines3, "SAC") if args.algo == "sac" else (sb3_contrib, "CrossQ")
    params = hyperparams.load(f"train/{args.algo}.yml")
    kwargs = {key: value for key, value in params.algorithm_kwargs.items() if key != "policy"}
    dt, error_scale = params.env_kwargs["dt"], params.wrappers[0][1]["error_scale"]
    models = {}
    for backend, library in (("torch", torch_library), ("sbx", sbx)):
        env = VecNormalize(robots(params, params.n_envs, TRAINING_SEEDS, dt, {"error_scale": error_scale}), **params.normalize_kwargs)
        models[backend] = getattr(library, name)("MlpPolicy", env, seed=0, **kwargs)
        models[backend].learn(kwargs["learning_starts"] + args.chunk)
    seconds = {backend: [] for backend in models}
    for _ in range(args.rounds):
        for backend, model in models.items():
            began = time.perf_counter()
            model.learn(args.chunk, reset_num_timesteps=False)
            seconds[backend].append(time.perf_counter() - began)
    rates = {backend: args.chunk / np.array(times) for backend, times in seconds.items()}
    result = {
        "what": f"Training speed of SBX's {name} (JAX) against {torch_library.__name__}'s (torch), as a ratio in one process.",
        "algo": args.algo,
        "steps_per_second": {backend: [round(float(r), 1) for r in rate] for backend, rate in rates.items()},
        "ratio_sbx_over_torch": round(float(np.median(rates["sbx"] / rates["torch"])), 2),
        "chunk": args.chunk,
        "rounds": args.rounds,
        "versions": {"sbx": sbx.__version__, "stable_baselines3": stable_baselines3.__version__, "sb3_contrib": sb3_contrib.__version__,
                     "torch": torch.__version__},  # fmt: skip
        "machine": {"processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(), "python": platform.python_version()},
        "created_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "command": "python -m benchmarks.sbx_speed" + ("" if args.algo == "sac" else f" --algo {args.algo}"),
    }
    write_text(out, json.dumps(result, indent=2) + "\n")
    print(json.dumps(result["steps_per_second"]), "ratio", result["ratio_sbx_over_torch"])


if __name__ == "__main__":
    main()
