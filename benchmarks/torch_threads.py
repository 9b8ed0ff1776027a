"""PPO training with torch's default threads against one thread, on the native vector env through SB3.

Each run is a fresh interpreter (torch's thread count is per process) training SB3's PPO with its default
hyperparameters but ``n_steps``, on 32 robots of ``wmr_gym.sb3.make_sb3_vec_env``: 16,384 environment steps
(one rollout of 512 steps per robot and SB3's 10 epochs of minibatches of 64 over it). Runs alternate between
the two settings so a burst of load hits both; the script prints each run's wall time, the medians, their
ratio, the machine and its load average before and after.

    .venv/bin/python -m benchmarks.torch_threads              # 3 rounds, about a minute on an idle 2-core machine
    .venv/bin/python -m benchmarks.torch_threads --rounds 1
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys

TRAIN = """
import time, torch
from stable_baselines3 import PPO
from wmr_gym.sb3 import make_sb3_vec_env
if {threads} is not None:
    torch.set_num_threads({threads})
model = PPO("MlpPolicy", make_sb3_vec_env(32, seed=2_000_000, action_scale="normalized"), n_steps=512, seed=0, device="cpu")
start = time.perf_counter()
model.learn({steps})
print(time.perf_counter() - start, torch.get_num_threads())
"""
STEPS = 16_384


def run(threads: int | None, steps: int) -> tuple[float, int]:
    """(wall time of ``learn`` [s], torch's thread count) of one fresh training process."""
    out = subprocess.run([sys.executable, "-c", TRAIN.format(threads=threads, steps=steps)], capture_output=True, text=True, check=True)
    seconds, used = out.stdout.split()
    return float(seconds), int(used)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=STEPS)
    args = parser.parse_args()
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}; "
          f"load average before: {os.getloadavg()[0]:.1f}")  # fmt: skip
    times: dict[str, list[float]] = {"default": [], "one": []}
    used = {}
    for _ in range(args.rounds):
        for label, threads in (("default", None), ("one", 1)):
            seconds, used[label] = run(threads, args.steps)
            times[label].append(seconds)
            print(f"  {label} threads ({used[label]}): {seconds:.1f} s", flush=True)
    default, one = statistics.median(times["default"]), statistics.median(times["one"])
    print(f"{args.steps} PPO steps: torch's default {used['default']} threads {default:.1f} s, torch.set_num_threads(1) {one:.1f} s, "
          f"ratio {default / one:.2f}; load average after: {os.getloadavg()[0]:.1f}")  # fmt: skip


if __name__ == "__main__":
    main()
