"""Cost of one WMRSlip-v0 step against Gymnasium's Pendulum-v1 step, as a ratio in one process.

Both environments come from ``gymnasium.make`` (so both carry the same wrappers) and are stepped
with a fixed in-box action; episodes are reset when they end, outside the timed region.

    .venv/bin/python benchmarks/step_cost.py
"""

from __future__ import annotations

import platform

import gymnasium as gym
import numpy as np

import wmr_gym  # noqa: F401
from benchmarks._timing import interleaved


def stepper(env_id: str, action: np.ndarray, **kwargs):
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)

    def step():
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    return step


def main() -> None:
    pendulum = stepper("Pendulum-v1", np.array([0.5], dtype=np.float32))
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}, numpy {np.__version__}")
    print(f"{'scenario':10s} {'WMRSlip-v0 [us]':>16s} {'Pendulum-v1 [us]':>17s} {'ratio':>6s}")
    for scenario in ("random", "paper"):
        wmr = stepper("WMRSlip-v0", np.array([1.0, 0.5], dtype=np.float32), scenario=scenario)
        ours, theirs, ratio = interleaved(wmr, pendulum, calls=5000)
        print(f"{scenario:10s} {ours * 1e6:16.2f} {theirs * 1e6:17.2f} {ratio:6.2f}")


if __name__ == "__main__":
    main()
