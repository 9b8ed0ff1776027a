"""Cost of WMRSlip-v0's ``rgb_array`` frames against Gymnasium's Pendulum-v1 frames (pygame), in one process.

Each call is one control step and one ``render()``, as ``gymnasium.wrappers.RecordVideo`` makes them:
WMRSlip-v0 driven by FSMC (built for the env, ``make_agent("fsmc", env=env)``), Pendulum-v1 by a fixed
torque; episodes reset inside the call when they end (the new episode's first frame included).
Rows: ``render_every=1`` (a new picture every call: the cost of a drawn frame) and the default
``render_every`` (4 at dt = 0.01 s: a new picture every 4th call, the one a video pays per period).
Code without ``render_every`` (the renderer before frame skipping) draws every call, a single row
per scenario: the README's "before" rows ran this file with such a ``wmr_gym`` first on the path.

    .venv/bin/python -m benchmarks.render_cost      (needs pygame, in the dev extra)
"""

from __future__ import annotations

import inspect
import platform

import gymnasium as gym
import numpy as np

import wmr_gym  # noqa: F401
from benchmarks._timing import interleaved
from wmr_baselines import make_agent
from wmr_gym.env import WMRSlipEnv

CALLS = 200


def pendulum_frame():
    env = gym.make("Pendulum-v1", render_mode="rgb_array")
    env.reset(seed=0)
    torque = np.array([0.5], dtype=np.float32)

    def call():
        _, _, terminated, truncated, _ = env.step(torque)
        if terminated or truncated:
            env.reset()
        env.render()

    return call


def wmr_frame(scenario: str, **kwargs):
    env = gym.make("WMRSlip-v0", render_mode="rgb_array", scenario=scenario, **kwargs)
    agent = make_agent("fsmc", env=env)
    observation, _ = env.reset(seed=0)
    state = {"observation": observation}

    def call():
        action, _ = agent.predict(state["observation"])
        state["observation"], _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            state["observation"], _ = env.reset()
        env.render()

    return call


def main() -> None:
    print(f"machine: {platform.machine()}, python {platform.python_version()}, numpy {np.__version__}, "
          f"{CALLS} calls per round, median of 7 interleaved rounds")  # fmt: skip
    print(f"{'scenario':9s} {'render_every':>12s} {'WMRSlip-v0 [ms]':>16s} {'Pendulum-v1 [ms]':>17s} {'ratio':>6s}")
    reference = pendulum_frame()
    skipping = "render_every" in inspect.signature(WMRSlipEnv.__init__).parameters
    for scenario in ("paper", "random"):
        for every in ((1, None) if skipping else (None,)):
            kwargs = {} if every is None else {"render_every": every}
            ours, theirs, ratio = interleaved(wmr_frame(scenario, **kwargs), reference, calls=CALLS)
            shown = "default" if skipping and every is None else ("1" if every == 1 or not skipping else str(every))
            print(f"{scenario:9s} {shown:>12s} {ours * 1e3:16.2f} {theirs * 1e3:17.2f} {ratio:6.2f}")


if __name__ == "__main__":
    main()
