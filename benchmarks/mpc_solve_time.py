"""Per-solve time of ``mpc`` (IPOPT on eq. 23, one robot-step) against one STSMC ``predict`` of the same batch, in one process.

Robots of the random scenario (seeds from 100000) are driven by the MPC for ``--steps`` periods; every solve is
timed (median and 99th percentile per robot-step), and the same observations' STSMC predict is timed interleaved
with it, so load on a shared machine hits both; the ratio is what carries to another machine.

    .venv/bin/python benchmarks/mpc_solve_time.py --robots 4 --steps 200
"""

from __future__ import annotations

import argparse
import platform
import time

import gymnasium
import numpy as np

import wmr_gym  # noqa: F401
from wmr_baselines import make_agent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=4)
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    env = gymnasium.make_vec("WMRSlip-v0", num_envs=args.robots, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=100000)
    mpc, stsmc = make_agent("mpc"), make_agent("stsmc")
    state, solves, fallbacks, mpc_calls, stsmc_calls = None, [], 0, [], []
    for _ in range(args.steps):
        began = time.perf_counter()
        action, state = mpc.predict(obs, state)
        mpc_calls.append(time.perf_counter() - began)
        began = time.perf_counter()
        stsmc.predict(obs)
        stsmc_calls.append(time.perf_counter() - began)
        solves.extend(mpc.last_solve_times)
        fallbacks += int(mpc.last_fallbacks.sum())
        obs, *_ = env.step(action)
    solves_ms = 1e3 * np.array(solves)
    ratio = np.median(np.array(mpc_calls) / np.array(stsmc_calls))
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}")
    print(f"{args.robots} robots x {args.steps} periods: per-solve median {np.median(solves_ms):.2f} ms, p99 "
          f"{np.percentile(solves_ms, 99):.2f} ms, fallbacks {fallbacks}; mpc predict / stsmc predict (same batch): {ratio:.0f}x")


if __name__ == "__main__":
    main()
