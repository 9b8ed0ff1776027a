"""Training speed of SBX's SAC (JAX) against stable-baselines3's (torch), as a ratio in one process.

Both train SAC with the hyperparameters and the representation of ``train/sac.yml`` (8 robots, 2 gradient steps per
vector step, 128 x 128, the velocity map with the log-scale errors, 0.02 s) from seed 0, past ``learning_starts`` (and
SBX's compilation) first; then they alternate, ``--rounds`` chunks of ``--chunk`` env steps each, so that the load of a
shared machine hits both alike. One torch thread; JAX on its default CPU settings. Needs ``pip install sbx-rl`` (not a
dependency of wmr-gym). Writes ``docs/results/performance/sbx_speed.json`` (``--out``) with the machine and the date.

    python -m benchmarks.sbx_speed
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
    p.add_argument("--out", type=Path, default=Path("docs/results/performance/sbx_speed.json"))
    args = p.parse_args()
    import sbx
    import stable_baselines3
    import torch

    torch.set_num_threads(1)
    params = hyperparams.load("train/sac.yml")
    kwargs = {key: value for key, value in params.algorithm_kwargs.items() if key != "policy"}
    dt, error_scale = params.env_kwargs["dt"], params.wrappers[0][1]["error_scale"]
    models = {}
    for name, library in (("torch", stable_baselines3), ("sbx", sbx)):
        env = VecNormalize(robots(params, params.n_envs, TRAINING_SEEDS, dt, {"error_scale": error_scale}), **params.normalize_kwargs)
        models[name] = library.SAC("MlpPolicy", env, seed=0, **kwargs)
        models[name].learn(kwargs["learning_starts"] + args.chunk)
    seconds = {name: [] for name in models}
    for _ in range(args.rounds):
        for name, model in models.items():
            began = time.perf_counter()
            model.learn(args.chunk, reset_num_timesteps=False)
            seconds[name].append(time.perf_counter() - began)
    rates = {name: args.chunk / np.array(times) for name, times in seconds.items()}
    result = {
        "what": __doc__.splitlines()[0],
        "steps_per_second": {name: [round(float(r), 1) for r in rate] for name, rate in rates.items()},
        "ratio_sbx_over_torch": round(float(np.median(rates["sbx"] / rates["torch"])), 2),
        "chunk": args.chunk,
        "rounds": args.rounds,
        "versions": {"sbx": sbx.__version__, "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__},
        "machine": {"processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(), "python": platform.python_version()},
        "created_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "command": "python -m benchmarks.sbx_speed",
    }
    write_text(args.out, json.dumps(result, indent=2) + "\n")
    print(json.dumps(result["steps_per_second"]), "ratio", result["ratio_sbx_over_torch"])


if __name__ == "__main__":
    main()
