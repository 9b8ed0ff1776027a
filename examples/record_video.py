"""Record a video of FSMC tracking the paper's circle under slip and wind.

What it shows: ``render_mode="rgb_array"`` and Gymnasium's ``RecordVideo`` wrapper on WMRSlip-v0,
a short episode through ``max_episode_steps``, and an agent built for its env
(``make_agent("fsmc", env=env)``). The frame (README "Rendering and video") shows the reference,
the travelled path, the robot, the wind and the slip velocity in metres, and the time. The env's
``render_fps`` is 1 / dt, so the file plays in real time: ``<out>/fsmc-paper-episode-0.mp4``, a
2 s video of the 2 s episode.

Needs moviepy (``pip install -e ".[video]"``; the dev extra has it).

How long (2-core x86_64, 2026-12-15, other jobs running): about 2 s for ``--seconds 0.3`` (the
test's size), 2.5 s for the default 2 s episode (a picture drawn every 4th period).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
from gymnasium.wrappers import RecordVideo

import wmr_gym  # registers WMRSlip-v0
from wmr_baselines import make_agent


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="episode length [s] (default: %(default)s)")
    parser.add_argument("--out", type=Path, default=Path("videos"), help="folder of the video (default: %(default)s)")
    args = parser.parse_args(argv)

    dt = wmr_gym.WMRConfig().dt
    steps = max(1, round(args.seconds / dt))
    env = gym.make("WMRSlip-v0", scenario="paper", render_mode="rgb_array", max_episode_steps=steps)
    agent = make_agent("fsmc", env=env)
    env = RecordVideo(env, str(args.out), episode_trigger=lambda episode: True, name_prefix="fsmc-paper")
    obs, info = env.reset(seed=0)
    state, start = None, True
    while True:
        action, state = agent.predict(obs, state=state, episode_start=start)
        obs, reward, terminated, truncated, info = env.step(action)
        start = False
        if terminated or truncated:
            break
    env.close()  # writes the file
    print(f"wrote {sorted(str(path) for path in args.out.glob('*.mp4'))}")


if __name__ == "__main__":
    main()
