"""Per-solve time of ``mpc`` (IPOPT on eq. 23, one robot-step), compiled and interpreted, against one STSMC ``predict``
and one ``predict`` of the shipped distilled policy (what an MPC's clone would cost instead).

Robots of the random scenario (seeds from 100000) are driven by the compiled MPC (the default) for ``--steps``
periods; every solve is timed (median and 99th percentile per robot-step). On the same observations, interleaved
so that load on a shared machine hits all three, the same MPC evaluated by CasADi's virtual machine
(``compiled=False``, its own plan and warm start), STSMC and the distilled policy (one torch thread) are timed:
the ratios are what carries to another machine. The two MPCs' commands are compared too (they solve the same problem).

    .venv/bin/python benchmarks/mpc_solve_time.py --robots 4 --steps 200
"""

from __future__ import annotations

import argparse
import platform
import time

import gymnasium
import numpy as np
import torch

import wmr_gym  # noqa: F401
from wmr_baselines import make_agent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=4)
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args()
    env = gymnasium.make_vec("WMRSlip-v0", num_envs=args.robots, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=100000)
    torch.set_num_threads(1)
    compiled, interpreted, stsmc = make_agent("mpc"), make_agent("mpc", compiled=False), make_agent("stsmc")
    distilled = make_agent("distilled")
    compiled.predict(obs), interpreted.predict(obs)  # build (and compile) both before timing
    obs, _ = env.reset(seed=100000)
    state, shadow, solves, fallbacks, calls, gaps = None, None, [], 0, {"compiled": [], "interpreted": [], "stsmc": [], "distilled": []}, []
    for _ in range(args.steps):
        began = time.perf_counter()
        action, state = compiled.predict(obs, state)
        calls["compiled"].append(time.perf_counter() - began)
        began = time.perf_counter()
        other, shadow = interpreted.predict(obs, shadow)
        calls["interpreted"].append(time.perf_counter() - began)
        began = time.perf_counter()
        stsmc.predict(obs)
        calls["stsmc"].append(time.perf_counter() - began)
        began = time.perf_counter()
        distilled.predict(obs)
        calls["distilled"].append(time.perf_counter() - began)
        solves.extend(compiled.last_solve_times)
        fallbacks += int(compiled.last_fallbacks.sum())
        gaps.append(np.abs(action - other).max())
        obs, *_ = env.step(action)
    solves_ms = 1e3 * np.array(solves)
    ratio = lambda a, b: np.median(np.array(calls[a]) / np.array(calls[b]))  # noqa: E731
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}")
    print(f"{args.robots} robots x {args.steps} periods: compiled per-solve median {np.median(solves_ms):.2f} ms, p99 "
          f"{np.percentile(solves_ms, 99):.2f} ms, fallbacks {fallbacks}")
    print(f"same observations, interleaved: interpreted / compiled predict {ratio('interpreted', 'compiled'):.2f}x; "
          f"compiled mpc / stsmc predict {ratio('compiled', 'stsmc'):.0f}x; compiled mpc / distilled predict "
          f"{ratio('compiled', 'distilled'):.1f}x; largest command difference {max(gaps):.1e}")


if __name__ == "__main__":
    main()
