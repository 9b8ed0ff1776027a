"""``mpc-real-loop`` at a loop delay of 5 periods on WMRSlip-v0: the condition
``random+latency=5`` of ``wmr bench --stressors latency`` (the random scenario at difficulty 1, each episode's latency
drawn in {0, ..., 5}) alone, on the benchmark's held-out seeds, written as JSON (docs/mpc.md, "The MPC on a real loop").

    .venv/bin/python benchmarks/real_loop_latency.py --out docs/results/real-loop-mpc/latency-5.json

The agents are built by ``make_agent(name, env=env)`` and rebuilt for the condition's env by their ``for_env``, as
``wmr bench`` does; the ranking entries (mean IAE and P_avg with 95 % BCa intervals) are ``wmr_bench.ranking.rank``'s.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym

import wmr_gym  # noqa: F401  (registers the env ids)
from wmr_baselines import make_agent
from wmr_bench.episodes import Condition, run_condition
from wmr_bench.ranking import episode_row, rank
from wmr_files import provenance

AGENTS = ("mpc-real-loop",)
LATENCY = 5


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="the JSON file to write (refused if it exists)")
    parser.add_argument("--seed", type=int, default=100000, help="the first held-out seed (default: 100000)")
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args(argv)
    if args.out.exists():
        parser.error(f"--out {args.out} exists; choose another file")
    env = gym.make("WMRSlip-v0", latency=LATENCY)
    agents = {name: make_agent(name, env=env) for name in AGENTS}
    seeds = list(range(args.seed, args.seed + args.episodes))
    began = time.perf_counter()
    episodes = run_condition(agents, Condition("random", 1.0, "latency", LATENCY), seeds, keep_series=0)
    elapsed = time.perf_counter() - began
    rows = [episode_row(episode) for episode in episodes]
    document = {"command": " ".join(["python", *sys.argv]), "env_id": "WMRSlip-v0", "condition": f"random+latency={LATENCY}",
                "seeds": [seeds[0], seeds[-1]], "elapsed_s": elapsed, "machine": provenance.machine(),
                "ranking": rank(rows)[f"random+latency={LATENCY}"], "episodes": rows}  # fmt: skip
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(document, indent=1) + "\n")


if __name__ == "__main__":
    main()
