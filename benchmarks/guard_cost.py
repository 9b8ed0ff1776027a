"""The cost of checking every agent call (wmr_bench.guard.guarded_predict): the default run's agents on its random
condition (100 held-out episodes each, one vector env, as ``wmr bench`` runs a condition), with every call checked and
with the bare ``predict`` call in its place, in one process, alternating.

    .venv/bin/python -m benchmarks.guard_cost --rounds 3

It prints each round's wall times, their medians and the ratio (checked / bare): the checks' share of a run's time in
its episodes, the part of a default ``wmr bench`` they touch.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

import wmr_gym  # noqa: F401  (registers the env)
from wmr_bench import episodes
from wmr_bench.choices import build_agents
from wmr_bench.episodes import Condition, run_condition
from wmr_bench.guard import guarded_predict
from wmr_gym import WMRConfig


def bare_predict(agent, observation, state, episode_start, live, timeout_s=None, **extra):
    """What the runner called before the checks: ``predict`` and its actions as float64."""
    actions, state = agent.predict(observation, state=state, episode_start=episode_start, deterministic=True, **extra)
    return np.asarray(actions, dtype=np.float64), state


def run_once(agents: dict, checked: bool) -> float:
    episodes.guarded_predict = guarded_predict if checked else bare_predict
    started = time.perf_counter()
    run_condition(agents, Condition("random"), list(range(100000, 100100)), keep_series=0)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    agents, _ = build_agents(None, dt=WMRConfig().dt)
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}; "
          f"{len(agents)} agents x 100 episodes; load average before {os.getloadavg()[0]:.1f}", flush=True)  # fmt: skip
    times: dict[bool, list[float]] = {True: [], False: []}
    try:
        for _ in range(args.rounds):
            for checked in (False, True):
                times[checked].append(run_once(agents, checked))
            print(f"  bare {times[False][-1]:.2f} s, checked {times[True][-1]:.2f} s", flush=True)
    finally:
        episodes.guarded_predict = guarded_predict
    bare, checked = statistics.median(times[False]), statistics.median(times[True])
    print(f"median: bare {bare:.2f} s, checked {checked:.2f} s, ratio {checked / bare:.4f}; load average after "
          f"{os.getloadavg()[0]:.1f}")  # fmt: skip


if __name__ == "__main__":
    main()
