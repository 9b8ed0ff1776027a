"""A scenario of your own: figure-eights in a stronger, slower wind, and one hand-set episode.

What it shows: the environment's scenario arguments (README "Scenarios", ``wmr_gym.WMRConfig``):
which reference shapes the randomized scenario draws (``trajectories``), the disturbance level
(``difficulty``), the ranges behind it (``disturbance_ranges``, ``reference_ranges``), and
``reset(options=...)``, which fixes one episode's slip, angular slip and reference shape. Two
agents run on the same seeded episodes through the native vector env, and their IAE (eq. 42) is
computed with ``wmr_gym.metrics``.

How long (2-core x86_64, 2026-12-15): 1 to 2 s with the default 64 episodes per agent. There
fsmc scores a mean IAE of 1.84 and stsmc 1.30 (seeds 5,000,000..5,000,063), ten and forty times
their figures on the default random scenario: slip and wind at 1.5 times wider ranges (wind up to
9 m/s, slower gusts) and starts up to 50 cm off the reference are harder than the paper's level.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

from wmr_baselines import make_agent
from wmr_gym import WMRSlipVectorEnv
from wmr_gym.metrics import integral_absolute_error

SCENARIO = {
    "trajectories": ("figure8",),  # only Gerono figure-eights (also "circle", "random_smooth")
    "difficulty": 1.5,  # 1.5 times the paper's disturbance level
    "disturbance_ranges": {"max_wind_speed": 6.0, "wind_frequency": (0.2, 1.0)},  # m/s at difficulty 1; rad/s
    "reference_ranges": {"figure8_size": (1.5, 3.0), "figure8_rate": (0.2, 0.4)},  # m; rad/s
    "initial_position_offset": 0.5,  # m: start up to 50 cm off the reference
}
AGENTS = ("fsmc", "stsmc")
FIRST_SEED = 5_000_000
"""Seeds of this example's episodes, apart from the training, tuning and benchmark ranges."""


def mean_iae(agent_name: str, episodes: int) -> float:
    """Mean IAE_x + IAE_y (eq. 42) over ``episodes`` robots of SCENARIO, robot i seeded FIRST_SEED + i; a
    robot that diverges keeps its last error to the horizon, as in the benchmark (README assumption 15)."""
    env = WMRSlipVectorEnv(num_envs=episodes, **SCENARIO)
    agent = make_agent(agent_name, env=env)
    obs, info = env.reset(seed=FIRST_SEED)
    errors = [info["position_error"]]  # (episodes, 2) per step
    state, start, diverged = None, np.ones(episodes, dtype=bool), np.zeros(episodes, dtype=bool)
    for _ in range(env.config.max_episode_steps):  # 10 s
        action, state = agent.predict(obs, state=state, episode_start=start)
        obs, reward, terminated, truncated, info = env.step(action)
        errors.append(np.where(diverged[:, None], errors[-1], info["position_error"]))
        diverged |= terminated
        start = np.zeros(episodes, dtype=bool)
    iae = integral_absolute_error(np.stack(errors), env.config.dt)  # (episodes, 2): IAE_x, IAE_y per robot
    return float(iae.sum(axis=1).mean())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=64, help="seeded episodes per agent (default: %(default)s)")
    args = parser.parse_args(argv)
    for name in AGENTS:
        print(f"{name}: mean IAE {mean_iae(name, args.episodes):.4f} m s over {args.episodes} figure-eight episodes")

    # One episode set by hand: a circle (its radius, speed and start still drawn), slip ratios 0.2 and -0.1, angular slip -1 rad/s.
    env = gym.make("WMRSlip-v0", **SCENARIO)
    agent = make_agent("fsmc", env=env)
    options = {"trajectory": "circle", "k_t": 0.2, "k_s": -0.1, "omega_s": -1.0}
    obs, info = env.reset(seed=FIRST_SEED, options=options)
    state, start, worst = None, True, 0.0
    while True:
        action, state = agent.predict(obs, state=state, episode_start=start)
        obs, reward, terminated, truncated, info = env.step(action)
        worst, start = max(worst, float(np.hypot(*info["position_error"]))), False
        if terminated or truncated:
            break
    print(f"hand-set circle: fsmc's largest distance to the reference {worst:.3f} m")


if __name__ == "__main__":
    main()
