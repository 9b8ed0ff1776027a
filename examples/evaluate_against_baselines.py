"""Rank a learned agent against the classical baselines on the benchmark's held-out episodes.

What it shows: the benchmark's public API (``wmr_bench.bench.BenchSettings`` and ``run_bench``,
what ``wmr bench`` runs) with a stored model as one more agent, on the same episodes as every
other agent: the paper scenario and held-out seeds 100000.. of the randomized scenario. Without
``--model`` the shipped PPO (``train/models/ppo``) is the learned agent. The same from the shell:

    wmr bench --model mine=runs/sac --agents fbtc,fsmc,stsmc,bsmc --scenarios paper,random --difficulties 1

A model directory comes from ``wmr train``, ``wmr import-model`` (SB3 zips, rl-zoo3 runs) or
``examples/train_sb3.py``. It writes results.json, results.csv and report.md (and the plots
unless ``--no-plots``) into ``--out`` and prints the ranking; a learned agent's figure is one
training seed's (its card's), so rank several seeds' models with ``wmr bench --model NAME=DIR1,DIR2``.

How long (2-core x86_64, 2026-12-15, other jobs running): about 5 s with ``--scenarios paper
--no-plots`` (the test's size); 7 to 12 s with the default 100 episodes and ``--no-plots``, 17 to
23 s with the plots.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from wmr_bench.bench import BenchSettings, run_bench

BASELINES = ("fbtc", "fsmc", "stsmc", "bsmc")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", type=Path, help="a stored model directory (default: the shipped PPO, agent 'ppo')")
    parser.add_argument("--name", default="mine", help="the model's name in the tables (default: %(default)s)")
    parser.add_argument("--episodes", type=int, default=100, help="held-out random-scenario episodes (default: %(default)s)")
    parser.add_argument("--out", type=Path, default=Path("results/example"), help="output folder, replaced whole (default: %(default)s)")
    parser.add_argument("--scenarios", default="paper,random", help="comma-separated scenarios (default: %(default)s)")
    parser.add_argument("--no-plots", action="store_true", help="write no plots")
    args = parser.parse_args(argv)

    learned = "ppo" if args.model is None else args.name
    settings = BenchSettings(
        agents=[*BASELINES, learned],
        models={} if args.model is None else {args.name: [args.model]},
        scenarios=args.scenarios.split(","),
        episodes=args.episodes,
        difficulties=[1.0],  # no difficulty sweep
        out=args.out,
        plots=not args.no_plots,
        progress=False,
        command="python examples/evaluate_against_baselines.py " + shlex.join(sys.argv[1:] if argv is None else argv),
    )
    results = run_bench(settings)  # prints the ranking tables

    for condition, entries in results["ranking"].items():
        mine = next(entry for entry in entries if entry["agent"] == learned)
        best = min((entry for entry in entries if entry["agent"] != learned), key=lambda entry: entry["iae_mean"])
        print(f"{condition}: {learned} IAE {mine['iae_mean']:.4g} (rank {mine['rank']} of {len(entries)}); "
              f"best baseline {best['agent']} {best['iae_mean']:.4g}")  # fmt: skip


if __name__ == "__main__":
    main()
