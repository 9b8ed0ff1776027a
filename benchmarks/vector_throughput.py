"""Throughput of the native vector environment, measured against references in the same run.

Reports, for WMRSlip-v0's WMRSlipVectorEnv:
1. env-steps/s at N = 1, 64, 1024, 16384 robots (random in-box actions, autoreset included),
   and the ratio to Gymnasium's CartPoleVectorEnv at the same N;
2. each classical agent's batched ``predict`` at N = 1024, in microseconds per robot per step;
3. SB3 PPO training steps/s on the native env (``wmr_gym.sb3``) against SB3's ``DummyVecEnv`` of
   single envs, same hyperparameters, for a few env counts;
4. peak traced memory per robot (reset plus 50 steps) as N grows.

    .venv/bin/python -m benchmarks.vector_throughput          # about 3 minutes here
"""

from __future__ import annotations

import argparse
import platform
import time
import tracemalloc

import gymnasium as gym
import numpy as np
import torch
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env

import wmr_baselines
import wmr_gym  # noqa: F401
from wmr_gym.sb3 import make_sb3_vec_env
from wmr_gym.vector_env import WMRSlipVectorEnv


def steps_per_second(env, action_pool: list[np.ndarray], seconds: float) -> float:
    env.reset(seed=0)
    for actions in action_pool[:3]:  # warm-up
        env.step(actions)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        env.step(action_pool[steps % len(action_pool)])
        steps += 1
    return steps * env.num_envs / (time.perf_counter() - start)


def env_throughput(sizes: list[int], seconds: float) -> None:
    print("\n1. env-steps/s (random in-box actions, autoreset included)")
    print(f"{'N':>6s} {'WMRSlip-v0':>12s} {'CartPole':>12s} {'ratio':>6s}")
    for n in sizes:
        ours = WMRSlipVectorEnv(num_envs=n)
        anchor = CartPoleVectorEnv(num_envs=n)
        rng = np.random.default_rng(0)
        pool = [rng.uniform(ours.action_space.low, ours.action_space.high).astype(np.float32) for _ in range(16)]
        cart_pool = [rng.integers(0, 2, size=n) for _ in range(16)]
        rate_ours, rate_anchor = [], []
        for _ in range(3):  # alternate, so load bursts hit both
            rate_ours.append(steps_per_second(ours, pool, seconds))
            rate_anchor.append(steps_per_second(anchor, cart_pool, seconds))
        a, b = np.median(rate_ours), np.median(rate_anchor)
        print(f"{n:6d} {a:12.3g} {b:12.3g} {a / b:6.2f}")


def agent_cost(n: int, seconds: float) -> None:
    print(f"\n2. batched predict at N = {n}: microseconds per robot per step")
    env = WMRSlipVectorEnv(num_envs=n)
    obs, _ = env.reset(seed=0)
    names = list(wmr_baselines.CLASSICAL)
    try:
        from wmr_train.agent import shipped_model_available

        names += [name for name in wmr_baselines.LEARNED if shipped_model_available(name)]
    except ImportError:
        pass
    starts = np.zeros(n, dtype=bool)
    for name in names:
        agent = wmr_baselines.make_agent(name)
        state = None
        calls, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            _, state = agent.predict(obs, state=state, episode_start=starts, deterministic=True)
            calls += 1
        per_robot = (time.perf_counter() - start) / calls / n
        print(f"{name:10s} {per_robot * 1e6:8.3f} us")


def training_rate(env_counts: list[int], timesteps: int) -> None:
    print(f"\n3. SB3 PPO training env-steps/s ({timesteps} steps, n_steps=256, batch 256, 1 torch thread)")
    print(f"{'n_envs':>6s} {'native':>9s} {'DummyVecEnv':>12s} {'ratio':>6s}")
    torch.set_num_threads(1)
    for n in env_counts:
        rates = {}
        for kind in ("native", "dummy"):
            venv = make_sb3_vec_env(n, seed=0) if kind == "native" else make_vec_env("WMRSlip-v0", n_envs=n, seed=0)
            model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=5, seed=0)
            start = time.perf_counter()
            model.learn(timesteps)
            rates[kind] = model.num_timesteps / (time.perf_counter() - start)
        print(f"{n:6d} {rates['native']:9.0f} {rates['dummy']:12.0f} {rates['native'] / rates['dummy']:6.2f}")


def memory(sizes: list[int]) -> None:
    print("\n4. peak traced memory (reset + 50 steps)")
    print(f"{'N':>6s} {'peak MB':>8s} {'bytes/robot':>12s}")
    for n in sizes:
        actions = np.tile(np.array([1.0, 0.5], dtype=np.float32), (n, 1))
        tracemalloc.start()
        env = WMRSlipVectorEnv(num_envs=n)
        env.reset(seed=0)
        for _ in range(50):
            env.step(actions)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        print(f"{n:6d} {peak / 1e6:8.1f} {peak / n:12.0f}")
        del env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=1.0, help="timing window per measurement")
    parser.add_argument("--train-steps", type=int, default=16384, help="PPO timesteps per training measurement")
    args = parser.parse_args()
    versions = f"numpy {np.__version__}, gymnasium {gym.__version__}, torch {torch.__version__}"
    print(f"machine: {platform.machine()}, {torch.get_num_threads()} torch threads available, {versions}")
    env_throughput([1, 64, 1024, 16384], args.seconds)
    agent_cost(1024, args.seconds)
    training_rate([8, 32], args.train_steps)
    memory([1024, 4096, 16384])


if __name__ == "__main__":
    main()
